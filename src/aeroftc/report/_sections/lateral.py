"""The lateral section: paper 2's loop by every method."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    pass
from .._model import Cell, DemoInput, ReportFigure, ReportTable, Section
from ._common import _state_cut_note, plots_module


def _lateral_section(inp: DemoInput) -> Section:
    from ... import stability as methods

    loop = inp.loop
    assert loop is not None, "a needs_loop section (the builder skips it without a loop)"
    disc = bool(loop.is_discrete)
    poles = methods.closed_loop_poles(loop)
    ol = loop.open_loop_poles()
    abscissa = float(np.max(np.abs(poles))) if disc else float(np.max(poles.real))
    by_poles = methods.is_stable(loop, "poles")
    rd = methods.return_difference(loop)
    lm = inp.loop_margins
    cl = methods.characteristic_loci(loop)
    oc = methods.output_cut(loop)
    from ...regions import state_cut_reading

    scr = state_cut_reading(loop)
    crit = "largest |z|" if disc else "largest Re s"
    names = list(loop.channel_names)
    verdicts: list[tuple[Cell, ...]] = [
        ("closed-loop poles (ground truth, Padé delays)", by_poles, f"{crit} = {abscissa:.4g}"),
        ("return difference det(I + L) (paper 2, eqs. 3–6)", rd.stable,
         f"{rd.open_loop_unstable} unstable open-loop poles, {rd.encirclements} encirclements, "
         f"min |det(I + L)| = {rd.min_distance:.3g}"),
        ("one loop at a time, others closed (eqs. 7, 9–12)", lm.stable,
         "; ".join(f"{c.name}: closed-loop unstable {c.closed_loop_unstable}" for c in lm)),
        ("characteristic loci λ_i(L) (eq. 13)", cl.stable,
         f"locus {names[cl.deciding] if cl.deciding < len(names) else cl.deciding} decides; "
         f"a common gain × {cl.deciding_gain:.4g} puts it through −1"),
        ("cut at the plant outputs, P K (W^y = W D)", oc.stable,
         f"{oc.extra_zeros} extra zero eigenvalues (|λ| ≤ {oc.extra_max:.1e}); "
         + ("same verdict as the input cut" if oc.stable == by_poles else
            "a DIFFERENT verdict from the poles")),
    ]
    mrows = tuple((c.name, c.gain_margin, c.lower_gain_margin, c.phase_margin_deg,
                   c.delay_margin_s, c.stability_margin) for c in lm)
    agree = len({by_poles, rd.stable, lm.stable, cl.stable, oc.stable}) == 1
    data: dict[str, Any] = {
        "channels": names, "delay_s": loop.delay,
        "discrete": disc, "closed_loop_poles_real": poles.real,
        "closed_loop_poles_imag": poles.imag, "open_loop_poles_real": ol.real,
        "open_loop_poles_imag": ol.imag, "stable_by_poles": by_poles,
        "spectral_abscissa": abscissa,
        "return_difference": rd.to_dict(), "loop_margins": lm.to_dict(),
        "characteristic_loci": cl.to_dict(), "output_cut": oc.to_dict(),
        "state_cut_reading": scr.to_dict(),
        "methods_agree": agree,
    }
    data["curves"] = {
        "return_difference": {"omega": rd.omega, "det_real": rd.det.real,
                              "det_imag": rd.det.imag},
        "characteristic_loci": {"omega": cl.omega, "loci_real": cl.loci.real,
                                "loci_imag": cl.loci.imag},
        "loop_at_a_time": {c.name: {"omega": c.omega, "real": c.response.real,
                                    "imag": c.response.imag} for c in lm},
    }
    curve_tables = [
        ReportTable("return_difference_curve", "det(I + L(jω)) as drawn",
                    ("omega", "re", "im"),
                    tuple((float(w), float(z.real), float(z.imag))
                          for w, z in zip(rd.omega, rd.det, strict=True)), show=False),
        ReportTable("loci_curve", "characteristic loci λ_i(L(jω)) as drawn",
                    ("omega", *[f"{part}_{k + 1}" for k in range(cl.loci.shape[0])
                                for part in ("re", "im")]),
                    tuple((float(w), *[float(v) for z in cl.loci[:, i]
                                       for v in (z.real, z.imag)])
                          for i, w in enumerate(cl.omega)), show=False),
        *[ReportTable(f"broken_loop_{c.name}", f"l_{c.name}(jω), the loop broken at {c.name}, "
                      "as drawn", ("omega", "re", "im"),
                      tuple((float(w), float(z.real), float(z.imag))
                            for w, z in zip(c.omega, c.response, strict=True)), show=False)
          for c in lm],
    ]
    pm = plots_module()
    figures = (
        ReportFigure("loop_margins", "One loop broken at a time, the other closed (paper 2, "
                     "method 2): Bode plots with the gain and phase margins.",
                     pm.plot_loop_margins(lm)),
        ReportFigure("return_difference", "Nyquist plot of det(I + L(jω)) (paper 2's "
                     "det(E − W^u), eqs. 3–4): the encirclements of the origin decide.",
                     pm.plot_return_difference(rd)),
        ReportFigure("characteristic_loci", "Characteristic loci λ_i(L(jω)) (paper 2, eq. 13) "
                     "near −1; paper 2 plots −λ_i against +1.", pm.plot_characteristic_loci(cl)),
    )
    gm_min = min(c.gain_margin for c in lm)
    notes = [
        "Paper 2 prints no plant numbers or gains: the plant is paper 1's lateral block and the "
        "gains, actuator lags and delay are ours (aeroftc.lateral_example); its claim is that "
        "every method gives the same boundary — "
        + ("here every method gives the same verdict." if agree else
           "here the methods do NOT all agree: see report.json."),
        _state_cut_note(scr),
        f"One loop at a time the smallest gain margin is ×{gm_min:.4g}; the characteristic loci "
        f"put a common gain on both channels: ×{cl.deciding_gain:.4g}. Single-loop margins "
        "answer a different question than the multi-loop boundary in the gain plane (paper 2's "
        "conclusion, Fig. 3).",
    ]
    return Section(
        id="lateral", title="Lateral loop stability by every method (paper 2)",
        summary=(f"{'stable' if by_poles else 'unstable'} by all "
                 f"{len(verdicts)} methods" if agree else "the methods disagree"),
        intro=("Paper 2's lateral loop: outputs β, ω_y, ω_x, γ; inputs rudder and aileron; the "
               "sideslip and roll-rate integral laws with a computing delay. aeroftc writes the "
               "loop in negative feedback, L = K P broken at the plant inputs, closed loop stable "
               "iff det(I + L) has the right Nyquist count; paper 2 writes W^u = −L and the "
               "boundary det(E − W^u) = 0. Each method of paper 2, section 1, and the closed-loop "
               "poles as the ground truth."),
        tables=(ReportTable("verdicts", "The closed loop's stability by every method.",
                            ("method", "stable", "evidence"), tuple(verdicts)),
                ReportTable("loop_margins", "Classical margins of each loop broken alone, the "
                            "other closed (paper 2, method 2).",
                            ("channel", "gain margin ×", "lower gain margin ×",
                             "phase margin (deg)", "delay margin (s)", "min |1 + l_i|"),
                            mrows), *curve_tables),
        figures=figures, data=data, notes=tuple(notes))


