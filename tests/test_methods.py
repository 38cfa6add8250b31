"""Tests of aeroftc.stability: every frequency method against the closed-loop poles, margins
against python-control, textbook multi-loop cases, and the identities of paper 2.

Sources of expected numbers:
- S. Skogestad, I. Postlethwaite, *Multivariable Feedback Control*, 2nd ed., Wiley 2005,
  Section 3.7.1 (spinning satellite, a = 10, K = I) and Section 3.7.2 (distillation
  process with the inverse-based controller K = (0.7/s) G⁻¹(s)).
- python-control 0.10.2 ``stability_margins`` (SISO margins), ``feedback`` (closed loops).
- Closed forms worked out in the comments.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from aeroftc._stability import boundary_distance
from aeroftc.errors import LoopError
from aeroftc.loop import Loop, lateral_example
from aeroftc.lti import StateSpaceData, zoh_discretize
from aeroftc.stability import (
    METHODS,
    characteristic_loci,
    classify,
    closed_loop_poles,
    is_stable,
    loop_margins,
    output_cut,
    return_difference,
)

FREQ_METHODS = [m for m in METHODS if m != "poles"]


def _stability_distance(p: np.ndarray, discrete: bool) -> float:
    """Signed distance of the least stable pole from the boundary (negative = stable)."""
    return float(boundary_distance(p, discrete).max()) if np.size(p) else -math.inf


@pytest.fixture(autouse=True)
def _seed() -> None:
    np.random.seed(20261213)  # noqa: NPY002 - control.rss uses the global generator


# ---------------------------------------------------------------------------
# random multi-loop systems: every verdict equals the closed-loop poles'


def _random_loop(rng: np.random.Generator, kind: str) -> Loop:
    m = int(rng.integers(1, 4))
    p = int(rng.integers(1, 4))
    n = int(rng.integers(1, 5))
    A = rng.normal(size=(n, n)) - np.eye(n) * rng.uniform(-0.5, 2.0)  # often unstable
    Dp = rng.normal(size=(p, m)) * 0.5 if kind == "proper" else np.zeros((p, m))
    P = StateSpaceData(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), Dp)
    nk = int(rng.integers(0, 3))
    Ak = -np.diag(rng.uniform(0.2, 3.0, nk))
    if nk and rng.random() < 0.35:
        Ak[0, 0] = 0.0  # an integrator: an open-loop pole on the imaginary axis
    K = StateSpaceData(Ak, rng.normal(size=(nk, p)), rng.normal(size=(m, nk)),
                       rng.normal(size=(m, p)) * rng.uniform(0.1, 2.0))
    delay = rng.uniform(0.0, 0.3, m) if kind == "delay" else None
    if kind == "discrete" or (kind == "proper" and rng.random() < 0.5):
        dt = float(rng.uniform(0.05, 0.3))
        K = zoh_discretize(K, dt) if nk else StateSpaceData(K.A, K.B, K.C, K.D, dt)
        delay = rng.uniform(0.0, 0.3, m) if rng.random() < 0.5 else None
        return Loop(P, K, delay=delay, dt=dt)
    return Loop(P, K, delay=delay)


@pytest.mark.parametrize("kind, count, seed", [("rational", 110, 1), ("delay", 70, 2),
                                               ("discrete", 80, 3), ("proper", 40, 4)])
def test_every_method_agrees_with_closed_loop_poles(kind: str, count: int, seed: int) -> None:
    """Hundreds of random loops (300 in all): m, p in 1..3, n in 1..4, random (often
    unstable) plants, dynamic controllers with integrators, delays up to 0.3 s, discrete
    loops with fractional delays, and proper plants (feedthrough D_P, half of them discrete:
    the contour's arc then ends at det(I + D_L) ≠ 1).

    Cases within 1e-3 of the boundary (max Re s or max |z| − 1) are compared by their
    shared classification (stable / marginal / unstable): every frequency method must
    give the poles' verdict there too.  With delays a case is skipped when Padé orders 8
    and 12 give different verdicts or lie within 1e-3 of the boundary (the ground truth
    then depends on the approximation).  At most 5 % may be skipped.
    """
    rng = np.random.default_rng(seed)
    stats = {"stable": 0, "unstable": 0, "ol_unstable": 0, "integrator": 0, "skipped": 0,
             "near": 0}
    for _ in range(count):
        loop = _random_loop(rng, kind)
        p = closed_loop_poles(loop)
        d = _stability_distance(p, loop.is_discrete)
        truth_cls = classify(loop, "poles")
        truth = truth_cls.stable
        if kind == "delay":
            d12 = _stability_distance(closed_loop_poles(loop, pade_order=12), False)
            if (d12 < 0) != (d < 0) or min(abs(d12), abs(d)) < 1e-3:
                stats["skipped"] += 1
                continue
        if abs(d) < 1e-3:
            stats["near"] += 1
        assert is_stable(loop, "poles") == truth
        for method in FREQ_METHODS:
            c = classify(loop, method)
            assert c.verdict == truth_cls.verdict, (method, loop, p, c, truth_cls)
            assert is_stable(loop, method) == truth, (method, loop, p)
        stats["stable" if truth else "unstable"] += 1
        ol = loop.open_loop_poles()
        stats["ol_unstable"] += int(
            (np.abs(ol) > 1 + 1e-6).any() if loop.is_discrete else (ol.real > 1e-6).any())
        stats["integrator"] += int(
            (np.abs(np.abs(ol) - 1) < 1e-9).any() if loop.is_discrete
            else (np.abs(ol) < 1e-12).any())
    assert stats["skipped"] <= 0.05 * count, stats
    # the sample really covers the cases it claims to
    assert stats["stable"] >= 0.15 * count and stats["unstable"] >= 0.15 * count, stats
    assert stats["ol_unstable"] >= 0.2 * count and stats["integrator"] >= 0.1 * count, stats


def test_closed_loop_poles_equal_python_control_feedback() -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        P = control.rss(int(rng.integers(1, 5)), 2, 2)
        K = control.rss(int(rng.integers(1, 3)), 2, 2)
        cl = control.feedback(P, K)  # negative feedback u = r - K y
        ours = np.sort_complex(closed_loop_poles(Loop(P, K)))
        ref = np.sort_complex(np.linalg.eigvals(cl.A))
        assert np.allclose(ours, ref, rtol=1e-8, atol=1e-10)


# ---------------------------------------------------------------------------
# SISO: equal to python-control's stability_margins


def _pc_all(sys: object) -> tuple[np.ndarray, ...]:
    gm, pm, _, wpc, wgc, _ = control.stability_margins(sys, returnall=True, method="poly")
    gm, pm, wpc, wgc = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (gm, pm, wpc, wgc))
    keep = gm <= 1e3  # aeroftc lists crossings with |l| >= 1e-3 only (gain factor <= 1000)
    return gm[keep], pm, wpc[keep], wgc


@pytest.mark.parametrize("seed", range(12))
def test_siso_margins_equal_python_control(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # random rational loop: 2-5 real/complex stable or unstable poles, 0-2 zeros
    n = int(rng.integers(2, 6))
    den = np.poly(rng.normal(-0.5, 1.5, n) + 1j * 0)
    num = np.poly(rng.normal(0, 2, int(rng.integers(0, 3)))) * rng.uniform(0.5, 20)
    sys = control.tf(num.real, den.real)
    mg = loop_margins(Loop(sys, 1.0))[0]
    gm, pm, wpc, wgc = _pc_all(sys)
    # the crossings located by bisection equal python-control's polynomial roots
    assert np.allclose(np.sort(mg.phase_crossings), np.sort(wpc), rtol=1e-7, atol=1e-9)
    assert np.allclose(np.sort(mg.gain_crossings), np.sort(wgc), rtol=1e-7, atol=1e-9)
    assert np.allclose(mg.gain_margins[np.argsort(mg.phase_crossings)], gm[np.argsort(wpc)],
                       rtol=1e-7)
    assert np.allclose(mg.phase_margins_deg[np.argsort(mg.gain_crossings)], pm[np.argsort(wgc)],
                       rtol=1e-7, atol=1e-7)
    # the selected margins: python-control's gm is the one closest to 1 on a log scale
    g0, p0, *_ = control.stability_margins(sys)
    if np.isfinite(g0) and g0 <= 1e3:
        ours = [x for x in (mg.gain_margin, mg.lower_gain_margin) if 0 < x < math.inf]
        assert min(ours, key=lambda x: abs(math.log(x))) == pytest.approx(g0, rel=1e-7)
    if np.isfinite(p0):
        assert mg.phase_margin_deg == pytest.approx(p0, rel=1e-7, abs=1e-7)


def test_siso_discrete_margins_equal_python_control() -> None:
    rng = np.random.default_rng(21)
    for seed in range(4):
        den = np.poly(rng.normal(-0.5, 1.0, 3))
        sys = control.c2d(control.tf([5.0 + seed], den), 0.1)
        mg = loop_margins(Loop(sys, 1.0))[0]
        gm, pm, wpc, wgc = _pc_all(sys)
        assert np.allclose(np.sort(mg.phase_crossings), np.sort(wpc), rtol=1e-7, atol=1e-9)
        assert np.allclose(np.sort(mg.gain_crossings), np.sort(wgc), rtol=1e-7, atol=1e-9)


def test_textbook_siso_4_over_s_plus_1_cubed() -> None:
    # L = 4/(s+1)^3: -180 deg at ω = √3 where |L| = 4/8, so GM = 2 (e.g. Ogata, Modern
    # Control Engineering); |L| = 1 at ω_c = sqrt(4^(2/3) - 1), PM = 180 - 3 atan(ω_c).
    mg = loop_margins(Loop(control.tf([4.0], [1.0, 3.0, 3.0, 1.0]), 1.0))[0]
    assert mg.gain_margin == pytest.approx(2.0, rel=1e-12)
    assert mg.gain_margin_db == pytest.approx(6.0206, abs=1e-4)   # 20 log10 2, as printed
    assert mg.to_dict()["gain_margin_db"] == mg.gain_margin_db
    assert mg.gain_margin_frequency == pytest.approx(math.sqrt(3.0), rel=1e-12)
    wc = math.sqrt(4 ** (2 / 3) - 1)
    assert mg.phase_margin_frequency == pytest.approx(wc, rel=1e-12)
    assert mg.phase_margin_deg == pytest.approx(180 - 3 * math.degrees(math.atan(wc)), rel=1e-10)
    assert mg.delay_margin_s == pytest.approx(math.radians(mg.phase_margin_deg) / wc, rel=1e-12)
    assert mg.lower_gain_margin == 0.0 and math.isnan(mg.lower_gain_margin_frequency)


# ---------------------------------------------------------------------------
# textbook multi-loop cases (Skogestad & Postlethwaite 2005, Section 3.7)


def _satellite(a: float = 10.0) -> control.TransferFunction:
    d = [1.0, 0.0, a * a]
    return control.tf([[[1.0, -a * a], [a, a]], [[-a, -a], [1.0, -a * a]]], [[d, d], [d, d]])


def test_spinning_satellite_skogestad_postlethwaite_3_7_1() -> None:
    """S&P Section 3.7.1: G = 1/(s²+a²)[[s−a², a(s+1)], [−a(s+1), s−a²]], a = 10, K = I.

    Published: T = 1/(s+1) I (closed-loop poles −1, −1); each loop broken with the other
    closed gives L₁ = 1/s: GM = ∞, PM = 90° at ω = 1; yet simultaneous input gain errors
    ε₁ = −ε₂ = 0.1 destabilise it (characteristic polynomial
    s² + (2+ε₁+ε₂)s + 1 + ε₁ + ε₂ + (a²+1)ε₁ε₂, constant term 1 − 101·0.01 < 0).
    The open-loop poles ±10j lie on the imaginary axis: the contour is indented there.
    """
    loop = Loop(_satellite(), np.eye(2), names=["u1", "u2"])
    cl = closed_loop_poles(loop)
    # the element-by-element realisation has 8 states; the extra 4 modes are the hidden
    # copies of ±10j, which feedback cannot move (uncontrollable/unobservable)
    finite = cl[np.abs(np.abs(cl) - 10.0) > 1e-6]
    assert np.allclose(np.sort_complex(finite), [-1.0, -1.0], atol=1e-6)
    mg = loop_margins(loop)
    for ch in mg:
        assert ch.gain_margin == math.inf and ch.gain_margin_db == math.inf
        assert ch.phase_margin_deg == pytest.approx(90.0, abs=1e-6)
        assert ch.phase_margin_frequency == pytest.approx(1.0, rel=1e-9)
        # L1 = 1/s exactly (the ±10j poles cancel): check on the grid, away from ω = 10
        # where L's entries are ~1/|ω − 10| and the cancellation costs digits
        sel = (ch.omega > 0.05) & (ch.omega < 50) & (np.abs(ch.omega - 10.0) > 0.1)
        np.testing.assert_allclose(ch.response[sel], 1.0 / (1j * ch.omega[sel]), rtol=1e-8)
    rd = return_difference(loop)
    assert any(abs(p - 10j) < 1e-6 for p in rd.indented_poles)
    perturbed = loop.with_gains([1.1, 0.9])
    # the perturbed loop's poles: roots of s² + 2s + 1 − 1.01 (hidden modes at ±10j aside)
    ref = np.roots([1.0, 2.0, 1.0 + 101 * 0.1 * -0.1])
    cl = closed_loop_poles(perturbed)
    finite = cl[np.abs(np.abs(cl) - 10.0) > 1e-6]
    assert np.allclose(np.sort_complex(finite), np.sort_complex(ref), atol=1e-6)
    # the hidden ±10j modes make the realisation marginal, so judge the verdicts on a
    # minimal realisation: state space of the 2x2 transfer matrix from S&P eq. (3.76)
    a = 10.0
    Amin = np.array([[0.0, a], [-a, 0.0]])
    sat = StateSpaceData(Amin, np.eye(2), np.array([[1.0, a], [-a, 1.0]]), np.zeros((2, 2)))
    w = np.logspace(-1, 2, 30)
    assert np.allclose(Loop(sat, np.eye(2)).frequency_response_array(w),
                       loop.frequency_response_array(w), rtol=1e-9, atol=1e-12)
    nominal = Loop(sat, np.eye(2))
    bad = nominal.with_gains([1.1, 0.9])
    for method in METHODS:
        assert is_stable(nominal, method), method
        assert not is_stable(bad, method), method
    # loop-at-a-time margins are infinite, yet the pair (1.1, 0.9) is unstable: exactly the
    # paper's warning that one-loop margins can mislead for a multi-loop system
    assert all(ch.gain_margin == math.inf for ch in loop_margins(nominal))


def test_distillation_inverse_based_controller_skogestad_postlethwaite_3_7_2() -> None:
    """S&P Section 3.7.2: G = 1/(75s+1)[[87.8, −86.4], [108.2, −109.6]],
    K = (0.7/s) G⁻¹(s) = 0.7 (75s+1)/s · G₀⁻¹, so L = K G = (0.7/s) I: each loop broken
    gives 0.7/s (GM = ∞, PM = 90° at ω = 0.7) and T = 1/(1.43s+1) I.  With input gain
    errors ε = (0.2, −0.2) the loop stays stable: L = (0.7/s) diag(1.2, 0.8), closed-loop
    poles −0.84 and −0.56 (and the cancelled plant poles −1/75)."""
    G0 = np.array([[87.8, -86.4], [108.2, -109.6]])
    G = StateSpaceData(-np.eye(2) / 75.0, np.eye(2) / 75.0, G0, np.zeros((2, 2)))
    Gi = np.linalg.inv(G0)
    # K(s) = 0.7 (75 + 1/s) G0^-1: integrator states z' = y, u = 0.7 Gi (z + 75 y)
    K = StateSpaceData(np.zeros((2, 2)), np.eye(2), 0.7 * Gi, 0.7 * 75.0 * Gi)
    loop = Loop(G, K)
    cl = np.sort(closed_loop_poles(loop).real)
    assert np.allclose(cl, [-0.7, -0.7, -1 / 75, -1 / 75], rtol=1e-8)
    assert 1 / 0.7 == pytest.approx(1.43, abs=0.005)  # the published time constant 1.43
    for ch in loop_margins(loop):
        assert ch.gain_margin == math.inf
        assert ch.phase_margin_deg == pytest.approx(90.0, abs=1e-6)
        assert ch.phase_margin_frequency == pytest.approx(0.7, rel=1e-9)
    pert = loop.with_gains([1.2, 0.8])
    # input-cut L = K G E is no longer K G; the gains act at the controller outputs, which
    # for this loop (K G diagonal) is the same as at the plant inputs
    cl = np.sort(closed_loop_poles(pert).real)
    assert np.allclose(cl, [-0.84, -0.56, -1 / 75, -1 / 75], rtol=1e-8)
    assert all(is_stable(pert, m) for m in METHODS)


# ---------------------------------------------------------------------------
# paper 2's identities and properties


def test_eq_12_and_eq_4_with_corrected_sign() -> None:
    rng = np.random.default_rng(5)
    P, K = control.rss(4, 3, 2), control.rss(2, 2, 3)
    loop = Loop(P, K, delay=[0.05, 0.1])
    w = np.logspace(-2, 2, 40)
    L = loop.frequency_response_array(w)
    det = L[0, 0] * L[1, 1] - L[0, 1] * L[1, 0] + L[0, 0] + L[1, 1] + 1.0
    rd = return_difference(loop, w)
    assert np.allclose(rd.det, det, rtol=1e-12)
    # eq. (4) in paper 2's positive-feedback form, W^u = -L, with the sign slip corrected:
    # det(E - W^u) = 1 - W11 - W22 + W11 W22 - W12 W21
    Wu = -L
    eq4 = 1 - Wu[0, 0] - Wu[1, 1] + Wu[0, 0] * Wu[1, 1] - Wu[0, 1] * Wu[1, 0]
    assert np.allclose(rd.det, eq4, rtol=1e-12)
    assert np.allclose(rd.W_pc, 1 - eq4, rtol=1e-12)
    # eq. (7)/(11)-(12): 1 + l_i = det(I + L) / det(I + L_oo), and W_pc(i) = -l_i
    mg = loop_margins(loop, w)
    assert np.allclose(1 + mg[0].response, det / (1 + L[1, 1]), rtol=1e-10)
    assert np.allclose(1 + mg[1].response, det / (1 + L[0, 0]), rtol=1e-10)
    Wpc7 = Wu[1, 1] + Wu[0, 1] * Wu[1, 0] / (1 - Wu[0, 0])  # eq. (7), channel 2 broken
    assert np.allclose(-mg[1].response, Wpc7, rtol=1e-10)
    del rng


@pytest.mark.parametrize("seed", range(6))
def test_channel_gain_margin_is_the_stability_boundary(seed: int) -> None:
    # A stable random 2-channel loop; scaling channel i by its gain margin (1 ± 1e-4) must
    # cross the boundary of the closed-loop poles — the meaning of loop-at-a-time margins.
    rng = np.random.default_rng(100 + seed)
    for _ in range(50):
        P = StateSpaceData(rng.normal(size=(3, 3)) - 1.5 * np.eye(3), rng.normal(size=(3, 2)),
                           rng.normal(size=(2, 3)), np.zeros((2, 2)))
        loop = Loop(P, rng.normal(size=(2, 2)), delay=[0.02, 0.05] if seed % 2 else None)
        if is_stable(loop):
            break
    mg = loop_margins(loop)
    for ch in mg:
        if math.isfinite(ch.gain_margin):
            k = ch.gain_margin
            assert is_stable(loop.with_gains(k * (1 - 1e-4), channels=ch.channel), "poles")
            assert not is_stable(loop.with_gains(k * (1 + 1e-4), channels=ch.channel),
                                 "poles")
        if ch.lower_gain_margin > 0:
            k = ch.lower_gain_margin
            assert is_stable(loop.with_gains(k * (1 + 1e-4), channels=ch.channel), "poles")
            assert not is_stable(loop.with_gains(k * (1 - 1e-4), channels=ch.channel),
                                 "poles")


def test_delay_margin_is_the_stability_boundary() -> None:
    # SISO 5/((s+1)(s+2)): extra delay = delay margin puts a closed-loop root on jω_c;
    # Padé order 12 is accurate there to far below the 1 % steps used.
    sys = control.tf([5.0], [1.0, 3.0, 2.0])
    mg = loop_margins(Loop(sys, 1.0))[0]
    dm = mg.delay_margin_s
    assert dm == pytest.approx(math.radians(mg.phase_margin_deg) / mg.phase_margin_frequency)
    assert is_stable(Loop(sys, 1.0, delay=0.99 * dm), "poles", pade_order=12)
    assert not is_stable(Loop(sys, 1.0, delay=1.01 * dm), "poles", pade_order=12)
    assert is_stable(Loop(sys, 1.0, delay=0.99 * dm), "return_difference")
    assert not is_stable(Loop(sys, 1.0, delay=1.01 * dm), "return_difference")


def test_integrators_and_unstable_open_loop_counts() -> None:
    # 1/(s(s-1)) with PD-like gain: P = 1 unstable pole, the integrator is indented
    sys = control.tf([1.0], [1.0, -1.0, 0.0])
    K = control.tf([3.0, 1.0], [0.01, 1.0])
    loop = Loop(sys, K)
    rd = return_difference(loop)
    assert rd.open_loop_unstable == 1 and rd.indented_poles == (0j,)
    assert rd.stable == is_stable(loop, "poles") is True
    assert rd.encirclements == 1 and rd.closed_loop_unstable == 0
    # a discrete integrator 1/(z-1) with gain 0.5: pole z = 0.5, stable; gain 2.5: z = -1.5
    Pz = control.tf([1.0], [1.0, -1.0], 1.0)
    assert all(is_stable(Loop(Pz, 0.5), m) for m in METHODS)
    assert not any(is_stable(Loop(Pz, 2.5), m) for m in METHODS)


def test_characteristic_loci_are_tracked_without_swaps() -> None:
    # L = diag(2/(s+1), 1/(0.1 s + 1)·0.5 + ...): two loci whose magnitudes cross; sorted
    # eigenvalues would swap, tracked ones must stay on their own transfer function
    P = StateSpaceData(np.diag([-1.0, -10.0]), np.eye(2), np.diag([2.0, 10.0]), np.zeros((2, 2)))
    loop = Loop(P, np.eye(2))
    cl = characteristic_loci(loop)
    s = 1j * cl.omega
    a, b = 2.0 / (s + 1.0), 10.0 / (s + 10.0)
    first_is_a = abs(cl.loci[0, 0] - a[0]) < abs(cl.loci[0, 0] - b[0])
    la, lb = (cl.loci[0], cl.loci[1]) if first_is_a else (cl.loci[1], cl.loci[0])
    assert np.allclose(la, a, rtol=1e-10) and np.allclose(lb, b, rtol=1e-10)
    assert cl.stable and cl.encirclements == 0
    # loci equal numpy's eigenvalues as sets on a random MIMO loop
    loop = Loop(control.rss(5, 3, 3), control.rss(2, 3, 3))
    cl = characteristic_loci(loop, np.logspace(-1, 1, 20))
    L = loop.frequency_response_array(cl.omega)
    for k in range(cl.omega.size):
        ref = np.sort_complex(np.linalg.eigvals(L[:, :, k]))
        assert np.allclose(np.sort_complex(cl.loci[:, k]), ref, rtol=1e-9, atol=1e-12)


def test_characteristic_loci_deciding_locus() -> None:
    # decoupled loci 1/(s+1)^3 and 2/(s+1)^3 cross the negative real axis at -1/8 and -2/8
    # (ω = √3): a common gain of 4 puts the second through -1 first
    den = [1.0, 3.0, 3.0, 1.0]
    P = control.tf([[[1.0], [0.0]], [[0.0], [1.0]]], [[den, [1.0]], [[1.0], den]])
    loop = Loop(P, np.diag([1.0, 2.0]))  # loci 1/(s+1)^3 and 2/(s+1)^3: GM 8 and 4
    cl = characteristic_loci(loop)
    assert cl.deciding_gain == pytest.approx(4.0, rel=1e-9)
    lam = cl.loci[cl.deciding]
    assert abs(lam[0]) == pytest.approx(2.0, rel=1e-9)  # the deciding locus is 2/(s+1)^3


def test_output_cut_extra_zeros_and_equal_rest() -> None:
    loop = lateral_example()
    oc = output_cut(loop)
    assert oc.extra_zeros == 2  # 4 outputs, 2 channels: rank P K <= 2
    assert oc.extra_max < 1e-12
    assert oc.match_error < 1e-9 and oc.det_error < 1e-9
    assert oc.stable and oc.closed_loop_unstable == 0
    # a wide loop (more channels than outputs): the extra zeros are in the input cut
    wide = Loop(control.rss(3, 1, 3), control.rss(1, 3, 1))
    oc = output_cut(wide, np.logspace(-1, 1, 30))
    assert oc.extra_zeros == 2 and oc.extra_max < 1e-12


def test_lateral_example_all_methods_stable_and_margins() -> None:
    loop = lateral_example()
    assert all(is_stable(loop, m) for m in METHODS)
    mg = loop_margins(loop)
    # the design targets of docs/stability.md: GM > 2 (6 dB), PM > 45 deg in each loop
    for ch in mg:
        assert ch.gain_margin > 2.0 and ch.phase_margin_deg > 45.0
    # R_rudder just beyond the rudder loop's gain margin: unstable by every method
    k = mg["rudder"].gain_margin
    assert all(is_stable(lateral_example(R_rudder=0.99 * k), m) for m in METHODS)
    assert not any(is_stable(lateral_example(R_rudder=1.01 * k), m) for m in METHODS)


def test_user_grid_too_coarse_is_reported() -> None:
    loop = Loop(control.tf([1.0], [1.0, 0.02, 1.0]), 0.5)  # resonance at 1 rad/s, ζ = 0.01
    coarse = np.array([0.1, 0.5, 2.0, 10.0])
    rd = return_difference(loop, coarse)
    mg = loop_margins(loop, coarse)
    assert any("too coarse" in w for w in mg.warnings)
    assert rd.stable == is_stable(loop)  # the verdict never depends on the user grid
    fine = np.linspace(0.0, 5.0, 20001)
    assert not any("too coarse" in w for w in loop_margins(loop, fine).warnings)
    cl = characteristic_loci(loop, coarse)
    assert cl.omega.size == 4


def test_bad_input() -> None:
    loop = Loop(control.tf([1.0], [1.0, 1.0]), 1.0)
    with pytest.raises(LoopError, match="unknown method"):
        is_stable(loop, "guess")
    with pytest.raises(LoopError, match="expected an aeroftc Loop"):
        return_difference("loop")  # type: ignore[arg-type]
    with pytest.raises(LoopError, match="increasing"):
        return_difference(loop, [1.0, 0.5])
    with pytest.raises(LoopError, match="non-negative"):
        loop_margins(loop, [-1.0, 1.0])
    dl = Loop(control.c2d(control.tf([1.0], [1.0, 1.0]), 0.1), 1.0)
    with pytest.raises(LoopError, match="Nyquist frequency"):
        characteristic_loci(dl, [1.0, 100.0])


def test_neutral_delayed_loop_is_flagged() -> None:
    # static 2.0 through a delay: 1 + 2 e^{-sτ} = 0 has roots with Re s = ln 2 / τ > 0 at
    # every frequency band — a neutral system; the result must say its verdict is unreliable
    rd = return_difference(Loop(2.0, 1.0, delay=0.1))
    assert any("neutral-type" in w for w in rd.warnings)


def test_results_to_dict_are_plain() -> None:
    loop = lateral_example()
    import json

    for res in (return_difference(loop), loop_margins(loop), characteristic_loci(loop),
                output_cut(loop)):
        d = res.to_dict()
        json.dumps(d, default=float, allow_nan=True)


def test_figures_build() -> None:
    from aeroftc.plots import plot_characteristic_loci, plot_loop_margins, plot_return_difference

    loop = lateral_example()
    fig = plot_loop_margins(loop_margins(loop))
    assert len(fig.axes) == 4 and "rudder" in fig.axes[0].get_title()
    fig = plot_return_difference(return_difference(loop))
    assert "N = 0" in fig.axes[0].get_title()
    fig = plot_characteristic_loci(characteristic_loci(loop))
    assert len(fig.axes[0].lines) >= 2 * loop.n_channels
    fig.canvas.draw()  # renders without warnings (pytest: filterwarnings = error)


# ---------------------------------------------------------------------------
# margins that are never optimistic (issue 11): each checked against the closed-loop
# poles at the margin, a dense brute-force sweep, or a closed form


def _poles_verdict(loop: Loop, k: float) -> str:
    return classify(loop.with_gains(k), "poles").verdict


def test_gain_crossing_exactly_at_the_nyquist_frequency() -> None:
    """0.4/(z + 0.2), T = 1: L(−1) = −0.5, so GM = 2 at ω = π (closed loop z + 1 at k = 2)."""
    loop = Loop(control.tf([0.4], [1.0, 0.2], 1.0), 1.0, dt=1.0)
    ch = loop_margins(loop)[0]
    assert ch.gain_margin == pytest.approx(2.0, rel=1e-12)
    assert ch.gain_margin_frequency == pytest.approx(math.pi, rel=1e-12)
    assert np.allclose(closed_loop_poles(loop.with_gains(2.0)), [-1.0], atol=1e-12)
    assert [_poles_verdict(loop, k) for k in (1.99, 2.0, 2.01)] == \
        ["stable", "marginal", "unstable"]


def test_gain_margin_exactly_one_is_reported_and_the_loop_is_marginal() -> None:
    """1.5/(z − 0.5): L(−1) = −1, GM = 1; closed loop z + 1 = 0."""
    loop = Loop(control.tf([1.5], [1.0, -0.5], 1.0), 1.0, dt=1.0)
    ch = loop_margins(loop)[0]
    assert ch.gain_margin == pytest.approx(1.0, rel=1e-12)
    assert ch.verdict == "marginal" and not ch.stable
    assert {classify(loop, m).verdict for m in METHODS} == {"marginal"}


def test_gain_crossings_at_dc_and_at_infinity() -> None:
    # −0.5/(s + 1): l(0) = −0.5 — GM = 2 at ω = 0 (closed loop s + 1 − 1 = s at k = 2)
    loop = Loop(control.tf([-0.5], [1.0, 1.0]), 1.0)
    ch = loop_margins(loop)[0]
    assert (ch.gain_margin, ch.gain_margin_frequency) == (pytest.approx(2.0), 0.0)
    assert [_poles_verdict(loop, k) for k in (1.99, 2.0, 2.01)] == \
        ["stable", "marginal", "unstable"]
    # (1 − 0.5 s)/(s + 2): l(j∞) = −0.5 — GM = 2 at ω = ∞; closed loop
    # (1 − k/2) s + 2 + k: the root −(2 + k)/(1 − k/2) crosses to +∞ at k = 2
    loop = Loop(control.tf([-0.5, 1.0], [1.0, 2.0]), 1.0)
    ch = loop_margins(loop)[0]
    assert ch.gain_margin == pytest.approx(2.0, rel=1e-12)
    assert ch.gain_margin_frequency == math.inf
    assert _poles_verdict(loop, 1.99) == "stable" and _poles_verdict(loop, 2.01) == "unstable"


@pytest.mark.parametrize("num, den", [([4.0], [1.0, 3.0, 3.0, 1.0]),
                                      ([25.0], [1.0, 10.0, 10.0, 10.0]),
                                      ([2.0, 1.0], [1.0, 3.0]),
                                      ([1.0, 0.5], [1.0, 0.6, 1.2, 0.1])])
def test_stability_margin_is_refined_to_the_true_minimum(num: list[float],
                                                         den: list[float]) -> None:
    """min |1 + L(jω)| against a brute-force sweep (4e6 points, then a local polish), and
    equal to the disk margin at skew 1 (α = 1/‖S‖∞)."""
    from scipy.optimize import minimize_scalar

    from aeroftc.margins import disk_margins

    L = control.tf(num, den)
    sm = loop_margins(Loop(L, 1.0))[0].stability_margin
    w = np.concatenate([[0.0], np.logspace(-4, 4, 4_000_000), [1e12]])
    v = np.abs(1.0 + L(1j * w))
    k = int(np.argmin(v))
    lo, hi = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
    res = minimize_scalar(lambda x: abs(1.0 + L(1j * x)), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-14})
    brute = min(float(v.min()), float(res.fun))
    assert sm <= brute * (1 + 1e-12)          # never larger than the true minimum
    assert sm == pytest.approx(brute, rel=1e-9)
    assert disk_margins(L, skew=1.0).multiloop.alpha == pytest.approx(sm, rel=1e-9)


def test_delay_margin_zero_when_the_loop_is_neutral_or_not_stable() -> None:
    from scipy.optimize import fsolve

    # (2s + 1)/(s + 3): |L(j∞)| = 2 > 1 — any delay τ destabilises: near s = (ln 2 + jπ)/τ
    # the quasi-polynomial (s + 3) + (2s + 1) e^{-sτ} has a root with Re s > 0
    loop = Loop(control.tf([2.0, 1.0], [1.0, 3.0]), 1.0)
    ch = loop_margins(loop)[0]
    assert ch.stable and ch.delay_margin_s == 0.0 and ch.delay_margin_frequency == math.inf
    for tau in (1e-3, 0.1, 2.0):
        def f(x: np.ndarray, tau: float = tau) -> list[float]:
            s = complex(x[0], x[1])
            r = (s + 3) + (2 * s + 1) * np.exp(-s * tau)
            return [r.real, r.imag]
        x = fsolve(f, [math.log(2) / tau, 3 * math.pi / tau], xtol=1e-13)
        assert abs(complex(*f(x))) < 1e-8 * max(1.0, abs(complex(*x)))
        assert x[0] > 0.1 / tau
    # −1/(s + 1): already marginal (closed-loop pole at s = 0) — delay margin 0, not inf
    ch = loop_margins(Loop(control.tf([-1.0], [1.0, 1.0]), 1.0))[0]
    assert ch.verdict == "marginal" and ch.delay_margin_s == 0.0
    # an unstable loop: 2/(s − 1) with k = 0.4 (closed loop s − 1 + 0.8 = s − 0.2)
    ch = loop_margins(Loop(control.tf([2.0], [1.0, -1.0]), 0.4))[0]
    assert ch.verdict == "unstable" and ch.delay_margin_s == 0.0


@pytest.mark.parametrize("kind, seed", [("rational", 21), ("discrete", 22), ("proper", 23)])
def test_agreement_within_1e_3_of_the_boundary(kind: str, seed: int) -> None:
    """Random loops moved next to the boundary on purpose: the common gain k* at which the
    closed loop changes stability is found by bisection on the sign of the spectral
    abscissa (poles only); at k*(1 ∓ 1e-4) the least stable pole lies within 1e-3 of the
    boundary, at k* itself within the shared band.  Every method must give the poles'
    classification at all three gains (stable/unstable either side, marginal on it)."""
    rng = np.random.default_rng(seed)
    done = {"near": 0, "marginal": 0}
    tries = 0
    while done["marginal"] < 6 and tries < 60:
        tries += 1
        loop = _random_loop(rng, kind)
        if loop.dt is None and np.any(loop.delay > 0):
            continue

        def sa(k: float, loop: Loop = loop) -> float:
            try:
                p = closed_loop_poles(loop.with_gains(k))
            except LoopError:  # I + D singular at this gain: an algebraic loop
                return math.nan
            return _stability_distance(p, loop.is_discrete)

        lo, hi = 1e-3, 1e3
        if (sa(lo) < 0) == (sa(hi) < 0) or not np.isfinite([sa(lo), sa(hi)]).all():
            continue
        s_lo = sa(lo) < 0
        for _ in range(200):
            mid = math.sqrt(lo * hi)
            v = sa(mid)
            if not math.isfinite(v):
                break
            if (v < 0) == s_lo:
                lo = mid
            else:
                hi = mid
            if hi / lo - 1 < 4e-16:
                break
        k_star = lo
        if not all(0 < abs(sa(k)) < 1e-3 for k in (k_star * (1 - 1e-4), k_star * (1 + 1e-4))):
            continue  # crossed through infinity (I + D singular at k*), not at the axis
        ref = classify(loop.with_gains(k_star), "poles")
        if ref.verdict != "marginal" or ref.uncertain:
            continue  # the boundary is crossed by a jump (e.g. an algebraic loop), not a pole
        for k in (k_star * (1 - 1e-4), k_star, k_star * (1 + 1e-4)):
            lk = loop.with_gains(k)
            truth = classify(lk, "poles")
            d = _stability_distance(closed_loop_poles(lk), lk.is_discrete)
            if k != k_star:
                assert 0 < abs(d) < 1e-3 and truth.verdict != "marginal", (d, truth)
                done["near"] += 1
            for method in FREQ_METHODS:
                got = classify(lk, method)
                assert got.verdict == truth.verdict, (method, k / k_star, lk, got, truth)
        done["marginal"] += 1
    assert done["marginal"] >= 6 and done["near"] >= 12, done
