"""``planner_node``'s interface, declared: its endpoints and parameters (what the node creates and
docs/nodes.md lists)."""

from __future__ import annotations

from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import PlanReconfiguration, VerifyPlan
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String

from .. import names
from ..operation.current_state import FORCE_TOLERANCE
from ..operation.state_input import LENGTH_RESIDUAL_TOLERANCE
from ..operation.state_intake import (
    CABLE_LENGTH_SLACK,
    MAX_CABLE_SPEED,
    MAX_STAMP_LEAD,
)
from ..robot import OBJECTIVES
from . import api, graph
from .parameters import ParamSpec
from .qos import LATCHED, SERVICE, STATE, STATUS


class Endpoints(api.Table):
    """planner_node's endpoints, relative to its namespace: what ``__init__`` creates and docs/nodes.md lists."""

    estimated_pose = api.publisher(names.ESTIMATED_POSE, PoseStamped, STATE)
    reconfiguration_plan = api.publisher(names.RECONFIGURATION_PLAN, ReconfigurationPlan, LATCHED)
    robot_description = api.publisher(names.ROBOT_DESCRIPTION, String, LATCHED)
    winch_states = api.subscription(names.WINCH_STATES, WinchStates, STATE)
    execution_status = api.subscription(names.EXECUTION_STATUS, ExecutionStatus, STATUS)
    plan_reconfiguration = api.service(names.PLAN_RECONFIGURATION, PlanReconfiguration, SERVICE)
    verify_plan = api.service(names.VERIFY_PLAN, VerifyPlan, SERVICE)


PARAMETERS = [
    ParamSpec("robot_file", "", "robot model YAML ('' = the installed config/copacabana.yaml)", read_only=True),
    ParamSpec("max_cables", 0, "default m_max for requests with max_cables 0 (0 = the robot file's)", 0, 64),
    ParamSpec(
        "objective",
        "",
        "planner objective: any | tension-margin | eigenvalue-margin ('' = robot file's)",
        check=lambda v: None if v in ("",) + OBJECTIVES else f"must be '' or one of {', '.join(OBJECTIVES)}",
    ),
    ParamSpec("frame_id", "world", "frame of the published plan and estimated pose (the robot's K0)"),
    ParamSpec("state_timeout", 1.0, "a winch state older than this [s] is stale: requests are refused", 0.01, 3600.0),
    ParamSpec(
        "planning_budget",
        0.0,
        "wall-time limit of one request's search [s] (0 = the robot file's "
        "planner.budget_s); an exhausted budget answers ERROR_NO_PLAN saying so",
        0.0,
        3600.0,
    ),
    ParamSpec(
        "equilibrium_tolerance",
        FORCE_TOLERANCE,
        "allowed residual of the measured tensions' wrench at the estimated pose [N, N m per m]",
        1e-9,
        1e4,
    ),
    ParamSpec(
        "length_residual_tolerance",
        LENGTH_RESIDUAL_TOLERANCE,
        "a winch state whose pose fit misses the measured lengths by more [m rms] is rejected",
        1e-6,
        1.0,
    ),
    ParamSpec(
        "max_stamp_lead",
        MAX_STAMP_LEAD,
        "a winch state stamped further ahead of the planner's clock [s] is rejected",
        0.0,
        3600.0,
    ),
    ParamSpec(
        "max_stamp_age",
        0.0,
        "a winch state stamped further behind the planner's clock [s] is rejected (0 = state_timeout)",
        0.0,
        86400.0,
    ),
    ParamSpec(
        "max_cable_speed",
        MAX_CABLE_SPEED,
        "a winch state whose cable moved faster [m/s] since the last accepted one (+ cable_length_slack) is rejected",
        0.001,
        1000.0,
    ),
    ParamSpec(
        "cable_length_slack",
        CABLE_LENGTH_SLACK,
        "cable length change allowed beyond max_cable_speed [m]: one control tick of the fastest cable",
        0.0,
        10.0,
    ),
    graph.SINGLE_INSTANCE_WAIT,
    ParamSpec("queue_depth", 8, "requests that may wait while one is planned; more are answered ERROR_BUSY", 0, 1000),
]
