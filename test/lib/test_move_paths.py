"""Moves whose two end poses are minimal-stable but whose straight path is not (issue 21, no ROS).

The planner must never return such a move: it has to check the path, not only its ends. Each plan
is re-checked here independently of the planner's own sampling: every step's set at its pose, and
every move densely along its straight path (position linear, orientation slerp), with the criterion.
"""

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, UNSTABLE_MIDDLE
from scipy.spatial.transform import Rotation, Slerp

from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.motion import check_path, interpolate, midpoint, path_samples
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.planning.plans import MOVE
from cdpr_reconfig_ros.stability.criterion import check, evaluate_poses

SPACING = 0.002  # m between the poses re-checked along a move (the planner samples every 1 cm)


def straight_path(start: Pose, end: Pose, spacing: float = SPACING) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) [m] and quaternions (n, 4) along start -> end, consecutive ones <= spacing apart."""
    p0, p1 = np.asarray(start.position), np.asarray(end.position)
    s = np.linspace(0.0, 1.0, max(2, int(np.ceil(np.linalg.norm(p1 - p0) / spacing)) + 1))
    slerp = Slerp([0.0, 1.0], Rotation.from_quat([start.orientation, end.orientation]))
    return p0 + s[:, None] * (p1 - p0), slerp(s).as_quat()


def unstable_fraction(robot, cables, start: Pose, end: Pose) -> float:
    """Share of the poses along start -> end where ``cables`` is not minimal-stable."""
    positions, quats = straight_path(start, end)
    return float(np.mean(~evaluate_poses(robot, cables, positions, quats).minimal_stable))


def assert_plan_keeps_the_platform_minimal_stable(robot, result):
    """Every step's set is minimal-stable at its pose and every move along its whole path."""
    previous = None
    for i, step in enumerate(result.steps):
        state = check(robot, step.configuration, step.pose.position, step.pose.orientation)
        assert state.minimal_stable, f"step {i} ({step.action}): {state.reason}"
        if step.action == MOVE:
            bad = unstable_fraction(robot, step.configuration, previous.pose, step.pose)
            assert bad == 0.0, f"step {i}: the move leaves the minimal-stable workspace on {bad:.1%} of its path"
        previous = step


@pytest.mark.parametrize("case", sorted(UNSTABLE_MIDDLE))
def test_the_cases_have_stable_ends_and_an_unstable_middle(robot, case):
    start, end = UNSTABLE_MIDDLE[case]
    for pose in (start, end):
        assert check(robot, C_INIT, pose.position, pose.orientation).minimal_stable
    assert unstable_fraction(robot, C_INIT, start, end) > 0.0


@pytest.mark.parametrize("case", sorted(UNSTABLE_MIDDLE))
def test_no_plan_moves_through_an_unstable_middle(robot, case):
    """Guards the planner's path check of a move (``PathCheck.ok``), not only its end poses."""
    start, end = UNSTABLE_MIDDLE[case]
    result = plan(robot, C_INIT, C_INIT, start, end, 12, objective="any")
    direct = [s.action for s in result.steps] == ["start", MOVE]
    assert not direct, "the plan moves C_init straight through poses where it is not minimal-stable"
    if result.success:
        assert_plan_keeps_the_platform_minimal_stable(robot, result)
    else:
        assert "not minimal-stable along the move" in result.message, result.message


# -- the sampler of a move (motion) ---------------------------------------------------------------
@pytest.mark.parametrize("length, expected", [(0.0, 2), (0.005, 2), (0.0099, 2), (0.0101, 3), (1.0, 101), (2.345, 236)])
def test_a_path_has_the_fewest_samples_at_most_spacing_apart(length, expected):
    """Both ends and ceil(length / spacing) intervals; the path starts away from the origin."""
    start = Pose.of((1.0, 2.0, 1.5))
    end = Pose.of((1.0 + length * 0.6, 2.0 - length * 0.8, 1.5))
    assert path_samples(start, end, 0.01) == expected
    positions, _ = interpolate(start, end, 0.01)
    assert len(positions) == expected
    assert np.all(np.linalg.norm(np.diff(positions, axis=0), axis=1) <= 0.01 + 1e-12)


def test_the_midpoint_turns_halfway():
    start, end = UNSTABLE_MIDDLE["with a rotation"]
    middle = midpoint(start, end)
    np.testing.assert_allclose(middle.position, (np.asarray(start.position) + end.position) / 2)
    np.testing.assert_allclose(middle.orientation, Rotation.from_euler("x", 0.1).as_quat(), atol=1e-12)


def test_the_path_check_reports_the_first_failing_pose_and_the_objective_margin(robot):
    start, end = UNSTABLE_MIDDLE["with a rotation"]
    positions, quats = interpolate(start, end, 0.01)
    batch = evaluate_poses(robot, C_INIT, positions, quats)
    first = int(np.flatnonzero(~batch.minimal_stable)[0])
    result = check_path(robot, C_INIT, start, end, 0.01, "eigenvalue-margin")
    assert not result.ok and result.samples == len(positions)
    np.testing.assert_allclose(result.first_failure.position, positions[first])
    np.testing.assert_allclose(result.first_failure.orientation, quats[first])
    assert result.bottleneck == -np.inf
    held = check_path(robot, C_INIT, Pose.of(R_INIT), Pose.of((1.45, 2.1, 1.9)), 0.01, "eigenvalue-margin")
    positions, quats = interpolate(Pose.of(R_INIT), Pose.of((1.45, 2.1, 1.9)), 0.01)
    lam = evaluate_poses(robot, C_INIT, positions, quats).min_eigenvalue
    assert held.ok and held.first_failure is None and held.bottleneck == pytest.approx(lam.min(), rel=1e-12)
