"""Analytic K = K_O + K_G (+ load) of Eq. (4) against finite differences of the physics."""

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, reference_robot, variant
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.kinematics import cable_geometry, external_wrench
from cdpr_reconfig_ros.stability.criterion import evaluate_poses
from cdpr_reconfig_ros.stability.stiffness import stiffness_matrix


class ElasticPlatform:
    """Platform on linear springs (k_i = E*A/l_i at the reference pose, unstretched lengths set so
    the given tensions act there) under gravity at the centre of mass; pose y = (dr, dtheta)."""

    def __init__(self, robot, cables, position, rotation, tensions):
        self.robot, self.r0, self.rot0 = robot, np.asarray(position, float), rotation
        self.a, self.b = anchor_arrays(robot, cables)
        geo = cable_geometry(self.a, self.b, self.r0[None], rotation)
        self.geo, self.tensions = geo, np.asarray(tensions, float)
        self.k = robot.axial_stiffness / geo.lengths[0]
        self.rest = geo.lengths[0] - self.tensions / self.k
        self.load = robot.gravity_wrench()

    def _pose(self, y):
        return self.r0 + y[:3], Rotation.from_rotvec(y[3:]).as_matrix() @ self.rot0

    def wrench(self, y):
        r, rot = self._pose(y)
        geo = cable_geometry(self.a, self.b, r[None], rot)
        f = self.k * (geo.lengths[0] - self.rest)
        return geo.structure_matrix[0] @ f + external_wrench(self.load, rot, self.robot.center_of_mass)[0]

    def energy(self, y):
        r, rot = self._pose(y)
        geo = cable_geometry(self.a, self.b, r[None], rot)
        elastic = 0.5 * np.sum(self.k * (geo.lengths[0] - self.rest) ** 2)
        return elastic - self.load @ (r + rot @ self.robot.center_of_mass)

    def analytic(self):
        arm = (self.rot0 @ self.robot.center_of_mass)[None]
        return stiffness_matrix(self.geo, self.tensions[None], self.robot.axial_stiffness, self.load, arm)[0]


def _fd_stiffness(model, h=1e-6):
    out = np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        out[:, j] = -(model.wrench(e) - model.wrench(-e)) / (2 * h)
    return out


def _fd_hessian(fun, h=1e-4):
    out = np.zeros((6, 6))
    eye = np.eye(6) * h
    for i in range(6):
        for j in range(6):
            out[i, j] = (
                fun(eye[i] + eye[j]) - fun(eye[i] - eye[j]) - fun(-eye[i] + eye[j]) + fun(-eye[i] - eye[j])
            ) / (4 * h * h)
    return out


@pytest.fixture(scope="module")
def offset_robot():
    return variant(platform={"center_of_mass": [0.05, -0.03, -0.08]})


def test_stiffness_matches_finite_difference_off_equilibrium(offset_robot):
    """Arbitrary tensions (no equilibrium) and a rotated platform: K = -dW/dy holds everywhere."""
    rot = Rotation.from_rotvec([0.1, -0.2, 0.3]).as_matrix()
    tensions = np.linspace(20.0, 900.0, len(C_INIT))
    model = ElasticPlatform(offset_robot, C_INIT, (2.0, 1.7, 2.1), rot, tensions)
    k = model.analytic()
    assert np.abs(k - _fd_stiffness(model)).max() <= 1e-7 * np.abs(k).max()
    assert np.abs(k - k.T).max() > 1.0  # off equilibrium the geometric part is not symmetric


def test_at_equilibrium_stiffness_is_the_hessian_of_the_potential(offset_robot):
    q = Rotation.from_rotvec([0.05, -0.02, 0.1])
    ev = evaluate_poses(offset_robot, C_INIT, [R_INIT], q.as_quat())
    assert ev.code[0] == 0
    model = ElasticPlatform(offset_robot, C_INIT, R_INIT, q.as_matrix(), ev.tensions[0])
    np.testing.assert_allclose(model.wrench(np.zeros(6)), 0.0, atol=1e-6)
    k = model.analytic()
    scale = np.abs(k).max()
    assert np.abs(k - k.T).max() <= 1e-9 * scale
    hess = _fd_hessian(model.energy)
    assert np.abs(0.5 * (k + k.T) - hess).max() <= 1e-6 * scale
    # the rotational block is small next to the elastic scale: check it on its own scale too
    rot_block = np.abs(k[3:, 3:]).max()
    assert np.abs(k[3:, 3:] - hess[3:, 3:]).max() <= 1e-4 * rot_block


@pytest.mark.parametrize("cables", [C_INIT, C_INIT[:5], ((9, 1), (11, 2), (13, 3), (15, 4)), ((10, 3),)])
def test_elastic_part_has_the_rank_of_the_structure_matrix(cables):
    robot = reference_robot()
    geo = cable_geometry(*anchor_arrays(robot, cables), np.array([[2.2, 1.9, 1.7]]), np.eye(3))
    zero = np.zeros((1, len(cables)))
    k_o = stiffness_matrix(geo, zero, robot.axial_stiffness, np.zeros(3), np.zeros((1, 3)))[0]
    at = geo.structure_matrix[0]
    s = np.linalg.svd(k_o, compute_uv=False)
    assert np.sum(s > 1e-9 * s[0]) == np.linalg.matrix_rank(at) == min(len(cables), 6)
