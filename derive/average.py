"""Exact directional averages ``<f>_xi = int_0^{2 pi} f(t) xi(t) dt`` (eqs. 17a, 29-31).

The integrands of (29)-(31) are polynomials in ``c = cos t`` and ``s = sin t``
(products of ``n = (c, s)``, ``s = (-s, c)`` and constants).  The density is
written in its even Fourier form, eq. (17a) generalised:

    xi(t) = (1/2pi) [1 + sum_{m=1..6} (a_m cos m t + b_m sin m t)].

By orthogonality only the constant Fourier mode of ``f xi`` survives the
integral, so the average is a *linear functional on monomials*:

    <c^p s^q>_xi = M(p, q) + sum_m [a_m Mc(m; p, q) + b_m Ms(m; p, q)]

with the exact rational moments ``M(p, q) = (1/2pi) int c^p s^q dt`` and
``Mc``, ``Ms`` the same with ``cos m t`` / ``sin m t`` expanded as Chebyshev
polynomials in ``(c, s)``.  No call to ``sympy.integrate`` is needed.
A monomial of degree ``d`` sees only harmonics of order ``<= d`` with the
parity of ``d``: degree-4 and degree-6 integrands (C and A) never see odd
harmonics, nor harmonics above 6.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from grainmech.derive import notation

#: Polynomial variables standing for cos t and sin t.
c, s = sp.symbols("c s", real=True)

#: Highest harmonic that (29)-(31) can see: degree of the A^g integrand.
MAX_ORDER = 6
#: Harmonic coefficients of the Fourier form of xi, a_m (cos) and b_m (sin).
HARMONIC_SYMBOLS: dict[int, tuple[sp.Symbol, sp.Symbol]] = {
    m: (sp.Symbol(f"a{m}", real=True), sp.Symbol(f"b{m}", real=True)) for m in range(1, MAX_ORDER + 1)
}
#: The even harmonics used by the generated Fourier module.
EVEN_ORDERS = notation.HARMONIC_ORDERS


def _double_factorial(n: int) -> int:
    return 1 if n <= 0 else n * _double_factorial(n - 2)


@lru_cache(maxsize=None)
def moment(p: int, q: int) -> sp.Rational:
    """``(1/2pi) int_0^{2pi} cos^p t sin^q t dt`` exactly: ``(p-1)!!(q-1)!!/(p+q)!!`` for even p, q, else 0."""
    if p % 2 or q % 2:
        return sp.Integer(0)
    return sp.Rational(_double_factorial(p - 1) * _double_factorial(q - 1), _double_factorial(p + q))


@lru_cache(maxsize=None)
def _trig_poly(m: int, kind: str) -> sp.Poly:
    """``cos m t`` (kind 'c') or ``sin m t`` (kind 's') as a polynomial in (c, s)."""
    t = sp.Symbol("t")
    # expand_trig writes cos(m t), sin(m t) in powers of cos t and sin t exactly
    f = sp.expand_trig(sp.cos(m * t) if kind == "c" else sp.sin(m * t))
    f = sp.expand(f.subs({sp.cos(t): c, sp.sin(t): s}))
    return sp.Poly(f, c, s)


@lru_cache(maxsize=None)
def monomial_average(p: int, q: int, orders: tuple[int, ...] = EVEN_ORDERS) -> sp.Expr:
    """Eq. (17a) generalised: ``<c^p s^q>_xi`` as a linear form in the harmonics ``a_m, b_m``, m in ``orders``."""
    out = moment(p, q)
    for m in orders:
        if m > p + q or (p + q - m) % 2:
            continue  # orthogonality: a degree-d monomial has no harmonic above d or of the other parity
        am, bm = HARMONIC_SYMBOLS[m]
        for kind, coeff in (("c", am), ("s", bm)):
            part = sum((k * moment(p + e[0], q + e[1]) for e, k in _trig_poly(m, kind).terms()), sp.Integer(0))
            out += coeff * part
    return sp.expand(out)


def average(f: sp.Expr, orders: tuple[int, ...] = EVEN_ORDERS) -> sp.Expr:
    """``<f>_xi`` for ``f`` polynomial in ``(c, s)`` with any symbolic coefficients, xi in Fourier form."""
    f = sp.expand(f)
    if f == 0:
        return sp.Integer(0)
    poly = sp.Poly(f, c, s)
    return sp.expand(sum((k * monomial_average(p, q, orders) for (p, q), k in poly.terms()), sp.Integer(0)))


def isotropic(expr: sp.Expr) -> sp.Expr:
    """Set every harmonic to zero: the isotropic density ``xi = 1/(2 pi)``."""
    return expr.subs({sym: 0 for pair in HARMONIC_SYMBOLS.values() for sym in pair})
