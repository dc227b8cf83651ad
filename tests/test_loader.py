import warnings

import numpy as np
import pinocchio as pin
import pytest

import mobman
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
    with pytest.raises(ModelError, match="does not exist"):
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


# ----------------------------------------------------------------------------------------------------------------------
# Issue 18: a loaded robot is the robot in the file, or a clear refusal. The six reproductions on urdf/paper_robot.urdf.
_PAPER_H = [[0.37955, -0.01455], [-0.01455, 0.37955]]  # paper-mode H of the shipped robot [kg m^2]
_CHASSIS = '<link name="chassis_link">'
_CHASSIS_INERTIA = '<inertia ixx="7.8125" ixy="0" ixz="0" iyy="7.8125" iyz="0" izz="15.625"/>'
_EXPLICIT = dict(wheel_joints=("wheel_right_joint", "wheel_left_joint"), arm_joints=("arm_joint1", "arm_joint2"))


def _shipped() -> str:
    return (robots.urdf_directory() / robots.PAPER_ROBOT_URDF).read_text(encoding="utf-8")


def _edit(xml: str, anchor: str, old: str, new: str) -> str:
    """Replace the first ``old`` inside the element that starts at ``anchor`` (a <link ...> or <joint ...>)."""
    start = xml.index(anchor)
    end = xml.index("</link>" if anchor.startswith("<link") else "</joint>", start)
    assert old in xml[start:end], (anchor, old)
    return xml[:start] + xml[start:end].replace(old, new, 1) + xml[end:]


def _paper_mode_h(robot):
    from mobman.core.dynamics import ReducedDynamics

    dyn = ReducedDynamics(robot, "paper")
    q = dyn.robot.configuration(dyn.robot.neutral_coordinates())  # the platform-only robot
    return dyn.inertia_and_bias(q, np.zeros(2))[0]


def _refused_quietly(capfd, xml: str, match: str, **kwargs) -> ModelError:
    """load_urdf(xml) raises a one-line ModelError matching ``match`` and prints nothing on fds 1 and 2."""
    capfd.readouterr()
    with pytest.raises(ModelError, match=match) as info:
        load_urdf(xml, **kwargs)
    assert "\n" not in str(info.value)
    assert capfd.readouterr() == ("", ""), "Pinocchio's parser output reached the console"
    return info.value


def test_the_shipped_paper_robot_has_the_documented_paper_mode_h(paper_robot):
    np.testing.assert_allclose(_paper_mode_h(paper_robot), _PAPER_H, rtol=1e-12)
    assert paper_robot.platform_com_m == pytest.approx((0.3, 0.0), abs=1e-12)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('izz="15.625"', 'izz=""', r'link \'chassis_link\': <inertial>/<inertia> attribute izz="" is empty'),
        (
            'izz="15.625"',
            'izz="abc"',
            r'link \'chassis_link\': <inertial>/<inertia> attribute izz="abc" is not a number',
        ),
        ('izz="15.625"', 'izz="nan"', r'link \'chassis_link\': <inertial>/<inertia> attribute izz="nan" is not finite'),
        ('<mass value="30.0"/>', '<mass value="inf"/>', r'<inertial>/<mass> attribute value="inf" is not finite'),
        ('<mass value="30.0"/>', "", r"link 'chassis_link': <inertial> has no <mass> element"),
        (_CHASSIS_INERTIA, "", r"link 'chassis_link': <inertial> has no <inertia> element"),
    ],
)
def test_1_an_inertia_urdfdom_would_drop_is_refused_naming_link_element_and_attribute(capfd, old, new, message):
    """Reproduction 1: the C++ parser printed "Could not parse inertial element", kept 30 kg and zero inertia."""
    _refused_quietly(capfd, _edit(_shipped(), _CHASSIS, old, new), message)


def test_1_inspect_refuses_a_dropped_inertia_with_exit_code_2_and_one_line(capfd, tmp_path):
    from mobman.cli import main

    path = tmp_path / "izz_abc.urdf"
    path.write_text(_edit(_shipped(), _CHASSIS, 'izz="15.625"', 'izz="abc"'))
    capfd.readouterr()
    assert main(["inspect", str(path)]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    assert err.splitlines() == [
        "mobman: error: link 'chassis_link': <inertial>/<inertia> attribute izz=\"abc\" is not a number"
    ]


@pytest.mark.parametrize(
    "old, new, attribute",
    [
        (
            '<origin xyz="0 0 0" rpy="0 0 0"/>',
            '<origin xyz="1e308 0 0" rpy="0 0 0"/>',
            '<origin> attribute xyz="1e308 0 0"',
        ),
        ('izz="15.625"', 'izz="1e308"', '<inertia> attribute izz="1e308"'),
        ('iyz="0"', 'iyz="1e308"', '<inertia> attribute iyz="1e308"'),
    ],
)
def test_2_absurd_numbers_are_refused_before_they_reach_the_dynamics(capfd, old, new, attribute):
    """Reproduction 2: these loaded, and ReducedDynamics then failed with LinAlgError."""
    error = _refused_quietly(capfd, _edit(_shipped(), _CHASSIS, old, new), "is beyond")
    assert f"link 'chassis_link': <inertial>/{attribute}" in str(error)
    assert "+-1e6" in str(error)


def _collision_radius(xml: str, link: str, value: str) -> str:
    start = xml.index(f'<link name="{link}">')
    c = xml.index("<collision>", start)
    return xml[:c] + xml[c:].replace('radius="0.15"', f'radius="{value}"', 1)


def test_3_a_non_numeric_wheel_radius_is_a_model_error_not_a_traceback(capfd):
    """Reproduction 3: float() in _cylinder_radius raised ValueError."""
    _refused_quietly(
        capfd,
        _collision_radius(_shipped(), "wheel_right_link", "abc"),
        r'link \'wheel_right_link\': <collision>/<geometry>/<cylinder> attribute radius="abc" is not a number',
    )


def test_3_cylinder_radius_guards_direct_callers():
    import xml.etree.ElementTree as ET

    from mobman.description.urdf_drive import _cylinder_radius

    root = ET.fromstring(_collision_radius(_shipped(), "wheel_right_link", "abc"))
    with pytest.raises(ModelError, match="radius 'abc' is not a number"):
        _cylinder_radius(root, "wheel_right_link")


@pytest.mark.parametrize("link", ["wheel_left_link", "wheel_right_link"])
def test_4_a_nan_wheel_radius_is_refused_on_either_wheel(capfd, link):
    """Reproduction 4: NaN on the left wheel loaded with r = 0.15 (a NaN comparison never trips); now both refuse."""
    _refused_quietly(
        capfd,
        _collision_radius(_shipped(), link, "nan"),
        rf'link \'{link}\': <collision>/<geometry>/<cylinder> attribute radius="nan" is not finite',
    )


@pytest.mark.parametrize(
    "joint, kind",
    [
        ("chassis_joint", "floating"),
        ("chassis_joint", "planar"),
        ("caster_front_right_joint", "floating"),
        ("caster_rear_left_joint", "planar"),
    ],
)
def test_5_locked_planar_and_floating_joints_sit_at_their_neutral_configuration(capfd, paper_robot, joint, kind):
    """Reproduction 5: the (cos v, sin v) branch put x = 1 m into them, and inspect printed Pc = (1.3, 0)."""
    xml = _shipped().replace(f'<joint name="{joint}" type="fixed">', f'<joint name="{joint}" type="{kind}">')
    capfd.readouterr()
    robot = load_urdf(xml, **_EXPLICIT)
    assert capfd.readouterr() == ("", "")
    assert robot.locked_joints == {joint: 0.0}
    assert robot.platform_com_m == pytest.approx((0.3, 0.0), abs=1e-12)
    assert "platform mass centre Pc = (0.3, 0) m" in robot.summary()
    np.testing.assert_allclose(_paper_mode_h(robot), _PAPER_H, rtol=1e-12)
    same = {f.name: f for f in paper_robot.model.frames if f.type == pin.FrameType.BODY}
    for frame in robot.model.frames:
        if frame.type == pin.FrameType.BODY:
            np.testing.assert_allclose(frame.placement.homogeneous, same[frame.name].placement.homogeneous, atol=1e-12)
    with pytest.raises(ModelError, match=rf"one value for joint '{joint}'.*neutral configuration only"):
        load_urdf(xml, locked_configuration={joint: 0.5}, **_EXPLICIT)


def test_5_a_locked_continuous_joint_is_locked_at_cos_sin_of_its_angle():
    xml = _shipped().replace(
        '<joint name="caster_front_right_joint" type="fixed">',
        '<joint name="caster_front_right_joint" type="continuous"><axis xyz="0 0 1"/>',
    )
    robot = load_urdf(xml, locked_configuration={"caster_front_right_joint": 0.5}, **_EXPLICIT)
    assert robot.locked_joints == {"caster_front_right_joint": 0.5}
    frame = robot.model.frames[robot.model.getFrameId("caster_front_right_link")]
    np.testing.assert_allclose(frame.placement.rotation, pin.utils.rotate("z", 0.5), atol=1e-15)
    with pytest.raises(ModelError, match="must be finite"):
        load_urdf(xml, locked_configuration={"caster_front_right_joint": float("nan")}, **_EXPLICIT)


def test_5_locked_joints_of_every_type_get_a_valid_configuration():
    """Spherical joints cannot be written in URDF; the locking itself is checked on a Pinocchio model."""
    from mobman.description.loader import _lock_joints

    full = pin.Model()
    root = full.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "root_joint")
    full.addJointFrame(root, 0)
    full.appendBodyToJoint(root, pin.Inertia.FromBox(10.0, 1.0, 1.0, 1.0), pin.SE3.Identity())
    offset = pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.25]))
    models = {
        "spherical": pin.JointModelSpherical(),
        "floating": pin.JointModelFreeFlyer(),
        "planar": pin.JointModelPlanar(),
        "continuous": pin.JointModelRUBZ(),
        "revolute": pin.JointModelRZ(),
    }
    for name, joint in models.items():
        jid = full.addJoint(root, joint, offset, name)
        frame = full.addJointFrame(jid, -1)
        full.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
        full.addBodyFrame(f"{name}_link", jid, pin.SE3.Identity(), frame)
    reduced, locked = _lock_joints(full, list(models), [], {"continuous": 0.7})
    assert locked == {"spherical": 0.0, "floating": 0.0, "planar": 0.0, "continuous": 0.7, "revolute": 0.0}
    assert reduced.njoints == 2
    for name in models:
        placement = reduced.frames[reduced.getFrameId(f"{name}_link")].placement
        np.testing.assert_allclose(placement.translation, [0.3, 0.0, 0.25], atol=1e-15)
        expected = pin.utils.rotate("z", 0.7) if name == "continuous" else np.eye(3)
        np.testing.assert_allclose(placement.rotation, expected, atol=1e-15)


def test_6_an_absurd_wheel_axis_is_refused_without_a_runtime_warning(capfd):
    """Reproduction 6: axis 1e308 loaded with numpy's RuntimeWarning."""
    xml = _edit(_shipped(), '<joint name="wheel_right_joint"', '<axis xyz="0 1.0 0"/>', '<axis xyz="1e308 1.0 0"/>')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _refused_quietly(
            capfd, xml, r'joint \'wheel_right_joint\': <axis> attribute xyz="1e308 1.0 0": 1e308 is beyond'
        )


def test_6_a_nan_axis_is_refused_as_a_nan_not_as_a_singular_h(capfd):
    """Reproduction 6: a NaN axis passed the drive checks and was refused later, as "H singular", after the parser's
    multi-line Error: output."""
    xml = _edit(_shipped(), '<joint name="wheel_right_joint"', '<axis xyz="0 1.0 0"/>', '<axis xyz="nan 1.0 0"/>')
    _refused_quietly(capfd, xml, r'joint \'wheel_right_joint\': <axis> attribute xyz="nan 1.0 0": nan is not finite')


def test_6_a_negative_mass_has_its_own_message(capfd):
    """Reproduction 6: mass -1 was refused as "zero mass"."""
    xml = _edit(_shipped(), '<link name="wheel_left_link">', '<mass value="1.0"/>', '<mass value="-1"/>')
    _refused_quietly(capfd, xml, r'link \'wheel_left_link\': <inertial>/<mass> attribute value="-1" is a negative mass')


def test_an_axis_element_without_xyz_is_refused():
    """urdfdom reads <axis/> as a zero axis (Pinocchio then builds a joint that moves nothing), yourdfpy as 1 0 0."""
    xml = _edit(_shipped(), '<joint name="arm_joint2"', '<axis xyz="0 0 1.0"/>', "<axis/>")
    with pytest.raises(ModelError, match=r"joint 'arm_joint2': <axis> has no attribute xyz"):
        load_urdf(xml)


def test_6_a_zero_length_axis_is_refused():
    xml = _edit(_shipped(), '<joint name="arm_joint1"', '<axis xyz="0 0 1.0"/>', '<axis xyz="0 0 0"/>')
    with pytest.raises(ModelError, match=r"joint 'arm_joint1': <axis> .* has zero length"):
        load_urdf(xml)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('izz="15.625"', 'izz="-15"', r"link 'chassis_link': the matrix of <inertial>/<inertia> is not positive semi"),
        ('ixx="7.8125"', 'ixx="1"', r"link 'chassis_link': the principal moments \(1, 7.8125, 15.625\).*triangle"),
        ('<mass value="30.0"/>', '<mass value="30.0 "/>', r"attribute value=\"30.0 \" ends with a space"),
        ('<mass value="30.0"/>', '<mass value="3_0"/>', r'attribute value="3_0" is not a number'),
        ('<mass value="30.0"/>', '<mass value="1,5"/>', r'attribute value="1,5" is not a number'),
        ('<mass value="30.0"/>', '<mass value="30"/><mass value="5"/>', r"<inertial> has 2 <mass> elements"),
        ('iyy="7.8125"', 'iyy="7.8125" ixx="1"', "not well-formed XML: duplicate attribute"),
    ],
)
def test_impossible_inertias_and_ambiguous_numbers_are_refused(old, new, message):
    xml = _edit(_shipped(), _CHASSIS, old, new)
    with pytest.raises(ModelError, match=message):
        load_urdf(xml)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda x: _edit(x, '<joint name="arm_joint1"', "<limit", "<nolimit"), "has type revolute but no <limit>"),
        (lambda x: _edit(x, '<joint name="arm_joint1"', 'effort="100" ', ""), r"<limit> has no attribute effort"),
        (lambda x: _edit(x, '<joint name="arm_joint1"', 'lower="-3.141592653589793"', 'lower="4"'), "above upper"),
        (
            lambda x: _edit(x, '<joint name="arm_joint1"', '<parent link="arm_base_link"/>', '<parent link="x"/>'),
            r"joint 'arm_joint1': <parent> names link 'x', which the URDF does not define",
        ),
        (
            lambda x: _edit(x, '<joint name="arm_joint1"', 'type="revolute"', 'type="spherical"'),
            r"joint 'arm_joint1' has type 'spherical'; a URDF joint is one of",
        ),
        (
            lambda x: _edit(x, '<joint name="arm_joint2"', '<child link="arm_link2"/>', '<child link="arm_link1"/>'),
            r"link 'arm_link1' is the child of two joints",
        ),
        (
            lambda x: _edit(
                x, '<joint name="arm_joint2"', '<parent link="arm_link1"/>', '<parent link="end_effector_link"/>'
            ),
            r"not connected to the root link 'base_footprint'",
        ),
        (
            lambda x: x.replace("</robot>", '<link name="stray"/></robot>'),
            r"2 root links \['base_footprint', 'stray'\]",
        ),
        (
            lambda x: x.replace('<geometry><box size="2.0 1.3 0.2"/></geometry>', "<geometry></geometry>", 1),
            r"link 'chassis_link': <visual>/<geometry> has no shape",
        ),
    ],
)
def test_joints_limits_and_the_tree_are_checked_before_pinocchio(edit, message):
    with pytest.raises(ModelError, match=message):
        load_urdf(edit(_shipped()))


def test_the_cross_check_refuses_what_the_cpp_parser_drops(capfd, monkeypatch):
    """Without the strict reading, izz="nan" reaches Pinocchio, whose parser drops the inertia and says so: the
    cross-check with yourdfpy refuses the model, and the parser's words are in the message, not on the console."""
    import mobman.description.loader as loader

    monkeypatch.setattr(loader, "read_numbers", lambda root: {})
    error = _refused_quietly(
        capfd, _edit(_shipped(), _CHASSIS, 'izz="15.625"', 'izz="nan"'), "is not the robot in the file"
    )
    assert "Pinocchio's URDF parser reported: Error:" in str(error)
    assert "Could not parse inertial element for Link [chassis_link]" in str(error)
    error = _refused_quietly(
        capfd, _edit(_shipped(), _CHASSIS, '<mass value="30.0"/>', ""), "body of joint 'root_joint'"
    )
    assert "Inertial element must have a mass element" in str(error)


def test_the_cross_check_compares_inertias_placements_axes_and_limits(paper_robot):
    from mobman.description.urdf_crosscheck import cross_check

    xml, kept = _shipped(), ["wheel_right_joint", "wheel_left_joint", "arm_joint1", "arm_joint2"]
    assert cross_check(paper_robot.model, xml, kept, {})["caster_rear_left_link"] == "root_joint"

    def tampered(change):
        model = pin.Model(paper_robot.model)
        change(model)
        with pytest.raises(ModelError, match="is not the robot in the file") as info:
            cross_check(model, xml, kept, {})
        return str(info.value)

    def drop_rotational_inertia(m):
        m.inertias[1] = pin.Inertia(m.inertias[1].mass, m.inertias[1].lever, np.zeros((3, 3)))

    def move_joint(m):
        m.jointPlacements[m.getJointId("arm_joint1")] = pin.SE3(np.eye(3), np.array([0.7, 0.0, 0.4]))

    def move_frame(m):
        m.frames[m.getFrameId("caster_front_left_link")].placement = pin.SE3(np.eye(3), np.array([1.0, 0.0, 0.0]))

    def halve_effort(m):
        m.effortLimit[m.joints[m.getJointId("arm_joint1")].idx_v] = 50.0

    assert "body of joint 'root_joint'" in tampered(drop_rotational_inertia)
    assert "joint 'arm_joint1' is placed at [0.7, 0.0, 0.4] m" in tampered(move_joint)
    assert "link 'caster_front_left_link' is at [1.0, 0.0, 0.0] m" in tampered(move_frame)
    assert "joint 'arm_joint1' has effort limit 50 in Pinocchio, 100 in the file" in tampered(halve_effort)
    with pytest.raises(ModelError, match=r"its joints are .*the file's movable ones are"):
        cross_check(paper_robot.model, xml, kept[:3], {})


def test_the_cross_check_catches_the_old_locking_of_a_floating_joint():
    """The old (cos v, sin v) branch, replayed: x = 1 m in a locked floating joint is not the file's robot."""
    from mobman.description.urdf_crosscheck import cross_check

    xml = _shipped().replace(
        '<joint name="chassis_joint" type="fixed">', '<joint name="chassis_joint" type="floating">'
    )
    full = pin.buildModelFromXML(xml, pin.JointModelPlanar())
    jid = full.getJointId("chassis_joint")
    q_ref = pin.neutral(full)
    q_ref[full.joints[jid].idx_q : full.joints[jid].idx_q + 2] = (1.0, 0.0)
    model = pin.buildReducedModel(full, [jid], q_ref)
    # the platform body's first moment m c: 30 kg at x = 1.3 m (Pc = (1.3, 0)) where the file puts it at 0.3 m
    with pytest.raises(
        ModelError,
        match=r"body of joint 'root_joint' .* first moment \[39.0, 0.0, 7.5\] kg m .* but 30 kg, \[9.0, 0.0, 7.5\]",
    ):
        cross_check(model, xml, [*_EXPLICIT["wheel_joints"], *_EXPLICIT["arm_joints"]], {"chassis_joint": 0.0})


def test_parser_output_of_a_model_that_is_still_right_becomes_a_warning(capfd):
    """urdfdom does not know capsules: it drops the visual and prints two Error: lines; the model is unchanged."""
    xml = _shipped().replace(
        '<geometry><box size="2.0 1.3 0.2"/></geometry>', '<geometry><capsule radius="0.1" length="0.2"/></geometry>', 1
    )
    capfd.readouterr()
    with pytest.warns(UserWarning, match=r"Pinocchio's URDF parser reported on URDF text: Error: .*chassis_link"):
        load_urdf(xml, **_EXPLICIT)
    assert capfd.readouterr() == ("", "")


def test_parser_output_is_captured_at_the_file_descriptors_and_restored_on_errors(capfd):
    import os

    from mobman.description.urdf_output import ParserOutput

    before = (os.fstat(1).st_ino, os.fstat(2).st_ino)
    output = ParserOutput()
    with pytest.raises(RuntimeError, match="inside"), output.capture():
        os.write(1, b"Error:   from C++ on stdout\n         at line 380 in link.cpp\n")
        os.write(2, b"Error:   and on stderr\n")
        raise RuntimeError("inside")
    assert (os.fstat(1).st_ino, os.fstat(2).st_ino) == before
    assert output.text() == "Error:   from C++ on stdout | Error:   and on stderr"
    print("after")  # the descriptors work again
    assert capfd.readouterr().out == "after\n"


def test_mesh_paths_that_escape_through_a_symbolic_link_are_refused(tmp_path):
    import os

    outside = tmp_path / "outside"
    (outside / "dir").mkdir(parents=True)
    package = tmp_path / "share" / "pkg"
    package.mkdir(parents=True)
    os.symlink(outside / "m.stl", package / "file_link.stl")
    os.symlink(outside / "dir", package / "dir_link")
    for name in ("package://pkg/file_link.stl", "package://pkg/dir_link/m.stl"):
        xml = _shipped().replace('<box size="2.0 1.3 0.2"/>', f'<mesh filename="{name}"/>', 1)
        with pytest.raises(ModelError, match="escapes its package root"):
            load_urdf(xml, package_dirs=[str(tmp_path / "share")])


# ----------------------------------------------------------------------------------------------------------------------
# The default arm: one serial chain from the platform to a tip, or a refusal that lists the candidates.
def _link(name: str, mass: float = 1.0) -> str:
    if not mass:
        return f'<link name="{name}"/>'
    return (
        f'<link name="{name}"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{mass}"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
    )


def _joint(name: str, parent: str, child: str, kind: str = "revolute", xyz: str = "0 0 0.2") -> str:
    moving = '<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="50" velocity="2"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/>{moving}</joint>'
    )


def _chain(prefix: str, parent: str, n: int) -> tuple[str, list[str], str]:
    """n revolute joints in series below ``parent``: (xml, joint names, last link)."""
    xml, names = "", []
    for i in range(1, n + 1):
        link = f"{prefix}_link{i}"
        xml += _link(link) + _joint(f"{prefix}_joint{i}", parent, link)
        names.append(f"{prefix}_joint{i}")
        parent = link
    return xml, names, parent


def _on_platform(*parts: str) -> str:
    """The paper platform (wheels, casters, arm_base_link) with ``parts`` added."""
    return paper_robot_urdf(with_arm=False).replace("</robot>", "".join(parts) + "</robot>")


def test_two_arms_are_refused_with_both_chains_their_tips_and_the_options():
    left, left_joints, left_end = _chain("left", "arm_base_link", 2)
    right, right_joints, right_end = _chain("right", "arm_base_link", 3)
    tips = _link("left_tool", 0) + _joint("left_tool_joint", left_end, "left_tool", "fixed")
    xml = _on_platform(left, right, tips)
    with pytest.raises(ModelError, match="2 candidate arm chains") as info:
        load_urdf(xml)
    message = str(info.value)
    assert f"(1) tip 'left_tool' via {', '.join(left_joints)}" in message
    assert f"(2) tip '{right_end}' via {', '.join(right_joints)}" in message
    assert "arm_joints=(joint, ...)" in message and "end_effector_frame=link" in message
    assert "--arm-joints" in info.value.spelled({"arm_joints": "--arm-joints"})
    chosen = load_urdf(xml, end_effector_frame=right_end)  # the end effector selects the chain leading to it
    assert chosen.arm_joint_names == tuple(right_joints)
    assert set(chosen.locked_joints) == set(left_joints)
    given = load_urdf(xml, arm_joints=left_joints)
    assert given.end_effector_frame == "left_tool"


def test_a_gripper_ends_the_chain_before_its_fingers_and_the_tip_is_the_farthest_leaf():
    arm, arm_joints, wrist = _chain("arm", "arm_base_link", 3)
    hand = (
        _link("palm") + _joint("palm_joint", wrist, "palm", "fixed", "0 0 0.05")
        + _link("tcp", 0) + _joint("tcp_joint", "palm", "tcp", "fixed", "0 0 0.15")
        + _link("flange", 0) + _joint("flange_joint", wrist, "flange", "fixed", "0 0 0.01")
        + _link("finger_left", 0.1) + _joint("finger_left_joint", "palm", "finger_left", "prismatic", "0 0.02 0.1")
        + _link("finger_right", 0.1) + _joint("finger_right_joint", "palm", "finger_right", "prismatic", "0 -0.02 0.1")
    )  # fmt: skip
    robot = load_urdf(_on_platform(arm, hand))
    assert robot.arm_joint_names == tuple(arm_joints)
    assert robot.end_effector_frame == "tcp"  # 0.2 m from the last joint, the flange 0.01 m
    assert {"finger_left_joint", "finger_right_joint"} <= set(robot.locked_joints)
    # a "finger" as long as the arm is a branch: two candidates
    long_finger, _, _ = _chain("finger_long", "palm", 3)
    with pytest.raises(ModelError, match="3 candidate arm chains"):
        load_urdf(_on_platform(arm, hand, long_finger))


def test_a_camera_head_is_no_arm_and_a_sensor_frame_is_never_the_tip():
    arm, arm_joints, wrist = _chain("arm", "arm_base_link", 2)
    tools = (
        _link("tool", 0) + _joint("tool_joint", wrist, "tool", "fixed", "0 0 0.1")
        + _link("wrist_camera_optical_frame", 0) + _joint("wrist_cam_joint", wrist, "wrist_camera_optical_frame",
                                                          "fixed", "0 0 0.3")
    )  # fmt: skip
    head, head_joints, head_end = _chain("head", "chassis_link", 2)
    camera = (
        _link("xtion_link", 0.2) + _joint("xtion_joint", head_end, "xtion_link", "fixed", "0.05 0 0")
        + _link("turned_frame", 0) + _joint("turned_joint", "xtion_link", "turned_frame", "fixed", "0 0 0")
    )  # fmt: skip
    robot = load_urdf(_on_platform(arm, tools, head, camera))
    assert robot.arm_joint_names == tuple(arm_joints)
    assert robot.end_effector_frame == "tool"  # the optical frame is farther, but a sensor
    assert set(head_joints) <= set(robot.locked_joints)
    pan_tilt = load_urdf(_on_platform(arm, tools, head, camera), arm_joints=head_joints)
    assert pan_tilt.end_effector_frame == head_end  # its leaves are sensor frames: the last joint's link
    with pytest.raises(ModelError, match=r"no arm: besides the wheels and casters its movable joints .*head_joint1"):
        load_urdf(_on_platform(head, camera))


def test_the_stock_tiago_without_options_gets_its_torso_and_arm_and_a_hand_frame():
    path = robots.example_robot_data_dir() / "tiago_description/robots/tiago.urdf"
    robot = load_urdf(path)
    assert robot.arm_joint_names == robots.TIAGO_ARM_JOINTS
    assert robot.end_effector_frame == "hand_grasping_frame"
    assert {"head_1_joint", "head_2_joint", "hand_thumb_joint"} <= set(robot.locked_joints)
    assert load_urdf(path, end_effector_frame="xtion_rgb_optical_frame").arm_joint_names == (
        "torso_lift_joint",
        "head_1_joint",
        "head_2_joint",
    )


@pytest.mark.parametrize(
    ("arm_file", "joints", "tip"),
    [
        ("panda_description/urdf/panda.urdf", robots.PANDA_ARM_JOINTS, "panda_hand_tcp"),
        ("ur_description/urdf/ur5_robot.urdf", robots.UR5_ARM_JOINTS, "ee_link"),
    ],
)
def test_the_arms_on_the_paper_platform_are_found_without_options(arm_file, joints, tip):
    arm = (robots.example_robot_data_dir() / arm_file).read_text(encoding="utf-8")
    xml = mount_arm_urdf(paper_robot_urdf(with_arm=False), arm, parent_link="arm_base_link")
    robot = load_urdf(xml, package_dirs=robots._erd_package_dirs())
    assert robot.arm_joint_names == joints and robot.end_effector_frame == tip


def test_an_end_effector_frame_must_be_a_link_or_joint_off_the_wheels():
    with pytest.raises(ModelError, match=r"end_effector_frame 'hand' is neither a link nor a joint"):
        load_urdf(paper_robot_urdf(), end_effector_frame="hand")
    with pytest.raises(ModelError, match=r"carried by the wheel or caster joint 'wheel_left_joint'"):
        load_urdf(paper_robot_urdf(), end_effector_frame="wheel_left_link")
    robot = load_urdf(paper_robot_urdf(), end_effector_frame="arm_joint2")  # a joint: its child link's chain
    assert robot.arm_joint_names == ("arm_joint1", "arm_joint2") and robot.end_effector_frame == "arm_joint2"


def test_errors_name_the_api_keyword_and_can_be_spelled_as_flags():
    xml = paper_robot_urdf().replace("wheel_right_joint", "drive_r").replace("wheel_left_joint", "drive_l")
    with pytest.raises(ModelError, match=r"Pass wheel_joints=\(right, left\) if they are named otherwise") as info:
        load_urdf(xml)
    assert "Pass --wheel-joints right left if" in info.value.spelled({"wheel_joints": "--wheel-joints"})
    with pytest.raises(ModelError, match=r"^wheel_joints=\(drive_l, drive_r\) must be \(right, left\)"):
        load_urdf(xml, wheel_joints=("drive_l", "drive_r"))
    with pytest.raises(ModelError, match=r"^wheel_radius must be a positive finite number"):
        load_urdf(xml, wheel_joints=("drive_r", "drive_l"), wheel_radius=0.0)


def test_a_joint_of_several_coordinates_is_locked_with_a_word():
    """A floating joint (a sensor mount written as one, say) cannot be moved by mobman's models: it is locked at its
    neutral configuration, and the load says so, naming it."""
    from mobman.errors import LockedJointWarning

    mount = (
        '<link name="mount_link"><inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0"'
        ' izz="0.01"/></inertial></link><joint name="mount_joint" type="floating"><parent link="chassis_link"/>'
        '<child link="mount_link"/><origin xyz="0.2 0 0.3"/></joint></robot>'
    )
    xml = paper_robot_urdf().replace("</robot>", mount)
    with pytest.warns(LockedJointWarning, match=r"joint\(s\) 'mount_joint' \(JointModelFreeFlyer, 7 coordinates\) "
                                                r"locked at their neutral configuration"):  # fmt: skip
        robot = load_urdf(xml)
    assert "mount_joint" not in [robot.model.names[i] for i in range(robot.model.njoints)]


def _jaw_arm(jaw: str = "jointGripper") -> str:
    """A Z1-like arm: a tool link named as the fixed joint that carries it, and a single-jaw gripper on it."""
    parts = [_link("arm_root"), _link("upper"), _link("fore"), _link("gripperStator"), _link("gripperMover", 0.1)]
    parts += [
        _joint("joint1", "arm_root", "upper", xyz="0 0 0.1"),
        _joint("joint2", "upper", "fore"),
        _joint("gripperStator", "fore", "gripperStator", "fixed", "0.1 0 0"),
        _joint(jaw, "gripperStator", "gripperMover", xyz="0.05 0 0"),
    ]
    return f'<robot name="jaw_arm">{"".join(parts)}</robot>'


def test_a_single_gripper_jaw_ends_the_arm_chain_and_a_link_named_as_a_joint_is_the_link(tmp_path):
    path = tmp_path / "jaw_robot.urdf"
    path.write_text(mount_arm_urdf(paper_robot_urdf(with_arm=False), _jaw_arm(), parent_link="arm_base_link"))
    with pytest.warns(mobman.FrameNameWarning, match="'gripperStator' names 2 frames"):
        robot = load_urdf(path)
    assert robot.arm_joint_names == ("joint1", "joint2")  # the jaw is not an arm joint
    assert robot.end_effector_frame == "gripperStator"
    frame = robot.model.frames[robot.end_effector_frame_id]
    assert frame.name == "gripperStator" and frame.type == pin.FrameType.BODY
    with pytest.warns(mobman.FrameNameWarning):  # the name given explicitly resolves the same way
        given = load_urdf(path, end_effector_frame="gripperStator")
    assert given.end_effector_frame_id == robot.end_effector_frame_id
    # A movable joint with no jaw's name stays in the chain (a wrist, not a jaw).
    path.write_text(mount_arm_urdf(paper_robot_urdf(with_arm=False), _jaw_arm("wrist"), parent_link="arm_base_link"))
    wrist = load_urdf(path)
    assert wrist.arm_joint_names == ("joint1", "joint2", "wrist") and wrist.end_effector_frame == "gripperMover"
