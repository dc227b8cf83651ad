"""Pinocchio visual geometry as MeshCat objects: primitives, mesh files (STL, OBJ, Collada) and
Pinocchio's own triangle meshes, in their URDF colours.

Missing mesh files are an error (:class:`mobman.errors.ModelError` naming the file), never silently
replaced.
"""

from __future__ import annotations

import base64
import math
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import coal
import meshcat.geometry as mg
import numpy as np
import umsgpack

from mobman._types import FloatArray, IntArray
from mobman.errors import ModelError

# MeshCat (three.js) cylinders and cones have their axis along y; URDF/coal ones along z.
_Y_AXIS_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
_MESH_FORMATS = {".stl": "stl", ".dae": "dae", ".obj": "obj"}
_IMAGE_MIME = {
    ".png": "image/png",
    ".jpg": "image/jpeg",
    ".jpeg": "image/jpeg",
    ".bmp": "image/bmp",
    ".gif": "image/gif",
    ".tga": "image/x-tga",
}
# Warnings name the frame of mobman.viz.animation.animation_html, this many calls up from meshcat_object
# (meshcat_object <- scene._add_robot <- scene.build_scene <- animation_html).
_API_STACKLEVEL = 4


class _MeshFileGeometry(mg.Geometry):
    """A mesh file sent verbatim; the viewer parses it with three.js's STL, OBJ or Collada loader."""

    def __init__(self, mesh_format: str, data: Any) -> None:
        super().__init__()
        self.mesh_format = mesh_format
        self.data = data

    def lower(self, object_data: Any) -> dict[str, Any]:
        return {"uuid": self.uuid, "type": "_meshfile_geometry", "format": self.mesh_format, "data": self.data}


class _ColladaObject(mg.Object):
    """A Collada file shown with its own materials (and embedded textures)."""

    def __init__(self, text: str, resources: dict[str, str]) -> None:
        mg.SceneElement.__init__(self)
        self.text = text
        self.resources = resources

    def lower(self) -> dict[str, Any]:
        return {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "materials": [],
            "object": {
                "uuid": self.uuid,
                "type": "_meshfile_object",
                "format": "dae",
                "data": self.text,
                "resources": self.resources,
                "matrix": np.eye(4).flatten().tolist(),
            },
        }


def rgb_int(r: float, g: float, b: float) -> int:
    """0xRRGGBB of (r, g, b), each in [0, 1] (clipped)."""

    def channel(c: float) -> int:
        return int(round(min(max(float(c), 0.0), 1.0) * 255.0))

    return (channel(r) << 16) | (channel(g) << 8) | channel(b)


def _material(geometry_object: Any) -> Any:
    rgba = np.asarray(geometry_object.meshColor, dtype=float)
    opacity = float(min(max(rgba[3], 0.0), 1.0))
    return mg.MeshPhongMaterial(color=rgb_int(*rgba[:3]), opacity=opacity, transparent=opacity < 1.0)


def _read_mesh(path: str, binary: bool, what: str) -> Any:
    try:
        if binary:
            return Path(path).read_bytes()
        return Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise ModelError(
            f"mesh file {path} of visual geometry '{what}' cannot be read: {exc.strerror or exc}"
        ) from None


def _collada_resources(path: str, text: str, what: str) -> dict[str, str]:
    """Texture images referenced by a Collada file, as data URIs keyed by the file's own reference."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"Collada mesh {path} of visual geometry '{what}' is not well-formed XML: {exc}") from None
    resources: dict[str, str] = {}
    for element in root.iter():
        if not element.tag.endswith("library_images"):
            continue
        for init in element.iter():
            if not init.tag.endswith("init_from") or not (init.text or "").strip():
                continue
            ref = (init.text or "").strip()
            image = Path(ref.removeprefix("file://"))
            if not image.is_absolute():
                image = Path(path).parent / image
            try:
                data = image.read_bytes()
            except OSError:
                warnings.warn(
                    f"texture {ref} of Collada mesh {path} (visual geometry '{what}') cannot be read; "
                    "the mesh is drawn without it",
                    stacklevel=_API_STACKLEVEL + 2,  # <- _mesh_file_object <- meshcat_object
                )
                continue
            mime = _IMAGE_MIME.get(image.suffix.lower(), "application/octet-stream")
            resources[ref] = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
    return resources


def _capsule_mesh(radius: float, half_length: float, around: int = 32, cap: int = 8) -> tuple[FloatArray, IntArray]:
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


def _bvh_mesh(shape: Any) -> tuple[FloatArray, IntArray]:
    vertices = np.asarray(shape.vertices(), dtype=float).reshape(-1, 3)
    faces = np.empty((shape.num_tris, 3), dtype=np.int64)
    for i in range(shape.num_tris):
        t = shape.tri_indices(i)
        faces[i] = (t[0], t[1], t[2])
    return vertices, faces


def _primitive_object(shape: Any, material: Any) -> tuple[Any, FloatArray] | None:
    """(MeshCat object, intrinsic transform) of a coal primitive, or None for any other shape."""
    eye = np.eye(4)
    if isinstance(shape, coal.Box):
        return mg.Mesh(mg.Box([float(2.0 * h) for h in shape.halfSide]), material), eye
    if isinstance(shape, coal.Sphere):
        return mg.Mesh(mg.Sphere(float(shape.radius)), material), eye
    if isinstance(shape, coal.Cylinder):
        return mg.Mesh(mg.Cylinder(float(2.0 * shape.halfLength), float(shape.radius)), material), _Y_AXIS_TO_Z
    if isinstance(shape, coal.Cone):
        cone = mg.Cylinder(float(2.0 * shape.halfLength), radiusTop=0.0, radiusBottom=float(shape.radius))
        return mg.Mesh(cone, material), _Y_AXIS_TO_Z
    if isinstance(shape, coal.Capsule):
        vertices, faces = _capsule_mesh(float(shape.radius), float(shape.halfLength))
        return mg.Mesh(mg.TriangularMeshGeometry(vertices, faces), material), eye
    if isinstance(shape, coal.Ellipsoid):
        return mg.Mesh(mg.Sphere(1.0), material), np.diag([*np.asarray(shape.radii, dtype=float), 1.0])
    return None


def _mesh_file_object(geometry_object: Any, mesh_path: str, mesh_format: str, material: Any) -> tuple[Any, FloatArray]:
    """(MeshCat object, URDF mesh scale) of a mesh file the viewer parses itself."""
    name = geometry_object.name
    if not Path(mesh_path).is_file():
        raise ModelError(f"mesh file {mesh_path} of visual geometry '{name}' does not exist")
    scale = np.diag([*np.asarray(geometry_object.meshScale, dtype=float), 1.0])
    if mesh_format == "stl":
        data = umsgpack.Ext(mg.threejs_type(np.dtype(np.uint8))[1], _read_mesh(mesh_path, True, name))
        return mg.Mesh(_MeshFileGeometry("stl", data), material), scale
    text = _read_mesh(mesh_path, False, name)
    if mesh_format == "dae" and not geometry_object.overrideMaterial:
        return _ColladaObject(text, _collada_resources(mesh_path, text, name)), scale
    return mg.Mesh(_MeshFileGeometry(mesh_format, text), material), scale


def meshcat_object(geometry_object: Any) -> tuple[Any, FloatArray] | None:
    """(MeshCat object, intrinsic 4x4 transform in the geometry frame) for a Pinocchio geometry, or None
    (with a warning) when MeshCat cannot draw it."""
    shape = geometry_object.geometry
    material = _material(geometry_object)
    primitive = _primitive_object(shape, material)
    if primitive is not None:
        return primitive
    mesh_path = str(geometry_object.meshPath or "")
    mesh_format = _MESH_FORMATS.get(Path(mesh_path).suffix.lower()) if mesh_path else None
    if mesh_format is not None:
        return _mesh_file_object(geometry_object, mesh_path, mesh_format, material)
    if isinstance(shape, coal.BVHModelBase) and shape.num_tris > 0:
        # other formats (e.g. PLY) as loaded by Pinocchio: mesh scale already applied to the vertices
        vertices, faces = _bvh_mesh(shape)
        return mg.Mesh(mg.TriangularMeshGeometry(vertices, faces), material), np.eye(4)
    warnings.warn(
        f"visual geometry '{geometry_object.name}' ({type(shape).__name__}) cannot be drawn by MeshCat and is left "
        "out of the animation",
        stacklevel=_API_STACKLEVEL,
    )
    return None
