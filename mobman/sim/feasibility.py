"""Before a run: can the robot follow the path at all? Reach in height and speed against the wheels' limits.

The platform carries the arm anywhere on the floor, so a path's horizontal extent never exceeds the robot's reach;
its height and its speed can. Two necessary conditions are checked for a path known in advance (not an online or
callback path, which nobody knows before it happens), each a :class:`mobman.errors.InfeasibleTaskWarning` naming
the figure that fails:

* **height**: a spatial path's height against the range of end-effector heights the arm reaches within its
  position limits, the platform on the floor (:func:`height_range`);
* **speed and acceleration**: whether the platform can keep up along the path. A platform starting at rest, driving
  at most r * min(omega_max) (its wheels at their URDF velocity limit) and accelerating at most 2 min(tau_max) / (r m)
  (both wheels at their effort limit on the robot's whole mass m, an upper bound), and catching up at its top speed
  whenever it lags, falls behind the path's end effector by the integral of their speed difference; when that lag
  exceeds the arm's reach (:func:`arm_reach_m`, an upper bound) the arm cannot take it up.

* **the hand's start orientation** (a run with an orientation task, :mod:`mobman.core.orientation`): a tool axis
  more than :data:`AXIS_START_LIMIT_DEG` from its target at t = 0, where its error also vanishes pointing the wrong
  way, or a whole rotation more than :data:`ROTATION_START_LIMIT_DEG` from it, near where log3 is ill-defined.

The lag is measured along the path, for Pr following the end effector's floor path (a point of the platform, whose
wheels the turning loads unevenly): an estimate, not a proof. Both checks are necessary conditions, not sufficient
ones: a path within both may still ask more than the efforts allow; the run's verdict (:mod:`mobman.sim.verdict`)
says what was delivered.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.core.orientation import OrientationTask, hand_angle_errors
from mobman.description.limits import top_acceleration_m_s2, top_speed_m_s, urdf_limits
from mobman.errors import InfeasibleTaskWarning
from mobman.paths import PathSource, known_in_advance

#: Random arm configurations sampled for :func:`height_range` (then refined by projected gradient steps).
HEIGHT_SAMPLES = 4000
#: A path this far [m] beyond the reachable heights counts as out of reach (the range is a sampled estimate, refined
#: to well below a millimetre on the shipped robots).
HEIGHT_MARGIN_M = 0.01
#: Path samples per second of run for the checks [1/s], at most :data:`MAX_PATH_SAMPLES` in all.
PATH_SAMPLE_RATE_HZ = 100.0
MAX_PATH_SAMPLES = 20000
#: A tool axis further than this from its target at the start [deg] may be turned the wrong way (e = 0 at 180 deg).
AXIS_START_LIMIT_DEG = 90.0
#: A whole rotation further than this from its target at the start [deg] is near where log3 is ill-defined (180 deg).
ROTATION_START_LIMIT_DEG = 150.0


@dataclass(frozen=True)
class Infeasibility:
    """One figure of the path the robot cannot follow: what, when, the path's value and the robot's."""

    what: str  # "height", "speed" or "orientation"
    time_s: float
    path_value: float
    robot_value: float
    text: str


def height_range(robot: MobileManipulator, seed: int = 0) -> tuple[float, float]:
    """The lowest and highest end-effector heights [m] the arm reaches within its URDF position limits.

    The platform stands on the floor (its frame at z = 0). Sampled (:data:`HEIGHT_SAMPLES` configurations, seeded),
    then each extreme refined by projected gradient steps on the height; an estimate from inside, so the true range is
    at least this wide.
    """
    model, data = robot.model, robot.model.createData()
    limits = urdf_limits(robot).joints
    arm = slice(2, None)  # nu = (wheels, arm joints)
    lower = np.array([-np.pi if v is None else v for v in limits.lower[arm]], dtype=float)
    upper = np.array([np.pi if v is None else v for v in limits.upper[arm]], dtype=float)
    coords = np.zeros(robot.nv)  # the platform at the origin; the arm's joints are set below
    arm_v = robot.arm_v_indices
    rng = np.random.default_rng(seed)
    samples = lower + (upper - lower) * rng.random((HEIGHT_SAMPLES, len(arm_v)))

    def height(arm_q: np.ndarray) -> tuple[float, np.ndarray]:
        c = np.array(coords, dtype=float)
        c[arm_v] = arm_q
        q = robot.configuration(c)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = pin.getFrameJacobian(model, data, robot.end_effector_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return float(data.oMf[robot.end_effector_frame_id].translation[2]), jac[2, arm_v]

    heights = np.array([height(s)[0] for s in samples])
    extremes = []
    for sign, start in ((-1.0, samples[np.argmin(heights)]), (1.0, samples[np.argmax(heights)])):
        x, (z, grad) = start.copy(), height(start)
        step = 0.05
        for _ in range(200):  # projected ascent of sign * z, with a step that halves when it fails
            trial = np.clip(x + sign * step * grad / max(float(np.linalg.norm(grad)), 1e-12), lower, upper)
            z_trial, grad_trial = height(trial)
            if sign * z_trial > sign * z:
                x, z, grad = trial, z_trial, grad_trial
            else:
                step *= 0.5
                if step < 1e-6:
                    break
        extremes.append(z)
    return float(extremes[0]), float(extremes[1])


def arm_reach_m(robot: MobileManipulator) -> float:
    """An upper bound on how far [m] the end effector reaches from the arm's first joint.

    The distances from joint to joint along the arm chain and on to the end effector at the neutral configuration
    (no revolute joint lengthens them), plus each prismatic joint's travel (its URDF range, 1 m without one).
    """
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.configuration(np.zeros(robot.nv)))
    names = list(model.names)
    ids = [names.index(n) for n in robot.arm_joint_names]
    points = [data.oMi[i].translation for i in ids] + [data.oMf[robot.end_effector_frame_id].translation]
    reach = float(sum(np.linalg.norm(b - a) for a, b in zip(points, points[1:])))
    limits = urdf_limits(robot).joints
    for unit, lo, hi in zip(robot.actuated_units()[2:], limits.lower[2:], limits.upper[2:]):
        if unit != "N m":  # a prismatic joint: its travel
            reach += 1.0 if lo is None or hi is None else hi - lo
    return reach


def platform_lag_m(
    times_s: FloatArray, path_speed_m_s: FloatArray, top_m_s: float, acceleration_m_s2: float
) -> FloatArray:
    """How far [m] a platform starting at rest falls behind a point moving at ``path_speed_m_s``, at ``times_s``.

    It drives at most ``top_m_s`` and accelerates or brakes at most ``acceleration_m_s2``; it matches the point's
    speed, and when it lags it drives at its top speed to catch up (the best it can do, so the lag is a lower bound).
    """
    lag = np.zeros(len(times_s))
    v = 0.0
    for k in range(1, len(times_s)):
        dt = float(times_s[k] - times_s[k - 1])
        wanted = top_m_s if lag[k - 1] > 0.0 else min(float(path_speed_m_s[k - 1]), top_m_s)
        v = min(max(wanted, v - acceleration_m_s2 * dt), v + acceleration_m_s2 * dt)
        lag[k] = max(0.0, lag[k - 1] + (float(path_speed_m_s[k - 1]) - v) * dt)
    return lag


def path_infeasibilities(robot: MobileManipulator, path: PathSource, duration_s: float) -> list[Infeasibility]:
    """What of the path over ``duration_s`` [s] the robot cannot follow (module docstring); [] when nothing is found.

    Only mobman's paths given in advance are checked (line, circle, figure-eight, spline, wiggle, step, and a callback
    path marked ``known_in_advance``); online, other callback and other paths are not known before they happen.
    """
    if not known_in_advance(path):
        return []
    n = int(min(MAX_PATH_SAMPLES, max(2, duration_s * PATH_SAMPLE_RATE_HZ)))
    times = np.linspace(0.0, duration_s, n)
    points, speeds = [], []
    for t in times:
        p, v = path.sample(float(t))[:2]
        points.append(np.asarray(p, dtype=float))
        speeds.append(float(np.linalg.norm(np.asarray(v, dtype=float)[:2])))
    found = []
    if len(points[0]) == 3:
        low, high = height_range(robot)
        z = np.array([p[2] for p in points])
        for k, bad in ((int(np.argmax(z)), z.max() > high + HEIGHT_MARGIN_M),
                       (int(np.argmin(z)), z.min() < low - HEIGHT_MARGIN_M)):  # fmt: skip
            if bad:
                bound = high if z[k] > high else low
                side = "above the highest" if z[k] > high else "below the lowest"
                found.append(Infeasibility(
                    "height", float(times[k]), float(z[k]), bound,
                    f"the path's height {z[k]:.3f} m at t = {times[k]:.3f} s is {side} end-effector height the arm "
                    f"reaches within its position limits, {bound:.3f} m (its range is [{low:.3f}, {high:.3f}] m)",
                ))  # fmt: skip
    top, acceleration = top_speed_m_s(robot), top_acceleration_m_s2(robot)
    if top is None and acceleration is None:
        return found
    speed = np.array(speeds)
    lag = platform_lag_m(times, speed, np.inf if top is None else top, np.inf if acceleration is None else acceleration)
    reach = arm_reach_m(robot)
    if lag.max() > reach:
        k = int(np.argmax(lag > reach))
        found.append(Infeasibility(
            "speed", float(times[k]), float(speed.max()), reach,
            f"the path outruns the platform: it moves at up to {speed.max():.3g} m/s, and the platform, at most "
            f"{np.inf if top is None else top:.3g} m/s and {np.inf if acceleration is None else acceleration:.3g} "
            f"m/s^2 (its wheels at their velocity and effort limits), falls {reach:.3g} m behind it by "
            f"t = {times[k]:.3f} s, more than the arm reaches from its first joint",
        ))  # fmt: skip
    return found


def orientation_infeasibility(
    robot: MobileManipulator, start_coords: FloatArray, path: PathSource, task: OrientationTask
) -> Infeasibility | None:
    """The hand's start orientation too far from the path's target at t = 0 for ``task`` (module docstring), or None.

    Checked for a path given in advance whose first sample has a target orientation; ``start_coords``: the robot's
    start in minimal coordinates.
    """
    if not known_in_advance(path):
        return None
    target = path.sample(0.0).orientation
    if target is None:
        return None
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(start_coords))
    start = np.array(data.oMf[robot.end_effector_frame_id].rotation)
    angle = float(np.degrees(hand_angle_errors(task, [start], [np.asarray(target.rotation)])[0]))
    limit, what = (AXIS_START_LIMIT_DEG, "tool axis") if task.kind == "axis" else (ROTATION_START_LIMIT_DEG, "hand")
    if angle <= limit:
        return None
    why = ("its error also vanishes with the axis pointing the wrong way (180 deg), so the law may turn it there"
           if task.kind == "axis" else "near 180 deg the rotation's error (log3) is ill-defined")  # fmt: skip
    return Infeasibility(
        "orientation", 0.0, angle, limit,
        f"the {what} starts {angle:.1f} deg from its target orientation, more than {limit:g} deg: {why}; start "
        "nearer to it or choose another tool axis",
    )  # fmt: skip


def warn_infeasible(
    robot: MobileManipulator,
    path: PathSource,
    duration_s: float,
    *,
    start_coords: FloatArray | None = None,
    orientation: OrientationTask | None = None,
) -> list[Infeasibility]:
    """Issue one :class:`mobman.errors.InfeasibleTaskWarning` per finding; return them.

    The findings of :func:`path_infeasibilities` and, with an ``orientation`` task and the ``start_coords``, of
    :func:`orientation_infeasibility`.
    """
    found = path_infeasibilities(robot, path, duration_s)
    if orientation is not None and start_coords is not None:
        hand = orientation_infeasibility(robot, start_coords, path, orientation)
        found += [] if hand is None else [hand]
    for f in found:
        warnings.warn(f"{robot.name}: {f.text}", InfeasibleTaskWarning, stacklevel=3)
    return found
