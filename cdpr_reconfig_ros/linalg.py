"""Batched tests on small dense matrices that answer per matrix instead of raising for the batch."""

from __future__ import annotations

from typing import Any

import numpy as np

try:  # the gufunc behind np.linalg.cholesky (numpy 1.x and 2.x), which itself raises for a whole batch
    from numpy.linalg import _umath_linalg

    _CHOLESKY: Any = _umath_linalg.cholesky_lo
except (ImportError, AttributeError):  # a numpy without it: the same answers, one matrix at a time
    _CHOLESKY = None


def positive_definite(mats: np.ndarray) -> np.ndarray:
    """(N,) bool: the symmetric matrices (N, n, n) are positive definite (their Cholesky factor exists).

    np.linalg.cholesky raises LinAlgError when any matrix of a stack fails; its gufunc returns NaN
    for those matrices and only flags "invalid", which is silenced here.
    """
    if not len(mats):
        return np.zeros(0, dtype=bool)
    if _CHOLESKY is None:
        return np.array([_has_cholesky(m) for m in mats], dtype=bool)
    with np.errstate(invalid="ignore"):
        factor = _CHOLESKY(mats, signature="d->d")
    return np.isfinite(factor[:, -1, -1])


def _has_cholesky(mat: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(mat)
    except np.linalg.LinAlgError:
        return False
    return True
