"""The JSBSim section: a real aircraft (the 737)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...reconfiguration import reconfigure

if TYPE_CHECKING:
    pass
from .._model import Cell, DemoInput, ReportFigure, ReportTable, Section

# -- A real aircraft (JSBSim), issue 14 -------------------------------------------------------
#: The JSBSim case of the report: 737 at cruise, rudder failed, a right turn.
JSBSIM_CASE: dict[str, Any] = {"aircraft": "737", "altitude_ft": 30000.0, "mach": 0.78}
JSBSIM_TURN = ("aileron:pulse:4:2@1,aileron:pulse:-4:2@21,rudder:pulse:-1:2@1,"
               "rudder:pulse:1:2@21")
JSBSIM_T_FINAL = 30.0


def _jsbsim_section(inp: DemoInput) -> Section:
    """The 737 from JSBSim: modes, effectiveness, the rudder-failure family, linear vs JSBSim."""
    title = "A real aircraft (JSBSim)"
    if not inp.builtin:
        return Section(id="jsbsim", title=title, skipped=(
            "the JSBSim case study runs with the built-in demo (aeroftc demo without "
            "--model); for your aircraft use aeroftc model --jsbsim and simulate --nonlinear"))
    try:
        import jsbsim  # noqa: F401
    except ImportError:
        return Section(id="jsbsim", title=title, skipped="the jsbsim package is not installed "
                       "(pip install jsbsim)")
    from ... import plots
    from ...constrained import failure_envelope, reconfigure_within_limits
    from ...jsbsim_model import effector_units, from_jsbsim
    from ...modes import flight_modes
    from ...simulation import simulate

    ac = from_jsbsim(**JSBSIM_CASE)
    aug = from_jsbsim(**JSBSIM_CASE, augmented=True)
    bare_modes, aug_modes = flight_modes(ac), flight_modes(aug)
    mode_rows = tuple((m.name, f"{m.eigenvalue.real:.4f}{m.eigenvalue.imag:+.4f}j",
                       m.frequency_rad_s, m.damping,
                       m.period_s if m.oscillatory else m.time_constant_s,
                       aug_modes[m.name].damping if aug_modes.get(m.name) else None)
                      for m in bare_modes.modes)
    rows_B: list[tuple[Cell, ...]] = []
    units = effector_units(ac)
    for k, name in enumerate(ac.surfaces):
        unit = units[name]
        rows_B.append((name, unit, float(ac.lower_deg[k]), float(ac.upper_deg[k]),
                       *[float(ac.B[ac.state_index(s), k]) for s in ("V", "alpha", "q", "p",
                                                                      "r")]))
    rec = reconfigure(ac, "rudder")
    ia, i0, i1, ir = (ac.surface_index(s) for s in ("aileron", "throttle_0", "throttle_1",
                                                    "rudder"))
    fam = tuple((st.xi, st.mu, st.eps, st.admissible, float(st.H[ia, ir]), float(st.H[i0, ir]),
                 float(st.H[i1, ir]),
                 float(st.worst_case.ratio.max()))  # type: ignore[union-attr]  # the model has limits
                for st in rec.steps)
    env = failure_envelope(ac, "rudder", 0.5, failed_fraction=0.25)
    law = reconfigure_within_limits(ac, "rudder", envelope=env)
    runs = [simulate(ac, JSBSIM_TURN, t_final=JSBSIM_T_FINAL, label="healthy")]
    for eng in ("linear", "jsbsim"):
        runs.append(simulate(ac, JSBSIM_TURN, failed="rudder", H=law, t_final=JSBSIM_T_FINAL,
                             engine=eng, label="rudder failed, law inside the limits"))
    dev = runs[2].deviation_from(runs[1], ("beta", "phi", "p", "r"))
    run_rows = tuple((r.label, float(np.max(r.state("phi"))),
                      float(np.max(np.abs(r.state("beta")))), r.within_limits) for r in runs)
    fig_family = plots.plot_power_error(rec)
    fig_overlay = plots.plot_simulation_comparison(
        runs, states=("beta", "phi", "r"), surfaces=("aileron", "throttle_0", "throttle_1"),
        title="737 FL300 M0.78, rudder failed: a right turn, linear and JSBSim")
    worst = max(dev.values())
    return Section(
        id="jsbsim", title=title,
        summary=(f"737 FL300 M0.78 bare: Dutch roll ζ {bare_modes['Dutch roll'].damping:.3f}; "
                 f"rudder failure, law inside the limits: linear vs JSBSim within {worst:.1%}"),
        intro=("JSBSim's 737 (the jsbsim package's model) trimmed at 30,000 ft, Mach 0.78 and "
               "linearised per effector by aeroftc.from_jsbsim: the bare airframe (the file's "
               "yaw damper removed), states V (m/s), α, θ, β, φ (deg), q, p, r (deg/s), one "
               "column of B per surface the aerodynamics distinguishes and per engine "
               "throttle (%), limits = travel left around trim.\n\nThe rudder fails; paper 1's "
               "family maps its command onto the aileron and differential thrust, and the "
               "least-error law inside the limits (rudder command ±25 % of its travel, the "
               "rest ±50 %) is flown on the linear model and on JSBSim itself from the same "
               "trim (aeroftc.simulate(..., engine=\"jsbsim\")) in a right turn."),
        tables=(
            ReportTable("modes", "Modes identified from the eigenvectors (bare airframe; last "
                        "column: damping with the file's yaw damper).",
                        ("mode", "eigenvalue (1/s)", "ωn (rad/s)", "ζ", "period or τ (s)",
                         "ζ augmented"), mode_rows),
            ReportTable("effectiveness", "Effectiveness matrix: the rows of B for V', α', q', "
                        "p', r' per unit of each effector, and its travel around trim.",
                        ("effector", "unit", "lower", "upper", "V'", "α'", "q'", "p'", "r'"),
                        tuple(rows_B)),
            ReportTable("family", "Paper 1's family for the rudder failure: per degree of "
                        "rudder command, the aileron (deg) and throttles (%) of H; worst "
                        "demand / limit over the full command envelope.",
                        ("ξ", "μ", "ε", "admissible", "aileron", "throttle_0", "throttle_1",
                         "worst demand / limit"), fam),
            ReportTable("runs", "The turn: largest bank and sideslip, inside the limits?",
                        ("run", "max φ (deg)", "max |β| (deg)", "inside limits"), run_rows),
        ),
        figures=(ReportFigure("family", "Power and error of the rudder-failure family.",
                              fig_family),
                 ReportFigure("overlay", "Healthy (linear), and the reconfigured aircraft on "
                              "the linear model and on JSBSim: states (left), aileron and "
                              "throttle demands and positions (right).", fig_overlay)),
        data={"condition": JSBSIM_CASE, "source": ac.source, "modes": bare_modes.to_dict(),
              "modes_augmented": aug_modes.to_dict(), "B": ac.B, "surfaces": list(ac.surfaces),
              "law_H_rudder_column": law.H[:, ir], "command": JSBSIM_TURN,
              "linear_vs_jsbsim": dev},
        notes=("At cruise the throttles sit at 94 % with 5.8 % of travel left: the exact law "
               "needs 22 % differential throttle per degree of rudder, so the rudder's yaw is "
               "out of reach and the reconfigured aircraft turns on the aileron (docs/jsbsim.md).",
               "Linear vs JSBSim: max |x − x_linear| / max |x_linear| over the run, per state: "
               + ", ".join(f"{k} {v:.1%}" for k, v in dev.items()) + "."))


