"""Obstacles in a run: recorded and checked at the start (mobman.sim.full_loop, mobman.studies.scenarios),
measured (mobman.sim.metrics.clearance_check), passed on the command line (mobman.cli) and drawn
(mobman.viz.figures, mobman.viz.scene)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mobman.cli import main
from mobman.description.obstacles import BoxObstacle, CylinderObstacle, World
from mobman.errors import InputError
from mobman.sim.metrics import clearance_check
from mobman.sim.record import RunInfo
from mobman.sim.results import SimulationResult
from mobman.studies.scenarios import run_named, whole_body_setup
from mobman.viz import figures
from mobman.viz.animation import animation_html, export_run_html
from tests.test_animation import set_objects, transforms

#: The paper robot's footprint in P [m] (docs/obstacles.md): x in [-0.70, 1.30], y in [-0.79, 0.79].
_X0, _X1, _Y1 = -0.70, 1.30, 0.79
_FAR = World((CylinderObstacle((50.0, 50.0), 0.1, 0.4),))


def _record(path: Path) -> RunInfo:
    """The run record the command line saved at ``path``."""
    return RunInfo.from_json(path.read_text(encoding="utf-8"), str(path))


def _short_run(world: World | None, avoidance: bool = False) -> SimulationResult:
    return run_named(
        "paper", "line", "full", duration_s=0.6, control_rate_hz=500.0, speed_m_s=0.5, world=world, avoidance=avoidance
    )


@pytest.fixture(scope="module")
def far_run() -> SimulationResult:
    return _short_run(_FAR)


def _rectangle_circle(x: float, y: float, heading: float, centre: tuple[float, float], radius: float) -> float:
    """Closed form: signed distance [m] of the paper footprint at the pose (x, y, heading) to a disk apart from it."""
    c, s = np.cos(heading), np.sin(heading)
    dx, dy = centre[0] - x, centre[1] - y
    px, py = c * dx + s * dy, -s * dx + c * dy  # the centre in P
    gx = max(0.0, abs(px - 0.5 * (_X0 + _X1)) - 0.5 * (_X1 - _X0))
    gy = max(0.0, abs(py) - _Y1)
    return float(np.hypot(gx, gy)) - radius


# --------------------------------------------------------------------------- build_full_mode / run_named


def test_a_far_obstacle_is_recorded_and_leaves_the_log_bit_for_bit(far_run):
    plain = _short_run(None)
    assert set(plain.log) == set(far_run.log)
    for key, value in plain.log.items():
        assert np.array_equal(value, far_run.log[key]), key
    assert far_run.info.world == _FAR and far_run.world == _FAR
    assert far_run.info.world_start_margin_m == 0.0
    assert far_run.info.avoidance is False and far_run.info.clearance is None
    assert plain.info.world is None and plain.world is None


def test_avoiding_a_far_obstacle_gives_the_unconstrained_run(far_run):
    """With avoidance the law goes through the QP's row check each period; nothing binds (no limits, the obstacle
    beyond the influence distance, the planar arm's self pairs apart), so u* is returned as it is."""
    avoiding = _short_run(_FAR, avoidance=True)
    for key, value in far_run.log.items():
        assert np.array_equal(value, avoiding.log[key]), key
    assert not avoiding["limited"].any() and not avoiding["clearance_rows"].any()
    assert avoiding.info.clearance.margin_m == 0.05


@pytest.mark.parametrize("gap, refused", [(0.01, False), (-0.01, True)])
def test_the_start_check_refuses_an_obstacle_on_the_footprint_naming_it(gap, refused):
    box = BoxObstacle((_X1 + 0.1 + gap, 0.0), (0.2, 0.2), 0.5)  # ahead of the chassis' front edge by gap
    world = World((_FAR.obstacles[0], box))
    if refused:
        with pytest.raises(InputError, match=r"^obstacle 1 \(box at .*start pose"):
            _short_run(world)
    else:
        assert isinstance(_short_run(world).info.world.obstacles[1], BoxObstacle)


def test_run_named_refuses_a_world_in_paper_mode():
    with pytest.raises(InputError, match="full mode only"):
        run_named("paper", "line", "paper", duration_s=0.1, world=_FAR)


# --------------------------------------------------------------------------- clearance_check


def _straight_result(n: int = 401) -> SimulationResult:
    """The paper robot driving straight along +X from x = -2 m to x = 2 m in 4 s, heading 0, arm preferred."""
    setup = whole_body_setup("paper")
    robot = setup.robot
    t = np.linspace(0.0, 4.0, n)
    coords = np.array([robot.neutral_coordinates(x=-2.0 + ti, arm=setup.preferred.arm_q) for ti in t])
    q = np.array([robot.configuration(c) for c in coords])
    v = np.zeros((n, robot.nv))
    v[:, 0] = 1.0
    return SimulationResult({"t": t, "coords": coords, "q": q, "v": v}, robot=robot)


@pytest.mark.parametrize("every", [1, 7, 40])
def test_platform_clearance_driving_straight_past_a_cylinder_is_the_closed_form(every):
    res = _straight_result()
    centre, radius = (0.5, -1.0), 0.1
    check = clearance_check(res, World((CylinderObstacle(centre, radius, 0.4),)), every=every)
    rows = sorted(set(range(0, len(res.t), every)) | {len(res.t) - 1})
    closed = [_rectangle_circle(*res["coords"][k, :3], centre, radius) for k in rows]
    assert check.samples == len(rows)
    assert check.platform_m == pytest.approx(min(closed), abs=1e-12)
    # beside the chassis the distance is the lateral gap, 1.0 - 0.79 - 0.1 = 0.11 m; the sampling can miss the
    # minimum by at most the distance driven between two checked samples (1 m/s)
    assert check.platform_m == pytest.approx(1.0 - _Y1 - radius, abs=1e-12 + 1.0 * every * 0.01)
    assert 1.2 - 1e-9 <= check.platform_t_s <= 3.2 + 1e-9  # the cylinder beside the chassis: -2 + t + x in range


def test_pairs_beyond_the_influence_count_as_the_influence():
    res = _straight_result(41)
    check = clearance_check(res, World((CylinderObstacle((0.5, -1.2), 0.1, 0.4),)), influence_m=0.3)
    assert (check.platform_m, check.platform_t_s) == (0.3, None)  # 1.2 - 0.79 - 0.1 = 0.31 m > 0.3 m
    assert check.line().startswith("clearance: platform >= 0.3 m, arm ")
    with pytest.raises(InputError, match="every"):
        clearance_check(res, _FAR, every=0)


def test_clearance_check_of_a_run_is_the_closed_form_at_the_logged_poses():
    centre, radius = (1.0, 1.2), 0.1  # 0.31 m from the footprint at the start, then nearer as the platform turns
    res = run_named(
        "paper", "line", "full", duration_s=2.0, control_rate_hz=500.0, speed_m_s=0.5,
        world=World((CylinderObstacle(centre, radius, 0.4),)), avoidance=False,
    )  # fmt: skip
    check = clearance_check(res, World((CylinderObstacle(centre, radius, 0.4),)), every=5)
    rows = sorted(set(range(0, len(res.t), 5)) | {len(res.t) - 1})
    closed = np.array([_rectangle_circle(*res["coords"][k, :3], centre, radius) for k in rows])
    assert 0.0 < closed.min() < 0.05  # near but apart (where the closed form holds)
    assert check.platform_m == pytest.approx(closed.min(), abs=1e-9)
    assert check.platform_t_s == pytest.approx(res.t[rows[int(np.argmin(closed))]])
    assert check.self_t_s is not None and 0.0 < check.self_m <= 0.3


# --------------------------------------------------------------------------- CLI


def test_cli_refuses_a_malformed_world_before_any_work(tmp_path, capsys):
    bad = tmp_path / "world.json"
    bad.write_text('{"obstacles": [{"type": "cylinder", "center": [0, 1], "radius": -1, "height": 1}]}')
    assert main(["run", "--robot", "paper", "--obstacles", str(bad), "--out", str(tmp_path / "out")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "obstacle 0 field 'radius'" in err
    assert not (tmp_path / "out").exists()


def test_cli_run_with_obstacles_prints_the_clearances_and_records_the_world(tmp_path, capsys):
    world = tmp_path / "world.json"
    world.write_text(json.dumps(_FAR.as_metadata()))
    args = ["run", "--robot", "paper", "--path", "line", "--duration", "0.4", "--rate", "500", "--no-html"]
    assert main([*args, "--quiet", "--obstacles", str(world), "--out", str(tmp_path)]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("clearance: platform >= 0.3 m, arm >= 0.3 m, self ")
    info = _record(tmp_path / "paper_line_full.json")
    assert info.world == _FAR
    assert info.avoidance is True and info.clearance.margin_m == 0.05
    assert main([*args, "--quiet", "--obstacles", str(world), "--clearance-margin", "0.1", "--out", str(tmp_path),
                 "--overwrite"]) == 0  # fmt: skip
    assert _record(tmp_path / "paper_line_full.json").clearance.margin_m == 0.1
    assert main([*args, "--quiet", "--obstacles", str(world), "--no-avoidance", "--out", str(tmp_path),
                 "--overwrite"]) == 0  # fmt: skip
    info = _record(tmp_path / "paper_line_full.json")
    assert info.avoidance is False and info.clearance is None and info.world == _FAR


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--no-avoidance"], "apply with --obstacles"),
        (["--OBST", "--limits", "urdf", "--limit-handling", "clip"], "needs --limit-handling qp"),
        (["--OBST", "--no-avoidance", "--clearance-margin", "0.1"], "--clearance-margin applies"),
        (["--OBST", "--clearance-margin", "-0.1"], "--clearance-margin must be >= 0"),
    ],
)
def test_cli_refuses_conflicting_avoidance_flags_before_any_work(tmp_path, capsys, extra, message):
    world = tmp_path / "world.json"
    world.write_text(json.dumps(_FAR.as_metadata()))
    extra = [str(world) if x == "--OBST" else x for x in extra]
    extra = ["--obstacles", *extra] if str(world) in extra else extra
    assert main(["run", "--robot", "paper", "--no-html", *extra, "--out", str(tmp_path / "out")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and message in err
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- figures and animation


def test_plot_run_paths_draws_the_obstacles(far_run, tmp_path, monkeypatch):
    drawn = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: drawn.append(fig) or path)
    world = World((CylinderObstacle((1.0, 2.0), 0.25, 0.4), BoxObstacle((3.0, 1.0), (0.4, 0.2), 0.8, np.pi / 2)))
    res = SimulationResult(far_run.log, dataclasses.replace(far_run.info, world=world), far_run.robot)
    figures.plot_run_paths(res, tmp_path / "paths.png")
    ax = drawn[0].axes[0]
    circle, box = ax.patches
    assert circle.center == (1.0, 2.0) and circle.radius == 0.25
    corners = np.sort(np.round(box.get_xy()[:4], 12), axis=0)  # yaw 90 deg: 0.2 wide along X, 0.4 along Y
    np.testing.assert_allclose(corners, [[2.9, 0.8], [2.9, 0.8], [3.1, 1.2], [3.1, 1.2]], atol=1e-12)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels.count("obstacle") == 1


def test_the_animation_shows_the_obstacles_as_grey_solids_of_their_height(far_run, tmp_path):
    world = World((CylinderObstacle((1.0, 2.0), 0.25, 0.4), BoxObstacle((3.0, 1.0), (0.4, 0.2), 0.8, 0.3)))
    page = animation_html(far_run.robot, far_run.t, far_run["q"], obstacles=world.obstacles)
    objects, poses = set_objects(page), transforms(page)
    cylinder = objects["/meshcat/obstacles/obstacle_0"]["geometries"][0]
    box = objects["/meshcat/obstacles/obstacle_1"]["geometries"][0]
    assert (cylinder["type"], cylinder["height"], cylinder["radiusTop"]) == ("CylinderGeometry", 0.4, 0.25)
    assert (box["type"], box["width"], box["height"], box["depth"]) == ("BoxGeometry", 0.4, 0.2, 0.8)
    np.testing.assert_allclose(poses["/meshcat/obstacles/obstacle_0"][:3, 3], [1.0, 2.0, 0.2])
    np.testing.assert_allclose(poses["/meshcat/obstacles/obstacle_1"][:2, 0], [np.cos(0.3), np.sin(0.3)])
    assert ">obstacle<" in page
    exported = export_run_html(far_run, tmp_path / "run.html").read_text()
    assert "/meshcat/obstacles/obstacle_0" in set_objects(exported)
    assert "/meshcat/obstacles/obstacle_0" not in set_objects(animation_html(far_run.robot, far_run.t, far_run["q"]))


def test_cli_run_says_how_often_prs_target_was_moved(tmp_path, capsys):
    """TIAGo's end effector starts 0.98 m from this cylinder and comes within the detour's 0.936 m after about
    0.15 s: the limit line gives the share of samples with Pr's target moved."""
    world = tmp_path / "world.json"
    world.write_text(json.dumps(World((CylinderObstacle((0.626, 1.0), 0.1, 0.4),)).as_metadata()))
    args = ["run", "--robot", "tiago", "--path", "circle", "--limits", "urdf", "--duration", "0.5", "--no-html"]
    assert main([*args, "--quiet", "--obstacles", str(world), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Pr's target moved round the obstacles in" in out
    share = float(out.split("Pr's target moved round the obstacles in ")[1].split(" %")[0])
    assert 50.0 < share < 100.0
