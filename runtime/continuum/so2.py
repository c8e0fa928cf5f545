"""Rotations of the plane, SO(2): exact means over the angle by an equispaced rule (Section 4.2).

The RVE of Section 4.2 is made of unit cells in every orientation ``phi`` in ``[0, 2 pi)`` with
equal weight.  A full-index tensor of rank ``r`` rotates as

    T'_{i1..ir}(phi) = Q_{i1 a1} ... Q_{ir ar} T_{a1..ar},   Q = [[cos, -sin], [sin, cos]](phi),

and, viewing an even-rank tensor as a matrix over its first and last ``r/2`` indices (4x4 for
rank 4, the row-major reshape of ``[2,2,2,2]``; 8x8 for rank 6, which is exactly the
conventions' matrix of ``A``), as ``M'(phi) = R M R^T`` with ``R = Q (x) ... (x) Q`` (``r/2``
factors), an orthogonal matrix.

Exactness (why a few angles are enough).  Each entry of ``T'(phi)`` is a sum of products of
``r`` entries of ``Q``, each ``cos phi`` or ``+-sin phi``: a homogeneous trigonometric
polynomial of degree ``r``, i.e. a combination of ``exp(i k phi)`` with ``|k| <= r``.  The
equispaced trapezoid rule with ``N`` points ``phi_j = 2 pi j / N`` gives ``(1/N) sum_j exp(i k
phi_j) = 1`` if ``N`` divides ``k`` and ``0`` otherwise, while the exact mean is ``1`` for ``k =
0`` and ``0`` otherwise; for ``0 < |k| <= r < N`` no such ``k`` is a multiple of ``N``, so the
rule is exact whenever ``N >= r + 1``.  We use ``N = r + 2`` by default.  Since ``R`` is
orthogonal, ``pinv(R M R^T) = R pinv(M) R^T``: the rotated compliance is the rotation of the
compliance, again a trigonometric polynomial of degree ``r``, and the same rule averages it
exactly.  The span of the rotated null spaces ``R(phi) null`` (a trigonometric polynomial of
degree ``r`` in ``phi``) is that of ``2 r + 1`` equispaced samples.
"""

from __future__ import annotations

import numpy as np


def rotation_matrix(phi) -> np.ndarray:
    """``Q(phi) = [[cos, -sin], [sin, cos]]``, shape ``phi.shape + (2, 2)`` (counter-clockwise)."""
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def rotate(T, phi) -> np.ndarray:
    """Rotate a full-index tensor: ``T'_{i..} = Q_ia Q_jb ... T_{ab..}``.

    ``T`` has shape ``(2,)*r`` for any rank ``r >= 0`` (no batch axes: the rank is
    ``T.ndim``); ``phi`` is a number or an array of angles (rad).  Returns shape
    ``phi.shape + (2,)*r``.
    """
    T = np.asarray(T, dtype=float)
    if any(d != 2 for d in T.shape):
        raise ValueError(f"rotate: a full-index 2-D tensor has shape (2, 2, ...), got {T.shape}")
    phi = np.asarray(phi, dtype=float)
    Q = rotation_matrix(phi)
    b, r = phi.ndim, T.ndim
    out = np.broadcast_to(T, phi.shape + T.shape).copy()
    QT = np.swapaxes(Q, -1, -2).reshape(phi.shape + (1,) * max(r - 1, 0) + (2, 2))
    for p in range(r):
        # bring axis p last, contract with Q^T (out_a Q^T_ai = Q_ia out_a), put it back
        moved = np.moveaxis(out, b + p, -1)
        moved = (moved[..., None, :] @ QT)[..., 0, :]
        out = np.moveaxis(moved, -1, b + p)
    return out


def quadrature_angles(n: int) -> np.ndarray:
    """Equispaced angles ``2 pi j / n``, ``j = 0..n-1``: exact means of trig polynomials of degree < n."""
    return 2.0 * np.pi * np.arange(n) / n


#: Most quadrature angles of a rotation average: the rule is exact from ``rank + 1`` (at most 7 in 2-D), more
#: angles change only round-off, and 1e4 rotated copies of a rank-6 tensor are ~5 MB (1e9 would be 500 GB).
MAX_ANGLES = 10_000


def check_angles(rank: int, n_angles: int | None) -> int:
    """The number of angles for a rank-``rank`` tensor: ``n_angles``, or ``rank + 2`` when None (an integer of at
    most :data:`MAX_ANGLES`, checked before anything is allocated)."""
    from grainmech.runtime.bounds import count

    n = rank + 2 if n_angles is None else count("n_angles", n_angles, 1, MAX_ANGLES,
                                                 "the rule is exact from rank + 1 angles; more change only round-off")
    if n < rank + 1:
        raise ValueError(f"n_angles={n} is too few for a rank-{rank} tensor: the trapezoid rule is exact only "
                         f"for n_angles >= rank + 1 = {rank + 1}")
    return n


def rotation_average(T, n_angles: int | None = None) -> np.ndarray:
    """Exact mean over ``phi in [0, 2pi)`` of ``rotate(T, phi)`` (Voigt average), shape of ``T``."""
    T = np.asarray(T, dtype=float)
    n = check_angles(T.ndim, n_angles)
    return rotate(T, quadrature_angles(n)).mean(axis=0)


def kron_rotation(phi: np.ndarray, half: int) -> np.ndarray:
    """``R = Q (x) ... (x) Q`` (``half`` factors), [n, 2^half, 2^half], row-major index order."""
    Q = rotation_matrix(phi)
    R = np.ones(phi.shape + (1, 1))
    for _ in range(half):
        R = np.einsum("nab,nij->naibj", R, Q).reshape(phi.shape + (R.shape[-1] * 2, R.shape[-1] * 2))
    return R


def matrix_average(S: np.ndarray, half: int, n: int) -> np.ndarray:
    """Exact mean of ``R(phi) S R(phi)^T`` over the angle, ``S`` [2^half, 2^half], ``n`` angles."""
    R = kron_rotation(quadrature_angles(n), half)
    return np.einsum("nia,ab,njb->ij", R, S, R) / n


def rotated_columns(V: np.ndarray, half: int) -> np.ndarray:
    """The columns of ``R(phi) V`` at ``4 half + 1`` equispaced angles side by side: they span all rotations of ``V``."""
    R = kron_rotation(quadrature_angles(4 * half + 1), half)
    return np.concatenate(list(R @ V), axis=1)
