"""Bad inputs on every surface, each run as a user would, and what became of it: the table of docs/robustness.md.

Each case is a ``mobman`` command line or a few lines of Python, run in a fresh process in a scratch directory with
a time limit, and sorted by what came out:

* ``clear``: it stopped with one line naming the cause (the case's expected words): ``mobman: error: ...`` on the
  command line, a :class:`mobman.errors.MobmanError` from the API (Python prints the call stack above it);
* ``said``: it ran, and said what matters in a warning or a line (the case's expected words);
* ``ran``: it ran, as it should (the input is valid);
* ``symptom``: it stopped with one line that does not name the cause;
* ``silent``: it ran and said nothing of the case's matter;
* ``traceback``: a Python traceback;
* ``hang``: it did not end within the time limit.

    python tools/refusals.py                      # every case, 2 at a time, the table on stdout
    python tools/refusals.py --jobs 2 --json out.json
    python tools/refusals.py --only world         # the cases of one surface

The cases are ours, written for each class of the robustness issue's 197; their commands are in this file.
"""

from __future__ import annotations

import argparse
import collections
import concurrent.futures as cf
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TIMEOUT_S = 180.0
RUN = ["run", "--duration", "0.2", "--no-html", "--quiet"]  # a short run, figures and log included
TIAGO = [*RUN, "--robot", "tiago"]


@dataclass(frozen=True)
class Case:
    """One bad (or valid) input: ``argv`` for ``mobman`` or ``python`` source, and what should come of it.

    ``files``: name -> text (or bytes) written into the scratch directory first; ``want``: "clear", "said" or
    "ran"; ``words``: what the output must contain for "clear" or "said".
    """

    surface: str
    label: str
    want: str
    words: str = ""
    argv: tuple[str, ...] = ()
    python: str = ""
    files: tuple[tuple[str, str | bytes], ...] = ()


def _world(text: str) -> tuple[tuple[str, str], ...]:
    return (("world.json", text),)


_CYL = '{"type": "cylinder", "center": [-0.4, 0.59], "radius": 0.1, "height": 0.4}'
_PAPER_URDF = "from mobman.description.urdf_generator import paper_robot_urdf\nxml = paper_robot_urdf()\n"

CASES: tuple[Case, ...] = (
    # ---------------------------------------------------------------- obstacle worlds (mobman run --obstacles)
    Case("world", "file not UTF-8", "clear", "UTF-8", (*TIAGO, "--obstacles", "world.json"),
         files=(("world.json", b"\xff\xfe{}"),)),
    Case("world", "a directory", "clear", "is a directory", (*TIAGO, "--obstacles", ".")),
    Case("world", "missing file", "clear", "does not exist", (*TIAGO, "--obstacles", "nowhere.json")),
    Case("world", "not JSON", "clear", "JSON", (*TIAGO, "--obstacles", "world.json"), files=_world("{obstacles: ")),
    Case("world", "a 400-digit radius", "clear", "radius", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "cylinder", "center": [3, 3], "radius": 1' + "0" * 400
                      + ', "height": 1}]}')),
    Case("world", "centre at 1.5e308 m", "clear", "beyond the 100000 m", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "cylinder", "center": [1.5e308, 0], "radius": 0.1, "height": 1}]}')),
    Case("world", '"centre" for "center"', "clear", "centre", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "cylinder", "centre": [3, 3], "radius": 0.1, "height": 1}]}')),
    Case("world", "type given as a list", "clear", "type", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": ["box"], "center": [3, 3], "size": [1, 1], "height": 1}]}')),
    Case("world", "unknown type", "clear", "sphere", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "sphere", "center": [3, 3], "radius": 0.1, "height": 1}]}')),
    Case("world", "negative radius", "clear", "radius", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "cylinder", "center": [3, 3], "radius": -0.1, "height": 1}]}')),
    Case("world", "NaN in a centre", "clear", "center", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "cylinder", "center": [NaN, 3], "radius": 0.1, "height": 1}]}')),
    Case("world", "obstacles not a list", "clear", "obstacles", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": {"type": "cylinder"}}')),
    Case("world", "an obstacle 200 km away", "clear", "beyond the 100000 m", (*TIAGO, "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "cylinder", "center": [2e5, 0], "radius": 0.1, "height": 1}]}')),
    Case("world", "within the margin at the start", "clear", "at the start the footprint",
         (*TIAGO, "--limits", "urdf", "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "cylinder", "center": [0.0, 0.33], "radius": 0.05, "height": 0.4}]}')),
    Case("world", "through the hand at the start", "clear", "at the start the",
         (*TIAGO, "--limits", "urdf", "--obstacles", "world.json"),
         files=_world('{"obstacles": [{"type": "cylinder", "center": [0.7, 0.0], "radius": 0.3, "height": 2.0}]}')),
    Case("world", "the scenario's cylinder (valid)", "ran", "", (*TIAGO, "--limits", "urdf", "--obstacles",
         "world.json"), files=_world('{"obstacles": [' + _CYL + "]}")),
    # ---------------------------------------------------------------- mobman run flags
    Case("run flags", "--duration 1e-4", "clear", "--duration", (*TIAGO, "--duration", "1e-4")),
    Case("run flags", "--duration 1e9", "clear", "--duration", (*TIAGO, "--duration", "1e9")),
    Case("run flags", "--rate 1e9", "clear", "--rate", (*TIAGO, "--rate", "1e9")),
    Case("run flags", "--duration -1", "clear", "--duration", (*TIAGO, "--duration", "-1")),
    Case("run flags", "--duration nan", "clear", "--duration", (*TIAGO, "--duration", "nan")),
    Case("run flags", "--rate 0", "clear", "--rate", (*TIAGO, "--rate", "0")),
    Case("run flags", "--localization-rate 1e-320", "clear", "--localization-rate",
         (*TIAGO, "--odometry", "--localization-rate", "1e-320")),
    Case("run flags", "--path online --seed -1", "clear", "--seed", (*TIAGO, "--path", "online", "--seed", "-1")),
    Case("run flags", "--actuation velocity --limits urdf (valid)", "ran", "",
         (*TIAGO, "--actuation", "velocity", "--limits", "urdf")),
    Case("run flags", "--limit-handling clip with --limits none", "clear", "--limits",
         (*TIAGO, "--limits", "none", "--limit-handling", "clip")),
    Case("run flags", "--coordination seed in paper mode", "clear", "--coordination",
         (*RUN, "--mode", "paper", "--coordination", "seed")),
    Case("run flags", "--compensation none, velocity interface", "clear", "--compensation",
         (*TIAGO, "--actuation", "velocity", "--compensation", "none")),
    Case("run flags", "--actuation-delay as long as the run", "clear", "--actuation-delay",
         (*TIAGO, "--actuation-delay", "200")),
    Case("run flags", "--package-dir that does not exist", "clear", "--package-dir",
         (*RUN, "--urdf", "robot.urdf", "--package-dir", "/nowhere"), python=""),
    Case("run flags", "--speed 100", "said", "task NOT delivered", (*TIAGO, "--speed", "100")),
    Case("run flags", "--speed 100 --limits none", "clear", "--speed", (*TIAGO, "--limits", "none", "--speed", "100")),
    Case("run flags", "--path circel", "clear", "circle", (*TIAGO, "--path", "circel")),
    Case("run flags", "--robot tiagoo", "clear", "tiago", (*RUN, "--robot", "tiagoo")),
    Case("run flags", "--limits URDF (valid: any case)", "ran", "", (*TIAGO, "--limits", "URDF")),
    Case("run flags", "--no-avoidance without --obstacles", "clear", "--obstacles", (*TIAGO, "--no-avoidance")),
    Case("run flags", "--clearance-margin -0.1", "clear", "--clearance-margin",
         (*TIAGO, "--obstacles", "world.json", "--clearance-margin", "-0.1"), files=_world('{"obstacles": [' + _CYL
                                                                                          + "]}")),
    Case("run flags", "--tracking-tolerance 0", "clear", "--tracking-tolerance", (*TIAGO, "--tracking-tolerance",
                                                                                  "0")),
    Case("run flags", "--end-effector-frame unknown", "clear", "nowhere_link",
         (*RUN, "--urdf", "robot.urdf", "--end-effector-frame", "nowhere_link")),
    # ---------------------------------------------------------------- output folders
    Case("output", "--out is a file", "clear", "--out", (*TIAGO, "--out", "file.txt"), files=(("file.txt", "x"),)),
    Case("output", "--out under a file", "clear", "file.txt", (*TIAGO, "--out", "file.txt/run"),
         files=(("file.txt", "x"),)),
    Case("output", "a second run into the same --out", "clear", "--overwrite",
         python="import subprocess, sys\nrun = [sys.executable, '-m', 'mobman.cli', 'run', '--robot', 'tiago', "
                "'--duration', '0.1', '--no-html', '--quiet', '--out', 'same']\nsubprocess.run(run, check=True, "
                "capture_output=True)\nr = subprocess.run(run, capture_output=True, text=True)\n"
                "print(r.stdout + r.stderr, end='')\nsys.exit(r.returncode)"),
    Case("output", "--bag into a missing folder", "clear", "bag", (*TIAGO, "--bag", "nowhere/run.mcap")),
    # ---------------------------------------------------------------- URDF files and the loader
    Case("urdf", "not UTF-8", "clear", "UTF-8", (*RUN, "--urdf", "robot.urdf"),
         files=(("robot.urdf", b"\xff\xfe<robot/>"),)),
    Case("urdf", "a directory", "clear", "is a directory", (*RUN, "--urdf", ".")),
    Case("urdf", "malformed XML", "clear", "well-formed", (*RUN, "--urdf", "robot.urdf"),
         files=(("robot.urdf", "<robot name='x'><link name='a'>"),)),
    Case("urdf", "a velocity limit of 0", "said", "a limit of 0",
         python=_PAPER_URDF + "xml = xml.replace('effort=\"100\" velocity=\"10\"', 'effort=\"100\" velocity=\"0\"', 1)"
         "\nimport mobman\nmobman.urdf_limits(mobman.load_urdf(xml))"),
    Case("urdf", "a floating joint on the platform", "said", "locked at their neutral",
         python=_PAPER_URDF + "xml = xml.replace('</robot>', '<link name=\"m\"><inertial><mass value=\"0.5\"/>"
         "<inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>"
         "<joint name=\"f\" type=\"floating\"><parent link=\"chassis_link\"/><child link=\"m\"/></joint></robot>')"
         "\nimport mobman\nmobman.load_urdf(xml)"),
    Case("urdf", "a degenerate arm", "clear", "manipulability 0",
         python=_PAPER_URDF + "import re, mobman\nfor n in ('arm_joint2', 'end_effector_joint'):\n"
         "    a = xml.index(f'<joint name=\"{n}\"'); b = xml.index('</joint>', a)\n"
         "    block = re.sub(r'<axis xyz=\"[^\"]*\"', '<axis xyz=\"1 0 0\"', xml[a:b].replace('xyz=\"0.5 0 0\"', "
         "'xyz=\"0 0 0\"'))\n    xml = xml[:a] + block + xml[b:]\n"
         "mobman.preferred_configuration(mobman.load_urdf(xml))"),
    Case("urdf", "a limit given as text", "clear", "must be a number",
         python="import mobman\nmobman.urdf_limits(mobman.tiago(), velocity={'arm_1_joint': '10'})"),
    Case("urdf", "a start outside a user-set position limit", "clear", "outside its position limits",
         python="import mobman\nfrom mobman.studies.scenarios import whole_body_setup\n"
         "s = whole_body_setup('tiago'); q = dict(zip(s.robot.arm_joint_names, s.preferred.arm_q))\n"
         "lim = mobman.urdf_limits(s.robot, upper={'arm_4_joint': q['arm_4_joint'] - 0.1})\n"
         "mobman.run_named('tiago', 'circle', 'full', duration_s=0.1, limits=lim)"),
    Case("urdf", "200 kg 3 m ahead, on MuJoCo, no limits", "clear", "MuJoCo refused",
         python=_PAPER_URDF + "i = xml.index('<link name=\"chassis_link\">'); j = xml.index('</link>', i)\n"
         "xml = xml.replace('</robot>', '<link name=\"load\"><inertial><origin xyz=\"0 0 0\"/><mass value=\"200\"/>"
         "<inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link><joint name=\"lj\" "
         "type=\"fixed\"><parent link=\"chassis_link\"/><child link=\"load\"/><origin xyz=\"3 0 0\"/></joint></robot>')"
         "\nopen('heavy.urdf', 'w').write(xml)\nimport subprocess, sys\nr = subprocess.run([sys.executable, '-m', "
         "'mobman.cli', 'run', '--urdf', 'heavy.urdf', '--plant', 'mujoco', '--duration', '0.05', '--no-html', "
         "'--quiet', '--limits', 'none', '--out', 'o'], capture_output=True, text=True)\n"
         "print(r.stdout + r.stderr, end='')\n"
         "sys.exit(r.returncode)"),
    Case("urdf", "200 kg 3 m ahead, on MuJoCo, URDF limits", "said", "task NOT delivered",
         python=_PAPER_URDF + "i = xml.index('<link name=\"chassis_link\">'); j = xml.index('</link>', i)\n"
         "xml = xml.replace('</robot>', '<link name=\"load\"><inertial><origin xyz=\"0 0 0\"/><mass value=\"200\"/>"
         "<inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link><joint name=\"lj\" "
         "type=\"fixed\"><parent link=\"chassis_link\"/><child link=\"load\"/><origin xyz=\"3 0 0\"/></joint></robot>')"
         "\nopen('heavy.urdf', 'w').write(xml)\nimport subprocess, sys\nr = subprocess.run([sys.executable, '-m', "
         "'mobman.cli', 'run', '--urdf', 'heavy.urdf', '--plant', 'mujoco', '--duration', '0.05', '--no-html', "
         "'--quiet', '--out', 'o'], capture_output=True, text=True)\nprint(r.stdout + r.stderr, end='')\n"
         "sys.exit(r.returncode)"),
    # ---------------------------------------------------------------- sweep configurations (mobman sweep)
    Case("sweep", "not JSON", "clear", "JSON", ("sweep", "cfg.json", "--out", "o", "--no-progress"),
         files=(("cfg.json", "{sampling"),)),
    Case("sweep", "a directory", "clear", "directory", ("sweep", ".", "--out", "o", "--no-progress")),
    Case("sweep", "an unknown parameter", "clear", "x_rr", ("sweep", "cfg.json", "--out", "o", "--no-progress"),
         files=(("cfg.json", '{"parameters": {"x_rr": [0.5]}}'),)),
    Case("sweep", "2,000,000 samples", "clear", "1,000,000", ("sweep", "cfg.json", "--out", "o", "--no-progress"),
         files=(("cfg.json", '{"sampling": "random", "samples": 2000000, "parameters": {"x_r": {"low": 0.2, '
                             '"high": 1}}}'),)),
    Case("sweep", "seed -1", "clear", "seed", ("sweep", "cfg.json", "--out", "o", "--no-progress"),
         files=(("cfg.json", '{"sampling": "random", "samples": 3, "seed": -1, "parameters": {"x_r": {"low": 0.2, '
                             '"high": 1}}}'),)),
    Case("sweep", "clip without limits", "clear", "limits", ("sweep", "cfg.json", "--out", "o", "--no-progress"),
         files=(("cfg.json", '{"mode": "full", "robot": "tiago", "limit_handling": "clip", "duration_s": 0.1, '
                             '"parameters": {"speed_m_s": [0.3]}}'),)),
    Case("sweep", "results.csv is a directory", "clear", "results.csv",
         ("sweep", "cfg.json", "--out", "o", "--no-progress"),
         files=(("cfg.json", '{"duration_s": 0.2, "parameters": {"x_r": [0.5]}}'), ("o/results.csv/keep", ""))),
    Case("sweep", "--workers 0", "clear", "--workers", ("sweep", "cfg.json", "--out", "o", "--workers", "0"),
         files=(("cfg.json", '{"duration_s": 0.2, "parameters": {"x_r": [0.5]}}'),)),
    # ---------------------------------------------------------------- other commands
    Case("commands", "inspect a missing URDF", "clear", "does not exist", ("inspect", "nowhere.urdf")),
    Case("commands", "reproduce an unknown case", "clear", "--case", ("reproduce", "--case", "z", "--out", "o")),
    Case("commands", "ros2 sim at a rate that does not divide 1 kHz", "clear", "--rate",
         ("ros2", "sim", "--rate", "7", "--duration", "0.1")),
    Case("commands", "sweep without --out", "clear", "--out", ("sweep", "cfg.json"),
         files=(("cfg.json", "{}"),)),
    # ---------------------------------------------------------------- runs that go wrong
    Case("runs", "effort limits of 1e-9 N m (summarize)", "said", "task NOT delivered",
         python="import mobman\nr = mobman.tiago()\n"
         "lim = mobman.urdf_limits(r, effort={n: 1e-9 for n in r.arm_joint_names})\n"
         "res = mobman.run_named('tiago', 'circle', 'full', duration_s=3.0, limits=lim, limit_handling='clip')\n"
         "print(mobman.summarize(res).line())"),
    Case("runs", "a 20 kg payload (summarize)", "said", "task NOT delivered",
         python="import dataclasses, mobman\nspec = mobman.named_spec('tiago', 'circle', 'full', duration_s=4.0)\n"
         "spec = dataclasses.replace(spec, faults=mobman.Faults(payload_kg=20.0))\n"
         "print(mobman.summarize(mobman.simulate(spec)).line())"),
    Case("runs", "--speed 2 under URDF limits", "said", "task NOT delivered",
         (*TIAGO, "--duration", "3", "--speed", "2", "--limits", "urdf")),
    # ---------------------------------------------------------------- the hand's orientation
    Case("orientation", "--orientation level on a planar arm", "clear", "--orientation free",
         (*RUN, "--robot", "paper", "--orientation", "level")),
    Case("orientation", "--tool-axis 0 0 0", "clear", "tool_axis",
         (*TIAGO, "--orientation", "level", "--tool-axis", "0", "0", "0")),
    Case("orientation", "--tool-axis nan 0 1", "clear", "tool_axis",
         (*TIAGO, "--orientation", "level", "--tool-axis", "nan", "0", "1")),
    Case("orientation", "--orientation path without a path file", "clear", "--path-file",
         (*TIAGO, "--orientation", "path")),
    Case("orientation", "a path file's orientations of the wrong shape", "clear", "orientations",
         (*TIAGO, "--path-file", "pose.json"), files=(("pose.json", '{"waypoints": [[0, 0, 0], [0.2, 0, 0]], '
                                                      '"times_s": [0, 2], "orientations": [[0, 0], [0, 0]]}'),)),
    Case("orientation", "a path file's orientations 180 deg apart", "clear", "180 degrees apart",
         (*TIAGO, "--path-file", "pose.json"), files=(("pose.json", '{"waypoints": [[0, 0, 0], [0.2, 0, 0]], '
                                                      '"times_s": [0, 2], "orientations": [[0, 0, 0], '
                                                      '[3.141592653589793, 0, 0]]}'),)),
    Case("orientation", "a target that is not a rotation", "clear", "not a rotation matrix",
         python="import numpy as np, mobman\nmobman.FixedOrientation(np.ones((3, 3)))"),
    Case("orientation", "a task without a pose path", "clear", "gives no target orientation",
         python="import dataclasses, mobman\nspec = mobman.named_spec('tiago', 'circle', 'full', duration_s=0.1)\n"
         "spec = dataclasses.replace(spec, law=dataclasses.replace(spec.law, orientation=mobman.OrientationTask()))\n"
         "mobman.simulate(spec)"),
    Case("orientation", "a tool axis 90 deg from up, 0.2 s", "said", "the hand's tilt left its target",
         (*TIAGO, "--orientation", "level", "--tool-axis", "0", "0", "1")),
)


def _run(case: Case, timeout_s: float) -> dict[str, str]:
    """Run ``case`` in a scratch directory; its outcome, exit code and last output line."""
    with tempfile.TemporaryDirectory() as scratch:
        for name, text in case.files:
            path = Path(scratch, name)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(text if isinstance(text, bytes) else text.encode())
        if case.python:
            cmd = [sys.executable, "-c", case.python]
        else:
            cmd = [sys.executable, "-m", "mobman.cli", *case.argv]
            if case.argv and case.argv[0] == "run" and "--out" not in case.argv:
                cmd += ["--out", "out"]
            if "--urdf" in case.argv and "robot.urdf" in case.argv and not case.files:
                from_paper = "from mobman.description.urdf_generator import paper_robot_urdf\n"
                Path(scratch, "robot.urdf").write_text(_exec_text(from_paper + "print(paper_robot_urdf())"))
        env = dict(os.environ)
        try:
            done = subprocess.run(cmd, cwd=scratch, capture_output=True, text=True, timeout=timeout_s, env=env,
                                  errors="replace")  # fmt: skip
        except subprocess.TimeoutExpired:
            return {"outcome": "hang", "rc": "-", "line": f"no end within {timeout_s:g} s"}
    text = done.stdout + done.stderr
    lines = [line for line in text.splitlines() if line.strip()]
    last = lines[-1] if lines else ""
    raised = case.python and last.startswith("mobman.errors.")  # the API's refusal: one MobmanError
    if "Traceback (most recent call last)" in text and not raised:
        outcome = "traceback"
        last = next((line for line in reversed(lines) if "Error" in line), last)
    elif done.returncode != 0:
        outcome = "clear" if case.words.lower() in text.lower() else "symptom"
    elif case.want == "ran":
        outcome = "ran"
    else:
        outcome = "said" if case.words and case.words.lower() in text.lower() else "silent"
    return {"outcome": outcome, "rc": str(done.returncode), "line": last.strip()[:160]}


def _exec_text(source: str) -> str:
    return subprocess.run([sys.executable, "-c", source], capture_output=True, text=True, check=True).stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--only", help="the cases of this surface")
    parser.add_argument("--json", help="write the outcomes to this file")
    parser.add_argument("--timeout", type=float, default=TIMEOUT_S)
    args = parser.parse_args()
    cases = [c for c in CASES if args.only in (None, c.surface)]
    with cf.ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda c: _run(c, args.timeout), cases))
    counts: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    print("| surface | case | wanted | outcome | exit | last line |\n|---|---|---|---|---|---|")
    for case, result in zip(cases, results):
        counts[case.surface][result["outcome"]] += 1
        line = result["line"].replace("|", "/")
        print(f"| {case.surface} | {case.label} | {case.want} | {result['outcome']} | {result['rc']} | {line} |")
    outcomes = ("clear", "said", "ran", "symptom", "silent", "traceback", "hang")
    print("\n| surface | cases | " + " | ".join(outcomes) + " |\n|---|---|" + "---|" * len(outcomes))
    total: collections.Counter[str] = collections.Counter()
    for surface, counter in counts.items():
        total.update(counter)
        print(f"| {surface} | {sum(counter.values())} | " + " | ".join(str(counter[o]) for o in outcomes) + " |")
    print(f"| all | {sum(total.values())} | " + " | ".join(str(total[o]) for o in outcomes) + " |")
    if args.json:
        rows = [{"surface": c.surface, "case": c.label, "want": c.want, **r} for c, r in zip(cases, results)]
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
