# TIAGo's joint drives: the rotor inertia each motor reflects through its gear (armature), the joints' friction, and
# the velocity loop the drives' firmware closes on each joint. Read by mobman.description.drive_profile.
#
# Friction and damping: not set here, so each joint takes its URDF's <dynamics damping friction> (TIAGo's URDF from
# pal-robotics/tiago_robot as example-robot-data ships it: arm joints damping 1.0 N m s/rad and Coulomb friction
# 1.0 N m, torso damping 1000 N s/m, wheels none).
#
# Armature: PAL Robotics publishes no rotor inertias or gear ratios for TIAGo (its URDF's transmissions give a
# mechanicalReduction of 1). The values below are estimates of the kind a geared drive has, J_m N^2: a brushless
# rotor of about 1e-5 kg m^2 behind a 100:1 strain-wave gear reflects 0.1 kg m^2 (shoulder, arm_1 and arm_2), half
# that on the elbow's smaller motors, 0.01 kg m^2 on the wrist (3e-6 kg m^2 at about 60:1); a wheel motor of
# 2e-5 kg m^2 at about 30:1 reflects 0.02 kg m^2; the torso's lift, a motor on a lead screw, reflects about 10 kg.
# They are a parameter (DriveProfile.scaled): docs/velocity_interface.md measures the runs with them scaled.
#
# Acceleration: none given here, so each joint's command acceleration limit is derived from its drive
# (mobman.control.rows.command_accelerations.drive_accelerations): a share of what each joint's effort limit, less
# its Coulomb friction and its weight at the start posture, leaves for the inertia the motion asks of it.
#
# Velocity loop: a PI per joint at 40 rad/s, critically damped (mobman.control.servo); no public number either.
# Units: kg m^2 (revolute), kg (prismatic), rad/s.
drives:
  velocity_loop:
    bandwidth_rad_s: 40.0
    damping_ratio: 1.0
  joints:
    wheel_right_joint: {armature: 0.02}
    wheel_left_joint: {armature: 0.02}
    torso_lift_joint: {armature: 10.0}
    arm_1_joint: {armature: 0.1}
    arm_2_joint: {armature: 0.1}
    arm_3_joint: {armature: 0.05}
    arm_4_joint: {armature: 0.05}
    arm_5_joint: {armature: 0.01}
    arm_6_joint: {armature: 0.01}
    arm_7_joint: {armature: 0.01}
