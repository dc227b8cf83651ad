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

Modules: :mod:`.shapes` (the obstacles as read here, the footprint), :mod:`.floor` (closed forms in the floor
plane), :mod:`.parts` (the collision parts and obstacles as coal shapes, coal's distances), :mod:`.vertices` (the
obstacles' prisms and the vertex pairs), :mod:`.jacobians` (J_d and the drift), :mod:`.options`
(:class:`DistanceOptions`), :mod:`.results` (:class:`PairClearance`, :class:`Clearances`) and :mod:`.model`
(:class:`DistanceModel`, :class:`DistanceLayout`).
"""

from mobman.core.distances.floor import floor_distance, footprint_clearance, obstacle_floor_shape
from mobman.core.distances.model import DistanceLayout, DistanceModel
from mobman.core.distances.options import DistanceOptions
from mobman.core.distances.parts import (
    GJK_TOLERANCE,
    convex_hull,
    is_polytope,
    robot_footprint,
    robot_parts,
    torso_joint_ids,
)
from mobman.core.distances.results import Clearances, PairClearance
from mobman.core.distances.shapes import BoxLike, CylinderLike, Footprint, ObstacleLike, footprint_from_parts
from mobman.core.distances.vertices import VERTEX_SEPARATION_M, prism_witnesses, vertex_pair_name

__all__ = [
    "GJK_TOLERANCE",
    "VERTEX_SEPARATION_M",
    "BoxLike",
    "Clearances",
    "CylinderLike",
    "DistanceLayout",
    "DistanceModel",
    "DistanceOptions",
    "Footprint",
    "ObstacleLike",
    "PairClearance",
    "convex_hull",
    "floor_distance",
    "footprint_clearance",
    "footprint_from_parts",
    "is_polytope",
    "obstacle_floor_shape",
    "prism_witnesses",
    "robot_footprint",
    "robot_parts",
    "torso_joint_ids",
    "vertex_pair_name",
]
