"""The arm's workspace about the platform, as the plan's reach condition (P4) of :mod:`mobman.planning.ocp` takes it.

At the hand's working height h (the path's start), the floor points the hand reaches within the arm's position
limits are sampled (:data:`SAMPLES` postures, uniform in each arm joint's range, a fixed seed; the postures whose
hand is within :data:`HEIGHT_BAND_M` of h). Seen from C, the first arm joint's (x, y) in P at the preferred posture,
the front half-plane (ahead of C along the platform's heading) is cut into :data:`SECTORS` sectors; rho_a is
:data:`REACH_SHARE` of the smallest of the sectors' farthest reaches, so a disc of radius rho_a about C, cut to the
front half-plane, lies in the sampled workspace with a share to spare. The inner radius rho_in is
:data:`INNER_SHARE` of the hand's distance from C at the preferred posture: a hand much nearer the arm's base than
that folds the arm towards its joint limits, where the law holding it near its preferred posture gives way (a plan
that put TIAGo's hand 0.25 m beside its platform on the box inside the curve lost the hand for 0.4 s, the torso's
rate broken; with rho_in the same run is delivered). An estimate of the workspace, not its boundary: the law's rows
(joint limits, clearances) stay what holds the arm.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.errors import InputError

#: Arm postures sampled.
SAMPLES = 20000
#: The height band about the working height whose postures count [m].
HEIGHT_BAND_M = 0.05
#: Sectors of the front half-plane.
SECTORS = 8
#: rho_a over the smallest sector's farthest reach.
REACH_SHARE = 0.9
#: rho_in over the preferred posture's reach (the hand's distance from C).
INNER_SHARE = 0.65


class ArmWorkspace(NamedTuple):
    """C (x, y) in P [m], rho_a [m] and rho_in [m] of (P4)."""

    centre_m: FloatArray
    radius_m: float
    inner_radius_m: float


def arm_workspace(robot: MobileManipulator, preferred_arm_q: FloatArray, height_m: float | None = None) -> ArmWorkspace:
    """The workspace of the module docstring for the hand at ``height_m`` [m] above the floor.

    ``height_m`` None: the hand's height at the preferred posture (a planar arm's, which keeps it).

    :class:`InputError` when no sampled posture puts the hand near that height, or a front sector is empty.
    """
    model, data = robot.model, robot.model.createData()
    base = robot.configuration(robot.neutral_coordinates(arm=np.asarray(preferred_arm_q, dtype=float)))
    frame = model.getFrameId(robot.end_effector_frame)
    pin.framesForwardKinematics(model, data, base)
    preferred_xy = data.oMf[frame].translation[:2].copy()
    if height_m is None:
        height_m = float(data.oMf[frame].translation[2])
    first = model.getJointId(robot.arm_joint_names[0])
    for name in robot.arm_joint_names:  # the first joint that turns (a torso's lift only moves the arm up)
        joint = model.joints[model.getJointId(name)]
        if "Prismatic" not in joint.shortname() and joint.shortname() not in (
            "JointModelPX",
            "JointModelPY",
            "JointModelPZ",
        ):
            first = model.getJointId(name)
            break
    centre = np.array(data.oMi[first].translation[:2])
    rng = np.random.default_rng(0)
    idx = [model.joints[model.getJointId(n)].idx_q for n in robot.arm_joint_names]
    low, high = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
    low, high = np.where(np.isfinite(low), low, -math.pi), np.where(np.isfinite(high), high, math.pi)
    points = []
    q = base.copy()
    for row in rng.uniform(low, high, size=(SAMPLES, len(idx))):
        q[idx] = row
        pin.framesForwardKinematics(model, data, q)
        p = data.oMf[frame].translation
        if abs(p[2] - height_m) <= HEIGHT_BAND_M:
            points.append(p[:2] - centre)
    if not points:
        raise InputError(f"the arm of {robot.name} does not reach the height {height_m:.3f} m in {SAMPLES} postures")
    offsets = np.array(points)
    angle = np.arctan2(offsets[:, 1], offsets[:, 0])
    distance = np.linalg.norm(offsets, axis=1)
    edges = np.linspace(-math.pi / 2.0, math.pi / 2.0, SECTORS + 1)
    farthest = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (angle >= lo) & (angle < hi)
        if not inside.any():
            raise InputError(f"the arm of {robot.name} reaches no point between {math.degrees(lo):.0f} and "
                             f"{math.degrees(hi):.0f} deg ahead at the height {height_m:.3f} m")  # fmt: skip
        farthest.append(float(distance[inside].max()))
    preferred = float(np.linalg.norm(np.asarray(preferred_xy) - centre))
    return ArmWorkspace(centre, REACH_SHARE * min(farthest), INNER_SHARE * preferred)
