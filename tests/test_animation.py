"""MeshCat HTML animations: contents, decimation, legend, camera, the hand's and target's frames, binary meshes,
self-containment, errors, sizes, server clean-up (no browser)."""

from __future__ import annotations

import base64
import dataclasses
import html
import json
import math
import os
import re
import struct
import warnings
from pathlib import Path

import collada
import meshcat
import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from mobman.core.orientation import OrientationTask
from mobman.description import robots
from mobman.description.loader import load_urdf
from mobman.errors import InputError, MobmanError, ModelError
from mobman.pose_paths import FixedOrientation, PosePath
from mobman.sim.record import RunLabel
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import simulate
from mobman.studies.scenarios import named_spec
from mobman.viz import animation, html_export
from mobman.viz.animation import (
    DESIRED_PATH_COLOUR,
    MAX_LINE_POINTS,
    OUTLINE_COLOUR,
    TRACE_LABELS,
    animation_html,
    export_html,
    frame_indices,
    notebook_display,
    run_animation_inputs,
    trace_colours,
)
from mobman.viz.geometry import visual_model
from mobman.viz.hand_frames import (
    TARGET_TOOL_AXIS_COLOUR,
    TOOL_AXIS_COLOUR,
    TOOL_AXIS_LENGTH_M,
    TOOL_AXIS_RADIUS_M,
    TRIAD_LENGTH_M,
    HandFrames,
)
from mobman.viz.scene import CAMERA_FOV_DEG
from mobman.viz.tracks import rotation_matrices
from tests.conftest import drive_curve

_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')
_CHASSIS_VISUAL = '<geometry><box size="2.0 1.3 0.2"/></geometry>\n      <material name="chassis_grey"/>'
_CAMERA = "/Cameras/default/rotated/<object>"
_CLOCK = "/meshcat/clock"
_CAMERA_TARGET = "/meshcat/camera_target"
_ROBOT_JOINTS = {
    f"/meshcat/robot/{n}" for n in ("root_joint", "arm_joint1", "arm_joint2", "wheel_left_joint", "wheel_right_joint")
}
_ASPECT = 960 / 640  # [1] width / height of the window the projections assume (the browser test's viewport)


# --------------------------------------------------------------------------- helpers


def commands(page: str) -> list[dict]:
    """The MeshCat commands embedded in a static page, decoded."""
    return [umsgpack.unpackb(base64.b64decode(b64)) for b64 in _COMMAND.findall(page)]


def set_objects(page: str) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for cmd in commands(page):
        if cmd["type"] == "set_object":
            assert cmd["path"] not in out, f"{cmd['path']} sent twice"
            out[cmd["path"]] = cmd["object"]
    return out


def transforms(page: str) -> dict[str, np.ndarray]:
    return {
        cmd["path"]: np.array(cmd["matrix"]).reshape(4, 4).T for cmd in commands(page) if cmd["type"] == "set_transform"
    }


def the_animation(page: str) -> dict[str, dict]:
    anims = [cmd for cmd in commands(page) if cmd["type"] == "set_animation"]
    assert len(anims) == 1
    assert anims[0]["options"]["play"] is True and anims[0]["options"]["repetitions"] == 1
    return {a["path"]: a["clip"] for a in anims[0]["animations"]}


def line_points(obj: dict) -> np.ndarray:
    attr = obj["geometries"][0]["data"]["attributes"]["position"]
    assert attr["itemSize"] == 3 and attr["type"] == "Float32Array"
    return np.frombuffer(attr["array"].data, dtype=np.float32).reshape(-1, 3)


_TYPED = {"Float32Array": "<f4", "Int16Array": "<i2", "Uint16Array": "<u2", "Uint32Array": "<u4"}


def mesh_arrays(obj: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, list[dict]]:
    """Positions (V, 3), triangles (T, 3), normals (V, 3) or None, and groups of a binary mesh object."""
    geometry = obj["geometries"][0]
    assert geometry["type"] == "BufferGeometry"
    data = geometry["data"]

    def array(attr: dict) -> np.ndarray:
        return np.frombuffer(attr["array"].data, dtype=_TYPED[attr["type"]])

    positions = array(data["attributes"]["position"]).reshape(-1, 3)
    faces = array(data["index"]).reshape(-1, 3).astype(np.int64)
    normal = data["attributes"].get("normal")
    normals = None
    if normal is not None:
        assert normal["type"] == "Int16Array" and normal["normalized"] is True
        normals = array(normal).reshape(-1, 3) / 32767.0
    return positions, faces, normals, data["groups"]


def legend(page: str) -> list[tuple[list[str], str]]:
    """(swatch colours '#rrggbb', label) of each legend row."""
    box = re.search(r'<div id="mobman-legend".*?</div></div>', page, re.DOTALL)
    assert box is not None
    rows = re.findall(r'<div class="mobman-entry">(.*?)</div>', box.group(0))
    return [
        (re.findall(r'data-colour="(#[0-9a-f]{6})"', row), html.unescape(re.sub(r"<[^>]*>", "", row))) for row in rows
    ]


def camera(page: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Key times (K,) [s], camera positions (K, 3) and the points it looks at (K, 3) [m, world] of a page."""
    found = re.search(r'<script id="mobman-camera" type="application/json">(.*?)</script>', page)
    assert found is not None
    settings = json.loads(found.group(1))
    assert settings["fov_deg"] == CAMERA_FOV_DEG == 75.0  # MeshCat's default camera
    clips = the_animation(page)
    (track,) = clips[_CAMERA]["tracks"]
    (aim,) = clips[_CAMERA_TARGET]["tracks"]
    assert track["name"] == aim["name"] == ".position"
    three = np.array([k["value"] for k in track["keys"]])  # three.js frame: world (x, y, z) is (x, z, -y)
    positions = np.column_stack([three[:, 0], -three[:, 2], three[:, 1]])
    targets = np.array([k["value"] for k in aim["keys"]])  # a node under /meshcat: world frame
    np.testing.assert_allclose(settings["position"], positions[0], atol=1e-5)
    np.testing.assert_allclose(settings["target"], targets[0], atol=1e-5)
    times = np.array([k["time"] for k in track["keys"]])
    np.testing.assert_array_equal(times, [k["time"] for k in aim["keys"]])
    return times, positions, targets


def project(points: np.ndarray, eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Normalised device coordinates (P, 2) of world points (P, 3) [m] seen by MeshCat's camera (75 deg vertical
    field of view, z up) at ``eye`` looking at ``target``, in a window :data:`_ASPECT` wide; inside is |x|, |y| <= 1."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - eye
    depth = rel @ forward
    assert np.all(depth > 0.0), "a point is behind the camera"
    scale = math.tan(math.radians(CAMERA_FOV_DEG) / 2.0) * depth
    return np.column_stack([rel @ right / (scale * _ASPECT), rel @ up / scale])


def assert_colour(value: int, rgb: tuple[float, float, float]) -> None:
    """``value`` (0xRRGGBB) is ``rgb`` (0..1 each) to within one step of 1/255."""
    got = ((value >> 16) & 255, (value >> 8) & 255, value & 255)
    assert all(abs(g - 255.0 * c) <= 1.0 for g, c in zip(got, rgb, strict=True)), (hex(value), rgb)


_CHASSIS_GREY = (0.62, 0.65, 0.70)


def meshcat_server_children() -> list[int]:
    """Pids of this process's children that are MeshCat servers or unreaped zombies."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if int(ppid) == os.getpid() and (b"meshcat.servers.zmqserver" in cmdline or state == "Z"):
            found.append(int(entry.name))
    return found


def binary_stl(path: Path) -> None:
    """A tetrahedron, 0.2 m, as binary STL."""
    v = np.array([[0, 0, 0], [0.2, 0, 0], [0, 0.2, 0], [0, 0, 0.2]], dtype=np.float32)
    tris = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    body = b"".join(struct.pack("<3f", 0, 0, 0) + v[list(t)].tobytes() + b"\0\0" for t in tris)
    path.write_bytes(b"mobman test".ljust(80, b" ") + struct.pack("<I", len(tris)) + body)


def paper_with_chassis_mesh(mesh: Path, *, material: bool = True):
    xml = (robots.urdf_directory() / robots.PAPER_ROBOT_URDF).read_text(encoding="utf-8")
    assert _CHASSIS_VISUAL in xml
    visual = f'<geometry><mesh filename="{mesh}" scale="2 1 1"/></geometry>'
    if material:
        visual += '\n      <material name="chassis_grey"/>'
    return load_urdf(
        xml.replace(_CHASSIS_VISUAL, visual, 1),
        wheel_joints=("wheel_right_joint", "wheel_left_joint"),
        arm_joints=("arm_joint1", "arm_joint2"),
        end_effector_frame="end_effector_link",
        package_dirs=[str(mesh.parent)],  # absolute mesh paths must lie inside a package root
        name="mesh robot",
    )


@pytest.fixture(scope="module")
def paper():
    return robots.paper_robot()


@pytest.fixture(scope="module")
def run(paper):
    return drive_curve(paper)


@pytest.fixture(scope="module")
def tiago():
    return robots.tiago()


@pytest.fixture(scope="module")
def tiago_run(tiago):
    return drive_curve(tiago)


@pytest.fixture(scope="module")
def tiago_page(tiago, tiago_run):
    t, q, ee = tiago_run
    return animation_html(tiago, t, q, desired_path=ee, traces={"end_effector": ee})


@pytest.fixture(scope="module")
def paper_page(paper, run):
    t, q, ee = run
    traces = {"end_effector": ee, "reference_point": np.c_[q[:, :2], np.zeros(len(t))], "pc": ee * 0.5}
    return animation_html(paper, t, q, desired_path=ee + [0.0, 0.0, 0.05], traces=traces)


# --------------------------------------------------------------------------- files and self-containment
def test_export_writes_a_small_self_contained_page(paper, run, tmp_path):
    t, q, ee = run
    out = export_html(paper, t, q, str(tmp_path / "run.html"), desired_path=ee, traces={"end_effector": ee})
    assert out == tmp_path / "run.html" and out.is_file()
    size = out.stat().st_size
    assert 0.8e6 < size < 5e6, size  # MeshCat's viewer (~0.85 MB) plus the scene; the limit is 5 MB
    page = out.read_text(encoding="utf-8")
    assert page.lstrip().startswith("<!DOCTYPE html>")
    assert "new MeshCat.Viewer" in page and "<title>paper robot: mobman animation</title>" in page
    # nothing is loaded from elsewhere: no external scripts, styles, frames or images ...
    assert not re.search(r"<(script|link|img|iframe)[^>]*\s(src|href)\s*=", page, re.IGNORECASE)
    assert not re.search(r"@import|url\(\s*['\"]?\s*(https?:)?//", page, re.IGNORECASE)
    # ... every literal fetch is of an embedded data: URL ...
    literal_fetches = re.findall(r"fetch\(\s*[\"']([^\"']*)", page)
    assert len(literal_fetches) > 20 and all(u.startswith("data:") for u in literal_fetches)
    # ... and the only absolute URL in the page is an XML namespace name, which browsers never fetch
    assert set(re.findall(r"https?://[^\s\"'<>()]*", page)) <= {"http://www.w3.org/1999/xhtml"}


def test_export_replaces_an_existing_file_and_accepts_str_and_path(paper, tmp_path):
    t, q, _ = drive_curve(paper, duration_s=1.0, rate_hz=100.0)
    target = tmp_path / "again.html"
    target.write_text("old", encoding="utf-8")
    assert export_html(paper, t, q, target).read_text(encoding="utf-8").count("new MeshCat.Viewer") == 1


def test_the_same_run_exports_byte_identical_pages(paper, tmp_path):
    """Object, geometry and material ids come from the scene paths, not from MeshCat's clock-based
    ids, so regenerated files (and notebooks) change only when the run does."""
    t, q, ee = drive_curve(paper, duration_s=1.0, rate_hz=100.0)
    pages = [export_html(paper, t, q, tmp_path / f"run{k}.html", traces={"ee": ee}).read_bytes() for k in (0, 1)]
    assert pages[0] == pages[1]
    objects = [c for c in commands(pages[0].decode()) if c["type"] == "set_object"]
    uuids = [c["object"]["object"]["uuid"] for c in objects]
    assert len(set(uuids)) == len(uuids) > 3  # distinct per scene node


def test_notebook_display_is_an_iframe_with_the_page_as_srcdoc(paper):
    t, q, _ = drive_curve(paper, duration_s=1.0, rate_hz=100.0)
    shown = notebook_display(paper, t, q, height_px=300, fps=10.0)
    text = shown.data
    assert "height: 300px" in text
    srcdoc = re.fullmatch(r'(?s)<div[^>]*><iframe srcdoc="([^"]*)"[^>]*></iframe></div>', text)
    assert srcdoc is not None
    page = html.unescape(srcdoc.group(1))
    assert "new MeshCat.Viewer" in page
    assert len(the_animation(page)["/meshcat/robot/root_joint"]["tracks"][0]["keys"]) == 11
    with pytest.raises(InputError, match="height_px"):
        notebook_display(paper, t, q, height_px=0)


# --------------------------------------------------------------------------- decimation and animation data
def test_frame_indices_decimate_a_1khz_log_to_30_fps():
    t = np.linspace(0.0, 10.0, 10001)
    idx = frame_indices(t)
    assert len(idx) == 301
    assert idx[0] == 0 and idx[-1] == 10000
    np.testing.assert_allclose(t[idx], np.arange(301) / 30.0, atol=0.5e-3)  # nearest sample, 1 ms apart
    assert len(frame_indices(t, fps=10.0)) == 101


def test_frame_indices_keep_the_last_sample_and_never_repeat_one():
    t = np.linspace(0.0, 1.01, 1011)  # 1.01 s is not a multiple of 1/30 s
    idx = frame_indices(t, 30.0)
    assert idx[-1] == 1010 and len(idx) == 32
    coarse = np.arange(0.0, 2.05, 0.1)  # 10 Hz log, 30 fps asked: every sample once
    np.testing.assert_array_equal(frame_indices(coarse, 30.0), np.arange(len(coarse)))
    irregular = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.001, 0.05, 300)])
    idx = frame_indices(irregular, 25.0)
    assert np.all(np.diff(idx) > 0) and idx[-1] == len(irregular) - 1


def test_animation_tracks_hold_one_key_per_frame_at_the_sample_times(paper, run, paper_page):
    t, q, _ = run
    clips = the_animation(paper_page)
    assert set(clips) == _ROBOT_JOINTS | {_CAMERA, _CAMERA_TARGET, _CLOCK}
    idx = frame_indices(t)
    root = clips["/meshcat/robot/root_joint"]
    assert root["fps"] == 1.0  # key times are simulated seconds, played at speed 1
    tracks = {tr["name"]: tr for tr in root["tracks"]}
    assert set(tracks) == {".position", ".quaternion"}
    for tr in tracks.values():
        assert len(tr["keys"]) == 301
        np.testing.assert_allclose([k["time"] for k in tr["keys"]], t[idx] - t[0], atol=1e-12)
    positions = np.array([k["value"] for k in tracks[".position"]["keys"]])
    np.testing.assert_allclose(positions[:, :2], q[idx, :2], atol=1e-12)
    np.testing.assert_allclose(positions[:, 2], 0.0, atol=1e-12)
    quats = np.array([k["value"] for k in tracks[".quaternion"]["keys"]])  # (x, y, z, w)
    heading = np.arctan2(q[idx, 3], q[idx, 2])
    np.testing.assert_allclose(2.0 * np.arctan2(quats[:, 2], quats[:, 3]), np.unwrap(heading), atol=1e-9)
    assert np.all(np.sum(quats[1:] * quats[:-1], axis=1) > 0.0)  # no sign flips between keys


def test_speed_sets_the_clip_rate(paper):
    t, q, _ = drive_curve(paper, duration_s=2.0, rate_hz=200.0)
    clips = the_animation(animation_html(paper, t, q, speed=2.5, fps=20.0))
    for clip in clips.values():
        assert clip["fps"] == 2.5  # three.js divides key times by fps: 2 s of motion play in 0.8 s
        assert len(clip["tracks"][0]["keys"]) == 41


# --------------------------------------------------------------------------- scene contents
def test_each_geometry_is_sent_once_and_only_transforms_are_animated(paper, paper_page):
    objects = set_objects(paper_page)
    geom = visual_model(paper)
    model = paper.model
    expected = {
        f"/meshcat/robot/{model.names[go.parentJoint]}/{model.frames[go.parentFrame].name}/{go.name}"
        for go in geom.geometryObjects
    }
    robot_objects = {p for p in objects if p.startswith("/meshcat/robot/") and not p.endswith("platform_outline")}
    assert robot_objects == expected and len(expected) == geom.ngeoms == 17
    assert set(the_animation(paper_page)).isdisjoint(objects)
    assert len(objects) == geom.ngeoms + 1 + 1 + 3  # geometries, outline, desired path, three traces


def test_primitives_have_their_urdf_size_colour_and_axis(paper, paper_page):
    objects = set_objects(paper_page)
    chassis = objects["/meshcat/robot/root_joint/chassis_link/chassis_link_0"]
    box = chassis["geometries"][0]
    assert box["type"] == "BoxGeometry" and (box["width"], box["height"], box["depth"]) == (2.0, 1.3, 0.2)
    assert_colour(chassis["materials"][0]["color"], _CHASSIS_GREY)  # URDF rgba 0.62 0.65 0.70 1
    wheel_path = "/meshcat/robot/wheel_right_joint/wheel_right_link/wheel_right_link_0"
    wheel = objects[wheel_path]["geometries"][0]
    assert wheel["type"] == "CylinderGeometry" and wheel["radiusTop"] == pytest.approx(0.15)
    assert wheel["height"] == pytest.approx(0.08)
    # MeshCat cylinders run along their y axis: the node must turn it onto the URDF cylinder's z axis,
    # which the URDF (rpy = pi/2 about x) turns onto -y of the wheel joint: the axle
    node = transforms(paper_page)[wheel_path]
    np.testing.assert_allclose(node[:3, 1], [0.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(node[:3, 3], 0.0, atol=1e-12)
    assert (
        objects["/meshcat/robot/arm_joint2/end_effector_link/end_effector_link_0"]["geometries"][0]["type"]
        == "SphereGeometry"
    )


def test_platform_outline_is_the_chassis_rectangle_on_the_root_joint(paper, run):
    t, q, _ = run
    page = animation_html(paper, t[:200], q[:200])
    outline = set_objects(page)["/meshcat/robot/root_joint/platform_outline"]
    assert outline["object"]["type"] == "LineLoop"
    assert outline["materials"][0]["color"] == OUTLINE_COLOUR
    pts = line_points(outline)
    # chassis box 2.0 x 1.3 m centred 0.3 m ahead of the axle; casters and arm base lie inside it
    np.testing.assert_allclose(pts[:, :2], [[-0.7, -0.65], [1.3, -0.65], [1.3, 0.65], [-0.7, 0.65]], atol=1e-6)
    assert np.all(pts[:, 2] > 0.0)
    without = set_objects(animation_html(paper, t[:200], q[:200], platform_outline=False))
    assert not any(p.endswith("platform_outline") for p in without)


def test_platform_outline_falls_back_to_the_wheel_track(paper, run, monkeypatch):
    t, q, _ = run
    geom = visual_model(paper)
    for name in [go.name for go in geom.geometryObjects if go.parentJoint == 1]:
        geom.removeGeometryObject(name)
    assert geom.ngeoms > 0 and all(go.parentJoint != 1 for go in geom.geometryObjects)
    monkeypatch.setattr(animation, "visual_model", lambda robot: geom)
    pts = line_points(set_objects(animation_html(paper, t[:50], q[:50]))["/meshcat/robot/root_joint/platform_outline"])
    d = paper.drive
    x0 = d.axle_midpoint_m[0]
    np.testing.assert_allclose(pts[:, 0].min(), x0 - d.wheel_radius_m, atol=1e-6)
    np.testing.assert_allclose(pts[:, 1].max(), d.half_track_m, atol=1e-6)


def test_paths_and_traces_are_lines_in_distinct_colours(run, paper_page):
    t, q, ee = run
    objects = set_objects(paper_page)
    desired = objects["/meshcat/paths/desired_path"]
    names = ("end_effector", "reference_point", "pc")
    lines = [objects[f"/meshcat/paths/traces/{n}"] for n in names]
    colours = [o["materials"][0]["color"] for o in [desired, *lines]]
    assert colours[0] == DESIRED_PATH_COLOUR and len(set(colours)) == 4
    assert all(o["object"]["type"] == "Line" for o in [desired, *lines])
    pts = line_points(lines[0])
    assert len(pts) <= MAX_LINE_POINTS + 1
    np.testing.assert_allclose(pts[0], ee[0], atol=1e-6)
    np.testing.assert_allclose(pts[-1], ee[-1], atol=1e-6)
    np.testing.assert_allclose(line_points(desired)[-1], ee[-1] + [0, 0, 0.05], atol=1e-6)


def test_trace_colours_stay_distinct_beyond_the_palette():
    for n in (1, 5, 9, 10, 25):
        assert len(set(trace_colours(n))) == n
    assert DESIRED_PATH_COLOUR not in trace_colours(9)


# --------------------------------------------------------------------------- legend, title, clock and camera
def test_the_legend_names_every_line_in_the_colour_it_is_drawn_in(paper_page):
    objects = set_objects(paper_page)
    drawn = [
        ("desired end-effector path", objects["/meshcat/paths/desired_path"]),
        (f"{TRACE_LABELS['end_effector']} (trace)", objects["/meshcat/paths/traces/end_effector"]),
        (f"{TRACE_LABELS['reference_point']} (trace)", objects["/meshcat/paths/traces/reference_point"]),
        (f"{TRACE_LABELS['pc']} (trace)", objects["/meshcat/paths/traces/pc"]),
        ("platform footprint (moves with the platform)", objects["/meshcat/robot/root_joint/platform_outline"]),
    ]
    rows = legend(paper_page)
    assert len(rows) == len(drawn) + 1
    for (swatches, label), (expected, obj) in zip(rows, drawn, strict=False):
        assert label == expected
        assert swatches == [f"#{obj['materials'][0]['color']:06x}"], label  # the colour the line is drawn in
    assert rows[-1] == (["#ff0000", "#00ff00", "#0000ff"], "world axes at the origin (x, y, z)")
    assert TRACE_LABELS["ee"] == "end effector" and TRACE_LABELS["pr"].startswith("Pr,")


def test_the_legend_shows_the_title_the_duration_and_the_time_shown(paper):
    t, q, _ = drive_curve(paper, duration_s=2.0, rate_hz=100.0)
    page = animation_html(paper, t, q, fps=10.0, title="paper robot, line <path>")
    assert "<title>paper robot, line &lt;path&gt;: mobman animation</title>" in page
    title = re.search(r'<div id="mobman-title"[^>]*>(.*?)</div>', page).group(1)
    assert title == "paper robot, line &lt;path&gt;"
    assert '2 s of motion; <span id="mobman-time">t = 0.00 s</span>' in page
    assert re.search(r'<div id="mobman-title"[^>]*>paper robot</div>', animation_html(paper, t, q, fps=10.0))
    # the time shown is the x of an animated node: simulated seconds at every key
    (clock,) = the_animation(page)[_CLOCK]["tracks"]
    times = np.array([k["time"] for k in clock["keys"]])
    np.testing.assert_allclose(times, t[frame_indices(t, 10.0)] - t[0], atol=1e-12)
    np.testing.assert_allclose([k["value"] for k in clock["keys"]], np.c_[times, np.zeros((len(times), 2))])


def test_a_run_is_titled_with_its_robot_and_path(paper, paper_record):
    t, q, ee = drive_curve(paper, duration_s=0.5, rate_hz=100.0)
    log = {"t": t, "q": q, "ee": ee, "pr": q[:, :2], "pc": q[:, :2], "ee_des": ee[:, :2]}

    def inputs(**label):
        info = dataclasses.replace(paper_record, label=RunLabel(**label))
        return run_animation_inputs(SimulationResult(log=log, info=info, robot=paper))

    titled = inputs(title="paper robot, line path, full mode", path="line")
    assert titled["title"] == "paper robot, line path, full mode"
    assert inputs(title="case i: path along +Y")["title"] == "paper robot: case i: path along +Y"
    assert inputs()["title"] == "paper robot"
    labels = [label for _, label in legend(animation_html(**titled))]
    assert labels[:4] == [
        "desired end-effector path",
        "Pr, the platform's reference point (trace)",
        "end effector (trace)",
        "Pc, the platform's mass centre (trace)",
    ]


def test_the_camera_follows_the_robot_and_keeps_it_in_view(tiago, tiago_run, tiago_page):
    t, q, ee = tiago_run
    times, eyes, targets = camera(tiago_page)
    idx = frame_indices(t)
    np.testing.assert_allclose(times, t[idx] - t[0], atol=1e-12)  # one camera key per frame
    joints = {
        path: np.array([k["value"] for k in clip["tracks"][0]["keys"]])
        for path, clip in the_animation(tiago_page).items()
        if path.startswith("/meshcat/robot/")
    }
    head_top = joints["/meshcat/robot/torso_lift_joint"] + [0.0, 0.0, 0.22]  # [m] the head hangs on the torso
    spans = []
    for k in range(len(idx)):
        robot_points = np.vstack([j[k] for j in joints.values()] + [ee[idx[k]], head_top[k]])
        ndc = project(robot_points, eyes[k], targets[k])
        assert np.all(np.abs(ndc) < 0.8), (t[idx[k]], np.abs(ndc).max(axis=0))  # inside, with a margin
        spans.append(np.ptp(ndc[:, 1]))
    # and close: TIAGo (1.3 m tall, 1.1 m across with its arm out) from under 3.5 m, never shorter than a
    # thirteenth of the window's height (foot to head seen from 35 deg above)
    assert np.linalg.norm(eyes - targets, axis=1).max() < 3.5 and min(spans) > 0.15, min(spans)
    # the robot drives 5 m: the camera goes along, looking between the platform and the end effector
    np.testing.assert_allclose(targets[:, :2], 0.5 * (q[idx, :2] + ee[idx, :2]), atol=0.1)
    assert np.linalg.norm(eyes[-1] - eyes[0]) > 3.0


def test_the_camera_sees_the_arm_from_its_own_side(tiago_run, tiago_page):
    """The camera turns with the arm: from the platform, it is never more than 80 deg away from the end
    effector's direction (a fixed camera sees TIAGo's arm from behind the torso as the platform turns)."""
    t, q, ee = tiago_run
    _, eyes, _ = camera(tiago_page)
    idx = frame_indices(t)
    to_camera = eyes[:, :2] - q[idx, :2]
    to_arm = ee[idx, :2] - q[idx, :2]
    cosine = np.sum(to_camera * to_arm, axis=1) / np.linalg.norm(to_camera, axis=1) / np.linalg.norm(to_arm, axis=1)
    assert np.degrees(np.arccos(cosine)).max() < 80.0
    heading = np.unwrap(np.arctan2(q[idx, 3], q[idx, 2]))
    azimuth = np.unwrap(np.arctan2(to_camera[:, 1], to_camera[:, 0]))
    assert abs((azimuth[-1] - azimuth[0]) - (heading[-1] - heading[0])) < 0.5  # it turned with the robot (2 rad)


def test_the_camera_frames_a_standing_robot_from_above_the_horizon(paper):
    t = np.linspace(0.0, 1.0, 101)
    q = np.tile(paper.configuration(paper.neutral_coordinates()), (len(t), 1))
    _, eyes, targets = camera(animation_html(paper, t, q))
    np.testing.assert_allclose(
        eyes, eyes[0].reshape(1, 3).repeat(len(eyes), 0), atol=1e-9
    )  # nothing moves, nor does it
    np.testing.assert_allclose(targets, targets[0].reshape(1, 3).repeat(len(targets), 0), atol=1e-9)
    view = eyes[0] - targets[0]
    assert math.degrees(math.asin(view[2] / np.linalg.norm(view))) == pytest.approx(35.0)
    # the end effector straight ahead, on neither side: the camera stands at the robot's front right
    assert view[0] > 0.0 and view[1] < 0.0


# --------------------------------------------------------------------------- the hand's frame and its target
_HAND = "/meshcat/frames/hand_frame"
_TARGET = "/meshcat/frames/target_frame"
_FRAME_OBJECTS = {f"{node}/{part}" for node in (_HAND, _TARGET) for part in ("triad", "tool_axis")}
#: A target rotation R_d with R_d (-1, 0, 0) = (0, 0, 1): TIAGo's hand axis -x, held pointing up.
_HAND_UP = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


@pytest.fixture(scope="module")
def held_hand():
    """A 1 s TIAGo run on the circle holding the hand's -x axis up (an axis task), and its page."""
    spec = named_spec("tiago", "circle", "full", duration_s=1.0, limits="urdf", backend="python")
    law = dataclasses.replace(spec.law, orientation=OrientationTask("axis", (-1.0, 0.0, 0.0)))
    result = simulate(dataclasses.replace(spec, path=PosePath(spec.path, FixedOrientation(_HAND_UP)), law=law))
    return result, animation_html(**run_animation_inputs(result))


def _frame_track(clips: dict, path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Key times (K,), positions (K, 3) and rotation matrices (K, 3, 3) of an animated node."""
    tracks = {tr["name"]: tr for tr in clips[path]["tracks"]}
    assert set(tracks) == {".position", ".quaternion"}
    times = np.array([k["time"] for k in tracks[".position"]["keys"]])
    np.testing.assert_array_equal(times, [k["time"] for k in tracks[".quaternion"]["keys"]])
    positions = np.array([k["value"] for k in tracks[".position"]["keys"]])
    quats = np.array([k["value"] for k in tracks[".quaternion"]["keys"]])
    assert np.all(np.sum(quats[1:] * quats[:-1], axis=1) > 0.0)  # no sign flips between keys
    return times, positions, rotation_matrices(quats)


def test_the_hand_and_target_frames_move_with_the_logged_poses(held_hand):
    result, page = held_hand
    log, t = result.log, result.t
    idx = frame_indices(t)
    assert len(idx) == 31
    clips = the_animation(page)
    nodes = transforms(page)
    for path, position, rotation in ((_HAND, "ee", "ee_rotation"), (_TARGET, "ee_des", "ee_rotation_des")):
        times, positions, rotations = _frame_track(clips, path)
        assert len(times) == len(idx) and clips[path]["fps"] == 1.0
        np.testing.assert_allclose(times, t[idx] - t[0], atol=1e-12)  # the robot's key times
        np.testing.assert_allclose(positions, log[position][idx], atol=1e-12)
        np.testing.assert_allclose(rotations, log[rotation][idx], atol=1e-12)
        np.testing.assert_allclose(nodes[path][:3, :3], log[rotation][0], atol=1e-12)  # the first pose until it plays
        np.testing.assert_allclose(nodes[path][:3, 3], log[position][0], atol=1e-12)
    # the hand's frame is where Pinocchio puts the end effector
    robot = result.rebuilt_robot()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, log["q"][idx[15]])
    np.testing.assert_allclose(log["ee_rotation"][idx[15]], data.oMf[robot.end_effector_frame_id].rotation, atol=1e-9)
    # the target sits at the target position, not at the hand
    assert np.linalg.norm(log["ee"][idx[3]] - log["ee_des"][idx[3]]) > 1e-3


def test_an_axis_task_draws_its_tool_axis_in_both_frames(held_hand):
    result, page = held_hand
    objects = set_objects(page)
    assert _FRAME_OBJECTS <= set(objects)
    nodes = transforms(page)
    a = np.array(result.info.orientation.tool_axis)
    np.testing.assert_array_equal(a, [-1.0, 0.0, 0.0])
    for frame, rotation in ((_HAND, "ee_rotation"), (_TARGET, "ee_rotation_des")):
        rod = objects[f"{frame}/tool_axis"]
        cylinder = rod["geometries"][0]
        assert cylinder["type"] == "CylinderGeometry"
        assert cylinder["height"] == pytest.approx(TOOL_AXIS_LENGTH_M) == pytest.approx(0.12)
        assert cylinder["radiusTop"] == pytest.approx(TOOL_AXIS_RADIUS_M)
        placement = nodes[f"{frame}/tool_axis"]
        np.testing.assert_allclose(placement[:3, 1], a, atol=1e-12)  # MeshCat's cylinder axis (y) along a
        np.testing.assert_allclose(placement[:3, 3], 0.06 * a, atol=1e-12)  # from the frame's origin
        np.testing.assert_allclose(np.linalg.det(placement[:3, :3]), 1.0, atol=1e-12)
        # in the world: R a for the hand, R_d a for the target
        _, _, rotations = _frame_track(the_animation(page), frame)
        np.testing.assert_allclose(
            rotations @ placement[:3, 1], result.log[rotation][frame_indices(result.t)] @ a, atol=1e-12
        )
    hand, target = objects[f"{_HAND}/tool_axis"]["materials"][0], objects[f"{_TARGET}/tool_axis"]["materials"][0]
    assert hand["color"] == TOOL_AXIS_COLOUR and hand["opacity"] == 1.0
    assert target["color"] == TARGET_TOOL_AXIS_COLOUR and target["opacity"] < 1.0  # fainter
    # the target is up (R_d a = z); the hand ends the run on it
    np.testing.assert_allclose(_HAND_UP @ a, [0.0, 0.0, 1.0])
    assert result.log["orientation_error_rad"][-1] < 0.01


def _triad_segments(obj: dict) -> tuple[np.ndarray, np.ndarray]:
    """Segments (S, 2, 3) [m] and their colours (S, 3) of a triad."""
    attributes = obj["geometries"][0]["data"]["attributes"]
    points = line_points(obj).reshape(-1, 2, 3)
    colours = np.frombuffer(attributes["color"]["array"].data, dtype=np.float32).reshape(-1, 2, 3)
    np.testing.assert_array_equal(colours[:, 0], colours[:, 1])  # one colour per segment
    return points, colours[:, 0]


def test_the_triads_are_rgb_axes_the_targets_dashed_drawn_over_the_robot(held_hand):
    _, page = held_hand
    objects = set_objects(page)
    rgb = np.eye(3)
    for frame, dashes in ((_HAND, 1), (_TARGET, 4)):
        triad = objects[f"{frame}/triad"]
        assert triad["object"]["type"] == "LineSegments"
        material = triad["materials"][0]
        assert material["vertexColors"] and material["depthTest"] is False and material["depthWrite"] is False
        segments, colours = _triad_segments(triad)
        assert len(segments) == 3 * dashes
        for axis in range(3):
            along = segments[colours[:, axis] == 1.0]
            assert len(along) == dashes
            np.testing.assert_allclose(colours[colours[:, axis] == 1.0], rgb[axis][None].repeat(dashes, 0))
            np.testing.assert_allclose(np.delete(along, axis, axis=2), 0.0)  # along its own axis
            ends = np.sort(along[:, :, axis].ravel())
            assert ends[0] == 0.0 and ends[-1] == pytest.approx(TRIAD_LENGTH_M) == pytest.approx(0.08)
            drawn = float(np.sum(np.abs(along[:, 1, axis] - along[:, 0, axis])))
            assert drawn == pytest.approx(TRIAD_LENGTH_M if dashes == 1 else 4.0 / 7.0 * TRIAD_LENGTH_M, abs=1e-7)


def test_the_legend_names_the_frames_and_the_tool_axis_in_their_colours(held_hand):
    _, page = held_hand
    objects = set_objects(page)
    rows = legend(page)
    rgb = ["#ff0000", "#00ff00", "#0000ff"]
    assert (rgb, "hand frame (x, y, z)") in rows
    assert (rgb, "target frame at the target position (x, y, z; dashed)") in rows
    rod = "#{:06x}"
    assert ([rod.format(objects[f"{_HAND}/tool_axis"]["materials"][0]["color"])], "tool axis of the hand") in rows
    target_rod = rod.format(objects[f"{_TARGET}/tool_axis"]["materials"][0]["color"])
    assert ([target_rod], "target of the tool axis") in rows
    assert "border-top: 3px dashed #ff0000" in page  # the target's swatches are dashed
    assert rows[-2][1] == "platform footprint (moves with the platform)"  # the outline stays last but the world axes


def test_a_full_task_draws_both_triads_without_a_tool_axis(held_hand):
    result, page = held_hand
    full = dataclasses.replace(result, info=dataclasses.replace(result.info, orientation=OrientationTask("full")))
    inputs = run_animation_inputs(full)
    assert inputs["hand_frames"].tool_axis is None
    objects = set(set_objects(animation_html(**inputs, fps=5.0)))
    assert {f"{_HAND}/triad", f"{_TARGET}/triad"} <= objects
    assert not any(p.endswith("tool_axis") for p in objects)


def test_a_run_without_an_orientation_task_draws_no_frames(held_hand):
    result, page = held_hand
    columns = ("ee_rotation", "ee_rotation_des", "orientation_error_rad")
    log = {k: v for k, v in result.log.items() if k not in columns}
    free = SimulationResult(log=log, info=dataclasses.replace(result.info, orientation=None), robot=result.robot)
    inputs = run_animation_inputs(free)
    assert inputs["hand_frames"] is None
    plain = animation_html(**inputs)
    assert set(set_objects(page)) - set(set_objects(plain)) == _FRAME_OBJECTS
    assert set(set_objects(plain)) <= set(set_objects(page))
    assert set(the_animation(page)) - set(the_animation(plain)) == {_HAND, _TARGET}
    assert not any("frames" in p for p in set_objects(plain))
    frame_rows = {"hand frame", "target frame", "tool axis", "target of the tool axis"}
    assert [row for row in legend(page) if not row[1].startswith(tuple(frame_rows))] == legend(plain)
    inputs.pop("hand_frames")
    assert animation_html(**inputs) == plain  # as before orientation tasks existed


# --------------------------------------------------------------------------- meshes
_CHASSIS = "/meshcat/robot/root_joint/chassis_link/chassis_link_0"
_VISUAL_MESHES = robots.example_robot_data_dir()


def ascii_stl(path: Path) -> None:
    """The tetrahedron of :func:`binary_stl`, as ASCII STL."""
    v = np.array([[0, 0, 0], [0.2, 0, 0], [0, 0.2, 0], [0, 0, 0.2]])
    facets = "".join(
        "facet normal 0 0 0\nouter loop\n"
        + "".join(f"vertex {x} {y} {z}\n" for x, y, z in v[list(t)])
        + "endloop\nendfacet\n"
        for t in [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    )
    path.write_text(f"solid tetra\n{facets}endsolid tetra\n", encoding="ascii")


def collada_primitives(path: Path) -> list:
    """The triangle primitives of a Collada file, placed by pycollada."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PendingDeprecationWarning)  # pycollada's numpy.matrix
        document = collada.Collada(str(path))
        return [
            p
            for g in document.scene.objects("geometry")
            for p in g.primitives()
            if not isinstance(p, collada.lineset.BoundLineSet)
        ]


def collada_triangles(path: Path) -> list[np.ndarray]:
    """Corner positions (T, 3, 3) [m] of each triangle primitive of a Collada file, as pycollada places them."""
    return [np.asarray(p.vertex)[np.asarray(p.vertex_index)] for p in collada_primitives(path)]


def test_stl_meshes_are_sent_as_binary_indexed_triangles(tmp_path):
    v = np.array([[0, 0, 0], [0.2, 0, 0], [0, 0.2, 0], [0, 0, 0.2]], dtype=np.float32)
    triangles = v[[(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]]
    for writer in (binary_stl, ascii_stl):
        stl = tmp_path / f"{writer.__name__}.stl"
        writer(stl)
        chassis = set_objects(_short_page(paper_with_chassis_mesh(stl)))[_CHASSIS]
        positions, faces, normals, groups = mesh_arrays(chassis)
        assert chassis["geometries"][0]["data"]["index"]["type"] == "Uint16Array"
        assert len(positions) == 4 and normals is None  # shared corners once; flat: no normals needed
        np.testing.assert_array_equal(positions[faces], triangles)  # the same triangles, corner for corner
        assert groups == [{"start": 0, "count": 12, "materialIndex": 0}]
        (material,) = chassis["materials"]
        assert material["flatShading"] is True  # as three.js shades STL: by each triangle's own normal
        assert_colour(material["color"], _CHASSIS_GREY)
        # the URDF's mesh scale (2, 1, 1) is applied by the node
        node = transforms(_short_page(paper_with_chassis_mesh(stl)))[_CHASSIS]
        np.testing.assert_allclose(np.linalg.norm(node[:3, :3], axis=0), [2.0, 1.0, 1.0], atol=1e-12)


def test_obj_meshes_are_sent_as_text(tmp_path):
    obj = tmp_path / "chassis.obj"
    obj.write_text("v 0 0 0\nv 0.2 0 0\nv 0 0.2 0\nv 0 0 0.2\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n", encoding="utf-8")
    mesh = set_objects(_short_page(paper_with_chassis_mesh(obj)))[_CHASSIS]["geometries"][0]
    assert mesh["format"] == "obj" and mesh["data"] == obj.read_text(encoding="utf-8")


def test_collada_meshes_are_sent_as_binary_with_their_own_materials():
    dae = _VISUAL_MESHES / "panda_description/meshes/visual/hand.dae"
    own = set_objects(_short_page(paper_with_chassis_mesh(dae, material=False)))[_CHASSIS]
    positions, faces, normals, groups = mesh_arrays(own)
    expected = collada_triangles(dae)
    assert [g["count"] for g in groups] == [3 * len(tri) for tri in expected] and len(expected) == 5
    np.testing.assert_allclose(positions[faces], np.vstack(expected), atol=1e-6)  # corner for corner, float32
    assert normals is None  # the Panda's files hold each triangle's own normal at its corners
    materials = own["materials"]
    assert own["object"]["material"] == [m["uuid"] for m in materials] and len(set(own["object"]["material"])) == 5
    effects = [p.material.effect for p in collada_primitives(dae)]
    for material, effect in zip(materials, effects, strict=True):  # as three.js's ColladaLoader makes them
        assert material["type"] == "MeshPhongMaterial" and material["flatShading"] is True
        assert_colour(material["color"], effect.diffuse[:3])
        assert_colour(material["specular"], effect.specular[:3])
        assert "shininess" not in material and material["side"] == 0 and material["opacity"] == 1.0
    assert len({m["color"] for m in materials}) >= 2  # the hand's white and black
    coloured = set_objects(_short_page(paper_with_chassis_mesh(dae, material=True)))[_CHASSIS]
    assert all(m["color"] == coloured["materials"][0]["color"] for m in coloured["materials"])  # the URDF's
    assert_colour(coloured["materials"][0]["color"], _CHASSIS_GREY)


def test_smooth_collada_meshes_keep_their_normals():
    dae = _VISUAL_MESHES / "ur_description/meshes/ur5/visual/shoulder.dae"
    positions, faces, normals, groups = mesh_arrays(set_objects(_short_page(paper_with_chassis_mesh(dae)))[_CHASSIS])
    np.testing.assert_allclose(positions[faces], np.vstack(collada_triangles(dae)), atol=1e-6)
    assert normals is not None
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-4)
    corner_normals = [np.asarray(p.normal)[np.asarray(p.normal_index)] for p in collada_primitives(dae)]
    expected = np.vstack(corner_normals)
    expected /= np.linalg.norm(expected, axis=2, keepdims=True)
    np.testing.assert_allclose(normals[faces], expected, atol=1e-4)  # int16: within 3e-5 of the file's


def test_textured_collada_meshes_are_sent_as_text_with_their_images(tmp_path):
    text = (_VISUAL_MESHES / "panda_description/meshes/visual/finger.dae").read_text(encoding="utf-8")
    images = '<library_images><image id="tex" name="tex"><init_from>tex.png</init_from></image></library_images>'
    diffuse = r"<diffuse>\s*<color[^>]*>[^<]*</color>\s*</diffuse>"
    textured = re.sub(diffuse, '<diffuse><texture texture="tex" texcoord="UVMap"/></diffuse>', text, count=1)
    dae = tmp_path / "finger.dae"
    dae.write_text(textured.replace("<library_images/>", images, 1), encoding="utf-8")
    (tmp_path / "tex.png").write_bytes(b"\x89PNG not really")
    own = set_objects(_short_page(paper_with_chassis_mesh(dae, material=False)))[_CHASSIS]["object"]
    assert own["type"] == "_meshfile_object" and own["format"] == "dae" and own["data"] == dae.read_text()
    assert own["resources"] == {"tex.png": "data:image/png;base64," + base64.b64encode(b"\x89PNG not really").decode()}


def _short_page(robot) -> str:
    t = np.linspace(0.0, 0.5, 51)
    q = np.array([robot.configuration(robot.neutral_coordinates(x=0.2 * ti)) for ti in t])
    return animation_html(robot, t, q)


def test_a_missing_mesh_is_an_error_naming_the_file(tmp_path, monkeypatch):
    stl = tmp_path / "gone" / "chassis.stl"
    stl.parent.mkdir()
    binary_stl(stl)
    robot = paper_with_chassis_mesh(stl)
    geom = visual_model(robot)
    stl.unlink()
    t = np.linspace(0.0, 0.5, 51)
    q = np.array([robot.configuration(robot.neutral_coordinates(x=ti)) for ti in t])
    with pytest.raises(ModelError, match=re.escape(str(stl))):  # found missing when the geometry is loaded
        export_html(robot, t, q, tmp_path / "a.html")
    monkeypatch.setattr(animation, "visual_model", lambda robot: geom)  # loaded before the file went away
    with pytest.raises(ModelError, match=re.escape(str(stl))):
        export_html(robot, t, q, tmp_path / "b.html")
    assert not (tmp_path / "a.html").exists() and not (tmp_path / "b.html").exists()


def test_tiago_10_s_run_stays_under_6_mb(tiago, tiago_page):
    size = len(tiago_page.encode("utf-8"))
    assert 2e6 < size < 6e6, size
    objects = set_objects(tiago_page)
    binary = [o for o in objects.values() if o.get("geometries") and "groups" in o["geometries"][0].get("data", {})]
    n_stl = sum(1 for go in visual_model(tiago).geometryObjects if go.meshPath.lower().endswith(".stl"))
    assert len(binary) == n_stl > 40  # every STL mesh as binary indexed triangles


def test_panda_10_s_run_stays_under_8_mb(tmp_path):
    panda = robots.robot_by_name("panda-on-platform")
    t, q, ee = drive_curve(panda)
    traces = {"end_effector": ee, "reference_point": np.c_[q[:, :2], np.zeros(len(t))]}
    out = export_html(panda, t, q, tmp_path / "panda.html", desired_path=ee, traces=traces)
    size = out.stat().st_size
    assert 2e6 < size < 8e6, size  # the Collada files' text took 15.5 MB
    objects = set_objects(out.read_text(encoding="utf-8"))
    dae = [go for go in visual_model(panda).geometryObjects if go.meshPath.lower().endswith(".dae")]
    model = panda.model
    for go in dae:
        obj = objects[f"/meshcat/robot/{model.names[go.parentJoint]}/{model.frames[go.parentFrame].name}/{go.name}"]
        assert obj["object"]["type"] == "Mesh" and obj["geometries"][0]["type"] == "BufferGeometry", go.name
    assert len(dae) == 11


# --------------------------------------------------------------------------- errors
def _bad_inputs(paper):
    t, q, ee = drive_curve(paper, duration_s=1.0, rate_hz=100.0)
    nan_q = q.copy()
    nan_q[7, 4] = np.nan
    flat = t.copy()
    flat[5] = flat[4]
    back = t.copy()
    back[9] = t[3]
    inf_t = t.copy()
    inf_t[2] = np.inf
    bad_pair = q.copy()
    bad_pair[3, 2:4] = (0.5, 0.5)
    nan_trace = ee.copy()
    nan_trace[0, 0] = np.nan
    turns = np.tile(np.eye(3), (len(t), 1, 1))
    stretched = turns.copy()
    stretched[4] *= 1.01
    mirrored = turns.copy()
    mirrored[2, :, 2] = -1.0 * mirrored[2, :, 2]

    def frames(**override):
        return {"hand_frames": dataclasses.replace(HandFrames(ee, turns, ee, turns, (0.0, 0.0, 1.0)), **override)}

    return [
        ("empty", dict(times_s=[], q_trajectory=np.empty((0, paper.nq))), "empty"),
        ("one sample", dict(times_s=[0.0], q_trajectory=q[:1]), "at least two"),
        ("2-D times", dict(times_s=t[:, None]), r"shape \(N,\)"),
        ("text times", dict(times_s=["a", "b"]), "numbers"),
        ("q rows", dict(q_trajectory=q[:-1]), "shape"),
        ("q columns", dict(q_trajectory=q[:, :-1]), "shape"),
        ("nan q", dict(q_trajectory=nan_q), r"q_trajectory\[7, 4\]"),
        ("inf time", dict(times_s=inf_t), r"times_s\[2\]"),
        ("repeated time", dict(times_s=flat), "strictly increasing"),
        ("time going back", dict(times_s=back), "strictly increasing"),
        ("cos sin pair", dict(q_trajectory=bad_pair), "norm 1"),
        ("fps zero", dict(fps=0.0), "fps"),
        ("fps negative", dict(fps=-30.0), "fps"),
        ("fps nan", dict(fps=float("nan")), "fps"),
        ("fps text", dict(fps="fast"), "fps"),
        ("speed zero", dict(speed=0.0), "speed"),
        ("desired shape", dict(desired_path=ee[:, :2]), "desired_path"),
        ("desired one point", dict(desired_path=ee[:1]), "at least two"),
        ("trace rows", dict(traces={"ee": ee[:-1]}), "traces"),
        ("trace nan", dict(traces={"ee": nan_trace}), r"traces\['ee'\]"),
        ("trace name", dict(traces={"": ee}), "non-empty"),
        ("trace names clash", dict(traces={"a/b": ee, "a_b": ee}), "same scene name"),
        ("traces type", dict(traces=[ee]), "dict"),
        ("hand frames type", dict(hand_frames=(ee, turns)), "HandFrames"),
        ("hand frame rows", frames(rotations=turns[:-1]), r"hand_frames.rotations must have shape \(101, 3, 3\)"),
        ("hand position nan", frames(positions_m=nan_trace), r"hand_frames.positions_m\[0, 0\]"),
        ("target position shape", frames(target_positions_m=ee[:, :2]), "hand_frames.target_positions_m"),
        ("target not a rotation", frames(target_rotations=stretched), r"hand_frames.target_rotations\[4\]"),
        ("hand frame mirrored", frames(rotations=mirrored), r"hand_frames.rotations\[2\].*determinant"),
        ("tool axis zero", frames(tool_axis=(0.0, 0.0, 0.0)), "tool_axis"),
        ("tool axis shape", frames(tool_axis=(1.0, 0.0)), "tool_axis"),
    ], (t, q)


def test_invalid_inputs_raise_input_error_before_any_server_starts(paper, tmp_path, monkeypatch):
    def no_server():
        raise AssertionError("the MeshCat server must not start for invalid input")

    monkeypatch.setattr(meshcat, "Visualizer", no_server)
    cases, (t, q) = _bad_inputs(paper)
    for label, override, message in cases:
        kwargs = dict(times_s=t, q_trajectory=q)
        kwargs.update(override)
        times, qs = kwargs.pop("times_s"), kwargs.pop("q_trajectory")
        with pytest.raises(InputError, match=message):
            export_html(paper, times, qs, tmp_path / f"{label}.html", **kwargs)
        assert not (tmp_path / f"{label}.html").exists(), label
    with pytest.raises(InputError, match="fps"):
        frame_indices(t, 0.0)


def test_almost_unit_cos_sin_pairs_are_renormalised(paper):
    t, q, _ = drive_curve(paper, duration_s=0.5, rate_hz=100.0)
    q = q.copy()
    q[-1, 2:4] *= 1.0 + 5e-4
    clips = the_animation(animation_html(paper, t, q))
    last = clips["/meshcat/robot/root_joint"]["tracks"][1]["keys"][-1]["value"]
    assert np.linalg.norm(last) == pytest.approx(1.0, abs=1e-12)


def test_unwritable_output_paths_raise_mobman_error_naming_the_path(paper, tmp_path, monkeypatch):
    t, q, _ = drive_curve(paper, duration_s=0.5, rate_hz=100.0)
    missing_dir = tmp_path / "no" / "such" / "dir" / "a.html"
    with pytest.raises(MobmanError, match=re.escape(str(missing_dir))):
        export_html(paper, t, q, missing_dir)
    with pytest.raises(MobmanError, match="is a directory"):
        export_html(paper, t, q, tmp_path)

    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "write_text", refuse)
    target = tmp_path / "refused.html"
    with pytest.raises(MobmanError, match=re.escape(str(target)) + ".*Permission denied") as info:
        export_html(paper, t, q, target)
    assert not isinstance(info.value, OSError)


# --------------------------------------------------------------------------- the MeshCat server
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc to list child processes")
def test_the_meshcat_server_is_stopped_after_success_and_failure(paper, tmp_path, monkeypatch):
    t, q, _ = drive_curve(paper, duration_s=0.5, rate_hz=100.0)
    started = []
    real_visualizer = meshcat.Visualizer

    def spy(*args, **kwargs):
        vis = real_visualizer(*args, **kwargs)
        started.append(vis)
        assert vis.window.server_proc.poll() is None  # a real server process is running now
        return vis

    monkeypatch.setattr(meshcat, "Visualizer", spy)
    before = meshcat_server_children()
    export_html(paper, t, q, tmp_path / "ok.html")

    def broken(vis, scene):
        raise RuntimeError("scene transfer failed")

    monkeypatch.setattr(html_export, "send_scene", broken)
    with pytest.raises(RuntimeError, match="scene transfer failed"):
        export_html(paper, t, q, tmp_path / "broken.html")
    assert len(started) == 2
    for vis in started:
        proc = vis.window.server_proc
        assert proc.returncode is not None  # killed and reaped
        assert proc.stdout.closed and proc.stderr.closed
        assert vis.window.zmq_socket.closed
    assert set(meshcat_server_children()) <= set(before)  # none left behind by these exports
    assert not (tmp_path / "broken.html").exists()
