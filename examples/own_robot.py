"""A robot mobman did not write, driven by mobman's velocity law through the public robot interface.

    python examples/own_robot.py
"""

import math

import numpy as np

import mobman
from mobman.robot import JointLayout, RobotState
from mobman.sim.actuation import ActuationOptions
from mobman.sim.spec import PlantSpec


class KinematicRobot:
    """A differential-drive robot that follows its rate commands exactly: the interface is all it knows of mobman."""

    interface = "velocity"  # it takes a base twist and joint rates

    def __init__(self, names, positions, wheel_radius_m, half_track_m, wheels):
        self.names, self.q, self.rates = list(names), np.array(positions, float), np.zeros(len(names))
        self.pose, self.twist, self.t = np.zeros(3), (0.0, 0.0), 0.0
        self.r, self.b, self.wheels = wheel_radius_m, half_track_m, wheels

    def read(self):  # what its drivers publish: joints by name, the odometry's pose, a stamp
        return RobotState(self.t, tuple(self.names), self.q.copy(), self.rates.copy(), self.pose.copy())

    def write(self, command):  # a RateCommand: the twist (v, omega) and the arm's rates by name
        v, w = self.twist = (command.linear_m_s, command.angular_rad_s)
        self.rates[:] = 0.0
        for name, rate in zip(command.joint_names, command.velocities):
            self.rates[self.names.index(name)] = rate
        self.rates[self.names.index(self.wheels[0])] = (v + self.b * w) / self.r
        self.rates[self.names.index(self.wheels[1])] = (v - self.b * w) / self.r

    def advance(self, dt_s):  # one control period: the exact arc of the twist's unicycle
        v, w = self.twist
        heading = self.pose[2] + 0.5 * w * dt_s
        self.pose += dt_s * np.array([v * math.cos(heading), v * math.sin(heading), w])
        self.q += dt_s * self.rates
        self.t += dt_s


def main():
    spec = mobman.named_spec("tiago", "circle", duration_s=3.0, control_rate_hz=100.0, limits="urdf",
                             actuation=ActuationOptions(mode="velocity"))  # fmt: skip
    layout, drive = JointLayout(spec.robot), spec.robot.drive
    robot = KinematicRobot(layout.joint_names, spec.start_coords()[3:], drive.wheel_radius_m, drive.half_track_m,
                           layout.wheel_joints)  # fmt: skip
    result = mobman.simulate(spec.replace(plant=PlantSpec("robot", robot=robot)))
    error = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)[result["t"] >= 1.0]
    print(f"{len(result)} commands; end-effector error after 1 s: max {1e3 * error.max():.3f} mm")
    return result


if __name__ == "__main__":
    main()
