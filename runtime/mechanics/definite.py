"""Definiteness of the symmetric tensors of an energy or an inertia, with a tolerance relative to their size.

A continuum is stable when its energy and its inertia are positive: each model checks its tensors with these
two functions, so one tolerance rule serves all (the eigenvalues of ``(T + T^T)/2`` against ``TOL`` times the
largest magnitude, which does not depend on the tensor's units).
"""

from __future__ import annotations

import numpy as np

#: relative eigenvalue below which a tensor counts as singular, not negative (semi-definite) or not positive
TOL = 1e-12


def _eigenvalues(T) -> tuple[np.ndarray, float]:
    T = np.asarray(T, dtype=float)
    w = np.linalg.eigvalsh(0.5 * (T + np.swapaxes(T, -1, -2)))
    return w, max(float(np.abs(w).max()), np.finfo(float).tiny)


def positive_definite(T, tol: float = TOL) -> bool:
    """Every eigenvalue of the symmetric part of ``T`` above ``tol`` times the largest magnitude."""
    w, scale = _eigenvalues(T)
    return bool(w.min() > tol * scale)


def positive_semidefinite(T, tol: float = TOL) -> bool:
    """No eigenvalue of the symmetric part of ``T`` below ``-tol`` times the largest magnitude."""
    w, scale = _eigenvalues(T)
    return bool(w.min() >= -tol * scale)
