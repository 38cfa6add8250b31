"""Figures.  Every function takes a result object and returns a matplotlib Figure.

This module imports results, never the other way round; numbers never depend
on matplotlib being importable.  Figures are built with the object-oriented
API (no pyplot global state), so they are safe in scripts and servers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .reconfiguration import Reconfiguration

__all__ = ["plot_power_error", "new_figure"]


def new_figure(*, nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] = (6.4, 4.4),
               **kw: object) -> tuple[Figure, object]:
    """A matplotlib Figure (Agg canvas, not registered with pyplot) and its axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, **kw)
    return fig, axes


def plot_power_error(rec: Reconfiguration, *, ax: object = None) -> Figure:
    """Paper 1's Fig. 1: power ``μ(ξ)`` against error ``ε(ξ)`` of every law.

    Admissible laws are filled, the selected one ringed; the line ``μ = μ_max``
    is drawn.  Both axes are logarithmic (values below 1e-16 are drawn at 1e-16).
    """
    if ax is None:
        fig, ax = new_figure()
    else:
        fig = ax.figure  # type: ignore[attr-defined]
    floor = 1e-16
    mu = np.array([max(s.mu, floor) for s in rec.steps])
    eps = np.array([max(s.eps, floor) for s in rec.steps])
    adm = np.array([s.admissible for s in rec.steps])
    ax.plot(eps, mu, "-", color="0.6", lw=1, zorder=1)  # type: ignore[attr-defined]
    ax.scatter(eps[~adm], mu[~adm], facecolors="none", edgecolors="C3",  # type: ignore
               label="not admissible", zorder=2)
    ax.scatter(eps[adm], mu[adm], color="C0", label="admissible (μ ≤ μ_max)", zorder=2)  # type: ignore
    for s, x, y in zip(rec.steps, eps, mu, strict=True):
        tag = f"ξ={s.xi}" + (" (=prev)" if s.duplicate_of is not None else "")
        ax.annotate(tag, (x, y), textcoords="offset points", xytext=(5, 4),  # type: ignore
                    fontsize=8)
    if rec.selected is not None:
        ax.scatter([eps[rec.selected.xi]], [mu[rec.selected.xi]], s=160,  # type: ignore
                   facecolors="none", edgecolors="k", label=f"selected ξ={rec.selected.xi}")
    ax.axhline(rec.mu_max, color="C2", ls="--", lw=1, label=f"μ_max = {rec.mu_max:.4g}")  # type: ignore
    ax.set_xscale("log")  # type: ignore[attr-defined]
    ax.set_yscale("log")  # type: ignore[attr-defined]
    ax.set_xlabel("error ε = ‖B − B_f H‖_F")  # type: ignore[attr-defined]
    ax.set_ylabel("power μ = ‖K‖_F")  # type: ignore[attr-defined]
    ax.set_title(f"Power–error chart: {rec.model}, failed {rec.failure.label()}")  # type: ignore
    ax.legend(fontsize=8)  # type: ignore[attr-defined]
    ax.grid(True, which="both", alpha=0.3)  # type: ignore[attr-defined]
    return fig
