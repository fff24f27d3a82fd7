"""Solvability rank(A^T) = rank([A^T | w_P]) (Eqs. 9-10) and the reduction of Sec. 3.3.

Ranks count singular values s > tol * s_max of each matrix (``tol`` = ``rank_tolerance``,
default 1e-9). Columns of A^T have norm >= 1 ([u_i; p_i x u_i] with |u_i| = 1), and the wrench is
scaled to unit norm before it is appended, so the tolerance means the same for both matrices.

Two paths give the same ranks:

* **exact** (the reference): SVDs of A^T and [A^T | w/|w|] for every system;
* **fast** (default): the Gram matrix G = A^T (A^T)^T (6 x 6, eigenvalues s_k^2) decides the
  rows whose rank is 6 beyond doubt, lambda_min(G) > FULL_RANK_CLEARANCE * trace(G) (so
  lambda_min > 1e-6 lambda_max, s_min > 1e-3 s_max: far above ``tol`` and far above the
  round-off of G, ~1e-16 lambda_max), by one Cholesky factorisation of G - 1e-6 trace(G) I.
  Then rank [A^T | w] = 6 too (six rows), range(A^T) = R^6 and (A^T)^+ = A G^-1, a 6 x 6 solve
  (G's condition number < 1e6 keeps the solve within ~1e-10 relative of the SVD's answer).
  Every other row (fewer than six cables, near-singular geometry) takes the exact path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..linalg import positive_definite

FULL_RANK_CLEARANCE = 1e-6  # lambda_min / trace of G above which rank A^T = 6 is certain


@dataclass(frozen=True)
class Solvability:
    """Batched result for N structure matrices A^T (N, 6, m).

    Rows with ``full`` use the Gram matrix; the others the SVD A^T = U S V^T, whose ``basis`` U
    (N, 6, 6), ``singular_values`` (N, 6, zero-padded) and ``range_mask`` (U[:, :, k] spans
    range(A^T)) are filled only for those rows.
    """

    rank: np.ndarray  # (N,) int: rank A^T
    rank_extended: np.ndarray  # (N,) int: rank [A^T | w]
    full: np.ndarray  # (N,) bool: rank 6 decided from the Gram matrix
    gram: np.ndarray  # (N, 6, 6): G = A^T (A^T)^T
    basis: np.ndarray  # (N, 6, 6)
    singular_values: np.ndarray  # (N, 6)
    range_mask: np.ndarray  # (N, 6) bool

    @property
    def solvable(self) -> np.ndarray:
        return self.rank == self.rank_extended

    def project(self, w: np.ndarray) -> np.ndarray:
        """Orthogonal projection of wrenches (N, 6) onto range(A^T): the reduced system."""
        out = w.copy()
        svd = ~self.full
        if not svd.any():
            return out
        u = self.basis[svd]
        coeff = np.einsum("nik,ni->nk", u, w[svd]) * self.range_mask[svd]
        out[svd] = np.einsum("nik,nk->ni", u, coeff)
        return out

    def gram_solve(self, rhs: np.ndarray) -> np.ndarray:
        """y (N, 6) = G^+ rhs on range(A^T), so that (A^T)^+ rhs = (A^T)^T y (Eq. 11)."""
        full, svd = self.full, ~self.full
        if full.all():  # the common case: no copies of the batch
            return np.linalg.solve(self.gram, rhs[..., None])[..., 0]
        out = np.zeros_like(rhs)
        if full.any():
            out[full] = np.linalg.solve(self.gram[full], rhs[full][..., None])[..., 0]
        s, mask, u = self.singular_values[svd], self.range_mask[svd], self.basis[svd]
        inv2 = np.where(mask, 1.0 / np.where(mask, s, 1.0) ** 2, 0.0)
        out[svd] = np.einsum("nik,nk->ni", u, np.einsum("nik,ni->nk", u, rhs[svd]) * inv2)
        return out


def _significant(s: np.ndarray, tol: float) -> np.ndarray:
    """Mask of singular values (N, k), sorted descending, above tol times the largest."""
    return (s > tol * s[:, :1]) & (s[:, :1] > 0)


def clearly_full_rank(gram: np.ndarray) -> np.ndarray:
    """(N,) bool: rank 6 beyond doubt: G (N, 6, 6) - FULL_RANK_CLEARANCE trace(G) I is positive definite."""
    shift = FULL_RANK_CLEARANCE * np.trace(gram, axis1=1, axis2=2)
    return positive_definite(gram - shift[:, None, None] * np.eye(6))


def solvability(structure: np.ndarray, wrench: np.ndarray, tol: float = 1e-9, exact: bool = False) -> Solvability:
    """Ranks of A^T (N, 6, m) and [A^T | w] with w (N, 6); ``exact``: SVDs for every row."""
    n = structure.shape[0]
    gram = structure @ structure.transpose(0, 2, 1)
    full = np.zeros(n, bool) if exact else clearly_full_rank(gram)
    rank, rank_extended = np.full(n, 6), np.full(n, 6)
    basis, s6, range_mask = np.zeros((n, 6, 6)), np.zeros((n, 6)), np.ones((n, 6), bool)
    idx = np.flatnonzero(~full)
    if idx.size:
        at, w = structure[idx], wrench[idx]
        u, s, _ = np.linalg.svd(at, full_matrices=True)
        s6[idx, : s.shape[1]] = s
        range_mask[idx] = _significant(s6[idx], tol)
        wnorm = np.linalg.norm(w, axis=1, keepdims=True)
        w_unit = np.where(wnorm > 0, w / np.where(wnorm > 0, wnorm, 1.0), 0.0)
        s_ext = np.linalg.svd(np.concatenate([at, w_unit[:, :, None]], axis=2), compute_uv=False)
        basis[idx], rank[idx], rank_extended[idx] = u, range_mask[idx].sum(axis=1), _significant(s_ext, tol).sum(axis=1)
    return Solvability(rank, rank_extended, full, gram, basis, s6, range_mask)
