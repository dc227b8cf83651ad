"""Toward the real robot: the same controllers on mobman's exact plant and on an independent MuJoCo plant.

They run through torques or a velocity interface, with exact sensing or wheel odometry.

Two cases:

* ``paper case i``: the seed's case i (the paper robot, the end effector along +Y at 0.5 m/s) in full
  mode with the seed's coordination (:func:`mobman.studies.scenarios.run_paper_case_full`): the case
  where P0 first moves backward.
* ``tiago circle``: TIAGo, the 1 m circle at 0.3 m/s, the default (arm-leads) coordination.

Each runs on every combination of plant ("exact", "mujoco"), actuation ("torque", "velocity") and
sensing ("exact": the true state; "odometry": the pose dead-reckoned from the wheel encoders).
Each row holds the end-effector error against the path as it really is and as the robot
estimates it (the path is given in the odometry frame, which is the world frame at t = 0), Pr's
error, the wheels' slip, the odometry's drift at the end and P0's backward motion.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mobman.errors import InputError
from mobman.sim.actuation import ActuationOptions
from mobman.sim.metrics import backward_motion, format_value, markdown_table
from mobman.sim.results import SimulationResult
from mobman.sim.runner import completed_or_partial
from mobman.sim.sensing import SensingOptions, pose_error
from mobman.studies.scenarios import CASE_I, run_named, run_paper_case_full

CASES: tuple[str, ...] = ("paper case i", "tiago circle")
PLANT_CHOICES: tuple[str, ...] = ("exact", "mujoco")
ACTUATIONS: tuple[str, ...] = ("torque", "velocity")
SENSINGS: dict[str, SensingOptions] = {"exact": SensingOptions(), "odometry": SensingOptions(odometry=True)}
#: The transient left out of the error columns [s].
SETTLE_S = 2.0


def run_case(
    case: str,
    *,
    plant: str = "exact",
    actuation: str = "torque",
    sensing: str = "exact",
    duration_s: float = 10.0,
    progress: bool = False,
) -> SimulationResult:
    """One of :data:`CASES` on a plant, through an interface, with a sensing (see the module docstring)."""
    if sensing not in SENSINGS:
        raise InputError(f"unknown sensing {sensing!r}; choose one of {tuple(SENSINGS)}")
    how: dict[str, Any] = {
        "plant": plant,
        "actuation": ActuationOptions(mode=actuation),  # type: ignore[arg-type]
        "sensing": SENSINGS[sensing],
        "duration_s": duration_s,
        "progress": progress,
    }
    if case == "paper case i":
        return run_paper_case_full(CASE_I, **how)
    if case == "tiago circle":
        return run_named("tiago", "circle", "full", speed_m_s=0.3, **how)
    raise InputError(f"unknown case {case!r}; choose one of {CASES}")


@dataclass(frozen=True)
class SimToRealRow:
    """One case on one plant, actuation and sensing (lengths [m], speeds [m/s], times [s])."""

    case: str
    plant: str
    actuation: str
    sensing: str
    ee_rms_true_m: float
    ee_rms_estimated_m: float
    pr_rms_m: float
    slip_max_m_s: float
    slip_rms_m_s: float
    odometry_drift_m: float
    backward_motion_s: float
    completed: bool
    failed_at_s: float | None

    def as_dict(self) -> dict[str, Any]:
        """The row's fields by name, as a dict (units as the attributes)."""
        return asdict(self)


def sim_to_real_row(
    case: str, plant: str, actuation: str, sensing: str, result: SimulationResult, failed_at_s: float | None
) -> SimToRealRow:
    """The row of one run (errors over the samples after :data:`SETTLE_S`)."""
    t, late = result.t, result.t >= SETTLE_S
    ee_true = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)
    ee_est = np.linalg.norm(result.log.get("ee_est", result["ee"]) - result["ee_des"], axis=1)
    pr = np.linalg.norm(result["pr"] - result["ee"][:, :2], axis=1)
    slip = result.log.get("slip", np.zeros((len(t), 3)))
    slip_speed = np.hypot(slip[:, 0], slip[:, 1])  # the contact's sliding speed at P0 [m/s]
    pose = result["coords"][:, :3]
    drift = pose_error(result.log.get("pose_est", pose), pose)[:, 0]

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x[late] ** 2))) if np.any(late) else math.nan

    return SimToRealRow(
        case=case,
        plant=plant,
        actuation=actuation,
        sensing=sensing,
        ee_rms_true_m=rms(ee_true),
        ee_rms_estimated_m=rms(ee_est),
        pr_rms_m=rms(pr),
        slip_max_m_s=float(slip_speed.max()) if len(t) else math.nan,
        slip_rms_m_s=float(np.sqrt(np.mean(slip_speed**2))) if len(t) else math.nan,
        odometry_drift_m=float(drift[-1]) if len(t) else math.nan,
        backward_motion_s=backward_motion(t, result["v_p0"])[0],
        completed=result.completed,
        failed_at_s=failed_at_s,
    )


def sim_to_real_study(
    cases: Sequence[str] = CASES,
    plants: Sequence[str] = PLANT_CHOICES,
    actuations: Sequence[str] = ACTUATIONS,
    sensings: Sequence[str] = tuple(SENSINGS),
    *,
    duration_s: float = 10.0,
    progress: bool = False,
) -> tuple[list[SimToRealRow], dict[str, SimulationResult]]:
    """Every combination, in order; the rows and the results by "case / plant / actuation / sensing"."""
    for name, given, known in (("sensing", sensings, SENSINGS), ("actuation", actuations, ACTUATIONS),
                               ("case", cases, CASES), ("plant", plants, PLANT_CHOICES)):  # fmt: skip
        unknown = [g for g in given if g not in known]
        if unknown:  # before any run
            raise InputError(f"unknown {name} {unknown}; choose from {tuple(known)}")
    combos = [(c, p, a, s) for c in cases for p in plants for a in actuations for s in sensings]
    rows, results = [], {}
    for i, (case, plant, actuation, sensing) in enumerate(combos):
        if progress:
            print(f"[{i + 1}/{len(combos)}] {case}: {plant} plant, {actuation}, {sensing} sensing", flush=True)
        result, failed_at = completed_or_partial(
            functools.partial(run_case, case, plant=plant, actuation=actuation, sensing=sensing, duration_s=duration_s)
        )
        if result is None:
            continue
        rows.append(sim_to_real_row(case, plant, actuation, sensing, result, failed_at))
        results[" / ".join((case, plant, actuation, sensing))] = result
    return rows, results


def sim_to_real_table(rows: Sequence[SimToRealRow]) -> str:
    """A Markdown table of the rows (errors in mm, slip in mm/s)."""
    header = ("case", "plant", "actuation", "sensing", "EE RMS true [mm]", "EE RMS estimated [mm]", "Pr RMS [mm]",
              "slip max [mm/s]", "slip RMS [mm/s]", "odometry drift at end [mm]", "P0 backward [s]")  # fmt: skip
    lines = []
    for r in rows:
        cells = [
            r.case, r.plant, r.actuation, r.sensing,
            *(format_value(1e3 * x) for x in (r.ee_rms_true_m, r.ee_rms_estimated_m, r.pr_rms_m)),
            *(format_value(1e3 * x) for x in (r.slip_max_m_s, r.slip_rms_m_s, r.odometry_drift_m)),
            f"{r.backward_motion_s:.3f}" + ("" if r.completed else f" (stopped at {r.failed_at_s:.2f} s)"),
        ]  # fmt: skip
        lines.append(cells)
    return markdown_table(header, lines)
