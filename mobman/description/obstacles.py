"""A world of obstacles standing on the floor, and its JSON format.

Frames: W is the world frame (z up, the floor is z = 0). Every obstacle is a vertical prism that stands on
the floor and rises to its height: a cylinder (a disk in the floor plane) or a box (a rectangle turned by
its yaw about the vertical). The JSON format of :func:`load_world`::

    {"obstacles": [
        {"type": "cylinder", "center": [x, y], "radius": r, "height": h},
        {"type": "box", "center": [x, y], "size": [sx, sy], "height": h, "yaw": psi}
    ]}

with lengths in metres and ``yaw`` (optional, default 0) in radians. :meth:`World.as_metadata` writes
the same format back.
"""

from __future__ import annotations

import difflib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from mobman._validation import finite_float, read_text
from mobman.errors import InputError


def _pair(name: str, value: Any, *, positive: bool) -> tuple[float, float]:
    """``value`` as two finite floats (each > 0 with ``positive``), or :class:`InputError` naming ``name``."""
    try:
        items = list(value)
    except TypeError:
        raise InputError(f"{name} must be 2 numbers, got {value!r}") from None
    if len(items) != 2:
        raise InputError(f"{name} must be 2 numbers, got {value!r}")
    a, b = (finite_float(f"{name}[{i}]", x, positive=positive) for i, x in enumerate(items))
    return a, b


@dataclass(frozen=True)
class CylinderObstacle:
    """A vertical cylinder standing on the floor.

    Attributes:
        center_m: (x, y) of its axis in the world frame W [m].
        radius_m: its radius [m] (> 0).
        height_m: its height above the floor [m] (> 0); it spans z in [0, height_m].
    """

    center_m: tuple[float, float]
    radius_m: float
    height_m: float
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _pair("cylinder center_m", self.center_m, positive=False))
        object.__setattr__(self, "radius_m", finite_float("cylinder radius_m", self.radius_m, positive=True))
        object.__setattr__(self, "height_m", finite_float("cylinder height_m", self.height_m, positive=True))

    def as_metadata(self) -> dict[str, Any]:
        """The obstacle in the JSON format of :func:`load_world`."""
        return {"type": self.kind, "center": list(self.center_m), "radius": self.radius_m, "height": self.height_m}


@dataclass(frozen=True)
class BoxObstacle:
    """A vertical box standing on the floor.

    Attributes:
        center_m: (x, y) of its vertical centre line in the world frame W [m].
        size_m: (sx, sy), its full lengths along its own x and y axes [m] (each > 0).
        height_m: its height above the floor [m] (> 0); it spans z in [0, height_m].
        yaw_rad: the angle from W's x axis to the box's x axis, about the vertical [rad].
    """

    center_m: tuple[float, float]
    size_m: tuple[float, float]
    height_m: float
    yaw_rad: float = 0.0
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _pair("box center_m", self.center_m, positive=False))
        object.__setattr__(self, "size_m", _pair("box size_m", self.size_m, positive=True))
        object.__setattr__(self, "height_m", finite_float("box height_m", self.height_m, positive=True))
        object.__setattr__(self, "yaw_rad", finite_float("box yaw_rad", self.yaw_rad))

    def as_metadata(self) -> dict[str, Any]:
        """The obstacle in the JSON format of :func:`load_world`."""
        return {
            "type": self.kind,
            "center": list(self.center_m),
            "size": list(self.size_m),
            "height": self.height_m,
            "yaw": self.yaw_rad,
        }


Obstacle = CylinderObstacle | BoxObstacle


#: How far from the origin an obstacle may reach [m]: a world of a building or a site, not of a continent (beyond it
#: a float's rounding at the robot's scale is centimetres, and the figures cannot draw it).
MAX_WORLD_EXTENT_M = 1e5


@dataclass(frozen=True)
class World:
    """The obstacles around the robot.

    Attributes:
        obstacles: the obstacles, in order (their index names them in messages).
    """

    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        try:
            items = tuple(self.obstacles)
        except TypeError:
            raise InputError(f"obstacles must be a sequence of obstacles, got {self.obstacles!r}") from None
        for i, obstacle in enumerate(items):
            if not isinstance(obstacle, (CylinderObstacle, BoxObstacle)):
                raise InputError(f"obstacle {i} must be a CylinderObstacle or a BoxObstacle, got {obstacle!r}")
            half = obstacle.radius_m if isinstance(obstacle, CylinderObstacle) else max(obstacle.size_m)
            extent = max(abs(c) for c in obstacle.center_m) + half
            if extent > MAX_WORLD_EXTENT_M:
                raise InputError(f"obstacle {i} reaches {extent:.3g} m from the origin, beyond the "
                                 f"{MAX_WORLD_EXTENT_M:g} m a world may span (positions are in metres)")  # fmt: skip
        object.__setattr__(self, "obstacles", items)

    def as_metadata(self) -> dict[str, Any]:
        """The world in the JSON format of :func:`load_world` (``load_world(json.dumps(...))`` gives it back)."""
        return {"obstacles": [o.as_metadata() for o in self.obstacles]}


#: The keys of each obstacle type: (required, optional).
_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "cylinder": (("type", "center", "radius", "height"), ()),
    "box": (("type", "center", "size", "height"), ("yaw",)),
}


def _number(where: str, key: str, value: Any, *, positive: bool) -> float:
    """A JSON number (not a string or a boolean), finite, and > 0 with ``positive``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where} field '{key}' must be a number, got {value!r}")
    return finite_float(f"{where} field '{key}'", value, positive=positive)


def _numbers(where: str, key: str, value: Any, *, positive: bool) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise InputError(f"{where} field '{key}' must be a list of 2 numbers, got {value!r}")
    a, b = (_number(where, f"{key}[{i}]", x, positive=positive) for i, x in enumerate(value))
    return a, b


def _obstacle(index: int, entry: Any) -> Obstacle:
    """Obstacle ``index`` of the JSON list, checked field by field."""
    where = f"obstacle {index}"
    if not isinstance(entry, Mapping):
        raise InputError(f"{where} must be a JSON object, got {entry!r}")
    kind = entry.get("type")
    if not isinstance(kind, str) or kind not in _KEYS:
        close = difflib.get_close_matches(str(kind), list(_KEYS), n=1, cutoff=0.5)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InputError(f"{where} field 'type' must be one of {sorted(_KEYS)}, got {kind!r}{hint}")
    required, optional = _KEYS[kind]
    unknown = sorted(set(entry) - set(required) - set(optional))
    if unknown:  # said first: an unknown key is often a known one misspelled ("centre")
        close = difflib.get_close_matches(str(unknown[0]), required + optional, n=1, cutoff=0.5)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InputError(
            f"{where} ({kind}) has unknown field {unknown[0]!r}{hint}; its fields are {list(required + optional)}"
        )
    missing = [k for k in required if k not in entry]
    if missing:
        raise InputError(f"{where} ({kind}) misses field '{missing[0]}'")
    center = _numbers(where, "center", entry["center"], positive=False)
    height = _number(where, "height", entry["height"], positive=True)
    if kind == "cylinder":
        return CylinderObstacle(center, _number(where, "radius", entry["radius"], positive=True), height)
    size = _numbers(where, "size", entry["size"], positive=True)
    return BoxObstacle(center, size, height, _number(where, "yaw", entry.get("yaw", 0.0), positive=False))


def load_world(source: str | Path) -> World:
    """Read a :class:`World` from a JSON file or JSON text (the format of the module docstring).

    Args:
        source: a path to a ``.json`` file, or the JSON text itself (a string that starts with ``{``).

    Raises:
        InputError: a missing file, malformed JSON (with the line and column), a top level that is not an
            object with the one key ``obstacles`` holding a list, or an obstacle with an unknown type, a
            missing or unknown field, or a size that is not a finite number > 0 (naming the obstacle's index
            and the field).
    """
    if isinstance(source, str) and source.lstrip().startswith("{"):
        text, where = source, "world JSON text"
    else:
        path = Path(source)
        text, where = read_text(path, "world file"), str(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{where} is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    return world_from_data(data, where)


def world_from_data(data: Any, where: str = "the world") -> World:
    """A :class:`World` from JSON data already parsed (the format of the module docstring).

    Checked as :func:`load_world` checks a file; ``where`` names the data in the messages.
    """
    if not isinstance(data, dict) or set(data) != {"obstacles"} or not isinstance(data["obstacles"], list):
        raise InputError(f"{where} must be a JSON object with the one key 'obstacles' holding a list")
    return World(tuple(_obstacle(i, e) for i, e in enumerate(data["obstacles"])))
