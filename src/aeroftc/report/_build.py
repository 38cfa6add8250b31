"""Building the report: run the section builders of :data:`aeroftc.report.SECTIONS`."""

from __future__ import annotations

import datetime as _dt
import time
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING

from ..errors import AeroftcError, ReportError, type_error
from ..failures import parse_failures
from ..model import Aircraft, airliner

if TYPE_CHECKING:
    from ..loop import Loop
from ._model import DemoInput, Report, Section, SectionSpec
from ._render import _face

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
    sections = []
    for spec in SECTIONS:
        if wanted is not None and spec.id not in wanted:
            continue
        if on_step:
            _call_on_step(on_step, "start", spec, None)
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
        sec = _with_seconds(sec, time.perf_counter() - t)
        sections.append(sec)
        if on_step:
            _call_on_step(on_step, "done", spec, sec)
    loop_name = None if inp.loop is None else getattr(inp.loop, "name", None) or type(
        inp.loop).__name__
    return Report(
        title=f"aeroftc report: {ac.name}, failed {failure.label()}",
        model=ac.name, failed=failure.label(), builtin=builtin,
        loop=None if loop_name is None else str(loop_name), sections=tuple(sections),
        created_utc=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        version=__version__, seconds=time.perf_counter() - t0)


def _with_seconds(sec: Section, seconds: float) -> Section:
    from dataclasses import replace

    return replace(sec, seconds=float(seconds))

