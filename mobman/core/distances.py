"""Signed distances between the robot, its obstacles and itself, and their Jacobians.

Frames: W is the world (z up, the floor is z = 0); P is the platform frame (x forward, y left, origin
on the ground); every collision shape is fixed in a Pinocchio joint frame. Every vector below is in W.

The collision geometry is the URDF's ``<collision>`` elements, read by Pinocchio
(``buildGeomFromUrdf`` on the robot's own model, whose frames keep the links of the locked joints at
their locked values). Each geometry object is one *part*; a mesh part is replaced by its convex hull
(so every distance is between convex shapes, signed, and smooth almost everywhere). Parts carried by
the arm joints (and every joint they carry) are *arm parts*; the others (the platform body and the
wheels) are *platform parts*.

The pairs measured (:meth:`DistanceModel.evaluate`):

* ``"footprint"``: the platform's footprint (:class:`Footprint`, a 2-D shape in P) against each
  obstacle's floor shape, in closed form in the floor plane (both are vertical prisms from the floor).
* ``"obstacle"``: each arm part against each obstacle (coal's signed distance between the part's
  shape and the obstacle's cylinder or box).
* ``"vertex"`` (with a vertex band, below): vertices of an arm or torso polytope near an obstacle.
* ``"self"``: each arm part against each part of another joint body, except the ignored pairs
  (:attr:`DistanceModel.ignored_pairs`: adjacent bodies, pairs closer than ``contact_margin_m`` at the
  reference posture, and the caller's).

**Vertex pairs** (``DistanceOptions.vertex_band_m``): a polytope part (a convex hull or a box) against an
obstacle has one distance, the smallest over its vertices when a vertex is nearest; as the part turns, the nearest
vertex changes and d' jumps (d is the minimum of smooth functions). With a band, each vertex within the band of the
pair's distance (but the pair's own witness point) is a ``"vertex"`` pair of its own: the vertex, a material point
of the part, against the obstacle's prism, in closed form (:func:`prism_witnesses`), with a rate that is continuous
while it stays outside the prism. A barrier on each keeps the vertex that becomes the nearest one already in hand.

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
from mobman._types import FloatArray, IntArray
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
#: A vertex pair is left out when its vertex is within this of its pair's witness point [m]: the same row twice.
VERTEX_SEPARATION_M = 1e-6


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
    """coal's convex hull (qhull, options "Qt", no triangles kept) of ``points_m`` (K, 3) [m]: the one construction of
    every convex part, so that the compiled distances (:mod:`mobman.backends.native.distances`), given the same
    points, build the same hull, vertex for vertex."""
    points = coal.StdVec_Vec3s()
    for p in np.asarray(points_m, dtype=float):
        points.append(p)
    return coal.Convex.convexHull(points, False, "Qt")


def is_polytope(shape: Any) -> bool:
    """Whether the coal shape is a polytope (a convex hull or a box), whose vertices give vertex pairs."""
    return isinstance(shape, (coal.ConvexBase, coal.Box))


def vertex_pair_name(part: str, vertex: int) -> str:
    """The name of the vertex pair of vertex ``vertex`` of part ``part`` (its side A)."""
    return f"{part} vertex {vertex}"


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
        vertex_band_m: None (the default): one pair per (part, obstacle). A distance [m] (>= 0): each polytope part
            (a convex hull or a box) within the influence of an obstacle also gives one ``"vertex"`` pair per vertex
            of it within this band of the pair's distance (module docstring, "Vertex pairs").
    """

    influence_m: float = 0.3
    contact_margin_m: float = 0.005
    reference_arm: tuple[float, ...] | None = None
    ignore: tuple[tuple[str, str], ...] = ()
    footprint: Footprint | None = None
    self_collision: bool = True
    arm_influence_m: float | None = None
    vertex_band_m: float | None = None

    def __post_init__(self) -> None:
        finite_float("influence_m", self.influence_m, positive=True)
        if self.vertex_band_m is not None:
            finite_float("vertex_band_m", self.vertex_band_m, nonnegative=True)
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
        kind: ``"footprint"``, ``"obstacle"``, ``"vertex"`` or ``"self"``.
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
    """Every pair within the influence distance at one state, as arrays over its m pairs (footprint pairs first,
    then obstacle pairs, each followed by its vertex pairs, then self pairs); vectors in W. Row k of each array is
    pair k (:class:`PairClearance`).

    Attributes:
        kinds: each pair's kind, ``"footprint"``, ``"obstacle"``, ``"vertex"`` or ``"self"``.
        names: each pair's (name_a, name_b).
        distances_m: d (m,) [m].
        points_a_m, points_b_m: the witness points p_a and p_b (m, 3) [m].
        normals: the unit normals n from A to B (m, 3).
        jacobians: J_d of every pair stacked (m, nv).
        drifts_m_s2: the drift of every pair (m,) [m/s^2].
        skipped: how many pairs were not computed because their bounding spheres were beyond the influence.
    """

    kinds: tuple[str, ...]
    names: tuple[tuple[str, str], ...]
    distances_m: FloatArray
    points_a_m: FloatArray
    points_b_m: FloatArray
    normals: FloatArray
    jacobians: FloatArray
    drifts_m_s2: FloatArray
    skipped: int

    @property
    def pairs(self) -> tuple[PairClearance, ...]:
        """The pairs one by one."""
        rows = zip(self.kinds, self.names, self.distances_m.tolist(), self.drifts_m_s2.tolist())
        return tuple(
            PairClearance(kind, a, b, d, self.points_a_m[k], self.points_b_m[k], self.normals[k], self.jacobians[k], c)
            for k, (kind, (a, b), d, c) in enumerate(rows)
        )

    @classmethod
    def from_pairs(cls, pairs: Sequence[PairClearance], skipped: int, nv: int) -> Clearances:
        """The clearances of ``pairs`` (Jacobians of ``nv`` entries)."""
        m = len(pairs)
        return cls(
            tuple(p.kind for p in pairs),
            tuple((p.name_a, p.name_b) for p in pairs),
            np.array([p.distance_m for p in pairs], dtype=float),
            np.array([p.point_a_m for p in pairs], dtype=float).reshape(m, 3),
            np.array([p.point_b_m for p in pairs], dtype=float).reshape(m, 3),
            np.array([p.normal for p in pairs], dtype=float).reshape(m, 3),
            np.array([p.jacobian for p in pairs], dtype=float).reshape(m, nv),
            np.array([p.drift_m_s2 for p in pairs], dtype=float),
            skipped,
        )


class _Witness(NamedTuple):
    """One measured pair before its Jacobian; vectors in W.

    ``material_a_m`` is the point of A's body whose motion is p_a's: p_a itself, or, for a grown shape (the
    footprint), its core's witness point p_a - radius n, round which p_a slides (module docstring).
    """

    kind: str
    name_a: str
    name_b: str
    joint_a: int  # the joint carrying A (0: fixed in W)
    joint_b: int  # the joint carrying B
    distance_m: float
    point_a_m: FloatArray  # (3,) [m]
    point_b_m: FloatArray  # (3,) [m]
    normal: FloatArray  # (3,), from A to B
    material_a_m: Sequence[float]  # (3,) [m]


def _along_normal(
    normal: Sequence[float], point_m: Sequence[float], motion: Sequence[float]
) -> tuple[tuple[float, float, float, float, float, float], float]:
    """((n, p x n), n . a_p): the row that maps the spatial velocity (v0, w) in W at W's origin of the body carrying
    the point ``point_m`` p (3,) in W [m] to n . (the rate of p) [m/s], and n . a_p [m/s^2] with a_p the point's
    classical acceleration a0 + alpha x p + w x (v0 + w x p), for the unit ``normal`` n (3,) and the body's
    ``motion`` (v0 [m/s], w [rad/s], a0 [m/s^2], alpha [rad/s^2]) (12,) in W at W's origin."""
    nx, ny, nz = normal
    px, py, pz = point_m
    vx, vy, vz, wx, wy, wz, ax, ay, az, bx, by, bz = motion
    mx, my, mz = py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx  # p x n
    ux, uy, uz = vx + wy * pz - wz * py, vy + wz * px - wx * pz, vz + wx * py - wy * px  # v0 + w x p
    centripetal = nx * (wy * uz - wz * uy) + ny * (wz * ux - wx * uz) + nz * (wx * uy - wy * ux)
    return (nx, ny, nz, mx, my, mz), nx * ax + ny * ay + nz * az + mx * bx + my * by + mz * bz + centripetal


def _finish(
    jac: FloatArray, jac_rate: FloatArray, v: FloatArray, supports: FloatArray, found: list[_Witness], skipped: int
) -> Clearances:
    """The pairs' Jacobians and drifts, with the pairs as :class:`Clearances`.

    ``jac`` (6, nv) holds every joint's motion subspace in W at W's origin and ``jac_rate`` its rate (Pinocchio's
    ``computeJointJacobiansTimeVariation``: ``data.J`` and ``data.dJ``). The Jacobian of joint j's body is their columns
    of the joints that support j (``supports[j]``, 0 or 1), so n^T J_p = (n^T J_lin + (p x n)^T J_ang) * supports[j],
    and j's spatial velocity (v0, w) and acceleration at zero joint acceleration (a0, alpha) in W at W's origin are
    (jac * supports[j]) v and (jac_rate * supports[j]) v (:func:`_along_normal`).
    """
    m, nv = len(found), len(v)
    if not m:
        empty = np.zeros((0, 3))
        return Clearances((), (), np.zeros(0), empty, empty, empty, np.zeros((0, nv)), np.zeros(0), skipped)
    masks = supports.take([w.joint_a for w in found] + [w.joint_b for w in found], 0)  # sides A, then sides B
    masked_v = masks * v
    motion = np.concatenate((np.dot(masked_v, jac.T), np.dot(masked_v, jac_rate.T)), axis=1).tolist()
    spatial: list[tuple[float, ...]] = [()] * (2 * m)
    drifts = []
    for k, w in enumerate(found):
        n = w.normal.tolist()
        spatial[k], acc_a = _along_normal(n, w.material_a_m, motion[k])
        spatial[m + k], acc_b = _along_normal(n, w.point_b_m.tolist(), motion[m + k])
        drifts.append(acc_b - acc_a)
    rows = np.dot(spatial, jac) * masks  # n^T J_p
    return Clearances(
        tuple(w.kind for w in found),
        tuple((w.name_a, w.name_b) for w in found),
        np.array([w.distance_m for w in found]),
        np.array([w.point_a_m for w in found]),
        np.array([w.point_b_m for w in found]),
        np.array([w.normal for w in found]),
        rows[m:] - rows[:m],
        np.array(drifts),
        skipped,
    )


def _coal_witness(d: float, result: Any) -> tuple[FloatArray, FloatArray, FloatArray, list[float]]:
    """The witness points on shapes 1 and 2 (3,) in W [m], the unit normal from 1 to 2 (3,) and the first witness
    point as floats [m], of coal's signed distance ``d`` [m], whose ``coal.DistanceResult`` is ``result``."""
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


def _support_masks(model: Any) -> FloatArray:
    """(njoints, nv): 1 in the velocity columns of the joints that support each joint (itself included)."""
    masks = np.zeros((model.njoints, model.nv))
    for j in range(1, model.njoints):
        for k in model.supports[j]:
            if k > 0:
                jk = model.joints[k]
                masks[j, jk.idx_v : jk.idx_v + jk.nv] = 1.0
    return masks


def _parts_geometry(parts: list[_Part]) -> tuple[Any, Any]:
    """A Pinocchio geometry model of the parts (objects 0 .. n-1) and of their bounding spheres (objects n .. 2n-1),
    and its data: ``updateGeometryPlacements`` places them all in W in one call."""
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
    """A read-only (len(vectors), 3) array over the memory of ``vectors`` (NumPy views (3,) into memory that Pinocchio
    updates in place, e.g. the translations of a ``GeometryData``'s placements), so that it follows them without a
    copy; None unless they lie at one constant stride (then stack them at each use)."""
    if not vectors or any(v.flags.owndata or v.shape != (3,) or v.strides != (8,) for v in vectors):
        return None
    addresses = [v.__array_interface__["data"][0] for v in vectors]
    stride = addresses[1] - addresses[0] if len(vectors) > 1 else 0
    if any(b - a != stride for a, b in zip(addresses, addresses[1:])):
        return None
    out: FloatArray = np.lib.stride_tricks.as_strided(vectors[0], (len(vectors), 3), (stride, 8), writeable=False)
    return out


class _Prisms(NamedTuple):
    """The K obstacles' vertical prisms, as rounded boxes in W.

    A point at l [m] in prism k's axes about its centre at mid-height is outside its box by
    (ox, oy, oz) = max(|l| - half_m[k], 0), and max(hypot(ox, oy) - radius_m[k], 0) from the prism in the floor
    plane: a box has its half lengths and radius 0, a cylinder half lengths 0 in the floor plane and its radius.
    """

    centre_m: FloatArray  # (K, 1, 3) in W [m]
    rotation: FloatArray  # (K, 3, 3): the prism's axes in W as columns, l = (p - centre) @ rotation
    half_m: FloatArray  # (K, 1, 3) [m]
    radius_m: FloatArray  # (K, 1) [m]


def _prisms(obstacles: Sequence[ObstacleLike]) -> _Prisms:
    """The obstacles' prisms (:class:`_Prisms`)."""
    centre, rotation, half, radius = [], [], [], []
    for o in obstacles:
        h = 0.5 * float(o.height_m)
        centre.append((*o.center_m, h))
        if hasattr(o, "radius_m"):
            rotation.append(np.eye(3))
            half.append((0.0, 0.0, h))
            radius.append(float(o.radius_m))
        else:
            rotation.append(pin.rpy.rpyToMatrix(0.0, 0.0, float(o.yaw_rad)))  # as _obstacle_coal places the box
            half.append((0.5 * float(o.size_m[0]), 0.5 * float(o.size_m[1]), h))
            radius.append(0.0)
    k = len(centre)
    return _Prisms(
        np.array(centre, dtype=float).reshape(k, 1, 3),
        np.array(rotation, dtype=float).reshape(k, 3, 3),
        np.array(half, dtype=float).reshape(k, 1, 3),
        np.array(radius, dtype=float).reshape(k, 1),
    )


def _prism_outside(
    local: FloatArray, half: FloatArray, radius: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """For points at ``local`` (..., 3) in a prism's axes about its centre (:class:`_Prisms`, ``half`` and ``radius``
    broadcast against them): how far outside its box they are, (ox, oy, oz) = max(|l| - half, 0), hypot(ox, oy), and
    how far outside it they are in the floor plane, max(hypot(ox, oy) - radius, 0) [m]; their distance to the prism
    is hypot(the last, oz)."""
    outside = np.maximum(np.abs(local) - half, 0.0)
    planar = np.hypot(outside[..., 0], outside[..., 1])
    return outside, planar, np.maximum(planar - radius, 0.0)


def _prism_distances(points: FloatArray, prisms: _Prisms) -> FloatArray:
    """(K, M): the distances [m] from ``points`` (M, 3) in W to each of the K prisms (0 inside one)."""
    outside, _, floor = _prism_outside((points - prisms.centre_m) @ prisms.rotation, prisms.half_m, prisms.radius_m)
    out: FloatArray = np.hypot(floor, outside[..., 2])
    return out


def prism_witnesses(points_m: FloatArray, prisms: _Prisms, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """For each of ``points_m`` (M, 3) in W [m]: its distance D to prism k of ``prisms`` [m] (0 inside, as
    :func:`_prism_distances`), the prism's point nearest to it (M, 3) [m] and the unit normal from the point to that
    nearest point (M, 3) (undefined, NaN, inside)."""
    centre, rotation = prisms.centre_m[k, 0], prisms.rotation[k]
    local = (points_m - centre) @ rotation
    outside, planar, floor = _prism_outside(local, prisms.half_m[k, 0], prisms.radius_m[k, 0])
    gap = np.copysign(outside, local)  # from the nearest point to the point, in the prism's axes
    gap[:, :2] *= np.divide(floor, planar, out=np.zeros_like(planar), where=planar > 0.0)[:, None]
    distance = np.hypot(floor, outside[:, 2])
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = -(gap @ rotation.T) / distance[:, None]
    return distance, (local - gap) @ rotation.T + centre, normal


class _FloorShape(NamedTuple):
    """An obstacle's floor shape in W (:func:`obstacle_floor_shape`: a convex polygon grown by a radius), with what
    a round footprint's closed forms need of it.

    Attributes:
        vertices_m: the polygon's vertices (N, 2) [m], counter-clockwise (one: a disk's centre).
        radius_m: the radius it is grown by [m].
        vertex_m: its first vertex (x, y) [m].
        axes: per edge, its outward unit normal (x, y) and the polygon's support along it [m] (none for one vertex).
        edges: per edge (a, b), a (x, y) [m], b - a (x, y) [m] and |b - a|^2 [m^2].
    """

    vertices_m: FloatArray
    radius_m: float
    vertex_m: tuple[float, float]
    axes: tuple[tuple[float, float, float], ...]
    edges: tuple[tuple[float, float, float, float, float], ...]


def _floor_shape(obstacle: ObstacleLike) -> _FloorShape:
    """The obstacle's floor shape (:class:`_FloorShape`)."""
    vertices, radius = obstacle_floor_shape(obstacle)
    axes = tuple((float(n[0]), float(n[1]), float(np.max(vertices @ n))) for n in _edge_normals(vertices))
    edges = []
    for a, b in zip(vertices.tolist(), np.roll(vertices, -1, axis=0).tolist()):
        ex, ey = b[0] - a[0], b[1] - a[1]
        edges.append((a[0], a[1], ex, ey, ex * ex + ey * ey))
    return _FloorShape(vertices, radius, (edges[0][0], edges[0][1]), axes, tuple(edges))


def _point_polygon(x: float, y: float, shape: _FloorShape) -> tuple[float, float, float, float, float]:
    """:func:`_core_distance` of the point (x, y) in W [m] and the core polygon of ``shape`` (two or more vertices):
    the signed distance [m], the witness point (x, y) on the polygon [m] and the unit normal (x, y) from the point to
    the polygon."""
    sep, nx, ny = -math.inf, 1.0, 0.0
    for ax, ay, support in shape.axes:
        s = x * ax + y * ay - support
        if s > sep:
            sep, nx, ny = s, ax, ay
    if sep <= 0.0:  # inside: the axis of least overlap
        return sep, x - sep * nx, y - sep * ny, -nx, -ny
    dist, wx, wy = math.inf, x, y
    for sx, sy, ex, ey, length2 in shape.edges:
        t = 0.0 if length2 == 0.0 else min(1.0, max(0.0, ((x - sx) * ex + (y - sy) * ey) / length2))
        cx, cy = sx + t * ex, sy + t * ey
        gap = math.hypot(cx - x, cy - y)
        if gap < dist:
            dist, wx, wy = gap, cx, cy
    if dist > 0.0:
        return dist, wx, wy, (wx - x) / dist, (wy - y) / dist
    return dist, wx, wy, 1.0, 0.0


class DistanceLayout(NamedTuple):
    """What :meth:`DistanceModel.evaluate` measures and how it prefilters, for a compiled evaluation.

    Attributes:
        parts: the collision parts (shape, placement in the joint frame, bounding sphere).
        obstacles: per obstacle, (coal shape, its placement in W, centre of its bounding sphere [m], its radius [m]).
        prisms: the obstacles' prisms of the arm's prefilter.
        floor_shapes: the obstacles' floor shapes of the footprint's closed forms.
        near_parts: the parts measured against the obstacles (indices into ``parts``).
        near_reach_m: their prefilter reach, influence plus bounding radius [m].
        self_pairs: the self pairs (part index, part index).
        self_reach2_m2: the squared prefilter reach of each self pair's bounding-sphere centres [m^2].
        supports: (njoints, nv), 1 in the velocity columns of the joints supporting each joint.
        influence_m: the footprint pairs' influence distance [m].
        arm_influence_m: the obstacle and self pairs' influence distance [m].
        obstacle_names: ``"obstacle <i>"`` of each obstacle.
        vertex_band_m: the band of the vertex pairs [m], None without them.
    """

    parts: tuple[_Part, ...]
    obstacles: tuple[tuple[Any, Any, FloatArray, float], ...]
    prisms: _Prisms
    floor_shapes: tuple[_FloorShape, ...]
    near_parts: IntArray
    near_reach_m: FloatArray
    self_pairs: tuple[tuple[int, int], ...]
    self_reach2_m2: FloatArray
    supports: FloatArray
    influence_m: float
    arm_influence_m: float
    obstacle_names: tuple[str, ...]
    vertex_band_m: float | None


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
        self._request = coal.DistanceRequest()
        self._request.gjk_tolerance = GJK_TOLERANCE
        self._obstacle_shapes = [_obstacle_coal(o) for o in self.obstacles]
        self.ignored_pairs: dict[tuple[str, str], str] = {}
        self.self_pairs: tuple[tuple[int, int], ...] = ()
        if self.options.self_collision:
            self.self_pairs = self._choose_self_pairs(self._candidate_self_pairs())
        self._part_radius = np.array([p.sphere_radius for p in self._parts])
        self._supports = _support_masks(robot.model)
        self._arm_influence = self.options.arm_influence_m or self.options.influence_m
        self._prepare_evaluation()

    def _prepare_evaluation(self) -> None:
        """What :meth:`evaluate` reuses at every call: constant arrays, coal objects, and NumPy views of the placements
        Pinocchio computes in place (they stay valid as long as ``self._data`` and ``self._geometry_data`` live)."""
        # self pair k's centres' gap is row k of incidence @ centres; it is computed when |gap| <= its reach [m]
        a, b = (np.array([pair[side] for pair in self.self_pairs], dtype=int) for side in (0, 1))
        self._self_incidence = np.zeros((len(a), len(self._parts)))
        self._self_incidence[np.arange(len(a)), a] = 1.0
        self._self_incidence[np.arange(len(a)), b] = -1.0
        reach = self._arm_influence + self._part_radius[a] + self._part_radius[b]
        self._self_reach2 = reach * reach
        self._near_obstacle_ids = np.array(self._near_obstacles, dtype=int)
        self._near_obstacle_reach = self._arm_influence + self._part_radius[self._near_obstacle_ids]
        self._prisms = _prisms(self.obstacles)
        self._floor_shapes = [_floor_shape(o) for o in self.obstacles]
        self._obstacle_names = [f"obstacle {k}" for k in range(len(self.obstacles))]
        vertices = self.footprint.vertices_m
        self._disk_centre_p = vertices[0] if len(vertices) == 1 else None  # (x, y) in P [m] of a round footprint
        platform = self._data.oMi[1]
        self._platform_rotation, self._platform_translation = platform.rotation, platform.translation
        self._geometry, self._geometry_data = _parts_geometry(self._parts)
        placements, n = self._geometry_data.oMg, len(self._parts)
        self._part_rotation_w = [placements[i].rotation for i in range(n)]
        self._part_translation_w = [placements[i].translation for i in range(n)]
        self._sphere_centres_w = [placements[n + i].translation for i in range(n)]
        self._sphere_centres_view = _stacked_view(self._sphere_centres_w)
        self._transforms = [coal.Transform3s() for _ in range(n)]
        self._result = coal.DistanceResult()

    @property
    def part_names(self) -> tuple[str, ...]:
        """The collision parts' names (the URDF geometry objects')."""
        return tuple(p.name for p in self._parts)

    def layout(self) -> DistanceLayout:
        """What :meth:`evaluate` measures, for a compiled evaluation (:mod:`mobman.backends.native.distances`)."""
        return DistanceLayout(
            tuple(self._parts), tuple(self._obstacle_shapes), self._prisms, tuple(self._floor_shapes),
            self._near_obstacle_ids.copy(), self._near_obstacle_reach.copy(), self.self_pairs, self._self_reach2.copy(),
            self._supports.copy(), self.options.influence_m, self._arm_influence, tuple(self._obstacle_names),
            self.options.vertex_band_m,
        )  # fmt: skip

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

    def _transform(self, i: int, placed: set[int]) -> Any:
        """The coal placement in W of part ``i``, set from the geometry data on its first use in an evaluation
        (``placed``: the parts set so far)."""
        transform = self._transforms[i]
        if i not in placed:
            placed.add(i)
            transform.setTransform(self._part_rotation_w[i], self._part_translation_w[i])
        return transform

    def evaluate(self, q: FloatArray, v: FloatArray) -> Clearances:
        """Every pair within the influence distance at the state (q, v) (Pinocchio's q (nq,) and v (nv,)).

        The drift of each pair is taken at v with zero joint acceleration; pass v = S nu.
        """
        model, data = self.robot.model, self._data
        pin.computeJointJacobiansTimeVariation(model, data, q, v)  # placements, J and its rate
        pin.updateGeometryPlacements(model, data, self._geometry, self._geometry_data)
        centres = self._sphere_centres_view  # (parts, 3): the bounding spheres' centres in W [m]
        if centres is None:
            centres = np.array(self._sphere_centres_w)
        placed: set[int] = set()
        found = self._footprint_pairs()
        obstacle_pairs, skipped = self._obstacle_pairs(centres, placed)
        self_pairs, skipped_self = self._self_collision_pairs(centres, placed)
        found += obstacle_pairs + self_pairs
        return _finish(data.J, data.dJ, v, self._supports, found, skipped + skipped_self)

    def _footprint_pairs(self) -> list[_Witness]:
        """The footprint against each obstacle, in closed form in the floor plane (witness points at z = 0)."""
        if not self.obstacles:
            return []
        rot, trans = self._platform_rotation, self._platform_translation
        if self._disk_centre_p is not None:
            (r00, r01, _), (r10, r11, _), _ = rot.tolist()
            (px, py), (tx, ty, _) = self._disk_centre_p, trans.tolist()
            return self._disk_footprint_pairs(px * r00 + py * r01 + tx, px * r10 + py * r11 + ty)
        radius, verts = self.footprint.radius_m, np.asarray(self.footprint.vertices_m) @ rot[:2, :2].T + trans[:2]
        out: list[_Witness] = []
        for k, shape in enumerate(self._floor_shapes):
            core, wa, wb, n = _core_distance(verts, shape.vertices_m)
            d = float(core - radius - shape.radius_m)
            if d <= self.options.influence_m:
                pa, pb = np.append(wa + radius * n, 0.0), np.append(wb - shape.radius_m * n, 0.0)
                witness = (d, pa, pb, np.append(n, 0.0), (*wa.tolist(), 0.0))
                out.append(_Witness("footprint", "footprint", self._obstacle_names[k], 1, 0, *witness))
        return out

    def _disk_footprint_pairs(self, x: float, y: float) -> list[_Witness]:
        """The round footprint, centred at (x, y) in W [m], against each obstacle: :func:`floor_distance` of one
        vertex, in closed form."""
        radius, out = self.footprint.radius_m, []
        for k, shape in enumerate(self._floor_shapes):
            if len(shape.vertices_m) == 1:
                wx, wy = shape.vertex_m  # the centre
                core = math.hypot(wx - x, wy - y)
                nx, ny = ((wx - x) / core, (wy - y) / core) if core > 0.0 else (1.0, 0.0)
            else:
                core, wx, wy, nx, ny = _point_polygon(x, y, shape)
            d = core - radius - shape.radius_m
            if d <= self.options.influence_m:
                pa = np.array([x + radius * nx, y + radius * ny, 0.0])
                pb = np.array([wx - shape.radius_m * nx, wy - shape.radius_m * ny, 0.0])
                normal = np.array([nx, ny, 0.0])
                out.append(
                    _Witness("footprint", "footprint", self._obstacle_names[k], 1, 0, d, pa, pb, normal, (x, y, 0.0))
                )
        return out

    def _obstacle_pairs(self, centres: FloatArray, placed: set[int]) -> tuple[list[_Witness], int]:
        """Each arm or torso part against each obstacle, prefiltered by the parts' bounding spheres (``centres``: their
        centres in W [m])."""
        arm, influence, band = self._near_obstacle_ids, self._arm_influence, self.options.vertex_band_m
        if not self.obstacles or not len(arm):
            return [], 0
        distances = _prism_distances(centres.take(arm, 0), self._prisms)  # (obstacles, parts)
        obstacle_ids, arm_ids = (distances <= self._near_obstacle_reach).nonzero()
        out: list[_Witness] = []
        request, result = self._request, self._result
        for k, m in zip(obstacle_ids.tolist(), arm_ids.tolist()):
            i = self._near_obstacles[m]
            part, (shape, pose) = self._parts[i], self._obstacle_shapes[k][:2]
            result.clear()
            d = coal.distance(part.shape, self._transform(i, placed), shape, pose, request, result)
            if d <= influence:
                name = self._obstacle_names[k]
                witness = _Witness("obstacle", part.name, name, part.joint, 0, d, *_coal_witness(d, result))
                out.append(witness)
                if band is not None and is_polytope(part.shape):
                    out += self._vertex_pairs(part, k, witness, band)
        return out, distances.size - len(obstacle_ids)

    def _vertex_pairs(self, part: _Part, k: int, pair: _Witness, band: float) -> list[_Witness]:
        """The vertices of the polytope ``part`` outside obstacle ``k`` and within ``band`` [m] of ``pair``'s distance,
        but the pair's own witness point, as ``"vertex"`` pairs (point to prism, closed form)."""
        placement = self._data.oMi[part.joint]
        points = part.points @ placement.rotation.T + placement.translation
        distance, nearest, normal = prism_witnesses(points, self._prisms, k)
        near = (distance > 0.0) & (distance <= pair.distance_m + band)
        near &= np.einsum("ij,ij->i", points - pair.point_a_m, points - pair.point_a_m) > VERTEX_SEPARATION_M**2
        name = self._obstacle_names[k]
        return [  # the vertex is the material point of side A
            _Witness("vertex", vertex_pair_name(part.name, i), name, part.joint, 0, float(distance[i]), points[i],
                     nearest[i], normal[i], points[i])
            for i in near.nonzero()[0].tolist()
        ]  # fmt: skip

    def _self_collision_pairs(self, centres: FloatArray, placed: set[int]) -> tuple[list[_Witness], int]:
        """The self pairs, prefiltered by the parts' bounding spheres (``centres``: their centres in W [m])."""
        if not self.self_pairs:
            return [], 0
        influence = self._arm_influence
        gap = np.dot(self._self_incidence, centres)
        near = (np.einsum("ij,ij->i", gap, gap) <= self._self_reach2).nonzero()[0]
        out: list[_Witness] = []
        request, result = self._request, self._result
        for k in near.tolist():
            i, j = self.self_pairs[k]
            pa, pb = self._parts[i], self._parts[j]
            result.clear()
            d = coal.distance(
                pa.shape, self._transform(i, placed), pb.shape, self._transform(j, placed), request, result
            )
            if d <= influence:
                out.append(_Witness("self", pa.name, pb.name, pa.joint, pb.joint, d, *_coal_witness(d, result)))
        return out, len(self.self_pairs) - len(near)
