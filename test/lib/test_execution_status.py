"""What the simulated cell reports (no ROS): the status while idle, during a step and after the
plan, cancel and faults at each stage, and the poses and cables its messages name."""

import dataclasses
import re

import numpy as np
import pytest
from execution_cases import FAST, new_cell, run
from physics_cases import C_INIT, R_INIT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell.execution import DONE, EXECUTING, FAULT, IDLE, REFUSED
from cdpr_reconfig_ros.cell.setpoints import ticks
from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK, WINCH_JAM
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.plans import DETACH, MOVE, START, PlanStep
from cdpr_reconfig_ros.stability.criterion import check

RAMP_TICKS = ticks(FAST.ramp_time, 0.02)  # the ticks of one attach/detach ramp (execution_cases.DT)


def numbers(text):
    return [float(x) for x in re.findall(r"-?\d+\.\d+", text)]


def test_an_idle_cell_reports_its_cables_and_no_plan(robot):
    cell = new_cell(robot)
    status = cell.status()
    assert (status.state, status.step_index, status.step_count, status.steps_completed) == (IDLE, -1, 0, 0)
    assert (status.action, status.progress, status.message) == (START, 0.0, "idle: no plan received yet")
    assert cfg.as_set(status.configuration) == cfg.as_set(C_INIT) and status.planned_tensions == ()
    np.testing.assert_allclose(status.tensions, cell.sim.tensions(status.configuration), rtol=1e-12)
    assert min(status.tensions) > 0.0 and (status.position_error, status.orientation_error) == (0.0, 0.0)


def test_the_status_follows_a_ramp_tick_by_tick(robot, experiment_1):
    """After k ticks of the first cable step: progress k/n and the planned tensions of the linear
    ramp at s = k/n from the START tensions to the step's (0 N where a cable is not in a set)."""
    steps = experiment_1.steps
    cell = new_cell(robot)
    cell.execute(steps)
    cell.tick()  # START is reported
    status = cell.status()
    assert (status.state, status.step_index, status.steps_completed, status.progress) == (EXECUTING, 1, 1, 0.0)
    assert status.action == steps[1].action and status.position_error < 1e-9
    before, after = (dict(zip(s.configuration, s.tensions, strict=True)) for s in steps[:2])
    for k in range(1, RAMP_TICKS):
        cell.tick()
        status = cell.status()
        s = k / RAMP_TICKS
        assert status.step_index == 1 and status.progress == pytest.approx(s)
        expected = [(1 - s) * before.get(c, 0.0) + s * after.get(c, 0.0) for c in status.configuration]
        np.testing.assert_allclose(status.planned_tensions, expected, rtol=1e-9)
        np.testing.assert_allclose(status.tensions, expected, rtol=1e-4)  # the exact model follows
        assert status.position_error < 1e-6 and status.orientation_error < 1e-6


def test_after_the_plan_the_status_is_its_last_step(robot, experiment_1):
    steps = experiment_1.steps
    cell = new_cell(robot)
    ex = cell.execute(steps)
    assert run(cell) == DONE
    status = cell.status()
    assert (status.step_index, status.step_count, status.steps_completed) == (len(steps) - 1, len(steps), len(steps))
    assert status.action == steps[-1].action and status.progress == 0.0
    np.testing.assert_allclose(
        status.planned_tensions,
        [dict(zip(steps[-1].configuration, steps[-1].tensions, strict=True))[c] for c in status.configuration],
    )
    assert status.position_error < 1e-6
    ex.fault("late fault")  # a finished execution is not faulted afterwards
    ex.cancel()
    done = f"plan executed: {len(steps) - 1} steps after START, configuration "
    assert ex.state == DONE and ex.message == done + cfg.format_cables(cell.sim.configuration())


def test_a_plan_without_steps_is_refused_and_reports_no_step(robot):
    cell = new_cell(robot)
    ex = cell.execute([])
    assert ex.state == REFUSED and "first step must be START" in ex.message
    status = cell.status()
    assert (status.state, status.step_index, status.step_count, status.action) == (REFUSED, -1, 0, START)
    assert (status.position_error, status.orientation_error, status.progress) == (0.0, 0.0, 0.0)


def test_cancel_between_steps_stops_at_once_and_not_after_the_end(robot, experiment_1):
    cell = new_cell(robot)
    ex = cell.execute(experiment_1.steps)
    cell.tick()  # START done, no step running
    ex.cancel()
    assert ex.state == IDLE and ex.message == f"cancelled before step 1 of {len(experiment_1.steps) - 1}"
    assert not cell.busy and cfg.as_set(cell.sim.configuration()) == cfg.as_set(C_INIT)
    during = new_cell(robot).execute(experiment_1.steps)
    for _ in range(2):  # START, then the first tick of step 1
        during.tick()
    during.cancel()  # the running ramp finishes first
    assert during.state == EXECUTING and during.tick_in_step == 1
    while during.state == EXECUTING:
        during.tick()
    assert during.message == f"cancelled after step 1 of {len(experiment_1.steps) - 1}"
    refused = cell.execute(experiment_1.steps[1:])  # no START: refused
    refused.cancel()
    assert refused.state == REFUSED and "first step must be START" in refused.message


def test_a_fault_stops_an_execution_with_its_message(robot, experiment_1):
    cell = new_cell(robot)
    ex = cell.execute(experiment_1.steps)
    cell.tick()
    ex.fault("encoder lost")
    assert (ex.state, ex.message) == (FAULT, "encoder lost") and not cell.busy


def test_a_cable_break_during_a_plan_names_the_cable_in_the_executions_message(robot, experiment_1):
    cell = new_cell(robot)
    ex = cell.execute(experiment_1.steps)
    cell.tick()
    winch = cell.sim.winch_of((9, 5))
    message = cell.inject(winch.winch_id, CABLE_BREAK)
    assert ex.state == FAULT and ex.message == f"execution stopped: {message}"
    assert message.startswith(f"{CABLE_BREAK} on winch {winch.winch_id} (9:5): ")


def test_fault_messages_name_the_winch_its_cable_and_where_the_platform_settled(robot):
    cell = new_cell(robot)
    jammed = cell.sim.winch_of((11, 6))
    message = cell.inject(jammed.winch_id, WINCH_JAM)  # a jam moves nothing
    assert message.startswith(f"{WINCH_JAM} on winch {jammed.winch_id} (11:6): platform settled at (")
    np.testing.assert_allclose(numbers(message)[:3], R_INIT, atol=1e-4)
    free = next(w for w in cell.sim.winches if w.connection is None)
    message = cell.inject(free.winch_id, WINCH_JAM)
    assert message.startswith(f"{WINCH_JAM} on winch {free.winch_id}: platform settled")
    assert cell.status().state == FAULT and cell.status().message == message
    with pytest.raises(InputError, match="no winch 99"):
        cell.inject(99, WINCH_JAM)
    assert cell.status().message == message


def test_a_plan_starting_elsewhere_is_refused_naming_both_poses(robot, experiment_1):
    """The message gives the plan's start pose and the measured one: position (x, y, z) m and
    quaternion (x, y, z, w), in that order."""
    steps = list(experiment_1.steps)
    q = (0.1, -0.2, 0.3, 0.927362)
    elsewhere = Pose.of((1.40, 2.10, 1.70), q)
    steps[0] = dataclasses.replace(steps[0], pose=elsewhere)
    ex = new_cell(robot).execute(steps)
    assert ex.state == REFUSED and "initial pose" in ex.message
    values = numbers(ex.message)
    np.testing.assert_allclose(values[:7], [*elsewhere.position, *elsewhere.orientation], atol=1e-4)
    np.testing.assert_allclose(values[7:14], [*R_INIT, 0.0, 0.0, 0.0, 1.0], atol=1e-4)
    assert ex.message.endswith(f"max_pose_error {FAST.max_pose_error * 1000:g} mm)")


def test_a_refused_cable_step_names_its_action_and_cable(robot, experiment_1):
    start = experiment_1.steps[0]
    detach = PlanStep(DETACH, (13, 7), start.pose, start.configuration, start.tensions, start.classification, 0.0, 0.0)
    cell = new_cell(robot)
    ex = cell.execute([start, detach])
    run(cell)
    assert ex.state == REFUSED and ex.completed == 1
    assert ex.message == "step 1 (detach 13:7) refused, holding the current state: cable 13:7 is not attached"


def test_between_steps_the_errors_are_from_the_pose_of_the_last_finished_step(robot, experiment_1):
    """Before the first tick that is START's pose (not the next move's end) and nothing is planned yet;
    after a move, the move's end."""
    steps = experiment_1.steps
    cell = new_cell(robot)
    start = steps[0]
    there = Pose.of(np.asarray(R_INIT) + [0.1, 0.0, 0.0])
    held = check(robot, start.configuration, there.position)
    assert held.minimal_stable
    move = PlanStep(MOVE, None, there, start.configuration, held.tensions, held.classification, 0.0, 0.0)
    status = cell.execute([start, move]).status()
    assert (status.steps_completed, status.action) == (0, START) and status.position_error < 1e-9
    assert status.planned_tensions == (0.0,) * len(start.configuration)  # no step reported yet
    assert run(cell) == DONE and cell.status().action == MOVE  # the last step, not the one before
    cell = new_cell(robot)
    ex = cell.execute(steps)
    end = next(i for i, s in enumerate(steps) if s.action == MOVE) + 1
    for _ in range(1000):
        if ex.completed == end:
            break
        cell.tick()
    assert ex.completed == end and ex.segment is None and cell.status().position_error < 1e-6


def test_a_running_plan_says_executing_and_refuses_a_second_one_naming_its_step(robot, experiment_1):
    steps = experiment_1.steps
    cell = new_cell(robot)
    ex = cell.execute(steps)
    assert cell.status().message == "executing"
    for _ in range(3):
        cell.tick()
    with pytest.raises(InputError) as refused:
        cell.execute(steps)
    assert refused.value.field == "plan" and cell.execution is ex
    expected = f"another plan is executing (step 1 of {len(steps) - 1}); cancel it or wait until it ends"
    assert refused.value.message == expected


def test_each_finished_step_is_reported_with_its_index_action_and_plan(robot, experiment_1):
    steps = experiment_1.steps
    cell = new_cell(robot)
    ex = cell.execute(steps)
    run(cell)
    assert [(r.index, r.action) for r in ex.reports] == [(i, s.action) for i, s in enumerate(steps)]
    for report, step in zip(ex.reports, steps, strict=True):
        assert report.planned_tensions == tuple(step.tensions)
        assert report.position_error < 1e-6 and report.orientation_error < 1e-6


@pytest.mark.parametrize("bad", ["first", "tensions", "action"])
def test_a_malformed_plan_is_refused_before_anything_moves(robot, experiment_1, bad):
    steps = list(experiment_1.steps)
    if bad == "first":
        steps = steps[1:]
        expected = "plan refused: its first step must be START (the initial state)"
    else:
        step = steps[1]
        change = {"tensions": step.tensions[:3]} if bad == "tensions" else {"action": "teleport"}
        steps[1] = dataclasses.replace(step, **change)
        n, m = len(step.configuration), len(steps[1].tensions)
        expected = f"plan refused: step 1 is malformed ({steps[1].action}, {n} cables, {m} tensions)"
    cell = new_cell(robot)
    ex = cell.execute(steps)
    assert (ex.state, ex.message) == (REFUSED, expected)
    assert run(cell) == REFUSED and cfg.as_set(cell.sim.configuration()) == cfg.as_set(C_INIT)


def test_a_lost_platform_stays_lost_while_the_cell_idles(robot):
    """Ticks of an idle cell re-solve a held platform only: one that fell is not put back."""
    cell = new_cell(robot)
    for cable in [(9, 5), (11, 6), (12, 7), (16, 8)]:
        cell.inject(cell.sim.winch_of(cable).winch_id, CABLE_BREAK)
    lost = cell.sim.equilibrium
    assert not lost.held
    for _ in range(3):
        cell.tick()
    assert cell.sim.equilibrium is lost and cell.status().state == FAULT
