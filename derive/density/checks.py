"""Admissibility of a density (eq. 17a): normalisation and non-negativity, exact where sympy can
decide them, by sampling otherwise.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from grainmech.derive.density.model import Density, check_values, evaluate, make
from grainmech.derive.density.reduce import exact_harmonics, trig_series, z_coefficient, real_part
from grainmech.derive.density.symbols import t

# ----------------------------------------------------------------------------------------------
# Validation: normalisation and non-negativity (eq. 17a)
# ----------------------------------------------------------------------------------------------


def _A0(d: Density, values: dict | None) -> tuple[sp.Expr, float, bool]:
    """``(int xi dt, error bound, exact)``: exact sympy value (may contain parameters when
    ``values`` is None) where xi reduces, else the trapezoid value at ``values``."""
    exact = exact_harmonics(d.expr, 1)
    if exact is not None:
        A0 = exact[0]
        if A0.free_symbols and values is not None:
            return sp.Float(evaluate(A0, check_values(d, values))), 0.0, True
        return A0, 0.0, True
    if d.params and values is None:
        names = ", ".join(p.name for p in d.params)
        raise ValueError(f"int xi dt of xi = {d.source!r} cannot be computed exactly; give values for "
                         f"its parameters ({names})")
    a, _, err = d.harmonics_numeric(values, order=1)
    return sp.Float(a[0]), err, False


def check_normalisation(d: Density, values: dict | None = None, tol: float = 1e-10) -> float:
    """Eq. (17a): return ``A0 = int_0^{2pi} xi dt``; ValueError if ``|A0 - 1| > tol``.

    Exact where xi reduces (trigonometric polynomial, von Mises), else the
    trapezoid rule (its error bound is added to ``tol``).  A normalisation
    depending on free parameters needs ``values``.
    """
    A0, err, _ = _A0(d, values)
    if A0.free_symbols:
        if sp.simplify(A0 - 1) == 0:
            return 1.0
        raise ValueError(f"int xi dt = {A0} for xi = {d.source!r} depends on the parameters; give values, or "
                         "rescale with --normalize (grainmech.derive.density.normalized)")
    val = float(A0)
    if not math.isfinite(val) or abs(val - 1.0) > tol + err:
        raise ValueError(f"xi = {d.source!r} is not normalised: int_0^2pi xi dt = {val:.12g}, not 1 within "
                         f"{tol:g} (eq. 17a); rescale it with --normalize (grainmech.derive.density.normalized)")
    return val


def normalized(d: Density, values: dict | None = None) -> Density:
    """xi / A0 (eq. 17a).

    Symbolic when A0 is exact (valid for every parameter value; ``values`` is
    then not needed).  Otherwise A0 is computed by the trapezoid rule with
    ``values`` substituted, and the parameters are fixed to those values.
    """
    A0, _, exact = _A0(d, None) if exact_harmonics(d.expr, 1) is not None else _A0(d, values)
    if exact:
        if A0 == 0 or (A0.is_number and not A0 > 0):
            raise ValueError(f"cannot normalise xi = {d.source!r}: int xi dt = {A0}")
        return make(d.expr / A0, f"normalized({d.source})", d.kind)
    val = float(A0)
    if not math.isfinite(val) or val <= 0:
        raise ValueError(f"cannot normalise xi = {d.source!r}: int xi dt = {val}")
    vals = check_values(d, values)
    expr = d.expr.subs({p: sp.Float(vals[p.name]) for p in d.params})
    return make(expr / sp.Float(val), f"normalized({d.source}; {vals})", d.kind)


def pretty(cond) -> str:
    """``(-a <= x) & (x <= a)`` as ``|x| <= a``; anything else as sympy prints it."""
    if isinstance(cond, sp.And) and len(cond.args) == 2:
        lo = [r for r in cond.args if isinstance(r, sp.LessThan) and r.rhs.is_Symbol]
        hi = [r for r in cond.args if isinstance(r, sp.LessThan) and r.lhs.is_Symbol]
        if len(lo) == 1 and len(hi) == 1 and lo[0].rhs == hi[0].lhs and sp.simplify(lo[0].lhs + hi[0].rhs) == 0:
            return f"|{hi[0].lhs}| <= {hi[0].rhs}"
    return str(cond)


def _nonnegative_factor(f: sp.Expr) -> bool:
    """A factor known to be >= 0 for every real value of the parameters."""
    if f.is_nonnegative:
        return True
    if isinstance(f, sp.besseli) and f.args[0] == 0 and f.args[1].is_real:
        return True            # I_0(x) > 0 for real x
    if isinstance(f, sp.exp) and f.args[0].is_real:
        return True
    if isinstance(f, sp.Pow):
        return _nonnegative_factor(f.base) or (f.exp.is_even is True and f.base.is_real is True)
    return False


def _decide(cond) -> sp.Basic:
    """Simplify a condition on real parameters; a single-parameter one is solved for that parameter."""
    if cond in (sp.true, sp.false):
        return cond
    syms = sorted(cond.free_symbols, key=lambda s: s.name)
    if len(syms) == 1:
        try:
            return sp.solve_univariate_inequality(cond, syms[0]) if isinstance(cond, sp.Rel) else \
                sp.And(*[sp.solve_univariate_inequality(c, syms[0]) for c in cond.args])
        except (NotImplementedError, ValueError, TypeError):
            return cond
    return cond


def nonnegativity_condition(d: Density):
    """The exact condition on the parameters for ``xi >= 0`` for every t, or None if undecided.

    Decided cases: t-free xi; a trigonometric polynomial with a single
    harmonic, ``(A0 + a cos mt + b sin mt)/2pi >= 0  iff  A0 >= sqrt(a^2+b^2)``;
    a single von Mises factor ``C exp(B cos(kt + c))`` (sign of C).
    Returns ``sympy.true``/``sympy.false`` or a relational in the parameters.
    """
    e = d.expr
    if not e.has(t):
        return _decide(sp.Ge(e, 0))
    series = trig_series(e)
    if series is None:
        return None
    if len(series) == 1 and series[0][1] is not None and set(series[0][0]) == {0}:
        C = series[0][0][0]
        rest = [f for f in sp.Mul.make_args(C) if not _nonnegative_factor(f)]
        return _decide(sp.Ge(sp.Mul(*rest), 0)) if rest else sp.true
    if any(V is not None for _, V in series):
        return None
    keys = {abs(k) for P, _ in series for k, c in P.items() if sp.expand(c) != 0}
    if not keys - {0}:
        return _decide(sp.Ge(real_part(2 * sp.pi * z_coefficient(series, 0)), 0))
    if len(keys - {0}) != 1:
        return None
    m, = keys - {0}
    cp, cm = z_coefficient(series, m), z_coefficient(series, -m)
    a, b = real_part(2 * sp.pi * (cp + cm)), real_part(2 * sp.pi * sp.I * (cp - cm))
    A0 = real_part(2 * sp.pi * z_coefficient(series, 0))
    R2 = sp.trigsimp(sp.expand(a**2 + b**2))
    q = sp.factor(sp.simplify(A0**2 - R2))
    return _decide(sp.And(sp.Ge(A0, 0), sp.Ge(q, 0)))


def lowest_value(f, tt: np.ndarray, x: np.ndarray, vals: dict, n_minima: int = 8) -> tuple[float, float]:
    """Lowest value of a periodic ``f`` sampled as ``x = f(tt)``: the lowest sampled local minima are
    refined by nested grids (the ``n_minima`` lowest; 65 points on ``c +- h``, ``h`` the sample spacing
    at first; each pass re-centres on the grid's lowest point and shrinks the bracket 32-fold, 6
    passes: ~1e-9 of the spacing), because a narrow dip may fall between samples.  numpy only:
    scipy.optimize would import scipy.sparse.linalg, which closed-form-only scenes must never load."""
    is_min = (x <= np.roll(x, 1)) & (x <= np.roll(x, -1))
    cand = np.flatnonzero(is_min)
    best_t, best_x = float(tt[int(np.argmin(x))]), float(np.min(x))
    h0 = 2 * np.pi / tt.size
    for i in cand[np.argsort(x[cand])][:n_minima]:
        c, h = float(tt[i]), h0
        for _ in range(6):
            g = np.linspace(c - h, c + h, 65)
            v = f(g % (2 * np.pi), **vals)  # the density on [0, 2 pi) (eq. 17a), also for a non-periodic text
            k = int(np.argmin(v))
            c, h = float(g[k]), h / 32
            if np.isfinite(v[k]) and v[k] < best_x:
                best_t, best_x = c % (2 * np.pi), float(v[k])
    return best_t, best_x


def check_integrable(d: Density) -> None:
    """ValueError if xi is not finite everywhere on the circle (a pole, e.g. ``tan(t)**2`` at pi/2 and 3 pi/2).

    Sampling cannot see a pole between its angles (the trapezoid rule then gives a finite, wrong
    ``int xi dt``), so the domain where xi is continuous is found exactly
    (``sympy.calculus.util.continuous_domain``): the points of [0, 2 pi] it leaves out are where xi is
    infinite or undefined, and xi is no density of eq. (17a) there.  Where sympy cannot decide (free
    parameters in a denominator, relations with periodic solutions) the check passes and the
    sampled checks remain.
    """
    from sympy.calculus.util import continuous_domain

    circle = sp.Interval(0, 2 * sp.pi)
    try:
        dom = continuous_domain(d.expr, t, circle)
        missing = sp.Complement(circle, dom)
        decided = not missing.free_symbols and isinstance(missing, (sp.FiniteSet, sp.Interval, sp.Union,
                                                                  type(sp.S.EmptySet)))
    except (NotImplementedError, TypeError, ValueError, AttributeError, RecursionError):
        return None
    if not decided or missing == sp.S.EmptySet:
        return None
    raise ValueError(f"xi = {d.source!r} is not integrable on the circle: it is infinite or undefined at t in "
                     f"{missing} (a density of eq. 17a is finite at every angle)")


def check_nonnegative(d: Density, values: dict | None = None, n_samples: int = 4096) -> None:
    """Eq. (17a): ValueError naming an angle where ``xi < 0`` (and the value there).

    With parameter values (or none to give) xi is sampled on ``n_samples``
    equispaced angles and the lowest samples are refined by a bounded scalar
    minimisation.  A density with free parameters and no values is decided
    exactly where sympy can (:func:`nonnegativity_condition`): it passes if
    ``xi >= 0`` for every parameter value, otherwise the ValueError states the
    condition (e.g. ``|e| <= 1``) or that sampling needs parameter values.
    """
    if d.params and values is None:
        names = ", ".join(p.name for p in d.params)
        cond = nonnegativity_condition(d)
        if cond is None:
            raise ValueError(f"cannot decide xi >= 0 exactly for xi = {d.source!r} with free parameters ({names}); "
                             "sampling needs parameter values (values={...})")
        if cond == sp.true:
            return None
        if cond == sp.false:
            raise ValueError(f"xi = {d.source!r} is negative at some angle for every value of ({names}) (eq. 17a)")
        raise ValueError(f"xi = {d.source!r} is >= 0 only where {pretty(cond)}; give parameter values "
                         "(values={...}) to check a particular choice")
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 16:
        raise ValueError(f"n_samples must be an integer >= 16, got {n_samples!r}")
    vals = check_values(d, values)
    f = d.numpy_function()
    tt = 2.0 * np.pi * np.arange(n_samples) / n_samples
    x = f(tt, **vals)
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ValueError(f"xi = {d.source!r} is not finite at t = {tt[bad[0]]:.6f} rad: xi = {x[bad[0]]}")
    scale = max(1.0, float(np.max(np.abs(x))))
    tol = 1e-12 * scale
    best_t, best_x = lowest_value(f, tt, x, vals)
    if best_x < -tol:
        raise ValueError(f"xi = {d.source!r} is negative at t = {best_t:.6f} rad ({np.degrees(best_t):.3f} deg): "
                         f"xi = {best_x:.6g}; a density of contact directions must be >= 0 (eq. 17a)")
    return None
