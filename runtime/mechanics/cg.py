"""Conjugate gradients on many right-hand sides at once: the iterative backend of ``Factor(solver='cg')``.

Why an iterative solver: a sparse Cholesky of a 3-D periodic network fills as ``n^(4/3)`` and costs
``n^2`` flops even with a nested-dissection ordering (CHOLMOD picks METIS for these matrices), so
``K_ff`` of 1e5 spheres (6e5 DOFs) needs tens of GB (``docs/benchmarks.md``, identify-3d).  CG
stores ``K_ff`` and four blocks of vectors; on the Jacobi-scaled matrix (unit diagonal, the scaling
``Factor`` already makes) its iteration count grows as the cell's edge in grains, because the
condition number of an elastic network grows as the square of its size.  Per-sphere 6x6 block
Jacobi was measured and gave the same iteration count (150 against 152 on 2770 spheres), so the
scaling is the whole preconditioner.

The columns are independent CG runs advanced in lockstep: one sparse product ``A @ P`` per
iteration serves every column that has not converged yet (a converged column is frozen, so a
column never divides by a vanished residual).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

#: relative residual ||A x - b|| / ||b|| at which a column has converged
RTOL = 1e-10
#: a run whose largest relative residual has not fallen 2x over this many iterations has stalled
STALL_WINDOW = 500


class CGError(ValueError):
    """CG stopped before every column reached the tolerance (stalled or out of iterations)."""


def block_cg(A: sp.spmatrix, B: np.ndarray, *, rtol: float | None = None, maxiter: int | None = None) -> tuple[np.ndarray, int]:
    """Solve ``A X = B`` for symmetric positive (semi-)definite ``A`` [n, n], ``B`` [n, k] or [n].

    Returns ``(X, iterations)``.  Raises :class:`CGError` naming the columns that did not reach
    ``rtol`` (default :data:`RTOL`) when the residual stalls (``STALL_WINDOW``) or after ``maxiter`` iterations (default
    ``10 n^(1/2) + 100``, far above what a well-posed network needs: the count grows as ``n^(1/3)``
    in 3-D and ``n^(1/2)`` in 2-D).  Exact zero columns of ``B`` give zero columns of ``X``.
    """
    rtol = RTOL if rtol is None else float(rtol)
    vector = B.ndim == 1
    B = np.asarray(B, dtype=float).reshape(B.shape[0], -1)
    n, k = B.shape
    if maxiter is None:
        maxiter = int(10 * np.sqrt(n)) + 100
    X = np.zeros_like(B)
    R = B.copy()
    P = R.copy()
    rr = np.einsum("ij,ij->j", R, R)
    target = (rtol * np.linalg.norm(B, axis=0)) ** 2
    active = rr > target
    history = []
    it = 0
    while active.any():
        if it >= maxiter:
            break
        a = np.flatnonzero(active)
        Pa = P[:, a]
        APa = A @ Pa
        pAp = np.einsum("ij,ij->j", Pa, APa)
        if not np.all(pAp > 0):
            # a search direction with no energy: it lies in a null space of A (a mechanism) that the load
            # reaches, or A is not positive definite; either way the system has no solution CG can find
            bad = np.zeros_like(active)
            bad[a[~(pAp > 0)]] = True
            raise CGError(_message(bad, float(np.sqrt(np.max(rr[bad]) / np.max(np.linalg.norm(B[:, bad], axis=0) ** 2))),
                                   it, "broke down (a search direction with p.K.p <= 0)", rtol))
        alpha = rr[a] / pAp
        X[:, a] += Pa * alpha
        R[:, a] -= APa * alpha
        rr_new = np.einsum("ij,ij->j", R[:, a], R[:, a])
        P[:, a] = R[:, a] + Pa * (rr_new / rr[a])
        rr[a] = rr_new
        active[a] = rr_new > target[a]
        it += 1
        worst = float(np.sqrt(np.max(rr[a] / np.where(target[a] > 0, target[a], 1.0)))) * rtol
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
