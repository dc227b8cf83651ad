"""A simulation built and ready to run: its parts can be inspected before :meth:`Simulation.run`.

Each control period the step function reads the path at the current time only, computes the
law, logs the sample and integrates the plant over one period with the torques held. Failures
never lose the log: a :class:`SimulationError` (or :class:`ReachError`) carries the result up to
the failing sample in ``partial_result``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.description.paper_model import platform_parameters
from mobman.errors import MobmanError, SimulationError, SingularityError
from mobman.sim.logs import RowRecorder
from mobman.sim.options import SimulationOptions
from mobman.sim.results import SimulationResult

#: step(k, t): one control period k at time t [s]; made fresh for every run.
Step = Callable[[int, float], None]


@dataclass
class Simulation:
    """The parts of one run, built by :func:`mobman.sim.simulation.build_paper_mode` or
    :func:`mobman.sim.simulation.build_full_mode`.

    Attributes:
        mode: "paper" or "full".
        robot: the simulated robot (the log and figures refer to it).
        plant: what is integrated (the closed-form platform, or a :class:`mobman.sim.plants.Plant`).
        controller: the law (a :class:`mobman.backends.paper_mode.PaperModeModel` or a
            :class:`mobman.control.WholeBodyController`).
        sensor: what the controller sees of the plant's state (:class:`mobman.sim.faults.Sensor`), or None.
        recorder: the log's rows.
        options: duration, rate, logging.
        metadata: what the result's metadata starts from.
        initial_state: the plant's state at t = 0.
        make_step: builds the step function of one run from the initial state.
    """

    mode: str
    robot: MobileManipulator
    plant: Any
    controller: Any
    sensor: Any
    recorder: RowRecorder
    options: SimulationOptions
    metadata: dict[str, Any]
    initial_state: Any
    make_step: Callable[[Simulation, list[float]], Step] = field(repr=False)

    def run(self) -> SimulationResult:
        """Run k = 0..n_steps control periods and return the result; errors come back with the partial log
        attached."""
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
            raise
        except SingularityError as exc:
            raise SimulationError(
                f"decoupling matrix singular at t = {t:.4f} s: {exc}",
                time_s=t,
                partial_result=self._result(near_singular, False, str(exc)),
            ) from None
        except MobmanError as exc:
            raise SimulationError(
                f"at t = {t:.4f} s: {exc}", time_s=t, partial_result=self._result(near_singular, False, str(exc))
            ) from exc
        finally:
            bar.close()
        return self._result(near_singular, True)

    def _result(self, near_singular: list[float], completed: bool, stop: str | None = None) -> SimulationResult:
        m = dict(self.metadata)
        m["near_singular_samples"] = len(near_singular)
        m["first_near_singular_time_s"] = near_singular[0] if near_singular else None
        if stop:
            m["stopped"] = stop
        return SimulationResult(log=self.recorder.log(), metadata=m, robot=self.robot, completed=completed)


def common_metadata(
    robot: MobileManipulator,
    mode: str,
    pr_platform: FloatArray,
    opts: SimulationOptions,
    extra: Mapping[str, Any] | None,
) -> dict[str, Any]:
    """The metadata every run records."""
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


def completed_or_partial(
    run: Callable[[], SimulationResult],
) -> tuple[SimulationResult | None, float | None]:
    """``(result, None)`` when ``run()`` completes, ``(partial log, failure time [s])`` when it fails with a
    :class:`SimulationError` (studies that compare several runs keep going and report the failure)."""
    try:
        return run(), None
    except SimulationError as exc:
        return exc.partial_result, exc.time_s
