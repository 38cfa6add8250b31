"""`aeroftc reconfigure --method tsvd|front|within-limits [--envelope X]` through CliRunner."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import aeroftc
from aeroftc.cli import app

runner = CliRunner()
PAPER_KEYS = ("model", "surfaces", "failed", "effectiveness", "rank", "rank_tol",
              "singular_values", "mu_max", "eps_max", "steps", "selected", "reason")


def run(*args: str):
    return runner.invoke(app, list(args))


def test_tsvd_is_the_default_and_keeps_its_keys() -> None:
    plain = json.loads(run("reconfigure", "--fail", "stabilizer", "--json").stdout)
    tsvd = json.loads(run("reconfigure", "--fail", "stabilizer", "--json",
                          "--method", "tsvd").stdout)
    assert plain == tsvd
    assert set(PAPER_KEYS) <= set(tsvd) and tsvd["method"] == "tsvd" and "law" not in tsvd


def test_front_json_matches_the_library() -> None:
    res = run("reconfigure", "--fail", "stabilizer", "--json", "--method", "front",
              "--mu-max", "2.5912")
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert set(PAPER_KEYS) <= set(obj) and obj["method"] == "front"
    law = aeroftc.pareto_front(aeroftc.airliner(), "stabilizer").at_power(2.5912)
    assert obj["law"]["mu"] == pytest.approx(2.5912, rel=1e-12)
    assert obj["law"]["eps"] == law.eps and obj["law"]["lam"] == law.lam
    np.testing.assert_array_equal(obj["law"]["H"], law.H)
    # the front is at or below the paper's law of the same power (ξ = 3, ε = 0.1099)
    assert obj["law"]["eps"] <= obj["steps"][obj["selected"]]["eps"]


def test_within_limits_json_matches_the_library() -> None:
    res = run("reconfigure", "--fail", "stabilizer", "--json", "--method", "within-limits",
              "--envelope", "0.25", "--failed-envelope", "1")
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    ac = aeroftc.airliner()
    env = aeroftc.failure_envelope(ac, "stabilizer", 0.25)
    law = aeroftc.reconfigure_within_limits(ac, "stabilizer", envelope=env)
    assert obj["method"] == "within-limits" and obj["law"]["within_limits"] is True
    assert obj["law"]["eps"] == law.eps and obj["law"]["solver"] == law.solver
    np.testing.assert_array_equal(obj["law"]["envelope_lower"], env[0])
    # the envelope also drives the paper-1 steps' worst-case check
    rec = aeroftc.reconfigure(ac, "stabilizer", envelope=env)
    assert obj["steps"][3]["worst_case_ratio"] == (
        rec.steps[3].worst_case.worst_ratio if np.isfinite(rec.steps[3].worst_case.worst_ratio)
        else None)


@pytest.mark.parametrize("method", ["front", "within-limits"])
def test_table_output(method: str) -> None:
    res = run("reconfigure", "--fail", "stabilizer", "--method", method, "--envelope", "0.5")
    assert res.exit_code == 0, res.output
    assert f"H ({method})" in res.stdout and "ε =" in res.stdout


def test_bad_method_and_envelope() -> None:
    res = run("reconfigure", "--fail", "stabilizer", "--method", "magic")
    assert res.exit_code == 2 and "--method 'magic' is unknown" in res.stderr
    assert "Traceback" not in res.output
    res = run("reconfigure", "--fail", "stabilizer", "--method", "within-limits",
              "--envelope", "-1")
    assert res.exit_code == 2 and "envelope" in res.stderr
