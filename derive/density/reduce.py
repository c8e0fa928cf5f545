"""The exact reduction of a density to its harmonics: Laurent polynomials in ``z = exp(i t)``
times at most one von Mises factor (Jacobi-Anger), within a size budget.
"""

from __future__ import annotations

import math
from functools import lru_cache

import sympy as sp

from grainmech.derive.density.symbols import harmonic_symbol, t

# ----------------------------------------------------------------------------------------------
# Exact reduction: Laurent polynomials in z = exp(i t), times at most one von Mises factor
# ----------------------------------------------------------------------------------------------


class _NotReducible(Exception):
    pass


class _TooLarge(_NotReducible):
    """Reducible in principle, but beyond the size budget of the exact reduction."""


def _nterms(c: sp.Expr) -> int:
    return len(sp.Add.make_args(c))


#: Highest harmonic the exact reduction keeps. The work is bounded by the number of terms
#: (:data:`MAX_WORK`), not by the degree (coefficients are kept by degree in a dict), so the bound is
#: only where a float angle ``k t`` stops meaning anything: a sampled or trapezoid path aliases such
#: harmonics (``(1 + cos(10**9 t))/(2 pi)`` integrates to exactly 1, which 4096 samples cannot see).
MAX_DEGREE = 2**53
MAX_WORK = 30_000     # term products allowed in one reduction (bounds its time)


class _Reducer:
    """Writes xi as ``sum_terms P(z) exp(B cos(k t + c))`` (``V = (B, k, c)`` or None), ``z = e^{it}``."""

    def __init__(self):
        self.work = 0

    def series(self, e: sp.Expr) -> list[tuple[dict[int, sp.Expr], tuple | None]]:
        if not e.has(t):
            return [({0: e}, None)]
        if isinstance(e, sp.Add):
            out: list = []
            for arg in e.args:
                out = self._add(out, self.series(arg))
            return out
        if isinstance(e, sp.Mul):
            out = [({0: sp.Integer(1)}, None)]
            for arg in e.args:
                out = self._mul(out, self.series(arg))
            return out
        if isinstance(e, sp.Pow):
            base, ex = e.args
            if ex.has(t) or not ex.is_Integer:
                raise _NotReducible
            n = int(ex)
            s = self.series(base)
            if n < 0:
                if len(s) != 1 or len(s[0][0]) != 1:
                    raise _NotReducible
                (P, V), = s
                (k, c), = P.items()
                s = [({-k: 1 / c}, None if V is None else (-V[0], V[1], V[2]))]
                n = -n
            return self._pow(s, n)
        if isinstance(e, (sp.cos, sp.sin)):
            k, c = _linear_in_t(e.args[0])
            ph = (sp.cos(c) + sp.I * sp.sin(c)) / 2
            phc = (sp.cos(c) - sp.I * sp.sin(c)) / 2
            if isinstance(e, sp.cos):
                return [({k: ph, -k: phc}, None)] if k else [({0: e}, None)]
            return [({k: -sp.I * ph, -k: sp.I * phc}, None)] if k else [({0: e}, None)]
        if isinstance(e, sp.exp):
            indep, dep = sp.expand(e.args[0], trig=False).as_independent(t, as_Add=True)
            B, trig = dep.as_independent(t, as_Add=False)
            if not isinstance(trig, (sp.cos, sp.sin)):
                raise _NotReducible
            k, c = _linear_in_t(trig.args[0])
            if k == 0:
                raise _NotReducible
            if isinstance(trig, sp.sin):
                c = c - sp.pi / 2          # sin(x) = cos(x - pi/2)
            if k < 0:
                k, c = -k, -c              # cos(-x) = cos(x)
            return [({0: sp.exp(indep)}, (B, k, c))]
        raise _NotReducible

    def _add(self, s1, s2):
        out = [(dict(P), V) for P, V in s1]
        for P, V in s2:
            for Q, W in out:
                if W == V:
                    for k, c in P.items():
                        Q[k] = Q.get(k, 0) + c
                    break
            else:
                out.append((dict(P), V))
        return out

    def _conv(self, P, Q):
        # cost = number of term-by-term products; the coefficients are kept expanded so that
        # repeated squaring cannot build exponentially nested trees
        self.work += sum(_nterms(c) for c in P.values()) * sum(_nterms(c) for c in Q.values())
        if self.work > MAX_WORK:
            raise _TooLarge
        out: dict[int, sp.Expr] = {}
        for k1, c1 in P.items():
            for k2, c2 in Q.items():
                k = k1 + k2
                if abs(k) > MAX_DEGREE:
                    raise _TooLarge
                out[k] = out.get(k, 0) + c1 * c2
        out = {k: sp.expand(c, trig=False) for k, c in out.items()}
        return {k: c for k, c in out.items() if c != 0} or {0: sp.Integer(0)}

    def _mul(self, s1, s2):
        out: list = []
        for P, V in s1:
            for Q, W in s2:
                if V is None or W is None:
                    U = V if W is None else W
                elif V[1:] == W[1:]:
                    U = (V[0] + W[0], V[1], V[2])
                else:
                    raise _NotReducible
                out = self._add(out, [(self._conv(P, Q), U)])
        return out

    def _pow(self, s, n: int):
        result = [({0: sp.Integer(1)}, None)]
        while n:
            if n & 1:
                result = self._mul(result, s)
            n >>= 1
            if n:
                s = self._mul(s, s)
        return result


def _linear_in_t(arg: sp.Expr) -> tuple[int, sp.Expr]:
    """``arg = k t + c`` with integer k and t-free c, else :class:`_NotReducible`."""
    arg = sp.expand(arg, trig=False)
    k = sp.diff(arg, t)
    if k.has(t) or not k.is_Integer:
        raise _NotReducible
    c = sp.expand(arg - k * t)
    if c.has(t):
        raise _NotReducible
    return int(k), c


def trig_series(expr: sp.Expr):
    try:
        return _Reducer().series(expr)
    except _NotReducible:
        return None


@lru_cache(maxsize=256)
def too_large(expr: sp.Expr) -> bool:
    try:
        _Reducer().series(expr)
    except _TooLarge:
        return True
    except _NotReducible:
        return False
    return False


def z_coefficient(series, j: int) -> sp.Expr:
    """Coefficient of ``z^j`` in the Fourier expansion of xi (Jacobi-Anger for the von Mises factors)."""
    out = sp.Integer(0)
    for P, V in series:
        if V is None:
            out += P.get(j, 0)
            continue
        B, k, c = V
        for p, cp in P.items():
            if (j - p) % k == 0:
                nn = (j - p) // k
                out += cp * sp.besseli(abs(nn), B) * (sp.cos(nn * c) + sp.I * sp.sin(nn * c))
    return out


def real_part(x: sp.Expr) -> sp.Expr:
    x = sp.expand(x, trig=False)
    re_part, im_part = x.coeff(sp.I, 0), x.coeff(sp.I, 1)
    if sp.expand(im_part) != 0 and sp.simplify(im_part) != 0:
        raise ValueError(f"internal error: harmonic with imaginary part {im_part}")
    return _tidy(re_part)


#: trigsimp (cosmetic: the harmonics are exact without it) only for coefficients of at most this many
#: terms: its cost grows exponentially with the terms, which made densities with tens of free
#: parameters take minutes (each harmonic then is a sum over the parameters).
TRIGSIMP_MAX_TERMS = 3


def _tidy(x: sp.Expr) -> sp.Expr:
    x = sp.expand(x, trig=False)
    if x.has(sp.sin, sp.cos) and len(sp.Add.make_args(x)) <= TRIGSIMP_MAX_TERMS and sp.count_ops(x) < 60:
        x = sp.trigsimp(x)
    return sp.factor_terms(x)


@lru_cache(maxsize=256)
def _exact_harmonics_cached(expr: sp.Expr, order: int):
    series = trig_series(expr)
    if series is None:
        return None
    coeffs = {}
    two_pi = 2 * sp.pi
    for m in range(1, order + 1):
        cp, cm = z_coefficient(series, m), z_coefficient(series, -m)
        coeffs[harmonic_symbol("a", m)] = real_part(two_pi * (cp + cm))
        coeffs[harmonic_symbol("b", m)] = real_part(two_pi * sp.I * (cp - cm))
    A0 = real_part(two_pi * z_coefficient(series, 0))
    notes = odd_notes(coeffs, order)
    if any(V is not None for _, V in series):
        # exp(B cos(k t - c)) times z^p has harmonics p + n k only: their common divisor is the step
        step = math.gcd(*(V[1] for _, V in series if V is not None), *(p for P, _ in series for p in P))
        which = "every order" if step == 1 else "every even order" if step == 2 else f"every order divisible by {step}"
        notes.append(f"von Mises factor: xi has harmonics of {which}; only the even ones up to 6 "
                     "enter (29)-(31)")
    else:
        degree = max((abs(k) for P, _ in series for k, c in P.items() if sp.expand(c) != 0), default=0)
        if degree > order:
            notes.append(f"xi has harmonics up to order {degree}; those above {order} are not listed "
                         "(none above 6 enters (29)-(31))")
    return A0, coeffs, tuple(notes)


def exact_harmonics(expr: sp.Expr, order: int):
    """``(A0, coeffs, notes)`` exactly, or None when xi is not reducible by (a) or (b)."""
    out = _exact_harmonics_cached(expr, order)
    if out is None:
        return None
    A0, coeffs, notes = out
    return A0, dict(coeffs), list(notes)


def odd_notes(coeffs, order, tol: float | None = None) -> list[str]:
    def nonzero(v):
        return abs(float(v)) > tol if tol is not None else v != 0
    odd = [str(harmonic_symbol(kd, m)) for m in range(1, order + 1, 2) for kd in "ab"
           if nonzero(coeffs[harmonic_symbol(kd, m)])]
    if odd:
        return [f"odd harmonics {', '.join(odd)} are present in xi; they do not contribute to (29)-(31)"]
    return []
