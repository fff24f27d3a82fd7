"""Stiffness K = K_O + K_G (Eq. 4) plus the stiffness of the dead load, analytic and batched.

Pose increments dy = (dr, dtheta): translation [m] and a rotation vector [rad] applied in K0,
R -> exp([dtheta]x) R. K = -d(W)/dy, W the total wrench on the platform (cables + load), so
K = K_O + K_G + K_W with, per cable i (p_i = R b_i, P_i = (I - u_i u_i^T)/l_i):

* K_O = sum k_i A_i A_i^T, A_i = [u_i; p_i x u_i], k_i = E*A/l_i [N/m] (Hooke's law at the pose);
* K_G = sum f_i [[P_i, -P_i [p_i]x], [[p_i]x P_i, -[u_i]x [p_i]x - [p_i]x P_i [p_i]x]];
* K_W = [[0, 0], [0, -[F]x [R c]x]] for the load F at the centre of mass c (zero when c = 0).

Blocks are N/m, N/rad (= N m/m) and N m/rad. At an equilibrium K is symmetric and equals the
Hessian of the potential energy; the classification (Eqs. 12-15) uses the eigenvalues of its
symmetric part, since dy^T K dy only sees that part.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import CableGeometry, skew


def stiffness_matrix(
    geometry: CableGeometry,
    tensions: np.ndarray,
    axial_stiffness: float,
    load_force: np.ndarray,
    load_arm: np.ndarray,
) -> np.ndarray:
    """K (N, 6, 6) for tensions f (N, m) [N], E*A [N], load force F (3,) [N] and arm R c (N, 3) [m].

    With q_i = p_i x u_i (so [p_i]x u_i = q_i and u_i^T [p_i]x = -q_i^T) and c_i = f_i / l_i::

        K_G = [[sum c_i (I - u u^T), -[sum c_i p_i]x - sum c_i u q^T],
               [[sum c_i p_i]x - sum c_i q u^T, sum f_i ((u.p) I - p u^T) + sum c_i (|p|^2 I - p p^T - q q^T)]],

    so K_O + K_G = sum (k_i - c_i) A_i A_i^T + [[sum c_i I, -[sum c_i p_i]x], [[sum c_i p_i]x, tr(M) I - M]]
    with M = sum p_i v_i^T, v_i = f_i u_i + c_i p_i: two matrix products.
    """
    u, p, lengths = geometry.unit_vectors, geometry.moment_arms, geometry.lengths
    present = geometry.mask & (lengths > 0)
    inv_l = np.where(present, 1.0 / np.where(present, lengths, 1.0), 0.0)
    c = tensions * inv_l
    a = np.concatenate([u, geometry.moments], axis=2)  # (N, m, 6): the columns A_i of A^T
    k = (a * ((axial_stiffness * inv_l - c)[..., None])).transpose(0, 2, 1) @ a
    mp = p.transpose(0, 2, 1) @ (tensions[..., None] * u + c[..., None] * p)  # M (N, 3, 3)
    cp = skew((c[:, None, :] @ p)[:, 0])
    eye = np.eye(3)
    k[:, :3, :3] += np.sum(c, axis=1)[:, None, None] * eye
    k[:, :3, 3:] -= cp
    k[:, 3:, :3] += cp
    k[:, 3:, 3:] += np.trace(mp, axis1=1, axis2=2)[:, None, None] * eye - mp
    k[:, 3:, 3:] -= skew(np.asarray(load_force, dtype=float))[None] @ skew(load_arm)
    return k


def eigenvalues(k: np.ndarray) -> np.ndarray:
    """Ascending eigenvalues (N, 6) of the symmetric part of K (Eq. 12)."""
    return np.linalg.eigvalsh(0.5 * (k + k.transpose(0, 2, 1)))
