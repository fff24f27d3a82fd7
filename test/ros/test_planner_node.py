"""planner_node over real DDS with winch_sim_node, each in its own process: the service round trip
of experiment 1 executed by the simulation, a second request from where the first left, every
bad request's error code, concurrent calls, parameters, a namespace remap."""

import time

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, reference_robot
from plan_checks import verify

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.msg import ExecutionStatus  # noqa: E402
from ros_cells import PLANNER, Operator, R, goal_request, plan_dict, stamp  # noqa: E402

from cdpr_reconfig_ros.nodes import conversions as conv  # noqa: E402
from cdpr_reconfig_ros.vocabulary import Action  # noqa: E402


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
    op.spin_until(lambda: max(op.estimated) >= stamp(statuses[-1]), 60, "estimates up to the end")
    matched = sorted(set(op.truth) & set(op.estimated))
    for k in matched:
        e, t = op.estimated[k].pose.position, op.truth[k].pose.position
        assert np.linalg.norm([e.x - t.x, e.y - t.y, e.z - t.z]) < 1e-3, k
    ends = {}
    for s in statuses:
        if s.step_count == len(plan.steps):
            ends.setdefault(s.steps_completed, stamp(s))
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
