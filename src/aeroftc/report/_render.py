"""Rendering: figures to PNG/SVG (forked), tables to CSV, the report to HTML."""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
import os
import sys
import time
import types
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure
from ._model import Cell, Report, ReportTable, Section, _section_dict

# --------------------------------------------------------------------------------------------
# JSON, CSV, HTML
# --------------------------------------------------------------------------------------------






def _face() -> types.ModuleType:
    """The package :mod:`aeroftc.report`: :data:`SECTIONS`, :func:`_figure_bytes`,
    :func:`_wait_child` and :func:`_render_pngs` are looked up there at run time, so that
    replacing one on the package (a shorter report, a test's stand-in) takes effect."""
    return sys.modules[__name__.rpartition(".")[0]]

def format_cell(x: Cell) -> str:
    """How a table cell is shown: 5 significant digits, ``yes``/``no``, ``—`` for None.

    >>> [format_cell(v) for v in (15.391532, 0.0, 2.3176e-16, True, None, float("inf"), 3)]
    ['15.392', '0', '2.3176e-16', 'yes', '—', 'inf', '3']
    """
    if x is None:
        return "—"
    if isinstance(x, bool | np.bool_):
        return "yes" if x else "no"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        v = float(x)
        if math.isnan(v):
            return "—"
        if math.isinf(v):
            return "inf" if v > 0 else "−inf"
        if v == 0:
            return "0"
        return f"{v:.5g}"
    return str(x)


def _csv_text(table: ReportTable) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(table.columns)
    for row in table.rows:
        w.writerow(["" if v is None or (isinstance(v, float) and math.isnan(v))
                    else (repr(float(v)) if isinstance(v, float) else v) for v in row])
    return buf.getvalue()


#: The resolution of every figure file (PNG; an SVG's raster parts).
_DPI = 110

#: zlib level of the PNG files: 3 compresses the report's figures (opaque, drawn as RGB)
#: to about 6 % less than matplotlib's RGBA at level 6 (benchmarks/bench_figures.py prints
#: both sizes), and faster to encode.
_PNG_LEVEL = 3


class _JsonText(str):
    """JSON text already made (at its place's indentation) that :func:`_json_text` writes
    as it is."""


def _json_text(obj: Any, indent: str = "") -> str:
    """``obj`` (plain JSON data) as JSON text: every object's members one per line,
    indented one space a level; a list on one line (numbers, table rows, curves).

    The same values as ``json.dumps(obj, indent=1)`` (``json.loads`` gives back ``obj``),
    but lists are encoded by the json module's C encoder, which ``indent`` turns off: the
    report's 10⁵ numbers are written several times faster and the file is half as long.
    Non-finite floats are refused (strict JSON), as with ``allow_nan=False``.
    """
    if isinstance(obj, _JsonText):
        return str(obj)
    if isinstance(obj, dict) and obj:
        inner = indent + " "
        items = [f"{inner}{json.dumps(str(k))}: {_json_text(v, inner)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    return json.dumps(obj, allow_nan=False)


def _section_texts(sec: Section) -> dict[str, str]:
    """What :func:`aeroftc.write_report` writes of ``sec`` as text: its member of
    report.json's ``"sections"`` (``"json"``, at its indentation there) and each table's CSV
    (``"csv/<table>"``).  ``build_report(_draw=True)`` makes it in the process that built the
    section, so the writing after the build has less left to do."""
    out = {"json": _json_text(_section_dict(sec), "  ")}
    for t in sec.tables:
        out[f"csv/{t.name}"] = _csv_text(t)
    return out


def _report_json(report: Report, sections: list[str | None]) -> str:
    """report.json's text: ``_json_text(report.to_dict())``, with the sections' texts
    given in ``sections`` (by position; None: made here) used as they are (one member per
    id, as in ``to_dict()``: a hand-made report's repeated id keeps its last section)."""
    members = {s.id: _section_dict(s) if text is None else _JsonText(text)
               for s, text in zip(report.sections, sections, strict=True)}
    return _json_text({**report._head_dict(), "sections": members})


def _figure_bytes(fig: Figure, fmt: str) -> bytes:
    """The figure saved as ``fmt`` (``"png"`` or ``"svg"``) at :data:`_DPI`, without a date
    or software stamp (the same figure gives the same bytes).

    A PNG of a figure with constrained layout is drawn once instead of twice: ``savefig``
    with a layout engine first draws the whole figure with drawing disabled, only so that
    the engine runs inside that draw, then draws it for real with the engine off.  Here the
    engine runs alone, at the save's resolution and with the renderer the save then draws
    with (the figure's own Agg canvas, so the text measured for the layout is not measured
    again), then the figure is drawn once with no engine, which is put back afterwards, and
    the canvas' pixels are written as PNG (RGB when every pixel is opaque, as a figure
    with a face colour is; zlib level :data:`_PNG_LEVEL`).  The same layout, the same
    pixels as a plain ``savefig`` (tests/test_report_render.py); the file is smaller.  When
    the ``savefig.*`` rcParams are not matplotlib's defaults (:func:`_savefig_is_plain`)
    ``savefig`` writes the file after the one layout, as it honours them.
    """
    buf = io.BytesIO()
    meta = {"Software": None} if fmt == "png" else {"Date": None}
    canvas = _agg_canvas(fig) if fmt == "png" else None
    engine = fig.get_layout_engine()
    if canvas is None or not fig.axes or type(engine).__name__ != "ConstrainedLayoutEngine":
        fig.savefig(buf, format=fmt, dpi=_DPI, metadata=meta)
        return buf.getvalue()
    from matplotlib import rc_context

    dpi = fig.dpi
    fig.dpi = _DPI              # the layout measured by the renderer the save draws with
    plain = _savefig_is_plain()
    try:
        engine.execute(fig)     # type: ignore[union-attr]  # engine is a ConstrainedLayoutEngine (checked above)
        with rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
            fig.set_layout_engine(None)   # no engine (not "none", a placeholder savefig lays out)
        if plain:
            try:
                canvas.draw()
                rgba = np.asarray(canvas.buffer_rgba())
                return _png_bytes(rgba)
            finally:
                fig.set_layout_engine(engine)
    finally:
        fig.dpi = dpi
    try:    # savefig.* set otherwise (transparent, a face colour, a tight box): savefig's file
        fig.savefig(buf, format=fmt, dpi=_DPI, metadata=meta)
    finally:
        fig.set_layout_engine(engine)
    return buf.getvalue()


def _savefig_is_plain() -> bool:
    """Whether ``savefig`` would save the canvas as it is drawn: the ``savefig.*`` rcParams
    that change the picture (``transparent``, ``facecolor``, ``edgecolor``, ``bbox``) are
    matplotlib's defaults.  Else :func:`_figure_bytes` leaves the file to ``savefig``, which
    honours them (a user's matplotlibrc)."""
    import matplotlib as mpl

    rc = mpl.rcParams
    return (not rc["savefig.transparent"] and rc["savefig.bbox"] in (None, "standard")
            and all(isinstance(rc[k], str) and rc[k] == "auto"
                    for k in ("savefig.facecolor", "savefig.edgecolor")))


def _png_bytes(rgba: np.ndarray) -> bytes:
    """``rgba`` (height × width × 4, uint8) as a PNG at :data:`_DPI`: RGB when every pixel
    is opaque, no text chunks."""
    from PIL import Image

    opaque = bool((rgba[..., 3] == 255).all())
    # the mode follows from the shape (h × w × 3 or 4, uint8): RGB or RGBA.  No mode argument:
    # Pillow 11.3 deprecated it (a DeprecationWarning; 12.0 kept it for changes of data type)
    img = Image.fromarray(np.ascontiguousarray(rgba[..., :3]) if opaque else rgba)
    buf = io.BytesIO()
    img.save(buf, format="png", compress_level=_PNG_LEVEL, dpi=(_DPI, _DPI))
    return buf.getvalue()


def _agg_canvas(fig: Figure) -> Any:
    """The figure's Agg canvas, attached first if it has only matplotlib's base canvas (a
    Figure made without pyplot); None for another backend's canvas (then ``savefig`` is
    left to choose)."""
    from matplotlib.backend_bases import FigureCanvasBase
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if isinstance(fig.canvas, FigureCanvasAgg):
        return fig.canvas
    if type(fig.canvas) is FigureCanvasBase:
        return FigureCanvasAgg(fig)   # sets fig.canvas
    return None


def _render_workers(n_items: int) -> int:
    """Processes to share ``n_items`` figures (or sections) between: 2 on Linux with two
    usable cores and at least 4 items (a fork costs ~10 ms), else 1.
    ``AEROFTC_RENDER_WORKERS=1`` turns the second process off (``=2`` forces it)."""
    env = os.environ.get("AEROFTC_RENDER_WORKERS", "").strip()
    if env.isdigit():
        return max(1, min(int(env), 2))
    if not sys.platform.startswith("linux") or n_items < 4:
        return 1
    import threading

    # a fork copies no other thread, so a lock another thread holds would stay locked in
    # the child: fork only beside daemon helpers (e.g. a progress display's refresh thread;
    # a child that hangs anyway is killed after a timeout and its figures rendered here)
    if any(not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - Linux has it
        cores = os.cpu_count() or 1
    return 2 if cores >= 2 else 1


def _render_pngs(figures: Mapping[str, Figure], folder: Path) -> dict[str, bytes]:
    """Render every figure once as PNG into ``folder/<key>.png``; return the bytes by key.

    Rendering is most of the time of writing a report (matplotlib lays out and draws text
    in Python).  With two usable cores a forked child renders about half of the figures
    (balanced by a guess of their cost: axes and artists) while this process renders the
    others: the child shares the figures in memory (nothing is
    pickled or re-imported) and only writes files; this process reads them back.  Should
    the child fail in any way, its figures are rendered here, so the result never depends
    on the child (it is the same bytes: the same figures, the same renderer).
    """
    keys = list(figures)
    theirs: list[str] = []
    if _render_workers(len(keys)) > 1:      # balance by a cost guess: axes and artists
        cost = {k: sum(1.0 + 0.05 * (len(ax.lines) + len(ax.collections) + len(ax.images))
                       for ax in figures[k].axes) for k in keys}
        load = [0.0, 0.0]
        for k in sorted(keys, key=lambda k: -cost[k]):
            side = int(load[1] < load[0])
            load[side] += cost[k]
            if side:
                theirs.append(k)
    pid = 0
    if theirs:
        try:
            pid = os.fork()
        except OSError:  # pragma: no cover - out of processes: render everything here
            theirs, pid = [], 0
        if pid == 0 and theirs:  # the child: render, write, leave without cleanup
            code = 0
            try:
                for key in theirs:
                    (folder / f"{key}.png").write_bytes(_face()._figure_bytes(figures[key], "png"))
            except BaseException:  # noqa: BLE001 - the parent renders them instead
                code = 1
            os._exit(code)
    out: dict[str, bytes] = {}
    t0 = time.perf_counter()
    try:
        for key in keys:
            if key not in theirs:
                out[key] = _face()._figure_bytes(figures[key], "png")
                (folder / f"{key}.png").write_bytes(out[key])
    finally:
        ok = False
        if pid:
            ok = _face()._wait_child(pid, 30.0 + 10.0 * (time.perf_counter() - t0))
    for key in theirs:
        path = folder / f"{key}.png"
        if ok and path.is_file():
            out[key] = path.read_bytes()
        else:
            out[key] = _face()._figure_bytes(figures[key], "png")
            path.write_bytes(out[key])
    return {k: out[k] for k in keys}


def _wait_child(pid: int, timeout: float) -> bool:
    """Wait for the rendering child; True if it exited cleanly within ``timeout`` seconds
    (else it is killed and its figures are rendered by the caller)."""
    end = time.perf_counter() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
        if time.perf_counter() > end:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
            return False
        time.sleep(0.005)


def _freeze_layout(fig: Figure) -> None:
    """Keep the layout the first save computed (constrained layout is half of a save's time;
    positions are figure fractions and text sizes points, so they hold in every format).

    The engine is removed, not replaced by matplotlib's ``"none"`` placeholder: with any
    engine set, ``savefig`` draws the figure once with drawing disabled before the real
    draw, which with a placeholder lays nothing out (the same file, one draw fewer)."""
    from matplotlib import rc_context

    if fig.get_layout_engine() is not None:
        with rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
            fig.set_layout_engine(None)


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;
 max-width:1180px;margin:2em auto;padding:0 1.2em;color:#1b1f24;line-height:1.5}
h1{font-size:1.7em;margin-bottom:.2em}h2{margin-top:2.2em;border-bottom:2px solid #d0d7de;
 padding-bottom:.2em}h3{font-size:1.05em;margin:1.4em 0 .4em}
.meta{color:#57606a;font-size:.92em}table.glance td{white-space:normal}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.88em;display:block;
 overflow-x:auto;max-width:100%}
th,td{border:1px solid #d0d7de;padding:.22em .5em;text-align:right;white-space:nowrap}
th{background:#f0f3f6;text-align:center;white-space:normal;min-width:4em}
td:first-child,th:first-child{text-align:left}
td.text{text-align:left;white-space:normal;min-width:14em}td.str{text-align:left}
tr:nth-child(even) td{background:#fafbfc}
td.paper,th.paper{background:#fff8e6 !important}
caption{caption-side:top;text-align:left;color:#424a53;padding:.3em 0;max-width:60em;
 white-space:normal}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #eaeef2}
figcaption{color:#424a53;font-size:.92em}
.note{background:#f6f8fa;border-left:4px solid #8c959f;padding:.4em .8em;margin:.5em 0}
.skipped{background:#fff8c5;border-left:4px solid #d4a72c;padding:.5em .8em}
.files{font-size:.88em;color:#57606a}
"""


def _paragraphs(text: str) -> str:
    return "".join(f"<p>{html.escape(p.strip())}</p>" for p in text.split("\n\n") if p.strip())


def _table_html(sec_id: str, t: ReportTable) -> str:
    paper_cols = {i for i, c in enumerate(t.columns) if c.lower().startswith(("paper", "100 ×"))}
    head = "".join(f'<th{" class=paper" if i in paper_cols else ""}>{html.escape(c)}</th>'
                   for i, c in enumerate(t.columns))
    body = []
    for row in t.rows:
        cells = []
        for i, v in enumerate(row):
            cls = []
            if i in paper_cols:
                cls.append("paper")
            if isinstance(v, str):
                cls.append("text" if len(v) > 24 else "str")
            attr = f' class="{" ".join(cls)}"' if cls else ""
            cells.append(f"<td{attr}>{html.escape(format_cell(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (f'<table id="{sec_id}-{t.name}"><caption>{html.escape(t.caption)} '
            f'<a href="data/{sec_id}_{t.name}.csv">CSV</a></caption>'
            f"<thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>")


def _result_line(s: Section) -> str:
    return f"skipped: {s.skipped}" if s.skipped else s.summary


def render_html(report: Report, figures_png: Mapping[str, bytes], *, svg: bool = False) -> str:
    """The self-contained HTML page; ``figures_png`` maps ``<section>_<name>`` to PNG bytes
    (``svg``: the figures also exist as SVG files, linked from the captions)."""
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(report.title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(report.title)}</h1>",
        f'<p class="meta">aeroftc {html.escape(report.version)} · {report.created_utc} · '
        f"model {html.escape(report.model)}"
        + ("" if report.builtin else " (your model)")
        + f" · loop {html.escape(report.loop or 'none')} · built in {report.seconds:.1f} s · "
        'every number: <a href="report.json">report.json</a></p>',
        "<p>This report runs every capability of aeroftc on one aircraft and puts the numbers "
        "printed in the two source papers beside ours. Columns shaded yellow are the papers' "
        "printed values. Paper 1: Kulchak, Kosyanchuk, Zybin, <i>Reconfiguration of the control "
        "system after actuator failures under deflection limits</i>, Civil Aviation High "
        "Technologies 21(6), 2018. Paper 2: Bazhenov, Kozyaichev, Korolev, <i>Frequency methods "
        "for the stability of an aircraft with a multi-loop control system</i>, Control "
        "Sciences, 2019/2020.</p>",
        "<nav><h3>At a glance</h3><table class=glance><thead><tr><th>section</th>"
        "<th>result</th></tr></thead><tbody>"
        + "".join(f'<tr><td class=str><a href="#{s.id}">{html.escape(s.title)}</a></td>'
                  f"<td class=text>{html.escape(_result_line(s))}</td></tr>"
                  for s in report.sections)
        + "</tbody></table></nav>",
    ]
    for s in report.sections:
        parts.append(f'<section id="{s.id}"><h2>{html.escape(s.title)}</h2>')
        if s.skipped:
            parts.append(f'<p class="skipped">Skipped: {html.escape(s.skipped)}</p></section>')
            continue
        parts.append(_paragraphs(s.intro))
        if s.summary:
            parts.append(f"<p><b>Result:</b> {html.escape(s.summary)}</p>")
        for t in s.tables:
            if t.show:
                parts.append(_table_html(s.id, t))
        hidden = [t for t in s.tables if not t.show]
        if hidden:
            parts.append('<p class="files">Data behind the figures: ' + ", ".join(
                f'<a href="data/{s.id}_{t.name}.csv">{html.escape(t.caption)}</a>'
                for t in hidden) + " (CSV; also in report.json).</p>")
        for f in s.figures:
            key = f"{s.id}_{f.name}"
            b64 = base64.b64encode(figures_png[key]).decode("ascii")
            parts.append(f'<figure id="fig-{key}"><img alt="{html.escape(f.caption)}" '
                         f'src="data:image/png;base64,{b64}"><figcaption>{html.escape(f.caption)} '
                         + (f'(<a href="figures/{key}.svg">SVG</a>, ' if svg else "(")
                         + f'<a href="figures/{key}.png">PNG</a>)</figcaption></figure>')
        for n in s.notes:
            parts.append(f'<p class="note">{html.escape(n)}</p>')
        parts.append(f'<p class="files">Computed in {s.seconds:.2f} s.</p></section>')
    parts.append("</body></html>")
    return "\n".join(parts)


# --------------------------------------------------------------------------------------------
