"""The collision geometry as coal shapes: the robot's parts, the footprint, the obstacles and their distances.

The robot's parts (one per URDF collision element, a mesh by its convex hull, the arm's parts merged into one hull per
joint body), the footprint read from the platform's parts, the obstacles' coal shapes, coal's signed distance with its
witness points and normal, and the Pinocchio geometry model that places every part and its bounding sphere in W in one
call.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.distances.shapes import Footprint, ObstacleLike, footprint_from_parts
from mobman.core.model import MobileManipulator
from mobman.errors import ModelError

#: Points per circle when a round shape's floor projection is bounded by a polygon (the polygon's
#: vertices are pushed out by 1 / cos(pi / N) so that it contains the circle).
_CIRCLE_POINTS = 64
#: coal's GJK tolerance [m]. Between two curved shapes (two cylinders) GJK's witness points and normal converge
#: slowly: J_d v is then off by up to about 1e-4 of |v| (measured), and a tighter tolerance costs more time
#: than it gains (1e-12: 40 % slower, still 3e-5).
GJK_TOLERANCE = 1e-9


def _obstacle_coal(obstacle: ObstacleLike) -> tuple[Any, Any, FloatArray, float]:
    """(coal shape, its placement in W, centre of its bounding sphere [m], its radius [m])."""
    h = float(obstacle.height_m)
    centre = np.array([*obstacle.center_m, 0.5 * h], dtype=float)
    if hasattr(obstacle, "radius_m"):
        shape: Any = coal.Cylinder(float(obstacle.radius_m), h)
        rot, half = np.eye(3), float(obstacle.radius_m)
    else:
        shape = coal.Box(float(obstacle.size_m[0]), float(obstacle.size_m[1]), h)
        rot = pin.rpy.rpyToMatrix(0.0, 0.0, float(obstacle.yaw_rad))
        half = 0.5 * math.hypot(*obstacle.size_m)
    return shape, coal.Transform3s(rot, centre), centre, math.hypot(half, 0.5 * h)


# ----------------------------------------------------------------------------- parts
class _Part(NamedTuple):
    """One collision shape fixed in a joint frame."""

    name: str
    links: tuple[str, ...]  # the URDF links it covers
    joint: int
    shape: Any
    placement: Any  # pin.SE3, in the joint frame
    sphere_center: FloatArray  # in the joint frame [m]
    sphere_radius: float  # [m]
    points: FloatArray  # points whose convex hull contains the shape, in the joint frame (K, 3) [m]
    hull_input: FloatArray | None  # a convex shape's: the points it is the hull of (convex_hull), in its frame [m]


def _shape_points(shape: Any) -> FloatArray:
    """Points in the shape's own frame whose convex hull contains the shape (K, 3) [m]."""
    if isinstance(shape, coal.Box):
        h = np.asarray(shape.halfSide, dtype=float)
        return np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    if isinstance(shape, coal.ConvexBase):
        return np.asarray(shape.points(), dtype=float)
    ang = np.linspace(0.0, 2.0 * math.pi, _CIRCLE_POINTS, endpoint=False)
    ring = np.column_stack((np.cos(ang), np.sin(ang))) / math.cos(math.pi / _CIRCLE_POINTS)
    if isinstance(shape, coal.Sphere):
        r = float(shape.radius)
        return r * np.vstack([np.column_stack((ring, np.full(len(ang), z))) for z in (-1.0, 1.0)])
    if isinstance(shape, coal.Cylinder):
        r, hl = float(shape.radius), float(shape.halfLength)
        return np.vstack([np.column_stack((r * ring, np.full(len(ang), z))) for z in (-hl, hl)])
    raise ModelError(f"collision shape {type(shape).__name__} is not supported (boxes, spheres, cylinders, meshes)")


def convex_hull(points_m: FloatArray) -> Any:
    """coal's convex hull (qhull, options "Qt", no triangles kept) of ``points_m`` (K, 3) [m].

    The one construction of every convex part, so that the compiled distances (:mod:`mobman.backends.native.distances`),
    given the same points, build the same hull, vertex for vertex.
    """
    points = coal.StdVec_Vec3s()
    for p in np.asarray(points_m, dtype=float):
        points.append(p)
    return coal.Convex.convexHull(points, False, "Qt")


def is_polytope(shape: Any) -> bool:
    """Whether the coal shape is a polytope (a convex hull or a box), whose vertices give vertex pairs."""
    return isinstance(shape, (coal.ConvexBase, coal.Box))


def _convex(go: Any) -> tuple[Any, FloatArray | None]:
    """The geometry object's shape, a mesh replaced by the convex hull of its hull's vertices, and those vertices."""
    shape = go.geometry
    if isinstance(shape, coal.BVHModelBase):
        shape.buildConvexHull(False, "Qt")
        vertices = np.asarray(shape.convex.points(), dtype=float)
        return convex_hull(vertices), vertices
    return shape, None


def _make_part(
    name: str, links: tuple[str, ...], joint: int, shape: Any, placement: Any, hull_input: FloatArray | None = None
) -> _Part:
    """A part with its bounding sphere and hull points in the joint frame."""
    pts = _shape_points(shape) @ placement.rotation.T + placement.translation
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = float(np.linalg.norm(pts - centre, axis=1).max())
    return _Part(name, links, joint, shape, pin.SE3(placement), centre, radius, pts, hull_input)


def _parts(robot: MobileManipulator) -> list[_Part]:
    """The robot's collision parts, one per URDF collision element, meshes by their convex hulls."""
    try:
        geom = pin.buildGeomFromUrdfString(
            robot.model, robot.urdf_xml, pin.GeometryType.COLLISION, package_dirs=list(robot.package_dirs)
        )
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"cannot load the collision geometry of {robot.name}: {exc}") from None
    frames = robot.model.frames
    parts = []
    for go in geom.geometryObjects:
        shape, hull_input = _convex(go)
        parts.append(
            _make_part(go.name, (frames[go.parentFrame].name,), int(go.parentJoint), shape, go.placement, hull_input)
        )
    return parts


def _merged(parts: list[_Part], joint: int, name: str) -> _Part:
    """One part for ``parts`` (all on ``joint``): the convex hull of their hull points."""
    if len(parts) == 1:
        return parts[0]
    points = np.vstack([p.points for p in parts])
    links = tuple(dict.fromkeys(lk for p in parts for lk in p.links))
    return _make_part(name, links, joint, convex_hull(points), pin.SE3.Identity(), points)


def torso_joint_ids(robot: MobileManipulator) -> list[int]:
    """Ids of the arm's leading prismatic joints (a lift, as TIAGo's torso).

    The joints of the arm chain before its first joint that is not prismatic.
    """
    out = []
    for name in robot.arm_joint_names:
        jid = robot.model.getJointId(name)
        if robot.model.joints[jid].nq != 1 or not robot.model.joints[jid].shortname().startswith("JointModelP"):
            break
        out.append(jid)
    return out


def robot_parts(robot: MobileManipulator) -> tuple[list[_Part], list[int], list[int]]:
    """(parts, indices of the arm parts, indices of the platform and torso parts).

    The arm parts are the shapes carried by the arm joints past the torso (:func:`torso_joint_ids`), merged
    into one convex hull per joint body (``<joint name>_hull``) where a body has several; the platform and
    torso parts are the others, one per collision element.
    """
    arm = set(robot.arm_subtree_joint_ids()) - set(torso_joint_ids(robot))
    single = _parts(robot)
    body = [p for p in single if p.joint not in arm]
    by_joint: dict[int, list[_Part]] = {}
    for p in single:
        if p.joint in arm:
            by_joint.setdefault(p.joint, []).append(p)
    merged = [_merged(ps, j, f"{robot.model.names[j]}_hull") for j, ps in sorted(by_joint.items())]
    parts = body + merged
    return parts, list(range(len(body), len(parts))), list(range(len(body)))


def robot_footprint(robot: MobileManipulator) -> Footprint:
    """The footprint of ``robot``, from the collision shapes of the platform body and the wheels, at rest.

    :func:`footprint_from_parts` of those shapes (every part not carried by an arm joint), mesh shapes by their convex
    hulls' vertices and round shapes by circumscribed polygons; at rest, as the wheels' projections do not depend on
    their angle.
    """
    arm = set(robot.arm_subtree_joint_ids())
    model = robot.model
    points = []
    for part in _parts(robot):
        if part.joint in arm:
            continue
        placement = pin.SE3.Identity() if part.joint == 1 else model.jointPlacements[part.joint]
        if part.joint > 1 and model.parents[part.joint] != 1:
            raise ModelError(f"platform part '{part.name}' is not carried by the platform body or a wheel")
        points.append(part.points @ placement.rotation.T + placement.translation)
    if not points:
        raise ModelError(f"{robot.name} has no collision geometry on its platform; give a footprint")
    return footprint_from_parts(np.vstack(points), f"{robot.name} platform collision shapes")


def _coal_witness(d: float, result: Any) -> tuple[FloatArray, FloatArray, FloatArray, list[float]]:
    """The witness points, the normal and the first witness point as floats, of coal's signed distance ``d`` [m].

    The witness points on shapes 1 and 2 (3,) in W [m], the unit normal from 1 to 2 (3,) and the first witness point as
    floats [m]; ``result``: the distance's ``coal.DistanceResult``.
    """
    p1, p2 = result.getNearestPoint1(), result.getNearestPoint2()
    first, (x2, y2, z2) = p1.tolist(), p2.tolist()
    gx, gy, gz = x2 - first[0], y2 - first[1], z2 - first[2]
    length = math.sqrt(gx * gx + gy * gy + gz * gz)
    # apart, the witness points give the normal more accurately than coal's normal (which GJK stops early on)
    nx, ny, nz = (gx / length, gy / length, gz / length) if length > 1e-9 and d > 0.0 else result.normal.tolist()
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    return p1, p2, np.array([nx / norm, ny / norm, nz / norm]), first


def _coal_distance(
    s1: Any, t1: Any, s2: Any, t2: Any, request: Any
) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """coal's signed distance [m] between two placed shapes, its witness points [m] and the normal from 1 to 2."""
    result = coal.DistanceResult()
    d = float(coal.distance(s1, t1, s2, t2, request, result))
    return (d, *_coal_witness(d, result)[:3])


def _parts_geometry(parts: list[_Part]) -> tuple[Any, Any]:
    """A Pinocchio geometry model of the parts and of their bounding spheres, and its data.

    The parts are objects 0 .. n-1, their bounding spheres objects n .. 2n-1; ``updateGeometryPlacements`` places them
    all in W in one call.
    """
    geometry = pin.GeometryModel()
    for p in parts:
        geometry.addGeometryObject(pin.GeometryObject(p.name, p.joint, p.placement, p.shape))
    for p in parts:
        centre = pin.SE3(np.eye(3), p.sphere_center)
        geometry.addGeometryObject(
            pin.GeometryObject(f"{p.name}_bounding_sphere", p.joint, centre, coal.Sphere(p.sphere_radius))
        )
    return geometry, pin.GeometryData(geometry)


def _stacked_view(vectors: list[FloatArray]) -> FloatArray | None:
    """A read-only (len(vectors), 3) array over the memory of ``vectors``, following them without a copy.

    ``vectors``: NumPy views (3,) into memory that Pinocchio updates in place, e.g. the translations of a
    ``GeometryData``'s placements. None unless they lie at one constant stride (then stack them at each use).
    """
    if not vectors or any(v.flags.owndata or v.shape != (3,) or v.strides != (8,) for v in vectors):
        return None
    addresses = [v.__array_interface__["data"][0] for v in vectors]
    stride = addresses[1] - addresses[0] if len(vectors) > 1 else 0
    if any(b - a != stride for a, b in zip(addresses, addresses[1:])):
        return None
    out: FloatArray = np.lib.stride_tricks.as_strided(vectors[0], (len(vectors), 3), (stride, 8), writeable=False)
    return out
