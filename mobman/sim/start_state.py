"""The start state a run is refused for: joints outside their position limits, obstacles within the clearance margin.

A run whose law keeps position limits (:mod:`mobman.control.rows.positions`) or clearances (C1 of
:mod:`mobman.control.clearance`) cannot start outside them: the barrier rows hold a bound the state is already past,
so the run starts in its relaxation and ends far off its path, with a symptom instead of the cause. These are
checked when the run is built, before it runs.
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.control.clearance import ClearanceOptions
from mobman.core.distances.model import DistanceModel
from mobman.core.model import MobileManipulator
from mobman.description.limits import RobotLimits
from mobman.errors import InputError

#: A joint this far [rad or m] past a position limit at the start is outside it (the preferred configuration may sit
#: on a limit to rounding).
POSITION_TOLERANCE = 1e-9


def check_start_positions(robot: MobileManipulator, coords: FloatArray, limits: RobotLimits | None) -> None:
    """Raise :class:`InputError` naming the first joint of nu outside its position limits at the start ``coords``."""
    if limits is None:
        return
    q, model = robot.configuration(coords), robot.model
    joints = limits.joints
    for name, lower, upper in zip(joints.joint_names, joints.lower, joints.upper):
        joint = model.joints[model.getJointId(name)]
        if joint.nq != 1:
            continue
        value = float(q[joint.idx_q])
        low = -np.inf if lower is None else lower - POSITION_TOLERANCE
        high = np.inf if upper is None else upper + POSITION_TOLERANCE
        if not low <= value <= high:
            raise InputError(
                f"at the start {name} is at {value:.6g}, outside its position limits [{lower}, {upper}] (rad or m): "
                "the law keeps it inside them, so it cannot start outside; start it inside (initial_coords) or widen "
                "the limit (urdf_limits(lower=..., upper=...))"
            )


def check_start_clearances(
    distances: DistanceModel, robot: MobileManipulator, coords: FloatArray, options: ClearanceOptions
) -> None:
    """Raise :class:`InputError` naming the first part within the clearance margin of an obstacle at the start.

    The footprint's and the arm's pairs with obstacles (their vertex pairs too) at ``coords``, at rest.
    """
    if not distances.obstacles:
        return
    found = distances.evaluate(robot.configuration(coords), np.zeros(robot.nv))
    for kind, (part, obstacle), d in zip(found.kinds, found.names, found.distances_m.tolist()):
        if kind == "self" or d >= options.margin_m:
            continue
        k = int(obstacle.rsplit(" ", 1)[-1])
        o = distances.obstacles[k]
        where = "inside" if d < 0.0 else f"{d:.3f} m from"
        raise InputError(
            f"at the start the {part} is {where} obstacle {k} (a {getattr(o, 'kind', 'shape')} at {tuple(o.center_m)}"
            f" m), and the law keeps {options.margin_m:g} m clear of obstacles: move the obstacle or the "
            "start, or lower {margin_m}",
            options={"margin_m": None},
        )


__all__ = ["POSITION_TOLERANCE", "check_start_clearances", "check_start_positions"]
