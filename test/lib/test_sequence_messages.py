"""Why a one-pose cable sequence search fails (sequence's messages), checked against the criterion
and a brute-force walk of the reachable sets: the blocking step named is the least violated one
from the set named, and the counts and sets in the message are the search's."""

import re

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_INIT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning import sequence
from cdpr_reconfig_ros.planning.sequence import StateEvaluator, next_states, search, search_many
from cdpr_reconfig_ros.planning.transition import transition_candidates
from cdpr_reconfig_ros.stability.criterion import check, evaluate_configurations

# Near the mirror plane of experiment 2 (cases of test_planner's last-step test): from the
# transition set to C_FIN with m_max 8 no set one step before C_FIN is minimal-stable here.
DECIDED_POSE = (3.3487093623273503, 2.296307933634667, 1.9181807109315623)


def _fmt(cables):
    return cfg.format_cables(cfg.canonical(cables))


def _least_violated(robot, pose, steps):
    """(action, cable, set) of ``steps`` whose set has the largest tension margin (criterion)."""
    margins = evaluate_configurations(robot, [cfg.canonical(k) for _, _, k in steps], pose).tension_margin
    return steps[int(np.argmax(margins))]


def _reachable_values(robot, pose, start, goal, m_max):
    """Largest weakest tension margin over the paths from ``start`` to every minimal-stable set
    reachable through minimal-stable sets (a fixed point over the graph, no search code)."""

    def margin(s):
        ev = evaluate_configurations(robot, [cfg.canonical(s)], pose)
        return ev.tension_margin[0] if ev.minimal_stable[0] else None

    value = {start: margin(start)}
    changed = True
    while changed:
        changed = False
        for s in list(value):
            for _, _, kid in next_states(s, goal, m_max, True):
                m = margin(kid)
                if m is None:
                    continue
                v = min(m, value[s])
                if v > value.get(kid, -np.inf):
                    value[kid] = v
                    changed = True
    return value


@pytest.fixture(scope="module")
def tra(robot):
    return frozenset(transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0])


@pytest.mark.parametrize("objective", ["any", "tension-margin"])
def test_a_failed_search_names_the_deepest_set_and_its_least_violated_step(robot, tra, monkeypatch, objective):
    """Without the last-step test the search walks every reachable set; the message names how far
    it got (steps of the set from start, of goal from start), the set, and the step from it with
    the largest tension margin, worded by the criterion at the pose."""
    monkeypatch.setattr(sequence, "LAST_STEP_CERTIFICATE", False)
    goal = frozenset(C_FIN)
    result = search(StateEvaluator(robot, Pose.of(DECIDED_POSE), objective), tra, goal, 8)
    assert not result.found and result.states == () and result.bottleneck == -np.inf
    m = re.fullmatch(
        r"no stable sequence from (\S+) to (\S+) \(reached (\d+) of (\d+) steps, at (\S+)\); (.*)", result.blocked
    )
    assert m, result.blocked
    assert m[1] == _fmt(tra) and m[2] == _fmt(goal)
    state = frozenset(cfg.parse_cables(m[5]))
    assert m[5] == _fmt(state)
    assert (int(m[3]), int(m[4])) == (len(state ^ tra), len(tra ^ goal)) == (6, 8)
    values = _reachable_values(robot, DECIDED_POSE, tra, goal, 8)
    assert goal not in values and state in values
    farthest = max(len(s ^ tra) for s in values)
    assert len(state ^ tra) == farthest
    if objective == "tension-margin":  # the deepest set of the largest value (then the last in order)
        deepest = [s for s in values if len(s ^ tra) == farthest]
        assert state == max(deepest, key=lambda s: (values[s], cfg.canonical(s)))
    action, cable, kid = _least_violated(robot, DECIDED_POSE, next_states(state, goal, 8, True))
    reason = check(robot, cfg.canonical(kid), DECIDED_POSE).reason
    assert reason and m[6] == f"blocking step {action} {cable[0]}:{cable[1]}: {reason}"


def test_the_last_step_test_names_the_least_violated_last_step(robot, tra):
    """With the last-step test the same search stops after its second call and names, among the
    sets one step before the goal, the one of the largest tension margin."""
    goal = frozenset(C_FIN)
    result = search(StateEvaluator(robot, Pose.of(DECIDED_POSE), "any"), tra, goal, 8)
    assert not result.found
    lasts = sequence.last_steps(tra, goal, 8, True)
    assert lasts
    assert not evaluate_configurations(
        robot, [cfg.canonical(p) for _, _, p in lasts], DECIDED_POSE
    ).minimal_stable.any()
    action, cable, before = _least_violated(robot, DECIDED_POSE, lasts)
    assert result.blocked == (
        f"no stable sequence from {_fmt(tra)} to {_fmt(goal)} (no set one step before the target is "
        f"minimal-stable); blocking step {action} {cable[0]}:{cable[1]} as the last step, from {_fmt(before)}: "
        f"{check(robot, cfg.canonical(before), DECIDED_POSE).reason}"
    )


def test_a_search_with_no_allowed_step_says_so(robot):
    """Goal = start + one cable with m_max = |start|: no step is allowed from start (attaching
    would exceed m_max, nothing to detach); the message names the set and the limit."""
    start = frozenset(C_INIT)
    goal = start | {(2, 1)}
    assert evaluate_configurations(robot, [cfg.canonical(s) for s in (start, goal)], R_INIT).minimal_stable.all()
    for objective in ("any", "tension-margin"):
        result = search(StateEvaluator(robot, Pose.of(R_INIT), objective), start, goal, len(start))
        assert not result.found
        assert result.blocked == (
            f"no stable sequence from {_fmt(start)} to {_fmt(goal)} (reached 0 of 1 steps, at {_fmt(start)}): "
            f"no step allowed within max_cables={len(start)} and one cable per frame anchor"
        )


def test_a_search_blocked_by_one_cable_per_frame_anchor_names_the_limit_it_was_given(robot):
    """Goal = start + a second cable on frame anchor 1 (both sets minimal-stable), m_max 12: the
    only attach is blocked by the anchor rule, not by m_max; the message gives m_max as passed."""
    start = frozenset(C_INIT)
    goal = start | {(1, 2)}
    assert evaluate_configurations(robot, [cfg.canonical(s) for s in (start, goal)], R_INIT).minimal_stable.all()
    result = search(StateEvaluator(robot, Pose.of(R_INIT), "any"), start, goal, 12)
    assert not result.found
    assert result.blocked.endswith(": no step allowed within max_cables=12 and one cable per frame anchor")


def test_the_reason_is_the_criterion_at_the_evaluators_orientation(robot):
    """StateEvaluator.reason words the criterion at its pose's orientation, not the identity."""
    quat = tuple(float(x) for x in (0.0, 0.0, np.sin(0.15), np.cos(0.15)))
    ev = StateEvaluator(robot, Pose.of(R_INIT, quat), "any")
    state = frozenset(C_FIN)
    reason = ev.reason(state)
    assert reason == check(robot, cfg.canonical(state), R_INIT, quat).reason
    assert reason and reason != check(robot, cfg.canonical(state), R_INIT).reason


def _reference_depth_first(robot, pose, start, goal, m_max, expanded=None):
    """The paper's depth-first search written out (most stable child first, ties by the sorted
    cables, dead ends memorised): the path found or None, and the first set reached at the
    largest number of steps from start; the sets it expands are appended to ``expanded``."""
    margins = {}

    def margin(s):
        if s not in margins:
            ev = evaluate_configurations(robot, [cfg.canonical(s)], pose)
            margins[s] = ev.tension_margin[0] if ev.minimal_stable[0] else None
        return margins[s]

    dead, deepest = set(), [start]

    def visit(s):
        if s == goal:
            return [s]
        if s in dead:
            return None
        if len(s ^ start) > len(deepest[0] ^ start):
            deepest[0] = s
        if expanded is not None:
            expanded.append(s)
        kids = [k for _, _, k in next_states(s, goal, m_max, True) if margin(k) is not None]
        for kid in sorted(kids, key=lambda k: (-margin(k), cfg.canonical(k))):
            rest = visit(kid)
            if rest is not None:
                return [s] + rest
        dead.add(s)
        return None

    return visit(start), deepest[0]


@pytest.mark.parametrize(
    ("pose", "m_max"),
    [((1.35, 2.2, 2.03), 8), ((1.35, 2.2, 2.03), 9), ((1.6, 1.8, 1.9), 10), ((2.0, 2.0, 1.5), 9), (DECIDED_POSE, 8)],
)
def test_the_depth_first_search_takes_the_most_stable_child_first(robot, tra, monkeypatch, pose, m_max):
    """Objective "any": the sequence found, or the set a failure names, is the written-out
    depth-first search's (C_INIT to the transition set, and the failing search towards C_FIN)."""
    monkeypatch.setattr(sequence, "LAST_STEP_CERTIFICATE", False)
    start, goal = (tra, frozenset(C_FIN)) if pose == DECIDED_POSE else (frozenset(C_INIT), tra)
    path, deepest = _reference_depth_first(robot, pose, start, goal, m_max)
    result = search(StateEvaluator(robot, Pose.of(pose), "any"), start, goal, m_max)
    assert result.found == (path is not None)
    if path is None:
        assert f", at {_fmt(deepest)});" in result.blocked
    else:
        assert [frozenset(s.cables) for s in result.states] == path


def test_the_depth_first_search_expands_no_set_twice(robot, tra, monkeypatch):
    """A failing depth-first search asks for the children of each set once (dead ends are
    memorised): one request for start and goal, one per set the written-out search expands (sets
    with no allowed step ask for nothing), one for the blocking step."""
    monkeypatch.setattr(sequence, "LAST_STEP_CERTIFICATE", False)
    asked = []
    evaluate = sequence.evaluate_many

    def recording(requests):
        asked.extend(states for _, states in requests if states)
        return evaluate(requests)

    monkeypatch.setattr(sequence, "evaluate_many", recording)
    goal = frozenset(C_FIN)
    result = search(StateEvaluator(robot, Pose.of(DECIDED_POSE), "any"), tra, goal, 8)
    expanded = []
    _reference_depth_first(robot, DECIDED_POSE, tra, goal, 8, expanded)
    assert not result.found and result.explored > 100
    assert len(set(expanded)) == len(expanded) > 50
    assert len(asked) == 1 + sum(1 for s in expanded if next_states(s, goal, 8, True)) + 1


def test_search_defaults_to_one_cable_per_frame_anchor_and_the_objectives_walk(robot):
    """search's defaults: one cable per frame anchor (a goal with a second cable on anchor 1 is
    reached only with the rule off) and ``best`` from the objective (the widest path for a margin
    objective, depth-first for "any"; here the two sequences differ)."""
    start = frozenset(C_INIT)
    goal = start | {(1, 2)}
    assert evaluate_configurations(robot, [cfg.canonical(goal)], R_INIT).minimal_stable[0]
    ev = StateEvaluator(robot, Pose.of(R_INIT), "any")
    assert not search(ev, start, goal, 9).found
    assert not search(ev, start, goal, 9, True).found
    assert search(ev, start, goal, 9, False).found
    pose, tra = Pose.of((1.35, 2.2, 2.03)), frozenset(transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0])
    widest = search(StateEvaluator(robot, pose, "tension-margin"), start, tra, 9)
    first = search(StateEvaluator(robot, pose, "any"), start, tra, 9)
    assert first.bottleneck < widest.bottleneck - 1.0
    for best, expected in ((None, widest), (True, widest), (False, first)):
        got = search(StateEvaluator(robot, pose, "tension-margin"), start, tra, 9, best=best)
        assert (got.bottleneck, [s.cables for s in got.states]) == (
            expected.bottleneck,
            [s.cables for s in expected.states],
        )
    got = search(StateEvaluator(robot, pose, "any"), start, tra, 9, best=True)
    assert got.bottleneck == widest.bottleneck


def test_search_many_has_the_same_defaults(robot):
    """search_many's defaults are search's: one cable per frame anchor, ``best`` passed through."""
    start = frozenset(C_INIT)
    ev = StateEvaluator(robot, Pose.of(R_INIT), "any")
    assert not search_many([ev], start, start | {(1, 2)}, 9)[0].found
    pose, tra = Pose.of((1.35, 2.2, 2.03)), frozenset(transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0])
    first = search(StateEvaluator(robot, pose, "any"), start, tra, 9)
    got = search_many([StateEvaluator(robot, pose, "tension-margin")], start, tra, 9, best=False)[0]
    assert (
        got.bottleneck
        == first.bottleneck
        < search(StateEvaluator(robot, pose, "tension-margin"), start, tra, 9).bottleneck
    )


def test_the_widest_path_search_stops_at_the_optimum(robot):
    """A margin search that finds the goal expands only sets whose value exceeds the optimum: it
    evaluates fewer sets than the children of every reachable minimal-stable set (brute force)."""
    pose = (1.35, 2.2, 2.03)
    start, tra = frozenset(C_INIT), frozenset(transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0])
    values = _reachable_values(robot, pose, start, tra, 9)
    everything = {start, tra} | {k for s in values for _, _, k in next_states(s, tra, 9, True)}
    result = search(StateEvaluator(robot, Pose.of(pose), "tension-margin"), start, tra, 9)
    assert result.found and result.bottleneck == pytest.approx(values[tra], rel=1e-12)
    assert result.explored < len(everything)


def test_a_start_or_goal_that_is_not_minimal_stable_is_named(robot):
    """The first call evaluates start and goal; a search stops there when either is not
    minimal-stable and names it (the initial set first), worded by the criterion. ``explored``
    counts the sets new to the evaluator, not those it had cached."""
    broken = frozenset(C_FIN)  # at r_init it needs a tension below f_min
    smaller = broken - {(8, 1)}
    holding = frozenset(C_INIT)
    assert not evaluate_configurations(
        robot, [cfg.canonical(broken), cfg.canonical(smaller)], R_INIT
    ).minimal_stable.any()
    for start, goal, which in ((holding, broken, "target"), (broken, holding, "initial"), (broken, smaller, "initial")):
        named = start if which == "initial" else goal
        ev = StateEvaluator(robot, Pose.of(R_INIT), "tension-margin")
        ev([frozenset(C_INIT[:7]), frozenset(C_INIT[1:]), frozenset(C_FIN[:6])])
        result = search(ev, start, goal, 9)
        assert result.found is False and result.states == () and result.bottleneck == -np.inf
        assert result.explored == len({start, goal} - {frozenset(C_INIT[:7]), frozenset(C_INIT[1:])})
        reason = check(robot, cfg.canonical(named), R_INIT).reason
        assert reason and result.blocked == f"the {which} set {_fmt(named)} is not minimal-stable here: {reason}"


def test_a_failing_start_names_its_least_violated_step(robot):
    """No child of start is minimal-stable (experiment 2's C_FIN towards the transition set near
    the mirror plane): the search names start and, of its steps, the one with the largest tension
    margin (not the first listed)."""
    pose = (3.5343800536096683, 2.1816893951855345, 1.8465894755040586)
    start, goal = frozenset(C_FIN), frozenset(transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0])
    steps = next_states(start, goal, 8, True)
    action, cable, kid = _least_violated(robot, pose, steps)
    assert steps.index((action, cable, kid)) > 0
    for objective in ("any", "tension-margin"):
        result = search(StateEvaluator(robot, Pose.of(pose), objective), start, goal, 8)
        assert result.blocked == (
            f"no stable sequence from {_fmt(start)} to {_fmt(goal)} (reached 0 of 8 steps, at {_fmt(start)}); "
            f"blocking step {action} {cable[0]}:{cable[1]}: {check(robot, cfg.canonical(kid), pose).reason}"
        )


def test_no_allowed_last_step_is_named_with_the_limit(robot):
    """Goal = C_INIT + 1:2 (two cables on frame anchor 1) from C_INIT + 2:1: detaching 2:1 first
    is minimal-stable, but no allowed step enters the goal (attaching 1:2 breaks the rule from
    every reachable set), so the last-step test stops the search and says so."""
    start = frozenset(C_INIT) | {(2, 1)}
    goal = frozenset(C_INIT) | {(1, 2)}
    sets = [cfg.canonical(s) for s in (start, goal, C_INIT)]
    assert evaluate_configurations(robot, sets, R_INIT).minimal_stable.all()
    assert sequence.last_steps(start, goal, 10, True) == []
    ev = StateEvaluator(robot, Pose.of(R_INIT), "any")
    result = search(ev, start, goal, 10)
    assert not result.found and result.explored == len(ev.cache) == 3
    assert result.blocked == (
        f"no stable sequence from {_fmt(start)} to {_fmt(goal)}: no step allowed into the target within "
        "max_cables=10 and one cable per frame anchor"
    )


@pytest.mark.parametrize("certificate", [True, False])
def test_explored_counts_the_sets_new_to_the_evaluator(robot, tra, monkeypatch, certificate):
    """``explored`` is the growth of the evaluator's cache, for a found, a failing and a
    last-step-decided search on an evaluator that has evaluated other sets before."""
    monkeypatch.setattr(sequence, "LAST_STEP_CERTIFICATE", certificate)
    cases = [((1.35, 2.2, 2.03), frozenset(C_INIT), tra, 9), (DECIDED_POSE, tra, frozenset(C_FIN), 8)]
    for pose, start, goal, m_max in cases:
        for objective in ("any", "tension-margin"):
            ev = StateEvaluator(robot, Pose.of(pose), objective)
            ev([frozenset(C_INIT[:7]), frozenset(C_FIN[:7]), frozenset(C_INIT[1:])])
            before = len(ev.cache)
            result = search(ev, start, goal, m_max)
            assert result.explored == len(ev.cache) - before > 0


def test_the_eigenvalue_objective_ranks_by_the_smallest_eigenvalue(robot):
    """With the eigenvalue-margin objective every state's margin is the smallest eigenvalue of
    its sym(K) (numpy, in the test), and the bottleneck is the smallest of them."""
    pose, tra = Pose.of((1.35, 2.2, 2.03)), frozenset(transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0])
    result = search(StateEvaluator(robot, pose, "eigenvalue-margin"), frozenset(C_INIT), tra, 9)
    assert result.found
    lam = [np.linalg.eigvalsh(s.stiffness)[0] for s in result.states]
    np.testing.assert_allclose([s.margin for s in result.states], lam, rtol=1e-9)
    assert result.bottleneck == min(s.margin for s in result.states)
    assert all(abs(s.margin - s.tension_margin) > 1e-6 for s in result.states)


def test_an_unsolvable_set_has_no_tension_margin(robot):
    """Two cables cannot balance the platform's weight and orientation: infeasible, tension
    margin and margin -inf, smallest eigenvalue NaN."""
    info = StateEvaluator(robot, Pose.of(R_INIT), "any")([frozenset(C_INIT[:2])])[0]
    assert info.classification == "infeasible" and not info.minimal_stable
    assert info.tension_margin == -np.inf and info.margin == -np.inf and np.isnan(info.min_eigenvalue)


def test_lockstep_searches_at_different_orientations_equal_separate_searches(robot):
    """search_many with evaluators at different orientations evaluates each set at its own one."""
    quats = [(0.0, 0.0, 0.0, 1.0), (0.0, 0.0, float(np.sin(0.1)), float(np.cos(0.1)))]
    poses = [Pose.of((1.35, 2.2, 2.03), q) for q in quats]
    tra = frozenset(transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0])
    together = search_many([StateEvaluator(robot, p, "tension-margin") for p in poses], C_INIT, tra, 9)
    alone = [search(StateEvaluator(robot, p, "tension-margin"), C_INIT, tra, 9) for p in poses]
    assert together[0].bottleneck != together[1].bottleneck
    for a, b in zip(together, alone, strict=True):
        assert (a.found, a.bottleneck) == (b.found, b.bottleneck)
        assert [s.tensions for s in a.states] == [s.tensions for s in b.states]
