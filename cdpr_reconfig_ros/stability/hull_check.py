"""Checking a workspace hull against the criterion it approximates (see :mod:`.workspace`).

A hull is exact only where the workspace is star-shaped from the start point (every segment from
the start to a boundary point lies in the workspace). After a hull is built this samples

* points inside the hull (uniform, seeded) and points on its faces: how many fail the criterion,
  and how deep [m] below the hull surface the deepest failing inside point lies;
* points along every ray from the start point to its vertex (2 to 9 per ray, at 10 % to 90 % of
  the way, RAY_SAMPLES in all at most where the depth allows): a failing one shows the workspace is
  not star-shaped from the start point (the ray leaves and re-enters it), so the hull may hold
  poses that are not in the workspace;
* a flat hull (mean thickness volume/area below the boundary tolerance): the criterion holds only
  on a set of measure zero for the configuration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from ..robot import RobotModel
from .criterion import evaluate_poses
from .workspace import Workspace, satisfies

INSIDE_SAMPLES = 2000  # points drawn inside the hull
FACE_SAMPLES = 1000  # points drawn on its faces
RAY_SAMPLES = 24_000  # points along the rays in all: 9 per ray up to depth 4, fewer (>= 2) beyond
MAX_DRAWS = 20  # rounds of bounding-box draws to find the inside points


@dataclass(frozen=True)
class HullCheck:
    """Samples of one hull tested against its criterion; depths in m."""

    inside_samples: int
    inside_failing: int
    worst_depth: float  # m below the hull surface of the deepest failing inside sample (0: none)
    face_samples: int
    face_failing: int
    rays_not_star_shaped: int  # directions along which a sample between start and vertex fails
    measure_zero: bool  # the hull is flat: the criterion holds on a set of measure zero
    warning: str | None

    def to_dict(self) -> dict:
        return {
            "inside_samples": self.inside_samples,
            "inside_failing": self.inside_failing,
            "worst_depth": self.worst_depth,
            "face_samples": self.face_samples,
            "face_failing": self.face_failing,
            "rays_not_star_shaped": self.rays_not_star_shaped,
            "measure_zero": self.measure_zero,
            "warning": self.warning,
        }


def _vertex_faces(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(V, k) the faces around each vertex, padded with -1."""
    order = np.argsort(faces.ravel(), kind="stable")
    vertex = faces.ravel()[order]
    counts = np.bincount(vertex, minlength=n_vertices)
    table = np.full((n_vertices, counts.max()), -1)
    slot = np.arange(len(vertex)) - np.repeat(np.cumsum(counts) - counts, counts)
    table[vertex, slot] = order // 3
    return table


def _containing_faces(ws: Workspace, directions: np.ndarray, inverse: np.ndarray) -> np.ndarray:
    """(N,) the icosphere face whose spherical triangle contains each unit direction: among the
    faces around the 3 nearest vertices, else (rarely) among all faces."""
    from scipy.spatial import cKDTree

    _, near = cKDTree(ws.directions).query(directions, k=3)
    candidates = _vertex_faces(ws.mesh.faces, len(ws.directions))[near].reshape(len(directions), -1)
    coeffs = np.einsum("ncij,nj->nci", inverse[candidates], directions).min(axis=2)
    coeffs[candidates < 0] = -np.inf
    best = np.argmax(coeffs, axis=1)
    face = candidates[np.arange(len(directions)), best]
    missed = np.flatnonzero(coeffs[np.arange(len(directions)), best] < -1e-9)
    for i in missed:  # no candidate contains it: search every face
        face[i] = int(np.argmax((inverse @ directions[i]).min(axis=1)))
    return face


def hull_distance(ws: Workspace, directions: np.ndarray) -> np.ndarray:
    """Distance [m] (N,) from the start point to the hull along unit ``directions`` (N, 3).

    The hull is radial: face f joins the vertices of the icosphere triangle f, so the ray in
    direction v crosses the face whose sphere triangle contains v, where v = M_f c with c >= 0
    (M_f the triangle's unit corner directions as columns)."""
    faces = ws.mesh.faces
    inverse = np.linalg.inv(ws.directions[faces].transpose(0, 2, 1))  # (F, 3, 3): c = inverse @ v
    points = ws.mesh.vertices[faces]  # (F, 3, 3) hull triangle corners [m]
    normals = np.cross(points[:, 1] - points[:, 0], points[:, 2] - points[:, 0])
    offsets = np.einsum("fk,fk->f", normals, points[:, 0] - ws.start)
    face = _containing_faces(ws, directions, inverse)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = offsets[face] / np.einsum("nk,nk->n", normals[face], directions)
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)


def _inside_points(ws: Workspace, n: int, rng: np.random.Generator) -> np.ndarray:
    """Up to ``n`` uniform points (k, 3) [m] inside the hull (bounding-box draws kept when inside)."""
    lo, hi = ws.mesh.bounds
    found = np.empty((0, 3))
    for _ in range(MAX_DRAWS):
        if len(found) >= n:
            break
        points = rng.uniform(lo, hi, size=(2 * n, 3))
        offset = points - ws.start
        radius = np.linalg.norm(offset, axis=1)
        keep = radius > 0.0
        points, offset, radius = points[keep], offset[keep], radius[keep]
        inside = radius < hull_distance(ws, offset / radius[:, None])
        found = np.vstack([found, points[inside]])
    return found[:n]


def _warning(ws: Workspace, inside_failing: int, inside: int, depth: float, rays: int, flat: bool) -> str | None:
    if flat:
        short = int(np.sum(ws.distances <= ws.tolerance))
        return (
            f"the criterion holds only on a set of measure zero for this configuration: the hull is flat "
            f"(volume {ws.volume:.3g} m^3), {short} of {len(ws.directions)} rays left the workspace within "
            f"the {ws.tolerance:g} m tolerance of the start point"
        )
    found = f"{inside_failing} of {inside} points sampled inside the hull fail the criterion, up to {depth:.3g} m deep"
    if rays:
        return (
            f"the workspace is not star-shaped from the start point ({rays} of {len(ws.directions)} rays "
            f"leave and re-enter it); {found}: the hull may hold poses outside the workspace"
        )
    if inside_failing and depth > ws.tolerance:
        return (
            f"{found}, more than the {ws.tolerance:g} m tolerance: the boundary curves between neighbouring "
            f"directions (a larger depth resolves it)"
        )
    return None


def check_hull(robot: RobotModel, ws: Workspace, seed: int = 0) -> HullCheck:
    """Sample the hull of ``ws`` against its criterion (module docstring)."""

    def ok(points: np.ndarray) -> np.ndarray:
        if not len(points):
            return np.zeros(0, bool)
        return satisfies(ws.kind, evaluate_poses(robot, ws.cables, points, ws.orientation))

    flat = bool(ws.volume <= ws.tolerance * ws.area)
    fractions = np.linspace(0.1, 0.9, max(2, min(9, RAY_SAMPLES // len(ws.directions))))
    rays = ws.start + (fractions[:, None, None] * ws.distances[None, :, None]) * ws.directions[None]
    not_star = int(np.sum(~ok(rays.reshape(-1, 3)).reshape(len(fractions), -1).all(axis=0)))
    if flat:
        return HullCheck(0, 0, 0.0, 0, 0, not_star, True, _warning(ws, 0, 0, 0.0, not_star, True))
    rng = np.random.default_rng(seed)
    with np.errstate(divide="ignore", invalid="ignore"):
        inside = _inside_points(ws, INSIDE_SAMPLES, rng)
        faces, _ = trimesh.sample.sample_surface(ws.mesh, FACE_SAMPLES, seed=seed)
    bad_inside = inside[~ok(inside)]
    depth = float(np.max(np.abs(trimesh.proximity.signed_distance(ws.mesh, bad_inside)))) if len(bad_inside) else 0.0
    face_failing = int(np.sum(~ok(np.asarray(faces))))
    warning = _warning(ws, len(bad_inside), len(inside), depth, not_star, False)
    return HullCheck(len(inside), len(bad_inside), depth, len(faces), face_failing, not_star, False, warning)
