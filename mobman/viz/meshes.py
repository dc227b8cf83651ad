"""Pinocchio visual geometry as MeshCat objects, in their URDF colours.

Primitives, mesh files (STL, OBJ, Collada) and Pinocchio's own triangle meshes.

STL and Collada meshes are sent as binary indexed triangle meshes (float32 positions, uint16 or
uint32 indices, int16 normals where a mesh is smooth), not as the files' text or 50-byte STL
triangles: a three.js BufferGeometry with one group per Collada primitive, each with the material
three.js's ColladaLoader would make of the primitive's effect. Meshes whose normals are their
triangles' own normals (STL, flat-shaded Collada) are drawn with flat shading and sent without
normals. The positions are the files' own (float32), so nothing is decimated. Collada files with
textures, or that pycollada cannot read, are sent as text and parsed by three.js, as are OBJ files.

Missing mesh files are an error (:class:`mobman.errors.ModelError` naming the file), never silently
replaced.
"""

from __future__ import annotations

import base64
import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import collada  # pycollada, installed with yourdfpy (through trimesh[easy])
import meshcat.geometry as mg
import numpy as np
import umsgpack

from mobman._types import FloatArray, IntArray
from mobman.errors import ModelError
from mobman.viz.primitives import bvh_mesh, primitive_object

_MESH_FORMATS = {".stl": "stl", ".dae": "dae", ".obj": "obj"}
_IMAGE_MIME = {
    ".png": "image/png",
    ".jpg": "image/jpeg",
    ".jpeg": "image/jpeg",
    ".bmp": "image/bmp",
    ".gif": "image/gif",
    ".tga": "image/x-tga",
}
_STL_TRIANGLE = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])
_STL_VERTEX = re.compile(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)")
# msgpack extension codes of typed arrays, as MeshCat's viewer (msgpack-lite) decodes them
_TYPED_ARRAYS = {
    "Float32Array": ("<f4", 0x17),
    "Int16Array": ("<i2", 0x13),
    "Uint16Array": ("<u2", 0x14),
    "Uint32Array": ("<u4", 0x16),
}
_FLAT_DOT = 0.999  # [1] a corner normal within acos(0.999) = 2.6 deg of its triangle's normal is flat
_FLAT_AREA_SHARE = 0.01  # [1] a primitive is flat when its triangles with other normals cover less of its area
_COLLADA_SHADERS = {"phong": mg.MeshPhongMaterial, "blinn": mg.MeshPhongMaterial, "lambert": mg.MeshLambertMaterial}
_COLLADA_ERRORS = (collada.common.DaeError, ValueError, IndexError, KeyError)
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


@dataclass
class _Part:
    """Triangles drawn with one material.

    Positions (V, 3) [m], faces (T, 3) indexing them, and unit normals (V, 3), or None for a flat part (each triangle
    shaded by its own plane).
    """

    positions: FloatArray
    faces: IntArray
    normals: FloatArray | None
    effect: dict[str, Any] | None = None  # the Collada effect's parameters (see _collada_effect)


def _typed_array(values: Any, kind: str, item_size: int, normalized: bool = False) -> dict[str, Any]:
    """A three.js BufferAttribute of ``values`` as binary data (a msgpack extension MeshCat decodes)."""
    dtype, code = _TYPED_ARRAYS[kind]
    data = np.ascontiguousarray(values, dtype=dtype).tobytes()
    return {"itemSize": item_size, "type": kind, "array": umsgpack.Ext(code, data), "normalized": normalized}


class _IndexedMeshGeometry(mg.Geometry):
    """Triangle parts as one indexed three.js BufferGeometry with one group (draw range) per part."""

    def __init__(self, parts: list[_Part]) -> None:
        super().__init__()
        self.parts = parts

    def lower(self, object_data: Any) -> dict[str, Any]:
        offsets = np.cumsum([0] + [len(p.positions) for p in self.parts])[:-1]
        positions = np.vstack([p.positions for p in self.parts])
        index = np.concatenate([p.faces.reshape(-1) + offset for p, offset in zip(self.parts, offsets, strict=True)])
        attributes = {"position": _typed_array(positions, "Float32Array", 3)}
        if any(p.normals is not None for p in self.parts):
            normals = np.vstack([np.zeros_like(p.positions) if p.normals is None else p.normals for p in self.parts])
            attributes["normal"] = _typed_array(np.round(normals * 32767.0), "Int16Array", 3, normalized=True)
        counts = [3 * len(p.faces) for p in self.parts]
        starts = np.cumsum([0] + counts[:-1])
        data = {
            "attributes": attributes,
            "index": _typed_array(index, "Uint16Array" if len(positions) <= 65536 else "Uint32Array", 1),
            "groups": [
                {"start": int(a), "count": c, "materialIndex": k}
                for k, (a, c) in enumerate(zip(starts, counts, strict=True))
            ],
        }
        return {"uuid": self.uuid, "type": "BufferGeometry", "data": data}


class _MultiMaterialMesh(mg.Mesh):
    """A mesh whose geometry groups are drawn each with its own material (``materials[k]`` for group k)."""

    def __init__(self, geometry: Any, materials: list[Any]) -> None:
        super().__init__(geometry, materials[0])
        self.materials = materials

    def lower(self) -> dict[str, Any]:
        data: dict[str, Any] = super().lower()
        for material in self.materials[1:]:
            material.lower_in_object(data)
        data["object"]["material"] = [m.uuid for m in self.materials]
        return data


def rgb_int(r: float, g: float, b: float) -> int:
    """0xRRGGBB of (r, g, b), each in [0, 1] (clipped)."""

    def channel(c: float) -> int:
        return int(round(min(max(float(c), 0.0), 1.0) * 255.0))

    return (channel(r) << 16) | (channel(g) << 8) | channel(b)


def _material(geometry_object: Any, flat: bool = False) -> Any:
    """The URDF material (``meshColor``) of a geometry; ``flat``: shade each triangle by its own plane."""
    rgba = np.asarray(geometry_object.meshColor, dtype=float)
    opacity = float(min(max(rgba[3], 0.0), 1.0))
    extra = {"flatShading": True} if flat else {}
    return mg.MeshPhongMaterial(color=rgb_int(*rgba[:3]), opacity=opacity, transparent=opacity < 1.0, **extra)


def _stl_part(data: bytes) -> _Part | None:
    """The triangles of an STL file (binary or ASCII), identical corners merged; None if it holds none."""
    count = int.from_bytes(data[80:84], "little") if len(data) >= 84 else -1
    if len(data) == 84 + 50 * count:
        corners = np.frombuffer(data, dtype=_STL_TRIANGLE, count=count, offset=84)["vertices"].reshape(-1, 3)
    else:
        try:
            corners = np.array(_STL_VERTEX.findall(data), dtype=np.float32).reshape(-1, 3)
        except ValueError:
            return None
    if len(corners) == 0 or len(corners) % 3 or not np.all(np.isfinite(corners)):
        return None
    positions, inverse = np.unique(corners, axis=0, return_inverse=True)
    return _Part(positions, inverse.reshape(-1, 3), None)


def _local_tag(element: Any) -> str:
    return str(element.tag).rsplit("}", 1)[-1]


def _collada_effect(effect: Any) -> dict[str, Any] | None:
    """What three.js's ColladaLoader reads from an ``<effect>`` (pycollada's); None if it uses a texture.

    That is the shading and the colours, floats and opacity mode of its common technique.
    """
    params: dict[str, Any] = {"shading": "constant", "double_sided": bool(effect.double_sided)}
    technique = next(
        (e for e in effect.xmlnode.iter() if _local_tag(e) in ("phong", "blinn", "lambert", "constant")), None
    )
    if technique is None:
        return params
    params["shading"] = _local_tag(technique)
    for child in technique:
        name, values = _local_tag(child), {_local_tag(v): v for v in child}
        if "texture" in values:
            return None
        if "color" in values:
            params[name] = [float(x) for x in (values["color"].text or "").split()]
        elif "float" in values:
            params[name] = float(values["float"].text or 0.0)
        if name == "transparent":
            params["opaque"] = child.get("opaque", "A_ONE")
    return params


def _collada_opacity(params: dict[str, Any]) -> float:
    """Opacity [0, 1] of a Collada effect, as three.js's ColladaLoader computes it."""
    transparent, transparency = params.get("transparent"), params.get("transparency")
    if transparent is None and transparency is None:
        return 1.0
    colour = [*(transparent or [1.0, 1.0, 1.0, 1.0]), 1.0, 1.0, 1.0, 1.0][:4]
    t = 1.0 if transparency is None else float(transparency)
    mode = params.get("opaque", "A_ONE") if transparent is not None else "A_ONE"
    opacity = {
        "A_ONE": colour[3] * t,
        "RGB_ZERO": 1.0 - colour[0] * t,
        "A_ZERO": 1.0 - colour[3] * t,
        "RGB_ONE": colour[0] * t,
    }
    return float(min(max(opacity.get(mode, 1.0), 0.0), 1.0))


def _effect_material(params: dict[str, Any], flat: bool) -> Any:
    """The three.js material that ColladaLoader makes of an effect's ``params``.

    Phong for phong and blinn, Lambert, else basic; with flat shading for a flat part.
    """
    cls = _COLLADA_SHADERS.get(params["shading"], mg.MeshBasicMaterial)
    extra: dict[str, Any] = {"flatShading": True} if flat else {}
    if cls is mg.MeshPhongMaterial and "specular" in params:
        extra["specular"] = rgb_int(*params["specular"][:3])
    if cls is mg.MeshPhongMaterial and params.get("shininess"):  # ColladaLoader keeps three's 30 for 0
        extra["shininess"] = params["shininess"]
    if cls is not mg.MeshBasicMaterial and "emission" in params:
        extra["emissive"] = rgb_int(*params["emission"][:3])
    colour = rgb_int(*params["diffuse"][:3]) if "diffuse" in params else 0xFFFFFF
    opacity = _collada_opacity(params)
    side = 2 if params["double_sided"] else 0  # three.js DoubleSide, FrontSide
    return cls(color=colour, opacity=opacity, transparent=opacity < 1.0, side=side, **extra)


def _is_flat(positions: FloatArray, faces: IntArray, corner_normals: FloatArray) -> bool:
    """Whether the corner normals (T, 3, 3) are their triangles' own normals over nearly all of the area.

    Triangles making up at most :data:`_FLAT_AREA_SHARE` of the area may differ.
    """
    p0, p1, p2 = (positions[faces[:, k]] for k in range(3))
    cross = np.cross(p1 - p0, p2 - p0)
    area = np.linalg.norm(cross, axis=1)
    unit = cross / np.maximum(area, 1e-300)[:, None]
    corners = corner_normals / np.maximum(np.linalg.norm(corner_normals, axis=2, keepdims=True), 1e-300)
    off = np.einsum("tj,tkj->tk", unit, corners).min(axis=1) < _FLAT_DOT
    return float(area[off].sum()) <= _FLAT_AREA_SHARE * float(area.sum())


def _collada_part(primitive: Any, flat_allowed: bool) -> _Part | None:
    """The triangles of a pycollada primitive (placed by its nodes); None if it lacks needed normals.

    Flat parts keep one vertex per position, smooth ones one per (position, normal) pair.
    """
    triangles = primitive.triangleset() if hasattr(primitive, "triangleset") else primitive
    positions = np.asarray(triangles.vertex, dtype=float).reshape(-1, 3)
    faces = np.asarray(triangles.vertex_index, dtype=np.int64).reshape(-1, 3)
    normals = None if triangles.normal is None else np.asarray(triangles.normal, dtype=float).reshape(-1, 3)
    if len(faces) == 0 or (normals is None and not flat_allowed):
        return None
    if normals is None or (flat_allowed and _is_flat(positions, faces, normals[triangles.normal_index])):
        used, inverse = np.unique(faces, return_inverse=True)
        return _Part(positions[used], inverse.reshape(-1, 3), None)
    keys, inverse = np.unique(
        faces * len(normals) + np.asarray(triangles.normal_index).reshape(-1, 3), return_inverse=True
    )
    unit = normals[keys % len(normals)]
    unit /= np.maximum(np.linalg.norm(unit, axis=1, keepdims=True), 1e-300)
    return _Part(positions[keys // len(normals)], inverse.reshape(-1, 3), unit)


def _read_collada(path: str) -> Any | None:
    """The pycollada document of a Collada file, or None if pycollada cannot read it (three.js may still)."""
    try:
        document = collada.Collada(path, ignore=[collada.common.DaeUnsupportedError, collada.common.DaeBrokenRefError])
    except Exception:  # whatever pycollada fails on, the file is sent as text for three.js to parse
        return None
    return document if document.scene is not None else None


def _collada_parts(path: str, own_materials: bool) -> list[_Part] | None:
    """The triangle primitives of a Collada file, with their effects when ``own_materials``.

    None when the file cannot be sent as binary (unreadable by pycollada, textures, primitives without a material).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PendingDeprecationWarning)  # pycollada's numpy.matrix
        return _collada_document_parts(path, own_materials)


def _collada_document_parts(path: str, own_materials: bool) -> list[_Part] | None:
    """:func:`_collada_parts`, without its warning filter."""
    document = _read_collada(path)
    if document is None:
        return None
    parts = []
    try:
        for geometry in document.scene.objects("geometry"):
            for primitive in geometry.primitives():
                if isinstance(primitive, collada.lineset.BoundLineSet):
                    continue  # lines: MeshCat's Collada import draws only meshes
                effect = None
                if own_materials:
                    if primitive.material is None or (effect := _collada_effect(primitive.material.effect)) is None:
                        return None
                flat_allowed = effect is None or effect["shading"] != "lambert"  # three.js's Lambert: no flat shading
                part = _collada_part(primitive, flat_allowed)
                if part is None:
                    return None
                part.effect = effect
                parts.append(part)
    except _COLLADA_ERRORS:
        return None
    return parts or None


def _binary_mesh(parts: list[_Part], geometry_object: Any) -> Any:
    """One MeshCat mesh of ``parts``: each in its Collada material, or all in the URDF's."""
    materials = [
        _material(geometry_object, p.normals is None)
        if p.effect is None
        else _effect_material(p.effect, p.normals is None)
        for p in parts
    ]
    geometry = _IndexedMeshGeometry(parts)
    return mg.Mesh(geometry, materials[0]) if len(parts) == 1 else _MultiMaterialMesh(geometry, materials)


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


def _mesh_file_object(geometry_object: Any, mesh_path: str, mesh_format: str, material: Any) -> tuple[Any, FloatArray]:
    """(MeshCat object, URDF mesh scale) of a mesh file the viewer parses itself."""
    name = geometry_object.name
    if not Path(mesh_path).is_file():
        raise ModelError(f"mesh file {mesh_path} of visual geometry '{name}' does not exist")
    scale = np.diag([*np.asarray(geometry_object.meshScale, dtype=float), 1.0])
    if mesh_format == "stl":
        raw = _read_mesh(mesh_path, True, name)
        part = _stl_part(raw)
        if part is not None:
            return _binary_mesh([part], geometry_object), scale
        data = umsgpack.Ext(mg.threejs_type(np.dtype(np.uint8))[1], raw)
        return mg.Mesh(_MeshFileGeometry("stl", data), material), scale
    own_materials = not geometry_object.overrideMaterial
    parts = _collada_parts(mesh_path, own_materials) if mesh_format == "dae" else None
    if parts is not None:
        return _binary_mesh(parts, geometry_object), scale
    text = _read_mesh(mesh_path, False, name)
    if mesh_format == "dae" and own_materials:
        return _ColladaObject(text, _collada_resources(mesh_path, text, name)), scale
    return mg.Mesh(_MeshFileGeometry(mesh_format, text), material), scale


def meshcat_object(geometry_object: Any) -> tuple[Any, FloatArray] | None:
    """(MeshCat object, intrinsic 4x4 transform in the geometry frame) for a Pinocchio geometry.

    None (with a warning) when MeshCat cannot draw it.
    """
    shape = geometry_object.geometry
    material = _material(geometry_object)
    primitive = primitive_object(shape, material)
    if primitive is not None:
        return primitive
    mesh_path = str(geometry_object.meshPath or "")
    mesh_format = _MESH_FORMATS.get(Path(mesh_path).suffix.lower()) if mesh_path else None
    if mesh_format is not None:
        return _mesh_file_object(geometry_object, mesh_path, mesh_format, material)
    if isinstance(shape, coal.BVHModelBase) and shape.num_tris > 0:
        # other formats (e.g. PLY) as loaded by Pinocchio: mesh scale already applied to the vertices
        vertices, faces = bvh_mesh(shape)
        return mg.Mesh(mg.TriangularMeshGeometry(vertices, faces), material), np.eye(4)
    warnings.warn(
        f"visual geometry '{geometry_object.name}' ({type(shape).__name__}) cannot be drawn by MeshCat and is left "
        "out of the animation",
        stacklevel=_API_STACKLEVEL,
    )
    return None
