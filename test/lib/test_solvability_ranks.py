"""Solvability's ranks, projection and Gram solve against numpy's SVD and pseudo-inverse (no ROS):
the default tolerance relative to the largest singular value, a wrench of any scale (or zero),
the reduced system of a rank-deficient structure, and the exact path for every row."""

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.kinematics import cable_geometry
from cdpr_reconfig_ros.stability.solvability import solvability

TOL = 1e-9  # the default rank tolerance


def structures(a, b, n=1):
    """A^T (n, 6, m) of cables a -> b (KP) at r_init, unrotated."""
    return np.repeat(cable_geometry(a, b, np.asarray(R_INIT)[None], np.eye(3)).structure_matrix, n, axis=0)


def rank_of(matrix):
    s = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(s > TOL * s[0]))


@pytest.mark.parametrize("exact", [False, True])
def test_ranks_count_singular_values_above_the_default_tolerance_times_the_largest(robot, exact):
    """Platform anchors a distance eps from one point 3 m off the origin: the rotations about it
    show in singular values ~eps, the largest is ~6 (arms of 3 m); a scan of eps crosses
    1e-9 x the largest and 1e-9 / the largest alike."""
    a = anchor_arrays(robot, C_INIT)[0]
    spread = np.random.default_rng(5).normal(0.0, 1.0, (len(a), 3))
    eps = np.logspace(-12, -6, 25)
    at = np.concatenate([structures(a, np.array([0.0, 0.0, 3.0]) + e * spread) for e in eps])
    w = np.random.default_rng(6).normal(0.0, 100.0, (len(eps), 6))
    res = solvability(at, w, exact=exact)
    expected = [rank_of(m) for m in at]
    assert res.rank.tolist() == expected
    assert res.rank_extended.tolist() == [
        rank_of(np.column_stack([m, v / np.linalg.norm(v)])) for m, v in zip(at, w, strict=True)
    ]
    s = np.linalg.svd(at, compute_uv=False)
    assert (np.sum(s > TOL / s[:, :1], axis=1) != expected).sum() >= 1  # the scan tells the two apart


def test_a_wrench_of_any_scale_is_judged_by_its_direction_and_zero_is_always_solvable(robot):
    """Four cables (rank 4): a wrench outside range(A^T) scaled 1e-12, 0.5 and 1e3 in one batch is
    unsolvable each time, one inside it (A^T f) solvable at either scale, and zero is solvable."""
    a, b = anchor_arrays(robot, C_INIT[:4])
    at = structures(a, b, 6)
    assert rank_of(at[0]) == 4
    inside = at[0] @ np.array([10.0, 20.0, 30.0, 40.0])
    outside = np.linalg.svd(at[0])[0][:, -1]  # orthogonal to range(A^T)
    w = np.array([1e-12 * outside, 0.5 * outside, 1e3 * outside, 1e-12 * inside, 1e3 * inside, np.zeros(6)])
    res = solvability(at, w)
    assert res.rank.tolist() == [4] * 6
    assert res.solvable.tolist() == [False, False, False, True, True, True]


def test_the_reduced_system_and_the_gram_solve_are_the_pseudo_inverses(robot):
    """Rows a full eight-cable set (the Gram path) and four cables (the SVD path) in one batch:
    project(w) = A^T (A^T)^+ w, and gram_solve(rhs) = G^+ rhs, as numpy computes them."""
    a8, b8 = anchor_arrays(robot, C_INIT)
    a4, b4 = anchor_arrays(robot, C_INIT[:4])
    full, part = structures(a8, b8)[0], np.pad(structures(a4, b4)[0], ((0, 0), (0, 4)))
    at = np.stack([full, part])
    w = np.random.default_rng(8).normal(0.0, 50.0, (2, 6))
    res = solvability(at, w)
    assert res.full.tolist() == [True, False]
    for k in range(2):
        np.testing.assert_allclose(res.project(w)[k], at[k] @ np.linalg.pinv(at[k]) @ w[k], atol=1e-9 * np.abs(w).max())
        gram = at[k] @ at[k].T
        np.testing.assert_allclose(res.gram_solve(w)[k], np.linalg.pinv(gram, rcond=1e-12) @ w[k], rtol=1e-7, atol=1e-9)
    whole = solvability(at[:1], w[:1])
    np.testing.assert_array_equal(whole.project(w[:1]), w[:1])  # all rows full: range(A^T) = R^6


def test_the_exact_path_takes_the_svd_of_every_row_with_the_same_ranks(robot):
    a, b = anchor_arrays(robot, C_INIT)
    at = structures(a, b, 3)
    w = np.random.default_rng(9).normal(0.0, 50.0, (3, 6))
    fast, exact = solvability(at, w), solvability(at, w, exact=True)
    assert fast.full.all() and not exact.full.any()
    assert fast.rank.tolist() == exact.rank.tolist() == [6, 6, 6]
    np.testing.assert_allclose(exact.singular_values, np.linalg.svd(at, compute_uv=False), rtol=1e-12)
