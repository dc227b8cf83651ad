"""Fuzz of two command-line surfaces: ``mobman run`` flag combinations and output folders.

Each case runs ``mobman`` in this process (``mobman.cli.main``), so an exception other than the one-line refusal
fails the test with its traceback. A case ends in one of two ways: exit code 0 (the run is valid and its files are
written), or exit code 2 with the last line ``mobman: error: ...`` (or argparse's ``mobman run: error: ...``) and
nothing else on stderr but notes and warnings. The cases are drawn from a seeded generator (the same every run):
flags with valid and invalid values (negative, zero, NaN, inf, huge, text), two to five at a time; and output paths
of every kind a user may give.
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

from mobman.cli.app import main

#: Short paper-robot runs: the cheapest that still build, run and write everything (about 0.3 s each).
BASE = ["run", "--robot", "paper", "--duration", "0.02", "--rate", "500", "--no-html", "--quiet"]

_NUMBERS = ["0", "-1", "1e-9", "0.5", "3", "1e300", "nan", "inf", "-inf", "x", ""]
FLAGS: dict[str, list[str] | None] = {  # flag -> the values drawn (None: a switch)
    "--path": ["line", "circle", "figure8", "online", "step", "circel", ""],
    "--mode": ["paper", "full", "Full"],
    "--speed": _NUMBERS,
    "--seed": ["0", "3", "-1", "1.5", "99999999999999999999"],
    "--limits": ["none", "urdf", "URDF"],
    "--limit-handling": ["qp", "clip", "soft"],
    "--compensation": ["full", "none", "gravity", "partial"],
    "--coordination": ["arm_leads", "seed", "free"],
    "--plant": ["exact", "mujoco", "gazebo"],
    "--actuation": ["torque", "velocity", "effort"],
    "--actuation-delay": ["0", "1", "-1", "5000", "0.5"],
    "--command-rate": _NUMBERS,
    "--odometry": None,
    "--localization-rate": _NUMBERS,
    "--localization-noise": _NUMBERS,
    "--wheel-encoder-resolution": _NUMBERS,
    "--tracking-tolerance": _NUMBERS,
    "--clearance-margin": _NUMBERS,
    "--no-avoidance": None,
    "--strict": None,
    "--fps": _NUMBERS,
}


def _flag_cases(count: int, seed: int) -> list[list[str]]:
    rng = random.Random(seed)
    cases = []
    for _ in range(count):
        argv: list[str] = []
        for flag in rng.sample(sorted(FLAGS), rng.randint(2, 5)):
            values = FLAGS[flag]
            argv += [flag] if values is None else [flag, rng.choice(values)]
        cases.append(argv)
    return cases


def _main(argv: list[str]) -> int:
    """``mobman.cli.main``'s exit code; argparse's refusals exit (code 2) after their usage and one line."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def _check_one_line(code: int, err: str) -> None:
    lines = [line for line in err.strip().splitlines() if line.strip()]
    if code == 0:
        return
    assert code == 2, (code, lines)
    assert lines and lines[-1].startswith(("mobman: error: ", "mobman run: error: ")), lines
    kept = ("mobman: note:", "mobman: warning:", "partial log saved to ", "usage:", " ", "\t")
    assert not [line for line in lines[:-1] if not line.startswith(kept)], lines


FLAG_CASES = _flag_cases(40, seed=30)


@pytest.mark.parametrize("extra", FLAG_CASES, ids=[" ".join(c) for c in FLAG_CASES])
def test_a_flag_combination_runs_or_is_refused_in_one_line(extra, tmp_path, capsys):
    code = _main([*BASE, *extra, "--out", str(tmp_path / "out")])
    _check_one_line(code, capsys.readouterr().err)
    if code == 0:
        assert list((tmp_path / "out").glob("*.npz")), "a run that succeeded wrote no log"


def _folders(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere" / "deeper")
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "paper_circle_full.npz").write_text("not a log")
    return {
        "new": str(tmp_path / "new"),
        "nested new": str(tmp_path / "a" / "b" / "c"),
        "spaces and unicode": str(tmp_path / "runs été 1"),
        "a file": str(tmp_path / "a_file"),
        "under a file": str(tmp_path / "a_file" / "run"),
        "a name of 300 characters": str(tmp_path / ("n" * 300)),
        "empty": "",
        "a symlink loop": str(tmp_path / "loop"),
        "a dangling symlink": str(tmp_path / "dangling"),
        "a run of the same name there": str(tmp_path / "taken"),
        "/dev/null": "/dev/null",
        "/proc": "/proc/mobman",
        "a trailing slash": str(tmp_path / "slash") + os.sep,
    }


FOLDERS = (
    "new", "nested new", "spaces and unicode", "a file", "under a file", "a name of 300 characters", "empty",
    "a symlink loop", "a dangling symlink", "a run of the same name there", "/dev/null", "/proc", "a trailing slash",
)  # fmt: skip
WRITABLE = {"new", "nested new", "spaces and unicode", "a trailing slash"}


@pytest.mark.parametrize("kind", FOLDERS)
def test_an_output_folder_is_written_or_refused_in_one_line(kind, tmp_path, capsys):
    """Every kind of --out: written where it can be (the log and its record there), else one line; never a
    traceback, and a refused folder holds nothing new."""
    out = _folders(tmp_path)[kind]
    code = _main([*BASE, "--out", out])
    _check_one_line(code, capsys.readouterr().err)
    if kind in WRITABLE:
        assert code == 0 and (Path(out) / "paper_circle_full.npz").is_file()
    else:
        assert code == 2
    if kind == "a run of the same name there":
        assert (tmp_path / "taken" / "paper_circle_full.npz").read_text() == "not a log"
