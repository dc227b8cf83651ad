"""The simulation loops: a controller at a fixed rate driving the full reduced dynamics.

The loops are thin on purpose; the maths lives in :mod:`mobman.control.linearizing`,
:mod:`mobman.control.whole_body`, :mod:`mobman.core.dynamics` and :mod:`mobman.sim.integrators`.
Each control period:

1. read the target of the end-effector path at the current time only;
2. compute the torques: in paper mode, move the arm kinematically (two-link
   inverse kinematics on the elbow branch it started on) and drive Pr onto the
   measured end effector with the platform-only model; in full mode, the
   whole-body law of :mod:`mobman.control.whole_body` on the coupled model;
3. log the sample;
4. integrate the plant over one period with the torques held (RK4).

Failures never lose the log: a :class:`SimulationError` (or
:class:`ReachError`) carries the result up to the failing sample in
``partial_result``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from tqdm import tqdm

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.backends.native.model import BACKENDS, Backend, native_model
from mobman.backends.paper_mode import PaperModeModel
from mobman.control.gains import Gains
from mobman.control.whole_body import Compensation, CoordinationGains, WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.core.outputs import OutputMap, check_reference_point_regular, reference_point
from mobman.core.paper_coordinates import platform_parameters, to_paper
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.core.preferred import manipulability
from mobman.errors import InputError, MobmanError, ReachError, SimulationError, SingularityError
from mobman.paths import PathSource, checked_sample, float_sampler
from mobman.sim.faults import Faults, Sensor, controller_robot, plant_robot, torque_limits
from mobman.sim.integrators import integrate_state
from mobman.sim.results import SimulationResult


@dataclass(frozen=True)
class SimulationOptions:
    """How a run is simulated.

    Attributes:
        duration_s: simulated time [s] (> 0).
        control_rate_hz: control rate [Hz] (> 0); torques are held between samples.
        substeps: RK4 steps per control period (>= 1).
        log_every: keep one control sample in ``log_every`` (>= 1); the last sample is always kept.
        progress: show a progress bar.
        sigma_warning: a smallest singular value of Phi below this is reported as near-singular
            (the controller's damped least squares starts at 0.01 too).
        backend: who computes the full-mode plant (RK4) and the whole-body law: ``"auto"`` (the
            compiled kernels of :mod:`mobman.backends.native` when they are built, else Python),
            ``"native"`` (build them if needed, fail if impossible) or ``"python"``. Both do the
            same maths (logs agree to ~1e-12); the run's metadata says which one ran. Paper mode
            always uses its closed form.
    """

    duration_s: float = 10.0
    control_rate_hz: float = 1000.0
    substeps: int = 1
    log_every: int = 1
    progress: bool = False
    sigma_warning: float = 1e-2
    backend: Backend = "auto"

    def __post_init__(self) -> None:
        finite_float("duration_s", self.duration_s, positive=True)
        finite_float("control_rate_hz", self.control_rate_hz, positive=True)
        for name in ("substeps", "log_every"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"{name} must be an integer >= 1, got {value!r}")
        finite_float("sigma_warning", self.sigma_warning, nonnegative=True)
        if self.backend not in BACKENDS:
            raise InputError(f"backend must be one of {BACKENDS}, got {self.backend!r}")

    @property
    def dt_s(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate_hz

    @property
    def n_steps(self) -> int:
        """Number of control periods."""
        return int(round(self.duration_s * self.control_rate_hz))


class _RowRecorder:
    """One pre-allocated float matrix, a row per logged sample of named column groups; the named log
    is derived from the filled rows when it is read, so the inner loop only copies its raw numbers.

    Args:
        n: rows to allocate.
        columns: name -> width; a width-1 column reads as a 1-D array, a wider one as (N, width).
        derive: the named log (:data:`mobman.sim.results.LOG_FIELDS`) from the raw columns.
    """

    def __init__(
        self,
        n: int,
        columns: Mapping[str, int],
        derive: Callable[[dict[str, FloatArray]], dict[str, FloatArray]],
    ):
        self.rows = np.zeros((n, sum(columns.values())))
        self.slices: dict[str, slice] = {}
        start = 0
        for name, width in columns.items():
            self.slices[name] = slice(start, start + width)
            start += width
        self._parts = tuple(self.slices.values())
        self.derive = derive
        self.n = 0

    def add_row(self, row: Sequence[float]) -> None:
        """One row of floats, all columns in order."""
        self.rows[self.n] = row
        self.n += 1

    def add_parts(self, parts: Sequence[Any]) -> None:
        """One row given per column group (scalars or arrays), in order."""
        row = self.rows[self.n]
        for sl, value in zip(self._parts, parts):
            row[sl] = value
        self.n += 1

    def log(self) -> dict[str, FloatArray]:
        filled = self.rows[: self.n]
        raw: dict[str, FloatArray] = {
            name: filled[:, sl.start] if sl.stop - sl.start == 1 else filled[:, sl] for name, sl in self.slices.items()
        }
        return self.derive(raw)


class _Run:
    """What every run shares: the recorder, the metadata, near-singular reports and failure handling."""

    def __init__(
        self,
        robot: MobileManipulator,
        opts: SimulationOptions,
        meta: dict[str, Any],
        recorder: _RowRecorder,
    ):
        self.robot = robot
        self.opts = opts
        self.rec = recorder
        self.meta = meta
        self.near_singular: list[float] = []

    @staticmethod
    def n_logged(opts: SimulationOptions) -> int:
        """Rows a recorder needs (the first sample, one in ``log_every``, and the last)."""
        return opts.n_steps // opts.log_every + 2

    def note_sigma(self, t: float, sigma_min: float) -> None:
        if sigma_min < self.opts.sigma_warning:
            self.near_singular.append(t)

    def result(self, completed: bool, stop: str | None = None) -> SimulationResult:
        m = dict(self.meta)
        m["near_singular_samples"] = len(self.near_singular)
        m["first_near_singular_time_s"] = self.near_singular[0] if self.near_singular else None
        if stop:
            m["stopped"] = stop
        return SimulationResult(log=self.rec.log(), metadata=m, robot=self.robot, completed=completed)

    def drive(self, step: Callable[[int, float], None]) -> SimulationResult:
        """Call ``step(k, t)`` for k = 0..n_steps; errors come back with the partial log attached."""
        opts = self.opts
        bar = tqdm(total=opts.n_steps, desc="simulating", unit="step", disable=not opts.progress, leave=False)
        t = 0.0
        chunk = max(1, opts.n_steps // 200)  # a bar update every step would cost more than a paper-mode step
        try:
            for k in range(opts.n_steps + 1):
                t = k * opts.dt_s
                step(k, t)
                if k % chunk == 0:
                    bar.update(k - bar.n)
            bar.update(opts.n_steps - bar.n)
        except SimulationError as exc:
            exc.partial_result = self.result(False, str(exc))
            raise
        except SingularityError as exc:
            raise SimulationError(
                f"decoupling matrix singular at t = {t:.4f} s: {exc}",
                time_s=t,
                partial_result=self.result(False, str(exc)),
            ) from None
        except MobmanError as exc:
            raise SimulationError(
                f"at t = {t:.4f} s: {exc}", time_s=t, partial_result=self.result(False, str(exc))
            ) from exc
        finally:
            bar.close()
        return self.result(True)


#: A state entry beyond this magnitude [m, rad, m/s, rad/s] counts as divergence: nothing physical
#: in a mobile manipulator gets there, and stopping early keeps overflow out of the log.
DIVERGENCE_BOUND = 1e9


def _check_finite(t: float, *arrays: FloatArray) -> None:
    for a in arrays:
        if np.abs(a).max() <= DIVERGENCE_BOUND:  # one reduction; False for NaN as well
            continue
        if not np.all(np.isfinite(a)):
            raise SimulationError(f"the simulation diverged: non-finite state at t = {t:.4f} s", time_s=t)
        if np.abs(a).max() > DIVERGENCE_BOUND:
            raise SimulationError(
                f"the simulation diverged: state entry {np.abs(a).max():.3g} beyond {DIVERGENCE_BOUND:g} "
                f"at t = {t:.4f} s",
                time_s=t,
            )


def _common_metadata(
    robot: MobileManipulator,
    mode: str,
    pr_platform: FloatArray,
    opts: SimulationOptions,
    extra: Mapping[str, Any] | None,
) -> dict[str, Any]:
    return {
        "mode": mode,
        "robot": robot.name,
        "platform_parameters": platform_parameters(robot),
        "reference_point_platform_m": pr_platform.tolist(),
        "reference_point_pc_frame_m": (pr_platform - np.asarray(robot.platform_com_m)).tolist(),
        "control_rate_hz": opts.control_rate_hz,
        "options": asdict(opts),
        "integrator": f"RK4, {opts.substeps} step(s) per control period, torques held",
        **(dict(extra) if extra else {}),
    }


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
        robot: a robot with a planar two-link arm (e.g. :func:`mobman.description.robots.paper_robot`).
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
    model = PaperModeModel(dynamics, (float(pr_platform[0]), float(pr_platform[1])), gains)

    coords = (
        robot.neutral_coordinates(arm=arm.preferred_configuration())
        if initial_coords is None
        else finite_array("initial_coords", initial_coords, (robot.nv,)).copy()
    )
    to_full = robot.velocity_index_map(dynamics.robot)
    wheel_r, wheel_l = (int(i) for i in robot.wheel_v_indices)
    arm_idx = robot.arm_v_indices
    elbow = 1.0 if coords[arm_idx][1] >= 0 else -1.0
    meta = _common_metadata(robot, "paper", pr_platform, opts, metadata)
    meta.update(
        {
            "gains": gains.as_dict(),
            "arm": {"l1": arm.l1, "l2": arm.l2, "base_platform_m": list(arm.base_m), "elbow_sign": elbow},
            "max_manipulability": arm.max_manipulability,
        }
    )
    derive = functools.partial(
        _paper_log, robot, to_full, arm, elbow, np.asarray(dynamics.constraints.base_from_wheels)
    )
    run = _Run(robot, opts, meta, _RowRecorder(_Run.n_logged(opts), dict.fromkeys(_PAPER_COLUMNS, 1), derive))

    # the inner loop in plain floats: the state is a PlatformState-ordered tuple (see mobman.backends.paper_mode)
    state = [(*(float(coords[i]) for i in (0, 1, 2, wheel_r, wheel_l)), 0.0, 0.0)]
    law, rk4 = model.law_tuple, model.rk4_tuple
    sample = float_sampler(path, 2)
    bx, by = (float(v) for v in arm.base_m)
    reach_lo2, reach_hi2 = (r * r for r in arm.reach_m)
    cos, sin = math.cos, math.sin
    dt, n_steps, log_every, add_row = opts.dt_s, opts.n_steps, opts.log_every, run.rec.add_row
    sigma_warning, substeps = opts.sigma_warning, opts.substeps
    h = dt / substeps

    def step(k: int, t: float) -> None:
        s = state[0]
        (px, py), vel, acc = sample(t)
        x, y, ph = s[0], s[1], s[2]
        c, sn = cos(ph), sin(ph)
        # target relative to the arm's first joint, platform frame; the kinematic arm's exact inverse
        # kinematics puts the end effector on any target in reach (its angles are derived with the log)
        wx, wy = px - (x + c * bx - sn * by), py - (y + sn * bx + c * by)
        relx, rely = c * wx + sn * wy, c * wy - sn * wx
        if not reach_lo2 <= relx * relx + rely * rely <= reach_hi2:
            _raise_out_of_reach(arm, relx, rely, t)
        out = law(x, y, ph, s[5], s[6], (px, py), vel, acc)
        if out[8] < sigma_warning:
            run.note_sigma(t, out[8])
        if k % log_every == 0 or k == n_steps:
            add_row((t, x, y, ph, s[3], s[4], s[5], s[6], out[0], out[1], out[4], out[5], px, py, vel[0], vel[1],
                     out[8]))  # fmt: skip
        if k < n_steps:
            new = rk4(s, out[0], out[1], h)
            for _ in range(substeps - 1):
                new = rk4(new, out[0], out[1], h)
            if not sum(map(abs, new)) <= DIVERGENCE_BOUND:  # False for NaN too; the exact test follows
                _check_finite(t + dt, np.array(new))
            state[0] = new

    return run.drive(step)


#: Columns of a paper-mode log row: time, platform coordinates, wheel rates, torques, Pr, target
#: (= end effector) position and velocity, sigma_min.
_PAPER_COLUMNS = (
    "t", "x", "y", "heading", "wheel_r", "wheel_l", "nu_r", "nu_l", "tau_r", "tau_l",
    "pr_x", "pr_y", "target_x", "target_y", "target_vx", "target_vy", "sigma_min",
)  # fmt: skip


def _raise_out_of_reach(arm: PlanarTwoLinkArm, relx: float, rely: float, t: float) -> None:
    dist = math.hypot(relx, rely)
    lo, hi = arm.reach_m
    where = f"{dist - hi:.4f} m too far" if dist > hi else f"closer than the minimum reach {lo:.4f} m"
    raise ReachError(
        f"end-effector target out of the arm's reach at t = {t:.4f} s: it is {dist:.4f} m from the "
        f"arm's first joint, the arm reaches [{lo:.4f}, {hi:.4f}] m ({where})",
        time_s=t,
        distance_m=dist,
        reach_m=(lo, hi),
    )


def _platform_to_world(x: FloatArray, y: FloatArray, c: FloatArray, s: FloatArray, point: ArrayLike) -> FloatArray:
    """World (x, y) [m], (N, 2), of a point fixed in the platform frame, (2,), or one per sample, (N, 2),
    for platform poses (x, y) with heading cosines and sines (c, s)."""
    p = np.asarray(point, dtype=float)
    px, py = p[..., 0], p[..., 1]
    return np.column_stack([x + c * px - s * py, y + s * px + c * py])


def _paper_log(
    robot: MobileManipulator,
    to_full: NDArray[np.intp],
    arm: PlanarTwoLinkArm,
    elbow: float,
    base_from_wheels: FloatArray,
    raw: dict[str, FloatArray],
) -> dict[str, FloatArray]:
    """The named paper-mode log (:data:`mobman.sim.results.LOG_FIELDS`) from the raw columns, vectorized."""
    n = len(raw["t"])
    platform = robot.platform_only()
    pc = np.zeros((n, platform.nv))
    pc[:, 0], pc[:, 1], pc[:, 2] = raw["x"], raw["y"], raw["heading"]
    pc[:, platform.wheel_v_indices[0]], pc[:, platform.wheel_v_indices[1]] = raw["wheel_r"], raw["wheel_l"]
    c, s = np.cos(raw["heading"]), np.sin(raw["heading"])
    # the target relative to the arm's first joint, platform frame (as in the loop), and the arm angles
    # of the kinematic arm that put the end effector there
    base = np.asarray(arm.base_m)
    wx = raw["target_x"] - (raw["x"] + c * base[0] - s * base[1])
    wy = raw["target_y"] - (raw["y"] + s * base[0] + c * base[1])
    rel = np.column_stack([c * wx + s * wy, -s * wx + c * wy])
    theta = arm.inverse_batch(rel, elbow)
    coords = np.zeros((n, robot.nv))
    coords[:, to_full] = pc
    coords[:, robot.arm_v_indices] = theta
    nu = np.column_stack([raw["nu_r"], raw["nu_l"]])
    v_base = nu @ base_from_wheels.T
    # arm rates of the kinematic arm: the target's velocity relative to the platform, in its frame,
    # rel' = R^T p' - v_xy - omega J (mount + rel) with J (x, y) = (-y, x), then J_arm^-1 rel'
    lever_x, lever_y = base[0] + rel[:, 0], base[1] + rel[:, 1]
    rel_dot = np.column_stack(
        [
            c * raw["target_vx"] + s * raw["target_vy"] - v_base[:, 0] + v_base[:, 2] * lever_y,
            -s * raw["target_vx"] + c * raw["target_vy"] - v_base[:, 1] - v_base[:, 2] * lever_x,
        ]
    )
    v_full = np.zeros((n, robot.nv))
    v_full[:, :3] = v_base
    v_full[:, robot.wheel_v_indices] = nu
    v_full[:, robot.arm_v_indices] = arm.joint_rates_batch(theta, rel_dot)

    def world(point: ArrayLike) -> FloatArray:
        return _platform_to_world(raw["x"], raw["y"], c, s, point)

    pr = np.column_stack([raw["pr_x"], raw["pr_y"]])
    target = np.column_stack([raw["target_x"], raw["target_y"]])
    ee = world(base + arm.forward_batch(theta))  # the end effector of the kinematic arm
    p0_platform = robot.drive.axle_midpoint_m
    return {
        "t": raw["t"].copy(),
        "q": robot.configuration_unchecked(coords),
        "coords": coords,
        "v": v_full,
        "q_paper": to_paper(robot, coords),
        "nu": nu,
        "tau": np.column_stack([raw["tau_r"], raw["tau_l"]]),
        "y": pr,
        "y_des": target,  # Pr's target: the end effector, placed on the path target by the arm
        "ee": ee,
        "ee_des": target.copy(),
        "pr": pr.copy(),
        "p0": world(p0_platform),
        "pc": world(robot.platform_com_m),
        "v_p0": v_base[:, 0] - v_base[:, 2] * p0_platform[1],
        "manipulability": arm.l1 * arm.l2 * np.abs(np.sin(theta[:, 1])),
        "arm_q": theta,
        "sigma_min": raw["sigma_min"].copy(),
    }


def simulate_full_mode(
    robot: MobileManipulator,
    path: PathSource,
    reference_point_m: ArrayLike,
    *,
    preferred_arm_q: ArrayLike,
    ee_dims: int | None = None,
    gains: CoordinationGains | None = None,
    compensation: Compensation = "full",
    weight: ArrayLike | None = None,
    initial_coords: FloatArray | None = None,
    options: SimulationOptions | None = None,
    faults: Faults | None = None,
    metadata: Mapping[str, Any] | None = None,
) -> SimulationResult:
    """Whole-body coordination on the coupled model (:mod:`mobman.control.whole_body`).

    The plant is the full reduced dynamics of ``robot`` (arm and platform
    coupled); inputs are the wheel and arm torques. The end effector tracks
    ``path``; Pr tracks the end effector.

    Args:
        robot: any mobile manipulator with arm joints.
        path: end-effector path, sampled at the current time only; its dimension is ``ee_dims``.
        reference_point_m: Pr (x, y) in the platform frame [m].
        preferred_arm_q: the arm posture of maximum manipulability (see :mod:`mobman.core.preferred`);
            held in the null space when the arm is redundant, and the start posture by default.
        ee_dims: 2 or 3 (default: 2 for a planar arm whose joints all turn about z, else 3).
        gains: :class:`CoordinationGains`.
        compensation: coupling used by the torque law ("full", "platform", "arm", "none").
        weight: W of the weighted least-norm inverse (default I).
        initial_coords: minimal coordinates at t = 0 (default: platform at the origin heading +X,
            arm at ``preferred_arm_q``); the robot starts at rest.
        options: duration, rate, logging.
        faults: sensor noise, torque saturation, payload, wrong wheel radius (:mod:`mobman.sim.faults`);
            the log holds the true state and the torques actually applied.
        metadata: extra entries for the result's metadata.
    """
    opts = options or SimulationOptions()
    faults = faults or Faults()
    pref = finite_array("preferred_arm_q", preferred_arm_q, (robot.n_arm,))
    dims = ee_dims if ee_dims is not None else _default_ee_dims(robot)
    if dims not in (2, 3):
        raise InputError(f"ee_dims must be 2 or 3, got {dims}")
    pr_platform = finite_array("reference_point_m", reference_point_m, (2,))
    plant = ReducedDynamics(plant_robot(robot, faults), "full")
    model_dyn = ReducedDynamics(controller_robot(robot, faults), "full")
    native_plant = native_model(plant.robot, plant.S, opts.backend)
    native_law = native_model(model_dyn.robot, model_dyn.S, opts.backend) if native_plant is not None else None
    controller = WholeBodyController(
        model_dyn,
        pr_platform,
        ee_dims=dims,
        gains=gains,
        preferred_arm_q=pref,
        weight=weight,
        compensation=compensation,
        native=native_law,
    )
    truth = controller.outputs if faults == Faults() else OutputMap(plant.robot, controller.outputs.outputs, plant.S)
    sensor = Sensor(faults)
    limits = torque_limits(robot) if faults.torque_saturation else None
    coords0 = (
        robot.neutral_coordinates(arm=pref)
        if initial_coords is None
        else finite_array("initial_coords", initial_coords, (robot.nv,))
    )
    arm_v = robot.arm_v_indices
    g = controller.gains
    meta = _common_metadata(robot, "full", pr_platform, opts, metadata)
    meta["backend"] = "python" if native_plant is None else "native"
    configuration: Callable[[FloatArray], FloatArray]
    if native_plant is not None:
        plant_step = functools.partial(native_plant.integrate_bounded, max_abs=DIVERGENCE_BOUND)
        configuration = native_plant.configuration  # the same map, one compiled call
    else:
        plant_step = functools.partial(_python_plant_step, plant)
        configuration = robot.configuration_unchecked
    data = robot.create_data()
    w_pref = manipulability(robot, data, robot.configuration(robot.neutral_coordinates(arm=pref)), dims)
    meta.update(
        {
            "compensation": compensation,
            "ee_dims": dims,
            "gains": {
                "end_effector": g.end_effector.as_dict(),
                "reference_point": g.reference_point.as_dict(),
                "posture_kp": g.posture_kp,
                "posture_kd": g.posture_kd,
            },
            "preferred_arm_q": pref.tolist(),
            "max_manipulability": w_pref,
            "redundant": controller.redundant,
            "weight": "identity" if weight is None else np.asarray(weight).tolist(),
            "faults": {**dataclasses.asdict(faults), "description": faults.describe()},
        }
    )
    n, n_nu, n_arm = robot.nv, robot.n_nu, robot.n_arm
    columns = {"t": 1, "coords": n, "nu": n_nu, "tau": n_nu, "y": dims + 2, "ee_des": dims, "ee_jacobian": dims * n_arm}
    columns["sigma_min"] = 1
    derive = functools.partial(_full_log, robot, plant, dims)
    run = _Run(robot, opts, meta, _RowRecorder(_Run.n_logged(opts), columns, derive))
    x = np.concatenate([coords0, np.zeros(n_nu)])  # the plant state (coords, nu) as one vector
    state = [x]
    s_matrix = plant.S
    exact_sensor = not faults.noisy
    dt, n_steps, log_every, substeps = opts.dt_s, opts.n_steps, opts.log_every, opts.substeps
    sigma_warning, add_parts = opts.sigma_warning, run.rec.add_parts

    def step(k: int, t: float) -> None:
        x = state[0]
        coords, nu = x[:n], x[n:]
        target = checked_sample(path, t, dims)
        q = configuration(coords)
        if exact_sensor:
            ctrl = controller.compute(q, nu, target, coords)
        else:
            seen_coords, seen_nu = sensor.measure(coords, nu)
            ctrl = controller.compute(configuration(seen_coords), seen_nu, target, seen_coords)
        tau = ctrl.tau if limits is None else np.clip(ctrl.tau, -limits, limits)
        if ctrl.sigma_min < sigma_warning:
            run.note_sigma(t, ctrl.sigma_min)
        if k % log_every == 0 or k == n_steps:
            out = ctrl.outputs if truth is controller.outputs else truth.evaluate(q, s_matrix.dot(nu))
            ee_jac = out.jacobian[:dims, arm_v].ravel()
            add_parts((t, coords, nu, tau, out.y, target.position, ee_jac, ctrl.sigma_min))
        if k < n_steps:
            new, bounded = plant_step(x, tau, dt, substeps)
            if not bounded:  # an entry beyond DIVERGENCE_BOUND or NaN; the exact test follows
                _check_finite(t + dt, new)
            state[0] = new

    return run.drive(step)


def _python_plant_step(
    plant: ReducedDynamics, x: FloatArray, tau: FloatArray, dt: float, substeps: int
) -> tuple[FloatArray, bool]:
    """The plant's RK4 in Python and whether the new state is finite and within DIVERGENCE_BOUND."""
    new = integrate_state(plant, x, tau, dt, substeps)
    return new, bool(abs(new).max() <= DIVERGENCE_BOUND)  # False for NaN too


def _full_log(
    robot: MobileManipulator, plant: ReducedDynamics, dims: int, raw: dict[str, FloatArray]
) -> dict[str, FloatArray]:
    """The named full-mode log (:data:`mobman.sim.results.LOG_FIELDS`) from the raw columns, vectorized."""
    coords, nu, y = raw["coords"], raw["nu"], raw["y"]
    n = len(raw["t"])
    c, s = np.cos(coords[:, 2]), np.sin(coords[:, 2])

    def world(point: ArrayLike) -> FloatArray:
        return _platform_to_world(coords[:, 0], coords[:, 1], c, s, point)

    v_base = nu[:, :2] @ plant.constraints.base_from_wheels.T
    jac = raw["ee_jacobian"].reshape(n, dims, robot.n_arm)
    gram_det = np.linalg.det(jac @ jac.transpose(0, 2, 1)) if n else np.zeros(0)
    p0_platform = robot.drive.axle_midpoint_m
    return {
        "t": raw["t"].copy(),
        "q": robot.configuration_unchecked(coords),
        "coords": coords.copy(),
        "v": nu @ plant.S.T,
        "q_paper": to_paper(robot, coords),
        "nu": nu.copy(),
        "tau": raw["tau"].copy(),
        "y": y.copy(),
        "y_des": np.column_stack([raw["ee_des"], y[:, :2]]),
        "ee": y[:, :dims].copy(),
        "ee_des": raw["ee_des"].copy(),
        "pr": y[:, dims:].copy(),
        "p0": world(p0_platform),
        "pc": world(robot.platform_com_m),
        "v_p0": v_base[:, 0] - v_base[:, 2] * p0_platform[1],
        "manipulability": np.sqrt(np.maximum(gram_det, 0.0)),
        "arm_q": coords[:, robot.arm_v_indices],
        "sigma_min": raw["sigma_min"].copy(),
    }


def completed_or_partial(
    run: Callable[[], SimulationResult],
) -> tuple[SimulationResult | None, float | None]:
    """``(result, None)`` when ``run()`` completes, ``(partial log, failure time [s])`` when it fails with a
    :class:`SimulationError` (studies that compare several runs keep going and report the failure)."""
    try:
        return run(), None
    except SimulationError as exc:
        return exc.partial_result, exc.time_s


def _default_ee_dims(robot: MobileManipulator) -> int:
    return 2 if robot.arm_is_planar() else 3
