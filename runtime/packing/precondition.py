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
iterations as the network changes.  It serves the fixed-box finish of
``tridisperse(solver="preconditioned")``: 12-31 iterations from a residual of 1e-3 to 1e-6 at
N = 288-1152, but about 1000 at N = 4608, overlap 1e-4, where contacts still open and close
(docs/packing.md).  The same idea on the
enthalpy (positions and box, the bordered stiffness by block elimination) was measured and
dropped: it needed 24 iterations on one packing and 1368 on another (N = 1152, overlap 1e-2),
where the line search cut nearly every step as contacts opened and closed.  Deterministic (SuperLU is serial), so packings stay
bit-identical from a seed.
"""

from __future__ import annotations

import numpy as np

from grainmech.runtime.packing.soft import Soft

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


def box_preconditioner(sys: Soft, shift: float = SHIFT):
    """``make(y) -> apply`` for the fixed box: ``apply(v) = (K_GN(y) + shift I)^-1 v``, ``v`` [dim n]."""

    def make(y: np.ndarray):
        return _factor(sys.hessian(y.reshape(-1, sys.dim), gauss_newton=True, shift=shift)).solve

    return make
