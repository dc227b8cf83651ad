"""MuJoCo against mobman on the paper robot: wall time per simulated second, and how far MuJoCo's wheels slide.

Both simulators start from rest with the arm in its preferred configuration
(theta = (0, -90 deg)) and run at a 1 ms time step under the same torques:

* ``constant``: constant wheel torques, zero arm torques (the arm swings freely);
* ``torque_law``: a simple law evaluated in Python every step: each wheel
  tracks a rate that ramps up to a constant (a gentle left turn), proportional
  gain; the arm is held at its preferred configuration by a PD law.

MuJoCo steps with its default semi-implicit Euler (and RK4 for reference);
mobman's plant is its full coupled reduced dynamics integrated by one RK4 step
per period (:func:`mobman.sim.integrators.integrate`). mobman's wheels satisfy
the rolling constraints exactly (v = S nu); MuJoCo's are soft frictional
contacts, so the benchmark also measures how far MuJoCo's wheel contact
points slide sideways (lateral slip) and along the wheel plane (rolling slip).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import bench_cases
import numpy as np
from mujoco_model import ARM_JOINTS, BASE_BODY, WHEEL_BODIES, WHEEL_JOINTS, paper_robot_mjcf

from mobman._types import FloatArray
from mobman.backends.native import NativeModel
from mobman.core.dynamics import ReducedDynamics
from mobman.description.parameters import PaperRobotParameters
from mobman.description.robots import paper_robot
from mobman.sim.integrators import integrate_state

DT_S = 1e-3
SETTLE_S = 0.5  # MuJoCo: let the contacts take the weight before the timed run (not timed, not measured)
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
        """(right, left, arm 1, arm 2) torques [N m]."""
        tau = np.empty(4)
        tau[:2] = WHEEL_GAIN_NMS * (self.wheel_rate_target(t) - wheel_rates)
        tau[2:] = ARM_KP * (np.asarray(PREFERRED_ARM_Q) - arm_q) - ARM_KD * arm_qd
        return tau


class MujocoRobot:
    """The compiled MJCF of the paper robot and the indices the benchmark reads."""

    def __init__(self, integrator: str = "Euler"):
        import mujoco

        self.mj = mujoco
        self.params = PaperRobotParameters()
        xml = paper_robot_mjcf(self.params, timestep_s=DT_S, integrator=integrator)
        self.model = mujoco.MjModel.from_xml_string(xml)
        m = self.model
        self.wheel_dof = np.array([m.jnt_dofadr[m.joint(j).id] for j in WHEEL_JOINTS])
        self.arm_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in ARM_JOINTS])
        self.arm_dof = np.array([m.jnt_dofadr[m.joint(j).id] for j in ARM_JOINTS])
        self.wheel_bodies = [m.body(b).id for b in WHEEL_BODIES]
        self.base_body = m.body(BASE_BODY).id

    def settled(self) -> Any:
        """A fresh ``MjData`` at rest on the ground, arm preferred, after :data:`SETTLE_S` with zero torques."""
        mj, m = self.mj, self.model
        d = mj.MjData(m)
        d.qpos[self.arm_qpos] = PREFERRED_ARM_Q
        mj.mj_forward(m, d)
        mj.mj_step(m, d, nstep=int(round(SETTLE_S / DT_S)))
        d.qpos[self.arm_qpos] = PREFERRED_ARM_Q
        d.qvel[:] = 0.0
        d.time = 0.0
        mj.mj_forward(m, d)
        return d

    def law_callback(self, law: SimpleLaw) -> Callable[[Any], None]:
        """Sets ``d.ctrl`` from the state of ``d`` with ``law``."""
        wd, aq, ad = self.wheel_dof, self.arm_qpos, self.arm_dof

        def set_ctrl(d: Any) -> None:
            d.ctrl[:] = law.torques(d.time, d.qvel[wd], d.qpos[aq], d.qvel[ad])

        return set_ctrl

    def pose(self, d: Any) -> tuple[float, float, float]:
        """(x, y, heading) of P0 (the base body's origin) [m], [m], [rad]."""
        pos = d.xpos[self.base_body]
        rot = d.xmat[self.base_body].reshape(3, 3)
        return float(pos[0]), float(pos[1]), float(math.atan2(rot[1, 0], rot[0, 0]))


def time_mujoco(robot: MujocoRobot, duration_s: float, law: SimpleLaw | None) -> dict[str, float]:
    """Wall time of ``duration_s`` simulated seconds: a Python loop of ``mj_step`` (and one C call when no law)."""
    mj, m = robot.mj, robot.model
    n = int(round(duration_s / DT_S))
    d = robot.settled()
    out: dict[str, float] = {}
    if law is None:
        d.ctrl[:2] = CONSTANT_WHEEL_TORQUE_NM
        step = mj.mj_step
        t0 = time.perf_counter()
        for _ in range(n):
            step(m, d)
        out["python_loop_wall_s_per_sim_s"] = (time.perf_counter() - t0) / duration_s
        d = robot.settled()
        d.ctrl[:2] = CONSTANT_WHEEL_TORQUE_NM
        t0 = time.perf_counter()
        mj.mj_step(m, d, nstep=n)
        out["nstep_wall_s_per_sim_s"] = (time.perf_counter() - t0) / duration_s
    else:
        set_ctrl = robot.law_callback(law)
        step = mj.mj_step
        t0 = time.perf_counter()
        for _ in range(n):
            set_ctrl(d)
            step(m, d)
        out["python_loop_wall_s_per_sim_s"] = (time.perf_counter() - t0) / duration_s
    return out


def mujoco_slip(robot: MujocoRobot, duration_s: float, law: SimpleLaw | None) -> dict[str, Any]:
    """Replays the run of :func:`time_mujoco` (MuJoCo is deterministic) and measures the wheels' slip.

    The contact point is the wheel material point r below the wheel centre; its velocity
    v_c = v_o + omega x (-r z) is split along the wheel's axle (lateral slip) and along the
    wheel plane (rolling slip). Distances are integrals of |speed| over the run [m].
    """
    mj, m = robot.mj, robot.model
    r = robot.params.platform.r
    n = int(round(duration_s / DT_S))
    d = robot.settled()
    set_ctrl = robot.law_callback(law) if law is not None else None
    if set_ctrl is None:
        d.ctrl[:2] = CONSTANT_WHEEL_TORQUE_NM
    vel = np.zeros(6)
    rho = np.array([0.0, 0.0, -r])
    lateral = np.zeros((n, 2))
    rolling = np.zeros((n, 2))
    travel = np.zeros(2)
    min_height = math.inf
    for k in range(n):
        if set_ctrl is not None:
            set_ctrl(d)
        mj.mj_step(m, d)
        for w, bid in enumerate(robot.wheel_bodies):
            mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, bid, vel, 0)
            omega, v_o = vel[:3], vel[3:]
            v_c = v_o + np.cross(omega, rho)
            axle = d.xmat[bid].reshape(3, 3)[:, 1]
            a = axle[:2] / np.linalg.norm(axle[:2])
            lateral[k, w] = v_c[0] * a[0] + v_c[1] * a[1]
            rolling[k, w] = v_c[0] * a[1] - v_c[1] * a[0]
            travel[w] += math.hypot(v_o[0], v_o[1]) * DT_S
        min_height = min(min_height, float(d.xpos[robot.base_body][2]))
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
        "final_pose": robot.pose(d),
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
    coords = x[:n_c]
    p0 = np.asarray(robot.drive.axle_midpoint_m)
    c, s = math.cos(coords[2]), math.sin(coords[2])
    pose = (coords[0] + c * p0[0] - s * p0[1], coords[1] + s * p0[0] + c * p0[1], float(coords[2]))
    return {"wall_s_per_sim_s": wall / duration_s, "final_pose": tuple(float(x) for x in pose)}


def _pose_gap(a: tuple[float, float, float], b: tuple[float, float, float]) -> dict[str, float]:
    return {
        "position_m": math.hypot(a[0] - b[0], a[1] - b[1]),
        "heading_rad": abs(math.remainder(a[2] - b[2], 2.0 * math.pi)),
    }


NOTE = (
    "MuJoCo's wheels are soft frictional contacts (penetration, friction cone, they can slide); mobman solves "
    "the exact rolling constraints (v = S nu), so its wheel slip is zero by construction. MuJoCo steps with "
    "semi-implicit Euler, mobman with RK4 (four dynamics evaluations per step)."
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
        return {"status": "skipped", "reason": f"mujoco is not installed ({exc}); install it with pip install mujoco"}
    law = SimpleLaw()
    euler = MujocoRobot("Euler")
    rk4 = MujocoRobot("RK4")
    out: dict[str, Any] = {
        "status": "ok",
        "mujoco_version": mujoco.__version__,
        "duration_s": duration_s,
        "timestep_s": DT_S,
        "note": NOTE,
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
        mj_euler = time_mujoco(euler, duration_s, lw)
        mj_rk4 = time_mujoco(rk4, duration_s, lw)
        plants = {b: mobman_plant(duration_s, lw, b) for b in out["mobman_backends"]}
        plant = plants[out["mobman_backends"][0]]  # the one simulations use
        slip = mujoco_slip(euler, duration_s, lw)
        mj_wall = mj_euler["python_loop_wall_s_per_sim_s"]
        mj_rk4_wall = mj_rk4["python_loop_wall_s_per_sim_s"]
        out[name] = {
            "mujoco_euler": mj_euler,
            "mujoco_rk4": mj_rk4,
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
