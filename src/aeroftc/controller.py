"""The feedback controller: one class for the simulation and for the closed-loop analysis.

Vocabulary: a *reconfiguration law* is paper 1's ``H`` (``u_p = H u``, eq. 3); a
*controller* is the feedback ``u = −K y`` (negative feedback, python-control / MATLAB
``L = K P``) that reads some of the model's outputs or states (``measure``) and
commands a few channels (``channels``).  With ``mixer=None`` the channels are surface
names (a pitch damper on ``elevator_left``); with a mixer (n_surfaces × len(channels))
the channels are *controller channels* (paper 2's rudder and aileron commands) mixed
onto the pilot-command channels, which ``H`` then redistributes over the surfaces.

How each consumer closes the loop (kept as it was, see :class:`Controller`):

* :func:`aeroftc.simulate` — digital: the controller samples its measurements at every
  simulation step (a continuous state space is discretised by zero-order hold at the
  step); the model's own actuators are simulated, ``delay_s`` and
  ``actuator_time_constant_s`` must be 0 there.
* :func:`aeroftc.reconfigured_loop` (and the closed-loop checks of coverage and the
  envelope sweeps) — continuous: ``K`` as a continuous loop with the computing delay
  ``delay_s`` on every channel and first-order actuators of ``actuator_time_constant_s``
  (unless the aircraft carries its own time constants).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validation import describe, finite_matrix, real_number
from .errors import ControllerError

__all__ = ["Controller"]


def is_statespace(obj: object) -> bool:
    """python-control ``StateSpace`` (duck-typed)."""
    return all(hasattr(obj, a) for a in ("A", "B", "C", "D", "ninputs", "noutputs", "nstates"))


def _io_sizes(K: object) -> tuple[int, int] | None:
    """(inputs, outputs) of a dynamic controller; None for a static gain."""
    if hasattr(K, "ninputs") and hasattr(K, "noutputs"):            # python-control LTI
        return int(K.ninputs), int(K.noutputs)
    if hasattr(K, "n_inputs") and hasattr(K, "n_outputs") and hasattr(K, "A"):  # StateSpaceData
        return int(K.n_inputs), int(K.n_outputs)
    return None


@dataclass(frozen=True, eq=False)
class Controller:
    """A feedback controller ``u = −K y`` (negative feedback, ``L = K P``).

    Parameters
    ----------
    K : array_like, shape (len(channels), len(measure)), or a state space
        Static gain (deg of channel per unit of measurement) or a dynamic controller
        with ``len(measure)`` inputs and ``len(channels)`` outputs: a python-control
        ``StateSpace`` (continuous or discrete) or aeroftc's ``StateSpaceData``.
    measure : sequence of str
        Names of model outputs or states the controller reads (outputs looked up
        first), in the order of ``K``'s inputs.
    channels : sequence of str
        The channels it commands, in the order of ``K``'s outputs: surface names when
        ``mixer`` is None, else names of the controller's own channels.
    mixer : array_like, shape (n_surfaces, len(channels)), optional
        Pilot-command channel ``j`` receives ``Σ_c mixer[j, c] u_c``.  None: the
        channels are surface names, each commanded directly.
    delay_s : float
        Computing delay on every channel (s); closed-loop analysis only.
    actuator_time_constant_s : float
        First-order actuator of every surface (s; 0 = ideal), unless the aircraft
        carries its own time constants; closed-loop analysis only.
    name : str

    Notes
    -----
    The two consumers keep their behaviours: :func:`aeroftc.simulate` closes the
    loop *digitally* (the controller samples at every simulation step; a continuous
    state space is discretised by zero-order hold at the step; ``u`` enters before
    ``H`` and the limits, so saturation can break the loop), while
    :func:`aeroftc.reconfigured_loop` builds the *continuous* loop (with ``delay_s``
    and the actuators) for the frequency methods and the margins.

    Examples
    --------
    A pitch damper on the elevators (``ω_z' = −0.3378 δ_e + …``, so a damper
    needs a *negative* gain here):

    >>> from aeroftc import Controller
    >>> damper = Controller([[-2.0], [-2.0]], measure=["omega_z"],
    ...                     channels=["elevator_left", "elevator_right"])
    >>> damper.n_states
    0
    """

    K: Any
    measure: tuple[str, ...]
    channels: tuple[str, ...]
    mixer: np.ndarray | None = None
    delay_s: float = 0.0
    actuator_time_constant_s: float = 0.0
    name: str = "controller"

    def __post_init__(self) -> None:
        for attr in ("measure", "channels"):
            v = getattr(self, attr)
            if isinstance(v, str):
                v = (v,)
            try:
                v = tuple(v)
            except TypeError:
                raise ControllerError(f"Controller {attr} is {describe(v)}; expected a "
                                      "non-empty list of names") from None
            if not v or not all(isinstance(s, str) and s for s in v):
                raise ControllerError(f"Controller {attr} is {v!r}; expected a non-empty list of "
                                      "names")
            if len(set(v)) != len(v):
                raise ControllerError(f"Controller {attr} {v!r} names a signal twice")
            object.__setattr__(self, attr, v)
        q, r = len(self.measure), len(self.channels)
        if _io_sizes(self.K) is not None and not hasattr(self.K, "A"):
            # a python-control TransferFunction: as a state space (so that n_states and the
            # sampled controller agree)
            import control

            try:
                object.__setattr__(self, "K", control.ss(self.K))
            except Exception as exc:  # noqa: BLE001 - python-control's own reasons
                raise ControllerError(f"Controller: cannot convert the transfer function K to a "
                                      f"state space ({type(exc).__name__}: {exc}); pass a "
                                      "StateSpace") from None
        sizes = _io_sizes(self.K)
        if sizes is not None:
            if sizes != (q, r):
                raise ControllerError(
                    f"Controller: the controller has {sizes[0]} input(s) and {sizes[1]} "
                    f"output(s); expected {q} input(s) (measure) and {r} output(s) (channels)")
        else:
            K = finite_matrix(self.K, "K", error=ControllerError, where="Controller")
            if K.shape != (r, q):
                raise ControllerError(f"Controller: K has shape {K.shape}; expected ({r}, {q}) = "
                                      "(channels, measure)")
            K.setflags(write=False)
            object.__setattr__(self, "K", K)
        if self.mixer is not None:
            G = finite_matrix(self.mixer, "mixer", error=ControllerError, where="Controller")
            if G.shape[1] != r:
                raise ControllerError(f"Controller: the mixer has {G.shape[1]} columns and there "
                                      f"are {r} channel names; one column per channel")
            G.setflags(write=False)
            object.__setattr__(self, "mixer", G)
        for attr in ("delay_s", "actuator_time_constant_s"):
            v = real_number(getattr(self, attr), attr, error=ControllerError,
                            where="Controller")
            if v < 0:
                raise ControllerError(f"Controller {attr} is {v}; expected a finite number of "
                                      "seconds >= 0")
            object.__setattr__(self, attr, v)
        if not isinstance(self.name, str):
            raise ControllerError(f"Controller name is {describe(self.name)}; expected a string")

    def __repr__(self) -> str:
        kind = f"{self.n_states} states" if _io_sizes(self.K) is not None else "static"
        mix = "" if self.mixer is None else f", mixer {self.mixer.shape}"
        return (f"Controller({self.name!r}: {', '.join(self.measure)} → "
                f"{', '.join(self.channels)}, {kind}{mix})")

    @property
    def n_states(self) -> int:
        """Controller order (0 for a static gain)."""
        if is_statespace(self.K):
            return int(self.K.nstates)
        if _io_sizes(self.K) is not None and hasattr(self.K, "A"):
            return int(np.asarray(self.K.A).shape[0])
        return 0

    def surface_matrix(self, surfaces: tuple[str, ...] | list[str],
                       error: type[Exception] = ControllerError) -> np.ndarray:
        """(n_surfaces, len(channels)): the mixer, or the selection of the named surfaces."""
        su = list(surfaces)
        if self.mixer is not None:
            if self.mixer.shape[0] != len(su):
                raise error(f"the controller's mixer has {self.mixer.shape[0]} rows; the model "
                            f"has {len(su)} surfaces")
            return np.array(self.mixer)
        E = np.zeros((len(su), len(self.channels)))
        for j, ch in enumerate(self.channels):
            if ch not in su:
                raise error(f"Controller {self.name!r} commands the unknown channel {ch!r}; "
                            f"surfaces: {', '.join(su)}")
            E[su.index(ch), j] = 1.0
        return E

    def discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(Ac, Bc, Cc, Dc)`` sampled at ``dt`` (ZOH for a continuous controller)."""
        q, r = len(self.measure), len(self.channels)
        if _io_sizes(self.K) is None:
            return np.zeros((0, 0)), np.zeros((0, q)), np.zeros((r, 0)), np.asarray(self.K)
        import control

        sys = self.K
        if not is_statespace(sys):
            if hasattr(sys, "n_inputs"):          # StateSpaceData
                sys = control.ss(sys.A, sys.B, sys.C, sys.D, *(() if sys.dt is None
                                                              else (sys.dt,)))
            else:
                sys = control.ss(sys)
        if sys.isdtime(strict=True):
            if sys.dt is not True and not math.isclose(float(sys.dt), dt, rel_tol=1e-9):
                raise ControllerError(f"Controller {self.name!r}: discrete controller has "
                                      f"dt={sys.dt} s but the simulation step is {dt} s; pass "
                                      f"dt={sys.dt} or a continuous controller")
            d = sys
        else:
            d = control.c2d(sys, dt, method="zoh")
        return (np.asarray(d.A, float), np.asarray(d.B, float), np.asarray(d.C, float),
                np.asarray(d.D, float))
