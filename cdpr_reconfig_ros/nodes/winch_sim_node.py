"""``winch_sim_node``: the simulated winch cell (physics in :mod:`..plant`, control in :mod:`..execution`).

In the /cdpr namespace (``names.NAMESPACE``; relative names from :mod:`..names`). Subscribes
reconfiguration_plan (reliable, transient local) and, when ``auto_execute``, executes a plan only
when asked: it has a ``plan_id`` this cell has not taken before and was made after the node
started (unless ``execute_latched_on_start``). Serves the action execute_reconfiguration (a
plan whose id it has not taken, see below) and the service sim/inject_fault; publishes winch_states and
platform_pose every control tick and execution_status (transient local, with the plan's id) on
every change and at 2 Hz. Refuses to start while another node of its name runs in the domain,
and refuses plans while one appears later. Every callback is guarded: an exception is logged and
counted, never the end of the node.

Supervision: a plan runs only when the planner serving the cell vouches for it on verify_plan
(the rules of :mod:`..provenance`; ``drill_accept_unverified_plans`` for drills); a goal whose
action client is gone holds at the end of its step; a control loop that missed its ticks for
longer than ``watchdog_timeout`` holds in place; SIGINT/SIGTERM hold a running execution in
place and publish its final status before the node exits (:meth:`WinchSimNode.begin_stop`).
"""

from __future__ import annotations

import sys
import time
from functools import partial
from pathlib import Path

from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import InjectFault, VerifyPlan
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from .. import configuration as cfg
from .. import names
from ..cell.execution import DONE, EXECUTING, HOLDING, Cell, PlanExecution
from ..cell.model_error import FIELDS, ModelError, sigma_problem
from ..cell.setpoints import ExecutionSettings
from ..cell.winch_sim import WinchSimulation
from ..errors import InputError
from ..kinematics import Pose, unit_quaternion
from ..operation.provenance import Check, Refusal, refusal
from ..robot import load_robot
from ..scenario import load_scenario
from ..vocabulary import ExecutionState, Fault, Verdict
from . import conversions as conv
from . import graph
from .guard import CallbackGuard
from .markers import cell_markers
from .parameters import ParamSpec, declare, default_robot_file
from .qos import FEEDBACK, LATCHED, SERVICE, STATE, STATUS, STATUS_PERIOD
from .spin import run

FEEDBACK_PERIOD = 0.2  # s between progress feedbacks of the action
GRAPH_PERIOD = 1.0  # s between checks of the graph for a second node of this name
WATCH_PERIOD = 0.5  # s between checks that an action goal's client is still there (dead-man)
VERIFY_ATTEMPT = 0.5  # s one verify_plan call may take before it is sent again (a reply can be lost)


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


SETTINGS = ("ramp_time", "move_speed", "move_angular_speed", "max_pose_error", "max_orientation_error")


def load_model(params: dict):
    """Robot model and the start scenario named by the parameters; raises InputError."""
    robot_file = params["robot_file"] or default_robot_file()
    robot = load_robot(robot_file)
    scen_file = params["scenarios_file"] or str(Path(robot_file).with_name("scenarios.yaml"))
    return robot, load_scenario(robot, scen_file, params["scenario"])


def plan_steps(robot, msg: ReconfigurationPlan) -> list:
    """The library steps of a plan message, checked against the robot; raises InputError naming the field."""
    steps = conv.steps_of(msg)
    if not msg.success or not steps:
        raise InputError("plan", f"not a successful plan ({msg.message or 'no steps'})")
    for i, step in enumerate(steps):
        field = f"steps[{i}]"
        cfg.validate(robot, step.configuration, f"{field}.configuration")
        if step.cable is not None:
            cfg.validate(robot, (step.cable,), f"{field}.cable")
        if len(step.tensions) != len(step.configuration):
            raise InputError(f"{field}.tensions", f"{len(step.tensions)} tensions for {len(step.configuration)} cables")
        robot.require_inside(step.pose.position, f"{field}.pose.position")
    return steps


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time in ns."""
    return int(stamp.sec) * 10**9 + int(stamp.nanosec)


class WinchSimNode(Node):
    def __init__(self):
        super().__init__(names.WINCH_SIM_NODE, namespace=names.NAMESPACE)
        self.started_ns = self.get_clock().now().nanoseconds  # plans stamped before are not auto-executed
        self.guard = CallbackGuard(self)
        guarded = self.guard.wrap
        self.params = declare(self, PARAMETERS, guarded("parameters", self._apply_settings))
        self.fq_name = graph.require_single(self, self.params["single_instance_wait"])
        self.duplicate: str | None = None  # another node of this name seen on the graph since start
        robot, scenario = load_model(self.params)
        self.params.update(declare(self, start_specs(scenario)))
        cables = cfg.parse_cables(self.params["initial_configuration"], "parameter initial_configuration")
        pose = Pose(
            tuple(self.params["initial_position"]),
            unit_quaternion(self.params["initial_orientation"], "parameter initial_orientation"),
        )
        n = self.params["max_cables"] or robot.max_cables
        self.dt = 1.0 / self.params["rate"]
        error = ModelError(**{name: self.params[f"model_error_{name}"] for name in (*FIELDS, "seed")})
        sim = WinchSimulation.start(robot, n, cables, pose, error)
        self.cell = Cell(sim, self._settings(self.params), self.dt)
        self.taken: dict[str, PlanExecution] = {}  # plan_id -> the execution this cell made of it (at most once)
        self.plan_id = ""  # the plan being or last executed
        self.stopping: str | None = None  # why the node stops (begin_stop), None while it serves
        self.goals = 0  # action goals being served (their coroutines run)
        self._last_tick: float | None = None  # monotonic time of the last control tick [s]
        self.plan_topic = self.resolve_topic_name(names.RECONFIGURATION_PLAN)
        self.states_pub = self.create_publisher(WinchStates, names.WINCH_STATES, STATE)
        self.pose_pub = self.create_publisher(PoseStamped, names.PLATFORM_POSE, STATE)
        self.status_pub = self.create_publisher(ExecutionStatus, names.EXECUTION_STATUS, STATUS)
        self.marker_pub = self.create_publisher(MarkerArray, names.MARKERS, STATE)
        rate, markers = self.params["rate"], self.params["marker_rate"]
        self.marker_every = 0 if markers <= 0 else max(1, round(rate / markers))  # ticks between markers
        self.ticks = 0
        self._tick_waiters: list[Future] = []  # see _next_tick
        self._last_status, self._last_status_time = None, 0.0
        self.create_timer(
            self.dt,
            guarded("tick", self._tick, self._tick_failed),
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        services = ReentrantCallbackGroup()
        self.verifier = self.create_client(VerifyPlan, names.VERIFY_PLAN, qos_profile=SERVICE, callback_group=services)
        self.feedback_topic = self.resolve_topic_name(names.EXECUTE_RECONFIGURATION) + "/_action/feedback"
        if self.params["single_instance_wait"] > 0:
            self.create_timer(GRAPH_PERIOD, guarded("graph", self._watch_graph), callback_group=services)
        self.create_subscription(
            ReconfigurationPlan,
            names.RECONFIGURATION_PLAN,
            guarded("plan", self._on_plan),
            LATCHED,
            callback_group=services,
        )
        self.create_service(
            InjectFault,
            names.INJECT_FAULT,
            guarded("inject_fault", self._on_fault, self._fault_failed),
            callback_group=services,
        )
        self.action = ActionServer(
            self,
            ExecuteReconfiguration,
            names.EXECUTE_RECONFIGURATION,
            guarded("execute", self._execute, self._execute_failed),
            goal_callback=lambda _: GoalResponse.ACCEPT,
            cancel_callback=lambda _: CancelResponse.ACCEPT,
            callback_group=services,
            feedback_pub_qos_profile=FEEDBACK,
        )
        self.get_logger().info(
            f"winch_sim_node ready: {self.fq_name}, {n} winches, {cfg.format_cables(cfg.canonical(cables))} at "
            f"{list(pose.position)} m, {self.params['rate']:g} Hz"
            + ("" if error.exact else f", model error {error} (the cell is not its robot file)")
        )

    # -- error replies of the guarded callbacks --------------------------------------------------
    def _tick_failed(self, exc: Exception) -> None:
        if self.cell.execution is not None:
            self.cell.execution.fault(f"execution stopped: internal error in the control tick: {exc}")

    def _fault_failed(self, exc: Exception, request, response):
        response.success, response.message = False, f"internal error: {type(exc).__name__}: {exc}"
        return response

    def _execute_failed(self, exc: Exception, goal_handle):
        result = ExecuteReconfiguration.Result(failed_step=-1)
        return self._finish(goal_handle, result, None, f"internal error: {type(exc).__name__}: {exc}", aborted=True)

    def _watch_graph(self) -> None:
        other = graph.duplicate_of(self, self.fq_name)
        if other == self.duplicate:
            return
        if other:
            self.get_logger().error(f"{other}: plans are refused while it is there (both would execute them)")
        else:
            self.get_logger().info(f"the other {self.fq_name} left the graph; plans are accepted again")
        self.duplicate = other

    # -- parameters -------------------------------------------------------------------------------
    @staticmethod
    def _settings(values: dict) -> ExecutionSettings:
        return ExecutionSettings(**{k: float(values[k]) for k in SETTINGS})

    def _apply_settings(self, changed: dict):
        settings = self._settings({**self.params, **changed})
        self.params.update(changed)
        self.cell.settings = settings
        if self.cell.execution is not None:
            self.cell.execution.settings = settings

    # -- the control tick -----------------------------------------------------------------------
    def _tick(self):
        waiters, self._tick_waiters = self._tick_waiters, []
        for tick in waiters:  # resumed after this callback (one thread), also when it raises
            tick.set_result(None)
        stamp = self.get_clock().now().to_msg()
        frame = self.params["frame_id"]
        self.ticks += 1
        self._watchdog()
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

    def _watchdog(self) -> None:
        """Hold the execution in place when the control loop missed its ticks for longer than
        ``watchdog_timeout`` (the process was stopped, starved or blocked): nothing moves on by itself
        after such a gap, the plan is over and a new one is needed."""
        now = time.monotonic()
        gap, self._last_tick = (0.0 if self._last_tick is None else now - self._last_tick), now
        running = self.cell.running
        if running is None or gap <= self.params["watchdog_timeout"]:
            return
        running.hold(
            f"holding in place in step {running.index}: the control loop missed its ticks for {gap:.2f} s "
            f"(watchdog_timeout {self.params['watchdog_timeout']:g} s); the plan is over, request a new one"
        )
        self.get_logger().error(running.message)

    def begin_stop(self, why: str):
        """The node's stop (:func:`.spin.run`): hold a running execution in place, refuse new plans;
        done once every action goal has its result and a tick has published the final status."""
        self.stopping = f"winch_sim_node is stopping ({why})"
        running = self.cell.running
        if running is not None:
            running.hold(f"holding in place in step {running.index}: {self.stopping}")
            self.get_logger().warning(running.message)
        else:
            self.cell.idle_message = f"idle: {self.stopping}"
        ticks = self.ticks
        return lambda: self.goals == 0 and self.ticks > ticks

    def _next_tick(self) -> Future:
        """A future the next control tick completes (what the action's coroutine waits on)."""
        tick = Future()
        self._tick_waiters.append(tick)
        return tick

    def _publish_status(self, status, stamp):
        key = (self.plan_id, status.state, status.step_index, status.steps_completed, status.message)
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
        msg.plan_id = self.plan_id
        self.status_pub.publish(msg)

    # -- plans ------------------------------------------------------------------------------------
    async def _start(self, plan_msg: ReconfigurationPlan):
        """Start executing a plan message (at most once per plan_id, only one its planner vouches
        for); returns (execution or None, message)."""
        plan_id = plan_msg.plan_id
        name = f"plan {plan_id}" if plan_id else "plan (without plan_id)"
        why = self._not_startable(plan_id)
        if why is None:
            problem = await self._provenance(plan_msg)
            why = str(problem) if problem else self._not_startable(plan_id)  # again: it took a while
        if why:
            return None, f"{name} refused: {why}"
        try:
            execution = self.cell.execute(plan_steps(self.cell.sim.robot, plan_msg))
        except InputError as exc:
            return None, f"{name} refused: {exc}"
        if plan_id:
            self.taken[plan_id] = execution
        self.plan_id = plan_id
        return execution, execution.message

    def _not_startable(self, plan_id: str) -> str | None:
        """Why no plan of this id can start now (taken before, a duplicate node, stopping), or None."""
        if plan_id in self.taken:
            return f"this cell took it before ({self.taken[plan_id].message}); a plan is executed at most once"
        if self.duplicate:
            return f"{self.duplicate} (both would execute it)"
        return self.stopping

    async def _provenance(self, msg: ReconfigurationPlan) -> Refusal | None:
        """The provenance rule the plan breaks (:mod:`..provenance`), asking the planner when it must."""
        robot, drill = self.cell.sim.robot.name, self.params["drill_accept_unverified_plans"]
        check, unanswered = None, ""
        if not drill and msg.plan_id and msg.robot_name == robot:
            check, unanswered = await self._ask_planner(msg)
        return refusal(robot, msg.robot_name, msg.plan_id, check, self.params["plan_max_age"], drill, unanswered)

    async def _ask_planner(self, msg: ReconfigurationPlan) -> tuple[Check | None, str]:
        """The planner's answer on verify_plan within ``verify_timeout`` (a call whose reply is lost
        is sent again), or (None, why there is none)."""
        timeout = self.params["verify_timeout"]
        deadline, asked = time.monotonic() + timeout, False
        while time.monotonic() < deadline:
            if not self.verifier.service_is_ready():
                await self._next_tick()
                continue
            asked, future = True, self.verifier.call_async(VerifyPlan.Request(plan=msg))
            attempt_end = min(deadline, time.monotonic() + VERIFY_ATTEMPT)
            while not future.done() and time.monotonic() < attempt_end:
                await self._next_tick()
            if not future.done():
                self.verifier.remove_pending_request(future)
                continue
            answer = future.result()
            if answer.verdict not in set(Verdict):
                return None, f"the planner answered the unknown verdict {answer.verdict}"
            return Check(Verdict(answer.verdict), float(answer.age)), ""
        service = self.resolve_service_name(names.VERIFY_PLAN)
        if asked:
            return None, f"the planner did not answer on {service} within {timeout:g} s (verify_timeout)"
        return None, f"no planner serves {service}"

    def _not_auto_executed(self, msg: ReconfigurationPlan) -> str | None:
        """Why a plan from the topic is not executed on its own, or None."""
        if not msg.plan_id:
            return "it has no plan_id (a plan without an identity could run twice); execute it through the action"
        age = (self.started_ns - stamp_ns(msg.header.stamp)) / 1e9
        if age > 0 and not self.params["execute_latched_on_start"]:
            return (
                f"it was made {age:.1f} s before this node started (a latched plan of an earlier run) and "
                "execute_latched_on_start is false; execute it through the action if it is wanted"
            )
        return None

    async def _on_plan(self, msg: ReconfigurationPlan):
        name = f"plan {msg.plan_id or '(without plan_id)'}"
        if not self.params["auto_execute"]:
            self.get_logger().info(f"{name} received ({len(msg.steps)} steps); auto_execute is false, not executed")
            return
        why = self._not_auto_executed(msg)
        if why:
            self.get_logger().warning(f"{name} on {self.plan_topic} not auto-executed: {why}")
            self.cell.idle_message = f"idle: {name} not auto-executed: {why}"
            return
        execution, message = await self._start(msg)
        if execution is None:
            self.cell.idle_message = f"idle: {message}"
            self.get_logger().warning(f"{name} on {self.plan_topic} not executed: {message}")
        else:
            self.get_logger().info(f"executing {name} from the topic ({len(msg.steps)} steps): {message}")

    async def _execute(self, goal_handle):
        """The action: start the plan, then once per control tick send the new step reports (and
        the status every FEEDBACK_PERIOD) until the execution ends."""
        self.goals += 1
        try:
            return await self._serve(goal_handle)
        finally:
            self.goals -= 1

    async def _serve(self, goal_handle):
        result = ExecuteReconfiguration.Result(failed_step=-1)
        execution, message = await self._start(goal_handle.request.plan)
        if execution is None:
            return self._finish(goal_handle, result, None, message, aborted=True)
        sent, last_feedback, last_watch = 0, 0.0, time.monotonic()
        watchers = self._goal_clients()
        while self.context.ok():  # a shutdown signal ends the wait (the process exits)
            if goal_handle.is_cancel_requested:
                execution.cancel()
            if time.monotonic() - last_watch >= WATCH_PERIOD:
                last_watch, present = time.monotonic(), self._goal_clients()
                if watchers and not watchers & present:
                    execution.stop_at_step_end(HOLDING, "held: the goal's client is gone (dead-man)")
                watchers = watchers or present  # its client, seen late under a slow discovery
            reports, status, state = list(execution.reports), execution.status(), execution.state
            for report in reports[sent:]:
                goal_handle.publish_feedback(conv.report_feedback(report, status.step_count))
            sent = len(reports)
            if state != EXECUTING:
                break
            if time.monotonic() - last_feedback >= FEEDBACK_PERIOD:
                goal_handle.publish_feedback(conv.status_feedback(status))
                last_feedback = time.monotonic()
            await self._next_tick()
        else:
            return result
        # a tick before the result: the client drops feedback that arrives after it (rclpy removes
        # the goal's feedback callback with the result), and the last step's reports just went out
        await self._next_tick()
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

    def _goal_clients(self) -> set[bytes]:
        """The endpoints subscribed to the action's feedback now: every action client has one, so
        the goal's client is among those there when it sent the goal (lost on exit or lease expiry)."""
        return {bytes(info.endpoint_gid) for info in self.get_subscriptions_info_by_topic(self.feedback_topic)}

    def _finish(self, goal_handle, result, state, message, cancelled=False, aborted=False):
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
            response.message = self.cell.inject(int(request.winch_id), kinds[request.fault])
            response.success = True
            self.get_logger().warning(f"fault injected: {response.message}")
        except InputError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().info(f"inject_fault refused: {exc}")
        return response


def main(args=None) -> int:
    """Console script ``winch_sim_node``: exit 0 on SIGINT/SIGTERM, 2 on bad parameters or files."""
    return run(WinchSimNode, "winch_sim_node", args)


if __name__ == "__main__":
    sys.exit(main())
