"""ROS 2 without a ROS install: mobman's messages, nodes and bags on ROS 2's wire format.

* :mod:`mobman.ros2.messages`: the ROS 2 messages as the DDS types a ROS 2 node sends (Eclipse Cyclone DDS).
* :mod:`mobman.ros2.bag`: runs written as rosbag2 files in MCAP.
"""
