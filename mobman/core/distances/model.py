"""The distance model of one robot (:class:`DistanceModel`) and what it measures, laid out for a compiled evaluation.

The model: its parts and obstacles, the self pairs it measures and those it ignores, the prefilters by bounding spheres,
and :meth:`DistanceModel.evaluate`, which measures every pair within the influence distance at a state. The layout for a
compiled evaluation: :class:`DistanceLayout`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin

from mobman._types import FloatArray, IntArray
from mobman.core.distances import broad_phase
from mobman.core.distances.floor import _core_distance, _floor_shape, _FloorShape, _point_polygon
from mobman.core.distances.jacobians import _finish, _support_masks, _Witness
from mobman.core.distances.options import DistanceOptions
from mobman.core.distances.parts import (
    GJK_TOLERANCE,
    _coal_distance,
    _coal_witness,
    _obstacle_coal,
    _Part,
    _parts_geometry,
    _stacked_view,
    is_polytope,
    robot_footprint,
    robot_parts,
    torso_joint_ids,
)
from mobman.core.distances.results import Clearances
from mobman.core.distances.shapes import ObstacleLike
from mobman.core.distances.vertices import (
    VERTEX_SEPARATION_M,
    _prism_distances,
    _Prisms,
    _prisms,
    prism_witnesses,
    vertex_pair_name,
)
from mobman.core.model import MobileManipulator
from mobman.errors import InputError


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
    """The distances of one robot to a set of obstacles and to itself (:mod:`mobman.core.distances`).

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
        """Prepare what :meth:`evaluate` reuses at every call.

        Constant arrays, coal objects, and NumPy views of the placements Pinocchio computes in place (they stay valid as
        long as ``self._data`` and ``self._geometry_data`` live).
        """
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
        self._grid = broad_phase.floor_grid(broad_phase.floor_boxes(self.obstacles))
        foot = np.asarray(self.footprint.vertices_m, dtype=float)
        self._footprint_reach = float(np.hypot(foot[:, 0], foot[:, 1]).max()) + self.footprint.radius_m
        self._footprint_reach += self.options.influence_m
        self._arm_reach = float(self._near_obstacle_reach.max()) if len(self._near_obstacle_reach) else 0.0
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
        """The coal placement in W of part ``i``, set from the geometry data on its first use in an evaluation.

        ``placed``: the parts set so far.
        """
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
        near = self._near(centres)
        found = self._footprint_pairs(near)
        obstacle_pairs, skipped = self._obstacle_pairs(centres, placed, near)
        self_pairs, skipped_self = self._self_collision_pairs(centres, placed)
        found += obstacle_pairs + self_pairs
        return _finish(data.J, data.dJ, v, self._supports, found, skipped + skipped_self)

    def _near(self, centres: FloatArray) -> Sequence[int]:
        """The obstacles the footprint or an arm or torso part may be near (the broad phase; all in a small world).

        The rectangle holds the footprint grown by the influence, about the platform's origin, and the near parts'
        bounding spheres' centres grown by their reach.
        """
        if self._grid is None:
            return range(len(self.obstacles))
        x, y = self._platform_translation[:2].tolist()
        r = self._footprint_reach
        lo_x, lo_y, hi_x, hi_y = x - r, y - r, x + r, y + r
        if len(self._near_obstacle_ids):
            xy = centres[self._near_obstacle_ids, :2]
            (cx0, cy0), (cx1, cy1) = xy.min(axis=0).tolist(), xy.max(axis=0).tolist()
            a = self._arm_reach
            lo_x, lo_y, hi_x, hi_y = min(lo_x, cx0 - a), min(lo_y, cy0 - a), max(hi_x, cx1 + a), max(hi_y, cy1 + a)
        return broad_phase.near(self._grid, lo_x, lo_y, hi_x, hi_y).tolist()

    def _footprint_pairs(self, near: Sequence[int]) -> list[_Witness]:
        """The footprint against the obstacles ``near``, in closed form in the floor plane (witness points at z = 0)."""
        if not self.obstacles:
            return []
        rot, trans = self._platform_rotation, self._platform_translation
        if self._disk_centre_p is not None:
            (r00, r01, _), (r10, r11, _), _ = rot.tolist()
            (px, py), (tx, ty, _) = self._disk_centre_p, trans.tolist()
            return self._disk_footprint_pairs(px * r00 + py * r01 + tx, px * r10 + py * r11 + ty, near)
        radius, verts = self.footprint.radius_m, np.asarray(self.footprint.vertices_m) @ rot[:2, :2].T + trans[:2]
        out: list[_Witness] = []
        for k in near:
            shape = self._floor_shapes[k]
            core, wa, wb, n = _core_distance(verts, shape.vertices_m)
            d = float(core - radius - shape.radius_m)
            if d <= self.options.influence_m:
                pa, pb = np.append(wa + radius * n, 0.0), np.append(wb - shape.radius_m * n, 0.0)
                witness = (d, pa, pb, np.append(n, 0.0), (*wa.tolist(), 0.0))
                out.append(_Witness("footprint", "footprint", self._obstacle_names[k], 1, 0, *witness))
        return out

    def _disk_footprint_pairs(self, x: float, y: float, near: Sequence[int]) -> list[_Witness]:
        """The round footprint, centred at (x, y) in W [m], against the obstacles ``near``.

        :func:`floor_distance` of one vertex, in closed form.
        """
        radius, out = self.footprint.radius_m, []
        for k in near:
            shape = self._floor_shapes[k]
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

    def _obstacle_pairs(self, centres: FloatArray, placed: set[int], near: Sequence[int]) -> tuple[list[_Witness], int]:
        """Each arm or torso part against each obstacle ``near``, prefiltered by the parts' bounding spheres.

        ``centres``: the spheres' centres in W [m].
        """
        arm, influence, band = self._near_obstacle_ids, self._arm_influence, self.options.vertex_band_m
        if not self.obstacles or not len(arm):
            return [], 0
        prisms = self._prisms
        if len(near) < len(self.obstacles):
            prisms = _Prisms(*(field[near] for field in prisms))
        distances = _prism_distances(centres.take(arm, 0), prisms)  # (obstacles near, parts)
        rows, arm_ids = (distances <= self._near_obstacle_reach).nonzero()
        obstacle_ids = np.asarray(near)[rows] if len(near) < len(self.obstacles) else rows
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
        return out, len(self.obstacles) * len(arm) - len(obstacle_ids)

    def _vertex_pairs(self, part: _Part, k: int, pair: _Witness, band: float) -> list[_Witness]:
        """The vertices of polytope ``part`` near obstacle ``k``, as ``"vertex"`` pairs (point to prism, closed form).

        The vertices outside obstacle ``k`` and within ``band`` [m] of ``pair``'s distance, but the pair's own witness
        point.
        """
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
