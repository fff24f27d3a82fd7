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

from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from geometry_msgs.msg import PoseStamped
from rclpy.action import CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Header

from .. import configuration as cfg
from .. import names
from ..cell.execution import DONE, EXECUTING, HOLDING, Cell
from ..cell.model_error import FIELDS, ModelError
from ..cell.setpoints import ExecutionSettings
from ..cell.supervision import ClientWatch, Watchdog
from ..cell.winch_sim import WinchSimulation
from ..errors import InputError
from ..kinematics import Pose, unit_quaternion
from ..operation.admission import PlanAdmission, checked_steps
from ..operation.provenance import Refusal
from ..vocabulary import ExecutionState, Fault
from . import conversions as conv
from . import graph
from .guard import CallbackGuard
from .markers import cell_markers
from .parameters import declare
from .qos import STATUS_PERIOD
from .spin import run
from .verifier import ask_planner
from .winch_sim_api import PARAMETERS, SETTINGS, Endpoints, default_start_specs, load_model, start_specs

FEEDBACK_PERIOD = 0.2  # s between progress feedbacks of the action
GRAPH_PERIOD = 1.0  # s between checks of the graph for a second node of this name
WATCH_PERIOD = 0.5  # s between checks that an action goal's client is still there (dead-man)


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
        self.admission = PlanAdmission(
            robot.name,
            self.started_ns,
            self.params["execute_latched_on_start"],
            self.params["drill_accept_unverified_plans"],
        )
        self.plan_id = ""  # the plan being or last executed
        self.stopping: str | None = None  # why the node stops (begin_stop), None while it serves
        self.goals = 0  # action goals being served (their coroutines run)
        self.watchdog = Watchdog(self.params["watchdog_timeout"])
        self.plan_topic = self.resolve_topic_name(names.RECONFIGURATION_PLAN)
        self.states_pub = Endpoints.winch_states.create(self)
        self.pose_pub = Endpoints.platform_pose.create(self)
        self.status_pub = Endpoints.execution_status.create(self)
        self.marker_pub = Endpoints.markers.create(self)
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
        self.verifier = Endpoints.verify_plan.create(self, callback_group=services)
        self.feedback_topic = self.resolve_topic_name(names.EXECUTE_RECONFIGURATION) + "/_action/feedback"
        if self.params["single_instance_wait"] > 0:
            self.create_timer(GRAPH_PERIOD, guarded("graph", self._watch_graph), callback_group=services)
        Endpoints.reconfiguration_plan.create(self, guarded("plan", self._on_plan), callback_group=services)
        Endpoints.inject_fault.create(
            self, guarded("inject_fault", self._on_fault, self._fault_failed), callback_group=services
        )
        self.action = Endpoints.execute_reconfiguration.create(
            self,
            guarded("execute", self._execute, self._execute_failed),
            goal_callback=lambda _: GoalResponse.ACCEPT,
            cancel_callback=lambda _: CancelResponse.ACCEPT,
            callback_group=services,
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
        self.watchdog.timeout = self.params["watchdog_timeout"]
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
        gap = self.watchdog.tick(time.monotonic())
        running = self.cell.running
        if running is None or gap is None:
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
        admission = self.admission
        why = admission.not_startable(plan_id, self.duplicate, self.stopping)
        if why is None:
            problem = await self._provenance(plan_msg)
            why = str(problem) if problem else admission.not_startable(plan_id, self.duplicate, self.stopping)
        if why:
            return None, f"{name} refused: {why}"
        try:
            execution = self.cell.execute(
                checked_steps(self.cell.sim.robot, conv.steps_of(plan_msg), plan_msg.success, plan_msg.message)
            )
        except InputError as exc:
            return None, f"{name} refused: {exc}"
        admission.take(plan_id, execution)
        self.plan_id = plan_id
        return execution, execution.message

    async def _provenance(self, msg: ReconfigurationPlan) -> Refusal | None:
        """The provenance rule the plan breaks (:mod:`..operation.provenance`), asking the planner when it must."""
        check, unanswered = None, ""
        if self.admission.asks_planner(msg.robot_name, msg.plan_id):
            check, unanswered = await ask_planner(
                self, self.verifier, msg, self.params["verify_timeout"], self._next_tick
            )
        return self.admission.provenance(msg.robot_name, msg.plan_id, check, self.params["plan_max_age"], unanswered)

    async def _on_plan(self, msg: ReconfigurationPlan):
        name = f"plan {msg.plan_id or '(without plan_id)'}"
        if not self.params["auto_execute"]:
            self.get_logger().info(f"{name} received ({len(msg.steps)} steps); auto_execute is false, not executed")
            return
        why = self.admission.not_auto_executed(msg.plan_id, conv.stamp_ns(msg.header.stamp))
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
        client = ClientWatch(graph.subscriber_endpoints(self, self.feedback_topic))
        while self.context.ok():  # a shutdown signal ends the wait (the process exits)
            if goal_handle.is_cancel_requested:
                execution.cancel()
            if time.monotonic() - last_watch >= WATCH_PERIOD:
                last_watch = time.monotonic()
                if client.gone(graph.subscriber_endpoints(self, self.feedback_topic)):
                    execution.stop_at_step_end(HOLDING, "held: the goal's client is gone (dead-man)")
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
    return run(WinchSimNode, "winch_sim_node", args, lambda: [*PARAMETERS, *default_start_specs()])


if __name__ == "__main__":
    sys.exit(main())
