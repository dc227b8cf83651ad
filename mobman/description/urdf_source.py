"""A URDF's source, read and refused before any model is built.

The text of a path or of a string (:func:`read_urdf_text`), its ``<robot>`` element without DOCTYPE, entities or
includes (:func:`parse_urdf_xml`), mesh file names that stay inside their package roots (:func:`check_mesh_paths`), and
its joints by name, each declared once (:func:`_urdf_joints`).
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from mobman._validation import read_text
from mobman.errors import InputError, ModelError

_MOVABLE = {"revolute", "continuous", "prismatic"}


def read_urdf_text(source: str | Path) -> tuple[str, str]:
    """Return (xml_text, description) for a URDF path or an XML string."""
    if isinstance(source, str) and not source.strip():
        raise ModelError("URDF is empty")
    if isinstance(source, Path) or (isinstance(source, str) and "<" not in source):
        path = Path(source)
        try:
            return read_text(path, "URDF file"), str(path)
        except InputError as exc:  # missing, a directory, unreadable, not UTF-8
            raise ModelError(str(exc)) from None
    return str(source), "URDF text"


def parse_urdf_xml(xml: str, what: str = "URDF") -> ET.Element:
    """Parse URDF text into its ``<robot>`` element, refusing entities and malformed XML."""
    if not xml.strip():
        raise ModelError(f"{what} is empty")
    if re.search(r"<!(DOCTYPE|ENTITY)", xml):
        raise ModelError(
            f"{what} declares a DOCTYPE or XML entities; mobman does not expand entities or external "
            "includes (expand xacro/entities beforehand)"
        )
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ModelError(f"{what} is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"{what} must have <robot> as its root element, found <{root.tag}>")
    includes = [e.get("filename", "?") for e in root.iter() if str(e.tag).rsplit("}", 1)[-1] == "include"]
    if includes:
        raise ModelError(
            f"{what} includes other files ({', '.join(includes)}); mobman does not expand includes (run xacro first)"
        )
    return root


def found_package_dirs(root: ET.Element, urdf_path: Path) -> tuple[str, ...]:
    """The directories that hold the ``package://`` packages of a URDF file, found above the file itself.

    ROS keeps a package's files in a directory named after it, so a URDF inside its package (as example-robot-data's
    are, ``share/example-robot-data/robots/...``) has the package root among its ancestors: the first ancestor with
    a sub-directory of each package's name. () when the URDF names no package or one is not found that way.
    """
    packages = sorted({
        m.get("filename", "")[len("package://"):].partition("/")[0]
        for m in root.iter("mesh") if m.get("filename", "").startswith("package://")
    })  # fmt: skip
    found: list[str] = []
    for package in packages:
        top = next((a for a in urdf_path.resolve().parents if (a / package).is_dir()), None)
        if top is None:
            return ()
        if str(top) not in found:
            found.append(str(top))
    return tuple(found)


def check_mesh_paths(root: ET.Element, package_dirs: Sequence[str | Path], base_dir: Path | None) -> None:
    """Refuse mesh file names that resolve outside the package roots (or the URDF's directory).

    ``package://name/rest`` must stay inside ``<package_dir>/name`` after normalisation; a relative
    file name inside ``base_dir``; an absolute one (or ``file://``) inside a package root or ``base_dir``.
    Only the names are checked here; missing files are reported when the geometry is loaded.
    """
    for given in package_dirs:
        if not Path(given).is_dir():
            what = "is not a directory" if Path(given).exists() else "does not exist"
            raise ModelError(f"{{package_dirs}} '{given}' {what}", options={"package_dirs": None})
    tops = [Path(p).resolve() for p in package_dirs]
    roots = tops + ([base_dir.resolve()] if base_dir else [])
    directories: dict[str, str] = {}  # directory -> its resolution, shared by the meshes in it
    package_roots: dict[tuple[Path, str], Path] = {}
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            pkg, _, rest = name[len("package://") :].partition("/")
            for top in tops or [Path("/nonexistent")]:
                inside = Path(_realpath(os.path.join(top, pkg, rest), directories))
                if (top, pkg) not in package_roots:
                    package_roots[top, pkg] = (top / pkg).resolve()
                if not inside.is_relative_to(package_roots[top, pkg]):
                    raise ModelError(f"mesh path {name!r} escapes its package root {top / pkg}")
            continue
        path = Path(name[len("file://") :] if name.startswith("file://") else name)
        if not path.is_absolute():
            if base_dir is None:
                raise ModelError(f"relative mesh path {name!r} in URDF text: give package:// paths or absolute ones")
            path = base_dir / path
        resolved = Path(_realpath(str(path), directories))
        if not any(resolved.is_relative_to(r) for r in roots):
            raise ModelError(
                f"mesh path {name!r} lies outside the package roots {[str(r) for r in roots]}; "
                "pass its directory with {package_dirs}",
                options={"package_dirs": ("dir", "...")},
            )


def _realpath(path: str, directories: dict[str, str]) -> str:
    """``str(Path(path).resolve())``, with the resolution of the directory cached in ``directories``.

    ``realpath(d/name) == realpath(realpath(d)/name)``, and the second needs one ``lstat`` of the last
    component (a symbolic link there is resolved in full) instead of one per component.
    """
    head, name = os.path.split(path)
    if not head or name in ("", ".", ".."):
        return str(Path(path).resolve())
    parent = directories.get(head)
    if parent is None:
        parent = directories[head] = str(Path(head).resolve())
    candidate = os.path.join(parent, name)
    try:
        return str(Path(candidate).resolve()) if os.path.islink(candidate) else candidate
    except OSError:
        return str(Path(path).resolve())


def _urdf_joints(root: ET.Element) -> dict[str, ET.Element]:
    joints: dict[str, ET.Element] = {}
    for j in root.findall("joint"):
        name = j.get("name")
        if not name:
            raise ModelError("URDF has a <joint> without a name")
        if name in joints:
            raise ModelError(f"URDF declares joint '{name}' twice")
        joints[name] = j
    links = [link.get("name") for link in root.findall("link")]
    dup = sorted({n for n in links if links.count(n) > 1 and n})
    if dup:
        raise ModelError(f"URDF declares link(s) {dup} more than once")
    return joints
