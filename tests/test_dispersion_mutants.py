"""Tests of the sparse dispersion path that mutation testing asked for (docs/testing.md, dispersion).

Reference: the dense Hermitian eigensolver (``method='dense'``, LAPACK ``eigh`` of the whole Bloch matrix).
"""

import numpy as np

from grainmech.runtime.mechanics.dispersion import dispersion
from grainmech.runtime.packing import tridisperse
from helpers import hermitian_tridiagonal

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




def test_cholmod_factor_is_analysed_again_for_each_new_pattern():
    """The symbolic analysis is made once per sparsity pattern (the diagnostics' ``symbolic_analyses``):
    the same pattern twice, then two other patterns, gives 3 analyses, each factor solving its own matrix
    (checked against the dense ``numpy.linalg.solve``)."""
    import pytest

    pytest.importorskip("sksparse.cholmod")
    from grainmech.runtime.mechanics.dispersion import ShiftInvertFactor

    f = ShiftInvertFactor("cholmod")
    b = np.arange(1.0, 41.0) + 1j
    for A in (hermitian_tridiagonal(40, 1), hermitian_tridiagonal(40, 2), hermitian_tridiagonal(40, 3, [(0, 5)]),
              hermitian_tridiagonal(40, 4, [(0, 5), (3, 30)])):
        solve = f(A.copy())
        np.testing.assert_allclose(solve(b), np.linalg.solve(A.toarray(), b), rtol=1e-12)
    assert f.n_analyses == 3


def test_a_cholmod_factor_that_does_not_solve_its_matrix_is_refused(monkeypatch):
    """The check after each CHOLMOD factorisation: a factor whose solves are off by 1e-6 (relative, far
    above round-off, below any visible change of the omegas) raises, naming the residual and the
    way out, before any eigenvalue is computed from it."""
    import pytest

    cholmod = pytest.importorskip("sksparse.cholmod")
    from grainmech.runtime.mechanics.dispersion import ShiftInvertFactor

    real_analyze = cholmod.analyze

    class Off:
        def __init__(self, symbolic):
            self.symbolic = symbolic

        def cholesky_inplace(self, A):
            self.symbolic.cholesky_inplace(A)

        def __call__(self, b):
            return self.symbolic(b) * (1.0 + 1e-6)

    monkeypatch.setattr(cholmod, "analyze", lambda A, **kw: Off(real_analyze(A, **kw)))
    with pytest.raises(FloatingPointError, match=r"CHOLMOD factorisation of K\(k\) - sigma I solves with "
                                                 r"relative residual 1\.0e-06; use solver='splu'"):
        ShiftInvertFactor("cholmod")(hermitian_tridiagonal(40, 1))
