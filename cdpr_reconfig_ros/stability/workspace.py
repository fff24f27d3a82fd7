"""Stable and minimal-stable workspaces (Eqs. 16-17) as triangulated hulls, and Eq. (19).

The workspace of one configuration at one constant platform orientation is the set of platform
positions r [m] (K0) whose pose satisfies the criterion: minimal-stable (Eq. 17) or stable
(Eq. 16), see :mod:`.criterion`. As in the paper (Sec. 3.5) it is captured with the line-search
and triangulation approach of Pott et al. (2018): from a start point inside, every direction of a
subdivided icosphere is searched for the boundary by bisection, and the boundary points, joined
by the sphere's triangles, form a closed mesh. The frame box (``robot.bounds_min/max``) bounds
every ray: a platform outside it is not a pose.

The hull is exact only for a workspace that is star-shaped with respect to the start point and
whose boundary is smooth between neighbouring directions. It misses holes and any part of the
workspace that a ray reaches only after leaving it once (the bisection finds one crossing), and
a flat triangle can cut off or add a sliver where the boundary curves between its vertices.
Every vertex is a pose that was evaluated and satisfies the criterion (or the box exit point of
a ray along which the criterion held at the box).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from .. import configuration as cfg
from ..choices import KINDS
from ..errors import InputError
from ..kinematics import unit_quaternion
from ..robot import RobotModel
from .criterion import BatchEvaluation, evaluate_poses

MAX_DEPTH = 6  # 40962 directions
EXPORT_SUFFIXES = (".stl", ".ply", ".glb")
START_GRID = 11  # candidate start points per axis of the frame box


@dataclass
class Workspace:
    """A workspace hull W_s (Eq. 16) or W_ms (Eq. 17) at a constant orientation.

    ``directions`` (D, 3) are unit vectors from ``start`` [m]; ``distances`` (D,) [m] the boundary
    along each, vertex i of ``mesh`` being ``start + distances[i] * directions[i]``;
    ``hit_box`` (D,) marks rays that ended on the frame box with the criterion still holding.
    """

    mesh: trimesh.Trimesh
    kind: str
    cables: cfg.Configuration
    orientation: tuple[float, ...]  # x, y, z, w
    start: np.ndarray  # (3,) m
    depth: int
    tolerance: float  # m
    directions: np.ndarray  # (D, 3)
    distances: np.ndarray  # (D,) m
    hit_box: np.ndarray  # (D,) bool
    evaluations: int  # criterion evaluations (poses)
    time_s: float  # wall-clock time of the computation [s]
    output: str | None = field(default=None)  # last file written by :meth:`export`

    @property
    def volume(self) -> float:
        """Enclosed volume [m^3] (0 for a flat hull, without trimesh's division warnings)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(self.mesh.volume)

    @property
    def area(self) -> float:
        """Surface area [m^2]."""
        return float(self.mesh.area)

    def contains(self, points) -> np.ndarray:
        """Whether positions (N, 3) or (3,) [m] lie inside the hull; (N,) bool."""
        return self.mesh.contains(np.atleast_2d(np.asarray(points, dtype=float)))

    def intersects(self, other: Workspace) -> bool:
        """Whether this hull and ``other`` overlap: the negation of Eq. (19).

        Two closed surfaces overlap exactly when a vertex of one lies inside the other or an edge
        of one crosses a triangle of the other, so both are tested in both directions; for the
        two polyhedra this is exact up to floating point (hulls that only touch, e.g. along a
        shared face of the frame box, may be reported either way). It answers for the hulls, not
        the true sets: where a workspace is not star-shaped from its start point, or curves
        between neighbouring directions, the hull misses or adds volume (module docstring), so an
        overlap inside such a region is missed or invented. Compare hulls of the same
        orientation; at different orientations the sets live in different slices of SE(3).
        """
        if np.any(self.contains(other.mesh.vertices)) or np.any(other.contains(self.mesh.vertices)):
            return True
        return _edges_cross(self.mesh, other.mesh) or _edges_cross(other.mesh, self.mesh)

    def export(self, path) -> Path:
        """Write the mesh as STL, PLY or GLB (chosen by the suffix); returns the path."""
        path = export_path(path)
        try:
            self.mesh.export(path)
        except OSError as exc:
            raise InputError("output", f"cannot write {path}: {exc.strerror}") from None
        self.output = str(path)
        return path

    def to_dict(self) -> dict:
        """JSON object of ``cdpr-reconfig workspace``."""
        return {
            "kind": self.kind,
            "cables": [list(c) for c in self.cables],
            "orientation": list(self.orientation),
            "volume": self.volume,
            "area": self.area,
            "start_point": self.start.tolist(),
            "depth": self.depth,
            "directions": len(self.directions),
            "tolerance": self.tolerance,
            "rays_on_frame_box": int(self.hit_box.sum()),
            "evaluations": self.evaluations,
            "time_s": self.time_s,
            "output": self.output,
        }


def export_path(path) -> Path:
    """``path`` as a Path if its suffix is one :meth:`Workspace.export` writes, else InputError."""
    path = Path(path)
    if path.suffix.lower() not in EXPORT_SUFFIXES:
        raise InputError("output", f"unsupported suffix {path.suffix!r} (use {', '.join(EXPORT_SUFFIXES)})")
    return path


def _edges_cross(a: trimesh.Trimesh, b: trimesh.Trimesh) -> bool:
    """Whether an edge of ``a`` crosses a triangle of ``b`` (ray test clipped to the edge length)."""
    edges = a.vertices[a.edges_unique]
    vec = edges[:, 1] - edges[:, 0]
    length = np.linalg.norm(vec, axis=1)
    keep = length > 0.0
    origins, dirs, length = edges[keep, 0], vec[keep] / length[keep, None], length[keep]
    loc, ray, _ = b.ray.intersects_location(origins, dirs, multiple_hits=True)
    if len(ray) == 0:
        return False
    t = np.einsum("ij,ij->i", loc - origins[ray], dirs[ray])
    return bool(np.any(t <= length[ray]))


def satisfies(kind: str, batch: BatchEvaluation) -> np.ndarray:
    """(N,) bool: the batch's poses meet the workspace criterion ``kind``."""
    return batch.stable if kind == "stable" else batch.minimal_stable


def box_exit_distance(start: np.ndarray, directions: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance [m] (D,) from ``start`` (inside the box [lo, hi]) along unit ``directions`` (D, 3) to the box."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(directions > 0, (hi - start) / directions, (lo - start) / directions)
    return np.where(directions == 0, np.inf, t).min(axis=1)


def find_start(robot: RobotModel, cables: cfg.Configuration, orientation=None, kind: str = "minimal-stable"):
    """A start point [m] (3,) satisfying the criterion, and the number of poses evaluated.

    The centroid of the configuration's frame anchors (clipped to the frame box) when it satisfies
    the criterion; otherwise, from the cell centres of a START_GRID^3 grid over the frame box
    (evaluated in one batch), the satisfying one farthest from every failing one and from the box
    faces, i.e. the most central, ties going to the one nearest the centroid.
    """
    a, _ = cfg.anchor_arrays(robot, cables)
    lo, hi = robot.bounds_min, robot.bounds_max
    centroid = np.clip(a.mean(axis=0), lo, hi)
    if satisfies(kind, evaluate_poses(robot, cables, centroid[None], orientation))[0]:
        return centroid, 1
    axes = [lo[k] + (np.arange(START_GRID) + 0.5) * (hi[k] - lo[k]) / START_GRID for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    ok = satisfies(kind, evaluate_poses(robot, cables, grid, orientation))
    if not ok.any():
        raise InputError(
            "start",
            f"no {kind} pose found for {cfg.format_cables(cables)} at the anchor centroid or on a "
            f"{START_GRID}^3 grid over the frame box; give a start point",
        )
    good, bad = grid[ok], grid[~ok]
    clearance = np.minimum((good - lo).min(axis=1), (hi - good).min(axis=1))
    if len(bad):
        clearance = np.minimum(clearance, np.linalg.norm(good[:, None] - bad[None], axis=2).min(axis=1))
    order = np.lexsort((np.linalg.norm(good - centroid, axis=1), -np.round(clearance, 9)))
    return good[order[0]], 1 + len(grid)


def compute_workspace(
    robot: RobotModel,
    cables: cfg.Configuration,
    orientation=None,
    kind: str = "minimal-stable",
    depth: int = 3,
    tolerance: float = 1e-3,
    start=None,
) -> Workspace:
    """Hull of W_ms (Eq. 17, ``kind="minimal-stable"``) or W_s (Eq. 16, ``"stable"``).

    orientation: platform quaternion (x, y, z, w), constant over the workspace (None: identity).
    depth: icosphere subdivisions, 10 * 4^depth + 2 directions (3: 642). tolerance [m]: every
    boundary is bracketed to within it, the vertex being the satisfying end of the bracket.
    start [m]: a position satisfying the criterion (default: :func:`find_start`).
    All rays are bisected together, one batched criterion call per step.
    """
    t0 = time.perf_counter()
    cables = cfg.validate(robot, cables)
    if kind not in KINDS:
        raise InputError("kind", f"must be one of {', '.join(KINDS)}, got {kind!r}")
    if isinstance(depth, bool) or not isinstance(depth, (int, np.integer)) or not 0 <= depth <= MAX_DEPTH:
        raise InputError("depth", f"must be an integer in 0..{MAX_DEPTH}, got {depth!r}")
    lo, hi = robot.bounds_min, robot.bounds_max
    size = float(np.min(hi - lo))
    number = isinstance(tolerance, (int, float)) and not isinstance(tolerance, bool)
    if not (number and np.isfinite(tolerance) and 0 < tolerance < size):
        raise InputError("tolerance", f"must be a length in (0, {size:g}) m, got {tolerance!r}")
    q = (0.0, 0.0, 0.0, 1.0) if orientation is None else unit_quaternion(orientation)

    def ok(points: np.ndarray) -> np.ndarray:
        return satisfies(kind, evaluate_poses(robot, cables, points, orientation))

    if start is None:
        start, evaluations = find_start(robot, cables, orientation, kind)
    else:
        start = np.asarray(start, dtype=float)
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise InputError("start", f"expected a position x,y,z [m], got {start.tolist()}")
        if np.any(start < lo) or np.any(start > hi):
            raise InputError("start", f"{start.tolist()} is outside the frame box {lo.tolist()}..{hi.tolist()}")
        if not ok(start[None])[0]:
            raise InputError("start", f"{start.tolist()} is not {kind} for {cfg.format_cables(cables)}")
        evaluations = 1

    sphere = trimesh.creation.icosphere(subdivisions=depth)
    directions = np.asarray(sphere.vertices) / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    t_box = box_exit_distance(start, directions, lo, hi)
    hit_box = ok(start + t_box[:, None] * directions)
    evaluations += len(directions)
    inner = np.where(hit_box, t_box, 0.0)  # satisfying end of the bracket
    outer = t_box.copy()  # failing end (or the box)
    active = np.flatnonzero(~hit_box & (outer - inner > tolerance))
    while active.size:
        mid = 0.5 * (inner[active] + outer[active])
        good = ok(start + mid[:, None] * directions[active])
        evaluations += active.size
        inner[active[good]] = mid[good]
        outer[active[~good]] = mid[~good]
        active = active[outer[active] - inner[active] > tolerance]

    mesh = trimesh.Trimesh(start + inner[:, None] * directions, sphere.faces, process=False)
    return Workspace(
        mesh=mesh,
        kind=kind,
        cables=cables,
        orientation=q,
        start=start,
        depth=depth,
        tolerance=float(tolerance),
        directions=directions,
        distances=inner,
        hit_box=hit_box,
        evaluations=evaluations,
        time_s=time.perf_counter() - t0,
    )
