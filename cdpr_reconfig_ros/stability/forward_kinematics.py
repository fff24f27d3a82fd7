"""Forward kinematics: the platform pose from measured cable lengths, as a cell without a pose
sensor estimates it.

Least squares over the 6-DOF pose y = (r, R),  min_y sum_i (|a_i - r - R b_i| - l_i)^2,  by
Levenberg-Marquardt in the chart (dr, dtheta), R <- exp([dtheta]x) R, warm-started from the
previous estimate. The Jacobian of the length residuals is -A (the rows of the structure matrix
of Eq. 3: dl_i/dy = -[u_i; p_i x u_i]^T), so the pose is observable from the lengths exactly when
rank A^T = 6 (at least six cables in general position); with fewer the estimate keeps the warm
start along the unobservable directions and says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import cables_at, cross, rotation_vector_matrix

MAX_ITERATIONS = 50
STEP_TOLERANCE = 1e-12  # m / rad: converged when the step is this small
RANK_TOLERANCE = 1e-9  # singular values of the Jacobian below this times the largest do not count
_EYE6 = np.eye(6)


@dataclass(frozen=True)
class PoseEstimate:
    """Least-squares pose from cable lengths; residuals are measured minus modelled lengths [m]."""

    position: np.ndarray  # (3,) m, K0
    rotation: np.ndarray  # (3, 3)
    residuals: np.ndarray  # (m,) m
    rank: int  # rank of the length Jacobian (6: the pose is determined by the lengths)
    iterations: int
    converged: bool

    @property
    def rms_residual(self) -> float:
        return float(np.sqrt(np.mean(self.residuals**2))) if len(self.residuals) else 0.0

    @property
    def observable(self) -> bool:
        return self.rank == 6


def _residuals_jacobian(frame_anchors, platform_anchors, lengths, position, rotation):
    model, u, arms = cables_at(frame_anchors, platform_anchors, position, rotation)
    jac = np.empty((len(u), 6))  # d(model)/dy = -[u_i; p_i x u_i]^T, (m, 6)
    np.negative(u, out=jac[:, :3])
    np.negative(cross(arms, u), out=jac[:, 3:])
    return model - lengths, jac


def estimate_pose(
    frame_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    lengths: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
) -> PoseEstimate:
    """Pose whose cable lengths best match ``lengths`` (m,) [m]; anchors a (m, 3) in K0, b (m, 3)
    in KP; (position, rotation) is the warm start."""
    r, rot = np.asarray(position, dtype=float).copy(), np.asarray(rotation, dtype=float).copy()
    lengths = np.asarray(lengths, dtype=float)
    res, jac = _residuals_jacobian(frame_anchors, platform_anchors, lengths, r, rot)
    cost, damping, converged, it = float(res @ res), 1e-9, False, 0
    for it in range(1, MAX_ITERATIONS + 1):  # noqa: B007 - the count is returned
        jtj, jtr = jac.T @ jac, jac.T @ res
        scale = max(float(np.trace(jtj)), 1e-12)
        while True:
            step = -np.linalg.solve(jtj + damping * scale * _EYE6, jtr)
            r_t, rot_t = r + step[:3], rotation_vector_matrix(step[3:]) @ rot
            res_t, jac_t = _residuals_jacobian(frame_anchors, platform_anchors, lengths, r_t, rot_t)
            if res_t @ res_t <= cost or damping > 1e6:
                break
            damping *= 10.0
        r, rot, res, jac, cost = r_t, rot_t, res_t, jac_t, float(res_t @ res_t)
        damping = max(damping / 10.0, 1e-12)
        if math.sqrt(step @ step) < STEP_TOLERANCE:  # np.linalg.norm(step) without its overhead
            converged = True
            break
    sv = np.linalg.svd(jac, compute_uv=False) if len(lengths) else np.zeros(0)
    rank = int(np.sum(sv > RANK_TOLERANCE * sv[0])) if len(sv) and sv[0] > 0 else 0
    return PoseEstimate(r, rot, -res, rank, it, converged)
