"""The continuous power–error front (aeroftc.front).

Evidence: (1) an independent generic convex solver (Clarabel, as a second-order
cone program built here from the definition min ε s.t. ‖K‖_F ≤ μ) reaches the
same error; (2) the closed form (B_fᵀB_f + λI)⁻¹B_fᵀΔB, computed without the
SVD, gives the same law; (3) properties the theory guarantees (hypothesis);
(4) paper 1's discrete steps lie on or above the front.
"""

from __future__ import annotations

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import aeroftc
from aeroftc import ReconfigurationError, pareto_front, reconfigure

AIRLINER_FAILURES = ["stabilizer", "rudder", "aileron_left", ["elevator_left", "elevator_right"],
                     "spoiler_left", ["stabilizer", "rudder"], {"rudder": 0.5}]


def socp_front_error(B: np.ndarray, f: np.ndarray, mu: float) -> tuple[float, np.ndarray]:
    """min ‖ΔB − B_f K‖_F s.t. ‖K‖_F ≤ mu, as a conic program solved by Clarabel.

    Variables x = (vec K, t); cones: (t, vec ΔB − (I⊗B_f) vec K) ∈ SOC and
    (mu, vec K) ∈ SOC.  Nothing of aeroftc is used.
    """
    m, n = B.shape
    Bf = B * f
    dB = B - Bf
    nk = n * n
    AK = np.kron(np.eye(n), Bf)                        # vec(B_f K), column-major vec
    A1 = np.zeros((1 + m * n, nk + 1))
    A1[0, -1] = -1.0
    A1[1:, :nk] = AK
    b1 = np.concatenate([[0.0], dB.reshape(-1, order="F")])
    A2 = np.zeros((1 + nk, nk + 1))
    A2[1:, :nk] = -np.eye(nk)
    b2 = np.concatenate([[mu], np.zeros(nk)])
    A = sp.csc_matrix(np.vstack([A1, A2]))
    b = np.concatenate([b1, b2])
    P = sp.csc_matrix((nk + 1, nk + 1))
    q = np.zeros(nk + 1)
    q[-1] = 1.0
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = 1e-10
    sol = clarabel.DefaultSolver(P, q, A, b, [clarabel.SecondOrderConeT(1 + m * n),
                                              clarabel.SecondOrderConeT(1 + nk)], s).solve()
    assert str(sol.status) in ("Solved", "AlmostSolved")
    x = np.array(sol.x)
    return float(x[-1]), x[:nk].reshape((n, n), order="F")


def random_problem(seed: int, m: int = 4, n: int = 5, n_failed: int = 1):
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(m, n))
    f = np.ones(n)
    f[rng.choice(n, n_failed, replace=False)] = 0.0
    return B, f


# ---------------------------------------------------------------- against a convex solver

@pytest.mark.parametrize("seed", range(6))
def test_front_matches_generic_conic_solver(seed: int) -> None:
    B, f = random_problem(seed, m=4, n=5, n_failed=1 + seed % 2)
    front = pareto_front(B, f)
    for frac in (0.05, 0.3, 0.7, 0.95):
        mu = frac * front.mu_pinv
        law = front.at_power(mu)
        eps_socp, K_socp = socp_front_error(B, f, mu)
        # Clarabel at 1e-10 gap: its error agrees to ~1e-7 (interior-point accuracy).
        assert law.eps == pytest.approx(eps_socp, rel=1e-6, abs=1e-8)
        # our law is feasible and no worse than the conic solver's (up to its tolerance)
        assert law.mu <= mu * (1 + 1e-12)
        assert law.eps <= eps_socp + 1e-8


@pytest.mark.parametrize("seed", range(4))
def test_law_equals_closed_form_without_svd(seed: int) -> None:
    B, f = random_problem(seed + 10, m=5, n=6, n_failed=2)
    Bf = B * f
    dB = B - Bf
    front = pareto_front(B, f)
    law = front.at_power(0.4 * front.mu_pinv)
    K = np.linalg.solve(Bf.T @ Bf + law.lam * np.eye(6), Bf.T @ dB)
    np.testing.assert_allclose(law.K, K, rtol=1e-9, atol=1e-12 * np.abs(K).max())
    assert law.eps == pytest.approx(float(np.linalg.norm(dB - Bf @ K)), rel=1e-10)


# ---------------------------------------------------------------- paper 1's steps

@pytest.mark.parametrize("failed", AIRLINER_FAILURES, ids=str)
def test_paper_steps_lie_on_or_above_the_front(failed: object) -> None:
    ac = aeroftc.airliner()
    rec = reconfigure(ac, failed)
    front = pareto_front(ac, failed)
    for s in rec.steps:
        eps_front = float(front.error_at(s.mu))
        # 1e-12 relative: both are evaluated to ~1e-15; equality holds at the ends (ξ = 0)
        assert eps_front <= s.eps + 1e-12 * max(1.0, front.eps_zero), (s.xi, eps_front, s.eps)


def test_airliner_stabilizer_front_beats_paper_at_selected_power() -> None:
    ac = aeroftc.airliner()
    rec = reconfigure(ac, "stabilizer")
    sel = rec.selected
    assert sel is not None and sel.mu == pytest.approx(2.5912, abs=5e-5)  # paper 1, Table 1
    law = pareto_front(ac, "stabilizer").at_power(sel.mu)
    assert law.mu == pytest.approx(sel.mu, rel=1e-12)
    assert law.eps < sel.eps                      # strictly: the paper's law is not Tikhonov
    assert law.active and law.lam > 0


def test_pseudo_inverse_end_and_zero_end() -> None:
    ac = aeroftc.airliner()
    rec = reconfigure(ac, "stabilizer")
    front = pareto_front(ac, "stabilizer")
    pinv = front.at_power(1e9)
    assert not pinv.active and pinv.lam == 0.0
    np.testing.assert_allclose(pinv.H, rec.pseudo_inverse.H, atol=1e-10)
    zero = front.at_power(0.0)
    assert zero.mu == 0.0
    assert zero.eps == pytest.approx(float(np.linalg.norm(ac.B[:, 2])), rel=1e-12)


def test_at_power_is_exact() -> None:
    front = pareto_front(aeroftc.airliner(), "stabilizer")
    for mu in np.geomspace(1e-6, front.mu_pinv * (1 - 1e-9), 25):
        law = front.at_power(mu)
        assert law.mu == pytest.approx(mu, rel=1e-11)


def test_worst_case_attached_when_limits_known() -> None:
    front = pareto_front(aeroftc.airliner(), "stabilizer", envelope=0.5)
    law = front.at_power(1.0)
    assert law.worst_case is not None
    assert pareto_front(np.eye(2), [0]).at_power(0.1).worst_case is None


def test_curve_is_monotone() -> None:
    mu, eps = pareto_front(aeroftc.airliner(), "stabilizer").curve(100)
    assert np.all(np.diff(mu) >= -1e-12) and np.all(np.diff(eps) <= 1e-12)


# ---------------------------------------------------------------- properties

matrices = st.tuples(st.integers(2, 5), st.integers(2, 6), st.integers(0, 2**31 - 1))


@settings(max_examples=40, deadline=None)
@given(matrices, st.floats(0.01, 0.99))
def test_front_is_a_lower_bound_of_any_law_of_that_power(dims, frac) -> None:
    m, n, seed = dims
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(m, n))
    f = np.ones(n)
    f[rng.integers(n)] = 0.0
    front = pareto_front(B, f)
    if front.mu_pinv == 0:
        return
    mu = frac * front.mu_pinv
    law = front.at_power(mu)
    Bf = B * f
    dB = B - Bf
    for _ in range(5):
        K = rng.normal(size=(n, n))
        K *= mu / np.linalg.norm(K)
        assert law.eps <= np.linalg.norm(dB - Bf @ K) + 1e-12
    # TSVD steps of paper 1 (eq. 28) at their own powers
    for s in reconfigure(B, f).steps:
        assert front.error_at(s.mu) <= s.eps + 1e-10 * max(1.0, front.eps_zero)


@settings(max_examples=40, deadline=None)
@given(matrices, st.lists(st.floats(0.0, 1.2), min_size=2, max_size=6))
def test_front_error_non_increasing_and_kkt(dims, fracs) -> None:
    m, n, seed = dims
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(m, n))
    f = rng.uniform(0, 1, n)
    f[0] = 0.0
    front = pareto_front(B, f)
    mus = np.sort(np.array(fracs)) * front.mu_pinv
    eps = front.error_at(mus)
    assert np.all(np.diff(eps) <= 1e-12 * max(1.0, front.eps_zero))
    assert np.all(eps >= front.eps_floor - 1e-12) and np.all(eps <= front.eps_zero + 1e-12)
    law = front.at_power(float(mus[len(mus) // 2]))
    if law.active and np.isfinite(law.lam):
        # stationarity of the Lagrangian: B_fᵀ(B_f K − ΔB) + λ K = 0
        Bf = B * f
        g = Bf.T @ (Bf @ law.K - (B - Bf)) + law.lam * law.K
        assert np.linalg.norm(g) <= 1e-9 * max(1.0, np.linalg.norm(Bf.T @ (B - Bf)))


# ---------------------------------------------------------------- bad input

def test_bad_input() -> None:
    front = pareto_front(aeroftc.airliner(), "stabilizer")
    with pytest.raises(ReconfigurationError, match="expected a number >= 0"):
        front.at_power(-1.0)
    with pytest.raises(ReconfigurationError, match="expected a number >= 0"):
        front.at_power(float("nan"))
    with pytest.raises(ReconfigurationError, match="expected a number >= 0"):
        front.at_lambda(-1.0)
    with pytest.raises(ReconfigurationError, match="rank 0"):
        pareto_front(np.array([[1.0, 0.0], [2.0, 0.0]]), [0])
    with pytest.raises(ReconfigurationError, match="rank_tol"):
        pareto_front(np.eye(2), [0], rank_tol=-1)


def test_plot_front_draws_front_and_steps() -> None:
    from aeroftc.plots import plot_front

    ac = aeroftc.airliner()
    front = pareto_front(ac, "stabilizer")
    rec = reconfigure(ac, "stabilizer")
    opt = aeroftc.reconfigure_within_limits(ac, "stabilizer", envelope=0.5)
    fig = plot_front(front, rec, laws=[("constrained optimum", opt)])
    ax = fig.axes[0]
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert any("front" in s for s in labels) and any("paper 1" in s for s in labels)
    steps = next(ln for ln in ax.get_lines() if "paper 1" in ln.get_label())
    assert len(steps.get_xdata()) == len(rec.distinct_steps())   # ξ = 1 duplicates ξ = 0
