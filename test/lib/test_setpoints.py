"""The set-point builders and checks of :mod:`cdpr_reconfig_ros.cell.setpoints` on experiment 1's plan,
arrays in and out, without a cell: ramps, l0, the move, tension limits, the pre-check."""

import dataclasses

import numpy as np
import pytest
from execution_cases import DT, FAST

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell import setpoints as sp
from cdpr_reconfig_ros.cell.plant import CableSet, Load, cable_forces, solve_equilibrium
from cdpr_reconfig_ros.kinematics import Pose, quaternion_to_matrix
from cdpr_reconfig_ros.planning.plans import ATTACH, DETACH, MOVE


def planned(step) -> dict:
    return dict(zip(map(tuple, step.configuration), step.tensions, strict=False))


def first(steps, action):
    return next(i for i, s in enumerate(steps) if s.action == action)


def test_ticks_round_up_and_take_at_least_one():
    assert sp.ticks(0.1, 0.02) == 5  # 0.1 / 0.02 is 5.000000000000001 in floating point
    assert sp.ticks(0.03, 0.02) == 2
    assert sp.ticks(0.0, 0.02) == 1


def test_an_attach_ramps_every_tension_linearly_from_the_previous_plan(experiment_1):
    steps = experiment_1.steps
    i = first(steps, ATTACH)
    before, step = steps[i - 1], steps[i]
    seg = sp.ramp(step, planned(before), cfg.canonical(before.configuration), 4)
    assert seg.cables == cfg.canonical(step.configuration) and seg.ramping == tuple(step.cable) and len(seg) == 4
    start = np.array([planned(before).get(c, 0.0) for c in seg.cables])
    end = np.array([planned(step)[c] for c in seg.cables])
    s = np.arange(1, 5)[:, None] / 4
    np.testing.assert_allclose(seg.tensions, (1 - s) * start + s * end)
    assert start[seg.cables.index(tuple(step.cable))] == 0.0  # the new cable starts slack
    np.testing.assert_allclose(seg.positions, np.tile(step.pose.position, (4, 1)))
    np.testing.assert_allclose(seg.rotations[-1], quaternion_to_matrix(step.pose.orientation))


def test_a_detach_ramps_its_cable_to_zero_and_keeps_it_in_the_segment(experiment_1):
    steps = experiment_1.steps
    i = first(steps, DETACH)
    before, step = steps[i - 1], steps[i]
    seg = sp.ramp(step, planned(before), cfg.canonical(before.configuration), 3)
    cable = tuple(step.cable)
    assert cable in seg.cables and cable not in cfg.as_set(step.configuration)
    j = seg.cables.index(cable)
    assert seg.tensions[-1, j] == 0.0 and seg.tensions[0, j] == pytest.approx(planned(before)[cable] * 2 / 3)


def test_l0_set_points_pull_the_planned_tensions_at_the_planned_pose(robot, experiment_1):
    step = experiment_1.steps[-1]
    rot = quaternion_to_matrix(step.pose.orientation)
    l0 = sp.unstretched(robot, step.configuration, step.pose.position, rot, step.tensions)
    cables = CableSet(*cfg.anchor_arrays(robot, step.configuration), l0, robot.axial_stiffness)
    np.testing.assert_allclose(cable_forces(cables, step.pose.position, rot).tensions, step.tensions, rtol=1e-9)


def test_the_move_runs_at_move_speed_to_the_planned_pose(robot, experiment_1):
    steps = experiment_1.steps
    i = first(steps, MOVE)
    start, step = steps[i - 1].pose, steps[i]
    seg = sp.move(robot, start, step, FAST, DT)
    dist = np.linalg.norm(np.subtract(step.pose.position, start.position))
    assert len(seg) == int(np.ceil(dist / FAST.move_speed / DT)) and seg.ramping is None and seg.feasible
    np.testing.assert_allclose(seg.positions[-1], step.pose.position, atol=1e-12)
    np.testing.assert_allclose(
        seg.positions[0], np.add(start.position, np.subtract(step.pose.position, start.position) / len(seg))
    )
    np.testing.assert_allclose(seg.tensions[-1], step.tensions, rtol=1e-6)  # the planned end state
    slower = sp.move(robot, start, step, dataclasses.replace(FAST, move_speed=FAST.move_speed / 2), DT)
    assert len(slower) == int(np.ceil(dist / (FAST.move_speed / 2) / DT))


def test_tension_violation_names_the_cable_and_the_limit(robot):
    cables = ((1, 1), (3, 2))
    lo, hi = robot.force_min, robot.force_max
    assert sp.tension_violation(robot, cables, [lo, hi], None, 1e-6) is None
    assert sp.tension_violation(robot, cables, [lo, lo - 1.0], None, 1e-6) == (
        f"cable 3:2 at {lo - 1.0:.2f} N beyond f_min = {lo:g} N"
    )
    assert sp.tension_violation(robot, cables, [hi + 1.0, lo], None, 1e-6) == (
        f"cable 1:1 at {hi + 1.0:.2f} N beyond f_max = {hi:g} N"
    )
    assert sp.tension_violation(robot, cables, [lo, 0.0], (3, 2), 1e-6) is None  # a ramping cable may be slack
    assert "f_min = 0 N" in sp.tension_violation(robot, cables, [lo, -1.0], (3, 2), 1e-6)


def test_precheck_holds_the_planned_state_and_words_what_is_wrong(robot, experiment_1):
    step = experiment_1.steps[-1]
    rot = quaternion_to_matrix(step.pose.orientation)
    l0 = sp.unstretched(robot, step.configuration, step.pose.position, rot, step.tensions)
    eq = solve_equilibrium(
        CableSet(*cfg.anchor_arrays(robot, step.configuration), l0, robot.axial_stiffness),
        Load(robot.gravity_wrench(), robot.center_of_mass),
        np.asarray(step.pose.position, dtype=float),
        rot,
        (robot.bounds_min - 1.0, robot.bounds_max + 1.0),
    )
    assert eq.held and sp.precheck(robot, step, eq, FAST) is None
    moved = dataclasses.replace(step, pose=Pose.of(np.add(step.pose.position, (0.01, 0.0, 0.0))))
    assert sp.precheck(robot, moved, eq, FAST).startswith("the platform would settle 10.00 mm / 0.000 deg")
    assert sp.precheck(robot, step, dataclasses.replace(eq, status="unstable"), FAST).startswith(
        "the state after it is not held: unstable (min eigenvalue"
    )
    over = dataclasses.replace(
        eq, tensions=np.where(np.arange(len(eq.tensions)) == 0, robot.force_max + 5.0, eq.tensions)
    )
    assert "violates a tension limit: cable" in sp.precheck(robot, step, over, FAST)
