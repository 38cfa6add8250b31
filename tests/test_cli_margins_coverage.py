"""`aeroftc margins` and `aeroftc coverage` through typer's CliRunner."""

from __future__ import annotations

import csv
import io
import json

import pytest
from typer.testing import CliRunner

import aeroftc
from aeroftc.cli import app

runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args))


def test_margins_table_and_json_match_the_library() -> None:
    res = run("margins")
    assert res.exit_code == 0, res.output
    assert "all at once" in res.stdout and "rudder" in res.stdout
    res = run("margins", "--json", "--at", "output")
    assert res.exit_code == 0
    obj = json.loads(res.stdout)
    lib = aeroftc.disk_margins(aeroftc.lateral_example(), at="output")
    assert obj["at"] == "output" and obj["stable"] is True
    assert obj["multiloop"]["alpha"] == pytest.approx(lib.multiloop.alpha, rel=1e-9)
    assert len(obj["loop_at_a_time"]) == 4


def test_margins_loop_file(tmp_path) -> None:
    path = tmp_path / "loop.toml"
    aeroftc.save_loop(aeroftc.lateral_example(R_rudder=2.0), path)
    res = run("margins", "--loop", str(path), "--json")
    assert res.exit_code == 0, res.output
    lib = aeroftc.disk_margins(aeroftc.lateral_example(R_rudder=2.0))
    assert json.loads(res.stdout)["multiloop"]["alpha"] == pytest.approx(lib.multiloop.alpha,
                                                                         rel=1e-9)


@pytest.mark.parametrize("args, text", [
    (("margins", "--at", "middle"), "at is"),
    (("margins", "--loop", "missing.toml"), "missing.toml"),
    (("coverage", "--max-failures", "9"), "max_failures"),
    (("coverage", "--value", "colour"), "--value"),
])
def test_bad_input_one_line_no_traceback(args, text) -> None:
    res = run(*args)
    assert res.exit_code == 2
    assert text in res.output and "Traceback" not in res.output


def test_coverage_csv_plot_json(tmp_path) -> None:
    c, p = tmp_path / "cov.csv", tmp_path / "cov.png"
    res = run("coverage", "--eps-max-rel", "0.25", "--csv", str(c), "--plot", str(p),
              "--value", "mu", "--json")
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["summary"]["1_sets"] == 8 and obj["summary"]["2_sets"] == 28
    assert obj["summary"]["1_compensable"] == 7            # all but the rudder
    assert obj["written"] == {"csv": str(c), "plot": str(p)}
    rows = list(csv.DictReader(io.StringIO(c.read_text())))
    assert len(rows) == 36
    assert p.stat().st_size > 1000
    # never overwrite without --overwrite
    res = run("coverage", "--csv", str(c))
    assert res.exit_code == 2 and "--overwrite" in res.output
    res = run("coverage", "--csv", str(c), "--max-failures", "1", "--overwrite")
    assert res.exit_code == 0
    assert len(c.read_text().splitlines()) == 1 + 8


def test_coverage_table() -> None:
    res = run("coverage", "--max-failures", "1", "--eps-max-rel", "0.25")
    assert res.exit_code == 0, res.output
    assert "stabilizer" in res.stdout and "7/8 compensable" in res.stdout


def test_coverage_with_law_reports_closed_loops() -> None:
    res = run("coverage", "--max-failures", "1", "--eps-max-rel", "0.25", "--with-controller",
              "--json")
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["summary"]["1_stable"] == 7
    rudder = next(s for s in obj["sets"] if s["failed"] == ["rudder"])
    assert rudder["stable"] is None and rudder["disk_margin"] is None
    stab = next(s for s in obj["sets"] if s["failed"] == ["stabilizer"])
    # the reconfigured law restores the healthy lateral loops, which set the margin: the
    # multiloop disk margin of paper 2's lateral loop computed alone (issue 17: the coupled
    # lateral law; the diagonal one gave 1.0615)
    ref = aeroftc.disk_margins(aeroftc.lateral_example()).multiloop.alpha
    assert stab["stable"] is True and stab["disk_margin"] == pytest.approx(ref, abs=1e-3)


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_coverage_max_memory_must_be_positive(value: str) -> None:
    res = run("coverage", "--max-memory", value)
    assert res.exit_code == 2
    assert res.stderr.count("\n") == 1 and "--max-memory" in res.stderr
    assert "positive number of GiB" in res.stderr


def test_coverage_max_memory_refuses_before_work_and_names_the_option() -> None:
    """All 255 sets need about 0.4 MiB (coverage_memory): refused under 1e-4 GiB, run above."""
    from aeroftc.coverage import coverage_memory

    need = coverage_memory(255, 8, 8)
    small, big = need / 2 / 2**30, need * 2 / 2**30
    res = run("coverage", "--max-failures", "8", "--max-memory", f"{small!r}")
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert "255 failure sets" in res.stderr and "--max-memory" in res.stderr
    res = run("coverage", "--max-failures", "8", "--max-memory", f"{big!r}", "--json")
    assert res.exit_code == 0, res.output
    assert len(json.loads(res.stdout)["sets"]) == 255


def test_coverage_reports_progress_without_a_controller(monkeypatch: pytest.MonkeyPatch) -> None:
    """The command passes progress= (and max_memory in bytes) with or without a controller."""
    import sys

    mod = sys.modules["aeroftc.coverage"]
    real, seen, kws = mod.coverage, [], {}

    def spy(*args: object, **kw: object):  # type: ignore[no-untyped-def]
        kws.update(kw)
        user = kw["progress"]

        def both(done: int, total: int) -> None:
            seen.append((done, total))
            user(done, total)  # type: ignore[operator]

        return real(*args, **{**kw, "progress": both})

    monkeypatch.setattr(mod, "coverage", spy)
    res = run("coverage", "--max-failures", "2", "--max-memory", "0.5")
    assert res.exit_code == 0, res.output
    assert seen and seen[-1] == (36, 36) and kws["controller"] is None
    assert kws["max_memory"] == 0.5 * 2**30


def test_coverage_progress_bar_on_a_terminal_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """On a terminal the bar shows the failure sets, then the loops; on a pipe stderr stays
    empty (rich's transient bar would leave a blank line there)."""
    import io

    from rich.console import Console

    from aeroftc import cli

    res = run("coverage", "--max-failures", "1")
    assert res.exit_code == 0 and res.stderr == ""
    buf = io.StringIO()
    monkeypatch.setattr(cli, "stderr", Console(file=buf, force_terminal=True, width=100))
    res = run("coverage", "--max-failures", "1", "--with-controller")
    assert res.exit_code == 0, res.output
    assert "reconfiguring the failure sets" in buf.getvalue()
    assert "closing the loops" in buf.getvalue()
