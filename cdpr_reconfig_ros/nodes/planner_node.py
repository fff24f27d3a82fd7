"""``planner_node``: reconfiguration planning as a ROS 2 service over the live robot state.

Subscribes /cdpr/winch_states. Every message is validated at the edge (:mod:`..state_intake`:
its stamp, frame and cable motion, then :mod:`..state_input`); a good one becomes the current
state: the attached set is the current configuration, the pose is estimated from the measured
cable lengths (forward kinematics, warm-started) and published on /cdpr/estimated_pose with the
state's stamp. A rejected message changes nothing (the last good state is kept and goes stale in
time); it is logged once per kind every few seconds, with the counts per kind, and requests
answer ERROR_INVALID_STATE with its reason until a good message comes. States are also rejected
while a replay (node ``cdpr_reconfig_replay``) or more than one node publishes the winch-state
topic (the node asks the graph; the intake takes its verdict).

Serves /cdpr/plan_reconfiguration (the whole answer is :func:`..request.answer`; a ``recover``
request is refused ERROR_EXECUTING while /cdpr/execution_status says a plan executes); after each
successful request publishes the plan, with a new ``plan_id``, on /cdpr/reconfiguration_plan
(reliable, transient local, depth 1) unless no client of the service is left, and records it:
/cdpr/verify_plan tells a cell whether this run issued a plan, unchanged (:mod:`..provenance`).
Publishes the robot
model YAML on /cdpr/robot_description (transient local). Requests are planned one at a time on a
planning thread while a single-threaded executor keeps taking state updates; up to
``queue_depth`` wait, any further one is answered ERROR_BUSY at once. A shutdown ends a running
search through its planning budget. Endpoints are relative names in the node's namespace
(``/cdpr`` unless remapped with ``-r __ns:=/other``).
"""

from __future__ import annotations

import sys
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import VerifyPlan
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import String

from .. import configuration as cfg
from .. import names
from ..budget import Budget
from ..errors import InputError
from ..operation.provenance import PlanRecord, digest
from ..operation.request import Admission, Answer, answer, current_pose
from ..operation.state_intake import (
    Limits,
    StateIntake,
    kind_of,
)
from ..robot import RobotModel, load_robot
from ..vocabulary import ErrorCode, ExecutionState
from . import conversions as conv
from . import graph
from .guard import CallbackGuard
from .parameters import declare, default_robot_file
from .planner_api import PARAMETERS, Endpoints
from .spin import run

PUBLISHER_CHECK_PERIOD = 0.5  # s: how long the publishers of the winch-state topic are cached
LOG_PERIOD = 5.0  # s: one log line per kind of rejection at most this often
LIMITS = (  # the parameters of the state intake (state_intake.Limits)
    "frame_id",
    "state_timeout",
    "max_stamp_lead",
    "max_stamp_age",
    "max_cable_speed",
    "cable_length_slack",
    "equilibrium_tolerance",
    "length_residual_tolerance",
)


class PlannerNode(Node):
    def __init__(self):
        super().__init__(names.PLANNER_NODE, namespace=names.NAMESPACE.lstrip("/"))
        self.guard = CallbackGuard(self)
        self.params = declare(self, PARAMETERS, self.guard.wrap("parameters", self._on_params))
        graph.require_single(self, self.params["single_instance_wait"])
        path = self.params["robot_file"] or default_robot_file()
        self.robot: RobotModel = load_robot(path)
        self.robot_yaml = Path(path).read_text(encoding="utf-8")
        self._logged: dict[str, tuple[float, int]] = {}  # rejection kind -> (last logged, suppressed since)
        self._publisher_check: tuple[float, str | None] = (-np.inf, None)  # (checked at, problem)
        self.admission = Admission(self.params["queue_depth"])
        self.running: Budget | None = None  # the budget of the search in progress
        self.stopping = threading.Event()
        self.pose_pub = Endpoints.estimated_pose.create(self)
        self.plan_pub = Endpoints.reconfiguration_plan.create(self)
        Endpoints.robot_description.create(self).publish(String(data=self.robot_yaml))
        self.states_sub = Endpoints.winch_states.create(
            self,
            self.guard.wrap("winch state", self._on_states, self._states_failed),
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        self.intake = StateIntake(self.robot, self._limits(), self.states_sub.topic_name)
        self.execution: ExecutionStatus | None = (
            None  # the cell's last execution status (recover refuses while executing)
        )
        Endpoints.execution_status.create(self, self._on_status, callback_group=MutuallyExclusiveCallbackGroup())
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="planning")
        self.service = Endpoints.plan_reconfiguration.create(
            self,
            self.guard.wrap("request", self._on_request, self._request_failed),
            callback_group=ReentrantCallbackGroup(),  # a request is taken (admitted or refused) while others wait
        )
        self.record = PlanRecord()  # the plans this run issued, for the cells that ask (verify_plan)
        Endpoints.verify_plan.create(
            self,
            self.guard.wrap("verify_plan", self._on_verify, self._verify_failed),
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        self.context.on_shutdown(self._stop_planning)
        self.requests = 0  # requests planned
        self.calls = 0  # calls taken (planned or refused busy)
        self.states_received = 0  # winch-state messages accepted, also while a request is planned
        self.get_logger().info(
            f"planner_node ready: robot {self.robot.name} ({path}), objective "
            f"{self.params['objective'] or self.robot.planner.objective}, queue_depth {self.params['queue_depth']}"
        )

    def destroy_node(self):
        self._stop_planning()
        self.pool.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()

    def begin_stop(self, why: str):
        """The node's stop (:func:`.spin.run`): end the running search; done once it has ended."""
        self._stop_planning()
        return lambda: self.running is None

    def _stop_planning(self) -> None:
        """End the running search at its next budget charge (a chunk, about 0.2 s) and refuse new ones."""
        self.stopping.set()
        budget = self.running
        if budget is not None:
            budget.seconds = 0.0

    def _on_params(self, changed: dict):
        self.params = {**self.params, **changed}
        self.admission.depth = self.params["queue_depth"]
        self.intake.limits = self._limits()

    def _limits(self) -> Limits:
        return Limits(**{name: self.params[name] for name in LIMITS})

    # -- state --------------------------------------------------------------------------------
    def _on_status(self, msg: ExecutionStatus):
        self.execution = msg

    @property
    def latest(self):
        """The last accepted winch state (:class:`..state_intake.Good`), or None."""
        return self.intake.latest

    @property
    def rejection(self):
        """The rejection of the newest winch-state message (:class:`..state_intake.Rejection`), or None."""
        return self.intake.rejection

    def _on_states(self, msg: WinchStates):
        now = time.monotonic()
        try:
            self._take(msg, now)
        except InputError as exc:
            self._log_rejection(now, exc.field, str(exc))

    def _states_failed(self, exc: Exception, msg: WinchStates) -> None:
        now, reason = time.monotonic(), f"internal error on a winch state: {exc!r}"
        self.intake.reject(now, "internal", reason)
        self._log_rejection(now, "internal", reason)

    def _take(self, msg: WinchStates, now: float) -> None:
        """Hand ``msg`` to the intake (raises InputError naming the bad field) and publish the
        estimate of an accepted state with its stamp."""
        good = self.intake.take(
            conv.state_message(msg), self.get_clock().now().nanoseconds, now, self._publisher_problem(now)
        )
        self.states_received += 1
        pose = PoseStamped(pose=conv.pose_msg(current_pose(good.assessment)))
        pose.header.stamp, pose.header.frame_id = msg.header.stamp, self.params["frame_id"]
        self.pose_pub.publish(pose)

    def _publisher_problem(self, now: float) -> str | None:
        """Why the winch states cannot be the live cell's (:func:`.graph.state_publishers_problem`);
        the graph is asked at most every PUBLISHER_CHECK_PERIOD."""
        checked, problem = self._publisher_check
        if now - checked >= PUBLISHER_CHECK_PERIOD:
            problem = graph.state_publishers_problem(self, self.states_sub.topic_name)
            self._publisher_check = (now, problem)
        return problem

    def _log_rejection(self, now: float, field: str, reason: str) -> None:
        """One log line per kind of rejection per LOG_PERIOD, with the counts per kind."""
        kind = kind_of(field)
        logged, suppressed = self._logged.get(kind, (-np.inf, 0))
        if now - logged < LOG_PERIOD:
            self._logged[kind] = (logged, suppressed + 1)
            return
        more = f" ({suppressed} more of this kind since the last line)" if suppressed else ""
        counts = ", ".join(f"{k} {n}" for k, n in sorted(self.intake.rejections.items()))
        self.get_logger().warning(
            f"winch state rejected, the last good one is kept: {reason}{more} [rejected so far: {counts}]"
        )
        self._logged[kind] = (now, 0)

    # -- requests -----------------------------------------------------------------------------
    async def _on_request(self, request, response):
        """Admit the request to the queue, hand it to the planning thread and answer when it is
        done (meanwhile the executor keeps taking winch states); every call gets one answer."""
        result = await self._queued(request)
        response.success, response.error_code, response.message = result.success, int(result.code), result.message
        if result.plan is None:
            response.plan.success, response.plan.message = False, result.message
            return response
        stamp = self.get_clock().now().to_msg()
        plan_id = uuid.uuid4().hex if result.success else ""
        response.plan = conv.plan_msg(result.plan, self.robot.name, self.params["frame_id"], stamp, plan_id)
        if result.success:
            self.record.issue(plan_id, digest(conv.content(response.plan)), time.monotonic())
            self._publish(response.plan)
        return response

    def _on_verify(self, request, response):
        """Whether this planner run issued the plan shown, unchanged, and how long ago."""
        plan = request.plan
        check = self.record.check(plan.plan_id, digest(conv.content(plan)), time.monotonic())
        response.verdict, response.age, response.message = int(check.verdict), float(check.age), check.message
        return response

    @staticmethod
    def _verify_failed(exc: Exception, request, response):
        response.verdict, response.age = int(VerifyPlan.Response.VERDICT_UNKNOWN), 0.0
        response.message = f"internal planner error: {exc!r}"
        return response

    @staticmethod
    def _request_failed(exc: Exception, request, response):
        response.success, response.error_code = False, int(ErrorCode.INTERNAL)
        response.message = f"internal planner error: {exc!r}"
        response.plan = ReconfigurationPlan(success=False, message=response.message)
        return response

    async def _queued(self, request) -> Answer:
        self.calls += 1
        busy = self.admission.enter()
        if busy is not None:
            self.get_logger().info(f"call {self.calls} refused: {busy.message}", throttle_duration_sec=LOG_PERIOD)
            return busy
        try:
            done = Future(executor=self.executor)
            done.add_done_callback(lambda _: None)  # set_result then schedules it, which wakes the executor
            self.pool.submit(self._plan_for, request, done)
            return await done
        finally:
            self.admission.leave()

    def _publish(self, plan: ReconfigurationPlan) -> None:
        """Publish a plan unless its client is gone (rclpy Jazzy tells the number of clients of a
        service, not which one sent a request: with no client left, nobody asked for it)."""
        if self.count_clients(self.service.srv_name) == 0:
            self.get_logger().warning(f"plan {plan.plan_id} not published: its client is gone")
            return
        self.plan_pub.publish(plan)

    def _plan_for(self, request, done: Future) -> None:
        """The planning thread: answer one request, with a log line for it and for its result."""
        self.requests += 1
        n = self.requests
        t0, states0 = time.perf_counter(), self.states_received
        result = Answer(ErrorCode.INTERNAL, "internal planner error")
        try:
            goal = conv.cables_of(request.goal_configuration)
            self.get_logger().info(
                f"request {n}: goal {cfg.format_cables(goal) or '(empty)'}"
                f"{' at the goal pose' if request.use_goal_pose else ' at the current pose'}, "
                f"max_cables {request.max_cables}, auto_pose {request.auto_pose}, recover {request.recover}"
            )
            result = self._answer(request)
            elapsed, states = time.perf_counter() - t0, self.states_received - states0
            self.get_logger().info(
                f"request {n}: {result.code.name} in {elapsed:.3f} s ({states} winch states taken meanwhile, "
                f"{states / elapsed:.0f} Hz): {result.message}"
            )
        except Exception as exc:  # noqa: BLE001 - the node keeps serving whatever happens
            self.guard.failed("planning", exc)
            result = Answer(ErrorCode.INTERNAL, f"internal planner error in request {n}: {exc!r}")
        finally:
            done.set_result(result)

    def _answer(self, request) -> Answer:
        if self.stopping.is_set():
            return Answer(ErrorCode.NOT_READY, "planner_node is shutting down")
        latest = self.intake.current(time.monotonic())
        if isinstance(latest, Answer):  # not ready, stale, or the newest state rejected
            return latest
        req = conv.request_of(request, self.params["max_cables"])
        status = self.execution
        if req.recover and status is not None and status.state == ExecutionState.EXECUTING:
            return Answer(
                ErrorCode.EXECUTING,
                f"a plan is executing (step {status.step_index} of {max(status.step_count - 1, 0)}): no recovery "
                "is planned while the cell moves; cancel the execution or wait until it ends",
            )
        seconds = self.params["planning_budget"] or None
        budget = Budget.of(self.robot.planner, seconds, seconds_option="parameter planning_budget")
        self.running = budget
        if self.stopping.is_set():
            budget.seconds = 0.0
        try:
            objective = self.params["objective"] or None
            return answer(self.robot, req, latest.assessment, latest.n_winches, objective, budget)
        finally:
            self.running = None


def main(args=None) -> int:
    """Console script ``planner_node``: exit 0 on SIGINT/SIGTERM, 2 on bad parameters or files."""
    return run(PlannerNode, "planner_node", args, lambda: PARAMETERS)


if __name__ == "__main__":
    sys.exit(main())
