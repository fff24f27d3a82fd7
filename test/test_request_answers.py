"""A reconfiguration request against the current state, as a library (request.validate, no ROS):
each malformed request is refused with an error naming its field, a well-formed one gets its
defaults (the current pose, the robot's max_cables)."""

import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT

from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.request import Request, validate

UP = (0.0, 0.0, 0.0, 1.0)
HERE = Pose.of(R_INIT, (0.0, 0.0, 0.1, 0.99498743710662))  # the estimated current pose, slightly turned


@pytest.mark.parametrize(
    "request_, field, message",
    [
        (Request((), None, None, 0, False), "goal_configuration", "is empty: name at least one cable"),
        (
            Request(((99, 1),) + C_FIN[1:], None, None, 0, False),
            "goal_configuration",
            "unknown frame anchor 99 in 99:1 (robot has ids 1..20)",
        ),
        (Request((C_FIN[0],) + C_FIN, None, None, 0, False), "goal_configuration", "duplicate cable 8:1"),
        (
            Request(((8, 1), (8, 2)) + C_FIN[2:], None, None, 0, False),
            "goal_configuration",
            "frame anchor 8 is used twice (8:1,8:2), but planner.one_cable_per_frame_anchor is on in the robot file",
        ),
        (
            Request(C_FIN, (6.0, 2.0, 1.83), UP, 0, False),
            "goal_pose.position",
            "x = 6 m is above frame.bounds.max x = 5.4 m (poses lie inside the frame box)",
        ),
        (
            Request(C_FIN, R_FIN, (0.0, 0.0, 0.0, 2.0), 0, False),
            "goal_pose.orientation",
            "must be a unit quaternion (norm 2)",
        ),
        (
            Request(C_FIN[:4], R_FIN, UP, 7, False),
            "max_cables",
            "7 is smaller than the current configuration's 8 cables",
        ),
        (
            Request(C_FIN + ((1, 1),), R_FIN, UP, 8, False),
            "max_cables",
            "8 is smaller than the goal configuration's 9 cables",
        ),
        (Request(C_FIN, R_FIN, UP, 13, False), "max_cables", "13 exceeds the 12 winches of the cell"),
    ],
    ids=[
        "empty",
        "unknown anchor",
        "duplicate",
        "frame anchor twice",
        "outside",
        "not unit",
        "below current",
        "below goal",
        "above winches",
    ],
)
def test_a_malformed_request_is_refused_naming_its_field(robot, request_, field, message):
    with pytest.raises(InputError) as refused:
        validate(robot, request_, C_INIT, HERE, 12)
    assert (refused.value.field, refused.value.message) == (field, message)


def test_a_well_formed_request_gets_its_defaults(robot):
    goal, pose, m_max = validate(robot, Request(C_FIN, None, None, 0, False), C_INIT, HERE, 12)
    assert (tuple(goal), pose, m_max) == (C_FIN, HERE, robot.max_cables)
    goal, pose, m_max = validate(
        robot, Request(C_FIN, [4.05, 2, 1.83], (0.0, 0.0, 0.0, -1.0), 9, False), C_INIT, HERE, 9
    )
    assert m_max == 9 and pose == Pose((4.05, 2.0, 1.83), (0.0, 0.0, 0.0, -1.0))
    assert all(isinstance(x, float) for x in pose.position)
