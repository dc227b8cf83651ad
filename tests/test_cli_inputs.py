"""Bad inputs on the command line's surfaces end in one line naming the cause, never a traceback or a silent run.

Each case runs ``mobman`` in this process (``mobman.cli.main``): an exception other than the one-line refusal would
fail the test with its traceback. The cases are those that once gave a traceback, a symptom instead of the cause, or
nothing at all: files that are not UTF-8 or not files, numbers beyond any float, obstacles beyond any site, runs
shorter than a period or longer than memory, options that have no effect in the chosen mode, a second run over the
first.
"""

from __future__ import annotations

import json

import pytest

from mobman.cli.app import build_parser, main

QUICK = ["--duration", "0.05", "--no-html", "--quiet"]


def _files(tmp_path):
    (tmp_path / "latin1.json").write_bytes(b"\xff\xfe{}")
    (tmp_path / "folder.json").mkdir()
    (tmp_path / "folder.urdf").mkdir()
    huge = '{"obstacles": [{"type": "cylinder", "center": [' + "9" * 400 + ', 0], "radius": 0.2, "height": 1}]}'
    (tmp_path / "huge.json").write_text(huge)
    far = {"obstacles": [{"type": "cylinder", "center": [1.5e308, 0.0], "radius": 0.2, "height": 1.0}]}
    (tmp_path / "far.json").write_text(json.dumps(far))
    (tmp_path / "a_file").write_text("")
    (tmp_path / "latin1.yaml").write_bytes(b"\xe9t\xe9: 1\n")
    (tmp_path / "sweep.json").write_bytes(b"\xff{}")
    (tmp_path / "cfg.json").write_text('{"duration_s": 0.2, "parameters": {"x_r": [0.5]}}')
    cylinder = {"obstacles": [{"type": "cylinder", "center": [-0.4, 0.59], "radius": 0.1, "height": 0.4}]}
    (tmp_path / "cylinder.json").write_text(json.dumps(cylinder))
    from mobman.description.urdf_generator import paper_robot_urdf

    (tmp_path / "robot.urdf").write_text(paper_robot_urdf())


CASES = [
    (["run", "--obstacles", "{tmp}/latin1.json", "--robot", "tiago", "--limits", "urdf"], "is not UTF-8 text"),
    (["run", "--obstacles", "{tmp}/folder.json", "--robot", "tiago", "--limits", "urdf"], "is a directory, not a file"),
    (["run", "--urdf", "{tmp}/folder.urdf"], "is a directory, not a file"),
    (["run", "--obstacles", "{tmp}/huge.json", "--robot", "tiago", "--limits", "urdf"], "integer of 400 digits"),
    (["run", "--obstacles", "{tmp}/far.json", "--robot", "tiago", "--limits", "urdf"], "beyond the 100000 m a world"),
    (["run", "--robot", "tiago", "--actuation", "velocity", "--base-profile", "{tmp}/latin1.yaml"], "not UTF-8 text"),
    (["run", "--out", "{tmp}/a_file"], "the output directory .*a_file is a file, not a directory"),
    (["run", "--out", "{tmp}/a_file/run"], "cannot create output directory"),
    (["run", "--robot", "tiago", "--odometry", "--localization-rate", "1e-320"],
     "--localization-rate .* Hz is below the slowest rate a run takes"),
    (["run", "--urdf", "{tmp}/robot.urdf", "--package-dir", "{tmp}/nowhere"],
     "--package-dir '.*nowhere' does not exist"),
    (["run", "--robot", "tiago", "--obstacles", "{tmp}/cylinder.json", "--clearance-margin", "-0.1"],
     "--clearance-margin must be >= 0, got -0.1"),
    (["sweep", "{tmp}/cfg.json", "--out", "{tmp}/sweep_w", "--workers", "0"], "--workers must be an integer >= 1"),
    (["run", "--duration", "1e-4", "--no-html", "--quiet"], "shorter than one control period"),
    (["run", "--duration", "1e9", "--no-html", "--quiet"], "more than the 4 GiB a log may take: shorten --duration"),
    (["run", "--rate", "1e9", "--duration", "1", "--no-html", "--quiet"], "lower --rate"),
    (["run", "--path", "online", "--seed", "-1"], "--seed must be an integer >= 0"),
    (["run", "--limits", "none", "--limit-handling", "clip"],
     "--limit-handling clip applies to a run with limits: give --limits urdf"),
    (["run", "--actuation-delay", "5000"], "shorten --actuation-delay or lengthen --duration"),
    (["run", "--localization-rate", "5"], "--localization-rate needs --odometry"),
    (["run", "--mode", "paper", "--coordination", "seed"], "--coordination applies to full mode only"),
    (["run", "--limits", "none", "--speed", "100", "--duration", "0.5", "--no-html", "--quiet"],
     "diverged at t = .* s: arm_joint1's position was .*run it under its limits \\(--limits urdf\\), lower --speed"),
    (["ros2", "sim", "--rate", "300", "--duration", "1"], "give a rate that divides 1000 Hz"),
    (["ros2", "sim", "--domain", "500", "--duration", "1"], "domain_id must be an integer 0 to 232"),
    (["sweep", "{tmp}/sweep.json", "--out", "{tmp}/sweep_out"], "is not UTF-8 text"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "cause"), CASES, ids=[" ".join(a[:3]) + f" ({c[:24]})" for a, c in CASES])
def test_a_bad_input_is_refused_in_one_line_naming_its_cause(args, cause, tmp_path, capsys):
    import re

    _files(tmp_path)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if argv[0] == "run" and "--out" not in argv:
        argv += ["--out", str(tmp_path / "out")]
    if argv[0] == "run" and "--duration" not in argv:
        argv += QUICK
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 1 and err[-1].startswith("mobman: error: "), err
    # a note on the kernels; a failed run's log, kept; the path the robot cannot follow, said before the run
    kept = ("mobman: note:", "partial log saved to ", "mobman: warning: paper robot: the path outruns the platform")
    assert not [line for line in err[:-1] if not line.startswith(kept)], err  # one line (with those before it)
    assert re.search(cause, err[-1]), err[-1]


def test_a_second_run_into_the_same_folder_is_refused_unless_it_may_overwrite(tmp_path, capsys):
    args = ["run", "--robot", "paper", "--path", "line", "--out", str(tmp_path), *QUICK]
    assert main(args) == 0
    saved = (tmp_path / "paper_line_full.npz").stat().st_mtime_ns
    assert main([*args, "--limits", "urdf"]) == 2  # other options, the same name: refused before any work
    assert "holds a run named paper_line_full already" in capsys.readouterr().err
    assert (tmp_path / "paper_line_full.npz").stat().st_mtime_ns == saved
    assert main([*args, "--overwrite"]) == 0


def test_a_sweep_table_that_is_a_directory_is_refused_naming_it(tmp_path, capsys):
    from mobman.errors import InputError
    from mobman.studies.sweep.table import read_table, table_mode

    (tmp_path / "results.csv").mkdir()
    for read in (read_table, table_mode):
        with pytest.raises(InputError, match="is a directory, not a file"):
            read(tmp_path / "results.csv")
    (tmp_path / "bytes.csv").write_bytes(b"\xff\xfe,\n")
    with pytest.raises(InputError, match="is not UTF-8 text"):
        read_table(tmp_path / "bytes.csv")


@pytest.mark.parametrize(
    ("args", "suggestion"),
    [
        (["run", "--path", "circel"], "did you mean 'circle'?"),
        (["run", "--robot", "tiagoo"], "did you mean 'tiago'?"),
        (["run", "--limits", "URDFs"], "did you mean 'urdf'?"),
        (["ros2", "control", "--path", "figure-8"], "did you mean 'figure8'?"),
    ],
)
def test_a_mistyped_choice_is_one_line_with_the_closest_one(args, suggestion, capsys):
    with pytest.raises(SystemExit) as stop:
        main(args)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mobman ") and suggestion in err[0], err


def test_choices_are_taken_in_any_case():
    args = build_parser().parse_args(["run", "--limits", "URDF", "--robot", "TIAGo", "--path", "Circle", "--out", "x"])
    assert (args.limits, args.robot, args.path) == ("urdf", "tiago", "circle")


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--mode", "paper", "--robot", "paper", "--orientation", "level"], "--orientation applies to --mode full"),
        (["--robot", "tiago", "--orientation", "path"], "--orientation path takes the orientations of a --path-file"),
        (
            ["--robot", "tiago", "--tool-axis", "0", "0", "1"],
            "a tool axis applies to an orientation 'level' or 'fixed'",
        ),
        (["--robot", "tiago", "--orientation", "level", "--tool-axis", "0", "0", "0"], "tool_axis must be a nonzero"),
    ],
)
def test_orientation_flags_that_do_not_combine_are_refused_in_one_line(tmp_path, capsys, flags, message):
    code = main(["run", "--path", "circle", "--duration", "0.1", "--out", str(tmp_path), "--no-html", *flags])
    assert code == 2
    assert message in capsys.readouterr().err
