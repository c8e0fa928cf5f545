"""Conjugate gradients on many right-hand sides at once: the iterative backend of ``Factor(solver='cg')``.

Why an iterative solver: a sparse Cholesky of a 3-D periodic network fills as ``n^(4/3)`` and costs
``n^2`` flops even with a nested-dissection ordering (CHOLMOD picks METIS for these matrices), so
``K_ff`` of 1e5 spheres (6e5 DOFs) needs about 24 GB (``docs/benchmarks.md``, identify-3d).  CG
stores ``K_ff``, a small coarse matrix and a few blocks of vectors.

Preconditioner (two-level, additive): the Jacobi scaling that ``Factor`` already makes (unit
diagonal) plus a coarse correction ``P (P^T A P)^-1 P^T`` on the rigid motions of boxes of about
:data:`GRAINS_PER_AGGREGATE` grains (:func:`rigid_aggregates`).  The slow modes of CG on an elastic
network are the smooth ones, which move whole neighbourhoods almost rigidly; the coarse space holds
exactly those, so the iteration count no longer grows with the cell.  Measured on FCC crystals with
5 % vacancies (tolerance 1e-10): Jacobi alone 170 iterations at 2770 spheres, 264 at 10 427, 560 at
102 600 (it grows as the cell's edge); with boxes of 32 spheres 58, 53, 54; with the default boxes
of 128 spheres 79 at 10 427 and 80 at 102 600 (C^M of 102 600 spheres in 129 s and 2.2 GB at load 6).  Per-sphere 6x6 block Jacobi
gave the same count as the scaling alone (150 against 152).

The columns are independent CG runs advanced in lockstep: one sparse product ``A @ P`` per
iteration serves every column (a converged column is frozen: its step lengths are set to zero).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

#: relative residual ||A x - b|| / ||b|| at which a column has converged
RTOL = 1e-10
#: a run whose largest relative residual has not fallen 2x over this many iterations has stalled
STALL_WINDOW = 500
#: target size of the boxes whose rigid motions span the coarse space (grains per box). C^M of 10 427 FCC
#: spheres (5 % vacancies), one BLAS thread, loaded machine: 16, 32, 64, 128, 256 grains per box gave 47, 53,
#: 69, 79, 99 iterations and 32.0, 15.8, 11.9, 9.6, 13.4 s in all (small boxes make a large coarse matrix
#: whose factorisation dominates: 10.5 s at 16)
GRAINS_PER_AGGREGATE = 128


class CGError(ValueError):
    """CG stopped before every column reached the tolerance (stalled or out of iterations)."""


def block_cg(A: sp.spmatrix, B: np.ndarray, *, rtol: float | None = None, maxiter: int | None = None,
             M=None) -> tuple[np.ndarray, int]:
    """Solve ``A X = B`` for symmetric positive (semi-)definite ``A`` [n, n], ``B`` [n, k] or [n], with the
    symmetric positive definite preconditioner ``M`` (a function of [n, k] blocks; default none).

    Returns ``(X, iterations)``.  Raises :class:`CGError` naming the columns that did not reach
    ``rtol`` (default :data:`RTOL`) when the residual stalls (``STALL_WINDOW``) or after ``maxiter`` iterations (default
    ``10 n^(1/2) + 100``, far above what a well-posed network needs: the count grows as ``n^(1/3)``
    in 3-D and ``n^(1/2)`` in 2-D).  Exact zero columns of ``B`` give zero columns of ``X``.
    """
    rtol = RTOL if rtol is None else float(rtol)
    vector = B.ndim == 1
    B = np.asarray(B, dtype=float).reshape(B.shape[0], -1)
    n, k = B.shape
    if not np.all(np.isfinite(B)):
        # a NaN would make every column look converged (NaN > target is False) and return zeros
        raise ValueError(f"CG: the right-hand side has non-finite entries in column(s) "
                         f"{', '.join(str(int(j)) for j in np.flatnonzero(~np.all(np.isfinite(B), axis=0))[:10])}")
    if maxiter is None:
        maxiter = int(10 * np.sqrt(n)) + 100
    X = np.zeros_like(B)
    R = B.copy()
    Z = R if M is None else M(R)
    P = Z.copy()
    tmp = np.empty_like(B)
    rr = np.einsum("ij,ij->j", R, R)
    rz = rr if M is None else np.einsum("ij,ij->j", R, Z)
    target = (rtol * np.linalg.norm(B, axis=0)) ** 2
    active = rr > target
    history = []
    it = 0
    while active.any():
        if it >= maxiter:
            break
        # every column is advanced in place (no gathered copies: at 6e5 DOFs they cost as much as the product);
        # a converged column gets alpha = beta = 0, which leaves its X and R as they are
        AP = A @ P
        pAp = np.einsum("ij,ij->j", P, AP)
        if not np.all(pAp[active] > 0):
            # a search direction with no energy: it lies in a null space of A (a mechanism) that the load
            # reaches, or A is not positive definite; either way the system has no solution CG can find
            bad = active & ~(pAp > 0)
            raise CGError(_message(bad, float(np.sqrt(np.max(rr[bad]) / np.max(np.linalg.norm(B[:, bad], axis=0) ** 2))),
                                   it, "broke down (a search direction with p.K.p <= 0)", rtol))
        alpha = np.where(active, rz / np.where(active, pAp, 1.0), 0.0)
        np.multiply(P, alpha, out=tmp)
        X += tmp
        np.multiply(AP, alpha, out=tmp)
        R -= tmp
        rr_new = np.einsum("ij,ij->j", R, R)
        if M is None:
            Z, rz_new = R, rr_new
        else:
            Z = M(R)
            rz_new = np.einsum("ij,ij->j", R, Z)
        beta = np.where(active, rz_new / np.where(active, rz, 1.0), 0.0)
        P *= beta
        P += Z
        rr = np.where(active, rr_new, rr)
        rz = np.where(active, rz_new, rz)
        active = active & (rr > target)
        it += 1
        relres = np.sqrt(rr / np.where(target > 0, target, 1.0)) * rtol
        worst = float(relres[active].max()) if active.any() else 0.0
        history.append(worst)
        if it > STALL_WINDOW and active.any() and history[-1] > 0.5 * history[-1 - STALL_WINDOW]:
            raise CGError(_message(active, history[-1], it, f"stalled (less than 2x lower over the last "
                                                           f"{STALL_WINDOW} iterations)", rtol))
    if active.any():
        raise CGError(_message(active, history[-1] if history else np.inf, it, f"reached maxiter = {maxiter}", rtol))
    return (X[:, 0] if vector else X), it


def _message(active: np.ndarray, worst: float, it: int, why: str, rtol: float) -> str:
    cols = ", ".join(str(int(j)) for j in np.flatnonzero(active)[:10])
    return (f"CG {why} after {it} iterations with relative residual {worst:.2e} > {rtol:.0e} in right-hand "
            f"side(s) {cols}: K_ff is singular for these loads (a floppy mode) or too ill-conditioned for CG; "
            f"use a direct solver (solver='auto')")


def rigid_aggregates(centres: np.ndarray, dofs: np.ndarray, dofs_per_grain: int,
                     grains_per_aggregate: int = GRAINS_PER_AGGREGATE) -> sp.csr_matrix:
    """The coarse space: rigid motions of boxes of grains, restricted to the DOFs ``dofs`` [n].

    ``centres`` [ng, d] (d = 2: DOFs ``u1, u2, w`` per grain; d = 3: ``u1, u2, u3, w1, w2, w3``),
    ``dofs`` global DOF indices ``dofs_per_grain * g + component``.  The grains are binned in
    boxes of the centres' bounding box holding about ``grains_per_aggregate`` grains each; per box
    the rigid translations (``u = e_j``) and rotations about its centroid (``u = e x (x - x_box)``,
    ``w = e``): 3 in 2-D, 6 in 3-D.  Each box's columns are orthonormalised (SVD; columns a box
    cannot tell apart, such as the rotations of a box of one grain without rotation DOFs, are
    dropped), so the coarse matrix is positive definite whenever ``K`` is.  Returns [n, m] CSR.
    """
    centres = np.asarray(centres, dtype=float)
    d = centres.shape[1]
    dofs = np.asarray(dofs)
    g, comp = dofs // dofs_per_grain, dofs % dofs_per_grain
    x = centres[g]
    lo, hi = centres.min(axis=0), centres.max(axis=0)
    span = np.maximum(hi - lo, 1e-300)
    ng = centres.shape[0]
    per_axis = max(1, int(round((ng / max(grains_per_aggregate, 1)) ** (1.0 / d))))
    nb = np.full(d, per_axis)
    box = np.minimum(((x - lo) / span * nb).astype(int), nb - 1)
    agg = np.ravel_multi_index(box.T, nb)
    _, agg = np.unique(agg, return_inverse=True)
    na = int(agg.max()) + 1 if agg.size else 0
    cnt = np.bincount(agg, minlength=na)
    cen = np.stack([np.bincount(agg, weights=x[:, i], minlength=na) / cnt for i in range(d)], axis=1)
    rel = x - cen[agg]
    # the modes' values at each DOF: [n, nm]
    if d == 2:
        modes = np.zeros((dofs.size, 3))
        modes[comp == 0, 0] = 1.0
        modes[comp == 1, 1] = 1.0
        modes[comp == 0, 2] = -rel[comp == 0, 1]            # u = e3 x rel, w = 1
        modes[comp == 1, 2] = rel[comp == 1, 0]
        modes[comp == 2, 2] = 1.0
    else:
        modes = np.zeros((dofs.size, 6))
        for j in range(3):
            modes[comp == j, j] = 1.0
            u = np.cross(np.eye(3)[j], rel)                   # u = e_j x rel, w = e_j
            for i in range(3):
                modes[comp == i, 3 + j] = u[comp == i, i]
            modes[comp == 3 + j, 3 + j] = 1.0
    nm = modes.shape[1]
    # pad each box's rows into one stack, orthonormalise all boxes at once
    order = np.argsort(agg, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(agg, minlength=na))])
    rows_per = np.diff(start)
    width = max(int(rows_per.max()) if na else 0, nm)         # at least nm rows, so every box has nm singular values
    slot = np.arange(dofs.size) - start[agg[order]]
    stack = np.zeros((na, width, nm))
    stack[agg[order], slot] = modes[order]
    U, sv, _ = np.linalg.svd(stack, full_matrices=False)
    keep = sv > 1e-10 * sv[:, :1]                             # [na, nm]
    # CSR entries: for every DOF (row) its box's kept columns
    col_id = np.cumsum(keep.ravel()).reshape(na, nm) - 1
    r_dof = order[:, None].repeat(nm, axis=1)
    vals = U[agg[order], slot]                                # [n, nm]
    k = keep[agg[order]]
    return sp.csr_matrix((vals[k], (r_dof[k], col_id[agg[order]][k])), shape=(dofs.size, int(keep.sum())))


class TwoLevel:
    """``z = r + P (P^T A P)^-1 P^T r``: the additive two-level preconditioner of the module docstring."""

    def __init__(self, A: sp.spmatrix, P: sp.spmatrix):
        from scipy.sparse.linalg import splu

        self.P = sp.csr_matrix(P)
        self.PT = self.P.T.tocsr()
        Ac = (self.PT @ (A @ self.P)).tocsc()
        self.n_coarse = Ac.shape[0]
        self._lu = splu(Ac, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                        options={"SymmetricMode": True}) if self.n_coarse else None

    def __call__(self, R: np.ndarray) -> np.ndarray:
        if self._lu is None:
            return R.copy()
        return R + self.P @ self._lu.solve(self.PT @ R)
