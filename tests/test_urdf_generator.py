import xml.etree.ElementTree as ET

import pytest

from mobman.description.parameters import PaperRobotParameters, PlanarArmParameters, PlatformParameters
from mobman.description.robots import PAPER_ROBOT_URDF, urdf_directory
from mobman.description.urdf_generator import paper_robot_urdf
from mobman.errors import InputError


def test_checked_in_urdf_equals_the_generator_output():
    shipped = (urdf_directory() / PAPER_ROBOT_URDF).read_text(encoding="utf-8")
    assert shipped == paper_robot_urdf(PaperRobotParameters())


def test_generated_urdf_carries_the_parameters():
    params = PaperRobotParameters().replace(d=0.1, r=0.2, m_c=12.0, l1=0.7)
    root = ET.fromstring(paper_robot_urdf(params))
    joints = {j.get("name"): j for j in root.findall("joint")}
    assert joints["chassis_joint"].find("origin").get("xyz").split()[0] == "0.1"
    assert joints["wheel_right_joint"].find("origin").get("xyz").split()[1:] == ["-0.75", "0.2"]
    assert joints["arm_joint2"].find("origin").get("xyz").split()[0] == "0.7"
    chassis = next(lk for lk in root.findall("link") if lk.get("name") == "chassis_link")
    assert chassis.find("inertial/mass").get("value") == "12.0"


def test_four_casters_are_drawn_but_carry_no_mass():
    root = ET.fromstring(paper_robot_urdf())
    casters = [lk for lk in root.findall("link") if lk.get("name", "").startswith("caster_")]
    assert len(casters) == 4
    assert all(c.find("inertial") is None and c.find("visual") is not None for c in casters)


def test_platform_without_arm_keeps_the_mount_link():
    root = ET.fromstring(paper_robot_urdf(with_arm=False))
    names = {lk.get("name") for lk in root.findall("link")}
    assert "arm_base_link" in names and "arm_link1" not in names


@pytest.mark.parametrize("field", ["m_c", "m_w", "r", "b", "I_c", "I_w", "I_m"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_or_non_finite_platform_parameters_are_refused(field, bad):
    with pytest.raises(InputError, match=field):
        PlatformParameters(**{field: bad})


@pytest.mark.parametrize("field", ["l1", "l2", "m1", "m2"])
def test_non_positive_arm_parameters_are_refused(field):
    with pytest.raises(InputError, match=field):
        PlanarArmParameters(**{field: 0.0})


def test_unknown_parameter_names_are_refused():
    with pytest.raises(InputError, match="unknown"):
        PaperRobotParameters().replace(wheel_size=1.0)
