"""The eigensolvers of :func:`grainmech.runtime.mechanics.dispersion.dispersion`: the lowest eigenpairs of the
mass-scaled Bloch matrix ``Kt = M^-1/2 K(k) M^-1/2`` (Hermitian positive semi-definite).

``dense_eigen``: ``numpy.linalg.eigh`` of the whole matrix (small cells).  ``shift_invert``: Arnoldi on
``(Kt - sigma I)^-1`` with ``sigma < 0`` just below the spectrum, so ``Kt - sigma I`` is positive definite and
its complex factorisation (:class:`ShiftInvertFactor`: SuperLU, or CHOLMOD with one symbolic analysis for
every wave vector) needs no pivoting.  They see only a Hermitian matrix, so they serve disks (three DOFs
per grain) and spheres (six) alike.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

#: seed of the Arnoldi start vector of :func:`shift_invert` (a fixed vector makes a run repeat bit for bit)
ARNOLDI_SEED = 20150301


def dense_eigen(Kt: sp.spmatrix, nb: int) -> tuple[np.ndarray, np.ndarray]:
    w, V = np.linalg.eigh(Kt.toarray())
    return w[:nb], V[:, :nb]


class ShiftInvertFactor:
    """The complex factorisation of ``Kt(k) - sigma I`` for each wave vector.

    ``splu``: SuperLU, symmetric mode, MMD ordering on ``A^T + A``, diagonal pivots (the matrix is
    Hermitian positive definite), a full factorisation per wave vector.  ``cholmod``: CHOLMOD's
    complex supernodal Cholesky (scikit-sparse); the pattern of ``K(k)`` does not depend on ``k``,
    so the fill-reducing ordering and symbolic analysis (``analyze``) are made once and every wave
    vector pays only the numeric factorisation (``cholesky_inplace``); a pattern that differs
    (an entry cancelled exactly) is analysed anew.
    """

    def __init__(self, solver: str):
        from grainmech.runtime.mechanics.factor import cholmod_available

        if solver not in ("auto", "splu", "cholmod"):
            raise ValueError(f"unknown solver {solver!r}; expected 'auto', 'splu' or 'cholmod'")
        if solver == "cholmod" and not cholmod_available():
            raise ValueError("solver='cholmod' needs scikit-sparse (sksparse.cholmod), which is not importable; "
                             "use solver='splu' or 'auto'")
        self.solver = ("cholmod" if cholmod_available() else "splu") if solver == "auto" else solver
        self._symbolic = None
        self._pattern = None
        self.n_analyses = 0

    def __call__(self, A: sp.csc_matrix):
        if self.solver == "splu":
            from scipy.sparse.linalg import splu

            # Hermitian positive definite: diagonal pivots suffice (as ex.Factor), symmetric MMD ordering
            lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
            return lu.solve
        from sksparse.cholmod import analyze

        A.sort_indices()
        same = (self._pattern is not None and self._pattern[0].shape == A.indptr.shape
                and self._pattern[1].shape == A.indices.shape and np.array_equal(self._pattern[0], A.indptr)
                and np.array_equal(self._pattern[1], A.indices))
        if not same:
            # supernodal: scikit-sparse's simplicial complex factorisation refuses Hermitian positive
            # definite matrices here (it reads the triangles inconsistently); the supernodal one is checked
            self._symbolic = analyze(A, mode="supernodal")
            self._pattern = (A.indptr.copy(), A.indices.copy())
            self.n_analyses += 1
        self._symbolic.cholesky_inplace(A)
        # one solve checked against A: a wrong factor must not pass as eigenvalues
        n = A.shape[0]
        b = np.exp(1j * np.arange(n)) * (1.0 + np.arange(n) % 7)
        r = np.linalg.norm(A @ self._symbolic(b) - b) / np.linalg.norm(b)
        if not r < 1e-8:
            raise FloatingPointError(f"the CHOLMOD factorisation of K(k) - sigma I solves with relative residual "
                                     f"{r:.1e}; use solver='splu'")
        return self._symbolic


def shift_invert(Kt: sp.csr_matrix, nb: int, sigma: float, factor: ShiftInvertFactor) -> tuple[np.ndarray, np.ndarray]:
    """The ``nb`` lowest eigenpairs of the Hermitian PSD ``Kt``: Arnoldi on ``(Kt - sigma I)^-1``, one complex
    factorisation (``factor``)."""
    from scipy.sparse.linalg import LinearOperator, eigs

    n = Kt.shape[0]
    A = sp.csc_matrix(Kt - sigma * sp.eye(n, format="csr"))
    solve = factor(A)
    op = LinearOperator((n, n), matvec=solve, dtype=complex)
    # a fixed start vector: ARPACK's own is random, so a cell with little room for shifts (nb near n) failed
    # in about one run in 30 and every run's last bits differed; a seeded Gaussian meets every eigenspace
    rng = np.random.default_rng(ARNOLDI_SEED)
    v0 = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    mu, V = eigs(op, k=nb, which="LM", tol=0.0, ncv=min(n - 1, max(2 * nb + 1, 24)), v0=v0)
    lam = sigma + 1.0 / mu.real
    order = np.argsort(lam)
    V = V[:, order]
    V /= np.linalg.norm(V, axis=0)
    return lam[order], V
