"""The admissibility checks of a density (derive/density/checks.py, eq. 17a) on cases worked by hand: the
normalisation and its refusals, the rescaling, the sampled non-negativity check's arguments, round-off
allowance and refusals, and the ``|x| <= a`` form of a condition.

By hand: ``int_0^{2 pi} c/(2 pi) dt = c``; ``int_0^{2 pi} dt / (2 + cos t) = 2 pi / sqrt 3`` (the standard
integral ``2 pi / sqrt(a^2 - b^2)``); ``sin(e)^2 + cos(e)^2 = 1``; ``(1 + e cos t)/(2 pi) >= 0`` for every t
exactly when ``|e| <= 1``; ``A + B cos t`` has its minimum ``A - B`` at ``t = pi``; the sampled check looks
at ``t_k = 2 pi k / n`` (n = 4096 by default), so ``sqrt(cos t)`` is first undefined at k = 1025 (cos t < 0
from t > pi/2 = t_1024 on) and ``1/sin t`` is infinite at t_0 = 0; the allowance for round-off is 1e-12
times ``max(1, max |xi|)``.
"""

import math
import re

import numpy as np
import pytest
import sympy as sp

from grainmech.derive import density as D

P = D.parse_density


def _raises(fn, *args, **kw):
    with pytest.raises(ValueError) as err:
        fn(*args, **kw)
    return err.value.args[0]


def test_the_normalisation_exact_symbolic_and_with_values():
    assert D.check_normalisation(P("(1 + cos(t))/(2*pi)")) == 1.0
    # an integral in a parameter that is 1 for every value of it
    assert D.check_normalisation(P("(sin(e)**2 + cos(e)**2)/(2*pi)")) == 1.0
    assert D.check_normalisation(P("e/(2*pi)"), values={"e": 1}) == 1.0
    assert _raises(D.check_normalisation, P("1/pi")) == (
        "xi = '1/pi' is not normalised: int_0^2pi xi dt = 2, not 1 within 1e-10 (eq. 17a); rescale it with "
        "--normalize (grainmech.derive.density.normalized)")
    # exact: no error bound is added to the tolerance, also for an integral evaluated at parameter values
    assert _raises(D.check_normalisation, P("e/(2*pi)"), values={"e": 2}).startswith(
        "xi = 'e/(2*pi)' is not normalised: int_0^2pi xi dt = 2, not 1 within 1e-10")
    assert _raises(D.check_normalisation, P("e/(2*pi)")) == (
        "int xi dt = e for xi = 'e/(2*pi)' depends on the parameters; give values, or rescale with --normalize "
        "(grainmech.derive.density.normalized)")
    assert _raises(D.check_normalisation, P("1/(2 + a*e*cos(t))")) == (
        "int xi dt of xi = '1/(2 + a*e*cos(t))' cannot be computed exactly; give values for its parameters (a, e)")


def test_rescaling_exact_densities():
    d = D.normalized(P("c/(2*pi)"), values={"c": 2})
    assert (d.expr, d.params, d.source) == (1 / (2 * sp.pi), (), "normalized(c/(2*pi))")   # c cancels exactly
    d = D.normalized(P("1/(4*pi)"))
    assert (d.expr, d.source) == (1 / (2 * sp.pi), "normalized(1/(4*pi))")
    d = D.normalized(P("1/(2*pi)"))                       # already normalised: unchanged
    assert d.expr == 1 / (2 * sp.pi)
    assert _raises(D.normalized, P("-1/(2*pi)")) == "cannot normalise xi = '-1/(2*pi)': int xi dt = -1"
    assert _raises(D.normalized, P("0*t")) == "cannot normalise xi = '0*t': int xi dt = 0"


def test_rescaling_numeric_densities():
    d = D.normalized(P("0.1/(2+cos(t))"))                 # int = 0.1 * 2 pi / sqrt 3 = 0.363
    assert d.source == "normalized(0.1/(2+cos(t)); {})"
    assert float(d.expr.subs(D.t, 0)) == pytest.approx(1 / (3 * 2 * math.pi / math.sqrt(3)), rel=1e-12)
    text = _raises(D.normalized, P("-1/(2+cos(t))"))
    m = re.fullmatch(r"cannot normalise xi = '-1/\(2\+cos\(t\)\)': int xi dt = (\S+)", text)
    assert m and float(m.group(1)) == pytest.approx(-2 * math.pi / math.sqrt(3), rel=1e-12)


def test_non_negativity_with_free_parameters_is_decided_or_refused_in_words():
    assert _raises(D.check_nonnegative, P("(1 + e*cos(t))/(2*pi)")) == (
        "xi = '(1 + e*cos(t))/(2*pi)' is >= 0 only where |e| <= 1; give parameter values (values={...}) to check "
        "a particular choice")
    assert _raises(D.check_nonnegative, P("(1 + a*e*cos(t)**3)/(2*pi)")) == (
        "cannot decide xi >= 0 exactly for xi = '(1 + a*e*cos(t)**3)/(2*pi)' with free parameters (a, e); sampling "
        "needs parameter values (values={...})")


def test_the_sample_count_is_an_integer_of_at_least_16():
    iso = P("1/(2*pi)")
    assert D.check_nonnegative(iso, n_samples=16) is None
    for bad in (8, 15, 16.5, True):
        assert _raises(D.check_nonnegative, iso, n_samples=bad) == f"n_samples must be an integer >= 16, got {bad!r}"


def test_the_first_sample_where_xi_is_not_finite_is_named():
    t1025 = 2 * math.pi * 1025 / 4096
    assert _raises(D.check_nonnegative, P("sqrt(cos(t))")) == (
        f"xi = 'sqrt(cos(t))' is not finite at t = {t1025:.6f} rad: xi = nan")
    assert _raises(D.check_nonnegative, P("1/sin(t)")) == "xi = '1/sin(t)' is not finite at t = 0.000000 rad: xi = inf"


def test_the_round_off_allowance_is_relative_to_the_largest_value_but_at_least_absolute():
    # max |xi| = 0.5 < 1: the allowance is 1e-12, and a minimum of -1.5e-12 (at t = pi) is negative
    text = _raises(D.check_nonnegative, P("0.25 + 0.250000000001500*cos(t)"))
    assert text.startswith("xi = '0.25 + 0.250000000001500*cos(t)' is negative at t = 3.141593 rad (180.000 deg): "
                           "xi = -1.5")
    # max |xi| = 20: the allowance is 2e-11, and a minimum of -1e-11 is round-off
    assert D.check_nonnegative(P("10 + 10.000000000001*cos(t)")) is None


def test_a_condition_is_written_with_an_absolute_value_only_for_a_symmetric_interval():
    x, y = sp.symbols("x y", real=True)
    sym = sp.And(sp.Le(-1, x), sp.Le(x, 1))
    assert D.pretty(sym) == "|x| <= 1"
    for cond in (sp.And(sp.Le(-1, x), sp.Le(x, 2)),                   # not symmetric
                 sp.And(sp.Le(-1, x), sp.Le(x, 1), sp.Ge(y, 2)),      # three conditions
                 sp.Ge(x, 0)):                                        # no interval
        assert D.pretty(cond) == str(cond)


def test_a_normalisation_in_a_parameter_that_is_one_for_every_value():
    # cosh^2 e - sinh^2 e = 1: the exact integral keeps the parameter, and sympy decides it is 1
    assert D.check_normalisation(P("(cosh(e)**2 - sinh(e)**2)/(2*pi)")) == 1.0


def test_the_lowest_sampled_minima_are_refined_on_nested_65_point_grids():
    # 25 samples t_k = 2 pi k / 25, spacing h0 = 2 pi / 25: the even k hold 10, the odd k = 2j + 1 the values
    # 1 + v_j/100 below, so the local minima (no higher than either neighbour) are the 12 odd samples; the 8
    # lowest (v = 0..7) are refined, lowest first.  Samples two apart would make other minima: v_j <= v_{j+1}
    # holds only at j = 1, 3, 5, 7, 9, 11, v_j <= v_{j-1} only at j = 1, 3, 5, 7, 9, 11 too (6 either way)
    from grainmech.derive.density.checks import lowest_value

    v = [5, 3, 8, 1, 9, 2, 7, 4, 11, 6, 10, 0]
    n = 25
    tt = 2 * np.pi * np.arange(n) / n
    x = np.full(n, 10.0)
    x[1::2] = 1 + np.array(v) / 100
    h0 = 2 * np.pi / n
    grids = []

    def f(g):
        grids.append(np.array(g))
        return 100.0 + np.abs(np.arange(g.size) - g.size // 2)   # lowest at the middle point: the centre stays

    best = lowest_value(f, tt, x, {})
    assert best == (float(tt[2 * 11 + 1]), 1.0)      # v = 0 at j = 11; no grid value is below the samples
    assert len(grids) == 8 * 6 and all(g.size == 65 for g in grids)
    lowest_first = [2 * v.index(k) + 1 for k in range(8)]
    for r, k in enumerate(lowest_first):
        for p in range(6):
            g = grids[6 * r + p]
            # grid points of size < 2 pi carry rounding of 1e-15, against half-widths down to 7.5e-9 (the sixth pass)
            h = h0 / 32**p
            assert g[32] == pytest.approx(tt[k], abs=1e-14), (k, p)
            assert g[0] - g[32] == pytest.approx(-h, rel=1e-5) and g[-1] - g[32] == pytest.approx(h, rel=1e-5), (k, p)
