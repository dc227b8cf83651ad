"""What a robot is made of; robot-specific knowledge lives here alone.

Parameter sets, the generated paper-robot URDF, the URDF loader for any differential-drive mobile manipulator, and the
named robots (the paper robot, TIAGo, arms mounted on the paper platform).
"""
