"""Failure specifications: names, indices, mappings, effectiveness vectors; bad input."""

from __future__ import annotations

import numpy as np
import pytest

from aeroftc import FailureError, parse_failures

S = ("a", "b", "c", "d")


@pytest.mark.parametrize(("spec", "f"), [
    ("b", [1, 0, 1, 1]),
    ("b, d", [1, 0, 1, 0]),
    (["a", 2], [0, 1, 0, 1]),
    (3, [1, 1, 1, 0]),
    ({"c": 0.25, "a": 0}, [0, 1, 0.25, 1]),
    (np.array([1.0, 0.5, 1.0, 0.0]), [1, 0.5, 1, 0]),
    ([1.0, 1, 0.0, 1], [1, 1, 0, 1]),                  # any float: an effectiveness vector
    (np.array([3, 1]), [1, 0, 1, 0]),                  # an integer array: indices
    (None, [1, 1, 1, 1]),
    ([], [1, 1, 1, 1]),
])
def test_specs(spec: object, f: list[float]) -> None:
    fail = parse_failures(spec, S)
    np.testing.assert_array_equal(fail.effectiveness, f)
    np.testing.assert_array_equal(np.diag(fail.F), f)


def test_label_and_lost() -> None:
    fail = parse_failures({"b": 0, "c": 0.5}, S)
    assert fail.label() == "b,c@0.5"
    assert fail.failed == ("b", "c")
    assert fail.lost.tolist() == [False, True, False, False]


@pytest.mark.parametrize(("spec", "pattern"), [
    ("z", r"unknown surface 'z'; known surfaces: a, b, c, d"),
    (["a", "a"], r"named twice"),
    (["a", 0], r"named twice"),
    (7, r"index 7 is out of range; expected 0..3"),
    ({"a": 1.5}, r"expected a number in \[0, 1\]"),
    ({"a": float("nan")}, r"expected a number in \[0, 1\]"),
    (np.array([1.0, -0.1, 1.0, 1.0]), r"effectiveness of 'b' is -0.1"),
    (np.array([1.0, 1.0]), r"shape \(2,\); expected \(4,\)"),
    ("a,b,c,d", r"every surface has failed"),
    (np.zeros(4), r"every surface has failed"),
    (",", r"names no surface"),
    (True, r"boolean"),
    ({"a": "half"}, r"effectiveness of 'a' is 'half'"),
    ([1, 1, 0, 1], r"named twice.*give floats"),
    (object(), r"cannot read"),
])
def test_bad_specs(spec: object, pattern: str) -> None:
    with pytest.raises(FailureError, match=pattern) as info:
        parse_failures(spec, S)
    assert isinstance(info.value, ValueError)
