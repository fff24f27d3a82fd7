"""The auto-pose candidate grid: a lattice within auto_pose_radius of the straight path, inside the
frame box, after both end positions. Spacing 0.25 m and radius 0.5 m are binary fractions, so
lattice points, distances and the box faces are exact and the expected sets are counted with
rational arithmetic."""

import dataclasses
import itertools
from fractions import Fraction

import numpy as np
import pytest

from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.auto_pose import grid

SPACING, RADIUS = 0.25, 0.5


@pytest.fixture
def settings(robot):
    return dataclasses.replace(robot.planner, auto_pose_spacing=SPACING, auto_pose_radius=RADIUS)


def lattice_near(p0, p1, lo, hi, spacing=SPACING, radius=RADIUS):
    """Lattice points min(p0, p1) - radius + spacing * n (x slowest) within ``radius`` of the
    segment p0-p1 and strictly inside the box (lo, hi), in exact rational arithmetic."""
    F = Fraction
    a, b = [F(x) for x in p0], [F(x) for x in p1]
    s, r = F(spacing), F(radius)
    start = [min(a[k], b[k]) - r for k in range(3)]
    counts = [int((max(a[k], b[k]) + r - start[k]) / s) + 1 for k in range(3)]
    d = [b[k] - a[k] for k in range(3)]
    dd = sum(x * x for x in d)
    out = []
    for n in itertools.product(*(range(c) for c in counts)):
        p = [start[k] + s * n[k] for k in range(3)]
        t = min(max(sum((p[k] - a[k]) * d[k] for k in range(3)) / dd, F(0)), F(1)) if dd else F(0)
        dist2 = sum((p[k] - a[k] - t * d[k]) ** 2 for k in range(3))
        if dist2 <= r * r and all(F(lo[k]) < p[k] < F(hi[k]) for k in range(3)):
            out.append([float(x) for x in p])
    return np.array(out).reshape(-1, 3)


def test_one_position_gives_the_lattice_ball_after_both_ends(robot, settings):
    """ya = yb: the 33 lattice points of the ball of radius 2 spacings, x slowest, z fastest."""
    c = (2.0, 2.0, 1.5)
    pts = grid(robot, settings, Pose.of(c), Pose.of(c))
    expected = [
        (2.0 + 0.25 * i, 2.0 + 0.25 * j, 1.5 + 0.25 * k)
        for i, j, k in itertools.product(range(-2, 3), repeat=3)
        if i * i + j * j + k * k <= 4
    ]
    assert len(expected) == 33
    assert pts.tolist() == [list(c), list(c)] + [list(p) for p in expected]


@pytest.mark.parametrize(
    "p0, p1",
    [
        ((1.0, 2.0, 1.5), (2.0, 2.0, 1.5)),  # along x
        ((2.0, 2.5, 1.0), (1.5, 1.5, 2.0)),  # a diagonal, backwards in x and y
        ((3.0, 1.0, 1.0), (3.0, 1.0, 2.25)),  # along z
        ((1.0, 2.0, 1.5), (1.5, 2.25, 1.5)),  # shorter than 1 m
    ],
)
def test_a_path_gives_the_lattice_capsule_around_it(robot, settings, p0, p1):
    pts = grid(robot, settings, Pose.of(p0), Pose.of(p1))
    assert pts[:2].tolist() == [list(p0), list(p1)]
    expected = lattice_near(p0, p1, robot.bounds_min, robot.bounds_max)
    assert len(expected) > 33
    assert pts[2:].tolist() == expected.tolist()


def test_lattice_points_on_or_beyond_the_frame_box_are_left_out(robot, settings):
    """A box (0, 0, 0)..(5.4, 4.0, 3.5) and a path 0.5 m from its face y = 0, rising to 0.25 m
    below its top: lattice points lie exactly on y = 0 and on z = 3.5, others beyond the top."""
    lo, hi = robot.bounds_min, robot.bounds_max
    box = dataclasses.replace(robot, bounds_max=np.array([5.4, 4.0, 3.5]))
    p0, p1 = (1.0, 0.5, 3.0), (2.0, 0.5, 3.25)
    pts = grid(box, settings, Pose.of(p0), Pose.of(p1))
    expected = lattice_near(p0, p1, lo, (5.4, 4.0, 3.5))
    assert pts[2:].tolist() == expected.tolist()
    assert np.all(pts[2:, 1] > 0.0) and np.all(pts[2:, 2] < 3.5)
    on_faces = lattice_near(p0, p1, (lo[0], -1.0, lo[2]), (hi[0], hi[1], 4.0))
    assert np.any(on_faces[:, 1] == 0.0) and np.any(on_faces[:, 2] == 3.5)  # the faces are reached
    assert len(on_faces) > len(expected)


def test_end_positions_come_first_even_on_the_box(robot, settings):
    """Both end positions lead the grid as given, also where one lies on a face of the box."""
    p0, p1 = (0.0, 2.0, 1.5), (0.5, 2.0, 1.5)
    pts = grid(robot, settings, Pose.of(p0), Pose.of(p1))
    assert pts[:2].tolist() == [list(p0), list(p1)]
    assert pts[2:].tolist() == lattice_near(p0, p1, robot.bounds_min, robot.bounds_max).tolist()
    assert np.all(pts[2:, 0] > 0.0)
