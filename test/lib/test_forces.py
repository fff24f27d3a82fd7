"""Force distributions (Sec. 3.3) cross-checked against scipy's LP on random cable sets."""

import numpy as np
import pytest
from physics_cases import C_INIT
from scipy.optimize import linprog

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.kinematics import cable_geometry, external_wrench
from cdpr_reconfig_ros.stability.criterion import evaluate_configurations, evaluate_poses


def _lp_feasible(robot, cables, position):
    """Independent feasibility: is there f in [f_min, f_max] with A^T f + w = 0 (unreduced)?"""
    geo = cable_geometry(*anchor_arrays(robot, cables), np.asarray(position)[None], np.eye(3))
    at = geo.structure_matrix[0]
    w = external_wrench(robot.gravity_wrench(), np.eye(3), robot.center_of_mass)[0]
    res = linprog(
        np.zeros(len(cables)),
        A_eq=at,
        b_eq=-w,
        bounds=[(robot.force_min, robot.force_max)] * len(cables),
        method="highs",
    )
    return res.status == 0, at, w


def _random_sets(robot, rng, count, sizes):
    cables = [(a, b) for a in robot.frame_ids for b in robot.platform_ids]
    out = []
    while len(out) < count:
        m = int(rng.choice(sizes))
        pick = rng.choice(len(cables), size=m, replace=False)
        chosen = [cables[i] for i in pick]
        if len({a for a, _ in chosen}) == m:
            out.append(tuple(chosen))
    return out


def test_nearest_feasible_never_misses_an_lp_solution(robot):
    rng = np.random.default_rng(11)
    sets = _random_sets(robot, rng, 1000, sizes=[6, 7, 8, 9, 10, 12])
    positions = rng.uniform([0.6, 0.6, 0.4], [4.8, 3.4, 3.2], (len(sets), 3))
    lp_feasible = closed_ok = ours_ok = 0
    for cables, pos in zip(sets, positions, strict=False):
        ours = evaluate_configurations(robot, [cables], pos)
        closed = evaluate_configurations(robot, [cables], pos, method="closed-form")
        feasible, at, w = _lp_feasible(robot, cables, pos)
        lp_feasible += feasible
        ours_ok += bool(ours.tensions_feasible[0])
        closed_ok += bool(closed.tensions_feasible[0])
        assert bool(ours.tensions_feasible[0]) == feasible, (cables, pos)
        if feasible:
            f = ours.tensions[0]
            assert np.all(f >= robot.force_min - 1e-6) and np.all(f <= robot.force_max + 1e-6)
            np.testing.assert_allclose(at @ f + w, 0.0, atol=1e-6)
        if closed.tensions_feasible[0]:  # where the closed form is feasible, both methods agree
            np.testing.assert_allclose(ours.tensions[0], closed.tensions[0], rtol=1e-9, atol=1e-9)
    print(f"LP feasible {lp_feasible}, nearest-feasible {ours_ok}, closed form {closed_ok} of {len(sets)}")
    assert lp_feasible >= 60  # the sample has real content on both sides
    assert closed_ok < ours_ok  # the closed form misses feasible tensions that the default finds


def test_nearest_feasible_is_the_nearest(robot):
    """KKT check: no feasible direction inside the limits brings f closer to f_ref."""
    rng = np.random.default_rng(5)
    sets = _random_sets(robot, rng, 60, sizes=[8, 10, 12])
    for cables in sets:
        pos = rng.uniform([1.0, 1.0, 0.8], [4.4, 3.0, 2.8])
        ev = evaluate_configurations(robot, [cables], pos)
        if not ev.tensions_feasible[0]:
            continue
        f = ev.tensions[0]
        geo = cable_geometry(*anchor_arrays(robot, cables), pos[None], np.eye(3))
        at = geo.structure_matrix[0]
        null = np.linalg.svd(at)[2][np.linalg.matrix_rank(at) :]  # directions keeping equilibrium
        for _ in range(20):
            d = null.T @ rng.normal(size=null.shape[0]) * 1e-3
            g = f + d
            if np.all(g >= robot.force_min) and np.all(g <= robot.force_max):
                ref = robot.reference_tension
                assert np.sum((g - ref) ** 2) >= np.sum((f - ref) ** 2) - 1e-6


def test_batch_infeasibility_needs_no_lp_fallback(robot):
    """Infeasible poses are proven by Farkas certificates in the vectorised solver."""
    rng = np.random.default_rng(2)
    pts = rng.uniform([0.2, 0.2, 0.2], [5.2, 3.8, 3.4], (3000, 3))
    ev = evaluate_poses(robot, C_INIT, pts)
    assert 0 < ev.tensions_feasible.sum() < len(pts)
    assert ev.lp_fallbacks <= 3


def _systems(robot, rng, count):
    """Random cable sets at random poses as forces.distribute takes them: A^T, w, limits, f_ref."""
    from cdpr_reconfig_ros.stability.criterion import pad_configurations
    from cdpr_reconfig_ros.stability.solvability import solvability

    sets = _random_sets(robot, rng, count, sizes=[7, 8, 10, 12])
    frame, platform, mask = pad_configurations(robot, sets)
    pos = rng.uniform([0.6, 0.6, 0.4], [4.8, 3.4, 3.2], (count, 3))
    geo = cable_geometry(frame, platform, pos, np.eye(3), mask)
    w = external_wrench(robot.gravity_wrench(), np.broadcast_to(np.eye(3), (count, 3, 3)), robot.center_of_mass)
    at, present = geo.structure_matrix, geo.mask.astype(float)
    limits = (robot.force_min * present, robot.force_max * present, robot.reference_tension * present)
    return at, w, solvability(at, w), limits


def test_systems_the_newton_solve_leaves_undecided_go_to_the_lp_and_are_counted(robot, monkeypatch):
    """With no Newton iteration every system the closed form and the Farkas test leave open is
    handed to the LP: it finds balancing tensions within the limits exactly where the Newton solve
    does, and the fallback count is the number of LP calls."""
    from cdpr_reconfig_ros.stability import forces

    at, w, solv, (lower, upper, f_ref) = _systems(robot, np.random.default_rng(4), 300)
    newton = forces.distribute(at, w, solv, lower, upper, f_ref)
    calls = []
    lp = forces._lp_nearest
    monkeypatch.setattr(forces, "_lp_nearest", lambda *args: calls.append(1) or lp(*args))
    monkeypatch.setattr(forces, "MAX_NEWTON_ITERATIONS", 0)
    fallback = forces.distribute(at, w, solv, lower, upper, f_ref)
    assert fallback.lp_fallbacks == len(calls) > 20 and newton.lp_fallbacks < len(calls)
    np.testing.assert_array_equal(fallback.feasible, newton.feasible)
    ok = fallback.feasible
    f = fallback.tensions[ok]
    assert np.all(f >= lower[ok] - 1e-6) and np.all(f <= upper[ok] + 1e-6)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", at[ok], f) + w[ok], 0.0, atol=1e-6)


def test_the_line_search_takes_the_full_step_or_the_largest_halving_that_passes_armijo():
    """On A^T = I (6 free cables, wide limits, f_ref = 0) from mu = 0 the dual is the quadratic
    q(mu) = mu.w - |mu|^2 / 2, so along step = lam w it is q(t) = s t (1 - t / t0) with slope
    s = lam |w|^2 and t0 = 2 / lam, and the gradient after the full step is (1 - lam) w. Armijo
    (q(t) >= 1e-4 t s) holds for t <= t0 (1 - 1e-4)."""
    from cdpr_reconfig_ros.stability import forces

    w = np.array([[3.0, -4.0, 12.0, 1.0, -2.0, 2.0], [0.03, -0.04, 0.0, 0.0, 0.02, 0.07]])
    cases = [  # (w, lam, t expected)
        (w[0], 2 / (1 + 5e-5), 0.5),  # t0 just above 1: the full step fails Armijo by 5e-5 s
        (w[0], 4 / (1 + 5e-5), 0.25),  # t0 just above 0.5: 0.5 fails Armijo, 0.25 passes
        (w[1], 2.2, 0.5),  # fails Armijo, and the residual grows to 1.2 |g|: not full
        (w[0], -1.0, 0.0),  # a descent direction: no step passes
        (w[0], 1.0, 1.0),  # the Newton step: full
        (w[1], 1.6, 1.0),  # fails no test: q(1) = 0.2 s
    ]
    n = len(cases)
    at = np.broadcast_to(np.eye(6), (n, 6, 6)).copy()
    big = np.full((n, 6), 1e6)
    g = np.array([c[0] for c in cases])
    step = np.array([c[1] for c in cases])[:, None] * g
    t = forces._line_search((at, g, -big, big, np.zeros((n, 6))), np.zeros((n, 6)), step, np.zeros(n), g)
    np.testing.assert_array_equal(t, [c[2] for c in cases])


def _is_certificate(at, w, lo, hi, mu, scale):
    """min over the box of mu^T (A^T f + w) > 0 (with the solver's 1e-11 scale |mu| margin)."""
    s = np.einsum("nk,nkm->nm", mu, at)
    low = np.einsum("nk,nk->n", mu, w) + np.minimum(lo * s, hi * s).sum(axis=1)
    return low > 1e-11 * scale * np.linalg.norm(mu, axis=1)


def test_one_newton_iteration_certifies_exactly_the_systems_its_point_or_its_step_proves_infeasible(robot, monkeypatch):
    """From the closed form's y, one iteration reports -1 for a system exactly when y or the first
    Newton step from it is a Farkas certificate (both tests count), and each is infeasible (LP)."""
    from cdpr_reconfig_ros.stability import forces

    at, w, solv, (lo, hi, f_ref) = _systems(robot, np.random.default_rng(4), 200)
    scale = max(float(hi.max()), float(np.linalg.norm(w, axis=1).max()), 1.0)
    w_r = solv.project(w)
    f_cf, y = forces.closed_form(at, w_r, solv, f_ref)
    todo = np.flatnonzero(solv.solvable & ~forces._within(f_cf, lo, hi, scale))
    at, w_r, lo, hi, f_ref, y = (x[todo] for x in (at, w_r, lo, hi, f_ref, y))
    monkeypatch.setattr(forces, "MAX_NEWTON_ITERATIONS", 1)
    _, status = forces._dual_newton(at, w_r, lo, hi, f_ref, scale, y)
    z, _, g, _ = (x[:, 0] for x in forces._dual_point((at, w_r, lo, hi, f_ref), y[:, None, :]))
    step = forces._newton_step((at, w_r, lo, hi, f_ref), z, g, scale)
    by_point = _is_certificate(at, w_r, lo, hi, y, scale)
    by_step = _is_certificate(at, w_r, lo, hi, step, scale)
    assert (by_point & ~by_step).sum() > 10 and (by_step & ~by_point).sum() > 10  # each test matters
    np.testing.assert_array_equal(status == -1, by_point | by_step)
    assert set(np.unique(status)) <= {-1, 0, 1}
    for k in np.flatnonzero(status == -1)[::5]:
        res = linprog(
            np.zeros(at.shape[2]), A_eq=at[k], b_eq=-w_r[k], bounds=list(zip(lo[k], hi[k], strict=True)), method="highs"
        )
        assert res.status == 2, k  # infeasible


@pytest.mark.parametrize(
    "size, d, certified",
    [(1.0, 1e-6, True), (1.0, -1e-6, False), (1000.0, 1e-3, True), (1000.0, 1e-9, False)],
)
def test_a_farkas_certificate_certifies_at_every_scale_of_mu_and_only_beyond_round_off(size, d, certified):
    """A^T = I, limits [0, size] N, w = -(size + d) e_0: cable 0 would need size + d N. mu = -c e_0
    gives min over the box of mu^T (A^T f + w) = c d at every scale c (the test is homogeneous in
    mu): a certificate for d > 0 beyond the round-off of the system's scale (1e-11 size), none for
    d < 0 (feasible) or d = 1e-12 size (within _within's 1e-9 size tolerance)."""
    from cdpr_reconfig_ros.stability import forces

    c = 10.0 ** np.arange(-6, 7)
    n = len(c)
    at = np.broadcast_to(np.eye(6), (n, 6, 6)).copy()
    lo, hi = np.zeros((n, 6)), np.full((n, 6), size)
    mu, w = np.zeros((n, 6)), np.zeros((n, 6))
    mu[:, 0], w[:, 0] = -c, -(size + d)
    np.testing.assert_array_equal(forces._certifies((at, w, lo, hi, None), mu, size + d), np.full(n, certified))


def test_an_unknown_force_method_is_refused_by_name(robot):
    from cdpr_reconfig_ros.stability import forces

    at, w, solv, (lower, upper, f_ref) = _systems(robot, np.random.default_rng(1), 3)
    with pytest.raises(ValueError, match="unknown force method 'simplex'"):
        forces.distribute(at, w, solv, lower, upper, f_ref, method="simplex")
