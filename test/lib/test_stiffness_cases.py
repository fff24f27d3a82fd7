"""Stiffness cases the physics tests do not reach (no ROS): the eigenvalues of the symmetric part
against numpy, and a cable of length exactly 0 (its anchors meet), which adds nothing to K."""

import numpy as np
from physics_cases import C_INIT, R_INIT, reference_robot

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.kinematics import cable_geometry
from cdpr_reconfig_ros.stability.stiffness import eigenvalues, stiffness_matrix


def test_eigenvalues_are_those_of_the_symmetric_part():
    """Random non-symmetric 6x6 matrices: the ascending eigenvalues of (K + K^T) / 2, written out
    here and solved with numpy's general eigenvalue routine (real for a symmetric matrix)."""
    k = np.random.default_rng(21).normal(0.0, 1e3, (5, 6, 6))
    sym = np.empty_like(k)
    for i, j in np.ndindex(6, 6):
        sym[:, i, j] = (k[:, i, j] + k[:, j, i]) / 2
    expected = np.sort(np.linalg.eigvals(sym).real, axis=1)
    np.testing.assert_allclose(eigenvalues(k), expected, rtol=1e-10, atol=1e-9)


def test_eigenvalues_of_a_pose_bound_the_stiffness_quadratic_form():
    """At the reference pose off its equilibrium (K not symmetric): lambda_min and lambda_max are
    the extremes of dy^T K dy / |dy|^2, attained at the eigenvectors of the symmetric part."""
    robot = reference_robot()
    a, b = anchor_arrays(robot, C_INIT)
    geo = cable_geometry(a, b, np.asarray(R_INIT, float)[None], np.eye(3))
    tensions = np.linspace(300.0, 900.0, len(C_INIT))[None]
    arm = np.array([[0.0, 0.02, 0.05]])
    k = stiffness_matrix(geo, tensions, robot.axial_stiffness, robot.gravity_wrench(), arm)[0]
    assert not np.allclose(k, k.T)
    lam = eigenvalues(k[None])[0]
    dy = np.random.default_rng(3).normal(size=(2000, 6))
    quotient = np.einsum("ni,ij,nj->n", dy, k, dy) / np.einsum("ni,ni->n", dy, dy)
    assert lam[0] <= quotient.min() and quotient.max() <= lam[-1]
    _, vectors = np.linalg.eigh(k + k.T)
    for v, value in [(vectors[:, 0], lam[0]), (vectors[:, -1], lam[-1])]:
        np.testing.assert_allclose(v @ k @ v, value, rtol=1e-9)


def test_a_cable_of_length_zero_adds_no_stiffness():
    """Three cables plus a fourth whose frame anchor is where its platform anchor is (length exactly
    0, direction undefined) and which is given 500 N: K is finite and equals K of the three cables,
    with and without a load at an arm."""
    position, rot = np.array([1.0, 2.0, 3.0]), np.eye(3)
    b = np.array([[0.25, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, -0.5], [0.5, 0.0, 0.0]])
    a = np.array([[4.0, 1.0, 6.0], [-2.0, 5.0, 6.0], [1.0, 2.5, -1.0], [1.5, 2.0, 3.0]])
    geo = cable_geometry(a, b, position[None], rot)
    assert geo.lengths[0, 3] == 0.0 and geo.mask[0, 3] and np.all(geo.lengths[0, :3] > 1.0)
    three = cable_geometry(a[:3], b[:3], position[None], rot)
    tensions = np.array([[400.0, 600.0, 800.0, 500.0]])
    for load, arm in [(np.zeros(3), np.zeros((1, 3))), (np.array([0.0, 0.0, -981.0]), np.array([[0.1, 0.0, 0.2]]))]:
        k = stiffness_matrix(geo, tensions, 1e5, load, arm)
        assert np.all(np.isfinite(k))
        np.testing.assert_allclose(k, stiffness_matrix(three, tensions[:, :3], 1e5, load, arm), rtol=1e-12, atol=1e-9)
