"""The rank of the pose estimate for cables that meet at the platform's origin (no ROS): their
length Jacobian has rows [-u_i, 0], so the translations along the u_i are observable and no
rotation is; with the u_i along the axes every singular value is exactly 1."""

import numpy as np
import pytest

from cdpr_reconfig_ros.stability.forward_kinematics import estimate_pose

AXES = np.eye(3)


@pytest.mark.parametrize("count", [1, 2, 3])
def test_cables_along_the_axes_at_the_platform_origin_have_the_rank_of_their_directions(count):
    """Frame anchors 5 m along the first `count` axes, platform anchors at the origin, the lengths
    measured at the origin: the estimate stays there (residuals 0) and its rank is `count`, the
    rank of the unit vectors (singular values all exactly 1, computed here), not 0."""
    a, b = 5.0 * AXES[:count], np.zeros((count, 3))
    jac = np.hstack([-AXES[:count], np.zeros((count, 3))])  # rows [-u_i, -(p_i x u_i)], p_i = 0
    sv = np.linalg.svd(jac, compute_uv=False)
    assert np.array_equal(sv, np.ones(count))
    est = estimate_pose(a, b, np.full(count, 5.0), np.zeros(3), np.eye(3))
    assert est.rank == count == np.linalg.matrix_rank(jac)
    assert not est.observable and est.converged
    np.testing.assert_array_equal(est.position, np.zeros(3))
    np.testing.assert_array_equal(est.residuals, np.zeros(count))


def test_a_point_platform_on_six_cables_fixes_only_its_position():
    """Six cables from the faces of a 10 m cube to one platform point, warm-started 0.2 m off:
    the estimate finds the point (the rotation stays the warm start's) and reports rank 3."""
    a = np.vstack([5.0 * AXES, -5.0 * AXES]) + 5.0
    b = np.zeros((6, 3))
    truth = np.array([5.0, 5.0, 5.0])
    lengths = np.linalg.norm(a - truth, axis=1)
    est = estimate_pose(a, b, lengths, truth + np.array([0.2, -0.1, 0.15]), np.eye(3))
    assert est.converged and est.rank == 3 and not est.observable
    np.testing.assert_allclose(est.position, truth, atol=1e-9)
    np.testing.assert_array_equal(est.rotation, np.eye(3))
