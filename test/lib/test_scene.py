"""The 3D scene arrays behind /cdpr/markers and the report's views (no ROS)."""

import numpy as np
from physics_cases import C_INIT, R_INIT, reference_robot

from cdpr_reconfig_ros import scene


def test_box_edges_are_the_twelve_edges():
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([5.4, 4.0, 3.66])
    edges = scene.box_edges(lo, hi)
    lengths = np.sort(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1))
    np.testing.assert_allclose(lengths, np.repeat([3.66, 4.0, 5.4], 4))
    assert {tuple(p) for p in edges.reshape(-1, 3)} == {
        (x, y, z) for x in (0, 5.4) for y in (0, 4.0) for z in (0, 3.66)
    }


def test_tension_colours_run_blue_to_red_and_grey_when_slack():
    assert scene.tension_colour(5.0, 5.0, 1600.0) == (0.0, 0.0, 1.0, 1.0)
    assert scene.tension_colour(1600.0, 5.0, 1600.0) == (1.0, 0.0, 0.0, 1.0)
    assert scene.tension_colour(802.5, 5.0, 1600.0) == (1.0, 1.0, 0.0, 1.0)
    assert scene.tension_colour(1.0, 5.0, 1600.0) == scene.SLACK_GREY


def test_cable_segments_join_frame_and_platform_anchors():
    robot = reference_robot()
    rot = np.eye(3)
    seg = scene.cable_segments(robot, C_INIT, np.asarray(R_INIT), rot)
    assert seg.shape == (8, 2, 3)
    np.testing.assert_allclose(seg[0, 0], robot.frame_anchor(1))
    np.testing.assert_allclose(seg[0, 1], np.asarray(R_INIT) + robot.platform_anchors[0])
    centre, size = scene.platform_extent(robot)
    np.testing.assert_allclose(centre, 0.0, atol=1e-12)
    np.testing.assert_allclose(size, [0.8, 0.7, 0.3])
