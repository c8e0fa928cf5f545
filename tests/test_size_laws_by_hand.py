"""Pieces of the size laws of runtime/ensembles/laws.py against values worked out by hand.

* Welch-Satterthwaite: ``g = (1, 1)``, ``var = (1, 4)``, ``n = (3, 5)``: ``u = g^2 var = (1, 4)``,
  ``nu = (1 + 4)^2 / (1/2 + 16/4) = 50/9``; with ``g = (2, 1)``: ``u = (4, 4)``, ``nu = 64 / (8 + 4) = 16/3``.
* Per-seed samples ``(1, 2, 3)``, ``(2, 4, 6, 8)``, ``(0, 1)``: means ``2, 5, 0.5``; sample standard
  deviations (``n - 1``) ``1, sqrt(20/3), sqrt(1/2)``, so standard errors ``1/sqrt 3, sqrt(5/3), 1/2``.

Tolerance: a handful of operations on small integers, 4 ulps relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainmech.runtime.ensembles import laws

EPS = np.finfo(float).eps


def test_satterthwaite_degrees_of_freedom_by_hand():
    n = np.array([3.0, 5.0])
    var = np.array([1.0, 4.0])
    assert laws.satterthwaite(np.array([1.0, 1.0]), var, n) == pytest.approx(50 / 9, rel=4 * EPS)
    assert laws.satterthwaite(np.array([2.0, 1.0]), var, n) == pytest.approx(16 / 3, rel=4 * EPS)


def test_size_laws_from_samples_use_the_sample_standard_error():
    r = laws.fit_size_laws_from_samples([8.0, 16.0, 32.0], [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0, 8.0], [0.0, 1.0]])
    assert r.mean == pytest.approx((2.0, 5.0, 0.5), rel=4 * EPS)
    assert r.sem == pytest.approx((1 / math.sqrt(3), math.sqrt(5 / 3), 0.5), rel=4 * EPS)
    assert r.n == (3, 4, 2)


def test_samples_refusals_name_the_size():
    with pytest.raises(ValueError, match=r"^samples\[1\] has a non-finite value (np\.float64\()?nan\)? at index 0$"):
        laws.fit_size_laws_from_samples([8.0, 16.0, 32.0], [[1.0, 2.0], [np.nan, 1.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match=r"^samples\[2\]: at least 2 seeds per size are needed for a standard "
                                         r"error, got 1$"):
        laws.fit_size_laws_from_samples([8.0, 16.0, 32.0], [[1.0, 2.0], [3.0, 1.0], [0.0]])


def test_power_profile_is_the_chi2_of_the_weighted_line_in_L_to_the_p():
    """At p = 1 the data ``1 + 2 L + 0.1 (2, -3, 1)`` on ``L = (1, 2, 4)`` (equal weights) have residuals
    ``0.1 (2, -3, 1)``: that vector is orthogonal to 1 and to L, so the line is ``1 + 2 L``.  With
    ``var = (1, 4, 1/4)``: chi2 = ``0.04 + 0.09/4 + 0.01/0.25 = 0.1025``; at p = 2 the same data minus
    ``2 L - 2 L^2`` (so the line in L^2 is ``1 + 2 L^2``; ``e`` is then orthogonal to 1 but not to L^2 =
    (1, 4, 16): the fitted slope moves by ``sum (x - x_bar) e / Sxx`` with ``x_bar = 7``, ``Sxx = 126``,
    ``sum (x - 7) e = 0.1 (-12 + 9 + 9) = 0.6``, and the residuals are ``e - (0.6/126)(x - 7)``."""
    L = np.array([1.0, 2.0, 4.0])
    e = 0.1 * np.array([2.0, -3.0, 1.0])
    var = np.array([1.0, 4.0, 0.25])
    n = np.array([5.0, 5.0, 5.0])
    assert laws.power_profile(L, 1.0 + 2.0 * L + e, var, n, [1.0])[0] == pytest.approx(0.1025, rel=1e-13)
    x = L ** 2
    r = e - (0.6 / 126.0) * (x - 7.0)
    prof = laws.power_profile(L, 1.0 + 2.0 * x + e, var, n, [1.0, 2.0])
    assert prof[1] == pytest.approx(float(np.sum(r * r / var)), rel=1e-12)


def test_exponent_grid_is_geometric_in_both_signs():
    """|p| from P_MIN to P_MAX on (N_GRID + 1) // 2 = 399 geometric points, negatives mirrored first."""
    g = laws.exponent_grid()
    assert g.size == 798
    half = g[399:]
    assert half[0] == pytest.approx(laws.P_MIN, rel=4 * EPS) and half[-1] == pytest.approx(laws.P_MAX, rel=4 * EPS)
    ratio = (laws.P_MAX / laws.P_MIN) ** (1 / 398)
    assert np.allclose(half[1:] / half[:-1], ratio, rtol=1e-13, atol=0)
    assert np.array_equal(g[:399], -half[::-1])


@pytest.mark.parametrize("p", [3.97, -3.97])
def test_power_exponent_between_the_last_two_grid_points_is_refined(p):
    """Exact data ``a + b (L/8)^p`` with p between the grid's last two points on either side: the bounded
    search between the neighbours of the best grid point finds p, not the grid point (0.04 away).  Bound
    1e-6: the search stops at xatol = 1e-10, but chi2(p) is flat at its minimum, so round-off of chi2
    (relative 1e-16) places it only to about its square root times the curvature's scale (1e-8 seen)."""
    L = np.array([8.0, 16.0, 32.0, 64.0])
    g = laws.exponent_grid()
    assert abs(g[-2]) < abs(p) < abs(g[-1])
    y = 0.01 + 1e-3 * (L / 8.0) ** p
    f = laws.fit_size_laws(L, y, np.full(4, 1e-5), np.full(4, 8)).fit("power")
    assert abs(f.value("p") - p) <= 1e-6


def test_power_exponent_stays_in_the_searched_range_for_log_data():
    """Exact log data are the p -> 0 limit: the power law's exponent stays at the edge |p| = P_MIN of the
    searched range (the refinement never crosses p = 0, where b L^p and a are the same column)."""
    L = np.array([8.0, 16.0, 32.0, 64.0])
    f = laws.fit_size_laws(L, -0.0087 - 0.0011 * np.log(L), np.full(4, 1e-4), np.full(4, 8)).fit("power")
    assert abs(f.value("p")) >= laws.P_MIN


def test_leave_one_size_out_errors_by_hand():
    """``L = (1, e, e^2)`` (ln L = 0, 1, 2), ``y = (0, 1, 3)``, ``sem = (1, 1/2, 2)`` (var 1, 1/4, 4), two seeds each.
    log law: each left-out point against the line through the other two: predictions -1, 3/2, 2, errors
    ``1/1, (1/4)/(1/4), 1/4`` -> mean 3/4.  constant law: the mean of the other two (equal weights) 2, 3/2, 1/2,
    errors ``4, 1, 6.25/4`` -> mean 2.1875.  power law: two sizes cannot fix three parameters -> None."""
    r = laws.fit_size_laws(np.exp([0.0, 1.0, 2.0]), [0.0, 1.0, 3.0], [1.0, 0.5, 2.0], [2, 2, 2])
    assert r.fit("log").loo == pytest.approx(0.75, rel=1e-12)
    assert r.fit("constant").loo == pytest.approx(2.1875, rel=1e-12)
    assert r.fit("power").loo is None


def _fit(name, params, values, lo, hi, chi2=1.0, dof=2, p_value=0.5, bic=1.0):
    return laws.LawFit(name=name, formula="", params=params, values=values, ci_low=lo, ci_high=hi, interval="",
                       chi2=chi2, dof=dof, p_value=p_value, aicc=None, bic=bic, loo=None)


def test_size_verdict_words_and_branches_on_hand_built_fits():
    const = _fit("constant", ("a",), (1.0,), (0.5,), (1.5,), chi2=2.5, dof=3, p_value=0.25, bic=4.0)
    log = _fit("log", ("a", "b"), (1.0, 0.125), (0.5, -0.25), (1.5, 0.5), bic=5.0)
    power = _fit("power", ("a", "b", "p"), (1.0, 0.25, 0.5), (0.5, -1.0, None), (1.5, 2.0, 1.25), bic=6.0)
    preferred, verdict, reason = laws.size_verdict([const, log, power])
    assert (preferred, verdict) == ("constant", "converges")
    assert reason == ("constant: chi2 = 2.5 (3 dof, p = 0.25); log: b = 0.125 [-0.25, 0.5]; "
                      "power: b = 0.25 [-1, 2], p = 0.5 [open, 1.25]; BIC constant 4, log 5, power 6")
    # a slope excluding 0 with the constant law preferred: undecided
    log2 = _fit("log", ("a", "b"), (1.0, 0.125), (0.5, 0.0625), (1.5, None), bic=5.0)
    const2 = _fit("constant", ("a",), (1.0,), (0.5,), (1.5,), chi2=2.5, dof=1, p_value=0.5, bic=4.0)
    preferred, verdict, reason = laws.size_verdict([const2, log2, power])
    assert (preferred, verdict) == ("constant", "undecided")
    assert reason.startswith("constant: chi2 = 2.5 (1 dof, p = 0.5); log: b = 0.125 [0.0625, open]; ")
    # p_value None (no dof) is not a rejection of the constant law, but a law without a spare dof is never
    # preferred: here the log law (BIC 5) is, although the constant law's BIC is lower
    const0 = _fit("constant", ("a",), (1.0,), (0.5,), (1.5,), chi2=0.0, dof=0, p_value=None, bic=4.0)
    preferred, verdict, reason = laws.size_verdict([const0, log2, power])
    assert (preferred, verdict) == ("log", "log")
    assert reason.endswith("constant: no degree of freedom to spare, so not compared; "
                           "log: grows without bound as b ln L (b = 0.125)")
    # the constant law rejected at p = ALPHA exactly is not rejected (p < ALPHA rejects); below it is
    at = _fit("constant", ("a",), (1.0,), (0.5,), (1.5,), p_value=laws.ALPHA, bic=7.0)
    assert laws.size_verdict([at, log, power])[:2] == ("log", "converges")
    below = _fit("constant", ("a",), (1.0,), (0.5,), (1.5,), p_value=0.5 * laws.ALPHA, bic=7.0)
    assert laws.size_verdict([below, log, power])[:2] == ("log", "undecided")      # log's b interval holds 0
    assert laws.size_verdict([below, log2, power])[:2] == ("log", "log")


def test_a_saturated_law_is_never_preferred_and_none_left_is_undecided():
    # three sizes: the power law (three parameters) passes through every mean, so its BIC (3) would win;
    # the constant and log laws are both rejected: nothing can be preferred, more sizes are needed
    const = _fit("constant", ("a",), (1.0,), (0.9,), (1.1,), chi2=60.0, dof=2, p_value=1e-13, bic=61.0)
    log = _fit("log", ("a", "b"), (1.0, 0.5), (0.5, 0.25), (1.5, 0.75), chi2=16.0, dof=1, p_value=6e-5, bic=18.0)
    power = _fit("power", ("a", "b", "p"), (1.0, 0.5, -1.0), (0.5, 0.25, None), (1.5, 0.75, None), chi2=0.0,
                 dof=0, p_value=None, bic=3.0)
    preferred, verdict, reason = laws.size_verdict([const, log, power])
    assert (preferred, verdict) == ("none", "undecided")
    assert reason.endswith("BIC constant 61, log 18, power 3; power: no degree of freedom to spare, so not "
                           "compared; every law with a degree of freedom to spare is rejected (p < 0.05): more "
                           "sizes are needed")
    # a rejected law is not preferred either: with the log law rejected, the power law with a spare dof is
    power1 = _fit("power", ("a", "b", "p"), (2.0, 0.5, -1.0), (1.5, 0.25, -1.5), (2.5, 0.75, -0.5), chi2=0.5,
                  dof=1, p_value=0.48, bic=4.0)
    preferred, verdict, reason = laws.size_verdict([const, log, power1])
    assert (preferred, verdict) == ("power", "power")
    assert reason.endswith("power: tends to a = 2 [1.5, 2.5] as L^p (p = -1, its interval below 0)")


@pytest.mark.parametrize("p_lo, p_hi, words", [
    (0.25, 0.75, "power: grows without bound as L^p (p = 0.5, its interval above 0)"),
    (None, 0.75, "power: p = 0.5, whose interval does not fix the sign: a limit is not decided"),
    (-0.25, None, "power: p = 0.5, whose interval does not fix the sign: a limit is not decided"),
])
def test_the_power_laws_direction_follows_the_interval_of_p(p_lo, p_hi, words):
    const = _fit("constant", ("a",), (1.0,), (0.9,), (1.1,), chi2=60.0, dof=3, p_value=1e-12, bic=61.0)
    log = _fit("log", ("a", "b"), (1.0, -0.5), (0.5, -0.75), (1.5, -0.25), bic=9.0)
    power = _fit("power", ("a", "b", "p"), (1.0, 0.5, 0.5), (0.5, 0.25, p_lo), (1.5, 0.75, p_hi), bic=4.0)
    assert laws.size_verdict([const, log, power])[2].endswith(words)
    # and the log law, preferred, falls without bound for b < 0
    worse = _fit("power", ("a", "b", "p"), (1.0, 0.5, 0.5), (0.5, 0.25, p_lo), (1.5, 0.75, p_hi), bic=10.0)
    assert laws.size_verdict([const, log, worse])[2].endswith("log: falls without bound as b ln L (b = -0.5)")


def test_a_preferred_law_whose_slope_holds_zero_is_undecided():
    # the constant law rejected, the log law preferred, but its b interval [-0.25, 0.5] holds 0
    const = _fit("constant", ("a",), (1.0,), (0.9,), (1.1,), chi2=11.0, dof=2, p_value=0.004, bic=12.0)
    log = _fit("log", ("a", "b"), (1.0, 0.125), (0.5, -0.25), (1.5, 0.5), chi2=3.7, dof=1, p_value=0.056, bic=5.9)
    power = _fit("power", ("a", "b", "p"), (1.0, 0.5, -1.0), (0.5, 0.25, None), (1.5, 0.75, None), chi2=0.0,
                 dof=0, p_value=None, bic=3.0)
    preferred, verdict, reason = laws.size_verdict([const, log, power])
    assert (preferred, verdict) == ("log", "undecided")
    assert reason.endswith("log: the interval of b holds 0, so the constant law's rejection is not resolved "
                           "into a trend")
