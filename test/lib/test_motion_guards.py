"""Motion only when asked (issue 15, cell side), the library and in-process parts: a jam never
hides a cable break, a failing callback is caught and counted, replay's names under a namespace
and the scope of its live node check (over DDS: ``test_cell_motion.py``)."""

import pytest
from physics_cases import reference_robot

from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK, WINCH_JAM
from cdpr_reconfig_ros.errors import InputError

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_ros.nodes import conversions as conv  # noqa: E402

PLAN_TOPIC = names.absolute(names.RECONFIGURATION_PLAN)


def finished(coroutine):
    """The value of a coroutine that completes without waiting (a drill's plan needs no planner)."""
    try:
        coroutine.send(None)
    except StopIteration as done:
        return done.value
    raise AssertionError("the coroutine waited")


def test_a_jam_on_a_broken_winch_is_refused_and_the_break_code_stays():
    from execution_cases import new_cell

    cell = new_cell(reference_robot())
    winch = cell.sim.winch_of((9, 5))
    cell.inject(winch.winch_id, CABLE_BREAK)
    with pytest.raises(InputError, match="broken cable"):
        cell.inject(winch.winch_id, WINCH_JAM)
    assert winch.fault == CABLE_BREAK and winch.connection is None


def test_a_failing_callback_is_logged_counted_and_the_node_keeps_ticking(experiment_1):
    from cdpr_reconfig_ros.nodes.winch_sim_node import WinchSimNode

    drill = ["-p", "drill_accept_unverified_plans:=true"]  # no planner vouches for the test's plan
    rclpy.init(args=["--ros-args", "-p", "single_instance_wait:=0.0", *drill, "-r", "__ns:=/guard_test"])
    try:
        node = WinchSimNode()
        tick = next(t for t in node.timers if abs(t.timer_period_ns - node.dt * 1e9) < 1)
        steps = conv.plan_msg(experiment_1, "copacabana", "world")
        execution, _ = finished(node._start(steps))
        assert execution is not None and node.cell.busy
        real_tick, calls = node.cell.tick, []

        def broken_tick():
            calls.append(1)
            raise FloatingPointError("the plant diverged")

        node.cell.tick = broken_tick
        tick.callback()  # caught: logged, counted, the execution stopped as a fault
        tick.callback()
        assert node.guard.errors["tick"] == 2 and len(calls) == 2
        assert execution.state == "fault" and "internal error in the control tick" in execution.message
        node.cell.tick = real_tick
        tick.callback()  # the next tick runs normally
        assert node.guard.errors["tick"] == 2
        assert node.cell.status().state == "fault"
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_replay_names_under_a_namespace_and_the_scope_of_the_live_node_check():
    from cdpr_reconfig_ros.nodes.graph import in_scope
    from cdpr_reconfig_ros.nodes.replayer import published_name

    assert published_name(PLAN_TOPIC, None) == PLAN_TOPIC
    assert published_name(PLAN_TOPIC, "/review") == "/review/reconfiguration_plan"
    assert published_name("/cdpr/sim/x", "/a/b") == "/a/b/sim/x"
    assert published_name("/clock", "/review") == "/review/clock"
    assert published_name("/cdprx/y", "/review") == "/review/cdprx/y"
    assert in_scope("/review", "/review") and in_scope("/review/sub", "/review") and in_scope("/cdpr", None)
    assert not in_scope("/cdpr", "/review") and not in_scope("/reviewer", "/review")
