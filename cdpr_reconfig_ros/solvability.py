"""Solvability rank(A^T) = rank([A^T | w_P]) (Eqs. 9-10) and the SVD reduction of Sec. 3.3.

Ranks count singular values s > tol * s_max of each matrix (``tol`` = ``rank_tolerance``,
default 1e-9). Columns of A^T have norm >= 1 ([u_i; p_i x u_i] with |u_i| = 1), and the wrench is
scaled to unit norm before it is appended, so the tolerance means the same for both matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Solvability:
    """Batched result for N structure matrices."""

    rank: np.ndarray  # (N,) int: rank A^T
    rank_extended: np.ndarray  # (N,) int: rank [A^T | w]
    basis: np.ndarray  # (N, 6, 6): left singular vectors U of A^T
    singular_values: np.ndarray  # (N, 6): s of A^T, zero-padded to 6
    range_mask: np.ndarray  # (N, 6) bool: U[:, :, k] spans range(A^T)

    @property
    def solvable(self) -> np.ndarray:
        return self.rank == self.rank_extended

    def project(self, w: np.ndarray) -> np.ndarray:
        """Orthogonal projection of wrenches (N, 6) onto range(A^T): the reduced system."""
        coeff = np.einsum("nik,ni->nk", self.basis, w) * self.range_mask
        return np.einsum("nik,nk->ni", self.basis, coeff)

    def pseudo_inverse(self, structure: np.ndarray) -> np.ndarray:
        """Truncated pseudo-inverse (N, m, 6) of A^T: Eq. (11) on the reduced system."""
        s = self.singular_values
        inv = np.where(self.range_mask, 1.0 / np.where(self.range_mask, s, 1.0), 0.0)
        # A^T = U S V^T  =>  A^T+ = V S^-1 U^T; V S^-1 = (A^T)^T U S^-2
        vs = np.einsum("nim,nik->nmk", structure, self.basis) * (inv**2)[:, None, :]
        return np.einsum("nmk,nik->nmi", vs, self.basis)


def _significant(s: np.ndarray, tol: float) -> np.ndarray:
    """Mask of singular values (N, k), sorted descending, above tol times the largest."""
    return (s > tol * s[:, :1]) & (s[:, :1] > 0)


def solvability(structure: np.ndarray, wrench: np.ndarray, tol: float = 1e-9) -> Solvability:
    """Ranks of A^T (N, 6, m) and [A^T | w] with w (N, 6), and the SVD basis of A^T."""
    n = structure.shape[0]
    u, s, _ = np.linalg.svd(structure, full_matrices=True)
    s6 = np.zeros((n, 6))
    s6[:, : s.shape[1]] = s
    range_mask = _significant(s6, tol)
    wnorm = np.linalg.norm(wrench, axis=1, keepdims=True)
    w_unit = np.where(wnorm > 0, wrench / np.where(wnorm > 0, wnorm, 1.0), 0.0)
    s_ext = np.linalg.svd(np.concatenate([structure, w_unit[:, :, None]], axis=2), compute_uv=False)
    return Solvability(range_mask.sum(axis=1), _significant(s_ext, tol).sum(axis=1), u, s6, range_mask)
