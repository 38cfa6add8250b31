"""Figures and numbers of issue 17 (docs/stability.md, docs/regions.md): the diagonal and the
cross-coupled lateral example side by side, and each loop's margins against the other loop's
gain.  ``PYTHONPATH=src python docs/lateral_figures.py`` (about a minute)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import aeroftc
from aeroftc import plots, regions
from aeroftc.margins import disk_margins
from aeroftc.stability import closed_loop_poles, loop_margins

IMG = Path(__file__).resolve().parent / "img"
N_GRID = 61
N_SWEEP = 25


def _poles(loop: aeroftc.Loop) -> None:
    p = closed_loop_poles(loop, pade_order=12)
    p = p[(np.abs(p) < 40) & (p.imag >= 0)]
    for x in sorted(p, key=lambda z: -z.real):
        zeta = -x.real / abs(x)
        print(f"    {x.real:8.3f} {x.imag:+7.3f}j   zeta {zeta:.2f}")


def main() -> None:
    IMG.mkdir(exist_ok=True)
    fig, axes = plots.new_figure(ncols=2, figsize=(12.0, 5.0))
    for ax, coupled in zip(axes, (False, True), strict=True):
        loop = aeroftc.lateral_example(coupled=coupled)
        reg = aeroftc.stability_region(loop, k1=(0, 8), k2=(0, 50), n=N_GRID,
                                       channels=("rudder", "aileron"), methods=regions.METHODS)
        plots.plot_stability_region(reg, ax=ax)
        ax.set_title(("cross-coupled laws, lateral_example()" if coupled else
                      "diagonal laws, lateral_example(coupled=False)")
                     + f": every method, {N_GRID} × {N_GRID}", fontsize=10)
        print(f"coupled={coupled}: disagreements beyond one cell",
              {m: reg.disagreement(m) for m in reg.methods}, "unresolved", reg.unresolved)
        print("  closed-loop poles below 40 rad/s:")
        _poles(loop)
        for c in loop_margins(loop):
            print(f"  {c.name}: GM {c.gain_margin:.4g} ({20 * math.log10(c.gain_margin):.1f} dB)"
                  f" at {c.gain_margin_frequency:.3g} rad/s, PM {c.phase_margin_deg:.3g} deg at "
                  f"{c.phase_margin_frequency:.3g} rad/s, delay margin {c.delay_margin_s:.3g} s")
        dm = disk_margins(loop)
        print("  disk:", [(d.channels, round(d.alpha, 3), round(d.gain_margin_db, 2),
                           round(d.phase_margin_deg, 1)) for d in dm.loop_at_a_time],
              "both", round(dm.multiloop.alpha, 4), round(dm.multiloop.gain_margin_db, 2),
              round(dm.multiloop.phase_margin_deg, 1))
    fig.savefig(IMG / "regions_lateral_side_by_side.png", dpi=110)
    loop = aeroftc.lateral_example()
    deps = (regions.margin_dependence(loop, "rudder", "aileron", n=N_SWEEP),
            regions.margin_dependence(loop, "aileron", "rudder", n=N_SWEEP))
    plots.plot_margin_dependence(*deps).savefig(IMG / "margin_dependence_lateral.png", dpi=110)
    for d in deps:
        print(f"\n| {d.other} gain | {d.channel} GM × | ω (rad/s) | PM (deg) | disk α "
              f"{d.channel} alone | disk α both | both: GM (dB) | classical − both (dB) |")
        print("|---:|---:|---:|---:|---:|---:|---:|---:|")
        for i in range(0, d.other_gain.size, 3):
            print(f"| {d.other_gain[i]:.3g} | {d.gain_margin[i]:.4g} | "
                  f"{d.gain_margin_frequency[i]:.3g} | {d.phase_margin_deg[i]:.3g} | "
                  f"{d.disk_alpha[i]:.3g} | {d.multiloop_alpha[i]:.3g} | "
                  f"{d.multiloop_gain_margin_db[i]:.2f} | {d.disagreement_db[i]:.1f} |")
        w = d.worst
        print(f"worst: {d.other} gain {d.other_gain[w]:.4g}: GM {d.gain_margin[w]:.4g} "
              f"({20 * math.log10(d.gain_margin[w]):.2f} dB) vs both "
              f"{d.multiloop_gain_margin_db[w]:.2f} dB, gap {d.disagreement_db[w]:.2f} dB; "
              f"PM {d.phase_margin_deg[w]:.3g} vs "
              f"{d.multiloop_phase_margin_deg[w]:.3g}")
    r = regions.state_cut_reading(loop)
    print("\nstate cut:", r, "naive gains min/median", r.naive_gains.min(),
          np.median(r.naive_gains), "freq range", r.naive_frequencies.min(),
          r.naive_frequencies.max(), "det_error", r.det_error, "rank", r.rank_ratio.max())
    for coupled in (False, True):
        lp = aeroftc.lateral_example(coupled=coupled)
        print("coupled", coupled, "state cut", regions.state_cut_reading(lp))
    print("wrote", IMG / "regions_lateral_side_by_side.png", IMG / "margin_dependence_lateral.png")


if __name__ == "__main__":
    main()
