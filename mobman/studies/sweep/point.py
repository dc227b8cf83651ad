"""One sweep point: a paper-mode or full-mode run of its scenario, summarized as a row of the table."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from mobman.control.gains import Gains
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.description.robots import paper_robot
from mobman.errors import InputError, MobmanError, ReachError
from mobman.paths import LinePath
from mobman.sim.metrics import summarize
from mobman.sim.simulation import SimulationOptions, simulate_paper_mode
from mobman.studies.sweep.failures import failure_cells
from mobman.studies.sweep.full_point import run_full_point
from mobman.studies.sweep.schema import COLUMNS, NEEDS_KEYS, POINT_KEYS, point_id, point_mode

if TYPE_CHECKING:
    from mobman._types import FloatArray
    from mobman.core.model import MobileManipulator
    from mobman.sim.results import SimulationResult

#: Log one control sample in this many (the backward-motion duration is resolved to 10 control periods).
LOG_EVERY = 10


def run_points(points: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """:func:`run_point` of each of ``points``, in order: one job of several points.

    A job of several points divides the executor's cost per job (a Dask scheduler's and client's few milliseconds) among
    them.
    """
    return [run_point(p) for p in points]


def run_point(point: Mapping[str, Any]) -> dict[str, Any]:
    """Simulate one sweep point and return its table row.

    A point whose ``mode`` is ``"full"`` is a whole-body run (:func:`run_full_point`, the columns of
    :data:`FULL_COLUMNS`). Any other point is a paper-mode run: ``point`` has the keys of
    :data:`PARAMETERS` and :data:`RUN_COLUMNS` (``index`` and ``point_id`` are copied into the row
    when present). The paper robot starts at rest at the
    origin heading +X, with the end effector at Pr = Pc + (x_r, y_r) (arm from two-link inverse
    kinematics, theta_2 < 0); the end effector then follows the line through Pr at
    ``path_angle_deg`` with ``speed_m_s``.

    The row has every column of :data:`COLUMNS`. A run that fails with a :class:`MobmanError`
    gives ``status="failed"``, the error's class and message, and ``failed_at_s`` (simulation
    time [s], when known); its metrics are ``None``. This function is pure (apart from the
    per-process cache of full-mode robots), picklable and top-level, so any process-based executor
    can run it.
    """
    if point_mode(point) == "full":
        return run_full_point(point)
    started = time.perf_counter()
    missing = [k for k in POINT_KEYS if k not in point]
    if missing:
        raise InputError(f"{NEEDS_KEYS}; it lacks {missing}")
    values = {k: float(point[k]) for k in POINT_KEYS}
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(values)
    row["index"] = int(point["index"]) if point.get("index") is not None else None
    row["point_id"] = point.get("point_id") or point_id(values)
    try:
        row.update(_simulate(values, row["point_id"]))
    except MobmanError as exc:
        row.update(failure_cells(exc))
    row["wall_time_s"] = time.perf_counter() - started
    return row


def _simulate(values: Mapping[str, float], name: str) -> dict[str, Any]:
    """Run the scenario of ``values`` and return the status and metric cells of its row.

    ``values`` are the point's parameters and run settings; ``name`` labels the run summary.
    """
    robot = paper_robot()
    arm = PlanarTwoLinkArm.from_robot(robot)
    pr, theta = _start(robot, arm, values)
    path = LinePath((float(pr[0]), float(pr[1])), math.radians(values["path_angle_deg"]), values["speed_m_s"])
    result = simulate_paper_mode(
        robot,
        path,
        pr,
        gains=Gains(values["kp"], values["kd"]),
        initial_coords=robot.neutral_coordinates(arm=theta),
        options=SimulationOptions(
            duration_s=values["duration_s"], control_rate_hz=values["control_rate_hz"], log_every=LOG_EVERY
        ),
    )
    return _metrics(result, name, values["settle_time_s"])


def _start(
    robot: MobileManipulator, arm: PlanarTwoLinkArm, values: Mapping[str, float]
) -> tuple[FloatArray, FloatArray]:
    """Pr in the world frame [m] and the arm joint angles [rad] that put the end effector there.

    The platform starts at the origin heading +X; the arm is on its elbow-down branch (theta_2 < 0).

    Raises:
        ReachError: Pr is out of the arm's reach.
    """
    pc = np.asarray(robot.platform_com_m, dtype=float)
    pr = pc + np.array([values["x_r"], values["y_r"]])
    theta = arm.inverse(pr - np.asarray(arm.base_m), -1.0)
    if theta is None:
        dist = float(np.linalg.norm(pr - np.asarray(arm.base_m)))
        what = f"the end effector's start at Pr = ({values['x_r']:g}, {values['y_r']:g}) m (Pc frame)"
        raise ReachError.out_of_reach(dist, arm.reach_m, 0.0, what=what)
    return pr, theta


def _metrics(result: SimulationResult, name: str, settle_time_s: float) -> dict[str, Any]:
    """The cells of an ``ok`` row: status and the summary numbers of :data:`METRIC_COLUMNS`."""
    summary = summarize(result, name=name, settle_time_s=settle_time_s)
    err = np.linalg.norm(result["y_des"] - result["y"], axis=1)
    return {
        "status": "ok",
        "error_type": "",
        "error": "",
        "final_error_m": summary.final_error_m,
        "rms_error_m": float(np.sqrt(np.mean(err**2))),
        "rms_error_after_settle_m": summary.rms_error_after_settle_m,
        "max_error_after_settle_m": summary.max_error_after_settle_m,
        "backward_motion_s": summary.backward_motion_s,
        "backward_motion_start_s": summary.backward_motion_start_s,
        "min_manipulability_ratio": summary.min_manipulability_ratio,
        "final_manipulability_ratio": summary.final_manipulability_ratio,
        "peak_torque_nm": summary.peak_torque_nm,
    }
