"""How the law's output reaches the actuators: torques, or joint rates through the drives' velocity servo.

* ``mode="torque"``: the whole-body law's torques (eq. 18) go to the actuators.
* ``mode="velocity"``: the velocity-level coordination law
  (:class:`mobman.control.velocity.VelocityCoordinationLaw`, from the same S and Phi) commands the
  wheel rates and the arm joint rates, as a TIAGo-like robot's base (a twist (v, omega) =
  G (w_r, w_l) through its diff-drive controller) and arm (joint velocities) accept them; each
  joint's drive turns its rate command into a torque with its own PI velocity servo
  (:class:`mobman.control.servo.VelocityServo`), which saturates at the joint's effort. As a
  diff-drive base controller does, the wheels' rate commands are slew-limited: each wheel's rim
  speed r w changes by at most ``wheel_acceleration_m_s2`` dt per period, which keeps the wheels
  within their traction (a wheel that breaks loose has a fraction of the inertia its servo was
  tuned for, and its loop chatters between the efforts); the arm's commands pass as they are.

``delay_periods`` delays the command path by that many control periods (1: the command computed at sample k
acts during period k + 1); before the first command arrives the drives apply the first one (they held the robot
before the run). In torque mode the torques are delayed; in velocity mode the rate commands are (the path from the
law through the middleware and the base controller to the drives), while each drive's own velocity loop runs at
every period on its own measurement, as motor firmware does.

``command_period`` (velocity mode): the control periods between two commands of the law (10: a 100 Hz law above
drives that close their loops at 1 kHz); the drives hold the last command in between, and the law's integral, its
twist rows and the emulated base controller step by the command period.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple, Protocol, cast

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.backends.native.laws import compiled_law
from mobman.backends.native.model import Backend
from mobman.control.clearance import ClearanceOptions
from mobman.control.constrained import LimitOptions
from mobman.control.law import Law
from mobman.control.linearizing import ControlOutput
from mobman.control.rows.command_accelerations import drive_accelerations
from mobman.control.servo import DRIVE_LAG_PERIODS, ServoOptions, VelocityServo
from mobman.control.velocity import VelocityCoordinationLaw, VelocityGains, twist_from_wheels
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.control.whole_body import WholeBodyController
from mobman.core.distances.model import DistanceModel
from mobman.core.model import MobileManipulator
from mobman.core.outputs import OutputMap, OutputState
from mobman.description.base_profile import BaseProfile
from mobman.description.drive_profile import DriveArrays, DriveProfile
from mobman.description.limits import RobotLimits
from mobman.errors import InputError
from mobman.paths import PathSample
from mobman.sim.base_controller import BaseLimiter

ActuationMode = Literal["torque", "velocity"]
ACTUATION_MODES: tuple[str, ...] = ("torque", "velocity")


@dataclass(frozen=True)
class ActuationOptions:
    """The actuation interface of a full-mode run (see the module docstring).

    Attributes:
        mode: "torque" (default) or "velocity".
        delay_periods: control periods between a command and its effect (>= 0; default 0; module docstring).
        command_period: control periods between two of the velocity law's commands (>= 1; default 1; velocity
            mode only).
        velocity_gains: gains of the velocity-level law (velocity mode; default :class:`VelocityGains`).
        servo: the drives' velocity servo (velocity mode; default :class:`ServoOptions`).
        wheel_acceleration_m_s2: the base controller's limit on each wheel's rim acceleration [m/s^2]
            (velocity mode without a ``base_profile``; default 1.0, a tenth of the 1 g that friction of
            coefficient 1 allows).
        base_profile: the base controller's profile (:mod:`mobman.description.base_profile`). Velocity mode: the
            law keeps its twist inside it and the drives pass the twist through an emulation of the controller's
            limiter (which replaces ``wheel_acceleration_m_s2``); torque mode: the limited law keeps the
            platform's motion inside it (rows of :mod:`mobman.control.rows.twist`). None: no profile.
        drives: the joints' drives (:mod:`mobman.description.drive_profile`; the MuJoCo plant, or a robot behind
            the interface, whose law then assumes them): the plant's joints get their armature and friction, and in
            velocity mode each joint's drive closes its own PI velocity loop
            (:meth:`mobman.control.servo.VelocityServo.decentralized`, the profile's bandwidth; it replaces
            ``servo``). None: the URDF's links, and the drives' servo of ``servo``.
    """

    mode: ActuationMode = "torque"
    delay_periods: int = 0
    velocity_gains: VelocityGains | None = None
    servo: ServoOptions | None = None
    wheel_acceleration_m_s2: float = 1.0
    base_profile: BaseProfile | None = None
    command_period: int = 1
    drives: DriveProfile | None = None

    def __post_init__(self) -> None:
        if self.mode not in ACTUATION_MODES:
            raise InputError(f"actuation mode must be one of {ACTUATION_MODES}, got {self.mode!r}")
        if not isinstance(self.delay_periods, (int, np.integer)) or isinstance(self.delay_periods, bool):
            raise InputError(f"delay_periods must be an integer >= 0, got {self.delay_periods!r}")
        if self.delay_periods < 0:
            raise InputError(f"delay_periods must be an integer >= 0, got {self.delay_periods!r}")
        finite_float("wheel_acceleration_m_s2", self.wheel_acceleration_m_s2, positive=True)
        period = self.command_period
        if not isinstance(period, (int, np.integer)) or isinstance(period, bool) or period < 1:
            raise InputError(f"command_period must be an integer >= 1, got {period!r}")
        if period != 1 and self.mode != "velocity":
            raise InputError("command_period applies to the velocity interface ({actuation})",
                             options={"actuation": "velocity"})  # fmt: skip
        if self.drives is not None and not isinstance(self.drives, DriveProfile):
            raise InputError(f"drives must be a mobman.description.drive_profile.DriveProfile, got {self.drives!r}")
        if self.drives is not None and self.servo is not None:
            raise InputError("a drive profile sets the drives' velocity loop: give either drives or servo")
        if self.base_profile is not None and not isinstance(self.base_profile, BaseProfile):
            raise InputError(
                f"base_profile must be a mobman.description.base_profile.BaseProfile, got {self.base_profile!r}"
            )

    def as_metadata(self) -> dict[str, Any]:
        """The interface as plain JSON data: mode and delay, and in velocity mode its settings, defaults filled in."""
        meta: dict[str, Any] = {"mode": self.mode, "delay_periods": int(self.delay_periods)}
        if self.base_profile is not None:
            meta["base_profile"] = dataclasses.asdict(self.base_profile)
        if self.command_period != 1:
            meta["command_period"] = int(self.command_period)
        if self.drives is not None:
            meta["drives"] = self.drives.as_data()
        if self.mode == "velocity":
            meta["wheel_acceleration_m_s2"] = self.wheel_acceleration_m_s2
            meta["velocity_gains"] = dataclasses.asdict(self.velocity_gains or VelocityGains())
            if self.drives is None:  # else the drives' loop is the profile's
                meta["servo"] = dataclasses.asdict(self.servo or ServoOptions())
        return meta

    def servo_options(self) -> ServoOptions:
        """The drives' velocity loop: the drive profile's, else :attr:`servo` (default :class:`ServoOptions`)."""
        if self.drives is not None:
            return ServoOptions(self.drives.bandwidth_rad_s, self.drives.damping_ratio)
        return self.servo or ServoOptions()


class VelocityControlOutput(NamedTuple):
    """One sample of the velocity interface: the rate commands and the servo's torques.

    Attributes:
        tau: the drives' torques [N m or N], order of nu.
        nu_cmd: the commanded wheel and arm joint rates [rad/s or m/s].
        outputs: the output state the law used.
        sigma_min: smallest singular value of Phi.
        damped: whether damped least squares was used.
        relaxation: what the limited velocity law's QP changed (:class:`mobman.control.constrained.Relaxation`).
        base_limited: whether the emulated base controller changed the law's twist (:class:`BaseLimiter`).
        fresh: whether the law computed a command at this period (False: the drives hold the last one, and
            ``outputs`` are those the law saw then).
        base_stopped: whether the emulated base controller is stopping the base because its last command is older
            than its timeout (:meth:`BaseLimiter.idle`).
    """

    tau: FloatArray
    nu_cmd: FloatArray
    outputs: OutputState
    sigma_min: float
    damped: bool
    relaxation: Any = None
    base_limited: bool = False
    fresh: bool = True
    base_stopped: bool = False


class Drive(Protocol):
    """What the loop asks for the actuator torques each period."""

    outputs: OutputMap
    mode: str

    def reset(self) -> None:
        """Start a run."""
        ...

    def compute(
        self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray
    ) -> ControlOutput | VelocityControlOutput:
        """The actuator torques for the estimated state and the path target."""
        ...


class TorqueDrive:
    """The torque law's output, as it is."""

    mode = "torque"

    def __init__(self, law: Law):
        if law.interface != "torque":
            raise InputError(f"the torque interface needs a torque-level law, got a {law.interface}-level one")
        self.law = law
        self.outputs = law.outputs
        self.compute = cast(Callable[[FloatArray, FloatArray, PathSample, FloatArray], ControlOutput], law.compute)

    def reset(self) -> None:
        """Start a run (the drive holds no state; the loop resets the law)."""
        return None


#: The model-based servo's gains follow H(q) at commands at least this far apart [s]: H changes with the posture, a
#: few percent in 10 ms at TIAGo's fastest joint rates, well inside the loop's stability margin.
RETUNE_PERIOD_S = 0.01


class VelocityDrive:
    """The velocity-level law's rate commands through the base controller and the drives' velocity servo.

    Without a base limiter the wheel commands change by at most ``wheel_step_rad_s`` per command (each wheel's rim
    acceleration limit); with one (:class:`BaseLimiter`) they go through the emulated controller. The law commands
    every ``command_period`` periods and the drives hold its command in between; the commands reach the drives
    ``delay_periods`` periods late (module docstring), and the law commands for the joint positions predicted for
    when its command arrives (:meth:`_predicted`); the servo runs every period. With ``holding`` the drives start
    holding those torques (the robot's weight at its start posture, S^T g(q0): it stood still before the run). With
    ``inertia`` (H(q) of the law's state) the servo's gains are retuned by it at the commands at least
    :data:`RETUNE_PERIOD_S` apart (:meth:`mobman.control.servo.VelocityServo.retune`: a model-based joint velocity
    controller). Where ``command_lost(t)`` (t [s]) the law's command does not arrive: the drives hold the last one
    and the base controller, at each command period, holds or stops (:meth:`BaseLimiter.idle`); when commands arrive
    again the law resumes from the rates the drives last had
    (:meth:`mobman.control.velocity_qp.LimitedVelocityLaw.resume`).
    """

    mode = "velocity"

    def __init__(
        self,
        law: VelocityCoordinationLaw | LimitedVelocityLaw,
        servo: VelocityServo,
        wheel_step_rad_s: float,
        base: BaseLimiter | None = None,
        *,
        command_period: int = 1,
        delay_periods: int = 0,
        holding: FloatArray | None = None,
        inertia: Callable[[FloatArray], FloatArray] | None = None,
        command_lost: Callable[[float], bool] | None = None,
    ):
        self.law = law
        self.command_lost = command_lost
        self.holding = holding
        self.inertia = inertia
        self.servo = servo
        self._retune_every = max(1, round(RETUNE_PERIOD_S / servo.dt_s))
        self.outputs = law.outputs
        self.wheel_step_rad_s = wheel_step_rad_s
        self.base = base
        self.command_period, self.delay_periods = int(command_period), int(delay_periods)
        self._nu_v = np.asarray(law.robot.nu_v_indices, dtype=int)
        self.reset_state()

    def reset_state(self) -> None:
        """The drive's own state at the start: at rest, no command yet."""
        self._wheels = (0.0, 0.0)  # the robot starts at rest
        self._count = 0
        self._last: VelocityControlOutput | None = None
        self._sent: list[FloatArray] = []
        self._lost = False
        self._retuned = -self._retune_every  # the period of the last retune: the first command retunes

    def reset(self) -> None:
        """Start a run: reset the law, the servo and the base controller; the robot starts at rest."""
        self.law.reset()
        self.servo.reset(self.holding)
        if self.base is not None:
            self.base.reset()
        self.reset_state()

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> VelocityControlOutput:
        """The servo's torques at (q, nu) for the rate command that reaches the drives this period.

        A new command is computed every ``command_period`` calls (the path sample ``target``; ``coords``: the same
        state in minimal coordinates); the command applied is the one sent ``delay_periods`` periods ago.
        """
        last = self._last
        fresh = last is None or self._count % self.command_period == 0
        stopped = False
        lost = self.command_lost
        if fresh and last is not None and lost is not None and lost(self._count * self.servo.dt_s):
            fresh = False  # the law's command is lost on its way: the drives hold, the base controller may stop
            self._lost = True
            wheels = None if self.base is None else self.base.idle()
            if wheels is not None:
                nu_cmd = last.nu_cmd.copy()
                nu_cmd[:2] = wheels
                last = self._last = last._replace(nu_cmd=nu_cmd, base_limited=False)
                stopped = True
        elif fresh and self._lost and last is not None:  # the path is back: the law takes up from what the drives had
            self._lost = False
            self.law.resume(last.nu_cmd)
        self._count += 1
        if fresh:
            last = self._command(q, nu, target, self._predicted(coords))
            self._last = last
            if self.inertia is not None and self._count >= self._retuned + self._retune_every:
                self.servo.retune(self.inertia(q))  # the model-based servo: its gains follow H(q)
                self._retuned = self._count
        assert last is not None
        return self._drive(last, nu, fresh, stopped)

    def held(self, nu: FloatArray) -> VelocityControlOutput | None:
        """This period's output when the law does not command in it (the drives hold), else None (call compute).

        The same as :meth:`compute` for such a period, without its configuration and path sample: a loop asks this
        first and builds those only when the law commands.
        """
        last = self._last
        if last is None or self._count % self.command_period == 0:
            return None
        self._count += 1
        return self._drive(last, nu, False, False)

    def _drive(self, last: VelocityControlOutput, nu: FloatArray, fresh: bool, stopped: bool) -> VelocityControlOutput:
        """The servo's torques for the command that reaches the drives this period (``delay_periods`` late)."""
        applied = last.nu_cmd
        if self.delay_periods:
            self._sent.append(applied)
            applied = self._sent.pop(0) if len(self._sent) > self.delay_periods else self._sent[0]
        tau = self.servo.torque(applied, nu)
        return last._replace(tau=tau, fresh=fresh, base_limited=last.base_limited and fresh, base_stopped=stopped)

    def _predicted(self, coords: FloatArray) -> FloatArray:
        """``coords`` with each joint of nu moved on by the commands already sent but not yet applied.

        A command sent now acts ``delay_periods`` periods from now; until then the drives follow the last
        ``delay_periods`` commands sent, so a joint will be at q + dt (sum of them) when it arrives. The law's
        position rows and posture then act on that predicted position (a first-order prediction: the drives assumed
        to follow their commands); without a delay, ``coords`` as it is.
        """
        d = self.delay_periods
        if not d or not self._sent:
            return coords
        predicted = coords.copy()
        predicted[self._nu_v] += self.servo.dt_s * np.sum(self._sent[-d:], axis=0)
        return predicted

    def _command(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> VelocityControlOutput:
        """The law's command through the base controller (its torques not yet known)."""
        cmd = self.law.compute(q, nu, target, coords)
        nu_cmd = cmd.nu_cmd.copy()
        base_limited = False
        if self.base is not None:
            nu_cmd[:2] = self.base.wheels(nu_cmd[:2])
            base_limited = self.base.last_changed
        else:
            step, (r_prev, l_prev) = self.wheel_step_rad_s, self._wheels  # two floats: cheaper than np.clip
            right = r_prev + min(step, max(-step, float(nu_cmd[0]) - r_prev))
            left = l_prev + min(step, max(-step, float(nu_cmd[1]) - l_prev))
            nu_cmd[0], nu_cmd[1] = self._wheels = (right, left)
        return VelocityControlOutput(nu_cmd, nu_cmd, cmd.outputs, cmd.sigma_min, cmd.damped, cmd.relaxation,
                                     base_limited)  # fmt: skip


def make_drive(
    law: Law,
    base: WholeBodyController,
    options: ActuationOptions,
    coords0: FloatArray,
    limits: RobotLimits | None,
    dt_s: float,
    limit_options: LimitOptions | None = None,
    distances: DistanceModel | None = None,
    clearance: ClearanceOptions | None = None,
    *,
    backend: Backend = "python",
    command_lost: Callable[[float], bool] | None = None,
) -> TorqueDrive | VelocityDrive:
    """The drive of ``options``: ``law`` itself in torque mode, the velocity interface on ``base``'s parts otherwise.

    In velocity mode its law is built from the parts of the torque law ``base`` (its model, outputs, solver, posture and
    coordination) and keeps its rate commands within ``limits`` and the base profile of ``options``
    (:class:`mobman.control.velocity_qp.LimitedVelocityLaw`, with the QP's ``limit_options``, keeping the clearances of
    ``distances`` with the margins of ``clearance``), its servo gains come from the reduced inertia at ``coords0`` and
    its torques saturate at ``limits``' efforts (``limits`` is needed then; torque mode ignores it); with a base
    profile the wheel commands pass an emulation of the base controller (:class:`BaseLimiter`). The velocity law runs as
    ``backend`` says (:func:`mobman.backends.native.laws.compiled_law`: its compiled twin for "auto" and "native").
    """
    if options.mode == "torque":
        return TorqueDrive(law)
    if limits is None:
        raise InputError("the velocity interface needs the robot's limits (its drives' efforts and rates)")
    period = int(options.command_period)
    command_dt = dt_s * period  # the law, its twist rows and the base controller step by the command period
    profile = options.base_profile
    q0 = base.robot.configuration(coords0)
    efforts = limits.joints.arrays()[0]
    servo_options = options.servo_options()
    at_rest = _at_rest(base, options, q0)
    velocity_law = _velocity_law(base, options, at_rest, limits, command_dt, limit_options, distances, clearance,
                                 backend)  # fmt: skip
    weight, drives = at_rest[1], at_rest[2]
    inertia = None
    if options.drives is None:  # drives that know the arm's inertia, retuned at commands RETUNE_PERIOD_S apart
        servo = VelocityServo.from_dynamics(base.dynamics, q0, servo_options, efforts, dt_s)
        inertia = base.dynamics.reduced_inertia
    else:  # one PI per joint on the joint's own inertia and its drive's armature
        servo = VelocityServo.decentralized(base.dynamics, q0, drives.armature, servo_options, efforts, dt_s)
    wheel_step = options.wheel_acceleration_m_s2 * command_dt / base.robot.drive.wheel_radius_m
    limiter = None if profile is None else BaseLimiter(profile, twist_from_wheels(base.dynamics), command_dt)
    return VelocityDrive(velocity_law, servo, wheel_step, limiter, command_period=period,
                         delay_periods=options.delay_periods, holding=weight, inertia=inertia,
                         command_lost=command_lost)  # fmt: skip


def make_velocity_law(
    base: WholeBodyController,
    options: ActuationOptions,
    coords0: FloatArray,
    limits: RobotLimits,
    command_dt_s: float,
    limit_options: LimitOptions | None = None,
    distances: DistanceModel | None = None,
    clearance: ClearanceOptions | None = None,
    *,
    backend: Backend = "python",
) -> LimitedVelocityLaw:
    """The velocity interface's law on ``base``'s parts, commanding every ``command_dt_s`` [s] (see :func:`make_drive`).

    Its QP keeps ``limits``, the base profile of ``options`` and the command accelerations of its drives (their profile
    in ``options``, else derived at ``coords0``), with a rate margin for the drives' overshoot; the clearances of
    ``distances`` when given. Compiled as ``backend`` says (a twin of the same interface).
    """
    at_rest = _at_rest(base, options, base.robot.configuration(coords0))
    return _velocity_law(base, options, at_rest, limits, command_dt_s, limit_options, distances, clearance, backend)


def _at_rest(
    base: WholeBodyController, options: ActuationOptions, q0: FloatArray
) -> tuple[FloatArray, FloatArray, DriveArrays]:
    """H(q0), S^T g(q0) (the robot at rest at ``q0``) and the drives' arrays (the URDF's friction without a profile)."""
    h0, weight = base.dynamics.inertia_and_bias(q0, np.zeros(base.robot.n_nu))
    return h0, weight, (options.drives or DriveProfile()).arrays(base.robot)


def _velocity_law(
    base: WholeBodyController,
    options: ActuationOptions,
    at_rest: tuple[FloatArray, FloatArray, DriveArrays],
    limits: RobotLimits,
    command_dt_s: float,
    limit_options: LimitOptions | None,
    distances: DistanceModel | None,
    clearance: ClearanceOptions | None,
    backend: Backend,
) -> LimitedVelocityLaw:
    """:func:`make_velocity_law` on the robot at rest as :func:`_at_rest` gives it."""
    free = VelocityCoordinationLaw.from_controller(base, gains=options.velocity_gains, dt_s=command_dt_s)
    servo_options = options.servo_options()
    lag_s = DRIVE_LAG_PERIODS / servo_options.bandwidth_rad_s
    h0, weight, drives = at_rest
    accelerations = _command_accelerations(base.robot, h0, weight, drives, limits, options, lag_s)
    return cast(LimitedVelocityLaw, compiled_law(LimitedVelocityLaw(  # or its twin, of the same interface
        free, limits, profile=options.base_profile, options=_servo_margin(limit_options, servo_options),
        distances=distances, clearance=clearance, clearance_lag_s=lag_s, accelerations=accelerations,
    ), backend))  # fmt: skip


def _command_accelerations(
    robot: MobileManipulator,
    h0: FloatArray,
    weight: FloatArray,
    drives: DriveArrays,
    limits: RobotLimits,
    options: ActuationOptions,
    lag_s: float,
) -> FloatArray | None:
    """Each joint's command acceleration limit [rad/s^2 or m/s^2]: the drive profile's, else its drive's.

    Arm joints: ``drive_accelerations`` on H0 = ``h0``, the weight S^T g(q0) = ``weight`` and the ``drives``. The
    wheels: their rim's acceleration limit over the wheel radius, the base profile's largest (|v'| + b |omega'|, b the
    half track) or ``wheel_acceleration_m_s2``; the profile's twist rows or the wheels' slew limit bound them already,
    so that their rows change nothing, but the braking curves count them. None when no joint has one. ``lag_s``: the
    drives' lag [s].
    """
    effort, rate = limits.joints.arrays()[:2]
    derived = drive_accelerations(h0, drives.armature, effort, drives.friction, weight, rate, lag_s)
    given = drives.acceleration
    a = np.where(np.isfinite(given), given, derived)
    drive, profile = robot.drive, options.base_profile
    rim = options.wheel_acceleration_m_s2
    if profile is not None:
        linear, angular = profile.linear.max_acceleration, profile.angular.max_acceleration
        rim = (linear or math.inf) + drive.half_track_m * (angular or math.inf)
    a[:2] = rim / drive.wheel_radius_m
    return a if np.isfinite(a).any() else None


def _servo_margin(limit_options: LimitOptions | None, servo: ServoOptions) -> LimitOptions:
    """The velocity law's QP options: ``limit_options`` with a rate margin m of at least 1 - 1 / (1 + o).

    o is the drives' step overshoot (:meth:`mobman.control.servo.ServoOptions.step_overshoot`, 0.135 for the default
    critically damped loop): a command at (1 - m) of a joint's limit then stays within the limit even when it is
    reached by a step.
    """
    o = limit_options or LimitOptions()
    margin = 1.0 - 1.0 / (1.0 + servo.step_overshoot())
    return o if o.rate_margin >= margin else dataclasses.replace(o, rate_margin=margin)
