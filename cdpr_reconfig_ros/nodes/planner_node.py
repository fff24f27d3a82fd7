"""``planner_node``: reconfiguration planning as a ROS 2 service over the live robot state.

Subscribes /cdpr/winch_states. Every message is validated at the edge (:mod:`..state_input`); a
good one becomes the current state: the attached set is the current configuration, the pose is
estimated from the measured cable lengths (forward kinematics, warm-started) and published on
/cdpr/estimated_pose. A rejected message changes nothing (the last good state is kept and goes
stale in time); it is logged once per kind every few seconds, and requests answer
ERROR_INVALID_STATE with its reason until a good message comes. States are also rejected while
a replay (node ``cdpr_reconfig_replay``) or more than one node publishes the winch-state topic.

Serves /cdpr/plan_reconfiguration (the whole answer is :func:`..request.answer`; a ``recover``
request is refused ERROR_EXECUTING while /cdpr/execution_status says a plan executes); after each
successful request publishes the plan, with a new ``plan_id``, on /cdpr/reconfiguration_plan
(reliable, transient local, depth 1) unless no client of the service is left. Publishes the robot
model YAML on /cdpr/robot_description (transient local). Requests are planned one at a time on a
planning thread while a single-threaded executor keeps taking state updates; up to
``queue_depth`` wait, any further one is answered ERROR_BUSY at once. A shutdown ends a running
search through its planning budget. Endpoints are relative names in the node's namespace
(``/cdpr`` unless remapped with ``-r __ns:=/other``).
"""

from __future__ import annotations

import re
import sys
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import PlanReconfiguration
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import String

from .. import configuration as cfg
from .. import names
from ..budget import Budget
from ..current_state import FORCE_TOLERANCE, StateAssessment
from ..errors import InputError
from ..request import Admission, Answer, Request, answer, current_pose
from ..robot import OBJECTIVES, RobotModel, load_robot
from ..state_input import LENGTH_RESIDUAL_TOLERANCE, assess_checked, measured_state
from ..vocabulary import ErrorCode, ExecutionState, Fault
from . import conversions as conv
from . import graph
from .guard import CallbackGuard
from .parameters import ParamSpec, declare, default_robot_file
from .qos import LATCHED, SERVICE, STATE, STATUS
from .spin import run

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
    graph.SINGLE_INSTANCE_WAIT,
    ParamSpec("queue_depth", 8, "requests that may wait while one is planned; more are answered ERROR_BUSY", 0, 1000),
]
PUBLISHER_CHECK_PERIOD = 0.5  # s: how long the publishers of the winch-state topic are cached
LOG_PERIOD = 5.0  # s: one log line per kind of rejection at most this often


@dataclass(frozen=True)
class Good:
    """The last accepted winch state: receipt time (monotonic, s), winches listed, assessment."""

    time: float
    n_winches: int
    assessment: StateAssessment


@dataclass(frozen=True)
class Rejection:
    """The newest winch-state message was rejected: when (monotonic, s), why, how many in a row."""

    time: float
    reason: str
    count: int


class PlannerNode(Node):
    def __init__(self):
        super().__init__(names.PLANNER_NODE, namespace=names.NAMESPACE.lstrip("/"))
        self.guard = CallbackGuard(self)
        self.params = declare(self, PARAMETERS, self.guard.wrap("parameters", self._on_params))
        graph.require_single(self, self.params["single_instance_wait"])
        path = self.params["robot_file"] or default_robot_file()
        self.robot: RobotModel = load_robot(path)
        self.robot_yaml = Path(path).read_text(encoding="utf-8")
        self.latest: Good | None = None
        self._latest_key = None  # what the latest state's assessment is a function of (see _take)
        self.rejection: Rejection | None = None  # None while the newest message was good
        self.connections: dict[int, cfg.Cable] = {}  # winch id -> connection in the last good state
        self._logged: dict[str, tuple[float, int]] = {}  # rejection kind -> (last logged, suppressed since)
        self._publisher_check: tuple[float, str | None] = (-np.inf, None)  # (checked at, problem)
        self.admission = Admission(self.params["queue_depth"])
        self.running: Budget | None = None  # the budget of the search in progress
        self.stopping = threading.Event()
        self.pose_pub = self.create_publisher(PoseStamped, names.ESTIMATED_POSE, STATE)
        self.plan_pub = self.create_publisher(ReconfigurationPlan, names.RECONFIGURATION_PLAN, LATCHED)
        self.create_publisher(String, names.ROBOT_DESCRIPTION, LATCHED).publish(String(data=self.robot_yaml))
        self.states_sub = self.create_subscription(
            WinchStates,
            names.WINCH_STATES,
            self.guard.wrap("winch state", self._on_states, self._states_failed),
            STATE,
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        self.execution: ExecutionStatus | None = (
            None  # the cell's last execution status (recover refuses while executing)
        )
        self.create_subscription(
            ExecutionStatus,
            names.EXECUTION_STATUS,
            self._on_status,
            STATUS,
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="planning")
        self.service = self.create_service(
            PlanReconfiguration,
            names.PLAN_RECONFIGURATION,
            self.guard.wrap("request", self._on_request, self._request_failed),
            qos_profile=SERVICE,
            callback_group=ReentrantCallbackGroup(),  # a request is taken (admitted or refused) while others wait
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

    def _stop_planning(self) -> None:
        """End the running search at its next budget charge (a chunk, about 0.2 s) and refuse new ones."""
        self.stopping.set()
        budget = self.running
        if budget is not None:
            budget.seconds = 0.0

    def _on_params(self, changed: dict):
        self.params = {**self.params, **changed}
        self.admission.depth = self.params["queue_depth"]

    # -- state --------------------------------------------------------------------------------
    def _on_status(self, msg: ExecutionStatus):
        self.execution = msg

    def _on_states(self, msg: WinchStates):
        now = time.monotonic()
        try:
            self._take(msg, now)
        except InputError as exc:
            self._reject(now, exc.field, str(exc))

    def _states_failed(self, exc: Exception, msg: WinchStates) -> None:
        self._reject(time.monotonic(), "internal", f"internal error on a winch state: {exc!r}")

    def _take(self, msg: WinchStates, now: float) -> None:
        """Validate ``msg`` and make it the current state; raises InputError naming the bad field.
        A state equal to the last accepted one (every winch field but the velocity, the remembered
        connections, the tolerances) keeps its assessment: the estimate is a function of them."""
        problem = self._publisher_problem(now)
        if problem:
            raise InputError(self.states_sub.topic_name, problem)
        w = msg.winches
        fields = (
            [x.winch_id for x in w],
            [x.attached for x in w],
            list(conv.cables_of(x.connection for x in w)),
            [x.cable_length for x in w],
            [x.tension for x in w],
            [x.fault for x in w],
        )
        tolerances = self.params["equilibrium_tolerance"], self.params["length_residual_tolerance"]
        key = (fields, sorted(self.connections.items()), tolerances)
        previous = self.latest
        if previous is not None and key == self._latest_key:
            assessment = previous.assessment
        else:
            state = measured_state(self.robot, *fields, self.connections)
            if previous is not None:
                start = previous.assessment.estimate.position, previous.assessment.estimate.rotation
            else:  # first estimate: start from the centre of the frame box, level
                start = 0.5 * (self.robot.bounds_min + self.robot.bounds_max), np.eye(3)
            assessment = assess_checked(self.robot, state, *start, *tolerances)
        self.latest, self.rejection, self._latest_key = Good(now, len(w), assessment), None, key
        self._remember_connections(w)
        self.states_received += 1
        pose = PoseStamped(pose=conv.pose_msg(current_pose(assessment)))
        pose.header.stamp, pose.header.frame_id = msg.header.stamp, self.params["frame_id"]
        self.pose_pub.publish(pose)

    def _remember_connections(self, winches) -> None:
        """The connection of every attached winch; a healthy detached one has none (a broken
        cable keeps the one it had, for the fault's message)."""
        for x in winches:
            if x.attached:
                self.connections[x.winch_id] = conv.cables_of([x.connection])[0]
            elif x.fault == Fault.NONE:
                self.connections.pop(x.winch_id, None)

    def _publisher_problem(self, now: float) -> str | None:
        """Why the winch states cannot be the live cell's (a replay, several publishers), or None;
        the graph is asked at most every PUBLISHER_CHECK_PERIOD."""
        checked, problem = self._publisher_check
        if now - checked < PUBLISHER_CHECK_PERIOD:
            return problem
        topic = self.states_sub.topic_name
        nodes = sorted(
            {(p.node_namespace.rstrip("/") + "/" + p.node_name) for p in self.get_publishers_info_by_topic(topic)}
        )
        if any(n.rsplit("/", 1)[1] == names.REPLAY_NODE for n in nodes):
            problem = f"a replay ({names.REPLAY_NODE}) publishes it; the planner refuses replayed states"
        elif len(nodes) > 1:
            problem = f"{len(nodes)} publishers ({', '.join(nodes)}); the planner takes the states of one cell only"
        else:
            problem = None
        self._publisher_check = (now, problem)
        return problem

    def _reject(self, now: float, field: str, reason: str) -> None:
        """Keep the last good state, remember the rejection, log one line per kind per LOG_PERIOD."""
        previous = self.rejection
        self.rejection = Rejection(now, reason, 1 if previous is None else previous.count + 1)
        kind = re.sub(r"\[\d+\]", "[]", field)
        logged, suppressed = self._logged.get(kind, (-np.inf, 0))
        if now - logged < LOG_PERIOD:
            self._logged[kind] = (logged, suppressed + 1)
            return
        more = f" ({suppressed} more of this kind since the last line)" if suppressed else ""
        self.get_logger().warning(f"winch state rejected, the last good one is kept: {reason}{more}")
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
            self._publish(response.plan)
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
        rejection, latest = self.rejection, self.latest
        if rejection is not None:
            return Answer(
                ErrorCode.INVALID_STATE,
                f"the last winch-state message ({time.monotonic() - rejection.time:.2f} s ago, {rejection.count} "
                f"rejected in a row) was rejected: {rejection.reason}",
            )
        if latest is None:
            return Answer(ErrorCode.NOT_READY, f"no winch state received on {self.states_sub.topic_name} yet")
        age = time.monotonic() - latest.time
        if age > self.params["state_timeout"]:
            return Answer(
                ErrorCode.STALE_STATE,
                f"the last winch state is {age:.2f} s old (state_timeout "
                f"{self.params['state_timeout']:g} s); is the cell publishing?",
            )
        req = request_of(request, self.params["max_cables"])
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


def request_of(msg, default_max_cables: int) -> Request:
    """The library request of a service request (validated later, by :func:`..request.answer`);
    ``max_cables`` 0 becomes ``default_max_cables`` (0 again: the robot's)."""
    pose = msg.goal_pose
    p, q = pose.position, pose.orientation
    position, orientation = ((p.x, p.y, p.z), (q.x, q.y, q.z, q.w)) if msg.use_goal_pose else (None, None)
    return Request(
        conv.cables_of(msg.goal_configuration),
        position,
        orientation,
        int(msg.max_cables) or default_max_cables,
        bool(msg.auto_pose),
        bool(msg.recover),
    )


def main(args=None) -> int:
    """Console script ``planner_node``: exit 0 on SIGINT/SIGTERM, 2 on bad parameters or files."""
    return run(PlannerNode, "planner_node", args)


if __name__ == "__main__":
    sys.exit(main())
