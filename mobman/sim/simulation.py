"""Simulations: build one (plant, controller, sensor, recorder, options), inspect it, run it.

:func:`build` turns a :class:`~mobman.sim.spec.RunSpec` (every block of a run, checked when it is made) into a
:class:`~mobman.sim.runner.Simulation` and :func:`simulate` builds and runs it; :func:`build_paper_mode` and
:func:`build_full_mode` make the spec from keyword arguments, and :func:`simulate_paper_mode` and
:func:`simulate_full_mode` build and run in one call. The loops
are thin on purpose (:mod:`mobman.sim.paper_loop`, :mod:`mobman.sim.full_loop`); the maths lives
in :mod:`mobman.control`, :mod:`mobman.core` and :mod:`mobman.sim.integrators`.

Failures never lose the log: a :class:`SimulationError` (or :class:`ReachError`) carries the result
up to the failing sample in ``partial_result``.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import ParamSpec

from mobman.errors import InputError
from mobman.sim.full_loop import build_full, build_full_mode
from mobman.sim.options import DIVERGENCE_BOUND, SimulationOptions
from mobman.sim.paper_loop import build_paper, build_paper_mode
from mobman.sim.results import SimulationResult
from mobman.sim.runner import Simulation, completed_or_partial
from mobman.sim.spec import LawSpec, PlantSpec, RunSpec

__all__ = [
    "DIVERGENCE_BOUND",
    "LawSpec",
    "PlantSpec",
    "RunSpec",
    "Simulation",
    "SimulationOptions",
    "build",
    "build_and_run",
    "build_full_mode",
    "build_paper_mode",
    "completed_or_partial",
    "simulate",
    "simulate_full_mode",
    "simulate_paper_mode",
]


_P = ParamSpec("_P")


def build(spec: RunSpec) -> Simulation:
    """The simulation of ``spec``, built (its parts can be inspected before :meth:`Simulation.run`)."""
    if not isinstance(spec, RunSpec):
        raise InputError(f"build takes a mobman.sim.spec.RunSpec, got {type(spec).__name__}")
    return build_paper(spec) if spec.mode == "paper" else build_full(spec)


def simulate(spec: RunSpec) -> SimulationResult:
    """Build and run ``spec``: ``build(spec).run()``."""
    return build(spec).run()


def build_and_run(build: Callable[_P, Simulation]) -> Callable[_P, SimulationResult]:
    """``build(...).run()`` with ``build``'s signature (for a function that builds a :class:`Simulation`)."""

    @functools.wraps(build)
    def simulate(*args: _P.args, **kwargs: _P.kwargs) -> SimulationResult:
        return build(*args, **kwargs).run()

    simulate.__module__ = __name__
    simulate.__signature__ = inspect.signature(build).replace(return_annotation="SimulationResult")  # type: ignore[attr-defined]
    return simulate


#: Build and run paper mode in one call: ``build_paper_mode(...).run()`` (same arguments).
simulate_paper_mode = build_and_run(build_paper_mode)
simulate_paper_mode.__name__ = simulate_paper_mode.__qualname__ = "simulate_paper_mode"
simulate_paper_mode.__doc__ = "Run paper mode: ``build_paper_mode(...).run()``.\n\n" + (build_paper_mode.__doc__ or "")

#: Build and run full mode in one call: ``build_full_mode(...).run()`` (same arguments).
simulate_full_mode = build_and_run(build_full_mode)
simulate_full_mode.__name__ = simulate_full_mode.__qualname__ = "simulate_full_mode"
simulate_full_mode.__doc__ = "Run full mode: ``build_full_mode(...).run()``.\n\n" + (build_full_mode.__doc__ or "")
