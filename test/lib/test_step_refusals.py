"""Steps that do not follow from the cell's state are refused before they change anything (no
ROS), each with a message naming the step, its cable and why."""

import pytest
from execution_cases import new_cell, run
from physics_cases import C_INIT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell.execution import REFUSED
from cdpr_reconfig_ros.cell.winch_sim import WINCH_JAM
from cdpr_reconfig_ros.planning.plans import ATTACH, DETACH, PlanStep

PREFIX = "step 1 ({action} {a}:{b}) refused, holding the current state: "


def refused(cell, start, step):
    """Run [start, step] on ``cell``: the execution's message after it stopped at step 1."""
    before = (cell.sim.configuration(), tuple(cell.sim.tensions(cell.sim.configuration())))
    ex = cell.execute([start, step])
    run(cell)
    assert ex.state == REFUSED and ex.completed == 1
    assert (cell.sim.configuration(), tuple(cell.sim.tensions(cell.sim.configuration()))) == before
    return ex.message


def cable_step(start, action, cable, configuration):
    return PlanStep(action, cable, start.pose, tuple(configuration), (100.0,) * len(configuration), "stable", 0.0, 0.0)


def test_attaching_an_attached_cable_is_refused(robot, experiment_1):
    start = experiment_1.steps[0]
    message = refused(new_cell(robot), start, cable_step(start, ATTACH, (3, 2), start.configuration))
    assert message == PREFIX.format(action=ATTACH, a=3, b=2) + "cable 3:2 is already attached"


def test_detaching_a_cable_on_a_jammed_winch_is_refused(robot, experiment_1):
    start = experiment_1.steps[0]
    cell = new_cell(robot)
    winch = cell.sim.winch_of((9, 5)).winch_id
    cell.inject(winch, WINCH_JAM)
    step = cable_step(start, DETACH, (9, 5), [c for c in start.configuration if c != (9, 5)])
    message = refused(cell, start, step)
    tail = f"cable 9:5 is on jammed winch {winch}: its tension cannot ramp to 0 N"
    assert message == PREFIX.format(action=DETACH, a=9, b=5) + tail


def test_a_step_whose_cables_do_not_follow_is_refused_naming_both_sets(robot, experiment_1):
    start = experiment_1.steps[0]
    wrong = [*start.configuration[1:], (2, 3)]  # attach 2:3 claims to have lost 1:1 as well
    message = refused(new_cell(robot), start, cable_step(start, ATTACH, (2, 3), wrong))
    tail = (
        f"its configuration {cfg.format_cables(cfg.canonical(wrong))} does not follow from "
        f"{cfg.format_cables(cfg.canonical(C_INIT))}"
    )
    assert message == PREFIX.format(action=ATTACH, a=2, b=3) + tail


@pytest.mark.parametrize("free_ok", [False, True])
def test_an_attach_needs_a_free_working_winch(robot, experiment_1, free_ok):
    """With every free winch jammed there is none for the cable; one left working takes it."""
    start, attach = experiment_1.steps[:2]
    assert attach.action == ATTACH
    cell = new_cell(robot)
    free = [w.winch_id for w in cell.sim.winches if w.connection is None]
    for winch in free[1:] if free_ok else free:
        cell.inject(winch, WINCH_JAM)
    a, b = attach.cable
    if free_ok:
        ex = cell.execute([start, attach])
        run(cell)
        assert ex.completed == 2 and cell.sim.winch_of(attach.cable).winch_id == free[0]
    else:
        assert refused(cell, start, attach) == PREFIX.format(action=ATTACH, a=a, b=b) + f"no free winch for {a}:{b}"


@pytest.mark.parametrize("action", [ATTACH, DETACH])
def test_an_attach_or_detach_without_a_cable_is_refused_naming_the_action(robot, experiment_1, action):
    """A library plan can carry cable None (messages are refused earlier, in conversions.step_of)."""
    start = experiment_1.steps[0]
    message = refused(new_cell(robot), start, cable_step(start, action, None, start.configuration))
    assert message.endswith(f"refused, holding the current state: the {action} step names no cable")
