"""Regenerate docs/results.md from fresh runs of the mobman commands it quotes.

    python tools/results.py                      # run every section's command, then write the page
    python tools/results.py --only stress avoidance --jobs 2   # rerun some sections, two commands at a time
    python tools/results.py --render             # no runs: write the page from the stored outputs
    python tools/results.py --check              # no runs: exit 1 unless the page is the stored outputs' rendering

Each section of the page is one command (:data:`SECTIONS`). The command runs from the repository root
(``python -m mobman.cli ...``, this checkout's mobman) into a fresh temporary directory; what it prints on
standard output, after :func:`normalize`, is stored in ``docs/outputs/<key>.txt``, and the page is rendered
from those files and the sections' text here alone (:func:`render`), so a hand edit of the page shows as a
difference. Nothing random is left in the commands: they are seeded, and the same checkout on the same
machine prints the same output.

:func:`normalize` is the one place where an output loses what belongs to the machine or the moment: the
temporary directory becomes the ``results/<key>`` shown in the command, and wall times, run rates, the
backend line and timing columns are taken out (:data:`MACHINE_DEPENDENT`, :data:`TIMING_COLUMNS`).
``tests/test_results.py`` reruns the cheap sections (:attr:`Section.ci`) and compares them with the page.

There are 26 commands. The 22 before the planner's two took about 4.3 min of CPU: ``time python tools/results.py
--jobs 2`` read 2 min 10 s wall (4 min 17 s user and system) on a 2-core machine with the compiled kernels built.
The obstacle sections since run the planner too: the nine of them (``--only avoidance avoidance_gate ...
detour_velocity_gate --jobs 1``) took 7 min 13 s; one at a time, as the planner's late plans depend on the load.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import difflib
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "results.md"
OUTPUTS = ROOT / "docs" / "outputs"

#: (pattern, replacement, why) applied to every output line by line (re.MULTILINE), in this order.
MACHINE_DEPENDENT: tuple[tuple[str, str, str], ...] = (
    (r"^done in [0-9.]+ s; ", "done; ", "mobman reproduce: its wall time"),
    (r"^(\d+ runs) in [0-9.]+ s: [0-9.]+ runs/s$", r"\1", "mobman sweep: its wall time and run rate"),
    (r"^  backend: .*\n", "", "mobman run: compiled kernels or Python, whichever this machine has built"),
    (r"solve median [0-9.]+ ms, p99 [0-9.]+ ms, ", "", "mobman run --planner: the plans' wall times"),
)
#: Columns of a Markdown table that hold wall times, removed from every table of an output.
TIMING_COLUMNS: tuple[str, ...] = ("law median [us]", "solve median [ms]", "solve p99 [ms]", "x real time")


@dataclass(frozen=True)
class Section:
    """One command of the page and what is said about its output.

    Attributes:
        key: the stored output's name, ``docs/outputs/<key>.txt``, and the command's ``results/<key>``.
        title: the section's heading.
        args: the command's words after ``mobman``; ``{out}`` is its output directory.
        intro: Markdown before the output: what the command runs.
        notes: Markdown after the output: what the numbers say.
        keep: None: the output's Markdown tables (with their bold captions) are shown as they are;
            a regular expression: the output lines it matches (re.match) are shown as a code block.
        ci: rerun by ``tests/test_results.py``.
    """

    key: str
    title: str
    args: tuple[str, ...]
    intro: str
    notes: str = ""
    keep: str | None = None
    ci: bool = False

    @property
    def shown_out(self) -> str:
        return f"results/{self.key}"

    def command(self) -> str:
        """The command as a user types it from the repository root."""
        return shlex.join(["mobman", *(a.replace("{out}", self.shown_out) for a in self.args)])


RUN_LINES = r"(end effector RMS|as the robot estimates|wheel slip|URDF limits|clearance:)"
#: The lines of a run through obstacles, with or without the planner: errors, limits, clearances, base, verdict, plans.
PLANNER_LINES = r"(end effector RMS|URDF limits|clearance:|base controller|verdict|planner:)"
#: The lines of a run with the hand's orientation: the errors, the limits and the verdict (with the hand's worst angle).
ORIENTATION_LINES = r"(end effector RMS|as the robot estimates|wheel slip|URDF limits|base controller|verdict)"

SECTIONS: tuple[Section, ...] = (
    Section(
        key="reproduce",
        title="The seed's two cases",
        args=("reproduce", "--out", "{out}", "--no-html"),
        intro="""\
Case i (the end effector along +Y, perpendicular to the platform's initial heading) and case ii (at
-45 deg), 0.5 m/s, Kp = Kd = 4, control at 1 kHz for 10 s, on the paper robot in paper mode
([model.md](model.md#the-papers-two-cases-the-default-scenario)). The command writes per case
`case_*.npz` and `case_*.json` (the log and its metadata), the seed's Figs. 3-8 as PNG and
`summary.json`; without `--no-html` also `case_*.html`, the MeshCat animations, and the same lines.""",
        notes="""\
As the seed reports: Pr converges onto the end effector's path; in case i P0 moves backward for about a
second at the start (nobody planned it, the control law does it), in case ii it never does; the
manipulability dips during the early manoeuvre and recovers. The Pr error follows the linear error
dynamics e'' + 4 e' + 4 e = 0: with e(0) = 0 and e'(0) = 0.5 m/s, e(5 s) = 0.5 * 5 * exp(-10) = 1.13e-4 m,
which is what the runs show.

![Pr paths](figures/fig3_reference_point_paths.png)
![P0 velocity](figures/fig4_p0_velocity.png)""",
        keep=r"  case_",
        ci=True,
    ),
    Section(
        key="run_paper_circle",
        title="Whole-body runs on the circle: the paper robot",
        args=("run", "--robot", "paper", "--path", "circle", "--out", "{out}", "--no-html", "--quiet"),
        intro="""\
Full mode (one coupled model of platform and arm, one controller for both) with the default `arm_leads`
coordination ([control.md](control.md)), on the circle of radius 1 m at 0.3 m/s, 10 s at 1 kHz. The
command also writes the log, two figures and (without `--no-html`) the HTML animation.""",
        keep=RUN_LINES,
        ci=True,
    ),
    Section(
        key="run_tiago_circle",
        title="Whole-body runs on the circle: TIAGo",
        args=("run", "--robot", "tiago", "--path", "circle", "--out", "{out}", "--no-html", "--quiet"),
        intro="TIAGo's torso lift and 7-DoF arm on its differential-drive base, the same path and law.",
        notes="""\
A TIAGo posture held 5 % inside its joint limits is not the unconstrained maximum of the manipulability, so
the arm can pass through postures of slightly higher w than the preferred one's.""",
        keep=RUN_LINES,
        ci=True,
    ),
    Section(
        key="run_panda_circle",
        title="Whole-body runs on the circle: a Panda on the paper platform",
        args=("run", "--robot", "panda-on-platform", "--path", "circle", "--out", "{out}", "--no-html", "--quiet"),
        intro="The Panda arm mounted on the paper robot's platform, the same path and law.",
        notes="""\
On all three robots Pr settles at the end effector's acceleration over Kp behind it, 0.3^2 / 1 / 4 m =
22 mm: the arm tracks the path and the platform follows.""",
        keep=RUN_LINES,
        ci=True,
    ),
    Section(
        key="stress",
        title="TIAGo where its URDF limits bind",
        args=("stress", "--robot", "tiago", "--out", "{out}"),
        intro="""\
Four scenarios on TIAGo with its URDF limits (6 N m wheels, 10.15 rad/s wheel rates, 0.07 m/s torso,
3-39 N m arm joints), both coordinations and three ways of meeting the limits: none, the actuators clipping
the unconstrained law's torques, and the limited law ([control.md](control.md#limits-a-robot-that-pushes-back)).
Each run is 10 s at 1 kHz. "violations" counts the logged samples (of 10,001) with a torque, rate or
position beyond its URDF limit by more than 1e-6 relative; the efforts are torques [N m] for revolute joints
and forces [N] for the prismatic torso, the excursions are in rad and m. The figure-eight is traced once in
the 10 s (`mobman.paths.FigureEightPath.at_speed`: 0.80 m half-width at 1 m/s, whose speed along the eight
runs between 0.33 and 0.71 m/s).""",
        notes="""\
With the limited law no logged torque, rate or position leaves its URDF limit in any scenario, while the
unconstrained law, clipped or not, breaks the limits on the figure-eight, the wiggle and the step.

- On the circle the seed's coordination asks the wheels for 1.71 times their 6 N m; with `arm_leads` the arm
  moves up to 0.082 rad and the end effector stays within 0.4 um RMS.
- On the figure-eight at 1 m/s the wheel rates reach their limit. The QP then works in 3 % (seed) and 39 %
  (arm_leads) of the samples, and the end effector still tracks within 0.012 mm RMS. The limited law's
  position barrier aims 3 mm or mrad inside each limit (`mobman.control.constrained.LimitOptions.position_margin`):
  the torques are held over a period while the acceleration they give drifts with the state, which settles a
  barrier beyond its aim (with 1e-5, TIAGo's wrist passed its limit by 1.6 mrad round a box on the circle).
- The 1 Hz, 0.1 m wiggle asks the wrist for more rate than it has. The limited law keeps the limits and gives
  up end-effector accuracy instead: 6.7 mm (seed) and 24 mm (arm_leads) RMS.

![division of labour](figures/coordination_tiago.png)

The figure (the command writes it as `coordination_tiago.png`) shows the limited law on the circle with both
coordinations: the largest motion of a revolute arm joint, the torso lift's motion, Pr's distance from the end
effector, and the manipulability in % of the preferred posture's.""",
    ),
    Section(
        key="interaction_tiago",
        title="Dynamic interaction: TIAGo",
        args=("interaction", "--robot", "tiago", "--path", "circle", "--out", "{out}"),
        intro="""\
The same run (the seed's coordination, where the wheels carry the end effector and the coupling terms weigh
most; `--coordination arm_leads` studies the other) with torque laws that compensate none, one or both of
the coupling directions between platform and arm.""",
        notes="""\
Full compensation beats no compensation on the end-effector error by a factor of 8e4 (3.4 mm against 40 nm
RMS).""",
        ci=True,
    ),
    Section(
        key="interaction_paper",
        title="Dynamic interaction: the paper robot",
        args=("interaction", "--robot", "paper", "--path", "circle", "--out", "{out}"),
        intro="The paper robot, whose light planar arm is shaken hard by the platform.",
        notes="""\
Only the laws in which the arm compensates the platform survive: without it the run is lost at t = 0.9 s
(the platform compensates the arm) or 3.5 s (no compensation); the arm-compensates law reaches 36 um RMS,
full compensation 15 nm. Once a run diverges, rounding decides when it is lost: the same command without
the compiled kernels (Python, e.g. with `MOBMAN_CACHE_DIR` pointing at an empty directory) prints 4.052 s for
the law without compensation and other numbers in its row; every other row, and every other section rerun
by the tests, prints the same digits on both backends.""",
    ),
    Section(
        key="faults_tiago",
        title="Faults and model mismatch: TIAGo",
        args=("faults", "--robot", "tiago", "--path", "circle", "--out", "{out}"),
        intro="""\
The seed's coordination on the circle (radius 1 m, 0.3 m/s, 10 s at 1 kHz) under sensor noise (0.1 mm /
0.1 mrad on the coordinates, 1 mrad/s on the rates), torque saturation at the URDF effort limits (the wheels
at 6 N m), an unknown 5 kg payload at the end effector and a wheel radius 5 % wrong in the controller's
model ([robustness.md](robustness.md#faults-and-model-mismatch) says what each does). The peak torque is the
largest over the revolute and continuous joints, wheels and arm; the peak force is the torso lift's, a
prismatic joint that carries TIAGo's upper body.""",
        ci=True,
    ),
    Section(
        key="faults_paper",
        title="Faults and model mismatch: the paper robot",
        args=("faults", "--robot", "paper", "--path", "circle", "--out", "{out}"),
        intro="""\
The same cases on the paper robot, whose effort limits (200 / 100 N m) the run never reaches.""",
        notes="""\
What the two tables say: [robustness.md](robustness.md#faults-and-model-mismatch).""",
        ci=True,
    ),
    Section(
        key="sim_to_real",
        title="Both plants, both interfaces, with and without odometry",
        args=("sim-to-real", "--out", "{out}", "--quiet"),
        intro="""\
The seed's case i and TIAGo's circle on mobman's exact plant and on the independent MuJoCo plant (wheels
that may slip), through torques and through the velocity interface, with exact sensing and with wheel
odometry ([mujoco.md](mujoco.md)): 16 runs of 10 s at 1 kHz. "estimated" is the end-effector error against
the path in the odometry frame, as the robot sees it; slip is the sliding speed of P0's contact; drift is the
odometry's position error at 10 s.""",
        notes="""\
On MuJoCo the seed's case i keeps its backward motion (0.97 s), while a wheel slips at up to 0.4 m/s at the
start, which costs odometry 44 mm. On TIAGo, through the velocity interface with odometry, the end effector
tracks the path as the robot sees it within 0.005 mm RMS while the odometry drifts 8.2 mm in 10 s.
[mujoco.md](mujoco.md#9-results-both-plants-both-interfaces-with-and-without-odometry) reads the table further.

![sim to real](figures/sim_to_real.png)""",
    ),
    Section(
        key="mujoco_figure8_limits",
        title="The limited law on MuJoCo",
        args=("run", "--robot", "tiago", "--path", "figure8", "--speed", "1", "--limits", "urdf", "--plant",
              "mujoco", "--out", "{out}", "--no-html", "--quiet"),  # fmt: skip
        intro="""\
TIAGo's figure-eight at 1 m/s under its URDF limits, where the wheels' rates bind, on the MuJoCo plant.""",
        notes="""\
No logged sample leaves a URDF limit on MuJoCo either; the QP works in 37 % of the samples, and the end
effector stays within 0.58 mm RMS (0.012 mm on mobman's plant, [above](#tiago-where-its-urdf-limits-bind))
while the wheels slip at up to 0.17 m/s when they brake at their 6 N m.""",
        keep=RUN_LINES,
    ),
    Section(
        key="avoidance",
        title="A cylinder on TIAGo's way",
        args=("avoidance", "--out", "{out}", "--no-html", "--quiet"),
        intro="""\
TIAGo under its URDF limits on the 1 m circle at 0.3 m/s with the cylinder of `examples/world_cylinder.json`
standing on the platform's path, 10 s without and with obstacle avoidance ([obstacles.md](obstacles.md)).
Clearances over every logged sample; Pr deviation: the largest |Pr(t) - Pr(t) without avoidance|; limit
violations: logged samples beyond a URDF limit. The command's table also has the law's wall time per
control period, which this page leaves out ([obstacles.md](obstacles.md#cost) measures it).""",
        notes="""\
Without avoidance the platform drives through the cylinder. With it the platform goes round the cylinder
outside the end effector's circle and never comes within 0.3 m of it; the arm holds the path within
0.0135 mm RMS while Pr is up to 0.76 m from where it would be.""",
    ),
    Section(
        key="avoidance_gate",
        title="A gate, a corridor, a box inside a curve, a pocket: the gate",
        args=("avoidance", "--scenario", "gate", "--out", "{out}", "--no-html", "--quiet"),
        intro="""\
TIAGo under its URDF limits and its base controller's profile on the line along +Y through a gate of two 1.2 m posts
0.74 m apart (`examples/world_gate.json`), 12 s
([obstacles.md](obstacles.md#harder-worlds-where-a-one-period-law-falls-short) describes the six worlds and what the
runs show).""",
    ),
    Section(
        key="avoidance_corridor",
        title="The corridor",
        args=("avoidance", "--scenario", "corridor", "--out", "{out}", "--no-html", "--quiet"),
        intro="""\
The line between two 1 m walls 0.74 m apart from y = 0.9 to 3.0 m (`examples/world_corridor.json`), 12 s.""",
    ),
    Section(
        key="avoidance_curve_box",
        title="The box inside the curve",
        args=("avoidance", "--scenario", "curve_box", "--out", "{out}", "--no-html", "--quiet"),
        intro="The circle with a 0.2 m box where the platform's path cuts it (`examples/world_curve_box.json`), 12 s.",
    ),
    Section(
        key="avoidance_pocket",
        title="The pocket",
        args=("avoidance", "--scenario", "pocket", "--out", "{out}", "--no-html", "--quiet"),
        intro="""\
The line up the inside of a U of 0.3 m walls open towards the robot (0.74 m inside, 0.05 m walls), 0.05 m from its
west arm and on over its back at y = 2.5 m (`examples/world_pocket.json`), 14 s: the platform's nominal way meets the
end of the west arm.""",
        notes="""\
The detour pushes the platform away from the end of the west arm, into the U, whose back stops it while the hand goes
on over it: the hand is lost (0.82 m RMS). The planner goes round the west arm and delivers, the footprint 89 mm from
the walls and Pr up to 0.50 m from its nominal place.""",
    ),
    Section(
        key="avoidance_dead_end",
        title="The dead end",
        args=("avoidance", "--scenario", "dead_end", "--out", "{out}", "--no-html", "--quiet"),
        intro="""\
A U of 0.1 m walls with the line up its middle, its back across the line at y = 2.45 m
(`examples/world_dead_end.json`), 14 s.""",
        notes="""\
Neither delivers the dead end, which no platform motion can: going round the U puts the platform 0.8 m beside the
hand's path, beyond TIAGo's arm. The planner's plans take the hand's reach slack there, and its solves are slow (most
plans late). The law keeps every clearance and the base profile, the reverse limit included, in every world; the
detour delivers the box inside the curve and the side pocket, the planner every world but this one.
[obstacles.md](obstacles.md#harder-worlds-where-a-one-period-law-falls-short) reads the tables.""",
    ),
    Section(
        key="avoidance_side_pocket",
        title="The side pocket",
        args=("avoidance", "--scenario", "side_pocket", "--out", "{out}", "--no-html", "--quiet"),
        intro="""\
A U like the pocket's (0.74 m inside, 0.05 m walls) with its east arm under the hand's line
(`examples/world_side_pocket.json`), 14 s: the platform's nominal way runs into the U; round its east arm the hand
stays within reach.""",
        notes="""\
Both the detour and the planner take the platform round the east arm and deliver; the planner holds the hand 30
times closer to its path. 3 s ahead (the planner's first default) the plan entered the U and lost the hand
([planner.md](planner.md)).""",
    ),
    Section(
        key="planner_velocity_gate",
        title="The gate through TIAGo's velocity interface on MuJoCo, led by the planner",
        args=("run", "--robot", "tiago", "--path", "line", "--duration", "12", "--obstacles",
              "examples/world_gate.json", "--base-profile", "tiago", "--actuation", "velocity", "--command-rate", "100",
              "--drives", "tiago", "--plant", "mujoco", "--planner", "--out", "{out}", "--no-html",
              "--quiet"),  # fmt: skip
        intro="""\
The gate as a real TIAGo would be commanded: twists through its base controller's profile and joint rates at 100 Hz,
on MuJoCo with TIAGo's drives, Pr led by the planner ([planner.md](planner.md); the velocity law on Python).""",
        notes="""\
Delivered: the end effector within 0.11 mm RMS after 2 s, the platform 91 mm from the posts, the base controller's
limiter changed none of the commands, no URDF limit broken. The same run with the detour instead of the planner is
not delivered (0.094 m off its path at worst).""",
        keep=PLANNER_LINES,
    ),
    Section(
        key="detour_velocity_gate",
        title="The gate through the velocity interface with the detour, on mobman's plant",
        args=("run", "--robot", "tiago", "--path", "line", "--duration", "12", "--obstacles",
              "examples/world_gate.json", "--base-profile", "tiago", "--actuation", "velocity", "--command-rate", "100",
              "--out", "{out}", "--no-html", "--quiet"),  # fmt: skip
        intro="The gate through the velocity interface at 100 Hz on mobman's plant, with the detour of Pr's target.",
        notes="""\
Not delivered, but the posts kept: the footprint 54 mm from them (margin 50 mm). The rows now meet a post far
enough out for the base profile to brake the platform (C5, `mobman.control.clearance.with_braking_influence`); met at
0.3 m, the platform, at 0.83 m/s, ran 21 mm into a post. The arm's rates still give way to the clearances (arm_5 at
4.36 rad/s against 1.95 in 763 samples), and the verdict says so; led by the planner the same run is delivered, 92 mm
from the posts.""",
        keep=PLANNER_LINES,
    ),
    Section(
        key="mujoco_avoidance",
        title="A cylinder on TIAGo's way, on MuJoCo",
        args=("run", "--robot", "tiago", "--path", "circle", "--limits", "urdf", "--plant", "mujoco",
              "--obstacles", "examples/world_cylinder.json", "--out", "{out}", "--no-html", "--quiet"),  # fmt: skip
        intro="The same avoiding law on the MuJoCo plant, whose wheels may slip.",
        notes="""\
The law goes round the cylinder on MuJoCo too (no platform pair within 0.3 m), the end effector within
0.73 mm RMS, the wheels slipping at most 8.4 mm/s, no URDF limit broken.""",
        keep=RUN_LINES,
    ),
    Section(
        key="orientation_level_figure8",
        title="A cup carried level: TIAGo on the figure-eight",
        args=("run", "--robot", "tiago", "--path", "figure8", "--speed", "0.5", "--orientation", "level", "--out",
              "{out}", "--no-html", "--quiet"),  # fmt: skip
        intro="""\
TIAGo's figure-eight at 0.5 m/s, 10 s at 1 kHz, under its URDF limits (the default of `mobman run`), with the hand's
tool axis held pointing up ([orientation.md](orientation.md)): the hand axis closest to up at the start, `-x` of
`arm_tool_link`, 19.4 deg from vertical there.""",
        notes="""\
After 2 s the position is within 0.01 mm of its path and the tool axis within 0.002 deg of vertical, no URDF limit
broken.""",
        keep=ORIENTATION_LINES,
    ),
    Section(
        key="orientation_fixed_online",
        title="The whole orientation held: TIAGo on the online path",
        args=("run", "--robot", "tiago", "--path", "online", "--speed", "0.5", "--orientation", "fixed", "--out",
              "{out}", "--no-html", "--quiet"),  # fmt: skip
        intro="""\
The online path (a random walk nobody knows in advance, seeded) at 0.5 m/s with the whole orientation held: the start
orientation turned so the tool axis is vertical, three rows on SO(3).""",
        notes="""\
After 2 s: the position within 0.0024 mm RMS, the hand within 0.001 deg of its target orientation; the torso's effort
reaches its limit at the start (ratio 1.000) and holds it, no limit broken.""",
        keep=ORIENTATION_LINES,
    ),
    Section(
        key="orientation_velocity_mujoco",
        title="A cup carried level through TIAGo's velocity interface, on MuJoCo",
        args=("run", "--robot", "tiago", "--path", "figure8", "--speed", "0.5", "--orientation", "level",
              "--actuation", "velocity", "--command-rate", "100", "--base-profile", "tiago", "--drives", "tiago",
              "--plant", "mujoco", "--out", "{out}", "--no-html", "--quiet"),  # fmt: skip
        intro="""\
The figure-eight with the tool axis held up, through the interface a real TIAGo offers: joint rates and a twist at
100 Hz through its diff_drive_controller profile and drives ([velocity_interface.md](velocity_interface.md)), on the
MuJoCo plant, whose wheels may slip.""",
        notes="""\
Through the robot's own interface and on a plant mobman did not write, the position stays within 0.26 mm RMS and the
tool axis within 0.4 deg of vertical after 2 s (0.03 deg without the drive profile's PI servos and armature); the
base controller's limiter never had to change a command: the law kept its twist inside the profile.""",
        keep=ORIENTATION_LINES,
    ),
    Section(
        key="orientation_panda_pose_path",
        title="The Panda turning its hand along a pose path",
        args=("run", "--robot", "panda-on-platform", "--path-file", "examples/panda_pose_path.json", "--duration",
              "8", "--out", "{out}", "--no-html", "--quiet"),  # fmt: skip
        intro="""\
The Panda on the paper platform on `examples/panda_pose_path.json`: a loop of 0.8 m by 0.6 m in 8 s while the hand
turns from its start by up to 0.5 rad about the vertical and 0.3 rad about horizontal axes (SLERP between the
keyframes, rates continuous), under its URDF limits.""",
        notes="""\
Pose tracked after 2 s: the position within 0.013 mm RMS, the orientation within 0.013 deg; no limit binds.""",
        keep=ORIENTATION_LINES,
    ),
    Section(
        key="sweep_tiago_payload",
        title="TIAGo under an unknown payload and a wrong wheel radius",
        args=("sweep", "examples/sweep_tiago_payload.json", "--out", "{out}", "--workers", "2", "--no-progress"),
        intro="""\
200 random draws of an unknown payload at TIAGo's end effector (0-3 kg) and of the controller's wheel-radius
error (-3 % to +3 %), TIAGo on the 1 m circle at 0.3 m/s, 5 s runs at 1 kHz ([sweeps.md](sweeps.md)).
Errors [m] after 2.5 s.""",
        notes="""\
The end-effector RMS error has median 21 mm, p95 40 mm and worst 43 mm. It grows with the payload, 14 mm per
kg; the wheel radius adds 0.13 mm per 1 % of error.
[sweeps.md](sweeps.md#result-tiago-under-an-unknown-payload-and-a-wrong-wheel-radius) reads the table further.

![payload Monte Carlo](figures/sweep_tiago_payload.png)""",
        keep=r"(sweep |\d+ runs|.* over \d+ ok runs|outcomes|.* vs )",
    ),
)

BY_KEY = {s.key: s for s in SECTIONS}

HEADER = """\
# Results

<!-- Generated by tools/results.py from docs/outputs/*.txt: change the script and run it, not this page. -->

Each section is one `mobman` command, run from the repository root, and what it printed, verbatim but for
the wall times, run rates, backend line and temporary paths that `normalize` in `tools/results.py` takes out
(its `MACHINE_DEPENDENT` and `TIMING_COLUMNS` list them). Full-mode runs use the compiled kernels where they
are built ([native.md](native.md)). `python tools/results.py` runs every command again and rewrites this
page; `tests/test_results.py` reruns the cheap ones and compares them character for character with this
page, and checks that every section is what the script renders from its stored output. Errors are taken
after the first 2 s unless a column says otherwise. How fast the code runs is measured elsewhere:
[native.md](native.md#measured-speed), [obstacles.md](obstacles.md#cost), [sweeps.md](sweeps.md) and
[benchmarks/README.md](../benchmarks/README.md).
"""


def normalize(text: str, out_dir: str | Path, shown: str) -> str:
    """``text``, a command's standard output, without what belongs to the machine or the moment.

    The output directory ``out_dir`` becomes ``shown`` (``results/<key>``); :data:`MACHINE_DEPENDENT`'s
    patterns are replaced (after the trailing blanks of each line went); :data:`TIMING_COLUMNS` are removed
    from every Markdown table; blank lines at the start and the end go.
    """
    text = "\n".join(line.rstrip() for line in text.replace(str(out_dir), shown).splitlines()) + "\n"
    for pattern, replacement, _why in MACHINE_DEPENDENT:
        text = re.sub(pattern, replacement, text, flags=re.MULTILINE)
    return "\n".join(_drop_columns(text.splitlines(), TIMING_COLUMNS)).strip("\n") + "\n"


def _drop_columns(lines: list[str], names: Sequence[str]) -> list[str]:
    """``lines`` with the columns headed by one of ``names`` removed from each Markdown table."""
    out: list[str] = []
    drop: set[int] = set()
    for i, line in enumerate(lines):
        if not (line.startswith("|") and line.endswith("|")):
            out.append(line)
            continue
        cells = line[1:-1].split("|")
        if i == 0 or not lines[i - 1].startswith("|"):  # a table's header row
            drop = {k for k, cell in enumerate(cells) if cell.strip() in names}
        out.append("|" + "|".join(c for k, c in enumerate(cells) if k not in drop) + "|")
    return out


def shown_output(section: Section, output: str) -> str:
    """The part of a stored output the page shows (Markdown)."""
    lines = output.splitlines()
    if section.keep is not None:
        kept = [line for line in lines if re.match(section.keep, line)]
        if not kept:
            raise ValueError(f"{section.key}: no output line matches {section.keep!r}")
        return "\n".join("    " + line for line in kept)
    blocks: list[list[str]] = []
    after_gap = True  # a line that is neither a table row nor a caption ends a block: two tables stay two
    for line in lines:
        if line.startswith("|") or re.fullmatch(r"\*\*.+\*\*", line):
            if blocks and not after_gap and blocks[-1][-1].startswith("|") == line.startswith("|"):
                blocks[-1].append(line)
            else:
                blocks.append([line])
            after_gap = False
        else:
            after_gap = True
    if not any(b[0].startswith("|") for b in blocks):
        raise ValueError(f"{section.key}: the output holds no Markdown table")
    return "\n\n".join("\n".join(b) for b in blocks)


def render_section(section: Section, output: str) -> str:
    """One section of the page from its command's stored output."""
    parts = [f"## {section.title}", "    " + section.command(), section.intro, shown_output(section, output)]
    if section.notes:
        parts.append(section.notes)
    return "\n\n".join(p.strip("\n") for p in parts) + "\n"


def render(outputs: dict[str, str]) -> str:
    """The whole page from every section's stored output."""
    return HEADER + "".join("\n" + render_section(s, outputs[s.key]) for s in SECTIONS)


def section_texts(page: str) -> dict[str, str]:
    """The page's sections by key, each from its heading to the next (as :func:`render_section` writes it)."""
    found = {}
    for s in SECTIONS:
        head = f"\n## {s.title}\n"
        start = page.find(head)
        if start < 0:
            continue
        end = page.find("\n## ", start + len(head))
        found[s.key] = page[start + 1 : end if end >= 0 else len(page)]
    return found


def run_section(section: Section, work: Path) -> str:
    """Run the section's command into a fresh directory under ``work``; its normalized standard output."""
    out = work / section.key
    args = [a.replace("{out}", str(out)) for a in section.args]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    env.setdefault("MPLBACKEND", "Agg")
    proc = subprocess.run(
        [sys.executable, "-m", "mobman.cli", *args], cwd=ROOT, env=env, capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{section.command()} exited with {proc.returncode}:\n{proc.stderr[-4000:]}")
    return normalize(proc.stdout, out, section.shown_out)


def run_sections(
    sections: Iterable[Section], jobs: int = 1, log: TextIO | None = None
) -> tuple[dict[str, str], dict[str, float]]:
    """Run ``sections`` (``jobs`` commands at a time): their outputs and wall times [s], by key."""
    outputs: dict[str, str] = {}
    times: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="mobman-results-") as tmp:

        def one(section: Section) -> tuple[str, str, float]:
            start = time.perf_counter()
            text = run_section(section, Path(tmp))
            return section.key, text, time.perf_counter() - start

        with cf.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            for key, text, seconds in pool.map(one, list(sections)):
                outputs[key], times[key] = text, seconds
                if log is not None:
                    print(f"{BY_KEY[key].command()}: {seconds:.1f} s", file=log, flush=True)
    return outputs, times


def stored_outputs(directory: Path = OUTPUTS) -> dict[str, str]:
    """The stored output of every section (a missing file is an error naming it)."""
    missing = [s.key for s in SECTIONS if not (directory / f"{s.key}.txt").is_file()]
    if missing:
        raise FileNotFoundError(f"no stored output for {', '.join(missing)} in {directory}: run tools/results.py")
    return {s.key: (directory / f"{s.key}.txt").read_text(encoding="utf-8") for s in SECTIONS}


def diff(expected: str, actual: str, names: tuple[str, str] = ("expected", "actual")) -> str:
    return "".join(difflib.unified_diff(expected.splitlines(True), actual.splitlines(True), *names))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=list(BY_KEY), metavar="KEY", help="rerun these sections only")
    parser.add_argument("--jobs", type=int, default=1, help="commands run at once (default 1)")
    what = parser.add_mutually_exclusive_group()
    what.add_argument("--render", action="store_true", help="no runs: render the page from the stored outputs")
    what.add_argument("--check", action="store_true", help="no runs: check the page against the stored outputs")
    args = parser.parse_args(argv)

    if args.check:
        page = DOC.read_text(encoding="utf-8") if DOC.is_file() else ""
        wanted = render(stored_outputs())
        if page != wanted:
            print(diff(wanted, page, ("rendered", str(DOC.relative_to(ROOT)))), end="")
            return 1
        return 0
    if not args.render:
        chosen = [BY_KEY[k] for k in args.only] if args.only else list(SECTIONS)
        start = time.perf_counter()
        outputs, _ = run_sections(chosen, args.jobs, log=sys.stderr)
        OUTPUTS.mkdir(exist_ok=True)
        for key, text in outputs.items():
            (OUTPUTS / f"{key}.txt").write_text(text, encoding="utf-8")
        print(f"{len(chosen)} commands in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    DOC.write_text(render(stored_outputs()), encoding="utf-8")
    print(f"wrote {DOC.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
