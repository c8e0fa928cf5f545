"""Validation of ``[density]``: its kind, the Fourier coefficients and a user's expression (parsed by
:func:`grainmech.derive.density.parse_density`, never ``eval``), each checked non-negative and
normalised (eq. 17a) before any work.
"""

from __future__ import annotations

import numpy as np

from grainmech.derive import notation
from grainmech.runtime.scenes.checks import check_boolean, check_keys, check_choice, closest, check_number, check_string, check_table
from grainmech.runtime.scenes.schema import (DENSITY_KINDS, DENSITY_KINDS_3D, NONNEG_SAMPLES, DensityConfig,
                                           harmonic_names, section_keys)


def density_config(w, t: dict | None, has_assembly: bool, dim: int = 2) -> DensityConfig:
    if t is None:
        return DensityConfig(kind="measured" if has_assembly else "isotropic")
    check_keys(w, "density", t, section_keys("density"))
    kind = check_choice(w, "density", "kind", t.get("kind", "isotropic"), DENSITY_KINDS)
    if dim == 3 and kind not in DENSITY_KINDS_3D:
        raise w.err("density", "kind", f"{kind!r} is a 2-D density of the angle t; with a sphere (3-D) assembly "
                                       f"the scene takes {' or '.join(map(repr, DENSITY_KINDS_3D))} (the "
                                       "spherical-harmonic coefficients of the contact directions)")
    allowed = {"isotropic": ("kind",), "measured": ("kind",), "fourier": ("kind", "coefficients"),
               "expression": ("kind", "expr", "params", "normalize")}[kind]
    for key in t:
        if key not in allowed:
            raise w.err("density", key, f"does not apply to kind = {kind!r} (its keys: {', '.join(allowed)})")
    if kind == "measured":
        if not has_assembly:
            raise w.err("density", "kind", "'measured' takes the harmonics of an assembly's contacts; "
                                           "this scene has no [assembly]")
        return DensityConfig(kind="measured")
    if kind == "isotropic":
        return DensityConfig(kind="isotropic")
    if kind == "fourier":
        coeffs = check_table(w, "density.coefficients", t.get("coefficients", {}))
        check_keys(w, "density", coeffs, harmonic_names())
        c = {k: check_number(w, "density", f"coefficients.{k}", v) for k, v in coeffs.items()}
        _check_fourier_nonnegative(w, c)
        return DensityConfig(kind="fourier", coefficients=c)
    if "expr" not in t:
        raise w.err("density", "expr", "missing; expected xi(t) as a string, e.g. \"(1 + 0.3*cos(2*t))/(2*pi)\"")
    expr = check_string(w, "density", "expr", t["expr"]).strip()
    params = check_table(w, "density.params", t.get("params", {}))
    p = {k: check_number(w, "density", f"params.{k}", v) for k, v in params.items()}
    normalize = check_boolean(w, "density", "normalize", t.get("normalize", False))
    _check_expression(w, expr, p, normalize)
    return DensityConfig(kind="expression", expr=expr, params=p, normalize=normalize)


def fourier_xi(coefficients: dict, t: np.ndarray) -> np.ndarray:
    """xi(t) = (1/2pi)[1 + sum_m a_m cos mt + b_m sin mt] (even Fourier form, conventions), [n]."""
    xi = np.ones_like(t)
    for m in notation.HARMONIC_ORDERS:
        xi = xi + coefficients.get(f"a{m}", 0.0) * np.cos(m * t) + coefficients.get(f"b{m}", 0.0) * np.sin(m * t)
    return xi / (2 * np.pi)


def _check_fourier_nonnegative(w, c: dict) -> None:
    t = np.linspace(0.0, 2 * np.pi, NONNEG_SAMPLES, endpoint=False)
    with np.errstate(all="ignore"):
        xi = fourier_xi(c, t)
    if not np.all(np.isfinite(xi)):
        raise w.err("density", "coefficients", "xi(t) overflows: the coefficients are too large to be a density")
    k = int(np.argmin(xi))
    if xi[k] < -1e-12:
        raise w.err("density", "coefficients", f"xi(t) is negative: xi({t[k]:.4f}) = {xi[k]:.4g} < 0; a density of "
                                               "contact directions must be >= 0 everywhere (eq. 17a)")


def _check_expression(w, expr: str, params: dict, normalize: bool) -> None:
    """Parse safely (grainmech.derive.density), check parameters, non-negativity and normalisation."""
    from grainmech.derive import density as dens

    try:
        d = dens.parse_density(expr)
    except ValueError as exc:
        raise w.err("density", "expr", f"cannot use {expr!r}: {exc}") from None
    free = [str(s) for s in d.params]
    missing = [s for s in free if s not in params]
    if missing:
        raise w.err("density", "params", f"missing value(s) for {', '.join(missing)} (free parameters of expr "
                                          f"{expr!r}); expected params = {{{', '.join(f'{s} = ...' for s in free)}}}")
    for k in params:
        if k not in free:
            raise w.err("density", f"params.{k}", f"not a parameter of expr {expr!r}; "
                                                  f"{closest(k, free)}its free parameters: {', '.join(free) or 'none'}")
    try:
        dens.check_integrable(d)
        dens.check_nonnegative(d, params, n_samples=NONNEG_SAMPLES)
    except ValueError as exc:
        raise w.err("density", "expr", str(exc)) from None
    if not normalize:
        try:
            dens.check_normalisation(d, params)
        except ValueError as exc:
            raise w.err("density", "expr", f"{exc}; xi must integrate to 1 over [0, 2 pi) (eq. 17a), or set "
                                           "normalize = true") from None
