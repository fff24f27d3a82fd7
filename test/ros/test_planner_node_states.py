"""planner_node's refusals that depend on the cell's state, over real DDS: no state yet, the
broken winch named after an injected cable break (the state it leaves is not minimal-stable), a
stale state once the simulation stops."""

import time

from cdpr_reconfig_interfaces.msg import WinchStates
from cdpr_reconfig_interfaces.srv import InjectFault, PlanReconfiguration
from physics_cases import C_FIN, R_FIN
from ros_cells import PLANNER, SIM, Operator, goal_request

from cdpr_reconfig_ros import names

R = PlanReconfiguration.Response


def test_not_ready_then_not_stable_after_a_cable_break_then_stale(ros_node, ros_process, service_caller):
    planner = ros_process(PLANNER + ["--ros-args", "-p", "state_timeout:=0.5"], ready="planner_node ready")
    op = Operator(ros_node, "states")
    assert op.call(service_caller, goal_request(C_FIN, R_FIN)).error_code == R.ERROR_NOT_READY
    sim = ros_process(SIM, ready="winch_sim_node ready")
    op.spin_until(lambda: op.estimated, 60, "an estimated pose")
    broken = op.node.create_client(InjectFault, names.absolute(names.INJECT_FAULT))
    states = []
    op.node.create_subscription(WinchStates, names.absolute(names.WINCH_STATES), states.append, 10)
    winch = 5  # winch 5 holds C_init's fifth cable 9:5, an upper one
    reply = service_caller(op.executor, broken, InjectFault.Request(winch_id=winch, fault=1))
    assert reply.success and "9:5" in reply.message
    op.spin_until(
        lambda: states and not any(w.attached for w in states[-1].winches if w.winch_id == winch), 60, "a break"
    )
    answer = op.call(service_caller, goal_request(C_FIN, R_FIN))
    assert answer.error_code == R.ERROR_STATE_NOT_STABLE and not answer.success, answer.message  # 3:2 went slack
    assert "(after winch 5 (9:5, detached) has a broken cable); a recover request" in answer.message
    sim.stop()
    stale = answer  # the fault is answered until the last state is older than state_timeout 0.5 s
    deadline = time.monotonic() + 20
    while stale.error_code in (R.ERROR_WINCH_FAULT, R.ERROR_STATE_NOT_STABLE) and time.monotonic() < deadline:
        op.executor.spin_once(timeout_sec=0.1)
        stale = op.call(service_caller, goal_request(C_FIN, R_FIN))
    assert stale.error_code == R.ERROR_STALE_STATE and "old" in stale.message
    assert planner.popen.poll() is None  # still serving
