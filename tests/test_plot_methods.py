"""Every result with a figure has a thin ``.plot(ax=None, **kw)`` (python-control's
response objects do the same): it calls its :mod:`aeroftc.plots` function and returns
the matplotlib ``Figure``; matplotlib is imported only when a figure is asked for."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import aeroftc  # noqa: E402
from aeroftc import plots  # noqa: E402

AC = aeroftc.airliner()
LOOP = aeroftc.lateral_example()

#: class name -> (a cheap instance, the plots function its .plot calls, takes ax=)
CASES: dict[str, tuple[Callable[[], object], Callable[..., Figure], bool]] = {
    "Reconfiguration": (lambda: aeroftc.reconfigure(AC, "stabilizer"),
                        plots.plot_power_error, True),
    "Coverage": (lambda: aeroftc.coverage(AC, 1), plots.plot_coverage, True),
    "SimulationResult": (lambda: aeroftc.simulate(AC, "stabilizer:step:-2@0.5", t_final=2.0),
                         plots.plot_simulation, False),
    "SimulationBatch": (lambda: aeroftc.simulate_many(
        AC, aeroftc.scenarios("stabilizer:step:-2@0.5", failures=[None, "stabilizer"],
                              laws=["none", "pinv"]), t_final=2.0),
                        plots.plot_simulation_batch, False),
    "ParetoFront": (lambda: aeroftc.pareto_front(AC, "stabilizer"), plots.plot_front, True),
    "StabilityRegion": (lambda: aeroftc.stability_region(LOOP, k1=(0, 8), k2=(0, 50), n=9,
                                                         channels=("rudder", "aileron")),
                        plots.plot_stability_region, True),
    "MarginDependence": (lambda: aeroftc.regions.margin_dependence(LOOP, "rudder", "aileron",
                                                                   [1.0, 10.0]),
                         plots.plot_margin_dependence, False),
    "DiskMargins": (lambda: aeroftc.disk_margins(LOOP), plots.plot_disk_margins, True),
    "ReconfiguredStudy": (lambda: aeroftc.reconfigured_cases(AC, "aileron_left"),
                          plots.plot_reconfigured, True),
    "LoopMargins": (lambda: aeroftc.loop_margins(LOOP), plots.plot_loop_margins, False),
    "ReturnDifference": (lambda: aeroftc.return_difference(LOOP),
                         plots.plot_return_difference, True),
    "CharacteristicLoci": (lambda: aeroftc.characteristic_loci(LOOP),
                           plots.plot_characteristic_loci, True),
}


def _classes_with_plot() -> dict[str, type]:
    found: dict[str, type] = {}
    for m in pkgutil.iter_modules(aeroftc.__path__):
        if m.name.startswith("_") or m.name in ("cli", "plots"):
            continue
        mod = importlib.import_module(f"aeroftc.{m.name}")
        for name, obj in vars(mod).items():
            if inspect.isclass(obj) and obj.__module__ == mod.__name__ and "plot" in vars(obj):
                found[name] = obj
    return found


def test_every_plot_method_is_tested() -> None:
    assert set(_classes_with_plot()) == set(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_plot_returns_the_plots_functions_figure(name: str) -> None:
    make, fn, takes_ax = CASES[name]
    res = make()
    assert type(res).__name__ == name
    fig = res.plot()                                  # type: ignore[attr-defined]
    assert isinstance(fig, Figure)
    ref = fn(res)                                     # the same figure, drawn directly
    assert len(fig.axes) == len(ref.axes) >= 1
    assert [a.get_title() for a in fig.axes] == [a.get_title() for a in ref.axes]
    assert [len(a.get_lines()) for a in fig.axes] == [len(a.get_lines()) for a in ref.axes]
    fig.canvas.draw()                                 # renders on the Agg canvas
    if takes_ax:
        host, ax = plots.new_figure()
        assert res.plot(ax=ax) is host                # type: ignore[attr-defined]
        assert ax.has_data()
    else:
        host, ax = plots.new_figure()
        with pytest.raises(TypeError, match=rf"{name}\.plot draws a new figure"):
            res.plot(ax=ax)                           # type: ignore[attr-defined]


def _band(ax: object) -> tuple[float, float, float, float]:
    """(t0, t1, y_min, y_max) of the envelope band (the one PolyCollection) on ``ax``."""
    from matplotlib.collections import PolyCollection

    polys = [c for c in ax.collections if isinstance(c, PolyCollection)]  # type: ignore[attr-defined]
    assert len(polys) == 1
    v = polys[0].get_paths()[0].vertices
    return v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max()


@pytest.mark.parametrize("n_runs", [3, 12])
def test_batch_band_is_the_envelope_of_the_runs(n_runs: int) -> None:
    """The band spans min … max of the runs (computed here from each run separately); up to
    ``lines`` runs every run is drawn too, beyond that only the band's two bounds."""
    cmds = [f"stabilizer:step:{-0.5 * (k + 1)}@0.2" for k in range(n_runs)]
    batch = aeroftc.simulate_many(AC, [aeroftc.Scenario(c, failed="stabilizer") for c in cmds],
                                  t_final=1.0)
    fig = batch.plot(states=["alpha"], surfaces=["elevator_left"])
    a_state, a_surf = fig.axes[0], fig.axes[1]
    alpha = np.array([r.state("alpha") for r in batch])
    elev = np.array([r.deflection("elevator_left") for r in batch])
    for ax, Y in ((a_state, alpha), (a_surf, elev)):
        t0, t1, lo, hi = _band(ax)
        assert (t0, t1) == (0.0, pytest.approx(1.0))
        assert lo == pytest.approx(Y.min()) and hi == pytest.approx(Y.max())
        assert len(ax.get_lines()) == (n_runs if n_runs <= 8 else 2) + 2 * (ax is a_surf)
    lo_deg, hi_deg = AC.limits_deg
    k = AC.surfaces.index("elevator_left")
    dashed = sorted(ln.get_ydata()[0] for ln in a_surf.get_lines() if ln.get_linestyle() == "--")
    assert dashed == [lo_deg[k], hi_deg[k]]                     # the limits, drawn


def test_batch_plot_refuses_what_it_cannot_draw() -> None:
    runs = aeroftc.scenarios("stabilizer:step:-1@0.2", failures=[None, "stabilizer"])
    summary = aeroftc.simulate_many(AC, runs, t_final=1.0, keep="summary")
    with pytest.raises(ValueError, match="keep='summary'"):
        summary.plot()
    full = aeroftc.simulate_many(AC, runs, t_final=1.0)
    with pytest.raises(aeroftc.SimulationError, match="unknown surface 'flap'"):
        full.plot(surfaces=["flap"])


def test_keywords_go_to_the_plots_function() -> None:
    cov = aeroftc.coverage(AC, 1)
    with pytest.raises(ValueError, match="expected 'worst_ratio', 'mu' or 'eps'"):
        cov.plot(value="colour")
    assert isinstance(cov.plot(value="mu"), Figure)


def test_computing_a_result_does_not_import_matplotlib() -> None:
    """The ``.plot`` methods and plots' annotations cost nothing at import or compute time.
    (Paper 1's side only: a ``Loop`` is built on python-control, which imports matplotlib
    itself.)"""
    code = ("import sys, aeroftc\n"
            "ac = aeroftc.airliner()\n"
            "aeroftc.reconfigure(ac, 'stabilizer').steps\n"
            "aeroftc.simulate(ac, 'stabilizer:step:-2@0.5', t_final=1.0)\n"
            "aeroftc.coverage(ac, 1)\n"
            "aeroftc.pareto_front(ac, 'stabilizer')\n"
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported'\n")
    src = Path(aeroftc.__file__).resolve().parent.parent
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120,
                   env={"PYTHONPATH": str(src), "OPENBLAS_NUM_THREADS": "1",
                        "PATH": "/usr/bin:/bin"})
