"""The front section: the power-error front and the law inside the limits."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ...constrained import ConstrainedReconfiguration
from .._model import Cell, DemoInput, ReportFigure, ReportTable, Section

FRONT_CURVE_POINTS = 400
CONSTRAINED_ENVELOPES = (1.0, 0.5, 0.25)


def _front_section(inp: DemoInput) -> Section:
    from ... import plots
    from ...constrained import failure_envelope, reconfigure_within_limits
    from ...front import pareto_front
    from ...reconfiguration import worst_case_deflection

    ac = inp.aircraft
    rec = inp.reconfiguration
    front = pareto_front(ac, inp.failed)
    frows, fdata = [], []
    for s in rec.distinct_steps():
        law = front.at_power(s.mu)
        frows.append((s.xi, s.mu, s.eps, law.eps, s.within_limits,
                      None if law.worst_case is None else law.worst_case.within_limits))
        fdata.append({"xi": s.xi, "mu": s.mu, "step_eps": s.eps, "front_eps": law.eps,
                      "front_mu": law.mu, "front_lambda": law.lam,
                      "front_within_limits": None if law.worst_case is None
                      else law.worst_case.within_limits})
    crows: list[tuple[Cell, ...]] = []
    cdata: list[dict[str, Any]] = []
    claws: list[ConstrainedReconfiguration | None] = []
    lims = ac.limits_deg
    for h in CONSTRAINED_ENVELOPES:
        env = failure_envelope(ac, inp.failed, h)
        try:
            c = reconfigure_within_limits(ac, inp.failed, envelope=env)
        except ValueError as exc:
            crows.append((h, None, None, None, None, f"no law: {exc}"))
            cdata.append({"healthy_fraction": h, "error": str(exc)})
            claws.append(None)
            continue
        claws.append(c)
        sel_wc = (None if rec.selected is None
                  else worst_case_deflection(rec.selected.H, env, lims))
        crows.append((h, c.mu, c.eps, c.within_limits,
                      None if sel_wc is None else sel_wc.within_limits, f"{c.solver}, {c.status}"))
        cdata.append({"healthy_fraction": h, "mu": c.mu, "eps": c.eps,
                      "within_limits": c.within_limits,
                      "worst_case_ratio": c.worst_case.worst_ratio,
                      "solver": c.solver, "status": c.status, "H": c.H,
                      "selected_law_within_limits": None if sel_wc is None
                      else sel_wc.within_limits})
    extra = [(f"inside limits, healthy × {d['healthy_fraction']:g}", law)
             for d, law in zip(cdata, claws, strict=True) if law is not None]
    figures = [ReportFigure("front", "The exact power–error front ε*(μ) with paper 1's discrete "
                            "laws on or above it, and the least-error laws inside the limits.",
                            plots.plot_front(front, rec, laws=extra))]
    curve_mu, curve_eps = front.curve(FRONT_CURVE_POINTS)
    sel = rec.selected
    summ = (f"at the selected law's power the front's error is {front.at_power(sel.mu).eps:.4g} "
            f"(truncated law ξ = {sel.xi}: {sel.eps:.4g})" if sel else "no admissible law")
    return Section(
        id="front", title="Beyond paper 1: the power–error front and the law inside the limits",
        summary=summ,
        intro=("Paper 1's authors leave for future work continuous control of power against "
               "error and exact admissible regions. The front ε*(μ) is the smallest error of any "
               "law with power ≤ μ (Tikhonov filter factors on the SVD of B_f); paper 1's "
               "truncated laws lie on or above it. The constrained optimum is the law of least "
               "error whose surfaces stay inside their limits for every command of an envelope: "
               "the failed channel over its whole travel, the healthy channels over the given "
               "fraction of theirs (a convex QP)."),
        tables=(ReportTable("front_vs_steps", "Each distinct law of paper 1's family beside the "
                            "front's law of the same power.",
                            ("ξ", "μ", "ε of the truncated law", "ε on the front",
                             "truncated law inside limits", "front law inside limits"),
                            tuple(frows)),
                ReportTable("within_limits", "The least-error law inside the limits, by "
                            "envelope (fraction of each healthy channel's travel commanded at "
                            "once), and whether the paper's selected law stays inside there.",
                            ("healthy fraction", "μ", "ε", "inside limits",
                             "selected law inside limits", "solver"), tuple(crows)),
                ReportTable("curve", "the front ε*(μ) as drawn", ("mu", "eps"),
                            tuple(zip(curve_mu.tolist(), curve_eps.tolist(), strict=True)),
                            show=False)),
        figures=tuple(figures),
        data={"front": {"eps_floor": front.eps_floor, "mu_pinv": front.mu_pinv,
                        "eps_zero": front.eps_zero, "laws": fdata,
                        "curve": {"mu": curve_mu, "eps": curve_eps}},
              "within_limits": cdata},
        notes=("Beyond the paper: paper 1 prints no front and no constrained law.",))


