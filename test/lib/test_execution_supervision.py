"""The execution's supervision stops (library, no DDS): a hold in place in the middle of a ramp or
a move leaves the platform held where the plan had it, within the limits, and nothing moves on;
a stop at the end of the step waits for the step and says why."""

from __future__ import annotations

import numpy as np
import pytest
from execution_cases import experiment_1_plan, new_cell, run

from cdpr_reconfig_ros.cell.execution import EXECUTING, HOLDING, IDLE
from cdpr_reconfig_ros.planning.plans import MOVE


@pytest.fixture(scope="module")
def plan(robot):
    return experiment_1_plan(robot)


def tick_until(cell, predicate, limit=100000):
    for _ in range(limit):
        if predicate():
            return
        cell.tick()
    raise AssertionError("never")


def halfway_through(cell, action):
    """Tick until the running step is ``action`` and half done."""
    ex = cell.execution
    tick_until(
        cell, lambda: ex.segment is not None and ex.steps[ex.index].action == action and ex.status().progress >= 0.5
    )
    return ex


@pytest.mark.parametrize("action", ["attach", "detach", MOVE])
def test_a_hold_in_place_mid_step_keeps_the_platform_held_and_nothing_moves_on(robot, plan, action):
    cell = new_cell(robot)
    ex = cell.execute(plan.steps)
    ex = halfway_through(cell, action)
    index, completed, before = ex.index, ex.completed, np.array(cell.sim.pose.position)
    ex.hold(f"held in step {index}: a test")
    assert ex.state == HOLDING and ex.message == f"held in step {index}: a test" and not cell.busy
    lengths = [w.unstretched for w in cell.sim.winches]
    for _ in range(100):  # 2 s of control ticks: the winches keep their last set-point
        cell.tick()
    assert [w.unstretched for w in cell.sim.winches] == lengths
    assert ex.index == index and ex.completed == completed and ex.state == HOLDING
    eq = cell.sim.equilibrium
    assert eq.held and np.linalg.norm(np.array(cell.sim.pose.position) - before) < 1e-6
    tensions = cell.sim.tensions(cell.sim.configuration())
    assert min(tensions) >= 0.0 and max(tensions) <= robot.force_max  # a state between two checked ones


def test_a_hold_after_the_execution_ended_changes_nothing(robot, plan):
    cell = new_cell(robot)
    ex = cell.execute(plan.steps[:3])
    assert run(cell) == "done"
    message = ex.message
    ex.hold("too late")
    ex.stop_at_step_end(HOLDING, "too late")
    assert ex.state == "done" and ex.message == message


def test_a_stop_at_the_end_of_the_step_finishes_the_step_first(robot, plan):
    cell = new_cell(robot)
    ex = cell.execute(plan.steps)
    ex = halfway_through(cell, "attach")
    index = ex.index
    ex.stop_at_step_end(HOLDING, "held: the goal's client is gone (dead-man)")
    ex.stop_at_step_end(IDLE, "cancelled")  # the first request counts
    assert ex.state == EXECUTING  # the ramp goes on to its checked end
    assert run(cell) == HOLDING
    assert ex.completed == index + 1 and ex.index == index + 1
    assert ex.message == f"held: the goal's client is gone (dead-man) after step {index} of {len(plan.steps) - 1}"
    assert set(cell.sim.configuration()) == set(plan.steps[index].configuration)


def test_a_stop_between_steps_stops_at_once(robot, plan):
    cell = new_cell(robot)
    ex = cell.execute(plan.steps)
    cell.tick()  # START reported; no step begun yet
    assert ex.segment is None and ex.state == EXECUTING
    ex.stop_at_step_end(HOLDING, "held")
    assert ex.state == HOLDING and ex.message == f"held before step 1 of {len(plan.steps) - 1}"
