"""Summary numbers of a run: tracking error, backward motion of P0, manipulability, limits."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np

from mobman._types import FloatArray
from mobman.description.limits import RobotLimits
from mobman.errors import MobmanError
from mobman.sim.results import SimulationResult

#: Forward speeds of P0 below -BACKWARD_SPEED_TOL count as backward motion [m/s]; 1 mm/s ignores round-off.
BACKWARD_SPEED_TOL = 1e-3


def format_value(x: float) -> str:
    """A metric with 3 significant digits, or "n/a" where nothing was measured (e.g. a run lost early)."""
    return "n/a" if not np.isfinite(x) else f"{x:.3g}"


def backward_motion(
    t: FloatArray, v_forward: FloatArray, tol: float = BACKWARD_SPEED_TOL
) -> tuple[float, float | None]:
    """(total time [s] with v < -tol, time of the first backward sample or None)."""
    back = v_forward < -tol
    if not np.any(back):
        return 0.0, None
    dt = np.diff(t, append=t[-1])
    return float(np.sum(dt[back])), float(t[np.argmax(back)])


@dataclass(frozen=True)
class RunSummary:
    """Numbers that tell how a coordinated run went.

    Attributes:
        final_error_m: |y_des - y| of Pr at the end [m].
        max_error_after_settle_m: largest Pr error after ``settle_time_s`` [m].
        rms_error_after_settle_m: RMS Pr error after ``settle_time_s`` [m].
        backward_motion_s: time P0 moved backward faster than 1 mm/s [s].
        backward_motion_start_s: when that started [s], or None.
        min_manipulability_ratio: smallest w / w_max over the run.
        final_manipulability_ratio: w / w_max at the end.
        peak_torque_nm: largest |tau| [N m].
    """

    name: str
    settle_time_s: float
    final_error_m: float
    max_error_after_settle_m: float
    rms_error_after_settle_m: float
    backward_motion_s: float
    backward_motion_start_s: float | None
    min_manipulability_ratio: float
    final_manipulability_ratio: float
    peak_torque_nm: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def line(self) -> str:
        start = "" if self.backward_motion_start_s is None else f" from t = {self.backward_motion_start_s:.3f} s"
        return (
            f"{self.name}: Pr error final {self.final_error_m:.2e} m, max after {self.settle_time_s:g} s "
            f"{self.max_error_after_settle_m:.2e} m; P0 backward for {self.backward_motion_s:.3f} s{start}; "
            f"manipulability min {100 * self.min_manipulability_ratio:.2f} % of max, "
            f"final {100 * self.final_manipulability_ratio:.3f} %; peak torque {self.peak_torque_nm:.1f} N m"
        )


def summarize(result: SimulationResult, name: str | None = None, settle_time_s: float = 5.0) -> RunSummary:
    """The :class:`RunSummary` of a coordinated run."""
    t = result.t
    err = np.linalg.norm(result["y_des"] - result["y"], axis=1)
    late = t >= settle_time_s
    back_s, back_start = backward_motion(t, result["v_p0"])
    w_max = float(result.metadata.get("max_manipulability", np.max(result["manipulability"])))
    w = result["manipulability"] / w_max
    return RunSummary(
        name=name or str(result.metadata.get("case", "run")),
        settle_time_s=settle_time_s,
        final_error_m=float(err[-1]),
        max_error_after_settle_m=float(err[late].max()) if np.any(late) else float("nan"),
        rms_error_after_settle_m=float(np.sqrt(np.mean(err[late] ** 2))) if np.any(late) else float("nan"),
        backward_motion_s=back_s,
        backward_motion_start_s=back_start,
        min_manipulability_ratio=float(w.min()),
        final_manipulability_ratio=float(w[-1]),
        peak_torque_nm=float(np.abs(result["tau"]).max()),
    )


#: A logged value counts as beyond its limit when it exceeds it by more than this, relative [1].
LIMIT_TOLERANCE = 1e-6


class LimitCheck(NamedTuple):
    """The logged run against a robot's limits (the check a user can redo from the log).

    Attributes:
        torque_violations, rate_violations, position_violations: logged samples with a joint of nu
            beyond its effort, velocity or position limit by more than :data:`LIMIT_TOLERANCE`.
        worst_torque_ratio, worst_rate_ratio: the largest |tau| / effort and |nu| / velocity limit over
            the run and the joints (1 = at the limit).
        worst_position_excess: the largest excursion beyond a position limit, as a fraction of the
            joint's range (0 when none, negative: the closest approach, inside).
        total: logged samples with any violation (a sample counts once, whatever it breaks).
    """

    torque_violations: int
    worst_torque_ratio: float
    rate_violations: int
    worst_rate_ratio: float
    position_violations: int
    worst_position_excess: float
    total: int


def check_limits(result: SimulationResult, limits: RobotLimits) -> LimitCheck:
    """Compare a full-mode log's ``tau``, ``nu`` and ``coords`` with ``limits``."""
    effort, velocity, lower, upper = limits.joints.arrays()
    robot = result.robot
    if robot is None:
        raise MobmanError("check_limits needs the result's robot (a result loaded from disk has none)")
    tau, nu = np.abs(result["tau"]), np.abs(result["nu"])
    q = result["coords"][:, robot.nu_v_indices]
    torque_ratio = tau / effort
    rate_ratio = nu / velocity
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    excess = np.maximum(q - upper, lower - q) / span
    tol = LIMIT_TOLERANCE
    torque = np.any(torque_ratio > 1.0 + tol, axis=1)
    rate = np.any(rate_ratio > 1.0 + tol, axis=1)
    position = np.any(q > upper + tol * np.abs(upper), axis=1) | np.any(q < lower - tol * np.abs(lower), axis=1)
    return LimitCheck(
        int(torque.sum()),
        float(torque_ratio.max(initial=0.0)),
        int(rate.sum()),
        float(rate_ratio.max(initial=0.0)),
        int(position.sum()),
        float(np.max(np.where(np.isfinite(excess), excess, -np.inf), initial=-np.inf)),
        int((torque | rate | position).sum()),
    )
