"""The ROS 2 configuration: TIAGo's file, and every bad entry refused by name."""

from __future__ import annotations

import pytest

from mobman.errors import InputError
from mobman.ros2.config import Ros2Config, load_ros2_config, ros2_config_from_data, tiago_ros2_config


def test_tiagos_configuration_commands_every_joint_of_its_law():
    from mobman.description.robots import tiago

    config = tiago_ros2_config()
    robot = tiago()
    config.check_robot(robot.arm_joint_names, robot.name)  # the arm and the torso, no more
    assert config.cmd_vel == "/mobile_base_controller/cmd_vel" and config.reliability == "reliable"
    assert config.rate_controllers[0].joints == tuple(f"arm_{i}_joint" for i in range(1, 8))


def test_a_configuration_that_misses_a_joint_is_refused_naming_it():
    config = ros2_config_from_data({"rate_controllers": [{"topic": "/arm/commands", "joints": ["arm_1_joint"]}]})
    with pytest.raises(InputError, match="lack arm_2_joint"):
        config.check_robot(("arm_1_joint", "arm_2_joint"), "a robot")
    with pytest.raises(InputError, match="name head_1_joint"):
        ros2_config_from_data({"rate_controllers": [{"topic": "/a", "joints": ["arm_1_joint", "head_1_joint"]}]}
                              ).check_robot(("arm_1_joint",), "a robot")  # fmt: skip


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"domain_id": 300}, "domain_id"),
        ({"domain_id": "0"}, "domain_id"),
        ({"topics": {"joint_states": "joint_states"}}, "joint_states must be a ROS 2 topic name"),
        ({"topics": {"cmd": "/cmd"}}, "topics takes"),
        ({"topics": {"odom": "/x", "cmd_vel": "/x"}}, "named twice"),
        ({"qos": {"reliability": "sometimes"}}, "reliability"),
        ({"qos": {"depth": 0}}, "depth"),
        ({"state_timeout_s": -1}, "state_timeout_s"),
        ({"rate_controllers": [{"topic": "/a", "joints": []}]}, "needs its joints"),
        ({"rate_controllers": [{"topic": "/a"}]}, "each rate controller"),
        ({"rate_controllers": [{"topic": "/a", "joints": ["j"]}, {"topic": "/b", "joints": ["j"]}]}, "two rate"),
        ({"timeout": 1}, "unknown keys"),
        ([], "must be a mapping"),
    ],
)
def test_bad_entries_are_refused_naming_them(data, match):
    with pytest.raises(InputError, match=match):
        ros2_config_from_data(data)


def test_a_file_is_read_and_its_errors_name_it(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text("domain_id: 7\nqos: {reliability: best_effort, depth: 1}\n")
    config = load_ros2_config(path)
    assert (config.domain_id, config.reliability, config.depth) == (7, "best_effort", 1)
    assert config == Ros2Config(domain_id=7, reliability="best_effort", depth=1, source=str(path))
    path.write_text("domain_id: [\n")
    with pytest.raises(InputError, match="robot.yaml"):
        load_ros2_config(path)
