"""Moves of the platform in a fixed configuration: the straight path between two poses.

Position interpolates linearly, orientation by slerp. A move is allowed only when the
configuration is minimal-stable (Eq. 17) at every sample of the path, samples at most
``spacing`` apart (default 1 cm) with both end poses included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..configuration import Configuration
from ..kinematics import Pose, slerp
from ..robot import RobotModel
from ..stability.criterion import BatchEvaluation, evaluate_poses


@dataclass(frozen=True)
class PathCheck:
    """Result of checking one configuration along one straight path."""

    ok: bool
    samples: int
    bottleneck: float  # smallest margin along the path (see BatchEvaluation.margin)
    first_failure: Pose | None  # first pose along the path that is not minimal-stable
    batch: BatchEvaluation


def path_samples(start: Pose, end: Pose, spacing: float) -> int:
    """Number of poses :func:`interpolate` makes: both ends and at most ``spacing`` [m] apart."""
    length = np.linalg.norm(np.asarray(end.position) - np.asarray(start.position))
    return max(2, int(np.ceil(length / spacing)) + 1)


def along(start: Pose, end: Pose, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) [m] and quaternions (n, 4) at the fractions ``s`` (n,) of the straight
    path start -> end: position linear, orientation slerp."""
    s = np.asarray(s, dtype=float)
    p0, p1 = np.asarray(start.position), np.asarray(end.position)
    positions = p0 + s[:, None] * (p1 - p0)
    if np.allclose(start.orientation, end.orientation):
        return positions, np.tile(start.orientation, (len(s), 1))
    return positions, slerp(start.orientation, end.orientation, s)


def interpolate(start: Pose, end: Pose, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) [m] and quaternions (n, 4) along the path, consecutive ones <= spacing apart."""
    return along(start, end, np.linspace(0.0, 1.0, path_samples(start, end, spacing)))


def midpoint(start: Pose, end: Pose) -> Pose:
    """The pose halfway along the straight path."""
    positions, quats = along(start, end, np.array([0.5]))
    return Pose.of(positions[0], quats[0])


def check_path(
    robot: RobotModel, cables: Configuration, start: Pose, end: Pose, spacing: float, objective: str
) -> PathCheck:
    """Is ``cables`` minimal-stable along the straight path start -> end?"""
    positions, quats = interpolate(start, end, spacing)
    batch = evaluate_poses(robot, cables, positions, quats)
    margin = batch.margin(objective)
    bad = np.flatnonzero(~batch.minimal_stable)
    first = None if not bad.size else Pose.of(positions[bad[0]], quats[bad[0]])
    return PathCheck(not bad.size, len(positions), float(margin.min()), first, batch)
