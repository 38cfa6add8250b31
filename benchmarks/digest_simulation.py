"""Bit-for-bit fingerprints of simulate_many / simulate results, to compare two sources.

Prints one SHA-256 per batch (every history's bytes, shape, dtype and write flag, every
LimitUse field's repr, the label, H and dt of each result) for a fixed set of batches: the
benchmark's 1000 scenarios × 60 s (all kept, ``every=10``, ``every=7``, summary), 60 random
open- and closed-loop scenarios (tests' ``_random_runs``; plain and lagged, rate-limited
actuators; all kept, ``every=3``, summary, and 20 of them as single ``simulate`` calls), and
300 random open-loop scenarios (plain and lagged; all kept, ``every=4``).

Run it once per source and compare the outputs::

    PYTHONPATH=/path/to/main/src python benchmarks/digest_simulation.py > a.txt
    PYTHONPATH=src python benchmarks/digest_simulation.py > b.txt
    diff a.txt b.txt && echo identical
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
# the aeroftc that PYTHONPATH names, imported before bench_simulation's _harness puts this
# checkout's src first on the path
aeroftc = importlib.import_module("aeroftc")
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))

import bench_simulation as B  # noqa: E402
import test_simulation_batch as TB  # noqa: E402


def digest(r: aeroftc.SimulationResult) -> str:
    h = hashlib.sha256()
    for a in (r.time, r.states, r.outputs, r.pilot_deg, r.feedback_deg, r.demand_deg,
              r.deflection_deg):
        h.update(repr((a.shape, a.dtype.str, a.flags.writeable)).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr([dataclasses.astuple(u) for u in r.limit_use]).encode())
    h.update(repr((r.label, r.within_limits, r.dt,
                   None if r.H is None else r.H.tobytes())).encode())
    return h.hexdigest()


def main() -> None:
    ac = aeroftc.airliner()
    lagged = TB._lagged()
    print(f"aeroftc from {Path(aeroftc.__file__).parent}", file=sys.stderr)
    batches: list[tuple[str, list[aeroftc.SimulationResult]]] = []
    runs = B.scenario_list(1000)
    for kw in ({}, {"every": 10}, {"keep": "summary"}, {"every": 7}):
        batches.append((f"bench 1000 {kw}", list(aeroftc.simulate_many(ac, runs, t_final=60.0,
                                                                       **kw))))
    rr = TB._random_runs(np.random.default_rng(16), 60, closed=True)
    for name, model in (("plain", ac), ("lagged", lagged)):
        for kw in ({}, {"every": 3}, {"keep": "summary"}):
            batches.append((f"random 60 {name} {kw}",
                            list(aeroftc.simulate_many(model, rr, t_final=3.0, **kw))))
        batches.append((f"random 20 {name} single", [
            aeroftc.simulate(model, r.command, failed=r.failed, H=r.law,
                             controller=r.controller, allocator=r.allocator, x0=r.x0,
                             label=r.label, t_final=3.0) for r in rr[:20]]))
    ro = TB._random_runs(np.random.default_rng(3), 300, closed=False)
    for name, model in (("plain", ac), ("lagged", lagged)):
        for kw in ({}, {"every": 4}):
            batches.append((f"open 300 {name} {kw}",
                            list(aeroftc.simulate_many(model, ro, t_final=5.0, **kw))))
    for name, results in batches:
        h = hashlib.sha256("".join(digest(r) for r in results).encode()).hexdigest()
        print(f"{h[:32]}  {len(results):5d}  {name}")


if __name__ == "__main__":
    main()
