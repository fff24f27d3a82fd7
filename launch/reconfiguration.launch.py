"""Start planner_node and winch_sim_node with config/nodes.yaml (or params_file:=FILE) in the
namespace /cdpr (or namespace:=/other, e.g. a second cell next to the first in one domain).

    ros2 launch cdpr_reconfig_ros reconfiguration.launch.py [params_file:=/path/to/nodes.yaml] [namespace:=/cdpr]

A node that exits on its own is restarted as by ``cdpr-reconfig bringup`` (launch's respawn: at
most 5 times per node, 1 s after each exit; launch has no doubling back-off); exit code 2 (bad
parameters or a refused start) or a sixth exit shuts the launch down, naming the node and why.
The simulation gets 10 s from the stop signal to stop on its own before launch escalates to
SIGTERM (bringup stops it first and gives it 10 s; launch signals both nodes at once).

Without ``launch`` (the pip toolchain) the same is ``cdpr-reconfig bringup [--params FILE]``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, LogInfo, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.nodes.bringup import Respawn, restart_line
from launch import LaunchDescription

RESPAWN = Respawn()  # bringup's defaults: --respawn-limit 5, --respawn-delay 1
RESPAWN_OPTIONS = {"respawn": True, "respawn_delay": RESPAWN.delay, "respawn_max_retries": RESPAWN.limit}
SIM_STOP_TIMEOUT = "10"  # s from SIGINT to SIGTERM: the simulation holds its execution and reports


def on_exit(name: str):
    """The exit handler of one node: a line per restart; a Shutdown when it is not restarted."""
    restarts = []

    def handle(event, context):
        if context.is_shutdown:
            return None
        why = RESPAWN.refusal(event.returncode, len(restarts))
        if why is None:
            restarts.append(event.returncode)
            return [LogInfo(msg=restart_line(name, event.returncode, RESPAWN.delay, len(restarts), RESPAWN.limit))]
        reason = f"{name} exited with code {event.returncode}; not restarted: {why}"
        return [LogInfo(msg=reason), Shutdown(reason=reason)]

    return handle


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
                on_exit=on_exit(names.PLANNER_NODE),
                **RESPAWN_OPTIONS,
            ),
            Node(
                package="cdpr_reconfig_ros",
                executable="winch_sim_node",
                name=names.WINCH_SIM_NODE,
                namespace=namespace,
                parameters=[params],
                output="screen",
                on_exit=on_exit(names.WINCH_SIM_NODE),
                sigterm_timeout=SIM_STOP_TIMEOUT,
                **RESPAWN_OPTIONS,
            ),
        ]
    )
