"""The envelope section: a sweep of the synthetic family, one robust law."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ...failures import parse_failures

if TYPE_CHECKING:
    pass
from .._model import DemoInput, ReportFigure, ReportTable, Section

#: The small sweep of the envelope section (synthetic family, serial).
ENVELOPE_ALTITUDES_FT = (5000.0, 15000.0, 25000.0, 35000.0)
ENVELOPE_MACH = (0.3, 0.45, 0.6, 0.75)
ENVELOPE_LAW_CONDITIONS = ((5000.0, 0.75), (20000.0, 0.6), (35000.0, 0.45))


def _envelope_section(inp: DemoInput) -> Section:
    """A small envelope sweep of the synthetic q-scaled airliner, and one law for three
    conditions (issue 15; aeroftc.envelope, aeroftc.robust)."""
    from ... import plots
    from ...constrained import failure_envelope
    from ...envelope import _sweep, scaled_airliner
    from ...robust import compare_laws

    names = tuple(parse_failures(inp.failed, inp.aircraft.surfaces).failed)
    sets: list[tuple[str, ...]] = [(x,) for x in inp.aircraft.surfaces]
    if names not in sets:
        sets.append(names)
    # aeroftc.sweep's arrays, not its Dataset: xarray (with pandas and dask.array) is not
    # imported for a 16-condition sweep
    sw = _sweep(scaled_airliner, altitude_ft=ENVELOPE_ALTITUDES_FT, mach=ENVELOPE_MACH,
                failures=sets, client="serial", as_arrays=True)
    trimmed = sw.arrays["trimmed"] == 1
    rows = []
    for k, lab in enumerate(sw.failures):
        comp = int((sw.arrays["compensable"][..., k][trimmed] == 1).sum())
        inside = int((sw.arrays["within_limits"][..., k][trimmed] == 1).sum())
        ce = sw.arrays["constrained_eps"][..., k][trimmed]
        rows.append((lab, comp, inside, float(np.nanmax(ce)) if np.isfinite(ce).any()
                     else math.nan))
    label = "+".join(names)
    models = [scaled_airliner(h, m) for h, m in ENVELOPE_LAW_CONDITIONS]
    env = failure_envelope(models[1], list(names), 0.25)
    cmp = compare_laws(models, list(names), envelope=env, design_index=1)
    law_rows = tuple((m.name, float(cmp.optimum_eps[i]), float(cmp.robust_eps[i]),
                      float(cmp.paper1_eps[i]), float(cmp.paper1_ratio[i]),
                      float(cmp.paper1_scaled_eps[i])) for i, m in enumerate(models))
    # the view reads like the sweep's Dataset where plot_envelope reads it (test_envelope
    # checks the figure is the same)
    fig = plots.plot_envelope(cast(Any, sw.view()), label,
                              panels=("compensable", "within_limits"))
    n_tr = int(trimmed.sum())
    return Section(
        id="envelope", title="The flight envelope: every single failure at every condition",
        summary=(f"{label}: paper 1's law inside the limits at "
                 f"{rows[[r[0] for r in rows].index(label)][2]} of {n_tr} conditions; one robust "
                 f"law: worst error {cmp.robust_eps.max():.3g}"),
        intro=("A law is designed at one flight condition, but the effectiveness scales with "
               "dynamic pressure and the limits move with the trim. aeroftc.sweep runs the "
               "library's analyses at every condition of a grid and every failure set. The "
               "models here are a synthetic family (aeroftc.scaled_airliner: paper 1's "
               "airliner at 20,000 ft, Mach 0.6, scaled by dynamic pressure, ailerons losing "
               "effectiveness at high q̄, elevator limits about a trim deflection; below 2 kPa "
               "'untrimmable'), not flight data.\n\n"
               "aeroftc.reconfigure_robust designs one law for several conditions: the least "
               "worst-case error max_i ‖B_i − B_f,i H‖_F with every surface inside its limits "
               "at every condition (a cone programme), compared with the optimum at each "
               "condition and with paper 1's law designed at the reference condition."),
        tables=(ReportTable("sweep", f"Conditions (of {n_tr} trimmed; "
                            f"{int(trimmed.size - n_tr)} untrimmable) where each failure is "
                            "compensable and paper 1's law is inside the limits over the "
                            "command box; largest error of the law inside the limits.",
                            ("failed", "compensable", "inside limits", "max ε (within limits)"),
                            tuple(rows)),
                ReportTable("laws", f"Failure {label}, command box: failed channel over its "
                            "limits, the others over 25 % of theirs.",
                            ("condition", "ε optimum there", "ε robust law",
                             "ε paper 1 (reference)", "paper 1 need/limit",
                             "ε paper 1 scaled into limits"), law_rows)),
        figures=(ReportFigure("maps", f"Failure {label} in the altitude–Mach plane: "
                              "compensable, and paper 1's law inside the limits (green yes, "
                              "red no; crosses: untrimmable).", fig),),
        data={"altitude_ft": list(ENVELOPE_ALTITUDES_FT), "mach": list(ENVELOPE_MACH),
              "failures": [r[0] for r in rows], "compensable": [r[1] for r in rows],
              "within_limits": [r[2] for r in rows], "constrained_eps_max": [r[3] for r in rows],
              "trimmed": n_tr, "law_conditions": [list(c) for c in ENVELOPE_LAW_CONDITIONS],
              "comparison": cmp.to_dict()},
        notes=("Beyond both papers. The robust law's worst error is never above that of paper "
               "1's law made admissible at every condition (each row scaled into the limits); "
               "paper 1's own law sends two-signed commands to the spoilers (0…55°), so it is "
               "outside the limits (need/limit = inf).",
               "A larger sweep on Dask: `aeroftc sweep --synthetic --altitude 5000:40000:8 "
               "--mach 0.3:0.85:12 --out sweep.zarr` (docs/envelope.md)."))


