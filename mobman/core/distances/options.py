"""Which pairs the distance model measures (:class:`DistanceOptions`).

The influence distances, the self pairs left out, the footprint and the vertex band.
"""

from __future__ import annotations

from dataclasses import dataclass

from mobman._validation import finite_array, finite_float
from mobman.core.distances.shapes import Footprint
from mobman.errors import InputError


@dataclass(frozen=True)
class DistanceOptions:
    """Which pairs :class:`~mobman.core.distances.model.DistanceModel` measures.

    Attributes:
        influence_m: pairs farther apart than this are left out of :class:`Clearances` [m] (> 0); a pair whose
            bounding spheres are farther apart is not computed at all.
        contact_margin_m: self pairs closer than this at the reference posture are ignored [m] (>= 0): a real
            URDF's neighbouring shapes often touch or overlap where the links join.
        reference_arm: the arm joint values of the reference posture [rad or m] (default: all 0, the
            neutral posture), platform at the origin and wheels at 0.
        ignore: more self pairs to ignore, as (name, name); a name is a part's (the geometry object's, e.g.
            ``arm_1_link_0``) or a link's (every part of that link).
        footprint: the platform's footprint; default :func:`~mobman.core.distances.parts.robot_footprint`.
        self_collision: False: no self pairs are measured.
        arm_influence_m: the influence distance of the obstacle and self pairs [m] (> 0; default ``influence_m``):
            the footprint's pairs are closed forms, cheap at any range, the others are coal's GJK.
        vertex_band_m: None (the default): one pair per (part, obstacle). A distance [m] (>= 0): each polytope part
            (a convex hull or a box) within the influence of an obstacle also gives one ``"vertex"`` pair per vertex
            of it within this band of the pair's distance (:mod:`mobman.core.distances`, "Vertex pairs").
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
