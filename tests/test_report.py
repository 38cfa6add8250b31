"""The demo report: every number in report.json against the library, recomputed here.

The report is produced once, end to end, by ``aeroftc demo`` (typer's CliRunner).  Each
section of ``report.json`` is then compared, number by number, with the library's own
result recomputed in this file (a checker per section; a section without a checker fails
:func:`test_every_section_is_checked`).  The papers' printed values are checked against
numbers typed here from the papers (paper 1: Table 1 and the matrices H(0), H(2)).

Tolerances: our numbers go through JSON as ``repr`` floats, which round-trips exactly,
so the library comparison uses rtol 1e-12 (only to absorb a different summation order if a
library function is vectorised differently between calls).  Paper comparisons use half a
unit of the last printed digit.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import aeroftc
from aeroftc import report as report_mod
from aeroftc.cli import app
from aeroftc.report._sections import envelope as sec_envelope
from aeroftc.report._sections import jsbsim as sec_jsbsim
from aeroftc.report._sections import region as sec_region
from aeroftc.report._sections import simulation as sec_simulation

RTOL = 1e-12
ATOL = 1e-14
runner = CliRunner()


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------

def plain(obj: Any) -> Any:
    """The expected value in JSON form: arrays to lists, non-finite floats to None."""
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, np.generic):
        return plain(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v) for v in obj]
    return obj


def assert_same(got: Any, want: Any, path: str = "") -> int:
    """Recursive equality with a float tolerance; returns how many numbers were compared."""
    want = plain(want)
    if isinstance(want, dict):
        assert isinstance(got, dict), f"{path}: expected an object, got {got!r}"
        assert set(got) == set(want), f"{path}: keys {sorted(got)} != {sorted(want)}"
        return sum(assert_same(got[k], want[k], f"{path}.{k}") for k in want)
    if isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{path}: {got!r} != {want!r}"
        return sum(assert_same(g, w, f"{path}[{i}]") for i, (g, w) in
                   enumerate(zip(got, want, strict=True)))
    if isinstance(want, bool) or want is None or isinstance(want, str):
        assert got == want, f"{path}: {got!r} != {want!r}"
        return 0
    assert isinstance(got, int | float) and not isinstance(got, bool), f"{path}: {got!r}"
    assert math.isclose(got, want, rel_tol=RTOL, abs_tol=ATOL), f"{path}: {got!r} != {want!r}"
    return 1


def count_numbers(obj: Any) -> int:
    if isinstance(obj, dict):
        return sum(count_numbers(v) for v in obj.values())
    if isinstance(obj, list):
        return sum(count_numbers(v) for v in obj)
    return int(isinstance(obj, int | float) and not isinstance(obj, bool))


def shared_demo(factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """``aeroftc demo`` run once per test session (this module and the browser test share it):
    the report directory and the terminal output."""
    base = factory.getbasetemp() / "shared-demo"
    out = base / "aeroftc-report"
    if not (out / "index.html").exists():
        base.mkdir(exist_ok=True)
        res = runner.invoke(app, ["demo", "--out", str(out)])
        assert res.exit_code == 0, res.output
        (base / "output.txt").write_text(res.output, encoding="utf-8")
    return out, (base / "output.txt").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out, output = shared_demo(tmp_path_factory)
    return {"out": out, "output": output,
            "json": json.loads((out / "report.json").read_text(encoding="utf-8"))}


# ------------------------------------------------------------------------------------------
# section checkers: the library recomputed, every number compared
# ------------------------------------------------------------------------------------------

def check_model(data: dict[str, Any]) -> int:
    ac = aeroftc.airliner()
    lo, hi = ac.limits_deg
    return assert_same(data, {
        "name": ac.name, "states": list(ac.states), "surfaces": list(ac.surfaces),
        "A": ac.A, "B": ac.B, "lower_deg": lo, "upper_deg": hi,
        "B_norm": float(np.linalg.norm(ac.B))})


def check_reconfiguration(data: dict[str, Any]) -> int:
    rec = aeroftc.reconfigure(aeroftc.airliner(), "stabilizer")
    sel = rec.selected
    k = rec.surfaces.index("stabilizer")
    # the paper's H matrices, typed here from paper 1 (stabilizer column; identity elsewhere)
    H0_paper = np.eye(8)
    H0_paper[k] = 0
    H2_paper = H0_paper.copy()
    H0_paper[:, k] = [0.3751, 0.3751, 0, 0, 10.877, 10.877, 0, 0]
    H2_paper[:, k] = [1.6988, 1.6988, 0, 0, 0.2501, 0.2501, -0.6395, -0.6395]
    ail = [rec.surfaces.index("aileron_left"), rec.surfaces.index("aileron_right")]
    want = {
        "model": "airliner", "failed": ["stabilizer"], "surfaces": list(rec.surfaces),
        "rank": rec.rank, "singular_values": rec.singular_values, "mu_max": rec.mu_max,
        "xi": [s.xi for s in rec.steps], "mu": [s.mu for s in rec.steps],
        "eps": [s.eps for s in rec.steps], "admissible": [s.admissible for s in rec.steps],
        "duplicate_of": [s.duplicate_of for s in rec.steps],
        "within_limits": [s.within_limits for s in rec.steps],
        "worst_case_ratio": [s.worst_case.worst_ratio for s in rec.steps],
        "selected_xi": sel.xi, "H": {str(s.xi): s.H for s in rec.steps},
        "reason": rec.reason,
        "worst_case": {str(s.xi): {"min_deg": s.worst_case.min_deg,
                                   "max_deg": s.worst_case.max_deg,
                                   "ratio": s.worst_case.ratio}
                       for s in (rec.steps[0], sel)},
        "H0_max_abs_diff_vs_paper": float(np.max(np.abs(rec.steps[0].H - H0_paper))),
        "H_selected_max_abs_diff_vs_paper": float(np.max(np.abs(sel.H - H2_paper))),
        "aileron_reduction": float(np.max(np.abs(rec.steps[0].H[ail, k]))
                                   / np.max(np.abs(sel.H[ail, k]))),
    }
    return assert_same(data, want)


def check_simulation(data: dict[str, Any]) -> int:
    from aeroftc.simulation import scenarios, simulate, simulate_many

    ac = aeroftc.airliner()
    spec = "stabilizer:step:-7.5@1"
    assert sec_simulation.SIMULATION_COMMAND == spec
    runs = scenarios(spec, failures=[None, "stabilizer"], laws=["none", "pinv", "selected"])
    batch = simulate_many(ac, runs, t_final=20.0, dt=0.02)
    states = ["alpha", "theta", "omega_z"]
    shown = ["elevator_left", "aileron_left", "spoiler_left"]
    healthy, pinv, sel = batch[0], batch[2], batch[3]
    assert pinv.label.endswith("pinv") and sel.label.endswith("selected")
    ail = ["aileron_left", "aileron_right"]
    flip = simulate(ac, "stabilizer:step:2@1", failed="stabilizer", H="selected", t_final=20.0,
                    dt=0.02)
    # the selected law asks the spoilers (0..55 deg) for a negative deflection when nose-down:
    # -0.6395 x 2 deg, the stabilizer column of the paper's H(2)
    assert flip.within_limits is False
    assert flip.use("spoiler_left").min_demand_deg == pytest.approx(-0.6395 * 2, rel=1e-3)
    want = {
        "command": spec, "t_final": 20.0, "dt": 0.02, "labels": list(batch.labels),
        "runs": [{"label": r.label, "within_limits": r.within_limits,
                  "limit_use": [u.to_dict() for u in r.limit_use],
                  "deviation_from_healthy": r.deviation_from(healthy, states)} for r in batch],
        "series": {r.label: {"t": r.time, **{s: r.state(s) for s in states},
                             **{f"demand_{s}": r.demand(s) for s in shown},
                             **{f"deflection_{s}": r.deflection(s) for s in shown}}
                   for r in batch},
        "pseudo_inverse_aileron_peak_ratio": max(pinv.use(s).peak_ratio for s in ail),
        "aileron_reduction": max(abs(pinv.use(s).peak_demand_deg) for s in ail)
        / max(abs(sel.use(s).peak_demand_deg) for s in ail),
        "opposite_sign": {"command": "stabilizer:step:2@1",
                          "within_limits": flip.within_limits,
                          "limit_use": [u.to_dict() for u in flip.limit_use]},
    }
    n = assert_same(data, want)
    # independently of LimitUse: the aileron demand over its travel, from the raw series
    lo, hi = ac.limits_of("aileron_left")
    d = np.asarray(data["series"][pinv.label]["demand_aileron_left"])
    assert data["pseudo_inverse_aileron_peak_ratio"] == pytest.approx(
        max(d.max() / hi, d.min() / lo), rel=1e-12)
    assert 2.5 < data["pseudo_inverse_aileron_peak_ratio"] < 3.5   # paper: "about 3 times"
    assert data["aileron_reduction"] > 40                            # paper: "more than 40"
    return n


def check_front(data: dict[str, Any]) -> int:
    from aeroftc.constrained import failure_envelope, reconfigure_within_limits
    from aeroftc.front import pareto_front

    ac = aeroftc.airliner()
    rec = aeroftc.reconfigure(ac, "stabilizer")
    front = pareto_front(ac, "stabilizer")
    laws = []
    for s in rec.distinct_steps():
        law = front.at_power(s.mu)
        laws.append({"xi": s.xi, "mu": s.mu, "step_eps": s.eps, "front_eps": law.eps,
                     "front_mu": law.mu, "front_lambda": law.lam,
                     "front_within_limits": law.worst_case.within_limits})
        # the theory: no law of the same power beats the front
        assert law.eps <= s.eps * (1 + 1e-9) + 1e-12
    within = []
    for h in (1.0, 0.5, 0.25):
        env = failure_envelope(ac, "stabilizer", h)
        c = reconfigure_within_limits(ac, "stabilizer", envelope=env)
        wc = aeroftc.worst_case_deflection(rec.selected.H, env, ac.limits_deg)
        within.append({"healthy_fraction": h, "mu": c.mu, "eps": c.eps,
                       "within_limits": c.within_limits,
                       "worst_case_ratio": c.worst_case.worst_ratio, "solver": c.solver,
                       "status": c.status, "H": c.H,
                       "selected_law_within_limits": wc.within_limits})
    mu, eps = front.curve(400)
    return assert_same(data, {"front": {"eps_floor": front.eps_floor, "mu_pinv": front.mu_pinv,
                                        "eps_zero": front.eps_zero, "laws": laws,
                                        "curve": {"mu": mu, "eps": eps}},
                              "within_limits": within})


def check_coverage(data: dict[str, Any]) -> int:
    ac = aeroftc.airliner()
    cov = aeroftc.coverage(ac, 2, eps_max_rel=0.25)
    n = assert_same(data, cov.to_dict())
    # independently of the batched code: every set through reconfigure() one at a time
    for entry in data["sets"]:
        f = aeroftc.parse_failures(entry["failed"], ac.surfaces).effectiveness
        dB = np.linalg.norm(ac.B - ac.B * f)
        rec = aeroftc.reconfigure(ac, entry["failed"], eps_max=0.25 * dB)
        assert entry["compensable"] == rec.compensable
        if rec.selected is None:
            continue
        assert entry["selected_xi"] == rec.selected.xi
        assert entry["mu"] == pytest.approx(rec.selected.mu, rel=1e-9, abs=1e-12)
        assert entry["eps"] == pytest.approx(rec.selected.eps, rel=1e-9, abs=1e-12)
    return n


def check_lateral(data: dict[str, Any]) -> int:
    from aeroftc import stability as methods
    from aeroftc.regions import state_cut_reading

    loop = aeroftc.lateral_example()
    poles = methods.closed_loop_poles(loop)
    ol = loop.open_loop_poles()
    abscissa = float(np.max(poles.real))
    verdicts = {m: methods.is_stable(loop, m) for m in methods.METHODS}
    rd, cl, lm = (methods.return_difference(loop), methods.characteristic_loci(loop),
                  methods.loop_margins(loop))
    n = assert_same(data, {
        "curves": {
            "return_difference": {"omega": rd.omega, "det_real": rd.det.real,
                                  "det_imag": rd.det.imag},
            "characteristic_loci": {"omega": cl.omega, "loci_real": cl.loci.real,
                                    "loci_imag": cl.loci.imag},
            "loop_at_a_time": {c.name: {"omega": c.omega, "real": c.response.real,
                                        "imag": c.response.imag} for c in lm}},
        "channels": ["rudder", "aileron"], "delay_s": loop.delay, "discrete": False,
        "closed_loop_poles_real": poles.real, "closed_loop_poles_imag": poles.imag,
        "open_loop_poles_real": ol.real, "open_loop_poles_imag": ol.imag,
        "stable_by_poles": verdicts["poles"], "spectral_abscissa": abscissa,
        "return_difference": methods.return_difference(loop).to_dict(),
        "loop_margins": methods.loop_margins(loop).to_dict(),
        "characteristic_loci": methods.characteristic_loci(loop).to_dict(),
        "output_cut": methods.output_cut(loop).to_dict(),
        "state_cut_reading": state_cut_reading(loop).to_dict(),
        "methods_agree": len(set(verdicts.values())) == 1})
    # the ground truth independently: python-control's feedback of the same Padé open loop
    import control

    L = loop.state_space(pade_order=aeroftc.loop.DEFAULT_PADE_ORDER)
    cl = control.feedback(control.ss(L.A, L.B, L.C, L.D), np.eye(2))
    assert float(np.max(cl.poles().real)) == pytest.approx(data["spectral_abscissa"], rel=1e-6)
    assert data["stable_by_poles"] is True and data["methods_agree"] is True
    return n


def check_margins(data: dict[str, Any]) -> int:
    from aeroftc.margins import disk_margins

    loop = aeroftc.lateral_example()
    res = {at: disk_margins(loop, at=at) for at in ("input", "both")}
    n = assert_same(data, {at: {**dm.to_dict(),
                                "curves": {"omega": dm.omega, "loop_alpha": dm.loop_alpha,
                                           "multiloop_alpha": dm.multiloop_alpha}}
                           for at, dm in res.items()})
    # what the theory guarantees: the multiloop margin is never larger than any single loop's
    for dm in res.values():
        assert dm.multiloop.alpha <= min(d.alpha for d in dm.loop_at_a_time) * (1 + 1e-6)
    return n


def without_seconds(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: without_seconds(v) for k, v in obj.items() if k != "seconds"}
    if isinstance(obj, list):
        return [without_seconds(v) for v in obj]
    return obj


def check_region(data: dict[str, Any]) -> int:
    from aeroftc import stability as methods
    from aeroftc.regions import stability_region

    loop = aeroftc.lateral_example()
    reg = stability_region(loop, k1=(0.0, 10.0), k2=(0.0, 50.0), n=41,
                           methods=sec_region.region_methods(2))
    assert set(reg.methods) == {"loop_at_a_time[rudder]", "loop_at_a_time[aileron]",
                                "return_difference", "characteristic_loci", "poles"}
    want = without_seconds(reg.to_dict())
    want["nominal_stable"] = reg.is_stable(1.0, 1.0)
    want["methods_agree"] = all(reg.disagreement(m) == 0 for m in reg.methods)
    from aeroftc.regions import margin_dependence

    npts = sec_region.REGION_MARGIN_POINTS
    deps = (margin_dependence(loop, "rudder", "aileron", n=npts),
            margin_dependence(loop, "aileron", "rudder", n=npts))
    want["margin_dependence"] = {f"{d.channel}_vs_{d.other}": d.to_dict() for d in deps}
    n = assert_same(data, want)
    assert data["methods_agree"] is True          # not vacuous: five method domains were run
    # independently: each rudder gain margin of the sweep is where the closed-loop poles cross
    md = data["margin_dependence"]["rudder_vs_aileron"]
    for ga, gm in list(zip(md["other_gain"], md["gain_margin"], strict=True))[::4]:
        for f, unstable in ((1 - 1e-5, False), (1 + 1e-5, True)):
            p = methods.closed_loop_poles(aeroftc.lateral_example(gm * f, ga))
            assert bool(p.real.max() > 0) is unstable, (ga, gm, f)
    # independently: closed-loop poles at grid nodes away from the boundary
    far = np.argwhere(reg.boundary_distance() > 1.5)
    rng = np.random.default_rng(7)
    for i, j in far[rng.choice(len(far), size=8, replace=False)]:
        k = [reg.k1[i], reg.k2[j]]
        assert bool(data["stable"][i][j]) == methods.is_stable(loop.with_gains(k)), k
    assert data["nominal_stable"] is methods.is_stable(loop)
    return n


def check_closed_loop(data: dict[str, Any]) -> int:
    from aeroftc.closed_loop import airliner_controller, reconfigured_cases

    ac = aeroftc.airliner()
    study = reconfigured_cases(ac, "stabilizer",
                               airliner_controller(ac, pitch_surface="stabilizer"))
    n = assert_same(data, study.to_dict())
    # the stabilizer failure cuts the pitch damper: unstable until reconfigured
    assert [c["stable"] for c in data["cases"]] == [True, False, True, True]
    labels = [c["case"] for c in data["cases"]]
    assert labels == ["healthy", "failed, no reconfiguration", "pseudo-inverse", "selected"]
    # independently: the healthy closed loop through H = I is python-control's feedback
    import control

    loop = study.cases[0].loop
    L = loop.state_space(pade_order=aeroftc.loop.DEFAULT_PADE_ORDER)
    cl = control.feedback(control.ss(L.A, L.B, L.C, L.D), np.eye(L.n_inputs))
    assert float(np.max(cl.poles().real)) == pytest.approx(
        data["cases"][0]["spectral_abscissa"], rel=1e-6)
    return n


def check_jsbsim(data: dict[str, Any]) -> int:
    from aeroftc.jsbsim_model import from_jsbsim

    case = sec_jsbsim.JSBSIM_CASE
    ac = from_jsbsim(**case)
    aug = from_jsbsim(**case, augmented=True)
    env = aeroftc.failure_envelope(ac, "rudder", 0.5, failed_fraction=0.25)
    law = aeroftc.reconfigure_within_limits(ac, "rudder", envelope=env)
    cmd, tf = sec_jsbsim.JSBSIM_TURN, sec_jsbsim.JSBSIM_T_FINAL
    lin = aeroftc.simulate(ac, cmd, failed="rudder", H=law, t_final=tf)
    nl = aeroftc.simulate(ac, cmd, failed="rudder", H=law, t_final=tf, engine="jsbsim")
    return assert_same(data, {
        "condition": case, "source": ac.source, "modes": aeroftc.flight_modes(ac).to_dict(),
        "modes_augmented": aeroftc.flight_modes(aug).to_dict(), "B": ac.B,
        "surfaces": list(ac.surfaces), "law_H_rudder_column": law.H[:, 2], "command": cmd,
        "linear_vs_jsbsim": nl.deviation_from(lin, ("beta", "phi", "p", "r"))})


def check_envelope(data: dict[str, Any]) -> int:
    from aeroftc.envelope import scaled_airliner

    alts, machs = list(sec_envelope.ENVELOPE_ALTITUDES_FT), list(sec_envelope.ENVELOPE_MACH)
    conds = [list(c) for c in sec_envelope.ENVELOPE_LAW_CONDITIONS]
    ds = aeroftc.sweep(scaled_airliner, altitude_ft=alts, mach=machs, failures=data["failures"],
                       client="serial")
    trimmed = ds["trimmed"].values == 1
    comp, inside, ce_max = [], [], []
    for f in data["failures"]:
        # independently of the sweep: reconfigure() and the constrained law at every condition
        c = w = 0
        ce = []
        for i, h in enumerate(alts):
            for j, m in enumerate(machs):
                if trimmed[i, j]:
                    ac = scaled_airliner(h, m)
                    rec = aeroftc.reconfigure(ac, f.split("+"))
                    c += int(rec.compensable)
                    w += int(rec.selected is not None and rec.selected.within_limits)
                    ce.append(aeroftc.reconfigure_within_limits(ac, f.split("+")).eps)
        comp.append(c)
        inside.append(w)
        ce_max.append(max(ce))
    models = [scaled_airliner(h, m) for h, m in conds]
    failed = data["comparison"]["failed"]
    env = aeroftc.failure_envelope(models[1], failed, 0.25)
    cmp = aeroftc.compare_laws(models, failed, envelope=env, design_index=1)
    n = assert_same(data, {
        "altitude_ft": alts, "mach": machs, "failures": data["failures"], "compensable": comp,
        "within_limits": inside, "constrained_eps_max": ce_max, "trimmed": int(trimmed.sum()),
        "law_conditions": conds, "comparison": cmp.to_dict()})
    for mdl in models:          # the robust law inside the limits at every condition (exact)
        assert aeroftc.worst_case_deflection(cmp.robust.H, env, mdl.limits_deg).within_limits
    assert max(data["comparison"]["robust_eps"]) <= max(
        data["comparison"]["paper1_scaled_eps"]) + 1e-9
    return n


CHECKERS: dict[str, Callable[[dict[str, Any]], int]] = {
    "model": check_model,
    "reconfiguration": check_reconfiguration,
    "simulation": check_simulation,
    "front": check_front,
    "coverage": check_coverage,
    "lateral": check_lateral,
    "region": check_region,
    "margins": check_margins,
    "closed_loop": check_closed_loop,
    "jsbsim": check_jsbsim,

    "envelope": check_envelope,
}


def test_every_section_is_checked(demo: dict[str, Any]) -> None:
    sections = demo["json"]["sections"]
    assert [s.id for s in report_mod.SECTIONS] == list(sections)
    missing = [s for s in sections if s not in CHECKERS and not sections[s]["skipped"]]
    assert missing == [], f"sections without a library check in this file: {missing}"


@pytest.mark.parametrize("section", list(CHECKERS))
def test_section_numbers_match_library(demo: dict[str, Any], section: str) -> None:
    sec = demo["json"]["sections"][section]
    assert sec["skipped"] is None
    compared = CHECKERS[section](sec["data"])
    assert compared == count_numbers(sec["data"]) and compared > 0


# ------------------------------------------------------------------------------------------
# the papers' printed values
# ------------------------------------------------------------------------------------------

def test_paper1_values_as_printed(demo: dict[str, Any]) -> None:
    """Paper 1, Table 1 and the selected law, typed from the paper (not from our output)."""
    p = demo["json"]["sections"]["reconfiguration"]["paper"]
    assert p["mu"] == [15.392, 12.753, 2.5912, 1.93e-16, 5.07e-17]
    assert p["eps"] == [4.06e-18, 5.66e-4, 1.1e-3, 1.34e-2, 1.34e-2]
    assert p["selected_xi"] == 2 and p["selected_mu"] == 2.5912
    # the paper's ξ = 0 is the pseudo-inverse (our 0); its numbering then skips σ₆ (our ξ = 1)
    assert p["our_xi"] == [0, 2, 3, 4, 5]
    assert p["H0_stabilizer_column"] == [0.3751, 0.3751, 0, 0, 10.877, 10.877, 0, 0]
    assert p["H2_stabilizer_column"] == [1.6988, 1.6988, 0, 0, 0.2501, 0.2501, -0.6395, -0.6395]


def test_paper1_agreement_stated_in_report(demo: dict[str, Any]) -> None:
    """What the report says about paper 1 holds: μ to the printed digits, ε 100× smaller."""
    sec = demo["json"]["sections"]["reconfiguration"]
    d, p = sec["data"], sec["paper"]
    for pxi, (pmu, peps) in enumerate(zip(p["mu"], p["eps"], strict=True)):
        ours = p["our_xi"][pxi]
        if pmu > 1e-3:   # printed to 5 significant digits
            assert abs(d["mu"][ours] - pmu) <= 5e-4 * pmu
        else:            # the paper's 1e-16 values are rounding noise, like ours
            assert d["mu"][ours] < 1e-14
        if peps > 1e-10:  # printed ε is 100× smaller than the true residual (to 2-3 digits)
            assert d["eps"][ours] / peps == pytest.approx(100, rel=0.03)
    assert d["selected_xi"] == p["our_xi"][p["selected_xi"]] == 3
    assert d["duplicate_of"][1] == 0        # the step the paper's numbering skips
    assert d["H0_max_abs_diff_vs_paper"] <= 5e-4       # 10.877: half a unit of the 3rd decimal
    assert d["H_selected_max_abs_diff_vs_paper"] <= 5e-5  # 4 decimals printed
    assert d["aileron_reduction"] > 40                    # "more than 40 times"
    rows = {r[0]: r for r in sec["tables"]["paper_vs_ours"]["rows"]}
    assert rows["largest |H(0) − paper H(0)|"][3] == "agrees to the printed digits"
    assert rows["largest |H(2) − paper H(2)|"][3] == "agrees to the printed digits"


# ------------------------------------------------------------------------------------------
# files: HTML, CSV, figures
# ------------------------------------------------------------------------------------------

def test_csv_files_hold_the_tables(demo: dict[str, Any]) -> None:
    out = demo["out"]
    n = 0
    for sid, sec in demo["json"]["sections"].items():
        for name, t in sec["tables"].items():
            with (out / "data" / f"{sid}_{name}.csv").open(encoding="utf-8") as fh:
                rows = list(csv.reader(fh))
            assert rows[0] == t["columns"]
            assert len(rows) == len(t["rows"]) + 1
            for got, want in zip(rows[1:], t["rows"], strict=True):
                for g, w in zip(got, want, strict=True):
                    if w is None:
                        assert g == ""
                    elif isinstance(w, bool):
                        assert g == str(w)
                    elif isinstance(w, int | float):
                        assert float(g) == pytest.approx(w, rel=1e-15, abs=0)
                    else:
                        assert g == w
            n += 1
    assert n >= 4


def test_html_is_self_contained(demo: dict[str, Any]) -> None:
    out = demo["out"]
    text = (out / "index.html").read_text(encoding="utf-8")
    figures = [f for s in demo["json"]["sections"].values() for f in s["figures"]]
    assert text.count('src="data:image/png;base64,') == len(figures) > 0
    assert "http://" not in text and "https://" not in text and "<script" not in text
    for f in figures:
        png = out / f
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert not png.with_suffix(".svg").exists()   # one rendering per figure by default
    for sid, sec in demo["json"]["sections"].items():
        assert f'<section id="{sid}">' in text
        if sec["skipped"] is None:
            assert sec["title"] in text


def test_terminal_summary(demo: dict[str, Any]) -> None:
    text = demo["output"]
    assert "Report:" in text and "index.html" in text
    for sec in demo["json"]["sections"].values():
        assert sec["title"].split()[0] in text


# ------------------------------------------------------------------------------------------
# never overwrite, atomic writes
# ------------------------------------------------------------------------------------------

@pytest.fixture
def small_report(monkeypatch: pytest.MonkeyPatch) -> report_mod.Report:
    """Two sections, one figure; figure rendering replaced by fixed bytes (these tests are
    about files, not pictures, and matplotlib rendering is the slow part)."""
    monkeypatch.setattr(report_mod, "SECTIONS", tuple(s for s in report_mod.SECTIONS
                                                      if s.id in ("model", "reconfiguration")))
    monkeypatch.setattr(report_mod, "_figure_bytes",
                        lambda fig, fmt: b"\x89PNG\r\n\x1a\n" if fmt == "png" else b"<svg/>")
    return report_mod.build_report()


def test_existing_report_is_kept_without_force(tmp_path: Path,
                                               small_report: report_mod.Report) -> None:
    out = tmp_path / "r"
    report_mod.write_report(small_report, out)
    before = (out / "index.html").read_bytes()
    with pytest.raises(FileExistsError, match="--overwrite"):
        report_mod.write_report(small_report, out)
    assert (out / "index.html").read_bytes() == before
    res = runner.invoke(app, ["demo", "--out", str(out)])
    assert res.exit_code == 2
    assert "already exists" in res.output and "Traceback" not in res.output
    files = report_mod.write_report(small_report, out, overwrite=True)
    assert files.html.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_a_nul_in_the_directory_name_is_a_clear_error(small_report: object,
                                                      tmp_path: Path) -> None:
    from aeroftc.errors import ReportError

    with pytest.raises(ReportError, match="NUL character") as info:
        report_mod.write_report(small_report, str(tmp_path / "a\x00b"))  # type: ignore[arg-type]
    assert isinstance(info.value, ValueError)
    assert list(tmp_path.iterdir()) == []


def test_force_never_replaces_a_foreign_directory(tmp_path: Path,
                                                  small_report: report_mod.Report) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="did not write"):
        report_mod.write_report(small_report, tmp_path, overwrite=True)
    assert (tmp_path / "notes.txt").read_text() == "mine"
    (tmp_path / "file").write_text("x")
    with pytest.raises(FileExistsError, match="not a report directory"):
        report_mod.write_report(small_report, tmp_path / "file", overwrite=True)
    empty = tmp_path / "empty"
    empty.mkdir()
    report_mod.write_report(small_report, empty, overwrite=True)
    assert (empty / "index.html").exists()


@pytest.mark.parametrize("existing", [False, True])
def test_interrupted_write_leaves_no_half_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                 small_report: report_mod.Report,
                                                 existing: bool) -> None:
    out = tmp_path / "r"
    if existing:
        report_mod.write_report(small_report, out)
        old = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    calls = []

    def interrupted(fig: object, fmt: str) -> bytes:
        calls.append(fmt)
        if len(calls) == 2:           # after the first figure file is on disk
            raise KeyboardInterrupt
        return b"\x89PNG\r\n\x1a\n"

    monkeypatch.setattr(report_mod, "_figure_bytes", interrupted)
    with pytest.raises(KeyboardInterrupt):   # svg: a second rendering after the PNG is written
        report_mod.write_report(small_report, out, overwrite=True, svg=True)
    assert len(calls) == 2
    # nothing but the (old) report is left: no temporary directory, no partial files
    assert sorted(p.name for p in tmp_path.iterdir()) == (["r"] if existing else [])
    if existing:
        now = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
        assert now == old


# ------------------------------------------------------------------------------------------
# a user's own model
# ------------------------------------------------------------------------------------------

def test_user_model_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """--model/--fail: the same report on the user's model, no paper values, loop sections
    skipped with a note when no --loop is given."""
    keep = {"model", "reconfiguration"} | {s.id for s in report_mod.SECTIONS
                                           if s.needs_loop or s.builtin_only}
    monkeypatch.setattr(report_mod, "SECTIONS",
                        tuple(s for s in report_mod.SECTIONS if s.id in keep))
    ac = aeroftc.airliner()
    path = tmp_path / "mine.toml"
    d = ac.to_dict()
    d["name"] = "my jet"
    d["B"] = (ac.B * 1.5).tolist()
    import tomli_w

    path.write_text(tomli_w.dumps(d), encoding="utf-8")
    out = tmp_path / "rep"
    res = runner.invoke(app, ["demo", "--model", str(path), "--fail", "rudder", "--out",
                              str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads((out / "report.json").read_text())
    assert data["builtin"] is False and data["model"] == "my jet" and data["failed"] == "rudder"
    rec = aeroftc.reconfigure(aeroftc.load_model(path), "rudder")
    sec = data["sections"]["reconfiguration"]
    assert sec["paper"] == {}
    assert_same(sec["data"]["mu"], [s.mu for s in rec.steps])
    assert_same(sec["data"]["eps"], [s.eps for s in rec.steps])
    for spec in report_mod.SECTIONS:
        if spec.needs_loop:
            assert "--loop" in data["sections"][spec.id]["skipped"]
        elif spec.builtin_only:
            assert "controller" in data["sections"][spec.id]["skipped"]
    res = runner.invoke(app, ["demo", "--model", str(path), "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "--fail" in res.output
    res = runner.invoke(app, ["demo", "--fail", "wing", "--out", str(tmp_path / "y")])
    assert res.exit_code == 2 and "wing" in res.output and not (tmp_path / "y").exists()


def test_interrupted_demo_says_so(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C during ``aeroftc demo``: one line, exit 130, no report and no temporary files."""
    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(report_mod, "build_report", interrupted)
    res = runner.invoke(app, ["demo", "--out", str(tmp_path / "r")])
    assert res.exit_code == 130
    assert "interrupted" in res.output and "Traceback" not in res.output
    assert list(tmp_path.iterdir()) == []


def test_a_section_that_cannot_be_computed_is_skipped_with_the_reason(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A user's model may not suit every section (e.g. limits that exclude 0): that section
    says why, the others are built."""
    from aeroftc.errors import ReconfigurationError

    def refuse(inp: object) -> report_mod.Section:
        raise ReconfigurationError("the envelope of channel 'x' is unbounded;\n give one")

    specs = [s for s in report_mod.SECTIONS if s.id in ("model", "reconfiguration")]
    specs.insert(1, report_mod.SectionSpec("bad", "A bad section", refuse))
    monkeypatch.setattr(report_mod, "SECTIONS", tuple(specs))
    rep = report_mod.build_report()
    assert [s.id for s in rep.sections] == ["model", "bad", "reconfiguration"]
    assert rep.section("bad").skipped == ("cannot be computed for this input: the envelope of "
                                          "channel 'x' is unbounded; give one")
    assert rep.section("reconfiguration").skipped is None


def test_svg_on_request(tmp_path: Path, small_report: report_mod.Report) -> None:
    files = report_mod.write_report(small_report, tmp_path / "r", svg=True)
    svgs = [f for f in files.figures if f.suffix == ".svg"]
    assert svgs and all(f.read_bytes() == b"<svg/>" for f in svgs)
    text = files.html.read_text(encoding="utf-8")
    assert all(f'href="figures/{f.name}"' in text for f in svgs)


def _tiny_figures(n: int) -> dict[str, Any]:
    from aeroftc.plots import new_figure

    out = {}
    for i in range(n):
        fig, ax = new_figure(figsize=(2.0, 1.5))
        ax.plot([0, 1, 2], [0, i, i * i])
        ax.set_title(f"figure {i}")
        out[f"s_f{i}"] = fig
    return out


def test_forked_rendering_gives_the_serial_bytes(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    figs = _tiny_figures(5)
    monkeypatch.setenv("AEROFTC_RENDER_WORKERS", "1")
    (tmp_path / "a").mkdir()
    serial = report_mod._render_pngs(figs, tmp_path / "a")
    monkeypatch.setenv("AEROFTC_RENDER_WORKERS", "2")
    (tmp_path / "b").mkdir()
    forked = report_mod._render_pngs(figs, tmp_path / "b")
    assert list(serial) == list(forked) == list(figs)
    for key, data in serial.items():
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert forked[key] == data == (tmp_path / "b" / f"{key}.png").read_bytes()


def test_a_failing_render_child_is_replaced(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """The child dies on its first figure: the parent renders the child's share itself."""
    parent = os.getpid()
    real = report_mod._figure_bytes

    def flaky(fig: Any, fmt: str) -> bytes:
        if os.getpid() != parent:
            raise RuntimeError("renderer crashed")
        return real(fig, fmt)

    monkeypatch.setattr(report_mod, "_figure_bytes", flaky)
    monkeypatch.setenv("AEROFTC_RENDER_WORKERS", "2")
    figs = _tiny_figures(4)
    out = report_mod._render_pngs(figs, tmp_path)
    assert sorted(out) == sorted(figs)
    assert all(out[k] == (tmp_path / f"{k}.png").read_bytes() == real(figs[k], "png")
               for k in figs)


def test_a_hanging_render_child_is_killed_and_replaced(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    import time as _time

    parent = os.getpid()
    real = report_mod._figure_bytes

    def stuck(fig: Any, fmt: str) -> bytes:
        if os.getpid() != parent:
            _time.sleep(60)
        return real(fig, fmt)

    monkeypatch.setattr(report_mod, "_figure_bytes", stuck)
    monkeypatch.setattr(report_mod, "_wait_child",
                        lambda pid, timeout, w=report_mod._wait_child: w(pid, 0.5))
    monkeypatch.setenv("AEROFTC_RENDER_WORKERS", "2")
    figs = _tiny_figures(4)
    t0 = _time.perf_counter()
    out = report_mod._render_pngs(figs, tmp_path)
    assert _time.perf_counter() - t0 < 30
    assert all(out[k] == real(figs[k], "png") for k in figs)
