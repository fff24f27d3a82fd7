"""The set-point builders and checks of :mod:`cdpr_reconfig_ros.cell.setpoints` on analytic cases
(issue 21, no ROS, no cell): angles of known rotations (and the round-off past +-1), the limits
of the pose and tension checks at their boundaries, the null-space trim against scipy, the
closed-loop lengths, a move that turns and one through an unstable middle, the pre-check's words."""

import dataclasses
import math

import numpy as np
import pytest
from execution_cases import DT, FAST
from physics_cases import C_INIT, R_INIT, cable_lengths, point_platform_robot, structure_matrix
from scipy.linalg import null_space
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell import setpoints as sp
from cdpr_reconfig_ros.cell.plant import CableSet, Load, solve_equilibrium
from cdpr_reconfig_ros.cell.setpoints import ExecutionSettings
from cdpr_reconfig_ros.kinematics import Pose, quaternion_to_matrix
from cdpr_reconfig_ros.planning.plans import MOVE, PlanStep
from cdpr_reconfig_ros.stability.criterion import evaluate_configurations


def rotation(axis, angle):
    return Rotation.from_rotvec(np.asarray(axis, dtype=float) / np.linalg.norm(axis) * angle).as_matrix()


# -- angles and pose errors -----------------------------------------------------------------------
@pytest.mark.parametrize("angle", [0.0, 1e-3, 0.3, 1.5, 3.0, math.pi])
def test_the_orientation_error_is_the_rotation_angle(angle):
    base = rotation((0.3, -0.5, 0.8), 0.7)
    other = base @ rotation((1.0, 2.0, -0.5), angle)
    assert sp.orientation_error(base, other) == pytest.approx(angle, abs=2e-7)
    assert sp.orientation_error(other, base) == pytest.approx(angle, abs=2e-7)


def test_the_orientation_error_clips_round_off_beyond_one():
    """(trace - 1) / 2 of a rotation and itself can be 1 + 4e-16, of a half turn -1 - 4e-16:
    acos would raise without the clip to [-1, 1]."""
    over = under = None
    for seed in range(500):
        a = quaternion_to_matrix(Rotation.random(random_state=seed).as_quat())
        if over is None and (np.trace(a.T @ a) - 1.0) / 2.0 > 1.0:
            over = a
        b = a @ rotation(np.random.default_rng(seed).normal(size=3), math.pi)
        if under is None and (np.trace(a.T @ b) - 1.0) / 2.0 < -1.0:
            under = (a, b)
    assert over is not None and under is not None
    assert sp.orientation_error(over, over) == 0.0
    assert sp.orientation_error(*under) == pytest.approx(math.pi, abs=1e-12)


def test_pose_errors_are_the_distance_and_the_angle():
    pose = Pose.of((1.0, 2.0, 1.5), Rotation.from_euler("z", 0.2).as_quat())
    dp, dq = sp.pose_errors(pose, np.array([1.3, 2.4, 1.5]), Rotation.from_euler("z", 0.5).as_matrix())
    assert dp == pytest.approx(0.5, rel=1e-12) and dq == pytest.approx(0.3, rel=1e-9)


def test_off_pose_is_strictly_beyond_either_limit():
    s = ExecutionSettings(max_pose_error=0.004, max_orientation_error=0.02)
    assert not sp.off_pose(s, 0.004, 0.02)  # at both limits: not beyond
    assert sp.off_pose(s, 0.0041, 0.0) and sp.off_pose(s, 0.0, 0.021)
    assert not sp.off_pose(s, 0.0039, 0.019)


# -- tension limits ---------------------------------------------------------------------------------
def test_violation_is_the_largest_distance_outside_the_limits(robot):
    lo, hi = robot.force_min, robot.force_max
    assert sp.violation(robot, [lo, hi, (lo + hi) / 2]) == 0.0
    assert sp.violation(robot, []) == 0.0
    assert sp.violation(robot, [lo - 3.0, hi + 2.0]) == pytest.approx(3.0)
    assert sp.violation(robot, iter([lo - 1.0, hi + 7.5])) == pytest.approx(7.5)


def test_tension_limits_hold_at_their_boundaries(robot):
    """With tolerance 0 a tension at a limit passes and one just beyond fails; the tolerance
    widens both limits by tolerance * f_max."""
    lo, hi = robot.force_min, robot.force_max
    cables = ((1, 1), (3, 2))
    assert sp.tension_violation(robot, cables, [lo, hi], None, 0.0) is None
    assert sp.tension_violation(robot, cables, [lo, hi + 1e-9], None, 0.0) is not None
    assert sp.tension_violation(robot, cables, [lo - 1e-9, hi], None, 0.0) is not None
    tol = 1e-3  # 1.6 N at f_max 1600 N
    assert sp.tension_violation(robot, cables, [lo - 1.5, hi + 1.5], None, tol) is None
    assert sp.tension_violation(robot, cables, [lo - 1.7, hi], None, tol) == (
        f"cable 1:1 at {lo - 1.7:.2f} N beyond f_min = {lo:g} N"
    )
    assert sp.tension_violation(robot, cables, [lo, hi + 1.7], None, tol) == (
        f"cable 3:2 at {hi + 1.7:.2f} N beyond f_max = {hi:g} N"
    )


def test_slack_widens_both_limits_and_zero_stays_the_floor(robot):
    lo, hi = robot.force_min, robot.force_max
    cables = ((1, 1), (3, 2))
    assert sp.tension_violation(robot, cables, [lo - 2.0, hi + 2.0], None, 0.0, slack=3.0) is None
    assert sp.tension_violation(robot, cables, [lo, hi + 4.0], None, 0.0, slack=3.0) == (
        f"cable 3:2 at {hi + 4.0:.2f} N beyond f_max = {hi + 3.0:g} N"
    )
    assert sp.tension_violation(robot, cables, [lo - 4.0, hi], None, 0.0, slack=3.0) == (
        f"cable 1:1 at {lo - 4.0:.2f} N beyond f_min = {lo - 3.0:g} N"
    )
    assert sp.tension_violation(robot, cables, [0.5, hi], None, 0.0, slack=20.0) is None  # floor 0 N
    assert sp.tension_violation(robot, cables, [-0.5, hi], None, 0.0, slack=20.0) == (
        "cable 1:1 at -0.50 N beyond f_min = 0 N"
    )
    assert sp.tension_violation(robot, cables, [lo, 0.5], (3, 2), 0.0) is None  # a ramping cable: 0 N


# -- trims and closed-loop lengths ----------------------------------------------------------------------
@pytest.mark.parametrize("n", [8, 7, 1])
def test_the_internal_trim_is_the_null_space_part_paid_out_over_the_stiffness(robot, n):
    cables = C_INIT[:n]
    position, rot = np.array(R_INIT) + (0.02, -0.01, 0.03), rotation((0.2, 1.0, 0.1), 0.05)
    at = structure_matrix(robot, cables, position, rot)
    null = null_space(at)  # (m, m - rank): none for 1 cable or for 6 or fewer independent ones
    rng = np.random.default_rng(n)
    error = rng.normal(scale=20.0, size=n)
    l0 = rng.uniform(1.0, 3.0, size=n)
    expected = null @ (null.T @ error) * l0 / robot.axial_stiffness
    got = sp.internal_trim(robot, cables, (position, rot), l0, error)
    np.testing.assert_allclose(got, expected, atol=1e-12 * np.abs(error).max())
    if n == 8:
        assert null.shape[1] == 2 and np.abs(got).max() > 1e-9
        trimmed = -got * robot.axial_stiffness / l0  # the tension change: moves no wrench
        np.testing.assert_allclose(at @ trimmed, 0.0, atol=1e-9)


def test_one_cable_through_the_platform_origin_has_no_trim():
    """One cable straight down from its frame anchor to a platform anchor at the platform's origin:
    its column of A^T is (0, 0, 1, 0, 0, 0), the one singular value exactly 1, rank 1 and no null
    space, so no part of a tension error is self-balanced (a rank test reading 1 as 0 would trim
    the whole error away)."""
    robot = point_platform_robot()
    cable = ((1, 9),)
    position = robot.frame_anchor(1) - (0.0, 0.0, 1.5)
    assert np.array_equal(np.linalg.svd(structure_matrix(robot, cable, position, np.eye(3)), compute_uv=False), [1.0])
    got = sp.internal_trim(robot, cable, (position, np.eye(3)), [1.5], [40.0])
    assert np.array_equal(got, [0.0])


def test_no_cable_has_no_trim(robot):
    got = sp.internal_trim(robot, (), (np.array(R_INIT), np.eye(3)), [], [])
    assert got.shape == (0,)


def test_closed_loop_lengths_carry_the_measured_error_to_the_set_point(robot):
    """l0 = EA l / (EA + f) with l = l_meas + l*(set-point) - l*(measured)."""
    cables = C_INIT
    sp_pos, sp_rot = np.array(R_INIT), np.eye(3)
    m_pos, m_rot = sp_pos + (0.01, 0.02, -0.005), rotation((0.0, 0.0, 1.0), 0.01)
    error = np.linspace(-0.002, 0.003, len(cables))
    measured_lengths = cable_lengths(robot, cables, m_pos, m_rot) + error
    f = np.linspace(50.0, 400.0, len(cables))
    target = cable_lengths(robot, cables, sp_pos, sp_rot) + error
    expected = robot.axial_stiffness * target / (robot.axial_stiffness + f)
    got = sp.closed_loop(robot, cables, sp_pos, sp_rot, f, measured_lengths, (m_pos, m_rot))
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    # no error: the open-loop l0 of the set-point
    exact = sp.closed_loop(robot, cables, sp_pos, sp_rot, f, cable_lengths(robot, cables, m_pos, m_rot), (m_pos, m_rot))
    np.testing.assert_allclose(exact, sp.unstretched(robot, cables, sp_pos, sp_rot, f), rtol=1e-12)


def test_the_estimate_reads_the_pose_from_the_lengths(robot):
    position, rot = np.array(R_INIT) + (0.03, -0.02, 0.01), rotation((1.0, 0.0, 0.0), 0.02)
    est = sp.estimate(robot, C_INIT, cable_lengths(robot, C_INIT, position, rot), np.array(R_INIT), np.eye(3))
    np.testing.assert_allclose(est.position, position, atol=1e-9)
    np.testing.assert_allclose(est.rotation, rot, atol=1e-9)


# -- moves ------------------------------------------------------------------------------------------------
def _step(pose, cables=C_INIT):
    return PlanStep(MOVE, None, pose, cfg.canonical(cables), (), "stable", 0.0, 0.0)


@pytest.mark.parametrize("angular_speed, n", [(0.5, 10), (0.25, 20)])
def test_a_turn_in_place_takes_angle_over_angular_speed(robot, angular_speed, n):
    """0.1 rad about z at R_INIT: n ticks of 0.02 s, the orientation slerped, the position fixed."""
    start = Pose.of(R_INIT)
    end = Pose.of(R_INIT, Rotation.from_euler("z", 0.1).as_quat())
    settings = dataclasses.replace(FAST, move_angular_speed=angular_speed)
    seg = sp.move(robot, start, _step(end), settings, DT)
    assert len(seg) == n and seg.feasible and seg.ramping is None and seg.cables == cfg.canonical(C_INIT)
    np.testing.assert_allclose(seg.positions, np.tile(R_INIT, (n, 1)), atol=1e-12)
    for j in (0, n // 2, n - 1):
        np.testing.assert_allclose(
            seg.rotations[j], Rotation.from_euler("z", 0.1 * (j + 1) / n).as_matrix(), atol=1e-12
        )
    last = evaluate_configurations(robot, [cfg.canonical(C_INIT)], R_INIT, end.orientation)
    np.testing.assert_allclose(seg.tensions[-1], last.tensions[0], rtol=1e-9)


def test_a_move_that_turns_and_translates_takes_the_slower_of_the_two(robot):
    start = Pose.of(R_INIT)
    end = Pose.of(np.add(R_INIT, (0.02, 0.0, 0.0)), Rotation.from_euler("z", 0.1).as_quat())
    assert len(sp.move(robot, start, _step(end), FAST, DT)) == 10  # 0.2 s turning, 0.01 s moving
    fast_turn = dataclasses.replace(FAST, move_angular_speed=5.0, move_speed=0.2)
    assert len(sp.move(robot, start, _step(end), fast_turn, DT)) == 5  # 0.1 s moving, 0.02 s turning


def test_a_move_through_an_unstable_middle_is_not_feasible(robot):
    """Both ends of this path are minimal-stable in C_init, some poses between are not
    (test_move_paths.py)."""
    start, end = Pose.of((0.59, 3.146, 3.377)), Pose.of((0.535, 0.569, 3.298))
    seg = sp.move(robot, start, _step(end), FAST, DT)
    assert not seg.feasible and len(seg) > 2


# -- the pre-check's words ---------------------------------------------------------------------------------
def _held(robot, step):
    rot = quaternion_to_matrix(step.pose.orientation)
    l0 = sp.unstretched(robot, step.configuration, step.pose.position, rot, step.tensions)
    return solve_equilibrium(
        CableSet(*cfg.anchor_arrays(robot, step.configuration), l0, robot.axial_stiffness),
        Load(robot.gravity_wrench(), robot.center_of_mass),
        np.asarray(step.pose.position, dtype=float),
        rot,
        (robot.bounds_min - 1.0, robot.bounds_max + 1.0),
    )


def test_precheck_words_a_lost_and_an_unstable_state(robot, experiment_1):
    step = experiment_1.steps[-1]
    eq = _held(robot, step)
    lost = dataclasses.replace(eq, status="lost", message="the platform left its region")
    assert sp.precheck(robot, step, lost, FAST) == "the state after it is not held: the platform left its region"
    eig = np.array([-2.5e-3, 1.0, 2.0, 3.0, 4.0, 5.0])
    unstable = dataclasses.replace(eq, status="unstable", eigenvalues=eig, message="ignored")
    assert (
        sp.precheck(robot, step, unstable, FAST) == "the state after it is not held: unstable (min eigenvalue -0.0025)"
    )


def test_precheck_widens_the_tension_limits_by_the_slack(robot, experiment_1):
    step = experiment_1.steps[-1]
    eq = _held(robot, step)
    settings = dataclasses.replace(FAST, tension_tolerance=1e-6)
    over = dataclasses.replace(
        eq, tensions=np.where(np.arange(len(eq.tensions)) == 0, robot.force_max + 0.5, eq.tensions)
    )
    first = cfg.canonical(step.configuration)[0]
    assert sp.precheck(robot, step, over, settings) == (
        f"the state after it violates a tension limit: cable {first[0]}:{first[1]} at "
        f"{robot.force_max + 0.5:.2f} N beyond f_max = {robot.force_max:g} N"
    )
    assert sp.precheck(robot, step, over, settings, slack=1.0) is None
    far = dataclasses.replace(
        eq, tensions=np.where(np.arange(len(eq.tensions)) == 0, robot.force_max + 5.0, eq.tensions)
    )
    assert sp.precheck(robot, step, far, settings, slack=1.0).endswith(f"beyond f_max = {robot.force_max + 1.0:g} N")
    tiny = dataclasses.replace(
        eq, tensions=np.where(np.arange(len(eq.tensions)) == 0, robot.force_max + 1e-3, eq.tensions)
    )
    assert sp.precheck(robot, step, tiny, settings) is None  # within tension_tolerance * f_max = 1.6 mN


def test_precheck_words_the_pose_error_and_its_limit(robot, experiment_1):
    step = experiment_1.steps[-1]
    eq = _held(robot, step)
    settings = dataclasses.replace(FAST, max_pose_error=0.0025)
    turned = Rotation.from_euler("x", 0.5, degrees=True).as_quat()
    moved = dataclasses.replace(step, pose=Pose.of(np.add(eq.position, (0.003, 0.004, 0.0)), turned))
    message = sp.precheck(robot, moved, dataclasses.replace(eq, rotation=np.eye(3)), settings)
    assert message == ("the platform would settle 5.00 mm / 0.500 deg from the planned pose (max_pose_error 2.5 mm)")
