"""Aircraft models: the built-in airliner as printed in paper 1, TOML files, bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import aeroftc
from aeroftc import Aircraft, ModelError, airliner, load_model, save_model

# Paper 1 (Kulchak et al. 2018), section "Example": a few printed entries, row/column 0-based.
PRINTED_A = {(0, 1): -10.2099, (0, 2): -9.8098, (3, 1): -0.7897, (4, 7): 0.137,
             (5, 4): -3.4455, (6, 6): -1.0407, (7, 6): 1.0, (7, 7): -0.1087}
PRINTED_B = {(3, 2): -1.3433, (1, 2): -0.0084, (5, 4): 0.5419, (5, 5): -0.5419,
             (6, 3): -3.1463, (5, 6): -1.6357, (0, 7): 0.0052}
PRINTED_LIMITS = {"elevator_left": (-27, 22), "elevator_right": (-27, 22),
                  "stabilizer": (-12, 5), "rudder": (-27, 27), "aileron_left": (-27, 15),
                  "aileron_right": (-27, 15), "spoiler_left": (0, 55), "spoiler_right": (0, 55)}


def test_airliner_is_paper_1_as_printed() -> None:
    ac = airliner()
    assert ac.states == ("V", "alpha", "theta", "omega_z", "beta", "omega_x", "omega_y", "gamma")
    assert ac.surfaces == tuple(PRINTED_LIMITS)
    assert ac.A.shape == (8, 8) and ac.B.shape == (8, 8)
    for (i, j), v in PRINTED_A.items():
        assert ac.A[i, j] == v
    for (i, j), v in PRINTED_B.items():
        assert ac.B[i, j] == v
    for name, (lo, hi) in PRINTED_LIMITS.items():
        assert ac.limits_of(name) == (lo, hi)
    # structure printed in the paper: longitudinal/lateral blocks decoupled in A
    assert np.all(ac.A[:4, 4:] == 0) and np.all(ac.A[4:, :4] == 0)
    assert np.all(ac.B[7] == 0)
    assert ac.source and "2018" in ac.source
    assert np.array_equal(ac.C, np.eye(8)) and ac.outputs == ac.states


def test_arrays_are_read_only() -> None:
    ac = airliner()
    with pytest.raises(ValueError):
        ac.B[0, 0] = 1.0


def test_save_load_round_trip(tmp_path: Path) -> None:
    ac = Aircraft(A=[[-1.0, 0.5], [0.0, -2.0]], B=[[1.0, 0.0, 2.0], [0.0, 1.0, -1.0]],
                  C=[[1.0, 0.0]], states=["a", "b"], surfaces=["s1", "s2", "s3"],
                  outputs=["y"], lower_deg=[-10, -np.inf, 0], upper_deg=[10, 5, 30],
                  rate_limits_deg_s=[60, np.inf, 40], time_constants_s=[0.05, 0.0, 0.1],
                  name="toy", source="test")
    path = save_model(ac, tmp_path / "toy.toml")
    back = load_model(path)
    for attr in ("A", "B", "C", "D", "lower_deg", "upper_deg", "rate_limits_deg_s",
                 "time_constants_s"):
        np.testing.assert_array_equal(getattr(back, attr), getattr(ac, attr))
    assert (back.states, back.surfaces, back.outputs) == (ac.states, ac.surfaces, ac.outputs)
    assert (back.name, back.source) == ("toy", "test")


def test_airliner_round_trip(tmp_path: Path) -> None:
    ac = airliner()
    back = load_model(save_model(ac, tmp_path / "a.toml"))
    np.testing.assert_array_equal(back.A, ac.A)
    np.testing.assert_array_equal(back.B, ac.B)
    assert back.limits_deg[0].tolist() == ac.limits_deg[0].tolist()


def test_save_does_not_overwrite(tmp_path: Path) -> None:
    p = tmp_path / "m.toml"
    p.write_text("precious")
    with pytest.raises(ModelError, match="exists"):
        save_model(airliner(), p)
    assert p.read_text() == "precious"
    save_model(airliner(), p, overwrite=True)
    assert load_model(p).name == "airliner"


GOOD = """
name = "m"
states = ["a", "b"]
surfaces = ["s1", "s2"]
A = [[-1.0, 0.0], [0.0, -2.0]]
B = [[1.0, 0.0], [0.0, 1.0]]
[limits_deg]
s1 = [-10.0, 10.0]
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def test_good_file_loads(tmp_path: Path) -> None:
    ac = load_model(write(tmp_path, GOOD))
    assert ac.limits_of("s1") == (-10.0, 10.0)
    assert ac.limits_of("s2") == (-math.inf, math.inf)


@pytest.mark.parametrize(("text", "pattern"), [
    (GOOD.replace('A = [[-1.0, 0.0], [0.0, -2.0]]\n', ""), r"missing required field 'A'"),
    (GOOD.replace("B = [[1.0, 0.0], [0.0, 1.0]]", "B = [[1.0, 0.0]]"), r"B has shape \(1, 2\)"),
    (GOOD.replace("B = [[1.0, 0.0], [0.0, 1.0]]", "B = [[1.0, nan], [0.0, 1.0]]"),
     r"B has a non-finite entry nan at row 0, column 1"),
    (GOOD.replace("A = [[-1.0, 0.0], [0.0, -2.0]]", "A = [[-1.0, inf], [0.0, -2.0]]"),
     r"A has a non-finite entry inf"),
    (GOOD.replace("s1 = [-10.0, 10.0]", "s1 = [10.0, -10.0]"), r"lower 10 deg is not below"),
    (GOOD.replace("s1 = [-10.0, 10.0]", "s1 = [5.0, 5.0]"), r"not below upper"),
    (GOOD.replace('surfaces = ["s1", "s2"]', 'surfaces = ["s1", "s1"]'), r"duplicate name 's1'"),
    (GOOD.replace('states = ["a", "b"]', 'states = ["a", "a"]'), r"duplicate name 'a'"),
    (GOOD + "s9 = [-1.0, 1.0]\n", r"limits_deg.s9: unknown surface 's9'"),
    (GOOD.replace("s1 = [-10.0, 10.0]", "s1 = [-10.0]"), r"expected \[lower, upper\]"),
    (GOOD.replace('surfaces = ["s1", "s2"]', 'surfaces = ["s1"]'), r"B has shape \(2, 2\)|has 1"),
    (GOOD + "[rate_limits_deg_s]\ns1 = -3.0\n", r"rate limit .* expected > 0"),
    (GOOD.replace("name", "nmae", 1), r"unknown field\(s\) 'nmae'"),
    ("A = [[1.0", r"not a valid TOML file"),
])
def test_bad_files_are_clear(tmp_path: Path, text: str, pattern: str) -> None:
    p = write(tmp_path, text)
    with pytest.raises(ModelError, match=pattern) as info:
        load_model(p)
    assert str(p) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="not found"):
        load_model(tmp_path / "nope.toml")


def test_constructor_checks() -> None:
    with pytest.raises(ModelError, match="A must be square"):
        Aircraft(A=np.zeros((2, 3)), B=np.zeros((2, 1)))
    with pytest.raises(ModelError, match="excludes 0"):
        Aircraft(A=np.zeros((1, 1)), B=np.ones((1, 1)), lower_deg=[1.0], upper_deg=[5.0])
    with pytest.raises(ModelError, match="time constant"):
        Aircraft(A=np.zeros((1, 1)), B=np.ones((1, 1)), time_constants_s=[-1.0])


def test_statespace_conversion() -> None:
    sys = airliner().to_statespace()
    np.testing.assert_array_equal(sys.A, airliner().A)
    assert sys.ninputs == 8 and sys.noutputs == 8
    assert aeroftc.airliner().surface_index("rudder") == 3
    with pytest.raises(ModelError, match="known surfaces"):
        airliner().surface_index("canard")


def test_from_statespace_round_trip() -> None:
    ac = airliner()
    back = Aircraft.from_statespace(ac.to_statespace(), lower_deg=ac.lower_deg,
                                    upper_deg=ac.upper_deg)
    np.testing.assert_array_equal(back.B, ac.B)
    assert back.surfaces == ac.surfaces and back.states == ac.states
    assert back.limits_of("spoiler_left") == (0.0, 55.0)
    import control

    with pytest.raises(ModelError, match="discrete"):
        Aircraft.from_statespace(control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.1))


def test_airliner_is_parsed_once_and_each_call_is_its_own_model():
    """airliner() reads data/airliner.toml once (model._airliner_table, cached); the models
    built from it share no array with each other or with the table, which stays as parsed."""
    import copy
    import tomllib
    from importlib import resources

    from aeroftc.model import _airliner_table, airliner

    a, b = airliner(), airliner()
    ref = tomllib.loads(resources.files("aeroftc").joinpath("data/airliner.toml")
                        .read_text(encoding="utf-8"))
    assert _airliner_table() == ref
    snapshot = copy.deepcopy(_airliner_table())
    assert a.to_dict() == b.to_dict()
    for name in ("A", "B", "lower_deg", "upper_deg"):
        assert not np.shares_memory(getattr(a, name), getattr(b, name)), name
    assert _airliner_table() == snapshot
