"""The reconfigured aircraft in closed loop: a feedback controller around ``B_f H``.

Paper 1 reconfigures the control effectiveness (``B_f H ≈ B``, eq. 5) but never
closes the loop; paper 2 analyses loops but not failures.  Here a flight
controller (:class:`aeroftc.Controller`) — outputs of the aircraft to a few *channels* (e.g. rudder,
differential aileron, symmetric elevator), distributed to the pilot-command
channels of the surfaces by a fixed mixer ``G`` — is put around the aircraft
*through* the reconfiguration matrix ``H``:

    ẋ = A x + B_f δ,   δ = act(H G v),   y = C x,   v = −K(s) y      (a Loop)

where ``act`` are first-order surface actuators and a computing delay sits on
every controller channel.  Then for the healthy aircraft (``F = I``, ``H = I``), the
failed one without reconfiguration (``H = I``), the pseudo-inverse law
(``ξ = 0``, eq. 17), the selected approximate law and any ``ξ`` (eq. 28):
closed-loop poles, paper 2's loop-at-a-time margins, the disk margins and, on
request, the stability domain in the plane of two channel gains.

The controller shipped with aeroftc (:func:`airliner_controller`) is paper 2's lateral law of
:func:`aeroftc.lateral_example` (rudder from sideslip, ailerons from roll rate)
plus a pitch-attitude/pitch-rate damper on the elevators that stabilises the
printed model's slightly unstable phugoid (eigenvalues 0.013 ± 0.199j); its
gains are ours (paper 1 prints no control law).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ._results import result
from ._validation import describe, finite_matrix
from .controller import Controller
from .errors import LoopError, ReconfigurationError, type_error
from .failures import Failure, parse_failures
from .loop import LATERAL_DESIGN, Loop, lateral_example
from .lti import StateSpaceData, as_state_space
from .margins import DiskMargins, disk_margins
from .model import Aircraft
from .reconfiguration import Reconfiguration, reconfigure
from .stability import classify, closed_loop_poles

if TYPE_CHECKING:  # annotations of .plot only: matplotlib is imported on use
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "ReconfiguredCase",
    "ReconfiguredStudy",
    "airliner_controller",
    "closed_loop_check",
    "reconfigured_loop",
    "reconfigured_cases",
    "PITCH_DESIGN",
]

#: Pitch damper of :func:`airliner_controller` (ours): symmetric elevator
#: ``e = −(K_q ω_z + K_theta (α + θ) + K_V V)``; picked on a coarse grid
#: (K_q ∈ {−0.5, −1, −2, −4}, K_theta ∈ {−0.5, −1, −2, −5}, K_V ∈ {0, 0.05, 0.1, 0.2})
#: for a large elevator-loop disk margin (1.59) with the slowest closed-loop mode at
#: −0.14 1/s, so that the lateral loops, not this damper, set the multiloop margin.
PITCH_DESIGN: dict[str, float] = {"K_q": -2.0, "K_theta": -1.0, "K_V": 0.0}


def airliner_controller(model: Aircraft | None = None, *,
                        pitch_surface: str = "elevator") -> Controller:
    """Paper 2's lateral law plus a pitch damper, for paper 1's airliner.

    ``pitch_surface="stabilizer"`` sends the pitch damper's command to the
    stabilizer channel instead of the two elevators, scaled by the ratio of
    their pitch-moment effectiveness (row ``omega_z`` of B) so that the healthy
    pitch loop has the same moment gain; then a stabilizer failure cuts the
    damper unless the reconfiguration moves the stabilizer channel elsewhere
    (paper 1's Fig. 2 scenario, with the loop closed).

    Channels ``("rudder", "aileron", "elevator")``: the rudder command goes to
    the rudder channel, the aileron command differentially to the ailerons
    (``+v`` left, ``−v`` right, as :func:`aeroftc.lateral_example`), the
    elevator command to both elevators.  The lateral part is the controller of
    :func:`aeroftc.lateral_example` (reading ``β, ω_y, ω_x, γ``); the pitch part
    is :data:`PITCH_DESIGN`.  Actuators and delay from
    :data:`aeroftc.loop.LATERAL_DESIGN`.

    Examples
    --------
    >>> ctl = airliner_controller()
    >>> ctl.channels, ctl.mixer.shape
    (('rudder', 'aileron', 'elevator'), (8, 3))
    """
    from .model import airliner

    if model is not None and not isinstance(model, Aircraft):
        raise type_error(LoopError)(f"model is {describe(model)} ({type(model).__name__}); "
                                    "expected an aeroftc.Aircraft (or None for the airliner)")
    if not isinstance(pitch_surface, str):
        raise type_error(LoopError)(f"pitch_surface is {describe(pitch_surface)}; expected a "
                                    "surface name (a string), e.g. 'elevator'")
    ac = airliner() if model is None else model
    Kl = lateral_example().controller                     # reads [beta, omega_y, omega_x, gamma]
    outs = ("beta", "omega_y", "omega_x", "gamma", "V", "alpha", "theta", "omega_z")
    for o in outs:
        if o not in ac.outputs:
            raise LoopError(f"airliner_controller reads the output {o!r}, which model {ac.name!r} "
                            f"does not have (outputs: {', '.join(ac.outputs)})")
    nk = Kl.n_states
    Ck = np.zeros((3, nk))
    Ck[:2] = Kl.C
    Bk = np.zeros((nk, len(outs)))
    Bk[:, :4] = Kl.B
    Dk = np.zeros((3, len(outs)))
    Dk[:2, :4] = Kl.D
    Dk[2, 4] = PITCH_DESIGN["K_V"]
    Dk[2, 5] = Dk[2, 6] = PITCH_DESIGN["K_theta"]
    Dk[2, 7] = PITCH_DESIGN["K_q"]
    K = StateSpaceData(Kl.A, Bk, Ck, Dk)
    su = list(ac.surfaces)
    G = np.zeros((ac.n_surfaces, 3))
    try:
        G[su.index("rudder"), 0] = 1.0
        G[su.index("aileron_left"), 1] = 1.0
        G[su.index("aileron_right"), 1] = -1.0
        if pitch_surface == "elevator":
            G[su.index("elevator_left"), 2] = 1.0
            G[su.index("elevator_right"), 2] = 1.0
        elif pitch_surface == "stabilizer":
            q = ac.state_index("omega_z") if "omega_z" in ac.states else None
            el = ac.B[q, su.index("elevator_left")] + ac.B[q, su.index("elevator_right")] \
                if q is not None else 0.0
            st = ac.B[q, su.index("stabilizer")] if q is not None else 0.0
            if st == 0 or el == 0:
                raise LoopError("pitch_surface='stabilizer' needs a state omega_z on which both "
                                "the elevators and the stabilizer act")
            G[su.index("stabilizer"), 2] = el / st
        else:
            raise LoopError(f"pitch_surface is {pitch_surface!r}; expected 'elevator' or "
                            "'stabilizer'")
    except ValueError:
        raise LoopError(f"airliner_controller needs the surfaces rudder, aileron_left/right, "
                        f"elevator_left/right (and stabilizer for pitch_surface='stabilizer'); "
                        f"model {ac.name!r} has {', '.join(su)}") from None
    return Controller(K=K, measure=outs, mixer=G,
                      channels=("rudder", "aileron", "elevator"),
                      delay_s=LATERAL_DESIGN["computing_delay_s"],
                      actuator_time_constant_s=LATERAL_DESIGN["actuator_time_constant_s"],
                      name="paper 2 lateral law + pitch damper"
                           + ("" if pitch_surface == "elevator" else " on the stabilizer"))


def reconfigured_loop(model: Aircraft, controller: Controller, H: object = None, *,
                      failed: object = None) -> Loop:
    """The aircraft with failure ``failed`` and reconfiguration ``H``, closed by ``controller``.

    Plant (input: the controller channels ``v``; output: the outputs it reads)::

        ẋ = A x + B F δ,   T δ̇ = −δ + H G v   (δ = H G v if T = 0),   y = C x + D F δ

    with ``G`` the controller's mixer (without one: the selection of the surfaces
    its channels name).  The loop is continuous (``K`` as given, the computing delay
    ``delay_s`` on every channel, first-order actuators).  ``H`` defaults to the identity (no
    reconfiguration); rows of surfaces that are gone are sent nothing either way.

    Parameters
    ----------
    model : Aircraft
    controller : Controller
    H : array_like, shape (n, n), optional
        Reconfiguration matrix (e.g. ``reconfigure(...).selected.H``).
    failed : failure specification, optional
        As :func:`aeroftc.parse_failures` (names, indices, mapping or an
        effectiveness vector).

    Returns
    -------
    Loop
        Channels = the controller channels, with its computing delay.

    Examples
    --------
    >>> import aeroftc
    >>> ac = aeroftc.airliner()
    >>> loop = reconfigured_loop(ac, airliner_controller(ac))
    >>> loop.channel_names
    ('rudder', 'aileron', 'elevator')
    >>> bool(aeroftc.closed_loop_poles(loop).real.max() < 0)
    True
    """
    if not isinstance(model, Aircraft):
        raise LoopError(f"model must be an aeroftc Aircraft; got {type(model).__name__}")
    if not isinstance(controller, Controller):
        raise LoopError(f"controller must be an aeroftc Controller (see "
                        f"aeroftc.airliner_controller); got {type(controller).__name__}")
    law = controller
    n, m = model.n_surfaces, model.n_states
    mixer = law.surface_matrix(tuple(model.surfaces), error=LoopError)
    f = parse_failures(failed, model.surfaces).effectiveness if failed is not None else np.ones(n)
    Hm = np.eye(n) if H is None else finite_matrix(H, "H", error=ReconfigurationError,
                                                   shape=(n, n))
    Hm = np.where((f == 0)[:, None], 0.0, Hm)
    rows = []
    for o in law.measure:
        if o not in model.outputs:
            raise LoopError(f"the controller reads output {o!r}; model {model.name!r} has "
                            f"{', '.join(model.outputs)}")
        rows.append(list(model.outputs).index(o))
    C = model.C[rows]
    D = model.D[rows] * f[None, :]
    Bf = model.B * f[None, :]
    HG = Hm @ mixer                                           # (n, q)
    q = HG.shape[1]
    tau = (np.asarray(model.time_constants_s, dtype=float) if model.time_constants_s is not None
           else np.full(n, law.actuator_time_constant_s))
    lag = tau > 0
    na = int(lag.sum())
    # states: x (m), then the lagged surfaces; ideal surfaces follow the command directly
    A = np.zeros((m + na, m + na))
    Bp = np.zeros((m + na, q))
    A[:m, :m] = model.A
    idx = np.flatnonzero(lag)
    A[:m, m:] = Bf[:, idx]
    A[m:, m:] = np.diag(-1.0 / tau[idx])
    Bp[m:] = HG[idx] / tau[idx, None]
    ideal = np.flatnonzero(~lag)
    Bp[:m] += Bf[:, ideal] @ HG[ideal]
    Cp = np.zeros((len(rows), m + na))
    Cp[:, :m] = C
    Cp[:, m:] = D[:, idx]
    Dp = D[:, ideal] @ HG[ideal]
    P = StateSpaceData(A, Bp, Cp, Dp)
    K = as_state_space(law.K, name="controller")
    return Loop(P, K, delay=law.delay_s, names=law.channels,
                output_names=law.measure, name=f"{model.name} with {law.name}")


@result
@dataclass(frozen=True, eq=False)
class ReconfiguredCase:
    """One closed loop of a :class:`ReconfiguredStudy`.

    Attributes
    ----------
    label : str
        ``"healthy"``, ``"failed, no reconfiguration"``, ``"pseudo-inverse"``,
        ``"selected"`` or ``"xi=k"``.
    xi : int or None
        The law of paper 1's family (None: healthy / not reconfigured).
    H : ndarray
    mu, eps : float
        Power and error of ``H`` (``nan`` for the healthy case; ``H = I`` has
        ``μ = 0`` and ``ε = ‖ΔB‖_F``).
    loop : Loop
    poles : ndarray
        Closed-loop poles (delays by Padé, order 8).
    stable : bool
        ``verdict == "stable"``: a marginal closed loop is not stable.
    spectral_abscissa : float
        Largest real part of the closed-loop poles.
    disk : DiskMargins or None
        Input disk margins (None when not requested).
    loop_margins : object or None
        :func:`aeroftc.stability.loop_margins` result (paper 2's method 2).
    region : object or None
        :func:`aeroftc.regions.stability_region` result, when requested.
    verdict : str
        The shared classification of the closed-loop poles: ``"stable"``,
        ``"marginal"`` (a pole within ``1e-9·max(1, max|p|)`` of the axis) or ``"unstable"``.
    """

    label: str
    xi: int | None
    H: np.ndarray
    mu: float
    eps: float
    loop: Loop
    poles: np.ndarray
    stable: bool
    spectral_abscissa: float
    disk: DiskMargins | None = None
    loop_margins: Any = None
    region: Any = None
    verdict: str = ""

    def row(self) -> dict[str, Any]:
        """A flat summary (table / JSON)."""
        out: dict[str, Any] = {"case": self.label, "xi": self.xi, "mu": self.mu,
                               "eps": self.eps, "stable": self.stable,
                               "verdict": self.verdict,
                               "spectral_abscissa": self.spectral_abscissa}
        if self.disk is not None:
            out["disk_margin"] = self.disk.multiloop.alpha
            out["disk_margin_upper"] = self.disk.multiloop.alpha_upper
            out["disk_gain_range"] = list(self.disk.multiloop.gain_range)
            out["disk_phase_margin_deg"] = self.disk.multiloop.phase_margin_deg
            out["disk_frequency"] = self.disk.multiloop.frequency
            for d in self.disk.loop_at_a_time:
                out[f"disk_margin_{d.channels[0]}"] = d.alpha
        if self.loop_margins is not None:
            for c in self.loop_margins.channels:
                out[f"gain_margin_{c.name}"] = c.gain_margin
                out[f"phase_margin_deg_{c.name}"] = c.phase_margin_deg
        return out


def closed_loop_check(controller: Controller) -> Callable[[Aircraft, np.ndarray, np.ndarray],
                                                           tuple[bool, float]]:
    """The closed-loop check of :func:`aeroftc.coverage` ``(controller=)`` and the envelope sweeps.

    Returns ``check(model, H, effectiveness) -> (stable, disk_margin)``: the
    reconfigured aircraft :func:`reconfigured_loop` ``(model, controller, H,
    failed=effectiveness)`` closed by ``controller``, its nominal stability and its
    multiloop input disk margin ``α`` (:func:`aeroftc.disk_margins`).

    Examples
    --------
    >>> import aeroftc
    >>> check = closed_loop_check(airliner_controller())
    >>> cov = aeroftc.coverage(aeroftc.airliner(), 1, closed_loop=check)  # doctest: +SKIP
    >>> # the same as aeroftc.coverage(aeroftc.airliner(), 1, controller=airliner_controller())
    """
    if not isinstance(controller, Controller):
        raise LoopError(f"controller must be an aeroftc Controller (see "
                        f"aeroftc.airliner_controller); got {type(controller).__name__}")

    def check(model: Aircraft, H: np.ndarray, effectiveness: np.ndarray) -> tuple[bool, float]:
        dm = disk_margins(reconfigured_loop(model, controller, H, failed=effectiveness))
        return dm.stable, float(dm.multiloop.alpha)

    return check


@result
@dataclass(frozen=True, eq=False)
class ReconfiguredStudy:
    """Result of :func:`reconfigured_cases`: one failure, several laws, closed loops.

    ``controller`` is the name of the feedback controller; the laws are paper 1's ``H``.
    """

    model: str
    failed: tuple[str, ...]
    controller: str
    reconfiguration: Reconfiguration
    cases: tuple[ReconfiguredCase, ...] = field(default=())

    def case(self, label: str) -> ReconfiguredCase:
        """The case with this label."""
        for c in self.cases:
            if c.label == label:
                return c
        raise KeyError(f"no case {label!r}; cases: {[c.label for c in self.cases]}")

    def rows(self) -> list[dict[str, Any]]:
        """One summary row per case."""
        return [c.row() for c in self.cases]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (non-finite numbers left for the caller to clean)."""
        return {"model": self.model, "failed": list(self.failed), "controller": self.controller,
                "selected_xi": None if self.reconfiguration.selected is None
                else self.reconfiguration.selected.xi,
                "cases": self.rows()}

    def plot(self, ax: Axes | None = None, **kw: Any) -> Figure:
        """Disk margins of each closed loop of the study.

        Calls :func:`aeroftc.plots.plot_reconfigured` on this result and returns its ``Figure``.
        ``ax``: a matplotlib Axes to draw on (default: a new figure); ``kw`` go to the
        function.  matplotlib is imported only here: computing never needs it.
        """
        from .plots import plot_reconfigured

        return plot_reconfigured(self, ax=ax, **kw)


def _analyse(label: str, xi: int | None, H: np.ndarray, mu: float, eps: float, loop: Loop,
             margins: bool, loop_margins: bool, region: dict[str, Any] | None,
             ) -> ReconfiguredCase:
    poles = closed_loop_poles(loop)
    sa = float(poles.real.max()) if poles.size else -math.inf
    # the shared rule (aeroftc.stability.classify): a pole within 1e-9·max(1, max|p|) of the
    # axis (e.g. an integrator left without control authority) is marginal, not stable
    verdict = classify(loop, "poles").verdict
    stable = verdict == "stable"
    dm = disk_margins(loop) if margins else None
    lm = None
    if loop_margins:
        from .stability import loop_margins as _lm

        lm = _lm(loop)
    reg = None
    if region is not None:
        from .regions import stability_region

        reg = stability_region(loop, **region)
    return ReconfiguredCase(label=label, xi=xi, H=H, mu=mu, eps=eps, loop=loop, poles=poles,
                            stable=stable, spectral_abscissa=sa, disk=dm, loop_margins=lm,
                            region=reg, verdict=verdict)


def reconfigured_cases(
    model: Aircraft,
    failed: object,
    controller: Controller | None = None,
    *,
    xis: Sequence[int] | str | None = None,
    margins: bool = True,
    loop_margins: bool = False,
    region: dict[str, Any] | None = None,
    mu_max: float | None = None,
    eps_max: float | None = None,
) -> ReconfiguredStudy:
    """Closed-loop stability and margins of the aircraft under paper 1's laws.

    Cases, in order: ``healthy``; ``failed, no reconfiguration`` (``H = I``);
    ``pseudo-inverse`` (``ξ = 0``); ``selected`` (paper 1's rule, when
    compensable); and ``xi=k`` for each ``k`` in ``xis`` (``"all"``: every
    distinct step).

    Parameters
    ----------
    model : Aircraft
    failed : failure specification
    controller : Controller, optional
        The feedback; default :func:`airliner_controller`.
    xis : sequence of int or "all", optional
    margins : bool
        Compute the input disk margins of every case (default True).
    loop_margins : bool
        Also paper 2's loop-at-a-time classical margins (slower).
    region : dict, optional
        Keyword arguments of :func:`aeroftc.stability_region` (e.g.
        ``{"channels": ("rudder", "aileron"), "k1": (0, 3), "k2": (0, 3)}``) to
        compute the stability domain of every case.
    mu_max, eps_max : float, optional
        Passed to :func:`aeroftc.reconfigure`.

    Returns
    -------
    ReconfiguredStudy
    """
    if not isinstance(model, Aircraft):
        raise type_error(LoopError)(f"model is {describe(model)} ({type(model).__name__}); "
                                    "expected an aeroftc.Aircraft")
    if controller is not None and not isinstance(controller, Controller):
        raise type_error(LoopError)(f"controller is {describe(controller)} "
                                    f"({type(controller).__name__}); expected an "
                                    "aeroftc.Controller (e.g. aeroftc.airliner_controller(model)) "
                                    "or None")
    for flag, value in (("margins", margins), ("loop_margins", loop_margins)):
        if not isinstance(value, bool | np.bool_):
            raise type_error(LoopError)(f"{flag} is {describe(value)}; expected True or False")
    if region is not None and not isinstance(region, dict):
        raise type_error(LoopError)(f"region is {describe(region)}; expected None or a dict of "
                                    "stability_region keyword arguments, e.g. {'k1': (0, 3)}")
    if region is not None:
        from .regions import stability_region

        known = set(inspect.signature(stability_region).parameters) - {"loop"}
        unknown = sorted(str(k) for k in region if k not in known)
        if unknown:
            raise LoopError(f"region has the key(s) {', '.join(map(repr, unknown))}, which "
                            f"stability_region does not take; expected some of "
                            f"{', '.join(sorted(known))}")
    if xis is not None and not (isinstance(xis, str) and xis == "all"):
        if isinstance(xis, np.ndarray):
            xis = xis.tolist()
        if isinstance(xis, str | bytes | dict) or not isinstance(xis, Sequence) or not all(
                isinstance(x, int | np.integer) and not isinstance(x, bool) for x in xis):
            raise type_error(LoopError)(f"xis is {describe(xis)}; expected None, 'all' or a "
                                        "list of integers ξ (numbers of retained surfaces)")
    law = airliner_controller(model) if controller is None else controller
    rec = reconfigure(model, failed, mu_max=mu_max, eps_max=eps_max)
    n = model.n_surfaces
    dB = float(np.linalg.norm(rec.B - rec.B_f))
    cases: list[tuple[str, int | None, np.ndarray, float, float, Failure | None]] = [
             ("healthy", None, np.eye(n), math.nan, math.nan, None),
             ("failed, no reconfiguration", None, np.eye(n), 0.0, dB, rec.failure)]
    steps = [("pseudo-inverse", rec.steps[0])]
    if rec.selected is not None:
        steps.append(("selected", rec.selected))
    if xis is not None:
        chosen = [s.xi for s in rec.distinct_steps()] if isinstance(xis, str) and xis == "all" \
            else [int(x) for x in xis]
        for x in chosen:
            steps.append((f"xi={x}", rec.step(x)))
    for label, st in steps:
        cases.append((label, st.xi, st.H, st.mu, st.eps, rec.failure))
    out = []
    done: dict[int, ReconfiguredCase] = {}      # a law of the family is analysed once
    for label, xi, H, mu, eps, fl in cases:
        if xi is not None and xi in done:
            out.append(replace(done[xi], label=label))
            continue
        loop = reconfigured_loop(model, law, H, failed=fl)
        out.append(_analyse(label, xi, H, mu, eps, loop, margins, loop_margins, region))
        if xi is not None:
            done[xi] = out[-1]
    return ReconfiguredStudy(model=model.name, failed=rec.failed, controller=law.name,
                             reconfiguration=rec, cases=tuple(out))
