"""The plant's Newton iteration away from a minimum (no ROS): where hess U is not positive
definite it still descends, and the equilibrium it reports is the physical one."""

import numpy as np
import pytest
from physics_cases import point_platform_robot
from scipy.spatial.transform import Rotation
from test_plant import bounds, load_of

from cdpr_reconfig_ros.plant import LABILE, CableSet, gradient_hessian, potential, solve_equilibrium


@pytest.mark.parametrize("tilt", [0.05, 0.3, 1.0])
def test_an_inverted_pendulum_tipped_off_its_balance_swings_down_to_hang(tilt):
    """One cable at platform anchor 11, 0.15 m below the centre of mass, started tilted by ``tilt``
    [rad] with the cable at its stretched length: hess U has a negative tilt eigenvalue there, a
    plain Newton step would climb back to the balance; the platform ends hanging upside down
    (centre of mass 0.15 m below the anchor point, the cable vertical), yaw free."""
    robot = point_platform_robot()
    a, b = np.array([[2.0, 1.5, 3.0]]), np.array([[0.0, 0.0, -0.15]])
    cables = CableSet(a, b, np.array([1.0]), robot.axial_stiffness)
    length = 1.0 * (1 + robot.mass * 9.81 / robot.axial_stiffness)
    rot = Rotation.from_rotvec([tilt, 0.0, 0.0]).as_matrix()
    start = a[0] - rot @ b[0] - [0.0, 0.0, length]
    assert np.linalg.eigvalsh(gradient_hessian(cables, load_of(robot), start, rot)[1])[0] < 0
    eq = solve_equilibrium(cables, load_of(robot), start, rot, bounds(robot))
    assert eq.status == LABILE, eq.message
    np.testing.assert_allclose(eq.position + eq.rotation @ b[0], a[0] - [0.0, 0.0, length], atol=1e-9)
    assert eq.rotation[2, 2] == pytest.approx(-1.0, abs=1e-9)  # turned over: the centre of mass below
    assert potential(cables, load_of(robot), eq.position, eq.rotation) < potential(cables, load_of(robot), start, rot)
