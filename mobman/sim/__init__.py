"""Simulation: options (:mod:`.options`), plants and the RK4 integrator (:mod:`.plants`,
:mod:`.integrators`), faults and sensors (:mod:`.faults`), the inspectable :class:`Simulation`
(:mod:`.runner`) and its two loops (:mod:`.paper_loop`, :mod:`.full_loop`), logs (:mod:`.logs`),
results and their metrics (:mod:`.results`, :mod:`.metrics`).
"""

from mobman.sim.faults import Faults
from mobman.sim.metrics import RunSummary, summarize
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import (
    Simulation,
    SimulationOptions,
    build_full_mode,
    build_paper_mode,
    completed_or_partial,
    simulate_full_mode,
    simulate_paper_mode,
)

__all__ = [
    "Faults",
    "RunSummary",
    "Simulation",
    "SimulationOptions",
    "SimulationResult",
    "build_full_mode",
    "build_paper_mode",
    "completed_or_partial",
    "simulate_full_mode",
    "simulate_paper_mode",
    "summarize",
]
