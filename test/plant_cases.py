"""The simulated plant's inputs from the criterion (no ROS), shared by the plant tests: cables
whose unstretched lengths give the criterion's tensions at a pose, the platform's load, the
solver's position bounds."""

import numpy as np
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.cell.plant import CableSet, Load, unstretched_for
from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.stability.criterion import check


def planned(robot, cables, position, orientation=(0, 0, 0, 1)):
    """CableSet with l0 from the criterion's tensions at the pose, and those tensions."""
    res = check(robot, cables, position, orientation)
    assert res.minimal_stable, res.reason
    a, b = anchor_arrays(robot, cables)
    rot = Rotation.from_quat(orientation).as_matrix()
    lengths = np.linalg.norm(a - np.asarray(position) - b @ rot.T, axis=1)
    l0 = unstretched_for(lengths, res.tensions, robot.axial_stiffness)
    return CableSet(a, b, l0, robot.axial_stiffness), np.array(res.tensions), rot


def load_of(robot):
    """The platform's gravity wrench at its centre of mass."""
    return Load(robot.gravity_wrench(), robot.center_of_mass)


def bounds(robot):
    """The solver's position bounds [m]: the frame box grown by 1 m."""
    return robot.bounds_min - 1.0, robot.bounds_max + 1.0
