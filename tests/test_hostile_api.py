"""Bad input at the API raises aeroftc's own errors, each saying what to fix (issue 12).

* a property: every public function, called with one argument replaced by a hostile value
  (wrong type, NaN, huge integer, ragged list, complex, markup, a function that raises...)
  either works or raises an :class:`aeroftc.AeroftcError` that is also a ``ValueError`` or
  ``TypeError`` — never a bare Python or numpy exception;
* the classes of the issue, each with an input that must be refused (or, for the
  valid-but-refused ones, must now work) and the words the message must contain.
"""

from __future__ import annotations

import inspect
import math
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import aeroftc
from aeroftc import (
    AeroftcError,
    FailureError,
    LoopError,
    ModelError,
    ReconfigurationError,
    SimulationError,
)
from aeroftc.errors import type_error

AC = aeroftc.airliner()
LOOP = aeroftc.lateral_example()
REC = aeroftc.reconfigure(AC, "stabilizer")
H0 = REC.steps[0].H
LIMS = (AC.lower_deg, AC.upper_deg)


def _raises(*a: object, **k: object) -> object:
    raise RuntimeError("a user's function that fails")


HOSTILE: tuple[object, ...] = (
    None, True, False, 0, -1, 3, 10 ** 400, -(10 ** 400), math.nan, math.inf, -math.inf,
    1e-320, 1j, "x", "", "[/b]", b"\xff", [], [[]], [[1.0, 2.0], [3.0]], [1.0, 2.0, 3.0],
    np.full((3, 3), np.nan), np.zeros((0, 0)), np.array([1 + 1j]), np.array([True, False]),
    np.ones((2, 2, 2)), {"[/b]": 1}, object(), _raises, ("a", "b"), [None], [[math.nan]],
)


def base_calls(tmp: Path) -> dict[str, tuple[Callable[..., Any], dict[str, Any]]]:
    """A valid call of each public function (keyword form); the property varies one argument."""
    model_file = tmp / "m.toml"
    aeroftc.save_model(AC, model_file, overwrite=True)
    loop_file = tmp / "l.toml"
    aeroftc.save_loop(LOOP, loop_file, overwrite=True)
    report = LazyReport()

    return {
        "Aircraft": (aeroftc.Aircraft, dict(A=AC.A, B=AC.B, states=AC.states,
                                            surfaces=AC.surfaces, lower_deg=AC.lower_deg,
                                            upper_deg=AC.upper_deg)),
        "load_model": (aeroftc.load_model, dict(path=model_file)),
        "save_model": (aeroftc.save_model, dict(model=AC, path=tmp / "out.toml",
                                                overwrite=True)),
        "parse_failures": (aeroftc.parse_failures, dict(failed="stabilizer",
                                                        surfaces=AC.surfaces)),
        "reconfigure": (aeroftc.reconfigure, dict(model=AC, failed="stabilizer",
                                                  mu_max=None, eps_max=None, rank_tol=None,
                                                  envelope=None, limits=None)),
        "worst_case_deflection": (aeroftc.worst_case_deflection,
                                  dict(H=H0, envelope=LIMS, limits=LIMS, rtol=1e-9)),
        "pareto_front": (aeroftc.pareto_front, dict(model=AC, failed="stabilizer",
                                                    rank_tol=None, envelope=None, limits=None)),
        "failure_envelope": (aeroftc.failure_envelope, dict(model=AC, failed="stabilizer",
                                                            healthy=1.0, failed_fraction=1.0)),
        "reconfigure_within_limits": (aeroftc.reconfigure_within_limits,
                                      dict(model=AC, failed="stabilizer", envelope=1.0,
                                           weights=None, regularization=1e-9)),
        "allocate": (aeroftc.allocate, dict(B=AC.B, v=AC.B @ np.ones(8),
                                            limits=(AC.lower_deg, AC.upper_deg),
                                            method="wls", gamma=1e6,
                                            max_iter=100)),
        "coverage": (aeroftc.coverage, dict(model=AC, max_failures=1, mu_max=None,
                                            eps_max=None, eps_max_rel=None, controller=None,
                                            max_memory=None)),
        "parse_command": (aeroftc.parse_command, dict(spec="stabilizer:step:-5@1",
                                                      base_dir=None)),
        "simulate": (aeroftc.simulate, dict(model=AC, command="stabilizer:step:-5@0.1",
                                            failed="stabilizer", H="selected", t_final=0.5,
                                            dt=0.05, x0=None, allocator=None, label="x")),
        "simulate_allocator": (aeroftc.simulate, dict(model=AC, command="rudder:step:1",
                                                      t_final=0.2, dt=0.05,
                                                      allocator=lambda u: u)),
        "scenarios": (aeroftc.scenarios, dict(commands=["rudder:step:1"],
                                              failures=[None, "rudder"], laws=["none"])),
        "Loop": (aeroftc.Loop, dict(plant=np.eye(2), controller=np.eye(2), delay=0.1,
                                    dt=None, names=["a", "b"], gains=[1.0, 2.0], name="l")),
        "load_loop": (aeroftc.load_loop, dict(path=loop_file)),
        "save_loop": (aeroftc.save_loop, dict(loop=LOOP, path=tmp / "lo.toml", overwrite=True)),
        "with_gains": (LOOP.with_gains, dict(gains=[1.0, 2.0], channels=None)),
        "state_space": (LOOP.state_space, dict(pade_order=4)),
        "lateral_example": (aeroftc.lateral_example, dict(R_rudder=1.0, R_aileron=1.0)),
        "write_report": (aeroftc.write_report, dict(report=report, out=tmp / "rep",
                                                    overwrite=True)),
        **more_calls(tmp),
    }


W = np.logspace(-2, 2, 40)
SS = aeroftc.StateSpaceData(A=[[-1.0, 0.5], [0.0, -2.0]], B=[[1.0], [1.0]], C=[[1.0, 0.0]],
                            D=[[0.0]])
LAW = aeroftc.airliner_controller(AC)


class Lazy:
    """A value built on first use, once (a tiny sweep, a JSBSim model...)."""

    def __init__(self, make: Callable[[], Any]) -> None:
        self.make, self.value = make, None

    def get(self) -> object:
        if self.value is None:
            self.value = self.make()
        return self.value


def _tiny_sweep() -> Any:
    return aeroftc.sweep(aeroftc.scaled_airliner, altitude_ft=[20000.0], mach=[0.6],
                         failures=["stabilizer"], analyses=["family"], client="serial")


def _tiny_store() -> Path:
    import tempfile

    store = Path(tempfile.mkdtemp(prefix="aeroftc-hostile-")) / "s.zarr"
    aeroftc.sweep(aeroftc.scaled_airliner, altitude_ft=[20000.0], mach=[0.6],
                  failures=["stabilizer"], analyses=["family"], client="serial", store=store)
    return store


SWEEP = Lazy(_tiny_sweep)
STORE = Lazy(_tiny_store)
DM = Lazy(lambda: aeroftc.disk_margins(LOOP, omega=W).multiloop)
JSB = Lazy(lambda: aeroftc.from_jsbsim("737", altitude_ft=20000.0, mach=0.6))


def more_calls(tmp: Path) -> dict[str, tuple[Callable[..., Any], dict[str, Any]]]:
    """Rows for the frequency methods, regions, margins, the closed loop of both papers and
    the flight envelope (JSBSim, sweeps: tiny and serial)."""
    store = tmp / "sweep.zarr"
    return {
        "airliner": (aeroftc.airliner, {}),
        "loop_margins": (aeroftc.loop_margins, dict(loop=LOOP, omega=W)),
        "return_difference": (aeroftc.return_difference, dict(loop=LOOP, omega=W)),
        "characteristic_loci": (aeroftc.characteristic_loci, dict(loop=LOOP, omega=W)),
        "output_cut": (aeroftc.output_cut, dict(loop=LOOP, omega=W)),
        "is_stable": (aeroftc.is_stable, dict(loop=LOOP, method="poles", pade_order=None)),
        "is_stable_rd": (aeroftc.is_stable, dict(loop=LOOP, method="return_difference")),
        "closed_loop_poles": (aeroftc.closed_loop_poles, dict(loop=LOOP, pade_order=None)),
        "disk_margins": (aeroftc.disk_margins, dict(loop=LOOP, skew=0.0, at="input", omega=W,
                                                    refine=None)),
        "mu_bounds": (aeroftc.mu_bounds, dict(M=np.array([[0.0, 10.0], [0.1, 0.0]]))),
        "worst_case_loop": (aeroftc.worst_case_loop, dict(loop=LOOP, margin=DM)),
        "stability_region": (aeroftc.stability_region, dict(loop=LOOP, k1=(0.0, 2.0),
                                                            k2=(0.0, 2.0), channels=(0, 1),
                                                            n=9, methods=())),
        "margin_dependence": (aeroftc.regions.margin_dependence,
                              dict(loop=LOOP, channel=0, other=1, gains=[1.0], n=3)),
        "frequency_response_array": (aeroftc.frequency_response_array,
                                     dict(sys=SS, omega=W, method="auto")),
        "StateSpaceData": (aeroftc.StateSpaceData, dict(A=SS.A, B=SS.B, C=SS.C, D=SS.D,
                                                        dt=None)),
        "airliner_controller": (aeroftc.airliner_controller,
                                dict(model=AC, pitch_surface="elevator")),
        "Controller": (aeroftc.Controller, dict(K=[[-2.0], [-2.0]], measure=["omega_z"],
                                                channels=["elevator_left", "elevator_right"],
                                                mixer=None, delay_s=0.0,
                                                actuator_time_constant_s=0.0, name="damper")),
        "closed_loop_check": (aeroftc.closed_loop_check, dict(controller=LAW)),
        "simulate_many": (aeroftc.simulate_many,
                          dict(model=AC, runs=aeroftc.scenarios(["rudder:step:1"],
                                                                failures=[None, "rudder"]),
                               t_final=0.2, dt=0.05, keep="all", every=1, max_memory=None)),
        "build_report": (aeroftc.build_report, dict(aircraft=AC, failed="stabilizer", loop=None,
                                                    only=["model"], on_step=None)),
        "reconfigured_loop": (aeroftc.reconfigured_loop, dict(model=AC, controller=LAW, H=None,
                                                              failed="stabilizer")),
        "reconfigured_cases": (aeroftc.reconfigured_cases,
                               dict(model=AC, failed="stabilizer", controller=LAW, xis=[0],
                                    margins=False, loop_margins=False, region=None,
                                    mu_max=None, eps_max=None)),
        "jsbsim_condition": (aeroftc.jsbsim_condition, dict(model=AC)),
        "scaled_airliner": (aeroftc.scaled_airliner, dict(altitude_ft=20000.0, mach=0.6)),
        "reconfigure_robust": (aeroftc.reconfigure_robust,
                               dict(models=[AC, aeroftc.scaled_airliner(20000.0, 0.6)],
                                    failed="stabilizer", envelope=1.0, weights=None,
                                    relative=False, regularization=1e-9)),
        "compare_laws": (aeroftc.compare_laws,
                         dict(models=[AC, aeroftc.scaled_airliner(20000.0, 0.6)],
                              failed="stabilizer", envelope=1.0, design_index=0,
                              weights=None, relative=False)),
        "schedule_law": (aeroftc.schedule_law,
                         dict(provider=aeroftc.scaled_airliner, failed="stabilizer",
                              altitude_ft=[10000.0, 20000.0], speed=[0.5, 0.6],
                              envelope=1.0, weights=None)),
        "sweep": (aeroftc.sweep, dict(aircraft=aeroftc.scaled_airliner,
                                      altitude_ft=[20000.0], mach=[0.6], kcas=None,
                                      failures=["stabilizer"], analyses=["family"], controller=None,
                                      envelope=None, client="serial", store=store,
                                      workers=None, batch_size=None, progress=None,
                                      dashboard=None, provider_id=None,
                                      jsbsim_options=None)),
        "sweep_csv": (aeroftc.sweep_csv, dict(ds=SWEEP, path=None, overwrite=False)),
        "open_sweep": (aeroftc.open_sweep, dict(store=STORE)),
    }


FEW_HOSTILE: tuple[object, ...] = (None, True, 10 ** 400, math.nan, 1j, "[/b]", [[1.0, 2.0], [3.0]],
                                   object())
# JSBSim trims take ~70 ms: these rows get a few hostile values only (FEW_HOSTILE)
JSBSIM_CALLS = ("from_jsbsim", "simulate_jsbsim", "simulate_nonlinear", "flight_modes")


def jsbsim_calls() -> dict[str, tuple[Callable[..., Any], dict[str, Any]]]:
    return {
        "from_jsbsim": (aeroftc.from_jsbsim, dict(aircraft="737", altitude_ft=20000.0,
                                                  mach=0.6, kcas=None, gamma_deg=0.0,
                                                  flaps=None, effectors=None, augmented=False,
                                                  aircraft_dir=None)),
        "simulate_jsbsim": (aeroftc.simulate, dict(model=JSB, command="elevator:step:-1",
                                                   t_final=0.1, dt=0.05, engine="jsbsim")),
        "flight_modes": (aeroftc.flight_modes, dict(model=JSB, trim_speed=None)),
        "simulate_nonlinear": (aeroftc.simulate_nonlinear,
                               dict(model=JSB, command="elevator:step:-1", failed="rudder",
                                    t_final=0.1, dt=0.05, failure_mode="stuck",
                                    engine="jsbsim")),
    }


CALLS = ("Aircraft", "load_model", "save_model", "parse_failures", "reconfigure",
         "worst_case_deflection", "pareto_front", "failure_envelope",
         "reconfigure_within_limits", "allocate", "coverage", "parse_command", "simulate",
         "simulate_allocator", "scenarios", "Loop", "load_loop", "save_loop", "with_gains",
         "state_space", "lateral_example", "write_report",
         "airliner", "loop_margins", "return_difference", "characteristic_loci", "output_cut",
         "is_stable", "is_stable_rd", "closed_loop_poles", "disk_margins", "mu_bounds",
         "worst_case_loop", "stability_region", "margin_dependence", "frequency_response_array",
         "StateSpaceData", "airliner_controller", "Controller",
         "closed_loop_check", "simulate_many", "build_report", "reconfigured_loop",
         "reconfigured_cases",
         "jsbsim_condition",
         "scaled_airliner", "reconfigure_robust", "compare_laws", "schedule_law", "sweep",
         "sweep_csv", "open_sweep")


class LazyReport:
    """Stands for a report, built on first use (most cases never need it)."""

    value = None

    def get(self) -> object:
        if LazyReport.value is None:
            LazyReport.value = aeroftc.build_report(only=("model",))
        return LazyReport.value


class Hang(BaseException):
    pass


def _alarm(signum: int, frame: object) -> None:
    raise Hang


def call(fn: Callable[..., Any], kwargs: dict[str, Any]) -> object:
    kwargs = {k: (v.get() if isinstance(v, LazyReport | Lazy) else v) for k, v in kwargs.items()}
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(20)
    try:
        return fn(**kwargs)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("name", CALLS)
def test_base_calls_work(name: str, tmp_path: Path) -> None:
    fn, kw = base_calls(tmp_path)[name]
    call(fn, kw)


def check_call(name: str, fn: Callable[..., Any], kw: dict[str, Any], param: str,
               value: object) -> None:
    """The property: the call works, or raises an AeroftcError that is also a built-in
    ValueError / TypeError (or OSError for files, MemoryError for sizes)."""
    try:
        call(fn, {**kw, param: value})
    except AeroftcError as exc:
        assert isinstance(exc, ValueError | TypeError | MemoryError | OSError), \
            type(exc).__mro__
        assert str(exc).strip(), "an error must say what is wrong"
    except Exception as exc:  # noqa: BLE001 - that is what the property is about
        pytest.fail(f"{name}({param}={value!r:.80}) raised {type(exc).__name__}: {exc}")


@pytest.fixture(autouse=True)
def _in_a_temporary_folder(tmp_path_factory: pytest.TempPathFactory,
                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Hostile paths ("x", "[/b]") are relative: they must land in a scratch folder."""
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))


@pytest.mark.parametrize("name", CALLS)
def test_every_argument_with_every_hostile_value(name: str, tmp_path: Path) -> None:
    """All of them: each parameter of each function, each value of HOSTILE."""
    fn, kw = base_calls(tmp_path)[name]
    for param in kw:
        for value in HOSTILE:
            check_call(name, fn, kw, param, value)


@pytest.mark.parametrize("name", JSBSIM_CALLS)
def test_jsbsim_rows(name: str) -> None:
    """The JSBSim entry points: the valid call works, each argument with FEW_HOSTILE."""
    pytest.importorskip("jsbsim")
    fn, kw = jsbsim_calls()[name]
    call(fn, kw)
    for param in kw:
        for value in FEW_HOSTILE:
            check_call(name, fn, kw, param, value)


def hostile_values() -> st.SearchStrategy[object]:
    numbers = st.one_of(st.floats(), st.integers(min_value=-(10 ** 500), max_value=10 ** 500),
                        st.complex_numbers(), st.booleans(), st.none())
    text = st.text(alphabet=st.sampled_from("[]/b:,@é\x00 0123456789.eE-+nai"), max_size=12)
    return st.one_of(
        numbers, text, st.binary(max_size=8),
        st.lists(numbers, max_size=9),
        st.lists(st.lists(st.one_of(numbers, text), max_size=9), max_size=9),
        st.builds(np.array, st.lists(st.floats(), min_size=1, max_size=9)),
        st.dictionaries(text, numbers, max_size=3))


_CALLS: dict[str, tuple[Callable[..., Any], dict[str, Any]]] = {}


@settings(max_examples=200, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_random_hostile_values(data: st.DataObject, tmp_path_factory: pytest.TempPathFactory
                               ) -> None:
    """Random values beyond the fixed list (hypothesis): any function, any parameter."""
    if not _CALLS:
        _CALLS.update(base_calls(tmp_path_factory.mktemp("h")))
    calls = _CALLS
    name = data.draw(st.sampled_from(sorted(k for k in calls if calls[k][1])))
    fn, kw = calls[name]
    param = data.draw(st.sampled_from(sorted(kw)))
    check_call(name, fn, kw, param, data.draw(hostile_values()))


# ------------------------------------------------------------------------------------------
# the classes of the issue
# ------------------------------------------------------------------------------------------

def _toml(tmp: Path, name: str, data: dict[str, Any]) -> Path:
    p = tmp / name
    p.write_text(tomli_w.dumps(data), encoding="utf-8")
    return p


def _file(tmp: Path, name: str, content: bytes) -> Path:
    p = tmp / name
    p.write_bytes(content)
    return p


def _model(**changes: Any) -> dict[str, Any]:
    d = AC.to_dict()
    for k, v in changes.items():
        d[k] = v
    return d


def _with_limit(value: object) -> dict[str, Any]:
    d = AC.to_dict()
    d["limits_deg"]["rudder"] = value
    return d


def _loop_dict(**changes: Any) -> dict[str, Any]:
    d = LOOP.to_dict()
    d.update(changes)
    return d


def _big_B() -> dict[str, Any]:
    d = AC.to_dict()
    d["B"][0][0] = 10 ** 400
    return d


def _big_plant() -> dict[str, Any]:
    d = LOOP.to_dict()
    d["plant"]["A"][0][0] = 10 ** 400
    return d


REFUSED = [
    # (label, thunk(tmp), error class, also TypeError?, words the message must hold)
    ("model file with an integer too large for a float",
     lambda t: aeroftc.load_model(_toml(t, "a.toml", _big_B())), ModelError, True,
     ("B[0][0]", "digits", "float range")),
    ("loop file with an integer too large for a float",
     lambda t: aeroftc.load_loop(_toml(t, "b.toml", _big_plant())), LoopError, True,
     ("A[0][0]", "float range")),
    ("load_model(None)", lambda t: aeroftc.load_model(None), ModelError, True,
     ("None", "file name")),
    ("load_model(3)", lambda t: aeroftc.load_model(3), ModelError, True, ("3", "file name")),
    ("a loop with complex coefficients",
     lambda t: aeroftc.Loop(np.array([[1 + 2j]]), 1.0), LoopError, True, ("complex",)),
    ("a delay given as a string", lambda t: aeroftc.Loop(np.eye(2), np.eye(2), delay="0.1"),
     LoopError, True, ("delay", "'0.1'", "real number")),
    ("a delay string in a loop file",
     lambda t: aeroftc.load_loop(_toml(t, "c.toml", _loop_dict(delay_s="abc"))), LoopError,
     True, ("delay", "'abc'")),
    ("a ragged matrix",
     lambda t: aeroftc.Aircraft(A=[[1.0, 0.0], [0.0]], B=[[1.0], [1.0]]), ModelError, False,
     ("ragged", "row 0 has 2", "row 1 has 1")),
    ("a ragged plant", lambda t: aeroftc.Loop([[1.0, 2.0], [3.0]], 1.0), LoopError, False,
     ("ragged",)),
    ("a non-UTF-8 model file",
     lambda t: aeroftc.load_model(_file(t, "x.toml", b"n='\xe9'")),
     ModelError, False, ("not UTF-8", "0xe9", "save it as UTF-8")),
    ("a non-UTF-8 loop file",
     lambda t: aeroftc.load_loop(_file(t, "y.toml", b"\xff")),
     LoopError, False, ("not UTF-8",)),
    ("a non-UTF-8 command table",
     lambda t: aeroftc.parse_command("rudder:table:" + str(_file(t, "z.csv", b"\xff,1"))),
     SimulationError, False, ("not UTF-8",)),
    ("a Padé order that overflows", lambda t: aeroftc.Loop(np.eye(1), np.eye(1), delay=0.1)
     .state_space(pade_order=10 ** 6), LoopError, False, ("pade_order", "1 to")),
    ("worst case with an H of the wrong shape",
     lambda t: aeroftc.worst_case_deflection(np.ones((3, 3)), LIMS, LIMS),
     ReconfigurationError, False, ("8 entries", "expected 3")),
    ("worst case with NaN in H",
     lambda t: aeroftc.worst_case_deflection(np.where(np.eye(8) > 0, np.nan, H0), LIMS, LIMS),
     ReconfigurationError, False, ("H", "non-finite", "row 0")),
    ("worst case with an envelope lower > upper",
     lambda t: aeroftc.worst_case_deflection(H0, (AC.upper_deg, AC.lower_deg), LIMS),
     ReconfigurationError, False, ("lower", "above upper")),
    ("an envelope mapping with lower > upper",
     lambda t: aeroftc.reconfigure(AC, "stabilizer", envelope={"rudder": (5, -5)}),
     ReconfigurationError, False, ("rudder", "above")),
    ("an envelope bound given as a boolean",
     lambda t: aeroftc.reconfigure(AC, "stabilizer", envelope={"rudder": (True, 5)}),
     ReconfigurationError, False, ("rudder", "boolean")),
    ("simulate with a step count that overflows",
     lambda t: aeroftc.simulate(AC, "rudder:step:1", t_final=1e300, dt=1e-300),
     SimulationError, False, ("steps", "at most 1e7")),
    ("simulate with a boolean time step",
     lambda t: aeroftc.simulate(AC, "rudder:step:1", t_final=1, dt=True), SimulationError,
     True, ("dt", "boolean")),
    ("a command given as an int", lambda t: aeroftc.simulate(AC, 3, t_final=1),
     SimulationError, True, ("command", "3", "SPEC")),
    ("an exception inside a user's allocator",
     lambda t: aeroftc.simulate(AC, "rudder:step:1", t_final=0.1, allocator=_raises),
     SimulationError, False, ("allocator raised RuntimeError", "a user's function that fails",
                              "u = [")),
    ("a boolean as a limit", lambda t: aeroftc.load_model(_toml(t, "d.toml",
                                                               _with_limit([-5, True]))),
     ModelError, False, ("rudder", "boolean")),
    ("a boolean limit in the constructor",
     lambda t: aeroftc.Aircraft(A=AC.A, B=AC.B, lower_deg=[True] * 8, upper_deg=AC.upper_deg),
     ModelError, True, ("lower_deg", "boolean")),
    ("a 400-digit integer as a limit",
     lambda t: aeroftc.load_model(_toml(t, "e.toml", _with_limit([-(10 ** 400), 5]))),
     ModelError, False, ("rudder", "digits")),
    ("a command CSV with a duplicated column header",
     lambda t: aeroftc.parse_command("csv:" + str(_file(t, "d.csv",
                                                         b"t,rudder,rudder\n0,1,1\n1,1,1\n"))),
     SimulationError, False, ("'rudder' twice", "columns 2 and 3")),
    ("a failure effectiveness given as a boolean",
     lambda t: aeroftc.parse_failures({"rudder": True}, AC.surfaces), FailureError, True,
     ("rudder", "boolean")),
    ("parse_failures without surface names",
     lambda t: aeroftc.parse_failures("rudder", None), FailureError, True, ("surfaces",)),
    ("save_model to an empty name", lambda t: aeroftc.save_model(AC, ""), ModelError, False,
     ("''", "file name")),
    # the frequency methods, margins, regions and the flight envelope (branch w2)
    ("omega given as a string", lambda t: aeroftc.loop_margins(LOOP, omega="x"), LoopError,
     True, ("omega", "'x'", "expected numbers")),
    ("complex omega (numpy would drop the imaginary part)",
     lambda t: aeroftc.frequency_response_array(SS, np.array([1 + 1j])), LoopError, True,
     ("omega", "complex")),
    ("omega beyond the float range",
     lambda t: aeroftc.return_difference(LOOP, omega=[1.0, 10 ** 400]), LoopError, True,
     ("omega", "[1]", "float range")),
    ("disk margins with skew outside [-1, 1] (the CLI already refused it)",
     lambda t: aeroftc.disk_margins(LOOP, skew=5), LoopError, False,
     ("skew is 5", "[-1, 1]")),
    ("disk margins with a boolean skew", lambda t: aeroftc.disk_margins(LOOP, skew=True),
     LoopError, True, ("skew", "boolean")),
    ("mu_bounds of strings", lambda t: aeroftc.mu_bounds(np.array([["a"]])), LoopError, True,
     ("M", "dtype")),
    ("mu_bounds of an empty matrix", lambda t: aeroftc.mu_bounds(np.zeros((0, 0))), LoopError,
     False, ("no entries",)),
    ("worst_case_loop of a non-loop",
     lambda t: aeroftc.worst_case_loop(3, aeroftc.disk_margins(LOOP).multiloop), LoopError,
     True, ("loop is 3", "Loop")),
    ("worst_case_loop with a margin of another loop",
     lambda t: aeroftc.worst_case_loop(aeroftc.Loop(np.eye(2), np.eye(2), names=["p", "q"]),
                                       aeroftc.disk_margins(LOOP).multiloop),
     LoopError, False, ("rudder", "not a input channel")),
    ("a state-space system with complex A",
     lambda t: aeroftc.StateSpaceData([[1j]], [[1.0]], [[1.0]], [[0.0]]), LoopError, True,
     ("A", "complex")),
    ("a state-space system with a ragged B",
     lambda t: aeroftc.StateSpaceData(np.eye(2), [[1.0, 2.0], [3.0]], np.eye(2), np.eye(2)),
     LoopError, False, ("B", "ragged")),
    ("is_stable with an array as the method",
     lambda t: aeroftc.is_stable(LOOP, method=np.array(["poles", "poles"])), LoopError, True,
     ("method",)),
    ("stability_region with channels=0",
     lambda t: aeroftc.stability_region(LOOP, channels=0, n=5), LoopError, True,
     ("channels is 0", "channels=(0, 1)")),
    ("frequency_response_array of a boolean",
     lambda t: aeroftc.frequency_response_array(True, [1.0]),
     LoopError, False, ("bool",)),
    ("airliner_controller of a number", lambda t: aeroftc.airliner_controller(3), LoopError, True,
     ("model is 3", "Aircraft")),
    ("reconfigured_cases with an unknown region option",
     lambda t: aeroftc.reconfigured_cases(AC, "stabilizer", margins=False,
                                          region={"grid": 5}), LoopError, False,
     ("'grid'", "k1")),
    ("scaled_airliner at an absurd Mach (q̄ overflowed)",
     lambda t: aeroftc.scaled_airliner(20000, 2.6e156), ModelError, False, ("(0, 5]",)),
    ("a sweep whose provider raises",
     lambda t: aeroftc.sweep(_raises, altitude_ft=[20000.0], mach=[0.6], client="serial"),
     aeroftc.SweepError, False, ("provider raised RuntimeError", "a user's function")),
    ("a sweep with an altitude beyond the float range",
     lambda t: aeroftc.sweep(aeroftc.scaled_airliner, altitude_ft=[10 ** 400], mach=[0.6],
                             client="serial"), aeroftc.SweepError, True, ("float range",)),
    ("sweep_csv of a non-dataset", lambda t: aeroftc.sweep_csv(None), aeroftc.SweepError, True,
     ("ds is None", "xarray.Dataset")),
    ("schedule_law with a provider that is not callable",
     lambda t: aeroftc.schedule_law(3, "stabilizer", altitude_ft=[1e4], speed=[0.6]),
     ReconfigurationError, True, ("provider is 3", "callable")),
    ("from_jsbsim with an altitude beyond the float range",
     lambda t: aeroftc.from_jsbsim("737", altitude_ft=10 ** 400, mach=0.6), ModelError, True,
     ("altitude_ft", "float range")),
    ("from_jsbsim with a number as aircraft_dir",
     lambda t: aeroftc.from_jsbsim("737", altitude_ft=2e4, mach=0.6, aircraft_dir=3),
     ModelError, True, ("aircraft_dir is 3", "file name")),
    ("compare_laws with a boolean design_index",
     lambda t: aeroftc.compare_laws([AC, AC], "stabilizer", design_index=True),
     ReconfigurationError, True, ("design_index", "integer")),
]


@pytest.mark.parametrize(("label", "thunk", "error", "is_type", "words"),
                         REFUSED, ids=[r[0] for r in REFUSED])
def test_issue_cases_are_refused_clearly(tmp_path: Path, label: str, thunk: Callable[..., Any],
                                         error: type[AeroftcError], is_type: bool,
                                         words: tuple[str, ...]) -> None:
    with pytest.raises(error) as info:
        thunk(tmp_path)
    if is_type:
        assert isinstance(info.value, TypeError) and isinstance(info.value, error)
    for w in words:
        assert w in str(info.value), (w, str(info.value))


def test_type_errors_are_both() -> None:
    """``type_error(E)`` is an E (so an AeroftcError and a ValueError) and a TypeError."""
    for E in (ModelError, FailureError, ReconfigurationError, SimulationError, LoopError):
        T = type_error(E)
        assert issubclass(T, E) and issubclass(T, TypeError) and issubclass(T, ValueError)
        assert type_error(E) is T
    import pickle

    e = pickle.loads(pickle.dumps(type_error(ModelError)("x")))
    assert isinstance(e, ModelError) and isinstance(e, TypeError)


# ------------------------------------------------------------------------------------------
# valid but (formerly) refused
# ------------------------------------------------------------------------------------------

def test_envelope_zero_works() -> None:
    """No pilot command: every law's worst-case deflection is exactly 0 (H · 0 = 0)."""
    rec = aeroftc.reconfigure(AC, "stabilizer", envelope=0)
    for s in rec.steps:
        assert s.worst_case is not None and s.worst_case.within_limits
        assert np.all(s.worst_case.max_deg == 0) and np.all(s.worst_case.min_deg == 0)
    law = aeroftc.reconfigure_within_limits(AC, "stabilizer", envelope=0)
    assert law.status == "optimal"
    # nothing constrains the law: its error is the unconstrained family's floor (within the
    # solver's regularisation), far below the uncompensated error ‖B_stab‖
    assert law.eps < 1e-3 * rec.steps[0].worst_case.max_deg.size + 1e-3
    assert law.eps < 1e-3 * float(np.linalg.norm(AC.B[:, 2]))


def test_zero_B_on_the_healthy_surfaces_explains() -> None:
    B = AC.B.copy()
    B[:, [0, 1, 3, 4, 5, 6, 7]] = 0.0
    with pytest.raises(ReconfigurationError, match="not compensable") as info:
        aeroftc.reconfigure(B, [2])
    assert "coverage" in str(info.value)
    cov = aeroftc.coverage(B, 1)                   # the alternative named works
    assert not cov.entries[2].compensable


def test_reconfigure_within_limits_without_limits_explains() -> None:
    free = aeroftc.Aircraft(A=AC.A, B=AC.B, states=AC.states, surfaces=AC.surfaces)
    with pytest.raises(ReconfigurationError, match="explicit bounded envelope"):
        aeroftc.reconfigure_within_limits(free, "stabilizer")
    env = (np.full(8, -1.0), np.full(8, 1.0))
    law = aeroftc.reconfigure_within_limits(free, "stabilizer", envelope=env,
                                            limits=(np.full(8, -30.0), np.full(8, 30.0)))
    assert law.status == "optimal"


def test_every_signature_is_covered(tmp_path: Path) -> None:
    """Each parameter of each function in the table is one the function really has."""
    calls = base_calls(tmp_path)
    assert set(calls) == set(CALLS)
    calls.update(jsbsim_calls())
    for name, (fn, kw) in calls.items():
        sig = inspect.signature(fn)
        assert set(kw) <= set(sig.parameters), (name, set(kw) - set(sig.parameters))


def test_every_public_function_has_a_row(tmp_path: Path) -> None:
    """Each public function of ``aeroftc.__all__`` (classes: their constructors, when they
    take user input) is called by some row of the tables above."""
    called = {fn for fn, _ in base_calls(tmp_path).values()}
    called |= {fn for fn, _ in jsbsim_calls().values()}
    names = {getattr(fn, "__name__", "") for fn in called}
    results = {"Allocation", "BoundaryCurve", "ChannelMargins", "CharacteristicLoci",
               "Command", "ConstrainedReconfiguration", "Coverage",
               "CoverageEntry", "DiskMargin", "DiskMargins", "Failure", "FrontLaw",
               "JSBSimCondition", "LawComparison", "LimitUse", "LoopMargins", "MethodDomain",
               "Mode", "ModeTable", "OutputCut", "ParetoFront", "Reconfiguration",
               "ReconfigurationStep", "ReconfiguredCase", "ReconfiguredStudy", "Report",
               "ReturnDifference", "RobustReconfiguration", "Scenario", "ScheduleCheck",
               "ScheduledLaw", "Signal", "SimulationBatch", "SimulationResult",
               "StabilityRegion", "WorstCase"}
    not_yet: set[str] = set()
    missing = []
    for name in aeroftc.__all__:
        obj = getattr(aeroftc, name)
        if not callable(obj) or name in results or name in not_yet:
            continue
        if isinstance(obj, type) and issubclass(obj, BaseException):
            continue
        if name not in names:
            missing.append(name)
    assert not missing, missing
