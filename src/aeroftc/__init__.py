"""aeroftc — fault-tolerant flight control.

Reconfiguration after actuator failures under deflection limits (Kulchak,
Kosyanchuk, Zybin 2018) and stability of multi-loop flight control systems by
frequency methods (Bazhenov, Kozyaichev, Korolev 2019/2020).
"""

from __future__ import annotations

from .errors import (
    AeroftcError,
    FailureError,
    LoopError,
    ModelError,
    ReconfigurationError,
    SimulationError,
)
from .failures import Failure, parse_failures
from .model import Aircraft, airliner, load_model, save_model
from .reconfiguration import (
    Reconfiguration,
    ReconfigurationStep,
    WorstCase,
    reconfigure,
    worst_case_deflection,
)

__version__ = "0.1.0"

__all__ = [
    "AeroftcError",
    "Aircraft",
    "Failure",
    "FailureError",
    "LoopError",
    "ModelError",
    "Reconfiguration",
    "ReconfigurationError",
    "ReconfigurationStep",
    "SimulationError",
    "WorstCase",
    "__version__",
    "airliner",
    "load_model",
    "parse_failures",
    "reconfigure",
    "save_model",
    "worst_case_deflection",
]
