"""The plant's Newton iteration away from a minimum (no ROS): bounded steps, descent where hess U
is not positive definite, the potential it descends, and the class of the equilibrium it reports."""

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, point_platform_robot
from plant_cases import bounds, load_of, planned
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.cell import plant
from cdpr_reconfig_ros.cell.plant import (
    LABILE,
    LOST,
    UNSTABLE,
    CableSet,
    Load,
    gradient_hessian,
    potential,
    solve_equilibrium,
)
from cdpr_reconfig_ros.kinematics import rotation_vector_matrix


@pytest.mark.parametrize("tilt", [0.05, 0.3, 1.0])
def test_an_inverted_pendulum_tipped_off_its_balance_swings_down_to_hang(tilt):
    """One cable at platform anchor 11, 0.15 m below the centre of mass, started tilted by ``tilt``
    [rad] with the cable at its stretched length: hess U has a negative tilt eigenvalue there, a
    plain Newton step would climb back to the balance; the platform ends hanging upside down
    (centre of mass 0.15 m below the anchor point, the cable vertical), yaw free."""
    robot = point_platform_robot()
    a, b = np.array([[2.0, 1.5, 3.0]]), np.array([[0.0, 0.0, -0.15]])
    cables = CableSet(a, b, np.array([1.0]), robot.axial_stiffness)
    length = 1.0 * (1 + robot.mass * 9.81 / robot.axial_stiffness)
    rot = Rotation.from_rotvec([tilt, 0.0, 0.0]).as_matrix()
    start = a[0] - rot @ b[0] - [0.0, 0.0, length]
    assert np.linalg.eigvalsh(gradient_hessian(cables, load_of(robot), start, rot)[1])[0] < 0
    eq = solve_equilibrium(cables, load_of(robot), start, rot, bounds(robot))
    assert eq.status == LABILE and eq.message == "converged", eq.message
    scale = robot.mass * 9.81 + float(np.sum(eq.tensions))  # the load scale of the gradient tolerance [N]
    assert 0.0 <= eq.gradient_norm <= plant.GRADIENT_TOLERANCE * scale
    np.testing.assert_allclose(eq.position + eq.rotation @ b[0], a[0] - [0.0, 0.0, length], atol=1e-9)
    assert eq.rotation[2, 2] == pytest.approx(-1.0, abs=1e-9)  # turned over: the centre of mass below
    assert potential(cables, load_of(robot), eq.position, eq.rotation) < potential(cables, load_of(robot), start, rot)


def test_each_newton_iteration_moves_the_platform_at_most_max_step(robot, monkeypatch):
    """0.8 m above its equilibrium the upper cables are slack and the full Newton step is longer
    than MAX_STEP: the first iteration moves the platform exactly MAX_STEP; all of them converge."""
    cables, _, rot = planned(robot, C_INIT, R_INIT)
    start = np.asarray(R_INIT) + [0.0, 0.0, 0.8]
    free = solve_equilibrium(cables, load_of(robot), start, rot, bounds(robot))
    assert free.held and free.iterations > 3
    np.testing.assert_allclose(free.position, R_INIT, atol=1e-9)
    monkeypatch.setattr(plant, "MAX_ITERATIONS", 1)
    first = solve_equilibrium(cables, load_of(robot), start, rot, bounds(robot))
    assert (
        first.status == LOST and first.iterations == 1 and "no equilibrium after 1 Newton iterations" in first.message
    )
    assert np.linalg.norm(first.position - start) == pytest.approx(plant.MAX_STEP, rel=1e-9)


def test_the_potential_is_the_one_whose_gradient_is_minus_the_wrench(robot):
    """Central differences of U in the chart (dr, dtheta) at a turned pose, with the centre of
    mass off the platform origin (so the weight has a moment), match grad U = -(A^T f + w)."""
    cables, _, _ = planned(robot, C_INIT, R_INIT)
    load = Load(load_of(robot).force, np.array([0.05, -0.03, -0.1]))
    position, rot = np.asarray(R_INIT) + [0.002, -0.001, 0.001], Rotation.from_rotvec([0.02, -0.01, 0.03]).as_matrix()
    grad = gradient_hessian(cables, load, position, rot)[0]
    h = 1e-6
    numeric = []
    for k in range(6):
        y = np.zeros(6)
        y[k] = h
        ahead = potential(cables, load, position + y[:3], rotation_vector_matrix(y[3:]) @ rot)
        back = potential(cables, load, position - y[:3], rotation_vector_matrix(-y[3:]) @ rot)
        numeric.append((ahead - back) / (2 * h))
    np.testing.assert_allclose(numeric, grad, rtol=1e-5, atol=1e-3 * np.abs(grad).max())
    assert np.abs(grad[3:]).max() > 1.0  # the moment part is tested, not only the force


def test_the_hessian_with_the_centre_of_mass_off_the_origin_is_the_derivative_of_the_gradient(robot):
    """The weight's own rotation block: with the centre of mass 0.1 m off the origin, hess U less
    hess U with it at the origin (the cables' part cancels) matches central differences of the
    same difference of grad U at a turned pose (symmetric part: the chart's rotations do not
    commute)."""
    cables, _, _ = planned(robot, C_INIT, R_INIT)
    position, rot = np.asarray(R_INIT) + [0.002, -0.001, 0.001], Rotation.from_rotvec([0.02, -0.01, 0.03]).as_matrix()
    off, centred = Load(load_of(robot).force, np.array([0.05, -0.03, -0.1])), load_of(robot)

    def weight_part(which, r, q):
        return gradient_hessian(cables, off, r, q)[which] - gradient_hessian(cables, centred, r, q)[which]

    h = 1e-6
    numeric = np.zeros((6, 6))
    for k in range(6):
        y = np.zeros(6)
        y[k] = h
        ahead = weight_part(0, position + y[:3], rotation_vector_matrix(y[3:]) @ rot)
        back = weight_part(0, position - y[:3], rotation_vector_matrix(-y[3:]) @ rot)
        numeric[:, k] = (ahead - back) / (2 * h)
    analytic = weight_part(1, position, rot)
    assert np.abs(analytic).max() > 1.0 and np.abs(analytic[:3]).max() == 0.0  # a rotation block only
    np.testing.assert_allclose(analytic, analytic.T, atol=1e-12)
    np.testing.assert_allclose(0.5 * (numeric + numeric.T), analytic, atol=1e-6 * np.abs(analytic).max())


def test_a_slack_cable_adds_no_stiffness(robot):
    cables, _, rot = planned(robot, C_INIT, R_INIT)
    longer = CableSet(cables.frame_anchors, cables.platform_anchors, cables.unstretched + 0.01, cables.axial_stiffness)
    state = plant.cable_forces(longer, np.asarray(R_INIT), rot)
    assert (state.tensions == 0.0).all() and (state.stiffness == 0.0).all()
    assert (plant.cable_forces(cables, np.asarray(R_INIT), rot).stiffness > 0.0).all()


@pytest.mark.parametrize("turn", [(0.0, 0.0, 0.7), (0.1, 0.05, 2.0), (-0.2, 0.1, -1.0)])
def test_a_platform_on_one_cable_is_labile_whatever_its_yaw(turn):
    """Hanging from one cable above the centre of mass, rotation about the cable costs nothing:
    its eigenvalue is zero up to round-off (1e-14 of 1e6), which the tolerance relative to the
    largest eigenvalue calls zero."""
    robot = point_platform_robot()
    a, b = np.array([[2.0, 1.5, 3.0]]), np.array([[0.0, 0.0, 0.15]])
    cables = CableSet(a, b, np.array([1.2]), robot.axial_stiffness)
    start = Rotation.from_rotvec(turn).as_matrix()
    eq = solve_equilibrium(cables, load_of(robot), np.array([2.05, 1.45, 1.5]), start, bounds(robot))
    assert eq.status == LABILE and abs(eq.eigenvalues[0]) < 1e-9 * eq.eigenvalues[-1] < eq.eigenvalues[1]


def test_a_balance_unstable_about_one_axis_only_is_unstable():
    """Two vertical cables at platform anchors 0.15 m below the centre of mass and 0.2 m apart in
    x: tilting about x lowers the centre of mass (one negative eigenvalue, -m g 0.15 N m/rad),
    tilting about y stretches one cable and slackens the other (positive)."""
    robot = point_platform_robot()
    b = np.array([[-0.1, 0.0, -0.15], [0.1, 0.0, -0.15]])
    length = 1.0 * (1 + robot.mass * 9.81 / 2 / robot.axial_stiffness)
    centre = np.array([2.0, 1.5, 1.5])
    a = centre + b + [0.0, 0.0, length]
    cables = CableSet(a, b, np.array([1.0, 1.0]), robot.axial_stiffness)
    eq = solve_equilibrium(cables, load_of(robot), centre, np.eye(3), bounds(robot))
    assert eq.iterations == 0 and eq.status == UNSTABLE
    assert eq.eigenvalues[0] == pytest.approx(-robot.mass * 9.81 * 0.15, rel=0.05) and eq.eigenvalues[1] > 0


@pytest.mark.parametrize("side", ["below", "above"])
def test_a_platform_leaving_its_region_on_the_way_is_lost_saying_where(robot, side):
    """The equilibrium at r_init lies 0.2 m outside the region (its top or bottom face moved past
    it), the warm start 0.31 m inside: the iteration crosses the face and reports the last pose."""
    cables, _, rot = planned(robot, C_INIT, R_INIT)
    lo, hi = bounds(robot)
    up = 1.0 if side == "below" else -1.0  # where the platform must go from the start
    face = np.asarray(R_INIT)[2] - 0.2 * up
    lo, hi = (lo, np.append(hi[:2], face)) if up > 0 else (np.append(lo[:2], face), hi)
    start = np.asarray(R_INIT) - [0.0, 0.0, 0.51234 * up]  # more decimals than the message shows
    eq = solve_equilibrium(cables, load_of(robot), start, rot, (lo, hi))
    assert eq.status == LOST and not eq.held
    assert (eq.position[2] - face) * up > 0.0  # just past the face
    region = f"platform lost: the platform left the region {lo.tolist()}..{hi.tolist()} m"
    assert eq.message == f"{region} (at {np.round(eq.position, 3).tolist()})"
    # the state where it was lost: lengths and tensions at that pose, no eigenvalues
    np.testing.assert_allclose(eq.rotation.T @ eq.rotation, np.eye(3), atol=1e-12)
    lengths = np.linalg.norm(cables.frame_anchors - eq.position - cables.platform_anchors @ eq.rotation.T, axis=1)
    np.testing.assert_allclose(eq.lengths, lengths, rtol=1e-12)
    stretch = np.maximum(lengths - cables.unstretched, 0.0)
    np.testing.assert_allclose(eq.tensions, cables.axial_stiffness / cables.unstretched * stretch, rtol=1e-9)
    assert np.isnan(eq.eigenvalues).all() and eq.eigenvalues.shape == (6,) and np.isnan(eq.gradient_norm)
