"""Batched tests on small dense matrices that answer per matrix instead of raising for the batch."""

from __future__ import annotations

import numpy as np
from numpy.linalg import _umath_linalg  # the gufunc behind np.linalg.cholesky, which raises for a whole batch


def positive_definite(mats: np.ndarray) -> np.ndarray:
    """(N,) bool: the symmetric matrices (N, n, n) are positive definite (their Cholesky factor exists).

    np.linalg.cholesky raises LinAlgError when any matrix of a stack fails; its gufunc returns NaN
    for those matrices and only flags "invalid", which is silenced here.
    """
    if not len(mats):
        return np.zeros(0, dtype=bool)
    with np.errstate(invalid="ignore"):
        factor = _umath_linalg.cholesky_lo(mats, signature="d->d")
    return np.isfinite(factor[:, -1, -1])
