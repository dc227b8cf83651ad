"""Exported animations opened from disk in headless Chromium (Debian's /usr/bin/chromium, driven by Playwright).

Checks the scene the MeshCat viewer builds, the platform pose at the last and
a middle frame, the binary meshes, that nothing is fetched from the network,
that the rendered picture shows the robot, that the legend matches the lines
and shows the time, that the camera keeps the robot and its arm in view, and that a run's hand and target frames
follow the logged poses and show over the robot's meshes.
"""

from __future__ import annotations

import base64
import dataclasses
import importlib.util
import io
import re
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from mobman.core.orientation import OrientationTask
from mobman.description import robots
from mobman.description.loader import load_urdf
from mobman.pose_paths import FixedOrientation, PosePath
from mobman.sim.simulation import simulate
from mobman.studies.scenarios import named_spec
from mobman.viz.animation import export_html, export_run_html, frame_indices
from mobman.viz.geometry import visual_model
from tests.conftest import drive_curve

CHROMIUM = Path("/usr/bin/chromium")
if not CHROMIUM.exists():
    pytest.skip(f"{CHROMIUM} is absent (apt-get install chromium)", allow_module_level=True)
if importlib.util.find_spec("playwright") is None:
    pytest.skip("the playwright Python package is absent (pip install playwright)", allow_module_level=True)

from PIL import Image  # noqa: E402
from playwright.sync_api import sync_playwright  # noqa: E402

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 960, "height": 640}
TOLERANCE_M = 1e-3
#: Share of the picture that must change when the robot and its paths are hidden.
MIN_ROBOT_PIXEL_FRACTION = 0.01
_Y_AXIS_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')
_CHASSIS_VISUAL = '<geometry><box size="2.0 1.3 0.2"/></geometry>\n      <material name="chassis_grey"/>'

_JS_TREE = """() => {
  const out = {};
  const walk = (node, path) => {
    for (const [name, child] of Object.entries(node.children)) {
      out[path + "/" + name] = child.object.type;
      walk(child, path + "/" + name);
    }
  };
  walk(viewer.scene_tree, "");
  return out;
}"""
_JS_LOADED = """([actions, objects]) => {
  if (window.viewer === undefined || viewer.animator.actions.length !== actions) return false;
  const root = viewer.scene_tree.children["meshcat"];
  if (root === undefined) return false;
  let count = 0;
  const walk = (node) => {
    for (const [name, child] of Object.entries(node.children)) {
      if (name === "<object>" && child.object.type !== "Group") count++;
      walk(child);
    }
  };
  walk(root);
  return count === objects;
}"""
_JS_WORLD = """(path) => {
  let node = viewer.scene_tree;
  for (const name of path) {
    node = node.children[name];
    if (node === undefined) return null;
  }
  viewer.scene.updateMatrixWorld(true);
  return [viewer.scene.matrixWorld.toArray(), node.object.matrixWorld.toArray()];
}"""
_JS_SEEK = """(t) => {
  const a = viewer.animator;
  if (!a.actions[0].isRunning()) a.play();  // enable the actions (once finished they are not)
  a.pause();  // the page plays the animation on opening: stop it where we seek
  a.seek(t);
  return a.duration;
}"""
_JS_BOXES = """(paths) => paths.map((path) => {
  let node = viewer.scene_tree;
  for (const name of path) node = node.children[name];
  const g = node.object.geometry;
  g.computeBoundingBox();
  const corners = g.index === null ? g.attributes.position.count : g.index.count;
  return [g.attributes.position.count, corners, g.boundingBox.min.toArray(), g.boundingBox.max.toArray()];
})"""
_JS_PIXEL = """(path) => {
  let node = viewer.scene_tree;
  for (const name of path) node = node.children[name];
  viewer.scene.updateMatrixWorld(true);
  viewer.camera.updateMatrixWorld(true);
  const p = node.object.getWorldPosition(viewer.camera.position.clone()).project(viewer.camera);
  return [(p.x + 1) / 2 * window.innerWidth, (1 - p.y) / 2 * window.innerHeight];
}"""
_JS_COLOURS = """(path) => {
  let node = viewer.scene_tree;
  for (const name of path) node = node.children[name];
  const m = node.object.material;
  return (Array.isArray(m) ? m : [m]).map((x) => x.color.getHexString());
}"""
_JS_NEXT_FRAMES = "() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))"
_JS_LEGEND = """() => [...document.querySelectorAll("#mobman-legend .mobman-entry")].map((row) => [
  [...row.querySelectorAll(".mobman-swatch")].map((s) => s.dataset.colour), row.textContent])"""
_JS_CAMERA = """() => [
  viewer.animator.actions.some((a) => a.getRoot() === viewer.camera),
  viewer.controls.target.toArray(),
  viewer.camera.fov,
  JSON.parse(document.getElementById("mobman-camera").textContent),
]"""
_JS_SHOW = """([arm, rest]) => {  // show or hide TIAGo's arm (the arm_* joints' nodes) and everything else drawn
  const meshcat = viewer.scene_tree.children["meshcat"];
  for (const [name, node] of Object.entries(meshcat.children["robot"].children)) {
    node.object.visible = name.startsWith("arm_") ? arm : rest;
  }
  if (meshcat.children["paths"] !== undefined) meshcat.children["paths"].object.visible = rest;
  viewer.set_dirty();
}"""
#: Extra animation actions of every page: the camera, the point it looks at and the clock.
CAMERA_ACTIONS = 3
#: Share of the arm's pixels that the rest of the robot must leave in sight (seen from its side, 0.84 to
#: 0.97 of them are; a fixed camera sees TIAGo's arm from behind its torso as the platform turns, 0.17).
MIN_ARM_IN_SIGHT = 0.75


def set_object_count(page: str) -> int:
    """Number of set-object commands embedded in a page: each becomes one loaded ``<object>`` node."""
    count = 0
    for b64 in _COMMAND.findall(page):
        count += umsgpack.unpackb(base64.b64decode(b64))["type"] == "set_object"
    return count


class Viewer:
    """One exported page open in the browser, with what it requested and what went wrong."""

    def __init__(self, browser, path: Path, actions: int):
        self.page = browser.new_page(viewport=VIEWPORT)
        self.requests: list[str] = []
        self.errors: list[str] = []
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.goto(path.as_uri())
        objects = set_object_count(path.read_text(encoding="utf-8"))
        self.page.wait_for_function(_JS_LOADED, arg=[actions, objects], timeout=30_000)

    def world(self, *names: str) -> np.ndarray:
        """World transform (z up) of the scene node /meshcat/robot/<names...>."""
        got = self.page.evaluate(_JS_WORLD, ["meshcat", "robot", *names])
        assert got is not None, f"no scene node robot/{'/'.join(names)}"
        scene, node = (np.array(m).reshape(4, 4).T for m in got)
        return np.linalg.solve(scene, node)

    def seek(self, time_s: float) -> float:
        """Show the animation at ``time_s`` [s of playback]; returns the animation's duration [s]."""
        return float(self.page.evaluate(_JS_SEEK, time_s))

    def screenshot(self) -> np.ndarray:
        self.page.evaluate(_JS_NEXT_FRAMES)
        return np.asarray(Image.open(io.BytesIO(self.page.screenshot())).convert("RGB"), dtype=np.int16)

    def pixel(self, *names: str) -> tuple[float, float]:
        """Where the origin of the scene node /meshcat/robot/<names...> is drawn [px from the top left]."""
        u, v = self.page.evaluate(_JS_PIXEL, ["meshcat", "robot", *names])
        return float(u), float(v)


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    robot = robots.paper_robot()
    t, q, ee = drive_curve(robot)
    traces = {"end_effector": ee, "reference_point": np.c_[q[:, :2], np.zeros(len(t))]}
    path = export_html(
        robot, t, q, tmp_path_factory.mktemp("anim") / "paper.html", desired_path=ee + [0, 0, 0.05], traces=traces
    )
    return robot, t, q, path


@pytest.fixture(scope="module")
def paper_view(browser, paper_run):
    robot, _, _, path = paper_run
    view = Viewer(browser, path, actions=5 + CAMERA_ACTIONS)
    yield view
    view.page.close()


def _platform_pose(q_row: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    c, s = q_row[2], q_row[3]
    pose[:2, :2] = [[c, -s], [s, c]]
    pose[:2, 3] = q_row[:2]
    return pose


def test_scene_tree_holds_the_robot_links_and_the_paths(paper_run, paper_view):
    robot, _, _, _ = paper_run
    tree = paper_view.page.evaluate(_JS_TREE)
    model, geom = robot.model, visual_model(robot)
    for go in geom.geometryObjects:
        node = f"/meshcat/robot/{model.names[go.parentJoint]}/{model.frames[go.parentFrame].name}/{go.name}/<object>"
        assert tree.get(node) == "Mesh", node
    urdf_links = {
        link.get("name") for link in ET.fromstring(robot.urdf_xml).iter("link") if link.find("visual") is not None
    }
    shown_links = {
        p.split("/")[4]
        for p in tree
        if p.startswith("/meshcat/robot/") and p.count("/") == 4 and not p.endswith("platform_outline")
    }
    assert shown_links == urdf_links and len(urdf_links) == 11
    assert tree["/meshcat/robot/root_joint/platform_outline/<object>"] == "LineLoop"
    assert tree["/meshcat/paths/desired_path/<object>"] == "Line"
    assert tree["/meshcat/paths/traces/end_effector/<object>"] == "Line"
    assert tree["/meshcat/paths/traces/reference_point/<object>"] == "Line"
    assert tree["/Grid/<object>"] == "GridHelper"


def test_last_frame_puts_the_platform_where_the_trajectory_ends(paper_run, paper_view):
    robot, t, q, _ = paper_run
    duration = paper_view.seek(1e9)  # clamped to the end
    assert duration == pytest.approx(t[-1] - t[0], abs=1e-5)
    platform = paper_view.world("root_joint")
    expected = _platform_pose(q[-1])
    np.testing.assert_allclose(platform[:3, 3], expected[:3, 3], atol=TOLERANCE_M)
    np.testing.assert_allclose(platform[:3, :3], expected[:3, :3], atol=1e-4)

    model, data = robot.model, robot.model.createData()
    geom = visual_model(robot)
    geom_data = geom.createData()
    pin.framesForwardKinematics(model, data, q[-1])
    pin.updateGeometryPlacements(model, data, geom, geom_data)
    ee_link = paper_view.world("arm_joint2", "end_effector_link")
    np.testing.assert_allclose(ee_link[:3, 3], data.oMf[robot.end_effector_frame_id].translation, atol=TOLERANCE_M)
    chassis = paper_view.world("root_joint", "chassis_link", "chassis_link_0")  # a box: no MeshCat axis change
    oMg = geom_data.oMg[geom.getGeometryId("chassis_link_0")].homogeneous
    np.testing.assert_allclose(chassis, oMg, atol=TOLERANCE_M)
    wheel = paper_view.world("wheel_left_joint", "wheel_left_link", "wheel_left_link_0")  # a cylinder: y -> z
    oMg = geom_data.oMg[geom.getGeometryId("wheel_left_link_0")].homogeneous
    np.testing.assert_allclose(wheel @ np.linalg.inv(_Y_AXIS_TO_Z), oMg, atol=TOLERANCE_M)


def test_a_middle_frame_shows_the_configuration_logged_at_its_time(paper_run, paper_view):
    _, t, q, _ = paper_run
    i = frame_indices(t)[150]
    paper_view.seek(t[i] - t[0])
    np.testing.assert_allclose(paper_view.world("root_joint"), _platform_pose(q[i]), atol=TOLERANCE_M)
    paper_view.seek(0.0)
    np.testing.assert_allclose(paper_view.world("root_joint"), _platform_pose(q[0]), atol=TOLERANCE_M)


def test_the_picture_shows_the_robot(paper_view):
    paper_view.seek(0.0)
    shown = paper_view.screenshot()
    paper_view.page.evaluate(
        "() => { viewer.scene_tree.children['meshcat'].object.visible = false; viewer.set_dirty(); }"
    )
    try:
        background = paper_view.screenshot()
    finally:
        paper_view.page.evaluate(
            "() => { viewer.scene_tree.children['meshcat'].object.visible = true; viewer.set_dirty(); }"
        )
    assert shown.shape == (VIEWPORT["height"], VIEWPORT["width"], 3)
    changed = np.abs(shown - background).max(axis=2) > 30
    fraction = float(changed.mean())
    assert fraction > MIN_ROBOT_PIXEL_FRACTION, f"only {fraction:.2%} of the pixels show the robot and paths"
    # and the robot is where the camera sees the chassis centre: most pixels around it changed
    u, v = (
        int(round(c))
        for c in paper_view.page.evaluate(
            _JS_PIXEL, ["meshcat", "robot", "root_joint", "chassis_link", "chassis_link_0"]
        )
    )
    assert 20 <= u < VIEWPORT["width"] - 20 and 20 <= v < VIEWPORT["height"] - 20, (u, v)
    assert changed[v - 15 : v + 16, u - 15 : u + 16].mean() > 0.8


def test_the_animation_plays_when_the_page_opens(browser, paper_run):
    """Nobody has to find the play button: the platform moves on its own after the page loads (the
    curve drives it 0.5 m/s forward, so 1 s of playback moves it by far more than the tolerance)."""
    robot, t, q, path = paper_run
    view = Viewer(browser, path, actions=5 + CAMERA_ACTIONS)
    try:
        assert view.page.evaluate("() => viewer.animator.playing")
        start = view.world("root_joint")[:2, 3]
        view.page.wait_for_timeout(1000)
        moved = np.linalg.norm(view.world("root_joint")[:2, 3] - start)
        assert moved > 0.1, f"the platform moved {moved:.3f} m in 1 s of playback"
    finally:
        view.page.close()


def test_nothing_is_fetched_from_the_network_and_nothing_fails(paper_run, paper_view):
    _, _, _, path = paper_run
    assert paper_view.requests and paper_view.requests[0] == path.as_uri()
    assert all(u.startswith(("file://", "data:")) for u in paper_view.requests), [
        u for u in paper_view.requests if not u.startswith(("file://", "data:"))
    ]
    assert paper_view.errors == []


def binary_stl_triangles(path: Path) -> int | None:
    """Triangle count of a binary STL file, None for ASCII STL."""
    data = path.read_bytes()
    (count,) = struct.unpack("<I", data[80:84])
    return count if len(data) == 84 + 50 * count else None


def test_tiago_stl_meshes_arrive_intact(browser, tmp_path):
    tiago = robots.tiago()
    t, q, _ = drive_curve(tiago, duration_s=1.0, rate_hz=100.0)
    path = export_html(tiago, t, q, tmp_path / "tiago.html")
    view = Viewer(browser, path, actions=tiago.model.njoints - 1 + CAMERA_ACTIONS)
    try:
        model, geom = tiago.model, visual_model(tiago)
        meshes = [go for go in geom.geometryObjects if go.meshPath.lower().endswith(".stl")]
        paths = [
            ["meshcat", "robot", model.names[go.parentJoint], model.frames[go.parentFrame].name, go.name, "<object>"]
            for go in meshes
        ]
        for go, (vertices, corners, lo, hi) in zip(meshes, view.page.evaluate(_JS_BOXES, paths), strict=True):
            triangles = binary_stl_triangles(Path(go.meshPath))
            if triangles is not None:
                assert corners == 3 * triangles and vertices < corners, go.name  # indexed: shared corners once
            go.geometry.computeLocalAABB()
            np.testing.assert_allclose(lo, go.geometry.aabb_local.min_, atol=1e-4, err_msg=go.name)
            np.testing.assert_allclose(hi, go.geometry.aabb_local.max_, atol=1e-4, err_msg=go.name)
        assert view.errors == []
    finally:
        view.page.close()


def test_collada_meshes_arrive_with_their_own_materials(browser, tmp_path):
    dae = robots.example_robot_data_dir() / "panda_description/meshes/visual/hand.dae"
    xml = (robots.urdf_directory() / robots.PAPER_ROBOT_URDF).read_text(encoding="utf-8")
    assert _CHASSIS_VISUAL in xml
    robot = load_urdf(
        xml.replace(_CHASSIS_VISUAL, f'<geometry><mesh filename="{dae}"/></geometry>', 1),
        wheel_joints=("wheel_right_joint", "wheel_left_joint"),
        arm_joints=("arm_joint1", "arm_joint2"),
        end_effector_frame="end_effector_link",
        package_dirs=[str(dae.parent)],
        name="collada robot",
    )
    t = np.linspace(0.0, 0.5, 51)
    q = np.array([robot.configuration(robot.neutral_coordinates(x=ti)) for ti in t])
    view = Viewer(browser, export_html(robot, t, q, tmp_path / "dae.html"), actions=5 + CAMERA_ACTIONS)
    try:
        node = ["meshcat", "robot", "root_joint", "chassis_link", "chassis_link_0", "<object>"]
        ((vertices, _, lo, hi),) = view.page.evaluate(_JS_BOXES, [node])
        geom = visual_model(robot)
        shape = geom.geometryObjects[geom.getGeometryId("chassis_link_0")].geometry
        shape.computeLocalAABB()
        assert vertices > 100
        np.testing.assert_allclose(lo, shape.aabb_local.min_, atol=1e-4)
        np.testing.assert_allclose(hi, shape.aabb_local.max_, atol=1e-4)
        materials = view.page.evaluate(_JS_COLOURS, node)
        assert len(set(materials)) >= 2  # the hand's own white and black, not one URDF colour
        assert view.errors == []
    finally:
        view.page.close()


def test_the_legend_shows_each_line_in_its_colour_and_the_time_shown(paper_run, paper_view):
    rows = paper_view.page.evaluate(_JS_LEGEND)
    lines = [
        ["meshcat", "paths", "desired_path", "<object>"],
        ["meshcat", "paths", "traces", "end_effector", "<object>"],
        ["meshcat", "paths", "traces", "reference_point", "<object>"],
        ["meshcat", "robot", "root_joint", "platform_outline", "<object>"],
    ]
    assert len(rows) == len(lines) + 1  # and MeshCat's world axes
    for (swatches, label), path in zip(rows, lines, strict=False):
        assert swatches == [f"#{c}" for c in paper_view.page.evaluate(_JS_COLOURS, path)], label
    _, t, _, _ = paper_run
    for shown in (0.0, 4.2, t[-1] - t[0]):
        paper_view.seek(shown)
        paper_view.page.evaluate(_JS_NEXT_FRAMES)
        assert paper_view.page.inner_text("#mobman-time") == f"t = {shown:.2f} s"


@pytest.fixture(scope="module")
def tiago_run(browser, tmp_path_factory):
    tiago = robots.tiago()
    t, q, ee = drive_curve(tiago)  # 5 m forward while turning by 2 rad
    path = export_html(tiago, t, q, tmp_path_factory.mktemp("anim") / "tiago.html", traces={"ee": ee})
    view = Viewer(browser, path, actions=tiago.model.njoints - 1 + CAMERA_ACTIONS)
    yield tiago, t, view
    view.page.close()


def _picture(view: Viewer, arm: bool, rest: bool) -> np.ndarray:
    """The picture with TIAGo's arm and everything else drawn shown or hidden; all is shown again after."""
    view.page.evaluate(_JS_SHOW, [arm, rest])
    try:
        return view.screenshot()
    finally:
        view.page.evaluate(_JS_SHOW, [True, True])


def _arm_pixels(view: Viewer) -> tuple[int, int]:
    """Pixels of the arm in sight in the whole picture, and pixels of the arm drawn alone."""

    def changed(a: np.ndarray, b: np.ndarray) -> int:
        return int((np.abs(a - b).max(axis=2) > 30).sum())

    in_sight = changed(_picture(view, True, True), _picture(view, False, True))
    return in_sight, changed(_picture(view, True, False), _picture(view, False, False))


def test_the_camera_keeps_tiago_and_its_arm_in_view(tiago_run):
    tiago, t, view = tiago_run
    view.seek(0.0)
    view.page.evaluate(_JS_NEXT_FRAMES)
    animated, target, fov, settings = view.page.evaluate(_JS_CAMERA)
    assert animated and fov == settings["fov_deg"] == 75.0  # the camera is animated, with MeshCat's lens
    # the orbit controls aim where the page says the first frame does (three.js frame: y up)
    np.testing.assert_allclose(target, np.array(settings["target"])[[0, 2, 1]] * [1, 1, -1], atol=1e-5)
    for time_s in (0.0, 3.0, 6.0, 9.0):
        view.seek(time_s)
        for link in (("root_joint",), ("arm_7_joint",)):  # the platform and the wrist
            u, v = view.pixel(*link)
            assert 0.1 * VIEWPORT["width"] < u < 0.9 * VIEWPORT["width"], (time_s, link, u)
            assert 0.1 * VIEWPORT["height"] < v < 0.9 * VIEWPORT["height"], (time_s, link, v)
        in_sight, arm = _arm_pixels(view)
        assert arm > 2000 and in_sight > MIN_ARM_IN_SIGHT * arm, f"at {time_s} s {in_sight} of the arm's {arm} px show"
    assert view.errors == []


_JS_RODS = """(visible) => {  // show or hide the tool axes of the hand's and the target's frames
  for (const frame of ["hand_frame", "target_frame"]) {
    viewer.scene_tree.find(["meshcat", "frames", frame, "tool_axis"]).object.visible = visible;
  }
  viewer.set_dirty();
}"""


def _world(view: Viewer, *names: str) -> np.ndarray:
    """World transform (z up) of the scene node /meshcat/<names...>."""
    scene, node = (np.array(m).reshape(4, 4).T for m in view.page.evaluate(_JS_WORLD, ["meshcat", *names]))
    return np.linalg.solve(scene, node)


def test_the_hand_and_target_frames_play_with_the_robot(browser, tmp_path):
    """A TIAGo run holding its hand's -x axis up: the triads and tool axes load, follow the logged poses, show
    over the robot's meshes and match the legend, with no errors."""
    spec = named_spec("tiago", "circle", "full", duration_s=1.0, limits="urdf", backend="python")
    hand_up = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])  # R_d (-1, 0, 0) = (0, 0, 1)
    law = dataclasses.replace(spec.law, orientation=OrientationTask("axis", (-1.0, 0.0, 0.0)))
    result = simulate(dataclasses.replace(spec, path=PosePath(spec.path, FixedOrientation(hand_up)), law=law))
    path = export_run_html(result, tmp_path / "held.html")
    view = Viewer(browser, path, actions=result.robot.model.njoints - 1 + CAMERA_ACTIONS + 2)
    try:
        tree = view.page.evaluate(_JS_TREE)
        for frame in ("hand_frame", "target_frame"):
            assert tree[f"/meshcat/frames/{frame}/triad/<object>"] == "LineSegments"
            assert tree[f"/meshcat/frames/{frame}/tool_axis/<object>"] == "Mesh"
        log, t = result.log, result.t
        a = np.array([-1.0, 0.0, 0.0])
        for k in (0, len(t) // 2, len(t) - 1):
            view.seek(t[k] - t[0])  # a logged sample shown as a frame
            for frame, position, rotation in (
                ("hand_frame", "ee", "ee_rotation"),
                ("target_frame", "ee_des", "ee_rotation_des"),
            ):
                pose = _world(view, "frames", frame)
                np.testing.assert_allclose(pose[:3, 3], log[position][k], atol=TOLERANCE_M)
                np.testing.assert_allclose(pose[:3, :3], log[rotation][k], atol=1e-4)
                rod = _world(view, "frames", frame, "tool_axis")
                np.testing.assert_allclose(rod[:3, 1], log[rotation][k] @ a, atol=1e-4)  # R a, R_d a
        # at the start the hand's axis is 19 deg from its target: two rods, both inside TIAGo's wrist, where they
        # would be hidden (0 px) were they drawn behind the meshes they are in
        view.seek(0.0)
        shown = view.screenshot()
        view.page.evaluate(_JS_RODS, False)
        try:
            hidden = view.screenshot()
        finally:
            view.page.evaluate(_JS_RODS, True)
        changed = int((np.abs(shown - hidden).max(axis=2) > 30).sum())
        assert changed > 40, f"hiding the tool axes changes {changed} px"  # 91 px at the first frame
        rows = {label: swatches for swatches, label in view.page.evaluate(_JS_LEGEND)}
        assert rows["hand frame (x, y, z)"] == ["#ff0000", "#00ff00", "#0000ff"]
        for frame, label in (("hand_frame", "tool axis of the hand"), ("target_frame", "target of the tool axis")):
            colours = view.page.evaluate(_JS_COLOURS, ["meshcat", "frames", frame, "tool_axis", "<object>"])
            assert rows[label] == [f"#{c}" for c in colours], label
        assert all(u.startswith(("file://", "data:")) for u in view.requests)
        assert view.errors == []
    finally:
        view.page.close()
