"""The density ``xi(t)`` of contact directions, eq. (17a), and its harmonics.

Eq. (17a) requires ``xi(t) >= 0`` and ``int_0^{2pi} xi dt = 1``.  The averages
``<f> = int f xi dt`` of eqs. (29)-(31) only see a finite part of xi: their
integrands are even trigonometric polynomials of degree <= 6, so by
orthogonality only the harmonics ``a_m, b_m`` of xi with even ``m <= 6``
contribute (odd harmonics and harmonics above 6 never do, whatever xi is).

Harmonic convention (fixed; the one of ``grainmech.derive.average`` / ``grainmech.derive.tensors``)::

    xi(t) = (1/2pi) [A0 + sum_{m>=1} (a_m cos m t + b_m sin m t)]
    A0  = int_0^{2pi} xi dt                 (1 when xi is normalised)
    a_m = 2 int_0^{2pi} xi cos(m t) dt,     b_m = 2 int_0^{2pi} xi sin(m t) dt.

``grainmech.derive.tensors.closed_forms(density.harmonics().coeffs)`` gives the closed
forms of (29)-(31) for the density; they assume ``A0 = 1`` (use
:func:`normalized` first).

Sources of a density:

* :func:`isotropic` -- ``xi = 1/(2 pi)``;
* :func:`fourier` -- ``xi = (1/2pi)[1 + sum a_m cos mt + b_m sin mt]`` from numbers;
* :func:`parse_density` -- user text, parsed SAFELY: the text is parsed with
  :mod:`ast` and the tree is walked against a whitelist (numbers, names,
  ``+ - * / **``, unary ``+ -``, calls of ``sin cos tan exp log sqrt abs cosh
  sinh tanh besseli``); the sympy expression is built node by node, the text
  is never ``eval``-ed nor ``sympify``-ed.  ``t`` is the angle, ``pi`` is pi,
  and EVERY other identifier is a real free parameter -- in particular ``e``
  is a parameter (an eccentricity, say), NOT Euler's number (write
  ``exp(1)`` for that), and ``E``, ``I`` are parameters too.  Float literals
  are read as the exact decimal rationals they print as (``0.3`` -> 3/10).

Harmonics (:meth:`Density.harmonics`) are EXACT (sympy expressions in the
parameters, ``method="exact"``, ``error_bound=0``) for

(a) trigonometric polynomials, with any symbolic coefficients and phases
    (``(1 + e*cos(2*(t - t0)))/(2*pi)``): every ``cos(k t + c)``/``sin(k t + c)``
    is written as ``(z^k e^{ic} +- z^{-k} e^{-ic})/2(i)`` with ``z = e^{it}``
    and the Laurent polynomial in ``z`` is multiplied out; ``int z^j dt = 2 pi
    delta_j0`` reads the harmonics off.  No ``sympy.integrate``.
(b) von Mises-type densities ``P(t) C exp(B cos(k t + c))`` (any ``k``, ``P`` a
    trigonometric polynomial, e.g. the normalised
    ``exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))``), by the
    Jacobi-Anger expansion ``exp(B cos th) = sum_n I_n(B) e^{i n th}``; for
    ``P = 1`` this is ``int exp(B cos(k(t - t0))) cos(j t) dt = 2 pi I_{j/k}(B)
    cos(j t0)`` when ``k | j``, 0 otherwise (sin: ``sin(j t0)``).

The exact reduction has a size budget (:data:`_MAX_WORK` term products,
harmonics up to :data:`_MAX_DEGREE`) so that hostile input such as
``((1 + cos(t))**64)**64`` costs at most a couple of seconds before it falls
back to the numeric path.

Anything else is NUMERIC (``method="numeric"``) when it has no free
parameters: the trapezoid rule on ``N`` equispaced points (exponentially
convergent for smooth periodic integrands), ``N`` doubled from 64 until the
``N`` and ``N/2`` estimates (the latter uses every other sample) agree to
``1e-13`` relative, at most ``2**20``.  ``error_bound`` is that difference:
it bounds the error of the ``N/2`` estimate and, for geometric convergence,
over-estimates the error of the returned ``N`` estimate.  A non-reducible
density WITH free parameters has no exact harmonics: :meth:`harmonics`
raises ValueError and :meth:`harmonics_numeric` needs parameter values.

Huge concentrations (``kappa`` up to 1e4 and beyond) never overflow: every
``besseli(nu, x)`` is evaluated as ``exp(|x|) ive(nu, x)`` with the
exponentials combined symbolically before numpy sees them, and
:func:`von_mises_harmonics` gives the ratios ``I_j(k)/I_0(k)`` as
``ive(j, k)/ive(0, k)``.
"""

from __future__ import annotations

import ast
import math
import re
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.special
import sympy as sp

from grainmech.derive.average import HARMONIC_SYMBOLS

#: The angle of the contact normal ``n = (cos t, sin t)``, eq. (28).
t = sp.Symbol("t", real=True)

#: Functions the parser accepts, with their arity and sympy counterpart.
FUNCTIONS: dict[str, tuple[int, object]] = {
    "sin": (1, sp.sin), "cos": (1, sp.cos), "tan": (1, sp.tan), "exp": (1, sp.exp),
    "log": (1, sp.log), "sqrt": (1, sp.sqrt), "abs": (1, sp.Abs), "cosh": (1, sp.cosh),
    "sinh": (1, sp.sinh), "tanh": (1, sp.tanh), "besseli": (2, sp.besseli),
}
#: Longest accepted density text, largest |numeric exponent| of ``**``.
MAX_TEXT = 2000
MAX_EXPONENT = 64
_MAX_BITS = 20_000          # largest exact number the parser lets ``**`` build
_MAX_DEPTH = 200            # deepest accepted expression tree
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")

#: Numeric trapezoid rule: first and largest grid, relative tolerance.
N_START = 64
N_MAX = 2**20
NUMERIC_RTOL = 1e-13

_IVE = sp.Function("ive")   # exponentially scaled I_nu, evaluated by scipy.special.ive


def harmonic_symbol(kind: str, m: int) -> sp.Symbol:
    """``a_m`` (kind 'a') or ``b_m`` (kind 'b'): the symbols of ``grainmech.derive.average`` for m <= 6."""
    if m in HARMONIC_SYMBOLS:
        return HARMONIC_SYMBOLS[m][0 if kind == "a" else 1]
    return sp.Symbol(f"{kind}{m}", real=True)


# ----------------------------------------------------------------------------------------------
# Density and Harmonics
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Harmonics:
    """Harmonics of xi in the convention of the module docstring.

    ``coeffs`` maps every ``a_m, b_m`` (m = 1..order; the symbols of
    ``grainmech.derive.average.HARMONIC_SYMBOLS``) to an exact sympy expression in the
    density's parameters (or a Float when ``method == "numeric"``).
    ``error_bound`` is 0.0 when exact, else the trapezoid estimate difference.
    """

    coeffs: dict[sp.Symbol, sp.Expr]
    A0: sp.Expr
    method: str
    error_bound: float
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Density:
    """A density of contact directions xi(t), eq. (17a).

    ``expr`` is a sympy expression in :data:`t` and ``params`` (the free real
    parameters, sorted by name); ``source`` is what the user wrote (or a
    description); ``kind`` is "isotropic", "fourier" or "expression".
    """

    expr: sp.Expr
    params: tuple[sp.Symbol, ...]
    source: str
    kind: str

    def __post_init__(self):
        if not isinstance(self.expr, sp.Expr):
            raise ValueError(f"Density.expr must be a sympy expression, got {type(self.expr).__name__}")
        if self.kind not in ("isotropic", "fourier", "expression"):
            raise ValueError(f"Density.kind must be isotropic, fourier or expression, got {self.kind!r}")
        free = tuple(sorted(self.expr.free_symbols - {t}, key=lambda s: s.name))
        if tuple(self.params) != free:
            raise ValueError(f"Density.params {self.params} differ from the free symbols {free} of xi")
        if self.expr.has(sp.I):
            raise ValueError(f"xi = {self.expr} is not real: it contains the imaginary unit")
        if self.expr.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
            raise ValueError(f"xi = {self.expr} is not finite (a division by zero?)")

    # -- harmonics ------------------------------------------------------------------------------

    def harmonics(self, order: int = 6) -> Harmonics:
        """Harmonics ``a_m, b_m`` (m = 1..order) and ``A0``: exact (a), (b) or numeric (c).

        Raises ValueError for a density with free parameters that is neither
        a trigonometric polynomial nor of von Mises type.
        """
        order = _check_order(order)
        exact = _exact_harmonics(self.expr, order)
        if exact is not None:
            A0, coeffs, notes = exact
            clash = sorted(p.name for p in self.params if p in coeffs)
            if clash:
                notes.append(f"parameter(s) {', '.join(clash)} have the names of harmonic symbols: substitute "
                             "these harmonics simultaneously (subs(..., simultaneous=True) or xreplace)")
            return Harmonics(coeffs=coeffs, A0=A0, method="exact", error_bound=0.0, notes=list(notes))
        if self.params:
            names = ", ".join(p.name for p in self.params)
            if _too_large(self.expr):
                raise ValueError(
                    f"xi = {self.source!r} has free parameters ({names}) and is too large to reduce exactly "
                    f"(more than {_MAX_WORK} term products or harmonics above {_MAX_DEGREE}); give the "
                    "parameters values and use harmonics_numeric(values)")
            raise ValueError(
                f"xi = {self.source!r} has free parameters ({names}) and is neither a trigonometric "
                "polynomial nor of von Mises type C*exp(B*cos(k*t + c)), so it has no exact harmonics; "
                "give the parameters values and use harmonics_numeric(values)")
        a, b, err = self.harmonics_numeric(order=order)
        coeffs = {}
        for m in range(1, order + 1):
            coeffs[harmonic_symbol("a", m)] = sp.Float(a[m])
            coeffs[harmonic_symbol("b", m)] = sp.Float(b[m])
        notes = [f"no closed form: trapezoid rule, |error| <= {err:.2e} (difference of the N and N/2 "
                 "point estimates)"]
        notes += _odd_notes(coeffs, order, tol=10 * err + 1e-14)
        return Harmonics(coeffs=coeffs, A0=sp.Float(a[0]), method="numeric", error_bound=err, notes=notes)

    def harmonics_numeric(self, values: dict[str, float] | None = None, order: int = 6,
                          n: int | None = None) -> tuple[np.ndarray, np.ndarray, float]:
        """Numbers ``a[m], b[m]`` for m = 0..order (``a[0] = A0``, ``b[0] = 0``) and an error bound.

        ``values`` gives every free parameter a number.  With ``n=None`` the
        exact harmonics are evaluated (error bound 0.0, rounding aside) when
        they exist, else the adaptive trapezoid rule is used; with ``n`` given
        the trapezoid rule on ``n`` points is used and the bound is its
        difference from the ``n/2`` point estimate.  Shapes ``[order + 1]``.
        """
        order = _check_order(order)
        vals = _check_values(self, values)
        if n is None:
            exact = _exact_harmonics(self.expr, order)
            if exact is not None:
                A0, coeffs, _ = exact
                a = np.zeros(order + 1)
                b = np.zeros(order + 1)
                a[0] = _evaluate(A0, vals)
                for m in range(1, order + 1):
                    a[m] = _evaluate(coeffs[harmonic_symbol("a", m)], vals)
                    b[m] = _evaluate(coeffs[harmonic_symbol("b", m)], vals)
                return a, b, 0.0
        f = self.numpy_function()
        return _trapezoid_harmonics(lambda tt: f(tt, **vals), order, n)

    def numpy_function(self):
        """A callable ``f(t_array, **params) -> xi`` (numpy, float array of t's shape).

        Bessel functions are evaluated as ``exp(|x|) ive(nu, x)`` with the
        exponentials combined first, so ``exp(kappa cos 2t)/I_0(kappa)`` does
        not overflow for large kappa.
        """
        return _numpy_function(self.expr, self.params)


def _check_order(order) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ValueError(f"harmonic order must be an integer >= 1, got {order!r}")
    return int(order)


def _check_values(d: Density, values) -> dict[str, float]:
    values = dict(values or {})
    names = {p.name for p in d.params}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(map(repr, unknown))} for xi = {d.source!r}; "
                         f"its parameters are {sorted(names) or 'none'}")
    missing = sorted(names - set(values))
    if missing:
        raise ValueError(f"missing value(s) for parameter(s) {', '.join(map(repr, missing))} of xi = {d.source!r}")
    out = {}
    for k, v in values.items():
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {k!r} must be a real number, got {v!r}") from None
        if not math.isfinite(x):
            raise ValueError(f"parameter {k!r} must be finite, got {v!r}")
        out[k] = x
    return out


# ----------------------------------------------------------------------------------------------
# Numeric evaluation (no overflow for Bessel ratios)
# ----------------------------------------------------------------------------------------------


def _scale_bessel(expr: sp.Expr) -> sp.Expr:
    """Replace ``besseli(nu, x)`` by ``exp(|x|) ive(nu, x)`` and combine the exponentials."""
    if not expr.has(sp.besseli):
        return expr
    scaled = expr.replace(lambda e: isinstance(e, sp.besseli),
                          lambda e: sp.exp(sp.Abs(e.args[1])) * _IVE(e.args[0], e.args[1]))
    return sp.powsimp(scaled, combine="exp")


_MODULES = ["numpy", {"ive": lambda nu, x: ive(nu, x), "besseli": scipy.special.iv}]  # ive: defined below


@lru_cache(maxsize=256)
def _numpy_function(expr: sp.Expr, params: tuple[sp.Symbol, ...]):
    names = tuple(p.name for p in params)
    fn = sp.lambdify((t, *params), _scale_bessel(expr), modules=_MODULES, dummify=True)

    def xi(t_array, **values):
        """xi(t) of eq. (17a) at the angles ``t_array`` (any shape) for the parameter values."""
        unknown = sorted(set(values) - set(names))
        missing = [nm for nm in names if nm not in values]
        if unknown or missing:
            raise ValueError(f"xi takes the parameters {list(names)}: missing {missing}, unknown {unknown}")
        tt = np.asarray(t_array, dtype=float)
        with np.errstate(all="ignore"):
            out = fn(tt, *(float(values[nm]) for nm in names))
        out = np.asarray(out)
        if np.iscomplexobj(out):
            if np.any(np.abs(out.imag) > 1e-12 * np.maximum(1.0, np.abs(out.real))):
                raise ValueError(f"xi = {expr} takes complex values for {values}")
            out = out.real
        return np.broadcast_to(out.astype(float), tt.shape).copy()

    return xi


@lru_cache(maxsize=1024)
def _lambdified_constant(expr: sp.Expr):
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    fn = sp.lambdify(syms, _scale_bessel(expr), modules=_MODULES, dummify=True)
    return fn, tuple(s.name for s in syms)


def _evaluate(expr: sp.Expr, values: dict[str, float]) -> float:
    """A t-free expression at the parameter values (Bessel functions scaled)."""
    fn, names = _lambdified_constant(sp.sympify(expr))
    with np.errstate(all="ignore"):
        out = complex(fn(*(values[nm] for nm in names)))
    if abs(out.imag) > 1e-12 * max(1.0, abs(out.real)) or not math.isfinite(out.real):
        raise ValueError(f"{expr} is not a finite real number for {values}")
    return out.real


def _trapezoid_once(f, N: int, order: int):
    tt = 2.0 * np.pi * np.arange(N) / N
    vals = np.asarray(f(tt), dtype=float)
    if not np.all(np.isfinite(vals)):
        i = int(np.flatnonzero(~np.isfinite(vals))[0])
        raise ValueError(f"xi is not finite at t = {tt[i]:.6g} (xi = {vals[i]})")

    def est(v):
        F = np.fft.rfft(v)[: order + 1]
        h = 2.0 * np.pi / len(v)
        a = 2.0 * h * F.real
        b = -2.0 * h * F.imag
        a[0] = h * F[0].real
        b[0] = 0.0
        return a, b

    a, b = est(vals)
    a2, b2 = est(vals[::2])
    err = float(max(np.max(np.abs(a - a2)), np.max(np.abs(b - b2))))
    return a, b, err


def _trapezoid_harmonics(f, order: int, n: int | None):
    """Trapezoid rule for ``A0, a_m, b_m``: fixed ``n`` or doubled from :data:`N_START`."""
    if n is not None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 4 * order + 4 or n % 2:
            raise ValueError(f"n must be an even integer >= {4 * order + 4} (got {n!r})")
        return _trapezoid_once(f, int(n), order)
    N = N_START
    while N < 4 * order + 4:
        N *= 2
    while True:
        a, b, err = _trapezoid_once(f, N, order)
        scale = max(1.0, float(np.max(np.abs(a))))
        if err <= NUMERIC_RTOL * scale or N >= N_MAX:
            return a, b, err
        N *= 2


#: From this argument on, :func:`ive` uses the large-argument expansion (scipy's ive is NaN from 2**30).
IVE_ASYMPTOTIC_FROM = 1e8


def ive(nu, x) -> np.ndarray:
    """``I_nu(x) exp(-|x|)`` for x >= 0: ``scipy.special.ive`` below ``IVE_ASYMPTOTIC_FROM``, above it the
    large-argument expansion ``(1 - (mu-1)/(8x) + (mu-1)(mu-9)/(2(8x)^2) - (mu-1)(mu-9)(mu-25)/(6(8x)^3))
    / sqrt(2 pi x)``, ``mu = 4 nu^2``, whose next term is below 1e-30 relative there (scipy 1.17 returns
    NaN from x = 2**30 on).  The generated modules carry the same function (``derive/templates``)."""
    x = np.asarray(x, dtype=float)
    nu = np.asarray(nu, dtype=float)
    big = x >= IVE_ASYMPTOTIC_FROM
    out = scipy.special.ive(nu, np.where(big, 1.0, x))
    if np.any(big):
        xb = np.where(big, x, 1.0)
        mu = 4.0 * nu**2
        z = 8.0 * xb
        series = (1.0 - (mu - 1.0) / z + (mu - 1.0) * (mu - 9.0) / (2.0 * z**2)
                  - (mu - 1.0) * (mu - 9.0) * (mu - 25.0) / (6.0 * z**3))
        out = np.where(big, series / np.sqrt(2.0 * np.pi * xb), out)
    return out


def von_mises_harmonics(kappa, t0, m: int = 2, order: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Exact harmonics of the von Mises density ``exp(kappa cos(m(t - t0)))/(2 pi I_0(kappa))``.

    ``a_j = 2 cos(j t0) I_{j/m}(kappa)/I_0(kappa)``, ``b_j = 2 sin(j t0) I_{j/m}(kappa)/I_0(kappa)``
    when ``m`` divides ``j``, else 0 (``a[..., 0] = A0 = 1``).  The Bessel ratios
    are ``ive(j/m, kappa)/ive(0, kappa)`` (:func:`ive`): no overflow, no NaN for any finite kappa >= 0.
    ``kappa`` and ``t0`` broadcast together to shape ``S``; returns ``a, b`` of
    shape ``S + (order + 1,)``.
    """
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise ValueError(f"m must be an integer >= 1, got {m!r}")
    order = _check_order(order)
    kappa, t0 = np.broadcast_arrays(np.asarray(kappa, dtype=float), np.asarray(t0, dtype=float))
    if np.any(kappa < 0) or not np.all(np.isfinite(kappa)):
        raise ValueError("von Mises concentration kappa must be finite and >= 0")
    j = np.arange(order + 1)
    # Bessel ratios once per distinct kappa (a batch of orientations usually shares one kappa)
    uk, inv = np.unique(kappa, return_inverse=True)
    r = np.where(j % m == 0, ive(j // m, uk[:, None]) / ive(0, uk[:, None]), 0.0)
    ratio = r[inv.reshape(kappa.shape)]
    a = 2.0 * ratio * np.cos(j * t0[..., None])
    b = 2.0 * ratio * np.sin(j * t0[..., None])
    a[..., 0] = 1.0
    b[..., 0] = 0.0
    return a, b


# ----------------------------------------------------------------------------------------------
# Exact reduction: Laurent polynomials in z = exp(i t), times at most one von Mises factor
# ----------------------------------------------------------------------------------------------


class _NotReducible(Exception):
    pass


class _TooLarge(_NotReducible):
    """Reducible in principle, but beyond the size budget of the exact reduction."""


def _nterms(c: sp.Expr) -> int:
    return len(sp.Add.make_args(c))


_MAX_DEGREE = 4096
_MAX_WORK = 30_000     # term products allowed in one reduction (bounds its time)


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
        if self.work > _MAX_WORK:
            raise _TooLarge
        out: dict[int, sp.Expr] = {}
        for k1, c1 in P.items():
            for k2, c2 in Q.items():
                k = k1 + k2
                if abs(k) > _MAX_DEGREE:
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


def _series(expr: sp.Expr):
    try:
        return _Reducer().series(expr)
    except _NotReducible:
        return None


@lru_cache(maxsize=256)
def _too_large(expr: sp.Expr) -> bool:
    try:
        _Reducer().series(expr)
    except _TooLarge:
        return True
    except _NotReducible:
        return False
    return False


def _z_coefficient(series, j: int) -> sp.Expr:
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


def _real(x: sp.Expr) -> sp.Expr:
    x = sp.expand(x, trig=False)
    re_part, im_part = x.coeff(sp.I, 0), x.coeff(sp.I, 1)
    if sp.expand(im_part) != 0 and sp.simplify(im_part) != 0:
        raise ValueError(f"internal error: harmonic with imaginary part {im_part}")
    return _tidy(re_part)


def _tidy(x: sp.Expr) -> sp.Expr:
    x = sp.expand(x, trig=False)
    if x.has(sp.sin, sp.cos) and sp.count_ops(x) < 60:
        x = sp.trigsimp(x)
    return sp.factor_terms(x)


@lru_cache(maxsize=256)
def _exact_harmonics_cached(expr: sp.Expr, order: int):
    series = _series(expr)
    if series is None:
        return None
    coeffs = {}
    two_pi = 2 * sp.pi
    for m in range(1, order + 1):
        cp, cm = _z_coefficient(series, m), _z_coefficient(series, -m)
        coeffs[harmonic_symbol("a", m)] = _real(two_pi * (cp + cm))
        coeffs[harmonic_symbol("b", m)] = _real(two_pi * sp.I * (cp - cm))
    A0 = _real(two_pi * _z_coefficient(series, 0))
    notes = _odd_notes(coeffs, order)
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


def _exact_harmonics(expr: sp.Expr, order: int):
    """``(A0, coeffs, notes)`` exactly, or None when xi is not reducible by (a) or (b)."""
    out = _exact_harmonics_cached(expr, order)
    if out is None:
        return None
    A0, coeffs, notes = out
    return A0, dict(coeffs), list(notes)


def _odd_notes(coeffs, order, tol: float | None = None) -> list[str]:
    def nonzero(v):
        return abs(float(v)) > tol if tol is not None else v != 0
    odd = [str(harmonic_symbol(kd, m)) for m in range(1, order + 1, 2) for kd in "ab"
           if nonzero(coeffs[harmonic_symbol(kd, m)])]
    if odd:
        return [f"odd harmonics {', '.join(odd)} are present in xi; they do not contribute to (29)-(31)"]
    return []


# ----------------------------------------------------------------------------------------------
# Constructors
# ----------------------------------------------------------------------------------------------


def _make(expr: sp.Expr, source: str, kind: str) -> Density:
    params = tuple(sorted(expr.free_symbols - {t}, key=lambda s: s.name))
    return Density(expr=expr, params=params, source=source, kind=kind)


def isotropic() -> Density:
    """The isotropic density ``xi = 1/(2 pi)`` (eq. 17a)."""
    return _make(1 / (2 * sp.pi), "isotropic", "isotropic")


_FOURIER_KEY = re.compile(r"([ab])([1-9][0-9]*)\Z")


def fourier(coeffs: dict[str, float]) -> Density:
    """``xi = (1/2pi)[1 + sum_m a_m cos mt + b_m sin mt]`` from keys "a2", "b2", "a4", ... (any m >= 1).

    Odd m are accepted (they do not contribute to (29)-(31); see the harmonics
    notes).  Values are read as the exact decimals they print as.
    """
    body = sp.Integer(1)
    for key in sorted(coeffs):
        mt = _FOURIER_KEY.match(str(key))
        if not mt:
            raise ValueError(f"unknown Fourier coefficient {key!r}: expected a1, b1, a2, b2, ... "
                             "(a_m cos mt, b_m sin mt)")
        try:
            v = float(coeffs[key])
        except (TypeError, ValueError):
            raise ValueError(f"Fourier coefficient {key!r} must be a real number, got {coeffs[key]!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"Fourier coefficient {key!r} must be finite, got {v}")
        m = int(mt.group(2))
        body += sp.Rational(repr(v)) * (sp.cos(m * t) if mt.group(1) == "a" else sp.sin(m * t))
    src = "fourier(" + ", ".join(f"{k}={float(coeffs[k])!r}" for k in sorted(coeffs)) + ")"
    return _make(body / (2 * sp.pi), src, "fourier")


# ----------------------------------------------------------------------------------------------
# Safe parser
# ----------------------------------------------------------------------------------------------


class _Parser:
    def __init__(self, text: str, shift: int = 0):
        self.text = text
        self.shift = shift          # characters added in front of the user's text
        self.line_starts = [0]
        for i, ch in enumerate(text):
            if ch == "\n":
                self.line_starts.append(i + 1)

    def column(self, lineno: int, col: int) -> int:
        """1-based column in the whole text (the text is ASCII, so byte offsets are characters)."""
        return self.line_starts[lineno - 1] + col + 1 - self.shift

    def fail(self, what: str, token: str, node=None, col: int | None = None):
        if col is None:
            col = self.column(node.lineno, node.col_offset)
        raise ValueError(f"{what} {token!r} at column {col} in xi expression")

    def segment(self, node) -> str:
        seg = ast.get_source_segment(self.text, node) or type(node).__name__
        return seg if len(seg) <= 40 else seg[:37] + "..."

    def convert(self, node, depth: int = 0) -> sp.Expr:
        if depth > _MAX_DEPTH:
            self.fail(f"expression too deep: more than {_MAX_DEPTH} operations nested or chained (a sum of more "
                      f"than {_MAX_DEPTH} terms is a chain that deep) near", self.segment(node), node)
        d = depth + 1
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                kind = "string literal" if isinstance(v, (str, bytes)) else "constant"
                self.fail(f"unsupported {kind}", self.segment(node), node)
            if isinstance(v, float):
                if not math.isfinite(v):
                    self.fail("number out of range", self.segment(node), node)
                return sp.Rational(repr(v))
            return sp.Integer(v)
        if isinstance(node, ast.Name):
            name = node.id
            if name in FUNCTIONS:
                self.fail("function name used as a variable:", name, node)
            if name.startswith("_") or not _NAME.match(name):
                self.fail("unsupported name", name, node)
            if name == "t":
                return t
            if name == "pi":
                return sp.pi
            return sp.Symbol(name, real=True)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self.convert(node.operand, d)
            if isinstance(node.op, ast.UAdd):
                return self.convert(node.operand, d)
            tok = {ast.Not: "not", ast.Invert: "~"}.get(type(node.op), type(node.op).__name__)
            self.fail("unsupported operator", tok, node)
        if isinstance(node, ast.BinOp):
            ops = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
            if type(node.op) not in ops:
                tok = {ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitXor: "^", ast.BitOr: "|",
                       ast.BitAnd: "&", ast.LShift: "<<", ast.RShift: ">>"}.get(type(node.op), type(node.op).__name__)
                self.fail("unsupported operator", tok, col=self._op_column(node, tok))
            left = self.convert(node.left, d)
            right = self.convert(node.right, d)
            if isinstance(node.op, ast.Add):
                return left + right
            if isinstance(node.op, ast.Sub):
                return left - right
            if isinstance(node.op, ast.Mult):
                return left * right
            if isinstance(node.op, ast.Div):
                if right == 0:
                    self.fail("division by zero:", self.segment(node), node)
                return left / right
            return self._pow(node, left, right)
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                self.convert(node.func, d)   # reports the first unsupported piece (attribute, call...)
                self.fail("unsupported call of", self.segment(node.func), node)
            name = node.func.id
            if name not in FUNCTIONS:
                self.fail("unsupported function", name, node.func)
            if node.keywords:
                kw = node.keywords[0]
                self.fail("unsupported keyword argument", f"{kw.arg}=" if kw.arg else "**", kw)
            for a in node.args:
                if isinstance(a, ast.Starred):
                    self.fail("unsupported starred argument", self.segment(a), a)
            arity, fn = FUNCTIONS[name]
            if len(node.args) != arity:
                self.fail(f"function takes {arity} argument(s), got {len(node.args)}:", name, node.func)
            args = [self.convert(a, d) for a in node.args]
            return fn(*args)
        if isinstance(node, ast.Attribute):
            self.convert(node.value, d)
            self.fail("unsupported attribute access", "." + node.attr,
                      col=self.column(node.end_lineno, node.end_col_offset) - len(node.attr) - 1)
        if isinstance(node, ast.Subscript):
            self.convert(node.value, d)
            self.fail("unsupported subscript", self.segment(node), col=self.column(
                node.value.end_lineno, node.value.end_col_offset))
        if isinstance(node, ast.Lambda):
            self.fail("unsupported lambda", "lambda", node)
        if isinstance(node, ast.IfExp):
            self.fail("unsupported conditional expression", "if", col=self._keyword_column(node.body, "if"))
        if isinstance(node, ast.Compare):
            tok = self._compare_token(node)
            self.fail("unsupported comparison", tok, col=self._keyword_column(node.left, tok))
        if isinstance(node, ast.BoolOp):
            tok = "and" if isinstance(node.op, ast.And) else "or"
            self.fail("unsupported boolean operator", tok, col=self._keyword_column(node.values[0], tok))
        if isinstance(node, ast.NamedExpr):
            self.fail("unsupported assignment", ":=", col=self._keyword_column(node.target, ":="))
        self.fail(f"unsupported syntax ({type(node).__name__})", self.segment(node), node)

    def _keyword_column(self, before, tok: str) -> int:
        start = self.column(before.end_lineno, before.end_col_offset) - 1 + self.shift
        i = self.text.find(tok, start)
        return (i if i >= 0 else start) + 1 - self.shift

    def _op_column(self, node, tok: str) -> int:
        return self._keyword_column(node.left, tok)

    @staticmethod
    def _compare_token(node) -> str:
        names = {ast.Eq: "==", ast.NotEq: "!=", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=",
                 ast.Is: "is", ast.IsNot: "is not", ast.In: "in", ast.NotIn: "not in"}
        return names.get(type(node.ops[0]), type(node.ops[0]).__name__)

    def _pow(self, node, base: sp.Expr, ex: sp.Expr) -> sp.Expr:
        if ex.is_Number:
            if abs(ex) > MAX_EXPONENT:
                self.fail(f"exponent too large (|exponent| > {MAX_EXPONENT}):", self.segment(node.right), node.right)
            if base.is_Rational and ex.is_Integer:
                bits = abs(int(ex)) * max(int(base.p).bit_length(), int(base.q).bit_length())
                if bits > _MAX_BITS:
                    self.fail("number too large:", self.segment(node), node)
            if base == 0 and ex.is_negative:
                self.fail("division by zero:", self.segment(node), node)
        return base ** ex


def parse_density(text: str) -> Density:
    """Parse user text into a :class:`Density`, safely (see the module docstring).

    Raises ValueError naming the offending token and its 1-based column, e.g.
    ``unsupported function 'system' at column 5 in xi expression``.
    """
    if not isinstance(text, str):
        raise ValueError(f"xi expression must be a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT:
        raise ValueError(f"xi expression is {len(text)} characters long; at most {MAX_TEXT} are accepted")
    for i, ch in enumerate(text):
        if not (ch.isascii() and (ch.isprintable() or ch in "\n\t")):
            raise ValueError(f"unsupported character {ch!r} at column {i + 1} in xi expression")
    if not text.strip():
        raise ValueError("empty xi expression")
    # Wrapped in parentheses so that leading blanks and line breaks parse; columns are
    # reported in the user's text (1-based, counted over the whole text).
    wrapped = "(" + text + ")"
    try:
        tree = ast.parse(wrapped, mode="eval")
    except SyntaxError as exc:
        parser = _Parser(wrapped)
        col = parser.column(exc.lineno or 1, max((exc.offset or 1) - 1, 0)) - 1
        col = min(max(col, 1), len(text))
        raise ValueError(f"syntax error in xi expression at column {col} "
                         f"(near {text[col - 1:col + 9]!r}): {exc.msg}") from None
    except (ValueError, RecursionError, MemoryError) as exc:
        raise ValueError(f"cannot parse xi expression: {exc}") from None
    try:
        expr = _Parser(wrapped, shift=1).convert(tree.body)
    except RecursionError:
        raise ValueError(f"xi expression too deep: more than {_MAX_DEPTH} operations nested or chained") from None
    if expr.has(sp.I):
        raise ValueError(f"xi = {text!r} is not real: it evaluates to {expr}, which contains the imaginary unit")
    if expr.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise ValueError(f"xi = {text!r} is not finite: it evaluates to {expr}")
    return _make(expr, text, "expression")


# ----------------------------------------------------------------------------------------------
# Validation: normalisation and non-negativity (eq. 17a)
# ----------------------------------------------------------------------------------------------


def _A0(d: Density, values: dict | None) -> tuple[sp.Expr, float, bool]:
    """``(int xi dt, error bound, exact)``: exact sympy value (may contain parameters when
    ``values`` is None) where xi reduces, else the trapezoid value at ``values``."""
    exact = _exact_harmonics(d.expr, 1)
    if exact is not None:
        A0 = exact[0]
        if A0.free_symbols and values is not None:
            return sp.Float(_evaluate(A0, _check_values(d, values))), 0.0, True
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
    A0, _, exact = _A0(d, None) if _exact_harmonics(d.expr, 1) is not None else _A0(d, values)
    if exact:
        if A0 == 0 or (A0.is_number and not A0 > 0):
            raise ValueError(f"cannot normalise xi = {d.source!r}: int xi dt = {A0}")
        return _make(d.expr / A0, f"normalized({d.source})", d.kind)
    val = float(A0)
    if not math.isfinite(val) or val <= 0:
        raise ValueError(f"cannot normalise xi = {d.source!r}: int xi dt = {val}")
    vals = _check_values(d, values)
    expr = d.expr.subs({p: sp.Float(vals[p.name]) for p in d.params})
    return _make(expr / sp.Float(val), f"normalized({d.source}; {vals})", d.kind)


def _pretty(cond) -> str:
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
    series = _series(e)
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
        return _decide(sp.Ge(_real(2 * sp.pi * _z_coefficient(series, 0)), 0))
    if len(keys - {0}) != 1:
        return None
    m, = keys - {0}
    cp, cm = _z_coefficient(series, m), _z_coefficient(series, -m)
    a, b = _real(2 * sp.pi * (cp + cm)), _real(2 * sp.pi * sp.I * (cp - cm))
    A0 = _real(2 * sp.pi * _z_coefficient(series, 0))
    R2 = sp.trigsimp(sp.expand(a**2 + b**2))
    q = sp.factor(sp.simplify(A0**2 - R2))
    return _decide(sp.And(sp.Ge(A0, 0), sp.Ge(q, 0)))


def _lowest_value(f, tt: np.ndarray, x: np.ndarray, vals: dict, n_minima: int = 8) -> tuple[float, float]:
    """Lowest value of a periodic ``f`` sampled as ``x = f(tt)``: the lowest sampled local minima are
    refined by nested grids (each pass shrinks the bracket 32-fold, 6 passes: ~1e-9 of the spacing),
    because a narrow dip may fall between samples.  numpy only: scipy.optimize would import
    scipy.sparse.linalg, which closed-form-only scenes must never load."""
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
        raise ValueError(f"xi = {d.source!r} is >= 0 only where {_pretty(cond)}; give parameter values "
                         "(values={...}) to check a particular choice")
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 16:
        raise ValueError(f"n_samples must be an integer >= 16, got {n_samples!r}")
    vals = _check_values(d, values)
    f = d.numpy_function()
    tt = 2.0 * np.pi * np.arange(n_samples) / n_samples
    x = f(tt, **vals)
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ValueError(f"xi = {d.source!r} is not finite at t = {tt[bad[0]]:.6f} rad: xi = {x[bad[0]]}")
    scale = max(1.0, float(np.max(np.abs(x))))
    tol = 1e-12 * scale
    best_t, best_x = _lowest_value(f, tt, x, vals)
    if best_x < -tol:
        raise ValueError(f"xi = {d.source!r} is negative at t = {best_t:.6f} rad ({np.degrees(best_t):.3f} deg): "
                         f"xi = {best_x:.6g}; a density of contact directions must be >= 0 (eq. 17a)")
    return None
