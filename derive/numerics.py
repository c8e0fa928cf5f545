"""Numerics of densities in numpy and scipy.special only (no sympy): the exponentially scaled
Bessel function ``ive`` with its large-argument expansion, the exact harmonics of the von Mises
density, and the periodic trapezoid rule for the harmonics of any density (eq. 17a).
"""

from __future__ import annotations

import numpy as np
import scipy.special

#: Numeric trapezoid rule: first and largest grid, relative tolerance.
N_START = 64
N_MAX = 2**20
NUMERIC_RTOL = 1e-13


def check_order(order) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ValueError(f"harmonic order must be an integer >= 1, got {order!r}")
    return int(order)


def check_number(v, what: str) -> float:
    """``v`` as a finite float; ValueError naming ``what`` (a density's parameter or coefficient) otherwise."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {v!r}") from None
    if not np.isfinite(x):
        raise ValueError(f"{what} is not finite: {v!r}")
    return x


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


def trapezoid_harmonics(f, order: int, n: int | None):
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
    NaN from x = 2**30 on).  The one implementation: ``grainmech.derive.codegen`` renders this
    function's source verbatim into every generated module that evaluates Bessel functions."""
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
    order = check_order(order)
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
