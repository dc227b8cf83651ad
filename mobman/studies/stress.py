"""Stress scenarios where the robot's limits bind: three laws on the same runs.

Each scenario (a path and a speed) runs with each coordination of
:mod:`mobman.control.whole_body` (``seed``: Pr moves with the end effector, the whole-body law
mobman had before limits; ``arm_leads``: the arm tracks the path and Pr follows) and three ways of
meeting the robot of its URDF:

* ``no limits``: the law on a plant without limits;
* ``clipped``: the same law on a plant whose actuators saturate at the URDF efforts;
* ``limited``: the limited law (:class:`mobman.control.constrained.LimitedWholeBodyController`) on
  that plant: efforts, rates, positions within the URDF's limits.

Every run is judged against the URDF limits from its log (:func:`mobman.sim.metrics.check_limits`),
with the end-effector and Pr errors after the transient, the arm's joint excursion and the lowest
manipulability.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mobman._types import FloatArray
from mobman.core.model import FORCE_UNIT
from mobman.description.limits import urdf_limits
from mobman.errors import InputError
from mobman.sim.metrics import check_limits, format_value, manipulability_ratio, markdown_table
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import completed_or_partial
from mobman.studies.interaction import errors_after
from mobman.studies.scenarios import run_named

#: (name, path, speed [m/s]) of the stress scenarios.
SCENARIOS: tuple[tuple[str, str, float], ...] = (
    ("circle at 0.3 m/s", "circle", 0.3),
    ("figure-eight at 1 m/s", "figure8", 1.0),
    ("online path with a 1 Hz, 0.1 m wiggle", "wiggle", 0.3),
    ("0.2 m step of the target", "step", 0.3),
)
#: The laws compared, in the table's order, with their run_named arguments.
LAWS: dict[str, dict[str, Any]] = {
    f"{coordination}, {label}": {"coordination": coordination, **kwargs}
    for coordination in ("seed", "arm_leads")
    for label, kwargs in (
        ("no limits", {}),
        ("clipped", {"limits": "urdf", "limit_handling": "clip"}),
        ("limited", {"limits": "urdf", "limit_handling": "qp"}),
    )
}
#: The transient left out of the error columns [s].
SETTLE_S = 2.0


@dataclass(frozen=True)
class StressRow:
    """One law on one scenario.

    Attributes:
        scenario, law: what ran.
        violations: logged samples beyond a URDF limit (torque, rate or position; 1e-6 relative).
        worst_torque_ratio, worst_rate_ratio: largest |tau| / effort and |nu| / velocity limit [1].
        worst_position_excess: largest excursion beyond a position limit as a share of the range (negative:
            the closest approach, inside) [1].
        ee_rms_m, ee_max_m, pr_rms_m: end-effector RMS and largest error, Pr's RMS distance from the end
            effector's (x, y), after :data:`SETTLE_S` [m].
        arm_excursion_rad: largest change of a revolute arm joint from its start [rad].
        prismatic_excursion_m: largest change of a prismatic arm joint (TIAGo's torso lift) from its start [m];
            None for a robot without one.
        min_manipulability: lowest w over its preferred value [1].
        limited_share: share of the samples where the limited law's QP chose the input [1] (None for
            the other laws).
        failed_at_s: when the run stopped early, else None [s].
    """

    scenario: str
    law: str
    violations: int
    worst_torque_ratio: float
    worst_rate_ratio: float
    worst_position_excess: float
    ee_rms_m: float
    ee_max_m: float
    pr_rms_m: float
    arm_excursion_rad: float
    prismatic_excursion_m: float | None
    min_manipulability: float
    limited_share: float | None
    failed_at_s: float | None

    def as_dict(self) -> dict[str, Any]:
        """The row's fields by name, as a dict (units as the attributes)."""
        return asdict(self)

    @property
    def outcome(self) -> str:
        """How the run ended, in words: lost (and when [s]), within limits, or limits broken."""
        if self.failed_at_s is not None:
            return f"lost at {self.failed_at_s:.2f} s"
        return "within limits" if self.violations == 0 else "limits broken"


def arm_excursions(arm_q: FloatArray, units: Sequence[str]) -> tuple[float, float | None]:
    """The largest change from its start of a revolute arm joint [rad] and of a prismatic one [m].

    The prismatic one is None without one; the values are NaN for an empty log. They come from the logged
    ``arm_q`` (N, n_arm) and the arm joints' effort units ("N" marks a prismatic joint;
    :meth:`mobman.core.model.MobileManipulator.actuated_units`).
    """
    prismatic = np.array([u == FORCE_UNIT for u in units], dtype=bool)
    if arm_q.ndim != 2 or arm_q.shape[1] != prismatic.size:
        raise InputError(f"arm_q of shape {arm_q.shape} does not match {prismatic.size} arm joints")
    moved = np.abs(arm_q - arm_q[0]).max(axis=0) if len(arm_q) else np.full(prismatic.size, np.nan)
    revolute = float(moved[~prismatic].max(initial=0.0))
    return revolute, (float(moved[prismatic].max()) if prismatic.any() else None)


def stress_row(scenario: str, law: str, result: SimulationResult, failed_at_s: float | None) -> StressRow:
    """The row of one run (``result``: the log, up to the failure if the run was lost)."""
    if result.robot is None:
        raise InputError("a stress row needs the run's robot (a result loaded from disk has none)")
    check = check_limits(result, urdf_limits(result.robot))
    ee_rms, ee_max, pr_rms = errors_after(result, SETTLE_S)
    revolute, prismatic = arm_excursions(result["arm_q"], result.robot.actuated_units()[2:])
    limited = result.log.get("limited")
    return StressRow(
        scenario=scenario,
        law=law,
        violations=check.total,
        worst_torque_ratio=check.worst_torque_ratio,
        worst_rate_ratio=check.worst_rate_ratio,
        worst_position_excess=check.worst_position_excess,
        ee_rms_m=ee_rms,
        ee_max_m=ee_max,
        pr_rms_m=pr_rms,
        arm_excursion_rad=revolute,
        prismatic_excursion_m=prismatic,
        min_manipulability=float(manipulability_ratio(result).min()),
        limited_share=None if limited is None else float(limited.mean()),
        failed_at_s=failed_at_s,
    )


def stress_study(
    robot_name: str = "tiago",
    *,
    duration_s: float = 10.0,
    control_rate_hz: float = 1000.0,
    scenarios: Sequence[tuple[str, str, float]] = SCENARIOS,
    laws: Sequence[str] | None = None,
) -> tuple[list[StressRow], dict[tuple[str, str], SimulationResult]]:
    """The laws of :data:`LAWS` on every scenario; the rows and the runs (keyed by (scenario, law)).

    ``laws`` picks some of its keys (default all).
    """
    unknown = sorted(set(laws or ()) - set(LAWS))
    if unknown:
        raise InputError(f"unknown law(s) {unknown}; choose from {list(LAWS)}")
    rows, runs = [], {}
    for scenario, path, speed in scenarios:
        for law in laws or LAWS:
            kwargs = LAWS[law]
            run = functools.partial(
                run_named,
                robot_name,
                path,
                "full",
                duration_s=duration_s,
                control_rate_hz=control_rate_hz,
                speed_m_s=speed,
                **kwargs,
            )
            result, failed = completed_or_partial(run)
            if result is None:  # lost before the first sample: nothing to judge
                continue
            rows.append(stress_row(scenario, law, result, failed))
            runs[(scenario, law)] = result
    return rows, runs


def stress_table(rows: Sequence[StressRow]) -> str:
    """One Markdown table per scenario.

    The excursion of prismatic arm joints [m] has its own column when a row has one.
    """
    prismatic = any(r.prismatic_excursion_m is not None for r in rows)
    header = ["law", "violations", "worst effort / limit", "worst rate / limit", f"EE RMS after {SETTLE_S:g} s [mm]"]
    header += ["EE max [mm]", "Pr RMS [mm]", "revolute excursion [rad]"]
    header += ["prismatic excursion [m]"] * prismatic + ["min w / w_pref", "outcome"]
    f = format_value
    out: list[str] = []
    for scenario in dict.fromkeys(r.scenario for r in rows):
        lines = []
        for r in (r for r in rows if r.scenario == scenario):
            share = "" if r.limited_share is None else f" (QP in {100 * r.limited_share:.1f} % of samples)"
            cells = [f"{r.law}{share}", str(r.violations), f"{r.worst_torque_ratio:.2f}", f"{r.worst_rate_ratio:.2f}"]
            cells += [f(1e3 * r.ee_rms_m), f(1e3 * r.ee_max_m), f(1e3 * r.pr_rms_m), f"{r.arm_excursion_rad:.3f}"]
            if prismatic:
                cells.append("n/a" if r.prismatic_excursion_m is None else f"{r.prismatic_excursion_m:.3f}")
            cells += [f"{r.min_manipulability:.3f}", r.outcome]
            lines.append(cells)
        out += [f"**{scenario}**", "", markdown_table(header, lines), ""]
    return "\n".join(out)
