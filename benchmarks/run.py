"""mobman's benchmark harness: control-law latency, simulation speed, MuJoCo comparison, main job, memory.

Usage::

    python benchmarks/run.py [--quick] [--json out.json] [--only latency,mujoco]

Sections (JSON keys):

* ``simulation``: simulated seconds per wall second of the paper case (paper
  mode, 1 kHz), the paper robot in full mode, TIAGo in full mode, and TIAGo
  under its URDF limits (the limited law, figure8 path at 1 m/s), through its
  velocity interface (the limited velocity law, figure8 at 1 m/s, TIAGo's base
  profile) and TIAGo's avoiding law (circle path at 0.3 m/s, one cylinder on the
  way); these runs also provide the states for ``latency``.
* ``latency``: median and p99 of one control-law call (state in, torques out)
  for the laws (paper mode in closed form and through Pinocchio, the paper
  robot and TIAGo in full mode, TIAGo's law with the hand's whole orientation held (3 more rows, at the states of
  its full-mode run; its median over the law without them is printed), TIAGo's limited law, its velocity law
  (``benchmarks/velocity_bench.py``), TIAGo's avoiding law and, at its states,
  the limited law without obstacle rows), and of the floor (the
  raw Pinocchio calls a general law needs) at the same states, timed
  interleaved in the same process. For the limited laws also the median and
  p99 of the calls that solved the QP and of those that did not, and the
  share of QP calls; for the avoiding law the same split by whether the QP
  was solved or Pr's target was moved, and the distances' evaluation alone.
* ``mujoco``: the paper robot in MuJoCo (the model mobman generates,
  ``mobman.sim.mujoco.mjcf_model``, stepped raw and through ``MujocoPlant``)
  against mobman's plant; skipped, with the reason, when mujoco is absent.
* ``reproduce``: wall time and peak memory of ``mobman reproduce``.
* ``memory``: peak RSS of long paper-mode runs, each in its own process.

Only timings are reported; nothing here checks them against thresholds.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:  # the sibling modules, also when this file is imported rather than run
    sys.path.insert(0, str(HERE))

import bench_cases  # noqa: E402
import mujoco_bench  # noqa: E402
import plants_bench  # noqa: E402
import velocity_bench  # noqa: E402

SECTIONS = ("simulation", "latency", "mujoco", "plants", "reproduce", "memory")


@dataclass(frozen=True)
class Settings:
    """Sizes of one benchmark run.

    Attributes:
        quick: the reduced run of ``--quick``.
        latency_calls: timed calls per control law (after ``warmup_calls``).
        warmup_calls: untimed calls before timing.
        paper_duration_s: simulated time of the paper case (paper mode).
        paper_full_duration_s: simulated time of the paper robot in full mode.
        tiago_duration_s: simulated time of TIAGo in full mode.
        limited_duration_s: simulated time of TIAGo's limited run (figure8 at 1 m/s); at least 1 s in a
            quick run, so that its states include both calls that solve the QP (the first 0.5 s) and
            calls that do not.
        avoiding_duration_s: simulated time of TIAGo's avoiding run (circle at 0.3 m/s, one cylinder); at
            least 6.5 s in a quick run, so that its states include the cylinder within the clearance rows'
            influence (about 4.7 to 6.0 s) besides the calls where nothing binds (the first 1.1 s).
        mujoco_duration_s: simulated time of each MuJoCo / mobman-plant run.
        memory_runs: (duration [s], log_every) of the memory runs.
    """

    quick: bool
    latency_calls: int
    warmup_calls: int
    paper_duration_s: float
    paper_full_duration_s: float
    tiago_duration_s: float
    limited_duration_s: float
    avoiding_duration_s: float
    mujoco_duration_s: float
    memory_runs: tuple[tuple[float, int], ...]


FULL = Settings(
    quick=False,
    latency_calls=2000,
    warmup_calls=200,
    paper_duration_s=10.0,
    paper_full_duration_s=10.0,
    tiago_duration_s=10.0,
    limited_duration_s=10.0,
    avoiding_duration_s=10.0,
    mujoco_duration_s=10.0,
    memory_runs=((10.0, 100), (60.0, 100), (60.0, 1)),
)
QUICK = Settings(
    quick=True,
    latency_calls=200,
    warmup_calls=50,
    paper_duration_s=1.0,
    paper_full_duration_s=1.0,
    tiago_duration_s=0.5,
    limited_duration_s=1.0,
    avoiding_duration_s=7.0,
    mujoco_duration_s=1.0,
    memory_runs=((1.0, 100), (6.0, 100), (6.0, 1)),
)
#: One control period: the warm-up run and the set-up run before each timed scenario.
SETUP_RUN_S = 1e-3


# ------------------------------------------------------------------ simulation speed
def _timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def simulation_runs(settings: Settings) -> dict[str, tuple[str, float, Callable[[float], Any]]]:
    """The timed scenarios: {name: (label, simulated time [s], run(duration_s) -> log)}."""
    runs: dict[str, tuple[str, float, Callable[[float], Any]]] = {
        "paper_mode": ("paper case i, paper mode, 1 kHz", settings.paper_duration_s, bench_cases.run_paper_mode),
        "paper_full": (
            "paper robot, circle, full mode, 1 kHz",
            settings.paper_full_duration_s,
            lambda d: bench_cases.run_full_mode("paper", d),
        ),
        "tiago_full": (
            "TIAGo, circle, full mode, 1 kHz",
            settings.tiago_duration_s,
            lambda d: bench_cases.run_full_mode("tiago", d),
        ),
    }
    native = bench_cases.native_available()
    if native:  # the runs above use the compiled kernels; add the Python ones
        runs["paper_full_python"] = (
            "paper robot, full mode, Python backend",
            settings.paper_full_duration_s,
            lambda d: bench_cases.run_full_mode("paper", d, "python"),
        )
        runs["tiago_full_python"] = (
            "TIAGo, full mode, Python backend",
            settings.tiago_duration_s,
            lambda d: bench_cases.run_full_mode("tiago", d, "python"),
        )
    runs["tiago_limited"] = (
        f"TIAGo, figure8 1 m/s, limited law ({'native' if native else 'python'})",
        settings.limited_duration_s,
        lambda d: bench_cases.run_limited("tiago", d),
    )
    if native:
        runs["tiago_limited_python"] = (
            "TIAGo, figure8 1 m/s, limited law (python)",
            settings.limited_duration_s,
            lambda d: bench_cases.run_limited("tiago", d, "python"),
        )
    runs["tiago_velocity"] = (  # one backend only: the run gives the velocity law's states to both
        f"TIAGo, figure8 1 m/s, velocity interface ({'native' if native else 'python'})",
        settings.limited_duration_s,
        velocity_bench.run_velocity,
    )
    runs["tiago_avoiding"] = (  # one backend only: the run gives the avoiding law's states to both
        f"TIAGo, circle, avoiding law ({'native' if native else 'python'})",
        settings.avoiding_duration_s,
        bench_cases.run_avoiding,
    )
    return runs


def simulation_section(settings: Settings) -> tuple[dict[str, Any], dict[str, Any]]:
    """Simulated seconds per wall second of the runs; returns (section, logs by case).

    Each scenario runs three times: one control period (warm-up: imports, caches), one control
    period again (its wall time is the set-up: model loading, preferred configuration) and the
    whole duration. ``sim_s_per_wall_s`` is the whole run's rate, set-up included; ``steady_*``
    leave the set-up out. The limited law's runs add ``qp_share``, the share of periods that solved
    the QP; the avoiding law's run ``limited_share`` (the QP was solved or Pr's target was moved) and
    ``detour_share`` (Pr's target was moved).
    """
    section: dict[str, Any] = {}
    logs: dict[str, Any] = {}
    for name, (label, duration, run) in simulation_runs(settings).items():
        run(SETUP_RUN_S)
        _, setup = _timed(functools.partial(run, SETUP_RUN_S))
        log, wall = _timed(functools.partial(run, duration))
        steady = max(wall - setup, 1e-9) / duration
        section[name] = {
            "label": label,
            "backend": log.info.backends.plant if log.info.backends is not None else "closed form",
            "sim_s": duration,
            "wall_s": wall,
            "setup_wall_s": setup,
            "sim_s_per_wall_s": duration / wall,
            "steady_sim_s_per_wall_s": 1.0 / steady,
            "steady_wall_s_per_sim_s": steady,
            "control_steps": len(log) - 1,
        }
        if log.info.avoidance:  # the avoiding law: limited also when only Pr's target was moved
            section[name]["limited_share"] = float(np.mean(np.asarray(log["limited"], dtype=float)))
            section[name]["detour_share"] = float(np.mean(np.asarray(log["detour_m"]) > 0.0))
        elif "limited" in log.log:  # the limited law: the share of periods in which it solved the QP
            section[name]["qp_share"] = float(np.mean(np.asarray(log["limited"], dtype=float)))
        logs[name] = log
    return section, logs


# ------------------------------------------------------------------ latency
def _stats_us(ns: np.ndarray) -> dict[str, float]:
    us = ns / 1e3
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "mean_us": float(us.mean()),
        "min_us": float(us.min()),
    }


def time_law_and_floor(case: bench_cases.LawCase, warmup: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-call wall times [ns] of the law and of its floor, interleaved state by state."""
    law, floor = case.law, case.floor
    for k in range(warmup):
        i = k % len(case.law_args)
        law(*case.law_args[i])
        floor(*case.floor_args[i])
    n = len(case.law_args)
    t_law = np.empty(n)
    t_floor = np.empty(n)
    clock = time.perf_counter_ns
    for i in range(n):
        args, fargs = case.law_args[i], case.floor_args[i]
        t0 = clock()
        law(*args)
        t1 = clock()
        floor(*fargs)
        t2 = clock()
        t_law[i] = t1 - t0
        t_floor[i] = t2 - t1
    return t_law, t_floor


def time_stage(fn: Callable[..., Any], args: Sequence[tuple[Any, ...]], warmup: int) -> np.ndarray:
    """Per-call wall times [ns] of ``fn`` alone at each argument tuple of ``args``, after ``warmup`` calls."""
    for k in range(warmup):
        fn(*args[k % len(args)])
    out = np.empty(len(args))
    clock = time.perf_counter_ns
    for i, a in enumerate(args):
        t0 = clock()
        fn(*a)
        out[i] = clock() - t0
    return out


def _split(t_law: np.ndarray, flags: Sequence[bool], key: str) -> dict[str, Any]:
    """The statistics of the calls where ``flags`` holds (``key``) and of the others (``free``), None when
    there are none, with their number (``{key}_calls``) and share of the calls (``{key}_share``)."""
    mask = np.asarray(flags, dtype=bool)
    return {
        f"{key}_calls": int(mask.sum()),
        f"{key}_share": float(mask.mean()),
        key: _stats_us(t_law[mask]) if mask.any() else None,
        "free": _stats_us(t_law[~mask]) if not mask.all() else None,
    }


def latency_section(settings: Settings, logs: dict[str, Any]) -> dict[str, Any]:
    """Median and p99 latency of the laws and of their floors; latency / floor ratios.

    For a law with a ``qp_mask`` (the limited law) also ``qp`` and ``free``: the statistics of the calls
    that solved the QP and of those that returned u* unchanged (None when there are none), the
    number of QP calls and their share of the timed calls. For a law with a ``limited_mask`` (the avoiding
    law) the same as ``limited`` and ``free``, split by ``relaxation.limited`` (the QP was solved or Pr's
    target was moved), and in ``stages`` the statistics of each of its parts timed alone at the same states.
    """
    section: dict[str, Any] = {"calls": settings.latency_calls, "warmup_calls": settings.warmup_calls}
    cases = bench_cases.all_law_cases(logs, settings.latency_calls)
    for case in cases + velocity_bench.velocity_cases(logs, settings.latency_calls):
        t_law, t_floor = time_law_and_floor(case, settings.warmup_calls)
        law, floor = _stats_us(t_law), _stats_us(t_floor)
        entry: dict[str, Any] = {
            "label": case.label,
            "law": law,
            "floor": floor,
            "ratio_median": law["median_us"] / floor["median_us"],
            "ratio_p99": law["p99_us"] / floor["p99_us"],
        }
        if case.qp_mask is not None:
            entry.update(_split(t_law, case.qp_mask, "qp"))
        if case.limited_mask is not None:
            entry.update(_split(t_law, case.limited_mask, "limited"))
        if case.stages:
            entry["stages"] = {
                name: _stats_us(time_stage(fn, args, settings.warmup_calls)) for name, (fn, args) in case.stages.items()
            }
        entry.update(case.extra)
        section[case.name] = entry
    return section


# ------------------------------------------------------------------ subprocess wall time and peak RSS
_RSS_WRAPPER = (
    "import resource, subprocess, sys\n"
    "rc = subprocess.run(sys.argv[1:]).returncode\n"
    "print('BENCH_MAXRSS_KB', resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr)\n"
    "sys.exit(rc)\n"
)
_TIME_V = "/usr/bin/time"


@dataclass(frozen=True)
class Measured:
    """One command run in a subprocess."""

    wall_s: float
    peak_rss_mb: float
    method: str
    stdout: str


def measure_command(cmd: Sequence[str], *, cwd: str | None = None) -> Measured:
    """Run ``cmd``; wall time and peak resident memory of its process (``/usr/bin/time -v`` if present).

    Without GNU time, a small Python parent runs the command and reads
    ``getrusage(RUSAGE_CHILDREN)``, so only this one child is counted.
    """
    gnu_time = os.path.exists(_TIME_V) and os.access(_TIME_V, os.X_OK)
    if gnu_time:
        full = [_TIME_V, "-v", *cmd]
        pattern, method = r"Maximum resident set size \(kbytes\):\s*(\d+)", "/usr/bin/time -v"
    else:
        full = [sys.executable, "-c", _RSS_WRAPPER, *cmd]
        pattern, method = r"BENCH_MAXRSS_KB\s+(\d+)", "getrusage(RUSAGE_CHILDREN)"
    t0 = time.perf_counter()
    proc = subprocess.run(full, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(
            f"benchmark command failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"
        )
    found = re.search(pattern, proc.stderr)
    if found is None:
        raise RuntimeError(f"no peak memory reported for {' '.join(cmd)}:\n{proc.stderr[-2000:]}")
    return Measured(wall, int(found.group(1)) / 1024.0, method, proc.stdout)


def mobman_command() -> list[str]:
    """The ``mobman`` console script, or the same entry point through this interpreter."""
    exe = shutil.which("mobman")
    if exe is not None:
        return [exe]
    return [sys.executable, "-c", "import sys; from mobman.cli import main; sys.exit(main())"]


def reproduce_section() -> dict[str, Any]:
    """Wall time and peak RSS of ``mobman reproduce --out <tmp> --quiet`` (the whole main job, HTML included)."""
    base = mobman_command()
    help_text = subprocess.run([*base, "reproduce", "--help"], capture_output=True, text=True, check=True).stdout
    with tempfile.TemporaryDirectory(prefix="mobman-bench-") as out:
        cmd = [*base, "reproduce", "--out", out, "--quiet"]
        m = measure_command(cmd)
        files = sorted(p.name for p in Path(out).iterdir())
    return {
        "command": "mobman reproduce --out <tmpdir> --quiet",
        "wall_s": m.wall_s,
        "peak_rss_mb": m.peak_rss_mb,
        "memory_method": m.method,
        "html_export": "--no-html" in help_text,
        "files_written": len(files),
        "html_files": sum(f.endswith(".html") for f in files),
    }


# ------------------------------------------------------------------ memory of long runs
_MEMORY_CHILD = (
    "import json, sys\n"
    "from mobman.studies.scenarios import run_named\n"
    "r = run_named('paper', 'line', 'paper', duration_s=float(sys.argv[1]), log_every=int(sys.argv[2]))\n"
    "print(json.dumps({'samples': len(r), 'completed': bool(r.completed),\n"
    "                  'log_bytes': int(sum(a.nbytes for a in r.log.values()))}))\n"
)


def memory_section(settings: Settings) -> dict[str, Any]:
    """Peak RSS of paper-mode runs (the paper robot on the line path), one process each."""
    runs = []
    method = ""
    for duration, every in settings.memory_runs:
        m = measure_command([sys.executable, "-c", _MEMORY_CHILD, repr(duration), str(every)])
        info = json.loads(m.stdout.strip().splitlines()[-1])
        method = m.method
        runs.append(
            {
                "duration_s": duration,
                "log_every": every,
                "samples": info["samples"],
                "log_mb": info["log_bytes"] / 2**20,
                "peak_rss_mb": m.peak_rss_mb,
                "wall_s": m.wall_s,
            }
        )
    short, long_sparse = runs[0], runs[1]
    out: dict[str, Any] = {
        "memory_method": method,
        "runs": runs,
        "long_minus_short_sparse_log_mb": long_sparse["peak_rss_mb"] - short["peak_rss_mb"],
    }
    if len(runs) > 2:
        dense = runs[2]
        out["dense_minus_sparse_mb"] = dense["peak_rss_mb"] - long_sparse["peak_rss_mb"]
        out["dense_log_mb"] = dense["log_mb"]
    return out


# ------------------------------------------------------------------ report
def machine_info() -> dict[str, Any]:
    """Interpreter, library versions and CPU of this run."""
    import pinocchio

    info: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
    }
    try:
        import mujoco

        info["mujoco"] = mujoco.__version__
    except ImportError:
        info["mujoco"] = None
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8")
        found = re.search(r"model name\s*:\s*(.+)", text)
        info["cpu"] = found.group(1).strip() if found else platform.processor()
    except OSError:
        info["cpu"] = platform.processor()
    return info


def _load_average() -> list[float] | None:
    """1, 5 and 15 minute load averages (other processes competing for the CPUs), if the OS tells."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def _cell(stats: dict[str, float] | None, key: str, width: int) -> str:
    """One number of a statistics dict [us], or "-" when there is none."""
    return f"{stats[key]:>{width}.1f}" if stats else f"{'-':>{width}}"


def _format_avoiding(avoiding: dict[str, Any], w: int) -> list[str]:
    """The avoiding law's split by ``relaxation.limited`` and its distances' time alone [us]; ``w``: name width."""
    lines = [
        "  avoiding law, split by whether the QP was solved or Pr's target was moved (relaxation.limited; "
        "'QP', 'moved': calls of each kind among them):",
        f"  {'law':<{w}} {'lim share':>9} {'QP':>5} {'moved':>5} {'lim med':>8} {'lim p99':>8} {'free med':>9} "
        f"{'free p99':>9} {'distances med':>14} {'distances p99':>14}",
    ]
    for k, v in avoiding.items():
        dist = v.get("stages", {}).get("distances")
        lines.append(
            f"  {k:<{w}} {100 * v['limited_share']:>8.1f}% {v['qp_calls']:>5d} {v['detour_calls']:>5d} "
            f"{_cell(v['limited'], 'median_us', 8)} {_cell(v['limited'], 'p99_us', 8)} "
            f"{_cell(v['free'], 'median_us', 9)} {_cell(v['free'], 'p99_us', 9)} {_cell(dist, 'median_us', 14)} "
            f"{_cell(dist, 'p99_us', 14)}"
        )
    lines.append("  distances: law.distances.evaluate(q, S nu) alone at the same states")
    return lines


def format_latency(lat: dict[str, Any]) -> list[str]:
    """The latency table, the limited law's split by QP calls and the avoiding law's by limited calls."""
    cases = {k: v for k, v in lat.items() if isinstance(v, dict)}
    w = max([20, *(len(k) for k in cases)])  # the name column: 20 wide, wider for longer names
    lines = [f"Control-law latency, {lat['calls']} calls after {lat['warmup_calls']} warm-up [us]"]
    lines.append(
        f"  {'law':<{w}} {'median':>8} {'p99':>8} {'floor med':>10} {'floor p99':>10} {'ratio med':>10} "
        f"{'ratio p99':>10}"
    )
    for k, v in cases.items():
        lines.append(
            f"  {k:<{w}} {v['law']['median_us']:>8.1f} {v['law']['p99_us']:>8.1f} {v['floor']['median_us']:>10.1f} "
            f"{v['floor']['p99_us']:>10.1f} {v['ratio_median']:>10.2f} {v['ratio_p99']:>10.2f}"
        )
    lines += [f"    {k}: {v['label']}" for k, v in cases.items()]
    limited = {k: v for k, v in cases.items() if "qp_share" in v}
    if limited:
        lines.append("  limited law, split by whether the QP was solved (relaxation.limited):")
        lines.append(
            f"  {'law':<{w}} {'QP share':>9} {'QP calls':>9} {'QP med':>8} {'QP p99':>8} {'free med':>9} "
            f"{'free p99':>9}"
        )
        for k, v in limited.items():
            lines.append(
                f"  {k:<{w}} {100 * v['qp_share']:>8.1f}% {v['qp_calls']:>9d} {_cell(v['qp'], 'median_us', 8)} "
                f"{_cell(v['qp'], 'p99_us', 8)} {_cell(v['free'], 'median_us', 9)} {_cell(v['free'], 'p99_us', 9)}"
            )
    for suffix in ("", "_python"):  # what the hand's orientation costs over the same law without it
        oriented, plain = cases.get(f"tiago_oriented{suffix}"), cases.get(f"tiago_full{suffix}")
        if oriented is not None and plain is not None:
            ratio = oriented["law"]["median_us"] / plain["law"]["median_us"]
            lines.append(f"  tiago_oriented{suffix} / tiago_full{suffix} (median): {ratio:.2f}x")
    avoiding = {k: v for k, v in cases.items() if "limited_share" in v}
    if avoiding:
        lines += _format_avoiding(avoiding, w)
    lines.append(
        "  floor: crba, nonLinearEffects, forwardKinematics(q, v, 0), computeJointJacobians, "
        "updateFramePlacements, getFrameJacobian + getFrameClassicalAcceleration per output"
    )
    return lines


def format_report(report: dict[str, Any]) -> str:
    """The printed table."""
    lines: list[str] = []
    meta = report["meta"]
    lines.append(
        f"mobman benchmarks ({'quick' if meta['quick'] else 'full'} run) - Python {meta['machine']['python']}, "
        f"pinocchio {meta['machine']['pinocchio']}, numpy {meta['machine']['numpy']}, "
        f"mujoco {meta['machine']['mujoco']}, {meta['machine']['cpu_count']} CPU(s): {meta['machine']['cpu']}"
    )
    lines.append(
        f"load average (1, 5, 15 min) at start {meta.get('load_average_start')}, end {meta.get('load_average_end')}"
    )
    if "simulation" in report:
        lines += ["", "Simulation speed (1 kHz control, RK4 plant, full log)"]
        lines.append(
            f"  {'run':<42} {'backend':>11} {'sim s':>6} {'wall s':>7} {'setup s':>8} {'sim s/wall s':>13} "
            f"{'steady':>8}"
        )
        for v in report["simulation"].values():
            lines.append(
                f"  {v['label']:<42} {v.get('backend', ''):>11} {v['sim_s']:>6g} {v['wall_s']:>7.2f} "
                f"{v['setup_wall_s']:>8.2f} {v['sim_s_per_wall_s']:>13.2f} {v['steady_sim_s_per_wall_s']:>8.2f}"
                + (f"   QP in {100 * v['qp_share']:.1f}% of periods" if "qp_share" in v else "")
                + (
                    f"   QP or detour in {100 * v['limited_share']:.1f}% of periods, detour in "
                    f"{100 * v['detour_share']:.1f}%"
                    if "limited_share" in v
                    else ""
                )
            )
        lines.append("  (setup s: wall time of a one-period run; steady: sim s per wall s with the set-up left out)")
    if "latency" in report:
        lines += ["", *format_latency(report["latency"])]
    if "mujoco" in report:
        mj = report["mujoco"]
        lines += ["", "MuJoCo comparison (paper robot, 1 ms step)"]
        if mj["status"] != "ok":
            lines.append(f"  skipped: {mj['reason']}")
        else:
            lines.append(
                f"  MuJoCo {mj['mujoco_version']}, model by mobman.sim.mujoco.mjcf_model (settled "
                f"{mj['model']['settle_s']:g} s at reset), {mj['duration_s']:g} simulated s per run"
            )
            lines.append(
                f"  {'scenario':<11} {'plant':>7} {'MuJoCo Euler':>13} {'MuJoCo RK4':>11} {'MJ implicitfast':>16} "
                f"{'mobman RK4':>11} {'mobman/MJ Euler':>16} {'mobman/MJ RK4':>14}   [ms wall per simulated s]"
            )
            for name in ("constant", "torque_law"):
                s = mj[name]
                rows = [(s["mobman_backend"], "")]
                if s["mobman_backend"] != "python":
                    rows.append(("python", "python_"))
                for backend, key in rows:
                    lines.append(
                        f"  {name:<11} {backend:>7} {1e3 * s['mujoco_euler']['python_loop_wall_s_per_sim_s']:>13.1f} "
                        f"{1e3 * s['mujoco_rk4']['python_loop_wall_s_per_sim_s']:>11.1f} "
                        f"{1e3 * s['mujoco_implicitfast']['python_loop_wall_s_per_sim_s']:>16.1f} "
                        f"{1e3 * s[f'mobman_{key}plant_wall_s_per_sim_s']:>11.1f} "
                        f"{s[f'ratio_mobman_{key}plant_to_mujoco_euler']:>16.2f} "
                        f"{s[f'ratio_mobman_{key}plant_to_mujoco_rk4']:>14.2f}"
                    )
            c = mj["constant"]["mujoco_euler"]
            lines.append(
                f"  (constant torques, one mj_step(m, d, nstep) call: {1e3 * c['nstep_wall_s_per_sim_s']:.1f} ms "
                "per simulated s, no Python loop)"
            )
            lines.append("  the same runs through mobman.sim.mujoco.MujocoPlant (step, and state for the law) [ms]:")
            for name in ("constant", "torque_law"):
                s = mj[name]
                lines.append(
                    f"    {name:<11} Euler {1e3 * s['mujoco_euler']['plant_wall_s_per_sim_s']:.1f}, "
                    f"RK4 {1e3 * s['mujoco_rk4']['plant_wall_s_per_sim_s']:.1f}, "
                    f"implicitfast {1e3 * s['mujoco_implicitfast']['plant_wall_s_per_sim_s']:.1f}"
                )
            for name, ratio in mj["closed_loop_ratio"].items():
                lines.append(f"  mobman closed loop {name} / MuJoCo Euler + simple law: {ratio:.1f}x")
            lines.append("  MuJoCo wheel slip over the run (right, left) and gap to mobman's final P0 pose:")
            for name in ("constant", "torque_law"):
                sl, gap = mj[name]["mujoco_slip"], mj[name]["final_pose_gap"]
                lat_mm = ", ".join(f"{1e3 * x:.2f}" for x in sl["lateral_slip_m"])
                roll_mm = ", ".join(f"{1e3 * x:.2f}" for x in sl["rolling_slip_m"])
                travel = ", ".join(f"{x:.2f}" for x in sl["wheel_travel_m"])
                lines.append(
                    f"    {name:<11} lateral slip {lat_mm} mm (max {1e3 * max(sl['max_lateral_slip_speed_m_s']):.2f} "
                    f"mm/s), rolling slip {roll_mm} mm, wheel travel {travel} m; final P0 gap "
                    f"{1e3 * gap['position_m']:.1f} mm, {math.degrees(gap['heading_rad']):.3f} deg"
                )
            lines.append(f"  note: {mj['note']}")
    if "plants" in report:
        lines.append("")
        lines.extend(plants_bench.format_plants(report["plants"]))
    if "reproduce" in report:
        rp = report["reproduce"]
        lines += [
            "",
            f"Main job: {rp['command']}: {rp['wall_s']:.1f} s wall, peak RSS {rp['peak_rss_mb']:.0f} MB "
            f"({rp['files_written']} files, {rp['html_files']} HTML; memory by {rp['memory_method']})",
        ]
    if "memory" in report:
        mem = report["memory"]
        lines += ["", "Memory of paper-mode runs (paper robot, line path; one process each)"]
        lines.append(f"  {'sim s':>6} {'log_every':>9} {'samples':>8} {'log MB':>7} {'peak RSS MB':>12} {'wall s':>7}")
        for r in mem["runs"]:
            lines.append(
                f"  {r['duration_s']:>6g} {r['log_every']:>9d} {r['samples']:>8d} {r['log_mb']:>7.2f} "
                f"{r['peak_rss_mb']:>12.1f} {r['wall_s']:>7.1f}"
            )
        lines.append(
            f"  long - short run at the same log_every: {mem['long_minus_short_sparse_log_mb']:+.1f} MB"
            + (
                f"; dense - sparse log: {mem['dense_minus_sparse_mb']:+.1f} MB for a {mem['dense_log_mb']:.1f} MB log"
                if "dense_minus_sparse_mb" in mem
                else ""
            )
        )
    return "\n".join(lines)


def run(settings: Settings, sections: Sequence[str]) -> dict[str, Any]:
    """Run the chosen sections and return the report (the JSON document)."""
    report: dict[str, Any] = {
        "meta": {
            "quick": settings.quick,
            "settings": asdict(settings),
            "sections": list(sections),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "machine": machine_info(),
            "load_average_start": _load_average(),
        }
    }
    logs: dict[str, Any] = {}
    if "simulation" in sections or "latency" in sections:
        sim, logs = simulation_section(settings)
        if "simulation" in sections:
            report["simulation"] = sim
    if "latency" in sections:
        report["latency"] = latency_section(settings, logs)
    if "mujoco" in sections:
        sim = report.get("simulation", {})
        closed = {name: v["steady_wall_s_per_sim_s"] for name, v in sim.items() if not name.startswith("tiago")}
        report["mujoco"] = mujoco_bench.mujoco_section(settings.mujoco_duration_s, closed)
    if "plants" in sections:
        report["plants"] = plants_bench.plants_section(settings.mujoco_duration_s)
    if "reproduce" in sections:
        report["reproduce"] = reproduce_section()
    if "memory" in sections:
        report["memory"] = memory_section(settings)
    report["meta"]["load_average_end"] = _load_average()
    return report


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer calls and shorter runs (a smoke run)")
    parser.add_argument("--json", type=Path, help="write the report as JSON to this file")
    parser.add_argument(
        "--only", help=f"comma-separated sections to run, of {', '.join(SECTIONS)} (default: all)", default=""
    )
    args = parser.parse_args(argv)
    sections = [s.strip() for s in args.only.split(",") if s.strip()] or list(SECTIONS)
    unknown = sorted(set(sections) - set(SECTIONS))
    if unknown:
        parser.error(f"unknown section(s) {unknown}; choose from {', '.join(SECTIONS)}")
    report = run(QUICK if args.quick else FULL, sections)
    print(format_report(report))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        print(f"\nJSON report: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
