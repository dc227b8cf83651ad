"""The controller under faults stays stable within documented bounds (docs/robustness.md)."""

import numpy as np
import pytest

from mobman.errors import MobmanError
from mobman.sim.faults import Faults
from mobman.sim.metrics import format_value, summarize
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import SimulationOptions, simulate_full_mode
from mobman.studies.robustness import FAULT_CASES, fault_study, fault_table
from mobman.studies.scenarios import named_path, run_named, whole_body_setup

# Documented bounds after the 2 s transient, circle of radius 1 m at 0.3 m/s, 10 s at 1 kHz.
BOUNDS_EE_RMS_M = {
    "nominal": 1e-6,
    "sensor noise": 1e-4,
    "torque saturation": 1e-3,
    "5 kg payload": 0.05,
    "wheel radius -5 %": 0.01,
    "wheel radius +5 %": 0.01,
}


@pytest.fixture(scope="module")
def study():
    return {row.case: row for row in fault_study("tiago", "circle")}


@pytest.mark.parametrize("case", list(FAULT_CASES))
def test_every_fault_case_completes_within_its_bound(study, case):
    row = study[case]
    assert row.failed_at_s is None
    assert np.isfinite(row.ee_rms_m) and row.ee_rms_m < BOUNDS_EE_RMS_M[case]


def test_faults_degrade_tracking_compared_with_the_nominal_run(study):
    nominal = study["nominal"].ee_rms_m
    for case in ("sensor noise", "5 kg payload", "wheel radius -5 %"):
        assert study[case].ee_rms_m > 10 * nominal


def test_saturation_keeps_torques_at_the_effort_limits():
    """With the seed's coordination the wheels carry the end effector and ask more than their 6 N m."""
    setup = whole_body_setup("tiago")
    res = simulate_full_mode(
        setup.robot,
        named_path("circle", setup.start_point()),
        setup.preferred.reference_point_m,
        preferred_arm_q=setup.preferred.arm_q,
        coordination="seed",
        faults=Faults(torque_saturation=True),
        options=SimulationOptions(duration_s=1.0),
    )
    assert np.abs(res["tau"][:, :2]).max() <= 6.0 + 1e-12
    assert np.isclose(np.abs(res["tau"][:, :2]).max(), 6.0)  # the wheel limit of 6 N m is reached


def test_noisy_runs_are_bitwise_reproducible():
    setup = whole_body_setup("paper")
    runs = [
        simulate_full_mode(
            setup.robot,
            named_path("online", setup.start_point(), seed=5),
            setup.preferred.reference_point_m,
            preferred_arm_q=setup.preferred.arm_q,
            faults=Faults(coordinate_noise=1e-4, rate_noise=1e-3, seed=9),
            options=SimulationOptions(duration_s=0.5),
        )
        for _ in range(2)
    ]
    for key in runs[0].log:
        assert np.array_equal(runs[0][key], runs[1][key]), key


def _urdf_joint_types(robot):
    """Joint name -> type, read from the robot's URDF text (independently of Pinocchio's joint models)."""
    import xml.etree.ElementTree as ET

    return {j.get("name"): j.get("type") for j in ET.fromstring(robot.urdf_xml).findall("joint")}  # not <transmission>


@pytest.mark.parametrize("name", ["paper", "tiago"])
def test_actuated_units_follow_the_urdf_joint_types(name):
    robot = whole_body_setup(name).robot
    types = _urdf_joint_types(robot)
    joints = (robot.drive.right_joint, robot.drive.left_joint, *robot.arm_joint_names)
    expected = tuple("N" if types[j] == "prismatic" else "N m" for j in joints)
    assert robot.actuated_units() == expected
    assert ("N" in expected) == (name == "tiago")  # TIAGo's torso lift is prismatic, the paper arm is not


def test_summaries_report_torques_in_n_m_and_forces_in_n(tmp_path):
    res = run_named("tiago", "circle", "full", duration_s=0.3)
    types = _urdf_joint_types(res.robot)
    prismatic = [i for i, j in enumerate(res.robot.arm_joint_names) if types[j] == "prismatic"]
    tau = np.abs(res["tau"])
    force_cols = [2 + i for i in prismatic]
    torque_cols = [i for i in range(tau.shape[1]) if i not in force_cols]
    s = summarize(res, settle_time_s=0.1)
    assert s.peak_force_n == tau[:, force_cols].max() and s.peak_torque_nm == tau[:, torque_cols].max()
    assert f"peak torque {s.peak_torque_nm:.1f} N m, peak force {s.peak_force_n:.1f} N" in s.line()
    paper = summarize(run_named("paper", "circle", "paper", duration_s=0.3), settle_time_s=0.1)
    assert paper.peak_force_n is None and "peak force" not in paper.line() and "N m" in paper.line()
    loaded = SimulationResult.load(res.save(tmp_path, "tiago").npz)  # its robot is rebuilt: the units are known
    assert summarize(loaded, settle_time_s=0.1).peak_force_n == s.peak_force_n
    bare = SimulationResult(log=dict(res.log), info=res.info)  # a log saved without its robot: the units are unknown
    with pytest.raises(MobmanError, match="units"):
        summarize(SimulationResult.load(bare.save(tmp_path, "bare").npz))
    assert summarize(bare, settle_time_s=0.1, units=res.robot.actuated_units()).peak_force_n == s.peak_force_n


def test_the_fault_table_gives_each_peak_effort_its_unit(study):
    table = fault_table(list(study.values()))
    header = table.splitlines()[0]
    assert "peak torque [N m]" in header and "peak force [N]" in header
    nominal = next(line for line in table.splitlines() if line.startswith("| nominal |"))
    assert f"| {format_value(study['nominal'].peak_force_n)} |" in nominal
    paper = fault_table(fault_study("paper", "circle", cases={"nominal": Faults()}, duration_s=0.2))
    assert "peak torque [N m]" in paper and "peak force" not in paper
