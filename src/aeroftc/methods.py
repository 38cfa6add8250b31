"""Stability of a multi-loop system by frequency methods (paper 2) — and the ground truth.

Every function takes a :class:`aeroftc.loop.Loop` (negative feedback
``u = −K y``, broken at the plant inputs: ``L = diag(k e^{−sτ}) K P``).
"""

from __future__ import annotations

import numpy as np

from .errors import LoopError
from .loop import DEFAULT_PADE_ORDER, Loop

__all__ = ["closed_loop_poles"]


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
    if not isinstance(loop, Loop):
        raise LoopError(f"expected an aeroftc Loop; got {type(loop).__name__}")
    order = DEFAULT_PADE_ORDER if pade_order is None else pade_order
    L = loop.state_space(pade_order=order)
    if L.n_states == 0:
        return np.zeros(0, dtype=complex)
    M = np.eye(L.n_inputs) + L.D
    Acl = L.A - L.B @ np.linalg.solve(M, L.C)
    return np.linalg.eigvals(Acl).astype(complex)
