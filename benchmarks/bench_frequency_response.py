"""Benchmark: aeroftc.frequency_response against python-control's, n = 4, 20, 50, 200 states.

Run: ``python benchmarks/bench_frequency_response.py``.  Prints, for each size, the best of
several runs of python-control's ``StateSpace.frequency_response`` (slycot's TB05AD one
frequency at a time when slycot is importable, else a LAPACK solve per frequency) and of
``aeroftc.frequency_response`` (one Hessenberg reduction, all 1000 frequencies solved at
once), their ratio and the largest relative difference.  aeroftc's default engine is the
blocked Schur back substitution; the vectorised Hessenberg elimination is shown too.

slycot is optional: it is looked for on the normal path and, failing that, in the
directory named by the environment variable ``AEROFTC_SLYCOT_PATH`` (so that it can be
installed for the benchmark only: ``pip install --target DIR slycot``).
"""

from __future__ import annotations

import os
import sys
import time

# single-threaded BLAS for both sides: on a shared 2-core machine multi-threaded OpenBLAS
# timings vary by 10x from run to run; set OPENBLAS_NUM_THREADS yourself to override
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

if os.environ.get("AEROFTC_SLYCOT_PATH"):
    sys.path.append(os.environ["AEROFTC_SLYCOT_PATH"])

import control  # noqa: E402

import aeroftc  # noqa: E402

try:
    import slycot  # noqa: F401, E402

    HAVE_SLYCOT = True
except ImportError:
    HAVE_SLYCOT = False


def best_of(fn, repeat: int) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    np.random.seed(0)  # noqa: NPY002 - control.rss uses the global generator
    w = np.logspace(-2, 3, 1000)
    print(f"python-control {control.__version__}, slycot: "
          f"{'yes (TB05AD)' if HAVE_SLYCOT else 'no (LAPACK solve per frequency)'}; "
          f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}; "
          f"1000 frequencies; times = best of several runs")
    print(f"{'n':>5} {'m x p':>6} {'python-control s':>17} {'aeroftc s':>10} {'speed-up':>9} "
          f"{'max rel diff':>13} {'hessenberg s':>13} {'speed-up':>9} {'max rel diff':>13}")
    for n, m, p in [(4, 2, 2), (20, 2, 4), (50, 2, 4), (200, 2, 4)]:
        sys_ = control.rss(n, p, m)
        # keep lightly damped poles away from the grid to keep both well conditioned
        ours = aeroftc.frequency_response(sys_, w)
        ref = np.asarray(sys_.frequency_response(w).complex).reshape(p, m, -1)
        err = float(np.max(np.abs(ours - ref) / np.abs(ref)))
        rep = 5 if n <= 50 else 3
        t_pc = best_of(lambda s=sys_: s.frequency_response(w), rep)
        t_us = best_of(lambda s=sys_: aeroftc.frequency_response(s, w), rep)
        hess = aeroftc.frequency_response(sys_, w, method="hessenberg")
        err_h = float(np.max(np.abs(hess - ref) / np.abs(ref)))
        t_h = best_of(lambda s=sys_: aeroftc.frequency_response(s, w, method="hessenberg"),
                      1 if n >= 200 else rep)
        print(f"{n:>5} {f'{m}x{p}':>6} {t_pc:>17.4f} {t_us:>10.4f} {t_pc / t_us:>8.1f}x "
              f"{err:>13.2e} {t_h:>13.4f} {t_pc / t_h:>8.1f}x {err_h:>13.2e}")



if __name__ == "__main__":
    main()
