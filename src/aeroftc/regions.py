"""Stability domains in the plane of two channel gains (paper 2, Fig. 3).

Paper 2 (Bazhenov, Kozyaichev, Korolev) draws the stability domain of the
lateral loop in the plane of two overall channel gains ``(R_rudder,
R_aileron)`` and shows that every frequency method gives the same domain.
:func:`stability_region` computes that domain for any :class:`~aeroftc.Loop`:

* **exactly, by D-decomposition.**  The gains multiply the controller outputs
  (plant inputs) of two channels, ``L(k) = diag(k) K P``.  A closed-loop pole
  sits on the stability boundary at ``s = jω`` iff
  ``det(I + diag(k) L(jω)) = 0`` (paper 2, eq. 3 with ``W^u = −L``).  The
  determinant is affine in each row of ``I + diag(k) L``, so for the two
  scaled channels it is *bilinear*,

  ``a(ω) + b(ω) k₁ + c(ω) k₂ + d(ω) k₁ k₂ = 0``,

  with ``a, b, c, d`` the determinants of ``I + L`` whose rows ``i₁, i₂`` are
  replaced by the unit rows (``a``), by the rows of ``L`` (``b``: row ``i₁``;
  ``c``: row ``i₂``; ``d``: both).  The real and imaginary parts are two real
  equations; eliminating ``k₂`` leaves the quadratic
  ``Im(b d̄) k₁² + (Im(a d̄) + Im(b c̄)) k₁ + Im(a c̄) = 0`` and then
  ``k₂ = −(a + b k₁)/(c + d k₁)``.  The real-root boundary ``s = 0`` (``z = 1``;
  and ``z = −1`` for a discrete loop) is the conic
  ``a₀ + b₀k₁ + c₀k₂ + d₀k₁k₂ = 0`` with real coefficients taken from the
  block determinant ``det [[sI − A, B], [−diag(k) C, I + diag(k) D]]`` of the
  loop's state space, which stays finite when the loop has integrators (and
  is exact with delays, because a Padé approximant equals ``e^{−sτ}`` at
  ``s = 0``).  The boundary at ``ω → ∞`` of a continuous loop is the conic of
  ``det(I + diag(k) D) = 0`` (a feedthrough makes the loop ill-posed there and
  poles pass through infinity).  The frequency grid is refined wherever the
  curves move faster than half a grid cell between samples.  When the open loop
  has undamped poles (``±jω₀``, or ``|z| = 1`` away from ``z = 1``) the four
  coefficients are taken multiplied by ``det(sI − A)`` — block determinants of
  the state space, evaluated from their generalized eigenvalues
  (:class:`_PencilCoefficients`; with continuous delays by LU at each frequency
  with the exact ``e^{−jωτ}``, :class:`_DelayedBlockCoefficients`) — which stay
  finite at ``ω₀``; curves lying entirely at ``ω₀`` are added as exact conics.
* **tiny loops in closed form**: a continuous loop without delays with at most four
  states skips the sweep.  ``det(sI − A) det(I + diag(k) L(s))`` is then the closed-loop
  characteristic polynomial (times ``det(I + diag(k) D)``), with coefficients bilinear in
  ``(k₁, k₂)``; Routh–Hurwitz at every grid node decides, the closed-loop eigenvalues only
  where a pole lies within ten tolerances of the axis, and the boundary is the zero set
  of the last Hurwitz determinant (:func:`_tiny_region`).
* **the mask comes from the boundary**: the grid's nodes are joined wherever
  no boundary curve cuts the edge between them; each connected set of nodes
  is classified with **one** stability test (closed-loop poles at its node
  farthest from the boundary).
* **by each of paper 2's methods**, independently: the loop broken at either
  channel with the other closed (eq. 7: the gain at which the broken-loop
  Nyquist plot passes through −1, and the two-step Nyquist count), the return
  difference ``det(I + L)`` (eq. 6, generalised Nyquist count), the
  characteristic loci (eq. 13, the eigenvalues of ``L`` counted round −1),
  and closed-loop poles at every grid point (brute force).

Scaling at the plant *outputs* (sensors) instead: build the loop with plant
and controller exchanged, ``Loop(controller, plant)``; its channels are then
the plant outputs and its ``L`` is ``P K`` (the output cut; delays then sit at
the sensors).

Examples
--------
A 2-channel loop whose gain margins, taken one loop at a time, are ten, but
which a simultaneous increase of both gains by 2.07 destabilises (see
``docs/regions.md``): ``L(s) = L₀/(s + 1)`` with ``L₀ = [[1, 1.1], [2, 1]]``.

>>> import numpy as np, control, aeroftc
>>> plant = control.ss(-np.eye(2), [[1.0, 1.1], [2.0, 1.0]], np.eye(2), np.zeros((2, 2)))
>>> loop = aeroftc.Loop(plant, np.eye(2))
>>> reg = aeroftc.stability_region(loop, k1=(0, 12), k2=(0, 12), n=49, methods=())
>>> bool(reg.is_stable(1.0, 9.0)), bool(reg.is_stable(9.0, 1.0)), bool(reg.is_stable(2.2, 2.2))
(True, True, False)
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg

from . import _stability
from ._results import no_axes, result
from ._validation import bad_number, describe, real_array
from .errors import LoopError, type_error

if TYPE_CHECKING:  # annotations of .plot only: matplotlib is imported on use
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "BoundaryCurve",
    "MethodDomain",
    "StabilityRegion",
    "METHODS",
    "bilinear_coefficients",
    "stability_region",
]

#: The methods :func:`stability_region` can run besides the exact D-decomposition.
METHODS = ("loop_at_a_time", "return_difference", "characteristic_loci", "poles")

_N_OMEGA = 1500        # initial frequency samples (log-spaced)
_MAX_PASSES = 48       # refinement passes (each halves flagged intervals)
_MAX_OMEGA = 400_000   # cap on the refined frequency grid
_SEG_REFINE = 0.5      # refine while a boundary segment is longer than this (cells)
_SEG_JUMP = 1.0        # after refinement, longer segments are jumps through infinity


# ---------------------------------------------------------------------------
# result objects


@result
@dataclass(frozen=True)
class BoundaryCurve:
    """One piece of the stability boundary: points ``(k1, k2)`` and the crossing frequency.

    Attributes
    ----------
    k1, k2 : ndarray
        Gains along the curve.
    omega : ndarray
        Frequency (rad/s) of the closed-loop pole that sits on the stability
        boundary at each point: ``0`` for the real-root curve (``s = 0`` or
        ``z = 1``), ``π/T₀`` for ``z = −1``, ``inf`` for the curve at infinity.
    kind : str
        ``"complex"`` (a pair ``±jω``), ``"real"`` (``s = 0`` / ``z = 1``),
        ``"nyquist"`` (``z = −1``, discrete loops) or ``"infinity"``
        (``det(I + diag(k) D) = 0``, continuous loops with feedthrough).
    """

    k1: np.ndarray
    k2: np.ndarray
    omega: np.ndarray
    kind: str

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form for JSON."""
        return {"kind": self.kind, "k1": self.k1.tolist(), "k2": self.k2.tolist(),
                "omega": [float(w) if math.isfinite(w) else None for w in self.omega]}


@result
@dataclass(frozen=True)
class MethodDomain:
    """The stability domain one method found on the grid, and its boundary points.

    Attributes
    ----------
    method : str
        ``"loop_at_a_time[<channel>]"`` (loop broken at that channel, the other
        closed), ``"return_difference"``, ``"characteristic_loci"`` or ``"poles"``.
    stable : ndarray of bool, shape (len(k1), len(k2))
        The method's verdict at every grid point.
    k1, k2, omega : ndarray
        Boundary points the method found.  For ``loop_at_a_time`` these are the
        gains at which the broken loop's Nyquist plot passes through −1 (one
        point per crossing per grid line of the other gain, with the crossing
        frequency); for the others, the grid edges where the verdict changes
        (``omega`` is nan), placed for ``poles`` by interpolating the spectral
        abscissa, else at the edge midpoint.
    seconds : float
        Compute time.
    note : str
        How the method was evaluated.
    """

    method: str
    stable: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    omega: np.ndarray
    seconds: float
    note: str = ""


@result
@dataclass(frozen=True)
class StabilityRegion:
    """The stability domain in the plane of two channel gains.

    Attributes
    ----------
    k1, k2 : ndarray
        The 1-D grids of the gains of ``channels[0]`` (x axis) and ``channels[1]``.
    stable : ndarray of bool, shape (len(k1), len(k2))
        ``stable[i, j]`` for the gains ``(k1[i], k2[j])`` (exact D-decomposition).
    boundary : tuple of BoundaryCurve
        Every curve where a closed-loop pole crosses the stability boundary
        (clipped to the rectangle enlarged by two cells).
    channels : tuple of int
        The scaled channels; ``channel_names`` their names.
    labels : ndarray of int
        Connected set (region) of every grid node; ``region_points`` the node
        tested for each region and ``region_stable`` the verdict.
    omega : ndarray
        The refined frequency grid of the D-decomposition (rad/s).
    methods : dict
        ``{name: MethodDomain}`` for every method that was run.
    discrete : bool
        True for a discrete-time loop.
    seconds : float
        Time of the D-decomposition (without the other methods).
    unresolved : int
        Boundary segments that stayed longer than one cell after refinement
        and were dropped as jumps through infinity (0 in every case we know).
    boundary_points : ndarray, shape (P, 2)
        Every boundary point found, ``(k1, k2)`` (curve samples at most half
        a cell apart, and the exact crossings of every grid line).
    note : str
        Empty, or what was done differently: the polynomial form for undamped
        open-loop modes (and how many closed-loop poles the gains cannot move),
        grid points where ``I + diag(k) D`` is singular (ill-posed, not stable).
    """

    k1: np.ndarray
    k2: np.ndarray
    stable: np.ndarray
    boundary: tuple[BoundaryCurve, ...]
    channels: tuple[int, int]
    channel_names: tuple[str, str]
    labels: np.ndarray
    region_points: np.ndarray
    region_stable: np.ndarray
    omega: np.ndarray
    methods: dict[str, MethodDomain] = field(default_factory=dict)
    discrete: bool = False
    seconds: float = 0.0
    unresolved: int = 0
    boundary_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    note: str = ""

    @property
    def n_regions(self) -> int:
        """Number of connected sets the boundary cuts the grid into."""
        return int(self.region_stable.size)

    def boundary_distance(self) -> np.ndarray:
        """Distance (in grid cells) of every grid node from the boundary (inf if none)."""
        n1, n2 = self.k1.size, self.k2.size
        if self.boundary_points.shape[0] == 0:
            return np.full((n1, n2), np.inf)
        h1, h2 = self.k1[1] - self.k1[0], self.k2[1] - self.k2[0]
        import scipy.spatial

        cells = (self.boundary_points - np.array([self.k1[0], self.k2[0]])) / np.array([h1, h2])
        tree = scipy.spatial.cKDTree(cells)
        uu, vv = np.meshgrid(np.arange(n1, dtype=float), np.arange(n2, dtype=float),
                             indexing="ij")
        dist, _ = tree.query(np.column_stack([uu.ravel(), vv.ravel()]))
        # boundary points are at most _SEG_REFINE/2 cells apart along every curve
        return np.maximum(dist.reshape(n1, n2) - 0.25 * _SEG_REFINE, 0.0)

    def near_boundary(self, cells: float = 1.0) -> np.ndarray:
        """Grid nodes within ``cells`` grid cells of the boundary (bool, like ``stable``)."""
        return self.boundary_distance() <= cells

    def is_stable(self, k1: float, k2: float) -> bool:
        """The mask at the grid node nearest to ``(k1, k2)`` (not a new computation)."""
        i = int(np.argmin(np.abs(self.k1 - k1)))
        j = int(np.argmin(np.abs(self.k2 - k2)))
        return bool(self.stable[i, j])

    def disagreement(self, method: str, cells: float = 1.0) -> int:
        """Grid nodes farther than ``cells`` from the boundary where ``method`` disagrees."""
        dom = self.methods[method]
        far = ~self.near_boundary(cells)
        return int(np.count_nonzero((dom.stable != self.stable) & far))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form for JSON (masks as lists of 0/1 rows)."""
        return {
            "channels": list(self.channel_names),
            "k1": self.k1.tolist(), "k2": self.k2.tolist(),
            "stable": self.stable.astype(int).tolist(),
            "stable_fraction": float(self.stable.mean()),
            "n_regions": self.n_regions,
            "discrete": self.discrete,
            "seconds": self.seconds,
            "n_omega": int(self.omega.size),
            "note": self.note,
            "boundary": [c.to_dict() for c in self.boundary],
            "methods": {name: {"stable": d.stable.astype(int).tolist(),
                               "disagreements_beyond_one_cell": self.disagreement(name),
                               "seconds": d.seconds, "note": d.note}
                        for name, d in self.methods.items()},
        }

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """Paper 2's Fig. 3: the stability domain in the gain plane.

        Calls :func:`aeroftc.plots.plot_stability_region` on this result and returns its ``Figure``.
        ``ax``: a matplotlib Axes to draw on (default: a new figure); ``kw`` go to the
        function.  matplotlib is imported only here: computing never needs it.
        """
        from .plots import plot_stability_region

        return plot_stability_region(self, ax=ax, **kw)


# ---------------------------------------------------------------------------
# the bilinear form


def bilinear_coefficients(L: np.ndarray, channels: tuple[int, int] = (0, 1)) -> np.ndarray:
    """Coefficients of ``det(I + diag(k) L) = a + b k₁ + c k₂ + d k₁ k₂``.

    ``k`` scales rows ``channels`` of ``L`` (the other channels keep gain 1).
    Multilinearity of the determinant in the rows gives each coefficient as one
    determinant, with no cancellation: rows ``i₁, i₂`` of ``I + L`` replaced by
    unit rows (``a``), row ``i₁`` by ``L[i₁]`` (``b``), row ``i₂`` by ``L[i₂]``
    (``c``), both (``d``).  Paper 2, eqs. 3-4 (with ``W^u = −L``).

    Parameters
    ----------
    L : ndarray, shape (m, m) or (m, m, N)
        Loop transfer matrix (input cut) at one or ``N`` frequencies.
    channels : (int, int)
        The two scaled rows.

    Returns
    -------
    ndarray, shape (4,) or (4, N)
        ``a, b, c, d``.

    Examples
    --------
    >>> L = np.array([[0.5, 2.0], [0.25, 3.0]])
    >>> bilinear_coefficients(L).round(6)
    array([1. , 0.5, 3. , 1. ])
    """
    L = np.asarray(L)
    single = L.ndim == 2
    Ls = L[:, :, None] if single else L
    m = Ls.shape[0]
    i1, i2 = channels
    base = np.moveaxis(Ls, 2, 0) + np.eye(m)[None]            # (N, m, m) rows of I + L
    out = []
    for r1, r2 in ((False, False), (True, False), (False, True), (True, True)):
        M = base.copy()
        M[:, i1, :] = Ls[i1, :, :].T if r1 else np.eye(m)[i1]
        M[:, i2, :] = Ls[i2, :, :].T if r2 else np.eye(m)[i2]
        if m == 2:
            out.append(M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0])
        else:
            out.append(np.linalg.det(M))
    res = np.array(out)
    return res[:, 0] if single else res


def _real_coefficients(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                       s: float, channels: tuple[int, int]) -> np.ndarray:
    """Bilinear coefficients of ``det [[sI − A, B], [−diag(k) C, I + diag(k) D]]`` (real s)."""
    n, m = B.shape
    top = np.hstack([s * np.eye(n) - A, B])
    rows_k = np.hstack([-C, D])                                 # multiplied by k_i
    rows_1 = np.hstack([np.zeros((m, n)), np.eye(m)])
    base = np.vstack([top, rows_1 + rows_k])                    # all gains 1
    i1, i2 = (n + channels[0], n + channels[1])
    out = []
    for r1, r2 in ((False, False), (True, False), (False, True), (True, True)):
        M = base.copy()
        M[i1] = rows_k[channels[0]] if r1 else rows_1[channels[0]]
        M[i2] = rows_k[channels[1]] if r2 else rows_1[channels[1]]
        out.append(np.linalg.det(M))
    return np.array(out)


class _PencilCoefficients:
    """Bilinear coefficients multiplied through by the open-loop characteristic polynomial.

    Each coefficient of :func:`bilinear_coefficients` times ``det(sI − A)`` is the
    block determinant ``det [[sI − A, B], [−C̃, Ĩ + D̃]]`` whose rows ``i₁, i₂`` of the
    lower block are those of ``L`` alone (``[−C_i, D_i]``) or unit rows, as the
    coefficient requires (the same construction as the real-root conic).  Each is the
    determinant of a pencil ``s N − M``; from its generalized eigenvalues ``(α_j, β_j)``
    (LAPACK ``ggev``, no vectors),

    ``det(s N − M) = κ · Π_j (s β_j − α_j)``,

    with the constant ``κ`` from one LU determinant at a point ``s₀`` outside every
    finite eigenvalue.  It is evaluated at any ``s`` in O(n), as a sum of logarithms,
    so that nothing over- or underflows.  The coefficients are polynomials in ``s``:
    finite and smooth through open-loop poles on the boundary (undamped modes), where
    ``L(jω)`` is infinite.
    Factors common to all four pencils (modes the two gains cannot move, e.g. an
    undamped mode of a channel kept at gain 1) are removed: the bilinear equation is
    homogeneous, so a common factor does not change its solutions.

    Exact for loops whose state space is exact: continuous loops without delays and
    every discrete loop (``s`` is then ``z = e^{jωT₀}``).
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                 channels: tuple[int, int], dt: float | None) -> None:
        n, m = B.shape
        self.dt = dt
        N = np.zeros((n + m, n + m))
        N[:n, :n] = np.eye(n)
        consts, diags = [], []
        bottom = np.hstack([C, -(np.eye(m) + D)])         # rows of I + L (sign of M)
        rows_k = np.hstack([C, -D])                          # rows of L alone
        rows_1 = np.hstack([np.zeros((m, n)), -np.eye(m)])   # unit rows
        for r1, r2 in ((False, False), (True, False), (False, True), (True, True)):
            low = bottom.copy()
            low[channels[0]] = rows_k[channels[0]] if r1 else rows_1[channels[0]]
            low[channels[1]] = rows_k[channels[1]] if r2 else rows_1[channels[1]]
            M = np.vstack([np.hstack([A, -B]), low])
            # generalized eigenvalues (α_j, β_j): det(sN − M) = κ Π (s β_j − α_j); κ from one
            # LU determinant at a point s₀ away from every finite eigenvalue
            al, be = scipy.linalg.eigvals(M, N, homogeneous_eigvals=True)
            fin = np.abs(be) > 1e-13 * np.maximum(np.abs(al), 1.0)
            radius = float(np.max(np.abs(al[fin] / be[fin]), initial=1.0))
            s0 = 2.0 * max(radius, 1.0) * np.exp(0.7j)
            sign, logabs = np.linalg.slogdet(s0 * N - M)
            with np.errstate(divide="ignore"):
                consts.append(np.log(sign + 0j) + logabs - np.log(s0 * be - al).sum())
            diags.append((be, al))
        # remove the factors (s − μ) common to all four pencils (finite eigenvalues μ)
        scale = max(1.0, float(np.abs(A).max(initial=0.0)))
        finite = []
        for t, sd in diags:
            ok = np.abs(t) > 1e-13 * np.maximum(np.abs(sd), 1.0)
            mu = np.full(t.size, np.nan + 0j)
            mu[ok] = sd[ok] / t[ok]
            finite.append(mu)
        drop = [np.zeros(t.size, bool) for t, _ in diags]
        for j, mu in enumerate(finite[0]):
            if not np.isfinite(mu):
                continue
            tol = 1e-7 * max(scale, abs(mu))
            picks = []
            for q in range(1, 4):
                cand = np.nonzero(~drop[q] & (np.abs(finite[q] - mu) <= tol))[0]
                if cand.size == 0:
                    break
                picks.append(cand[np.argmin(np.abs(finite[q][cand] - mu))])
            else:
                drop[0][j] = True
                for q, i in zip(range(1, 4), picks, strict=True):
                    drop[q][i] = True
        self.common = int(drop[0].sum())
        self.factors = []
        for (t, sd), dr in zip(diags, drop, strict=True):
            # each factor scaled to |s β − α| / (|β| + |α|) ≤ max(1, |s|); the scales go
            # into the constant
            t, sd = t[~dr], sd[~dr]
            nrm = np.abs(t) + np.abs(sd)
            nrm = np.where(nrm > 0, nrm, 1.0)
            self.factors.append((t / nrm, sd / nrm))
            consts[len(self.factors) - 1] = consts[len(self.factors) - 1] + np.log(nrm).sum()
        self.consts = np.array(consts)

    _CHUNK = 16    # factors multiplied before one logarithm (|product| ≤ max(1, |s|)^16)

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        w = np.asarray(omega, dtype=float)
        x = 1j * w if self.dt is None else np.exp(1j * w * self.dt)
        logs = np.empty((4, w.size), dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            for q, (t, sd) in enumerate(self.factors):
                acc = np.full(w.size, self.consts[q], dtype=complex)
                for j0 in range(0, t.size, self._CHUNK):
                    f = x[:, None] * t[None, j0:j0 + self._CHUNK] - sd[None, j0:j0 + self._CHUNK]
                    prod = np.prod(f, axis=1)
                    bad = ~np.isfinite(prod) | (np.abs(prod) < 1e-290)
                    lg = np.log(prod)
                    if bad.any():       # over- or underflow: that chunk as a sum of logs
                        lg[bad] = np.log(f[bad]).sum(axis=1)
                    acc += lg
                logs[q] = acc
            top = np.max(logs.real, axis=0)
            top = np.where(np.isfinite(top), top, 0.0)
            out = np.exp(logs - top[None, :])
        return np.nan_to_num(out, nan=0.0)


class _DelayedBlockCoefficients:
    """The coefficients of :class:`_PencilCoefficients` for a continuous loop with delays.

    ``L(s) = diag(g e^{−sτ}) K(s) P(s)``: the rows of the delay-free ``L₀ = K P`` are
    scaled by ``θ_i(s) = g_i e^{−sτ_i}``, so the block determinant
    ``det [[sI − A₀, B₀], [−Θ C̃₀, Ĩ + Θ D̃₀]]`` is no fixed pencil; it is taken at each
    frequency by LU (batched ``slogdet`` of (n + m)-square matrices).  Exact delays, no
    Padé approximant; finite through undamped modes as the pencil form is.  Modes the
    gains cannot move are not divided out (``common`` is 0).
    """

    common = 0

    def __init__(self, loop: Any, channels: tuple[int, int]) -> None:
        from .lti import series

        L0 = series(loop.plant, loop.controller)
        self.A, self.B, self.C, self.D = (np.asarray(x, dtype=float)
                                          for x in (L0.A, L0.B, L0.C, L0.D))
        self.g = np.asarray(loop.gains, dtype=float)
        self.tau = np.asarray(loop.delay, dtype=float)
        self.ch = channels

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        w = np.asarray(omega, dtype=float)
        n, m = self.B.shape
        N = w.size
        theta = self.g[None, :] * np.exp(-1j * np.outer(w, self.tau))          # (N, m)
        base = np.zeros((N, n + m, n + m), dtype=complex)
        base[:, :n, :n] = 1j * w[:, None, None] * np.eye(n) - self.A
        base[:, :n, n:] = self.B
        base[:, n:, :n] = -theta[:, :, None] * self.C[None]
        base[:, n:, n:] = np.eye(m) + theta[:, :, None] * self.D[None]
        logs = np.empty((4, N), dtype=complex)
        for q, (r1, r2) in enumerate(((False, False), (True, False), (False, True),
                                      (True, True))):
            M = base.copy()
            for i, r in ((self.ch[0], r1), (self.ch[1], r2)):
                M[:, n + i, :n] = -theta[:, i, None] * self.C[i] if r else 0.0
                M[:, n + i, n:] = theta[:, i, None] * self.D[i] if r else np.eye(m)[i]
            sign, logabs = np.linalg.slogdet(M)
            with np.errstate(divide="ignore"):
                logs[q] = np.log(sign + 0j) + logabs
        with np.errstate(invalid="ignore"):
            top = np.max(logs.real, axis=0)
            top = np.where(np.isfinite(top), top, 0.0)
            out = np.exp(logs - top[None, :])
        return np.nan_to_num(out, nan=0.0)


def _undamped_frequencies(view: _LoopView) -> np.ndarray:
    """Frequencies ω₀ > 0 of the open-loop poles on the boundary other than s = 0 (z = ±1)."""
    p = view.ol_poles
    tol = _stability.tolerance(p)
    d = _stability.boundary_distance(p, discrete=view.dt is not None)
    on = np.abs(d) <= tol
    if view.dt is None:
        w = np.abs(p[on].imag)
        w = w[w > tol]
    else:
        w = np.abs(np.angle(p[on])) / view.dt
        w = w[(w > tol / view.dt) & (w < (math.pi - tol) / view.dt)]
    w = np.sort(w)
    return w[np.concatenate([[True], np.diff(w) > 1e-9 * np.maximum(w[1:], 1.0)])] \
        if w.size else w


def _undamped_conics(pencil: Callable[[np.ndarray], np.ndarray],
                     omegas: np.ndarray) -> list[tuple[np.ndarray, float, str]]:
    """Boundary curves lying entirely at the frequency ω₀ of an undamped open-loop mode.

    At ``s = jω₀`` the polynomial-form equation ``â + b̂k₁ + ĉk₂ + d̂k₁k₂ = 0`` can hold
    on a whole curve instead of at isolated points: a line ``k₁ = x*`` when
    ``â + b̂x* = ĉ + d̂x* = 0`` (the mode is moved by channel 1 alone, and stays at jω₀
    while its gain is ``x*``, typically 0), a line ``k₂ = y*`` likewise, or a conic when
    the four coefficients share one phase.  The sweep samples ω and cannot see such a
    curve; it is added here exactly (as a real conic).
    """
    out: list[tuple[np.ndarray, float, str]] = []
    tol = 1e-8
    for w0 in omegas:
        v = pencil(np.array([w0]))[:, 0]
        v = v / max(float(np.abs(v).max()), 1e-300)
        v = np.where(np.abs(v) < tol, 0.0, v)
        a, b, c, d = v
        if not np.any(v):
            continue
        # one phase for all: a real conic at ω₀
        R = np.vstack([v.real, v.imag])
        sv = np.linalg.svd(R, compute_uv=False)
        if sv[1] <= tol * sv[0]:
            ph = v[np.argmax(np.abs(v))]
            out.append((np.real(v * np.conj(ph) / abs(ph)), float(w0), "complex"))
            continue
        # lines k1 = x* (pairs (a, b), (c, d)) and k2 = y* (pairs (a, c), (b, d))
        for (p0, p1), (q0, q1), line in (((a, b), (c, d), "k1"), ((a, c), (b, d), "k2")):
            if abs(p1) > tol:
                x = -p0 / p1
            elif abs(q1) > tol:
                x = -q0 / q1
            else:
                continue
            if abs(x.imag) > tol * max(1.0, abs(x)) or abs(p0 + p1 * x) > tol * max(1.0, abs(x)) \
                    or abs(q0 + q1 * x) > tol * max(1.0, abs(x)):
                continue
            xr = float(x.real)
            coef = np.array([-xr, 1.0, 0.0, 0.0]) if line == "k1" else \
                np.array([-xr, 0.0, 1.0, 0.0])
            out.append((coef, float(w0), "complex"))
    return out


def _infinity_coefficients(D: np.ndarray, channels: tuple[int, int]) -> np.ndarray:
    return bilinear_coefficients(D.astype(complex), channels).real


def _solve_bilinear(coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real solutions ``(k1, k2)`` of the complex bilinear equation, per frequency.

    Returns arrays of shape (N, 2) (two slots; nan where there is no solution).
    """
    a, b, c, d = coef
    scale = np.max(np.abs(coef), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    a, b, c, d = a / scale, b / scale, c / scale, d / scale
    q2 = (b * np.conj(d)).imag
    q1 = (a * np.conj(d)).imag + (b * np.conj(c)).imag
    q0 = (a * np.conj(c)).imag
    N = a.size
    k1 = np.full((N, 2), np.nan)
    eps = 1e-13
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        quad = np.abs(q2) > eps
        disc = q1 * q1 - 4.0 * q2 * q0
        ok = quad & (disc >= 0)
        sq = np.sqrt(np.where(ok, disc, 0.0))
        t = -0.5 * (q1 + np.where(q1 >= 0, 1.0, -1.0) * sq)
        r1 = np.where(ok, t / np.where(quad, q2, 1.0), np.nan)
        r2 = np.where(ok & (t != 0), q0 / np.where(t != 0, t, 1.0), np.where(ok, r1, np.nan))
        k1[:, 0] = r1
        k1[:, 1] = r2
        lin = ~quad & (np.abs(q1) > eps)
        k1[lin, 0] = -q0[lin] / q1[lin]
        num = a[:, None] + b[:, None] * k1
        den = c[:, None] + d[:, None] * k1
        den2 = np.abs(den) ** 2
        k2 = -(num * np.conj(den)).real / den2
        bad = ~np.isfinite(k1) | ~np.isfinite(k2) | (den2 < 1e-26)
    k1[bad] = np.nan
    k2[bad] = np.nan
    return k1, k2


# ---------------------------------------------------------------------------
# loop access (the Loop contract: frequency_response, state_space, open_loop_poles)


@dataclass(frozen=True)
class _LoopView:
    m: int
    names: tuple[str, ...]
    dt: float | None
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    ol_poles: np.ndarray
    has_delay: bool
    loop: Any

    def fr(self, omega: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.asarray(self.loop.frequency_response_array(np.asarray(omega, dtype=float)),
                              dtype=complex)


def _view(loop: Any) -> _LoopView:
    for attr in ("frequency_response_array", "state_space", "n_channels", "open_loop_poles"):
        if not hasattr(loop, attr):
            raise LoopError(f"stability_region: expected an aeroftc.Loop; got "
                            f"{type(loop).__name__} without .{attr}. Build one with "
                            "aeroftc.Loop(plant, controller)")
    ss = loop.state_space()
    A, B, C, D = (np.asarray(x, dtype=float) for x in (ss.A, ss.B, ss.C, ss.D))
    m = int(loop.n_channels)
    names = tuple(getattr(loop, "channel_names", None) or [f"u{k}" for k in range(m)])
    delay = np.asarray(getattr(loop, "delay", None) if getattr(loop, "delay", None) is not None
                       else np.zeros(m), dtype=float)
    return _LoopView(m=m, names=names, dt=getattr(loop, "dt", None), A=A, B=B, C=C, D=D,
                     ol_poles=np.asarray(loop.open_loop_poles(), dtype=complex),
                     has_delay=bool(np.any(delay > 0)), loop=loop)


def _channels(channels: Sequence[int | str], view: _LoopView) -> tuple[int, int]:
    if isinstance(channels, np.ndarray):
        channels = channels.tolist()
    if not isinstance(channels, Sequence) or isinstance(channels, str | bytes):
        raise type_error(LoopError)(f"stability_region: channels is {describe(channels)}; "
                                    "expected two channels (indices or names from "
                                    f"{list(view.names)}), e.g. channels=(0, 1)")
    if len(channels) != 2:
        raise LoopError(f"stability_region: channels is {channels!r}; expected two channels "
                        f"(indices or names from {list(view.names)}), e.g. channels=(0, 1)")
    out = []
    for c in channels:
        if isinstance(c, str):
            if c not in view.names:
                raise LoopError(f"stability_region: unknown channel {c!r}; the loop's channels "
                                f"are {list(view.names)}")
            out.append(view.names.index(c))
        elif isinstance(c, int | np.integer) and not isinstance(c, bool) and 0 <= c < view.m:
            out.append(int(c))
        else:
            raise LoopError(f"stability_region: channel {c!r} is not an index in "
                            f"0..{view.m - 1} or a name from {list(view.names)}")
    if out[0] == out[1]:
        raise LoopError(f"stability_region: both channels are {view.names[out[0]]!r}; "
                        "choose two different channels")
    return out[0], out[1]


def _range(value: object, name: str) -> tuple[float, float]:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence) or isinstance(value, str | bytes) or len(value) != 2:
        raise type_error(LoopError)(f"stability_region: {name} is {describe(value)}; expected "
                                    "a pair (lo, hi) of finite numbers with lo < hi")
    for v in value:
        why = bad_number(v.item() if isinstance(v, np.ndarray) and v.ndim == 0 else v)
        if why is not None:
            raise type_error(LoopError)(f"stability_region: {name} holds {why}; expected a pair "
                                        "(lo, hi) of finite numbers with lo < hi")
    lo, hi = (float(v) for v in value)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise LoopError(f"stability_region: {name} = ({lo}, {hi}); expected finite lo < hi")
    return lo, hi


def _grid_sizes(n: object) -> tuple[int, int]:
    vals: Any = (n, n) if isinstance(n, int | np.integer) else n
    try:
        ok = len(vals) == 2 and all(isinstance(v, int | np.integer) and not isinstance(v, bool)
                                    for v in vals)
        n1, n2 = (int(v) for v in vals) if ok else (0, 0)
    except (TypeError, ValueError):
        ok = False
    if not ok or n1 < 3 or n2 < 3 or n1 * n2 > 4_000_000:
        raise LoopError(f"stability_region: n is {n!r}; expected an integer (or a pair) "
                        ">= 3 with at most 4 000 000 grid points")
    return n1, n2


# ---------------------------------------------------------------------------
# closed-loop poles (state space of L; delays by the loop's Padé approximants)


def _closed_loop_A(view: _LoopView, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A − B (I + G D)⁻¹ G C`` for a batch of full gain vectors ``gains`` (P, m).

    Also returns which rows are well posed: ``I + G D`` singular (to working precision)
    is an algebraic loop with a pole at infinity; those rows hold a placeholder
    (``I + G D`` replaced by ``I``) and are flagged False.
    """
    A, B, C, D = view.A, view.B, view.C, view.D
    G = gains[:, :, None] * np.eye(view.m)[None]              # (P, m, m)
    ok = np.ones(gains.shape[0], bool)
    if not np.any(D):
        return A[None] - np.einsum("nm,Pmq,qk->Pnk", B, G, C), ok
    M = np.eye(view.m)[None] + G @ D[None]
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(M)
    ok = np.isfinite(cond) & (cond < 1e12)
    M = np.where(ok[:, None, None], M, np.eye(view.m)[None])
    X = np.linalg.solve(M, G @ C[None])                         # (P, m, n)
    return A[None] - B[None] @ X, ok


def _spectral_abscissa(view: _LoopView, gains: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """max Re(pole) (continuous) or max |pole| − 1 (discrete) for each gain vector."""
    out = np.empty(gains.shape[0])
    if view.A.shape[0] == 0:
        # no poles: stable wherever the loop is well posed
        for lo in range(0, gains.shape[0], chunk):
            _, ok = _closed_loop_A(view, gains[lo:lo + chunk])
            out[lo:lo + chunk] = np.where(ok, -np.inf, np.inf)
        return out
    for lo in range(0, gains.shape[0], chunk):
        Acl, ok = _closed_loop_A(view, gains[lo:lo + chunk])
        ev = np.linalg.eigvals(Acl)
        # the shared classification (aeroftc._stability): a pole within the tolerance of the
        # boundary (a disconnected integrator, an undamped mode) is marginal, not stable
        dist = _stability.boundary_distance(ev, discrete=view.dt is not None).max(axis=1)
        tol = _stability.RTOL * np.maximum(1.0, np.abs(ev).max(axis=1))
        # an ill-posed loop (I + diag(k) D singular: a pole at infinity) is not stable
        out[lo:lo + chunk] = np.where(ok, dist + tol, np.inf)
    return out


def _full_gains(view: _LoopView, ch: tuple[int, int], g1: np.ndarray,
                g2: np.ndarray) -> np.ndarray:
    G = np.ones((g1.size, view.m))
    G[:, ch[0]] = g1
    G[:, ch[1]] = g2
    return G


# ---------------------------------------------------------------------------
# the frequency grid


def _omega_range(view: _LoopView) -> tuple[float, float]:
    p = view.ol_poles
    if view.dt is not None:
        T = float(view.dt)
        with np.errstate(divide="ignore"):
            sp = np.log(p[np.abs(p) > 0].astype(complex)) / T
        mags = np.abs(sp)
        nz = mags[mags > 1e-9 / T]
        lo = 1e-4 * (nz.min() if nz.size else 1.0 / T)
        return min(lo, 1e-4 * math.pi / T), math.pi / T
    mags = np.abs(p)
    nz = mags[mags > 1e-9]
    small = nz.min() if nz.size else 1.0
    big = nz.max() if nz.size else 1.0
    hi = 1e3 * max(big, 1.0)
    if view.has_delay:
        tau = float(np.max(np.asarray(view.loop.delay, dtype=float)))
        hi = max(hi, 1e3 / tau)
    return 1e-4 * min(small, 1.0), hi


def _cells(k1: np.ndarray, k2: np.ndarray, lo1: float, h1: float, lo2: float,
           h2: float) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(invalid="ignore", over="ignore"):
        u = np.clip((k1 - lo1) / h1, -1e9, 1e9)
        v = np.clip((k2 - lo2) / h2, -1e9, 1e9)
    return u, v


def _match_swaps(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """For each interval, True if slots must be swapped to continue the curves."""
    def cost(a_u: np.ndarray, a_v: np.ndarray, b_u: np.ndarray, b_v: np.ndarray) -> np.ndarray:
        va, vb = np.isfinite(a_u), np.isfinite(b_u)
        d = np.hypot(a_u - b_u, a_v - b_v)
        return np.where(va & vb, d, np.where(va == vb, 0.0, 1e12))
    with np.errstate(invalid="ignore"):
        same = cost(u[:-1, 0], v[:-1, 0], u[1:, 0], v[1:, 0]) + \
            cost(u[:-1, 1], v[:-1, 1], u[1:, 1], v[1:, 1])
        swap = cost(u[:-1, 0], v[:-1, 0], u[1:, 1], v[1:, 1]) + \
            cost(u[:-1, 1], v[:-1, 1], u[1:, 0], v[1:, 0])
    return swap < same


def _track(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reorder the two slots so each follows one continuous curve."""
    sw = _match_swaps(u, v)
    parity = np.concatenate([[False], np.cumsum(sw) % 2 == 1])
    idx = np.where(parity[:, None], [[1, 0]], [[0, 1]])
    rows = np.arange(u.shape[0])[:, None]
    return u[rows, idx], v[rows, idx]


def _refine_flags(u: np.ndarray, v: np.ndarray, n1: int, n2: int) -> np.ndarray:
    """Intervals whose boundary segments are too long (or end) near the rectangle."""
    def inside(uu: np.ndarray, vv: np.ndarray) -> np.ndarray:
        return (uu > -2) & (uu < n1 + 1) & (vv > -2) & (vv < n2 + 1)
    flags = np.zeros(u.shape[0] - 1, dtype=bool)
    with np.errstate(invalid="ignore"):
        for s in range(2):
            a_u, a_v, b_u, b_v = u[:-1, s], v[:-1, s], u[1:, s], v[1:, s]
            va, vb = np.isfinite(a_u), np.isfinite(b_u)
            length = np.hypot(a_u - b_u, a_v - b_v)
            near = (np.maximum(a_u, b_u) > -2) & (np.minimum(a_u, b_u) < n1 + 1) & \
                (np.maximum(a_v, b_v) > -2) & (np.minimum(a_v, b_v) < n2 + 1)
            flags |= va & vb & near & (length > _SEG_REFINE)
            flags |= (va != vb) & ((va & inside(a_u, a_v)) | (vb & inside(b_u, b_v)))
    return flags


@dataclass
class _Sweep:
    omega: np.ndarray
    coef: np.ndarray
    Lw: np.ndarray | None          # L(jω) on omega (None when the pencil gave the coefficients)
    lines: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]   # k1, k2, omega, on-row?


def _normalised(coef: np.ndarray) -> np.ndarray:
    scale = np.max(np.abs(coef), axis=0)
    return coef / np.where(scale > 0, scale, 1.0)


def _line_function(coef: np.ndarray, fixed: np.ndarray, row: bool | np.ndarray,
                   pointwise: bool = False) -> tuple[np.ndarray, ...]:
    """On the line k2 = fixed (row) or k1 = fixed: det = α + k β; returns (α, β).

    ``row`` may be an array (one flag per point, ``pointwise`` only): rows and columns
    mixed in one call.
    """
    a, b, c, d = _normalised(coef)
    f = fixed if pointwise else fixed[:, None]
    if isinstance(row, np.ndarray):
        return np.where(row, a + c * f, a + b * f), np.where(row, b + d * f, c + d * f)
    if row:
        return a + c * f, b + d * f
    return a + b * f, c + d * f


def _line_candidates(omega: np.ndarray, an: np.ndarray, fixed: np.ndarray, row: bool,
                     free: tuple[float, float]) -> tuple[np.ndarray, ...]:
    """Frequency intervals where ``g = Im(α β̄)`` changes sign on a grid line (see below).

    ``an``: the normalised coefficients on ``omega``.  Returns (line index, interval
    index, g at both ends) of the sign changes whose linearly interpolated gain is
    anywhere near the range ``free``.
    """
    a, b, c, d = an
    # g = Im(α β̄) is a real quadratic in the fixed gain f: q0 + f q1 + f² q2 (all lines at
    # once in real arithmetic)
    if row:
        q0, q1, q2 = (a * np.conj(b)).imag, (a * np.conj(d) + c * np.conj(b)).imag, \
            (c * np.conj(d)).imag
    else:
        q0, q1, q2 = (a * np.conj(c)).imag, (a * np.conj(d) + b * np.conj(c)).imag, \
            (b * np.conj(d)).imag
    fc = fixed[:, None]
    with np.errstate(invalid="ignore", over="ignore"):
        g = q0[None, :] + fc * (q1[None, :] + fc * q2[None, :])
        pos, neg = g > 0, g < 0
    hit = (pos[:, :-1] & neg[:, 1:]) | (neg[:, :-1] & pos[:, 1:])
    li, wi = np.nonzero(hit)
    # keep the crossings whose linearly interpolated gain is anywhere near the range
    f = fixed[li]
    al0, be0 = (a[wi] + c[wi] * f, b[wi] + d[wi] * f) if row else \
        (a[wi] + b[wi] * f, c[wi] + d[wi] * f)
    al1, be1 = (a[wi + 1] + c[wi + 1] * f, b[wi + 1] + d[wi + 1] * f) if row else \
        (a[wi + 1] + b[wi + 1] * f, c[wi + 1] + d[wi + 1] * f)
    ga, gb = g[li, wi], g[li, wi + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = ga / (ga - gb)
        al = al0 + t * (al1 - al0)
        be = be0 + t * (be1 - be0)
        k_est = -(al * np.conj(be)).real / np.abs(be) ** 2
    span = free[1] - free[0]
    near = np.isfinite(k_est) & (k_est > free[0] - span) & (k_est < free[1] + span)
    return li[near], wi[near], ga[near], gb[near]


def _illinois(a: np.ndarray, fa: np.ndarray, b: np.ndarray, fb: np.ndarray, x: np.ndarray,
              fx: np.ndarray, last: np.ndarray) -> tuple[np.ndarray, ...]:
    """One step of the Illinois variant of regula falsi on the brackets ``[a, b]`` (values
    ``fa``, ``fb``) with the new point ``x`` (value ``fx``): the root is in ``[a, x]`` where
    the signs of ``fx`` and ``fa`` differ (``x`` replaces ``b``), else in ``[x, b]``; an end
    kept twice in a row has its value halved.  ``last`` is 1 where ``a`` was kept the step
    before, −1 where ``b`` was.  Returns the new ``a, fa, b, fb, last``."""
    keep_a = np.sign(fx) != np.sign(fa)
    na, nfa = np.where(keep_a, a, x), np.where(keep_a, fa, fx)
    nb, nfb = np.where(keep_a, x, b), np.where(keep_a, fx, fb)
    nfa = np.where(keep_a & (last == 1), nfa / 2, nfa)
    nfb = np.where(~keep_a & (last == -1), nfb / 2, nfb)
    return na, nfa, nb, nfb, np.where(keep_a, 1, -1)


def _line_crossings(coefs: Callable[[np.ndarray], np.ndarray], omega: np.ndarray,
                    coef: np.ndarray, g1: np.ndarray, g2: np.ndarray,
                    free1: tuple[float, float], free2: tuple[float, float],
                    iters: int = 40) -> tuple[np.ndarray, ...]:
    """Exact D-decomposition on grid lines: gain k on the line where det(I + diag(k)L) = 0.

    On a grid line one gain is fixed and the determinant is ``α(ω) + k β(ω)``;
    it vanishes for real ``k`` where ``g = Im(α β̄)`` changes sign (then
    ``k = −Re(α β̄)/|β|²``).  Sign changes on the frequency grid are refined by
    the Illinois variant of regula falsi on the loop's own frequency response (or the
    pencil), until the frequency stops moving (at most ``iters`` steps).  The rows
    (``k2 = g2[j]``) and the columns (``k1 = g1[i]``) are refined together, one
    evaluation of ``coefs`` per step for all of them.
    Returns (line index, k, ω, on a row?) of every crossing with ``k`` in ``free1`` (rows)
    or ``free2`` (columns).
    """
    an = _normalised(coef)
    rl, rw, rga, rgb = _line_candidates(omega, an, g2, True, free1)
    cl, cw, cga, cgb = _line_candidates(omega, an, g1, False, free2)
    li = np.concatenate([rl, cl])
    wi = np.concatenate([rw, cw])
    row = np.concatenate([np.ones(rl.size, bool), np.zeros(cl.size, bool)])
    if li.size == 0:
        z = np.zeros(0)
        return z.astype(int), z, z, z.astype(bool)
    wa, wb = omega[wi].copy(), omega[wi + 1].copy()
    ga, gb = np.concatenate([rga, cga]), np.concatenate([rgb, cgb])
    f = np.where(row, g2[np.where(row, li, 0)], g1[np.where(row, 0, li)])
    last = np.zeros(li.size, int)
    wx = np.where(np.abs(ga) <= np.abs(gb), wa, wb)
    act = np.arange(li.size)                           # crossings not yet converged
    for _ in range(iters):
        a_, b_, ga_, gb_ = wa[act], wb[act], ga[act], gb[act]
        with np.errstate(invalid="ignore", divide="ignore"):
            w_new = (a_ * gb_ - b_ * ga_) / (gb_ - ga_)
        w_new = np.where(np.isfinite(w_new), w_new, 0.5 * (a_ + b_))
        w_new = np.clip(w_new, np.minimum(a_, b_), np.maximum(a_, b_))
        al, be = _line_function(coefs(w_new), f[act], row[act], pointwise=True)
        gx = (al * np.conj(be)).imag
        wa[act], ga[act], wb[act], gb[act], last[act] = _illinois(a_, ga_, b_, gb_, w_new, gx,
                                                                   last[act])
        done = (np.abs(w_new - wx[act]) <= 4e-16 * np.abs(w_new)) | (gx == 0)
        wx[act] = w_new
        act = act[~done]
        if act.size == 0:
            break
    al, be = _line_function(coefs(wx), f, row, pointwise=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = -(al * np.conj(be)).real / np.abs(be) ** 2
    lo = np.where(row, free1[0], free2[0])
    hi = np.where(row, free1[1], free2[1])
    keep = np.isfinite(k) & (k >= lo) & (k <= hi)
    return li[keep], k[keep], wx[keep], row[keep]


def _sweep(view: _LoopView, ch: tuple[int, int], grid: tuple[float, float, float, float],
           n1: int, n2: int,
           pencil: Callable[[np.ndarray], np.ndarray] | None = None) -> _Sweep:
    """The D-decomposition's frequency sweep.

    ``pencil`` given: the coefficients come from it (polynomial form, exact through
    undamped open-loop modes) and the loop's frequency response is evaluated only on
    the initial grid; otherwise from ``L(jω)``.
    """
    lo1, h1, lo2, h2 = grid

    def coefs(w: np.ndarray) -> np.ndarray:
        return pencil(w) if pencil is not None else bilinear_coefficients(view.fr(w), ch)

    g1 = lo1 + h1 * np.arange(n1)
    g2 = lo2 + h2 * np.arange(n2)
    w_lo, w_hi = _omega_range(view)
    omega = np.geomspace(w_lo, w_hi, _N_OMEGA)
    Lw = view.fr(omega)
    # extend upwards while the loop is still large at the top (continuous loops)
    if view.dt is None:
        kmax = max(abs(g1[0]), abs(g1[-1]), abs(g2[0]), abs(g2[-1]), 1.0)
        for _ in range(6):
            top = np.abs(Lw[:, :, -1] - view.D).max()
            if not np.isfinite(top) or top * kmax < 1e-6:
                break
            extra = np.geomspace(omega[-1], omega[-1] * 100, 200)[1:]
            omega = np.concatenate([omega, extra])
            Lw = np.concatenate([Lw, view.fr(extra)], axis=2)
    coef = pencil(omega) if pencil is not None else bilinear_coefficients(Lw, ch)
    # exact crossings on every grid line (rows: k2 fixed; columns: k1 fixed)
    li, lk, lw, on_row = _line_crossings(coefs, omega, coef, g1, g2,
                                         (g1[0] - h1, g1[-1] + h1), (g2[0] - h2, g2[-1] + h2))
    lines = (np.where(on_row, lk, g1[np.where(on_row, 0, li)]),
             np.where(on_row, g2[np.where(on_row, li, 0)], lk), lw, on_row)
    # seed the frequency grid with the crossing frequencies, then refine the curves
    seeds = np.unique(lines[2])
    seeds = seeds[~np.isin(seeds, omega)]
    if seeds.size:
        pos = np.searchsorted(omega, seeds)
        omega = np.insert(omega, pos, seeds)
        if pencil is None:
            Ls = view.fr(seeds)
            Lw = _insert_cols(Lw, pos, Ls)
            coef = _insert_cols(coef, pos, bilinear_coefficients(Ls, ch))
        else:
            coef = _insert_cols(coef, pos, pencil(seeds))
    k1, k2 = _solve_bilinear(coef)
    for _ in range(_MAX_PASSES):
        u, v = _cells(k1, k2, lo1, h1, lo2, h2)
        u, v = _track(u, v)
        flags = _refine_flags(u, v, n1, n2)
        wid = omega[1:] - omega[:-1]
        flags &= wid > 1e-11 * omega[1:]
        if not flags.any() or omega.size > _MAX_OMEGA:
            break
        # split each flagged interval into four (three new frequencies)
        idx = np.nonzero(flags)[0]
        pos = np.repeat(idx + 1, 3)
        frac = np.tile([0.25, 0.5, 0.75], idx.size)
        mids = omega[idx].repeat(3) + frac * wid[idx].repeat(3)
        if pencil is None:
            Lm = view.fr(mids)
            cm = bilinear_coefficients(Lm, ch)
            Lw = _insert_cols(Lw, pos, Lm)
        else:
            cm = pencil(mids)
        km1, km2 = _solve_bilinear(cm)
        omega = np.insert(omega, pos, mids)
        coef = _insert_cols(coef, pos, cm)
        k1 = np.insert(k1, pos, km1, axis=0)
        k2 = np.insert(k2, pos, km2, axis=0)
    return _Sweep(omega=omega, coef=coef, Lw=Lw if pencil is None else None, lines=lines)


def _insert_cols(arr: np.ndarray, pos: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Insert the last-axis columns ``new`` before positions ``pos`` of ``arr``."""
    return np.insert(arr, pos, new, axis=arr.ndim - 1)


# ---------------------------------------------------------------------------
# curves, cuts, regions


def _conic_polylines(coef: np.ndarray, rect: tuple[float, float, float, float],
                     npts: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Points of the real conic ``a + b x + c y + d x y = 0`` inside ``rect``."""
    a, b, c, d = (float(x) for x in coef)
    x_lo, x_hi, y_lo, y_hi = rect
    scale = max(abs(a), abs(b), abs(c), abs(d))
    if scale == 0:
        return []
    a, b, c, d = a / scale, b / scale, c / scale, d / scale
    out = []
    xs = np.linspace(x_lo, x_hi, npts)
    ys = np.linspace(y_lo, y_hi, npts)
    with np.errstate(divide="ignore", invalid="ignore"):
        # y as a function of x and x as a function of y; keep the better-conditioned one
        y_of_x = -(a + b * xs) / (c + d * xs)
        x_of_y = -(a + c * ys) / (b + d * ys)
        gx = np.abs(c + d * xs) * (y_hi - y_lo) >= np.abs(b + d * y_of_x) * (x_hi - x_lo)
        gy = np.abs(b + d * ys) * (x_hi - x_lo) > np.abs(c + d * x_of_y) * (y_hi - y_lo)
    for p, q, good in ((xs, y_of_x, gx), (x_of_y, ys, gy)):
        keep = good & np.isfinite(p) & np.isfinite(q) & (p >= x_lo) & (p <= x_hi) & \
            (q >= y_lo) & (q <= y_hi)
        if keep.any():
            runs = np.split(np.arange(keep.size), np.nonzero(np.diff(keep.astype(int)))[0] + 1)
            for r in runs:
                if keep[r[0]]:
                    out.append((p[r], q[r]))
    return out


def _conic_line_points(coef: np.ndarray, g1: np.ndarray, g2: np.ndarray, lo1: float,
                       h1: float, lo2: float, h2: float) -> np.ndarray:
    """Exact crossings of the conic ``a + b x + c y + d x y = 0`` with every grid line (cells)."""
    a, b, c, d = (float(x) for x in coef)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_row = -(a + c * g2) / (b + d * g2)              # on the rows y = g2[j]
        y_col = -(a + b * g1) / (c + d * g1)              # on the columns x = g1[i]
    pr = np.column_stack([(x_row - lo1) / h1, (g2 - lo2) / h2])
    pc = np.column_stack([(g1 - lo1) / h1, (y_col - lo2) / h2])
    out = np.concatenate([pr, pc])
    n1, n2 = g1.size, g2.size
    ok = np.all(np.isfinite(out), axis=1) & (out[:, 0] >= -1) & (out[:, 0] <= n1) & \
        (out[:, 1] >= -1) & (out[:, 1] <= n2)
    return out[ok]


def _cut_from_conic(coef: np.ndarray, K1: np.ndarray, K2: np.ndarray) -> tuple[np.ndarray, ...]:
    """Grid edges across which the bilinear function changes sign (exact: it is linear there)."""
    a, b, c, d = (float(x) for x in coef)
    scale = max(abs(a), abs(b), abs(c), abs(d))
    if scale == 0:
        z = np.zeros((K1.shape[0] - 1, K1.shape[1]), bool)
        return z, np.zeros((K1.shape[0], K1.shape[1] - 1), bool)
    g = (a + b * K1 + c * K2 + d * K1 * K2) / scale
    s = np.sign(g)
    cut_h = (s[:-1, :] * s[1:, :]) <= 0
    cut_v = (s[:, :-1] * s[:, 1:]) <= 0
    return cut_h, cut_v


def _cut_from_segments(pu: np.ndarray, pv: np.ndarray, qu: np.ndarray, qv: np.ndarray,
                       n1: int, n2: int) -> tuple[np.ndarray, np.ndarray]:
    """Edges cut by segments P→Q (cell coordinates, each at most one cell long)."""
    cut_h = np.zeros((n1 - 1, n2), bool)      # edge (i, j)-(i+1, j) lies on v = j
    cut_v = np.zeros((n1, n2 - 1), bool)      # edge (i, j)-(i, j+1) lies on u = i
    with np.errstate(invalid="ignore", divide="ignore"):
        for (a, b, c, e, cut, na, nb) in ((pv, qv, pu, qu, cut_h, n2, n1),
                                          (pu, qu, pv, qv, cut_v, n1, n2)):
            # crossing of the line (a-coordinate) = integer j; position along it from c→e
            j = np.ceil(np.minimum(a, b))
            hit = (j <= np.maximum(a, b)) & (a != b)
            hit |= (a == b) & (a == np.round(a))
            t = np.where(a != b, (j - a) / np.where(a != b, b - a, 1.0), 0.0)
            pos = c + t * (e - c)
            for cand in (np.floor(pos), np.ceil(pos) - 1):
                i = cand
                ok = hit & (j >= 0) & (j <= na - 1) & (i >= 0) & (i <= nb - 2)
                ii, jj = i[ok].astype(int), j[ok].astype(int)
                if cut is cut_h:
                    cut[ii, jj] = True
                else:
                    cut[jj, ii] = True
    return cut_h, cut_v


def _components(cut_h: np.ndarray, cut_v: np.ndarray) -> tuple[int, np.ndarray]:
    import scipy.sparse
    import scipy.sparse.csgraph

    n1, n2 = cut_v.shape[0], cut_h.shape[1]
    idx = np.arange(n1 * n2).reshape(n1, n2)
    rows, cols = [], []
    ok = ~cut_h
    rows.append(idx[:-1, :][ok])
    cols.append(idx[1:, :][ok])
    ok = ~cut_v
    rows.append(idx[:, :-1][ok])
    cols.append(idx[:, 1:][ok])
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    g = scipy.sparse.coo_matrix((np.ones(r.size, dtype=np.int8), (r, c)), shape=(n1 * n2,) * 2)
    ncomp, labels = scipy.sparse.csgraph.connected_components(g, directed=False)
    return ncomp, labels.reshape(n1, n2)


def _representatives(labels: np.ndarray, ncomp: int, cut_h: np.ndarray,
                     cut_v: np.ndarray) -> np.ndarray:
    """For each region, its node farthest from every cut edge."""
    import scipy.ndimage

    touched = np.zeros(labels.shape, bool)
    touched[:-1, :] |= cut_h
    touched[1:, :] |= cut_h
    touched[:, :-1] |= cut_v
    touched[:, 1:] |= cut_v
    dist = scipy.ndimage.distance_transform_edt(~touched) if touched.any() else \
        np.ones(labels.shape)
    pos = scipy.ndimage.maximum_position(dist, labels, index=np.arange(ncomp))
    return np.array(pos, dtype=int).reshape(ncomp, 2)


def _conic_parts(view: _LoopView, ch: tuple[int, int], pencil: Any, g1: np.ndarray,
                 g2: np.ndarray, K1: Any, K2: Any, cuts: bool = True,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[BoundaryCurve],
                            list[np.ndarray]]:
    """The boundary curves that are real conics: the real root (``s = 0``; ``z = ±1``),
    infinity (``det(I + diag(k) D) = 0``) and the curves lying at an undamped mode's ω₀.

    Returns the grid edges they cut and the nodes exactly on one (both all False when
    ``cuts`` is False), the curves and their points (cells), as the D-decomposition uses
    them.
    """
    n1, n2 = g1.size, g2.size
    lo1, hi1, lo2, hi2 = g1[0], g1[-1], g2[0], g2[-1]
    h1, h2 = (hi1 - lo1) / (n1 - 1), (hi2 - lo2) / (n2 - 1)
    cut_h = np.zeros((n1 - 1, n2), bool)
    cut_v = np.zeros((n1, n2 - 1), bool)
    curves: list[BoundaryCurve] = []
    pts: list[np.ndarray] = []
    rect = (lo1 - 2 * h1, hi1 + 2 * h1, lo2 - 2 * h2, hi2 + 2 * h2)
    # real-root and infinity conics
    conics: list[tuple[np.ndarray, float, str]] = []
    if view.dt is None:
        conics.append((_real_coefficients(view.A, view.B, view.C, view.D, 0.0, ch), 0.0, "real"))
        if np.any(view.D):
            conics.append((_infinity_coefficients(view.D, ch), math.inf, "infinity"))
    else:
        for z, w, kind in ((1.0, 0.0, "real"), (-1.0, math.pi / view.dt, "nyquist")):
            conics.append((_real_coefficients(view.A, view.B, view.C, view.D, z, ch), w, kind))
    on_curve = np.zeros((n1, n2), bool)      # nodes exactly on a real-root conic
    kx, ky = max(abs(lo1), abs(hi1), 1e-300), max(abs(lo2), abs(hi2), 1e-300)
    mono = np.array([1.0, kx, ky, kx * ky])
    p_ol = np.abs(view.ol_poles if view.dt is None else np.abs(np.log(
        view.ol_poles[np.abs(view.ol_poles) > 0]) / view.dt))
    sigma = 1e-3 * float(np.min(p_ol[p_ol > 1e-9], initial=1.0))
    # undamped open-loop modes: the curves that lie entirely at their frequency ω₀
    degenerate = _undamped_conics(pencil, _undamped_frequencies(view)) \
        if pencil is not None else []
    for coef, w, kind in conics + degenerate:
        if kind != "complex":
            # a conic that vanishes identically marks a fixed (hidden) pole on the boundary:
            # it is no curve.  Compare with the same determinant a little off the boundary.
            s0 = 0.0 if kind == "real" and view.dt is None else \
                (1.0 if kind == "real" else -1.0)
            shift = sigma if view.dt is None else sigma * view.dt * (1.0 if s0 > 0 else -1.0)
            ref = _real_coefficients(view.A, view.B, view.C, view.D, s0 + shift, ch) \
                if kind != "infinity" else coef
            if np.max(np.abs(coef) * mono) <= 1e-6 * np.max(np.abs(ref) * mono):
                continue
        # drop terms at round-off level (e.g. the exact zeros of a gain-zero integrator)
        term = np.abs(coef) * mono
        coef = np.where(term < 1e-10 * term.max(), 0.0, coef)
        if cuts:
            ch_, cv_ = _cut_from_conic(coef, K1, K2)
            on_curve |= (coef[0] + coef[1] * K1 + coef[2] * K2 + coef[3] * K1 * K2) == 0
            cut_h |= ch_
            cut_v |= cv_
        for x, y in _conic_polylines(coef, rect, 8 * max(n1, n2)):
            curves.append(BoundaryCurve(x, y, np.full(x.size, w), kind))
            pts.append(np.column_stack([(x - lo1) / h1, (y - lo2) / h2]))
        pts.append(_conic_line_points(coef, g1, g2, lo1, h1, lo2, h2))

    return cut_h, cut_v, on_curve, curves, pts


# ---------------------------------------------------------------------------
# tiny plants: the closed-loop characteristic polynomial in closed form

_TINY_STATES = 4       # at most this many states: Routh–Hurwitz on the grid (continuous loops)
_TINY_SHIFT = 10.0     # the sure-verdict shift σ, in units of the shared pole tolerance
_TINY_BLOCK = 65536    # grid nodes per block of the closed-form path


def _characteristic_coefficients(view: _LoopView, ch: tuple[int, int]) -> np.ndarray:
    """``P`` of shape (4, n + 1): ``p(s; k) = Σ_j (P₀ⱼ + P₁ⱼk₁ + P₂ⱼk₂ + P₃ⱼk₁k₂) sʲ``.

    ``p(s; k) = det [[sI − A, B], [−G C, I + G D]] = det(sI − A) det(I + G L(s))
    = det(I + G D) det(sI − A_cl(k))`` with ``G = diag(k)`` on the two channels (gain 1
    elsewhere): a polynomial in ``s`` of degree ``n`` whose coefficients are bilinear in
    ``(k₁, k₂)`` (each gain multiplies one row).  The four polynomials are interpolated
    from the block determinants at ``n + 1`` points of circles (an exact discrete
    Fourier transform for a polynomial of degree ``n``; six radii spanning the open-loop
    pole magnitudes, each coefficient from the radius with the least round-off); the
    constant terms are the real-root conic (``s = 0``) and the leading ones
    ``det(I + G D)``, set exactly.
    """
    A, B, C, D = view.A, view.B, view.C, view.D
    n, m = B.shape
    M = n + 1
    # radii spanning the open-loop pole magnitudes; each coefficient cⱼ is taken from the
    # radius ρ with the smallest round-off bound eps · max|Φ| / ρʲ (poles spread over
    # decades make any single circle inexact for some coefficient)
    mags = np.abs(view.ol_poles)
    hi = max(1.0, float(np.max(mags, initial=0.0)))
    nz = mags[mags > 1e-12 * hi]
    lo = max(float(np.min(nz, initial=1.0)), 1e-8 * hi)
    radii = np.geomspace(min(lo, 1.0), hi, 6) if hi > lo else np.array([hi])
    s = (radii[:, None] * np.exp(2j * np.pi * np.arange(M) / M)[None, :]).ravel()
    rows_k = np.hstack([-C, D]).astype(complex)
    rows_1 = np.hstack([np.zeros((m, n)), np.eye(m)]).astype(complex)
    base = np.zeros((s.size, n + m, n + m), dtype=complex)
    base[:, :n, :n] = s[:, None, None] * np.eye(n) - A
    base[:, :n, n:] = B
    base[:, n:] = rows_1 + rows_k
    i1, i2 = n + ch[0], n + ch[1]
    vals = np.empty((4, s.size), dtype=complex)
    for q, (r1, r2) in enumerate(((False, False), (True, False), (False, True), (True, True))):
        Mq = base.copy()
        Mq[:, i1] = rows_k[ch[0]] if r1 else rows_1[ch[0]]
        Mq[:, i2] = rows_k[ch[1]] if r2 else rows_1[ch[1]]
        vals[q] = np.linalg.det(Mq)
    vals = vals.reshape(4, radii.size, M)
    # c_j = (1/M) Σ_k Φ(ρ w^k) w^{−jk} / ρ^j  (w = e^{2πi/M}), per radius
    est = (np.fft.fft(vals, axis=2) / M).real / radii[None, :, None] ** np.arange(M)
    bound = np.abs(vals).max(axis=(0, 2))[:, None] / radii[:, None] ** np.arange(M)
    best = np.argmin(bound, axis=0)                               # radius per coefficient
    P = est[:, best, np.arange(M)]
    P[:, 0] = _real_coefficients(A, B, C, D, 0.0, ch)
    P[:, n] = _infinity_coefficients(D, ch) if n else P[:, n]
    # terms at round-off level are zero (an integrator's exact zero, a D that vanishes)
    kx = max(1.0, float(np.max(np.abs(P))))
    return np.where(np.abs(P) <= 1e-13 * kx, 0.0, P)


def _poly_on(P: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Coefficients (n + 1, …) of ``p(s; k)`` at the gains ``(x, y)`` (any shape)."""
    return (P[0][:, None] + P[1][:, None] * x.ravel() + P[2][:, None] * y.ravel()
            + P[3][:, None] * (x * y).ravel()).reshape((P.shape[1],) + np.shape(x))


def _poly_grid(P: np.ndarray, g1: np.ndarray, g2: np.ndarray) -> np.ndarray:
    """:func:`_poly_on` on the whole grid, shape (n + 1, len(g1), len(g2)).

    ``cⱼ = (P₀ⱼ + P₂ⱼk₂) + k₁ (P₁ⱼ + P₃ⱼk₂)``: two operations per coefficient and node.
    """
    al = P[0][:, None] + P[2][:, None] * g2[None, :]
    be = P[1][:, None] + P[3][:, None] * g2[None, :]
    out = np.multiply(g1[None, :, None], be[:, None, :])
    out += al[:, None, :]                   # in place: one large array, no temporaries
    return out


def _taylor_shift(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Coefficients (ascending) of ``p(s + t)`` for each column (``t`` one per column)."""
    a = [c[j].copy() for j in range(c.shape[0] - 1, -1, -1)]   # descending
    n = len(a) - 1
    for i in range(n):
        for j in range(1, n - i + 1):
            a[j] += t * a[j - 1]
    return np.array(a[::-1])


def _hurwitz(c: np.ndarray) -> np.ndarray:
    """Every root strictly in the open left half-plane (Liénard–Chipart, degree ≤ 4).

    ``c`` (n + 1, …) ascending coefficients with a non-zero leading one.  With ``cₙ > 0``:
    ``c₀ > 0`` (n = 1); ``c₀, c₁ > 0`` (n = 2); ``c₀, c₂ > 0`` and ``c₂c₁ > c₃c₀``
    (n = 3); ``c₀, c₂, c₃ > 0`` and ``c₃c₂c₁ > c₁²c₄ + c₃²c₀`` (n = 4): the alternate
    coefficients and the Hurwitz determinants ``Δ_{n−1}, Δ_{n−3}, …`` positive.
    """
    n = c.shape[0] - 1
    if not np.all(c[n] > 0):
        c = c * np.sign(c[n])
    ok = c[0] > 0
    if n == 2:
        ok &= c[1] > 0
    elif n == 3:
        ok &= c[2] > 0
        ok &= c[2] * c[1] > c[3] * c[0]
    elif n == 4:
        ok &= c[2] > 0
        ok &= c[3] > 0
        ok &= c[3] * c[2] * c[1] > c[1] * c[1] * c[4] + c[3] * c[3] * c[0]
    return ok


def _hurwitz_pair(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Δ_{n−1}`` (zero where two roots sum to zero) and ``ω²`` of such a pair ``±jω``.

    Orlando: ``Δ_{n−1} ∝ Π_{i<j}(λᵢ + λⱼ)``; at a pair ``±jω`` on the axis, ``p(jω) = 0``
    gives ``ω² = c₁/c₃`` (n = 3, 4) or ``c₀/c₂`` (n = 2).  ``ω² ≤ 0`` marks a real pair
    ``±r`` (no crossing of the boundary).
    """
    n = c.shape[0] - 1
    with np.errstate(divide="ignore", invalid="ignore"):
        if n == 2:
            return c[1], c[0] / c[2]
        if n == 3:
            return c[2] * c[1] - c[3] * c[0], c[1] / c[3]
        return c[3] * c[2] * c[1] - c[1] * c[1] * c[4] - c[3] * c[3] * c[0], c[1] / c[3]


def _tiny_shifted(P: np.ndarray, g1: np.ndarray, g2: np.ndarray) -> np.ndarray | None:
    """``P`` of ``p(s − σ)`` with one ``σ`` for the whole grid (see :func:`_tiny_verdict`).

    None when ``det(I + G D)`` depends on the gains (then ``σ`` is taken per node).
    """
    n = P.shape[1] - 1
    if np.any(P[1:, n]) or P[0, n] == 0:
        return None
    corners = [(x, y) for x in (g1[0], g1[-1]) for y in (g2[0], g2[-1])]
    big = max(float(np.max(np.abs(P[0] + P[1] * x + P[2] * y + P[3] * x * y)[:n],
                           initial=0.0)) for x, y in corners)
    sigma = _TINY_SHIFT * _stability.RTOL * (2.0 + big / abs(P[0, n]))
    return _taylor_shift(P.T, np.full(4, -sigma)).T


def _tiny_verdict(view: _LoopView, ch: tuple[int, int], shifted_P: np.ndarray | None,
                  c: np.ndarray, g1: np.ndarray, g2: np.ndarray) -> tuple[np.ndarray, int]:
    """Stable at every node: Routh–Hurwitz of ``p(s)`` and of ``p(s − σ)``.

    ``σ = 10 · RTOL · max(1, R)`` with ``R`` a bound on the pole magnitudes (Cauchy's
    ``1 + max |cⱼ/cₙ|``): at least ten times the shared tolerance that
    :mod:`aeroftc._stability` puts round the boundary.  Every root left of ``−σ``:
    stable.  A root at or right of the axis: not stable (unstable, or marginal).  In
    between — every root left of the axis, one within ``σ`` of it, which is also where
    round-off could decide — the node's closed-loop eigenvalues decide, classified as
    everywhere else.  When ``det(I + G D)`` does not depend on the gains (no feedthrough
    in the two channels) one ``σ`` serves the whole grid (bounded at its corners) and the
    shift is applied to the coefficients ``P`` once (``shifted_P``, :func:`_tiny_shifted`);
    else ``σ`` is per node.  ``c``: the coefficients (:func:`_poly_grid`) on the grid
    ``g1 × g2`` (a block of rows).  Returns the mask and the number of nodes decided by
    eigenvalues.
    """
    n = c.shape[0] - 1
    c = c.reshape(n + 1, -1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if shifted_P is not None:
            sure = _hurwitz(_poly_grid(shifted_P, g1, g2).reshape(n + 1, -1))
            left = _hurwitz(c)
        else:
            lead = c[n]
            bound = 1.0 + np.max(np.abs(c[:n] / lead), axis=0, initial=0.0)
            sig = _TINY_SHIFT * _stability.RTOL * bound
            ok = np.isfinite(sig) & (lead != 0)
            sig = np.where(ok, sig, 0.0)
            sure = ok & _hurwitz(_taylor_shift(c, -sig))
            left = ~ok | _hurwitz(c)
    band = left & ~sure
    nb = int(np.count_nonzero(band))
    stable = sure
    if nb:
        ii, jj = np.unravel_index(np.nonzero(band)[0], (g1.size, g2.size))
        stable[band] = _spectral_abscissa(view, _full_gains(view, ch, g1[ii], g2[jj])) < 0
    return stable.reshape(g1.size, g2.size), nb


def _tiny_pair_crossings(P: np.ndarray, g1: np.ndarray, g2: np.ndarray,
                         dl: np.ndarray, iters: int = 60) -> tuple[np.ndarray, ...]:
    """Exact crossings of the grid lines by the curve of a pair ``±jω`` (``Δ_{n−1} = 0``).

    ``dl`` is ``Δ_{n−1}`` on the grid; on every grid edge where it changes sign its root
    is found (along a grid line the coefficients are affine in the free gain, so
    ``Δ_{n−1}`` is a polynomial of degree ≤ n − 1: in closed form for n ≤ 3, by the
    Illinois variant of regula falsi for n = 4), and kept
    where ``ω² > 0`` (a pair on the axis, not a real pair ``±r``).
    Returns (k1, k2, ω, on a row?).
    """
    sgn = np.sign(dl)
    ih, jh = np.nonzero(sgn[:-1, :] * sgn[1:, :] < 0)      # rows: k1 varies, k2 fixed
    iv, jv = np.nonzero(sgn[:, :-1] * sgn[:, 1:] < 0)      # columns: k2 varies
    xa = np.concatenate([g1[ih], g1[iv]])
    xb = np.concatenate([g1[ih + 1], g1[iv]])
    ya = np.concatenate([g2[jh], g2[jv]])
    yb = np.concatenate([g2[jh], g2[jv + 1]])
    row = np.concatenate([np.ones(ih.size, bool), np.zeros(iv.size, bool)])
    if row.size == 0:
        z = np.zeros(0)
        return z, z, z, z.astype(bool)

    ta, tb = np.zeros(row.size), np.ones(row.size)
    fa = np.concatenate([dl[ih, jh], dl[iv, jv]])
    fb = np.concatenate([dl[ih + 1, jh], dl[iv, jv + 1]])
    last = np.zeros(row.size, int)
    tx = np.where(np.abs(fa) <= np.abs(fb), ta, tb)
    act = np.arange(row.size)
    if P.shape[1] <= 4:
        # n ≤ 3: Δ_{n−1}(t) = q₀ + q₁t + q₂t² along the edge (from t = 0, ½, 1); its one
        # root in [0, 1] in closed form (the form without cancellation)
        fm = _hurwitz_pair(_poly_on(P, 0.5 * (xa + xb), 0.5 * (ya + yb)))[0]
        q2 = 2.0 * (fa - 2.0 * fm + fb)
        q1 = fb - fa - q2
        with np.errstate(invalid="ignore", divide="ignore"):
            sq = np.sqrt(np.maximum(q1 * q1 - 4.0 * fa * q2, 0.0))
            den = -q1 - np.where(q1 >= 0, 1.0, -1.0) * sq
            t1 = 2.0 * fa / den
            t2 = den / (2.0 * q2)
            lin = fa / (fa - fb)
        ok1 = np.isfinite(t1) & (t1 >= 0) & (t1 <= 1)
        ok2 = np.isfinite(t2) & (t2 >= 0) & (t2 <= 1)
        tx = np.clip(np.where(ok1, t1, np.where(ok2, t2, lin)), 0.0, 1.0)
        iters = 0
    for _ in range(iters):
        a_, b_, fa_, fb_ = ta[act], tb[act], fa[act], fb[act]
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (a_ * fb_ - b_ * fa_) / (fb_ - fa_)
        t = np.clip(np.where(np.isfinite(t), t, 0.5 * (a_ + b_)), a_, b_)
        x = xa[act] + t * (xb[act] - xa[act])
        y = ya[act] + t * (yb[act] - ya[act])
        fx = _hurwitz_pair(_poly_on(P, x, y))[0]
        ta[act], fa[act], tb[act], fb[act], last[act] = _illinois(a_, fa_, b_, fb_, t, fx,
                                                                   last[act])
        done = (np.abs(t - tx[act]) <= 1e-15) | (fx == 0)
        tx[act] = t
        act = act[~done]
        if act.size == 0:
            break
    k1 = xa + tx * (xb - xa)
    k2 = ya + tx * (yb - ya)
    _, w2 = _hurwitz_pair(_poly_on(P, k1, k2))
    keep = np.isfinite(w2) & (w2 > 0)
    return k1[keep], k2[keep], np.sqrt(w2[keep]), row[keep]


def _common_roots(P: np.ndarray) -> int:
    """Roots shared by the four polynomials of ``P``: closed-loop poles no gain moves."""
    rows = [r for r in P if np.any(r)]
    if not rows:
        return 0
    deg = [int(np.max(np.nonzero(r)[0])) for r in rows]
    ref = rows[int(np.argmax(deg))]
    mu = np.roots(ref[::-1])
    if mu.size == 0:
        return 0
    scale = np.abs(mu)[None, :] ** np.arange(P.shape[1])[:, None]      # |μ|^j
    common = np.ones(mu.size, bool)
    for r in rows:
        val = np.abs(np.polyval(r[::-1], mu))
        common &= val <= 1e-8 * (np.abs(r) @ scale)
    return int(common.sum())


def _tiny_reproduces(view: _LoopView, ch: tuple[int, int], P: np.ndarray, g1: np.ndarray,
                     g2: np.ndarray) -> bool:
    """Whether the closed-form coefficients ``P`` reproduce the closed loop.

    At the grid's four corners and its centre, ``p(s; k)`` must have degree n and vanish
    at the closed-loop eigenvalues to 1e-8 of the size of its terms (``Σ |cⱼ| |λ|ʲ``).  A
    coefficient lost to round-off (the terms at round-off level are set to zero, which is
    not relative to a coefficient's own scale: a loop whose poles are all far slower or
    faster than 1 rad/s) fails this, and the frequency sweep decides instead.
    """
    n = P.shape[1] - 1
    x = np.array([g1[0], g1[0], g1[-1], g1[-1], 0.5 * (g1[0] + g1[-1])])
    y = np.array([g2[0], g2[-1], g2[0], g2[-1], 0.5 * (g2[0] + g2[-1])])
    Acl, ok = _closed_loop_A(view, _full_gains(view, ch, x, y))
    c = _poly_on(P, x, y)
    powers = np.arange(n + 1)
    for q in np.flatnonzero(ok).tolist():
        cq = c[:, q]
        if not np.all(np.isfinite(cq)) or cq[n] == 0:
            return False
        lam = np.linalg.eigvals(Acl[q])
        V = lam[:, None] ** powers[None, :]
        if np.any(np.abs(V @ cq) > 1e-8 * (np.abs(V) @ np.abs(cq))):
            return False
    return True


def _tiny_region(view: _LoopView, ch: tuple[int, int], g1: np.ndarray, g2: np.ndarray,
                 undamped: bool) -> dict[str, Any] | None:
    """The domain of a continuous loop with at most :data:`_TINY_STATES` states, in closed form.

    The closed-loop characteristic polynomial ``p(s; k)`` (:func:`_characteristic_coefficients`)
    is evaluated at every node and its roots placed by Routh–Hurwitz
    (:func:`_tiny_verdict`); no frequency sweep.  The boundary is the same
    D-decomposition: the real-root and infinity conics (:func:`_conic_parts`) and the
    curve of a pair ``±jω`` on the axis, ``Δ_{n−1}(k) = 0`` with ``ω² > 0``
    (:func:`_tiny_pair_crossings`: its exact crossings of every grid line; the curve
    through them from the bilinear equation at those frequencies).  Regions: the
    connected sets of nodes with one sign of ``p(0; k)``, of ``det(I + G D)``, of
    ``Δ_{n−1}`` and one verdict (``Δ_{n−1}`` vanishes also on a real pair ``±r``, inside
    the unstable set: that curve is no boundary, but it may split an unstable region in
    two).  The mask is decided at every node, not one node per region.  ``None`` when
    the coefficients do not reproduce the closed loop (:func:`_tiny_reproduces`).
    """
    import scipy.ndimage

    n1, n2 = g1.size, g2.size
    lo1, lo2 = g1[0], g2[0]
    h1, h2 = (g1[-1] - lo1) / (n1 - 1), (g2[-1] - lo2) / (n2 - 1)
    P = _characteristic_coefficients(view, ch)
    if not _tiny_reproduces(view, ch, P, g1, g2):
        return None
    n = P.shape[1] - 1
    # the grid in blocks of rows (bounded memory, in cache): the verdict, and per node a
    # code of the signs that change only where a pole crosses the boundary
    shifted_P = _tiny_shifted(P, g1, g2)
    stable = np.empty((n1, n2), bool)
    code = np.empty((n1, n2), np.int8)
    dl = np.zeros((n1, n2))
    n_eig = 0
    step = max(1, _TINY_BLOCK // n2)
    for i0 in range(0, n1, step):
        rows = slice(i0, i0 + step)
        c = _poly_grid(P, g1[rows], g2)
        st, nb = _tiny_verdict(view, ch, shifted_P, c, g1[rows], g2)
        stable[rows] = st
        n_eig += nb
        cd = code[rows]
        np.greater_equal(c[0], 0, out=cd.view(bool))
        cd |= (c[n] >= 0).view(np.int8) << 1
        cd |= st.view(np.int8) << 2
        if n >= 2:
            # Δ_{n−1} vanishes also on a real pair ±r (ω² < 0, inside the unstable set):
            # such a curve is no boundary; its crossings are dropped, it may split a region
            d = dl[rows]
            d[...] = _hurwitz_pair(c)[0]
            cd |= (d >= 0).view(np.int8) << 3

    def at(w: np.ndarray) -> np.ndarray:       # the four polynomials at s = jω
        return P @ np.vander(1j * np.asarray(w, dtype=float), n + 1, increasing=True).T

    _, _, _, curves, pts = _conic_parts(view, ch, at if undamped else None, g1, g2, None,
                                        None, cuts=False)
    omega = np.zeros(0)
    if n >= 2:
        k1c, k2c, wc, _ = _tiny_pair_crossings(P, g1, g2, dl)
        pts.append(np.column_stack([(k1c - lo1) / h1, (k2c - lo2) / h2]))
        # the curve through the crossings: both solutions of the bilinear equation at the
        # crossing frequencies, continued slot by slot, split where they leave the grid
        omega = np.unique(wc)
        if omega.size >= 2:
            sk1, sk2 = _solve_bilinear(at(omega))
            u, v = _track(*_cells(sk1, sk2, lo1, h1, lo2, h2))
            win = (u > -2) & (u < n1 + 1) & (v > -2) & (v < n2 + 1)
            for sl in range(2):
                with np.errstate(invalid="ignore"):
                    length = np.hypot(np.diff(u[:, sl]), np.diff(v[:, sl]))
                    good = np.isfinite(length) & (length <= 1.5) & win[:-1, sl] & win[1:, sl]
                ok = np.concatenate([good, [False]])
                starts = np.nonzero(ok & ~np.concatenate([[False], ok[:-1]]))[0]
                ends = np.nonzero(ok & ~np.concatenate([ok[1:], [False]]))[0] + 2
                for i0, i1 in zip(starts.tolist(), ends.tolist(), strict=True):
                    curves.append(BoundaryCurve(lo1 + h1 * u[i0:i1, sl], lo2 + h2 * v[i0:i1, sl],
                                                omega[i0:i1].copy(), "complex"))
    # regions: connected sets of one code
    labels = np.empty((n1, n2), dtype=np.int64)
    ncomp = 0
    for val in np.nonzero(np.bincount(code.ravel()))[0]:
        lab, k = scipy.ndimage.label(code == val)
        np.copyto(labels, lab + (ncomp - 1), where=lab > 0)
        ncomp += k
    # a node of each region: its first in the grid's order
    first = np.full(ncomp, n1 * n2)
    np.minimum.at(first, labels.ravel(), np.arange(n1 * n2))
    reps = np.column_stack(np.unravel_index(first, (n1, n2)))
    return {"stable": stable, "labels": labels, "reps": reps,
            "region_stable": stable[reps[:, 0], reps[:, 1]], "curves": curves, "pts": pts,
            "omega": omega, "n_eig": n_eig, "degree": n,
            "common": _common_roots(P) if undamped else 0}


# ---------------------------------------------------------------------------
# the public function


def stability_region(
    loop: Any,
    k1: tuple[float, float] = (0.0, 2.0),
    k2: tuple[float, float] = (0.0, 2.0),
    *,
    channels: Sequence[int | str] = (0, 1),
    n: int | tuple[int, int] = 201,
    methods: Sequence[str] = (),
) -> StabilityRegion:
    """Stability domain in the plane of the gains of two channels (paper 2, Fig. 3).

    Parameters
    ----------
    loop : aeroftc.Loop
        The feedback loop ``u = −K y``; its channels are the plant inputs.
    k1, k2 : (float, float)
        Ranges of the gains of ``channels[0]`` (x axis) and ``channels[1]``.
    channels : (int or str, int or str)
        The two scaled channels (indices or names); every other channel keeps
        gain 1.  The gains scale the controller outputs: ``L(k) = diag(k) K P``
        and multiply the loop's own gains, exactly as ``loop.with_gains``.
        To scale the plant outputs instead, pass ``Loop(controller, plant)``.
    n : int or (int, int)
        Grid points per axis.
    methods : sequence of str
        Paper 2's methods to run besides the exact D-decomposition, from
        :data:`METHODS`: ``"loop_at_a_time"`` (both channels, eq. 7),
        ``"return_difference"`` (eq. 6), ``"characteristic_loci"`` (eq. 13),
        ``"poles"`` (closed-loop poles at every grid point).  Default ``()``:
        the exact domain alone (fastest; about 0.1-0.6 s for the lateral
        example at 201 × 201, against 10-30 s per method).

    Returns
    -------
    StabilityRegion
        Grids, the exact mask and boundary curves, and a :class:`MethodDomain`
        per method.

    Raises
    ------
    LoopError
        Bad ranges, channels, grid size or method names.

    Notes
    -----
    See the module docstring for the D-decomposition.  Cost: about 1500-5000
    frequency-response evaluations of the loop, a few hundred closed-form
    quadratics per frequency, one closed-loop pole computation per region.  A
    continuous loop without delays of at most four states is solved in closed form
    instead (Routh–Hurwitz of the closed-loop characteristic polynomial at every node;
    ``note`` starts with "closed form").
    """
    import scipy.ndimage

    if isinstance(methods, np.ndarray):
        methods = methods.tolist()
    if not isinstance(methods, str) and (not isinstance(methods, Iterable)
                                         or isinstance(methods, bytes | dict)):
        raise type_error(LoopError)(f"stability_region: methods is {describe(methods)}; "
                                    f"expected a list of method names from {list(METHODS)}")
    methods = tuple(methods) if not isinstance(methods, str) else (methods,)
    for mname in methods:
        if not isinstance(mname, str) or mname not in METHODS:
            raise LoopError(f"stability_region: unknown method {mname!r}; expected some of "
                            f"{list(METHODS)}")
    view = _view(loop)
    if view.m < 2:
        raise LoopError(f"stability_region: the loop has {view.m} channel; a gain plane needs "
                        "at least two")
    ch = _channels(channels, view)
    lo1, hi1 = _range(k1, "k1")
    lo2, hi2 = _range(k2, "k2")
    n1, n2 = _grid_sizes(n)
    g1 = np.linspace(lo1, hi1, n1)
    g2 = np.linspace(lo2, hi2, n2)
    h1, h2 = (hi1 - lo1) / (n1 - 1), (hi2 - lo2) / (n2 - 1)

    t0 = time.perf_counter()
    undamped = _pole_counts(view)[2]
    tiny = view.dt is None and not view.has_delay and 1 <= view.A.shape[0] <= _TINY_STATES
    # a tiny plant: the characteristic polynomial in closed form, no frequency sweep (unless
    # its coefficients do not reproduce the closed loop)
    tr = _tiny_region(view, ch, g1, g2, undamped) if tiny else None
    tiny = tr is not None
    pencil: Any = None
    if undamped and not tiny:
        if view.dt is not None or not view.has_delay:
            pencil = _PencilCoefficients(view.A, view.B, view.C, view.D, ch, view.dt)
        elif hasattr(view.loop, "plant") and hasattr(view.loop, "controller"):
            pencil = _DelayedBlockCoefficients(view.loop, ch)
    sw: _Sweep | None = None
    K1: Any = None
    K2: Any = None
    if tr is not None:
        stable, labels, reps = tr["stable"], tr["labels"], tr["reps"]
        region_stable, curves, pts = tr["region_stable"], tr["curves"], tr["pts"]
        omega, unresolved = tr["omega"], 0
        note = (f"closed form ({tr['degree']} states): det(sI − A) det(I + diag(k) L(s)), the "
                "closed-loop characteristic polynomial, at every grid point, its roots placed "
                f"by Routh–Hurwitz ({tr['n_eig']} point(s) with a pole near the boundary by "
                "their eigenvalues)"
                + (f"; {tr['common']} closed-loop pole(s) the two gains cannot move"
                   if tr["common"] else ""))
    else:
        sw = _sweep(view, ch, (lo1, h1, lo2, h2), n1, n2, pencil)
        K1, K2 = np.meshgrid(g1, g2, indexing="ij")
        cut_h, cut_v, on_curve, curves, pts = _conic_parts(view, ch, pencil, g1, g2, K1, K2)

        # complex crossings
        sk1, sk2 = _solve_bilinear(sw.coef)
        u, v = _cells(sk1, sk2, lo1, h1, lo2, h2)
        u, v = _track(u, v)
        sw_k1 = lo1 + h1 * u
        sw_k2 = lo2 + h2 * v
        unresolved = 0
        seg_p, seg_q = [], []
        win = (u > -2) & (u < n1 + 1) & (v > -2) & (v < n2 + 1)
        for s in range(2):
            a_u, a_v, b_u, b_v = u[:-1, s], v[:-1, s], u[1:, s], v[1:, s]
            with np.errstate(invalid="ignore"):
                length = np.hypot(a_u - b_u, a_v - b_v)
                valid = np.isfinite(length)
                near = valid & (win[:-1, s] | win[1:, s])
                good = near & (length <= _SEG_JUMP)
            unresolved += int(np.count_nonzero(near & (length > _SEG_JUMP) &
                                               (win[:-1, s] & win[1:, s])))
            seg_p.append(np.column_stack([a_u[good], a_v[good]]))
            seg_q.append(np.column_stack([b_u[good], b_v[good]]))
            # polylines: runs of consecutive good segments
            ok = np.concatenate([good, [False]])
            starts = np.nonzero(ok & ~np.concatenate([[False], ok[:-1]]))[0]
            for st in starts:
                en = st
                while ok[en]:
                    en += 1
                sl = slice(st, en + 1)
                curves.append(BoundaryCurve(sw_k1[sl, s].copy(), sw_k2[sl, s].copy(),
                                            sw.omega[sl].copy(), "complex"))
                pts.append(np.column_stack([u[sl, s], v[sl, s]]))
        # turning points: both slots valid on one side of an interval, neither on the other
        fin = np.isfinite(u)
        both = fin[:, 0] & fin[:, 1]
        none = ~fin[:, 0] & ~fin[:, 1]
        for i in np.nonzero((both[:-1] & none[1:]) | (none[:-1] & both[1:]))[0]:
            r = i if both[i] else i + 1
            if math.hypot(u[r, 0] - u[r, 1], v[r, 0] - v[r, 1]) <= _SEG_JUMP and win[r].any():
                seg_p.append(np.array([[u[r, 0], v[r, 0]]]))
                seg_q.append(np.array([[u[r, 1], v[r, 1]]]))
        # exact crossings of the grid lines
        lk1, lk2, _, on_row = sw.lines
        lu, lv = (lk1 - lo1) / h1, (lk2 - lo2) / h2
        i = np.floor(lu[on_row]).astype(int)
        j = np.rint(lv[on_row]).astype(int)
        ok = (i >= 0) & (i <= n1 - 2)
        cut_h[i[ok], j[ok]] = True
        i = np.rint(lu[~on_row]).astype(int)
        j = np.floor(lv[~on_row]).astype(int)
        ok = (j >= 0) & (j <= n2 - 2)
        cut_v[i[ok], j[ok]] = True
        pts.append(np.column_stack([lu, lv]))
        P = np.concatenate(seg_p) if seg_p else np.zeros((0, 2))
        Q = np.concatenate(seg_q) if seg_q else np.zeros((0, 2))
        if P.shape[0]:
            ch_, cv_ = _cut_from_segments(P[:, 0], P[:, 1], Q[:, 0], Q[:, 1], n1, n2)
            cut_h |= ch_
            cut_v |= cv_
            pts.append(P)
            pts.append(Q)

        ncomp, labels = _components(cut_h, cut_v)
        reps = _representatives(labels, ncomp, cut_h, cut_v)
        # a region made of nodes exactly on a real-root conic has a pole at s = 0 (z = ±1):
        # not asymptotically stable, no test needed (e.g. the axis k = 0 of a channel with an
        # integrator)
        region_stable = np.zeros(ncomp, bool)
        pure = scipy.ndimage.minimum(on_curve.astype(int), labels, index=np.arange(ncomp))
        test = np.asarray(pure, dtype=float) == 0
        if test.any():
            gains = _full_gains(view, ch, g1[reps[test, 0]], g2[reps[test, 1]])
            region_stable[test] = _spectral_abscissa(view, gains) < 0
        stable = region_stable[labels]
        note = ""
        if pencil is not None:
            note = ("the open loop has undamped poles on the stability boundary away from s = 0 "
                    "(z = 1): the D-decomposition used det(sI − A) det(I + diag(k) L), which stays "
                    "finite there" + (" (exact delays)" if view.has_delay and view.dt is None
                                      else "")
                    + (f"; {pencil.common} closed-loop pole(s) the two gains cannot move"
                       if pencil.common else ""))
        elif undamped:
            # An undamped open-loop mode with a continuous delay (the state space has only a Padé
            # approximant): det(I + L) is infinite at that frequency and the D-decomposition from
            # L(jω) can miss the boundary curve through it, merging two regions.  Use the
            # closed-loop poles at every node instead, and add the mask's own edges.
            gains = _full_gains(view, ch, K1.ravel(), K2.ravel())
            stable = (_spectral_abscissa(view, gains) < 0).reshape(n1, n2)
            ei, ej = np.nonzero(stable[1:] != stable[:-1])
            fi, fj = np.nonzero(stable[:, 1:] != stable[:, :-1])
            pts.append(np.column_stack([np.r_[ei + 0.5, fi], np.r_[ej, fj + 0.5]]))
            note = ("the open loop has undamped poles on the stability boundary away from s = 0 "
                    "and a delay; the mask comes from the closed-loop poles (Padé delays) at every "
                    "grid point, not from the D-decomposition")
        omega = sw.omega
    ill = np.zeros((n1, n2), bool)
    if np.any(view.D):
        if K1 is None:
            K1, K2 = np.meshgrid(g1, g2, indexing="ij")
        # gains where I + diag(k) D is singular: an algebraic loop, ill-posed (a pole at
        # infinity); never stable, and said so
        ci = _infinity_coefficients(view.D, ch)
        val = ci[0] + ci[1] * K1 + ci[2] * K2 + ci[3] * K1 * K2
        size = np.abs(ci[0]) + np.abs(ci[1] * K1) + np.abs(ci[2] * K2) + np.abs(ci[3] * K1 * K2)
        ill = np.abs(val) <= 1e-12 * size
        if ill.any():
            stable = stable & ~ill
            note = (note + "; " if note else "") + (
                f"{int(ill.sum())} grid point(s) have I + diag(k) D singular (an algebraic "
                "loop: ill-posed, not stable)")
    seconds = time.perf_counter() - t0
    allpts = np.concatenate(pts) if pts else np.zeros((0, 2))
    allpts = allpts[np.all(np.isfinite(allpts), axis=1)]

    region = StabilityRegion(
        k1=g1, k2=g2, stable=stable, boundary=tuple(curves), channels=ch,
        channel_names=(view.names[ch[0]], view.names[ch[1]]), labels=labels,
        region_points=np.column_stack([g1[reps[:, 0]], g2[reps[:, 1]]]),
        region_stable=region_stable, omega=omega, methods={},
        discrete=view.dt is not None, seconds=seconds, unresolved=unresolved,
        boundary_points=allpts * np.array([h1, h2]) + np.array([lo1, lo2]), note=note)
    mgrid = None
    if methods:
        if sw is None:
            sw = _sweep(view, ch, (lo1, h1, lo2, h2), n1, n2, pencil)
        mgrid = _method_grid(view, sw)
    for mname in methods:
        for dom in _run_method(mname, view, ch, g1, g2, mgrid):
            if ill.any() and dom.stable[ill].any():
                # a Nyquist count of a constant det(I + diag(k) D) = 0 sees no encirclement:
                # an ill-posed loop is not stable whatever the count says
                dom = replace(dom, stable=dom.stable & ~ill,
                              note=dom.note + "; ill-posed gains (I + diag(k) D singular) set "
                              "not stable")
            region.methods[dom.method] = dom
    return region


# ---------------------------------------------------------------------------
# paper 2's methods, each with its own Nyquist count


def _pole_counts(view: _LoopView) -> tuple[int, int, bool]:
    """(open-loop poles strictly unstable, poles at s = 0 / z = 1, other poles on the boundary)."""
    p = view.ol_poles
    discrete = view.dt is not None
    tol = _stability.tolerance(p)                       # the shared pole tolerance
    d = _stability.boundary_distance(p, discrete=discrete)
    at_one = np.abs(p - (1.0 if discrete else 0.0)) <= tol
    unst = d > tol
    on = (np.abs(d) <= tol) & ~at_one
    return int(unst.sum()), int(at_one.sum()), bool(on.any())


def _pole_order(abs0: np.ndarray, abs1: np.ndarray, omega: np.ndarray, i1: int) -> np.ndarray:
    """``q`` from ``|F|`` at ``omega[0]`` and ``omega[i1]`` (see :func:`_winding`)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (np.log(abs1) - np.log(abs0)) / math.log(omega[i1] / omega[0])
    q: np.ndarray = np.rint(-np.nan_to_num(slope, nan=0.0, posinf=0.0, neginf=0.0))
    return q


def _first_decade(omega: np.ndarray) -> int:
    i1 = int(np.searchsorted(omega, 10.0 * omega[0]))
    return min(max(i1, 1), omega.size - 1)


def _winding_reference(F: np.ndarray) -> np.ndarray:
    """Σ angle(F[k+1]/F[k]) / π along the last axis (NaN increments skipped), densely."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inc = np.angle(F[..., 1:] / F[..., :-1])
        turns: np.ndarray = np.nansum(inc, axis=-1) / math.pi
    return turns


def _irregular_rows(*parts: np.ndarray) -> np.ndarray:
    """Rows (all axes but the last) with a non-finite or an exactly zero sample in
    any of the complex arrays given as ``re, im, re, im, …``."""
    bad = np.zeros(parts[0].shape[:-1], bool)
    with np.errstate(all="ignore"):
        for re, im in zip(parts[::2], parts[1::2], strict=True):
            # a sum is finite iff every term is (or overflows: then the reference, harmlessly)
            bad |= ~np.isfinite(re.sum(axis=-1) + im.sum(axis=-1))
            zero = re == 0
            if zero.any():
                bad |= (zero & (im == 0)).any(axis=-1)
    return bad


def _axis_crossings(re0: np.ndarray, im0: np.ndarray, re1: np.ndarray, im1: np.ndarray,
                    low0: np.ndarray, low1: np.ndarray) -> np.ndarray:
    """Signed crossings of the negative real axis by the segments ``z0 → z1`` (2-D,
    segments on the last axis), summed per row: +1 counter-clockwise, −1 clockwise.

    ``low = Im z < 0`` (a sample on the axis counts as above it, the convention of
    :func:`_arg_above`).  Only the segments whose ``low`` changes are evaluated: the
    crossing lies on the negative real axis iff the cross product
    ``Re z0 Im z1 − Im z0 Re z1`` has the sign of the turn (``> 0`` going down, ``< 0`` up).
    """
    r, k = np.nonzero(low0 != low1)
    x = re0[r, k] * im1[r, k] - im0[r, k] * re1[r, k]
    down = low1[r, k]
    s = (down & (x > 0)).astype(float) - (~down & (x < 0))
    out: np.ndarray = np.bincount(r, weights=s, minlength=low0.shape[0])
    return out


def _arg_above(re: np.ndarray, im: np.ndarray) -> np.ndarray:
    """arg z in (−π, π], a sample on the negative real axis (either signed zero) at +π."""
    out: np.ndarray = np.arctan2(im + 0.0, re)
    return out


def _polygon_turns(re: np.ndarray, im: np.ndarray) -> np.ndarray:
    """``Σ_k angle(F[k+1]/F[k]) / π`` along the last axis of the 2-D ``F = re + j im``,
    without a complex temporary: the winding of the polygon through the samples is
    ``(arg F_end − arg F_0)/π + 2 × (signed crossings of the negative real axis)``.

    Equal to :func:`_winding_reference` up to rounding (a segment passing within
    rounding of the origin, an increment of ±π, is ambiguous in both).  Rows with a
    non-finite or zero sample take the reference (its ``nansum`` semantics).
    """
    low = im < 0
    cross = _axis_crossings(re[:, :-1], im[:, :-1], re[:, 1:], im[:, 1:],
                            low[:, :-1], low[:, 1:])
    turns: np.ndarray = ((_arg_above(re[:, -1], im[:, -1]) - _arg_above(re[:, 0], im[:, 0]))
                         / math.pi + 2.0 * cross)
    bad = _irregular_rows(re, im)
    if bad.any():
        F = np.empty(re[bad].shape, complex)
        F.real, F.imag = re[bad], im[bad]
        turns[bad] = _winding_reference(F)
    return turns


def _winding(F: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Phase change (in units of π) of F along the ω grid, and its pole order q at ω → 0.

    ``F`` has frequency on the last axis.  The phase change is ``Σ angle(F[k+1]/F[k])``
    (non-finite increments skipped), counted by :func:`_polygon_turns`.  Near ``ω = 0``
    F behaves like ``c (jω)^(−q)``; ``q`` is read from the slope of ``log|F|`` over the
    first decade of the grid.
    """
    F = np.asarray(F)
    shape = F.shape[:-1]
    F2 = F.reshape(-1, F.shape[-1])
    return _winding_parts(F2.real, F2.imag, omega, shape)


def _winding_parts(re: np.ndarray, im: np.ndarray, omega: np.ndarray,
                   shape: tuple[int, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_winding` of ``F = re + j im`` (2-D, frequency on the last axis)."""
    i1 = _first_decade(omega)
    turns = _polygon_turns(re, im)
    q = _pole_order(np.hypot(re[:, 0], im[:, 0]), np.hypot(re[:, i1], im[:, i1]), omega, i1)
    if shape is not None:
        return turns.reshape(shape), q.reshape(shape)
    return turns, q


def _nyquist_chunks(npts: int, nw: int) -> int:
    # ~300 000 samples a chunk: the temporaries stay in cache (3 000 000 was 2× slower)
    return max(1, int(300_000 // max(nw, 1)))


def _edge_points(stable: np.ndarray, g1: np.ndarray, g2: np.ndarray,
                 value: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Points on the grid edges where ``stable`` changes (interpolating ``value`` = 0 if given)."""
    xs, ys = [], []
    dh = stable[:-1, :] != stable[1:, :]
    dv = stable[:, :-1] != stable[:, 1:]
    i, j = np.nonzero(dh)
    t = np.full(i.size, 0.5)
    if value is not None and i.size:
        a, b = value[i, j], value[i + 1, j]
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(np.nan_to_num(a / (a - b), nan=0.5), 0.0, 1.0)
    xs.append(g1[i] + t * (g1[i + 1] - g1[i]))
    ys.append(g2[j])
    i, j = np.nonzero(dv)
    t = np.full(i.size, 0.5)
    if value is not None and i.size:
        a, b = value[i, j], value[i, j + 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(np.nan_to_num(a / (a - b), nan=0.5), 0.0, 1.0)
    xs.append(g1[i])
    ys.append(g2[j] + t * (g2[j + 1] - g2[j]))
    return np.concatenate(xs), np.concatenate(ys)


def _gain_matrix(view: _LoopView, ch: tuple[int, int], G1: np.ndarray,
                 G2: np.ndarray) -> np.ndarray:
    kf = np.ones(G1.shape + (view.m,))
    kf[..., ch[0]] = G1
    kf[..., ch[1]] = G2
    return kf


def _counted_domain(
    method: str,
    count: Callable[[slice], tuple[np.ndarray, np.ndarray]],
    step: int,
    shape: tuple[int, int],
    g1: np.ndarray,
    g2: np.ndarray,
    P: int,
    r0: int,
    t0: float,
    note: str,
) -> list[MethodDomain]:
    """A method's mask from a Nyquist count per grid node, in chunks of ``step`` nodes.

    ``count(slice)`` returns (encirclements, boundary-pole count q) of those nodes;
    stable where ``Z = P − turns + q/2`` is 0 and ``q`` equals the open loop's ``r0``.
    """
    total = shape[0] * shape[1]
    Z = np.empty(total)
    Q = np.empty(total)
    for lo in range(0, total, step):
        turns, q = count(slice(lo, lo + step))
        Z[lo:lo + step] = P - turns + q / 2
        Q[lo:lo + step] = q
    stable = ((np.rint(Z) == 0) & (Q == r0)).reshape(shape)
    x, y = _edge_points(stable, g1, g2)
    return [MethodDomain(method, stable, x, y, np.full(x.size, np.nan),
                         time.perf_counter() - t0, note)]


def _run_method(name: str, view: _LoopView, ch: tuple[int, int], g1: np.ndarray,
                g2: np.ndarray, mgrid: Any) -> list[MethodDomain]:
    t0 = time.perf_counter()
    n1, n2 = g1.size, g2.size
    K1, K2 = np.meshgrid(g1, g2, indexing="ij")
    omega, Lw = mgrid
    coef = bilinear_coefficients(Lw, ch)
    P, r0, on_axis = _pole_counts(view)
    caveat = " (open-loop poles on the stability boundary away from s = 0: counts unreliable)" \
        if on_axis else ""
    if name == "poles":
        G = _full_gains(view, ch, K1.ravel(), K2.ravel())
        alpha = _spectral_abscissa(view, G).reshape(n1, n2)
        stable = alpha < 0
        x, y = _edge_points(stable, g1, g2, alpha)
        kind = "max |z| − 1" if view.dt is not None else "max Re s"
        return [MethodDomain("poles", stable, x, y, np.full(x.size, np.nan),
                             time.perf_counter() - t0,
                             f"closed-loop poles at each of the {n1 * n2} grid points "
                             f"(eigenvalues of A − B(I+GD)⁻¹GC; boundary where {kind} = 0"
                             + (", delays by Padé approximants" if view.has_delay else "")
                             + ")")]

    if name == "return_difference":
        a, b, c, d = coef
        k1f, k2f = K1.ravel(), K2.ravel()

        parts = [(u.real.copy(), u.imag.copy()) for u in (a, b, c, d)]

        def count_det(sl: slice) -> tuple[np.ndarray, np.ndarray]:
            x, y = k1f[sl, None], k2f[sl, None]
            # Re and Im of a + b·x + c·y + d·x·y, the real x, y applied to each part in the
            # order complex arithmetic rounds them (the same bits, no complex temporary)
            re_im = []
            for (ar, br, cr, dr) in zip(*parts, strict=True):
                f = br * x
                f += ar
                t = cr * y
                f += t
                np.multiply(dr, x, out=t)
                t *= y
                f += t
                re_im.append(f)
            return _winding_parts(re_im[0], re_im[1], omega)

        return _counted_domain(
            "return_difference", count_det, _nyquist_chunks(n1 * n2, omega.size),
            (n1, n2), g1, g2, P, r0, t0,
            "generalised Nyquist: Z = P − Δarg det(I + diag(k)L(jω))/π + q/2 "
            f"on {omega.size} frequencies (paper 2, eq. 6)" + caveat)

    if name == "characteristic_loci":
        kf = _gain_matrix(view, ch, K1, K2).reshape(n1 * n2, view.m)
        Lt = np.moveaxis(Lw, 2, 0)                                 # (N, m, m)

        def count_loci(sl: slice) -> tuple[np.ndarray, np.ndarray]:
            return _loci_turns(kf[sl], Lt, omega)

        return _counted_domain(
            "characteristic_loci", count_loci,
            max(1, _nyquist_chunks(n1 * n2, omega.size) // max(1, view.m)),
            (n1, n2), g1, g2, P, r0, t0,
            "Nyquist count of the eigenvalue loci λᵢ(diag(k)L(jω)) round −1, "
            "tracked in frequency (paper 2, eq. 13)" + caveat)

    if name == "loop_at_a_time":
        out = []
        for c_idx, o_idx, gc, go, axis in ((ch[0], ch[1], g1, g2, 0), (ch[1], ch[0], g2, g1, 1)):
            stable_co, bc, bo, bw = _loop_at_a_time(view, c_idx, o_idx, gc, go, omega, Lw, P, r0)
            stable = stable_co if axis == 0 else stable_co.T
            if axis == 0:
                bx, by = bc, bo
            else:
                bx, by = bo, bc
            out.append(MethodDomain(
                f"loop_at_a_time[{view.names[c_idx]}]", stable, bx, by, bw,
                time.perf_counter() - t0,
                f"loop broken at {view.names[c_idx]!r}, {view.names[o_idx]!r} closed: "
                "two-step Nyquist count; boundary where k·L_eff(jω) passes through −1 "
                "(paper 2, eq. 7)" + caveat))
            t0 = time.perf_counter()
        return out
    raise LoopError(f"unknown method {name!r}")  # pragma: no cover - validated earlier


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + math.pi) % (2 * math.pi) - math.pi


def _method_grid(view: _LoopView, sw: _Sweep,
                 rel: float = 2e-3) -> tuple[np.ndarray, np.ndarray]:
    """The frequency grid of the Nyquist counts, and the loop on it.

    The sweep's grid thinned to a relative spacing of at least ``rel`` and
    extended at least three decades downwards, and down to the shared
    marginal band (:func:`aeroftc._stability.tolerance` of the open-loop poles), so
    that slow closed-loop poles (near ``s = 0`` but outside the band, hence stable)
    leave the low-frequency phase constant and the pole order ``q`` read there is
    exact.  A closed-loop pole within about 3.5 bands of s = 0 reads as a pole at 0
    there (not stable): conservative next to the marginal band, never optimistic.
    """
    band = (_stability.RTOL / float(view.dt) if view.dt is not None
            else _stability.tolerance(view.ol_poles))
    lo = min(sw.omega[0] * 1e-3, band)
    decades = math.log10(sw.omega[0] / lo)
    low = np.geomspace(lo, sw.omega[0], max(301, int(100 * decades) + 1))[:-1]
    omega = np.concatenate([low, sw.omega])
    keep = np.zeros(omega.size, bool)
    last = -np.inf
    for i, x in enumerate(np.log(omega)):
        if x - last >= rel:
            keep[i] = True
            last = x
    keep[-1] = True
    Lw = np.concatenate([view.fr(low), sw.Lw if sw.Lw is not None else view.fr(sw.omega)],
                        axis=2)
    return omega[keep], Lw[:, :, keep]


def _loci_turns(kk: np.ndarray, Lt: np.ndarray,
                omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total phase change (units of π) of 1 + λᵢ(diag(k) L(jω)) over the loci, tracked in ω.

    Each eigenvalue is followed continuously from one frequency to the next
    (the pairing that moves the eigenvalues least); returns also the pole
    order ``q`` at ω → 0 of ``Π(1 + λᵢ)``.
    """
    p, m = kk.shape
    N = Lt.shape[0]
    with np.errstate(all="ignore"):
        if m == 2:
            f1, f2 = _loci_pair(kk, Lt)
            # the pairing of consecutive frequencies that moves the two loci least
            d = np.empty((p, N - 1), complex)
            np.subtract(f1[:, 1:], f1[:, :-1], out=d)
            d_same = np.abs(d)
            np.subtract(f2[:, 1:], f2[:, :-1], out=d)
            d_same += np.abs(d)
            np.subtract(f2[:, 1:], f1[:, :-1], out=d)
            d_swap = np.abs(d)
            np.subtract(f1[:, 1:], f2[:, :-1], out=d)
            d_swap += np.abs(d)
            swap = d_swap < d_same
            turns = _pair_turns(f1, f2, swap)
            i1 = _first_decade(omega)
            ends = np.abs(f1[:, [0, i1]] * f2[:, [0, i1]])            # |Π(1 + λᵢ)| there
            q = _pole_order(ends[:, 0], ends[:, 1], omega, i1)
            return turns, q
        M = kk[:, None, :, None] * Lt[None]                             # (p, N, m, m)
        f = 1.0 + np.linalg.eigvals(M)                                  # (p, N, m) raw order
        ph = np.angle(f)
        # pair the eigenvalues of consecutive frequencies by the permutation that moves them
        # least (the order within one frequency is arbitrary; only the pairing matters)
        best = np.full(f.shape[:1] + (N - 1,), np.inf)
        inc = np.zeros_like(best)
        for perm in itertools.permutations(range(m)):
            nxt = f[:, 1:, list(perm)]
            cost = np.sum(np.abs(nxt - f[:, :-1, :]), axis=2)
            take = cost < best
            best = np.where(take, cost, best)
            step = np.sum(_wrap(ph[:, 1:, list(perm)] - ph[:, :-1, :]), axis=2)
            inc = np.where(take, step, inc)
        turns = np.nansum(inc, axis=1) / math.pi
        _, q = _winding(np.prod(f, axis=2), omega)
        return turns, q


def _scaled_rows(k: np.ndarray, row: np.ndarray) -> np.ndarray:
    """``k[:, None] * row[None, :]`` (real ``k``, complex ``row``), each distinct ``k`` once."""
    u, inv = np.unique(k, return_inverse=True)
    out: np.ndarray = (u[:, None] * row[None, :])[inv.reshape(-1)]
    return out


def _loci_pair(kk: np.ndarray, Lt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``1 + λ₁,₂`` of ``diag(k) L`` (2 × 2) in raw order: ``1 + tr/2 ± √(tr²/4 − det)``.

    Rows are the gains ``kk`` (p × 2), columns the frequencies of ``Lt`` (N × 2 × 2).
    The products of the few distinct gains with ``L`` are formed once, the rest in
    place, by the same floating-point operations as the plain expression (the same bits).
    """
    tr = _scaled_rows(kk[:, 0], Lt[:, 0, 0])
    tr += _scaled_rows(kk[:, 1], Lt[:, 1, 1])
    det = _scaled_rows(kk[:, 0] * kk[:, 1], Lt[:, 0, 0] * Lt[:, 1, 1] - Lt[:, 0, 1] * Lt[:, 1, 0])
    root = np.multiply(tr, tr)
    root /= 4
    root -= det
    np.sqrt(root, out=root)
    half = np.divide(tr, 2, out=det)
    half += 1.0
    f1 = half + root
    np.subtract(half, root, out=half)
    return f1, half


def _pair_turns_reference(f1: np.ndarray, f2: np.ndarray, swap: np.ndarray) -> np.ndarray:
    """Σ over both tracked loci of the wrapped phase increments / π, densely (NaN skipped)."""
    p1, p2 = np.angle(f1), np.angle(f2)
    inc = np.where(swap, _wrap(p2[:, 1:] - p1[:, :-1]) + _wrap(p1[:, 1:] - p2[:, :-1]),
                   _wrap(p1[:, 1:] - p1[:, :-1]) + _wrap(p2[:, 1:] - p2[:, :-1]))
    turns: np.ndarray = np.nansum(inc, axis=1) / math.pi
    return turns


def _pair_turns(f1: np.ndarray, f2: np.ndarray, swap: np.ndarray) -> np.ndarray:
    """Phase change (units of π) of two loci ``f1, f2`` (rows × frequency), summed, where
    ``swap[:, k]`` pairs ``f1[k] → f2[k+1]`` and ``f2[k] → f1[k+1]``.

    Each locus step contributes its wrapped phase increment; summed over both loci the
    unwrapped parts telescope to ``arg f1 + arg f2`` at the end minus the start whatever
    the pairing, so the total is that plus 2 × the signed crossings of the negative real
    axis by the paired segments (:func:`_axis_crossings`).  Equal to
    :func:`_pair_turns_reference` up to rounding; rows with a non-finite or zero sample
    take it.
    """
    r1, i1, r2, i2 = f1.real, f1.imag, f2.real, f2.imag
    low1, low2 = i1 < 0, i2 < 0
    nxt = slice(1, None)
    to1 = np.where(swap, low2[:, nxt], low1[:, nxt])        # the step taken by f1[k]
    to2 = np.where(swap, low1[:, nxt], low2[:, nxt])        # and by f2[k]
    cross = np.zeros(f1.shape[0])
    for src_r, src_i, low, to, a, b in ((r1, i1, low1, to1, f2, f1), (r2, i2, low2, to2, f1, f2)):
        r, k = np.nonzero(low[:, :-1] != to)
        dst = np.where(swap[r, k], a[r, k + 1], b[r, k + 1])
        x = src_r[r, k] * dst.imag - src_i[r, k] * dst.real
        down = to[r, k]
        cross += np.bincount(r, weights=(down & (x > 0)).astype(float) - (~down & (x < 0)),
                             minlength=f1.shape[0])
    turns: np.ndarray = ((_arg_above(r1[:, -1], i1[:, -1]) + _arg_above(r2[:, -1], i2[:, -1])
                          - _arg_above(r1[:, 0], i1[:, 0]) - _arg_above(r2[:, 0], i2[:, 0]))
                         / math.pi + 2.0 * cross)
    bad = _irregular_rows(r1, i1, r2, i2)
    if bad.any():
        turns[bad] = _pair_turns_reference(f1[bad], f2[bad], swap[bad])
    return turns


_INNER_BLOCK = 2_000_000   # matrix entries of the inner loops solved at once (loop at a time)


def _loop_at_a_time(view: _LoopView, c: int, o: int, gc: np.ndarray, go: np.ndarray,
                    omega: np.ndarray, Lw: np.ndarray, P: int,
                    r0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Loop broken at channel ``c`` with the others closed (``o`` at gain ``go``, rest at 1).

    Returns the mask ``[i_c, i_o]`` and the boundary points (k_c, k_o, ω).
    """
    m = view.m
    rest = [i for i in range(m) if i not in (c,)]
    Lt = np.moveaxis(Lw, 2, 0)                                       # (N, m, m)
    L_cc = Lt[:, c, c]
    L_cO = Lt[:, c, :][:, rest]                                      # (N, r)
    L_Oc = Lt[:, :, c][:, rest]
    L_OO = Lt[:, rest][:, :, rest]                                   # (N, r, r)
    pos_o = rest.index(o)
    nc, no = gc.size, go.size
    mask = np.zeros((nc, no), bool)
    bc, bo, bw = [], [], []
    r = len(rest)
    # the inner loops (the other channels closed, channel c open), many k_o at once (blocks
    # of at most ~2M matrix entries)
    N = Lt.shape[0]
    F_in = np.empty((no, N), complex)
    L_eff_all = np.empty((no, N), complex)
    well_all = np.empty(no, bool)
    block = max(1, _INNER_BLOCK // max(1, N * r * r))
    for lo in range(0, no, block):
        kO = np.ones((min(block, no - lo), r))
        kO[:, pos_o] = go[lo:lo + block]
        M_in = np.eye(r)[None, None] + kO[:, None, :, None] * L_OO[None]   # I + K_O L_OO
        with np.errstate(all="ignore"):
            F_in[lo:lo + block] = np.linalg.det(M_in) if r > 1 else M_in[:, :, 0, 0]
            # I + K_O L_OO singular (an ill-posed static inner loop, or an inner pole exactly
            # on the boundary): not stable at this k_o; solve the others
            fin = np.all(np.isfinite(M_in), axis=(2, 3))
            cond = np.full(fin.shape, np.inf)
            if r == 1:
                # a 1 × 1 matrix: σ/σ = 1, or ∞ where σ = |x| is 0 or overflows (what
                # np.linalg.cond returns, without an SVD per frequency)
                mag = np.abs(M_in[fin][:, 0, 0])
                cond[fin] = np.where((mag > 0) & np.isfinite(mag), 1.0, np.inf)
            else:
                cond[fin] = np.linalg.cond(M_in[fin])
            well = cond < 1e12
            well_all[lo:lo + block] = well.all(axis=1)
            M_safe = np.where(well[:, :, None, None], M_in, np.eye(r)[None, None])
            X = np.linalg.solve(M_safe, (kO[:, None, :] * L_Oc[None])[:, :, :, None])[..., 0]
            X[~well] = np.nan
            for b in range(X.shape[0]):
                L_eff_all[lo + b] = L_cc - np.einsum("Nr,Nr->N", L_cO, X[b])  # paper 2, eq. 7
    t_in, q_in = _winding(F_in, omega)
    Z_in = P - t_in + q_in / 2
    for j, k_o in enumerate(go):
        L_eff = L_eff_all[j]
        F_out = 1.0 + gc[:, None] * L_eff[None, :]
        t_out, q_out = _winding(F_out, omega)
        Z = Z_in[j] - t_out + q_out / 2
        mask[:, j] = (np.rint(Z) == 0) & (q_in[j] + q_out == r0) & bool(well_all[j])
        # crossings of the real axis: k_c = −1 / L_eff(jω*)
        im = L_eff.imag
        with np.errstate(all="ignore"):
            idx = np.nonzero(np.isfinite(im[:-1]) & np.isfinite(im[1:]) &
                             (np.sign(im[:-1]) * np.sign(im[1:]) < 0))[0]
            t = im[idx] / (im[idx] - im[idx + 1])
            re = L_eff.real[idx] + t * (L_eff.real[idx + 1] - L_eff.real[idx])
            kc = -1.0 / re
            wc = omega[idx] + t * (omega[idx + 1] - omega[idx])
        ends = [(0, 0.0)] + ([(omega.size - 1, omega[-1])] if view.dt is not None else [])
        for e, w_e in ends:
            z = L_eff[e]
            if np.isfinite(z) and z != 0 and abs(z.imag) <= 1e-6 * abs(z):
                kc = np.append(kc, -1.0 / z.real)
                wc = np.append(wc, w_e)
        keep = np.isfinite(kc) & (kc >= gc[0]) & (kc <= gc[-1])
        bc.append(kc[keep])
        bo.append(np.full(int(keep.sum()), k_o))
        bw.append(wc[keep])
    return mask, np.concatenate(bc), np.concatenate(bo), np.concatenate(bw)


# ===========================================================================
# Issue 17 (branch i17): the margin of one loop as a function of the other loop's gain,
# and the state (output) cut read naively.  Self-contained section; it only calls the
# loop-at-a-time margins of aeroftc.stability and the disk margins of aeroftc.margins.
# ===========================================================================

__all__ += ["MarginDependence", "margin_dependence", "StateCutReading", "state_cut_reading"]


def _ro17(a: object, dtype: type = float) -> np.ndarray:
    arr: np.ndarray = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


def _json17(x: Any) -> Any:
    """Strict-JSON value: arrays to lists, non-finite floats (inf margins, nan) to None."""
    if isinstance(x, np.ndarray):
        return [_json17(v) for v in x.tolist()]
    if isinstance(x, list | tuple):
        return [_json17(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    return x


@result
@dataclass(frozen=True, eq=False)
class MarginDependence:
    """Margins of loop ``channel`` (broken at its plant input, the others closed) against
    the gain of loop ``other`` — paper 2's conclusion made visible: the transfer function
    that decides stability (eq. 7) depends non-linearly on the other loop's gain, so a
    loop's gain and phase margins are no constants of the design.

    Every array has one entry per value of ``other_gain``; gains are factors on the
    loop's own channel gains (as :meth:`aeroftc.Loop.with_gains`).

    Attributes
    ----------
    channel, other : str
        The loop whose margins are taken, and the loop whose gain is swept.
    other_gain : ndarray
    stable : ndarray of bool
        The closed loop (``channel`` at gain 1, ``other`` at ``other_gain``) by the
        loop-at-a-time Nyquist count.
    gain_margin, gain_margin_frequency, lower_gain_margin, phase_margin_deg,
    phase_margin_frequency, delay_margin_s : ndarray
        Classical loop-at-a-time margins of ``channel``
        (:class:`aeroftc.stability.ChannelMargins`; factors, rad/s, degrees, seconds).
        ``gain_margin`` × the channel's gain is the stability boundary on the line
        ``other = other_gain``: the domain's boundary curve.
    disk_alpha, disk_gain_margin_db, disk_phase_margin_deg : ndarray
        Disk margin of ``channel`` alone, the others closed
        (:func:`aeroftc.margins.disk_margins`, loop at a time).
    multiloop_alpha, multiloop_gain_margin_db, multiloop_phase_margin_deg : ndarray
        Disk margin of every channel perturbed at once (simultaneous, certified μ bound).
    disagreement_db : ndarray
        ``20 log10(gain_margin) − multiloop_gain_margin_db``: how much the classical
        one-loop gain margin overstates what the loops tolerate together (nan where the
        loop is unstable or a margin is infinite).
    worst : int
        Index of the largest ``disagreement_db`` (−1 when none is finite).
    """

    channel: str
    other: str
    other_gain: np.ndarray
    stable: np.ndarray
    gain_margin: np.ndarray
    gain_margin_frequency: np.ndarray
    lower_gain_margin: np.ndarray
    phase_margin_deg: np.ndarray
    phase_margin_frequency: np.ndarray
    delay_margin_s: np.ndarray
    disk_alpha: np.ndarray
    disk_gain_margin_db: np.ndarray
    disk_phase_margin_deg: np.ndarray
    multiloop_alpha: np.ndarray
    multiloop_gain_margin_db: np.ndarray
    multiloop_phase_margin_deg: np.ndarray
    disagreement_db: np.ndarray
    worst: int

    _ARRAYS = ("other_gain", "stable", "gain_margin", "gain_margin_frequency",
               "lower_gain_margin", "phase_margin_deg", "phase_margin_frequency", "delay_margin_s",
               "disk_alpha", "disk_gain_margin_db", "disk_phase_margin_deg", "multiloop_alpha",
               "multiloop_gain_margin_db", "multiloop_phase_margin_deg", "disagreement_db")

    def __repr__(self) -> str:
        g = self.gain_margin[np.isfinite(self.gain_margin)]
        rng = f"{g.min():.4g}…{g.max():.4g}" if g.size else "none finite"
        return (f"MarginDependence({self.channel!r} vs gain of {self.other!r}: "
                f"{self.other_gain.size} points, gain margin {rng}, worst disagreement "
                f"{self.worst_disagreement_db:.3g} dB)")

    @property
    def worst_disagreement_db(self) -> float:
        """The largest ``disagreement_db`` (nan when none is finite)."""
        return float(self.disagreement_db[self.worst]) if self.worst >= 0 else math.nan

    def boundary(self) -> np.ndarray:
        """The boundary points ``(k_channel, k_other)`` this sweep implies, shape (n, 2):
        the channel's gain margin on each line ``other = other_gain`` (finite ones)."""
        ok = np.isfinite(self.gain_margin) & self.stable
        return np.column_stack([self.gain_margin[ok], self.other_gain[ok]])

    def rows(self) -> list[dict[str, Any]]:
        """One dict per swept gain (the table of the docs and the report)."""
        return [{k: (bool(getattr(self, k)[i]) if k == "stable"
                     else float(getattr(self, k)[i])) for k in self._ARRAYS}
                for i in range(self.other_gain.size)]

    def to_dict(self) -> dict[str, Any]:
        """Strict-JSON summary (non-finite values, e.g. an infinite margin, as null)."""
        out: dict[str, Any] = {"channel": self.channel, "other": self.other,
                               "worst": self.worst,
                               "worst_disagreement_db": _json17(self.worst_disagreement_db)}
        for k in self._ARRAYS:
            out[k] = _json17(getattr(self, k))
        return out

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """Margins of one loop against the other loop's gain.

        Calls :func:`aeroftc.plots.plot_margin_dependence` on this result
        and returns its ``Figure``.
        The figure has several axes, so it is always a new one: ``ax`` must be None (a
        ``TypeError`` otherwise); ``kw`` go to the function.  matplotlib is imported
        only here: computing never needs it.
        """
        no_axes(self, ax)
        from .plots import plot_margin_dependence

        return plot_margin_dependence(self, **kw)


def _named_channel(loop: Any, c: object, what: str) -> str:
    names = list(loop.channel_names)
    if isinstance(c, str) and c in names:
        return c
    if isinstance(c, int | np.integer) and not isinstance(c, bool) and 0 <= int(c) < len(names):
        return names[int(c)]
    raise LoopError(f"margin_dependence: {what} is {c!r}; expected one of the channels "
                    f"{names} (a name or an index)")


def margin_dependence(loop: Any, channel: int | str = 0, other: int | str = 1,
                      gains: object = None, *, n: int = 25) -> MarginDependence:
    """Gain and phase margin of loop ``channel`` (the others closed) against the gain of
    loop ``other`` (paper 2's conclusion; eqs. 7, 9–12).

    At each gain ``g`` of ``other`` the loop ``loop.with_gains(g, channels=other)`` is
    analysed as by :func:`aeroftc.stability.loop_margins` (classical margins of ``channel``
    broken alone) and :func:`aeroftc.margins.disk_margins` (the disk margin of
    ``channel`` alone and of all channels at once).

    Parameters
    ----------
    loop : aeroftc.Loop
        At least two channels.
    channel, other : int or str
        Distinct channels (names or indices).
    gains : array_like, optional
        Positive finite gain factors of ``other``; default ``n`` values (linear) from 0.1
        (or just above its lower gain margin) to 0.95 × its own loop-at-a-time gain
        margin, so that the sweep stays on the stable part of the line.
    n : int
        Number of default gains (≥ 2).

    Returns
    -------
    MarginDependence

    Raises
    ------
    LoopError
        Not a loop, fewer than two channels, unknown or equal channels, bad gains.

    Examples
    --------
    >>> import aeroftc
    >>> md = margin_dependence(aeroftc.lateral_example(), "rudder", "aileron", [1.0, 20.0])
    >>> md.gain_margin.round(2).tolist()
    [6.14, 6.79]
    """
    from .loop import Loop
    from .margins import _one_channel_disk
    from .stability import _one_channel_margins

    if not isinstance(loop, Loop):
        raise LoopError(f"margin_dependence needs an aeroftc.Loop, got {type(loop).__name__}")
    if loop.n_channels < 2:
        raise LoopError(f"margin_dependence: the loop has {loop.n_channels} channel; the "
                        "dependence on another loop needs at least two")
    ch = _named_channel(loop, channel, "channel")
    ot = _named_channel(loop, other, "other")
    if ch == ot:
        raise LoopError(f"margin_dependence: channel and other are both {ch!r}; give two "
                        "different channels")
    if gains is None:
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise LoopError(f"margin_dependence: n is {n!r}; expected an integer ≥ 2")
        cm = _one_channel_margins(loop, list(loop.channel_names).index(ot))
        top = 0.95 * cm.gain_margin if math.isfinite(cm.gain_margin) else 10.0
        g = np.linspace(max(0.1, 1.05 * cm.lower_gain_margin), top, int(n))
    else:
        g = real_array(gains, "gains", error=LoopError, prefix="margin_dependence: ").reshape(-1)
        if g.size == 0 or not np.all(np.isfinite(g)) or np.any(g <= 0):
            raise LoopError(f"margin_dependence: gains must be positive finite numbers, got "
                            f"{g.tolist()}")
    cols: dict[str, list[float]] = {k: [] for k in MarginDependence._ARRAYS[1:-1]}
    ich = list(loop.channel_names).index(ch)
    for gv in g:
        lp = loop.with_gains(float(gv), channels=ot)
        # what loop_margins(lp)[ch], .stable and disk_margins(lp) give, computed for `ch` only
        c = _one_channel_margins(lp, ich)
        d1, ml = _one_channel_disk(lp, ich)
        vals = {"stable": c.stable, "gain_margin": c.gain_margin,
                "gain_margin_frequency": c.gain_margin_frequency,
                "lower_gain_margin": c.lower_gain_margin, "phase_margin_deg": c.phase_margin_deg,
                "phase_margin_frequency": c.phase_margin_frequency,
                "delay_margin_s": c.delay_margin_s, "disk_alpha": d1.alpha,
                "disk_gain_margin_db": d1.gain_margin_db,
                "disk_phase_margin_deg": d1.phase_margin_deg, "multiloop_alpha": ml.alpha,
                "multiloop_gain_margin_db": ml.gain_margin_db,
                "multiloop_phase_margin_deg": ml.phase_margin_deg}
        for k, v in vals.items():
            cols[k].append(v)
    stable = np.array(cols.pop("stable"), dtype=bool)
    arr = {k: np.array(v, dtype=float) for k, v in cols.items()}
    with np.errstate(divide="ignore", invalid="ignore"):
        dis = 20.0 * np.log10(arr["gain_margin"]) - arr["multiloop_gain_margin_db"]
    dis = np.where(stable & np.isfinite(dis), dis, np.nan)
    worst = int(np.nanargmax(dis)) if np.isfinite(dis).any() else -1
    return MarginDependence(channel=ch, other=ot, other_gain=_ro17(g), stable=_ro17(stable, bool),
                            **{k: _ro17(v) for k, v in arr.items()},
                            disagreement_db=_ro17(dis), worst=worst)


@result
@dataclass(frozen=True, eq=False)
class StateCutReading:
    """The loop cut at the plant outputs (paper 2's ``W^y = W D``, p × p) read naively.

    ``P K`` has rank ≤ m, so ``p − m`` of its eigenvalues are identically zero at every
    frequency and every channel gain (paper 2, section 1.3).  Computed in floating point
    they are round-off, of size ``~1e-16 ‖P K‖`` and of random phase.  A naive reading
    takes every eigenvalue locus of ``W^y`` for a loop and its −180° crossings for gain
    margins (as the characteristic-loci method does for ``W^u``): the zero loci then
    "cross" at arbitrary frequencies with "gain margins" ``1/|λ|`` of order 10¹³–10¹⁶ —
    paper 2's "imaginary" boundary.  It is not one: ``1 + k λ = 1`` for every gain when
    ``λ = 0``, and ``det(I + k P K) = det(I + k K P)`` exactly (Sylvester), so the
    boundary is carried entirely by the ``m`` non-zero loci, which are those of ``W^u``.

    Attributes
    ----------
    extra_zeros : int
        ``p − m`` (0 when p ≤ m).
    omega : ndarray
        Frequency grid (rad/s) of the output cut.
    rank_ratio : ndarray
        ``σ_{m+1}(P K)/σ_1(P K)`` at each frequency: the numerical evidence of rank ≤ m.
    extra_max : float
        Largest ``|λ|/‖P K‖`` of the extra eigenvalues over the grid.
    naive_frequencies, naive_gains : ndarray
        Where an extra (round-off) eigenvalue crosses the negative real axis between
        two grid points, and the gain factor ``1/|λ|`` a naive reading would put there.
    true_gain : float
        The common gain factor at which a non-zero locus reaches −1 (the
        characteristic-loci deciding gain), for comparison.
    det_error : float
        ``max |det(I + k P K) − det(I + k K P)| / max(1, |det|)`` over the grid and
        ``k ∈ {0.5, 1, 2, 5}``: the zero loci contribute a factor 1.
    """

    extra_zeros: int
    omega: np.ndarray
    rank_ratio: np.ndarray
    extra_max: float
    naive_frequencies: np.ndarray
    naive_gains: np.ndarray
    true_gain: float
    det_error: float

    def __repr__(self) -> str:
        lo = f"{self.naive_gains.min():.2g}" if self.naive_gains.size else "none"
        return (f"StateCutReading({self.extra_zeros} zero loci, |λ|/‖PK‖ ≤ "
                f"{self.extra_max:.1e}, {self.naive_gains.size} naive crossings (smallest "
                f"'gain margin' {lo}), true common gain {self.true_gain:.4g})")

    def to_dict(self) -> dict[str, Any]:
        """Strict-JSON summary (an infinite ``true_gain`` as null)."""
        return {"extra_zeros": self.extra_zeros, "extra_max": _json17(self.extra_max),
                "max_rank_ratio": _json17(float(np.max(self.rank_ratio)))
                if self.rank_ratio.size else 0.0,
                "naive_frequencies": _json17(self.naive_frequencies),
                "naive_gains": _json17(self.naive_gains), "true_gain": _json17(self.true_gain),
                "det_error": _json17(self.det_error)}


def state_cut_reading(loop: Any) -> StateCutReading:
    """What the ``p − m`` zero eigenvalues of ``W^y = W D`` would draw as a boundary if
    read naively, and the evidence that they draw none (see :class:`StateCutReading`).

    Examples
    --------
    >>> import aeroftc
    >>> r = state_cut_reading(aeroftc.lateral_example())
    >>> r.extra_zeros, r.extra_max < 1e-12, r.det_error < 1e-10
    (2, True, True)
    """
    from .loop import Loop
    from .stability import characteristic_loci, output_cut

    if not isinstance(loop, Loop):
        raise LoopError(f"state_cut_reading needs an aeroftc.Loop, got {type(loop).__name__}")
    m, p = loop.n_channels, loop.n_outputs
    oc = output_cut(loop)
    w = np.asarray(oc.omega, dtype=float)
    Lo = np.moveaxis(loop.output_frequency_response_array(w), 2, 0)  # (N, p, p)
    Li = np.moveaxis(loop.frequency_response_array(w), 2, 0)         # (N, m, m)
    with np.errstate(all="ignore"):
        sv = np.linalg.svd(Lo, compute_uv=False)
    extra = max(p - m, 0)
    rank_ratio = sv[:, m] / np.maximum(sv[:, 0], 1e-300) if extra else np.zeros(w.size)
    naive_w: list[float] = []
    naive_g: list[float] = []
    if extra:
        ev = np.asarray(oc.eigenvalues)[m:]                     # (p − m, N) round-off
        for row in ev:
            ok = np.isfinite(row[:-1]) & np.isfinite(row[1:])
            neg = (row.real[:-1] < 0) & (row.real[1:] < 0)
            cross = np.nonzero(ok & neg & (np.sign(row.imag[:-1]) * np.sign(row.imag[1:]) < 0))[0]
            for k in cross:
                lam = 0.5 * (abs(row[k]) + abs(row[k + 1]))
                if lam > 0:
                    naive_w.append(float(0.5 * (w[k] + w[k + 1])))
                    naive_g.append(float(1.0 / lam))
        with np.errstate(all="ignore"):
            norm = np.maximum(sv[:, 0], 1e-300)
            extra_max = float(np.nanmax(np.abs(ev) / norm[None, :]))
    else:
        extra_max = 0.0
    err: float = 0.0
    with np.errstate(all="ignore"):
        for gain in (0.5, 1.0, 2.0, 5.0):
            do = np.linalg.det(np.eye(p) + gain * Lo)
            di = np.linalg.det(np.eye(m) + gain * Li)
            ok = np.isfinite(do) & np.isfinite(di)
            if ok.any():
                err = max(err, float(np.max(np.abs(do[ok] - di[ok])
                                            / np.maximum(1.0, np.abs(di[ok])))))
    order = np.argsort(naive_w)
    return StateCutReading(extra_zeros=extra, omega=_ro17(w), rank_ratio=_ro17(rank_ratio),
                           extra_max=extra_max,
                           naive_frequencies=_ro17(np.asarray(naive_w)[order]),
                           naive_gains=_ro17(np.asarray(naive_g)[order]),
                           true_gain=float(characteristic_loci(loop).deciding_gain),
                           det_error=err)
