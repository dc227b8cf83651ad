"""Simulations: build one (plant, controller, sensor, recorder, options), inspect it, run it.

:func:`build_paper_mode` and :func:`build_full_mode` return a :class:`~mobman.sim.runner.Simulation`;
:func:`simulate_paper_mode` and :func:`simulate_full_mode` build and run in one call. The loops
are thin on purpose (:mod:`mobman.sim.paper_loop`, :mod:`mobman.sim.full_loop`); the maths lives
in :mod:`mobman.control`, :mod:`mobman.core` and :mod:`mobman.sim.integrators`.

Failures never lose the log: a :class:`SimulationError` (or :class:`ReachError`) carries the result
up to the failing sample in ``partial_result``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman.control.gains import Gains
from mobman.control.whole_body import Compensation, CoordinationGains
from mobman.core.model import MobileManipulator
from mobman.paths import PathSource
from mobman.sim.faults import Faults
from mobman.sim.full_loop import build_full_mode
from mobman.sim.options import DIVERGENCE_BOUND, SimulationOptions
from mobman.sim.paper_loop import build_paper_mode
from mobman.sim.results import SimulationResult
from mobman.sim.runner import Simulation, completed_or_partial

__all__ = [
    "DIVERGENCE_BOUND",
    "Simulation",
    "SimulationOptions",
    "build_full_mode",
    "build_paper_mode",
    "completed_or_partial",
    "simulate_full_mode",
    "simulate_paper_mode",
]


def simulate_paper_mode(
    robot: MobileManipulator,
    path: PathSource,
    reference_point_m: ArrayLike,
    *,
    gains: Gains | None = None,
    initial_coords: FloatArray | None = None,
    options: SimulationOptions | None = None,
    metadata: Mapping[str, Any] | None = None,
) -> SimulationResult:
    """Coordinated motion as in the seed: the platform's Pr follows the end effector, the arm is kinematic.

    Args:
        robot: a robot with a planar two-link arm (e.g. :func:`mobman.description.robots.paper_robot`).
        path: the end-effector path, sampled only at the current time.
        reference_point_m: Pr (x, y) in the platform frame [m].
        gains: Kp, Kd of eq. (23) (default 4, 4).
        initial_coords: minimal coordinates at t = 0 (default: platform at the origin heading +X,
            arm in its preferred configuration); the platform starts at rest.
        options: duration, rate, logging.
        metadata: extra entries for the result's metadata.

    Raises:
        SingularityError: ``reference_point_m`` on the wheel axle line.
        ReachError: the target left the arm's workspace (with the partial log).
        SimulationError: the state became non-finite (with the partial log).
    """
    return build_paper_mode(
        robot, path, reference_point_m, gains=gains, initial_coords=initial_coords, options=options, metadata=metadata
    ).run()


def simulate_full_mode(
    robot: MobileManipulator,
    path: PathSource,
    reference_point_m: ArrayLike,
    *,
    preferred_arm_q: ArrayLike,
    ee_dims: int | None = None,
    gains: CoordinationGains | None = None,
    compensation: Compensation = "full",
    weight: ArrayLike | None = None,
    initial_coords: FloatArray | None = None,
    options: SimulationOptions | None = None,
    faults: Faults | None = None,
    metadata: Mapping[str, Any] | None = None,
) -> SimulationResult:
    """Whole-body coordination on the coupled model (:mod:`mobman.sim.full_loop`).

    The plant is the full reduced dynamics of ``robot`` (arm and platform
    coupled); inputs are the wheel and arm torques. The end effector tracks
    ``path``; Pr tracks the end effector.

    Args:
        robot: any mobile manipulator with arm joints.
        path: end-effector path, sampled at the current time only; its dimension is ``ee_dims``.
        reference_point_m: Pr (x, y) in the platform frame [m].
        preferred_arm_q: the arm posture of maximum manipulability (see :mod:`mobman.core.preferred`);
            held in the null space when the arm is redundant, and the start posture by default.
        ee_dims: 2 or 3 (default: 2 for a planar arm whose joints all turn about z, else 3).
        gains: :class:`CoordinationGains`.
        compensation: coupling used by the torque law ("full", "platform", "arm", "none").
        weight: W of the weighted least-norm inverse (default I).
        initial_coords: minimal coordinates at t = 0 (default: platform at the origin heading +X,
            arm at ``preferred_arm_q``); the robot starts at rest.
        options: duration, rate, logging.
        faults: sensor noise, torque saturation, payload, wrong wheel radius (:mod:`mobman.sim.faults`);
            the log holds the true state and the torques actually applied.
        metadata: extra entries for the result's metadata.
    """
    return build_full_mode(
        robot,
        path,
        reference_point_m,
        preferred_arm_q=preferred_arm_q,
        ee_dims=ee_dims,
        gains=gains,
        compensation=compensation,
        weight=weight,
        initial_coords=initial_coords,
        options=options,
        faults=faults,
        metadata=metadata,
    ).run()
