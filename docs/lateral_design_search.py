"""The search behind ``aeroftc.loop.LATERAL_COUPLED_DESIGN`` (docs/stability.md, issue 17).

Uniform random draws of the ten free values (numpy seed 2); a draw is admissible when the
closed loop is stable with its slowest pole left of −0.05 1/s, every complex mode below 15 rad/s
has ζ ≥ 0.6, and each loop at a time has gain margin in [3, 300] and phase margin ≥ 45°. For the
admissible ones the R_aileron (R_rudder) boundary is measured by bisection on the closed-loop
poles at five values of the other gain, and its relative variation printed.  The design shipped
is draw 71 (ζ = 0.77, K_a,β = 1.98), rounded to one or two digits.  ``PYTHONPATH=src python
docs/lateral_design_search.py [draws]`` (a few minutes per thousand draws).
"""

from __future__ import annotations

import sys

import numpy as np

from aeroftc.loop import LATERAL_COUPLED_DESIGN, Loop, _lateral_coupled_controller, _lateral_parts
from aeroftc.stability import closed_loop_poles, loop_margins

P, _ = _lateral_parts(LATERAL_COUPLED_DESIGN)


def loop(d: dict[str, float], rr: float = 1.0, ra: float = 1.0) -> Loop:
    return Loop(P, _lateral_coupled_controller(d), delay=[0.03, 0.03],
                names=["rudder", "aileron"]).with_gains([rr, ra])


def stable(d: dict[str, float], rr: float, ra: float) -> bool:
    return bool(closed_loop_poles(loop(d, rr, ra)).real.max() < 0)


def critical(d: dict[str, float], fixed: float, which: str) -> float:
    f = (lambda x: stable(d, fixed, x)) if which == "aileron" else (lambda x: stable(d, x, fixed))
    if not f(1.0):
        return float("nan")
    x = 1.0
    while f(x * 1.25):
        x *= 1.25
        if x > 400:
            return float("inf")
    lo, hi = x, 1.25 * x
    for _ in range(30):
        c = 0.5 * (lo + hi)
        lo, hi = (c, hi) if f(c) else (lo, c)
    return 0.5 * (lo + hi)


def main(draws: int) -> None:
    rng = np.random.default_rng(2)
    for i in range(draws):
        d = dict(LATERAL_COUPLED_DESIGN,
                 K_p_beta=rng.uniform(-3, 0), K_d_beta=rng.uniform(-2, 0),
                 K_i_beta=rng.uniform(-1.5, 0), K_r_omega_y=rng.uniform(-3, 0),
                 T_w_omega_y_s=float(rng.choice([1.0, 2.0, 3.0])),
                 K_r_omega_x=rng.uniform(-1.5, 1.5), K_r_gamma=rng.uniform(-1.5, 1.5),
                 K_p_omega_x=rng.uniform(0.3, 3), K_i_omega_x=rng.uniform(0.2, 2),
                 K_a_beta=rng.uniform(-3, 3))
        p = closed_loop_poles(loop(d))
        slow = p[(np.abs(p) < 15) & (np.abs(p.imag) > 1e-6)]
        zeta = float((-slow.real / np.abs(slow)).min()) if slow.size else 1.0
        if p.real.max() >= -0.05 or zeta < 0.6:
            continue
        lm = loop_margins(loop(d))
        gm = [c.gain_margin for c in lm]
        pm = [abs(c.phase_margin_deg) for c in lm]
        if not lm.stable or min(gm) < 3 or max(gm) > 300 or min(pm) < 45:
            continue
        ra = [critical(d, r, "aileron") for r in np.linspace(0.2, 0.85 * gm[0], 5)]
        rr = [critical(d, r, "rudder") for r in np.linspace(0.2, 0.85 * gm[1], 5)]
        va = (np.nanmax(ra) - np.nanmin(ra)) / np.nanmax(ra)
        vr = (np.nanmax(rr) - np.nanmin(rr)) / np.nanmax(rr)
        print(f"draw {i}: zeta {zeta:.2f}, GM {gm[0]:.3g}/{gm[1]:.3g}, PM {pm[0]:.3g}/{pm[1]:.3g},"
              f" boundary variation {va:.2f}/{vr:.2f}:",
              {k: round(v, 2) for k, v in d.items() if k.startswith(("K_", "T_w"))}, flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
