"""Kinematics of the vector loop (Eq. 1) and the structure matrix (Eq. 3), batched.

Shapes: N poses (or N cable sets at one pose) times m cables. Cable vector
l_i = a_i - r - R b_i points from the platform anchor to the frame anchor, u_i = l_i/|l_i|, and
the wrench of cable tensions f on the platform is A^T f with columns [u_i; (R b_i) x u_i] (Eq. 3),
moments about the platform origin r. Padded cables (``mask`` False) get zero columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError

MIN_CABLE_LENGTH = 1e-9  # m: a shorter cable has no direction; the pose is degenerate


@dataclass(frozen=True)
class Pose:
    """Platform pose: position [m] of the platform origin in K0, orientation quaternion (x, y, z, w)."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    @classmethod
    def of(cls, position, orientation=None) -> Pose:
        q = (0.0, 0.0, 0.0, 1.0) if orientation is None else unit_quaternion(orientation)
        return cls(tuple(float(x) for x in position), q)

    @classmethod
    def of_matrix(cls, position, rotation: np.ndarray) -> Pose:
        """The pose of a position [m] and a rotation matrix (3, 3)."""
        from scipy.spatial.transform import Rotation

        return cls.of(position, Rotation.from_matrix(rotation).as_quat())


def unit_quaternion(q, field: str = "orientation") -> tuple[float, float, float, float]:
    """Validated quaternion (x, y, z, w): 4 finite numbers, norm within 1e-3 of 1, normalised."""
    q = np.asarray(q, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise InputError(field, f"expected 4 finite numbers qx,qy,qz,qw, got {q.tolist()}")
    n = np.linalg.norm(q)
    if abs(n - 1.0) > 1e-3:
        raise InputError(field, f"must be a unit quaternion (norm {n:.6g})")
    return tuple(float(x) for x in q / n)


def quaternion_to_matrix(q, field: str = "orientation") -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w), validated by :func:`unit_quaternion`."""
    x, y, z, w = unit_quaternion(q, field)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices [v]x of shape (..., 3, 3) for vectors (..., 3)."""
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotation_vector_matrix(theta: np.ndarray) -> np.ndarray:
    """exp([theta]x) (3, 3) for a rotation vector theta [rad] (Rodrigues' formula)."""
    angle = float(np.linalg.norm(theta))
    k = skew(np.asarray(theta, dtype=float))
    if angle < 1e-12:
        return np.eye(3) + k
    return np.eye(3) + np.sin(angle) / angle * k + (1.0 - np.cos(angle)) / angle**2 * (k @ k)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (..., 3), broadcast; np.cross without its per-call overhead."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def cables_at(frame_anchors: np.ndarray, platform_anchors: np.ndarray, position, rotation: np.ndarray):
    """Eq. (1) at one pose, unbatched: lengths l (m,) [m], unit vectors u (m, 3) from platform to
    frame anchor, and moment arms p = R b (m, 3) [m] of anchors a (m, 3) in K0 and b (m, 3) in KP."""
    arms = platform_anchors @ np.asarray(rotation).T
    vec = frame_anchors - np.asarray(position, dtype=float) - arms
    lengths = np.sqrt((vec * vec).sum(axis=1))  # np.linalg.norm(vec, axis=1) without its overhead
    return lengths, vec / np.maximum(lengths, 1e-12)[:, None], arms


@dataclass(frozen=True)
class CableGeometry:
    """Batched cable geometry at N poses: lengths (N, m) [m], unit vectors and moment arms (N, m, 3)."""

    lengths: np.ndarray  # l_i [m]; 0 for padded cables
    unit_vectors: np.ndarray  # u_i in K0; 0 for padded cables
    moment_arms: np.ndarray  # p_i = R b_i [m] in K0
    moments: np.ndarray  # p_i x u_i [m], the moment rows of A^T
    mask: np.ndarray  # (N, m) bool: cable present
    degenerate: np.ndarray  # (N,) bool: a present cable is shorter than MIN_CABLE_LENGTH

    def take(self, idx: np.ndarray) -> CableGeometry:
        """The poses ``idx`` of the batch."""
        return CableGeometry(
            self.lengths[idx],
            self.unit_vectors[idx],
            self.moment_arms[idx],
            self.moments[idx],
            self.mask[idx],
            self.degenerate[idx],
        )

    @property
    def structure_matrix(self) -> np.ndarray:
        """A^T (N, 6, m) of Eq. (3)."""
        return np.concatenate([self.unit_vectors, self.moments], axis=2).transpose(0, 2, 1)


def cable_geometry(
    frame_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
    mask: np.ndarray | None = None,
) -> CableGeometry:
    """Evaluate Eq. (1) for N poses.

    frame_anchors a (N, m, 3) or (m, 3) in K0 [m]; platform_anchors b likewise in KP [m];
    positions r (N, 3) [m]; rotations R (N, 3, 3) or (3, 3).
    """
    r = np.atleast_2d(np.asarray(positions, dtype=float))
    n = r.shape[0]
    # a shared rotation and shared anchors (a workspace, a path) rotate the m anchors once
    rot = np.asarray(rotations, dtype=float)
    p = np.asarray(platform_anchors, dtype=float) @ rot.swapaxes(-1, -2)
    p = np.broadcast_to(p, (n,) + p.shape[-2:])
    vec = frame_anchors - r[:, None, :] - p
    mask = np.ones(vec.shape[:2], dtype=bool) if mask is None else np.broadcast_to(mask, vec.shape[:2])
    lengths = np.sqrt(np.sum(vec * vec, axis=2)) * mask
    short = mask & (lengths < MIN_CABLE_LENGTH)
    keep = mask & ~short
    u = vec / np.where(keep, lengths, 1.0)[..., None]
    u *= keep[..., None]
    p = p * mask[..., None]
    return CableGeometry(lengths, u, p, cross(p, u), mask, short.any(axis=1))


def external_wrench(force: np.ndarray, rotations: np.ndarray, center_of_mass: np.ndarray) -> np.ndarray:
    """Wrench w_P (N, 6) of a force [N] (K0) acting at the centre of mass c (KP): [F; (R c) x F]."""
    rot = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    arm = rot @ center_of_mass
    f = np.broadcast_to(force, arm.shape)
    return np.concatenate([f, cross(arm, f)], axis=1)
