"""Private helpers that turn user input into checked numpy arrays.

Each helper raises the error class it is given, with a message naming the
argument, what was received and what was expected.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from .errors import AeroftcError, type_error

_FLOAT_MAX = float(np.finfo(float).max)


def describe(x: object) -> str:
    text = repr(x)
    if isinstance(x, int) and len(text) > 30:
        return f"an integer of {len(text.lstrip('-'))} digits"
    return text if len(text) <= 60 else text[:57] + "..."


def bad_number(x: object) -> str | None:
    """Why ``x`` is not a real number a float can hold, or None when it is one."""
    if isinstance(x, bool | np.bool_):
        return f"{x!r} (a boolean)"
    if isinstance(x, int | np.integer):
        if abs(int(x)) > _FLOAT_MAX:
            return f"{describe(x)}, beyond the float range (±1.8e308)"
        return None
    if isinstance(x, float | np.floating):
        return None
    if isinstance(x, complex | np.complexfloating):
        return f"{x!r} (complex)"
    return f"{describe(x)} ({type(x).__name__})"


def _walk(value: object, path: str, depth: int = 0) -> tuple[str, str] | None:
    """The first entry of a nested list that is not a real number: (position, why)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":
            return None
        if value.dtype.kind == "O":
            return _walk(value.tolist(), path, depth)
        return (path, f"an array of dtype {value.dtype}")
    if isinstance(value, list | tuple):
        if depth > 3:
            return None
        for k, v in enumerate(value):
            bad = _walk(v, f"{path}[{k}]", depth + 1)
            if bad is not None:
                return bad
        return None
    why = bad_number(value)
    return None if why is None else (path, why)


def real_array(value: object, name: str, *, error: type[AeroftcError],
               prefix: str = "") -> np.ndarray:
    """``value`` as a float array, refusing booleans, complex numbers, strings, ``None``,
    integers beyond the float range and ragged lists (numpy would convert or crash)."""
    if isinstance(value, np.ndarray):
        kind = value.dtype.kind
        if kind in "iuf":
            return np.array(value, dtype=float)
        if kind == "c" and not np.any(value.imag):
            return np.array(value.real, dtype=float)
        if kind != "O":
            what = {"b": "booleans", "c": "complex numbers", "U": "strings",
                    "S": "bytes"}.get(kind, f"values of dtype {value.dtype}")
            raise type_error(error)(f"{prefix}{name} holds {what}; expected real numbers")
        value = value.tolist()
    if isinstance(value, str | bytes | dict | set) or value is None:
        raise type_error(error)(f"{prefix}{name} is {describe(value)}; expected "
                                "numbers (a number or a list of lists of numbers)")
    bad = _walk(value, name)
    if bad is not None:
        where, why = bad
        raise type_error(error)(f"{prefix}{where} is {why}; expected a real number")
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        if isinstance(value, list | tuple) and value and all(
                isinstance(r, list | tuple) for r in value):
            lengths = [len(r) for r in value]
            if len(set(lengths)) > 1:
                j = next(k for k, n in enumerate(lengths) if n != lengths[0])
                raise error(f"{prefix}{name} is ragged: row 0 has {lengths[0]} entries, row "
                            f"{j} has {lengths[j]}; every row must have the same length") \
                    from None
        raise error(f"{prefix}{name} must be an array of numbers; could not convert it "
                    f"({str(exc).split('.')[0]})") from None


def path_argument(value: object, what: str, *, error: type[AeroftcError]) -> Path:
    """A file name given by the user: a non-empty ``str`` or path-like, else ``error``."""
    if isinstance(value, bytes):
        value = os.fsdecode(value)
    if not isinstance(value, str | os.PathLike):
        raise type_error(error)(f"{what} is {describe(value)} ({type(value).__name__}); "
                                "expected a file name (a string or pathlib.Path)")
    if str(value).strip() == "" or "\x00" in str(value):
        raise error(f"{what} is {str(value)!r:.80}; expected a file name (non-empty, without "
                    "NUL characters)")
    return Path(value)


def read_text_file(path: Path, what: str, *, error: type[AeroftcError]) -> str:
    """The UTF-8 text of a user's file, or ``error`` saying why it cannot be read."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise error(f"{path}: cannot read the {what}: file not found") from None
    except IsADirectoryError:
        raise error(f"{path} is a directory; expected a {what}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: the {what} is not UTF-8 text (byte {data[exc.start]:#04x} at "
                    f"offset {exc.start}); save it as UTF-8") from None


def real_number(value: object, name: str, *, error: type[AeroftcError],
                finite: bool = True, where: str = "") -> float:
    """``value`` as a float: a real number (not a boolean, string or NaN; finite unless told)."""
    prefix = f"{where}: " if where else ""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    why = bad_number(value)
    if why is not None:
        raise type_error(error)(f"{prefix}{name} is {why}; expected a real number")
    v = float(value)  # type: ignore[arg-type]  # bad_number() accepted it
    if np.isnan(v) or (finite and np.isinf(v)):
        raise error(f"{prefix}{name} is {v}; expected a {'finite ' if finite else ''}number")
    return v


def finite_matrix(
    value: object,
    name: str,
    *,
    error: type[AeroftcError],
    shape: tuple[int | None, int | None] | None = None,
    where: str = "",
) -> np.ndarray:
    """Return ``value`` as a finite 2-D float array, or raise ``error``."""
    prefix = f"{where}: " if where else ""
    arr = real_array(value, name, error=error, prefix=prefix)
    if arr.ndim == 1 and shape is not None and shape[0] == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise error(f"{prefix}{name} must be a 2-D array (rows x columns); got {arr.ndim}-D "
                    f"with shape {arr.shape}")
    if shape is not None:
        for axis, (want, got) in enumerate(zip(shape, arr.shape, strict=True)):
            if want is not None and want != got:
                kind = "rows" if axis == 0 else "columns"
                raise error(
                    f"{prefix}{name} has shape {arr.shape}; expected {want} {kind} "
                    f"(shape {tuple('any' if s is None else s for s in shape)})"
                )
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise error(
            f"{prefix}{name} has a non-finite entry {float(arr[i, j])} at row {i}, column {j}; "
            "every entry must be a finite number"
        )
    return arr


def finite_vector(
    value: object,
    name: str,
    *,
    error: type[AeroftcError],
    size: int | None = None,
    where: str = "",
    allow_inf: bool = False,
) -> np.ndarray:
    """Return ``value`` as a 1-D float array (finite unless ``allow_inf``)."""
    prefix = f"{where}: " if where else ""
    arr = real_array(value, name, error=error, prefix=prefix)
    if arr.ndim == 0:
        arr = arr[None]
    if arr.ndim != 1:
        raise error(f"{prefix}{name} must be 1-D; got shape {arr.shape}")
    if size is not None and arr.size != size:
        raise error(f"{prefix}{name} has {arr.size} entries; expected {size}")
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if bad.any():
        k = int(np.argmax(bad))
        raise error(f"{prefix}{name} has a non-finite entry {float(arr[k])} at position {k}; "
                    "entries must be finite numbers")
    return arr


def unique_names(
    names: Sequence[object] | None,
    count: int,
    what: str,
    default_prefix: str,
    *,
    error: type[AeroftcError],
    where: str = "",
) -> tuple[str, ...]:
    """Validate a list of ``count`` unique non-empty names (or make defaults)."""
    prefix = f"{where}: " if where else ""
    if names is None:
        return tuple(f"{default_prefix}{k}" for k in range(count))
    if isinstance(names, str):
        raise type_error(error)(f"{prefix}{what} must be a list of strings, not the single "
                                f"string {names!r}")
    if isinstance(names, bytes | dict) or not isinstance(names, Iterable):
        raise type_error(error)(f"{prefix}{what} is {describe(names)}; expected a list of "
                                f"{count} names (strings)")
    given = tuple(names)
    if len(given) != count:
        raise error(f"{prefix}{what} has {len(given)} names; expected {count}")
    out: list[str] = []
    for k, n in enumerate(given):
        if not isinstance(n, str) or not n.strip():
            raise error(f"{prefix}{what}[{k}] is {n!r}; expected a non-empty string")
        out.append(n)
    seen: dict[str, int] = {}
    for k, n in enumerate(out):
        if n in seen:
            raise error(f"{prefix}{what} has the duplicate name {n!r} at positions "
                        f"{seen[n]} and {k}; names must be unique")
        seen[n] = k
    return tuple(out)


def check_limits(
    lower: np.ndarray,
    upper: np.ndarray,
    names: Sequence[str],
    *,
    error: type[AeroftcError],
    where: str = "",
) -> None:
    """Surface limits: ``lower < upper`` and ``lower <= 0 <= upper`` (deflections about trim)."""
    prefix = f"{where}: " if where else ""
    for k, name in enumerate(names):
        lo, hi = float(lower[k]), float(upper[k])
        if not lo < hi:
            raise error(f"{prefix}limits of surface {name!r}: lower {lo:g} deg is not below "
                        f"upper {hi:g} deg; expected lower < upper")
        if lo > 0 or hi < 0:
            raise error(f"{prefix}limits of surface {name!r} are [{lo:g}, {hi:g}] deg, which "
                        "excludes 0 (trim); deflections are increments about trim, so the "
                        "range must contain 0")


def nonnegative(value: object, name: str, *, error: type[AeroftcError],
                allow_inf: bool = True) -> float | None:
    """``None`` stays None; otherwise ``value`` as a float >= 0 (inf allowed unless told)."""
    if value is None:
        return None
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    why = bad_number(value)
    if why is not None:
        raise type_error(error)(f"{name} is {why}; expected a number >= 0")
    v = float(value)  # type: ignore[arg-type]  # bad_number() accepted it
    if np.isnan(v) or v < 0 or (not allow_inf and np.isinf(v)):
        raise error(f"{name} is {value!r}; expected a {'finite ' if not allow_inf else ''}"
                    "number >= 0")
    return v
