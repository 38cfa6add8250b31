"""Time simulation of the healthy, failed and reconfigured aircraft with actuator limits.

Paper 1 (Kulchak, Kosyanchuk, Zybin 2018), Fig. 2: the aircraft ``x' = A x + B_f u_p``
(eq. 1 with ``B_f = B F``) flown through the reconfiguration law ``u_p = H u`` (eq. 3)
with every surface held inside its position limits.

Model of one step ``[t_k, t_k + dt)``
-------------------------------------
1. Pilot command ``u_k`` (deg, one channel per surface, sampled at ``t_k``) plus,
   when a :class:`Controller` is given, its feedback ``-K y_k`` (negative feedback,
   ``L = K P``; the law is digital: it samples at every step).
2. Surface demand ``d_k = H u_k`` (or ``allocator(u_k)``) — the *commanded* deflection.
3. Actuator input ``w_k``: ``d_k`` clipped to the position limits, then to the rate
   limit: an ideal actuator (time constant 0) moves at most ``R dt`` per step; a
   first-order actuator ``δ' = (w − δ)/τ`` gets ``w`` clipped to ``δ_k ± R τ``, so its
   rate ``|w − δ|/τ`` is at most ``R`` at ``t_k`` and falls during the step (exact).
4. The linear part ``z = [x; δ_lagged]`` advances *exactly* with ``w_k`` held:
   ``z_{k+1} = Φ z_k + Γ w_k`` where ``[[Φ, Γ], [0, I]] = expm([[A_z, B_z], [0, 0]] dt)``
   (zero-order hold, ``scipy.linalg.expm`` of the augmented matrix).

Without any limit reached the result is the ZOH response of the linear system, equal
to ``scipy.signal.lsim(..., interp=False)`` to rounding (``tests/test_simulation.py``).

Units: commands, demands and deflections in degrees, the unit of the model's limits;
``B`` is applied to deflections in degrees, and the states come out in the units the
model implies for that input (for the airliner of paper 1, whose angle rows are
homogeneous, angles in deg and rates in deg/s).

Examples
--------
>>> import aeroftc
>>> ac = aeroftc.airliner()
>>> res = aeroftc.simulate(ac, "stabilizer:step:-2@1", t_final=5.0)
>>> res.time.size, res.within_limits
(501, True)
>>> round(float(res.state("omega_z").max()), 3) > 0
True
"""

from __future__ import annotations

import csv
import importlib
import io
import itertools
import math
import os
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import scipy.linalg

from ._io import write_atomic
from ._results import no_axes, result
from ._validation import (
    bad_number,
    describe,
    finite_matrix,
    finite_vector,
    real_array,
    real_number,
)

# the command language lives in aeroftc.commands; re-exported so that
# ``aeroftc.simulation.Command`` (and SPEC_HELP, Signal, parse_command) keep working
from .commands import SPEC_HELP, Command, Signal, _CommandBatch, parse_command  # noqa: F401
from .controller import Controller
from .errors import SimulationError, type_error
from .failures import Failure, parse_failures
from .model import Aircraft
from .reconfiguration import limit_use

if TYPE_CHECKING:  # annotations of .plot only: matplotlib is imported on use
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "LimitUse",
    "SimulationResult",
    "SimulationBatch",
    "Scenario",
    "scenarios",
    "simulate",
    "simulate_many",
    "simulation_memory",
    "DEFAULT_DT",
]

_R = TypeVar("_R")

#: Default step (s): 100 Hz, a usual flight-control computer rate.
DEFAULT_DT = 0.01

#: A rate clip smaller than this (relative, deg) is rounding, not a rate limit reached.
_RATE_TOL = 1e-9


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
@result
@dataclass(frozen=True)
class LimitUse:
    """How one surface used its travel during a run.

    Attributes
    ----------
    surface : str
    lower_deg, upper_deg : float
        Position limits.
    time_on_limit_s : float
        Total time the demand lay beyond a limit, so the actuator was driven
        against the stop (samples × dt).
    intervals : tuple of (start_s, end_s, side)
        Those periods, ``side`` ``"upper"`` or ``"lower"``.
    time_rate_limited_s : float
        Total time the rate limit clipped the command.
    peak_ratio : float
        Largest demand / limit on the side demanded (``inf`` when a limit of 0
        is crossed, e.g. spoilers 0…55 asked for a negative deflection; 0 when unlimited).
        At most 1 means the demand never left the limits.
    peak_demand_deg : float
        The demand at that peak (signed).
    max_demand_deg, min_demand_deg : float
        Extremes of the demand.
    """

    surface: str
    lower_deg: float
    upper_deg: float
    time_on_limit_s: float
    intervals: tuple[tuple[float, float, str], ...]
    time_rate_limited_s: float
    peak_ratio: float
    peak_demand_deg: float
    max_demand_deg: float
    min_demand_deg: float

    @property
    def within_limits(self) -> bool:
        """The demand never left the position limits."""
        return not self.intervals

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (non-finite numbers become None)."""
        def fin(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {"surface": self.surface, "lower_deg": fin(self.lower_deg),
                "upper_deg": fin(self.upper_deg), "time_on_limit_s": self.time_on_limit_s,
                "intervals": [list(iv) for iv in self.intervals],
                "time_rate_limited_s": self.time_rate_limited_s,
                "peak_ratio": fin(self.peak_ratio), "peak_demand_deg": self.peak_demand_deg,
                "max_demand_deg": self.max_demand_deg, "min_demand_deg": self.min_demand_deg,
                "within_limits": self.within_limits}


@result
@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One simulated run.

    Attributes
    ----------
    label : str
        Scenario label.
    model : str
    time : ndarray, shape (N,)
        ``0, dt, …, t_final``.
    states : ndarray, shape (N, m)
        Aircraft states (model units, see the module docstring).
    outputs : ndarray, shape (N, p)
        ``y = C x + D δ``.
    pilot_deg : ndarray, shape (N, n)
        Pilot command per channel.
    feedback_deg : ndarray, shape (N, n)
        Control-law contribution per channel (zeros without a law).
    demand_deg : ndarray, shape (N, n)
        Commanded surface deflections ``H (pilot + feedback)`` (or the allocator's).
    deflection_deg : ndarray, shape (N, n)
        Actual deflections (after limits, rate limits and actuator lags).
    state_names, output_names, surfaces : tuple of str
    failure : Failure
    H : ndarray or None
        The reconfiguration matrix (None when an allocator was used).
    limit_use : tuple of LimitUse
        Per surface.
    dt : float
    """

    label: str
    model: str
    time: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    pilot_deg: np.ndarray
    feedback_deg: np.ndarray
    demand_deg: np.ndarray
    deflection_deg: np.ndarray
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    surfaces: tuple[str, ...]
    failure: Failure
    H: np.ndarray | None
    limit_use: tuple[LimitUse, ...]
    dt: float

    @property
    def within_limits(self) -> bool:
        """Every surface's demand stayed inside its position limits."""
        return all(u.within_limits for u in self.limit_use)

    def state(self, name: str) -> np.ndarray:
        """Time history of state (or, failing that, output) ``name``."""
        if name in self.state_names:
            return self.states[:, self.state_names.index(name)]
        if name in self.output_names:
            return self.outputs[:, self.output_names.index(name)]
        raise SimulationError(f"unknown state {name!r}; known states: "
                              f"{', '.join(self.state_names)}")

    def _surface(self, name: str) -> int:
        if name not in self.surfaces:
            raise SimulationError(f"unknown surface {name!r}; known surfaces: "
                                  f"{', '.join(self.surfaces)}")
        return self.surfaces.index(name)

    def deflection(self, name: str) -> np.ndarray:
        """Actual deflection (deg) of surface ``name``."""
        return self.deflection_deg[:, self._surface(name)]

    def demand(self, name: str) -> np.ndarray:
        """Commanded deflection (deg) of surface ``name``."""
        return self.demand_deg[:, self._surface(name)]

    def use(self, name: str) -> LimitUse:
        """The :class:`LimitUse` of surface ``name``."""
        return self.limit_use[self._surface(name)]

    def deviation_from(self, reference: SimulationResult,
                       names: Sequence[str] | None = None) -> dict[str, float]:
        """``max_t |x(t) − x_ref(t)| / max_t |x_ref(t)|`` per state (the measure used in the docs).

        ``reference`` must have the same time grid.  A reference that stays at 0
        gives ``inf`` for any difference (0 when both stay at 0).
        """
        if reference.time.shape != self.time.shape or not np.allclose(reference.time, self.time):
            raise SimulationError("deviation_from: the two runs have different time grids; "
                                  "simulate both with the same t_final and dt")
        out = {}
        for n in names or self.state_names:
            a, b = self.state(n), reference.state(n)
            diff, peak = float(np.max(np.abs(a - b))), float(np.max(np.abs(b)))
            out[n] = diff / peak if peak > 0 else (0.0 if diff == 0 else math.inf)
        return out

    def to_dict(self, *, series: bool = True) -> dict[str, Any]:
        """JSON-ready dictionary: summary, limit use and (``series=True``) the time histories."""
        d: dict[str, Any] = {
            "label": self.label, "model": self.model, "dt": self.dt,
            "t_final": float(self.time[-1]), "samples": int(self.time.size),
            "failed": list(self.failure.failed),
            "effectiveness": self.failure.effectiveness.tolist(),
            "H": None if self.H is None else self.H.tolist(),
            "within_limits": self.within_limits,
            "surfaces": list(self.surfaces), "states": list(self.state_names),
            "limit_use": [u.to_dict() for u in self.limit_use],
        }
        if series:
            d["series"] = {name: col.tolist() for name, col in self._columns()}
        return d

    def _columns(self) -> list[tuple[str, np.ndarray]]:
        cols = [("t", self.time)]
        cols += [(n, self.states[:, k]) for k, n in enumerate(self.state_names)]
        if tuple(self.output_names) != tuple(self.state_names):
            cols += [(f"y_{n}", self.outputs[:, k]) for k, n in enumerate(self.output_names)]
        for prefix, arr in (("pilot", self.pilot_deg), ("feedback", self.feedback_deg),
                            ("demand", self.demand_deg), ("deflection", self.deflection_deg)):
            cols += [(f"{prefix}_{n}", arr[:, k]) for k, n in enumerate(self.surfaces)]
        return cols

    def to_csv(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write the time histories to a CSV file (one row per sample, header line first).

        Columns: ``t``, the states, the outputs (when ``C ≠ I``), then
        ``pilot_``, ``feedback_``, ``demand_``, ``deflection_`` per surface (deg).
        An existing file is kept unless ``overwrite=True``; the write is atomic.
        """
        cols = self._columns()
        data = np.column_stack([c for _, c in cols])
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow([n for n, _ in cols])
        for row in data:
            w.writerow([repr(float(v)) for v in row])
        p = write_atomic(path, buf.getvalue(), overwrite=overwrite, error=SimulationError)
        return p

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """States and surface deflections against time, limits shaded.

        Calls :func:`aeroftc.plots.plot_simulation` on this result and returns its ``Figure``.
        The figure has several axes, so it is always a new one: ``ax`` must be None (a
        ``TypeError`` otherwise); ``kw`` go to the function.  matplotlib is imported
        only here: computing never needs it.
        """
        no_axes(self, ax)
        from .plots import plot_simulation

        return plot_simulation(self, **kw)


@result
@dataclass(frozen=True)
class SimulationBatch(Sequence[SimulationResult]):
    """The results of :func:`simulate_many`, in scenario order; index by position or label."""

    results: tuple[SimulationResult, ...]
    discretisations: int = 0

    def __len__(self) -> int:
        return len(self.results)

    def __iter__(self) -> Iterator[SimulationResult]:
        return iter(self.results)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, str):
            for r in self.results:
                if r.label == key:
                    return r
            raise KeyError(f"no scenario labelled {key!r}; labels: "
                           f"{', '.join(r.label for r in self.results)}")
        return self.results[key]

    @property
    def labels(self) -> tuple[str, ...]:
        """Scenario labels."""
        return tuple(r.label for r in self.results)

    def to_dict(self, *, series: bool = False) -> dict[str, Any]:
        """JSON-ready: every result's :meth:`SimulationResult.to_dict`."""
        return {"results": [r.to_dict(series=series) for r in self.results],
                "discretisations": self.discretisations}

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """The envelope of the runs: states and deflections against time, limits shaded.

        Calls :func:`aeroftc.plots.plot_simulation_batch` and returns its ``Figure`` (always
        a new one of several axes: ``ax`` must be None); ``kw`` go to the function.
        """
        no_axes(self, ax)
        from .plots import plot_simulation_batch

        return plot_simulation_batch(self, **kw)


# ---------------------------------------------------------------------------
# scenarios and laws
# ---------------------------------------------------------------------------
Allocator = Callable[[np.ndarray], Any]


@dataclass(frozen=True, eq=False)
class Scenario:
    """One run for :func:`simulate_many`.

    Attributes
    ----------
    command : Command or SPEC str
    failed : failure specification or None (see :func:`aeroftc.parse_failures`)
    law : "none", "pinv", "selected", "xi=N", an ``(n, n)`` matrix, a
        ReconfigurationStep, or None (= "none": ``H = I``)
    controller : Controller or None
    allocator : callable or None (replaces ``law``)
    x0 : initial state or None
    label : str (default built from the parts)
    """

    command: Any = None
    failed: Any = None
    law: Any = None
    controller: Controller | None = None
    allocator: Allocator | None = None
    x0: Any = None
    label: str = ""


def scenarios(
    commands: Sequence[Any] | Any,
    *,
    failures: Sequence[Any] = (None,),
    laws: Sequence[Any] = ("none",),
    controllers: Sequence[Controller | None] = (None,),
) -> list[Scenario]:
    """The product failures × laws × controllers × commands as a list of :class:`Scenario`.

    For the healthy aircraft (failure ``None``) every law is ``H = I``, so only
    the first law is kept there (no duplicate runs).  A single command may be
    passed bare.

    Examples
    --------
    >>> from aeroftc import scenarios
    >>> [s.label for s in scenarios("stabilizer:step:-5@1", failures=[None, "stabilizer"],
    ...                             laws=["none", "pinv", "selected"])]
    ['healthy', 'stabilizer failed, none', 'stabilizer failed, pinv', 'stabilizer failed, selected']
    """
    if isinstance(commands, str | Command | Signal):
        commands = [commands]
    for what, seq in (("commands", commands), ("failures", failures), ("laws", laws),
                      ("controllers", controllers)):
        if isinstance(seq, str | bytes | Mapping) and what != "commands" \
                or not isinstance(seq, Iterable):
            raise type_error(SimulationError)(
                f"scenarios: {what} is {describe(seq)} ({type(seq).__name__}); expected a "
                f"list (e.g. {what}=[...])")
    cmds = list(commands)
    out = []
    for f, law, ctl, cmd in itertools.product(failures, laws, controllers, cmds):
        if _is_healthy(f) and law is not laws[0]:
            continue
        parts = ["healthy" if _is_healthy(f) else f"{_failure_text(f)} failed"]
        if not _is_healthy(f):
            parts[0] += f", {_law_text(law)}"
        if len(controllers) > 1:
            parts.append(ctl.name if ctl is not None else "open loop")
        if len(cmds) > 1:
            parts.append(parse_command(cmd).spec())
        out.append(Scenario(command=cmd, failed=f, law=law, controller=ctl,
                            label="; ".join(parts)))
    return out


def _is_healthy(f: object) -> bool:
    if f is None:
        return True
    if isinstance(f, str):
        return f.strip().lower() in ("", "none")
    if isinstance(f, Failure):
        return bool(np.all(f.effectiveness == 1))
    return False


def _failure_text(f: object) -> str:
    if isinstance(f, Failure):
        return f.label()
    if isinstance(f, str):
        return f
    if isinstance(f, Mapping):
        return ",".join(f"{k}@{v:g}" for k, v in f.items())
    if isinstance(f, Iterable) and not isinstance(f, np.ndarray):
        return ",".join(map(str, f))
    return "custom"


def _law_text(law: object) -> str:
    if law is None:
        return "none"
    if isinstance(law, str):
        return law
    if hasattr(law, "xi"):
        return f"xi={law.xi}"
    return "custom H"


def resolve_law(model: Aircraft, failed: object, law: object) -> np.ndarray:
    """The reconfiguration matrix ``H`` named by ``law`` for ``failed``.

    ``"none"``/None: ``I`` (the failed aircraft without reconfiguration);
    ``"pinv"``: paper 1's pseudo-inverse law (eq. 17, ``ξ = 0``); ``"selected"``:
    the first admissible law of :func:`aeroftc.reconfigure`; ``"xi=N"``: step ``N``
    (aeroftc numbering, see docs/papers.md); an ``(n, n)`` array or any law
    object with an ``H`` attribute (ReconfigurationStep, FrontLaw,
    ConstrainedReconfiguration): used as given.
    """
    n = model.n_surfaces
    if law is None or isinstance(law, str) and law.strip().lower() == "none":
        return np.eye(n)
    if hasattr(law, "H"):  # a ReconfigurationStep, FrontLaw, ConstrainedReconfiguration, ...
        law = law.H
    if not isinstance(law, str):
        return finite_matrix(law, "H", error=SimulationError, shape=(n, n))
    key = law.strip().lower()
    from .reconfiguration import reconfigure

    if key not in ("pinv", "selected") and not key.startswith("xi="):
        raise SimulationError(f"unknown reconfiguration law {law!r}; expected none, pinv, "
                              "selected or xi=N")
    if _is_healthy(failed):
        return np.eye(n)
    rec = reconfigure(model, failed)
    if key == "pinv":
        return rec.steps[0].H
    if key == "selected":
        if rec.selected is None:
            raise SimulationError(f"no admissible law for this failure ({rec.reason}); choose "
                                  "xi=N or pinv")
        return rec.selected.H
    try:
        xi = int(key[3:])
    except ValueError:
        raise SimulationError(f"reconfiguration law {law!r}: expected xi=N with an integer N"
                              ) from None
    if not 0 <= xi < len(rec.steps):
        raise SimulationError(f"reconfiguration law {law!r}: xi must be 0..{len(rec.steps) - 1} "
                              f"for this failure (rank {rec.rank})")
    return rec.steps[xi].H


# ---------------------------------------------------------------------------
# engines besides "linear": a registry of names, as qpsolvers keeps its solvers
# ---------------------------------------------------------------------------
#: ``simulate(..., engine=NAME)``: NAME → ``"module:function"``, imported on first use,
#: so this module does not import the engines that stand later in the data flow (the
#: JSBSim one needs this module's scenario machinery).
_ENGINES: dict[str, str] = {"jsbsim": "aeroftc.nonlinear:simulate_nonlinear"}


def _engine(name: object) -> Any:
    """The simulate-like function of engine ``name``."""
    target = _ENGINES.get(name) if isinstance(name, str) else None
    if target is None:
        raise SimulationError(f"unknown simulation engine {name!r}; expected 'linear' or "
                              f"{', '.join(map(repr, _ENGINES))}")
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)


# ---------------------------------------------------------------------------
# the engine
# ---------------------------------------------------------------------------
_ZOH_CACHE: OrderedDict[tuple[bytes, bytes, float], tuple[np.ndarray, np.ndarray]] = \
    OrderedDict()
_ZOH_CACHE_SIZE = 64


def zoh(Az: np.ndarray, Bz: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation ``(Φ, Γ)`` by one matrix exponential (cached).

    ``expm([[A, B], [0, 0]] dt) = [[Φ, Γ], [0, I]]`` (Van Loan's block formula).
    """
    key = (np.ascontiguousarray(Az).tobytes(), np.ascontiguousarray(Bz).tobytes(), float(dt))
    hit = _ZOH_CACHE.get(key)
    if hit is not None:
        _ZOH_CACHE.move_to_end(key)
        return hit
    nz, nu = Bz.shape
    M = np.zeros((nz + nu, nz + nu))
    M[:nz, :nz] = Az * dt
    M[:nz, nz:] = Bz * dt
    E = scipy.linalg.expm(M)
    Phi, Gam = E[:nz, :nz].copy(), E[:nz, nz:].copy()
    Phi.setflags(write=False)
    Gam.setflags(write=False)
    _ZOH_CACHE[key] = (Phi, Gam)
    if len(_ZOH_CACHE) > _ZOH_CACHE_SIZE:
        _ZOH_CACHE.popitem(last=False)
    return Phi, Gam


@dataclass(frozen=True)
class _Plant:
    """Augmented linear part for one failure: ``z = [x; δ_lagged]``, input ``w`` (n)."""

    Phi: np.ndarray
    Gam: np.ndarray
    lag: np.ndarray         # bool (n,)
    m: int
    decay: np.ndarray       # e^{-dt/τ} for lagged surfaces (n_l,)


def _augment(model: Aircraft, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A, Bf = model.A, model.B * f
    m, n = Bf.shape
    tau = np.zeros(n) if model.time_constants_s is None else np.asarray(model.time_constants_s)
    lag = tau > 0
    nl = int(lag.sum())
    Az = np.zeros((m + nl, m + nl))
    Bz = np.zeros((m + nl, n))
    Az[:m, :m] = A
    Az[:m, m:] = Bf[:, lag]
    Bz[:m, ~lag] = Bf[:, ~lag]
    li = np.flatnonzero(lag)
    for j, k in enumerate(li):
        Az[m + j, m + j] = -1.0 / tau[k]
        Bz[m + j, k] = 1.0 / tau[k]
    return Az, Bz, lag


def _plant(model: Aircraft, f: np.ndarray, dt: float) -> _Plant:
    Az, Bz, lag = _augment(model, f)
    Phi, Gam = zoh(Az, Bz, dt)
    m = model.n_states
    tau = np.zeros(model.n_surfaces) if model.time_constants_s is None \
        else np.asarray(model.time_constants_s)
    return _Plant(Phi=Phi, Gam=Gam, lag=lag, m=m, decay=np.exp(-dt / tau[lag]))


@dataclass
class _Case:
    """Resolved inputs of one scenario."""

    label: str
    failure: Failure
    H: np.ndarray | None
    allocator: Allocator | None
    pilot: np.ndarray | None    # (N, n), evaluated per chunk (see simulate_many)
    law: Controller | None
    x0: np.ndarray
    command: Command | None = None


def _time_grid(t_final: object, dt: object) -> tuple[np.ndarray, float]:
    if bad_number(t_final) is not None:
        raise type_error(SimulationError)(f"t_final is {bad_number(t_final)}; expected a "
                                          "number of seconds")
    tf = float(t_final)  # type: ignore[arg-type]  # bad_number() accepted it
    if not math.isfinite(tf) or tf <= 0:
        raise SimulationError(f"t_final is {t_final!r} s; expected a positive number of seconds")
    if dt is None:
        h = DEFAULT_DT
    else:
        if bad_number(dt) is not None:
            raise type_error(SimulationError)(f"dt is {bad_number(dt)}; expected a number of "
                                              "seconds")
        h = float(dt)  # type: ignore[arg-type]  # bad_number() accepted it
        if not math.isfinite(h) or h <= 0:
            raise SimulationError(f"dt is {dt!r} s; expected a positive step in seconds")
    ratio = tf / h
    if not math.isfinite(ratio) or ratio > 10_000_000.5:
        raise SimulationError(f"t_final/dt = {tf:g}/{h:g} = {ratio:.3g} steps is too many; "
                              "expected at most 1e7 (use a larger --dt or a shorter --t-final)")
    steps = int(round(ratio))
    if steps < 1 or not math.isclose(steps * h, tf, rel_tol=1e-9, abs_tol=1e-12):
        raise SimulationError(f"t_final={tf:g} s is not a whole number of steps dt={h:g} s; "
                              "choose t_final as a multiple of dt")
    if steps > 10_000_000:
        raise SimulationError(f"t_final/dt = {steps} steps is too many; expected at most 1e7")
    return np.arange(steps + 1) * h, h


def _x0(model: Aircraft, x0: object) -> np.ndarray:
    m = model.n_states
    if x0 is None:
        return np.zeros(m)
    if isinstance(x0, Mapping):
        out = np.zeros(m)
        for k, v in x0.items():
            if k not in model.states:
                raise SimulationError(f"x0 names the unknown state {k!r}; known states: "
                                      f"{', '.join(model.states)}")
            out[model.states.index(k)] = float(v)
        if not np.all(np.isfinite(out)):
            raise SimulationError("x0 has a non-finite value; expected finite numbers")
        return out
    return finite_vector(x0, "x0", error=SimulationError, size=m)


def _measure_maps(model: Aircraft, law: Controller) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Mx, Md, E)``: measurement ``y = Mx x + Md δ``, channel map ``u_fb = E (…)``."""
    m, n = model.n_states, model.n_surfaces
    q = len(law.measure)
    Mx, Md = np.zeros((q, m)), np.zeros((q, n))
    for i, name in enumerate(law.measure):
        if name in model.outputs:
            k = model.outputs.index(name)
            Mx[i], Md[i] = model.C[k], model.D[k]
        elif name in model.states:
            Mx[i, model.states.index(name)] = 1.0
        else:
            raise SimulationError(
                f"Controller {law.name!r} measures the unknown signal {name!r}; known outputs: "
                f"{', '.join(model.outputs)}; states: {', '.join(model.states)}")
    E = law.surface_matrix(tuple(model.surfaces), error=SimulationError)
    return Mx, Md, E


def _buffer(work: dict[str, np.ndarray] | None, name: str, shape: tuple[int, ...],
            dtype: type = float, zero: bool = True) -> np.ndarray:
    """A zeroed array; from ``work`` (reused across chunks) when given — then zeroed only
    with ``zero`` (for an array the caller overwrites entirely, it is not)."""
    if work is None:
        return np.zeros(shape, dtype=dtype)
    buf = work.get(name)
    if buf is None or buf.dtype != np.dtype(dtype) or buf.size < math.prod(shape):
        buf = work[name] = np.zeros(math.prod(shape), dtype=dtype)
        return buf.reshape(shape)
    out = buf[:math.prod(shape)].reshape(shape)
    if zero:
        out.fill(0)
    return out


def _step_room(model: Aircraft, lag: np.ndarray, dt: float) -> np.ndarray | None:
    """The per-step clip of the rate: ``R dt`` for ideal actuators, ``R τ`` for lagged ones
    (None without a finite rate limit)."""
    rate = None if model.rate_limits_deg_s is None else np.asarray(model.rate_limits_deg_s)
    if rate is None or not np.any(np.isfinite(rate)):
        return None
    tau = np.zeros(model.n_surfaces) if model.time_constants_s is None \
        else np.asarray(model.time_constants_s)
    return np.where(lag, np.where(lag, rate, 1.0) * tau, rate * dt)  # no inf * 0


def _run_group(model: Aircraft, plant: _Plant, cases: list[_Case], dt: float,
               N: int, work: dict[str, np.ndarray] | None = None,
               chunk: dict[str, np.ndarray] | None = None) -> list[dict[str, np.ndarray]]:
    """Simulate scenarios sharing one discretisation, batched over the scenario axis; every
    case has a controller or an allocator (the open-loop ones run in :func:`_run_open`).

    With ``work`` the big arrays come from (and stay in) that dictionary: the returned
    arrays are then views that the next call overwrites, so the caller must copy what it
    keeps."""
    S = len(cases)
    n, m = model.n_surfaces, plant.m
    lo, hi = (np.asarray(v, float) for v in model.limits_deg)
    lag, nl = plant.lag, int(plant.lag.sum())
    step_room = _step_room(model, lag, dt)
    nz = m + nl
    pilot = np.stack([c.pilot for c in cases],  # type: ignore[misc]  # evaluated: (S, N, n)
                     out=_buffer(work, "pilot", (S, N, n), zero=False))
    Z = _buffer(work, "Z", (S, N, nz), zero=False)              # Z[:, 1:] is computed
    Z[:, 0] = 0.0
    Z[:, 0, :m] = np.stack([c.x0 for c in cases])
    W = _buffer(work, "W", (S, N, n), zero=False)               # actuator inputs (all set)
    demand = _buffer(work, "demand", (S, N, n), zero=False)     # (all set)
    fb = _buffer(work, "fb", (S, N, n))
    rate_hit = _buffer(work, "rate_hit", (S, N, n), bool)
    use_alloc = any(c.allocator is not None for c in cases)
    Hs = np.stack([np.eye(n) if c.H is None else c.H for c in cases])  # (S, n, n)

    # every case here has a controller or an allocator (simulate_many runs the others in
    # _run_open); feedback (padded to a common controller order across the batch).  The loop
    # state is v = [z (nz), w_prev (n), xc (nc)]; the measurement, the feedback and
    # the controller update are all linear in v:  [u_fb_neg; xc_next] = G v.
    nc = max((c.law.n_states for c in cases if c.law is not None), default=0)
    nv = nz + n + nc
    # actual deflections at t_k from v: lagged = actuator state, ideal = last held input
    Sd = np.zeros((n, nv))
    li, ii = np.flatnonzero(lag), np.flatnonzero(~lag)
    Sd[li, m + np.arange(nl)] = 1.0
    Sd[ii, nz + ii] = 1.0
    G = np.zeros((S, n + nc, nv))
    for s, c in enumerate(cases):
        if c.law is None:
            continue
        a, b, cc, d = c.law.discrete(dt)
        k1 = a.shape[0]
        meas_x, meas_d, chan = _measure_maps(model, c.law)
        My = np.zeros((meas_x.shape[0], nv))              # y = My v
        My[:, :m] = meas_x
        My += meas_d @ Sd
        Xc = np.zeros((k1, nv))                           # xc = Xc v
        Xc[:, nz + n:nz + n + k1] = np.eye(k1)
        G[s, :n] = chan @ (cc @ Xc + d @ My)              # u_fb = -G[:n] v
        G[s, n:n + k1] = a @ Xc + b @ My                  # xc_next = G[n:] v
    ref_idx = np.where(lag, m + np.cumsum(lag) - 1, nz + np.arange(n))
    # v_{k+1} = A1 v_k + B1 w_k ; demand d_k = H (u_k - G_fb v_k) (or the allocator's)
    A1 = np.zeros((S, nv, nv))
    A1[:, :nz, :nz] = plant.Phi
    A1[:, nz + n:, :] = G[:, n:]
    B1 = np.zeros((nv, n))
    B1[:nz] = plant.Gam
    B1[nz:nz + n] = np.eye(n)
    Gf = G[:, :n]                                         # u_fb = -Gf v
    Hp = np.matmul(pilot, Hs.transpose(0, 2, 1))          # H u_pilot, all steps
    Gd = np.matmul(Hs, Gf)                                # H Gf
    V = _buffer(work, "V", (S, N, nv))
    v = np.zeros((S, nv))
    v[:, :nz] = Z[:, 0]
    mx, mn = np.maximum, np.minimum
    one = S == 1
    if one and not use_alloc and step_room is None:
        # the common case: one row R[k] = [v_k, q_k = H Gf v_k, w_k] per step and one
        # matrix product R[k+1, :nv+n] = M R[k]; four ufunc calls, no allocation
        R = np.zeros((N, nv + 2 * n))
        R[0, :nv] = v[0]
        R[0, nv:nv + n] = Gd[0] @ v[0]
        M = np.zeros((nv + n, nv + 2 * n))
        M[:nv, :nv], M[:nv, nv + n:] = A1[0], B1
        M[nv:, :nv], M[nv:, nv + n:] = Gd[0] @ A1[0], Gd[0] @ B1
        Hpo, tmp = Hp[0], np.empty(n)
        sub, mm = np.subtract, np.matmul
        for k in range(N):
            row = R[k]
            sub(Hpo[k], row[nv:nv + n], out=tmp)
            mx(tmp, lo, out=tmp)
            mn(tmp, hi, out=row[nv + n:])
            if k + 1 < N:
                mm(M, row, out=R[k + 1, :nv + n])
        V[0], W[0] = R[:, :nv], R[:, nv + n:]
        N_loop = 0
    else:
        N_loop = N
    for k in range(N_loop):
        V[:, k] = v
        if use_alloc:
            u = pilot[:, k] - np.matmul(Gf, v[:, :, None])[:, :, 0]
            d = np.empty((S, n))
            for s, c in enumerate(cases):
                d[s] = _allocate(c, u[s], n) if c.allocator is not None else Hs[s] @ u[s]
            demand[:, k] = d
        elif one:
            d = Hp[0, k] - Gd[0] @ v[0]
        else:
            d = Hp[:, k] - np.matmul(Gd, v[:, :, None])[:, :, 0]
        w = mn(mx(d, lo), hi)
        if step_room is not None:
            ref = v[..., ref_idx]
            w2 = mn(mx(w, ref - step_room), ref + step_room)
            rate_hit[:, k] = np.abs(w2 - w) > _RATE_TOL * (1.0 + np.abs(w))
            w = w2
        W[:, k] = w
        if one:
            v = (A1[0] @ v[0] + B1 @ np.ravel(w))[None]
        else:
            v = np.matmul(A1, v[:, :, None])[:, :, 0] + w @ B1.T
    Z[:] = V[:, :, :nz]
    fb[:] = -np.matmul(V, Gf.transpose(0, 2, 1))
    if not use_alloc:
        demand[:] = Hp - np.matmul(V, Gd.transpose(0, 2, 1))
    if chunk is not None:                      # the whole chunk's histories, for bookkeeping
        chunk["demand"], chunk["rate_hit"] = demand, rate_hit
    out = []
    for s in range(S):
        defl = W[s].copy() if work is None else W[s]   # W is not used again: in place
        defl[:, lag] = Z[s, :, m:]
        out.append({"x": Z[s, :, :m], "pilot": pilot[s], "fb": fb[s], "demand": demand[s],
                    "defl": defl, "rate_hit": rate_hit[s]})
    return out


def _propagate(Phi: np.ndarray, Gam: np.ndarray, Z: np.ndarray, W: np.ndarray) -> None:
    """Fill ``Z[:, 1:]`` from ``Z[:, 0]`` with ``z_{k+1} = Φ z_k + Γ w_k`` (inputs known).

    Done in blocks of ``L`` steps, each one matrix product: ``z_{b+i+1} = Φ^{i+1} z_b +
    Σ_{j≤i} Φ^{i−j} Γ w_{b+j}`` — the same recursion, evaluated with fewer Python steps.
    """
    S, N, nz = Z.shape
    n = W.shape[2]
    if N < 2:
        return
    L = int(max(1, min(64, 128 // max(nz, 1), N - 1)))    # small blocks: fast BLAS calls
    pows = np.empty((L + 1, nz, nz))
    pows[0] = np.eye(nz)
    for i in range(1, L + 1):
        pows[i] = Phi @ pows[i - 1]
    P = pows[1:].reshape(L * nz, nz)                            # rows: Φ^1 .. Φ^L
    PG = np.concatenate([pows[:L] @ Gam, np.zeros((1, nz, n))])  # Φ^k Γ, k < L, then 0
    ii, jj = np.meshgrid(np.arange(L), np.arange(L), indexing="ij")
    T = PG[np.where(ii >= jj, ii - jj, L)].transpose(0, 2, 1, 3).reshape(L * nz, L * n)
    PT, TT = np.ascontiguousarray(P.T), np.ascontiguousarray(T.T)
    z = Z[:, 0]
    for b in range(0, N - 1, L):
        ll = min(L, N - 1 - b)
        if ll < L:
            PT = np.ascontiguousarray(P[:ll * nz].T)
            TT = np.ascontiguousarray(T[:ll * nz, :ll * n].T)
        Xb = z @ PT + W[:, b:b + ll].reshape(S, ll * n) @ TT
        Z[:, b + 1:b + 1 + ll] = Xb.reshape(S, ll, nz)
        z = Z[:, b + ll]


class _Tally:
    """The limit bookkeeping of :class:`LimitUse` for S runs, fed block by block in time.

    :meth:`add` takes time-major blocks ``demand`` (T, S, n) (and the rate flags) in order;
    counts, extremes and the edges of the periods beyond a limit are carried from block
    to block, so the numbers are those of the whole histories at once (comparisons,
    counts, maxima: no rounding)."""

    def __init__(self, S: int, n: int, N: int, lo: np.ndarray, hi: np.ndarray) -> None:
        self.S, self.n, self.N, self.lo, self.hi = S, n, N, lo, hi
        self.n_on = np.zeros((S, n), np.int64)       # samples beyond a limit (either side)
        self.n_rate = np.zeros((S, n), np.int64)
        self.dmax = np.full((S, n), -np.inf)
        self.dmin = np.full((S, n), np.inf)
        self.prev = {"upper": np.zeros((S, n), bool), "lower": np.zeros((S, n), bool)}
        self.starts: dict[str, list[np.ndarray]] = {"upper": [], "lower": []}
        self.ends: dict[str, list[np.ndarray]] = {"upper": [], "lower": []}
        self.t0 = 0
        self.top, self.bottom, self.zero_hi, self.zero_lo = _bounds(lo, hi)

    def add(self, demand: np.ndarray, rate_hit: np.ndarray | None) -> None:
        T = demand.shape[0]
        t0, self.t0 = self.t0, self.t0 + T
        # sample k holds over [t_k, t_k + dt); the last sample (t_final) closes the run
        cnt = T if t0 + T < self.N else T - 1
        u8 = np.uint8
        if cnt > 0 and rate_hit is not None:
            self.n_rate += np.add.reduce(rate_hit[:cnt].view(u8), axis=0, dtype=np.int32)
        bmax, bmin = demand.max(axis=0), demand.min(axis=0)          # (S, n)
        np.maximum(self.dmax, bmax, out=self.dmax)
        np.minimum(self.dmin, bmin, out=self.dmin)
        # the masks of _outside are needed only for the columns (run, surface) whose block
        # extremes lie beyond a limit (a NaN extreme too: ~(x <= top)) or that were beyond
        # at the end of the last block (a period may end here); every other column is
        # inside throughout: nothing to count, no edge.  The same comparisons, on fewer
        # columns (a few per cent of them in a typical batch)
        zero_hi, zero_lo = self.zero_hi, self.zero_lo
        up, down = self.prev["upper"], self.prev["lower"]
        live = ~(bmax <= self.top) | ~(bmin >= self.bottom) | up | down
        if zero_lo.any() or zero_hi.any():
            live |= zero_lo | zero_hi
        s_idx, j_idx = np.nonzero(live)
        if not s_idx.size:
            return
        over, under = _outside(demand[:, s_idx, j_idx], self.lo[j_idx], self.hi[j_idx])
        if cnt > 0:
            on = over[:cnt] | under[:cnt] if under[:cnt].any() else over[:cnt]
            self.n_on[s_idx, j_idx] += np.add.reduce(on.view(u8), axis=0, dtype=np.int32)
        for side, mask in (("upper", over), ("lower", under)):
            prev_all = self.prev[side]
            prev = prev_all[s_idx, j_idx]
            if not (prev.any() or mask.any()):
                continue
            # the samples where the mask changes (a period starts where the mask is then
            # True, ends where False); the changes are sparse: look for them in 8-byte words
            size = mask.size
            buf = np.zeros(-(-size // 8) * 8, np.uint8)
            ch = buf[:size].view(bool).reshape(mask.shape)
            np.not_equal(mask[0], prev, out=ch[0])
            np.not_equal(mask[1:], mask[:-1], out=ch[1:])
            words = np.flatnonzero(buf.view(np.uint64))
            if words.size:
                at = (words[:, None] * 8 + np.arange(8)).ravel()
                at = at[buf[at] != 0]
                k, c = np.unravel_index(at, mask.shape)
                s, j = s_idx[c], j_idx[c]
                begins = mask.reshape(-1)[at]
                for store, sel in ((self.starts, begins), (self.ends, ~begins)):
                    if sel.any():
                        store[side].append(np.stack([s[sel], j[sel], k[sel] + t0]))
            prev_all[s_idx, j_idx] = mask[-1]             # the other columns stay False

    def uses(self, time: np.ndarray, surfaces: Sequence[str], dt: float
             ) -> list[tuple[LimitUse, ...]]:
        lo, hi, S = self.lo, self.hi, self.S
        dmax, dmin = self.dmax, self.dmin
        lims = (lo, hi)
        # needed / available travel on the side demanded (inf past a limit of 0, 0 if unlimited)
        rh = limit_use(dmax, np.zeros_like(dmax), lims)[0]
        rl = limit_use(np.zeros_like(dmin), dmin, lims)[0]
        peak_ratio = np.maximum(rh, rl)
        peak_demand = np.where(rh >= rl, dmax, dmin)
        on_time = self.n_on * dt
        rate_time = self.n_rate * dt
        periods: dict[tuple[int, int], list[tuple[float, float, str]]] = {}
        t_end = float(time[-1])
        for side in ("upper", "lower"):
            s_open, j_open = np.nonzero(self.prev[side])     # still beyond at t_final
            ends = self.ends[side] + [np.stack([s_open, j_open, np.full(s_open.size, self.N)])]
            if not self.starts[side]:
                continue
            a = np.concatenate(self.starts[side], axis=1)
            b = np.concatenate(ends, axis=1)
            a = a[:, np.lexsort(a[::-1])]                    # by run, surface, time
            b = b[:, np.lexsort(b[::-1])]                    # periods alternate: pair them
            for s, j, ka, kb in zip(a[0].tolist(), a[1].tolist(), a[2].tolist(),
                                    b[2].tolist(), strict=True):
                periods.setdefault((s, j), []).append(
                    (float(time[ka]), float(min(time[kb - 1] + dt, t_end)), side))
        # Python floats of every number at once (tolist: the values float() gives); the
        # times are counts × dt >= 0, so a zero is +0.0 = round(0.0, 12) (most are zero)
        lo_, hi_ = lo.tolist(), hi.tolist()
        on_, rate_, ratio_, peak_, max_, min_ = (
            a.tolist() for a in (on_time, rate_time, peak_ratio, peak_demand, dmax, dmin))
        out = []
        for s in range(S):
            row = []
            for j, name in enumerate(surfaces):
                row.append(LimitUse(
                    surface=name, lower_deg=lo_[j], upper_deg=hi_[j],
                    time_on_limit_s=round(on_[s][j], 12) if on_[s][j] else 0.0,
                    intervals=tuple(sorted(periods.get((s, j), ()))),
                    time_rate_limited_s=round(rate_[s][j], 12) if rate_[s][j] else 0.0,
                    peak_ratio=ratio_[s][j], peak_demand_deg=peak_[s][j],
                    max_demand_deg=max_[s][j], min_demand_deg=min_[s][j]))
            out.append(tuple(row))
        return out


def _frozen(cls: type[_R], fields: dict[str, Any]) -> _R:
    """``cls(**fields)`` for a frozen dataclass without ``__post_init__``, given every field
    in declaration order: the same instance (the same ``__dict__``, hence equality, hash,
    repr, pickling), without the ``object.__setattr__`` per field of the frozen
    ``__init__`` (for SimulationResult's 16 fields about 3 µs less).  Its ``__dict__`` is a
    real dict, about 170 bytes more than CPython's inline attribute values: used for the
    one result per run, not for the eight LimitUse records."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


#: At most this many scenarios advance together in :func:`_run_open`.
_BATCH_ROWS = 256
#: From this many scenarios on, :func:`_run_open` advances the whole batch one step at a
#: time (one small matrix product per step); below, each scenario in blocks of steps
#: (:func:`_propagate`), which costs more arithmetic but fewer Python steps.
_STEPWISE_FROM = 16


def _open_bytes_per_step(n: int, nz: int) -> int:
    """Working bytes of one scenario-step in :func:`_run_open`: the pilot, the demand, the
    actuator input, its unclipped copy (rate limits), the state (8 bytes each) and up to
    four temporaries of ``n`` floats; the masks, their edges and temporaries (1 byte each)."""
    return 8 * (8 * n + nz) + 8 * n


_GEMM: list[Any] = []


def _gemm_in_place() -> Any:
    """scipy's BLAS ``dgemm`` when it updates a Fortran-ordered ``c`` in place
    (``overwrite_c=1``; checked once on a small case against numpy), else None."""
    if not _GEMM:
        from scipy.linalg.blas import dgemm

        rng = np.random.default_rng(0)
        a, b, c = rng.standard_normal((3, 3)), rng.standard_normal((5, 3)), np.ones((5, 3))
        want = c + b @ a.T
        out = dgemm(1.0, np.asfortranarray(a), b.T, 1.0, c.T, overwrite_c=1)
        ok = np.shares_memory(out, c) and np.allclose(c, want, rtol=1e-13, atol=1e-13)
        _GEMM.append(dgemm if ok else None)
    return _GEMM[0]


def _transpose_rows(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst[:] = src.transpose(1, 0, 2)`` for float arrays whose last axis is contiguous,
    each row of the last axis moved as one item of its bytes (a void scalar): numpy's
    copy loop then runs over the rows, not over the few numbers in each — the same
    bytes, about 1.6× faster for rows of 8 floats (256 runs × 51 steps, measured)."""
    c = src.shape[-1]
    if c > 1 and dst.strides[-1] == src.strides[-1] == dst.itemsize == src.itemsize:
        row = np.dtype((np.void, c * dst.itemsize))
        dst.view(row)[..., 0] = src.view(row)[..., 0].T
    else:
        dst[:] = src.transpose(1, 0, 2)


def _command_key(cmd: Command) -> tuple[Any, ...]:
    """Equal keys: equal samples (tables by identity: their arrays are not hashed)."""
    return tuple((s.channel, s.kind, s.amplitude_deg, s.start_s, s.duration_s,
                  s.frequency_hz) if s.kind != "table" else ("table", id(s))
                 for s in cmd.signals)


def _run_open(model: Aircraft, plant: _Plant, cases: list[_Case], time: np.ndarray,
              dt: float, kept: slice) -> list[SimulationResult]:
    """Simulate open-loop scenarios (no controller, no allocator) sharing one
    discretisation: the batch advances together in time-major blocks of bounded memory.

    A block of ``T`` steps holds at most an eighth of :data:`SIM_CHUNK_BYTES` (a small
    block stays in cache).  Per block:
    the pilot commands (each distinct command evaluated once),
    the demands ``H u`` (one product per distinct ``H``), the clipping and rate
    limiting, the state ``z_{k+1} = Φ z_k + Γ w_k`` for every scenario at once, the
    limit bookkeeping (:class:`_Tally`) and the copy of the samples kept."""
    S, N = len(cases), time.size
    n, m = model.n_surfaces, plant.m
    lo, hi = (np.asarray(v, float) for v in model.limits_deg)
    lag, nl = plant.lag, int(plant.lag.sum())
    li = np.flatnonzero(lag)
    step_room = _step_room(model, lag, dt)
    nz = m + nl
    kidx = np.arange(N)[kept]
    nk = kidx.size
    every = None if kept == slice(None) else kidx
    # the kept histories, one array per scenario (no shared base keeps them all alive).
    # With ideal actuators and no rate limit the deflection is the demand clipped to the
    # position limits, sample by sample: it is not kept during the run but computed at
    # the end from the kept demand (the same two operations on the same numbers), and a
    # run whose clip never acted shares its demand's array (clip(d) = d when lo <= d <= hi)
    from_demand = step_room is None and nl == 0
    Kx = [np.empty((nk, m)) for _ in range(S)]
    Kw = None if from_demand else [np.empty((nk, n)) for _ in range(S)]
    T = int(max(1, min(N, (SIM_CHUNK_BYTES // 8) // (S * _open_bytes_per_step(n, nz)))))
    # scenarios with the same H side by side (then by command): one product per run of
    # equal H per block; each distinct command is sampled once (all at once, per block)
    eye = np.eye(n)
    keys_c: dict[tuple[Any, ...], int] = {}
    keys_h: dict[bytes, int] = {}
    cid = np.array([keys_c.setdefault(_command_key(c.command), len(keys_c))  # type: ignore[arg-type]  # _resolve_case sets it
                    for c in cases])
    hid = np.array([keys_h.setdefault((eye if c.H is None else c.H).tobytes(), len(keys_h))
                    for c in cases])
    perm = np.lexsort((cid, hid))
    cases, cid, hid = [cases[i] for i in perm], cid[perm], hid[perm]
    first = {int(u): s for s, u in reversed(list(enumerate(cid.tolist())))}
    distinct = _CommandBatch([cases[first[u]].command for u in range(len(keys_c))],
                             model.surfaces)
    U = len(keys_c)
    cuts = [0, *(np.flatnonzero(np.diff(hid) != 0) + 1).tolist(), S]
    hruns: list[tuple[np.ndarray | None, int, int, Any]] = []  # (Hᵀ or None, a, b, ids)
    for r0, r1 in itertools.pairwise(cuts):
        Hc = cases[r0].H
        HT = None if Hc is None or np.array_equal(Hc, eye) else np.ascontiguousarray(Hc.T)
        ids = cid[r0:r1]
        hruns.append((HT, r0, r1, slice(int(ids[0]), int(ids[0]) + len(ids))
                      if np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))) else ids))
    # the pilots of up to 8 blocks at a time, in no more room than one block's demands
    # (U distinct commands of S runs): the command's array operations cost less per sample
    # on longer spans (elementwise: the same values)
    TP = T * int(max(1, min(8, S // U)))
    Pb = np.empty((min(TP, N), U, n))
    p0, p1 = 0, 0                                 # the span of time steps Pb holds
    # the kept states (and deflections, when not derived) gather in a scenario-major
    # stage (a quarter of the budget, at least the samples one block keeps — one for
    # keep="summary"): each block goes in with one
    # transposing copy per history (read from the cache-sized block, written in order),
    # and a full stage goes to the per-scenario arrays as one contiguous copy per
    # scenario and history.  The pilot and the demand are not staged: they do not depend
    # on the state, and are sampled at the kept times at the end (see below).
    per_block = int(np.diff(np.searchsorted(kidx, [*range(0, N, T), N])).max())
    cap = int(max(per_block, min(nk, (SIM_CHUNK_BYTES // 4) //
                                 (8 * S * (m + (Kw is not None) * n)))))
    Sx = np.empty((S, cap, m))
    Sw = None if Kw is None else np.empty((S, cap, n))
    staged, done = 0, 0                           # rows in the stage; kept rows written

    def flush() -> None:
        nonlocal staged, done
        g = slice(done, done + staged)
        for s in range(S):
            Kx[s][g] = Sx[s, :staged]
            if Kw is not None:
                Kw[s][g] = Sw[s, :staged]  # type: ignore[index]  # Sw is set with Kw
        done += staged
        staged = 0
    z = np.zeros((S, nz))
    z[:, :m] = np.stack([c.x0 for c in cases])
    PhiT, GamT = np.ascontiguousarray(plant.Phi.T), np.ascontiguousarray(plant.Gam.T)
    # the step z_{k+1} = z_k Φᵀ + (Γ w_k) as one BLAS call with β = 1 on the transposed
    # (Fortran-ordered) views, in place: one call per step instead of a product and an add
    # (2.4 against 3.9 µs for 240 runs of 8 states); None: numpy's product and add
    gemm = _gemm_in_place()
    PhiF = np.asfortranarray(plant.Phi)
    stepwise = S >= _STEPWISE_FROM
    Db, Wb = np.empty((T, S, n)), np.empty((T, S, n))
    Zb = np.empty((T, S, nz))
    lo_t, hi_t = np.tile(lo, S), np.tile(hi, S)
    if step_room is not None:
        posb = np.empty((T, S, n))
        hitb = np.empty((T, S, n), bool)
        a = np.zeros(n)
        a[lag] = plant.decay
        b = 1.0 - a
        # operands of one shape (no broadcasting in the per-step loop); one run: vectors
        rows_ = () if S == 1 else (S, 1)
        a, b, room = (np.tile(v, rows_) for v in (a, b, step_room))
        ref = np.zeros_like(a)       # last held input (ideal) or the lag state (exact)
        t1, t2 = np.empty_like(ref), np.empty_like(ref)
    tally = _Tally(S, n, N, lo, hi)
    tmp = np.empty((S, nz))
    mm, add, sub, mul, mx, mn = (np.matmul, np.add, np.subtract, np.multiply, np.maximum,
                                 np.minimum)
    surfaces = model.surfaces
    for t0 in range(0, N, T):
        Tb = min(T, N - t0)
        D, W, Z = Db[:Tb], Wb[:Tb], Zb[:Tb]
        i0, i1 = np.searchsorted(kidx, (t0, t0 + Tb))
        rows: Any = slice(None) if every is None else kidx[i0:i1] - t0
        if t0 >= p1:
            p0, p1 = t0, min(N, t0 + TP)
            distinct.evaluate(time[p0:p1], out=Pb[:p1 - p0])
        Pu = Pb[t0 - p0:t0 - p0 + Tb]
        for HT, r0, r1, ids in hruns:
            src_ = Pu[:, ids]
            if HT is None:
                D[:, r0:r1] = src_
            else:
                k = r1 - r0
                D[:, r0:r1] = (src_.reshape(Tb * k, n) @ HT).reshape(Tb, k, n) \
                    if src_.flags.c_contiguous else \
                    (np.ascontiguousarray(src_).reshape(Tb * k, n) @ HT).reshape(Tb, k, n)
        W2, D2 = W.reshape(Tb, S * n), D.reshape(Tb, S * n)
        mx(D2, lo_t, out=W2)                    # = np.clip(demand, lo, hi), faster
        mn(W2, hi_t, out=W2)
        hit = None
        if step_room is not None:
            # the actuators do not depend on x: their own recursion first
            pos = posb[:Tb]
            pos[:] = W
            Wv, Pv = (W[:, 0], pos[:, 0]) if S == 1 else (W, pos)
            for k in range(Tb):                 # in place: no allocation per step
                wk = Wv[k]
                sub(ref, room, out=t1)
                add(ref, room, out=t2)
                mx(Pv[k], t1, out=wk)
                mn(wk, t2, out=wk)
                mul(a, ref, out=ref)
                mul(b, wk, out=t1)
                add(ref, t1, out=ref)
            hit = hitb[:Tb]
            np.greater(np.abs(W - pos), _RATE_TOL * (1.0 + np.abs(W)), out=hit)
        Z[0] = z
        if stepwise:                            # the whole batch, one product per step
            if Tb > 1:
                mm(W[:Tb - 1].reshape(-1, n), GamT, out=Z[1:].reshape(-1, nz))
            if gemm is not None:                # z_{k+1}ᵀ += Φ z_kᵀ, in place
                for k in range(Tb - 1):
                    gemm(1.0, PhiF, Z[k].T, 1.0, Z[k + 1].T, overwrite_c=1)
            else:
                for k in range(Tb - 1):
                    mm(Z[k], PhiT, out=tmp)
                    add(Z[k + 1], tmp, out=Z[k + 1])
        else:
            _propagate(plant.Phi, plant.Gam, Z.transpose(1, 0, 2), W.transpose(1, 0, 2))
        if t0 + Tb < N:
            z = Z[Tb - 1] @ PhiT
            z += W[Tb - 1] @ GamT
        tally.add(D, hit)
        kr = int(i1 - i0)
        if kr:
            if staged + kr > cap:
                flush()
            f = slice(staged, staged + kr)
            _transpose_rows(Sx[:, f], Z[rows, :, :m])
            if Sw is not None:
                _transpose_rows(Sw[:, f], W[rows])
                if nl:                          # lagged surfaces: the actuator state
                    Sw[:, f, li] = Z[rows, :, m:].transpose(1, 0, 2)
            staged += kr
    flush()
    # the block buffers and the stage (and every view of them) go before the results are
    # finished: the peak is then the results and the bookkeeping, not the working set too
    del Db, Wb, Zb, Pb, D, W, Z, W2, D2, Pu, src_, hit
    if step_room is not None:
        del posb, hitb, pos, Wv, Pv, wk
    Sx, Sw = np.empty((S, 0, m)), None
    uses = tally.uses(time, surfaces, dt)
    fb = np.zeros((nk, n))
    tk = time[kept].copy()                         # one read-only grid for the batch
    tk.setflags(write=False)
    # the kept pilot history of each distinct command, evaluated at the kept times (the
    # same formulas as the blocks' _CommandBatch, elementwise) and shared (read-only) by
    # its scenarios; the kept demand H u of each distinct (H, command), one product over
    # the kept rows (row by row the blocks' product: bit-identical to main's staged copies
    # on 1900 benchmark runs), and for H = I the pilot history itself.  The runs are
    # finished command by command (then by H), each pilot evaluated just before its runs
    # read it: it is read from cache, not from memory (a batch's pilots exceed the cache)
    Kd: dict[tuple[int, int], np.ndarray] = {}
    hts: list[np.ndarray | None] = []                # Hᵀ per scenario (None: H = I)
    for HT, r0, r1, _ in hruns:
        hts += [HT] * (r1 - r0)
    # runs whose demand never left the limits (the clip never acted), all at once
    inside: list[bool] = np.asarray((tally.dmax <= hi).all(axis=1) &
                                    (tally.dmin >= lo).all(axis=1)).tolist()
    y_is_x = _outputs_are_states(model)
    out: list[SimulationResult] = [None] * S  # type: ignore[list-item]  # every slot is filled below
    cids, hids = cid.tolist(), hid.tolist()
    pil: np.ndarray = np.empty((0, n))
    pil_u = -1
    for s in np.lexsort((hid, cid)).tolist():        # by command, then by H
        c, u, h, HT = cases[s], cids[s], hids[s], hts[s]
        if u != pil_u:                               # each distinct command once
            pil, pil_u = cases[first[u]].command.evaluate(tk, surfaces), u
        dem: np.ndarray | None = pil if HT is None else Kd.get((h, u))
        if dem is None:
            dem = Kd[h, u] = pil @ HT
        if Kw is not None:
            kw = Kw[s]
        elif inside[s]:
            kw = dem                                  # the clip never acted: d itself
        else:                                         # the block's clip, on the kept d
            kw = np.maximum(dem, lo)
            np.minimum(kw, hi, out=kw)
        out[perm[s]] = _finish(model, c, {"x": Kx[s], "pilot": pil, "fb": fb, "demand": dem,
                                          "defl": kw},
                               tk, dt, slice(None), uses[s], own_time=False, y_is_x=y_is_x)
    return out


def _allocate(case: _Case, u: np.ndarray, n: int) -> np.ndarray:
    try:
        out = case.allocator(u.copy())  # type: ignore[misc]  # called only when set
    except SimulationError:
        raise
    except Exception as exc:  # noqa: BLE001 - the user's code: wrap it, keep its traceback
        raise SimulationError(f"scenario {case.label!r}: your allocator raised "
                              f"{type(exc).__name__}: {exc} when called with the command "
                              f"u = {np.round(u, 6).tolist()} (deg); fix the allocator (the "
                              "original traceback is chained below)") from exc
    try:
        d = real_array(out, "the allocator's result", error=SimulationError)
    except SimulationError as exc:
        raise SimulationError(f"scenario {case.label!r}: {exc} (the allocator was called "
                              f"with u = {np.round(u, 6).tolist()})") from None
    if d.shape != (n,) or not np.all(np.isfinite(d)):
        raise SimulationError(f"scenario {case.label!r}: the allocator returned {d!r}; expected "
                              f"{n} finite surface demands (deg)")
    return d


def _bounds(lo: np.ndarray, hi: np.ndarray, rtol: float = 1e-9
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(top, bottom, zero_hi, zero_lo)`` of :func:`_outside`: a demand is beyond the upper
    limit unless ``d <= top``, below the lower one unless ``d >= bottom``; ``zero_hi``
    (``zero_lo``) marks an upper (lower) limit that does not hold 0, so that every
    demand is beyond the other side (the tolerances of
    :func:`aeroftc.reconfiguration.limit_use`)."""
    fin_hi, fin_lo = np.isfinite(hi), np.isfinite(lo)
    tol_hi = rtol * np.where(fin_hi & (hi != 0), np.abs(hi), 1.0) + 1e-9
    tol_lo = rtol * np.where(fin_lo & (lo != 0), np.abs(lo), 1.0) + 1e-9
    zero_hi, zero_lo = ~(0.0 <= hi + tol_hi), ~(0.0 >= lo - tol_lo)   # limits not holding 0
    return hi + tol_hi, lo - tol_lo, zero_hi, zero_lo


def _outside(demand: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             rtol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """``(~inside(demand, 0), ~inside(0, demand))`` of :func:`aeroftc.reconfiguration.limit_use`
    (the same tolerances), without its ratio arithmetic over the whole time history."""
    top, bottom, zero_hi, zero_lo = _bounds(lo, hi, rtol)
    if demand.ndim >= 2 and demand.flags.c_contiguous:
        # (…, N, n) compared as (…, N·n) rows against the bounds tiled N times: the same
        # comparisons, with numpy's inner loop N·n long instead of n
        N, n = demand.shape[-2:]
        flat = demand.reshape(demand.shape[:-2] + (N * n,))
        over = ~(flat <= np.tile(top, N)).reshape(demand.shape)
        under = ~(flat >= np.tile(bottom, N)).reshape(demand.shape)
    else:
        over, under = ~(demand <= top), ~(demand >= bottom)
    if zero_lo.any():
        over |= zero_lo
    if zero_hi.any():
        under |= zero_hi
    return over, under


def _limit_use(time: np.ndarray, demand: np.ndarray, rate_hit: np.ndarray, lo: np.ndarray,
               hi: np.ndarray, surfaces: Sequence[str], dt: float) -> tuple[LimitUse, ...]:
    """The limit use of one run: ``demand``, ``rate_hit`` of shape (N, n)."""
    return _limit_use_many(time, demand[None], rate_hit[None], lo, hi, surfaces, dt)[0]


def _limit_use_many(time: np.ndarray, demand: np.ndarray, rate_hit: np.ndarray,
                    lo: np.ndarray, hi: np.ndarray, surfaces: Sequence[str], dt: float
                    ) -> list[tuple[LimitUse, ...]]:
    """The limit use of a chunk of runs at once: ``demand``, ``rate_hit`` of shape (S, N, n)
    (the same numbers as one run at a time: comparisons, counts, maxima)."""
    S, N, n = demand.shape
    tally = _Tally(S, n, N, lo, hi)
    tally.add(demand.transpose(1, 0, 2), rate_hit.transpose(1, 0, 2))
    return tally.uses(time, surfaces, dt)


def _resolve_case(model: Aircraft, sc: Scenario, time: np.ndarray,
                  laws: dict[tuple[bytes, str], np.ndarray] | None = None) -> _Case:
    failure = parse_failures(sc.failed, model.surfaces)
    if sc.allocator is not None:
        if not callable(sc.allocator):
            raise SimulationError(f"allocator is {sc.allocator!r}; expected a callable mapping "
                                  "the command vector (n,) to surface demands (n,)")
        if sc.law is not None and not (isinstance(sc.law, str) and sc.law == "none"):
            raise SimulationError("pass either H (a reconfiguration law) or allocator, not both")
        H = None
    elif isinstance(sc.law, str) and laws is not None:       # one reconfigure per failure
        key = (failure.effectiveness.tobytes(), sc.law.strip().lower())
        if key not in laws:
            laws[key] = resolve_law(model, failure, sc.law)
        H = laws[key]
    else:
        H = resolve_law(model, failure, sc.law)
    if sc.controller is not None and not isinstance(sc.controller, Controller):
        raise SimulationError(f"controller is {sc.controller!r}; expected an aeroftc.Controller "
                              "(a gain or StateSpace with measure= and channels=)")
    if sc.controller is not None and (sc.controller.delay_s or
                                      sc.controller.actuator_time_constant_s):
        raise SimulationError(
            f"controller {sc.controller.name!r} has delay_s = {sc.controller.delay_s} s and "
            f"actuator_time_constant_s = {sc.controller.actuator_time_constant_s} s; the "
            "simulation samples the controller at every step and flies the model's own "
            "actuators, so both must be 0 here (give the model actuator time constants, or "
            "use aeroftc.reconfigured_loop for the continuous loop with delay)")
    cmd = parse_command(sc.command)
    cmd.evaluate(time[:2], model.surfaces)  # checks the channels
    label = sc.label or _default_label(failure, sc)
    return _Case(label=label, failure=failure, H=H, allocator=sc.allocator, pilot=None,
                 law=sc.controller, x0=_x0(model, sc.x0), command=cmd)


def _default_label(failure: Failure, sc: Scenario) -> str:
    if not failure.failed:
        return "healthy"
    how = "allocator" if sc.allocator is not None else _law_text(sc.law)
    return f"{failure.label()} failed, {how}"


def _outputs_are_states(model: Aircraft) -> bool:
    """``y = x``: ``C = I`` (square) and ``D = 0`` — the outputs then share the states' array."""
    C, D = model.C, model.D
    m = model.n_states
    return C.shape == (m, m) and np.array_equal(C, np.eye(m)) and not np.any(D)


def _finish(model: Aircraft, case: _Case, raw: dict[str, np.ndarray], time: np.ndarray,
            dt: float, kept: slice = slice(None),
            use: tuple[LimitUse, ...] | None = None, own_time: bool = True,
            y_is_x: bool | None = None) -> SimulationResult:
    """The result of one run from its kept histories ``raw``.  The result's ``time`` is a
    read-only copy of ``time``, or with ``own_time=False`` ``time`` itself (made read-only:
    one grid shared by the runs of a batch).  ``y_is_x``: :func:`_outputs_are_states` of
    ``model`` (computed here when None; a batch computes it once)."""
    if use is None:                                 # at the full rate
        lo, hi = (np.asarray(v, float) for v in model.limits_deg)
        use = _limit_use(time, raw["demand"], raw["rate_hit"], lo, hi,
                         model.surfaces, dt)
    if kept != slice(None):         # copies: a view would keep the full-rate chunk alive
        raw = {k: v[kept].copy() for k, v in raw.items()}
        time = time[kept]
    x, defl = raw["x"], raw["defl"]
    if y_is_x is None:
        y_is_x = _outputs_are_states(model)
    if y_is_x:
        y = x                                          # y = x: share the array
    else:
        y = x @ model.C.T + (defl * case.failure.effectiveness) @ model.D.T
    arrays = [np.ascontiguousarray(v) for v in
              (x, y, raw["pilot"], raw["fb"], raw["demand"], defl)]
    for a in arrays:
        a.setflags(write=False)
    t = time.copy() if own_time else time
    t.setflags(write=False)
    xs, ys, pilot, fb, demand, deflection = arrays
    # SimulationResult(...) without the setattr per field of its frozen __init__
    return _frozen(SimulationResult, {
        "label": case.label, "model": model.name, "time": t, "states": xs, "outputs": ys,
        "pilot_deg": pilot, "feedback_deg": fb, "demand_deg": demand,
        "deflection_deg": deflection, "state_names": tuple(model.states),
        "output_names": tuple(model.outputs), "surfaces": tuple(model.surfaces),
        "failure": case.failure, "H": case.H, "limit_use": use, "dt": dt})


#: Working memory of one chunk of scenarios in :func:`simulate_many`.
SIM_CHUNK_BYTES = 64 * 2**20
_DEFAULT_MAX_MEMORY = 4 * 2**30


def _sim_bytes_per_scenario(model: Aircraft, steps: int, nc: int | None) -> int:
    """Working bytes of one scenario inside :func:`_run_group`: its (steps, ·) arrays —
    pilot, Z, W, demand, fb, defl, rate_hit, Γ w — and in closed loop (controller order
    ``nc``; None: open loop) the loop states V and H·pilot."""
    m, n = model.n_states, model.n_surfaces
    tau = model.time_constants_s
    nz = m + (0 if tau is None else int(np.count_nonzero(np.asarray(tau) > 0)))
    floats = 3 * nz + 8 * n                    # + the temporaries of the limit bookkeeping
    if nc is not None:
        floats += 2 * (nz + n + nc) + 4 * n    # V (and the one-run rows R), H·pilot, temps
    return steps * (8 * floats + 3 * n)


def _sim_chunk_rows(model: Aircraft, steps: int, nc: int | None) -> int:
    return max(1, SIM_CHUNK_BYTES // _sim_bytes_per_scenario(model, steps, nc))


def simulation_memory(n_scenarios: int, kept_samples: int, model: Aircraft, *,
                      steps: int = 0, controller_order: int | None = None) -> int:
    """Bytes :func:`simulate_many` allocates: per scenario, the kept samples of time,
    states (with the actuator states), outputs, pilot, feedback, demand and deflection
    (8 bytes each) and the rate flags, plus one
    chunk's working memory — :data:`SIM_CHUNK_BYTES`, or one scenario of ``steps``
    samples (closed loop with a controller of order ``controller_order``) if larger —
    with a quarter more for the temporaries of numpy expressions."""
    m, n = model.n_states, model.n_surfaces
    p = len(model.outputs) if model.outputs is not None else m
    # the kept states are a view of the augmented (m + lagged surfaces) state, which they
    # keep alive, and of the rate flags (1 byte): count every surface as lagged
    per = 8 * kept_samples * (1 + (m + n) + p + 4 * n) + kept_samples * n + 4096
    work = max(SIM_CHUNK_BYTES, _sim_bytes_per_scenario(model, steps, controller_order))
    return n_scenarios * per + work * 5 // 4


def _kept_samples(keep: object, every: object, steps: int) -> slice:
    if not isinstance(keep, str) or keep not in ("all", "summary"):
        raise (SimulationError if isinstance(keep, str) else type_error(SimulationError))(
            f"keep is {describe(keep)}; expected 'all' (every `every`-th sample) or "
            "'summary' (the final sample and the limit use)")
    if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
        raise SimulationError(f"every is {describe(every)}; expected a positive integer (keep "
                              "every k-th sample)")
    if keep == "summary":
        return slice(steps - 1, steps)
    return slice(None) if every == 1 else slice(0, steps, int(every))


def _max_memory(max_memory: object) -> float:
    if max_memory is None:
        return float(_DEFAULT_MAX_MEMORY)
    v = real_number(max_memory, "max_memory", error=SimulationError, finite=False)
    if not v > 0:
        raise SimulationError(f"max_memory is {v}; expected a positive number of bytes")
    return v


def _check_model(model: object) -> Aircraft:
    if not isinstance(model, Aircraft):
        raise SimulationError(f"model is {type(model).__name__}; expected an aeroftc.Aircraft "
                              "(e.g. aeroftc.airliner() or aeroftc.load_model(path))")
    return model


def simulate_many(
    model: Aircraft,
    runs: Sequence[Scenario] | Scenario,
    *,
    t_final: float,
    dt: float | None = None,
    keep: str = "all",
    every: int = 1,
    max_memory: float | None = None,
) -> SimulationBatch:
    """Simulate several scenarios at once (batched over scenarios, one time loop).

    Scenarios that share a failure (hence ``B_f``) share one ZOH discretisation;
    the batch runs every group's scenarios together in vectorised steps.  Open-loop
    scenarios (no controller, no allocator) advance up to 256 at a time in blocks of time
    steps (each distinct command sampled once, one product per step for the whole batch);
    the results equal separate :func:`simulate` calls to rounding (1e-12 relative, tested).

    Parameters
    ----------
    model : Aircraft
    runs : sequence of Scenario
        E.g. from :func:`scenarios` (failures × laws × controllers × commands).
    t_final, dt : float
        As in :func:`simulate`.
    keep : {"all", "summary"}
        What each result keeps of its time histories: every ``every``-th sample
        (``"all"``), or only the final sample (``"summary"``).  The limit use
        (:class:`LimitUse`, ``within_limits``) is always computed from every step.
    every : int
        Keep samples ``0, every, 2·every, …`` (with ``keep="all"``).
    max_memory : float, optional
        Refuse (``SimulationError``, before simulating) a batch whose kept results would
        exceed this many bytes (:func:`simulation_memory`); default 4 GiB.  The
        scenarios run in chunks of bounded working memory (:data:`SIM_CHUNK_BYTES`),
        so memory grows only with what is kept.

    Returns
    -------
    SimulationBatch
        Results in the order of ``runs``; ``discretisations`` counts the distinct
        ZOH discretisations used.

    Examples
    --------
    >>> import aeroftc
    >>> ac = aeroftc.airliner()
    >>> runs = aeroftc.scenarios("stabilizer:step:-5@1", failures=[None, "stabilizer"],
    ...                          laws=["pinv", "selected"])
    >>> batch = aeroftc.simulate_many(ac, runs, t_final=10.0)
    >>> batch.labels
    ('healthy', 'stabilizer failed, pinv', 'stabilizer failed, selected')
    >>> [r.within_limits for r in batch], batch.discretisations
    ([True, False, True], 2)
    """
    model = _check_model(model)
    if isinstance(runs, Scenario):
        runs = [runs]
    if isinstance(runs, str | bytes | dict) or not isinstance(runs, Iterable):
        raise type_error(SimulationError)(f"simulate_many: runs is {describe(runs)} "
                                          f"({type(runs).__name__}); expected a Scenario or a "
                                          "list of them (aeroftc.scenarios(...))")
    runs = list(runs)
    if not runs:
        raise SimulationError("simulate_many got no scenarios; expected at least one Scenario")
    for r in runs:
        if not isinstance(r, Scenario):
            raise SimulationError(f"simulate_many: {r!r} is not a Scenario; build them with "
                                  "aeroftc.Scenario(...) or aeroftc.scenarios(...)")
    time, h = _time_grid(t_final, dt)
    kept = _kept_samples(keep, every, time.size)
    n_kept = len(range(time.size)[kept])
    orders = [sc.controller.n_states for sc in runs if isinstance(sc.controller, Controller)]
    need = simulation_memory(len(runs), n_kept, model, steps=time.size,
                             controller_order=max(orders) if orders else None)
    limit = _max_memory(max_memory)
    if need > limit:
        raise SimulationError(
            f"simulate_many: {len(runs):,} scenarios x {n_kept:,} kept samples need about "
            f"{need / 2**30:.2f} GiB for the results, more than max_memory="
            f"{limit / 2**30:.2f} GiB; keep fewer samples (keep='summary', or every=k), "
            "run fewer scenarios at once, or raise max_memory")
    law_cache: dict[tuple[bytes, str], np.ndarray] = {}
    cases = [_resolve_case(model, sc, time, law_cache) for sc in runs]
    groups: dict[bytes, list[int]] = {}
    for i, c in enumerate(cases):
        groups.setdefault(c.failure.effectiveness.tobytes(), []).append(i)
    results: list[SimulationResult | None] = [None] * len(cases)
    lo, hi = (np.asarray(v, float) for v in model.limits_deg)
    # buffers reused from chunk to chunk when the results copy what they keep
    work: dict[str, np.ndarray] | None = None if kept == slice(None) else {}
    for idx in groups.values():
        plant = _plant(model, cases[idx[0]].failure.effectiveness, h)
        # scenarios without feedback or allocator take the fast, precomputed-input path
        fast = [i for i in idx if cases[i].law is None and cases[i].allocator is None]
        fast_set = set(fast)
        slow = [i for i in idx if i not in fast_set]
        for a in range(0, len(fast), _BATCH_ROWS):  # time-major blocks, bounded memory
            chunk = fast[a:a + _BATCH_ROWS]
            for i, res in zip(chunk, _run_open(model, plant, [cases[i] for i in chunk],
                                               time, h, kept), strict=True):
                results[i] = res
        nc = max((c.law.n_states for c in (cases[i] for i in slow) if c.law is not None),
                 default=0)
        rows = _sim_chunk_rows(model, time.size, nc)
        for a in range(0, len(slow), rows):     # bounded working memory per chunk
            chunk = slow[a:a + rows]
            for i in chunk:                     # the commands, one chunk at a time
                cases[i].pilot = cases[i].command.evaluate(  # type: ignore[union-attr]  # _resolve_case sets it
                    time, model.surfaces)
            whole: dict[str, np.ndarray] = {}
            raws = _run_group(model, plant, [cases[i] for i in chunk], h, time.size,
                              work, whole)
            uses = _limit_use_many(time, whole["demand"], whole["rate_hit"], lo, hi,
                                   model.surfaces, h)
            for i, raw, use in zip(chunk, raws, uses, strict=True):
                results[i] = _finish(model, cases[i], raw, time, h, kept, use)
                cases[i].pilot = None
            del raws
    return SimulationBatch(results=tuple(results),  # type: ignore[arg-type]  # all filled
                           discretisations=len(groups))


def simulate(
    model: Aircraft,
    command: Command | str | Signal | Iterable[str] | None,
    *,
    failed: object = None,
    H: object = None,
    t_final: float,
    dt: float | None = None,
    controller: Controller | None = None,
    x0: object = None,
    allocator: Allocator | None = None,
    label: str = "",
    engine: str = "linear",
) -> SimulationResult:
    """Simulate the aircraft under a pilot command with actuator limits (paper 1, Fig. 2).

    Parameters
    ----------
    model : Aircraft
        The linear model with its position limits (always applied) and, when
        present, rate limits and first-order actuator time constants.
    command : Command, SPEC str, list of SPEC str, or None
        Pilot commands per channel in degrees (``"stabilizer:step:-5@1"``;
        syntax in :data:`aeroftc.commands.SPEC_HELP` and ``aeroftc simulate --help``).
    failed : failure specification, optional
        See :func:`aeroftc.parse_failures`: a failed surface (``f = 0``) has no
        effectiveness, a partly failed one has its column of ``B`` scaled by ``f``.
    H : (n, n) array, ReconfigurationStep, or "none"/"pinv"/"selected"/"xi=N", optional
        Reconfiguration matrix, ``u_p = H u`` (eq. 3).  Default ``I``: with
        ``failed`` that is the failed aircraft without reconfiguration.
    t_final : float
        End time (s); a whole number of steps.
    dt : float, optional
        Step (s), default :data:`DEFAULT_DT` = 0.01 (100 Hz).
    controller : Controller, optional
        Feedback law acting through ``H`` and the limits.
    x0 : array_like (m,) or {state: value}, optional
        Initial state (actuators start at 0, the trim).
    allocator : callable, optional
        ``allocator(u) -> demands``: maps the channel command vector ``u`` (n,)
        at each step to the surface deflection demands (n,), used instead of ``H``
        (e.g. an online constrained allocation).  Called once per step.
    label : str, optional
        Scenario label (default built from the failure and law).
    engine : {"linear", "jsbsim"}, optional
        ``"jsbsim"`` flies the nonlinear JSBSim model a :func:`aeroftc.from_jsbsim` model
        came from (:func:`aeroftc.nonlinear.simulate_nonlinear`), same inputs and result.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        Unknown channels or states, a malformed command, a non-positive
        ``t_final``/``dt``, ``t_final`` not a multiple of ``dt``, both ``H`` and
        ``allocator``, a controller of the wrong shape.

    Examples
    --------
    The failed stabilizer with paper 1's pseudo-inverse law: the ailerons are
    asked for about twice their travel.

    >>> import aeroftc
    >>> ac = aeroftc.airliner()
    >>> res = aeroftc.simulate(ac, "stabilizer:step:-5@1", failed="stabilizer", H="pinv",
    ...                        t_final=10.0)
    >>> round(res.use("aileron_left").peak_ratio, 3), res.use("aileron_left").time_on_limit_s
    (2.014, 9.0)
    """
    if not isinstance(engine, str):
        raise type_error(SimulationError)(f"engine is {describe(engine)} "
                                          f"({type(engine).__name__}); expected 'linear' or "
                                          f"{', '.join(map(repr, _ENGINES))}")
    if engine != "linear":  # another engine, loaded by name (see _ENGINES)
        return _engine(engine)(model, command, failed=failed, H=H, t_final=t_final,
                               dt=dt, controller=controller, x0=x0, allocator=allocator,
                               label=label, engine=engine)
    model = _check_model(model)
    if not isinstance(label, str):
        raise type_error(SimulationError)(f"label is {describe(label)}; expected a string")
    sc = Scenario(command=command, failed=failed, law=H, controller=controller,
                  allocator=allocator, x0=x0, label=label)
    return simulate_many(model, [sc], t_final=t_final, dt=dt)[0]
