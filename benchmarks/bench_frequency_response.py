"""Benchmark: aeroftc.frequency_response_array against python-control's (with slycot).

Run: ``python benchmarks/bench_frequency_response.py``.  For random stable systems
(``control.rss``) with n = 20, 50, 100, 200, 500 states and 1, 2, 4, 8 inputs × as many
outputs, 1000 frequencies, it times python-control's ``StateSpace.frequency_response``
(slycot's TB05AD one frequency at a time when slycot is importable — the baseline a
python-control user has — else a LAPACK solve per frequency) and
``aeroftc.frequency_response_array`` on the user's path (a python-control object, so the
conversion, balancing, Schur form and eigenvectors are recomputed on every call), and
prints both absolute times, their ratio, the engine ``method="auto"`` chose and the largest
relative difference from a dense LAPACK solve per frequency (``numpy.linalg.solve``) for
ours and for the baseline.  The first line says whether slycot was used.

slycot is in the ``bench`` extra (``pip install aeroftc[bench]``); it is also looked for in
the directory named by the environment variable ``AEROFTC_SLYCOT_PATH``.
"""

from __future__ import annotations

import os
import sys

# single-threaded BLAS for both sides (the harness pins it before numpy loads): on a shared
# 2-core machine multi-threaded OpenBLAS timings vary by 10x from run to run
try:
    from . import _harness as H
except ImportError:
    import _harness as H

import numpy as np  # noqa: E402

if os.environ.get("AEROFTC_SLYCOT_PATH"):
    sys.path.append(os.environ["AEROFTC_SLYCOT_PATH"])

import control  # noqa: E402

import aeroftc  # noqa: E402
from aeroftc import lti  # noqa: E402

try:
    import slycot  # noqa: E402

    SLYCOT = f"slycot {slycot.__version__}"
except ImportError:
    SLYCOT = ""


def _dense(ss: lti.StateSpaceData, w: np.ndarray) -> np.ndarray:
    """The reference: one dense complex LAPACK solve of (jωI − A) X = B per frequency."""
    eye = np.eye(ss.n_states)
    return np.stack([ss.C @ np.linalg.solve(1j * wk * eye - ss.A, ss.B) + ss.D for wk in w],
                    axis=2)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def main() -> None:
    w = np.logspace(-2, 3, 1000)
    base = "python-control + " + SLYCOT if SLYCOT else "python-control (no slycot)"
    used = f"yes, {SLYCOT} (TB05AD per frequency)" if SLYCOT else \
        "NO (LAPACK solve per frequency)"
    print(f"python-control {control.__version__}, slycot used: {used}; "
          f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}; 1000 frequencies; "
          "times = median [min–max] of several runs; the user's path (setup on every call)")
    sizes = (20, 100, 200) if H.QUICK else (20, 50, 100, 200, 500)
    chans = (1, 8) if H.QUICK else (1, 2, 4, 8)
    by_m: dict[int, tuple[list[int], list[H.Stats], list[H.Stats]]] = {}
    for n in sizes:
        for m in chans:
            np.random.seed(1000 * n + m)  # noqa: NPY002 - control.rss uses the global generator
            sys_ = control.rss(n, m, m)
            ss = lti.as_state_space(sys_)
            rep = (3 if H.QUICK else 5) if n <= 200 else 3
            t_pc = H.measure(lambda s=sys_: s.frequency_response(w), repeat=rep)
            t_us = H.measure(lambda s=sys_: aeroftc.frequency_response_array(s, w), repeat=rep)
            ref = _dense(ss, w)
            ours = aeroftc.frequency_response_array(sys_, w)
            theirs = np.asarray(sys_.frequency_response(w).complex).reshape(m, m, -1)
            H.record("frequency response", f"n = {n}, {m} × {m} channels, 1000 ω", t_us, t_pc,
                     baseline_name=base,
                     note=f"engine {lti._engine(ss, 'auto', w.size)}; max rel diff from a dense "
                          f"solve: ours {_rel(ours, ref):.0e}, baseline {_rel(theirs, ref):.0e}")
            e = by_m.setdefault(m, ([], [], []))
            e[0].append(n)
            e[1].append(t_us)
            e[2].append(t_pc)
    for m, (ns, t_ours, t_base) in by_m.items():
        H.scaling("frequency response", f"states ({m} × {m} channels)", ns, t_ours,
                  baseline=t_base, baseline_name=base,
                  note="1000 frequencies, random stable systems (control.rss)")
    # the explicit engines at one size, for reference
    np.random.seed(7)  # noqa: NPY002
    sys_ = control.rss(100, 4, 4)
    t_pc = H.measure(lambda: sys_.frequency_response(w), repeat=3)
    for method in ("schur", "hessenberg"):
        t = H.measure(lambda m_=method: aeroftc.frequency_response_array(sys_, w, method=m_),
                      repeat=1 if method == "hessenberg" else 3)
        H.record("frequency response", f"n = 100, 4 × 4 channels, method={method!r}", t, t_pc,
                 baseline_name=base)


if __name__ == "__main__":
    main()
