"""Disk margins: loop-at-a-time and multiloop (simultaneous), with certified μ bounds.

Definitions exactly as Seiler, Packard & Gahinet, "An Introduction to Disk
Margins", IEEE Control Systems Magazine 40(5):78–95, 2020 (SPG below), which
MATLAB's ``diskmargin`` and python-control 0.10.2's ``disk_margins`` follow.

Each perturbed channel is multiplied by a gain ``f`` from the disk

    D(α, σ) = { (1 + (1−σ)/2 δ) / (1 − (1+σ)/2 δ) : |δ| < α }     (SPG eq. 7)

with skew ``σ`` (σ = 0 balanced, σ = 1 gain increase only ``S``, σ = −1
``T``).  Writing ``f = 1 + w/z`` with ``w = δ z`` (``a = (1−σ)/2, b = (1+σ)/2``)
pulls the perturbations out as ``w = Δ z``, ``Δ = diag(δ_i)``, and leaves
``z = M w`` with

* input cut (perturbation at the plant inputs): ``M = S_i − a I``,
  ``S_i = (I + L)⁻¹``, ``L = K P`` — SPG's ``S + (σ−1)/2 I``;
* output cut: ``M = S_o − a I``, ``S_o = (I + P K)⁻¹``;
* both at once: ``M = [[S_i − aI, −S_i K], [P S_i, S_o − aI]]``.

If the nominal closed loop is stable, it stays stable for every ``Δ`` with
``‖Δ‖ < α`` iff ``α ≤ 1 / sup_ω μ_Δ(M(jω))`` (SPG: the multiloop disk margin;
``μ`` over diagonal complex ``Δ``).  One channel at a time, ``μ`` is ``|M_ii|``
and the loop-at-a-time margin is exact.

μ is computed without slycot:

* **upper bound** ``μ ≤ min_D σ̄(D M D⁻¹)`` over positive diagonal ``D``:
  Osborne balancing at every frequency, then a descent of ``σ̄`` over
  ``log D`` (convex; gradient ``σ̄ (|u_i|² − |v_i|²)``), vectorised over
  frequency, and pushed further at the frequencies that can hold the peak;
* **lower bound** ``μ ≥ ρ(M Q)`` for every unitary diagonal ``Q``
  (equality at the maximum), started from the scaled singular vectors
  (``q_i = v_i/u_i``) and improved locally.  It comes with a destabilising
  perturbation ``Δ = Q/λ`` (``det(I − M Δ) = 0``, ``‖Δ‖ = 1/ρ``).

The guaranteed margin reported is ``α = 1/μ_upper``; a destabilising
perturbation of size ``α_upper = 1/μ_lower`` exists.  For up to three channels
the D-scaling bound equals μ (complex scalar blocks), so the two agree to the
optimiser's tolerance; :attr:`DiskMargin.gap` reports the difference.

The worst perturbation can be checked by closed-loop poles:
:func:`worst_case_loop` builds the loop with each channel multiplied by a real
first-order all-pass system whose gain at ``ω₀`` is ``f_i``; that loop has
closed-loop poles at ``±jω₀``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, overload

import numpy as np
import scipy.optimize

from ._results import result
from ._validation import describe, real_array, real_number
from .errors import LoopError, type_error
from .loop import Loop
from .lti import StateSpaceData, block_diagonal, frequency_response_array, series, static_gain

if TYPE_CHECKING:  # annotations of .plot only: matplotlib is imported on use
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "DiskMargin",
    "DiskMargins",
    "disk_margins",
    "disk_gain_range",
    "disk_phase_margin",
    "mu_bounds",
    "worst_case_loop",
]


# ---------------------------------------------------------------------------
# the disk: gain and phase margins from alpha and skew (SPG eqs. 9-11)
# ---------------------------------------------------------------------------
def _intercepts(alpha: float, skew: float) -> tuple[float, float]:
    """Real-axis intercepts of the boundary of D(α, σ): f(−α), f(+α) (raw, may be < 0)."""
    a, b = 0.5 * (1 - skew), 0.5 * (1 + skew)
    g1 = (1 - a * alpha) / (1 + b * alpha)
    den = 1 - b * alpha
    g2 = math.inf if den == 0 else (1 + a * alpha) / den
    return g1, g2


def disk_gain_range(alpha: float, skew: float = 0.0) -> tuple[float, float]:
    """Guaranteed gain range ``[γ_min, γ_max]`` of the disk ``D(α, σ)`` (SPG eq. 9).

    ``γ_min = (1 − α(1−σ)/2) / (1 + α(1+σ)/2)``, ``γ_max = (1 + α(1−σ)/2) /
    (1 − α(1+σ)/2)``; when ``α(1+σ)/2 ≥ 1`` the disk is a half-plane or the
    exterior of a circle and ``γ_max = inf``; a negative ``γ_min`` means every
    gain down to 0 is tolerated and is reported as 0.

    Examples
    --------
    >>> [round(g, 4) for g in disk_gain_range(0.5)]
    [0.6, 1.6667]
    """
    if not alpha >= 0:
        raise LoopError(f"alpha is {alpha!r}; expected a number >= 0")
    if math.isinf(alpha):
        return 0.0, math.inf
    g1, g2 = _intercepts(alpha, skew)
    if 0.5 * (1 + skew) * alpha >= 1 - 1e-9:    # half-plane (within round-off) or beyond
        g2 = math.inf
    if 0.5 * (1 - skew) * alpha >= 1 - 1e-9:    # the disk reaches gain 0 (within round-off)
        g1 = 0.0
    return max(g1, 0.0), g2


def disk_phase_margin(alpha: float, skew: float = 0.0) -> float:
    """Guaranteed phase variation ``±φ`` (deg) of the disk ``D(α, σ)`` (SPG eq. 10).

    ``cos φ = (1 + γ₁ γ₂) / (γ₁ + γ₂)`` with the raw real-axis intercepts
    ``γ₁ = f(−α)``, ``γ₂ = f(α)`` of the disk boundary (``cos φ = γ₁`` when
    ``γ₂ = inf``); for ``σ = 0`` this is ``φ = 2 arctan(α/2)``.  When the
    boundary does not cross the unit circle the whole circle is inside the
    disk and 180 is returned (python-control returns inf there).

    Examples
    --------
    >>> round(disk_phase_margin(0.5), 4), round(float(np.degrees(2 * np.arctan(0.25))), 4)
    (28.0725, 28.0725)
    """
    if not alpha >= 0:
        raise LoopError(f"alpha is {alpha!r}; expected a number >= 0")
    if alpha == 0:
        return 0.0
    if math.isinf(alpha):
        return 180.0
    g1, g2 = _intercepts(alpha, skew)
    c = g1 if math.isinf(g2) else (1 + g1 * g2) / (g1 + g2)
    if abs(c) > 1:
        return 180.0
    return math.degrees(math.acos(c))


def _gain_margin_db(gmin: float, gmax: float) -> float:
    """python-control's DGM: ``20 log10 min(1/γ_min, γ_max)`` (inf for an unbounded range)."""
    lo = math.inf if gmin <= 0 else 1.0 / gmin
    v = min(lo, gmax)
    return math.inf if math.isinf(v) else 20.0 * math.log10(v)


# ---------------------------------------------------------------------------
# structured singular value of diagonal complex perturbations
# ---------------------------------------------------------------------------
_DLIM = 1e8


def _osborne(M: np.ndarray, iters: int = 60) -> np.ndarray:
    """Osborne balancing of ``|M|`` (off-diagonal), vectorised: d (N, k) with d[:, 0] = 1."""
    N, k = M.shape[0], M.shape[1]
    A2 = np.abs(M) ** 2
    A2[:, np.arange(k), np.arange(k)] = 0.0
    d = np.ones((N, k))
    for _ in range(iters):
        # row i of D M D^-1 scales by d_i, column i by 1/d_i
        with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
            R = d[:, :, None] ** 2 * A2 / d[:, None, :] ** 2
            r = R.sum(axis=2)
            c = R.sum(axis=1)
            ok = (r > 0) & (c > 0) & np.isfinite(r) & np.isfinite(c)
            step = np.where(ok, (c / np.where(ok, r, 1.0)) ** 0.25, 1.0)
        step = np.where(np.isfinite(step), step, 1.0)
        d = np.clip(d * step, 1.0 / _DLIM, _DLIM)
        d = d / d[:, :1]
        if np.all(np.abs(step - 1) < 1e-6):
            break
    return d


def _optimal_2x2(Mn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``min_D σ̄(D M D⁻¹)`` of 2 × 2 matrices in closed form, and the optimal ``D``
    (``d[:, 0] = 1``), at every frequency: what :func:`_descend_steps` converges to.

    With ``D = diag(1, e^x)``, ``N = [[a, b e^{-x}], [c e^x, e]]``:
    ``σ̄(N)² = (F + √(F² − 4 |det N|²)) / 2`` with ``F = ‖N‖_F²``; ``det N = ae − bc``
    does not depend on ``x`` and ``σ̄²`` increases with ``F``, so the minimum is where
    ``F = |a|² + |e|² + |b|² e^{−2x} + |c|² e^{2x}`` is least: ``x = ½ ln(|b|/|c|)``,
    clipped to ``±ln`` :data:`_DLIM` as the descent's steps are (a decoupled direction,
    ``b`` or ``c`` = 0, pushes it there).  σ̄ is then one SVD per frequency.
    """
    lim = math.log(_DLIM)
    with np.errstate(divide="ignore", invalid="ignore"):
        x1 = 0.5 * (np.log(np.abs(Mn[:, 0, 1])) - np.log(np.abs(Mn[:, 1, 0])))
    x1 = np.clip(np.where(np.isnan(x1), 0.0, x1), -lim, lim)    # b = c = 0: any D
    d = np.ones((Mn.shape[0], 2))
    d[:, 1] = np.exp(x1)
    N = (d[:, :, None] * Mn) / d[:, None, :]
    return np.linalg.svd(N, compute_uv=False)[:, 0], d


def _descend(Mn: np.ndarray, d0: np.ndarray, iters: int = 100,
             tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """``min_D σ̄(D M D⁻¹)`` at every frequency (the μ upper bound) and its ``D``: in closed
    form for 2 × 2 (:func:`_optimal_2x2`; ``d0``, ``iters``, ``tol`` unused), else by
    :func:`_descend_steps` from ``d0``."""
    if Mn.shape[1] == 2:
        return _optimal_2x2(Mn)
    return _descend_steps(Mn, d0, iters, tol)


@overload
def _descend_steps(Mn: np.ndarray, d0: np.ndarray, iters: int = 100, tol: float = 1e-9,
                   snapshot: None = None) -> tuple[np.ndarray, np.ndarray]: ...


@overload
def _descend_steps(Mn: np.ndarray, d0: np.ndarray, iters: int = 100, tol: float = 1e-9, *,
                   snapshot: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


def _descend_steps(Mn: np.ndarray, d0: np.ndarray, iters: int = 100, tol: float = 1e-9,
                   snapshot: int | None = None) -> tuple[np.ndarray, ...]:
    """Vectorised descent of σ̄(D M D⁻¹) over log D at every frequency (from ``d0``).

    Gradient ``∂σ̄/∂x_i = σ̄ (|u_i|² − |v_i|²)`` (u, v the top singular vectors;
    Sezginer & Overton 1990: ``log σ̄`` is convex in ``x = log d``); a step per
    frequency that grows on success and halves on failure, iterating only the
    frequencies still moving.  Every iterate is a valid upper bound, so stopping
    early costs only tightness.  With ``snapshot = j < iters`` the bounds after ``j``
    steps are returned too (third): exactly those of ``_descend_steps(Mn, d0, j, tol)[0]``.
    """
    x = np.log(d0).copy()
    lim = math.log(_DLIM)

    def evaluate(x: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = np.exp(x)
        N = (d[:, :, None] * M) / d[:, None, :]
        U, s, Vh = np.linalg.svd(N)
        g = np.abs(U[:, :, 0]) ** 2 - np.abs(Vh[:, 0, :]) ** 2
        return s[:, 0], g

    f, g = evaluate(x, Mn)
    eta = np.full(x.shape[0], 0.5)
    active = np.ones(x.shape[0], dtype=bool)
    f_snap = None
    for it in range(iters):
        if it == snapshot:
            f_snap = f.copy()
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        xn = np.clip(x[idx] - eta[idx, None] * g[idx], -lim, lim)
        xn = xn - xn[:, :1]
        fn, gn = evaluate(xn, Mn[idx])
        ok = fn < f[idx]
        gain = np.where(ok, f[idx] - fn, 0.0)
        x[idx] = np.where(ok[:, None], xn, x[idx])
        f[idx] = np.where(ok, fn, f[idx])
        g[idx] = np.where(ok[:, None], gn, g[idx])
        eta[idx] = np.where(ok, eta[idx] * 1.5, eta[idx] * 0.3)
        active[idx] = (eta[idx] > 1e-6) & ~(ok & (gain <= tol * f[idx]))
    if snapshot is None:
        return f, np.exp(x)
    return f, np.exp(x), f.copy() if f_snap is None else f_snap


def _sigma_max(X: np.ndarray) -> np.ndarray:
    return np.linalg.svd(X, compute_uv=False)[..., 0]


def _scaled_upper(Mw: np.ndarray, x0: np.ndarray) -> tuple[float, np.ndarray]:
    """min over D of σ̄(D M D⁻¹) at one frequency (d[0] = 1): for 2 × 2 ``M`` in closed
    form (:func:`_descend` → :func:`_optimal_2x2`), else a descent; then L-BFGS polish."""
    f0, d0 = _descend(Mw[None], np.asarray(x0, dtype=float)[None], iters=300, tol=1e-12)
    best_val, best_d = float(f0[0]), d0[0]
    k = Mw.shape[0]

    def f(y: np.ndarray) -> tuple[float, np.ndarray]:
        d = np.exp(np.concatenate([[0.0], y]))
        U, s, Vh = np.linalg.svd((d[:, None] * Mw) / d[None, :])
        g = s[0] * (np.abs(U[:, 0]) ** 2 - np.abs(Vh[0]) ** 2)
        return float(s[0]), g[1:]

    lim = math.log(_DLIM)
    res = scipy.optimize.minimize(f, np.log(best_d[1:]), jac=True, method="L-BFGS-B",
                                  bounds=[(-lim, lim)] * (k - 1),
                                  options={"maxiter": 100, "ftol": 1e-15, "gtol": 1e-12})
    if res.fun < best_val:
        best_val, best_d = float(res.fun), np.exp(np.concatenate([[0.0], res.x]))
    return best_val, best_d


def _lower_vec(Mn: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised lower bound ρ(M Q), ``q_i = phase(v_i/u_i)`` from the scaled top
    singular vectors (exact at an optimal D with a simple σ̄); Δ = Q/λ per frequency."""
    N = (d[:, :, None] * Mn) / d[:, None, :]
    U, s, Vh = np.linalg.svd(N)
    q = np.exp(1j * (np.angle(Vh[:, 0, :].conj()) - np.angle(U[:, :, 0])))
    lam = np.linalg.eigvals(Mn * q[:, None, :])
    i = np.argmax(np.abs(lam), axis=1)
    lmax = lam[np.arange(lam.shape[0]), i]
    r = np.abs(lmax)
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where(r[:, None] > 0, q / np.where(r > 0, lmax, 1.0)[:, None], np.inf)
    return r, delta


def _lower(Mw: np.ndarray, d: np.ndarray) -> tuple[float, np.ndarray]:
    """A lower bound ρ(M Q) and the destabilising Δ = Q/λ (det(I − M Δ) = 0)."""
    k = Mw.shape[0]
    N = (d[:, None] * Mw) / d[None, :]
    U, s, Vh = np.linalg.svd(N)
    u, v = U[:, 0], Vh[0].conj()
    theta0 = np.angle(v) - np.angle(u)                      # q_i = v_i / u_i (phase)

    def rho(th: np.ndarray) -> tuple[float, complex, np.ndarray]:
        q = np.exp(1j * th)
        lam = np.linalg.eigvals(Mw * q[None, :])
        i = int(np.argmax(np.abs(lam)))
        return float(abs(lam[i])), complex(lam[i]), q

    starts = [theta0, np.zeros(k), np.full(k, math.pi) * (np.arange(k) % 2)]
    best = max((rho(t) + (t,) for t in starts), key=lambda z: z[0])
    if k > 1:
        res = scipy.optimize.minimize(lambda t: -rho(np.concatenate([[0.0], t]))[0],
                                      best[3][1:] - best[3][0], method="Nelder-Mead",
                                      options={"xatol": 1e-9, "fatol": 1e-13,
                                               "maxiter": 200 * k})
        cand = rho(np.concatenate([[0.0], res.x]))
        if cand[0] > best[0]:
            best = cand + (np.concatenate([[0.0], res.x]),)
    r, lam, q, _ = best
    if r == 0:
        return 0.0, np.full(k, np.inf + 0j)
    with np.errstate(over="ignore", invalid="ignore"):
        pert = q / lam
    if not np.all(np.isfinite(pert)):  # |λ| subnormal: the size 1/|λ| is not a float
        pert = np.full(k, np.inf + 0j)
    return r, pert


def _check_square_stack(M: object) -> np.ndarray:
    if isinstance(M, np.ndarray) and M.dtype.kind not in "iufc":
        raise type_error(LoopError)(f"M holds values of dtype {M.dtype}; expected a (k, k) or "
                                    "(k, k, N) array of real or complex numbers")
    if M is None or isinstance(M, bool | str | bytes | dict | set):
        raise type_error(LoopError)(f"M is {describe(M)}; expected a (k, k) or (k, k, N) array "
                                    "of real or complex numbers")
    try:
        A = np.asarray(M, dtype=complex)
    except (TypeError, ValueError, OverflowError) as exc:
        raise type_error(LoopError)(f"M is {describe(M)}, not an array of numbers "
                                    f"({str(exc).split('.')[0]}); expected a (k, k) or "
                                    "(k, k, N) array of real or complex numbers") from None
    if A.ndim == 2:
        A = A[:, :, None]
    if A.ndim != 3 or A.shape[0] != A.shape[1]:
        raise LoopError(f"M must have shape (k, k) or (k, k, N); got {A.shape}")
    if A.size == 0:
        raise LoopError(f"M has shape {A.shape}, no entries; expected k >= 1 and N >= 1")
    if not np.isfinite(A).all():
        raise LoopError("M has non-finite entries (a pole on the frequency grid?); "
                        "move the grid off the pole")
    return A


@result
@dataclass(frozen=True)
class MuBounds:
    """Bounds of the structured singular value over diagonal complex ``Δ``.

    Attributes
    ----------
    upper, lower : ndarray, shape (N,)
        ``lower ≤ μ(M) ≤ upper`` at each frequency.
    scaling : ndarray, shape (N, k)
        The diagonal ``D`` of the upper bound (``σ̄(D M D⁻¹) = upper``).
    perturbation : ndarray, complex, shape (N, k)
        ``Δ = diag(δ)`` with ``max|δ_i| = 1/lower`` and ``det(I − M Δ) = 0``.
    """

    upper: np.ndarray
    lower: np.ndarray
    scaling: np.ndarray
    perturbation: np.ndarray


def mu_bounds(M: object) -> MuBounds:
    """Upper and lower bounds of μ of ``M`` (k, k) or (k, k, N) for ``Δ = diag(δ_i)``, δ_i ∈ ℂ.

    Upper: ``min_D σ̄(D M D⁻¹)`` (Osborne start, then descent on log D).  Lower:
    ``max_Q ρ(M Q)`` locally (a destabilising ``Δ`` comes with it).  For
    ``k ≤ 3`` the upper bound is μ itself (Packard & Doyle 1993, "The complex
    structured singular value", Automatica 29(1), complex scalar blocks).

    Examples
    --------
    >>> M = np.array([[0.0, 10.0], [0.1, 0.0]])   # σ̄ = 10 but μ = sqrt(10·0.1) = 1
    >>> b = mu_bounds(M)
    >>> round(float(b.upper[0]), 8), round(float(b.lower[0]), 8)
    (1.0, 1.0)
    """
    A = _check_square_stack(M)
    k, N = A.shape[0], A.shape[2]
    Mn = np.moveaxis(A, 2, 0)
    if k == 1:
        mag = np.abs(Mn[:, 0, 0])
        with np.errstate(divide="ignore"):
            pert = np.where(mag > 0, 1.0 / np.where(mag > 0, Mn[:, 0, 0], 1.0), np.inf)
        return MuBounds(mag, mag.copy(), np.ones((N, 1)), pert[:, None])
    d = _osborne(Mn)
    up = np.empty(N)
    lo = np.empty(N)
    pert = np.empty((N, k), dtype=complex)
    for i in range(N):
        up[i], d[i] = _scaled_upper(Mn[i], d[i])
        lo[i], pert[i] = _lower(Mn[i], d[i])
    # guard round-off: a lower bound never exceeds the upper (the eigenvalues behind it are
    # ~sqrt(eps) off for a nearly defective M·Q); the perturbation keeps |Δ| = 1/lower
    over = (lo > up) & (up > 0)
    if over.any():
        with np.errstate(over="ignore", invalid="ignore"):
            pert[over] *= (lo[over] / up[over])[:, None]
        lo = np.where(over, up, lo)
    lo = np.minimum(lo, up)
    return MuBounds(up, lo, d, pert)


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
@result
@dataclass(frozen=True)
class DiskMargin:
    """A disk margin: one channel at a time, or several channels simultaneously.

    Attributes
    ----------
    channels : tuple of str
        The perturbed channels (one name: loop-at-a-time; all: multiloop).
    alpha : float
        Guaranteed disk margin ``α = 1/μ_upper``: stability holds for every
        simultaneous ``f_i ∈ D(α', σ)``, ``α' < α``.
    alpha_upper : float
        ``1/μ_lower``: a destabilising perturbation of this size exists
        (``= alpha`` loop-at-a-time, where μ is exact).
    gain_range : (float, float)
        Guaranteed gain range ``[γ_min, γ_max]`` from ``alpha`` (SPG eq. 9).
    gain_margin_db : float
        ``20 log10 min(1/γ_min, γ_max)`` (python-control's ``DGM``).
    phase_margin_deg : float
        Guaranteed phase variation ``±φ`` (SPG eq. 10).
    frequency : float
        ω (rad/s) where the margin is attained.
    skew : float
    perturbation : ndarray, complex, shape (len(channels),)
        The worst ``δ`` (``max|δ_i| = alpha_upper``; ``det(I − M Δ) = 0`` at ``frequency``).
    gains : ndarray, complex
        The destabilising channel gains ``f_i = f(δ_i)`` at ``frequency``.
    at : str
        ``"input"``, ``"output"`` or ``"both"`` (where the channels are).
    """

    channels: tuple[str, ...]
    alpha: float
    alpha_upper: float
    gain_range: tuple[float, float]
    gain_margin_db: float
    phase_margin_deg: float
    frequency: float
    skew: float
    perturbation: np.ndarray
    gains: np.ndarray
    at: str = "input"

    @property
    def gap(self) -> float:
        """``alpha_upper − alpha`` ≥ 0: how far the two μ bounds are apart."""
        return self.alpha_upper - self.alpha

    @property
    def gain_range_db(self) -> tuple[float, float]:
        """The gain range in dB."""
        lo, hi = self.gain_range
        return (-math.inf if lo <= 0 else 20 * math.log10(lo),
                math.inf if math.isinf(hi) else 20 * math.log10(hi))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (complex numbers as [re, im], non-finite as None)."""
        def fin(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "channels": list(self.channels), "alpha": fin(self.alpha),
            "alpha_upper": fin(self.alpha_upper),
            "gain_range": [fin(self.gain_range[0]), fin(self.gain_range[1])],
            "gain_margin_db": fin(self.gain_margin_db),
            "phase_margin_deg": fin(self.phase_margin_deg),
            "frequency": fin(self.frequency), "skew": self.skew,
            "perturbation": [[fin(z.real), fin(z.imag)] for z in self.perturbation],
            "gains": [[fin(z.real), fin(z.imag)] for z in self.gains], "at": self.at,
        }


@result
@dataclass(frozen=True)
class DiskMargins:
    """Result of :func:`disk_margins`.

    Attributes
    ----------
    at : str
        ``"input"``, ``"output"`` or ``"both"``.
    skew : float
    stable : bool
        Nominal closed-loop stability (:func:`aeroftc.stability.classify` by
        poles: a pole within ``1e-9·max(1, max|p|)`` of the boundary is marginal,
        not stable); when False every margin is 0 (SPG: margins are defined for a
        stable nominal loop).
    loop_at_a_time : tuple of DiskMargin
        One per channel of the cut (``"both"``: the inputs, then the outputs).
    multiloop : DiskMargin
        All channels of the cut simultaneously (``"both"``: inputs and outputs).
    omega : ndarray
        The frequency grid (rad/s).
    loop_alpha : ndarray, shape (k, N)
        Loop-at-a-time margin per channel and frequency, ``1/|M_ii(jω)|``.
    multiloop_alpha : ndarray, shape (N,)
        ``1/μ_upper`` per frequency with the D-scaling of a vectorised descent
        (a guaranteed, possibly slightly conservative curve; the reported
        minimum is optimised further).
    """

    at: str
    skew: float
    stable: bool
    loop_at_a_time: tuple[DiskMargin, ...]
    multiloop: DiskMargin
    omega: np.ndarray
    loop_alpha: np.ndarray
    multiloop_alpha: np.ndarray
    name: str = field(default="loop")

    def rows(self) -> list[dict[str, Any]]:
        """Table rows: each loop-at-a-time margin, then the multiloop one."""
        out = []
        for kind, dm in [("loop-at-a-time", d) for d in self.loop_at_a_time] + \
                [("multiloop", self.multiloop)]:
            out.append({"kind": kind, "channels": ",".join(dm.channels), "alpha": dm.alpha,
                        "alpha_upper": dm.alpha_upper, "gain_min": dm.gain_range[0],
                        "gain_max": dm.gain_range[1], "gain_margin_db": dm.gain_margin_db,
                        "phase_margin_deg": dm.phase_margin_deg, "frequency": dm.frequency})
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (the ``aeroftc margins --json`` object)."""
        return {"loop": self.name, "at": self.at, "skew": self.skew, "stable": self.stable,
                "loop_at_a_time": [d.to_dict() for d in self.loop_at_a_time],
                "multiloop": self.multiloop.to_dict()}

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """Disk margin against frequency: each loop alone and all at once.

        Calls :func:`aeroftc.plots.plot_disk_margins` on this result and returns its ``Figure``.
        ``ax``: a matplotlib Axes to draw on (default: a new figure); ``kw`` go to the
        function.  matplotlib is imported only here: computing never needs it.
        """
        from .plots import plot_disk_margins

        return plot_disk_margins(self, ax=ax, **kw)


# ---------------------------------------------------------------------------
# the computation
# ---------------------------------------------------------------------------
def _margin(channels: tuple[str, ...], mu_up: float, mu_lo: float, w0: float, skew: float,
            delta: np.ndarray, at: str) -> DiskMargin:
    alpha = math.inf if mu_up == 0 else 1.0 / mu_up
    alpha_u = math.inf if mu_lo == 0 else 1.0 / mu_lo
    gr = disk_gain_range(alpha, skew)
    a, b = 0.5 * (1 - skew), 0.5 * (1 + skew)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (1 + a * delta) / (1 - b * delta)
    return DiskMargin(channels=channels, alpha=alpha, alpha_upper=alpha_u, gain_range=gr,
                      gain_margin_db=_gain_margin_db(*gr),
                      phase_margin_deg=disk_phase_margin(alpha, skew), frequency=float(w0),
                      skew=float(skew), perturbation=np.asarray(delta, dtype=complex),
                      gains=np.asarray(f, dtype=complex), at=at)


def _unstable_margin(channels: tuple[str, ...], skew: float, at: str) -> DiskMargin:
    k = len(channels)
    return DiskMargin(channels=channels, alpha=0.0, alpha_upper=0.0, gain_range=(1.0, 1.0),
                      gain_margin_db=0.0, phase_margin_deg=0.0, frequency=float("nan"),
                      skew=float(skew), perturbation=np.zeros(k, dtype=complex),
                      gains=np.ones(k, dtype=complex), at=at)


class _MBuilder:
    """M(jω) of a loop for a cut (input / output / both) and a skew."""

    def __init__(self, loop: Loop, at: str, skew: float) -> None:
        self.loop, self.at = loop, at
        self.a = 0.5 * (1 - skew)
        P = loop.sampled_plant
        self.P, self.K = P, loop.controller

    def __call__(self, w: np.ndarray) -> np.ndarray:
        loop = self.loop
        m = loop.n_channels
        Pw = np.moveaxis(frequency_response_array(self.P, w), 2, 0)       # (N, p, m)
        Kw = np.moveaxis(frequency_response_array(self.K, w), 2, 0)       # (N, m, p)
        if loop.dt is None:
            fac = loop.gains[None, :] * np.exp(-1j * np.outer(w, loop.delay))
        else:
            fac = np.broadcast_to(loop.gains[None, :], (w.size, m)).astype(complex)
        Kw = Kw * fac[:, :, None]                                    # diag(k e^{-jωτ}) K
        return self._combine(Pw, Kw)

    def at_infinity(self, phases: np.ndarray | None = None) -> np.ndarray:
        """``M(j∞)`` from the feedthroughs (k, k, N): one matrix, or with delays on a single
        channel one per delay phase ``e^{−jθ}`` in ``phases`` (the limit does not exist,
        every phase recurs)."""
        P, K, loop = self.P, self.K, self.loop
        th = np.zeros(1) if phases is None else np.asarray(phases, dtype=float)
        fac = loop.gains[None, :] * np.exp(-1j * th)[:, None] * np.ones((1, loop.n_channels))
        Pw = np.broadcast_to(P.D.astype(complex), (th.size,) + P.D.shape)
        Kw = K.D.astype(complex)[None] * fac[:, :, None]
        return self._combine(Pw, Kw)

    def _combine(self, Pw: np.ndarray, Kw: np.ndarray) -> np.ndarray:
        loop = self.loop
        m, p = loop.n_channels, loop.n_outputs
        a = self.a
        if self.at == "input":
            Si = np.linalg.inv(np.eye(m) + Kw @ Pw)
            out = Si - a * np.eye(m)
        elif self.at == "output":
            So = np.linalg.inv(np.eye(p) + Pw @ Kw)
            out = So - a * np.eye(p)
        else:
            Si = np.linalg.inv(np.eye(m) + Kw @ Pw)
            So = np.linalg.inv(np.eye(p) + Pw @ Kw)
            top = np.concatenate([Si - a * np.eye(m), -Si @ Kw], axis=2)
            bot = np.concatenate([Pw @ Si, So - a * np.eye(p)], axis=2)
            out = np.concatenate([top, bot], axis=1)
        return np.moveaxis(out, 0, 2)                                # (k, k, N)


def _default_grid(loop: Loop, n_per_decade: int = 40) -> np.ndarray:
    poles = loop.open_loop_poles()
    if loop.dt is not None:
        dt = loop.dt
        with np.errstate(divide="ignore"):
            s = np.log(poles[np.abs(poles) > 0].astype(complex)) / dt
        mags = np.abs(s)
        wmax = math.pi / dt
    else:
        mags = np.abs(poles)
        wmax = None
    mags = mags[np.isfinite(mags) & (mags > 1e-9)]
    if loop.dt is None and np.any(loop.delay > 0):
        mags = np.append(mags, 1.0 / loop.delay[loop.delay > 0])
    lo = min(mags.min() if mags.size else 1.0, 1.0) / 1000.0
    hi = (mags.max() if mags.size else 1.0) * 100.0
    if wmax is not None:
        hi = wmax
        lo = min(lo, wmax / 1e4)
    lo, hi = max(lo, 1e-6), max(hi, lo * 10)
    n = int(np.ceil(np.log10(hi / lo) * n_per_decade)) + 1
    w = np.logspace(np.log10(lo), np.log10(hi), n)
    if loop.dt is not None:
        w[-1] = wmax
    w = np.concatenate([[0.0], w])           # DC: the worst case is often there
    # step off open-loop poles on the stability boundary (undamped modes, integrators):
    # there L is infinite and S, although finite, would be computed from a huge L
    p = poles if loop.dt is None else np.log(poles[np.abs(poles) > 0].astype(complex)) / loop.dt
    axis = np.abs(p[np.abs(p.real) <= 1e-9 * np.maximum(1.0, np.abs(p))].imag)
    for wp in axis:
        near = np.abs(w - wp) <= 1e-4 * max(wp, 1e-6)
        w[near] = np.where(w[near] == 0, 1e-4 * lo, wp * (1 + 1e-3)) if wp > 0 else \
            np.where(w[near] == 0, 1e-4 * lo, w[near])
    return np.unique(w)


def _refine(fun: Any, w: np.ndarray, i: int, dt: float | None) -> tuple[float, float]:
    """Maximise the scalar ``fun(ω)`` between the grid neighbours of index ``i``."""
    lo = w[max(i - 1, 0)]
    hi = w[min(i + 1, w.size - 1)]
    best_w, best_v = float(w[i]), float(fun(w[i]))
    if hi <= lo:
        return best_w, best_v
    lo = max(lo, hi * 1e-6)                  # log scale: step off ω = 0
    res = scipy.optimize.minimize_scalar(lambda x: -fun(math.exp(x)),
                                         bounds=(math.log(lo), math.log(hi)), method="bounded",
                                         options={"xatol": 1e-7})
    if -res.fun > best_v:
        best_w, best_v = math.exp(res.x), float(-res.fun)
    return best_w, best_v


def _certify(Mn: np.ndarray, ub: np.ndarray, d: np.ndarray, rounds: int = 6,
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Tighten the upper bound where it could hold the peak; lower bounds everywhere.

    A frequency whose upper bound is below the best lower bound found anywhere
    cannot hold the peak, so only the others get more descent iterations.
    """
    ub, d = ub.copy(), d.copy()
    lb, delta = _lower_vec(Mn, d)
    for _ in range(rounds):
        cand = np.flatnonzero(ub > lb.max() * (1 + 1e-9))
        if cand.size == 0:
            break
        u2, d2 = _descend(Mn[cand], d[cand], iters=150, tol=1e-9)
        better = u2 < ub[cand]
        ub[cand[better]], d[cand[better]] = u2[better], d2[better]
        l2, dl2 = _lower_vec(Mn[cand], d[cand])
        up = l2 > lb[cand]
        lb[cand[up]], delta[cand[up]] = l2[up], dl2[up]
        if ub.max() <= lb.max() * (1 + 1e-8):
            break
    return ub, d, lb, delta


def _multiloop(build: Callable[[np.ndarray], np.ndarray], w: np.ndarray, Mn: np.ndarray,
               ub0: np.ndarray, d0: np.ndarray, do_refine: bool, chans: tuple[str, ...],
               skew: float, at: str) -> DiskMargin:
    """The multiloop margin: sup over ω of the μ bounds, zoomed around the peak."""
    ub, d, lb, delta = _certify(Mn, ub0, d0)
    W, UB, LB, DL, DD = [w], [ub], [lb], [delta], [d]
    if do_refine:
        for _ in range(3):                      # zoom twice around the peak of the bounds
            wa, ua = np.concatenate(W), np.concatenate(UB)
            order = np.argsort(wa)
            wa, ua = wa[order], ua[order]
            i = int(np.argmax(ua))
            lo, hi = wa[max(i - 1, 0)], wa[min(i + 1, wa.size - 1)]
            if hi <= lo:
                break
            wz = np.linspace(lo, hi, 33)[1:-1]
            Mz = np.moveaxis(build(wz), 2, 0)
            if not np.isfinite(Mz).all():
                keep = np.isfinite(Mz).all(axis=(1, 2))
                wz, Mz = wz[keep], Mz[keep]
            j = np.argmin(np.abs(np.concatenate(W)[:, None] - wz[None, :]), axis=0)
            dz0 = np.concatenate(DD)[j]
            uz, dz = _descend(Mz, dz0, iters=100)
            uz, dz, lz, dlz = _certify(Mz, uz, dz)
            W.append(wz)
            UB.append(uz)
            LB.append(lz)
            DL.append(dlz)
            DD.append(dz)
    wa, ua, la = np.concatenate(W), np.concatenate(UB), np.concatenate(LB)
    da, dla = np.concatenate(DD), np.concatenate(DL)
    iu, il = int(np.argmax(ua)), int(np.argmax(la))
    # polish the lower bound at its frequency (local search over the phases of Q)
    Mw = build(np.array([wa[il]]))[:, :, 0]
    lo_val, dpol = _lower(Mw, da[il])
    if lo_val > la[il]:
        la = la.copy()
        la[il], dla[il] = lo_val, dpol
    mu_up = float(ua[iu])
    if mu_up > la[il] * (1 + 1e-12):           # polish the upper bound at its peak
        polished, _ = _scaled_upper(build(np.array([wa[iu]]))[:, :, 0], da[iu])
        # the peak may move to another frequency once this one is tightened
        mu_up = max(min(mu_up, polished), float(np.delete(ua, iu).max(initial=0.0))
                    if ua.size > 1 else polished)
    mu_lo = float(min(la[il], mu_up))
    return _margin(chans, mu_up, mu_lo, float(wa[il]), skew, dla[il], at)


def _decoupled(M: np.ndarray) -> np.ndarray:
    """Channels whose row or column of M is zero off the diagonal at every frequency.

    M is then block triangular after a permutation and ``det(I − M Δ)`` factors:
    ``μ(M) = max(μ(M_rest), |M_jj|)`` exactly, and the channel can be removed
    from the D-scaling problem (where it would push ``d_j`` to 0 or ∞).
    """
    k = M.shape[0]
    A = np.abs(M).max(axis=2)
    scale = max(float(A.max()), 1e-300)
    A[np.arange(k), np.arange(k)] = 0.0
    keep = np.ones(k, dtype=bool)
    changed = True
    while changed:
        changed = False
        for j in np.flatnonzero(keep):
            idx = np.flatnonzero(keep)
            if A[j, idx].max(initial=0.0) <= 1e-13 * scale or \
                    A[idx, j].max(initial=0.0) <= 1e-13 * scale:
                keep[j] = False
                changed = True
    return ~keep


def _multiloop_reduced(build: _MBuilder, w: np.ndarray, M: np.ndarray, do_refine: bool,
                       chans: tuple[str, ...], skew: float, at: str,
                       lat_list: list[DiskMargin],
                       start: tuple[np.ndarray, np.ndarray] | None = None) -> DiskMargin:
    """Multiloop margin after removing decoupled channels (exact reduction).

    ``start``: ``_descend(M, _osborne(M))`` on the whole ``M`` when the caller has it, used
    when no channel is decoupled (then the reduced ``M`` is the whole one).
    """
    k = M.shape[0]
    dec = _decoupled(M)
    rest = np.flatnonzero(~dec)
    cand: list[DiskMargin] = []
    if rest.size >= 2:
        sub = _SubBuilder(build, rest)
        Mn = np.moveaxis(M[np.ix_(rest, rest)], 2, 0)
        if start is not None and rest.size == k:
            ub, d = start
        else:   # (two channels: the closed form needs no start)
            ub, d = _descend(Mn, _osborne(Mn) if rest.size > 2 else np.ones((Mn.shape[0], 2)))
        cand.append(_embed(_multiloop(sub, w, Mn, ub, d, do_refine, chans, skew, at),
                           rest, k, chans))
    elif rest.size == 1:
        cand.append(_embed(lat_list[int(rest[0])], rest, k, chans))
    for j in np.flatnonzero(dec):
        cand.append(_embed(lat_list[int(j)], np.array([j]), k, chans))
    best = min(cand, key=lambda c: c.alpha)
    lo = min(cand, key=lambda c: c.alpha_upper)
    return DiskMargin(channels=chans, alpha=best.alpha, alpha_upper=lo.alpha_upper,
                      gain_range=best.gain_range, gain_margin_db=best.gain_margin_db,
                      phase_margin_deg=best.phase_margin_deg, frequency=lo.frequency,
                      skew=best.skew, perturbation=lo.perturbation, gains=lo.gains, at=at)


class _SubBuilder:
    def __init__(self, build: _MBuilder, idx: np.ndarray) -> None:
        self.build, self.idx = build, idx

    def __call__(self, w: np.ndarray) -> np.ndarray:
        return self.build(w)[np.ix_(self.idx, self.idx)]


def _embed(dm: DiskMargin, idx: np.ndarray, k: int, chans: tuple[str, ...]) -> DiskMargin:
    """A margin of a subset of channels as one of all (unperturbed channels: δ = 0, f = 1)."""
    pert = np.zeros(k, dtype=complex)
    gains = np.ones(k, dtype=complex)
    pert[idx] = dm.perturbation
    gains[idx] = dm.gains
    return DiskMargin(channels=chans, alpha=dm.alpha, alpha_upper=dm.alpha_upper,
                      gain_range=dm.gain_range, gain_margin_db=dm.gain_margin_db,
                      phase_margin_deg=dm.phase_margin_deg, frequency=dm.frequency,
                      skew=dm.skew, perturbation=pert, gains=gains, at=dm.at)


_AT = ("input", "output", "both")


def disk_margins(
    loop: object,
    *,
    skew: float = 0.0,
    at: str = "input",
    omega: Sequence[float] | np.ndarray | None = None,
    refine: bool | None = None,
) -> DiskMargins:
    """Loop-at-a-time and multiloop disk margins of a feedback loop (SPG 2020).

    Parameters
    ----------
    loop : Loop, or a square loop transfer (python-control system, StateSpaceData, array)
        The feedback system ``u = −K y``.  A bare square system ``L`` is taken as
        the loop transfer broken at its inputs (``Loop(L, I)``), like
        python-control's ``disk_margins(L, omega)``.
    skew : float
        σ of the disk ``D(α, σ)``, in [−1, 1]: 0 balanced (SPG's default), 1 gain
        increase (sensitivity ``S``), −1 (``T``).
    at : {"input", "output", "both"}
        Where the perturbations sit: the plant inputs (the channels), the plant
        outputs, or both at once.
    omega : array_like, optional
        Frequency grid (rad/s).  Default: ω = 0 and 40 points per decade from
        ``min(|p|, 1)/1000`` to ``100 max|p|`` over the open-loop poles ``p``
        (and delays' ``1/τ``; up to the Nyquist frequency of a discrete loop),
        refined locally around each minimum.
    refine : bool, optional
        Refine the worst frequency between grid points (default: True with the
        automatic grid, False with a given ``omega`` — then the minimum over the
        grid is reported, as python-control does).

    Returns
    -------
    DiskMargins

    Examples
    --------
    SPG's SISO example, ``L = 25/(s³ + 10 s² + 10 s + 10)``:

    >>> import control
    >>> dm = disk_margins(control.tf(25, [1, 10, 10, 10]))
    >>> m = dm.multiloop
    >>> round(m.alpha, 2), [round(g, 2) for g in m.gain_range], round(m.frequency, 3)
    (0.46, [0.63, 1.59], 1.955)

    (SPG print α = 0.46, γ ∈ [0.63, 1.59] at ω₀ = 1.94 rad/s; the peak of
    ``|S − 1/2|`` is flat and lies at 1.955 rad/s on a fine grid.)
    """
    if not isinstance(at, str):
        raise type_error(LoopError)(f"at is {describe(at)}; expected one of "
                                    f"{', '.join(map(repr, _AT))} (a string)")
    if at not in _AT:
        raise LoopError(f"at is {at!r}; expected one of {', '.join(map(repr, _AT))}")
    skew = real_number(skew, "skew", error=LoopError)
    if not -1.0 <= skew <= 1.0:
        raise LoopError(f"skew is {skew:g}, outside the documented range; expected a number in "
                        "[-1, 1] (0 balanced, 1 gain increase only: S, -1: T)")
    if refine is not None and not isinstance(refine, bool | np.bool_):
        raise type_error(LoopError)(f"refine is {describe(refine)}; expected True, False or "
                                    "None (automatic)")
    if not isinstance(loop, Loop):
        if isinstance(loop, bool | np.bool_) or loop is None:
            raise type_error(LoopError)(f"loop is {describe(loop)}; expected an aeroftc Loop, "
                                        "or a square loop transfer (python-control system, "
                                        "StateSpaceData or array)")
        from .lti import as_state_space

        L = as_state_space(loop, name="loop transfer")
        if L.n_inputs != L.n_outputs:
            raise LoopError(f"the loop transfer has {L.n_outputs} outputs and {L.n_inputs} "
                            "inputs; a loop transfer broken at its inputs must be square")
        loop = Loop(L, static_gain(np.eye(L.n_inputs), dt=L.dt), dt=L.dt,
                    names=[f"u{i}" for i in range(L.n_inputs)])
    from .stability import is_stable

    if omega is None:
        w = _default_grid(loop)
        do_refine = True if refine is None else bool(refine)
    else:
        w = real_array(omega, "omega (frequencies in rad/s)", error=LoopError).reshape(-1)
        if w.size == 0 or not np.isfinite(w).all() or np.any(w < 0):
            raise LoopError("omega must be a non-empty array of finite frequencies >= 0 rad/s")
        do_refine = False if refine is None else bool(refine)
    names_in = tuple(loop.channel_names)
    names_out = tuple(loop.output_names)
    chans = {"input": names_in, "output": names_out,
             "both": tuple(f"in:{c}" for c in names_in) + tuple(f"out:{c}" for c in names_out)}[at]
    k = len(chans)
    stable = is_stable(loop, "poles")      # the shared classification: marginal is not stable
    build = _MBuilder(loop, at, skew)
    w, M = _response_on(build, w)                                     # (k, k, N)
    diag = np.abs(np.diagonal(M, axis1=0, axis2=1)).T                 # (k, N)
    with np.errstate(divide="ignore"):
        loop_alpha = np.where(diag > 0, 1.0 / np.where(diag > 0, diag, 1.0), np.inf)
    if not stable:                         # every margin 0: no bound is computed
        lat = tuple(_unstable_margin((c,), skew, at) for c in chans)
        return DiskMargins(at=at, skew=skew, stable=False, loop_at_a_time=lat,
                           multiloop=_unstable_margin(chans, skew, at), omega=w,
                           loop_alpha=np.zeros_like(loop_alpha),
                           multiloop_alpha=np.zeros(w.size), name=loop.name)
    start = None
    if k == 2:
        # the curve: 40 descent steps from Osborne's D (the multiloop margin takes the
        # optimum in closed form, _optimal_2x2)
        Mn = np.moveaxis(M, 2, 0)
        ub_osb = _descend_steps(Mn, _osborne(Mn), iters=40)[0]
    elif k > 2:
        # the curve is the descent's bound after 40 steps; the multiloop margin continues the
        # same descent to 100 (one run, read at both: what two runs from Osborne's D gave)
        Mn = np.moveaxis(M, 2, 0)
        ub_full, d_full, ub_osb = _descend_steps(Mn, _osborne(Mn), snapshot=40)
        start = (ub_full, d_full)
    else:
        ub_osb = diag[0].copy()
    with np.errstate(divide="ignore"):
        multi_alpha = np.where(ub_osb > 0, 1.0 / np.where(ub_osb > 0, ub_osb, 1.0), np.inf)

    # loop at a time: exact
    lat_list = [_lat_margin(build, w, diag, c, chans, skew, at, do_refine) for c in range(k)]

    # multiloop: optimise the upper bound where the Osborne bound can hold the peak
    if k == 1:
        mm = lat_list[0]
        multi = _margin(chans, 1 / mm.alpha if mm.alpha > 0 else math.inf,
                        1 / mm.alpha if mm.alpha > 0 else math.inf, mm.frequency, skew,
                        mm.perturbation, at)
    else:
        multi = _multiloop_reduced(build, w, M, do_refine, chans, skew, at, lat_list,
                                   start=start)
    if omega is None:
        lat_list, multi = _include_infinity(loop, build, lat_list, multi, chans, skew, at)
    return DiskMargins(at=at, skew=skew, stable=True, loop_at_a_time=tuple(lat_list),
                       multiloop=multi, omega=w, loop_alpha=loop_alpha,
                       multiloop_alpha=multi_alpha, name=loop.name)


def _response_on(build: _MBuilder, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``M`` on the grid ``w`` (k, k, N), stepping off open-loop poles that fall on it."""
    M = build(w)
    bad = ~np.isfinite(M).all(axis=(0, 1))
    if bad.any():
        # an open-loop pole on the grid (e.g. a lightly damped or integrating mode): M itself
        # is finite there (S → 0), so step off the pole by a relative 1e-7
        w = w.copy()
        w[bad] = np.where(w[bad] > 0, w[bad] * (1 + 1e-7), 1e-9)
        M[:, :, bad] = build(w[bad])
    if not np.isfinite(M).all():
        bad = w[~np.isfinite(M).all(axis=(0, 1))]
        raise LoopError(f"the loop's frequency response is not finite at ω = {bad[0]:g} rad/s "
                        "(a pole on the grid); give omega avoiding it")
    return w, M


def _lat_margin(build: _MBuilder, w: np.ndarray, diag: np.ndarray, c: int,
                chans: tuple[str, ...], skew: float, at: str, do_refine: bool) -> DiskMargin:
    """Channel ``c``'s loop-at-a-time disk margin: the peak of ``|M_cc|`` (exact)."""

    def M_at(x: float) -> np.ndarray:
        return build(np.array([x]))[:, :, 0]

    i = int(np.argmax(diag[c]))
    w0 = float(w[i])
    val = float(diag[c, i])
    if do_refine:
        w0, val = _refine(lambda x: float(abs(M_at(x)[c, c])), w, i, build.loop.dt)
    mcc = M_at(w0)[c, c]
    delta = np.array([1.0 / mcc if mcc != 0 else np.inf + 0j])
    return _margin((chans[c],), val, val, w0, skew, delta, at)


def _one_channel_disk(loop: Loop, c: int) -> tuple[DiskMargin, DiskMargin]:
    """``disk_margins(loop)``'s loop-at-a-time margin of channel ``c`` and its multiloop
    margin (defaults: balanced, at the inputs, automatic grid), by the same code, without
    what they do not need: the other channels' margins (each a scalar Brent search, only
    computed when the multiloop margin reads them, for decoupled channels) and the
    per-frequency Osborne bound ``multiloop_alpha``.  A loop of two channels or more."""
    from .stability import is_stable

    skew, at = 0.0, "input"
    w = _default_grid(loop)
    chans = tuple(loop.channel_names)
    k = len(chans)
    if k < 2:
        raise LoopError(f"_one_channel_disk needs at least two channels, got {k}")
    stable = is_stable(loop, "poles")
    build = _MBuilder(loop, at, skew)
    w, M = _response_on(build, w)
    if not stable:
        return _unstable_margin((chans[c],), skew, at), _unstable_margin(chans, skew, at)
    diag = np.abs(np.diagonal(M, axis1=0, axis2=1)).T
    dec = _decoupled(M)
    need = {c} | set(np.flatnonzero(dec).tolist())
    if int((~dec).sum()) == 1:
        need |= set(np.flatnonzero(~dec).tolist())
    # the multiloop margin reads only the channels in `need`; the others stay unset
    lat_list: list[DiskMargin] = [
        _lat_margin(build, w, diag, j, chans, skew, at, True) if j in need
        else _unstable_margin((chans[j],), skew, at) for j in range(k)]
    multi = _multiloop_reduced(build, w, M, True, chans, skew, at, lat_list)
    lat_list, multi = _include_infinity(loop, build, lat_list, multi, chans, skew, at,
                                        only=c)
    return lat_list[c], multi


def _include_infinity(loop: Loop, build: _MBuilder, lat_list: list[DiskMargin],
                      multi: DiskMargin, chans: tuple[str, ...], skew: float,
                      at: str, only: int | None = None) -> tuple[list[DiskMargin], DiskMargin]:
    """Take ω → ∞ into the supremum (continuous loops): ``M(j∞)`` from the feedthroughs.

    A peak approached only as ω → ∞ is otherwise missed by any finite grid (the margin
    would be optimistic).  With a delay on a single channel the phase ``e^{−jωτ}``
    recurs forever, so the supremum over 720 phases (refined by Brent) is taken; with
    delays on several channels the limit is left out (see the documentation).
    """
    if loop.dt is not None:
        return lat_list, multi   # the Nyquist frequency is the grid's last point already
    delayed = np.flatnonzero(loop.delay > 0)
    if delayed.size > 1:
        return lat_list, multi
    if delayed.size == 1:
        th = np.linspace(0.0, 2 * np.pi, 721)[:-1]
        Mi = np.stack([_one_phase(build, t, int(delayed[0])) for t in th], axis=2)
    else:
        Mi = build.at_infinity()
    if not np.isfinite(Mi).all():
        return lat_list, multi
    out = list(lat_list)
    k = len(chans)
    for c in range(k) if only is None else (only,):
        vals = np.abs(Mi[c, c])
        j = int(np.argmax(vals))
        v = float(vals[j])
        if out[c].alpha > 0 and v > 1.0 / out[c].alpha:
            mcc = Mi[c, c, j]
            delta = np.array([1.0 / mcc if mcc != 0 else np.inf + 0j])
            out[c] = _margin((chans[c],), v, v, math.inf, skew, delta, at)
    if k == 1:
        mm = out[0]
        if mm is not lat_list[0]:
            multi = _margin(chans, 1 / mm.alpha, 1 / mm.alpha, math.inf, skew,
                            mm.perturbation, at)
        return out, multi
    mb = mu_bounds(Mi)
    j = int(np.argmax(mb.upper))
    if multi.alpha > 0 and mb.upper[j] > 1.0 / multi.alpha:
        multi = _margin(chans, float(mb.upper[j]), float(max(mb.lower[j], 1e-300)), math.inf,
                        skew, mb.perturbation[j], at)
    return out, multi


def _one_phase(build: _MBuilder, theta: float, ch: int) -> np.ndarray:
    """``M(j∞)`` with the delayed channel's factor at phase ``e^{−jθ}``."""
    P, K, loop = build.P, build.K, build.loop
    fac = loop.gains.astype(complex).copy()
    fac[ch] *= np.exp(-1j * theta)
    Kw = (K.D.astype(complex) * fac[:, None])[None]
    return build._combine(P.D.astype(complex)[None], Kw)[:, :, 0]


# ---------------------------------------------------------------------------
# verification of the worst perturbation by closed-loop poles
# ---------------------------------------------------------------------------
def _allpass_gain(f: complex, w0: float) -> StateSpaceData:
    """A real, stable first-order system with gain ``f`` at ``s = jω₀`` (|f| times an all-pass)."""
    mag, ph = abs(f), math.atan2(f.imag, f.real)          # ph in (−π, π]
    if w0 <= 0 or abs(math.sin(ph)) < 1e-12:
        return static_gain(np.array([[mag * math.copysign(1.0, math.cos(ph))]]))
    if ph < 0:     # |f| (a − s)/(a + s): phase −2 atan(ω/a) = ph
        sign, target = 1.0, -ph
    else:          # −|f| (a − s)/(a + s): phase π − 2 atan(ω/a) = ph
        sign, target = -1.0, math.pi - ph
    a = w0 / math.tan(target / 2)
    # (a − s)/(a + s) = −1 + 2a/(s + a)
    g = sign * mag
    return StateSpaceData(np.array([[-a]]), np.array([[1.0]]), np.array([[2 * a * g]]),
                          np.array([[-g]]))


def worst_case_loop(loop: Loop, margin: DiskMargin) -> Loop:
    """The loop with the worst perturbation of ``margin`` inserted (continuous loops).

    Each perturbed input channel ``i`` of the plant is multiplied by a real
    first-order all-pass system of gain ``f_i`` at ``ω₀`` (:attr:`DiskMargin.gains`;
    output channels likewise at the plant outputs), so the returned loop has
    closed-loop poles at ``±jω₀`` — an independent check of the lower bound by
    :func:`aeroftc.stability.closed_loop_poles`.
    """
    if not isinstance(loop, Loop):
        raise type_error(LoopError)(f"loop is {describe(loop)} ({type(loop).__name__}); "
                                    "expected the aeroftc Loop the margin was computed for")
    if not isinstance(margin, DiskMargin):
        raise type_error(LoopError)(f"margin is {describe(margin)} ({type(margin).__name__}); "
                                    "expected a DiskMargin, e.g. disk_margins(loop).multiloop")
    for name in margin.channels:
        out = margin.at == "output" or name.startswith("out:")
        names = loop.output_names if out else loop.channel_names
        if name.removeprefix("out:" if out else "in:") not in names:
            raise LoopError(f"the margin's channel {name!r} is not a "
                            f"{'output' if out else 'input'} channel of this loop "
                            f"({', '.join(names)}); pass the loop the margin was computed for")
    if loop.dt is not None:
        raise LoopError("worst_case_loop builds continuous all-pass perturbations; the loop is "
                        f"discrete (dt = {loop.dt} s)")
    m, p = loop.n_channels, loop.n_outputs
    fin = [1.0 + 0j] * m
    fout = [1.0 + 0j] * p
    for name, f in zip(margin.channels, margin.gains, strict=True):
        if margin.at == "output" or name.startswith("out:"):
            fout[loop.output_names.index(name.removeprefix("out:"))] = complex(f)
        else:
            fin[loop.channel_names.index(name.removeprefix("in:"))] = complex(f)
    w0 = margin.frequency
    Fin = block_diagonal([_allpass_gain(f, w0) for f in fin])
    Fout = block_diagonal([_allpass_gain(f, w0) for f in fout])
    P = series(series(Fin, loop.plant), Fout)
    return Loop(P, loop.controller, delay=loop.delay, gains=loop.gains,
                names=loop.channel_names, output_names=loop.output_names,
                name=f"{loop.name} (worst perturbation)")
