"""The controllers' closed loop on each plant: TIAGo on the circle at 1 kHz, mobman's exact plant against
the MuJoCo plant (``mobman.sim.mujoco``), through torques and through the velocity interface.

Each scenario is built once (``mobman.studies.scenarios.build_named``), run once untimed (warm-up), then
timed over ``duration_s`` of simulated time; the set-up (model, MJCF, kernels) is timed apart. The last scenario is
TIAGo as it is really commanded: its drives (``mobman.description.drive_profile.tiago_drive_profile``) and base
profile on MuJoCo, the law at 100 Hz with 20 ms on the command path, the log at 100 Hz (every 10th period).
"""

from __future__ import annotations

import importlib.util
import time
from typing import Any

from mobman.description.base_profile import tiago_base_profile
from mobman.description.drive_profile import tiago_drive_profile
from mobman.sim.actuation import ActuationOptions
from mobman.sim.sensing import SensingOptions
from mobman.studies.scenarios import build_named

#: name -> (plant, actuation, odometry, TIAGo's drives at 100 Hz)
SCENARIOS: dict[str, tuple[str, str, bool, bool]] = {
    "exact_torque": ("exact", "torque", False, False),
    "exact_velocity": ("exact", "velocity", False, False),
    "mujoco_torque": ("mujoco", "torque", False, False),
    "mujoco_velocity": ("mujoco", "velocity", False, False),
    "mujoco_velocity_odometry": ("mujoco", "velocity", True, False),
    "mujoco_velocity_drives": ("mujoco", "velocity", False, True),
}


def _closed_loop(plant: str, actuation: str, odometry: bool, drives: bool, duration_s: float) -> dict[str, Any]:
    options = ActuationOptions(mode=actuation)  # type: ignore[arg-type]
    if drives:
        options = ActuationOptions(mode="velocity", drives=tiago_drive_profile(), base_profile=tiago_base_profile(),
                                   command_period=10, delay_periods=20)  # fmt: skip
    started = time.perf_counter()
    sim = build_named(
        "tiago",
        "circle",
        "full",
        duration_s=duration_s,
        speed_m_s=0.3,
        plant=plant,  # type: ignore[arg-type]
        actuation=options,
        sensing=SensingOptions(odometry=odometry),
        log_every=10 if drives else 1,
    )
    build_s = time.perf_counter() - started
    sim.run()  # warm-up
    started = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - started
    return {
        "plant_backend": sim.plant.backend,
        "law_backend": sim.info.backends.law,
        "build_s": build_s,
        "wall_s_per_sim_s": wall / duration_s,
        "real_time_factor": duration_s / wall,
    }


def plants_section(duration_s: float) -> dict[str, Any]:
    """Every scenario of :data:`SCENARIOS`; the MuJoCo ones are skipped, with the reason, without mujoco."""
    report: dict[str, Any] = {"duration_s": duration_s, "robot": "tiago", "path": "circle at 0.3 m/s"}
    have_mujoco = importlib.util.find_spec("mujoco") is not None
    for name, (plant, actuation, odometry, drives) in SCENARIOS.items():
        if plant == "mujoco" and not have_mujoco:
            report[name] = {"skipped": "mujoco is not installed (pip install 'mobman[mujoco]')"}
            continue
        report[name] = _closed_loop(plant, actuation, odometry, drives, duration_s)
    return report


def format_plants(report: dict[str, Any]) -> list[str]:
    """The section's lines of the printed report."""
    lines = [f"closed loop on each plant: TIAGo, {report['path']}, 1 kHz, {report['duration_s']:g} simulated s"]
    lines.append(f"  {'scenario':<26} {'plant':>7} {'law':>7} {'x real time':>12} {'set-up [s]':>11}")
    for name in SCENARIOS:
        r = report[name]
        if "skipped" in r:
            lines.append(f"  {name:<26} skipped: {r['skipped']}")
            continue
        lines.append(
            f"  {name:<26} {r['plant_backend']:>7} {r['law_backend']:>7} {r['real_time_factor']:>12.1f} "
            f"{r['build_s']:>11.2f}"
        )
    return lines
