"""Tests of aeroftc.lti: the Hessenberg frequency response, conversions, ZOH with delays, Padé.

Independent references: python-control 0.10.2 (``StateSpace.frequency_response``,
``c2d``), scipy (``cont2discrete``, ``expm``), closed forms (1/(s+1)^k, e^{-sτ}).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from aeroftc.errors import LoopError
from aeroftc.lti import (
    StateSpaceData,
    as_state_space,
    block_diagonal,
    evaluate,
    frequency_response_array,
    pade_delay,
    sample_delay,
    series,
    zoh_discretize,
)


@pytest.fixture(autouse=True)
def _seed() -> None:
    np.random.seed(20261213)  # noqa: NPY002 - control.rss uses the global generator


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def _pc_response(sys: control.StateSpace, w: np.ndarray) -> np.ndarray:
    r = sys.frequency_response(w).complex
    return np.asarray(r).reshape(sys.noutputs, sys.ninputs, w.size)


@pytest.mark.parametrize("n, p, m", [(1, 1, 1), (2, 1, 1), (4, 2, 3), (7, 3, 2), (20, 2, 2),
                                     (50, 4, 1), (30, 1, 5)])
@pytest.mark.parametrize("seed", [0, 1])
def test_equals_python_control(n: int, p: int, m: int, seed: int) -> None:
    # python-control (without slycot) solves (jωI - A) x = B per frequency with LAPACK;
    # both are backward stable, so the relative difference is a few eps times the
    # conditioning of jωI - A; 1e-9 is the accuracy bar.
    np.random.seed(seed + 100 * n)  # noqa: NPY002 - control.rss uses the global generator
    sys = control.rss(n, p, m, strictly_proper=False)
    w = np.concatenate([[0.0], np.logspace(-3, 3, 300)])
    ref = _pc_response(sys, w)
    for method in ("schur", "hessenberg"):
        ours = frequency_response_array(sys, w, method=method)
        assert ours.shape == (p, m, w.size)
        assert _rel_err(ours, ref) < 1e-9, method


@pytest.mark.parametrize("n, p, m", [(3, 2, 2), (12, 1, 3), (25, 3, 1)])
def test_discrete_equals_python_control(n: int, p: int, m: int) -> None:
    sys = control.c2d(control.rss(n, p, m), 0.05)
    w = np.linspace(0.0, math.pi / 0.05, 400)
    assert _rel_err(frequency_response_array(sys, w), _pc_response(sys, w)) < 1e-9


def test_defective_A_jordan_block() -> None:
    # A = -I + N (one Jordan block of size 8): G(s) = 1/(s+1)^8 exactly.  Eigen-
    # decomposition methods lose ~eps^(1/8) here; the Hessenberg solve keeps ~eps.
    n = 8
    A = -np.eye(n) + np.eye(n, k=1)
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    w = np.logspace(-2, 2, 200)
    for method in ("schur", "hessenberg"):
        g = frequency_response_array(StateSpaceData(A, B, C, [[0.0]]), w, method=method)[0, 0]
        assert _rel_err(g, 1.0 / (1j * w + 1.0) ** n) < 1e-12, method


def test_double_integrator_and_pole_on_grid_gives_inf_without_warning() -> None:
    g = StateSpaceData([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    r = frequency_response_array(g, [0.0, 2.0])[0, 0]
    assert not np.isfinite(r[0])
    assert r[1] == pytest.approx(-0.25, rel=1e-14)


def test_wide_system_uses_dual_and_agrees() -> None:
    sys = control.rss(9, 1, 6)
    w = np.logspace(-2, 2, 50)
    assert _rel_err(frequency_response_array(sys, w), _pc_response(sys, w)) < 1e-9


def test_evaluate_off_axis_matches_direct_solve() -> None:
    rng = np.random.default_rng(3)
    A, B, C = rng.normal(size=(5, 5)), rng.normal(size=(5, 2)), rng.normal(size=(3, 5))
    D = rng.normal(size=(3, 2))
    s = np.array([0.3 + 2j, -1.5 + 0.1j, 4.0 + 0j])
    got = evaluate(StateSpaceData(A, B, C, D), s)
    for k, sk in enumerate(s):
        ref = C @ np.linalg.solve(sk * np.eye(5) - A, B) + D
        assert np.allclose(got[:, :, k], ref, rtol=1e-12, atol=0)


def test_static_gain_and_transfer_function_conversion() -> None:
    K = np.array([[1.0, 2.0], [3.0, 4.0]])
    r = frequency_response_array(K, [0.0, 5.0])
    assert r.shape == (2, 2, 2) and np.all(r[:, :, 1] == K)
    # MIMO transfer function (python-control cannot convert it without slycot)
    G = control.tf([[[1.0], [1.0, 2.0]], [[3.0], [1.0, 0.0]]],
                   [[[1.0, 1.0], [1.0, 3.0]], [[1.0, 2.0, 1.0], [1.0, 5.0]]])
    w = np.logspace(-1, 1, 20)
    ours = frequency_response_array(G, w)
    ref = np.asarray(G.frequency_response(w).complex).reshape(2, 2, -1)
    assert _rel_err(ours, ref) < 1e-12


def test_improper_transfer_function_rejected() -> None:
    with pytest.raises(LoopError, match="improper"):
        as_state_space(control.tf([1.0, 0.0, 0.0], [1.0, 1.0]))


def test_bad_inputs() -> None:
    with pytest.raises(LoopError, match="non-finite"):
        StateSpaceData([[np.nan]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(LoopError, match="shape"):
        StateSpaceData(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), [[0.0]])
    with pytest.raises(LoopError, match="expected a python-control"):
        as_state_space("not a system")
    with pytest.raises(LoopError, match="dt"):
        StateSpaceData([[0.5]], [[1.0]], [[1.0]], [[0.0]], dt=-1.0)
    with pytest.raises(LoopError, match="1-D"):
        frequency_response_array(np.eye(2), np.ones((2, 2)))
    with pytest.raises(LoopError, match="method"):
        frequency_response_array(control.rss(3, 1, 1), [1.0], method="eig")


@given(st.floats(0.01, 2.0), st.integers(2, 10))
@settings(max_examples=25, deadline=None)
def test_pade_is_all_pass_and_accurate_at_low_frequency(tau: float, order: int) -> None:
    g = pade_delay(tau, order)
    w = np.linspace(0.0, 20.0, 200) / tau
    r = frequency_response_array(g, w)[0, 0]
    assert np.allclose(np.abs(r), 1.0, rtol=0, atol=1e-9)  # all-pass
    low = w * tau < 0.5 * order  # well inside the approximation's range
    # phase error of the [n/n] Padé approximant grows like (ωτ)^(2n+1); below ωτ = n/2
    # it is far below 1e-3 rad for n >= 2
    assert np.max(np.abs(np.angle(r[low] * np.exp(1j * w[low] * tau)))) < 1e-2
    assert g.D[0, 0] == pytest.approx((-1.0) ** order)


def test_zoh_matches_python_control() -> None:
    sys = control.rss(5, 2, 3)
    ours = zoh_discretize(as_state_space(sys), 0.1)
    ref = control.c2d(sys, 0.1, "zoh")
    assert np.allclose(ours.A, ref.A, rtol=1e-12, atol=1e-13)
    assert np.allclose(ours.B, ref.B, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("tau", [0.0, 0.1, 0.23, 0.05, 0.37])
def test_zoh_with_input_delay_matches_fine_simulation(tau: float) -> None:
    # Independent reference: sample the continuous system at h = T/10 with scipy (ZOH), the
    # input held constant over each T, delayed by tau = whole number of h steps.
    T, sub = 0.1, 10
    h = T / sub
    rng = np.random.default_rng(7)
    A = rng.normal(size=(3, 3)) - np.eye(3)
    B = rng.normal(size=(3, 1))
    C = rng.normal(size=(1, 3))
    D = np.array([[0.4]])
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, C, D), h, method="zoh")
    u = rng.normal(size=40)
    shift = int(round(tau / h))
    x = np.zeros(3)
    y_ref = []
    u_fine = np.repeat(u, sub)  # held over each T
    u_del = np.concatenate([np.zeros(shift), u_fine])[: u_fine.size]
    for k in range(u_fine.size):
        if k % sub == 0:
            y_ref.append(float((C @ x)[0] + D[0, 0] * u_del[k]))
        x = Ad @ x + Bd[:, 0] * u_del[k]
    g = zoh_discretize(StateSpaceData(A, B, C, D), T, input_delay=[tau])
    xs = np.zeros(g.n_states)
    y = []
    for k in range(u.size):
        y.append(float((g.C @ xs)[0] + g.D[0, 0] * u[k]))
        xs = g.A @ xs + g.B[:, 0] * u[k]
    assert np.allclose(y, y_ref, rtol=1e-10, atol=1e-12)


def test_sample_delay_and_connections() -> None:
    d = sample_delay(3, dt=0.1)
    w = np.linspace(0.1, 30.0, 7)
    assert np.allclose(frequency_response_array(d, w)[0, 0], np.exp(-3j * w * 0.1), atol=1e-13)
    a = as_state_space(control.tf([1.0], [1.0, 1.0]))
    b = as_state_space(control.tf([2.0], [1.0, 3.0]))
    ser = frequency_response_array(series(a, b), w)[0, 0]
    assert np.allclose(ser, 2.0 / ((1j * w + 1.0) * (1j * w + 3.0)), rtol=1e-13)
    bd = frequency_response_array(block_diagonal([a, b]), w)
    assert np.allclose(bd[1, 1], 2.0 / (1j * w + 3.0)) and np.all(bd[0, 1] == 0)


@given(st.integers(1, 9), st.integers(1, 3), st.integers(1, 3), st.integers(0, 10_000),
       st.booleans())
@settings(max_examples=30, deadline=None)
def test_property_equals_direct_solve_including_defective(n: int, m: int, p: int, seed: int,
                                                          defective: bool) -> None:
    # A = V J V^-1 with J a single Jordan block (defective) or random; the reference is a
    # dense LAPACK solve of (sI - A) X = B at each frequency, in the same floating point.
    rng = np.random.default_rng(seed)
    if defective:
        J = np.eye(n) * rng.uniform(-2.0, -0.1) + np.eye(n, k=1)
        V = rng.normal(size=(n, n)) + 3 * np.eye(n)
        A = V @ J @ np.linalg.inv(V)
    else:
        A = rng.normal(size=(n, n))
    B, C, D = rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m))
    w = np.array([0.05, 0.7, 3.0, 40.0]) + 0.013
    ref = np.stack([C @ np.linalg.solve(1j * wk * np.eye(n) - A, B) + D for wk in w], axis=2)
    cond = max(np.linalg.cond(1j * wk * np.eye(n) - A) for wk in w)
    for method in ("auto", "schur", "hessenberg"):
        got = frequency_response_array(StateSpaceData(A, B, C, D), w, method=method)
        # both backward stable: error <~ n eps cond(sI - A) relative to the scale of the terms
        scale = np.abs(C).sum() * np.abs(B).sum() * max(
            np.linalg.norm(np.linalg.inv(1j * wk * np.eye(n) - A), 2) for wk in w) + np.abs(D).max()
        assert np.max(np.abs(got - ref)) <= 1e-13 * n * cond * scale + 1e-300, method


# ---------------------------------------------------------------------------
# clustered and near-defective eigenvalues: the default engine keeps full accuracy


def _mp_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``C (sI − A)⁻¹ B`` of the floating-point data, solved in 40-digit arithmetic (SISO)."""
    import mpmath

    with mpmath.workdps(40):
        Am, Bm, Cm = (mpmath.matrix(x.tolist()) for x in (A, B, C))
        out = []
        for x in s:
            X = mpmath.lu_solve(mpmath.mpc(complex(x)) * mpmath.eye(A.shape[0]) - Am, Bm)
            out.append(complex((Cm * X)[0, 0]))
    return np.array(out)


def test_clustered_poles_of_a_transfer_function_at_full_accuracy() -> None:
    # issue 11: L(s) = 2.7 (s+1)² / ((s−ε)²(s+ε)), ε = 1e-6.  The balanced companion form
    # has scalings 7.6e-6 … 4.2e6; the Schur basis mixes them and the product cancels
    # (5e-4 relative error measured).  Ground truth: the polynomials evaluated directly.
    eps = 1e-6
    num = 2.7 * np.polymul([1, 1], [1, 1])
    den = np.polymul(np.polymul([1, -eps], [1, -eps]), [1, eps])
    sys = control.tf(num, den)
    w = np.logspace(-3, 4, 400)
    exact = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    from aeroftc import lti

    assert lti._engine(as_state_space(sys), "auto") == "hessenberg"
    assert _rel_err(frequency_response_array(sys, w)[0, 0], exact) < 1e-14
    # the defect:
    assert _rel_err(frequency_response_array(sys, w, method="schur")[0, 0], exact) > 1e-6


@pytest.mark.parametrize("form", ["jordan", "tf2ss", "scaled"])
def test_triple_integrator_as_a_state_space(form: str) -> None:
    J = np.eye(3, k=1)
    B, C = np.array([[0.0], [0.0], [1.0]]), np.array([[1.0, 0.0, 0.0]])
    if form == "jordan":
        sys = StateSpaceData(J, B, C, [[0.0]])
    elif form == "tf2ss":
        sys = as_state_space(control.ss(control.tf([1.0], [1.0, 0.0, 0.0, 0.0])))
    else:
        S = np.diag([1e-3, 1.0, 1e3])
        sys = StateSpaceData(np.linalg.solve(S, J @ S), np.linalg.solve(S, B), C @ S, [[0.0]])
    w = np.logspace(-3, 3, 200)
    assert _rel_err(frequency_response_array(sys, w)[0, 0], 1.0 / (1j * w) ** 3) < 1e-14


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 3), st.floats(-2.0, 0.5), st.floats(0.1, 10.0), st.integers(0, 2**31 - 1))
def test_rotated_jordan_block_as_accurate_as_a_dense_solve(size: int, lam: float, c: float,
                                                           seed: int) -> None:
    # a Jordan block seen through a random rotation: the eigenvalues split by eps^(1/k) and the
    # response is ill-conditioned in itself.  The default engine must be as good as a dense
    # complex solve per frequency (both against the 40-digit solution of the same data).
    rng = np.random.default_rng(seed)
    J = lam * np.eye(size) + c * np.eye(size, k=1)
    Q, _ = np.linalg.qr(rng.normal(size=(size, size)))
    A = Q @ J @ Q.T
    B, C = Q[:, [size - 1]], Q.T[[0]]
    w = np.logspace(-2, 2, 12)
    s = 1j * w
    truth = _mp_response(A, B, C, s)
    dense = np.array([(C @ np.linalg.solve(x * np.eye(size) - A, B))[0, 0] for x in s])
    got = frequency_response_array(StateSpaceData(A, B, C, [[0.0]]), w)[0, 0]
    err_dense = np.max(np.abs(dense - truth) / np.abs(truth))
    assert np.max(np.abs(got - truth) / np.abs(truth)) <= max(err_dense, 1e-13)


def test_repeated_poles_of_decoupled_blocks_stay_on_a_fast_engine_not_hessenberg() -> None:
    # identical actuators / Padé blocks give equal eigenvalues without any Jordan coupling:
    # no reason to leave the fast engine (the lateral loop has two of each)
    import aeroftc
    from aeroftc import lti

    loop = aeroftc.lateral_example()
    assert lti._engine(as_state_space(loop.state_space()), "auto") in ("schur", "modal")
    g = StateSpaceData(-np.eye(4), np.ones((4, 2)), np.ones((2, 4)), np.zeros((2, 2)))
    assert lti._engine(g, "auto") in ("schur", "modal")


# ---------------------------------------------------------------------------
# the modal engine (method="auto" on well-conditioned eigenvector bases)


def _dense(ss: StateSpaceData, x: np.ndarray) -> np.ndarray:
    n = ss.n_states
    return np.stack([ss.C @ np.linalg.solve(xk * np.eye(n) - ss.A, ss.B) + ss.D for xk in x],
                    axis=2)


def _normwise(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(a - b, axis=(0, 1)) / np.linalg.norm(b, axis=(0, 1))))


@pytest.mark.parametrize("n, m", [(3, 1), (20, 8), (60, 2), (120, 4)])
def test_modal_engine_agrees_with_dense_solve_and_schur(n: int, m: int) -> None:
    # random stable systems with real and complex poles: the default engine is the modal
    # one, and it is as close to a dense LAPACK solve per frequency as the Schur engine is
    from aeroftc import lti

    np.random.seed(7 * n + m)  # noqa: NPY002 - control.rss uses the global generator
    ss = as_state_space(control.rss(n, m, m, strictly_proper=False))
    w = np.concatenate([[0.0], np.logspace(-2, 3, 200)])
    assert lti._engine(ss, "auto", w.size) == "modal"
    ref = _dense(ss, 1j * w)
    auto = frequency_response_array(ss, w)
    schur = frequency_response_array(ss, w, method="schur")
    assert _normwise(auto, ref) <= max(2 * _normwise(schur, ref), 1e-14)
    assert _rel_err(auto, ref) <= max(2 * _rel_err(schur, ref), 1e-13)
    # off the axis too (Nyquist indentations), and discrete
    x = np.array([0.3 + 2j, -0.05 + 0.7j, 5.0 - 1j])
    ref = _dense(ss, x)
    assert _normwise(evaluate(ss, x), ref) <= max(
        2 * _normwise(evaluate(ss, x, method="schur"), ref), 1e-14)


def test_modal_engine_discrete_and_wide() -> None:
    np.random.seed(3)  # noqa: NPY002 - control.rss uses the global generator
    sysd = control.c2d(control.rss(30, 2, 5), 0.05)
    w = np.linspace(0.0, math.pi / 0.05, 300)
    got = frequency_response_array(sysd, w)
    assert got.shape == (2, 5, w.size)
    assert _rel_err(got, _pc_response(sysd, w)) < 1e-9


def test_modal_engine_refused_for_ill_conditioned_eigenvectors() -> None:
    # strongly non-normal A (distinct eigenvalues, large coupling): the modal sum would
    # cancel (its error grows like eps·κ(V)); the guard keeps the Schur back substitution
    from aeroftc import lti

    rng = np.random.default_rng(5)
    n = 12
    T = np.diag(-rng.uniform(0.05, 3.0, n)) + 2.0 * np.triu(rng.normal(size=(n, n)), 1)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    ss = StateSpaceData(Q @ T @ Q.T, rng.normal(size=(n, 1)), rng.normal(size=(1, n)),
                        [[0.0]])
    w = np.logspace(-2, 2, 50)  # enough points for the modal engine to be worth its setup
    assert float(lti._modal_form(ss)[4]) > lti._MODAL_COND_PER_STATE * n
    assert lti._engine(ss, "auto", w.size) == "schur"
    assert np.array_equal(frequency_response_array(ss, w),
                          frequency_response_array(ss, w, method="schur"))
    # what the guard prevents: the modal sum is far less accurate here
    truth = _mp_response(ss.A, ss.B, ss.C, 1j * w)  # 40 digits
    modal = lti._modal_response(ss, 1j * w)[0][0, 0]
    assert _rel_err(modal, truth) > 100 * _rel_err(frequency_response_array(ss, w)[0, 0], truth)


def test_modal_engine_pole_on_the_grid_and_few_points() -> None:
    from aeroftc import lti

    # undamped pair ±2j and a real pole at -1: exact response at 1 and 2 rad/s
    A = np.array([[0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    B = np.array([[1.0], [0.0], [1.0]])
    C = np.array([[1.0, 0.0, 1.0]])
    ss = StateSpaceData(A, B, C, [[0.0]])
    w = np.array([1.0, 2.0, 3.0] + np.linspace(4.0, 10.0, 20).tolist())
    assert lti._engine(ss, "auto", w.size) == "modal"
    g = frequency_response_array(ss, w)[0, 0]
    s = 1j * np.delete(w, 1)
    assert np.allclose(np.delete(g, 1), s / (s**2 + 4) + 1 / (s + 1), rtol=1e-14)
    # on the pole: inf, or as large as the rounding of ±2j allows (a NaN fails)
    assert not np.isnan(g[1]) and not abs(g[1]) < 1e12
    # few points on a large system: the O(n³) eigenvectors are not worth it
    np.random.seed(11)  # noqa: NPY002 - control.rss uses the global generator
    big = as_state_space(control.rss(80, 1, 1))
    assert lti._engine(big, "auto", 100) == "schur"
    assert lti._engine(big, "auto", 1000) == "modal"


@pytest.mark.parametrize("order", [2, 4])
def test_modal_engine_keeps_repeated_eigenvalues_together(order: int) -> None:
    # the lateral loop's identical actuators and Padé blocks give exactly repeated
    # eigenvalues, whose eigenvectors in a Schur basis are ill-determined (κ₁ ~ 1e13); the
    # modal form keeps each cluster as one block (back substitution) and stays as accurate
    # as the Schur engine
    import aeroftc
    from aeroftc import lti

    ss = aeroftc.lateral_example().state_space(pade_order=order)
    T, Bt, Ct, _ = lti._schur_cached(ss)
    plain = lti._modal_terms(T, Bt, Ct, np.full(lti._diagonal_blocks(T)[0].size, -1))
    limit = lti._MODAL_COND_PER_STATE * ss.n_states
    assert float(plain[4]) > limit
    w = np.concatenate([[0.0], np.logspace(-2, 3, 200)])
    assert lti._engine(ss, "auto", w.size) == "modal"
    form = lti._modal_form(ss)
    assert float(form[4]) <= limit and form[5].shape[0] >= 2
    ref = _dense(ss, 1j * w)
    schur = frequency_response_array(ss, w, method="schur")
    got = frequency_response_array(ss, w)
    assert _normwise(got, ref) <= max(2 * _normwise(schur, ref), 1e-14)
    assert _rel_err(got, ref) <= max(2 * _rel_err(schur, ref), 1e-13)


def test_modal_terms_with_every_eigenvalue_in_one_cluster() -> None:
    # two identical lightly damped pairs (-1 ± 2j twice): the grouped form has no
    # eigenvectors left, only the cluster's block, and still gives the exact response
    from aeroftc import lti

    ss = StateSpaceData(np.kron(np.eye(2), [[-1.0, 2.0], [-2.0, -1.0]]),
                        [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, -1.0]],
                        [[1.0, 2.0, 0.0, -1.0]], np.zeros((1, 2)))
    T, Bt, Ct, _ = lti._schur_cached(ss)
    st, sz, lam = lti._diagonal_blocks(T)
    label = lti._clusters(lam, sz, float(np.abs(T).max()))
    assert (label == label[0]).all() and label[0] >= 0
    form = lti._modal_terms(T, Bt, Ct, label)
    assert form[5].shape == (4, 4) and form[3].shape == (2, 0)
    lti._FORM_CACHE[("modal", id(ss))] = ((ss.A, ss.B, ss.C), form)
    s = 1j * np.array([0.5, 2.0, 3.0]) + 0.1
    assert np.abs(lti._modal_response(ss, s)[0] - _dense(ss, s)).max() < 1e-14


@pytest.mark.parametrize("n", [4, 6, 8])
def test_auto_is_accurate_in_the_roll_off_of_a_strictly_proper_cascade(n: int) -> None:
    # 1/((s+1)(s+2)...(s+n)): a well-conditioned eigenvector basis (κ₁ ≈ 7), but in the
    # roll-off the modal terms decay like 1/s while their sum decays like 1/s^n; before the
    # a-posteriori check the default engine was off by 1.4e3 (n = 6) and 8e9 (n = 8) relative
    lam = np.arange(1.0, n + 1)
    A = np.diag(-lam) + np.diag(np.ones(n - 1), -1)
    B = np.zeros((n, 1))
    B[0] = 1
    C = np.zeros((1, n))
    C[0, -1] = 1
    ss = StateSpaceData(A, B, C, np.zeros((1, 1)))
    w = np.logspace(-1, 4, 400)
    truth = 1 / np.prod([1j * w + k for k in lam], axis=0)
    g = frequency_response_array(ss, w)[0, 0]
    assert np.max(np.abs(g - truth) / np.abs(truth)) < 1e-10
