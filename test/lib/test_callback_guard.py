"""The nodes' one way to fail in a callback (nodes/guard.py), on real rclpy nodes in this process:
an exception is counted per callback, logged at most every LOG_PERIOD, answered by the callback's
own error reply, and the next call runs normally; after a shutdown signal it passes silently."""

import pytest
from physics_cases import reference_robot
from state_readings import readings
from winch_state_messages import states_msg

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.srv import PlanReconfiguration  # noqa: E402

from cdpr_reconfig_ros.nodes.guard import LOG_PERIOD, CallbackGuard  # noqa: E402
from cdpr_reconfig_ros.vocabulary import ErrorCode  # noqa: E402


@pytest.fixture
def planner():
    from cdpr_reconfig_ros.nodes.planner_node import PlannerNode

    rclpy.init(args=["--ros-args", "-p", "single_instance_wait:=0.0", "-r", "__ns:=/guard_test_planner"])
    try:
        node = PlannerNode()
        yield node
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def broken(*_):
    raise RuntimeError("the model is gone")


def test_a_failing_state_callback_is_counted_rejected_as_internal_and_the_next_state_is_taken(planner):
    msg = states_msg(readings(reference_robot()))
    real_take, planner._take = planner._take, broken
    planner.states_sub.callback(msg)
    planner.states_sub.callback(msg)
    assert planner.guard.errors == {"winch state": 2}
    assert planner.rejection.count == 2 and "internal error on a winch state" in planner.rejection.reason
    assert "the model is gone" in planner.rejection.reason and planner.latest is None
    planner._take = real_take
    planner.states_sub.callback(msg)
    assert planner.latest is not None and planner.rejection is None
    assert planner.guard.errors == {"winch state": 2}


def test_a_failing_request_is_answered_internal_with_an_unsuccessful_plan(planner):
    planner._queued = broken
    request, response = PlanReconfiguration.Request(), PlanReconfiguration.Response()
    call = planner.service.callback(request, response)
    with pytest.raises(StopIteration) as done:  # the coroutine ends at its first step
        call.send(None)
    answer = done.value.value
    assert answer is response and not answer.success and answer.error_code == ErrorCode.INTERNAL
    assert answer.message == "internal planner error: RuntimeError('the model is gone')"
    assert not answer.plan.success and answer.plan.message == answer.message
    assert planner.guard.errors == {"request": 1}


def test_errors_are_counted_per_callback_and_pass_silently_after_shutdown(planner):
    guard = CallbackGuard(planner)
    replies = []
    tick = guard.wrap("tick", broken, lambda exc, *args: replies.append((str(exc), args)) or "reply")
    assert guard.wrap("ok", lambda x: 2 * x)(21) == 42
    assert tick(1, 2) == "reply" and tick() == "reply"
    assert replies == [("the model is gone", (1, 2)), ("the model is gone", ())]
    assert guard.wrap("plan", broken)() is None
    assert guard.errors == {"tick": 2, "plan": 1}
    rclpy.try_shutdown()
    assert tick() is None and guard.errors == {"tick": 2, "plan": 1} and len(replies) == 2


def test_a_callback_that_keeps_failing_is_logged_once_per_log_period_with_the_counts(planner, capfd):
    guard = CallbackGuard(planner)
    tick, plan = guard.wrap("tick", broken), guard.wrap("plan", broken)
    tick(), tick(), plan()
    guard._logged["tick"] -= LOG_PERIOD  # the period since the first line has passed
    tick()
    lines = [line for line in capfd.readouterr().err.splitlines() if "callback failed" in line]
    assert [line.split("]: ", 1)[1] for line in lines] == [
        "tick callback failed (1 so far, 1 in all callbacks): RuntimeError: the model is gone",
        "plan callback failed (1 so far, 3 in all callbacks): RuntimeError: the model is gone",
        "tick callback failed (3 so far, 4 in all callbacks): RuntimeError: the model is gone",
    ]
