"""Signed distances between the robot, its obstacles and itself, and their Jacobians.

Frames: W is the world (z up, the floor is z = 0); P is the platform frame (x forward, y left, origin
on the ground); every collision shape is fixed in a Pinocchio joint frame. Every vector below is in W.

The collision geometry is the URDF's ``<collision>`` elements, read by Pinocchio
(``buildGeomFromUrdf`` on the robot's own model, whose frames keep the links of the locked joints at
their locked values). Each geometry object is one *part*; a mesh part is replaced by its convex hull
(so every distance is between convex shapes, signed, and smooth almost everywhere). Parts carried by
the arm joints (and every joint they carry) are *arm parts*; the others (the platform body and the
wheels) are *platform parts*.

Three kinds of pairs are measured (:meth:`DistanceModel.evaluate`):

* ``"footprint"``: the platform's footprint (:class:`Footprint`, a 2-D shape in P) against each
  obstacle's floor shape, in closed form in the floor plane (both are vertical prisms from the floor).
* ``"obstacle"``: each arm part against each obstacle (coal's signed distance between the part's
  shape and the obstacle's cylinder or box).
* ``"self"``: each arm part against each part of another joint body, except the ignored pairs
  (:attr:`DistanceModel.ignored_pairs`: adjacent bodies, pairs closer than ``contact_margin_m`` at the
  reference posture, and the caller's).

For a pair (A, B) with witness points p_a on A and p_b on B and the unit normal n from A to B,
d = n . (p_b - p_a), and

    d'  = J_d v,            J_d = n^T (J_pb - J_pa)                                   (1, nv)
    d'' ~ J_d S u + n^T (a_pb - a_pa)                                             [m/s^2]

with J_p the Jacobian of the point of the body at p (LOCAL_WORLD_ALIGNED: the rate of p in W) and
a_p its classical acceleration at zero joint acceleration (v' = S u = 0). J_d is exact wherever d is
differentiable (the witness points may slide on the surfaces, but they do so along directions
orthogonal to n). The drift ignores the rate of change of n and of the witness points; for a pure
relative translation of two convex shapes d is a convex function of the translation, so the ignored
term is >= 0 and the drift under-estimates d'' (the safe side for a barrier). It is exact when n stays
constant and the witness points stay the same material points, e.g. a body translating along the
normal of a face or of a cylinder's axis, without rotating. For the footprint, a polygon grown by a
radius, the Jacobian and the drift are taken at the core polygon's witness point (the grown one lies
``radius`` further along n): a round footprint turning in place then has the drift it really has, 0,
not the centripetal acceleration of the rim point, which would over-estimate d'' (the unsafe side).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from mobman import se2
from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.core.model import MobileManipulator
from mobman.errors import InputError, ModelError

#: Points per circle when a round shape's floor projection is bounded by a polygon (the polygon's
#: vertices are pushed out by 1 / cos(pi / N) so that it contains the circle).
_CIRCLE_POINTS = 64
#: coal's GJK tolerance [m]. Between two curved shapes (two cylinders) GJK's witness points and normal converge
#: slowly: J_d v is then off by up to about 1e-4 of |v| (measured), and a tighter tolerance costs more time
#: than it gains (1e-12: 40 % slower, still 3e-5).
GJK_TOLERANCE = 1e-9


class CylinderLike(Protocol):
    """A vertical cylinder on the floor (:class:`mobman.description.obstacles.CylinderObstacle`)."""

    @property
    def center_m(self) -> tuple[float, float]:
        """(x, y) of its axis in W [m]."""
        ...

    @property
    def radius_m(self) -> float:
        """Radius [m]."""
        ...

    @property
    def height_m(self) -> float:
        """Height above the floor [m]."""
        ...


class BoxLike(Protocol):
    """A vertical box on the floor (:class:`mobman.description.obstacles.BoxObstacle`)."""

    @property
    def center_m(self) -> tuple[float, float]:
        """(x, y) of its centre line in W [m]."""
        ...

    @property
    def size_m(self) -> tuple[float, float]:
        """Full lengths along its x and y axes [m]."""
        ...

    @property
    def height_m(self) -> float:
        """Height above the floor [m]."""
        ...

    @property
    def yaw_rad(self) -> float:
        """Angle from W's x axis to its x axis [rad]."""
        ...


ObstacleLike = CylinderLike | BoxLike


@dataclass(frozen=True)
class Footprint:
    """The platform's shape in the floor plane: a convex polygon in P grown by a radius.

    A circle is one vertex and its radius; a rectangle is four vertices (counter-clockwise) and radius 0.

    Attributes:
        vertices_m: the polygon's vertices (x, y) in P [m], counter-clockwise (1, 2 or more).
        radius_m: the radius the polygon is grown by [m] (>= 0).
        source: how it was obtained.
    """

    vertices_m: tuple[tuple[float, float], ...]
    radius_m: float = 0.0
    source: str = ""

    def __post_init__(self) -> None:
        v = finite_array("footprint vertices_m", self.vertices_m, (None, 2))
        if len(v) == 0:
            raise InputError("footprint vertices_m must hold at least one vertex")
        if len(v) > 2 and _signed_area(v) <= 0.0:
            raise InputError("footprint vertices_m must be counter-clockwise and span an area")
        object.__setattr__(self, "vertices_m", tuple((float(x), float(y)) for x, y in v))
        object.__setattr__(self, "radius_m", finite_float("footprint radius_m", self.radius_m, nonnegative=True))

    @classmethod
    def circle(cls, center_m: Sequence[float], radius_m: float, source: str = "") -> Footprint:
        """A disk of ``radius_m`` [m] centred at ``center_m`` (x, y) in P [m]."""
        c = finite_array("footprint center_m", center_m, (2,))
        return cls(((float(c[0]), float(c[1])),), radius_m, source)

    @classmethod
    def rectangle(cls, x_m: Sequence[float], y_m: Sequence[float], source: str = "") -> Footprint:
        """The rectangle [x_min, x_max] x [y_min, y_max] in P [m]."""
        (x0, x1), (y0, y1) = finite_array("footprint x_m", x_m, (2,)), finite_array("footprint y_m", y_m, (2,))
        if not (x1 > x0 and y1 > y0):
            raise InputError(f"footprint rectangle must have x_min < x_max and y_min < y_max, got {x_m}, {y_m}")
        return cls(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), 0.0, source)

    @property
    def area_m2(self) -> float:
        """The footprint's area [m^2]."""
        v, r = np.asarray(self.vertices_m), self.radius_m
        perimeter = float(np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1).sum()) if len(v) > 1 else 0.0
        return (_signed_area(v) if len(v) > 2 else 0.0) + perimeter * r + math.pi * r * r


def _signed_area(v: FloatArray) -> float:
    """The signed area of the polygon ``v`` (N, 2) [m^2] (> 0 counter-clockwise)."""
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


# ----------------------------------------------------------------------------- 2-D closed forms
def _segment_point(a: FloatArray, b: FloatArray, p: FloatArray) -> FloatArray:
    """The point of the segment [a, b] nearest to p."""
    ab = b - a
    den = float(ab @ ab)
    t = 0.0 if den == 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / den))
    out: FloatArray = a + t * ab
    return out


def _edge_normals(v: FloatArray) -> FloatArray:
    """Outward unit normals of the edges of the counter-clockwise polygon ``v`` (none for 1 or 2 vertices
    but a segment's two sides)."""
    if len(v) == 1:
        return np.zeros((0, 2))
    e = np.roll(v, -1, axis=0) - v
    if len(v) == 2:
        e = e[:1]
    n = np.column_stack((e[:, 1], -e[:, 0]))
    n /= np.linalg.norm(n, axis=1)[:, None]
    return np.vstack((n, -n)) if len(v) == 2 else n


def _core_distance(pa: FloatArray, pb: FloatArray) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """Signed distance between the convex polygons ``pa`` and ``pb`` (vertices (N, 2), counter-clockwise),
    their witness points and the unit normal from A to B.

    Separated: the nearest vertex-edge pair. Overlapping: the axis of least overlap among the edge normals
    (exact for convex polygons), the deepest vertex of one polygon and its projection on the other's edge.
    """
    best_sep, best = -math.inf, (np.zeros(2), np.zeros(2), np.array([1.0, 0.0]))
    for sign, own, other in ((1.0, pa, pb), (-1.0, pb, pa)):
        for n in _edge_normals(own):
            k = int(np.argmin(other @ n))
            sep = float(other[k] @ n - np.max(own @ n))
            if sep > best_sep:
                deep = other[k]
                best_sep, best = sep, ((deep - sep * n, deep) if sign > 0 else (deep, deep - sep * n)) + (sign * n,)
    if best_sep <= 0.0 and best_sep > -math.inf:
        return best_sep, best[0], best[1], best[2]
    d, wa, wb = math.inf, pa[0], pb[0]
    for own, other, flip in ((pa, pb, False), (pb, pa, True)):
        edges = [(own[i], own[(i + 1) % len(own)]) for i in range(len(own))]
        for p in other:
            for a, b in edges:
                c = _segment_point(a, b, p)
                dist = float(np.hypot(*(p - c)))
                if dist < d:
                    d, (wa, wb) = dist, ((p, c) if flip else (c, p))
    n = (wb - wa) / d if d > 0.0 else np.array([1.0, 0.0])
    return d, wa, wb, n


def floor_distance(
    a: FloatArray, radius_a: float, b: FloatArray, radius_b: float
) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """Signed distance [m] between two rounded convex polygons in the floor plane.

    Args:
        a, b: the polygons' vertices (N, 2) [m], counter-clockwise (one vertex: a disk's centre).
        radius_a, radius_b: the radii they are grown by [m].

    Returns:
        (d, witness point on A, witness point on B, unit normal from A to B), with d = n . (p_b - p_a),
        negative when they overlap.
    """
    d, wa, wb, n = _core_distance(a, b)
    return d - radius_a - radius_b, wa + radius_a * n, wb - radius_b * n, n


# ----------------------------------------------------------------------------- obstacles
def obstacle_floor_shape(obstacle: ObstacleLike) -> tuple[FloatArray, float]:
    """The obstacle's floor shape as (vertices (N, 2) in W [m], radius [m])."""
    c = np.asarray(obstacle.center_m, dtype=float)
    if hasattr(obstacle, "radius_m"):
        return c[None, :], float(obstacle.radius_m)
    sx, sy = obstacle.size_m
    local = 0.5 * np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]])
    return c + se2.rotate(float(obstacle.yaw_rad), local), 0.0


def footprint_clearance(footprint: Footprint, pose: ArrayLike, obstacle: ObstacleLike) -> float:
    """Signed distance [m] between the footprint with the platform at ``pose`` (x [m], y [m], heading [rad]
    in W) and the obstacle's floor shape (negative when they overlap)."""
    x, y, heading = (float(v) for v in np.asarray(pose, dtype=float)[:3])
    verts = se2.platform_to_world(x, y, heading, np.asarray(footprint.vertices_m, dtype=float))
    shape, radius = obstacle_floor_shape(obstacle)
    return floor_distance(verts, footprint.radius_m, shape, radius)[0]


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


def _convex(go: Any) -> Any:
    """The geometry object's shape, a mesh replaced by its convex hull."""
    shape = go.geometry
    if isinstance(shape, coal.BVHModelBase):
        shape.buildConvexHull(True, "Qt")
        return shape.convex
    return shape


def _make_part(name: str, links: tuple[str, ...], joint: int, shape: Any, placement: Any) -> _Part:
    """A part with its bounding sphere and hull points in the joint frame."""
    pts = _shape_points(shape) @ placement.rotation.T + placement.translation
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = float(np.linalg.norm(pts - centre, axis=1).max())
    return _Part(name, links, joint, shape, pin.SE3(placement), centre, radius, pts)


def _parts(robot: MobileManipulator) -> list[_Part]:
    """The robot's collision parts, one per URDF collision element, meshes by their convex hulls."""
    try:
        geom = pin.buildGeomFromUrdfString(
            robot.model, robot.urdf_xml, pin.GeometryType.COLLISION, package_dirs=list(robot.package_dirs)
        )
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"cannot load the collision geometry of {robot.name}: {exc}") from None
    frames = robot.model.frames
    return [
        _make_part(go.name, (frames[go.parentFrame].name,), int(go.parentJoint), _convex(go), go.placement)
        for go in geom.geometryObjects
    ]


def _merged(parts: list[_Part], joint: int, name: str) -> _Part:
    """One part for ``parts`` (all on ``joint``): the convex hull of their hull points."""
    if len(parts) == 1:
        return parts[0]
    points = coal.StdVec_Vec3s()
    for p in np.vstack([p.points for p in parts]):
        points.append(p)
    hull = coal.Convex.convexHull(points, False, "Qt")
    links = tuple(dict.fromkeys(lk for p in parts for lk in p.links))
    return _make_part(name, links, joint, hull, pin.SE3.Identity())


def torso_joint_ids(robot: MobileManipulator) -> list[int]:
    """Ids of the arm's leading prismatic joints (a lift, as TIAGo's torso): the joints of the arm chain
    before its first joint that is not prismatic."""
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


# ----------------------------------------------------------------------------- footprint
def footprint_from_parts(points_m: FloatArray, source: str) -> Footprint:
    """The footprint of the platform whose collision shapes lie in the convex hull of ``points_m`` (K, 3)
    in P [m]: the smaller (in area) of the axis-aligned rectangle around their floor projection and the
    circle about that rectangle's centre through the farthest point."""
    xy = np.asarray(points_m, dtype=float)[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = float(np.linalg.norm(xy - centre, axis=1).max())
    rect = Footprint.rectangle((lo[0], hi[0]), (lo[1], hi[1]), f"{source}: bounding rectangle")
    circle = Footprint.circle(centre, radius, f"{source}: bounding circle about the rectangle's centre")
    return rect if rect.area_m2 <= circle.area_m2 else circle


def robot_footprint(robot: MobileManipulator) -> Footprint:
    """The footprint of ``robot``: :func:`footprint_from_parts` of the collision shapes of the platform body
    and the wheels (every part not carried by an arm joint), mesh shapes by their convex hulls' vertices and
    round shapes by circumscribed polygons; at rest (the wheels' projections do not depend on their angle)."""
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


# ----------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class DistanceOptions:
    """Which pairs :class:`DistanceModel` measures.

    Attributes:
        influence_m: pairs farther apart than this are left out of :class:`Clearances` [m] (> 0); a pair whose
            bounding spheres are farther apart is not computed at all.
        contact_margin_m: self pairs closer than this at the reference posture are ignored [m] (>= 0): a real
            URDF's neighbouring shapes often touch or overlap where the links join.
        reference_arm: the arm joint values of the reference posture [rad or m] (default: all 0, the
            neutral posture), platform at the origin and wheels at 0.
        ignore: more self pairs to ignore, as (name, name); a name is a part's (the geometry object's, e.g.
            ``arm_1_link_0``) or a link's (every part of that link).
        footprint: the platform's footprint; default :func:`robot_footprint`.
        self_collision: False: no self pairs are measured.
        arm_influence_m: the influence distance of the obstacle and self pairs [m] (> 0; default ``influence_m``):
            the footprint's pairs are closed forms, cheap at any range, the others are coal's GJK.
    """

    influence_m: float = 0.3
    contact_margin_m: float = 0.005
    reference_arm: tuple[float, ...] | None = None
    ignore: tuple[tuple[str, str], ...] = ()
    footprint: Footprint | None = None
    self_collision: bool = True
    arm_influence_m: float | None = None

    def __post_init__(self) -> None:
        finite_float("influence_m", self.influence_m, positive=True)
        if self.arm_influence_m is not None:
            finite_float("arm_influence_m", self.arm_influence_m, positive=True)
        finite_float("contact_margin_m", self.contact_margin_m, nonnegative=True)
        if self.reference_arm is not None:
            arm = finite_array("reference_arm", self.reference_arm, (None,))
            object.__setattr__(self, "reference_arm", tuple(float(x) for x in arm))
        pairs = tuple(tuple(p) for p in self.ignore)
        if any(len(p) != 2 or not all(isinstance(n, str) for n in p) for p in pairs):
            raise InputError(f"ignore must hold pairs of names, got {self.ignore!r}")
        object.__setattr__(self, "ignore", pairs)
        if self.footprint is not None and not isinstance(self.footprint, Footprint):
            raise InputError(f"footprint must be a Footprint, got {self.footprint!r}")
        if not isinstance(self.self_collision, bool):
            raise InputError(f"self_collision must be True or False, got {self.self_collision!r}")


class PairClearance(NamedTuple):
    """The distance of one pair (A, B) at one state; vectors in W.

    Attributes:
        kind: ``"footprint"``, ``"obstacle"`` or ``"self"``.
        name_a, name_b: the robot's part (or ``"footprint"``), and the obstacle (``"obstacle <i>"``) or part.
        distance_m: signed distance d [m], negative when they overlap.
        point_a_m, point_b_m: witness points p_a on A and p_b on B (3,) [m].
        normal: unit normal n from A to B (3,), d = n . (p_b - p_a).
        jacobian: J_d = n^T (J_pb - J_pa) (nv,) [m per unit of v]: d' = J_d v.
        drift_m_s2: n^T (a_pb - a_pa) at zero joint acceleration [m/s^2]: d'' ~ J_d S u + drift.
    """

    kind: str
    name_a: str
    name_b: str
    distance_m: float
    point_a_m: FloatArray
    point_b_m: FloatArray
    normal: FloatArray
    jacobian: FloatArray
    drift_m_s2: float


class Clearances(NamedTuple):
    """Every pair within the influence distance at one state.

    Attributes:
        pairs: the pairs, footprint pairs first, then obstacle pairs, then self pairs.
        skipped: how many pairs were not computed because their bounding spheres were beyond the influence.
    """

    pairs: tuple[PairClearance, ...]
    skipped: int

    @property
    def distances_m(self) -> FloatArray:
        """d of every pair (m,) [m]."""
        return np.array([p.distance_m for p in self.pairs])

    @property
    def jacobians(self) -> FloatArray:
        """J_d of every pair stacked (m, nv)."""
        return np.array([p.jacobian for p in self.pairs]).reshape(len(self.pairs), -1)

    @property
    def drifts_m_s2(self) -> FloatArray:
        """The drift of every pair (m,) [m/s^2]."""
        return np.array([p.drift_m_s2 for p in self.pairs])


def _cross_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """a x b row by row for (m, 3) arrays (NumPy's ``cross`` costs several times more on so few rows)."""
    (a0, a1, a2), (b0, b1, b2) = a.T, b.T
    return np.column_stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def _world_motion(data: Any, joints: FloatArray) -> FloatArray:
    """(len(joints), 4, 3): each joint's spatial velocity (linear, angular) and acceleration (linear, angular) in
    W at W's origin (joint 0, fixed in W: zeros), at the data's joint accelerations."""
    out = np.zeros((len(joints), 4, 3))
    for k, joint in enumerate(joints.tolist()):
        if joint > 0:
            m = data.oMi[joint]
            vel, acc = m.act(data.v[joint]), m.act(data.a[joint])
            out[k] = vel.linear, vel.angular, acc.linear, acc.angular
    return out


#: One measured pair before its Jacobian: kind, names, joints (0: fixed in W), (d, p_a, p_b, n), and the radius
#: [m] A is grown by (its witness point's material point is p_a - radius n; 0 for a shape that is not grown).
_Witness = tuple[str, tuple[str, str], tuple[int, int], tuple[float, FloatArray, FloatArray, FloatArray], float]


def _finish(data: Any, supports: FloatArray, found: list[_Witness]) -> tuple[PairClearance, ...]:
    """The pairs' Jacobians and drifts, all pairs at once.

    ``data.J`` holds every joint's motion subspace in W (``computeJointJacobians``); the Jacobian of joint j's
    body is its columns of the joints that support j (``supports[j]``, 0 or 1), so
    n^T J_p = (n^T J_lin + (p x n)^T J_ang) * supports[j]. A point p of joint j's body has the classical
    acceleration a0 + alpha x p + w x (v0 + w x p) from j's spatial motion (v0, w; a0, alpha) in W.
    A grown shape's witness point slides round its core's: the material point is the core's, p_a - radius n.
    """
    if not found:
        return ()
    normals = np.array([w[3][3] for w in found])
    joints = np.array([w[2] for w in found], dtype=int)  # (m, 2)
    points = (
        np.array([w[3][1] for w in found]) - np.array([w[4] for w in found])[:, None] * normals,
        np.array([w[3][2] for w in found]),
    )
    used, where = np.unique(joints, return_inverse=True)
    motion = _world_motion(data, used)[where.reshape(joints.shape)]  # (m, 2, 4, 3)
    jac_lin, jac_ang = data.J[:3], data.J[3:]
    rows = np.zeros((len(found), jac_lin.shape[1]))
    drift = np.zeros(len(found))
    for side, sign in ((0, -1.0), (1, 1.0)):
        p, joint = points[side], joints[:, side]
        rows += sign * (normals @ jac_lin + _cross_rows(p, normals) @ jac_ang) * supports[joint]
        v0, w, a0, alpha = (motion[:, side, k] for k in range(4))
        acc = a0 + _cross_rows(alpha, p) + _cross_rows(w, v0 + _cross_rows(w, p))
        drift += sign * np.einsum("ij,ij->i", normals, acc)
    return tuple(
        PairClearance(kind, names[0], names[1], float(d), pa, pb, n, rows[k], float(drift[k]))
        for k, (kind, names, _, (d, pa, pb, n), _) in enumerate(found)
    )


def _coal_distance(
    s1: Any, t1: Any, s2: Any, t2: Any, request: Any
) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """coal's signed distance between two placed shapes, its witness points and the normal from 1 to 2."""
    result = coal.DistanceResult()
    d = coal.distance(s1, t1, s2, t2, request, result)
    p1, p2 = np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2())
    gap = p2 - p1
    length = math.sqrt(float(gap @ gap))
    # apart, the witness points give the normal more accurately than coal's normal (which GJK stops early on)
    n = gap / length if length > 1e-9 and d > 0.0 else np.array(result.normal)
    return float(d), p1, p2, n / math.sqrt(float(n @ n))


def _support_masks(model: Any) -> FloatArray:
    """(njoints, nv): 1 in the velocity columns of the joints that support each joint (itself included)."""
    masks = np.zeros((model.njoints, model.nv))
    for j in range(1, model.njoints):
        for k in model.supports[j]:
            if k > 0:
                jk = model.joints[k]
                masks[j, jk.idx_v : jk.idx_v + jk.nv] = 1.0
    return masks


def _point_to_prisms(points: FloatArray, obstacle: ObstacleLike) -> FloatArray:
    """Distances [m] from ``points`` (K, 3) in W to the obstacle's vertical prism (0 inside it)."""
    rel = points[:, :2] - np.asarray(obstacle.center_m, dtype=float)
    if hasattr(obstacle, "radius_m"):
        out_xy = np.maximum(np.linalg.norm(rel, axis=1) - float(obstacle.radius_m), 0.0)
    else:
        c, s = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
        local = rel @ np.array([[c, -s], [s, c]])
        out_xy = np.linalg.norm(np.maximum(np.abs(local) - 0.5 * np.asarray(obstacle.size_m), 0.0), axis=1)
    z = points[:, 2]
    out_z = np.maximum(np.maximum(z - float(obstacle.height_m), -z), 0.0)
    out: FloatArray = np.hypot(out_xy, out_z)
    return out


class DistanceModel:
    """The distances of one robot to a set of obstacles and to itself (module docstring).

    Args:
        robot: the mobile manipulator.
        obstacles: the obstacles (e.g. ``World.obstacles`` of :mod:`mobman.description.obstacles`).
        options: which pairs are measured.

    Attributes:
        footprint: the platform's footprint in P.
        self_pairs: the self pairs measured, as (part index, part index).
        ignored_pairs: part names (a, b) -> why the pair is not measured ("adjacent", "in contact at the
            reference posture (d = ... m)", "ignored by the caller").

    One object serves one loop at a time: it keeps a Pinocchio ``Data`` of its own.
    """

    def __init__(
        self, robot: MobileManipulator, obstacles: Sequence[ObstacleLike] = (), options: DistanceOptions | None = None
    ):
        self.robot, self.options = robot, options or DistanceOptions()
        self.obstacles = tuple(obstacles)
        self._parts, self._arm, self._body = robot_parts(robot)
        torso = set(torso_joint_ids(robot))
        self._near_obstacles = self._arm + [i for i in self._body if self._parts[i].joint in torso]
        self.footprint = self.options.footprint or robot_footprint(robot)
        self._data = robot.model.createData()
        self._zero = np.zeros(robot.nv)
        self._request = coal.DistanceRequest()
        self._request.gjk_tolerance = GJK_TOLERANCE
        self._obstacle_shapes = [_obstacle_coal(o) for o in self.obstacles]
        self._obstacle_floor = [obstacle_floor_shape(o) for o in self.obstacles]
        self.ignored_pairs: dict[tuple[str, str], str] = {}
        self.self_pairs: tuple[tuple[int, int], ...] = ()
        if self.options.self_collision:
            self.self_pairs = self._choose_self_pairs(self._candidate_self_pairs())
        self._self_a = np.array([a for a, _ in self.self_pairs], dtype=int)
        self._self_b = np.array([b for _, b in self.self_pairs], dtype=int)
        self._part_joint = np.array([p.joint for p in self._parts], dtype=int)
        self._part_centre = np.array([p.sphere_center for p in self._parts]).reshape(-1, 3)
        self._part_radius = np.array([p.sphere_radius for p in self._parts])
        self._supports = _support_masks(robot.model)
        self._arm_influence = self.options.arm_influence_m or self.options.influence_m

    @property
    def part_names(self) -> tuple[str, ...]:
        """The collision parts' names (the URDF geometry objects')."""
        return tuple(p.name for p in self._parts)

    def _candidate_self_pairs(self) -> list[tuple[int, int]]:
        """Pairs (arm part, platform or torso part); those of adjacent bodies are recorded as ignored."""
        parents = self.robot.model.parents
        out = []
        for i in self._arm:
            a = self._parts[i]
            for k in self._body:
                b = self._parts[k]
                if parents[a.joint] == b.joint or parents[b.joint] == a.joint:
                    self.ignored_pairs[(a.name, b.name)] = "adjacent"
                else:
                    out.append((i, k))
        return out

    def _choose_self_pairs(self, candidates: list[tuple[int, int]]) -> tuple[tuple[int, int], ...]:
        """The candidates less the caller's pairs and those in contact at the reference posture."""
        names = {p.name for p in self._parts} | {lk for p in self._parts for lk in p.links}
        for pair in self.options.ignore:
            for name in pair:
                if name not in names:
                    raise InputError(f"ignore names '{name}', which is neither a collision part nor a link")
        wanted = {frozenset(pair) for pair in self.options.ignore}
        robot = self.robot
        arm = self.options.reference_arm
        q = robot.configuration(robot.neutral_coordinates(arm=arm))
        pin.framesForwardKinematics(robot.model, self._data, q)
        kept = []
        for i, k in candidates:
            a, b = self._parts[i], self._parts[k]
            if any(frozenset((x, y)) in wanted for x in (a.name, *a.links) for y in (b.name, *b.links)):
                self.ignored_pairs[(a.name, b.name)] = "ignored by the caller"
                continue
            d = _coal_distance(a.shape, self._place(i), b.shape, self._place(k), self._request)[0]
            if d < self.options.contact_margin_m:
                self.ignored_pairs[(a.name, b.name)] = f"in contact at the reference posture (d = {d:.4f} m)"
            else:
                kept.append((i, k))
        return tuple(kept)

    def _place(self, i: int) -> Any:
        """The coal placement in W of part ``i`` at the data's configuration."""
        part = self._parts[i]
        m = self._data.oMi[part.joint] * part.placement
        return coal.Transform3s(m.rotation, m.translation)

    def evaluate(self, q: FloatArray, v: FloatArray) -> Clearances:
        """Every pair within the influence distance at the state (q, v) (Pinocchio's q (nq,) and v (nv,)).

        The drift of each pair is taken at v with zero joint acceleration; pass v = S nu.
        """
        model, data = self.robot.model, self._data
        pin.forwardKinematics(model, data, q, v, self._zero)
        pin.computeJointJacobians(model, data)
        rot = np.array([data.oMi[j].rotation for j in range(model.njoints)])
        trans = np.array([data.oMi[j].translation for j in range(model.njoints)])
        pj = self._part_joint
        centres = np.einsum("kij,kj->ki", rot[pj], self._part_centre) + trans[pj]
        placed: dict[int, Any] = {}
        found = self._footprint_pairs(rot[1], trans[1])
        obstacle_pairs, skipped = self._obstacle_pairs(centres, placed)
        self_pairs, skipped_self = self._self_collision_pairs(centres, placed)
        return Clearances(_finish(data, self._supports, found + obstacle_pairs + self_pairs), skipped + skipped_self)

    def _footprint_pairs(self, rot: FloatArray, trans: FloatArray) -> list[_Witness]:
        """The footprint against each obstacle, in closed form in the floor plane (witness points at z = 0)."""
        verts = np.asarray(self.footprint.vertices_m) @ rot[:2, :2].T + trans[:2]
        out: list[_Witness] = []
        for i, (obs_verts, obs_radius) in enumerate(self._obstacle_floor):
            d, wa, wb, n = floor_distance(verts, self.footprint.radius_m, obs_verts, obs_radius)
            if d <= self.options.influence_m:
                witness = (d, np.append(wa, 0.0), np.append(wb, 0.0), np.append(n, 0.0))
                out.append(("footprint", ("footprint", f"obstacle {i}"), (1, 0), witness, self.footprint.radius_m))
        return out

    def _obstacle_pairs(self, centres: FloatArray, placed: dict[int, Any]) -> tuple[list[_Witness], int]:
        """Each arm or torso part against each obstacle, prefiltered by the parts' bounding spheres."""
        out: list[_Witness] = []
        skipped, influence = 0, self._arm_influence
        arm = np.asarray(self._near_obstacles, dtype=int)
        for k, obstacle in enumerate(self.obstacles):
            bound = _point_to_prisms(centres[arm], obstacle) - self._part_radius[arm]
            near = arm[bound <= influence]
            skipped += len(arm) - len(near)
            shape, pose = self._obstacle_shapes[k][:2]
            for i in near:
                if i not in placed:
                    placed[i] = self._place(i)
                witness = _coal_distance(self._parts[i].shape, placed[i], shape, pose, self._request)
                if witness[0] <= influence:
                    names = (self._parts[i].name, f"obstacle {k}")
                    out.append(("obstacle", names, (self._parts[i].joint, 0), witness, 0.0))
        return out, skipped

    def _self_collision_pairs(self, centres: FloatArray, placed: dict[int, Any]) -> tuple[list[_Witness], int]:
        """The self pairs, prefiltered by the parts' bounding spheres."""
        if not self.self_pairs:
            return [], 0
        a, b = self._self_a, self._self_b
        bound = np.linalg.norm(centres[a] - centres[b], axis=1) - self._part_radius[a] - self._part_radius[b]
        near = np.flatnonzero(bound <= self._arm_influence)
        out: list[_Witness] = []
        for k in near:
            i, j = int(a[k]), int(b[k])
            for x in (i, j):
                if x not in placed:
                    placed[x] = self._place(x)
            pa, pb = self._parts[i], self._parts[j]
            witness = _coal_distance(pa.shape, placed[i], pb.shape, placed[j], self._request)
            if witness[0] <= self._arm_influence:
                out.append(("self", (pa.name, pb.name), (pa.joint, pb.joint), witness, 0.0))
        return out, len(a) - len(near)
