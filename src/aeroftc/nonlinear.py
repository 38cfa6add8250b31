"""Nonlinear flight on the JSBSim model a linear model was built from.

:func:`simulate_nonlinear` (also ``aeroftc.simulate(..., engine="jsbsim")``) flies the
six-degree-of-freedom JSBSim model from the same trim as :func:`aeroftc.from_jsbsim`,
with the same :class:`~aeroftc.Command` specs, failures, reconfiguration laws ``H``,
allocators and :class:`~aeroftc.Controller` feedback as the linear
:func:`aeroftc.simulate`, and returns the same :class:`~aeroftc.SimulationResult`
(increments from trim in the model's units), so linear and nonlinear runs overlay.

One step ``[t_k, t_k + dt)`` mirrors the linear engine (``aeroftc.simulation``): the pilot
command plus the feedback ``-K y_k`` (``y_k`` from the JSBSim state at ``t_k``) goes
through ``H`` (or the allocator), is clipped to the position limits (the travel around
trim) and to the rate limits, drives the first-order actuators, and the resulting
surface increments are held over the step as the aeroftc offsets of the generated
flight-control system (:mod:`aeroftc.jsbsim_model`); JSBSim integrates the step with its
own substeps (at most 1/120 s).  JSBSim's own position limits still apply.

Throttles go to JSBSim's throttle commands directly: the engine's spool dynamics is
JSBSim's (the linear model stands for it with the measured time constant), so the
``deflection_deg`` of a throttle is its commanded position, not the thrust.

Failures
--------
``failure_mode="stuck"`` (default; paper 1's model): a failed effector (``f = 0``) stays
at its trim position, whatever is commanded; a partly failed one (``0 < f < 1``) moves
``f`` times its commanded increment.  ``failure_mode="lost"``: a surface with ``f = 0``
floats — JSBSim has no hinge-moment model, so it is taken to zero deflection, streamlined
— and an engine with ``f = 0`` goes to idle (throttle 0).  The linear model has ``f = 0``
for both (``B F``), but "lost" also moves the trim, a step the linear model does not see.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ._validation import describe
from .commands import Command, Signal
from .controller import Controller
from .errors import ModelError, SimulationError, type_error
from .jsbsim_model import UNITS, _open, _quiet, _Session, jsbsim_condition
from .model import Aircraft
from .simulation import (
    _RATE_TOL,
    Allocator,
    Scenario,
    SimulationResult,
    _allocate,
    _check_model,
    _finish,
    _measure_maps,
    _resolve_case,
    _time_grid,
)

__all__ = ["simulate_nonlinear", "ENGINES", "FAILURE_MODES"]

#: Names accepted by ``simulate(..., engine=...)`` besides ``"linear"``.
ENGINES = ("jsbsim",)

#: How a failed effector behaves on the nonlinear model.
FAILURE_MODES = ("stuck", "lost")

#: JSBSim's integration step is at most this (s), its default rate.
_MAX_SUBSTEP = 1.0 / 120.0

#: The JSBSim properties of the states V (ft/s), alpha, theta, q, beta, phi, p, r (rad).
_STATE_PROPS = ("velocities/vt-fps", "aero/alpha-rad", "attitude/theta-rad",
                "velocities/q-rad_sec", "aero/beta-rad", "attitude/phi-rad",
                "velocities/p-rad_sec", "velocities/r-rad_sec")


def _session_for(model: Aircraft) -> tuple[_Session, list[int]]:
    cond = jsbsim_condition(model)
    if cond is None:
        raise SimulationError(f"model {model.name!r} was not built from JSBSim (its source "
                              "has no aeroftc.jsbsim record); the nonlinear engine flies "
                              "models made by aeroftc.from_jsbsim or `aeroftc model --jsbsim`")
    try:
        ses = _open(cond)
    except ModelError as exc:
        raise SimulationError(f"cannot rebuild the JSBSim model of {model.name!r}: {exc}"
                              ) from None
    names = [e.name for e in ses.effectors]
    missing = [s for s in model.surfaces if s not in names]
    if missing:
        raise SimulationError(f"model {model.name!r} has surface(s) {', '.join(missing)} that "
                              f"the JSBSim model {cond.aircraft!r} does not have (it has "
                              f"{', '.join(names)})")
    if tuple(model.states or ()) != ("V", "alpha", "theta", "q", "beta", "phi", "p", "r"):
        raise SimulationError(f"model {model.name!r} has states {model.states}; the "
                              "nonlinear engine needs from_jsbsim's V, alpha, theta, q, beta, "
                              "phi, p, r")
    return ses, [names.index(s) for s in model.surfaces]


def simulate_nonlinear(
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
    failure_mode: str = "stuck",
    engine: str = "jsbsim",
) -> SimulationResult:
    """Fly the JSBSim model behind ``model`` (see the module docstring).

    Parameters
    ----------
    model : Aircraft
        A model made by :func:`aeroftc.from_jsbsim` (or loaded from a file it wrote):
        its ``source`` names the JSBSim aircraft and condition, rebuilt and re-trimmed here.
    command, failed, H, t_final, dt, controller, x0, allocator, label
        As in :func:`aeroftc.simulate` (``x0``: initial increments from trim).
    failure_mode : {"stuck", "lost"}
        What a failed effector does (module docstring).
    engine : {"jsbsim"}
        The nonlinear engine (the only one today).

    Returns
    -------
    SimulationResult
        Increments from trim, in the model's units; ``label`` ends with ``(JSBSim)``.

    Raises
    ------
    SimulationError
        A model not built from JSBSim, an unknown engine or failure mode, the inputs
        :func:`aeroftc.simulate` refuses, or a flight that leaves JSBSim's envelope
        (non-finite state).
    """
    model = _check_model(model)
    for what, value, allowed in (("engine", engine, ENGINES),
                                 ("failure_mode", failure_mode, FAILURE_MODES)):
        if not isinstance(value, str):
            raise type_error(SimulationError)(f"{what} is {describe(value)}; expected a string "
                                              f"({', '.join(map(repr, allowed))})")
    if engine not in ENGINES:
        raise SimulationError(f"unknown simulation engine {engine!r}; expected 'linear' or "
                              f"{', '.join(map(repr, ENGINES))}")
    if failure_mode not in FAILURE_MODES:
        raise SimulationError(f"failure_mode is {failure_mode!r}; expected "
                              f"{' or '.join(map(repr, FAILURE_MODES))}")
    time, h = _time_grid(t_final, dt)
    sc = Scenario(command=command, failed=failed, law=H, controller=controller,
                  allocator=allocator, x0=x0, label=label)
    case = _resolve_case(model, sc, time)
    # _resolve_case leaves the command unevaluated (the linear engine evaluates it per chunk)
    # but always set (a Command, possibly empty)
    case.pilot = case.command.evaluate(time, model.surfaces)  # type: ignore[union-attr]  # always set there
    ses, cols = _session_for(model)
    try:
        raw = _fly(model, ses, cols, case, time, h, failure_mode)
    finally:
        ses.fdm = None  # free JSBSim's model
    case.label = f"{case.label} (JSBSim)"
    return _finish(model, case, raw, time, h)


def _fly(model: Aircraft, ses: _Session, cols: list[int], case: Any, time: np.ndarray,
         dt: float, failure_mode: str) -> dict[str, np.ndarray]:
    N, n, m = time.size, model.n_surfaces, model.n_states
    effs = [ses.effectors[j] for j in cols]
    lo, hi = (np.asarray(v, float) for v in model.limits_deg)
    rate = np.full(n, np.inf) if model.rate_limits_deg_s is None \
        else np.asarray(model.rate_limits_deg_s, float)
    tau = np.zeros(n) if model.time_constants_s is None \
        else np.asarray(model.time_constants_s, float).copy()
    engine = np.array([e.engine is not None for e in effs])
    tau[engine] = 0.0                        # JSBSim's engine model is the lag
    lag = tau > 0
    a = np.where(lag, np.exp(-dt / np.where(lag, tau, 1.0)), 0.0)
    a_mid = np.where(lag, np.exp(-dt / (2 * np.where(lag, tau, 1.0))), 0.0)
    step_room = np.where(lag, np.where(lag, rate, 1.0) * tau, rate * dt)  # no inf * 0
    limited = np.isfinite(step_room)
    f = case.failure.effectiveness
    lost = (f == 0) & (failure_mode == "lost")
    scale = np.array([e.scale for e in effs])
    trim = np.array([e.trim for e in effs])
    u_all = ses.trim_inputs()
    # feedback
    law: Controller | None = case.law
    if law is not None:
        ac, bc, cc, dc = law.discrete(dt)
        Mx, Md, E = _measure_maps(model, law)
        xc = np.zeros(ac.shape[0])
    H = case.H
    # the start: trim + x0
    x0 = np.asarray(case.x0, float)
    fdm = ses.fdm
    sub = max(1, math.ceil(dt / _MAX_SUBSTEP - 1e-9))
    with _quiet():
        ses.derivatives(ses.trim_state + x0 / UNITS, u_all)
        fdm.set_dt(dt / sub)
    pilot = case.pilot
    fb = np.zeros((N, n))
    closed = law is not None or case.allocator is not None
    # open loop: the demands do not depend on the flight, computed at once
    demand = np.zeros((N, n)) if closed else pilot @ H.T
    d_rows = None if closed else demand.tolist()
    # the step itself in plain Python on short lists (numpy calls on 7-vectors cost more
    # than JSBSim's own step); the same arithmetic as the linear engine's actuators
    lo_l, hi_l, room_l = lo.tolist(), hi.tolist(), step_room.tolist()
    lim_l, lag_l, a_l, am_l = limited.tolist(), lag.tolist(), a.tolist(), a_mid.tolist()
    f_l, lost_l, sc_l, tr_l = f.tolist(), lost.tolist(), scale.tolist(), trim.tolist()
    targets = [(e.offset, e.trim, False) if e.engine is None else (e.prop, 0.0, True)
               for e in effs]
    pm = fdm.get_property_manager()
    nodes = [pm.get_node(p_) for p_ in _STATE_PROPS]
    x_trim, units = ses.trim_state.tolist(), UNITS.tolist()
    X = [[0.0] * m for _ in range(N)]
    defl = [[0.0] * n for _ in range(N)]
    hits = [[False] * n for _ in range(N)]
    delta = [0.0] * n                       # actuator positions (lagged ones)
    w_prev = [0.0] * n
    tol, isfinite, rng = _RATE_TOL, math.isfinite, range(n)
    with _quiet() as text:
        for k in range(N):
            xs = [(nd.get_double_value() - x0_) * u_ for nd, x0_, u_ in
                  zip(nodes, x_trim, units, strict=True)]
            if not isfinite(sum(xs)):
                raise SimulationError(f"the JSBSim flight of {model.name!r} left the model's "
                                      f"envelope at t = {time[k]:g} s (non-finite state)")
            X[k] = xs
            if closed:
                u = pilot[k].copy()
                if law is not None:
                    x = np.array(xs)
                    pos_now = np.array([delta[j] if lag_l[j] else w_prev[j] for j in rng])
                    y = Mx @ x + Md @ (pos_now * f)
                    ufb = -(E @ (cc @ xc + dc @ y))
                    xc = ac @ xc + bc @ y
                    fb[k] = ufb
                    u = u + ufb
                dv = _allocate(case, u, n) if case.allocator is not None else H @ u
                demand[k] = dv
                d_k = dv.tolist()
            else:
                d_k = d_rows[k]  # type: ignore[index]  # a list when not closed
            last = k == N - 1
            row, hrow = defl[k], hits[k]
            for j in rng:
                w = min(max(d_k[j], lo_l[j]), hi_l[j])
                if lim_l[j]:
                    ref = delta[j] if lag_l[j] else w_prev[j]
                    w2 = min(max(w, ref - room_l[j]), ref + room_l[j])
                    hrow[j] = abs(w2 - w) > tol * (1.0 + abs(w))
                    w = w2
                if lag_l[j]:
                    row[j] = delta[j]
                    held = w + (delta[j] - w) * am_l[j]   # the lagged position at mid-step
                    delta[j] = a_l[j] * delta[j] + (1.0 - a_l[j]) * w
                else:
                    row[j] = held = delta[j] = w
                w_prev[j] = w
                if last:
                    continue
                prop, trim_j, is_engine = targets[j]
                pos = 0.0 if lost_l[j] else tr_l[j] + held * f_l[j] / sc_l[j]
                if is_engine:
                    fdm[prop] = min(max(pos, 0.0), 1.0)
                else:
                    fdm[prop] = pos - trim_j
            if last:
                break
            for _ in range(sub):
                fdm.run()
    del text
    return {"x": np.array(X), "pilot": pilot, "fb": fb, "demand": demand,
            "defl": np.array(defl), "rate_hit": np.array(hits, dtype=bool)}
