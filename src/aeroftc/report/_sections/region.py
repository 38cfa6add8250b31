"""The region section: the stability domain in the gain plane (paper 2, Fig. 3)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    pass
from .._model import Cell, DemoInput, ReportFigure, ReportTable, Section
from ._common import _without_timings, plots_module

REGION_K1 = (0.0, 10.0)
REGION_K2 = (0.0, 50.0)
REGION_N = 41


def _region_section(inp: DemoInput) -> Section:
    from ...regions import stability_region

    loop = inp.loop
    assert loop is not None, "a needs_loop section (the builder skips it without a loop)"
    k1, k2 = (REGION_K1, REGION_K2) if inp.default_loop else _region_ranges(inp.loop_margins)
    reg = stability_region(loop, k1=k1, k2=k2, n=REGION_N,
                           methods=region_methods(loop.n_channels))
    names = reg.channel_names
    rows: list[tuple[Cell, ...]] = [("exact D-decomposition", "—", reg.seconds,
                                     "boundary curves where det(I + diag(k) L(jω)) = 0, one "
                                     "closed-loop pole test per region")]
    for mname, dom in reg.methods.items():
        rows.append((mname, reg.disagreement(mname), dom.seconds, dom.note))
    nominal = reg.is_stable(1.0, 1.0)
    agree = all(reg.disagreement(m) == 0 for m in reg.methods)
    data = _without_timings(reg.to_dict())
    data["nominal_stable"] = nominal
    data["methods_agree"] = agree
    deps = _margin_dependence(loop, names)
    data["margin_dependence"] = {f"{d.channel}_vs_{d.other}": d.to_dict() for d in deps}
    dep_rows = tuple((d.channel, d.other, float(g), bool(st), gm, gmw, pm, da, ma, mdb, dis)
                     for d in deps for g, st, gm, gmw, pm, da, ma, mdb, dis in zip(
                         d.other_gain, d.stable, d.gain_margin, d.gain_margin_frequency,
                         d.phase_margin_deg, d.disk_alpha, d.multiloop_alpha,
                         d.multiloop_gain_margin_db, d.disagreement_db, strict=True))
    figures = [ReportFigure("domain", f"Paper 2's Fig. 3: the stability domain in the plane "
                            f"({names[0]} gain, {names[1]} gain), shaded from the exact "
                            "boundary, with the boundary points each method found on the grid; "
                            "the star is the nominal loop (1, 1).",
                            plots_module().plot_stability_region(reg)),
               ReportFigure("margin_dependence", "Paper 2's conclusion made visible: the gain "
                            "and phase margin of each loop (broken alone, the other closed) "
                            "against the other loop's gain, beside the disk margin of that loop "
                            "alone and of both loops at once.",
                            plots_module().plot_margin_dependence(*deps))]
    dep_notes = [_dependence_note(d) for d in deps]
    return Section(
        id="region", title="Stability domain in the gain plane (paper 2, Fig. 3)",
        summary=(f"{reg.stable.mean():.0%} of the ({names[0]}, {names[1]}) grid stable; every "
                 "method agrees with the exact domain" if agree else
                 "a method disagrees with the exact domain away from the boundary"),
        intro=(f"Paper 2, Fig. 3: the stability domain of the lateral loop in the plane of the "
               f"overall channel gains ({names[0]} on the x axis, {names[1]} on the y axis), "
               "computed by several methods that coincide. Here: exactly by D-decomposition "
               "(the determinant is bilinear in the two gains), and on the grid by each of "
               "paper 2's methods independently."),
        tables=(ReportTable("methods", "Each method against the exact domain: grid points "
                            "farther than one cell from the boundary where it disagrees.",
                            ("method", "disagreements", "seconds", "how"), tuple(rows)),
                ReportTable("margin_dependence", "Margins of one loop against the other "
                            "loop's gain: the classical gain margin (× and its frequency) and "
                            "phase margin of the loop broken alone, its disk margin α alone, "
                            "the simultaneous (multiloop) disk margin α and its gain margin, "
                            "and how far the classical gain margin overstates it.",
                            ("loop", "other loop", "other gain", "stable", "gain margin ×",
                             "ω (rad/s)", "phase margin (deg)", "disk α alone",
                             "disk α both", "both: gain margin (dB)", "overstatement (dB)"),
                            dep_rows),
                ReportTable("grid", f"The exact domain: 1 = stable, rows {names[0]} gain "
                            f"(k1), columns {names[1]} gain (k2).",
                            ("k1 \\ k2", *[f"{v:g}" for v in reg.k2]),
                            tuple((float(k), *[int(s) for s in row])
                                  for k, row in zip(reg.k1, reg.stable, strict=True)),
                            show=False),
                ReportTable("boundary", "the exact boundary curves as drawn",
                            ("curve", "kind", "k1", "k2", "omega (rad/s)"),
                            tuple((i, c.kind, float(a), float(b), float(w))
                                  for i, c in enumerate(reg.boundary)
                                  for a, b, w in zip(c.k1, c.k2, c.omega, strict=True)),
                            show=False)),
        figures=tuple(figures), data=data,
        notes=("Paper 2 prints the figure but no numbers (nor its plant or gains): ours is the "
               "same construction on aeroftc's lateral example; its claim that every method "
               "gives the same domain is what the table checks.",
               f"Grid {REGION_N} × {REGION_N} over {names[0]} gain {k1[0]:g}…"
               f"{k1[1]:g}, {names[1]} gain {k2[0]:g}…{k2[1]:g} (modest, "
               f"for a quick report; aeroftc.stability_region takes any grid). Nominal gains "
               f"(1, 1): {'stable' if nominal else 'unstable'}.",
               *(("The built-in loop is aeroftc's cross-coupled lateral design "
                  "(aeroftc.lateral_example(), a full 2 × 4 D as paper 2's eq. 2); the "
                  "diagonal design, lateral_example(coupled=False), has a nearly "
                  "rectangular domain.",) if inp.default_loop else ()),
               *dep_notes))


#: Points of each margin-against-the-other-gain sweep of the region section.
REGION_MARGIN_POINTS = 9


def region_methods(n_channels: int) -> tuple[str, ...]:
    """Paper 2's methods the region section runs beside the exact domain: all of them (about
    4 s for the lateral loop at 41 × 41); the characteristic loci only for two channels (with
    more they are computed per grid point and frequency, slowly)."""
    from ...regions import METHODS

    return tuple(m for m in METHODS if n_channels == 2 or m != "characteristic_loci")


def _margin_dependence(loop: Any, names: Sequence[str]) -> tuple[Any, Any]:
    from ...regions import margin_dependence

    return (margin_dependence(loop, names[0], names[1], n=REGION_MARGIN_POINTS),
            margin_dependence(loop, names[1], names[0], n=REGION_MARGIN_POINTS))


def _dependence_note(d: Any) -> str:
    g = d.gain_margin[d.stable & np.isfinite(d.gain_margin)]
    if g.size == 0:
        return f"The {d.channel} loop has no finite gain margin on the sweep of the {d.other} gain."
    text = (f"The {d.channel} loop's gain margin (the {d.other} loop closed) ranges over "
            f"×{g.min():.3g}…×{g.max():.3g} as the {d.other} gain goes from "
            f"{d.other_gain[0]:.3g} to {d.other_gain[-1]:.3g}: no constant of the design "
            "(paper 2's conclusion).")
    if d.worst >= 0:
        w = d.worst
        text += (f" The classical margin and the simultaneous disk margin disagree most at "
                 f"{d.other} gain {d.other_gain[w]:.3g}: ×{d.gain_margin[w]:.3g} "
                 f"({20 * math.log10(d.gain_margin[w]):.1f} dB) one loop at a time against "
                 f"{d.multiloop_gain_margin_db[w]:.1f} dB with both loops perturbed at once.")
    return text


def _region_ranges(lm: Any) -> tuple[tuple[float, float], tuple[float, float]]:
    """Gain ranges for a user's loop: 0 to 1.5 × each of the first two channels' gain margin
    (one loop at a time, ``lm``), at least 0…3 — so the boundary is in the picture."""
    out = []
    for c in lm.channels[:2]:
        gm = c.gain_margin
        out.append((0.0, float(f"{max(3.0, 1.5 * gm):.2g}") if np.isfinite(gm) else 3.0))
    if len(out) < 2:
        from ...errors import LoopError

        raise LoopError(f"the loop has {len(out)} channel; a gain plane needs two")
    return out[0], out[1]


