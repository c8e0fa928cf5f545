"""Pieces of the fitted continua's least-squares problems: the robust loss with its derivative, the plane-wave
vectors through which a gradient tensor enters a branch, the reduced (plane-wave) parametrisation of those tensors,
and the Hellmann-Feynman derivative of a branch.

**What plane waves see.**  In the plane wave ``u = a exp(i k.x)`` a second-gradient tensor ``T`` [8, 8] (rows
``ijk``, columns ``lmn``, 111..222) enters only through ``a.T(k).a = v.T.v`` with ``v_ijk = a_i k_j k_k``, which is
symmetric in ``(j, k)``: the part of ``T`` odd in ``(j, k)`` (or ``(m, n)``) is never seen.  So the fits work with
the 6-vectors ``z = (a_i k_1 k_1, a_i k_1 k_2, a_i k_2 k_2)_{i=1,2}`` and a positive semi-definite 6x6 ``T6``,
embedded as ``T = W T6 W^T`` with ``W = E (E^T E)^-1`` (:data:`W`, ``E`` the 8x6 map ``v = E z``, so the ``12``
entry is split evenly over ``112`` and ``121``): ``v.T.v = z.T6.z`` and ``T`` is positive semi-definite exactly
when ``T6`` is.  This drops 15 of a Cholesky factor's 36 parameters that no plane wave can move.  Of ``T6``'s 21
entries plane waves still see only 15 combinations (a symmetric 2x2 matrix of quartic forms in ``k``); the other
6 are what a positive semi-definite representative needs and are fixed by the fits' ridge.  A velocity-gradient
tensor ``L`` [4, 4] (``11, 22, 12, 21``) enters through ``u_ij = a_i k_j``, with no symmetry to drop (9 of its 10
entries seen).

**Branch derivatives.**  For ``K a = lambda M a`` with ``a.M.a = 1`` and a simple eigenvalue,
``d lambda = a.(dK - lambda dM).a`` (Hellmann-Feynman); for ``T = s R R^T`` with ``R`` lower triangular,
``d(z.T.z)/dR_pq = 2 s z_p (R^T z)_q``.
"""

from __future__ import annotations

import numpy as np

#: robust loss of the frequency residuals (soft l1): beyond ``F_SCALE`` (a 1 % frequency error) they weigh
#: linearly, so short waves that no such continuum follows do not pull the fit away from the waves it can
#: follow
F_SCALE = 0.01
#: the reduced second-gradient order: for i = 1, 2 the symmetric pairs (j, k) = 11, 12, 22
E = np.zeros((8, 6))
for _i in range(2):
    for _c, _pairs in enumerate((((0, 0),), ((0, 1), (1, 0)), ((1, 1),))):
        for _j, _k in _pairs:
            E[4 * _i + 2 * _j + _k, 3 * _i + _c] = 1.0
#: the embedding of a 6x6 tensor into the 8x8 order: ``T = W T6 W^T`` (``W^T E = I``)
W = E / np.sum(E, axis=0)


def soft_l1(r: np.ndarray, f: float = F_SCALE) -> np.ndarray:
    """Residuals whose squares are the soft-l1 costs ``2 f^2 (sqrt(1 + (r/f)^2) - 1)`` (sign kept), written
    ``r sqrt(2 / (s + 1))`` with ``s = sqrt(1 + (r/f)^2)`` (the same number, without the cancellation of
    ``s - 1`` at small ``r``)."""
    r = np.asarray(r, dtype=float)
    s = np.sqrt(1.0 + (r / f) ** 2)
    return r * np.sqrt(2.0 / (s + 1.0))


def soft_l1_slope(r: np.ndarray, f: float = F_SCALE) -> np.ndarray:
    """``d soft_l1 / dr = sqrt(2 / (s + 1)) (s + 1) / (2 s)``: 1 at ``r = 0``, ``sqrt(f / (2 abs(r)))``
    far out."""
    r = np.asarray(r, dtype=float)
    s = np.sqrt(1.0 + (r / f) ** 2)
    return np.sqrt(2.0 / (s + 1.0)) * (s + 1.0) / (2.0 * s)


def second_gradient_maps(k: np.ndarray) -> np.ndarray:
    """``Z`` [m, 6, 2] with ``z = Z a`` = ``(a_i k_1^2, a_i k_1 k_2, a_i k_2^2)_{i=1,2}`` at ``k`` [m, 2], so that
    ``a.T(k).a = a.Z^T T6 Z.a``."""
    q = np.stack([k[:, 0] ** 2, k[:, 0] * k[:, 1], k[:, 1] ** 2], axis=-1)       # [m, 3]
    Z = np.zeros((k.shape[0], 6, 2))
    Z[:, :3, 0] = q
    Z[:, 3:, 1] = q
    return Z


def velocity_gradient_maps(k: np.ndarray) -> np.ndarray:
    """``U`` [m, 4, 2] with ``u = U a`` = ``a_i k_j`` in the order ``11, 22, 12, 21`` at ``k`` [m, 2]."""
    U = np.zeros((k.shape[0], 4, 2))
    U[:, 0, 0] = k[:, 0]
    U[:, 1, 1] = k[:, 1]
    U[:, 2, 0] = k[:, 1]
    U[:, 3, 1] = k[:, 0]
    return U


def quadratic_maps(X: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``X^T T X`` [m, 2, 2] for maps ``X`` [m, n, 2] and a symmetric ``T`` [n, n]."""
    return np.einsum("mpi,pq,mql->mil", X, T, X)


def cholesky_gradient(z: np.ndarray, R: np.ndarray, scale: float) -> np.ndarray:
    """``d(z.(s R R^T).z)/dR_pq = 2 s z_p (R^T z)_q`` [..., t] at the lower-triangle entries (numpy's
    ``tril_indices`` order) of ``R`` [n, n], for vectors ``z`` [..., n]."""
    n = R.shape[0]
    p, q = np.tril_indices(n)
    Rz = z @ R                                            # (R^T z)_q
    return 2.0 * scale * z[..., p] * Rz[..., q]


def from_factor(theta: np.ndarray, n: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """``(R [n, n] lower triangular, s R R^T)`` from the ``n (n + 1) / 2`` entries ``theta``."""
    R = np.zeros((n, n))
    R[np.tril_indices(n)] = theta
    return R, scale * (R @ R.T)


def eigenpairs_2x2(K: np.ndarray, M: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Eigenvectors ``a`` [m, 2, 2] (columns, ``a.M.a = 1``) of ``K a = lambda M a`` for symmetric ``K``, positive
    definite ``M`` [m, 2, 2] and their eigenvalues ``lam`` [m, 2]: the null vector of ``K - lambda M`` from its row of
    larger norm (the other row is a multiple of it), normalised in the mass metric."""
    B = K[:, None, :, :] - lam[:, :, None, None] * M[:, None, :, :]          # [m, b, 2, 2]
    v0 = np.stack([-B[..., 0, 1], B[..., 0, 0]], axis=-1)                  # orthogonal to row 0
    v1 = np.stack([B[..., 1, 1], -B[..., 1, 0]], axis=-1)                  # orthogonal to row 1
    use0 = np.sum(v0 * v0, axis=-1) >= np.sum(v1 * v1, axis=-1)
    v = np.where(use0[..., None], v0, v1)                                  # [m, b, 2]
    norm = np.sqrt(np.einsum("mbi,mij,mbj->mb", v, M, v))
    return np.swapaxes(v / norm[..., None], 1, 2)
