"""Every check that guards safety fails a test here when it is removed or weakened (issue 21, no ROS).

Library modules tested as libraries, through their public entry points: the criterion's tension
limits and equilibrium, the measured state's observability, residual, tension limits
(:func:`current_state.assess`), the request's order of refusals (:func:`request.answer`), the
simulation's refusals (:class:`winch_sim.WinchSimulation`) and the execution's check of a move's
path (:class:`execution.Cell`). Each test names the check it guards.
"""

import dataclasses
import math
import re

import numpy as np
import pytest
from execution_cases import DT, FAST, detach_plan, new_cell, run
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, UNSTABLE_MIDDLE, reference_dict, variant

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell.execution import DONE, HOLDING, REFUSED, Cell
from cdpr_reconfig_ros.cell.plant import UNSTABLE, CableSet, Load, gradient_hessian, solve_equilibrium, unstretched_for
from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK, WINCH_JAM, WinchSimulation
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.operation.current_state import FORCE_TOLERANCE, MeasuredState, assess
from cdpr_reconfig_ros.operation.request import Request, answer
from cdpr_reconfig_ros.planning.plans import MOVE, START, PlanStep
from cdpr_reconfig_ros.stability.criterion import check, evaluate_poses
from cdpr_reconfig_ros.stability.forward_kinematics import estimate_pose
from cdpr_reconfig_ros.vocabulary import ErrorCode


def structure_and_wrench(robot, cables, position):
    """A^T (6, m) and the gravity wrench w (6,) at an unrotated pose, computed here from the anchors."""
    a, b = cfg.anchor_arrays(robot, cables)
    u = a - (np.asarray(position) + b)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    weight = robot.gravity_wrench()
    return np.vstack([u.T, np.cross(b, u).T]), np.concatenate([weight, np.cross(robot.center_of_mass, weight)])


def with_limits(robot, **limits):
    """The reference robot with other tension limits [N] (f_ref halfway between them)."""
    low, high = limits.get("force_min", robot.force_min), limits.get("force_max", robot.force_max)
    return variant(cables=limits, criterion={"reference_tension": (low + high) / 2})


# -- the criterion: tension limits and equilibrium -------------------------------------------------
@pytest.mark.parametrize(
    "cables, reference_tension",
    [(C_INIT, None), (C_FIN, None), (C_INIT, 1400.0)],
    ids=["C_init", "C_fin", "C_init with f_ref 1400 N"],
)
def test_minimal_stable_poses_have_balancing_tensions_within_the_limits(robot, cables, reference_tension):
    """Guards the force distribution's limits and equilibrium tolerance: wherever the criterion
    says minimal-stable, its tensions lie in [f_min, f_max] and balance the weight (with f_ref
    1400 N the closed form often exceeds f_max while above f_min)."""
    if reference_tension is not None:
        robot = variant(criterion={"reference_tension": reference_tension})
    rng = np.random.default_rng(21)
    points = rng.uniform(robot.bounds_min + 0.2, robot.bounds_max - 0.2, (300, 3))
    batch = evaluate_poses(robot, cables, points)
    held = np.flatnonzero(batch.minimal_stable)
    assert 20 < len(held) < len(points)  # both kinds of pose are in the sample
    for i in held:
        f = batch.tensions[i]
        assert robot.force_min - 1e-6 <= f.min() and f.max() <= robot.force_max + 1e-6, (points[i], f)
        at, w = structure_and_wrench(robot, cables, points[i])
        np.testing.assert_allclose(at @ f + w, 0.0, atol=1e-6 * robot.force_max)


@pytest.mark.parametrize(
    "limits",
    [
        {"force_max": 20.0 * 9.81 / 8 * 0.99},  # below the weight shared by 8 cables: no cable may hold it
        {"force_min": 1590.0},  # all tensions in [1590, 1600] N: no such set balances the weight
    ],
    ids=["f_max", "f_min"],
)
def test_tension_limits_make_a_held_pose_infeasible(robot, limits):
    """Guards both tension limits of the criterion: C_init at r_init is stable with the reference
    limits and infeasible once one limit excludes every balancing tension distribution."""
    strict = with_limits(robot, **limits)
    assert strict.mass == 20.0
    res = check(strict, C_INIT, R_INIT)
    assert res.solvable and not res.tensions_feasible and res.classification == "infeasible", res
    assert "balance the wrench" in res.reason


def nearly_balanced_pendulum():
    """The reference robot with platform anchor 9 one millimetre below the centre of mass."""
    anchors = dict(reference_dict()["platform"]["anchors"])
    anchors[9] = [0.0, 0.0, -0.001]
    return variant(platform={"anchors": anchors})


def test_a_slightly_negative_eigenvalue_is_unstable_in_the_criterion_and_the_plant():
    """Guards the zero tolerance of the eigenvalues (1e-9 of the largest) in the criterion and in
    the plant: a platform balanced on a cable 1 mm below its centre of mass tips with stiffness
    -m g d = -0.196 N m/rad, 1.4e-7 of the axial stiffness; a tolerance 1000 times looser calls
    it zero (labile)."""
    robot = nearly_balanced_pendulum()
    res = check(robot, ((10, 9),), (0.0, 2.0, 1.83))
    assert res.classification == "unstable" and not res.minimal_stable, res
    assert res.eigenvalues[0] == pytest.approx(-robot.mass * 9.81 * 0.001, rel=1e-3)
    a, b = np.array([[2.0, 1.5, 3.0]]), np.array([[0.0, 0.0, -0.001]])
    length = 1.0 * (1 + robot.mass * 9.81 / robot.axial_stiffness)  # stretched by the weight
    eq = solve_equilibrium(
        CableSet(a, b, np.array([1.0]), robot.axial_stiffness),
        Load(robot.gravity_wrench(), robot.center_of_mass),
        a[0] - b[0] - [0.0, 0.0, length],  # upright: zero gradient, tilting lowers the centre of mass
        np.eye(3),
        (robot.bounds_min - 1.0, robot.bounds_max + 1.0),
    )
    assert eq.status == UNSTABLE and not eq.held and eq.eigenvalues[0] < 0, eq.status


def test_the_criterion_stiffness_with_a_short_cable_is_the_plant_hessian(robot):
    """Guards the stiffness of every present cable, however short: at (1.94, 3.46, 3.02) m cable
    12:7 of C_init is 0.887 m long; the criterion's K equals the plant's independent Hessian
    of the potential once K_O uses the plant's E A / l0."""
    position, cables = np.array([1.94, 3.46, 3.02]), C_INIT
    res = check(robot, cables, position)
    assert res.minimal_stable, res.reason
    a, b = cfg.anchor_arrays(robot, cables)
    lengths = np.linalg.norm(a - position - b, axis=1)
    assert lengths.min() < 0.9
    cs = CableSet(a, b, unstretched_for(lengths, res.tensions, robot.axial_stiffness), robot.axial_stiffness)
    load = Load(robot.gravity_wrench(), robot.center_of_mass)
    _, hess = gradient_hessian(cs, load, position, np.eye(3))
    at, _ = structure_and_wrench(robot, cables, position)
    dk = robot.axial_stiffness / cs.unstretched - robot.axial_stiffness / lengths
    expected = np.linalg.eigvalsh(hess - (at * dk) @ at.T)
    np.testing.assert_allclose(res.eigenvalues, expected, rtol=1e-6)


# -- the measured state (current_state.assess) -------------------------------------------------------
def measured(sim: WinchSimulation, drop=()) -> MeasuredState:
    """The attached winches' readings, without the cables in ``drop``."""
    rows = [r for r in sim.readings(DT) if r.connection is not None and r.connection not in drop]
    return MeasuredState(
        tuple(r.connection for r in rows), np.array([r.length for r in rows]), np.array([r.tension for r in rows])
    )


@pytest.fixture(scope="module")
def sim(robot):
    return WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT))


def assessed(robot, sim, state, **kwargs):
    return assess(robot, state, sim.equilibrium.position + [0.01, -0.01, 0.01], sim.equilibrium.rotation, **kwargs)


def test_the_simulated_state_is_minimal_stable_as_measured(robot, sim):
    result = assessed(robot, sim, measured(sim))
    assert result.minimal_stable, result.reason
    np.testing.assert_allclose(result.estimate.position, R_INIT, atol=1e-6)
    assert result.residual_force < 1e-6 and result.residual_moment < 1e-6
    assert result.eigenvalues[0] > 0


def test_too_few_cables_leave_the_pose_unobservable(robot, sim):
    """Guards the observability check: five measured lengths cannot fix six degrees of freedom."""
    state = measured(sim, drop=C_INIT[5:])
    result = assessed(robot, sim, state)
    assert not result.estimate.observable and result.estimate.rank == 5
    assert not result.minimal_stable and "not determined by the 5 measured cable lengths" in result.reason


def test_cables_meeting_at_one_platform_point_leave_the_orientation_unobservable(robot):
    """Guards the rank tolerance of the pose estimate: eight cables at one platform point fix its
    position only (rank 3; the three rotations about it are free, singular values ~1e-16)."""
    a = cfg.anchor_arrays(robot, C_INIT)[0]
    b = np.tile([0.1, 0.05, 0.02], (len(a), 1))
    r = np.asarray(R_INIT)
    est = estimate_pose(a, b, np.linalg.norm(a - r - b, axis=1), r + 0.01, np.eye(3))
    assert est.rank == 3 and not est.observable
    np.testing.assert_allclose(est.position + est.rotation @ b[0], r + b[0], atol=1e-6)


def test_the_pose_estimate_reports_its_residuals_and_iterations(robot):
    """Residuals are measured minus modelled lengths (one cable measured 1 mm long shows a positive
    residual); a warm start at the truth converges in the first iteration, one 5 cm off in a few."""
    a, b = cfg.anchor_arrays(robot, C_INIT)
    r = np.asarray(R_INIT)
    lengths = np.linalg.norm(a - r - b, axis=1)
    exact = estimate_pose(a, b, lengths, r, np.eye(3))
    assert exact.converged and exact.iterations == 1 and exact.rms_residual < 1e-12
    off = estimate_pose(a, b, lengths, r + [0.05, -0.03, 0.02], np.eye(3))
    assert off.converged and 1 < off.iterations < 10
    np.testing.assert_allclose(off.position, r, atol=1e-9)
    longer = lengths.copy()
    longer[4] += 0.001
    noisy = estimate_pose(a, b, longer, r, np.eye(3))
    assert noisy.observable and 0.0 < noisy.residuals[4] < 0.001


@pytest.mark.parametrize("extra", [1.5 * FORCE_TOLERANCE, -1.5 * FORCE_TOLERANCE])
def test_tensions_that_do_not_balance_the_platform_are_refused(robot, sim, extra):
    """Guards the residual tolerance: one top cable measuring 3 N more or less than it carries."""
    state = measured(sim)
    top = state.cables.index((9, 5))
    state.tensions[top] += extra
    result = assessed(robot, sim, state)
    at, _ = structure_and_wrench(robot, [(9, 5)], result.estimate.position)
    assert result.residual_force == pytest.approx(abs(extra), rel=1e-6)  # |extra u|
    assert result.residual_moment == pytest.approx(abs(extra) * np.linalg.norm(at[3:, 0]), rel=1e-4)  # |extra b x u|
    assert not result.minimal_stable and "do not balance the platform" in result.reason
    worst = max(result.residual_force, result.residual_moment)
    assert assessed(robot, sim, state, force_tolerance=worst).minimal_stable  # the tolerance itself is allowed


def test_no_attached_cable_is_refused(robot, sim):
    warm = sim.equilibrium.position + [0.01, -0.01, 0.01]
    empty = MeasuredState((), np.zeros(0), np.zeros(0))
    result = assess(robot, empty, warm, sim.equilibrium.rotation)
    assert not result.minimal_stable and result.reason == "no cable is attached" and result.cables == ()
    np.testing.assert_array_equal(result.estimate.position, warm)
    assert result.estimate.rank == 0 and not result.estimate.observable
    assert result.residual_force == result.residual_moment == np.inf
    assert result.eigenvalues.shape == (6,) and np.isnan(result.eigenvalues).all()


def test_measured_tensions_beyond_either_limit_are_refused(robot, sim):
    """Guards the tension limits of the measured state: the same readings on a robot whose
    limits exclude the smallest (largest) measured tension."""
    state = measured(sim)
    low, high = float(state.tensions.min()), float(state.tensions.max())
    for limits, words in (({"force_min": low + 1.0}, "< f_min"), ({"force_max": high - 1.0}, "> f_max")):
        strict = with_limits(robot, **limits)
        result = assessed(strict, sim, state)
        assert not result.minimal_stable and words in result.reason, result.reason
    relaxed = with_limits(robot, force_min=low, force_max=high)  # the limits themselves are allowed
    assert assessed(relaxed, sim, state).minimal_stable


# -- the request: refusals in order (request.answer) -------------------------------------------------
def test_request_is_refused_when_the_state_or_the_goal_is_not_minimal_stable(robot, sim):
    """Guards the two stability refusals of a request before any planning."""
    good = assessed(robot, sim, measured(sim))
    to_fin = Request(C_FIN, R_FIN, (0.0, 0.0, 0.0, 1.0), 12, False)
    ok = answer(robot, to_fin, good, 12)
    assert ok.code == ErrorCode.NONE, ok.message
    unobservable = assessed(robot, sim, measured(sim, drop=C_INIT[5:]))
    refused = answer(robot, to_fin, unobservable, 12)
    assert refused.code == ErrorCode.STATE_NOT_STABLE and refused.plan is None and "not determined" in refused.message
    at_start = Request(C_FIN, R_INIT, (0.0, 0.0, 0.0, 1.0), 12, False)  # C_fin cannot hold the platform at r_init
    refused = answer(robot, at_start, good, 12)
    assert refused.code == ErrorCode.GOAL_NOT_STABLE and refused.plan is None and "goal pose" in refused.message
    too_many = answer(robot, to_fin, good, 11)  # max_cables 12 but only 11 winches
    assert too_many.code == ErrorCode.INVALID_REQUEST and "max_cables" in too_many.message


# -- the simulation's refusals (winch_sim) -----------------------------------------------------------
def test_the_simulation_refuses_to_start_in_a_state_that_is_not_minimal_stable(robot):
    with pytest.raises(InputError, match="initial_configuration.*not minimal-stable"):
        WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_FIN))
    with pytest.raises(InputError, match="initial_configuration.*only 7 winches"):
        WinchSimulation.start(robot, 7, C_INIT, Pose.of(R_INIT))


@pytest.mark.parametrize(
    "winch_id, fault, words",
    [(13, CABLE_BREAK, "no winch 13"), (1, "melt", "unknown fault"), (12, CABLE_BREAK, "no attached cable")],
)
def test_bad_faults_are_refused_and_change_nothing(robot, winch_id, fault, words):
    sim = WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT))
    before = sim.readings(DT)
    with pytest.raises(InputError, match=words):
        sim.inject(winch_id, fault)
    assert sim.readings(DT) == before


# -- the execution: a move whose path leaves the workspace (execution.Cell) -------------------------
def test_a_move_through_an_unstable_middle_is_refused_before_it_starts(robot):
    """Guards the execution's criterion check along a move: both ends are held, the path is not."""
    start, end = UNSTABLE_MIDDLE["translation"]
    cell = Cell(WinchSimulation.start(robot, 12, C_INIT, start), new_cell(robot).settings, DT)
    first, last = (check(robot, C_INIT, p.position, p.orientation) for p in (start, end))
    steps = [
        PlanStep(START, None, start, cfg.canonical(C_INIT), first.tensions, first.classification, 0.0, 0.0),
        PlanStep(MOVE, None, end, cfg.canonical(C_INIT), last.tensions, last.classification, 0.0, 0.0),
    ]
    before = cell.sim.equilibrium.position.copy()
    ex = cell.execute(steps)
    run(cell)
    assert ex.state == REFUSED and ex.message.endswith("state: the library's criterion fails along its path"), (
        ex.message
    )
    assert ex.completed == 1 and ex.state != DONE
    np.testing.assert_allclose(cell.sim.equilibrium.position, before, atol=1e-9)
    assert cell.sim.equilibrium.held


# -- the execution's limits before and during each step, one limit at a time ----------------------
LOOSE_POSE = {"max_pose_error": 10.0, "max_orientation_error": 10.0}  # m, rad: never trips
LOOSE_TENSION = {"tension_tolerance": 1000.0}  # x f_max: never trips


def jammed_run(robot, plan, settings, during: bool, cable=(9, 5)):
    """Experiment 1 with the winch of ``cable`` jammed before the move or 10 ticks into it."""
    cell = new_cell(robot, dataclasses.replace(FAST, **settings))

    def jam():
        cell.inject(cell.sim.winch_of(cable).winch_id, WINCH_JAM)

    if not during:
        jam()
    ex = cell.execute(plan.steps)
    move = next(i for i, s in enumerate(plan.steps) if s.action == MOVE)
    while during and (ex.index < move or ex.tick_in_step < 10):
        cell.tick()
    if during:
        jam()
    run(cell)
    assert ex.index == move and cell.sim.equilibrium.held, ex.message
    return ex


@pytest.mark.parametrize("cable, limit", [((9, 5), "f_max"), ((5, 3), "f_min")])
def test_a_tension_beyond_a_limit_during_a_move_makes_the_cell_hold(robot, experiment_1, cable, limit):
    """Guards both tension limits checked at every tick (pose limits out of the way): a jammed top
    cable overloads another, a jammed lower one goes slack."""
    ex = jammed_run(robot, experiment_1, LOOSE_POSE, during=True, cable=cable)
    assert ex.state == HOLDING and f"beyond {limit}" in ex.message, ex.message


def test_a_pose_error_during_a_move_makes_the_cell_hold(robot, experiment_1):
    """Guards the pose-error limit checked at every tick (tension limits out of the way)."""
    ex = jammed_run(robot, experiment_1, LOOSE_TENSION, during=True)
    found = re.search(r"platform (\d+\.\d+) mm / (\d+\.\d+) deg from the planned pose$", ex.message)
    assert ex.state == HOLDING and found, ex.message
    status = ex.status()  # the errors at the tick that tripped, as reported
    assert float(found[1]) == pytest.approx(status.position_error * 1000, abs=0.006)
    assert float(found[2]) == pytest.approx(math.degrees(status.orientation_error), abs=0.0006)
    assert status.position_error > FAST.max_pose_error or status.orientation_error > FAST.max_orientation_error


def test_a_step_whose_end_state_settles_off_the_planned_pose_is_refused(robot, experiment_1):
    """Guards the pose-error check of the state after a step, solved before it starts."""
    ex = jammed_run(robot, experiment_1, LOOSE_TENSION, during=False)
    assert ex.state == REFUSED and "would settle" in ex.message, ex.message


def test_a_step_after_which_the_plant_loses_the_platform_is_refused(robot, experiment_1):
    """Guards the plant's held check of the state after a step: the upper cables detached one by
    one, every other limit out of the way, until the platform would fall."""
    attaches = [i for i, s in enumerate(experiment_1.steps) if s.action != "attach"][1]
    start = experiment_1.steps[:attaches]
    steps = detach_plan(robot, start, [c for c in start[-1].configuration if c[0] in range(9, 17)])
    cell = new_cell(robot, dataclasses.replace(FAST, **LOOSE_POSE, **LOOSE_TENSION))
    ex = cell.execute(steps)
    run(cell)
    assert ex.state == REFUSED and "is not held: platform lost" in ex.message, ex.message
    assert cell.sim.equilibrium.held and cfg.as_set(cell.sim.configuration()) == cfg.as_set(
        steps[ex.completed - 1].configuration
    )
