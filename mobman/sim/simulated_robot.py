"""mobman's simulated robots behind the public robot interface (:mod:`mobman.robot.interface`).

:class:`SimulatedRobot` is a full-mode run's plant (mobman's exact dynamics or MuJoCo), its sensors and, with the
velocity interface, the drives and base controller a real TIAGo has, taking commands by joint name:

* velocity interface: a :class:`mobman.robot.interface.RateCommand`'s twist goes through the emulated
  ``diff_drive_controller`` (:class:`mobman.sim.base_controller.BaseLimiter`: its velocity, acceleration and jerk
  limits, when the run has a base profile; else each wheel's rim acceleration limit) to the wheel rates, the arm's
  rates go to their drives as they are, and each drive's velocity servo (:mod:`mobman.control.servo`) turns its rate
  into a torque at every physics period, as motor firmware does (a model-based servo, without a drive profile, is
  retuned by H(q) of the measured state every :data:`mobman.sim.actuation.RETUNE_PERIOD_S`). A command older than
  ``command_timeout_s`` stops the robot: the base within its limits (the controller's ``cmd_vel_timeout``), the
  arm's rates to zero (a watchdog: a forward velocity controller itself holds its last command);
* torque interface: an :class:`mobman.robot.interface.EffortCommand`'s efforts, clipped at the joints' efforts when
  the run has limits, are held over the period.

:meth:`SimulatedRobot.advance` integrates the plant period by period of the spec (its ``dt_s``, e.g. 1 ms) for as
long as it is asked (a 100 Hz controller asks 10 ms); :meth:`SimulatedRobot.read` gives the sensors' state of the last
period (mobman's wheel odometry and encoders, as the spec's sensing says), stamped with the simulated time.
:meth:`SimulatedRobot.truth` keeps the true state at every :meth:`advance`, for scoring a controller that only saw the
measurements.
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.errors import InputError, SimulationError
from mobman.robot.interface import Command, EffortCommand, Interface, RateCommand, RobotState
from mobman.robot.joints import JointLayout
from mobman.sim.actuation import RETUNE_PERIOD_S, VelocityDrive
from mobman.sim.logs import RowRecorder
from mobman.sim.plants import refused_step
from mobman.sim.runner import Simulation
from mobman.sim.spec import RunSpec

#: diff_drive_controller's default ``cmd_vel_timeout`` [s]: a base with no command for longer stops.
DEFAULT_COMMAND_TIMEOUT_S = 0.5


class SimulatedRobot:
    """The plant, sensors and drives of a full-mode ``spec`` behind :class:`mobman.robot.interface.Robot`.

    Args:
        spec: a full-mode run (:class:`mobman.sim.spec.RunSpec`): its robot, plant, sensing, faults, actuation (the
            interface this robot takes, its drives and base profile) and options (``dt_s``: the physics period; the
            velocity interface's ``command_period``: the periods between two commands, which its base controller's
            limits step by). Its path and law are not used.
        command_timeout_s: velocity interface: a command older than this [s] stops the robot (module docstring).
    """

    def __init__(self, spec: RunSpec, *, command_timeout_s: float = DEFAULT_COMMAND_TIMEOUT_S):
        if not isinstance(spec, RunSpec) or spec.mode != "full":
            raise InputError("a SimulatedRobot is built from a full-mode mobman.sim.spec.RunSpec")
        self.command_timeout_s = finite_float("command_timeout_s", command_timeout_s, positive=True)
        from mobman.sim.simulation import build  # the simulation's builder makes the parts

        sim: Simulation = build(spec)
        self.spec = spec
        self.interface: Interface = spec.actuation.mode
        self.plant, self.sensor = sim.plant, sim.sensor
        self.layout = JointLayout(spec.robot)
        self.dt_s, self._substeps = spec.options.dt_s, spec.options.substeps
        self._initial = sim.initial_state
        self._drive: VelocityDrive | None = sim.drive if isinstance(sim.drive, VelocityDrive) else None
        self._retune_every = max(1, round(RETUNE_PERIOD_S / self.dt_s))
        limits = spec.law.limits
        self._efforts = None if limits is None else limits.joints.arrays()[0]
        n = spec.robot.n_nu
        columns = {"t": 1, "coords": spec.robot.nv, "nu": n, "tau": n, "nu_cmd": n, "stopped": 1}
        updates = spec.options.n_steps // spec.actuation.command_period + 2  # an advance per command, at most
        self._truth = RowRecorder(updates, columns, lambda raw: raw)
        self.reset()

    def reset(self) -> None:
        """Back to the spec's start: at rest, the drives holding the robot's weight, no command yet."""
        n_nu, nv = self.spec.robot.n_nu, self.spec.robot.nv
        self.plant.reset(self._initial[:nv], self._initial[nv:])
        self.sensor.reset()
        drive = self._drive
        if drive is not None:
            drive.servo.reset(drive.holding)
            if drive.base is not None:
                drive.base.reset()
        self.t_s = 0.0
        self._k = 0
        self._asked: FloatArray | None = None  # the command written since the base controller's last update
        self._nu_cmd = np.zeros(n_nu)  # the rates the drives follow
        self._tau_cmd = np.zeros(n_nu) if drive is None or drive.holding is None else drive.holding.copy()
        self._tau = self._tau_cmd.copy()
        self._wheels = np.zeros(2)
        self._written_s = 0.0  # it held itself before the run: the timeout counts from the start
        self._retuned = -self._retune_every  # the first update retunes a model-based servo
        self.stopped = False
        self._truth.reset()
        self._seen = self.sensor.measure(*self.plant.state())
        self._record()

    def read(self) -> RobotState:
        """The sensors' state of the last period, stamped with the simulated time [s], and the efforts applied."""
        coords, nu = self._seen
        return self.layout.state(coords, nu, self.t_s, self._tau)

    def write(self, command: Command) -> None:
        """Take ``command`` (a RateCommand for the velocity interface, an EffortCommand for the torque one).

        A rate command reaches the drives at the base controller's next update (every ``command_period`` periods of
        the spec), as a real controller manager's update reads the latest command.
        """
        if self.interface == "velocity":
            if not isinstance(command, RateCommand):
                raise InputError(f"this robot takes rates (a RateCommand), got {type(command).__name__}")
            self._asked = self.layout.command_rates(command)
        else:
            if not isinstance(command, EffortCommand):
                raise InputError(f"this robot takes efforts (an EffortCommand), got {type(command).__name__}")
            tau = self.layout.command_efforts(command)
            self._tau_cmd = tau if self._efforts is None else np.clip(tau, -self._efforts, self._efforts)
        self._written_s = self.t_s

    def advance(self, dt_s: float) -> None:
        """Integrate ``dt_s`` [s], a whole number of the spec's periods; a refused or diverged step ends the run."""
        periods = round(finite_float("dt_s", dt_s, positive=True) / self.dt_s)
        if periods < 1 or abs(periods * self.dt_s - dt_s) > 1e-9 * max(1.0, dt_s):
            raise InputError(f"a simulated robot advances by whole periods of {self.dt_s:g} s, got {dt_s!r} s")
        for _ in range(periods):
            self._step()
        self._record()

    def truth(self) -> dict[str, FloatArray]:
        """The true state at every :meth:`advance`: t [s], coords, nu, tau (applied), nu_cmd and stopped (0 or 1).

        Kept for the spec's duration at one advance per command period (beyond it, the robot runs on unrecorded).
        """
        return self._truth.raw()

    def _update(self) -> None:
        """The base controller's and the watchdog's update: the rates the drives follow until the next one."""
        drive = self._drive
        assert drive is not None
        stale = self.t_s - self._written_s > self.command_timeout_s + 1e-12
        asked, self._asked = self._asked, None
        if drive.inertia is not None and self._k >= self._retuned + self._retune_every:  # a model-based servo
            drive.servo.retune(drive.inertia(self.plant.configuration(self._seen[0])))
            self._retuned = self._k
        if asked is not None:  # a new command: through the base controller's limits
            wheels = drive.base.wheels(asked[:2]) if drive.base is not None else self._slew(asked[:2])
            self._nu_cmd = np.concatenate([wheels, asked[2:]])
        elif drive.base is not None:  # none: the controller holds the last one, or stops after its own timeout
            stopping = drive.base.idle()
            if stopping is not None:
                self._nu_cmd[:2] = stopping
        elif stale:
            self._nu_cmd[:2] = self._slew(np.zeros(2))
        if stale:
            self._nu_cmd[2:] = 0.0  # the watchdog: the arm's drives stop
        self.stopped = stale

    def _slew(self, asked: FloatArray) -> FloatArray:
        """Wheel rates toward ``asked`` within each wheel's rim acceleration (a base without a profile)."""
        drive = self._drive
        assert drive is not None
        step = drive.wheel_step_rad_s
        self._wheels = self._wheels + np.clip(asked - self._wheels, -step, step)
        return self._wheels.copy()

    def _step(self) -> None:
        """One physics period: the controllers' update when it is due, the drives' torques, the plant."""
        drive = self._drive
        if drive is not None:
            if self._k % drive.command_period == 0:
                self._update()
            self._tau = drive.servo.torque(self._nu_cmd, self._seen[1])
        else:
            self._tau = self._tau_cmd
        if not self.plant.step(self._tau, self.dt_s, self._substeps):
            try:
                refused_step(self.plant, self.t_s, self.dt_s, self._truth, logged=False)
            except SimulationError as exc:
                raise SimulationError(f"the simulated robot: {exc}", time_s=self.t_s) from None
        self._k += 1
        self.t_s = self._k * self.dt_s
        self._seen = self.sensor.measure(*self.plant.state())

    def _record(self) -> None:
        if self._truth.n < self._truth.rows.shape[0]:
            coords, nu = self.plant.state()
            self._truth.add_parts((self.t_s, coords, nu, self._tau, self._nu_cmd, float(self.stopped)))
