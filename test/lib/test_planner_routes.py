"""The planner's routes against independent computations (issue 21, no ROS): the options it tries
and their failure reasons worded from the criterion, the sequence search and the path check
called directly; the branch and bound against the best of all options; the path split at the
midpoint with its depth limit; the request checks and the plan's fields and counts."""

import dataclasses
import time

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.budget import Budget
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.motion import check_path, path_samples
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.planning.plans import MOVE
from cdpr_reconfig_ros.planning.routes import Route
from cdpr_reconfig_ros.planning.search import Planner
from cdpr_reconfig_ros.planning.sequence import StateEvaluator, search
from cdpr_reconfig_ros.planning.transition import transition_candidates
from cdpr_reconfig_ros.stability.criterion import check, evaluate_poses

SPACING = 0.01  # the robot file's planner.path_spacing
# Two 8-cable sets minimal-stable at their own pose, 0.66 m apart, where no set works along the
# whole straight path (found by a random search): depth 0 fails, 1 splits once, 2 twice.
CA = ((3, 3), (4, 1), (8, 2), (11, 6), (12, 4), (13, 5), (15, 7), (16, 8))
CB = ((1, 3), (3, 4), (6, 8), (7, 6), (11, 5), (12, 7), (18, 2), (19, 1))
YA, YB = Pose.of((3.49, 2.664, 1.303)), Pose.of((3.142, 2.201, 0.851))


def roomy() -> Budget:
    """A budget no test here reaches (the robot file's 8 s can pass on a loaded machine)."""
    return Budget(600.0, 10**7)


def with_depth(robot, depth):
    return dataclasses.replace(robot, planner=dataclasses.replace(robot.planner, max_transition_depth=depth))


def options(robot, ca, cb, m_max):
    """(label, set) in the planner's order: C_fin, C_init, the Eq. (26) candidates; repeats dropped."""
    tra = transition_candidates(robot, ca, cb, m_max, robot.planner.seed, robot.planner.max_transition_candidates)
    out = [("final configuration", cfg.canonical(cb)), ("initial configuration", cfg.canonical(ca))]
    out += [(f"transition configuration {i + 1}/{len(tra)} (Eq. 26)", t) for i, t in enumerate(tra)]
    seen, unique = set(), []
    for label, moving in out:
        if frozenset(moving) not in seen:
            seen.add(frozenset(moving))
            unique.append((label, moving))
    return unique


_WHY: dict = {}


def why_not(robot, ca, ya, moving, cb, yb, m_max, objective):
    """(route score, None) or (None, reason) of moving in ``moving``, without the planner (cached:
    the searches that fail are the slow part of this file)."""
    key = (ca, ya, tuple(moving), cb, yb, m_max, objective)
    if key not in _WHY:
        _WHY[key] = _why_not(robot, ca, ya, moving, cb, yb, m_max, objective)
    return _WHY[key]


def _why_not(robot, ca, ya, moving, cb, yb, m_max, objective):
    best = objective != "any"
    if len(moving) > m_max:
        return None, f"{len(moving)} cables exceed max_cables={m_max}"
    path = check_path(robot, cfg.canonical(moving), ya, yb, SPACING, objective)
    if not path.ok:
        x, y, z = path.first_failure.position
        return None, f"not minimal-stable along the move, first at ({x:.3f}, {y:.3f}, {z:.3f}) m"
    first = search(StateEvaluator(robot, ya, objective), ca, moving, m_max, True, best)
    if not first.found:
        return None, f"at the initial pose: {first.blocked}"
    second = search(StateEvaluator(robot, yb, objective), moving, cb, m_max, True, best)
    if not second.found:
        return None, f"at the final pose: {second.blocked}"
    return min(first.bottleneck, path.bottleneck, second.bottleneck), None


def moves(result):
    return [s for s in result.steps if s.action == MOVE]


def assert_holds(robot, result):
    """Every step's set minimal-stable at its pose, every move along its path (sampled at 2 mm)."""
    previous = None
    for step in result.steps:
        assert check(robot, step.configuration, step.pose.position, step.pose.orientation).minimal_stable
        if step.action == MOVE:
            p0, p1 = np.asarray(previous.pose.position), np.asarray(step.pose.position)
            s = np.linspace(0.0, 1.0, int(np.ceil(np.linalg.norm(p1 - p0) / 0.002)) + 2)
            poses = p0 + s[:, None] * (p1 - p0)
            quats = np.tile(step.pose.orientation, (len(s), 1))
            assert evaluate_poses(robot, step.configuration, poses, quats).minimal_stable.all()
            assert set(step.configuration) == set(previous.configuration)
        previous = step


# -- the request and the plan's fields -------------------------------------------------------------
@pytest.mark.parametrize("bad", [True, -1, 2.5, "3", 1.0])
def test_bad_max_cables_are_refused_by_name(robot, bad):
    with pytest.raises(InputError) as err:
        plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), bad)
    assert err.value.field == "max_cables"
    assert err.value.message == f"must be an integer >= 1, got {bad!r}"


def test_one_cable_is_a_valid_max_cables(robot):
    result = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), 1)
    assert not result.success and result.max_cables == 1
    assert result.message == "the initial configuration has 8 cables, more than max_cables=1"


def test_an_unknown_objective_is_refused_by_name(robot):
    with pytest.raises(InputError) as err:
        plan(robot, C_INIT, C_INIT, Pose.of(R_INIT), Pose.of(R_INIT), objective="best")
    assert err.value.field == "objective"
    assert err.value.message == "must be one of any, tension-margin, eigenvalue-margin, got 'best'"


@pytest.mark.parametrize("field", ["initial", "final"])
def test_bad_configurations_and_poses_are_refused_by_field(robot, field):
    cables = {"initial": C_INIT, "final": C_FIN}
    poses = {"initial_pose": Pose.of(R_INIT), "final_pose": Pose.of(R_FIN)}
    with pytest.raises(InputError) as err:
        plan(robot, **{**cables, field: ((1, 1), (99, 2))}, **poses)
    assert err.value.field == field
    with pytest.raises(InputError) as err:
        plan(robot, **cables, **{**poses, f"{field}_pose": Pose.of((1.0, 2.0, -1.0))})
    assert err.value.field == f"{field}_pose"


def test_the_plan_carries_the_request(robot):
    t0 = time.perf_counter()
    result = plan(robot, list(C_INIT), list(C_INIT), Pose.of(R_INIT), Pose.of((1.45, 2.0, 1.83)), 0)
    elapsed = time.perf_counter() - t0
    assert result.success and result.max_cables == robot.max_cables
    assert result.initial == C_INIT and result.final == C_INIT
    assert result.initial_pose == Pose.of(R_INIT) and result.final_pose == Pose.of((1.45, 2.0, 1.83))
    assert result.objective == robot.planner.objective and result.auto_pose is False
    assert 0.0 < result.planning_time_s <= elapsed
    # the set at each of the two poses and the 11 samples of the 10 cm move
    assert result.states_explored == 2 + path_samples(Pose.of(R_INIT), Pose.of((1.45, 2.0, 1.83)), SPACING)
    same = plan(robot, C_INIT, C_INIT, Pose.of(R_INIT), Pose.of(R_INIT), None, objective="eigenvalue-margin")
    assert same.states_explored == 1 and same.objective == "eigenvalue-margin" and same.max_cables == 12
    assert same.bottleneck == pytest.approx(
        StateEvaluator(robot, Pose.of(R_INIT), "eigenvalue-margin")([frozenset(C_INIT)])[0].margin, rel=1e-12
    )
    assert same.message == "0 cable steps, 0 moves, 0 transition configuration(s)"
    auto = plan(
        robot, C_INIT, C_INIT, Pose.of(R_INIT), Pose.of(R_INIT), 9, auto_pose=True, objective="any", budget=roomy()
    )
    assert auto.auto_pose is True and auto.max_cables == 9 and auto.objective == "any"


def test_a_failed_plan_carries_the_request_too(robot):
    result = plan(robot, C_INIT, C_INIT[:4], Pose.of(R_INIT), Pose.of(R_FIN), 10, objective="any")
    assert not result.success and result.max_cables == 10 and result.objective == "any"
    assert result.initial == C_INIT and result.final == C_INIT[:4] and result.final_pose == Pose.of(R_FIN)
    assert result.planning_time_s > 0.0 and result.states_explored == 2


# -- the ends ------------------------------------------------------------------------------------------
def test_ends_beyond_max_cables_are_named_before_any_stability(robot):
    nine = C_INIT + ((2, 1),)
    bad = plan(robot, C_INIT, nine, Pose.of(R_INIT), Pose.of(R_FIN), 8)
    assert bad.message == "the final configuration has 9 cables, more than max_cables=8"
    both = plan(robot, nine, nine, Pose.of(R_INIT), Pose.of(R_FIN), 8)
    assert both.message == "the initial configuration has 9 cables, more than max_cables=8"
    unstable_first = plan(robot, C_INIT[:4], nine, Pose.of(R_INIT), Pose.of(R_FIN), 8)
    assert unstable_first.message == "the final configuration has 9 cables, more than max_cables=8"


@pytest.mark.parametrize("name", ["initial", "final"])
def test_an_end_that_is_not_minimal_stable_is_named_with_the_criterion_reason(robot, name):
    weak = C_INIT[:5]
    initial, final = (weak, C_INIT) if name == "initial" else (C_INIT, weak)
    pose = Pose.of(R_INIT) if name == "initial" else Pose.of((1.45, 2.0, 1.83))
    result = plan(robot, initial, final, Pose.of(R_INIT), Pose.of((1.45, 2.0, 1.83)))
    reason = check(robot, cfg.canonical(weak), pose.position, pose.orientation).reason
    assert result.message == f"the {name} configuration is not minimal-stable at the {name} pose: {reason}"
    both = plan(robot, weak, weak, Pose.of(R_INIT), Pose.of((1.45, 2.0, 1.83)))
    assert both.message.startswith("the initial configuration is not minimal-stable at the initial pose: ")


@pytest.mark.parametrize("objective", ["any", "tension-margin"])
def test_a_reconfiguration_in_place_without_a_sequence_fails_with_its_blocking_step(robot, objective):
    """Both ends minimal-stable at r_init, no one-cable sequence between them at 8 cables (the
    mirror symmetry of experiment 2): the plan fails with the search's reason, no split."""
    tra = transition_candidates(robot, C_INIT, C_FIN, 8, 0, 16)[0]
    pose = Pose.of(R_INIT)
    result = plan(robot, C_INIT, tra, pose, pose, 8, objective=objective)
    ref = search(StateEvaluator(robot, pose, objective), C_INIT, tra, 8, True, objective != "any")
    assert not ref.found and not result.success and result.steps == () and result.bottleneck is None
    assert result.message == "no stable reconfiguration sequence: " + ref.blocked


# -- the caches ----------------------------------------------------------------------------------------
def test_paths_and_searches_are_checked_once_and_counted(robot):
    budget = roomy()
    planner = Planner(robot, 12, "tension-margin", budget)
    ya, yb = Pose.of(R_INIT), Pose.of((1.45, 2.1, 1.9))
    first = planner.path(C_INIT, ya, yb)
    n = path_samples(ya, yb, SPACING)
    assert budget.used == n and planner.pose_evaluations == n and first.samples == n
    assert planner.path(tuple(reversed(C_INIT)), ya, yb) is first and budget.used == n
    ref = check_path(robot, C_INIT, ya, yb, SPACING, "tension-margin")
    assert first.ok and first.bottleneck == ref.bottleneck
    other = planner.path(C_INIT, yb, ya)
    assert other is not first and planner.pose_evaluations == 2 * n and budget.used == 2 * n
    assert planner.explored == 2 * n
    planner.state(C_INIT, ya)
    assert planner.explored == 2 * n + 1


@pytest.mark.parametrize("objective", ["any", "tension-margin"])
def test_searches_default_to_the_objective_and_keep_an_explicit_best(robot, objective):
    tra = transition_candidates(robot, C_INIT, C_FIN, 12, 0, 16)[3]
    pose = Pose.of(R_INIT)
    planner = Planner(robot, 12, objective, roomy())
    refs = {best: search(StateEvaluator(robot, pose, objective), C_INIT, tra, 12, True, best) for best in (False, True)}
    assert refs[False].bottleneck < refs[True].bottleneck  # the two searches differ here
    default = planner.search(C_INIT, tra, pose)
    ref = refs[objective != "any"]
    assert (default.found, default.bottleneck) == (ref.found, ref.bottleneck)
    assert [s.cables for s in default.states] == [s.cables for s in ref.states]
    for best in (False, True):
        got = planner.search(C_INIT, tra, pose, best)
        assert got.bottleneck == refs[best].bottleneck
        assert [s.cables for s in got.states] == [s.cables for s in refs[best].states]
    assert planner.search(C_INIT, tra, pose) is default
    poses = [pose, Pose.of(R_FIN), pose]
    many = planner.searches(C_FIN, tra, poses)
    assert many[0] is many[2] and many[0] is not many[1]
    for got, p in zip(many, poses, strict=True):
        ref = search(StateEvaluator(robot, p, objective), C_FIN, tra, 12, True, objective != "any")
        assert (got.found, got.bottleneck) == (ref.found, ref.bottleneck)


# -- the best route: branch and bound against all options ---------------------------------------
@pytest.mark.parametrize("objective", ["tension-margin", "eigenvalue-margin"])
def test_the_margin_objective_finds_the_best_option(robot, objective):
    """Experiment 1 (given poses, 12 cables): the plan's bottleneck is the best route score over
    all options (each computed here: two searches and the path check); its move is in a set that
    reaches that score."""
    ya, yb = Pose.of(R_INIT), Pose.of(R_FIN)
    scores = {}
    for _, moving in options(robot, C_INIT, C_FIN, 12):
        score, _ = why_not(robot, C_INIT, ya, moving, C_FIN, yb, 12, objective)
        if score is not None:
            scores[frozenset(moving)] = score
    result = plan(robot, C_INIT, C_FIN, ya, yb, 12, objective=objective, budget=roomy())
    assert result.success and len(scores) >= 2 and len(set(scores.values())) >= 2
    assert result.bottleneck == pytest.approx(max(scores.values()), rel=1e-12)
    (move,) = moves(result)
    assert scores[frozenset(move.configuration)] == pytest.approx(max(scores.values()), rel=1e-12)
    assert result.transitions == (move.configuration,)
    assert result.message == "16 cable steps, 1 moves, 1 transition configuration(s)"


def test_objective_any_takes_the_first_option_that_works(robot):
    ya, yb = Pose.of(R_INIT), Pose.of(R_FIN)
    first = next(
        moving
        for _, moving in options(robot, C_INIT, C_FIN, 12)
        if why_not(robot, C_INIT, ya, moving, C_FIN, yb, 12, "any")[0] is not None
    )
    result = plan(robot, C_INIT, C_FIN, ya, yb, 12, objective="any", budget=roomy())
    (move,) = moves(result)
    assert move.configuration == first and result.transitions == (first,)
    score = why_not(robot, C_INIT, ya, first, C_FIN, yb, 12, "any")[0]
    assert result.bottleneck == pytest.approx(score, rel=1e-12)


# (C_a, C_b, y_a, y_b) with 10 cables where the best route's weakest state is in its first sequence
# (the first case) or its second (the second): a score without that leg would pick another route
# or another value (found by a random search).
LEGS = {
    "first": (
        ((1, 5), (3, 7), (4, 3), (8, 4), (11, 6), (13, 2), (15, 8), (17, 1)),
        ((1, 6), (3, 7), (4, 1), (7, 8), (11, 2), (12, 5), (15, 4), (16, 3)),
        (2.133, 1.611, 1.769),
        (3.088, 1.812, 1.677),
    ),
    "second": (
        ((2, 3), (3, 5), (5, 4), (8, 7), (9, 6), (11, 1), (12, 8), (20, 2)),
        ((1, 7), (3, 1), (8, 6), (11, 5), (15, 4), (17, 3), (18, 8), (19, 2)),
        (1.52, 2.392, 1.585),
        (1.759, 2.65, 1.897),
    ),
}


@pytest.mark.parametrize("leg", sorted(LEGS))
def test_a_route_scores_the_weakest_of_its_sequences_and_its_path(robot, leg):
    ca, cb, ya, yb = LEGS[leg]
    ya, yb = Pose.of(ya), Pose.of(yb)
    legs = []
    for _, moving in options(robot, ca, cb, 10):
        path = check_path(robot, moving, ya, yb, SPACING, "tension-margin")
        first = search(StateEvaluator(robot, ya, "tension-margin"), ca, moving, 10)
        second = search(StateEvaluator(robot, yb, "tension-margin"), moving, cb, 10)
        if path.ok and first.found and second.found:
            legs.append((first.bottleneck, path.bottleneck, second.bottleneck))
    best = max(min(x) for x in legs)
    dropped = 0 if leg == "first" else 2
    assert max(min(v for k, v in enumerate(x) if k != dropped) for x in legs) != best
    result = plan(robot, ca, cb, ya, yb, 10, objective="tension-margin", budget=roomy())
    assert result.success and result.bottleneck == pytest.approx(best, rel=1e-12, abs=1e-12)


def _bounds(robot, ca, ya, movings, cb, yb, m_max, objective):
    """(end bound, full bound) per set: min of the margins of C_a at y_a, M at y_a and y_b, C_b
    at y_b, and with M's path (-inf above max_cables)."""
    at_a, at_b = StateEvaluator(robot, ya, objective), StateEvaluator(robot, yb, objective)
    ends = min(at_a([frozenset(ca)])[0].margin, at_b([frozenset(cb)])[0].margin)
    out = []
    for m in movings:
        if len(m) > m_max:
            out.append((-np.inf, -np.inf))
            continue
        end = min(ends, at_a([frozenset(m)])[0].margin, at_b([frozenset(m)])[0].margin)
        out.append((end, min(end, check_path(robot, cfg.canonical(m), ya, yb, SPACING, objective).bottleneck)))
    return out


def test_best_first_order_and_pruning(robot):
    """The candidates come out by their full bound (ends and path), ties by index; only those
    whose bound beats the best score so far, and only their paths are checked."""
    ya, yb = Pose.of(R_INIT), Pose.of(R_FIN)
    movings = [m for _, m in options(robot, C_INIT, C_FIN, 12)]
    movings.insert(3, cfg.canonical(set(C_INIT) | {(2, 1), (5, 2), (6, 5), (10, 3), (14, 6)}))  # 13 cables
    bounds = _bounds(robot, C_INIT, ya, movings, C_FIN, yb, 12, "tension-margin")
    order = sorted(range(len(movings)), key=lambda i: (-bounds[i][1], i))
    full = sorted({b for _, b in bounds if b > -np.inf})
    assert len(full) >= 4 and bounds[3] == (-np.inf, -np.inf)

    def run(score):
        planner = Planner(robot, 12, "tension-margin", roomy())
        best = None if score is None else Route([], score)
        got = list(planner._best_first(C_INIT, ya, movings, C_FIN, yb, lambda: best))
        checked = {k[0] for k in planner._paths}
        return got, checked, planner

    got, checked, planner = run(None)
    assert got == order
    assert checked == {frozenset(m) for m, (end, _) in zip(movings, bounds, strict=True) if end > -np.inf}
    assert planner.explored == sum(len(e.cache) for e in planner._evaluators.values()) + sum(
        path_samples(ya, yb, SPACING) for _ in checked
    )
    for score in (full[1], full[len(full) // 2], full[-2]):  # a score equal to a bound is not beaten
        got, checked, _ = run(score)
        assert got == [i for i in order if bounds[i][1] > score]
        assert checked == {frozenset(m) for m, (end, _) in zip(movings, bounds, strict=True) if end > score}


def test_end_bounds_are_the_weakest_end_margin(robot):
    ya, yb = Pose.of(R_INIT), Pose.of(R_FIN)
    movings = [m for _, m in options(robot, C_INIT, C_FIN, 12)][:6]
    for m_max in (12, 8):
        planner = Planner(robot, m_max, "tension-margin", roomy())
        got = planner._end_bounds(C_INIT, ya, movings, C_FIN, yb)
        expected = [end for end, _ in _bounds(robot, C_INIT, ya, movings, C_FIN, yb, m_max, "tension-margin")]
        assert got == expected
        if m_max == 12:  # sets of exactly max_cables fit
            assert any(len(m) == 12 and b > -np.inf for m, b in zip(movings, got, strict=True))


# -- failures: every option tried, worded -------------------------------------------------------
@pytest.mark.parametrize("m_max", [8])
def test_a_failed_segment_words_every_option_in_order(robot, m_max):
    """Objective "any", no split: C_fin, C_init and each candidate of Eq. (26), each with the
    reason the path check or a search gives (called here without the planner)."""
    planner = Planner(robot, m_max, "any", roomy())
    route, failures = planner.segment(CA, YA, CB, YB, 0)
    assert route is None
    expected = []
    for label, moving in options(robot, CA, CB, m_max):
        score, why = why_not(robot, CA, YA, moving, CB, YB, m_max, "any")
        assert score is None
        expected.append(f"moving in the {label} {cfg.format_cables(moving)}: {why}")
    assert failures == expected
    assert len(expected) > 3
    assert any("first at (3.490, 2.664, 1.303) m" in f for f in expected)
    assert any(": at the final pose: no stable sequence" in f for f in expected)


@pytest.mark.parametrize("objective", ["any", "tension-margin"])
def test_a_failed_plan_shows_three_reasons_and_counts_the_rest(robot, objective):
    result = plan(with_depth(robot, 0), CA, CB, YA, YB, 8, objective=objective, budget=roomy())
    assert not result.success and result.steps == () and result.transitions == ()
    opts = options(robot, CA, CB, 8)
    order = range(len(opts))  # "any": in the given order; a margin objective: best bound first
    if objective != "any":
        bounds = _bounds(robot, CA, YA, [m for _, m in opts], CB, YB, 8, objective)
        order = sorted(order, key=lambda i: (-bounds[i][1], i))
    reasons = []
    for i in order:
        label, moving = opts[i]
        _, why = why_not(robot, CA, YA, moving, CB, YB, 8, objective)
        reasons.append(f"moving in the {label} {cfg.format_cables(moving)}: {why}")
    assert len(reasons) > 3
    assert result.message == "no stable reconfiguration sequence: " + "; ".join(
        reasons[:3] + [f"... and {len(reasons) - 3} more options fail"]
    )
    assert result.bottleneck is None and result.max_cables == 8 and result.objective == objective


def test_three_failed_options_are_all_shown(robot):
    """Experiment 2 (8 cables, the paper's poses): C_fin, C_init and the one Eq. (26) candidate
    fail, also after the splits; all three reasons, nothing more."""
    ya, yb = Pose.of(R_INIT), Pose.of(R_FIN)
    reasons = []
    for label, moving in options(robot, C_INIT, C_FIN, 8):
        _, why = why_not(robot, C_INIT, ya, moving, C_FIN, yb, 8, "any")
        reasons.append(f"moving in the {label} {cfg.format_cables(moving)}: {why}")
    assert len(reasons) == 3
    result = plan(robot, C_INIT, C_FIN, ya, yb, 8, objective="any", budget=roomy())
    assert result.message == "no stable reconfiguration sequence: " + "; ".join(reasons)


def test_four_failed_options_show_three_and_count_one(robot):
    """Two 8-cable sets 2.2 m apart with two Eq. (26) candidates (found by a random search):
    no split, four failed options."""
    ca = ((5, 7), (6, 3), (9, 8), (10, 2), (11, 1), (15, 4), (16, 5), (19, 6))
    cb = ((1, 8), (6, 7), (7, 4), (10, 3), (12, 5), (16, 2), (17, 6), (18, 1))
    assert len(options(robot, ca, cb, 8)) == 4
    result = plan(
        with_depth(robot, 0), ca, cb, Pose.of((3.908, 2.114, 1.9)), Pose.of((1.703, 2.078, 1.666)), 8, budget=roomy()
    )
    assert not result.success and result.message.count("moving in the ") == 3
    assert result.message.endswith("; ... and 1 more options fail")


def test_the_via_reasons_name_the_limit_and_the_pose(robot):
    planner = Planner(robot, 8, "tension-margin", roomy())
    big = cfg.canonical(set(CA) | {(1, 1)})
    assert planner._via(CA, YA, big, CB, YB) == (None, "9 cables exceed max_cables=8")
    for _, moving in options(robot, CA, CB, 8):
        route, why = planner._via(CA, YA, moving, CB, YB)
        assert route is None and why == why_not(robot, CA, YA, moving, CB, YB, 8, "tension-margin")[1]


# -- the split at the midpoint --------------------------------------------------------------------
@pytest.mark.parametrize("objective, reverse", [("any", False), ("tension-margin", False), ("any", True)])
def test_the_path_is_split_at_midpoints_up_to_the_depth(robot, objective, reverse):
    """Depth 0 fails (``test_a_failed_plan_shows_three_reasons_and_counts_the_rest``); depth 1
    moves to the midpoint and reconfigures there (2 moves); depth 2 splits the second half again
    at its midpoint (3 moves), or the first half on the way back; every state and move holds."""
    ca, ya, cb, yb = (CB, YB, CA, YA) if reverse else (CA, YA, CB, YB)
    a, b = np.asarray(ya.position), np.asarray(yb.position)
    second = [(3 * a + b) / 4, (a + b) / 2, b] if reverse else [(a + b) / 2, (a + 3 * b) / 4, b]
    ends = {1: [(a + b) / 2, b], 2: second}
    for depth, positions in ends.items():
        result = plan(with_depth(robot, depth), ca, cb, ya, yb, 8, objective=objective, budget=roomy())
        assert result.success, result.message
        got = [s.pose.position for s in moves(result)]
        assert len(got) == len(positions)
        np.testing.assert_allclose(got, positions, atol=1e-12)
        assert_holds(robot, result)
        assert result.steps[0].configuration == cfg.canonical(ca)
        assert result.steps[-1].configuration == cfg.canonical(cb)
        n_cable = sum(s.action in ("attach", "detach") for s in result.steps)
        assert result.message == (
            f"{n_cable} cable steps, {len(got)} moves, {len(result.transitions)} transition configuration(s)"
        )
        # every transition is a set the plan passes through at a split point, neither end's set
        at_splits = {s.configuration for s in result.steps if any(np.allclose(s.pose.position, p) for p in got[:-1])}
        assert result.transitions and set(result.transitions) <= at_splits
        assert all(frozenset(t) not in (frozenset(CA), frozenset(CB)) for t in result.transitions)
        if depth == 1:  # the one transition: one of the first three Eq. (26) candidates, at the midpoint
            tra = transition_candidates(robot, ca, cb, 8, robot.planner.seed, robot.planner.max_transition_candidates)
            (pivot,) = result.transitions
            assert pivot in tra[:3] and pivot in [
                s.configuration for s in result.steps if s.pose == moves(result)[0].pose
            ]
        if objective == "tension-margin":  # the weakest state along the sequences and the paths
            previous, weakest = None, min(s.tension_margin for s in result.steps)
            for step in result.steps:
                if step.action == MOVE:
                    path = check_path(robot, step.configuration, previous.pose, step.pose, SPACING, objective)
                    weakest = min(weakest, path.bottleneck)
                previous = step
            assert result.bottleneck == pytest.approx(weakest, rel=1e-12, abs=1e-12)
