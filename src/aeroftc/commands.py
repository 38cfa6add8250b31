"""The pilot-command language: what the pilot (or a test) does to the controls over time.

A :class:`Command` is a sum of :class:`Signal` s, one per channel (surface name): steps,
pulses, doublets, ramps, sines and tabulated time histories, in degrees against seconds.
Build one with the class methods, from CSV files, or from a SPEC string with
:func:`parse_command` (syntax in :data:`SPEC_HELP`, also ``aeroftc simulate --help``).
The engine that flies commands through the aircraft is :mod:`aeroftc.simulation`.

Examples
--------
>>> import aeroftc
>>> c = aeroftc.parse_command("stabilizer:step:-2@1, rudder:doublet:1:0.5@2")
>>> [s.kind for s in c.signals]
['step', 'doublet']
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._validation import describe, finite_vector, path_argument, read_text_file
from .errors import SimulationError, type_error

__all__ = ["Signal", "Command", "parse_command", "SPEC_HELP"]

_KINDS = ("step", "pulse", "doublet", "ramp", "sine", "table")

SPEC_HELP = """\
SPEC: one or more comma-separated items CHANNEL:KIND:ARGS[@T0], angles in deg,
times in s, T0 (default 0) when the signal starts:
  CHANNEL:step:A@T0          A from T0 on            e.g. stabilizer:step:-5@1
  CHANNEL:pulse:A:W@T0       A during W seconds
  CHANNEL:doublet:A:W@T0     +A for W s, then -A for W s
  CHANNEL:ramp:A:T@T0        0 to A linearly over T s, then held
  CHANNEL:sine:A:F[:D]@T0    A sin(2 pi F (t - T0)), F in Hz, for D s (default: to the end)
  CHANNEL:table:FILE         CSV of time,deg rows (linear interpolation, ends held)
  csv:FILE                   CSV with header t,CHANNEL,CHANNEL,... (every column a table)
Several items on one channel add up."""


# ---------------------------------------------------------------------------
# commands
# ---------------------------------------------------------------------------
def _number(text: str, what: str, spec: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise SimulationError(f"command {spec!r}: {what} {text!r} is not a number") from None
    if not math.isfinite(v):
        raise SimulationError(f"command {spec!r}: {what} is {text!r}; expected a finite number")
    return v


@dataclass(frozen=True)
class Signal:
    """One pilot command on one channel (degrees against seconds).

    Build with the :class:`Command` constructors (``Command.step`` ...) rather
    than directly.

    Attributes
    ----------
    channel : str
        The channel (surface name) it acts on.
    kind : str
        ``step``, ``pulse``, ``doublet``, ``ramp``, ``sine`` or ``table``.
    amplitude_deg : float
        Step / pulse / doublet / ramp final value / sine amplitude (deg).
    start_s : float
        When the signal starts (s, >= 0).
    duration_s : float or None
        Pulse width, doublet half-width, ramp rise time, sine duration (None: to the end).
    frequency_hz : float or None
        Sine frequency (Hz).
    times_s, values_deg : ndarray or None
        Table breakpoints (linear interpolation, first/last value held outside).
    """

    channel: str
    kind: str
    amplitude_deg: float = 0.0
    start_s: float = 0.0
    duration_s: float | None = None
    frequency_hz: float | None = None
    times_s: np.ndarray | None = field(default=None, repr=False)
    values_deg: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.channel, str) or not self.channel.strip():
            raise SimulationError(f"command channel {self.channel!r}: expected a surface name")
        if self.kind not in _KINDS:
            raise SimulationError(f"command kind {self.kind!r} is unknown; expected one of "
                                  f"{', '.join(_KINDS)}")
        for name in ("amplitude_deg", "start_s"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise SimulationError(f"{self.kind} on {self.channel!r}: {name} is {v!r}; "
                                      "expected a finite number")
        if self.start_s < 0:
            raise SimulationError(f"{self.kind} on {self.channel!r} starts at {self.start_s:g} s; "
                                  "expected a start time >= 0")
        need_duration = self.kind in ("pulse", "doublet", "ramp")
        if self.duration_s is not None or need_duration:
            d = self.duration_s
            if d is None or not isinstance(d, int | float) or not math.isfinite(d) or d <= 0:
                raise SimulationError(f"{self.kind} on {self.channel!r}: duration {d!r} s; "
                                      "expected a positive number of seconds")
        if self.kind == "sine":
            f = self.frequency_hz
            if f is None or not isinstance(f, int | float) or not math.isfinite(f) or f <= 0:
                raise SimulationError(f"sine on {self.channel!r}: frequency {f!r} Hz; expected "
                                      "a positive number")
        if self.kind == "table":
            t = finite_vector(self.times_s, "table times", error=SimulationError,
                              where=f"table on {self.channel!r}")
            v = finite_vector(self.values_deg, "table values", error=SimulationError,
                              size=t.size, where=f"table on {self.channel!r}")
            if t.size == 0:
                raise SimulationError(f"table on {self.channel!r} has no rows; expected time,deg "
                                      "rows")
            if np.any(t < 0):
                raise SimulationError(f"table on {self.channel!r} has a negative time "
                                      f"{t[t < 0][0]:g} s; expected times >= 0")
            if np.any(np.diff(t) <= 0):
                raise SimulationError(f"table on {self.channel!r}: times must increase strictly")
            t.setflags(write=False)
            v.setflags(write=False)
            object.__setattr__(self, "times_s", t)
            object.__setattr__(self, "values_deg", v)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """The signal (deg) at the times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        if self.kind == "table":
            return np.interp(t, self.times_s, self.values_deg)  # type: ignore[arg-type]  # set for a table
        # a sample that lands on a switching time within rounding counts as switched
        tol = 1e-9 * max(1.0, abs(self.start_s))
        tau = t - self.start_s
        on = tau >= -tol
        a = self.amplitude_deg
        d = self.duration_s
        if self.kind == "step":
            return np.where(on, a, 0.0)
        if self.kind == "pulse":
            return np.where(on & (tau < d - tol), a, 0.0)  # type: ignore[operator]  # __post_init__ requires it for this kind
        if self.kind == "doublet":
            first = on & (tau < d - tol)  # type: ignore[operator]  # __post_init__ requires it for this kind
            second = (tau >= d - tol) & (tau < 2 * d - tol)  # type: ignore[operator]  # __post_init__ requires it for this kind
            return np.where(first, a, np.where(second, -a, 0.0))
        if self.kind == "ramp":
            return np.where(on, a * np.clip(tau / d, 0.0, 1.0), 0.0)  # type: ignore[operator]  # __post_init__ requires it for this kind
        # sine
        alive = on if d is None else on & (tau < d - tol)
        f = self.frequency_hz
        return np.where(alive, a * np.sin(2 * np.pi * f * tau), 0.0)  # type: ignore[operator]  # __post_init__ requires it for this kind

    def spec(self) -> str:
        """The SPEC text of this signal (tables: ``<table>``)."""
        at = f"@{self.start_s:g}" if self.start_s else ""
        a, d = self.amplitude_deg, self.duration_s
        if self.kind == "step":
            return f"{self.channel}:step:{a:g}{at}"
        if self.kind in ("pulse", "doublet", "ramp"):
            return f"{self.channel}:{self.kind}:{a:g}:{d:g}{at}"
        if self.kind == "sine":
            tail = "" if d is None else f":{d:g}"
            return f"{self.channel}:sine:{a:g}:{self.frequency_hz:g}{tail}{at}"
        return f"{self.channel}:table:<{len(self.times_s)} rows>"  # type: ignore[arg-type]  # a table


@dataclass(frozen=True)
class Command:
    """Pilot commands on named channels: a sum of :class:`Signal` s.

    Combine with ``+``; build with the class methods or :func:`parse_command`.

    Examples
    --------
    >>> from aeroftc import Command
    >>> c = Command.step("stabilizer", -5, at=1) + Command.doublet("rudder", 2, 1.0, at=3)
    >>> c.spec()
    'stabilizer:step:-5@1,rudder:doublet:2:1@3'
    >>> c.evaluate([0.0, 1.0, 3.5, 4.5], ["stabilizer", "rudder"]).tolist()
    [[0.0, 0.0], [-5.0, 0.0], [-5.0, 2.0], [-5.0, -2.0]]
    """

    signals: tuple[Signal, ...] = ()

    def __post_init__(self) -> None:
        sigs = tuple(self.signals)
        for s in sigs:
            if not isinstance(s, Signal):
                raise SimulationError(f"Command holds {s!r}; expected Signal objects")
        object.__setattr__(self, "signals", sigs)

    def __add__(self, other: object) -> Command:
        if isinstance(other, Signal):
            return Command(self.signals + (other,))
        if isinstance(other, Command):
            return Command(self.signals + other.signals)
        return NotImplemented

    @property
    def channels(self) -> tuple[str, ...]:
        """The channels commanded, in order of first appearance."""
        return tuple(dict.fromkeys(s.channel for s in self.signals))

    def evaluate(self, t: object, surfaces: Sequence[str]) -> np.ndarray:
        """Command samples, shape ``(len(t), len(surfaces))`` in degrees.

        Raises :class:`SimulationError` for a channel that is not in ``surfaces``.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        names = list(surfaces)
        out = np.zeros((t.size, len(names)))
        for s in self.signals:
            if s.channel not in names:
                raise SimulationError(f"command on unknown channel {s.channel!r}; known channels "
                                      f"(surfaces): {', '.join(names)}")
            out[:, names.index(s.channel)] += s(t)
        return out

    def spec(self) -> str:
        """The SPEC string (see :data:`SPEC_HELP`)."""
        return ",".join(s.spec() for s in self.signals) or "none"

    # -- constructors ---------------------------------------------------------
    @classmethod
    def step(cls, channel: str, amplitude_deg: float, *, at: float = 0.0) -> Command:
        """A step of ``amplitude_deg`` from ``at`` seconds on."""
        return cls((Signal(channel, "step", float(amplitude_deg), float(at)),))

    @classmethod
    def pulse(cls, channel: str, amplitude_deg: float, width_s: float, *,
              at: float = 0.0) -> Command:
        """``amplitude_deg`` during ``width_s`` seconds from ``at``."""
        return cls((Signal(channel, "pulse", float(amplitude_deg), float(at), width_s),))

    @classmethod
    def doublet(cls, channel: str, amplitude_deg: float, width_s: float, *,
                at: float = 0.0) -> Command:
        """``+amplitude_deg`` for ``width_s`` then ``-amplitude_deg`` for ``width_s``."""
        return cls((Signal(channel, "doublet", float(amplitude_deg), float(at), width_s),))

    @classmethod
    def ramp(cls, channel: str, amplitude_deg: float, rise_s: float, *,
             at: float = 0.0) -> Command:
        """From 0 to ``amplitude_deg`` linearly over ``rise_s`` seconds, then held."""
        return cls((Signal(channel, "ramp", float(amplitude_deg), float(at), rise_s),))

    @classmethod
    def sine(cls, channel: str, amplitude_deg: float, frequency_hz: float, *,
             at: float = 0.0, duration_s: float | None = None) -> Command:
        """``amplitude_deg · sin(2π f (t − at))`` from ``at`` for ``duration_s`` (or forever)."""
        return cls((Signal(channel, "sine", float(amplitude_deg), float(at), duration_s,
                           frequency_hz),))

    @classmethod
    def table(cls, channel: str, times_s: object, values_deg: object) -> Command:
        """Linear interpolation of ``(times_s, values_deg)``; end values held outside."""
        # Signal.__post_init__ converts and checks the two (any 1-D sequence of numbers)
        return cls((Signal(channel, "table",
                           times_s=times_s,  # type: ignore[arg-type]  # converted there
                           values_deg=values_deg),))  # type: ignore[arg-type]  # likewise

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], channel: str | None = None) -> Command:
        """Tables from a CSV file.

        With ``channel``: the first column is time (s) and the column headed
        ``channel`` (or, without a header, the second column) the command in deg.
        Without: the header must be ``t,CHANNEL,CHANNEL,...`` and every column
        becomes a table on that channel.
        """
        p = path_argument(path, "the command table file", error=SimulationError)
        text = read_text_file(p, "command table file", error=SimulationError)
        try:
            rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
        except csv.Error as exc:
            raise SimulationError(f"{p}: not a valid CSV file ({exc})") from None
        if not rows:
            raise SimulationError(f"{p}: the command table is empty; expected time,deg rows")
        header: list[str] | None = None
        try:
            [float(c) for c in rows[0]]
        except ValueError:
            header = [c.strip() for c in rows[0]]
            rows = rows[1:]
            seen: dict[str, int] = {}
            for k, name in enumerate(header):
                if name in seen:
                    raise SimulationError(f"{p}: the header names column {name!r} twice "
                                          f"(columns {seen[name] + 1} and {k + 1}); give each "
                                          "channel one column") from None
                seen[name] = k
        width = len(header) if header is not None else len(rows[0])
        if width < 2:
            raise SimulationError(f"{p}: expected at least two columns (time, deg); got {width}")
        data = []
        for i, r in enumerate(rows, start=2 if header else 1):
            if len(r) != width:
                raise SimulationError(f"{p}: line {i} has {len(r)} fields; expected {width}")
            try:
                data.append([float(c) for c in r])
            except ValueError:
                raise SimulationError(f"{p}: line {i} has a field that is not a number: "
                                      f"{','.join(r)!r}") from None
        arr = np.array(data, dtype=float).reshape(-1, width)
        where = str(p)
        if channel is not None:
            if header is None:
                col = 1
            elif channel in header[1:]:
                col = header.index(channel)
            elif width == 2:
                col = 1
            else:
                raise SimulationError(f"{p}: no column headed {channel!r}; header is "
                                      f"{','.join(header)}")
            try:
                return cls.table(channel, arr[:, 0], arr[:, col])
            except SimulationError as exc:
                raise SimulationError(f"{where}: {exc}") from None
        if header is None:
            raise SimulationError(f"{p}: a multi-channel table needs a header t,CHANNEL,...; "
                                  "or name the channel (CHANNEL:table:FILE)")
        out = cls()
        for k, name in enumerate(header[1:], start=1):
            try:
                out = out + cls.table(name, arr[:, 0], arr[:, k])
            except SimulationError as exc:
                raise SimulationError(f"{where}: {exc}") from None
        return out


class _CommandBatch:
    """Several commands sampled at once: :meth:`evaluate` gives ``(len(t), S, n)`` with
    ``out[:, s] == commands[s].evaluate(t, surfaces)`` — the same formulas as
    :meth:`Signal.__call__`, elementwise, and each command's signals added in the same
    order, but one array operation per kind of signal for all commands (the simulation
    of many scenarios samples its commands block by block in time)."""

    def __init__(self, commands: Sequence[Command], surfaces: Sequence[str]) -> None:
        names = list(surfaces)
        self.S, self.n = len(commands), len(names)
        # slot r holds the r-th signal of every command: within a slot each command
        # appears at most once, so its columns are distinct and may be added at once
        slots: list[dict[str, list[tuple[int, Signal]]]] = []
        for s, cmd in enumerate(commands):
            for r, sig in enumerate(cmd.signals):
                if sig.channel not in names:
                    raise SimulationError(f"command on unknown channel {sig.channel!r}; known "
                                          f"channels (surfaces): {', '.join(names)}")
                if r == len(slots):
                    slots.append({})
                slots[r].setdefault(sig.kind, []).append((s * self.n + names.index(sig.channel),
                                                          sig))
        self.plan = []
        for slot in slots:
            for kind, items in slot.items():
                sigs = [g for _, g in items]
                cols = np.array([c for c, _ in items])
                par = {"a": np.array([g.amplitude_deg for g in sigs]),
                       "t0": np.array([g.start_s for g in sigs]),
                       "d": np.array([math.inf if g.duration_s is None else g.duration_s
                                      for g in sigs]),
                       "f": np.array([g.frequency_hz or 0.0 for g in sigs])}
                par["tol"] = 1e-9 * np.maximum(1.0, np.abs(par["t0"]))
                self.plan.append((kind, cols, par, sigs))

    def evaluate(self, t: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if out is None:
            out = np.zeros((t.size, self.S, self.n))
        else:
            out.fill(0.0)
        flat = out.reshape(t.size, self.S * self.n)
        for kind, cols, p, sigs in self.plan:
            if kind == "table":
                v = np.column_stack([g(t) for g in sigs])
            else:
                tau = t[:, None] - p["t0"]
                on = tau >= -p["tol"]
                a, d, tol = p["a"], p["d"], p["tol"]
                if kind == "step":
                    v = np.where(on, a, 0.0)
                elif kind == "pulse":
                    v = np.where(on & (tau < d - tol), a, 0.0)
                elif kind == "doublet":
                    first = on & (tau < d - tol)
                    second = (tau >= d - tol) & (tau < 2 * d - tol)
                    v = np.where(first, a, np.where(second, -a, 0.0))
                elif kind == "ramp":
                    v = np.where(on, a * np.clip(tau / d, 0.0, 1.0), 0.0)
                else:                                                   # sine
                    v = np.where(on & (tau < d - tol), a * np.sin(2 * np.pi * p["f"] * tau),
                                 0.0)
            flat[:, cols] += v
        return out


def parse_command(spec: str | Command | Signal | Iterable[str] | None,
                  *, base_dir: str | os.PathLike[str] | None = None) -> Command:
    """A :class:`Command` from a SPEC string (syntax in ``SPEC_HELP``), or pass one through.

    Parameters
    ----------
    spec : str, Command, Signal, iterable of str, or None
        ``"stabilizer:step:-5@1"``; several items comma-separated, or a list of
        SPEC strings.  ``None`` or ``"none"``: no command.
    base_dir : path, optional
        Directory against which relative table file names are resolved.

    Raises
    ------
    SimulationError
        A malformed item (what was received and the expected form), a negative
        time, a non-positive duration or frequency.

    Examples
    --------
    >>> from aeroftc import parse_command
    >>> sig = parse_command("stabilizer:step:-5@1").signals[0]
    >>> sig.channel, sig.kind, sig.amplitude_deg, sig.start_s
    ('stabilizer', 'step', -5.0, 1.0)
    """
    if spec is None:
        return Command()
    if isinstance(spec, Command):
        return spec
    if isinstance(spec, Signal):
        return Command((spec,))
    if not isinstance(spec, str):
        if isinstance(spec, bytes | Mapping) or not isinstance(spec, Iterable):
            raise type_error(SimulationError)(
                f"command is {describe(spec)} ({type(spec).__name__}); expected a SPEC string "
                "such as 'stabilizer:step:-5@1', a list of them, a Command or a Signal")
        out = Command()
        for item in spec:
            out = out + parse_command(item, base_dir=base_dir)
        return out
    text = spec.strip()
    if text.lower() in ("", "none"):
        return Command()
    out = Command()
    for item in (s.strip() for s in text.split(",")):
        if not item:
            raise SimulationError(f"command {spec!r} has an empty item; expected items "
                                  "CHANNEL:KIND:ARGS[@T0] separated by commas")
        out = out + _parse_item(item, base_dir)
    return out


_FORMS = {"step": "CHANNEL:step:A[@T0]", "pulse": "CHANNEL:pulse:A:W[@T0]",
          "doublet": "CHANNEL:doublet:A:W[@T0]", "ramp": "CHANNEL:ramp:A:T[@T0]",
          "sine": "CHANNEL:sine:A:F[:D][@T0]", "table": "CHANNEL:table:FILE"}


def _parse_item(item: str, base_dir: str | os.PathLike[str] | None) -> Command:
    def resolve(path: str) -> Path:
        p = Path(path.strip())
        return p if p.is_absolute() or base_dir is None else Path(base_dir) / p

    head, sep, rest = item.partition(":")
    if not sep:
        raise SimulationError(f"command item {item!r} is malformed; expected "
                              "CHANNEL:KIND:ARGS[@T0], e.g. stabilizer:step:-5@1")
    channel = head.strip()
    if channel == "csv":
        return Command.from_csv(resolve(rest))
    kind, sep, args = rest.partition(":")
    kind = kind.strip().lower()
    if kind not in _KINDS:
        raise SimulationError(f"command item {item!r}: unknown kind {kind!r}; expected one of "
                              f"{', '.join(_KINDS)} (e.g. stabilizer:step:-5@1)")
    if not channel:
        raise SimulationError(f"command item {item!r} has no channel; expected {_FORMS[kind]}")
    if kind == "table":
        if not args.strip():
            raise SimulationError(f"command item {item!r}: no file; expected {_FORMS[kind]}")
        return Command.from_csv(resolve(args), channel)
    body, at_sep, at = args.rpartition("@") if "@" in args else (args, "", "")
    t0 = _number(at.strip(), "start time", item) if at_sep else 0.0
    if t0 < 0:
        raise SimulationError(f"command item {item!r} starts at {t0:g} s; expected a start "
                              "time >= 0")
    parts = [p.strip() for p in body.split(":")] if body.strip() else []
    want = {"step": (1, 1), "pulse": (2, 2), "doublet": (2, 2), "ramp": (2, 2),
            "sine": (2, 3)}[kind]
    if not want[0] <= len(parts) <= want[1]:
        raise SimulationError(f"command item {item!r} has {len(parts)} argument(s); expected "
                              f"{_FORMS[kind]}")
    nums = [_number(p, "argument", item) for p in parts]
    if kind == "step":
        return Command.step(channel, nums[0], at=t0)
    if kind == "sine":
        return Command.sine(channel, nums[0], nums[1], at=t0,
                            duration_s=nums[2] if len(nums) > 2 else None)
    return getattr(Command, kind)(channel, nums[0], nums[1], at=t0)
