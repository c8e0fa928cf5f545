"""grainmech.derive.average and grainmech.derive.tensors against sympy.integrate and numerical quadrature."""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from grainmech.derive import average, tensors
from grainmech.derive.density import parse_density

T = sp.Symbol("t", real=True)


@pytest.mark.parametrize("p,q", [(0, 0), (2, 0), (0, 2), (4, 0), (2, 2), (4, 2), (3, 1), (6, 0), (1, 0)])
def test_moments_match_sympy_integrate(p, q):
    ref = sp.integrate(sp.cos(T) ** p * sp.sin(T) ** q, (T, 0, 2 * sp.pi)) / (2 * sp.pi)
    assert sp.simplify(average.moment(p, q) - ref) == 0


def test_monomial_average_with_harmonics_matches_quadrature():
    # xi = (1/2pi)(1 + a2 cos 2t + b2 sin 2t + a4 cos 4t + b4 sin 4t + a6 cos 6t + b6 sin 6t)
    h = {"a2": 0.3, "b2": -0.2, "a4": 0.1, "b4": 0.05, "a6": -0.07, "b6": 0.02}
    xi = lambda t: (1 + sum(h[f"a{m}"] * np.cos(m * t) + h[f"b{m}"] * np.sin(m * t) for m in (2, 4, 6))) / (2 * np.pi)
    subs = {average.HARMONIC_SYMBOLS[m][k]: h[f"{'ab'[k]}{m}"] for m in (2, 4, 6) for k in (0, 1)}
    for p, q in [(4, 0), (3, 1), (2, 2), (1, 3), (6, 0), (5, 1), (3, 3), (2, 4)]:
        got = float(average.monomial_average(p, q).subs(subs))
        # equispaced trapezoid rule: exact for trigonometric polynomials of degree < 64
        t = np.arange(64) * (2 * np.pi / 64)
        ref = float(np.mean(np.cos(t) ** p * np.sin(t) ** q * xi(t)) * 2 * np.pi)
        assert got == pytest.approx(ref, rel=1e-12, abs=1e-14)


def test_parameter_named_like_a_harmonic_is_not_substituted_twice():
    # xi = (1 + a4 cos 2t)/(2 pi): its a2 is the parameter a4 and its a4 harmonic is 0
    d = parse_density("(1 + a4*cos(2*t))/(2*pi)")
    cf = tensors.closed_forms(d.harmonics().coeffs)
    val = 0.4
    (a4,) = d.params
    got = float(cf.C_M[0, 0].subs({a4: val, tensors.k_n: 1, tensors.k_s: 0, tensors.l: 1, tensors.N_p: 1}))
    # C^M_1111 with k_s = 0: <cos^4 t> under xi, by quadrature
    ref = quad(lambda t: np.cos(t) ** 4 * (1 + val * np.cos(2 * t)) / (2 * np.pi), 0, 2 * np.pi, epsrel=1e-13)[0]
    assert got == pytest.approx(ref, rel=1e-12)


# ------------------------------------------- the closed forms of eqs. (29)-(31) against quadrature

K_N, K_S, K_NS, G_, L_, NP_ = 1.7, 0.6, 0.25, 0.35, 1.3, 2.1
HARM = {"a2": 0.3, "b2": -0.2, "a4": 0.1, "b4": 0.05, "a6": -0.07, "b6": 0.02}


def _trapezoid_tensors(h):
    """Eqs. (29)-(31) written out index by index in numpy, averaged by the 64-point equispaced rule
    (exact: the integrands times xi are trigonometric polynomials of degree <= 12 < 64)."""
    t = np.arange(64) * (2 * np.pi / 64)
    xi = (1 + sum(h.get(f"a{m}", 0) * np.cos(m * t) + h.get(f"b{m}", 0) * np.sin(m * t) for m in (2, 4, 6))) / (2 * np.pi)
    w = xi * (2 * np.pi / 64)                                  # quadrature weight x density
    n = np.stack([np.cos(t), np.sin(t)], axis=1)              # eq. (28)
    s = np.stack([-np.sin(t), np.cos(t)], axis=1)
    K = (K_N * np.einsum("ti,tj->tij", n, n) + K_S * np.einsum("ti,tj->tij", s, s)
         + K_NS * (np.einsum("ti,tj->tij", n, s) + np.einsum("ti,tj->tij", s, n)))   # eq. (34)
    e = np.array([[0.0, 1.0], [-1.0, 0.0]])                   # e_ij3
    C = L_**2 * NP_ * np.einsum("t,tik,tj,tl->ijkl", w, K, n, n)                                   # eq. (29)
    Ag = L_**4 * NP_ / 4 * np.einsum("t,til,tj,tk,tm,tn->ijklmn", w, K, n, n, n, n)               # eq. (31a)
    Au = L_**2 * NP_ * G_ * np.einsum("t,lm,ij,tk,tn->ijklmn", w, e, e, n, n)                    # eq. (31b)
    return C, Ag, Au


def _numbers(a, subs):
    return np.vectorize(lambda x: float(sp.sympify(x).xreplace(subs)), otypes=[float])(np.asarray(a, dtype=object))


@pytest.mark.parametrize("case", ["general", "isotropic", "numeric harmonics", "unit harmonics"])
def test_closed_forms_match_quadrature_of_eqs_29_31(case):
    # the three routes of closed_forms: the general Fourier form (harmonics=None, numbers substituted
    # here), the isotropic fast path ({}), and a density's harmonics substituted by closed_forms itself
    # (also with every harmonic 1: only all zeros is the isotropic density)
    from grainmech.derive import notation

    sym = {average.HARMONIC_SYMBOLS[m][k]: HARM[f"{'ab'[k]}{m}"] for m in (2, 4, 6) for k in (0, 1)}
    if case == "general":
        cf, h, subs = tensors.closed_forms(None), HARM, dict(sym)
    elif case == "isotropic":
        cf, h, subs = tensors.closed_forms({}), {}, {}
        assert cf.C_M.free_symbols <= {tensors.k_n, tensors.k_s, tensors.k_ns, tensors.l, tensors.N_p}
    elif case == "unit harmonics":
        cf, h, subs = tensors.closed_forms({k: sp.Integer(1) for k in sym}), dict.fromkeys(HARM, 1.0), {}
    else:
        exact = {k: sp.Rational(v).limit_denominator(1000) for k, v in sym.items()}
        cf, h, subs = tensors.closed_forms(exact), HARM, {}
        assert not cf.A_g.free_symbols & set(sym)
    subs.update({tensors.k_n: K_N, tensors.k_s: K_S, tensors.k_ns: K_NS, tensors.G: G_, tensors.l: L_, tensors.N_p: NP_})
    C, Ag, Au = _trapezoid_tensors(h)
    tol = dict(rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(_numbers(cf.C_tensor, subs), C, **tol)
    np.testing.assert_allclose(_numbers(cf.A_g_tensor, subs), Ag, **tol)
    np.testing.assert_allclose(_numbers(cf.A_u_tensor, subs), Au, **tol)
    mats = cf.matrices()
    assert list(mats) == ["C_M", "C_m", "A_g", "A_u"]
    np.testing.assert_allclose(_numbers(mats["C_M"], subs), notation.C_M_matrix(C), **tol)
    np.testing.assert_allclose(_numbers(mats["C_m"], subs), notation.C_m_matrix(C), **tol)
    np.testing.assert_allclose(_numbers(mats["A_g"], subs), notation.A_matrix(Ag), **tol)
    np.testing.assert_allclose(_numbers(mats["A_u"], subs), notation.A_matrix(Au), **tol)


def test_isotropic_sets_every_harmonic_to_zero():
    # xi = 1/(2 pi): a_m = b_m = 0 for m = 1..6, odd ones included; other symbols untouched
    x = sp.Symbol("x")
    expr = 2 + x + sum((m + 1) * a + (m + 2) * b for m, (a, b) in average.HARMONIC_SYMBOLS.items())
    assert sp.expand(average.isotropic(expr) - (2 + x)) == 0
    assert set(average.HARMONIC_SYMBOLS) == {1, 2, 3, 4, 5, 6}
    # <cos^4 t> = 3/8 under the isotropic density, <cos^2 t sin^2 t> = 1/8 (hand: (p-1)!!(q-1)!!/(p+q)!!)
    assert average.isotropic(average.average(average.c**4)) == sp.Rational(3, 8)
    assert average.isotropic(average.average(average.c**2 * average.s**2)) == sp.Rational(1, 8)


def test_average_of_constants_is_the_constant():
    # xi is normalised: <1> = 1, <0> = 0, <k> = k for a coefficient free of (c, s)
    assert average.average(sp.Integer(1)) == 1
    assert average.average(sp.Integer(0)) == 0
    assert sp.expand(average.average(3 * tensors.k_n) - 3 * tensors.k_n) == 0


def test_isotropic_harmonics_give_the_eq_35_forms():
    # every even harmonic a2..b6 is 0; eq. (35): C11 = L(3 k_n + k_s)/8, C12 = L(k_n - k_s)/8,
    # C33 = L(k_n + k_s)/8 with L = l^2 N_p (k_ns does not enter the isotropic C^M)
    h = tensors.isotropic_harmonics()
    assert h == {average.HARMONIC_SYMBOLS[m][k]: 0 for m in (2, 4, 6) for k in (0, 1)}
    C = tensors.closed_forms(h).C_M
    L, kn, ks = tensors.l**2 * tensors.N_p, tensors.k_n, tensors.k_s
    hand = sp.Matrix([[L * (3 * kn + ks) / 8, L * (kn - ks) / 8, 0], [L * (kn - ks) / 8, L * (3 * kn + ks) / 8, 0],
                      [0, 0, L * (kn + ks) / 8]])
    assert sp.simplify(C - hand) == sp.zeros(3, 3)


def test_monomial_average_with_odd_harmonics_matches_quadrature():
    # a density with every harmonic 1..6: a monomial of degree d sees exactly the harmonics of order <= d with
    # the parity of d (orders given in any mix of parities)
    h = {m: (0.1 / m, -0.05 * m / 6) for m in range(1, 7)}
    t = np.arange(64) * (2 * np.pi / 64)
    xi = (1 + sum(a * np.cos(m * t) + b * np.sin(m * t) for m, (a, b) in h.items())) / (2 * np.pi)
    orders = (1, 2, 3, 4, 5, 6)
    subs = {average.HARMONIC_SYMBOLS[m][k]: h[m][k] for m in orders for k in (0, 1)}
    for p, q in [(1, 0), (0, 1), (2, 0), (1, 1), (3, 0), (2, 1), (4, 0), (1, 3), (5, 0), (3, 3), (2, 4)]:
        got = float(average.monomial_average(p, q, orders).subs(subs))
        ref = float(np.mean(np.cos(t) ** p * np.sin(t) ** q * xi) * 2 * np.pi)
        assert got == pytest.approx(ref, rel=1e-12, abs=1e-14), (p, q)
