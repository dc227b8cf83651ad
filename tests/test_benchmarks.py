"""Smoke test of the benchmark harness: ``benchmarks/run.py --quick`` runs and reports every section.

No timing is compared with a threshold: the numbers only have to be positive and finite.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
Report = dict[str, Any]


def _positive(value: object, where: str) -> None:
    assert isinstance(value, (int, float)) and not isinstance(value, bool), f"{where}: {value!r} is not a number"
    assert math.isfinite(value) and value > 0, f"{where}: {value!r} is not positive and finite"


def _mujoco_installed() -> bool:
    return importlib.util.find_spec("mujoco") is not None


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory: pytest.TempPathFactory) -> Report:
    out = tmp_path_factory.mktemp("bench") / "quick.json"
    proc = subprocess.run(
        [sys.executable, str(BENCH / "run.py"), "--quick", "--json", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "Control-law latency" in proc.stdout
    report: Report = json.loads(out.read_text(encoding="utf-8"))
    return report


def test_quick_run_reports_every_section(quick_report: Report) -> None:
    for section in ("meta", "simulation", "latency", "mujoco", "reproduce", "memory"):
        assert section in quick_report, f"section {section} missing"
    assert quick_report["meta"]["quick"] is True


def test_simulation_and_latency_numbers(quick_report: Report) -> None:
    for case in ("paper_mode", "paper_full", "tiago_full", "tiago_limited"):
        sim = quick_report["simulation"][case]
        for key in ("sim_s", "wall_s", "sim_s_per_wall_s", "steady_sim_s_per_wall_s", "steady_wall_s_per_sim_s"):
            _positive(sim[key], f"simulation.{case}.{key}")
        lat = quick_report["latency"][case]
        for part in ("law", "floor"):
            for key in ("median_us", "p99_us", "mean_us", "min_us"):
                _positive(lat[part][key], f"latency.{case}.{part}.{key}")
        _positive(lat["ratio_median"], f"latency.{case}.ratio_median")
        _positive(lat["ratio_p99"], f"latency.{case}.ratio_p99")


def test_limited_law_rows(quick_report: Report) -> None:
    """TIAGo's limited law (figure8 at 1 m/s, URDF limits): the quick run's states include calls that solve
    the QP and calls that return u* unchanged, both timed; the states replay the run's ``limited`` column."""
    sim, lat = quick_report["simulation"], quick_report["latency"]
    cases = [c for c in ("tiago_limited", "tiago_limited_python") if c in lat]
    assert "tiago_limited" in cases and set(cases) <= set(sim)
    for case in cases:
        assert sim[case]["label"].startswith("TIAGo, figure8 1 m/s, limited law (")
        assert 0.0 < sim[case]["qp_share"] < 1.0, f"simulation.{case}.qp_share"
        entry = lat[case]
        assert 0.0 < entry["qp_share"] < 1.0 and 0 < entry["qp_calls"] < quick_report["latency"]["calls"]
        assert entry["qp_share"] == pytest.approx(entry["qp_calls"] / quick_report["latency"]["calls"])
        for part in ("law", "floor", "qp", "free"):
            for key in ("median_us", "p99_us", "mean_us", "min_us"):
                _positive(entry[part][key], f"latency.{case}.{part}.{key}")
        # the run's own law at its own states: the same QP decisions (the other backend may round a row at its
        # bound the other way, 0 of 10001 states here)
        if case == "tiago_limited":
            assert entry["qp_mask_log_mismatches"] == 0
    assert lat["tiago_limited"]["label"] != lat["tiago_full"]["label"]  # the unconstrained rows stay


def test_both_backends_are_reported_when_the_kernels_are_built(quick_report: Report) -> None:
    from mobman.backends.native import library
    from mobman.errors import BuildError

    sim, lat = quick_report["simulation"], quick_report["latency"]
    assert sim["paper_mode"]["backend"] == "closed form"
    try:
        library.load()
    except BuildError:  # not built: only the Python backend is timed
        assert sim["tiago_full"]["backend"] == "python" and "tiago_full_python" not in sim
        assert sim["tiago_limited"]["backend"] == "python" and "tiago_limited_python" not in sim
        return
    assert sim["tiago_full"]["backend"] == "native" and sim["tiago_full_python"]["backend"] == "python"
    assert sim["tiago_limited"]["backend"] == "native" and sim["tiago_limited_python"]["backend"] == "python"
    for case in ("paper_full_python", "tiago_full_python", "tiago_limited_python"):
        _positive(sim[case]["sim_s_per_wall_s"], f"simulation.{case}")
        _positive(lat[case]["law"]["median_us"], f"latency.{case}")


def test_mujoco_section_ran_or_says_why_not(quick_report: Report) -> None:
    mj = quick_report["mujoco"]
    if mj["status"] == "skipped":
        assert not _mujoco_installed()
        assert "mujoco" in mj["reason"]
        return
    assert mj["status"] == "ok"
    assert "soft" in mj["note"] and "exact rolling constraints" in mj["note"]
    for scenario in ("constant", "torque_law"):
        s = mj[scenario]
        _positive(s["mujoco_euler"]["python_loop_wall_s_per_sim_s"], f"mujoco.{scenario}.euler")
        _positive(s["mujoco_rk4"]["python_loop_wall_s_per_sim_s"], f"mujoco.{scenario}.rk4")
        _positive(s["mobman_plant_wall_s_per_sim_s"], f"mujoco.{scenario}.mobman")
        _positive(s["ratio_mobman_plant_to_mujoco_euler"], f"mujoco.{scenario}.ratio")
        slip = s["mujoco_slip"]
        assert len(slip["lateral_slip_m"]) == 2
        for x in slip["lateral_slip_m"] + slip["rolling_slip_m"]:
            assert math.isfinite(x) and x >= 0
        for x in slip["wheel_travel_m"]:
            _positive(x, f"mujoco.{scenario}.wheel_travel_m")
    for name, ratio in mj["closed_loop_ratio"].items():
        _positive(ratio, f"mujoco.closed_loop_ratio.{name}")


def test_main_job_and_memory_numbers(quick_report: Report) -> None:
    rp = quick_report["reproduce"]
    _positive(rp["wall_s"], "reproduce.wall_s")
    _positive(rp["peak_rss_mb"], "reproduce.peak_rss_mb")
    _positive(rp["files_written"], "reproduce.files_written")
    runs = quick_report["memory"]["runs"]
    assert len(runs) == 3
    for r in runs:
        _positive(r["peak_rss_mb"], "memory.peak_rss_mb")
        _positive(r["wall_s"], "memory.wall_s")
        _positive(r["samples"], "memory.samples")
    assert runs[2]["samples"] > runs[1]["samples"]  # the dense log keeps more samples of the same run


@pytest.mark.skipif(not _mujoco_installed(), reason="mujoco is not installed (the bench extra)")
def test_mujoco_model_matches_mobman() -> None:
    """The generated MJCF has mobman's mass, mass centre, end-effector position and planar mass matrix."""
    import mujoco
    import numpy as np
    import pinocchio as pin

    sys.path.insert(0, str(BENCH))
    try:
        from mujoco_model import ARM_JOINTS, BASE_BODY, WHEEL_JOINTS, paper_robot_mjcf
    finally:
        sys.path.remove(str(BENCH))
    from mobman.description.robots import paper_robot

    arm_q = np.array([0.4, -1.2])
    m = mujoco.MjModel.from_xml_string(paper_robot_mjcf())
    d = mujoco.MjData(m)
    d.qpos[[m.jnt_qposadr[m.joint(j).id] for j in ARM_JOINTS]] = arm_q
    mujoco.mj_forward(m, d)
    robot = paper_robot()
    data = robot.create_data()
    q = robot.configuration(robot.neutral_coordinates(arm=arm_q))
    base = m.body(BASE_BODY).id
    assert m.body_subtreemass[base] == pytest.approx(pin.computeTotalMass(robot.model), rel=1e-12)
    np.testing.assert_allclose(d.subtree_com[base], pin.centerOfMass(robot.model, data, q), atol=1e-12)
    pin.framesForwardKinematics(robot.model, data, q)
    np.testing.assert_allclose(
        d.site("end_effector").xpos, data.oMf[robot.end_effector_frame_id].translation, atol=1e-12
    )
    # planar mass matrix: MuJoCo's free joint (x, y, yaw) and hinges against Pinocchio's planar root and joints
    full = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, full)  # mujoco >= 4
    except TypeError:
        mujoco.mj_fullM(m, full, d.qM)  # mujoco 3
    mj_idx = [0, 1, 5] + [m.jnt_dofadr[m.joint(j).id] for j in WHEEL_JOINTS + ARM_JOINTS]
    pin_idx = [0, 1, 2] + [robot.model.joints[robot.model.getJointId(j)].idx_v for j in WHEEL_JOINTS + ARM_JOINTS]
    m_pin = pin.crba(robot.model, data, q)
    m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
    np.testing.assert_allclose(full[np.ix_(mj_idx, mj_idx)], m_pin[np.ix_(pin_idx, pin_idx)], atol=1e-12)
