"""Exact half turns (no ROS): the ties of the rotation conversions. A turn by exactly pi has two
rotation vectors (theta and -theta) and two shortest slerp paths; a goal such as a yaw of 180
degrees, (0, 0, 1, 0) from the identity, hits the tie exactly (q0 . q1 = 0, w = 0). The rotation
vector is scipy's (``Rotation.as_rotvec``, an independent implementation), and slerp turns the way
the goal quaternion's sign names, so a caller chooses the direction of a half turn."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.kinematics import (
    matrix_to_rotation_vector,
    quaternions_to_matrices,
    rotation_vector_matrix,
    slerp,
)

# exact half turns: about each axis and about the diagonals of two axes (entries 0, +-1 exactly)
HALF_TURNS = [
    np.diag([1.0, -1.0, -1.0]),
    np.diag([-1.0, 1.0, -1.0]),
    np.diag([-1.0, -1.0, 1.0]),
    np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
    np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]),
    np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]),
    np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
]


@pytest.mark.parametrize("rot", HALF_TURNS)
def test_the_rotation_vector_of_an_exact_half_turn_is_scipys(rot):
    theta = matrix_to_rotation_vector(rot)
    assert np.linalg.norm(theta) == pytest.approx(np.pi, abs=1e-15)
    np.testing.assert_allclose(theta, Rotation.from_matrix(rot).as_rotvec(), atol=1e-15)
    np.testing.assert_allclose(rotation_vector_matrix(theta), rot, atol=1e-15)


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("axis", range(3))
def test_an_exact_half_turn_turns_the_way_the_goal_quaternion_names(axis, sign):
    """From the identity to sign * (e_axis, 0): at s the rotation is by sign * s * pi about e_axis,
    and the path ends at the goal quaternion as given (not its negation)."""
    q1 = np.zeros(4)
    q1[axis] = sign
    s = np.array([0.0, 0.25, 0.5, 1.0])
    quats = slerp([0.0, 0.0, 0.0, 1.0], q1, s)
    expected = Rotation.from_rotvec(np.outer(sign * np.pi * s, np.eye(3)[axis])).as_matrix()
    np.testing.assert_allclose(quaternions_to_matrices(quats), expected, atol=1e-15)
    np.testing.assert_allclose(quats[-1], q1, atol=1e-15)
