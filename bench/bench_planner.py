"""Benchmark: planning time of the paper's experiments (Sec. 5) with the given poses and with
--auto-pose, as ratios to the paper's 99.39 s (experiment 1) and 102.52 s (experiment 2).

Target: each under 1 s on one core. Run: make bench
"""

from common import ROBOT_FILE, SCENARIOS_FILE, best_of, pin_one_core

from cdpr_reconfig_ros.planner import plan
from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.scenario import load_scenario

PAPER_SECONDS = {"experiment_1": 99.39, "experiment_2": 102.52}
RUNS = 3


def main() -> None:
    pin_one_core()
    robot = load_robot(ROBOT_FILE)
    for name, paper in PAPER_SECONDS.items():
        sc = load_scenario(robot, SCENARIOS_FILE, name)
        for auto in (False, True):
            t, result = best_of(
                lambda: plan(robot, sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables, auto), RUNS
            )
            print(
                f"{name} {'auto-pose' if auto else 'paper poses'}: best of {RUNS} {t:.3f} s "
                f"({t / paper:.4f} of the paper's {paper} s, {paper / t:,.0f}x faster); success {result.success}, "
                f"{result.states_explored} states, objective {result.objective} (target < 1 s)"
            )


if __name__ == "__main__":
    main()
