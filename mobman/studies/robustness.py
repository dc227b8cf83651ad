"""How the whole-body controller degrades under faults and model mismatch (:mod:`mobman.sim.faults`).

:func:`fault_study` runs the same coordinated motion nominally and under each
fault of :data:`FAULT_CASES`, and reports end-effector and Pr tracking errors
and the manipulability after the transient.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mobman.control.whole_body import Coordination
from mobman.core.model import FORCE_UNIT, TORQUE_UNIT
from mobman.sim.faults import Faults
from mobman.sim.metrics import format_value, manipulability_ratio, markdown_table, peak_efforts
from mobman.sim.simulation import SimulationOptions, completed_or_partial, simulate_full_mode
from mobman.studies.interaction import errors_after
from mobman.studies.scenarios import named_path, whole_body_setup

#: The faults studied, by name: 0.1 mm / 0.1 mrad and 1 mrad/s sensor noise, saturation at the URDF
#: effort limits, an unknown 5 kg payload at the end effector, the wheel radius 5 % off in the controller.
FAULT_CASES: dict[str, Faults] = {
    "nominal": Faults(),
    "sensor noise": Faults(coordinate_noise=1e-4, rate_noise=1e-3, seed=1),
    "torque saturation": Faults(torque_saturation=True),
    "5 kg payload": Faults(payload_kg=5.0),
    "wheel radius -5 %": Faults(wheel_radius_error=-0.05),
    "wheel radius +5 %": Faults(wheel_radius_error=0.05),
}


@dataclass(frozen=True)
class FaultRow:
    """Result of one fault case (errors after ``settle_s``; see :func:`mobman.studies.interaction.errors_after`).

    Attributes:
        case, description: the fault's name and what it does.
        ee_rms_m, ee_max_m: end-effector RMS and largest error after ``settle_s`` [m].
        pr_rms_m: RMS distance of Pr from the end effector's (x, y) after ``settle_s`` [m].
        min_manipulability_ratio: lowest w / w_max after ``settle_s`` [1].
        peak_torque_nm: largest |tau| of the revolute and continuous joints over the run [N m].
        peak_force_n: largest |tau| of the prismatic joints (TIAGo's torso lift) [N]; None without one.
        failed_at_s: when the run stopped early, else None [s].
    """

    case: str
    description: str
    ee_rms_m: float
    ee_max_m: float
    pr_rms_m: float
    min_manipulability_ratio: float
    peak_torque_nm: float
    peak_force_n: float | None
    failed_at_s: float | None

    def as_dict(self) -> dict[str, Any]:
        """The row's fields by name, as a dict (units as the attributes)."""
        return asdict(self)


def fault_study(
    robot_name: str = "paper",
    path_name: str = "circle",
    *,
    cases: dict[str, Faults] | None = None,
    duration_s: float = 10.0,
    settle_s: float = 2.0,
    control_rate_hz: float = 1000.0,
    coordination: Coordination = "seed",
) -> list[FaultRow]:
    """Run ``cases`` (default :data:`FAULT_CASES`) on one robot and path; one row per case.

    The default coordination is the seed's, whose wheels carry the end effector and reach their
    effort limits (the saturation case then saturates); ``"arm_leads"`` is that of full-mode runs.
    """
    setup = whole_body_setup(robot_name)
    units = setup.robot.actuated_units()
    has_force = FORCE_UNIT in units
    rows = []
    for name, faults in (cases or FAULT_CASES).items():
        path = named_path(path_name, setup.start_point())
        opts = SimulationOptions(duration_s=duration_s, control_rate_hz=control_rate_hz, log_every=10)
        res, failed = completed_or_partial(
            functools.partial(
                simulate_full_mode,
                setup.robot,
                path,
                setup.preferred.reference_point_m,
                preferred_arm_q=setup.preferred.arm_q,
                faults=faults,
                coordination=coordination,
                options=opts,
            )
        )
        if res is None or len(res) == 0:
            rows.append(FaultRow(name, faults.describe(), *(np.nan,) * 5, np.nan if has_force else None, failed))
            continue
        ee_rms, ee_max, pr_rms = errors_after(res, settle_s)
        late = res.t >= settle_s
        w = manipulability_ratio(res)[late]
        peaks = peak_efforts(res["tau"], units)
        rows.append(
            FaultRow(
                name,
                faults.describe(),
                ee_rms,
                ee_max,
                pr_rms,
                float(w.min()) if w.size else np.nan,
                float(peaks[TORQUE_UNIT] or 0.0),
                peaks[FORCE_UNIT],
                failed,
            )
        )
    return rows


def fault_table(rows: list[FaultRow], settle_s: float = 2.0) -> str:
    """A Markdown table of the rows, with the peak effort as a torque [N m] and, if needed, as a force [N].

    The torque covers revolute and continuous joints; the force column is there for a robot with a prismatic joint.
    """
    force = any(r.peak_force_n is not None for r in rows)
    header = ["case", f"EE RMS after {settle_s:g} s [m]", "EE max [m]", "Pr RMS [m]", "min w / w_max"]
    header += [f"peak torque [{TORQUE_UNIT}]"] + ([f"peak force [{FORCE_UNIT}]"] if force else []) + ["outcome"]
    lines = []
    f = format_value
    for r in rows:
        numbers = (r.ee_rms_m, r.ee_max_m, r.pr_rms_m, r.min_manipulability_ratio, r.peak_torque_nm)
        cells = [r.case, *(f(x) for x in numbers)]
        if force:
            cells.append(f(np.nan if r.peak_force_n is None else r.peak_force_n))
        cells.append("completed" if r.failed_at_s is None else f"lost at t = {r.failed_at_s:.3f} s")
        lines.append(cells)
    return markdown_table(header, lines)
