"""Exceptions raised by aeroftc.

Every error the library raises on bad input derives from :class:`AeroftcError`
and also from the built-in exception a Python user would expect (``ValueError``
for bad values and shapes), so ``except ValueError`` keeps working.  Messages
say what was received, what was expected and how to fix it.
"""

from __future__ import annotations

__all__ = [
    "AeroftcError",
    "ModelError",
    "FailureError",
    "ReconfigurationError",
    "SimulationError",
    "LoopError",
]


class AeroftcError(Exception):
    """Base class of every error raised by aeroftc."""


class ModelError(AeroftcError, ValueError):
    """An aircraft model (arrays or a TOML file) is malformed."""


class FailureError(AeroftcError, ValueError):
    """A failure specification (names, indices or effectiveness) is invalid."""


class ReconfigurationError(AeroftcError, ValueError):
    """A reconfiguration request cannot be posed (bad limits, envelope, tolerance)."""


class SimulationError(AeroftcError, ValueError):
    """A simulation request is malformed (commands, times, controllers)."""


class LoopError(AeroftcError, ValueError):
    """A feedback loop is malformed (dimensions, properness, non-finite data)."""
