"""A winch fault during an execution (no ROS): the execution's end agrees with the cell's status.

A jam goes unnoticed by the control loop until its consequences trip a limit, so a plan can run
to its end with a jammed winch; the cell then reports FAULT (``Cell.status``), and the execution,
whose end is the action's result (success = DONE), must say FAULT too, naming the winch. The case
found: the winch being attached in a recovery step jams during its ramp."""

from __future__ import annotations

import pytest
from execution_cases import DT, new_cell, run

from cdpr_reconfig_ros.cell.execution import DONE, FAULT
from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK, WINCH_JAM
from cdpr_reconfig_ros.operation.recovery import reading_state
from cdpr_reconfig_ros.operation.request import Request, answer
from cdpr_reconfig_ros.operation.state_input import assess_checked
from cdpr_reconfig_ros.planning.plans import ATTACH
from cdpr_reconfig_ros.vocabulary import ErrorCode

RECOVER = Request((), None, None, 0, False, True)


def broken(robot, experiment_1, steps_done: int):
    """The cell after ``steps_done`` steps of experiment 1 and a break of its second attached
    cable (left slack: outside the limits), and the recovery plan from its measured state."""
    cell = new_cell(robot)
    cell.execute(experiment_1.steps[: steps_done + 1])
    assert run(cell) == DONE
    known = {w.winch_id: w.connection for w in cell.sim.attached()}
    cell.inject(cell.sim.attached()[1].winch_id, CABLE_BREAK)
    eq = cell.sim.equilibrium
    state = assess_checked(robot, reading_state(robot, cell.sim.readings(DT), known), eq.position, eq.rotation)
    reply = answer(robot, RECOVER, state, 12)
    assert reply.code == ErrorCode.NONE and reply.plan.steps[-1].action == ATTACH, reply.message
    return cell, reply.plan.steps


def start_last_attach(cell, steps, ticks: int):
    """Execute ``steps`` up to ``ticks`` control ticks into the ramp of their last step (an attach)."""
    ex = cell.execute(steps)
    while ex.index < len(steps) - 1 or ex.segment is None or ex.tick_in_step < ticks:
        cell.tick()
        assert cell.busy, ex.message
    return ex


@pytest.mark.parametrize("steps_done, recovery_steps", [(1, 1), (4, 2)])  # a free winch; none: detach first
@pytest.mark.parametrize("ticks", [0, 3])
def test_a_jam_of_the_winch_being_attached_in_a_recovery_is_a_fault_in_both(
    robot, experiment_1, steps_done, recovery_steps, ticks
):
    cell, steps = broken(robot, experiment_1, steps_done)
    assert len(steps) - 1 == recovery_steps
    ex = start_last_attach(cell, steps, ticks)
    cable = steps[-1].cable_pair()
    winch = cell.sim.winch_of(cable)
    cell.inject(winch.winch_id, WINCH_JAM)
    assert cell.busy  # unnoticed by the control loop
    run(cell)
    status = cell.status()
    assert status.state == FAULT and ex.state == FAULT, ex.message  # the action result: success = DONE
    assert f"winch {winch.winch_id} ({cable[0]}:{cable[1]})" in ex.message and WINCH_JAM in ex.message
    assert ex.completed == len(steps)  # the plan ran to its end: no limit tripped


def test_the_same_recovery_without_a_jam_is_done_in_both(robot, experiment_1):
    cell, steps = broken(robot, experiment_1, 1)
    cell.execute(steps)
    assert run(cell) == DONE
    assert cell.status().state == DONE and cell.execution.message.startswith("plan executed")


def test_a_jam_of_an_unused_free_winch_during_a_plan_is_a_fault_too(robot, experiment_1):
    """The cell reports any fault of the run: the execution cannot end DONE beside it."""
    cell = new_cell(robot)
    ex = cell.execute(experiment_1.steps[:3])
    cell.tick()
    spare = cell.sim.winches[-1]
    assert spare.connection is None
    cell.inject(spare.winch_id, WINCH_JAM)
    assert run(cell) == FAULT and cell.status().state == FAULT
    assert f"winch {spare.winch_id} " in ex.message and WINCH_JAM in ex.message


def test_a_fault_known_before_the_plan_does_not_make_it_a_fault(robot, experiment_1):
    """A jam the plan was made with (here: a free winch jammed while idle) is no fault of the run."""
    cell = new_cell(robot)
    cell.inject(cell.sim.winches[-1].winch_id, WINCH_JAM)
    assert cell.status().state == FAULT
    cell.execute(experiment_1.steps[:3])
    assert run(cell) == DONE and cell.status().state == DONE
