"""Simulations: build one (plant, controller, sensor, recorder, options), inspect it, run it.

:func:`build_paper_mode` and :func:`build_full_mode` return a :class:`~mobman.sim.runner.Simulation`;
:func:`simulate_paper_mode` and :func:`simulate_full_mode` build and run in one call. The loops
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

from mobman.sim.full_loop import build_full_mode
from mobman.sim.options import DIVERGENCE_BOUND, SimulationOptions
from mobman.sim.paper_loop import build_paper_mode
from mobman.sim.results import SimulationResult
from mobman.sim.runner import Simulation, completed_or_partial

__all__ = [
    "DIVERGENCE_BOUND",
    "Simulation",
    "SimulationOptions",
    "build_and_run",
    "build_full_mode",
    "build_paper_mode",
    "completed_or_partial",
    "simulate_full_mode",
    "simulate_paper_mode",
]


_P = ParamSpec("_P")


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
