"""Aircraft linear models: the :class:`Aircraft` record, TOML files, the built-in airliner.

An aircraft is the linear model of paper 1, eq. (1),

    x' = A x + B u,    y = C x + D u,

with ``m`` states, ``n`` control surfaces (the columns of ``B``), the position
limits of every surface in degrees and, optionally, rate limits (deg/s) and
first-order actuator time constants (s).

File format (TOML)::

    name = "my aircraft"
    source = "where the numbers come from"
    states = ["V", "alpha", ...]            # m names
    surfaces = ["elevator", ...]            # n names
    outputs = ["alpha", ...]                # optional, one per row of C
    A = [[...], ...]                        # m x m
    B = [[...], ...]                        # m x n
    C = [[...], ...]                        # optional (default: identity, y = x)
    D = [[...], ...]                        # optional (default: zeros)

    [limits_deg]                            # optional per surface: [lower, upper]
    elevator = [-27.0, 22.0]                # (a surface not listed is unlimited)

    [rate_limits_deg_s]                     # optional per surface
    elevator = 60.0

    [actuator_time_constants_s]             # optional per surface (0 = ideal actuator)
    elevator = 0.05
"""

from __future__ import annotations

import functools
import math
import os
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._io import write_atomic
from ._validation import (
    bad_number,
    check_limits,
    describe,
    finite_matrix,
    finite_vector,
    path_argument,
    read_text_file,
    unique_names,
)
from .errors import ModelError, type_error

__all__ = ["Aircraft", "airliner", "load_model", "save_model"]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False, init=False)
class Aircraft:
    """A linear aircraft model with named states and control surfaces.

    Parameters
    ----------
    A : array_like, shape (m, m)
        State matrix of paper 1, eq. (1).
    B : array_like, shape (m, n)
        Control effectiveness matrix (one column per surface).
    C, D : array_like, optional
        Output equation ``y = C x + D u``; default ``C = I``, ``D = 0``.
    states, surfaces, outputs : sequence of str, optional
        Unique names; defaults ``x0..``, ``u0..``, and the state names when ``C = I``.
    lower_deg, upper_deg : array_like, shape (n,), optional
        Surface position limits in degrees (``-inf``/``inf`` = unlimited); each
        lower limit must lie strictly below its upper limit.
    rate_limits_deg_s : array_like, shape (n,), optional
        Surface rate limits in deg/s (``inf`` = none); positive.
    time_constants_s : array_like, shape (n,), optional
        First-order actuator time constants in s (0 = ideal actuator).
    name, source : str
        A label and a note on where the numbers come from.

    Examples
    --------
    >>> import aeroftc
    >>> ac = aeroftc.airliner()
    >>> ac.n_states, ac.n_surfaces
    (8, 8)
    >>> ac.limits_of("stabilizer")
    (-12.0, 5.0)
    """

    # The fields hold the validated, filled-in values (``__init__`` converts and
    # checks the arguments and fills the defaults), so none of them is ``None``
    # except the two optional actuator descriptions.
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    surfaces: tuple[str, ...]
    outputs: tuple[str, ...]
    lower_deg: np.ndarray
    upper_deg: np.ndarray
    rate_limits_deg_s: np.ndarray | None
    time_constants_s: np.ndarray | None
    name: str
    source: str
    _where: str = field(repr=False, compare=False)

    def __init__(
        self,
        A: ArrayLike,
        B: ArrayLike,
        C: ArrayLike | None = None,
        D: ArrayLike | None = None,
        states: Sequence[str] | None = None,
        surfaces: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
        lower_deg: ArrayLike | None = None,
        upper_deg: ArrayLike | None = None,
        rate_limits_deg_s: ArrayLike | None = None,
        time_constants_s: ArrayLike | None = None,
        name: str = "aircraft",
        source: str = "",
        _where: str = "",
    ) -> None:
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "source", source)
        object.__setattr__(self, "_where", _where)
        w = _where
        a_mat = finite_matrix(A, "A", error=ModelError, where=w)
        m = a_mat.shape[0]
        if a_mat.shape != (m, m):
            raise ModelError(f"{w + ': ' if w else ''}A must be square; got shape {a_mat.shape}")
        b_mat = finite_matrix(B, "B", error=ModelError, shape=(m, None), where=w)
        n = b_mat.shape[1]
        if n == 0:
            raise ModelError(f"{w + ': ' if w else ''}B has no columns; expected one per surface")
        c_mat = np.eye(m) if C is None else finite_matrix(
            C, "C", error=ModelError, shape=(None, m), where=w)
        p = c_mat.shape[0]
        d_mat = np.zeros((p, n)) if D is None else finite_matrix(
            D, "D", error=ModelError, shape=(p, n), where=w)
        state_names = unique_names(states, m, "states", "x", error=ModelError, where=w)
        surface_names = unique_names(surfaces, n, "surfaces", "u", error=ModelError, where=w)
        if outputs is None and C is None:
            output_names = state_names
        else:
            output_names = unique_names(outputs, p, "outputs", "y", error=ModelError, where=w)
        lo = np.full(n, -np.inf) if lower_deg is None else finite_vector(
            lower_deg, "lower_deg", error=ModelError, size=n, where=w, allow_inf=True)
        hi = np.full(n, np.inf) if upper_deg is None else finite_vector(
            upper_deg, "upper_deg", error=ModelError, size=n, where=w, allow_inf=True)
        check_limits(lo, hi, surface_names, error=ModelError, where=w)
        rate = None
        if rate_limits_deg_s is not None:
            rate = finite_vector(rate_limits_deg_s, "rate_limits_deg_s", error=ModelError,
                                 size=n, where=w, allow_inf=True)
            if (rate <= 0).any():
                k = int(np.argmax(rate <= 0))
                raise ModelError(f"{w + ': ' if w else ''}rate limit of surface "
                                 f"{surface_names[k]!r} is {rate[k]:g} deg/s; expected > 0 "
                                 "(use inf for no rate limit)")
        tau = None
        if time_constants_s is not None:
            tau = finite_vector(time_constants_s, "time_constants_s", error=ModelError,
                                size=n, where=w)
            if (tau < 0).any():
                k = int(np.argmax(tau < 0))
                raise ModelError(f"{w + ': ' if w else ''}actuator time constant of surface "
                                 f"{surface_names[k]!r} is {tau[k]:g} s; expected >= 0")
        for attr, val in (("A", a_mat), ("B", b_mat), ("C", c_mat), ("D", d_mat),
                          ("lower_deg", lo), ("upper_deg", hi)):
            object.__setattr__(self, attr, _frozen(val))
        object.__setattr__(self, "rate_limits_deg_s", None if rate is None else _frozen(rate))
        object.__setattr__(self, "time_constants_s", None if tau is None else _frozen(tau))
        object.__setattr__(self, "states", state_names)
        object.__setattr__(self, "surfaces", surface_names)
        object.__setattr__(self, "outputs", output_names)
        if not isinstance(name, str):
            raise ModelError(f"{w + ': ' if w else ''}name must be a string; got {name!r}")

    # -- sizes and look-ups -------------------------------------------------
    @property
    def n_states(self) -> int:
        """Number of states ``m``."""
        return int(self.A.shape[0])

    @property
    def n_surfaces(self) -> int:
        """Number of control surfaces ``n`` (columns of B)."""
        return int(self.B.shape[1])

    @property
    def n_outputs(self) -> int:
        """Number of outputs (rows of C)."""
        return int(self.C.shape[0])

    def surface_index(self, name: str) -> int:
        """Index of surface ``name``; :class:`ModelError` listing the known names otherwise."""
        try:
            return self.surfaces.index(name)
        except ValueError:
            raise ModelError(f"unknown surface {name!r} in model {self.name!r}; known surfaces: "
                             f"{', '.join(self.surfaces)}") from None

    def state_index(self, name: str) -> int:
        """Index of state ``name``; :class:`ModelError` listing the known names otherwise."""
        try:
            return self.states.index(name)
        except ValueError:
            raise ModelError(f"unknown state {name!r} in model {self.name!r}; known states: "
                             f"{', '.join(self.states)}") from None

    def limits_of(self, surface: str) -> tuple[float, float]:
        """Position limits ``(lower, upper)`` of one surface, in degrees."""
        k = self.surface_index(surface)
        return float(self.lower_deg[k]), float(self.upper_deg[k])

    @property
    def limits_deg(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` position limits of every surface, in degrees."""
        return self.lower_deg, self.upper_deg

    # -- conversions ---------------------------------------------------------
    @classmethod
    def from_statespace(cls, sys: Any, **kwargs: Any) -> Aircraft:
        """An Aircraft from a continuous python-control ``StateSpace``.

        Signal names are taken from the system; ``kwargs`` (limits, name, ...)
        are passed to the constructor.
        """
        if getattr(sys, "dt", 0) not in (0, None):
            raise ModelError(f"the StateSpace is discrete (dt={sys.dt}); an Aircraft is a "
                             "continuous-time model")
        for attr in ("A", "B", "C", "D"):
            if not hasattr(sys, attr):
                raise ModelError(f"expected a python-control StateSpace; got "
                                 f"{type(sys).__name__} without {attr!r}")
        names: dict[str, Any] = {"states": list(sys.state_labels),
                                 "surfaces": list(sys.input_labels),
                                 "outputs": list(sys.output_labels)}
        names.update({k: kwargs.pop(k) for k in list(kwargs) if k in names})
        kwargs.setdefault("name", getattr(sys, "name", "aircraft") or "aircraft")
        return cls(A=sys.A, B=sys.B, C=sys.C, D=sys.D, **names, **kwargs)

    def to_statespace(self) -> Any:
        """The model as a python-control ``StateSpace`` with named signals."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, states=list(self.states),
                          inputs=list(self.surfaces), outputs=list(self.outputs),
                          name=self.name)

    def to_dict(self) -> dict[str, Any]:
        """A plain dictionary in the TOML file layout (see the module docstring)."""
        d: dict[str, Any] = {"name": self.name, "source": self.source,
                             "states": list(self.states), "surfaces": list(self.surfaces),
                             "A": self.A.tolist(), "B": self.B.tolist()}
        if not (self.C.shape == (self.n_states, self.n_states)
                and np.array_equal(self.C, np.eye(self.n_states))
                and tuple(self.outputs) == tuple(self.states)):
            d["outputs"] = list(self.outputs)
            d["C"] = self.C.tolist()
        if np.any(self.D != 0):
            d["D"] = self.D.tolist()
        lims = {s: [float(lo), float(hi)] for s, lo, hi in
                zip(self.surfaces, self.lower_deg, self.upper_deg, strict=True)
                if math.isfinite(lo) or math.isfinite(hi)}
        if lims:
            d["limits_deg"] = {s: [_toml_float(v) for v in lh] for s, lh in lims.items()}
        if self.rate_limits_deg_s is not None:
            d["rate_limits_deg_s"] = {s: _toml_float(r) for s, r in
                                      zip(self.surfaces, self.rate_limits_deg_s, strict=True)}
        if self.time_constants_s is not None:
            d["actuator_time_constants_s"] = {s: float(t) for s, t in
                                              zip(self.surfaces, self.time_constants_s,
                                                  strict=True)}
        return d


def _shown(v: object) -> str:
    text = repr(v)
    return text if len(text) <= 80 else text[:77] + "..."


def _toml_float(v: float) -> float:
    return float(v)  # tomllib reads inf/-inf; tomli_w writes them as inf/-inf


_KNOWN_KEYS = {"name", "source", "states", "surfaces", "outputs", "A", "B", "C", "D",
               "limits_deg", "rate_limits_deg_s", "actuator_time_constants_s"}


def model_from_dict(data: dict[str, Any], *, where: str = "model") -> Aircraft:
    """Build an :class:`Aircraft` from a dictionary in the TOML layout.

    Raises :class:`ModelError` naming ``where`` (a file name), the field, what
    was found and what was expected.
    """
    if not isinstance(data, dict):
        raise ModelError(f"{where}: expected a table of model fields; got {type(data).__name__}")
    unknown = sorted(set(data) - _KNOWN_KEYS)
    if unknown:
        raise ModelError(f"{where}: unknown field(s) {', '.join(map(repr, unknown))}; expected "
                         f"only {', '.join(sorted(_KNOWN_KEYS))}")
    for key in ("A", "B", "surfaces", "states"):
        if key not in data:
            raise ModelError(f"{where}: missing required field {key!r}")
    surfaces = data["surfaces"]
    if not isinstance(surfaces, list):
        raise ModelError(f"{where}: field 'surfaces' must be a list of names; got {surfaces!r}")
    n = len(surfaces)

    def per_surface(key: str, default: float, pair: bool) -> np.ndarray | None:
        table = data.get(key)
        if table is None:
            return None
        if not isinstance(table, dict):
            raise ModelError(f"{where}: field {key!r} must be a table keyed by surface name; "
                             f"got {table!r}")
        out = np.full((n, 2), [-np.inf, np.inf]) if pair else np.full(n, default)
        for s, v in table.items():
            if s not in surfaces:
                raise ModelError(f"{where}: {key}.{s}: unknown surface {s!r}; known surfaces: "
                                 f"{', '.join(map(str, surfaces))}")
            k = surfaces.index(s)
            if pair:
                if (not isinstance(v, list) or len(v) != 2
                        or any(bad_number(x) is not None for x in v)):
                    why = ("" if not isinstance(v, list) or len(v) != 2 else
                           " (" + "; ".join(str(bad_number(x)) for x in v
                                            if bad_number(x) is not None) + ")")
                    raise ModelError(f"{where}: {key}.{s} is {_shown(v)}{why}; expected "
                                     "[lower, upper], two numbers in degrees, e.g. [-25, 25]")
                if any(math.isnan(float(x)) for x in v):
                    raise ModelError(f"{where}: {key}.{s} is {v!r}; expected numbers, not nan")
                out[k] = [float(v[0]), float(v[1])]
            else:
                if bad_number(v) is not None or math.isnan(float(v)):
                    raise ModelError(f"{where}: {key}.{s} is {_shown(v)}; expected a number")
                out[k] = float(v)
        return out

    lims = per_surface("limits_deg", 0.0, True)
    rates = per_surface("rate_limits_deg_s", np.inf, False)
    taus = per_surface("actuator_time_constants_s", 0.0, False)
    for key in ("name", "source"):
        if key in data and not isinstance(data[key], str):
            raise ModelError(f"{where}: field {key!r} must be a string; got {data[key]!r}")
    return Aircraft(
        A=data["A"], B=data["B"], C=data.get("C"), D=data.get("D"),
        states=data["states"], surfaces=surfaces, outputs=data.get("outputs"),
        lower_deg=None if lims is None else lims[:, 0],
        upper_deg=None if lims is None else lims[:, 1],
        rate_limits_deg_s=rates, time_constants_s=taus,
        name=data.get("name", Path(where).stem), source=data.get("source", ""),
        _where=where,
    )


def load_model(path: str | os.PathLike[str]) -> Aircraft:
    """Load an aircraft model from a TOML file (layout in the module docstring).

    Raises
    ------
    ModelError
        The file is missing, is not valid TOML, or a field is missing, of the
        wrong shape, non-finite, a duplicate name, an unknown surface, or a
        lower limit not below the upper one.  The message names the file and field.
    """
    p = path_argument(path, "the model file", error=ModelError)
    text = read_text_file(p, "model file", error=ModelError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{p}: not a valid TOML file ({exc})") from None
    return model_from_dict(data, where=str(p))


def save_model(model: Aircraft, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write ``model`` to a TOML file that :func:`load_model` reads back exactly.

    The file is written atomically (a temporary file, then a rename).  An
    existing file is kept unless ``overwrite=True``.
    """
    import tomli_w

    if not isinstance(model, Aircraft):
        raise type_error(ModelError)(f"save_model: model is {describe(model)} "
                                     f"({type(model).__name__}); expected an aeroftc.Aircraft")
    return write_atomic(path, tomli_w.dumps(model.to_dict()), overwrite=overwrite,
                        error=ModelError)


def airliner() -> Aircraft:
    """Paper 1's example airliner, exactly as printed.

    Eight states ``V, alpha, theta, omega_z, beta, omega_x, omega_y, gamma``;
    eight surfaces ``elevator_left, elevator_right, stabilizer, rudder,
    aileron_left, aileron_right, spoiler_left, spoiler_right`` with limits
    (deg) elevators -27..22, stabilizer -12..5, rudder -27..27, ailerons
    -27..15, spoilers 0..55 (Kulchak, Kosyanchuk, Zybin 2018, section "Example").
    The matrices are kept as printed, including the last row of A
    (``gamma' = omega_y - 0.1087 gamma``; see ``docs/papers.md``).
    """
    return model_from_dict(_airliner_table(), where="aeroftc/data/airliner.toml")


@functools.cache
def _airliner_table() -> dict[str, Any]:
    """``data/airliner.toml`` parsed once (read only: :func:`model_from_dict` copies it)."""
    ref = resources.files("aeroftc").joinpath("data/airliner.toml")
    return tomllib.loads(ref.read_text(encoding="utf-8"))
