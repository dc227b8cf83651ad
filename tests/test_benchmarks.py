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
    for case in ("paper_mode", "paper_full", "tiago_full", "tiago_limited", "tiago_avoiding"):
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


def test_avoiding_law_rows(quick_report: Report) -> None:
    """TIAGo's avoiding law (circle at 0.3 m/s, one cylinder): the quick run's states include calls where nothing
    binds, calls that moved Pr's target or solved the QP, and states with the cylinder within the rows' influence;
    the distances alone are timed; the limited law without obstacle rows is timed at the same states."""
    sim, lat = quick_report["simulation"], quick_report["latency"]
    calls = lat["calls"]
    assert sim["tiago_avoiding"]["label"].startswith("TIAGo, circle, avoiding law (")
    assert 0.0 < sim["tiago_avoiding"]["detour_share"] <= sim["tiago_avoiding"]["limited_share"] < 1.0
    cases = [c for c in ("tiago_avoiding", "tiago_avoiding_python") if c in lat]
    assert "tiago_avoiding" in cases
    for case in cases:
        entry = lat[case]
        assert 0 < entry["limited_calls"] < calls
        assert entry["limited_share"] == pytest.approx(entry["limited_calls"] / calls)
        assert 0 < entry["qp_calls"] <= entry["limited_calls"] and 0 < entry["detour_calls"] <= entry["limited_calls"]
        assert 0 < entry["obstacle_states"] < calls  # the run meets the cylinder
        for stats, where in (
            *((entry[part], part) for part in ("law", "floor", "limited", "free")),
            (entry["stages"]["distances"], "stages.distances"),
        ):
            for key in ("median_us", "p99_us", "mean_us", "min_us"):
                _positive(stats[key], f"latency.{case}.{where}.{key}")
        # the run's own law at its own states: the same relaxation.limited as the run's log
        if case == "tiago_avoiding":
            assert entry["limited_mask_log_mismatches"] == 0
        off = lat[case.replace("avoiding", "avoiding_off")]
        assert "stages" not in off and "limited_share" not in off and 0 <= off["qp_calls"] <= calls
        for key in ("median_us", "p99_us"):
            _positive(off["law"][key], f"latency.{case}_off.law.{key}")
        assert off["label"] != entry["label"]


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
        assert sim["tiago_avoiding"]["backend"] == "python" and "tiago_avoiding_python" not in lat
        return
    assert sim["tiago_full"]["backend"] == "native" and sim["tiago_full_python"]["backend"] == "python"
    assert sim["tiago_limited"]["backend"] == "native" and sim["tiago_limited_python"]["backend"] == "python"
    assert sim["tiago_avoiding"]["backend"] == "native"  # one run: its states serve both backends' laws
    for case in ("tiago_avoiding_python", "tiago_avoiding_off_python"):
        _positive(lat[case]["law"]["median_us"], f"latency.{case}")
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
    assert "mjcf_model" in mj["model"]["built_by"] and mj["model"]["options"]["joint_limits"] is False
    assert sorted(mj["model"]["contacts"]) == [f"support_{k}" for k in range(4)] + [
        "wheel_left_contact",
        "wheel_right_contact",
    ]
    for scenario in ("constant", "torque_law"):
        s = mj[scenario]
        for integrator in ("euler", "rk4", "implicitfast"):
            for key in ("python_loop_wall_s_per_sim_s", "plant_wall_s_per_sim_s"):
                _positive(s[f"mujoco_{integrator}"][key], f"mujoco.{scenario}.{integrator}.{key}")
        _positive(s["mobman_plant_wall_s_per_sim_s"], f"mujoco.{scenario}.mobman")
        _positive(s["ratio_mobman_plant_to_mujoco_euler"], f"mujoco.{scenario}.ratio")
        slip = s["mujoco_slip"]
        assert len(slip["lateral_slip_m"]) == 2
        for x in slip["lateral_slip_m"] + slip["rolling_slip_m"]:
            assert math.isfinite(x) and x >= 0
        for x in slip["wheel_travel_m"]:
            _positive(x, f"mujoco.{scenario}.wheel_travel_m")
        _positive(slip["base_sink_m"], f"mujoco.{scenario}.base_sink_m")  # soft contacts: P sinks below the floor
        assert slip["base_sink_m"] < 1e-3
        for x in s["final_pose_gap"].values():
            assert math.isfinite(x) and x >= 0
    _positive(mj["constant"]["mujoco_euler"]["nstep_wall_s_per_sim_s"], "mujoco.constant.euler.nstep")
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


def _mujoco_bench() -> Any:
    sys.path.insert(0, str(BENCH))
    try:
        import mujoco_bench
    finally:
        sys.path.remove(str(BENCH))
    return mujoco_bench


needs_mujoco = pytest.mark.skipif(not _mujoco_installed(), reason="mujoco is not installed (the bench extra)")


@needs_mujoco
def test_the_mujoco_benchmark_runs_mobmans_model_of_the_paper_robot() -> None:
    """The benchmark's MuJoCo model is mobman's generated one, with the integrator asked, no joint ranges,
    and the addresses it reads are the paper robot's wheel and arm joints; it starts settled at rest."""
    import mujoco
    import numpy as np

    from mobman.description.robots import paper_robot
    from mobman.sim.mujoco import MujocoOptions
    from mobman.sim.mujoco.mjcf import mjcf_text

    mb = _mujoco_bench()
    bench = mb.MujocoRobot("RK4")
    m = bench.model
    want, _ = mjcf_text(paper_robot(), MujocoOptions(timestep_s=1e-3, integrator="RK4", joint_limits=False))
    assert bench.plant.mujoco_model.xml == want
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and m.opt.timestep == mb.DT_S
    assert not m.jnt_limited.any()

    def joint_of(address: int, kind: str) -> str:
        adr = m.jnt_dofadr if kind == "dof" else m.jnt_qposadr
        return m.joint(int(np.flatnonzero(adr == address)[0])).name

    assert [joint_of(a, "dof") for a in bench.wheel_dof] == ["wheel_right_joint", "wheel_left_joint"]
    assert [m.joint(j).name for j in bench.wheel_joints] == ["wheel_right_joint", "wheel_left_joint"]
    assert [m.body(b).name for b in bench.wheel_bodies] == ["wheel_right_link", "wheel_left_link"]
    assert [joint_of(a, "qpos") for a in bench.arm_qpos] == ["arm_joint1", "arm_joint2"]
    assert [joint_of(a, "dof") for a in bench.arm_dof] == ["arm_joint1", "arm_joint2"]
    assert bench.wheel_radii_m == [0.15, 0.15]
    d = bench.settled()
    coords, nu = bench.plant.state()
    np.testing.assert_allclose(coords, bench.start, rtol=0, atol=1e-15)  # the heading comes from the quaternion
    np.testing.assert_array_equal(coords[bench.robot.arm_v_indices], mb.PREFERRED_ARM_Q)
    assert not nu.any() and not d.qvel.any() and d.time == 0.0
    assert -1e-3 < d.qpos[2] < 0.0  # settled: sunk into the soft floor, less than a millimetre


@needs_mujoco
@pytest.mark.parametrize("with_law", [False, True], ids=["constant", "torque_law"])
def test_the_timed_mujoco_loops_and_the_slip_replay_are_one_run(with_law: bool) -> None:
    """The raw mj_step loop, the MujocoPlant loop and the slip replay simulate the same run, bit for bit."""
    import numpy as np

    mb = _mujoco_bench()
    bench = mb.MujocoRobot("Euler")
    law = mb.SimpleLaw() if with_law else None
    n = 150
    finals = []
    for loop in (mb._raw_loop, mb._plant_loop):
        loop(bench, n, law)
        finals.append(np.concatenate([bench.plant.data.qpos, bench.plant.data.qvel]))
    assert np.abs(finals[0][-bench.model.nv :]).max() > 0.1  # it moved
    np.testing.assert_array_equal(finals[0], finals[1])
    slip = mb.mujoco_slip(bench, n * mb.DT_S, law)
    np.testing.assert_array_equal(np.concatenate([bench.plant.data.qpos, bench.plant.data.qvel]), finals[0])
    assert slip["final_pose"] == bench.pose()


@needs_mujoco
def test_the_wheel_slip_accounts_for_the_gap_between_travel_and_rolling() -> None:
    """Constant forward torques (the wheels never turn back): each wheel centre's travel differs from
    r times its rotation by at most the measured slip (plus the last step, which the slip's samples, taken
    at the start of each step, leave out), and the slip is a small part of the travel."""
    import numpy as np

    mb = _mujoco_bench()
    bench = mb.MujocoRobot("Euler")
    slip = mb.mujoco_slip(bench, 0.3, None)
    mm, d = bench.plant.mujoco_model, bench.plant.data
    r = np.array(bench.wheel_radii_m)
    rolled = r * d.qpos[mm.nu_qpos[:2]]  # the wheels start at angle 0
    travel = np.array(slip["wheel_travel_m"])
    slid = np.array(slip["rolling_slip_m"]) + np.array(slip["lateral_slip_m"])
    assert (rolled > 0.01).all()
    assert (np.abs(travel - rolled) <= slid + mb.DT_S * r * np.abs(d.qvel[mm.nu_dof[:2]]) + 1e-9).all()
    assert (slid < 0.05 * travel).all()
