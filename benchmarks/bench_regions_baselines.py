"""Benchmark: stability domains against a batched numpy eigenvalue mask and python-control.

Issue 16's aims for regions: at 201 × 201 at least 100× python-control per grid point and 10×
a batched numpy eigenvalue mask, and a cost that grows no faster than n² in the grid size n.
For four loops — paper 2's (coupled) lateral example, a random 20-state loop, a 3-state plant
with an undamped mode, and 20 states with two undamped modes — this times, in one run:

* aeroftc: ``aeroftc.stability_region(loop, k1, k2, n=n)`` (the exact D-decomposition);
* numpy: the closed-loop state matrix at every grid point, one batched ``np.linalg.eigvals``
  per chunk of 4096 points (what a numpy user would write; same tolerance);
* python-control: ``control.feedback(P, diag(k)).poles()`` per point, timed on 200 random
  points and scaled to the grid;

prints the mask differences beyond one cell (expected 0), and the growth in n for every loop.
The 3-state loop takes aeroftc's closed-form path (Routh–Hurwitz of the closed-loop
characteristic polynomial at every grid point); the others the frequency-sweep D-decomposition.

The comparison is at the aims' grid, 201 × 201, in both modes; ``--quick`` (AEROFTC_BENCH_QUICK=1,
set by ``python -m benchmarks --quick``) takes fewer repeats and a smaller size sweep.

Run:  python benchmarks/bench_regions_baselines.py
"""

from __future__ import annotations

try:                       # pins the BLAS threads before numpy loads (see _harness.py)
    from . import _harness as H
except ImportError:
    import _harness as H

import time  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402

import aeroftc  # noqa: E402


def numpy_mask(loop: aeroftc.Loop, g1: np.ndarray, g2: np.ndarray) -> np.ndarray:
    """Stable (every closed-loop pole strictly inside the boundary) at every grid point."""
    ss = loop.state_space()
    A, B, C, D = ss.A, ss.B, ss.C, ss.D
    m = B.shape[1]
    K1, K2 = np.meshgrid(g1, g2, indexing="ij")
    G = np.ones((K1.size, m))
    G[:, 0], G[:, 1] = K1.ravel(), K2.ravel()
    out = np.empty(K1.size, bool)
    eye = np.eye(m)[None]
    for lo in range(0, K1.size, 4096):
        Gm = G[lo:lo + 4096, :, None] * eye
        X = np.linalg.solve(eye + Gm @ D[None], Gm @ C[None])
        ev = np.linalg.eigvals(A[None] - B[None] @ X)
        tol = 1e-9 * np.maximum(1.0, np.abs(ev).max(axis=1))
        d = (np.abs(ev) - 1.0) if loop.is_discrete else ev.real
        out[lo:lo + 4096] = d.max(axis=1) < -tol
    return out.reshape(K1.shape)


def pc_seconds_per_point(loop: aeroftc.Loop, g1: np.ndarray, g2: np.ndarray,
                         npts: int) -> float:
    sys_ = loop.state_space().to_control()
    rng = np.random.default_rng(0)
    pts = [(float(rng.choice(g1)), float(rng.choice(g2))) for _ in range(npts)]
    t0 = time.perf_counter()
    for x, y in pts:
        control.feedback(sys_, np.diag([x, y])).poles()
    return (time.perf_counter() - t0) / npts


def loops() -> list[tuple[str, aeroftc.Loop, tuple[float, float], tuple[float, float]]]:
    out = [("lateral example (coupled)", aeroftc.lateral_example(), (0.0, 8.0), (0.0, 50.0))]
    np.random.seed(1)  # noqa: NPY002 - control.rss uses the global generator
    out.append(("random 20-state", aeroftc.Loop(control.rss(20, 2, 2), np.eye(2)),
                (-3.0, 3.0), (-3.0, 3.0)))
    A = np.array([[0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    out.append(("undamped oscillator (3 states)",
                aeroftc.Loop(control.ss(A, B, C, 0), np.array([[1.0, 0.2], [0.0, 1.0]])),
                (-2.0, 3.0), (-2.0, 3.0)))
    rng = np.random.default_rng(7)
    n = 20
    Aa = np.zeros((n, n))
    Aa[:2, :2] = [[0, 3.0], [-3.0, 0]]
    Aa[2:4, 2:4] = [[0, 7.0], [-7.0, 0]]
    Aa[4:, 4:] = -np.diag(rng.uniform(0.5, 5, n - 4)) + 0.2 * rng.normal(size=(n - 4, n - 4))
    out.append(("20 states, two undamped modes",
                aeroftc.Loop(control.ss(Aa, rng.normal(size=(n, 2)), rng.normal(size=(2, n)), 0),
                             np.eye(2)), (-2.0, 2.0), (-2.0, 2.0)))
    return out


def main() -> None:
    n = 201
    rep = 3 if H.QUICK else 5
    print(f"python-control {control.__version__}; grid {n} × {n}; times = median [min–max]")
    for name, loop, r1, r2 in loops():
        ours = H.measure(lambda lp=loop, a=r1, b=r2: aeroftc.stability_region(lp, a, b, n=n),
                         repeat=rep)
        reg = aeroftc.stability_region(loop, r1, r2, n=n)
        g1, g2 = reg.k1, reg.k2
        masks = []
        base = H.measure(lambda lp=loop, a=g1, b=g2, out=masks: out.append(numpy_mask(lp, a, b)),
                         repeat=2 if H.QUICK else 3, warmup=False)
        far = ~reg.near_boundary(1.0)
        diff = int(np.count_nonzero((masks[0] != reg.stable) & far))
        path = "closed form" if reg.note.startswith("closed form") else "D-decomposition"
        H.record("regions vs numpy", f"{name}, {n}×{n}", ours, base,
                 baseline_name="numpy batched eigvals mask",
                 note=f"{path}; mask differences beyond one cell: {diff}")
        per = pc_seconds_per_point(loop, g1, g2, 50 if H.QUICK else 200)
        pc = H.Stats(per * n * n, per * n * n, per * n * n, 1)
        H.record("regions vs python-control", f"{name}, {n}×{n}", ours, pc,
                 baseline_name="python-control feedback + poles per point (sampled)",
                 note=f"{per * 1e3:.3f} ms per point")
    sizes = [51, 101, 201] if H.QUICK else [101, 201, 401, 801]
    for name, loop, r1, r2 in loops():
        times = [H.measure(lambda lp=loop, a=r1, b=r2, k=k: aeroftc.stability_region(
            lp, a, b, n=k), repeat=3) for k in sizes]
        H.scaling("regions", f"grid size n ({name})", sizes, times,
                  note=f"aim: growth ≤ n² (exponent ≤ 2); last doubling of n "
                  f"×{times[-1].median / times[-2].median:.2f} in time")


if __name__ == "__main__":
    main()
