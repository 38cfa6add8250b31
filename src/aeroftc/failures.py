"""Actuator failures: from names, indices or effectiveness vectors to ``f``.

Paper 1 writes the failure matrix ``F = diag(f_1 .. f_n)`` with ``f_k = 1``
for a healthy and ``f_k = 0`` for a failed surface, and ``B_f = B F``.  aeroftc
also accepts a partial loss of effectiveness, ``0 <= f_k <= 1`` (a surface
that still moves but produces only ``f_k`` of its moment, e.g. a damaged
panel); every formula of paper 1 holds unchanged with this ``F``, and only the
rows of surfaces with ``f_k = 0`` are removed from the reconfiguration matrix
(no command is sent to a surface that is gone).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from ._validation import bad_number, describe
from .errors import FailureError, type_error

__all__ = ["Failure", "parse_failures"]


@dataclass(frozen=True, eq=False)
class Failure:
    """A resolved failure set.

    Two failures are equal when they name the same surfaces and have the same
    effectiveness vector; ``parse_failures(f.label(), f.surfaces) == f``.

    Attributes
    ----------
    effectiveness : ndarray, shape (n,)
        ``f`` of paper 1 (diagonal of ``F``), each in [0, 1].
    surfaces : tuple of str
        Names of all surfaces.
    """

    effectiveness: np.ndarray
    surfaces: tuple[str, ...]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Failure):
            return NotImplemented
        return (tuple(self.surfaces) == tuple(other.surfaces)
                and np.array_equal(self.effectiveness, other.effectiveness))

    def __hash__(self) -> int:
        return hash((tuple(self.surfaces),
                     (np.asarray(self.effectiveness, dtype=float) + 0.0).tobytes()))  # −0 → 0

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of surfaces with any loss of effectiveness (``f < 1``)."""
        return tuple(s for s, f in zip(self.surfaces, self.effectiveness, strict=True) if f < 1)

    @property
    def lost(self) -> np.ndarray:
        """Boolean mask of surfaces that are completely gone (``f = 0``)."""
        return self.effectiveness == 0

    @property
    def F(self) -> np.ndarray:  # noqa: N802 - the paper's symbol
        """The failure matrix ``F = diag(f)`` of paper 1."""
        return np.diag(self.effectiveness)

    def label(self) -> str:
        """A short label such as ``stabilizer`` or ``rudder@0.5`` (``none``: no failure).

        It is the text form :func:`parse_failures` reads back: the effectiveness is
        written in full (the shortest text that reads back as the same float).
        """
        parts = []
        for s, f in zip(self.surfaces, self.effectiveness, strict=True):
            if f == 0:
                parts.append(s)
            elif f < 1:
                parts.append(f"{s}@{float(f)!r}")
        return ",".join(parts) if parts else "none"


def parse_failures(
    failed: object,
    surfaces: Sequence[str],
) -> Failure:
    """Resolve a failure specification against the surface names.

    Parameters
    ----------
    failed : str, int, sequence of str/int, mapping, or array of floats
        * a surface name (``"stabilizer"``), a comma-separated list of names
          (``"stabilizer,rudder"``) or an index; in the text form ``NAME@F`` gives a
          partial effectiveness (``"rudder@0.5,stabilizer"``), the form of
          :meth:`Failure.label` (``"none"``: no failure, unless a surface is so named);
        * a list of names and/or indices (each surface fails completely);
        * a mapping ``{name_or_index: f}`` for partial effectiveness
          (``{"rudder": 0.5}``);
        * a float array of length ``n``: the effectiveness vector ``f`` itself.
        ``None`` or an empty list means no failure.
    surfaces : sequence of str
        The model's surface names.

    Returns
    -------
    Failure

    Raises
    ------
    FailureError
        Unknown or duplicate names, indices out of range, ``f`` outside
        [0, 1] or non-finite, or every surface failed.
    """
    names = () if isinstance(surfaces, str) or not isinstance(surfaces, Iterable) \
        else tuple(surfaces)
    if not names or not all(isinstance(x, str) for x in names):
        raise type_error(FailureError)(
            f"surfaces is {describe(surfaces)}; expected the model's surface names (a list "
            "of strings, e.g. model.surfaces)")
    n = len(names)
    f = np.ones(n)

    def index_of(item: object) -> int:
        if isinstance(item, bool):
            raise FailureError(f"failure {item!r} is a boolean; expected a surface name or index")
        if isinstance(item, int | np.integer):
            k = int(item)
            if not 0 <= k < n:
                raise FailureError(f"failed surface index {k} is out of range; expected "
                                   f"0..{n - 1} for the {n} surfaces {', '.join(names)}")
            return k
        if isinstance(item, str):
            key = item.strip()
            if key in names:
                return names.index(key)
            raise FailureError(f"unknown surface {key!r}; known surfaces: {', '.join(names)}")
        raise type_error(FailureError)(f"failure {describe(item)} of type "
                                       f"{type(item).__name__}; expected a surface name or index")

    def mark(items: Iterable[tuple[object, float]]) -> None:
        seen: dict[int, object] = {}
        for item, value in items:
            k = index_of(item)
            if k in seen:
                hint = (" (for an effectiveness vector give floats, e.g. [1.0, 0.0, ...])"
                        if not isinstance(item, str) else "")
                raise FailureError(f"surface {names[k]!r} is named twice in the failure list "
                                   f"({seen[k]!r} and {item!r}); name each failed surface "
                                   f"once{hint}")
            seen[k] = item
            if bad_number(value) is not None:
                raise type_error(FailureError)(
                    f"effectiveness of {names[k]!r} is {bad_number(value)}; expected a "
                    "number in [0, 1] (0 = failed, 1 = healthy)")
            v = float(value)
            if not np.isfinite(v) or not 0.0 <= v <= 1.0:
                raise FailureError(f"effectiveness of {names[k]!r} is {value!r}; expected a number "
                                   "in [0, 1] (0 = failed, 1 = healthy)")
            f[k] = v

    if failed is None:
        pass
    elif isinstance(failed, Failure):
        if tuple(failed.surfaces) != names:
            raise FailureError("the Failure was resolved for other surfaces "
                               f"({', '.join(failed.surfaces)}); expected {', '.join(names)}")
        f = np.array(failed.effectiveness, dtype=float)
    elif isinstance(failed, str) and failed.strip() == "none" and "none" not in names:
        pass
    elif isinstance(failed, str):
        items = [s for s in failed.split(",") if s.strip()]
        if not items:
            raise FailureError(f"failure list {failed!r} names no surface; expected names such "
                               f"as {names[0]!r}")
        mark(_text_item(s) for s in items)
    elif isinstance(failed, Mapping):
        mark(failed.items())
    elif isinstance(failed, np.ndarray) and failed.dtype.kind == "f" or (
            isinstance(failed, Sequence) and not isinstance(failed, str) and len(failed) == n
            and all(isinstance(v, Real) and not isinstance(v, bool) for v in failed)
            and any(not isinstance(v, Integral) for v in failed)):
        arr = np.asarray(failed, dtype=float)
        if arr.shape != (n,):
            raise FailureError(f"effectiveness vector has shape {arr.shape}; expected ({n},), one "
                               f"entry per surface ({', '.join(names)})")
        bad = ~np.isfinite(arr) | (arr < 0) | (arr > 1)
        if bad.any():
            k = int(np.argmax(bad))
            raise FailureError(f"effectiveness of {names[k]!r} is {float(arr[k])}; expected a "
                               "number in [0, 1] (0 = failed, 1 = healthy)")
        f = arr.copy()
    elif isinstance(failed, int | np.integer):
        mark([(failed, 0.0)])
    elif isinstance(failed, Iterable):
        mark((item, 0.0) for item in failed)
    else:
        raise type_error(FailureError)(
            f"cannot read the failure specification {describe(failed)} "
            f"({type(failed).__name__}); expected names, indices, a {{name: effectiveness}} "
            "mapping or an effectiveness vector")
    if np.all(f == 0):
        raise FailureError(f"every surface has failed ({', '.join(names)}); nothing is left to "
                           "reconfigure onto")
    f.setflags(write=False)
    return Failure(effectiveness=f, surfaces=names)


def _text_item(item: str) -> tuple[str, float]:
    """``"rudder"`` → (rudder, 0.0); ``"rudder@0.5"`` → (rudder, 0.5)."""
    if "@" not in item:
        return item, 0.0
    name, _, val = item.partition("@")
    try:
        return name, float(val)
    except ValueError:
        raise FailureError(f"failure {item.strip()!r}: effectiveness {val.strip()!r} is not a "
                           "number; expected NAME or NAME@F with F in [0, 1] (0 = failed, "
                           "1 = healthy), e.g. 'rudder@0.5'") from None
