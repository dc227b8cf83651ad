"""Own paths from files (mobman.studies.path_files) and the circle's radius and centre (named_path)."""

import json

import numpy as np
import pinocchio as pin
import pytest

from mobman.cli.app import main
from mobman.errors import InputError
from mobman.paths import SplinePath, checked_sample
from mobman.pose_paths import PosePath, SlerpOrientation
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
        ("a.json", '{"waypoints": [[1' + "0" * 400 + ", 0]]}", '"waypoints" must be finite numbers'),
        ("a.json", '{"waypoints": [[1, 0]], "times_s": [1' + "0" * 400 + "]}", '"times_s" must be finite numbers'),
        ("a.txt", "x,y\n0,0\n", "give a .csv or a .json file"),
        ("a.csv", "t,x,y,rx,ry\n0,0,0,0,0\n", "names rx, ry of the orientation columns: give all of rx, ry, rz"),
        ("a.csv", "t,x,y,rx,ry,rz\n0,0,0,0,0,0\n1,1,0,0,0,inf\n", "line 3: .* is not all finite"),
        (
            "a.csv",
            "t,x,y,rx,ry,rz\n0,0,0,0,0,0\n1,1,0,0,0,3.141592653589793\n",
            "line 2 and line 3 are 180 degrees apart",
        ),
        (
            "a.json",
            '{"waypoints": [[1, 0], [2, 0]], "orientations": [[0, 0, 0]]}',
            '"orientations" must be a list of one \\[rx, ry, rz\\] per waypoint \\(2\\), got 1 entries',
        ),
        ("a.json", '{"waypoints": [[1, 0], [2, 0]], "orientations": {"a": 1}}', "per waypoint \\(2\\), got a dict"),
        (
            "a.json",
            '{"waypoints": [[1, 0], [2, 0]], "orientations": [[0, 0, 0], [0, "1", 0]]}',
            '"orientations"\\[1\\] must be a rotation vector \\[rx, ry, rz\\] of numbers',
        ),
        (
            "a.json",
            '{"waypoints": [[1, 0], [2, 0]], "orientations": [[0, 0, 0], [0, 0]]}',
            '"orientations"\\[1\\] must be a rotation vector',
        ),
        (
            "a.json",
            '{"waypoints": [[1, 0], [2, 0]], "orientations": [[0, 0, 0], [0, Infinity, 0]]}',
            '"orientations"\\[1\\] must be finite',
        ),
        (
            "a.json",
            '{"waypoints": [[1, 0], [2, 0]], "orientations": [[0, 0, 0], [0, 1e999999, 0]]}',
            '"orientations"\\[1\\] must be finite',
        ),
        (
            "a.json",
            '{"waypoints": [[1, 0], [2, 0], [3, 0]], '
            '"orientations": [[0, 0, 0], [0, 0, 1], [0, 0, -2.141592653589793]]}',  # 1 - pi: half a turn back
            '"orientations"\\[1\\] and "orientations"\\[2\\] are 180 degrees apart',
        ),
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


def assert_orientation_at(path, t, rotation_vector):
    o = checked_sample(path, t, 3).orientation
    np.testing.assert_allclose(o.rotation, pin.exp3(np.array(rotation_vector, dtype=float)), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(o.angular_velocity_rad_s, np.zeros(3))  # at rest at each waypoint
    np.testing.assert_array_equal(o.angular_acceleration_rad_s2, np.zeros(3))


def test_a_json_path_with_orientations_turns_the_hand_through_them_at_the_splines_times(tmp_path):
    waypoints, turns = [[0.5, 0.0], [0.5, 1.0], [0.0, 1.0]], [[0.0, 0.0, 0.3], [0.4, 0.0, 1.2], [0.0, -0.5, 2.0]]
    (tmp_path / "p.json").write_text(json.dumps({"waypoints": waypoints, "speed_m_s": 0.25, "orientations": turns}))
    path = load_path_file(tmp_path / "p.json", START)
    assert isinstance(path, PosePath) and isinstance(path.position, SplinePath)
    assert isinstance(path.orientation, SlerpOrientation)
    plain = waypoint_path(START, waypoints, speed_m_s=0.25)
    np.testing.assert_array_equal(path.position.times_s, plain.times_s)  # the same spline: the origin put first
    np.testing.assert_allclose(path.position.times_s, [0.0, 2.0, 6.0, 8.0])
    np.testing.assert_array_equal(path.orientation.times_s, plain.times_s[1:])  # the file's waypoints' times
    for t, turn in zip(plain.times_s[1:], turns):
        assert_orientation_at(path, float(t), turn)
        np.testing.assert_allclose(path.sample(float(t)).position, plain.sample(float(t)).position, atol=0)
    assert_orientation_at(path, 0.0, turns[0])  # the first orientation is held from the start
    middle = checked_sample(path, 4.0, 3).orientation
    assert np.linalg.norm(middle.angular_velocity_rad_s) > 0.1  # turning between the waypoints


def test_a_csv_path_with_rotation_columns_turns_the_hand_at_the_rows_times(tmp_path):
    (tmp_path / "turn.csv").write_text("t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n3,0.5,0.5,0.1,0,0,1.5\n6,0,1,0,1,0,1.5\n")
    path = load_path_file(tmp_path / "turn.csv", START)
    assert isinstance(path, PosePath)
    for t, turn in ((0.0, (0, 0, 0)), (3.0, (0, 0, 1.5)), (6.0, (1, 0, 1.5)), (9.0, (1, 0, 1.5))):
        assert_orientation_at(path, t, turn)
    np.testing.assert_allclose(path.sample(3.0).position, np.array(START) + [0.5, 0.5, 0.1], atol=1e-12)
    assert path.known_in_advance  # the run's feasibility check still sees the spline
    (tmp_path / "plain.csv").write_text("t,x,y\n0,0,0\n3,0.5,0.5\n")
    assert isinstance(load_path_file(tmp_path / "plain.csv", START), SplinePath)  # no orientation columns: as before


def test_orientations_turn_the_hands_start_unless_the_frame_is_the_world(tmp_path):
    """frame "start" (the default, and CSV): R_d = exp([r]x) R_0, so r = 0 holds the hand's start rotation R_0; frame
    "world": R_d = exp([r]x)."""
    import json

    import pinocchio as pin

    start = pin.exp3(np.array([0.3, -0.2, 1.1]))
    turn = np.array([0.0, 0.0, 0.5])
    for frame, expected_first, expected_last in (
        ("start", start, pin.exp3(turn) @ start),
        ("world", np.eye(3), pin.exp3(turn)),
    ):
        file = tmp_path / f"{frame}.json"
        file.write_text(json.dumps({"waypoints": [[0, 0, 0], [0.2, 0, 0]], "times_s": [0, 2], "frame": frame,
                                    "orientations": [[0, 0, 0], turn.tolist()]}))  # fmt: skip
        path = load_path_file(file, [0.0, 0.0, 0.0], start_rotation=start)
        np.testing.assert_allclose(path.sample(0.0).orientation.rotation, expected_first, atol=1e-12)
        np.testing.assert_allclose(path.sample(2.0).orientation.rotation, expected_last, atol=1e-12)
    csv = tmp_path / "turns.csv"
    csv.write_text("t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n2,0.2,0,0,0,0,0.5\n")
    path = load_path_file(csv, [0.0, 0.0, 0.0], start_rotation=start)
    np.testing.assert_allclose(path.sample(2.0).orientation.rotation, pin.exp3(turn) @ start, atol=1e-12)
