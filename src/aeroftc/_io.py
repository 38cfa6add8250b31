"""Private file helpers: every file aeroftc writes for a user goes through :func:`write_atomic`.

A file is written to a temporary name in the target's folder and renamed into
place (:func:`os.replace`), so an interrupted write never leaves a half-written
file, and an existing file is kept unless the caller asks to overwrite it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from .errors import AeroftcError


def write_atomic(
    path: str | os.PathLike[str],
    content: str | bytes | Callable[[str], object],
    *,
    overwrite: bool = False,
    error: type[AeroftcError] = AeroftcError,
) -> Path:
    """Write ``content`` to ``path`` atomically.

    Parameters
    ----------
    path : path-like
    content : str, bytes or callable
        Text (UTF-8, written as is), bytes, or a function that writes the file
        given a temporary path with the same suffix (e.g. ``fig.savefig``).
    overwrite : bool
        Replace an existing file; otherwise ``error`` is raised and the file is kept.
    error : AeroftcError subclass
        The error class to raise.
    """
    p = Path(path)
    if p.exists() and not overwrite:
        raise error(f"{p}: file exists; pass overwrite=True (CLI: --force) to replace it")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise error(f"{p}: the folder {folder} does not exist; create it first")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{p.name}.", suffix=p.suffix or ".tmp")
    os.close(fd)
    try:
        if callable(content):
            content(tmp)
        elif isinstance(content, bytes):
            Path(tmp).write_bytes(content)
        else:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write(content)
        os.replace(tmp, p)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return p
