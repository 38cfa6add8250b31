"""The report's data model: tables, figures, sections, the section protocol, the report."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._results import result
from ..failures import parse_failures
from ..model import Aircraft
from ..reconfiguration import Reconfiguration, reconfigure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..loop import Loop



Cell = str | int | float | bool | None


@dataclass(frozen=True)
class ReportTable:
    """One table of a section, written to HTML and to ``data/<section>_<name>.csv``.

    Attributes
    ----------
    name : str
        File-name stem (letters, digits, ``_``).
    caption : str
        One sentence saying what the table shows.
    columns : tuple of str
    rows : tuple of tuple
        Cells: numbers, strings, booleans or None (shown as "—").
    show : bool
        False for data tables (e.g. time histories) written to CSV and JSON only.
    """

    name: str
    caption: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    show: bool = True


@dataclass(frozen=True, eq=False)
class ReportFigure:
    """One figure of a section: a matplotlib Figure from :mod:`aeroftc.plots` and a caption."""

    name: str
    caption: str
    figure: Figure


@dataclass(frozen=True)
class Section:
    """One section of the report.

    Attributes
    ----------
    id, title : str
    summary : str
        One line for the terminal summary table.
    intro : str
        What the section shows and how to read it (plain text, paragraphs split by blank lines).
    tables : tuple of ReportTable
    figures : tuple of ReportFigure
    data : dict
        Our numbers behind the tables and figures (JSON-ready).
    paper : dict
        The paper's printed values this section is compared with (empty when none).
    notes : tuple of str
        Remarks: misprints, conventions, what is beyond the paper.
    skipped : str or None
        Why the section was not computed (then everything else is empty).
    seconds : float
        Time the builder took.
    """

    id: str
    title: str
    summary: str = ""
    intro: str = ""
    tables: tuple[ReportTable, ...] = ()
    figures: tuple[ReportFigure, ...] = ()
    data: dict[str, Any] = field(default_factory=dict)
    paper: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    skipped: str | None = None
    seconds: float = 0.0


@dataclass(frozen=True, eq=False)
class DemoInput:
    """What the report is run on.

    Attributes
    ----------
    aircraft : Aircraft
    failed : object
        The failure specification (see :func:`aeroftc.parse_failures`).
    loop : Loop or None
        A feedback loop (:class:`aeroftc.loop.Loop`) for the stability sections, or None.
    builtin : bool
        True for the built-in airliner of paper 1: the papers' values are shown beside ours
        and the built-in lateral loop is used when no loop is given.
    default_loop : bool
        True when ``loop`` is that built-in lateral loop.
    """

    aircraft: Aircraft
    failed: object = "stabilizer"
    loop: Loop | None = None
    builtin: bool = True
    default_loop: bool = False

    @functools.cached_property
    def reconfiguration(self) -> Reconfiguration:
        """``reconfigure(aircraft, failed)``, computed once for every section that shows it."""
        return reconfigure(self.aircraft, self.failed)

    @functools.cached_property
    def loop_margins(self) -> Any:
        """``loop_margins(loop)`` (paper 2's loop at a time), computed once."""
        from ..stability import loop_margins

        assert self.loop is not None, "loop_margins of a report input without a loop"
        return loop_margins(self.loop)

    @property
    def paper1_case(self) -> bool:
        """The aircraft and failure of paper 1's example (the stabilizer failure)."""
        if not self.builtin:
            return False
        fail = parse_failures(self.failed, self.aircraft.surfaces)
        return fail.failed == ("stabilizer",) and fail.label() == "stabilizer"


@dataclass(frozen=True)
class SectionSpec:
    """A section builder: ``build(inp) -> Section``; ``needs_loop`` sections are skipped
    (with a note) for a user's model given without a loop, ``builtin_only`` sections (which
    need aeroftc's flight law for the airliner) for any user model; ``cost`` balances the
    two processes of :func:`build_report` (it changes no number)."""

    id: str
    title: str
    build: Callable[[DemoInput], Section]
    needs_loop: bool = False
    builtin_only: bool = False
    #: A guess of the time to build the section and draw its figures, relative to the others
    #: (seconds of the built-in report on one core), used only to share the sections between
    #: two processes.
    cost: float = 1.0


@result
@dataclass(frozen=True)
class Report:
    """The whole report: inputs, sections, when and by what it was made."""

    title: str
    model: str
    failed: str
    builtin: bool
    loop: str | None
    sections: tuple[Section, ...]
    created_utc: str
    version: str
    seconds: float

    def section(self, section_id: str) -> Section:
        """The section with this id."""
        for s in self.sections:
            if s.id == section_id:
                return s
        raise KeyError(f"no section {section_id!r}; sections: "
                       f"{', '.join(s.id for s in self.sections)}")

    def to_dict(self) -> dict[str, Any]:
        """Every number of the report (``report.json``); non-finite floats become null."""
        return {**self._head_dict(),
                "sections": {s.id: _section_dict(s) for s in self.sections}}

    def _head_dict(self) -> dict[str, Any]:
        """:meth:`to_dict` without its ``"sections"`` (the last key)."""
        return {
            "title": self.title, "model": self.model, "failed": self.failed,
            "builtin": self.builtin, "loop": self.loop, "created_utc": self.created_utc,
            "aeroftc_version": self.version, "seconds": _jsonable(self.seconds)}


def _section_dict(s: Section) -> dict[str, Any]:
    """One section of :meth:`Report.to_dict` (``report.json``'s ``sections[id]``)."""
    return {
        "title": s.title, "summary": s.summary, "skipped": s.skipped,
        "seconds": _jsonable(s.seconds), "data": _jsonable(s.data),
        "paper": _jsonable(s.paper), "notes": [str(n) for n in s.notes],
        # the cells are JSON-ready already (one pass, not two: tens of thousands)
        "tables": {t.name: {"caption": t.caption, "show": _jsonable(t.show),
                            "columns": [str(c) for c in t.columns],
                            "rows": [[_table_cell(v) for v in r] for r in t.rows]}
                   for t in s.tables},
        "figures": [f"figures/{s.id}_{f.name}.png" for f in s.figures],
    }


@dataclass(frozen=True)
class ReportFiles:
    """Paths written by :func:`write_report`."""

    directory: Path
    html: Path
    json: Path
    csv: tuple[Path, ...]
    figures: tuple[Path, ...]



def _jsonable(obj: Any) -> Any:
    """Plain JSON types: arrays to lists, non-finite floats to None."""
    if isinstance(obj, np.ndarray):
        # (float64 and narrower: a longdouble array's tolist() gives np.longdouble items)
        if obj.dtype.kind in "biu" or (obj.dtype.kind == "f" and obj.dtype.itemsize <= 8
                                       and bool(np.isfinite(obj).all())):
            return obj.tolist()   # already plain: Python bools, ints, finite floats
        return _jsonable(obj.tolist())
    if isinstance(obj, np.floating):
        return _jsonable(float(obj))   # item() of a longdouble is a longdouble again
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, bool) or obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        if all(type(v) is float for v in obj):   # the common leaf: no call per number
            return [v if math.isfinite(v) else None for v in obj]
        return [_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to the report JSON")


def _table_cell(x: Cell) -> Any:
    """A table cell as plain JSON: infinite floats as the strings ``"inf"``/``"-inf"`` (as
    in the CSV), nan as None, numpy scalars as Python numbers."""
    t = type(x)
    if t is str or t is int or t is bool or x is None:   # the common cells: no conversion
        return x
    if isinstance(x, float | np.floating):
        f = float(x)
        if math.isfinite(f):
            return f
        return None if math.isnan(f) else ("inf" if f > 0 else "-inf")
    return _jsonable(x)
