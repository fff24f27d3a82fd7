"""Synthetic radial workspaces for the hull check (no robot, no ROS), shared by the hull check
tests and their reports."""

import numpy as np
import trimesh

from cdpr_reconfig_ros.stability.workspace import Workspace


def radial_workspace(directions, faces, radii, start=(1.0, 2.0, 1.5), kind="minimal-stable"):
    """A Workspace whose hull joins ``start + radii[i] * directions[i]`` over ``faces`` (no robot)."""
    start = np.asarray(start, dtype=float)
    directions = np.asarray(directions, dtype=float)
    radii = np.asarray(radii, dtype=float)
    mesh = trimesh.Trimesh(start + radii[:, None] * directions, np.asarray(faces), process=False)
    return Workspace(
        mesh=mesh,
        kind=kind,
        cables=(),
        orientation=(0.0, 0.0, 0.0, 1.0),
        start=start,
        depth=0,
        tolerance=1e-3,
        directions=directions,
        distances=radii,
        hit_box=np.zeros(len(radii), bool),
        evaluations=0,
        time_s=0.0,
    )


def unit(v):
    """``v`` (..., 3) scaled to unit length along its last axis."""
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)
