"""The simulated plant (no ROS): static equilibrium of the platform in elastic cables, checked
against analytic cases, finite differences and, independently, the criterion's stiffness."""

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, point_platform_robot
from plant_cases import bounds, load_of, planned
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.cell.plant import (
    LABILE,
    LOST,
    STABLE,
    UNSTABLE,
    CableSet,
    gradient_hessian,
    potential,
    solve_equilibrium,
    unstretched_for,
)
from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.kinematics import cable_geometry, rotation_vector_matrix
from cdpr_reconfig_ros.stability.stiffness import stiffness_matrix

ROTATED = (0.0, np.sin(np.radians(5)), 0.0, np.cos(np.radians(5)))  # 10 deg pitch


@pytest.mark.parametrize(
    "cables,position,orientation",
    [(C_INIT, R_INIT, (0, 0, 0, 1)), (C_FIN, R_FIN, (0, 0, 0, 1)), (C_INIT, (1.4, 2.1, 1.9), ROTATED)],
)
def test_planned_state_is_the_equilibrium(robot, cables, position, orientation):
    cs, f, rot = planned(robot, cables, position, orientation)
    start_rot = rotation_vector_matrix(np.array([0.03, -0.02, 0.05])) @ rot
    eq = solve_equilibrium(cs, load_of(robot), np.asarray(position) + [0.02, -0.03, 0.04], start_rot, bounds(robot))
    assert eq.status == STABLE and eq.iterations > 1
    assert np.linalg.norm(eq.position - position) < 1e-6
    assert np.linalg.norm(Rotation.from_matrix(eq.rotation.T @ rot).as_rotvec()) < 1e-6
    np.testing.assert_allclose(eq.tensions, f, rtol=1e-6)
    # warm start at the answer: already converged
    again = solve_equilibrium(cs, load_of(robot), eq.position, eq.rotation, bounds(robot))
    assert again.iterations == 0 and np.allclose(again.position, eq.position, atol=1e-12)


def test_an_unchanged_cell_keeps_its_equilibrium_and_every_change_solves_again(robot):
    """What the idle simulation does every tick: settle() with the winches as at the last settle
    keeps that equilibrium (a solve from it gives the same pose and tensions); a command, a
    connection or a fault solves again."""
    from cdpr_reconfig_ros.cell.winch_sim import WINCH_JAM, WinchSimulation
    from cdpr_reconfig_ros.kinematics import Pose

    sim = WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT))
    first = sim.settle()
    assert sim.settle() is first and sim.equilibrium is first
    fresh = sim.solve()
    np.testing.assert_array_equal(fresh.position, first.position)
    np.testing.assert_array_equal(fresh.tensions, first.tensions)
    winch = sim.attached()[0]
    paid_out = sim.command({winch.winch_id: winch.unstretched + 0.01})  # 1 cm more l0: the platform moves
    assert paid_out is not first and np.linalg.norm(paid_out.position - first.position) > 1e-4
    assert sim.settle() is paid_out
    jammed = sim.inject(sim.attached()[1].winch_id, WINCH_JAM)  # the same physics, a new state of the winches
    assert jammed is not paid_out
    np.testing.assert_allclose(jammed.position, paid_out.position, atol=1e-12)
    spare = next(w for w in sim.winches if w.connection is None)
    sim.connect((2, 1))  # at zero tension: solved again, the platform stays
    assert spare.connection == (2, 1) and sim.equilibrium is not jammed
    for cable in sim.configuration():  # nothing holds it: lost, and solved again at every settle
        sim.release(cable)
    lost = sim.equilibrium
    assert lost.status == LOST and sim.settle() is not lost


def test_single_cable_analytic():
    """One vertical cable above the centre of mass: f = m g, l = l0 (1 + m g / (E A)), labile yaw."""
    robot = point_platform_robot()  # platform anchor 10 at (0, 0, 0.15)
    a = np.array([[2.0, 1.5, 3.0]])
    b = np.array([[0.0, 0.0, 0.15]])
    l0 = 1.2
    cs = CableSet(a, b, np.array([l0]), robot.axial_stiffness)
    weight = robot.mass * 9.81
    eq = solve_equilibrium(cs, load_of(robot), np.array([2.05, 1.45, 1.5]), np.eye(3), bounds(robot))
    length = l0 * (1 + weight / robot.axial_stiffness)
    np.testing.assert_allclose(eq.tensions, [weight], rtol=1e-9)
    np.testing.assert_allclose(eq.position, a[0] - b[0] - [0, 0, length], atol=1e-9)
    assert eq.status == LABILE  # rotation about the cable costs nothing
    assert np.sum(np.abs(eq.eigenvalues) <= 1e-9 * np.abs(eq.eigenvalues).max()) == 1


def test_slack_cable_carries_nothing(robot):
    cs, f, rot = planned(robot, C_INIT, R_INIT)
    extra_a, extra_b = anchor_arrays(robot, [(2, 1)])
    reach = np.linalg.norm(extra_a[0] - np.asarray(R_INIT) - extra_b[0])
    slack = CableSet(
        np.vstack([cs.frame_anchors, extra_a]),
        np.vstack([cs.platform_anchors, extra_b]),
        np.append(cs.unstretched, reach + 0.05),
        robot.axial_stiffness,
    )
    eq = solve_equilibrium(slack, load_of(robot), np.asarray(R_INIT), rot, bounds(robot))
    assert eq.tensions[-1] == 0.0
    np.testing.assert_allclose(eq.tensions[:-1], f, rtol=1e-6)
    np.testing.assert_allclose(eq.position, R_INIT, atol=1e-9)


def test_removing_needed_cables_is_not_held(robot):
    cs, _, rot = planned(robot, C_INIT, R_INIT)
    lower = np.arange(4)  # 1:1, 3:2, 4:3, 8:4 pull down; the upper four carry the weight
    fallen = CableSet(cs.frame_anchors[lower], cs.platform_anchors[lower], cs.unstretched[lower], cs.axial_stiffness)
    eq = solve_equilibrium(fallen, load_of(robot), np.asarray(R_INIT), rot, bounds(robot))
    assert eq.status == LOST and "platform lost" in eq.message and not eq.held
    nothing = CableSet(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), cs.axial_stiffness)
    assert solve_equilibrium(nothing, load_of(robot), np.asarray(R_INIT), rot, bounds(robot)).status == LOST


def test_saddle_is_reported_unstable():
    """A platform hanging from one cable at anchor 11, 0.15 m below its centre of mass, is an
    inverted pendulum: the upright balance has zero gradient and a negative tilt eigenvalue."""
    robot = point_platform_robot()
    a = np.array([[2.0, 1.5, 3.0]])
    b = np.array([[0.0, 0.0, -0.15]])  # anchor below the centre of mass: an inverted pendulum
    cs = CableSet(a, b, np.array([1.0]), robot.axial_stiffness)
    length = 1.0 * (1 + robot.mass * 9.81 / robot.axial_stiffness)
    start = a[0] - b[0] - [0, 0, length]  # the upright balance: gradient zero, tilt lowers the centre
    eq = solve_equilibrium(cs, load_of(robot), start, np.eye(3), bounds(robot))
    assert eq.iterations == 0 and eq.status == UNSTABLE and eq.eigenvalues[0] < 0


def _chart(position, rotation, y):
    return position + y[:3], rotation_vector_matrix(y[3:]) @ rotation


def test_gradient_and_hessian_match_finite_differences(robot):
    cs, _, rot0 = planned(robot, C_INIT, R_INIT)
    position, rotation = np.asarray(R_INIT) + [0.01, 0.02, -0.01], rotation_vector_matrix(np.array([0.05, -0.02, 0.1]))
    load = load_of(robot)
    grad, hess = gradient_hessian(cs, load, position, rotation)
    h, fd_grad, fd_hess = 1e-5, np.zeros(6), np.zeros((6, 6))
    eye = np.eye(6) * h
    for i in range(6):
        fd_grad[i] = (
            potential(cs, load, *_chart(position, rotation, eye[i]))
            - potential(cs, load, *_chart(position, rotation, -eye[i]))
        ) / (2 * h)
        for j in range(6):
            pp = potential(cs, load, *_chart(position, rotation, eye[i] + eye[j]))
            pm = potential(cs, load, *_chart(position, rotation, eye[i] - eye[j]))
            mp = potential(cs, load, *_chart(position, rotation, -eye[i] + eye[j]))
            mm = potential(cs, load, *_chart(position, rotation, -eye[i] - eye[j]))
            fd_hess[i, j] = (pp - pm - mp + mm) / (4 * h * h)
    assert np.abs(fd_grad - grad).max() <= 1e-6 * np.abs(grad).max()
    assert np.abs(fd_hess - hess).max() <= 1e-4 * np.abs(hess).max()


@pytest.mark.parametrize(
    "cables,position,orientation",
    [(C_INIT, R_INIT, (0, 0, 0, 1)), (C_FIN, R_FIN, (0, 0, 0, 1)), (C_INIT, (1.4, 2.1, 1.9), ROTATED)],
)
def test_hessian_at_equilibrium_is_the_criterion_stiffness(robot, cables, position, orientation):
    """hess U = K_O + K_G (+ dead load) of the criterion, once K_O's k_i = E A / l_i is replaced by the
    plant's E A / l0_i; without that correction they differ by the cable strain (~3e-4)."""
    cs, _, rot = planned(robot, cables, position, orientation)
    load = load_of(robot)
    eq = solve_equilibrium(cs, load, np.asarray(position), rot, bounds(robot))
    _, hess = gradient_hessian(cs, load, eq.position, eq.rotation)
    geo = cable_geometry(cs.frame_anchors, cs.platform_anchors, eq.position[None], eq.rotation)
    k = stiffness_matrix(
        geo, eq.tensions[None], robot.axial_stiffness, load.force, (eq.rotation @ robot.center_of_mass)[None]
    )[0]
    at = geo.structure_matrix[0]
    dk = robot.axial_stiffness / cs.unstretched - robot.axial_stiffness / geo.lengths[0]
    corrected = k + (at * dk) @ at.T
    scale = np.abs(hess).max()
    assert np.abs(k - k.T).max() <= 1e-9 * scale  # symmetric at equilibrium
    assert np.abs(hess - corrected).max() <= 1e-9 * scale
    assert np.abs(hess - k).max() > 1e-5 * scale  # the strain correction is real, so the test can fail
    np.testing.assert_allclose(np.linalg.eigvalsh(hess), eq.eigenvalues, rtol=1e-12)


def test_unstretched_for_inverts_hookes_law(robot):
    lengths, tensions = np.array([1.0, 2.5, 4.0]), np.array([0.0, 800.0, 1600.0])
    l0 = unstretched_for(lengths, tensions, robot.axial_stiffness)
    np.testing.assert_allclose(robot.axial_stiffness / l0 * (lengths - l0), tensions, rtol=1e-12, atol=1e-9)
