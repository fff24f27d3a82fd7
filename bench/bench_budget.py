"""Benchmark: planning cost against |C_init delta C_fin| and against the auto-pose settings, and the
budget stopping a plan that would run longer.

1. Reconfiguration at one pose (the centre of the frame, m_max 20) between two minimal-stable
   sets (drawn with a fixed seed; 8 cables, 10 for d > 16) whose symmetric difference has d
   cables on d different frame anchors: time, criterion evaluations, peak memory growth, with a
   budget of LIMIT_S.
2. The largest cases under the default budget (planner.budget_s): they stop within it.
3. Experiment 2 with --auto-pose for several auto_pose_spacing / auto_pose_radius settings.

Run: make bench (one core; numbers are medians of RUNS where it says so).
"""

import dataclasses
import resource
import time

import numpy as np
from common import ROBOT_FILE, SCENARIOS_FILE, pin_one_core

from cdpr_reconfig_ros.budget import Budget
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.scenario import load_scenario
from cdpr_reconfig_ros.stability.criterion import evaluate_configurations

CENTRE = Pose.of((2.7, 2.0, 1.83))
DIFFERENCES = (8, 10, 12, 14, 16, 18)
DEFAULT_BUDGET_CASES = (16, 18, 20)
LIMIT_S = 120.0
SEED = 3


def stable_sets(robot, size: int = 8, n: int = 4000) -> list[frozenset]:
    """Minimal-stable sets of ``size`` cables at the centre, one cable per frame anchor, each
    platform anchor used once (the first 8) or twice (beyond 8), from seeded draws."""
    rng = np.random.default_rng(SEED)
    sets = []
    platform = np.resize(np.arange(1, 9), size)
    for _ in range(n):
        frame = rng.choice(np.arange(1, 21), size, replace=False)
        sets.append(tuple(sorted(zip(frame.tolist(), rng.permutation(platform).tolist(), strict=False))))
    ok = evaluate_configurations(robot, sets, CENTRE.position).minimal_stable
    return [frozenset(s) for s, good in zip(sets, ok, strict=False) if good]


def pair_with_difference(sets: list[frozenset], d: int) -> tuple[frozenset, frozenset]:
    """Two sets whose symmetric difference has d cables on pairwise different frame anchors."""
    for a in sets:
        for b in sets:
            diff = a ^ b
            if len(diff) == d and len({f for f, _ in diff}) == d:
                return a, b
    raise SystemExit(f"no pair with |delta| = {d}")


def run(robot, a, b, budget: Budget):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    result = plan(robot, sorted(a), sorted(b), CENTRE, CENTRE, 20, budget=budget)
    grown = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    return time.perf_counter() - t0, result, grown


def difference_table(robot) -> None:
    sets = {8: stable_sets(robot, 8), 10: stable_sets(robot, 10)}
    pairs = {d: pair_with_difference(sets[8 if d <= 16 else 10], d) for d in DIFFERENCES + DEFAULT_BUDGET_CASES}
    print(f"| delta | time [s] | evaluations | peak memory growth [MB] | success (budget {LIMIT_S:g} s) |")
    print("|---|---|---|---|---|")
    for d in DIFFERENCES:
        t, result, grown = run(robot, *pairs[d], Budget(LIMIT_S, 10**9))
        print(f"| {d} | {t:.2f} | {result.states_explored} | {grown:.0f} | {result.success} |")
    print(f"\ndefault budget ({robot.planner.budget_s:g} s, {robot.planner.budget_evaluations} evaluations):")
    for d in DEFAULT_BUDGET_CASES:
        t, result, _ = run(robot, *pairs[d], Budget.of(robot.planner))
        print(f"delta {d}: returned after {t:.2f} s, success {result.success}: {result.message}")


def auto_pose_table(robot) -> None:
    sc = load_scenario(robot, SCENARIOS_FILE, "experiment_2")
    print("\n| auto_pose_spacing [m] | auto_pose_radius [m] | time [s] | evaluations | success |")
    print("|---|---|---|---|---|")
    for spacing, radius in ((0.1, 0.3), (0.05, 0.3), (0.025, 0.3), (0.1, 0.6), (0.05, 0.6)):
        settings = dataclasses.replace(robot.planner, auto_pose_spacing=spacing, auto_pose_radius=radius)
        variant = dataclasses.replace(robot, planner=settings)
        t0 = time.perf_counter()
        result = plan(
            variant,
            sc.initial,
            sc.final,
            sc.initial_pose,
            sc.final_pose,
            sc.max_cables,
            True,
            budget=Budget(LIMIT_S, 10**9),
        )
        print(
            f"| {spacing} | {radius} | {time.perf_counter() - t0:.2f} | {result.states_explored} | {result.success} |"
        )


def main() -> None:
    pin_one_core()
    robot = load_robot(ROBOT_FILE)
    difference_table(robot)
    auto_pose_table(robot)


if __name__ == "__main__":
    main()
