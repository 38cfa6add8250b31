"""The least-error law inside the limits (aeroftc.constrained).

Evidence: (1) limits checked by brute force at every vertex of the envelope
(a linear map's extremes over a box are at vertices) on small cases; (2) an
independent formulation — one linear constraint per (surface, vertex) instead
of the per-entry sum, solved by scipy's SLSQP — reaches the same error;
(3) optimality: no feasible law we can construct (paper 1's steps, the front's
laws and random laws, each scaled row by row into the limits) has a smaller
error; (4) the two QP back-ends agree.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import minimize

import aeroftc
from aeroftc import (
    ReconfigurationError,
    failure_envelope,
    pareto_front,
    reconfigure,
    reconfigure_within_limits,
    worst_case_deflection,
)

# A solver-reported optimum is within this of the true one: DAQP solves to ~1e-9 and the
# ridge (1e-9 relative) moves ε² by ≤ ρ‖H‖²; 1e-6 absolute on ε is well above both.
EPS_TOL = 1e-6


def vertices(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array(list(itertools.product(*zip(lo, hi, strict=True))))


def scale_into_limits(H: np.ndarray, env, lims) -> np.ndarray:
    """Make any law admissible by scaling each row (zeroing it if a 0-limit side is crossed)."""
    H = H.copy()
    lo, hi = lims
    wc = worst_case_deflection(H, env, lims, rtol=0.0)
    for i in range(H.shape[0]):
        a = 1.0
        if wc.max_deg[i] > hi[i]:
            a = min(a, hi[i] / wc.max_deg[i] if hi[i] > 0 else 0.0)
        if wc.min_deg[i] < lo[i]:
            a = min(a, lo[i] / wc.min_deg[i] if lo[i] < 0 else 0.0)
        H[i] *= a
    assert worst_case_deflection(H, env, lims).within_limits
    return H


def small_problem(seed: int, m: int = 3, n: int = 4):
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(m, n))
    lo = -rng.uniform(5, 30, n)
    hi = rng.uniform(5, 30, n)
    if seed % 2:
        lo[-1] = 0.0                 # a spoiler-like surface 0..hi
    return B, (lo, hi)


# ---------------------------------------------------------------- brute force

@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("env", [1.0, 0.5, 0.25])
def test_limits_hold_at_every_vertex(seed: int, env: float) -> None:
    B, lims = small_problem(seed)
    res = reconfigure_within_limits(B, [seed % 3], envelope=env, limits=lims)
    clo, chi = res.envelope
    D = vertices(clo, chi) @ res.H.T              # every vertex's deflections
    span = lims[1] - lims[0]
    assert np.all(D <= lims[1] + 1e-9 * span) and np.all(D >= lims[0] - 1e-9 * span)
    np.testing.assert_allclose(D.max(axis=0), res.worst_case.max_deg, atol=1e-9)
    np.testing.assert_allclose(D.min(axis=0), res.worst_case.min_deg, atol=1e-9)
    assert np.all(res.H[seed % 3] == 0.0)        # no command to the failed surface
    assert res.within_limits and res.status == "optimal"


@pytest.mark.parametrize("seed", range(5))
def test_independent_vertex_formulation_with_slsqp(seed: int) -> None:
    B, lims = small_problem(seed + 100, m=3, n=3)
    failed = [0]
    env = 0.5
    res = reconfigure_within_limits(B, failed, envelope=env, limits=lims)
    lo, hi = lims
    V = vertices(lo * env, hi * env)
    live = [1, 2]
    Bf = B.copy()
    Bf[:, 0] = 0.0

    def unpack(x: np.ndarray) -> np.ndarray:
        H = np.zeros((3, 3))
        H[live] = x.reshape(2, 3)
        return H

    def obj(x: np.ndarray) -> float:
        return float(np.sum((B - Bf @ unpack(x)) ** 2))

    cons = [{"type": "ineq", "fun": lambda x: (hi[live][None, :] - V @ unpack(x)[live].T).ravel()},
            {"type": "ineq", "fun": lambda x: (V @ unpack(x)[live].T - lo[live][None, :]).ravel()}]
    best = np.inf
    for x0 in (np.zeros(6), scale_into_limits(np.eye(3), (lo * env, hi * env), lims)[live].ravel()):
        sol = minimize(obj, x0, constraints=cons, method="SLSQP",
                       options={"ftol": 1e-14, "maxiter": 500})
        H = unpack(sol.x)
        if worst_case_deflection(H, (lo * env, hi * env), lims, rtol=1e-6).within_limits:
            best = min(best, float(np.linalg.norm(B - Bf @ H)))
    assert np.isfinite(best)
    # SLSQP converges to ~1e-7 in ε here; the QP optimum can only be lower or equal.
    assert res.eps == pytest.approx(best, abs=1e-5)
    assert res.eps <= best + EPS_TOL


# ---------------------------------------------------------------- optimality

AIRLINER_CASES = [("stabilizer", 1.0), ("stabilizer", 0.5), ("stabilizer", 0.25),
                  ("aileron_left", 0.5), ("spoiler_left", 0.25),
                  (["elevator_left", "elevator_right"], 0.5)]


@pytest.mark.parametrize(("failed", "frac"), AIRLINER_CASES, ids=str)
@pytest.mark.parametrize("kind", ["uniform", "failed-full"])
def test_no_constructed_feasible_law_is_better(failed, frac, kind) -> None:
    ac = aeroftc.airliner()
    env = frac if kind == "uniform" else failure_envelope(ac, failed, frac)
    res = reconfigure_within_limits(ac, failed, envelope=env)
    assert res.within_limits
    lims = ac.limits_deg
    rec = reconfigure(ac, failed, envelope=env)
    candidates = [s.H for s in rec.steps]
    front = pareto_front(ac, failed)
    candidates += [front.at_power(x * front.mu_pinv).H for x in (0.01, 0.05, 0.2, 0.5)]
    rng = np.random.default_rng(0)
    lost = rec.failure.lost
    for _ in range(20):
        H = rec.steps[-1].H + 0.3 * rng.normal(size=(8, 8))
        H[lost] = 0.0
        candidates.append(H)
    Bf = rec.B_f
    for H in candidates:
        ok = worst_case_deflection(H, res.envelope, lims).within_limits
        for Hc in ([H] if ok else []) + [scale_into_limits(H, res.envelope, lims)]:
            eps = float(np.linalg.norm(ac.B - Bf @ Hc))
            assert res.eps <= eps + EPS_TOL


def test_paper_law_violates_limits_and_optimum_does_not() -> None:
    """Issue 8: the selected law (μ = 2.5912) asks the spoilers (0..55°) for negative deflection."""
    ac = aeroftc.airliner()
    rec = reconfigure(ac, "stabilizer", envelope=failure_envelope(ac, "stabilizer", 0.25))
    wc = rec.selected.worst_case
    k = ac.surfaces.index("spoiler_left")
    assert wc.min_deg[k] < -0.1 and not wc.within_limits
    res = reconfigure_within_limits(ac, "stabilizer",
                                    envelope=failure_envelope(ac, "stabilizer", 0.25))
    assert res.worst_case.min_deg[k] >= -1e-9 and res.within_limits


def test_beats_the_paper_law_where_that_law_is_admissible() -> None:
    """Nose-up stabilizer commands only (−12…0°), healthy channels × 0.1: paper 1's
    selected law (ξ = 3) is admissible there, and the optimum must not be worse."""
    ac = aeroftc.airliner()
    lo, hi = failure_envelope(ac, "stabilizer", 0.1)
    hi = hi.copy()
    hi[2] = 0.0
    rec = reconfigure(ac, "stabilizer", envelope=(lo, hi))
    assert rec.selected.xi == 3 and rec.selected.within_limits     # the premise
    res = reconfigure_within_limits(ac, "stabilizer", envelope=(lo, hi))
    assert res.within_limits
    assert res.eps <= rec.selected.eps + EPS_TOL
    assert res.eps < 0.9 * rec.selected.eps                          # and clearly better here


def test_unbounded_limits_give_the_unconstrained_minimum() -> None:
    B, _ = small_problem(3)
    inf = np.full(4, np.inf)
    res = reconfigure_within_limits(B, [1], envelope=(-np.ones(4), np.ones(4)), limits=(-inf, inf))
    front = pareto_front(B, [1])
    assert res.eps == pytest.approx(front.eps_floor, abs=1e-6)


def test_solvers_agree() -> None:
    ac = aeroftc.airliner()
    env = failure_envelope(ac, "stabilizer", 0.5)
    a = reconfigure_within_limits(ac, "stabilizer", envelope=env, solver="daqp")
    b = reconfigure_within_limits(ac, "stabilizer", envelope=env, solver="clarabel")
    assert a.solver == "daqp" and b.solver == "clarabel"
    # Clarabel's default tolerances (1e-8) leave ε ~1e-7 above DAQP's active-set answer.
    assert a.eps == pytest.approx(b.eps, abs=1e-5)


def test_weights_trade_rows() -> None:
    ac = aeroftc.airliner()
    env = failure_envelope(ac, "stabilizer", 0.5)
    plain = reconfigure_within_limits(ac, "stabilizer", envelope=env)
    w = np.ones(8)
    w[3] = 10.0                      # pitch-rate row matters 10x
    weighted = reconfigure_within_limits(ac, "stabilizer", envelope=env, weights=w)
    Bf = ac.B * np.array([1, 1, 0, 1, 1, 1, 1, 1.0])

    def werr(H):
        return float(np.linalg.norm(w[:, None] * (ac.B - Bf @ H)))

    assert weighted.weighted_eps == pytest.approx(werr(weighted.H), rel=1e-12)
    assert werr(weighted.H) <= werr(plain.H) + EPS_TOL
    assert plain.eps <= weighted.eps + EPS_TOL


def test_failure_envelope() -> None:
    ac = aeroftc.airliner()
    lo, hi = failure_envelope(ac, "stabilizer", 0.25)
    assert (lo[2], hi[2]) == (-12.0, 5.0)
    assert (lo[3], hi[3]) == (-27 * 0.25, 27 * 0.25)


def test_to_dict_is_json_ready() -> None:
    import json

    res = reconfigure_within_limits(aeroftc.airliner(), "stabilizer", envelope=0.5)
    d = json.loads(json.dumps(res.to_dict()))
    assert d["within_limits"] is True and len(d["H"]) == 8


# ---------------------------------------------------------------- bad input

def test_bad_input_messages() -> None:
    B = np.eye(2)
    with pytest.raises(ReconfigurationError, match="needs surface limits"):
        reconfigure_within_limits(B, [0])
    with pytest.raises(ReconfigurationError, match="excludes 0"):
        reconfigure_within_limits(B, [0], limits=([-1, 1], [1, 2]), envelope=([-1, -1], [1, 1]))
    with pytest.raises(ReconfigurationError, match="excludes 0"):
        # surface 1 must stay in [1, 2] while its channel spans [1, 3]: refused up front (with
        # limits that contain 0, H = 0 is always feasible, so the QP is never infeasible)
        reconfigure_within_limits(B, [0], limits=([-1, 1], [1, 2]), envelope=([-1, 1], [1, 3]))
    with pytest.raises(ReconfigurationError, match="unbounded"):
        reconfigure_within_limits(B, [0], limits=([-1, -np.inf], [1, np.inf]))
    with pytest.raises(ReconfigurationError, match="no effectiveness"):
        reconfigure_within_limits(np.array([[1.0, 0.0]]), [0], limits=([-1, -1], [1, 1]))
    with pytest.raises(ReconfigurationError, match="weights"):
        reconfigure_within_limits(B, [0], limits=([-1, -1], [1, 1]), weights=[1, -1])
    with pytest.raises(ReconfigurationError, match="not an installed"):
        reconfigure_within_limits(B, [0], limits=([-1, -1], [1, 1]), solver="nope")
    with pytest.raises(ReconfigurationError, match="regularization"):
        reconfigure_within_limits(B, [0], limits=([-1, -1], [1, 1]), regularization=-1)
    with pytest.raises(ValueError):
        reconfigure_within_limits(B, [0], limits=([-1, -1], [1, 1]), envelope=-0.5)


def _polish_row_by_row(H, env, lims):
    """The repair as first written, one row at a time (the reference for the vectorised one)."""
    from aeroftc.reconfiguration import worst_case_deflection

    H = H.copy()
    clo, chi = env
    lo, hi = lims
    for i in range(H.shape[0]):
        for _ in range(2):
            wc = worst_case_deflection(H[i:i + 1], env, (lo[i:i + 1], hi[i:i + 1]), rtol=0.0)
            dmax, dmin = float(wc.max_deg[0]), float(wc.min_deg[0])
            if dmax > hi[i]:
                if hi[i] <= 0:
                    H[i, np.maximum(H[i] * clo, H[i] * chi) > 0] = 0.0
                else:
                    H[i] *= hi[i] / dmax
                wc = worst_case_deflection(H[i:i + 1], env, (lo[i:i + 1], hi[i:i + 1]), rtol=0.0)
                dmin = float(wc.min_deg[0])
            if dmin < lo[i]:
                if lo[i] >= 0:
                    H[i, np.minimum(H[i] * clo, H[i] * chi) < 0] = 0.0
                else:
                    H[i] *= lo[i] / dmin
    return H


@pytest.mark.parametrize("seed", range(40))
def test_polish_all_rows_at_once_is_the_row_by_row_repair(seed):
    """The vectorised solver-tolerance repair gives the row-by-row result (to rounding) and
    leaves every row inside its limits (the envelope and the limits contain 0; some limits
    are 0 on one side, as spoilers; some rows need no repair)."""
    from aeroftc.constrained import _polish
    from aeroftc.reconfiguration import box_extremes

    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(1, 9)), int(rng.integers(1, 9))
    H = rng.normal(size=(n, k)) * rng.choice([0.5, 1.0, 3.0], size=(n, 1))
    H[rng.random((n, k)) < 0.2] = 0.0
    clo, chi = -rng.uniform(0.0, 2.0, k), rng.uniform(0.0, 2.0, k)
    lo, hi = -rng.uniform(0.5, 3.0, n), rng.uniform(0.5, 3.0, n)
    lo[rng.random(n) < 0.25] = 0.0            # spoiler-like: 0 … hi
    hi[rng.random(n) < 0.15] = 0.0            # 0 on the upper side
    hi[rng.random(n) < 0.1] = np.inf          # unlimited side
    env, lims = (clo, chi), (lo, hi)
    got = _polish(H, env, lims)
    want = _polish_row_by_row(H, env, lims)
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)
    dmax, dmin = box_extremes(got, env)
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    assert np.all(dmax <= hi + 1e-12 * span) and np.all(dmin >= lo - 1e-12 * span)
