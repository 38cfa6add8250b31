"""Issue 17: paper 2's lateral example with cross-coupled laws (a full 2 × 4 D, eq. 2).

Ground truth everywhere is the closed-loop poles (state space, delays by Padé), never our
own frequency-domain output: the domain's curvature is measured by bisection on the poles,
the margin-vs-other-gain curve is checked by the poles on either side of each gain margin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import aeroftc
from aeroftc import regions
from aeroftc.errors import LoopError
from aeroftc.loop import LATERAL_COUPLED_DESIGN, LATERAL_DESIGN, lateral_example
from aeroftc.lti import frequency_response_array
from aeroftc.stability import closed_loop_poles, loop_margins


def _abscissa(r_rudder: float, r_aileron: float, order: int = 12) -> float:
    return float(closed_loop_poles(lateral_example(r_rudder, r_aileron),
                                   pade_order=order).real.max())


def _critical_aileron(r_rudder: float, hi: float = 200.0) -> float:
    """The first R_aileron above 1 where the loop (R_rudder fixed) is unstable, by the poles."""
    assert _abscissa(r_rudder, 1.0) < 0
    lo, x = 1.0, 1.0
    while _abscissa(r_rudder, x * 1.1) < 0:
        x *= 1.1
        assert x < hi
    lo, hi = x, x * 1.1
    for _ in range(40):
        c = 0.5 * (lo + hi)
        lo, hi = (c, hi) if _abscissa(r_rudder, c) < 0 else (lo, c)
    return 0.5 * (lo + hi)


def test_coupled_controller_is_the_stated_law() -> None:
    d = LATERAL_COUPLED_DESIGN
    w = np.array([0.05, 0.3, 1.0, 7.0])
    s = 1j * w
    K = frequency_response_array(lateral_example().controller, w)   # y = [beta, wy, wx, gamma]
    rud = [d["K_p_beta"] + d["K_d_beta"] * s / (d["T_d_beta_s"] * s + 1) + d["K_i_beta"] / s,
           d["K_r_omega_y"] * d["T_w_omega_y_s"] * s / (d["T_w_omega_y_s"] * s + 1),
           d["K_r_omega_x"] + 0 * s, d["K_r_gamma"] + 0 * s]
    ail = [d["K_a_beta"] + 0 * s, 0 * s, d["K_p_omega_x"] + d["K_i_omega_x"] / s, 0 * s]
    for j in range(4):
        np.testing.assert_allclose(K[0, j], rud[j], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(K[1, j], ail[j], rtol=1e-13, atol=1e-15)
    # every cross-feed present: the D of eq. 2 is a full 2 x 4 apart from the structural zeros
    assert all(d[k] != 0 for k in ("K_d_beta", "K_r_omega_y", "K_r_omega_x", "K_r_gamma",
                                   "K_a_beta"))
    # actuators and delay as the diagonal design; coupled=False is that design unchanged
    loop = lateral_example()
    assert np.allclose(loop.delay, LATERAL_DESIGN["computing_delay_s"])
    assert np.array_equal(loop.plant.A, lateral_example(coupled=False).plant.A)
    with pytest.raises(LoopError, match="coupled"):
        lateral_example(coupled="yes")  # type: ignore[arg-type]


def test_nominal_poles_damping_and_margins_as_documented() -> None:
    p = closed_loop_poles(lateral_example(), pade_order=12)
    assert p.real.max() < -0.2                                  # slowest -0.211 +- 0.169j
    slow = p[(np.abs(p) < 15) & (np.abs(p.imag) > 1e-6)]
    zeta = -slow.real / np.abs(slow)
    assert zeta.min() > 0.7                                     # documented 0.73
    lm = loop_margins(lateral_example())
    assert lm.stable
    assert lm["rudder"].gain_margin > 3 and lm["aileron"].gain_margin > 3
    assert abs(lm["rudder"].phase_margin_deg) > 45 and abs(lm["aileron"].phase_margin_deg) > 45


def test_boundary_is_not_a_pair_of_straight_lines() -> None:
    """Measured by the poles alone: the R_aileron boundary over R_rudder ∈ [0.2, 4.5]."""
    rr = [0.2, 2.0, 4.5]
    crit = [_critical_aileron(r) for r in rr]
    variation = (max(crit) - min(crit)) / max(crit)
    assert variation >= 0.10, crit                             # measured 0.2 → 4.5: 37.6 → 41.7
    # and beyond the notch (a second pole pair) it falls far below
    assert _critical_aileron(5.5) < 0.7 * crit[0]


@pytest.fixture(scope="module")
def coupled_region() -> aeroftc.StabilityRegion:
    return aeroftc.stability_region(lateral_example(), k1=(0, 8), k2=(0, 50), n=31,
                                    channels=("rudder", "aileron"), methods=regions.METHODS)


def test_every_method_equals_the_exact_domain(coupled_region) -> None:
    reg = coupled_region
    assert set(reg.methods) == {"loop_at_a_time[rudder]", "loop_at_a_time[aileron]",
                                "return_difference", "characteristic_loci", "poles"}
    for name in reg.methods:
        assert reg.disagreement(name, cells=1.0) == 0, name
    # the exact mask itself against the poles at the far-from-boundary nodes (a sample)
    far = np.argwhere(~reg.near_boundary(1.0))
    rng = np.random.default_rng(17)
    for i, j in far[rng.choice(len(far), 40, replace=False)]:
        assert reg.stable[i, j] == (_abscissa(reg.k1[i], reg.k2[j], order=8) < 0)
    # the mask is curved: the top of the stable R_aileron range differs between the columns
    # R_rudder = 0.27 ... 5.6 by > 10 % (the notch beyond R_rudder ≈ 4.8)
    top = [reg.k2[np.nonzero(col)[0].max()] for col in reg.stable[1:22]]
    assert (max(top) - min(top)) / max(top) >= 0.10


@pytest.mark.parametrize(("channel", "other", "gains"),
                         [("rudder", "aileron", [1.0, 15.0, 30.0]),
                          ("aileron", "rudder", [0.5, 3.0, 5.5])])
def test_margin_curve_equals_closed_loop_poles(channel, other, gains) -> None:
    md = regions.margin_dependence(lateral_example(), channel, other, gains)
    assert md.other_gain.tolist() == gains and md.stable.all()
    idx = {"rudder": 0, "aileron": 1}
    for g_other, gm, w in zip(md.other_gain, md.gain_margin, md.gain_margin_frequency,
                              strict=True):
        assert math.isfinite(gm)
        for f, sign in ((1 - 1e-6, -1), (1 + 1e-6, 1)):
            k = [0.0, 0.0]
            k[idx[channel]], k[idx[other]] = gm * f, g_other
            p = closed_loop_poles(lateral_example(*k), pade_order=12)
            near = p[np.argmin(np.abs(p - 1j * w))]             # the pole crossing at j w
            assert abs(near - 1j * w) < 1e-4 * w
            assert np.sign(near.real) == sign, (channel, g_other, gm, f, near)
            assert (p.real.max() < 0) == (sign < 0)
    # the margins depend on the other gain (paper 2's conclusion), by > 10 %
    assert (md.gain_margin.max() - md.gain_margin.min()) / md.gain_margin.max() > 0.10
    # the worst disagreement: classical one-loop margin above the simultaneous disk margin
    assert md.worst >= 0 and md.worst_disagreement_db > 0
    assert md.multiloop_alpha[md.worst] <= md.disk_alpha[md.worst] + 1e-9
    import json
    json.dumps(md.to_dict(), allow_nan=False)
    assert "MarginDependence" in repr(md)


def test_margin_dependence_errors() -> None:
    loop = lateral_example()
    with pytest.raises(LoopError, match="different"):
        regions.margin_dependence(loop, "rudder", "rudder", [1.0])
    with pytest.raises(LoopError, match="channels"):
        regions.margin_dependence(loop, "elevator", "rudder", [1.0])
    with pytest.raises(LoopError, match="positive"):
        regions.margin_dependence(loop, "rudder", "aileron", [0.0, 1.0])
    with pytest.raises(LoopError, match="Loop"):
        regions.margin_dependence(np.eye(2), 0, 1, [1.0])
    with pytest.raises(LoopError, match="n is"):
        regions.margin_dependence(loop, 0, 1, n=1)


def test_state_cut_zero_loci_draw_no_boundary() -> None:
    loop = lateral_example()
    r = regions.state_cut_reading(loop)
    assert r.extra_zeros == 2                                   # p - m = 4 - 2
    assert r.extra_max < 1e-13 and r.rank_ratio.max() < 1e-13   # rank P K <= 2 numerically
    # what a naive reading draws: "gain margins" 1/|lambda| of round-off, astronomically large
    assert r.naive_gains.size > 0 and r.naive_gains.min() > 1e10
    # why it is no boundary: det(I + k P K) = det(I + k K P) (the zero loci give factor 1) ...
    assert r.det_error < 1e-10
    # ... and the closed loop really is stable at a common gain far beyond the true boundary
    # being crossed by the non-zero loci only: the true common gain factor from the poles
    k = r.true_gain
    assert closed_loop_poles(lateral_example(0.999 * k, 0.999 * k)).real.max() < 0
    assert closed_loop_poles(lateral_example(1.001 * k, 1.001 * k)).real.max() > 0


def test_packaged_loop_file_is_the_coupled_example() -> None:
    from pathlib import Path

    path = Path(aeroftc.__file__).parent / "data" / "lateral_loop_coupled.toml"
    back = aeroftc.load_loop(path)
    w = np.logspace(-3, 3, 40)
    np.testing.assert_allclose(back.frequency_response_array(w),
                               lateral_example().frequency_response_array(w), rtol=1e-14)
    assert back.controller.n_states == 4 and back.channel_names == ("rudder", "aileron")


def test_margin_boundary_points_zero_the_return_difference() -> None:
    """Each (gain margin, other gain) point is on the D-decomposition boundary:
    det(I + L(jω)) = 0 at the gain-margin frequency (exact delays, no Padé)."""
    loop = lateral_example()
    md = regions.margin_dependence(loop, "aileron", "rudder", [0.5, 5.5])
    pts = md.boundary()
    assert pts.shape == (2, 2)
    for (ka, kr), w in zip(pts, md.gain_margin_frequency, strict=True):
        L = lateral_example(kr, ka).frequency_response_array([w])[:, :, 0]
        assert abs(np.linalg.det(np.eye(2) + L)) < 1e-9 * max(1.0, np.abs(L).max() ** 2)


def test_state_cut_reading_other_loops() -> None:
    diag = regions.state_cut_reading(lateral_example(coupled=False))
    assert diag.extra_zeros == 2 and diag.extra_max == 0.0     # K reads 2 outputs: exact zeros
    assert diag.naive_gains.size == 0 and diag.det_error < 1e-10
    import control

    siso = regions.state_cut_reading(aeroftc.Loop(control.tf([2.0], [1.0, 1.0]), 1.0))
    assert siso.extra_zeros == 0 and siso.naive_gains.size == 0
    import json
    json.dumps(siso.to_dict(), allow_nan=False)
    assert "StateCutReading" in repr(siso)


def test_plot_margin_dependence() -> None:
    from aeroftc.plots import plot_margin_dependence

    loop = lateral_example()
    a = regions.margin_dependence(loop, "rudder", "aileron", [1.0, 10.0])
    fig = plot_margin_dependence(a)
    assert len(fig.axes) == 2
    with pytest.raises(ValueError, match="at least one"):
        plot_margin_dependence()
