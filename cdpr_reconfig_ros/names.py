"""The package's ROS 2 names, defined once (no ROS imports).

Nodes create their endpoints with the *relative* names below; they are resolved in the node's
namespace, which is :data:`NAMESPACE` unless remapped (``--ros-args -r __ns:=/other``). Clients
outside a node of ours (operator commands, recorder, replayer, tests) use :func:`absolute`.
"""

from __future__ import annotations

NAMESPACE = "/cdpr"

# topics
WINCH_STATES = "winch_states"
PLATFORM_POSE = "platform_pose"
ESTIMATED_POSE = "estimated_pose"
EXECUTION_STATUS = "execution_status"
RECONFIGURATION_PLAN = "reconfiguration_plan"
ROBOT_DESCRIPTION = "robot_description"
MARKERS = "markers"
# services and actions
PLAN_RECONFIGURATION = "plan_reconfiguration"
INJECT_FAULT = "sim/inject_fault"
EXECUTE_RECONFIGURATION = "execute_reconfiguration"
VERIFY_PLAN = "verify_plan"
# nodes (the two servers, then the short-lived client nodes of the command line)
PLANNER_NODE = "planner_node"
WINCH_SIM_NODE = "winch_sim_node"
CELL_CONTROLLER_NODE = "cell_controller"
REQUEST_NODE = "cdpr_reconfig_request"
STATUS_NODE = "cdpr_reconfig_status"
EXECUTE_NODE = "cdpr_reconfig_execute"
PLAN_LISTENER_NODE = "cdpr_reconfig_plan"
RECORDER_NODE = "cdpr_reconfig_recorder"
REPLAY_NODE = "cdpr_reconfig_replay"
LIVE_NODE = "cdpr_reconfig_live"


def absolute(name: str, namespace: str = NAMESPACE) -> str:
    """``name`` resolved in ``namespace``: ``absolute("winch_states")`` is ``/cdpr/winch_states``."""
    return f"{namespace.rstrip('/')}/{name}"
