"""The Levenberg-Marquardt damping of the pose estimate is relative to the scale of J^T J (no ROS):
counting every cable twice doubles J^T J, J^T r and the cost, and must not change a step."""

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, cable_lengths
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.stability import forward_kinematics
from cdpr_reconfig_ros.stability.forward_kinematics import estimate_pose

TRUTH = np.asarray(R_INIT, float)


@pytest.mark.parametrize("iterations", [1, 2, 3])
@pytest.mark.parametrize("offset, angle", [(0.3, 0.3), (1.0, 2.0), (0.0, 2.5), (0.5, 3.0)])
def test_every_cable_counted_twice_takes_the_same_steps(robot, monkeypatch, iterations, offset, angle):
    """The first 1, 2 and 3 iterations (``MAX_ITERATIONS`` capped) from warm starts up to 3 rad off,
    where steps are rejected and the damping grows: the estimates from the cables and from the
    cables listed twice agree to rounding (1e-10; a damping not relative to the trace of J^T J
    would weigh 4 times less against the doubled J^T J)."""
    monkeypatch.setattr(forward_kinematics, "MAX_ITERATIONS", iterations)
    a, b = anchor_arrays(robot, C_INIT)
    lengths = cable_lengths(robot, C_INIT, TRUTH, np.eye(3))
    position = TRUTH + offset * np.array([1.0, -0.5, 0.3])
    rotation = Rotation.from_rotvec(angle * np.array([0.6, 0.8, 0.0])).as_matrix()
    once = estimate_pose(a, b, lengths, position, rotation)
    twice = estimate_pose(np.vstack([a, a]), np.vstack([b, b]), np.concatenate([lengths, lengths]), position, rotation)
    assert once.iterations == twice.iterations == iterations and not once.converged and not twice.converged
    np.testing.assert_allclose(twice.position, once.position, rtol=0, atol=1e-10)
    np.testing.assert_allclose(twice.rotation, once.rotation, rtol=0, atol=1e-10)
    np.testing.assert_allclose(twice.residuals, np.concatenate([once.residuals] * 2), rtol=0, atol=1e-10)
