"""Simulation: the options, plants, loops, logs, records and results of a run.

Options (:mod:`.options`), plants and the RK4 integrator (:mod:`.plants`, :mod:`.integrators`; the MuJoCo plant in
:mod:`.mujoco`), faults (:mod:`.faults`), what the controller measures (:mod:`.sensing`), the torque or velocity
interface (:mod:`.actuation`), a run's specification (:mod:`.spec`), the inspectable :class:`Simulation`
(:mod:`.runner`) and its two control periods (:mod:`.paper_loop`, :mod:`.full_loop`), logs (:mod:`.logs`), the run's
record (:mod:`.record`), results and their metrics (:mod:`.results`, :mod:`.metrics`).
"""

from mobman.sim.actuation import ActuationOptions
from mobman.sim.faults import Faults
from mobman.sim.metrics import RunSummary, summarize
from mobman.sim.plants import Plant
from mobman.sim.record import RunInfo, RunLabel
from mobman.sim.results import SimulationResult
from mobman.sim.sensing import SensingOptions
from mobman.sim.simulation import (
    LawSpec,
    PlantSpec,
    RunSpec,
    Simulation,
    SimulationOptions,
    build,
    build_full_mode,
    build_paper_mode,
    completed_or_partial,
    simulate,
    simulate_full_mode,
    simulate_paper_mode,
)

__all__ = [
    "ActuationOptions",
    "Faults",
    "LawSpec",
    "Plant",
    "PlantSpec",
    "RunInfo",
    "RunLabel",
    "RunSpec",
    "RunSummary",
    "SensingOptions",
    "Simulation",
    "SimulationOptions",
    "SimulationResult",
    "build",
    "build_full_mode",
    "build_paper_mode",
    "completed_or_partial",
    "simulate",
    "simulate_full_mode",
    "simulate_paper_mode",
    "summarize",
]
