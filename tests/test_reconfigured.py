"""The reconfigured aircraft in closed loop (control law through B_f H).

Independent checks: the plant against python-control built from the printed
A, B; the healthy loop against aeroftc.lateral_example() (built separately from
the same data — the airliner's lateral and longitudinal blocks decouple for
these channels, so the lateral part of our loop *is* that loop); and the theory:
a law with B_f H = B (error 0) gives exactly the healthy closed loop.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

import aeroftc
from aeroftc.closed_loop import airliner_controller, reconfigured_cases, reconfigured_loop
from aeroftc.errors import LoopError, ReconfigurationError
from aeroftc.margins import disk_margins
from aeroftc.stability import closed_loop_poles

AC = aeroftc.airliner()
LAW = airliner_controller(AC)


def _match(a: np.ndarray, b: np.ndarray, tol: float) -> None:
    assert a.size == b.size
    for p in a:
        assert np.min(np.abs(b - p)) <= tol * max(1.0, abs(p)), p


def test_plant_matches_python_control() -> None:
    # P(s) = C_y (sI - A)^-1 B_f diag(1/(T s + 1)) H G, T = 0.05 s, failed stabilizer, H = selected
    rec = aeroftc.reconfigure(AC, "stabilizer")
    H = rec.selected.H
    loop = reconfigured_loop(AC, LAW, H, failed="stabilizer")
    rows = [list(AC.outputs).index(o) for o in LAW.measure]
    air = control.ss(AC.A, AC.B * rec.failure.effectiveness, AC.C[rows], 0)
    act = control.ss(-20 * np.eye(8), 20 * np.eye(8), np.eye(8), 0)
    ref = air * act * control.ss([], [], [], H @ LAW.mixer)
    w = np.logspace(-2, 2, 40)
    ours = aeroftc.frequency_response_array(loop.plant, w)
    theirs = ref.frequency_response(w).complex
    # the exact product by a dense solve per frequency; entries reach |P| = 733, so the
    # tolerances are relative to that scale.  python-control with slycot (TB05AD) is 4.9e-11
    # from the dense solve here, ours 2.9e-12 (measured; atol=1e-12 failed once slycot came in)
    A, B, C, D = (np.asarray(m) for m in (ref.A, ref.B, ref.C, ref.D))
    dense = np.stack([C @ np.linalg.solve(1j * x * np.eye(A.shape[0]) - A, B) + D for x in w],
                     axis=2)
    scale = np.abs(dense).max()
    np.testing.assert_allclose(ours, dense, rtol=1e-9, atol=1e-13 * scale)
    np.testing.assert_allclose(theirs, dense, rtol=1e-9, atol=1e-12 * scale)


def test_healthy_loop_contains_paper2_lateral_example() -> None:
    loop = reconfigured_loop(AC, LAW)
    lat = aeroftc.lateral_example()
    pl = closed_loop_poles(lat)
    pf = closed_loop_poles(loop)
    for p in pl:                           # every lateral closed-loop pole is one of ours
        assert np.min(np.abs(pf - p)) <= 1e-7 * max(1.0, abs(p))
    ours = disk_margins(loop)
    ref = disk_margins(lat)
    for name in ("rudder", "aileron"):
        a = next(d for d in ours.loop_at_a_time if d.channels == (name,))
        b = next(d for d in ref.loop_at_a_time if d.channels == (name,))
        assert a.alpha == pytest.approx(b.alpha, rel=1e-6)


@pytest.mark.parametrize("failed", ["aileron_left", "stabilizer"])
def test_zero_error_law_restores_the_healthy_closed_loop(failed) -> None:
    rec = aeroftc.reconfigure(AC, failed)
    pinv = rec.pseudo_inverse
    assert pinv.eps < 1e-12
    healthy = closed_loop_poles(reconfigured_loop(AC, LAW))
    recon = closed_loop_poles(reconfigured_loop(AC, LAW, pinv.H, failed=failed))
    _match(healthy, recon, 1e-6)


def test_study_cases_and_verdicts() -> None:
    st = reconfigured_cases(AC, "rudder", margins=True)
    labels = [c.label for c in st.cases]
    assert labels == ["healthy", "failed, no reconfiguration", "pseudo-inverse", "selected"]
    healthy = st.case("healthy")
    assert healthy.stable and healthy.disk.stable
    # no yaw authority left: the sideslip integrator is cut off from the plant (pole at 0)
    broken = st.case("failed, no reconfiguration")
    assert not broken.stable and broken.disk.multiloop.alpha == 0.0
    assert abs(broken.spectral_abscissa) < 1e-6
    assert st.case("pseudo-inverse").stable            # B_f H = B: the healthy loop again
    assert st.case("pseudo-inverse").disk.multiloop.alpha == pytest.approx(
        healthy.disk.multiloop.alpha, rel=1e-6)
    d = st.to_dict()
    assert d["selected_xi"] == 4 and len(d["cases"]) == 4


def test_study_with_xis_and_loop_margins() -> None:
    st = reconfigured_cases(AC, "aileron_left", xis=[5], margins=False, loop_margins=True)
    c = st.case("xi=5")
    assert c.xi == 5 and c.disk is None
    assert {m.name for m in c.loop_margins.channels} == {"rudder", "aileron", "elevator"}
    assert "gain_margin_rudder" in c.row()


def test_coverage_with_a_controller_agrees_with_reconfigured_loop() -> None:
    cov = aeroftc.coverage(AC, 1, eps_max_rel=0.25, controller=LAW)
    i = cov.index("aileron_left")
    e = cov.entry(i)
    loop = reconfigured_loop(AC, LAW, cov.H[i], failed="aileron_left")
    assert e.stable is True
    assert e.disk_margin == pytest.approx(disk_margins(loop).multiloop.alpha, rel=1e-12)
    assert e.stable == bool(np.all(aeroftc.closed_loop_poles(loop).real < 0))
    assert cov.entry(cov.index("rudder")).stable is None          # not compensable
    # the hook gives the same table: controller=c is closed_loop=closed_loop_check(c)
    seen: list[tuple[int, int]] = []
    hook = aeroftc.coverage(AC, 1, eps_max_rel=0.25, closed_loop=aeroftc.closed_loop_check(LAW),
                            progress=lambda d, t: seen.append((d, t)))
    assert list(hook.stable) == list(cov.stable)
    np.testing.assert_array_equal(hook.disk_margin, cov.disk_margin)
    n_comp = int(np.sum(cov.selected_xi >= 0))
    assert seen == [(8, 8)] + [(k, n_comp) for k in range(1, n_comp + 1)]   # sets, then loops


def test_bad_input() -> None:
    with pytest.raises(LoopError, match="Controller"):
        reconfigured_loop(AC, np.eye(3))
    with pytest.raises(ReconfigurationError, match="H"):
        reconfigured_loop(AC, LAW, np.eye(3))
    with pytest.raises(ReconfigurationError, match="closed_loop must be a callable"):
        aeroftc.coverage(AC, 1, closed_loop="pid")  # type: ignore[arg-type]
    with pytest.raises(ReconfigurationError, match="Aircraft"):
        aeroftc.coverage(AC.B, 1, closed_loop=aeroftc.closed_loop_check(LAW))
    with pytest.raises(ReconfigurationError, match="with controller="):
        aeroftc.coverage(AC.B, 1, controller=LAW)
    with pytest.raises(ReconfigurationError, match="not both"):
        aeroftc.coverage(AC, 1, controller=LAW, closed_loop=aeroftc.closed_loop_check(LAW))
    with pytest.raises(TypeError, match="controller must be an aeroftc.Controller"):
        aeroftc.coverage(AC, 1, controller=np.eye(3))  # type: ignore[arg-type]
    with pytest.raises(LoopError, match="Controller"):
        aeroftc.closed_loop_check("pid")  # type: ignore[arg-type]


def test_low_power_limit_selects_an_unstable_law() -> None:
    # Both elevators failed: with mu_max = 0.3 paper 1's rule picks xi = 4, which gives
    # up the pitch authority the damper needs — the phugoid (0.013 +- 0.199j) is back.
    st = reconfigured_cases(AC, "elevator_left,elevator_right", mu_max=0.3, margins=False)
    sel = st.case("selected")
    assert sel.xi == 4 and not sel.stable
    assert sel.spectral_abscissa == pytest.approx(0.0130, abs=2e-4)
    assert st.case("pseudo-inverse").stable


def test_reconfigured_plot() -> None:
    from aeroftc.plots import plot_reconfigured

    st = reconfigured_cases(AC, "aileron_left")
    assert plot_reconfigured(st).axes


def test_stability_domain_on_request() -> None:
    # paper 2's gain-plane domain for each case; the nominal point (1, 1) of a stable case
    # must lie in its stable domain, and the healthy and the zero-error cases must coincide.
    reg = {"channels": ("rudder", "aileron"), "k1": (0.0, 3.0), "k2": (0.0, 3.0), "n": 21,
           "methods": ()}
    st = reconfigured_cases(AC, "aileron_left", margins=False, region=reg)
    h, p = st.case("healthy").region, st.case("pseudo-inverse").region
    assert h.is_stable(1.0, 1.0) and p.is_stable(1.0, 1.0)
    np.testing.assert_array_equal(h.stable, p.stable)


def test_pitch_damper_on_the_stabilizer_shows_what_xi_does() -> None:
    # With the pitch damper on the stabilizer channel, the stabilizer failure cuts the damper:
    # the printed model's phugoid (0.013 ± 0.199j) returns unless H moves the channel elsewhere.
    ac = aeroftc.airliner()
    law = aeroftc.airliner_controller(ac, pitch_surface="stabilizer")
    el = ac.B[3, 0] + ac.B[3, 1]
    assert law.mixer[2, 2] == pytest.approx(el / ac.B[3, 2])
    study = aeroftc.reconfigured_cases(ac, "stabilizer", law, xis=[4], margins=False)
    healthy = study.case("healthy")
    failed = study.case("failed, no reconfiguration")
    pinv = study.case("pseudo-inverse")
    assert healthy.stable and pinv.stable and study.case("selected").stable
    assert not failed.stable and not study.case("xi=4").stable
    phugoid = np.linalg.eigvals(ac.A[:4, :4])
    assert failed.spectral_abscissa == pytest.approx(phugoid.real.max(), rel=1e-6)
    # ε = 0: B_f H = B, so the pseudo-inverse loop has the healthy loop's slowest mode
    assert pinv.spectral_abscissa == pytest.approx(healthy.spectral_abscissa, rel=1e-6)
    with pytest.raises(aeroftc.LoopError, match="pitch_surface"):
        aeroftc.airliner_controller(ac, pitch_surface="canard")
