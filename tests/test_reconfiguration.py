"""Reconfiguration (paper 1, eqs. 5-28): the paper's numbers, theory properties, bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from aeroftc import (
    FailureError,
    ReconfigurationError,
    airliner,
    reconfigure,
    worst_case_deflection,
)

# Paper 1, Table 1 and the matrices printed after it (stabilizer failure).
PAPER_POWERS = [15.392, 12.753, 2.5912]          # distinct non-zero powers, 5 significant digits
PAPER_H0_COL = [0.3751, 0.3751, 0, 0, 10.877, 10.877, 0, 0]      # printed H(0), stabilizer column
PAPER_H2_COL = [1.6988, 1.6988, 0, 0, 0.2501, 0.2501, -0.6395, -0.6395]  # printed H(2)
PAPER_EPS = [4.06e-18, 5.66e-4, 1.1e-3, 1.34e-2, 1.34e-2]       # printed ε row (100x too small)


@pytest.fixture(scope="module")
def rec():
    return reconfigure(airliner(), "stabilizer")


def printed_H(col: list[float]) -> np.ndarray:
    H = np.eye(8)
    H[:, 2] = col
    return H


def sig_equal(a: np.ndarray, b: np.ndarray, digits: int = 4) -> bool:
    """a rounded to ``digits`` significant digits equals b (zeros compared absolutely)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.where(b == 0, 1.0, 10.0 ** (np.floor(np.log10(np.abs(np.where(b == 0, 1, b))))
                                           - digits + 1))
    return bool(np.all(np.abs(a - b) <= 0.5 * scale + 1e-12))


def test_rank_and_singular_values(rec) -> None:
    # paper 1's example, computed (docs/papers.md): singular values 3.18, 2.45, 0.517,
    # 7.5e-3, 6.6e-3, 1.14e-3 and numerical rank 6
    assert rec.rank == 6
    np.testing.assert_allclose(rec.singular_values[:6],
                               [3.18, 2.45, 0.517, 7.5e-3, 6.6e-3, 1.14e-3], rtol=0.01)
    assert len(rec.steps) == 6
    assert rec.mu_max == pytest.approx(np.linalg.norm(airliner().B))


def test_paper_powers(rec) -> None:
    distinct = [s for s in rec.distinct_steps()]
    assert [s.xi for s in distinct] == [0, 2, 3, 4]
    for s, printed in zip(distinct[:3], PAPER_POWERS, strict=True):
        assert f"{s.mu:.5g}" == f"{printed:.5g}"
    assert distinct[3].mu < 1e-12                     # the paper's ≈ 1.93e-16
    assert rec.steps[1].duplicate_of == 0 and rec.steps[5].duplicate_of == 4


def test_selected_is_paper_xi_2(rec) -> None:
    assert rec.selected is not None and rec.selected.xi == 3
    assert f"{rec.selected.mu:.5g}" == "2.5912"
    assert "xi=3" in rec.reason


def test_printed_H_matrices(rec) -> None:
    assert sig_equal(rec.pseudo_inverse.H, printed_H(PAPER_H0_COL))
    assert sig_equal(rec.selected.H, printed_H(PAPER_H2_COL))
    assert np.all(rec.selected.H[2] == 0)            # nothing commanded to the failed surface


def test_eps_is_true_residual_and_paper_is_100x_smaller(rec) -> None:
    B = airliner().B
    Bf = rec.B_f
    for s in rec.steps:
        assert s.eps == pytest.approx(np.linalg.norm(B - Bf @ s.H), abs=1e-15)
    # eq. 27 corrected (ΔB instead of B): ‖U_dropᵀ ΔB‖_F
    U = np.linalg.svd(Bf)[0]
    dB = B - Bf
    for s in rec.steps:
        k = rec.rank - s.xi
        assert s.eps == pytest.approx(np.linalg.norm(U[:, k:].T @ dB), rel=1e-9, abs=1e-13)
    ours = [s.eps for s in rec.distinct_steps()][1:]            # ξ = 2, 3, 4
    for e, printed in zip(ours, PAPER_EPS[1:4], strict=True):
        assert e / 100 == pytest.approx(printed, rel=0.03)


def test_printed_eq27_with_B_is_not_the_residual(rec) -> None:
    # The printed eq. 27 uses B.  Since u_iᵀ B = u_iᵀ ΔB + σ_i v_iᵀ, it adds the dropped σ_i:
    # at the duplicate step ξ = 1 (law unchanged, residual ~1e-14) it would report σ_6.
    B = airliner().B
    U = np.linalg.svd(rec.B_f)[0]
    printed_form = np.linalg.norm(U[:, rec.rank - 1:].T @ B)
    assert printed_form == pytest.approx(rec.singular_values[5], rel=1e-9)
    assert rec.steps[1].eps < 1e-12


def test_exact_admissibility(rec) -> None:
    # full envelope: the pseudo-inverse needs ~5.8x the aileron travel (10.877 * -12 - 27 deg)
    wc0 = rec.steps[0].worst_case
    k = airliner().surface_index("aileron_left")
    assert wc0.min_deg[k] == pytest.approx(-27 - 10.877 * 12, rel=1e-4)
    assert not rec.steps[0].within_limits
    # the selected law asks the spoilers (0..55) for negative deflection when stabilizer > 0
    wc = rec.selected.worst_case
    s = airliner().surface_index("spoiler_left")
    assert wc.min_deg[s] == pytest.approx(-0.6395 * 5, rel=1e-3)
    assert wc.ratio[s] == np.inf and not rec.selected.within_limits
    # only the stabilizer channel commanded, and only nose-up (negative) commands
    env = {n: (0.0, 0.0) for n in airliner().surfaces}
    env["stabilizer"] = (-12.0, 0.0)
    rec2 = reconfigure(airliner(), "stabilizer", envelope=env)
    assert rec2.selected.within_limits
    assert not rec2.pseudo_inverse.within_limits
    assert rec2.pseudo_inverse.worst_case.worst_ratio == pytest.approx(10.877 * 12 / 27, rel=1e-4)


def test_no_failure_is_identity() -> None:
    rec = reconfigure(airliner(), None)
    assert rec.selected.xi == 0 and rec.selected.mu == 0.0
    np.testing.assert_array_equal(rec.selected.H, np.eye(8))


def test_partial_failure_compensated_exactly() -> None:
    # half the rudder left: doubling the rudder command restores B exactly
    rec = reconfigure(airliner(), {"rudder": 0.5})
    H = rec.pseudo_inverse.H
    assert rec.pseudo_inverse.eps < 1e-12
    np.testing.assert_allclose(airliner().B * rec.failure.effectiveness @ H, airliner().B,
                               atol=1e-12)
    assert H[3, 3] > 1.5                      # the partly failed rudder keeps its row


def test_eps_max_makes_not_compensable() -> None:
    rec = reconfigure(airliner(), "stabilizer", eps_max=0.05)
    assert rec.selected is None and not rec.compensable
    assert "not compensable" in rec.reason and "xi=3" in rec.reason
    rec = reconfigure(airliner(), "stabilizer", mu_max=13.0, eps_max=0.1)
    assert rec.selected.xi == 2


def test_numpy_scalar_envelope() -> None:
    a = reconfigure(airliner(), "stabilizer", envelope=np.float32(0.5))
    b = reconfigure(airliner(), "stabilizer", envelope=0.5)
    np.testing.assert_array_equal(a.selected.worst_case.max_deg, b.selected.worst_case.max_deg)
    assert reconfigure(airliner(), "stabilizer", envelope=np.int64(1)).selected.xi == 3


def test_bare_B_and_limits() -> None:
    B = airliner().B
    rec = reconfigure(B, [2])
    assert rec.selected.xi == 3 and rec.steps[0].worst_case is None
    rec = reconfigure(B, [2], limits=airliner().limits_deg)
    assert rec.steps[0].worst_case is not None


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(("args", "kw", "exc", "pattern"), [
    ((np.array([1.0, 2.0]), [0]), {}, ReconfigurationError, "2-D"),
    ((np.array([[1.0, np.nan]]), [0]), {}, ReconfigurationError, "non-finite"),
    ((np.eye(2), ["u5"]), {}, FailureError, "unknown surface 'u5'"),
    ((np.eye(2), [0, 1]), {}, FailureError, "every surface"),
    ((np.array([[1.0, 0.0]]), [0]), {}, ReconfigurationError, "rank 0"),
    ((np.eye(2), [0]), {"mu_max": -1.0}, ReconfigurationError, "mu_max"),
    ((np.eye(2), [0]), {"rank_tol": float("nan")}, ReconfigurationError, "rank_tol"),
    ((np.eye(2), [0]), {"limits": ([1.0, 1.0], [0.0, 2.0])}, ReconfigurationError, "not below"),
    ((np.eye(2), [0]), {"limits": [1.0]}, ReconfigurationError, "pair"),
    ((np.eye(2), [0]), {"limits": ([5.0, -1.0], [20.0, 1.0])}, ReconfigurationError,
     "excludes 0"),
])
def test_bad_input(args, kw, exc, pattern) -> None:
    with pytest.raises(exc, match=pattern):
        reconfigure(*args, **kw)


@pytest.mark.parametrize(("env", "pattern"), [
    (-1.0, "fraction"), (float("nan"), "fraction"),
    ({"canard": (0, 1)}, "unknown channel 'canard'"),
    ({"rudder": (3, 1)}, "lower 3 is above upper 1"), ("wide", "cannot read the envelope"),
])
def test_bad_envelope(env, pattern) -> None:
    with pytest.raises(ReconfigurationError, match=pattern):
        reconfigure(airliner(), "stabilizer", envelope=env)


# ---------------------------------------------------------------------------- properties
@st.composite
def problems(draw):
    m = draw(st.integers(2, 7))
    n = draw(st.integers(2, 7))
    B = draw(arrays(float, (m, n), elements=st.floats(-3, 3, allow_subnormal=False)))
    failed = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=n - 1, unique=True))
    return B, sorted(failed)


@given(problems())
def test_monotone_and_finite(problem) -> None:
    B, failed = problem
    healthy = [j for j in range(B.shape[1]) if j not in failed]
    assume(np.linalg.norm(B[:, healthy]) > 1e-6)
    rec = reconfigure(B, failed)
    mus = np.array([s.mu for s in rec.steps])
    eps = np.array([s.eps for s in rec.steps])
    assert np.all(np.isfinite(mus)) and np.all(np.isfinite(eps))
    assert np.all(np.diff(mus) <= 1e-9 * (1 + mus[:-1]))             # eqs. 24: ρ_μ ≥ 1
    assert np.all(np.diff(eps) >= -1e-9 * (1 + eps[:-1]))            # eqs. 25: ρ_ε ≤ 1
    for s in rec.steps:
        assert np.all(np.isfinite(s.H)) and np.all(s.H[failed] == 0)
        assert s.mu == pytest.approx(np.linalg.norm(s.K), rel=1e-9, abs=1e-12)
    # ξ = 0 is the minimum-norm least-squares solution: equals numpy's pinv (same rank rule;
    # skip matrices with a singular value within 100x of the cut-off, where rounding decides)
    Bf = B.copy()
    Bf[:, failed] = 0
    sv = np.linalg.svd(Bf, compute_uv=False)
    assume(not np.any((sv > rec.rank_tol / 100) & (sv < rec.rank_tol * 100)))
    K = np.linalg.pinv(Bf, rcond=None) @ (B - Bf)
    np.testing.assert_allclose(rec.steps[0].K, K, atol=1e-7 * (1 + np.abs(K).max()))


@given(problems(), st.data())
def test_exact_when_dB_in_range(problem, data) -> None:
    B, failed = problem
    healthy = [j for j in range(B.shape[1]) if j not in failed]
    Bh = B[:, healthy]
    assume(np.linalg.svd(Bh, compute_uv=False)[0] > 1e-3)
    # make every failed column a combination of the healthy ones: ΔB ∈ range(B_f)
    W = data.draw(arrays(float, (len(healthy), len(failed)), elements=st.floats(-2, 2)))
    B = B.copy()
    B[:, failed] = Bh @ W
    rec = reconfigure(B, failed)
    Bf = B.copy()
    Bf[:, failed] = 0
    np.testing.assert_allclose(Bf @ rec.steps[0].H, B, atol=1e-8 * (1 + np.abs(B).max()))
    assert rec.steps[0].eps <= 1e-8 * (1 + np.linalg.norm(B))


@given(st.integers(1, 5), st.integers(1, 5), st.data())
def test_worst_case_is_attained_at_a_vertex(n_out, n_in, data) -> None:
    H = data.draw(arrays(float, (n_out, n_in), elements=st.floats(-3, 3)))
    lo = -data.draw(arrays(float, n_in, elements=st.floats(0, 10)))
    hi = data.draw(arrays(float, n_in, elements=st.floats(0, 10)))
    llo = -data.draw(arrays(float, n_out, elements=st.floats(0, 20)))
    lhi = data.draw(arrays(float, n_out, elements=st.floats(0.1, 20)))
    wc = worst_case_deflection(H, (lo, hi), (llo, lhi))
    verts = np.array(list(itertools.product(*zip(lo, hi, strict=True))))     # (2^n, n)
    vals = verts @ H.T
    np.testing.assert_allclose(wc.max_deg, vals.max(axis=0), atol=1e-12)
    np.testing.assert_allclose(wc.min_deg, vals.min(axis=0), atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", H, wc.argmax_command), wc.max_deg,
                               atol=1e-12)
    rng = np.random.default_rng(0)
    inner = lo + (hi - lo) * rng.random((200, n_in))
    assert np.all(inner @ H.T <= wc.max_deg + 1e-9)
    assert np.all(inner @ H.T >= wc.min_deg - 1e-9)
    # the documented tolerance: rtol (1e-9) of the travel, or 1e-9 deg at a limit of 0, plus
    # 1e-9 deg (a looser 1e-6 here once disagreed with the code at a lower limit of 0)
    top = lhi + 1e-9 * np.where(lhi != 0, np.abs(lhi), 1.0) + 1e-9
    bottom = llo - (1e-9 * np.where(llo != 0, np.abs(llo), 1.0) + 1e-9)
    vmax, vmin = vals.max(axis=0), vals.min(axis=0)
    inside = bool(np.all(vmax <= top) and np.all(vmin >= bottom))
    near = bool(np.any(np.abs(np.r_[vmax - top, vmin - bottom]) < 1e-11))  # vertex rounding
    assert wc.within_limits == inside or near


def test_a_limit_of_zero_allows_1e9_deg_not_more():
    """A surface with a lower limit of 0 (a spoiler) asked for −1e-6 deg is outside; −1e-10
    deg is inside (1e-9 deg of tolerance at a limit of 0). Hypothesis found the first case
    where the vertex test above used a looser 1e-6 of its own."""
    for h, ok in ((1e-6, False), (1e-10, True)):
        wc = worst_case_deflection(np.array([[h]]), (np.array([-1.0]), np.array([0.0])),
                                   (np.array([0.0]), np.array([1.0])))
        assert wc.min_deg[0] == pytest.approx(-h) and wc.within_limits is ok
