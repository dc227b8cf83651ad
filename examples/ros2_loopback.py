"""TIAGo through ROS 2 topics on loopback against the same run in one process.

For each case the simulated TIAGo (``mobman ros2 sim``: MuJoCo, TIAGo's drives and base controller, 1 kHz physics,
states every 10 ms) and mobman's controller (``mobman ros2 control``: the velocity law at 100 Hz) run as two
processes that meet only on DDS topics; the simulated robot scores the true end effector against each target the
controller published (matched by stamp) and times each base command from its stamp to its arrival. Then the same
run is made in one process (the same law, drives and base controller, without the topics). Prints one line per
case: the two true RMS errors after 2 s, their ratio, the command latency's p50 / p99 / max, the commands and the
periods the simulation finished late.

    python examples/ros2_loopback.py [--duration 15]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

from mobman.sim.simulation import simulate
from mobman.studies.ros2 import tiago_velocity_spec

CASES = (("circle", 0.3), ("online", 0.5))


def through_topics(path: str, speed: float, duration: float, folder: Path, domain: int) -> dict:
    """The simulated robot's report of a controller run through the topics."""
    node = [sys.executable, "-m", "mobman.cli", "ros2"]
    common = ["--domain", str(domain)]
    sim = subprocess.Popen([*node, "sim", "--duration", str(duration + 8), "--out", str(folder), *common],
                           stdout=subprocess.DEVNULL)  # fmt: skip
    try:
        subprocess.run([*node, "control", "--path", path, "--speed", str(speed), "--duration", str(duration),
                        *common], check=True, stdout=subprocess.DEVNULL)  # fmt: skip
        sim.wait(timeout=60)
    finally:
        sim.kill()
    return json.loads((folder / "ros2_sim.json").read_text())


def in_one_process(path: str, speed: float, duration: float) -> float:
    """The true end effector's RMS error after 2 s of the same run in one process, at the law's 10 ms samples."""
    result = simulate(tiago_velocity_spec(path, speed_m_s=speed, duration_s=duration, command_period=10))
    at = result["t"][::10] >= 2.0
    error = np.linalg.norm(result["ee"][::10] - result["ee_des"][::10], axis=1)[at]
    return float(np.sqrt(np.mean(error**2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=15.0, help="the controller's run [s]")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print("path    speed [m/s]  one process [mm]  topics [mm]  ratio  latency p50/p99/max [us]  commands  late")
    for i, (path, speed) in enumerate(CASES):
        with tempfile.TemporaryDirectory() as folder:
            report = through_topics(path, speed, args.duration, Path(folder), 150 + (os.getpid() + i) % 80)
        reference = in_one_process(path, speed, args.duration)
        p50, p99, worst = report["latency_us"]
        print(f"{path:7s} {speed:11.1f}  {1e3 * reference:16.4f}  {1e3 * report['ee_rms_m']:11.4f}  "
              f"{report['ee_rms_m'] / reference:5.2f}  {p50:8.0f} / {p99:5.0f} / {worst:5.0f}  "
              f"{report['commands']:8d}  {report['overruns']:4d}  (slowest at t = {report['slowest_at_s']:.2f} s)")


if __name__ == "__main__":
    main()
