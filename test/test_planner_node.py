"""planner_node over real DDS with winch_sim_node, each in its own process: the service round trip
of experiment 1 executed by the simulation, a second request from where the first left, every
bad request's error code, concurrent calls, parameters, a namespace remap."""

import sys
import time
from pathlib import Path

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, reference_robot
from test_planner import verify

from cdpr_reconfig_ros import names

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.msg import CableConnection, ExecutionStatus, ReconfigurationPlan  # noqa: E402
from cdpr_reconfig_interfaces.srv import PlanReconfiguration  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from cdpr_reconfig_ros.nodes import conversions as conv  # noqa: E402
from cdpr_reconfig_ros.nodes.qos import LATCHED  # noqa: E402
from cdpr_reconfig_ros.vocabulary import Action, Classification  # noqa: E402

BIN = Path(sys.executable).parent
SIM = [str(BIN / "winch_sim_node"), "--ros-args", "-p", "ramp_time:=0.2", "-p", "move_speed:=2.0"]  # 10 ticks a ramp
PLANNER = [str(BIN / "planner_node")]
R = PlanReconfiguration.Response
ALL = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def goal_request(cables, position=None, orientation=(0.0, 0.0, 0.0, 1.0), max_cables=12, auto_pose=False):
    req = PlanReconfiguration.Request(
        goal_configuration=[CableConnection(frame_anchor=a, platform_anchor=b) for a, b in cables],
        use_goal_pose=position is not None,
        max_cables=max_cables,
        auto_pose=auto_pose,
    )
    if position is not None:
        p, q = req.goal_pose.position, req.goal_pose.orientation
        p.x, p.y, p.z = (float(v) for v in position)
        q.x, q.y, q.z, q.w = (float(v) for v in orientation)
    return req


class Operator:
    """A test node: the service client plus what it sees on the topics."""

    def __init__(self, ros_node, name):
        self.node, self.executor = ros_node(name)
        self.client = self.node.create_client(PlanReconfiguration, names.absolute(names.PLAN_RECONFIGURATION))
        self.plans, self.statuses, self.descriptions = [], [], []
        self.estimated, self.truth = {}, {}
        self.node.create_subscription(
            ReconfigurationPlan, names.absolute(names.RECONFIGURATION_PLAN), self.plans.append, LATCHED
        )
        self.node.create_subscription(
            ExecutionStatus, names.absolute(names.EXECUTION_STATUS), self.statuses.append, ALL
        )
        self.node.create_subscription(
            String, names.absolute(names.ROBOT_DESCRIPTION), self.descriptions.append, LATCHED
        )
        for topic, store in (
            (names.absolute(names.ESTIMATED_POSE), self.estimated),
            (names.absolute(names.PLATFORM_POSE), self.truth),
        ):
            self.node.create_subscription(PoseStamped, topic, lambda m, s=store: s.__setitem__(_stamp(m), m), 1000)

    def call(self, service_caller, request, timeout=30.0):
        return service_caller(self.executor, self.client, request, call_timeout_sec=timeout, attempts=2)

    def spin_until(self, predicate, timeout_sec, what):
        deadline = time.monotonic() + timeout_sec
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.executor.spin_once(timeout_sec=0.05)

    def wait_done(self, since: int):
        """The status that ends the first execution started after ``statuses[since]``."""
        ended = (
            ExecutionStatus.STATE_DONE,
            ExecutionStatus.STATE_REFUSED,
            ExecutionStatus.STATE_FAULT,
            ExecutionStatus.STATE_HOLDING,
        )

        def end():
            started = next(
                (
                    i
                    for i in range(since, len(self.statuses))
                    if self.statuses[i].state == ExecutionStatus.STATE_EXECUTING
                ),
                None,
            )
            return None if started is None else next((s for s in self.statuses[started:] if s.state in ended), None)

        self.spin_until(lambda: end() is not None, 60, "the execution to end")
        return end()


def _stamp(msg):
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def plan_dict(msg: ReconfigurationPlan) -> dict:
    """The JSON form of a plan message, for the planner tests' independent verifier."""
    steps, pose = [], None
    for s in msg.steps:
        action = Action(s.action).label
        position = [s.pose.position.x, s.pose.position.y, s.pose.position.z]
        samples = 0
        if action == "move":
            samples = int(np.ceil(np.linalg.norm(np.subtract(position, pose)) / 0.01)) + 1
        pose = position
        steps.append(
            {
                "action": action,
                "cable": None if action in ("start", "move") else [s.cable.frame_anchor, s.cable.platform_anchor],
                "position": position,
                "orientation": [s.pose.orientation.x, s.pose.orientation.y, s.pose.orientation.z, s.pose.orientation.w],
                "configuration": [list(c) for c in conv.cables_of(s.configuration)],
                "tensions": list(s.tensions),
                "classification": Classification(s.classification).label,
                "path_checked": s.path_checked,
                "path_samples": samples,
            }
        )
    return {"success": msg.success, "message": msg.message, "steps": steps}


def test_experiment_1_round_trip_then_back_from_where_it_left(cell, ros_node, service_caller):
    robot = reference_robot()
    op = Operator(ros_node, "round_trip")
    # the simulated pose too: its subscription can match seconds after the estimate's under load
    op.spin_until(lambda: op.descriptions and op.estimated and op.truth, 60, "robot description, estimate, pose")
    assert "frame:" in op.descriptions[-1].data and "copacabana" in op.descriptions[-1].data
    since = len(op.statuses)
    reply = op.call(service_caller, goal_request(C_FIN, R_FIN))
    assert reply.success and reply.error_code == R.ERROR_NONE, reply.message
    op.spin_until(lambda: op.plans and op.plans[-1].header.stamp == reply.plan.header.stamp, 60, "plan on the topic")
    planned = plan_dict(op.plans[-1])
    start = planned["steps"][0]["position"]  # the estimated pose, to round-off
    assert np.allclose(start, R_INIT, atol=1e-9)
    verify(robot, planned, C_INIT, C_FIN, tuple(start), R_FIN, 12)
    final = op.wait_done(since)
    assert final.state == ExecutionStatus.STATE_DONE, final.message
    assert set(conv.cables_of(final.configuration)) == set(C_FIN)
    _check_estimates(op, op.statuses[since:], reply.plan)

    since = len(op.statuses)  # a second request from the state the first one left
    back = op.call(service_caller, goal_request(C_INIT, R_INIT))
    assert back.success, back.message
    got = plan_dict(back.plan)
    start = got["steps"][0]
    assert set(map(tuple, start["configuration"])) == set(C_FIN)
    assert np.allclose(start["position"], R_FIN, atol=1e-6)
    verify(robot, got, C_FIN, C_INIT, tuple(start["position"]), R_INIT, 12)
    final = op.wait_done(since)
    assert final.state == ExecutionStatus.STATE_DONE and set(conv.cables_of(final.configuration)) == set(C_INIT)


def _check_estimates(op, statuses, plan):
    """The estimate from the cable lengths is within 1 mm of the simulated pose of the same tick,
    at every tick both were seen, and at least one tick of every attach/detach step (the planner
    may skip winch states while it is busy; the platform rests during a ramp)."""
    op.spin_until(lambda: max(op.estimated) >= _stamp(statuses[-1]), 60, "estimates up to the end")
    matched = sorted(set(op.truth) & set(op.estimated))
    for k in matched:
        e, t = op.estimated[k].pose.position, op.truth[k].pose.position
        assert np.linalg.norm([e.x - t.x, e.y - t.y, e.z - t.z]) < 1e-3, k
    ends = {}
    for s in statuses:
        if s.step_count == len(plan.steps):
            ends.setdefault(s.steps_completed, _stamp(s))
    for n in range(2, len(plan.steps) + 1):  # step n - 1 runs between the ends of steps n - 2 and n - 1
        if Action(plan.steps[n - 1].action).label in ("attach", "detach"):
            lo, hi = ends[n - 1], ends[n]
            assert any(lo < k <= hi for k in matched), f"no estimate during step {n - 1}"


BAD_REQUESTS = [
    ("unknown frame anchor", goal_request([(99, 1)] + list(C_INIT[1:])), "goal_configuration", "99"),
    ("unknown platform anchor", goal_request([(1, 42)] + list(C_INIT[1:])), "goal_configuration", "42"),
    ("duplicate connection", goal_request(list(C_INIT) + [C_INIT[0]]), "goal_configuration", "duplicate"),
    ("frame anchor twice", goal_request(list(C_INIT[:-1]) + [(1, 8)]), "goal_configuration", "used twice"),
    ("empty goal", goal_request([]), "goal_configuration", "empty"),
    ("nan position", goal_request(C_FIN, (float("nan"), 2.0, 1.83)), "goal_pose.position", "finite"),
    ("inf position", goal_request(C_FIN, (4.05, float("inf"), 1.83)), "goal_pose.position", "finite"),
    ("non-unit quaternion", goal_request(C_FIN, R_FIN, (0.0, 0.0, 0.5, 0.5)), "goal_pose.orientation", "unit"),
    ("outside the frame", goal_request(C_FIN, (4.05, 2.0, -1.0)), "goal_pose.position", "frame.bounds"),
    ("max_cables below current", goal_request(C_FIN, R_FIN, max_cables=7), "max_cables", "current"),
    (
        "max_cables below goal",
        goal_request(list(C_FIN[:6]) + [(2, 2), (6, 3), (10, 6)], R_FIN, max_cables=8),
        "max_cables",
        "goal",
    ),
    ("more than the winches", goal_request(C_FIN, R_FIN, max_cables=13), "max_cables", "winches"),
]


def test_every_bad_request_gets_its_code_and_the_node_keeps_serving(cell, ros_node, service_caller):
    op = Operator(ros_node, "bad_requests")
    op.spin_until(lambda: op.statuses and op.plans, 60, "a status and the latched plan of the round trip")
    plans_before = len(op.plans)
    for label, request, field, word in BAD_REQUESTS:
        reply = op.call(service_caller, request)
        assert not reply.success and reply.error_code == R.ERROR_INVALID_REQUEST, (label, reply.message)
        assert reply.message.startswith(field) and word in reply.message, (label, reply.message)
        assert not reply.plan.steps
    upper_only = [c for c in C_INIT if c[0] >= 9]  # four top cables at r_init: the lower ones are needed
    unstable = op.call(service_caller, goal_request(upper_only[:3], R_INIT))
    assert unstable.error_code == R.ERROR_GOAL_NOT_STABLE and "not minimal-stable" in unstable.message
    for _ in range(10):
        op.executor.spin_once(timeout_sec=0.05)
    assert len(op.plans) == plans_before  # nothing was published
    here = op.call(service_caller, goal_request(_current(op)))  # the same set at the current pose
    assert here.success, here.message


def _current(op):
    op.spin_until(lambda: op.statuses and op.statuses[-1].configuration, 60, "a status with a configuration")
    return conv.cables_of(op.statuses[-1].configuration)


def test_eight_concurrent_calls_are_all_answered(cell, ros_node, service_caller):
    op = Operator(ros_node, "concurrent")
    current = _current(op)
    op.spin_until(op.client.service_is_ready, 60, "the service")
    op.call(service_caller, goal_request(current))  # discovery settled
    futures = [op.client.call_async(goal_request(current if i % 2 else [])) for i in range(8)]
    op.spin_until(lambda: all(f.done() for f in futures), 60, "eight answers")
    codes = [f.result().error_code for f in futures]
    assert codes == [R.ERROR_INVALID_REQUEST if i % 2 == 0 else R.ERROR_NONE for i in range(8)]


def test_bad_parameter_is_refused_and_kept(cell, ros_node, service_caller):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    node, executor = ros_node("params_client")
    setter = node.create_client(SetParameters, "/cdpr/planner_node/set_parameters")
    bad = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="fastest")
    res = service_caller(executor, setter, SetParameters.Request(parameters=[Parameter(name="objective", value=bad)]))
    assert not res.results[0].successful and "objective" in res.results[0].reason
    getter = node.create_client(GetParameters, "/cdpr/planner_node/get_parameters")
    assert service_caller(executor, getter, GetParameters.Request(names=["objective"])).values[0].string_value == ""


def test_a_namespace_remap_moves_every_endpoint(ros_node, ros_process):
    ros_process(PLANNER + ["--ros-args", "-r", "__ns:=/other"], ready="planner_node ready")
    node, executor = ros_node("namespace_probe")
    topics = {"/other/estimated_pose", "/other/reconfiguration_plan", "/other/robot_description", "/other/winch_states"}
    deadline = time.monotonic() + 20
    while True:
        seen = {n for n, _ in node.get_topic_names_and_types()} | {n for n, _ in node.get_service_names_and_types()}
        if topics | {"/other/plan_reconfiguration"} <= seen and ("planner_node", "/other") in set(
            node.get_node_names_and_namespaces()
        ):
            break
        assert time.monotonic() < deadline, sorted(seen)
        executor.spin_once(timeout_sec=0.1)
