"""The report of ``aeroftc demo``: every capability on one aircraft, beside the papers' numbers.

:func:`build_report` runs a list of small *section builders* (:data:`SECTIONS`)
on an aircraft, a failure set and, optionally, a feedback loop.  Each builder
calls the library (never a copy of its computations), and returns a
:class:`Section`: tables (ours beside the paper's printed values where the
paper prints one), matplotlib figures from :mod:`aeroftc.plots`, and the
numbers behind them as a JSON-ready dictionary.  :func:`write_report` writes

* ``index.html`` — one self-contained page (figures embedded as base64 PNG, no
  script, no network needed to view it);
* ``figures/<section>_<name>.png`` (and ``.svg`` with ``svg=True``; each figure is
  rendered once per format, so the default renders it once);
* ``data/<section>_<table>.csv`` — every table;
* ``report.json`` — every number of every section, and the paper's values.

Writing is atomic: the whole report is written into a temporary directory
beside the target and swapped into place in one system call (see
:func:`aeroftc._io.replace_directory`), so at any moment of a kill the path
holds the complete old report or the complete new one; an existing report is
replaced only with ``overwrite=True``, and the next run cleans up what an
interrupted one left.

Adding a capability to the report is one builder module in ``report/_sections/`` and one line
in :data:`SECTIONS`.  The package is split by job: ``_sections/<id>.py`` (the builders, one per
section), ``_model.py`` (the data model and the section protocol), ``_papers.py`` (the papers'
printed values), ``_build.py``, ``_render.py`` (HTML, CSV, PNG/SVG) and ``_write.py`` (the atomic
directory swap); this module is the public face.

Examples
--------
>>> import aeroftc
>>> from aeroftc.report import build_report
>>> rep = build_report(only=("reconfiguration",))
>>> sec = rep.section("reconfiguration")
>>> [round(mu, 4) for mu in sec.data["mu"]][:4]
[15.3915, 15.3915, 12.7529, 2.5912]
>>> sec.data["selected_xi"], sec.paper["selected_xi"]
(3, 2)
"""

from __future__ import annotations

# ruff: noqa: F401 - the re-exports are the point of this module
# The public face is ``__all__``.  Four private helpers are also here, and only because they
# are the package's replaceable steps: the render and write steps look up ``SECTIONS``,
# ``_figure_bytes``, ``_wait_child``, ``_render_pngs`` and ``_render_workers`` through this
# package at run time, so that replacing one on ``aeroftc.report`` (a shorter report, a
# test's stand-in) takes effect.
# Everything else internal is imported from its own private module (``report._sections.region``,
# ``report._write``, ...), tests included.
from ._build import build_report
from ._model import DemoInput, Report, ReportFigure, ReportFiles, ReportTable, Section, SectionSpec
from ._papers import PAPER1
from ._render import _figure_bytes, _render_pngs, _render_workers, _wait_child, render_html
from ._sections import SECTIONS
from ._write import write_report

__all__ = [
    "PAPER1",
    "SECTIONS",
    "DemoInput",
    "Report",
    "ReportFigure",
    "ReportFiles",
    "ReportTable",
    "Section",
    "SectionSpec",
    "build_report",
    "render_html",
    "write_report",
]
