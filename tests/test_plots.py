"""Figures are built from result objects (no pyplot state) and show what they claim."""

from __future__ import annotations

import numpy as np

import aeroftc
from aeroftc import plots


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
