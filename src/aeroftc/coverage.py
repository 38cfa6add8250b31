"""Failure coverage: every combination of failed surfaces, reconfigured at once.

For every set of up to ``k`` completely failed surfaces, :func:`coverage`
answers the questions paper 1 leaves open for a single failure: what is the
rank of ``B_f``, which law of the family (eq. 28) is selected, or why is the
failure *not compensable*; its power ``μ`` (eq. 26) and error ``ε`` (eq. 27,
the true residual ``‖B − B_f H‖_F``); the exact worst-case deflection ratio over
the command envelope; and, when a feedback controller is given, whether the
reconfigured closed loop is stable and how large its disk margins are.

The results are the same as :func:`aeroftc.reconfigure` called on each failure
set (``tests/test_coverage.py`` checks every one of the airliner's 255 sets), but
computed batched across failure sets, in chunks of bounded working memory
(:data:`CHUNK_BYTES`): one stacked ``numpy.linalg.svd`` per chunk, the powers and
errors of the whole family from the singular values and ``‖u_jᵀ ΔB‖`` (no
residual matrix per law), and the worst-case deflections as ``H·mid ± |H|·half``
over the envelope box.  Memory is estimated before anything is allocated
(:func:`coverage_memory`) and a run past ``max_memory`` is refused.

The set of *all* surfaces failed is reported as not compensable (``B_f = 0``)
rather than raised as an error.
"""

from __future__ import annotations

import csv
import functools
import io
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._io import write_atomic
from ._results import result
from ._validation import nonnegative, real_number
from .controller import Controller
from .errors import ReconfigurationError, type_error
from .model import Aircraft
from .reconfiguration import (
    DUPLICATE_RTOL,
    box_extremes,
    limit_use,
    resolve_envelope,
    resolve_problem,
)

if TYPE_CHECKING:  # annotations of .plot only: matplotlib is imported on use
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["Coverage", "CoverageEntry", "coverage", "coverage_memory"]


@result
@dataclass(frozen=True)
class CoverageEntry:
    """One failure set of a :class:`Coverage` run.

    Attributes
    ----------
    failed : tuple of str
        Names of the failed surfaces.
    rank : int
        Numerical rank of ``B_f``.
    compensable : bool
        An admissible law exists (paper 1's selection rule).
    selected_xi : int or None
        ``ξ`` of the selected law, None when not compensable.
    mu, eps : float
        Power and error of the selected law (``nan`` when not compensable).
    worst_case_ratio : float
        Worst-case needed/available deflection of the selected law over the
        envelope (``nan`` when not compensable or no limits are known; ``inf``
        when a surface with a limit at 0 is asked past it).
    within_limits : bool or None
        The selected law keeps every surface inside its limits for every
        command in the envelope.
    pinv_mu, pinv_eps, pinv_worst_case_ratio : float
        The same for the pseudo-inverse law ``ξ = 0`` (eq. 17).
    reason : str
        Why the law was selected, or why none was.
    stable : bool or None
        Closed-loop stability of the reconfigured aircraft with the control
        law (None without a law or when not compensable).
    disk_margin : float or None
        Multiloop input disk margin ``α`` (guaranteed, lower bound) of that loop.
    """

    failed: tuple[str, ...]
    rank: int
    compensable: bool
    selected_xi: int | None
    mu: float
    eps: float
    worst_case_ratio: float
    within_limits: bool | None
    pinv_mu: float
    pinv_eps: float
    pinv_worst_case_ratio: float
    reason: str
    stable: bool | None = None
    disk_margin: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (non-finite numbers as ``None``)."""
        def fin(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "failed": list(self.failed), "rank": self.rank, "compensable": self.compensable,
            "selected_xi": self.selected_xi, "mu": fin(self.mu), "eps": fin(self.eps),
            "worst_case_ratio": fin(self.worst_case_ratio),
            "worst_case_ratio_infinite": bool(self.worst_case_ratio == np.inf),
            "within_limits": self.within_limits,
            "pinv_mu": fin(self.pinv_mu), "pinv_eps": fin(self.pinv_eps),
            "pinv_worst_case_ratio": fin(self.pinv_worst_case_ratio),
            "stable": self.stable, "disk_margin": fin(self.disk_margin),
            "reason": self.reason,
        }


CSV_COLUMNS = ("failed", "n_failed", "rank", "compensable", "selected_xi", "mu", "eps",
               "worst_case_ratio", "within_limits", "pinv_mu", "pinv_eps",
               "pinv_worst_case_ratio", "stable", "disk_margin", "reason")


@result
@dataclass(frozen=True, eq=False)
class Coverage:
    """Result of :func:`coverage`: every failure set, batched arrays and per-set entries.

    Attributes
    ----------
    model : str
    surfaces : tuple of str
    max_failures : int
    mu_max, eps_max : float
        Admissible power (default ``‖B‖_F``) and error (``inf`` if not given).
    eps_max_rel : float or None
        Admissible error relative to each set's ``‖ΔB‖_F``, if given.
    eps_limit : ndarray, shape (S,)
        The admissible error actually applied to each set.
    failed_mask : ndarray of bool, shape (S, n)
        Row ``s``: which surfaces failed in set ``s`` (sets ordered by size, then
        lexicographically by surface index).
    rank : ndarray of int, shape (S,)
    singular_values : ndarray, shape (S, min(m, n))
    mu, eps : ndarray, shape (S, min(m, n))
        ``μ(ξ)``, ``ε(ξ)`` of every law of every set (``nan`` for ``ξ >= rank``).
    admissible, duplicate, within_limits : ndarray of bool, shape (S, min(m, n))
    worst_case_ratio : ndarray, shape (S, min(m, n))
        Worst-case needed/available deflection ratio of every law.
    selected_xi : ndarray of int, shape (S,)
        ``-1`` when not compensable.
    H : ndarray, shape (S, n, n)
        The selected law's reconfiguration matrix (``nan`` when not compensable).
    stable : ndarray of object (bool or None), shape (S,)
        Closed-loop verdicts with the control law (all None without a law).
    disk_margin : ndarray, shape (S,)
        Multiloop input disk margins with the control law (``nan`` without).
    """

    model: str
    surfaces: tuple[str, ...]
    max_failures: int
    mu_max: float
    eps_max: float
    eps_max_rel: float | None
    eps_limit: np.ndarray
    failed_mask: np.ndarray
    rank: np.ndarray
    singular_values: np.ndarray
    mu: np.ndarray
    eps: np.ndarray
    admissible: np.ndarray
    duplicate: np.ndarray
    worst_case_ratio: np.ndarray
    within_limits: np.ndarray
    selected_xi: np.ndarray
    H: np.ndarray
    stable: np.ndarray
    disk_margin: np.ndarray

    # -- access --------------------------------------------------------------
    @functools.cached_property
    def reasons(self) -> tuple[str, ...]:
        """Why each set's law was selected, or why none was (the words of ``reconfigure``)."""
        all_failed = np.asarray(self.failed_mask.all(axis=1))
        return tuple(_reason(int(self.selected_xi[i]), self.mu[i], self.eps[i],
                             int(self.rank[i]), self.mu_max, float(self.eps_limit[i]),
                             bool(all_failed[i])) for i in range(len(self)))

    def __len__(self) -> int:
        return int(self.failed_mask.shape[0])

    @property
    def sets(self) -> tuple[tuple[str, ...], ...]:
        """The failure sets, as tuples of surface names."""
        names = np.array(self.surfaces, dtype=object)
        return tuple(tuple(names[row]) for row in self.failed_mask)

    @property
    def compensable(self) -> np.ndarray:
        """Boolean array, shape (S,): an admissible law was selected."""
        return self.selected_xi >= 0

    def index(self, failed: Sequence[str] | str) -> int:
        """Row of the failure set ``failed`` (names, in any order)."""
        names = [failed] if isinstance(failed, str) else list(failed)
        if isinstance(failed, str) and "," in failed:
            names = [t.strip() for t in failed.split(",") if t.strip()]
        mask = np.zeros(len(self.surfaces), dtype=bool)
        for nm in names:
            if nm not in self.surfaces:
                raise ReconfigurationError(f"unknown surface {nm!r}; known surfaces: "
                                           f"{', '.join(self.surfaces)}")
            mask[self.surfaces.index(nm)] = True
        hit = np.flatnonzero((self.failed_mask == mask).all(axis=1))
        if hit.size == 0:
            raise ReconfigurationError(f"the failure set {sorted(names)} is not in this coverage "
                                       f"run (max_failures={self.max_failures}); rerun with a "
                                       "larger max_failures")
        return int(hit[0])

    def entry(self, i: int) -> CoverageEntry:
        """The :class:`CoverageEntry` of row ``i``."""
        sel = int(self.selected_xi[i])
        r = int(self.rank[i])

        def at(arr: np.ndarray, xi: int) -> float:
            return float(arr[i, xi]) if 0 <= xi < r else float("nan")

        wl = None
        if sel >= 0 and not np.isnan(self.worst_case_ratio[i, sel]):
            wl = bool(self.within_limits[i, sel])
        st = self.stable[i]
        dm = float(self.disk_margin[i])
        return CoverageEntry(
            failed=self.sets[i], rank=r, compensable=sel >= 0,
            selected_xi=None if sel < 0 else sel,
            mu=at(self.mu, sel), eps=at(self.eps, sel),
            worst_case_ratio=at(self.worst_case_ratio, sel), within_limits=wl,
            pinv_mu=at(self.mu, 0), pinv_eps=at(self.eps, 0),
            pinv_worst_case_ratio=at(self.worst_case_ratio, 0),
            reason=self.reasons[i], stable=None if st is None else bool(st),
            disk_margin=None if np.isnan(dm) else dm)

    @property
    def entries(self) -> tuple[CoverageEntry, ...]:
        """Every failure set as a :class:`CoverageEntry`."""
        return tuple(self.entry(i) for i in range(len(self)))

    def summary(self) -> dict[str, int]:
        """Counts per number of failed surfaces: sets, compensable, within limits (and
        stable, when the run had a control law)."""
        out: dict[str, int] = {}
        n_failed = self.failed_mask.sum(axis=1)
        for k in range(1, self.max_failures + 1):
            rows = n_failed == k
            comp = rows & self.compensable
            sel = np.where(self.selected_xi >= 0, self.selected_xi, 0)
            wl = self.within_limits[np.arange(len(self)), sel] & comp
            out[f"{k}_sets"] = int(rows.sum())
            out[f"{k}_compensable"] = int(comp.sum())
            out[f"{k}_within_limits"] = int(wl.sum())
            if any(s is not None for s in self.stable):      # only with a control law
                stable = np.array([s is True for s in self.stable])
                out[f"{k}_stable"] = int((stable & comp).sum())
        return out

    # -- export --------------------------------------------------------------
    def rows(self) -> list[dict[str, Any]]:
        """One flat dictionary per failure set (the CSV columns)."""
        out = []
        for e in self.entries:
            out.append({
                "failed": "+".join(e.failed), "n_failed": len(e.failed), "rank": e.rank,
                "compensable": e.compensable, "selected_xi": e.selected_xi,
                "mu": e.mu, "eps": e.eps, "worst_case_ratio": e.worst_case_ratio,
                "within_limits": e.within_limits, "pinv_mu": e.pinv_mu, "pinv_eps": e.pinv_eps,
                "pinv_worst_case_ratio": e.pinv_worst_case_ratio, "stable": e.stable,
                "disk_margin": e.disk_margin, "reason": e.reason,
            })
        return out

    def table(self) -> str:
        """A plain-text table, one line per failure set (for a terminal or a notebook).

        Examples
        --------
        >>> import aeroftc
        >>> print(aeroftc.coverage(aeroftc.airliner(), 1).table().splitlines()[4])
        stabilizer          6    3   2.591     0.11    inf   no
        """
        def f(x: float | None, d: int = 4) -> str:
            if x is None or isinstance(x, float) and math.isnan(x):
                return "—"
            return "inf" if x == math.inf else f"{x:.{d}g}"

        head = f"{'failed':<16} {'rank':>4} {'ξ':>4} {'μ':>7} {'ε':>8} {'need':>6} {'in':>4}"
        law = any(s is not None for s in self.stable)
        if law:
            head += f" {'stable':>6} {'α':>6}"
        lines = [head + "  note", "-" * (len(head) + 6)]
        for e in self.entries:
            wl = "—" if e.within_limits is None else ("yes" if e.within_limits else "no")
            row = (f"{'+'.join(e.failed):<16} {e.rank:>4} "
                   f"{'—' if e.selected_xi is None else e.selected_xi:>4} {f(e.mu):>7} "
                   f"{f(e.eps, 3):>8} {f(e.worst_case_ratio, 3):>6} {wl:>4}")
            if law:
                st = "—" if e.stable is None else ("yes" if e.stable else "NO")
                row += f" {st:>6} {f(e.disk_margin, 3):>6}"
            if not e.compensable:
                row += "  " + e.reason.removeprefix("not compensable: ")
            lines.append(row.rstrip())
        return "\n".join(lines)

    def to_csv(self, path: str | Path | None = None, *, overwrite: bool = False) -> str:
        """The table as CSV text; empty cells for None/nan.

        With ``path`` the text is also written there (atomically; an existing
        file is kept unless ``overwrite=True``).
        """
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(CSV_COLUMNS)
        for row in self.rows():
            cells = []
            for c in CSV_COLUMNS:
                v = row[c]
                if v is None or isinstance(v, float) and math.isnan(v):
                    cells.append("")
                elif isinstance(v, float):
                    cells.append(repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf"))
                else:
                    cells.append(str(v))
            w.writerow(cells)
        text = buf.getvalue()
        if path is not None:
            write_atomic(path, text, overwrite=overwrite, error=ReconfigurationError)
        return text

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (the ``aeroftc coverage --json`` object)."""
        return {
            "model": self.model, "surfaces": list(self.surfaces),
            "max_failures": self.max_failures, "mu_max": self.mu_max,
            "eps_max": self.eps_max if math.isfinite(self.eps_max) else None,
            "eps_max_rel": self.eps_max_rel,
            "summary": self.summary(),
            "sets": [e.to_dict() for e in self.entries],
        }

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """The failure-coverage heat map (``value=`` chooses the colour).

        Calls :func:`aeroftc.plots.plot_coverage` on this result and returns its ``Figure``.
        ``ax``: a matplotlib Axes to draw on (default: a new figure); ``kw`` go to the
        function.  matplotlib is imported only here: computing never needs it.
        """
        from .plots import plot_coverage

        return plot_coverage(self, ax=ax, **kw)


@functools.lru_cache(maxsize=32)
def _failure_masks(n: int, max_failures: int) -> np.ndarray:
    """Every set of 1..max_failures of n surfaces, by size then lexicographically (read-only)."""
    combos = [c for k in range(1, max_failures + 1) for c in itertools.combinations(range(n), k)]
    out = np.zeros((len(combos), n), dtype=bool)
    rows = np.repeat(np.arange(len(combos)), [len(c) for c in combos])
    out[rows, np.fromiter(itertools.chain.from_iterable(combos), dtype=int)] = True
    out.setflags(write=False)
    return out


#: Working memory of one chunk of failure sets (the results are kept in full; see
#: :func:`coverage_memory`).
CHUNK_BYTES = 16 * 2**20
#: Default refusal threshold for :func:`coverage`'s ``max_memory``.
DEFAULT_MAX_MEMORY = 4 * 2**30


def _n_sets(n: int, kmax: int) -> int:
    return sum(math.comb(n, k) for k in range(1, kmax + 1))


def _chunk_bytes_per_set(m: int, n: int, limits: bool) -> int:
    """Peak working bytes of one failure set inside :func:`_coverage_chunk` (counted from
    its arrays: B_f, ΔB, the thin SVD, Uᵀ ΔB, the projection residual, G, and with limits
    the laws of every ξ with their absolute values and the extreme deflections)."""
    p = min(m, n)
    floats = 4 * m * n + m * p + p * n + 3 * p * n + 16 * p + 3 * n * n
    if limits:
        floats += 3 * p * n * n + 6 * p * n
    return 8 * floats


def _chunk_rows(m: int, n: int, limits: bool) -> int:
    return max(1, CHUNK_BYTES // _chunk_bytes_per_set(m, n, limits))


def coverage_memory(n_sets: int, m: int, n: int, *, limits: bool = True) -> int:
    """Bytes :func:`coverage` allocates for ``n_sets`` failure sets of an ``m x n`` ``B``.

    The results are kept for every set (``H``: ``n²`` numbers; ``μ``, ``ε``, the
    singular values, the worst-case ratios and three flags: ``min(m, n)`` each; the
    failure mask), plus the working memory of one chunk (at most
    :data:`CHUNK_BYTES`, or one set's if larger).  ``coverage`` refuses a run whose
    estimate exceeds ``max_memory`` before allocating anything.
    """
    p = min(m, n)
    result = n_sets * (8 * (n * n + 4 * p + 4) + 3 * p + n + 8)
    return result + max(CHUNK_BYTES, _chunk_bytes_per_set(m, n, limits))


def _memory_limit(max_memory: float | None) -> float:
    if max_memory is None:
        return float(DEFAULT_MAX_MEMORY)
    v = real_number(max_memory, "max_memory", error=ReconfigurationError, finite=False)
    if not v > 0:
        raise ReconfigurationError(f"max_memory is {max_memory!r}; expected a positive number "
                                   "of bytes")
    return v


def _coverage_chunk(B: np.ndarray, mask: np.ndarray, rank_tol: float | None, mu_lim: float,
                    eps_lim: float, eps_max_rel: float | None,
                    env: tuple[np.ndarray, np.ndarray] | None,
                    lims: tuple[np.ndarray, np.ndarray] | None,
                    out: tuple[np.ndarray, ...]) -> None:
    """Every law of the failure sets ``mask (c, n)``, written into the slices ``out``.

    No per-law residual is formed.  With ``B_f = U Σ Vᵀ`` (thin SVD) and
    ``C = Uᵀ ΔB`` (rows ``c_j = u_jᵀ ΔB``, eq. 10), the law keeping ``k`` directions,
    ``H_k = I + Σ_{j<k} v_j c_jᵀ / σ_j`` (eq. 12), leaves the residual
    ``B − B_f H_k = ΔB − Σ_{j<k} u_j c_jᵀ``, so (eq. 27)
    ``ε_k² = ‖ΔB − U C‖_F² + Σ_{j>=k} ‖c_j‖²`` — a sum of non-negative terms
    (no cancellation) — and ``μ_k² = Σ_{j<k} ‖c_j‖² / σ_j²`` (eq. 26).
    """
    (r_out, s_out, mu_out, eps_out, adm_out, dup_out, ratio_out, inside_out, sel_out,
     H_out, eps_set_out) = out
    c, n = mask.shape
    m = B.shape[0]
    p = min(m, n)
    healthy = ~mask
    Bf = B[None, :, :] * healthy[:, None, :]             # (c, m, n)
    dB = B[None, :, :] * mask[:, None, :]                # ΔB = B − B_f
    U, s, Vt = np.linalg.svd(Bf, full_matrices=False)    # (c, m, p), (c, p), (c, p, n)
    smax = s[:, 0]
    tol = max(m, n) * np.finfo(float).eps * smax if rank_tol is None else np.full(c, rank_tol)
    r = (s > tol[:, None]).sum(axis=1)                   # (c,)
    j = np.arange(p)
    live = j[None, :] < r[:, None]                       # (c, p): direction j kept at xi = 0
    C = np.matmul(np.swapaxes(U, 1, 2), dB)              # (c, p, n): u_jᵀ ΔB (eq. 10)
    R0 = dB - np.matmul(U, C)                            # ΔB outside the range of U
    r0sq = (R0 * R0).sum(axis=(1, 2))                    # (c,)
    del R0
    c_sq = (C * C).sum(axis=2)                           # (c, p): ‖u_jᵀ ΔB‖²
    tail = np.cumsum(c_sq[:, ::-1], axis=1)[:, ::-1]     # tail[:, k] = Σ_{j>=k} ‖c_j‖²
    tail = np.concatenate([tail[:, 1:], np.zeros((c, 1))], axis=1)  # Σ_{j>=k+1}: k+1 kept
    eps_k = np.sqrt(r0sq[:, None] + tail)                # (c, p): k = 1..p kept directions
    s_safe = np.where(live, s, 1.0)
    G = np.where(live[:, :, None], C / s_safe[:, :, None], 0.0)   # Σ⁻¹ Uᵀ ΔB (eq. 12)
    cs = np.cumsum((G * G).sum(axis=2), axis=1)          # (c, p): ‖G_{1:k}‖²
    c_norm = np.sqrt(c_sq)                               # (c, p)
    dB_norm = np.linalg.norm(dB, axis=(1, 2))            # (c,)

    # Work in k-space (k = r − xi kept directions, column k − 1), then reindex to xi.
    xi = j[None, :]
    valid = xi < r[:, None]                              # (c, p)
    k_idx = np.clip(r[:, None] - xi - 1, 0, p - 1)
    mu = np.where(valid, np.sqrt(np.take_along_axis(cs, k_idx, axis=1)), np.nan)
    eps = np.where(valid, np.take_along_axis(eps_k, k_idx, axis=1), np.nan)
    dup_row = np.take_along_axis(c_norm, np.clip(r[:, None] - xi, 0, p - 1), axis=1)
    duplicate = valid & (xi > 0) & (dup_row <= DUPLICATE_RTOL
                                    * np.maximum(dB_norm, 1e-300)[:, None])
    eps_set = np.full(c, eps_lim)
    if eps_max_rel is not None:
        eps_set = np.minimum(eps_set, float(eps_max_rel) * dB_norm)
    with np.errstate(invalid="ignore"):
        admissible = valid & (mu <= mu_lim) & (eps <= eps_set[:, None])
    selected = np.where(admissible.any(axis=1), np.argmax(admissible, axis=1), -1)

    keep = healthy.astype(float)[:, :, None]             # zero the rows of failed surfaces
    eye = np.eye(n)
    if env is not None and lims is not None:
        # H of every k (eq. 12), laid out (k, set, n, n) so that the running sum over the
        # kept directions adds whole contiguous blocks
        # (the rows of failed surfaces are zeroed through v_j, the identity's through its
        # diagonal: the same numbers as (I + Σ v_j g_jᵀ) · keep, two passes fewer)
        Vk = np.swapaxes(Vt, 0, 1) * healthy[None]       # (p, c, n)
        Hk = np.empty((p, c, n, n))
        np.multiply(Vk[:, :, :, None], np.swapaxes(G, 0, 1)[:, :, None, :], out=Hk)
        for k in range(1, p):                            # running sum, block by block
            Hk[k] += Hk[k - 1]
        diag = np.arange(n)
        Hk[:, :, diag, diag] += healthy[None].astype(float)
        ratio_k, inside_k = (a.T for a in _batched_worst_case(Hk, env, lims))   # (c, p)
        ratio = np.where(valid, np.take_along_axis(ratio_k, k_idx, axis=1), np.nan)
        inside = valid & np.take_along_axis(inside_k, k_idx, axis=1)
        k_sel = np.clip(r - np.maximum(selected, 0) - 1, 0, p - 1)
        H = Hk[k_sel, np.arange(c)]
        del Hk
    else:
        acc = np.zeros((c, n, n))                        # Σ_{j<k} v_j g_jᵀ, one j at a time
        term = np.empty((c, n, n))
        ratio = np.full((c, p), np.nan)
        inside = np.zeros((c, p), dtype=bool)
        n_kept = np.where(selected >= 0, r - selected, 0)
        Gk = np.where(j[None, :, None] < n_kept[:, None, None], G, 0.0)
        for k in range(p):
            np.multiply(Vt[:, k, :, None], Gk[:, k, None, :], out=term)
            acc += term
        H = acc + eye
        H *= keep
    H_out[:] = np.where((selected >= 0)[:, None, None], H, np.nan)
    r_out[:], s_out[:], mu_out[:], eps_out[:] = r, s, mu, eps
    adm_out[:], dup_out[:], ratio_out[:], inside_out[:] = admissible, duplicate, ratio, inside
    sel_out[:], eps_set_out[:] = selected, eps_set


def _reason(sel: int, mu: np.ndarray, eps: np.ndarray, r: int, mu_lim: float,
            eps_lim: float, all_failed: bool) -> str:
    """The same words as :func:`aeroftc.reconfigure` (plus the rank-0 cases)."""
    if r == 0:
        if all_failed:
            return ("not compensable: every surface has failed (B_f = 0); nothing is left to "
                    "reconfigure onto")
        return ("not compensable: the healthy surfaces have no effectiveness (rank(B_f) = 0); no "
                "law can redistribute the failed channels")
    if sel >= 0:
        reason = f"xi={sel} is the first law with power mu={mu[sel]:.5g} <= mu_max={mu_lim:.5g}"
        if np.isfinite(eps_lim):
            reason += f" and error eps={eps[sel]:.3g} <= eps_max={eps_lim:.3g}"
        return reason
    ok = np.flatnonzero(mu[:r] <= mu_lim)
    if ok.size == 0:
        return (f"not compensable: no law has power <= mu_max={mu_lim:.5g} (smallest "
                f"mu={mu[r - 1]:.5g} at xi={r - 1})")
    k = int(ok[0])
    return (f"not compensable: the first law within the power limit (xi={k}, mu={mu[k]:.5g}) "
            f"has error eps={eps[k]:.3g} > eps_max={eps_lim:.3g}")


def _batched_worst_case(H: np.ndarray, env: tuple[np.ndarray, np.ndarray],
                        lims: tuple[np.ndarray, np.ndarray], rtol: float = 1e-9,
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Worst-case ratio and within-limits flag of stacked laws ``H (..., n, n_cmd)``.

    The arithmetic of :func:`aeroftc.worst_case_deflection` (``box_extremes``,
    ``limit_use``), reduced per law instead of building one object per law.
    """
    clo, chi = (np.asarray(v, dtype=float) for v in env)
    if np.all(np.isfinite(clo)) and np.all(np.isfinite(chi)):
        mid, half = (chi + clo) / 2, (chi - clo) / 2     # extremes H·mid ± |H|·half-range
        flat = H.reshape(-1, H.shape[-1])                # one matrix-vector product (BLAS)
        centre = (flat @ mid).reshape(H.shape[:-1])
        spread = (np.abs(flat) @ half).reshape(H.shape[:-1])
        dmax, dmin = centre + spread, centre - spread
    else:
        dmax, dmin = box_extremes(H, env)
    ratio, _, inside = limit_use(dmax, dmin, lims, rtol=rtol)
    return ratio.max(axis=-1), np.asarray(inside.all(axis=-1))


def coverage(
    model: Aircraft | np.ndarray | Sequence[Sequence[float]],
    max_failures: int = 2,
    *,
    mu_max: float | None = None,
    eps_max: float | None = None,
    eps_max_rel: float | None = None,
    rank_tol: float | None = None,
    envelope: object = None,
    limits: tuple[object, object] | None = None,
    controller: Controller | None = None,
    closed_loop: Callable[[Aircraft, np.ndarray, np.ndarray], tuple[bool, float]] | None = None,
    progress: Callable[[int, int], None] | None = None,
    max_memory: float | None = None,
    chunk_rows: int | None = None,
) -> Coverage:
    """Reconfigure every combination of up to ``max_failures`` failed surfaces.

    Parameters
    ----------
    model : Aircraft or array_like, shape (m, n)
        The aircraft, or a bare effectiveness matrix ``B`` (then ``limits``
        gives the surface limits, if any).
    max_failures : int
        Largest number of simultaneously failed surfaces, ``1 .. n``
        (``n`` gives all ``2^n - 1`` sets; the set of all surfaces is reported
        as not compensable).
    mu_max, eps_max, rank_tol, envelope, limits
        As in :func:`aeroftc.reconfigure` (applied to every set).
    eps_max_rel : float, optional
        Admissible error as a fraction of each set's own ``‖ΔB‖_F`` (the
        effectiveness lost: ``ε = ‖ΔB‖_F`` means nothing was recovered).  Set
        ``s`` then uses ``eps_max = eps_max_rel · ‖ΔB_s‖_F`` (combined with
        ``eps_max`` by the minimum when both are given).
    controller : aeroftc.Controller, optional
        Close the loop of every compensable set with this feedback controller: the
        reconfigured aircraft (plant ``B_f H`` with the set's selected ``H``,
        :func:`aeroftc.reconfigured_loop`) closed by ``controller``, its nominal stability
        and multiloop input disk margin ``α`` (:func:`aeroftc.disk_margins`) fill
        ``stable`` and ``disk_margin`` (about a second per set: use ``progress``).  E.g.
        ``controller=aeroftc.airliner_controller()``.
    closed_loop : callable(model, H, effectiveness) -> (stable, disk_margin), optional
        Any other closed-loop check instead (``controller=c`` is
        ``closed_loop=aeroftc.closed_loop_check(c)``); called with each compensable set's
        selected ``H`` and the set's effectiveness vector.  Give one of the two.
    progress : callable(done, total), optional
        Called after each chunk of failure sets (``done`` sets of ``total``), then, with a
        closed-loop check, as its evaluations proceed (``done`` of the compensable sets).
    max_memory : float, optional
        Refuse (``ReconfigurationError``, before allocating) a run whose estimated memory
        (:func:`coverage_memory`) exceeds this many bytes; default
        :data:`DEFAULT_MAX_MEMORY` (4 GiB).  The sets are processed in chunks of
        bounded working memory (:data:`CHUNK_BYTES`); what grows with the number of sets
        is only the results kept.
    chunk_rows : int, optional
        Failure sets per chunk (default: as many as fit in :data:`CHUNK_BYTES`); the
        numbers do not depend on it.

    Returns
    -------
    Coverage

    Examples
    --------
    >>> import aeroftc
    >>> cov = aeroftc.coverage(aeroftc.airliner(), max_failures=1)
    >>> len(cov), int(cov.compensable.sum())
    (8, 8)
    >>> e = cov.entry(cov.index("stabilizer"))
    >>> e.selected_xi, round(e.mu, 4)
    (3, 2.5912)
    """
    name, surfaces, B, _, lims = resolve_problem(model, None, limits)
    m, n = B.shape
    if isinstance(max_failures, bool) or not isinstance(max_failures, int | np.integer) \
            or not 1 <= int(max_failures) <= n:
        raise ReconfigurationError(f"max_failures is {max_failures!r}; expected an integer in "
                                   f"1..{n} (the number of surfaces)")
    kmax = int(max_failures)
    rank_tol = nonnegative(rank_tol, "rank_tol", error=ReconfigurationError)
    for nm, v in (("mu_max", mu_max), ("eps_max", eps_max), ("eps_max_rel", eps_max_rel)):
        nonnegative(v, nm, error=ReconfigurationError)
    mu_lim = float(np.linalg.norm(B)) if mu_max is None else float(mu_max)
    eps_lim = np.inf if eps_max is None else float(eps_max)
    env = resolve_envelope(envelope, surfaces, lims)

    # the closed-loop arguments are checked before any failure set is reconfigured
    if controller is not None:
        if closed_loop is not None:
            raise ReconfigurationError("give controller= or closed_loop=, not both "
                                       "(controller=c is closed_loop=closed_loop_check(c))")
        if not isinstance(controller, Controller):
            raise type_error(ReconfigurationError)(
                f"controller must be an aeroftc.Controller (e.g. aeroftc.airliner_controller()); "
                f"got {type(controller).__name__}")
    if controller is not None or closed_loop is not None:
        if not isinstance(model, Aircraft):
            how = "controller" if controller is not None else "closed_loop"
            raise ReconfigurationError("a closed-loop check needs the aircraft's dynamics; pass "
                                       f"an Aircraft, not a bare B, with {how}=")
        if closed_loop is not None and not callable(closed_loop):
            raise ReconfigurationError(
                f"closed_loop must be a callable (model, H, effectiveness) -> (stable, "
                f"disk_margin) (or pass controller=aeroftc.airliner_controller()); "
                f"got {type(closed_loop).__name__}")
    S, p = _n_sets(n, kmax), min(m, n)
    limit = _memory_limit(max_memory)
    need = coverage_memory(S, m, n, limits=env is not None and lims is not None)
    if need > limit:
        raise ReconfigurationError(
            f"coverage of {S:,} failure sets of {n} surfaces ({m} states) needs about "
            f"{need / 2**30:.2f} GiB (the results of every set: S x (n^2 + 7 min(m, n)) "
            f"numbers), more than max_memory={limit / 2**30:.2f} GiB; reduce max_failures "
            f"(aeroftc coverage --max-failures) or raise max_memory (--max-memory, in GiB)")
    mask = _failure_masks(n, kmax)                       # (S, n)
    r = np.empty(S, dtype=int)
    s = np.empty((S, p))
    mu, eps, ratio = (np.full((S, p), np.nan) for _ in range(3))
    admissible, duplicate, inside = (np.zeros((S, p), dtype=bool) for _ in range(3))
    selected = np.empty(S, dtype=int)
    Hsel = np.empty((S, n, n))
    eps_set = np.full(S, eps_lim)
    if chunk_rows is None:
        rows = _chunk_rows(m, n, env is not None and lims is not None)
    elif isinstance(chunk_rows, bool) or not isinstance(chunk_rows, int | np.integer) \
            or chunk_rows < 1:
        raise ReconfigurationError(f"chunk_rows is {chunk_rows!r}; expected a positive integer "
                                   "(failure sets per chunk)")
    else:
        rows = int(chunk_rows)
    for a in range(0, S, rows):
        b = min(a + rows, S)
        _coverage_chunk(B, mask[a:b], rank_tol, mu_lim, eps_lim, eps_max_rel, env, lims,
                        out=(r[a:b], s[a:b], mu[a:b], eps[a:b], admissible[a:b],
                             duplicate[a:b], ratio[a:b], inside[a:b], selected[a:b],
                             Hsel[a:b], eps_set[a:b]))
        if progress is not None:
            progress(b, S)

    stable = np.full(S, None, dtype=object)
    dmarg = np.full(S, np.nan)
    if controller is not None:
        from .closed_loop import closed_loop_check  # here: the loop analysis costs ~0.3 s

        closed_loop = closed_loop_check(controller)
    if closed_loop is not None:
        assert isinstance(model, Aircraft)  # checked above
        todo = np.flatnonzero(selected >= 0)
        for done, i in enumerate(todo, start=1):
            st, alpha = closed_loop(model, Hsel[i], (~mask[i]).astype(float))
            stable[i] = st
            dmarg[i] = alpha
            if progress is not None:
                progress(done, len(todo))

    for arr in (mask, r, s, mu, eps, admissible, duplicate, ratio, inside, selected, Hsel,
                eps_set):
        arr.setflags(write=False)
    return Coverage(
        model=name, surfaces=tuple(surfaces), max_failures=kmax, mu_max=mu_lim,
        eps_max=float(eps_lim), eps_max_rel=None if eps_max_rel is None else float(eps_max_rel),
        eps_limit=eps_set, failed_mask=mask, rank=r, singular_values=s, mu=mu, eps=eps,
        admissible=admissible, duplicate=duplicate, worst_case_ratio=ratio,
        within_limits=inside, selected_xi=selected, H=Hsel, stable=stable,
        disk_margin=dmarg)
