"""The robot's visual geometry, as the figures and the animations draw it.

The core model (:class:`mobman.core.model.MobileManipulator`) holds the kinematics and
dynamics; what the robot looks like is read here, from its URDF text, when a picture needs it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.errors import ModelError


def visual_model(robot: MobileManipulator) -> Any:
    """The URDF's visual geometry as a ``pinocchio.GeometryModel`` matching ``robot.model``.

    Mesh files are resolved against ``robot.package_dirs``; a missing mesh
    raises :class:`ModelError` naming the file.
    """
    full = pin.buildModelFromXML(robot.urdf_xml, pin.JointModelPlanar())
    try:
        geom = pin.buildGeomFromUrdfString(
            full, robot.urdf_xml, pin.GeometryType.VISUAL, package_dirs=list(robot.package_dirs)
        )
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"cannot load the visual geometry of {robot.name}: {exc}") from None
    q_ref = pin.neutral(full)
    lock = []
    for name, value in robot.locked_joints.items():
        jid = full.getJointId(name)
        j = full.joints[jid]
        if j.nq == 2:
            q_ref[j.idx_q : j.idx_q + 2] = (np.cos(value), np.sin(value))
        else:
            q_ref[j.idx_q] = value
        lock.append(jid)
    if not lock:
        return geom
    _, reduced_geom = pin.buildReducedModel(full, geom, lock, q_ref)
    return reduced_geom


def geometry_boxes(geom_model: Any) -> list[tuple[int, FloatArray]]:
    """(parent joint id, corners (8, 3) [m]) of the local bounding box of every geometry of ``geom_model``.

    The box is placed in its parent joint's frame; geometries without a finite bounding box are left out.
    """
    boxes = []
    for go in geom_model.geometryObjects:
        shape = go.geometry
        try:
            shape.computeLocalAABB()
            lo = np.asarray(shape.aabb_local.min_, dtype=float)
            hi = np.asarray(shape.aabb_local.max_, dtype=float)
        except (AttributeError, RuntimeError):
            continue
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            continue
        box = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        boxes.append((int(go.parentJoint), box @ go.placement.rotation.T + go.placement.translation))
    return boxes


def platform_footprint_m(robot: MobileManipulator, geom_model: Any = None) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) [m] in the platform frame of the visual geometry carried by the root joint.

    ``geom_model`` is :func:`visual_model` of ``robot``, loaded when not given.

    Falls back to the rectangle spanned by the driving wheels (axle midpoint +- wheel radius
    along x, +- half-track along y) when the platform has no visual geometry.
    """
    geom_model = visual_model(robot) if geom_model is None else geom_model
    corners = [box[:, :2] for joint, box in geometry_boxes(geom_model) if joint == 1]
    if not corners:
        d = robot.drive
        x0, y0 = d.axle_midpoint_m
        return (x0 - d.wheel_radius_m, x0 + d.wheel_radius_m, y0 - d.half_track_m, y0 + d.half_track_m)
    xy = np.vstack(corners)
    return float(xy[:, 0].min()), float(xy[:, 0].max()), float(xy[:, 1].min()), float(xy[:, 1].max())
