"""Disk margins (Seiler, Packard & Gahinet, IEEE CSM 40(5), 2020 — "SPG" below).

Evidence: SPG's published examples (SISO loop and the spinning satellite),
python-control 0.10.2's ``disk_margins`` on the same frequency grid (SISO, where
it runs without slycot), brute-force μ of small matrices (max over the phases
of a unitary diagonal Q of ρ(M Q), which *is* μ for complex scalar blocks), and
closed-loop poles of the loop with the reported worst perturbation inserted.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from aeroftc.errors import LoopError
from aeroftc.loop import Loop, lateral_example
from aeroftc.margins import (
    disk_gain_range,
    disk_margins,
    disk_phase_margin,
    mu_bounds,
    worst_case_loop,
)
from aeroftc.stability import closed_loop_poles

SISO = control.tf(25, [1, 10, 10, 10])          # SPG's SISO example


def satellite(a: float = 10.0) -> Loop:
    """SPG's spinning satellite (Doyle; Skogestad & Postlethwaite ex. 3.8), K = I."""
    P = control.ss([[0, a], [-a, 0]], np.eye(2), [[1, a], [-a, 1]], np.zeros((2, 2)))
    return Loop(P, np.eye(2), names=["x", "y"], output_names=["y1", "y2"])


# --- published numbers ------------------------------------------------------------------
def test_spg_siso_example() -> None:
    # SPG 2020, SISO example: alpha = 0.46 at w0 = 1.94 rad/s, gains [0.63, 1.59]
    # (printed to 2 digits; tolerance half a unit of the last digit, 0.012 for w0).
    m = disk_margins(SISO).multiloop
    assert m.alpha == pytest.approx(0.46, abs=0.005)
    assert m.frequency == pytest.approx(1.94, abs=0.02)
    assert m.gain_range[0] == pytest.approx(0.63, abs=0.005)
    assert m.gain_range[1] == pytest.approx(1.59, abs=0.005)
    # balanced disk: phase margin 2 atan(alpha/2) (SPG eq. 10 with sigma = 0)
    assert m.phase_margin_deg == pytest.approx(math.degrees(2 * math.atan(m.alpha / 2)),
                                               rel=1e-12)
    # classical margins are looser than the disk ones (the disk is a subset)
    gm, pm, _, _ = control.margin(SISO)
    assert m.gain_range[1] < gm and m.phase_margin_deg < pm


def test_spinning_satellite_loop_at_a_time_infinite_multiloop_small() -> None:
    # SPG 2020, spinning satellite: each loop alone has alpha = 2 (gain margin [0, inf],
    # phase margin 90 deg) while simultaneous perturbations of both channels destabilise
    # at alpha = 0.0998 (gains [0.905, 1.105], phase 5.7 deg); at inputs and outputs
    # together 0.0499 (the same numbers are used in RobustAndOptimalControl.jl's tests).
    for at in ("input", "output"):
        dm = disk_margins(satellite(), at=at)
        for lat in dm.loop_at_a_time:
            assert lat.alpha == pytest.approx(2.0, rel=1e-9)
            assert lat.gain_range == (pytest.approx(0.0, abs=1e-9), math.inf)
            assert lat.gain_margin_db == math.inf
            assert lat.phase_margin_deg == pytest.approx(90.0, abs=1e-6)
        m = dm.multiloop
        assert m.alpha == pytest.approx(0.0998, abs=0.0001)
        assert m.gain_range[0] == pytest.approx(0.905, abs=0.001)
        assert m.gain_range[1] == pytest.approx(1.105, abs=0.001)
        assert m.phase_margin_deg == pytest.approx(5.7, abs=0.05)
        assert 0 <= m.gap <= 1e-9
    both = disk_margins(satellite(), at="both").multiloop
    assert both.alpha == pytest.approx(0.0499, abs=0.0001)
    assert len(both.channels) == 4


# --- python-control 0.10.2 on the same grid (SISO: no slycot needed) -------------------
@pytest.mark.parametrize("skew", [0.0, 0.5, 1.0, -0.5])
@pytest.mark.parametrize("L", [SISO, control.tf([2.0, 1.0], [1.0, 3.0, 2.0, 0.0]),
                               control.tf([0.5], [1.0, 1.0]) * control.tf(*control.pade(0.3, 4)),
                               control.tf([3.0], [1.0, -1.0])],
                         ids=["spg", "integrator", "pade-delay", "unstable-open-loop"])
def test_agrees_with_python_control(L, skew) -> None:
    omega = np.logspace(-2, 2, 801)
    DM, DGM, DPM = control.disk_margins(L, omega, skew=skew)
    m = disk_margins(L, skew=skew, omega=omega).multiloop
    assert m.alpha == pytest.approx(DM, rel=1e-10)
    gmin_raw = (1 - 0.5 * DM * (1 - skew)) / (1 + 0.5 * DM * (1 + skew))
    den = 1 - 0.5 * DM * (1 + skew)
    gmax_raw = math.inf if den == 0 else (1 + 0.5 * DM * (1 - skew)) / den
    if gmin_raw > 0 and gmax_raw > 0:
        assert m.gain_margin_db == pytest.approx(DGM, rel=1e-9)
    else:
        # python-control takes 20 log10 min(1/gamma_min, gamma_max) with a raw intercept < 0,
        # gets nan and reports inf; the disk still bounds the gain on its finite side.
        assert DGM == math.inf
        lo, hi = m.gain_range
        finite = min(math.inf if lo <= 0 else 1 / lo, hi)
        assert m.gain_margin_db == pytest.approx(20 * math.log10(finite), rel=1e-12)
    if math.isfinite(DPM):
        assert m.phase_margin_deg == pytest.approx(DPM, rel=1e-9)
    else:                       # python-control: inf when the disk holds the unit circle
        assert m.phase_margin_deg == 180.0


def test_agrees_with_python_control_discrete() -> None:
    Ld = control.c2d(control.tf([2.0], [1.0, 3.0, 2.0]), 0.05)
    omega = np.linspace(0.01, math.pi / 0.05, 500)
    DM, DGM, DPM = control.disk_margins(Ld, omega)
    m = disk_margins(Ld, omega=omega).multiloop
    assert m.alpha == pytest.approx(DM, rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(DPM, rel=1e-9)


# --- the disk ----------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(alpha=st.floats(0.01, 1.9), skew=st.floats(-0.9, 0.9))
def test_gain_and_phase_from_the_disk_boundary(alpha, skew) -> None:
    # Sample the boundary of D(alpha, sigma) = {(1 + a d)/(1 - b d): |d| = alpha}:
    # its real-axis extremes are the gain range, and the largest phase of a unit-modulus
    # point inside the disk is the phase margin.
    a, b = (1 - skew) / 2, (1 + skew) / 2
    d = alpha * np.exp(1j * np.linspace(0, 2 * np.pi, 200001))
    if b * alpha >= 1:
        return
    f = (1 + a * d) / (1 - b * d)
    gmin, gmax = disk_gain_range(alpha, skew)
    assert max(f.real.min(), 0.0) == pytest.approx(gmin, rel=1e-6, abs=1e-9)  # < 0: down to 0
    assert f.real.max() == pytest.approx(gmax, rel=1e-6)
    unit = np.abs(np.abs(f) - 1) < 2e-4
    if unit.any():
        assert np.abs(np.angle(f[unit], deg=True)).max() == pytest.approx(
            disk_phase_margin(alpha, skew), abs=0.05)


# --- mu bounds ---------------------------------------------------------------------------
def _brute_mu(M: np.ndarray, n: int) -> float:
    k = M.shape[0]
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    grids = np.meshgrid(*([th] * (k - 1)), indexing="ij")
    Q = np.exp(1j * np.stack([np.zeros_like(grids[0]), *grids], axis=-1)).reshape(-1, k)
    MQ = M[None] * Q[:, None, :]
    if k == 2:
        # closed form: λ = (a + d)/2 ± sqrt(((a − d)/2)² + bc) — LAPACK's eigenvalues of a
        # nearly defective 2×2 are off by ~sqrt(eps) (M = [[1j, 7.8e-16j], [1, 1j]]: ρ computed
        # 1.0000000211, exactly 1.0000000197, which made a correct upper bound look too low)
        a, b, c, d = MQ[:, 0, 0], MQ[:, 0, 1], MQ[:, 1, 0], MQ[:, 1, 1]
        r = np.sqrt(((a - d) / 2) ** 2 + b * c)
        return float(np.maximum(np.abs((a + d) / 2 + r), np.abs((a + d) / 2 - r)).max())
    return float(np.abs(np.linalg.eigvals(MQ)).max())


complex_entries = st.tuples(st.floats(-3, 3), st.floats(-3, 3)).map(lambda z: complex(*z))


@settings(max_examples=20, deadline=None)
@given(st.lists(complex_entries, min_size=4, max_size=4))
@example([1j, 7.8e-16j, 1, 1j])  # nearly defective: LAPACK's ρ is sqrt(eps) off
def test_mu_2x2_equals_brute_force(vals) -> None:
    M = np.array(vals).reshape(2, 2)
    b = mu_bounds(M)
    brute = _brute_mu(M, 4096)     # phase grid 2pi/4096: relative error < 1e-6 or so
    scale = max(np.abs(M).max(), 1e-3)
    assert b.lower[0] <= b.upper[0] + 1e-12
    assert b.upper[0] >= brute - 1e-9 * scale
    assert b.upper[0] <= brute + 2e-4 * scale      # k <= 3: the D-scaling bound is mu
    assert b.lower[0] >= brute - 2e-4 * scale
    rho, sig = _brute_mu(M, 1), np.linalg.norm(M, 2)   # ρ(M) in closed form
    assert rho - 1e-9 * scale <= b.upper[0] <= sig + 1e-9 * scale
    if b.lower[0] > 1e-6:
        D = np.diag(b.perturbation[0])
        assert np.abs(np.linalg.det(np.eye(2) - M @ D)) < 1e-8
        assert np.abs(b.perturbation[0]).max() == pytest.approx(1 / b.lower[0], rel=1e-9)


@settings(max_examples=5, deadline=None)
@given(st.lists(complex_entries, min_size=9, max_size=9))
def test_mu_3x3_bounds_bracket_brute_force(vals) -> None:
    M = np.array(vals).reshape(3, 3)
    b = mu_bounds(M)
    brute = _brute_mu(M, 128)
    scale = max(np.abs(M).max(), 1e-3)
    assert b.upper[0] >= brute - 1e-9 * scale
    assert b.lower[0] <= b.upper[0] + 1e-12
    assert b.upper[0] <= brute * 1.01 + 1e-6 * scale   # exact for 3 scalar blocks, grid 2.8 deg


def test_mu_bounds_published_shape() -> None:
    # sigma_max = 10 but mu = sqrt(|m12 m21|) = 1 for an off-diagonal 2x2
    b = mu_bounds(np.array([[0.0, 10.0], [0.1, 0.0]]))
    assert b.upper[0] == pytest.approx(1.0, rel=1e-9)
    assert b.lower[0] == pytest.approx(1.0, rel=1e-9)


# --- worst perturbation by closed-loop poles ---------------------------------------------
@pytest.mark.parametrize("at", ["input", "output", "both"])
def test_worst_perturbation_puts_poles_on_the_axis(at) -> None:
    loop = satellite()
    m = disk_margins(loop, at=at).multiloop
    assert np.abs(m.perturbation).max() == pytest.approx(m.alpha_upper, rel=1e-9)
    poles = closed_loop_poles(worst_case_loop(loop, m))
    i = np.argmin(np.abs(poles - 1j * m.frequency))
    assert abs(poles[i] - 1j * m.frequency) < 1e-6 * max(1.0, m.frequency)


def test_lateral_example_multiloop_below_each_loop_and_certified() -> None:
    loop = lateral_example()
    dm = disk_margins(loop)
    m = dm.multiloop
    assert m.alpha <= min(x.alpha for x in dm.loop_at_a_time) + 1e-9
    assert 0 <= m.gap <= 1e-6 * m.alpha
    poles = closed_loop_poles(worst_case_loop(loop, m))      # delays by Pade order 8
    assert np.min(np.abs(poles - 1j * m.frequency)) < 1e-6 * m.frequency
    # output cut of the diagonal design (issue 17: coupled=False): the unused outputs
    # (omega_y, gamma) are not fed back: alpha = 2 exactly
    out = disk_margins(lateral_example(coupled=False), at="output")
    alphas = {x.channels[0]: x.alpha for x in out.loop_at_a_time}
    assert alphas["omega_y"] == pytest.approx(2.0) and alphas["gamma"] == pytest.approx(2.0)
    assert out.loop_at_a_time[1].gain_range[1] == math.inf


def test_unstable_loop_has_zero_margins() -> None:
    dm = disk_margins(control.tf([1.0], [1.0, -1.0]) * 0.5)     # pole at +0.5 closed
    assert not dm.stable
    assert dm.multiloop.alpha == 0.0 and dm.loop_at_a_time[0].alpha == 0.0


def test_result_exports() -> None:
    import json

    dm = disk_margins(satellite())
    d = json.loads(json.dumps(dm.to_dict(), allow_nan=False))
    assert d["multiloop"]["alpha"] == pytest.approx(0.0998, abs=1e-4)
    assert d["loop_at_a_time"][0]["gain_range"][1] is None
    assert len(dm.rows()) == 3


@pytest.mark.parametrize("kw, match", [({"at": "middle"}, "at is"),
                                       ({"skew": float("nan")}, "skew"),
                                       ({"omega": [-1.0, 1.0]}, "omega")])
def test_bad_arguments(kw, match) -> None:
    with pytest.raises(LoopError, match=match):
        disk_margins(SISO, **kw)


def test_non_square_loop_transfer_rejected() -> None:
    with pytest.raises(LoopError, match="square"):
        disk_margins(np.ones((2, 1)))


def test_satellite_worst_frequency_is_low_and_matches_brute_force() -> None:
    # The worst frequency of the spinning satellite sits near 0.05 rad/s, below the
    # open-loop poles (|p| = 10): alpha = 1/max_w mu(M(jw)) with mu by brute force over
    # the phase of Q = diag(1, e^{j theta}) on a fine grid around the reported frequency.
    m = disk_margins(satellite()).multiloop
    a = 10.0
    best = 0.0
    for w in np.linspace(0.03, 0.08, 51):
        s = 1j * w
        P = np.array([[s - a * a, a * (s + 1)], [-a * (s + 1), s - a * a]]) / (s * s + a * a)
        M = np.linalg.inv(np.eye(2) + P) - 0.5 * np.eye(2)
        best = max(best, _brute_mu(M, 8192))
    assert m.alpha == pytest.approx(1 / best, rel=1e-6)


def test_disk_margin_plot() -> None:
    from aeroftc.plots import plot_disk_margins

    fig = plot_disk_margins(disk_margins(satellite()))
    assert len(fig.axes[0].lines) >= 3


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=2, max_size=2), st.booleans())
def test_simultaneous_gains_inside_the_guaranteed_range_stay_stable(u, which) -> None:
    # SPG: every simultaneous real gain f_i in [gamma_min, gamma_max] lies in the disk, so the
    # loop with diag(f) at the inputs is stable (a property the theory guarantees).
    loop = satellite() if which else lateral_example()
    m = disk_margins(loop).multiloop
    lo, hi = m.gain_range
    hi = min(hi, 1e3)
    g = [lo + 1e-3 * (hi - lo) + x * 0.998 * (hi - lo) for x in u]
    poles = closed_loop_poles(loop.with_gains(g))
    assert poles.real.max() < 0


# ---------------------------------------------------------------------------
# disk margins as guaranteed lower bounds: ω → ∞ and the Nyquist frequency included


def _sweep_alpha(L: object, skew: float, w: np.ndarray) -> float:
    S = 1.0 / (1.0 + L(1j * w))                                 # type: ignore[operator]
    return float(1.0 / np.max(np.abs(S - 0.5 * (1 - skew))))


def test_disk_margin_whose_supremum_is_approached_at_infinity() -> None:
    """L = (0.2 s + 3)/(s + 1): |S − 1/2| grows monotonically to |1/1.2 − 1/2| = 1/3 as
    ω → ∞, so α = 3 exactly (closed form); a grid ending at 100 max|p| would give more."""
    L = control.tf([0.2, 3.0], [1.0, 1.0])
    dm = disk_margins(L)
    w = np.logspace(-3, 2, 2001)
    assert _sweep_alpha(L, 0.0, w) > 3.0 + 1e-6      # a finite grid is optimistic
    assert dm.multiloop.alpha == pytest.approx(3.0, rel=1e-12)
    assert dm.multiloop.alpha <= 3.0 * (1 + 1e-12)   # a lower bound
    assert dm.loop_at_a_time[0].alpha == pytest.approx(3.0, rel=1e-12)
    assert dm.multiloop.frequency == math.inf


@pytest.mark.parametrize("skew", [-1.0, 0.0, 1.0])
def test_disk_margin_never_above_a_dense_sweep(skew: float) -> None:
    for num, den in (([25.0], [1.0, 10.0, 10.0, 10.0]), ([0.2, 3.0], [1.0, 1.0]),
                     ([1.0, 0.5], [1.0, 0.6, 1.2, 0.1]), ([-0.5, 1.0], [1.0, 2.0])):
        L = control.tf(num, den)
        w = np.concatenate([[0.0], np.logspace(-4, 6, 400_000)])
        ref = _sweep_alpha(L, skew, w)
        alpha = disk_margins(L, skew=skew).multiloop.alpha
        assert alpha <= ref * (1 + 1e-9), (num, den, alpha, ref)
        assert alpha == pytest.approx(ref, rel=1e-6)


def test_discrete_disk_margin_includes_the_nyquist_frequency() -> None:
    # 0.4/(z + 0.2): S(−1) = 1/(1 − 0.5) = 2 is the peak of |S| on the unit circle
    L = control.tf([0.4], [1.0, 0.2], 1.0)
    dm = disk_margins(L, skew=1.0)
    assert dm.multiloop.alpha == pytest.approx(0.5, rel=1e-12)
    assert dm.multiloop.frequency == pytest.approx(math.pi)


def test_marginal_loop_has_zero_disk_margin() -> None:
    dm = disk_margins(lateral_example().with_gains([0.0, 0.0]))
    assert not dm.stable and dm.multiloop.alpha == 0.0
    # no bound is computed for a loop that is not stable: the curves are zero on the grid
    assert dm.multiloop_alpha.shape == dm.omega.shape and not dm.multiloop_alpha.any()
    assert dm.loop_alpha.shape == (2, dm.omega.size) and not dm.loop_alpha.any()


def test_disk_margin_at_infinity_with_a_delay() -> None:
    """L = e^{−0.1 s} (0.5 s + 0.1)/(s + 1): |L| < 0.5 at every finite ω and → 0.5, while the
    delay turns its phase for ever, so sup |S − ½| = 1/(1 − 0.5) − ½ = 1.5 is approached only
    as ω → ∞ (at phase π): α = 2/3 exactly (small-gain: the nominal loop is stable)."""
    loop = Loop(control.tf([0.5, 0.1], [1.0, 1.0]), 1.0, delay=[0.1])
    dm = disk_margins(loop)
    assert dm.stable
    assert dm.multiloop.alpha == pytest.approx(2.0 / 3.0, rel=1e-4)
    assert dm.multiloop.alpha <= 2.0 / 3.0 * (1 + 1e-12)


def test_mu_lower_bound_of_a_subnormal_matrix_is_finite_and_warns_nothing() -> None:
    # found by hypothesis: the largest eigenvalue 2.2e-309j is subnormal, 1/λ overflows
    for tiny in (2.225073858507203e-309j, 2.225073858507203e-309):
        M = np.array([[0, 0], [0, tiny]])
        b = mu_bounds(M)
        assert b.lower[0] == pytest.approx(2.225073858507203e-309, rel=1e-12)
        assert b.upper[0] >= b.lower[0]
        assert np.all(np.isinf(b.perturbation[0]))   # no representable destabilising size


def test_a_large_gain_margin_is_found_not_reported_infinite() -> None:
    # 1/((s+1)...(s+6)): the phase crosses -180° at 1.61 rad/s where |L| = 1/2331; phase
    # crossings were searched only where |L| >= 1e-3, so GM was reported inf (review).
    # python-control's margin() is the independent reference.
    n = 6
    lam = np.arange(1.0, n + 1)
    A = np.diag(-lam) + np.diag(np.ones(n - 1), -1)
    B = np.zeros((n, 1))
    B[0] = 1
    C = np.zeros((1, n))
    C[0, -1] = 1
    plant = control.ss(A, B, C, 0)
    gm_ref, _, wg_ref, _ = control.margin(plant)
    from aeroftc.stability import loop_margins

    m = loop_margins(Loop(plant, np.eye(1)))[0]
    assert m.gain_margin == pytest.approx(float(gm_ref), rel=1e-9)
    assert m.gain_margin_frequency == pytest.approx(float(wg_ref), rel=1e-9)


@pytest.mark.parametrize("snapshot", [0, 1, 40, 99, 100, 150])
def test_descent_snapshot_is_the_shorter_descent(snapshot):
    """disk_margins reads the curve multiloop_alpha at step 40 of the multiloop margin's
    100-step descent: the same bits as a separate 40-step descent."""
    from aeroftc.margins import _descend_steps, _osborne

    rng = np.random.default_rng(7)
    Mn = rng.normal(size=(60, 3, 3)) + 1j * rng.normal(size=(60, 3, 3))
    d0 = _osborne(Mn)
    f, d, snap = _descend_steps(Mn, d0, iters=100, snapshot=snapshot)
    f_ref, d_ref = _descend_steps(Mn, d0, iters=100)
    np.testing.assert_array_equal(f, f_ref)
    np.testing.assert_array_equal(d, d_ref)
    np.testing.assert_array_equal(snap, _descend_steps(Mn, d0, iters=min(snapshot, 100))[0])


def test_two_by_two_upper_bound_in_closed_form():
    """min over D of σ̄(D M D⁻¹) for 2 × 2 (the multiloop margin of two channels), in closed
    form: against a bounded scalar minimisation over log d, and never above the iterative
    descent it replaces; b or c = 0 (decoupled) at the descent's clip."""
    import scipy.optimize

    from aeroftc.margins import _DLIM, _descend_steps, _optimal_2x2, _osborne

    rng = np.random.default_rng(3)
    Mn = rng.normal(size=(40, 2, 2)) + 1j * rng.normal(size=(40, 2, 2))
    Mn[:, 0, 1] *= np.geomspace(1e-4, 1e4, 40)              # badly scaled off-diagonals
    Mn[0, 0, 1] = 0.0
    Mn[1, 1, 0] = 0.0
    Mn[2, 0, 1] = Mn[2, 1, 0] = 0.0
    f, d = _optimal_2x2(Mn)
    assert np.all(d[:, 0] == 1.0)
    lim = math.log(_DLIM)
    for i in range(Mn.shape[0]):
        def sig(x: float, i: int = i) -> float:
            N = Mn[i].copy()
            N[0, 1] *= math.exp(-x)
            N[1, 0] *= math.exp(x)
            return float(np.linalg.svd(N, compute_uv=False)[0])

        best = scipy.optimize.minimize_scalar(sig, bounds=(-lim, lim), method="bounded",
                                              options={"xatol": 1e-10}).fun
        assert f[i] <= best * (1 + 1e-12), i
        assert f[i] >= best * (1 - 1e-9), i                  # a minimum, not below σ̄'s range
        assert f[i] == pytest.approx(sig(math.log(d[i, 1])), rel=1e-14)
    it, _ = _descend_steps(Mn, _osborne(Mn))
    assert np.all(f <= it * (1 + 1e-13))
    np.testing.assert_allclose(f, it, rtol=1e-6)
