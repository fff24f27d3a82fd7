"""The transition heuristic of Eq. (26) as a library (no ROS): distances from the mean frame
anchor of the union, and the number of tie-break variants offered."""

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT

from cdpr_reconfig_ros.planning.transition import anchor_distances, transition_candidates


def test_distances_are_from_the_mean_frame_anchor(robot):
    """Frame anchors 1 (0, 0, 0) and 13 (5.4, 4, 3.66): both half the frame's diagonal from their mean."""
    np.testing.assert_allclose(anchor_distances(robot, ((1, 1), (13, 2))), [np.linalg.norm([2.7, 2.0, 1.83])] * 2)


@pytest.mark.parametrize("limit", [1, 2, 5])
def test_as_many_distinct_variants_as_asked_for(robot, limit):
    found = transition_candidates(robot, C_INIT, C_FIN, 12, robot.planner.seed, limit)
    assert len(found) == limit and len(set(found)) == limit
    assert all(len(c) == 12 and len({a for a, _ in c}) == 12 for c in found)  # one cable per frame anchor
