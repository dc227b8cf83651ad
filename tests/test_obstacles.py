"""The world description of mobman.description.obstacles: dataclasses, JSON reading and its errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from mobman.description.obstacles import BoxObstacle, CylinderObstacle, World, load_world
from mobman.errors import InputError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "world_cylinder.json"


def test_example_world():
    world = load_world(EXAMPLE)
    assert world == World((CylinderObstacle((-0.40, 0.59), 0.10, 0.40),))


def test_metadata_round_trip(tmp_path):
    world = World((CylinderObstacle((1, 2), 0.5, 1), BoxObstacle((0.0, -1.0), (0.2, 0.4), 0.8, yaw_rad=0.3)))
    text = json.dumps(world.as_metadata())
    assert load_world(text) == world
    path = tmp_path / "w.json"
    path.write_text(text, encoding="utf-8")
    assert load_world(path) == world
    assert load_world(str(path)) == world
    assert isinstance(world.obstacles[0].radius_m, float)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: CylinderObstacle((0, 0), 0.0, 1.0), "radius_m must be > 0"),
        (lambda: CylinderObstacle((0, 0), 0.1, -1.0), "height_m must be > 0"),
        (lambda: CylinderObstacle((0, math.inf), 0.1, 1.0), r"center_m\[1\] must be finite"),
        (lambda: BoxObstacle((0, 0), (0.1, 0.0), 1.0), r"size_m\[1\] must be > 0"),
        (lambda: BoxObstacle((0, 0), (0.1,), 1.0), "size_m must be 2 numbers"),
        (lambda: BoxObstacle((0, 0), (0.1, 0.1), 1.0, yaw_rad=math.nan), "yaw_rad must be finite"),
        (lambda: World(("not an obstacle",)), "obstacle 0 must be"),
    ],
)
def test_dataclasses_are_checked(make, match):
    with pytest.raises(InputError, match=match):
        make()


def _one(entry):
    return json.dumps({"obstacles": [{"type": "cylinder", "center": [0, 0], "radius": 0.1, "height": 1}, entry]})


@pytest.mark.parametrize(
    ("entry", "match"),
    [
        ({"type": "cone", "center": [0, 0]}, "obstacle 1 field 'type' must be one of"),
        ({"type": "cylinder", "center": [0, 0], "height": 1}, "obstacle 1 .cylinder. misses field 'radius'"),
        ({"type": "cylinder", "center": [0, 0], "radius": -0.1, "height": 1}, "obstacle 1 field 'radius' must be > 0"),
        ({"type": "cylinder", "center": [0, 0], "radius": 0, "height": 1}, "obstacle 1 field 'radius' must be > 0"),
        ({"type": "cylinder", "center": [0, 0], "radius": "1", "height": 1}, "field 'radius' must be a number"),
        ({"type": "cylinder", "center": [0], "radius": 1, "height": 1}, "field 'center' must be a list of 2"),
        ({"type": "box", "center": [0, 0], "size": [1, 0], "height": 1}, r"field 'size\[1\]' must be > 0"),
        ({"type": "box", "center": [0, 0], "size": [1, 1], "height": 1, "yaw": True}, "field 'yaw' must be a number"),
        ({"type": "box", "center": [0, 0], "size": [1, 1], "height": 1, "colour": 1}, "unknown field 'colour'"),
        ([1, 2], "obstacle 1 must be a JSON object"),
    ],
)
def test_json_errors_name_the_obstacle_and_field(entry, match):
    with pytest.raises(InputError, match=match):
        load_world(_one(entry))


def test_non_finite_json_number():
    text = '{"obstacles": [{"type": "cylinder", "center": [0, 0], "radius": NaN, "height": 1}]}'
    with pytest.raises(InputError, match="obstacle 0 field 'radius' must be finite"):
        load_world(text)


def test_malformed_json_gives_line_and_column(tmp_path):
    with pytest.raises(InputError, match="line 2 column 6"):
        load_world('{"obstacles":\n    [}')
    with pytest.raises(InputError, match="the one key 'obstacles'"):
        load_world('{"obstacle": []}')
    with pytest.raises(InputError, match="does not exist"):
        load_world(tmp_path / "missing.json")


@pytest.mark.parametrize(
    ("entry", "said"),
    [
        ({"type": "cylinder", "centre": [1, 0], "radius": 0.2, "height": 1}, "unknown field 'centre' (did you mean "
                                                                             "'center'?)"),
        ({"type": "cylindre", "center": [1, 0], "radius": 0.2, "height": 1}, "(did you mean 'cylinder'?)"),
    ],
)
def test_a_misspelled_key_or_type_is_named_with_the_closest_one(entry, said):
    from mobman.description.obstacles import world_from_data

    with pytest.raises(InputError) as refused:
        world_from_data({"obstacles": [entry]}, "world")
    assert said in str(refused.value)
