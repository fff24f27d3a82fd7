"""Kinematics conventions (no ROS): a pose from a rotation matrix, the quaternion's error naming
its field, the rotation vector near zero, and a batch subset keeping its short-cable flags; the
package's rotation conversions against scipy's ``Rotation`` (an independent implementation the
package does not import at run time: it costs 0.3-0.5 s at every process start)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import (
    MIN_CABLE_LENGTH,
    Pose,
    cable_geometry,
    matrix_to_quaternion,
    matrix_to_rotation_vector,
    quaternion_to_matrix,
    quaternions_to_matrices,
    rotation_vector_matrix,
    slerp,
    unit_quaternion,
)

# random rotations, and the corners of Shepperd's method: turns by pi about each axis and a
# diagonal (the trace at its minimum, -1), none, and just under pi (each branch of the argmax)
TURNS = np.concatenate(
    [
        Rotation.random(200, random_state=7).as_rotvec(),
        np.pi * np.eye(3),
        [[np.pi / np.sqrt(3)] * 3, [0.0, 0.0, 0.0], [0.0, 0.0, 1e-9], [np.pi - 1e-7, 0.0, 0.0], [0.0, -3.1, 0.2]],
    ]
)


def test_the_rotation_conversions_agree_with_scipy():
    rotations = Rotation.from_rotvec(TURNS)
    quats, matrices = rotations.as_quat(), rotations.as_matrix()
    np.testing.assert_allclose(quaternions_to_matrices(quats), matrices, atol=1e-14)
    np.testing.assert_allclose(quaternions_to_matrices(3.0 * quats), matrices, atol=1e-14)  # normalised
    for q, m, theta in zip(quats, matrices, rotations.as_rotvec(), strict=True):
        np.testing.assert_array_equal(quaternion_to_matrix(q), quaternions_to_matrices(q[None])[0])
        np.testing.assert_allclose(matrix_to_quaternion(m), Rotation.from_matrix(m).as_quat(), atol=1e-14)  # sign too
        np.testing.assert_allclose(
            matrix_to_rotation_vector(m), theta, atol=1e-7 if np.linalg.norm(theta) > 3 else 1e-13
        )
        np.testing.assert_allclose(rotation_vector_matrix(matrix_to_rotation_vector(m)), m, atol=1e-13)


def test_slerp_is_scipys_slerp_the_short_way_round():
    from scipy.spatial.transform import Slerp

    s = np.linspace(0.0, 1.0, 11)
    starts = Rotation.random(30, random_state=3)
    turns = np.concatenate([TURNS[:26], TURNS[-4:]])  # not exactly pi: that has two shortest ways
    for start, turn in zip(starts, turns, strict=True):
        end = Rotation.from_rotvec(turn) * start
        for q1 in (end.as_quat(), -end.as_quat()):  # either sign of the goal: the same rotation, the same path
            ours = slerp(start.as_quat(), q1, s)
            theirs = Slerp([0.0, 1.0], Rotation.concatenate([start, end]))(s)
            np.testing.assert_allclose(quaternions_to_matrices(ours), theirs.as_matrix(), atol=1e-12)
            np.testing.assert_allclose(np.linalg.norm(ours, axis=1), 1.0, atol=1e-15)
            np.testing.assert_allclose(ours[0], start.as_quat(), atol=1e-15)  # continuous from the start's sign
    q = Rotation.from_rotvec([0.0, 0.0, 1e-12]).as_quat()  # all but equal: a linear blend, still unit
    np.testing.assert_allclose(slerp([0.0, 0.0, 0.0, 1.0], q, s)[-1], q, atol=1e-15)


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
