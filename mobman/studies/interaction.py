"""Dynamic interaction study: how much each coupling term of the torque law matters.

The same coordinated run is simulated with the four torque laws of
:mod:`mobman.control.whole_body` (``compensation`` = "none", "platform", "arm",
"full") on the same coupled plant, and the tracking errors are compared.
A law that loses the robot (divergence, a singular decoupling matrix) is
reported with the time it failed and the errors up to then.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mobman.control.whole_body import Compensation, Coordination
from mobman.sim.metrics import format_value, markdown_table
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import completed_or_partial
from mobman.studies.scenarios import run_named

#: The order of the table's rows: from no coupling compensated to all of it.
STUDY_ORDER: tuple[Compensation, ...] = ("none", "platform", "arm", "full")
_LABELS = {
    "none": "no compensation",
    "platform": "platform compensates the arm",
    "arm": "arm compensates the platform",
    "full": "full compensation",
}


@dataclass(frozen=True)
class InteractionRow:
    """Tracking errors of one torque law after the transient.

    Attributes:
        compensation: "none", "platform", "arm" or "full".
        ee_rms_m: RMS end-effector error after ``settle_s`` [m].
        ee_max_m: largest end-effector error after ``settle_s`` [m].
        pr_rms_m: RMS distance of Pr from the end effector's (x, y) after ``settle_s`` [m].
        ee_max_run_m: largest end-effector error over the whole run (up to a failure) [m].
        failed_at_s: when the run stopped early, else None [s].
    """

    compensation: str
    label: str
    ee_rms_m: float
    ee_max_m: float
    pr_rms_m: float
    ee_max_run_m: float
    failed_at_s: float | None

    def as_dict(self) -> dict[str, Any]:
        """The row's fields by name, as a dict (units as the attributes)."""
        return asdict(self)


def errors_after(result: SimulationResult, settle_s: float) -> tuple[float, float, float]:
    """(EE RMS, EE max, Pr RMS) over the samples after ``settle_s`` (NaN when there are none) [m]."""
    t = result.t
    late = t >= settle_s
    if not np.any(late):
        return float("nan"), float("nan"), float("nan")
    ee = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)[late]
    pr = np.linalg.norm(result["pr"] - result["ee"][:, :2], axis=1)[late]
    return float(np.sqrt(np.mean(ee**2))), float(ee.max()), float(np.sqrt(np.mean(pr**2)))


def interaction_study(
    robot_name: str = "paper",
    path_name: str = "circle",
    *,
    duration_s: float = 10.0,
    settle_s: float = 2.0,
    control_rate_hz: float = 1000.0,
    coordination: Coordination = "seed",
) -> list[InteractionRow]:
    """The four torque laws on the same run; rows in the order none, platform, arm, full.

    The default coordination is the seed's (Pr moves with the end effector), where the platform
    carries the end effector and the coupling terms weigh most; ``"arm_leads"`` studies the default
    coordination of full-mode runs.
    """
    rows = []
    for comp in STUDY_ORDER:
        res, failed = completed_or_partial(
            functools.partial(
                run_named,
                robot_name,
                path_name,
                "full",
                duration_s=duration_s,
                control_rate_hz=control_rate_hz,
                compensation=comp,
                coordination=coordination,
            )
        )
        if res is None or len(res) == 0:
            rows.append(InteractionRow(comp, _LABELS[comp], np.nan, np.nan, np.nan, np.nan, failed))
            continue
        ee_rms, ee_max, pr_rms = errors_after(res, settle_s)
        ee_run = float(np.linalg.norm(res["ee"] - res["ee_des"], axis=1).max())
        rows.append(InteractionRow(comp, _LABELS[comp], ee_rms, ee_max, pr_rms, ee_run, failed))
    return rows


def interaction_table(rows: list[InteractionRow], settle_s: float = 2.0) -> str:
    """A Markdown table of the rows."""
    header = ("torque law", f"EE RMS after {settle_s:g} s [m]", f"EE max after {settle_s:g} s [m]", "Pr RMS [m]",
              "EE max, whole run [m]", "outcome")  # fmt: skip
    f = format_value
    lines = []
    for r in rows:
        outcome = "completed" if r.failed_at_s is None else f"lost at t = {r.failed_at_s:.3f} s"
        lines.append((r.label, f(r.ee_rms_m), f(r.ee_max_m), f(r.pr_rms_m), f(r.ee_max_run_m), outcome))
    return markdown_table(header, lines)
