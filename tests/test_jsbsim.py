"""JSBSim models: linearisation against JSBSim's own FGLinearization, signs, modes,
linear-vs-nonlinear doublets, errors, TOML round trip.

References used here are independent of aeroftc's code: JSBSim's ``FGLinearization``
(its own central differences of the same equations of motion) on the same generated
aircraft and, for the augmented 737, on the *unmodified* aircraft as JSBSim ships it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import aeroftc
from aeroftc import ModelError, SimulationError
from aeroftc import jsbsim_model as jm

jsbsim = pytest.importorskip("jsbsim")

COND = {"altitude_ft": 30000, "mach": 0.78}
IDX = [0, 1, 2, 3, 4, 5, 6, 8]        # FGLinearization: Vt Alpha Theta Q Beta Phi P (Psi) R


@pytest.fixture(scope="module")
def b737() -> aeroftc.Aircraft:
    return aeroftc.from_jsbsim("737", **COND)


@pytest.fixture(scope="module")
def b737_aug() -> aeroftc.Aircraft:
    return aeroftc.from_jsbsim("737", **COND, augmented=True)


def _fglin(fdm):
    with jm._quiet():
        lin = jsbsim.FGLinearization(fdm)
    A = np.array(lin.system_matrix)[np.ix_(IDX, IDX)]
    B = np.array(lin.input_matrix)[IDX]
    assert tuple(lin.u_names) == ("ThtlCmd", "DaCmd", "DeCmd", "DrCmd")
    return A, B


def _to_aeroftc(A):
    T = jm.UNITS
    return (T[:, None] * A) / T[None, :]


def _colrel(X, Y):
    """max |X - Y| per column over the column's scale (max |Y|), the worst column."""
    scale = np.maximum(np.abs(Y).max(axis=0), 1e-12)
    return float((np.abs(X - Y) / scale).max())


@pytest.mark.parametrize("augmented", [False, True])
def test_A_and_common_B_columns_equal_fglinearization(augmented):
    """A within 1 % of each column's scale (measured 0.35 % for the 737, 0.46 % for the
    MD-11: FGLinearization's own step is different); the elevator, aileron, rudder and
    throttle columns to 1e-6 (both perturb the same FCS inputs)."""
    cond = jm._condition("737", 30000, 0.78, None, 0.0, None, None, augmented, None)
    ses = jm._open(cond)
    A, B = jm._linearise(ses)
    AL, BL = _fglin(jm._open(cond).fdm)
    assert _colrel(A, AL) < 0.01
    names = [e.name for e in ses.effectors]
    f = ses.fdm
    for k, cmd, eff in ((1, "fcs/aileron-cmd-norm", "aileron"),
                        (2, "fcs/elevator-cmd-norm", "elevator"),
                        (3, "fcs/rudder-cmd-norm", "rudder")):
        j = names.index(eff)
        e = ses.effectors[j]
        ses.restore()
        p0 = f[e.prop]
        f[cmd] = 0.01
        f.run_ic()
        slope = (f[e.prop] - p0) / 0.01       # surface rad per unit command (the FCS range)
        f[cmd] = 0.0
        ses.restore()
        np.testing.assert_allclose(B[:, j] * slope, BL[:, k], rtol=0,
                                   atol=1e-6 * np.abs(BL[:, k]).max())
    thr = [j for j, e in enumerate(ses.effectors) if e.engine is not None]
    np.testing.assert_allclose(B[:, thr].sum(axis=1), BL[:, 0], rtol=0,
                               atol=1e-6 * np.abs(BL[:, 0]).max())


def test_augmented_eigenvalues_equal_the_stock_737():
    """The augmented model (the file's own FCS) against FGLinearization of the aircraft as
    JSBSim ships it (no aeroftc copy): eigenvalues to 1e-3 rad/s."""
    with jm._quiet():
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.load_model("737")
        fdm["ic/h-sl-ft"], fdm["ic/mach"], fdm["ic/gamma-deg"] = 30000, 0.78, 0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm.do_trim(1)
    AL, _ = _fglin(fdm)
    ours = np.sort_complex(np.linalg.eigvals(aeroftc.from_jsbsim("737", **COND,
                                                                  augmented=True).A))
    ref = np.sort_complex(np.linalg.eigvals(AL))
    np.testing.assert_allclose(ours, ref, atol=1e-3)


@pytest.mark.parametrize("aircraft, alt, mach", [("737", 30000, 0.78), ("MD11", 30000, 0.8)])
def test_step_halving_changes_nothing_that_matters(aircraft, alt, mach):
    """The step of STEPS against half of it: A agrees to 1e-4 of each column's scale
    (measured 3.4e-5 for the 737, 2.2e-5 for the MD-11) and B to 1e-8 (measured 3e-11;
    spoiler and speedbrake, trimmed at their stop, by a second-order one-sided difference)."""
    cond = jm._condition(aircraft, alt, mach, None, 0.0, None, None, False, None)
    ses = jm._open(cond)
    A1, B1 = jm._linearise(ses)
    A2, B2 = jm._linearise(ses, 0.5)
    assert _colrel(A2, A1) < 1e-4
    assert _colrel(B2, B1) < 1e-8


def test_record_states_units_limits_and_source(b737):
    assert b737.states == jm.STATES
    assert b737.surfaces == ("elevator", "aileron", "rudder", "spoiler", "speedbrake",
                             "throttle_0", "throttle_1")
    # the throttle limits are the travel left around JSBSim's own trim of the stock 737
    with jm._quiet():
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.load_model("737")
        fdm["ic/h-sl-ft"], fdm["ic/mach"] = 30000, 0.78
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm.do_trim(1)
    thr = 100 * fdm["fcs/throttle-cmd-norm[0]"]
    lo, hi = b737.limits_of("throttle_0")
    assert lo == pytest.approx(-thr) and hi == pytest.approx(100 - thr)
    # elevator: the file's +-0.3 rad around the trimmed position
    de = math.degrees(fdm["fcs/elevator-pos-rad"])
    lo, hi = b737.limits_of("elevator")
    assert lo == pytest.approx(-math.degrees(0.3) - de)
    assert hi == pytest.approx(math.degrees(0.3) - de)
    assert b737.rate_limits_deg_s[b737.surface_index("speedbrake")] == pytest.approx(100 / 0.6)
    cond = aeroftc.jsbsim_condition(b737)
    assert (cond.aircraft, cond.altitude_ft, cond.mach, cond.augmented) == ("737", 30000.0,
                                                                            0.78, False)
    assert f"JSBSim {jsbsim.__version__}" in b737.source
    assert jm.effector_units(b737) == {"elevator": "deg", "aileron": "deg", "rudder": "deg",
                                       "spoiler": "%", "speedbrake": "%", "throttle_0": "%",
                                       "throttle_1": "%"}
    assert jm.effector_units(aeroftc.airliner()) == {}
    # engine spool time constant: measured, positive and short for this turbofan
    tau = b737.time_constants_s[b737.surface_index("throttle_0")]
    assert 0.0 < tau < 5.0


def test_signs(b737):
    """Left and right engines yaw opposite ways, equally; trailing-edge-down elevator
    (JSBSim's positive) pitches nose down; positive rudder (trailing edge left) yaws left."""
    q, p, r = (b737.state_index(s) for s in ("q", "p", "r"))
    B = b737.B
    t0, t1 = b737.surface_index("throttle_0"), b737.surface_index("throttle_1")
    assert B[r, t0] * B[r, t1] < 0
    assert B[r, t0] == pytest.approx(-B[r, t1], rel=1e-6)
    assert B[q, b737.surface_index("elevator")] < 0
    assert B[r, b737.surface_index("rudder")] < 0
    assert B[p, b737.surface_index("aileron")] > 0
    # engine 0 is the left one (negative y in the file): more thrust on it yaws right
    assert B[r, t0] > 0


def test_bare_removes_only_the_yaw_damper(b737, b737_aug):
    """The 737's damper acts on r through the rudder: only the column of r in A differs,
    by (rudder column of B) x (the damper gain, 1 per rad/s x the rudder range 0.35 rad)."""
    dA = b737_aug.A - b737.A
    r = b737.state_index("r")
    assert np.abs(np.delete(dA, r, axis=1)).max() < 1e-9
    expected = b737.B[:, b737.surface_index("rudder")] * 0.35      # deg rudder per deg/s r
    np.testing.assert_allclose(dA[:, r], expected, atol=1e-6)
    np.testing.assert_allclose(b737_aug.B, b737.B, atol=1e-12)


def test_effector_subset(b737):
    sub = aeroftc.from_jsbsim("737", **COND, effectors=["rudder", "throttle_1"])
    assert sub.surfaces == ("rudder", "throttle_1")
    np.testing.assert_allclose(sub.B, b737.B[:, [2, 6]])


def test_mode_table_from_eigenvectors(b737, b737_aug):
    t = aeroftc.flight_modes(b737_aug)
    assert [m.name for m in t.modes] == list(aeroftc.modes.MODE_NAMES)
    # the reference eigenvalues of the stock 737 (FGLinearization, FL300 M0.78)
    assert t["short period"].eigenvalue == pytest.approx(complex(-0.696, 1.627), abs=2e-3)
    assert t["Dutch roll"].eigenvalue == pytest.approx(complex(-0.730, 1.990), abs=2e-3)
    assert t["phugoid"].eigenvalue == pytest.approx(complex(-0.004, 0.052), abs=1e-3)
    assert t["roll subsidence"].eigenvalue.real == pytest.approx(-1.207, abs=2e-3)
    assert t["spiral"].eigenvalue.real == pytest.approx(-0.060, abs=2e-3)
    # here the short period is *slower* than the Dutch roll: the names come from the
    # eigenvectors; reordering the states changes nothing
    assert t["short period"].frequency_rad_s < t["Dutch roll"].frequency_rad_s
    perm = [7, 3, 0, 5, 1, 6, 2, 4]
    shuffled = aeroftc.Aircraft(A=b737_aug.A[np.ix_(perm, perm)], B=b737_aug.B[perm],
                                states=[b737_aug.states[k] for k in perm],
                                surfaces=b737_aug.surfaces, source=b737_aug.source)
    t2 = aeroftc.flight_modes(shuffled)
    for m in t.modes:
        assert t2[m.name].eigenvalue == pytest.approx(m.eigenvalue, abs=1e-9)
    d = t["Dutch roll"]
    assert d.damping == pytest.approx(-d.eigenvalue.real / abs(d.eigenvalue))
    assert t["spiral"].time_constant_s == pytest.approx(-1 / t["spiral"].eigenvalue.real)
    # the bare airframe's Dutch roll is the lightly damped one
    assert aeroftc.flight_modes(b737)["Dutch roll"].damping < 0.5 * d.damping
    assert t.to_dict()["modes"][0]["name"] == "short period"
    with pytest.raises(ModelError, match="V, alpha"):
        aeroftc.flight_modes(aeroftc.airliner())


# small doublets: the nonlinear JSBSim flight against the linear model over 10 s
DOUBLETS = [
    ("elevator:doublet:0.5:1@1", ("alpha", "theta", "q")),
    ("aileron:doublet:1:1@1", ("phi", "p")),
    ("rudder:doublet:1:1@1", ("beta", "r", "p", "phi")),
    ("throttle_0:doublet:2:2@1,throttle_1:doublet:-2:2@1", ("beta", "r", "phi", "p")),
]

#: max |x_nonlinear − x_linear| / max |x_linear| over 10 s for the excited states.
#: Measured on the 737 at FL300 M0.78: 1.9 % to 5.4 %.
DOUBLET_TOL = 0.10


@pytest.mark.parametrize("cmd, states", DOUBLETS, ids=["elevator", "aileron", "rudder",
                                                       "differential thrust"])
def test_small_doublets_linear_matches_nonlinear(b737, cmd, states):
    lin = aeroftc.simulate(b737, cmd, t_final=10.0)
    nl = aeroftc.simulate(b737, cmd, t_final=10.0, engine="jsbsim")
    assert nl.label.endswith("(JSBSim)")
    assert nl.states.shape == lin.states.shape
    dev = nl.deviation_from(lin, states)
    assert max(dev.values()) < DOUBLET_TOL, dev


OTHER_DOUBLETS = [
    ("MD11", {"altitude_ft": 30000, "mach": 0.8}, "elevator:doublet:0.5:1@1", ("alpha", "q")),
    ("MD11", {"altitude_ft": 30000, "mach": 0.8}, "aileron:doublet:1:1@1", ("phi", "p")),
    ("MD11", {"altitude_ft": 30000, "mach": 0.8}, "rudder:doublet:1:1@1", ("beta", "r")),
    ("MD11", {"altitude_ft": 30000, "mach": 0.8},
     "throttle_0:doublet:2:2@1,throttle_2:doublet:-2:2@1", ("beta", "r")),
    ("f15", {"altitude_ft": 20000, "mach": 0.8}, "elevator:doublet:0.5:1@1", ("alpha", "q")),
    ("f15", {"altitude_ft": 20000, "mach": 0.8}, "aileron:doublet:1:1@1", ("phi", "p")),
    ("f15", {"altitude_ft": 20000, "mach": 0.8}, "rudder:doublet:0.1:1@1", ("beta", "r")),
    ("f15", {"altitude_ft": 20000, "mach": 0.8},
     "throttle_0:doublet:2:2@1,throttle_1:doublet:-2:2@1", ("beta", "r")),
]


@pytest.mark.parametrize("aircraft, cond, cmd, states", OTHER_DOUBLETS,
                         ids=[f"{a}-{c.split(':')[0]}" for a, _, c, _ in OTHER_DOUBLETS])
def test_small_doublets_md11_and_f15(aircraft, cond, cmd, states):
    """The other two shipped examples, same tolerance (measured: MD-11 0.8-2.2 %, F-15
    0.7-6.4 %; the F-15's rudder doublet at 0.1 deg, see the next test)."""
    ac = _model(aircraft, **cond)
    lin = aeroftc.simulate(ac, cmd, t_final=10.0)
    nl = aeroftc.simulate(ac, cmd, t_final=10.0, engine="jsbsim")
    assert max(nl.deviation_from(lin, states).values()) < DOUBLET_TOL


def test_f15_rudder_difference_is_nonlinearity_not_linearisation():
    """The F-15's linear-vs-JSBSim difference under rudder grows with the amplitude
    (measured 4.8 % at 0.1 deg, 14 % at 1 deg, 26 % at 2 deg): the model's aerodynamics is
    nonlinear in sideslip; a linearisation error would not scale."""
    ac = _model("f15", altitude_ft=20000, mach=0.8)
    dev = []
    for a in (0.1, 2.0):
        cmd = f"rudder:doublet:{a}:1@1"
        lin = aeroftc.simulate(ac, cmd, t_final=10.0)
        nl = aeroftc.simulate(ac, cmd, t_final=10.0, engine="jsbsim")
        dev.append(nl.deviation_from(lin, ("r",))["r"])
    assert dev[0] < DOUBLET_TOL < dev[1]


_MODELS: dict = {}


def _model(aircraft, **cond):
    key = (aircraft, tuple(sorted(cond.items())))
    if key not in _MODELS:
        _MODELS[key] = aeroftc.from_jsbsim(aircraft, **cond)
    return _MODELS[key]


def test_flaps_are_held_through_trim_and_flight():
    """Clean, the 737 cannot hold 180 KCAS at 5000 ft; with flaps at 0.5 JSBSim trims it, and
    the flaps stay there in the nonlinear flight (a trimmed aircraft stays trimmed)."""
    with pytest.raises(ModelError, match="cannot trim 737, 5000 ft, 180 KCAS"):
        aeroftc.from_jsbsim("737", altitude_ft=5000, kcas=180)
    ac = aeroftc.from_jsbsim("737", altitude_ft=5000, kcas=180, flaps=0.5)
    assert aeroftc.jsbsim_condition(ac).flaps == 0.5
    res = aeroftc.simulate(ac, None, t_final=3.0, engine="jsbsim")
    assert np.abs(res.states).max() < 0.05


def test_nonlinear_initial_state(b737):
    """x0: both simulation engines start from trim + x0 (a pitch-rate kick) and agree."""
    x0 = {"q": 1.0}
    lin = aeroftc.simulate(b737, None, t_final=3.0, x0=x0)
    nl = aeroftc.simulate(b737, None, t_final=3.0, x0=x0, engine="jsbsim")
    assert nl.state("q")[0] == pytest.approx(1.0, abs=1e-9)
    assert max(nl.deviation_from(lin, ("alpha", "q")).values()) < DOUBLET_TOL


def test_nonlinear_reconfigured_rudder_failure(b737):
    """The rudder failed, the law of paper 1 through aileron and throttles: the nonlinear
    flight follows the linear one (same H, same limits)."""
    cmd = "rudder:doublet:2:2@1"
    lin = aeroftc.simulate(b737, cmd, failed="rudder", H="selected", t_final=10.0)
    nl = aeroftc.simulate(b737, cmd, failed="rudder", H="selected", t_final=10.0,
                          engine="jsbsim")
    np.testing.assert_allclose(nl.demand_deg, lin.demand_deg, atol=1e-9)
    assert max(nl.deviation_from(lin, ("p", "phi")).values()) < DOUBLET_TOL
    # the failed rudder never moved in JSBSim (stuck at trim)
    assert np.all(nl.deflection("rudder") == lin.deflection("rudder"))


def test_failure_modes_stuck_and_lost(b737):
    stuck = aeroftc.simulate_nonlinear(b737, None, failed="elevator", t_final=2.0)
    assert np.abs(stuck.states).max() < 1e-2          # a trimmed aircraft stays trimmed
    lost = aeroftc.simulate_nonlinear(b737, None, failed="elevator", t_final=2.0,
                                      failure_mode="lost")
    # the elevator was trimmed trailing-edge up (negative): floating to 0 pitches nose down
    assert lost.state("q")[-1] < -0.1
    with pytest.raises(SimulationError, match="failure_mode"):
        aeroftc.simulate_nonlinear(b737, None, t_final=1.0, failure_mode="jammed")


def test_toml_round_trip_keeps_the_matrices_and_flies(b737, tmp_path):
    p = aeroftc.save_model(b737, tmp_path / "737.toml")
    back = aeroftc.load_model(p)
    np.testing.assert_array_equal(back.A, b737.A)
    np.testing.assert_array_equal(back.B, b737.B)
    np.testing.assert_array_equal(back.lower_deg, b737.lower_deg)
    np.testing.assert_array_equal(back.time_constants_s, b737.time_constants_s)
    assert aeroftc.jsbsim_condition(back) == aeroftc.jsbsim_condition(b737)
    a = aeroftc.simulate(back, "elevator:step:0.2@0.5", t_final=1.0, engine="jsbsim")
    b = aeroftc.simulate(b737, "elevator:step:0.2@0.5", t_final=1.0, engine="jsbsim")
    np.testing.assert_allclose(a.states, b.states, atol=1e-12)


def test_jsbsim_output_does_not_reach_the_terminal(capfd):
    aeroftc.from_jsbsim("737", altitude_ft=20000, mach=0.6)
    with pytest.raises(ModelError):
        aeroftc.from_jsbsim("A320", **COND)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@pytest.mark.parametrize("kwargs, match", [
    ({"aircraft": "A320", **COND}, r"cannot trim A320, 30000 ft, M0\.780.*udot"),
    ({"aircraft": "737", "altitude_ft": 45000, "mach": 0.3}, "cannot trim 737"),
    ({"aircraft": "no-such-plane", **COND}, "unknown JSBSim aircraft 'no-such-plane'"),
    ({"aircraft": "737", "altitude_ft": 30000}, "exactly one of mach= and kcas="),
    ({"aircraft": "737", "altitude_ft": 30000, "mach": 0.7, "kcas": 250}, "exactly one"),
    ({"aircraft": "737", "altitude_ft": float("nan"), "mach": 0.7}, "altitude_ft"),
    ({"aircraft": "737", "altitude_ft": 30000, "mach": -0.5}, "mach"),
    ({"aircraft": "737", "altitude_ft": "high", "mach": 0.7}, "expected a number"),
    ({"aircraft": "737", **COND, "effectors": ["canard"]}, "unknown effector.*'canard'"),
    ({"aircraft": "../737", **COND}, "expected the name of a JSBSim aircraft"),
])
def test_clear_errors(kwargs, match):
    with pytest.raises(ModelError, match=match):
        aeroftc.from_jsbsim(**kwargs)


def test_kcas_and_fighter():
    ac = aeroftc.from_jsbsim("737", altitude_ft=10000, kcas=250)
    assert aeroftc.jsbsim_condition(ac).kcas == 250
    f15 = aeroftc.from_jsbsim("f15", altitude_ft=20000, mach=0.8)
    assert {"elevator", "aileron", "rudder", "throttle_0", "throttle_1"} <= set(f15.surfaces)
    assert f15.B[f15.state_index("q"), f15.surface_index("elevator")] < 0
    # the f15 file's kinematic elevator: 2 norm units in 0.6 s over its -26..15 deg range
    assert f15.rate_limits_deg_s[f15.surface_index("elevator")] == pytest.approx(
        2 / 0.6 * 41 / 2 * 0.01745 * 180 / math.pi, rel=1e-6)


def test_nonlinear_needs_a_jsbsim_model():
    with pytest.raises(SimulationError, match="not built from JSBSim"):
        aeroftc.simulate(aeroftc.airliner(), None, t_final=1.0, engine="jsbsim")
    with pytest.raises(SimulationError, match="unknown simulation engine 'warp'"):
        aeroftc.simulate(aeroftc.airliner(), None, t_final=1.0, engine="warp")


# the command line
def test_cli_model_summary_file_and_nonlinear_simulate(tmp_path):
    from typer.testing import CliRunner

    from aeroftc.cli import app

    runner = CliRunner()
    res = runner.invoke(app, ["model", "--jsbsim", "737", "--altitude", "30000", "--mach",
                              "0.78"])
    assert res.exit_code == 0, res.output
    for word in ("bare airframe", "short period", "Dutch roll", "spiral", "throttle_1",
                 "elevator"):
        assert word in res.output
    out = tmp_path / "737.toml"
    res = runner.invoke(app, ["model", "--jsbsim", "737", "--altitude", "30000", "--mach",
                              "0.78", "--augmented", "--out", str(out)])
    assert res.exit_code == 0, res.output
    back = aeroftc.load_model(out)
    ref = aeroftc.from_jsbsim("737", **COND, augmented=True)
    np.testing.assert_allclose(back.A, ref.A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.B, ref.B, rtol=0, atol=1e-12)
    assert aeroftc.jsbsim_condition(back).augmented
    # an existing file is kept
    res = runner.invoke(app, ["model", "--jsbsim", "737", "--altitude", "30000", "--mach",
                              "0.78", "--out", str(out)])
    assert res.exit_code == 2 and "exists" in res.stderr
    res = runner.invoke(app, ["simulate", "--model", str(out), "--nonlinear", "--json",
                              "-c", "aileron:doublet:1:1@1", "--t-final", "2"])
    assert res.exit_code == 0, res.output
    import json

    d = json.loads(res.stdout)
    assert d["label"].endswith("(JSBSim)") and d["peaks"]["p"] > 0.5
    # untrimmable: one line on stderr, exit 2
    res = runner.invoke(app, ["model", "--jsbsim", "A320", "--altitude", "30000", "--mach",
                              "0.78"])
    assert res.exit_code == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "cannot trim A320" in lines[0]


def test_trim_that_is_not_an_equilibrium_is_refused():
    """JSBSim trims the DHC-6 at 8000 ft M0.2, but its free flight rolls away (0.93 deg in 2 s:
    the propeller model is not at steady state after the trim): no linear model about it."""
    with pytest.raises(ModelError, match="not an equilibrium of the running model"):
        aeroftc.from_jsbsim("DHC6", altitude_ft=8000, mach=0.2)


def test_piston_throttle_is_left_out_not_zero():
    """The c172p's piston engine does not respond without time passing: its throttle column
    would be zero, so it is left out (and said so), and asking for it is an error."""
    ac = aeroftc.from_jsbsim("c172p", altitude_ft=5000, mach=0.15)
    assert ac.surfaces == ("elevator", "aileron", "rudder")
    assert "throttles left out (throttle_0)" in ac.source
    with pytest.raises(ModelError, match="throttle_0 does not respond"):
        aeroftc.from_jsbsim("c172p", altitude_ft=5000, mach=0.15,
                            effectors=["elevator", "throttle_0"])


def test_flightgear_properties_and_system_files():
    """fokker100 reads FlightGear properties (created at 0, listed in the source); the DHC-6
    keeps its controls in Systems/ files (found and rewritten in the copy)."""
    f100 = aeroftc.from_jsbsim("fokker100", altitude_ft=30000, mach=0.7)
    assert "/sim/model/pushback/position-norm" in f100.source
    assert {"elevator", "aileron", "rudder"} <= set(f100.surfaces)
    cond = jm._condition("DHC6", 8000, 0.2, None, 0.0, None, None, False, None)
    ses = jm._open(cond)
    assert [e.name for e in ses.effectors][:3] == ["elevator", "aileron", "rudder"]


@pytest.fixture(scope="module")
def f16_aug():
    return aeroftc.from_jsbsim("f16", altitude_ft=10000, mach=0.5, augmented=True)


def test_f16_schedule_is_not_a_surface_and_limits_are_the_files(f16_aug):
    """The f16's leading-edge flap is a switch between constant positions (scheduled on alpha,
    gear and Mach): not an effector. The travel is the file's: horizontal tail ±0.436 rad
    about the trim deflection, flaperon ±0.375 rad, rudder ±0.524 rad (±25°, ±21.5°, ±30°)."""
    ac = f16_aug
    assert ac.surfaces == ("elevator", "aileron", "rudder", "throttle_0")
    deg = 180.0 / np.pi
    trim_el = float(ac.source.split("elevator ")[1].split(" deg")[0])   # printed to 0.01°
    assert ac.upper_deg[0] - ac.lower_deg[0] == pytest.approx(2 * 0.436 * deg, rel=1e-9)
    assert (ac.upper_deg[0] + ac.lower_deg[0]) / 2 == pytest.approx(-trim_el, abs=0.006)
    np.testing.assert_allclose(ac.lower_deg[1:3], [-0.375 * deg, -0.524 * deg], rtol=1e-6)
    np.testing.assert_allclose(ac.upper_deg[1:3], [0.375 * deg, 0.524 * deg], rtol=1e-6)


@pytest.mark.parametrize("cmd, states", [("elevator:doublet:0.5:1@1", ("alpha", "q")),
                                         ("aileron:doublet:1:1@1", ("phi", "p"))],
                         ids=["elevator", "aileron"])
def test_f16_small_doublets_linear_matches_nonlinear(f16_aug, cmd, states):
    """Measured 2.3–5.5 %; the rudder's 10.3 % (yaw PID integrator outside the 8 states) is in
    docs/jsbsim.md."""
    lin = aeroftc.simulate(f16_aug, cmd, t_final=10.0)
    nl = aeroftc.simulate(f16_aug, cmd, t_final=10.0, engine="jsbsim")
    assert max(nl.deviation_from(lin, states).values()) < DOUBLET_TOL


def test_surfaces_written_only_by_missing_system_files_are_an_error_not_a_smaller_model():
    """JSBSim's F4N names FCS-pitch, FCS-roll, … system files it does not ship (FlightGear
    supplies them): nothing writes its elevator, aileron or rudder. The model would have had
    only throttles; it is refused, naming the surfaces and the missing files."""
    with pytest.raises(ModelError, match=r"elevator-pos-rad.*FCS-pitch"):
        aeroftc.from_jsbsim("F4N", altitude_ft=20000, mach=0.7)


def test_an_effector_of_unknown_range_says_how_to_leave_it_out():
    """The L410's automatic bank control (a pure_gain of a FlightGear property) has no range:
    the error names it and the way round (effectors=...)."""
    with pytest.raises(ModelError, match=r"abc_position.*pass effectors="):
        aeroftc.from_jsbsim("L410", altitude_ft=8000, kcas=150)


def test_a_lag_filter_after_a_clipped_summer_has_the_summers_range(tmp_path):
    """The X-15's elevator is a unity-gain lag filter (c1 = 600) of a summer clipped to
    −0.26…0.61 rad: the effector's travel is that range (JSBSim cannot trim the X-15 in
    level flight or a glide here, so only the build is checked)."""
    from pathlib import Path

    import jsbsim

    from aeroftc.jsbsim_model import _build_folder, _condition

    cond = _condition("X15", 30000, 0.8, None, 0.0, None, None, False, None)
    _, effs, _ = _build_folder(cond, Path(jsbsim.get_default_root_dir()) / "aircraft", tmp_path)
    el = next(e for e in effs if e.name == "elevator")
    assert (el.lo, el.hi) == (-0.26, 0.61)


@pytest.mark.parametrize("aircraft, cond", [("J3Cub", {"altitude_ft": 2000, "kcas": 60}),
                                            ("T37", {"altitude_ft": 5000, "kcas": 150})])
def test_overdamped_short_period_does_not_rename_the_phugoid(aircraft, cond):
    """J3Cub at 60 KCAS and T-37 at 150 KCAS: the short period is two real roots (alpha and
    pitch rate, constant speed), so the only oscillatory longitudinal mode is the phugoid
    (period 18 s and 52 s, a speed motion). It used to be called the short period."""
    ac = aeroftc.from_jsbsim(aircraft, **cond)
    t = aeroftc.flight_modes(ac)
    names = [m.name for m in t.modes]
    assert "short period" not in names and names.count("longitudinal") == 2
    ph = t["phugoid"]
    assert ph.shares["V"] > 5 * ph.shares["alpha"] and ph.period_s > 15.0
    for m in t.modes:
        if m.name == "longitudinal":
            assert m.eigenvalue.imag == 0 and m.shares["alpha"] > m.shares["V"]


@pytest.fixture(scope="module")
def f16_bare():
    return aeroftc.from_jsbsim("f16", altitude_ft=10000, mach=0.5)


def test_f16_bare_airframe_through_its_fbw_override(f16_bare, f16_aug):
    """The f16's pitch and roll paths pass a fly-by-wire override switch (``fcs/fbw-override``)
    to a pure command: the bare build sets them to it. Its modes are the classical ones (the
    augmented model's overdamped short period and damped Dutch roll are its FCS's)."""
    assert f16_bare.surfaces == f16_aug.surfaces
    assert "bare airframe" in f16_bare.source
    t = aeroftc.flight_modes(f16_bare)
    assert {m.name for m in t.modes} == {"short period", "phugoid", "Dutch roll",
                                         "roll subsidence", "spiral"}
    assert t["Dutch roll"].damping < 0.3 < aeroftc.flight_modes(f16_aug)["Dutch roll"].damping
    assert not np.allclose(f16_bare.A, f16_aug.A)


@pytest.mark.parametrize("cmd, states", [("elevator:doublet:0.5:1@1", ("alpha", "q")),
                                         ("aileron:doublet:1:1@1", ("phi", "p")),
                                         ("rudder:doublet:0.1:1@1", ("beta", "r")),
                                         ("rudder:doublet:2:1@1", ("beta", "r"))],
                         ids=["elevator", "aileron", "rudder-0.1", "rudder-2"])
def test_f16_bare_small_doublets_linear_matches_nonlinear(f16_bare, cmd, states):
    """Measured 0.7-4.2 %. The f16's yaw PID also writes fcs/rudder-pos-norm, the rudder
    kinematic's output: left there, the yaw feedback leaked into the bare rudder in flight
    (50 % at 0.5 deg, 65 % at 1 deg); the bare build redirects such second writers."""
    lin = aeroftc.simulate(f16_bare, cmd, t_final=10.0)
    nl = aeroftc.simulate(f16_bare, cmd, t_final=10.0, engine="jsbsim")
    assert max(nl.deviation_from(lin, states).values()) < DOUBLET_TOL


def _c172p_with_second_writers(tmp_path):
    """A copy of JSBSim's c172p whose pitch channel has two more writers of the elevator
    position, ahead of its own (so the aerosurface_scale stays the last writer): a pitch-rate
    feedback and a pure trim command."""
    import shutil
    from pathlib import Path

    import jsbsim

    root = tmp_path / "src"
    shutil.copytree(Path(jsbsim.get_default_root_dir()) / "aircraft" / "c172p", root / "c172p")
    f = root / "c172p" / "c172p.xml"
    extra = ("<pure_gain name=\"Pitch Rate Leak\"><input>velocities/q-aero-rad_sec</input>"
             "<gain>0.1</gain><output>fcs/elevator-pos-rad</output></pure_gain>"
             "<pure_gain name=\"Trim Writer\"><input>fcs/pitch-trim-cmd-norm</input>"
             "<gain>0.01</gain><output>fcs/elevator-pos-rad</output></pure_gain>")
    text = f.read_text()
    anchor = '<summer name="Pitch Trim Sum">'
    assert anchor in text
    f.write_text(text.replace(anchor, extra + anchor, 1))
    return root


def test_bare_build_redirects_a_feedback_second_writer_of_a_pure_chain(tmp_path):
    """The redirect of second writers asks whether the *second writer* is computed from
    commands only, not whether the chain it writes into is: a pitch-rate feedback writing the
    c172p's (pure) elevator chain is redirected, a pure trim writer is kept."""
    import xml.etree.ElementTree as ET

    from aeroftc.jsbsim_model import _build_folder, _condition

    root = _c172p_with_second_writers(tmp_path)
    cond = _condition("c172p", 4000, None, 100.0, 0.0, None, None, False, None)
    out = tmp_path / "out"
    _build_folder(cond, root, out)
    tree = ET.parse(out / "c172p" / "c172p.xml")
    outs = {el.attrib["name"]: el.find("output").text for el in tree.iter("pure_gain")
            if el.attrib.get("name") in ("Pitch Rate Leak", "Trim Writer")}
    assert outs["Pitch Rate Leak"].startswith("aeroftc/unused-")
    assert outs["Trim Writer"] == "fcs/elevator-pos-rad"


def test_surfaces_only_missing_files_would_move_are_held_and_said(tmp_path):
    """The global5000 names two system files it does not ship (GNCUtilities, Autopilot) and
    nothing writes its spoilers; its elevator, aileron, rudder and speedbrake are written. It
    is built (as before this rule) with the spoilers held where JSBSim leaves them, and the
    model's source says so; naming the spoilers in effectors=[...] is refused."""
    ac = aeroftc.from_jsbsim("global5000", altitude_ft=20000, mach=0.6)
    assert {"elevator", "aileron", "rudder", "speedbrake"} <= set(ac.surfaces)
    assert "spoiler" not in ac.surfaces
    assert "does not move" in ac.source and "fcs/spoiler-pos-norm" in ac.source
    assert "Autopilot" in ac.source
    assert {m.name for m in aeroftc.flight_modes(ac).modes} >= {"short period", "phugoid",
                                                              "Dutch roll"}
    with pytest.raises(ModelError, match=r"spoiler-pos-norm.*leave them out of effectors"):
        aeroftc.from_jsbsim("global5000", altitude_ft=20000, mach=0.6,
                            effectors=["elevator", "spoiler"])
