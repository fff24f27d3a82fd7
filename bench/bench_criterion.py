"""Benchmark: poses per second of the full criterion (ranks, tensions, eigenvalues; Eqs. 10-17)
for the paper's C_init with the default force method, batched and one by one, the exact
reference path (SVD ranks) and the fast path side by side.

Target: >= 300,000 poses/s batched on one core (20,000 poses; issue 19). Run: make bench
"""

import numpy as np
from common import C_INIT, ROBOT_FILE, exact, fast_path, median_time, pin_one_core, side_by_side

from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.stability.criterion import evaluate_poses

N_BATCH, N_SINGLE = 20_000, 500


def main() -> None:
    pin_one_core()
    print(fast_path())
    robot = load_robot(ROBOT_FILE)
    rng = np.random.default_rng(0)
    # poses around r_init (mostly feasible) and over the whole frame (mostly infeasible)
    sets = {
        "near r_init": rng.normal((1.35, 2.0, 1.83), 0.3, (N_BATCH, 3)),
        "whole frame": rng.uniform(robot.bounds_min + 0.2, robot.bounds_max - 0.2, (N_BATCH, 3)),
    }
    for label, poses in sets.items():
        rates = {}
        for path, model in (("reference", exact(robot)), ("fast", robot)):
            t_batch, ev = median_time(lambda model=model, poses=poses: evaluate_poses(model, C_INIT, poses))
            t_single, _ = median_time(
                lambda model=model, poses=poses: [evaluate_poses(model, C_INIT, p[None]) for p in poses[:N_SINGLE]]
            )
            rates[path] = (N_BATCH / t_batch, N_SINGLE / t_single, ev)
        ref, fast = rates["reference"], rates["fast"]
        same = np.array_equal(ref[2].code, fast[2].code)
        print(
            f"C_init, {label} ({fast[2].minimal_stable.mean():.0%} minimal-stable, {fast[2].lp_fallbacks} LP "
            f"fallbacks, same classes as the reference: {same}, max tension difference "
            f"{np.abs(ref[2].tensions - fast[2].tensions).max():.1e} N)"
        )
        print("  " + side_by_side("batch", ref[0], fast[0], "poses/s", ">= 300,000", rate=True))
        print("  " + side_by_side("one by one", ref[1], fast[1], "poses/s", "none", rate=True))


if __name__ == "__main__":
    main()
