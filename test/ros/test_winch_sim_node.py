"""winch_sim_node over real DDS, in its own process: plans from the topic and the action are
executed with the planned poses and tensions, unsafe or mismatching plans are refused, cancel,
faults and parameters (motion only when asked: ``test_cell_motion.py``)."""

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, reference_robot

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.planning.plans import DETACH, PlanStep
from cdpr_reconfig_ros.stability.criterion import check

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchState  # noqa: E402
from cdpr_reconfig_interfaces.srv import InjectFault  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_cells import Observer, plan_with_id, send_goal, start_sim, wait_result  # noqa: E402

from cdpr_reconfig_ros.nodes import conversions as conv  # noqa: E402

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope="module")
def experiment_1():
    result = plan(reference_robot(), C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), 12)
    assert result.success
    return result


def check_step_reports(reports, steps):
    """Every completed step within 1 mm of its planned pose and each tension within 1 % (or 1 N)."""
    assert [r[0] for r in reports] == list(range(len(steps)))
    for index, configuration, tensions, error in reports:
        step = steps[index]
        assert cfg.as_set(configuration) == cfg.as_set(step.configuration), index
        planned = dict(zip(step.configuration, step.tensions, strict=False))
        for cable, f in zip(configuration, tensions, strict=False):
            assert abs(f - planned[cable]) <= max(0.01 * planned[cable], 1.0), (index, cable, f, planned[cable])
        assert error < 1e-3, (index, error)


def test_plan_published_before_the_sim_starts_is_executed_when_asked(ros_node, ros_process, experiment_1):
    obs = Observer(ros_node, "plan_publisher")
    pub = obs.node.create_publisher(ReconfigurationPlan, names.absolute(names.RECONFIGURATION_PLAN), LATCHED)
    pub.publish(plan_with_id(experiment_1, "latched-1", obs.node))
    sim = start_sim(ros_process, "-p", "execute_latched_on_start:=true")
    final = obs.final_state()
    assert final.state == ExecutionStatus.STATE_DONE, final.message
    assert final.plan_id == "latched-1"
    firsts = {}
    for s in obs.statuses:  # the first status after each completed step carries its measured state
        if s.step_count and s.steps_completed and s.steps_completed not in firsts:
            firsts[s.steps_completed] = s
    reports = [
        (n - 1, conv.cables_of(s.configuration), list(s.tensions), s.position_error) for n, s in sorted(firsts.items())
    ]
    check_step_reports(reports, experiment_1.steps)
    obs.spin_until(lambda: obs.states and obs.attached() == set(C_FIN), 60, "winch states at C_fin")
    tensions = {
        (w.connection.frame_anchor, w.connection.platform_anchor): w.tension
        for w in obs.states[-1].winches
        if w.attached
    }
    planned = dict(zip(experiment_1.steps[-1].configuration, experiment_1.steps[-1].tensions, strict=False))
    assert all(abs(tensions[c] - planned[c]) <= 1e-3 * planned[c] for c in planned)
    assert "plan executed" in final.message
    sim.stop()
    assert sim.popen.returncode == 0, sim.output()


def test_action_executes_with_feedback_per_step_and_rejects_a_second(ros_node, ros_process, experiment_1):
    start_sim(ros_process)
    obs = Observer(ros_node, "action_client")
    feedback = []
    goal = plan_with_id(experiment_1, "action-1", obs.node)
    _, handle = send_goal(obs, goal, lambda m: feedback.append(m.feedback))
    obs.spin_until(lambda: feedback, 60, "first feedback")
    _, second = send_goal(obs, plan_with_id(experiment_1, "action-2", obs.node), lambda m: None)
    rejected = wait_result(obs, second, 20)
    assert not rejected.result.success and "another plan is executing" in rejected.result.message
    result = wait_result(obs, handle)
    assert result.result.success, result.result.message
    assert set(conv.cables_of(result.result.final_configuration)) == set(C_FIN)
    assert np.allclose(
        [result.result.final_pose.position.x, result.result.final_pose.position.y, result.result.final_pose.position.z],
        R_FIN,
        atol=1e-6,
    )
    done = [f for f in feedback if f.step_complete]
    reports = [(f.step_index, conv.cables_of(f.configuration), list(f.tensions), f.position_error) for f in done]
    check_step_reports(reports, experiment_1.steps)


def test_mismatching_plan_is_refused_naming_both(ros_node, ros_process, experiment_1):
    start_sim(
        ros_process,
        "-p",
        f"initial_configuration:={cfg.format_cables(C_FIN)}",
        "-p",
        f"initial_position:=[{R_FIN[0]}, {R_FIN[1]}, {R_FIN[2]}]",
    )
    obs = Observer(ros_node, "mismatch_client")
    _, handle = send_goal(obs, conv.plan_msg(experiment_1, "copacabana", "world"), lambda m: None)
    result = wait_result(obs, handle).result
    assert not result.success and result.final_state == ExecutionStatus.STATE_REFUSED
    assert cfg.format_cables(cfg.canonical(C_INIT)) in result.message
    assert cfg.format_cables(cfg.canonical(C_FIN)) in result.message
    assert set(conv.cables_of(result.final_configuration)) == set(C_FIN)


def test_unsafe_detach_is_refused_and_the_state_held(ros_node, ros_process, experiment_1):
    robot = reference_robot()
    steps = list(experiment_1.steps[:5])  # START and the four attaches at r_init
    now = list(steps[-1].configuration)
    for cable in [c for c in now if c[0] in range(9, 17)]:
        now.remove(cable)
        res = check(robot, now, R_INIT)
        steps.append(PlanStep(DETACH, cable, steps[4].pose, tuple(now), res.tensions, res.classification, 0.0, 0.0))
    bad = [check(robot, s.configuration, R_INIT).minimal_stable for s in steps].index(False)
    hand_made = conv.plan_msg(experiment_1, "copacabana", "world")
    hand_made.steps = [conv.step_msg(s) for s in steps]
    start_sim(ros_process)
    obs = Observer(ros_node, "unsafe_client")
    _, handle = send_goal(obs, hand_made, lambda m: None)
    result = wait_result(obs, handle).result
    assert not result.success and result.failed_step == bad, result.message
    assert result.final_state == ExecutionStatus.STATE_REFUSED and "refused" in result.message
    obs.spin_until(lambda: obs.states and obs.attached() == set(steps[bad - 1].configuration), 60, "held state")
    winches = [w for w in obs.states[-1].winches if w.attached]
    assert all(robot.force_min - 1e-6 <= w.tension <= robot.force_max for w in winches)


def test_cancel_stops_at_a_step_boundary(ros_node, ros_process, experiment_1):
    start_sim(ros_process, "-p", "ramp_time:=0.5")
    obs = Observer(ros_node, "cancel_client")
    feedback = []
    _, handle = send_goal(
        obs, conv.plan_msg(experiment_1, "copacabana", "world"), lambda m: feedback.append(m.feedback)
    )
    obs.spin_until(lambda: any(f.step_complete and f.step_index >= 1 for f in feedback), 60, "step 1")
    cancel = handle.cancel_goal_async()
    obs.spin_until(cancel.done, 60, "cancel response")
    result = wait_result(obs, handle).result
    assert not result.success and result.final_state == ExecutionStatus.STATE_IDLE and "cancelled" in result.message
    last = max(f.step_index for f in feedback if f.step_complete)
    assert last < len(experiment_1.steps) - 1
    assert set(conv.cables_of(result.final_configuration)) == set(experiment_1.steps[last].configuration)


def test_cable_break_shows_in_states_and_status_and_bad_parameters_are_refused(ros_node, ros_process, service_caller):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    start_sim(ros_process)
    obs = Observer(ros_node, "fault_client")
    obs.spin_until(lambda: obs.states, 60, "winch states")
    winch = next(
        w for w in obs.states[-1].winches if (w.connection.frame_anchor, w.connection.platform_anchor) == (9, 5)
    )
    client = obs.node.create_client(InjectFault, names.absolute(names.INJECT_FAULT))
    bad = service_caller(obs.executor, client, InjectFault.Request(winch_id=99, fault=1))
    assert not bad.success and "no winch 99" in bad.message
    reply = service_caller(
        obs.executor, client, InjectFault.Request(winch_id=winch.winch_id, fault=InjectFault.Request.FAULT_CABLE_BREAK)
    )
    assert reply.success and "9:5" in reply.message, reply.message
    obs.spin_until(lambda: obs.statuses and obs.statuses[-1].state == ExecutionStatus.STATE_FAULT, 60, "fault")
    obs.spin_until(lambda: (9, 5) not in obs.attached(), 60, "the broken cable gone")
    broken = next(w for w in obs.states[-1].winches if w.winch_id == winch.winch_id)
    assert broken.fault == WinchState.FAULT_CABLE_BREAK and broken.tension == 0.0 and not broken.attached
    jam = service_caller(
        obs.executor, client, InjectFault.Request(winch_id=winch.winch_id, fault=InjectFault.Request.FAULT_WINCH_JAM)
    )
    assert not jam.success and "broken cable" in jam.message, jam.message
    seen = len(obs.states)
    obs.spin_until(lambda: len(obs.states) > seen + 5, 10, "winch states after the refused jam")
    broken = next(w for w in obs.states[-1].winches if w.winch_id == winch.winch_id)
    assert broken.fault == WinchState.FAULT_CABLE_BREAK  # the break code stays

    setter = obs.node.create_client(SetParameters, names.absolute(names.WINCH_SIM_NODE) + "/set_parameters")
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0)
    res = service_caller(
        obs.executor, setter, SetParameters.Request(parameters=[Parameter(name="ramp_time", value=value)])
    )
    assert not res.results[0].successful and "ramp_time" in res.results[0].reason
    getter = obs.node.create_client(GetParameters, names.absolute(names.WINCH_SIM_NODE) + "/get_parameters")
    got = service_caller(obs.executor, getter, GetParameters.Request(names=["ramp_time"]))
    assert got.values[0].double_value == 0.05


def test_markers_show_frame_anchors_platform_and_tension_coloured_cables(ros_node, ros_process):
    from visualization_msgs.msg import Marker, MarkerArray

    start_sim(ros_process)
    obs = Observer(ros_node, "marker_client")
    got = []
    obs.node.create_subscription(MarkerArray, names.absolute(names.MARKERS), got.append, 10)
    obs.spin_until(lambda: got, 60, "markers")
    markers = {m.ns: m for m in got[-1].markers}
    assert set(markers) == {"frame", "frame_anchors", "platform", "cables", "step"}
    assert markers["frame"].type == Marker.LINE_LIST and len(markers["frame"].points) == 24
    assert len(markers["frame_anchors"].points) == 20
    cables = markers["cables"]
    assert len(cables.points) == 2 * len(C_INIT) and len(cables.colors) == len(cables.points)
    assert all(c.b < 1.0 and c.a == 1.0 for c in cables.colors)  # tensioned: not the f_min blue, not grey
    p = markers["platform"].pose.position
    assert np.allclose([p.x, p.y, p.z], R_INIT, atol=1e-6)
    assert "idle" in markers["step"].text and got[-1].markers[0].header.frame_id == "world"
