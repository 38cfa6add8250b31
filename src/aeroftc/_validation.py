"""Private helpers that turn user input into checked numpy arrays.

Each helper raises the error class it is given, with a message naming the
argument, what was received and what was expected.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import AeroftcError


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
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(
            f"{prefix}{name} must be a 2-D array of numbers; could not convert it ({exc})"
        ) from None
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
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{prefix}{name} must be a list of numbers; could not convert it ({exc})") \
            from None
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
        raise error(f"{prefix}{what} must be a list of strings, not the single string {names!r}")
    out = tuple(names)
    if len(out) != count:
        raise error(f"{prefix}{what} has {len(out)} names; expected {count}")
    for k, n in enumerate(out):
        if not isinstance(n, str) or not n.strip():
            raise error(f"{prefix}{what}[{k}] is {n!r}; expected a non-empty string")
    seen: dict[str, int] = {}
    for k, n in enumerate(out):
        if n in seen:
            raise error(f"{prefix}{what} has the duplicate name {n!r} at positions "
                        f"{seen[n]} and {k}; names must be unique")
        seen[n] = k
    return out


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
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise error(f"{name} is {value!r}; expected a number >= 0") from None
    if np.isnan(v) or v < 0 or (not allow_inf and np.isinf(v)):
        raise error(f"{name} is {value!r}; expected a {'finite ' if not allow_inf else ''}"
                    "number >= 0")
    return v
