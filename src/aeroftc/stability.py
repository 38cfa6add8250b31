"""Stability of a multi-loop system by frequency methods (paper 2) — and the ground truth.

Every function takes a :class:`aeroftc.loop.Loop` (negative feedback
``u = −K y``, broken at the plant inputs: ``L = diag(k e^{−sτ}) K P``; paper 2's
``W^u = −L``).  The methods of paper 2, section 1:

1. :func:`return_difference` — all control signals opened: ``det(I + L(jω))``
   (paper 2's ``det(E − W^u)``, eqs. 3–4) and ``W_pc = 1 − det(I + L)`` (eq. 6),
   with the generalised Nyquist verdict ``Z = P − N`` (``P`` open-loop poles in
   the right half plane / outside the unit circle, ``N`` counter-clockwise
   encirclements of the origin by ``det(I + L)`` along the Nyquist contour,
   indented to the right of open-loop poles on the imaginary axis).
2. :func:`loop_margins` — one loop opened, the others closed (eqs. 7, 9–12):
   ``l_i = L_ii − L_io (I + L_oo)⁻¹ L_oi`` (paper 2's ``W_pc = −l_i``) with its
   classical gain, phase and delay margins, every crossing (like MATLAB
   ``allmargin``) and its own Nyquist count.
3. :func:`characteristic_loci` — eigenvalues ``λ_i(L(jω))`` (eq. 13; paper 2
   plots ``λ_i(W^u) = −λ_i(L)`` against +1), tracked continuously.
4. :func:`output_cut` — the loop cut at the plant outputs, ``P K`` (paper 2's
   ``W^y = W D``): the same non-zero eigenvalues plus ``p − m`` zeros.
5. :func:`closed_loop_poles` — the ground truth, exactly in state space.

Frequency grids are chosen automatically from the magnitudes of the open- and
closed-loop poles and refined adaptively until ``det(I + L)``, every
``det(I + L_oo)`` and every ``l_i`` change by less than 0.2 rad in phase and
0.35 in log-magnitude between neighbouring points, so no crossing or
encirclement is missed; crossings are then located by bisection to machine
precision.  A user grid is accepted: results are evaluated on it too and a
warning is added when it is too coarse to show what the refined grid shows.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from . import _stability as _st
from ._results import no_axes, result
from ._stability import Classification
from ._validation import describe, real_array
from .errors import LoopError, type_error
from .loop import DEFAULT_PADE_ORDER, Loop

if TYPE_CHECKING:  # annotations of .plot only: matplotlib is imported on use
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "closed_loop_poles",
    "is_stable",
    "classify",
    "Classification",
    "loop_margins",
    "return_difference",
    "characteristic_loci",
    "output_cut",
    "ChannelMargins",
    "LoopMargins",
    "ReturnDifference",
    "CharacteristicLoci",
    "OutputCut",
    "METHODS",
]

#: Names accepted by :func:`is_stable`.
METHODS = ("poles", "return_difference", "loop_at_a_time", "characteristic_loci",
           "output_cut")

_PHASE_STEP = 0.2  # rad: largest phase change of a monitored function between grid points
_LOGMAG_STEP = 0.35  # largest change of ln|f| between grid points
_L_FLOOR = 1e-3  # the grid is refined for l_i only where |l_i| >= this
#: phase crossings of l_i are searched where |l_i| >= this (a gain margin up to 1e6, 120 dB;
#: beyond, reported as inf): it was _L_FLOOR, so a loop with GM above 1000 (60 dB) had GM inf
_L_CROSS_FLOOR = 1e-6
_MAX_ROUNDS = 22  # refinement rounds (each halves the offending intervals)
_MAX_POINTS = 400_000


def _check_loop(loop: object) -> Loop:
    if not isinstance(loop, Loop):
        raise LoopError(f"expected an aeroftc Loop; got {type(loop).__name__} — build one with "
                        "aeroftc.Loop(plant, controller)")
    return loop


def closed_loop_poles(loop: Loop, *, pade_order: int | None = None) -> np.ndarray:
    """Poles of the closed loop, computed exactly in state space (the ground truth).

    With the open loop ``L = (A, B, C, D)`` (:meth:`Loop.state_space`) and
    ``u = −L u``, the closed-loop matrix is ``A − B (I + D)⁻¹ C``.  Continuous
    delays are replaced by Padé approximations of order ``pade_order``
    (default :data:`aeroftc.loop.DEFAULT_PADE_ORDER` = 8); discrete loops are
    exact (whole-sample delays as ``z^{−k}``, fractional ones by the modified
    z-transform).  s-plane poles, or z-plane poles for a discrete loop.

    Examples
    --------
    >>> import control
    >>> loop = Loop(control.tf([1.0], [1.0, -1.0]), 3.0)   # 3/(s − 1), u = −3 y
    >>> closed_loop_poles(loop).real.round(12)
    array([-2.])
    """
    _check_loop(loop)
    order = DEFAULT_PADE_ORDER if pade_order is None else pade_order
    out, _ = _closed_loop(loop, order)
    return out.copy()


def _closed_loop(loop: Loop, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop poles and their numerical uncertainty (cached)."""
    key = f"clp{order}"
    if key in loop._cache:
        return loop._cache[key], loop._cache[key + "r"]
    L = loop.state_space(pade_order=order)
    if L.n_states == 0:
        out, rad = np.zeros(0, dtype=complex), np.zeros(0)
    else:
        M = np.eye(L.n_inputs) + L.D
        cond = np.linalg.cond(M)
        if not np.isfinite(cond) or cond > 1e14:
            raise LoopError(f"I + D is singular (condition number {cond:.3g}): the loop is not "
                            "well posed (an algebraic loop without a solution); change the gains "
                            "or the feedthrough of the plant or controller")
        with np.errstate(all="ignore"):
            Acl = L.A - L.B @ np.linalg.solve(M, L.C)
        if not np.isfinite(Acl).all():
            raise LoopError("the closed-loop state matrix overflows (infinite or NaN entries): "
                            "the gains or the model coefficients are too large for double "
                            f"precision (gains {loop.gains.tolist()}); check their units")
        out, rad = _st.eigenvalues(Acl)
    loop._cache[key], loop._cache[key + "r"] = out, rad
    return out, rad


def _open_loop(loop: Loop) -> tuple[np.ndarray, np.ndarray]:
    """Open-loop poles (plant and controller) and their numerical uncertainty (cached)."""
    if "olp" in loop._cache:
        return loop._cache["olp"]
    parts = [_st.eigenvalues(sys.A) for sys in (loop._plant_eff, loop._controller)
             if sys.n_states]
    if parts:
        res = (np.concatenate([p for p, _ in parts]), np.concatenate([r for _, r in parts]))
    else:
        res = (np.zeros(0, dtype=complex), np.zeros(0))
    loop._cache["olp"] = res
    return res


def _pole_classification(loop: Loop, pade_order: int | None = None) -> Classification:
    """The shared classification of the closed-loop poles.

    With continuous delays and the default Padé order, the verdict is checked against
    Padé order ``DEFAULT_PADE_ORDER + 4``: when the two disagree the ground truth depends
    on the approximation (huge delays, poles near the boundary), and the result is
    "marginal", flagged ``uncertain``, with the two distances' difference as radius.
    """
    order = DEFAULT_PADE_ORDER if pade_order is None else pade_order
    p, r = _closed_loop(loop, order)
    c = _st.classify(p, loop.is_discrete, radius=r)
    if pade_order is None and not loop.is_discrete and np.any(loop.delay > 0):
        p2, r2 = _closed_loop(loop, order + 4)
        c2 = _st.classify(p2, False, radius=r2)
        if c2.verdict != c.verdict:
            return Classification(_st.MARGINAL, c.distance, max(c.tolerance, c2.tolerance),
                                  0, max(c.n_marginal, c2.n_marginal, 1), True,
                                  abs(c.distance - c2.distance))
    return c


# ---------------------------------------------------------------------------
# the Nyquist contour (upper half, s-plane; discrete loops map z = e^{s T0})


@dataclass
class _Piece:
    kind: str  # "axis", "indent", "arc"
    fn: Callable[..., np.ndarray]  # of t (the lambdas bind their constants as defaults)
    t: np.ndarray
    # both set by _evaluate_piece before any use
    vals: np.ndarray = None  # type: ignore[assignment]  # monitored values (K, N)
    L: np.ndarray = None  # type: ignore[assignment]  # (m, m, N)
    w0: float = math.nan  # indent: the boundary point jω0 it goes around
    radius: float = 0.0  # indent: its radius
    quarter: bool = False  # indent: a quarter circle (at s = 0 or the Nyquist frequency)
    n_open: int = 0  # indent: marginal open-loop poles inside it (upper half incl. real)


@dataclass
class _Analysis:
    loop: Loop
    pieces: list[_Piece]
    s: np.ndarray  # all contour points in order
    kind: np.ndarray  # piece kind per point
    L: np.ndarray  # (m, m, N)
    det: np.ndarray  # det(I + L)
    sub_det: np.ndarray  # (m, N) det(I + L_oo) with channel i open
    l: np.ndarray  # noqa: E741 - (m, N) the loop-at-a-time transfer functions l_i
    open_unstable: int
    indented: tuple[complex, ...]  # indented open-loop poles (s-plane, upper half)
    warnings: list[str] = field(default_factory=list)
    w_max: float = math.inf
    open_class: Classification | None = None  # the open loop's poles, classified
    tol: float = _st.RTOL  # the shared marginal band (closed-loop pole scale)


def _characteristic_frequencies(loop: Loop) -> np.ndarray:
    mags: list[float] = []
    pol = loop.open_loop_poles()
    if loop.is_discrete:
        nz = pol[np.abs(pol) > 1e-12]
        mags += list(np.abs(np.log(nz.astype(complex))) / loop.dt)
        cl = closed_loop_poles(loop)
        cl = cl[np.abs(cl) > 1e-12]
        mags += list(np.abs(np.log(cl.astype(complex))) / loop.dt)
    else:
        mags += list(np.abs(pol))
        # closed-loop poles (with delays via Padé, whose extra poles only widen the range):
        # every closed-loop pole then lies inside the contour's arc of radius 1e3 x max
        mags += list(np.abs(closed_loop_poles(loop)))
        mags += [1.0 / t for t in loop.delay if t > 0]
    arr = np.array([x for x in mags if np.isfinite(x) and x > 1e-9])
    return arr if arr.size else np.array([1.0])


def _sub_loop_poles(loop: Loop) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop poles of every loop with one channel open (the poles of the l_i), with
    their uncertainty."""
    if loop.n_channels == 1:
        return np.zeros(0, dtype=complex), np.zeros(0)
    parts = [_closed_loop(loop.with_gains(0.0, channels=i), DEFAULT_PADE_ORDER)
             for i in range(loop.n_channels)]
    return np.concatenate([p for p, _ in parts]), np.concatenate([r for _, r in parts])


def _to_s(p: np.ndarray, loop: Loop) -> np.ndarray:
    """z-plane poles to s-plane points ``log(z)/T`` (z = 0 dropped); s-plane unchanged."""
    if not loop.is_discrete:
        return np.asarray(p, dtype=complex)
    p = np.asarray(p, dtype=complex)
    return np.log(p[np.abs(p) > 0]) / loop.dt


def _axis_poles(loop: Loop) -> list[tuple[float, float]]:
    """Poles on the stability boundary to indent around: (ω0 >= 0, spread) clusters.

    The open-loop poles on the boundary, and also those of the sub-loops with one channel
    open (a marginally stable sub-loop puts a pole of ``l_i`` on the contour): every pole
    the shared classification (:mod:`aeroftc._stability`) calls marginal, with its
    numerical uncertainty as the spread (a near-defective cluster is indented as a whole).
    """
    po, ro = _open_loop(loop)
    ps, rs = _sub_loop_poles(loop)
    pol, rad = np.concatenate([po, ps]), np.concatenate([ro, rs])
    cls_o, _ = _st.pole_classes(po, loop.is_discrete, radius=ro)
    cls_s, _ = _st.pole_classes(ps, loop.is_discrete, radius=rs)
    on = np.concatenate([cls_o, cls_s]) == 0
    if loop.is_discrete:
        w = np.abs(np.angle(pol[on])) / loop.dt
        spread = (np.abs(np.log(np.abs(pol[on]).astype(float) + 0j)) + rad[on]) / loop.dt
    else:
        w = np.abs(pol[on].imag)
        spread = np.abs(pol[on].real) + rad[on]
    out: list[tuple[float, float]] = []
    for wk, sk in sorted(zip(w.tolist(), np.real(spread).tolist(), strict=True)):
        if out and abs(wk - out[-1][0]) <= 1e-6 * max(1.0, wk) + 2 * max(sk, out[-1][1]):
            out[-1] = (out[-1][0], max(out[-1][1], sk, abs(wk - out[-1][0])))
        else:
            out.append((wk, sk))
    return out


def _monitor(loop: Loop, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
    """L, det(I+L), det(I+L_oo) per open channel, l_i per channel at points s."""
    L = loop.transfer_at(s)
    m = L.shape[0]
    Lt = np.moveaxis(L, 2, 0)  # (N, m, m)
    eye = np.eye(m)
    with np.errstate(all="ignore"):
        det = np.linalg.det(eye + Lt) if np.isfinite(Lt).all() else _safe_det(eye + Lt)
        sub = np.ones((m, s.size), dtype=complex)
        lval = np.empty((m, s.size), dtype=complex)
        if m == 1:
            lval[0] = Lt[:, 0, 0]
        else:
            for i in range(m):
                o = [k for k in range(m) if k != i]
                Loo = Lt[:, o][:, :, o]
                Mo = np.eye(m - 1) + Loo
                sub[i] = _safe_det(Mo)
                rhs = Lt[:, o, i][:, :, None]  # (N, m-1, 1)
                x = _safe_solve(Mo, rhs)
                lval[i] = Lt[:, i, i] - np.einsum("Nj,Nj->N", Lt[:, i, o], x[:, :, 0])
    return L, det, sub, lval


def _safe_det(M: np.ndarray) -> np.ndarray:
    ok = np.isfinite(M).all(axis=(1, 2))
    out = np.full(M.shape[0], complex(np.inf, np.nan))
    if ok.any():
        out[ok] = np.linalg.det(M[ok])
    return out


def _safe_solve(M: np.ndarray, r: np.ndarray) -> np.ndarray:
    out = np.full(r.shape, complex(np.inf, np.nan))
    ok = np.isfinite(M).all(axis=(1, 2)) & np.isfinite(r).all(axis=(1, 2))
    if ok.any():
        Mk, rk = M[ok], r[ok]
        det = np.abs(np.linalg.det(Mk))
        good = det > 0
        res = np.full(rk.shape, complex(np.inf, np.nan))
        if good.any():
            res[good] = np.linalg.solve(Mk[good], rk[good])
        out[ok] = res
    return out


def _bad_intervals(vals: np.ndarray, lmask_rows: int) -> np.ndarray:
    """Intervals (between points k, k+1) where a monitored function changes too much."""
    a, b = vals[:, :-1], vals[:, 1:]
    with np.errstate(all="ignore"):
        fin = np.isfinite(a) & np.isfinite(b) & (a != 0) & (b != 0)
        ratio = np.where(fin, b / np.where(fin, a, 1.0), 1.0)
        dphi = np.abs(np.angle(ratio))
        dmag = np.abs(np.log(np.abs(ratio)))
        bad = (dphi > _PHASE_STEP) | (dmag > _LOGMAG_STEP) | ~fin
        # the loop-at-a-time functions l_i only matter where they are not negligible
        if lmask_rows:
            li_a, li_b = a[-lmask_rows:], b[-lmask_rows:]
            small = (np.abs(li_a) < _L_FLOOR) & (np.abs(li_b) < _L_FLOOR)
            bad[-lmask_rows:] &= ~small
        # an exact zero of a det (closed-loop pole on the contour) cannot be refined away
        zero = ~fin & ((a == 0) | (b == 0))
        bad &= ~zero
    return bad.any(axis=0)


def _evaluate_piece(loop: Loop, pc: _Piece) -> None:
    s = pc.fn(pc.t)
    L, det, sub, lval = _monitor(loop, s)
    pc.L = L
    pc.vals = np.vstack([det[None], sub, 1.0 + lval, lval])


def _refine(loop: Loop, pieces: list[_Piece], warnings: list[str]) -> None:
    m = loop.n_channels
    for pc in pieces:
        _evaluate_piece(loop, pc)
    for _ in range(_MAX_ROUNDS):
        any_bad = False
        for pc in pieces:
            bad = _bad_intervals(pc.vals, m)
            if not bad.any():
                continue
            if pc.t.size > _MAX_POINTS:
                continue
            any_bad = True
            idx = np.nonzero(bad)[0]
            tm = 0.5 * (pc.t[idx] + pc.t[idx + 1])
            sm = pc.fn(tm)
            L, det, sub, lval = _monitor(loop, sm)
            vm = np.vstack([det[None], sub, 1.0 + lval, lval])
            order = np.argsort(np.concatenate([pc.t, tm]), kind="stable")
            pc.t = np.concatenate([pc.t, tm])[order]
            pc.vals = np.concatenate([pc.vals, vm], axis=1)[:, order]
            pc.L = np.concatenate([pc.L, L], axis=2)[:, :, order]
        if not any_bad:
            return
    left = sum(int(_bad_intervals(pc.vals, m).sum()) for pc in pieces)
    if left:
        warnings.append(
            f"the frequency grid could not be refined everywhere ({left} intervals still change "
            "by more than 0.2 rad): a closed-loop or sub-loop pole lies on or very near the "
            "stability boundary; the verdicts there are unreliable")


def _build_analysis(loop: Loop) -> _Analysis:
    if "analysis" in loop._cache:
        return loop._cache["analysis"]
    warnings: list[str] = []
    mags = _characteristic_frequencies(loop)
    if mags.max() > 1e100 or mags.max() / mags.min() > 1e30:
        raise LoopError(
            f"the loop's dynamics span {mags.min():.3g} to {mags.max():.3g} rad/s (open- and "
            "closed-loop poles): too wide a range for a frequency analysis in double precision; "
            f"check the gains ({loop.gains.tolist()}) and the units of the model")
    w_lo = float(mags.min()) * 1e-3
    discrete = loop.is_discrete
    w_nyq = math.pi / loop.dt if loop.dt is not None else math.inf
    W = math.inf if discrete else float(mags.max()) * 1e3
    axis = _axis_poles(loop)
    # indentation radii: well inside the distance to anything else, above the cluster spread
    cl = closed_loop_poles(loop)
    # the shared marginal band, as the poles method uses it (z-plane band → s-plane by 1/T)
    tol = _st.tolerance(cl)
    tol_s = tol / loop.dt if loop.dt is not None else tol
    cl_s = _to_s(cl, loop)
    ol_s = _to_s(loop.open_loop_poles(), loop)
    feats = np.concatenate([cl_s, ol_s])
    radii = []
    for k, (w0, spread) in enumerate(axis):
        p0 = 1j * w0
        d = np.abs(feats - p0)
        # poles within the shared band of jω0 are inside the indentation (they are marginal)
        d = d[d > 10 * spread + max(tol_s, 1e-9 * max(1.0, w0))]
        near = float(d.min()) if d.size else max(1.0, w0)
        for j, (w1, _) in enumerate(axis):
            if j != k:
                near = min(near, abs(w1 - w0) if w0 > 0 or w1 > 0 else near)
        eps = max(min(1e-3 * near, 1e-3 * max(w0, near)), 100 * spread, 1e-12)
        if eps > 0.3 * near:
            warnings.append(f"open-loop poles near jω = {w0:.4g} rad/s are too close to other "
                            "poles for a clean indentation; the Nyquist count may be unreliable")
            eps = 0.3 * near
        radii.append(eps)

    pieces: list[_Piece] = []

    def seg(a: float, b: float) -> None:
        if b <= a:
            return
        if a == 0.0:
            c = min(w_lo, 0.5 * b)
            pieces.append(_Piece("axis", lambda t, c=c: 1j * (c * t), np.linspace(0, 1, 9)))
            a = c
        n = max(16, int(40 * math.log10(b / a)) + 1)
        la, lb = math.log(a), math.log(b)
        pieces.append(_Piece("axis", lambda t, la=la, lb=lb: 1j * np.exp(la + (lb - la) * t),
                             np.linspace(0, 1, n)))

    # marginal open-loop poles (s-plane, upper half and real axis) for the indent counts
    po, ro = _open_loop(loop)
    cls_o, _ = _st.pole_classes(po, discrete, radius=ro)
    marg_s = _to_s(po[cls_o == 0], loop) if discrete else po[cls_o == 0]
    marg_s = marg_s[marg_s.imag >= -1e-300] if marg_s.size else marg_s

    def n_inside(w0: float, r: float) -> int:
        return int(np.sum(np.abs(marg_s - 1j * w0) <= r * (1 + 1e-9))) if marg_s.size else 0

    start = 0.0
    for (w0, _), eps in zip(axis, radii, strict=True):
        if w0 <= eps:
            r = w0 + eps  # a pole at (or within eps of) the origin: quarter circle of radius r
            pieces.append(_Piece("indent", lambda t, r=r: r * np.exp(1j * (np.pi / 2) * t),
                                 np.linspace(0, 1, 17), w0=0.0, radius=r, quarter=True,
                                 n_open=n_inside(0.0, r)))
            start = r
            continue
        if discrete and abs(w0 - w_nyq) <= eps:
            continue  # handled at the end
        seg(start, w0 - eps)
        pieces.append(_Piece("indent", lambda t, e=eps, w0=w0: 1j * w0 + e * np.exp(
            1j * np.pi * (t - 0.5)), np.linspace(0, 1, 17), w0=w0, radius=eps,
            n_open=n_inside(w0, eps)))
        start = w0 + eps
    if discrete:
        end_pole = [(w0, e) for (w0, _), e in zip(axis, radii, strict=True)
                    if abs(w0 - w_nyq) <= e and w0 > 0]
        if end_pole:
            e = end_pole[0][1]
            seg(start, w_nyq - e)
            pieces.append(_Piece("indent", lambda t, e=e: 1j * w_nyq + e * np.exp(
                1j * (np.pi / 2) * (t - 1.0)), np.linspace(0, 1, 17), w0=w_nyq, radius=e,
                quarter=True, n_open=n_inside(w_nyq, e)))
        else:
            seg(start, w_nyq)
    else:
        seg(start, W)
        pieces.append(_Piece("arc", lambda t: W * np.exp(1j * (np.pi / 2) * (1.0 - t)),
                             np.linspace(0, 1, 65)))
    if not discrete and np.any(loop.delay > 0):
        rho = float(np.max(np.abs(np.linalg.eigvals(
            np.diag(loop.gains) @ loop.controller.D @ loop.plant.D))))
        if rho >= 1.0:
            warnings.append(
                f"neutral-type loop: the delayed feedthrough diag(k) D_K D_P has spectral radius "
                f"{rho:.3g} >= 1, so the closed loop has roots at arbitrarily high frequency; "
                "the frequency verdicts (and the Padé poles) are not reliable")
    _refine(loop, pieces, warnings)
    open_class = _st.classify(po, discrete, radius=ro)
    if open_class.uncertain:
        warnings.append("open loop: " + open_class.reason())
    s = np.concatenate([pc.fn(pc.t) for pc in pieces])
    kind = np.concatenate([[pc.kind] * pc.t.size for pc in pieces])
    L = np.concatenate([pc.L for pc in pieces], axis=2)
    vals = np.concatenate([pc.vals for pc in pieces], axis=1)
    m = loop.n_channels
    an = _Analysis(
        loop=loop, pieces=pieces, s=s, kind=kind, L=L, det=vals[0], sub_det=vals[1:1 + m],
        l=vals[1 + 2 * m:1 + 3 * m], open_unstable=open_class.n_unstable,
        indented=tuple(1j * w0 for w0, _ in axis), warnings=warnings,
        w_max=w_nyq if discrete else W, open_class=open_class, tol=tol)
    loop._cache["analysis"] = an
    return an


_winding = _st.winding


def _unresolved(an: _Analysis, v: np.ndarray) -> str | None:
    if not np.isfinite(v).all() or np.any(v == 0):
        return ("the contour passes through a zero or pole of the function (a closed-loop pole "
                "on the stability boundary): marginal")
    return None


def _piece_slices(an: _Analysis) -> list[tuple[_Piece, slice]]:
    out, pos = [], 0
    for pc in an.pieces:
        out.append((pc, slice(pos, pos + pc.t.size)))
        pos += pc.t.size
    return out


def _indent_counts(an: _Analysis, vals: list[np.ndarray]) -> int:
    """Closed-loop poles sitting at the indented boundary points (both half planes).

    At each indentation the number of closed-loop poles is the number of marginal
    open-loop poles inside it plus the order of the zero (minus that of the pole) of the
    monitored functions there; the order is read from the phase change along the
    indentation (counter-clockwise around the point: ``+π`` per zero for a half circle,
    ``+π/2`` for the quarter circles at s = 0 and at the Nyquist frequency).  ``vals``:
    functions whose orders add up (``det(I + L)``; or ``det(I + L_oo)`` and ``1 + l_i``).
    """
    total = 0
    for pc, sl in _piece_slices(an):
        if pc.kind != "indent":
            continue
        order = 0.0
        for v in vals:
            vv = v[sl]
            vv = vv[np.isfinite(vv) & (vv != 0)]
            if vv.size > 1:
                ph = np.unwrap(np.angle(vv))
                order += (ph[-1] - ph[0]) / np.pi * (2.0 if pc.quarter else 1.0)
        n = pc.n_open + int(round(order))
        if n > 0:
            total += n if pc.quarter else 2 * n
    return total


def _near_axis_zeros(an: _Analysis, v: np.ndarray,
                     fun: Callable[[np.ndarray], np.ndarray]) -> list[tuple[float, int, complex]]:
    """Zeros of an analytic function near the frequency axis, found from its values.

    Newton's method in the complex s-plane (the derivative by a central difference)
    from every local minimum of ``|f|`` on the axis whose Newton step is shorter than
    1 % of the frequency: each converged zero is a closed-loop pole, and its signed
    distance from the boundary (``Re s``, or ``|e^{sT}| − 1``) is returned with its
    multiplicity in the pole count (2 off the real axis: the conjugate too).  Zeros
    inside an indentation are left to :func:`_indent_counts`.
    """
    loop = an.loop
    ax = an.kind == "axis"
    s_ax, f = an.s[ax], v[ax]
    a = np.abs(f)
    if a.size < 3:
        return []
    with np.errstate(invalid="ignore"):
        left = np.concatenate([[np.inf], a[:-1]])
        right = np.concatenate([a[1:], [np.inf]])
        k = np.nonzero((a <= left) & (a <= right) & np.isfinite(a))[0]
    if k.size == 0:
        return []
    kl, kr = np.maximum(k - 1, 0), np.minimum(k + 1, a.size - 1)
    with np.errstate(all="ignore"):
        slope = np.abs(f[kr] - f[kl]) / np.abs(s_ax[kr] - s_ax[kl])
        est = a[k] / slope
    scale = np.maximum(1.0, np.abs(s_ax[k]))
    keep = (est <= 1e-2 * scale) | (a[k] == 0)
    k = k[keep]
    if k.size == 0:
        return []
    k = k[np.argsort(est[keep])[:24]]
    z0 = s_ax[k].astype(complex)
    z = z0.copy()
    tol_s = an.tol / loop.dt if loop.dt is not None else an.tol
    conv = np.zeros(z.size, dtype=bool)
    for _ in range(50):
        act = ~conv
        if not act.any():
            break
        za = z[act]
        h = 1e-7 * np.maximum(1.0, np.abs(za))
        with np.errstate(all="ignore"):
            fv = fun(np.concatenate([za, za + h, za - h]))
            n = za.size
            f0, fp = fv[:n], (fv[n:2 * n] - fv[2 * n:]) / (2 * h)
            step = np.where(f0 == 0, 0.0, f0 / fp)
        step = np.where(np.isfinite(step), step, np.nan)
        z[act] = za - np.nan_to_num(step, nan=0.0)
        idx = np.nonzero(act)[0]
        # converged: a step far below the marginal band (rounding sets the floor)
        conv[idx[np.abs(step) <= np.maximum(1e-13 * np.maximum(1.0, np.abs(za)),
                                            1e-3 * tol_s)]] = True
        bad = ~np.isfinite(step) | (np.abs(z[act] - z0[act]) > 0.05 * np.maximum(1.0, np.abs(
            z0[act])))
        z[idx[bad]] = np.nan
        conv[idx[bad]] = True
    z = z[np.isfinite(z) & conv]
    out: list[tuple[float, int, complex]] = []
    seen: list[complex] = []
    for zk in z:
        if any(abs(zk - q) <= 1e-8 * max(1.0, abs(zk)) for q in seen):
            continue
        if any(pc.kind == "indent" and abs(zk - 1j * pc.w0) <= pc.radius * 1.01
               for pc in an.pieces):
            continue
        seen.append(zk)
        if loop.is_discrete:
            d = float(math.exp(zk.real * loop.dt) - 1.0)
            on_real = abs(math.sin(zk.imag * loop.dt)) <= 1e-9
        else:
            d = float(zk.real)
            on_real = abs(zk.imag) <= 1e-9 * max(1.0, abs(zk))
        out.append((d, 1 if on_real else 2, zk))
    return out


def _detour_correction(an: _Analysis, v: np.ndarray, fun: Callable[[np.ndarray], np.ndarray],
                       zk: complex) -> float:
    """Change of the raw count when the axis detours to the right around a boundary zero.

    A zero of ``f`` on (within the band of) the frequency axis makes the phase jump by
    ±π there, either way; the contour is instead taken around it by a small rectangle to
    the right (so a marginal pole counts as outside, like an indented open-loop pole),
    between the grid points on either side.  Returns the correction to add to ``raw``.
    """
    ax = np.nonzero(an.kind == "axis")[0]
    w = an.s[ax].imag
    vv = v[ax]
    ok = np.isfinite(vv) & (vv != 0)
    wz = zk.imag
    below = np.nonzero(ok & (w < wz))[0]
    above = np.nonzero(ok & (w > wz))[0]
    if below.size == 0 or above.size == 0:
        return 0.0
    ia, ib = ax[below[-1]], ax[above[0]]
    if ib - ia > 1 + int(np.sum((w > w[below[-1]]) & (w < w[above[0]]))):
        return 0.0  # not consecutive on one axis piece
    fa, fb = v[ia], v[ib]
    wa, wb = an.s[ia].imag, an.s[ib].imag
    rho = max(wb - wa, 4 * abs(zk.real))
    t = np.linspace(0.0, 1.0, 65)
    path = np.concatenate([1j * wa + rho * t, 1j * wa + rho + 1j * (wb - wa) * t[1:],
                           1j * wb + rho * (1 - t[1:])])
    with np.errstate(all="ignore"):
        fp = fun(path)
    if not np.isfinite(fp).all() or np.any(fp == 0):
        return 0.0
    d_path = float(np.sum(np.angle(fp[1:] / fp[:-1])))
    # the grid's own step over the zero (the unwrap of consecutive finite values)
    d_grid = float(np.angle(fb / fa))
    return (d_path - d_grid) / np.pi


def _end_correction(an: _Analysis, v: np.ndarray, fun: Callable[[np.ndarray], np.ndarray],
                    zk: complex) -> float:
    """Like :func:`_detour_correction`, for a real boundary zero at an end of the axis.

    At s = 0 (and z = 1) the upper half contour starts on the zero, at z = −1 (a
    discrete loop's Nyquist frequency) it ends on it: the phase there is undefined.
    The contour instead starts (ends) with a quarter circle to the right of the zero,
    through the first (last) grid point.  Returns the correction to add to ``raw``.
    """
    fin = np.isfinite(v) & (v != 0)
    idx = np.nonzero(fin)[0]
    if idx.size < 3:
        return 0.0
    ph = np.unwrap(np.angle(v[idx]))
    s_f = an.s[idx]
    at_start = abs(zk) <= 0.5 * abs(s_f[-1])  # near s = 0 rather than jπ/T
    if at_start:
        j = int(np.argmax(np.abs(s_f) > 10 * abs(zk)))  # first usable point beyond it
        rho = abs(s_f[j])
        if rho == 0:
            return 0.0
        path = rho * np.exp(1j * np.linspace(0.0, np.angle(s_f[j]), 65))
        old = ph[j] - ph[0]
    else:
        wn = zk.imag
        cand = np.nonzero(np.abs(s_f - 1j * wn) > max(10 * abs(zk - 1j * wn), 1e-12 * wn))[0]
        if cand.size == 0:
            return 0.0
        j = int(cand[-1])
        rho = abs(s_f[j] - 1j * wn)
        phi0 = np.angle(s_f[j] - 1j * wn)
        path = 1j * wn + rho * np.exp(1j * np.linspace(phi0, 0.0, 65))
        old = ph[-1] - ph[j]
    with np.errstate(all="ignore"):
        fp = fun(path)
    if not np.isfinite(fp).all() or np.any(fp == 0):
        return 0.0
    new = float(np.sum(np.angle(fp[1:] / fp[:-1])))
    return (new - old) / np.pi


def _freq_class(an: _Analysis, Z: int, N: int, raw: float, vals: list[np.ndarray],
                fun: Callable[[np.ndarray], np.ndarray], v_axis: np.ndarray,
                recount: tuple[int, int, float] | None = None) -> Classification:
    """The shared classification from a frequency method's Nyquist count.

    ``Z = P − N`` counts the closed-loop poles strictly inside the contour; the poles
    on the boundary (within the shared band of :mod:`aeroftc._stability`) are found
    from the frequency functions themselves: at the indentations
    (:func:`_indent_counts`) and as zeros near the axis (:func:`_near_axis_zeros`).
    Marginal is never stable; a count that is not an integer, or an open loop whose
    poles' side cannot be decided, gives "marginal" flagged uncertain.
    """
    tol = an.tol
    n_ind = _indent_counts(an, vals)
    zeros = _near_axis_zeros(an, v_axis, fun)
    n_zero = sum(mult for d, mult, _ in zeros if abs(d) <= tol)
    dists = [d for d, _, _ in zeros]
    if n_zero and recount is not None:
        # the count came from other samples than v_axis (the characteristic loci's own
        # grid): around a boundary zero, recount with v_axis, whose steps the detour replaces
        Z, N, raw = recount
    for d, mult, zk in zeros:
        if abs(d) <= tol:
            raw += (_detour_correction(an, v_axis, fun, zk) if mult == 2
                    else _end_correction(an, v_axis, fun, zk))
    if n_zero:
        N_new = int(round(raw))
        Z, N = Z + N - N_new, N_new
    if n_ind:
        dists.append(0.0)
    dist = max(dists) if dists else math.nan
    n_marg = n_ind + n_zero
    clean = abs(raw - N) <= 0.05
    n_u = max(Z, 0)
    unc = bool(an.open_class is not None and an.open_class.uncertain) or not clean or Z < 0
    if n_u > 0 and clean:
        return Classification(_st.UNSTABLE, dist, tol, n_u, n_marg)
    if n_marg or unc:
        return Classification(_st.MARGINAL, dist if n_marg else math.nan, tol, n_u,
                              max(n_marg, 1), unc and not n_marg)
    return Classification(_st.STABLE, dist, tol, 0, 0)


def _det_fun(loop: Loop) -> Callable[[np.ndarray], np.ndarray]:
    return lambda x: _monitor(loop, x)[1]


# ---------------------------------------------------------------------------
# result objects


def _ro(a: object, dtype: type = float) -> np.ndarray:
    arr: np.ndarray = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


@result
@dataclass(frozen=True, eq=False)
class ReturnDifference:
    """Return difference ``det(I + L(jω))`` and the generalised Nyquist verdict.

    Attributes
    ----------
    omega : ndarray
        Frequencies (rad/s) of ``det`` and ``W_pc`` (the user's grid, or the
        refined automatic one).
    det : ndarray, complex
        ``det(I + L(jω))`` — paper 2's ``det(E − W^u)`` (eqs. 3–4).
    W_pc : ndarray, complex
        ``1 − det(I + L(jω))`` — paper 2's stability-defining transfer function (eq. 6);
        the boundary is ``W_pc = 1``.
    open_loop_unstable : int
        ``P``: open-loop poles with Re s > 0 (|z| > 1 if discrete).
    encirclements : int
        ``N``: counter-clockwise encirclements of the origin by ``det(I + L)`` along the
        whole Nyquist contour (indented to the right of imaginary-axis poles).
    closed_loop_unstable : int
        ``Z = P − N``.
    stable : bool
        ``Z == 0`` and no warning of a closed-loop pole on the boundary.
    indented_poles : tuple of complex
        Open-loop poles on the boundary (upper half, s-plane) the contour goes around.
    min_distance : float
        ``min σ_min(I + L(jω))`` on the frequency axis — how close the loop comes
        to a closed-loop pole on the boundary (0 = on it).
    warnings : tuple of str
    classification : Classification
        The shared verdict (stable / marginal / unstable, :mod:`aeroftc._stability`);
        ``stable`` is ``classification.stable``: a marginal loop is not stable.
    """

    omega: np.ndarray
    det: np.ndarray
    W_pc: np.ndarray
    open_loop_unstable: int
    encirclements: int
    closed_loop_unstable: int
    stable: bool
    indented_poles: tuple[complex, ...]
    min_distance: float
    warnings: tuple[str, ...]
    classification: Classification | None = None

    @property
    def verdict(self) -> str:
        """``"stable"``, ``"marginal"`` or ``"unstable"``."""
        return self.classification.verdict if self.classification else _st.UNSTABLE

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (without the arrays)."""
        return {"open_loop_unstable": self.open_loop_unstable,
                "encirclements": self.encirclements,
                "closed_loop_unstable": self.closed_loop_unstable, "stable": self.stable,
                "verdict": self.verdict,
                "classification": self.classification.to_dict() if self.classification
                else None,
                "indented_poles": [[p.real, p.imag] for p in self.indented_poles],
                "min_distance": self.min_distance, "warnings": list(self.warnings)}

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """Nyquist plot of ``det(I + L(jω))``.

        Calls :func:`aeroftc.plots.plot_return_difference` on this result
        and returns its ``Figure``.
        ``ax``: a matplotlib Axes to draw on (default: a new figure); ``kw`` go to the
        function.  matplotlib is imported only here: computing never needs it.
        """
        from .plots import plot_return_difference

        return plot_return_difference(self, ax=ax, **kw)


def _axis_points(an: _Analysis) -> np.ndarray:
    return an.kind == "axis"


def _user_grid_check(an: _Analysis, omega: np.ndarray, values_user: np.ndarray,
                     values_auto: np.ndarray, w_auto: np.ndarray, what: str) -> list[str]:
    """Warn when the user grid misses phase changes the refined grid resolves."""
    out: list[str] = []
    if omega.size < 2:
        return [f"omega has {omega.size} point(s); {what} cannot be judged on it"]
    fin = np.isfinite(values_user) & (values_user != 0)
    vu = values_user[fin]
    wu = omega[fin]
    if vu.size >= 2:
        step = np.abs(np.angle(vu[1:] / vu[:-1]))
        k = int(np.argmax(step))
        if step[k] > np.pi / 2:
            out.append(f"omega is too coarse: the phase of {what} changes by "
                       f"{np.degrees(step[k]):.0f} deg between {wu[k]:.4g} and {wu[k + 1]:.4g} "
                       "rad/s; use the automatic grid (omega=None) or a finer one")
        # compare the phase change over the user range with the refined grid's
        sel = (w_auto >= wu[0]) & (w_auto <= wu[-1])
        va = values_auto[sel]
        va = va[np.isfinite(va) & (va != 0)]
        if va.size >= 2:
            full = np.concatenate([[vu[0]], va, [vu[-1]]])
            da = np.unwrap(np.angle(full))
            du = np.unwrap(np.angle(vu))
            if abs((da[-1] - da[0]) - (du[-1] - du[0])) > np.pi / 2:
                msg = (f"omega is too coarse: on [{wu[0]:.4g}, {wu[-1]:.4g}] rad/s it shows a "
                       f"phase change of {what} of {np.degrees(du[-1] - du[0]):.0f} deg, the "
                       f"refined grid {np.degrees(da[-1] - da[0]):.0f} deg")
                if not out:
                    out.append(msg)
    hi = an.w_max
    if omega.max() < 0.01 * hi and not an.loop.is_discrete:
        out.append(f"omega ends at {omega.max():.4g} rad/s, below the loop's dynamics "
                   f"(up to ~{hi * 1e-3:.4g} rad/s): the Nyquist plot is incomplete")
    return out


def return_difference(loop: Loop, omega: object = None) -> ReturnDifference:
    """Generalised Nyquist analysis of ``det(I + L)`` (paper 2, method 1, eqs. 3–6).

    Parameters
    ----------
    loop : Loop
    omega : array_like, optional
        Frequencies (rad/s) at which to return ``det``.  Default: the refined
        automatic grid.  The verdict always uses the refined contour; a user grid
        too coarse to show the same phase change gets a warning.

    Returns
    -------
    ReturnDifference

    Examples
    --------
    >>> import control
    >>> rd = return_difference(Loop(control.tf([2.0], [1.0, -1.0]), 1.0))  # 2/(s-1)
    >>> rd.open_loop_unstable, rd.encirclements, rd.closed_loop_unstable, rd.stable
    (1, 1, 0, True)
    """
    _check_loop(loop)
    an = _build_analysis(loop)
    warnings = list(an.warnings)
    N, raw = _winding(an.det)
    why = _unresolved(an, an.det)
    if why:
        warnings.append(why)
    elif abs(raw - N) > 0.05:
        warnings.append(f"the encirclement count {raw:.3f} is not close to an integer; "
                        "a closed-loop pole is near the boundary")
    ax = _axis_points(an)
    w_auto = an.s[ax].imag
    m = loop.n_channels
    Lax = np.moveaxis(an.L[:, :, ax], 2, 0)
    with np.errstate(all="ignore"):
        fin = np.isfinite(Lax).all(axis=(1, 2))
        sv = np.linalg.svd(np.eye(m) + Lax[fin], compute_uv=False)
    min_dist = float(sv[:, -1].min()) if sv.size else math.nan
    if omega is None:
        w, det = w_auto, an.det[ax]
    else:
        w = _user_omega(omega, loop)
        det = _det_on(loop, w)
        warnings += _user_grid_check(an, w, det, an.det[ax], w_auto, "det(I + L)")
    Z = an.open_unstable - N
    cls = _rd_class(an)
    if not cls.stable and cls.verdict == _st.MARGINAL:
        warnings.append(cls.reason())
    return ReturnDifference(
        omega=_ro(w), det=_ro(det, complex), W_pc=_ro(1.0 - det, complex),
        open_loop_unstable=an.open_unstable, encirclements=N, closed_loop_unstable=Z,
        stable=cls.stable, indented_poles=an.indented, min_distance=min_dist,
        warnings=tuple(dict.fromkeys(warnings)), classification=cls)


def _rd_class(an: _Analysis) -> Classification:
    if "rd_class" not in an.loop._cache:
        N, raw = _winding(an.det)
        an.loop._cache["rd_class"] = _freq_class(an, an.open_unstable - N, N, raw, [an.det],
                                                 _det_fun(an.loop), an.det)
    return an.loop._cache["rd_class"]


def _user_omega(omega: object, loop: Loop) -> np.ndarray:
    w = real_array(omega, "omega (frequencies in rad/s)", error=LoopError)
    if w.ndim == 0:
        w = w[None]
    if w.ndim != 1 or w.size == 0:
        raise LoopError(f"omega must be a non-empty 1-D array of frequencies (rad/s); got shape "
                        f"{w.shape}")
    if not np.isfinite(w).all() or np.any(w < 0):
        raise LoopError("omega must hold finite non-negative frequencies in rad/s")
    if np.any(np.diff(w) <= 0):
        raise LoopError("omega must be strictly increasing")
    if loop.dt is not None and w[-1] > math.pi / loop.dt * (1 + 1e-12):
        raise LoopError(f"omega goes up to {w[-1]:.4g} rad/s, beyond the Nyquist frequency "
                        f"π/T0 = {math.pi / loop.dt:.4g} rad/s of this discrete loop")
    return w


def _det_on(loop: Loop, w: np.ndarray) -> np.ndarray:
    L = np.moveaxis(loop.frequency_response_array(w), 2, 0)
    with np.errstate(all="ignore"):
        return _safe_det(np.eye(loop.n_channels) + L)


# ---------------------------------------------------------------------------
# loop at a time (eqs. 7, 9-12)


@result
@dataclass(frozen=True, eq=False)
class ChannelMargins:
    """Classical margins of one loop broken at plant input ``channel``, the others closed.

    The broken-loop transfer function (negative feedback) is
    ``l_i = L_ii − L_io (I + L_oo)⁻¹ L_oi`` (paper 2's ``W_pc = −l_i``, eqs. 7, 11);
    ``1 + l_i = det(I + L) / det(I + L_oo)`` (eq. 12).

    Attributes
    ----------
    channel, name : int, str
    gain_margin : float
        Smallest factor ``k > 1`` on this channel's gain at which the loop
        reaches the boundary (``1/|l_i|`` at a −180° crossing with ``|l_i| < 1``);
        ``inf`` when there is none.  A ratio, as python-control's ``gm``; the
        property ``gain_margin_db`` gives it in dB.
    gain_margin_frequency : float
        rad/s (nan when none).
    lower_gain_margin : float
        Largest factor ``k < 1`` at which the boundary is reached (``0.0`` when none).
    lower_gain_margin_frequency : float
    phase_margin_deg : float
        Degrees, ``(∠l_i mod 360) − 180`` at the gain crossover with the smallest
        ``|PM|`` (python-control / MATLAB convention); ``inf`` without crossover.
    phase_margin_frequency : float
    delay_margin_s : float
        Smallest extra delay (s) on this channel bringing ``l_i`` onto −1:
        ``(PM mod 360°)/ω_c`` minimised over crossovers (``inf`` without crossover);
        ``0`` when ``|l_i(j∞)| >= 1`` (any delay destabilises: frequency ``inf``) and
        when the channel is not stable (marginal or unstable: frequency ``nan``).
    delay_margin_frequency : float
    stability_margin : float
        ``min |1 + l_i(jω)|`` over ω in [0, ∞] (or [0, π/T]), refined between grid
        points and including ω = ∞: the distance of the Nyquist plot from −1.
    phase_crossings, gain_margins : ndarray
        Every −180° crossing (rad/s) and ``1/|l_i|`` there (like ``allmargin``),
        including those at ω = 0, at the Nyquist frequency and at ω = ∞ (``inf``)
        where ``l_i`` is real and negative, excluding crossings where ``|l_i| < 1e-6``
        (gain factors above 1e6, 120 dB).  A factor within 1e-9 of 1 counts as both
        ``gain_margin`` and ``lower_gain_margin`` (the loop is on the boundary).
    gain_crossings, phase_margins_deg, delay_margins_s : ndarray
        Every crossover ``|l_i| = 1`` (rad/s), the phase margin (deg) and delay margin
        (s) there.
    open_loop_unstable : int
        Unstable poles of ``l_i``: those of the loop with channel ``i`` open
        (computed by the generalised Nyquist count of ``det(I + L_oo)``).
    encirclements : int
        Counter-clockwise encirclements of −1 by ``l_i`` along the whole contour.
    closed_loop_unstable : int
    stable : bool
    omega, response : ndarray
        The refined frequency grid and ``l_i(jω)`` on it (for Bode plots).
    classification : Classification
        The shared verdict of this channel's count (a marginal loop is not stable).
    """

    channel: int
    name: str
    gain_margin: float
    gain_margin_frequency: float
    lower_gain_margin: float
    lower_gain_margin_frequency: float
    phase_margin_deg: float
    phase_margin_frequency: float
    delay_margin_s: float
    delay_margin_frequency: float
    stability_margin: float
    phase_crossings: np.ndarray
    gain_margins: np.ndarray
    gain_crossings: np.ndarray
    phase_margins_deg: np.ndarray
    delay_margins_s: np.ndarray
    open_loop_unstable: int
    encirclements: int
    closed_loop_unstable: int
    stable: bool
    omega: np.ndarray
    response: np.ndarray
    classification: Classification | None = None

    @property
    def verdict(self) -> str:
        """``"stable"``, ``"marginal"`` or ``"unstable"``."""
        return self.classification.verdict if self.classification else _st.UNSTABLE

    @property
    def gain_margin_db(self) -> float:
        """``gain_margin`` in dB, ``20 log10(gain_margin)`` (``inf`` when there is none)."""
        g = self.gain_margin
        return math.inf if math.isinf(g) else 20.0 * math.log10(g) if g > 0 else -math.inf

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (without the frequency response arrays)."""
        keys = ("channel", "name", "gain_margin", "gain_margin_db", "gain_margin_frequency",
                "lower_gain_margin",
                "lower_gain_margin_frequency", "phase_margin_deg", "phase_margin_frequency",
                "delay_margin_s", "delay_margin_frequency", "stability_margin",
                "open_loop_unstable", "encirclements", "closed_loop_unstable", "stable",
                "verdict")
        out: dict[str, Any] = {k: getattr(self, k) for k in keys}
        out["classification"] = self.classification.to_dict() if self.classification else None
        for k in ("phase_crossings", "gain_margins", "gain_crossings", "phase_margins_deg",
                  "delay_margins_s"):
            out[k] = getattr(self, k).tolist()
        return out


@result
@dataclass(frozen=True, eq=False)
class LoopMargins:
    """Loop-at-a-time margins of every channel (paper 2, method 2)."""

    channels: tuple[ChannelMargins, ...]
    stable: bool
    warnings: tuple[str, ...]
    classification: Classification | None = None

    @property
    def verdict(self) -> str:
        """``"stable"``, ``"marginal"`` or ``"unstable"`` (the worst channel's)."""
        return self.classification.verdict if self.classification else _st.UNSTABLE

    def __getitem__(self, key: int | str) -> ChannelMargins:
        if isinstance(key, str):
            for c in self.channels:
                if c.name == key:
                    return c
            raise KeyError(f"no channel {key!r}; channels are {[c.name for c in self.channels]}")
        return self.channels[key]

    def __len__(self) -> int:
        return len(self.channels)

    def __iter__(self) -> Iterator[ChannelMargins]:
        return iter(self.channels)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"stable": self.stable, "verdict": self.verdict,
                "classification": self.classification.to_dict() if self.classification
                else None, "warnings": list(self.warnings),
                "channels": [c.to_dict() for c in self.channels]}

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """Bode plot of each loop broken at its plant input, margins marked.

        Calls :func:`aeroftc.plots.plot_loop_margins` on this result and returns its ``Figure``.
        The figure has several axes, so it is always a new one: ``ax`` must be None (a
        ``TypeError`` otherwise); ``kw`` go to the function.  matplotlib is imported
        only here: computing never needs it.
        """
        no_axes(self, ax)
        from .plots import plot_loop_margins

        return plot_loop_margins(self, **kw)


def _l_at(loop: Loop, w: np.ndarray, i: int) -> np.ndarray:
    """``l_i(jω)``: channel i broken, the others closed (eq. 11 with W^u = −L)."""
    Lt = np.moveaxis(loop.transfer_at(1j * np.asarray(w, dtype=float)), 2, 0)
    m = Lt.shape[1]
    if m == 1:
        return Lt[:, 0, 0]
    o = [k for k in range(m) if k != i]
    with np.errstate(all="ignore"):
        x = _safe_solve(np.eye(m - 1) + Lt[:, o][:, :, o], Lt[:, o, i][:, :, None])
        return Lt[:, i, i] - np.einsum("Nj,Nj->N", Lt[:, i, o], x[:, :, 0])


def _bisect(fun: Callable[[np.ndarray], np.ndarray], a: np.ndarray, b: np.ndarray,
            fa: np.ndarray) -> np.ndarray:
    """Roots of ``fun`` in the sign-change brackets [a, b], all at once.

    The Illinois variant of regula falsi (superlinear, never leaves the bracket),
    with a bisection step whenever an iterate would fall outside; stops at a
    relative bracket width of a few eps.
    """
    a = a.astype(float).copy()
    b = b.astype(float).copy()
    fa = fa.astype(float).copy()
    fb = fun(b).astype(float)
    side = np.zeros(a.size, dtype=int)
    done = (fb == 0) | (np.abs(b - a) <= 4e-16 * np.abs(b))
    root = np.where(fb == 0, b, 0.5 * (a + b))
    for _ in range(100):
        act = ~done
        if not act.any():
            break
        aa, bb, fA, fB = a[act], b[act], fa[act], fb[act]
        with np.errstate(all="ignore"):
            c = bb - fB * (bb - aa) / (fB - fA)
        lo, hi = np.minimum(aa, bb), np.maximum(aa, bb)
        outside = ~np.isfinite(c) | (c <= lo) | (c >= hi)
        c = np.where(outside, 0.5 * (aa + bb), c)
        fc = fun(c).astype(float)
        same = np.sign(fc) == np.sign(fB)
        # c replaces b; if the sign did not change, a stays and its value is halved
        new_a = np.where(same, aa, bb)
        new_fa = np.where(same, fA * np.where(side[act] == 1, 0.5, 1.0), fB)
        side[act] = np.where(same, 1, 0)
        a[act], fa[act], b[act], fb[act] = new_a, new_fa, c, fc
        root[act] = c
        fin = (fc == 0) | (np.abs(b[act] - a[act]) <= 4e-16 * np.maximum(np.abs(c), 1e-300)) \
            | ~np.isfinite(fc)
        idx = np.nonzero(act)[0]
        done[idx[fin]] = True
    return root


def _crossings(loop: Loop, an: _Analysis, i: int) -> tuple[np.ndarray, np.ndarray,
                                                            np.ndarray, np.ndarray]:
    """Phase crossings (ω, l) and gain crossings (ω, l) of l_i on the frequency axis."""
    ax = _axis_points(an)
    w = an.s[ax].imag
    lv = an.l[i, ax]
    order = np.argsort(w, kind="stable")
    w, lv = w[order], lv[order]
    keep = np.concatenate([[True], np.diff(w) > 0])
    w, lv = w[keep], lv[keep]
    # separate axis pieces (indentations break the axis): no bracket across a gap
    gaps = set()
    pos = 0
    for pc in an.pieces:
        if pc.kind != "axis":
            gaps.add(pos)
        else:
            pos += pc.t.size
    fin = np.isfinite(lv)
    # --- phase crossings: Im l changes sign with Re l < 0
    with np.errstate(all="ignore"):
        im = lv.imag / np.abs(lv)
        lm = np.log(np.abs(lv))

    def brackets(f: np.ndarray, extra: np.ndarray) -> np.ndarray:
        ok = fin[:-1] & fin[1:] & extra
        return np.nonzero(ok & (np.sign(f[:-1]) * np.sign(f[1:]) < 0))[0]

    big = np.abs(lv) >= _L_CROSS_FLOOR
    neg = lv.real < 0
    kp = brackets(im, neg[:-1] & neg[1:] & (big[:-1] | big[1:]))
    kg = brackets(lm, np.ones(w.size - 1, dtype=bool))
    exact_p = np.nonzero(fin & (lv.imag == 0) & neg & big)[0]
    exact_g = np.nonzero(fin & (np.abs(lv) == 1.0))[0]

    def fim(x: np.ndarray) -> np.ndarray:
        v = _l_at(loop, x, i) if loop.dt is None else _l_at(loop, x, i)
        with np.errstate(all="ignore"):
            return v.imag / np.abs(v)

    def flm(x: np.ndarray) -> np.ndarray:
        v = _l_at(loop, x, i)
        with np.errstate(all="ignore"):
            return np.log(np.abs(v))

    wp = _bisect(fim, w[kp], w[kp + 1], im[kp]) if kp.size else np.zeros(0)
    wg = _bisect(flm, w[kg], w[kg + 1], lm[kg]) if kg.size else np.zeros(0)
    wp = np.sort(np.concatenate([wp, w[exact_p]]))
    wg = np.sort(np.concatenate([wg, w[exact_g]]))
    lp = _l_at(loop, wp, i) if wp.size else np.zeros(0, complex)
    lg = _l_at(loop, wg, i) if wg.size else np.zeros(0, complex)
    sel = lp.real < 0
    return wp[sel], lp[sel], wg, lg


def _channel_count(an: _Analysis, i: int) -> tuple[int, int, int, Classification, list[str]]:
    """Nyquist count of loop i broken, the others closed: (P_i, N_i, Z_i, stable, warnings).

    ``P_i`` (unstable poles of ``l_i`` = closed-loop poles of the loop with channel
    i open) from the generalised Nyquist count of ``det(I + L_oo)``; then
    ``Z_i = P_i − N_i`` with ``N_i`` the encirclements of −1 by ``l_i``.
    """
    loop = an.loop
    warnings = []
    if loop.n_channels == 1:
        Pi = an.open_unstable
    else:
        Nsub, _ = _winding(an.sub_det[i])
        Pi = an.open_unstable - Nsub
        if _unresolved(an, an.sub_det[i]):
            warnings.append(f"channel {loop.channel_names[i]!r}: with it open, the other "
                            "loops have a closed-loop pole on the stability boundary")
    one_l = 1.0 + an.l[i]
    Ni, raw = _winding(one_l)
    Zi = Pi - Ni
    key = f"lat_class{i}"
    if key not in loop._cache:
        vals = [one_l] if loop.n_channels == 1 else [an.sub_det[i], one_l]
        loop._cache[key] = _freq_class(an, Zi, Ni, raw, vals,
                                       lambda x: 1.0 + _monitor(loop, x)[3][i], one_l)
    return Pi, Ni, Zi, loop._cache[key], warnings


def loop_margins(loop: Loop, omega: object = None) -> LoopMargins:
    """Loop-at-a-time margins (paper 2, eqs. 7, 9–12), one entry per channel.

    Channel ``i`` is broken at its plant input with every other channel closed;
    its loop transfer function ``l_i = L_ii − L_io (I + L_oo)⁻¹ L_oi`` gets the
    classical margins (see :class:`ChannelMargins`).  Crossings are found on the
    refined automatic grid and located by bisection to machine precision.

    Parameters
    ----------
    loop : Loop
    omega : array_like, optional
        Extra frequencies (rad/s); ``response`` is returned on them, and a
        warning is added when they alone would have missed a crossing.

    Examples
    --------
    >>> import control
    >>> mg = loop_margins(Loop(control.tf([4.0], [1.0, 3.0, 3.0, 1.0]), 1.0))  # 4/(s+1)^3
    >>> round(mg[0].gain_margin, 6), round(mg[0].gain_margin_frequency ** 2, 6)
    (2.0, 3.0)
    """
    _check_loop(loop)
    an = _build_analysis(loop)
    warnings = list(an.warnings)
    chans = []
    m = loop.n_channels
    ax = _axis_points(an)
    w_auto = an.s[ax].imag
    user = None if omega is None else _user_omega(omega, loop)
    for i in range(m):
        cc = _channel_classical(loop, an, i)
        wp, wg, gms, pms, dms = cc.wp, cc.wg, cc.gms, cc.pms, cc.dms
        Pi, Ni, Zi, cls_i = cc.Pi, cc.Ni, cc.Zi, cc.cls
        warnings += cc.warnings
        l_inf = cc.l_inf
        sm = _stability_margin(loop, an, i, l_inf)
        if user is None:
            w_out = w_auto
            resp = an.l[i, ax]
        else:
            w_out = user
            resp = _l_at(loop, user, i)
            warnings += _missed_crossings(user, resp, wp, wg, loop.channel_names[i])
        chans.append(ChannelMargins(
            channel=i, name=loop.channel_names[i], gain_margin=cc.gm,
            gain_margin_frequency=cc.gmw, lower_gain_margin=cc.lgm,
            lower_gain_margin_frequency=cc.lgmw, phase_margin_deg=cc.pm,
            phase_margin_frequency=cc.pmw, delay_margin_s=cc.dm, delay_margin_frequency=cc.dmw,
            stability_margin=sm, phase_crossings=_ro(wp), gain_margins=_ro(gms),
            gain_crossings=_ro(wg), phase_margins_deg=_ro(pms), delay_margins_s=_ro(dms),
            open_loop_unstable=Pi, encirclements=Ni, closed_loop_unstable=Zi,
            stable=cls_i.stable, omega=_ro(w_out), response=_ro(resp, complex),
            classification=cls_i))
    total = _st.combine([c.classification for c in chans if c.classification is not None])
    return LoopMargins(channels=tuple(chans), stable=total.stable,
                       warnings=tuple(dict.fromkeys(warnings)), classification=total)


@dataclass(frozen=True)
class _Classical:
    """One channel's classical margins without the stability margin (private: shared by
    :func:`loop_margins` and :func:`_one_channel_margins`)."""

    wp: np.ndarray
    wg: np.ndarray
    gms: np.ndarray
    pms: np.ndarray
    dms: np.ndarray
    gm: float
    gmw: float
    lgm: float
    lgmw: float
    pm: float
    pmw: float
    dm: float
    dmw: float
    Pi: int
    Ni: int
    Zi: int
    cls: Classification
    warnings: list[str]
    l_inf: complex | None


def _channel_classical(loop: Loop, an: _Analysis, i: int) -> _Classical:
    """Crossings, gain / phase / delay margins and the Nyquist count of channel ``i``."""
    warnings: list[str] = []
    wp, lp, wg, lg = _crossings(loop, an, i)
    wp, lp = _endpoint_crossings(loop, i, wp, lp)
    with np.errstate(divide="ignore"):
        gms = 1.0 / np.abs(lp)
    # a factor within 1e-9 of 1 is the boundary itself (GM = 1: the loop is marginal)
    up = gms >= 1.0 - _GM_TOL
    dn = gms <= 1.0 + _GM_TOL
    if up.any():
        k = int(np.argmin(np.where(up, gms, np.inf)))
        gm, gmw = float(gms[k]), float(wp[k])
    else:
        gm, gmw = math.inf, math.nan
    if dn.any():
        k = int(np.argmax(np.where(dn, gms, -np.inf)))
        lgm, lgmw = float(gms[k]), float(wp[k])
    else:
        lgm, lgmw = 0.0, math.nan
    pms = np.remainder(np.angle(lg, deg=True), 360.0) - 180.0
    with np.errstate(divide="ignore", invalid="ignore"):
        dms = np.where(wg > 0, np.radians(np.remainder(pms, 360.0)) / wg, np.inf)
    if pms.size:
        k = int(np.argmin(np.abs(pms)))
        pm, pmw = float(pms[k]), float(wg[k])
        k2 = int(np.argmin(dms))
        dm, dmw = float(dms[k2]), float(wg[k2])
    else:
        pm = pmw = dm = dmw = math.nan
        pm, dm = math.inf, math.inf
    Pi, Ni, Zi, cls_i, w_i = _channel_count(an, i)
    warnings += w_i
    if cls_i.verdict == _st.MARGINAL:
        warnings.append(f"channel {loop.channel_names[i]!r}: " + cls_i.reason())
    l_inf = _l_infinity(loop, i)
    if not cls_i.stable:
        # margins of a loop already on or beyond the boundary: no delay is tolerated
        dm, dmw = 0.0, math.nan
    elif l_inf is not None and abs(l_inf) >= 1.0:
        # |l(j∞)| >= 1: an extra delay of any size makes the loop neutral-type unstable
        dm, dmw = 0.0, math.inf
    return _Classical(wp=wp, wg=wg, gms=gms, pms=pms, dms=dms, gm=gm, gmw=gmw, lgm=lgm,
                      lgmw=lgmw, pm=pm, pmw=pmw, dm=dm, dmw=dmw, Pi=Pi, Ni=Ni, Zi=Zi,
                      cls=cls_i, warnings=warnings, l_inf=l_inf)


@dataclass(frozen=True)
class _OneChannel:
    """What :func:`aeroftc.regions.margin_dependence` reads of ``loop_margins(loop)``."""

    gain_margin: float
    gain_margin_frequency: float
    lower_gain_margin: float
    phase_margin_deg: float
    phase_margin_frequency: float
    delay_margin_s: float
    stable: bool  # the loop's flag, LoopMargins.stable (every channel's count)


def _one_channel_margins(loop: Loop, i: int) -> _OneChannel:
    """``loop_margins(loop)[i]``'s classical margins and ``loop_margins(loop).stable``,
    by the same code, without what they do not need: the other channels' crossings and
    every channel's stability margin (a scalar Brent search per grid minimum)."""
    _check_loop(loop)
    an = _build_analysis(loop)
    cc = _channel_classical(loop, an, i)
    classes = [cc.cls if j == i else _channel_count(an, j)[3]
               for j in range(loop.n_channels)]
    total = _st.combine(classes)
    return _OneChannel(gain_margin=cc.gm, gain_margin_frequency=cc.gmw,
                       lower_gain_margin=cc.lgm, phase_margin_deg=cc.pm,
                       phase_margin_frequency=cc.pmw, delay_margin_s=cc.dm,
                       stable=total.stable)


_GM_TOL = 1e-9


def _l_infinity(loop: Loop, i: int) -> complex | None:
    """``l_i(j∞)`` of a continuous loop (from the feedthroughs; ``None`` if discrete, or
    with delays on several channels, where it has no limit)."""
    if loop.is_discrete:
        return None
    if loop.n_channels > 1 and np.any(loop.delay > 0):
        return None
    D = np.diag(loop.gains) @ loop.controller.D @ loop.sampled_plant.D
    m = loop.n_channels
    if m == 1:
        return complex(D[0, 0])
    o = [k for k in range(m) if k != i]
    Mo = np.eye(m - 1) + D[np.ix_(o, o)]
    if abs(np.linalg.det(Mo)) < 1e-14:
        return None
    return complex(D[i, i] - D[i, o] @ np.linalg.solve(Mo, D[o, i]))


def _endpoint_crossings(loop: Loop, i: int, wp: np.ndarray,
                        lp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Add −180° crossings at the ends of the frequency axis, where ``l_i`` is real.

    At ω = 0, at the Nyquist frequency π/T of a discrete loop (z = −1) and at ω = ∞
    (``l_i(j∞)``, continuous loops) a negative real ``l_i`` is a phase crossing that no
    sign change of ``Im l_i`` brackets: ``0.4/(z + 0.2)`` has ``l(−1) = −0.5``, GM = 2.
    """
    ends: list[tuple[float, complex]] = []
    with np.errstate(all="ignore"):
        v0 = _l_at(loop, np.array([0.0]), i)[0]
    ends.append((0.0, v0))
    if loop.dt is not None:
        wn = math.pi / loop.dt
        with np.errstate(all="ignore"):
            ends.append((wn, _l_at(loop, np.array([wn]), i)[0]))
    elif not np.any(loop.delay > 0):
        li = _l_infinity(loop, i)
        if li is not None:
            ends.append((math.inf, li))
    add_w, add_l = [], []
    for w0, v in ends:
        if not np.isfinite(v) or abs(v) < _L_CROSS_FLOOR or v.real >= 0:
            continue
        if abs(v.imag) > 1e-9 * abs(v):
            continue
        if wp.size and np.any(np.abs(wp - w0) <= 1e-9 * max(1.0, w0 if math.isfinite(w0)
                                                             else 1.0)):
            continue
        add_w.append(w0)
        add_l.append(complex(v.real, 0.0))
    if not add_w:
        return wp, lp
    w_all = np.concatenate([wp, add_w])
    l_all = np.concatenate([lp, np.array(add_l, dtype=complex)])
    order = np.argsort(w_all, kind="stable")
    return w_all[order], l_all[order]


def _stability_margin(loop: Loop, an: _Analysis, i: int, l_inf: complex | None) -> float:
    """``min |1 + l_i(jω)|`` over ω in [0, ∞] (or up to π/T), refined beyond the grid.

    The grid's smallest local minima are each refined by bounded Brent minimisation
    between their neighbours, and ``|1 + l_i(j∞)|`` is included: the value is never
    larger than the true minimum by more than the minimiser's tolerance.
    """
    from scipy.optimize import minimize_scalar

    ax = _axis_points(an)
    w = an.s[ax].imag
    a = np.abs(1.0 + an.l[i, ax])
    ok = np.isfinite(a)
    if not ok.any():
        return math.nan
    best = float(a[ok].min())
    if l_inf is not None:
        best = min(best, abs(1.0 + l_inf))
    aa = np.where(ok, a, np.inf)
    left = np.concatenate([[np.inf], aa[:-1]])
    right = np.concatenate([aa[1:], [np.inf]])
    cand = np.nonzero((aa <= left) & (aa <= right) & ok)[0]
    cand = cand[np.argsort(aa[cand])[:4]]

    def f(x: float) -> float:
        with np.errstate(all="ignore"):
            v = abs(1.0 + _l_at(loop, np.array([x]), i)[0])
        return float(v) if math.isfinite(v) else math.inf

    for k in cand:
        lo, hi = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
        if not hi > lo:
            continue
        res = minimize_scalar(f, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12 * max(1.0, hi)})
        if res.fun < best:
            best = float(res.fun)
    return best


def _missed_crossings(w: np.ndarray, resp: np.ndarray, wp: np.ndarray, wg: np.ndarray,
                      name: str) -> list[str]:
    with np.errstate(all="ignore"):
        lm = np.log(np.abs(resp))
        im = resp.imag
    out = []
    ng_user = int(np.sum(np.sign(lm[:-1]) * np.sign(lm[1:]) < 0))
    inside_g = int(np.sum((wg >= w[0]) & (wg <= w[-1])))
    inside_p = int(np.sum((wp >= w[0]) & (wp <= w[-1])))
    neg = (resp.real[:-1] < 0) & (resp.real[1:] < 0)
    np_user = int(np.sum((np.sign(im[:-1]) * np.sign(im[1:]) < 0) & neg))
    if ng_user < inside_g or np_user < inside_p:
        out.append(f"channel {name!r}: omega is too coarse — it shows {ng_user} gain and "
                   f"{np_user} phase crossings where the refined grid finds {inside_g} and "
                   f"{inside_p}; the margins reported come from the refined grid")
    return out


# ---------------------------------------------------------------------------
# characteristic loci (eq. 13)


def _relative_perms(prev: np.ndarray, cur: np.ndarray) -> np.ndarray:
    """For each row k, the permutation ``c`` minimising ``Σ |prev[k, i] − cur[k, c[i]]|²``."""
    N, m = prev.shape
    if m == 1:
        return np.zeros((N, 1), dtype=int)
    if m <= 5:
        perms = np.array(list(itertools.permutations(range(m))))  # (m!, m)
        d = np.abs(prev[:, None, :] - cur[:, perms]) ** 2  # (N, m!, m)
        with np.errstate(invalid="ignore"):
            cost = np.nan_to_num(d.sum(axis=2), nan=np.inf)
        return perms[np.argmin(cost, axis=1)]
    out = np.tile(np.arange(m), (N, 1))
    for k in range(N):
        if np.isfinite(prev[k]).all() and np.isfinite(cur[k]).all():
            _, out[k] = linear_sum_assignment(np.abs(prev[k][:, None] - cur[k][None, :]) ** 2)
    return out


def _track(E: np.ndarray) -> np.ndarray:
    """Order eigenvalue sets (N, m) so that each column varies continuously.

    Consecutive sets are matched by the assignment minimising the total squared
    distance (exhaustively for m ≤ 5, else the Hungarian algorithm), so no two
    loci swap at near-crossings as long as the grid resolves them.  The best
    matching of two sets does not depend on their labels, so all consecutive
    matchings are computed at once and then composed.
    """
    N, m = E.shape
    if N < 2 or m == 1:
        return E.copy()
    rel = _relative_perms(E[:-1], E[1:])  # row k: E[k+1][rel[k, i]] continues E[k][i]
    # order[k] = rel[k-1][rel[k-2][... rel[0]]]: a prefix composition, by doubling
    order = np.vstack([np.arange(m)[None], rel])  # order[k] starts as rel[k-1]
    step = 1
    while step < N:
        # order[k] <- order[k] ∘ order[k - step] for k >= step
        head = order[:-step]
        tail = order[step:]
        order = np.vstack([order[:step], np.take_along_axis(tail, head, axis=1)])
        step *= 2
    return np.take_along_axis(E, order, axis=1)


@result
@dataclass(frozen=True, eq=False)
class CharacteristicLoci:
    """Characteristic loci: eigenvalues of ``L(jω)`` tracked over frequency.

    Attributes
    ----------
    omega : ndarray
    loci : ndarray, complex, shape (m, N)
        ``λ_i(L(jω))``; paper 2 (eq. 13) plots ``λ_i(W^u) = −λ_i``.
    half_turns : ndarray, shape (m,)
        Phase change of ``1 + λ_i`` along the upper half contour, in units of π
        (the loci of the lower half are the complex conjugates); their sum is the
        number of encirclements of −1 by all loci together.
    encirclements : int
        Counter-clockwise encirclements of −1 by the loci together (= those of
        the origin by ``det(I + L)``).
    open_loop_unstable, closed_loop_unstable : int
    stable : bool
    crossing_gains : tuple of ndarray
        Per locus: factors ``k = 1/|λ|`` at its crossings of the negative real axis —
        a common gain ``k`` on every channel puts that locus through −1.
    deciding : int
        The locus that decides: the one reaching −1 first as a common gain grows
        from 1 (smallest upward factor; if none, the one closest to −1).
    deciding_gain : float
        That factor (``inf`` if no locus crosses the negative real axis beyond −1).
    min_distance : ndarray, shape (m,)
        ``min |1 + λ_i(jω)|`` of each locus.
    warnings : tuple of str
    classification : Classification
        The shared verdict (a marginal loop is not stable).
    """

    omega: np.ndarray
    loci: np.ndarray
    half_turns: np.ndarray
    encirclements: int
    open_loop_unstable: int
    closed_loop_unstable: int
    stable: bool
    crossing_gains: tuple[np.ndarray, ...]
    deciding: int
    deciding_gain: float
    min_distance: np.ndarray
    warnings: tuple[str, ...]
    classification: Classification | None = None

    @property
    def verdict(self) -> str:
        """``"stable"``, ``"marginal"`` or ``"unstable"``."""
        return self.classification.verdict if self.classification else _st.UNSTABLE

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"half_turns": self.half_turns.tolist(), "encirclements": self.encirclements,
                "open_loop_unstable": self.open_loop_unstable,
                "closed_loop_unstable": self.closed_loop_unstable, "stable": self.stable,
                "verdict": self.verdict,
                "classification": self.classification.to_dict() if self.classification
                else None,
                "crossing_gains": [g.tolist() for g in self.crossing_gains],
                "deciding": self.deciding, "deciding_gain": self.deciding_gain,
                "min_distance": self.min_distance.tolist(), "warnings": list(self.warnings)}

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """The characteristic loci, −1 marked.

        Calls :func:`aeroftc.plots.plot_characteristic_loci` on this result
        and returns its ``Figure``.
        ``ax``: a matplotlib Axes to draw on (default: a new figure); ``kw`` go to the
        function.  matplotlib is imported only here: computing never needs it.
        """
        from .plots import plot_characteristic_loci

        return plot_characteristic_loci(self, ax=ax, **kw)


def _eig_stack(L: np.ndarray) -> np.ndarray:
    """Eigenvalues of each L[:, :, k] → (N, m); closed form for m ≤ 2."""
    m = L.shape[0]
    if m == 1:
        return L[0, 0][:, None].astype(complex)
    if m == 2:
        with np.errstate(all="ignore"):
            tr2 = 0.5 * (L[0, 0] + L[1, 1])
            det = L[0, 0] * L[1, 1] - L[0, 1] * L[1, 0]
            r = np.sqrt(tr2 * tr2 - det + 0j)
            a, b = tr2 + r, tr2 - r
            # the smaller root from the product, to avoid cancellation
            big = np.where(np.abs(a) >= np.abs(b), a, b)
            small = np.where(big != 0, det / np.where(big != 0, big, 1.0), 0.0)
        return np.stack([big, small], axis=1)
    Lt = np.moveaxis(L, 2, 0)
    out = np.full(Lt.shape[:2], complex(np.nan, np.nan))
    ok = np.isfinite(Lt).all(axis=(1, 2))
    if ok.any():
        out[ok] = np.linalg.eigvals(Lt[ok])
    return out


def _refined_loci(an: _Analysis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contour points, tracked eigenvalues (N, m); extra points where loci move fast."""
    key = "loci"
    if key in an.loop._cache:
        return an.loop._cache[key]
    loop = an.loop
    pieces = []
    for pc in an.pieces:
        t = pc.t.copy()
        Eraw = _eig_stack(pc.L)
        for _ in range(10):
            E = _track(Eraw)
            d = np.abs(np.diff(E, axis=0))
            scale = 0.1 * (1.0 + np.abs(E[:-1]))
            if E.shape[1] > 1:
                # steps well below the distance to the nearest other locus (so matching is
                # unambiguous), but no finer than 1e-3: closer loci are a near-degeneracy
                scale = np.minimum(scale, np.maximum(0.3 * _separation(E[:-1]), 1e-3))
            with np.errstate(invalid="ignore"):
                # loci this small cannot reach -1: ignore their fine motion
                big = np.abs(E[:-1]) > 1e-3
                bad = np.any((d > scale) & big, axis=1)
            bad &= np.isfinite(d).all(axis=1)
            if not bad.any() or t.size > _MAX_POINTS:
                break
            idx = np.nonzero(bad)[0]
            tm = 0.5 * (t[idx] + t[idx + 1])
            Em = _eig_stack(loop.transfer_at(pc.fn(tm)))
            order = np.argsort(np.concatenate([t, tm]), kind="stable")
            t = np.concatenate([t, tm])[order]
            Eraw = np.concatenate([Eraw, Em], axis=0)[order]
        pieces.append((pc.fn(t), np.full(t.size, pc.kind), Eraw))
    s = np.concatenate([p[0] for p in pieces])
    kind = np.concatenate([p[1] for p in pieces])
    E = _track(np.concatenate([p[2] for p in pieces], axis=0))
    res = (s, kind, E)
    an.loop._cache[key] = res
    return res


def _separation(E: np.ndarray) -> np.ndarray:
    m = E.shape[1]
    d = np.abs(E[:, :, None] - E[:, None, :]) + np.where(np.eye(m, dtype=bool), np.inf, 0)[None]
    return np.min(d, axis=2)


def _locus_crossings(loop: Loop, wa: np.ndarray, wb: np.ndarray, la: np.ndarray,
                     lb: np.ndarray) -> np.ndarray:
    """Real parts where loci cross the real axis inside [wa, wb] (bisection on Im λ; at
    each midpoint the eigenvalue continuing the locus is the one nearest the chord)."""
    if wa.size == 0:
        return np.zeros(0)
    wa, wb, la, lb = wa.copy(), wb.copy(), la.copy(), lb.copy()
    for _ in range(55):
        wm = 0.5 * (wa + wb)
        E = _eig_stack(loop.frequency_response_array(wm))  # (K, m)
        guess = 0.5 * (la + lb)
        j = np.argmin(np.abs(E - guess[:, None]), axis=1)
        lm = E[np.arange(wm.size), j]
        left = np.sign(lm.imag) == np.sign(la.imag)
        wa, la = np.where(left, wm, wa), np.where(left, lm, la)
        wb, lb = np.where(left, wb, wm), np.where(left, lb, lm)
        if np.all(wb - wa <= 4e-16 * np.maximum(wb, 1e-300)):
            break
    return 0.5 * (la.real + lb.real)


def characteristic_loci(loop: Loop, omega: object = None) -> CharacteristicLoci:
    """Characteristic loci ``λ_i(L(jω))`` (paper 2, method 3, eq. 13), tracked.

    The generalised Nyquist theorem: the closed loop is stable iff the loci
    together encircle −1 counter-clockwise ``P`` times (Desoer & Wang 1980;
    MacFarlane & Postlethwaite 1977).

    Examples
    --------
    >>> import numpy as np, control
    >>> P = control.ss([[-1.0, 0], [0, -2.0]], np.eye(2), np.eye(2), np.zeros((2, 2)))
    >>> cl = characteristic_loci(Loop(P, np.diag([1.0, 4.0])))
    >>> cl.stable, cl.encirclements
    (True, 0)
    """
    _check_loop(loop)
    if omega is None and "cl_result" in loop._cache:
        return loop._cache["cl_result"]
    an = _build_analysis(loop)
    warnings = list(an.warnings)
    s, kind, E = _refined_loci(an)
    one = 1.0 + E
    m = loop.n_channels
    half = np.zeros(m)
    for i in range(m):
        v = one[:, i]
        fin = np.isfinite(v) & (v != 0)
        ph = np.unwrap(np.angle(v[fin]))
        half[i] = (ph[-1] - ph[0]) / np.pi if ph.size else 0.0
    raw = float(half.sum())
    N = int(round(raw))
    if abs(raw - N) > 0.05:
        warnings.append(f"the loci's encirclement count {raw:.3f} is not close to an integer: "
                        "a closed-loop pole is near the boundary")
    Z = an.open_unstable - N
    ax = kind == "axis"
    w_auto = s[ax].imag
    Eax = E[ax]
    cg = []
    mind = np.zeros(m)
    best = (math.inf, 0)
    for i in range(m):
        lam = Eax[:, i]
        fin = np.isfinite(lam)
        lam_f, w_f = lam[fin], w_auto[fin]
        mind[i] = float(np.min(np.abs(1.0 + lam_f))) if lam_f.size else math.nan
        im = lam_f.imag
        k = np.nonzero((np.sign(im[:-1]) * np.sign(im[1:]) < 0) & (lam_f.real[:-1] < 0)
                       & (lam_f.real[1:] < 0))[0]
        x = _locus_crossings(loop, w_f[k], w_f[k + 1], lam_f[k], lam_f[k + 1])
        zero_cross = lam_f[(lam_f.imag == 0) & (lam_f.real < 0)].real
        vals = np.concatenate([x, zero_cross])
        vals = vals[np.abs(vals) >= _L_FLOOR]
        gains = np.sort(1.0 / np.abs(vals))
        cg.append(_ro(gains))
        up = gains[gains > 1.0]
        if up.size and up[0] < best[0]:
            best = (float(up[0]), i)
    if math.isinf(best[0]):
        best = (math.inf, int(np.nanargmin(mind)) if np.isfinite(mind).any() else 0)
    # the loci's count, with the boundary poles found from prod(1 + λ_i) = det(I + L)
    Nd, rawd = _winding(an.det)
    cls = _freq_class(an, Z, N, raw, [an.det], _det_fun(loop), an.det,
                      recount=(an.open_unstable - Nd, Nd, rawd))
    if cls.verdict == _st.MARGINAL:
        warnings.append(cls.reason())
    stable = cls.stable
    if omega is None:
        w_out, loci = w_auto, Eax.T
    else:
        w_out = _user_omega(omega, loop)
        Eu = _track(_eig_stack(loop.frequency_response_array(w_out)))
        loci = Eu.T
        d = np.abs(np.diff(Eu, axis=0))
        if Eu.shape[0] > 1 and np.nanmax(d / (1.0 + np.abs(Eu[:-1]))) > 0.5:
            warnings.append("omega is too coarse to track the loci continuously (a locus jumps "
                            "by more than half its size between neighbouring frequencies); the "
                            "verdict comes from the refined grid")
    res = CharacteristicLoci(
        omega=_ro(w_out), loci=_ro(loci, complex), half_turns=_ro(half), encirclements=N,
        open_loop_unstable=an.open_unstable, closed_loop_unstable=Z, stable=bool(stable),
        crossing_gains=tuple(cg), deciding=int(best[1]), deciding_gain=float(best[0]),
        min_distance=_ro(mind), warnings=tuple(dict.fromkeys(warnings)), classification=cls)
    if omega is None:
        loop._cache["cl_result"] = res
    return res


# ---------------------------------------------------------------------------
# the output (state) cut


@result
@dataclass(frozen=True, eq=False)
class OutputCut:
    """The loop cut at the plant outputs: ``P K`` (paper 2's ``W^y = W D``).

    Attributes
    ----------
    omega : ndarray
    eigenvalues : ndarray, complex, shape (p, N)
        Eigenvalues of ``P(jω) K(jω)`` (with delays and gains): the first
        ``min(m, p)`` rows matched to the input-cut loci, the rest the extra ones.
    extra_zeros : int
        ``|p − m|``: eigenvalues that are identically zero (rank ``P K ≤ m``).
    extra_max : float
        ``max |extra eigenvalue| / max(1, ‖P K‖)`` — numerically zero.
    match_error : float
        ``max |λ_i(P K) − λ_i(K P)| / max(1, |λ_i|)`` over the grid.
    det_error : float
        ``max |det(I + P K) − det(I + K P)| / max(1, |det|)`` (Sylvester's identity).
    encirclements, closed_loop_unstable : int
        Generalised Nyquist count of ``det(I + P K)`` — the same verdict as the input cut.
    stable : bool
    warnings : tuple of str
    classification : Classification
        The shared verdict of the count of ``det(I + P K)`` (a marginal loop is not stable).
    """

    omega: np.ndarray
    eigenvalues: np.ndarray
    extra_zeros: int
    extra_max: float
    match_error: float
    det_error: float
    encirclements: int
    closed_loop_unstable: int
    stable: bool
    warnings: tuple[str, ...]
    classification: Classification | None = None

    @property
    def verdict(self) -> str:
        """``"stable"``, ``"marginal"`` or ``"unstable"``."""
        return self.classification.verdict if self.classification else _st.UNSTABLE

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"extra_zeros": self.extra_zeros, "extra_max": self.extra_max,
                "match_error": self.match_error, "det_error": self.det_error,
                "encirclements": self.encirclements,
                "closed_loop_unstable": self.closed_loop_unstable, "stable": self.stable,
                "verdict": self.verdict,
                "classification": self.classification.to_dict() if self.classification
                else None,
                "warnings": list(self.warnings)}


def _match_sets(small: np.ndarray, big: np.ndarray, norm: np.ndarray) \
        -> tuple[np.ndarray, float, float]:
    """Match each of the k eigenvalues in ``small`` (N, k) to one in ``big`` (N, q), greedily
    by smallest distance (vectorised); returns ``big`` reordered (matched first), the largest
    relative mismatch and the largest relative size of the unmatched ones."""
    N, k = small.shape
    q = big.shape[1]
    d = np.abs(small[:, :, None] - big[:, None, :])
    d = np.where(np.isfinite(d), d, np.inf)
    taken = np.zeros((N, q), dtype=bool)
    col = np.zeros((N, k), dtype=int)
    used_row = np.zeros((N, k), dtype=bool)
    err = np.zeros(N)
    rows = np.arange(N)
    for _ in range(k):
        dd = np.where(used_row[:, :, None] | taken[:, None, :], np.inf, d)
        flat = np.argmin(dd.reshape(N, -1), axis=1)
        r, c = np.divmod(flat, q)
        col[rows, r] = c
        used_row[rows, r] = True
        taken[rows, c] = True
        e = dd.reshape(N, -1)[rows, flat] / np.maximum(1.0, np.abs(small[rows, r]))
        err = np.maximum(err, np.where(np.isfinite(e), e, 0.0))
    ordered = np.full(big.shape, complex(np.nan, np.nan))
    ordered[:, :k] = np.take_along_axis(big, col, axis=1)
    if q > k:
        rest = np.argsort(taken, axis=1, kind="stable")[:, :q - k]
        extra = np.take_along_axis(big, rest, axis=1)
        ordered[:, k:] = extra
        with np.errstate(invalid="ignore"):
            rel = np.abs(extra).max(axis=1) / norm
        extra_max = float(np.nanmax(rel)) if np.isfinite(rel).any() else math.nan
    else:
        extra_max = 0.0
    fin = np.isfinite(small).all(axis=1) & np.isfinite(big).all(axis=1)
    return ordered, float(err[fin].max()) if fin.any() else math.nan, extra_max


def _output_count(an: _Analysis) -> tuple[np.ndarray, int, float, Classification]:
    """P K on the contour and the Nyquist count of det(I + P K)."""
    if "output" in an.loop._cache:
        return an.loop._cache["output"]
    p = an.loop.n_outputs
    Lo_c = an.loop.transfer_at(an.s, at="output")  # (p, p, Nc)
    with np.errstate(all="ignore"):
        det_o = _safe_det(np.eye(p) + np.moveaxis(Lo_c, 2, 0))
    N, raw = _winding(det_o)
    loop = an.loop

    def fun(x: np.ndarray) -> np.ndarray:
        Lo = loop.transfer_at(x, at="output")
        with np.errstate(all="ignore"):
            return _safe_det(np.eye(p) + np.moveaxis(Lo, 2, 0))

    cls = _freq_class(an, an.open_unstable - N, N, raw, [det_o], fun, det_o)
    res = (Lo_c, N, raw, cls)
    an.loop._cache["output"] = res
    return res


def output_cut(loop: Loop, omega: object = None) -> OutputCut:
    """The output (state-vector) cut ``P K`` compared with the input cut ``K P``.

    Paper 2 (section 1.4): ``W^y = W D`` has rank ≤ m, so ``p − m`` of its
    eigenvalues are zero and the others equal those of ``W^u = D W``; both cuts
    give the same boundary.  Here shown numerically on the frequency grid, and
    the Nyquist count of ``det(I + P K)`` computed along the same contour.

    Examples
    --------
    >>> import numpy as np
    >>> oc = output_cut(Loop(np.ones((3, 1)) * 0.5, np.ones((1, 3))))
    >>> oc.extra_zeros, oc.stable
    (2, True)
    """
    _check_loop(loop)
    an = _build_analysis(loop)
    warnings = list(an.warnings)
    m, p = loop.n_channels, loop.n_outputs
    Lo_c, N, raw, cls = _output_count(an)
    if cls.verdict == _st.MARGINAL:
        warnings.append(cls.reason())
    Z = an.open_unstable - N
    if omega is None:
        ax = _axis_points(an)
        w = an.s[ax].imag
        Li = an.L[:, :, ax]
        Lo = Lo_c[:, :, ax]
    else:
        w = _user_omega(omega, loop)
        Li = loop.frequency_response_array(w)
        Lo = loop.output_frequency_response_array(w)
    Ei = _eig_stack(Li)  # (N, m)
    Eo = _eig_stack(Lo)  # (N, p)
    big, small = (Eo, Ei) if p >= m else (Ei, Eo)
    with np.errstate(all="ignore"):
        norm = np.maximum(1.0, np.abs(np.moveaxis(Lo if p >= m else Li, 2, 0)).sum(axis=(1, 2)))
        ordered, match_err, extra_max = _match_sets(small, big, norm)
    with np.errstate(all="ignore"):
        di = _safe_det(np.eye(m) + np.moveaxis(Li, 2, 0))
        do = _safe_det(np.eye(p) + np.moveaxis(Lo, 2, 0))
        ok = np.isfinite(di) & np.isfinite(do)
        det_err = float(np.max(np.abs(di[ok] - do[ok]) / np.maximum(1.0, np.abs(di[ok])))) \
            if ok.any() else math.nan
    return OutputCut(omega=_ro(w), eigenvalues=_ro(ordered.T, complex), extra_zeros=abs(p - m),
                     extra_max=extra_max, match_error=match_err, det_error=det_err,
                     encirclements=N, closed_loop_unstable=Z, stable=cls.stable,
                     warnings=tuple(dict.fromkeys(warnings)), classification=cls)


# ---------------------------------------------------------------------------


def classify(loop: Loop, method: str = "poles", *,
             pade_order: int | None = None) -> Classification:
    """The closed loop's stability class — stable, marginal or unstable — by ``method``.

    One definition for every method (:mod:`aeroftc._stability`): a closed-loop pole
    farther than ``1e-9·max(1, max|p|)`` inside the boundary is stable, one within that
    band of it (s = 0, ±jω, |z| = 1) is marginal — never stable — and one beyond it
    unstable.  ``"poles"`` classifies the closed-loop eigenvalues with their numerical
    uncertainty (a near-defective cluster is judged by its centroid; poles whose side
    cannot be decided give "marginal" with ``uncertain=True``).  The frequency methods
    classify from their own functions: the Nyquist count ``Z = P − N`` for the poles
    inside the contour, the phase change along each indentation for poles sitting at
    open-loop poles on the boundary, and Newton's method on the function for zeros near
    the frequency axis.

    Examples
    --------
    >>> import control
    >>> loop = Loop(control.tf([1.0], [1.0, 0.0]), 0.0)   # an integrator, switched off
    >>> [classify(loop, m).verdict for m in METHODS]
    ['marginal', 'marginal', 'marginal', 'marginal', 'marginal']
    """
    _check_loop(loop)
    if not isinstance(method, str):
        raise type_error(LoopError)(f"method is {describe(method)}; expected one of "
                                    f"{list(METHODS)} (a string)")
    if method == "poles":
        return _pole_classification(loop, pade_order)
    if method not in METHODS:
        raise LoopError(f"unknown method {method!r}; expected one of {list(METHODS)}")
    an = _build_analysis(loop)
    if method == "return_difference":
        return _rd_class(an)
    if method == "loop_at_a_time":
        return _st.combine([_channel_count(an, i)[3] for i in range(loop.n_channels)])
    if method == "characteristic_loci":
        c = characteristic_loci(loop).classification
        assert c is not None
        return c
    return _output_count(an)[3]


def is_stable(loop: Loop, method: str = "poles", *, pade_order: int | None = None) -> bool:
    """Is the closed loop (asymptotically) stable, judged by ``method``?

    ``classify(loop, method).stable`` (see :func:`classify`): a marginal loop — a
    closed-loop pole within ``1e-9·max(1, max|p|)`` of the boundary, or poles whose
    side cannot be decided numerically — is not stable.

    Parameters
    ----------
    loop : Loop
    method : {"poles", "return_difference", "loop_at_a_time", "characteristic_loci",
              "output_cut"}
        ``"poles"``: the closed-loop poles (delays by Padé of ``pade_order``).
        The others: the frequency methods' verdicts (exact delays).

    Examples
    --------
    >>> import control
    >>> loop = Loop(control.tf([2.0], [1.0, -1.0]), 1.0)
    >>> [is_stable(loop, m) for m in METHODS]
    [True, True, True, True, True]
    """
    return classify(loop, method, pade_order=pade_order).stable
