"""Tests of the fast paths of aeroftc.lti's frequency response.

The eigenvectors of the Schur form by LAPACK ``dtrevc`` (checked against their definition
``T v = λ v`` and against numpy's eigenvalues, and the ``dgeev`` fallback against the same
references), the in-place BLAS update of the back substitution (against a dense product),
the Schur engine with several right-hand sides at poles close to the jω axis (against a
dense LAPACK solve per frequency) and the modal engine's cancellation bound (a majorant
of the dense ``|Kt|·|W|`` product it replaces, computed here from the modal form).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from aeroftc import lti
from aeroftc.lti import StateSpaceData, as_state_space, frequency_response_array


def _dense(ss: StateSpaceData, x: np.ndarray) -> np.ndarray:
    n = ss.n_states
    return np.stack([ss.C @ np.linalg.solve(xk * np.eye(n) - ss.A, ss.B) + ss.D for xk in x],
                    axis=2)


def _check_eigenvectors(T: np.ndarray, wr: np.ndarray, wi: np.ndarray, vr: np.ndarray) -> None:
    n = T.shape[0]
    lam = wr + 1j * wi
    ref = np.linalg.eigvals(T)
    # the same spectrum (matched greedily, tolerance of a backward-stable eigensolver)
    left = list(ref)
    for x in lam:
        k = int(np.argmin([abs(x - y) for y in left]))
        assert abs(x - left[k]) <= 1e-10 * max(1.0, float(np.abs(T).max()))
        left.pop(k)
    j = 0
    while j < n:
        if wi[j] > 0:
            v = vr[:, j] + 1j * vr[:, j + 1]
            assert wi[j + 1] == -wi[j] and wr[j + 1] == wr[j]
            step = 2
        else:
            assert wi[j] == 0
            v = vr[:, j].astype(complex)
            step = 1
        assert np.linalg.norm(v) == pytest.approx(1.0, rel=1e-12)
        res = np.linalg.norm(T @ v - lam[j] * v)
        assert res <= 1e-13 * n * max(1.0, float(np.abs(T).max()))
        j += step


@given(st.integers(1, 80), st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_schur_eigenvectors_satisfy_their_definition(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    T, _ = scipy.linalg.schur(rng.normal(size=(n, n)), output="real")
    wr, wi, vr, info = lti._quasi_triangular_eig(T)
    assert info == 0
    _check_eigenvectors(T, wr, wi, vr)


@given(st.integers(1, 40), st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_dtrevc_eigenvectors_at_every_size(n: int, seed: int) -> None:
    # dtrevc itself also below _TREVC_MIN (where dgeev is used for speed)
    rng = np.random.default_rng(seed)
    T, _ = scipy.linalg.schur(rng.normal(size=(n, n)), output="real")
    old = lti._TREVC_MIN
    try:
        lti._TREVC_MIN = 0
        wr, wi, vr, info = lti._quasi_triangular_eig(T)
    finally:
        lti._TREVC_MIN = old
    assert info == 0
    _check_eigenvectors(T, wr, wi, vr)


def test_schur_eigenvectors_use_dtrevc_and_the_dgeev_fallback_agrees(
        monkeypatch: pytest.MonkeyPatch) -> None:
    assert lti._lapack_trevc() is not None  # scipy's cython_lapack table has dtrevc
    rng = np.random.default_rng(3)
    T, _ = scipy.linalg.schur(rng.normal(size=(60, 60)), output="real")
    monkeypatch.setattr(lti, "_TREVC", [None])
    wr, wi, vr, info = lti._quasi_triangular_eig(T)
    assert info == 0
    _check_eigenvectors(T, wr, wi, vr)
    # the whole default engine on the fallback: as close to a dense solve as before
    np.random.seed(12)  # noqa: NPY002 - control.rss uses the global generator
    ss = as_state_space(control.rss(40, 3, 3))
    w = np.logspace(-2, 3, 200)
    assert lti._engine(ss, "auto", w.size) == "modal"
    ref = _dense(ss, 1j * w)
    assert np.max(np.abs(frequency_response_array(ss, w) - ref) / np.abs(ref)) < 1e-10


def test_schur_eigenvectors_of_repeated_and_decoupled_eigenvalues() -> None:
    # exactly repeated eigenvalues in decoupled blocks: dtrevc still returns eigenvectors
    # (the modal guard then decides whether the basis is usable)
    T = np.zeros((6, 6))
    T[:2, :2] = T[2:4, 2:4] = [[-1.0, 2.0], [-2.0, -1.0]]
    T[4, 4] = T[5, 5] = -3.0
    T[0, 4] = 0.5
    lti._TREVC_MIN, old = 0, lti._TREVC_MIN
    try:
        wr, wi, vr, info = lti._quasi_triangular_eig(T)
    finally:
        lti._TREVC_MIN = old
    assert info == 0
    _check_eigenvectors(T, wr, wi, vr)


def test_in_place_update_equals_the_dense_product() -> None:
    rng = np.random.default_rng(4)
    X = rng.normal(size=(9, 14)) + 1j * rng.normal(size=(9, 14))
    M = rng.normal(size=(4, 5))
    want = X[0:4] + M @ X[4:9]
    lti._rmul_add(M, X[4:9], X[0:4])
    assert np.abs(X[0:4] - want).max() <= 1e-14 * np.abs(want).max()
    # a non-contiguous target takes the plain path, same result
    Y = rng.normal(size=(4, 28)) + 1j * rng.normal(size=(4, 28))
    Z = rng.normal(size=(5, 14)) + 1j * rng.normal(size=(5, 14))
    want = Y[:, ::2] + M @ Z
    target = Y[:, ::2]
    lti._rmul_add(M, Z, target)
    assert np.abs(Y[:, ::2] - want).max() <= 1e-14 * np.abs(want).max()


@pytest.mark.parametrize("zeta", [1e-2, 1e-6])
def test_schur_engine_several_inputs_near_lightly_damped_poles(zeta: float) -> None:
    # 12 lightly damped pairs (2x2 Schur blocks) and 6 real poles, coupled by a random
    # rotation, 3 inputs × 4 outputs, evaluated at and beside the resonances: the back
    # substitution with several right-hand sides agrees with a dense solve per frequency
    rng = np.random.default_rng(8)
    wn = np.linspace(0.5, 40.0, 12)
    blocks = [np.array([[-zeta * w, w], [-w, -zeta * w]]) for w in wn]
    A0 = scipy.linalg.block_diag(*blocks, np.diag(-rng.uniform(0.1, 5.0, 6)))
    A0 += np.triu(rng.normal(size=A0.shape), 2) * 0.3
    Q, _ = np.linalg.qr(rng.normal(size=A0.shape))
    n = A0.shape[0]
    ss = StateSpaceData(Q @ A0 @ Q.T, rng.normal(size=(n, 3)), rng.normal(size=(4, n)),
                        np.zeros((4, 3)))
    w = np.sort(np.concatenate([wn, wn * (1 + 3 * zeta), np.logspace(-2, 2, 60)]))
    ref = _dense(ss, 1j * w)
    for method in ("schur", "auto"):
        got = frequency_response_array(ss, w, method=method)
        err = np.linalg.norm(got - ref, axis=(0, 1)) / np.linalg.norm(ref, axis=(0, 1))
        cond = np.array([np.linalg.cond(1j * x * np.eye(n) - ss.A) for x in w])
        assert np.all(err <= 1e-14 * n * cond), method


@given(st.integers(2, 60), st.integers(1, 8), st.integers(0, 10_000))
@settings(max_examples=20, deadline=None)
def test_cancellation_bound_majorises_the_terms(n: int, m: int, seed: int) -> None:
    # the bound Σ_k max_ij |Kt_ij,k| |W_k| is at least max_ij Σ_k |Kt_ij,k| |W_k| at every
    # point, so every point the former check sent to the Schur engine still goes there
    np.random.seed(seed)  # noqa: NPY002 - control.rss uses the global generator
    ss = as_state_space(control.rss(n, m, m))
    form = lti._modal_form(ss)
    lr, a, b, Kt = form[:4]
    s = 1j * np.logspace(-2, 4, 150)
    W = np.concatenate([1 / (s[None] - lr[:, None]),
                        (s[None] - a[:, None]) / ((s[None] - a[:, None]) ** 2 + b[:, None] ** 2),
                        b[:, None] / ((s[None] - a[:, None]) ** 2 + b[:, None] ** 2)])
    dense = np.max(np.abs(Kt) @ np.abs(W), axis=0) if Kt.size else np.zeros(s.size)
    lti._FORM_CACHE[("modal", id(ss))] = ((ss.A, ss.B, ss.C), form)
    G, size = lti._modal_response(ss, s)
    assert np.all(size >= dense * (1 - 1e-12))
    # and the response itself is the sum of those terms
    if form[5].size == 0:
        assert np.allclose(G.reshape(m * m, -1), Kt @ W, rtol=1e-12, atol=1e-14 * dense.max())


def test_roll_off_points_still_go_to_the_schur_engine() -> None:
    # 1/((s+1)…(s+8)): the modal terms decay like 1/s, their sum like 1/s⁸; the bound flags
    # the roll-off and those points are solved by back substitution (8e9 relative error
    # otherwise); the answer matches the closed form
    n = 8
    lam = np.arange(1.0, n + 1)
    A = np.diag(-lam) + np.diag(np.ones(n - 1), -1)
    B = np.zeros((n, 1))
    B[0] = 1
    C = np.zeros((1, n))
    C[0, -1] = 1
    ss = StateSpaceData(A, B, C, np.zeros((1, 1)))
    w = np.logspace(-1, 4, 400)
    assert lti._engine(ss, "auto", w.size) == "modal"
    G, size = lti._modal_response(ss, 1j * w)
    flagged = lti._MODAL_CANCEL * size > np.abs(G[0, 0])
    assert flagged[w > 100].all() and not flagged[w < 1].any()
    truth = 1 / np.prod([1j * w + k for k in lam], axis=0)
    g = frequency_response_array(ss, w)[0, 0]
    assert np.max(np.abs(g - truth) / np.abs(truth)) < 1e-10


def test_engine_choice_does_not_depend_on_the_cache(monkeypatch):
    """The engine `_modal_ok` picks is a function of the system and the number of points
    only: the same with the modal form cached, not cached, or a stale entry another
    (collected) system left under the same id — else the engine, and the last digits, would
    depend on what ran before in the process."""
    rng = np.random.default_rng(5)
    ss = StateSpaceData(rng.normal(size=(30, 30)) - 8 * np.eye(30), rng.normal(size=(30, 1)),
                        rng.normal(size=(1, 30)), np.zeros((1, 1)))
    w = np.array([0.3, 1.0, 7.0])
    monkeypatch.setattr(lti, "_FORM_CACHE", {})
    uncached = (lti._modal_ok(ss, 3), lti._modal_ok(ss, 500))
    g0 = frequency_response_array(ss, w)
    stale = (np.zeros((30, 30)), np.zeros((30, 1)), np.zeros((1, 30)))
    lti._FORM_CACHE.clear()
    lti._FORM_CACHE[("modal", id(ss))] = (stale, (None,) * 5)
    assert lti._cache_lookup("modal", ss) is None
    assert (lti._modal_ok(ss, 3), lti._modal_ok(ss, 500)) == uncached
    lti._FORM_CACHE.clear()
    lti._cached_form("modal", ss, lti._modal_form)  # really cached now
    assert lti._cache_lookup("modal", ss) is not None
    assert (lti._modal_ok(ss, 3), lti._modal_ok(ss, 500)) == uncached == (False, True)
    np.testing.assert_array_equal(frequency_response_array(ss, w), g0)  # to the last bit


def test_dtrevc_lookup_leaves_ctypes_pythonapi_prototypes_alone(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Looking dtrevc up must not set restype/argtypes on ctypes.pythonapi's shared function
    objects (another library's prototypes for PyCapsule_GetPointer would be overwritten)."""
    import ctypes

    f = ctypes.pythonapi.PyCapsule_GetPointer
    g = ctypes.pythonapi.PyCapsule_GetName
    monkeypatch.setattr(f, "argtypes", [ctypes.c_void_p, ctypes.c_char_p])
    monkeypatch.setattr(f, "restype", ctypes.c_size_t)
    monkeypatch.setattr(g, "argtypes", [ctypes.c_void_p])
    monkeypatch.setattr(g, "restype", ctypes.c_void_p)
    monkeypatch.setattr(lti, "_TREVC", [])
    fn = lti._lapack_trevc()
    assert f.argtypes == [ctypes.c_void_p, ctypes.c_char_p] and f.restype is ctypes.c_size_t
    assert g.argtypes == [ctypes.c_void_p] and g.restype is ctypes.c_void_p
    # and the lookup itself still works (scipy ships the capsule here)
    import scipy.linalg.cython_lapack as cl
    if "dtrevc" in getattr(cl, "__pyx_capi__", {}):
        assert fn is not None
        T = np.triu(np.random.default_rng(1).normal(size=(50, 50)))
        monkeypatch.setattr(lti, "_TREVC_MIN", 0)
        wr, wi, vr, info = lti._quasi_triangular_eig(T)
        assert info == 0
        np.testing.assert_allclose(T @ vr, vr * wr[None, :], atol=1e-10)


@pytest.mark.parametrize("seed", range(6))
def test_dtrevc_basis_is_dgeevs(seed):
    """The eigenvector basis from dtrevc is normalised as dgeev's (unit 2-norm, each complex
    vector's largest entry real): entry by entry the same magnitudes and the same κ₁(V), so
    the modal engine is accepted or refused exactly as with dgeev (it differed by 0.66–1.54×
    before the rotation)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(lti._TREVC_MIN, 120))
    T, _ = scipy.linalg.schur(rng.normal(size=(n, n)), output="real")
    wr, wi, vr, info = lti._quasi_triangular_eig(T)
    wr2, wi2, _, vr2, info2 = scipy.linalg.lapack.dgeev(T, compute_vl=0)
    assert info == 0 and info2 == 0
    np.testing.assert_allclose(wr + 1j * wi, wr2 + 1j * wi2, rtol=0, atol=1e-12 * np.abs(T).max())
    np.testing.assert_allclose(np.abs(vr), np.abs(vr2), rtol=0, atol=1e-13)
    assert np.linalg.cond(vr, 1) == pytest.approx(np.linalg.cond(vr2, 1), rel=1e-10)
