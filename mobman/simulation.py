"""The simulation loop: a controller at a fixed rate driving the full reduced dynamics.

The loop is thin on purpose; the maths lives in :mod:`mobman.control`,
:mod:`mobman.dynamics` and :mod:`mobman.integrators`. Each control period:

1. read the target of the end-effector path at the current time only;
2. move the arm (paper mode: kinematically, two-link inverse kinematics on the
   elbow branch it started on);
3. compute the platform torques from the measured end-effector position,
   velocity and acceleration (Pr must follow the end effector);
4. log the sample;
5. integrate the plant over one period with the torques held (RK4).

Failures never lose the log: a :class:`SimulationError` (or
:class:`ReachError`) carries the result up to the failing sample in
``partial_result``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from tqdm.auto import tqdm

from mobman._validation import finite_array, finite_float
from mobman.control import Gains, LinearizingController
from mobman.dynamics import ReducedDynamics
from mobman.errors import InputError, MobmanError, ReachError, SimulationError, SingularityError
from mobman.integrators import integrate
from mobman.model import FloatArray, MobileManipulator
from mobman.outputs import OutputMap, check_reference_point_regular, reference_point
from mobman.paper_coordinates import platform_parameters, to_paper
from mobman.paths import PathSource, checked_sample
from mobman.planar_arm import PlanarTwoLinkArm
from mobman.results import SimulationResult


@dataclass(frozen=True)
class SimulationOptions:
    """How a run is simulated.

    Attributes:
        duration_s: simulated time [s] (> 0).
        control_rate_hz: control rate [Hz] (> 0); torques are held between samples.
        substeps: RK4 steps per control period (>= 1).
        log_every: keep one control sample in ``log_every`` (>= 1); the last sample is always kept.
        progress: show a progress bar.
        sigma_warning: a smallest singular value of Phi below this is reported as near-singular.
    """

    duration_s: float = 10.0
    control_rate_hz: float = 1000.0
    substeps: int = 1
    log_every: int = 1
    progress: bool = False
    sigma_warning: float = 1e-3

    def __post_init__(self) -> None:
        finite_float("duration_s", self.duration_s, positive=True)
        finite_float("control_rate_hz", self.control_rate_hz, positive=True)
        for name in ("substeps", "log_every"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"{name} must be an integer >= 1, got {value!r}")
        finite_float("sigma_warning", self.sigma_warning, nonnegative=True)

    @property
    def dt_s(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate_hz

    @property
    def n_steps(self) -> int:
        """Number of control periods."""
        return int(round(self.duration_s * self.control_rate_hz))


class _Recorder:
    """Pre-allocated log arrays, filled sample by sample."""

    def __init__(self, n: int, shapes: Mapping[str, tuple[int, ...]]):
        self.arrays = {k: np.zeros((n, *s)) for k, s in shapes.items()}
        self.n = 0

    def add(self, values: Mapping[str, Any]) -> None:
        for k, arr in self.arrays.items():
            arr[self.n] = values[k]
        self.n += 1

    def log(self) -> dict[str, FloatArray]:
        return {k: v[: self.n].copy() for k, v in self.arrays.items()}


def _platform_index_map(robot: MobileManipulator, platform: MobileManipulator) -> FloatArray:
    """For each velocity index of ``platform``, the index of the same coordinate in ``robot``."""
    idx = np.zeros(platform.nv, dtype=int)
    for jid in range(1, platform.model.njoints):
        jp = platform.model.joints[jid]
        jr = robot.model.joints[robot.model.getJointId(platform.model.names[jid])]
        idx[jp.idx_v : jp.idx_v + jp.nv] = np.arange(jr.idx_v, jr.idx_v + jr.nv)
    return idx


def _world_point(coords: FloatArray, point_platform: ArrayLike) -> FloatArray:
    point_platform = np.asarray(point_platform)
    c, s = math.cos(coords[2]), math.sin(coords[2])
    return np.array(
        [
            coords[0] + c * point_platform[0] - s * point_platform[1],
            coords[1] + s * point_platform[0] + c * point_platform[1],
        ]
    )


def simulate_paper_mode(
    robot: MobileManipulator,
    path: PathSource,
    reference_point_m: ArrayLike,
    *,
    gains: Gains | None = None,
    initial_coords: FloatArray | None = None,
    options: SimulationOptions | None = None,
    metadata: Mapping[str, Any] | None = None,
) -> SimulationResult:
    """Coordinated motion as in the seed: the platform's Pr follows the end effector, the arm is kinematic.

    Args:
        robot: a robot with a planar two-link arm (e.g. :func:`mobman.robots.paper_robot`).
        path: the end-effector path, sampled only at the current time.
        reference_point_m: Pr (x, y) in the platform frame [m].
        gains: Kp, Kd of eq. (23) (default 4, 4).
        initial_coords: minimal coordinates at t = 0 (default: platform at the origin heading +X,
            arm in its preferred configuration); the platform starts at rest.
        options: duration, rate, logging.
        metadata: extra entries for the result's metadata.

    Raises:
        SingularityError: ``reference_point_m`` on the wheel axle line.
        ReachError: the target left the arm's workspace (with the partial log).
        SimulationError: the state became non-finite (with the partial log).
    """
    opts = options or SimulationOptions()
    gains = gains or Gains()
    arm = PlanarTwoLinkArm.from_robot(robot)
    pr_platform = finite_array("reference_point_m", reference_point_m, (2,))
    pr_output = reference_point(*pr_platform)
    check_reference_point_regular(robot, pr_output)
    dynamics = ReducedDynamics(robot, "paper")
    platform = dynamics.robot
    outputs = OutputMap(platform, [pr_output], dynamics.S)
    controller = LinearizingController(dynamics, outputs, gains)

    coords = (
        robot.neutral_coordinates(arm=arm.preferred_configuration())
        if initial_coords is None
        else finite_array("initial_coords", initial_coords, (robot.nv,)).copy()
    )
    to_full = _platform_index_map(robot, platform)
    pc = coords[to_full].copy()
    nu: FloatArray = np.zeros(platform.n_nu)
    arm_idx = robot.arm_v_indices
    elbow = 1.0 if coords[arm_idx][1] >= 0 else -1.0
    p0_platform = np.asarray(robot.drive.axle_midpoint_m)
    pc_platform = np.asarray(robot.platform_com_m)
    base_from_wheels = dynamics.constraints.base_from_wheels
    dt = opts.dt_s
    n_steps = opts.n_steps
    n_log = n_steps // opts.log_every + 2
    rec = _Recorder(
        n_log,
        {
            "t": (),
            "q": (robot.nq,),
            "coords": (robot.nv,),
            "q_paper": (5,),
            "nu": (2,),
            "tau": (2,),
            "y": (2,),
            "y_des": (2,),
            "ee": (2,),
            "ee_des": (2,),
            "pr": (2,),
            "p0": (2,),
            "pc": (2,),
            "v_p0": (),
            "manipulability": (),
            "arm_q": (2,),
            "sigma_min": (),
        },
    )
    meta: dict[str, Any] = {
        "mode": "paper",
        "robot": robot.name,
        "platform_parameters": platform_parameters(robot),
        "reference_point_platform_m": pr_platform.tolist(),
        "reference_point_pc_frame_m": (pr_platform - pc_platform).tolist(),
        "gains": {"kp": np.asarray(gains.kp).tolist(), "kd": np.asarray(gains.kd).tolist()},
        "control_rate_hz": opts.control_rate_hz,
        "options": asdict(opts),
        "integrator": f"RK4, {opts.substeps} step(s) per control period, torques held",
        "arm": {"l1": arm.l1, "l2": arm.l2, "base_platform_m": list(arm.base_m), "elbow_sign": elbow},
        "max_manipulability": arm.max_manipulability,
        **(dict(metadata) if metadata else {}),
    }
    near_singular: list[float] = []

    def result(completed: bool, stop: str | None = None) -> SimulationResult:
        m = dict(meta)
        m["near_singular_samples"] = len(near_singular)
        m["first_near_singular_time_s"] = near_singular[0] if near_singular else None
        if stop:
            m["stopped"] = stop
        return SimulationResult(log=rec.log(), metadata=m, robot=robot, completed=completed)

    bar = tqdm(total=n_steps, desc="simulating", unit="step", disable=not opts.progress, leave=False)
    k = 0
    try:
        for k in range(n_steps + 1):
            t = k * dt
            target = checked_sample(path, t, 2)
            mount = _world_point(pc, arm.base_m)
            c, s = math.cos(pc[2]), math.sin(pc[2])
            rel_world = target.position - mount
            rel = np.array([c * rel_world[0] + s * rel_world[1], -s * rel_world[0] + c * rel_world[1]])
            theta = arm.inverse(rel, elbow)
            if theta is None:
                dist = float(np.linalg.norm(rel))
                lo, hi = arm.reach_m
                raise ReachError(
                    f"end-effector target out of the arm's reach at t = {t:.4f} s: it is {dist:.4f} m from the "
                    f"arm's first joint, the arm reaches [{lo:.4f}, {hi:.4f}] m "
                    f"({dist - hi:.4f} m too far)"
                    if dist > hi
                    else f"end-effector target out of the arm's reach at t = {t:.4f} s: it is {dist:.4f} m from the "
                    f"arm's first joint, closer than the arm's minimum reach {lo:.4f} m",
                    time_s=t,
                    distance_m=dist,
                    reach_m=(lo, hi),
                )
            coords[to_full] = pc
            coords[arm_idx] = theta
            ee = _world_point(pc, np.asarray(arm.base_m) + arm.forward(theta))
            q_platform = platform.configuration(pc)
            try:
                ctrl = controller.compute(q_platform, nu, ee, target.velocity, target.acceleration)
            except SingularityError as exc:
                raise SimulationError(f"decoupling matrix singular at t = {t:.4f} s: {exc}", time_s=t) from None
            if ctrl.sigma_min < opts.sigma_warning:
                near_singular.append(t)
            v_base = base_from_wheels @ nu
            if k % opts.log_every == 0 or k == n_steps:
                rec.add(
                    {
                        "t": t,
                        "q": robot.configuration(coords),
                        "coords": coords,
                        "q_paper": to_paper(robot, coords),
                        "nu": nu,
                        "tau": ctrl.tau,
                        "y": ctrl.outputs.y,
                        "y_des": ee,
                        "ee": ee,
                        "ee_des": target.position,
                        "pr": ctrl.outputs.y,
                        "p0": _world_point(pc, p0_platform),
                        "pc": _world_point(pc, pc_platform),
                        "v_p0": v_base[0] - v_base[2] * p0_platform[1],
                        "manipulability": arm.manipulability(theta),
                        "arm_q": theta,
                        "sigma_min": ctrl.sigma_min,
                    }
                )
            if k == n_steps:
                break
            pc, nu = integrate(dynamics, pc, nu, ctrl.tau, dt, opts.substeps)
            if not (np.all(np.isfinite(pc)) and np.all(np.isfinite(nu))):
                raise SimulationError(f"the simulation diverged: non-finite state at t = {t + dt:.4f} s", time_s=t + dt)
            bar.update(1)
    except SimulationError as exc:
        exc.partial_result = result(False, str(exc))
        raise
    except MobmanError as exc:
        raise SimulationError(
            f"at t = {k * dt:.4f} s: {exc}", time_s=k * dt, partial_result=result(False, str(exc))
        ) from exc
    finally:
        bar.close()
    return result(True)
