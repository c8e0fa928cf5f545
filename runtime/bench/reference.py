"""A second implementation of eqs. (29)-(31), independent of ``derive/`` and ``generated/``: the
reference the benchmarks measure errors against.

* :func:`integrand_basis`: the integrands ``K_ik n_j n_l`` (C), ``K_il n_j n_k n_m n_n / 4`` (A^g)
  and ``e_lm e_ij n_k n_n`` (A^u) written in numpy from eqs. (28) and (34);
* :func:`monomial_coefficients`: their exact coefficients as polynomials in (cos t, sin t);
* :func:`reference_all`: the four tensors from those coefficients and 30-digit ``mpmath.quad``
  moments of the density; :func:`quad_all`: per-entry ``scipy.integrate.quad``;
  :func:`quadrature_all`: fixed trapezoid / Gauss-Legendre rules (one BLAS product per chunk);
* :func:`independent_integrands`: the same integrands in sympy, for ``sympy.integrate``.
"""

from __future__ import annotations

import time
import warnings

import numpy as np


def independent_integrands():
    """The integrands of eqs. (29)-(31) written directly in sympy cos(t), sin(t) (not via grainmech.derive.average).

    Returns ``(t, entries)``: ``entries`` maps ``("C", idx)``, ``("A_g", idx)``, ``("A_u", idx)`` of the
    full-index tensors to the integrand without the density (the caller multiplies by ``xi``).
    """
    import itertools

    import sympy as sp

    t = sp.Symbol("t", real=True)
    k_n, k_s, k_ns, G = sp.symbols("k_n k_s k_ns G", real=True)
    l, N_p = sp.symbols("l N_p", positive=True)
    n = (sp.cos(t), sp.sin(t))
    s = (-sp.sin(t), sp.cos(t))
    K = [[k_n * n[i] * n[j] + k_s * s[i] * s[j] + k_ns * (n[i] * s[j] + s[i] * n[j]) for j in range(2)]
         for i in range(2)]
    eps = lambda i, j: (j - i) if i != j else 0  # noqa: E731  e_ij3, 0-based
    out = {}
    for i, j, k, m in itertools.product(range(2), repeat=4):
        out[("C", (i, j, k, m))] = l**2 * N_p * K[i][k] * n[j] * n[m]
    for i, j, k, m, p, q in itertools.product(range(2), repeat=6):
        out[("A_g", (i, j, k, m, p, q))] = l**4 * N_p / 4 * K[i][m] * n[j] * n[k] * n[p] * n[q]
        out[("A_u", (i, j, k, m, p, q))] = l**2 * N_p * G * eps(m, p) * eps(i, j) * n[k] * n[q]
    return t, out


SHAPES = {"C_M": (3, 3), "C_m": (4, 4), "A_g": (8, 8), "A_u": (8, 8)}


def integrand_basis(t: np.ndarray) -> dict:
    """Integrands of eqs. (29)-(31) at angles ``t`` [n], split by constant, packed as the conventions' matrices.

    Returns ``{("C_M", "k_n"): [n, 3, 3], ..., ("A_u", "G"): [n, 8, 8]}``: the matrix of
    ``K_ik n_j n_l`` (C), ``K_il n_j n_k n_m n_n / 4`` (A^g) with ``K`` the part of eq. (34)
    multiplying ``k_n``, ``k_s`` or ``k_ns``, and ``e_lm e_ij n_k n_n`` (A^u).  The prefactors
    ``l^2 N_p`` (C, A^u), ``l^4 N_p`` (A^g) and the density are left out.
    """
    from grainmech.derive import notation

    t = np.atleast_1d(np.asarray(t, dtype=float))
    n = np.stack([np.cos(t), np.sin(t)], -1)
    s = np.stack([-np.sin(t), np.cos(t)], -1)
    parts = {"k_n": np.einsum("ti,tj->tij", n, n), "k_s": np.einsum("ti,tj->tij", s, s),
             "k_ns": np.einsum("ti,tj->tij", n, s) + np.einsum("ti,tj->tij", s, n)}
    out = {}
    for kname, Kp in parts.items():
        C = np.einsum("tik,tj,tl->tijkl", Kp, n, n)
        out[("C_M", kname)] = notation.C_M_matrix(C)
        out[("C_m", kname)] = notation.C_m_matrix(C)
        Ag = np.einsum("til,tj,tk,tm,tn->tijklmn", Kp, n, n, n, n) / 4.0
        out[("A_g", kname)] = notation.A_matrix(Ag)
    eps = np.array([[0.0, 1.0], [-1.0, 0.0]])
    Au = np.einsum("lm,ij,tk,tn->tijklmn", eps, eps, n, n)
    out[("A_u", "G")] = notation.A_matrix(Au)
    return out


BASIS_KEYS = [(name, k) for name in ("C_M", "C_m", "A_g") for k in ("k_n", "k_s", "k_ns")] + [("A_u", "G")]


def _basis_matrix(t: np.ndarray) -> np.ndarray:
    b = integrand_basis(t)
    return np.concatenate([b[key].reshape(len(t), -1) for key in BASIS_KEYS], axis=1)  # [n, 331]


def _combine(Y: np.ndarray, p: dict, sl) -> dict:
    """Tensor values from basis integrals ``Y`` [m, 331] and the constants of the sets ``sl``."""
    out, col = {}, 0
    m = Y.shape[0]
    l2 = p["l"][sl] ** 2 * p["N_p"][sl]
    l4 = p["l"][sl] ** 4 * p["N_p"][sl]
    for name in ("C_M", "C_m", "A_g"):
        size = int(np.prod(SHAPES[name]))
        acc = np.zeros((m, size))
        for k in ("k_n", "k_s", "k_ns"):
            acc += p[k][sl][:, None] * Y[:, col:col + size]
            col += size
        pref = l4 if name == "A_g" else l2
        out[name] = (pref[:, None] * acc).reshape((m,) + SHAPES[name])
    out["A_u"] = ((p["G"][sl] * l2)[:, None] * Y[:, col:col + 64]).reshape((m, 8, 8))
    return out


def _xi_values(t: np.ndarray, kappa: float | None, t0: np.ndarray) -> np.ndarray:
    """Density at angles ``t`` [n] for each set's orientation ``t0`` [m]: [m, n]."""
    if kappa is None:
        return np.full((t0.shape[0], t.shape[0]), 1.0 / (2 * np.pi))
    from scipy.special import ive

    # exp(kappa cos 2(t - t0)) / (2 pi I0(kappa)) = exp(kappa (cos - 1)) / (2 pi ive(0, kappa)); the cosine
    # by angle addition (two outer products) instead of one cos per (set, node), so the baseline is not
    # slowed by a cost the fixed rule does not need
    c = np.multiply.outer(np.cos(2.0 * t0), np.cos(2.0 * t))
    c += np.multiply.outer(np.sin(2.0 * t0), np.sin(2.0 * t))
    c -= 1.0
    c *= kappa
    np.exp(c, out=c)
    c *= 1.0 / (2 * np.pi * ive(0, kappa))
    return c


def quadrature_rule(rule: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights on [0, 2 pi): 'trapezoid' (periodic, equal weights) or 'gauss' (Gauss-Legendre)."""
    if rule == "trapezoid":
        return 2 * np.pi * np.arange(n) / n, np.full(n, 2 * np.pi / n)
    x, w = np.polynomial.legendre.leggauss(n)
    return np.pi * (x + 1.0), np.pi * w


def quadrature_all(rule: str, n_points: int, p: dict, m: int, kappa, t0, chunk: int = 16384) -> dict:
    """The four tensors of ``m`` parameter sets by an ``n_points`` quadrature rule, vectorised.

    Per chunk: density values [chunk, n] times the weights, one BLAS product with the basis
    [n, 331] of :func:`integrand_basis`, then the constants.  Exploits only the linearity of
    the integrands in the constants, not their closed form.
    """
    t, w = quadrature_rule(rule, n_points)
    basis = _basis_matrix(t)
    out = {k: np.empty((m,) + s) for k, s in SHAPES.items()}
    for i in range(0, m, chunk):
        sl = slice(i, min(m, i + chunk))
        X = _xi_values(t, kappa, t0[sl]) * w[None, :]
        r = _combine(X @ basis, p, sl)
        for k in out:
            out[k][sl] = r[k]
    return out


DEGREE = {"C_M": 4, "C_m": 4, "A_g": 6, "A_u": 2}


#: the coefficients of :func:`monomial_coefficients`, computed once per process
COEFFICIENTS: dict = {}


def monomial_coefficients() -> dict:
    """Exact monomial coefficients of every integrand of :func:`integrand_basis`.

    The integrands are homogeneous polynomials in (cos t, sin t) of degree 4 (C), 6 (A^g) and
    2 (A^u): ``sum_q c_q cos^(d-q) sin^q``.  ``c`` comes from a Vandermonde solve at d + 1
    angles, rounded to the dyadic rationals (multiples of 1/1024) that it must be; returns
    ``{key: [d + 1, entries] float array}`` (exact binary values).
    """
    if not COEFFICIENTS:
        for key in BASIS_KEYS:
            d = DEGREE[key[0]]
            tt = np.linspace(0.1, 1.4, d + 1)
            V = np.stack([np.cos(tt) ** (d - q) * np.sin(tt) ** q for q in range(d + 1)], 1)
            c = np.linalg.solve(V, integrand_basis(tt)[key].reshape(d + 1, -1))
            cr = np.round(c * 1024) / 1024
            if np.max(np.abs(c - cr)) > 1e-9:
                raise AssertionError("integrand coefficients are not dyadic rationals")
            COEFFICIENTS[key] = cr
    return COEFFICIENTS


def quad_all(p: dict, idx: np.ndarray, kappa, t0) -> tuple[dict, float]:
    """Per-entry ``scipy.integrate.quad`` of every matrix entry (153 per set) for the sets ``idx``; (values, s).

    Each entry's integrand is a scalar Python function (its monomial expansion times xi), as
    a careful user of quad would write it; ``epsabs=0, epsrel=1e-13, limit=200``, breakpoints
    at the von Mises peaks.
    """
    import math as m_

    from scipy.integrate import quad
    from scipy.special import ive

    coefs = monomial_coefficients()
    out = {k: np.zeros((len(idx),) + s) for k, s in SHAPES.items()}
    t_start = time.perf_counter()
    for r, i in enumerate(idx):
        pts = None
        if kappa is None:
            xi = lambda tt: 1.0 / (2 * m_.pi)  # noqa: E731
        else:
            tz, norm = float(t0[i]), 2 * m_.pi * float(ive(0, kappa))
            xi = lambda tt, tz=tz, norm=norm: m_.exp(kappa * (m_.cos(2.0 * (tt - tz)) - 1.0)) / norm  # noqa: E731
            pts = sorted({float(np.mod(tz, np.pi)), float(np.mod(tz, np.pi) + np.pi)})
        for name, shp in SHAPES.items():
            d = DEGREE[name]
            ks = ("G",) if name == "A_u" else ("k_n", "k_s", "k_ns")
            c = sum(p[k][i] * coefs[(name, k)] for k in ks)  # [d+1, entries]
            pref = p["l"][i] ** (4 if name == "A_g" else 2) * p["N_p"][i]
            for e in range(c.shape[1]):
                terms = [(float(c[q, e]), d - q, q) for q in range(d + 1) if c[q, e] != 0.0]

                def f(tt, terms=terms):
                    co, si = m_.cos(tt), m_.sin(tt)
                    return sum(cf * co ** a * si ** b for cf, a, b in terms) * xi(tt)
                with warnings.catch_warnings():  # epsrel 1e-13 is at round-off: quad says so; the error is measured
                    warnings.simplefilter("ignore")
                    val = quad(f, 0.0, 2 * m_.pi, points=pts, epsabs=0.0, epsrel=1e-13, limit=200)[0]
                out[name][r].flat[e] = pref * val
    return out, time.perf_counter() - t_start


def reference_all(p: dict, idx: np.ndarray, kappa, t0, dps: int = 30) -> dict:
    """High-precision reference of the four tensors for the sets ``idx``.

    The exact monomial coefficients of :func:`monomial_coefficients` combined with the
    moments ``int cos^p sin^q xi dt`` computed by ``mpmath.quad`` at ``dps`` digits
    (breakpoints at the density's peaks).  Independent of ``derive`` and ``generated``.
    """
    import mpmath as mp

    mp.mp.dps = dps
    coefs = monomial_coefficients()
    out = {k: np.zeros((len(idx),) + s) for k, s in SHAPES.items()}
    two_pi = 2 * mp.pi
    for r, i in enumerate(idx):
        if kappa is None:
            xi = lambda x: 1 / two_pi  # noqa: E731
            pts = [0, mp.pi / 2, mp.pi, 3 * mp.pi / 2, two_pi]
        else:
            K = mp.mpf(kappa)
            tz = mp.mpf(float(t0[i]))
            norm = two_pi * mp.besseli(0, K) * mp.exp(-K)
            xi = lambda x, K=K, tz=tz, norm=norm: mp.exp(K * (mp.cos(2 * (x - tz)) - 1)) / norm  # noqa: E731
            pts = [tz + j * mp.pi / 2 for j in range(5)]  # peaks at tz and tz + pi are breakpoints
        mom = {}
        for d in (2, 4, 6):
            for q in range(d + 1):
                mom[(d - q, q)] = mp.quad(lambda x: mp.cos(x) ** (d - q) * mp.sin(x) ** q * xi(x), pts)
        l, Np = mp.mpf(float(p["l"][i])), mp.mpf(float(p["N_p"][i]))
        for name, shp in SHAPES.items():
            ks = ("G",) if name == "A_u" else ("k_n", "k_s", "k_ns")
            d = DEGREE[name]
            pref = (l**4 if name == "A_g" else l**2) * Np
            size = int(np.prod(shp))
            vals = [mp.mpf(0)] * size
            for k in ks:
                cf = coefs[(name, k)]
                kk = mp.mpf(float(p[k][i]))
                for e in range(size):
                    vals[e] += kk * mp.fsum(mp.mpf(float(cf[q, e])) * mom[(d - q, q)]
                                            for q in range(d + 1) if cf[q, e] != 0)
            out[name][r] = np.array([float(pref * v) for v in vals]).reshape(shp)
    return out


def max_rel_error(vals: dict, ref: dict, rows=None) -> float:
    """max over sets and the four tensors of ``max|X - X_ref| / max|X_ref|`` (per tensor, per set)."""
    worst = 0.0
    for k in SHAPES:
        v = vals[k] if rows is None else vals[k][rows]
        r = ref[k]
        scale = np.max(np.abs(r.reshape(len(r), -1)), axis=1)
        err = np.max(np.abs((v - r).reshape(len(r), -1)), axis=1) / np.where(scale > 0, scale, 1.0)
        worst = max(worst, float(np.max(err)))
    return worst
