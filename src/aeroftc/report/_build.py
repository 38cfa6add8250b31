"""Building the report: run the section builders of :data:`aeroftc.report.SECTIONS`."""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import pickle
import signal
import struct
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

from ..errors import AeroftcError, ReportError, type_error
from ..failures import parse_failures
from ..model import Aircraft, airliner

if TYPE_CHECKING:
    from ..loop import Loop
from ._model import DemoInput, Report, Section, SectionSpec
from ._render import _face, _section_texts

# --------------------------------------------------------------------------------------------
# Building
# --------------------------------------------------------------------------------------------


def _default_loop() -> Loop | None:
    """The built-in lateral loop of paper 2 (None while :mod:`aeroftc.loop` is absent)."""
    try:
        from ..loop import lateral_example
    except ImportError:
        return None
    return lateral_example()


def _call_on_step(on_step: Callable[..., None], event: str, spec: SectionSpec,
                  section: Section | None) -> None:
    """The user's progress callback; its own failure is reported as such, with the call."""
    try:
        on_step(event, spec, section)
    except AeroftcError:
        raise
    except Exception as exc:  # noqa: BLE001 - the user's code: say which call failed
        raise ReportError(f"the on_step callback raised {type(exc).__name__}: {exc} (called as "
                          f"on_step({event!r}, <section {spec.id!r}>, ...)); fix the callback or "
                          "pass on_step=None") from exc


def build_report(
    aircraft: Aircraft | None = None,
    failed: object = "stabilizer",
    loop: Loop | None = None,
    *,
    only: Iterable[str] | None = None,
    on_step: Callable[[str, SectionSpec, Section | None], None] | None = None,
    _draw: bool = False,
) -> Report:
    """Run every section builder and collect the report.

    Parameters
    ----------
    aircraft : Aircraft, optional
        The model; default the built-in airliner of paper 1 (then the papers' values are shown
        beside ours and the built-in lateral loop of paper 2 is used when ``loop`` is None).
    failed : object
        The failure set (see :func:`aeroftc.parse_failures`); default ``"stabilizer"``.
    loop : Loop, optional
        The feedback loop for the stability sections.  For a user's ``aircraft`` without a
        loop, those sections are skipped with a note.
    only : iterable of str, optional
        Section ids to build (default all of :data:`SECTIONS`).
    on_step : callable, optional
        ``on_step("start", spec, None)`` before and ``on_step("done", spec, section)`` after
        each section (the CLI's progress display).

    Returns
    -------
    Report

    Notes
    -----
    ``_draw=True`` (private, for ``aeroftc demo``, which writes the report at once): each
    process also renders its sections' figures as PNG as soon as they are built, and
    :func:`write_report` uses those bytes instead of drawing the figures again.  Only for
    a caller that does not change the figures in between.
    """
    from .. import __version__

    SECTIONS = _face().SECTIONS  # the package's list (replaceable)
    t0 = time.perf_counter()
    builtin = aircraft is None
    ac = airliner() if aircraft is None else aircraft
    if not isinstance(ac, Aircraft):
        from ..errors import ModelError

        raise ModelError(f"aircraft is a {type(ac).__name__}; expected an aeroftc.Aircraft "
                         "(e.g. aeroftc.load_model('my.toml')) or None for the built-in airliner")
    # resolve the failure early: a bad name is an error before any section runs
    failure = parse_failures(failed, ac.surfaces)
    default_loop = loop is None and builtin
    if default_loop:
        loop = _default_loop()
    inp = DemoInput(aircraft=ac, failed=failed, loop=loop, builtin=builtin,
                    default_loop=default_loop and loop is not None)
    ids = ", ".join(s.id for s in SECTIONS)
    if only is not None and (isinstance(only, str | bytes | Mapping) or not isinstance(
            only, Iterable) or not all(isinstance(s, str) for s in only)):
        raise type_error(ReportError)(f"only is {only!r:.80}; expected None or a list of "
                                      f"section names from: {ids}")
    if on_step is not None and not callable(on_step):
        raise type_error(ReportError)(f"on_step is a {type(on_step).__name__}; expected None or "
                                      "a callable on_step(event, spec, section)")
    wanted = None if only is None else set(only)
    if wanted is not None:
        unknown = wanted - {s.id for s in SECTIONS}
        if unknown:
            raise ReportError(f"unknown section(s) {sorted(unknown)}; sections: {ids}")
    todo = [spec for spec in SECTIONS if wanted is None or spec.id in wanted]
    sections, pngs, texts = _build_sections(todo, inp, on_step, draw=bool(_draw))
    loop_name = None if inp.loop is None else getattr(inp.loop, "name", None) or type(
        inp.loop).__name__
    rep = Report(
        title=f"aeroftc report: {ac.name}, failed {failure.label()}",
        model=ac.name, failed=failure.label(), builtin=builtin,
        loop=None if loop_name is None else str(loop_name), sections=tuple(sections),
        created_utc=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        version=__version__, seconds=time.perf_counter() - t0)
    if _draw:  # not a field: the drawn bytes are no part of the report's value
        object.__setattr__(rep, "_drawn_pngs", pngs)
        object.__setattr__(rep, "_drawn_texts", texts)
    return rep


def _build_one(spec: SectionSpec, inp: DemoInput) -> Section:
    """One section: built, or skipped with the reason; its wall time recorded."""
    t = time.perf_counter()
    if spec.needs_loop and inp.loop is None:
        sec = Section(id=spec.id, title=spec.title, skipped=(
            "no feedback loop was given: pass --loop FILE (or loop=...) to analyse the "
            "stability of your own control system"))
    elif spec.builtin_only and not inp.builtin:
        sec = Section(id=spec.id, title=spec.title, skipped=(
            "needs a controller for your aircraft: in Python, "
            "aeroftc.reconfigured_cases(model, failed, controller) with an "
            "aeroftc.Controller"))
    else:
        try:
            sec = spec.build(inp)
        except ValueError as exc:  # every aeroftc input error is a ValueError
            sec = Section(id=spec.id, title=spec.title, skipped=(
                f"cannot be computed for this input: {' '.join(str(exc).split())}"))
    return _with_seconds(sec, time.perf_counter() - t)


def _forks(specs: list[SectionSpec]) -> bool:
    """Whether a second process builds some of ``specs``: not when forking does not pay or
    is not safe (fewer than four sections, one usable core, not Linux, a non-daemon thread,
    ``AEROFTC_RENDER_WORKERS=1``: see :func:`aeroftc.report._render._render_workers`)."""
    return len(specs) >= 2 and _face()._render_workers(len(specs)) >= 2


class _Queue:
    """The next index of a list shared by the two processes of a fork (anonymous shared
    memory and a POSIX record lock): index 0 is the child's from the start, then each
    process takes the next one as soon as it is free."""

    def __init__(self, n: int, fd: int) -> None:
        import mmap

        self.fd, self.n = fd, n
        self.mem = mmap.mmap(-1, 8)   # MAP_SHARED: both processes see one copy
        self.mem[:8] = struct.pack("q", 1)

    def take(self) -> int | None:
        import fcntl

        fcntl.lockf(self.fd, fcntl.LOCK_EX)
        try:
            (i,) = struct.unpack("q", self.mem[:8])
            if i >= self.n:
                return None
            self.mem[:8] = struct.pack("q", i + 1)
            return i
        finally:
            fcntl.lockf(self.fd, fcntl.LOCK_UN)


def _drawn(sec: Section) -> tuple[dict[str, bytes], dict[str, str]]:
    """The section's figures rendered as PNG, by ``<section>_<name>``, and its text in the
    report's files (:func:`~aeroftc.report._render._section_texts`)."""
    return ({f"{sec.id}_{f.name}": _face()._figure_bytes(f.figure, "png")
             for f in sec.figures}, _section_texts(sec))


def _build_sections(specs: list[SectionSpec], inp: DemoInput,
                    on_step: Callable[[str, SectionSpec, Section | None], None] | None,
                    *, draw: bool = False
                    ) -> tuple[list[Section], dict[str, bytes], list[dict[str, str] | None]]:
    """Build ``specs``; with two usable cores a forked child builds some of them at the
    same time: costliest first (``SectionSpec.cost``), the child starting with the
    costliest, each process taking the next section as soon as it is free (a cost guessed
    wrong costs little waiting).

    The child shares everything in memory at the fork (the inputs, the imported modules) and
    sends its sections back pickled, figures included (a figure not yet drawn pickles to
    the same picture).  It records the warnings its builders raise; they are raised again
    here.  Should the child fail in any way (a builder's exception included), its sections
    are built here, so the report, and any error, never depend on the child.  ``on_step``
    is called in this process only: for the child's sections once they arrive.  With
    ``draw``, each process also renders the figures of each section it built (the child
    pickles its sections first: the figures arrive undrawn) and the PNG bytes are returned.
    """
    built: dict[int, Section] = {}   # by position in specs (ids of a user's list may repeat)
    pngs: dict[str, bytes] = {}
    texts: list[dict[str, str] | None] = [None] * len(specs)
    # costliest first (longest-processing-time scheduling): the child starts with the
    # costliest, then each process takes the next as soon as it is free
    order = sorted(range(len(specs)), key=lambda k: -float(specs[k].cost))
    pid, path, fd, queue = 0, "", -1, None
    got = None
    t_fork = time.perf_counter()
    try:
        if _forks(specs):
            _shared_imports()
            fd, path = tempfile.mkstemp(prefix=".aeroftc-sections-", suffix=".pickle")
            queue = _Queue(len(order), fd)
            try:
                with warnings.catch_warnings():
                    # Python ≥ 3.12 warns on fork in a process with other threads (BLAS
                    # pools count); _forks already refused beside Python threads
                    warnings.simplefilter("ignore", DeprecationWarning)
                    pid = os.fork()
            except OSError:  # pragma: no cover - out of processes: build everything here
                queue, pid = None, 0
            if pid == 0 and queue is not None:  # the child: build, send, leave, no cleanup
                _child_build([specs[k] for k in order], queue, inp, path, draw)
        n = 0
        while True:
            if queue is None:
                k: int | None = n if n < len(specs) else None
                n += 1
            else:
                i = queue.take()
                k = None if i is None else order[i]
            if k is None:
                break
            spec = specs[k]
            if on_step:
                _call_on_step(on_step, "start", spec, None)
            built[k] = _build_one(spec, inp)
            if draw:
                drawn_png, texts[k] = _drawn(built[k])
                pngs.update(drawn_png)
            if on_step:
                _call_on_step(on_step, "done", spec, built[k])
        # the child gets at least 5 minutes, or 4× what this process took for its share;
        # past that it is killed and its sections are built here
        got = _child_result(pid, path, max(300.0, 4.0 * (time.perf_counter() - t_fork))) \
            if pid else None
        pid = 0
    finally:
        if pid:  # interrupted here (or an error): the child's work is not wanted
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
        if fd >= 0:
            os.close(fd)
        if path:
            with contextlib.suppress(OSError):
                os.unlink(path)
    if got is not None:
        for w in got[1]:
            warnings.warn_explicit(*w)
    theirs = {} if got is None else {order[i]: i for i in got[0]}  # position: child's index
    for k, spec in enumerate(specs):
        if k not in built:
            if on_step:
                _call_on_step(on_step, "start", spec, None)
            if k in theirs:
                sec = got[0][theirs[k]]  # type: ignore[index]  # theirs is non-empty only when got is set
                if theirs[k] in got[2]:  # type: ignore[index]  # as above
                    drawn_png, texts[k] = got[2][theirs[k]]  # type: ignore[index]  # as above
                    pngs.update(drawn_png)
            else:
                sec = _build_one(spec, inp)
                if draw:
                    drawn_png, texts[k] = _drawn(sec)
                    pngs.update(drawn_png)
            built[k] = sec
            if on_step:
                _call_on_step(on_step, "done", spec, sec)
    return [built[k] for k in range(len(specs))], pngs, texts


def _shared_imports() -> None:
    """Import, before the fork, what the builders of both processes import (else each
    process pays for it): the drawing (matplotlib and its Agg canvas) and the numerics."""
    import importlib

    for name in ("matplotlib.figure", "matplotlib.backends.backend_agg", "scipy.linalg",
                 "scipy.optimize", "aeroftc.plots"):
        with contextlib.suppress(ImportError):
            importlib.import_module(name)


def _child_build(order: list[SectionSpec], queue: _Queue, inp: DemoInput, path: str,
                 draw: bool) -> None:
    """In the forked child: build ``order[0]`` and the sections it takes from ``queue`` (and,
    with ``draw``, render their figures after pickling them), write them, the warnings and
    the PNGs to ``path``, exit (code 0 only when every section it took is in the file)."""
    code = 1
    try:
        # never write to the parent's terminal (a progress display may own it)
        sys.stdout = sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - the child exits
        out, drawn = {}, {}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            i: int | None = 0
            while i is not None:
                sec = _build_one(order[i], inp)
                out[i] = pickle.dumps(sec, protocol=pickle.HIGHEST_PROTOCOL)
                if draw:
                    drawn[i] = _drawn(sec)
                i = queue.take()
        ws = [(str(w.message), w.category, w.filename, w.lineno) for w in caught]
        with open(path, "wb") as f:
            pickle.dump((out, ws, drawn), f, protocol=pickle.HIGHEST_PROTOCOL)
        code = 0
    except BaseException:  # noqa: BLE001, S110 - the parent builds them instead
        pass
    os._exit(code)


def _child_result(pid: int, path: str, timeout: float
                  ) -> tuple[dict[int, Section], list[tuple[Any, ...]],
                             dict[int, tuple[dict[str, bytes], dict[str, str]]]] | None:
    """Wait for the child (at most ``timeout`` s, then it is killed); its sections and PNGs
    (by index in the cost order) and warnings, or None if it failed in any way."""
    try:
        if not _face()._wait_child(pid, timeout):
            return None
    except ChildProcessError:  # SIGCHLD ignored by the caller: reaped already, status unknown
        return None
    try:
        with open(path, "rb") as f:
            out, ws, drawn = pickle.load(f)  # noqa: S301 - our own child wrote it, just now
        secs = {k: pickle.loads(v) for k, v in out.items()}  # noqa: S301 - the same
    except Exception:  # noqa: BLE001 - e.g. a builder's object that does not unpickle
        return None
    return secs, ws, drawn


def _with_seconds(sec: Section, seconds: float) -> Section:
    from dataclasses import replace

    return replace(sec, seconds=float(seconds))

