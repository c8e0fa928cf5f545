"""derive/tensors_3d.py itself (not the committed generated modules) against moments by quadrature.

Eqs. (29)-(31) in 3-D (docs/conventions.md, "Contact stiffness and tensors"):
``C_ijkl = l^2 N_p [k_n M_ikjl + k_s (d_ik M_jl - M_ikjl)]``,
``A^g_ijklmn = l^4 N_p / 4 [k_n M_iljkmn + k_s (d_il M_jkmn - M_iljkmn)]``,
``A^u_ijklmn = l^2 N_p sum_pq e_lmq e_ijp [G d_pq M_kn + (G_t - G) M_pqkn]``,
with the moments ``M_i1..ir = int n_i1 .. n_ir xi dOmega`` computed here by Gauss-Legendre
quadrature in cos(theta) (20 nodes) times 40 equispaced azimuths: exact for the polynomials of
degree <= 39 in n that these integrands (degree <= 8 with xi) are.  Densities: isotropic
``1/(4 pi)`` and ``(1 + a Y_20)/(4 pi)``, ``Y_20 = sqrt 5 (3 cos^2 theta - 1)/2``.  The permutation
symbol is written out by hand.  Tolerance 1e-12 relative: sums of O(1e3) products of rounded
quadrature weights.
"""

import itertools

import numpy as np
import pytest
import sympy as sp

from grainmech.derive import tensors_3d as T3

VALUES = {T3.k_n: 17.5, T3.k_s: 8.75, T3.G: 0.3, T3.G_t: 0.1, T3.l: 1.3, T3.N_p: 2.0}
EPS = np.zeros((3, 3, 3))
EPS[0, 1, 2] = EPS[1, 2, 0] = EPS[2, 0, 1] = 1.0
EPS[0, 2, 1] = EPS[2, 1, 0] = EPS[1, 0, 2] = -1.0


def quadrature(a20=0.0):
    x, w = np.polynomial.legendre.leggauss(20)
    phi = 2 * np.pi * np.arange(40) / 40
    X, P = np.meshgrid(x, phi, indexing="ij")
    s = np.sqrt(1 - X**2)
    n = np.stack([s * np.cos(P), s * np.sin(P), X], axis=-1).reshape(-1, 3)
    xi = (1 + a20 * np.sqrt(5) * (3 * X**2 - 1) / 2) / (4 * np.pi)
    wt = (np.repeat(w, 40).reshape(20, 40) * (2 * np.pi / 40) * xi).ravel()
    return n, wt


def moments(rank, a20=0.0):
    """``int n_a n_b ... xi dOmega`` [3]*rank by the quadrature."""
    n, wt = quadrature(a20)
    letters = "abcdef"[:rank]
    return np.einsum(",".join(["q"] + [f"q{c}" for c in letters]) + "->" + letters, wt, *([n] * rank))


def reference(a20=0.0):
    kn, ks, G, Gt, l, Np = (VALUES[s] for s in (T3.k_n, T3.k_s, T3.G, T3.G_t, T3.l, T3.N_p))
    d = np.eye(3)
    M2, M4, M6 = moments(2, a20), moments(4, a20), moments(6, a20)
    C = l**2 * Np * (kn * M4.transpose(0, 2, 1, 3) + ks * (np.einsum("ik,jl->ijkl", d, M2) - M4.transpose(0, 2, 1, 3)))
    # M_iljkmn as [i, j, k, l, m, n]
    M6r = np.einsum("iljkmn->ijklmn", M6)
    Ag = l**4 * Np / 4 * (kn * M6r + ks * (np.einsum("il,jkmn->ijklmn", d, M4) - M6r))
    Au = l**2 * Np * (G * np.einsum("lmq,ijq,kn->ijklmn", EPS, EPS, M2)
                      + (Gt - G) * np.einsum("lmq,ijp,pqkn->ijklmn", EPS, EPS, M4))
    return C, Ag, Au


def numeric(a, extra=None):
    subs = {**VALUES, **(extra or {})}
    return np.array([float(sp.sympify(e).xreplace(subs)) for e in a.ravel()]).reshape(a.shape)


def test_levi_civita_by_hand():
    for i, j, k in itertools.product(range(3), repeat=3):
        v = T3.levi_civita(i, j, k)
        assert type(v) is int and v == EPS[i, j, k], (i, j, k)


def test_isotropic_moments_are_exact_rationals():
    M2 = T3.moment_tensor(2, ())
    assert M2.shape == (3, 3)
    assert M2.tolist() == [[sp.Rational(1, 3) if i == j else 0 for j in range(3)] for i in range(3)]
    M4 = T3.moment_tensor(4, ())
    assert M4.shape == (3,) * 4 and M4[0, 0, 0, 0] == sp.Rational(1, 5) and M4[0, 0, 1, 1] == sp.Rational(1, 15)


@pytest.mark.parametrize("coeffs", [{}, {"a2_0": 0}, None], ids=["isotropic", "zero coefficient", "general"])
def test_isotropic_closed_forms_against_quadrature(coeffs):
    cf = T3.closed_forms(coeffs)
    extra = None if coeffs is not None else {s: 0 for s in T3.sphere.COEFF_SYMBOLS}
    C, Ag, Au = reference()
    for got, want in ((cf.C_tensor, C), (cf.A_g_tensor, Ag), (cf.A_u_tensor, Au)):
        np.testing.assert_allclose(numeric(got, extra), want, rtol=0, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize("a", [sp.Rational(1, 10), sp.Integer(1)])
def test_anisotropic_closed_forms_against_quadrature(a):
    # a2_0 given, every other coefficient missing (= 0); the tensors are linear in it, so a = 1 (not a
    # density: xi < 0 near the equator) is as good a check as 1/10
    cf = T3.closed_forms({T3.sphere.COEFF_SYMBOLS[T3.sphere.COEFF_NAMES.index("a2_0")]: a})
    C, Ag, Au = reference(float(a))
    C0, _, _ = reference(0.0)
    assert np.abs(C - C0).max() > 1e-3 * np.abs(C).max()           # the coefficient matters
    for got, want in ((cf.C_tensor, C), (cf.A_g_tensor, Ag), (cf.A_u_tensor, Au)):
        np.testing.assert_allclose(numeric(got), want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_sphere_average_and_isotropic_density_by_hand():
    # <n1^a n2^b n3^c> = (a-1)!!(b-1)!!(c-1)!!/(a+b+c+1)!! (conventions): <n1^2> = 1/3, <n1^2 n2^2> = 1/15,
    # <n3^4> = 3/15; with xi = (1 + a2_0 Y_20)/(4 pi), <n3^2> = 1/3 + a2_0 sqrt 5 <x^2 (3x^2 - 1)/2> =
    # 1/3 + a2_0 sqrt 5 (3/5 - 1/3)/2 = 1/3 + 2 sqrt 5 a2_0 / 15
    S = T3.sphere
    n1, n2, n3 = S.N_VEC
    c = sp.Symbol("c")
    assert S.average(n1**2 + 3 * n1**2 * n2**2, ()) == sp.Rational(8, 15)
    assert S.average(c * n3**4, ()) == c / 5
    assert S.average(sp.Integer(0), ()) == 0 and S.average(sp.Integer(0)) == 0
    assert S.average(sp.Integer(1)) == 1                       # normalised whatever the coefficients
    a20 = S.COEFF_SYMBOLS[S.COEFF_NAMES.index("a2_0")]
    assert sp.simplify(S.average(n3**2) - (sp.Rational(1, 3) + 2 * sp.sqrt(5) * a20 / 15)) == 0
    iso = S.isotropic()
    assert (iso.coeffs, iso.source, iso.kind) == ({}, "1/(4*pi)", "isotropic")
