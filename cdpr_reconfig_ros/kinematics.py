"""Kinematics of the vector loop (Eq. 1) and the structure matrix (Eq. 3), batched.

Shapes: N poses (or N cable sets at one pose) times m cables. Cable vector
l_i = a_i - r - R b_i points from the platform anchor to the frame anchor, u_i = l_i/|l_i|, and
the wrench of cable tensions f on the platform is A^T f with columns [u_i; (R b_i) x u_i] (Eq. 3),
moments about the platform origin r. Padded cables (``mask`` False) get zero columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

MIN_CABLE_LENGTH = 1e-9  # m: a shorter cable has no direction; the pose is degenerate


@dataclass(frozen=True)
class Pose:
    """Platform pose: position [m] of the platform origin in K0, orientation quaternion (x, y, z, w)."""

    position: tuple[float, ...]  # (x, y, z)
    orientation: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)

    @classmethod
    def of(cls, position, orientation=None) -> Pose:
        q = (0.0, 0.0, 0.0, 1.0) if orientation is None else unit_quaternion(orientation)
        return cls(tuple(float(x) for x in position), q)

    @classmethod
    def of_matrix(cls, position, rotation: np.ndarray) -> Pose:
        """The pose of a position [m] and a rotation matrix (3, 3)."""
        return cls.of(position, matrix_to_quaternion(rotation))


def unit_quaternion(q, field: str = "orientation") -> tuple[float, ...]:
    """Validated quaternion (x, y, z, w): 4 finite numbers, norm within 1e-3 of 1, normalised."""
    q = np.asarray(q, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise InputError(field, f"expected 4 finite numbers qx,qy,qz,qw, got {q.tolist()}")
    n = np.linalg.norm(q)
    if abs(n - 1.0) > 1e-3:
        raise InputError(field, f"must be a unit quaternion (norm {n:.6g})")
    x, y, z, w = (float(v) for v in q / n)
    return x, y, z, w


def quaternion_to_matrix(q, field: str = "orientation") -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w), validated by :func:`unit_quaternion`."""
    return np.array(_rotation_rows(*unit_quaternion(q, field)))


def quaternions_to_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of quaternions (n, 4) (x, y, z, w), normalised, not validated."""
    q = np.asarray(q, dtype=float)
    out = np.empty((len(q), 3, 3))
    for i, row in enumerate(_rotation_rows(*(q / np.linalg.norm(q, axis=1, keepdims=True)).T)):
        for j, entry in enumerate(row):
            out[:, i, j] = entry
    return out


def _rotation_rows(x, y, z, w) -> list:
    """The 3 x 3 entries of the rotation of the unit quaternion (x, y, z, w) (numbers or arrays)."""
    xx, yy, zz, xy, xz, yz, xw, yw, zw = x * x, y * y, z * z, x * y, x * z, y * z, x * w, y * w, z * w
    return [
        [1 - 2 * (yy + zz), 2 * (xy - zw), 2 * (xz + yw)],
        [2 * (xy + zw), 1 - 2 * (xx + zz), 2 * (yz - xw)],
        [2 * (xz - yw), 2 * (yz + xw), 1 - 2 * (xx + yy)],
    ]


def matrix_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) (x, y, z, w) of a rotation matrix (3, 3): Shepperd's method, the largest
    of trace and diagonal picks the well-conditioned formula (the same choice and sign as scipy's
    ``Rotation.from_matrix``)."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2], trace]))
    q = np.empty(4)
    if i == 3:
        q[:] = m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], 1.0 + trace
    else:
        j, k = (i + 1) % 3, (i + 2) % 3
        q[i] = 1.0 - trace + 2.0 * m[i, i]
        q[j] = m[j, i] + m[i, j]
        q[k] = m[k, i] + m[i, k]
        q[3] = m[k, j] - m[j, k]
    return q / np.linalg.norm(q)


def matrix_to_rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """Rotation vector theta (3,) [rad], |theta| <= pi, of a rotation matrix (3, 3): the inverse of
    :func:`rotation_vector_matrix`."""
    q = matrix_to_quaternion(rotation)
    q = -q if q[3] < 0 else q
    sin_half = float(np.linalg.norm(q[:3]))
    angle = 2.0 * math.atan2(sin_half, q[3])
    return q[:3] * (angle / sin_half if sin_half > 0.0 else 2.0)


def slerp(q0, q1, s: np.ndarray) -> np.ndarray:
    """Quaternions (n, 4) at fractions ``s`` (n,) of the shortest rotation from unit quaternion q0
    to q1 (x, y, z, w): sin((1 - s) W) / sin W q0 + sin(s W) / sin W q1, cos W = |q0 . q1|."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    s = np.asarray(s, dtype=float)[:, None]
    dot = float(q0 @ q1)
    q1 = -q1 if dot < 0 else q1  # the same rotation; the short way round
    omega = math.acos(min(1.0, abs(dot)))
    if omega < 1e-9:
        return q0 + s * (q1 - q0)
    out = (np.sin((1.0 - s) * omega) * q0 + np.sin(s * omega) * q1) / math.sin(omega)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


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
