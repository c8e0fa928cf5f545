"""The densities' numerics (derive/numerics.py) on cases worked by hand or against mpmath at 50 digits: the
refusals of an order, a number and a trapezoid grid in their exact words, the trapezoid rule's grids and its
harmonics of trigonometric polynomials, the exponentially scaled Bessel function on both sides of its switch to
the large-argument expansion, and the von Mises harmonics.

By hand: the periodic trapezoid rule on ``N`` points integrates ``cos(m t)`` and ``sin(m t)`` exactly for
``|m| < N`` (its sum of ``exp(i m t_k)`` is 0 unless ``N | m``), so for ``xi = (1 + 0.3 cos 2t + 0.2 sin 3t
- 0.1 cos 5t)/(2 pi)`` it returns ``A0 = 1, a_2 = 0.3, b_3 = 0.2, a_5 = -0.1`` and 0 for the rest, and the
``N/2``-point estimate agrees, so the error bound is round-off; the grid is ``t_k = 2 pi k / N``.  A step
``xi = sign(cos t)`` has ``a_1 = 2 int sign(cos t) cos t dt = 2 * 4 = 8``, and its trapezoid estimates differ
by ``O(1/N)``: the rule never meets ``1e-13`` and stops at ``N = 2**20``.  The von Mises harmonics are
``a_j = 2 cos(j t0) I_{j/m}(kappa) / I_0(kappa)`` where ``m | j`` (the module's docstring, eq. 17a).
"""

import math
from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest

from grainmech.derive.numerics import (N_MAX, N_START, check_number, check_order, ive, trapezoid_harmonics,
                                       von_mises_harmonics)


def _raises(fn, *args, **kw):
    with pytest.raises(ValueError) as err:
        fn(*args, **kw)
    return err.value.args[0]


def test_an_order_is_an_integer_of_at_least_one():
    assert check_order(1) == 1
    three = check_order(np.int64(3))
    assert three == 3 and type(three) is int
    for bad, shown in ((0, "0"), (-2, "-2"), (1.0, "1.0"), (True, "True"), ("2", "'2'")):
        assert _raises(check_order, bad) == f"harmonic order must be an integer >= 1, got {shown}"


def test_a_number_is_finite_and_named_in_the_refusal():
    assert check_number("2.5", "parameter 'e'") == 2.5
    assert check_number(np.float32(0.5), "x") == 0.5
    assert _raises(check_number, None, "parameter 'e'") == "parameter 'e' must be a number, got None"
    assert _raises(check_number, "x1", "a2") == "a2 must be a number, got 'x1'"
    assert _raises(check_number, float("nan"), "parameter 'k'") == "parameter 'k' is not finite: nan"
    assert _raises(check_number, -math.inf, "b4") == "b4 is not finite: -inf"


def test_the_values_of_xi_are_read_as_floats():
    # a callable may return any numbers float() reads: exact fractions give the same harmonics, a constant 1/2
    # has A0 = 2 pi / 2 = pi and no other harmonic
    a, b, err = trapezoid_harmonics(lambda tt: [Fraction(1, 2)] * len(tt), 2, 12)
    np.testing.assert_allclose(a, [math.pi, 0, 0], rtol=0, atol=ROUND)
    np.testing.assert_allclose(b, 0, rtol=0, atol=ROUND)
    assert err <= ROUND


def _poly(tt):
    return (1 + 0.3 * np.cos(2 * tt) + 0.2 * np.sin(3 * tt) - 0.1 * np.cos(5 * tt)) / (2 * np.pi)


# round-off of a sum of N terms of size 1/(2 pi) times 2 pi / N: a few 1e-16; 1e-14 leaves room for any FFT kernel
ROUND = 1e-14


def test_the_trapezoid_rule_on_a_fixed_grid_is_exact_for_a_trigonometric_polynomial():
    grids = []

    def f(tt):
        grids.append(np.array(tt))
        return _poly(tt)

    a, b, err = trapezoid_harmonics(f, 6, 28)            # 28 = 4 * 6 + 4, the smallest grid for order 6
    assert len(grids) == 1
    np.testing.assert_allclose(grids[0], 2 * np.pi * np.arange(28) / 28, rtol=0, atol=1e-15)
    assert a.shape == b.shape == (7,)
    np.testing.assert_allclose(a, [1, 0, 0.3, 0, 0, -0.1, 0], rtol=0, atol=ROUND)
    np.testing.assert_allclose(b, [0, 0, 0, 0.2, 0, 0, 0], rtol=0, atol=ROUND)
    assert b[0] == 0.0
    assert 0.0 <= err <= ROUND
    # order 1: two harmonics; the grid of order 1 may be as small as 8
    a, b, err = trapezoid_harmonics(_poly, 1, 8)
    np.testing.assert_allclose(a, [1, 0], rtol=0, atol=ROUND)
    np.testing.assert_allclose(b, [0, 0], rtol=0, atol=ROUND)


def test_the_error_bound_is_the_difference_of_the_n_and_n_over_2_estimates():
    # on 8 points (4 for the half grid) cos(3t) aliases: the 4-point grid sees cos(3t) as cos(t) (3 = -1 mod 4),
    # so a_1 is 0 on 8 points and 1 on 4 points, a_3 is 1 on 8 points; the bound is |0 - 1| = 1
    f = lambda tt: (1 + np.cos(3 * tt)) / (2 * np.pi)  # noqa: E731
    a, b, err = trapezoid_harmonics(f, 1, 8)
    np.testing.assert_allclose(a, [1, 0], rtol=0, atol=ROUND)
    assert err == pytest.approx(1.0, abs=ROUND)
    # a sine aliases the same way into b_1, with its sign: sin(3 t_k) = -sin(t_k) on the 4-point grid
    f = lambda tt: (1 + np.sin(3 * tt)) / (2 * np.pi)  # noqa: E731
    a, b, err = trapezoid_harmonics(f, 1, 8)
    np.testing.assert_allclose(b, [0, 0], rtol=0, atol=ROUND)
    assert err == pytest.approx(1.0, abs=ROUND)


def test_a_fixed_grid_is_an_even_integer_of_at_least_four_times_the_order_plus_four():
    for bad, shown in ((26, "26"), (29, "29"), (28.0, "28.0"), (True, "True"), (-28, "-28")):
        assert _raises(trapezoid_harmonics, _poly, 6, bad) == f"n must be an even integer >= 28 (got {shown})"
    assert _raises(trapezoid_harmonics, _poly, 2, 10) == "n must be an even integer >= 12 (got 10)"
    a, _, _ = trapezoid_harmonics(_poly, 2, np.int64(12))
    np.testing.assert_allclose(a, [1, 0, 0.3], rtol=0, atol=ROUND)


def test_a_value_that_is_not_finite_is_named_with_its_angle():
    # t_k = 2 pi k / 28: the first angle past 3 is t_14 = pi
    f = lambda tt: np.where(tt > 3, np.nan, 1.0)  # noqa: E731
    assert _raises(trapezoid_harmonics, f, 6, 28) == "xi is not finite at t = 3.14159 (xi = nan)"
    f = lambda tt: np.where(tt > 6, -np.inf, 1.0)  # noqa: E731   t_27 = 27 pi / 14 = 6.05879
    assert _raises(trapezoid_harmonics, f, 6, 28) == "xi is not finite at t = 6.05879 (xi = -inf)"


def test_the_adaptive_grid_starts_at_64_and_doubles_until_the_estimates_agree():
    sizes = []

    def f(tt):
        sizes.append(len(tt))
        return _poly(tt)

    a, b, err = trapezoid_harmonics(f, 6, None)
    assert sizes == [N_START] == [64]                      # exact at once: no doubling
    np.testing.assert_allclose(a, [1, 0, 0.3, 0, 0, -0.1, 0], rtol=0, atol=ROUND)
    assert err <= 1e-13
    # order 20 needs 4 * 20 + 4 = 84 points: the first grid is 128
    sizes.clear()
    a, b, err = trapezoid_harmonics(f, 20, None)
    assert sizes == [128] and a.shape == (21,)
    # order 15 needs 64 points exactly: the first grid stays at 64; order 16 needs 68: 128
    sizes.clear()
    trapezoid_harmonics(f, 15, None)
    assert sizes == [64]
    sizes.clear()
    a, b, err = trapezoid_harmonics(f, 16, None)
    assert sizes == [128] and a.shape == (17,)
    np.testing.assert_allclose(a[:7], [1, 0, 0.3, 0, 0, -0.1, 0], rtol=0, atol=ROUND)


def test_the_tolerance_is_relative_to_one_at_least():
    # cos(34 t) is invisible to harmonics 0..6 on 64 points (it aliases to 30) but appears as cos(2 t) on the
    # 32-point half grid (34 = 32 + 2): the 64/32 estimates of a_2 differ by exactly its amplitude c, and the
    # 128/64 ones agree.  A0 = 1 and max |a| = 1, so the tolerance is 1e-13 * 1: c = 1.5e-13 doubles once,
    # c = 0.5e-13 stops at 64
    for c, want in ((1.5e-13, [64, 128]), (0.5e-13, [64])):
        sizes = []

        def f(tt, c=c):
            sizes.append(len(tt))
            return (1 + c * np.cos(34 * tt)) / (2 * np.pi)

        trapezoid_harmonics(f, 6, None)
        assert sizes == want, c


def test_von_mises_kappa_20_needs_more_than_the_first_grid_and_meets_the_tolerance():
    kappa = 20.0
    sizes = []

    def f(tt):
        sizes.append(len(tt))
        return np.exp(kappa * (np.cos(tt) - 1))   # peaked: its harmonics decay like I_m(20) / I_0(20)

    a, b, err = trapezoid_harmonics(f, 6, None)
    # the rule doubles until the N and N/2 estimates agree to 1e-13 of max(1, max |a|): the 32-point estimate of
    # a_6 aliases I_26(20) / I_0(20) = 1.9e-7 (mpmath), the 64-point one I_58(20) / I_0(20) = 5e-28, so the 64/32
    # pair differs and the 128/64 pair agrees to round-off
    assert sizes == [64, 128]
    mp.mp.dps = 50
    scale = 2 * mp.pi * mp.besseli(0, kappa) * mp.exp(-kappa)
    ref = [float(2 * 2 * mp.pi * mp.besseli(m, kappa) * mp.exp(-kappa)) for m in range(7)]
    ref[0] = float(scale)
    # the 128-point estimate is exact to round-off (aliasing I_122(20) / I_0(20) = 5e-89); a few eps of A0 = 0.56 per entry
    np.testing.assert_allclose(a, ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(b, 0, rtol=0, atol=1e-14)
    assert err <= 1e-13 * max(1.0, max(abs(x) for x in ref))


def test_a_large_amplitude_sets_the_scale_of_the_tolerance():
    # 1e6 exp(20 (cos t - 1)): the 64/32 estimates differ by ~1 (1e6 times the case above), the 128/64 estimates
    # by round-off of 1e6-sized values (~1e-10), which is below 1e-13 * max |a| = 1.1e-7 but above 1e-13 * 1:
    # the scale of the tolerance is the largest harmonic, so the rule stops at 128
    sizes = []

    def f(tt):
        sizes.append(len(tt))
        return 1e6 * np.exp(20.0 * (np.cos(tt) - 1))

    a, b, err = trapezoid_harmonics(f, 6, None)
    assert sizes == [64, 128]
    assert 1e-13 < err <= 1e-13 * float(np.max(np.abs(a)))


def test_a_step_never_meets_the_tolerance_and_stops_at_the_largest_grid():
    sizes = []

    def f(tt):
        sizes.append(len(tt))
        return np.sign(np.cos(tt))

    a, b, err = trapezoid_harmonics(f, 1, None)
    assert sizes == [64 * 2**k for k in range(15)] and sizes[-1] == N_MAX == 2**20
    # the step's a_1 = 8 to O(1/N) (the samples at t = pi/2, 3 pi/2 are sign(cos) = 0 up to round-off)
    assert a[1] == pytest.approx(8.0, abs=1e-4)
    assert err > 1e-13 * 8


def _ive_ref(nu, x):
    mp.mp.dps = 50
    return float(mp.besseli(nu, x) * mp.exp(-x))


def test_ive_below_and_above_the_switch_to_the_expansion():
    # scipy's ive below 1e8 (its relative error is a few eps); the expansion from 1e8 on, whose first omitted
    # term is (mu-1)(mu-9)(mu-25)(mu-49) / (24 (8x)^4): below 1e-30 relative at nu <= 2
    for nu, x in ((0.0, 0.5), (2.0, 30.0), (0.5, 1e8 * (1 - 1e-9)), (0.0, 1e8), (1.0, 1e8), (2.0, 3e9), (0.0, 1e12)):
        assert float(ive(nu, x)) == pytest.approx(_ive_ref(nu, x), rel=1e-14, abs=0), (nu, x)
    # at nu = 1000, mu / 8x = 5e-3 at x = 1e8: the terms of the expansion are 5e-3, 1.25e-5, 2e-8 relative, each
    # visible; its first omitted term is 2.6e-11 relative (mpmath: 2.61e-11), so 1e-10 bounds the error
    assert float(ive(1000.0, 1e8)) == pytest.approx(_ive_ref(1000, 1e8), rel=1e-10, abs=0)
    assert float(ive(1000.0, 1e8)) != pytest.approx(_ive_ref(1000, 1e8), rel=1e-12, abs=0)   # the expansion was used


def _expansion(nu, x):
    # DLMF 10.40.1 to three terms, at 50 digits: I_nu(x) e^-x ~ (1 - a_1 / x + a_2 / x^2 - a_3 / x^3) / sqrt(2 pi x),
    # a_k = (mu - 1)(mu - 9)...(mu - (2k - 1)^2) / (k! 8^k), mu = 4 nu^2
    mp.mp.dps = 50
    mu, x = 4 * mp.mpf(nu) ** 2, mp.mpf(x)
    total, a = mp.mpf(1), mp.mpf(1)
    for k in (1, 2, 3):
        a = a * (mu - (2 * k - 1) ** 2) / (k * 8)
        total += (-1) ** k * a / x**k
    return float(total / mp.sqrt(2 * mp.pi * x))


def test_ive_past_the_switch_is_the_three_term_expansion():
    # at nu = 3000, x = 1e8 the expansion's terms are 4.5e-2, 1.0e-3, 1.5e-5 relative: a change of any constant in
    # them (mu - 25 -> mu - 26 moves the third by 1.5e-5 / 3.6e7 = 4e-13) is far above the few eps of rounding of
    # four terms, a square root and a division (1e-14 allows 45 eps); the first omitted term is 1.7e-7 relative,
    # which the comparison with I_nu itself allows
    for nu, x in ((3000.0, 1e8), (3000.0, 2.5e8), (100.0, 1e8)):
        assert float(ive(nu, x)) == pytest.approx(_expansion(nu, x), rel=1e-14, abs=0), (nu, x)
    assert float(ive(3000.0, 1e8)) == pytest.approx(_ive_ref(3000, 1e8), rel=3e-7, abs=0)


def test_ive_reads_any_real_number_as_a_float():
    # a Python integer beyond int64: I_0(x) e^-x ~ 1 / sqrt(2 pi x) at x = 1e20 (relative error 1 / (8 x));
    # an exact fraction as the order: I_{1/2}(x) = sqrt(2 / (pi x)) sinh x, so at x = 2 ive = (1 - e^-4) / sqrt(4 pi)
    assert float(ive(0, 10**20)) == pytest.approx(1 / math.sqrt(2 * math.pi * 1e20), rel=1e-15, abs=0)
    assert float(ive(Fraction(1, 2), 2)) == pytest.approx((1 - math.exp(-4)) / math.sqrt(4 * math.pi), rel=1e-14,
                                                          abs=0)


def test_ive_broadcasts_and_mixes_both_branches_in_one_array():
    x = np.array([[1.0, 1e9], [5e7, 2e8]])
    nu = np.array([0.0, 3.0])
    out = ive(nu, x)
    assert out.shape == (2, 2)
    ref = [[_ive_ref(0, 1.0), _ive_ref(3, 1e9)], [_ive_ref(0, 5e7), _ive_ref(3, 2e8)]]
    # each entry as above: scipy or the expansion, both within a few eps at these orders
    np.testing.assert_allclose(out, ref, rtol=1e-14, atol=0)
    assert float(ive(0, 10)) == pytest.approx(_ive_ref(0, 10), rel=1e-14, abs=0)   # integer arguments read as floats


def test_von_mises_harmonics_by_the_bessel_ratios():
    kappa = np.array([[0.5, 2.0], [0.5, 0.0]])           # repeated and zero concentrations share their ratios
    t0 = np.array([0.1, -0.7])
    a, b = von_mises_harmonics(kappa, t0, m=3, order=7)
    assert a.shape == b.shape == (2, 2, 8)
    mp.mp.dps = 50
    for i in range(2):
        for k in range(2):
            kp, th = float(kappa[i, k]), float(t0[k])
            for j in range(8):
                if j == 0:
                    ra, rb = 1.0, 0.0
                elif j % 3:
                    ra = rb = 0.0
                else:
                    r = 2 * mp.besseli(j // 3, kp) / mp.besseli(0, kp)
                    ra, rb = float(r * mp.cos(j * th)), float(r * mp.sin(j * th))
                # ratios of ive within a few eps, times cos / sin: 1e-15 absolute for entries at most 2
                assert a[i, k, j] == pytest.approx(ra, abs=1e-15), (i, k, j)
                assert b[i, k, j] == pytest.approx(rb, abs=1e-15), (i, k, j)


def test_von_mises_harmonics_defaults_and_scalars():
    a, b = von_mises_harmonics(3.0, 0.4)                   # m = 2, order 6
    assert a.shape == b.shape == (7,)
    mp.mp.dps = 50
    for j in range(1, 7):
        r = 2 * mp.besseli(j / 2, 3.0) / mp.besseli(0, 3.0) if j % 2 == 0 else 0
        assert a[j] == pytest.approx(float(r * mp.cos(j * 0.4)), abs=1e-15)
        assert b[j] == pytest.approx(float(r * mp.sin(j * 0.4)), abs=1e-15)
    assert (a[0], b[0]) == (1.0, 0.0)
    # m = 1: every harmonic; kappa huge: ratios tend to 1 (a_j -> 2 cos j t0) without overflow
    a, b = von_mises_harmonics(1e10, 0.0, m=1, order=2)
    np.testing.assert_allclose(a, [1, 2, 2], rtol=1e-9)   # I_j/I_0 = 1 - j^2 / (2 kappa) + ...: 2e-10
    a, b = von_mises_harmonics(1.0, 0.0, m=np.int64(1), order=np.int64(1))
    assert a[1] == pytest.approx(float(2 * mp.besseli(1, 1) / mp.besseli(0, 1)), abs=1e-15)
    # m = 1 at t0 = 0.3: b_1 = 2 sin(0.3) I_1(1)/I_0(1), b_0 = 0
    a, b = von_mises_harmonics(1.0, 0.3, m=1, order=2)
    r1 = 2 * mp.besseli(1, 1) / mp.besseli(0, 1)
    assert b[1] == pytest.approx(float(r1 * mp.sin(0.3)), abs=1e-15) and b[0] == 0.0
    # Python integers beyond int64 are read as floats: kappa = 1e20 gives ratios 1 within 1e-20 at any angle,
    # so a_j^2 + b_j^2 = 4 for even j (the angle's rounding aside) and 0 for odd j
    a, b = von_mises_harmonics(10**20, 10**20, m=2, order=4)
    np.testing.assert_allclose(a[2:] ** 2 + b[2:] ** 2, [4, 0, 4], rtol=1e-12, atol=1e-30)


def test_von_mises_refusals_have_exact_words():
    for bad in (0, -1, 2.0, True, "2"):
        assert _raises(von_mises_harmonics, 1.0, 0.0, m=bad) == f"m must be an integer >= 1, got {bad!r}"
    assert _raises(von_mises_harmonics, 1.0, 0.0, order=0) == "harmonic order must be an integer >= 1, got 0"
    for kappa in (-1e-3, np.inf, [1.0, np.nan], [2.0, -2.0]):
        assert _raises(von_mises_harmonics, kappa, 0.0) == "von Mises concentration kappa must be finite and >= 0"
