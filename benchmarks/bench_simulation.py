"""Benchmark: aeroftc.simulate / simulate_many against python-control and separate calls.

Cases (paper 1's airliner: 8 states, 8 surfaces; 60 s at 100 Hz = 6001 samples):

1. One run, stabilizer failed, pseudo-inverse law, position limits active (the ailerons
   saturate) — against ``control.forced_response`` of the same linear system without
   limits (it does less: no limits, no bookkeeping).
2. The same with first-order actuators (τ = 0.05 s) and 40 °/s rate limits on every
   surface (16-state augmented linear part).
3. One closed-loop run (a pitch damper through H and the limits).
4. Scaling in the number of scenarios (failures × laws × commands, all distinct):
   ``simulate_many`` against the same scenarios as separate ``simulate`` calls that keep
   the same things — all time histories, every 10th sample (``every=10``), or the limit
   use and the final state (``keep="summary"``) — measured back to back; at the largest
   count interleaved (ours, theirs, ours, … five times), wall and CPU time from the same
   calls, so that a change of the machine's load hits both alike.
5. Scaling in the run length (100 scenarios, ``keep="summary"``): memory stays bounded.

Run: ``python benchmarks/bench_simulation.py`` (or ``python -m benchmarks --only simulation``).
"""

from __future__ import annotations

try:
    from . import _harness as H
except ImportError:
    import _harness as H

import dataclasses  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402

import aeroftc  # noqa: E402
from aeroftc import Controller, Scenario  # noqa: E402
from aeroftc.model import Aircraft  # noqa: E402

COMMANDS = ["stabilizer:step:-7.5@1", "stabilizer:step:-3@1", "stabilizer:doublet:-4:2@1",
            "rudder:doublet:5:2@1", "aileron_left:step:4@1", "elevator_left:sine:3:0.2@1",
            "stabilizer:ramp:-6:3@1", "rudder:step:-5@2,stabilizer:step:-2@1"]
FAILURES = ["stabilizer", "rudder", "aileron_left", "elevator_left"]
LAWS = ["none", "pinv", "selected"]


def scenario_list(count: int) -> list[Scenario]:
    """``count`` distinct scenarios: the 100 of failures × laws × commands (and 4 healthy
    ones), repeated with every command amplitude scaled by 1 + 0.01·(repeat number), so
    that no two scenarios share a command (nothing is computed once for several)."""
    runs = [Scenario(c, label=f"healthy {c}") for c in COMMANDS[:4]]
    runs += [Scenario(c, failed=f, law=law) for f in FAILURES for law in LAWS
             for c in COMMANDS]
    out = []
    for i in range(count):
        s = runs[i % len(runs)]
        scale = 1.0 + 0.01 * (i // len(runs))
        cmd = aeroftc.Command(tuple(dataclasses.replace(g, amplitude_deg=g.amplitude_deg * scale)
                                    for g in aeroftc.parse_command(s.command).signals))
        out.append(Scenario(cmd, failed=s.failed, law=s.law, label=f"{i}: {s.label}"))
    return out


def separate(ac: Aircraft, runs: list[Scenario], t_final: float, keep: str = "all",
             every: int = 1) -> list[object]:
    """The same scenarios as separate ``simulate`` calls, keeping what ``simulate_many``
    keeps: every result, every ``every``-th sample of each distinct history (copies), or
    the limit use and the final state (``keep="summary"``)."""
    out: list[object] = []
    for sc in runs:
        r = aeroftc.simulate(ac, sc.command, failed=sc.failed, H=sc.law, t_final=t_final)
        if keep == "summary":
            out.append((r.limit_use, r.states[-1].copy()))
        elif every > 1:
            # each distinct array once (outputs are the states when C = I, the demand is
            # the pilot when H = I, ...), as simulate_many keeps them
            arrays = {id(a): a for a in (r.time, r.states, r.outputs, r.pilot_deg,
                                         r.feedback_deg, r.demand_deg, r.deflection_deg)}
            out.append((r.limit_use, *(a[::every].copy() for a in arrays.values())))
        else:
            out.append(r)
    return out


def _interleaved(a: Callable[[], object], b: Callable[[], object], *, repeat: int
                 ) -> tuple[tuple[H.Stats, H.Stats], tuple[H.Stats, H.Stats]]:
    """``((wall a, wall b), (cpu a, cpu b))`` of ``repeat`` calls of each, alternating
    ``a, b, a, b, …`` (no warm-up call: at this size a call is its own warm-up), each call
    timed by both clocks."""
    samples: dict[tuple[int, int], list[float]] = {(i, k): [] for i in (0, 1) for k in (0, 1)}
    for _ in range(max(1, repeat)):
        for i, fn in enumerate((a, b)):
            w0, c0 = time.perf_counter(), time.process_time()
            fn()
            w1, c1 = time.perf_counter(), time.process_time()
            samples[i, 0].append(w1 - w0)
            samples[i, 1].append(c1 - c0)

    def stats(v: list[float]) -> H.Stats:
        return H.Stats(min(v), statistics.median(v), max(v), len(v))

    return ((stats(samples[0, 0]), stats(samples[1, 0])),
            (stats(samples[0, 1]), stats(samples[1, 1])))


def main() -> None:
    rep = 3 if H.QUICK else 5
    ac = aeroftc.airliner()
    rec = aeroftc.reconfigure(ac, "stabilizer")
    Hp = rec.steps[0].H
    cmd = "stabilizer:step:-7.5@1,rudder:doublet:3:2@5"
    t = np.arange(6001) * 0.01
    U = aeroftc.parse_command(cmd).evaluate(t, ac.surfaces)
    sys_f = control.ss(ac.A, rec.B_f @ Hp, np.eye(8), 0)
    res = aeroftc.simulate(ac, cmd, failed="stabilizer", H=Hp, t_final=60.0)
    assert not res.within_limits                   # the limits are really active
    H.record("simulation", "1 run, 60 s, limits active",
             H.measure(lambda: aeroftc.simulate(ac, cmd, failed="stabilizer", H=Hp,
                                                t_final=60.0), repeat=rep, number=3),
             H.measure(lambda: control.forced_response(sys_f, t, U.T), repeat=rep, number=3),
             baseline_name="control.forced_response (no limits)")

    act = Aircraft(A=ac.A, B=ac.B, states=ac.states, surfaces=ac.surfaces,
                   lower_deg=ac.lower_deg, upper_deg=ac.upper_deg,
                   rate_limits_deg_s=np.full(8, 40.0), time_constants_s=np.full(8, 0.05))
    sys_act = control.series(control.ss(-np.eye(8) / 0.05, np.eye(8) / 0.05, np.eye(8), 0),
                             sys_f)
    H.record("simulation", "1 run, 60 s, lags + rate limits",
             H.measure(lambda: aeroftc.simulate(act, cmd, failed="stabilizer", H=Hp,
                                                t_final=60.0), repeat=rep, number=3),
             H.measure(lambda: control.forced_response(sys_act, t, U.T), repeat=rep, number=3),
             baseline_name="control.forced_response (no limits)")

    law = Controller([[-1.0], [-1.0]], measure=["omega_z"],
                     channels=["elevator_left", "elevator_right"], name="pitch damper")
    Kf = np.zeros((8, 8))
    Kf[0, 3] = Kf[1, 3] = -1.0
    cl = control.feedback(control.ss(ac.A, ac.B, np.eye(8), 0), Kf)
    H.record("simulation", "1 run, 60 s, closed loop (damper)",
             H.measure(lambda: aeroftc.simulate(ac, cmd, controller=law, t_final=60.0),
                       repeat=rep, number=3),
             H.measure(lambda: control.forced_response(cl, t, U.T), repeat=rep, number=3),
             baseline_name="control.forced_response (no limits)")

    counts = [10, 100] if H.QUICK else [10, 100, 1000]
    variants = {"all samples kept": {}, "every=10": {"every": 10},
                "keep='summary'": {"keep": "summary"}}
    times: dict[str, list[H.Stats]] = {v: [] for v in variants}
    base: dict[str, list[H.Stats]] = {v: [] for v in variants}
    mems: dict[str, list[int]] = {v: [] for v in variants}
    for c in counts:
        runs = scenario_list(c)
        r = 3 if c >= 1000 else rep
        for v, kw in variants.items():
            def ours(runs: list[Scenario] = runs, kw: dict[str, Any] = kw) -> object:
                return aeroftc.simulate_many(ac, runs, t_final=60.0, **kw)

            def theirs(runs: list[Scenario] = runs, kw: dict[str, Any] = kw) -> object:
                return separate(ac, runs, 60.0, **kw)

            if c != counts[-1]:
                # ours and the separate calls back to back, each keeping the same things
                times[v].append(H.measure(ours, repeat=r))
                base[v].append(H.measure(theirs, repeat=r))
            else:
                # interleaved (ours, theirs, ours, …): a change of the machine's load hits
                # both alike; wall time and CPU time (user + system, which a loaded machine
                # inflates less) from the same calls
                (wall, wall_sep), (cpu, cpu_sep) = _interleaved(ours, theirs, repeat=rep)
                times[v].append(wall)
                base[v].append(wall_sep)
            mems[v].append(H.peak_memory(ours))
            if c == counts[-1]:
                H.record("simulation", f"{c} scenarios x 60 s, {v}", times[v][-1], base[v][-1],
                         baseline_name=f"{c} separate simulate calls (same kept)",
                         memory=mems[v][-1])
                H.record("simulation", f"{c} scenarios x 60 s, {v}, CPU time", cpu, cpu_sep,
                         baseline_name=f"{c} separate simulate calls (same kept)")
    for v in variants:
        H.scaling(f"simulate_many ({v})", "scenarios", counts, times[v], mems[v],
                  baseline=base[v], baseline_name="separate simulate calls",
                  note="60 s at 100 Hz; the separate calls keep the same samples")

    lengths = [60.0, 300.0] if H.QUICK else [60.0, 300.0, 600.0]
    runs = scenario_list(20 if H.QUICK else 100)
    t_len, m_len = [], []
    for tf in lengths:
        t_len.append(H.measure(lambda tf=tf: aeroftc.simulate_many(ac, runs, t_final=tf,
                                                             keep="summary"), repeat=1,
                               warmup=False))
        m_len.append(H.peak_memory(lambda tf=tf: aeroftc.simulate_many(ac, runs, t_final=tf,
                                                                 keep="summary")))
    H.scaling("simulate_many (keep='summary')", "run length (s)", lengths, t_len, m_len,
              note=f"{len(runs)} scenarios at 100 Hz; memory is one chunk's working set")


if __name__ == "__main__":
    main()
