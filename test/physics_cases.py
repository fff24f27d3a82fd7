"""Robots and configurations shared by the physics tests (no ROS)."""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

from cdpr_reconfig_ros.robot import RobotModel, load_robot, robot_from_dict

ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILE = ROOT / "config" / "copacabana.yaml"

C_INIT = ((1, 1), (3, 2), (4, 3), (8, 4), (9, 5), (11, 6), (12, 7), (16, 8))
C_FIN = ((8, 1), (4, 2), (5, 3), (7, 4), (16, 5), (12, 6), (13, 7), (15, 8))
R_INIT = (1.35, 2.0, 1.83)
R_FIN = (4.05, 2.0, 1.83)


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
