"""Figures are built from result objects (no pyplot state) and show what they claim."""

from __future__ import annotations

import numpy as np

import aeroftc
from aeroftc import plots
from aeroftc._log_labels import log_label_text


def test_power_error_chart() -> None:
    rec = aeroftc.reconfigure(aeroftc.airliner(), "stabilizer")
    fig = plots.plot_power_error(rec)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    offsets = np.vstack([c.get_offsets() for c in ax.collections if len(c.get_offsets())])
    mus = {round(float(y), 6) for _, y in offsets}
    assert round(rec.selected.mu, 6) in mus and round(rec.steps[0].mu, 6) in mus
    assert any(abs(line.get_ydata()[0] - rec.mu_max) < 1e-12 for line in ax.get_lines()
               if len(line.get_ydata()) == 2)
    fig.canvas.draw()                       # renders without error on the Agg canvas


_FROM_SUPERSCRIPT = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")


def _label_value(text: str) -> float:
    """The number a plain-text log label (``−2×10⁻³``) says, read back independently."""
    text = text.replace("\u2212", "-")
    sign = -1.0 if text.startswith("-") else 1.0
    text = text.lstrip("-")
    coeff, _, power = text.rpartition("×")
    digits = power.rstrip("⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
    exp = power[len(digits):].translate(_FROM_SUPERSCRIPT)
    value = float(digits) if not exp else float(digits) ** int(exp)
    return sign * (float(coeff) if coeff else 1.0) * value


def test_log_labels_as_text_say_matplotlibs_numbers() -> None:
    """Every label matplotlib's log formatters give (decades, minor 2…9×10ᵏ, symlog's
    negative and zero) becomes plain text that reads back as the tick's value."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import LogFormatterSciNotation

    ax = Figure().add_subplot()
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlim(-1e30, 1e30)
    fmt = LogFormatterSciNotation(labelOnlyBase=False)
    fmt.set_axis(ax.xaxis)
    seen = 0
    for k in range(-25, 26):
        for c in (1, 2, 3, 5, 9):
            for x in (c * 10.0 ** k, -c * 10.0 ** k):
                label = fmt(x)
                text = log_label_text(label)
                if not label.startswith("$") or "^" not in label:
                    continue
                assert "$" not in text and "\\" not in text, (label, text)
                assert np.isclose(_label_value(text), x, rtol=1e-12), (label, text, x)
                seen += 1
    assert seen > 400
    assert log_label_text(fmt(0.0)) == "0"
    assert log_label_text("$\\mathdefault{10^{0.50}}$") == "$\\mathdefault{10^{0.50}}$"
    assert log_label_text("plain") == "plain"


def test_figures_draw_log_labels_without_mathtext() -> None:
    """The log axes of a figure function are labelled in plain text after drawing (the
    formatter matplotlib sets would give ``$\\mathdefault{10^{k}}$``), same tick places."""
    from matplotlib.ticker import LogFormatterSciNotation

    rec = aeroftc.reconfigure(aeroftc.airliner(), "stabilizer")
    fig = plots.plot_power_error(rec)
    fig.canvas.draw()
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels() if t.get_text()]
    assert labels and not any("$" in t for t in labels)
    assert any("10" in t and t[-1] in "⁰¹²³⁴⁵⁶⁷⁸⁹" for t in labels)
    plain = LogFormatterSciNotation()
    plain.set_axis(ax.xaxis)
    ticks = ax.get_xticks()
    ours = [t.get_text() for t in ax.get_xticklabels()]
    assert [log_label_text(plain(x)) for x in ticks] == ours


def test_a_figure_function_given_an_axes_leaves_the_figures_other_axes_alone() -> None:
    """With ``ax=``, the plain-text log labels go on the axes the function drew, not on the
    caller's other axes of the same figure (their formatters are the caller's); and the
    formatter stays the scale's default: a later ``set_xscale`` replaces it as before."""
    from matplotlib.ticker import LogFormatterSciNotation, ScalarFormatter

    from aeroftc._log_labels import TextLogFormatter

    rec = aeroftc.reconfigure(aeroftc.airliner(), "stabilizer")
    fig, (mine, theirs) = plots.new_figure(ncols=2)
    mine.set_yscale("log")
    mine.plot([1, 2, 3], [1.0, 10.0, 100.0])
    before = (mine.xaxis.get_major_formatter(), mine.yaxis.get_major_formatter(),
              mine.yaxis.get_minor_formatter())
    assert type(before[1]) is LogFormatterSciNotation
    assert plots.plot_power_error(rec, ax=theirs) is fig
    assert (mine.xaxis.get_major_formatter(), mine.yaxis.get_major_formatter(),
            mine.yaxis.get_minor_formatter()) == before
    assert isinstance(theirs.xaxis.get_major_formatter(), TextLogFormatter)
    theirs.set_xscale("linear")
    assert type(theirs.xaxis.get_major_formatter()) is ScalarFormatter


def test_log_labels_stay_mathtext_under_usetex() -> None:
    """With ``text.usetex`` the labels go to LaTeX, which has no Unicode superscripts
    (``⁻``, ``⁴``…: "Unicode character not set up for use with LaTeX", the figure would not
    draw); matplotlib's own labels (``$\\mathdefault{10^{-4}}$``, which its TeX preamble
    defines) are kept then.  Without usetex: plain text."""
    import matplotlib as mpl
    from matplotlib.figure import Figure
    from matplotlib.ticker import LogFormatterSciNotation

    from aeroftc._log_labels import text_log_labels

    ax = Figure().add_subplot()
    ax.set_xscale("log")
    ax.set_xlim(1e-5, 1e3)
    text_log_labels(ax.figure)
    ours = ax.xaxis.get_major_formatter()
    plain = LogFormatterSciNotation()
    plain.set_axis(ax.xaxis)
    for x in (1e-4, 1.0, 100.0):
        with mpl.rc_context({"text.usetex": True}):
            assert ours(x) == plain(x) and "$" in ours(x)
        assert ours(x) == log_label_text(plain(x)) and "$" not in ours(x)


def test_text_log_formatter_keeps_the_log_formatters_api() -> None:
    """The wrapper answers the wrapped log formatter's own methods and pickles."""
    import pickle

    from matplotlib.ticker import LogFormatterSciNotation

    from aeroftc._log_labels import TextLogFormatter

    inner = LogFormatterSciNotation()
    f = TextLogFormatter(inner)
    f.set_base(2.0)                      # LogFormatter's, not Formatter's
    assert inner._base == 2.0
    f.set_label_minor(True)
    assert inner.labelOnlyBase is True
    g = pickle.loads(pickle.dumps(f))
    assert isinstance(g.inner, LogFormatterSciNotation) and g.inner._base == 2.0
