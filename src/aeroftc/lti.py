"""Linear time-invariant systems: conversions and a fast MIMO frequency response.

aeroftc's own state-space record :class:`StateSpaceData` (``A, B, C, D, dt``)
is what the loop and the stability methods compute with.  :func:`as_state_space`
turns python-control ``StateSpace`` / ``TransferFunction`` objects, numpy
arrays (static gains) and scalars into it; :func:`frequency_response_array`
evaluates ``G(jω) = C (jωI − A)⁻¹ B + D`` (or ``G(e^{jωT₀})`` for a discrete
system) for many frequencies at once.

Three engines.  Two are orthogonal-similarity based and free of eigen-decompositions
(so defective or nearly-defective ``A`` — Jordan blocks, repeated integrators — is
handled as accurately as any other matrix); the third uses eigenvectors only where their
basis is well conditioned (checked):

* ``method="schur"``: ``A`` is balanced (exact power-of-2 diagonal
  scaling) and reduced once to real Schur form ``T = Zᵀ A Z`` (LAPACK ``dgees``,
  itself Hessenberg reduction + QR iteration).  Since only the diagonal of
  ``sI − T`` depends on the frequency, the back substitution for *all*
  frequencies couples halves of the rows through one real matrix product
  (BLAS-3), recursively, down to the 1x1 / 2x2 diagonal blocks, which are solved
  vectorised over frequency.
  Triangular back substitution is backward stable.
* ``method="hessenberg"``: Laub's method (that of SLICOT ``TB05AD``, which
  python-control calls one frequency at a time): ``H = Qᵀ A Q`` once, then
  ``(sI − H) X = Qᵀ B`` by Gaussian elimination with partial pivoting,
  vectorised over frequency (backward stable, growth factor ≤ n).  Slower for
  large ``n`` (a Python-level loop over the n pivot steps, no BLAS-3).
* ``method="auto"`` (default): Hessenberg with iterative refinement in extended
  precision (:func:`_refined_response`) where the Schur route loses digits that a dense
  complex solve keeps — balancing that unbalances ``B`` and ``C`` (a companion form with
  widely spread coefficients, such as ``(s − ε)²(s + ε)``, ε = 1e-6: 5e-4 relative error),
  or a near-defective eigenvalue cluster (a Jordan block seen through a rotation)
  (:func:`_schur_fragile`).  Otherwise the modal engine (:func:`_modal_response`) where
  the real eigenvector basis of the Schur form has ``κ₁(V) ≤ 100 max(n, 10)``
  (:func:`_modal_form`, :func:`_modal_ok`): the response is a sum of precomputed rank-one
  terms over the poles, one real × complex matrix product for all frequencies, O(n p m)
  per frequency instead of the back substitution's O(n² min(p, m)).  Otherwise Schur.
  The tests are made once per system, on the cached Schur form.

Also here: exact zero-order-hold discretisation (with fractional input delays,
the modified z-transform), Padé approximations of a delay in state space, and
series / parallel / diagonal connections.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.linalg.blas

from ._validation import describe, finite_matrix, finite_vector, real_array, real_number
from .errors import LoopError, type_error

# The public face: the state-space record and its frequency response.  The helpers below
# (as_state_space, evaluate, pade_delay, sample_delay, zoh_discretize, series, block_diagonal,
# static_gain) are the loop analysis' internals: importable, not public (python-control has
# the public versions: control.ss, control.pade, control.c2d, control.series, ...).
__all__ = ["StateSpaceData", "frequency_response_array"]


def _frozen(a: np.ndarray, dtype: type = float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class StateSpaceData:
    """A state-space system ``x' = A x + B u, y = C x + D u`` (or ``x[k+1] = …``).

    Parameters
    ----------
    A, B, C, D : array_like
        Real matrices of shapes (n, n), (n, m), (p, n), (p, m).  ``n`` may be 0
        (a static gain ``D``).
    dt : float or None
        Sampling period T₀ in seconds of a discrete-time system; ``None`` for a
        continuous-time system.

    Examples
    --------
    >>> g = StateSpaceData([[-1.0]], [[1.0]], [[2.0]], [[0.0]])
    >>> g.n_states, g.n_inputs, g.n_outputs, g.is_discrete
    (1, 1, 1, False)
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None = None

    def __post_init__(self) -> None:
        D = finite_matrix(self.D, "D", error=LoopError, where="state-space system")
        p, m = D.shape
        A = real_array(self.A, "A", error=LoopError, prefix="state-space system: ")
        if A.size == 0:
            A = np.zeros((0, 0))
        if A.ndim != 2:
            raise LoopError(f"state-space system: A has shape {A.shape}; expected a square "
                            "matrix (n, n)")
        A = finite_matrix(A, "A", error=LoopError, where="state-space system")
        n = A.shape[0]
        if A.shape != (n, n):
            raise LoopError(f"state-space system: A has shape {A.shape}; expected a square "
                            "matrix (n, n)")
        B = real_array(self.B, "B", error=LoopError, prefix="state-space system: ")
        B = B.reshape(n, m) if B.size == 0 and n * m == 0 else B
        B = finite_matrix(B, "B", error=LoopError, shape=(n, m), where="state-space system")
        C = real_array(self.C, "C", error=LoopError, prefix="state-space system: ")
        C = C.reshape(p, n) if C.size == 0 and p * n == 0 else C
        C = finite_matrix(C, "C", error=LoopError, shape=(p, n), where="state-space system")
        dt = self.dt
        if dt is not None:
            if isinstance(dt, bool) or not isinstance(dt, int | float | np.floating | np.integer):
                raise type_error(LoopError)(f"state-space system: dt is {describe(dt)}; expected "
                                            "a positive sampling period in seconds, or None "
                                            "(continuous time)")
            dt = real_number(dt, "dt", error=LoopError, where="state-space system")
            if not (math.isfinite(dt) and dt > 0):
                raise LoopError(f"state-space system: dt is {dt!r}; expected a positive finite "
                                "sampling period in seconds, or None (continuous time)")
        object.__setattr__(self, "A", _frozen(A))
        object.__setattr__(self, "B", _frozen(B))
        object.__setattr__(self, "C", _frozen(C))
        object.__setattr__(self, "D", _frozen(D))
        object.__setattr__(self, "dt", dt)

    @property
    def n_states(self) -> int:
        """Number of states ``n``."""
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return int(self.B.shape[1])

    @property
    def n_outputs(self) -> int:
        """Number of outputs ``p``."""
        return int(self.C.shape[0])

    @property
    def is_discrete(self) -> bool:
        """True for a discrete-time system (``dt`` set)."""
        return self.dt is not None

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` (s-plane, or z-plane if discrete)."""
        if self.n_states == 0:
            return np.zeros(0, dtype=complex)
        return np.linalg.eigvals(self.A).astype(complex)

    def to_control(self) -> object:
        """The same system as a python-control ``StateSpace``."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, 0 if self.dt is None else self.dt)

    def __repr__(self) -> str:
        kind = "continuous" if self.dt is None else f"discrete dt={self.dt:g}"
        return (f"StateSpaceData(n={self.n_states}, inputs={self.n_inputs}, "
                f"outputs={self.n_outputs}, {kind})")


def static_gain(K: object, *, dt: float | None = None) -> StateSpaceData:
    """A static gain matrix as a state-space system with no states."""
    D = real_array(K, "static gain", error=LoopError)
    if D.ndim == 0:
        D = D.reshape(1, 1)
    elif D.ndim == 1:
        D = D.reshape(1, -1)
    D = finite_matrix(D, "static gain", error=LoopError)
    p, m = D.shape
    return StateSpaceData(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D, dt)


def _siso_tf_to_ss(num: np.ndarray, den: np.ndarray, where: str) -> tuple[np.ndarray, ...]:
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    if den.size == 0:
        raise LoopError(f"{where}: the denominator is zero; expected a non-zero polynomial")
    if not (np.isfinite(num).all() and np.isfinite(den).all()):
        raise LoopError(f"{where}: non-finite polynomial coefficients; every coefficient must "
                        "be a finite number")
    if num.size == 0:
        num = np.zeros(1)
    if num.size > den.size:
        raise LoopError(f"{where}: the transfer function is improper (numerator degree "
                        f"{num.size - 1} > denominator degree {den.size - 1}); a loop element "
                        "must be proper — add far-away poles (e.g. a filter 1/(T s + 1))")
    num = num / den[0]
    den = den / den[0]
    n = den.size - 1
    numf = np.concatenate([np.zeros(den.size - num.size), num])
    d = numf[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[d]])
    # controllable canonical form
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (numf[1:] - d * den[1:]).reshape(1, n)
    return A, B, C, np.array([[d]])


def _tf_to_ss(tf: Any, dt: float | None) -> StateSpaceData:  # a control.TransferFunction
    """Realise a (MIMO) python-control TransferFunction element by element.

    Each column gets the states of its elements (not minimal when elements of
    a column share poles: the extra modes are uncontrollable or unobservable
    copies of the same poles, so every stability count stays consistent).
    """
    p, m = tf.noutputs, tf.ninputs
    blocks_A, cols_B, rows_C = [], [], []
    D = np.zeros((p, m))
    for j in range(m):
        for i in range(p):
            a, b, c, d = _siso_tf_to_ss(tf.num[i][j], tf.den[i][j],
                                        f"transfer function element ({i}, {j})")
            D[i, j] = d[0, 0]
            if a.shape[0]:
                blocks_A.append(a)
                cols_B.append((j, b))
                rows_C.append((i, c))
    n = sum(a.shape[0] for a in blocks_A)
    A = scipy.linalg.block_diag(*blocks_A) if blocks_A else np.zeros((0, 0))
    B = np.zeros((n, m))
    C = np.zeros((p, n))
    k = 0
    for a, (j, b), (i, c) in zip(blocks_A, cols_B, rows_C, strict=True):
        r = a.shape[0]
        B[k:k + r, j] = b[:, 0]
        C[i, k:k + r] = c[0, :]
        k += r
    return StateSpaceData(A, B, C, D, dt)


def as_state_space(obj: object, *, dt: float | None = None, name: str = "system") \
        -> StateSpaceData:
    """Convert ``obj`` to :class:`StateSpaceData`.

    Parameters
    ----------
    obj : StateSpaceData, control.StateSpace, control.TransferFunction, array_like or scalar
        An array or scalar is a static gain (no states).
    dt : float or None, optional
        Sampling period given to a static gain (a static gain fits any
        sampling).  For dynamic systems it must agree with the system's own.
    name : str
        Used in error messages.

    Returns
    -------
    StateSpaceData

    Raises
    ------
    LoopError
        Unknown type, improper transfer function, non-finite data.

    Examples
    --------
    >>> import control
    >>> as_state_space(control.tf([1.0], [1.0, 2.0])).A
    array([[-2.]])
    >>> as_state_space(2.0).D
    array([[2.]])
    """
    # A caller who passes a python-control object has imported python-control
    # already; aeroftc's own systems and arrays never need it (importing it
    # costs about 0.3 s).
    control = sys.modules.get("control")
    if isinstance(obj, StateSpaceData):
        out = obj
    elif control is not None and isinstance(obj, control.StateSpace):
        odt = _control_dt(obj, name)
        out = StateSpaceData(np.asarray(obj.A), np.asarray(obj.B), np.asarray(obj.C),
                             np.asarray(obj.D), odt)
    elif control is not None and isinstance(obj, control.TransferFunction):
        out = _tf_to_ss(obj, _control_dt(obj, name))
    elif isinstance(obj, np.ndarray | list | tuple | int | float | np.number) and not isinstance(
            obj, bool | np.bool_):
        try:
            return static_gain(obj, dt=dt)
        except LoopError as exc:
            raise LoopError(f"{name}: {exc}") from None
    else:
        raise LoopError(f"{name} is a {type(obj).__name__}; expected a python-control "
                        "StateSpace or TransferFunction, an aeroftc StateSpaceData, or an "
                        "array (static gain)")
    if dt is not None and out.dt is not None and not math.isclose(out.dt, dt, rel_tol=1e-12):
        raise LoopError(f"{name} has sampling period {out.dt}; expected {dt}")
    if out.dt is None and out.n_states == 0 and dt is not None:
        out = StateSpaceData(out.A, out.B, out.C, out.D, dt)
    return out


def _control_dt(sys: Any, name: str) -> float | None:  # a python-control system
    dt = sys.dt
    if dt is None or dt == 0:
        return None
    if dt is True:
        raise LoopError(f"{name} is discrete with an unspecified sampling period (dt=True); "
                        "give it a numeric dt in seconds")
    return float(dt)


def _omega(omega: object) -> np.ndarray:
    w = real_array(omega, "omega (frequencies in rad/s)", error=LoopError)
    if w.ndim == 0:
        w = w[None]
    if w.ndim != 1:
        raise LoopError(f"omega must be a 1-D array of frequencies in rad/s; got shape {w.shape}")
    if not np.isfinite(w).all():
        raise LoopError("omega has non-finite entries; expected finite frequencies in rad/s")
    return w


def _hessenberg_solve(H: np.ndarray, s: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Solve ``(s_k I − H) X_k = R`` (or ``R_k``) for every ``s_k``; ``H`` upper Hessenberg.

    Gaussian elimination with partial pivoting between the two candidate rows
    (the only ones with a non-zero in the pivot column), vectorised over ``s``.
    Returns X with shape (N, n, r).
    """
    n = H.shape[0]
    N = s.size
    r = R.shape[-1]
    Rk = np.broadcast_to(R, (N, n, r))  # one right-hand side for all s, or one per s
    U = np.empty((N, n, n), dtype=complex)  # rows of the triangular factor (upper part used)
    Y = np.empty((N, n, r), dtype=complex)
    cur = np.empty((N, n), dtype=complex)  # the row being carried down
    cur[:] = -H[0]
    cur[:, 0] += s
    cur_r = Rk[:, 0].astype(complex)
    for k in range(n - 1):
        nxt = np.broadcast_to(-H[k + 1], (N, n)).astype(complex)
        nxt[:, k + 1] += s
        nxt_r = Rk[:, k + 1].astype(complex)
        a = cur[:, k]
        b = nxt[:, k]  # = -H[k+1, k], the same for every frequency
        swap = np.abs(b) > np.abs(a)
        piv = np.where(swap[:, None], nxt[:, k:], cur[:, k:])
        oth = np.where(swap[:, None], cur[:, k:], nxt[:, k:])
        piv_r = np.where(swap[:, None], nxt_r, cur_r)
        oth_r = np.where(swap[:, None], cur_r, nxt_r)
        pk = piv[:, 0]
        safe = np.where(pk == 0, 1.0, pk)
        f = np.where(pk == 0, 0.0, oth[:, 0] / safe)
        U[:, k, k:] = piv
        Y[:, k] = piv_r
        cur = np.empty((N, n), dtype=complex)
        cur[:, k:] = oth - f[:, None] * piv
        cur_r = oth_r - f[:, None] * piv_r
    U[:, n - 1, n - 1] = cur[:, n - 1]
    Y[:, n - 1] = cur_r
    X = np.empty((N, n, r), dtype=complex)
    X[:, n - 1] = Y[:, n - 1] / U[:, n - 1, n - 1, None]
    for k in range(n - 2, -1, -1):
        acc = Y[:, k] - np.einsum("Nj,Njr->Nr", U[:, k, k + 1:], X[:, k + 1:])
        X[:, k] = acc / U[:, k, k, None]
    return X


def _chunk_size(n: int, r: int) -> int:
    budget = 48e6  # bytes for the per-chunk working arrays
    per = 16.0 * (n * n + 2 * n * r + 4 * n)
    return max(1, int(budget // max(per, 1.0)))


def frequency_response_array(sys: object, omega: object, *, method: str = "auto") -> np.ndarray:
    """Frequency response of a (MIMO) LTI system at many frequencies.

    ``G(jω) = C (jωI − A)⁻¹ B + D`` for a continuous-time system and
    ``G(e^{jωT₀})`` for a discrete-time one (paper 2: ``z = e^{sT₀}``).

    Parameters
    ----------
    sys : StateSpaceData, control.StateSpace, control.TransferFunction or array_like
        The system (an array is a static gain).
    omega : array_like, shape (N,)
        Frequencies in rad/s.
    method : {"auto", "schur", "hessenberg"}
        The engine (module docstring): blocked back substitution on the real
        Schur form, vectorised Hessenberg elimination (Laub's method), or
        ``"auto"`` (default): the Hessenberg solve refined in extended
        precision where the system has a near-defective eigenvalue cluster or
        a balancing that unbalances ``B`` and ``C``; else the modal engine
        (a sum over the poles, fastest) where the eigenvector basis is well
        conditioned; else Schur.  All reach ~1e-12 relative agreement with
        python-control on well-conditioned systems.

    Returns
    -------
    ndarray, complex, shape (outputs, inputs, N)
        Indexed (output, input, frequency) like python-control.  At a pole of
        the system the entries are inf/nan (no warning is raised).

    Notes
    -----
    Cost: one O(n³) reduction, then O(n m p N) for the modal engine, or
    O(n² N min(m, p)) for the Schur engine (the same order as Laub's method, but
    in matrix products; it solves the dual problem when there are fewer outputs
    than inputs).

    Examples
    --------
    >>> import numpy as np
    >>> g = StateSpaceData([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    >>> frequency_response_array(g, [1.0, 2.0])[0, 0].real  # double integrator 1/s²
    array([-1.  , -0.25])
    """
    ss = as_state_space(sys)
    w = _omega(omega)
    x = 1j * w if ss.dt is None else np.exp(1j * w * ss.dt)
    return evaluate(ss, x, method=method)


def evaluate(sys: object, x: object, *, method: str = "auto") -> np.ndarray:
    """Transfer matrix ``C (xI − A)⁻¹ B + D`` at complex points ``x`` (s, or z if discrete).

    The engine of :func:`frequency_response_array`, for points off the imaginary axis
    or unit circle (Nyquist contours with indentations).

    Parameters
    ----------
    sys : StateSpaceData or anything :func:`as_state_space` accepts
    x : array_like of complex, shape (N,)
    method : {"auto", "schur", "hessenberg"}
        See :func:`frequency_response_array`.

    Returns
    -------
    ndarray, complex, shape (outputs, inputs, N)

    Examples
    --------
    >>> g = StateSpaceData([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> complex(evaluate(g, [1.0 + 0.0j])[0, 0, 0])
    (0.5+0j)
    """
    ss = as_state_space(sys)
    if not isinstance(method, str) or method not in ("auto", "schur", "hessenberg"):
        raise LoopError(f"method {method!r}: expected 'auto', 'schur' or 'hessenberg'")
    s = np.asarray(x, dtype=complex).reshape(-1)
    p, m, n = ss.n_outputs, ss.n_inputs, ss.n_states
    out = np.empty((p, m, s.size), dtype=complex)
    out[:] = ss.D[:, :, None]
    if n == 0 or s.size == 0 or p == 0 or m == 0:
        return out
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if n == 1:
            out += (ss.C[:, 0][:, None, None] * ss.B[0, :][None, :, None]) / (s - ss.A[0, 0])
            return out
        engine = _engine(ss, method, s.size)
        if engine == "modal":
            _, size = _modal_response(ss, s, out)
            if ss.D.any():
                out += ss.D[:, :, None]
            # a-posteriori check: the sum over the poles loses about eps · Σ|terms| to
            # cancellation (in the roll-off of a strictly proper system the terms decay like
            # 1/s while their sum decays like 1/s^r); where that exceeds what the Schur
            # engine guarantees, those points are solved by the Schur engine instead
            scale = np.max(np.abs(out), axis=(0, 1))
            bad = _MODAL_CANCEL * size > scale
            if bad.any():
                out[:, :, bad] = ss.D[:, :, None] + _schur_response(ss, s[bad])
            return out
        if engine == "schur":
            out += _schur_response(ss, s)
            return out
        if method == "auto":
            out += _refined_response(ss, s)
            return out
        H, Q, sca = _hessenberg_cached(ss)
        # A = S (Q H Qᵀ) S⁻¹ with S = diag(sca): G = (C S Q)(sI − H)⁻¹(Qᵀ S⁻¹ B) + D
        Bt = Q.T @ (ss.B / sca[:, None])
        Ct = (ss.C * sca[None, :]) @ Q
        dual = p < m
        if dual:
            # G(s)^T = Bt^T (sI - H^T)^-1 Ct^T, and J H^T J (J: the flip) is upper Hessenberg
            Hd = H.T[::-1, ::-1]
            R = Ct.T[::-1, :]  # (n, p)
            L = Bt.T[:, ::-1]  # (m, n)
        else:
            Hd, R, L = H, Bt, Ct
        chunk = _chunk_size(n, R.shape[1])
        for lo in range(0, s.size, chunk):
            hi = min(s.size, lo + chunk)
            X = _hessenberg_solve(Hd, s[lo:hi], R)  # (N, n, r)
            G = np.einsum("qn,Nnr->qrN", L, X)  # (rows of L, r, N)
            if dual:
                out[:, :, lo:hi] += G.transpose(1, 0, 2)
            else:
                out[:, :, lo:hi] += G
    return out


def _refined_response(ss: StateSpaceData, s: np.ndarray, steps: int = 2) -> np.ndarray:
    """``C (sI − A)⁻¹ B`` by the Hessenberg solve and iterative refinement in extended precision.

    For systems :func:`_schur_fragile` flags.  The residual ``B − (sI − A) X`` and the
    final product ``C X`` are formed in ``numpy.longdouble`` (64-bit mantissa on x86)
    with the original A, B, C, and each correction is solved by the same Hessenberg
    elimination.  While ``cond(sI − A) · eps < 1`` every step gains the digits the
    solver lost, so the result is that of the given data to about double precision — also
    where the response is ill-conditioned in itself (a Jordan block seen through a
    rotation), which no double-precision solve achieves.  O(n² N m) in extended
    precision (no BLAS): meant for the small systems where the Schur route fails.
    """
    H, Q, sca = _hessenberg_cached(ss)
    n, m = ss.n_states, ss.n_inputs
    ld, cld = np.longdouble, np.clongdouble
    Al, Bl, Cl = ss.A.astype(ld), ss.B.astype(ld), ss.C.astype(ld)
    R0 = Q.T @ (ss.B / sca[:, None])
    out = np.empty((ss.n_outputs, m, s.size), dtype=complex)
    chunk = max(1, _chunk_size(n, m) // 2)
    for lo in range(0, s.size, chunk):
        sc = s[lo:lo + chunk]
        X = _hessenberg_solve(H, sc, R0)                                  # (N, n, m)
        x = (sca[None, :, None] * np.einsum("ij,Njr->Nir", Q, X)).astype(cld)
        sl = sc.astype(cld)[:, None, None]
        for _ in range(steps):
            res = Bl[None] - (sl * x - np.matmul(Al[None], x))
            rh = np.einsum("ji,Njr->Nir", Q, res.astype(complex) / sca[None, :, None])
            d = _hessenberg_solve(H, sc, rh)
            x = x + (sca[None, :, None] * np.einsum("ij,Njr->Nir", Q, d)).astype(cld)
        out[:, :, lo:lo + sc.size] = np.moveaxis(np.matmul(Cl[None], x), 0, 2).astype(complex)
    return out


_DGEMM: Any = scipy.linalg.blas.dgemm

_FORM_CACHE: dict[tuple[str, int], tuple[tuple[object, ...], tuple[Any, ...]]] = {}


def _cached_form(kind: str, ss: StateSpaceData,
                 compute: Callable[[StateSpaceData], tuple[Any, ...]]
                 ) -> tuple[Any, ...]:
    """``compute(ss)`` once per (immutable) system (see :func:`_cache_lookup`)."""
    hit = _cache_lookup(kind, ss)
    if hit is not None:
        return hit
    res = compute(ss)
    if len(_FORM_CACHE) > 128:
        _FORM_CACHE.clear()
    _FORM_CACHE[(kind, id(ss))] = ((ss.A, ss.B, ss.C), res)
    return res


def _cache_lookup(kind: str, ss: StateSpaceData) -> tuple[Any, ...] | None:
    """The cached ``kind`` form of this very system, or None.

    Keyed by ``id(ss)``; a hit also needs the very same A, B and C arrays (held by
    the cache, so their ids cannot be reused), so a new system at a recycled
    address is never served another system's factorisation.
    """
    hit = _FORM_CACHE.get((kind, id(ss)))
    if hit is not None and all(a is b for a, b in zip(hit[0], (ss.A, ss.B, ss.C), strict=True)):
        return hit[1]
    return None


def _balance(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact diagonal similarity scaling by powers of 2 (LAPACK gebal, no permutation).

    Badly scaled A (Padé companion blocks, mixed units) would otherwise spread
    rounding errors of size eps‖A‖ into its small entries.  Returns ``(A_b, sca)``
    with ``A_b = S⁻¹ A S``, ``S = diag(sca)``.
    """
    _, (sca, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    return A * sca[None, :] / sca[:, None], sca


def _schur_form(ss: StateSpaceData) -> tuple[np.ndarray, ...]:
    Ab, sca = _balance(ss.A)
    T, Z = scipy.linalg.schur(Ab, output="real")  # LAPACK dgees: T quasi-upper-triangular
    return T, Z.T @ (ss.B / sca[:, None]), (ss.C * sca[None, :]) @ Z, sca


#: balancing may enlarge ‖C S‖·‖S⁻¹ B‖ by at most this factor before the Schur engine is
#: set aside (the orthogonal Z then mixes entries of very different size and the product
#: C̃ X cancels: 5e-4 relative error on a balanced companion form with coefficients 1e-18)
_MAX_INFLATION = 1e3
#: a pair of Schur eigenvalues coupled by more than _COUPLING times their distance, and split
#: by about what round-off does to a Jordan block of size 2 or 3 (factor _JORDAN), is a
#: near-defective cluster
_COUPLING = 1e3
_JORDAN = 1e2
_EPS = float(np.finfo(float).eps)


def _schur_eigenvalues(T: np.ndarray) -> np.ndarray:
    """Eigenvalues of a real quasi-triangular ``T`` in the order of its diagonal."""
    lam = np.diag(T).astype(complex)
    starts, sizes = _block_starts(T)
    k = np.array([st for st, sz in zip(starts, sizes, strict=True) if sz == 2], dtype=int)
    if k.size:
        a, b, c, d = T[k, k], T[k, k + 1], T[k + 1, k], T[k + 1, k + 1]
        root = np.sqrt(((a - d) ** 2 / 4 + b * c).astype(complex))
        lam[k], lam[k + 1] = (a + d) / 2 + root, (a + d) / 2 - root
    return lam


def _schur_fragile(ss: StateSpaceData) -> str:
    """Why the Schur engine would lose accuracy on ``ss`` (empty if it would not).

    Two cases, both detected from the (cached) balanced Schur form:

    * **balancing that unbalances B and C**: ``‖C S‖‖S⁻¹ B‖ > 1e3 ‖C‖‖B‖``
      (companion forms of polynomials with widely spread coefficients, e.g.
      ``(s − ε)²(s + ε)`` with ε = 1e-6): the orthogonal Schur basis mixes the
      scaled entries and the final product cancels;
    * **near-defective clusters**: two eigenvalues of ``T`` whose coupling
      ``c = |T_ij|`` exceeds 1e3 times their distance δ (and √eps ‖T‖), split by
      about what round-off does to a Jordan block of size 2 or 3:
      ``1e-2 √(eps ‖T‖ c) ≤ δ ≤ max((1e2 eps ‖T‖ c)^(1/2), (1e2 eps ‖T‖ c²)^(1/3))``
      or not split at all (equal eigenvalues of decoupled blocks, such as two
      identical Padé blocks, are split by round-off below the lower bound;
      Jordan blocks larger than 3 are not detected).

    The Hessenberg engine (Laub's method) is then used: it keeps a companion form
    as it is and works with the exact coefficients.
    """
    T, Bt, Ct, sca = _schur_cached(ss)
    n = T.shape[0]
    if n < 2:
        return ""
    nb, nc = np.linalg.norm(ss.B), np.linalg.norm(ss.C)
    if nb > 0 and nc > 0:
        infl = np.linalg.norm(ss.C * sca[None, :]) * np.linalg.norm(ss.B / sca[:, None]) \
            / (nb * nc)
        if infl > _MAX_INFLATION:
            return f"balancing enlarges ‖C‖‖B‖ {infl:.2g} times"
    lam = _schur_eigenvalues(T)
    nu = float(np.abs(T).max())
    if nu == 0:
        return ""
    iu, ju = np.triu_indices(n, 1)
    sep = np.abs(lam[iu] - lam[ju])
    cpl = np.abs(T[iu, ju]) + np.abs(T[ju, iu])  # the lower entry: inside a 2x2 block
    eps = _EPS
    # a Jordan block of size k perturbed by round-off splits by ~(eps ν |T_ij|^(k−1))^(1/k);
    # equal eigenvalues of decoupled blocks (identical actuators or Padé blocks) stay within
    # ~eps ν; a well-separated non-normal pair is as accurate in Schur form as elsewhere
    jordan = np.maximum(np.sqrt(_JORDAN * eps * nu * cpl), np.cbrt(_JORDAN * eps * nu * cpl**2))
    hit = (cpl > _COUPLING * sep) & (cpl >= np.sqrt(eps) * nu) & (sep <= jordan) & \
        ((sep == 0) | (sep >= 1e-2 * np.sqrt(eps * nu * cpl)))
    if hit.any():
        return "near-defective eigenvalue cluster"
    return ""


def _engine(ss: StateSpaceData, method: str, n_points: int = 1000) -> str:
    """The engine for ``method`` at ``n_points`` points.

    ``"auto"`` is Hessenberg (refined) where :func:`_schur_fragile` objects, else modal
    where :func:`_modal_ok` allows, else Schur.
    """
    if method != "auto":
        return method
    if ss.n_states < 2:
        return "schur"
    if _cached_form("fragile", ss, lambda s: (_schur_fragile(s),))[0]:
        return "hessenberg"
    return "modal" if _modal_ok(ss, n_points) else "schur"


def _schur_cached(ss: StateSpaceData) -> tuple[np.ndarray, ...]:
    """Balanced real Schur form ``A = S Z T Zᵀ S⁻¹`` and the transformed B, C."""
    return _cached_form("schur", ss, _schur_form)


def _rmul(M: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Real matrix times complex matrix as one real GEMM (X viewed as interleaved floats)."""
    Xc = np.ascontiguousarray(X)
    return (M @ Xc.view(float)).view(complex)


def _rmul_add(M: np.ndarray, X: np.ndarray, Y: np.ndarray) -> None:
    """In place ``Y += M X``: M real, X and Y complex row blocks of one C-ordered array.

    One BLAS ``dgemm`` with β = 1 on the transposed float views (a C-ordered row block
    is a Fortran-ordered matrix transposed), so no temporary the size of ``Y`` is
    allocated and ``Y`` is read and written once.
    """
    if Y.flags.c_contiguous and X.flags.c_contiguous:
        Yf = Y.view(float).T
        res = _DGEMM(1.0, X.view(float).T, M.T, beta=1.0, c=Yf, overwrite_c=1)
        if not np.shares_memory(res, Y):  # f2py copied c (not expected for these views)
            Yf[...] = res
        return
    Y += _rmul(M, X)


def _tri_solve(T: np.ndarray, X: np.ndarray, s: np.ndarray,
               blocks: list[tuple[int, int]], b0: int, b1: int) -> None:
    """In place: rows of diagonal blocks b0..b1-1 of X ← (sI − T)⁻¹ X (rows below solved).

    ``X`` has shape (n, r·N): column ``j N + f`` is right-hand side j at frequency ``s[f]``.
    Recursive halving: solve the lower half, subtract its coupling from the upper
    half's right-hand sides with one real matrix product (in place, :func:`_rmul_add`),
    solve the upper half.  Memory traffic O(n log n) rows instead of O(n · block) for
    row-by-row updates.  A diagonal block's inverse is formed once per frequency and
    applied to the r right-hand sides by multiplication: for a 2x2 block
    ``[[a, b], [c, d]]`` with ``δ = (s − a)(s − d) − bc``,
    ``(sI − T_kk)⁻¹ = [[s − d, b], [c, s − a]] / δ``.
    """
    if b1 - b0 <= 4:
        Nf = s.size
        end = blocks[b1 - 1][0] + blocks[b1 - 1][1]
        for q in range(b1 - 1, b0 - 1, -1):
            st, sz = blocks[q]
            acc = X[st:st + sz]
            if st + sz < end:
                acc = acc + _rmul(T[st:st + sz, st + sz:end], X[st + sz:end])
            a3 = acc.reshape(sz, -1, Nf)
            x3 = X[st:st + sz].reshape(sz, -1, Nf)
            if sz == 1:
                if a3.shape[1] == 1:
                    np.divide(a3[0], s - T[st, st], out=x3[0])
                else:
                    np.multiply(a3[0], 1.0 / (s - T[st, st]), out=x3[0])
            else:
                sa, sd = s - T[st, st], s - T[st + 1, st + 1]
                inv = 1.0 / (sa * sd - T[st, st + 1] * T[st + 1, st])
                # acc may be X's own rows: both results before either is stored
                x0 = a3[0] * (sd * inv) + a3[1] * (T[st, st + 1] * inv)
                x1 = a3[0] * (T[st + 1, st] * inv) + a3[1] * (sa * inv)
                x3[0] = x0
                x3[1] = x1
        return
    mid = (b0 + b1) // 2
    _tri_solve(T, X, s, blocks, mid, b1)
    i0, im = blocks[b0][0], blocks[mid][0]
    i1 = blocks[b1 - 1][0] + blocks[b1 - 1][1]
    _rmul_add(T[i0:im, im:i1], X[im:i1], X[i0:im])
    _tri_solve(T, X, s, blocks, b0, mid)


#: complex entries of the right-hand-side block X solved at once by :func:`_schur_response`
_X_ENTRIES = 2e6


def _schur_response(ss: StateSpaceData, s: np.ndarray) -> np.ndarray:
    """``C̃ (sI − T)⁻¹ B̃`` for all s by blocked back substitution (T quasi-triangular).

    Only the diagonal of ``sI − T`` depends on s, so the coupling between halves of
    the rows is one real matrix product over all frequencies at once (BLAS-3), applied
    recursively (:func:`_tri_solve`); the 1x1 and 2x2 diagonal blocks (2x2: complex-
    conjugate eigenvalue pairs of the real Schur form, by the explicit 2x2 inverse) are
    solved vectorised over frequency.
    """
    T, Bt, Ct, _ = _schur_cached(ss)
    n = T.shape[0]
    p, m = Ct.shape[0], Bt.shape[1]
    dual = p < m
    if dual:
        # Gᵀ = B̃ᵀ (sI − Tᵀ)⁻¹ C̃ᵀ, and J Tᵀ J (J: the flip) is quasi-upper-triangular
        T = np.ascontiguousarray(T.T[::-1, ::-1])
        R = Ct.T[::-1, :]
        Lm = np.ascontiguousarray(Bt.T[:, ::-1])
    else:
        R, Lm = Bt, Ct
    r = R.shape[1]
    N = s.size
    starts, sizes = _block_starts(T)
    out = np.empty((Lm.shape[0], r, N), dtype=complex)
    chunk = max(1, int(_X_ENTRIES // max(1, n * r)))  # complex entries of X per chunk
    blocks = list(zip(starts, sizes, strict=True))
    for lo in range(0, N, chunk):
        sc = s[lo:lo + chunk]
        Nc = sc.size
        X = np.empty((n, r * Nc), dtype=complex)  # right-hand sides, overwritten by X
        X.reshape(n, r, Nc)[:] = R[:, :, None]
        _tri_solve(T, X, sc, blocks, 0, len(blocks))
        out[:, :, lo:lo + Nc] = _rmul(Lm, X).reshape(Lm.shape[0], r, Nc)
    return out.transpose(1, 0, 2) if dual else out


#: the modal engine is used while the 1-norm condition number of the real eigenvector
#: basis is at most this many times max(n, 10); beyond it the Schur back substitution is
#: kept.  Measured on 12-state non-normal matrices (T = diag + γ·upper, rotated), the modal
#: error is about 3e-17 κ₁ relative, within 10x of the Schur engine's up to κ₁ ≈ 1e3;
#: random stable systems (control.rss) have κ₁ ≈ 10 n–40 n with errors equal to Schur's
_MODAL_COND_PER_STATE = 100.0


#: eigenvalues closer than this (relative) are kept together in one diagonal block of the
#: modal form (identical actuators or Padé blocks give exactly repeated eigenvalues, whose
#: eigenvectors in a Schur basis are ill-determined); clusters larger than _MAX_CLUSTER
#: states leave the modal engine
_CLUSTER_RTOL = 1e-3
_MAX_CLUSTER = 24
_MAX_GROUPS = 32
_REPEATED_COND = 1e8


def _block_starts(T: np.ndarray) -> tuple[list[int], list[int]]:
    """Starts and sizes (1 or 2) of the diagonal blocks of the quasi-triangular ``T``: a 2x2
    block starts where the subdiagonal is non-zero."""
    n = T.shape[0]
    if n == 0:
        return [], []
    sub = np.concatenate([np.diag(T, -1) != 0, [False]])
    if not (sub[:-1] & sub[1:]).any():
        # no two adjacent non-zeros (every Schur form): row k starts a block unless the
        # subdiagonal entry above it opened a 2x2 block
        starts = np.flatnonzero(~np.concatenate([[False], sub[:-1]]))
        return starts.tolist(), np.diff(np.append(starts, n)).tolist()
    starts_: list[int] = []
    k = 0
    while k < n:
        starts_.append(k)
        k += 2 if sub[k] else 1
    return starts_, np.diff(starts_ + [n]).tolist()


def _diagonal_blocks(T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Starts, sizes (1 or 2) and eigenvalue (imaginary part ≥ 0) of each diagonal block."""
    starts, sizes = _block_starts(T)
    st = np.array(starts, dtype=int)
    sz = np.array(sizes, dtype=int)
    lam = _schur_eigenvalues(T)[st]
    return st, sz, np.where(lam.imag < 0, lam.conj(), lam)


def _clusters(lam: np.ndarray, sizes: np.ndarray, nu: float) -> np.ndarray:
    """Cluster label per diagonal block (−1: alone), single linkage on relative distance.

    A 2x2 block whose pair is closer than that to its own conjugate (a double real
    eigenvalue split by round-off) is a cluster by itself.
    """
    nb = lam.size
    d = np.abs(lam[:, None] - lam[None, :])
    close = d <= _CLUSTER_RTOL * np.maximum(np.abs(lam)[:, None], np.abs(lam)[None, :]) \
        + 1e-12 * nu
    label = np.arange(nb)
    for _ in range(nb):  # propagate the smallest label through the links
        new = np.where(close, label[None, :], nb).min(axis=1)
        if np.array_equal(new, label):
            break
        label = new
    counts = np.bincount(label, minlength=nb)
    self_pair = (sizes == 2) & (2 * np.abs(lam.imag) <= _CLUSTER_RTOL * np.abs(lam) + 1e-12 * nu)
    return np.where((counts[label] > 1) | self_pair[label], label, -1)


def _modal_form(ss: StateSpaceData) -> tuple[np.ndarray, ...]:
    """Real block-modal form of the balanced Schur form, as the terms of the response.

    ``T V = V M`` with ``M`` block diagonal, first with every eigenvalue on its own.  If
    that basis is too ill-conditioned for :func:`_modal_ok`, eigenvalues closer than
    ``_CLUSTER_RTOL`` (relative; at most ``_MAX_GROUPS`` clusters of ``_MAX_CLUSTER``
    states) are brought together at the top of the Schur form (LAPACK ``dtrsen``,
    orthogonal) and kept as one diagonal block ``D`` each, decoupled from the blocks
    above by a Sylvester equation (``dtrsyl``).  Every other eigenvalue gets its
    eigenvector (:func:`_quasi_triangular_eig`, LAPACK ``dtrevc``, on the trailing
    quasi-triangular block, extended to the
    clusters' rows by one solve): per real eigenvalue ``λ`` the eigenvector; per complex
    pair ``a ± ib`` (b > 0) the real and imaginary parts ``x, y`` of the unit eigenvector
    of ``a + ib``, so that ``T [x y] = [x y] [[a, b], [−b, a]]`` (one scale for both
    columns keeps that block).  With ``Ĉ = C̃ V`` and ``B̂ = V⁻¹ B̃`` (real),

    ``C̃ (sI − T)⁻¹ B̃ = Ĉ_D (sI − D)⁻¹ B̂_D + Σ_real ĉ b̂ᵀ / (s − λ)
    + Σ_pairs [(s − a)(ĉ_x b̂_xᵀ + ĉ_y b̂_yᵀ) + b (ĉ_x b̂_yᵀ − ĉ_y b̂_xᵀ)] / ((s − λ)(s − λ̄))``.

    Returns the real eigenvalues, the pairs' ``a`` and ``b``, the terms' matrices stacked
    as ``Kt`` (shape (p m, ·): real terms, then the pairs' ``(s − a)`` terms, then their
    ``b`` terms), ``κ₁(V)`` (LAPACK ``dgecon`` estimate; ``inf`` if V is singular or not
    finite, or a cluster too large), and the clusters' ``D``, ``Ĉ_D``, ``B̂_D``.
    """
    T, Bt, Ct, _ = _schur_cached(ss)
    n = T.shape[0]
    limit = _MODAL_COND_PER_STATE * max(n, 10)
    st, sz, blam = _diagonal_blocks(T)
    nu = float(np.abs(T).max()) if n else 0.0
    best = _modal_terms(T, Bt, Ct, np.full(st.size, -1))
    if best[4] <= limit:
        return best
    # (nearly) repeated eigenvalues make the basis nearly singular (κ₁ ~ 1e13 for the
    # lateral loop's identical actuators); keep them together.  A moderately ill-conditioned
    # basis is non-normality that grouping by distance does not cure: not tried
    label = _clusters(blam, sz, nu) if best[4] > _REPEATED_COND else np.full(st.size, -1)
    if (label >= 0).any():
        grouped = _modal_terms(T, Bt, Ct, label)
        if grouped[4] <= limit:
            return grouped
        best = grouped if grouped[4] < best[4] else best
    return best


_TREVC: list[Any] = []  # [the LAPACK dtrevc entry point, or None], looked up once


def _lapack_trevc() -> Any:
    """LAPACK ``dtrevc`` (eigenvectors of a quasi-triangular matrix), or None.

    scipy does not wrap it in ``scipy.linalg.lapack``; its Cython LAPACK table
    (``scipy.linalg.cython_lapack``, the function pointers scipy itself is linked with)
    has it, called here through ctypes.  None if that table or entry is missing.
    """
    if not _TREVC:
        fn: Any = None
        try:
            import ctypes

            import scipy.linalg.cython_lapack as cython_lapack

            capsule = cython_lapack.__pyx_capi__["dtrevc"]  # Cython's C-API table
            # private prototypes of the two C-API calls: setting restype/argtypes on
            # ctypes.pythonapi's shared function objects would change them for every other
            # user of ctypes.pythonapi in the process
            api = ctypes.pythonapi
            get_name = ctypes.PYFUNCTYPE(ctypes.c_char_p, ctypes.py_object)(
                ("PyCapsule_GetName", api))
            get_pointer = ctypes.PYFUNCTYPE(ctypes.c_void_p, ctypes.py_object, ctypes.c_char_p)(
                ("PyCapsule_GetPointer", api))
            name = get_name(capsule)
            # void dtrevc(char*, char*, int*, int*, double*, int*, double*, int*, double*,
            #             int*, int*, int*, double*, int*): every argument by address
            # exactly LAPACK's LP64 types (a build with 64-bit integers, or another
            # signature, is not called: dgeev instead)
            kinds = [a.strip() for a in (name or b"").decode("ascii", "replace")
                     .partition("(")[2].rstrip(")").split(",")]
            want = "cciidididiiidi"
            if len(kinds) == len(want) and all(
                    k == {"c": "char *", "i": "int *"}[w] if w != "d" else k.endswith("_d *")
                    for k, w in zip(kinds, want, strict=True)):
                ptr = get_pointer(capsule, name)
                fn = ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * 14))(ptr)
        except (ImportError, KeyError, AttributeError, TypeError, ValueError, OSError):
            fn = None
        _TREVC.append(fn)
    return _TREVC[0]


#: below this many states ``dgeev`` is faster than the ctypes call of ``dtrevc`` (measured,
#: one thread: 0.017 vs 0.046 ms at n = 20, 0.033 vs 0.055 at 30, 0.092 vs 0.080 at 50)
_TREVC_MIN = 40


def _quasi_triangular_eig(T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Eigenvalues and right eigenvectors of a real quasi-triangular ``T`` in Schur canonical
    form (2x2 blocks ``[[a, b], [c, a]]``, ``bc < 0``), normalised as LAPACK ``dgeev``
    normalises them (unit 2-norm; a complex vector's entry of largest modulus real).

    ``(wr, wi, vr, info)``: a complex pair ``a ± iβ`` (β > 0) at columns j, j+1 has the
    eigenvectors ``vr[:, j] ± i vr[:, j+1]``; each eigenvector has unit 2-norm.  By back
    substitution on ``T`` itself (LAPACK ``dtrevc``, O(n³/3)), which ``dgeev`` also ends
    with after reducing the (already triangular) matrix to Hessenberg form and running
    the QR iteration again: at n = 500 about 7 ms instead of 25–70 ms.  Below
    ``_TREVC_MIN`` states, or without ``dtrevc`` (:func:`_lapack_trevc`), ``dgeev``.
    """
    n = T.shape[0]
    trevc = _lapack_trevc() if n >= _TREVC_MIN else None
    if trevc is None:
        wr, wi, _, vr, info = scipy.linalg.lapack.dgeev(T, compute_vl=0)
        return wr, wi, vr, int(info)
    import ctypes

    t = np.asfortranarray(T, dtype=float)
    vr = np.zeros((n, n), order="F")
    vl = np.zeros((1, 1), order="F")
    work = np.zeros(3 * n)
    select = np.zeros(1, dtype=np.intc)
    nn, one, mm, used, info = (ctypes.c_int(n), ctypes.c_int(1), ctypes.c_int(n),
                               ctypes.c_int(0), ctypes.c_int(0))
    side, howmny = ctypes.c_char(b"R"), ctypes.c_char(b"A")
    ref = ctypes.byref
    trevc(ref(side), ref(howmny), select.ctypes.data, ref(nn), t.ctypes.data, ref(nn),
          vl.ctypes.data, ref(one), vr.ctypes.data, ref(nn), ref(mm), ref(used),
          work.ctypes.data, ref(info))
    if info.value != 0 or used.value != n:
        return np.zeros(n), np.zeros(n), vr, info.value or -1
    # the eigenvalues as dtrevc takes them from the standardised blocks
    wr = np.diag(T).copy()
    wi = np.zeros(n)
    starts, sizes = _block_starts(T)
    j2 = np.array([k for k, z in zip(starts, sizes, strict=True) if z == 2], dtype=int)
    if j2.size:
        beta = np.sqrt(np.abs(T[j2, j2 + 1])) * np.sqrt(np.abs(T[j2 + 1, j2]))
        wi[j2], wi[j2 + 1] = beta, -beta
    # unit 2-norm eigenvectors (dtrevc scales the largest entry to 1): ‖x + iy‖ = 1 per pair
    norm = np.sqrt(np.einsum("ij,ij->j", vr, vr))
    if j2.size:
        pair = np.sqrt(norm[j2] ** 2 + norm[j2 + 1] ** 2)
        norm[j2], norm[j2 + 1] = pair, pair
    with np.errstate(divide="ignore", invalid="ignore"):
        vr /= norm[None, :]
    if j2.size:
        # and, as dgeev, each complex vector turned so that its entry of largest modulus is
        # real (the basis, hence the conditioning κ₁ the engine choice reads, is dgeev's)
        x, y = vr[:, j2].copy(), vr[:, j2 + 1].copy()
        k = np.argmax(x * x + y * y, axis=0)
        cols = np.arange(j2.size)
        f, g = x[k, cols], y[k, cols]
        r = np.hypot(f, g)
        cs, sn = np.where(r > 0, f / np.where(r > 0, r, 1.0), 1.0), \
            np.where(r > 0, g / np.where(r > 0, r, 1.0), 0.0)
        vr[:, j2] = cs * x + sn * y
        vr[:, j2 + 1] = cs * y - sn * x
        vr[k, j2 + 1] = 0.0
    return wr, wi, np.ascontiguousarray(vr), 0


def _modal_terms(T: np.ndarray, Bt: np.ndarray, Ct: np.ndarray, label: np.ndarray
                 ) -> tuple[np.ndarray, ...]:
    """:func:`_modal_form` of ``(T, B̃, C̃)``, the diagonal blocks labelled ``≥ 0`` kept
    together by label."""
    n = T.shape[0]
    p, m = Ct.shape[0], Bt.shape[1]
    bad = (np.array([]), np.array([]), np.array([]), np.zeros((p * m, 0)), np.array(np.inf),
           np.zeros((0, 0)), np.zeros((p, 0)), np.zeros((0, m)))
    st, sz, blam = _diagonal_blocks(T)
    kc = 0  # rows 0..kc-1: the clusters, each contiguous
    groups: list[tuple[int, int]] = []
    if (label >= 0).any():
        Q = np.eye(n)
        T = T.copy()
        for c in np.unique(label[label >= 0]):
            cst, csz, clam = _diagonal_blocks(T)
            # identify the cluster's blocks in the reordered T by their nearest original block
            near = np.abs(clam[:, None] - blam[None, :]).argmin(axis=1)
            sel = np.zeros(n, dtype=np.int32)
            mine = label[near] == c
            for j in np.flatnonzero(mine | (cst < kc)):
                sel[cst[j]:cst[j] + csz[j]] = 1
            size = int(csz[mine].sum())
            if size > _MAX_CLUSTER:
                return bad
            T, Q, *_, info = scipy.linalg.lapack.dtrsen(sel, T, Q, job="N")
            if info != 0:
                return bad
            groups.append((kc, size))
            if len(groups) > _MAX_GROUPS:
                return bad
            kc += size
        Bt, Ct = Q.T @ Bt, Ct @ Q
    # a pair a ± ib is stored at j, j+1 with vr[:, j] ± i vr[:, j+1] its eigenvectors
    if kc < n:
        wr, wi, vr, info = _quasi_triangular_eig(T[kc:, kc:])
    else:
        wr, wi, vr, info = np.zeros(0), np.zeros(0), np.zeros((0, 0)), 0
    lam = wr + 1j * wi
    i = np.flatnonzero(wi > 0)
    r = np.flatnonzero(wi == 0)
    if info != 0 or r.size + 2 * i.size != n - kc or not np.isfinite(vr).all():
        return bad
    V = np.zeros((n, n))
    V[kc:, kc:] = np.concatenate([vr[:, r], vr[:, i], vr[:, i + 1]], axis=1)
    if kc:
        # the clusters' invariant subspaces: [X; I] with T11 X − X T22 = −T12 per cluster
        for o, b in groups:
            V[o:o + b, o:o + b] = np.eye(b)
            if o:
                X, scale, info = scipy.linalg.lapack.dtrsyl(T[:o, :o], T[o:o + b, o:o + b],
                                                            -T[:o, o:o + b], isgn=-1)
                if info != 0 or not scale > 0:
                    return bad
                V[:o, o:o + b] = X / scale
        # the other eigenvectors, from those of the trailing block:
        # [(λ I − T11)⁻¹ T12 v; v] (λ is away from every cluster), all λ at once
        if n > kc:
            nr_ = r.size
            idx = np.concatenate([r, i])
            lc = lam[idx]
            W = np.concatenate([vr[:, r], vr[:, i] + 1j * vr[:, i + 1]], axis=1)
            rhs = (T[:kc, kc:] @ W).T[:, :, None]
            Xc = np.linalg.solve(lc[:, None, None] * np.eye(kc) - T[:kc, :kc][None], rhs)[..., 0].T
            V[:kc, kc:] = np.concatenate([Xc[:, :nr_].real, Xc[:, nr_:].real,
                                          Xc[:, nr_:].imag], axis=1)
    if not np.isfinite(V).all():
        return bad
    lu, piv, info = scipy.linalg.lapack.dgetrf(V)
    if info != 0:
        return bad
    rc, _ = scipy.linalg.lapack.dgecon(lu, float(np.abs(V).sum(axis=0).max()), norm="1")
    if not rc > 0:
        return bad
    Bh, _ = scipy.linalg.lapack.dgetrs(lu, piv, Bt)
    Ch = Ct @ V
    nr, npair = r.size, i.size
    o = kc
    cr, br = Ch[:, o:o + nr].T[:, :, None], Bh[o:o + nr][:, None, :]
    o += nr
    cx, bx = Ch[:, o:o + npair].T[:, :, None], Bh[o:o + npair][:, None, :]
    cy, by = Ch[:, o + npair:].T[:, :, None], Bh[o + npair:][:, None, :]
    K = np.concatenate([cr * br, cx * bx + cy * by, cx * by - cy * bx]).reshape(n - kc, p * m)
    D = np.zeros((kc, kc))
    for o, b in groups:
        D[o:o + b, o:o + b] = T[o:o + b, o:o + b]
    return (lam[r].real, lam[i].real, lam[i].imag, np.ascontiguousarray(K.T),
            np.array(1.0 / float(rc)), D, np.ascontiguousarray(Ch[:, :kc]),
            np.ascontiguousarray(Bh[:kc]))


def _modal_ok(ss: StateSpaceData, n_points: int) -> bool:
    """Whether :func:`_modal_response` is used: enough points, well-conditioned eigenvectors."""
    n = ss.n_states
    if n_points * min(ss.n_inputs, ss.n_outputs) < 4 * n:
        # the O(n³) eigenvector setup would cost more than it saves: measured (one thread)
        # Schur back substitution vs modal setup + response, one channel: equal at about
        # 300 points for n = 50–100, 800 for n = 200, 1500 for n = 500.  Not "unless the
        # modal form is cached already": the engine, and so the last digits of a result,
        # must not depend on what ran before in the process (the cache is bounded and
        # cleared: a margin computed twice differed in its 15th digit)
        return False
    return bool(_cached_form("modal", ss, _modal_form)[4] <= _MODAL_COND_PER_STATE * max(n, 10))


#: :func:`evaluate` keeps the modal engine's value at a point while the sum over the poles
#: can have lost at most ``eps · max|terms| ≤ _MODAL_RTOL · max|G|`` there to cancellation
#: (the terms' sizes bounded by one real matrix-vector product ``k·|W|``, ``k`` the largest
#: ``|Kt|`` per mode; in the roll-off of a strictly proper system of relative degree r the
#: terms decay like 1/s and their sum like 1/s^r).
#: Elsewhere the Schur engine solves those points.
_MODAL_RTOL = 1e-11
_MODAL_CANCEL = float(np.finfo(float).eps) / _MODAL_RTOL


def _modal_response(ss: StateSpaceData, s: np.ndarray, out: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``C̃ (sI − T)⁻¹ B̃`` for all s from the real modal form (:func:`_modal_form`), and at
    each s a bound on the size of the terms that are summed.

    Written into ``out`` (complex, C-ordered, shape (p, m, N)) when given: the matrix
    product lands there directly (no temporary of the result's size: on this machine
    the page faults of fresh temporaries cost more than the product at n = 20, 8 × 8).

    One real-times-complex matrix product ``Kt (p m × n) · W (n × N)`` with the
    weights ``W`` = 1/(s − λ), (s − a)/((s − λ)(s − λ̄)), b/((s − λ)(s − λ̄)):
    O(n p m) per frequency instead of the back substitution's O(n² min(p, m)).

    The bound is ``Σ_k max_ij |Kt_ij,k| |W_k|`` (one matrix-vector product), at least
    ``max_ij Σ_k |Kt_ij,k| |W_k|`` (which the rounding error of every entry's sum is at
    most ``n eps`` times), for ``p m`` times less work than that product of magnitudes.
    """
    lr, a, b, Kt, _, D, ChD, BhD = _cached_form("modal", ss, _modal_form)
    nr, npair = lr.size, a.size
    n = nr + 2 * npair
    p, m = ss.n_outputs, ss.n_inputs
    if out is None:
        out = np.empty((p, m, s.size), dtype=complex)
    flat = out.reshape(p * m, s.size)  # a view: out is C-ordered
    size = np.zeros(s.size)
    kmax = np.abs(Kt).max(axis=0) if Kt.size else np.zeros(n)
    chunk = max(1, int(_X_ENTRIES // max(1, n)))
    for lo in range(0, s.size, chunk):
        sc = s[lo:lo + chunk]
        W = np.empty((n, sc.size), dtype=complex)
        Wr, Wa, Wb = W[:nr], W[nr:nr + npair], W[nr + npair:]
        np.subtract(sc[None, :], lr[:, None], out=Wr)
        np.reciprocal(Wr, out=Wr)
        np.subtract(sc[None, :], a[:, None], out=Wa)          # u = s − a
        q = (Wa - 1j * b[:, None]) * (Wa + 1j * b[:, None])  # (s − λ)(s − λ̄), no cancellation
        np.reciprocal(q, out=q)
        np.multiply(q, b[:, None], out=Wb)
        Wa *= q
        np.matmul(Kt, W.view(float), out=flat[:, lo:lo + sc.size].view(float))
        size[lo:lo + sc.size] = kmax @ np.abs(W)
    G = out
    if D.size:
        # the clusters: back substitution on their quasi-triangular block D, all s at once
        kc = D.shape[0]
        st, sz, _ = _diagonal_blocks(D)
        blocks = list(zip(st.tolist(), sz.tolist(), strict=True))
        X = np.empty((kc, m * s.size), dtype=complex)
        X.reshape(kc, m, s.size)[:] = BhD[:, :, None]
        _tri_solve(D, X, s, blocks, 0, len(blocks))
        G += _rmul(ChD, X).reshape(p, m, s.size)
    return G, size


def _hessenberg_form(ss: StateSpaceData) -> tuple[np.ndarray, ...]:
    Ab, sca = _balance(ss.A)
    H, Q = scipy.linalg.hessenberg(Ab, calc_q=True)
    return H, Q, sca


def _hessenberg_cached(ss: StateSpaceData) -> tuple[np.ndarray, ...]:
    """Balancing scale ``sca`` and ``H, Q`` of the balanced A, once per (immutable) system."""
    return _cached_form("hessenberg", ss, _hessenberg_form)


# ---------------------------------------------------------------------------
# building blocks for loops


def series(first: StateSpaceData, second: StateSpaceData) -> StateSpaceData:
    """``second ∘ first``: the output of ``first`` drives ``second`` (``G = G2 G1``)."""
    if first.n_outputs != second.n_inputs:
        raise LoopError(f"series connection: the first system has {first.n_outputs} outputs "
                        f"but the second has {second.n_inputs} inputs; they must agree")
    n1, n2 = first.n_states, second.n_states
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = first.A
    A[n1:, :n1] = second.B @ first.C
    A[n1:, n1:] = second.A
    B = np.vstack([first.B, second.B @ first.D])
    C = np.hstack([second.D @ first.C, second.C])
    D = second.D @ first.D
    dt = first.dt if first.dt is not None else second.dt
    return StateSpaceData(A, B, C, D, dt)


def block_diagonal(systems: Sequence[StateSpaceData]) -> StateSpaceData:
    """The diagonal (parallel, unconnected) system ``diag(G1, G2, …)``."""
    As = [s.A for s in systems]
    A = scipy.linalg.block_diag(*As) if any(a.size for a in As) else \
        np.zeros((sum(a.shape[0] for a in As),) * 2)
    n = A.shape[0]
    m = sum(s.n_inputs for s in systems)
    p = sum(s.n_outputs for s in systems)
    B = np.zeros((n, m))
    C = np.zeros((p, n))
    D = np.zeros((p, m))
    i = j = k = 0
    for s in systems:
        ns, ms, ps = s.n_states, s.n_inputs, s.n_outputs
        B[k:k + ns, j:j + ms] = s.B
        C[i:i + ps, k:k + ns] = s.C
        D[i:i + ps, j:j + ms] = s.D
        i, j, k = i + ps, j + ms, k + ns
    dts = {s.dt for s in systems} - {None}
    return StateSpaceData(A, B, C, D, dts.pop() if dts else None)


def pade_delay(tau: float, order: int) -> StateSpaceData:
    """Padé approximation of ``e^{−sτ}`` of the given order, in state space.

    The [order/order] Padé approximant (all-pass, ``|·| = 1`` on the jω axis);
    its direct feedthrough is ``(−1)^order``.  ``tau = 0`` gives the identity.

    Examples
    --------
    >>> g = pade_delay(0.1, 6)
    >>> w = np.array([1.0, 10.0])
    >>> bool(np.abs(frequency_response_array(g, w)[0, 0] - np.exp(-1j * w * 0.1)).max() < 1e-9)
    True
    """
    tau = float(tau)
    if tau < 0 or not math.isfinite(tau):
        raise LoopError(f"delay {tau!r} s: expected a finite non-negative delay in seconds")
    if isinstance(order, bool) or int(order) != order or order < 1:
        raise LoopError(f"pade_order {order!r}: expected a positive integer")
    order = int(order)
    if tau == 0:
        return static_gain(1.0)
    # coefficients of the numerator/denominator in x = s*tau
    c = [math.factorial(2 * order - k) * math.factorial(order)
         / (math.factorial(2 * order) * math.factorial(k) * math.factorial(order - k))
         for k in range(order + 1)]
    # numerator/denominator as polynomials in x = s τ (highest power first); realised in x
    # and rescaled (A = A_x / τ, B = B_x / τ) for good conditioning at any τ
    den_x = np.array(c[::-1])
    num_x = np.array([c[k] * (-1.0) ** k for k in range(order + 1)][::-1])
    a, b, cc, d = _siso_tf_to_ss(num_x, den_x, "Padé approximant")
    # balance the companion form (its coefficients span ~ (2n)!/n!): exact power-of-2 scaling
    a, sca = _balance(a)
    b, cc = b / sca[:, None], cc * sca[None, :]
    return StateSpaceData(a / tau, b / tau, cc, d)


def sample_delay(k: int, *, dt: float) -> StateSpaceData:
    """The exact discrete delay ``z^{-k}`` (a shift register of ``k`` states)."""
    if k == 0:
        return static_gain(1.0, dt=dt)
    A = np.eye(k, k=-1)
    B = np.zeros((k, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, k))
    C[0, -1] = 1.0
    return StateSpaceData(A, B, C, np.zeros((1, 1)), dt)


def zoh_discretize(sys: StateSpaceData, dt: float, *, input_delay: object = None) \
        -> StateSpaceData:
    """Exact zero-order-hold discretisation, with optional input delays.

    Each input ``i`` may be delayed by ``τ_i = (d_i + f_i) T₀`` (``d_i`` whole
    samples, ``0 ≤ f_i < 1``); the result is the exact sampled model (the
    modified z-transform), with ``d_i + 1`` extra states for a fractional delay and
    ``d_i`` for a whole-sample one.

    Parameters
    ----------
    sys : StateSpaceData
        Continuous-time system.
    dt : float
        Sampling period T₀ (s).
    input_delay : array_like, shape (m,), optional
        Input delays in seconds.

    Examples
    --------
    >>> g = zoh_discretize(StateSpaceData([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), 0.1)
    >>> round(float(g.A[0, 0]), 6) == round(math.exp(-0.1), 6)
    True
    """
    if sys.dt is not None:
        raise LoopError("zoh_discretize: the system is already discrete")
    dt = float(dt)
    n, m = sys.n_states, sys.n_inputs
    tau = np.zeros(m) if input_delay is None else finite_vector(
        input_delay, "input_delay", error=LoopError, size=m)

    def phi_gamma(h: float) -> tuple[np.ndarray, np.ndarray]:
        # exp([[A, B], [0, 0]] h) = [[Φ(h), Γ(h)], [0, I]]
        M = np.zeros((n + m, n + m))
        M[:n, :n] = sys.A * h
        M[:n, n:] = sys.B * h
        E = scipy.linalg.expm(M)
        return E[:n, :n], E[:n, n:]

    Phi, Gam = phi_gamma(dt)
    if not np.any(tau > 0):
        return StateSpaceData(Phi, Gam, sys.C, sys.D, dt)
    # per input: whole samples d and fraction f (guard rounding: 0.9999999 -> 1)
    ratio = tau / dt
    d = np.floor(ratio + 1e-9).astype(int)
    f = np.where(np.abs(ratio - np.round(ratio)) < 1e-9, 0.0, ratio - d)
    d = np.where(f == 0.0, np.round(ratio).astype(int), d)
    # extra states per input: history u[k-1], ..., u[k-L_i], L_i = d_i + (1 if f_i > 0)
    Ls = d + (f > 0)
    nh = int(Ls.sum())
    Atot = np.zeros((n + nh, n + nh))
    Btot = np.zeros((n + nh, m))
    Ctot = np.zeros((sys.n_outputs, n + nh))
    Dtot = np.zeros((sys.n_outputs, m))
    Atot[:n, :n] = Phi
    Ctot[:, :n] = sys.C
    off = n
    for i in range(m):
        Li = int(Ls[i])
        if Li == 0:
            Btot[:n, i] = Gam[:, i]
            Dtot[:, i] = sys.D[:, i]
            continue
        # history states h_1 = u[k-1], ..., h_Li = u[k-Li]
        Btot[off, i] = 1.0
        for j in range(1, Li):
            Atot[off + j, off + j - 1] = 1.0
        # the held input over [kT, (k+1)T) is u[k-d] on [kT+fT, ...) and u[k-d-1] before
        if f[i] == 0:
            # u[k-d]: d >= 1 here
            Atot[:n, off + Li - 1] += Gam[:, i]
        else:
            # x[k+1] = Φ x + Γ(T-fT)... exact split of the interval at f T
            Ph1, G1 = phi_gamma((1.0 - f[i]) * dt)  # after the switch, length (1-f)T
            _, G0 = phi_gamma(f[i] * dt)  # before the switch, length fT
            g_new = G1[:, i]  # input u[k-d] acts over the last (1-f)T
            g_old = (Ph1 @ G0)[:, i]  # input u[k-d-1] acts over the first fT
            if d[i] == 0:
                Btot[:n, i] += g_new
            else:
                Atot[:n, off + d[i] - 1] += g_new
            Atot[:n, off + d[i]] += g_old
        # the direct feedthrough sees the delayed input u(kT - tau): the latest held value
        # at the sampling instant is u[k-ceil(tau/T)]
        if np.any(sys.D[:, i] != 0):
            Ctot[:, off + Li - 1] += sys.D[:, i]
        off += Li
    return StateSpaceData(Atot, Btot, Ctot, Dtot, dt)
