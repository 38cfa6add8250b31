"""Benchmark: aeroftc.simulate / simulate_many against python-control's forced_response.

Cases (the airliner of paper 1, 8 states, 8 surfaces):

1. One run, 60 s at 100 Hz (6001 samples), stabilizer failed, pseudo-inverse law,
   position limits active (the ailerons saturate) — against
   ``control.forced_response`` of the same linear system without limits.
2. The same with first-order actuators (tau = 0.05 s) and rate limits (40 deg/s) on
   every surface (augmented 16-state linear part).
3. A batch of 100 scenarios (failures x laws x commands), 60 s at 100 Hz, through
   ``simulate_many`` — against 100 ``forced_response`` calls (one per scenario's
   linear system, no limits) and against 100 separate ``simulate`` calls.
4. One closed-loop run (a pitch damper through H and the limits) against
   ``forced_response`` of the closed loop without limits.

Run: ``python benchmarks/bench_simulation.py``.  Prints best-of-N wall times and
the ratios ours / python-control (below 1: we are faster).
"""

from __future__ import annotations

import timeit

import control
import numpy as np

import aeroftc
from aeroftc import ControlLaw, Scenario
from aeroftc.model import Aircraft


def best(fn, number: int = 1, repeat: int = 5) -> float:  # noqa: ANN001
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main() -> None:
    ac = aeroftc.airliner()
    rec = aeroftc.reconfigure(ac, "stabilizer")
    H = rec.steps[0].H
    cmd = "stabilizer:step:-7.5@1,rudder:doublet:3:2@5"
    t = np.arange(6001) * 0.01
    U = aeroftc.parse_command(cmd).evaluate(t, ac.surfaces)
    sys_f = control.ss(ac.A, rec.B_f @ H, np.eye(8), 0)

    def ours() -> None:
        aeroftc.simulate(ac, cmd, failed="stabilizer", H=H, t_final=60.0)

    def theirs() -> None:
        control.forced_response(sys_f, t, U.T)

    act = Aircraft(A=ac.A, B=ac.B, states=ac.states, surfaces=ac.surfaces,
                   lower_deg=ac.lower_deg, upper_deg=ac.upper_deg,
                   rate_limits_deg_s=np.full(8, 40.0), time_constants_s=np.full(8, 0.05))
    tau = 0.05
    sys_act = control.series(control.ss(-np.eye(8) / tau, np.eye(8) / tau, np.eye(8), 0),
                             sys_f)

    def ours_act() -> None:
        aeroftc.simulate(act, cmd, failed="stabilizer", H=H, t_final=60.0)

    def theirs_act() -> None:
        control.forced_response(sys_act, t, U.T)

    ours()
    r = aeroftc.simulate(ac, cmd, failed="stabilizer", H=H, t_final=60.0)
    assert not r.within_limits                     # the limits are really active
    t1, t1c = best(ours), best(theirs)
    t2, t2c = best(ours_act), best(theirs_act)

    # -- a batch of 100 scenarios -------------------------------------------
    commands = ["stabilizer:step:-7.5@1", "stabilizer:step:-3@1", "stabilizer:doublet:-4:2@1",
                "rudder:doublet:5:2@1", "aileron_left:step:4@1", "elevator_left:sine:3:0.2@1",
                "stabilizer:ramp:-6:3@1", "rudder:step:-5@2,stabilizer:step:-2@1"]
    failures = ["stabilizer", "rudder", "aileron_left", "elevator_left"]
    laws = ["none", "pinv", "selected"]
    runs = [Scenario(c, label=f"healthy {c}") for c in commands[:4]]
    runs += [Scenario(c, failed=f, law=law) for f in failures for law in laws for c in commands]
    assert len(runs) == 100
    systems = []
    for sc in runs:
        Hs = aeroftc.simulation.resolve_law(ac, sc.failed, sc.law)
        f = aeroftc.parse_failures(sc.failed, ac.surfaces).effectiveness
        systems.append((control.ss(ac.A, (ac.B * f) @ Hs, np.eye(8), 0),
                        aeroftc.parse_command(sc.command).evaluate(t, ac.surfaces).T))

    def ours_batch() -> None:
        aeroftc.simulate_many(ac, runs, t_final=60.0)

    def theirs_batch() -> None:
        for s, u in systems:
            control.forced_response(s, t, u)

    def ours_loop() -> None:
        for sc in runs:
            aeroftc.simulate(ac, sc.command, failed=sc.failed, H=sc.law, t_final=60.0)

    b = aeroftc.simulate_many(ac, runs, t_final=60.0)
    t3, t3c, t3l = best(ours_batch, repeat=3), best(theirs_batch, repeat=3), \
        best(ours_loop, repeat=3)

    # -- closed loop -----------------------------------------------------------
    law = ControlLaw([[-1.0], [-1.0]], measure=["omega_z"],
                     channels=["elevator_left", "elevator_right"], name="pitch damper")
    P = control.ss(ac.A, ac.B, np.eye(8), 0)
    Kf = np.zeros((8, 8))
    Kf[0, 3] = Kf[1, 3] = -1.0
    cl = control.feedback(P, Kf)

    def ours_cl() -> None:
        aeroftc.simulate(ac, cmd, controller=law, t_final=60.0)

    def theirs_cl() -> None:
        control.forced_response(cl, t, U.T)

    t4, t4c = best(ours_cl), best(theirs_cl)

    print(f"airliner, 60 s at 100 Hz (6001 samples), best of 5 (batch: of 3); "
          f"numpy {np.__version__}, python-control {control.__version__}")
    print(f"1 run, limits active            ours {t1 * 1e3:8.1f} ms   forced_response "
          f"{t1c * 1e3:8.1f} ms   ratio {t1 / t1c:5.2f}")
    print(f"1 run, lags + rate limits       ours {t2 * 1e3:8.1f} ms   forced_response "
          f"{t2c * 1e3:8.1f} ms   ratio {t2 / t2c:5.2f}")
    print(f"100 scenarios, simulate_many    ours {t3 * 1e3:8.1f} ms   100 x forced_response "
          f"{t3c * 1e3:8.1f} ms   ratio {t3 / t3c:5.2f}   "
          f"({b.discretisations} discretisations; 100 x simulate {t3l * 1e3:.0f} ms, "
          f"batch {t3l / t3:.1f}x faster)")
    print(f"1 run, closed loop (damper)     ours {t4 * 1e3:8.1f} ms   forced_response "
          f"{t4c * 1e3:8.1f} ms   ratio {t4 / t4c:5.2f}")


if __name__ == "__main__":
    main()
