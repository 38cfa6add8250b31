"""The closed-loop section: the reconfigured aircraft with its controller."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    pass
from .._model import DemoInput, ReportFigure, ReportTable, Section
from ._common import plots_module


def _closed_loop_section(inp: DemoInput) -> Section:
    from ...closed_loop import airliner_controller, reconfigured_cases

    # paper 1's case: the pitch damper acts through the stabilizer channel, so the failure cuts
    # it unless the reconfiguration moves that channel to the healthy surfaces
    pitch = "stabilizer" if inp.paper1_case else "elevator"
    law = airliner_controller(inp.aircraft, pitch_surface=pitch)
    study = reconfigured_cases(inp.aircraft, inp.failed, law)
    rows = []
    chans = ([] if study.cases[0].disk is None
             else [d.channels[0] for d in study.cases[0].disk.loop_at_a_time])
    for c in study.cases:
        dm = c.disk
        rows.append((c.label, c.xi, c.mu, c.eps, c.stable, c.spectral_abscissa,
                     *([d.alpha for d in dm.loop_at_a_time] if dm is not None
                       else [None] * len(chans)),
                     None if dm is None else dm.multiloop.alpha,
                     None if dm is None else dm.multiloop.gain_range[0],
                     None if dm is None else dm.multiloop.gain_range[1],
                     None if dm is None else dm.multiloop.phase_margin_deg))
    healthy = study.cases[0]
    same = all(np.allclose(np.sort_complex(c.poles), np.sort_complex(healthy.poles))
               for c in study.cases)
    notes = [f"The controller (aeroftc.airliner_controller(pitch_surface={pitch!r}): paper 2's "
             f"lateral law plus a pitch damper through the {pitch} channel; gains ours, paper 1 "
             "prints no law) acts through u_p = H u, so the loop sees the reconfigured "
             "effectiveness B_f H."]
    unstable = [c.label for c in study.cases if not c.stable]
    if unstable:
        why = (" (here the pitch damper, and the printed model's phugoid is slightly "
               "unstable)" if pitch == "stabilizer" else "")
        notes.append("Unstable: " + ", ".join(unstable) + ". Without reconfiguration the "
                     f"feedback through the failed channel is lost{why}; a reconfiguration law "
                     "gives that channel back to the healthy surfaces.")
    if same:
        notes.append("Every case has the same closed-loop poles: the law never commands the "
                     "failed channel, so redistributing that channel's command (the only column "
                     "of H that changes) leaves the loop as it is. Reconfiguration matters here "
                     "for the pilot's commands — see the simulation section.")
    fig = plots_module().plot_reconfigured(study)
    n_stable = sum(c.stable for c in study.cases)
    return Section(
        id="closed_loop", title="The reconfigured aircraft in closed loop (paper 1 × paper 2)",
        summary=f"{n_stable} of {len(study.cases)} closed loops stable; multiloop disk margin "
                + ", ".join(f"{c.label} {c.disk.multiloop.alpha:.3g}" for c in study.cases
                            if c.disk is not None),
        intro=("Paper 1 reconfigures the effectiveness but never closes the loop; paper 2 "
               "analyses loops but not failures. Here a flight law is closed around the "
               "aircraft through each reconfiguration law — healthy, failed without "
               "reconfiguration, pseudo-inverse, selected — and each closed loop's poles and "
               "multiloop disk margin are computed."),
        tables=(ReportTable("cases", "Each closed loop: the law H, its power and error, "
                            "stability, the disk margin of each law channel alone and of all "
                            "at once (the gain range and phase variation it tolerates).",
                            ("case", "ξ", "μ", "ε", "stable", "largest Re s",
                             *[f"α {ch} alone" for ch in chans], "α all at once",
                             "gain min ×", "gain max ×", "phase ± (deg)"), tuple(rows)),),
        figures=(ReportFigure("disk_margins", "Disk margins of every closed loop: each law "
                              "channel alone and all at once.", fig),),
        data=study.to_dict(), notes=tuple(notes))


