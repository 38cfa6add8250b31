"""Reconfiguration laws over several flight conditions: one robust law, and a scheduled one.

A reconfiguration law (paper 1, Kulchak, Kosyanchuk, Zybin 2018, eqs. 3–6:
``u_p = H u`` with ``B_f H ≈ B``) is designed at one flight condition, but the
effectiveness ``B`` moves with the dynamic pressure and the linear model's limits
move with the trim.  For models ``i = 1..N`` (one per condition) with the same
surfaces and the same failure ``F``,

.. math::  \\min_{H} \\max_i \\|W(B_i − B_{f,i} H)\\|_F
           \\quad\\text{s.t.}\\quad  lo_{i,k} \\le (H u)_k \\le hi_{i,k}
           \\;\\; \\forall i, k, \\; \\forall u \\in [c_{lo,i}, c_{hi,i}]

is convex: the objective is a maximum of norms of affine maps of ``H`` and,
with ``H = P − N`` (``P, N ≥ 0``), the worst case of every surface over every
model's command box is the linear bound of :mod:`aeroftc.constrained` (tight
at ``P = H⁺, N = H⁻``, so the admissible set is exactly the projection of a
polyhedron).  With an epigraph variable ``t`` it is a second-order-cone
programme,

.. math::  \\min t \\;\\text{s.t.}\\; (t, \\operatorname{vec} W(B_i − B_{f,i}(P − N)))
           \\in \\mathcal{Q}, \\; \\text{limit rows} \\ge 0, \\; P, N \\ge 0,

solved by Clarabel (the interior-point back-end :mod:`aeroftc.constrained`
already uses through qpsolvers; qpsolvers poses QPs only, so the cone
programme goes to Clarabel directly).  A ridge ``ρ (‖P‖² + ‖N‖²)/2`` with
``ρ = regularization · ‖B‖_F`` picks one optimum.  The answer is then checked
against every model by the exact box worst case
(:func:`aeroftc.worst_case_deflection`), independently of the solver.

A *scheduled* law is the per-condition optimum
(:func:`aeroftc.reconfigure_within_limits`) at the conditions of a grid,
interpolated (bilinearly in altitude and speed) between them.  When the limits
and the command box are the same at every condition, an interpolated law is a
convex combination of admissible laws and therefore admissible (the admissible
set is convex); when they move with the condition it need not be, which is
why :meth:`ScheduledLaw.check` evaluates it off the grid.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._results import result
from ._validation import describe, real_array, real_number
from .constrained import (
    POLISH_RTOL,
    ConstrainedReconfiguration,
    _limit_rows,
    _polish,
    _weights,
    reconfigure_within_limits,
)
from .errors import ModelError, ReconfigurationError, type_error
from .failures import Failure
from .model import Aircraft
from .reconfiguration import (
    WorstCase,
    reconfigure,
    resolve_envelope,
    resolve_problem,
    worst_case_deflection,
)

__all__ = [
    "RobustReconfiguration",
    "LawComparison",
    "ScheduledLaw",
    "ScheduleCheck",
    "reconfigure_robust",
    "compare_laws",
    "schedule_law",
]


@result
@dataclass(frozen=True)
class RobustReconfiguration(ConstrainedReconfiguration):
    """Result of :func:`reconfigure_robust`: one law ``H`` for every model.

    A :class:`aeroftc.ConstrainedReconfiguration` (so it is used wherever a
    constrained law is), whose single-model fields describe the *worst* model:
    ``eps`` and ``weighted_eps`` are the largest errors over the models, and
    ``worst_case``, ``envelope``, ``limits`` are those of the model with the
    largest needed/available deflection ratio.

    Extra attributes
    ----------------
    models : tuple of str
        Names of the models (conditions), in the order given.
    eps_per_model : ndarray, shape (N,)
        ``‖B_i − B_f,i H‖_F`` at each model.
    weighted_eps_per_model : ndarray, shape (N,)
    worst_cases : tuple of WorstCase
        Exact worst case of every surface at each model (its own limits and box).
    """

    models: tuple[str, ...] = ()
    eps_per_model: np.ndarray = field(default_factory=lambda: np.zeros(0))
    weighted_eps_per_model: np.ndarray = field(default_factory=lambda: np.zeros(0))
    worst_cases: tuple[WorstCase, ...] = ()

    @property
    def within_limits(self) -> bool:
        """Every surface inside its limits for every command, at every model."""
        return all(wc.within_limits for wc in self.worst_cases)

    def __repr__(self) -> str:
        return (f"RobustReconfiguration(failed={self.failure.label()!r}, models={len(self.models)},"
                f" eps_max={self.eps:.4g}, within_limits={self.within_limits}, "
                f"status={self.status!r})")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (the constrained law's keys plus the per-model ones)."""
        d = super().to_dict()
        d.update({
            "models": list(self.models),
            "failed": list(self.failure.failed),
            "eps_per_model": self.eps_per_model.tolist(),
            "weighted_eps_per_model": self.weighted_eps_per_model.tolist(),
            "within_limits": self.within_limits,
            "worst_case_ratio_per_model": [
                wc.worst_ratio if math.isfinite(wc.worst_ratio) else None
                for wc in self.worst_cases],
        })
        return d


def _resolve_models(models: Sequence[Aircraft], failed: object, envelope: object,
                    ) -> tuple[Failure, list[np.ndarray], list[tuple[np.ndarray, np.ndarray]],
                               list[tuple[np.ndarray, np.ndarray]]]:
    if isinstance(models, Aircraft) or not isinstance(models, Sequence) or not models:
        raise ReconfigurationError(
            f"models must be a non-empty sequence of aeroftc Aircraft (one per flight "
            f"condition); got {type(models).__name__}")
    Bs: list[np.ndarray] = []
    envs: list[tuple[np.ndarray, np.ndarray]] = []
    lims_all: list[tuple[np.ndarray, np.ndarray]] = []
    failure = None
    surfaces0 = None
    for k, mdl in enumerate(models):
        if not isinstance(mdl, Aircraft):
            raise ReconfigurationError(f"models[{k}] is a {type(mdl).__name__}; expected an "
                                       "aeroftc Aircraft")
        if surfaces0 is not None and tuple(mdl.surfaces) != tuple(surfaces0):
            raise ReconfigurationError(
                f"models[{k}] ({mdl.name!r}) has surfaces {', '.join(mdl.surfaces)}; models[0] "
                f"has {', '.join(surfaces0)}: one law needs the same surfaces in the same order")
        _, surfaces, B, fl, lims = resolve_problem(mdl, failed)
        if surfaces0 is None:
            surfaces0, failure = surfaces, fl
        if Bs and B.shape[0] != Bs[0].shape[0]:
            raise ReconfigurationError(f"models[{k}] has {B.shape[0]} rows in B; models[0] has "
                                       f"{Bs[0].shape[0]}")
        assert lims is not None
        env = resolve_envelope(envelope, surfaces, lims)
        assert env is not None
        if not (np.all(np.isfinite(env[0])) and np.all(np.isfinite(env[1]))):
            j = int(np.argmax(~(np.isfinite(env[0]) & np.isfinite(env[1]))))
            raise ReconfigurationError(
                f"models[{k}]: the envelope of channel {surfaces[j]!r} is unbounded (the "
                "surface has no limit there); give an explicit bounded envelope")
        Bs.append(B)
        envs.append(env)
        lims_all.append(lims)
    assert failure is not None
    return failure, Bs, envs, lims_all


def _check_flag(value: object, name: str) -> None:
    if not isinstance(value, bool | np.bool_):
        raise type_error(ReconfigurationError)(f"{name} is {describe(value)}; expected True or "
                                               "False")


def reconfigure_robust(
    models: Sequence[Aircraft],
    failed: object,
    *,
    envelope: object = 1.0,
    weights: Sequence[float] | np.ndarray | None = None,
    relative: bool = False,
    regularization: float = 1e-9,
) -> RobustReconfiguration:
    """One reconfiguration law of least worst-case error, inside the limits at every model.

    Minimises ``max_i ‖W(B_i − B_f,i H)‖_F`` (paper 1's error, eq. 15, at each
    condition) subject to every surface staying inside its limits, at every
    model, for every pilot command in the envelope (see the module docstring).

    Parameters
    ----------
    models : sequence of Aircraft
        One linear model per flight condition, with the same surfaces (names,
        order) and the same number of rows in ``B``; each carries its own limits.
    failed : failure specification
        As :func:`aeroftc.parse_failures` (the same failure at every model).
    envelope : float, (lower, upper) or mapping, default 1.0
        The pilot command box, resolved at each model against that model's
        limits (:func:`aeroftc.reconfiguration.resolve_envelope`); e.g. the box
        of :func:`aeroftc.failure_envelope`.
    weights : array_like, shape (m,), optional
        Row weights ``W`` of the error (the same at every model).
    relative : bool, default False
        Minimise ``max_i ‖W(B_i − B_f,i H)‖_F / ‖W B_i‖_F`` instead: the error
        relative to each condition's own effectiveness (otherwise the condition
        of highest dynamic pressure, with the largest ``B``, dominates).
    regularization : float, default 1e-9
        Relative ridge that picks one optimum (see the module docstring).

    Returns
    -------
    RobustReconfiguration

    Raises
    ------
    ReconfigurationError
        Models that disagree on the surfaces, an unbounded envelope, no
        effective surface left, or a solver that fails.

    Examples
    --------
    >>> import aeroftc
    >>> from aeroftc.envelope import scaled_airliner
    >>> ms = [scaled_airliner(10000, 0.4), scaled_airliner(30000, 0.8)]
    >>> env = aeroftc.failure_envelope(ms[0], "stabilizer", 0.25)
    >>> law = aeroftc.reconfigure_robust(ms, "stabilizer", envelope=env)
    >>> law.within_limits, law.status
    (True, 'optimal')
    """
    import clarabel
    import scipy.sparse as sp

    failure, Bs, envs, lims_all = _resolve_models(models, failed, envelope)
    m, n = Bs[0].shape
    W = _weights(weights, m)
    _check_flag(relative, "relative")
    reg = real_number(regularization, "regularization", error=ReconfigurationError, finite=False)
    if not (math.isfinite(reg) and reg >= 0):
        raise ReconfigurationError(f"regularization is {regularization!r}; expected a number >= 0")
    live_idx = np.flatnonzero(~failure.lost)
    a = live_idx.size
    f = failure.effectiveness
    Ms = [W[:, None] * (B * f)[:, live_idx] for B in Bs]
    cs = [1.0 / max(float(np.linalg.norm(W[:, None] * B)), 1e-300) if relative else 1.0
          for B in Bs]
    if a == 0 or max(float(np.linalg.norm(M)) for M in Ms) == 0.0:
        raise ReconfigurationError(
            "badly posed: the healthy surfaces have no effectiveness at any model (W B_f = 0); "
            "check the failure set and the weights")
    nv = a * n
    nx = 2 * nv + 1
    # -- cones: s = b − A x ------------------------------------------------------
    A_blocks: list[Any] = []
    b_blocks: list[np.ndarray] = []
    cones: list[Any] = []
    # linear rows: the worst-case limit rows of every distinct (envelope, limits) pair
    rows: list[np.ndarray] = []
    rhs: list[float] = []
    seen: set[bytes] = set()
    for env, lims in zip(envs, lims_all, strict=True):
        key = np.concatenate([env[0], env[1], lims[0], lims[1]]).tobytes()
        if key in seen:
            continue
        seen.add(key)
        r, h = _limit_rows(live_idx, n, env, lims)
        rows += r
        rhs += h
    if rows:
        G = np.hstack([np.array(rows), np.zeros((len(rows), 1))])
        A_blocks.append(sp.csc_matrix(G))
        b_blocks.append(np.array(rhs))
        cones.append(clarabel.NonnegativeConeT(len(rows)))
    # P, N >= 0
    A_blocks.append(sp.hstack([-sp.identity(2 * nv), sp.csc_matrix((2 * nv, 1))]).tocsc())
    b_blocks.append(np.zeros(2 * nv))
    cones.append(clarabel.NonnegativeConeT(2 * nv))
    # one second-order cone per model: (t, vec W(B_i − B_f,i (P − N)))
    for B, M, c in zip(Bs, Ms, cs, strict=True):
        KM = sp.kron(sp.identity(n), sp.csc_matrix(c * M))      # vec(M X) = (I ⊗ M) vec X
        top = sp.csc_matrix(([-1.0], ([0], [nx - 1])), shape=(1, nx))
        body = sp.hstack([KM, -KM, sp.csc_matrix((m * n, 1))])
        A_blocks.append(sp.vstack([top, body]).tocsc())
        b_blocks.append(np.concatenate([[0.0], (c * W[:, None] * B).reshape(-1, order="F")]))
        cones.append(clarabel.SecondOrderConeT(1 + m * n))
    A = sp.vstack(A_blocks).tocsc()
    b = np.concatenate(b_blocks)
    rho = reg * max(float(np.linalg.norm(B)) for B in Bs)
    P = sp.diags(np.concatenate([np.full(2 * nv, rho), [0.0]])).tocsc()
    q = np.zeros(nx)
    q[-1] = 1.0
    # tight tolerances first (the error is a small difference of large numbers); Clarabel's
    # defaults (1e-8) when the tight ones end "AlmostSolved"
    sol = None
    for tol in (1e-10, None):
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        if tol is not None:
            settings.tol_feas = settings.tol_gap_abs = settings.tol_gap_rel = tol
        attempt = clarabel.DefaultSolver(P, q, A, b, cones, settings).solve()
        if sol is None or str(attempt.status) == "Solved":
            sol = attempt
        if str(sol.status) == "Solved":
            break
    assert sol is not None
    status = str(sol.status)
    x = np.asarray(sol.x, dtype=float)
    if not ("Solved" in status and x.size == nx and np.all(np.isfinite(x))):
        raise ReconfigurationError(
            f"the cone-programme back-end (Clarabel) found no robust law (status {status}); "
            "the envelope may be one the healthy surfaces cannot cover at some model — try a "
            "smaller envelope")
    Hl = (x[:nv] - x[nv:2 * nv]).reshape((a, n), order="F")
    Hl[np.abs(Hl) < 1e-13 * max(1.0, float(np.abs(Hl).max()))] = 0.0
    H = np.zeros((n, n))
    H[live_idx] = Hl
    # solver-tolerance repair, model by model: each step only moves a row's extremes toward 0
    # (every envelope contains 0 here), so a repair for one model keeps the others inside
    span = [np.where(np.isfinite(lh[1] - lh[0]), lh[1] - lh[0], 1.0) for lh in lims_all]
    raw_excess = max(float(np.max(worst_case_deflection(H, e, lh).excess_deg / s))
                     for e, lh, s in zip(envs, lims_all, span, strict=True))
    for env, lims in zip(envs, lims_all, strict=True):
        if np.all(env[0] <= 0) and np.all(env[1] >= 0):
            H = _polish(H, env, lims)
    wcs = tuple(worst_case_deflection(H, e, lh, rtol=1e-7)
                for e, lh in zip(envs, lims_all, strict=True))
    bad = [k for k, wc in enumerate(wcs) if not wc.within_limits]
    if bad:
        k = bad[0]
        j = int(np.argmax(wcs[k].excess_deg))
        raise ReconfigurationError(
            f"the robust law leaves surface {failure.surfaces[j]!r} "
            f"{wcs[k].excess_deg[j]:.3g} deg outside its limits at models[{k}] (solver "
            "tolerance, or an envelope that does not contain 0); try a smaller envelope")
    status = "optimal" if raw_excess <= POLISH_RTOL else (
        "near-optimal: the back-end's answer was outside the limits by more than its "
        "tolerance and was scaled back inside")
    if status == "optimal" and str(sol.status) != "Solved":
        status = f"near-optimal: Clarabel reported {sol.status}"
    K = H - np.eye(n)
    K[failure.lost, :] = 0.0
    eps_i = np.array([float(np.linalg.norm(B - (B * f) @ H)) for B in Bs])
    weps_i = np.array([float(np.linalg.norm(W[:, None] * (B - (B * f) @ H))) for B in Bs])
    worst = int(np.argmax([wc.worst_ratio for wc in wcs]))
    for arr in (eps_i, weps_i):
        arr.setflags(write=False)
    names = tuple(mdl.name for mdl in models)
    return RobustReconfiguration(
        model=f"robust over {len(models)} models", surfaces=tuple(failure.surfaces),
        failure=failure, H=H, K=K, mu=float(np.linalg.norm(K)), eps=float(eps_i.max()),
        weighted_eps=float(weps_i.max()), worst_case=wcs[worst],
        envelope=(envs[worst][0].copy(), envs[worst][1].copy()),
        limits=(lims_all[worst][0].copy(), lims_all[worst][1].copy()), weights=W,
        solver="clarabel", status=status, iterations=int(sol.iterations),
        models=names, eps_per_model=eps_i, weighted_eps_per_model=weps_i, worst_cases=wcs)


# -- comparison: per-condition optimum, robust law, paper 1's law designed at one condition --

@result
@dataclass(frozen=True, eq=False)
class LawComparison:
    """Result of :func:`compare_laws`: three laws for one failure at each model.

    Attributes
    ----------
    models : tuple of str
    failed : tuple of str
    design_index : int
        The model at which paper 1's law was designed (e.g. cruise).
    optimum_eps : ndarray, shape (N,)
        Error of the per-condition optimum inside the limits
        (:func:`aeroftc.reconfigure_within_limits` at each model).
    robust_eps : ndarray, shape (N,)
        Error of the one robust law at each model.
    paper1_eps : ndarray, shape (N,)
        Error of paper 1's selected law (designed at ``design_index``) used at each model.
    paper1_ratio : ndarray, shape (N,)
        Its worst-case needed/available deflection ratio at each model (> 1: outside).
    paper1_within_limits : ndarray of bool, shape (N,)
    paper1_scaled_eps : ndarray, shape (N,)
        Error of paper 1's law made admissible at every model the simple way (each
        row scaled into the limits of every model, entries pushing past a limit of
        0 removed): one admissible law, so the robust law's worst error is never
        larger than this one's.
    robust_ratio : ndarray, shape (N,)
    robust : RobustReconfiguration
    """

    models: tuple[str, ...]
    failed: tuple[str, ...]
    design_index: int
    optimum_eps: np.ndarray
    robust_eps: np.ndarray
    paper1_eps: np.ndarray
    paper1_ratio: np.ndarray
    paper1_within_limits: np.ndarray
    paper1_scaled_eps: np.ndarray
    robust_ratio: np.ndarray
    robust: RobustReconfiguration

    def __repr__(self) -> str:
        return (f"LawComparison(failed={'+'.join(self.failed)!r}, models={len(self.models)}, "
                f"robust_worst={self.robust_eps.max():.4g}, "
                f"paper1_worst={self.paper1_eps.max():.4g})")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (non-finite ratios as ``None``)."""
        def fl(a: np.ndarray) -> list[float | None]:
            return [float(v) if math.isfinite(v) else None for v in a]

        return {"models": list(self.models), "failed": list(self.failed),
                "design_index": self.design_index, "optimum_eps": fl(self.optimum_eps),
                "robust_eps": fl(self.robust_eps), "paper1_eps": fl(self.paper1_eps),
                "paper1_ratio": fl(self.paper1_ratio),
                "paper1_within_limits": [bool(v) for v in self.paper1_within_limits],
                "paper1_scaled_eps": fl(self.paper1_scaled_eps),
                "robust_ratio": fl(self.robust_ratio)}


def compare_laws(
    models: Sequence[Aircraft],
    failed: object,
    *,
    envelope: object = 1.0,
    design_index: int = 0,
    weights: Sequence[float] | np.ndarray | None = None,
    relative: bool = False,
) -> LawComparison:
    """Per-condition optimum, one robust law, and paper 1's law designed at one condition.

    Paper 1's law is :func:`aeroftc.reconfigure`'s selected law (eq. 28, the
    first ``ξ`` with ``μ ≤ ‖B‖_F``) at ``models[design_index]`` (the last law of
    the family when none is admissible), used unchanged at every model; its
    worst case is evaluated over each model's own envelope and limits.
    """
    failure, Bs, envs, lims_all = _resolve_models(models, failed, envelope)
    _check_flag(relative, "relative")
    if isinstance(design_index, bool) or not isinstance(design_index, int | np.integer):
        raise type_error(ReconfigurationError)(f"design_index is {describe(design_index)}; "
                                               f"expected an integer 0..{len(models) - 1}")
    if not 0 <= int(design_index) < len(models):
        raise ReconfigurationError(f"design_index is {design_index!r}; expected 0..{len(models)-1}")
    rob = reconfigure_robust(models, failed, envelope=envelope, weights=weights,
                             relative=relative)
    f = failure.effectiveness
    opt = np.array([reconfigure_within_limits(mdl, failed, envelope=envelope,
                                              weights=weights).eps for mdl in models])
    rec = reconfigure(models[int(design_index)], failed)
    step = rec.selected if rec.selected is not None else rec.steps[-1]
    Hp = step.H
    p_eps = np.array([float(np.linalg.norm(B - (B * f) @ Hp)) for B in Bs])
    wcs = [worst_case_deflection(Hp, e, lh) for e, lh in zip(envs, lims_all, strict=True)]
    Hs = Hp.copy()
    for e, lh in zip(envs, lims_all, strict=True):
        Hs = _polish(Hs, e, lh)
    s_eps = np.array([float(np.linalg.norm(B - (B * f) @ Hs)) for B in Bs])
    return LawComparison(
        models=tuple(mdl.name for mdl in models), failed=failure.failed,
        design_index=int(design_index), optimum_eps=opt, robust_eps=rob.eps_per_model.copy(),
        paper1_eps=p_eps, paper1_ratio=np.array([wc.worst_ratio for wc in wcs]),
        paper1_within_limits=np.array([wc.within_limits for wc in wcs]),
        paper1_scaled_eps=s_eps,
        robust_ratio=np.array([wc.worst_ratio for wc in rob.worst_cases]), robust=rob)


# -- the scheduled law ------------------------------------------------------------------------

@result
@dataclass(frozen=True, eq=False)
class ScheduleCheck:
    """Result of :meth:`ScheduledLaw.check`: the interpolated law at conditions off the grid.

    Attributes
    ----------
    altitude_ft, speed : ndarray, shape (P,)
        The conditions checked.
    eps : ndarray, shape (P,)
        Error ``‖B − B_f H(h, v)‖_F`` of the interpolated law at each condition.
    optimum_eps : ndarray, shape (P,)
        Error of the per-condition optimum there (the best any admissible law does).
    ratio : ndarray, shape (P,)
        Worst-case needed/available deflection ratio of the interpolated law (exact).
    within_limits : ndarray of bool, shape (P,)
    """

    altitude_ft: np.ndarray
    speed: np.ndarray
    eps: np.ndarray
    optimum_eps: np.ndarray
    ratio: np.ndarray
    within_limits: np.ndarray

    @property
    def worst_ratio(self) -> float:
        """Largest worst-case ratio over the conditions checked."""
        return float(np.max(self.ratio))

    @property
    def worst_excess_eps(self) -> float:
        """Largest ``eps − optimum_eps``: what interpolation costs against re-designing there."""
        return float(np.max(self.eps - self.optimum_eps))

    def __repr__(self) -> str:
        return (f"ScheduleCheck(points={self.eps.size}, worst_ratio={self.worst_ratio:.4g}, "
                f"all_within_limits={bool(self.within_limits.all())}, "
                f"worst_excess_eps={self.worst_excess_eps:.3g})")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return {"altitude_ft": self.altitude_ft.tolist(), "speed": self.speed.tolist(),
                "eps": self.eps.tolist(), "optimum_eps": self.optimum_eps.tolist(),
                "ratio": [float(v) if math.isfinite(v) else None for v in self.ratio],
                "within_limits": [bool(v) for v in self.within_limits],
                "worst_ratio": self.worst_ratio if math.isfinite(self.worst_ratio) else None}


@result
@dataclass(frozen=True, eq=False)
class ScheduledLaw:
    """A reconfiguration law scheduled on altitude and speed (see :func:`schedule_law`).

    Attributes
    ----------
    altitude_ft, speed : ndarray
        The grid (ascending; one point on an axis means no interpolation along it).
    H : ndarray, shape (len(altitude_ft), len(speed), n, n)
        The per-condition optimum at every grid condition.
    eps : ndarray, shape (len(altitude_ft), len(speed))
        Its error at the grid conditions.
    failure : Failure
        The failure the laws compensate.
    envelope : object
        The envelope specification the laws were designed for.
    """

    altitude_ft: np.ndarray
    speed: np.ndarray
    H: np.ndarray
    eps: np.ndarray
    failure: Failure
    envelope: object = 1.0

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the failed surfaces."""
        return self.failure.failed

    def __repr__(self) -> str:
        return (f"ScheduledLaw(failed={'+'.join(self.failed)!r}, "
                f"grid={self.altitude_ft.size}x{self.speed.size})")

    def H_at(self, altitude_ft: float, speed: float) -> np.ndarray:  # noqa: N802 - paper symbol
        """The law at one condition: bilinear interpolation of the grid laws, entry by entry."""
        def weights(grid: np.ndarray, v: float, what: str) -> tuple[int, int, float]:
            if grid.size == 1:
                if not np.isclose(v, grid[0]):
                    raise ReconfigurationError(f"{what} {v:g} is off the schedule's single point "
                                               f"{grid[0]:g}")
                return 0, 0, 0.0
            if not grid[0] - 1e-9 <= v <= grid[-1] + 1e-9:
                raise ReconfigurationError(f"{what} {v:g} is outside the schedule "
                                           f"[{grid[0]:g}, {grid[-1]:g}]; no extrapolation")
            k = int(np.clip(np.searchsorted(grid, v) - 1, 0, grid.size - 2))
            return k, k + 1, float((v - grid[k]) / (grid[k + 1] - grid[k]))

        i0, i1, ta = weights(self.altitude_ft, float(altitude_ft), "altitude")
        j0, j1, tm = weights(self.speed, float(speed), "speed")
        Hs = self.H
        return ((1 - ta) * ((1 - tm) * Hs[i0, j0] + tm * Hs[i0, j1])
                + ta * ((1 - tm) * Hs[i1, j0] + tm * Hs[i1, j1]))

    def check(self, provider: Callable[[float, float], Aircraft],
              points: Sequence[tuple[float, float]] | None = None) -> ScheduleCheck:
        """The interpolated law at conditions off the grid, for limits and error.

        ``points`` default: the midpoints of every grid cell (and of every grid
        segment along an axis with one point).  At each point the model comes
        from ``provider(altitude_ft, speed)``; the law's worst case is exact
        (:func:`aeroftc.worst_case_deflection`) and its error is compared with
        the per-condition optimum designed there.
        """
        if points is None:
            def mids(g: np.ndarray) -> np.ndarray:
                return g if g.size == 1 else 0.5 * (g[1:] + g[:-1])
            points = [(h, v) for h in mids(self.altitude_ft) for v in mids(self.speed)]
        hs, vs, eps, opt, ratio, inside = [], [], [], [], [], []
        for h, v in points:
            mdl = provider(float(h), float(v))
            f_vec = self.failure.effectiveness
            _, surfaces, B, failure, lims = resolve_problem(mdl, f_vec)
            env = resolve_envelope(self.envelope, surfaces, lims)
            assert env is not None and lims is not None
            H = self.H_at(h, v)
            wc = worst_case_deflection(H, env, lims, rtol=1e-7)
            hs.append(float(h))
            vs.append(float(v))
            eps.append(float(np.linalg.norm(B - (B * failure.effectiveness) @ H)))
            opt.append(reconfigure_within_limits(mdl, f_vec, envelope=self.envelope).eps)
            ratio.append(wc.worst_ratio)
            inside.append(wc.within_limits)
        return ScheduleCheck(altitude_ft=np.array(hs), speed=np.array(vs), eps=np.array(eps),
                             optimum_eps=np.array(opt), ratio=np.array(ratio),
                             within_limits=np.array(inside, dtype=bool))


def schedule_law(
    provider: Callable[[float, float], Aircraft],
    failed: object,
    *,
    altitude_ft: Sequence[float],
    speed: Sequence[float],
    envelope: object = 1.0,
    weights: Sequence[float] | np.ndarray | None = None,
) -> ScheduledLaw:
    """The per-condition optimum on a grid of conditions, to be interpolated between them.

    Parameters
    ----------
    provider : callable(altitude_ft, speed) -> Aircraft
        The model at a condition (speed: Mach number or KCAS, as the provider
        reads it), e.g. :func:`aeroftc.envelope.scaled_airliner`.
    failed : failure specification
    altitude_ft, speed : sequence of float
        Ascending grid values.
    envelope, weights
        As :func:`aeroftc.reconfigure_within_limits`, at every condition.

    Raises
    ------
    ModelError
        A grid condition has no model (e.g. it cannot be trimmed): a schedule
        needs a law at every grid point.
    """
    if not callable(provider):
        raise type_error(ReconfigurationError)(f"provider is {describe(provider)} "
                                               f"({type(provider).__name__}); expected a "
                                               "callable (altitude_ft, speed) -> Aircraft, e.g. "
                                               "aeroftc.scaled_airliner")
    hs = real_array(altitude_ft, "altitude_ft", error=ReconfigurationError).ravel()
    vs = real_array(speed, "speed", error=ReconfigurationError).ravel()
    for g, what in ((hs, "altitude_ft"), (vs, "speed")):
        if g.size == 0 or not np.all(np.isfinite(g)) or np.any(np.diff(g) <= 0):
            raise ReconfigurationError(f"{what} is {g.tolist()}; expected finite ascending values")
    Hs, eps = [], []
    failure: Failure | None = None
    for h in hs:
        row_H, row_e = [], []
        for v in vs:
            try:
                mdl = provider(float(h), float(v))
            except ModelError as exc:
                raise ModelError(f"the schedule needs a model at every grid condition; at "
                                 f"altitude {h:g} ft, speed {v:g}: {exc}") from None
            except Exception as exc:  # noqa: BLE001 - a user's provider that fails
                raise ReconfigurationError(f"the provider raised {type(exc).__name__} at "
                                           f"altitude {h:g} ft, speed {v:g}: {exc}; it must "
                                           "return an Aircraft (or raise ModelError)") from exc
            if not isinstance(mdl, Aircraft):
                raise type_error(ReconfigurationError)(
                    f"the provider returned {describe(mdl)} ({type(mdl).__name__}) at altitude "
                    f"{h:g} ft, speed {v:g}; expected an aeroftc.Aircraft")
            law = reconfigure_within_limits(mdl, failed, envelope=envelope, weights=weights)
            failure = law.failure
            row_H.append(law.H)
            row_e.append(law.eps)
        Hs.append(row_H)
        eps.append(row_e)
    assert failure is not None
    return ScheduledLaw(altitude_ft=hs, speed=vs, H=np.array(Hs), eps=np.array(eps),
                        failure=failure, envelope=envelope)
