"""User text ``xi(theta, phi)`` on the sphere (eq. 17b) -> exact harmonic coefficients.

The text goes through the safe parser of ``grainmech.derive.density`` (whitelisted syntax and
functions; never ``eval``/``sympify``).  A trigonometric polynomial in ``theta, phi`` is written
as a polynomial in ``cos theta, sin theta, cos phi, sin phi`` (``expand_trig``) and integrated
term by term, exactly:

    int_0^pi cos^p sin^q dtheta = B((p+1)/2, (q+1)/2)      (p even; else 0),
    int_0^2pi cos^a sin^b dphi = 2 pi (a-1)!!(b-1)!!/(a+b)!!  (a, b even; else 0),

with ``n = (sin theta cos phi, sin theta sin phi, cos theta)`` and ``dOmega = sin theta dtheta
dphi``; ``a_lm = int xi Y_lm dOmega`` with the polynomials ``Y_lm`` of ``grainmech.derive.sphere``.
No quadrature and no ``sympy.integrate``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from grainmech.derive.sphere import (MAX_DEGREE, SphereDensity, Y_norm, Y_rational, check_grid, double_factorial,
                                     coefficient_name, phi, theta)

#: Largest trigonometric degree of a user's xi that is reduced exactly (bounds the expansion's cost).
MAX_TEXT_DEGREE = 24


def _degree_bound(e: sp.Expr) -> int:
    """An upper bound of the trigonometric degree of ``e`` in (theta, phi); raises ValueError if not polynomial."""
    if not e.has(theta, phi):
        return 0
    if e.is_Add:
        return max(_degree_bound(a) for a in e.args)
    if e.is_Mul:
        return sum(_degree_bound(a) for a in e.args)
    if e.is_Pow:
        b, x = e.args
        if x.is_Integer and x >= 0 and not x.has(theta, phi):
            return int(x) * _degree_bound(b)
        raise _NotTrig(e)
    if isinstance(e, (sp.sin, sp.cos)):
        arg = sp.expand(e.args[0])
        ct, cp = arg.coeff(theta), arg.coeff(phi)
        rest = sp.expand(arg - ct * theta - cp * phi)
        if not (ct.is_Integer and cp.is_Integer) or rest.has(theta, phi):
            raise _NotTrig(e)
        return abs(int(ct)) + abs(int(cp))
    raise _NotTrig(e)


class _NotTrig(Exception):
    pass


def _theta_integral(p: int, q: int) -> sp.Expr:
    """``int_0^pi cos^p sin^q dtheta`` = B((p+1)/2, (q+1)/2) for even p, else 0."""
    if p % 2:
        return sp.Integer(0)
    return sp.gamma(sp.Rational(p + 1, 2)) * sp.gamma(sp.Rational(q + 1, 2)) / sp.gamma(sp.Rational(p + q + 2, 2))


@lru_cache(maxsize=None)
def _angle_integral(p: int, q: int, a: int, b: int) -> sp.Expr:
    """``int_0^pi cos^p sin^q dtheta * int_0^2pi cos^a sin^b dphi``."""
    th = _theta_integral(p, q)
    return th * _phi_integral(a, b) if th != 0 else th


def _phi_integral(a: int, b: int) -> sp.Expr:
    """``int_0^2pi cos^a sin^b dphi`` = 2 pi (a-1)!!(b-1)!!/(a+b)!! for even a, b, else 0."""
    if a % 2 or b % 2:
        return sp.Integer(0)
    return 2 * sp.pi * sp.Rational(double_factorial(a - 1) * double_factorial(b - 1), double_factorial(a + b))


def parse_density(text: str, normalize: bool = False) -> SphereDensity:
    """User text ``xi(theta, phi)`` -> :class:`SphereDensity` with exact coefficients up to degree 6.

    The text goes through the safe parser of ``grainmech.derive.density`` (whitelisted
    syntax and functions, never ``eval``/``sympify``); ``theta`` and ``phi`` are the angles of
    eq. (17b), ``pi`` is pi, every other name a real free parameter (``t``, the 2-D angle, is
    refused).  xi must be a trigonometric polynomial in ``theta, phi`` (integer multiples in
    the arguments; any symbolic coefficients) of degree <= :data:`MAX_TEXT_DEGREE`: it is
    integrated exactly term by term (module docstring).  ``int xi dOmega`` must be 1 (or
    ``normalize``); without free parameters xi >= 0 is checked (:func:`check_nonnegative`).
    Raises ValueError naming the problem."""
    from grainmech.derive import density as D

    d = D.parse_density(text)
    expr = d.expr
    if expr.has(D.t):
        raise ValueError(f"xi = {text!r}: 't' is the 2-D angle; on the sphere write xi in theta (polar, from the "
                         "vertical) and phi (azimuth), eq. (17b)")
    params = tuple(sorted(s.name for s in expr.free_symbols - {theta, phi}))
    try:
        deg = _degree_bound(expr)
    except _NotTrig as exc:
        raise ValueError(f"xi = {text!r} is not a trigonometric polynomial in theta, phi (at {exc.args[0]}): exact "
                         "averages over the sphere need sin/cos of integer multiples of theta, phi, sums, products "
                         "and non-negative integer powers") from None
    if deg > MAX_TEXT_DEGREE:
        raise ValueError(f"xi = {text!r} has trigonometric degree up to {deg} > {MAX_TEXT_DEGREE}: too large to "
                         "reduce exactly")
    C, S, c, s = sp.symbols("_C _S _c _s")
    f = sp.expand(sp.expand_trig(expr))
    f = f.xreplace({sp.cos(theta): C, sp.sin(theta): S, sp.cos(phi): c, sp.sin(phi): s})
    if f.has(theta, phi):
        raise ValueError(f"xi = {text!r} could not be reduced to a polynomial in cos/sin of theta and phi")
    poly = sp.Poly(f, C, S, c, s)

    terms = poly.terms()

    def integral(y_terms=(((0, 0, 0), sp.Integer(1)),)) -> sp.Expr:
        # int xi * (polynomial in n) dOmega, with n1 = S c, n2 = S s, n3 = C and dOmega = S dtheta dphi
        tot = sp.Integer(0)
        for (p, q, a, b), k in terms:
            for (al, be, ga), ky in y_terms:
                tot += k * ky * _angle_integral(p + ga, q + al + be + 1, a + al, b + be)
        return sp.expand(tot)

    A0 = integral()
    notes = []
    if sp.simplify(A0 - 1) != 0:
        if not normalize:
            raise ValueError(f"xi = {text!r} integrates to {A0} over the sphere, not 1 (eq. 17b); normalise it "
                             "(--normalize)")
        if A0.is_number and not A0 > 0:
            raise ValueError(f"xi = {text!r} integrates to {A0} <= 0: cannot normalise it")
        notes.append(f"normalised: divided by int xi dOmega = {A0}")
    coeffs = {}
    for l in range(1, MAX_DEGREE + 1):
        for m in range(-l, l + 1):
            v = sp.radsimp(sp.expand(Y_norm(l, m) * integral(Y_rational(l, m)) / A0))
            if v != 0:
                coeffs[(l, m)] = v
    odd = sorted(lm for lm in coeffs if lm[0] % 2)
    if odd:
        notes.append("odd-degree harmonics " + ", ".join(coefficient_name(*lm) for lm in odd)
                     + " do not enter eqs. (29)-(31) and are dropped")
    if deg > MAX_DEGREE:
        notes.append(f"harmonics above degree {MAX_DEGREE} (xi has degree up to {deg}) never enter eqs. (29)-(31)")
    if params:
        notes.append("xi >= 0 (eq. 17b) is not checked for free parameters")
    else:
        _check_nonnegative_poly(poly, float(A0), text)
    return SphereDensity(coeffs=coeffs, source=text, kind="expression", params=params, expr=expr / A0,
                         notes=tuple(notes))


def _check_nonnegative_poly(poly: sp.Poly, A0: float, text: str) -> None:
    """xi >= 0 from the reduced polynomial itself (all degrees; no code is made from the text),
    at the grid of :func:`check_nonnegative`."""
    grid = check_grid()
    th = np.arccos(np.clip(grid[:, 2], -1, 1))
    ph = np.arctan2(grid[:, 1], grid[:, 0])
    C, S, c, s = np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    xi = np.zeros(th.shape)
    for (p, q, a, b), k in poly.terms():
        xi = xi + float(k) * C**p * S**q * c**a * s**b
    xi = xi / A0
    k = int(np.argmin(xi))
    if not np.all(np.isfinite(xi)):
        raise ValueError(f"xi = {text!r} is not finite everywhere on the sphere")
    if xi[k] < -1e-12:
        raise ValueError(f"xi = {text!r} is negative: xi = {xi[k]:.3g} at theta = {th[k]:.4f}, "
                         f"phi = {ph[k] % (2 * np.pi):.4f} (eq. 17b requires xi >= 0)")
