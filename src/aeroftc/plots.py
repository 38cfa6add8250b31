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

__all__ = ["plot_power_error", "new_figure", "plot_coverage"]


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
    groups: list[list[int]] = []          # duplicates share one label: "ξ=0,1"
    for s in rec.steps:
        if s.duplicate_of is not None and groups:
            groups[-1].append(s.xi)
        else:
            groups.append([s.xi])
    for g in groups:
        ax.annotate("ξ=" + ",".join(map(str, g)), (eps[g[0]], mu[g[0]]),  # type: ignore
                    textcoords="offset points", xytext=(5, 4), fontsize=8)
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


def plot_coverage(cov: object, *, value: str = "worst_ratio", ax: object = None) -> Figure:
    """Failure-coverage heat map: single failures on the diagonal, pairs off it.

    Cell ``(i, j)`` is the failure of surfaces ``i`` and ``j`` (``i = j``: surface
    ``i`` alone), from an :class:`aeroftc.Coverage` run with ``max_failures >= 2``
    (with 1, only the diagonal is filled).  Colour (log scale) is the selected
    law's ``value``: ``"worst_ratio"`` (worst-case needed/available deflection;
    ``inf`` — a surface with a limit at 0 asked past it — is drawn at the top of
    the scale and marked ``∞``), ``"mu"`` (power) or ``"eps"`` (error).  A cross
    marks a set that is not compensable; a dot, a law inside the limits.
    """
    from matplotlib.colors import LogNorm

    if value not in ("worst_ratio", "mu", "eps"):
        raise ValueError(f"value is {value!r}; expected 'worst_ratio', 'mu' or 'eps'")
    if ax is None:
        fig, ax = new_figure(figsize=(7.2, 6.0))
    else:
        fig = ax.figure  # type: ignore[attr-defined]
    names = list(cov.surfaces)  # type: ignore[attr-defined]
    n = len(names)
    grid = np.full((n, n), np.nan)
    infinite = np.zeros((n, n), dtype=bool)
    cross = np.zeros((n, n), dtype=bool)
    inside = np.zeros((n, n), dtype=bool)
    for k, e in enumerate(cov.entries):  # type: ignore[attr-defined]
        idx = np.flatnonzero(cov.failed_mask[k])  # type: ignore[attr-defined]
        if idx.size > 2:
            continue
        i, j = (int(idx[0]), int(idx[-1]))
        if not e.compensable:
            for a, b in ((i, j), (j, i)):
                cross[a, b] = True
            continue
        v = {"worst_ratio": e.worst_case_ratio, "mu": e.mu, "eps": e.eps}[value]
        for a, b in ((i, j), (j, i)):
            if v == np.inf:
                infinite[a, b] = True
            else:
                grid[a, b] = v
            inside[a, b] = bool(e.within_limits)
    finite = grid[np.isfinite(grid) & (grid > 0)]
    lo = float(finite.min()) if finite.size else 1e-3
    hi = float(finite.max()) if finite.size else 1.0
    if hi <= lo:
        hi = lo * 10
    shown = np.where(infinite, hi, np.where(grid > 0, grid, lo))
    shown = np.where(np.isnan(grid) & ~infinite, np.nan, shown)
    im = ax.imshow(shown, norm=LogNorm(vmin=lo, vmax=hi), cmap="viridis")  # type: ignore
    label = {"worst_ratio": "worst-case deflection / limit", "mu": "power μ",
             "eps": "error ε"}[value]
    fig.colorbar(im, ax=ax, label=label)  # type: ignore[attr-defined]
    for a in range(n):
        for b in range(n):
            if cross[a, b]:
                ax.text(b, a, "✕", ha="center", va="center", color="C3",  # type: ignore
                        fontsize=13, fontweight="bold")
            elif infinite[a, b]:
                ax.text(b, a, "∞", ha="center", va="center", color="w", fontsize=10)  # type: ignore
            elif inside[a, b]:
                ax.plot(b, a, "o", color="w", ms=4)  # type: ignore[attr-defined]
    ax.set_xticks(range(n), names, rotation=60, ha="right", fontsize=8)  # type: ignore
    ax.set_yticks(range(n), names, fontsize=8)  # type: ignore[attr-defined]
    ax.set_title(f"Failure coverage: {cov.model} (diagonal = single failure, "  # type: ignore
                 "✕ = not compensable)", fontsize=9)
    return fig
