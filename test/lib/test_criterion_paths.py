"""The fast criterion path (Gram-matrix rank, 6 x 6 solve), in the compiled kernel and in numpy,
against the exact reference (SVD ranks for every system) and against each other on thousands of
random cable sets, m = 1 ... 12, including rank-deficient (planar) and degenerate (zero-length
cable) ones; the kernel's loading and its fallback."""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from criterion_cases import FIELDS, random_cases
from kernel_paths import criterion_path  # noqa: F401 - the fixture
from physics_cases import C_INIT, R_INIT, ROBOT_FILE, planar_robot, point_platform_robot, reference_robot

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import cable_geometry, external_wrench
from cdpr_reconfig_ros.linalg import positive_definite
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.scenario import load_scenario
from cdpr_reconfig_ros.stability import criterion, kernel
from cdpr_reconfig_ros.stability.criterion import _classify, evaluate, pad_configurations
from cdpr_reconfig_ros.stability.solvability import solvability


def exact(robot):
    return dataclasses.replace(robot, criterion=dataclasses.replace(robot.criterion, exact=True))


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


@pytest.mark.usefixtures("criterion_path")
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


@pytest.mark.usefixtures("criterion_path")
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


@pytest.mark.usefixtures("criterion_path")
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


@pytest.mark.usefixtures("criterion_path")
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


def test_kernel_equals_numpy_and_decides_most_rows():
    """The compiled kernel against the numpy fast path on random sets, both force methods, with the
    reference cables, with cables 1000 times softer (unstable sets: the eigenvalues decide) and
    with the centre of mass off the platform origin (the load's moment and stiffness): the same classes,
    ranks and feasibility, tensions within 1e-6 N, sym(K) within 1e-12 of its norm; and the kernel
    itself decides every branch (closed form, Farkas proof, Newton solve, stability certificate,
    eigenvalues), handing back to numpy only the rows it must (zero-length cable, rank unclear, LP)."""
    lib = kernel.library()
    if lib is None:
        pytest.skip("no compiled kernel") if os.environ.get(kernel.ENV) == "numpy" else pytest.fail("run make venv")
    robot = reference_robot()
    codes = []
    off_centre = dataclasses.replace(robot, center_of_mass=np.array([0.04, -0.03, 0.08]))  # a load moment, K_W
    for model in (robot, dataclasses.replace(robot, youngs_modulus=robot.youngs_modulus * 1e-3), off_centre):
        sets, positions, rotations = random_cases(model, np.random.default_rng(26), 4000, sizes=np.arange(1, 13))
        a, b, mask = pad_configurations(model, sets)
        for method in ("closed-form", "nearest-feasible"):
            both = evaluate(model, a, b, mask, positions, rotations, method)
            numpy_only = criterion._evaluate_numpy(model, a, b, mask, positions, rotations, method)
            for name in FIELDS:
                np.testing.assert_array_equal(getattr(both, name), getattr(numpy_only, name), err_msg=name)
            np.testing.assert_allclose(both.tensions, numpy_only.tensions, rtol=0, atol=1e-6)
            norm = np.maximum(np.abs(numpy_only.stiffness).max(axis=(1, 2)), 1.0)[:, None, None]
            np.testing.assert_allclose(both.stiffness / norm, numpy_only.stiffness / norm, rtol=0, atol=1e-12)

        rows = kernel.evaluate_rows(lib, model, a, b, mask, positions, rotations, newton=True)
        closed = kernel.evaluate_rows(lib, model, a, b, mask, positions, rotations, newton=False)
        full = solvability(*_structure_and_wrench(model, sets, positions, rotations)).full & ~both.degenerate
        decided = rows.code != kernel.CODE_DEFER
        assert not (decided & ~full).any() and decided.sum() > 0.99 * full.sum() and rows.scale == model.force_max
        newton = decided & (rows.code != 3) & (closed.code == 3)  # feasible only by the Newton solve
        codes.append((rows.code, newton.sum(), both.code))
    (stiff, newton_stiff, _), (soft, newton_soft, soft_classes), _ = codes
    assert newton_stiff > 20 and newton_soft > 20 and (stiff == 3).sum() > 500 and (stiff == 0).sum() > 150
    assert (soft == kernel.CODE_EIGENVALUES).sum() > 50 and (soft == 0).sum() > 50
    assert (soft_classes[soft == kernel.CODE_EIGENVALUES] == 2).sum() > 50  # unstable, by the eigenvalues


CHECK = ["check", "--robot", str(ROBOT_FILE), "--cables", "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8", "--json"]


def _check_in_child(choice: str, position: str) -> subprocess.CompletedProcess:
    """``cdpr-reconfig check --json`` at ``position`` in a child with CDPR_RECONFIG_KERNEL=choice."""
    return subprocess.run(
        [sys.executable, "-m", "cdpr_reconfig_ros.cli", *CHECK, "--position", position],
        env={**os.environ, kernel.ENV: choice},
        capture_output=True,
        text=True,
        check=False,
    )


@pytest.mark.parametrize("position", ["1.35,2,1.83", "4.6,0.4,3.2"])
def test_check_command_gives_the_same_answer_without_the_kernel(position):
    """The user's command on the numpy path (a machine without the kernel, or the switch) answers
    as with it: the same classification and ranks, tensions and eigenvalues to round-off."""
    answers = {choice: _check_in_child(choice, position) for choice in ("auto", "numpy")}
    assert all(a.returncode == 0 for a in answers.values()), [a.stderr for a in answers.values()]
    auto, numpy_only = (json.loads(answers[c].stdout) for c in ("auto", "numpy"))
    for key in ("classification", "rank", "rank_extended", "solvable", "tensions_feasible", "reason"):
        assert auto[key] == numpy_only[key], key
    np.testing.assert_allclose(auto["tensions"], numpy_only["tensions"], rtol=1e-9)
    if auto["eigenvalues"] is not None:
        np.testing.assert_allclose(auto["eigenvalues"], numpy_only["eigenvalues"], rtol=1e-9, atol=1e-6)


def test_kernel_switch_and_fallback(monkeypatch):
    """CDPR_RECONFIG_KERNEL: an unknown value is an error naming the variable (the CLI prints it,
    exit code 2, no traceback); a library of another source version (or none) is not loaded:
    numpy, unless "compiled" asks for the kernel, which then fails with what to do; an install
    without the C source loads none; "numpy" never loads it."""
    bad = _check_in_child("fortran", "1.35,2,1.83")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert f"error: {kernel.ENV}: expected one of auto, compiled, numpy, got 'fortran'" in bad.stderr
    library_path = kernel.library_path
    monkeypatch.setattr(kernel, "library_path", lambda: kernel.SOURCE.with_name("criterion_kernel-stale.so"))
    kernel.library.cache_clear()
    try:
        monkeypatch.setenv(kernel.ENV, "auto")
        assert kernel.library() is None
        kernel.library.cache_clear()
        monkeypatch.setenv(kernel.ENV, "compiled")
        with pytest.raises(InputError, match=f"{kernel.ENV}: compiled, but the kernel cannot be loaded.*run make venv"):
            kernel.library()
        kernel.library.cache_clear()
        monkeypatch.setenv(kernel.ENV, "auto")
        monkeypatch.setattr(kernel, "SOURCE", kernel.SOURCE.with_name("no_such_kernel.c"))  # installed without it
        monkeypatch.setattr(kernel, "library_path", library_path)
        assert kernel.library() is None
        kernel.library.cache_clear()
        monkeypatch.setattr(kernel, "library_path", lambda: pytest.fail("numpy: no library looked for"))
        monkeypatch.setenv(kernel.ENV, "numpy")
        assert kernel.library() is None
    finally:
        kernel.library.cache_clear()


@pytest.mark.parametrize("offset", [-1e-4, -1e-8, 1e-8, 1e-4])
def test_kernel_equals_numpy_at_the_tension_limit(offset):
    """The closed form's smallest tension placed just inside or outside f_min (by 1e-4 N, and
    by 1e-8 N: within the 1e-9 * scale tolerance): the kernel and numpy take the same branch
    (the closed form, or the Newton solve that lifts the cable to f_min) with the same tensions."""
    if kernel.library() is None:
        pytest.skip("no compiled kernel") if os.environ.get(kernel.ENV) == "numpy" else pytest.fail("run make venv")
    robot = reference_robot()
    fixed = dataclasses.replace(robot.criterion, reference_tension=robot.reference_tension)  # f_ref kept
    robot = dataclasses.replace(robot, criterion=fixed)
    positions = np.random.default_rng(27).normal(R_INIT, 0.2, (20, 3))
    a, b = anchor_arrays(robot, C_INIT)
    mask = np.ones((len(positions), len(C_INIT)), bool)
    closed = criterion._evaluate_numpy(robot, a, b, mask, positions, np.eye(3), "closed-form")
    assert closed.tensions_feasible.all()
    for i in range(len(positions)):
        model = dataclasses.replace(robot, force_min=float(closed.tensions[i].min()) - offset)
        args = (a, b, mask[i : i + 1], positions[i : i + 1], np.eye(3))
        both, numpy_only = evaluate(model, *args), criterion._evaluate_numpy(model, *args, "nearest-feasible")
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(both, name), getattr(numpy_only, name), err_msg=name)
        np.testing.assert_allclose(both.tensions, numpy_only.tensions, rtol=0, atol=1e-9)
        moved = np.abs(numpy_only.tensions - closed.tensions[i]).max()
        assert (moved > 1e-6) == (offset < -1e-6 and bool(numpy_only.tensions_feasible[0]))


def _same_numbers(a, b, path=""):
    """Assert two plan dicts equal, floats within 1e-12 relative (round-off), planning time aside."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for key in a.keys() - {"planning_time_s"}:
            _same_numbers(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same_numbers(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-9) or (np.isnan(a) and np.isnan(b)), path
    else:
        assert a == b, path


@pytest.mark.parametrize("auto_pose", [False, True])
def test_experiment_1_plans_alike_on_both_paths(monkeypatch, auto_pose):
    """Experiment 1 (no exact ties of margins), paper poses and --auto-pose: the kernel and the
    numpy path give the same steps, configurations, classes and evaluation counts, every number
    within round-off, the weakest tension margin 144.434 N at the paper's poses."""
    if kernel.library() is None:
        pytest.skip("no compiled kernel") if os.environ.get(kernel.ENV) == "numpy" else pytest.fail("run make venv")
    robot = reference_robot()
    sc = load_scenario(robot, ROBOT_FILE.with_name("scenarios.yaml"), "experiment_1")

    def planned():
        return plan(robot, sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables, auto_pose).to_dict()

    compiled = planned()
    monkeypatch.setattr(kernel, "library", lambda: None)
    numpy_only = planned()
    _same_numbers(compiled, numpy_only)
    assert compiled["success"] and compiled["states_explored"] == (8279 if auto_pose else 423)
    if not auto_pose:
        assert compiled["bottleneck"] == pytest.approx(144.434, abs=5e-4)
