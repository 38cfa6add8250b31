"""A/B of the report's section builders: another checkout's ``src`` against this one's.

    OPENBLAS_NUM_THREADS=1 python benchmarks/ab_sections.py --ref /path/to/other/src [-n 5]

Not one of the ``bench_*`` scripts (``python -m benchmarks`` does not run it): a tool for
comparing a change with the code it changes, on a shared machine, in one run.  Each repeat
starts one fresh process per side (the order alternating) that, after the demo's shared
imports (``report._build._shared_imports``), builds every section of the built-in report
serially in :data:`aeroftc.report.SECTIONS` order (imports paid by the first section that
needs them, as in one process of ``aeroftc demo``) and records each builder's CPU
(``time.process_time``) and wall time.  Printed: per section, the median and [min–max] CPU
of each side, their median walls, and the totals.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics as st
import subprocess
import sys
from pathlib import Path

CHILD = r'''
import json, time
from aeroftc.report import _build as B
B._shared_imports()
from aeroftc import airliner
from aeroftc.report._model import DemoInput
inp = DemoInput(aircraft=airliner(), failed="stabilizer", loop=B._default_loop(), builtin=True,
                default_loop=True)
out = {}
for spec in B._face().SECTIONS:
    c, w = time.process_time(), time.perf_counter()
    B._build_one(spec, inp)
    out[spec.id] = (time.process_time() - c, time.perf_counter() - w)
print(json.dumps(out))
'''


def _run(src: str) -> dict[str, list[float]]:
    env = {**os.environ, "PYTHONPATH": src, "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True,
                       check=True)
    return dict(json.loads(p.stdout.strip().splitlines()[-1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", required=True, help="the other checkout's src directory")
    ap.add_argument("-n", "--repeats", type=int, default=5)
    args = ap.parse_args()
    sides = {"ref": str(Path(args.ref).resolve()),
             "this": str(Path(__file__).resolve().parent.parent / "src")}
    res: dict[str, list[dict[str, list[float]]]] = {s: [] for s in sides}
    for r in range(args.repeats):
        for s in (list(sides) if r % 2 == 0 else list(sides)[::-1]):
            res[s].append(_run(sides[s]))
    secs = list(res["ref"][0])

    def col(side: str, sec: str, k: int) -> list[float]:
        return [sum(x[t][k] for t in secs) if sec == "TOTAL" else x[sec][k] for x in res[side]]

    def fmt(xs: list[float]) -> str:
        return f"{st.median(xs):6.3f} [{min(xs):.3f}-{max(xs):.3f}]"

    print(f"{args.repeats} repeats, interleaved; CPU s median [min-max]; wall s median")
    print(f"  ref:  {sides['ref']}\n  this: {sides['this']}")
    print(f"{'section':16s} {'ref CPU':>22s} {'this CPU':>22s} {'ref wall':>9s} {'this wall':>9s}")
    for sec in [*secs, "TOTAL"]:
        print(f"{sec:16s} {fmt(col('ref', sec, 0)):>22s} {fmt(col('this', sec, 0)):>22s} "
              f"{st.median(col('ref', sec, 1)):9.3f} {st.median(col('this', sec, 1)):9.3f}")


if __name__ == "__main__":
    main()
