"""The fast criterion path (Gram-matrix rank, 6 x 6 solve) against the exact reference (SVD ranks
for every system) on thousands of random cable sets, m = 1 ... 12, including rank-deficient
(planar) and degenerate (zero-length cable) ones."""

import dataclasses

import numpy as np
import pytest
from physics_cases import planar_robot, point_platform_robot, reference_robot
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.criterion import _classify, evaluate, pad_configurations
from cdpr_reconfig_ros.kinematics import cable_geometry, external_wrench
from cdpr_reconfig_ros.linalg import positive_definite
from cdpr_reconfig_ros.solvability import solvability

FIELDS = ("code", "rank", "rank_extended", "solvable", "degenerate", "tensions_feasible")


def exact(robot):
    return dataclasses.replace(robot, criterion=dataclasses.replace(robot.criterion, exact=True))


def random_cases(robot, rng, count, sizes, degenerate_share=0.05):
    """(sets, positions (N, 3), rotations (N, 3, 3)): random sets of the given sizes, poses in the
    frame box, a share of them placed so that the first cable has zero length."""
    cables = [(a, b) for a in robot.frame_ids for b in robot.platform_ids]
    sets = []
    for m in rng.choice(sizes, count):
        pick = rng.choice(len(cables), size=min(int(m), len(cables)), replace=False)
        sets.append(tuple(cables[i] for i in pick))
    positions = rng.uniform(robot.bounds_min, robot.bounds_max, (count, 3))
    rotations = Rotation.from_rotvec(rng.normal(0.0, 0.15, (count, 3))).as_matrix()
    for i in np.flatnonzero(rng.random(count) < degenerate_share):
        a, b = anchor_arrays(robot, sets[i][:1])
        positions[i] = a[0] - rotations[i] @ b[0]
    return sets, positions, rotations


def both_paths(robot, sets, positions, rotations):
    a, b, mask = pad_configurations(robot, sets)
    args = (a, b, mask, positions, rotations)
    return evaluate(exact(robot), *args), evaluate(robot, *args)


def assert_same(ref, fast):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(ref, name), getattr(fast, name), err_msg=name)
    np.testing.assert_allclose(fast.tensions, ref.tensions, rtol=0, atol=1e-6)
    scale = np.nanmax(np.abs(ref.eigenvalues), axis=1, keepdims=True, initial=1.0)
    np.testing.assert_allclose(fast.eigenvalues / scale, ref.eigenvalues / scale, rtol=0, atol=1e-9)


def _structure_and_wrench(robot, sets, positions, rotations):
    a, b, mask = pad_configurations(robot, sets)
    geo = cable_geometry(a, b, positions, rotations, mask)
    return geo.structure_matrix, external_wrench(robot.gravity_wrench(), rotations, robot.center_of_mass)


def test_fast_path_equals_reference_on_random_sets():
    robot = reference_robot()
    rng = np.random.default_rng(20)
    sets, positions, rotations = random_cases(robot, rng, 6000, sizes=np.arange(1, 13))
    ref, fast = both_paths(robot, sets, positions, rotations)
    assert_same(ref, fast)
    full = solvability(*_structure_and_wrench(robot, sets, positions, rotations)).full
    sizes = np.array([len(s) for s in sets])
    # the sample reaches every branch: Gram path, SVD fallback with full and lower rank,
    # degenerate poses, both feasibility outcomes
    assert full.sum() > 1000 and (~full & (sizes >= 6)).sum() > 0 and (ref.rank < 6).sum() > 1000
    assert ref.degenerate.sum() > 50 and 300 < ref.tensions_feasible.sum() < len(sets)


def test_fast_path_equals_reference_for_hanging_platforms():
    """One to three vertical cables to the centre (labile), above it (labile) or below it
    (unstable) of a point-like platform, hanging under their frame anchors."""
    robot = point_platform_robot()
    rng = np.random.default_rng(23)
    top = [i for i, a in zip(robot.frame_ids, robot.frame_anchors, strict=False) if a[2] > 3]
    sets, positions = [], []
    for _ in range(300):
        a = int(rng.choice(top))
        sets.append(tuple((a, int(b)) for b in rng.choice([9, 10, 11], rng.integers(1, 4), replace=False)))
        positions.append(robot.frame_anchor(a) - [0.0, 0.0, rng.uniform(0.5, 3.0)])
    ref, fast = both_paths(robot, sets, np.array(positions), np.eye(3))
    assert_same(ref, fast)
    assert set(np.unique(ref.code)) >= {1, 2}


def test_fast_path_equals_reference_on_rank_deficient_sets():
    """A planar robot: every structure matrix has rank <= 3, whatever m, so all take the SVD path."""
    robot = planar_robot()
    rng = np.random.default_rng(21)
    sets, positions, rotations = random_cases(robot, rng, 1000, sizes=np.arange(1, 13))
    positions[:, 1] = 0.0
    rotations[:] = np.eye(3)
    ref, fast = both_paths(robot, sets, positions, rotations)
    assert_same(ref, fast)
    assert ref.rank.max() <= 3 and ref.solvable.sum() > 100 and ref.tensions_feasible.sum() > 10


@pytest.mark.parametrize("count", [1, 7])
def test_small_batches_agree(count):
    """The planner's batches are small; one and a few systems per call take the same paths."""
    robot = reference_robot()
    rng = np.random.default_rng(22 + count)
    for _ in range(100):
        sets, positions, rotations = random_cases(robot, rng, count, sizes=np.arange(6, 13))
        assert_same(*both_paths(robot, sets, positions, rotations))


def test_positive_definite_answers_per_matrix():
    """linalg.positive_definite: per matrix of a batch, never raising for the batch (np.linalg.cholesky
    does), on matrices with known eigenvalues: definite, semidefinite, indefinite, near zero."""
    rng = np.random.default_rng(24)
    q = np.linalg.qr(rng.normal(size=(400, 6, 6)))[0]
    lam = rng.uniform(0.5, 2.0, (400, 6)) * 10.0 ** rng.integers(-3, 7, (400, 1))
    lam[100:200, 0] = 0.0
    lam[200:300, 0] = -1e-6 * lam[200:300, -1]
    lam[300:, 0] = 1e-3 * lam[300:, -1]
    mats = q @ (lam[:, :, None] * q.transpose(0, 2, 1))
    mats = 0.5 * (mats + mats.transpose(0, 2, 1))
    expected = np.ones(400, bool)
    expected[100:300] = False
    # a semidefinite matrix may factor within round-off; definite and indefinite ones must not be mixed up
    got = positive_definite(mats)
    np.testing.assert_array_equal(got[:100], True)
    np.testing.assert_array_equal(got[200:300], False)
    np.testing.assert_array_equal(got[300:], True)
    assert positive_definite(np.zeros((0, 6, 6))).shape == (0,)
    import cdpr_reconfig_ros.linalg as linalg

    fast, linalg._CHOLESKY = linalg._CHOLESKY, None  # a numpy without the gufunc: one matrix at a time
    try:
        np.testing.assert_array_equal(positive_definite(mats), got)
    finally:
        linalg._CHOLESKY = fast


def test_stability_certificate_agrees_with_the_eigenvalues():
    """The fast classification (stable by a Cholesky certificate, else by eigenvalues) equals the
    classification by eigenvalues for every matrix, the smallest eigenvalue placed at multiples of
    the zero tolerance on either side of it (stable, labile, unstable)."""
    rng = np.random.default_rng(25)
    tol = 1e-9
    q = np.linalg.qr(rng.normal(size=(600, 6, 6)))[0]
    lam = rng.uniform(1e3, 1e6, (600, 6))
    lam[:, 0] = rng.choice([-3.0, -1.5, -0.5, 0.0, 0.5, 1.5, 2.5, 3.0, 10.0, 1e4], 600) * tol * lam.max(axis=1)
    mats = q @ (lam[:, :, None] * q.transpose(0, 2, 1))
    mats = 0.5 * (mats + mats.transpose(0, 2, 1))
    fast, ref = _classify(mats, tol, exact=False), _classify(mats, tol, exact=True)
    np.testing.assert_array_equal(fast, ref)
    assert set(np.unique(ref)) == {0, 1, 2}
