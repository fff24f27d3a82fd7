"""Benchmark: planning time of the paper's experiments (Sec. 5) with the given poses and with
--auto-pose, the exact reference path of the criterion (SVD ranks) and the fast path side by
side, and as ratios to the paper's 99.39 s (experiment 1) and 102.52 s (experiment 2).

Targets on one core (issue 19): experiment 1 at the paper's poses < 0.01 s, experiment 2 with
--auto-pose < 0.05 s, every case < 1 s. Run: make bench
"""

from common import ROBOT_FILE, SCENARIOS_FILE, exact, fast_path, median_time, pin_one_core, side_by_side

from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.scenario import load_scenario

PAPER_SECONDS = {"experiment_1": 99.39, "experiment_2": 102.52}
TARGETS = {("experiment_1", False): "< 0.01 s", ("experiment_2", True): "< 0.05 s"}


def main() -> None:
    pin_one_core()
    print(fast_path())
    robot = load_robot(ROBOT_FILE)
    for name, paper in PAPER_SECONDS.items():
        sc = load_scenario(robot, SCENARIOS_FILE, name)
        for auto in (False, True):
            times, plans = {}, {}
            for path, model in (("reference", exact(robot)), ("fast", robot)):
                times[path], plans[path] = median_time(
                    lambda model=model, sc=sc, auto=auto: plan(
                        model, sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables, auto
                    )
                )
            result, t = plans["fast"], times["fast"]
            print(
                f"{name} {'auto-pose' if auto else 'paper poses'}: success {result.success}, bottleneck "
                f"{result.bottleneck} (reference {plans['reference'].bottleneck}), {result.states_explored} "
                f"evaluations, objective {result.objective}, {paper / t:,.0f}x faster than the paper's {paper} s"
            )
            print("  " + side_by_side("median of 5", times["reference"], t, "s", TARGETS.get((name, auto), "< 1 s")))


if __name__ == "__main__":
    main()
