"""A/B of issue 16's case: ``simulate_many`` against separate ``simulate`` calls, two sources.

Both sources run the same work in fresh processes, alternately (A, B, A, B, …), so that a
machine shared with other jobs loads both alike: per round and source one process, which
times ``simulate_many`` and the separate calls (``bench_simulation.separate``: the same
scenarios, the same things kept) back to back for each variant — every sample kept,
``every=10``, ``keep="summary"`` — in CPU time (``time.process_time``: user + system) and
wall time.  The summary gives per source and variant the median over all samples with
the spread (min–max), the ratio separate / batch of the medians, and the peak memory of
one ``simulate_many`` call (tracemalloc, measured once per source).

Run from the checkout (not part of ``python -m benchmarks``; it takes a few minutes)::

    python benchmarks/ab_simulation.py                      # main's src against this one
    python benchmarks/ab_simulation.py --rounds 5 --count 1000
    python benchmarks/ab_simulation.py --a /path/to/other/src --b src

Source A defaults to the ``main`` branch's ``src`` (``--a-rev REV``: another revision's;
exported with ``git archive`` to a temporary directory), B to this checkout's ``src``
(uncommitted changes included).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
VARIANTS = {"all": {}, "every=10": {"every": 10}, "summary": {"keep": "summary"}}

# one process: import aeroftc from the given src, time each variant's pair back to back
_CHILD = r"""
import json, os, sys, time, tracemalloc
src, bench = sys.argv[1], sys.argv[2]
count, inner, memory = int(sys.argv[3]), int(sys.argv[4]), sys.argv[5] == "1"
sys.path.insert(0, bench)
import _harness                       # pins the BLAS threads (before numpy)
while str(_harness._SRC) in sys.path:  # it puts the checkout's src first: the given one
    sys.path.remove(str(_harness._SRC))
sys.path.insert(0, src)
import aeroftc
assert os.path.realpath(aeroftc.__file__).startswith(os.path.realpath(src)), aeroftc.__file__
import bench_simulation as B
ac = aeroftc.airliner()
runs = B.scenario_list(count)
variants = json.loads(sys.argv[6])
aeroftc.simulate_many(ac, runs[:20], t_final=60.0)           # imports, caches
B.separate(ac, runs[:20], 60.0)
out = {}
for name, kw in variants.items():
    sep_kw = {"keep": "summary"} if kw.get("keep") == "summary" else {"every": kw.get("every", 1)}
    for _ in range(inner):
        for who, fn in (("batch", lambda: aeroftc.simulate_many(ac, runs, t_final=60.0, **kw)),
                        ("separate", lambda: B.separate(ac, runs, 60.0, **sep_kw))):
            c0, w0 = time.process_time(), time.perf_counter()
            fn()
            c1, w1 = time.process_time(), time.perf_counter()
            out.setdefault(f"{name}|{who}|cpu", []).append(c1 - c0)
            out.setdefault(f"{name}|{who}|wall", []).append(w1 - w0)
    if memory:
        tracemalloc.start()
        base = tracemalloc.get_traced_memory()[0]
        aeroftc.simulate_many(ac, runs, t_final=60.0, **kw)
        out[f"{name}|batch|peak"] = [tracemalloc.get_traced_memory()[1] - base]
        tracemalloc.stop()
print(json.dumps(out))
"""


def _export(rev: str, tmp: str) -> str:
    """The ``src`` of git revision ``rev`` as files in ``tmp`` (git archive: the committed
    tree)."""
    root = HERE.parent
    tar = Path(tmp) / "a.tar"
    with open(tar, "wb") as f:
        subprocess.run(["git", "-C", str(root), "archive", rev, "src"], stdout=f, check=True)
    with tarfile.open(tar) as t:
        t.extractall(tmp, filter="data")
    return str(Path(tmp) / "src")


def _spread(v: list[float]) -> str:
    return f"{statistics.median(v):.3f} [{min(v):.3f}-{max(v):.3f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", help="source A, a directory (default: --a-rev's src)")
    ap.add_argument("--a-rev", default="main", help="git revision whose src is A (default main)")
    ap.add_argument("--b", default=str(HERE.parent / "src"), help="source B (default: ./src)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--inner", type=int, default=3,
                    help="pairs per variant per process (the first call of a process pays the "
                    "page faults of a fresh heap; the median sees the steady state)")
    ap.add_argument("--count", type=int, default=1000, help="scenarios")
    ap.add_argument("--only", choices=list(VARIANTS), action="append",
                    help="variants to run (default: all three)")
    args = ap.parse_args()
    variants = {k: VARIANTS[k] for k in (args.only or VARIANTS)}
    with tempfile.TemporaryDirectory() as tmp:
        srcs = {"A": os.path.abspath(args.a) if args.a else _export(args.a_rev, tmp),
                "B": os.path.abspath(args.b)}
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH="")
        samples: dict[str, dict[str, list[float]]] = {"A": {}, "B": {}}
        for r in range(args.rounds):
            for who in ("A", "B") if r % 2 == 0 else ("B", "A"):
                res = subprocess.run(
                    [sys.executable, "-c", _CHILD, srcs[who], str(HERE), str(args.count),
                     str(args.inner), "1" if r == 0 else "0", json.dumps(variants)],
                    env=env, capture_output=True, text=True, check=False)
                if res.returncode:
                    sys.exit(f"source {who} failed:\n{res.stderr}")
                for k, v in json.loads(res.stdout).items():
                    samples[who].setdefault(k, []).extend(v)
            print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)
    print(f"A = {srcs['A'] if args.a else args.a_rev}   B = {srcs['B']}")
    print(f"{args.count} scenarios x 60 s, {args.rounds} rounds x {args.inner}: median "
          "[min-max] seconds; ratio = separate / batch (medians)")
    for v in variants:
        for clock in ("cpu", "wall"):
            for who in ("A", "B"):
                s = samples[who]
                b, sep = s[f"{v}|batch|{clock}"], s[f"{v}|separate|{clock}"]
                print(f"  {v:9s} {clock:4s} {who}: batch {_spread(b)}  separate "
                      f"{_spread(sep)}  ratio {statistics.median(sep) / statistics.median(b):.2f}x")
        for who in ("A", "B"):
            peak = samples[who].get(f"{v}|batch|peak")
            if peak:
                print(f"  {v:9s} peak {who}: {peak[0] / 2**30:.3f} GiB")


if __name__ == "__main__":
    main()
