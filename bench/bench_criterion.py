"""Benchmark: poses per second of the full criterion (ranks, tensions, eigenvalues; Eqs. 10-17)
for the paper's C_init with the default force method, batched and one by one.

Target: >= 20,000 poses/s batched on one core. Run: make bench
"""

import numpy as np
from common import C_INIT, ROBOT_FILE, best_of, pin_one_core

from cdpr_reconfig_ros.criterion import evaluate_poses
from cdpr_reconfig_ros.robot import load_robot

N_BATCH, N_SINGLE, RUNS = 20_000, 500, 3


def main() -> None:
    pin_one_core()
    robot = load_robot(ROBOT_FILE)
    rng = np.random.default_rng(0)
    # poses around r_init (mostly feasible) and over the whole frame (mostly infeasible)
    sets = {
        "near r_init": rng.normal((1.35, 2.0, 1.83), 0.3, (N_BATCH, 3)),
        "whole frame": rng.uniform(robot.bounds_min + 0.2, robot.bounds_max - 0.2, (N_BATCH, 3)),
    }
    for label, poses in sets.items():
        t_batch, ev = best_of(lambda: evaluate_poses(robot, C_INIT, poses), RUNS)
        t_single, _ = best_of(lambda: [evaluate_poses(robot, C_INIT, p[None]) for p in poses[:N_SINGLE]], RUNS)
        print(
            f"C_init, {label} ({ev.minimal_stable.mean():.0%} minimal-stable, {ev.lp_fallbacks} LP fallbacks): "
            f"batch {N_BATCH / t_batch:,.0f} poses/s, one by one {N_SINGLE / t_single:,.0f} poses/s "
            f"(target >= 20,000 batched)"
        )


if __name__ == "__main__":
    main()
