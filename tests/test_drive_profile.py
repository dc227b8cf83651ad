"""The drive profiles (mobman.description.drive_profile): read, checked, on the robot, in MuJoCo's joints and runs."""

import dataclasses

import numpy as np
import pytest

from mobman.description.drive_profile import (
    DriveProfile,
    JointDrive,
    drive_profile_from_data,
    load_drive_profile,
    tiago_drive_profile,
)
from mobman.errors import InputError
from mobman.sim.actuation import ActuationOptions
from mobman.sim.mujoco import MujocoOptions
from mobman.studies.scenarios import named_spec


def test_tiagos_profile_takes_friction_from_its_urdf_and_armature_from_the_file(tiago):
    profile = tiago_drive_profile()
    a = profile.arrays(tiago)
    names = tiago.nu_joint_names
    assert names[3:] == tuple(f"arm_{i}_joint" for i in range(1, 8))
    np.testing.assert_array_equal(a.armature, [0.02, 0.02, 10.0, 0.1, 0.1, 0.05, 0.05, 0.01, 0.01, 0.01])
    # TIAGo's URDF <dynamics>: arm joints damping 1.0, friction 1.0; torso damping 1000; wheels none
    np.testing.assert_array_equal(a.damping, [0.0, 0.0, 1000.0] + [1.0] * 7)
    np.testing.assert_array_equal(a.friction, [0.0, 0.0, 0.0] + [1.0] * 7)
    assert (profile.bandwidth_rad_s, profile.damping_ratio) == (40.0, 1.0)
    assert "tiago_drives.yaml" in profile.source


def test_given_values_replace_the_urdfs_and_scaling_changes_the_armature_only(tiago):
    profile = DriveProfile((("arm_1_joint", JointDrive(armature=0.2, damping=0.0, friction=0.5)),))
    a = profile.arrays(tiago)
    i = tiago.nu_joint_names.index("arm_1_joint")
    assert (a.armature[i], a.damping[i], a.friction[i]) == (0.2, 0.0, 0.5)
    assert a.armature[i + 1] == 0.0 and a.friction[i + 1] == 1.0  # not named: the URDF's friction, no armature
    scaled = profile.scaled(3.0).arrays(tiago)
    assert scaled.armature[i] == pytest.approx(0.6, rel=1e-15) and scaled.friction[i] == 0.5


def test_the_profile_round_trips_through_its_data(tiago):
    profile = tiago_drive_profile()
    again = drive_profile_from_data(profile.as_data())
    assert again == profile
    plain = drive_profile_from_data({"drives": profile.as_data()["drives"]}, "file.yaml")
    assert plain.source == "file.yaml" and plain.joints == profile.joints


@pytest.mark.parametrize(
    "data, message",
    [
        ({"drive": {}}, "one key, drives"),
        ({"drives": {"joint": {}}}, r"unknown key drives\.joint "),
        ({"drives": {"velocity_loop": {"bandwidth": 40}}}, r"unknown key drives\.velocity_loop\.bandwidth "),
        ({"drives": {"velocity_loop": {"bandwidth_rad_s": 0}}}, "bandwidth_rad_s must be > 0"),
        ({"drives": {"joints": {"arm_1_joint": {"inertia": 1}}}}, r"drives\.joints\.arm_1_joint\.inertia"),
        ({"drives": {"joints": {"arm_1_joint": {"armature": -1}}}}, r"arm_1_joint: armature must be .* >= 0"),
        ({"drives": {"joints": {"arm_1_joint": {"friction": "1"}}}}, r"friction must be a finite number"),
        ({"drives": {"joints": {"arm_1_joint": 0.1}}}, r"drives\.joints\.arm_1_joint must be a mapping"),
    ],
)
def test_a_bad_profile_is_refused_naming_the_key(data, message):
    with pytest.raises(InputError, match=message):
        drive_profile_from_data(data, "drives.yaml")


def test_files_are_read_and_their_errors_named(tmp_path, tiago):
    good = tmp_path / "drives.yaml"
    good.write_text("drives:\n  joints:\n    arm_2_joint: {armature: 0.3}\n", encoding="utf-8")
    assert load_drive_profile(good).drive("arm_2_joint") == JointDrive(armature=0.3)
    with pytest.raises(InputError, match="the drive profile .* does not exist"):
        load_drive_profile(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("drives: [\n", encoding="utf-8")
    with pytest.raises(InputError, match="is not YAML"):
        load_drive_profile(bad)
    other = DriveProfile((("head_1_joint", JointDrive(armature=0.1)),), source="mine.yaml")
    with pytest.raises(InputError, match=r"mine\.yaml\) names 'head_1_joint', not an actuated joint of"):
        other.arrays(tiago)


def test_the_run_refuses_drives_without_mujoco_and_with_a_servo_or_given_twice(tiago):
    drives = tiago_drive_profile()
    velocity = ActuationOptions(mode="velocity", drives=drives)
    with pytest.raises(InputError, match=r"MuJoCo plant's joints: choose plant=mujoco"):
        named_spec("tiago", "circle", actuation=velocity)
    from mobman.control.servo import ServoOptions

    with pytest.raises(InputError, match="give either drives or servo"):
        ActuationOptions(mode="velocity", drives=drives, servo=ServoOptions())
    spec = named_spec("tiago", "circle", plant="mujoco", actuation=velocity)
    other = MujocoOptions(drives=drives.scaled(2.0))
    with pytest.raises(InputError, match="drives are given twice"):
        spec.replace(plant=dataclasses.replace(spec.plant, mujoco=other))


mujoco = pytest.importorskip("mujoco")


def test_mujocos_joints_carry_the_drives_and_its_inertia_the_armature(tiago):
    """The compiled model's dof_armature, dof_damping and dof_frictionloss are the profile's on its robot, and its
    joint-space inertia is Pinocchio's plus diag(armature) on those joints (1e-10 relative)."""
    from mobman.sim.mujoco import MujocoPlant

    drives = tiago_drive_profile()
    a = drives.arrays(tiago)
    bare, driven = MujocoPlant(tiago), MujocoPlant(tiago, MujocoOptions(drives=drives))
    dof = driven.mujoco_model.nu_dof
    np.testing.assert_array_equal(driven.model.dof_armature[dof], a.armature)
    np.testing.assert_array_equal(driven.model.dof_damping[dof], a.damping)
    np.testing.assert_array_equal(driven.model.dof_frictionloss[dof], a.friction)
    assert not bare.model.dof_armature.any() and not bare.model.dof_frictionloss.any()

    driven.data.qpos[:] = bare.data.qpos  # the same state (each settled on its own contacts)
    for plant in (bare, driven):
        mujoco.mj_forward(plant.model, plant.data)

    def inertia(plant):
        m = plant.model
        full = np.zeros((m.nv, m.nv))
        for k, unit in enumerate(np.eye(m.nv)):
            mujoco.mj_mulM(m, plant.data, full[k], unit)
        return full

    added = inertia(driven) - inertia(bare)
    expected = np.zeros_like(added)
    expected[dof, dof] = a.armature
    assert np.abs(added - expected).max() <= 1e-10 * np.abs(inertia(bare)).max()


def test_a_run_with_drives_records_them_and_reads_them_back():
    from mobman.sim.record import RunInfo
    from mobman.sim.simulation import simulate

    drives = tiago_drive_profile()
    spec = named_spec("tiago", "circle", duration_s=0.05, plant="mujoco",
                      actuation=ActuationOptions(mode="velocity", drives=drives))  # fmt: skip
    info = simulate(spec).info
    assert info.actuation.drives == drives and info.actuation.servo is None
    assert RunInfo.from_json(info.to_json()) == info
