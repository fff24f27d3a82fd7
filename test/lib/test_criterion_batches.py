"""How :func:`criterion.evaluate` splits a batch: the compiled kernel decides most rows and hands
back only the rows it defers (zero-length cable, rank not certified, the LP), evaluated by numpy at
the batch's force scale; the exact reference, an unknown force method and a machine without the
kernel run numpy on the whole batch; a mask shared by all rows; the numpy path's two ways of
building sym(K) (of every row, or of the feasible rows only) give the same batch; the LP fallbacks
of the rows handed back are counted."""

import dataclasses
import os

import numpy as np
import pytest
from criterion_cases import FIELDS, random_cases
from physics_cases import C_INIT, R_INIT, reference_robot

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.stability import criterion, forces, kernel
from cdpr_reconfig_ros.stability.criterion import evaluate, pad_configurations


@pytest.fixture
def lib():
    found = kernel.library()
    if found is None:
        pytest.skip("no compiled kernel") if os.environ.get(kernel.ENV) == "numpy" else pytest.fail("run make venv")
    return found


def with_criterion(robot, **changes):
    return dataclasses.replace(robot, criterion=dataclasses.replace(robot.criterion, **changes))


def assert_same_batch(got, ref, tensions_atol=1e-6):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    np.testing.assert_allclose(got.tensions, ref.tensions, rtol=0, atol=tensions_atol)
    norm = np.maximum(np.abs(ref.stiffness).max(axis=(1, 2)), 1.0)[:, None, None]
    np.testing.assert_allclose(got.stiffness / norm, ref.stiffness / norm, rtol=0, atol=1e-12)
    assert got.lp_fallbacks == ref.lp_fallbacks


def spy(monkeypatch, module, name):
    """Record the positional and keyword arguments of every call of module.name (still called)."""
    calls, original = [], getattr(module, name)

    def wrapper(*args, **kwargs):
        calls.append((args, kwargs))
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)
    return calls


def random_batch(robot, seed=30, count=200):
    sets, positions, rotations = random_cases(robot, np.random.default_rng(seed), count, sizes=np.arange(1, 13))
    a, b, mask = pad_configurations(robot, sets)
    return a, b, mask, positions, rotations


def test_the_kernel_hands_back_exactly_the_rows_it_defers_at_the_batch_scale(lib, monkeypatch):
    robot = reference_robot()
    a, b, mask, positions, rotations = random_batch(robot)
    rows = kernel.evaluate_rows(lib, robot, a, b, mask, positions, rotations, newton=True)
    deferred = np.flatnonzero(rows.code == kernel.CODE_DEFER)
    assert 10 < deferred.size < len(positions) - 10
    reference = criterion._evaluate_numpy(robot, a, b, mask, positions, rotations, "nearest-feasible")
    numpy_calls = spy(monkeypatch, criterion, "_evaluate_numpy")
    kernel_calls = spy(monkeypatch, kernel, "evaluate_rows")
    got = evaluate(robot, a, b, mask, positions, rotations)
    assert len(kernel_calls) == 1 and kernel_calls[0][1] == {"newton": True}
    assert len(numpy_calls) == 1
    (r_a, r_b, r_mask, r_pos, r_rot, method, scale), kwargs = numpy_calls[0][0][1:], numpy_calls[0][1]
    assert kwargs == {} and method == "nearest-feasible" and scale == rows.scale == robot.force_max
    np.testing.assert_array_equal(r_pos, positions[deferred])
    np.testing.assert_array_equal(r_a, a[deferred])
    np.testing.assert_array_equal(r_b, b[deferred])
    np.testing.assert_array_equal(r_mask, mask[deferred])
    np.testing.assert_array_equal(r_rot, rotations[deferred])
    assert_same_batch(got, reference)
    assert got.degenerate[deferred].any() and (got.rank[deferred] < 6).any()
    decided = np.setdiff1d(np.arange(len(positions)), deferred)
    assert np.all(got.rank[decided] == 6) and np.all(got.rank_extended[decided] == 6)
    assert not got.degenerate[decided].any()


@pytest.mark.parametrize("method", ["closed-form", "nearest-feasible"])
def test_the_force_method_of_the_call_or_of_the_robot_selects_the_kernel_solve(lib, monkeypatch, method):
    robot = with_criterion(reference_robot(), force_method=method)
    a, b, mask, positions, rotations = random_batch(robot, seed=31, count=120)
    calls = spy(monkeypatch, kernel, "evaluate_rows")
    by_robot = evaluate(robot, a, b, mask, positions, rotations)
    by_call = evaluate(reference_robot(), a, b, mask, positions, rotations, method)
    assert [c[1] for c in calls] == [{"newton": method == "nearest-feasible"}] * 2
    assert_same_batch(by_robot, by_call, tensions_atol=0.0)
    monkeypatch.setattr(kernel, "library", lambda: None)
    assert_same_batch(by_call, evaluate(reference_robot(), a, b, mask, positions, rotations, method))


def test_the_exact_reference_and_an_unknown_method_run_numpy_on_the_whole_batch(lib, monkeypatch):
    robot = reference_robot()
    a, b, mask, positions, rotations = random_batch(robot, seed=32, count=80)
    monkeypatch.setattr(kernel, "evaluate_rows", lambda *args, **kwargs: pytest.fail("the kernel was called"))
    calls = spy(monkeypatch, criterion, "_evaluate_numpy")
    exact = evaluate(with_criterion(robot, exact=True), a, b, mask, positions, rotations)
    assert len(calls) == 1 and calls[0][0][4] is positions and len(calls[0][0]) == 7
    assert exact.code.shape == (80,)
    with pytest.raises(ValueError, match="unknown force method 'lagrange'"):
        evaluate(robot, a, b, mask, positions, rotations, "lagrange")


def test_a_batch_the_kernel_decides_alone_never_runs_numpy(lib, monkeypatch):
    robot = reference_robot()
    positions = np.random.default_rng(33).normal(R_INIT, 0.1, (40, 3))
    a, b = anchor_arrays(robot, C_INIT)
    mask = np.ones((40, len(C_INIT)), bool)
    monkeypatch.setattr(criterion, "_evaluate_numpy", lambda *args: pytest.fail("numpy was called"))
    got = evaluate(robot, a, b, mask, positions, np.eye(3))
    assert got.lp_fallbacks == 0 and not got.degenerate.any() and got.degenerate.dtype == bool
    assert np.all(got.rank == 6) and np.all(got.rank_extended == 6) and got.solvable.all()
    assert got.code.dtype.kind == "i" and got.stable.all()


def test_the_lp_fallbacks_of_the_rows_handed_back_are_counted(lib, monkeypatch):
    """No Newton iteration in numpy: the deferred rows that the closed form and the Farkas test
    leave open go to the LP, and the batch counts every call."""
    robot = reference_robot()
    a, b, mask, positions, rotations = random_batch(robot, seed=30, count=400)
    monkeypatch.setattr(forces, "MAX_NEWTON_ITERATIONS", 0)
    calls = spy(monkeypatch, forces, "_lp_nearest")
    got = evaluate(robot, a, b, mask, positions, rotations)
    assert got.lp_fallbacks == len(calls) > 0


@pytest.mark.parametrize("path", ["compiled", "numpy"])
def test_a_mask_shared_by_all_rows_is_broadcast_to_the_batch(robot, monkeypatch, path):
    if path == "numpy":
        monkeypatch.setattr(kernel, "library", lambda: None)
    elif kernel.library() is None:
        pytest.skip("no compiled kernel")
    cables = C_INIT + ((16, 5),)
    a, b = anchor_arrays(robot, cables)
    shared = np.array([True] * len(C_INIT) + [False])  # the last cable padded out
    positions = np.random.default_rng(34).normal(R_INIT, 0.3, (5, 3))
    got = evaluate(robot, a, b, shared, positions, np.eye(3))
    ref = evaluate(robot, a, b, np.broadcast_to(shared, (5, len(cables))), positions, np.eye(3))
    assert got.mask.shape == (5, len(cables)) and not got.mask[:, -1].any() and got.mask[:, :-1].all()
    assert_same_batch(got, ref, tensions_atol=0.0)
    assert np.all(got.tensions[:, -1] == 0.0)
    alone = evaluate(robot, a[:-1], b[:-1], np.ones((5, len(C_INIT)), bool), positions, np.eye(3))
    np.testing.assert_array_equal(got.code, alone.code)
    np.testing.assert_allclose(got.tensions[:, :-1], alone.tensions, rtol=0, atol=1e-9)


def test_numpy_builds_the_same_batch_from_every_row_or_from_the_feasible_rows(robot):
    """Mostly feasible (K of every row, zeroed where infeasible) or mostly infeasible (K of the
    feasible rows only): row for row the same classes, tensions and sym(K), zero where infeasible."""
    rng = np.random.default_rng(35)
    a, b = anchor_arrays(robot, C_INIT)
    near = rng.normal(R_INIT, 0.15, (12, 3))
    far = rng.uniform(robot.bounds_min, robot.bounds_max, (40, 3))
    one = criterion._evaluate_numpy(
        robot, a, b, np.ones((52, 8), bool), np.vstack([near, far]), np.eye(3), "nearest-feasible"
    )
    ok = one.tensions_feasible
    assert ok[:12].all() and 3 < ok[12:].sum() < 30
    feasible_rows = np.flatnonzero(ok)
    infeasible_rows = np.flatnonzero(~ok)
    # a batch of mostly feasible rows, and a batch of mostly infeasible ones, each holding some of both
    mostly_feasible = np.concatenate([feasible_rows, infeasible_rows[:2]])
    mostly_infeasible = np.concatenate([feasible_rows[:2], infeasible_rows])
    for rows in (mostly_feasible, mostly_infeasible):
        positions = np.vstack([near, far])[rows]
        batch = criterion._evaluate_numpy(
            robot, a, b, np.ones((len(rows), 8), bool), positions, np.eye(3), "nearest-feasible"
        )
        assert (2 * batch.tensions_feasible.sum() > len(rows)) == (rows is mostly_feasible)
        for k, i in enumerate(rows):
            single = criterion._evaluate_numpy(
                robot, a, b, np.ones((1, 8), bool), positions[k : k + 1], np.eye(3), "nearest-feasible"
            )
            assert batch.code[k] == single.code[0] and batch.tensions_feasible[k] == ok[i]
            np.testing.assert_allclose(batch.tensions[k], single.tensions[0], rtol=0, atol=1e-9)
            np.testing.assert_allclose(batch.stiffness[k], single.stiffness[0], rtol=1e-12, atol=1e-6)
        assert np.all(batch.stiffness[~batch.tensions_feasible] == 0.0)
        assert np.all(batch.code[~batch.tensions_feasible] == 3)
        assert np.isnan(batch.eigenvalues[~batch.tensions_feasible]).all()


@pytest.mark.parametrize("turned", [False, True])
def test_shared_anchors_with_rows_handed_back_match_numpy(robot, monkeypatch, turned):
    """One configuration's anchors (m, 3) for all rows, a rotation shared or one per row, two rows
    with a zero-length cable (handed back by the kernel): the rows numpy evaluates are the right ones."""
    if kernel.library() is None:
        pytest.skip("no compiled kernel")
    rng = np.random.default_rng(36)
    positions = rng.normal(R_INIT, 0.2, (9, 3))
    angles = rng.normal(0.0, 0.05, 9) if turned else np.zeros(9)
    quats = np.stack([np.zeros(9), np.zeros(9), np.sin(angles / 2), np.cos(angles / 2)], axis=1)
    rotations = criterion.rotation_of(quats) if turned else np.eye(3)
    a, b = anchor_arrays(robot, C_INIT)
    for i, j in ((2, 0), (6, 5)):  # cable j of row i has zero length
        positions[i] = a[j] - (rotations[i] if turned else rotations) @ b[j]
    orientation = quats if turned else None
    got = criterion.evaluate_poses(robot, C_INIT, positions, orientation)
    monkeypatch.setattr(kernel, "library", lambda: None)
    ref = criterion.evaluate_poses(robot, C_INIT, positions, orientation)
    assert_same_batch(got, ref)
    assert got.degenerate.tolist() == [i in (2, 6) for i in range(9)]
    assert (got.code[[2, 6]] == 3).all() and (got.code[[0, 1, 3, 4, 5, 7, 8]] != 3).all()


def test_pairs_take_their_configuration_position_and_orientation(robot):
    configs = [C_INIT, ((9, 1), (11, 2), (13, 3), (15, 4)), C_INIT[:6]]
    which = [1, 0, 0, 2, 1]
    rng = np.random.default_rng(37)
    positions = rng.normal((2.7, 2.0, 1.83), 0.1, (5, 3))
    angles = rng.normal(0.0, 0.1, 5)
    quats = np.stack([np.zeros(5), np.zeros(5), np.sin(angles / 2), np.cos(angles / 2)], axis=1)
    batch = criterion.evaluate_pairs(robot, configs, which, positions, quats)
    shared = criterion.evaluate_pairs(robot, configs, which, positions, quats[0])
    for k, (c, p, q) in enumerate(zip(which, positions, quats, strict=True)):
        for got, orientation in ((batch, q), (shared, quats[0])):
            one = criterion.check(robot, configs[c], p, orientation)
            assert got.code[k] == ("stable", "labile", "unstable", "infeasible").index(one.classification)
            if one.tensions is not None:
                np.testing.assert_allclose(got.tensions[k, : len(configs[c])], one.tensions, rtol=1e-9, atol=1e-9)
    assert not np.allclose(batch.tensions[1], shared.tensions[1])  # the orientations matter


@pytest.mark.parametrize("scale, feasible", [(None, True), (1.0, False), (1e6, True)])
def test_the_numpy_path_checks_the_limits_at_the_scale_it_is_given(robot, scale, feasible):
    """The closed form's smallest tension 1e-7 N below f_min: within the 1e-9 x 1600 N tolerance of
    the robot's own scale (f_max, taken when none is given), beyond the 1e-9 N of a 1 N scale."""
    a, b = anchor_arrays(robot, C_INIT)
    mask, position = np.ones((1, len(C_INIT)), bool), np.array([R_INIT])
    closed = criterion._evaluate_numpy(robot, a, b, mask, position, np.eye(3), "closed-form")
    model = dataclasses.replace(robot, force_min=float(closed.tensions.min()) + 1e-7)
    got = criterion._evaluate_numpy(model, a, b, mask, position, np.eye(3), "closed-form", scale)
    assert bool(got.tensions_feasible[0]) is feasible and (got.code[0] == 3) is not feasible
    np.testing.assert_array_equal(got.tensions, closed.tensions)


def test_configurations_and_pairs_are_evaluated_with_the_force_method_asked_for(robot):
    """f_min 1 N above the closed form's smallest tension at r_init: the closed form asked for is
    infeasible there, the robot's default (nearest-feasible) lifts the cable to f_min."""
    a, b = anchor_arrays(robot, C_INIT)
    mask = np.ones((1, len(C_INIT)), bool)
    closed = criterion._evaluate_numpy(robot, a, b, mask, np.array([R_INIT]), np.eye(3), "closed-form")
    model = dataclasses.replace(robot, force_min=float(closed.tensions.min()) + 1.0)
    for method, feasible in (("closed-form", False), (None, True), ("nearest-feasible", True)):
        configs = criterion.evaluate_configurations(model, [C_INIT], R_INIT, None, method)
        pairs = criterion.evaluate_pairs(model, [C_INIT], [0], [R_INIT], None, method)
        assert bool(configs.tensions_feasible[0]) is feasible and bool(pairs.tensions_feasible[0]) is feasible
