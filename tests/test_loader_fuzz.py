"""Seeded mutations of the shipped URDF: a loaded robot is the robot in the file, or a clear refusal (issue 18).

Each mutant of ``urdf/paper_robot.urdf`` (deleted elements and attributes, bad and changed numbers,
duplicate names, changed joint types, truncated text, entity declarations, and pairs of these) is
loaded with ``load_urdf``. It either loads, and then the model equals an independent reading of the
file done here (ElementTree and NumPy, no code shared with mobman's loader or its checks), or it is
refused with a one-line ``ModelError``. Never another exception, a hang, output on the file
descriptors 1 and 2, or a floating-point ``RuntimeWarning``. A handful of mutants also go through
``mobman inspect`` in subprocesses, which exit 0 or 2 and print no traceback and no raw parser output.
"""

from __future__ import annotations

import contextlib
import ctypes
import faulthandler
import math
import os
import random
import re
import subprocess
import sys
import tempfile
import time
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pinocchio as pin
import pytest

import mobman.description.robots as robots
from mobman.description.loader import load_urdf
from mobman.errors import ModelError

SEED = 20261218
N_MUTANTS = 1000
EXPLICIT = dict(
    wheel_joints=("wheel_right_joint", "wheel_left_joint"),
    arm_joints=("arm_joint1", "arm_joint2"),
    end_effector_frame="end_effector_link",
)
BAD_NUMBERS = ["abc", "", "nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e400", "2e6", "1,5", "3_0", "0x10", "1e"]
BAD_NUMBERS += ["--1", "\u0661", "1 ", " 1", "1 2", "1;2", "+", "."]
FACTORS = [0.0, -1.0, 0.5, 2.0, 10.0, 1e-3]
JOINT_TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", "", "REVOLUTE"]
TOL = 1e-9


def shipped() -> str:
    return (robots.urdf_directory() / robots.PAPER_ROBOT_URDF).read_text(encoding="utf-8")


# ------------------------------------------------------------------------------------------------ mutations
def _numeric(value: str) -> bool:
    try:
        return bool(value.split()) and all(math.isfinite(float(t)) for t in value.split())
    except ValueError:
        return False


def _numeric_attributes(root: ET.Element) -> list[tuple[ET.Element, str]]:
    return [(e, a) for e in root.iter() for a, v in e.attrib.items() if a != "name" and _numeric(v)]


def _tree_mutation(root: ET.Element, rng: random.Random) -> str:
    """Mutate the tree in place; return what was done."""
    kind = rng.choice(["delete element", "delete attribute", "bad number", "changed number", "duplicate", "type"])
    parents = {child: parent for parent in root.iter() for child in parent}
    if kind == "delete element":
        elem = rng.choice(list(parents))
        parents[elem].remove(elem)
        return f"deleted <{elem.tag} {elem.attrib.get('name', '')}>"
    if kind == "delete attribute":
        elem = rng.choice([e for e in root.iter() if e.attrib])
        attr = rng.choice(sorted(elem.attrib))
        del elem.attrib[attr]
        return f"deleted attribute {attr} of <{elem.tag}>"
    if kind in ("bad number", "changed number"):
        elem, attr = rng.choice(_numeric_attributes(root))
        tokens = elem.attrib[attr].split()
        k = rng.randrange(len(tokens))
        if kind == "bad number":
            new = rng.choice(BAD_NUMBERS)
            tokens = [new] if rng.random() < 0.3 else tokens[:k] + [new] + tokens[k + 1 :]
        else:
            tokens[k] = repr(float(tokens[k]) * rng.choice(FACTORS))
        elem.attrib[attr] = " ".join(tokens)
        return f"{kind}: <{elem.tag} {attr}={elem.attrib[attr]!r}>"
    if kind == "duplicate":
        tag = rng.choice(["link", "joint"])
        elems = root.findall(tag)
        elem = rng.choice(elems)
        if rng.random() < 0.5:
            root.append(ET.fromstring(ET.tostring(elem)))
            return f"duplicated <{tag} {elem.get('name')}>"
        other = rng.choice([e for e in elems if e is not elem])
        old = elem.get("name")
        elem.set("name", other.get("name", ""))
        return f"renamed <{tag} {old}> to {other.get('name')}"
    joint = rng.choice(root.findall("joint"))
    joint.set("type", rng.choice(JOINT_TYPES))
    return f"joint {joint.get('name')} type={joint.get('type')!r}"


def _text_mutation(text: str, rng: random.Random) -> tuple[str, str]:
    if rng.random() < 0.5:
        cut = rng.randrange(len(text) - 10)
        return text[:cut], f"truncated at {cut}"
    body = text.split("?>", 1)[1]
    values = [m.start() for m in re.finditer(r'value="', body)]
    if values:  # one of them now says &a;, which would expand to 120.0120.0...
        i = rng.choice(values) + len('value="')
        body = body[:i] + "&a;" + body[body.index('"', i) :]
    return '<!DOCTYPE robot [<!ENTITY m "30.0"><!ENTITY a "&m;&m;&m;&m;">]>' + body, "entity declaration"


def mutants() -> Iterator[tuple[str, str, dict]]:
    """(description, URDF text, load_urdf keyword arguments) of the seeded mutants."""
    rng = random.Random(SEED)
    base = shipped()
    for n in range(N_MUTANTS):
        root = ET.fromstring(base)
        what = [_tree_mutation(root, rng) for _ in range(1 if rng.random() < 0.7 else 2)]
        text = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode")
        if rng.random() < 0.15:
            text, done = _text_mutation(text, rng)
            what.append(done)
        yield f"mutant {n}: {'; '.join(what)}", text, (EXPLICIT if n % 2 == 0 else {})


# ------------------------------------------------------------------------------- an independent reading
def _floats(elem: ET.Element | None, attr: str, default: str) -> np.ndarray:
    raw = default if elem is None else elem.get(attr, default)
    return np.array([float(t) for t in raw.split()])


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _origin(elem: ET.Element | None) -> np.ndarray:
    t = np.eye(4)
    origin = None if elem is None else elem.find("origin")
    t[:3, :3] = _rpy(*_floats(origin, "rpy", "0 0 0"))
    t[:3, 3] = _floats(origin, "xyz", "0 0 0")
    return t


def _locked_value(joint: ET.Element) -> float:
    """The loader's documented default: 0, or the middle of the limits when 0 is outside them."""
    if joint.get("type") not in ("revolute", "prismatic"):
        return 0.0
    limit = joint.find("limit")
    lo, hi = (float(limit.get(k, "0")) for k in ("lower", "upper")) if limit is not None else (0.0, 0.0)
    return 0.0 if lo <= 0.0 <= hi else 0.5 * (lo + hi)


def _motion(joint: ET.Element, value: float) -> np.ndarray:
    t = np.eye(4)
    axis = _floats(joint.find("axis"), "xyz", "1 0 0")
    axis = axis / np.linalg.norm(axis)
    if joint.get("type") in ("revolute", "continuous"):
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        t[:3, :3] = np.eye(3) + math.sin(value) * k + (1 - math.cos(value)) * (k @ k)
    elif joint.get("type") == "prismatic":
        t[:3, 3] = value * axis
    return t  # fixed, floating, planar: identity (neutral)


def _radius(root: ET.Element, link: str) -> float | None:
    for elem in root.findall("link"):
        if elem.get("name") == link:
            for tag in ("collision", "visual"):
                for shape in elem.findall(tag):
                    cyl = shape.find("geometry/cylinder")
                    if cyl is not None and cyl.get("radius") is not None:
                        return float(cyl.get("radius"))
    return None


def check_equals_the_file(robot, text: str, explicit: bool) -> None:
    """The loaded robot is what the file says, at the neutral configuration."""
    root = ET.fromstring(text)
    joints = {j.get("name"): j for j in root.findall("joint")}
    movable = [n for n, j in joints.items() if j.get("type") != "fixed"]
    if explicit:
        wheels, arm = set(EXPLICIT["wheel_joints"]), set(EXPLICIT["arm_joints"])
    else:
        wheels = {
            n
            for n in movable
            if "wheel" in n.lower()
            and "caster" not in n.lower()
            and joints[n].get("type") in ("revolute", "continuous")
        }
        # the default arm chain (load_urdf): 1-DoF joints, not the wheels, casters or the joints that carry them
        parent_joint = {j.find("child").get("link"): n for n, j in joints.items()}
        carriers, one_dof = set(), ("revolute", "continuous", "prismatic")
        for j in wheels | {n for n in joints if "caster" in n.lower()}:
            while (j := parent_joint.get(joints[j].find("parent").get("link"))) is not None:
                carriers.add(j)
        arm = {
            n
            for n in movable
            if joints[n].get("type") in one_dof and n not in wheels | carriers and "caster" not in n.lower()
        }
    assert {robot.drive.right_joint, robot.drive.left_joint} == wheels
    assert set(robot.arm_joint_names) == arm
    kept = wheels | arm
    assert robot.locked_joints == pytest.approx({n: _locked_value(joints[n]) for n in movable if n not in kept})
    # poses of every link at the neutral configuration, and the joint that carries it
    children: dict[str, list[ET.Element]] = {}
    for j in joints.values():
        children.setdefault(j.find("parent").get("link"), []).append(j)
    child_links = {j.find("child").get("link") for j in joints.values()}
    (top,) = [lk.get("name") for lk in root.findall("link") if lk.get("name") not in child_links]
    pose, body, stack = {top: np.eye(4)}, {top: "root_joint"}, [top]
    while stack:
        parent = stack.pop()
        for j in children.get(parent, []):
            child = j.find("child").get("link")
            value = 0.0 if j.get("name") in kept else robot.locked_joints.get(j.get("name"), 0.0)
            pose[child] = pose[parent] @ _origin(j) @ _motion(j, value)
            body[child] = j.get("name") if j.get("name") in kept else body[parent]
            stack.append(child)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    for link, t in pose.items():
        fid = model.getFrameId(link, pin.FrameType.BODY)
        assert model.names[model.frames[fid].parentJoint] == body[link], link
        np.testing.assert_allclose(data.oMf[fid].homogeneous, t, atol=TOL, err_msg=link)
    # inertia of the whole robot about the world origin, per body masses, the platform's mass centre
    total, bodies, platform = pin.Inertia.Zero(), {}, pin.Inertia.Zero()
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        m = float(inertial.find("mass").get("value"))
        i = inertial.find("inertia")
        ixx, ixy, ixz, iyy, iyz, izz = (float(i.get(a)) for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
        local = _origin(inertial)
        rot = local[:3, :3]
        tensor = rot @ np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) @ rot.T
        name = link.get("name")
        y = pin.SE3(pose[name][:3, :3], pose[name][:3, 3]).act(pin.Inertia(m, local[:3, 3], tensor))
        total += y
        bodies[body[name]] = bodies.get(body[name], 0.0) + m
        if body[name] == "root_joint":
            platform += y
    mine = pin.Inertia.Zero()
    for jid in range(1, model.njoints):
        mine += data.oMi[jid].act(model.inertias[jid])
    scale = max(1.0, float(np.abs(total.matrix()).max()))
    np.testing.assert_allclose(mine.matrix(), total.matrix(), atol=TOL * scale)
    for jid in range(1, model.njoints):
        assert model.inertias[jid].mass == pytest.approx(bodies.get(model.names[jid], 0.0), rel=TOL, abs=TOL)
    assert robot.platform_com_m == pytest.approx(tuple(platform.lever[:2]), abs=TOL)
    # the drive
    centres = {n: pose[joints[n].find("child").get("link")][:3, 3] for n in wheels}
    right, left = robot.drive.right_joint, robot.drive.left_joint
    radii = [_radius(root, joints[n].find("child").get("link")) for n in (right, left)]
    radius = radii[0] if None not in radii else centres[right][2]
    assert robot.drive.wheel_radius_m == pytest.approx(radius, abs=TOL)
    assert robot.drive.half_track_m == pytest.approx(
        0.5 * np.linalg.norm((centres[left] - centres[right])[:2]), abs=TOL
    )
    assert robot.drive.axle_midpoint_m == pytest.approx(tuple(0.5 * (centres[left] + centres[right])[:2]), abs=TOL)


# ------------------------------------------------------------------------------------------------ the test
@contextlib.contextmanager
def console() -> Iterator[list[bytes]]:
    """Everything written on the file descriptors 1 and 2 inside the block (C stdio and Python flushed)."""
    libc = ctypes.CDLL(None) if sys.platform != "win32" else None
    out: list[bytes] = []
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        try:
            yield out
        finally:
            if libc is not None:
                libc.fflush(None)
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            sink.seek(0)
            out.append(sink.read())


def test_every_mutant_loads_as_the_file_says_or_is_refused_on_one_line():
    watchdog = os.fdopen(os.dup(2), "w")  # a hang dumps the stacks here and stops the run, even inside C++
    faulthandler.dump_traceback_later(240, exit=True, file=watchdog)
    outcomes = {"loaded": 0, "refused": 0}
    start = time.perf_counter()
    try:
        for what, text, kwargs in mutants():
            t0 = time.perf_counter()
            with warnings.catch_warnings(record=True) as caught, console() as printed:
                warnings.simplefilter("always")
                try:
                    robot = load_urdf(text, **kwargs)
                except ModelError as exc:
                    robot, message = None, str(exc)
                except Exception as exc:  # noqa: BLE001 - the point of the test
                    pytest.fail(f"{what}: {type(exc).__name__}: {exc}")
            assert printed == [b""], f"{what}: console output {printed[0][:300]!r}"
            assert time.perf_counter() - t0 < 10.0, f"{what}: took {time.perf_counter() - t0:.1f} s"
            for w in caught:
                assert issubclass(w.category, UserWarning) and not issubclass(w.category, RuntimeWarning), (
                    f"{what}: {w.category.__name__}: {w.message}"
                )
            if robot is None:
                assert message and "\n" not in message, f"{what}: {message!r}"
                outcomes["refused"] += 1
                continue
            try:
                check_equals_the_file(robot, text, explicit=bool(kwargs))
            except AssertionError as exc:
                raise AssertionError(f"{what}: loaded, but not as the file says: {exc}") from None
            outcomes["loaded"] += 1
    finally:
        faulthandler.cancel_dump_traceback_later()
        watchdog.close()
    elapsed = time.perf_counter() - start
    print(f"{N_MUTANTS} mutants: {outcomes} in {elapsed:.1f} s")
    # the mutations must exercise both outcomes
    assert outcomes["loaded"] >= N_MUTANTS // 10 and outcomes["refused"] >= N_MUTANTS // 3, outcomes


def _issue_mutants() -> list[tuple[str, str, list[str]]]:
    base = shipped()
    chassis = base.index('<link name="chassis_link">')
    wheel = base.index("<collision>", base.index('<link name="wheel_right_link">'))
    names = ["--wheels", "wheel_right_joint", "wheel_left_joint", "--arm", "arm_joint1", "arm_joint2"]
    floating = base.replace('<joint name="chassis_joint" type="fixed">', '<joint name="chassis_joint" type="floating">')
    return [
        ("unchanged", base, []),
        ("izz abc", base[:chassis] + base[chassis:].replace('izz="15.625"', 'izz="abc"', 1), []),
        ("radius abc", base[:wheel] + base[wheel:].replace('radius="0.15"', 'radius="abc"', 1), []),
        ("floating chassis", floating, names),
        ("axis 1e308", base.replace('<axis xyz="0 1.0 0"/>', '<axis xyz="1e308 1.0 0"/>', 1), []),
        ("truncated", base[: len(base) // 2], []),
        ("entity", '<!DOCTYPE r [<!ENTITY e "30.0">]>' + base.replace('"30.0"', '"&e;"').split("?>", 1)[1], []),
    ]


def test_mobman_inspect_on_mutants_exits_0_or_2_without_a_traceback(tmp_path, paper_robot):
    cases = _issue_mutants()
    seeded = list(mutants())[:2]  # and two seeded ones
    cases += [(what, text, []) for what, text, kwargs in seeded if not kwargs] + [
        (what, text, ["--wheels", "wheel_right_joint", "wheel_left_joint", "--arm", "arm_joint1", "arm_joint2"])
        for what, text, kwargs in seeded
        if kwargs
    ]
    commands = []
    for k, (what, text, args) in enumerate(cases):
        path = tmp_path / f"mutant_{k}.urdf"
        path.write_text(text, encoding="utf-8")
        commands.append((what, [sys.executable, "-m", "mobman.cli", "inspect", str(path), *args]))

    def run(command: list[str]) -> subprocess.CompletedProcess[str]:
        return subprocess.run(command, capture_output=True, text=True, timeout=180)

    with ThreadPoolExecutor(max_workers=max(2, min(4, os.cpu_count() or 2))) as pool:
        done = dict(zip([w for w, _ in commands], pool.map(run, [c for _, c in commands])))
    results = {}
    for what, proc in done.items():
        out, err = proc.stdout, proc.stderr
        results[what] = (proc.returncode, out, err)
        assert proc.returncode in (0, 2), f"{what}: exit {proc.returncode}: {err[-2000:]}"
        assert "Traceback" not in out + err, f"{what}: {err[-2000:]}"
        assert not [ln for ln in (out + err).splitlines() if ln.lstrip().startswith("Error:")], f"{what}: {out}{err}"
        if proc.returncode == 2:
            assert out == "" and len(err.splitlines()) == 1 and err.startswith("mobman: error: "), f"{what}: {err}"
        else:
            assert out.startswith("robot: "), f"{what}: {out}"
    code, out, err = results["unchanged"]
    assert (code, err) == (0, "")
    summary = paper_robot.summary().splitlines()  # the first line names the source; the limits and meshes follow
    assert out.splitlines()[1 : len(summary)] == summary[1:] and "\njoint limits (URDF; - = none):\n" in out
    assert "platform mass centre Pc = (0.3, 0) m" in results["floating chassis"][1]
    for what in ("izz abc", "radius abc", "axis 1e308", "truncated", "entity"):
        assert results[what][0] == 2, what
