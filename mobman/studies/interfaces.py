"""The torque interface against the velocity interface, both under TIAGo's own limits, scenario by scenario.

TIAGo on MuJoCo's plant, its URDF limits and its base controller's profile
(:func:`mobman.description.base_profile.tiago_base_profile`) in both interfaces:

* ``torque``: the limited whole-body law at 1 kHz (the QP with the profile's twist rows);
* ``velocity``: the limited velocity law at the command rate and with the delay of a real command path
  (:data:`COMMAND_PERIOD` control periods between commands, :data:`DELAY_PERIODS` periods of delay), through an
  emulation of the base controller, on drives that know the arm's inertia (the model-based servo);
* ``velocity, drives``: the same on drives like a real robot's (TIAGo's drive profile,
  :func:`mobman.description.drive_profile.tiago_drive_profile`: armature, friction, one PI per joint), with the
  platform's pose from wheel odometry corrected by localization fixes (:data:`FIXES`).

Each row says how well the path was followed (the true end effector's RMS error after :data:`SETTLE_S`) and how
close the robot came to its limits: the largest joint rate and effort over their URDF limits, P0's speed range
against the profile's [min_velocity, max_velocity], its largest acceleration against max_acceleration, and how many
commands the emulated base controller changed (velocity interface), and in how many samples after
:data:`SETTLE_S` the limits held the end effector short of its command (:func:`mobman.sim.metrics.path_shortfall`:
where that share is large, the path is not feasible under the limits).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mobman.description.base_profile import tiago_base_profile
from mobman.description.drive_profile import tiago_drive_profile
from mobman.description.limits import urdf_limits
from mobman.errors import InputError
from mobman.sim.actuation import ActuationOptions
from mobman.sim.metrics import format_value, markdown_table, path_shortfall
from mobman.sim.results import SimulationResult
from mobman.sim.runner import completed_or_partial
from mobman.sim.sensing import SensingOptions
from mobman.sim.simulation import simulate
from mobman.studies.scenarios import named_spec

#: The scenarios: (path, speed [m/s]).
SCENARIOS: dict[str, tuple[str, float]] = {
    "circle, 0.3 m/s": ("circle", 0.3),
    "online, 0.5 m/s": ("online", 0.5),
    "figure-eight, 1 m/s": ("figure8", 1.0),
    "wiggle, 0.3 m/s": ("wiggle", 0.3),
}
INTERFACES: tuple[str, ...] = ("torque", "velocity", "velocity, drives")
#: The localization of ``velocity, drives``: fixes at 10 Hz with 2 mm and 2 mrad of noise over wheel odometry.
FIXES = SensingOptions(odometry=True, localization_rate_hz=10.0, localization_noise_m=0.002,
                       localization_noise_rad=0.002)  # fmt: skip
#: The velocity law's command period [control periods]: 100 Hz over the 1 kHz drives.
COMMAND_PERIOD = 10
#: The velocity interface's command path delay [control periods]: 20 ms at 1 kHz.
DELAY_PERIODS = 20
#: The transient left out of the error column [s].
SETTLE_S = 2.0


@dataclass(frozen=True)
class InterfaceRow:
    """One run (lengths [m], speeds [m/s], accelerations [m/s^2], ratios [1])."""

    scenario: str
    interface: str
    ee_rms_m: float
    rate_ratio: float
    effort_ratio: float
    v_min_m_s: float
    v_max_m_s: float
    acceleration_max_m_s2: float
    limiter_changes: int | None
    completed: bool
    shortfall_share: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """The row's fields by name, as a dict (units as the attributes)."""
        return asdict(self)


def run_interface(
    scenario: str,
    interface: str,
    *,
    duration_s: float = 8.0,
    plant: str = "mujoco",
    delay_periods: int = DELAY_PERIODS,
    sensing: SensingOptions | None = None,
) -> SimulationResult:
    """One scenario of :data:`SCENARIOS` through one of :data:`INTERFACES` (module docstring).

    ``delay_periods`` (velocity interfaces): the command path's delay [control periods]; ``sensing``: replaces the
    interface's (``velocity, drives``: :data:`FIXES`).
    """
    if scenario not in SCENARIOS or interface not in INTERFACES:
        raise InputError(f"choose a scenario of {tuple(SCENARIOS)} and an interface of {INTERFACES}")
    path, speed = SCENARIOS[scenario]
    profile = tiago_base_profile()
    if interface == "torque":
        actuation = ActuationOptions(base_profile=profile)
    else:
        drives = tiago_drive_profile() if interface == "velocity, drives" else None
        actuation = ActuationOptions(mode="velocity", base_profile=profile, command_period=COMMAND_PERIOD,
                                     delay_periods=delay_periods, drives=drives)  # fmt: skip
        if sensing is None:
            sensing = FIXES if drives is not None else None
    spec = named_spec("tiago", path, duration_s=duration_s, speed_m_s=speed, limits="urdf", plant=plant,  # type: ignore[arg-type]
                      actuation=actuation, sensing=sensing)  # fmt: skip
    return simulate(spec)


def interface_row(scenario: str, interface: str, result: SimulationResult) -> InterfaceRow:
    """The row of one run (module docstring)."""
    assert result.robot is not None  # a simulated run carries its robot
    effort, rate = urdf_limits(result.robot).joints.arrays()[:2]
    late = result.t >= SETTLE_S
    ee = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)
    v = result["v_p0"]
    acceleration = np.abs(np.diff(v) / np.diff(result.t)) if len(v) > 1 else np.zeros(1)
    limited = result.log.get("base_limited")
    shortfall = path_shortfall(result, SETTLE_S)
    return InterfaceRow(
        scenario=scenario,
        interface=interface,
        ee_rms_m=float(np.sqrt(np.mean(ee[late] ** 2))) if late.any() else float("nan"),
        rate_ratio=float(np.max(np.abs(result["nu"]) / rate)),
        effort_ratio=float(np.max(np.abs(result["tau"]) / effort)),
        v_min_m_s=float(v.min()),
        v_max_m_s=float(v.max()),
        acceleration_max_m_s2=float(acceleration.max()),
        limiter_changes=None if limited is None else int(limited.sum()),
        completed=result.completed,
        shortfall_share=0.0 if shortfall is None else shortfall.share,
    )


def interface_study(
    scenarios: Sequence[str] | None = None, *, duration_s: float = 8.0, progress: bool = False
) -> list[InterfaceRow]:
    """Every scenario (default: all of :data:`SCENARIOS`) through both interfaces, in order.

    A run that fails gives the row of its partial log.
    """
    scenarios = tuple(SCENARIOS) if scenarios is None else tuple(scenarios)
    unknown = [s for s in scenarios if s not in SCENARIOS]
    if unknown:
        raise InputError(f"unknown scenario {unknown}; choose from {tuple(SCENARIOS)}")
    rows = []
    for scenario in scenarios:
        for interface in INTERFACES:
            if progress:
                print(f"{scenario}: {interface} interface", flush=True)
            result, _ = completed_or_partial(
                functools.partial(run_interface, scenario, interface, duration_s=duration_s)
            )
            if result is not None:
                rows.append(interface_row(scenario, interface, result))
    return rows


def interface_table(rows: Sequence[InterfaceRow]) -> str:
    """A Markdown table of the rows, with TIAGo's limits in the header."""
    profile = tiago_base_profile().linear
    v_lo, v_hi = profile.velocity_bounds()
    header = ("scenario", "interface", "EE RMS after 2 s [mm]", "max rate / limit", "max effort / limit",
              f"P0 speed [m/s] (profile {v_lo:g} to {v_hi:g})",
              f"max P0 acceleration [m/s^2] (profile {profile.max_acceleration:g})",
              "base controller's changes", "EE short of its command after 2 s [% of samples]")  # fmt: skip
    lines = [
        [
            r.scenario,
            r.interface + ("" if r.completed else " (stopped)"),
            format_value(1e3 * r.ee_rms_m),
            f"{r.rate_ratio:.3f}",
            f"{r.effort_ratio:.3f}",
            f"{r.v_min_m_s:.3f} to {r.v_max_m_s:.3f}",
            f"{r.acceleration_max_m_s2:.3f}",
            "-" if r.limiter_changes is None else str(r.limiter_changes),
            f"{100 * r.shortfall_share:.1f}",
        ]  # fmt: skip
        for r in rows
    ]
    return markdown_table(header, lines)


#: The delays of the latency study [ms]: a real command path's (ROS 2, the controller manager, the drives).
DELAYS_MS: tuple[int, ...] = (0, 10, 20, 30)
#: The scenarios of the latency study.
LATENCY_SCENARIOS: tuple[str, ...] = ("circle, 0.3 m/s", "online, 0.5 m/s", "figure-eight, 1 m/s")


@dataclass(frozen=True)
class LatencyRow:
    """One scenario through the velocity interface on TIAGo's drives at every delay of :data:`DELAYS_MS`.

    Attributes:
        scenario: the scenario's name.
        ee_rms_m: the true end effector's RMS error after :data:`SETTLE_S`, per delay [m].
        rate_ratio: the largest true joint rate over its URDF limit, per delay [1].
        limiter_changes: the commands the emulated base controller changed, per delay.
        completed: whether every run finished.
    """

    scenario: str
    ee_rms_m: tuple[float, ...]
    rate_ratio: tuple[float, ...]
    limiter_changes: tuple[int, ...]
    completed: bool

    def as_dict(self) -> dict[str, Any]:
        """The row's fields by name, as a dict (units as the attributes)."""
        return asdict(self)


def latency_study(
    scenarios: Sequence[str] = LATENCY_SCENARIOS, *, duration_s: float = 8.0, progress: bool = False
) -> list[LatencyRow]:
    """TIAGo on MuJoCo through ``velocity, drives`` with exact sensing, 100 Hz, at every delay of :data:`DELAYS_MS`.

    The sensing is exact so that the delay's effect is not mixed with the localization's.
    """
    unknown = [s for s in scenarios if s not in SCENARIOS]
    if unknown:
        raise InputError(f"unknown scenario {unknown}; choose from {tuple(SCENARIOS)}")
    rows = []
    for scenario in scenarios:
        runs = []
        for delay_ms in DELAYS_MS:
            if progress:
                print(f"{scenario}: {delay_ms} ms", flush=True)
            run = functools.partial(run_interface, scenario, "velocity, drives", duration_s=duration_s,
                                    delay_periods=delay_ms, sensing=SensingOptions())  # fmt: skip
            result, _ = completed_or_partial(run)  # 1 kHz: a period is 1 ms
            if result is not None:
                runs.append(interface_row(scenario, "velocity, drives", result))
        rows.append(LatencyRow(
            scenario, tuple(r.ee_rms_m for r in runs), tuple(r.rate_ratio for r in runs),
            tuple(r.limiter_changes or 0 for r in runs), len(runs) == len(DELAYS_MS) and all(r.completed for r in runs),
        ))  # fmt: skip
    return rows


def latency_table(rows: Sequence[LatencyRow]) -> str:
    """A Markdown table: per scenario and delay the end effector's RMS error, and its ratio to no delay."""
    header = ["scenario", *(f"{d} ms: EE RMS [mm] (x no delay)" for d in DELAYS_MS), "max rate / limit",
              "base controller's changes"]  # fmt: skip
    lines = []
    for r in rows:
        base = r.ee_rms_m[0] if r.ee_rms_m else float("nan")
        cells = [f"{format_value(1e3 * e)} ({e / base:.2f})" for e in r.ee_rms_m]
        lines.append([r.scenario + ("" if r.completed else " (stopped)"), *cells,
                      f"{max(r.rate_ratio, default=float('nan')):.3f}", str(sum(r.limiter_changes))])  # fmt: skip
    return markdown_table(header, lines)
