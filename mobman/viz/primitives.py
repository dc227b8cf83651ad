"""Coal's primitive shapes (box, sphere, cylinder, cone, capsule, ellipsoid) and triangle meshes as MeshCat objects.

MeshCat (three.js) cylinders and cones have their axis along y, URDF and coal ones along z: their objects come with
the intrinsic transform that turns one into the other. A capsule, which three.js lacks, is triangulated here.
"""

from __future__ import annotations

import math
from typing import Any

import coal
import meshcat.geometry as mg
import numpy as np

from mobman._types import FloatArray, IntArray

#: The intrinsic transform of MeshCat's cylinders and cones: their y axis onto z.
Y_AXIS_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def capsule_mesh(radius: float, half_length: float, around: int = 32, cap: int = 8) -> tuple[FloatArray, IntArray]:
    """Vertices (V, 3) [m] and faces (F, 3) of a capsule along z: cylinder of half-length ``half_length`` plus caps."""
    profile = [(0.0, half_length + radius)]
    for i in range(1, cap + 1):
        a = 0.5 * math.pi * i / cap
        profile.append((radius * math.sin(a), half_length + radius * math.cos(a)))
    for i in range(cap):
        a = 0.5 * math.pi + 0.5 * math.pi * i / cap
        profile.append((radius * math.sin(a), -half_length + radius * math.cos(a)))
    profile.append((0.0, -half_length - radius))
    theta = 2.0 * math.pi * np.arange(around) / around
    rings = profile[1:-1]
    vertices = [np.array([0.0, 0.0, profile[0][1]])]
    for rho, z in rings:
        vertices.extend(np.column_stack([rho * np.cos(theta), rho * np.sin(theta), np.full(around, z)]))
    vertices.append(np.array([0.0, 0.0, profile[-1][1]]))
    top, bottom = 0, 1 + len(rings) * around

    def ring(k: int, j: int) -> int:
        return 1 + k * around + (j % around)

    faces = []
    for j in range(around):
        faces.append((top, ring(0, j), ring(0, j + 1)))
        faces.append((bottom, ring(len(rings) - 1, j + 1), ring(len(rings) - 1, j)))
        for k in range(len(rings) - 1):
            a, b, c, d = ring(k, j), ring(k, j + 1), ring(k + 1, j), ring(k + 1, j + 1)
            faces.extend([(a, c, d), (a, d, b)])
    return np.array(vertices, dtype=float), np.array(faces, dtype=np.int64)


def bvh_mesh(shape: Any) -> tuple[FloatArray, IntArray]:
    """Vertices (V, 3) [m] and faces (F, 3) of a coal triangle mesh (a ``BVHModel``)."""
    vertices = np.asarray(shape.vertices(), dtype=float).reshape(-1, 3)
    faces = np.empty((shape.num_tris, 3), dtype=np.int64)
    for i in range(shape.num_tris):
        t = shape.tri_indices(i)
        faces[i] = (t[0], t[1], t[2])
    return vertices, faces


def primitive_object(shape: Any, material: Any) -> tuple[Any, FloatArray] | None:
    """(MeshCat object, intrinsic transform) of a coal primitive, or None for any other shape."""
    eye = np.eye(4)
    if isinstance(shape, coal.Box):
        return mg.Mesh(mg.Box([float(2.0 * h) for h in shape.halfSide]), material), eye
    if isinstance(shape, coal.Sphere):
        return mg.Mesh(mg.Sphere(float(shape.radius)), material), eye
    if isinstance(shape, coal.Cylinder):
        return mg.Mesh(mg.Cylinder(float(2.0 * shape.halfLength), float(shape.radius)), material), Y_AXIS_TO_Z
    if isinstance(shape, coal.Cone):
        cone = mg.Cylinder(float(2.0 * shape.halfLength), radiusTop=0.0, radiusBottom=float(shape.radius))
        return mg.Mesh(cone, material), Y_AXIS_TO_Z
    if isinstance(shape, coal.Capsule):
        vertices, faces = capsule_mesh(float(shape.radius), float(shape.halfLength))
        return mg.Mesh(mg.TriangularMeshGeometry(vertices, faces), material), eye
    if isinstance(shape, coal.Ellipsoid):
        return mg.Mesh(mg.Sphere(1.0), material), np.diag([*np.asarray(shape.radii, dtype=float), 1.0])
    return None
