"""``planner_node``: reconfiguration planning as a ROS 2 service over the live robot state.

Subscribes /cdpr/winch_states: the attached set is the current configuration, the pose is
estimated from the measured cable lengths (forward kinematics, warm-started) and published on
/cdpr/estimated_pose. Serves /cdpr/plan_reconfiguration (the whole answer is
:func:`..request.answer`); after each successful request publishes the plan on
/cdpr/reconfiguration_plan (reliable, transient local, depth 1). Publishes the robot model YAML on
/cdpr/robot_description (transient local). Requests are queued and planned one at a time on a
planning thread while a single-threaded executor keeps taking state updates (the service
callback awaits the planning thread's future).
"""

from __future__ import annotations

import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from cdpr_reconfig_interfaces.msg import ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import PlanReconfiguration
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import String

from .. import configuration as cfg
from ..budget import Budget
from ..current_state import FORCE_TOLERANCE, MeasuredState, StateAssessment, assess
from ..errors import InputError
from ..request import Answer, Request, answer, current_pose
from ..robot import OBJECTIVES, RobotModel, load_robot
from . import conversions as conv
from .parameters import ParamSpec, declare, default_robot_file
from .qos import LATCHED, STATE
from .spin import run

Response = PlanReconfiguration.Response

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
]


class PlannerNode(Node):
    def __init__(self):
        super().__init__("planner_node")
        self.lock = threading.Lock()
        self.params = declare(self, PARAMETERS, self._on_params)
        path = self.params["robot_file"] or default_robot_file()
        self.robot: RobotModel = load_robot(path)
        self.robot_yaml = Path(path).read_text(encoding="utf-8")
        self.latest: tuple[float, int, StateAssessment] | None = None  # (receipt time, winches, assessment)
        self.pose_pub = self.create_publisher(PoseStamped, "/cdpr/estimated_pose", STATE)
        self.plan_pub = self.create_publisher(ReconfigurationPlan, "/cdpr/reconfiguration_plan", LATCHED)
        self.create_publisher(String, "/cdpr/robot_description", LATCHED).publish(String(data=self.robot_yaml))
        self.create_subscription(
            WinchStates, "/cdpr/winch_states", self._on_states, STATE, callback_group=MutuallyExclusiveCallbackGroup()
        )
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="planning")
        self.create_service(
            PlanReconfiguration,
            "/cdpr/plan_reconfiguration",
            self._on_request,
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        self.requests = 0
        self.states_received = 0  # winch-state messages taken, also while a request is planned
        self.get_logger().info(
            f"planner_node ready: robot {self.robot.name} ({path}), objective "
            f"{self.params['objective'] or self.robot.planner.objective}"
        )

    def destroy_node(self):
        self.pool.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()

    def _on_params(self, changed: dict):
        with self.lock:
            self.params.update(changed)

    # -- state --------------------------------------------------------------------------------
    def _on_states(self, msg: WinchStates):
        attached = [w for w in msg.winches if w.attached]
        state = MeasuredState(
            conv.cables_of(w.connection for w in attached),
            np.array([w.cable_length for w in attached]),
            np.array([w.tension for w in attached]),
        )
        previous = self.latest
        if previous is not None and previous[2].estimate.converged:
            start = previous[2].estimate.position, previous[2].estimate.rotation
        else:  # first estimate: start from the centre of the frame box, level
            start = 0.5 * (self.robot.bounds_min + self.robot.bounds_max), np.eye(3)
        try:
            assessment = assess(self.robot, state, *start, force_tolerance=self.params["equilibrium_tolerance"])
        except InputError as exc:  # a connection the robot model does not have
            self.get_logger().error(f"winch state not usable: {exc}", throttle_duration_sec=5.0)
            return
        self.latest = (time.monotonic(), len(msg.winches), assessment)
        self.states_received += 1
        pose = PoseStamped(pose=conv.pose_msg(current_pose(assessment)))
        pose.header.stamp, pose.header.frame_id = msg.header.stamp, self.params["frame_id"]
        self.pose_pub.publish(pose)

    # -- requests -----------------------------------------------------------------------------
    async def _on_request(self, request, response):
        """Hand the request to the planning thread and answer when it is done; meanwhile the
        executor keeps taking winch states. One planning thread: concurrent calls are queued."""
        done = Future(executor=self.executor)
        done.add_done_callback(lambda _: None)  # set_result then schedules it, which wakes the executor
        self.pool.submit(self._plan_for, request, done)
        result = await done
        response.success = result.success
        response.error_code = getattr(Response, result.code)
        response.message = result.message
        if result.plan is not None:
            response.plan = conv.plan_msg(
                result.plan, self.robot.name, self.params["frame_id"], self.get_clock().now().to_msg()
            )
        else:
            response.plan.success, response.plan.message = False, result.message
        if result.success:
            self.plan_pub.publish(response.plan)
        return response

    def _plan_for(self, request, done: Future) -> None:
        """The planning thread: answer one request, with a log line for it and for its result."""
        self.requests += 1
        n = self.requests
        goal = conv.cables_of(request.goal_configuration)
        self.get_logger().info(
            f"request {n}: goal {cfg.format_cables(goal) or '(empty)'}"
            f"{' at the goal pose' if request.use_goal_pose else ' at the current pose'}, "
            f"max_cables {request.max_cables}, auto_pose {request.auto_pose}"
        )
        t0, states0 = time.perf_counter(), self.states_received
        try:
            result = self._answer(request)
        except Exception as exc:  # noqa: BLE001 - the node keeps serving whatever happens
            self.get_logger().error(f"request {n}: internal error: {exc!r}")
            result = Answer("ERROR_INTERNAL", f"internal planner error: {exc!r}")
        elapsed, states = time.perf_counter() - t0, self.states_received - states0
        self.get_logger().info(
            f"request {n}: {result.code} in {elapsed:.3f} s ({states} winch states taken meanwhile, "
            f"{states / elapsed:.0f} Hz): {result.message}"
        )
        done.set_result(result)

    def _answer(self, request) -> Answer:
        latest = self.latest
        if latest is None:
            return Answer("ERROR_NOT_READY", "no winch state received on /cdpr/winch_states yet")
        age = time.monotonic() - latest[0]
        if age > self.params["state_timeout"]:
            return Answer(
                "ERROR_STALE_STATE",
                f"the last winch state is {age:.2f} s old (state_timeout "
                f"{self.params['state_timeout']:g} s); is the cell publishing?",
            )
        req = request_of(request, self.params["max_cables"])
        seconds = self.params["planning_budget"] or None
        budget = Budget.of(self.robot.planner, seconds, seconds_option="parameter planning_budget")
        return answer(self.robot, req, latest[2], latest[1], self.params["objective"] or None, budget)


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
    )


def main(args=None) -> int:
    """Console script ``planner_node``: exit 0 on SIGINT/SIGTERM, 2 on bad parameters or files."""
    return run(PlannerNode, "planner_node", args, threads=1)


if __name__ == "__main__":
    sys.exit(main())
