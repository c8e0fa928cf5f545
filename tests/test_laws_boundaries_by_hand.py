"""runtime/ensembles/laws.py at its boundaries, by hand: intervals that end exactly at the value tested, a
p-value exactly at ALPHA, exponent intervals that touch 0 or the searched range's ends, the refinement of
the exponent next to the sign change of the grid, AICc by its formula, the refusals' words, and the rule
that drops the power law's exponent column (SLOPE_RTOL) on either side of it, against the linearised
intervals computed here with two and with three columns."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from grainmech.runtime.ensembles import laws


def _fit(name, params, values, lo, hi, chi2=1.0, dof=2, p_value=0.5, bic=1.0):
    return laws.LawFit(name=name, formula="", params=params, values=values, ci_low=lo, ci_high=hi, interval="",
                       chi2=chi2, dof=dof, p_value=p_value, aicc=None, bic=bic, loo=None)


def test_an_interval_contains_its_own_ends():
    f = _fit("log", ("a", "b"), (1.0, 0.5), (0.5, 0.25), (1.5, 0.75))
    assert f.contains("b", 0.25) and f.contains("b", 0.75)
    assert not f.contains("b", 0.25 - 1e-12) and not f.contains("b", 0.75 + 1e-12)


def test_a_law_at_alpha_exactly_can_be_preferred_and_exponent_bounds_at_zero_fix_no_sign():
    const = _fit("constant", ("a",), (1.0,), (0.9,), (1.1,), chi2=60.0, dof=3, p_value=1e-12, bic=61.0)
    log = _fit("log", ("a", "b"), (1.0, 0.5), (0.5, 0.25), (1.5, 0.75), p_value=laws.ALPHA, bic=5.0)
    power = _fit("power", ("a", "b", "p"), (1.0, 0.5, -1.0), (0.5, 0.25, -1.5), (1.5, 0.75, 0.0),
                 p_value=0.5 * laws.ALPHA, bic=4.0)
    # the power law is rejected (p < ALPHA), the log law at ALPHA exactly is not
    assert laws.size_verdict([const, log, power])[:2] == ("log", "log")
    for lo, hi in ((-1.5, 0.0), (0.0, 1.5)):
        pw = _fit("power", ("a", "b", "p"), (1.0, 0.5, -1.0), (0.5, 0.25, lo), (1.5, 0.75, hi), bic=4.0)
        assert laws.size_verdict([const, log, pw])[2].endswith(
            "power: p = -1, whose interval does not fix the sign: a limit is not decided")


def test_the_reason_prints_the_exponents_interval_and_every_saturated_law():
    const = _fit("constant", ("a",), (1.0,), (0.9,), (1.1,), chi2=0.0, dof=0, p_value=None, bic=1.0)
    log = _fit("log", ("a", "b"), (1.0, 0.5), (0.5, 0.25), (1.5, 0.75), chi2=9.0, dof=1, p_value=0.003, bic=9.0)
    power = _fit("power", ("a", "b", "p"), (1.0, 0.5, -1.0), (0.5, 0.25, -1.5), (1.5, 0.75, -0.5), chi2=0.0,
                 dof=0, p_value=None, bic=3.0)
    preferred, verdict, reason = laws.size_verdict([const, log, power])
    assert (preferred, verdict) == ("none", "undecided")
    assert reason == ("constant: chi2 = 0 (0 dof, p = open); log: b = 0.5 [0.25, 0.75]; power: b = 0.5 [0.25, 0.75], "
                      "p = -1 [-1.5, -0.5]; BIC constant 1, log 9, power 3; constant, power: no degree of freedom to "
                      "spare, so not compared; every law with a degree of freedom to spare is rejected (p < 0.05): "
                      "more sizes are needed")


def test_criteria_by_their_formulas():
    # five sizes: dof = 5 - k, AICc = chi2 + 2k + 2k(k+1)/(m-k-1), BIC = chi2 + k ln 5; no dof: no p-value
    L = np.array([10.0, 20.0, 40.0, 80.0, 160.0])
    y = np.array([1.0, 1.2, 0.9, 1.1, 1.05])
    sem = np.full(5, 0.1)
    r = laws.fit_size_laws(L, y, sem, [8] * 5)
    for name, k in (("constant", 1), ("log", 2), ("power", 3)):
        f = r.fit(name)
        assert f.dof == 5 - k
        assert f.aicc == pytest.approx(f.chi2 + 2 * k + 2 * k * (k + 1) / (5 - k - 1), rel=1e-14)
        assert f.bic == pytest.approx(f.chi2 + k * math.log(5), rel=1e-14)
        assert f.p_value == pytest.approx(stats.chi2.sf(f.chi2, 5 - k), rel=1e-12)
    assert r.fit("log").formula == "d = a + b ln L" and r.fit("constant").formula == "d = a"
    assert r.fit("log").interval == "t (Welch-Satterthwaite dof)"
    assert r.fit("power").interval.startswith("a, b: t (Welch-Satterthwaite dof) of the linearisation")
    assert r.preferred in ("constant", "log", "power") and r.reason.startswith("constant: chi2 = ")
    three = laws.fit_size_laws(L[:3], y[:3], sem[:3], [8] * 3).fit("power")
    assert three.dof == 0 and three.p_value is None and three.aicc is None


@pytest.mark.parametrize("kwargs, message", [
    (dict(sem=[0.1, 0.1]), r"^sem must be a 1-D array of 3 values, got shape \(2,\)$"),
    (dict(n=[8, 8]), r"^n must be a 1-D array of 3 values, got shape \(2,\)$"),
    (dict(n=[8, 8.5, 8]), r"^n must be integers >= 2 \(seeds per size; one seed gives no standard error\), got "
                          r"\[8.0, 8.5, 8.0\]$"),
    (dict(L=["a", "b", "c"]), r"^L must be numbers, got \['a', 'b', 'c'\]$"),
    (dict(L=[[10.0], [20.0], [40.0]]), r"^L must be a 1-D array, got shape \(3, 1\)$"),
])
def test_refusals_name_the_input(kwargs, message):
    args = dict(L=[10.0, 20.0, 40.0], mean=[1.0, 1.1, 1.2], sem=[0.1, 0.1, 0.1], n=[8, 8, 8])
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        laws.fit_size_laws(args["L"], args["mean"], args["sem"], args["n"])


@pytest.mark.parametrize("p_true", [0.0203, -0.0203])
def test_the_exponent_is_refined_next_to_the_grids_sign_change(p_true):
    # the optimum lies just beyond the grid's second point from 0 on its side (0.02, 0.020268, 0.02054, ...):
    # the best grid point is that second one, and the refinement brackets it by its two neighbours, both of
    # that sign (the one beyond the first point would cross 0 and stop the refinement), and finds the optimum
    # (exact data: chi2 = 0 there)
    grid = laws.exponent_grid()
    side = np.sort(np.abs(grid[np.sign(grid) == np.sign(p_true)]))
    assert side[1] < abs(p_true) < side[2] and abs(p_true) - side[1] < side[2] - abs(p_true)
    L = np.array([10.0, 20.0, 40.0, 80.0, 160.0, 320.0])
    y = -1.0 + 1.0 * L ** p_true
    f = laws.fit_size_laws(L, y, np.full(6, 1e-6), [8] * 6).fit("power")
    assert f.value("p") == pytest.approx(p_true, rel=1e-4)


def test_open_exponent_bounds_at_both_ends_of_the_range():
    # noisy-free data with a large sem: every exponent fits within chi2 + 3.84, so the profile interval reaches
    # both ends of the searched range and is open there (None), not the range's end values
    L = np.array([10.0, 20.0, 40.0, 80.0])
    f = laws.fit_size_laws(L, [1.0, 1.001, 0.999, 1.0005], np.full(4, 0.5), [8] * 4).fit("power")
    assert f.ci_low[2] is None and f.ci_high[2] is None


def _linearised_half_widths(L, p, b, var, n, columns):
    """t(nu) sqrt(sum G^2 var) of a and b from the first ``columns`` columns of [1, L^p, b L^p ln L], with
    weights n; columns scaled to unit norm first (the third is tiny when b is), G by least squares."""
    J = np.stack([np.ones_like(L), L ** p, b * L ** p * np.log(L)], axis=1)[:, :columns]
    scale = np.linalg.norm(J, axis=0)
    Js = J / scale
    sw = np.sqrt(n)
    G = (np.linalg.pinv(Js * sw[:, None], rcond=1e-14) * sw[None, :]) / scale[:, None]
    out = []
    for j in range(2):
        u = G[j] ** 2 * var
        nu = u.sum() ** 2 / np.sum(u * u / (n - 1))
        out.append(stats.t.ppf(0.975, nu) * math.sqrt(u.sum()))
    return np.array(out)


@pytest.mark.parametrize("ratio, columns", [(5e-9, 2), (2e-8, 3), (5e-7, 3)])
def test_the_exponent_column_is_dropped_only_below_slope_rtol(ratio, columns):
    # exact data y = a + b L^p with |b| a given fraction of its standard error at fixed p (100 seeds a size):
    # below laws.SLOPE_RTOL (1e-8) the linearisation keeps two columns, above it three.  The standard error is
    # the two-column one: with three columns it is 3.3 times larger on these sizes, so 2e-8 is kept by the
    # rule and would be dropped by a threshold on the three-column error
    L = np.array([10.0, 20.0, 40.0, 80.0, 160.0])
    n = np.full(5, 100.0)
    sem = np.array([1e-3, 2e-3, 1.5e-3, 3e-3, 2.5e-3])
    p = -0.5
    X = np.stack([np.ones_like(L), L ** p], axis=1)
    G2 = np.linalg.solve(X.T @ (n[:, None] * X), (X * n[:, None]).T)
    sigma_b = math.sqrt(np.sum(G2[1] ** 2 * sem ** 2))
    b = ratio * sigma_b
    f = laws.fit_size_laws(L, 0.01 + b * L ** p, sem, n).fit("power")
    a_f, b_f, p_f = f.values
    hw = np.array([f.ci_high[0] - a_f, f.ci_high[1] - b_f])
    assert hw == pytest.approx(_linearised_half_widths(L, p_f, b_f, sem ** 2, n, columns), rel=1e-3)
    other = _linearised_half_widths(L, p_f, b_f, sem ** 2, n, 5 - columns)
    assert not np.allclose(hw, other, rtol=1e-2)            # the two rules differ on these data


def _line_chi2(L, y, p):
    """sum of squared residuals of the least-squares line ``a + b L^p`` (unit variances), by lstsq."""
    X = np.stack([np.ones_like(L), L ** p], axis=1)
    beta = np.linalg.lstsq(X, y, rcond=None)[0]
    r = y - X @ beta
    return float(r @ r)


@pytest.mark.parametrize("end", ["low", "high"])
def test_an_exponent_interval_starting_at_the_grids_second_point_ends_at_the_range(end):
    # exact data a + b L^p with p between the grid's second and third exponent from one end of the range (-4 or
    # 4); the sem is set so that the profile chi2 (minimum 0: exact data) is within 3.84 of it at the second
    # exponent and beyond it at the end one.  The profile interval's first (last) point is the grid's second
    # (second-last), so the interval reaches one grid step further: to the range's end itself, not open
    grid = laws.exponent_grid()
    L = np.array([1.0, 1.5, 2.0, 3.0, 4.0, 6.0])
    edge, second, third = (grid[0], grid[1], grid[2]) if end == "low" else (grid[-1], grid[-2], grid[-3])
    assert edge == (-laws.P_MAX if end == "low" else laws.P_MAX)
    p_true = 0.5 * (second + third)
    y = 1.0 + 0.5 * L ** p_true
    s_edge, s_second = _line_chi2(L, y, edge), _line_chi2(L, y, second)
    delta = stats.chi2.ppf(0.95, 1)
    var = math.sqrt(s_edge * s_second) / delta        # the geometric mean of the two bounds on the variance
    # the premise, by the independent profile (a factor 2.5 on either side of the 3.84 threshold)
    assert s_edge / var > 2.5 * delta and s_second / var < delta / 2.5
    f = laws.fit_size_laws(L, y, np.full(6, math.sqrt(var)), [8] * 6).fit("power")
    # the exponent refined between grid points: 1e-6 of its value (the data are exact)
    assert f.value("p") == pytest.approx(p_true, rel=1e-6)
    # the end is a grid value, returned as is: exact
    if end == "low":
        assert f.ci_low[2] == -laws.P_MAX and f.ci_high[2] > p_true
    else:
        assert f.ci_high[2] == laws.P_MAX and f.ci_low[2] < p_true
