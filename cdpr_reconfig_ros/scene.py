"""What a 3D view of the cell shows, as arrays (for RViz/Foxglove markers and plots): the frame
box edges, the anchors, the platform box and the cables coloured by tension. Units m, K0."""

from __future__ import annotations

import itertools

import numpy as np

from .configuration import anchor_arrays
from .kinematics import cables_at
from .robot import RobotModel

SLACK_GREY = (0.55, 0.55, 0.55, 1.0)


def box_edges(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 12 edges (12, 2, 3) of the axis-aligned box lo..hi [m]."""
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=False))))  # index bits: x, y, z
    pairs = [(i, j) for i, j in itertools.combinations(range(8), 2) if bin(i ^ j).count("1") == 1]
    return np.array([[corners[i], corners[j]] for i, j in pairs])


def platform_extent(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """Centre [m] and size [m] (3,) in KP of the box spanned by the platform anchors."""
    lo, hi = robot.platform_anchors.min(axis=0), robot.platform_anchors.max(axis=0)
    return 0.5 * (lo + hi), np.maximum(hi - lo, 0.01)


def tension_colour(tension: float, f_min: float, f_max: float) -> tuple[float, float, float, float]:
    """RGBA of a cable: grey when slack (below f_min), else blue (f_min) through green to red (f_max)."""
    if tension < f_min:
        return SLACK_GREY
    t = min(max((tension - f_min) / (f_max - f_min), 0.0), 1.0)
    return (min(1.0, 2.0 * t), 1.0 - abs(2.0 * t - 1.0), max(0.0, 1.0 - 2.0 * t), 1.0)


def cable_segments(robot: RobotModel, cables, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Segments (m, 2, 3) [m] from each cable's frame anchor to its platform anchor at the pose."""
    if not cables:
        return np.zeros((0, 2, 3))
    a, b = anchor_arrays(robot, cables)
    return np.stack([a, position + cables_at(a, b, position, rotation)[2]], axis=1)
