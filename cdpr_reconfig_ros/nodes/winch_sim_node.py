"""``winch_sim_node``: the simulated winch cell (physics in :mod:`..plant`, control in :mod:`..execution`).

Subscribes /cdpr/reconfiguration_plan (reliable, transient local) and executes each new plan when
``auto_execute``; serves the action /cdpr/execute_reconfiguration and the service
/cdpr/sim/inject_fault; publishes /cdpr/winch_states and /cdpr/platform_pose every control tick
and /cdpr/execution_status (transient local) on every change and at 2 Hz.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import InjectFault
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from .. import configuration as cfg
from ..errors import InputError
from ..execution import DONE, EXECUTING, Cell, ExecutionSettings
from ..kinematics import Pose, unit_quaternion
from ..robot import load_robot
from ..scenario import load_scenario
from ..vocabulary import ExecutionState, Fault
from ..winch_sim import WinchSimulation
from . import conversions as conv
from .markers import cell_markers
from .parameters import ParamSpec, declare, default_robot_file
from .qos import FEEDBACK, LATCHED, STATE, STATUS
from .spin import run

STATUS_PERIOD = 0.5  # s between status publications when nothing changes
FEEDBACK_PERIOD = 0.2  # s between progress feedbacks of the action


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
    ParamSpec("auto_execute", True, "execute every new plan received on /cdpr/reconfiguration_plan"),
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


SETTINGS = ("ramp_time", "move_speed", "move_angular_speed", "max_pose_error", "max_orientation_error")


def load_model(params: dict):
    """Robot model and the start scenario named by the parameters; raises InputError."""
    robot_file = params["robot_file"] or default_robot_file()
    robot = load_robot(robot_file)
    scen_file = params["scenarios_file"] or str(Path(robot_file).with_name("scenarios.yaml"))
    return robot, load_scenario(robot, scen_file, params["scenario"])


class WinchSimNode(Node):
    def __init__(self):
        super().__init__("winch_sim_node")
        self.lock = threading.RLock()
        self.params = declare(self, PARAMETERS, self._apply_settings)
        robot, scenario = load_model(self.params)
        self.params.update(declare(self, start_specs(scenario)))
        cables = cfg.parse_cables(self.params["initial_configuration"], "parameter initial_configuration")
        pose = Pose(
            tuple(self.params["initial_position"]),
            unit_quaternion(self.params["initial_orientation"], "parameter initial_orientation"),
        )
        n = self.params["max_cables"] or robot.max_cables
        self.dt = 1.0 / self.params["rate"]
        self.cell = Cell(WinchSimulation.start(robot, n, cables, pose), self._settings(self.params), self.dt)
        self.states_pub = self.create_publisher(WinchStates, "/cdpr/winch_states", STATE)
        self.pose_pub = self.create_publisher(PoseStamped, "/cdpr/platform_pose", STATE)
        self.status_pub = self.create_publisher(ExecutionStatus, "/cdpr/execution_status", STATUS)
        self.marker_pub = self.create_publisher(MarkerArray, "/cdpr/markers", STATE)
        rate, markers = self.params["rate"], self.params["marker_rate"]
        self.marker_every = 0 if markers <= 0 else max(1, round(rate / markers))  # ticks between markers
        self.ticks = 0
        self._last_status, self._last_status_time = None, 0.0
        self.create_timer(self.dt, self._tick, callback_group=MutuallyExclusiveCallbackGroup())
        services = ReentrantCallbackGroup()
        self.create_subscription(
            ReconfigurationPlan, "/cdpr/reconfiguration_plan", self._on_plan, LATCHED, callback_group=services
        )
        self.create_service(InjectFault, "/cdpr/sim/inject_fault", self._on_fault, callback_group=services)
        self.action = ActionServer(
            self,
            ExecuteReconfiguration,
            "/cdpr/execute_reconfiguration",
            self._execute,
            goal_callback=lambda _: GoalResponse.ACCEPT,
            cancel_callback=lambda _: CancelResponse.ACCEPT,
            callback_group=services,
            feedback_pub_qos_profile=FEEDBACK,
        )
        self.get_logger().info(
            f"winch_sim_node ready: {n} winches, {cfg.format_cables(cfg.canonical(cables))} at "
            f"{list(pose.position)} m, {self.params['rate']:g} Hz"
        )

    # -- parameters -------------------------------------------------------------------------------
    @staticmethod
    def _settings(values: dict) -> ExecutionSettings:
        return ExecutionSettings(**{k: float(values[k]) for k in SETTINGS})

    def _apply_settings(self, changed: dict):
        with self.lock:
            self.params.update(changed)
            self.cell.settings = self._settings(self.params)
            if self.cell.execution is not None:
                self.cell.execution.settings = self.cell.settings

    # -- the control tick -----------------------------------------------------------------------
    def _tick(self):
        stamp = self.get_clock().now().to_msg()
        frame = self.params["frame_id"]
        self.ticks += 1
        with self.lock:
            self.cell.tick()
            readings = self.cell.sim.readings(self.dt)
            pose = self.cell.sim.pose
            status = self.cell.status()
            if self.marker_every and self.ticks % self.marker_every == 0:
                header = Header(stamp=stamp, frame_id=frame)
                self.marker_pub.publish(cell_markers(self.cell.sim.robot, self.cell.sim, status, header))
        msg = WinchStates(winches=[conv.winch_msg(r) for r in readings])
        msg.header.stamp, msg.header.frame_id = stamp, frame
        self.states_pub.publish(msg)
        pose_msg = PoseStamped(pose=conv.pose_msg(pose))
        pose_msg.header.stamp, pose_msg.header.frame_id = stamp, frame
        self.pose_pub.publish(pose_msg)
        self._publish_status(status, stamp)

    def _publish_status(self, status, stamp):
        key = (status.state, status.step_index, status.steps_completed, status.message)
        now = time.monotonic()
        if key == self._last_status and now - self._last_status_time < STATUS_PERIOD:
            return
        if key != self._last_status:
            self.get_logger().info(
                f"[{status.state}] step {status.step_index}/{max(status.step_count - 1, 0)}: {status.message}"
            )
        self._last_status, self._last_status_time = key, now
        msg = conv.status_msg(status)
        msg.header.stamp, msg.header.frame_id = stamp, self.params["frame_id"]
        self.status_pub.publish(msg)

    # -- plans ------------------------------------------------------------------------------------
    def _start(self, plan_msg: ReconfigurationPlan):
        """Start executing a plan message; returns (execution or None, message)."""
        try:
            steps = conv.steps_of(plan_msg)
            if not plan_msg.success or not steps:
                raise InputError("plan", f"not a successful plan ({plan_msg.message or 'no steps'})")
            with self.lock:
                execution = self.cell.execute(steps)
        except InputError as exc:
            return None, str(exc)
        return execution, execution.message

    def _on_plan(self, msg: ReconfigurationPlan):
        if not self.params["auto_execute"]:
            self.get_logger().info(f"plan received ({len(msg.steps)} steps); auto_execute is false, not executed")
            return
        execution, message = self._start(msg)
        if execution is None:
            self.get_logger().warning(f"plan on /cdpr/reconfiguration_plan not executed: {message}")
        else:
            self.get_logger().info(
                f"executing plan from /cdpr/reconfiguration_plan ({len(msg.steps)} steps): {message}"
            )

    def _execute(self, goal_handle):
        result = ExecuteReconfiguration.Result(failed_step=-1)
        execution, message = self._start(goal_handle.request.plan)
        if execution is None:
            return self._finish(goal_handle, result, None, message, aborted=True)
        sent, last_feedback = 0, 0.0
        while True:
            with self.lock:
                if goal_handle.is_cancel_requested:
                    execution.cancel()
                reports, status, state = list(execution.reports), execution.status(), execution.state
            for report in reports[sent:]:
                goal_handle.publish_feedback(conv.report_feedback(report, status.step_count))
            sent = len(reports)
            if state != EXECUTING:
                break
            if time.monotonic() - last_feedback >= FEEDBACK_PERIOD:
                goal_handle.publish_feedback(conv.status_feedback(status))
                last_feedback = time.monotonic()
            time.sleep(self.dt / 2)
        if state != DONE:
            result.failed_step = int(status.step_index)
        return self._finish(
            goal_handle,
            result,
            state,
            execution.message,
            cancelled=goal_handle.is_cancel_requested and state != DONE,
            aborted=state != DONE,
        )

    def _finish(self, goal_handle, result, state, message, cancelled=False, aborted=False):
        with self.lock:
            result.final_configuration = conv.cables_msg(self.cell.sim.configuration())
            result.final_pose = conv.pose_msg(self.cell.sim.pose)
        result.final_state = ExecutionState.of(state) if state else ExecutionStatus.STATE_REFUSED
        result.success, result.message = state == DONE, message
        if cancelled:
            goal_handle.canceled()
        elif aborted:
            goal_handle.abort()
        else:
            goal_handle.succeed()
        self.get_logger().info(f"action result: {'success' if result.success else 'failed'}: {message}")
        return result

    # -- faults -----------------------------------------------------------------------------------
    def _on_fault(self, request, response):
        kinds = {f: f.label for f in (Fault.CABLE_BREAK, Fault.WINCH_JAM)}  # InjectFault.Request.FAULT_*
        try:
            if request.fault not in kinds:
                raise InputError("fault", f"unknown fault {request.fault} (1 = cable break, 2 = winch jam)")
            with self.lock:
                response.message = self.cell.inject(int(request.winch_id), kinds[request.fault])
            response.success = True
            self.get_logger().warning(f"fault injected: {response.message}")
        except InputError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().info(f"inject_fault refused: {exc}")
        return response


def main(args=None) -> int:
    """Console script ``winch_sim_node``: exit 0 on SIGINT/SIGTERM, 2 on bad parameters or files."""
    return run(WinchSimNode, "winch_sim_node", args, threads=4)


if __name__ == "__main__":
    sys.exit(main())
