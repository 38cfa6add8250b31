"""Interrupted writes never destroy a report or a file (issue 12).

A writer is killed with SIGKILL at random moments while it rewrites a report directory or a
model file over and over; after every kill the path must hold one complete version (the
old or the new one, byte for byte), and the next write must clean up what the killed one
left beside it.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import aeroftc
from aeroftc import _io
from aeroftc import report as report_mod
from aeroftc.model import load_model, model_from_dict, save_model
from aeroftc.report._write import check_output_dir

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork and SIGKILL")


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def dead_pid() -> int:
    """The id of a process that has exited (a killed writer's leftovers carry such a pid)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def run_and_kill(work: callable, delay: float, env: dict[str, str] | None = None) -> None:
    """Fork a child that runs ``work()`` forever; SIGKILL it after ``delay`` seconds."""
    pid = os.fork()
    if pid == 0:  # child: never returns
        try:
            os.environ.update(env or {})
            while True:
                work()
        finally:
            os._exit(1)
    time.sleep(delay)
    os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL


@pytest.fixture
def small_report(monkeypatch: pytest.MonkeyPatch) -> report_mod.Report:
    monkeypatch.setattr(report_mod, "SECTIONS", tuple(s for s in report_mod.SECTIONS
                                                      if s.id in ("model", "reconfiguration")))
    monkeypatch.setattr(report_mod, "_figure_bytes",
                        lambda fig, fmt: b"\x89PNG\r\n\x1a\n" * 2000 if fmt == "png"
                        else b"<svg/>" * 2000)
    return report_mod.build_report()


@pytest.mark.parametrize("mode", ["exchange", "fallback"])
def test_sigkill_during_report_rewrite(tmp_path: Path, small_report: report_mod.Report,
                                       mode: str) -> None:
    """With the atomic exchange the path is complete at every kill; with the two-rename
    fallback it is complete after the next run's recovery."""
    if mode == "exchange" and not _io.exchange(tmp_path, tmp_path):
        pytest.skip("this system has no atomic directory exchange")
    out = tmp_path / "r"
    report_mod.write_report(small_report, out)
    reference = snapshot(out)
    assert len(reference) >= 5 and "report.json" in reference
    env = {"AEROFTC_NO_RENAME_EXCHANGE": "1"} if mode == "fallback" else {}
    rng = random.Random(12)
    left_behind = 0
    for _ in range(8):
        run_and_kill(lambda: report_mod.write_report(small_report, out, overwrite=True),
                     rng.uniform(0.0, 0.25), env)
        others = sorted(p.name for p in tmp_path.iterdir() if p.name != "r")
        left_behind += bool(others)
        if mode == "exchange":
            assert snapshot(out) == reference, "the report path must be complete at any kill"
        check_output_dir(out, overwrite=True)     # what the next run does first
        assert snapshot(out) == reference
        assert sorted(p.name for p in tmp_path.iterdir()) == ["r"], others
        json.loads((out / "report.json").read_text())
    # the kills did land while a write was under way (a temporary sibling existed)
    assert left_behind > 0


def test_kill_between_the_fallback_renames_is_recovered(tmp_path: Path,
                                                        small_report: report_mod.Report) -> None:
    """The one window of the fallback: the old report renamed aside, the new not yet in place.
    The next run puts the complete old report back (and deletes the half-built new one)."""
    out = tmp_path / "r"
    report_mod.write_report(small_report, out)
    reference = snapshot(out)
    pid = dead_pid()
    os.rename(out, tmp_path / f".r.aeroftc-old-{pid}-abc")
    stage = tmp_path / f".r.aeroftc-tmp-{pid}-def"
    stage.mkdir()
    (stage / "index.html").write_text("<html>half")
    check_output_dir(out, overwrite=True)
    assert snapshot(out) == reference
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_leftovers_of_a_live_writer_are_kept(tmp_path: Path) -> None:
    """Only a dead process's leftovers are removed: a concurrent writer is not disturbed."""
    mine = tmp_path / f".m.toml.aeroftc-tmp-{os.getpid()}-x.toml"
    mine.write_text("in progress")
    gone = tmp_path / f".m.toml.aeroftc-tmp-{dead_pid()}-y.toml"
    gone.write_text("left by a killed run")
    save_model(aeroftc.airliner(), tmp_path / "m.toml")
    assert mine.exists() and not gone.exists()


def test_sigkill_during_save_model(tmp_path: Path) -> None:
    """Two different models saved in turn over one path; kill at random: one of the two."""
    a = aeroftc.airliner()
    d = a.to_dict()
    d["name"] = "variant"
    d["B"] = (a.B * 1.5).tolist()
    b = model_from_dict(d)
    path = tmp_path / "m.toml"
    save_model(a, path)
    versions = [path.read_bytes()]
    save_model(b, path, overwrite=True)
    versions.append(path.read_bytes())
    assert versions[0] != versions[1]
    models = [a, b]
    turn = [0]

    def work() -> None:
        turn[0] ^= 1
        save_model(models[turn[0]], path, overwrite=True)

    rng = random.Random(7)
    for _ in range(15):
        run_and_kill(work, rng.uniform(0.0, 0.1))
        assert path.read_bytes() in versions
        load_model(path)
    save_model(a, path, overwrite=True)                 # the next write cleans up
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.toml"]


def test_new_file_never_replaces_one_that_appeared(tmp_path: Path) -> None:
    """Without overwrite, a file created after the check is not replaced (hard link)."""
    path = tmp_path / "x.csv"

    def late(tmp: str) -> None:
        path.write_text("the user's")
        Path(tmp).write_text("ours")

    with pytest.raises(aeroftc.AeroftcError, match="exists"):
        _io.write_atomic(path, late)
    assert path.read_text() == "the user's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.csv"]


def test_saved_files_are_readable_by_others(tmp_path: Path) -> None:
    """A temporary file is private (0600); the saved one gets the usual mode (umask)."""
    mask = os.umask(0o022)
    try:
        p = save_model(aeroftc.airliner(), tmp_path / "m.toml")
    finally:
        os.umask(mask)
    assert p.stat().st_mode & 0o777 == 0o644


SCRIPT = """
import sys
import aeroftc.report as r
r.SECTIONS = tuple(s for s in r.SECTIONS if s.id in ("model", "reconfiguration"))
from aeroftc.cli import app
print("ready", flush=True)
app(["demo", "--out", sys.argv[1], "--force"])
"""


def test_sigkill_during_demo_force(tmp_path: Path) -> None:
    """The real ``aeroftc demo --force`` (two sections, real figures), killed at random."""
    out = tmp_path / "r"
    env = {**os.environ, "PYTHONPATH": str(Path(aeroftc.__file__).parents[1]),
           "OPENBLAS_NUM_THREADS": "1"}
    rng = random.Random(3)

    def start() -> subprocess.Popen[bytes]:
        p = subprocess.Popen([sys.executable, "-c", SCRIPT, str(out)], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        assert p.stdout is not None
        p.stdout.readline()                              # imported, about to run
        return p

    p = start()                                          # the first report
    t0 = time.perf_counter()
    p.communicate(timeout=120)
    full = time.perf_counter() - t0                      # the run after the imports
    assert p.returncode == 0
    reference = set(snapshot(out))
    assert {"index.html", "report.json"} <= reference
    for _ in range(3):
        p = start()
        time.sleep(rng.uniform(0.3, 1.0) * full)         # the later part: writing
        p.kill()
        p.wait()
        p.stdout.close()  # type: ignore[union-attr]
        assert set(snapshot(out)) == reference           # complete, without any recovery
        json.loads((out / "report.json").read_text())
        assert (out / "index.html").read_text().rstrip().endswith("</html>")
    check_output_dir(out, overwrite=True)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r"]
