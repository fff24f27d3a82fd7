"""Forward kinematics from cable lengths (no ROS): exact recovery, least squares under noise,
warm starts, and honest observability with fewer than six cables."""

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_INIT
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.stability.forward_kinematics import estimate_pose


def lengths_at(a, b, position, rotation):
    return np.linalg.norm(a - position - b @ rotation.T, axis=1)


def angle(r1, r2):
    return np.linalg.norm(Rotation.from_matrix(r1.T @ r2).as_rotvec())


@pytest.mark.parametrize("cables", [C_INIT, C_FIN, C_INIT + C_FIN[:4]])
def test_exact_lengths_recover_the_pose(robot, cables):
    a, b = anchor_arrays(robot, cables)
    rng = np.random.default_rng(7)
    for _ in range(20):
        truth_r = rng.uniform([1.0, 1.2, 1.2], [4.4, 2.8, 2.4])
        truth_q = Rotation.from_rotvec(rng.normal(0, 0.1, 3)).as_matrix()
        start_r = truth_r + rng.normal(0, 0.05, 3)
        start_q = Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix() @ truth_q
        est = estimate_pose(a, b, lengths_at(a, b, truth_r, truth_q), start_r, start_q)
        assert est.converged and est.observable
        assert np.linalg.norm(est.position - truth_r) < 1e-9
        assert angle(est.rotation, truth_q) < 1e-9
        assert est.rms_residual < 1e-12


def test_noisy_lengths_give_the_least_squares_pose(robot):
    a, b = anchor_arrays(robot, C_INIT)
    truth = np.asarray(R_INIT)
    exact = lengths_at(a, b, truth, np.eye(3))
    noise = np.random.default_rng(3).normal(0, 1e-4, len(exact))
    est = estimate_pose(a, b, exact + noise, truth, np.eye(3))
    # first-order least squares: dy = pinv(J) dl with J = d(lengths)/dy
    p = b
    u = (a - truth - p) / exact[:, None]
    jac = -np.hstack([u, np.cross(p, u)])
    dy = np.linalg.lstsq(jac, noise, rcond=None)[0]
    assert np.linalg.norm(est.position - truth - dy[:3]) < 1e-7
    assert est.rms_residual < np.sqrt(np.mean(noise**2))  # fits better than the truth does
    assert np.linalg.norm(est.position - truth) < 1e-3


def test_four_cables_are_not_observable_and_keep_the_warm_start(robot):
    top = [c for c in C_INIT if c[0] >= 9]
    a, b = anchor_arrays(robot, top)
    truth = np.asarray(R_INIT)
    est = estimate_pose(a, b, lengths_at(a, b, truth, np.eye(3)), truth, np.eye(3))
    assert est.rank == 4 and not est.observable
    assert np.linalg.norm(est.position - truth) < 1e-9  # nothing pulls it off the consistent warm start
