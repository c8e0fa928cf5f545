"""The density ``xi(t)`` of eq. (17a) as a sympy expression, its harmonics, and the numpy
evaluation of xi (Bessel functions scaled so that large concentrations never overflow).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.special
import sympy as sp

from grainmech.derive.density.reduce import MAX_DEGREE, MAX_WORK, exact_harmonics, odd_notes, too_large
from grainmech.derive.density.symbols import IVE, harmonic_symbol, t
from grainmech.derive.numerics import check_number, check_order, trapezoid_harmonics, ive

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
        order = check_order(order)
        exact = exact_harmonics(self.expr, order)
        if exact is not None:
            A0, coeffs, notes = exact
            clash = sorted(p.name for p in self.params if p in coeffs)
            if clash:
                notes.append(f"parameter(s) {', '.join(clash)} have the names of harmonic symbols: substitute "
                             "these harmonics simultaneously (subs(..., simultaneous=True) or xreplace)")
            return Harmonics(coeffs=coeffs, A0=A0, method="exact", error_bound=0.0, notes=list(notes))
        if self.params:
            names = ", ".join(p.name for p in self.params)
            if too_large(self.expr):
                raise ValueError(
                    f"xi = {self.source!r} has free parameters ({names}) and is too large to reduce exactly "
                    f"(more than {MAX_WORK} term products or harmonics above {MAX_DEGREE}); give the "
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
        notes += odd_notes(coeffs, order, tol=10 * err + 1e-14)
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
        order = check_order(order)
        vals = check_values(self, values)
        if n is None:
            exact = exact_harmonics(self.expr, order)
            if exact is not None:
                A0, coeffs, _ = exact
                a = np.zeros(order + 1)
                b = np.zeros(order + 1)
                a[0] = evaluate(A0, vals)
                for m in range(1, order + 1):
                    a[m] = evaluate(coeffs[harmonic_symbol("a", m)], vals)
                    b[m] = evaluate(coeffs[harmonic_symbol("b", m)], vals)
                return a, b, 0.0
        f = self.numpy_function()
        return trapezoid_harmonics(lambda tt: f(tt, **vals), order, n)

    def numpy_function(self):
        """A callable ``f(t_array, **params) -> xi`` (numpy, float array of t's shape).

        Bessel functions are evaluated as ``exp(|x|) ive(nu, x)`` with the
        exponentials combined first, so ``exp(kappa cos 2t)/I_0(kappa)`` does
        not overflow for large kappa.
        """
        return _numpy_function(self.expr, self.params)


def check_values(d: Density, values) -> dict[str, float]:
    values = dict(values or {})
    names = {p.name for p in d.params}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(map(repr, unknown))} for xi = {d.source!r}; "
                         f"its parameters are {sorted(names) or 'none'}")
    missing = sorted(names - set(values))
    if missing:
        raise ValueError(f"missing value(s) for parameter(s) {', '.join(map(repr, missing))} of xi = {d.source!r}")
    return {k: check_number(v, f"parameter {k!r}") for k, v in values.items()}


# ----------------------------------------------------------------------------------------------
# Numeric evaluation (no overflow for Bessel ratios)
# ----------------------------------------------------------------------------------------------


def _scale_bessel(expr: sp.Expr) -> sp.Expr:
    """Replace ``besseli(nu, x)`` by ``exp(|x|) ive(nu, x)`` and combine the exponentials."""
    if not expr.has(sp.besseli):
        return expr
    scaled = expr.replace(lambda e: isinstance(e, sp.besseli),
                          lambda e: sp.exp(sp.Abs(e.args[1])) * IVE(e.args[0], e.args[1]))
    return sp.powsimp(scaled, combine="exp")


_MODULES = ["numpy", {"_ive": lambda nu, x: ive(nu, x), "besseli": scipy.special.iv}]  # IVE's name, symbols.py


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


def evaluate(expr: sp.Expr, values: dict[str, float]) -> float:
    """A t-free expression at the parameter values (Bessel functions scaled)."""
    fn, names = _lambdified_constant(sp.sympify(expr))
    # numpy scalars, not Python floats: 1/e at e = 0 is then inf (refused below), not a ZeroDivisionError
    with np.errstate(all="ignore"):
        out = complex(fn(*(np.float64(values[nm]) for nm in names)))
    if abs(out.imag) > 1e-12 * max(1.0, abs(out.real)) or not math.isfinite(out.real):
        raise ValueError(f"{expr} is not a finite real number for {values}")
    return out.real


# ----------------------------------------------------------------------------------------------
# Constructors
# ----------------------------------------------------------------------------------------------


def make(expr: sp.Expr, source: str, kind: str) -> Density:
    params = tuple(sorted(expr.free_symbols - {t}, key=lambda s: s.name))
    return Density(expr=expr, params=params, source=source, kind=kind)


def isotropic() -> Density:
    """The isotropic density ``xi = 1/(2 pi)`` (eq. 17a)."""
    return make(1 / (2 * sp.pi), "isotropic", "isotropic")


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
    return make(body / (2 * sp.pi), src, "fourier")
