"""``derive/sphere_text.py`` by hand, through ``parse_density``: the exact integrals over the sphere (the
normalisation's note), the trigonometric degree bound (the refusal above degree 24), the coefficients of user texts,
the notes, the sign check's location and round-off allowance, the refusals' words.

Expected values: integrals and harmonic coefficients derived by hand (the harmonics written out as polynomials of
``n``), the check grid's points by their definition, refusal texts word for word.
"""

from __future__ import annotations

import math
import re

import pytest
import sympy as sp

from grainmech.derive import sphere_text as st
from grainmech.derive.sphere import theta


@pytest.mark.parametrize("text, integral", [
    # int xi dOmega = int_0^pi cos^p sin^(q+1) dtheta * int_0^2pi cos^a sin^b dphi, by hand; a normalised text's note
    # names it
    ("1", "4*pi"),                                          # 2 * 2 pi
    ("sin(theta)", "pi**2"),                                # pi/2 * 2 pi
    ("cos(theta)**2", "4*pi/3"),                            # 2/3 * 2 pi
    ("cos(theta)**4*sin(theta)**2", "8*pi/35"),             # 2 (1/5 - 1/7) * 2 pi
    ("cos(phi)**2", "2*pi"),                                # 2 * pi
    ("cos(phi)**2*sin(phi)**2", "pi/2"),                    # 2 * pi/4
    ("cos(phi)**4", "3*pi/2"),                              # 2 * 3 pi/4
    ("sin(theta)*cos(phi)**2", "pi**2/2"),                  # pi/2 * pi
    ("cos(theta)", "0"), ("cos(phi)", "0"), ("sin(phi)*cos(phi)", "0"), ("cos(theta)**3*sin(theta)", "0"),
])
def test_exact_integrals_over_the_sphere_by_hand(text, integral):
    if integral == "0":
        with pytest.raises(ValueError, match=re.escape("integrates to 0 <= 0: cannot normalise it")):
            st.parse_density(text, normalize=True)
    else:
        assert st.parse_density(text, normalize=True).notes[0] == f"normalised: divided by int xi dOmega = {integral}"


@pytest.mark.parametrize("text, degree", [
    ("cos(2*theta)*sin(phi)**3", 5), ("cos(2*theta + 3*phi)", 5), ("cos(2*theta - 3*phi)", 5), ("sin(-4*theta)", 4),
    ("sin(theta)**2 + cos(4*phi)", 4), ("e*cos(theta) + 3", 1), ("7", 0), ("e**2", 0),
    ("cos(theta + 1/2)*cos(theta)", 2), ("(cos(theta) + sin(phi))**3*cos(3*theta)", 6),
])
def test_degree_bound_by_hand(text, degree):
    # the bound of a product is the sum of its factors', of a sum the largest, of sin/cos(a theta + b phi) |a| + |b|:
    # times cos^(25 - degree) it is 25, one above the largest reduced, and the refusal names it
    padded = f"({text})*cos(theta)**{25 - degree}"
    with pytest.raises(ValueError, match=re.escape(f"xi = {padded!r} has trigonometric degree up to 25 > 24: too "
                                                   "large to reduce exactly") + "$"):
        st.parse_density(padded, normalize=True)


def test_coefficients_of_texts_by_hand():
    e = sp.Symbol("e", real=True)
    # a_10 = int xi Y_10 = e sqrt3 <n3^2> = e / sqrt3 (Y_10 = sqrt3 n3)
    d = st.parse_density("(1 + e*cos(theta))/(4*pi)")
    assert set(d.coeffs) == {(1, 0)} and sp.simplify(d.coeffs[(1, 0)] - e / sp.sqrt(3)) == 0
    assert d.params == ("e",) and d.kind == "expression" and d.source == "(1 + e*cos(theta))/(4*pi)"
    assert d.notes == ("odd-degree harmonics a1_0 do not enter eqs. (29)-(31) and are dropped",
                       "xi >= 0 (eq. 17b) is not checked for free parameters")
    # sin^2 cos 2phi = n1^2 - n2^2 = (2/sqrt15) Y_22 and sin cos sin(phi) = n2 n3 = Y_2-1 / sqrt15
    d = st.parse_density("(1 + 0.5*sin(theta)**2*cos(2*phi) + 0.25*sin(theta)*cos(theta)*sin(phi))/(4*pi)")
    assert set(d.coeffs) == {(2, 2), (2, -1)} and d.notes == () and d.params == ()
    assert sp.simplify(d.coeffs[(2, 2)] - 1 / sp.sqrt(15)) == 0
    assert sp.simplify(d.coeffs[(2, -1)] - sp.Rational(1, 4) / sp.sqrt(15)) == 0
    # 1 + cos 2 theta = 2 n3^2 integrates to 8 pi / 3; normalised xi = 3 n3^2 / (4 pi):
    # a_20 = 3 <n3^2 Y_20> = 3 sqrt5 / 2 (3/5 - 1/3) = 2 / sqrt5, a_00 part 1
    d = st.parse_density("1 + cos(2*theta)", normalize=True)
    assert set(d.coeffs) == {(2, 0)} and sp.simplify(d.coeffs[(2, 0)] - 2 / sp.sqrt(5)) == 0
    assert d.notes == ("normalised: divided by int xi dOmega = 8*pi/3",)
    assert sp.simplify(d.expr - (1 + sp.cos(2 * theta)) * 3 / (8 * sp.pi)) == 0
    # degree 8 in theta: noted as never entering eqs. (29)-(31); cos^8 integrates to 4 pi / 9
    d = st.parse_density("cos(theta)**8", normalize=True)
    assert d.notes == ("normalised: divided by int xi dOmega = 4*pi/9",
                       "harmonics above degree 6 (xi has degree up to 8) never enter eqs. (29)-(31)")
    # <Y_20> under 9 n3^8 / (4 pi): 9 sqrt5 / 2 (3/11 - 1/9) = 9 sqrt5 / 2 * 16/99 = 8 sqrt5 / 11
    assert sp.simplify(d.coeffs[(2, 0)] - 8 * sp.sqrt(5) / 11) == 0
    # degree 6 exactly: no note on higher harmonics, and its a_60 is kept (n3^6 = sum of P_0, P_2, P_4, P_6)
    d = st.parse_density("cos(theta)**6", normalize=True)
    assert sorted(d.coeffs) == [(2, 0), (4, 0), (6, 0)]
    assert d.notes == ("normalised: divided by int xi dOmega = 4*pi/7",)
    # degree 7: the odd part n3^7 holds P_1, P_3, P_5, P_7, of which P_7 is above the 27 coefficients' degrees
    d = st.parse_density("1 + cos(theta)**7", normalize=True)
    assert sorted(d.coeffs) == [(1, 0), (3, 0), (5, 0)]
    assert d.notes == ("normalised: divided by int xi dOmega = 4*pi",
                       "odd-degree harmonics a1_0, a3_0, a5_0 do not enter eqs. (29)-(31) and are dropped",
                       "harmonics above degree 6 (xi has degree up to 7) never enter eqs. (29)-(31)")
    # normalize defaults to False
    with pytest.raises(ValueError, match="integrates to 8[*]pi over the sphere, not 1"):
        st.parse_density("2 + cos(theta) + 0.5*cos(theta)**3")
    # the largest degree reduced is accepted (24)
    d = st.parse_density("cos(theta)**24", normalize=True)
    assert d.notes[0] == "normalised: divided by int xi dOmega = 4*pi/25"
    # a symbolic integral is normalised without a sign test
    d = st.parse_density("e*(1 + cos(theta)**2)", normalize=True)
    assert d.notes[0] == "normalised: divided by int xi dOmega = 16*pi*e/3"


@pytest.mark.parametrize("text, normalize, words", [
    ("(1 + cos(2*t))/(4*pi)", False, "xi = '(1 + cos(2*t))/(4*pi)': 't' is the 2-D angle; on the sphere write xi in "
                                     "theta (polar, from the vertical) and phi (azimuth), eq. (17b)"),
    ("cos(theta/2)", True, "xi = 'cos(theta/2)' is not a trigonometric polynomial in theta, phi (at cos(theta/2)): "
                           "exact averages over the sphere need sin/cos of integer multiples of theta, phi, sums, "
                           "products and non-negative integer powers"),
    ("cos(theta)**e", True, "xi = 'cos(theta)**e' is not a trigonometric polynomial in theta, phi (at cos(theta)**e): "
                            "exact averages over the sphere need sin/cos of integer multiples of theta, phi, sums, "
                            "products and non-negative integer powers"),
    ("exp(cos(theta))", True, "xi = 'exp(cos(theta))' is not a trigonometric polynomial in theta, phi (at "
                              "exp(cos(theta))): exact averages"),
    ("cos(theta**2)", True, "xi = 'cos(theta**2)' is not a trigonometric polynomial in theta, phi (at cos(theta**2)): "
                            "exact averages"),
    ("cos(phi**2)", True, "xi = 'cos(phi**2)' is not a trigonometric polynomial in theta, phi (at cos(phi**2)): exact "
                          "averages"),
    ("theta", True, "xi = 'theta' is not a trigonometric polynomial in theta, phi (at theta): exact averages"),
    ("cos(theta)**(-1)", True, "xi = 'cos(theta)**(-1)' is not a trigonometric polynomial in theta, phi (at "
                               "1/cos(theta)): exact averages"),
    ("cos(e*theta)", True, "xi = 'cos(e*theta)' is not a trigonometric polynomial in theta, phi (at cos(e*theta)): "
                           "exact averages"),
    ("cos(theta*phi)", True, "xi = 'cos(theta*phi)' is not a trigonometric polynomial in theta, phi (at "
                             "cos(phi*theta)): exact averages"),
    ("cos(theta)**(1/2)", True, "xi = 'cos(theta)**(1/2)' is not a trigonometric polynomial in theta, phi (at "
                                "sqrt(cos(theta))): exact averages"),
    ("cos(theta)**25", True, "xi = 'cos(theta)**25' has trigonometric degree up to 25 > 24: too large to reduce "
                             "exactly"),
    ("1 + cos(theta)", False, "xi = '1 + cos(theta)' integrates to 4*pi over the sphere, not 1 (eq. 17b); normalise "
                              "it (--normalize)"),
    ("-1 - cos(theta)**2", True, "xi = '-1 - cos(theta)**2' integrates to -16*pi/3 <= 0: cannot normalise it"),
    ("0*cos(theta)", True, "xi = '0*cos(theta)' integrates to 0 <= 0: cannot normalise it"),
    ("1e308 + 1e308*cos(theta)**2", True, "xi = '1e308 + 1e308*cos(theta)**2' is not finite everywhere on the sphere"),
    ("2 + 4*cos(theta)", True, "xi = '2 + 4*cos(theta)' is negative: xi = -0.0796 at theta = 3.1416, phi = 0.0000 "
                               "(eq. 17b requires xi >= 0)"),
])
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_texts_refused_with_exact_words(text, normalize, words):
    tail = "" if words.endswith("exact averages") else "$"
    with pytest.raises(ValueError, match=f"^{re.escape(words)}{tail}"):
        st.parse_density(text, normalize)


def _dipole_text(c, i, j):
    """(1 - c n.n0)/(4 pi), n0 the check grid's point (i, j) (theta = (i + 1/2) pi/96, phi = 2 pi j/192): it
    integrates to 1 exactly, and its lowest value on the grid, (1 - c)/(4 pi), is at n0."""
    th, ph = (i + 0.5) * math.pi / 96, j * 2 * math.pi / 192
    n0 = (math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th))
    text = (f"(1 - {c!r}*({n0[0]!r}*sin(theta)*cos(phi) + {n0[1]!r}*sin(theta)*sin(phi) + {n0[2]!r}*cos(theta)))"
            "/(4*pi)")
    return text, th, ph


def test_sign_check_names_the_lowest_grid_point_and_allows_round_off():
    for i, j in ((10, 50), (80, 160)):     # phi = 93.75 and 300 degrees: phi is reported in [0, 2 pi)
        text, th, ph = _dipole_text(1.5, i, j)
        words = f"xi = {text!r} is negative: xi = {-0.5 / (4 * math.pi):.3g} at theta = {th:.4f}, phi = {ph:.4f} " \
                "(eq. 17b requires xi >= 0)"
        with pytest.raises(ValueError, match=f"^{re.escape(words)}$"):
            st.parse_density(text)
    # lowest values -5e-13 (within the 1e-12 allowance) and -5e-12 (refused); the text's c and n0 are exact
    # decimals of doubles, the grid's cos/sin of arccos/arctan2 move xi by 1e-17
    for low, refused in ((-5e-13, False), (-5e-12, True)):
        text, _, _ = _dipole_text(1 - 4 * math.pi * low, 10, 50)
        if refused:
            with pytest.raises(ValueError, match="is negative"):
                st.parse_density(text)
        else:
            st.parse_density(text)
