"""Faults and recovery on the simulated cell (no ROS): the refined fault rule, the jam rule (and
the cell refusing to detach a jammed winch's cable) and recovery plans from measured states
outside the limits, executed on the cell."""

import dataclasses

import numpy as np
import pytest
from execution_cases import DT, new_cell, run
from physics_cases import C_FIN, R_FIN

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell.execution import DONE, HOLDING, REFUSED
from cdpr_reconfig_ros.cell.setpoints import tension_violation, violation
from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK, WINCH_JAM
from cdpr_reconfig_ros.kinematics import cable_geometry, external_wrench, quaternion_to_matrix
from cdpr_reconfig_ros.operation.recovery import held_states, reading_state
from cdpr_reconfig_ros.operation.request import Request, answer, current_pose
from cdpr_reconfig_ros.operation.state_input import assess_checked
from cdpr_reconfig_ros.planning.plans import ATTACH, DETACH, START
from cdpr_reconfig_ros.stability.criterion import check
from cdpr_reconfig_ros.vocabulary import ErrorCode

WINCHES = 12
LEVEL = (0.0, 0.0, 0.0, 1.0)
RECOVER = Request((), None, None, 0, False, True)
MOVE = 5  # experiment 1's move


def faulted(robot, plan, steps_done: int, index: int, fault: str):
    """The cell after ``steps_done`` steps of ``plan`` and ``fault`` on its ``index``-th attached
    winch; returns (cell, the faulted winch, winch id -> connection before the fault)."""
    cell = new_cell(robot)
    cell.execute(plan.steps[: steps_done + 1])
    assert run(cell) == DONE
    winch = cell.sim.attached()[index]
    known = {w.winch_id: w.connection for w in cell.sim.attached()}
    cell.inject(winch.winch_id, fault)
    assert cell.sim.equilibrium.held
    return cell, winch, known


def measure(robot, cell, known):
    eq = cell.sim.equilibrium
    return assess_checked(robot, reading_state(robot, cell.sim.readings(DT), known), eq.position, eq.rotation)


def to_c_fin(robot, cell, known):
    """Request C_fin at r_fin from the cell's measured state and execute the plan."""
    state = measure(robot, cell, known)
    reply = answer(robot, Request(C_FIN, R_FIN, LEVEL, 0, False), state, WINCHES)
    assert reply.code == ErrorCode.NONE, reply.message
    cell.execute(reply.plan.steps)
    assert run(cell) == DONE, cell.execution.message
    assert cfg.as_set(cell.sim.configuration()) == cfg.as_set(C_FIN)
    return reply


def check_recovery(robot, cell, known, n_steps: int):
    """The recovery plan from the cell's measured state: its shape, its states, and its execution."""
    state = measure(robot, cell, known)
    assert not state.minimal_stable and state.held
    refused = answer(robot, Request(C_FIN, R_FIN, LEVEL, 0, False), state, WINCHES)
    assert refused.code == ErrorCode.STATE_NOT_STABLE and "recover" in refused.message
    reply = answer(robot, RECOVER, state, WINCHES)
    assert reply.code == ErrorCode.NONE, reply.message
    steps = reply.plan.steps
    assert len(steps) == n_steps + 1 and steps[0].action == START
    measured = dict(zip(state.cables, state.tensions, strict=False))
    assert steps[0].tensions == pytest.approx([measured[c] for c in steps[0].configuration])
    start = violation(robot, steps[0].tensions)
    assert start > 0
    here = current_pose(state)
    for before, step in zip(steps, steps[1:], strict=False):
        assert step.action in (ATTACH, DETACH)
        assert len(set(before.configuration) ^ set(step.configuration)) == 1
        assert step.pose == here
        assert violation(robot, step.tensions) <= start + 1e-6  # no state worse than the current one
    final = check(robot, steps[-1].configuration, here.position, here.orientation)
    assert final.minimal_stable, final.reason
    assert violation(robot, steps[-1].tensions) == 0.0
    cell.execute(steps)
    assert run(cell) == DONE, cell.execution.message
    after = measure(robot, cell, known)
    assert after.minimal_stable, after.reason
    # within the cell's hold limit; the closed loop ends 1.4 mm off in the no-free-winch case (an open finding)
    assert np.linalg.norm(after.estimate.position - np.asarray(here.position)) < cell.settings.max_pose_error
    return reply


def test_slack_cable_after_a_break_is_recovered_in_one_step_then_c_fin(robot, experiment_1):
    cell, _, known = faulted(robot, experiment_1, 1, 1, CABLE_BREAK)
    check_recovery(robot, cell, known, 1)
    reply = to_c_fin(robot, cell, known)
    assert reply.plan.max_cables == WINCHES - 1  # the broken cable's winch is out of service


def test_recovery_with_no_free_winch_detaches_first_never_worse(robot, experiment_1):
    cell, _, known = faulted(robot, experiment_1, 4, 1, CABLE_BREAK)  # 11 cables on the 11 usable winches
    reply = check_recovery(robot, cell, known, 2)
    assert reply.plan.steps[1].action == DETACH


def test_a_break_that_leaves_a_minimal_stable_state_needs_no_recovery_step(robot, experiment_1):
    cell, _, known = faulted(robot, experiment_1, 3, 2, CABLE_BREAK)
    state = measure(robot, cell, known)
    assert state.minimal_stable and state.faults
    reply = answer(robot, RECOVER, state, WINCHES)
    assert reply.code == ErrorCode.NONE and len(reply.plan.steps) == 1 and "no step" in reply.message
    to_c_fin(robot, cell, known)  # a broken winch no longer refuses every plan


def test_jammed_cable_is_kept_at_its_measured_tension_and_never_ramped(robot, experiment_1):
    cell, winch, known = faulted(robot, experiment_1, 0, 0, WINCH_JAM)
    jammed, l0 = winch.connection, winch.unstretched
    state = measure(robot, cell, known)
    measured = dict(zip(state.cables, state.tensions, strict=False))[jammed]
    goal = experiment_1.steps[2].configuration  # two attaches at r_init, keeping the jammed cable
    reply = answer(robot, Request(goal, None, None, 0, False), state, WINCHES)
    assert reply.code == ErrorCode.NONE, reply.message
    for step in reply.plan.steps:
        tensions = dict(zip(step.configuration, step.tensions, strict=False))
        assert tensions[jammed] == pytest.approx(measured, abs=1e-9)
    cell.execute(reply.plan.steps)
    assert run(cell) == DONE, cell.execution.message
    assert winch.unstretched == l0
    assert cfg.as_set(cell.sim.configuration()) == cfg.as_set(goal)


@pytest.mark.parametrize(
    ("goal", "pose", "why"),
    [
        ("current", R_FIN, "its tension would change along a move"),
        ("without", None, "the goal must keep its cable"),
    ],
)
def test_jam_refuses_moves_and_goals_without_its_cable(robot, experiment_1, goal, pose, why):
    cell, winch, known = faulted(robot, experiment_1, 0, 0, WINCH_JAM)
    state = measure(robot, cell, known)
    if goal == "current":  # keeps the jammed cable, moves to r_fin
        goal = state.cables
    else:  # C_init after attaching one cable, then dropping the jammed one
        goal = tuple(c for c in experiment_1.steps[1].configuration if c != winch.connection)
    reply = answer(robot, Request(goal, pose, LEVEL if pose else None, 0, False), state, WINCHES)
    assert reply.code == ErrorCode.WINCH_FAULT
    assert f"winch {winch.winch_id} ({winch.connection[0]}:{winch.connection[1]}) is jammed" in reply.message
    assert why in reply.message and reply.plan is None


def test_jam_during_the_move_holds_and_recovery_says_why_not(robot, experiment_1):
    cell = new_cell(robot)
    execution = cell.execute(experiment_1.steps)
    while execution.index < MOVE or execution.segment is None or execution.tick_in_step < 3:
        cell.tick()
    winch = cell.sim.attached()[0]
    known = {w.winch_id: w.connection for w in cell.sim.attached()}
    cell.inject(winch.winch_id, WINCH_JAM)
    assert run(cell) == HOLDING, cell.execution.message
    state = measure(robot, cell, known)
    reply = answer(robot, RECOVER, state, WINCHES)
    assert reply.code == ErrorCode.NO_PLAN
    assert f"jammed winch {winch.winch_id}" in reply.message and "its tension cannot change" in reply.message
    assert not reply.plan.success and not reply.plan.steps


def test_held_states_balance_the_platform_with_the_pinned_tension(robot, experiment_1):
    step = experiment_1.steps[1]
    cables = step.configuration
    pinned = {cables[0]: 900.0}
    (state,) = held_states(robot, [cables], step.pose, pinned)
    assert state.tensions[0] == 900.0
    rot = quaternion_to_matrix(step.pose.orientation)
    a, b = cfg.anchor_arrays(robot, cables)
    geo = cable_geometry(a, b, np.asarray(step.pose.position)[None], rot)
    residual = (
        geo.structure_matrix[0] @ np.array(state.tensions)
        + external_wrench(robot.gravity_wrench(), rot, robot.center_of_mass)[0]
    )
    assert np.abs(residual).max() < 1e-6
    assert state.tensions != pytest.approx(step.tensions)  # the unpinned plan pulls differently
    (too_much,) = held_states(robot, [cables], step.pose, {cables[0]: 2 * robot.force_max})
    assert not too_much.minimal_stable and "f_max" in too_much.reason


def test_recover_bad_input_is_refused_and_plans_nothing(robot, experiment_1):
    cell, _, known = faulted(robot, experiment_1, 1, 1, CABLE_BREAK)
    state = measure(robot, cell, known)
    with_goal = answer(robot, dataclasses.replace(RECOVER, goal=C_FIN), state, WINCHES)
    assert with_goal.code == ErrorCode.INVALID_REQUEST and "goal_configuration" in with_goal.message
    assert with_goal.plan is None
    readings = cell.sim.readings(DT)
    falling = [dataclasses.replace(r, tension=0.5 * r.tension) for r in readings]  # no longer balanced
    eq = cell.sim.equilibrium
    lost = assess_checked(robot, reading_state(robot, falling, known), eq.position, eq.rotation)
    reply = answer(robot, RECOVER, lost, WINCHES)
    assert reply.code == ErrorCode.PLATFORM_LOST and "do not balance" in reply.message and reply.plan is None
    none = [dataclasses.replace(r, connection=None, tension=0.0, length=0.0) for r in readings]
    empty = assess_checked(robot, reading_state(robot, none, known), eq.position, eq.rotation)
    reply = answer(robot, RECOVER, empty, WINCHES)
    assert reply.code == ErrorCode.PLATFORM_LOST and "no cable is attached" in reply.message


def test_tension_checks_allow_no_state_worse_than_the_start(robot):
    cables = ((1, 1), (3, 2))
    f_min, f_max = robot.force_min, robot.force_max
    assert violation(robot, [f_min - 2.0, f_max]) == pytest.approx(2.0)
    assert violation(robot, [f_min, f_max + 3.0]) == pytest.approx(3.0)
    assert tension_violation(robot, cables, [f_min - 2.0, 100.0], None, 1e-6) is not None
    assert tension_violation(robot, cables, [f_min - 2.0, 100.0], None, 1e-6, slack=2.0) is None
    assert tension_violation(robot, cables, [100.0, f_max + 2.5], None, 1e-6, slack=2.0) is not None


def test_the_cell_refuses_to_detach_a_jammed_winchs_cable(robot, experiment_1):
    steps = experiment_1.steps
    cell = new_cell(robot)
    cell.execute(steps[: MOVE + 1])
    assert run(cell) == DONE
    detach = steps[MOVE + 1]
    assert detach.action == DETACH
    winch = cell.sim.winch_of(detach.cable)
    cell.inject(winch.winch_id, WINCH_JAM)
    resumed = cell.execute([dataclasses.replace(steps[MOVE], action=START), *steps[MOVE + 1 :]])
    assert run(cell) == REFUSED
    assert f"is on jammed winch {winch.winch_id}: its tension cannot ramp to 0 N" in resumed.message
    assert cfg.as_set(cell.sim.configuration()) == cfg.as_set(steps[MOVE].configuration)  # nothing changed
