"""Known answers of the criterion (Secs. 3.3-3.5) on analytic and paper cases."""

import numpy as np
import pytest
from kernel_paths import criterion_path  # noqa: F401 - the fixture
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, planar_robot, point_platform_robot

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.stability.criterion import check, evaluate_configurations, evaluate_poses

G = 9.81
pytestmark = pytest.mark.usefixtures("criterion_path")  # every test on the compiled kernel and on numpy


def test_four_symmetric_top_cables_share_the_weight(robot):
    cables = ((9, 1), (11, 2), (13, 3), (15, 4))
    centre = np.array([2.7, 2.0, 1.83])
    res = check(robot, cables, centre)
    a, b = anchor_arrays(robot, cables)
    vec = a - centre - b
    u_z = vec[:, 2] / np.linalg.norm(vec, axis=1)
    assert res.rank == 4 and res.rank_extended == 4 and res.solvable
    np.testing.assert_allclose(res.tensions, robot.mass * G / (4 * u_z), rtol=1e-9)
    assert res.minimal_stable and res.classification == "stable"


def test_four_top_cables_off_centre_cannot_hold_the_platform(robot):
    res = check(robot, ((9, 1), (11, 2), (13, 3), (15, 4)), (2.0, 1.5, 1.83))
    assert res.rank == 4 and res.rank_extended == 5 and not res.solvable
    assert res.classification == "infeasible" and res.tensions is None and "Eq. 10" in res.reason


def test_paper_initial_configuration_is_stable_at_r_init(robot):
    res = check(robot, C_INIT, R_INIT)
    assert res.rank == 6 and res.solvable and res.tensions_feasible
    assert res.stable and res.minimal_stable and res.reason is None
    assert all(robot.force_min <= f <= robot.force_max for f in res.tensions)
    assert min(res.eigenvalues) > 0
    # mirror symmetry y -> 4 - y of C_init about y = 2: cable pairs carry equal tensions
    t = dict(zip(C_INIT, res.tensions, strict=False))
    assert t[(1, 1)] == pytest.approx(t[(3, 2)], rel=1e-9)
    assert t[(9, 5)] == pytest.approx(t[(11, 6)], rel=1e-9)


def test_paper_initial_configuration_is_infeasible_at_r_fin(robot):
    res = check(robot, C_INIT, R_FIN)
    assert res.solvable and not res.tensions_feasible
    assert res.classification == "infeasible" and not res.minimal_stable
    assert min(res.tensions) < robot.force_min
    assert "f_min" in res.reason and res.eigenvalues is None


def test_final_configuration_mirrors_initial(robot):
    """C_fin at r_fin is C_init at r_init mirrored in x = 2.7: same tension multiset and spectrum."""
    a, b = check(robot, C_INIT, R_INIT), check(robot, C_FIN, R_FIN)
    np.testing.assert_allclose(sorted(a.tensions), sorted(b.tensions), rtol=1e-9)
    np.testing.assert_allclose(a.eigenvalues, b.eigenvalues, rtol=1e-9)


def test_planar_robot_in_6dof_is_judged_by_the_reduced_system():
    robot = planar_robot()
    cables = ((1, 1), (2, 2), (3, 3), (4, 4))
    pos = np.array([2.0, 0.0, 1.5])
    res = check(robot, cables, pos, method="closed-form")
    assert res.rank == 3 and res.rank_extended == 3 and res.solvable
    # independent planar solve: rows (f_x, f_z, m_y) of the structure matrix, pseudo-inverse around f_ref
    a, b = anchor_arrays(robot, cables)
    vec = a - pos - b
    u = vec / np.linalg.norm(vec, axis=1)[:, None]
    planar = np.array([u[:, 0], u[:, 2], b[:, 2] * u[:, 0] - b[:, 0] * u[:, 2]])
    w = np.array([0.0, -robot.mass * G, 0.0])
    f_ref = np.full(4, robot.reference_tension)
    f = f_ref - np.linalg.pinv(planar) @ (w + planar @ f_ref)
    np.testing.assert_allclose(res.tensions, f, rtol=1e-9)
    assert res.tensions_feasible and res.classification in ("stable", "labile")
    nearest = check(robot, cables, pos)  # default method agrees when the closed form is feasible
    np.testing.assert_allclose(nearest.tensions, f, rtol=1e-9)


def test_single_cable_through_centre_of_mass_is_a_labile_pendulum():
    robot = point_platform_robot()
    length = 3.66 - 1.83
    res = check(robot, ((10, 9),), (0.0, 2.0, 1.83))
    assert res.rank == 1 and res.solvable
    assert res.tensions[0] == pytest.approx(robot.mass * G, rel=1e-12)
    lam = np.array(res.eigenvalues)
    # three rotations about the centre cost nothing; two pendulum modes f/l; one axial E*A/l
    np.testing.assert_allclose(lam[:3], 0.0, atol=1e-6)
    np.testing.assert_allclose(lam[3:5], robot.mass * G / length, rtol=1e-9)
    assert lam[5] == pytest.approx(robot.axial_stiffness / length, rel=1e-9)
    assert res.classification == "labile" and res.minimal_stable and not res.stable


def test_platform_hanging_below_its_cable_is_unstable():
    """Anchor 0.15 m below the centre of mass: the platform balances on top of its suspension point."""
    res = check(point_platform_robot(), ((10, 11),), (0.0, 2.0, 1.83))
    assert res.solvable and res.tensions_feasible
    assert res.classification == "unstable" and min(res.eigenvalues) < 0 and not res.minimal_stable
    above = check(point_platform_robot(), ((10, 10),), (0.0, 2.0, 1.83))
    assert above.classification == "labile"  # suspended above the centre: only the spin is free


def test_single_corner_cable_cannot_hold_an_unrotated_platform(robot):
    res = check(robot, ((10, 1),), (0.5, 2.0, 1.83))
    assert not res.solvable and res.classification == "infeasible"


def test_batch_equals_one_by_one(robot):
    rng = np.random.default_rng(3)
    pts = rng.uniform([0.5, 0.5, 0.5], [4.9, 3.5, 3.2], (60, 3))
    q = (0.0, 0.0, np.sin(0.05), np.cos(0.05))
    batch = evaluate_poses(robot, C_INIT, pts, q)
    for i, p in enumerate(pts):
        one = check(robot, C_INIT, p, q)
        assert one.classification == ("stable", "labile", "unstable", "infeasible")[batch.code[i]]
        np.testing.assert_allclose(one.tensions, batch.tensions[i], rtol=1e-9, atol=1e-9)


def test_padded_configurations_match_separate_evaluation(robot):
    configs = [C_INIT, C_INIT[:6], ((9, 1), (11, 2), (13, 3), (15, 4)), C_INIT[4:] + ((1, 1),)]
    pos = (2.7, 2.0, 1.83)
    batch = evaluate_configurations(robot, configs, pos)
    for i, c in enumerate(configs):
        one = evaluate_poses(robot, c, [pos])
        assert batch.code[i] == one.code[0]
        assert batch.rank[i] == one.rank[0]
        np.testing.assert_allclose(batch.tensions[i, : len(c)], one.tensions[0], rtol=1e-9, atol=1e-9)


def test_rotated_platform_changes_moment_arms(robot):
    """A 45 degree yaw changes the tensions; q and -q are the same rotation."""
    q = np.array([0.0, 0.0, np.sin(np.pi / 8), np.cos(np.pi / 8)])
    a = check(robot, C_INIT, R_INIT, q)
    b = check(robot, C_INIT, R_INIT, -q)
    c = check(robot, C_INIT, R_INIT)
    np.testing.assert_allclose(a.tensions, b.tensions, rtol=1e-12)
    assert not np.allclose(a.tensions, c.tensions)
