"""Tests of grainmech.derive.density: the density xi(t) of eq. (17a) and its harmonics.

Every expected value is independent of the code under test: scipy.integrate.quad of a
hand-written xi, sympy.integrate, mpmath's high-precision Bessel functions, or a hand
derivation stated in the comment.
"""

import math
import re

import mpmath
import numpy as np
import pytest
import scipy.integrate
import scipy.special
import sympy as sp

from grainmech.derive import density as D
from grainmech.derive.average import HARMONIC_SYMBOLS


def quad_harmonics(xi, order=6, points=None, epsabs=1e-13):
    """A0 = int xi, a_m = 2 int xi cos mt, b_m = 2 int xi sin mt by adaptive quadrature (reference)."""
    kw = dict(limit=400, epsabs=epsabs, epsrel=1e-13)
    if points is not None:
        kw["points"] = points
    A0 = scipy.integrate.quad(xi, 0.0, 2 * np.pi, **kw)[0]
    a = [A0] + [2 * scipy.integrate.quad(lambda s: xi(s) * np.cos(m * s), 0.0, 2 * np.pi, **kw)[0]
                for m in range(1, order + 1)]
    b = [0.0] + [2 * scipy.integrate.quad(lambda s: xi(s) * np.sin(m * s), 0.0, 2 * np.pi, **kw)[0]
                 for m in range(1, order + 1)]
    return np.array(a), np.array(b)


def exact_as_numbers(h, values, order=6):
    """Evaluate the exact harmonics of the code at parameter values with sympy/mpmath (not the code's numerics)."""
    subs = {sp.Symbol(k, real=True): v for k, v in values.items()}
    num = lambda e: float(sp.N(sp.sympify(e).subs(subs), 30))  # noqa: E731
    a = [num(h.A0)] + [num(h.coeffs[HARMONIC_SYMBOLS[m][0]]) for m in range(1, order + 1)]
    b = [0.0] + [num(h.coeffs[HARMONIC_SYMBOLS[m][1]]) for m in range(1, order + 1)]
    return np.array(a), np.array(b)


# (text, parameter values, hand-written xi for quad)
CASES = [
    ("(1 + e*cos(2*(t - t0)))/(2*pi)", {"e": 0.4, "t0": 0.3},
     lambda s: (1 + 0.4 * math.cos(2 * (s - 0.3))) / (2 * math.pi)),
    ("(1 + 0.3*cos(2*t) + 0.1*sin(4*t) + 0.2*cos(t) - 0.05*sin(6*t))/(2*pi)", {},
     lambda s: (1 + 0.3 * math.cos(2 * s) + 0.1 * math.sin(4 * s) + 0.2 * math.cos(s) - 0.05 * math.sin(6 * s))
     / (2 * math.pi)),
    ("cos(t - t0)**2*(1 + e*sin(3*t)**2)/pi", {"e": 0.7, "t0": -1.1},
     lambda s: math.cos(s + 1.1) ** 2 * (1 + 0.7 * math.sin(3 * s) ** 2) / math.pi),
    ("exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))", {"kappa": 1.0, "t0": 0.4},
     lambda s: math.exp(math.cos(2 * (s - 0.4))) / (2 * math.pi * scipy.special.i0(1.0))),
    ("exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))", {"kappa": 10.0, "t0": 0.4},
     lambda s: math.exp(10 * math.cos(2 * (s - 0.4))) / (2 * math.pi * scipy.special.i0(10.0))),
    ("c*exp(k*sin(3*t))*(1 + cos(t)**2)", {"c": 0.05, "k": 1.5},
     lambda s: 0.05 * math.exp(1.5 * math.sin(3 * s)) * (1 + math.cos(s) ** 2)),
]


@pytest.mark.parametrize("text,values,xi", CASES, ids=[c[0][:40] for c in CASES])
def test_exact_harmonics_match_quadrature(text, values, xi):
    d = D.parse_density(text)
    h = d.harmonics()
    assert h.method == "exact" and h.error_bound == 0.0
    assert set(h.coeffs) == {s for m in range(1, 7) for s in HARMONIC_SYMBOLS[m]}
    a_ref, b_ref = quad_harmonics(xi)
    a, b = exact_as_numbers(h, values)
    np.testing.assert_allclose(a, a_ref, rtol=0, atol=1e-10)
    np.testing.assert_allclose(b, b_ref, rtol=0, atol=1e-10)
    # the numeric evaluation of the same harmonics, and the trapezoid rule, agree with quad too
    an, bn, err = d.harmonics_numeric(values)
    np.testing.assert_allclose(an, a_ref, atol=1e-10)
    np.testing.assert_allclose(bn, b_ref, atol=1e-10)
    at, bt, errt = d.harmonics_numeric(values, n=1024)
    np.testing.assert_allclose(at, a_ref, atol=1e-10)
    np.testing.assert_allclose(bt, b_ref, atol=1e-10)
    assert errt < 1e-9


def test_trig_polynomial_reduction_matches_sympy_integrate():
    # reference: sympy.integrate of xi*cos(2t), xi*sin(2t) with a free parameter e and phase pi/5
    d = D.parse_density("(1 + e*cos(t - pi/5)**2)/(2*pi)")
    tt, e = D.t, sp.Symbol("e", real=True)
    xi = (1 + e * sp.cos(tt - sp.pi / 5) ** 2) / (2 * sp.pi)
    h = d.harmonics()
    a2, b2 = HARMONIC_SYMBOLS[2]
    ref_a2 = 2 * sp.integrate(xi * sp.cos(2 * tt), (tt, 0, 2 * sp.pi))
    ref_b2 = 2 * sp.integrate(xi * sp.sin(2 * tt), (tt, 0, 2 * sp.pi))
    assert sp.simplify(h.coeffs[a2] - ref_a2) == 0
    assert sp.simplify(h.coeffs[b2] - ref_b2) == 0
    # by hand: A0 = 1 + e/2, a4 = b4 = 0 (cos^2 has no 4th harmonic)
    assert sp.simplify(h.A0 - (1 + e / 2)) == 0
    assert h.coeffs[HARMONIC_SYMBOLS[4][0]] == 0 and h.coeffs[HARMONIC_SYMBOLS[4][1]] == 0


def test_symbolic_phase_gives_closed_form_by_hand():
    # by hand: (1 + e cos(2t - 2t0))/(2pi) has A0 = 1, a2 = e cos 2t0, b2 = e sin 2t0
    d = D.parse_density("(1 + e*cos(2*(t - t0)))/(2*pi)")
    e, t0 = sp.symbols("e t0", real=True)
    h = d.harmonics()
    assert d.params == (e, t0)
    assert h.A0 == 1
    assert sp.simplify(h.coeffs[HARMONIC_SYMBOLS[2][0]] - e * sp.cos(2 * t0)) == 0
    assert sp.simplify(h.coeffs[HARMONIC_SYMBOLS[2][1]] - e * sp.sin(2 * t0)) == 0
    assert all(h.coeffs[s] == 0 for m in (1, 3, 4, 5, 6) for s in HARMONIC_SYMBOLS[m])


def test_von_mises_bessel_form():
    # the closed form 2 I_{j/2}(kappa) cos(j t0)/I_0(kappa) of int exp(k cos 2(t-t0)) cos jt dt = 2 pi I_{j/2} cos j t0
    d = D.parse_density("exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))")
    kappa, t0 = sp.symbols("kappa t0", real=True)
    h = d.harmonics()
    for j in (2, 4, 6):
        aj, bj = HARMONIC_SYMBOLS[j]
        assert sp.simplify(h.coeffs[aj] - 2 * sp.besseli(j // 2, kappa) * sp.cos(j * t0) / sp.besseli(0, kappa)) == 0
        assert sp.simplify(h.coeffs[bj] - 2 * sp.besseli(j // 2, kappa) * sp.sin(j * t0) / sp.besseli(0, kappa)) == 0
    assert all(h.coeffs[s] == 0 for m in (1, 3, 5) for s in HARMONIC_SYMBOLS[m])
    assert h.A0 == 1


@pytest.mark.parametrize("kappa", [1e3, 1e4])
def test_von_mises_huge_concentration_matches_mpmath(kappa):
    # reference: mpmath.besseli at 40 digits, a_2j = 2 I_j(k)/I_0(k) cos(2 j t0)
    t0 = 0.25
    with mpmath.workdps(40):
        ratio = [float(mpmath.besseli(j, kappa) / mpmath.besseli(0, kappa)) for j in range(4)]
    a_ref = np.array([1, 0, 2 * ratio[1] * math.cos(2 * t0), 0, 2 * ratio[2] * math.cos(4 * t0), 0,
                      2 * ratio[3] * math.cos(6 * t0)])
    b_ref = np.array([0, 0, 2 * ratio[1] * math.sin(2 * t0), 0, 2 * ratio[2] * math.sin(4 * t0), 0,
                      2 * ratio[3] * math.sin(6 * t0)])
    a, b = D.von_mises_harmonics(kappa, t0)
    np.testing.assert_allclose(a, a_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(b, b_ref, rtol=1e-12, atol=1e-14)
    # asymptotics I_1/I_0 = 1 - 1/(2k) - 1/(8k^2) + O(k^-3) (Abramowitz & Stegun 9.7.1)
    assert abs(a[2] / (2 * math.cos(2 * t0)) - (1 - 1 / (2 * kappa) - 1 / (8 * kappa**2))) < 1e-9
    d = D.parse_density("exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))")
    an, bn, _ = d.harmonics_numeric({"kappa": kappa, "t0": t0})
    np.testing.assert_allclose(an, a_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(bn, b_ref, rtol=1e-12, atol=1e-14)
    # xi itself does not overflow: peak exp(k)/(2 pi I_0(k)) ~ sqrt(k/(2 pi)) (large-k asymptotics)
    peak = d.numpy_function()(np.array([t0]), kappa=kappa, t0=t0)[0]
    assert np.isfinite(peak) and abs(peak / math.sqrt(kappa / (2 * math.pi)) - 1) < 1e-3
    # the trapezoid rule on the same density converges to the mpmath values too
    at, bt, err = d.harmonics_numeric({"kappa": kappa, "t0": t0}, n=2**14)
    np.testing.assert_allclose(at, a_ref, atol=1e-10)


def test_von_mises_harmonics_is_vectorised_over_kappa():
    # reference: scipy.integrate.quad for each kappa (and kappa = 0 is isotropic by hand)
    kappas = np.array([0.0, 0.5, 3.0])
    a, b = D.von_mises_harmonics(kappas, 0.0, m=2, order=4)
    assert a.shape == (3, 5) and b.shape == (3, 5)
    np.testing.assert_allclose(a[0], [1, 0, 0, 0, 0], atol=1e-15)
    for i, k in enumerate(kappas[1:], start=1):
        xi = lambda s, k=k: math.exp(k * math.cos(2 * s)) / (2 * math.pi * scipy.special.i0(k))  # noqa: E731
        a_ref, b_ref = quad_harmonics(xi, order=4)
        np.testing.assert_allclose(a[i], a_ref, atol=1e-10)
        np.testing.assert_allclose(b[i], b_ref, atol=1e-10)


def test_numeric_path_for_non_reducible_density_has_error_bound():
    # reference: quad with the kinks of |cos t| at pi/2, 3pi/2 as break points
    d = D.parse_density("exp(abs(cos(t)))/(2*pi*besseli(0, 1))")
    h = d.harmonics()
    assert h.method == "numeric" and 0 < h.error_bound < 1e-8
    xi = lambda s: math.exp(abs(math.cos(s))) / (2 * math.pi * scipy.special.i0(1.0))  # noqa: E731
    a_ref, b_ref = quad_harmonics(xi, points=[math.pi / 2, 3 * math.pi / 2])
    a = np.array([float(h.A0)] + [float(h.coeffs[HARMONIC_SYMBOLS[m][0]]) for m in range(1, 7)])
    b = np.array([0.0] + [float(h.coeffs[HARMONIC_SYMBOLS[m][1]]) for m in range(1, 7)])
    assert np.max(np.abs(a - a_ref)) <= max(h.error_bound, 1e-12)
    assert np.max(np.abs(b - b_ref)) <= max(h.error_bound, 1e-12)
    # smooth and parameter-free but not reducible: exponential convergence, tight bound
    d2 = D.parse_density("1/(2*pi*sqrt(1 - 0.5*cos(2*t)))")
    h2 = d2.harmonics()
    xi2 = lambda s: 1 / (2 * math.pi * math.sqrt(1 - 0.5 * math.cos(2 * s)))  # noqa: E731
    a2_ref, _ = quad_harmonics(xi2, order=2)
    assert h2.method == "numeric" and h2.error_bound < 1e-12
    assert abs(float(h2.coeffs[HARMONIC_SYMBOLS[2][0]]) - a2_ref[2]) < 1e-10


def test_non_reducible_density_with_parameters_needs_values():
    d = D.parse_density("exp(abs(cos(t)))*(1 + e*sqrt(1 + sin(t)**2))")
    with pytest.raises(ValueError, match="free parameters.*harmonics_numeric"):
        d.harmonics()
    with pytest.raises(ValueError, match="missing.*'e'"):
        d.harmonics_numeric()
    with pytest.raises(ValueError, match="unknown.*'f'"):
        d.harmonics_numeric({"e": 1.0, "f": 2.0})
    a, b, err = d.harmonics_numeric({"e": 0.5})
    xi = lambda s: math.exp(abs(math.cos(s))) * (1 + 0.5 * math.sqrt(1 + math.sin(s) ** 2))  # noqa: E731
    a_ref, b_ref = quad_harmonics(xi, points=[math.pi / 2, 3 * math.pi / 2], epsabs=1e-12)
    assert np.max(np.abs(a - a_ref)) <= max(err, 1e-11)
    assert np.max(np.abs(b - b_ref)) <= max(err, 1e-11)


def test_isotropic_and_fourier():
    # by hand: xi = 1/2pi has A0 = 1 and no harmonics; fourier() reproduces its coefficients
    h = D.isotropic().harmonics()
    assert h.A0 == 1 and all(v == 0 for v in h.coeffs.values()) and D.isotropic().kind == "isotropic"
    d = D.fourier({"a2": 0.3, "b2": -0.1, "a4": 0.05, "a3": 0.02, "b8": 0.01})
    assert d.kind == "fourier"
    h = d.harmonics()
    a2, b2 = HARMONIC_SYMBOLS[2]
    assert h.coeffs[a2] == sp.Rational(3, 10) and h.coeffs[b2] == sp.Rational(-1, 10)
    assert h.coeffs[HARMONIC_SYMBOLS[4][0]] == sp.Rational(1, 20)
    assert h.coeffs[HARMONIC_SYMBOLS[3][0]] == sp.Rational(1, 50)
    assert any("odd harmonics a3" in n for n in h.notes)
    assert any("up to order 8" in n for n in h.notes)
    xi = lambda s: (1 + 0.3 * math.cos(2 * s) - 0.1 * math.sin(2 * s) + 0.05 * math.cos(4 * s)  # noqa: E731
                    + 0.02 * math.cos(3 * s) + 0.01 * math.sin(8 * s)) / (2 * math.pi)
    a_ref, b_ref = quad_harmonics(xi)
    a, b, _ = d.harmonics_numeric()
    np.testing.assert_allclose(a, a_ref, atol=1e-10)
    np.testing.assert_allclose(b, b_ref, atol=1e-10)
    with pytest.raises(ValueError, match="'c2'"):
        D.fourier({"c2": 0.1})
    with pytest.raises(ValueError, match="'a0'"):
        D.fourier({"a0": 0.1})


def test_harmonics_feed_the_closed_forms():
    # reference: quad of eq. (29) C_1111 = l^2 N_p <K_11 n_1 n_1> = <k_n c^4 + k_s c^2 s^2> (l = N_p = 1)
    from grainmech.derive.tensors import closed_forms, k_n, k_s, k_ns, l, N_p
    d = D.fourier({"a2": 0.3, "b2": 0.1, "a4": -0.2, "b6": 0.05})
    C = closed_forms(d.harmonics().coeffs).C_M[0, 0]
    val = float(C.subs({k_n: 2.0, k_s: 0.7, k_ns: 0.0, l: 1, N_p: 1}))
    xi = lambda s: (1 + 0.3 * math.cos(2 * s) + 0.1 * math.sin(2 * s) - 0.2 * math.cos(4 * s)  # noqa: E731
                    + 0.05 * math.sin(6 * s)) / (2 * math.pi)
    ref = scipy.integrate.quad(lambda s: (2.0 * math.cos(s) ** 4 + 0.7 * math.cos(s) ** 2 * math.sin(s) ** 2)
                               * xi(s), 0, 2 * math.pi, epsabs=1e-13)[0]
    assert abs(val - ref) < 1e-12


def test_normalisation_error_and_rescaling():
    # by hand: int_0^2pi (1 + cos 2t) dt = 2 pi; int exp(k cos 2t) dt = 2 pi I_0(k)
    d = D.parse_density("1 + cos(2*t)")
    with pytest.raises(ValueError, match=r"6\.28318530718.*--normalize"):
        D.check_normalisation(d)
    n = D.normalized(d)
    assert D.check_normalisation(n) == pytest.approx(1.0, abs=1e-15)
    assert sp.simplify(n.expr - (1 + sp.cos(2 * D.t)) / (2 * sp.pi)) == 0
    vm = D.parse_density("exp(kappa*cos(2*t))")
    with pytest.raises(ValueError, match="--normalize"):
        D.check_normalisation(vm, {"kappa": 2.0})
    with pytest.raises(ValueError, match="depends on the parameters"):
        D.check_normalisation(vm)
    vmn = D.normalized(vm)       # symbolic: exp(kappa cos 2t)/(2 pi I_0(kappa)) for every kappa
    assert vmn.params == vm.params
    for k in (0.5, 2.0, 50.0):
        assert D.check_normalisation(vmn, {"kappa": k}) == pytest.approx(1.0, abs=1e-12)
        s = np.array([0.1, 1.3])
        ref = np.exp(k * np.cos(2 * s) - k) / (2 * np.pi * scipy.special.i0e(k))
        np.testing.assert_allclose(vmn.numpy_function()(s, kappa=k), ref, rtol=1e-12)
    assert D.check_normalisation(D.parse_density("(1 + e*cos(2*(t - t0)))/(2*pi)")) == 1.0
    # not reducible: numeric normalisation fixes the parameter values
    g = D.parse_density("exp(abs(cos(t)))*k")
    gn = D.normalized(g, {"k": 3.0})
    ref = scipy.integrate.quad(lambda s: 3.0 * math.exp(abs(math.cos(s))), 0, 2 * math.pi,
                               points=[math.pi / 2, 3 * math.pi / 2], epsabs=1e-13)[0]
    assert gn.params == ()
    assert gn.numpy_function()(np.array([0.0]))[0] == pytest.approx(3.0 * math.e / ref, rel=1e-10)


def test_negative_density_is_rejected_naming_the_angle():
    d = D.parse_density("(1 + 2*cos(2*t))/(2*pi)")
    with pytest.raises(ValueError, match="negative at t") as exc:
        D.check_nonnegative(d)
    ang = float(re.search(r"t = ([-0-9.]+) rad", str(exc.value)).group(1))
    assert 1 + 2 * math.cos(2 * ang) < 0          # by hand: the angle reported is a negative one
    val = float(re.search(r"xi = (-[0-9.e-]+);", str(exc.value)).group(1))
    assert val == pytest.approx(-1 / (2 * math.pi), rel=1e-5)   # by hand: minimum (1 - 2)/(2 pi) at t = pi/2
    D.check_nonnegative(D.parse_density("(1 + cos(2*t))/(2*pi)"))   # touches 0: accepted
    D.check_nonnegative(D.isotropic())
    # a narrow dip between the samples is still found: 1 - 1.01 exp(-10^6 (t - 1)^2) < 0 only near t = 1
    dip = D.parse_density("1 - 1.01*exp(-1000000*(t - 1.0001)**2)")
    with pytest.raises(ValueError, match=r"t = 1\.000"):
        D.check_nonnegative(dip, n_samples=1024)


def test_nonnegativity_with_free_parameters():
    # by hand: 1 + e cos(2(t - t0)) >= 0 for all t iff |e| <= 1
    d = D.parse_density("(1 + e*cos(2*(t - t0)))/(2*pi)")
    e = sp.Symbol("e", real=True)
    assert D.nonnegativity_condition(d) == sp.And(sp.Le(-1, e), sp.Le(e, 1))
    with pytest.raises(ValueError, match=r"\|e\| <= 1"):
        D.check_nonnegative(d)
    D.check_nonnegative(d, {"e": 0.9, "t0": 0.2})
    with pytest.raises(ValueError, match="negative at t"):
        D.check_nonnegative(d, {"e": 1.2, "t0": 0.2})
    D.check_nonnegative(D.parse_density("(1 + cos(2*(t - t0)))/(2*pi)"))      # >= 0 for every t0
    D.check_nonnegative(D.parse_density("exp(k*cos(2*(t - t0)))/(2*pi*besseli(0, k))"))   # exp > 0, I_0 > 0
    with pytest.raises(ValueError, match="every value"):                       # |2 + e^2| > 1 always
        D.check_nonnegative(D.parse_density("(1 + (2 + e**2)*cos(2*t))/(2*pi)"))
    with pytest.raises(ValueError, match="sampling needs parameter values"):
        D.check_nonnegative(D.parse_density("(1 + e*cos(2*t) + f*cos(4*t))/(2*pi)"))


UNSAFE = [
    ("__import__('os').system('ls')", "'__import__' at column 1"),
    ("t.real", "'.real' at column 2"),
    ("open('x')", "'open' at column 1"),
    ("lambda: 1", "'lambda' at column 1"),
    ("t[0]", "'t[0]' at column 2"),
    ("'a'", "\"'a'\" at column 1"),
    ("2**10**10", "'10**10' at column 4"),
    ("sin(t) if t else 0", "'if' at column 8"),
    ("os.system('ls')", "'.system' at column 3"),
    ("cos + t", "'cos' at column 1"),
    ("t < 1", "'<' at column 3"),
    ("1 % t", "'%' at column 3"),
    ("cos(x=t)", "'x=' at column 5"),
    ("_secret*t", "'_secret' at column 1"),
    ("(t, t)", "'(t, t)' at column 1"),
    ("1 + \u03ba*t", "'\u03ba' at column 5"),
    ("((9**64)**64)**64", "number too large"),
    ("1/0", "division by zero"),
    ("sqrt(-1)*cos(t)", "not real"),
    ("1 + ", "syntax error in xi expression at column"),
    ("t" + "+t" * 1000, "at most 2000"),
]


# ASCII ids without escapes (the kappa as "?"): pytest matches an id it escapes, given on its command line,
# only in the first pytest run of a process, and mutmut runs pytest several times in one
@pytest.mark.parametrize("text,token", UNSAFE, ids=[u[0][:30].encode("ascii", "replace").decode() for u in UNSAFE])
def test_unsafe_or_invalid_text_is_rejected_naming_the_token(text, token):
    with pytest.raises(ValueError) as exc:
        D.parse_density(text)
    assert token in str(exc.value)


def test_parser_names_and_numbers():
    # e is a parameter (not Euler's number); pi is pi; floats are read as their exact decimals
    d = D.parse_density("e*cos(2*t) + pi + 0.1")
    assert d.params == (sp.Symbol("e", real=True),)
    assert d.expr == sp.Symbol("e", real=True) * sp.cos(2 * D.t) + sp.pi + sp.Rational(1, 10)
    assert d.kind == "expression" and d.source == "e*cos(2*t) + pi + 0.1"
    assert D.parse_density("besseli(1, k)*t").expr == sp.besseli(1, sp.Symbol("k", real=True)) * D.t
    assert D.parse_density("  (1 +\n cos(2*t))/(2*pi)").expr == (1 + sp.cos(2 * D.t)) / (2 * sp.pi)
    with pytest.raises(ValueError, match="'system' at column 12"):
        D.parse_density("1 + cos(t)*system(1)")        # by counting: 's' is the 12th character


def test_harmonics_never_call_sympy_integrate(monkeypatch):
    # the exact reductions work by Fourier moments (derive/density/reduce.py), never by symbolic
    # integration: a call to sympy.integrate (or Integral.doit) anywhere in them fails this test.
    # Their speed is measured by `grainmech bench derive`, not asserted here.
    def refuse(*args, **kwargs):
        raise AssertionError("sympy.integrate was called")

    monkeypatch.setattr(sp, "integrate", refuse)
    monkeypatch.setattr(sp.Integral, "doit", refuse)
    for text in ("(1 + f*cos(2*(t - s0)) + g*sin(4*t))/(2*pi)", "exp(q*cos(2*(t - s0)))/(2*pi*besseli(0, q))"):
        h = D.parse_density(text).harmonics()
        assert h.method == "exact"


def test_normalisation_of_a_high_harmonic_is_exact_not_aliased():
    # int_0^2pi cos(n t) dt = 0 for every integer n >= 1 (by hand), so (1 + cos(1e9 t))/(2 pi) integrates
    # to exactly 1; equispaced samples alias cos(1e9 t) and would give 2
    for n in ("10**9", "4097", "2**40"):
        d = D.parse_density(f"(1 + cos({n}*t))/(2*pi)")
        assert D.check_normalisation(d) == 1.0
        h = d.harmonics()
        assert h.method == "exact" and all(h.coeffs.get(s, 0) == 0 for m in (2, 4, 6) for s in HARMONIC_SYMBOLS[m])
