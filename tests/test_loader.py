import numpy as np
import pytest

import mobman.description.robots as robots
from mobman.description.loader import load_urdf, mount_arm_urdf
from mobman.description.paper_model import platform_parameters
from mobman.description.parameters import PaperRobotParameters, PlatformParameters
from mobman.description.urdf_generator import paper_robot_urdf
from mobman.errors import MobmanError, ModelError


def test_paper_robot_geometry_is_read_from_its_urdf(paper_robot):
    p = PlatformParameters()
    d = paper_robot.drive
    assert (d.right_joint, d.left_joint) == ("wheel_right_joint", "wheel_left_joint")
    assert d.wheel_radius_m == pytest.approx(p.r, abs=1e-12)
    assert d.half_track_m == pytest.approx(p.b, abs=1e-12)
    assert d.forward_sign == (1.0, 1.0)
    assert paper_robot.platform_com_m == pytest.approx((p.d, 0.0), abs=1e-12)


def test_paper_robot_parameters_survive_urdf_and_pinocchio(paper_robot):
    read = platform_parameters(paper_robot)
    p = PlatformParameters()
    for name in ("m_c", "m_w", "r", "b", "d", "I_c", "I_w", "I_m"):
        assert read[name] == pytest.approx(getattr(p, name), rel=1e-12), name


def test_tiago_loads_with_its_wheel_radius_and_half_track(tiago):
    assert (tiago.drive.right_joint, tiago.drive.left_joint) == ("wheel_right_joint", "wheel_left_joint")
    assert tiago.drive.wheel_radius_m == pytest.approx(0.0985, abs=1e-9)
    assert tiago.drive.half_track_m == pytest.approx(0.2022, abs=1e-9)
    assert tiago.arm_joint_names == robots.TIAGO_ARM_JOINTS
    assert tiago.n_nu == 10
    assert "head_1_joint" in tiago.locked_joints


def test_tiago_wheels_are_found_by_name_without_help():
    path = robots.example_robot_data_dir() / "tiago_description/robots/tiago.urdf"
    robot = load_urdf(path, arm_joints=robots.TIAGO_ARM_JOINTS)
    assert (robot.drive.right_joint, robot.drive.left_joint) == ("wheel_right_joint", "wheel_left_joint")


def test_panda_and_ur5_mount_on_the_paper_platform(panda_on_platform):
    assert panda_on_platform.arm_joint_names == robots.PANDA_ARM_JOINTS
    assert panda_on_platform.drive.half_track_m == pytest.approx(0.75)
    ur5 = robots.ur5_on_platform()
    assert ur5.n_arm == 6 and ur5.end_effector_frame == "tool0"


def test_tiago_pro_four_wheel_base_is_refused_with_the_reason():
    path = robots.example_robot_data_dir() / "tiago_pro_description/robots/tiago_pro.urdf"
    with pytest.raises(ModelError, match=r"not a differential drive: found 4 wheel joints"):
        load_urdf(path)


def _with_joint_origin(xml: str, joint: str, new_origin: str) -> str:
    start = xml.index(f'<joint name="{joint}"')
    o = xml.index("<origin", start)
    end = xml.index("/>", o) + 2
    return xml[:o] + new_origin + xml[end:]


def test_wheels_that_are_not_coaxial_are_refused():
    xml = _with_joint_origin(paper_robot_urdf(), "wheel_left_joint", '<origin xyz="0.2 0.75 0.15" rpy="0 0 0"/>')
    with pytest.raises(ModelError, match="not coaxial"):
        load_urdf(xml)


def test_a_single_wheel_is_refused():
    xml = paper_robot_urdf().replace('name="wheel_left_joint"', 'name="left_roller_joint"')
    with pytest.raises(ModelError, match="one wheel joint only"):
        load_urdf(xml)


def test_wheels_of_different_radii_are_refused():
    xml = paper_robot_urdf()
    start = xml.index('<link name="wheel_left_link">')
    end = xml.index("</link>", start)
    xml = xml[:start] + xml[start:end].replace('radius="0.15"', 'radius="0.16"') + xml[end:]
    with pytest.raises(ModelError, match="different radii"):
        load_urdf(xml)


def test_missing_wheel_joint_names_list_the_joints_found():
    with pytest.raises(ModelError, match=r"wheel joint 'wheel_r' is not in the URDF.*wheel_right_joint"):
        load_urdf(paper_robot_urdf(), wheel_joints=("wheel_r", "wheel_left_joint"))


def test_wheel_joints_given_in_the_wrong_order_are_refused():
    with pytest.raises(ModelError, match=r"must be \(right, left\)"):
        load_urdf(paper_robot_urdf(), wheel_joints=("wheel_left_joint", "wheel_right_joint"))


@pytest.mark.parametrize(
    "xml, message",
    [
        ("", "empty"),
        ("<robot name='x'><link name='a'>", "not well-formed"),
        ("<notarobot/>", "<robot> as its root"),
        ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e "x">]><robot name="r"/>', "entities"),
    ],
)
def test_malformed_urdf_is_refused_with_a_clear_message(xml, message):
    with pytest.raises(ModelError, match=message):
        load_urdf(xml)


def test_duplicate_joints_are_refused():
    xml = paper_robot_urdf()
    start = xml.index('<joint name="arm_joint2"')
    end = xml.index("</joint>", start) + len("</joint>")
    xml = xml[:end] + xml[start:end] + xml[end:]
    with pytest.raises(ModelError, match="joint 'arm_joint2' twice"):
        load_urdf(xml)


def test_zero_mass_wheel_is_refused():
    xml = paper_robot_urdf()
    start = xml.index('<link name="wheel_left_link">')
    end = xml.index("</inertial>", start)
    xml = xml[:start] + xml[start:end].replace('<mass value="1.0"/>', '<mass value="0"/>') + xml[end:]
    with pytest.raises(ModelError, match="zero mass"):
        load_urdf(xml)


def test_missing_file_is_refused():
    with pytest.raises(ModelError, match="not found"):
        load_urdf("/nonexistent/robot.urdf")


def test_unknown_arm_joint_is_refused():
    with pytest.raises(ModelError, match="not movable joints"):
        load_urdf(paper_robot_urdf(), arm_joints=("elbow",))


def test_mounting_needs_an_existing_parent_link():
    with pytest.raises(ModelError, match="parent_link"):
        mount_arm_urdf(paper_robot_urdf(with_arm=False), paper_robot_urdf(), parent_link="nowhere")


def test_every_model_error_is_a_mobman_error():
    assert issubclass(ModelError, MobmanError)


def test_changed_parameters_give_a_matching_model():
    robot = robots.paper_robot(PaperRobotParameters().replace(b=0.4, r=0.1, d=-0.2))
    assert robot.drive.half_track_m == pytest.approx(0.4)
    assert robot.drive.wheel_radius_m == pytest.approx(0.1)
    assert robot.platform_com_m[0] == pytest.approx(-0.2)
    assert np.isfinite(robot.model.inertias[1].mass)


def test_urdf_includes_are_refused_not_expanded():
    xml = paper_robot_urdf().replace(
        '<robot name="mobman_paper_robot">',
        '<robot name="mobman_paper_robot" xmlns:xacro="http://ros.org/wiki/xacro">'
        '<xacro:include filename="/etc/passwd"/>',
    )
    with pytest.raises(ModelError, match="does not expand includes"):
        load_urdf(xml)


@pytest.mark.parametrize(
    "filename",
    ["package://example-robot-data/../../../etc/shadow.stl", "/etc/ssl/mesh.stl", "file:///tmp/elsewhere/mesh.stl"],
)
def test_mesh_paths_that_escape_the_package_roots_are_refused(filename):
    xml = paper_robot_urdf().replace(
        '<box size="2.0 1.3 0.2"/></geometry>\n      <material name="chassis_grey"/>',
        f'<mesh filename="{filename}"/></geometry>\n      <material name="chassis_grey"/>',
        1,
    )
    assert filename in xml
    with pytest.raises(ModelError, match="mesh path"):
        load_urdf(xml, package_dirs=[str(robots.example_robot_data_dir().parent.parent)])


def test_a_massless_arm_link_is_refused_by_the_full_model():
    from mobman.core.dynamics import ReducedDynamics

    xml = paper_robot_urdf()
    start = xml.index('<link name="arm_link2">')
    i0 = xml.index("<inertial>", start)
    i1 = xml.index("</inertial>", start) + len("</inertial>")
    robot = load_urdf(xml[:i0] + xml[i1:], arm_joints=("arm_joint1", "arm_joint2"))
    with pytest.raises(ModelError, match="arm_joint2.*move no mass"):
        ReducedDynamics(robot, "full")
    ReducedDynamics(robot, "paper")  # the seed's platform model does not need the arm's inertia


def test_naming_two_driving_wheels_of_a_four_wheel_base_is_refused():
    path = robots.example_robot_data_dir() / "tiago_pro_description/robots/tiago_pro.urdf"
    with pytest.raises(ModelError, match=r"besides the driving wheels .*wheel_rear_left_joint"):
        load_urdf(path, wheel_joints=("wheel_front_right_joint", "wheel_front_left_joint"))


def test_example_robot_data_directory_is_a_resolved_path():
    path = robots.example_robot_data_dir()
    assert path == path.resolve() and ".." not in path.parts
