"""Kinematics conventions (no ROS): a pose from a rotation matrix, the quaternion's error naming
its field, the rotation vector near zero, and a batch subset keeping its short-cable flags."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import (
    MIN_CABLE_LENGTH,
    Pose,
    cable_geometry,
    quaternion_to_matrix,
    rotation_vector_matrix,
    unit_quaternion,
)


def test_a_pose_of_a_rotation_matrix_has_that_rotation():
    for rot in Rotation.random(5, random_state=4).as_matrix():
        pose = Pose.of_matrix((1.0, 2.0, 3.0), rot)
        np.testing.assert_allclose(quaternion_to_matrix(pose.orientation), rot, atol=1e-12)
        assert pose.position == (1.0, 2.0, 3.0)


@pytest.mark.parametrize("given, named", [((), "orientation"), (("goal.orientation",), "goal.orientation")])
def test_a_quaternion_that_is_not_a_unit_names_its_field(given, named):
    with pytest.raises(InputError) as bad:
        quaternion_to_matrix((0.0, 0.0, 0.0, 2.0), *given)
    assert bad.value.field == named and "unit quaternion" in bad.value.message


def test_a_rotation_vector_below_1e_12_rad_is_the_first_order_rotation():
    """exp([t]x) = I + [t]x + O(t^2): the sign of the skew part is the direction of the turn."""
    theta = np.array([4e-13, -2e-13, 1e-13])
    rot = rotation_vector_matrix(theta)
    v = np.array([0.3, 0.5, -0.7])
    np.testing.assert_allclose(rot @ v - v, np.cross(theta, v), rtol=1e-2, atol=0.0)  # round-off of 1: 1e-16


def test_a_subset_of_a_batch_keeps_which_poses_have_a_short_cable():
    a = np.array([[0.0, 0.0, 3.0], [4.0, 0.0, 3.0]])
    b = np.zeros((2, 3))
    positions = np.array([[2.0, 0.0, 1.0], [0.0, 0.0, 3.0 - MIN_CABLE_LENGTH / 2], [2.0, 0.0, 2.0]])
    geo = cable_geometry(a, b, positions, np.eye(3))
    assert geo.degenerate.tolist() == [False, True, False]
    part = geo.take(np.array([1, 2]))
    assert part.degenerate.tolist() == [True, False]
    np.testing.assert_array_equal(part.lengths, geo.lengths[1:])


@pytest.mark.parametrize("q", [(0.0, 0.0, 1.0), (0.0, 0.0, float("nan"), 1.0), (0.0, float("inf"), 0.0, 1.0)])
def test_a_quaternion_that_is_not_four_finite_numbers_is_refused_naming_its_field(q):
    with pytest.raises(InputError) as bad:
        unit_quaternion(q, "start.orientation")
    assert bad.value.field == "start.orientation"
    assert bad.value.message == f"expected 4 finite numbers qx,qy,qz,qw, got {np.asarray(q, dtype=float).tolist()}"


def test_a_quaternion_within_1e_3_of_unit_norm_is_normalised():
    q = np.array([0.1, -0.2, 0.3, 0.92]) * 1.0009 / np.linalg.norm([0.1, -0.2, 0.3, 0.92])
    unit = np.array(unit_quaternion(q))
    assert np.linalg.norm(unit) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(unit, q / np.linalg.norm(q), rtol=1e-15)


def test_padded_cables_have_no_length_direction_or_arm():
    """A batch of cable sets of different sizes pads the smaller ones (mask False): those entries
    are zero, the present ones are the geometry of their own."""
    a = np.array([[0.0, 0.0, 3.0], [4.0, 0.0, 3.0], [2.0, 3.0, 3.0]])
    b = np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    positions = np.array([[2.0, 1.0, 1.0], [1.5, 1.0, 1.2]])
    mask = np.array([[True, True, True], [True, False, True]])
    geo = cable_geometry(a, b, positions, np.eye(3), mask)
    full = cable_geometry(a, b, positions, np.eye(3))
    for field in ("lengths", "unit_vectors", "moment_arms", "moments"):
        padded, unpadded = getattr(geo, field), getattr(full, field)
        assert (padded[1, 1] == 0.0).all(), field
        np.testing.assert_array_equal(padded[mask], unpadded[mask])
