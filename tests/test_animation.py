"""MeshCat HTML animations: contents, decimation, self-containment, errors, sizes, server clean-up (no browser)."""

from __future__ import annotations

import base64
import html
import os
import re
import struct
from pathlib import Path

import meshcat
import numpy as np
import pytest
import umsgpack

from mobman.description import robots
from mobman.description.loader import load_urdf
from mobman.errors import InputError, MobmanError, ModelError
from mobman.viz import animation, html_export
from mobman.viz.animation import (
    DESIRED_PATH_COLOUR,
    MAX_LINE_POINTS,
    OUTLINE_COLOUR,
    animation_html,
    export_html,
    frame_indices,
    notebook_display,
    trace_colours,
)
from mobman.viz.geometry import visual_model
from tests.conftest import drive_curve

_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')
_CHASSIS_VISUAL = '<geometry><box size="2.0 1.3 0.2"/></geometry>\n      <material name="chassis_grey"/>'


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
    assert set(clips) == {
        f"/meshcat/robot/{n}"
        for n in ("root_joint", "arm_joint1", "arm_joint2", "wheel_left_joint", "wheel_right_joint")
    }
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


# --------------------------------------------------------------------------- meshes
def test_stl_obj_and_collada_meshes_are_embedded(tmp_path):
    stl = tmp_path / "chassis.stl"
    binary_stl(stl)
    objects = set_objects(_short_page(paper_with_chassis_mesh(stl)))
    chassis = objects["/meshcat/robot/root_joint/chassis_link/chassis_link_0"]
    mesh = chassis["geometries"][0]
    assert mesh["type"] == "_meshfile_geometry" and mesh["format"] == "stl"
    assert mesh["data"].data == stl.read_bytes()
    assert_colour(chassis["materials"][0]["color"], _CHASSIS_GREY)

    obj = tmp_path / "chassis.obj"
    obj.write_text("v 0 0 0\nv 0.2 0 0\nv 0 0.2 0\nv 0 0 0.2\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n", encoding="utf-8")
    page = _short_page(paper_with_chassis_mesh(obj))
    mesh = set_objects(page)["/meshcat/robot/root_joint/chassis_link/chassis_link_0"]["geometries"][0]
    assert mesh["format"] == "obj" and mesh["data"] == obj.read_text(encoding="utf-8")
    # the URDF's mesh scale (2, 1, 1) is applied by the node
    node = transforms(page)["/meshcat/robot/root_joint/chassis_link/chassis_link_0"]
    np.testing.assert_allclose(np.linalg.norm(node[:3, :3], axis=0), [2.0, 1.0, 1.0], atol=1e-12)

    dae = robots.example_robot_data_dir() / "panda_description/meshes/visual/finger.dae"
    own = set_objects(_short_page(paper_with_chassis_mesh(dae, material=False)))
    own = own["/meshcat/robot/root_joint/chassis_link/chassis_link_0"]["object"]
    assert own["type"] == "_meshfile_object" and own["format"] == "dae"  # the file's own materials
    assert own["data"] == dae.read_text(encoding="utf-8")
    coloured = set_objects(_short_page(paper_with_chassis_mesh(dae, material=True)))
    coloured = coloured["/meshcat/robot/root_joint/chassis_link/chassis_link_0"]
    assert coloured["geometries"][0]["format"] == "dae"  # URDF colour wins when the URDF gives one
    assert_colour(coloured["materials"][0]["color"], _CHASSIS_GREY)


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


def test_tiago_10_s_run_stays_under_15_mb(tmp_path):
    tiago = robots.tiago()
    t, q, ee = drive_curve(tiago)
    out = export_html(tiago, t, q, tmp_path / "tiago.html", desired_path=ee, traces={"end_effector": ee})
    size = out.stat().st_size
    assert 4e6 < size < 15e6, size
    objects = set_objects(out.read_text(encoding="utf-8"))
    stl = [o for o in objects.values() if o.get("geometries") and o["geometries"][0].get("format") == "stl"]
    n_stl = sum(1 for go in visual_model(tiago).geometryObjects if go.meshPath.lower().endswith(".stl"))
    assert len(stl) == n_stl > 40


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
