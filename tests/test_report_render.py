"""A figure's PNG drawn once (``_figure_bytes``) is the PNG ``savefig`` draws twice.

``savefig`` of a figure with constrained layout draws it once with drawing disabled (to run
the layout) and once for real; ``aeroftc.report._figure_bytes`` runs the layout alone and
draws once.  Checked here against plain ``savefig`` of a twin figure built the same way
(an independent computation: matplotlib's own two-pass path), pixel for pixel (the files
differ: ours are RGB at zlib level 3, matplotlib's RGBA at level 6), on figures
that exercise what the layout moves: log axes with mathtext ticks, a colorbar, shared
axes, a suptitle, a "best" legend, annotations, and one real figure of the report.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aeroftc import report as report_mod
from aeroftc.plots import new_figure
from aeroftc.report._render import _freeze_layout


def _plain(fig: Any, fmt: str = "png") -> bytes:
    """matplotlib's own save: the two draws of ``print_figure``."""
    buf = io.BytesIO()
    meta = {"Software": None} if fmt == "png" else {"Date": None}
    fig.savefig(buf, format=fmt, dpi=110, metadata=meta)
    return buf.getvalue()


def _pixels(png: bytes) -> tuple[np.ndarray, Any]:
    """A PNG's pixels as RGBA and its resolution (pHYs)."""
    from PIL import Image

    img = Image.open(io.BytesIO(png))
    return np.asarray(img.convert("RGBA")), img.info.get("dpi")


def _same_picture(a: bytes, b: bytes) -> bool:
    (pa, da), (pb, db) = _pixels(a), _pixels(b)
    return pa.shape == pb.shape and bool((pa == pb).all()) and da == db


def _log_legend() -> Any:
    fig, ax = new_figure(figsize=(4.0, 3.0))
    x = np.logspace(-16, 2, 40)
    ax.plot(x, x**0.5, "-o", label="one")
    ax.scatter(x, x**0.25 + 1e-3, label="two")
    ax.annotate("a note", (x[5], x[5] ** 0.5), textcoords="offset points", xytext=(5, 4))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("error ε")
    ax.set_ylabel("power μ")
    ax.set_title("a long title that the layout must fit above the axes")
    ax.legend(fontsize=8)   # loc "best": placed during the draw
    ax.grid(True, which="both", alpha=0.3)
    return fig


def _colorbar_shared() -> Any:
    fig, axes = new_figure(nrows=2, ncols=2, figsize=(5.0, 4.0), sharex=True)
    rng = np.random.default_rng(3)
    for k, ax in enumerate(axes.flat):
        m = ax.pcolormesh(rng.random((8, 9)) * 10.0 ** k)
        fig.colorbar(m, ax=ax, label=f"value {k}")
        ax.set_ylabel(f"row {k // 2}")
    fig.suptitle("four panels, four colorbars")
    return fig


def _twin_text() -> Any:
    fig, ax = new_figure(figsize=(3.0, 2.0))
    t = np.linspace(0.0, 10.0, 500)
    ax.plot(t, np.sin(t), label="sin")
    ax.twinx().plot(t, 1e4 * np.cos(t), color="C1")
    ax.text(0.5, 0.5, "text in the middle", transform=ax.transAxes, ha="center")
    ax.legend(loc="best")
    return fig


def _power_error() -> Any:
    from aeroftc import airliner, reconfigure
    from aeroftc.plots import plot_power_error

    return plot_power_error(reconfigure(airliner(), "stabilizer"))


MAKERS: dict[str, Callable[[], Any]] = {
    "log_legend": _log_legend, "colorbar_shared": _colorbar_shared,
    "twin_text": _twin_text, "power_error": _power_error}


@pytest.mark.parametrize("name", list(MAKERS))
def test_one_draw_gives_the_bytes_of_savefig(name: str) -> None:
    ours = report_mod._figure_bytes(MAKERS[name](), "png")
    assert ours[:8] == b"\x89PNG\r\n\x1a\n"
    assert _same_picture(ours, _plain(MAKERS[name]()))
    assert len(ours) < len(_plain(MAKERS[name]()))


def test_the_figure_keeps_its_layout_engine_and_saves_the_same_again() -> None:
    fig = _log_legend()
    engine = fig.get_layout_engine()
    first = report_mod._figure_bytes(fig, "png")
    assert fig.get_layout_engine() is engine    # put back: a later change is laid out again
    assert fig.dpi == 100                       # the save's dpi was for the save only
    assert report_mod._figure_bytes(fig, "png") == first and _same_picture(first, _plain(fig))
    fig.axes[0].set_title("another, much longer title: the layout engine must still run")
    changed = report_mod._figure_bytes(fig, "png")
    twin = _log_legend()
    twin.axes[0].set_title("another, much longer title: the layout engine must still run")
    assert not _same_picture(changed, first) and _same_picture(changed, _plain(twin))


def test_svg_and_figures_without_constrained_layout_are_saved_plainly() -> None:
    from matplotlib.backends.backend_svg import FigureCanvasSVG
    from matplotlib.figure import Figure

    fig = _twin_text()
    engine = fig.get_layout_engine()
    svg = report_mod._figure_bytes(fig, "svg")   # (an SVG's ids differ between twins)
    assert svg.startswith(b"<?xml") and b"<svg" in svg and fig.get_layout_engine() is engine
    plain = Figure(figsize=(2.0, 1.5))          # no layout engine
    plain.subplots().plot([0, 1], [1, 0])
    assert report_mod._figure_bytes(plain, "png") == _plain(plain)
    other = _log_legend()
    FigureCanvasSVG(other)                      # another backend's canvas: left to savefig
    assert report_mod._figure_bytes(other, "png") == _plain(_log_legend())
    assert isinstance(other.canvas, FigureCanvasSVG)


def test_a_frozen_layout_saves_the_svg_of_matplotlibs_placeholder_once() -> None:
    from matplotlib import rc_context

    def svg(fig: Any) -> bytes:
        with rc_context({"svg.hashsalt": "aeroftc"}):   # reproducible ids
            return _plain(fig, "svg")

    ours, theirs = _colorbar_shared(), _colorbar_shared()
    assert _same_picture(report_mod._figure_bytes(ours, "png"), _plain(theirs))
    _freeze_layout(ours)
    theirs.set_layout_engine("none")            # matplotlib's own way to keep a layout
    assert ours.get_layout_engine() is None
    assert svg(ours) == svg(theirs)
    assert report_mod._figure_bytes(ours, "png") == _plain(theirs)  # the layout is kept (no
    # engine now: saved plainly, the same bytes)


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=6), inner,
                                                                 max_size=5),
    max_leaves=40)


@given(_JSON)
def test_report_json_text_reads_back_as_its_data(obj: Any) -> None:
    """report.json's writer (lists by the C encoder, objects one member a line) gives text
    that ``json.loads`` reads back as the very data, as ``json.dumps(indent=1)`` would."""
    import json

    from aeroftc.report._render import _json_text

    text = _json_text(obj)
    assert json.loads(text) == json.loads(json.dumps(obj, indent=1)) == obj


def test_report_json_text_refuses_non_finite_and_indents_objects() -> None:
    import json

    from aeroftc.report._render import _json_text

    with pytest.raises(ValueError):
        _json_text({"a": [1.0, float("nan")]})
    with pytest.raises(ValueError):
        _json_text({"a": {"b": float("inf")}})
    text = _json_text({"a": {"b": [1, 2]}, "c": {}})
    assert text == '{\n "a": {\n  "b": [1, 2]\n },\n "c": {}\n}'
    assert json.loads(text) == {"a": {"b": [1, 2]}, "c": {}}


def test_a_transparent_figure_keeps_its_alpha() -> None:
    """Only an opaque picture is written as RGB; a see-through one keeps its alpha."""
    from PIL import Image

    fig, twin = _log_legend(), _log_legend()
    for f in (fig, twin):
        f.patch.set_alpha(0.0)
    ours = report_mod._figure_bytes(fig, "png")
    assert Image.open(io.BytesIO(ours)).mode == "RGBA"
    assert _same_picture(ours, _plain(twin))
    assert Image.open(io.BytesIO(report_mod._figure_bytes(_log_legend(), "png"))).mode == "RGB"


def test_png_pixels_are_given_to_pillow_without_a_mode(monkeypatch: pytest.MonkeyPatch) -> None:
    """Pillow 11.3 deprecated ``Image.fromarray(obj, mode)`` (a DeprecationWarning, an error
    under this suite's filterwarnings; 12.0 kept it only where the mode changes the data
    type): the mode follows from the array's shape and dtype, so none is passed.  Both an
    opaque (RGB) and a transparent (RGBA) image."""
    from PIL import Image

    from aeroftc.report._render import _png_bytes

    real = Image.fromarray

    def fromarray(obj: Any, mode: str | None = None) -> Any:
        if mode is not None:
            raise AssertionError("fromarray called with a mode (deprecated in Pillow 11.3)")
        return real(obj)

    monkeypatch.setattr(Image, "fromarray", fromarray)
    rgba = np.full((3, 4, 4), 255, np.uint8)
    rgba[0, 0] = (10, 20, 30, 255)
    for alpha, mode in ((255, "RGB"), (128, "RGBA")):
        rgba[1, 2, 3] = alpha
        img = Image.open(io.BytesIO(_png_bytes(rgba)))
        assert img.mode == mode
        got = np.asarray(img.convert("RGBA"))
        assert np.array_equal(got, rgba)


@pytest.mark.parametrize("rc", [{"savefig.transparent": True}, {"savefig.facecolor": "0.2"},
                                {"savefig.bbox": "tight"}, {"savefig.edgecolor": "red"}])
def test_a_users_savefig_settings_still_shape_the_png(rc: dict[str, Any]) -> None:
    """``savefig`` honours the ``savefig.*`` rcParams (a user's matplotlibrc: transparent,
    another face colour, a tight box); the one-draw PNG is taken only when they are
    matplotlib's defaults, else the figure is saved by ``savefig`` (after the one layout):
    the same picture either way."""
    from matplotlib import rc_context

    with rc_context(rc):
        ours = report_mod._figure_bytes(_log_legend(), "png")
        plain = _plain(_log_legend())
    assert _same_picture(ours, plain)


def test_report_json_of_sections_with_one_id_has_each_key_once(tmp_path: Any) -> None:
    """A hand-made Report may repeat a section id: report.json is still ``to_dict()``'s
    (one ``"a"`` member, the last section's, as the dict gives), not one member per section
    with a repeated key."""
    import json

    from aeroftc.report._model import Report, Section
    from aeroftc.report._render import _json_text

    secs = (Section(id="a", title="one", summary="first"),
            Section(id="a", title="two", summary="second"), Section(id="b", title="three"))
    rep = Report(title="t", model="m", failed="x", builtin=False, loop=None, sections=secs,
                 created_utc="now", version="0", seconds=1.0)
    files = report_mod.write_report(rep, tmp_path / "r")
    keys: list[list[str]] = []

    def pairs(p: list[tuple[str, Any]]) -> dict[str, Any]:
        keys.append([k for k, _ in p])
        return dict(p)

    text = files.json.read_text()
    assert json.loads(text, object_pairs_hook=pairs) == rep.to_dict()
    assert all(len(set(k)) == len(k) for k in keys)
    assert text == _json_text(rep.to_dict()) + "\n"
