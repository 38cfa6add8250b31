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
from .allocation import ALLOCATION_METHODS, Allocation, allocate
from .constrained import ConstrainedReconfiguration, failure_envelope, reconfigure_within_limits
from .front import FrontLaw, ParetoFront, pareto_front

from .coverage import Coverage, CoverageEntry, coverage

from .simulation import (
    Command,
    ControlLaw,
    LimitUse,
    Scenario,
    Signal,
    SimulationBatch,
    SimulationResult,
    parse_command,
    scenarios,
    simulate,
    simulate_many,
)

from .lti import StateSpaceData, frequency_response
from .loop import Loop, lateral_example, load_loop, save_loop
from .methods import (
    ChannelMargins,
    CharacteristicLoci,
    LoopMargins,
    OutputCut,
    ReturnDifference,
    characteristic_loci,
    closed_loop_poles,
    is_stable,
    loop_margins,
    output_cut,
    return_difference,
)
from .regions import BoundaryCurve, MethodDomain, StabilityRegion, stability_region
from .margins import DiskMargin, DiskMargins, disk_margins, mu_bounds, worst_case_loop
from .reconfigured import (
    FlightLaw,
    ReconfiguredCase,
    ReconfiguredStudy,
    airliner_law,
    reconfigured_cases,
    reconfigured_loop,
)

from .report import Report, build_report, write_report

__version__ = "0.1.0"

__all__ = [
    "ChannelMargins",
    "CharacteristicLoci",
    "LoopMargins",
    "OutputCut",
    "ReturnDifference",
    "characteristic_loci",
    "is_stable",
    "loop_margins",
    "output_cut",
    "return_difference",
    "Report",
    "build_report",
    "write_report",
    "ALLOCATION_METHODS",
    "Allocation",
    "ConstrainedReconfiguration",
    "FrontLaw",
    "ParetoFront",
    "allocate",
    "failure_envelope",
    "pareto_front",
    "reconfigure_within_limits",
    "Command",
    "ControlLaw",
    "LimitUse",
    "Scenario",
    "Signal",
    "SimulationBatch",
    "SimulationResult",
    "parse_command",
    "scenarios",
    "simulate",
    "simulate_many",
    "BoundaryCurve",
    "MethodDomain",
    "StabilityRegion",
    "stability_region",
    "Loop",
    "StateSpaceData",
    "closed_loop_poles",
    "frequency_response",
    "lateral_example",
    "load_loop",
    "save_loop",
    "AeroftcError",
    "Aircraft",
    "Coverage",
    "CoverageEntry",
    "DiskMargin",
    "DiskMargins",
    "FlightLaw",
    "ReconfiguredCase",
    "ReconfiguredStudy",
    "airliner_law",
    "reconfigured_cases",
    "reconfigured_loop",
    "disk_margins",
    "mu_bounds",
    "worst_case_loop",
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
    "coverage",
    "load_model",
    "parse_failures",
    "reconfigure",
    "save_model",
    "worst_case_deflection",
]
