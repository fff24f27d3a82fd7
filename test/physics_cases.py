"""Robots, configurations and poses shared by the physics tests (no ROS)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.robot import RobotModel, load_robot, robot_from_dict

ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILE = ROOT / "config" / "copacabana.yaml"

C_INIT = ((1, 1), (3, 2), (4, 3), (8, 4), (9, 5), (11, 6), (12, 7), (16, 8))
C_FIN = ((8, 1), (4, 2), (5, 3), (7, 4), (16, 5), (12, 6), (13, 7), (15, 8))
R_INIT = (1.35, 2.0, 1.83)
R_FIN = (4.05, 2.0, 1.83)

# (start pose, end pose) in C_init: both ends minimal-stable, the straight path between them not.
UNSTABLE_MIDDLE = {
    "translation": (Pose.of((0.59, 3.146, 3.377)), Pose.of((0.535, 0.569, 3.298))),
    "with a rotation": (  # back, turning 0.2 rad about x on the way
        Pose.of((0.535, 0.569, 3.298), Rotation.from_euler("x", 0.2).as_quat()),
        Pose.of((0.59, 3.146, 3.377)),
    ),
}


def reference_robot() -> RobotModel:
    return load_robot(ROBOT_FILE)


def reference_dict() -> dict:
    return yaml.safe_load(ROBOT_FILE.read_text())


def with_value(data, path, value):
    """Copy of nested ``data`` with the key at ``path`` set to ``value`` (deleted for KeyError)."""
    data = copy.deepcopy(data)
    *head, last = path
    node = data
    for key in head:
        node = node[key]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return data


def variant(**changes) -> RobotModel:
    """The reference robot with top-level sections updated, e.g. variant(platform={...})."""
    data = copy.deepcopy(reference_dict())
    for section, values in changes.items():
        if isinstance(values, dict) and isinstance(data.get(section), dict):
            data[section].update(values)
        else:
            data[section] = values
    return robot_from_dict(data)


def point_platform_robot() -> RobotModel:
    """Reference frame with extra platform anchors at the centre (9), 0.15 m above (10) and below (11)."""
    anchors = dict(reference_dict()["platform"]["anchors"])
    anchors.update({9: [0.0, 0.0, 0.0], 10: [0.0, 0.0, 0.15], 11: [0.0, 0.0, -0.15]})
    return variant(platform={"anchors": anchors})


def planar_robot() -> RobotModel:
    """All anchors in the x-z plane y = 0: a planar robot embedded in 6-DOF (rank <= 3)."""
    return robot_from_dict(
        {
            "name": "planar",
            "frame": {
                "anchors": {1: [0, 0, 0], 2: [4, 0, 0], 3: [4, 0, 3], 4: [0, 0, 3]},
                "bounds": {"min": [0, -1, 0], "max": [4, 1, 3]},
            },
            "platform": {
                "mass": 10.0,
                "anchors": {1: [-0.2, 0, -0.1], 2: [0.2, 0, -0.1], 3: [0.2, 0, 0.1], 4: [-0.2, 0, 0.1]},
            },
            "cables": {"force_min": 5, "force_max": 1600, "youngs_modulus": 9e10, "diameter": 0.006, "max_cables": 4},
        }
    )


# -- the cable geometry from first principles (Eq. 1-3), no project code but the anchor lookup ----
def _cable_vectors(robot, cables, position, rotation):
    """Vectors platform anchor -> frame anchor (m, 3) [m] and the rotated platform anchors R b_i."""
    a, b = anchor_arrays(robot, cables)
    rb = b @ np.asarray(rotation).T
    return a - np.asarray(position) - rb, rb


def cable_lengths(robot, cables, position, rotation) -> np.ndarray:
    """Straight-line cable lengths (m,) [m] at the pose (rotation matrix)."""
    return np.linalg.norm(_cable_vectors(robot, cables, position, rotation)[0], axis=1)


def structure_matrix(robot, cables, position, rotation) -> np.ndarray:
    """A^T (6, m): the unit vectors u_i platform -> frame and their moments R b_i x u_i."""
    vec, rb = _cable_vectors(robot, cables, position, rotation)
    u = vec / np.linalg.norm(vec, axis=1)[:, None]
    return np.vstack([u.T, np.cross(rb, u).T])
