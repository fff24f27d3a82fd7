"""Defaults of the pose and quaternion entry points (no ROS): a pose without an orientation is the
identity quaternion exactly, a quaternion's error names the field ``orientation`` when no field is
given (``Pose.of`` passes none), and the refusal of a quaternion reads the same whether its numbers
were written as integers or as floats (a YAML request may hold either)."""

import pytest

from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose, unit_quaternion


def test_a_pose_without_an_orientation_is_the_identity_quaternion():
    pose = Pose.of([1, 2, 3])
    assert pose.orientation == (0.0, 0.0, 0.0, 1.0)
    assert pose.position == (1.0, 2.0, 3.0)
    assert all(type(v) is float for v in pose.position + pose.orientation)
    assert Pose.of((1.0, 2.0, 3.0), None) == Pose((1.0, 2.0, 3.0))


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0, 2.0), (0.0, 0.0, 1.0)])
def test_an_error_of_a_quaternion_without_a_field_names_orientation(q):
    for call in (lambda: unit_quaternion(q), lambda: Pose.of((0.0, 0.0, 0.0), q)):
        with pytest.raises(InputError) as bad:
            call()
        assert bad.value.field == "orientation"


@pytest.mark.parametrize(
    "ints, floats", [((0, 0, 1), (0.0, 0.0, 1.0)), ((0, 1, 0, 0, 0), (0.0, 1.0, 0.0, 0.0, 0.0)), ((0, 0, 0, 2), None)]
)
def test_a_refused_quaternion_of_integers_reads_as_the_same_floats(ints, floats):
    with pytest.raises(InputError) as of_ints:
        unit_quaternion(ints, "goal.orientation")
    with pytest.raises(InputError) as of_floats:
        unit_quaternion(tuple(float(v) for v in ints), "goal.orientation")
    assert of_ints.value.message == of_floats.value.message
    if floats is not None:
        assert of_ints.value.message == f"expected 4 finite numbers qx,qy,qz,qw, got {list(floats)}"
    assert unit_quaternion((0, 0, 0, 1)) == (0.0, 0.0, 0.0, 1.0)
