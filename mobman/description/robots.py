"""Robots mobman knows by name: the seed's robot, TIAGo, and arms mounted on the paper platform.

All robot-specific knowledge (joint names, mount points, the paper platform's
numbers) lives here and in :mod:`mobman.description.parameters`.
"""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path

from mobman.core.model import MobileManipulator
from mobman.description.loader import load_urdf, mount_arm_urdf
from mobman.description.parameters import PaperRobotParameters
from mobman.description.urdf_generator import paper_robot_urdf
from mobman.errors import ModelError

PAPER_ROBOT_URDF = "paper_robot.urdf"
#: The TIAGo joints mobman controls: torso lift and the 7-DoF arm.
TIAGO_ARM_JOINTS = ("torso_lift_joint",) + tuple(f"arm_{i}_joint" for i in range(1, 8))
PANDA_ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
UR5_ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
ROBOT_NAMES = ("paper", "tiago", "panda-on-platform", "ur5-on-platform")


def urdf_directory() -> Path:
    """The directory of the URDF files shipped with mobman (``urdf/`` in the source tree)."""
    return Path(str(resources.files("mobman.urdf")))


def paper_robot(params: PaperRobotParameters | None = None) -> MobileManipulator:
    """The seed's mobile manipulator: paper platform plus planar two-link arm.

    With default ``params`` it is loaded from the shipped ``urdf/paper_robot.urdf``;
    otherwise the URDF is generated for ``params``.
    """
    if params is None:
        xml = (urdf_directory() / PAPER_ROBOT_URDF).read_text(encoding="utf-8")
        source = f"mobman urdf/{PAPER_ROBOT_URDF}"
    else:
        xml = paper_robot_urdf(params)
        source = "generated from PaperRobotParameters"
    robot = load_urdf(
        xml,
        wheel_joints=("wheel_right_joint", "wheel_left_joint"),
        arm_joints=("arm_joint1", "arm_joint2"),
        end_effector_frame="end_effector_link",
        name="paper robot",
    )
    robot.source = source
    return robot


@functools.cache
def example_robot_data_dir() -> Path:
    """``.../share/example-robot-data/robots`` of the installed example-robot-data."""
    try:
        import example_robot_data
    except ImportError as exc:  # pragma: no cover - dependency of mobman
        raise ModelError("example-robot-data (and example-robot-data-loaders) are needed for this robot") from exc
    return Path(example_robot_data.getModelPath("tiago_description/robots/tiago.urdf")).resolve()


def _erd_file(relative: str) -> Path:
    path = example_robot_data_dir() / relative
    if not path.is_file():
        raise ModelError(f"example-robot-data does not ship {relative} (looked in {path})")
    return path


def _erd_package_dirs() -> tuple[str, ...]:
    # package://example-robot-data/robots/... resolves against .../share
    return (str(example_robot_data_dir().parent.parent),)


def tiago() -> MobileManipulator:
    """The stock TIAGo of example-robot-data: its wheels, torso lift and 7-DoF arm; other joints locked."""
    return load_urdf(
        _erd_file("tiago_description/robots/tiago.urdf"),
        wheel_joints=("wheel_right_joint", "wheel_left_joint"),
        arm_joints=TIAGO_ARM_JOINTS,
        end_effector_frame="arm_tool_link",
        package_dirs=_erd_package_dirs(),
        name="TIAGo",
    )


def _arm_on_platform(
    arm_file: str, arm_joints: tuple[str, ...], ee_frame: str, label: str, params: PaperRobotParameters | None
) -> MobileManipulator:
    p = params if params is not None else PaperRobotParameters()
    platform_xml = paper_robot_urdf(p, with_arm=False)
    arm_xml = _erd_file(arm_file).read_text(encoding="utf-8")
    xml = mount_arm_urdf(platform_xml, arm_xml, parent_link="arm_base_link", name=f"paper_platform_with_{label}")
    return load_urdf(
        xml,
        wheel_joints=("wheel_right_joint", "wheel_left_joint"),
        arm_joints=arm_joints,
        end_effector_frame=ee_frame,
        package_dirs=_erd_package_dirs(),
        name=f"{label} on the paper platform",
    )


def panda_on_platform(params: PaperRobotParameters | None = None) -> MobileManipulator:
    """A Franka Panda (example-robot-data) on the paper platform, at the planar arm's mount."""
    return _arm_on_platform("panda_description/urdf/panda.urdf", PANDA_ARM_JOINTS, "panda_hand_tcp", "panda", params)


def ur5_on_platform(params: PaperRobotParameters | None = None) -> MobileManipulator:
    """A UR5 (example-robot-data) on the paper platform, at the planar arm's mount."""
    return _arm_on_platform("ur_description/urdf/ur5_robot.urdf", UR5_ARM_JOINTS, "tool0", "ur5", params)


def robot_by_name(name: str) -> MobileManipulator:
    """One of :data:`ROBOT_NAMES`."""
    factories = {
        "paper": paper_robot,
        "tiago": tiago,
        "panda-on-platform": panda_on_platform,
        "ur5-on-platform": ur5_on_platform,
    }
    if name not in factories:
        raise ModelError(f"unknown robot {name!r}; choose one of {list(factories)}")
    return factories[name]()
