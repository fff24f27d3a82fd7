"""Reconfiguration planner (Sec. 4): plans re-verified step by step by independent bookkeeping
and physics, honest failures, and the search against brute force on small cases."""

import dataclasses
import itertools
import json

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, ROOT
from plan_checks import verify
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning import sequence
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.planning.sequence import StateEvaluator, last_steps, next_states, search, search_many
from cdpr_reconfig_ros.planning.transition import transition_candidates
from cdpr_reconfig_ros.scenario import load_scenario
from cdpr_reconfig_ros.stability.criterion import evaluate_configurations

SCENARIOS = ROOT / "config" / "scenarios.yaml"


def _scenario_plan(robot, name, auto_pose, objective=None):
    sc = load_scenario(robot, SCENARIOS, name)
    result = plan(robot, sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables, auto_pose, objective)
    return sc, result


@pytest.mark.parametrize("objective", ["any", "tension-margin", "eigenvalue-margin"])
def test_experiment_1_with_the_paper_poses(robot, objective):
    sc, result = _scenario_plan(robot, "experiment_1", False, objective)
    verify(
        robot,
        json.loads(json.dumps(result.to_dict())),
        sc.initial,
        sc.final,
        sc.initial_pose.position,
        sc.final_pose.position,
        12,
    )
    assert len(result.transitions) == 1 and len(result.transitions[0]) == 12
    assert sum(s.action == "move" for s in result.steps) == 1


def test_rotated_reconfiguration_poses(robot):
    """Yaw 5 degrees at y_init, 10 degrees at y_fin: the move interpolates the orientation."""
    q0 = Rotation.from_euler("z", 5, degrees=True).as_quat()
    q1 = Rotation.from_euler("z", 10, degrees=True).as_quat()
    result = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT, q0), Pose.of(R_FIN, q1), 12, objective="any")
    verify(robot, result.to_dict(), C_INIT, C_FIN, R_INIT, R_FIN, 12)
    assert np.allclose(result.steps[-1].pose.orientation, q1)


def test_margin_objective_is_no_worse_than_any(robot):
    _, fast = _scenario_plan(robot, "experiment_1", False, "any")
    _, best = _scenario_plan(robot, "experiment_1", False, "tension-margin")

    def weakest(p):
        return min(s.tension_margin for s in p.steps)

    assert weakest(best) >= weakest(fast) - 1e-9
    assert best.bottleneck == pytest.approx(weakest(best))


def test_experiment_2_with_the_paper_poses_has_no_plan(robot):
    """At y = 2 the mirror symmetry of C_init forces one tension of every 7-cable subset to 0 N,
    below f_min: no first step exists (the paper's Fig. 6(b) needs f_i > 0 too)."""
    _, result = _scenario_plan(robot, "experiment_2", False)
    assert not result.success and result.steps == ()
    assert "blocking step detach" in result.message and "< f_min = 5 N" in result.message


def test_experiment_2_with_auto_pose(robot):
    sc, result = _scenario_plan(robot, "experiment_2", True)
    verify(robot, result.to_dict(), sc.initial, sc.final, sc.initial_pose.position, sc.final_pose.position, 8)
    assert result.transitions == (((1, 1), (3, 2), (5, 3), (7, 4), (9, 5), (11, 6), (13, 7), (15, 8)),)
    assert all(len(s.configuration) in (7, 8) for s in result.steps)


def test_experiment_1_with_auto_pose(robot):
    sc, result = _scenario_plan(robot, "experiment_1", True)
    verify(robot, result.to_dict(), sc.initial, sc.final, sc.initial_pose.position, sc.final_pose.position, 12)


def test_transition_heuristic_matches_the_paper(robot):
    """Eq. (26): the 8 outer corner cables first, then one middle cable per frame anchor."""
    corners = {(1, 1), (3, 2), (9, 5), (11, 6), (5, 3), (7, 4), (13, 7), (15, 8)}
    eight = transition_candidates(robot, C_INIT, C_FIN, 8, 0, 16)
    assert eight == [tuple(sorted(corners))]  # no ties at m_max = 8: a single candidate
    twelve = transition_candidates(robot, C_INIT, C_FIN, 12, 0, 16)
    assert len(twelve) == 16  # 2^4 tie-breaks among the middle anchors 4, 8, 12, 16
    for t in twelve:
        assert corners <= set(t) and sorted(a for a, _ in set(t) - corners) == [4, 8, 12, 16]
    assert twelve == transition_candidates(robot, C_INIT, C_FIN, 12, 0, 16)  # seeded: reproducible


def test_goal_that_cannot_hold_the_platform(robot):
    result = plan(robot, C_INIT, C_INIT[:4], Pose.of(R_INIT), Pose.of(R_INIT))
    assert not result.success and "final configuration is not minimal-stable" in result.message


def test_max_cables_too_small(robot):
    result = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), max_cables=6)
    assert not result.success and "more than max_cables=6" in result.message


def test_same_pose_without_overlap_reports_the_blocking_step(robot):
    """C_fin cannot hold the platform at r_init: the failure names the configuration and the limit."""
    result = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_INIT))
    assert not result.success and "f_min" in result.message


def test_identity_plan(robot):
    result = plan(robot, C_INIT, C_INIT, Pose.of(R_INIT), Pose.of(R_INIT))
    assert result.success and [s.action for s in result.steps] == ["start"]


def _brute_force(robot, start, goal, pose, m_max):
    """All orders of the |start delta goal| one-cable steps; best weakest tension margin (start
    included) or None."""
    ops = sorted(set(start) ^ set(goal))
    best = None
    cache = {}
    first = evaluate_configurations(robot, [tuple(sorted(start))], pose).tension_margin[0]
    for order in itertools.permutations(ops):
        state, weakest = set(start), first
        for c in order:
            state = state - {c} if c in state else state | {c}
            if len(state) > m_max or len({a for a, _ in state}) < len(state):
                break
            key = frozenset(state)
            if key not in cache:
                ev = evaluate_configurations(robot, [tuple(sorted(state))], pose)
                cache[key] = ev.tension_margin[0] if ev.minimal_stable[0] else None
            if cache[key] is None:
                break
            weakest = min(weakest, cache[key])
        else:
            best = weakest if best is None else max(best, weakest)
    return best


def test_search_agrees_with_brute_force(robot):
    rng = np.random.default_rng(4)
    cables = [(a, b) for a in robot.frame_ids for b in robot.platform_ids]
    found = missing = 0
    while found + missing < 24:
        pose = rng.uniform([1.5, 1.3, 1.2], [3.9, 2.7, 2.5])
        start = tuple(cables[i] for i in rng.choice(len(cables), 9, replace=False))
        if len({a for a, _ in start}) < 9 or not evaluate_configurations(robot, [start], pose).minimal_stable[0]:
            continue
        swap_out = [start[i] for i in rng.choice(9, 2, replace=False)]
        used = {a for a, _ in start}
        fresh = [c for c in cables if c[0] not in used]
        swap_in = [fresh[i] for i in rng.choice(len(fresh), 3, replace=False)]
        if len({a for a, _ in swap_in}) < 3:
            continue
        goal = tuple(c for c in start if c not in swap_out) + tuple(swap_in)
        m_max = int(rng.choice([9, 10, 11]))
        expected = _brute_force(robot, start, goal, pose, m_max)
        if expected is None and not evaluate_configurations(robot, [goal], pose).minimal_stable[0]:
            continue
        p = Pose.of(pose)
        any_seq = search(StateEvaluator(robot, p, "any"), start, goal, m_max)
        best_seq = search(StateEvaluator(robot, p, "tension-margin"), start, goal, m_max)
        assert any_seq.found == best_seq.found == (expected is not None)
        if expected is None:
            missing += 1
            assert "blocking step" in best_seq.blocked or "no step allowed" in best_seq.blocked
        else:
            found += 1
            assert best_seq.bottleneck == pytest.approx(expected, rel=1e-9)
            assert any_seq.bottleneck <= best_seq.bottleneck + 1e-9
    assert found >= 3 and missing >= 3


def test_last_steps_include_every_reachable_set_before_the_goal():
    """last_steps lists every set that one-cable steps from start can reach (criterion aside) and
    that steps into goal: the last-step test is sound only if no such set is left out."""
    rng = np.random.default_rng(7)
    cables = [(a, b) for a in range(1, 9) for b in range(1, 5)]
    for _ in range(300):
        start = frozenset(cables[i] for i in rng.choice(len(cables), int(rng.integers(1, 7)), replace=False))
        goal = frozenset(cables[i] for i in rng.choice(len(cables), int(rng.integers(1, 7)), replace=False))
        m_max, one_per_anchor = int(rng.integers(1, 9)), bool(rng.integers(2))
        seen, todo = {start}, [start]
        while todo:
            for _, _, kid in next_states(todo.pop(), goal, m_max, one_per_anchor):
                if kid not in seen:
                    seen.add(kid)
                    todo.append(kid)
        before = {s for s in seen if any(k == goal for _, _, k in next_states(s, goal, m_max, one_per_anchor))}
        listed = [p for _, _, p in last_steps(start, goal, m_max, one_per_anchor)]
        assert before <= set(listed) and len(listed) == len(set(listed))


def test_last_step_test_changes_no_search(robot, monkeypatch):
    """Searches that stop when no set one step before the goal is minimal-stable answer as the full
    search (found, bottleneck, sequence) on random cases and near the mirror plane of experiment 2,
    where the test decides some searches; every sequence found ends with a listed last step."""
    tra = transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0]
    rng = np.random.default_rng(11)
    cables = [(a, b) for a in robot.frame_ids for b in robot.platform_ids]
    cases = []
    for i in range(40):
        pose = rng.uniform([3.3, 1.6, 1.6], [4.1, 2.4, 2.1])
        start, goal = [(tra, C_FIN), (C_FIN, tra), (C_INIT, tra), (tra, C_INIT)][i % 4]
        cases.append((pose, start, goal, int(rng.choice([8, 9]))))
    while len(cases) < 70:
        pose = rng.uniform([1.5, 1.3, 1.2], [3.9, 2.7, 2.5])
        n = int(rng.choice([8, 9]))
        start = tuple(cables[i] for i in rng.choice(len(cables), n, replace=False))
        used = {a for a, _ in start}
        fresh = [c for c in cables if c[0] not in used]
        swap_in = [fresh[i] for i in rng.choice(len(fresh), int(rng.integers(1, 5)), replace=False)]
        goal = tuple(c for c in start if c not in start[: int(rng.integers(1, 5))]) + tuple(swap_in)
        if (
            len(used) < n
            or len({a for a, _ in goal}) < len(goal)
            or not evaluate_configurations(robot, [start, goal], pose).minimal_stable.all()
        ):
            continue
        cases.append((pose, start, goal, int(rng.choice([len(goal), len(goal) + 1, max(n, len(goal)) + 2]))))
    decided = found = 0
    for pose, start, goal, m_max in cases:
        for objective in ("any", "tension-margin"):
            runs = []
            for on in (True, False):
                monkeypatch.setattr(sequence, "LAST_STEP_CERTIFICATE", on)
                runs.append(search(StateEvaluator(robot, Pose.of(pose), objective), start, goal, m_max))
            fast, full = runs
            assert (fast.found, fast.bottleneck) == (full.found, full.bottleneck)
            assert [s.cables for s in fast.states] == [s.cables for s in full.states]
            if fast.found:
                found += 1
                lasts = [p for _, _, p in last_steps(frozenset(start), frozenset(goal), m_max, True)]
                assert frozenset(fast.states[-2].cables) in lasts
            elif "one step before the target" in fast.blocked:
                decided += 1
                assert "blocking step" in fast.blocked and "one step before" not in full.blocked
    assert decided >= 4 and found >= 20


def test_cli_plan_json_and_bad_input(robot, capsys):
    rc = cli.main(
        [
            "plan",
            "--robot",
            str(ROOT / "config/copacabana.yaml"),
            "--scenario",
            "experiment_1",
            "--objective",
            "any",
            "--json",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["success"]
    for key in ("success", "message", "max_cables", "initial", "final", "transitions", "planning_time_s", "steps"):
        assert key in out
    for step in out["steps"]:
        for key in (
            "action",
            "cable",
            "position",
            "orientation",
            "configuration",
            "tensions",
            "classification",
            "min_eigenvalue",
        ):
            assert key in step
    verify(robot, out, C_INIT, C_FIN, R_INIT, R_FIN, 12)
    rc = cli.main(
        [
            "plan",
            "--robot",
            str(ROOT / "config/copacabana.yaml"),
            "--initial",
            "1:1,99:2",
            "--final",
            "1:1",
            "--initial-position",
            "1,2,1",
            "--final-position",
            "1,2,1",
        ]
    )
    assert rc == 2 and "--initial" in capsys.readouterr().err
    rc = cli.main(
        ["plan", "--robot", str(ROOT / "config/copacabana.yaml"), "--scenario", "experiment_2", "--max-cables", "0"]
    )
    assert rc == 2 and "--max-cables" in capsys.readouterr().err
    rc = cli.main(["plan", "--robot", str(ROOT / "config/copacabana.yaml"), "--scenario", "experiment_2", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["success"] is False and out["steps"] == []


def test_plans_with_the_exact_criterion_path_have_the_same_bottleneck(robot):
    """The fast criterion path changes no plan's weakest margin (exact path: SVD ranks throughout)."""
    exact = dataclasses.replace(robot, criterion=dataclasses.replace(robot.criterion, exact=True))
    for name, auto in (("experiment_1", False), ("experiment_2", True)):
        sc = load_scenario(robot, SCENARIOS, name)
        fast, ref = (
            plan(r, sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables, auto) for r in (robot, exact)
        )
        assert fast.success and ref.success
        assert fast.bottleneck == pytest.approx(ref.bottleneck, rel=1e-9, abs=1e-9)


def test_searches_in_lockstep_equal_separate_searches(robot):
    """search_many at several poses answers as search at each pose alone, found or not."""
    poses = [Pose.of(p) for p in ((1.35, 2.0, 1.83), (1.35, 2.2, 2.03), (1.6, 1.8, 1.9), (2.0, 2.0, 1.5))]
    tra = transition_candidates(robot, C_INIT, C_FIN, 8, 0, 1)[0]
    together = search_many([StateEvaluator(robot, p, "tension-margin") for p in poses], C_INIT, tra, 8)
    alone = [search(StateEvaluator(robot, p, "tension-margin"), C_INIT, tra, 8) for p in poses]
    assert {s.found for s in alone} == {True, False}
    for a, b in zip(together, alone, strict=False):
        assert (a.found, a.bottleneck, a.blocked, a.explored) == (b.found, b.bottleneck, b.blocked, b.explored)
        assert [s.cables for s in a.states] == [s.cables for s in b.states]
