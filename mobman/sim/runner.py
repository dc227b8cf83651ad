"""A simulation built and ready to run: its parts can be inspected before :meth:`Simulation.run`.

Each control period the step function reads the path at the current time only, computes the
law, logs the sample and integrates the plant over one period with the torques held. Failures
never lose the log: a :class:`SimulationError` (or :class:`ReachError`) carries the result up to
the failing sample in ``partial_result``.

A completed run in which more than :data:`NEAR_SINGULAR_SHARE` (1 %) of the control samples had the
smallest singular value sigma_min of the decoupling matrix Phi below
:attr:`SimulationOptions.sigma_warning` issues one :class:`mobman.errors.NearSingularWarning`: the
share, the first such time, the smallest logged sigma_min, and the cause. Pr's rows of Phi are zero on
the arm's columns, so sigma_min(Phi) <= sigma_min(Phi_r) = r kappa / sqrt 2 with Phi_r Pr's block
(:mod:`mobman.core.preferred`); when that bound is itself below the threshold, Pr is too close to the
wheel axle line and the warning says so, otherwise the arm is near a singular posture.
"""

from __future__ import annotations

import dataclasses
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
from tqdm import tqdm

from mobman.core.constraints import RollingConstraints
from mobman.core.model import MobileManipulator
from mobman.core.outputs import OutputMap, end_effector, reference_point
from mobman.core.preferred import MIN_PR_REGULARITY, reference_point_regularity, wrist_regularity
from mobman.errors import (
    MobmanError,
    NearSingularWarning,
    PathBlockedWarning,
    RunInterrupted,
    SimulationError,
    SingularityError,
)
from mobman.sim.logs import RowRecorder
from mobman.sim.options import SimulationOptions, add_rate_hint
from mobman.sim.record import RunInfo, RunOutcome
from mobman.sim.results import SimulationResult, log_fields
from mobman.sim.verdict import run_verdict

#: step(k, t): one control period k at time t [s]; made fresh for every run.
Step = Callable[[int, float], None]
#: A completed run warns (:class:`mobman.errors.NearSingularWarning`) when more than this share [1] of its
#: control samples had sigma_min(Phi) below :attr:`SimulationOptions.sigma_warning`: a few samples near a
#: singularity on the way through one are what the damped decoupling solve is for; more is a set-up to fix.
NEAR_SINGULAR_SHARE = 0.01


@dataclass
class Simulation:
    """The parts of one run.

    Built from a :class:`mobman.sim.spec.RunSpec` by :func:`mobman.sim.simulation.build` (which the keyword builders
    :func:`mobman.sim.simulation.build_paper_mode` and :func:`mobman.sim.simulation.build_full_mode` call).

    Attributes:
        mode: "paper" or "full".
        robot: the simulated robot (the log and figures refer to it).
        plant: what is integrated (the closed-form platform, or a :class:`mobman.sim.plants.Plant`).
        controller: the law (a :class:`mobman.backends.paper_mode.PaperModeModel` or a
            :class:`mobman.control.WholeBodyController`).
        sensor: what the controller sees of the plant's state (:class:`mobman.sim.faults.Sensor`), or None.
        recorder: the log's rows.
        options: duration, rate, logging.
        info: the run's record without its outcome (:class:`mobman.sim.record.RunInfo`); each result carries it
            with the outcome of its run.
        initial_state: the plant's state at t = 0.
        make_step: builds the step function of one run from the initial state.
        drive: full mode: how the law's output reaches the actuators (:class:`mobman.sim.actuation.TorqueDrive` or
            :class:`mobman.sim.actuation.VelocityDrive`, its servo and base controller); None in paper mode.
        planner: full mode: the platform's planner (:class:`mobman.planning.PlatformPlanner`; its record holds the
            last run's solves), or None.
    """

    mode: str
    robot: MobileManipulator
    plant: Any
    controller: Any
    sensor: Any
    recorder: RowRecorder
    options: SimulationOptions
    info: RunInfo
    initial_state: Any
    make_step: Callable[[Simulation, list[float]], Step] = field(repr=False)
    drive: Any = field(default=None, repr=False)
    planner: Any = field(default=None, repr=False)

    def run(self) -> SimulationResult:
        """Run k = 0..n_steps control periods and return the result.

        Errors come back with the partial log attached, and say which control rate the gains need when the run's was too
        low (:func:`mobman.sim.options.add_rate_hint`). A completed run with more than :data:`NEAR_SINGULAR_SHARE` of
        its samples near-singular issues one :class:`mobman.errors.NearSingularWarning` (module docstring).
        """
        self.recorder.reset()
        near_singular: list[float] = []
        step = self.make_step(self, near_singular)
        opts = self.options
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
            exc.partial_result = self._result(near_singular, False, str(exc))
            add_rate_hint(exc)
            raise
        except KeyboardInterrupt:  # Ctrl-C, or SIGTERM on the command line: the log so far is kept
            stopped = f"interrupted at t = {t:.4f} s"
            raise RunInterrupted(
                stopped, time_s=t, partial_result=self._result(near_singular, False, stopped)
            ) from None
        except SingularityError as exc:
            raise _hinted(
                SimulationError(
                    f"decoupling matrix singular at t = {t:.4f} s: {exc}",
                    time_s=t,
                    partial_result=self._result(near_singular, False, str(exc)),
                )
            ) from None
        except MobmanError as exc:
            raise _hinted(
                SimulationError(
                    f"at t = {t:.4f} s: {exc}", time_s=t, partial_result=self._result(near_singular, False, str(exc))
                )
            ) from exc
        finally:
            bar.close()
            if self.planner is not None:
                self.planner.close()
        result = self._result(near_singular, True)
        if self.mode == "full" and _VERDICT_FIELDS <= set(result.log):  # the task's verdict, in the record
            verdict = run_verdict(result, opts.tracking_tolerance_m).line()
            assert result.info is not None and result.info.outcome is not None  # _result gave it both
            result.info = dataclasses.replace(result.info, outcome=dataclasses.replace(result.info.outcome,
                                                                                       verdict=verdict))  # fmt: skip
        message = near_singular_message(self.robot, result, opts.n_steps + 1, opts.sigma_warning)
        if message is not None:
            warnings.warn(message, NearSingularWarning, stacklevel=_caller_stacklevel())
        blocked = path_blocked_message(result)
        if blocked is not None:
            warnings.warn(blocked, PathBlockedWarning, stacklevel=_caller_stacklevel())
        return result

    def _result(self, near_singular: list[float], completed: bool, stop: str | None = None) -> SimulationResult:
        log = self.recorder.log()
        outcome = RunOutcome(
            completed=completed,
            near_singular_samples=len(near_singular),
            first_near_singular_time_s=near_singular[0] if near_singular else None,
            stopped=stop or None,
            log_fields=tuple(log_fields(log).items()),
        )
        return SimulationResult(log=log, info=dataclasses.replace(self.info, outcome=outcome), robot=self.robot)


#: The log entries a run's verdict reads (:func:`mobman.sim.verdict.run_verdict`).
_VERDICT_FIELDS = {"t", "ee", "ee_des", "tau", "nu", "coords"}

#: The end effector counts as relaxed for :func:`path_blocked_message` above this undelivered acceleration
#: [m/s^2] (the velocity interface: velocity [m/s]) (the QP's rounding is below 1e-6).
BLOCKED_RELAXATION_M_S2 = 1e-3


def path_blocked_message(result: SimulationResult) -> str | None:
    """The one-line :class:`mobman.errors.PathBlockedWarning` text, or None when the path was never blocked.

    Never blocked: no logged sample has the end effector relaxed by more than :data:`BLOCKED_RELAXATION_M_S2` while a
    clearance row binds.
    """
    rows, relaxed = result.log.get("clearance_rows"), result.log.get("ee_relaxation_m_s2")
    if rows is None or relaxed is None or not len(rows):
        return None
    blocked = (rows > 0) & (relaxed > BLOCKED_RELAXATION_M_S2)
    if not blocked.any():
        return None
    first = float(result.t[int(np.argmax(blocked))])
    info = result.info
    velocity = info is not None and info.actuation is not None and info.actuation.mode == "velocity"
    what, unit = ("velocity", "m/s") if velocity else ("acceleration", "m/s^2")  # the velocity law relaxes velocities
    return (
        f"the end-effector task gave way to the clearances in {blocked.mean():.1%} of the logged samples, the first "
        f"at t = {first:.3f} s: the path, or the platform's way along it, comes within the margin of an obstacle "
        f"(largest undelivered end-effector {what} {float(relaxed[blocked].max()):.3g} {unit})"
    )


def near_singular_message(
    robot: MobileManipulator, result: SimulationResult, n_samples: int, sigma_warning: float
) -> str | None:
    """The one-line :class:`mobman.errors.NearSingularWarning` text for a run of ``robot``, or None.

    The run has ``n_samples`` control samples; None when no more than :data:`NEAR_SINGULAR_SHARE` of them had
    sigma_min(Phi) < ``sigma_warning`` [m/rad]: the rule is count > NEAR_SINGULAR_SHARE n_samples, with the count the
    result's :attr:`RunOutcome.near_singular_samples <mobman.sim.record.RunOutcome.near_singular_samples>`.

    The smallest sigma_min is taken over the logged samples (all of them unless ``log_every`` > 1).
    """
    info = result.info
    outcome = info.outcome if info is not None else None
    count = outcome.near_singular_samples if outcome is not None else 0
    if info is None or outcome is None or n_samples <= 0 or count <= NEAR_SINGULAR_SHARE * n_samples:
        return None
    logged = result.log.get("sigma_min")
    smallest = f"{float(logged.min()):.3g}" if logged is not None and logged.size else "not logged"
    first = outcome.first_near_singular_time_s
    head = (
        f"the decoupling matrix Phi was near-singular in {count / n_samples:.1%} of the run ({count} of {n_samples} "
        f"samples with sigma_min < {sigma_warning:g} m/rad, the first at t = {first:.3f} s, "
        f"smallest logged sigma_min {smallest} m/rad): "
    )
    cause = _orientation_cause(robot, result, sigma_warning)
    return head + (cause or _near_singular_cause(robot, info.reference_point_platform_m, sigma_warning))


def _orientation_cause(robot: MobileManipulator, result: SimulationResult, sigma_warning: float) -> str | None:
    """The hand's orientation rows as the cause of a near-singular Phi, when the position rows alone were regular.

    Checked at the logged sample of the smallest sigma_min (Phi of the end effector's position and Pr there, and the
    arm's position and orientation rows, :func:`mobman.core.preferred.wrist_regularity`); None for a run without an
    orientation task or when the position rows alone are near-singular too (the causes of a run without one).
    """
    info, log = result.info, result.log
    if info is None or info.orientation is None or "ee_rotation_des" not in log or not len(log["sigma_min"]):
        return None
    k = int(np.argmin(log["sigma_min"]))
    q = robot.configuration(log["coords"][k])
    points = OutputMap(robot, [end_effector(robot, dims=3), reference_point(*info.reference_point_platform_m)],
                       RollingConstraints(robot).S)  # fmt: skip
    sigma_points = float(np.linalg.svd(points.evaluate(q, np.zeros(robot.nv)).phi, compute_uv=False)[-1])
    if sigma_points < sigma_warning:
        return None
    wrist = wrist_regularity(robot, robot.create_data(), q, info.orientation, log["ee_rotation_des"][k])
    return (
        f"the hand's orientation rows made it singular: at t = {float(log['t'][k]):.3f} s the end effector's position "
        f"and Pr alone give sigma_min {sigma_points:.3g} m/rad, and the arm's position and orientation rows "
        f"{wrist:.3g}: the arm was near a posture where it cannot turn the hand about every axis of the task while it "
        "holds the position (a singularity of the pose the position alone does not have, as when wrist axes line "
        "up); keep the target orientations away from it, or hold a tool axis only (orientation 'level')"
    )


def _near_singular_cause(robot: MobileManipulator, pr: Any, sigma_warning: float) -> str:
    """What made Phi near-singular: Pr near the wheel axle line (its block caps sigma_min), or the arm."""
    kappa = reference_point_regularity(robot, pr)
    cap = robot.drive.wheel_radius_m / np.sqrt(2.0) * kappa
    if cap >= sigma_warning:
        return (
            f"Pr's block of Phi is regular (sigma_min {cap:.3g} m/rad), so the arm was near a singular posture; "
            "start it away from one (e.g. at its preferred configuration) and keep the target well inside its reach"
        )
    ahead = float(pr[0]) - robot.drive.axle_midpoint_m[0]
    return (
        f"Pr at ({float(pr[0]):.4f}, {float(pr[1]):.4f}) m in the platform frame is {ahead:.4f} m ahead of the wheel "
        f"axle, which caps sigma_min at {cap:.3g} m/rad (regularity kappa {kappa:.3g}); move Pr away from the axle "
        f"(the reference_point_m argument), e.g. to the Pr of mobman.core.preferred.preferred_configuration, which "
        f"keeps kappa >= min_pr_regularity (default {MIN_PR_REGULARITY:g})"
    )


def _caller_stacklevel() -> int:
    """The ``stacklevel`` of :func:`warnings.warn` that names the first caller outside the mobman package.

    That is the user's line, counted from the function that calls this one.
    """
    package = Path(__file__).resolve().parents[1]
    frame: FrameType | None = sys._getframe(1)
    level = 1
    while frame is not None and Path(frame.f_code.co_filename).resolve().is_relative_to(package):
        frame, level = frame.f_back, level + 1
    return level


def _hinted(error: SimulationError) -> SimulationError:
    """``error`` with the control rate its gains need when the run's was too low (:func:`add_rate_hint`)."""
    add_rate_hint(error)
    return error


def completed_or_partial(
    run: Callable[[], SimulationResult],
) -> tuple[SimulationResult | None, float | None]:
    """``(result, None)`` when ``run()`` completes, ``(partial log, failure time [s])`` when it fails.

    It fails with a :class:`SimulationError`; studies that compare several runs keep going and report the failure.
    """
    try:
        return run(), None
    except SimulationError as exc:
        return exc.partial_result, exc.time_s
