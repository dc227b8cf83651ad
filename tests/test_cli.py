import json
import re
import subprocess
import sys

import pytest

from mobman.cli import main
from mobman.description.robots import PAPER_ROBOT_URDF, urdf_directory
from mobman.errors import MobmanError
from mobman.sim.record import RunInfo


def _record(path):
    """The run record the command line saved at ``path``."""
    return RunInfo.from_json(path.read_text(encoding="utf-8"), str(path))


def test_reproduce_writes_logs_figures_animations_and_a_summary(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--quiet"]) == 0
    for case in ("case_i", "case_ii"):
        for ext in ("npz", "json", "html"):
            assert (tmp_path / f"{case}.{ext}").stat().st_size > 0
    pngs = sorted(p.name for p in tmp_path.glob("fig*.png"))
    assert len(pngs) == 6 and pngs[0].startswith("fig3_")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary[0]["backward_motion_s"] > 0.5 and summary[1]["backward_motion_s"] == 0.0
    assert "P0 backward for" in capsys.readouterr().out


def test_run_writes_a_log_and_figures(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                "--robot",
                "paper",
                "--path",
                "line",
                "--duration",
                "1",
                "--out",
                str(tmp_path),
                "--no-html",
                "--quiet",
            ]
        )
        == 0
    )
    assert (tmp_path / "paper_line_full.npz").is_file()
    assert (tmp_path / "paper_line_full_tracking.png").is_file()
    assert "end effector RMS error" in capsys.readouterr().out


def test_inspect_prints_what_mobman_sees(capsys):
    assert main(["inspect", str(urdf_directory() / PAPER_ROBOT_URDF)]) == 0
    out = capsys.readouterr().out
    assert "wheel radius r = 0.15 m, half-track b = 0.75 m" in out
    assert "arm joints (2): arm_joint1, arm_joint2" in out


def test_errors_print_one_line_and_exit_with_code_2(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "mobman.cli", "inspect", str(tmp_path / "missing.urdf")], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"mobman: error: URDF file '{tmp_path / 'missing.urdf'}' does not exist"
    assert "Traceback" not in proc.stderr


def test_debug_shows_the_traceback(tmp_path):
    from mobman.errors import ModelError

    with pytest.raises(ModelError):
        main(["--debug", "inspect", str(tmp_path / "missing.urdf")])


def test_paper_mode_for_a_spatial_arm_is_refused_with_a_clear_message(tmp_path, capsys):
    code = main(
        [
            "run",
            "--robot",
            "tiago",
            "--path",
            "circle",
            "--mode",
            "paper",
            "--duration",
            "1",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    assert code == 2
    assert "paper mode needs the planar two-link arm" in capsys.readouterr().err


def test_a_failed_run_saves_its_partial_log(tmp_path, capsys):
    # 3 m/s is faster than Pr can follow with Kp = Kd = 4: the target leaves the arm's reach
    code = main(
        [
            "run",
            "--robot",
            "paper",
            "--path",
            "line",
            "--mode",
            "paper",
            "--speed",
            "3",
            "--duration",
            "3",
            "--out",
            str(tmp_path),
            "--quiet",
            "--no-html",
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "out of the arm's reach" in err and "partial log saved" in err
    assert (tmp_path / "paper_line_paper_partial.npz").stat().st_size > 0
    assert not (tmp_path / "paper_line_paper.npz").exists()


def test_native_status_names_compiler_headers_and_library(capsys, monkeypatch, tmp_path):
    import os

    from mobman.backends.native import library
    from mobman.errors import BuildError

    try:
        library.find_toolchain()
    except BuildError:
        if os.environ.get("MOBMAN_REQUIRE_NATIVE") == "1":
            raise
        pytest.skip("no C++ compiler and Python headers here (the status without one is tested below)")
    monkeypatch.setenv("MOBMAN_CACHE_DIR", str(tmp_path))  # an empty cache: nothing built there
    assert main(["native", "status"]) == 0
    out = capsys.readouterr().out
    assert "compiler:" in out
    assert "headers:" in out and "not built: run `mobman native build`" in out
    assert str(tmp_path) in out


def test_native_without_a_compiler_is_a_clear_error(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-c++"))
    assert main(["native", "build"]) == 2
    assert "does not run" in capsys.readouterr().err


def test_run_with_urdf_limits_records_them_and_the_relaxation(tmp_path, capsys):
    args = ["run", "--robot", "tiago", "--path", "step", "--duration", "1.5", "--limits", "urdf"]
    assert main([*args, "--out", str(tmp_path), "--no-html", "--quiet"]) == 0
    info = _record(tmp_path / "tiago_step_full.json")
    joints = info.limits.joints
    assert joints.joint_names[:2] == ("wheel_right_joint", "wheel_left_joint")
    assert joints.effort[:2] == (6.0, 6.0) and joints.lower[0] is None  # continuous wheels
    assert len(joints.upper) == len(joints.joint_names) == 10
    assert info.limit_handling == "qp" and info.coordination == "arm_leads"
    assert {"limited", "ee_relaxation_m_s2"} <= set(info.outcome.logged)
    out = capsys.readouterr().out
    assert "URDF limits: 0 violating samples" in out


def test_stress_writes_its_tables_and_the_coordination_figure(tmp_path, capsys):
    assert main(["stress", "--robot", "paper", "--duration", "0.5", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "stress_paper.json").read_text())
    assert len(rows) == 4 * 6 and {r["law"] for r in rows} >= {"seed, limited", "arm_leads, no limits"}
    assert (tmp_path / "coordination_paper.png").stat().st_size > 0
    assert "**circle at 0.3 m/s**" in capsys.readouterr().out


def test_version_and_a_plain_description(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.startswith("mobman ")
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "``" not in capsys.readouterr().out  # no reStructuredText in the help


@pytest.mark.parametrize(("flag", "value"), [("--fps", "0"), ("--duration", "-1"), ("--rate", "nan"), ("--speed", "0")])
def test_bad_run_options_are_refused_before_any_work(tmp_path, capsys, flag, value):
    out = tmp_path / "out"
    assert main(["run", "--robot", "paper", "--path", "line", "--out", str(out), flag, value]) == 2
    captured = capsys.readouterr()
    assert f"{flag} must be" in captured.err and "running" not in captured.out
    assert not out.exists()


def test_a_full_mode_run_says_which_backend_ran(tmp_path, capsys):
    args = ["run", "--robot", "paper", "--path", "line", "--duration", "0.2", "--out", str(tmp_path)]
    assert main([*args, "--no-html", "--quiet"]) == 0
    assert "backend: " in capsys.readouterr().out


def test_a_diverging_run_suggests_a_rate_and_that_rate_works(tmp_path, capsys):
    args = ["run", "--robot", "paper", "--path", "circle", "--duration", "3", "--no-html", "--quiet"]
    assert main([*args, "--rate", "7", "--out", str(tmp_path / "slow")]) == 2
    err = capsys.readouterr().err
    assert "the simulation diverged" in err and "control_rate_hz" not in err
    found = re.search(r"try --rate (\d+) or higher", err)
    assert found, err
    assert main([*args, "--rate", found.group(1), "--out", str(tmp_path / "fast")]) == 0
    assert (tmp_path / "fast" / "paper_circle_full.npz").is_file()


def _renamed_wheels(tmp_path):
    xml = (urdf_directory() / PAPER_ROBOT_URDF).read_text(encoding="utf-8")
    path = tmp_path / "renamed.urdf"
    path.write_text(xml.replace("wheel_right_joint", "drive_r").replace("wheel_left_joint", "drive_l"))
    return path


def test_run_urdf_names_the_flags_and_runs_with_them(tmp_path, capsys):
    path, out = _renamed_wheels(tmp_path), tmp_path / "out"
    args = ["run", "--urdf", str(path), "--path", "line", "--duration", "0.5", "--out", str(out), "--no-html"]
    assert main([*args, "--quiet"]) == 2
    captured = capsys.readouterr()
    assert "Pass --wheel-joints right left if they are named otherwise" in captured.err
    assert "wheel_joints=" not in captured.err and "running" not in captured.out and not out.exists()
    assert (
        main([*args, "--quiet", "--wheel-joints", "drive_r", "drive_l", "--arm-joints", "arm_joint1", "arm_joint2"])
        == 0
    )
    assert "running renamed on the line path" in capsys.readouterr().out
    info = _record(out / "renamed_line_full.json")
    assert info.outcome.completed and info.robot == "mobman_paper_robot" and info.mode == "full"


def test_run_urdf_refuses_mixed_robot_options(tmp_path, capsys):
    path = _renamed_wheels(tmp_path)
    assert main(["run", "--urdf", str(path), "--robot", "paper", "--out", str(tmp_path)]) == 2
    assert "give --robot or --urdf, not both" in capsys.readouterr().err
    assert main(["run", "--robot", "tiago", "--end-effector-frame", "arm_7_link", "--out", str(tmp_path)]) == 2
    assert "--end-effector-frame applies to --urdf only" in capsys.readouterr().err


def test_run_urdf_finds_missing_meshes_before_it_runs(tmp_path, capsys):
    """The stock TIAGo finds its meshes by itself (its package lies above the file); a copy outside the package does
    not, and is refused before the run with the flags that help."""
    from mobman.description.robots import example_robot_data_dir

    stock = example_robot_data_dir() / "tiago_description/robots/tiago.urdf"
    args = ["--duration", "0.2", "--no-html", "--quiet"]
    assert main(["run", "--urdf", str(stock), *args, "--out", str(tmp_path / "stock")]) == 0
    capsys.readouterr()
    out = tmp_path / "out"
    tiago = tmp_path / "tiago.urdf"
    tiago.write_text(stock.read_text(encoding="utf-8"), encoding="utf-8")
    assert main(["run", "--urdf", str(tiago), "--duration", "0.5", "--out", str(out), "--quiet"]) == 2
    captured = capsys.readouterr()
    assert "could not be found" in captured.err and "with --package-dir dir, or skip the animation" in captured.err
    assert "running" not in captured.out and not out.exists()


def test_inspect_of_the_stock_tiago_shows_torso_and_arm(capsys):
    from mobman.description.robots import TIAGO_ARM_JOINTS, example_robot_data_dir

    assert main(["inspect", "--urdf", str(example_robot_data_dir() / "tiago_description/robots/tiago.urdf")]) == 0
    out = capsys.readouterr().out
    assert f"arm joints ({len(TIAGO_ARM_JOINTS)}): {', '.join(TIAGO_ARM_JOINTS)}" in out
    assert "end effector frame: hand_grasping_frame" in out and "optical" not in out.split("locked")[0]
    # its package directory found above the file (no --package-dir), its meshes checked, its limits listed
    assert f"package directories: {example_robot_data_dir().parent.parent}\n" in out
    assert re.search(r"^meshes: \d+ visual shapes, all found$", out, flags=re.MULTILINE)
    assert "  torso_lift_joint: position [0, 0.35] m, velocity 0.07 m/s, effort 2000 N\n" in out
    assert "  arm_5_joint: position [-2.0944, 2.0944] rad, velocity 1.95 rad/s, effort 3 N m\n" in out


def test_inspect_shows_a_base_without_an_arm_and_meshes_it_cannot_find(tmp_path, capsys):
    from mobman.description.urdf_generator import paper_robot_urdf

    base = tmp_path / "base.urdf"
    base.write_text(paper_robot_urdf(with_arm=False), encoding="utf-8")
    assert main(["inspect", str(base)]) == 0
    out = capsys.readouterr().out
    assert "driving wheels: right=wheel_right_joint  left=wheel_left_joint" in out
    no_arm = "no arm: the robot has no arm: besides the wheels and casters it has no movable joint; pass --arm-joints"
    assert no_arm in out
    missing = tmp_path / "missing.urdf"
    missing.write_text(paper_robot_urdf().replace("<box ", '<mesh filename="package://nowhere/part.stl"/><box ', 1))
    assert main(["inspect", str(missing)]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^meshes: not all found \(.*nowhere/part\.stl.*\); give --package-dir, or run with --no-html$",
                     out, flags=re.MULTILINE), out  # fmt: skip


def test_inspect_refuses_two_arms_with_the_candidates_and_the_flags(tmp_path, capsys):
    xml = (urdf_directory() / PAPER_ROBOT_URDF).read_text(encoding="utf-8")
    arm = xml[xml.index('<link name="arm_link1">') : xml.index("</robot>")]
    second = arm.replace("arm_link", "second_link").replace("arm_joint", "second_joint")
    path = tmp_path / "two_arms.urdf"
    path.write_text(xml.replace("</robot>", second.replace("end_effector", "second_tip") + "</robot>"))
    assert main(["inspect", str(path)]) == 2
    err = capsys.readouterr().err
    assert "2 candidate arm chains" in err and "(1) tip 'end_effector_link' via arm_joint1, arm_joint2" in err
    assert "(2) tip 'second_tip_link' via second_joint1, second_joint2" in err
    assert "choose one with --arm-joints joint ... or --end-effector-frame link" in err
    assert main(["inspect", str(path), "--end-effector-frame", "second_tip_link"]) == 0
    assert "arm joints (2): second_joint1, second_joint2" in capsys.readouterr().out
    assert main(["inspect", str(path), "--urdf", str(path)]) == 2
    assert "give the URDF file once" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args",
    [
        ["interaction", "--duration", "-1"],
        ["faults", "--rate", "0"],
        ["stress", "--robot", "paper", "--duration", "nan"],
        ["reproduce", "--fps", "0"],
        ["run", "--urdf", "robot.urdf", "--wheel-radius", "-0.1"],
    ],
)
def test_bad_options_of_every_command_are_refused_before_any_work(tmp_path, capsys, args):
    out = tmp_path / "out"
    assert main([*args, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert f"{args[-2]} must be" in captured.err and captured.out == ""
    assert not out.exists()


def test_native_status_without_a_compiler_says_not_built(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-c++"))
    assert main(["native", "status"]) == 0
    out = capsys.readouterr().out
    assert "compiler: none" in out and "not built" in out


def test_run_on_mujoco_through_velocity_with_odometry(tmp_path, capsys):
    pytest.importorskip("mujoco")
    args = ["run", "--robot", "tiago", "--path", "circle", "--plant", "mujoco", "--actuation", "velocity",
            "--odometry", "--duration", "1", "--no-html", "--quiet", "--out", str(tmp_path)]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "MuJoCo plant" in out and "as the robot estimates it" in out and "wheel slip at P0" in out
    info = _record(tmp_path / "tiago_circle_full_mujoco.json")
    assert info.plant == "mujoco" and info.actuation.mode == "velocity" and info.sensing.odometry


@pytest.mark.parametrize(
    "args, message",
    [
        (["--localization-noise", "nan"], "localization_noise_m"),
        (["--localization-rate", "5"], "--localization-rate needs --odometry"),
        (["--actuation-delay", "-1"], "delay_periods"),
        (["--mode", "paper", "--odometry"], "apply to --mode full"),
    ],
)
def test_bad_sensing_and_actuation_flags_are_refused_before_any_work(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    assert main(["run", "--robot", "paper", "--path", "line", "--out", str(out), *args]) == 2
    captured = capsys.readouterr()
    assert message in captured.err and "running" not in captured.out and not out.exists()


def test_reproduce_sensing_flags_need_a_plant(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path / "never"), "--odometry"]) == 2
    assert "--plant" in capsys.readouterr().err


def test_a_missing_mujoco_is_said_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # "import mujoco" now raises ImportError
    out = tmp_path / "never"
    assert main(["run", "--robot", "paper", "--plant", "mujoco", "--out", str(out)]) == 2
    assert "pip install 'mobman[mujoco]'" in capsys.readouterr().err and not out.exists()


def test_a_near_singular_run_warns_in_one_line(tmp_path, capsys):
    """Pr 5 cm ahead of the axle: the CLI prints the warning as one line, without Python's source echo."""
    import warnings

    from mobman.cli.app import _show_warning
    from mobman.description.robots import paper_robot
    from mobman.paths import LinePath
    from mobman.sim.options import SimulationOptions
    from mobman.sim.simulation import simulate_full_mode

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = _show_warning
        simulate_full_mode(paper_robot(), LinePath((0.6, -0.5), 1.5708, 0.2), (0.05, -0.5),
                           preferred_arm_q=(0.0, -1.5708), options=SimulationOptions(duration_s=0.3))  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mobman: warning: the decoupling matrix Phi was near-singular")


def test_a_command_that_takes_the_kernels_says_when_they_are_missing(tmp_path, monkeypatch, capsys):
    from mobman.backends.native import library
    from mobman.cli.app import _takes_kernels, build_parser

    try:
        library.find_toolchain()
    except MobmanError:
        pytest.skip("no C++ toolchain: mobman cannot build the kernels here, so it has nothing to suggest")
    monkeypatch.setenv("MOBMAN_CACHE_DIR", str(tmp_path / "empty-cache"))
    args = ["run", "--robot", "paper", "--path", "circle", "--duration", "0.02", "--no-html", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    notes = [line for line in capsys.readouterr().err.splitlines() if line.startswith("mobman: note:")]
    assert len(notes) == 1 and "`mobman native build`" in notes[0] and library.KERNELS.duration in notes[0]
    parser = build_parser()
    assert not _takes_kernels(parser.parse_args(["run", "--mode", "paper", "--out", "x"]))
    assert not _takes_kernels(parser.parse_args(["reproduce", "--out", "x"]))  # the seed's cases: paper mode
    assert _takes_kernels(parser.parse_args(["reproduce", "--out", "x", "--plant", "exact"]))
    assert not _takes_kernels(parser.parse_args(["native", "status"]))


def test_run_through_tiagos_base_profile_reports_its_limiter(tmp_path, capsys):
    args = ["run", "--robot", "tiago", "--path", "circle", "--duration", "0.3", "--actuation", "velocity"]
    assert main([*args, "--base-profile", "tiago", "--out", str(tmp_path), "--quiet", "--no-html"]) == 0
    assert "its limiter changed 0 of 301 logged commands" in capsys.readouterr().out
    bad = tmp_path / "base.yaml"
    bad.write_text("linear:\n  x:\n    max_velocity: -1\n", encoding="utf-8")
    assert main([*args, "--base-profile", str(bad), "--out", str(tmp_path / "b"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "min_velocity 1.0 is above max_velocity -1.0" in err


def test_tiago_through_its_velocity_interface_takes_its_base_profile_by_default(tmp_path, capsys):
    args = ["run", "--robot", "tiago", "--path", "circle", "--duration", "0.2", "--actuation", "velocity", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "a"), "--no-html"]) == 0
    assert "base controller (TIAGo's base controller" in capsys.readouterr().out
    assert main([*args, "--base-profile", "none", "--out", str(tmp_path / "b"), "--no-html"]) == 0
    assert "base controller" not in capsys.readouterr().out


@pytest.mark.parametrize("signum", [2, 15], ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_run_keeps_its_partial_log_and_says_so_in_one_line(tmp_path, signum):
    """Ctrl-C (SIGINT) or SIGTERM during a 600 s run: exit code 130, the partial log saved, one line that says when
    the run stopped, and no traceback. The signal is sent once the run has logged its first samples (the progress
    bar on stderr)."""
    import signal
    import time

    from mobman.sim.results import SimulationResult

    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "mobman.cli", "run", "--robot", "paper", "--path", "line", "--duration", "600",
           "--rate", "200", "--no-html", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    assert proc.stderr is not None
    seen, started = "", time.monotonic()
    while "simulating" not in seen and time.monotonic() - started < 60:  # the run has begun
        seen += proc.stderr.read(1)
    time.sleep(0.5)
    proc.send_signal(signum)
    _, rest = proc.communicate(timeout=60)
    lines = [line for line in (seen + rest).replace("\r", "\n").splitlines() if line.startswith(("mobman", "partial"))]
    assert proc.returncode == 130, seen + rest
    assert "Traceback" not in rest
    assert re.fullmatch(r"mobman: interrupted at t = \d+\.\d{4} s", lines[-1])
    assert lines[-2] == f"partial log saved to {out / 'paper_line_full_partial.npz'}"
    partial = SimulationResult.load(out / "paper_line_full_partial.npz")
    assert 0 < partial.t[-1] < 600 and partial.info is not None and not partial.info.outcome.completed


def test_an_output_directory_that_cannot_be_written_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    """The write check (a probe file) fails: one line naming the directory, exit code 2, and no run (no log)."""
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "NamedTemporaryFile", refuse)
    out = tmp_path / "out"
    assert main(["run", "--robot", "paper", "--path", "line", "--duration", "0.05", "--out", str(out), "--quiet"]) == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last == f"mobman: error: cannot write to the output directory {out}: Permission denied"
    assert not any(out.iterdir())


@pytest.mark.parametrize("flag, value", [("--duration", "1e9"), ("--rate", "1e9")])
def test_a_run_whose_log_would_not_fit_is_refused_before_it_allocates(tmp_path, capsys, flag, value):
    """487 TiB or 25 GiB of log were once allocated; now the run is refused in one line, naming the flags."""
    args = ["run", "--robot", "tiago", "--path", "circle", flag, value, "--out", str(tmp_path), "--quiet"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert re.fullmatch(r"mobman: error: the log would need [0-9.e+]+ GiB \(\d+ samples of \d+ numbers\), more than "
                        r"the 4 GiB a log may take: shorten --duration, lower --rate or log every n-th period "
                        r"\(log_every\)", err), err  # fmt: skip


def test_strict_makes_a_lost_path_an_exit_code(tmp_path, capsys):
    """TIAGo's circle, under its URDF limits by default, tracks within micrometres: with a tolerance of 1e-7 m it has
    not delivered its task, the verdict says when, where and by how much, and --strict exits with 3; with the default
    0.05 m it has, and it exits with 0."""
    args = ["run", "--robot", "tiago", "--path", "circle", "--duration", "3", "--out", str(tmp_path), "--no-html",
            "--quiet", "--strict"]  # fmt: skip
    assert main([*args, "--tracking-tolerance", "1e-7"]) == 3
    out = capsys.readouterr().out
    assert re.search(r"^verdict: task NOT delivered: the end effector was off its path \(1e-07 m\) at t = 1\.500 s "
                     r"near \([-0-9., ]+\) m, out of tolerance for 1\.5 s, [0-9.e-]+ m off at worst "
                     r"\(t = [0-9.]+ s\)$", out, flags=re.MULTILINE), out  # fmt: skip
    assert main([*args, "--overwrite"]) == 0  # the same run's name: replaced, as asked
    delivered = "\nverdict: task delivered: the end effector within 0.05 m of its path after 1.5 s"
    assert delivered in capsys.readouterr().out


def test_full_mode_runs_under_the_urdf_limits_by_default_and_a_path_too_fast_is_said_before_and_after(tmp_path, capsys):
    """--speed 100 on the paper robot: warned before the run (its wheels drive at most 7.5 m/s); under the URDF's
    limits, now the default, the run completes (it diverged without them) and its verdict says the task was not
    delivered; --strict makes that exit code 3."""
    args = ["run", "--robot", "paper", "--path", "line", "--speed", "100", "--duration", "0.5", "--out", str(tmp_path),
            "--no-html", "--quiet"]  # fmt: skip
    assert main([*args, "--strict"]) == 3
    captured = capsys.readouterr()
    assert "mobman: warning: paper robot: the path outruns the platform: it moves at up to 100 m/s" in captured.err
    assert "and the platform, at most 7.5 m/s and 76.2 m/s^2 (its wheels at their velocity and effort limits)" in (
        captured.err
    )
    assert "\nURDF limits: " in captured.out  # enforced: not "(not enforced; ...)"
    assert re.search(r"^verdict: task NOT delivered: the end effector was off its path \(0\.05 m\) at t = 0\.250 s",
                     captured.out, flags=re.MULTILINE), captured.out  # fmt: skip


def test_an_interrupt_after_the_log_is_saved_says_the_log_is_whole(tmp_path, capsys, monkeypatch):
    import mobman.viz.figures

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(mobman.viz.figures, "plot_run_tracking", interrupted)
    args = ["run", "--robot", "paper", "--path", "line", "--duration", "0.05", "--out", str(tmp_path), "--quiet"]
    assert main(args) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        f"mobman: interrupted while writing the run's outputs; its log is whole in "
        f"{tmp_path / 'paper_line_full.npz'}, the figures and animation not written yet are missing"
    )
    assert (tmp_path / "paper_line_full.npz").is_file() and not (tmp_path / "paper_line_full.html").exists()
