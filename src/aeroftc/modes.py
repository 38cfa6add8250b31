"""The classical rigid-body modes of an aircraft, identified from the eigenvectors of A.

Short period, phugoid, Dutch roll, roll subsidence and spiral, each with its eigenvalue,
natural frequency, damping ratio and time constant.  The identification looks at *what
moves* in each eigenvector, never at the eigenvalue's position in a list or its size:

* an eigenvector is **longitudinal** when its longitudinal part (``V``, ``alpha``,
  ``theta``, ``q``) outweighs its lateral part (``beta``, ``phi``, ``p``, ``r``), with
  ``V`` compared as ``ΔV/V0`` in degrees so that all entries are angles;
* of the oscillatory longitudinal modes, the **short period** is the one with the largest
  share of ``alpha`` against ``ΔV/V0`` (an angle-of-attack and pitch-rate motion at nearly
  constant speed; its ``alpha`` share must exceed its speed share), the **phugoid** the one
  with the largest share of speed (a speed-and-pitch exchange at nearly constant ``alpha``;
  speed share at least its ``alpha`` share) — so an overdamped short period (two real roots,
  named ``"longitudinal"``) does not turn the phugoid into a "short period";
* of the lateral modes, the **Dutch roll** is the oscillatory one with the largest share
  of ``beta``; of the real ones the **roll subsidence** has the largest share of roll rate
  ``p`` against yaw rate ``r`` and the **spiral** the smallest (a slow bank-and-turn).

Works on any :class:`~aeroftc.Aircraft` whose states include ``V, alpha, theta, q, beta,
phi, p, r`` (those of :func:`aeroftc.from_jsbsim`), angles in deg.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._results import result
from ._validation import real_number
from .errors import ModelError
from .model import Aircraft

__all__ = ["Mode", "ModeTable", "flight_modes", "MODE_NAMES"]

#: The five classical modes, in the order of the table.
MODE_NAMES = ("short period", "phugoid", "Dutch roll", "roll subsidence", "spiral")

_LON = ("V", "alpha", "theta", "q")
_LAT = ("beta", "phi", "p", "r")


def _fin(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@result
@dataclass(frozen=True)
class Mode:
    """One mode.

    Attributes
    ----------
    name : str
        One of :data:`MODE_NAMES`, or ``"longitudinal"``/``"lateral"`` for a mode that
        fits none of them (e.g. a short period split into two real roots).
    eigenvalue : complex
        The eigenvalue (upper half-plane for an oscillatory pair), rad/s.
    frequency_rad_s : float
        Natural frequency ``|λ|``.
    damping : float
        Damping ratio ``-Re λ / |λ|`` (1 for a stable real root, −1 for an unstable one).
    time_constant_s : float
        ``-1 / Re λ`` (negative: the mode diverges, ``|τ|`` is its e-folding time;
        inf for a root at 0).
    period_s : float
        ``2π / Im λ`` for an oscillatory mode, inf for a real one.
    shares : dict
        The eigenvector's magnitude per state, normalised to a largest entry of 1
        (``V`` as ``ΔV/V0`` in degrees).
    """

    name: str
    eigenvalue: complex
    frequency_rad_s: float
    damping: float
    time_constant_s: float
    period_s: float
    shares: dict[str, float]

    @property
    def oscillatory(self) -> bool:
        """The mode is a complex pair."""
        return self.eigenvalue.imag != 0

    @property
    def stable(self) -> bool:
        """``Re λ < 0``."""
        return self.eigenvalue.real < 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"name": self.name, "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
                "frequency_rad_s": self.frequency_rad_s, "damping": self.damping,
                "time_constant_s": _fin(self.time_constant_s), "period_s": _fin(self.period_s),
                "shares": dict(self.shares)}

    def __repr__(self) -> str:
        lam = self.eigenvalue
        z = f"{lam.real:.4g}{lam.imag:+.4g}j" if lam.imag else f"{lam.real:.4g}"
        return f"Mode({self.name!r}, λ={z}, ωn={self.frequency_rad_s:.3g}, ζ={self.damping:.3g})"


@result
@dataclass(frozen=True)
class ModeTable:
    """The modes of one model (see the module docstring for how they are named)."""

    model: str
    modes: tuple[Mode, ...]

    def __getitem__(self, name: str) -> Mode:
        for m in self.modes:
            if m.name == name:
                return m
        raise KeyError(f"no {name!r} mode in {self.model!r}; found "
                       f"{', '.join(m.name for m in self.modes)}")

    def get(self, name: str) -> Mode | None:
        """The mode called ``name``, or None."""
        return next((m for m in self.modes if m.name == name), None)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"model": self.model, "modes": [m.to_dict() for m in self.modes]}

    def rows(self) -> list[tuple[str, str, str, str, str]]:
        """Text rows: name, eigenvalue, ωn (rad/s), ζ, τ or period (s)."""
        out = []
        for m in self.modes:
            lam = m.eigenvalue
            ev = f"{lam.real:.4f} ± {abs(lam.imag):.4f}j" if lam.imag else f"{lam.real:.4f}"
            t = f"T = {m.period_s:.1f}" if m.oscillatory else f"τ = {m.time_constant_s:.2f}"
            out.append((m.name, ev, f"{m.frequency_rad_s:.4f}", f"{m.damping:.3f}", t))
        return out

    def __repr__(self) -> str:
        return f"ModeTable({self.model!r}: {', '.join(m.name for m in self.modes)})"


def flight_modes(model: Aircraft, *, trim_speed: float | None = None) -> ModeTable:
    """Identify the short period, phugoid, Dutch roll, roll and spiral modes of ``model``.

    Parameters
    ----------
    model : Aircraft
        States must include ``V, alpha, theta, q, beta, phi, p, r`` (angles in deg).
    trim_speed : float, optional
        Trim speed ``V0`` in the unit of ``V`` (to compare ``ΔV/V0`` with angles); read
        from a :func:`aeroftc.from_jsbsim` model's source when not given, else 1.

    Returns
    -------
    ModeTable

    Raises
    ------
    ModelError
        The model lacks one of the eight states.

    Examples
    --------
    >>> import aeroftc
    >>> t = aeroftc.flight_modes(aeroftc.from_jsbsim("737", altitude_ft=30000, mach=0.78))
    >>> [m.name for m in t.modes]
    ['short period', 'phugoid', 'Dutch roll', 'roll subsidence', 'spiral']
    >>> round(t["Dutch roll"].damping, 2)
    0.11
    """
    if not isinstance(model, Aircraft):
        raise ModelError(f"flight_modes takes an aeroftc.Aircraft; got {type(model).__name__}")
    missing = [s for s in _LON + _LAT if s not in model.states]
    if missing:
        raise ModelError(f"model {model.name!r} has no state(s) {', '.join(missing)}; the mode "
                         "table needs V, alpha, theta, q, beta, phi, p, r (as from_jsbsim "
                         "gives)")
    idx = [model.states.index(s) for s in _LON + _LAT]
    if trim_speed is None:
        trim_speed = _trim_speed(model)
    else:
        trim_speed = real_number(trim_speed, "trim_speed", error=ModelError, where="flight_modes")
        if not (trim_speed > 0 and math.isfinite((180.0 / math.pi) / trim_speed)):
            raise ModelError(f"flight_modes: trim_speed is {trim_speed:g}; expected the trim "
                             "airspeed, a positive number in the model's speed unit (or None: "
                             "from the model's JSBSim record)")
    A = model.A[np.ix_(idx, idx)]
    lam, vec = np.linalg.eig(A)
    w = np.ones(8)
    w[0] = (180.0 / math.pi) / trim_speed             # ΔV/V0 in deg
    cands = []
    used = np.zeros(lam.size, bool)
    for k in np.argsort(-lam.real):
        if used[k] or lam[k].imag < 0 and np.any(np.isclose(lam, lam[k].conjugate()) & ~used):
            continue
        used[k] = True
        if lam[k].imag > 0:                            # consume its conjugate
            j = np.flatnonzero(np.isclose(lam, lam[k].conjugate()) & ~used)
            if j.size:
                used[j[0]] = True
        v = np.abs(vec[:, k]) * w
        v = v / (v.max() or 1.0)
        cands.append((complex(lam[k]), v))
    lon = [c for c in cands if c[1][:4] @ c[1][:4] >= c[1][4:] @ c[1][4:]]
    # by identity: `in` would compare (eigenvalue, ndarray) tuples, which raises for two
    # exactly equal eigenvalues (one longitudinal, one lateral)
    lon_ids = {id(c) for c in lon}
    lat = [c for c in cands if id(c) not in lon_ids]
    names: dict[int, str] = {}

    def pick(group: list[tuple[complex, np.ndarray]], score: Any, name: str,
             want_osc: bool | None) -> None:
        pool = [c for c in group if id(c) not in names
                and (want_osc is None or (c[0].imag != 0) == want_osc)]
        if pool:
            names[id(max(pool, key=score))] = name

    eps = 1e-12
    # the short period must be an alpha motion (alpha share above ΔV/V0) and the phugoid a
    # speed motion: an overdamped short period (two real roots, the T-37 at 150 KCAS) leaves
    # the phugoid the only oscillatory longitudinal mode, and it is not a short period
    alpha_led = [c for c in lon if c[1][1] > c[1][0]]
    pick(alpha_led, lambda c: c[1][1] / (c[1][0] + eps), "short period", True)
    pick([c for c in lon if c[1][0] >= c[1][1]], lambda c: c[1][0] / (c[1][1] + eps),
         "phugoid", True)
    pick(lat, lambda c: c[1][4], "Dutch roll", True)
    pick(lat, lambda c: c[1][6] / (c[1][7] + eps), "roll subsidence", False)
    pick(lat, lambda c: c[1][7] / (c[1][6] + eps), "spiral", False)
    modes = []
    for c in cands:
        lam_k, v = c
        name = names.get(id(c), "longitudinal" if id(c) in lon_ids else "lateral")
        r = abs(lam_k)
        modes.append(Mode(
            name=name, eigenvalue=lam_k, frequency_rad_s=r,
            damping=-lam_k.real / r if r > 0 else 0.0,
            time_constant_s=-1.0 / lam_k.real if lam_k.real != 0 else math.inf,
            period_s=2 * math.pi / lam_k.imag if lam_k.imag else math.inf,
            shares={s: float(x) for s, x in zip(_LON + _LAT, v, strict=True)}))
    order = {n: i for i, n in enumerate(MODE_NAMES)}
    modes.sort(key=lambda m: order.get(m.name, len(order)))
    return ModeTable(model=model.name, modes=tuple(modes))


def _trim_speed(model: Aircraft) -> float:
    from .jsbsim_model import jsbsim_condition

    if jsbsim_condition(model) is not None:
        m = re.search(r"trim V ([0-9.]+) m/s", model.source)
        if m:
            return float(m.group(1))
    return 1.0
