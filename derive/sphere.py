"""Densities of contact directions on the sphere, eq. (17b), and exact averages over it.

Geometry (eq. 17b): ``theta`` is the polar angle from the vertical axis 3, ``phi`` the
azimuth, ``n = (sin theta cos phi, sin theta sin phi, cos theta)``, ``dOmega = sin theta
dtheta dphi``.  A density ``xi >= 0`` has ``int xi dOmega = 1``; isotropic: ``1/(4 pi)``.

Real spherical harmonics, 4pi-normalised (geodesy's "fully normalised"; no Condon-Shortley
phase)::

    Y_lm = N_lm P_l^|m|(cos theta) * (cos m phi  for m > 0;  1 for m = 0;  sin |m| phi for m < 0)
    N_lm = sqrt((2 - delta_m0) (2 l + 1) (l - |m|)! / (l + |m|)!),   P_l^m = (1 - x^2)^(m/2) d^m P_l/dx^m

so that ``(1/4pi) int Y_lm Y_l'm' dOmega = delta_ll' delta_mm'``, and a density is

    xi(n) = (1/4pi) [1 + sum_{l >= 1} sum_{m=-l..l} a_lm Y_lm(n)],   a_lm = int xi Y_lm dOmega.

(The analogue of the 2-D ``a_m = 2 int xi cos m t dt``: there ``<cos^2> = 1/2``, here
``<Y_lm^2> = 1``.)  ``Y_lm`` is a polynomial in ``n``:
``sin^m theta cos m phi = Re (n1 + i n2)^m``, ``sin^m theta sin m phi = Im (n1 + i n2)^m``.

Why degree 6 and only even degrees.  The integrands of eqs. (29)-(31) are polynomials in
``n`` of degree 4 (``K n n``), 6 (``K n n n n``) and 2 or 4 (``A^u``), each of even degree.  On
the sphere a homogeneous polynomial of degree ``d`` is a sum of harmonics of degrees ``d, d-2,
..., 0`` (``|n| = 1``); by orthogonality only ``a_lm`` with even ``l <= 6`` survive: 5 + 9 + 13
= 27 coefficients decide eqs. (29)-(31) exactly for every density.  Odd ones are accepted,
noted and dropped.

Exact averages, no quadrature and no ``sympy.integrate``.  Every average is a linear
functional on monomials ``n1^a n2^b n3^c``, whose uniform average has the closed form
(e.g. Folland, "How to integrate a polynomial over a sphere", Amer. Math. Monthly 108, 2001)

    (1/4pi) int n1^a n2^b n3^c dOmega = (a-1)!! (b-1)!! (c-1)!! / (a+b+c+1)!!   (a, b, c even; else 0).

A user's density in ``theta, phi`` is reduced to a polynomial in ``cos theta, sin theta,
cos phi, sin phi`` and integrated term by term with
``int_0^pi cos^p sin^q dtheta = B((p+1)/2, (q+1)/2)`` (p even, else 0) and
``int_0^2pi cos^a sin^b dphi = 2 pi (a-1)!!(b-1)!!/(a+b)!!`` (a, b even, else 0).

Sources of a density: :func:`isotropic`, :func:`from_harmonics` (coefficients up to degree 6),
:func:`fabric_tensor` / :func:`axisymmetric_fabric` (the second-order fabric form), and
:func:`parse_density` (user text through the safe parser of ``grainmech.derive.density``, reduced
exactly in ``grainmech.derive.sphere_text``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp

from grainmech.derive.numerics import check_number

#: Components of the contact normal n (eq. 17b); averages are linear functionals on their monomials.
n1, n2, n3 = sp.symbols("n1 n2 n3", real=True)
N_VEC = (n1, n2, n3)
#: Angles of eq. (17b) as the user writes them.
theta, phi = sp.Symbol("theta", real=True), sp.Symbol("phi", real=True)

#: Highest degree eqs. (29)-(31) see; the even degrees they see.
MAX_DEGREE = 6
EVEN_DEGREES = (2, 4, 6)


def coefficient_name(l: int, m: int) -> str:
    """Name of ``a_lm``: ``a2_m2`` for (2, -2), ``a4_0``, ``a6_3`` (m < 0 written ``m|m|``)."""
    return f"a{l}_m{-m}" if m < 0 else f"a{l}_{m}"


#: (l, m) of the 27 coefficients that enter eqs. (29)-(31), in signature order.
LM: tuple[tuple[int, int], ...] = tuple((l, m) for l in EVEN_DEGREES for m in range(-l, l + 1))
#: Their symbols, in the same order.
COEFF_SYMBOLS: tuple[sp.Symbol, ...] = tuple(sp.Symbol(coefficient_name(l, m), real=True) for l, m in LM)
COEFF_NAMES: tuple[str, ...] = tuple(str(s) for s in COEFF_SYMBOLS)


def double_factorial(n: int) -> int:
    return 1 if n <= 0 else n * double_factorial(n - 2)


@lru_cache(maxsize=None)
def moment(a: int, b: int, c: int) -> sp.Rational:
    """Uniform average ``(1/4pi) int n1^a n2^b n3^c dOmega`` = (a-1)!!(b-1)!!(c-1)!!/(a+b+c+1)!! (even a, b, c)."""
    if a % 2 or b % 2 or c % 2:
        return sp.Integer(0)
    return sp.Rational(double_factorial(a - 1) * double_factorial(b - 1) * double_factorial(c - 1), double_factorial(a + b + c + 1))


@lru_cache(maxsize=None)
def Y_norm(l: int, m: int) -> sp.Expr:
    """``N_lm = sqrt((2 - delta_m0) (2l + 1) (l - |m|)! / (l + |m|)!)``."""
    am = abs(m)
    return sp.sqrt(sp.Rational((2 - (m == 0)) * (2 * l + 1) * math.factorial(l - am), math.factorial(l + am)))


@lru_cache(maxsize=None, typed=True)   # typed: a cached Y_rational(2, 0) must not answer Y_rational(2.0, 0)
def Y_rational(l: int, m: int) -> tuple[tuple[tuple[int, int, int], sp.Rational], ...]:
    """``Y_lm / N_lm`` as the terms ``((a, b, c), rational)`` of a polynomial in (n1, n2, n3)."""
    if not (isinstance(l, int) and isinstance(m, int) and l >= 0 and abs(m) <= l):
        raise ValueError(f"spherical harmonic degree/order must satisfy 0 <= |m| <= l, got l={l!r}, m={m!r}")
    x = sp.Symbol("x")
    am = abs(m)
    dP = sp.diff(sp.legendre(l, x), x, am).subs(x, n3)
    z = sp.expand((n1 + sp.I * n2) ** am)
    azim = sp.re(z) if m >= 0 else sp.im(z)
    return tuple(sp.Poly(sp.expand(dP * azim), n1, n2, n3, domain="QQ").terms())


def Y_poly(l: int, m: int) -> sp.Poly:
    """The real 4pi-normalised spherical harmonic ``Y_lm`` as an exact polynomial in (n1, n2, n3)."""
    terms = Y_rational(l, m)
    return sp.Poly(sum((Y_norm(l, m) * k * n1**e[0] * n2**e[1] * n3**e[2] for e, k in terms), sp.Integer(0)),
                   n1, n2, n3)


@lru_cache(maxsize=None)
def harmonic_moment(a: int, b: int, c: int, l: int, m: int) -> sp.Expr:
    """``(1/4pi) int n1^a n2^b n3^c Y_lm dOmega`` exactly (monomial moments of the polynomial Y_lm)."""
    return Y_norm(l, m) * sum((k * moment(a + e[0], b + e[1], c + e[2]) for e, k in Y_rational(l, m)),
                              sp.Integer(0))


@lru_cache(maxsize=None)
def monomial_average(a: int, b: int, c: int, degrees: tuple[int, ...] = EVEN_DEGREES) -> sp.Expr:
    """``<n1^a n2^b n3^c>_xi = int n^alpha xi dOmega`` as a linear form in the ``a_lm`` of ``degrees``.

    Only degrees ``l <= a+b+c`` of its parity contribute (orthogonality); ``degrees=()`` is the
    isotropic density."""
    out = moment(a, b, c)
    d = a + b + c
    for (l, m), sym in zip(LM, COEFF_SYMBOLS):
        if l in degrees and l <= d and (d - l) % 2 == 0:
            out += sym * harmonic_moment(a, b, c, l, m)
    return out


def average(f: sp.Expr, degrees: tuple[int, ...] = EVEN_DEGREES) -> sp.Expr:
    """``<f>_xi`` for ``f`` a polynomial in (n1, n2, n3) with any symbolic coefficients."""
    f = sp.expand(f)
    if f == 0:
        return sp.Integer(0)
    poly = sp.Poly(f, *N_VEC)
    return sp.expand(sum((k * monomial_average(*e, degrees) for e, k in poly.terms()), sp.Integer(0)))


# --------------------------------------------------------------------------- densities


@dataclass(frozen=True)
class SphereDensity:
    """A density of contact directions on the sphere (eq. 17b) by its harmonic coefficients.

    ``coeffs`` maps ``(l, m)`` (l = 1..6) to ``a_lm`` (exact sympy expressions, possibly in the
    free ``params``); coefficients not listed are 0.  ``coeffs_used`` are the 27 even ones that
    enter eqs. (29)-(31), keyed by the symbols :data:`COEFF_SYMBOLS`.  ``expr`` is xi in
    ``theta, phi`` when the density came from an expression (else None).
    """

    coeffs: dict
    source: str
    kind: str
    params: tuple[str, ...] = ()
    expr: sp.Expr | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    def coeffs_used(self) -> dict[sp.Symbol, sp.Expr]:
        return {sym: sp.sympify(self.coeffs.get(lm, 0)) for lm, sym in zip(LM, COEFF_SYMBOLS)}

    def values(self, **params) -> np.ndarray:
        """The 27 used coefficients as floats, [27] in the order of :data:`LM` (parameters by keyword)."""
        names = set(self.params)
        if set(params) != names:
            raise ValueError(f"density {self.source!r} needs values for exactly {sorted(names)}, got {sorted(params)}")
        subs = {sp.Symbol(k, real=True): sp.Float(float(v), 30) for k, v in params.items()}
        out = np.array([float(sp.N(sp.sympify(e).xreplace(subs), 30)) for e in self.coeffs_used().values()])
        if not np.all(np.isfinite(out)):
            raise ValueError(f"density {self.source!r}: non-finite harmonic coefficients at {params}")
        return out

    def coefficients(self, **params) -> dict[str, float]:
        """``{name: a_lm}`` of the 27 used coefficients, the keyword arguments of ``generated/harmonics_3d.py``."""
        return dict(zip(COEFF_NAMES, map(float, self.values(**params))))

    def evaluate(self, n: np.ndarray, **params) -> np.ndarray:
        """xi at unit vectors ``n`` [..., 3] from all its coefficients (odd ones too), [...]."""
        n = np.asarray(n, dtype=float)
        subs = {sp.Symbol(k, real=True): float(v) for k, v in params.items()}
        out = np.ones(n.shape[:-1])
        for (l, m), a in self.coeffs.items():
            a = float(sp.N(sp.sympify(a).xreplace(subs)))
            if a:
                out = out + a * _eval_poly(Y_poly(l, m), n)
        return out / (4 * np.pi)


def _eval_poly(p: sp.Poly, n: np.ndarray) -> np.ndarray:
    out = np.zeros(n.shape[:-1])
    for (a, b, c), k in p.terms():
        out = out + float(k) * n[..., 0] ** a * n[..., 1] ** b * n[..., 2] ** c
    return out


def check_grid(n_theta: int = 96, n_phi: int = 192) -> np.ndarray:
    th = (np.arange(n_theta) + 0.5) * np.pi / n_theta
    ph = np.arange(n_phi) * 2 * np.pi / n_phi
    T, P = np.meshgrid(th, ph, indexing="ij")
    grid = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
    poles = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    return np.concatenate([grid, poles])


def check_nonnegative(d: SphereDensity, **params) -> None:
    """Eq. (17b) requires xi >= 0: checked at 96 x 192 (theta, phi) points and the poles.

    A sampled check, not a proof (a dip narrower than the grid spacing, about 2 degrees, could
    pass); raises ValueError naming the lowest value found and where."""
    grid = check_grid()
    xi = d.evaluate(grid, **params)
    k = int(np.argmin(xi))
    if xi[k] < -1e-12:
        nn = grid[k]
        th, ph = math.acos(max(-1.0, min(1.0, nn[2]))), math.atan2(nn[1], nn[0]) % (2 * math.pi)
        raise ValueError(f"xi = {d.source!r} is negative: xi = {xi[k]:.3g} at theta = {th:.4f}, phi = {ph:.4f} "
                         "(eq. 17b requires xi >= 0)")


def isotropic() -> SphereDensity:
    """``xi = 1/(4 pi)`` (eq. 17b)."""
    return SphereDensity(coeffs={}, source="1/(4*pi)", kind="isotropic")


def from_harmonics(coeffs: dict, check: bool = True) -> SphereDensity:
    """A density from its coefficients ``{(l, m) or 'a2_m1': a_lm}``, 1 <= l <= 6.

    Odd degrees are accepted and kept in :attr:`SphereDensity.coeffs` (xi >= 0 is checked with
    them) and noted: they never enter eqs. (29)-(31).  Raises ValueError for degrees outside
    1..6, non-finite values, or a negative density (``check``)."""
    out, notes = {}, []
    for key, v in coeffs.items():
        lm = _parse_key(key)
        val = v if isinstance(v, sp.Basic) else sp.Rational(repr(check_number(v, f"coefficient {key!r}")))
        if val != 0:
            out[lm] = val
    odd = sorted(lm for lm in out if lm[0] % 2)
    if odd:
        notes.append("odd-degree coefficients " + ", ".join(coefficient_name(*lm) for lm in odd)
                     + " are kept in xi but do not enter eqs. (29)-(31) (odd integrands vanish): dropped there")
    d = SphereDensity(coeffs=out, source="harmonics " + ", ".join(f"{coefficient_name(*k)}={v}" for k, v in
                                                                  sorted(out.items())),
                      kind="harmonics", notes=tuple(notes))
    if check:
        check_nonnegative(d)
    return d


def _parse_key(key) -> tuple[int, int]:
    if isinstance(key, tuple) and len(key) == 2:
        l, m = key
    elif isinstance(key, str):
        import re

        mt = re.fullmatch(r"a([0-9])_(m?)([0-9])", key)
        if not mt:
            raise ValueError(f"coefficient name {key!r} is not of the form a<l>_<m> or a<l>_m<|m|> (e.g. a2_m1)")
        l, m = int(mt.group(1)), int(mt.group(3)) * (-1 if mt.group(2) else 1)
    else:
        raise ValueError(f"coefficient key {key!r} must be (l, m) or a name like 'a4_m2'")
    if not (isinstance(l, (int, np.integer)) and isinstance(m, (int, np.integer))) or not (1 <= l <= MAX_DEGREE) \
            or abs(m) > l:
        raise ValueError(f"coefficient {key!r}: need 1 <= l <= {MAX_DEGREE} and |m| <= l")
    return int(l), int(m)


def fabric_tensor(a) -> SphereDensity:
    """The second-order fabric form ``xi = (1 + a_ij n_i n_j) / (4 pi)``, ``a`` a symmetric traceless [3, 3].

    The form of the contact-normal distributions of granular micromechanics in 3-D (e.g.
    Chang & Misra, J. Eng. Mech. 116, 1990; Ouadfel & Rothenburg, Mech. Mater. 33, 2001):
    ``a_ij`` is the deviatoric fabric (anisotropy) tensor; its trace must vanish for xi to be
    normalised.  Exact coefficients (degree 2 only).  Raises ValueError if ``a`` is not
    symmetric and traceless or xi < 0 somewhere."""
    A = np.asarray(a, dtype=object)
    if A.shape != (3, 3):
        raise ValueError(f"fabric tensor must be 3x3, got shape {A.shape}")
    A = np.vectorize(lambda v: sp.Rational(repr(float(v))) if not isinstance(v, sp.Basic) else v,
                     otypes=[object])(A)
    if any(sp.simplify(A[i, j] - A[j, i]) != 0 for i in range(3) for j in range(3)):
        raise ValueError("fabric tensor a_ij must be symmetric")
    if sp.simplify(A[0, 0] + A[1, 1] + A[2, 2]) != 0:
        raise ValueError("fabric tensor a_ij must be traceless (else int xi dOmega != 1, eq. 17b)")
    f = sum(A[i, j] * N_VEC[i] * N_VEC[j] for i in range(3) for j in range(3))
    coeffs = _poly_coefficients(sp.Poly(sp.expand(f), *N_VEC))
    params = tuple(sorted({s.name for v in A.flat for s in sp.sympify(v).free_symbols}))
    d = SphereDensity(coeffs=coeffs, source=f"(1 + a_ij n_i n_j)/(4 pi), a = {A.tolist()}", kind="fabric",
                      params=params)
    if not params:
        check_nonnegative(d)
    return d


def axisymmetric_fabric(a) -> SphereDensity:
    """``xi = (1 + a P_2(cos theta)) / (4 pi)``, axisymmetric about the vertical, ``-1 <= a <= 2``.

    :func:`fabric_tensor` with ``a_ij = (a/2) (3 e3 e3 - delta)``: ``a > 0`` concentrates the
    contact normals towards the vertical, ``a < 0`` towards the horizontal plane; xi >= 0
    exactly when ``-1 <= a <= 2`` (``P_2`` ranges over [-1/2, 1]).  ``a`` may be a sympy
    symbol (then the bounds are stated, not checked).  ``a_20 = a / sqrt 5``."""
    a = sp.Rational(repr(float(a))) if not isinstance(a, sp.Basic) else a
    if a.is_number and not (-1 <= a <= 2):
        raise ValueError(f"axisymmetric fabric a = {a} gives xi < 0 somewhere: need -1 <= a <= 2 (eq. 17b)")
    h = a / 2
    d = fabric_tensor([[-h, 0, 0], [0, -h, 0], [0, 0, 2 * h]])
    return SphereDensity(coeffs=d.coeffs, source=f"(1 + {a}*P2(cos(theta)))/(4*pi)", kind="axisymmetric fabric",
                         params=d.params, notes=(("xi >= 0 requires -1 <= a <= 2",) if not a.is_number else ()))


def _poly_coefficients(p: sp.Poly, degree_max: int = MAX_DEGREE) -> dict:
    """``{(l, m): int f Y_lm dOmega / (4 pi) ...}``: a_lm of ``(1 + f)/(4 pi)`` for a polynomial ``f`` of n."""
    out = {}
    for l in range(1, degree_max + 1):
        for m in range(-l, l + 1):
            v = sp.radsimp(sp.expand(sum((k * harmonic_moment(*e, l, m) for e, k in p.terms()), sp.Integer(0))))
            if v != 0:
                out[(l, m)] = v
    return out


# --------------------------------------------------------------------------- user text


def parse_density(text: str, normalize: bool = False) -> SphereDensity:
    """User text ``xi(theta, phi)`` -> :class:`SphereDensity` (``grainmech.derive.sphere_text``)."""
    from grainmech.derive import sphere_text

    return sphere_text.parse_density(text, normalize)
