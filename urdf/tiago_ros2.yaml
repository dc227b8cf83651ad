# TIAGo's ROS 2 interface as mobman's nodes speak it (mobman ros2 control / mobman ros2 sim).
#
# The base: ros2_control's diff_drive_controller, loaded as mobile_base_controller, takes a
# geometry_msgs/TwistStamped on ~/cmd_vel (Jazzy; on Humble set its use_stamped_vel: true) and
# publishes nav_msgs/Odometry on ~/odom. The arm and the torso: forward velocity controllers
# (velocity_controllers/JointGroupVelocityController), to be loaded in place of the trajectory
# controllers TIAGo starts with; each takes a std_msgs/Float64MultiArray in its joints' order.
# The QoS is ROS 2's default profile (reliable, volatile, keep last 10), which the controllers and
# joint_state_broadcaster use.
domain_id: 0
topics:
  joint_states: /joint_states
  odom: /mobile_base_controller/odom
  cmd_vel: /mobile_base_controller/cmd_vel
  ee_target: /mobman/ee_target
rate_controllers:
  - topic: /arm_forward_velocity_controller/commands
    joints: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
  - topic: /torso_forward_velocity_controller/commands
    joints: [torso_lift_joint]
qos:
  reliability: reliable
  depth: 10
state_timeout_s: 0.1
target_timeout_s: 0.5
command_timeout_s: 0.5
