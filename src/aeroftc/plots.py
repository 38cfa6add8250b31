"""Figures.  Every function takes a result object and returns a matplotlib Figure.

This module imports results, never the other way round; numbers never depend
on matplotlib being importable.  Figures are built with the object-oriented
API (no pyplot global state), so they are safe in scripts and servers.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, ParamSpec, cast

import numpy as np

if TYPE_CHECKING:  # annotations only: importing this module does not import matplotlib
    from typing import Protocol

    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from xarray import Dataset

    from .closed_loop import ReconfiguredStudy
    from .coverage import Coverage
    from .front import ParetoFront
    from .margins import DiskMargins
    from .reconfiguration import Reconfiguration
    from .regions import MarginDependence, StabilityRegion
    from .simulation import SimulationBatch, SimulationResult
    from .stability import CharacteristicLoci, LoopMargins, ReturnDifference

    class _PowerError(Protocol):
        """A law with a power ``mu`` and an error ``eps`` (as plot_front marks it)."""

        @property
        def mu(self) -> float: ...
        @property
        def eps(self) -> float: ...


__all__ = ["plot_power_error", "plot_coverage",
           "plot_simulation", "plot_simulation_comparison", "plot_simulation_batch", "plot_front",
           "plot_stability_region", "plot_disk_margins", "plot_reconfigured",
           "plot_loop_margins", "plot_return_difference", "plot_characteristic_loci"]


_P = ParamSpec("_P")

def _text_log_labels(fig: Figure, skip: Sequence[Axes] = ()) -> Figure:
    """Give every log (and symlog) axis of ``fig`` but those in ``skip`` plain-text tick
    labels (see :mod:`aeroftc._log_labels`); other axes and formatters are left alone."""
    from ._log_labels import text_log_labels

    return text_log_labels(fig, skip)


def _figure(fn: Callable[_P, Figure]) -> Callable[_P, Figure]:
    """A public figure function: the log-axis labels of the axes it made or was given
    (``ax=``, keyword-only in every one) as plain text; the caller's other axes of that
    figure keep their formatters."""

    @functools.wraps(fn)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> Figure:
        ax = kwargs.get("ax")
        others = () if ax is None else \
            [a for a in _figure_of(cast("Axes", ax)).axes if a is not ax]
        return _text_log_labels(fn(*args, **kwargs), others)

    return wrapper


def new_figure(*, nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] = (6.4, 4.4),
               **kw: Any) -> tuple[Figure, Any]:
    """A matplotlib Figure (Agg canvas, not registered with pyplot) and its axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, **kw)
    return fig, axes


def _figure_of(ax: Axes) -> Figure:
    """The figure ``ax`` draws on (a ``SubFigure`` is returned as it is: it draws the same)."""
    return cast("Figure", ax.figure)


@_figure
def plot_power_error(rec: Reconfiguration, *, ax: Axes | None = None) -> Figure:
    """Paper 1's Fig. 1: power ``μ(ξ)`` against error ``ε(ξ)`` of every law.

    Admissible laws are filled, the selected one ringed; the line ``μ = μ_max``
    is drawn.  Both axes are logarithmic (values below 1e-16 are drawn at 1e-16).
    """
    if ax is None:
        fig, ax = new_figure()
    else:
        fig = _figure_of(ax)
    floor = 1e-16
    mu = np.array([max(s.mu, floor) for s in rec.steps])
    eps = np.array([max(s.eps, floor) for s in rec.steps])
    adm = np.array([s.admissible for s in rec.steps])
    ax.plot(eps, mu, "-", color="0.6", lw=1, zorder=1)
    ax.scatter(eps[~adm], mu[~adm], facecolors="none", edgecolors="C3",
               label="not admissible", zorder=2)
    ax.scatter(eps[adm], mu[adm], color="C0", label="admissible (μ ≤ μ_max)", zorder=2)
    groups: list[list[int]] = []          # duplicates share one label: "ξ=0,1"
    for s in rec.steps:
        if s.duplicate_of is not None and groups:
            groups[-1].append(s.xi)
        else:
            groups.append([s.xi])
    for g in groups:
        ax.annotate("ξ=" + ",".join(map(str, g)), (eps[g[0]], mu[g[0]]),
                    textcoords="offset points", xytext=(5, 4), fontsize=8)
    if rec.selected is not None:
        ax.scatter([eps[rec.selected.xi]], [mu[rec.selected.xi]], s=160,
                   facecolors="none", edgecolors="k", label=f"selected ξ={rec.selected.xi}")
    ax.axhline(rec.mu_max, color="C2", ls="--", lw=1, label=f"μ_max = {rec.mu_max:.4g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("error ε = ‖B − B_f H‖_F")
    ax.set_ylabel("power μ = ‖K‖_F")
    ax.set_title(f"Power–error chart: {rec.model}, failed {rec.failure.label()}")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    return fig


@_figure
def plot_coverage(cov: Coverage, *, value: str = "worst_ratio", ax: Axes | None = None) -> Figure:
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
        fig = _figure_of(ax)
    names = list(cov.surfaces)
    n = len(names)
    grid = np.full((n, n), np.nan)
    infinite = np.zeros((n, n), dtype=bool)
    cross = np.zeros((n, n), dtype=bool)
    inside = np.zeros((n, n), dtype=bool)
    for k, e in enumerate(cov.entries):
        idx = np.flatnonzero(cov.failed_mask[k])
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
    im = ax.imshow(shown, norm=LogNorm(vmin=lo, vmax=hi), cmap="viridis")
    label = {"worst_ratio": "worst-case deflection / limit", "mu": "power μ",
             "eps": "error ε"}[value]
    fig.colorbar(im, ax=ax, label=label)
    for a in range(n):
        for b in range(n):
            if cross[a, b]:
                ax.text(b, a, "✕", ha="center", va="center", color="C3",
                        fontsize=13, fontweight="bold")
            elif infinite[a, b]:
                ax.text(b, a, "∞", ha="center", va="center", color="w", fontsize=10)
            elif inside[a, b]:
                ax.plot(b, a, "o", color="w", ms=4)
    ax.set_xticks(range(n), names, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(n), names, fontsize=8)
    ax.set_title(f"Failure coverage: {cov.model} (diagonal = single failure, "
                 "✕ = not compensable)", fontsize=9)
    return fig


# -- time simulation (issue 3) ----------------------------------------------
_UNITS = {"V": "", "alpha": "deg", "theta": "deg", "beta": "deg", "gamma": "deg",
          "omega_x": "deg/s", "omega_y": "deg/s", "omega_z": "deg/s"}


def _shade_limits(ax: Axes, lo: float, hi: float) -> None:
    """Draw a surface's limits: dashed lines, the region beyond them shaded red."""
    y0, y1 = ax.get_ylim()
    fin = [v for v in (lo, hi) if np.isfinite(v)]
    if fin:
        y0, y1 = min([y0, *fin]), max([y1, *fin])
        pad = 0.06 * (y1 - y0 if y1 > y0 else 1.0)
        y0, y1 = y0 - pad, y1 + pad
        ax.set_ylim(y0, y1)
    if np.isfinite(hi):
        ax.axhspan(hi, y1, color="C3", alpha=0.12, lw=0)
        ax.axhline(hi, color="C3", ls="--", lw=0.8)
    if np.isfinite(lo):
        ax.axhspan(y0, lo, color="C3", alpha=0.12, lw=0)
        ax.axhline(lo, color="C3", ls="--", lw=0.8)


def _label_time_axes(axes: Any, used: Sequence[int]) -> None:
    """Time label and tick labels on the last used axis of each column."""
    for j, k in enumerate(used):
        ax = axes[k - 1][j]
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.set_xlabel("t (s)", fontsize=8)


def _state_label(name: str) -> str:
    unit = _UNITS.get(name, "")
    return f"{name} ({unit})" if unit else name


def _default_panels(results: Sequence[SimulationResult], states: Sequence[str] | None,
                    surfaces: Sequence[str] | None) -> tuple[Sequence[str], Sequence[str]]:
    """The panels :func:`plot_simulation` and :func:`plot_simulation_batch` draw when not
    given: the four states with the largest peak over every run, and the (first six)
    surfaces some run asked to move."""
    first = results[0]
    if states is None:
        peaks = np.max([np.max(np.abs(r.states), axis=0) for r in results], axis=0)
        order = np.argsort(-peaks)
        states = [first.state_names[k] for k in order[:4] if peaks[k] > 0] or \
            list(first.state_names[:1])
    if surfaces is None:
        moved = np.max([np.max(np.abs(r.demand_deg), axis=0) for r in results], axis=0) > 1e-9
        surfaces = [s for s, m in zip(first.surfaces, moved, strict=True) if m][:6] or \
            list(first.surfaces[:1])
    return states, surfaces


def _panel_grid(states: Sequence[str], surfaces: Sequence[str], row_height: float,
                pad: float) -> tuple[Figure, Any, list[tuple[int, int, str, Axes]]]:
    """The two-column figure of the simulation plots: states on the left, surfaces on the
    right, one panel per name, the axes a shorter column does not use hidden; returns the
    figure, its axes grid and ``(row, column, name, ax)`` of every panel, row by row."""
    rows = max(len(states), len(surfaces))
    fig, axes = new_figure(nrows=rows, ncols=2, figsize=(10.0, row_height * rows + pad),
                           sharex=True, squeeze=False)
    panels = []
    for i in range(rows):
        for j, names in enumerate((states, surfaces)):
            if i >= len(names):
                axes[i][j].set_visible(False)
            else:
                panels.append((i, j, names[i], axes[i][j]))
    return fig, axes, panels


@_figure
def plot_simulation(result: SimulationResult, *, states: Sequence[str] | None = None,
                    surfaces: Sequence[str] | None = None) -> Figure:
    """States and surface deflections against time, the limit bands shaded.

    Left column: the states (default: the four with the largest peak relative
    to the largest).  Right column: each surface's actual deflection (solid) and
    demand (dashed), with the region beyond its position limits shaded
    (default: the surfaces that were asked to move).
    """
    states, surfaces = _default_panels([result], states, surfaces)
    fig, axes, panels = _panel_grid(states, surfaces, 1.9, 0.8)
    t = result.time
    for i, j, name, ax in panels:
        if j == 0:
            ax.plot(t, result.state(name), color="C0", lw=1.2)
            ax.set_ylabel(_state_label(name), fontsize=8)
        else:
            use = result.use(name)
            ax.plot(t, result.demand(name), color="C1", ls="--", lw=1.0, label="demand")
            ax.plot(t, result.deflection(name), color="C0", lw=1.2, label="actual")
            _shade_limits(ax, use.lower_deg, use.upper_deg)
            ax.set_ylabel(f"{name} (deg)", fontsize=8)
            if i == 0:
                ax.legend(fontsize=7, loc="best")
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    _label_time_axes(axes, [len(states), len(surfaces)])
    fig.suptitle(f"{result.model}: {result.label}", fontsize=10)
    return fig


@_figure
def plot_simulation_comparison(
    results: Sequence[SimulationResult], *,
    states: Sequence[str] = ("alpha", "theta", "omega_z"),
    surfaces: Sequence[str] = ("elevator_left", "aileron_left", "spoiler_left"),
    title: str | None = None,
) -> Figure:
    """Several runs overlaid: paper 1's Fig. 2 (healthy / pseudo-inverse / approximate law).

    Left column: the states of every run.  Right column: each run's actual
    deflection (solid) and demand (dashed) per surface, with the region beyond
    the limits shaded.  Runs must share the model's surfaces.
    """
    if not results:
        raise ValueError("plot_simulation_comparison needs at least one result")
    fig, axes, panels = _panel_grid(states, surfaces, 2.1, 0.9)
    styles = ["-", "-", "-", "-."]
    for _, j, name, ax in panels:
        for k, r in enumerate(results):
            color = f"C{k}"
            if j == 0:
                ax.plot(r.time, r.state(name), color=color, lw=1.3,
                        ls=styles[k % len(styles)], label=r.label)
            else:
                ax.plot(r.time, r.deflection(name), color=color, lw=1.3, label=r.label)
                ax.plot(r.time, r.demand(name), color=color, lw=0.9, ls="--")
        if j == 0:
            ax.set_ylabel(_state_label(name), fontsize=8)
        else:
            use = results[0].use(name)
            _shade_limits(ax, use.lower_deg, use.upper_deg)
            ax.set_ylabel(f"{name} (deg)", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7, loc="best")
    _label_time_axes(axes, [len(states), len(surfaces)])
    head = title or f"{results[0].model}: " + " / ".join(r.label for r in results)
    fig.suptitle(head + "\ndeflections: solid = actual, dashed = demand; red = beyond the limits",
                 fontsize=9)
    return fig


@_figure
def plot_simulation_batch(batch: SimulationBatch, *, states: Sequence[str] | None = None,
                          surfaces: Sequence[str] | None = None, lines: int = 8) -> Figure:
    """The envelope of a batch's runs: states and surface deflections against time.

    Left column: the states (default: the four with the largest peak over every run).
    Right column: the actual deflection of each surface (default: the surfaces some run
    asked to move), with the region beyond the model's position limits shaded.  The band
    is the envelope (min … max over the runs, at each time); with at most ``lines`` runs
    each run is also drawn and labelled, beyond that only the band and its bounds.
    A batch simulated with ``keep="summary"`` has no histories to draw (a ``ValueError``).
    """
    results = list(batch)
    if not results:
        raise ValueError("plot_simulation_batch: the batch has no runs")
    t = results[0].time
    if t.size < 2:
        raise ValueError("plot_simulation_batch: the batch keeps only the final sample "
                         "(keep='summary'); run simulate_many with keep='all' to plot histories")
    if any(r.time.shape != t.shape or not np.array_equal(r.time, t) for r in results):
        raise ValueError("plot_simulation_batch: the runs have different time grids")
    states, surfaces = _default_panels(results, states, surfaces)
    cols = [[np.stack([r.state(n) for r in results]) for n in states],
            [np.stack([r.deflection(n) for r in results]) for n in surfaces]]   # (runs, N)
    fig, axes, panels = _panel_grid(states, surfaces, 1.9, 0.9)
    each = len(results) <= lines
    for i, j, name, ax in panels:
        Y = cols[j][i]
        ax.fill_between(t, Y.min(axis=0), Y.max(axis=0), color="C0", alpha=0.2, lw=0,
                        label=f"envelope of {len(results)} runs")
        if each:
            for k, r in enumerate(results):
                ax.plot(t, Y[k], color=f"C{k + 1}", lw=1.0, label=r.label)
        else:
            ax.plot(t, Y.min(axis=0), color="C0", lw=0.8)
            ax.plot(t, Y.max(axis=0), color="C0", lw=0.8)
        if j == 0:
            ax.set_ylabel(_state_label(name), fontsize=8)
        else:
            uses = [r.use(name) for r in results]
            _shade_limits(ax, min(u.lower_deg for u in uses), max(u.upper_deg for u in uses))
            ax.set_ylabel(f"{name} (deg)", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7, loc="best")
    _label_time_axes(axes, [len(states), len(surfaces)])
    fig.suptitle(f"{results[0].model}: {len(results)} runs — band = min … max over the runs; "
                 "red = beyond the limits", fontsize=9)
    return fig


@_figure
def plot_front(front: ParetoFront, rec: Reconfiguration | None = None, *,
               laws: Sequence[tuple[str, _PowerError]] = (), ax: Axes | None = None) -> Figure:
    """The continuous power–error front with paper 1's discrete steps on it.

    ``front`` is an :class:`aeroftc.ParetoFront`; ``rec`` (optional) the
    :class:`aeroftc.Reconfiguration` whose steps ``(ε(ξ), μ(ξ))`` are marked
    (they lie on or above the front); ``laws`` are extra ``(label, law)``
    pairs with ``.mu`` and ``.eps`` (e.g. constrained optima).  Error on a log
    axis (errors below 1e-9 of ``‖ΔB‖_F``, rounding zeros, drawn at that floor),
    power on a linear one.
    """
    if ax is None:
        fig, ax = new_figure()
    else:
        fig = _figure_of(ax)
    mu, eps = front.curve(400)
    fm = 0.0
    fe = 1e-9 * max(float(front.eps_zero), 1e-300)
    ax.plot(np.maximum(eps, fe), np.maximum(mu, fm), "-", color="C0", lw=1.6,
            label="front ε*(μ) (Tikhonov filter factors)")
    if rec is not None:
        pts = [(max(s.eps, fe), max(s.mu, fm), s.xi) for s in rec.distinct_steps()]
        e, m, xi = zip(*pts, strict=True)
        ax.plot(e, m, "s", color="C3", ms=6, mfc="none",
                label="paper 1 steps ξ (eq. 28)")
        for x, y, k in pts:
            ax.annotate(f"ξ={k}", (x, y), textcoords="offset points",
                        xytext=(5, 4), fontsize=8)
        ax.axhline(rec.mu_max, color="C2", ls="--", lw=1,
                   label=f"μ_max = {rec.mu_max:.4g}")
    for k, (label, law) in enumerate(laws):
        ax.plot([law.eps], [law.mu], marker="o^vD*"[k % 5], ls="none",
                color=f"C{(k + 4) % 10}", ms=7, label=label)
    ax.set_xscale("log")
    ax.set_xlabel("error ε = ‖B − B_f H‖_F")
    ax.set_ylabel("power μ = ‖K‖_F")
    ax.set_ylim(bottom=0)
    ax.set_title(f"Power–error front: {front.model}, failed "
                 f"{front.failure.label()}", fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    return fig


_METHOD_STYLE = {
    "loop_at_a_time": dict(marker="o", s=14, facecolors="none"),
    "return_difference": dict(marker="x", s=12),
    "characteristic_loci": dict(marker="+", s=18),
    "poles": dict(marker=".", s=6),
}


@_figure
def plot_stability_region(region: StabilityRegion, *, ax: Axes | None = None, methods: bool = True,
                          nominal: tuple[float, float] | None = (1.0, 1.0)) -> Figure:
    """Paper 2's Fig. 3: the stability domain in the plane of two channel gains.

    The exact domain (D-decomposition) is shaded and its boundary drawn as
    lines (solid: complex pair ``±jω``; dashed: real root ``s = 0`` / ``z = 1``;
    dotted: ``z = −1`` or ``ω → ∞``); the boundary points each of paper 2's
    methods found on the grid are overlaid with one marker per method, so
    coinciding boundaries show as markers on the line.

    Parameters
    ----------
    region : StabilityRegion
        Result of :func:`aeroftc.stability_region`.
    ax : matplotlib Axes, optional
        Draw into these axes.
    methods : bool
        Overlay the methods' boundaries.
    nominal : (float, float) or None
        Mark this gain pair (default the nominal gains 1, 1).
    """
    if ax is None:
        fig, ax = new_figure(figsize=(6.4, 5.0))
    else:
        fig = _figure_of(ax)
    from matplotlib.colors import ListedColormap

    k1, k2 = region.k1, region.k2
    ax.pcolormesh(k1, k2, region.stable.T.astype(float),
                  cmap=ListedColormap(["#f4d6d6", "#d8ecd8"]), vmin=0, vmax=1,
                  shading="nearest", rasterized=True)
    styles = {"complex": "-", "real": "--", "nyquist": ":", "infinity": ":"}
    seen = set()
    for c in region.boundary:
        label = None
        if c.kind not in seen:
            seen.add(c.kind)
            label = {"complex": "exact boundary (pole pair ±jω)",
                     "real": "exact boundary (real root s = 0)" if not region.discrete
                     else "exact boundary (z = 1)",
                     "nyquist": "exact boundary (z = −1)",
                     "infinity": "exact boundary (ω → ∞)"}[c.kind]
        ax.plot(c.k1, c.k2, styles[c.kind], color="k", lw=1.3, label=label)
    if methods:
        for i, (name, dom) in enumerate(region.methods.items()):
            base = name.split("[")[0]
            style: dict[str, Any] = dict(_METHOD_STYLE.get(base, dict(marker="s", s=8)))
            color = f"C{i}"
            if style.get("facecolors") == "none":
                style["edgecolors"] = color
            else:
                style["color"] = color
            ax.scatter(dom.k1, dom.k2, label=name.replace("_", " "), zorder=3,
                       linewidths=0.8, **style)
    if nominal is not None:
        ax.plot([nominal[0]], [nominal[1]], "k*", ms=9, label="nominal gains")
    ax.set_xlim(k1[0], k1[-1])
    ax.set_ylim(k2[0], k2[-1])
    n1, n2 = region.channel_names
    ax.set_xlabel(f"gain of the {n1} channel")
    ax.set_ylabel(f"gain of the {n2} channel")
    ax.set_title("Stability domain (green: stable) — exact and by each method",
                 fontsize=10)
    ax.legend(fontsize=7, loc="upper right", framealpha=0.9)
    return fig


@_figure
def plot_disk_margins(dm: DiskMargins, *, ax: Axes | None = None, alpha_max: float = 3.0) -> Figure:
    """Disk margin against frequency: each loop alone and all loops at once.

    Curves ``α_i(ω) = 1/|M_ii(jω)|`` (one channel perturbed) and the multiloop
    ``1/μ_upper(ω)`` of an :class:`aeroftc.DiskMargins` result; the minima
    (the reported margins) are marked.  Values above ``alpha_max`` are clipped.
    """
    if ax is None:
        fig, ax = new_figure()
    else:
        fig = _figure_of(ax)
    w = np.asarray(dm.omega)
    for i, lat in enumerate(dm.loop_at_a_time):
        a = np.minimum(dm.loop_alpha[i], alpha_max)
        ax.semilogx(w, a, lw=1.2, label=f"{lat.channels[0]} alone: α = {lat.alpha:.3g}")
        if np.isfinite(lat.frequency) and lat.alpha <= alpha_max:
            ax.plot([lat.frequency], [lat.alpha], "o", ms=4, color=ax.lines[-1].get_color())
    m = dm.multiloop
    ax.semilogx(w, np.minimum(dm.multiloop_alpha, alpha_max), "k--", lw=1.5,
                label=f"all at once: α = {m.alpha:.3g} (α⁺ = {m.alpha_upper:.3g})")
    if np.isfinite(m.frequency) and m.alpha <= alpha_max:
        ax.plot([m.frequency], [m.alpha], "ks", ms=6)
    ax.set_ylim(0, alpha_max * 1.05)
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("disk margin α(ω)")
    ax.set_title(f"Disk margins of {dm.name} at the {dm.at} (σ = {dm.skew:g})",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return fig


@_figure
def plot_reconfigured(study: ReconfiguredStudy, *, ax: Axes | None = None) -> Figure:
    """Disk margins of each closed loop of an :class:`aeroftc.ReconfiguredStudy`.

    Bars: the loop-at-a-time margin of every law channel and the multiloop
    margin, per case (healthy, failed without reconfiguration, pseudo-inverse,
    selected, each ξ); an unstable case is drawn at 0 and labelled.  The power
    ``μ`` and error ``ε`` of each case's ``H`` are printed under its name.
    """
    if ax is None:
        fig, ax = new_figure(figsize=(9.0, 4.8))
    else:
        fig = _figure_of(ax)
    cases = [c for c in study.cases if c.disk is not None]
    if not cases:
        raise ValueError("the study has no disk margins; run reconfigured_cases(margins=True)")
    disks = [c.disk for c in cases if c.disk is not None]   # the same list, typed
    names = [d.channels[0] for d in disks[0].loop_at_a_time] + ["all at once"]
    x = np.arange(len(cases))
    width = 0.8 / len(names)
    for j, nm in enumerate(names):
        vals = []
        for disk in disks:
            if nm == "all at once":
                vals.append(disk.multiloop.alpha)
            else:
                vals.append(next(d.alpha for d in disk.loop_at_a_time if d.channels[0] == nm))
        ax.bar(x + (j - (len(names) - 1) / 2) * width, np.minimum(vals, 2.5), width,
               label=nm, color="0.2" if nm == "all at once" else None)
    short = {"healthy": "healthy", "failed, no reconfiguration": "no reconf.",
             "pseudo-inverse": "pinv ξ=0"}
    labels = []
    for c in cases:
        name = short.get(c.label, f"selected ξ={c.xi}" if c.label == "selected" else
                         c.label.replace("xi=", "ξ="))
        extra = "" if np.isnan(c.mu) else f"\nμ={c.mu:.3g}\nε={c.eps:.2g}"
        labels.append(f"{name}{extra}" + ("" if c.stable else "\nUNSTABLE"))
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylabel("disk margin α (input, σ = 0)")
    ax.set_title(f"{study.model}, failed {'+'.join(study.failed)}: closed loop with "
                 f"{study.controller}", fontsize=9)
    ax.legend(fontsize=7, ncols=len(names))
    ax.grid(True, axis="y", alpha=0.3)
    return fig


@_figure
def plot_loop_margins(margins: LoopMargins) -> Figure:
    """Bode plot of each loop broken at its plant input, the others closed, with margins.

    One column per channel of an :class:`aeroftc.LoopMargins` result: ``|l_i(jω)|``
    (dB) above, phase (deg, unwrapped) below; the gain-margin frequency, the
    phase-margin crossover and the 0 dB / −180° lines are marked (paper 2, eqs. 7, 9–12).
    """
    chans = list(margins.channels)
    fig, axes = new_figure(nrows=2, ncols=len(chans), figsize=(4.2 * len(chans), 5.2),
                           squeeze=False)
    for j, c in enumerate(chans):
        w = np.asarray(c.omega)
        r = np.asarray(c.response)
        ok = (w > 0) & np.isfinite(r) & (r != 0)
        # show up to 30x the highest crossing (beyond, a delay only spins the phase)
        cross = [x for x in (*c.gain_crossings, *c.phase_crossings) if np.isfinite(x) and x > 0]
        if cross:
            ok &= w <= 30.0 * max(cross)
        w, r = w[ok], r[ok]
        mag = 20 * np.log10(np.abs(r))
        ph = np.degrees(np.unwrap(np.angle(r)))
        am, ap = axes[0, j], axes[1, j]
        am.semilogx(w, mag, lw=1.2)
        ap.semilogx(w, ph, lw=1.2)
        am.axhline(0.0, color="0.5", lw=0.8, ls="--")
        for k in range(int(np.floor(ph.min() / 360.0)) - 1, int(np.ceil(ph.max() / 360.0)) + 1):
            if ph.min() <= -180 + 360 * k <= ph.max():
                ap.axhline(-180 + 360 * k, color="0.5", lw=0.8, ls="--")
        if np.isfinite(c.gain_margin_frequency):
            am.axvline(c.gain_margin_frequency, color="C3", lw=0.8)
            am.annotate(f"GM = {c.gain_margin:.3g} ({20 * np.log10(c.gain_margin):.1f} dB)",
                        (c.gain_margin_frequency, -20 * np.log10(c.gain_margin)),
                        fontsize=7, color="C3", xytext=(4, -10), textcoords="offset points")
        if np.isfinite(c.phase_margin_frequency):
            ap.axvline(c.phase_margin_frequency, color="C2", lw=0.8)
            y = ph[np.argmin(np.abs(w - c.phase_margin_frequency))]
            ap.annotate(f"PM = {c.phase_margin_deg:.3g}°, DM = {c.delay_margin_s:.3g} s",
                        (c.phase_margin_frequency, y),
                        fontsize=7, color="C2", xytext=(4, 6), textcoords="offset points")
        am.set_title(f"loop '{c.name}' broken, others closed"
                     + ("" if c.stable else " — UNSTABLE"), fontsize=9)
        am.set_ylabel("|l| (dB)")
        ap.set_ylabel("∠l (deg)")
        ap.set_xlabel("ω (rad/s)")
        for a in (am, ap):
            a.grid(True, which="both", alpha=0.3)
    return fig


@_figure
def plot_return_difference(rd: ReturnDifference, *, ax: Axes | None = None) -> Figure:
    """Nyquist plot of ``det(I + L(jω))`` (paper 2: ``det(E − W^u)``, eqs. 3–4).

    Positive frequencies solid, their mirror image dashed; the closed loop is
    stable iff the curve encircles the origin counter-clockwise as many times as
    the loop has unstable open-loop poles (the counts are in the title).  The
    axes are clipped symmetric-logarithmically so large excursions stay readable.
    """
    if ax is None:
        fig, ax = new_figure(figsize=(5.4, 5.0))
    else:
        fig = _figure_of(ax)
    d = np.asarray(rd.det)
    d = d[np.isfinite(d)]
    ax.plot(d.real, d.imag, "C0", lw=1.2, label="ω ≥ 0")
    ax.plot(d.real, -d.imag, "C0--", lw=0.8, label="ω ≤ 0")
    ax.plot([0], [0], "k+", ms=10, label="origin")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("Re det(I + L)")
    ax.set_ylabel("Im det(I + L)")
    verdict = "stable" if rd.stable else "UNSTABLE"
    ax.set_title(f"Return difference: P = {rd.open_loop_unstable}, "
                 f"N = {rd.encirclements}, Z = {rd.closed_loop_unstable} ({verdict})",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return fig


@_figure
def plot_characteristic_loci(cl: CharacteristicLoci, *, ax: Axes | None = None,
                             radius: float = 3.0) -> Figure:
    """Characteristic loci ``λ_i(L(jω))`` (paper 2, eq. 13), tracked, with −1 marked.

    Each locus in its own colour (mirror image dashed); the deciding locus is
    drawn thicker.  The view is limited to ``|λ| ≤ radius`` around the origin
    (the part that decides stability); paper 2 plots ``λ(W^u) = −λ`` against +1.
    """
    if ax is None:
        fig, ax = new_figure(figsize=(5.4, 5.0))
    else:
        fig = _figure_of(ax)
    loci = np.asarray(cl.loci)
    for i, lam in enumerate(loci):
        lam = lam[np.isfinite(lam)]
        lw = 2.0 if i == cl.deciding else 1.0
        ax.plot(lam.real, lam.imag, lw=lw, color=f"C{i}", label=f"λ{i + 1}")
        ax.plot(lam.real, -lam.imag, lw=0.6, ls="--", color=f"C{i}")
    th = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(th), np.sin(th), color="0.7", lw=0.6)
    ax.plot([-1], [0], "rx", ms=9, label="−1")
    ax.set_xlim(-radius, radius)
    ax.set_ylim(-radius, radius)
    ax.set_aspect("equal")
    ax.set_xlabel("Re λ")
    ax.set_ylabel("Im λ")
    ax.set_title(f"Characteristic loci: N = {cl.encirclements}, deciding λ{cl.deciding + 1} "
                 f"(common gain factor {cl.deciding_gain:.3g})", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return fig


__all__ += ["plot_margin_dependence"]


@_figure
def plot_margin_dependence(*results: MarginDependence) -> Figure:
    """Margins of one loop against the other loop's gain (paper 2's conclusion).

    One column per :class:`aeroftc.regions.MarginDependence`: above, the gain margin
    (dB) of the loop broken alone (classical, and its disk margin) and of all loops
    perturbed at once (multiloop disk margin) against the other loop's gain; below, the
    phase margins.  The point where the classical and the simultaneous gain margins
    disagree most is marked.
    """
    if not results:
        raise ValueError("plot_margin_dependence needs at least one MarginDependence result")
    fig, axes = new_figure(nrows=2, ncols=len(results), figsize=(5.0 * len(results), 6.0),
                           squeeze=False)
    for j, md in enumerate(results):
        g = np.asarray(md.other_gain)
        st = np.array(md.stable).astype(bool)
        with np.errstate(divide="ignore", invalid="ignore"):
            gm = np.where(st, 20 * np.log10(np.asarray(md.gain_margin)), np.nan)
        top, bot = axes[0, j], axes[1, j]
        ch, ot = md.channel, md.other
        top.plot(g, gm, "-o", ms=3, label=f"classical, {ch} broken alone")
        top.plot(g, np.where(st, md.disk_gain_margin_db, np.nan), "--",
                 label=f"disk margin, {ch} alone")
        top.plot(g, np.where(st, md.multiloop_gain_margin_db, np.nan), "-.",
                 label="disk margin, both loops at once")
        w = md.worst
        if w >= 0:
            top.annotate(f"largest gap {md.disagreement_db[w]:.1f} dB",
                         (g[w], gm[w]), xytext=(0.3, 0.62), textcoords="axes fraction",
                         fontsize=8, arrowprops=dict(arrowstyle="->", lw=0.8))
            top.plot([g[w], g[w]], [md.multiloop_gain_margin_db[w], gm[w]], "k:",
                     lw=1.0)
        top.set_ylabel(f"{ch} gain margin (dB)")
        top.set_title(f"{ch} loop, {ot} loop closed at gain R", fontsize=10)
        top.grid(True, alpha=0.3)
        top.legend(fontsize=7, loc="lower left")
        bot.plot(g, np.where(st, md.phase_margin_deg, np.nan), "-o", ms=3,
                 label="classical")
        bot.plot(g, np.where(st, md.disk_phase_margin_deg, np.nan), "--",
                 label=f"disk, {ch} alone")
        bot.plot(g, np.where(st, md.multiloop_phase_margin_deg, np.nan), "-.",
                 label="disk, both at once")
        bot.set_xlabel(f"gain R of the {ot} channel")
        bot.set_ylabel(f"{ch} phase margin (deg)")
        bot.grid(True, alpha=0.3)
        bot.legend(fontsize=7, loc="lower left")
    return fig


# -- envelope sweeps (aeroftc.envelope) -------------------------------------------------------

__all__ += ["plot_envelope", "plot_worst_failures"]

#: Panels of :func:`plot_envelope`: (variable, title, kind).
ENVELOPE_PANELS = (("compensable", "compensable (paper 1's selection)", "flag"),
                   ("within_limits", "selected law inside the limits", "flag"),
                   ("stable", "reconfigured closed loop stable", "flag"),
                   ("disk_margin", "multiloop disk margin α", "value"))


def _sweep(ds: object, fn: str) -> None:
    """Refuse anything but a sweep's Dataset (what :func:`aeroftc.sweep` returns)."""
    if not all(hasattr(ds, a) for a in ("data_vars", "dims", "sel")):
        raise TypeError(f"{fn} expects the xarray Dataset of aeroftc.sweep (or open_sweep), "
                        f"got {type(ds).__name__}")
    names = {*ds.data_vars, *ds.coords}  # type: ignore[attr-defined]  # checked by hasattr above
    missing = [v for v in ("failure", "trimmed") if v not in names]
    if missing:
        raise ValueError(f"{fn}: the Dataset is not an aeroftc sweep (no {', '.join(missing)}); "
                         "pass what aeroftc.sweep or open_sweep returns")


@_figure
def plot_envelope(ds: Dataset, failure: str, *, panels: Sequence[str] | None = None) -> Figure:
    """Envelope maps of one failure set in the altitude–speed plane (a sweep Dataset).

    One panel per quantity (default those of :data:`ENVELOPE_PANELS` present in
    the sweep): flags drawn green (yes) / red (no) / light grey (not evaluated),
    the disk margin as a colour map; untrimmable conditions are crossed out.
    """
    from matplotlib.colors import ListedColormap

    _sweep(ds, "plot_envelope")
    names = [p for p in ENVELOPE_PANELS if p[0] in ds]
    if panels is not None:
        names = [p for p in names if p[0] in panels]
    if not names:
        raise ValueError("the sweep has none of the mapped quantities "
                         f"({', '.join(p[0] for p in ENVELOPE_PANELS)})")
    fails = [str(f) for f in ds["failure"].values]
    if failure not in fails:
        raise ValueError(f"failure {failure!r} is not in the sweep; failures: "
                         f"{', '.join(fails[:12])}{' ...' if len(fails) > 12 else ''}")
    speed = "kcas" if "kcas" in ds.dims else "mach"
    cell = ds.sel(failure=failure)
    alt = np.asarray(ds["altitude"].values, dtype=float)
    spd = np.asarray(ds[speed].values, dtype=float)
    ncol = min(2, len(names))
    nrow = (len(names) + ncol - 1) // ncol
    fig, axes = new_figure(nrows=nrow, ncols=ncol, figsize=(5.2 * ncol, 3.8 * nrow),
                           squeeze=False)
    untrimmed = np.asarray(ds["trimmed"].values) == 0
    flag_cmap = ListedColormap(["0.88", "#d62728", "#2ca02c"])
    for k, (var, title, kind) in enumerate(names):
        ax = axes[k // ncol][k % ncol]
        v = np.asarray(cell[var].values, dtype=float)
        if kind == "flag":
            ax.pcolormesh(spd, alt, v, cmap=flag_cmap, vmin=-1.5, vmax=1.5, shading="nearest")
        else:
            m = ax.pcolormesh(spd, alt, np.ma.masked_invalid(v), cmap="viridis",
                              shading="nearest")
            fig.colorbar(m, ax=ax)
        ii, jj = np.nonzero(untrimmed)
        if ii.size:
            ax.scatter(spd[jj], alt[ii], marker="x", color="k", s=30, label="untrimmable")
            ax.legend(loc="lower right", fontsize=7)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("KCAS (kt)" if speed == "kcas" else "Mach")
        ax.set_ylabel("altitude (ft)")
    for k in range(len(names), nrow * ncol):
        axes[k // ncol][k % ncol].set_visible(False)
    fig.suptitle(f"failure: {failure}", fontsize=10)
    return fig


@_figure
def plot_worst_failures(ds: Dataset, *, top: int = 12, ax: Axes | None = None) -> Figure:
    """The failure sets with the smallest share of trimmed conditions inside the limits.

    Horizontal bars per failure set: the fraction of trimmed conditions where
    paper 1's law is compensable, inside the limits and (when the sweep closed
    the loops) stable — worst first.
    """
    _sweep(ds, "plot_worst_failures")
    if ax is None:
        fig, ax = new_figure(figsize=(6.4, 0.35 * top + 1.4))
    else:
        fig = _figure_of(ax)
    trimmed = np.asarray(ds["trimmed"].values) == 1
    n = max(int(trimmed.sum()), 1)
    fails = [str(f) for f in ds["failure"].values]
    cols = [c for c in ("compensable", "within_limits", "stable") if c in ds]
    if not cols:
        raise ValueError("the sweep has no compensable / within_limits / stable variables")
    frac = {c: (np.asarray(ds[c].values)[trimmed] == 1).sum(axis=0) / n
            for c in cols}
    key = frac.get("within_limits", frac[cols[0]]) + 1e-3 * frac.get("stable", 0.0)
    order = np.argsort(key, kind="stable")[:top]
    y = np.arange(order.size)
    h = 0.8 / len(cols)
    for k, c in enumerate(cols):
        ax.barh(y + k * h, frac[c][order], height=h, label=c.replace("_", " "))
    ax.set_yticks(y + 0.4 - h / 2, [fails[i] for i in order], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel(f"fraction of the {n} trimmed conditions")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("worst failure sets over the envelope", fontsize=10)
    return fig
