"""The MuJoCo model and plant (mobman.sim.mujoco) against Pinocchio and mobman's exact plant."""

import copy
import functools
import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import mobman
import mobman.description.robots as robots
from mobman.core.dynamics import ReducedDynamics
from mobman.errors import DependencyError, InputError, ModelError
from mobman.sim.mujoco import MujocoOptions, MujocoPlant, mjcf_model
from mobman.sim.mujoco.mjcf import check_inertias
from mobman.sim.plants import make_plant

mujoco = pytest.importorskip("mujoco")

ROBOTS = ("paper", "tiago", "panda-on-platform", "ur5-on-platform", "unaligned")
DT = 1e-3


def edited_paper_urdf(edit):
    """The paper robot's URDF after ``edit(links, joints)`` (name -> element), as text."""
    root = ET.fromstring(robots.paper_robot().urdf_xml)
    edit({lk.get("name"): lk for lk in root.findall("link")}, {j.get("name"): j for j in root.findall("joint")})
    return ET.tostring(root, encoding="unicode")


def unaligned_axes(links, joints):
    """The paper robot with axes off the frame's axes: a revolute, a prismatic and a continuous joint
    (Pinocchio's RevoluteUnaligned, PrismaticUnaligned, RevoluteUnboundedUnaligned) carrying a body
    with a full inertia."""
    joints["arm_joint1"].find("axis").set("xyz", "0.6 0 0.8")
    prismatic = joints["arm_joint2"]
    prismatic.set("type", "prismatic")
    prismatic.find("axis").set("xyz", "0 0.6 0.8")
    prismatic.find("limit").attrib.update({"lower": "-0.2", "upper": "0.2"})
    tip = joints["end_effector_joint"]
    tip.set("type", "continuous")
    ET.SubElement(tip, "axis", {"xyz": "0.36 0.48 0.8"})
    inertial = ET.SubElement(links["end_effector_link"], "inertial")
    ET.SubElement(inertial, "origin", {"xyz": "0.05 0.01 0.02", "rpy": "0.1 0.2 0.3"})
    ET.SubElement(inertial, "mass", {"value": "0.5"})
    values = {"ixx": "0.002", "iyy": "0.003", "izz": "0.004", "ixy": "0.0001", "ixz": "-0.0002", "iyz": "0.0003"}
    ET.SubElement(inertial, "inertia", values)


@functools.cache
def robot(name):
    if name == "unaligned":
        xml = edited_paper_urdf(unaligned_axes)
        return mobman.load_urdf(xml, end_effector_frame="end_effector_link", name="unaligned")
    return robots.robot_by_name(name)


def test_the_unaligned_robot_has_the_joint_kinds_it_is_for():
    m = robot("unaligned").model
    kinds = {m.names[j]: m.joints[j].shortname() for j in range(2, m.njoints)}
    assert kinds["arm_joint1"] == "JointModelRevoluteUnaligned"
    assert kinds["arm_joint2"] == "JointModelPrismaticUnaligned"
    assert kinds["end_effector_joint"] == "JointModelRevoluteUnboundedUnaligned"


@functools.cache
def plant(name):
    return MujocoPlant(robot(name))


def quat_matrix(q):
    """Rotation matrix of the unit quaternion (w, x, y, z), written out (not MuJoCo's routine)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def urdf_total_mass(xml):
    """The sum of the URDF's link masses, read from the text alone."""
    root = ET.fromstring(xml)
    return sum(float(m.get("value")) for m in root.iter("mass"))


# ----------------------------------------------------------------------------- the model equals Pinocchio's
@pytest.mark.parametrize("name", ROBOTS)
def test_masses_and_inertias_equal_pinocchio(name):
    """Every body's mass, centre of mass and inertia about it (rebuilt from MuJoCo's principal axes)
    equal Pinocchio's lumped ones; the total mass equals the URDF's sum of link masses. Tolerance:
    1e-9 of the body's largest value (the MJCF carries 17 digits; MuJoCo's eigen-decomposition of the
    inertia is accurate to ~1e-15 relative), at least 1e-12."""
    r = robot(name)
    mm = mjcf_model(r)
    m = mm.model
    for jid, body in enumerate(mm.bodies, start=1):
        bid = m.body(body).id
        ref = r.model.inertias[jid]
        rot = quat_matrix(m.body_iquat[bid])
        tensor = rot @ np.diag(m.body_inertia[bid]) @ rot.T
        assert abs(m.body_mass[bid] - ref.mass) <= max(1e-9 * ref.mass, 1e-12), body
        assert np.abs(m.body_ipos[bid] - ref.lever).max() <= max(1e-9 * np.abs(ref.lever).max(), 1e-12), body
        assert np.abs(tensor - ref.inertia).max() <= max(1e-9 * np.abs(ref.inertia).max(), 1e-12), body
    want = urdf_total_mass(r.urdf_xml)
    assert abs(m.body_mass.sum() - want) <= 1e-9 * want


def test_the_build_check_names_a_body_whose_inertia_differs():
    r = robot("paper")
    mm = mjcf_model(r)
    check_inertias(r, mm.model, mm.bodies)  # the compiled model passes
    for field, scale in (("body_mass", 1 + 1e-6), ("body_inertia", 1 + 1e-6), ("body_ipos", 1 + 1e-6)):
        changed = copy.copy(mm.model)
        bid = changed.body("arm_link2").id
        getattr(changed, field)[bid] *= scale
        with pytest.raises(ModelError, match="arm_link2"):
            check_inertias(r, changed, mm.bodies)


def planar_map(mm, coords, v):
    """T with MuJoCo's qvel = T v for a level platform at ``coords`` (v: Pinocchio's velocity), and
    Tdot v: the free joint's world linear velocity R(phi) (v_x, v_y, 0) and body angular velocity (0, 0, w)."""
    n = len(v)
    phi, w = coords[2], v[2]
    c, s = math.cos(phi), math.sin(phi)
    t = np.zeros((mm.model.nv, n))
    t[:2, :2] = [[c, -s], [s, c]]
    t[5, 2] = 1.0
    t[mm.joint_dof, np.arange(3, n)] = 1.0
    tdot_v = np.zeros(mm.model.nv)
    tdot_v[:2] = w * np.array([[-s, -c], [c, -s]]) @ v[:2]
    return t, tdot_v


@pytest.mark.parametrize("name", ROBOTS)
def test_dynamics_equal_pinocchio_on_a_level_platform(name, rng):
    """Restricted to a level platform (v = T v_planar), MuJoCo's mass matrix and bias forces equal
    Pinocchio's M and h: T^T M_mj T = M, T^T (c_mj + M_mj Tdot v) = h. The platform is lifted 1 m so
    that no contact acts. Tolerance 1e-10 of the largest entry (double rounding through two
    different recursive algorithms)."""
    r = robot(name)
    mm = mjcf_model(r, MujocoOptions(joint_limits=False))
    m, d = mm.model, mujoco.MjData(mm.model)
    data = r.model.createData()
    for _ in range(3):
        coords = rng.uniform(-np.pi, np.pi, r.nv)
        v = rng.uniform(-1.0, 1.0, r.nv)
        d.qpos[:3] = (coords[0], coords[1], 1.0)
        d.qpos[3:7] = (math.cos(coords[2] / 2), 0.0, 0.0, math.sin(coords[2] / 2))
        d.qpos[mm.joint_qpos] = coords[3:]
        t, tdot_v = planar_map(mm, coords, v)
        d.qvel[:] = t @ v
        mujoco.mj_forward(m, d)
        big_m = np.zeros((m.nv, m.nv))  # row k = M e_k (M is symmetric); mj_mulM is stable across versions
        for k, unit in enumerate(np.eye(m.nv)):
            mujoco.mj_mulM(m, d, big_m[k], unit)
        q = r.configuration(coords)
        m_pin = pin.crba(r.model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        h_pin = pin.nonLinearEffects(r.model, data, q, v)
        assert np.abs(t.T @ big_m @ t - m_pin).max() <= 1e-10 * np.abs(m_pin).max()
        assert np.abs(t.T @ (d.qfrc_bias + big_m @ tdot_v) - h_pin).max() <= 1e-10 * np.abs(h_pin).max()


@pytest.mark.parametrize("name", ROBOTS)
def test_end_effector_site_is_at_pinocchios_end_effector_frame(name, rng):
    """After reset at random coords, the end-effector site in the platform body's frame equals
    Pinocchio's end-effector position in P, to 1e-9 m; the joint values read back exactly. (In W the
    two differ by the platform's settled sink and tilt, ~0.1 mm.)"""
    r, p = robot(name), plant(name)
    data = r.model.createData()
    for _ in range(3):
        coords = rng.uniform(-np.pi, np.pi, r.nv)
        coords[:2] = rng.uniform(-5.0, 5.0, 2)
        p.reset(coords, np.zeros(r.n_nu))
        d, mm = p.data, p.mujoco_model
        rot = d.xmat[mm.root_body].reshape(3, 3)
        site_in_p = rot.T @ (d.site_xpos[mm.end_effector_site] - d.xpos[mm.root_body])
        q = r.configuration(coords)
        pin.forwardKinematics(r.model, data, q)
        pin.updateFramePlacements(r.model, data)
        oMp = data.oMf[r.platform_frame_id]
        ee_in_p = oMp.actInv(data.oMf[r.end_effector_frame_id]).translation
        assert np.abs(site_in_p - ee_in_p).max() <= 1e-9
        got, nu = p.state()
        assert np.abs(got - coords).max() <= 1e-12
        assert np.abs(nu).max() == 0.0


# ----------------------------------------------------------------------------- contacts
@pytest.mark.parametrize("name", ROBOTS)
def test_every_contact_touches_the_floor_at_rest(name):
    """Two wheel spheres of the drive's radius, at least two supports, each sphere's lowest point on
    the floor at the neutral configuration (1e-9 m), and after reset MuJoCo finds all of them in
    contact with the floor."""
    r, p = robot(name), plant(name)
    mm = p.mujoco_model
    m = r.model
    data = m.createData()
    pin.forwardKinematics(m, data, pin.neutral(m))
    wheels = [c for c in mm.contacts if c.kind == "wheel"]
    supports = [c for c in mm.contacts if c.kind == "support"]
    assert [c.name for c in wheels] == ["wheel_right_contact", "wheel_left_contact"]
    assert len(supports) >= 2
    for c, joint in zip(wheels, (r.drive.right_joint, r.drive.left_joint)):
        assert abs(c.radius_m - r.drive.wheel_radius_m) <= 1e-9
        centre = data.oMi[m.getJointId(joint)].act(np.array(c.centre_m))
        assert abs(centre[2] - c.radius_m) <= 1e-9
    for c in supports:
        assert abs(c.centre_m[2] - c.radius_m) <= 1e-9
    p.reset(r.neutral_coordinates(), np.zeros(r.n_nu))
    geoms = {p.model.geom(c.name).id for c in mm.contacts}
    floor = p.model.geom("floor").id
    touching = {int(g) for g in p.data.contact.geom.ravel()[: 2 * p.data.ncon]} - {floor}
    assert touching == geoms


def test_tiago_stands_on_its_caster_spheres_and_the_paper_robot_on_its_visual_casters():
    tiago = plant("tiago").mujoco_model.contacts
    assert sorted(c.source for c in tiago if c.kind == "support") == sorted(
        f"collision sphere of caster_{s}_2_link" for s in ("back_left", "back_right", "front_left", "front_right")
    )
    assert {c.radius_m for c in tiago if c.kind == "support"} == {0.025}
    paper = plant("paper").mujoco_model.contacts
    assert sorted(c.source for c in paper if c.kind == "support") == sorted(
        f"visual sphere of caster_{s}_link" for s in ("front_left", "front_right", "rear_left", "rear_right")
    )


def test_a_platform_without_caster_shapes_gets_the_rule_supports():
    def drop_caster_visuals(links, joints):
        for name, link in links.items():
            if name.startswith("caster_"):
                for visual in link.findall("visual"):
                    link.remove(visual)

    r = mobman.load_urdf(edited_paper_urdf(drop_caster_visuals), end_effector_frame="end_effector_link")
    supports = [c for c in mjcf_model(r).contacts if c.kind == "support"]
    b, radius = r.drive.half_track_m, r.drive.wheel_radius_m
    assert sorted(c.centre_m for c in supports) == [(-b, 0.0, radius / 2), (b, 0.0, radius / 2)]


# ----------------------------------------------------------------------------- the plant's conventions
@pytest.mark.parametrize("name", ["paper", "tiago"])
def test_reset_rolls_the_platform_with_its_wheels(name):
    """After reset with wheel rates, the base twist is G nu[:2] (to 1e-6 of the speed: reset moves the
    platform parallel to the floor, and P, tilted by theta ~ 1e-5 to 3e-4 rad on its soft contacts,
    sees a speed shorter by theta^2 / 2), and over the first step the
    platform moves along its heading, not along the world's x axis: heading 2 rad, the displacement
    within 2 % of v dt along P's x, its lateral part below 1 % of it (one step at 1 kHz changes the
    velocity by a few 1e-4 relative at most, under these zero torques)."""
    r, p = robot(name), plant(name)
    coords = r.neutral_coordinates(x=1.0, y=-1.0, heading=2.0)
    if name == "tiago":
        coords[r.arm_v_indices] = [0.175, 1.374, -0.24, -0.982, 0.982, 0, 0, 0]
    nu = np.zeros(r.n_nu)
    nu[:2] = (3.0, 3.0)
    p.reset(coords, nu)
    twist = p.dynamics.constraints.base_from_wheels @ nu[:2]
    assert np.abs(p.base_twist() - twist).max() <= 1e-6 * abs(twist[0])
    assert np.abs(p.state()[1] - nu).max() <= 1e-12
    assert p.step(np.zeros(r.n_nu), DT, 1)
    moved = p.state()[0][:2] - coords[:2]
    forward = np.array([math.cos(2.0), math.sin(2.0)])
    along, across = moved @ forward, moved @ np.array([-forward[1], forward[0]])
    assert abs(along - twist[0] * DT) <= 0.02 * twist[0] * DT
    assert abs(across) <= 0.01 * twist[0] * DT


def test_the_heading_is_continuous_through_pi():
    """Turning on the spot through +-pi: the heading keeps growing past pi (no 2 pi jump), within
    1e-3 rad of the integrated yaw rate of the wheels (the tyres' creep is a small fraction of it)."""
    r = robot("paper")
    p = plant("paper")
    g = p.dynamics.constraints.base_from_wheels
    nu = np.zeros(r.n_nu)
    nu[:2] = np.linalg.lstsq(g[[0, 2]], np.array([0.0, 1.0]), rcond=None)[0]  # v = 0, yaw rate 1 rad/s
    p.reset(r.neutral_coordinates(heading=math.pi - 0.02), nu)
    headings = []
    for _ in range(40):
        assert p.step(np.zeros(r.n_nu), DT, 1)
        headings.append(p.state()[0][2])
    assert np.all(np.diff(headings) > 0.0)
    assert abs(headings[-1] - (math.pi - 0.02 + 0.04)) <= 1e-3


def test_at_rest_the_platform_stays_put():
    """The paper robot, 1 s at rest after reset with zero torques, its arm off the centre line (the
    arm turns about vertical axes: on a level platform gravity does no work on it). On its soft
    contacts the platform tilts by theta ~ 1e-5 rad, a slope of g theta ~ 1e-4 m/s^2 under the arm,
    which swings it by ~ g theta t^2 / (2 l) ~ 1e-4 rad in 1 s (l = 0.5 m) and the platform recoils
    by the arm's share of the mass (~10 %) of the arm's ~5e-5 m: a few 1e-6 m. Bounds, ten times
    those: platform 1e-5 m and 1e-5 rad, arm 1e-3 rad; the settled height and tilt change by less
    than 1e-6 (m, quaternion). A wrong contact, inertia or torque moves it by millimetres."""
    r, p = robot("paper"), plant("paper")
    coords = r.neutral_coordinates(x=0.3, y=-0.2, heading=2.0, arm=(0.4, -1.2))
    p.reset(coords, np.zeros(r.n_nu))
    pose = p.data.qpos[2:7].copy()
    for _ in range(1000):
        assert p.step(np.zeros(r.n_nu), DT, 1)
    got, nu = p.state()
    assert np.hypot(*(got[:2] - coords[:2])) <= 1e-5
    assert abs(got[2] - coords[2]) <= 1e-5
    assert np.abs(got[3:] - coords[3:]).max() <= 1e-3
    assert np.abs(p.data.qpos[2:7] - pose).max() <= 1e-6


def test_tiago_held_at_rest_stays_put():
    """TIAGo, 1 s at rest after reset, the torso and arm held by gravity torques plus a joint PD
    through Pinocchio's H (1 / (10 ms)^2 stiffness, critically damped), the wheels by rate damping
    only: the platform moves less than 1e-5 m and turns less than 1e-5 rad. Gravity torques alone
    would not do: they assume a level platform, and MuJoCo's tilts by ~3e-4 rad under TIAGo's arm,
    which lets the arm drift (see docs/mujoco.md). 1e-5 m is 10 % of the static sink."""
    r, p = robot("tiago"), plant("tiago")
    coords = r.neutral_coordinates(x=0.3, y=-0.2, heading=2.0, arm=(0.175, 1.374, -0.24, -0.982, 0.982, 0, 0, 0))
    p.reset(coords, np.zeros(r.n_nu))
    arm = r.arm_v_indices
    for _ in range(1000):
        got, nu = p.state()
        big_h, bias = p.dynamics.inertia_and_bias(r.configuration(got), nu)
        u = np.concatenate([-200.0 * nu[:2], 1e4 * (coords[arm] - got[arm]) - 200.0 * nu[2:]])
        assert p.step(bias + big_h @ u, DT, 1)
    got, nu = p.state()
    assert np.hypot(*(got[:2] - coords[:2])) <= 1e-5
    assert abs(got[2] - coords[2]) <= 1e-5


# ----------------------------------------------------------------------------- open-loop replay
def replay(name, wheel_torque, duration_s=1.5):
    """Torques logged on mobman's exact plant (wheels ramped to ``wheel_torque`` over 0.5 s, the arm
    held against gravity at the exact plant's state), replayed on MuJoCo, one MuJoCo step per period.
    Returns both logs (coords, nu) and MuJoCo's base twists, sampled after each period."""
    r = robot(name)
    dynamics = ReducedDynamics(r, "full")
    exact = make_plant(dynamics, "python")
    mj = MujocoPlant(r, dynamics=dynamics)
    coords0 = r.neutral_coordinates()
    n = int(round(duration_s / DT))
    logs = {"exact": [], "mujoco": [], "twist": []}
    taus = []
    exact.reset(coords0, np.zeros(r.n_nu))
    for k in range(n + 1):
        coords, nu = exact.state()
        logs["exact"].append(np.concatenate([coords, nu]))
        _, gravity = dynamics.inertia_and_bias(r.configuration(coords), np.zeros(r.n_nu))
        tau = gravity.copy()
        tau[:2] += np.asarray(wheel_torque) * min(k * DT / 0.5, 1.0)
        taus.append(tau)
        assert exact.step(tau, DT, 1)
    mj.reset(coords0, np.zeros(r.n_nu))
    for k in range(n + 1):
        coords, nu = mj.state()
        logs["mujoco"].append(np.concatenate([coords, nu]))
        logs["twist"].append(mj.base_twist())
        assert mj.step(taus[k], DT, 1)
    return r, dynamics.constraints.base_from_wheels, {k: np.array(v) for k, v in logs.items()}


def rotate(phi, xy):
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]], axis=1)


@pytest.mark.parametrize(("name", "wheel_torque"), [("paper", (2.0, 1.0)), ("ur5-on-platform", (2.0, 1.0))])
def test_an_open_loop_replay_stays_within_mujocos_slip(name, wheel_torque):
    """mobman's exact plant and MuJoCo under the same torques (1.5 s, 0.3-0.5 m travelled, turning).

    1. MuJoCo against its own wheels: with one implicit step per period, the platform's position
       advances by h times the velocity after the step, so it differs from the odometry of its own
       wheel rates (same heading, same sums) by at most the summed slip speed
       |base_twist - G nu[:2]| (x, y) times h, plus 1e-7 m for the platform's tilt, which the planar
       odometry ignores (|tilt| < 1e-3 rad: a second-order 1e-6 relative effect on 0.5 m).
    2. The slip is small: its integral is below 2 % of the distance travelled (measured 0.5-0.7 %:
       soft friction creeps in proportion to the traction, here ~10 % of the friction bound); a wrong
       wheel order, sign or frame would make it of the order of 100 %.
    3. MuJoCo against the exact plant: every wheel rate within 1 % of the peak rate (measured
       0.3-0.4 %: slip, contact compliance, first-order steps), and the position difference bounded
       by the sum of h times the velocity differences it is made of (slip, wheel-rate difference,
       heading difference times the speed), plus the exact plant's own quadrature offset
       h / 2 |v(t) - v(0)| (its RK4 integral against right sums) and 1e-7 m for tilt and RK4's error.
    """
    r, g, log = replay(name, wheel_torque)
    n = r.nv
    mjs, exs, twist = log["mujoco"], log["exact"], log["twist"]
    rolled_mj = mjs[:, n : n + 2] @ g.T  # (forward, lateral, yaw rate) of MuJoCo's wheels if they rolled
    slip = np.hypot(*(twist[:, :2] - rolled_mj[:, :2]).T)
    summed_slip = np.concatenate([[0.0], np.cumsum(slip[1:]) * DT])
    odometry = mjs[0, :2] + np.concatenate([[[0.0, 0.0]], np.cumsum(rotate(mjs[1:, 2], rolled_mj[1:, :2]), 0) * DT])
    gap = np.hypot(*(mjs[:, :2] - odometry).T)
    assert np.all(gap <= summed_slip + 1e-7)
    travel = np.sum(np.hypot(*np.diff(mjs[:, :2], axis=0).T))
    assert travel > 0.25
    assert summed_slip[-1] <= 0.02 * travel

    peak = np.abs(exs[:, n : n + 2]).max()
    assert np.abs(mjs[:, n : n + 2] - exs[:, n : n + 2]).max() <= 0.01 * peak
    rolled_ex = exs[:, n : n + 2] @ g.T
    v_ex = rotate(exs[:, 2], rolled_ex[:, :2])
    speed_diff = (
        slip
        + np.hypot(*(rolled_mj[:, :2] - rolled_ex[:, :2]).T)
        + np.abs(mjs[:, 2] - exs[:, 2]) * np.hypot(*rolled_ex[:, :2].T)
    )
    bound = np.concatenate([[0.0], np.cumsum(speed_diff[1:]) * DT]) + 0.5 * DT * np.hypot(*(v_ex - v_ex[0]).T)
    assert np.all(np.hypot(*(mjs[:, :2] - exs[:, :2]).T) <= bound + 1e-7)


# ----------------------------------------------------------------------------- errors
def test_a_joint_mujoco_cannot_model_is_named():
    """A robot whose arm joint is spherical (built by hand: mobman's loader never makes one)."""
    r = copy.copy(robot("paper"))
    src = r.model
    model = pin.Model()
    model.gravity = src.gravity
    for jid in range(1, src.njoints):
        joint = pin.JointModelSpherical() if src.names[jid] == "arm_joint2" else src.joints[jid]
        new = model.addJoint(int(src.parents[jid]), joint, src.jointPlacements[jid], src.names[jid])
        model.appendBodyToJoint(new, src.inertias[jid], pin.SE3.Identity())
    r.model = model
    with pytest.raises(ModelError, match=r"'arm_joint2' has type JointModelSpherical"):
        mjcf_model(r)


def test_a_wheel_link_without_collision_geometry_is_named():
    def drop_collision(links, joints):
        links["wheel_right_link"].remove(links["wheel_right_link"].find("collision"))

    r = mobman.load_urdf(edited_paper_urdf(drop_collision), end_effector_frame="end_effector_link")
    with pytest.raises(ModelError, match=r"wheel link 'wheel_right_link' has no collision"):
        mjcf_model(r)


def test_a_moving_body_without_mass_is_named():
    """Pinocchio accepts a massless arm link that carries a massive one; MuJoCo cannot integrate it."""

    def drop_inertial(links, joints):
        links["arm_link1"].remove(links["arm_link1"].find("inertial"))

    r = mobman.load_urdf(edited_paper_urdf(drop_inertial), end_effector_frame="end_effector_link")
    with pytest.raises(ModelError, match=r"joint 'arm_joint1' has mass 0 kg"):
        mjcf_model(r)


def test_a_collision_radius_that_differs_from_the_drive_is_used_with_a_warning():
    with pytest.warns(UserWarning):  # the loader warns about the axle height, the model about the radius
        r = mobman.load_urdf(robot("paper").urdf_xml, wheel_radius=0.16, end_effector_frame="end_effector_link")
    with pytest.warns(UserWarning, match="collision radius 0.15 m, drive radius 0.16 m"):
        mm = mjcf_model(r)
    assert {c.radius_m for c in mm.contacts if c.kind == "wheel"} == {0.15}


def test_missing_mujoco_is_a_dependency_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # "import mujoco" now raises ImportError
    message = "MuJoCo is not installed: pip install 'mobman[mujoco]'"
    with pytest.raises(DependencyError, match=re.escape(message)):
        mjcf_model(robot("paper"))
    with pytest.raises(DependencyError, match=re.escape(message)):
        MujocoPlant(robot("paper"))


def test_mobman_imports_without_mujoco():
    code = "import sys; sys.modules['mujoco'] = None; import mobman, mobman.sim.mujoco; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_step_refuses_a_period_the_time_step_does_not_make_and_reports_divergence(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to MUJOCO_LOG.TXT in the working directory
    r = robot("paper")
    p = MujocoPlant(r, MujocoOptions(timestep_s=DT / 4))
    zero = np.zeros(r.n_nu)
    with pytest.raises(InputError, match="substeps"):
        p.step(zero, DT, 3)
    assert p.step(zero, DT, 4)
    tau = zero.copy()
    tau[2] = np.nan  # MuJoCo replaces it by 0 and warns: the plant says the step failed
    assert not p.step(tau, DT, 4)
    tau[2] = 1e9  # N m on the first arm joint (0.04 kg m^2 about it): beyond DIVERGENCE_BOUND in 1 ms
    p.reset(r.neutral_coordinates(), zero)
    assert not p.step(tau, DT, 4)
    p.reset(r.neutral_coordinates(), zero)
    p.data.qvel[6] = np.nan
    assert not p.step(zero, DT, 4)


@pytest.mark.parametrize(
    ("field", "value"),
    [("timestep_s", 0.0), ("integrator", "Verlet"), ("wheel_friction", -1.0), ("cone", "round"), ("impratio", 0.0)],
)
def test_options_are_validated(field, value):
    with pytest.raises(InputError, match=field):
        MujocoOptions(**{field: value})


def test_a_torque_mujoco_refuses_ends_the_run_with_the_plants_reason(tmp_path, monkeypatch):
    """From t = 0.02 s the law asks 4.65e12 N m of arm_1 (as a 200 kg mass 3 m ahead of the platform did): MuJoCo
    refuses it (it would apply zero), the run stops at that sample with a SimulationError that names the plant, the
    joint and the torque, and the partial log ends before the refused sample (every logged torque was applied).
    MuJoCo writes its warning to MUJOCO_LOG.TXT in the working directory: here a temporary one."""
    from mobman.errors import SimulationError

    monkeypatch.chdir(tmp_path)
    from mobman.sim.simulation import build
    from mobman.studies.scenarios import named_spec

    sim = build(named_spec("tiago", "circle", duration_s=0.1, plant="mujoco"))
    drive = sim.make_step.args[0].drive
    compute = drive.compute
    arm_1 = sim.robot.nu_joint_names.index("arm_1_joint")

    def huge_after_20_ms(q, nu, target, coords):
        out = compute(q, nu, target, coords)
        if drive_calls.append(None) or len(drive_calls) > 20:
            tau = out.tau.copy()
            tau[arm_1] = 4.65e12
            return out._replace(tau=tau)
        return out

    drive_calls: list[None] = []
    drive.compute = huge_after_20_ms
    with pytest.raises(SimulationError, match=r"at t = 0\.0200 s the mujoco plant stopped the run: MuJoCo refused "
                       r"the torque 4\.65e\+12 on arm_1_joint") as caught:  # fmt: skip
        sim.run()
    partial = caught.value.partial_result
    assert partial is not None and len(partial) == 20 and partial.t[-1] == pytest.approx(0.019)
    assert np.abs(partial["tau"]).max() < 1e10
