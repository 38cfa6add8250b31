"""The `aeroftc reconfigure` command through typer's CliRunner."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import aeroftc
from aeroftc.cli import app

runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args))


def test_table() -> None:
    res = run("reconfigure", "--fail", "stabilizer")
    assert res.exit_code == 0, res.output
    assert "2.5912" in res.stdout and "15.392" in res.stdout and "selected" in res.stdout


def test_json_is_one_object_matching_the_library() -> None:
    res = run("reconfigure", "--fail", "stabilizer", "--json")
    assert res.exit_code == 0
    obj = json.loads(res.stdout)                       # exactly one JSON document
    for key in ("model", "failed", "rank", "mu_max", "steps", "selected", "reason"):
        assert key in obj
    rec = aeroftc.reconfigure(aeroftc.airliner(), "stabilizer")
    assert obj["failed"] == ["stabilizer"] and obj["rank"] == rec.rank == 6
    assert obj["selected"] == rec.selected.xi
    for s_json, s in zip(obj["steps"], rec.steps, strict=True):
        assert set(s_json) >= {"xi", "mu", "eps", "admissible", "worst_case_ratio", "H"}
        assert s_json["mu"] == s.mu and s_json["eps"] == s.eps
        np.testing.assert_array_equal(s_json["H"], s.H)
        assert s_json["worst_case_ratio"] == (
            None if not np.isfinite(s.worst_case.worst_ratio) else s.worst_case.worst_ratio)


def test_options(tmp_path: Path) -> None:
    res = run("reconfigure", "--fail", "stabilizer", "--mu-max", "13", "--json")
    assert json.loads(res.stdout)["selected"] == 2
    res = run("reconfigure", "--fail", "stabilizer", "--eps-max", "0.01", "--json")
    obj = json.loads(res.stdout)
    assert obj["selected"] is None and "not compensable" in obj["reason"]
    p = aeroftc.save_model(aeroftc.airliner(), tmp_path / "m.toml")
    res = run("reconfigure", "--model", str(p), "--fail", "rudder@0.5,stabilizer", "--json")
    assert res.exit_code == 0
    assert json.loads(res.stdout)["effectiveness"][3] == 0.5


@pytest.mark.parametrize(("args", "pattern"), [
    (["--fail", "canard"], "unknown surface 'canard'"),
    (["--fail", "stabilizer,stabilizer"], "named twice"),
    (["--fail", "rudder@x"], "not a number"),
    (["--fail", "rudder@2"], "in [0, 1]"),
    (["--fail", ","], "names no surface"),
    (["--fail", "stabilizer", "--model", "/nonexistent/m.toml"], "not found"),
    (["--fail", "stabilizer", "--mu-max", "-3"], "mu_max"),
])
def test_errors_are_one_line_no_traceback(args: list[str], pattern: str) -> None:
    res = run("reconfigure", *args)
    assert res.exit_code == 2
    assert pattern in res.stderr
    assert "Traceback" not in res.output and len(res.stderr.strip().splitlines()) == 1
    assert res.stdout == ""


def test_bad_model_file(tmp_path: Path) -> None:
    p = tmp_path / "m.toml"
    p.write_text("A = 3\n")
    res = run("reconfigure", "--model", str(p), "--fail", "x")
    assert res.exit_code == 2 and str(p) in res.stderr and "Traceback" not in res.output


def test_help() -> None:
    res = run("reconfigure", "--help")
    assert res.exit_code == 0 and "--fail" in res.stdout


def test_demo_svg_writes_every_figure_as_svg_too(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """``aeroftc demo --svg`` is ``write_report(svg=True)``: one SVG beside each PNG."""
    from aeroftc import report as report_mod

    monkeypatch.setattr(report_mod, "SECTIONS", tuple(
        s for s in report_mod.SECTIONS if s.id in ("model", "reconfiguration")))
    for flag, out in (([], tmp_path / "png"), (["--svg"], tmp_path / "svg")):
        res = run("demo", "--out", str(out), *flag)
        assert res.exit_code == 0, res.output
        pngs = sorted(p.stem for p in (out / "figures").glob("*.png"))
        svgs = sorted(p.stem for p in (out / "figures").glob("*.svg"))
        assert pngs
        assert svgs == (pngs if flag else [])
        for p in (out / "figures").glob("*.svg"):
            assert p.read_text()[:200].lstrip().startswith("<?xml") and "<svg" in p.read_text()
