"""One definition of "stable": the shared classification (aeroftc._stability) and every
method's agreement with it on the boundary cases of issue 11.

Ground truths are independent of the code under test: roots of the closed-loop
characteristic polynomial (numpy.roots on coefficients built by hand), closed forms,
and loops constructed so that a closed-loop pole lies exactly on the boundary.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aeroftc import _stability as S
from aeroftc.errors import LoopError
from aeroftc.loop import Loop, lateral_example
from aeroftc.lti import StateSpaceData
from aeroftc.stability import (
    METHODS,
    classify,
    closed_loop_poles,
    is_stable,
    loop_margins,
    return_difference,
)

EPS = 1e-6


def _verdicts(loop: Loop) -> dict[str, str]:
    return {m: classify(loop, m).verdict for m in METHODS}


def _all(loop: Loop, verdict: str) -> None:
    got = _verdicts(loop)
    assert set(got.values()) == {verdict}, got
    for m in METHODS:
        assert is_stable(loop, m) == (verdict == "stable"), m


# ---------------------------------------------------------------------------
# the classification itself


def test_three_classes_with_one_tolerance() -> None:
    assert S.classify([-1.0, -2e-7]).verdict == "stable"        # the issue's −2e-7 pole
    assert S.classify([-1.0, -5e-10]).verdict == "marginal"      # within 1e-9
    assert S.classify([-1.0, 5e-10]).verdict == "marginal"
    assert S.classify([-1.0, 2e-9]).verdict == "unstable"
    assert S.classify([2j, -2j, -1.0]).n_marginal == 2
    # relative to the largest pole: 1e-9 · 1000
    assert S.classify([-1000.0, -5e-7]).verdict == "marginal"
    assert S.classify([-1000.0, -2e-6]).verdict == "stable"
    # discrete: |z| − 1
    assert S.classify([1.0, 0.5], discrete=True).verdict == "marginal"
    assert S.classify([np.exp(0.3j)], discrete=True).verdict == "marginal"
    assert S.classify([0.999], discrete=True).verdict == "stable"
    assert S.classify([1.001], discrete=True).verdict == "unstable"
    assert S.classify([]).verdict == "stable"
    c = S.classify([1e-12, -1.0])
    assert not c.stable and c.marginal and "marginal" in c.reason()
    assert c.to_dict()["verdict"] == "marginal"


def _dense_similar(A: np.ndarray, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    T = np.random.default_rng(seed).standard_normal(A.shape)
    return T @ A @ np.linalg.inv(T), T


def test_triple_integrator_as_dense_state_space_is_marginal_not_uncertain() -> None:
    J = np.diag([1.0, 1.0], 1)  # a Jordan block of size 3 at s = 0
    for seed in range(5):
        A, _ = _dense_similar(J, seed)
        lam = np.linalg.eigvals(A)
        assert np.abs(lam).max() > 1e-7  # LAPACK spreads the triple zero (~(eps)^(1/3))
        c = S.classify_matrix(A)
        assert c.verdict == "marginal" and c.n_marginal == 3 and c.n_unstable == 0
        assert not c.uncertain


def test_near_defective_off_the_boundary_is_flagged_uncertain() -> None:
    # a triple pole at −1e-7: its computed copies straddle the axis by ~1e-5; the
    # side of the boundary cannot be decided from the stored matrix
    A, _ = _dense_similar(np.diag([1.0, 1.0], 1) - 1e-7 * np.eye(3), 3)
    c = S.classify_matrix(A)
    assert c.verdict == "marginal" and c.uncertain and c.radius > 1e-7
    # far from the boundary the same defect does not matter
    A, _ = _dense_similar(np.diag([1.0, 1.0], 1) - np.eye(3), 3)
    assert S.classify_matrix(A).verdict == "stable"


def test_clustered_open_loop_poles_are_counted_exactly() -> None:
    # (s − ε)² (s + ε): two unstable and one stable pole, 1e-6 from the axis
    A = np.array(control.ss(control.tf([1.0], np.poly([EPS, EPS, -EPS]))).A)
    c = S.classify_matrix(A)
    assert (c.verdict, c.n_unstable, c.n_marginal) == ("unstable", 2, 0)
    lam, r = S.eigenvalues(A)
    assert r.max() < 1e-9


def test_winding_counts_encirclements() -> None:
    th = np.linspace(0, np.pi, 400)  # upper half: +π → one encirclement of the whole
    assert S.winding(np.exp(1j * th) * 2)[0] == 1
    assert S.winding(np.exp(-2j * th) + 3)[0] == 0


# ---------------------------------------------------------------------------
# marginal loops: every method says marginal


def test_lateral_example_switched_off_is_marginal_everywhere() -> None:
    loop = lateral_example().with_gains([0.0, 0.0])
    _all(loop, "marginal")
    assert "marginal" in " ".join(loop_margins(loop).warnings)
    assert loop_margins(loop).verdict == "marginal"
    assert return_difference(loop).verdict == "marginal"
    _all(lateral_example(), "stable")


@pytest.mark.parametrize("w0", [0.5, 2.0, 7.0])
def test_undamped_plant_at_zero_gain_is_marginal(w0: float) -> None:
    _all(Loop(control.tf([1.0], [1.0, 0.0, w0 ** 2]), 0.0), "marginal")


def test_closed_loop_poles_on_the_axis_from_feedback_are_marginal() -> None:
    # 1/(s² + 4) with k = 1: closed loop s² + 5, poles ±j√5 (no open-loop pole there)
    loop = Loop(control.tf([1.0], [1.0, 0.0, 4.0]), 1.0)
    assert np.allclose(np.sort(closed_loop_poles(loop).imag), [-math.sqrt(5), math.sqrt(5)])
    _all(loop, "marginal")
    # −1/(s + 1): closed loop s = 0
    _all(Loop(control.tf([-1.0], [1.0, 1.0]), 1.0), "marginal")
    # a pole pair at ±j√5 with an unstable one besides: unstable, not marginal
    loop = Loop(control.tf([2.0], np.polymul([1.0, 0.0, 4.0], [1.0, 1.0])), 1.0)
    p = np.roots(np.polyadd(np.polymul([1.0, 0.0, 4.0], [1.0, 1.0]), [2.0]))
    assert (p.real > 1e-6).any()
    _all(loop, "unstable")


def test_discrete_poles_on_the_unit_circle_are_marginal() -> None:
    _all(Loop(control.tf([1.0], [1.0, 0.0, 1.0], 1.0), 0.0, dt=1.0), "marginal")   # z = ±j
    _all(Loop(control.tf([1.0], [1.0, -1.0], 0.1), 0.0, dt=0.1), "marginal")      # z = 1
    # 1.5/(z − 0.5): closed loop z + 1 = 0 (the Nyquist frequency)
    _all(Loop(control.tf([1.5], [1.0, -0.5], 1.0), 1.0, dt=1.0), "marginal")
    # 0.5/(z − 1.5): closed loop z − 1 = 0, with one unstable open-loop pole
    loop = Loop(control.tf([0.5], [1.0, -1.5], 1.0), 1.0, dt=1.0)
    assert return_difference(loop).open_loop_unstable == 1
    _all(loop, "marginal")


def test_the_clustered_case_of_issue_11() -> None:
    """L = 2.7 (s+1)² / ((s−ε)² (s+ε)), ε = 1e-6: stable closed loop, P = 2."""
    num = 2.7 * np.poly([-1.0, -1.0])
    den = np.poly([EPS, EPS, -EPS])
    loop = Loop(control.tf(num, den), 1.0)
    ref = np.sort_complex(np.roots(np.polyadd(den, num)))  # independent: polynomial roots
    assert np.allclose(ref, [-1.016 - 1.735j, -1.016 + 1.735j, -0.668], atol=1e-3)
    assert np.allclose(np.sort_complex(closed_loop_poles(loop)), ref, rtol=1e-10)
    _all(loop, "stable")
    assert return_difference(loop).open_loop_unstable == 2
    lm = loop_margins(loop)
    assert lm.stable and lm[0].open_loop_unstable == 2


def test_triple_integrator_plant_in_dense_state_space() -> None:
    """P = 1/s³ given as a dense state-space model, K designed for (s + 1)⁵.

    s³ (s² + 5 s + 10) + 10 s² + 5 s + 1 = (s + 1)⁵ (coefficients by hand)."""
    A, T = _dense_similar(np.diag([1.0, 1.0], 1), 7)
    Ti = np.linalg.inv(T)
    P = StateSpaceData(A, T @ np.array([[0.0], [0.0], [1.0]]), np.array([[1.0, 0.0, 0.0]]) @ Ti,
                       np.zeros((1, 1)))
    K = control.tf([10.0, 5.0, 1.0], [1.0, 5.0, 10.0])
    loop = Loop(P, K)
    assert np.allclose(np.polymul([1, 0, 0, 0], [1, 5, 10]) + np.r_[0, 0, 0, 10, 5, 1],
                       np.poly([-1.0] * 5))
    _all(loop, "stable")
    rd = return_difference(loop)
    assert rd.open_loop_unstable == 0 and len(rd.indented_poles) == 1
    # switched off: the three integrators remain, marginal for every method
    _all(loop.with_gains(0.0), "marginal")


def _boundary_gain(loop: Loop, order: int, lo: float = 0.01, hi: float = 1.0) -> float:
    def stable(k: float) -> bool:  # the sign of the spectral abscissa, no band
        return bool(closed_loop_poles(loop.with_gains(k), pade_order=order).real.max() < 0)

    assert stable(lo) and not stable(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def test_pade_orders_that_disagree_make_the_ground_truth_uncertain() -> None:
    """A lead with a 1 s delay, L = k e^{-s} (4s + 1)/((s + 1)(0.001 s + 1)): |L| stays
    near 4k up to ~1000 rad/s, so the boundary gain is set at crossings with ωτ ≫ 8 that
    no Padé approximant of order 8 or 12 represents; they put it 3e-4 apart.  At a gain
    between the two the ground truth depends on the approximation: "marginal", flagged
    uncertain — while the frequency methods (exact delay) decide."""
    P = control.tf([4.0, 1.0], [1.0, 1.0]) * control.tf([1.0], [0.001, 1.0])
    loop = Loop(P, 1.0, delay=[1.0])
    k8, k12 = _boundary_gain(loop, 8), _boundary_gain(loop, 12)
    assert abs(k8 - k12) > 1e-4 * k12
    k = 0.5 * (k8 + k12)
    mid = loop.with_gains(k)
    c = classify(mid, "poles")
    assert c.verdict == "marginal" and c.uncertain and not is_stable(mid)
    assert "cannot be decided" in c.reason()
    # the exact boundary (stable open loop: k·max|L| < 1 at the −180° crossings, so the
    # smallest gain factor of all crossings), checked on its definition
    ch = loop_margins(loop)[0]
    j = int(np.argmin(ch.gain_margins))
    k_exact, w_c = float(ch.gain_margins[j]), float(ch.phase_crossings[j])
    lw = complex(loop.frequency_response_array(np.array([w_c]))[0, 0, 0])
    assert abs(k_exact * lw + 1.0) < 1e-9
    assert classify(mid, "return_difference").verdict == (
        "stable" if k < k_exact else "unstable")
    # far from the boundary both orders agree and the verdict stands
    assert classify(loop.with_gains(0.1), "poles").verdict == "stable"


def test_absurd_gains_give_a_clear_error_quickly() -> None:
    loop = lateral_example().with_gains([1e300, 1e300])
    with pytest.raises(LoopError, match="too wide|overflow"):
        return_difference(loop)


# ---------------------------------------------------------------------------
# property: loops placed ON the boundary by construction are marginal for every method


def _placed_loop(kind: str, w0: float, stable_roots: list[float], ol_roots: list[float],
                 dt: float | None) -> tuple[Loop, np.ndarray]:
    """SISO L = N/D with 1 + L = C/D and C having a boundary root by construction.

    C and D monic of the same degree, so N = C − D is strictly proper.  Returns the
    loop and the roots of C (the ground truth, from the factors)."""
    if dt is None:
        bnd = {"zero": [0.0], "pair": [1j * w0, -1j * w0]}[kind]
    else:
        th = w0 * dt
        bnd = {"zero": [1.0], "nyquist": [-1.0],
               "pair": [np.exp(1j * th), np.exp(-1j * th)]}[kind]
    roots = np.array(bnd + stable_roots, dtype=complex)
    C = np.real(np.poly(roots))
    D = np.poly(ol_roots[:roots.size]) if len(ol_roots) >= roots.size else \
        np.poly(ol_roots + [0.3] * (roots.size - len(ol_roots)))
    N = np.polysub(C, D)[1:]
    sys = control.tf(N, D) if dt is None else control.tf(N, D, dt)
    return Loop(sys, 1.0, dt=dt), roots


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(["zero", "pair", "nyquist"]),
       w0=st.floats(0.3, 3.0),
       stable=st.lists(st.floats(0.2, 3.0), min_size=1, max_size=2),
       ol=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=4),
       discrete=st.booleans())
def test_loops_placed_on_the_boundary_are_marginal_for_every_method(
        kind: str, w0: float, stable: list[float], ol: list[float], discrete: bool) -> None:
    dt = 0.5 if discrete else None
    if kind == "nyquist" and not discrete:
        kind = "pair"
    if discrete:
        stable_roots = [0.9 * math.tanh(x) for x in stable]  # inside the unit circle
        ol_roots = [0.97 * math.tanh(x) + (0.05 if abs(x) < 0.3 else 0.0) for x in ol]
        if kind == "pair":
            w0 = min(w0, 0.9 * math.pi / dt)
    else:
        stable_roots = [-x for x in stable]
        ol_roots = [x if abs(x) > 0.05 else 0.05 for x in ol]
    loop, roots = _placed_loop(kind, w0, stable_roots, ol_roots, dt)
    # open-loop roots far enough from the boundary and from the closed-loop roots that the
    # case is the class under test (not two boundary cases at once)
    olp = loop.open_loop_poles()
    dist_ol = (np.abs(np.abs(olp) - 1) if discrete else np.abs(olp.real))
    if dist_ol.min() < 1e-3 or np.abs(olp[:, None] - roots[None, :]).min() < 1e-3:
        return
    ref = S.classify(roots, discrete)
    assert ref.verdict == "marginal"
    got = _verdicts(loop)
    assert set(got.values()) == {"marginal"}, (got, roots, olp)


def _slow_pole_loop(k_slow: float) -> Loop:
    """Plant ``x' = diag(0, −1) x + u``, ``y = [[1, 0.5], [0, 1]] x``, ``K = diag(k_slow, 1)``:
    ``A − B K C`` is upper triangular, so the closed-loop poles are exactly −k_slow and −2."""
    P = StateSpaceData(np.diag([0.0, -1.0]), np.eye(2), np.array([[1.0, 0.5], [0.0, 1.0]]),
                       np.zeros((2, 2)))
    return Loop(P, np.diag([k_slow, 1.0]))


def test_a_slow_stable_pole_is_stable_for_every_method_and_the_region() -> None:
    """Closed-loop poles at −2e-7 (100 marginal bands inside) and −2: stable by ``is_stable``
    with every method, by the return difference, and by ``stability_region`` at that gain
    point — its exact mask and every one of its frequency methods (issue 11: the region's
    Nyquist counts stopped three decades below the plant's slowest pole, 1e-7 rad/s, and
    read the slow closed-loop pole as a pole at s = 0)."""
    from aeroftc.regions import METHODS as REGION_METHODS
    from aeroftc.regions import stability_region

    lp = _slow_pole_loop(2e-7)
    truth = np.sort(np.linalg.eigvals(np.diag([0.0, -1.0]) - np.diag([2e-7, 1.0]) @
                                      np.array([[1.0, 0.5], [0.0, 1.0]])).real)
    np.testing.assert_allclose(truth, [-2.0, -2e-7], rtol=1e-12)        # independent of aeroftc
    np.testing.assert_allclose(np.sort(closed_loop_poles(lp).real), truth, rtol=1e-9)
    assert S.tolerance(truth) < 2e-7 / 50
    for m in METHODS:
        assert is_stable(lp, m), m
        assert classify(lp, m).verdict == "stable", m
    assert return_difference(lp).stable
    reg = stability_region(lp, k1=(0.5, 1.5), k2=(0.5, 1.5), n=3, methods=REGION_METHODS)
    assert reg.k1[1] == 1.0 and reg.k2[1] == 1.0
    assert reg.stable[1, 1]
    for name, dom in reg.methods.items():
        assert dom.stable[1, 1], name
    # the whole 3 × 3 grid: the slow pole is −k1 · 2e-7 ∈ [−3e-7, −1e-7], all stable
    assert reg.stable.all() and all(d.stable.all() for d in reg.methods.values())


def test_a_slow_pole_inside_the_band_is_never_called_stable_by_the_region() -> None:
    """The same loop with the slow pole at −1e-9 (inside the band 2e-9): marginal by poles,
    and neither the region's mask nor any of its frequency methods calls it stable."""
    from aeroftc.regions import METHODS as REGION_METHODS
    from aeroftc.regions import stability_region

    lp = _slow_pole_loop(1e-9)
    assert classify(lp, "poles").verdict == "marginal"
    reg = stability_region(lp, k1=(0.5, 1.5), k2=(0.5, 1.5), n=3, methods=REGION_METHODS)
    assert not reg.stable[1, 1]
    for name, dom in reg.methods.items():
        assert not dom.stable[1, 1], name
