"""Model error in the simulated cell and the closed-loop execution (no ROS): the seeded true cell,
encoder readings, the start where forward kinematics reads the scenario's pose, experiment 1
executed to C_fin on a cell that is not its robot file, and the safety rules kept."""

import math

import numpy as np
import pytest
from execution_cases import DT, FAST, new_cell, run
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell.execution import DONE, HOLDING, Cell
from cdpr_reconfig_ros.cell.model_error import ModelError, true_cell
from cdpr_reconfig_ros.cell.setpoints import estimate, internal_trim, unstretched
from cdpr_reconfig_ros.cell.winch_sim import WinchSimulation
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose, cable_geometry, quaternion_to_matrix

MIXED = ModelError(anchor=0.002, platform_anchor=0.002, mass=0.02, stiffness=0.05, length_offset=0.002, seed=3)


def start(robot, error):
    return WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT), error)


@pytest.mark.parametrize(
    "field, value",
    [
        ("anchor", -0.001),
        ("mass", math.nan),
        ("stiffness", math.inf),
        ("length_offset", 2.0),
        ("platform_anchor", True),
    ],
)
def test_bad_sigma_is_refused_naming_the_parameter(field, value):
    with pytest.raises(InputError) as err:
        ModelError(**{field: value})
    assert err.value.field == f"model_error_{field}" and repr(value) in err.value.message


def test_bad_seed_is_refused():
    with pytest.raises(InputError, match="model_error_seed"):
        ModelError(seed=-1)


def test_no_error_is_the_robot_file_bit_for_bit(robot):
    exact, default = start(robot, ModelError()), WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT))
    assert exact.truth.robot is robot and not exact.truth.offsets.any()
    assert [w.unstretched for w in exact.winches] == [w.unstretched for w in default.winches]
    np.testing.assert_array_equal(exact.lengths(C_INIT), exact.equilibrium.lengths)
    np.testing.assert_array_equal(exact.equilibrium.position, R_INIT)


def test_the_draw_is_seeded_and_has_the_given_spread(robot):
    error = ModelError(anchor=0.01, platform_anchor=0.005, mass=0.1, stiffness=0.2, length_offset=0.003, seed=7)
    a, b = true_cell(robot, 12, error), true_cell(robot, 12, error)
    np.testing.assert_array_equal(a.robot.frame_anchors, b.robot.frame_anchors)
    other = true_cell(robot, 12, ModelError(anchor=0.01, seed=8))
    assert not np.allclose(other.robot.frame_anchors, a.robot.frame_anchors)
    frame = (a.robot.frame_anchors - robot.frame_anchors).ravel()  # 60 coordinates
    assert 0.006 < frame.std() < 0.014
    assert 0.0025 < (a.robot.platform_anchors - robot.platform_anchors).std() < 0.0075
    assert a.robot.mass != robot.mass and a.robot.youngs_modulus != robot.youngs_modulus
    assert a.offsets.shape == (12,) and 0.001 < a.offsets.std() < 0.006
    assert a.robot.force_max == robot.force_max and a.robot.frame_ids == robot.frame_ids


def test_encoders_read_the_true_lengths_plus_their_offsets(robot):
    sim = start(robot, MIXED)
    offsets = sim.truth.offsets[[sim.winch_of(c).winch_id - 1 for c in C_INIT]]
    np.testing.assert_allclose(sim.lengths(C_INIT), sim.equilibrium.lengths + offsets, rtol=0, atol=1e-15)
    readings = {r.winch_id: r for r in sim.readings(DT)}
    for cable, true_length, offset in zip(C_INIT, sim.equilibrium.lengths, offsets, strict=True):
        w = sim.winch_of(cable)
        assert readings[w.winch_id].unstretched == w.unstretched  # as commanded, encoder units
        assert readings[w.winch_id].length == pytest.approx(true_length + offset, abs=1e-15)
    # the physics pulls with the true l0 = commanded - offset and the true E*A
    true_l0 = np.array([sim.winch_of(c).unstretched for c in C_INIT]) - offsets
    k = sim.truth.robot.axial_stiffness / true_l0
    np.testing.assert_allclose(sim.tensions(C_INIT), k * (sim.equilibrium.lengths - true_l0), rtol=1e-9)


def test_the_start_is_where_forward_kinematics_reads_the_scenario_pose(robot):
    sim = start(robot, MIXED)
    est = estimate(robot, C_INIT, sim.lengths(C_INIT), np.array(R_INIT), np.eye(3))
    np.testing.assert_allclose(est.position, R_INIT, atol=1e-9)
    assert np.linalg.norm(sim.equilibrium.position - R_INIT) > 1e-3  # the truth is elsewhere
    assert sim.equilibrium.held
    f = sim.tensions(C_INIT)
    assert np.all(f >= robot.force_min) and np.all(f <= robot.force_max)


def test_feed_forward_set_points_on_the_perturbed_cell_leave_the_limits(robot, experiment_1):
    """Why the loop is closed: the robot file's l0 for the START state, on the true cell."""
    sim = start(robot, MIXED)
    s0 = experiment_1.steps[0]
    rot = quaternion_to_matrix(s0.pose.orientation)
    l0 = unstretched(robot, s0.configuration, s0.pose.position, rot, s0.tensions)
    sim.command({sim.winch_of(c).winch_id: x for c, x in zip(s0.configuration, l0, strict=True)})
    f = sim.tensions(s0.configuration)
    assert np.max(np.abs(f - s0.tensions)) > 500.0
    assert f.min() < robot.force_min or f.max() > robot.force_max


def test_experiment_1_executes_to_c_fin_on_a_cell_that_is_not_its_model(robot, experiment_1):
    sim = start(robot, MIXED)
    cell = Cell(sim, FAST, DT)
    execution = cell.execute(experiment_1.steps)
    run(cell)
    assert cell.status().state == DONE, cell.status().message
    assert cfg.as_set(sim.configuration()) == cfg.as_set(C_FIN)
    for report, step in zip(execution.reports, experiment_1.steps, strict=True):
        f = np.array(report.tensions)
        assert np.all(f >= robot.force_min) and np.all(f <= robot.force_max), report
        assert np.max(np.abs(f - step.tensions)) < 60.0, report  # feed-forward: > 500 N (test above)
        assert report.position_error < 1e-3, report  # the measured (forward kinematics) pose
    assert 1e-4 < np.linalg.norm(sim.equilibrium.position - R_FIN) < 0.01  # the truth: what the file cannot see


def test_internal_trim_moves_no_wrench_and_ignores_a_wrench_error(robot):
    rot = np.eye(3)
    geo = cable_geometry(*cfg.anchor_arrays(robot, C_INIT), np.array(R_INIT)[None], rot)
    at = (np.array(R_INIT), rot)
    l0 = np.full(len(C_INIT), 2.0)
    k = robot.axial_stiffness / l0
    wrench_error = geo.structure_matrix[0].T @ np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])  # A w: no internal part
    np.testing.assert_allclose(internal_trim(robot, C_INIT, at, l0, wrench_error), 0.0, atol=1e-15)
    error = np.linspace(-50.0, 80.0, len(C_INIT))
    trim = internal_trim(robot, C_INIT, at, l0, error)
    assert np.linalg.norm(trim) > 1e-6
    change = -k * trim  # tensions at a fixed pose
    np.testing.assert_allclose(geo.structure_matrix[0] @ change, 0.0, atol=1e-9)  # self-balanced
    assert change @ error < 0  # it reduces the error


def test_a_step_whose_measured_outcome_leaves_the_limits_holds_the_cell(robot, experiment_1):
    sim = start(robot, ModelError(anchor=0.01, platform_anchor=0.01, seed=0))
    cell = Cell(sim, FAST, DT)
    cell.execute(experiment_1.steps)
    run(cell)
    status = cell.status()
    assert status.state == HOLDING and "beyond f_" in status.message, status.message
    assert sim.equilibrium.held  # held, not lost


def test_no_model_error_executes_the_plan_tensions_to_1e_7_n(robot, experiment_1):
    cell = new_cell(robot)
    execution = cell.execute(experiment_1.steps)
    run(cell)
    assert cell.status().state == DONE
    worst = max(np.max(np.abs(np.subtract(r.tensions, r.planned_tensions))) for r in execution.reports)
    assert worst < 1e-7
