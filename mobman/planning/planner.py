"""The platform's planner at its own rate, beside the law at its own: plans made in a thread, never waited for.

Every planner period T_p = 1 / rate (20 Hz by default) of the run's time, a plan is asked for from the platform's
state then (P0's pose and twist as the law sees them) and the hand's future over the horizon:

* a path known in advance (:func:`mobman.paths.known_in_advance`) is read over the horizon;
* any other (an online path, a teleoperator) is extrapolated at constant velocity from its sample now;

:attr:`PlatformPlanner.prediction` says which. The solve runs in the planner's thread while the law goes on with the
plan it has. A plan asked for at t_r is taken up at t_r + T_p when its solve took at most T_p of wall time, else at
the first planner period after t_r + its solve time: it is *late*, and the law has gone on with the last plan
meanwhile (the planner asks for no other plan while one is being solved: one thread). In a simulation the run's time
is not the wall's, so when the loop reaches t_r + T_p before the solve ends it waits for it; what the plan's timing
would have been on the robot is the wall time the solve took, which is what decides "late". On a robot (``waits``
False: the run's time is the robot's) the loop never waits: a solve not ended is looked for again each period, and
its plan is taken up at the first period after it ended (late when that is after t_r + T_p). A plan the solver fails
to make is recorded and the last plan stays. Until the first plan is taken up, and whenever the plan in use has run
past its horizon, the law has no plan and follows the end effector as it does without a planner.

:meth:`PlatformPlanner.record` holds every solve (when it was asked for, its wall time, the solver's status, the slacks,
late or not), the figures and the table's solve times come from it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from mobman._types import FloatArray
from mobman.core.distances.shapes import Footprint, ObstacleLike
from mobman.core.model import MobileManipulator
from mobman.core.platform_plan import PlatformSample
from mobman.description.base_profile import BaseProfile
from mobman.paths import PathSample, PathSource, known_in_advance
from mobman.planning.bounds import motion_limits
from mobman.planning.capsules import obstacle_rows
from mobman.planning.ocp import (
    SLACK_SAID_M2,
    PlannerOptions,
    PlanResult,
    PlatformOcp,
    PlatformPlan,
)
from mobman.planning.reach import arm_workspace

#: A hand speed below this [m/s] gives no direction to the heading's cost.
STILL_M_S = 1e-6


@dataclass
class PlannerRecord:
    """Every solve of a run, in the order asked for (times [s], slacks [m^2]).

    Attributes:
        requested_s: when each plan was asked for (the run's time).
        solve_s: each solve's wall time.
        status: the solver's word for each.
        clearance_slack_m2, reach_slack_m2: the largest s and s' of each plan (NaN for a failed solve).
        late: whether each plan was taken up later than one planner period after it was asked for.
        adopted_s: when each plan was taken up (NaN for a failed solve).
        plans: the plans made (None for a failed solve), for the figures.
        start: where each plan taken was started from (:attr:`mobman.planning.ocp.PlanResult.start`).
        starts: how many starts each plan solved (more than one where the tracks beside the path were solved too).
        period_s: the time between plans asked for [s] (NaN when not given).
    """

    requested_s: list[float] = field(default_factory=list)
    solve_s: list[float] = field(default_factory=list)
    status: list[str] = field(default_factory=list)
    clearance_slack_m2: list[float] = field(default_factory=list)
    reach_slack_m2: list[float] = field(default_factory=list)
    late: list[bool] = field(default_factory=list)
    adopted_s: list[float] = field(default_factory=list)
    plans: list[PlatformPlan | None] = field(default_factory=list)
    start: list[str] = field(default_factory=list)
    starts: list[int] = field(default_factory=list)
    period_s: float = math.nan

    @property
    def failures(self) -> int:
        """Solves that made no plan."""
        return sum(plan is None for plan in self.plans)

    def solve_ms(self) -> FloatArray:
        """The solves' wall times [ms]."""
        return 1e3 * np.asarray(self.solve_s, dtype=float)


class PlatformPlanner:
    """The planner of the module docstring.

    Args:
        ocp: the problem (:class:`mobman.planning.ocp.PlatformOcp`).
        path: the end effector's path.
        obstacles: the obstacles as :func:`mobman.planning.capsules.obstacle_rows`.
        twist_from_wheels: (2, 2), P0's (v, omega) from the wheel rates
            (:func:`mobman.control.velocity.twist_from_wheels`).
        waits: whether the loop waits for a solve not ended at its period (a simulation), or goes on (a robot).

    Attributes:
        prediction: "path" (read ahead) or "constant velocity" (extrapolated), as the module docstring says.
        record: every solve so far (:class:`PlannerRecord`).
    """

    def __init__(
        self,
        ocp: PlatformOcp,
        path: PathSource,
        obstacles: FloatArray,
        twist_from_wheels: FloatArray,
        *,
        waits: bool = True,
    ):
        self.ocp, self.path, self.obstacles = ocp, path, np.asarray(obstacles, dtype=float)
        self.waits = waits
        self.options = ocp.options
        self._twist = np.asarray(twist_from_wheels, dtype=float)
        self.prediction = "path" if known_in_advance(path) else "constant velocity"
        self._pool: ThreadPoolExecutor | None = None
        self.reset()

    def reset(self) -> None:
        """Start a run: no plan, nothing asked for, an empty record."""
        self.close()
        self.ocp.reset()
        self.record = PlannerRecord(period_s=self.options.period_s)
        self._plan: PlatformPlan | None = None
        self._pending: Future[PlanResult] | None = None
        self._pending_result: PlanResult | None = None
        self._requested_s = -math.inf
        self._due_s = math.inf

    def close(self) -> None:
        """Stop the planner's thread (a new one starts with the next plan asked for)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def hand_forecast(self, t_s: float, now: PathSample) -> FloatArray:
        """(N+1, 4): the hand's predicted (x, y) and unit direction of travel (0 when still) at the nodes from ``t_s``.

        ``now``: the path's sample at ``t_s``; read ahead or extrapolated as :attr:`prediction` says.
        """
        o = self.options
        offsets = o.dt_s * np.arange(o.nodes + 1)
        if self.prediction == "path":
            samples = [now] + [self.path.sample(t_s + float(tau)) for tau in offsets[1:]]
            position = np.array([s.position[:2] for s in samples], dtype=float)
            velocity = np.array([s.velocity[:2] for s in samples], dtype=float)
        else:
            v = np.asarray(now.velocity[:2], dtype=float)
            position = np.asarray(now.position[:2], dtype=float) + offsets[:, None] * v
            velocity = np.repeat(v[None, :], o.nodes + 1, axis=0)
        speed = np.linalg.norm(velocity, axis=1)
        direction = np.where(speed[:, None] > STILL_M_S, velocity / np.maximum(speed, STILL_M_S)[:, None], 0.0)
        return np.hstack((position, direction))

    def reference(self, t_s: float, coords: FloatArray, nu: FloatArray, now: PathSample) -> PlatformSample | None:
        """Pr's planned motion at ``t_s`` [s] for the law, after taking up a plan that is due and asking for the next.

        ``coords``, ``nu``: the state as the law sees it (P0's pose is ``coords[:3]``); ``now``: the path's sample.
        """
        next_s = self._requested_s + self.options.period_s  # -inf before the first request
        if self._pending is not None and t_s >= next_s - 1e-12 and (self.waits or self._pending.done()):
            self._collect(t_s)
        if self._pending_result is not None and t_s >= self._due_s - 1e-12:
            self._adopt(t_s)
        if self._pending is None and self._pending_result is None and t_s >= next_s - 1e-12:
            self._ask(t_s, coords, nu, now)
        plan = self._plan
        if plan is None or t_s > plan.end_s:
            return None
        return plan.sample(t_s)

    def line(self) -> str:
        """One line on the run's plans: how many, their solve times, the late and failed ones, what they could not keep.

        What they could not keep: from the first plan that took a clearance or a reach slack above
        :data:`SLACK_SAID_M2`, and the largest.
        """
        r = self.record
        if not r.solve_s:
            return "planner: no plan was made"
        ms = r.solve_ms()
        text = (f"planner: {len(ms)} plans (the hand's future: {self.prediction}), solve median "
                f"{np.median(ms):.1f} ms, p99 {np.percentile(ms, 99):.1f} ms, {sum(r.late)} late, "
                f"{r.failures} failed")  # fmt: skip
        beside = [k for k, start in enumerate(r.start) if start not in ("warm", "cold")]
        if beside:
            text += (f"; {len(beside)} plans started beside the hand's path, the first at "
                     f"t = {r.requested_s[beside[0]]:.2f} s ({r.start[beside[0]]})")  # fmt: skip
        for what, slacks in (("a clearance", r.clearance_slack_m2), ("the hand's reach", r.reach_slack_m2)):
            values = np.nan_to_num(np.asarray(slacks, dtype=float), nan=0.0)
            over = np.flatnonzero(values > SLACK_SAID_M2)
            if len(over):
                text += (f"; from t = {r.requested_s[over[0]]:.2f} s the plans could not keep {what} "
                         f"(largest slack {values.max():.3g} m^2)")  # fmt: skip
        return text

    def plan_age_s(self, t_s: float) -> float:
        """How long ago the plan in use was asked for [s]; NaN without one."""
        return math.nan if self._plan is None else t_s - self._plan.t0_s

    def _ask(self, t_s: float, coords: FloatArray, nu: FloatArray, now: PathSample) -> None:
        v, omega = self._twist.dot(np.asarray(nu[:2], dtype=float))
        state = np.array((coords[0], coords[1], coords[2], v, omega), dtype=float)
        hand = self.hand_forecast(t_s, now)
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mobman-planner")
        self._requested_s = t_s
        self._pending = self._pool.submit(self.ocp.solve, t_s, state, hand, self.obstacles)

    def _collect(self, t_s: float) -> None:
        """The pending solve's result, and when it is due (module docstring).

        Waiting for it in wall time where the planner :attr:`waits` (the run's time stands still); else it has ended.
        """
        assert self._pending is not None
        result = self._pending.result()
        self._pending = None
        period = self.options.period_s
        periods = max(1, math.ceil(result.solve_s / period - 1e-9))
        self._pending_result = result
        self._due_s = self._requested_s + periods * period
        if not self.waits:  # the robot's time went on while it was solved: due now, late if after one period
            self._due_s = t_s
            periods = 1 if t_s <= self._requested_s + period + 1e-9 else 2
        r = self.record
        r.requested_s.append(self._requested_s)
        r.solve_s.append(result.solve_s)
        r.status.append(result.status)
        r.clearance_slack_m2.append(result.slack_m2[0])  # NaN for a failed solve (PlanResult)
        r.reach_slack_m2.append(result.slack_m2[1])
        r.late.append(periods > 1)
        r.plans.append(result.plan)
        r.adopted_s.append(math.nan)
        r.start.append(result.start)
        r.starts.append(result.starts)

    def _adopt(self, t_s: float) -> None:
        result = self._pending_result
        assert result is not None
        self._pending_result = None
        if result.plan is not None:
            self._plan = result.plan
            self.record.adopted_s[-1] = t_s


def platform_planner(
    robot: MobileManipulator,
    reference_point_m: FloatArray,
    preferred_arm_q: FloatArray,
    path: PathSource,
    obstacles: Sequence[ObstacleLike],
    footprint: Footprint,
    twist_from_wheels: FloatArray,
    profile: BaseProfile | None = None,
    options: PlannerOptions | None = None,
    *,
    waits: bool = True,
    barrier: float | None = None,
) -> PlatformPlanner:
    """The planner of a run on ``robot``: its bounds, arm's workspace, footprint's disc and the obstacles.

    The bounds are ``profile``'s (:func:`mobman.planning.bounds.motion_limits`); the workspace is the arm's at the
    path's start height; the disc is centred between ``footprint``'s vertices and holds it.

    ``reference_point_m``: Pr in P [m]; ``preferred_arm_q``: the arm's preferred posture; ``twist_from_wheels`` and
    ``waits``: as :class:`PlatformPlanner` takes them; ``barrier``: k [1/s] of the law's footprint rows, whose
    approach the plan keeps to (gamma of (P3), :mod:`mobman.planning.ocp`).
    """
    start = np.asarray(path.sample(0.0).position, dtype=float)
    workspace = arm_workspace(robot, preferred_arm_q, float(start[2]) if len(start) == 3 else None)
    vertices = np.asarray(footprint.vertices_m, dtype=float)
    centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    radius = float(np.linalg.norm(vertices - centre, axis=1).max()) + footprint.radius_m
    ocp = PlatformOcp(
        np.asarray(reference_point_m, dtype=float), radius, motion_limits(robot, profile), workspace.centre_m,
        workspace.radius_m, options, footprint_centre_m=centre, barrier=barrier, obstacle_count=len(obstacles),
        workspace_inner_radius_m=workspace.inner_radius_m,
    )  # fmt: skip
    return PlatformPlanner(ocp, path, obstacle_rows(obstacles), twist_from_wheels, waits=waits)
