"""Random cable sets and poses for the criterion's paths (no ROS), shared by the criterion path
and batch tests, and the result fields both paths must agree on exactly."""

import numpy as np
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.configuration import anchor_arrays

FIELDS = ("code", "rank", "rank_extended", "solvable", "degenerate", "tensions_feasible")


def random_cases(robot, rng, count, sizes, degenerate_share=0.05):
    """(sets, positions (N, 3), rotations (N, 3, 3)): random sets of the given sizes, poses in the
    frame box, a share of them placed so that the first cable has zero length."""
    cables = [(a, b) for a in robot.frame_ids for b in robot.platform_ids]
    sets = []
    for m in rng.choice(sizes, count):
        pick = rng.choice(len(cables), size=min(int(m), len(cables)), replace=False)
        sets.append(tuple(cables[i] for i in pick))
    positions = rng.uniform(robot.bounds_min, robot.bounds_max, (count, 3))
    rotations = Rotation.from_rotvec(rng.normal(0.0, 0.15, (count, 3))).as_matrix()
    for i in np.flatnonzero(rng.random(count) < degenerate_share):
        a, b = anchor_arrays(robot, sets[i][:1])
        positions[i] = a[0] - rotations[i] @ b[0]
    return sets, positions, rotations
