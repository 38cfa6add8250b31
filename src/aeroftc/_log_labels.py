"""Log-axis tick labels as plain text (the figures of :mod:`aeroftc.plots`).

matplotlib labels a log axis in mathtext (``$\\mathdefault{10^{-4}}$``); parsing mathtext
(pyparsing) was a tenth of the time the report's figures took to draw, for labels that plain
text with Unicode superscripts draws the same.  This module imports matplotlib: it is
imported only when a figure is made.
"""

from __future__ import annotations

import re
from collections.abc import Collection
from typing import Any

import matplotlib as mpl
from matplotlib import ticker
from matplotlib.figure import Figure

__all__ = ["TextLogFormatter", "log_label_text", "text_log_labels"]

#: matplotlib's log-axis tick labels (``LogFormatterSciNotation``): ``$\mathdefault{…}$``
#: holding ``[-][c\times]b^{e}`` or a plain number.
_MATH_POWER = re.compile(r"^\$\\mathdefault\{(-?)(?:([0-9.]+)\\times)?([0-9]+)"
                         r"\^\{(-?[0-9]+)\}\}\$$")
_MATH_NUMBER = re.compile(r"^\$\\mathdefault\{(-?[0-9.]+)\}\$$")
_SUPERSCRIPT = str.maketrans("0123456789-", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077"
                                            "\u2078\u2079\u207b")


def log_label_text(label: str, minus: str = "\u2212") -> str:
    r"""A log-axis tick label of matplotlib's (mathtext) as plain text with Unicode
    superscripts: ``$\mathdefault{10^{-4}}$`` → ``10⁻⁴``, ``$\mathdefault{2\times10^{0}}$`` →
    ``2×10⁰``, ``$\mathdefault{-10^{3}}$`` → ``−10³``; any other label is returned as it is.
    """
    m = _MATH_POWER.match(label)
    if m:
        sign, coeff, base, exp = m.groups()
        return (minus if sign else "") + (f"{coeff}\u00d7" if coeff else "") + base + \
            exp.translate(_SUPERSCRIPT)
    m = _MATH_NUMBER.match(label)
    if m:
        return m.group(1).replace("-", minus)
    return label


class TextLogFormatter(ticker.Formatter):
    """``inner``'s labels through :func:`log_label_text` (as they are under ``text.usetex``:
    LaTeX has no Unicode superscripts); everything else is ``inner``'s
    (which ticks are labelled, the data format, the offset).  Module-level, so a figure
    that uses it pickles (the report's forked build sends figures back pickled)."""

    def __init__(self, inner: ticker.Formatter) -> None:
        self.inner = inner

    def set_axis(self, axis: Any) -> None:
        super().set_axis(axis)
        self.inner.set_axis(axis)

    def set_locs(self, locs: Any) -> None:
        super().set_locs(locs)
        self.inner.set_locs(locs)

    def __call__(self, x: float, pos: int | None = None) -> str:
        label = self.inner(x, pos)
        if mpl.rcParams["text.usetex"]:
            # LaTeX typesets matplotlib's label (its preamble defines \mathdefault) but has
            # no Unicode superscripts: the figure would not draw
            return label
        return log_label_text(label, "\u2212" if mpl.rcParams["axes.unicode_minus"] else "-")

    def format_data(self, value: float) -> str:
        return self.inner.format_data(value)

    def format_data_short(self, value: float) -> str:
        return self.inner.format_data_short(value)

    def get_offset(self) -> str:
        return self.inner.get_offset()

    def __getattr__(self, name: str) -> Any:
        # the wrapped formatter's own API (LogFormatter.set_base, set_label_minor, …); not
        # for "inner" itself (unpickling asks before it is set)
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)


def text_log_labels(fig: Figure, skip: Collection[Any] = ()) -> Figure:
    """Give every log (and symlog) axis of ``fig`` plain-text tick labels; other axes and
    formatters, and the axes in ``skip`` (a caller's own, beside those a figure function
    drew on), are left alone.  The new formatter keeps the place of the scale's default: a
    later ``set_xscale``/``set_yscale`` replaces it as it would have replaced matplotlib's.
    Returns ``fig``."""
    for ax in fig.axes:
        if any(ax is a for a in skip):
            continue
        for axis in (ax.xaxis, ax.yaxis):
            if type(axis.get_major_formatter()) is ticker.LogFormatterSciNotation:
                default = axis.isDefault_majfmt
                axis.set_major_formatter(TextLogFormatter(axis.get_major_formatter()))
                axis.isDefault_majfmt = default
            if type(axis.get_minor_formatter()) is ticker.LogFormatterSciNotation:
                default = axis.isDefault_minfmt
                axis.set_minor_formatter(TextLogFormatter(axis.get_minor_formatter()))
                axis.isDefault_minfmt = default
    return fig
