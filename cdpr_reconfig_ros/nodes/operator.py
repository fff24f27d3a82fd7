"""Operator-side ROS clients (the command line's ``request``, ``status`` and ``execute``).

Each call runs a short-lived node in its own rclpy context, waits with a timeout on every step,
and raises :class:`NoAnswer` when a service, action or topic does not answer in time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass

import rclpy
from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import PlanReconfiguration
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ..errors import NoAnswer
from ..kinematics import Pose
from . import conversions as conv
from .qos import FEEDBACK, LATCHED, STATE


@contextmanager
def client_node(name: str):
    """(node, executor) in a private context, shut down on exit."""
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node(name, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            yield node, executor
        finally:
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def spin_until(executor, done: Callable[[], bool], deadline: float, what: str) -> None:
    while not done():
        if time.monotonic() > deadline:
            raise NoAnswer(f"no {what} within the timeout")
        executor.spin_once(timeout_sec=0.05)


def request_plan(
    goal, goal_pose: Pose | None, max_cables: int, auto_pose: bool, timeout: float
) -> PlanReconfiguration.Response:
    """Call /cdpr/plan_reconfiguration; a call unanswered while discovery settles is sent again."""
    req = PlanReconfiguration.Request(
        goal_configuration=conv.cables_msg(goal),
        use_goal_pose=goal_pose is not None,
        max_cables=int(max_cables),
        auto_pose=bool(auto_pose),
    )
    if goal_pose is not None:
        req.goal_pose = conv.pose_msg(goal_pose)
    deadline = time.monotonic() + timeout
    with client_node("cdpr_reconfig_request") as (node, executor):
        client = node.create_client(PlanReconfiguration, "/cdpr/plan_reconfiguration")
        spin_until(
            executor, client.service_is_ready, deadline, "service /cdpr/plan_reconfiguration (is planner_node up?)"
        )
        while True:
            future = client.call_async(req)
            try:
                spin_until(executor, future.done, min(deadline, time.monotonic() + max(2.0, timeout / 3)), "answer")
                return future.result()
            except NoAnswer:
                client.remove_pending_request(future)
                if time.monotonic() > deadline:
                    raise NoAnswer(f"no answer from /cdpr/plan_reconfiguration within {timeout:g} s") from None


@dataclass
class Snapshot:
    """The latest message of each topic an operator looks at (None: not received in time)."""

    winch_states: WinchStates | None = None
    estimated_pose: PoseStamped | None = None
    platform_pose: PoseStamped | None = None
    status: ExecutionStatus | None = None
    plan: ReconfigurationPlan | None = None


def snapshot(timeout: float) -> Snapshot:
    """Wait up to ``timeout`` for one message of each topic (the plan only briefly once the others
    are in: there is none before the first request); raises NoAnswer when nothing came."""
    snap = Snapshot()
    topics = [
        (WinchStates, "/cdpr/winch_states", "winch_states", STATE),
        (PoseStamped, "/cdpr/estimated_pose", "estimated_pose", STATE),
        (PoseStamped, "/cdpr/platform_pose", "platform_pose", STATE),
        (ExecutionStatus, "/cdpr/execution_status", "status", LATCHED),
        (ReconfigurationPlan, "/cdpr/reconfiguration_plan", "plan", LATCHED),
    ]
    with client_node("cdpr_reconfig_status") as (node, executor):
        for msg_type, topic, attr, qos in topics:
            node.create_subscription(msg_type, topic, lambda m, a=attr: setattr(snap, a, m), qos)

        def got(attrs):
            return all(getattr(snap, a) is not None for a in attrs)

        essential = [t[2] for t in topics[:4]]
        try:
            spin_until(executor, lambda: got(essential), time.monotonic() + timeout, "")
            spin_until(executor, lambda: got(["plan"]), time.monotonic() + 0.5, "")
        except NoAnswer:
            if not any(getattr(snap, t[2]) is not None for t in topics):
                raise NoAnswer(f"nothing received on /cdpr/* within {timeout:g} s (are the nodes up?)") from None
    return snap


def latest_plan(timeout: float) -> ReconfigurationPlan:
    """The plan last published on /cdpr/reconfiguration_plan (transient local)."""
    got = []
    with client_node("cdpr_reconfig_plan") as (node, executor):
        node.create_subscription(ReconfigurationPlan, "/cdpr/reconfiguration_plan", got.append, LATCHED)
        spin_until(executor, lambda: got, time.monotonic() + timeout, "plan on /cdpr/reconfiguration_plan")
    return got[-1]


def execute(
    plan: ReconfigurationPlan, timeout: float, on_feedback: Callable[[ExecuteReconfiguration.Feedback], None]
) -> ExecuteReconfiguration.Result:
    """Send the plan to /cdpr/execute_reconfiguration and wait for the result (Ctrl-C cancels)."""
    with client_node("cdpr_reconfig_execute") as (node, executor):
        client = ActionClient(
            node, ExecuteReconfiguration, "/cdpr/execute_reconfiguration", feedback_sub_qos_profile=FEEDBACK
        )
        deadline = time.monotonic() + timeout
        spin_until(
            executor,
            client.server_is_ready,
            deadline,
            "action server /cdpr/execute_reconfiguration (is winch_sim_node up?)",
        )
        sent = client.send_goal_async(
            ExecuteReconfiguration.Goal(plan=plan), feedback_callback=lambda m: on_feedback(m.feedback)
        )
        spin_until(executor, sent.done, deadline, "goal response")
        handle = sent.result()
        if not handle.accepted:
            raise NoAnswer("the goal was rejected")
        result = handle.get_result_async()
        try:
            spin_until(executor, result.done, deadline, "execution result")
        except KeyboardInterrupt:
            cancel = handle.cancel_goal_async()
            spin_until(executor, cancel.done, time.monotonic() + 5, "cancel response")
            spin_until(executor, result.done, time.monotonic() + 60, "execution result after cancel")
            raise
        return result.result().result
