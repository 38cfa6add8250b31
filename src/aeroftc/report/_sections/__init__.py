"""The section builders of the report, one module per section, and their order."""

from __future__ import annotations

from .._model import SectionSpec
from .closed_loop import _closed_loop_section
from .coverage import _coverage_section
from .envelope import _envelope_section
from .front import _front_section
from .jsbsim import _jsbsim_section
from .lateral import _lateral_section
from .margins import _margins_section
from .model import _model_section
from .reconfiguration import _reconfiguration_section
from .region import _region_section
from .simulation import _simulation_section

#: The sections of the report, in order.  A capability joins the report with one builder
#: module in this folder and one line here.  ``cost``: CPU seconds of building the section
#: of the built-in report and drawing its figures, as measured inside ``aeroftc demo`` (two
#: processes, each section after the ones built before it in its process: imports and
#: caches already paid); only to order the sections for the two processes (costliest
#: first, each taking the next when free), so a guess wrong by tens of percent costs little.
SECTIONS: tuple[SectionSpec, ...] = (
    SectionSpec("model", "The aircraft", _model_section, cost=0.01),
    SectionSpec("reconfiguration", "Reconfiguration after the failure (paper 1)",
                _reconfiguration_section, cost=0.25),
    SectionSpec("simulation", "Simulation: healthy, failed, reconfigured (paper 1, Fig. 2)",
                _simulation_section, cost=0.55),
    SectionSpec("front", "Beyond paper 1: the power–error front and the law inside the limits",
                _front_section, cost=0.2),
    SectionSpec("coverage", "Failure coverage: every single and double failure",
                _coverage_section, cost=0.2),
    SectionSpec("lateral", "Lateral loop stability by every method (paper 2)", _lateral_section,
                needs_loop=True, cost=0.9),
    SectionSpec("region", "Stability domain in the gain plane (paper 2, Fig. 3)",
                _region_section, needs_loop=True, cost=2.8),
    SectionSpec("margins", "Disk margins: one loop at a time and all loops at once",
                _margins_section, needs_loop=True, cost=0.55),
    SectionSpec("closed_loop", "The reconfigured aircraft in closed loop (paper 1 × paper 2)",
                _closed_loop_section, builtin_only=True, cost=0.3),
    SectionSpec("jsbsim", "A real aircraft (JSBSim)", _jsbsim_section, cost=0.85),

    SectionSpec("envelope", "The flight envelope: every single failure at every condition",
                _envelope_section, builtin_only=True, cost=0.9),
)


