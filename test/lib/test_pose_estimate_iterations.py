"""The Levenberg-Marquardt iteration of the pose estimate (no ROS): what its count, its convergence
flag and its rank report mean, observed by capping the iterations (``MAX_ITERATIONS``)."""

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_INIT
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.stability import forward_kinematics
from cdpr_reconfig_ros.stability.forward_kinematics import RANK_TOLERANCE, estimate_pose

TRUTH = np.asarray(R_INIT)
IDENTITY = np.eye(3)


def lengths_at(a, b, position, rotation=IDENTITY):
    return np.linalg.norm(a - position - b @ rotation.T, axis=1)


def turned(rotation_vector):
    return Rotation.from_rotvec(rotation_vector).as_matrix()


def pose_error(position, rotation):
    """Distance of a pose from (TRUTH, identity) [m + rad]."""
    return float(np.linalg.norm(position - TRUTH) + np.linalg.norm(Rotation.from_matrix(rotation).as_rotvec()))


def far_starts():
    """Warm starts up to 1 m and 2.5 rad off the truth (some of them lead to another minimum)."""
    for off, angle in [(0.3, 0.3), (1.0, 1.0), (1.0, 2.0), (0.0, 2.5)]:
        yield TRUTH + off * np.array([1.0, -0.5, 0.3]), turned(angle * np.array([0.6, 0.8, 0.0]))


def test_the_iteration_cap_is_reported_as_not_converged(robot, monkeypatch):
    """A start 1 m / 1 rad off needs several iterations: cut off after 3 the estimate says so."""
    a, b = anchor_arrays(robot, C_INIT)
    start = list(far_starts())[1]
    free = estimate_pose(a, b, lengths_at(a, b, TRUTH), *start)
    assert free.converged and free.iterations > 3 and pose_error(free.position, free.rotation) < 1e-9
    monkeypatch.setattr(forward_kinematics, "MAX_ITERATIONS", 3)
    capped = estimate_pose(a, b, lengths_at(a, b, TRUTH), *start)
    assert capped.iterations == 3 and not capped.converged
    assert pose_error(capped.position, capped.rotation) > 1e-9


def test_each_iteration_squares_the_error_near_the_pose(robot, monkeypatch):
    """Consistent lengths are a zero-residual least-squares problem: near the pose the damping is
    negligible and Gauss-Newton converges quadratically, e_k+1 <= C e_k^2 (C ~ the curvature of
    the lengths, 1/|l| ~ 0.5 1/m; 10 allows for the chart) [e in m + rad]."""
    a, b = anchor_arrays(robot, C_INIT)
    start = (TRUTH + [0.01, -0.008, 0.005], turned([0.01, 0.0, -0.01]))
    errors = [pose_error(*start)]
    for k in range(1, 6):
        monkeypatch.setattr(forward_kinematics, "MAX_ITERATIONS", k)
        est = estimate_pose(a, b, lengths_at(a, b, TRUTH), *start)
        errors.append(pose_error(est.position, est.rotation))
    assert errors[0] > 0.02 and errors[-1] < 1e-12
    for before, after in zip(errors, errors[1:], strict=False):
        if before > 1e-7:  # below, rounding of the lengths (1e-16 m) is the limit
            assert after <= 10.0 * before**2, errors


@pytest.mark.parametrize("cables", [C_INIT, C_FIN])
def test_the_residual_cost_never_rises_and_convergence_means_a_fit(robot, monkeypatch, cables):
    """From far warm starts each iteration keeps or lowers sum (l - l_meas)^2, and an estimate
    that says it converged is a stationary point of it (|A^T r| ~ 0 with the rows [u_i, p_i x u_i]
    computed here: the truth, or a minimum elsewhere such as the platform turned half a turn)."""
    a, b = anchor_arrays(robot, cables)
    lengths = lengths_at(a, b, TRUTH)
    for start in far_starts():
        final = estimate_pose(a, b, lengths, *start)
        if final.converged:
            arms = b @ final.rotation.T
            u = (a - final.position - arms) / (lengths - final.residuals)[:, None]
            assert np.linalg.norm(np.hstack([u, np.cross(arms, u)]).T @ final.residuals) < 1e-7
        costs = [float(np.sum((lengths_at(a, b, start[0], start[1]) - lengths) ** 2))]
        for k in range(1, final.iterations + 1, 3):
            monkeypatch.setattr(forward_kinematics, "MAX_ITERATIONS", k)
            costs.append(float(np.sum(estimate_pose(a, b, lengths, *start).residuals ** 2)))
        monkeypatch.undo()
        assert all(later <= earlier * (1 + 1e-9) + 1e-24 for earlier, later in zip(costs, costs[1:], strict=False))


def test_the_rank_counts_singular_values_relative_to_the_largest(robot):
    """Platform anchors a distance eps from one point: the three rotations about it are observable
    only through singular values ~eps. The rank counts those above RANK_TOLERANCE times the largest
    one (~6 here: the arms are scaled to 3 m), computed here from the rows [u_i, p_i x u_i]."""
    a = anchor_arrays(robot, C_INIT)[0]
    spread = np.random.default_rng(5).normal(0.0, 1.0, (len(a), 3))
    unit_scale = second_scale = 0  # eps where the rank against 1 or against sv[1] would differ
    for eps in np.logspace(-12, -6, 25):
        b = np.array([0.0, 0.0, 3.0]) + eps * spread
        u = (a - TRUTH - b) / lengths_at(a, b, TRUTH)[:, None]
        sv = np.linalg.svd(np.hstack([u, np.cross(b, u)]), compute_uv=False)
        expected = int(np.sum(sv > RANK_TOLERANCE * sv[0]))
        est = estimate_pose(a, b, lengths_at(a, b, TRUTH), TRUTH, np.eye(3))
        assert est.rank == expected, (eps, sv)
        unit_scale += expected != int(np.sum(sv > RANK_TOLERANCE))
        second_scale += expected != int(np.sum(sv > RANK_TOLERANCE * sv[1]))
    assert unit_scale >= 1 and second_scale >= 1  # the scan has singular values between the thresholds


def test_one_cable_determines_one_direction(robot):
    """A single measured length fixes the distance to its frame anchor only: rank 1."""
    a, b = anchor_arrays(robot, C_INIT[:1])
    est = estimate_pose(a, b, lengths_at(a, b, TRUTH), TRUTH + 0.01, np.eye(3))
    assert est.rank == 1 and not est.observable and est.rms_residual < 1e-12
