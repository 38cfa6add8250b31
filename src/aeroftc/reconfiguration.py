"""Reconfiguration after actuator failures: the pseudo-inverse and approximate pseudo-inverse laws.

Paper 1 (Kulchak, Kosyanchuk, Zybin 2018).  With ``B_f = B F`` and
``ΔB = B - B_f``, the reconfigured command is ``u_p = H u`` with ``H = I + K``
(eqs. 3, 6) and ``B_f K = ΔB`` (eq. 5).  With the SVD ``B_f = U Σ Vᵀ`` (eq. 7;
the paper writes ``L = Uᵀ``, ``R = V``) and rank ``r``:

* ``ξ = 0``: the pseudo-inverse law ``K = B_f⁺ ΔB`` (eq. 17) — minimum error
  ``ε = ‖U_0ᵀ ΔB‖`` (eq. 15), minimum power among least-squares solutions (eq. 16);
* ``ξ = 1 .. r-1``: drop the ``ξ`` smallest non-zero singular values,
  ``K(ξ) = V_{1:r-ξ} Σ⁻¹_{1:r-ξ} U_{1:r-ξ}ᵀ ΔB`` (eq. 28), power
  ``μ(ξ) = ‖Σ⁻¹_{1:r-ξ} U_{1:r-ξ}ᵀ ΔB‖_F`` (eq. 26) and error
  ``ε(ξ) = ‖U_{r-ξ+1:m}ᵀ ΔB‖_F = ‖B - B_f H‖_F`` (eq. 27 with ΔB, see ``docs/papers.md``).

``H`` has the rows of completely failed surfaces set to zero, so no command
is sent to a surface that is gone (the paper's printed H has a 0 there).

Beyond the paper, every law is checked for *exact admissibility*: over a box
of pilot commands (by default every channel anywhere inside its own limits),
the worst-case deflection of each surface is a sum of per-entry extremes (a
linear map attains its extremes over a box at a vertex), compared with the
surface's limits.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Real
from typing import TYPE_CHECKING, Any

import numpy as np

from ._results import result
from ._validation import (
    bad_number,
    check_limits,
    describe,
    finite_matrix,
    finite_vector,
    nonnegative,
    real_number,
)
from .errors import ReconfigurationError, type_error
from .failures import Failure, parse_failures
from .model import Aircraft

if TYPE_CHECKING:  # annotations of .plot only: matplotlib is imported on use
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "Reconfiguration",
    "ReconfigurationStep",
    "WorstCase",
    "reconfigure",
    "worst_case_deflection",
]

#: A dropped singular direction whose share of ΔB is below this fraction of ‖ΔB‖_F
#: is "not excited": dropping it leaves the law unchanged (the step is a duplicate).
DUPLICATE_RTOL = 1e-10


@result
@dataclass(frozen=True)
class WorstCase:
    """Worst-case surface deflections of a law ``u_p = H u`` over a command box.

    Attributes
    ----------
    max_deg, min_deg : ndarray, shape (n,)
        Largest and smallest deflection each surface is asked for, over every
        command ``u`` in the envelope box ``[lower, upper]`` (deg).
    ratio : ndarray, shape (n,)
        Needed / available travel per surface: ``max(max_deg/upper,
        min_deg/lower)`` on the sides where the limit is finite; ``inf`` when a
        surface is asked to move past a limit of 0 (e.g. spoilers 0..55 asked
        for a negative deflection); at most 1 means inside the limits.
    excess_deg : ndarray, shape (n,)
        Degrees beyond the limit (0 when inside).
    within_limits : bool
        Every surface stays inside its limits for every command in the envelope.
    argmax_command, argmin_command : ndarray, shape (n, n)
        Row ``i``: the envelope vertex that attains ``max_deg[i]`` (``min_deg[i]``).
    """

    max_deg: np.ndarray
    min_deg: np.ndarray
    ratio: np.ndarray
    excess_deg: np.ndarray
    within_limits: bool
    argmax_command: np.ndarray
    argmin_command: np.ndarray

    @property
    def worst_ratio(self) -> float:
        """The largest needed/available ratio over the surfaces."""
        return float(np.max(self.ratio))


def worst_case_deflection(
    H: np.ndarray,
    envelope: tuple[np.ndarray, np.ndarray],
    limits: tuple[np.ndarray, np.ndarray],
    *,
    rtol: float = 1e-9,
) -> WorstCase:
    """Exact worst-case deflections of ``u_p = H u`` for ``u`` in a box.

    Parameters
    ----------
    H : ndarray, shape (n, n_cmd)
        The reconfiguration matrix (or any linear allocation).
    envelope : (lower, upper), each shape (n_cmd,)
        Box of pilot commands (deg).
    limits : (lower, upper), each shape (n,)
        Surface position limits (deg), ``±inf`` for none.
    rtol : float
        Relative tolerance of the limit check (a demand within ``rtol`` of the
        travel, or of 1e-9 deg for a limit at 0, counts as inside).

    Notes
    -----
    ``max_u (H u)_i = Σ_j max(H_ij lo_j, H_ij hi_j)``: a linear function over a
    box reaches its maximum at the vertex ``u_j = hi_j`` where ``H_ij > 0`` and
    ``lo_j`` elsewhere (returned as ``argmax_command``).
    """
    H = finite_matrix(H, "H", error=ReconfigurationError, where="worst_case_deflection")
    n, n_cmd = H.shape
    clo, chi = _box(envelope, "envelope", n_cmd, "command", "commands (columns of H)")
    llo, lhi = _box(limits, "limits", n, "surface", "surfaces (rows of H)")
    r = real_number(rtol, "rtol", error=ReconfigurationError, where="worst_case_deflection")
    if r < 0:
        raise ReconfigurationError(f"worst_case_deflection: rtol is {r:g}; expected >= 0")
    return worst_case_many(H[None], (clo, chi), (llo, lhi), rtol=r)[0]


def _box(value: object, name: str, size: int, item: str,
         what: str) -> tuple[np.ndarray, np.ndarray]:
    """A pair ``(lower, upper)`` of vectors of ``size`` entries (``±inf`` allowed, not nan),
    with ``lower <= upper`` entry by entry (``item`` names an entry in the message)."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray) \
            or len(value) != 2:
        raise type_error(ReconfigurationError)(
            f"worst_case_deflection: {name} is {describe(value)}; expected a pair (lower, "
            f"upper) of arrays with one entry per {what}")
    lo, hi = (finite_vector(v, f"{name} {side}", error=ReconfigurationError, size=size,
                            where="worst_case_deflection", allow_inf=True)
              for v, side in zip(value, ("lower", "upper"), strict=True))
    if np.any(lo > hi):
        k = int(np.argmax(lo > hi))
        raise ReconfigurationError(f"worst_case_deflection: {name} of {item} {k}: lower "
                                   f"{lo[k]:g} is above upper {hi[k]:g}; expected lower <= "
                                   "upper")
    return lo, hi


def box_extremes(
    H: np.ndarray, envelope: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest ``(H u)_i`` over the box ``lower <= u <= upper``.

    ``H`` may be a stack (..., n, n_cmd).  A linear map reaches its extremes over
    a box at a vertex: ``max = H⁺ upper + H⁻ lower`` (``H⁺``, ``H⁻`` the positive
    and negative parts); an unbounded channel with ``H_ij = 0`` counts 0.
    """
    clo, chi = (np.asarray(v, dtype=float) for v in envelope)
    if np.all(np.isfinite(clo)) and np.all(np.isfinite(chi)):
        Hp, Hm = np.maximum(H, 0.0), np.minimum(H, 0.0)
        return Hp @ chi + Hm @ clo, Hp @ clo + Hm @ chi
    with np.errstate(invalid="ignore"):
        a = np.where(H == 0, 0.0, H * clo)
        b = np.where(H == 0, 0.0, H * chi)
    return np.maximum(a, b).sum(axis=-1), np.minimum(a, b).sum(axis=-1)


def limit_use(
    dmax: np.ndarray,
    dmin: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    *,
    rtol: float = 1e-9,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Needed / available travel of demands ``dmin..dmax`` against ``limits``.

    Returns ``(ratio, excess_deg, inside)`` elementwise: ``ratio`` is
    ``max(dmax/upper, dmin/lower)`` on the sides where the limit is finite and
    non-zero, ``inf`` where a demand passes a limit of 0 (spoilers 0..55 asked
    for a negative deflection), 0 on unlimited sides; ``inside`` allows ``rtol``
    of the travel (1e-9 deg at a limit of 0).  Limits must contain 0.
    """
    lo, hi = (np.asarray(v, dtype=float) for v in limits)
    fin_hi, fin_lo = np.isfinite(hi), np.isfinite(lo)
    tol_hi = rtol * np.where(fin_hi & (hi != 0), np.abs(hi), 1.0) + 1e-9
    tol_lo = rtol * np.where(fin_lo & (lo != 0), np.abs(lo), 1.0) + 1e-9
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r_hi = np.where(hi > 0, np.maximum(dmax, 0.0) / np.where(hi > 0, hi, 1.0),
                        np.where(dmax > tol_hi, np.inf, 0.0))
        r_lo = np.where(lo < 0, np.maximum(-dmin, 0.0) / np.where(lo < 0, -lo, 1.0),
                        np.where(dmin < -tol_lo, np.inf, 0.0))
        r_hi = np.where(fin_hi, r_hi, 0.0)
        r_lo = np.where(fin_lo, r_lo, 0.0)
        excess = np.maximum(np.maximum(dmax - hi, lo - dmin), 0.0)
    excess = np.where(np.isnan(excess), 0.0, excess)
    inside = (dmax <= hi + tol_hi) & (dmin >= lo - tol_lo)
    return np.maximum(r_hi, r_lo), excess, inside


def worst_case_many(
    H: np.ndarray,
    envelope: tuple[np.ndarray, np.ndarray],
    limits: tuple[np.ndarray, np.ndarray],
    *,
    rtol: float = 1e-9,
) -> list[WorstCase]:
    """:func:`worst_case_deflection` for a stack ``H`` of shape (S, n, n_cmd), vectorised."""
    H = np.asarray(H, dtype=float)
    clo, chi = (np.asarray(v, dtype=float) for v in envelope)
    dmax, dmin = box_extremes(H, (clo, chi))
    ratio, excess, ok = limit_use(dmax, dmin, limits, rtol=rtol)
    inside = np.all(ok, axis=-1)
    argmax = np.where(H > 0, chi, clo)
    argmin = np.where(H > 0, clo, chi)
    return [WorstCase(max_deg=dmax[k], min_deg=dmin[k], ratio=ratio[k], excess_deg=excess[k],
                      within_limits=bool(inside[k]), argmax_command=argmax[k],
                      argmin_command=argmin[k]) for k in range(H.shape[0])]


@result
@dataclass(frozen=True)
class ReconfigurationStep:
    """One member of paper 1's family of laws, ``ξ`` singular values dropped.

    Attributes
    ----------
    xi : int
        Number of smallest non-zero singular values dropped (0 = pseudo-inverse, eq. 17).
    K : ndarray, shape (n, n)
        Compensation matrix (eq. 28 without the identity).
    H : ndarray, shape (n, n)
        Reconfiguration matrix ``I + K`` with the rows of failed surfaces zeroed.
    mu : float
        Power ``‖K‖_F`` (eqs. 16, 22, 26).
    eps : float
        Error ``‖B - B_f H‖_F`` (eqs. 15, 23, 27 — the true residual).
    rho_mu, rho_eps : float
        ``μ(ξ-1)/μ(ξ)`` and ``ε(ξ-1)/ε(ξ)`` (eqs. 24–25); ``nan`` for ``ξ = 0``.
    admissible : bool
        ``mu <= mu_max`` and, when ``eps_max`` is given, ``eps <= eps_max``.
    duplicate_of : int or None
        ``ξ - 1`` when the dropped direction is not excited by ΔB, so the law is
        the previous one (the paper's numbering skips such steps).
    worst_case : WorstCase or None
        Exact worst-case deflections over the envelope (None without limits).
    """

    xi: int
    K: np.ndarray
    H: np.ndarray
    mu: float
    eps: float
    rho_mu: float
    rho_eps: float
    admissible: bool
    duplicate_of: int | None
    worst_case: WorstCase | None

    @property
    def within_limits(self) -> bool | None:
        """Exact admissibility over the envelope (None when no limits are known)."""
        return None if self.worst_case is None else self.worst_case.within_limits


@result
@dataclass(frozen=True)
class Reconfiguration:
    """Result of :func:`reconfigure`: paper 1's family of laws for one failure set.

    Attributes
    ----------
    model : str
        Model name.
    surfaces : tuple of str
    failure : Failure
        The resolved failure (effectiveness vector ``f``).
    B, B_f : ndarray
        Healthy and failed effectiveness matrices.
    singular_values : ndarray
        All singular values of ``B_f``, descending.
    rank : int
        Numerical rank of ``B_f``: singular values above ``rank_tol``.
    rank_tol : float
        Default ``max(m, n) · eps · σ_max`` (numpy's ``matrix_rank`` rule).
    mu_max, eps_max : float
        Admissible power (default ``‖B‖_F``, paper 1's rule) and error (``inf`` if not given).
    steps : tuple of ReconfigurationStep
        ``ξ = 0 .. rank-1``.
    selected : ReconfigurationStep or None
        First admissible step; None when the failure is not compensable.
    reason : str
        Why that step was selected, or why none was.
    envelope : (ndarray, ndarray) or None
        Command box used for the worst-case deflections.
    limits : (ndarray, ndarray) or None
        Surface limits used.
    """

    model: str
    surfaces: tuple[str, ...]
    failure: Failure
    B: np.ndarray
    B_f: np.ndarray
    singular_values: np.ndarray
    rank: int
    rank_tol: float
    mu_max: float
    eps_max: float
    steps: tuple[ReconfigurationStep, ...]
    selected: ReconfigurationStep | None
    reason: str
    envelope: tuple[np.ndarray, np.ndarray] | None = field(default=None)
    limits: tuple[np.ndarray, np.ndarray] | None = field(default=None)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the failed (or partly failed) surfaces."""
        return self.failure.failed

    @property
    def compensable(self) -> bool:
        """True when an admissible law was found."""
        return self.selected is not None

    @property
    def pseudo_inverse(self) -> ReconfigurationStep:
        """The ``ξ = 0`` step (eq. 17)."""
        return self.steps[0]

    def step(self, xi: int) -> ReconfigurationStep:
        """The step with ``ξ = xi``."""
        if not 0 <= xi < len(self.steps):
            raise ReconfigurationError(f"xi={xi} is out of range; this failure has steps "
                                       f"xi = 0..{len(self.steps) - 1} (rank {self.rank})")
        return self.steps[xi]

    def distinct_steps(self) -> tuple[ReconfigurationStep, ...]:
        """Steps that are not duplicates of the previous one."""
        return tuple(s for s in self.steps if s.duplicate_of is None)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (the ``aeroftc reconfigure --json`` object).

        Non-finite ratios (a surface asked past a limit of 0) are written as ``null``.
        """
        def fin(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        steps = []
        for s in self.steps:
            wc = s.worst_case
            steps.append({
                "xi": s.xi, "mu": s.mu, "eps": s.eps,
                "rho_mu": fin(s.rho_mu), "rho_eps": fin(s.rho_eps),
                "admissible": s.admissible,
                "duplicate_of": s.duplicate_of,
                "within_limits": None if wc is None else wc.within_limits,
                "worst_case_ratio": None if wc is None else fin(wc.worst_ratio),
                "worst_case_excess_deg": None if wc is None else float(np.max(wc.excess_deg)),
                "H": s.H.tolist(),
            })
        return {
            "model": self.model,
            "surfaces": list(self.surfaces),
            "failed": list(self.failed),
            "effectiveness": self.failure.effectiveness.tolist(),
            "rank": self.rank,
            "rank_tol": self.rank_tol,
            "singular_values": self.singular_values.tolist(),
            "mu_max": self.mu_max,
            "eps_max": fin(self.eps_max),
            "steps": steps,
            "selected": None if self.selected is None else self.selected.xi,
            "reason": self.reason,
        }

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """Paper 1's Fig. 1: power against error of every law.

        Calls :func:`aeroftc.plots.plot_power_error` on this result and returns its ``Figure``.
        ``ax``: a matplotlib Axes to draw on (default: a new figure); ``kw`` go to the
        function.  matplotlib is imported only here: computing never needs it.
        """
        from .plots import plot_power_error

        return plot_power_error(self, ax=ax, **kw)


def resolve_problem(
    model: Aircraft | np.ndarray | Sequence[Sequence[float]],
    failed: object,
    limits: tuple[object, object] | None = None,
) -> tuple[str, tuple[str, ...], np.ndarray, Failure, tuple[np.ndarray, np.ndarray] | None]:
    """Common front end: (name, surfaces, B, failure, limits) from a model or a bare ``B``."""
    if isinstance(model, Aircraft):
        name, surfaces, B = model.name, tuple(model.surfaces), model.B
        lim: tuple[object, object] | None = model.limits_deg if limits is None else limits
    else:
        B = finite_matrix(model, "B", error=ReconfigurationError)
        if B.shape[1] == 0 or B.shape[0] == 0:
            raise ReconfigurationError(f"B has shape {B.shape}; expected at least one row and "
                                       "one column (one column per surface)")
        name, surfaces = "B", tuple(f"u{k}" for k in range(B.shape[1]))
        lim = limits
    n = B.shape[1]
    lims = None
    if lim is not None:
        try:
            lo_raw, hi_raw = lim
        except (TypeError, ValueError):
            raise ReconfigurationError("limits must be a pair (lower, upper) of arrays with one "
                                       f"entry per surface ({n}); got {lim!r}") from None
        lo = finite_vector(lo_raw, "lower limits", error=ReconfigurationError, size=n,
                           allow_inf=True)
        hi = finite_vector(hi_raw, "upper limits", error=ReconfigurationError, size=n,
                           allow_inf=True)
        check_limits(lo, hi, surfaces, error=ReconfigurationError)
        lims = (lo, hi)
    failure = parse_failures(failed, surfaces)
    return name, surfaces, B, failure, lims


def resolve_envelope(
    envelope: object,
    surfaces: Sequence[str],
    limits: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """The command box ``(lower, upper)`` from the ``envelope`` argument.

    ``None`` or a number ``s > 0``: every channel anywhere in ``s`` times its
    own limits (``s = 1`` by default); a pair ``(lower, upper)`` of arrays: an
    explicit box; a mapping ``{channel: (lo, hi)}``: those channels replaced,
    the others at their limits.  Returns None when the box would be unbounded
    (no limits known and none given).
    """
    n = len(surfaces)
    base = None if limits is None else (limits[0].copy(), limits[1].copy())
    if envelope is None or isinstance(envelope, Real) and not isinstance(envelope, bool):
        if envelope is not None and bad_number(envelope) is not None:
            raise ReconfigurationError(f"envelope fraction is {bad_number(envelope)}; expected "
                                       "a number >= 0 (1.0 = each channel anywhere inside its "
                                       "own limits)")
        s = 1.0 if envelope is None else float(envelope)
        if not np.isfinite(s) or s < 0:
            raise ReconfigurationError(f"envelope fraction is {envelope!r}; expected a number >= 0 "
                                       "(1.0 = each channel anywhere inside its own limits, 0 = "
                                       "no pilot command)")
        if base is None:
            return None
        lo, hi = base[0] * s, base[1] * s
    elif isinstance(envelope, Mapping):
        if base is None:
            base = (np.full(n, -np.inf), np.full(n, np.inf))
        lo, hi = base
        for ch, bounds in envelope.items():
            if ch not in surfaces:
                raise ReconfigurationError(f"envelope names the unknown channel {ch!r}; known "
                                           f"channels: {', '.join(surfaces)}")
            if isinstance(bounds, str | bytes) or not isinstance(bounds, Sequence | np.ndarray) \
                    or len(bounds) != 2 or any(bad_number(v) is not None for v in bounds):
                why = "" if isinstance(bounds, str | bytes) or not isinstance(
                    bounds, Sequence | np.ndarray) or len(bounds) != 2 else " (" + "; ".join(
                    str(bad_number(v)) for v in bounds if bad_number(v) is not None) + ")"
                raise ReconfigurationError(f"envelope of {ch!r} is {describe(bounds)}{why}; "
                                           "expected (lower, upper), two numbers in degrees")
            a, b = (float(v) for v in bounds)
            k = list(surfaces).index(ch)
            lo[k], hi[k] = a, b
    else:
        lo_raw: object
        hi_raw: object
        try:
            lo_raw, hi_raw = envelope  # type: ignore[misc]  # else TypeError/ValueError below
        except (TypeError, ValueError):
            raise ReconfigurationError(
                f"cannot read the envelope {envelope!r}; expected a fraction, a pair "
                "(lower, upper) of arrays, or a {channel: (lower, upper)} mapping") from None
        lo = finite_vector(lo_raw, "envelope lower", error=ReconfigurationError, size=n)
        hi = finite_vector(hi_raw, "envelope upper", error=ReconfigurationError, size=n)
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise ReconfigurationError("the envelope has a nan bound; expected numbers")
    if np.any(lo > hi):
        k = int(np.argmax(lo > hi))
        raise ReconfigurationError(f"envelope of channel {surfaces[k]!r}: lower {lo[k]:g} is above "
                                   f"upper {hi[k]:g}; expected lower <= upper")
    return lo, hi


def numerical_rank(s: np.ndarray, shape: tuple[int, int],
                   rank_tol: object = None) -> tuple[float, int]:
    """``(tol, rank)`` of a matrix with singular values ``s`` (descending).

    Default ``tol = max(m, n) · eps · σ_max`` (numpy's ``matrix_rank`` rule); the
    rank counts singular values strictly above ``tol``.
    """
    smax = float(s[0]) if s.size else 0.0
    tol = nonnegative(rank_tol, "rank_tol", error=ReconfigurationError)
    if tol is None:
        tol = max(shape) * np.finfo(float).eps * smax
    return tol, int(np.sum(s > tol))


def rank_zero_error(smax: float, tol: float) -> ReconfigurationError:
    """The error of a failure set whose healthy surfaces have no effectiveness."""
    return ReconfigurationError(
        f"the healthy surfaces have no effectiveness: B_f has rank 0 (largest singular value "
        f"{smax:.3g} <= rank_tol {tol:.3g}); no law can redistribute the failed channels — "
        "every law leaves the error eps = ||B||_F, so this failure is not compensable "
        "(aeroftc.coverage lists such sets as not compensable). If a healthy surface should "
        "act, check its column of B (and rank_tol)")


def reconfigure(
    model: Aircraft | np.ndarray | Sequence[Sequence[float]],
    failed: object,
    *,
    mu_max: float | None = None,
    eps_max: float | None = None,
    rank_tol: float | None = None,
    envelope: object = None,
    limits: tuple[object, object] | None = None,
) -> Reconfiguration:
    """Paper 1's family of reconfiguration laws for one failure set.

    Parameters
    ----------
    model : Aircraft or array_like, shape (m, n)
        The aircraft, or a bare control effectiveness matrix ``B``.
    failed : names, indices, mapping or effectiveness vector
        See :func:`aeroftc.parse_failures`; e.g. ``"stabilizer"``.
    mu_max : float, optional
        Admissible power; default ``‖B‖_F`` (paper 1: ``μ_доп ≤ ‖B‖``).
    eps_max : float, optional
        Admissible error; when given, a law whose error exceeds it is not
        admissible and the failure may be "not compensable".
    rank_tol : float, optional
        Singular values of ``B_f`` at or below this count as zero; default
        ``max(m, n) · eps · σ_max``.
    envelope : None, float, (lower, upper) or mapping, optional
        Pilot command box for the exact worst-case deflections (see
        :func:`resolve_envelope`); default every channel inside its own limits.
    limits : (lower, upper), optional
        Surface limits (deg) for a bare ``B`` (an Aircraft carries its own).

    Returns
    -------
    Reconfiguration

    Examples
    --------
    >>> import aeroftc
    >>> rec = aeroftc.reconfigure(aeroftc.airliner(), "stabilizer")
    >>> [round(s.mu, 4) for s in rec.distinct_steps()][:3]
    [15.3915, 12.7529, 2.5912]
    >>> rec.selected.xi, round(rec.selected.mu, 4)
    (3, 2.5912)
    """
    name, surfaces, B, failure, lims = resolve_problem(model, failed, limits)
    m, n = B.shape
    f = failure.effectiveness
    Bf = B * f
    dB = B - Bf
    U, s, Vt = np.linalg.svd(Bf, full_matrices=True)
    tol, r = numerical_rank(s, (m, n), rank_tol)
    if r == 0:
        raise rank_zero_error(float(s[0]) if s.size else 0.0, tol)
    mu_given = nonnegative(mu_max, "mu_max", error=ReconfigurationError)
    eps_given = nonnegative(eps_max, "eps_max", error=ReconfigurationError)
    mu_lim = float(np.linalg.norm(B)) if mu_given is None else mu_given
    eps_lim = np.inf if eps_given is None else eps_given
    env = resolve_envelope(envelope, surfaces, lims)

    C = U[:, :r].T @ dB                       # rows c_i = u_iᵀ ΔB   (eq. 10)
    G = C / s[:r, None]                       # Σ⁻¹ Uᵀ ΔB           (eq. 12)
    lost = failure.lost
    dB_norm = float(np.linalg.norm(dB))
    c_norm = np.linalg.norm(C, axis=1)
    # K(ξ) = Σ_{i<r-ξ} v_i g_iᵀ: cumulative sums of rank-one terms, largest ξ first (eq. 28)
    terms = Vt[:r, :, None] * G[:, None, :]                    # (r, n, n)
    Ks = np.cumsum(terms, axis=0)[::-1]                        # Ks[ξ] keeps r-ξ terms
    Hs = np.eye(n) + Ks
    Hs[:, lost, :] = 0.0
    mus = np.sqrt(np.cumsum(np.sum(G * G, axis=1))[::-1])     # eq. 26 (= ‖K‖_F)
    epss = np.linalg.norm(B - Bf @ Hs, axis=(1, 2))            # true residual, eqs. 15/27
    wcs = (worst_case_many(Hs, env, lims) if env is not None and lims is not None
           else [None] * r)
    steps: list[ReconfigurationStep] = []
    prev_mu = prev_eps = np.nan
    for xi in range(r):
        k = r - xi
        K, H, wc = Ks[xi], Hs[xi], wcs[xi]
        mu, eps = float(mus[xi]), float(epss[xi])
        dup = xi - 1 if xi > 0 and c_norm[k] <= DUPLICATE_RTOL * max(dB_norm, 1e-300) else None
        if xi == 0:
            rho_mu = rho_eps = np.nan
        else:
            rho_mu = prev_mu / mu if mu > 0 else (1.0 if prev_mu == 0 else np.inf)
            rho_eps = prev_eps / eps if eps > 0 else 1.0
        steps.append(ReconfigurationStep(
            xi=xi, K=K, H=H, mu=mu, eps=eps, rho_mu=float(rho_mu), rho_eps=float(rho_eps),
            admissible=bool(mu <= mu_lim and eps <= eps_lim), duplicate_of=dup, worst_case=wc))
        prev_mu, prev_eps = mu, eps

    selected = next((st for st in steps if st.admissible), None)
    if selected is not None:
        reason = (f"xi={selected.xi} is the first law with power mu={selected.mu:.5g} <= "
                  f"mu_max={mu_lim:.5g}")
        if np.isfinite(eps_lim):
            reason += f" and error eps={selected.eps:.3g} <= eps_max={eps_lim:.3g}"
    else:
        first_power = next((st for st in steps if st.mu <= mu_lim), None)
        if first_power is None:
            reason = (f"not compensable: no law has power <= mu_max={mu_lim:.5g} (smallest "
                      f"mu={steps[-1].mu:.5g} at xi={steps[-1].xi})")
        else:
            reason = (f"not compensable: the first law within the power limit (xi="
                      f"{first_power.xi}, mu={first_power.mu:.5g}) has error "
                      f"eps={first_power.eps:.3g} > eps_max={eps_lim:.3g}")
    return Reconfiguration(
        model=name, surfaces=surfaces, failure=failure, B=B, B_f=Bf, singular_values=s,
        rank=r, rank_tol=float(tol), mu_max=float(mu_lim), eps_max=float(eps_lim),
        steps=tuple(steps), selected=selected, reason=reason, envelope=env, limits=lims)
