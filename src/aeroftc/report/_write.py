"""Writing the report directory: atomic, with recovery of an interrupted run."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._io import recover_directory, replace_directory, staging_directory
from ..errors import OutputExistsError, ReportError, type_error

if TYPE_CHECKING:
    pass
from ._model import Report, ReportFiles
from ._render import _csv_text, _face, _freeze_layout, _report_json, render_html

#: The marker file that identifies a directory written by :func:`write_report`.
MARKER = ".aeroftc-report"

# Writing
# --------------------------------------------------------------------------------------------


def check_output_dir(out: str | os.PathLike[str], overwrite: bool = False) -> bool:
    """True when ``out`` exists (and may be replaced); raise when it must not be touched.

    Raises
    ------
    FileExistsError
        ``out`` exists and ``overwrite`` is false, is not a directory, or is a non-empty
        directory that :func:`write_report` did not write (never replaced, even with
        overwrite).
    """
    if not isinstance(out, str | os.PathLike) or str(out).strip() == "":
        raise type_error(ReportError)(
            f"the report directory is {out!r:.60}; expected a directory name, e.g. "
            "--out aeroftc-report")
    if "\x00" in os.fspath(out):
        raise ReportError(f"the report directory {out!r:.60} contains a NUL character, which "
                          "no file system accepts; choose another directory name")
    out = Path(out)
    recover_directory(out)  # what an interrupted run left: the kept old report goes back
    if not out.exists() and not out.is_symlink():
        return False
    if not out.is_dir() or out.is_symlink():
        raise OutputExistsError(f"{out} exists and is not a report directory; choose another "
                              "output directory (--out DIR)")
    if not overwrite:
        raise OutputExistsError(f"{out} already exists; pass --overwrite (overwrite=True) to "
                              "replace it, or choose another output directory (--out DIR)")
    if any(out.iterdir()) and not (out / MARKER).exists():
        raise OutputExistsError(f"{out} is a non-empty directory that aeroftc did not write; "
                              "refusing to replace it even with --overwrite — choose another "
                              "output directory (--out DIR)")
    return True


def write_report(report: Report, out: str | os.PathLike[str], *, overwrite: bool = False,
                 svg: bool = False) -> ReportFiles:
    """Write the report directory atomically.

    Everything is first written into a temporary directory beside ``out``; only when it is
    complete is it put at ``out``: renamed if ``out`` does not exist, otherwise swapped
    with the existing report in one atomic exchange (Linux ``renameat2``, macOS
    ``renamex_np``) and the old one deleted.  A kill at any moment (SIGKILL included)
    leaves ``out`` holding the complete old report or the complete new one; leftovers of
    an interrupted run are removed (or, after the no-exchange fallback, the kept old
    report put back) by the next call.

    Parameters
    ----------
    report : Report
    out : path
        The report directory (created with its parents).
    overwrite : bool
        Replace an existing report directory (one written by aeroftc, or an empty one).
    svg : bool
        Also write every figure as SVG (a second rendering of each figure: about 40 % more
        time for the whole report).  The PNG is always written and embedded in the page.

    Raises
    ------
    FileExistsError
        ``out`` exists and ``overwrite`` is false, or ``out`` is not a directory aeroftc wrote.
    """
    if not isinstance(report, Report):
        raise type_error(ReportError)(f"write_report: report is {report!r:.60}; "
                                               "expected an aeroftc.Report (build_report())")
    if not isinstance(overwrite, bool | np.bool_):
        raise type_error(ReportError)(f"write_report: overwrite is {overwrite!r:.60}; "
                                               "expected True or False")
    check_output_dir(out, bool(overwrite))
    out = Path(out).absolute()
    recover_directory(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = staging_directory(out)
    try:
        (stage / "figures").mkdir()
        (stage / "data").mkdir()
        figures = {f"{s.id}_{f.name}": f.figure for s in report.sections for f in s.figures}
        # figures ``build_report(_draw=True)`` already rendered (aeroftc demo); an SVG is
        # drawn after its PNG from the same state, so with svg every figure is drawn here
        drawn = {} if svg else getattr(report, "_drawn_pngs", None) or {}
        for key in figures.keys() & drawn.keys():
            (stage / "figures" / f"{key}.png").write_bytes(drawn[key])
        pngs = _face()._render_pngs({k: f for k, f in figures.items() if k not in drawn},
                                    stage / "figures")
        pngs = {k: drawn[k] if k in drawn else pngs[k] for k in figures}
        fig_paths, csv_paths = [], []
        for key, fig in figures.items():
            fig_paths.append(out / "figures" / f"{key}.png")
            if svg:
                _freeze_layout(fig)
                (stage / "figures" / f"{key}.svg").write_bytes(_face()._figure_bytes(fig, "svg"))
                fig_paths.append(out / "figures" / f"{key}.svg")
        # the sections' JSON and CSV text ``build_report(_draw=True)`` wrote as it built them
        texts = getattr(report, "_drawn_texts", None)
        if texts is None or len(texts) != len(report.sections):
            texts = [None] * len(report.sections)
        for s, pre in zip(report.sections, texts, strict=True):
            for t in s.tables:
                name = f"{s.id}_{t.name}.csv"
                text = pre[f"csv/{t.name}"] if pre else _csv_text(t)
                (stage / "data" / name).write_text(text, encoding="utf-8")
                csv_paths.append(out / "data" / name)
        (stage / "report.json").write_text(
            _report_json(report, [None if p is None else p["json"] for p in texts]) + "\n",
            encoding="utf-8")
        (stage / "index.html").write_text(render_html(report, pngs, svg=svg), encoding="utf-8")
        (stage / MARKER).write_text("written by aeroftc demo\n", encoding="utf-8")
        replace_directory(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return ReportFiles(directory=out, html=out / "index.html", json=out / "report.json",
                       csv=tuple(csv_paths), figures=tuple(fig_paths))
