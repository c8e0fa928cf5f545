"""The exact reduction of a density to its harmonics (derive/density/reduce.py) on products worked by hand
and von Mises products checked against quadrature.

By hand: ``(1 + cos t)^2 = 3/2 + 2 cos t + cos(2t)/2``; ``(1 + cos t)(2 + sin 3t) = 2 + 2 cos t + sin 3t +
(sin 4t + sin 2t)/2``; ``(1 + cos t)(1 - cos t) - sin^2 t = 0``; with ``xi = f/(2 pi)`` the harmonics are
``A0`` = the constant term, ``a_m, b_m`` = the coefficients of ``cos mt, sin mt``.  ``exp(B cos 2t)
exp(B cos 2t) = exp(2B cos 2t)``, whose harmonics are ``a_2j = 2 I_j(2B) / I_0(2B)`` times ``A0``; the
references are scipy's adaptive quadrature (error estimate below 1e-12) and ``scipy.special.iv``: tolerance
1e-10 relative.
"""

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.special
import sympy as sp

from grainmech.derive import density as D
from grainmech.derive.density.reduce import too_large

P = D.parse_density


def _exact(text):
    h = P(text).harmonics()
    assert h.method == "exact"
    return h.A0, {str(k): v for k, v in h.coeffs.items() if v != 0}


def test_products_of_trigonometric_polynomials_by_hand():
    R = sp.Rational
    assert _exact("(1+cos(t))**2/(2*pi)") == (R(3, 2), {"a1": 2, "a2": R(1, 2)})
    assert _exact("(1 + cos(t))*(2 + sin(3*t))/(2*pi)") == (2, {"a1": 2, "b2": R(1, 2), "b3": 1, "b4": R(1, 2)})
    assert _exact("((1 + cos(t))*(1 - cos(t)) - sin(t)**2)/(2*pi)") == (0, {})


def _by_name(h):
    return {str(k): v for k, v in h.coeffs.items()}


def _quad(f, m, trig):
    return 2 * scipy.integrate.quad(lambda s: f(s) * trig(m * s), 0, 2 * math.pi, epsabs=1e-13, epsrel=1e-13,
                                    limit=200)[0]


def test_a_product_of_von_mises_factors_with_the_same_axis_is_one_factor():
    h = P("exp(cos(2*t))*exp(cos(2*t))/(2*pi*besseli(0, 2))").harmonics()
    assert h.method == "exact"
    assert float(h.A0) == pytest.approx(1.0, rel=1e-12)
    for j in (1, 2, 3):
        want = 2 * scipy.special.iv(j, 2.0) / scipy.special.iv(0, 2.0)
        assert float(_by_name(h)[f"a{2 * j}"]) == pytest.approx(want, rel=1e-10)
    for m in (1, 3, 5):
        assert float(_by_name(h)[f"a{m}"]) == 0.0


def test_a_polynomial_times_a_von_mises_factor_against_quadrature():
    def f(s):
        return (1 + np.cos(2 * s)) * np.exp(0.5 * np.cos(2 * s - 0.3)) / (2 * np.pi)

    h = P("(1 + cos(2*t))*exp(0.5*cos(2*t - 0.3))/(2*pi)").harmonics()
    assert h.method == "exact"
    assert float(h.A0) == pytest.approx(scipy.integrate.quad(f, 0, 2 * math.pi, epsabs=1e-13)[0], rel=1e-10)
    for m in (2, 4, 6):
        assert float(_by_name(h)[f"a{m}"]) == pytest.approx(_quad(f, m, np.cos), rel=1e-10)
        assert float(_by_name(h)[f"b{m}"]) == pytest.approx(_quad(f, m, np.sin), rel=1e-10)


def test_too_large_tells_a_budget_overrun_from_a_small_or_irreducible_density():
    assert too_large(P("(1+cos(t))**2").expr) is False
    assert too_large(P("abs(cos(t))").expr) is False
    assert too_large(P("(1+cos(t))**64*(1+cos(3*t))**64*(1+sin(5*t))**64").expr) is True


def test_the_work_budget_counts_every_term_product_of_the_whole_reduction():
    # (1 + cos kt)^64 by repeated squaring: series of 3, 5, 9, 17, 33, 65 powers of z squared (9 + 25 + 81 + 289 +
    # 1089 + 4225 products), then 1 x 129: 5847; the product of two such with k = 1 and 3 adds 1 x 129 and
    # 129 x 129 (every power -256..256 then present: 513 of them): 28464 <= 30000, so it reduces
    assert too_large(P("(1+cos(t))**64*(1+cos(3*t))**64").expr) is False
    # (1 + cos 5t)^2 costs 3 x 3 + 1 x 5 and the product of the three 513 x 5 more: 31043 in all (31579 in the
    # other order of the factors) > 30000, although no single product passes 16641
    assert too_large(P("(1+cos(t))**64*(1+cos(3*t))**64*(1+cos(5*t))**2").expr) is True
    # a product counts the terms of the coefficients, not only the powers of z: 180 parameters and cos t give
    # 3 powers, the constant one a sum of 180 terms, so the square costs 182 x 182 = 33124 > 30000 (counting one
    # term per power of either factor: 3 x 182, then 1 x 5 or 1 x 16653 for the square times 1, both < 30000)
    many = "+".join(f"a{i}" for i in range(1, 181))
    assert too_large(P(f"({many}+cos(t))**2").expr) is True


def test_the_von_mises_note_names_the_common_step_of_the_harmonics():
    # z^p exp(B cos(k t + c)) has harmonics p + n k (Jacobi-Anger): their step is gcd(k, every p)
    from grainmech.derive.density.reduce import exact_harmonics

    def notes(text):
        return exact_harmonics(P(text).expr, 6)[2]

    tail = "; only the even ones up to 6 enter (29)-(31)"
    # k = 2, p = 0: step 2
    assert notes("exp(k*cos(2*t))/(2*pi*besseli(0,k))") == [f"von Mises factor: xi has harmonics of every even "
                                                            f"order{tail}"]
    # k = 2 times 1 + cos t (p = 0, 1, -1): step 1, and the even function has the odd cosines a1, a3, a5
    assert notes("exp(cos(2*t))*(1+cos(t))") == [
        "odd harmonics a1, a3, a5 are present in xi; they do not contribute to (29)-(31)",
        f"von Mises factor: xi has harmonics of every order{tail}"]
    # k = 3, p = 0: step 3, the harmonics 3 and 6 (a3 odd)
    assert notes("exp(cos(3*t))/(2*pi*besseli(0,1))") == [
        "odd harmonics a3 are present in xi; they do not contribute to (29)-(31)",
        f"von Mises factor: xi has harmonics of every order divisible by 3{tail}"]


def test_an_odd_harmonic_at_the_tolerance_itself_is_not_reported():
    # the tolerance is the round-off allowance of numeric harmonics: |a_m| <= tol counts as zero
    from grainmech.derive.density.reduce import odd_notes
    from grainmech.derive.density.symbols import harmonic_symbol

    coeffs = {harmonic_symbol("a", 1): 0.5, harmonic_symbol("b", 1): -0.25}
    assert odd_notes(coeffs, 1, tol=0.5) == []
    assert odd_notes(coeffs, 1, tol=0.25) == ["odd harmonics a1 are present in xi; they do not contribute to (29)-(31)"]


def test_the_degree_note_names_harmonics_above_the_order_only():
    from grainmech.derive.density.reduce import exact_harmonics

    # 2 cos 8t = z^8 + z^-8: coefficients exactly 1, degree 8 above the order 6; cos 6t is of the order itself
    assert exact_harmonics(P("1 + 2*cos(8*t)").expr, 6)[2] == [
        "xi has harmonics up to order 8; those above 6 are not listed (none above 6 enters (29)-(31))"]
    assert exact_harmonics(P("1 + 2*cos(8*t)").expr, 8)[2] == []
    assert exact_harmonics(P("1 + cos(6*t)").expr, 6)[2] == []


def test_the_degree_budget_admits_harmonic_2_to_the_53_itself():
    # (1 + cos(2^52 t))^2 has the harmonic 2^53 = MAX_DEGREE, kept; (1 + cos((2^52 + 1) t))^2 has 2^53 + 2, beyond
    assert too_large(P(f"(1 + cos({2**52}*t))**2").expr) is False
    assert too_large(P(f"(1 + cos({2**52 + 1}*t))**2").expr) is True


def test_a_reduction_of_exactly_30000_term_products_is_within_the_budget():
    # (a1 + .. + a148 + cos t)(b1 + .. + b197 + cos t): 150 and 199 terms; 1 x 150 for the first factor, 150 x 199
    # for the second: 150 x 200 = 30000, the budget itself (in the other order 199 + 199 x 150 = 30049 would pass
    # it); with a149 too, 151 x 200 = 30200 (or 199 x 153)
    a = "+".join(f"a{i}" for i in range(1, 149))
    b = "+".join(f"b{i}" for i in range(1, 198))
    assert too_large(P(f"({a}+cos(t))*({b}+cos(t))").expr) is False
    assert too_large(P(f"({a}+a149+cos(t))*({b}+cos(t))").expr) is True


def test_a_sum_of_a_polynomial_and_a_von_mises_term_in_either_order():
    # 1 + exp(cos 2t): A0 = 2 pi + 2 pi I_0(1), a_2 = 4 pi I_1(1); the sum is built unevaluated to fix the order of
    # its terms (sympy puts the number first in a text)
    from grainmech.derive.density.reduce import exact_harmonics
    from grainmech.derive.density.symbols import t as T

    for terms in ((sp.Integer(1), sp.exp(sp.cos(2 * T))), (sp.exp(sp.cos(2 * T)), sp.Integer(1))):
        A0, coeffs, _ = exact_harmonics(sp.Add(*terms, evaluate=False), 2)
        assert sp.simplify(A0 - 2 * sp.pi * (1 + sp.besseli(0, 1))) == 0, terms
        assert {str(s): sp.simplify(v) for s, v in coeffs.items()} == {
            "a1": 0, "b1": 0, "a2": 4 * sp.pi * sp.besseli(1, 1), "b2": 0}, terms


def test_a_negative_power_of_a_von_mises_factor():
    # a text never gives it (sympy writes 1/exp(x) as exp(-x)), so the power is built unevaluated:
    # (2 exp(cos 2t))^-1 = exp(-cos 2t)/2 has A0 = pi I_0(1) and a_2 = 2 pi I_1(-1) = -2 pi I_1(1)
    from grainmech.derive.density.reduce import exact_harmonics
    from grainmech.derive.density.symbols import t as T

    A0, coeffs, _ = exact_harmonics(sp.Pow(2 * sp.exp(sp.cos(2 * T)), -1, evaluate=False), 2)
    assert sp.simplify(A0 - sp.pi * sp.besseli(0, 1)) == 0
    assert {str(s): sp.simplify(v) for s, v in coeffs.items()} == {"a1": 0, "b1": 0, "a2": -2 * sp.pi * sp.besseli(1, 1),
                                                                 "b2": 0}


def test_real_part_tells_an_imaginary_part_that_only_simplifies_to_zero_from_a_nonzero_one():
    # the reduction's internal check: an imaginary part is refused only if neither expand nor simplify makes it 0.
    # I (sin^2 a + cos^2 a - 1) is 0 (Pythagoras) but expand leaves it as three terms, so only simplify decides;
    # I a for a real a and I itself are truly nonzero and refused in the check's words, naming the part
    from grainmech.derive.density.reduce import real_part

    a = sp.Symbol("a", real=True)
    assert sp.expand(sp.sin(a)**2 + sp.cos(a)**2 - 1) != 0      # expand alone does not see the identity
    assert real_part(2 + sp.I * (sp.sin(a)**2 + sp.cos(a)**2 - 1)) == 2
    assert real_part(sp.cos(a)**2 + sp.sin(a)**2 + sp.I * (sp.sin(a)**2 + sp.cos(a)**2 - 1)) == 1
    with pytest.raises(ValueError) as err:
        real_part(1 + sp.I * a)
    assert str(err.value) == "internal error: harmonic with imaginary part a"
    with pytest.raises(ValueError, match=r"^internal error: harmonic with imaginary part 1$"):
        real_part(3 + sp.I)


def test_a_negative_power_of_a_sum_that_reduces_to_a_constant():
    # b + a (sin^2 t + cos^2 t) = a + b (Pythagoras), which sympy leaves unsimplified, so the inverse is of a sum whose
    # series is the single constant z^0 (a + b) without a von Mises factor: xi = 1/(a + b), A0 = 2 pi/(a + b), every
    # harmonic 0
    A0, coeffs = _exact("1/(b + a*(sin(t)**2 + cos(t)**2))")
    a, b = sp.symbols("a b", real=True)
    assert sp.simplify(A0 - 2 * sp.pi / (a + b)) == 0
    assert coeffs == {}
