"""Benchmark: the airliner's full failure coverage against plain per-set SVD calls.

Times ``aeroftc.coverage(airliner, max_failures=8)`` — all 255 failure sets:
stacked SVD, the whole family of laws (eq. 28) with power and error, the
selection, and the exact worst-case deflections of every law — against the
bare minimum a user would otherwise run: 255 separate ``numpy.linalg.svd``
calls on the same ``B_f`` matrices (no family, no selection, no worst case).
Also times the one-set-at-a-time path (255 ``aeroftc.reconfigure`` calls).

Run: ``python benchmarks/bench_coverage.py``.  Prints best-of-N wall times and
ratios (the issue asks for coverage / plain SVD <= 3).
"""

from __future__ import annotations

import itertools
import timeit

import numpy as np

import aeroftc


def main() -> None:
    ac = aeroftc.airliner()
    n = ac.n_surfaces
    masks = [np.isin(np.arange(n), c) for k in range(1, n + 1)
             for c in itertools.combinations(range(n), k)]
    mats = [ac.B * (~m) for m in masks]
    assert len(mats) == 255

    def plain_svd() -> None:
        for M in mats:
            np.linalg.svd(M, full_matrices=True)

    def ours() -> None:
        aeroftc.coverage(ac, max_failures=n)

    def loop_reconfigure() -> None:
        for m in masks[:-1]:           # reconfigure() refuses the all-failed set
            aeroftc.reconfigure(ac, list(np.flatnonzero(m)))

    def best(fn, number: int, repeat: int = 7) -> float:
        return min(timeit.repeat(fn, number=number, repeat=repeat)) / number

    ours()
    t_svd = best(plain_svd, 20)
    t_cov = best(ours, 20)
    t_rec = best(loop_reconfigure, 2, repeat=5)
    print("airliner, all 255 failure sets (best of 7, per call)")
    print(f"  255 x numpy.linalg.svd              {t_svd * 1e3:8.2f} ms")
    print(f"  aeroftc.coverage(max_failures=8)    {t_cov * 1e3:8.2f} ms   "
          f"ratio {t_cov / t_svd:5.2f} x plain SVD")
    print(f"  254 x aeroftc.reconfigure()         {t_rec * 1e3:8.2f} ms   "
          f"ratio {t_rec / t_svd:5.2f} x plain SVD; coverage is {t_rec / t_cov:4.1f}x faster")


if __name__ == "__main__":
    main()
