"""A user's density for ``grainmech derive --xi`` and expression scenes: parse it safely, check
it (eq. 17a), decide how the generated module obtains its harmonics, and build its module spec.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from grainmech.derive import tensors
from grainmech.derive.codegen import (FOURIER_SYMBOLS, N_TRAPEZOID, RESERVED_NAMES, ModuleSpec, check_module_name,
                                      fourier_forms, function_specs)
from grainmech.derive.printer import Ive, bessel_to_ive


@dataclass(frozen=True)
class UserDensity:
    """A parsed, validated user density and how its harmonics are obtained (see :func:`analyse_density`)."""

    text: str
    density: object  # grainmech.derive.density.Density
    params: tuple[str, ...]
    method: str  # "exact", "numeric" or "trapezoid"
    harmonics: object | None  # grainmech.derive.density.Harmonics, None for "trapezoid"
    normalize: bool
    notes: tuple[str, ...]


def _check_param_names(params: tuple[str, ...], text: str) -> None:
    import builtins

    for p in params:
        if p in RESERVED_NAMES or hasattr(builtins, p) or p.startswith("_"):
            raise ValueError(f"xi = {text!r}: parameter name {p!r} is reserved in generated modules "
                             f"(it clashes with {sorted(RESERVED_NAMES)} or a Python builtin); rename it")


def analyse_density(text: str, normalize: bool = False, report=None) -> UserDensity:
    """Parse ``text`` safely (``grainmech.derive.density.parse_density``), normalise or check normalisation and
    non-negativity (eq. 17a), and decide how the generated module gets the harmonics a2..b6:

    * ``"exact"``: exact harmonics (trigonometric polynomial, von Mises type) substituted into the
      Fourier forms; free parameters become keyword-only arguments;
    * ``"numeric"``: no free parameters and no closed form: trapezoid harmonics (with their error
      bound) baked into the module as constants;
    * ``"trapezoid"``: free parameters and no closed form: the module evaluates xi with numpy and
      computes the harmonics by the periodic trapezoid rule at call time.

    ``report(note)`` receives notes (odd harmonics, parameter ranges where xi >= 0, ...).
    Raises ValueError (with the parser's message) for invalid, unsafe or inadmissible densities.
    """
    from grainmech.derive import density as D

    notes: list[str] = []
    d = D.parse_density(text)
    params = tuple(p.name for p in d.params)
    _check_param_names(params, text)
    D.check_integrable(d)   # a pole between sampled angles would pass every sampled check
    try:
        h = d.harmonics()
    except ValueError:
        h = None  # free parameters and no exact harmonics
    except RecursionError:
        shown = text if len(text) <= 60 else text[:57] + "..."
        raise ValueError(f"xi = {shown!r} is nested too deeply for the symbolic reduction (sympy recursed past "
                         "Python's limit); write it with fewer nested function calls") from None
    if h is None:
        method = "trapezoid"
        notes.append(f"xi has free parameters ({', '.join(params)}) and no closed-form harmonics: the module "
                     f"evaluates xi with numpy and computes a2..b6 by the {N_TRAPEZOID}-point trapezoid rule at "
                     "call time" + (", normalising xi there" if normalize else ", checking int xi dt = 1 there"))
    else:
        if normalize:
            d = D.normalized(d)
            h = d.harmonics()
            notes.append(f"normalised: xi = {d.expr}")
        else:
            D.check_normalisation(d)
        method = h.method
        if method == "numeric":
            notes.append(f"no closed-form harmonics: a2..b6 computed by the trapezoid rule and baked in, "
                         f"|error| <= {h.error_bound:.2e}")
        notes += [n for n in h.notes if not n.startswith("no closed form")]
    # eq. (17a): xi >= 0
    if d.params:
        cond = D.nonnegativity_condition(d) if method != "trapezoid" else None
        if cond is None:
            notes.append("xi >= 0 could not be decided for all parameter values"
                         + ("; the module checks it at its quadrature points" if method == "trapezoid"
                            else "; the module does not check it"))
        elif cond == sp.false:
            raise ValueError(f"xi = {text!r} is negative at some angle for every value of ({', '.join(params)}) "
                             "(eq. 17a)")
        elif cond != sp.true:
            notes.append(f"xi >= 0 (eq. 17a) only where {D.pretty(cond)}; the module does not check this")
    else:
        D.check_nonnegative(d)
    if report is not None:
        for n in notes:
            report(n)
    return UserDensity(text=text, density=d, params=params, method=method, harmonics=h,
                       normalize=normalize, notes=tuple(notes))


def _harmonic_subs(u: UserDensity) -> dict:
    # Bessel I -> ive before the harmonics enter the closed forms, where the ratios I_m/I_0 still cancel
    return {s: bessel_to_ive(u.harmonics.coeffs.get(s, 0)) for s in FOURIER_SYMBOLS}


def substituted_forms(subs: dict) -> tensors.ClosedForms:
    """The Fourier forms with the harmonics ``subs`` (a2..b6 -> expressions) substituted and expanded.

    Equivalent to ``tensors.closed_forms(subs)`` (which re-derives from the raw tensors and runs
    ``factor_terms`` on every entry), but an order of magnitude faster for densities whose harmonics
    contain Bessel functions and trigonometric functions of the parameters.
    """
    f = fourier_forms()
    # no expand: the forms are linear in the harmonics, and expanding sums over tens of parameters
    # made the time grow much faster than the number of parameters; CSE shares the harmonics instead
    sub = lambda e: sp.sympify(e).xreplace(subs)  # noqa: E731
    arr = lambda a: np.vectorize(sub, otypes=[object])(a)  # noqa: E731
    mat = lambda M: M.applyfunc(sub)  # noqa: E731
    return tensors.ClosedForms(C_M=mat(f.C_M), C_m=mat(f.C_m), A_g=mat(f.A_g), A_u=mat(f.A_u),
                               C_tensor=arr(f.C_tensor), A_g_tensor=arr(f.A_g_tensor),
                               A_u_tensor=arr(f.A_u_tensor))


def density_forms(text: str, normalize: bool = False, report=None):
    """(closed forms, metadata) of a user density, for ``--latex`` / ``--json``."""
    u = analyse_density(text, normalize, report)
    meta = {"density": text, "kind": "expression", "params": list(u.params), "method": u.method,
            "normalize": normalize, "notes": list(u.notes)}
    if u.method == "trapezoid":
        meta["harmonics"] = {str(s): "computed at call time (trapezoid rule)" for s in FOURIER_SYMBOLS}
        return fourier_forms(), meta
    subs = _harmonic_subs(u)
    meta["harmonics"] = {str(k): str(v) for k, v in subs.items()}
    if u.method == "numeric":
        meta["error_bound"] = u.harmonics.error_bound
    return substituted_forms(subs), meta


USER_DESCRIPTION = """\
Density of contact directions (eq. 17a): xi(t) is the text of the constant ``DENSITY`` below, as given to
``grainmech derive --xi`` (kept verbatim as data, never as code or comment){normalised}.

{how}
The closed forms are those of ``generated/fourier_2d.py`` (eqs. 29-31 in the harmonics a2..b6 of
xi, exact for every density: the integrands are even trigonometric polynomials of degree <= 6)
{subst}.  n = (cos t, sin t), s = (-sin t, cos t) (eq. 28),
K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j) (eq. 34).
{params}{notes}"""


def density_spec(text: str, name: str, command: str, normalize: bool = False, report=None) -> ModuleSpec:
    """The module ``NAME.py`` of a user density (``grainmech derive --xi TEXT --name NAME``)."""
    check_module_name(name)
    u = analyse_density(text, normalize, report)
    params_doc = ""
    if u.params:
        params_doc = ("\nEvery function takes the density's free parameters as keyword-only arguments: "
                      + ", ".join(u.params) + " (arrays broadcast with the other arguments).\n")
    notes_doc = "\nNotes of the derivation: NOTES below." if u.notes else ""
    if u.method == "exact" and not u.params:
        how = ("Its harmonics are exact (sympy, ``grainmech.derive.density``) and have no free parameter: they are "
               "evaluated to double precision (30 digits, then rounded) and baked in as HARMONICS, so these "
               "functions are exact up to rounding.")
        subst = "evaluated at the constants HARMONICS"
    elif u.method == "exact":
        how = ("Its harmonics are exact (sympy, ``grainmech.derive.density``); ``harmonics`` evaluates them at "
               "the parameters of each call and the Fourier forms use them, so these functions are exact too.")
        subst = "evaluated at those exact harmonics"
        if any(e.has(Ive) for e in _harmonic_subs(u).values()):
            how += ("\nBessel functions I_nu are evaluated as exponentially scaled ``scipy.special.ive`` "
                    "(ratios I_m/I_0 as ive(m)/ive(0): no overflow for large arguments), so this module "
                    "imports scipy.special; the committed modules of generated/ are numpy-only.")
    elif u.method == "numeric":
        how = ("It has no closed-form harmonics and no free parameters: a2..b6 were computed by the "
               f"trapezoid rule and are baked in as HARMONICS; |error| <= {u.harmonics.error_bound:.2e} "
               "(difference of the N and N/2 point estimates).")
        subst = "evaluated at the constants HARMONICS"
    else:
        how = ("It has free parameters and no closed-form harmonics: the functions evaluate xi with numpy and "
               f"compute a2..b6 by the {N_TRAPEZOID}-point periodic trapezoid rule at call time (``harmonics``), "
               f"exact for trigonometric polynomials of degree < {N_TRAPEZOID - 6}, otherwise with the aliasing "
               "error of harmonics of order >= {0} (geometrically small for a smooth xi).".format(N_TRAPEZOID - 6))
        subst = "evaluated at those harmonics"
    description = USER_DESCRIPTION.format(
        normalised=", normalised (--normalize) to integrate to 1" if normalize else "",
        how=how, subst=subst, params=params_doc, notes=notes_doc).rstrip()
    exprs = ()
    if u.method == "exact" and u.params:
        # the Fourier forms, and the exact harmonics as expressions evaluated at call time: the work
        # is that of the committed fourier_2d plus six expressions, whatever the number of parameters
        # (substituting them into the forms grew much faster than the number of parameters)
        cf = fourier_forms()
        harmonics, values, xi_expr = "exact", (), None
        exprs = tuple(sp.sympify(u.harmonics.coeffs.get(s, 0)) for s in FOURIER_SYMBOLS)
    elif u.method in ("exact", "numeric"):
        cf = fourier_forms()
        harmonics, xi_expr = "constants", None
        values = tuple(float(sp.N(u.harmonics.coeffs.get(s, 0), 30)) for s in FOURIER_SYMBOLS)
    else:
        cf = fourier_forms()
        harmonics, values, xi_expr = "trapezoid", (), u.density.expr
    return ModuleSpec(
        name=name, command="grainmech derive --xi (the exact command: COMMAND)",
        title="Closed forms of eqs. (29)-(31), Misra & Poorsolhjouy (2015) Appendix I, for the density in ``DENSITY``.",
        description=description, density_kind=f"expression/{u.method}", density_text=text,
        functions=function_specs(cf), params=u.params, harmonics=harmonics, harmonic_values=values,
        xi_expr=xi_expr, normalize=normalize, harmonic_exprs=exprs,
        data=(("DENSITY", text), ("COMMAND", command)) + ((("NOTES", "\n".join(u.notes)),) if u.notes else ()),
        extra={"error_bound": repr(float(u.harmonics.error_bound)) if u.harmonics is not None else None})
