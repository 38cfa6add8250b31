"""Benchmark: the stability domain of paper 2's lateral loop on a 201 × 201 gain grid.

aeroftc's exact D-decomposition (one pole test per region) against what a user
would otherwise write: build the closed loop with python-control
(``control.feedback``) at every grid point and look at its poles.  Also times
each of paper 2's methods, checks that every mask agrees with the
python-control one farther than one cell from the exact boundary, and writes
the figures of docs/regions.md.

Run:  python benchmarks/bench_regions.py [--n 201] [--no-figures]
"""

from __future__ import annotations

try:                       # pins the BLAS threads before numpy loads (see _harness.py)
    from . import _harness as H  # noqa: F401
except ImportError:
    import _harness as H  # noqa: F401

import argparse
import os
import platform
import time
from pathlib import Path

import control
import numpy as np

import aeroftc
from aeroftc import regions
from aeroftc.plots import plot_stability_region

ROOT = Path(__file__).resolve().parents[1]
K1, K2 = (0.0, 8.0), (0.0, 50.0)       # R_rudder (x axis), R_aileron


def python_control_mask(loop: aeroftc.Loop, g1: np.ndarray, g2: np.ndarray) -> np.ndarray:
    """Closed loop by control.feedback at every grid point, stable iff all poles in the LHP."""
    sys = loop.state_space().to_control()              # delays by Padé (order 8)
    out = np.zeros((g1.size, g2.size), bool)
    for i, x in enumerate(g1):
        for j, y in enumerate(g2):
            p = control.feedback(sys, np.diag([x, y])).poles()
            tol = 1e-10 * max(1.0, float(np.abs(p).max()))
            out[i, j] = bool(np.all(p.real < -tol))
    return out


def dense_count(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, x: np.ndarray,
                y: np.ndarray, step: int) -> np.ndarray:
    """What one writes without the crossing count: Σ angle(F[k+1]/F[k]) over the whole
    complex array F = det(I + diag(k) L(jω)) of every node (in chunks of ``step`` nodes)."""
    out = np.empty(x.size)
    for lo in range(0, x.size, step):
        xx, yy = x[lo:lo + step, None], y[lo:lo + step, None]
        F = a + b * xx + c * yy + d * xx * yy
        with np.errstate(all="ignore"):
            out[lo:lo + step] = np.nansum(np.angle(F[:, 1:] / F[:, :-1]), axis=1) / np.pi
    return out


def demo_size(loop: aeroftc.Loop) -> None:
    """The region section of ``aeroftc demo``: 41 × 41 over (0…10, 0…50), every method,
    and two 9-point margin sweeps; and the return-difference count against the dense one."""
    k1, k2, n = (0.0, 10.0), (0.0, 50.0), 41
    print(f"\nthe demo's region section: {n} x {n} over {k1} x {k2}, all methods")
    reg = aeroftc.stability_region(loop, k1=k1, k2=k2, n=n, methods=regions.METHODS)
    times = {}
    for name in ("loop_at_a_time", "return_difference", "characteristic_loci", "poles"):
        times[name] = H.measure(lambda name=name: aeroftc.stability_region(
            loop, k1=k1, k2=k2, n=n, methods=(name,)), repeat=2 if H.QUICK else 5)
        print(f"  stability_region(methods=({name!r},)) {times[name]}")
    s_all = H.measure(lambda: aeroftc.stability_region(loop, k1=k1, k2=k2, n=n,
                                                       methods=regions.METHODS),
                      repeat=2 if H.QUICK else 5)
    H.record("stability region", f"lateral example, demo grid {n}×{n}, exact + all methods",
             s_all, note=f"{reg.omega.size} sweep frequencies")
    names = reg.channel_names
    s_md = H.measure(lambda: (regions.margin_dependence(loop, names[0], names[1], n=9),
                              regions.margin_dependence(loop, names[1], names[0], n=9)),
                     repeat=2 if H.QUICK else 5)
    H.record("stability region", "lateral example, two 9-point margin_dependence sweeps", s_md)
    # the return-difference Nyquist count alone: crossings of the negative real axis against
    # the dense phase sum, on the methods' frequency grid
    view = regions._view(loop)
    h1, h2 = (k1[1] - k1[0]) / (n - 1), (k2[1] - k2[0]) / (n - 1)
    sw = regions._sweep(view, reg.channels, (k1[0], h1, k2[0], h2), n, n, None)
    mgrid = regions._method_grid(view, sw)
    a, b, c, d = regions.bilinear_coefficients(mgrid[1], reg.channels)
    K1, K2 = np.meshgrid(reg.k1, reg.k2, indexing="ij")
    x, y = K1.ravel(), K2.ravel()
    ours = H.measure(lambda: regions._run_method("return_difference", view, reg.channels,
                                                 reg.k1, reg.k2, mgrid),
                     repeat=3 if H.QUICK else 7)
    step = max(1, 3_000_000 // mgrid[0].size)
    dense = H.measure(lambda: dense_count(a, b, c, d, x, y, step), repeat=3 if H.QUICK else 7)
    H.record("stability region", f"return-difference Nyquist count, {x.size} nodes × "
             f"{mgrid[0].size} frequencies", ours, dense,
             baseline_name="dense np.angle(F[k+1]/F[k]) phase sum")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=61 if H.QUICK else 201)
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args()
    if H.OUT:          # under python -m benchmarks: never rewrite the docs' figures
        args.no_figures = True
    n = args.n
    loop = aeroftc.lateral_example()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"python-control {control.__version__}, numpy {np.__version__}")
    print(f"lateral example, rudder gain {K1} x aileron gain {K2}, {n} x {n} grid\n")

    reg = aeroftc.stability_region(loop, k1=K1, k2=K2, n=n, methods=())
    s_ours = H.measure(lambda: aeroftc.stability_region(loop, k1=K1, k2=K2, n=n, methods=()),
                       repeat=3, warmup=False)
    t_ours = s_ours.min
    print(f"aeroftc exact D-decomposition : {t_ours:8.3f} s  ({reg.n_regions} regions, "
          f"{reg.omega.size} frequencies, {len(reg.boundary)} boundary curves)")

    pc = None

    def run_pc() -> None:
        nonlocal pc
        pc = python_control_mask(loop, reg.k1, reg.k2)

    s_pc = H.measure(run_pc, repeat=1, warmup=False)        # n² closed loops: one run
    t_pc = s_pc.min
    H.record("stability region", f"lateral example, {n}×{n} grid (exact D-decomposition)",
             s_ours, s_pc, baseline_name="control.feedback + poles per point")
    far = ~reg.near_boundary(1.0)
    diff = int(np.count_nonzero((pc != reg.stable) & far))
    print(f"python-control feedback+poles : {t_pc:8.3f} s  ({n * n} closed loops)")
    print(f"speed-up                      : {t_pc / t_ours:8.1f} x")
    print(f"mask differences beyond one cell of the boundary: {diff} of {int(far.sum())} "
          f"points ({int((~far).sum())} points within one cell not compared)\n")

    print("paper 2's methods on the same grid (each gives its own mask):")
    for name in regions.METHODS:
        t0 = time.perf_counter()
        r = aeroftc.stability_region(loop, k1=K1, k2=K2, n=n, methods=(name,))
        dt = time.perf_counter() - t0 - r.seconds
        for key, dom in r.methods.items():
            d_exact = r.disagreement(key)
            d_pc = int(np.count_nonzero((dom.stable != pc) & far))
            print(f"  {key:26s} {dt:8.2f} s   differs from exact: {d_exact}, "
                  f"from python-control: {d_pc} (beyond one cell)")

    demo_size(loop)

    if not args.no_figures:
        img = ROOT / "docs" / "img"
        img.mkdir(parents=True, exist_ok=True)
        r = aeroftc.stability_region(loop, k1=K1, k2=K2, n=81, methods=regions.METHODS)
        plot_stability_region(r).savefig(img / "regions_lateral.png", dpi=120)
        L0 = np.array([[1.0, 1.1], [2.0, 1.0]])
        cpl = aeroftc.Loop(control.ss(-np.eye(2), L0, np.eye(2), np.zeros((2, 2))),
                           np.eye(2), names=["roll", "yaw"])
        r = aeroftc.stability_region(cpl, k1=(0, 12), k2=(0, 12), n=61,
                                     methods=regions.METHODS)
        fig = plot_stability_region(r)
        ax = fig.axes[0]
        ax.plot([1, 10], [1, 1], "b-", lw=2, alpha=0.6)
        ax.plot([1, 1], [1, 10], "b-", lw=2, alpha=0.6)
        ax.plot([1, 2.0694], [1, 2.0694], "r-", lw=2, alpha=0.8)
        ax.plot([10, 1], [1, 10], "bo", ms=5)
        ax.annotate("each loop alone (the other at 1):\ngain margin 10 (20 dB)", (4.0, 0.3),
                    color="b", fontsize=8)
        ax.annotate("both gains together:\nunstable beyond 2.07", (2.2, 2.4), color="r",
                    fontsize=8)
        fig.savefig(img / "regions_coupling.png", dpi=120)
        print(f"\nfigures: {img / 'regions_lateral.png'}, {img / 'regions_coupling.png'}")


if __name__ == "__main__":
    main()
