"""The report built by two processes is the report built by one, figure bytes included.

``build_report`` forks a child that builds the costliest sections (``SectionSpec.cost``)
while this process builds the others; with ``_draw=True`` (``aeroftc demo``) each process
also renders its figures as it goes.  These tests run a few cheap sections, plus a spy
section that records which process built it, serially (``AEROFTC_RENDER_WORKERS=1``) and
forked (``=2``), and compare everything but the timings.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import pytest

from aeroftc import report as report_mod

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")

CHEAP = ("model", "reconfiguration", "front", "coverage")


def _spy(inp: object) -> report_mod.Section:
    from aeroftc.plots import new_figure

    fig, ax = new_figure(figsize=(2.0, 1.5))
    ax.plot([0, 1, 2], [0, 1, 4])
    return report_mod.Section(id="spy", title="Spy", summary="spy",
                              figures=(report_mod.ReportFigure("f", "a figure", fig),),
                              data={"pid": os.getpid()})


def _sleepy(inp: object) -> report_mod.Section:
    import time

    time.sleep(0.2)
    return report_mod.Section(id="sleepy", title="Sleepy", summary="slept")


def _sections(monkeypatch: pytest.MonkeyPatch, build: Any = _spy) -> None:
    """The cheap sections, the spy (the costliest: the child's first) and a slow one."""
    specs = [s for s in report_mod.SECTIONS if s.id in CHEAP]
    specs.insert(1, report_mod.SectionSpec("spy", "Spy", build, cost=100.0))
    specs.append(report_mod.SectionSpec("sleepy", "Sleepy", _sleepy, cost=0.0))
    monkeypatch.setattr(report_mod, "SECTIONS", tuple(specs))


def _untimed(obj: Any) -> Any:
    """report.json without what depends on the clock (timings, the creation time, the pid)."""
    if isinstance(obj, dict):
        return {k: _untimed(v) for k, v in obj.items()
                if k not in ("seconds", "created_utc", "pid")}
    if isinstance(obj, list):
        return [_untimed(v) for v in obj]
    return obj


def _build(monkeypatch: pytest.MonkeyPatch, workers: str, **kw: Any) -> report_mod.Report:
    monkeypatch.setenv("AEROFTC_RENDER_WORKERS", workers)
    return report_mod.build_report(**kw)


def test_forked_build_gives_the_serial_report_and_figures(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    _sections(monkeypatch)
    events: list[tuple[str, str]] = []
    serial = _build(monkeypatch, "1", _draw=True)
    forked = _build(monkeypatch, "2", _draw=True, on_step=lambda e, s, sec: events.append(
        (e, s.id)))
    plain = _build(monkeypatch, "1")  # drawn by write_report, not while building
    assert serial.section("spy").data["pid"] == os.getpid()
    assert forked.section("spy").data["pid"] != os.getpid()  # the child built it
    assert [s.id for s in forked.sections] == [s.id for s in serial.sections]
    assert _untimed(forked.to_dict()) == _untimed(serial.to_dict()) == _untimed(plain.to_dict())
    # every section announced once, start before done, in this process
    ids = [s.id for s in serial.sections]
    assert sorted(events) == sorted([("start", i) for i in ids] + [("done", i) for i in ids])
    assert all(events.index(("start", i)) < events.index(("done", i)) for i in ids)
    files = {}
    for name, rep in (("serial", serial), ("forked", forked), ("plain", plain)):
        out = report_mod.write_report(rep, tmp_path / name)
        folder = out.directory / "figures"
        files[name] = {p.name: p.read_bytes() for p in sorted(folder.iterdir())}
    assert set(files["serial"]) == {"spy_f.png", "reconfiguration_power_error.png",
                                    "front_front.png", "coverage_heatmap.png"}
    assert files["serial"] == files["forked"] == files["plain"]


def test_a_failing_build_child_is_replaced(monkeypatch: pytest.MonkeyPatch) -> None:
    """The child's builder crashes (only there): this process builds the child's share."""
    parent = os.getpid()

    def flaky(inp: object) -> report_mod.Section:
        if os.getpid() != parent:
            raise RuntimeError("crashed in the child")
        return _spy(inp)

    _sections(monkeypatch, build=flaky)
    rep = _build(monkeypatch, "2", _draw=True)
    assert rep.section("spy").data["pid"] == parent
    assert [s.id for s in rep.sections] == ["model", "spy", "reconfiguration", "front",
                                            "coverage", "sleepy"]


def test_a_builder_error_is_raised_here_as_in_a_serial_build(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(inp: object) -> report_mod.Section:
        raise RuntimeError("a bug in a section builder")

    _sections(monkeypatch, build=broken)
    for workers in ("1", "2"):
        with pytest.raises(RuntimeError, match="a bug in a section builder"):
            _build(monkeypatch, workers)


def test_the_childs_warnings_are_raised_here(monkeypatch: pytest.MonkeyPatch) -> None:
    def warns(inp: object) -> report_mod.Section:
        warnings.warn(f"careful (built in {os.getpid()})", UserWarning, stacklevel=1)
        return _spy(inp)

    _sections(monkeypatch, build=warns)
    with pytest.warns(UserWarning, match="careful") as got:
        rep = _build(monkeypatch, "2")
    assert rep.section("spy").data["pid"] != os.getpid()
    assert any(f"built in {rep.section('spy').data['pid']}" in str(w.message) for w in got)


def test_the_queue_hands_out_every_section_once() -> None:
    import tempfile

    from aeroftc.report._build import _Queue

    with tempfile.TemporaryFile() as f:
        q = _Queue(4, f.fileno())
        assert [q.take() for _ in range(5)] == [1, 2, 3, None, None]  # 0 is the child's


def test_no_fork_when_turned_off_or_too_few_sections(monkeypatch: pytest.MonkeyPatch) -> None:
    from aeroftc.report._build import _forks

    specs = list(report_mod.SECTIONS)
    monkeypatch.setenv("AEROFTC_RENDER_WORKERS", "1")
    assert not _forks(specs)
    monkeypatch.setenv("AEROFTC_RENDER_WORKERS", "2")
    assert _forks(specs) and not _forks(specs[:1])


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_repeated_section_id_is_built_twice(monkeypatch: pytest.MonkeyPatch,
                                              workers: str) -> None:
    """A user's list may name two sections alike: both are built, in the list's order."""
    _sections(monkeypatch)
    specs = list(report_mod.SECTIONS)
    specs.append(report_mod.SectionSpec("spy", "Spy again", _spy, cost=50.0))
    monkeypatch.setattr(report_mod, "SECTIONS", tuple(specs))
    rep = _build(monkeypatch, workers)
    assert [s.id for s in rep.sections] == ["model", "spy", "reconfiguration", "front",
                                            "coverage", "sleepy", "spy"]
    assert [s.title for s in rep.sections if s.id == "spy"] == ["Spy", "Spy"]


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork only")
def test_a_hung_child_is_killed_after_its_timeout_and_reaped() -> None:
    # the parent waited for the child with a blocking waitpid: a child stuck (e.g. on a lock
    # inherited at the fork) hung the demo for ever (review); now it is killed and None
    # tells the caller to build the child's sections itself
    import time

    from aeroftc.report import _build

    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        time.sleep(60)
        os._exit(0)
    t0 = time.perf_counter()
    assert _build._child_result(pid, "/nonexistent", 0.3) is None
    assert time.perf_counter() - t0 < 10
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)   # reaped: no zombie left


def test_texts_made_while_building_are_the_texts_written_after(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With ``_draw=True`` each process also writes its sections' report.json member and
    CSV text as it builds them (the child's come back with its sections): the files are
    those the same report gives when everything is written afterwards, byte for byte."""
    import json

    from aeroftc.report._render import _json_text

    _sections(monkeypatch)
    forked = _build(monkeypatch, "2", _draw=True)
    texts = forked._drawn_texts  # type: ignore[attr-defined]  # set by build_report(_draw=True)
    assert len(texts) == len(forked.sections) and all(t is not None for t in texts)
    assert forked.section("spy").data["pid"] != os.getpid()   # one came from the child
    pre = report_mod.write_report(forked, tmp_path / "pre")
    object.__setattr__(forked, "_drawn_texts", None)          # written here, from the report
    post = report_mod.write_report(forked, tmp_path / "post")
    assert pre.json.read_bytes() == post.json.read_bytes()
    assert pre.json.read_text() == _json_text(forked.to_dict()) + "\n"
    assert json.loads(pre.json.read_text()) == forked.to_dict()
    assert [p.name for p in pre.csv] == [p.name for p in post.csv] and pre.csv
    for a, b in zip(pre.csv, post.csv, strict=True):
        assert a.read_bytes() == b.read_bytes()
