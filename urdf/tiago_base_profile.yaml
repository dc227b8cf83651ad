# TIAGo's mobile base as ros2_control's diff_drive_controller takes it: the limits its speed limiter applies to
# the commanded twist, the command timeout, and the wheel geometry it turns a twist into wheel rates with.
#
# Values: PAL Robotics' base controller configuration for TIAGo (repository pal-robotics/tiago_robot, file
# tiago_controller_configuration/config/mobile_base_controller.yaml; pal-robotics/pmb2_robot sets the same limits
# for the PMB2 base). Units: m, s, m/s, m/s^2, rad/s, rad/s^2. Read by mobman.description.base_profile.
mobile_base_controller:
  ros__parameters:
    wheel_radius: 0.0985
    wheel_separation: 0.4044
    cmd_vel_timeout: 0.25
    linear:
      x:
        max_velocity: 1.0
        min_velocity: -0.2
        max_acceleration: 1.0
    angular:
      z:
        max_velocity: 2.09
        max_acceleration: 2.09
