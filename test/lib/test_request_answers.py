"""A reconfiguration request against the current state, as a library (request.validate and
request.answer, no ROS): each malformed request is refused with an error naming its field, a
well-formed one gets its defaults (the current pose, the robot's max_cables), and the goal is
checked at its own orientation."""

import dataclasses

import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.budget import Budget
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.operation.current_state import WinchFault
from cdpr_reconfig_ros.operation.request import Admission, Request, answer, validate
from cdpr_reconfig_ros.vocabulary import ErrorCode, Fault

UP = (0.0, 0.0, 0.0, 1.0)
HERE = Pose.of(R_INIT, (0.0, 0.0, 0.1, 0.99498743710662))  # the estimated current pose, slightly turned


@pytest.mark.parametrize(
    "request_, field, message",
    [
        (
            Request((), None, None, 0, False),
            "goal_configuration",
            "is empty: name at least one cable, or give a goal pose",
        ),
        (
            Request(((99, 1),) + C_FIN[1:], None, None, 0, False),
            "goal_configuration",
            "unknown frame anchor 99 in 99:1 (robot has ids 1..20)",
        ),
        (Request((C_FIN[0],) + C_FIN, None, None, 0, False), "goal_configuration", "duplicate cable 8:1"),
        (
            Request(((8, 1), (8, 2)) + C_FIN[2:], None, None, 0, False),
            "goal_configuration",
            "frame anchor 8 is used twice (8:1,8:2), but planner.one_cable_per_frame_anchor is on in the robot file",
        ),
        (
            Request(C_FIN, (6.0, 2.0, 1.83), UP, 0, False),
            "goal_pose.position",
            "x = 6 m is above frame.bounds.max x = 5.4 m (poses lie inside the frame box)",
        ),
        (
            Request(C_FIN, R_FIN, (0.0, 0.0, 0.0, 2.0), 0, False),
            "goal_pose.orientation",
            "must be a unit quaternion (norm 2)",
        ),
        (
            Request(C_FIN[:4], R_FIN, UP, 7, False),
            "max_cables",
            "7 is smaller than the current configuration's 8 cables",
        ),
        (
            Request(C_FIN + ((1, 1),), R_FIN, UP, 8, False),
            "max_cables",
            "8 is smaller than the goal configuration's 9 cables",
        ),
        (Request(C_FIN, R_FIN, UP, 13, False), "max_cables", "13 exceeds the 12 winches of the cell"),
    ],
    ids=[
        "empty",
        "unknown anchor",
        "duplicate",
        "frame anchor twice",
        "outside",
        "not unit",
        "below current",
        "below goal",
        "above winches",
    ],
)
def test_a_malformed_request_is_refused_naming_its_field(robot, request_, field, message):
    with pytest.raises(InputError) as refused:
        validate(robot, request_, C_INIT, HERE, 12)
    assert (refused.value.field, refused.value.message) == (field, message)


def test_a_well_formed_request_gets_its_defaults(robot):
    goal, pose, m_max = validate(robot, Request(C_FIN, None, None, 0, False), C_INIT, HERE, 12)
    assert (tuple(goal), pose, m_max) == (C_FIN, HERE, robot.max_cables)
    goal, pose, m_max = validate(
        robot, Request(C_FIN, [4.05, 2, 1.83], (0.0, 0.0, 0.0, -1.0), 9, False), C_INIT, HERE, 9
    )
    assert m_max == 9 and pose == Pose((4.05, 2.0, 1.83), (0.0, 0.0, 0.0, -1.0))
    assert all(isinstance(x, float) for x in pose.position)


def test_without_a_goal_pose_the_goal_is_checked_at_the_current_pose(robot, at_r_init):
    refused = answer(robot, Request(C_FIN, None, None, 0, False), at_r_init, 12)
    assert refused.code == ErrorCode.GOAL_NOT_STABLE and refused.plan is None, refused.message
    assert refused.message.startswith(
        "the goal configuration 8:1,4:2,5:3,7:4,16:5,12:6,13:7,15:8 is not minimal-stable"
    )


def test_the_goal_is_checked_at_its_orientation(robot, at_r_init):
    """C_fin holds the platform at r_fin turned 0.2 rad about z, not turned 0.3 rad."""
    turned = [tuple(Rotation.from_euler("z", a).as_quat()) for a in (0.2, 0.3)]
    ok = answer(robot, Request(C_FIN, R_FIN, turned[0], 12, False), at_r_init, 12)
    assert ok.code == ErrorCode.NONE and ok.plan.steps[-1].pose.orientation == pytest.approx(turned[0]), ok.message
    refused = answer(robot, Request(C_FIN, R_FIN, turned[1], 12, False), at_r_init, 12)
    assert refused.code == ErrorCode.GOAL_NOT_STABLE and "no tensions in" in refused.message, refused.message


def test_the_answer_carries_the_plan_made_with_the_given_objective_and_budget(robot, at_r_init):
    request = Request(C_FIN, R_FIN, UP, 12, False)
    ok = answer(robot, request, at_r_init, 12, objective="eigenvalue-margin")
    assert ok.code == ErrorCode.NONE and ok.success and ok.message == ok.plan.message and ok.plan.success
    assert ok.plan.objective == "eigenvalue-margin" and not ok.plan.auto_pose and ok.plan.max_cables == 12
    starved = answer(robot, request, at_r_init, 12, budget=Budget(60.0, 100))
    assert starved.code == ErrorCode.NO_PLAN and not starved.success and starved.plan is not None
    assert starved.message == starved.plan.message and "planner.budget_evaluations" in starved.message


def test_a_current_state_that_breaks_a_planner_rule_is_an_invalid_request(robot, at_r_init):
    """Frame anchor 1 used twice in the measured set: the planner refuses it, the answer names it."""
    doubled = dataclasses.replace(at_r_init, cables=at_r_init.cables + ((1, 2),))
    refused = answer(robot, Request(C_FIN, R_FIN, UP, 12, False), doubled, 12)
    assert refused.code == ErrorCode.INVALID_REQUEST and refused.plan is None
    assert refused.message.startswith("cannot plan from the current state: initial: frame anchor 1 is used twice")


JAM_1 = WinchFault(1, Fault.WINCH_JAM, (1, 1), True)  # C_init's cable 1:1 on a jammed winch
BREAK_7 = WinchFault(7, Fault.CABLE_BREAK, (2, 9), False)  # a free winch's cable broke: winch 7 out of service


@pytest.mark.parametrize(
    ("faults", "held", "hint"),
    [
        ((), True, ""),
        ((JAM_1, BREAK_7), False, " (after {}; {})"),
        ((JAM_1, BREAK_7), True, " (after {}; {}); a recover request plans back into the limits"),
    ],
    ids=["no fault", "faults, not held", "faults, held"],
)
def test_a_state_not_minimal_stable_names_its_faults_and_points_to_recover_when_held(
    robot, at_r_init, faults, held, hint
):
    state = dataclasses.replace(
        at_r_init, reason="cable 1:1 measures 1700.00 N > f_max", faults=faults, held_reason=None if held else "lost"
    )
    refused = answer(robot, Request(C_FIN, R_FIN, UP, 0, False), state, 12)
    assert refused.code == ErrorCode.STATE_NOT_STABLE and refused.plan is None
    assert refused.message == (
        "the current state 1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8 is not minimal-stable as measured: "
        "cable 1:1 measures 1700.00 N > f_max" + hint.format(*(f.describe() for f in faults))
    )


def test_a_recover_request_takes_no_goal_and_plans_with_the_given_objective(robot, at_r_init):
    recover = Request((), None, None, 0, False, True)
    with_goal = answer(robot, dataclasses.replace(recover, goal=C_FIN), at_r_init, 12)
    assert with_goal.code == ErrorCode.INVALID_REQUEST and with_goal.plan is None
    assert with_goal.message == "goal_configuration: must be empty in a recover request (the recovery chooses the set)"
    assert robot.planner.objective != "eigenvalue-margin"
    done = answer(robot, recover, at_r_init, 12, objective="eigenvalue-margin")
    assert done.code == ErrorCode.NONE and "no step" in done.message and done.message == done.plan.message
    assert done.plan.objective == "eigenvalue-margin"


def test_the_usable_winches_cap_only_a_max_cables_of_0(robot, at_r_init):
    """Winch 7 out of service leaves 11: max_cables 0 becomes 11, 10 stays 10, 12 is refused."""
    broken = dataclasses.replace(at_r_init, faults=(BREAK_7,))
    move = (1.5, 2.1, 1.9)  # held by C_init: a move plan
    for asked, planned in ((0, 11), (10, 10)):
        ok = answer(robot, Request(C_INIT, move, UP, asked, False), broken, 12)
        assert ok.code == ErrorCode.NONE and ok.plan.max_cables == planned, ok.message
    refused = answer(robot, Request(C_INIT, move, UP, 12, False), broken, 12)
    assert refused.code == ErrorCode.INVALID_REQUEST
    assert refused.message == "max_cables: 12 exceeds the 11 winches of the cell"


def test_a_healthy_cell_with_fewer_winches_than_the_robot_caps_max_cables_0_too(robot, at_r_init):
    """A cell of 10 winches (the simulation's max_cables 10), none faulty: a default request plans
    with at most 10 cables (it used to be refused as 12 > 10 until a fault appeared); 11 is refused."""
    move = (1.5, 2.1, 1.9)
    ok = answer(robot, Request(C_INIT, move, UP, 0, False), at_r_init, 10)
    assert ok.code == ErrorCode.NONE and ok.plan.max_cables == 10, ok.message
    refused = answer(robot, Request(C_INIT, move, UP, 11, False), at_r_init, 10)
    assert refused.message == "max_cables: 11 exceeds the 10 winches of the cell"


def test_the_request_s_auto_pose_reaches_the_planner(robot, at_r_init):
    for auto_pose in (True, False):
        ok = answer(robot, Request(C_INIT, (1.5, 2.1, 1.9), UP, 0, auto_pose), at_r_init, 12)
        assert ok.code == ErrorCode.NONE and ok.plan.auto_pose == auto_pose, ok.message


def test_a_jammed_cable_refuses_auto_pose_even_at_the_current_pose(robot, at_r_init):
    jammed = dataclasses.replace(at_r_init, faults=(JAM_1,))
    assert answer(robot, Request(C_INIT, None, None, 0, False), jammed, 12).code == ErrorCode.NONE
    refused = answer(robot, Request(C_INIT, None, None, 0, True), jammed, 12)
    assert refused.code == ErrorCode.WINCH_FAULT and refused.plan is None
    assert refused.message == (
        "winch 1 (1:1) is jammed: its drum cannot pay cable in or out; its tension would change along a move: "
        "only reconfigurations at the current pose are planned"
    )


def test_a_plan_whose_state_fails_with_the_jammed_tension_fixed_is_a_winch_fault(robot, at_r_init):
    """The jammed cable 1:1 measured at 2 f_max (3200 N): the plan found (C_init, no step) cannot
    hold the platform with that tension fixed."""
    tensions = (2 * robot.force_max,) + at_r_init.tensions[1:]
    jammed = dataclasses.replace(at_r_init, faults=(JAM_1,), tensions=tensions)
    refused = answer(robot, Request(C_INIT, None, None, 0, False), jammed, 12)
    assert refused.code == ErrorCode.WINCH_FAULT and refused.plan is None
    assert refused.message.startswith(
        "the plan found cannot keep the jammed cable(s): step 0 (start 1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8) "
        "with 1:1 at 3200.00 N fixed: "
    ), refused.message


def test_a_queue_of_depth_0_refuses_the_second_request_with_none_waiting():
    queue = Admission(0)
    assert queue.enter() is None
    busy = queue.enter()
    assert busy.code == ErrorCode.BUSY and busy.message == (
        "the planner is busy: 1 request is being planned and 0 wait (queue_depth 0); call again later"
    )
