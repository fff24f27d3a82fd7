"""Benchmark: forward kinematics (pose from the eight cable lengths of C_init), warm-started from
a pose 1 mm / 1 mrad off, as the planner node does on every winch-state message (target < 1 ms).

Run: make bench
"""

import numpy as np
from common import C_INIT, R_INIT, ROBOT_FILE, median_time, pin_one_core

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.kinematics import rotation_vector_matrix
from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.stability.forward_kinematics import estimate_pose

CALLS = 1000


def main() -> None:
    pin_one_core()
    robot = load_robot(ROBOT_FILE)
    a, b = anchor_arrays(robot, C_INIT)
    truth = np.asarray(R_INIT)
    lengths = np.linalg.norm(a - truth - b, axis=1)
    start_r, start_rot = truth + 1e-3, rotation_vector_matrix(np.full(3, 1e-3))
    t, est = median_time(lambda: [estimate_pose(a, b, lengths, start_r, start_rot) for _ in range(CALLS)][-1])
    print(
        f"forward kinematics, 8 cables, warm start 1 mm / 1 mrad off: {t / CALLS * 1e3:.3f} ms per estimate, "
        f"{est.iterations} iterations, error {np.linalg.norm(est.position - truth):.1e} m (target < 1 ms)"
    )


if __name__ == "__main__":
    main()
