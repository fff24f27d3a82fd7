"""A goal by pose through the request (request.answer with an empty goal and a goal pose, no
ROS): the planner chooses the final set from the measured state at the estimated pose, with the
request's max_cables, the caller's objective and budget; a pose nothing holds and an exhausted
budget are ERROR_NO_PLAN with the planner's reason, a jammed winch refuses the request naming it,
a current state that breaks a planner rule is an invalid request."""

import dataclasses

from physics_cases import C_INIT, R_INIT

from cdpr_reconfig_ros.budget import Budget
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.operation.current_state import WinchFault
from cdpr_reconfig_ros.operation.request import Request, answer, current_pose, validate
from cdpr_reconfig_ros.stability.criterion import check
from cdpr_reconfig_ros.vocabulary import ErrorCode, Fault

UP = (0.0, 0.0, 0.0, 1.0)
NEAR = (1.5, 2.1, 1.9)  # m: held by C_init, 0.23 m from r_init
ACROSS = (4.5, 1.0, 1.0)  # m: far side of the frame, low (several reconfigurations)
NOWHERE = (5.3, 0.1, 3.6)  # m: a top corner no generated configuration holds


def by_pose(position, max_cables=0):
    return Request((), position, UP, max_cables, False)


def test_a_goal_by_pose_is_validated_without_a_goal_set(robot):
    here = Pose.of(R_INIT)
    goal, pose, m_max = validate(robot, by_pose([4.05, 2, 1.83], 9), C_INIT, here, 12)
    assert (goal, pose, m_max) == ((), Pose((4.05, 2.0, 1.83), UP), 9)
    assert validate(robot, by_pose(NEAR), C_INIT, here, 12)[2] == robot.max_cables


def test_a_goal_by_pose_is_planned_from_the_measured_state_with_the_request_s_settings(robot, at_r_init):
    """max_cables 9 (not the robot's 12), objective eigenvalue-margin (not the robot's
    tension-margin) and the caller's budget: the plan says so, and it runs from the measured set at
    the estimated pose to a set of at most 9 cables holding the goal pose."""
    assert robot.max_cables == 12 and robot.planner.objective != "eigenvalue-margin"
    here, goal = current_pose(at_r_init), Pose(NEAR, UP)
    budget = Budget(600.0, 10**7)
    got = answer(robot, by_pose(NEAR, 9), at_r_init, 12, objective="eigenvalue-margin", budget=budget)
    plan = got.plan
    assert got.code == ErrorCode.NONE and got.success and plan is not None and plan.success, got.message
    assert got.message == plan.message and got.message.startswith("goal by pose: ")
    assert plan.max_cables == 9 and plan.objective == "eigenvalue-margin" and not plan.auto_pose
    assert budget.used > 0  # the caller's budget counted the evaluations
    assert plan.initial == C_INIT and plan.initial_pose == here and plan.final_pose == goal
    assert plan.steps[0].pose == here and plan.steps[0].configuration == C_INIT
    assert plan.steps[-1].pose == goal and set(plan.steps[-1].configuration) == set(plan.final)
    assert all(len(s.configuration) <= 9 for s in plan.steps)
    assert check(robot, plan.final, goal.position, goal.orientation).minimal_stable


def test_a_pose_no_configuration_holds_is_no_plan_with_the_planner_s_reason(robot, at_r_init):
    got = answer(robot, by_pose(NOWHERE), at_r_init, 12)
    assert got.code == ErrorCode.NO_PLAN and not got.success
    assert got.plan is not None and not got.plan.success and got.plan.steps == ()
    assert got.message == got.plan.message
    assert got.message.startswith("no configuration of <= 12 cables holds (5.300, 0.100, 3.600) m")


def test_an_exhausted_budget_is_no_plan_naming_the_setting(robot, at_r_init):
    budget = Budget(60.0, 100)
    got = answer(robot, by_pose(ACROSS), at_r_init, 12, budget=budget)
    assert got.code == ErrorCode.NO_PLAN and got.plan is not None and got.message == got.plan.message
    assert got.message.startswith("planning budget exhausted: the limit of 100 evaluations"), got.message
    assert "(goal given as a pose)" in got.message and "planner.budget_evaluations" in got.message
    assert 0 < budget.used <= 100


def test_a_jammed_winch_refuses_a_goal_by_pose_naming_the_lowest_jammed_winch(robot, at_r_init):
    """Two jammed winches (6 listed before 3) and a broken cable: the answer names winch 3."""
    faults = (
        WinchFault(6, Fault.WINCH_JAM, (11, 6), True),
        WinchFault(9, Fault.CABLE_BREAK, (2, 5), False),
        WinchFault(3, Fault.WINCH_JAM, (4, 3), True),
    )
    jammed = dataclasses.replace(at_r_init, faults=faults)
    got = answer(robot, by_pose(NEAR), jammed, 12)
    assert got.code == ErrorCode.WINCH_FAULT and got.plan is None
    assert got.message == (
        "winch 3 (4:3) is jammed: its drum cannot pay cable in or out; a goal by pose is not planned while a "
        "winch is jammed: name a goal configuration that keeps its cable at the current pose, or recover first"
    )


def test_a_current_state_that_breaks_a_planner_rule_is_an_invalid_request(robot, at_r_init):
    """Frame anchor 1 used twice in the measured set: the goal-pose planner refuses it."""
    doubled = dataclasses.replace(at_r_init, cables=at_r_init.cables + ((1, 2),))
    got = answer(robot, by_pose(NEAR), doubled, 12)
    assert got.code == ErrorCode.INVALID_REQUEST and got.plan is None
    assert got.message.startswith("cannot plan from the current state: initial: frame anchor 1 is used twice")
