"""The reconfiguration law of least error that respects every position limit by construction.

Paper 1 (Kulchak, Kosyanchuk, Zybin 2018) lowers the power ``μ = ‖K‖_F``
(eq. 16) until ``μ ≤ ‖B‖`` as a proxy for "the surfaces stay inside their
limits", and names exact admissible regions as future work.  Here the limits
are imposed exactly.  For a box of pilot commands ``u ∈ [c_lo, c_hi]`` (the
*envelope*) and surface limits ``[lo_i, hi_i]``, the law ``u_p = H u``
(eq. 3) is admissible when, for every surface ``i``,

.. math::  \\max_u (H u)_i = \\sum_j \\max(H_{ij} c_{lo,j}, H_{ij} c_{hi,j}) \\le hi_i,
           \\qquad \\min_u (H u)_i \\ge lo_i

(a linear map attains its extremes over a box at a vertex).  Writing
``H = P − N`` with ``P, N ≥ 0`` gives the linear bounds
``Σ_j P_ij c_hi,j − N_ij c_lo,j ≥ max_u (H u)_i``, tight at ``P = H⁺, N = H⁻``,
so the set of admissible ``H`` is exactly the projection of a polyhedron and

.. math::  \\min_{P, N \\ge 0} \\|W(B − B_f (P − N))\\|_F^2
           \\quad\\text{s.t.}\\quad
           \\sum_j P_{ij} c_{hi,j} − N_{ij} c_{lo,j} \\le hi_i ,\\;
           \\sum_j P_{ij} c_{lo,j} − N_{ij} c_{hi,j} \\ge lo_i

is a convex QP (``W = diag(weights)`` weights the rows of the error, eq. 15).
It is solved by qpsolvers (DAQP or Clarabel back-end).  Rows of completely
failed surfaces are zero (no variable).  A tiny ridge
``ρ (‖P‖² + ‖N‖²)``, ``ρ = regularization · ‖W B_f‖₂²``, makes the solution
unique (the least-norm optimum when ``B_f`` has a null space) and ``P ∘ N = 0``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._results import result
from ._validation import finite_vector, real_number
from .errors import ReconfigurationError
from .failures import Failure
from .model import Aircraft
from .reconfiguration import (
    WorstCase,
    box_extremes,
    resolve_envelope,
    resolve_problem,
    worst_case_deflection,
)

__all__ = ["ConstrainedReconfiguration", "reconfigure_within_limits", "failure_envelope"]

#: Default QP back-end order: the first one installed is used (reversed above
#: :data:`ACTIVE_SET_MAX_VARIABLES` QP variables); the next is tried if one fails.
DEFAULT_SOLVERS = ("daqp", "clarabel")
ACTIVE_SET_MAX_VARIABLES = 200


@result
@dataclass(frozen=True)
class ConstrainedReconfiguration:
    """Result of :func:`reconfigure_within_limits`.

    Attributes
    ----------
    model : str
    surfaces : tuple of str
    failure : Failure
    H : ndarray, shape (n, n)
        The law ``u_p = H u``; rows of completely failed surfaces are zero.
    K : ndarray, shape (n, n)
        ``H − I`` on the rows of surfaces that are not lost (rows of lost
        surfaces are 0, as in :func:`aeroftc.reconfigure`).
    mu : float
        Power ``‖K‖_F`` (eq. 16).
    eps : float
        Error ``‖B − B_f H‖_F`` (eq. 15, unweighted).
    weighted_eps : float
        The minimised error ``‖W (B − B_f H)‖_F``.
    worst_case : WorstCase
        Exact worst-case deflection of every surface over the envelope.
    envelope, limits : (ndarray, ndarray)
        The command box and the surface limits used (deg).
    weights : ndarray, shape (m,)
        Row weights of the error.
    solver : str
        qpsolvers back-end that solved the QP.
    status : str
        ``"optimal"`` when the back-end reported success and the exact check
        :func:`aeroftc.worst_case_deflection` confirms every limit.
    iterations : int or None
        Back-end iteration count when it reports one.
    """

    model: str
    surfaces: tuple[str, ...]
    failure: Failure
    H: np.ndarray
    K: np.ndarray
    mu: float
    eps: float
    weighted_eps: float
    worst_case: WorstCase
    envelope: tuple[np.ndarray, np.ndarray]
    limits: tuple[np.ndarray, np.ndarray]
    weights: np.ndarray
    solver: str
    status: str
    iterations: int | None

    @property
    def within_limits(self) -> bool:
        """Every surface inside its limits for every command of the envelope."""
        return self.worst_case.within_limits

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (the ``within_limits`` object of the CLI)."""
        wc = self.worst_case
        return {
            "mu": self.mu, "eps": self.eps, "weighted_eps": self.weighted_eps,
            "solver": self.solver, "status": self.status,
            "within_limits": wc.within_limits,
            "worst_case_ratio": wc.worst_ratio if np.isfinite(wc.worst_ratio) else None,
            "worst_case_max_deg": wc.max_deg.tolist(), "worst_case_min_deg": wc.min_deg.tolist(),
            "envelope_lower": self.envelope[0].tolist(),
            "envelope_upper": self.envelope[1].tolist(),
            "H": self.H.tolist(),
        }


def failure_envelope(
    model: Aircraft | np.ndarray | Sequence[Sequence[float]],
    failed: object,
    healthy: float,
    *,
    failed_fraction: float = 1.0,
    limits: tuple[object, object] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A command box: failed channels over ``failed_fraction`` of their limits, others scaled.

    The pilot (or the flight-control law) keeps commanding the failed
    channel — its command is what reconfiguration redistributes — while the
    healthy channels are commanded at once up to ``healthy`` times their own
    limits.  ``healthy = 1`` is the full envelope of :func:`aeroftc.reconfigure`.

    Examples
    --------
    >>> import aeroftc
    >>> lo, hi = aeroftc.failure_envelope(aeroftc.airliner(), "stabilizer", 0.5)
    >>> lo[:3].tolist(), hi[:3].tolist()
    ([-13.5, -13.5, -12.0], [11.0, 11.0, 5.0])
    """
    _, surfaces, _, failure, lims = resolve_problem(model, failed, limits)
    if lims is None:
        raise ReconfigurationError("failure_envelope needs surface limits; pass limits=(lower, "
                                   "upper) with a bare B")
    env_h = resolve_envelope(healthy, surfaces, lims)
    env_f = resolve_envelope(failed_fraction, surfaces, lims)
    assert env_h is not None and env_f is not None
    bad = failure.effectiveness < 1
    return np.where(bad, env_f[0], env_h[0]), np.where(bad, env_f[1], env_h[1])


#: A back-end answer may leave a surface this fraction of its travel outside its limits
#: (solver tolerance); :func:`_polish` then moves it exactly inside.
POLISH_RTOL = 1e-5


def _limit_rows(live_idx: np.ndarray, n: int, env: tuple[np.ndarray, np.ndarray],
               lims: tuple[np.ndarray, np.ndarray]) -> tuple[list[np.ndarray], list[float]]:
    """The linear worst-case rows ``G x <= h`` of the limits, for ``x = [P; N]`` (H = P − N).

    Surface ``p`` (position in ``live_idx``) has the entries ``(p, j)`` of ``H_live`` at index
    ``j·a + p``; its largest deflection over the command box ``[c_lo, c_hi]`` is
    ``P c_hi − N c_lo`` (≤ upper limit) and its smallest ``P c_lo − N c_hi`` (≥ lower limit).
    Rows are scaled by the largest command bound.  Shared by the constrained and the robust
    reconfiguration.
    """
    clo, chi = env
    lo, hi = lims
    a = live_idx.size
    nv = a * n
    scale = max(float(np.abs(np.concatenate([clo, chi])).max()), 1.0)
    rows, rhs = [], []
    for p, i in enumerate(live_idx):
        idx = np.arange(n) * a + p
        if np.isfinite(hi[i]):
            r = np.zeros(2 * nv)
            r[idx], r[nv + idx] = chi, -clo
            rows.append(r / scale)
            rhs.append(hi[i] / scale)
        if np.isfinite(lo[i]):
            r = np.zeros(2 * nv)
            r[idx], r[nv + idx] = -clo, chi               # −(P c_lo − N c_hi) ≤ −lo
            rows.append(r / scale)
            rhs.append(-lo[i] / scale)
    return rows, rhs


def _polish(H: np.ndarray, env: tuple[np.ndarray, np.ndarray],
            lims: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Move a solver's answer inside the limits (a solver-tolerance repair; to rounding: a
    row can end one ulp past its limit, well inside the 1e-9 deg and ``rtol`` of the checks).

    Row by row (all rows at once: they are independent): on a side whose limit is 0
    (spoilers 0..55) the entries that push past it are zeroed; on a side with a non-zero
    limit the row is scaled by ``limit / worst``.  When the envelope contains 0 each step
    only moves the row's extremes toward 0, so the result is inside the limits.  Two
    passes; in each, after the upper side is repaired the lower extreme is measured again
    (a scaling by ``hi/dmax`` may leave ``dmax`` above ``hi`` by one rounding, so the
    lower side is always checked too).
    """
    H = np.array(H, dtype=float)
    clo, chi = (np.asarray(v, dtype=float) for v in env)
    lo, hi = (np.asarray(v, dtype=float) for v in lims)
    for _ in range(2):
        dmax, dmin = box_extremes(H, (clo, chi))
        over = dmax > hi
        if over.any():
            zero = over & (hi <= 0)
            if zero.any():
                H[(np.maximum(H * clo, H * chi) > 0) & zero[:, None]] = 0.0
            scale = over & (hi > 0)
            H[scale] *= (hi[scale] / dmax[scale])[:, None]
            dmin = np.where(over, box_extremes(H, (clo, chi))[1], dmin)
        under = dmin < lo
        if under.any():
            zero = under & (lo >= 0)
            if zero.any():
                H[(np.minimum(H * clo, H * chi) < 0) & zero[:, None]] = 0.0
            scale = under & (lo < 0)
            H[scale] *= (lo[scale] / dmin[scale])[:, None]
    return H


def _weights(weights: object, m: int) -> np.ndarray:
    if weights is None:
        return np.ones(m)
    w = finite_vector(weights, "weights", error=ReconfigurationError, size=m)
    if np.any(w < 0):
        k = int(np.argmax(w < 0))
        raise ReconfigurationError(f"weights[{k}] is {w[k]:g}; expected one weight >= 0 per row "
                                   f"of B ({m} rows)")
    return w


def _solve_qp(P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray, lb: np.ndarray,
              solver: str | None, accept: Any) -> tuple[np.ndarray | None, str, int | None, str]:
    """Solve ``min ½xᵀPx + qᵀx, Gx ≤ h, x ≥ lb`` with qpsolvers.

    ``solver=None`` tries :data:`DEFAULT_SOLVERS` in order and falls back to
    the next back-end when one reports failure or ``accept(x)`` is False
    (the exact limit check).
    """
    import qpsolvers
    import scipy.sparse as sp

    avail = qpsolvers.available_solvers
    if solver is None:
        # active-set DAQP is fastest and most accurate on small QPs; with hundreds of
        # variables (half of them at a bound) Clarabel's interior point wins (benchmark)
        pref = DEFAULT_SOLVERS if q.size <= ACTIVE_SET_MAX_VARIABLES else DEFAULT_SOLVERS[::-1]
        order = [s for s in pref if s in avail]
        if not order:
            raise ReconfigurationError(f"no QP back-end among {DEFAULT_SOLVERS} is installed; "
                                       "install one with `pip install daqp` or `pip install "
                                       f"clarabel` (installed: {avail})")
    else:
        if str(solver) not in avail:
            raise ReconfigurationError(f"solver {solver!r} is not an installed qpsolvers back-end; "
                                       f"installed: {', '.join(avail)}")
        order = [str(solver)]
    attempts: list[tuple[str, dict[str, Any]]] = []
    for s in order:
        if s == "clarabel":
            # tighter than Clarabel's 1e-8 defaults: ε² is the objective minus ‖WB‖², so a
            # small ε needs a small absolute gap; retried at the defaults if not "Solved"
            attempts.append((s, {"tol_feas": 1e-10, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10}))
        attempts.append((s, {}))
    tried = []
    for n_try, (chosen, kw) in enumerate(attempts):
        last = n_try == len(attempts) - 1
        if chosen in ("clarabel", "osqp", "scs", "ecos", "piqp", "proxqp", "highs"):
            # sparse back-ends: pass CSC matrices (qpsolvers warns on dense ones)
            problem = qpsolvers.Problem(sp.csc_matrix(P), q, sp.csc_matrix(G) if G.size else None,
                                        h if h.size else None, lb=lb)
        else:
            problem = qpsolvers.Problem(P, q, G if G.size else None, h if h.size else None, lb=lb)
        with warnings.catch_warnings(record=True) as caught:
            # back-ends report "infeasible"/"almost solved" as warnings; we report them in the
            # status or the error message instead
            warnings.simplefilter("always")
            sol = qpsolvers.solve_problem(problem, solver=chosen, **kw)
        notes = "; ".join(str(w.message) for w in caught)
        extras = getattr(sol, "extras", {}) or {}
        iters = None
        info = extras.get("info")
        if info is not None and hasattr(info, "iterations"):
            iters = int(info.iterations)
        if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
            if accept(sol.x):
                return sol.x, chosen, iters, "optimal"
            if last:  # rows are scaled back inside the limits afterwards: not the optimum
                return sol.x, chosen, iters, ("near-optimal: the back-end's answer was outside "
                                              "the limits by more than its tolerance and was "
                                              "scaled back inside")
            tried.append(f"{chosen}: outside the limits by more than its tolerance")
        elif not kw:
            tried.append(f"{chosen}: no solution" + (f" ({notes})" if notes else ""))
    return None, order[-1], None, "; ".join(tried)


def reconfigure_within_limits(
    model: Aircraft | np.ndarray | Sequence[Sequence[float]],
    failed: object,
    *,
    envelope: object = 1.0,
    limits: tuple[object, object] | None = None,
    weights: Sequence[float] | np.ndarray | None = None,
    solver: str | None = None,
    regularization: float = 1e-9,
) -> ConstrainedReconfiguration:
    """The law of least error whose surfaces stay inside their limits for every command.

    Parameters
    ----------
    model : Aircraft or array_like, shape (m, n)
        The aircraft, or a bare effectiveness matrix ``B`` (then ``limits`` is needed).
    failed : names, indices, mapping or effectiveness vector
        See :func:`aeroftc.parse_failures`.
    envelope : float, (lower, upper) or mapping, default 1.0
        The pilot command box (see :func:`aeroftc.reconfiguration.resolve_envelope`):
        a fraction of every channel's own limits, an explicit box, or
        ``{channel: (lo, hi)}``.  :func:`failure_envelope` builds the box "failed
        channel over its limits, healthy channels scaled".  Must be bounded.
    limits : (lower, upper), optional
        Surface limits (deg) for a bare ``B``; an Aircraft carries its own.
        ``±inf`` means no limit on that side.
    weights : array_like, shape (m,), optional
        Row weights ``W = diag(weights)`` of the error ``‖W(B − B_f H)‖_F``.
    solver : str, optional
        qpsolvers back-end; default DAQP (active set) for up to 200 QP variables
        (``2 n²``, 8 surfaces: 112), Clarabel (interior point) above, each
        falling back to the other.
    regularization : float, default 1e-9
        Relative ridge ``ρ / ‖W B_f‖₂²`` that makes the optimum unique.  It moves
        the squared error by at most ``ρ ‖H‖_F²``.

    Returns
    -------
    ConstrainedReconfiguration

    Raises
    ------
    ReconfigurationError
        No limits, an unbounded envelope, a surface whose limits exclude 0
        (every linear law sends the zero command to 0), a failure that leaves
        no effective surface, or a back-end that fails.

    Examples
    --------
    >>> import aeroftc
    >>> ac = aeroftc.airliner()
    >>> env = aeroftc.failure_envelope(ac, "stabilizer", 0.25)
    >>> law = aeroftc.reconfigure_within_limits(ac, "stabilizer", envelope=env)
    >>> law.within_limits, law.status
    (True, 'optimal')
    """
    name, surfaces, B, failure, lims = resolve_problem(model, failed, limits)
    m, n = B.shape
    if lims is None:
        raise ReconfigurationError("reconfigure_within_limits needs surface limits; pass "
                                   "limits=(lower, upper) in deg with a bare B")
    env = resolve_envelope(envelope, surfaces, lims)
    assert env is not None
    clo, chi = env
    if not (np.all(np.isfinite(clo)) and np.all(np.isfinite(chi))):
        k = int(np.argmax(~(np.isfinite(clo) & np.isfinite(chi))))
        raise ReconfigurationError(
            f"the envelope of channel {surfaces[k]!r} is [{clo[k]:g}, {chi[k]:g}]: unbounded "
            "(the surface has no limit there); give an explicit bounded envelope, e.g. "
            f"envelope={{'{surfaces[k]}': (-20, 20)}}")
    W = _weights(weights, m)
    reg = real_number(regularization, "regularization", error=ReconfigurationError,
                      finite=False)
    if not (np.isfinite(reg) and reg >= 0):
        raise ReconfigurationError(f"regularization is {regularization!r}; expected a number >= 0")
    lo, hi = lims
    live = ~failure.lost
    live_idx = np.flatnonzero(live)
    # (limits that exclude 0 are refused by resolve_problem: a linear law sends u = 0 to 0)
    Bf = B * failure.effectiveness
    M = W[:, None] * Bf[:, live_idx]                      # m × a
    a = live_idx.size
    smax = float(np.linalg.norm(M, 2)) if M.size else 0.0
    if a == 0 or smax == 0.0:
        raise ReconfigurationError(
            "badly posed: the healthy surfaces have no effectiveness (W B_f = 0), so no law can "
            "cover the envelope; check the failure set and the weights")
    WB = W[:, None] * B
    nv = a * n                                           # entries of H_live, column-major
    MtM = M.T @ M
    G = np.kron(np.eye(n), MtM)
    g = (M.T @ WB).reshape(-1, order="F")
    rho = reg * smax**2
    I_nv = np.eye(nv)
    Q = np.block([[G + rho * I_nv, -G], [-G, G + rho * I_nv]])
    q = np.concatenate([-g, g])
    rows, rhs = _limit_rows(live_idx, n, env, lims)
    Gi = np.array(rows) if rows else np.zeros((0, 2 * nv))
    hv = np.array(rhs) if rhs else np.zeros(0)
    def to_H(x: np.ndarray) -> np.ndarray:
        Hl = (x[:nv] - x[nv:]).reshape((a, n), order="F")
        Hl[np.abs(Hl) < 1e-13 * max(1.0, float(np.abs(Hl).max()))] = 0.0
        H = np.zeros((n, n))
        H[live_idx] = Hl
        return _polish(H, env, lims)

    def accept(x: np.ndarray) -> bool:
        # The polished law is inside by construction when the envelope contains 0; reject a
        # back-end answer that needed more than a solver-tolerance repair.
        Hr = (x[:nv] - x[nv:]).reshape((a, n), order="F")
        H = np.zeros((n, n))
        H[live_idx] = Hr
        wc = worst_case_deflection(H, env, lims)
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        return bool(np.all(wc.excess_deg <= POLISH_RTOL * span))

    x, chosen, iters, detail = _solve_qp(Q, q, Gi, hv, np.zeros(2 * nv), solver, accept)
    if x is None:
        raise ReconfigurationError(
            f"the QP back-end found no admissible law ({detail}); the envelope may be "
            "one the healthy surfaces cannot cover — try a smaller envelope or another solver")
    H = to_H(x)
    K = H - np.eye(n)
    K[failure.lost, :] = 0.0
    wc = worst_case_deflection(H, env, lims, rtol=1e-7)
    status = detail
    if not wc.within_limits:
        k = int(np.argmax(wc.excess_deg))
        raise ReconfigurationError(
            f"the QP back-end {chosen!r} returned a law that leaves surface {surfaces[k]!r} "
            f"{wc.excess_deg[k]:.3g} deg outside its limits (solver tolerance); try another "
            "solver, e.g. solver='clarabel' or 'daqp'")
    return ConstrainedReconfiguration(
        model=name, surfaces=surfaces, failure=failure, H=H, K=K,
        mu=float(np.linalg.norm(K)), eps=float(np.linalg.norm(B - Bf @ H)),
        weighted_eps=float(np.linalg.norm(W[:, None] * (B - Bf @ H))), worst_case=wc,
        envelope=(clo.copy(), chi.copy()), limits=(lo.copy(), hi.copy()), weights=W,
        solver=chosen, status=status, iterations=iters)
