"""MuJoCo against mobman on the paper robot: wall time per simulated second, and how far MuJoCo's wheels slide.

The MuJoCo model is the one mobman generates for any loaded robot,
:func:`mobman.sim.mujoco.mjcf_model` of :func:`mobman.description.robots.paper_robot` (docs/mujoco.md),
stepped by :class:`mobman.sim.mujoco.MujocoPlant`: a free platform on two frictional wheel spheres
and four frictionless caster spheres, with the arm's joint ranges off (:data:`OPTIONS`), as in
mobman's plant, whose joints have no limits.

Both simulators start from rest with the arm in its preferred configuration
(theta = (0, -90 deg)) and run at a 1 ms time step under the same torques:

* ``constant``: constant wheel torques, zero arm torques (the arm swings freely);
* ``torque_law``: a simple law evaluated in Python every step: each wheel
  tracks a rate that ramps up to a constant (a gentle left turn), proportional
  gain; the arm is held at its preferred configuration by a PD law.

MuJoCo starts from ``MujocoPlant.reset``: the robot, its joints locked, settles on its contacts for
:data:`mobman.sim.mujoco.plant.SETTLE_S` (not timed), then stands at exactly the start coordinates
at rest. It steps with each integrator of :data:`INTEGRATORS`; mobman's plant is its full coupled
reduced dynamics integrated by one RK4 step per period (:func:`mobman.sim.integrators.integrate`).
mobman's wheels satisfy the rolling constraints exactly (v = S nu); MuJoCo's are soft frictional
contacts, so the benchmark also measures how far MuJoCo's wheel contact points slide sideways
(lateral slip) and along the wheel plane (rolling slip).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import bench_cases
import numpy as np

from mobman._types import FloatArray
from mobman.backends.native import NativeModel
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.description.robots import paper_robot
from mobman.sim.integrators import integrate_state
from mobman.sim.mujoco import MujocoOptions, MujocoPlant, mujoco_module
from mobman.sim.mujoco.plant import SETTLE_S

DT_S = 1e-3
#: MuJoCo's integrators timed, as ``MujocoOptions.integrator`` names them, and their JSON keys. The Euler
#: run gives the slip and the final pose; ``implicitfast`` is MujocoPlant's default.
INTEGRATORS = {"Euler": "mujoco_euler", "RK4": "mujoco_rk4", "implicitfast": "mujoco_implicitfast"}
#: How the model is built (``integrator`` is replaced by each of :data:`INTEGRATORS`): 1 ms steps, MuJoCo's
#: default contacts, wheel friction 1, frictionless casters, no arm joint ranges.
OPTIONS = MujocoOptions(timestep_s=DT_S, integrator="Euler", joint_limits=False)
CONSTANT_WHEEL_TORQUE_NM = (2.0, 1.0)  # right, left: forward and turning left
WHEEL_RATE_TARGET_RAD_S = (4.0, 3.0)  # right, left
WHEEL_RATE_RAMP_S = 2.0
WHEEL_GAIN_NMS = 10.0
ARM_KP, ARM_KD = 100.0, 20.0
PREFERRED_ARM_Q = (0.0, -math.pi / 2.0)


@dataclass(frozen=True)
class SimpleLaw:
    """The simple torque law of the module docstring (shared by both simulators)."""

    def wheel_rate_target(self, t: float) -> FloatArray:
        """Desired (right, left) wheel rates [rad/s] at time ``t`` [s]."""
        return np.asarray(WHEEL_RATE_TARGET_RAD_S) * min(t / WHEEL_RATE_RAMP_S, 1.0)

    def torques(self, t: float, wheel_rates: FloatArray, arm_q: FloatArray, arm_qd: FloatArray) -> FloatArray:
        """(right, left, arm 1, arm 2) torques [N m] at time ``t`` [s] from the wheel rates [rad/s], the
        arm angles [rad] and the arm rates [rad/s]."""
        tau = np.empty(4)
        tau[:2] = WHEEL_GAIN_NMS * (self.wheel_rate_target(t) - wheel_rates)
        tau[2:] = ARM_KP * (np.asarray(PREFERRED_ARM_Q) - arm_q) - ARM_KD * arm_qd
        return tau


def p0_pose(robot: MobileManipulator, coords: FloatArray) -> tuple[float, float, float]:
    """(x [m], y [m], heading [rad]) of P0, the axle midpoint, in the world, from mobman's ``coords``
    (the pose of the platform frame P first)."""
    p0 = robot.drive.axle_midpoint_m
    c, s = math.cos(coords[2]), math.sin(coords[2])
    return (
        float(coords[0] + c * p0[0] - s * p0[1]),
        float(coords[1] + s * p0[0] + c * p0[1]),
        float(coords[2]),
    )


class MujocoRobot:
    """mobman's MuJoCo plant of the paper robot for one integrator, and the addresses the benchmark reads.

    Args:
        integrator: one of :data:`INTEGRATORS`.

    Attributes:
        robot: the paper robot (:func:`mobman.description.robots.paper_robot`).
        plant: its :class:`mobman.sim.mujoco.MujocoPlant`, built with :data:`OPTIONS` and ``integrator``.
        model: the compiled ``mujoco.MjModel``.
        wheel_dof, arm_qpos, arm_dof: ``qvel`` addresses of the (right, left) wheels, ``qpos`` and ``qvel``
            addresses of the arm joints.
        wheel_bodies, wheel_joints: MuJoCo ids of the (right, left) wheel bodies and joints.
        wheel_centres_m: each wheel contact sphere's centre in its body's frame [m].
        wheel_radii_m: each wheel contact sphere's radius [m].
        start: the start coordinates (platform at the origin, heading 0, arm preferred).
    """

    def __init__(self, integrator: str = "Euler"):
        self.mj = mj = mujoco_module()
        self.robot = paper_robot()
        self.plant = MujocoPlant(self.robot, replace(OPTIONS, integrator=integrator))
        mm = self.plant.mujoco_model
        self.model = m = mm.model
        self.wheel_dof = mm.nu_dof[:2]
        self.arm_qpos = mm.nu_qpos[2:]
        self.arm_dof = mm.nu_dof[2:]
        wheels = [c for c in mm.contacts if c.kind == "wheel"]  # right, left
        self.wheel_bodies = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, c.body) for c in wheels]
        self.wheel_joints = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, j) for j in mm.actuated_joints[:2]]
        self.wheel_centres_m = [np.asarray(c.centre_m) for c in wheels]
        self.wheel_radii_m = [c.radius_m for c in wheels]
        self.start = self.robot.neutral_coordinates(arm=PREFERRED_ARM_Q)

    def settled(self) -> Any:
        """``MujocoPlant.reset`` to :attr:`start` at rest (the robot settled on its contacts, time 0); its
        ``MjData``."""
        self.plant.reset(self.start, np.zeros(self.robot.n_nu))
        return self.plant.data

    def law_callback(self, law: SimpleLaw) -> Callable[[Any, float], None]:
        """Sets ``d.ctrl`` from the state of ``d`` at time ``t`` [s] with ``law``."""
        wd, aq, ad = self.wheel_dof, self.arm_qpos, self.arm_dof

        def set_ctrl(d: Any, t: float) -> None:
            d.ctrl[:] = law.torques(t, d.qvel[wd], d.qpos[aq], d.qvel[ad])

        return set_ctrl

    def pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of P0 now [m], [m], [rad], read through ``MujocoPlant.state`` (the heading is
        continuous only if the state was read at least every half turn)."""
        return p0_pose(self.robot, self.plant.state()[0])


def _raw_loop(robot: MujocoRobot, n: int, law: SimpleLaw | None) -> float:
    """Wall time [s] of ``n`` steps of ``mj_step`` called from Python (the law sets the controls first)."""
    mj, m = robot.mj, robot.model
    d = robot.settled()
    step = mj.mj_step
    if law is None:
        d.ctrl[:2] = CONSTANT_WHEEL_TORQUE_NM
        t0 = time.perf_counter()
        for _ in range(n):
            step(m, d)
        return time.perf_counter() - t0
    set_ctrl = robot.law_callback(law)
    t0 = time.perf_counter()
    for k in range(n):
        set_ctrl(d, k * DT_S)
        step(m, d)
    return time.perf_counter() - t0


def _plant_loop(robot: MujocoRobot, n: int, law: SimpleLaw | None) -> float:
    """Wall time [s] of ``n`` periods through ``MujocoPlant``: ``step(tau, dt, 1)``, and ``state()`` before it
    for the law. Same arithmetic as :func:`_raw_loop`, plus the plant's checks and coordinate maps."""
    plant = robot.plant
    robot.settled()
    step, state = plant.step, plant.state
    if law is None:
        tau: FloatArray = np.zeros(robot.robot.n_nu)
        tau[:2] = CONSTANT_WHEEL_TORQUE_NM
        t0 = time.perf_counter()
        for _ in range(n):
            step(tau, DT_S, 1)
        return time.perf_counter() - t0
    arm_c = robot.robot.arm_v_indices
    t0 = time.perf_counter()
    for k in range(n):
        coords, nu = state()
        step(law.torques(k * DT_S, nu[:2], coords[arm_c], nu[2:]), DT_S, 1)
    return time.perf_counter() - t0


def time_mujoco(robot: MujocoRobot, duration_s: float, law: SimpleLaw | None) -> dict[str, float]:
    """Wall seconds per simulated second of ``duration_s`` simulated seconds from :meth:`MujocoRobot.settled`.

    Keys: ``python_loop_wall_s_per_sim_s`` (a Python loop of ``mj_step``, the law setting ``ctrl`` from
    ``qpos``, ``qvel``), ``plant_wall_s_per_sim_s`` (the same run through ``MujocoPlant.step`` and ``state``)
    and, without a law, ``nstep_wall_s_per_sim_s`` (one ``mj_step(m, d, nstep)`` call).
    """
    n = int(round(duration_s / DT_S))
    out = {
        "python_loop_wall_s_per_sim_s": _raw_loop(robot, n, law) / duration_s,
        "plant_wall_s_per_sim_s": _plant_loop(robot, n, law) / duration_s,
    }
    if law is None:
        mj, m = robot.mj, robot.model
        d = robot.settled()
        d.ctrl[:2] = CONSTANT_WHEEL_TORQUE_NM
        t0 = time.perf_counter()
        mj.mj_step(m, d, nstep=n)
        out["nstep_wall_s_per_sim_s"] = (time.perf_counter() - t0) / duration_s
    return out


def mujoco_slip(robot: MujocoRobot, duration_s: float, law: SimpleLaw | None) -> dict[str, Any]:
    """Replays the run of :func:`time_mujoco` (MuJoCo is deterministic) and measures the wheels' slip.

    The contact point is the wheel's material point r below the contact sphere's centre o (r its
    radius); its velocity v_c = v_o + omega x (-r z) is split along the wheel's axle (the joint axis
    in the world; lateral slip) and along the wheel plane (rolling slip). Distances are integrals
    of |speed| over the run [m]; ``wheel_travel_m`` integrates the horizontal speed of o [m];
    ``base_sink_m`` is the lowest height of P's origin below the floor [m].
    """
    mj, m = robot.mj, robot.model
    n = int(round(duration_s / DT_S))
    d = robot.settled()
    set_ctrl = robot.law_callback(law) if law is not None else None
    if set_ctrl is None:
        d.ctrl[:2] = CONSTANT_WHEEL_TORQUE_NM
    vel = np.zeros(6)
    wheels = list(zip(robot.wheel_bodies, robot.wheel_joints, robot.wheel_centres_m, robot.wheel_radii_m))
    lateral = np.zeros((n, 2))
    rolling = np.zeros((n, 2))
    travel = np.zeros(2)
    root = robot.plant.mujoco_model.root_body
    min_height = math.inf
    for k in range(n):
        if set_ctrl is not None:
            set_ctrl(d, k * DT_S)
        mj.mj_step(m, d)
        robot.plant.state()  # keeps the plant's heading continuous (the spiral turns more than half a turn)
        for w, (bid, jid, centre, r) in enumerate(wheels):
            mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, bid, vel, 0)  # at the body origin, world axes
            omega = vel[:3]
            v_o = vel[3:] + np.cross(omega, d.xmat[bid].reshape(3, 3) @ centre)
            v_c = v_o + np.cross(omega, (0.0, 0.0, -r))
            axle = d.xaxis[jid]
            a = axle[:2] / np.linalg.norm(axle[:2])
            lateral[k, w] = v_c[0] * a[0] + v_c[1] * a[1]
            rolling[k, w] = v_c[0] * a[1] - v_c[1] * a[0]
            travel[w] += math.hypot(v_o[0], v_o[1]) * DT_S
        min_height = min(min_height, float(d.xpos[root][2]))
    lat_dist = np.abs(lateral).sum(axis=0) * DT_S
    roll_dist = np.abs(rolling).sum(axis=0) * DT_S
    return {
        "lateral_slip_m": lat_dist.tolist(),
        "lateral_slip_net_m": np.abs(lateral.sum(axis=0) * DT_S).tolist(),
        "max_lateral_slip_speed_m_s": np.abs(lateral).max(axis=0).tolist(),
        "rolling_slip_m": roll_dist.tolist(),
        "wheel_travel_m": travel.tolist(),
        "lateral_slip_per_travel": (lat_dist / np.maximum(travel, 1e-12)).tolist(),
        "base_sink_m": -min_height,
        "final_pose": robot.pose(),
    }


def mobman_plant(duration_s: float, law: SimpleLaw | None, backend: str = "python") -> dict[str, Any]:
    """mobman's full coupled plant under the same torques: wall time per simulated second and the final pose.

    ``backend``: "python" (:func:`mobman.sim.integrators.integrate_state`) or "native" (the compiled
    :meth:`mobman.backends.native.NativeModel.integrate_state`, the same RK4).
    """
    robot = paper_robot()
    dynamics = ReducedDynamics(robot, "full")
    step: Callable[[FloatArray, FloatArray, float], FloatArray]
    if backend == "native":
        step = NativeModel(robot, dynamics.S).integrate_state
    else:
        step = functools.partial(integrate_state, dynamics)
    n_c = robot.nv
    x: FloatArray = np.concatenate([robot.neutral_coordinates(arm=PREFERRED_ARM_Q), np.zeros(robot.n_nu)])
    arm_v = robot.arm_v_indices
    n = int(round(duration_s / DT_S))
    tau_const: FloatArray = np.zeros(robot.n_nu)
    tau_const[:2] = CONSTANT_WHEEL_TORQUE_NM
    t0 = time.perf_counter()
    for k in range(n):
        tau = tau_const if law is None else law.torques(k * DT_S, x[n_c : n_c + 2], x[arm_v], x[n_c + 2 :])
        x = step(x, tau, DT_S)
    wall = time.perf_counter() - t0
    return {"wall_s_per_sim_s": wall / duration_s, "final_pose": p0_pose(robot, x[:n_c])}


def _pose_gap(a: tuple[float, float, float], b: tuple[float, float, float]) -> dict[str, float]:
    return {
        "position_m": math.hypot(a[0] - b[0], a[1] - b[1]),
        "heading_rad": abs(math.remainder(a[2] - b[2], 2.0 * math.pi)),
    }


NOTE = (
    "MuJoCo's model is mobman's own (mobman.sim.mujoco.mjcf_model of the paper robot, settled on its contacts by "
    "MujocoPlant.reset). Its wheels are soft frictional contacts (penetration, friction cone, they can slide); "
    "mobman solves the exact rolling constraints (v = S nu), so its wheel slip is zero by construction. MuJoCo "
    "steps with semi-implicit Euler (slip and final pose), RK4 and implicitfast (MujocoPlant's default), mobman "
    "with RK4 (four dynamics evaluations per step)."
)


def mujoco_section(duration_s: float, closed_loop_wall_s_per_sim_s: dict[str, float]) -> dict[str, Any]:
    """The MuJoCo comparison; ``{"status": "skipped", "reason": ...}`` when mujoco is not installed.

    Args:
        duration_s: simulated seconds per run.
        closed_loop_wall_s_per_sim_s: mobman's closed-loop runs (simulation section) to compare with
            MuJoCo + the simple law, name -> wall seconds per simulated second.
    """
    try:
        import mujoco
    except ImportError as exc:
        reason = f"mujoco is not installed ({exc}); install it with pip install 'mobman[mujoco]'"
        return {"status": "skipped", "reason": reason}
    law = SimpleLaw()
    robots = {key: MujocoRobot(integrator) for integrator, key in INTEGRATORS.items()}
    out: dict[str, Any] = {
        "status": "ok",
        "mujoco_version": mujoco.__version__,
        "duration_s": duration_s,
        "timestep_s": DT_S,
        "note": NOTE,
        "model": {
            "built_by": "mobman.sim.mujoco.mjcf_model(paper_robot(), MujocoOptions(...))",
            "options": {k: v for k, v in vars(OPTIONS).items() if k != "integrator"},
            "integrators": dict(INTEGRATORS),
            "settle_s": SETTLE_S,
            "contacts": {c.name: c.source for c in robots["mujoco_euler"].plant.mujoco_model.contacts},
        },
        "scenarios": {
            "constant": f"wheel torques {CONSTANT_WHEEL_TORQUE_NM} N m (right, left), arm torques 0",
            "torque_law": (
                f"wheel rates ramp to {WHEEL_RATE_TARGET_RAD_S} rad/s over {WHEEL_RATE_RAMP_S} s, gain "
                f"{WHEEL_GAIN_NMS} N m s; arm PD kp = {ARM_KP}, kd = {ARM_KD} to the preferred configuration"
            ),
        },
    }
    out["mobman_backends"] = ["native", "python"] if bench_cases.native_available() else ["python"]
    for name, lw in (("constant", None), ("torque_law", law)):
        timings = {key: time_mujoco(robot, duration_s, lw) for key, robot in robots.items()}
        plants = {b: mobman_plant(duration_s, lw, b) for b in out["mobman_backends"]}
        plant = plants[out["mobman_backends"][0]]  # the one simulations use
        slip = mujoco_slip(robots["mujoco_euler"], duration_s, lw)
        mj_wall = timings["mujoco_euler"]["python_loop_wall_s_per_sim_s"]
        mj_rk4_wall = timings["mujoco_rk4"]["python_loop_wall_s_per_sim_s"]
        out[name] = {
            **timings,
            "mobman_backend": out["mobman_backends"][0],
            "mobman_plant_wall_s_per_sim_s": plant["wall_s_per_sim_s"],
            "ratio_mobman_plant_to_mujoco_euler": plant["wall_s_per_sim_s"] / mj_wall,
            "ratio_mobman_plant_to_mujoco_rk4": plant["wall_s_per_sim_s"] / mj_rk4_wall,
            "mobman_python_plant_wall_s_per_sim_s": plants["python"]["wall_s_per_sim_s"],
            "ratio_mobman_python_plant_to_mujoco_euler": plants["python"]["wall_s_per_sim_s"] / mj_wall,
            "ratio_mobman_python_plant_to_mujoco_rk4": plants["python"]["wall_s_per_sim_s"] / mj_rk4_wall,
            "mujoco_slip": slip,
            "mobman_final_pose": plant["final_pose"],
            "final_pose_gap": _pose_gap(slip["final_pose"], plant["final_pose"]),
        }
    mj_law = out["torque_law"]["mujoco_euler"]["python_loop_wall_s_per_sim_s"]
    out["closed_loop_ratio"] = {name: wall / mj_law for name, wall in closed_loop_wall_s_per_sim_s.items()}
    return out
