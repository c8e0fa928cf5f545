"""Preconditioners of the soft-disk minimisers: the factorised sparse contact stiffness.

Near jamming the stiffness of a packing spans many decades (soft modes of stiffness ~ the mean
overlap, long-wavelength modes ~ 1/N), so first-order loops need thousands of iterations to
resolve the last digits of the residual force.  L-BFGS whose initial inverse Hessian is the
inverse of the sparse contact stiffness (Nocedal & Wright 2006, Sec. 7.2: any symmetric
positive definite H0 keeps the two-loop recursion valid) resolves them in tens: the
preconditioner is the Gauss-Newton stiffness ``sum_c k n n`` of the current contact network
(positive semi-definite everywhere, unlike the full stiffness) plus ``SHIFT k`` on the
diagonal, factorised by SuperLU (``splu``: MMD on A^T + A, symmetric mode, diagonal pivots as
in :class:`grainmech.runtime.mechanics.experiments.Factor`), refactorised every ``REFRESH``
iterations as the network changes.  Deterministic (SuperLU is serial), so packings stay
bit-identical from a seed.
"""

from __future__ import annotations

import numpy as np

from grainmech.runtime.packing.soft import _dot, _Soft

#: shift of the preconditioner's diagonal, in units of the contact stiffness k.  It bounds the
#: step along the network's floppy directions (rattlers, grains whose contacts opened since the
#: factorisation) to 1/SHIFT times the force there; 1e-3 measured best of 1e-6 ... 1e-1 at
#: N = 1152 (1e-6: steps cut to 1e-8 by the step cap along such directions).
SHIFT = 1e-3
#: iterations between refactorisations of the preconditioner
REFRESH = 10


def _factor(A):
    from scipy.sparse.linalg import splu

    return splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})


def box_preconditioner(sys: _Soft, shift: float = SHIFT):
    """``make(y) -> apply`` for the fixed box: ``apply(v) = (K_GN(y) + shift I)^-1 v``, ``v`` [2n]."""

    def make(y: np.ndarray):
        return _factor(sys.hessian(y.reshape(-1, 2), gauss_newton=True, shift=shift)).solve

    return make


def enthalpy_preconditioner(sys: _Soft, c: float, P: float, shift: float = SHIFT, gauss_newton: bool = True):
    """``make(y) -> apply`` for the enthalpy ``H = U(e^lam xt) + P (L0 e^lam)^2`` over
    ``y = (xt.ravel(), c lam)`` [2n + 1]: the inverse of the bordered matrix

        M = [[K, b], [b^T, h]],  K = d^2H/dxt^2 + shift I,  b = d^2H/dxt ds,  h = d^2H/ds^2

    (``s = c lam``; :meth:`_Soft.hessian`, :meth:`_Soft.box_coupling`; ``d^2 (P A)/dlam^2 =
    4 P A``) by block elimination: one factorisation of ``K``, ``w = K^-1 b`` once, then per
    application one solve and the Schur complement ``h - b.w`` (the relaxed stiffness of the box,
    positive for a jammed packing with ``gauss_newton``).  ``gauss_newton=False`` gives the exact
    Hessian of ``H`` (plus the shift), used by the tests."""

    def make(y: np.ndarray):
        lam = float(y[-1]) / c
        xt = y[:-1].reshape(-1, 2)
        lu = _factor(sys.hessian(xt, lam, gauss_newton=gauss_newton, shift=shift))
        B, U_ll = sys.box_coupling(xt, lam, gauss_newton=gauss_newton)
        b = B / c
        h = (U_ll + 4.0 * P * (sys.L0 * np.exp(lam)) ** 2) / c**2
        w = lu.solve(b)
        schur = h - _dot(b, w)

        def apply(v: np.ndarray) -> np.ndarray:
            a = lu.solve(v[:-1])
            zs = (v[-1] - _dot(b, a)) / schur
            out = np.empty_like(v)
            out[:-1] = a - w * zs
            out[-1] = zs
            return out

        return apply

    return make
