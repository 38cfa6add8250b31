"""The simulation section: healthy, failed, reconfigured (paper 1, Fig. 2)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...failures import parse_failures

if TYPE_CHECKING:
    pass
from .._model import Cell, DemoInput, ReportFigure, ReportTable, Section

#: The paper-1 Fig. 2 manoeuvre of the demo (the paper prints no amplitude; see the section).
SIMULATION_COMMAND = "stabilizer:step:-7.5@1"
#: The same manoeuvre nose-down (the sign the paper does not show).
OPPOSITE_SIGN_COMMAND = "stabilizer:step:2@1"
SIMULATION_T_FINAL = 20.0
SIMULATION_DT = 0.02


def _simulation_section(inp: DemoInput) -> Section:
    from ... import plots
    from ...simulation import scenarios, simulate, simulate_many

    ac = inp.aircraft
    failure = parse_failures(inp.failed, ac.surfaces)
    paper = inp.paper1_case
    if paper:
        spec = SIMULATION_COMMAND
    else:  # a step on the first failed channel, at a quarter of its travel
        k = int(np.argmin(failure.effectiveness))
        lo, hi = ac.limits_deg
        amp = 0.25 * (lo[k] if np.isfinite(lo[k]) and lo[k] < 0 else
                      (hi[k] if np.isfinite(hi[k]) else 4.0))
        spec = f"{ac.surfaces[k]}:step:{amp:g}@1"
    runs = scenarios(spec, failures=[None, inp.failed], laws=["none", "pinv", "selected"])
    batch = simulate_many(ac, runs, t_final=SIMULATION_T_FINAL, dt=SIMULATION_DT)
    healthy = batch[0]
    long_states = [s for s in ("alpha", "theta", "omega_z") if s in healthy.state_names]
    states = long_states or list(healthy.state_names[:3])
    shown: list[str] = [s for s in ("elevator_left", "aileron_left", "spoiler_left")
                        if s in ac.surfaces]
    shown = shown or list(ac.surfaces[:3])
    rows: list[tuple[Cell, ...]] = []
    runs_data = []
    for r in batch:
        dev = r.deviation_from(healthy, states)
        worst = max(r.limit_use, key=lambda u: u.peak_ratio)
        rows.append((r.label, r.within_limits, worst.surface, worst.peak_ratio,
                     worst.peak_demand_deg, *[dev[s] for s in states]))
        runs_data.append({"label": r.label, "within_limits": r.within_limits,
                          "limit_use": [u.to_dict() for u in r.limit_use],
                          "deviation_from_healthy": dev})
    series_cols = ["run", "t"] + [f"{s}" for s in states] + [
        f"{kind}_{s}" for s in shown for kind in ("demand", "deflection")]
    series_rows: list[tuple[Cell, ...]] = []
    for r in batch:
        cols = [r.state(s) for s in states]
        for s in shown:
            cols += [r.demand(s), r.deflection(s)]
        for i, tt in enumerate(r.time):
            series_rows.append((r.label, float(tt), *[float(c[i]) for c in cols]))
    tables = [
        ReportTable("runs", "Every run: inside the limits?, the surface closest to (or past) its "
                    "limit (peak demand / limit), and the largest difference from the healthy "
                    "aircraft, max|x − x_healthy| / max|x_healthy|, of each state.",
                    ("run", "inside limits", "worst surface", "peak demand / limit",
                     "peak demand (deg)", *[f"Δ{s} (rel.)" for s in states]), tuple(rows)),
        ReportTable("series", "time histories of the plotted states, demands and deflections",
                    tuple(series_cols), tuple(series_rows), show=False),
    ]
    data: dict[str, Any] = {
        "command": spec, "t_final": SIMULATION_T_FINAL, "dt": SIMULATION_DT,
        "labels": list(batch.labels), "runs": runs_data,
        "series": {r.label: {"t": r.time, **{s: r.state(s) for s in states},
                             **{f"demand_{s}": r.demand(s) for s in shown},
                             **{f"deflection_{s}": r.deflection(s) for s in shown}}
                   for r in batch},
    }
    paper_dict: dict[str, Any] = {}
    notes = ["Exact zero-order-hold simulation with every surface held inside its position "
             "limits (aeroftc.simulate_many); the demand (dashed) is what the law asks, the "
             "deflection (solid) what the surface does."]
    if paper:
        pinv = next(r for r in batch if r.label.endswith("pinv"))
        sel = next(r for r in batch if r.label.endswith("selected"))
        ail = [s for s in ("aileron_left", "aileron_right") if s in ac.surfaces]
        p_ratio = max(pinv.use(s).peak_ratio for s in ail)
        reduction = (max(abs(pinv.use(s).peak_demand_deg) for s in ail)
                     / max(abs(sel.use(s).peak_demand_deg) for s in ail))
        dev = sel.deviation_from(healthy, states)
        flip = simulate(ac, OPPOSITE_SIGN_COMMAND, failed=inp.failed, H="selected",
                        t_final=SIMULATION_T_FINAL, dt=SIMULATION_DT)
        worst_flip = max(flip.limit_use, key=lambda u: u.peak_ratio)
        tables.insert(0, ReportTable(
            "paper_vs_ours", "Paper 1's Fig. 2 claims beside our simulation.",
            ("claim", "paper 1", "aeroftc", "comment"), (
                ("pseudo-inverse law: aileron demand / limit", "about 3×", p_ratio,
                 f"the paper does not print its command; ours is {spec}"),
                ("aileron deflection, pseudo-inverse / selected law", "more than 40×", reduction,
                 "peak aileron demands"),
                ("selected law keeps every surface inside its limits", "yes", sel.within_limits,
                 "in this nose-up manoeuvre"),
                ("… and for a nose-down command", "yes (stated generally)", flip.within_limits,
                 f"{OPPOSITE_SIGN_COMMAND}: {worst_flip.surface} asked for "
                 f"{worst_flip.min_demand_deg:.3g}° (range {worst_flip.lower_deg:g}…"
                 f"{worst_flip.upper_deg:g}°)"),
                ("selected law vs healthy aircraft", "nearly the same; small differences in α "
                 "and θ", "; ".join(f"{s} {dev[s]:.1%}" for s in states),
                 "largest difference relative to the healthy response"),
            )))
        paper_dict = {"pseudo_inverse_aileron_over_limit": "about 3",
                      "aileron_reduction": "more than 40",
                      "selected_within_limits": True,
                      "source": "paper 1, Fig. 2 and the text below Table 1"}
        data.update({"pseudo_inverse_aileron_peak_ratio": p_ratio,
                     "aileron_reduction": reduction,
                     "opposite_sign": {"command": OPPOSITE_SIGN_COMMAND,
                                       "within_limits": flip.within_limits,
                                       "limit_use": [u.to_dict() for u in flip.limit_use]}})
        notes.append("Paper 1 gives neither the command's amplitude nor its shape; the step "
                     f"{spec} (deg, at t = 1 s) is ours. The pseudo-inverse demand scales with "
                     "the amplitude, the reduction factor does not.")
        notes.append("The selected law sends −0.6395 × the stabilizer command to the spoilers, "
                     "whose range is 0…55°: a nose-down command asks them for a negative "
                     "deflection, so the paper's 'inside the limits' holds for one sign only "
                     "(see docs/simulation.md).")
    fig = plots.plot_simulation_comparison(list(batch), states=tuple(states),
                                           surfaces=tuple(shown))
    sel_run = next((r for r in batch if r.label.endswith("selected")), None)
    summ = "; ".join(f"{r.label}: {'inside' if r.within_limits else 'beyond'} the limits"
                     for r in batch[2:]) if len(batch) > 2 else ""
    if sel_run is None:
        summ = "no reconfiguration run"
    return Section(
        id="simulation", title="Simulation: healthy, failed, reconfigured (paper 1, Fig. 2)",
        summary=summ,
        intro=("The aircraft flown through the reconfiguration law under a command on the failed "
               "channel: healthy; failed without reconfiguration (H = I); the pseudo-inverse "
               "law (ξ = 0); the selected approximate law. Paper 1's Fig. 2 shows the healthy, "
               "pseudo-inverse and approximate runs."),
        tables=tuple(tables),
        figures=(ReportFigure("comparison", "Paper 1's Fig. 2: states (left) and surface "
                              "deflections (right, solid actual, dashed demand, shaded beyond "
                              "the limits) of every run.", fig),),
        data=data, paper=paper_dict, notes=tuple(notes))


