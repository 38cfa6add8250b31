"""Multi-loop feedback systems: :class:`Loop`, loop files, paper 2's lateral example.

A :class:`Loop` is plant ``P`` (p outputs, m inputs) and controller ``K``
(m outputs, p inputs) in negative feedback ``u = −K y``, with an optional pure
delay ``e^{−sτ_i}`` on each channel ``i`` at the plant input and channel gains
``k_i`` at the controller outputs (paper 2's R_rudder, R_aileron, Fig. 1).  The m
plant inputs are the *channels*.  Broken at the plant inputs (the input cut)
the loop transfer matrix is

    L(s) = diag(k) diag(e^{−sτ}) K(s) P(s),        (m × m)

and the closed loop is stable iff ``det(I + L)`` has the right Nyquist count.
Paper 2 writes the loop in positive feedback: ``W^u = D W = −L`` (its ``D`` is
``−K``), so its boundary ``det(E − W^u) = 0`` (eq. 3) is ``det(I + L) = 0``.

Discrete loops: give ``dt`` (or a discrete controller).  A continuous plant is
then discretised exactly with a zero-order hold — delays included exactly as
the modified z-transform (whole samples as ``z^{−k}``) — and every frequency
method evaluates at ``z = e^{jωT₀}``.

File format (TOML) of :func:`load_loop` / :func:`save_loop`::

    name = "my loop"
    source = "where the numbers come from"
    channels = ["rudder", "aileron"]       # m names (plant inputs / controller outputs)
    outputs = ["beta", "omega_y"]          # optional, p names (plant outputs)
    delay_s = [0.04, 0.04]                 # optional, seconds (a scalar applies to all)
    gains = [1.0, 1.0]                     # optional channel gains
    dt = 0.02                              # optional sampling period T0 (s): discrete loop

    [plant]                                # state space: A, B, C, D (and dt if discrete)
    A = [[...]]
    B = [[...]]
    C = [[...]]
    D = [[...]]                            # optional (zeros)

    [controller]                           # or a static gain ...
    gain = [[...]]
    # ... or transfer functions: num = [[[b0, b1, ...], ...], ...], den = same shape
"""

from __future__ import annotations

import math
import os
import tomllib
import warnings
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ._io import write_atomic
from ._validation import (
    bad_number,
    finite_vector,
    path_argument,
    read_text_file,
    real_array,
    real_number,
    unique_names,
)
from .errors import LoopError, type_error
from .lti import (
    StateSpaceData,
    _omega,
    as_state_space,
    block_diagonal,
    evaluate,
    pade_delay,
    sample_delay,
    series,
    static_gain,
    zoh_discretize,
)

__all__ = ["Loop", "lateral_example", "load_loop", "save_loop", "DEFAULT_PADE_ORDER",
           "LATERAL_DESIGN", "LATERAL_COUPLED_DESIGN"]

#: Default order of the Padé approximation of a continuous delay in state-space
#: computations (closed-loop poles).  Even, so that its feedthrough is +1 and it
#: never creates an algebraic loop that the true delay does not have.  The
#: frequency methods never approximate: they use ``e^{−jωτ}`` exactly.
DEFAULT_PADE_ORDER = 8
#: the largest Padé order :meth:`Loop.state_space` accepts (its coefficients span ~(2n)!/n!).
MAX_PADE_ORDER = 30


def _element(obj: object, name: str) -> StateSpaceData:
    """``obj`` (system or array) as state space; anything else is a :class:`LoopError`."""
    if obj is None or isinstance(obj, bool | str | bytes | dict | list | tuple | np.ndarray
                                 | int | float | complex | np.number):
        real_array(obj, name, error=LoopError)  # booleans, complex, ragged, huge integers
    try:
        return as_state_space(obj, name=name)
    except LoopError:
        raise
    except (TypeError, ValueError, OverflowError, ArithmeticError) as exc:
        raise LoopError(f"{name} could not be read as a linear system ({exc}); expected a "
                        "control.StateSpace or TransferFunction with real coefficients, or an "
                        "array of real gains") from None


def _frozen(a: object, dtype: type = float) -> np.ndarray:
    arr: np.ndarray = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


def _renamed(old: str, new: str) -> None:
    warnings.warn(f"Loop.{old} is renamed Loop.{new} (it returns an ndarray; python-control's "
                  f"frequency_response returns a FrequencyResponseData); the old name will be "
                  f"removed", DeprecationWarning, stacklevel=3)


class Loop:
    """A multi-loop feedback system ``u = −K y`` broken at the plant inputs.

    Parameters
    ----------
    plant : control.StateSpace, control.TransferFunction, StateSpaceData or array_like
        ``P`` with p outputs and m inputs (paper 2's ``W``, eq. 1).
    controller : same types
        ``K`` with m outputs and p inputs; negative feedback ``u = −K y``
        (paper 2's ``D = −K``, eq. 2).
    delay : float or array_like (m,), optional
        Pure delay in seconds on each channel at the plant input.
    dt : float, optional
        Sampling period T₀ (s) of a discrete loop.  A continuous plant is
        discretised with a zero-order hold; the controller must then be
        discrete with this ``dt`` (or a static gain).  Inferred from a discrete
        controller or plant when omitted.
    names : sequence of str, optional
        The m channel names (default ``u0, u1, …``).
    output_names : sequence of str, optional
        The p plant output names (default ``y0, …``).
    gains : array_like (m,), optional
        Channel gains ``k`` at the controller outputs (default ones); see
        :meth:`with_gains`.

    Raises
    ------
    LoopError
        Dimension mismatch, improper element, non-finite data, an algebraic
        loop (``I + diag(k) D_K D_P`` singular), inconsistent sampling.

    Examples
    --------
    >>> import control
    >>> loop = Loop(control.tf([1.0], [1.0, 1.0]), 2.0)
    >>> loop.n_channels, loop.n_outputs, loop.is_discrete
    (1, 1, False)
    >>> complex(loop.frequency_response_array([0.0])[0, 0, 0])
    (2+0j)
    """

    __slots__ = ("_plant", "_controller", "_delay", "_dt", "_names", "_outputs", "_gains",
                 "_plant_eff", "name", "_cache")

    def __init__(self, plant: object, controller: object, *, delay: object = None,
                 dt: float | None = None, names: Sequence[str] | None = None,
                 output_names: Sequence[str] | None = None, gains: object = None,
                 name: str = "loop") -> None:
        # aeroftc's own state space needs no conversion (and no python-control import)
        P = plant if isinstance(plant, StateSpaceData) else _element(plant, "plant")
        K = controller if isinstance(controller, StateSpaceData) else \
            _element(controller, "controller")
        p, m = P.n_outputs, P.n_inputs
        if m == 0 or p == 0:
            raise LoopError(f"plant has {p} outputs and {m} inputs; a loop needs at least one "
                            "of each")
        if (K.n_outputs, K.n_inputs) != (m, p):
            raise LoopError(
                f"controller has {K.n_outputs} outputs and {K.n_inputs} inputs but the plant has "
                f"{m} inputs and {p} outputs; the controller must map the plant's {p} outputs "
                f"to its {m} inputs (shape {m} x {p})")
        # sampling
        if dt is not None:
            if bad_number(dt) is not None or not math.isfinite(float(dt)) or float(dt) <= 0:
                raise LoopError(f"dt is {dt!r}; expected a positive sampling period in "
                                "seconds, or None for a continuous loop")
            dt = float(dt)
        dts = [s.dt for s in (P, K) if s.dt is not None and s.n_states > 0]
        if dt is None and dts:
            dt = dts[0]
        for who, s in (("plant", P), ("controller", K)):
            if s.dt is not None and dt is not None and s.n_states > 0 and \
                    not math.isclose(s.dt, dt, rel_tol=1e-12):
                raise LoopError(f"{who} has sampling period {s.dt} s but the loop's is {dt} s; "
                                "every discrete element must use the loop's dt")
        if dt is not None and K.dt is None and K.n_states > 0:
            raise LoopError(f"the loop is discrete (dt = {dt:g} s) but the controller is "
                            "continuous; give a discrete controller (e.g. control.c2d(K, dt, "
                            "'tustin')) or a static gain")
        if K.n_states == 0:
            K = StateSpaceData(K.A, K.B, K.C, K.D, dt)
        if P.n_states == 0 and P.dt is None and dt is not None:
            P = StateSpaceData(P.A, P.B, P.C, P.D, dt)
        tau = np.zeros(m) if delay is None else finite_vector(
            delay if isinstance(delay, list | tuple | np.ndarray) and np.ndim(
                np.asarray(delay, dtype=object)) > 0
            else np.full(m, real_number(delay, "delay", error=LoopError, where="loop")),
            "delay", error=LoopError, size=m, where="loop")
        if np.any(tau < 0):
            raise LoopError(f"delay {tau.tolist()} s: delays must be non-negative seconds")
        with np.errstate(over="ignore"):
            too_many = dt is not None and not np.all(tau / dt <= 1e6)
        if too_many:
            raise LoopError(f"delay {tau.tolist()} s is more than 1e6 samples of dt = {dt:g} s; "
                            "expected a delay of at most a million sampling periods")
        g = np.ones(m) if gains is None else finite_vector(gains, "gains", error=LoopError,
                                                           size=m, where="loop")
        self._plant, self._controller = P, K
        self._delay = _frozen(tau)
        self._dt = dt
        self._gains = _frozen(g)
        self._names = unique_names(names, m, "channel names", "u", error=LoopError,
                                   where="loop")
        self._outputs = unique_names(output_names, p, "output names", "y", error=LoopError,
                                     where="loop")
        self.name = str(name)
        self._cache: dict[str, Any] = {}  # analyses of this (immutable) loop, see stability.py
        # the plant actually seen by a discrete controller: sampled, delays inside, exactly
        if dt is None:
            self._plant_eff = P
        elif P.dt is None:
            self._plant_eff = zoh_discretize(P, dt, input_delay=tau)
        else:
            ratio = tau / dt
            if np.any(np.abs(ratio - np.round(ratio)) > 1e-9):
                raise LoopError(f"the plant is already discrete (dt = {dt} s), so delays must be "
                                f"whole samples; got {tau.tolist()} s — give the continuous "
                                "plant to have fractional delays discretised exactly")
            self._plant_eff = series(block_diagonal(
                [sample_delay(int(round(r)), dt=dt) for r in ratio]), P) if np.any(tau > 0) \
                else P
        # algebraic loop check: I + diag(k) D_K D_P (a delay of a continuous loop is +1 at
        # s → ∞ in the even Padé approximants used; exact delays make it a neutral system)
        D_L = np.diag(g) @ K.D @ self._plant_eff.D
        M = np.eye(m) + D_L
        if np.linalg.cond(M) > 1e12:
            raise LoopError(
                "algebraic loop: I + diag(gains) D_K D_P is singular (condition number "
                f"{np.linalg.cond(M):.3g}); the feedthroughs of plant and controller cancel the "
                "identity — make the plant or the controller strictly proper")

    # -- properties ---------------------------------------------------------
    @property
    def plant(self) -> StateSpaceData:
        """The plant ``P`` as given (continuous or discrete)."""
        return self._plant

    @property
    def controller(self) -> StateSpaceData:
        """The controller ``K``."""
        return self._controller

    @property
    def n_channels(self) -> int:
        """Number of channels m (plant inputs = controller outputs)."""
        return self._plant.n_inputs

    @property
    def n_outputs(self) -> int:
        """Number of plant outputs p (= controller inputs)."""
        return self._plant.n_outputs

    @property
    def dt(self) -> float | None:
        """Sampling period T₀ in seconds, or None for a continuous loop."""
        return self._dt

    @property
    def is_discrete(self) -> bool:
        """True for a discrete loop (z = e^{jωT₀})."""
        return self._dt is not None

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Names of the m channels."""
        return self._names

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the p plant outputs."""
        return self._outputs

    @property
    def delay(self) -> np.ndarray:
        """Delay of each channel in seconds, shape (m,)."""
        return self._delay

    @property
    def gains(self) -> np.ndarray:
        """Channel gains ``k`` at the controller outputs, shape (m,)."""
        return self._gains

    @property
    def sampled_plant(self) -> StateSpaceData:
        """The plant the controller sees: ``P`` itself if continuous; if discrete the
        exact ZOH sampled plant with the channel delays inside."""
        return self._plant_eff

    def __repr__(self) -> str:
        kind = "continuous" if self._dt is None else f"discrete dt={self._dt:g} s"
        return (f"Loop({self.name!r}: {self.n_channels} channels {list(self._names)}, "
                f"{self.n_outputs} outputs, {kind}, delay={self._delay.tolist()} s, "
                f"gains={self._gains.tolist()})")

    # -- derived loops ------------------------------------------------------
    def with_gains(self, gains: object, channels: object = None) -> Loop:
        """The same loop with channel gains ``diag(k)`` at the controller outputs.

        ``L(k) = diag(k) L``.  Gains multiply the loop's current gains.

        Parameters
        ----------
        gains : float or array_like
            One gain per channel in ``channels`` (a scalar applies to all of them).
        channels : int, str or sequence of them, optional
            The channels (indices or names) scaled; default all.

        Examples
        --------
        >>> loop = Loop(np.eye(2), np.eye(2), names=["a", "b"])
        >>> loop.with_gains(3.0, channels="b").gains
        array([1., 3.])
        """
        m = self.n_channels
        if channels is None:
            idx = list(range(m))
        else:
            if isinstance(channels, str | int | np.integer):
                items = [channels]
            elif isinstance(channels, list | tuple | np.ndarray):
                items = list(channels)
            else:
                raise type_error(LoopError)(
                    f"with_gains: channels is {channels!r}; expected a channel name or index, "
                    "or a list of them")
            idx = [self._channel_index(c) for c in items]
            if len(set(idx)) != len(idx):
                raise LoopError(f"with_gains: channels {items!r} name a channel twice")
        k = gains if isinstance(gains, list | tuple | np.ndarray) and np.ndim(
            np.asarray(gains, dtype=object)) > 0 else np.full(
            len(idx), real_number(gains, "gains", error=LoopError, where="with_gains"))
        k = finite_vector(k, "gains", error=LoopError, size=len(idx), where="with_gains")
        new = self._gains.copy()
        new[idx] = new[idx] * k
        return Loop(self._plant, self._controller, delay=self._delay, dt=self._dt,
                    names=self._names, output_names=self._outputs, gains=new, name=self.name)

    def _channel_index(self, c: object) -> int:
        if isinstance(c, str):
            if c not in self._names:
                raise LoopError(f"unknown channel {c!r}; the channels are {list(self._names)}")
            return self._names.index(c)
        if isinstance(c, int | np.integer) and not isinstance(c, bool):
            if not 0 <= int(c) < self.n_channels:
                raise LoopError(f"channel index {c} out of range 0..{self.n_channels - 1}")
            return int(c)
        raise LoopError(f"channel {c!r}: expected a channel name or index")

    # -- frequency responses ------------------------------------------------
    def frequency_response_array(self, omega: object) -> np.ndarray:
        """``L(jω) = diag(k e^{−jωτ}) K(jω) P(jω)``, a complex ndarray of shape (m, m, N)
        (input cut).

        Exact delays (no Padé).  Discrete loops: ``z = e^{jωT₀}`` with the
        exactly sampled plant.  An ndarray, as :func:`aeroftc.frequency_response_array`
        (python-control's ``frequency_response`` returns a ``FrequencyResponseData``).
        """
        return self.transfer_at(1j * _omega(omega), at="input")

    def output_frequency_response_array(self, omega: object) -> np.ndarray:
        """``P(jω) diag(k e^{−jωτ}) K(jω)``, shape (p, p, N) (output / state cut)."""
        return self.transfer_at(1j * _omega(omega), at="output")

    def frequency_response(self, omega: object) -> np.ndarray:
        """Deprecated name of :meth:`frequency_response_array` (a DeprecationWarning)."""
        _renamed("frequency_response", "frequency_response_array")
        return self.frequency_response_array(omega)

    def output_frequency_response(self, omega: object) -> np.ndarray:
        """Deprecated name of :meth:`output_frequency_response_array` (a DeprecationWarning)."""
        _renamed("output_frequency_response", "output_frequency_response_array")
        return self.output_frequency_response_array(omega)

    def transfer_at(self, s: object, *, at: str = "input") -> np.ndarray:
        """The loop transfer matrix at complex s-plane points (Nyquist contours).

        ``at="input"``: ``L(s)`` (m, m, N); ``at="output"``: ``P(s) diag(k e^{−sτ}) K(s)``
        (p, p, N).  A discrete loop is evaluated at ``z = e^{s T₀}``; its delays are
        inside the sampled plant, so the channel factor is the gains alone.
        """
        if at not in ("input", "output"):
            raise LoopError(f"at {at!r}: expected 'input' or 'output'")
        x = np.asarray(s, dtype=complex).reshape(-1)
        if self._dt is None:
            pts = x
            fac = self._gains[:, None] * np.exp(-np.outer(self._delay, x))
        else:
            pts = np.exp(x * self._dt)
            fac = np.broadcast_to(self._gains[:, None], (self.n_channels, x.size)).astype(complex)
        Pw = evaluate(self._plant_eff, pts)
        Kw = evaluate(self._controller, pts)
        if at == "input":
            return np.einsum("ipN,pjN->ijN", Kw, Pw) * fac[:, None, :]
        return np.einsum("imN,mjN->ijN", Pw, Kw * fac[:, None, :])

    # -- state space --------------------------------------------------------
    def open_loop_poles(self) -> np.ndarray:
        """Poles of ``P`` and ``K`` together (z-plane for a discrete loop, where the
        sampled plant's delay states add poles at z = 0).  Delays add none."""
        return np.concatenate([self._plant_eff.poles(), self._controller.poles()])

    def state_space(self, pade_order: int | None = None) -> StateSpaceData:
        """The open loop ``L`` (input to output of the broken plant inputs) in state space.

        Continuous delays by a Padé approximation of ``pade_order`` (default
        :data:`DEFAULT_PADE_ORDER`); discrete loops are exact.
        """
        if pade_order is not None and (
                isinstance(pade_order, bool) or not isinstance(pade_order, int | np.integer)
                or not 1 <= int(pade_order) <= MAX_PADE_ORDER):
            raise LoopError(f"pade_order is {pade_order!r}; expected an integer from 1 to "
                            f"{MAX_PADE_ORDER} (higher orders are numerically meaningless; the "
                            "frequency methods use the exact delay e^(-s tau))")
        L = series(self._plant_eff, self._controller)  # K P
        if self._dt is None and np.any(self._delay > 0):
            order = DEFAULT_PADE_ORDER if pade_order is None else int(pade_order)
            L = series(L, block_diagonal([pade_delay(t, order) for t in self._delay]))
        G = static_gain(np.diag(self._gains), dt=self._dt)
        return series(L, G)

    def to_dict(self) -> dict[str, Any]:
        """A TOML/JSON-ready description (the loop file format)."""
        out: dict[str, Any] = {"name": self.name, "channels": list(self._names),
                               "outputs": list(self._outputs),
                               "delay_s": self._delay.tolist(), "gains": self._gains.tolist()}
        if self._dt is not None:
            out["dt"] = self._dt
        for key, s in (("plant", self._plant), ("controller", self._controller)):
            d: dict[str, Any] = {}
            if s.n_states == 0:
                d["gain"] = s.D.tolist()
            else:
                d.update(A=s.A.tolist(), B=s.B.tolist(), C=s.C.tolist(), D=s.D.tolist())
                if s.dt is not None:
                    d["dt"] = s.dt
            out[key] = d
        return out


# ---------------------------------------------------------------------------
# loop files


def _element_from_table(tab: object, key: str, where: str) -> object:
    if not isinstance(tab, dict):
        raise LoopError(f"{where}: [{key}] must be a table with A, B, C, D, or gain, or num/den")
    keys = set(tab)
    if "gain" in keys:
        extra = keys - {"gain"}
        if extra:
            raise LoopError(f"{where}: [{key}] has gain and also {sorted(extra)}; give either "
                            "gain or A, B, C, D or num, den")
        return static_gain(real_array(tab["gain"], "gain", error=LoopError,
                                      prefix=f"{where}: [{key}] "))
    if {"num", "den"} <= keys:
        import control

        extra = keys - {"num", "den", "dt"}
        if extra:
            raise LoopError(f"{where}: [{key}] has unknown keys {sorted(extra)}")
        num, den = tab["num"], tab["den"]
        try:
            tf = control.tf(num, den, tab.get("dt", 0) or 0)
        except Exception as exc:  # noqa: BLE001 - report python-control's reason
            raise LoopError(f"{where}: [{key}] num/den are not a valid transfer matrix ({exc}); "
                            "expected num[i][j] and den[i][j] coefficient lists, highest power "
                            "first") from None
        return _element(tf, f"{where} [{key}]")
    need = {"A", "B", "C"}
    if not need <= keys:
        raise LoopError(f"{where}: [{key}] needs A, B, C (and optionally D, dt), or gain, or "
                        f"num/den; got keys {sorted(keys)}")
    extra = keys - {"A", "B", "C", "D", "dt"}
    if extra:
        raise LoopError(f"{where}: [{key}] has unknown keys {sorted(extra)}")
    A, B, C = (real_array(tab[k], k, error=LoopError, prefix=f"{where}: [{key}] ")
               for k in ("A", "B", "C"))
    D = real_array(tab["D"], "D", error=LoopError, prefix=f"{where}: [{key}] ") if "D" in tab \
        else np.zeros((C.shape[0] if C.ndim == 2 else 0, B.shape[1] if B.ndim == 2 else 0))
    dt = tab.get("dt")
    if dt is not None:
        dt = real_number(dt, "dt", error=LoopError, where=f"{where}: [{key}]")
    try:
        return StateSpaceData(A, B, C, D, dt)
    except LoopError as exc:
        raise LoopError(f"{where}: [{key}] {exc}") from None


def load_loop(path: str | os.PathLike[str]) -> Loop:
    """Read a loop file (TOML, format in the module docstring).

    Examples
    --------
    >>> from importlib import resources
    >>> p = resources.files("aeroftc") / "data" / "lateral_loop.toml"
    >>> load_loop(p).channel_names
    ('rudder', 'aileron')
    """
    if hasattr(path, "read_bytes") and not isinstance(path, os.PathLike):
        where = str(path)  # an importlib resource
        text = read_text_file(path, "loop file", error=LoopError)  # type: ignore[arg-type]  # reads as a Path
    else:
        p = path_argument(path, "the loop file", error=LoopError)
        where = str(p)
        text = read_text_file(p, "loop file", error=LoopError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise LoopError(f"{where} is not valid TOML: {exc}") from None
    known = {"name", "source", "channels", "outputs", "delay_s", "gains", "dt", "plant",
             "controller"}
    extra = set(data) - known
    if extra:
        raise LoopError(f"{where}: unknown keys {sorted(extra)}; expected {sorted(known)}")
    for key in ("plant", "controller"):
        if key not in data:
            raise LoopError(f"{where}: missing the [{key}] table")
    P = _element_from_table(data["plant"], "plant", where)
    K = _element_from_table(data["controller"], "controller", where)
    try:
        return Loop(P, K, delay=data.get("delay_s"), dt=data.get("dt"),
                    names=data.get("channels"), output_names=data.get("outputs"),
                    gains=data.get("gains"), name=str(data.get("name", Path(where).stem)))
    except LoopError as exc:
        raise type(exc)(f"{where}: {exc}") from None


def save_loop(loop: Loop, path: str | os.PathLike[str], *, source: str = "",
              overwrite: bool = False) -> Path:
    """Write ``loop`` to a TOML loop file (atomically); :func:`load_loop` reads it back.

    An existing file is kept unless ``overwrite=True``.
    """
    import tomli_w

    if not isinstance(loop, Loop):
        raise type_error(LoopError)(f"save_loop: loop is {loop!r:.60}; expected an aeroftc.Loop")
    if not isinstance(source, str):
        raise type_error(LoopError)(f"save_loop: source is {source!r:.60}; expected a string")
    data = loop.to_dict()
    if source:
        data["source"] = source
    return write_atomic(path, tomli_w.dumps(data), overwrite=overwrite, error=LoopError)


# ---------------------------------------------------------------------------
# paper 2's example

#: The lateral example's design values (ours: paper 2 gives none).  Units:
#: angles in degrees, rates in deg/s, surface deflections in degrees (paper 1's
#: B is per degree; its states are increments from trim, read here in deg, deg/s).
LATERAL_DESIGN: dict[str, float] = {
    "actuator_time_constant_s": 0.05,   # both surfaces, first-order lag 1/(T s + 1)
    "computing_delay_s": 0.03,          # digital computer + transport, each channel
    # rudder: sideslip integral law (feedback part), paper 2 section 2
    "K_p_beta": -1.0,      # deg rudder per deg sideslip
    "K_d_beta": -1.0,      # deg rudder per deg/s of sideslip rate
    "K_i_beta": -0.5,      # deg rudder per deg·s of integrated sideslip
    "T_d_beta_s": 0.05,   # filter of the sideslip-rate term K_d s/(T s + 1)
    # ailerons: roll-rate integral law (feedback part)
    "K_p_omega_x": 1.0,   # deg differential aileron per deg/s roll rate
    "K_i_omega_x": 1.0,   # deg per deg of integrated roll rate
}


def _lateral_parts(design: dict[str, float]) -> tuple[StateSpaceData, StateSpaceData]:
    from .model import airliner

    ac = airliner()
    st = list(ac.states)
    su = list(ac.surfaces)
    lat = [st.index(n) for n in ("beta", "omega_x", "omega_y", "gamma")]
    A = ac.A[np.ix_(lat, lat)]
    b_r = ac.B[lat, su.index("rudder")]
    b_a = ac.B[lat, su.index("aileron_left")] - ac.B[lat, su.index("aileron_right")]
    T = design["actuator_time_constant_s"]
    # states: beta, omega_x, omega_y, gamma, rudder deflection, aileron deflection
    Ap = np.zeros((6, 6))
    Ap[:4, :4] = A
    Ap[:4, 4] = b_r
    Ap[:4, 5] = b_a
    Ap[4, 4] = Ap[5, 5] = -1.0 / T
    Bp = np.zeros((6, 2))
    Bp[4, 0] = Bp[5, 1] = 1.0 / T
    # outputs in paper 2's order y = [beta, omega_y, omega_x, gamma]
    Cp = np.zeros((4, 6))
    for row, k in enumerate((0, 2, 1, 3)):
        Cp[row, k] = 1.0
    P = StateSpaceData(Ap, Bp, Cp, np.zeros((4, 2)))
    # controller u = -K y; rudder from beta: K_p + K_d s/(T_d s+1) + K_i/s
    kp, kd, ki, td = (design["K_p_beta"], design["K_d_beta"], design["K_i_beta"],
                      design["T_d_beta_s"])
    ka, kia = design["K_p_omega_x"], design["K_i_omega_x"]
    # states: z1 = ∫beta, z2 = filter state of the derivative, z3 = ∫omega_x
    Ak = np.diag([0.0, -1.0 / td, 0.0])
    Bk = np.zeros((3, 4))
    Bk[0, 0] = 1.0
    Bk[1, 0] = 1.0 / td
    Bk[2, 2] = 1.0
    # K_d s/(T_d s + 1) = (K_d/T_d) (1 - (1/T_d)/(s + 1/T_d)) realised with z2' = -z2/T_d + beta/T_d
    Ck = np.zeros((2, 3))
    Ck[0, 0] = ki
    Ck[0, 1] = -kd / td
    Ck[1, 2] = kia
    Dk = np.zeros((2, 4))
    Dk[0, 0] = kp + kd / td
    Dk[1, 2] = ka
    K = StateSpaceData(Ak, Bk, Ck, Dk)
    return P, K


#: The cross-coupled lateral design of :func:`lateral_example` (``coupled=True``, the
#: default; ours: paper 2 prints no gains).  Paper 2's eq. 2 is a full 2 × 4 ``D``: both
#: surfaces read β, ω_y, ω_x and γ.  Units as :data:`LATERAL_DESIGN`.  ``u = −K y``, so each
#: entry is the K of ``δ = −K y``.  Design method and resulting poles: docs/stability.md,
#: "The cross-coupled lateral example".
LATERAL_COUPLED_DESIGN: dict[str, float] = {
    "actuator_time_constant_s": 0.05,   # as LATERAL_DESIGN
    "computing_delay_s": 0.03,          # as LATERAL_DESIGN
    # rudder: sideslip integral law with derivative (paper 2 section 2) ...
    "K_p_beta": -0.9,       # deg rudder per deg sideslip
    "K_d_beta": -0.1,       # deg rudder per deg/s of sideslip rate, filter T_d
    "T_d_beta_s": 0.05,
    "K_i_beta": -1.3,       # deg rudder per deg·s of integrated sideslip
    # ... plus a washed-out yaw-rate damper K_r T_w s/(T_w s + 1) ω_y
    "K_r_omega_y": -1.8,    # deg rudder per deg/s yaw rate (above 1/T_w)
    "T_w_omega_y_s": 2.0,   # washout time constant: no rudder in a steady turn
    # ... and a roll-rate / roll-angle feed to the rudder (turn coordination)
    "K_r_omega_x": 1.0,     # deg rudder per deg/s roll rate
    "K_r_gamma": -1.2,      # deg rudder per deg of bank
    # ailerons: roll-rate integral law (paper 2 section 2) ...
    "K_p_omega_x": 1.0,     # deg differential aileron per deg/s roll rate
    "K_i_omega_x": 1.3,     # deg per deg of integrated roll rate
    # ... plus a sideslip feed to the ailerons
    "K_a_beta": 2.0,        # deg differential aileron per deg sideslip
}


def _lateral_coupled_controller(design: dict[str, float]) -> StateSpaceData:
    """``K(s)`` (2 × 4, reading ``y = [β, ω_y, ω_x, γ]``) of the cross-coupled design::

        rudder:  K_p β + K_d s/(T_d s+1) β + K_i β/s + K_r T_w s/(T_w s+1) ω_y
                 + K_r,ωx ω_x + K_r,γ γ
        aileron: K_a,β β + K_p ω_x + K_i ω_x/s

    states: ∫β, derivative filter, ∫ω_x, yaw-rate washout.
    """
    d = design
    td, tw = d["T_d_beta_s"], d["T_w_omega_y_s"]
    Ak = np.diag([0.0, -1.0 / td, 0.0, -1.0 / tw])
    Bk = np.zeros((4, 4))
    Bk[0, 0] = 1.0            # z1' = beta
    Bk[1, 0] = 1.0 / td       # z2' = (beta - z2)/T_d
    Bk[2, 2] = 1.0            # z3' = omega_x
    Bk[3, 1] = 1.0 / tw       # z4' = (omega_y - z4)/T_w; washed-out omega_y = omega_y - z4
    Ck = np.zeros((2, 4))
    Ck[0, 0] = d["K_i_beta"]
    Ck[0, 1] = -d["K_d_beta"] / td
    Ck[0, 3] = -d["K_r_omega_y"]
    Ck[1, 2] = d["K_i_omega_x"]
    Dk = np.zeros((2, 4))
    Dk[0, 0] = d["K_p_beta"] + d["K_d_beta"] / td
    Dk[0, 1] = d["K_r_omega_y"]
    Dk[0, 2] = d["K_r_omega_x"]
    Dk[0, 3] = d["K_r_gamma"]
    Dk[1, 0] = d["K_a_beta"]
    Dk[1, 2] = d["K_p_omega_x"]
    return StateSpaceData(Ak, Bk, Ck, Dk)


def lateral_example(R_rudder: float = 1.0, R_aileron: float = 1.0, *,
                    coupled: bool = True) -> Loop:
    """Paper 2's example: the airliner's lateral loop with rudder and aileron laws.

    Plant: paper 1's airliner, lateral block (β, ω_x, ω_y, γ; rows/columns 4..7
    of its A), the rudder column and the differential aileron
    (``b_aileron_left − b_aileron_right``: δ_a on the left, −δ_a on the right),
    with first-order actuators; outputs in paper 2's order
    ``y = [β, ω_y, ω_x, γ]``; a computing delay on both channels.  Channel gains
    ``R_rudder``, ``R_aileron`` scale the controller outputs (paper 2, Fig. 1).
    Units: deg, deg/s, deg of deflection.  Values ours (paper 2 prints none).

    ``coupled=True`` (default): the cross-coupled laws of an airliner's complex
    control system, a full 2 × 4 ``D`` (paper 2, eq. 2) —
    rudder ``δ_r = −(K_p β + K_d s/(T_d s+1) β + K_i β/s
    + K_r T_w s/(T_w s+1) ω_y + K_r,ωx ω_x + K_r,γ γ)`` (paper 2's sideslip
    integral law with derivative, section 2, plus a washed-out yaw damper and
    a roll-rate / bank-angle feed for turn coordination) and ailerons
    ``δ_a = −(K_a,β β + K_p ω_x + K_i ω_x/s)`` (paper 2's roll-rate integral
    law plus a sideslip feed); values in :data:`LATERAL_COUPLED_DESIGN`.
    Chosen by a random search over ten values (the nine gains and T_w;
    actuators, delay and T_d fixed) keeping the smallest damping ratio of the
    closed-loop modes below 15 rad/s ≥ 0.6, each loop-at-a-time gain margin ≥ 3
    and phase margin ≥ 45°, and asking the domain in the (R_rudder, R_aileron)
    plane to be curved, then rounded (docs/lateral_design_search.py, draw 71).
    Result at (1, 1): closed-loop poles below 40 rad/s −0.211 ± 0.169j
    (ζ = 0.78), −0.504, −0.679, −1.54, −3.74, −7.31 ± 6.78j (ζ = 0.73), −17.6,
    −21.0; rudder loop (aileron closed) gain margin 6.14 at 22.8 rad/s, phase
    margin 60.9°; aileron loop gain margin 38.0 at 25.2 rad/s, phase margin
    94.4°.  The R_aileron boundary rises
    from 37.6 (R_rudder = 0.2) to about 43 near R_rudder = 4.8 and then falls
    to about 23 (a second pole pair), so neither loop's margin is a constant.

    ``coupled=False``: the diagonal design of :data:`LATERAL_DESIGN` (rudder
    from β alone, ailerons from ω_x alone; its domain is nearly a rectangle):
    ``δ_r = −(K_p β + K_d s/(T_d s+1) β + K_i β/s)``,
    ``δ_a = −(K_p ω_x + K_i ω_x/s)``.

    Examples
    --------
    >>> loop = lateral_example()
    >>> loop.channel_names, loop.n_outputs, loop.controller.n_states
    (('rudder', 'aileron'), 4, 4)
    >>> lateral_example(coupled=False).controller.n_states
    3
    """
    if not isinstance(coupled, bool | np.bool_):
        raise LoopError(f"coupled is {coupled!r}; expected True (the cross-coupled design) or "
                        "False (the diagonal one)")
    design = LATERAL_COUPLED_DESIGN if coupled else LATERAL_DESIGN
    P, K = _lateral_parts(design)
    name = "lateral example"
    if coupled:
        K = _lateral_coupled_controller(design)
        name = "lateral example (coupled)"
    tau = design["computing_delay_s"]
    loop = Loop(P, K, delay=[tau, tau], names=["rudder", "aileron"],
                output_names=["beta", "omega_y", "omega_x", "gamma"], name=name)
    return loop.with_gains([R_rudder, R_aileron])


def _data_path(name: str) -> Any:
    return resources.files("aeroftc") / "data" / name
