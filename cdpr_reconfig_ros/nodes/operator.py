"""Operator-side ROS clients (the command line's ``request``, ``status`` and ``execute``).

Each call runs a short-lived node in its own rclpy context, waits with a timeout on every step,
and raises :class:`NoAnswer` when a service, action or topic does not answer in time. A service
call is sent once and never again (a call still in flight may yet be answered); an execution is
watched and given up when its action server vanishes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field

import rclpy
from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import PlanReconfiguration
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from .. import names
from ..errors import NoAnswer
from ..kinematics import Pose
from . import conversions as conv
from .qos import FEEDBACK, LATCHED, STATE, STATUS_PERIOD
from .spin import default_dds_transports

DISCOVERY_TIMEOUT = 10.0  # s to find the service or action server, before a call's own timeout starts
MATCH_SETTLE = 0.5  # s the service must stay available before the one call is sent (rmw_fastrtps #842)
STATUS_SLACK = 0.25  # s beyond STATUS_PERIOD a current status may lag the winch states (ticks, delivery)
VANISHED_AFTER = 3.0  # s without the action server in the graph or a winch state: the server is gone
CANCEL_TIMEOUT = 5.0  # s to wait for the answer to a cancel
VANISHED_CANCEL_TIMEOUT = 1.0  # s to wait for it from a server that vanished
PLAN_SERVICE = names.absolute(names.PLAN_RECONFIGURATION)
EXECUTE_ACTION = names.absolute(names.EXECUTE_RECONFIGURATION)
WINCH_STATES_TOPIC = names.absolute(names.WINCH_STATES)

#: A stop request: a list a signal handler appends to (set when non-empty); ``()`` is never set.
Flag = list | tuple


@contextmanager
def client_node(name: str):
    """(node, executor) in a private context, shut down on exit."""
    default_dds_transports()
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


def spin_until(executor, done: Callable[[], bool], deadline: float, what: str, watch=None, stop: Flag = ()) -> None:
    """Spin until ``done()``; NoAnswer after ``deadline`` (or from ``watch.check()``, if given),
    KeyboardInterrupt once ``stop`` is set (raised here, between callbacks: an exception raised by a
    signal handler inside a callback that rclpy's C++ layer called is turned into a TypeError)."""
    while not done():
        if stop:
            raise KeyboardInterrupt
        if time.monotonic() > deadline:
            raise NoAnswer(f"no {what} within the timeout")
        executor.spin_once(timeout_sec=0.05)
        if watch is not None:
            watch.check()


def wait_until_matched(executor, client, deadline: float, what: str, stop: Flag = ()) -> None:
    """Wait until ``client``'s service has been available for :data:`MATCH_SETTLE` s without a break.

    ``service_is_ready`` turns true once the client sees the server's endpoints; the server may
    not have matched the client's reply reader yet, and a reply sent before that is lost
    (rmw_fastrtps #842). The settle time lets the server's side of the discovery complete, so the
    single call is not sent into that gap."""
    ready_since = None
    while True:
        if stop:
            raise KeyboardInterrupt
        now = time.monotonic()
        if not client.service_is_ready():
            ready_since = None
        elif ready_since is None:
            ready_since = now
        elif now - ready_since >= MATCH_SETTLE:
            return
        if now > deadline:
            raise NoAnswer(f"no {what} within {DISCOVERY_TIMEOUT:g} s")
        executor.spin_once(timeout_sec=0.05)


def request_plan(
    goal,
    goal_pose: Pose | None,
    max_cables: int,
    auto_pose: bool,
    timeout: float,
    recover: bool = False,
    stop: Flag = (),
) -> PlanReconfiguration.Response:
    """Call the planning service once: wait for the service (at most :data:`DISCOVERY_TIMEOUT`
    s), send the request, wait ``timeout`` s for its answer; never re-sent. ``recover``: a
    recovery request (``goal`` empty). ``stop`` set: KeyboardInterrupt (as for each call here)."""
    req = PlanReconfiguration.Request(
        goal_configuration=conv.cables_msg(goal),
        use_goal_pose=goal_pose is not None,
        max_cables=int(max_cables),
        auto_pose=bool(auto_pose),
        recover=bool(recover),
    )
    if goal_pose is not None:
        req.goal_pose = conv.pose_msg(goal_pose)
    with client_node(names.REQUEST_NODE) as (node, executor):
        client = node.create_client(PlanReconfiguration, PLAN_SERVICE)
        wait_until_matched(
            executor,
            client,
            time.monotonic() + DISCOVERY_TIMEOUT,
            f"service {PLAN_SERVICE} (is {names.PLANNER_NODE} up?)",
            stop,
        )
        future = client.call_async(req)
        try:
            spin_until(executor, future.done, time.monotonic() + timeout, "answer", stop=stop)
        except NoAnswer:
            client.remove_pending_request(future)
            raise NoAnswer(
                f"no answer from {PLAN_SERVICE} within {timeout:g} s; the request was sent once and not "
                f"re-sent, {names.PLANNER_NODE} may still answer it (and publish its plan)"
            ) from None
        return future.result()


@dataclass
class Snapshot:
    """The latest message of each topic an operator looks at (None: not received in time) and
    one line per node whose topics did not come (``missing``)."""

    winch_states: WinchStates | None = None
    estimated_pose: PoseStamped | None = None
    platform_pose: PoseStamped | None = None
    status: ExecutionStatus | None = None
    plan: ReconfigurationPlan | None = None
    missing: list[str] = field(default_factory=list)


#: (type, topic, Snapshot attribute, QoS, publishing node); the plan last: there is none before a request
STATUS_TOPICS = (
    (WinchStates, names.WINCH_STATES, "winch_states", STATE, names.WINCH_SIM_NODE),
    (PoseStamped, names.ESTIMATED_POSE, "estimated_pose", STATE, names.PLANNER_NODE),
    (PoseStamped, names.PLATFORM_POSE, "platform_pose", STATE, names.WINCH_SIM_NODE),
    (ExecutionStatus, names.EXECUTION_STATUS, "status", LATCHED, names.WINCH_SIM_NODE),
    (ReconfigurationPlan, names.RECONFIGURATION_PLAN, "plan", LATCHED, names.PLANNER_NODE),
)


def snapshot(timeout: float, stop: Flag = ()) -> Snapshot:
    """Wait up to ``timeout`` for one message of each topic (the plan only briefly once the others
    are in); ``missing`` names each node whose topics did not come. Raises NoAnswer when nothing came."""
    snap = Snapshot()
    with client_node(names.STATUS_NODE) as (node, executor):
        for msg_type, topic, attr, qos, _ in STATUS_TOPICS:
            node.create_subscription(msg_type, names.absolute(topic), lambda m, a=attr: setattr(snap, a, m), qos)

        def got(attrs):
            return all(getattr(snap, a) is not None for a in attrs)

        def current_status():  # not one of the history a late joiner gets first (STATUS depth 10)
            if snap.status is None or snap.winch_states is None:
                return False
            age = _stamp(snap.winch_states.header.stamp) - _stamp(snap.status.header.stamp)
            return age <= STATUS_PERIOD + STATUS_SLACK

        essential = [t[2] for t in STATUS_TOPICS[:4]]
        try:
            spin_until(executor, lambda: got(essential) and current_status(), time.monotonic() + timeout, "", stop=stop)
            spin_until(executor, lambda: got(["plan"]), time.monotonic() + 0.5, "", stop=stop)
        except NoAnswer:
            pass
        running = {name for name, _ in node.get_node_names_and_namespaces()}
    snap.missing = _missing(snap, running, timeout)
    if not any(getattr(snap, t[2]) is not None for t in STATUS_TOPICS):
        raise NoAnswer(f"nothing received on {names.NAMESPACE}/* within {timeout:g} s: " + "; ".join(snap.missing))
    return snap


def _stamp(stamp) -> float:
    """A header stamp [s]."""
    return stamp.sec + 1e-9 * stamp.nanosec


def _missing(snap: Snapshot, running: set[str], timeout: float) -> list[str]:
    """One line per node with a topic that did not come: not running, or running but silent."""
    silent: dict[str, list[str]] = {}
    for _, topic, attr, _, publisher in STATUS_TOPICS[:4]:
        if getattr(snap, attr) is None:
            silent.setdefault(publisher, []).append(names.absolute(topic))
    lines = []
    for publisher, topics in silent.items():
        if publisher not in running:
            lines.append(f"{publisher} is not running: no {', '.join(topics)}")
        elif publisher == names.PLANNER_NODE and snap.winch_states is None:
            lines.append(f"{publisher} is running but sent no {', '.join(topics)} (it needs {WINCH_STATES_TOPIC})")
        else:
            lines.append(f"{publisher} is running but sent no {', '.join(topics)} within {timeout:g} s")
    return lines


def latest_plan(timeout: float, stop: Flag = ()) -> ReconfigurationPlan:
    """The plan last published on the plan topic (transient local)."""
    got: list[ReconfigurationPlan] = []
    topic = names.absolute(names.RECONFIGURATION_PLAN)
    with client_node(names.PLAN_LISTENER_NODE) as (node, executor):
        node.create_subscription(ReconfigurationPlan, topic, got.append, LATCHED)
        spin_until(executor, lambda: bool(got), time.monotonic() + timeout, f"plan on {topic}", stop=stop)
    return got[-1]


class ServerVanished(NoAnswer):
    """The action server left the graph or fell silent during an execution."""


class ServerWatch:
    """Tells when the action server vanished: out of the graph, or no winch state (50 Hz from the
    same node) for :data:`VANISHED_AFTER` s. Rather than the graph alone: a killed process stays
    in the graph until its DDS lease expires (20 s)."""

    def __init__(self, node, client: ActionClient):
        self.client = client
        self.restart()
        node.create_subscription(WinchStates, WINCH_STATES_TOPIC, self._on_state, STATE)

    def restart(self) -> None:
        self.seen = self.heard = time.monotonic()

    def _on_state(self, _msg) -> None:
        self.heard = time.monotonic()

    def check(self) -> None:
        """Raises NoAnswer naming what vanished."""
        now = time.monotonic()
        if self.client.server_is_ready():
            self.seen = now
        if now - self.seen > VANISHED_AFTER:
            why = "gone from the ROS graph"
        elif now - self.heard > VANISHED_AFTER:
            why = f"silent: no {WINCH_STATES_TOPIC}"
        else:
            return
        raise ServerVanished(
            f"the action server {EXECUTE_ACTION} ({names.WINCH_SIM_NODE}) vanished during the execution: {why} "
            f"for more than {VANISHED_AFTER:g} s; the cell's state is unknown, check it with `cdpr-reconfig status`"
        )


def execute(
    plan: ReconfigurationPlan,
    timeout: float,
    on_feedback: Callable[[ExecuteReconfiguration.Feedback], None],
    on_cancel: Callable[[str], None],
    stop: Flag = (),
) -> ExecuteReconfiguration.Result:
    """Send the plan to the execute action and wait for the result, watching the server.
    ``stop`` set while the plan runs cancels the goal (effective at the end of the current step),
    waits for the result (``on_cancel`` gets a line) and raises KeyboardInterrupt. A wait given up
    (the timeout, the server vanished) cancels the goal too and says so in its NoAnswer: no plan
    runs on unwatched (the server also holds at the end of the step once this client is gone)."""
    with client_node(names.EXECUTE_NODE) as (node, executor):
        client = ActionClient(node, ExecuteReconfiguration, EXECUTE_ACTION, feedback_sub_qos_profile=FEEDBACK)
        watch = ServerWatch(node, client)
        spin_until(
            executor,
            client.server_is_ready,
            time.monotonic() + DISCOVERY_TIMEOUT,
            f"action server {EXECUTE_ACTION} (is {names.WINCH_SIM_NODE} up?)",
            stop=stop,
        )
        watch.restart()
        deadline = time.monotonic() + timeout
        sent = client.send_goal_async(
            ExecuteReconfiguration.Goal(plan=plan), feedback_callback=lambda m: on_feedback(m.feedback)
        )
        spin_until(executor, sent.done, deadline, "goal response", watch)  # a goal sent is cancelled, not left
        handle = sent.result()
        if not handle.accepted:
            raise NoAnswer("the goal was rejected")
        result = handle.get_result_async()
        try:
            spin_until(executor, result.done, deadline, "execution result", watch, stop)
        except NoAnswer as exc:  # a vanished server is given a short while only: it cannot answer
            wait = VANISHED_CANCEL_TIMEOUT if isinstance(exc, ServerVanished) else CANCEL_TIMEOUT
            raise NoAnswer(f"{exc}; {_give_up(executor, handle, wait)}") from None
        except KeyboardInterrupt:
            on_cancel("cancelling: the execution stops at the end of the current step")
            cancel = handle.cancel_goal_async()
            spin_until(executor, cancel.done, time.monotonic() + CANCEL_TIMEOUT, "cancel response", watch)
            spin_until(executor, result.done, time.monotonic() + 60, "execution result after cancel", watch)
            on_cancel(f"cancelled: {result.result().result.message}")
            raise
        return result.result().result


def _give_up(executor, handle, wait: float) -> str:
    """Cancel a goal whose wait is given up, waiting ``wait`` [s] for the answer; what came of it."""
    cancel = handle.cancel_goal_async()
    try:
        spin_until(executor, cancel.done, time.monotonic() + wait, "cancel response")
    except NoAnswer:
        return (
            f"its cancel was sent but not confirmed within {wait:g} s (the cell holds at the end "
            "of the current step once this client is gone)"
        )
    if cancel.result().goals_canceling:
        return "the goal was cancelled: the cell stops at the end of the current step"
    return "the goal had already ended when it was cancelled"
