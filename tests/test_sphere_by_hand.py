"""``derive/sphere.py`` by hand: harmonics, moments, the densities' constructors, checks and refusals.

Expected values are independent of the module: harmonics written out by hand or from
``scipy.special.lpmv`` (the associated Legendre functions, Condon-Shortley phase removed), averages
by a product Gauss rule on the sphere written here, the check grid by its definition (eq. 17b's
angles at cell centres), refusals by the words they must contain.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.special as ss
import sympy as sp

from grainmech.derive import sphere

# ---------------------------------------------------------------- independent references


def real_sh(l, m, theta, phi):
    """Real 4pi-normalised Y_lm (no Condon-Shortley phase) from scipy's associated Legendre function."""
    am = abs(m)
    norm = math.sqrt((2 - (m == 0)) * (2 * l + 1) * math.factorial(l - am) / math.factorial(l + am))
    p = (-1.0) ** am * ss.lpmv(am, l, np.cos(theta))     # lpmv carries (-1)^m
    azim = np.cos(m * phi) if m > 0 else (np.ones_like(phi) if m == 0 else np.sin(am * phi))
    return norm * p * azim


def rule(n_x=12, n_phi=28):
    """Gauss-Legendre in cos theta (exact to degree 23) x trapezoid in phi (exact to degree 27)."""
    x, wx = np.polynomial.legendre.leggauss(n_x)
    ph = np.arange(n_phi) * 2 * np.pi / n_phi
    X, P = np.meshgrid(x, ph, indexing="ij")
    W = np.outer(wx, np.full(n_phi, 2 * np.pi / n_phi)).reshape(-1)
    th, ph = np.arccos(X).reshape(-1), P.reshape(-1)
    n = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
    return n, W, th, ph


N, W, TH, PH = rule()
#: every integrand below is a polynomial of degree <= 13 in n, which the rule integrates exactly: errors
#: are round-off of a sum of 336 terms of size <= 10, below 1e-13
QUAD = 1e-13


def unit(theta, phi):
    return np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])


# ---------------------------------------------------------------- harmonics and moments


def test_double_factorial_and_moments_by_hand():
    assert [sphere.double_factorial(n) for n in (-1, 0, 1, 2, 5, 6, 7)] == [1, 1, 1, 2, 15, 48, 105]
    # (1/4pi) int n1^a n2^b n3^c: 1, <n3^2> = 1/3, <n1^4> = 3/15, <n1^2 n2^2> = 1/15, <n1^2 n2^2 n3^2> = 1/105
    assert sphere.moment(0, 0, 0) == 1
    assert sphere.moment(0, 0, 2) == sp.Rational(1, 3)
    assert sphere.moment(4, 0, 0) == sp.Rational(1, 5)
    assert sphere.moment(2, 2, 0) == sp.Rational(1, 15)
    assert sphere.moment(2, 2, 2) == sp.Rational(1, 105)
    assert sphere.moment(0, 4, 2) == sp.Rational(1, 35)
    for odd in ((1, 0, 0), (0, 1, 2), (2, 2, 1), (3, 1, 0)):
        assert sphere.moment(*odd) == 0


def test_harmonic_polynomials_by_hand():
    # Y_lm / N_lm = d^|m| P_l(n3) times Re or Im (n1 + i n2)^|m|, written out:
    expected = {
        (0, 0): {(0, 0, 0): 1},
        (1, -1): {(0, 1, 0): 1},
        (1, 1): {(1, 0, 0): 1},
        (2, 0): {(0, 0, 2): sp.Rational(3, 2), (0, 0, 0): sp.Rational(-1, 2)},
        (2, -2): {(1, 1, 0): 6},                                   # d^2 P_2 = 3, Im (n1 + i n2)^2 = 2 n1 n2
        (2, 2): {(2, 0, 0): 3, (0, 2, 0): -3},
        (3, 1): {(1, 0, 2): sp.Rational(15, 2), (1, 0, 0): sp.Rational(-3, 2)},
        (3, -3): {(2, 1, 0): 45, (0, 3, 0): -15},                  # d^3 P_3 = 15, Im (n1 + i n2)^3 = 3 n1^2 n2 - n2^3
    }
    for lm, terms in expected.items():
        assert dict(sphere.Y_rational(*lm)) == terms, lm
    # N_lm = sqrt((2 - delta_m0)(2l + 1)(l - |m|)!/(l + |m|)!)
    assert sphere.Y_norm(0, 0) == 1
    assert sphere.Y_norm(2, 0) == sp.sqrt(5)
    assert sphere.Y_norm(2, -2) == sp.sqrt(sp.Rational(5, 12))
    assert sphere.Y_norm(3, 1) == sp.sqrt(sp.Rational(7, 6))


@pytest.mark.parametrize("l, m", [(-1, 0), (2, 3), (2, -3), (2.0, 0), (3, 0.0), (2.5, 0), ("2", 0)])
def test_harmonic_degree_and_order_refused(l, m):
    sphere.Y_rational(2, 0), sphere.Y_rational(3, 0)     # a warm cache must not answer a float degree or order
    with pytest.raises(ValueError, match=r"0 <= \|m\| <= l"):
        sphere.Y_rational(l, m)


def test_harmonic_moments_and_monomial_averages_against_quadrature():
    rng = np.random.default_rng(5)
    coeffs = {lm: rng.uniform(-0.05, 0.05) for lm in sphere.LM}
    xi_even = 1 + sum(a * real_sh(l, m, TH, PH) for (l, m), a in coeffs.items())
    subs = {sym: coeffs[lm] for lm, sym in zip(sphere.LM, sphere.COEFF_SYMBOLS)}
    for (a, b, c) in [(0, 0, 0), (2, 0, 0), (1, 1, 0), (0, 1, 1), (1, 0, 1), (0, 0, 2), (3, 1, 0), (2, 1, 1),
                      (0, 0, 4), (2, 2, 2), (1, 2, 3), (6, 0, 0), (1, 0, 0), (2, 1, 0)]:
        mono = N[:, 0] ** a * N[:, 1] ** b * N[:, 2] ** c
        for l, m in [(2, -2), (2, 1), (4, 0), (4, -3), (6, 5)]:
            q = np.sum(W * mono * real_sh(l, m, TH, PH)) / (4 * np.pi)
            assert abs(float(sphere.harmonic_moment(a, b, c, l, m)) - q) < QUAD, (a, b, c, l, m)
        avg = sphere.monomial_average(a, b, c)
        assert abs(float(avg.xreplace(subs)) - np.sum(W * mono * xi_even) / (4 * np.pi)) < QUAD, (a, b, c)
        # only the degrees asked for: degree 2 alone, and the isotropic density
        xi2 = 1 + sum(v * real_sh(l, m, TH, PH) for (l, m), v in coeffs.items() if l == 2)
        avg2 = sphere.monomial_average(a, b, c, (2,))
        assert abs(float(avg2.xreplace(subs)) - np.sum(W * mono * xi2) / (4 * np.pi)) < QUAD, (a, b, c)
        assert sphere.monomial_average(a, b, c, ()) == sphere.moment(a, b, c)
    # <n1 n2> = a_2,-2 <n1 n2 Y_2,-2> = a_2,-2 sqrt(15) <n1^2 n2^2> = a_2,-2 / sqrt(15), by hand
    a2m2 = sphere.COEFF_SYMBOLS[sphere.LM.index((2, -2))]
    assert sp.simplify(sphere.monomial_average(1, 1, 0) - a2m2 / sp.sqrt(15)) == 0
    assert sphere.average(sp.Integer(0)) == 0
    assert sphere.average(3 * sphere.n3**2 - 1, ()) == 0


# ---------------------------------------------------------------- the check grid and the sign check


def test_check_grid_is_cell_centres_and_the_poles():
    g = sphere.check_grid(2, 4)
    th = [np.pi / 4, 3 * np.pi / 4]
    ph = [0.0, np.pi / 2, np.pi, 3 * np.pi / 2]
    expected = [unit(t, p) for t in th for p in ph] + [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]
    # sin and cos of the same angles: round-off of one product
    np.testing.assert_allclose(g, np.array(expected), rtol=0, atol=1e-15)
    full = sphere.check_grid()
    assert full.shape == (96 * 192 + 2, 3)
    for k, (i, j) in enumerate([(0, 0), (0, 1), (1, 0), (95, 191), (47, 100)]):
        idx = i * 192 + j
        np.testing.assert_allclose(full[idx], unit((i + 0.5) * np.pi / 96, j * 2 * np.pi / 192), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(full[-2:], [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])


def _dipole(c, theta, phi):
    """xi = (1 - sqrt(3) c n.n0)/(4 pi), n0 at (theta, phi): a_1m = -c n0 (Y_11 = sqrt3 n1, Y_1-1 = sqrt3 n2,
    Y_10 = sqrt3 n3); its minimum (1 - sqrt3 c)/(4 pi) is at n0."""
    n0 = unit(theta, phi)
    return sphere.from_harmonics({(1, 1): -c * n0[0], (1, -1): -c * n0[1], (1, 0): -c * n0[2]}, check=False)


def test_negative_density_is_refused_at_its_lowest_grid_point():
    # n0 on the check grid (cell i = 10, j = 50): the grid's lowest value is there, (1 - sqrt 3)/(4 pi) for c = 1
    th0, ph0 = 10.5 * np.pi / 96, 50 * 2 * np.pi / 192
    d = _dipole(1.0, th0, ph0)
    low = (1 - math.sqrt(3)) / (4 * np.pi)
    with pytest.raises(ValueError) as e:
        sphere.check_nonnegative(d)
    msg = str(e.value)
    assert f"xi = {low:.3g} at theta = {th0:.4f}, phi = {ph0:.4f}" in msg, msg
    assert msg.startswith(f"xi = {d.source!r} is negative: ") and msg.endswith(" (eq. 17b requires xi >= 0)"), msg
    # at the south pole (the last grid point): theta = pi, phi = atan2(0, 0) = 0
    d = sphere.from_harmonics({(1, 0): 1.0}, check=False)
    with pytest.raises(ValueError, match=rf"xi = {low:.3g} at theta = 3.1416, phi = 0.0000"):
        sphere.check_nonnegative(d)
    # the same dipole in the southern hemisphere at phi = 300 degrees (phi reported in [0, 2 pi))
    th1, ph1 = 80.5 * np.pi / 96, 160 * 2 * np.pi / 192
    with pytest.raises(ValueError, match=rf"at theta = {th1:.4f}, phi = {ph1:.4f}"):
        sphere.check_nonnegative(_dipole(1.0, th1, ph1))


def test_round_off_allowance_of_the_sign_check():
    # minimum (1 - sqrt3 c)/(4 pi) set to -2e-13 (passes: within the 1e-12 allowance) and -5e-12 (refused);
    # c is rounded to 1e-16 relative, which moves the minimum by 1e-17
    th0, ph0 = 10.5 * np.pi / 96, 50 * 2 * np.pi / 192
    for low, refused in ((-2e-13, False), (-5e-12, True), (2e-13, False)):
        c = (1 - 4 * np.pi * low) / math.sqrt(3)
        d = _dipole(c, th0, ph0)
        assert abs(d.evaluate(unit(th0, ph0)) - low) < 1e-15
        if refused:
            with pytest.raises(ValueError, match="is negative"):
                sphere.check_nonnegative(d)
        else:
            sphere.check_nonnegative(d)


def test_sign_check_with_parameters():
    e = sp.Symbol("e", real=True)
    d = sphere.SphereDensity(coeffs={(2, 0): e * 2 / sp.sqrt(5)}, source="(1 + e (3 cos^2 - 1))/(4 pi)",
                             kind="user", params=("e",))
    # xi = (1 + e (3 n3^2 - 1))/(4 pi) >= 0 exactly when -1/2 <= e <= 1
    sphere.check_nonnegative(d, e=0.9)
    sphere.check_nonnegative(d, e=-0.45)
    with pytest.raises(ValueError, match="is negative"):
        sphere.check_nonnegative(d, e=1.2)
    with pytest.raises(ValueError, match="is negative"):
        sphere.check_nonnegative(d, e=-0.6)


# ---------------------------------------------------------------- SphereDensity


def test_evaluate_with_odd_coefficients_and_parameters_against_scipy():
    b = sp.Symbol("b", real=True)
    coeffs = {(1, 0): sp.Rational(1, 10), (2, -1): b, (3, 2): sp.Rational(-1, 20), (4, 4): 2 * b,
              (6, -5): sp.Rational(1, 30), (5, 0): 0}
    d = sphere.SphereDensity(coeffs=coeffs, source="s", kind="harmonics", params=("b",))
    bv = 0.07
    shape = (4, 7)
    th, ph = TH[:28].reshape(shape), PH[:28].reshape(shape)
    n = N[:28].reshape(shape + (3,))
    expected = (1 + 0.1 * real_sh(1, 0, th, ph) + bv * real_sh(2, -1, th, ph) - 0.05 * real_sh(3, 2, th, ph)
                + 2 * bv * real_sh(4, 4, th, ph) + real_sh(6, -5, th, ph) / 30) / (4 * np.pi)
    got = d.evaluate(n.tolist(), b=bv)
    assert got.shape == shape
    # harmonics of size <= 5 summed: round-off below 1e-14 of 1/(4 pi)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    iso = sphere.isotropic()
    np.testing.assert_allclose(iso.evaluate(N[:5]), np.full(5, 1 / (4 * np.pi)), rtol=1e-15, atol=0)
    assert iso.coeffs == {} and iso.kind == "isotropic" and iso.source == "1/(4*pi)"


def test_values_and_coefficients_need_exactly_the_parameters():
    e = sp.Symbol("e", real=True)
    d = sphere.SphereDensity(coeffs={(2, 0): e, (4, -3): e**2 / 3, (3, 1): sp.Integer(5)}, source="dens",
                             kind="user", params=("e",))
    v = d.values(e=0.3)
    expected = np.zeros(27)
    expected[sphere.LM.index((2, 0))] = 0.3
    expected[sphere.LM.index((4, -3))] = 0.03
    assert v.shape == (27,)
    # one rounding of each product, evaluated at 30 digits
    np.testing.assert_allclose(v, expected, rtol=1e-15, atol=0)
    kw = d.coefficients(e=0.3)
    assert list(kw) == list(sphere.COEFF_NAMES)
    assert kw["a2_0"] == pytest.approx(0.3, rel=1e-15) and kw["a4_m3"] == pytest.approx(0.03, rel=1e-15)
    assert all(type(x) is float for x in kw.values())
    for bad in ({}, {"e": 1.0, "f": 2.0}, {"f": 1.0}):
        with pytest.raises(ValueError, match=r"density 'dens' needs values for exactly \['e'\]"):
            d.values(**bad)
    big = sphere.SphereDensity(coeffs={(2, 0): e**400}, source="big", kind="user", params=("e",))
    with pytest.raises(ValueError, match="density 'big': non-finite harmonic coefficients"):
        big.values(e=1e10)
    # the parameter is substituted at 30 digits: (e + 1)^2 - e^2 - 2 e is 1 for every e; at e = 1e8 the square
    # needs 17 digits, so in doubles (or sympy's default 15 digits) the 1 is lost
    fine = sphere.SphereDensity(coeffs={(2, 0): (e + 1) ** 2 - e**2 - 2 * e}, source="f", kind="user", params=("e",))
    assert fine.values(e=1e8)[sphere.LM.index((2, 0))] == 1.0


# ---------------------------------------------------------------- constructors


def test_from_harmonics_keys_values_notes_and_source():
    d = sphere.from_harmonics({"a3_m1": 0.1, (2, 0): 0.1, (1, 0): 0, "a4_2": sp.Rational(1, 7),
                               (np.int64(2), np.int64(-1)): 1, "a1_m1": 0.05}, check=False)
    assert d.coeffs == {(3, -1): sp.Rational(1, 10), (2, 0): sp.Rational(1, 10), (4, 2): sp.Rational(1, 7),
                        (2, -1): 1, (1, -1): sp.Rational(1, 20)}
    assert all(type(l) is int and type(m) is int for l, m in d.coeffs)
    assert d.kind == "harmonics" and d.params == ()
    assert d.source == "harmonics a1_m1=1/20, a2_m1=1, a2_0=1/10, a3_m1=1/10, a4_2=1/7"
    assert d.notes == ("odd-degree coefficients a1_m1, a3_m1 are kept in xi but do not enter eqs. (29)-(31) "
                       "(odd integrands vanish): dropped there",)
    assert sphere.from_harmonics({(2, 0): 0.5}).notes == ()
    # check=False skips the sign check; the default refuses
    sphere.from_harmonics({(2, 0): 2.0}, check=False)
    with pytest.raises(ValueError, match="is negative"):
        sphere.from_harmonics({(2, 0): 2.0})
    with pytest.raises(ValueError, match="coefficient 'a2_0'"):
        sphere.from_harmonics({"a2_0": float("inf")})


@pytest.mark.parametrize("key, words", [
    ((0, 0), r"coefficient \(0, 0\): need 1 <= l <= 6 and \|m\| <= l"),
    ((7, 1), r"need 1 <= l <= 6"),
    ((2, 3), r"\|m\| <= l"),
    ((2, -3), r"\|m\| <= l"),
    ((2.0, 0), r"need 1 <= l <= 6"),
    ((2, 0.0), r"need 1 <= l <= 6"),
    ((2, 0, 0), r"coefficient key \(2, 0, 0\) must be \(l, m\) or a name like 'a4_m2'"),
    (20, r"must be \(l, m\) or a name"),
    ("a2_-1", r"coefficient name 'a2_-1' is not of the form a<l>_<m> or a<l>_m<\|m\|>"),
    ("a10_0", r"is not of the form"),
    ("xa2_0", r"is not of the form"),
    ("a2_0x", r"is not of the form"),
    ("a0_0", r"coefficient 'a0_0': need 1 <= l <= 6"),
    ("a7_0", r"need 1 <= l <= 6"),
    ("a2_m3", r"\|m\| <= l"),
])
def test_coefficient_keys_refused(key, words):
    with pytest.raises(ValueError, match=words):
        sphere.from_harmonics({key: 0.01}, check=False)


def _key(key):
    (lm,) = sphere.from_harmonics({key: 0.01}, check=False).coeffs
    return lm


def test_coefficient_keys_accepted():
    assert _key("a2_m1") == (2, -1)
    assert _key("a6_6") == (6, 6)
    assert _key("a6_m6") == (6, -6)
    assert _key("a1_0") == (1, 0)
    assert _key((6, -6)) == (6, -6)
    assert _key((1, 1)) == (1, 1)
    lm = _key((np.int64(3), np.int32(-2)))
    assert lm == (3, -2) and all(type(x) is int for x in lm)


def test_fabric_tensor_coefficients_by_hand():
    # f = a_ij n_i n_j against the hand-written degree-2 harmonics (N_2,+-2 = sqrt(5/12), N_2,+-1 = sqrt(5/3)):
    #   Y_20 = sqrt5 (3 n3^2 - 1)/2,  Y_2-2 = sqrt15 n1 n2,  Y_22 = sqrt15 (n1^2 - n2^2)/2,
    #   Y_21 = sqrt15 n1 n3,  Y_2-1 = sqrt15 n2 n3
    # so a_20 = 2h/sqrt5 for a = diag(-h, -h, 2h) (f = 2h P2), 2s/sqrt15 for an off-diagonal pair s,
    # 2d/sqrt15 for a = diag(d, -d, 0) (f = d (n1^2 - n2^2)).
    s5, s15 = sp.sqrt(5), sp.sqrt(15)
    cases = [
        ([[0.1, 0, 0], [0, 0.1, 0], [0, 0, -0.2]], {(2, 0): -sp.Rational(2, 10) / s5}),
        ([[0, 0.3, 0], [0.3, 0, 0], [0, 0, 0]], {(2, -2): sp.Rational(6, 10) / s15}),
        ([[0, 0, 0.25], [0, 0, 0], [0.25, 0, 0]], {(2, 1): sp.Rational(1, 2) / s15}),
        ([[0, 0, 0], [0, 0, -0.5], [0, -0.5, 0]], {(2, -1): -1 / s15}),
        ([[0.4, 0, 0], [0, -0.4, 0], [0, 0, 0]], {(2, 2): sp.Rational(8, 10) / s15}),
    ]
    for a, expected in cases:
        d = sphere.fabric_tensor(np.array(a))
        assert set(d.coeffs) == set(expected), a
        for lm, v in expected.items():
            assert sp.simplify(d.coeffs[lm] - v) == 0, (a, lm)
        assert d.kind == "fabric" and d.params == ()
    d = sphere.fabric_tensor([[0, 0.3, 0], [0.3, 0, 0], [0, 0, 0]])
    assert d.source == "(1 + a_ij n_i n_j)/(4 pi), a = [[0, 3/10, 0], [3/10, 0, 0], [0, 0, 0]]"


def test_fabric_tensor_with_symbols_is_not_checked_and_names_its_parameters():
    b, e = sp.symbols("b e", real=True)
    d = sphere.fabric_tensor([[e, 0, 0], [0, b, 0], [0, 0, -b - e]])
    assert d.params == ("b", "e")
    # f = e n1^2 + b n2^2 - (b + e) n3^2: a_20 = <f Y_20> = (sqrt5/2) (3 <f n3^2> - <f>), with <f> = 0
    # (traceless), <n1^2 n3^2> = <n2^2 n3^2> = 1/15 and <n3^4> = 1/5
    f_n3 = (e + b) / 15 - (b + e) / 5
    assert sp.simplify(d.coeffs[(2, 0)] - sp.sqrt(5) / 2 * 3 * f_n3) == 0
    # large values would give xi < 0, but a parametric tensor is not checked at construction
    sphere.fabric_tensor([[2 * e, 0, 0], [0, 2 * e, 0], [0, 0, -4 * e]])


@pytest.mark.parametrize("a, words", [
    (np.eye(2), r"fabric tensor must be 3x3, got shape \(2, 2\)"),
    (np.zeros(3), r"must be 3x3, got shape \(3,\)"),
    (np.zeros((3, 3, 1)), r"must be 3x3"),
    ([[0, 0.1, 0], [0, 0, 0], [0, 0, 0]], r"^fabric tensor a_ij must be symmetric$"),
    ([[0, 0, 0], [0, 0, 0.1], [0, 0, 0]], r"must be symmetric"),
    ([[0, 0, 0], [0, 0, 0], [0.1, 0, 0]], r"must be symmetric"),
    ([[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.2]],
     r"^fabric tensor a_ij must be traceless \(else int xi dOmega != 1, eq. 17b\)$"),
    ([[0.1, 0, 0], [0, -0.3, 0], [0, 0, 0.1]], r"must be traceless"),
    ([[0.3, 0, 0], [0, 0.1, 0], [0, 0, 0.1]], r"must be traceless"),
    ([[-2, 0, 0], [0, -2, 0], [0, 0, 4]], r"is negative"),
])
def test_fabric_tensor_refusals(a, words):
    with pytest.raises(ValueError, match=words):
        sphere.fabric_tensor(a)


def test_axisymmetric_fabric_bounds_and_records():
    # xi = (1 + a P2)/(4 pi) >= 0 exactly for -1 <= a <= 2 (P2 in [-1/2, 1]): the bounds themselves are accepted
    for a, a20 in ((-1, -1 / sp.sqrt(5)), (2, 2 / sp.sqrt(5)), (0.8, sp.Rational(4, 5) / sp.sqrt(5))):
        d = sphere.axisymmetric_fabric(a)
        assert set(d.coeffs) == {(2, 0)} and sp.simplify(d.coeffs[(2, 0)] - a20) == 0
        assert d.kind == "axisymmetric fabric" and d.params == () and d.notes == ()
    assert sphere.axisymmetric_fabric(0.8).source == "(1 + 4/5*P2(cos(theta)))/(4*pi)"
    for bad in (-1.0001, 2.0001):
        with pytest.raises(ValueError, match=r"axisymmetric fabric a = .* gives xi < 0 somewhere: need -1 <= a <= 2"):
            sphere.axisymmetric_fabric(bad)
    a = sp.Symbol("a", real=True)
    d = sphere.axisymmetric_fabric(a)
    assert d.params == ("a",) and d.notes == ("xi >= 0 requires -1 <= a <= 2",)
    assert sp.simplify(d.coeffs[(2, 0)] - a / sp.sqrt(5)) == 0
    assert d.source == "(1 + a*P2(cos(theta)))/(4*pi)"
