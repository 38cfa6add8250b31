"""Sweeps of the flight envelope: flight conditions × failure sets × analyses, on Dask.

At every flight condition (altitude × Mach, or altitude × KCAS) a *model
provider* gives the linear aircraft (a JSBSim trim and linearisation, a
user-supplied callable, or one TOML file per condition); for every failure set
the sweep then runs the existing per-model analyses, unchanged:

* ``"family"`` — paper 1's family and selection (Kulchak, Kosyanchuk, Zybin
  2018, eqs. 17, 26–28) and the exact worst case of the selected law and of the
  pseudo-inverse over the command envelope, through :func:`aeroftc.coverage`;
* ``"constrained"`` — the least-error law inside the limits,
  :func:`aeroftc.reconfigure_within_limits`;
* ``"closed_loop"`` — with a controller, the reconfigured aircraft closed by it
  (:func:`aeroftc.reconfigured_loop`): stability and the multiloop input disk
  margin (:func:`aeroftc.disk_margins`), and the same for the healthy aircraft.

Optionally (``nonlinear=True``, JSBSim aircraft only) a short nonlinear flight
per condition and failure set: the standard manoeuvre :data:`NONLINEAR_COMMAND`
flown with :func:`aeroftc.simulate` (``engine="jsbsim"``) by the failed aircraft
with the sweep's law and by the healthy aircraft — the peak deviation from the
healthy flight, the time on the limits, whether the flight stayed finite.

A condition whose model cannot be built (an untrimmable condition: the
provider raises :class:`aeroftc.ModelError`) is *recorded* (``trimmed = 0``,
the message in ``status``), not fatal.

The result is an :class:`xarray.Dataset` with dimensions ``(altitude, mach,
failure)`` (``kcas`` instead of ``mach`` when the sweep is in KCAS), one
variable per quantity, written to a Zarr store as conditions finish.  The store
is *resumable*: a condition's results are written before its ``done`` flag, by
one writer (the calling process) with Zarr's atomic chunk writes, so an
interrupted sweep loses at most the conditions in flight, and running the same
sweep again on the store computes only what is missing.  The settings
(provider, grid, failures, analyses, envelope, controller) are fingerprinted in
the store's attributes; a store made with other settings is refused.

Dask only schedules the per-condition calls: conditions are batched into
tasks, each task builds its models inside the worker (JSBSim is not
thread-safe: the default cluster runs processes with one thread each).

:func:`scaled_airliner` is a *synthetic* model family for tests, examples and
benchmarks: paper 1's airliner with its effectiveness and aerodynamic
derivatives scaled by dynamic pressure (see its docstring) — not flight data.
"""

from __future__ import annotations

import hashlib
import importlib.util
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import describe, path_argument, real_array, real_number
from .controller import Controller
from .errors import AeroftcError, FailureError, ModelError, ReconfigurationError, type_error
from .model import Aircraft, airliner, load_model

__all__ = [
    "SweepError",
    "ANALYSES",
    "sweep",
    "open_sweep",
    "sweep_csv",
    "scaled_airliner",
    "nonlinear_command",
    "isa_pressure_pa",
    "dynamic_pressure_pa",
    "model_family",
]

#: Version of the store layout; a store of another version is refused.
STORE_FORMAT = 1
ANALYSES = ("family", "constrained", "closed_loop")
DEFAULT_ANALYSES = ("family", "constrained")

#: The standard manoeuvre of the nonlinear flights (``nonlinear=``): a 2° doublet (1 s up,
#: 1 s down) on the pitch, roll and yaw channels in turn, one axis at a time.
NONLINEAR_MANOEUVRE = (("elevator", 0.5), ("aileron", 2.5), ("rudder", 4.5))
NONLINEAR_AMPLITUDE_DEG = 2.0
NONLINEAR_WIDTH_S = 1.0
#: Length of the nonlinear flights (s), at the simulation's default step.
NONLINEAR_T_FINAL = 7.0
#: The laws a nonlinear flight can fly: the least-error law inside the limits, paper 1's selected.
NONLINEAR_LAWS = ("constrained", "selected")
#: State groups of the nonlinear peak deviation (V is left out: see :func:`sweep`).
NONLINEAR_GROUPS = {"pitch": ("alpha", "theta", "q"), "lateral": ("beta", "phi", "p", "r")}


class SweepError(AeroftcError, ValueError):
    """A sweep cannot be run as asked (bad grid, failures, store, cluster)."""


# -- the synthetic model family -----------------------------------------------------------------

def isa_pressure_pa(altitude_ft: float) -> float:
    """Static pressure of the International Standard Atmosphere (Pa), 0..65,617 ft."""
    h = float(altitude_ft) * 0.3048
    if not (math.isfinite(h) and -610.0 <= h <= 20000.0):
        raise ModelError(f"altitude {altitude_ft!r} ft is outside the ISA model's 0..65,617 ft "
                         "(troposphere and lower stratosphere)")
    if h <= 11000.0:
        return 101325.0 * (1.0 - 2.25577e-5 * h) ** 5.25588
    return 22632.06 * math.exp(-1.576885e-4 * (h - 11000.0))


def dynamic_pressure_pa(altitude_ft: float, mach: float) -> float:
    """``q̄ = ½ ρ V² = ½ γ p M²`` (γ = 1.4) in the ISA, Pa."""
    return 0.7 * isa_pressure_pa(altitude_ft) * float(mach) ** 2


#: The condition at which :func:`scaled_airliner` equals paper 1's airliner (synthetic choice).
REFERENCE_CONDITION = {"altitude_ft": 20000.0, "mach": 0.6}
#: Below this dynamic pressure :func:`scaled_airliner` raises ModelError ("untrimmable").
MIN_TRIM_DYNAMIC_PRESSURE_PA = 2000.0
#: Dynamic pressure at which :func:`scaled_airliner`'s ailerons would lose all effectiveness (Pa).
AILERON_REVERSAL_PA = 80000.0
# Entries of A that are kinematics or gravity, not aerodynamics: kept at every condition.
_KINEMATIC = {("V", "theta"), ("alpha", "omega_z"), ("beta", "omega_x"), ("beta", "omega_y"),
              ("beta", "gamma")}
_AERO_ROWS = ("V", "alpha", "theta", "omega_z", "beta", "omega_x", "omega_y")


def scaled_airliner(altitude_ft: float, mach: float) -> Aircraft:
    """Paper 1's airliner scaled by dynamic pressure: a *synthetic* family for tests.

    With ``s = q̄(h, M) / q̄_ref`` (ISA; ``q̄_ref`` at 20,000 ft, Mach 0.6, where the
    family equals :func:`aeroftc.airliner` exactly):

    * ``B`` and the aerodynamic entries of ``A`` (rows ``V, alpha, theta,
      omega_z, beta, omega_x, omega_y`` without the kinematic and gravity
      entries) are multiplied by ``s`` — dimensional force and moment
      derivatives are proportional to ``q̄`` when the coefficients are fixed;
    * the aileron columns of ``B`` are further multiplied by
      ``(1 − q̄/q̄_R)/(1 − q̄_ref/q̄_R)`` with ``q̄_R = 80 kPa`` (a stand-in for
      aeroelastic loss of aileron effectiveness at high dynamic pressure);
    * the elevator limits are taken relative to a trim deflection
      ``δ_trim = 2° (1 − q̄_ref/q̄)`` (more nose-up elevator at low ``q̄``), so
      the linear model's limits are ``[lo − δ_trim, hi − δ_trim]``.

    Limits of the other surfaces are unchanged.  This is a test family with
    physical trends, not a model of any aircraft at those conditions.

    Raises
    ------
    ModelError
        ``q̄ < 2000 Pa`` (:data:`MIN_TRIM_DYNAMIC_PRESSURE_PA`): the condition is
        treated as untrimmable (too slow for the altitude), as a real trim would
        fail there.

    Examples
    --------
    >>> import numpy as np, aeroftc
    >>> bool(np.array_equal(scaled_airliner(20000, 0.6).B, aeroftc.airliner().B))
    True
    """
    altitude_ft = real_number(altitude_ft, "altitude_ft", error=ModelError,
                              where="scaled_airliner")
    mach = real_number(mach, "mach", error=ModelError, where="scaled_airliner")
    if not 0 < mach <= 5:
        raise ModelError(f"Mach {mach!r} is outside the synthetic family's range; expected a "
                         "Mach number in (0, 5]")
    qbar = dynamic_pressure_pa(altitude_ft, mach)
    if qbar < MIN_TRIM_DYNAMIC_PRESSURE_PA:
        raise ModelError(f"untrimmable: dynamic pressure {qbar:.0f} Pa at {altitude_ft:g} ft, "
                         f"Mach {mach:g} is below the synthetic family's trim limit "
                         f"{MIN_TRIM_DYNAMIC_PRESSURE_PA:g} Pa")
    qref = dynamic_pressure_pa(**REFERENCE_CONDITION)
    s = qbar / qref
    ac = airliner()
    A = np.array(ac.A)
    st = list(ac.states)
    su = list(ac.surfaces)
    mask = np.zeros_like(A, dtype=bool)
    for r in _AERO_ROWS:
        mask[st.index(r)] = True
    for r, c in _KINEMATIC:
        mask[st.index(r), st.index(c)] = False
    A = np.where(mask, A * s, A)
    B = np.array(ac.B) * s
    ail = (1.0 - qbar / AILERON_REVERSAL_PA) / (1.0 - qref / AILERON_REVERSAL_PA)
    for name in ("aileron_left", "aileron_right"):
        B[:, su.index(name)] *= ail
    lo, hi = np.array(ac.lower_deg), np.array(ac.upper_deg)
    trim = 2.0 * (1.0 - qref / qbar)
    for name in ("elevator_left", "elevator_right"):
        k = su.index(name)
        lo[k] -= trim
        hi[k] -= trim
    if s == 1.0:                       # exactly paper 1's airliner at the reference condition
        A, B = np.array(ac.A), np.array(ac.B)
        lo, hi = np.array(ac.lower_deg), np.array(ac.upper_deg)
    return Aircraft(A=A, B=B, states=ac.states, surfaces=ac.surfaces, lower_deg=lo,
                    upper_deg=hi, name=f"airliner (q-scaled) {altitude_ft:g} ft M{mach:g}",
                    source=f"synthetic: paper 1's airliner scaled by dynamic pressure, "
                           f"s = {s:.6g} (aeroftc.envelope.scaled_airliner)")


def model_family(paths: Mapping[tuple[float, float], str | os.PathLike[str]], directory: Path,
                 ) -> dict[tuple[float, float], Path]:
    """Resolve ``{(altitude_ft, speed): path}`` relative to ``directory`` (a manifest's folder)."""
    out = {}
    for key, p in paths.items():
        q = Path(p)
        out[key] = q if q.is_absolute() else directory / q
    return out


# -- model providers ----------------------------------------------------------------------------

def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class _Provider:
    """A picklable model source: JSBSim name, callable, or {condition: Aircraft | path}."""

    kind: str                      # "jsbsim" | "callable" | "mapping"
    payload: Any
    speed_name: str                # "mach" | "kcas"
    options: tuple[tuple[str, Any], ...] = ()

    def __call__(self, altitude_ft: float, speed: float) -> Aircraft:
        if self.kind == "jsbsim":
            try:
                from .jsbsim_model import from_jsbsim
            except ImportError as exc:
                raise SweepError(_NO_JSBSIM + f" ({exc})") from None
            kw: dict[str, Any] = {"altitude_ft": float(altitude_ft), self.speed_name: float(speed)}
            kw.update(dict(self.options))
            model = from_jsbsim(self.payload, **kw)
        elif self.kind == "callable":
            model = self.payload(float(altitude_ft), float(speed))
        else:
            key = _find_key(self.payload, altitude_ft, speed)
            if key is None:
                raise ModelError(f"no model given for altitude {altitude_ft:g} ft, "
                                 f"{self.speed_name} {speed:g}")
            model = self.payload[key]
            if not isinstance(model, Aircraft):
                model = load_model(model)
        if not isinstance(model, Aircraft):
            raise SweepError(f"the model provider returned a {type(model).__name__} at "
                             f"{altitude_ft:g} ft, {self.speed_name} {speed:g}; expected an "
                             "aeroftc Aircraft")
        return model

    def describe(self) -> dict[str, Any]:
        """What identifies the models, for the store's fingerprint."""
        if self.kind == "jsbsim":
            return {"jsbsim": self.payload, "options": [list(o) for o in self.options]}
        if self.kind == "callable":
            f = self.payload
            ident = dict(self.options).get("provider_id")
            if ident is None:
                ident = f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', repr(f))}"
            return {"callable": ident}
        models = {}
        for (h, v), m in sorted(self.payload.items()):
            if isinstance(m, Aircraft):
                models[f"{h:g},{v:g}"] = _digest(m.to_dict())
            else:
                try:
                    models[f"{h:g},{v:g}"] = hashlib.sha256(Path(m).read_bytes()).hexdigest()[:16]
                except OSError as exc:
                    raise SweepError(f"{m}: cannot read the model file ({exc})") from None
        return {"mapping": models}


_NO_JSBSIM = ("JSBSim support is missing: the module aeroftc.jsbsim_model (from_jsbsim) is not "
              "in this installation; pass a callable (altitude_ft, mach) -> Aircraft or one "
              "TOML model per condition instead")


def _find_key(mapping: Mapping[tuple[float, float], Any], h: float, v: float,
              ) -> tuple[float, float] | None:
    for key in mapping:
        if math.isclose(key[0], h, rel_tol=1e-12, abs_tol=1e-9) and \
                math.isclose(key[1], v, rel_tol=1e-12, abs_tol=1e-12):
            return key
    return None


def _grid(values: object, what: str) -> np.ndarray:
    if isinstance(values, int | float) and not isinstance(values, bool):
        values = [values]
    g = real_array(values, what, error=SweepError).ravel()
    if g.size == 0 or not np.all(np.isfinite(g)):
        raise SweepError(f"{what} is {values!r}; expected finite numbers")
    if np.any(np.diff(g) <= 0):
        raise SweepError(f"{what} is {g.tolist()}; expected strictly ascending values")
    return g


def _make_provider(aircraft: object, altitude_ft: object, mach: object, kcas: object,
                   provider_id: str | None, jsbsim_options: Mapping[str, Any] | None,
                   ) -> tuple[_Provider, np.ndarray, np.ndarray]:
    if (mach is None) == (kcas is None) and not isinstance(aircraft, Mapping):
        raise SweepError("give exactly one of mach= and kcas= (the speed axis of the sweep)")
    speed_name = "kcas" if kcas is not None else "mach"
    if isinstance(aircraft, str):
        if importlib.util.find_spec("aeroftc.jsbsim_model") is None:
            raise SweepError(_NO_JSBSIM)
        opts = tuple(sorted((jsbsim_options or {}).items()))
        prov = _Provider("jsbsim", aircraft, speed_name, opts)
    elif isinstance(aircraft, Mapping):
        if not aircraft:
            raise SweepError("the model mapping is empty; expected {(altitude_ft, speed): "
                             "Aircraft or TOML path}")
        clean = {}
        for key, m in aircraft.items():
            try:
                h, v = (float(k) for k in key)
            except (TypeError, ValueError):
                raise SweepError(f"model mapping key {key!r}; expected (altitude_ft, speed)"
                                 ) from None
            if not isinstance(m, Aircraft | str | os.PathLike):
                raise SweepError(f"model at {key!r} is a {type(m).__name__}; expected an "
                                 "Aircraft or a TOML path")
            clean[(h, v)] = m if isinstance(m, Aircraft) else str(m)
        prov = _Provider("mapping", clean, speed_name)
        if altitude_ft is None:
            altitude_ft = sorted({k[0] for k in clean})
        if mach is None and kcas is None:
            mach = sorted({k[1] for k in clean})
    elif callable(aircraft):
        opts = (("provider_id", provider_id),) if provider_id is not None else ()
        prov = _Provider("callable", aircraft, speed_name, opts)
    else:
        raise SweepError(f"aircraft is a {type(aircraft).__name__}; expected a JSBSim aircraft "
                         "name (str), a callable (altitude_ft, speed) -> Aircraft, or a mapping "
                         "{(altitude_ft, speed): Aircraft or TOML path}")
    if altitude_ft is None:
        raise SweepError("altitude_ft is missing; expected the altitudes of the sweep (ft)")
    alt = _grid(altitude_ft, "altitude_ft")
    spd = _grid(kcas if kcas is not None else mach, speed_name)
    return prov, alt, spd


# -- failure sets -------------------------------------------------------------------------------

def _failure_sets(failures: object, surfaces: tuple[str, ...]) -> list[tuple[str, ...]]:
    n = len(surfaces)
    words = {"single": 1, "double": 2, "triple": 3, "all": n}
    if isinstance(failures, str) and failures in words:
        kmax = words[failures]
    elif isinstance(failures, int) and not isinstance(failures, bool):
        kmax = failures
    else:
        kmax = None
    if kmax is not None:
        if not 1 <= kmax <= n:
            raise SweepError(f"failures={failures!r}: up to {kmax} failed surfaces of {n}; "
                             f"expected 1..{n}")
        return [tuple(surfaces[i] for i in c) for k in range(1, kmax + 1)
                for c in itertools.combinations(range(n), k)]
    if isinstance(failures, str) or not isinstance(failures, Sequence) or not failures:
        raise SweepError(f"failures is {failures!r}; expected 'single', 'double', 'triple', "
                         "'all', an integer k (every set of up to k surfaces) or a list of sets "
                         "of surface names")
    out = []
    for item in failures:
        if not isinstance(item, str) and (not isinstance(item, Sequence | set | frozenset)
                                          or isinstance(item, bytes)
                                          or not all(isinstance(x, str) for x in item)):
            raise type_error(SweepError)(f"failure set {describe(item)} is not a surface name or "
                                         "a list of surface names; expected e.g. 'rudder', "
                                         "'rudder+aileron_left' or ['rudder', 'aileron_left']")
        names = [item] if isinstance(item, str) else list(item)
        if len(names) == 1 and "+" in names[0]:
            names = names[0].split("+")
        for nm in names:
            if nm not in surfaces:
                raise SweepError(f"failure set {item!r} names the unknown surface {nm!r}; "
                                 f"known surfaces: {', '.join(surfaces)}")
        key = tuple(s for s in surfaces if s in names)
        if not key:
            raise SweepError(f"failure set {item!r} is empty")
        if key in out:
            raise SweepError(f"failure set {'+'.join(key)} is given twice")
        out.append(key)
    return out


# -- the per-condition analysis (runs in the workers) -------------------------------------------

#: name -> (dims, dtype, fill, long name).  Dims "c" = (altitude, speed), "cf" = (..., failure).
VARIABLES: dict[str, tuple[str, str, Any, str]] = {
    "done": ("c", "int8", 0, "1 when the condition's results are in the store"),
    "trimmed": ("c", "int8", -1, "1: the model was built; 0: untrimmable (see status)"),
    "status": ("c", "str", "", "'ok' or why the condition has no model"),
    "healthy_stable": ("c", "int8", -1, "healthy closed loop stable (1/0; -1 not evaluated)"),
    "healthy_disk_margin": ("c", "float64", math.nan, "healthy multiloop input disk margin"),
    "rank": ("cf", "int16", -1, "numerical rank of B_f"),
    "compensable": ("cf", "int8", -1, "paper 1's selection found an admissible law (1/0)"),
    "selected_xi": ("cf", "int16", -1, "xi of the selected law (-1: none)"),
    "mu": ("cf", "float64", math.nan, "power of the selected law, eq. 26"),
    "eps": ("cf", "float64", math.nan, "error ||B - B_f H||_F of the selected law, eq. 27"),
    "worst_case_ratio": ("cf", "float64", math.nan,
                         "exact worst-case needed/available deflection of the selected law"),
    "within_limits": ("cf", "int8", -1, "selected law inside the limits over the envelope"),
    "pinv_eps": ("cf", "float64", math.nan, "error of the pseudo-inverse law, eq. 17"),
    "pinv_worst_case_ratio": ("cf", "float64", math.nan, "worst-case ratio of the pseudo-inverse"),
    "constrained_eps": ("cf", "float64", math.nan, "error of the least-error law inside limits"),
    "constrained_mu": ("cf", "float64", math.nan, "power of the least-error law inside limits"),
    "constrained_ok": ("cf", "int8", -1, "least-error law: 1 solved, 0 the solver failed, "
                       "-1 not posed (no effective surface left)"),
    "stable": ("cf", "int8", -1, "reconfigured closed loop stable (1/0; -1 not evaluated)"),
    "disk_margin": ("cf", "float64", math.nan, "multiloop input disk margin (lower bound)"),
    "nl_healthy_finite": ("c", "int8", -1, "healthy nonlinear flight stayed finite (1/0; -1 "
                          "not flown)"),
    "nl_healthy_time_on_limit_s": ("c", "float64", math.nan, "healthy nonlinear flight: "
                                   "longest time an effector's demand spent on a limit (s)"),
    "nl_finite": ("cf", "int8", -1, "nonlinear flight stayed finite (1/0; -1 not flown: no "
                  "law, untrimmable)"),
    "nl_deviation": ("cf", "float64", math.nan, "nonlinear flight: max of nl_deviation_pitch "
                     "and nl_deviation_lateral"),
    "nl_deviation_pitch": ("cf", "float64", math.nan, "max over alpha, theta, q of "
                           "max_t|x - x_healthy| / max_t|x_healthy| (nonlinear flights)"),
    "nl_deviation_lateral": ("cf", "float64", math.nan, "max over beta, phi, p, r of "
                             "max_t|x - x_healthy| / max_t|x_healthy| (nonlinear flights)"),
    "nl_time_on_limit_s": ("cf", "float64", math.nan, "nonlinear flight: longest time an "
                           "effector's demand spent on a position limit (s)"),
    "nl_time_rate_limited_s": ("cf", "float64", math.nan, "nonlinear flight: longest time an "
                               "effector was rate limited (s)"),
}
ANALYSIS_VARIABLES = {
    "family": ("rank", "compensable", "selected_xi", "mu", "eps", "worst_case_ratio",
               "within_limits", "pinv_eps", "pinv_worst_case_ratio"),
    "constrained": ("constrained_eps", "constrained_mu", "constrained_ok"),
    "closed_loop": ("healthy_stable", "healthy_disk_margin", "stable", "disk_margin"),
    "nonlinear": ("nl_healthy_finite", "nl_healthy_time_on_limit_s", "nl_finite", "nl_deviation",
                  "nl_deviation_pitch", "nl_deviation_lateral", "nl_time_on_limit_s",
                  "nl_time_rate_limited_s"),
}


@dataclass(frozen=True)
class _Spec:
    surfaces: tuple[str, ...]
    sets: tuple[tuple[str, ...], ...]
    analyses: tuple[str, ...]
    envelope: Any
    controller: Any
    nonlinear: tuple[str, str, float] | None = None     # (law, command, t_final) or None


def _analyse_condition(model: Aircraft, spec: _Spec) -> dict[str, Any]:
    """Every analysis of one condition; arrays over the failure sets."""
    from .constrained import reconfigure_within_limits
    from .coverage import coverage

    if tuple(model.surfaces) != spec.surfaces:
        raise ModelError(f"the model at this condition has surfaces {', '.join(model.surfaces)}; "
                         f"the sweep's first model had {', '.join(spec.surfaces)}")
    F = len(spec.sets)
    out: dict[str, Any] = {}
    cov = None
    laws: dict[int, np.ndarray] = {}       # the constrained laws, for the nonlinear flights
    if "family" in spec.analyses or "closed_loop" in spec.analyses:
        kmax = max(len(s) for s in spec.sets)
        cov = coverage(model, kmax, envelope=spec.envelope)
        rows = np.array([cov.index(list(s)) for s in spec.sets])
        sel = cov.selected_xi[rows]
        comp = sel >= 0
        r = np.arange(F)
        seli = np.maximum(sel, 0)
        if "family" in spec.analyses:
            out["rank"] = cov.rank[rows].astype(np.int16)
            out["compensable"] = comp.astype(np.int8)
            out["selected_xi"] = sel.astype(np.int16)
            out["mu"] = np.where(comp, cov.mu[rows, seli], np.nan)
            out["eps"] = np.where(comp, cov.eps[rows, seli], np.nan)
            out["worst_case_ratio"] = np.where(comp, cov.worst_case_ratio[rows, seli], np.nan)
            wl = cov.within_limits[rows, seli]
            nolim = np.isnan(cov.worst_case_ratio[rows, seli])
            out["within_limits"] = np.where(comp & ~nolim, wl.astype(np.int8), -1).astype(np.int8)
            out["pinv_eps"] = np.where(cov.rank[rows] > 0, cov.eps[rows, 0], np.nan)
            out["pinv_worst_case_ratio"] = np.where(cov.rank[rows] > 0,
                                                    cov.worst_case_ratio[rows, 0], np.nan)
        del r
    if "constrained" in spec.analyses:
        ce = np.full(F, np.nan)
        cm = np.full(F, np.nan)
        ok = np.full(F, -1, dtype=np.int8)
        env = 1.0 if spec.envelope is None else spec.envelope
        for k, s in enumerate(spec.sets):
            live = np.array([x not in s for x in spec.surfaces])
            if not np.any(model.B[:, live]):
                continue                     # no effective surface left: not posed (-1)
            try:
                law = reconfigure_within_limits(model, list(s), envelope=env)
            except (ReconfigurationError, FailureError):
                ok[k] = 0                    # the back-end failed: recorded, not fatal
                continue
            ce[k], cm[k], ok[k] = law.eps, law.mu, 1
            laws[k] = law.H
        out["constrained_eps"], out["constrained_mu"] = ce, cm
        out["constrained_ok"] = ok
    if "closed_loop" in spec.analyses:
        from .closed_loop import reconfigured_loop
        from .margins import disk_margins

        assert cov is not None
        flaw = spec.controller(model) if callable(spec.controller) else spec.controller
        dm = disk_margins(reconfigured_loop(model, flaw))
        out["healthy_stable"] = np.int8(dm.stable)
        out["healthy_disk_margin"] = float(dm.multiloop.alpha)
        st = np.full(F, -1, dtype=np.int8)
        dmv = np.full(F, np.nan)
        for k, s in enumerate(spec.sets):
            i = cov.index(list(s))
            if cov.selected_xi[i] < 0:
                continue
            loop = reconfigured_loop(model, flaw, cov.H[i], failed=list(s))
            d = disk_margins(loop)
            st[k], dmv[k] = np.int8(d.stable), float(d.multiloop.alpha)
        out["stable"], out["disk_margin"] = st, dmv
    if spec.nonlinear is not None:
        if spec.nonlinear[0] == "selected":
            assert cov is not None
            laws = {k: cov.H[cov.index(list(s))] for k, s in enumerate(spec.sets)
                    if cov.selected_xi[cov.index(list(s))] >= 0}
        out.update(_nonlinear_flights(model, spec, laws))
    return out


def _fly(model: Aircraft, command: str, t_final: float, failed: object = None,
         H: object = None) -> Any:
    """One nonlinear flight; ``None`` when it left JSBSim's envelope (non-finite state)."""
    from .errors import SimulationError
    from .simulation import simulate

    try:
        return simulate(model, command, failed=failed, H=H, t_final=t_final, engine="jsbsim")
    except SimulationError as exc:
        if "non-finite" in str(exc):
            return None
        raise


def _nonlinear_flights(model: Aircraft, spec: _Spec, laws: Mapping[int, np.ndarray],
                       ) -> dict[str, Any]:
    """The nonlinear variables of one condition: the healthy flight, then one per law."""
    assert spec.nonlinear is not None
    _, command, t_final = spec.nonlinear
    F = len(spec.sets)
    out: dict[str, Any] = {}
    ref = _fly(model, command, t_final)
    out["nl_healthy_finite"] = np.int8(ref is not None)
    out["nl_healthy_time_on_limit_s"] = (math.nan if ref is None else
                                         max(u.time_on_limit_s for u in ref.limit_use))
    fin = np.full(F, -1, dtype=np.int8)
    dev = {g: np.full(F, np.nan) for g in NONLINEAR_GROUPS}
    lim = np.full(F, np.nan)
    rate = np.full(F, np.nan)
    for k, s in enumerate(spec.sets):
        if k not in laws:
            continue                       # no law to fly: not flown (-1)
        res = _fly(model, command, t_final, failed=list(s), H=laws[k])
        fin[k] = np.int8(res is not None)
        if res is None:
            continue
        lim[k] = max(u.time_on_limit_s for u in res.limit_use)
        rate[k] = max(u.time_rate_limited_s for u in res.limit_use)
        if ref is not None:
            d = res.deviation_from(ref)
            for g, names in NONLINEAR_GROUPS.items():
                dev[g][k] = max(d[n] for n in names)
    out["nl_finite"] = fin
    out["nl_deviation_pitch"] = dev["pitch"]
    out["nl_deviation_lateral"] = dev["lateral"]
    out["nl_deviation"] = np.fmax(dev["pitch"], dev["lateral"])
    out["nl_time_on_limit_s"] = lim
    out["nl_time_rate_limited_s"] = rate
    return out


def nonlinear_command(surfaces: Sequence[str],
                      amplitude_deg: float = NONLINEAR_AMPLITUDE_DEG) -> str:
    """The standard manoeuvre's command SPEC on the channels of :data:`NONLINEAR_MANOEUVRE`
    that ``surfaces`` has (e.g. ``"elevator:doublet:2:1@0.5,..."``)."""
    items = [f"{ch}:doublet:{amplitude_deg:g}:{NONLINEAR_WIDTH_S:g}@{t0:g}"
             for ch, t0 in NONLINEAR_MANOEUVRE if ch in surfaces]
    if not items:
        raise SweepError("the nonlinear flight's manoeuvre needs an elevator, aileron or rudder "
                         f"channel; the model has {', '.join(surfaces)}")
    return ",".join(items)


def _run_batch(provider: _Provider, batch: Sequence[tuple[int, int, float, float]],
               spec: _Spec) -> list[tuple[int, int, dict[str, Any], tuple[float, float]]]:
    """One Dask task: the conditions of ``batch``, each ``(i, j, altitude, speed)``."""
    results = []
    for i, j, h, v in batch:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            model = provider(h, v)
            if tuple(model.surfaces) != spec.surfaces:
                raise ModelError(f"the model at this condition has surfaces "
                                 f"{', '.join(model.surfaces)}; the sweep's first model had "
                                 f"{', '.join(spec.surfaces)}")
        except ModelError as exc:
            res: dict[str, Any] = {"trimmed": np.int8(0), "status": str(exc) or "ModelError"}
        else:
            res = _analyse_condition(model, spec)
            res["trimmed"], res["status"] = np.int8(1), "ok"
        results.append((i, j, res, (time.perf_counter() - t0, time.process_time() - c0)))
    return results


# -- the store -------------------------------------------------------------------------------

def _variables(analyses: Sequence[str]) -> list[str]:
    names = ["done", "trimmed", "status"]
    for a in ANALYSES + ("nonlinear",):
        if a in analyses:
            names += list(ANALYSIS_VARIABLES[a])
    return names


def _blank(alt: np.ndarray, spd: np.ndarray, sets: Sequence[tuple[str, ...]],
           analyses: Sequence[str]) -> dict[str, np.ndarray]:
    """Every variable of the sweep at its fill value (numpy arrays, no xarray)."""
    na, ns, F = alt.size, spd.size, len(sets)
    out = {}
    for name in _variables(analyses):
        dims, dtype, fill, _ = VARIABLES[name]
        shape = (na, ns) if dims == "c" else (na, ns, F)
        out[name] = np.full(shape, fill, dtype=object if dtype == "str" else dtype)
    return out


def _skeleton(alt: np.ndarray, spd: np.ndarray, speed_name: str, sets: Sequence[tuple[str, ...]],
              analyses: Sequence[str], settings: dict[str, Any],
              arrays: Mapping[str, np.ndarray] | None = None) -> Any:
    """The sweep's Dataset: ``arrays`` (default :func:`_blank`) with their dims and attrs."""
    import xarray as xr

    if arrays is None:
        arrays = _blank(alt, spd, sets, analyses)
    data = {}
    for name in _variables(analyses):
        dims, dtype, _, long = VARIABLES[name]
        d = ("altitude", speed_name) if dims == "c" else ("altitude", speed_name, "failure")
        attrs = {"long_name": long}
        if dtype == "int8" and name not in ("done",):
            attrs["flag_values"] = "-1 0 1"
        data[name] = (d, arrays[name], attrs)
    ds = xr.Dataset(
        data,
        coords={"altitude": ("altitude", alt, {"units": "ft"}),
                speed_name: (speed_name, spd, {"units": "1" if speed_name == "mach" else "kt"}),
                "failure": ("failure", np.array(["+".join(s) for s in sets], dtype=object)),
                "n_failed": ("failure", np.array([len(s) for s in sets], dtype=np.int16))})
    ds.attrs["aeroftc_sweep_format"] = STORE_FORMAT
    ds.attrs["aeroftc_sweep_settings"] = json.dumps(settings, sort_keys=True)
    ds.attrs["aeroftc_sweep_fingerprint"] = _digest(settings)
    return ds


def _check_store(path: Path, settings: dict[str, Any]) -> None:
    import zarr

    try:
        g = zarr.open_group(str(path), mode="r")
        attrs = dict(g.attrs)
    except Exception as exc:  # noqa: BLE001 - any reason it is not a store of ours
        raise SweepError(f"{path}: exists but is not a readable Zarr store ({exc}); choose "
                         "another store path (nothing was written)") from None
    fp = attrs.get("aeroftc_sweep_fingerprint")
    if fp is None or attrs.get("aeroftc_sweep_format") != STORE_FORMAT:
        raise SweepError(f"{path}: is not an aeroftc sweep store (format {STORE_FORMAT}); choose "
                         "another store path (nothing was written)")
    if fp != _digest(settings):
        try:
            old = json.loads(attrs.get("aeroftc_sweep_settings", "{}"))  # type: ignore[arg-type]  # we wrote a str
        except ValueError:
            old = {}
        diff = sorted(k for k in set(old) | set(settings) if old.get(k) != settings.get(k))
        raise SweepError(
            f"{path}: this store was made by a sweep with other settings (they differ in: "
            f"{', '.join(diff) or 'the fingerprint'}); refusing to mix results — use another "
            "store path, or delete this one to start over (nothing was written)")


def _as_str(values: Any) -> np.ndarray:
    return np.array(np.asarray(values, dtype=object).tolist(), dtype=str)


def _normalise(ds: Any) -> Any:
    """Plain numpy unicode strings for ``status`` and ``failure`` (as read or as built)."""
    if "status" in ds:
        ds["status"] = (ds["status"].dims, _as_str(ds["status"].values), ds["status"].attrs)
    if "failure" in ds.coords:
        ds = ds.assign_coords(failure=("failure", _as_str(ds["failure"].values)))
    return ds


@dataclass(frozen=True)
class _SweepArrays:
    """A sweep computed in memory, as numpy arrays: what :func:`sweep` puts in its Dataset
    (:meth:`to_dataset`), without importing xarray — which imports pandas and, with dask
    installed, ``dask.array`` (its duck-array check): about 1 s, more than the report's
    small sweep itself costs.

    ``arrays`` holds every variable (:data:`VARIABLES` names; ``status`` an object array, as
    before :func:`_normalise`); ``stats`` is the run's ``aeroftc_sweep_run`` record.
    """

    altitude: np.ndarray
    speed: np.ndarray
    speed_name: str
    sets: tuple[tuple[str, ...], ...]
    analyses: tuple[str, ...]
    settings: dict[str, Any]
    arrays: dict[str, np.ndarray]
    stats: dict[str, Any]

    @property
    def failures(self) -> list[str]:
        """The failure labels (``"rudder+aileron_left"``), as the Dataset's ``failure``."""
        return ["+".join(s) for s in self.sets]

    def to_dataset(self) -> Any:
        """The :class:`xarray.Dataset` of :func:`sweep` (the same arrays, not copied)."""
        ds = _normalise(_skeleton(self.altitude, self.speed, self.speed_name, self.sets,
                                  self.analyses, self.settings, self.arrays))
        ds.attrs["aeroftc_sweep_run"] = json.dumps(self.stats)
        return ds

    def view(self) -> _ArrayView:
        """The read-only part of the Dataset interface that :func:`aeroftc.plots.plot_envelope`
        reads (``name in v``, ``v[name].values``, ``data_vars``, ``coords``, ``dims``,
        ``sel(failure=label)``), on these arrays, with the Dataset's dims and its normalised
        ``failure`` and ``status`` strings."""
        cell = ("altitude", self.speed_name)
        cols: dict[str, tuple[tuple[str, ...], np.ndarray]] = {}
        for name in _variables(self.analyses):
            arr = self.arrays[name]
            dims = cell if VARIABLES[name][0] == "c" else (*cell, "failure")
            cols[name] = (dims, _as_str(arr) if name == "status" else arr)
        coords = {"altitude": (("altitude",), self.altitude),
                  self.speed_name: ((self.speed_name,), self.speed),
                  "failure": (("failure",), _as_str(self.failures)),
                  "n_failed": (("failure",), np.array([len(s) for s in self.sets],
                                                      dtype=np.int16))}
        return _ArrayView(cols, coords)


class _Column:
    """One variable of an :class:`_ArrayView`: its dims and ``values``."""

    def __init__(self, dims: tuple[str, ...], values: np.ndarray) -> None:
        self.dims = dims
        self.values = values


class _ArrayView:
    """Named numpy arrays over named dims, read like an :class:`xarray.Dataset`
    (see :meth:`_SweepArrays.view`); ``sel`` picks one label of a dimension coordinate."""

    def __init__(self, data: Mapping[str, tuple[tuple[str, ...], np.ndarray]],
                 coords: Mapping[str, tuple[tuple[str, ...], np.ndarray]]) -> None:
        self._data = dict(data)
        self._coords = dict(coords)

    @property
    def data_vars(self) -> list[str]:
        return list(self._data)

    @property
    def coords(self) -> list[str]:
        return list(self._coords)

    @property
    def dims(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for dims, arr in (*self._coords.values(), *self._data.values()):
            out.update(zip(dims, arr.shape, strict=True))
        return out

    def __contains__(self, name: object) -> bool:
        return name in self._data or name in self._coords

    def __getitem__(self, name: str) -> _Column:
        dims, arr = self._data[name] if name in self._data else self._coords[name]
        return _Column(dims, arr)

    def sel(self, **labels: Any) -> _ArrayView:
        """The arrays at one label of each dimension coordinate given (that dim dropped)."""
        data, coords = dict(self._data), dict(self._coords)
        for dim, label in labels.items():
            hits = np.flatnonzero(np.asarray(self._coords[dim][1]) == label)
            if hits.size != 1:
                raise KeyError(f"{label!r} is not one label of {dim}")
            k = int(hits[0])

            def at(item: tuple[tuple[str, ...], np.ndarray], dim: str = dim,
                   k: int = k) -> tuple[tuple[str, ...], np.ndarray]:
                dims, arr = item
                if dim not in dims:
                    return item
                ax = dims.index(dim)
                return dims[:ax] + dims[ax + 1:], np.take(arr, k, axis=ax)

            data = {n: at(v) for n, v in data.items()}
            coords = {n: at(v) for n, v in coords.items()}
        return _ArrayView(data, coords)


def open_sweep(store: str | os.PathLike[str]) -> Any:
    """Open a sweep store as an :class:`xarray.Dataset` (loaded into memory)."""
    import xarray as xr

    p = path_argument(store, "store", error=SweepError)
    if not p.exists():
        raise SweepError(f"{p}: no such sweep store")
    try:
        ds = xr.open_zarr(str(p), consolidated=False).load()
    except Exception as exc:  # noqa: BLE001
        raise SweepError(f"{p}: cannot open the sweep store ({exc})") from None
    return _normalise(ds)


class _Writer:
    """Writes finished conditions into the Zarr store: results first, then ``done``."""

    def __init__(self, path: Path, names: Sequence[str]) -> None:
        import zarr

        self.g = zarr.open_group(str(path), mode="r+")
        # zarr arrays; zarr's hints type an item of a Group as array-or-group and a row
        # as array-like, so the integer row indexing below is left untyped
        self.arrays: dict[str, Any] = {n: self.g[n] for n in names}

    def write(self, out: Sequence[tuple[int, int, Mapping[str, Any], Any]]) -> None:
        """One task's conditions: per variable, each altitude row (one chunk) read and
        written once with every condition of the task on it; the ``done`` flags last."""
        rows: dict[int, list[tuple[int, Mapping[str, Any]]]] = {}
        for i, j, res, _ in out:
            rows.setdefault(i, []).append((j, res))
        names = {name for _, _, res, _ in out for name in res}
        for name in sorted(names):
            arr = self.arrays[name]
            for i, cells in rows.items():
                row = arr[i]
                for j, res in cells:
                    if name in res:
                        row[j] = res[name]
                arr[i] = row
        done = self.arrays["done"]
        for i, cells in rows.items():
            row = done[i]
            for j, _ in cells:
                row[j] = 1
            done[i] = row


# -- Dask ----------------------------------------------------------------------------------

def _client(client: object, workers: int | None) -> tuple[Any, Any, bool]:
    """(client, cluster, owned): ``None`` → a LocalCluster of processes; an address; a Client."""
    if isinstance(client, str) and client == "serial":
        return None, None, False
    from distributed import Client, LocalCluster

    if client is None:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        return Client(cluster), cluster, True
    if isinstance(client, str):
        try:
            return Client(client, timeout="10s"), None, True
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {client!r} ({exc}); start one "
                             "with `dask scheduler` and workers with `dask worker ADDRESS`"
                             ) from None
    if isinstance(client, Client):
        return client, None, False
    raise SweepError(f"client is a {type(client).__name__}; expected None (a local cluster), "
                     "'serial', a scheduler address 'tcp://host:8786' or a distributed.Client")


# -- the sweep ------------------------------------------------------------------------------

def _controller_digest(ctl: object) -> Any:
    if ctl is None:
        return None
    if callable(ctl) and not isinstance(ctl, Controller):
        return f"{getattr(ctl, '__module__', '?')}.{getattr(ctl, '__qualname__', repr(ctl))}"
    if not isinstance(ctl, Controller):
        raise SweepError(f"controller is {type(ctl).__name__}; expected an aeroftc Controller "
                         "(e.g. aeroftc.airliner_controller()) or a callable(Aircraft) -> "
                         "Controller")
    from .lti import as_state_space

    K = as_state_space(ctl.K, name="controller")
    return _digest({"A": K.A.tolist(), "B": K.B.tolist(), "C": K.C.tolist(), "D": K.D.tolist(),
                    "mixer": None if ctl.mixer is None else ctl.mixer.tolist(),
                    "outputs": list(ctl.measure), "channels": list(ctl.channels),
                    "delay": ctl.delay_s, "tau": ctl.actuator_time_constant_s})


def _envelope_key(envelope: object) -> Any:
    if envelope is None or isinstance(envelope, int | float) and not isinstance(envelope, bool):
        return real_number(envelope, "envelope", error=SweepError) if envelope is not None \
            else None
    what = ("envelope is {}; expected None, a number (a fraction of the limits), a pair "
            "(lower, upper) of arrays in degrees, or a mapping {{surface: (lower, upper)}}")
    try:
        if isinstance(envelope, Mapping):
            return {str(k): real_array(v, f"envelope[{k!r}]", error=SweepError).tolist()
                    for k, v in envelope.items()}
        if isinstance(envelope, str | bytes) or not isinstance(envelope, Sequence | np.ndarray):
            raise TypeError
        return [real_array(v, "envelope", error=SweepError).tolist() for v in envelope]
    except TypeError as exc:
        if isinstance(exc, AeroftcError):
            raise
        raise type_error(SweepError)(what.format(describe(envelope))) from None


def _probe(provider: _Provider, alt: np.ndarray, spd: np.ndarray) -> Aircraft:
    errors = []
    for h in alt:
        for v in spd:
            try:
                return provider(float(h), float(v))
            except ModelError as exc:
                errors.append(f"{h:g} ft, {provider.speed_name} {v:g}: {exc}")
            except Exception as exc:  # noqa: BLE001 - a user's provider that fails
                raise SweepError(f"the model provider raised {type(exc).__name__} at {h:g} ft, "
                                 f"{provider.speed_name} {v:g}: {exc}; a provider returns an "
                                 "Aircraft, or raises ModelError for an untrimmable condition"
                                 ) from exc
                if len(errors) >= 20:
                    break
        if len(errors) >= 20:
            break
    raise SweepError("no condition of the sweep gave a model (needed for the surface names); "
                     "first failures: " + "; ".join(errors[:3]))


def _nonlinear_law(nonlinear: object, prov: _Provider, chosen: Sequence[str],
                   ) -> tuple[str, float] | None:
    """(law, amplitude) of the nonlinear flights (None: no flights), or a clear refusal."""
    if nonlinear is None or (isinstance(nonlinear, bool | np.bool_) and not nonlinear):
        return None
    amp: object = NONLINEAR_AMPLITUDE_DEG
    law: object = "constrained" if isinstance(nonlinear, bool | np.bool_) else nonlinear
    if isinstance(nonlinear, Mapping):
        extra = sorted(set(nonlinear) - {"law", "amplitude_deg"})
        if extra:
            raise SweepError(f"nonlinear has the unknown key(s) {', '.join(map(str, extra))}; "
                             "expected {'law': 'constrained' | 'selected', 'amplitude_deg': "
                             "number}")
        law = nonlinear.get("law", "constrained")
        amp = nonlinear.get("amplitude_deg", NONLINEAR_AMPLITUDE_DEG)
    if not isinstance(law, str) or law not in NONLINEAR_LAWS:
        raise SweepError(f"nonlinear is {nonlinear!r}; expected False, True (the constrained "
                         "law), 'constrained', 'selected' or a mapping {'law': ..., "
                         "'amplitude_deg': ...}")
    if isinstance(amp, bool) or not isinstance(amp, int | float) or \
            not (math.isfinite(amp) and amp > 0):
        raise SweepError(f"the nonlinear manoeuvre's amplitude_deg is {amp!r}; expected a "
                         "positive number of degrees")
    if prov.kind != "jsbsim":
        raise SweepError("the nonlinear flights need a JSBSim aircraft (aircraft='737', "
                         "`aeroftc sweep --jsbsim 737 --nonlinear`): a synthetic or TOML model "
                         "family has no nonlinear model to fly; sweep it without nonlinear= and "
                         "fly a JSBSim model with aeroftc.simulate(..., engine='jsbsim')")
    need = "family" if law == "selected" else "constrained"
    if need not in chosen:
        raise SweepError(f"nonlinear={nonlinear!r} flies the law of the {need!r} analysis; add "
                         f"{need!r} to analyses=")
    return law, float(amp)


def sweep(
    aircraft: str | Callable[[float, float], Aircraft] | Mapping[tuple[float, float], Any],
    *,
    altitude_ft: object = None,
    mach: object = None,
    kcas: object = None,
    failures: object = "single",
    analyses: Sequence[str] | None = None,
    controller: object = None,
    envelope: object = None,
    client: object = None,
    store: str | os.PathLike[str] | None = None,
    workers: int | None = None,
    batch_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    dashboard: Callable[[str], None] | None = None,
    provider_id: str | None = None,
    jsbsim_options: Mapping[str, Any] | None = None,
    nonlinear: bool | str = False,
) -> Any:
    """Every failure set at every flight condition: the analyses of aeroftc, on Dask.

    Parameters
    ----------
    aircraft : str, callable or mapping
        The model provider: a JSBSim aircraft name (``"737"``; each worker calls
        ``aeroftc.jsbsim_model.from_jsbsim(name, altitude_ft=..., mach=...)`` or
        ``kcas=...``), a picklable callable ``(altitude_ft, speed) -> Aircraft``
        (e.g. :func:`scaled_airliner`), or a mapping ``{(altitude_ft, speed):
        Aircraft or TOML path}`` (then the grid defaults to its keys).  A provider
        raising :class:`aeroftc.ModelError` marks the condition untrimmable.
    altitude_ft : number or sequence
        Altitudes (ft), ascending.
    mach, kcas : number or sequence
        The speed axis (exactly one of them).
    failures : "single", "double", "triple", "all", int or list of sets
        Every set of up to 1, 2, 3 or all surfaces (``k``: up to ``k``), or an
        explicit list (``["stabilizer", ["rudder", "aileron_left"]]`` or
        ``"rudder+aileron_left"``).
    analyses : sequence of str, optional
        Among :data:`ANALYSES`: ``"family"``, ``"constrained"``,
        ``"closed_loop"``; default the first two, plus ``"closed_loop"`` when a
        ``controller`` is given.
    controller : Controller or callable(Aircraft) -> Controller, optional
        The feedback of the closed-loop analysis (e.g.
        :func:`aeroftc.airliner_controller`).
    envelope : None, float, (lower, upper) or mapping, optional
        The command box of the worst cases (:func:`aeroftc.reconfigure`'s
        ``envelope``; default every channel inside its own limits).
    client : None, "serial", str or distributed.Client
        ``None``: a LocalCluster of ``workers`` processes (default one per core),
        closed at the end; ``"serial"``: in this process, no Dask; an address
        ``"tcp://host:8786"``: that scheduler; a Client: used as is.
    store : path, optional
        A Zarr store (directory).  New: created; existing: must come from the
        same settings, and only conditions not yet ``done`` are computed.
    workers : int, optional
        Workers of the local cluster.
    batch_size : int, optional
        Conditions per task; default ``ceil(todo / (4 · workers))`` capped at 16.
    progress : callable(done, total), optional
        Called after each finished task (``total``: conditions computed in this run).
    dashboard : callable(link), optional
        Called with the Dask dashboard's address when there is one.
    provider_id : str, optional
        Identifies a callable provider in the store's fingerprint (default its
        qualified name): change it when the callable's models change.
    jsbsim_options : mapping, optional
        Extra keyword arguments of ``from_jsbsim`` (e.g. ``{"gamma_deg": 0}``).
    nonlinear : bool, {"constrained", "selected"} or mapping, optional
        Also fly a short nonlinear flight per condition and failure set (JSBSim
        aircraft names only; any other provider is refused with a
        :class:`SweepError`).  The manoeuvre is :func:`nonlinear_command`: 2°
        doublets (1 s each way) on the elevator at 0.5 s, the aileron at 2.5 s and
        the rudder at 4.5 s, :data:`NONLINEAR_T_FINAL` = 7 s at ``dt`` = 0.01 s,
        flown by :func:`aeroftc.simulate` with ``engine="jsbsim"`` (open loop,
        failed effectors stuck at trim) by the failed aircraft with ``H`` = the
        least-error law inside the limits (``True`` or ``"constrained"``; needs
        that analysis) or paper 1's selected law (``"selected"``; needs
        ``"family"``), and by the healthy aircraft with the same command.  A
        mapping ``{"law": ..., "amplitude_deg": A}`` sets another amplitude.
        Variables ``nl_*``: ``nl_deviation_pitch`` / ``nl_deviation_lateral`` =
        the largest over the group's states (α, θ, q / β, φ, p, r) of
        ``max_t |x − x_healthy| / max_t |x_healthy|``
        (:meth:`aeroftc.SimulationResult.deviation_from`; V is left out: a 7 s
        manoeuvre barely moves the airspeed, so its ratio is dominated by a
        tiny healthy peak), ``nl_deviation`` their maximum,
        ``nl_time_on_limit_s`` / ``nl_time_rate_limited_s`` the longest any
        effector's demand spent on a position limit / was rate limited
        (:attr:`aeroftc.SimulationResult.limit_use`), ``nl_finite`` 1 when the
        flight stayed finite (0: it left JSBSim's envelope; −1: not flown, no
        law); per condition ``nl_healthy_finite`` and
        ``nl_healthy_time_on_limit_s``.  Part of the store's fingerprint.

    Returns
    -------
    xarray.Dataset
        Dimensions ``(altitude, mach | kcas, failure)``; variables in
        :data:`VARIABLES` (those of the analyses run); ``attrs`` hold the
        settings and their fingerprint, and ``aeroftc_sweep_run`` (JSON: this
        run's counts and timings, not stored).
    """
    return _sweep(aircraft, altitude_ft=altitude_ft, mach=mach, kcas=kcas, failures=failures,
                  analyses=analyses, controller=controller, envelope=envelope, client=client,
                  store=store, workers=workers, batch_size=batch_size, progress=progress,
                  dashboard=dashboard, provider_id=provider_id, jsbsim_options=jsbsim_options,
                  nonlinear=nonlinear)


def _sweep(
    aircraft: str | Callable[[float, float], Aircraft] | Mapping[tuple[float, float], Any],
    *,
    altitude_ft: object = None,
    mach: object = None,
    kcas: object = None,
    failures: object = "single",
    analyses: Sequence[str] | None = None,
    controller: object = None,
    envelope: object = None,
    client: object = None,
    store: str | os.PathLike[str] | None = None,
    workers: int | None = None,
    batch_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    dashboard: Callable[[str], None] | None = None,
    provider_id: str | None = None,
    jsbsim_options: Mapping[str, Any] | None = None,
    nonlinear: bool | str = False,
    as_arrays: bool = False,
) -> Any:
    """:func:`sweep`; with ``as_arrays`` (in memory only) its :class:`_SweepArrays` instead
    of the Dataset (no xarray import)."""
    wall0 = time.perf_counter()
    prov, alt, spd = _make_provider(aircraft, altitude_ft, mach, kcas, provider_id,
                                    jsbsim_options)
    speed_name = prov.speed_name
    if analyses is not None and (isinstance(analyses, str | bytes | dict)
                                 or not isinstance(analyses, Iterable)
                                 or not all(isinstance(a, str) for a in analyses)):
        raise type_error(SweepError)(f"analyses is {describe(analyses)}; expected a list of "
                                     f"analysis names from {', '.join(ANALYSES)}")
    if controller is not None and not callable(controller) \
            and not isinstance(controller, Controller):
        raise type_error(SweepError)(f"controller is {describe(controller)} "
                                     f"({type(controller).__name__}); expected an "
                                     "aeroftc.Controller (e.g. aeroftc.airliner_controller()) or "
                                     "a callable Aircraft -> Controller")
    if provider_id is not None and not isinstance(provider_id, str):
        raise type_error(SweepError)(f"provider_id is {describe(provider_id)}; expected a string "
                                     "(or None: the provider's qualified name)")
    if jsbsim_options is not None and not isinstance(jsbsim_options, Mapping):
        raise type_error(SweepError)(f"jsbsim_options is {describe(jsbsim_options)}; expected a "
                                     "mapping of from_jsbsim keyword arguments, e.g. "
                                     "{'gamma_deg': 0}")
    if store is not None:
        store = path_argument(store, "store", error=SweepError)
    chosen = tuple(analyses) if analyses is not None else (
        DEFAULT_ANALYSES + (("closed_loop",) if controller is not None else ()))
    for a in chosen:
        if a not in ANALYSES:
            raise SweepError(f"unknown analysis {a!r}; expected some of {', '.join(ANALYSES)}")
    if not chosen:
        raise SweepError("analyses is empty; expected some of " + ", ".join(ANALYSES))
    if "closed_loop" in chosen and controller is None:
        raise SweepError("the closed_loop analysis needs a controller: pass controller= (e.g. "
                         "aeroftc.airliner_controller())")
    chosen = tuple(a for a in ANALYSES if a in chosen)
    nl_law = _nonlinear_law(nonlinear, prov, chosen)
    probe = _probe(prov, alt, spd)
    surfaces = tuple(probe.surfaces)
    sets = _failure_sets(failures, surfaces)
    settings = {"format": STORE_FORMAT, "provider": prov.describe(),
                "altitude_ft": alt.tolist(), speed_name: spd.tolist(), "surfaces": list(surfaces),
                "failures": ["+".join(s) for s in sets], "analyses": list(chosen),
                "envelope": _envelope_key(envelope),
                "controller": _controller_digest(controller)}
    nl_spec = None
    stored = chosen
    if nl_law is not None:             # only then in the settings: older stores stay valid
        nl_spec = (nl_law[0], nonlinear_command(surfaces, nl_law[1]), float(NONLINEAR_T_FINAL))
        settings["nonlinear"] = {"law": nl_spec[0], "command": nl_spec[1],
                                 "t_final": nl_spec[2], "engine": "jsbsim"}
        stored = chosen + ("nonlinear",)
    spec = _Spec(surfaces=surfaces, sets=tuple(sets), analyses=chosen, envelope=envelope,
                 controller=controller, nonlinear=nl_spec)
    names = [n for n in _variables(stored) if n != "done"]

    writer = None
    mem = None
    if store is not None:
        import xarray as xr

        if as_arrays:
            raise ValueError("_sweep(as_arrays=True) is for a sweep in memory only "
                             "(store=None)")
        skeleton = _skeleton(alt, spd, speed_name, sets, stored, settings)
        path = Path(store)
        if path.exists():
            _check_store(path, settings)
        else:
            if not path.parent.is_dir():
                raise SweepError(f"{path}: the folder {path.parent} does not exist; create it "
                                 "first")
            enc = {n: {"chunks": (1,) + skeleton[n].shape[1:]} for n in skeleton.data_vars}
            tmp = path.with_name(f".{path.name}.creating-{os.getpid()}")
            skeleton.to_zarr(str(tmp), mode="w-", encoding=enc, consolidated=False)
            try:
                os.rename(tmp, path)       # the store appears complete or not at all
            except OSError as exc:
                import shutil

                shutil.rmtree(tmp, ignore_errors=True)
                raise SweepError(f"{path}: cannot create the store ({exc})") from None
        done = np.asarray(xr.open_zarr(str(path), consolidated=False)["done"].values)
        writer = _Writer(path, names + ["done"])
    else:
        mem = _blank(alt, spd, sets, stored)
        done = mem["done"]
    todo = [(int(i), int(j), float(alt[i]), float(spd[j]))
            for i, j in zip(*np.nonzero(done == 0), strict=True)]

    def record(out: Sequence[tuple[int, int, Mapping[str, Any], tuple[float, float]]]) -> None:
        if writer is not None:
            t0 = time.perf_counter()
            writer.write(out)
            stats["write_seconds"] += time.perf_counter() - t0
        else:
            assert mem is not None
            for i, j, res, _ in out:
                for name, val in res.items():
                    mem[name][i, j] = val
                mem["done"][i, j] = 1
        stats["condition_seconds"] += sum(t[0] for *_, t in out)
        stats["condition_cpu_seconds"] += sum(t[1] for *_, t in out)

    stats: dict[str, Any] = {"conditions": alt.size * spd.size, "computed": len(todo),
                             "tasks": 0, "task_seconds": 0.0, "condition_seconds": 0.0,
                             "condition_cpu_seconds": 0.0,
                             "write_seconds": 0.0, "mode": "serial"}
    finished = 0
    if todo:
        cl, cluster, owned = _client(client, workers)
        try:
            if cl is None:
                nworkers = 1
            else:
                stats["mode"] = "dask"
                nworkers = max(1, sum(cl.nthreads().values()))
                if dashboard is not None and getattr(cl, "dashboard_link", None):
                    dashboard(str(cl.dashboard_link))
            bs = batch_size or max(1, min(16, math.ceil(len(todo) / (4 * nworkers))))
            if int(bs) < 1:
                raise SweepError(f"batch_size is {batch_size!r}; expected an integer >= 1")
            batches = [todo[k:k + int(bs)] for k in range(0, len(todo), int(bs))]
            stats["tasks"] = len(batches)
            if cl is None:
                for b in batches:
                    t0 = time.perf_counter()
                    out = _run_batch(prov, b, spec)
                    stats["task_seconds"] += time.perf_counter() - t0
                    record(out)
                    finished += len(b)
                    if progress is not None:
                        progress(finished, len(todo))
            else:
                from distributed import as_completed

                # provider and settings travel with every task (small), not scattered: scattered
                # data is not recomputable, so a killed worker could lose it
                futs = [cl.submit(_run_batch, prov, b, spec, pure=False) for b in batches]
                try:
                    for fut in as_completed(futs):
                        out = fut.result()
                        record(out)
                        finished += len(out)
                        if progress is not None:
                            progress(finished, len(todo))
                finally:
                    for f in futs:
                        f.cancel()
        finally:
            if owned and cl is not None:
                cl.close()
                if cluster is not None:
                    cluster.close()
    stats["wall_seconds"] = time.perf_counter() - wall0
    if store is not None:    # exactly when there is a writer
        ds = open_sweep(store)
        ds.attrs["aeroftc_sweep_run"] = json.dumps(stats)
        return ds
    assert mem is not None
    res = _SweepArrays(altitude=alt, speed=spd, speed_name=speed_name, sets=tuple(sets),
                       analyses=stored, settings=settings, arrays=mem, stats=stats)
    return res if as_arrays else res.to_dataset()


def sweep_csv(ds: Any, path: str | os.PathLike[str] | None = None, *, overwrite: bool = False,
              **selection: Any) -> str:
    """CSV of a slice of a sweep: ``sweep_csv(ds, failure="stabilizer")``, one row per cell.

    ``selection`` is passed to :meth:`xarray.Dataset.sel` (coordinate values, e.g.
    ``altitude=20000``, ``mach=0.6``, ``failure="rudder"``).  With ``path`` the
    text is also written there (atomically; an existing file is kept unless
    ``overwrite=True``).
    """
    import xarray as xr

    from ._io import write_atomic

    if not isinstance(ds, xr.Dataset):
        raise type_error(SweepError)(f"ds is {describe(ds)} ({type(ds).__name__}); expected the "
                                     "xarray.Dataset of aeroftc.sweep or aeroftc.open_sweep")
    try:
        part = ds.sel(**selection)
    except (KeyError, ValueError) as exc:
        raise SweepError(f"cannot select {selection!r} from the sweep ({exc}); coordinates: "
                         + ", ".join(f"{k}={ds[k].values.tolist()[:6]}" for k in ds.coords)
                         ) from None
    df = part.drop_vars([v for v in ("done",) if v in part]).to_dataframe()
    text = df.to_csv(lineterminator="\n")
    if path is not None:
        write_atomic(path, text, overwrite=overwrite, error=SweepError)
    return text
