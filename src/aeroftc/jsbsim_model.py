"""Linear models of real aircraft from JSBSim: trim, per-effector linearisation, limits.

:func:`from_jsbsim` loads a JSBSim aircraft (one of the package's own, about 60, or
one from a user's aircraft directory), trims it with JSBSim's full trim at a flight
condition and linearises it by central differences into the :class:`~aeroftc.Aircraft`
record every aeroftc function takes.

How the model is built
----------------------
* **A generated copy of the aircraft folder** (in a temporary directory; JSBSim itself
  is not patched).  Its ``<flight_control>`` keeps the file's own components, except that
  the component writing each effector position that the aerodynamics reads (for the 737
  ``fcs/elevator-pos-rad``, ``fcs/left-aileron-pos-rad``, ``fcs/rudder-pos-rad``,
  ``fcs/speedbrake-pos-norm``, ``fcs/spoiler-pos-norm``) now writes a private property,
  and a new summer writes the position: *that property + an aeroftc offset*, clipped to
  the effector's original range.  The offsets are the linear model's inputs (and the
  nonlinear engine's, :mod:`aeroftc.nonlinear`).  Socket ``<input>``/``<output>``
  elements are dropped, so no port is opened.
* **Bare airframe** (default, ``augmented=False``): in the chains that lead to an
  effector, every summer input that does not come from a pilot or trim command (the
  737's yaw damper on ``velocities/r-aero-rad_sec``, the MD-11's on ``aero/beta-rad``)
  is removed, so the surfaces move only with the commands, JSBSim's trim commands and
  the offsets.  **Augmented** (``augmented=True``) keeps the file's feedback, so ``A``
  includes it.
* **Trim**: ``do_trim(1)`` (JSBSim's full trim) at ``altitude_ft`` and ``mach`` or
  ``kcas`` with flight-path angle ``gamma_deg``; the engines are started first.
* **Linearisation**: central differences of the state derivatives, the state set and the
  forces recomputed by ``run_ic`` with integration suspended (no time passes: the
  derivatives are those of the equations of motion at the perturbed point).  Steps
  :data:`STEPS`: 0.5 ft/s in speed, 1e-3 rad in angles, 1e-3 rad/s in rates, 1e-3 of
  a surface's own unit (rad or normalised) and 1e-3 of throttle travel; halving them
  changes no entry of A or B by more than 1e-5 of its column scale
  (``tests/test_jsbsim.py``), and A and the elevator, aileron, rudder and throttle
  columns equal JSBSim's own ``FGLinearization`` (same tests).

Units
-----
States ``V`` (true airspeed, **m/s**), ``alpha``, ``theta``, ``beta``, ``phi`` (deg),
``q``, ``p``, ``r`` (deg/s), outputs = states; all as increments from the trim point.
Surface effectors in **deg** (positions in rad in JSBSim) or, for effectors JSBSim
describes by a normalised position (speedbrake, spoilers), in **percent** of travel;
throttles ``throttle_0 …`` (JSBSim's engine index) in **percent** of throttle travel.
Limits are the travel left around trim: a throttle trimmed at 94 % has ``[-94, +6]``.
Rate limits come from the file's ``kinematic`` traverse times and actuator
``rate_limit`` (inf where there is none), actuator time constants from actuator
``lag`` (``1/lag``); the throttles' time constant is the engine's spool time constant,
measured from a 2 % throttle step on the nonlinear model (time to 63 % of the thrust
change).

The ``source`` of the returned model ends with ``aeroftc.jsbsim={json}`` recording the
aircraft and the condition (:func:`jsbsim_condition` reads it back), so a model saved with
:func:`aeroftc.save_model` still knows which JSBSim model to fly
(``simulate(..., engine="jsbsim")``).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._results import result
from ._validation import bad_number, path_argument
from .errors import ModelError, type_error
from .model import Aircraft

if TYPE_CHECKING:
    import xml.etree.ElementTree as ET

__all__ = ["from_jsbsim", "jsbsim_condition", "JSBSimCondition", "effector_units", "STATES",
           "STEPS"]

#: The state names of a JSBSim model (increments from trim; units in the module docstring).
STATES = ("V", "alpha", "theta", "q", "beta", "phi", "p", "r")

#: Central-difference steps, in JSBSim's units: V ft/s, angles rad, rates rad/s,
#: surface offsets in the effector's own unit (rad or normalised), throttle (0..1).
STEPS = {"V": 0.5, "angle": 1e-3, "rate": 1e-3, "surface": 1e-3, "throttle": 1e-3}

_FT = 0.3048
_DEG = 180.0 / math.pi
_MARK = "aeroftc.jsbsim="

#: Pilot and trim commands: the only inputs a bare-airframe chain keeps.
_COMMANDS = re.compile(r"^-?(fcs/(elevator|aileron|rudder|pitch-trim|roll-trim|yaw-trim|"
                       r"speedbrake|spoiler|flap|steer|throttle|mixture)-cmd-norm(\[\d+\])?|"
                       r"gear/gear-cmd-norm)$")
_COMPONENT_TAGS = {"summer", "pure_gain", "scheduled_gain", "aerosurface_scale", "kinematic",
                   "actuator", "lag_filter", "lead_lag_filter", "washout_filter",
                   "second_order_filter", "integrator", "deadband", "switch", "fcs_function",
                   "pid", "sensor", "accelerometer", "gyro", "magnetometer", "distributor",
                   "linear_actuator", "angle", "waypoint_heading", "waypoint_distance"}
#: A surface position property (what an aerodynamics table reads as a deflection).
_SURFACE_POSITION = re.compile(r"-pos-(rad|deg|norm)(\[\d+\])?$")
_NOT_EFFECTORS = re.compile(r"(flap|gear|steer|mag-|wing-sweep|hook|tailhook|wingfold)")


# ---------------------------------------------------------------------------
# JSBSim console output
# ---------------------------------------------------------------------------
_LOGGER_CLASS: Any = None


def _collector(jsbsim: Any) -> Any:
    """An ``FGLogger`` that keeps JSBSim's log records in a list (built once)."""
    global _LOGGER_CLASS
    if _LOGGER_CLASS is None:
        class _Collect(jsbsim.FGLogger):
            def __init__(self) -> None:
                super().__init__()
                self.parts: list[str] = []

            def set_level(self, level: Any) -> None:
                self.parts.append("\n")

            def file_location(self, filename: str, line: int) -> None:
                pass

            def message(self, message: str) -> None:
                self.parts.append(message)

            def format(self, format: Any) -> None:  # noqa: A002 - JSBSim's name
                pass

            def flush(self) -> None:
                self.parts.append("\n")

        _LOGGER_CLASS = _Collect
    return _LOGGER_CLASS()


@contextlib.contextmanager
def _quiet() -> Iterator[list[str]]:
    """Keep JSBSim's console output away from the user's terminal; yield a list that
    receives its text when the block ends.

    JSBSim 1.3 routes its messages (banner, trim reports) through a logger, which is
    replaced by a collecting one for the block; anything the C++ code writes directly
    (socket messages) goes to file descriptors 1 and 2, sent to a temporary file meanwhile
    (Python's ``sys.stdout`` redirection would not catch it).
    """
    out: list[str] = []
    jsbsim = sys.modules.get("jsbsim")
    prev = logger = None
    if jsbsim is not None and hasattr(jsbsim, "set_logger"):
        prev = jsbsim.get_logger()
        logger = _collector(jsbsim)
        jsbsim.set_logger(logger)
    for s in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            s.flush()
    try:
        saved: tuple[int, int] | None = (os.dup(1), os.dup(2))
    except OSError:                     # no real descriptors (embedded): nothing to hide
        saved = None
    import ctypes

    libc = None
    with contextlib.suppress(Exception):
        libc = ctypes.CDLL(None)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        if saved is not None:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            if libc is not None:
                with contextlib.suppress(Exception):
                    libc.fflush(None)
            if saved is not None:
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
                os.close(saved[0])
                os.close(saved[1])
            if jsbsim is not None and logger is not None:
                jsbsim.set_logger(prev)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
            if logger is not None:
                text = "".join(logger.parts) + "\n" + text
            out.append(text)


def _reported(text: str) -> str:
    """The informative lines of JSBSim's console text (no banner, no blank lines)."""
    keep = []
    for line in text.splitlines():
        s = re.sub(r"\x1b\[[0-9;]*m", "", line).strip()
        if not s or s.startswith(("JSBSim", "[JSBSim", "Copyright", "JSBSim startup")):
            continue
        if "Flight Dynamics Model" in s:
            continue
        keep.append(s)
    return "; ".join(dict.fromkeys(keep))[:400]


def _jsbsim() -> Any:
    try:
        import jsbsim
    except ImportError:
        raise ModelError("JSBSim models need the jsbsim package; install it with "
                         "`pip install jsbsim`") from None
    return jsbsim


# ---------------------------------------------------------------------------
# the condition
# ---------------------------------------------------------------------------
@result
@dataclass(frozen=True)
class JSBSimCondition:
    """What a JSBSim model was built from (recorded in ``Aircraft.source``)."""

    aircraft: str
    altitude_ft: float
    mach: float | None = None
    kcas: float | None = None
    gamma_deg: float = 0.0
    flaps: float | None = None
    effectors: tuple[str, ...] | None = None
    augmented: bool = False
    aircraft_dir: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"aircraft": self.aircraft, "altitude_ft": self.altitude_ft, "mach": self.mach,
                "kcas": self.kcas, "gamma_deg": self.gamma_deg, "flaps": self.flaps,
                "effectors": None if self.effectors is None else list(self.effectors),
                "augmented": self.augmented, "aircraft_dir": self.aircraft_dir}

    def text(self) -> str:
        """``737, 30000 ft, M0.780`` (the readable condition)."""
        speed = f"M{self.mach:.3f}" if self.mach is not None else f"{self.kcas:g} KCAS"
        s = f"{self.aircraft}, {self.altitude_ft:g} ft, {speed}"
        if self.gamma_deg:
            s += f", gamma {self.gamma_deg:g} deg"
        if self.flaps:
            s += f", flaps {self.flaps:g}"
        return s


def jsbsim_condition(model: Aircraft) -> JSBSimCondition | None:
    """The JSBSim aircraft and condition a model was built from, or None.

    Read from the ``aeroftc.jsbsim={...}`` record at the end of ``model.source``
    (written by :func:`from_jsbsim`; survives :func:`aeroftc.save_model`).
    """
    src = getattr(model, "source", "") or ""
    k = src.rfind(_MARK)
    if k < 0:
        return None
    try:
        d = json.loads(src[k + len(_MARK):])
        eff = d.get("effectors")
        return JSBSimCondition(
            aircraft=str(d["aircraft"]), altitude_ft=float(d["altitude_ft"]),
            mach=None if d.get("mach") is None else float(d["mach"]),
            kcas=None if d.get("kcas") is None else float(d["kcas"]),
            gamma_deg=float(d.get("gamma_deg", 0.0)),
            flaps=None if d.get("flaps") is None else float(d["flaps"]),
            effectors=None if eff is None else tuple(map(str, eff)),
            augmented=bool(d.get("augmented", False)), aircraft_dir=d.get("aircraft_dir"))
    except (ValueError, KeyError, TypeError) as exc:
        raise ModelError(f"model {model.name!r}: its source has a malformed {_MARK} record "
                         f"({exc}); rebuild it with aeroftc.from_jsbsim") from None


def effector_units(model: Aircraft) -> dict[str, str]:
    """``{effector: "deg" or "%"}`` of a :func:`from_jsbsim` model (read from its source's trim
    list); empty for other models."""
    src = getattr(model, "source", "") or ""
    if _MARK not in src:
        return {}
    found = dict(re.findall(r"(?:;|,) ([A-Za-z0-9_]+) -?[0-9.]+ (deg|%)(?=[,;])", src))
    return {s: found[s] for s in model.surfaces if s in found}


def _number(v: object, what: str, lo: float, hi: float, unit: str) -> float:
    why = bad_number(v.item() if isinstance(v, np.ndarray) and v.ndim == 0 else v)
    if why is not None:
        raise type_error(ModelError)(f"{what} is {why}; expected a number in {unit}")
    x = float(v)  # type: ignore[arg-type]  # bad_number() has just accepted v as a number
    if not math.isfinite(x) or not lo <= x <= hi:
        raise ModelError(f"{what} is {v!r} {unit}; expected {lo:g} to {hi:g} {unit}")
    return x


def _condition(aircraft: object, altitude_ft: object, mach: object, kcas: object,
               gamma_deg: object, flaps: object, effectors: object, augmented: object,
               aircraft_dir: object) -> JSBSimCondition:
    if not isinstance(aircraft, str) or not re.fullmatch(r"[A-Za-z0-9_.+-]+", aircraft):
        raise ModelError(f"aircraft is {aircraft!r}; expected the name of a JSBSim aircraft "
                         "such as '737', 'MD11', 'f15' (a folder of the aircraft directory)")
    alt = _number(altitude_ft, "altitude_ft", -1000.0, 100_000.0, "ft")
    if (mach is None) == (kcas is None):
        raise ModelError("give exactly one of mach= and kcas= (the airspeed of the trim); got "
                         f"mach={mach!r}, kcas={kcas!r}")
    m = None if mach is None else _number(mach, "mach", 0.0, 5.0, "(Mach number)")
    v = None if kcas is None else _number(kcas, "kcas", 0.0, 2000.0, "kt (calibrated)")
    if (m is not None and m <= 0) or (v is not None and v <= 0):
        raise ModelError(f"the airspeed must be positive; got mach={mach!r}, kcas={kcas!r}")
    g = _number(gamma_deg, "gamma_deg", -30.0, 30.0, "deg")
    fl = None if flaps is None else _number(flaps, "flaps", 0.0, 1.0, "(normalised 0..1)")
    eff = None
    if effectors is not None:
        if isinstance(effectors, str):
            effectors = [e.strip() for e in effectors.split(",") if e.strip()]
        if not isinstance(effectors, Sequence) or not effectors or \
                not all(isinstance(e, str) for e in effectors):
            raise ModelError(f"effectors is {effectors!r}; expected a list of effector names "
                             "(e.g. ['elevator', 'aileron', 'rudder', 'throttle_0'])")
        eff = tuple(effectors)
    if not isinstance(augmented, bool):
        raise ModelError(f"augmented is {augmented!r}; expected True or False")
    d = None
    if aircraft_dir is not None:
        p = Path(aircraft_dir).expanduser()  # type: ignore[arg-type]  # a path; else TypeError
        if not (p / aircraft / f"{aircraft}.xml").is_file():
            raise ModelError(f"aircraft_dir {str(aircraft_dir)!r} has no {aircraft}/"
                             f"{aircraft}.xml; expected a JSBSim aircraft directory")
        d = str(p.resolve())
    return JSBSimCondition(aircraft=aircraft, altitude_ft=alt, mach=m, kcas=v, gamma_deg=g,
                           flaps=fl, effectors=eff, augmented=augmented, aircraft_dir=d)


# ---------------------------------------------------------------------------
# the generated aircraft folder
# ---------------------------------------------------------------------------
def _prop_name(name: str) -> str:
    """JSBSim's property of a component called ``name`` (FGFCSComponent)."""
    if "/" in name:
        return name
    s = name.strip().lower().replace(" ", "-")
    s = re.sub(r"[^a-z0-9_\-\[\]]", "", s)
    return "fcs/" + s


def _strip(p: str) -> tuple[str, float]:
    p = p.strip()
    return (p[1:], -1.0) if p.startswith("-") else (p, 1.0)


def _float(el: ET.Element | None, default: float | None = None) -> float | None:
    if el is None or el.text is None:
        return default
    try:
        return float(el.text.strip())
    except ValueError:
        return default


def _num(el: ET.Element | None, default: float) -> float:
    """The number in ``el`` or ``default``."""
    v = _float(el, default)
    return default if v is None else v


@dataclass
class _Component:
    el: ET.Element
    tag: str
    name: str
    inputs: list[str]
    outputs: list[str]           # explicit <output> elements (or the default property)


@dataclass
class _Effector:
    """One effector: a surface position property or an engine throttle."""

    name: str
    prop: str                    # the position JSBSim's aerodynamics reads (or throttle cmd)
    scale: float                 # aeroftc unit per JSBSim unit (deg/rad, %/norm)
    unit: str
    lo: float                    # JSBSim units, absolute position range
    hi: float
    rate: float = math.inf       # aeroftc unit per s
    tau: float = 0.0             # s
    engine: int | None = None
    offset: str = ""             # aeroftc offset property
    trim: float = 0.0            # position at trim (JSBSim units)


def _passed_range(c: _Component,
                  producer: Mapping[str, _Component]) -> tuple[float, float] | None:
    """The range of a unity-gain first-order lag (``lag_filter``, ``c1/(s + c1)``) of one
    clipped input: its output stays between the bounds its input keeps to (the X-15's
    elevator filter after a clipped summer); else None."""
    if c.tag != "lag_filter" or len(c.inputs) != 1 or (_float(c.el.find("c1")) or 0.0) <= 0:
        return None
    q, sign = _strip(c.inputs[0])
    up = producer.get(q)
    clip = None if up is None else up.el.find("clipto")
    if up is None or clip is None:
        return None
    lo, hi = _clip_range(clip)
    return (lo, hi) if sign > 0 else (-hi, -lo)


def _clip_range(clip: ET.Element) -> tuple[float, float]:
    """The bounds of a ``<clipto>`` (±1 where one is missing or not a number)."""
    return _num(clip.find("min"), -1.0), _num(clip.find("max"), 1.0)


def _switch_values(el: ET.Element) -> list[str | None]:
    """What a ``<switch>`` can output: the ``value`` of its default and of each test (a
    number or a property name; None where the attribute is missing)."""
    return [sub.attrib.get("value") for sub in [el.find("default"), *el.findall("test")]
            if sub is not None]


def _switch_constants(el: ET.Element) -> list[float] | None:
    """The positions a ``<switch>`` can output, when every one is a number (its default and
    the ``value`` of each test); None when one is a property (the switch passes a command)."""
    vals = []
    for v in _switch_values(el):
        try:
            vals.append(float(v))  # type: ignore[arg-type]  # None raises TypeError: caught
        except (TypeError, ValueError):
            return None
    return vals or None


def _components(fcs: ET.Element) -> list[_Component]:
    out = []
    for el in fcs.iter():
        if el.tag not in _COMPONENT_TAGS or "name" not in el.attrib:
            continue
        name = el.attrib["name"]
        inputs = [i.text.strip() for i in el.findall("input") if i.text and i.text.strip()]
        outs = [o.text.strip() for o in el.findall("output") if o.text and o.text.strip()]
        out.append(_Component(el, el.tag, name, inputs, outs or [_prop_name(name)]))
    return out


def _aero_reads(root: ET.Element) -> list[str]:
    import xml.etree.ElementTree as ET

    aero = root.find("aerodynamics")
    if aero is None:
        return []
    text = ET.tostring(aero, encoding="unicode")
    return list(dict.fromkeys(re.findall(r"fcs/[A-Za-z0-9_\-]+(?:\[\d+\])?", text)))


def _effector_name(prop: str, all_props: Sequence[str]) -> str:
    s = prop.split("/", 1)[1]
    s = re.sub(r"-(pos-rad|pos-norm|pos-deg|rad|deg|norm)$", "", s)
    if s.startswith("left-") and not any(p.startswith("fcs/right-" + s[5:]) for p in all_props):
        s = s[5:]
    return s.replace("-", "_")


def _load_tree(folder: Path, aircraft: str) -> Any:
    import xml.etree.ElementTree as ET

    path = folder / f"{aircraft}.xml"
    try:
        return ET.parse(path)
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"JSBSim aircraft {aircraft!r}: cannot read {path} ({exc})") from None


def _inline_fcs(root: ET.Element, folder: Path) -> ET.Element:
    import xml.etree.ElementTree as ET

    fcs = root.find("flight_control")
    if fcs is None:
        fcs = ET.SubElement(root, "flight_control", {"name": "aeroftc"})
    if "file" in fcs.attrib:
        f = folder / fcs.attrib["file"]
        if not f.suffix:
            f = f.with_suffix(".xml")
        try:
            sub = ET.parse(f).getroot()
        except (ET.ParseError, OSError) as exc:
            raise ModelError(f"cannot read the flight-control file {f} ({exc})") from None
        idx = list(root).index(fcs)
        root.remove(fcs)
        sub.tag = "flight_control"
        root.insert(idx, sub)
        fcs = sub
    return fcs


def _rate_of(c: _Component) -> float | None:
    """Fastest rate (output units / s) of a kinematic or actuator, None when none."""
    if c.tag == "kinematic":
        sets = [(_num(s.find("position"), 0.0), _num(s.find("time"), 0.0))
                for s in c.el.iter("setting")]
        rates = [abs(p1 - p0) / t1 for (p0, _), (p1, t1) in zip(sets, sets[1:], strict=False)
                 if t1 and t1 > 0 and p1 != p0]
        return min(rates) if rates else None
    if c.tag == "actuator":
        r = _float(c.el.find("rate_limit"))
        return abs(r) if r else None
    return None


def _build_folder(cond: JSBSimCondition, src_root: Path,
                  dest: Path) -> tuple[str, list[_Effector], list[str]]:
    """Write the generated copy of the aircraft folder; return its aircraft path, the
    effectors and the surface positions the aerodynamics reads that nothing writes."""
    import xml.etree.ElementTree as ET

    folder = src_root / cond.aircraft
    if not (folder / f"{cond.aircraft}.xml").is_file():
        known = sorted(p.name for p in src_root.iterdir()
                       if (p / f"{p.name}.xml").is_file()) if src_root.is_dir() else []
        raise ModelError(f"unknown JSBSim aircraft {cond.aircraft!r} in {src_root}; known: "
                         f"{', '.join(known[:80])}")
    out = dest / cond.aircraft
    shutil.copytree(folder, out, dirs_exist_ok=True)
    tree = _load_tree(folder, cond.aircraft)
    root = tree.getroot()
    for tag in ("input", "output"):          # sockets and log files
        for el in root.findall(tag):
            root.remove(el)
    fcs = _inline_fcs(root, folder)
    # components live in <flight_control> and in <system> elements, inline or in files of the
    # aircraft folder (Systems/NAME.xml or NAME.xml, as JSBSim looks for them)
    systems: list[tuple[Any, Path]] = []
    missing: list[str] = []                  # system files the aircraft names but lacks
    comps = _components(fcs)
    for el in root.findall("system"):
        if "file" not in el.attrib:
            comps += _components(el)
            continue
        name = el.attrib["file"]
        if not any((c if c.suffix == ".xml" else c.with_name(c.name + ".xml")).is_file()
                   for c in (folder / "Systems" / name, folder / name)):
            missing.append(name)
        for cand in (folder / "Systems" / name, folder / name):
            f = cand if cand.suffix == ".xml" else cand.with_name(cand.name + ".xml")
            if f.is_file():
                try:
                    t = ET.parse(f)
                except ET.ParseError as exc:
                    raise ModelError(f"cannot read the system file {f} ({exc})") from None
                systems.append((t, out / f.relative_to(folder)))
                comps += _components(t.getroot())
                break
    producer: dict[str, _Component] = {}
    for c in comps:
        for o in c.outputs:
            producer[o] = c
    reads = _aero_reads(root)
    # surface positions the aerodynamics reads that nothing writes: when the aircraft names
    # system files it does not have (the F4N's FCS-pitch, FCS-roll, … come with FlightGear),
    # the surfaces would silently be missing from B (and frozen in the flight)
    surface_reads = [p for p in reads if _SURFACE_POSITION.search(p)
                     and not _NOT_EFFECTORS.search(p)]
    orphans = [p for p in surface_reads if p not in producer]
    # such an aircraft is refused when no surface would be left (the F4N: its B would hold
    # throttles only) or when the caller names one (effectors=[...]); otherwise it is built
    # with those surfaces held where JSBSim leaves them (the global5000's spoilers: its
    # autopilot files are missing, its elevator, aileron and rudder are written), and the
    # model's source says so
    written = [p for p in surface_reads if p in producer]
    unmoved: list[str] = []
    if orphans and missing:
        named = cond.effectors is not None and any(
            _effector_name(p, reads) in cond.effectors for p in orphans)
        if named or not written:
            raise ModelError(
                f"JSBSim aircraft {cond.aircraft!r}: its aerodynamics reads "
                f"{', '.join(orphans)}, which no flight-control component writes: the system "
                f"file(s) {', '.join(missing)} it names are not in {folder} (nor in "
                f"{folder / 'Systems'}); JSBSim alone cannot move "
                + ("those surfaces" if named else "any of its surfaces")
                + ". Add the files (e.g. from the aircraft's FlightGear package) or use "
                "another aircraft" + (", or leave them out of effectors=[...]" if named else ""))
        unmoved = [f"{p} (system file(s) {', '.join(missing)} missing)" for p in orphans]
    # a position is an effector when the aerodynamics reads it, a component writes it and
    # it is not computed from another effector (elevator-pos-norm from elevator-pos-rad)
    # a switch between constant positions is a schedule, not a commanded surface (the F-16's
    # leading-edge flap on alpha, gear and Mach): it stays on its schedule, as in the aircraft
    cands = [p for p in reads if p in producer and not _NOT_EFFECTORS.search(p)
             and not (producer[p].tag == "switch" and _switch_constants(producer[p].el))]

    def upstream(prop: str, seen: set[str]) -> set[str]:
        c = producer.get(prop)
        if c is None or prop in seen:
            return set()
        seen.add(prop)
        res: set[str] = set()
        for i in c.inputs:
            q, _ = _strip(i)
            res.add(q)
            res |= upstream(q, seen)
        return res

    primary = [p for p in cands if not (upstream(p, set()) & set(cands))]
    order = ("elevator", "stabilizer", "aileron", "rudder", "spoiler", "speedbrake")
    primary.sort(key=lambda p: next((k for k, w in enumerate(order) if w in p), len(order)))
    effectors: list[_Effector] = []
    sums = ET.SubElement(fcs, "channel", {"name": "aeroftc effectors"})
    for p in primary:
        c = producer[p]
        name = _effector_name(p, reads)
        if any(e.name == name for e in effectors):   # Concorde: elevator-pos-rad and -norm
            name = f"{name}_{p.rsplit('-', 1)[-1]}"
        if c.tag == "aerosurface_scale":
            rng = c.el.find("range")
            gain = _num(c.el.find("gain"), 1.0) or 1.0
            lo = _num(rng.find("min") if rng is not None else None, -1.0)
            hi = _num(rng.find("max") if rng is not None else None, 1.0)
            lo, hi = sorted((gain * lo, gain * hi))
        else:
            clip = c.el.find("clipto")
            if clip is not None:
                lo, hi = _clip_range(clip)
            elif c.tag == "kinematic":
                pos = [_num(s.find("position"), 0.0) for s in c.el.iter("setting")]
                lo, hi = min(pos), max(pos)
            elif (passed := _passed_range(c, producer)) is not None:
                lo, hi = passed
            else:
                if cond.effectors is not None and name not in cond.effectors:
                    continue   # left out by the caller: it stays on its own chain
                raise ModelError(f"JSBSim aircraft {cond.aircraft!r}: cannot tell the range "
                                 f"of {p} (written by the {c.tag} {c.name!r}, which has no "
                                 f"range or clipto); to leave this effector ({name!r}) out of "
                                 "the model, pass effectors=[...] (CLI: --effectors) naming "
                                 "the others")
        unit_rad = p.endswith("-rad")
        unit_deg = p.endswith("-deg")
        scale = _DEG if unit_rad else (1.0 if unit_deg else 100.0)
        unit = "deg" if (unit_rad or unit_deg) else "%"
        # rate limit: the slowest kinematic/actuator in the chain, mapped to the output unit
        rate, tau = math.inf, 0.0
        for q in [p, *upstream(p, set())]:
            cq = producer.get(q)
            if cq is None:
                continue
            r = _rate_of(cq)
            if r is not None:
                if cq is c or cq.tag == "actuator":
                    conv = scale
                else:  # a normalised (-1..1 or 0..1) kinematic ahead of the scale
                    pos = [_num(s.find("position"), 0.0) for s in cq.el.iter("setting")]
                    span = (max(pos) - min(pos)) or 1.0
                    conv = scale * (hi - lo) / span
                rate = min(rate, r * conv)
            if cq.tag == "actuator":
                lag = _float(cq.el.find("lag"))
                if lag and lag > 0:
                    tau = max(tau, 1.0 / lag)
        private = f"aeroftc/{name}-fcs"
        offset = f"aeroftc/{name}-offset"
        for o_el in c.el.findall("output"):
            if o_el.text and o_el.text.strip() == p:
                o_el.text = private
        if not c.el.findall("output"):
            ET.SubElement(c.el, "output").text = private
        s = ET.SubElement(sums, "summer", {"name": f"aeroftc/{name}-sum"})
        ET.SubElement(s, "input").text = private
        ET.SubElement(s, "input").text = offset
        clip_el = ET.SubElement(s, "clipto")
        ET.SubElement(clip_el, "min").text = repr(lo)
        ET.SubElement(clip_el, "max").text = repr(hi)
        ET.SubElement(s, "output").text = p
        effectors.append(_Effector(name=name, prop=p, scale=scale, unit=unit, lo=lo, hi=hi,
                                   rate=rate, tau=tau, offset=offset))
    # declare the offsets (properties a channel reads must exist before run_ic)
    for i, e in enumerate(effectors):
        d = ET.Element("property", {"value": "0"})
        d.text = e.offset
        fcs.insert(i, d)
        d2 = ET.Element("property", {"value": "0"})
        d2.text = f"aeroftc/{e.name}-fcs"
        fcs.insert(i, d2)
    if not cond.augmented:
        # bare airframe: drop every summer input in an effector chain that is not derived
        # from a pilot or trim command (the feedback of the file's augmentation)
        def chain_of() -> set[str]:
            props: set[str] = set()
            for e in effectors:
                props |= upstream(e.prop, set())
                props.add(e.prop)
            return props

        def pure(prop: str, stack: frozenset[str] = frozenset()) -> bool:
            # computed from pilot and trim commands only (no feedback anywhere upstream)
            q, _ = _strip(prop)
            if _COMMANDS.match(q) or q.startswith("aeroftc/"):
                return True
            c = producer.get(q)
            if c is None or q in stack or c.tag == "switch" or not c.inputs:
                return False
            return all(pure(i, stack | {q}) for i in c.inputs)

        # a switch in an effector chain that can pass a pure command (a fly-by-wire override,
        # the f16's pitch-scheduler-switch and roll-rate-command-switch) is set to pass it
        chain = chain_of()
        for c in comps:
            if c.tag != "switch" or not set(c.outputs) & chain:
                continue
            direct = [v.strip() for v in _switch_values(c.el) if v and v.strip()
                      and pure(v.strip())]
            if direct:
                for t_el in c.el.findall("test"):
                    c.el.remove(t_el)
                d_el = c.el.find("default")
                if d_el is None:
                    d_el = ET.SubElement(c.el, "default")
                d_el.attrib["value"] = direct[0]
                c.inputs = [direct[0]]
                chain = chain_of()      # the chain now runs through the command passed
        # a second writer of a chain property outside the chain (the f16's yaw PID also writes
        # fcs/rudder-pos-norm, which its rudder kinematic writes: the feedback leaks into the
        # rudder on frames where the kinematic does not rewrite it) writes elsewhere instead
        # (whether the second writer itself is computed from commands only: asking it of
        # the property would ask it of the chain's own writer)
        for k, c in enumerate(comps):
            writes_pure = c.tag != "switch" and bool(c.inputs) and all(
                pure(i) for i in c.inputs)
            for o_el in c.el.findall("output"):
                o = (o_el.text or "").strip()
                if o in chain and producer.get(o) is not c and not writes_pure:
                    o_el.text = f"aeroftc/unused-{k}"
        command_derived: dict[str, bool] = {}

        def derived(prop: str, stack: frozenset[str] = frozenset()) -> bool:
            q, _ = _strip(prop)
            if _COMMANDS.match(q) or q.startswith("aeroftc/"):
                return True
            if q in command_derived:
                return command_derived[q]
            c = producer.get(q)
            if c is None or q in stack:
                return False
            v = any(derived(i, stack | {q}) for i in c.inputs)
            command_derived[q] = v
            return v

        for c in comps:
            if c.tag != "summer" or not (set(c.outputs) & (chain | {
                    f"aeroftc/{e.name}-fcs" for e in effectors})):
                continue
            for i_el in list(c.el.findall("input")):
                if i_el.text and not derived(i_el.text.strip()):
                    c.el.remove(i_el)
            if not c.el.findall("input"):
                ET.SubElement(c.el, "input").text = "aeroftc/zero"
                d = ET.Element("property", {"value": "0"})
                d.text = "aeroftc/zero"
                fcs.insert(0, d)
        # what is left upstream of an effector must come from the commands
        def check(prop: str, seen: set[str]) -> None:
            c = producer.get(prop)
            if c is None or prop in seen:
                return
            seen.add(prop)
            ins = [i.text.strip() for i in c.el.findall("input") if i.text]
            for i in ins:
                q, _ = _strip(i)
                if q.startswith("fcs/") and q not in producer:
                    continue          # a property no component writes: a constant
                if not derived(q):
                    raise ModelError(
                        f"JSBSim aircraft {cond.aircraft!r}: cannot make a bare airframe: "
                        f"the {c.tag} {c.name!r} before {prop} reads {q}, which is not a "
                        "pilot or trim command; use augmented=True")
                check(q, seen)

        for e in effectors:
            check(e.prop, set())
    tree.write(out / f"{cond.aircraft}.xml", encoding="unicode", xml_declaration=True)
    for t, path in systems:
        t.write(path, encoding="unicode", xml_declaration=True)
    return str(dest), effectors, unmoved


# ---------------------------------------------------------------------------
# a loaded, trimmed JSBSim model
# ---------------------------------------------------------------------------
@dataclass
class _Session:
    """A loaded and trimmed JSBSim model with the aeroftc offsets (used by nonlinear.py)."""

    fdm: Any
    cond: JSBSimCondition
    effectors: list[_Effector]
    version: str
    trim_state: np.ndarray        # (8,) V ft/s, alpha, theta, q, beta, phi, p, r (rad)
    trim_ic: dict[str, float] = field(default_factory=dict)
    created: list[str] = field(default_factory=list)   # FlightGear properties set to 0
    unmoved: list[str] = field(default_factory=list)   # surfaces read that nothing writes

    # -- state read-out ------------------------------------------------------
    def state(self) -> np.ndarray:
        """Current (V ft/s, alpha, theta, q, beta, phi, p, r) in JSBSim units (rad)."""
        f = self.fdm
        return np.array([f["velocities/vt-fps"], f["aero/alpha-rad"], f["attitude/theta-rad"],
                         f["velocities/q-rad_sec"], f["aero/beta-rad"], f["attitude/phi-rad"],
                         f["velocities/p-rad_sec"], f["velocities/r-rad_sec"]])

    def set_inputs(self, u: np.ndarray) -> None:
        """Offsets (surfaces, JSBSim units) and throttle positions (0..1) for the effectors."""
        f = self.fdm
        for e, v in zip(self.effectors, u, strict=True):
            if e.engine is None:
                f[e.offset] = float(v)
            else:
                f[e.prop] = float(v)

    def trim_inputs(self) -> np.ndarray:
        return np.array([e.trim if e.engine is not None else 0.0 for e in self.effectors])

    def derivatives(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State derivatives at state ``x`` and inputs ``u`` (no time passes)."""
        f = self.fdm
        V, al, th, q, be, ph, p, r = x
        f["ic/u-fps"] = V * math.cos(al) * math.cos(be)
        f["ic/v-fps"] = V * math.sin(be)
        f["ic/w-fps"] = V * math.sin(al) * math.cos(be)
        f["ic/p-rad_sec"], f["ic/q-rad_sec"], f["ic/r-rad_sec"] = p, q, r
        f["ic/phi-rad"], f["ic/theta-rad"] = ph, th
        f["ic/psi-true-rad"] = self.trim_ic["psi"]
        f["ic/h-sl-ft"] = self.trim_ic["h"]
        self.set_inputs(u)
        f.run_ic()
        ud, vd, wd = (f["accelerations/udot-ft_sec2"], f["accelerations/vdot-ft_sec2"],
                      f["accelerations/wdot-ft_sec2"])
        pd, qd, rd = (f["accelerations/pdot-rad_sec2"], f["accelerations/qdot-rad_sec2"],
                      f["accelerations/rdot-rad_sec2"])
        uu, vv, ww = f["velocities/u-fps"], f["velocities/v-fps"], f["velocities/w-fps"]
        Vt = math.sqrt(uu * uu + vv * vv + ww * ww)
        Vd = (uu * ud + vv * vd + ww * wd) / Vt
        uw2 = uu * uu + ww * ww
        ald = (uu * wd - ww * ud) / uw2
        bed = (vd * Vt - vv * Vd) / (Vt * math.sqrt(uw2))
        thd = q * math.cos(ph) - r * math.sin(ph)
        phd = p + math.tan(th) * (q * math.sin(ph) + r * math.cos(ph))
        return np.array([Vd, ald, thd, qd, bed, phd, pd, rd])

    def restore(self) -> None:
        """Back to the trim point (state and inputs)."""
        self.derivatives(self.trim_state, self.trim_inputs())


def _load(jsbsim: Any, root: Path, src: Path, cond: JSBSimCondition,
          declare: Sequence[str]) -> tuple[Any, list[_Effector], list[str]]:
    """Write the generated aircraft, load it; the FDM, the effectors (with throttles) and the
    surface positions nothing writes (see :func:`_build_folder`)."""
    with tempfile.TemporaryDirectory(prefix="aeroftc-jsbsim-") as tmp:
        ac_path, effectors, unmoved = _build_folder(cond, src, Path(tmp))
        with _quiet() as text:
            try:
                fdm = jsbsim.FGFDMExec(str(root))
                fdm.set_debug_level(0)
                fdm.set_aircraft_path(ac_path)
                pm = fdm.get_property_manager()
                for name in declare:       # must exist before the model binds to it
                    pm.get_node(name, True)
                ok = fdm.load_model(cond.aircraft)
                err = None
            except Exception as exc:  # noqa: BLE001 - JSBSim raises bare exceptions
                ok, err = False, exc
        if not ok:
            raise ModelError(f"JSBSim could not load aircraft {cond.aircraft!r} "
                             f"({err or _reported(text[0]) or 'load_model returned False'})")
    n_eng = int(fdm.get_propulsion().get_num_engines())
    for i in range(n_eng):
        effectors.append(_Effector(name=f"throttle_{i}", prop=f"fcs/throttle-cmd-norm[{i}]",
                                   scale=100.0, unit="%", lo=0.0, hi=1.0, engine=i))
    if cond.effectors is not None:
        known = [e.name for e in effectors]
        bad = [e for e in cond.effectors if e not in known]
        if bad:
            raise ModelError(f"unknown effector(s) {', '.join(map(repr, bad))} of JSBSim "
                             f"aircraft {cond.aircraft!r}; known: {', '.join(known)}")
    return fdm, effectors, unmoved


def _open(cond: JSBSimCondition) -> _Session:
    """Build the generated folder, load, trim; ModelError with JSBSim's report otherwise."""
    jsbsim = _jsbsim()
    root = Path(jsbsim.get_default_root_dir())
    src = Path(cond.aircraft_dir) if cond.aircraft_dir else root / "aircraft"
    # FlightGear properties some models read (fokker100's pushback, fokker50's throttle
    # controls) do not exist in JSBSim alone: each one JSBSim names is created at 0 before
    # the model is loaded again (at most 12; recorded in the source)
    created: list[str] = []
    for _attempt in range(13):
        fdm, effectors, unmoved = _load(jsbsim, root, src, cond, created)
        with _quiet() as text:
            try:
                fdm["ic/h-sl-ft"] = cond.altitude_ft
                if cond.mach is not None:
                    fdm["ic/mach"] = cond.mach
                else:
                    fdm["ic/vc-kts"] = cond.kcas
                fdm["ic/gamma-deg"] = cond.gamma_deg
                if cond.flaps is not None:
                    fdm["fcs/flap-cmd-norm"] = cond.flaps
                fdm.run_ic()
                fdm["propulsion/set-running"] = -1
                fdm.do_trim(1)
                err = None
            except Exception as exc:  # noqa: BLE001 - jsbsim.TrimFailureError, RuntimeError
                err = exc
        missing = re.search(r"The property (\S+) does not exist", str(err) if err else "")
        if missing is None or missing.group(1) in created or len(created) >= 12:
            break
        created.append(missing.group(1))
    if err is not None:
        said = _reported(text[0])
        said = f"{said} ({type(err).__name__}: {err})" if said and said != str(err) else \
            f"{type(err).__name__}: {err}"
        flight = " (level flight)" if not cond.gamma_deg else ""  # text() names a gamma
        raise ModelError(f"JSBSim cannot trim {cond.text()}{flight}; JSBSim reported: "
                         f"{said}; try another speed or altitude") from None
    x0 = np.array([fdm["velocities/vt-fps"], fdm["aero/alpha-rad"], fdm["attitude/theta-rad"],
                   fdm["velocities/q-rad_sec"], fdm["aero/beta-rad"], fdm["attitude/phi-rad"],
                   fdm["velocities/p-rad_sec"], fdm["velocities/r-rad_sec"]])
    if not np.all(np.isfinite(x0)) or x0[0] <= 0:
        raise ModelError(f"JSBSim trimmed {cond.text()} to a non-physical state {x0.tolist()}")
    for e in effectors:
        e.trim = float(fdm[e.prop])
    ses = _Session(fdm=fdm, cond=cond, effectors=effectors, version=str(jsbsim.__version__),
                   trim_state=x0, trim_ic={"psi": fdm["attitude/psi-rad"],
                                           "h": fdm["position/h-sl-ft"]}, created=created,
                   unmoved=unmoved)
    bad = [e for e in effectors if e.engine is not None and not 0.0 <= e.trim <= 1.0]
    if bad:
        raise ModelError(f"JSBSim trimmed {cond.text()} with throttle {bad[0].trim:.3f} outside "
                         "0..1; the condition cannot be flown")
    return ses


#: aeroftc unit per JSBSim unit of each state (ft/s -> m/s, rad -> deg).
UNITS = np.array([_FT, _DEG, _DEG, _DEG, _DEG, _DEG, _DEG, _DEG])


def _linearise(ses: _Session, step_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference A (8x8) and B (8xn) in JSBSim units (ft/s, rad, per input unit)."""
    x0, u0 = ses.trim_state, ses.trim_inputs()
    hx = step_scale * np.array([STEPS["V"], STEPS["angle"], STEPS["angle"], STEPS["rate"],
                                STEPS["angle"], STEPS["angle"], STEPS["rate"], STEPS["rate"]])
    A = np.zeros((8, 8))
    for j in range(8):
        dx = np.zeros(8)
        dx[j] = hx[j]
        A[:, j] = (ses.derivatives(x0 + dx, u0) - ses.derivatives(x0 - dx, u0)) / (2 * hx[j])
    n = len(ses.effectors)
    B = np.zeros((8, n))
    for j, e in enumerate(ses.effectors):
        h = step_scale * (STEPS["throttle"] if e.engine is not None else STEPS["surface"])
        du = np.zeros(n)
        du[j] = h
        # one-sided inside the range at an end stop (spoilers trimmed retracted, a throttle
        # at 100 %): JSBSim clips the position, so a step past the stop would halve the slope
        up, dn = min(h, e.hi - e.trim), min(h, e.trim - e.lo)
        if up + dn <= 0:
            continue
        e_j = np.zeros(n)
        e_j[j] = 1.0
        if up > 0 and dn > 0:
            B[:, j] = (ses.derivatives(x0, u0 + up * e_j) - ses.derivatives(x0, u0 - dn * e_j)) \
                / (up + dn)
        else:  # second-order one-sided difference into the range
            s_ = up if up > 0 else -dn
            f0 = ses.derivatives(x0, u0)
            f1 = ses.derivatives(x0, u0 + s_ * e_j)
            f2 = ses.derivatives(x0, u0 + 2 * s_ * e_j)
            B[:, j] = (-3 * f0 + 4 * f1 - f2) / (2 * s_)
    ses.restore()
    return A, B


def _engine_time_constants(ses: _Session) -> dict[int, float]:
    """Spool time constant (s) of every engine: 63 % of its thrust change after a 2 %
    step of all throttles at once (one 8 s run of the nonlinear model at 120 Hz)."""
    f = ses.fdm
    engines = [e for e in ses.effectors if e.engine is not None]
    if not engines:
        return {}
    dt = 1.0 / 120.0
    f.set_dt(dt)
    ses.restore()
    with _quiet():
        f.run()          # leaves the engines' trim phase (which jumps to the throttle)
    props = [f"propulsion/engine[{e.engine}]/thrust-lbs" for e in engines]
    T = [[f[p] for p in props]]
    for e in engines:
        f[e.prop] = e.trim + (0.02 if e.trim <= 0.98 else -0.02)
    with _quiet():
        for _ in range(int(8.0 / dt)):
            f.run()
            T.append([f[p] for p in props])
    ses.restore()
    Ta = np.asarray(T)
    out: dict[int, float] = {}
    target = 1.0 - math.exp(-1.0)
    for j, eng in enumerate([e.engine for e in engines if e.engine is not None]):
        col = Ta[:, j]
        final = col[-1] - col[0]
        if not math.isfinite(final) or abs(final) < 1e-9:
            out[eng] = 0.0
            continue
        frac = (col - col[0]) / final
        k = int(np.argmax(frac >= target))
        if k == 0:
            out[eng] = 0.0
            continue
        f0, f1 = frac[k - 1], frac[k]     # linear interpolation around 63 %
        out[eng] = float(
            (k - 1 + (target - f0) / (f1 - f0 if f1 != f0 else 1.0)) * dt)
    return out


def from_jsbsim(
    aircraft: str,
    *,
    altitude_ft: float,
    mach: float | None = None,
    kcas: float | None = None,
    gamma_deg: float = 0.0,
    flaps: float | None = None,
    effectors: Sequence[str] | None = None,
    augmented: bool = False,
    aircraft_dir: str | os.PathLike[str] | None = None,
) -> Aircraft:
    """Trim a JSBSim aircraft at a flight condition and linearise it per effector.

    Parameters
    ----------
    aircraft : str
        A JSBSim aircraft name (``"737"``, ``"MD11"``, ``"f15"``, …): a folder of the
        jsbsim package's ``aircraft/`` directory or of ``aircraft_dir``.
    altitude_ft : float
        Altitude above sea level (ft).
    mach, kcas : float
        The trim airspeed: exactly one of Mach number or calibrated airspeed (kt).
    gamma_deg : float, optional
        Flight-path angle of the trim (deg), default 0 (level flight).
    flaps : float, optional
        Flap command (normalised 0..1) held during trim and flight.
    effectors : sequence of str, optional
        Keep only these effectors as columns of B (default: every one, see below).
    augmented : bool, optional
        ``False`` (default): the bare airframe; ``True``: with the feedback of the
        aircraft's own flight-control system (e.g. the 737's yaw damper) inside ``A``.
    aircraft_dir : path, optional
        A user's JSBSim aircraft directory (holding ``<aircraft>/<aircraft>.xml``).

    Returns
    -------
    Aircraft
        States :data:`STATES` (V in m/s, angles deg, rates deg/s; increments from trim),
        one column of B per effector the aerodynamics distinguishes (deg or %) and one per
        engine throttle (``throttle_i``, %); limits = travel left around trim; rate limits,
        actuator and engine time constants; ``source`` names the JSBSim version, the
        aircraft and the condition.

    Raises
    ------
    ModelError
        Unknown aircraft or effector, a bad number or unit (altitude outside -1000..100000
        ft, a non-positive speed, both or neither of ``mach``/``kcas``), or a condition
        JSBSim cannot trim (the message quotes JSBSim's report).

    Examples
    --------
    >>> import aeroftc
    >>> ac = aeroftc.from_jsbsim("737", altitude_ft=30000, mach=0.78)
    >>> ac.surfaces
    ('elevator', 'aileron', 'rudder', 'spoiler', 'speedbrake', 'throttle_0', 'throttle_1')
    """
    cond = _condition(aircraft, altitude_ft, mach, kcas, gamma_deg, flaps, effectors,
                      augmented, None if aircraft_dir is None else
                      path_argument(aircraft_dir, "aircraft_dir", error=ModelError))
    ses = _open(cond)
    try:
        _check_equilibrium(ses)
        A, B = _linearise(ses)
        taus = _engine_time_constants(ses)
    finally:
        with contextlib.suppress(Exception):
            ses.restore()
    return _record(ses, A, B, taus)


#: A trim whose free flight moves a state by more than this in 2 s (deg, deg/s, m/s) is not
#: an equilibrium of the running model (measured: 737, MD-11, F-15, B747 under 0.005,
#: T-38 0.08; DHC-6 0.93 — its propeller model is not at steady state after the trim).
_DRIFT_TOL = 0.25


def _check_equilibrium(ses: _Session) -> None:
    """2 s of free flight from the trim at 120 Hz; ModelError when it drifts away."""
    f = ses.fdm
    f.set_dt(1.0 / 120.0)
    ses.restore()
    worst = np.zeros(8)
    with _quiet():
        for _ in range(240):
            f.run()
            worst = np.maximum(worst, np.abs((ses.state() - ses.trim_state) * UNITS))
    ses.restore()
    if not np.all(np.isfinite(worst)) or worst.max() > _DRIFT_TOL:
        k = int(np.nanargmax(np.where(np.isfinite(worst), worst, np.inf)))
        raise ModelError(f"JSBSim's trim of {ses.cond.text()} is not an equilibrium of the "
                         f"running model: in 2 s of free flight {STATES[k]} moves by "
                         f"{worst[k]:.3g} (limit {_DRIFT_TOL:g}); a linear model about it "
                         "would be wrong")


def _record(ses: _Session, A: np.ndarray, B: np.ndarray,
            taus: dict[int, float]) -> Aircraft:
    cond = ses.cond
    T = UNITS
    # an engine whose thrust does not respond without time passing (JSBSim's piston and
    # turboprop models) has a zero column here, not its effect: left out, and said so
    dead = {e.name for j, e in enumerate(ses.effectors)
            if e.engine is not None and not np.any(np.abs(B[:, j]) > 1e-12)}
    asked = dead & set(cond.effectors or ())
    if asked:
        raise ModelError(f"JSBSim aircraft {cond.aircraft!r}: the thrust of "
                         f"{', '.join(sorted(asked))} does not respond to the throttle without "
                         "time passing (a piston or turboprop engine model), so it cannot be "
                         "linearised; leave it out of effectors=")
    keep = [j for j, e in enumerate(ses.effectors)
            if (cond.effectors is None or e.name in cond.effectors) and e.name not in dead]
    effs = [ses.effectors[j] for j in keep]
    S = np.array([1.0 / e.scale for e in effs])     # JSBSim unit per aeroftc unit
    Aa = (T[:, None] * A) / T[None, :]
    Ba = T[:, None] * B[:, keep] * S[None, :]
    lo = np.array([(e.lo - e.trim) * e.scale for e in effs])
    hi = np.array([(e.hi - e.trim) * e.scale for e in effs])
    # a surface trimmed against a stop keeps a zero-width side: give it a hair of travel
    # so the record's lower < upper holds (the linear model still cannot use it)
    eps = 1e-9
    lo = np.minimum(lo, -eps)
    hi = np.maximum(hi, eps)
    rate = np.array([e.rate for e in effs])
    tau = np.array([taus.get(e.engine, 0.0) if e.engine is not None else e.tau
                    for e in effs])
    x0 = ses.trim_state
    trim_text = ", ".join(f"{e.name} {e.trim * e.scale:.2f} {e.unit}" for e in effs)
    kind = "augmented (the model's own FCS feedback included)" if cond.augmented else \
        "bare airframe"
    extra = f"FlightGear properties set to 0: {', '.join(ses.created)}; " if ses.created \
        else ""
    if ses.unmoved:
        extra += (f"surfaces JSBSim alone does not move, held where it leaves them: "
                  f"{', '.join(ses.unmoved)}; ")
    if dead:
        extra += (f"throttles left out ({', '.join(sorted(dead))}): their engine model's "
                  "thrust does not respond without time passing; ")
    source = (f"JSBSim {ses.version}: {cond.text()}, {kind}; {extra}trim V {x0[0] * _FT:.2f} m/s, "
              f"alpha {x0[1] * _DEG:.3f} deg, theta {x0[2] * _DEG:.3f} deg; {trim_text}; "
              f"{_MARK}{json.dumps(cond.to_dict(), separators=(',', ':'))}")
    return Aircraft(A=Aa, B=Ba, states=STATES, surfaces=tuple(e.name for e in effs),
                    lower_deg=lo, upper_deg=hi, rate_limits_deg_s=rate, time_constants_s=tau,
                    name=f"{cond.aircraft} {cond.text().split(', ', 1)[1]}"
                         f"{' (augmented)' if cond.augmented else ''}",
                    source=source)
