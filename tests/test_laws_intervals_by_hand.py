"""The power law's intervals, the damping laws' reason and the log-enhanced fit's fallback start
(runtime/ensembles/laws.py), each against a computation written here: the normal equations of the
linearisation, the Satterthwaite degrees of freedom and Student's t by their formulas, the chi2 profile
by a weighted straight-line fit per exponent, and a brute-force minimum of the log-enhanced chi2."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize, stats

from grainmech.runtime.ensembles import laws

#: the bounded scalar search stops at |dp| <= 1e-10 (xatol); a, b and their half-widths move by
#: ~|d/dp| dp ~ 1e-9 relative on these data, so 1e-7 bounds every comparison with room to spare
REL = 1e-7


def _satterthwaite(g, var, n):
    u = g * g * var
    return u.sum() ** 2 / np.sum(u * u / (n - 1))


def _profile(L, y, var, n, p):
    """chi2 of a + b L^p at fixed p: the straight line in x = L^p by weighted least squares (weights n)."""
    X = np.stack([np.ones_like(L), L ** p], axis=1)
    beta = np.linalg.solve(X.T @ (n[:, None] * X), X.T @ (n * y))
    r = y - X @ beta
    return float(np.sum(r * r / var))


def test_power_law_intervals_are_the_linearisations_by_the_normal_equations():
    L = np.array([10.0, 20.0, 40.0, 80.0, 160.0])
    a, b, p = -0.01, 0.05, -0.5
    y = a + b * L ** p                                       # exact: the optimum is the true (a, b, p)
    sem = np.array([1e-4, 2e-4, 1.5e-4, 3e-4, 2.5e-4])
    n = np.array([8.0, 6.0, 10.0, 5.0, 8.0])
    var = sem * sem
    r = laws.fit_size_laws(L, y, sem, n)
    f = r.fit("power")
    assert f.values == pytest.approx((a, b, p), rel=REL)
    # the linearisation at the optimum: columns d/da, d/db, d/dp of a + b L^p; beta = G y with
    # G = (J^T N J)^-1 J^T N (weights n), half-width t(nu_j) sqrt(sum_i G_ji^2 var_i)
    J = np.stack([np.ones_like(L), L ** p, b * L ** p * np.log(L)], axis=1)
    G = np.linalg.solve(J.T @ (n[:, None] * J), (J * n[:, None]).T)
    for j, name in enumerate(("a", "b")):
        hw = stats.t.ppf(0.975, _satterthwaite(G[j], var, n)) * math.sqrt(np.sum(G[j] ** 2 * var))
        assert f.ci_low[j] == pytest.approx((a, b)[j] - hw, rel=REL)
        assert f.ci_high[j] == pytest.approx((a, b)[j] + hw, rel=REL)
    # p: the grid points next to the first and last exponent whose chi2 is within 3.84 of the minimum (0)
    grid = laws.exponent_grid()
    prof = np.array([_profile(L, y, var, n, q) for q in grid])
    inside = np.flatnonzero(prof <= stats.chi2.ppf(0.95, 1))
    assert 0 < inside[0] and inside[-1] < grid.size - 1                 # both ends closed on these data
    assert f.ci_low[2] == grid[inside[0] - 1] and f.ci_high[2] == grid[inside[-1] + 1]
    assert f.chi2 == pytest.approx(0.0, abs=1e-12)


def test_power_law_without_a_slope_keeps_the_two_column_linearisation():
    # constant data: b = 0 to round-off, so d/dp = b L^p ln L is dropped (laws.SLOPE_RTOL) and (a, b) come from
    # [1, L^p] at the best p
    L = np.array([10.0, 20.0, 40.0, 80.0])
    y = np.full(4, -0.01)
    sem = np.array([1e-4, 2e-4, 1.5e-4, 3e-4])
    n = np.array([8.0, 6.0, 10.0, 5.0])
    f = laws.fit_size_laws(L, y, sem, n).fit("power")
    a, b, p = f.values
    assert a == pytest.approx(-0.01, rel=1e-12) and abs(b) < 1e-12                 # round-off of the line fit
    J = np.stack([np.ones_like(L), L ** p], axis=1)
    G = np.linalg.solve(J.T @ (n[:, None] * J), (J * n[:, None]).T)
    for j in range(2):
        hw = stats.t.ppf(0.975, _satterthwaite(G[j], sem ** 2, n)) * math.sqrt(np.sum(G[j] ** 2 * sem ** 2))
        assert f.ci_high[j] - f.values[j] == pytest.approx(hw, rel=1e-9)
        assert f.values[j] - f.ci_low[j] == pytest.approx(hw, rel=1e-9)


def test_damping_reason_states_the_free_exponent_and_log_term_with_their_intervals():
    # exact Rayleigh data in 2-D, Gamma = 3 k^3, 10 % errors: free p = 3, log term b = 0; both intervals from
    # the covariance of the weighted fit (chi2 = 0, so no widening), t with m - 2 = 3 dof
    k = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    g = 3.0 * k ** 3
    r = laws.fit_damping_laws(k, g, 0.1 * g, 2)
    lk, w = np.log(k), np.full(5, 100.0)                              # sigma_y = 0.1
    t3 = stats.t.ppf(0.975, 3)
    X = np.stack([np.ones(5), lk], axis=1)
    hw_p = t3 * math.sqrt(np.linalg.inv(X.T @ (w[:, None] * X))[1, 1])
    Jl = np.stack([np.ones(5) / 3.0, -lk / 3.0], axis=1)               # d ln(a - b ln k) / d(a, b) at (3, 0)
    hw_b = t3 * math.sqrt(np.linalg.inv(Jl.T @ (w[:, None] * Jl))[1, 1])
    bics = {f.name: f.bic for f in r.fits}
    expected = (f"free exponent p = {3.0:.3g} [{3.0 - hw_p:.3g}, {3.0 + hw_p:.3g}] (D + 1 = 3); "
                f"log term b = {0.0:.3g} [{-hw_b:.3g}, {hw_b:.3g}]; "
                f"BIC rayleigh {bics['rayleigh']:.3g}, log_enhanced {bics['log_enhanced']:.3g}, free {bics['free']:.3g}")
    # b is 0 to round-off (~1e-16), which .3g may print as a tiny number: compare the words around it
    head, tail = r.reason.split("log term b = ")
    assert head == expected.split("log term b = ")[0]
    assert tail.split(" [", 1)[1] == expected.split("log term b = ")[1].split(" [", 1)[1]
    assert abs(float(tail.split(" [", 1)[0])) < 1e-12
    assert r.rayleigh_exponent_consistent and not r.log_term
    # the BIC values themselves: chi2 + k ln m with chi2 = 0 to round-off
    assert bics["rayleigh"] == pytest.approx(math.log(5), abs=1e-9)
    assert bics["free"] == pytest.approx(2 * math.log(5), abs=1e-9)


def test_log_enhanced_fit_from_the_fallback_start_reaches_the_brute_force_minimum():
    # z = Gamma / k^3 falls from 0.02 to 0.01 over the first two (heavily weighted) points, so its weighted
    # straight line in ln k is negative at the last two: the fit must start from the weighted mean instead
    k = np.array([1.0, 2.0, 4.0, 8.0])
    z = np.array([0.02, 0.01, 5.0, 5.0])
    g = z * k ** 3
    sg = 0.05 * g
    lk, sy, y = np.log(k), 0.05 * np.ones(4), np.log(g)
    wz = 1.0 / (z * sy) ** 2
    line = np.polyfit(lk, z, 1, w=np.sqrt(wz))                       # the linear start, by numpy
    assert np.any(np.polyval(line, lk) <= 0)                         # so the fallback is taken
    r = laws.fit_damping_laws(k, g, sg, 2)
    f = r.fit("log_enhanced")

    def chi2(x):
        gg = x[0] - x[1] * lk
        return np.inf if np.any(gg <= 0) else float(np.sum(((y - 3 * lk - np.log(gg)) / sy) ** 2))

    best = min((optimize.minimize(chi2, x0, method="Nelder-Mead",
                                  options={"xatol": 1e-12, "fatol": 1e-12, "maxiter": 20000})
                for x0 in ([0.5, -1.0], [1.0, -2.0], [0.05, 0.0], [3.0, -1.5])), key=lambda o: o.fun)
    assert np.all(np.isfinite(f.values))
    # both are minima of the same chi2; the fit's is no worse than the brute force's (to its tolerance)
    assert f.chi2 <= best.fun * (1 + 1e-6) + 1e-9
    assert f.values == pytest.approx(tuple(best.x), rel=1e-4)
