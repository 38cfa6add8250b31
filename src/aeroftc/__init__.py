"""aeroftc — fault-tolerant flight control.

Reconfiguration after actuator failures under deflection limits (Kulchak,
Kosyanchuk, Zybin 2018) and stability of multi-loop flight control systems by
frequency methods (Bazhenov, Kozyaichev, Korolev 2019/2020).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

# The errors are imported at once (small, and every module raises them); every other
# public name is imported on first use (PEP 562), so `import aeroftc` and `aeroftc --help`
# do not pay for scipy.optimize / ndimage / sparse, matplotlib or python-control.
from .errors import (
    AeroftcError,
    ControllerError,
    FailureError,
    LoopError,
    ModelError,
    ReconfigurationError,
    SimulationError,
)

# A name that is also a submodule's name must be bound eagerly: importing the submodule
# (from anywhere) sets the package attribute to the module, and a lazy binding would then
# never happen.  `coverage` imports only numpy and the reconfiguration core.
from .coverage import Coverage, CoverageEntry, coverage

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    # model → failures → reconfiguration (paper 1, and beyond it)
    from .failures import Failure, parse_failures
    from .model import Aircraft, airliner, load_model, save_model
    from .jsbsim_model import JSBSimCondition, from_jsbsim, jsbsim_condition
    from .modes import Mode, ModeTable, flight_modes
    from .reconfiguration import (
        Reconfiguration,
        ReconfigurationStep,
        WorstCase,
        reconfigure,
        worst_case_deflection,
    )
    from .front import FrontLaw, ParetoFront, pareto_front
    from .constrained import ConstrainedReconfiguration, failure_envelope, reconfigure_within_limits
    from .allocation import ALLOCATION_METHODS, Allocation, allocate
    from .robust import (
        LawComparison,
        RobustReconfiguration,
        ScheduleCheck,
        ScheduledLaw,
        compare_laws,
        reconfigure_robust,
        schedule_law,
    )

    # → the feedback controller (simulation and closed-loop analysis)
    from .controller import Controller

    # → the pilot-command language → simulation
    from .commands import Command, Signal, parse_command
    from .simulation import (
        LimitUse,
        Scenario,
        SimulationBatch,
        SimulationResult,
        scenarios,
        simulate,
        simulate_many,
    )
    from .nonlinear import simulate_nonlinear

    # → loops and frequency methods (paper 2) → regions and margins
    from .lti import StateSpaceData, frequency_response_array
    from .loop import Loop, lateral_example, load_loop, save_loop
    from .stability import (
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

    # both papers together: the reconfigured aircraft in closed loop
    from .closed_loop import (
        ReconfiguredCase,
        ReconfiguredStudy,
        airliner_controller,
        closed_loop_check,
        reconfigured_cases,
        reconfigured_loop,
    )

    # → the flight envelope: conditions × failure sets, on Dask
    from .envelope import SweepError, open_sweep, scaled_airliner, sweep, sweep_csv

    # → the report of `aeroftc demo`
    from .report import Report, build_report, write_report

_LAZY: dict[str, str] = {   # public name -> submodule that defines it
    "Failure": "failures",
    "parse_failures": "failures",
    "Aircraft": "model",
    "airliner": "model",
    "load_model": "model",
    "save_model": "model",
    "JSBSimCondition": "jsbsim_model",
    "from_jsbsim": "jsbsim_model",
    "jsbsim_condition": "jsbsim_model",
    "Mode": "modes",
    "ModeTable": "modes",
    "flight_modes": "modes",
    "Reconfiguration": "reconfiguration",
    "ReconfigurationStep": "reconfiguration",
    "WorstCase": "reconfiguration",
    "reconfigure": "reconfiguration",
    "worst_case_deflection": "reconfiguration",
    "FrontLaw": "front",
    "ParetoFront": "front",
    "pareto_front": "front",
    "ConstrainedReconfiguration": "constrained",
    "failure_envelope": "constrained",
    "reconfigure_within_limits": "constrained",
    "ALLOCATION_METHODS": "allocation",
    "Allocation": "allocation",
    "allocate": "allocation",
    "LawComparison": "robust",
    "RobustReconfiguration": "robust",
    "ScheduleCheck": "robust",
    "ScheduledLaw": "robust",
    "compare_laws": "robust",
    "reconfigure_robust": "robust",
    "schedule_law": "robust",
    "Command": "commands",
    "Controller": "controller",
    "LimitUse": "simulation",
    "Scenario": "simulation",
    "Signal": "commands",
    "SimulationBatch": "simulation",
    "SimulationResult": "simulation",
    "parse_command": "commands",
    "scenarios": "simulation",
    "simulate": "simulation",
    "simulate_many": "simulation",
    "simulate_nonlinear": "nonlinear",
    "StateSpaceData": "lti",
    "frequency_response_array": "lti",
    "Loop": "loop",
    "lateral_example": "loop",
    "load_loop": "loop",
    "save_loop": "loop",
    "ChannelMargins": "stability",
    "CharacteristicLoci": "stability",
    "LoopMargins": "stability",
    "OutputCut": "stability",
    "ReturnDifference": "stability",
    "characteristic_loci": "stability",
    "closed_loop_poles": "stability",
    "is_stable": "stability",
    "loop_margins": "stability",
    "output_cut": "stability",
    "return_difference": "stability",
    "BoundaryCurve": "regions",
    "MethodDomain": "regions",
    "StabilityRegion": "regions",
    "stability_region": "regions",
    "DiskMargin": "margins",
    "DiskMargins": "margins",
    "disk_margins": "margins",
    "mu_bounds": "margins",
    "worst_case_loop": "margins",
    "ReconfiguredCase": "closed_loop",
    "ReconfiguredStudy": "closed_loop",
    "airliner_controller": "closed_loop",
    "closed_loop_check": "closed_loop",
    "reconfigured_cases": "closed_loop",
    "reconfigured_loop": "closed_loop",
    "SweepError": "envelope",
    "open_sweep": "envelope",
    "scaled_airliner": "envelope",
    "sweep": "envelope",
    "sweep_csv": "envelope",
    "Report": "report",
    "build_report": "report",
    "write_report": "report",
}


def __getattr__(name: str) -> Any:
    """Import the submodule that defines ``name`` on first access (PEP 562)."""
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'aeroftc' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value          # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__version__ = "0.1.0"

__all__ = [
    "__version__",
    "AeroftcError",
    "Aircraft",
    "from_jsbsim",
    "jsbsim_condition",
    "JSBSimCondition",
    "flight_modes",
    "Mode",
    "ModeTable",
    "airliner",
    "airliner_controller",
    "allocate",
    "Allocation",
    "ALLOCATION_METHODS",
    "BoundaryCurve",
    "build_report",
    "ChannelMargins",
    "characteristic_loci",
    "CharacteristicLoci",
    "closed_loop_poles",
    "Command",
    "ConstrainedReconfiguration",
    "Controller",
    "ControllerError",
    "closed_loop_check",
    "Coverage",
    "coverage",
    "CoverageEntry",
    "disk_margins",
    "DiskMargin",
    "DiskMargins",
    "Failure",
    "failure_envelope",
    "FailureError",
    "frequency_response_array",
    "FrontLaw",
    "is_stable",
    "lateral_example",
    "LimitUse",
    "load_loop",
    "load_model",
    "Loop",
    "loop_margins",
    "LoopError",
    "LoopMargins",
    "MethodDomain",
    "ModelError",
    "mu_bounds",
    "output_cut",
    "OutputCut",
    "pareto_front",
    "ParetoFront",
    "parse_command",
    "parse_failures",
    "Reconfiguration",
    "ReconfigurationError",
    "ReconfigurationStep",
    "reconfigure",
    "reconfigure_within_limits",
    "reconfigured_cases",
    "reconfigured_loop",
    "ReconfiguredCase",
    "ReconfiguredStudy",
    "Report",
    "return_difference",
    "ReturnDifference",
    "save_loop",
    "save_model",
    "Scenario",
    "scenarios",
    "Signal",
    "simulate",
    "simulate_many",
    "simulate_nonlinear",
    "SimulationBatch",
    "SimulationError",
    "SimulationResult",
    "stability_region",
    "StabilityRegion",
    "StateSpaceData",
    "worst_case_deflection",
    "worst_case_loop",
    "WorstCase",
    "write_report",
    # the flight envelope (issue 15)
    "compare_laws",
    "LawComparison",
    "open_sweep",
    "reconfigure_robust",
    "RobustReconfiguration",
    "scaled_airliner",
    "schedule_law",
    "ScheduleCheck",
    "ScheduledLaw",
    "sweep",
    "sweep_csv",
    "SweepError",
]
