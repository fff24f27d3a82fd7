"""Start planner_node and winch_sim_node with config/nodes.yaml (or params_file:=FILE).

    ros2 launch cdpr_reconfig_ros reconfiguration.launch.py [params_file:=/path/to/nodes.yaml]

Without ``launch`` (the pip toolchain) the same is ``cdpr-reconfig bringup [--params FILE]``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    default = os.path.join(get_package_share_directory("cdpr_reconfig_ros"), "config", "nodes.yaml")
    params = LaunchConfiguration("params_file")
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file", default_value=default, description="ROS 2 parameter file of both nodes"
            ),
            Node(
                package="cdpr_reconfig_ros",
                executable="planner_node",
                name="planner_node",
                parameters=[params],
                output="screen",
            ),
            Node(
                package="cdpr_reconfig_ros",
                executable="winch_sim_node",
                name="winch_sim_node",
                parameters=[params],
                output="screen",
            ),
        ]
    )
