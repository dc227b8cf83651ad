"""Own paths from files (mobman.studies.path_files) and the circle's radius and centre (named_path)."""

import json

import numpy as np
import pytest

from mobman.cli.app import main
from mobman.errors import InputError
from mobman.studies.path_files import load_path_file, waypoint_path
from mobman.studies.scenarios import named_path

START = (0.6, -0.1, 0.59)


def test_a_csv_path_passes_its_waypoints_at_their_times_from_the_hand(tmp_path):
    (tmp_path / "zig.csv").write_text("t,x,y\n0,0,0\n3,0.5,0.5\n6,0,1\n", encoding="utf-8")
    path = load_path_file(tmp_path / "zig.csv", START)
    for t, offset in ((0.0, (0, 0)), (3.0, (0.5, 0.5)), (6.0, (0.0, 1.0))):
        p, v = path.sample(t)[:2]
        np.testing.assert_allclose(p, np.array(START) + [*offset, 0.0], atol=1e-12)  # the start's height kept
    np.testing.assert_allclose(path.sample(0.0).velocity, 0.0, atol=1e-12)  # at rest at both ends
    np.testing.assert_allclose(path.sample(6.0).velocity, 0.0, atol=1e-12)


def test_a_json_path_without_times_runs_at_its_speed_and_a_world_frame_keeps_its_points(tmp_path):
    (tmp_path / "p.json").write_text(json.dumps({"waypoints": [[0.5, 0.0], [0.5, 1.0]], "speed_m_s": 0.25}), "utf-8")
    path = load_path_file(tmp_path / "p.json", START[:2])
    np.testing.assert_allclose(path.times_s, [0.0, 2.0, 6.0])  # the origin put first; 0.5 m then 1 m at 0.25 m/s
    world = waypoint_path(START[:2], [[1.0, 2.0], [1.0, 3.0]], speed_m_s=0.5, frame="world")
    np.testing.assert_allclose(world.sample(0.0).position, [1.0, 2.0])
    np.testing.assert_allclose(world.times_s, [0.0, 2.0])


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("a.csv", "x,y\n0,0\n1,nan\n", "line 3: .* is not all finite"),
        ("a.csv", "x,q\n0,0\n", "the header must name the columns"),
        ("a.csv", "t,x,y\n0,0,0\n1,1\n", "line 3 has 2 values, the header 3"),
        ("a.csv", "t,x,y\n0,0,0\n0,1,1\n", "strictly increasing"),
        ("a.json", '{"waypoints": [[1, 0]], "speed": 1}', "unknown entries \\['speed'\\]"),
        ("a.json", '{"waypoints": [[1, 0]], "times_s": [1], "speed_m_s": 1}', "not both"),
        ("a.json", '{"waypoints": [[1, 0], [1, 0, 2]]}', "mixes points of different sizes"),
        ("a.json", '{"waypoints": [[1, 0]], "frame": "robot"}', "frame must be one of"),
        ("a.txt", "x,y\n0,0\n", "give a .csv or a .json file"),
    ],
)
def test_a_bad_path_file_is_refused_naming_the_file_and_the_line(tmp_path, name, text, message):
    (tmp_path / name).write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=message) as caught:
        load_path_file(tmp_path / name, START)
    assert str(caught.value).startswith(f"path file {tmp_path / name}: ")


def test_a_circle_about_a_given_centre_passes_through_the_start_counter_clockwise():
    path = named_path("circle", START, speed_m_s=0.3, center_m=(0.0, 0.0))
    radius = float(np.hypot(START[0], START[1]))
    for t in np.linspace(0.0, 20.0, 41):
        p, v = path.sample(float(t))[:2]
        assert np.hypot(p[0], p[1]) == pytest.approx(radius, abs=1e-12)
        assert p[0] * v[1] - p[1] * v[0] > 0.0  # counter-clockwise about the centre
        assert np.linalg.norm(v) == pytest.approx(0.3)
    np.testing.assert_allclose(path.sample(0.0).position, START, atol=1e-12)
    assert named_path("circle", START, radius_m=0.5).radius_m == 0.5
    with pytest.raises(InputError, match="not 3 m: the circle starts where the hand is"):
        named_path("circle", START, center_m=(0.0, 0.0), radius_m=3.0)
    with pytest.raises(InputError, match="shape the circle"):
        named_path("line", START, radius_m=2.0)


def test_mobman_run_follows_a_path_file(tmp_path, capsys):
    (tmp_path / "zig.csv").write_text("t,x,y\n0,0,0\n2,0.3,0.3\n4,0,0.6\n", encoding="utf-8")
    args = ["run", "--robot", "tiago", "--path-file", str(tmp_path / "zig.csv"), "--duration", "4",
            "--out", str(tmp_path / "out"), "--no-html", "--quiet", "--strict"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "running tiago on the zig path" in out and "verdict: task delivered" in out
    assert (tmp_path / "out" / "tiago_zig_full.npz").is_file()
