"""rosbag2 bags in the MCAP storage format of ROS 2 Jazzy (``ros2 bag record -s mcap``), without ROS.

:mod:`.definitions` (``ros2msg`` schema text), :mod:`.qos` (offered QoS profiles in the
metadata's YAML form), :mod:`.metadata` (metadata.yaml), :mod:`.writer`, :mod:`.reader`,
:mod:`.reindex` (recover a bag whose recorder was killed). The ROS edge is
:mod:`cdpr_reconfig_ros.nodes.recorder` and :mod:`cdpr_reconfig_ros.nodes.replayer`.
"""
