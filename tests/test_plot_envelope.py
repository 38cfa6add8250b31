"""The envelope sweep's figures: ``plots.plot_envelope(ds, failure)`` and
``plots.plot_worst_failures(ds)`` draw what the sweep's Dataset holds.

The sweep stays an ``xarray.Dataset`` (xarray's own repr, ``to_netcdf``, ``to_dict``); its
figures are functions of the Dataset, computing stays in :func:`aeroftc.sweep`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import QuadMesh  # noqa: E402

import aeroftc  # noqa: E402
from aeroftc import plots  # noqa: E402

ALT = [5000.0, 40000.0]          # 40,000 ft at Mach 0.3 is below scaled_airliner's trim limit
MACH = [0.3, 0.8]
SETS = ["stabilizer", "rudder", "elevator_left+elevator_right", "spoiler_left"]


@pytest.fixture(scope="module")
def ds():  # type: ignore[no-untyped-def]
    return aeroftc.sweep(aeroftc.scaled_airliner, altitude_ft=ALT, mach=MACH, failures=SETS,
                         controller=aeroftc.airliner_controller(), client="serial")


def test_envelope_maps_show_the_datasets_values(ds) -> None:  # type: ignore[no-untyped-def]
    assert int((ds["trimmed"].values == 0).sum()) == 1           # the grid has one untrimmable
    fig = plots.plot_envelope(ds, "rudder")
    shown = [a for a in fig.axes if a.get_visible() and a.get_title()]
    titles = [t for _, t, _ in plots.ENVELOPE_PANELS]
    assert [a.get_title() for a in shown] == titles
    for ax, (var, _, _) in zip(shown, plots.ENVELOPE_PANELS, strict=True):
        mesh = [c for c in ax.collections if isinstance(c, QuadMesh)]
        assert len(mesh) == 1
        drawn = np.ma.filled(mesh[0].get_array(), np.nan).reshape(len(ALT), len(MACH))
        want = ds[var].sel(failure="rudder").values.astype(float)
        np.testing.assert_array_equal(drawn, want)
        crosses = [c for c in ax.collections if not isinstance(c, QuadMesh)]
        assert len(crosses) == 1                                 # the untrimmable cell, crossed
        i, j = np.argwhere(ds["trimmed"].values == 0)[0]
        assert crosses[0].get_offsets().tolist() == [[MACH[j], ALT[i]]]
    fig.canvas.draw()
    two = plots.plot_envelope(ds, "rudder", panels=("compensable", "within_limits"))
    assert [a.get_title() for a in two.axes if a.get_visible()] == titles[:2]


def test_worst_failures_bars_are_the_shares_of_trimmed_conditions(ds) -> None:  # type: ignore[no-untyped-def]
    fig = plots.plot_worst_failures(ds, top=3)
    ax = fig.axes[0]
    trimmed = ds["trimmed"].values == 1
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert len(labels) == 3
    bars = {c.get_label(): [p.get_width() for p in c] for c in ax.containers}
    for var in ("compensable", "within_limits", "stable"):
        v = ds[var].values                                        # (altitude, mach, failure)
        share = {str(f): float((v[..., k][trimmed] == 1).mean())
                 for k, f in enumerate(ds["failure"].values)}
        assert bars[var.replace("_", " ")] == pytest.approx([share[f] for f in labels])
    within = {str(f): float((ds["within_limits"].values[..., k][trimmed] == 1).mean())
              for k, f in enumerate(ds["failure"].values)}
    assert [within[f] for f in labels] == sorted(within[f] for f in labels)   # worst first
    assert max(within[f] for f in labels) <= min(v for f, v in within.items() if f not in labels)
    host, axh = plots.new_figure()
    assert plots.plot_worst_failures(ds, ax=axh) is host


def test_envelope_figures_refuse_what_is_not_a_sweep(ds) -> None:  # type: ignore[no-untyped-def]
    for fn in (lambda x: plots.plot_envelope(x, "rudder"), plots.plot_worst_failures):
        with pytest.raises(TypeError, match="expects the xarray Dataset of aeroftc.sweep"):
            fn({"failure": 1})
        with pytest.raises(ValueError, match="not an aeroftc sweep .no trimmed"):
            fn(ds.drop_vars("trimmed"))
    with pytest.raises(ValueError, match="failure 'flap' is not in the sweep"):
        plots.plot_envelope(ds, "flap")


def test_envelope_maps_of_the_sweeps_arrays_are_those_of_its_dataset(ds) -> None:  # type: ignore[no-untyped-def]
    """The report draws plot_envelope from the sweep's arrays (envelope._SweepArrays.view):
    the same PNG bytes as from the Dataset."""
    import io

    from aeroftc.envelope import _sweep

    sw = _sweep(aeroftc.scaled_airliner, altitude_ft=ALT, mach=MACH, failures=SETS,
                controller=aeroftc.airliner_controller(), client="serial", as_arrays=True)

    def png(fig) -> bytes:  # type: ignore[no-untyped-def]
        buf = io.BytesIO()
        fig.savefig(buf, format="png", metadata={"Software": None})
        return buf.getvalue()

    for failure, panels in (("rudder", None), ("stabilizer", ("compensable", "within_limits"))):
        a = png(plots.plot_envelope(ds, failure, panels=panels))
        b = png(plots.plot_envelope(sw.view(), failure, panels=panels))  # type: ignore[arg-type]  # a read-only view that reads like the Dataset
        assert a == b
