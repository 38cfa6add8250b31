"""The one result contract every aeroftc result class follows (private).

A result class is a frozen dataclass decorated with :func:`result`.  The
decorator gives it

* a short ``__repr__``: the class name, scalar fields with their values, and
  for arrays, sequences and nested results only their shape or length — never
  the data (``repr(Reconfiguration)`` was 32,600 characters before);
* a ``to_dict()`` whose output is always strict JSON (:func:`json_safe`):
  numpy arrays become lists, complex numbers ``[re, im]``, non-finite floats
  ``None`` (JSON has no ``inf``/``NaN``; ``json.dumps(..., allow_nan=False)``
  accepts every result).  A class that writes its own ``to_dict`` keeps its
  keys; the decorator only cleans what it returns.  A class without one gets
  the dataclass fields.

This module is private; the contract is public (docs/api.md).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

import numpy as np

__all__ = ["json_safe", "no_axes", "result", "short_repr"]

T = TypeVar("T", bound=type)

_MAX_SEQ = 6          # a tuple/list of scalars up to this length is shown in full
_MAX_STR = 60         # longer strings are cut


def json_safe(obj: Any) -> Any:
    """``obj`` as strict-JSON-ready Python data.

    numpy arrays and scalars → lists and Python numbers; complex → ``[re, im]``;
    non-finite floats → ``None``; tuples → lists; nested results → their
    ``to_dict()``; mapping keys → ``str``.

    Examples
    --------
    >>> json_safe({"gm": float("inf"), "w": np.array([1.0, np.nan]), "p": 1 + 2j})
    {'gm': None, 'w': [1.0, None], 'p': [1.0, 2.0]}
    """
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, int | np.integer) and not isinstance(obj, np.bool_):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, float | np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, complex | np.complexfloating):
        return [json_safe(float(obj.real)), json_safe(float(obj.imag))]
    if isinstance(obj, np.ndarray):
        # (float64 and narrower: a longdouble array's tolist() gives np.longdouble items)
        if obj.dtype.kind in "biu" or (obj.dtype.kind == "f" and obj.dtype.itemsize <= 8
                                       and bool(np.isfinite(obj).all())):
            return obj.tolist()   # already plain: Python bools, ints, finite floats
        return json_safe(obj.tolist())
    if isinstance(obj, Mapping):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        if all(type(v) is float for v in obj):   # the common leaf: no call per number
            return [v if math.isfinite(v) else None for v in obj]
        return [json_safe(v) for v in obj]
    to_dict = getattr(obj, "to_dict", None)
    if callable(to_dict):
        return json_safe(to_dict())
    if type(obj).__name__ == "Aircraft":
        return obj.name          # an Aircraft inside a result: named, not dumped
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: json_safe(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if f.repr}
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def _brief(value: Any) -> str | None:
    """A short text for one field, or None to leave the field out."""
    if value is None or isinstance(value, bool | int | np.integer | np.bool_):
        return repr(value.item() if isinstance(value, np.generic) else value)
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    if isinstance(value, complex | np.complexfloating):
        return f"{complex(value):.4g}"
    if isinstance(value, str):
        return repr(value if len(value) <= _MAX_STR else value[:_MAX_STR - 1] + "…")
    if isinstance(value, np.ndarray):
        if value.size <= _MAX_SEQ and value.ndim <= 1 and value.dtype.kind in "biuf":
            return np.array2string(value, precision=4, separator=", ")
        return f"<array {'x'.join(map(str, value.shape)) or 'scalar'} {value.dtype}>"
    if isinstance(value, list | tuple):
        if len(value) <= _MAX_SEQ and all(
                isinstance(v, bool | int | float | str | np.number | type(None)) for v in value):
            inner = ", ".join(_brief(v) or "…" for v in value)
            return f"({inner}{',' if len(value) == 1 else ''})" if isinstance(value, tuple) \
                else f"[{inner}]"
        kinds = sorted({type(v).__name__ for v in value})
        return f"<{len(value)} × {'/'.join(kinds) or 'item'}>"
    if isinstance(value, Mapping):
        return f"<dict of {len(value)}>"
    return f"<{type(value).__name__}>"


def short_repr(obj: Any) -> str:
    """``ClassName(field=value, ...)`` with arrays and nested results summarised."""
    parts = []
    for f in dataclasses.fields(obj):
        if not f.repr or f.name.startswith("_"):
            continue
        text = _brief(getattr(obj, f.name))
        if text is not None:
            parts.append(f"{f.name}={text}")
    return f"{type(obj).__name__}({', '.join(parts)})"


def no_axes(obj: Any, ax: object) -> None:
    """For a ``.plot`` whose figure has several axes: it always draws a new one, so ``ax``
    must be None (a ``TypeError`` naming the class otherwise)."""
    if ax is not None:
        raise TypeError(f"{type(obj).__name__}.plot draws a new figure of several axes; ax= is "
                        f"not accepted (got {type(ax).__name__}); pass ax=None")


def result(cls: T) -> T:
    """Class decorator: the result contract (short repr, strict-JSON ``to_dict``)."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"@result expects a dataclass, got {cls.__name__}")
    cls.__repr__ = short_repr  # type: ignore[method-assign]  # the contract replaces it
    # the class's own to_dict, or one it inherits from another result class
    own: Callable[..., Any] | None = cls.__dict__.get("to_dict") or getattr(cls, "to_dict", None)
    if own is None:
        def to_dict(self: Any) -> dict[str, Any]:
            """JSON-ready dictionary of the fields (strict JSON: non-finite as None)."""
            return {f.name: json_safe(getattr(self, f.name)) for f in dataclasses.fields(self)
                    if f.repr and not f.name.startswith("_")}
    else:
        @functools.wraps(own)
        def to_dict(self: Any, *args: Any, **kwargs: Any) -> dict[str, Any]:
            out: dict[str, Any] = json_safe(own(self, *args, **kwargs))
            return out
    cls.to_dict = to_dict  # type: ignore[attr-defined]  # added to any dataclass type
    return cls
