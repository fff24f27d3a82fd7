"""``winch_sim_node``'s interface, declared: its endpoints and parameters (what the node creates
and docs/nodes.md lists), and the start state they name."""

from __future__ import annotations

from functools import partial
from pathlib import Path

from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import InjectFault, VerifyPlan
from geometry_msgs.msg import PoseStamped
from visualization_msgs.msg import MarkerArray

from .. import configuration as cfg
from .. import names
from ..cell.model_error import FIELDS, sigma_problem
from ..robot import load_robot
from ..scenario import load_scenario
from . import api, graph
from .parameters import ParamSpec, default_robot_file
from .qos import FEEDBACK, LATCHED, SERVICE, STATE, STATUS

FEEDBACK_PERIOD = 0.2  # s between progress feedbacks of the action
GRAPH_PERIOD = 1.0  # s between checks of the graph for a second node of this name
WATCH_PERIOD = 0.5  # s between checks that an action goal's client is still there (dead-man)
VERIFY_ATTEMPT = 0.5  # s one verify_plan call may take before it is sent again (a reply can be lost)


class Endpoints(api.Table):
    """winch_sim_node's endpoints, relative to its namespace: what ``__init__`` creates and docs/nodes.md lists."""

    winch_states = api.publisher(names.WINCH_STATES, WinchStates, STATE)
    platform_pose = api.publisher(names.PLATFORM_POSE, PoseStamped, STATE)
    execution_status = api.publisher(names.EXECUTION_STATUS, ExecutionStatus, STATUS)
    markers = api.publisher(names.MARKERS, MarkerArray, STATE)
    reconfiguration_plan = api.subscription(names.RECONFIGURATION_PLAN, ReconfigurationPlan, LATCHED)
    inject_fault = api.service(names.INJECT_FAULT, InjectFault)
    verify_plan = api.client(names.VERIFY_PLAN, VerifyPlan, SERVICE)
    execute_reconfiguration = api.action_server(names.EXECUTE_RECONFIGURATION, ExecuteReconfiguration, FEEDBACK)


PARAMETERS = [
    ParamSpec("robot_file", "", "robot model YAML ('' = the installed config/copacabana.yaml)", read_only=True),
    ParamSpec("scenarios_file", "", "scenarios YAML ('' = scenarios.yaml beside the robot file)", read_only=True),
    ParamSpec(
        "scenario",
        "experiment_1",
        "scenario whose initial configuration and pose are the default start state",
        read_only=True,
    ),
    ParamSpec("max_cables", 0, "number of winches m_max (0 = the robot file's max_cables)", 0, 64, read_only=True),
    ParamSpec("frame_id", "world", "frame of the published poses and states (the robot's K0)", read_only=True),
    ParamSpec("rate", 50.0, "control and publication rate [Hz]", 1.0, 500.0, read_only=True),
    ParamSpec(
        "marker_rate",
        10.0,
        "publication rate of /cdpr/markers [Hz] (at most the control rate; 0: off)",
        0.0,
        500.0,
        read_only=True,
    ),
    ParamSpec("ramp_time", 1.0, "duration of each attach/detach tension ramp [s]", 0.01, 600.0),
    ParamSpec("move_speed", 0.5, "platform speed along a move [m/s]", 0.001, 10.0),
    ParamSpec("move_angular_speed", 0.5, "platform angular speed along a move [rad/s]", 0.001, 10.0),
    ParamSpec(
        "max_pose_error", 0.005, "hold when the platform is farther than this from the planned pose [m]", 1e-6, 1.0
    ),
    ParamSpec("max_orientation_error", 0.01, "hold beyond this angle from the planned orientation [rad]", 1e-6, 3.2),
    ParamSpec(
        "auto_execute",
        True,
        "execute plans received on /cdpr/reconfiguration_plan: only a plan with a plan_id this node has not "
        "taken before and a header.stamp after the node started (see execute_latched_on_start)",
    ),
    ParamSpec(
        "execute_latched_on_start",
        False,
        "with auto_execute, also execute a plan on /cdpr/reconfiguration_plan stamped before this node "
        "started (the latched plan of an earlier run)",
        read_only=True,
    ),
    ParamSpec(
        "plan_max_age",
        60.0,
        "a plan the planner issued longer ago than this [s] is refused as stale (provenance rule 'stale')",
        0.1,
        86400.0,
    ),
    ParamSpec(
        "verify_timeout",
        2.0,
        "how long [s] the planner may take to vouch for a plan on /cdpr/verify_plan before the plan is refused",
        0.1,
        60.0,
    ),
    ParamSpec(
        "drill_accept_unverified_plans",
        False,
        "drills on the simulation only: execute plans no planner vouches for (replayed, hand-made, stale); "
        "robot_name is still checked",
        read_only=True,
    ),
    ParamSpec(
        "watchdog_timeout",
        1.0,
        "a control loop that misses its ticks for longer than this [s] holds the execution in place",
        0.05,
        60.0,
    ),
    graph.SINGLE_INSTANCE_WAIT,
    *(
        ParamSpec(
            f"model_error_{name}",
            0.0,
            f"model error: {what} (0 = the cell is its robot file)",
            read_only=True,
            check=partial(sigma_problem, name),
        )
        for name, what in zip(
            FIELDS,
            (
                "sigma of every frame anchor coordinate [m]",
                "sigma of every platform anchor coordinate [m]",
                "relative sigma of the platform mass",
                "relative sigma of the cables' E*A",
                "sigma of each winch's encoder offset [m]",
            ),
            strict=True,
        )
    ),
    ParamSpec("model_error_seed", 0, "seed of the model error's draw", 0, 2**31 - 1, read_only=True),
]


def start_specs(scenario) -> list[ParamSpec]:
    """The start-state parameters; their defaults are the scenario's initial state."""
    pose = scenario.initial_pose
    return [
        ParamSpec(
            "initial_configuration",
            cfg.format_cables(scenario.initial),
            "start configuration 'a:b,...'",
            read_only=True,
        ),
        ParamSpec(
            "initial_position",
            [float(x) for x in pose.position],
            "start position [x, y, z] [m], K0",
            read_only=True,
            check=lambda v: None if len(v) == 3 else f"expected 3 numbers, got {list(v)}",
        ),
        ParamSpec(
            "initial_orientation",
            [float(x) for x in pose.orientation],
            "start orientation quaternion [x, y, z, w]",
            read_only=True,
            check=lambda v: None if len(v) == 4 else f"expected 4 numbers, got {list(v)}",
        ),
    ]


def default_start_specs() -> list[ParamSpec]:
    """:func:`start_specs` of the scenario the default parameters name (what ``--help`` and
    docs/nodes.md show); raises InputError."""
    return start_specs(load_model({spec.name: spec.default for spec in PARAMETERS})[1])


SETTINGS = ("ramp_time", "move_speed", "move_angular_speed", "max_pose_error", "max_orientation_error")


def load_model(params: dict):
    """Robot model and the start scenario named by the parameters; raises InputError."""
    robot_file = params["robot_file"] or default_robot_file()
    robot = load_robot(robot_file)
    scen_file = params["scenarios_file"] or str(Path(robot_file).with_name("scenarios.yaml"))
    return robot, load_scenario(robot, scen_file, params["scenario"])
