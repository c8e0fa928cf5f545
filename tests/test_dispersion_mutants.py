"""Tests of the sparse dispersion path that mutation testing asked for (docs/testing.md, dispersion).

Reference: the dense Hermitian eigensolver (``method='dense'``, LAPACK ``eigh`` of the whole Bloch matrix).
"""

import numpy as np

from grainmech.runtime.mechanics.dispersion import dispersion
from grainmech.runtime.packing import tridisperse

KN, KS = 17.5, 8.75


def test_sparse_path_converges_twelve_branches_of_a_packing_to_round_off():
    # ARPACK's tolerance must be 0 (machine precision): 12 branches of a tridisperse packing of 64 grains
    # (189 DOFs) with ncv = 25 Krylov vectors do not converge in ARPACK's first pass; with tol = 1.0 the
    # sparse omegas differed from the dense ones by 9e-4 of the largest (measured), with tol = 0 by 1e-13
    a = tridisperse(64, 1)
    k = np.array([[0.3, 0.1], [2.0, 1.0]])
    kw = dict(k_n=KN, k_s=KS, k_ns=1.0, G=0.2, n_branches=12)
    d = dispersion(a, k, method="dense", **kw)
    s = dispersion(a, k, method="sparse", solver="splu", **kw)
    assert "shift-invert" in s.diagnostics["method"]
    np.testing.assert_allclose(s.omega, d.omega, rtol=1e-10, atol=1e-10 * d.omega.max())
