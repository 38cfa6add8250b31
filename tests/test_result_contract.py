"""Every public result class follows one contract (aeroftc._results).

A short ``repr`` (no arrays dumped), and a ``to_dict()`` that is strict JSON
(``json.dumps(..., allow_nan=False)`` accepts it) — checked on a real instance of
each class produced through the public API.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import aeroftc
from aeroftc._results import json_safe, short_repr

RESULT_CLASSES = [
    "Reconfiguration", "ReconfigurationStep", "WorstCase", "FrontLaw", "ParetoFront",
    "ConstrainedReconfiguration", "Allocation", "Coverage", "CoverageEntry", "LimitUse",
    "SimulationResult", "SimulationBatch", "ReturnDifference", "ChannelMargins", "LoopMargins",
    "CharacteristicLoci", "OutputCut", "BoundaryCurve", "MethodDomain", "StabilityRegion",
    "DiskMargin", "DiskMargins", "ReconfiguredCase", "ReconfiguredStudy", "MuBounds",
    "Mode", "ModeTable", "JSBSimCondition", "RobustReconfiguration", "LawComparison",
    "ScheduledLaw", "ScheduleCheck", "MarginDependence", "StateCutReading",
]


@pytest.fixture(scope="module")
def instances() -> dict[str, object]:
    ac = aeroftc.airliner()
    rec = aeroftc.reconfigure(ac, "stabilizer")
    front = aeroftc.pareto_front(ac, "stabilizer")
    loop = aeroftc.lateral_example()
    region = aeroftc.stability_region(loop, (0.0, 8.0), (0.0, 50.0), n=21,
                                      methods=("return_difference",))
    sim = aeroftc.simulate(ac, "stabilizer:step:-2@1", failed="stabilizer", H=rec.selected,
                           t_final=3.0)
    batch = aeroftc.simulate_many(ac, aeroftc.scenarios(["stabilizer:step:-1@0.5"],
                                                        failures=[None, "stabilizer"]),
                                  t_final=2.0)
    cov = aeroftc.coverage(ac, 1)
    lm = aeroftc.loop_margins(loop)
    dm = aeroftc.disk_margins(loop)
    study = aeroftc.reconfigured_cases(ac, "stabilizer", xis=[0])
    B = np.asarray(ac.B)
    lo, hi = ac.limits_deg
    out = {
        "Reconfiguration": rec, "ReconfigurationStep": rec.selected,
        "WorstCase": rec.selected.worst_case, "FrontLaw": front.at_power(3.0), "ParetoFront": front,
        "ConstrainedReconfiguration": aeroftc.reconfigure_within_limits(ac, "stabilizer"),
        "Allocation": aeroftc.allocate(B, B[:, 2] * 0.5, limits=(lo, hi)),
        "Coverage": cov, "CoverageEntry": cov.entry(0),
        "SimulationResult": sim, "LimitUse": sim.limit_use[0], "SimulationBatch": batch,
        "ReturnDifference": aeroftc.return_difference(loop), "LoopMargins": lm,
        "ChannelMargins": lm.channels[0], "CharacteristicLoci": aeroftc.characteristic_loci(loop),
        "OutputCut": aeroftc.output_cut(loop), "StabilityRegion": region,
        "BoundaryCurve": region.boundary[0], "MethodDomain": next(iter(region.methods.values())),
        "DiskMargins": dm, "DiskMargin": dm.multiloop,
        "ReconfiguredStudy": study, "ReconfiguredCase": study.cases[0],
        "MuBounds": aeroftc.mu_bounds(np.array([[0.5, 0.2], [0.1, 0.3]])),
    }
    from aeroftc.envelope import scaled_airliner
    from aeroftc.jsbsim_model import from_jsbsim, jsbsim_condition
    from aeroftc.modes import flight_modes
    from aeroftc.regions import margin_dependence, state_cut_reading
    from aeroftc.robust import compare_laws, schedule_law

    jet = from_jsbsim("737", altitude_ft=30000.0, mach=0.78)
    table = flight_modes(jet)
    models = [scaled_airliner(10000.0, 0.5), scaled_airliner(30000.0, 0.8)]
    cmp = compare_laws(models, "elevator_left", envelope=0.25)
    sch = schedule_law(scaled_airliner, "elevator_left", altitude_ft=[5000, 35000],
                       speed=[0.4, 0.8], envelope=0.25)
    out.update({
        "ModeTable": table, "Mode": table.modes[0], "JSBSimCondition": jsbsim_condition(jet),
        "LawComparison": cmp, "RobustReconfiguration": cmp.robust, "ScheduledLaw": sch,
        "ScheduleCheck": sch.check(scaled_airliner),
        "MarginDependence": margin_dependence(loop, n=5),
        "StateCutReading": state_cut_reading(loop),
    })
    return out


def test_every_result_class_is_covered(instances: dict[str, object]) -> None:
    assert sorted(instances) == sorted(RESULT_CLASSES)
    for name, obj in instances.items():
        assert type(obj).__name__ == name


@pytest.mark.parametrize("name", RESULT_CLASSES)
def test_repr_is_short(instances: dict[str, object], name: str) -> None:
    text = repr(instances[name])
    assert text.startswith(name + "(")
    assert len(text) < 1200, (name, len(text))
    assert "\n" not in text


@pytest.mark.parametrize("name", RESULT_CLASSES)
def test_to_dict_is_strict_json(instances: dict[str, object], name: str) -> None:
    d = instances[name].to_dict()  # type: ignore[attr-defined]
    assert isinstance(d, dict) and d
    json.dumps(d, allow_nan=False)          # raises on inf / NaN / numpy types


def test_json_safe_cleans_every_kind() -> None:
    src = {"a": np.array([[1.0, np.inf], [np.nan, -np.inf]]), "b": (1 + 2j, np.float32(3)),
           "c": np.bool_(True), "d": np.int64(7), 5: None}
    assert json_safe(src) == {"a": [[1.0, None], [None, None]], "b": [[1.0, 2.0], 3.0],
                              "c": True, "d": 7, "5": None}
    with pytest.raises(TypeError):
        json_safe(object())


def test_short_repr_summarises_arrays() -> None:
    @dataclasses.dataclass
    class R:
        big: np.ndarray
        small: np.ndarray
        x: float
        name: str

    text = short_repr(R(np.zeros((50, 40)), np.array([1.0, 2.0]), float("inf"), "n"))
    assert text == "R(big=<array 50x40 float64>, small=[1., 2.], x=inf, name='n')"


_FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(_FLOATS, st.integers(-5, 5), st.booleans(), st.none(),
                          st.lists(_FLOATS, max_size=4)), max_size=8),
       st.lists(_FLOATS, max_size=6))
def test_json_safe_of_lists_and_arrays_is_the_elementwise_cleaning(
        mixed: list[object], floats: list[float]) -> None:
    # the reference: every number on its own (non-finite → None), the nesting kept
    def ref(v: object) -> object:
        if isinstance(v, list):
            return [ref(u) for u in v]
        if isinstance(v, float):
            return v if np.isfinite(v) else None
        return v

    from aeroftc.report._model import _jsonable

    for data in (mixed, floats, tuple(floats)):
        want = ref(list(data))
        assert json_safe(data) == want and _jsonable(data) == want
        assert json.dumps(json_safe(data), allow_nan=False)   # strict JSON
    arr = np.array(floats, dtype=float)
    want = ref(arr.tolist())
    assert json_safe(arr) == want and _jsonable(arr) == want
    ints = np.arange(len(floats)) - 2
    assert json_safe(ints) == _jsonable(ints) == list(range(-2, len(floats) - 2))
    assert all(type(v) is int for v in json_safe(ints))


def test_json_safe_of_long_double_arrays_and_scalars_is_strict_json() -> None:
    # a longdouble array's tolist() holds np.longdouble items, not Python floats: they must be
    # cleaned like any other number (the fast path for plain arrays is for float64 and below)
    from aeroftc.report._model import _jsonable

    ld = np.array([1.5, -2.25, 3.0], dtype=np.longdouble)
    with_inf = np.array([1.5, np.inf, np.nan], dtype=np.longdouble)
    for f in (json_safe, _jsonable):
        assert json.loads(json.dumps(f(ld), allow_nan=False)) == [1.5, -2.25, 3.0]
        assert json.loads(json.dumps(f(with_inf), allow_nan=False)) == [1.5, None, None]
        assert json.dumps(f(np.longdouble(2.5)), allow_nan=False) == "2.5"
        assert all(type(v) is float for v in f(ld))
