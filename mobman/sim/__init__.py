"""Simulation: the options, plants, loops, logs and results of a run.

Options (:mod:`.options`), plants and the RK4 integrator (:mod:`.plants`, :mod:`.integrators`; the MuJoCo plant in
:mod:`.mujoco`), faults (:mod:`.faults`), what the controller measures (:mod:`.sensing`), the torque or velocity
interface (:mod:`.actuation`), the inspectable :class:`Simulation` (:mod:`.runner`) and its two loops
(:mod:`.paper_loop`, :mod:`.full_loop`), logs (:mod:`.logs`), results and their metrics (:mod:`.results`,
:mod:`.metrics`).
"""

from mobman.sim.actuation import ActuationOptions
from mobman.sim.faults import Faults
from mobman.sim.metrics import RunSummary, summarize
from mobman.sim.plants import Plant
from mobman.sim.results import SimulationResult
from mobman.sim.sensing import SensingOptions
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
    "ActuationOptions",
    "Faults",
    "Plant",
    "RunSummary",
    "SensingOptions",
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
