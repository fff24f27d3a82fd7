"""Start planner_node and winch_sim_node with config/nodes.yaml (or params_file:=FILE) in the
namespace /cdpr (or namespace:=/other, e.g. a second cell next to the first in one domain).

    ros2 launch cdpr_reconfig_ros reconfiguration.launch.py [params_file:=/path/to/nodes.yaml] [namespace:=/cdpr]

Without ``launch`` (the pip toolchain) the same is ``cdpr-reconfig bringup [--params FILE]``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from cdpr_reconfig_ros import names
from launch import LaunchDescription


def generate_launch_description():
    default = os.path.join(get_package_share_directory("cdpr_reconfig_ros"), "config", "nodes.yaml")
    params, namespace = LaunchConfiguration("params_file"), LaunchConfiguration("namespace")
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file", default_value=default, description="ROS 2 parameter file of both nodes"
            ),
            DeclareLaunchArgument(
                "namespace", default_value=names.NAMESPACE, description="namespace of both nodes and their names"
            ),
            Node(
                package="cdpr_reconfig_ros",
                executable="planner_node",
                name=names.PLANNER_NODE,
                namespace=namespace,
                parameters=[params],
                output="screen",
            ),
            Node(
                package="cdpr_reconfig_ros",
                executable="winch_sim_node",
                name=names.WINCH_SIM_NODE,
                namespace=namespace,
                parameters=[params],
                output="screen",
            ),
        ]
    )
