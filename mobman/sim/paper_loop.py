"""Paper mode as in the seed: the platform's Pr follows the end effector, the arm is kinematic.

Each control period the end-effector target is read at the current time only; the kinematic arm
(two-link inverse kinematics on the elbow branch it started on) puts the end effector on it, and
the platform-only law of :class:`mobman.backends.paper_mode.PaperModeModel` drives Pr onto the
measured end effector; the platform is then integrated (RK4, closed form) with the torques held.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobman import se2
from mobman._types import FloatArray
from mobman.backends.paper_mode import PaperModeModel
from mobman.control.gains import Gains
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.core.outputs import check_reference_point_regular, reference_point
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.errors import ReachError
from mobman.paths import PathSource, float_sampler
from mobman.sim.logs import RowRecorder, named_log
from mobman.sim.options import DIVERGENCE_BOUND, SimulationOptions, check_finite
from mobman.sim.record import PaperArm, RunLabel, record_for
from mobman.sim.runner import Simulation, Step
from mobman.sim.spec import LawSpec, RunSpec

#: Columns of a paper-mode log row: time, platform coordinates, wheel rates, torques, Pr, target
#: (= end effector) position and velocity, sigma_min.
PAPER_COLUMNS = (
    "t", "x", "y", "heading", "wheel_r", "wheel_l", "nu_r", "nu_l", "tau_r", "tau_l",
    "pr_x", "pr_y", "target_x", "target_y", "target_vx", "target_vy", "sigma_min",
)  # fmt: skip


def build_paper_mode(
    robot: MobileManipulator,
    path: PathSource,
    reference_point_m: ArrayLike,
    *,
    gains: Gains | None = None,
    initial_coords: FloatArray | None = None,
    options: SimulationOptions | None = None,
    label: RunLabel | None = None,
) -> Simulation:
    """Paper mode as in the seed, built: inspect its parts, then call :meth:`Simulation.run`.

    Args:
        robot: a robot with a planar two-link arm (e.g. :func:`mobman.description.robots.paper_robot`).
        path: the end-effector path, sampled only at the current time.
        reference_point_m: Pr (x, y) in the platform frame [m].
        gains: Kp, Kd of eq. (23) (default 4, 4).
        initial_coords: minimal coordinates at t = 0 (default: platform at the origin heading +X,
            arm in its preferred configuration); the platform starts at rest.
        options: duration, rate, logging.
        label: the caller's names for the run (case, title, path; :class:`mobman.sim.record.RunLabel`), kept in
            its record.

    Raises:
        SingularityError: ``reference_point_m`` on the wheel axle line.
        ReachError: the target left the arm's workspace (with the partial log).
        SimulationError: the state became non-finite (with the partial log).
    """
    spec = RunSpec(
        robot, path, LawSpec(reference_point_m, gains=gains), mode="paper", options=options or SimulationOptions(),
        initial_coords=initial_coords, label=label or RunLabel(),
    )  # fmt: skip
    return build_paper(spec)


def build_paper(spec: RunSpec) -> Simulation:
    """The paper-mode simulation of ``spec``.

    ``spec.mode == "paper"``, checked when it was made (:func:`mobman.sim.spec.check_spec`).
    """
    robot, path, opts, label = spec.robot, spec.path, spec.options, spec.label
    assert spec.law.gains is None or isinstance(spec.law.gains, Gains)  # check_spec made sure
    gains = spec.law.gains or Gains()
    arm = PlanarTwoLinkArm.from_robot(robot)
    pr_platform = np.array(spec.law.reference_point_m)
    check_reference_point_regular(robot, reference_point(*pr_platform))
    dynamics = ReducedDynamics(robot, "paper")
    model = PaperModeModel(dynamics, (float(pr_platform[0]), float(pr_platform[1])), gains)
    coords = spec.start_coords()
    wheel_r, wheel_l = (int(i) for i in robot.wheel_v_indices)
    elbow = 1.0 if coords[robot.arm_v_indices][1] >= 0 else -1.0
    info = record_for(
        robot, "paper", pr_platform, opts, label, gains=gains, max_manipulability=arm.max_manipulability,
        arm=PaperArm(arm.l1, arm.l2, (arm.base_m[0], arm.base_m[1]), elbow),
    )  # fmt: skip
    derive = functools.partial(
        _paper_log,
        robot,
        robot.velocity_index_map(dynamics.robot),
        arm,
        elbow,
        np.asarray(dynamics.constraints.base_from_wheels),
    )
    recorder = RowRecorder(opts.n_logged, dict.fromkeys(PAPER_COLUMNS, 1), derive)
    # the plant state in plain floats, PlatformState-ordered (see mobman.backends.paper_mode)
    state = (*(float(coords[i]) for i in (0, 1, 2, wheel_r, wheel_l)), 0.0, 0.0)
    return Simulation(
        mode="paper",
        robot=robot,
        plant=model,
        controller=model,
        sensor=None,
        recorder=recorder,
        options=opts,
        info=info,
        initial_state=state,
        make_step=functools.partial(_make_paper_step, path, arm),
    )


def _make_paper_step(path: PathSource, arm: PlanarTwoLinkArm, sim: Simulation, near_singular: list[float]) -> Step:
    """The paper-mode control period, in plain floats (a NumPy call costs more than its arithmetic here)."""
    model: PaperModeModel = sim.controller
    state = [sim.initial_state]
    law, rk4 = model.law_tuple, model.rk4_tuple
    sample = float_sampler(path, 2)
    bx, by = (float(v) for v in arm.base_m)
    reach_lo2, reach_hi2 = (r * r for r in arm.reach_m)
    cos, sin, rotate_xy, unrotate_xy = math.cos, math.sin, se2.rotate_xy, se2.unrotate_xy
    opts = sim.options
    dt, n_steps, log_every, add_row = opts.dt_s, opts.n_steps, opts.log_every, sim.recorder.add_row
    sigma_warning, substeps = opts.sigma_warning, opts.substeps
    h = dt / substeps

    def step(k: int, t: float) -> None:
        s = state[0]
        (px, py), vel, acc = sample(t)
        x, y, ph = s[0], s[1], s[2]
        c, sn = cos(ph), sin(ph)
        # the target relative to the arm's first joint, platform frame; the kinematic arm's exact inverse
        # kinematics puts the end effector on any target in reach (its angles are derived with the log)
        ox, oy = rotate_xy(c, sn, bx, by)
        relx, rely = unrotate_xy(c, sn, px - x - ox, py - y - oy)
        if not reach_lo2 <= relx * relx + rely * rely <= reach_hi2:
            raise ReachError.out_of_reach(math.hypot(relx, rely), arm.reach_m, t)
        tau_r, tau_l, _, _, pr_x, pr_y, _, _, sigma_min, _ = law(x, y, ph, s[5], s[6], (px, py), vel, acc)
        if sigma_min < sigma_warning:
            near_singular.append(t)
        if k % log_every == 0 or k == n_steps:
            add_row((t, x, y, ph, s[3], s[4], s[5], s[6], tau_r, tau_l, pr_x, pr_y, px, py, vel[0], vel[1],
                     sigma_min))  # fmt: skip
        if k < n_steps:
            new = rk4(s, tau_r, tau_l, h)
            for _ in range(substeps - 1):
                new = rk4(new, tau_r, tau_l, h)
            if not sum(map(abs, new)) <= DIVERGENCE_BOUND:  # False for NaN too; the exact test follows
                check_finite(t + dt, np.array(new))
            state[0] = new

    return step


def _paper_log(
    robot: MobileManipulator,
    to_full: NDArray[np.intp],
    arm: PlanarTwoLinkArm,
    elbow: float,
    base_from_wheels: FloatArray,
    raw: dict[str, FloatArray],
) -> dict[str, FloatArray]:
    """The named paper-mode log from the raw columns, vectorized.

    The kinematic arm's angles and rates are derived here, from the target and the platform pose, as the loop placed the
    end effector.
    """
    n = len(raw["t"])
    platform = robot.platform_only()
    pc = np.zeros((n, platform.nv))
    pc[:, 0], pc[:, 1], pc[:, 2] = raw["x"], raw["y"], raw["heading"]
    pc[:, platform.wheel_v_indices[0]], pc[:, platform.wheel_v_indices[1]] = raw["wheel_r"], raw["wheel_l"]
    x, y, heading = raw["x"], raw["y"], raw["heading"]
    base = np.asarray(arm.base_m)
    target = np.column_stack([raw["target_x"], raw["target_y"]])
    rel = se2.world_to_platform(x, y, heading, target) - base
    theta = arm.inverse_batch(rel, elbow)
    coords = np.zeros((n, robot.nv))
    coords[:, to_full] = pc
    coords[:, robot.arm_v_indices] = theta
    nu = np.column_stack([raw["nu_r"], raw["nu_l"]])
    v_base = nu @ base_from_wheels.T
    # arm rates of the kinematic arm: the target's velocity relative to the platform, in its frame,
    # rel' = R^T p' - v_xy - omega J (mount + rel) with J (x, y) = (-y, x), then J_arm^-1 rel'
    lever = base + rel
    target_v_platform = se2.unrotate(heading, np.column_stack([raw["target_vx"], raw["target_vy"]]))
    rel_dot = target_v_platform - v_base[:, :2] + v_base[:, 2:3] * np.column_stack([lever[:, 1], -lever[:, 0]])
    v_full = np.zeros((n, robot.nv))
    v_full[:, :3] = v_base
    v_full[:, robot.wheel_v_indices] = nu
    v_full[:, robot.arm_v_indices] = arm.joint_rates_batch(theta, rel_dot)
    pr = np.column_stack([raw["pr_x"], raw["pr_y"]])
    ee = se2.platform_to_world(x, y, heading, base + arm.forward_batch(theta))  # the kinematic arm's end effector
    return named_log(
        robot,
        t=raw["t"],
        coords=coords,
        v=v_full,
        nu=nu,
        tau=np.column_stack([raw["tau_r"], raw["tau_l"]]),
        base_velocity=v_base,
        pr=pr,
        ee=ee,
        ee_des=target,
        y=pr,
        y_des=target,  # Pr's target: the end effector, placed on the path target by the arm
        manipulability=arm.l1 * arm.l2 * np.abs(np.sin(theta[:, 1])),
        sigma_min=raw["sigma_min"],
    )
