"""Plan execution on the simulated cell (no ROS): ramps keep the planned poses and tensions,
unsafe or mismatching plans are refused before they change anything, cancel and faults."""

import dataclasses

import numpy as np
import pytest
from execution_cases import DT, FAST, detach_plan, new_cell, run
from physics_cases import C_FIN, C_INIT, R_INIT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell.execution import DONE, FAULT, HOLDING, IDLE, REFUSED
from cdpr_reconfig_ros.cell.setpoints import ExecutionSettings
from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK, WINCH_JAM
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.stability.criterion import check


def test_experiment_1_executes_to_c_fin_keeping_poses_and_tensions(robot, experiment_1):
    cell = new_cell(robot)
    execution = cell.execute(experiment_1.steps)
    ticks = 0
    while cell.busy:
        cell.tick()
        ticks += 1
        assert cell.sim.equilibrium.held
    assert cell.status().state == DONE, cell.status().message
    assert cfg.as_set(cell.sim.configuration()) == cfg.as_set(C_FIN)
    assert len(execution.reports) == len(experiment_1.steps)
    for report, step in zip(execution.reports, experiment_1.steps, strict=False):
        assert report.configuration == step.configuration
        assert report.position_error < 1e-6, report
        np.testing.assert_allclose(report.tensions, step.tensions, rtol=1e-6)
    # the pace: 16 ramps of 5 ticks and a 2.7 m move at 2 m/s (68 ticks of 0.02 s)
    n_cable = sum(s.action in ("attach", "detach") for s in experiment_1.steps)
    assert ticks == 1 + n_cable * 5 + int(np.ceil(2.7 / 2.0 / DT))  # START, ramps, the move


def test_tensions_follow_the_linear_ramp(robot, experiment_1):
    cell = new_cell(robot, dataclasses.replace(FAST, ramp_time=0.2))
    cell.execute(experiment_1.steps)
    first = experiment_1.steps[1]  # the first cable step
    cable = first.cable
    seen = []
    cell.tick()  # START
    for _ in range(10):
        cell.tick()
        seen.append(cell.sim.tension(cable))
    assert first.action == "attach"  # experiment 1 starts by attaching at r_init
    target = dict(zip(first.configuration, first.tensions, strict=False))[cable]
    np.testing.assert_allclose(seen, target * np.arange(1, 11) / 10, rtol=1e-6, atol=1e-6)


def test_mismatching_plan_is_refused_naming_both(robot, experiment_1):
    cell = new_cell(robot)
    wrong_set = [dataclasses.replace(experiment_1.steps[0], configuration=cfg.canonical(C_FIN))]
    ex = cell.execute(wrong_set + list(experiment_1.steps[1:]))
    assert ex.state == REFUSED
    assert (
        cfg.format_cables(cfg.canonical(C_FIN)) in ex.message and cfg.format_cables(cfg.canonical(C_INIT)) in ex.message
    )
    moved = dataclasses.replace(experiment_1.steps[0], pose=Pose.of((1.35, 2.0, 1.85)))
    ex = cell.execute([moved] + list(experiment_1.steps[1:]))
    assert ex.state == REFUSED and "1.8500" in ex.message and "1.8300" in ex.message and "20.00 mm" in ex.message
    assert cell.sim.configuration() == cfg.canonical(C_INIT)


def test_detaching_a_needed_cable_is_refused_at_that_step(robot, experiment_1):
    attached = [i for i, s in enumerate(experiment_1.steps) if s.action != "attach"][1]  # the attaches at r_init
    start = experiment_1.steps[:attached]
    upper = [c for c in start[-1].configuration if c[0] in range(9, 17)]  # frame anchors at z = 3.66 m
    steps = detach_plan(robot, start, upper)
    ok = [check(robot, s.configuration, R_INIT).minimal_stable for s in steps]
    bad = ok.index(False)  # the criterion's first non-minimal-stable state
    assert bad >= attached > 1  # the attaches before it are executed
    cell = new_cell(robot)
    ex = cell.execute(steps)
    run(cell)
    status = cell.status()
    assert status.state == REFUSED and f"step {bad} " in status.message and "refused" in status.message
    assert ex.completed == bad
    held = cell.sim.configuration()
    assert cfg.as_set(held) == cfg.as_set(steps[bad - 1].configuration)
    assert check(robot, held, R_INIT).minimal_stable and cell.sim.equilibrium.held
    assert np.linalg.norm(cell.sim.equilibrium.position - R_INIT) < 1e-6
    np.testing.assert_allclose(cell.sim.tensions(steps[bad - 1].configuration), steps[bad - 1].tensions, rtol=1e-6)


def test_cancel_stops_at_the_end_of_the_current_step(robot, experiment_1):
    cell = new_cell(robot)
    ex = cell.execute(experiment_1.steps)
    for _ in range(8):  # START, then into the second cable step (5 ticks per ramp)
        cell.tick()
    ex.cancel()
    assert cell.busy  # the running ramp finishes
    run(cell)
    assert ex.state == IDLE and "cancelled after step 2" in ex.message
    assert cfg.as_set(cell.sim.configuration()) == cfg.as_set(experiment_1.steps[2].configuration)
    np.testing.assert_allclose(
        cell.sim.tensions(experiment_1.steps[2].configuration), experiment_1.steps[2].tensions, rtol=1e-6
    )


def test_one_execution_at_a_time(robot, experiment_1):
    cell = new_cell(robot)
    cell.execute(experiment_1.steps)
    cell.tick()
    with pytest.raises(Exception, match="another plan is executing"):
        cell.execute(experiment_1.steps)
    assert cell.busy


def test_cable_break_during_execution_is_a_fault(robot, experiment_1):
    cell = new_cell(robot)
    cell.execute(experiment_1.steps)
    cell.tick()
    winch = cell.sim.winch_of((9, 5))
    message = cell.inject(winch.winch_id, CABLE_BREAK)
    assert "cable-break on winch" in message and "9:5" in message
    status = cell.status()
    assert status.state == FAULT and not cell.busy
    assert (9, 5) not in cell.sim.configuration()
    reading = next(r for r in cell.sim.readings(DT) if r.winch_id == winch.winch_id)
    assert reading.connection is None and reading.tension == 0.0 and reading.fault == CABLE_BREAK


def test_breaking_the_upper_cables_loses_the_platform(robot):
    cell = new_cell(robot)
    for cable in [(9, 5), (11, 6), (12, 7)]:
        cell.inject(cell.sim.winch_of(cable).winch_id, CABLE_BREAK)
    message = cell.inject(cell.sim.winch_of((16, 8)).winch_id, CABLE_BREAK)
    assert "platform lost" in message and cell.status().state == FAULT


def test_a_jam_before_the_move_makes_the_move_refused(robot, experiment_1):
    cell = new_cell(robot)
    cell.inject(cell.sim.winch_of((9, 5)).winch_id, WINCH_JAM)
    ex = cell.execute(experiment_1.steps)
    run(cell)
    move = next(i for i, s in enumerate(experiment_1.steps) if s.action == "move")
    assert ex.state == REFUSED and f"step {move} (move" in ex.message and "tension limit" in ex.message
    assert ex.completed == move and cell.sim.equilibrium.held


def test_a_jam_during_the_move_trips_a_limit_and_the_cell_holds(robot, experiment_1):
    cell = new_cell(robot)
    ex = cell.execute(experiment_1.steps)
    move = next(i for i, s in enumerate(experiment_1.steps) if s.action == "move")
    while ex.index < move or ex.tick_in_step < 10:
        cell.tick()
    cell.inject(cell.sim.winch_of((9, 5)).winch_id, WINCH_JAM)  # unnoticed by itself
    assert cell.busy
    run(cell)
    assert ex.state == HOLDING and f"holding in step {move} (move" in ex.message, ex.message
    assert "beyond f_max" in ex.message or "mm from the planned pose" in ex.message
    jammed = next(r for r in cell.sim.readings(DT) if r.connection == (9, 5))
    assert jammed.fault == WINCH_JAM


def test_experiment_1_at_default_pace_is_under_30_s(robot, experiment_1):
    cell = new_cell(robot, ExecutionSettings())
    cell.execute(experiment_1.steps)
    ticks = 0
    while cell.busy:
        cell.tick()
        ticks += 1
    assert cell.status().state == DONE and ticks * DT < 30.0
