"""The eigensolvers of the Bloch matrix (runtime.mechanics.bloch_eigen) against spectra known by construction.

References written here, none from the code under test:

* Hermitian positive semi-definite matrices ``Q diag(lam) Q^H`` with ``Q`` unitary and ``lam`` chosen: their
  lowest eigenpairs are ``lam`` and the columns of ``Q`` (up to a phase);
* the Bloch matrix of two small sphere crystals (``sc:2:1:1``, ``bcc:1:1:1``) assembled bond by bond in a loop
  (neighbours by brute force over the 27 images; relative motion ``delta = u_b - u_a + [n]_x (R_a w_a + R_b
  w_b)``, ``theta = w_b - w_a``, energy with ``K_n n n + K_s (I - n n)`` and ``G_t n n + G (I - n n)``, phase
  ``exp(i k.l)`` on the ``b`` end), its mass-scaled eigenvalues from ``numpy.linalg.eigvalsh``;
* CHOLMOD's side of :class:`ShiftInvertFactor` with a stand-in ``sksparse.cholmod`` whose ``analyze`` solves by
  ``numpy.linalg.solve`` and records what it was asked (scikit-sparse need not be installed), so the reuse of
  one symbolic analysis per sparsity pattern and the residual check are seen without it.

Tolerances: ARPACK with ``tol = 0`` and ``eigh`` both reach ~1e-13 of the largest eigenvalue on matrices of
norm <= 30 (bound 1e-10 relative, 1e-12 absolute); a solve by SuperLU or LAPACK of a matrix of condition
number <= 100 to 1e-13 relative.
"""

import itertools
import sys
import types

import numpy as np
import pytest
import scipy.sparse as sp

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics import bloch_eigen as be
from helpers import hermitian_tridiagonal

KN, KS, G_ROLL, G_TWIST = 17.5, 8.75, 0.3, 0.2
RHO = 2650.0


def known_matrix(lam, seed):
    """``(Kt csr, Q)`` with ``Kt = Q diag(lam) Q^H``, ``Q`` a random unitary."""
    rng = np.random.default_rng(seed)
    n = len(lam)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n)))
    K = (Q * np.asarray(lam, float)[None, :]) @ Q.conj().T
    return sp.csr_matrix((K + K.conj().T) / 2), Q


def assert_modes(V, Q, nb):
    """Each column of V is the corresponding column of Q up to a phase, with unit norm."""
    np.testing.assert_allclose(np.linalg.norm(V, axis=0), np.ones(nb), rtol=1e-14)
    np.testing.assert_allclose(np.abs(np.sum(Q[:, :nb].conj() * V, axis=0)), np.ones(nb), rtol=1e-10)


LAM = np.array([0.0, 0.4, 1.0, 1.7, 2.5, 3.3, 4.0] + list(np.linspace(5.0, 30.0, 23)))   # 30 distinct values


def test_dense_eigen_returns_the_lowest_pairs():
    Kt, Q = known_matrix(LAM, 0)
    w, V = be.dense_eigen(Kt, 4)
    assert w.shape == (4,) and V.shape == (30, 4)
    np.testing.assert_allclose(w, LAM[:4], rtol=1e-12, atol=1e-12 * LAM.max())
    assert_modes(V, Q, 4)


@pytest.mark.parametrize("nb", [1, 3, 5])
def test_shift_invert_returns_the_lowest_pairs_ascending_with_unit_columns(nb):
    Kt, Q = known_matrix(LAM, 1)
    w, V = be.shift_invert(Kt, nb, -1e-3, be.ShiftInvertFactor("splu"))
    assert w.shape == (nb,) and V.shape == (30, nb) and w.dtype == float
    np.testing.assert_allclose(w, LAM[:nb], rtol=1e-10, atol=1e-12)
    assert_modes(V, Q, nb)


def test_shift_invert_with_more_branches_than_the_default_krylov_size():
    # nb = 25 of 60: ARPACK needs ncv > nb + 1, so the Krylov size must grow with nb (2 nb + 1 = 51), not stay 24
    lam = np.concatenate([[0.0], np.linspace(0.1, 30.0, 59)])
    Kt, Q = known_matrix(lam, 5)
    w, V = be.shift_invert(Kt, 25, -1e-3, be.ShiftInvertFactor("splu"))
    np.testing.assert_allclose(w, lam[:25], rtol=1e-10, atol=1e-12)
    assert_modes(V, Q, 25)


def test_shift_invert_on_the_smallest_matrix_arpack_takes():
    # n = 6, nb = 3: ARPACK needs nb + 1 < ncv <= n, so ncv = n - 1 = 5 is the one Krylov size below n
    lam = np.array([0.0, 0.2, 0.9, 2.0, 3.5, 5.0])
    Kt, Q = known_matrix(lam, 2)
    w, V = be.shift_invert(Kt, 3, -1e-4, be.ShiftInvertFactor("splu"))
    np.testing.assert_allclose(w, lam[:3], rtol=1e-10, atol=1e-12)
    assert_modes(V, Q, 3)


def test_shift_invert_repeats_bit_for_bit_with_nb_near_n():
    # nb = n - 3 leaves ARPACK two shifts: with its random start vector such a case failed now and then and its
    # last bits moved from run to run; the seeded start vector (ARNOLDI_SEED) makes every run the same, and the
    # pairs are still the known ones
    lam = np.concatenate([[0.0], np.linspace(0.2, 9.0, 23)])
    Kt, Q = known_matrix(lam, 6)
    runs = [be.shift_invert(Kt, 21, -1e-3, be.ShiftInvertFactor("splu")) for _ in range(3)]
    for w, V in runs[1:]:
        assert np.array_equal(w, runs[0][0]) and np.array_equal(V, runs[0][1])
    np.testing.assert_allclose(runs[0][0], lam[:21], rtol=1e-10, atol=1e-12)
    assert_modes(runs[0][1], Q, 21)


def test_shift_invert_ignores_a_shift_far_from_the_spectrum():
    # the shift sets only which eigenvalues ARPACK finds first (the lowest, nearest sigma); any sigma < 0 gives
    # the same eigenpairs of Kt, the shift added back exactly
    Kt, Q = known_matrix(LAM, 3)
    for sigma in (-1e-6, -0.5, -3.0):
        w, V = be.shift_invert(Kt, 4, sigma, be.ShiftInvertFactor("splu"))
        np.testing.assert_allclose(w, LAM[:4], rtol=1e-10, atol=1e-11)
        assert_modes(V, Q, 4)


def test_the_splu_factor_solves_its_matrix():
    Kt, _ = known_matrix(LAM + 1.0, 4)                   # positive definite, condition number 31
    A = sp.csc_matrix(Kt)
    b = np.arange(1.0, 31.0) - 2j
    x = be.ShiftInvertFactor("splu")(A)(b)
    np.testing.assert_allclose(x, np.linalg.solve(A.toarray(), b), rtol=1e-13)


# ---- sphere crystals, bond by bond ---------------------------------------------------------------------------------

def cross_matrix(n):
    return np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])


def bond_by_bond(asm, k):
    """(K(k) [6 N, 6 N], mass diagonal [6 N]) of a sphere cell, per-sphere DOFs (u1, u2, u3, w1, w2, w3)."""
    x, R, cell = asm.centres, asm.radii, asm.cell
    N = len(R)
    K = np.zeros((6 * N, 6 * N), dtype=complex)
    for a, b in itertools.combinations_with_replacement(range(N), 2):
        for s in itertools.product((-1, 0, 1), repeat=3):
            if a == b and (not any(s) or s < (0, 0, 0)):
                continue                                  # a sphere and its images: each bond once
            l = x[b] + cell @ np.array(s, float) - x[a]
            if np.linalg.norm(l) > (R[a] + R[b]) * (1 + 1e-9):
                continue
            n = l / np.linalg.norm(l)
            nn = np.outer(n, n)
            L = np.zeros((6, 6 * N), dtype=complex)
            ph = np.exp(1j * (k @ l))
            L[:3, 6 * a:6 * a + 3] += -np.eye(3)
            L[:3, 6 * b:6 * b + 3] += ph * np.eye(3)
            L[:3, 6 * a + 3:6 * a + 6] += R[a] * cross_matrix(n)
            L[:3, 6 * b + 3:6 * b + 6] += ph * R[b] * cross_matrix(n)
            L[3:, 6 * a + 3:6 * a + 6] += -np.eye(3)
            L[3:, 6 * b + 3:6 * b + 6] += ph * np.eye(3)
            D = np.zeros((6, 6))
            D[:3, :3] = KN * nn + KS * (np.eye(3) - nn)
            D[3:, 3:] = G_TWIST * nn + G_ROLL * (np.eye(3) - nn)
            K += L.conj().T @ D @ L
    m = RHO * 1e-15 * 4 / 3 * np.pi * R**3
    mass = np.concatenate([[mg] * 3 + [0.4 * mg * r**2] * 3 for mg, r in zip(m, R)])
    return K, mass


@pytest.mark.parametrize("spec", ["sc:2:1:1", "bcc:1:1:1"])
def test_both_solvers_on_sphere_crystals_against_the_bond_by_bond_matrix(spec):
    from grainmech.runtime.mechanics.dispersion import dispersion

    asm = from_spec(spec)
    k = np.array([[0.3, -0.7, 1.1], [1.9, 0.4, -0.2]])
    ref = []
    for kv in k:
        K, mass = bond_by_bond(asm, kv)
        s = 1 / np.sqrt(mass)
        ref.append(np.sqrt(np.linalg.eigvalsh(s[:, None] * K * s[None, :])[:5]))
    ref = np.array(ref)
    kw = dict(k_n=KN, k_s=KS, G=G_ROLL, G_t=G_TWIST, n_branches=5)
    d = dispersion(asm, k, method="dense", **kw)
    s = dispersion(asm, k, method="sparse", solver="splu", **kw)
    assert d.diagnostics["method"].startswith("dense") and "shift-invert" in s.diagnostics["method"]
    # eigh and ARPACK (tol = 0) to ~1e-13 of the largest omega^2: 1e-10 relative on these omega (none near 0)
    np.testing.assert_allclose(d.omega, ref, rtol=1e-10)
    np.testing.assert_allclose(s.omega, ref, rtol=1e-10)


# ---- the CHOLMOD side, with a stand-in for scikit-sparse ------------------------------------------------------------

class StandIn:
    """``analyze(A, mode=...)``'s result: ``cholesky_inplace(A)`` takes the numbers, ``self(b)`` solves densely;
    ``error`` scales the solution (a factor that solves badly)."""

    calls = []

    def __init__(self, A, mode, error):
        self.mode, self.error, self.A = mode, error, None
        StandIn.calls.append(("analyze", mode, A.indptr.copy(), A.indices.copy(), A.has_sorted_indices))

    def cholesky_inplace(self, A):
        StandIn.calls.append(("factor",))
        self.A = A.toarray()

    def __call__(self, b):
        return np.linalg.solve(self.A, b) * (1.0 + self.error)


@pytest.fixture
def fake_cholmod(monkeypatch):
    state = {"error": 0.0}
    mod = types.ModuleType("sksparse.cholmod")
    mod.analyze = lambda A, mode="simplicial": StandIn(A, mode, state["error"])
    pkg = types.ModuleType("sksparse")
    pkg.cholmod = mod
    monkeypatch.setitem(sys.modules, "sksparse", pkg)
    monkeypatch.setitem(sys.modules, "sksparse.cholmod", mod)
    StandIn.calls = []
    return state




def test_cholmod_is_analysed_once_per_pattern_supernodal_on_sorted_indices(fake_cholmod):
    f = be.ShiftInvertFactor("cholmod")
    assert f.solver == "cholmod" and f.n_analyses == 0
    assert be.ShiftInvertFactor("auto").solver == "cholmod"     # importable: auto takes it
    b = np.arange(1.0, 21.0) + 1j
    A1, A2 = hermitian_tridiagonal(20, 1), hermitian_tridiagonal(20, 2)               # one pattern, other numbers
    A3 = hermitian_tridiagonal(20, 3, [(0, 5)])                              # two more entries: same indptr shape, not same
    A4 = hermitian_tridiagonal(20, 4, [(0, 5), (3, 12)])
    A5 = hermitian_tridiagonal(20, 5, [(2, 5)])                              # as many entries as A3, in other places
    for A, want_analyses in ((A1, 1), (A2, 1), (A3, 2), (A3.copy(), 2), (A4, 3), (A5, 4), (A5.copy(), 4)):
        solve = f(A.copy())
        np.testing.assert_allclose(solve(b), np.linalg.solve(A.toarray(), b), rtol=1e-13)
        assert f.n_analyses == want_analyses
    analyses = [c for c in StandIn.calls if c[0] == "analyze"]
    assert len(analyses) == 4 and all(c[1] == "supernodal" and c[4] for c in analyses)
    assert sum(c[0] == "factor" for c in StandIn.calls) == 7     # a numeric factorisation per matrix
    np.testing.assert_array_equal(f._pattern[0], A5.indptr)
    np.testing.assert_array_equal(f._pattern[1], A5.indices)


def test_cholmod_indices_are_sorted_before_the_pattern_is_compared(fake_cholmod):
    f = be.ShiftInvertFactor("cholmod")
    A = hermitian_tridiagonal(12, 6)
    f(A.copy())
    # the same matrix with the row indices of each column reversed (unsorted, same entries): the same pattern
    B = A.copy()
    for c in range(B.shape[1]):
        lo, hi = B.indptr[c], B.indptr[c + 1]
        B.indices[lo:hi] = B.indices[lo:hi][::-1].copy()
        B.data[lo:hi] = B.data[lo:hi][::-1].copy()
    B.has_sorted_indices = False
    solve = f(B)
    assert f.n_analyses == 1
    b = np.ones(12) * (1 + 1j)
    np.testing.assert_allclose(solve(b), np.linalg.solve(A.toarray(), b), rtol=1e-13)


def test_a_cholmod_factor_that_solves_badly_is_refused_with_its_residual(fake_cholmod):
    fake_cholmod["error"] = 1e-6
    with pytest.raises(FloatingPointError, match=r"^the CHOLMOD factorisation of K\(k\) - sigma I solves with "
                                                 r"relative residual 1\.0e-06; use solver='splu'$"):
        be.ShiftInvertFactor("cholmod")(hermitian_tridiagonal(16, 7))
    fake_cholmod["error"] = 5e-9                    # below the bound 1e-8: accepted
    be.ShiftInvertFactor("cholmod")(hermitian_tridiagonal(16, 7))
    fake_cholmod["error"] = np.nan                  # a NaN residual is not below the bound
    with pytest.raises(FloatingPointError, match=r"relative residual nan"):
        be.ShiftInvertFactor("cholmod")(hermitian_tridiagonal(16, 7))


def test_shift_invert_through_the_cholmod_side(fake_cholmod):
    Kt, Q = known_matrix(LAM, 8)
    f = be.ShiftInvertFactor("cholmod")
    w, V = be.shift_invert(Kt, 4, -1e-3, f)
    np.testing.assert_allclose(w, LAM[:4], rtol=1e-10, atol=1e-12)
    assert_modes(V, Q, 4)
    be.shift_invert(known_matrix(LAM, 9)[0], 4, -1e-3, f)       # a dense pattern again: no new analysis
    assert f.n_analyses == 1
