"""The distances of :class:`mobman.core.distances.DistanceModel` in one compiled call (``distances.cpp``).

:class:`NativeDistanceModel` is a :class:`~mobman.core.distances.DistanceModel` whose :meth:`evaluate` runs
in the extension module ``_distances`` (built by :mod:`mobman.backends.native.library` against coal's C++
library, the one coal's Python bindings use): the same parts, obstacles, prefilters and pair order, the same
closed forms for the footprint, the same GJK for the other pairs, the same Jacobians and drifts. Pinocchio's
Python bindings still compute the kinematics (``computeJointJacobiansTimeVariation``, about 2 us); the module
reads the joint placements, J and its rate through NumPy views of the memory of the model's ``Data``.

Mesh parts are convex hulls: the module rebuilds each hull from the vertices of the Python one with the same
qhull options, so their GJK runs agree to its tolerance, not to the last bit (tests/test_native_distances.py
measures the gap).

:func:`distance_model` picks the implementation a run uses (``"auto"``: compiled when built, else Python).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.backends.native import library
from mobman.backends.native.model import BACKENDS, Backend
from mobman.control.clearance import ClearanceOptions, ClearanceRows, pair_constants
from mobman.core.distances.model import DistanceLayout, DistanceModel
from mobman.core.distances.options import DistanceOptions
from mobman.core.distances.parts import GJK_TOLERANCE, is_polytope
from mobman.core.distances.results import Clearances
from mobman.core.distances.shapes import ObstacleLike
from mobman.core.distances.vertices import VERTEX_SEPARATION_M, vertex_pair_name
from mobman.core.model import MobileManipulator
from mobman.errors import BuildError, InputError, ModelError

#: the pair kinds of the module's codes (FOOTPRINT, OBSTACLE, SELF, VERTEX)
_KINDS = ("footprint", "obstacle", "self", "vertex")
_SELF, _VERTEX = 2, 3
#: at most this many sets of pairs keep their names between calls
_LABEL_CACHE = 4096


def _shape_code(kernels: Any, shape: Any, hull_input: FloatArray | None) -> tuple[int, FloatArray, FloatArray]:
    """A part's coal shape in the module's terms: (shape kind, sizes (3,), hull points (K, 3)).

    The hull points are those a convex shape is the hull of, ``hull_input`` (none for the other kinds); a
    :class:`ModelError` for a shape the compiled distances do not support.
    """
    box, sphere, cylinder, convex = kernels.SHAPE_KINDS
    none = np.zeros((0, 3))
    if isinstance(shape, coal.Box):
        return box, 2.0 * np.asarray(shape.halfSide, dtype=float), none
    if isinstance(shape, coal.Sphere):
        return sphere, np.array([float(shape.radius), 0.0, 0.0]), none
    if isinstance(shape, coal.Cylinder):
        return cylinder, np.array([float(shape.radius), 2.0 * float(shape.halfLength), 0.0]), none
    if isinstance(shape, coal.ConvexBase) and hull_input is not None:
        return convex, np.zeros(3), np.asarray(hull_input, dtype=float)
    raise ModelError(f"collision shape {type(shape).__name__} is not supported by the compiled distances")


def _joint_placements(data: Any, njoints: int) -> FloatArray:
    """A read-only (njoints, 12) view of ``data.oMi`` (each row: R column by column, then t).

    It follows Pinocchio's in-place updates; a :class:`ModelError` if its placements do not lie at one 96-byte stride.
    """
    first = data.oMi[0].rotation
    base = first.__array_interface__["data"][0]
    for j in range(njoints):
        rotation, translation = data.oMi[j].rotation, data.oMi[j].translation
        r_at, t_at = rotation.__array_interface__["data"][0], translation.__array_interface__["data"][0]
        if rotation.strides != (8, 24) or r_at != base + 96 * j or t_at != r_at + 72:
            raise ModelError("Pinocchio's joint placements are not laid out as the compiled distances read them")
    view: FloatArray = np.lib.stride_tricks.as_strided(first, (njoints, 12), (96, 8), writeable=False)
    return view


class NativeDistanceModel(DistanceModel):
    """:class:`~mobman.core.distances.DistanceModel` with :meth:`evaluate` compiled (module docstring).

    Raises:
        BuildError: the module is not built (``mobman native build``) and ``build_if_missing`` is False, or it
            cannot be built.
        ModelError: a part's shape or the Data's layout is one the module does not read.
    """

    def __init__(
        self,
        robot: MobileManipulator,
        obstacles: Sequence[ObstacleLike] = (),
        options: DistanceOptions | None = None,
        *,
        build_if_missing: bool = False,
    ):
        kernels = library.load(build_if_missing=build_if_missing, extension=library.DISTANCES)
        super().__init__(robot, obstacles, options)
        layout = self.layout()
        model = robot.model
        band = -1.0 if layout.vertex_band_m is None else layout.vertex_band_m
        self._kernel = kernels.Distances(
            int(model.nv), layout.supports, layout.influence_m, layout.arm_influence_m, GJK_TOLERANCE,
            np.asarray(self.footprint.vertices_m, dtype=float), self.footprint.radius_m, band, VERTEX_SEPARATION_M,
        )  # fmt: skip
        for part in layout.parts:
            kind, size, points = _shape_code(kernels, part.shape, part.hull_input)
            vertices = part.points if is_polytope(part.shape) else np.zeros((0, 3))
            self._kernel.add_part(
                part.joint, part.placement.homogeneous, kind, size, points, part.sphere_center, part.sphere_radius,
                vertices,
            )  # fmt: skip
        for k, ((shape, placement, _, _), floor) in enumerate(zip(layout.obstacles, layout.floor_shapes)):
            self._kernel.add_obstacle(*_obstacle_arguments(shape, placement, layout, floor, k))
        grid = self._grid
        if grid is not None:
            self._kernel.set_grid(
                grid.cell_m, grid.keys, grid.starts, grid.members, grid.always, self._footprint_reach, self._arm_reach
            )
        pairs = np.array(layout.self_pairs, dtype=np.int32).reshape(-1, 2)
        self._kernel.set_pairs(layout.near_parts.astype(np.int32), layout.near_reach_m, pairs, layout.self_reach2_m2)
        self._names = (("footprint", *self.part_names), layout.obstacle_names, self.part_names)
        try:  # the module reads the kinematics Pinocchio leaves in the Data, by reference
            self._kernel.bind(_joint_placements(self._data, int(model.njoints)), self._data.J, self._data.dJ)
        except ValueError as exc:
            raise ModelError(f"the compiled distances cannot read Pinocchio's kinematics: {exc}") from None
        self._labels: dict[tuple[bytes, ...], tuple[tuple[str, ...], tuple[tuple[str, str], ...]]] = {}  # by pairs
        self._row_options: ClearanceOptions | None = None  # the options of the last barrier_rows, and their table
        self._row_table: FloatArray = np.zeros((4, 3))

    def evaluate(self, q: FloatArray, v: FloatArray) -> Clearances:
        """:meth:`DistanceModel.evaluate`, compiled."""
        model, data = self.robot.model, self._data
        pin.computeJointJacobiansTimeVariation(model, data, q, v)  # placements, J and its rate
        kinds, a, b, vertex, d, pa, pb, n, jac, drift, skipped = self._kernel.evaluate(v)
        labels = self._labels_of((kinds.tobytes(), a.tobytes(), b.tobytes(), vertex.tobytes()), (kinds, a, b, vertex))
        return Clearances(*labels, d, pa, pb, n, jac, drift, skipped)

    def barrier_rows(
        self, q: FloatArray, nu: FloatArray, s_matrix: FloatArray, options: ClearanceOptions
    ) -> ClearanceRows:
        """:func:`mobman.control.clearance.barrier_rows` of :meth:`evaluate` at (q, v = S nu), in the same call.

        The module forms the rows (C1) from the pairs it found.
        """
        v = s_matrix.dot(nu)
        pin.computeJointJacobiansTimeVariation(self.robot.model, self._data, q, v)
        if options is not self._row_options:  # the law passes the same options every period: no lookup then
            self._row_options, self._row_table = options, _row_constants(options)
        codes, matrix, lower, headroom, _ = self._kernel.rows(v, nu, s_matrix, self._row_table)
        _, names = self._labels_of((codes.tobytes(),), codes)
        return ClearanceRows(matrix, lower, headroom, names)

    def _labels_of(self, key: tuple[bytes, ...], codes: Any) -> tuple[tuple[str, ...], tuple[tuple[str, str], ...]]:
        """:meth:`_pair_labels` of ``codes``, kept under ``key``.

        ``codes``: the module's kinds, indices a and b and vertices, as four arrays or as the columns of one. They are
        kept because the sets of pairs within influence recur from period to period.
        """
        labels = self._labels.get(key)
        if labels is None:
            if len(self._labels) >= _LABEL_CACHE:
                self._labels.clear()
            kinds, a, b, vertex = codes if isinstance(codes, tuple) else codes.T
            labels = self._labels[key] = self._pair_labels(kinds, a, b, vertex)
        return labels

    def _pair_labels(
        self, kinds: Any, a: Any, b: Any, vertex: Any
    ) -> tuple[tuple[str, ...], tuple[tuple[str, str], ...]]:
        """The kinds and names of the pairs the module returned, as :meth:`DistanceModel.evaluate` names them.

        The module returns its kind codes, part or obstacle indices and vertex indices.
        """
        first, obstacle_names, part_names = self._names
        names = []
        for kind, i, k, corner in zip(kinds.tolist(), a.tolist(), b.tolist(), vertex.tolist()):
            name_a = first[i + 1] if kind != _VERTEX else vertex_pair_name(part_names[i], corner)
            names.append((name_a, part_names[k] if kind == _SELF else obstacle_names[k]))
        return tuple(_KINDS[k] for k in kinds.tolist()), tuple(names)


@functools.lru_cache(maxsize=64)
def _row_constants(options: ClearanceOptions) -> FloatArray:
    """(d_m, 2 k, k^2) of (C1) for each of the module's pair kinds, (4, 3) (read-only)."""
    table = np.ascontiguousarray(np.column_stack(pair_constants(_KINDS, options)))
    table.flags.writeable = False
    return table


def _obstacle_arguments(shape: Any, placement: Any, layout: DistanceLayout, floor: Any, k: int) -> tuple[Any, ...]:
    """The arguments of the module's ``add_obstacle`` for obstacle ``k`` of ``layout``."""
    if isinstance(shape, coal.Cylinder):
        kind, size = 0, np.array([float(shape.radius), 2.0 * float(shape.halfLength), 0.0])
    else:
        kind, size = 1, 2.0 * np.asarray(shape.halfSide, dtype=float)
    hom = np.eye(4)
    hom[:3, :3], hom[:3, 3] = placement.getRotation(), placement.getTranslation()
    prisms = layout.prisms
    prism = np.concatenate((prisms.centre_m[k, 0], prisms.rotation[k].ravel(), prisms.half_m[k, 0], prisms.radius_m[k]))
    return kind, size, hom, prism, np.asarray(floor.vertices_m, dtype=float), float(floor.radius_m)


def distance_model(
    robot: MobileManipulator,
    obstacles: Sequence[ObstacleLike] = (),
    options: DistanceOptions | None = None,
    backend: Backend = "auto",
) -> DistanceModel:
    """The distance model for ``backend``.

    :class:`NativeDistanceModel` for ``"native"`` (built if needed) and for ``"auto"`` when the module is built;
    :class:`~mobman.core.distances.DistanceModel` otherwise.
    """
    if backend not in BACKENDS:
        raise InputError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend != "python":
        try:
            return NativeDistanceModel(robot, obstacles, options, build_if_missing=backend == "native")
        except (BuildError, ModelError):
            if backend == "native":
                raise
    return DistanceModel(robot, obstacles, options)
