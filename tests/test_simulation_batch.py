"""simulate_many at scale: chunks, what the caller keeps, and the memory estimate.

The reference for every chunked run is the same batch in one chunk (and single
``simulate`` calls, whose own tests check them against python-control and closed
forms); the decimated and summary results are compared sample by sample with the
full-rate run.
"""

from __future__ import annotations

import importlib
import tracemalloc

import numpy as np
import pytest

import aeroftc
from aeroftc import Controller
from aeroftc.errors import SimulationError

sim = importlib.import_module("aeroftc.simulation")
AC = aeroftc.airliner()
LAW = Controller([[-1.0]], measure=["omega_z"], channels=["elevator_left"], name="damper")


def _runs() -> list[aeroftc.Scenario]:
    return aeroftc.scenarios(["stabilizer:step:-7.5@1", "rudder:doublet:5:2@1",
                              "aileron_left:step:4@0.5"],
                             failures=[None, "stabilizer", "aileron_left"],
                             laws=["none", "pinv", "selected"], controllers=[None, LAW])


def _same(a: aeroftc.SimulationResult, b: aeroftc.SimulationResult) -> None:
    assert a.label == b.label
    scale = max(1.0, float(np.max(np.abs(b.states))))
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(a.deflection_deg, b.deflection_deg, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.demand_deg, b.demand_deg, rtol=0, atol=1e-10)
    for ua, ub in zip(a.limit_use, b.limit_use, strict=True):
        assert ua.time_on_limit_s == ub.time_on_limit_s and ua.intervals == ub.intervals
        assert ua.peak_ratio == pytest.approx(ub.peak_ratio, rel=1e-12, abs=1e-12)


def test_chunked_equals_one_chunk(monkeypatch: pytest.MonkeyPatch) -> None:
    runs = _runs()
    whole = aeroftc.simulate_many(AC, runs, t_final=4.0)
    monkeypatch.setattr(sim, "SIM_CHUNK_BYTES", 1)          # one scenario per chunk
    single = aeroftc.simulate_many(AC, runs, t_final=4.0)
    monkeypatch.setattr(sim, "SIM_CHUNK_BYTES", 3 * sim._sim_bytes_per_scenario(AC, 401, None))
    threes = aeroftc.simulate_many(AC, runs, t_final=4.0)
    assert len(whole) == len(runs) > 20
    for a, b, c in zip(single, threes, whole, strict=True):
        _same(a, c)
        _same(b, c)


def test_decimated_and_summary_results_are_samples_of_the_full_run() -> None:
    runs = _runs()[:8]
    full = aeroftc.simulate_many(AC, runs, t_final=6.0)
    dec = aeroftc.simulate_many(AC, runs, t_final=6.0, every=7)
    summ = aeroftc.simulate_many(AC, runs, t_final=6.0, keep="summary")
    for f, d, s in zip(full, dec, summ, strict=True):
        np.testing.assert_array_equal(d.time, f.time[::7])
        np.testing.assert_array_equal(d.states, f.states[::7])
        np.testing.assert_array_equal(d.deflection_deg, f.deflection_deg[::7])
        np.testing.assert_array_equal(s.time, f.time[-1:])
        np.testing.assert_array_equal(s.states, f.states[-1:])
        assert d.limit_use == f.limit_use == s.limit_use       # always from every step
        assert d.within_limits == f.within_limits == s.within_limits
        assert s.to_dict()["t_final"] == 6.0


def test_reused_buffers_across_chunks_change_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """keep='summary' reuses the chunk arrays from chunk to chunk (open and closed loop,
    lagged and rate-limited actuators, allocator): each result equals its full-rate run."""
    tau = np.array([0.05, 0.05, 0, 0.08, 0, 0, 0.1, 0.1])
    ac = aeroftc.Aircraft(A=AC.A, B=AC.B, states=AC.states, surfaces=AC.surfaces,
                          lower_deg=AC.lower_deg, upper_deg=AC.upper_deg,
                          rate_limits_deg_s=np.full(8, 25.0), time_constants_s=tau)
    runs = _runs()[::2]
    runs.append(aeroftc.Scenario("stabilizer:step:-5@0.2", failed="stabilizer",
                                 allocator=lambda u: np.clip(u, -3, 3), label="alloc"))
    monkeypatch.setattr(sim, "SIM_CHUNK_BYTES", 1)          # one scenario per chunk
    full = aeroftc.simulate_many(ac, runs, t_final=3.0)     # fresh arrays per chunk
    summ = aeroftc.simulate_many(ac, runs, t_final=3.0, keep="summary")
    dec = aeroftc.simulate_many(ac, runs, t_final=3.0, every=3)
    for f, s, d in zip(full, summ, dec, strict=True):
        np.testing.assert_array_equal(s.states, f.states[-1:])
        np.testing.assert_array_equal(d.deflection_deg, f.deflection_deg[::3])
        np.testing.assert_array_equal(d.feedback_deg, f.feedback_deg[::3])
        assert s.limit_use == f.limit_use == d.limit_use


@pytest.mark.parametrize("keep, every", [("all", 1), ("all", 10), ("summary", 1)])
def test_memory_estimate_bounds_what_is_allocated(keep: str, every: int,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sim, "SIM_CHUNK_BYTES", 2**20)
    runs = _runs()[::3]
    steps = 1001
    sim_kept = len(range(steps)[sim._kept_samples(keep, every, steps)])
    aeroftc.simulate_many(AC, runs[:2], t_final=10.0)       # warm caches outside the trace
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        batch = aeroftc.simulate_many(AC, runs, t_final=10.0, keep=keep, every=every)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    est = sim.simulation_memory(len(runs), sim_kept, AC, steps=steps, controller_order=0)
    assert len(batch) == len(runs)
    assert peak <= est, (peak, est)
    if keep == "all" and every == 1:
        assert est <= 3 * peak                    # not a vacuous bound


def test_refuses_before_simulating_and_says_what_to_keep() -> None:
    runs = [aeroftc.Scenario("stabilizer:step:-5@1")] * 1000
    with pytest.raises(SimulationError, match=r"GiB.*keep='summary'.*every") as exc:
        aeroftc.simulate_many(AC, runs, t_final=600.0, max_memory=2**30)
    assert "1,000 scenarios" in str(exc.value)
    ok = aeroftc.simulate_many(AC, runs[:3], t_final=600.0, keep="summary", max_memory=2**30)
    assert ok[0].time.tolist() == [600.0]
    for bad in ({"keep": "some"}, {"every": 0}, {"every": 1.5}, {"every": True},
                {"max_memory": 0}, {"max_memory": "1GB"}):
        with pytest.raises(SimulationError):
            aeroftc.simulate_many(AC, runs[:1], t_final=1.0, **bad)


# --- the time-major batch engine against separate calls ---------------------------------
def _random_command(rng: np.random.Generator) -> str:
    parts = []
    for _ in range(int(rng.integers(1, 4))):
        ch = AC.surfaces[int(rng.integers(len(AC.surfaces)))]
        a, at = round(float(rng.uniform(-12, 12)), 3), round(float(rng.uniform(0, 1.5)), 2)
        kind = ["step", "doublet", "ramp", "sine", "pulse"][int(rng.integers(5))]
        if kind == "step":
            parts.append(f"{ch}:step:{a}@{at}")
        elif kind == "sine":
            parts.append(f"{ch}:sine:{a}:{round(float(rng.uniform(0.1, 2)), 2)}@{at}")
        else:
            parts.append(f"{ch}:{kind}:{a}:{round(float(rng.uniform(0.2, 1.5)), 2)}@{at}")
    return ",".join(parts)


def _random_runs(rng: np.random.Generator, count: int, *, closed: bool) -> list[aeroftc.Scenario]:
    failures = [None, "stabilizer", "rudder@0.5", "aileron_left,elevator_right",
                {"rudder": 0.3, "stabilizer": 0.0}]
    runs = []
    for i in range(count):
        f = failures[int(rng.integers(len(failures)))]
        law: object = ["none", "pinv", "xi=0"][int(rng.integers(3))]
        if rng.random() < 0.15:
            law = np.eye(8) + 0.3 * rng.standard_normal((8, 8))
        x0 = None if rng.random() < 0.6 else 0.5 * rng.standard_normal(8)
        ctl = LAW if closed and rng.random() < 0.3 else None
        alloc = None
        if closed and rng.random() < 0.1:
            law, alloc = None, (lambda u: np.clip(1.5 * u, -6.0, 6.0))
        runs.append(aeroftc.Scenario(_random_command(rng), failed=f, law=law, controller=ctl,
                                     allocator=alloc, x0=x0, label=f"run {i}"))
    return runs


def _close(a: aeroftc.SimulationResult, b: aeroftc.SimulationResult) -> None:
    """Within 1e-12 of each history's own scale; the limit use to 1e-12, its periods equal."""
    assert a.label == b.label
    for x, y in ((a.states, b.states), (a.deflection_deg, b.deflection_deg),
                 (a.demand_deg, b.demand_deg), (a.feedback_deg, b.feedback_deg),
                 (a.pilot_deg, b.pilot_deg), (a.outputs, b.outputs)):
        assert x.shape == y.shape
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * max(1.0, float(np.abs(y).max())))
    for ua, ub in zip(a.limit_use, b.limit_use, strict=True):
        assert ua.intervals == ub.intervals
        assert (ua.time_on_limit_s, ua.time_rate_limited_s) == \
            (ub.time_on_limit_s, ub.time_rate_limited_s)
        for f in ("peak_ratio", "peak_demand_deg", "max_demand_deg", "min_demand_deg"):
            assert getattr(ua, f) == pytest.approx(getattr(ub, f), rel=1e-12, abs=1e-12)


def _lagged() -> aeroftc.Aircraft:
    tau = np.array([0.05, 0.05, 0, 0.08, 0, 0, 0.1, 0.1])
    rate = np.array([30.0, 30.0, np.inf, 20.0, 40.0, 40.0, 25.0, 25.0])
    return aeroftc.Aircraft(A=AC.A, B=AC.B, states=AC.states, surfaces=AC.surfaces,
                            lower_deg=AC.lower_deg, upper_deg=AC.upper_deg,
                            rate_limits_deg_s=rate, time_constants_s=tau)


@pytest.mark.parametrize("model", ["plain", "lagged"])
def test_batch_equals_separate_simulate_calls(model: str,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """Random open- and closed-loop scenarios (total and partial failures, random laws and
    x0, allocators; actuator lags and rate limits): the batch — one time block, and many
    small ones — gives the separate calls' histories to 1e-12 and the same limit use."""
    ac = AC if model == "plain" else _lagged()
    rng = np.random.default_rng(16 if model == "plain" else 61)
    runs = _random_runs(rng, 40, closed=True)
    tf = 3.0
    alone = [aeroftc.simulate(ac, r.command, failed=r.failed, H=r.law, controller=r.controller,
                              allocator=r.allocator, x0=r.x0, label=r.label, t_final=tf)
             for r in runs]
    batch = aeroftc.simulate_many(ac, runs, t_final=tf)
    assert sum(r.controller is None and r.allocator is None for r in runs) >= sim._STEPWISE_FROM
    assert any(not r.within_limits for r in alone)
    # time blocks of 7 steps for the largest group of open-loop runs (more for smaller ones)
    nz = 8 + int(np.count_nonzero(ac.time_constants_s)) if ac.time_constants_s is not None else 8
    groups: dict[str, int] = {}
    for r in runs:
        if r.controller is None and r.allocator is None:
            groups[str(r.failed)] = groups.get(str(r.failed), 0) + 1
    monkeypatch.setattr(sim, "SIM_CHUNK_BYTES",
                        8 * max(groups.values()) * sim._open_bytes_per_step(8, nz) * 7)
    blocks = aeroftc.simulate_many(ac, runs, t_final=tf)
    for a, b, c in zip(batch, blocks, alone, strict=True):
        _close(a, c)
        _close(b, c)
    if model == "lagged":
        assert any(u.time_rate_limited_s > 0 for r in alone for u in r.limit_use)


def test_batch_small_and_large_use_both_propagations(monkeypatch: pytest.MonkeyPatch) -> None:
    """Below _STEPWISE_FROM scenarios the state advances in blocks of steps per scenario,
    from it one step at a time for the batch: the two agree to 1e-12."""
    runs = _random_runs(np.random.default_rng(3), 20, closed=False)
    step = aeroftc.simulate_many(AC, runs, t_final=5.0)
    monkeypatch.setattr(sim, "_STEPWISE_FROM", 10**9)
    blocked = aeroftc.simulate_many(AC, runs, t_final=5.0)
    for a, b in zip(step, blocked, strict=True):
        _close(a, b)


def _brute_limit_use(time: np.ndarray, demand: np.ndarray, rate_hit: np.ndarray,
                     lo: np.ndarray, hi: np.ndarray, dt: float) -> list[tuple]:
    """Periods beyond a limit, counts and extremes by a plain loop over the samples (the
    masks themselves from the engine's tolerance test)."""
    over, under = sim._outside(demand, lo, hi)
    out = []
    for j in range(demand.shape[1]):
        intervals = []
        for mask, side in ((over[:, j], "upper"), (under[:, j], "lower")):
            k = 0
            while k < mask.size:
                if mask[k]:
                    e = k
                    while e < mask.size and mask[e]:
                        e += 1
                    intervals.append((float(time[k]), float(min(time[e - 1] + dt, time[-1])),
                                      side))
                    k = e
                else:
                    k += 1
        on = sum(bool(over[k, j] or under[k, j]) for k in range(mask.size - 1))
        rate = sum(bool(rate_hit[k, j]) for k in range(mask.size - 1))
        out.append((sorted(intervals), round(on * dt, 12), round(rate * dt, 12),
                    float(demand[:, j].max()), float(demand[:, j].min())))
    return out


@pytest.mark.parametrize("limits", ["airliner", "not holding 0"])
@pytest.mark.parametrize("block", [1, 2, 7, 50])
def test_tally_in_blocks_equals_a_plain_loop(block: int, limits: str) -> None:
    """The limit bookkeeping fed in time blocks (edges carried across, sparse change search,
    masks only for the columns whose block extremes leave the limits) gives the periods,
    times and extremes of a plain loop over every sample — also for limits that do not
    hold 0 (every demand then counts as beyond, on the side of the 0)."""
    rng = np.random.default_rng(block)
    S, N, n, dt = 5, 61, 8, 0.1
    time = np.arange(N) * dt
    lo, hi = (np.asarray(v, float).copy() for v in AC.limits_deg)
    if limits != "airliner":
        lo[2], hi[2] = 1.5, 10.0               # above 0
        lo[5], hi[5] = -20.0, -0.5             # below 0
    # piecewise-constant demands that cross the limits, touch them and sit on them
    levels = rng.choice([-30.0, -1.0, 0.0, 2.0, 30.0], size=(S, 12, n))
    demand = np.repeat(levels, 6, axis=1)[:, :N]
    demand[0, :, 0] = hi[0]                                    # exactly on the limit
    demand[1, -1, 1] = 99.0                                    # beyond at t_final only
    rate_hit = rng.random((S, N, n)) < 0.2
    tally = sim._Tally(S, n, N, lo, hi)
    D, R = demand.transpose(1, 0, 2).copy(), rate_hit.transpose(1, 0, 2).copy()
    for t0 in range(0, N, block):
        tally.add(D[t0:t0 + block], R[t0:t0 + block])
    uses = tally.uses(time, AC.surfaces, dt)
    for s in range(S):
        ref = _brute_limit_use(time, demand[s], rate_hit[s], lo, hi, dt)
        for u, (iv, on, rate, dmax, dmin) in zip(uses[s], ref, strict=True):
            assert list(u.intervals) == iv
            assert (u.time_on_limit_s, u.time_rate_limited_s) == (on, rate)
            assert (u.max_demand_deg, u.min_demand_deg) == (dmax, dmin)
    assert any(u.intervals for row in uses for u in row)
    assert uses[1][1].intervals[-1][1] == time[-1]


def test_batch_equals_an_independent_zoh_recursion_with_clipping() -> None:
    """An independent reference (not aeroftc's engine): scipy.signal.lsim with a held input
    (ZOH) of the clipped demand ``clip(H u)`` through ``B·diag(effectiveness)``, for a batch
    big enough to take the step-by-step batched propagation, limits active."""
    import scipy.signal

    rng = np.random.default_rng(7)
    lo, hi = (np.asarray(v, float) for v in AC.limits_deg)
    eff = np.ones(8)
    eff[list(AC.surfaces).index("stabilizer")] = 0.0
    runs = []
    for i in range(2 * sim._STEPWISE_FROM):
        H = np.eye(8) + 0.4 * rng.standard_normal((8, 8))
        runs.append(aeroftc.Scenario(_random_command(rng), failed="stabilizer", law=H,
                                     x0=0.3 * rng.standard_normal(8), label=f"run {i}"))
    batch = aeroftc.simulate_many(AC, runs, t_final=4.0)
    clipped = 0
    for r, res in zip(runs, batch, strict=True):
        H = np.asarray(r.law)
        demand = res.pilot_deg @ H.T
        np.testing.assert_allclose(res.demand_deg, demand, rtol=0, atol=1e-12)
        defl = np.clip(demand, lo, hi)
        clipped += int(np.any(defl != demand))
        np.testing.assert_allclose(res.deflection_deg, defl, rtol=0, atol=1e-12)
        _, _, x = scipy.signal.lsim((AC.A, AC.B * eff, np.eye(8), np.zeros((8, 8))), defl,
                                    res.time, X0=r.x0, interp=False)
        scale = max(1.0, float(np.abs(x).max()))
        np.testing.assert_allclose(res.states, x, rtol=0, atol=1e-9 * scale)
    assert clipped >= 3                     # the limits did act in several runs


@pytest.mark.parametrize("every", [1, 5])
def test_kept_pilot_demand_and_deflection_of_the_open_loop_engine(every: int) -> None:
    """The open-loop engine keeps only the states through the run; the pilot, the demand and
    (ideal actuators, no rate limit) the deflection are sampled at the kept times at the end.
    Checked against independent formulas — the command's own ``evaluate``, ``clip(H u)`` —
    and against the per-step closed-loop engine (the same runs with a zero-gain controller);
    a run whose demand never leaves the limits shares its demand's array (no copy kept)."""
    rng = np.random.default_rng(5)
    lo, hi = (np.asarray(v, float) for v in AC.limits_deg)
    zero = Controller([[0.0]], measure=["omega_z"], channels=["elevator_left"], name="zero")
    runs = []
    for i in range(2 * sim._STEPWISE_FROM):
        cmd = _random_command(rng) if i % 4 else f"rudder:step:{0.1 * i}@0.5"   # some inside
        law: object = ["none", "pinv", np.eye(8) + 0.3 * rng.standard_normal((8, 8))][i % 3]
        runs.append(aeroftc.Scenario(cmd, failed="stabilizer" if i % 2 else None, law=law,
                                     x0=None if i % 5 else 0.2 * rng.standard_normal(8),
                                     label=f"run {i}"))
    runs.append(aeroftc.Scenario(runs[3].command, failed=runs[3].failed, law=runs[3].law,
                                 x0=np.ones(8), label="same command and law as run 3"))
    batch = aeroftc.simulate_many(AC, runs, t_final=3.0, every=every)
    loop = aeroftc.simulate_many(AC, [aeroftc.Scenario(r.command, failed=r.failed, law=r.law,
                                                       controller=zero, x0=r.x0, label=r.label)
                                      for r in runs], t_final=3.0, every=every)
    shared = beyond = 0
    for r, res, ref in zip(runs, batch, loop, strict=True):
        np.testing.assert_array_equal(
            res.pilot_deg, aeroftc.parse_command(r.command).evaluate(res.time, AC.surfaces))
        H = sim.resolve_law(AC, aeroftc.parse_failures(r.failed, AC.surfaces), r.law)
        np.testing.assert_allclose(res.demand_deg, res.pilot_deg @ H.T, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(res.deflection_deg, np.clip(res.demand_deg, lo, hi))
        inside = bool(np.all(res.demand_deg <= hi) and np.all(res.demand_deg >= lo))
        if inside and res.within_limits:
            assert np.shares_memory(res.deflection_deg, res.demand_deg)
            shared += 1
        if not inside:
            assert not np.shares_memory(res.deflection_deg, res.demand_deg)
            beyond += 1
        _close(res, ref)
        for a in (res.time, res.states, res.pilot_deg, res.demand_deg, res.deflection_deg):
            assert not a.flags.writeable
    assert shared >= 3 and beyond >= 3


def test_results_built_without_init_are_the_constructed_ones() -> None:
    """The batch builds its SimulationResults without the frozen ``__init__`` (sim._frozen):
    each has the fields, in order, and the repr of the instance the constructor builds
    from them, and the class has no ``__post_init__`` to skip; its LimitUse records equal,
    hash, repr and pickle as the constructed ones."""
    import dataclasses
    import pickle

    assert not hasattr(aeroftc.LimitUse, "__post_init__")
    batch = aeroftc.simulate_many(AC, _runs(), t_final=3.0)
    names = [f.name for f in dataclasses.fields(aeroftc.LimitUse)]
    seen = 0
    for res in batch:
        for u in res.limit_use:
            ref = aeroftc.LimitUse(**{k: getattr(u, k) for k in names})
            assert list(vars(u)) == list(vars(ref)) == names
            assert u == ref and hash(u) == hash(ref) and repr(u) == repr(ref)
            assert pickle.loads(pickle.dumps(u)) == ref
            assert all(type(getattr(u, k)) is type(getattr(ref, k)) for k in names)
            seen += bool(u.intervals)
    assert seen >= 2
    # the results likewise (SimulationResult compares by identity: compare the fields)
    fields = [f.name for f in dataclasses.fields(aeroftc.SimulationResult)]
    assert not hasattr(aeroftc.SimulationResult, "__post_init__")
    for res in batch:
        ref = aeroftc.SimulationResult(**{k: getattr(res, k) for k in fields})
        assert list(vars(res)) == list(vars(ref)) == fields
        assert repr(res) == repr(ref)
        assert dataclasses.replace(res, label="x").states is res.states


@pytest.mark.parametrize("model", ["plain", "lagged"])
def test_in_place_blas_step_equals_numpy_product_and_add(model: str,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """The batch's step ``z_{k+1} = z_k Φᵀ + Γ w_k`` by one in-place BLAS call (scipy's
    dgemm, β = 1, on the transposed views) gives the numpy product-and-add's states, and
    the states of an independent recursion to 1e-12."""
    ac = AC if model == "plain" else _lagged()
    runs = _random_runs(np.random.default_rng(11), 3 * sim._STEPWISE_FROM, closed=False)
    runs = [aeroftc.Scenario(r.command, failed="stabilizer", law=r.law, x0=r.x0,
                             label=r.label) for r in runs]     # one group: the batched steps
    assert sim._gemm_in_place() is not None
    blas = aeroftc.simulate_many(ac, runs, t_final=2.0)
    monkeypatch.setattr(sim, "_GEMM", [None])
    plain = aeroftc.simulate_many(ac, runs, t_final=2.0)
    plant = sim._plant(ac, aeroftc.parse_failures("stabilizer", ac.surfaces).effectiveness,
                       0.01)
    for a, b in zip(blas, plain, strict=True):
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.deflection_deg, b.deflection_deg)
        if model == "plain":                # ideal actuators: w is the deflection
            z = a.states[0].copy()
            for k in range(a.time.size - 1):
                z = plant.Phi @ z + plant.Gam @ a.deflection_deg[k]
                scale = max(1.0, float(np.abs(a.states).max()))
                assert np.abs(z - a.states[k + 1]).max() <= 1e-12 * scale
