"""Generated numpy modules of the 3-D closed forms (``grainmech.derive.tensors_3d``).

The 3-D specs of the one pipeline of ``grainmech.derive.codegen``: a
:class:`~grainmech.derive.codegen.ModuleSpec` with ``dim=3`` is printed, hashed and rendered by
:func:`~grainmech.derive.codegen.render` through the template every generated module shares
(``templates/module.tmpl.py``); ``dim=3`` selects the kernel that computes each distinct entry
once (``codegen.KERNELS``) and the docstring's 3-D paragraph on shapes.

Committed modules (``grainmech derive``; drift-checked by ``grainmech derive --check``):

* ``generated/closed_forms_3d.py`` -- isotropic density ``1/(4 pi)``;
* ``generated/harmonics_3d.py`` -- any density by its 27 even harmonic coefficients
  ``a2_m2 .. a6_6`` (keyword-only, default 0), exact for every density; and ``Y(n1, n2, n3)``,
  the 27 harmonics at unit vectors (to measure the coefficients of a set of contact normals).

A user's density (``grainmech derive --dim 3 --xi EXPR --name NAME --out DIR``) gets a module of
its own: its exact coefficients substituted, its free parameters keyword-only arguments.
"""

from __future__ import annotations

import builtins
from functools import lru_cache

import sympy as sp

from grainmech.derive import codegen, sphere, tensors_3d
from grainmech.derive.codegen import FunctionSpec, ModuleSpec, matrix_entries, inputs_hash, render  # noqa: F401

#: The template of every generated module (the 2-D one too).
TEMPLATE = codegen.TEMPLATE
CHUNK = codegen.CHUNK
ALIASES = dict(codegen.FUNCTION_ALIASES)
RESHAPES = {"A_g_tensor": "A_g", "A_u_tensor": "A_u"}
RESERVED = frozenset(set(codegen.RESERVED_NAMES) | set(tensors_3d.ARGS_K) | set(tensors_3d.ARGS_U)
                     | set(sphere.COEFF_NAMES) | {"G_t", "n1", "n2", "n3", "M", "COEFFICIENTS", "theta", "phi"})

DOCS = {
    "C_M": "Eq. (29) in 3-D: C^M as the 6x6 Voigt matrix over (11, 22, 33, 23, 13, 12) acting on\n"
           "(e11, e22, e33, 2 e23, 2 e13, 2 e12): the minor-symmetric projection of ``l^2 N_p <K_ik n_j n_l>``.",
    "C_m": "Eq. (30) in 3-D: C^m as the 9x9 matrix over (11, 22, 33, 23, 13, 12, 32, 31, 21) acting on gamma_ij.",
    "A_g": "Eq. (31a) in 3-D: A^g = (l^4 N_p / 4) <K_il n_j n_k n_m n_n> as the 27x27 matrix, rows (ijk),\n"
           "columns (lmn), order 111..333.",
    "A_u": "Eq. (31b) in 3-D: A^u = l^2 N_p <G_pq e_lmq e_ijp n_k n_n> as the 27x27 matrix, rows (ijk),\n"
           "columns (lmn), order 111..333.",
    "C_M_tensor": "Eq. (29) in 3-D: the full-index (unsymmetrised) C^M_ijkl = l^2 N_p <K_ik n_j n_l>, [3, 3, 3, 3].",
    "A_g_tensor": "Eq. (31a) in 3-D: the full-index A^g_ijklmn, [3]*6.",
    "A_u_tensor": "Eq. (31b) in 3-D: the full-index A^u_ijklmn, [3]*6.",
    "Y": "The 27 real 4pi-normalised spherical harmonics Y_lm(n) of degrees 2, 4, 6 (order of COEFFICIENTS) at\n"
         "unit vectors n = (n1, n2, n3): the coefficients of a set of directions n_c with weights w_c are\n"
         "``a_lm = sum_c w_c Y_lm(n_c) / sum_c w_c`` (``grainmech.derive.sphere``).",
}


def function_specs(cf: tensors_3d.ClosedForms3D) -> tuple[FunctionSpec, ...]:
    mats = cf.matrices()
    parts = [("C_M", tensors_3d.ARGS_K, mats["C_M"], (6, 6)), ("C_m", tensors_3d.ARGS_K, mats["C_m"], (9, 9)),
             ("A_g", tensors_3d.ARGS_K, mats["A_g"], (27, 27)), ("A_u", tensors_3d.ARGS_U, mats["A_u"], (27, 27)),
             ("C_M_tensor", tensors_3d.ARGS_K, cf.C_tensor, (3,) * 4)]
    return tuple(FunctionSpec(name, DOCS[name], args, shape, matrix_entries(a)) for name, args, a, shape in parts)


def Y_spec() -> FunctionSpec:
    """The harmonic basis as a generated function of (n1, n2, n3), shape (27,)."""
    entries = tuple(((k,), sp.expand(sphere.Y_poly(l, m).as_expr())) for k, (l, m) in enumerate(sphere.LM))
    return FunctionSpec("Y", DOCS["Y"], ("n1", "n2", "n3"), (27,), entries, takes_params=False)


@lru_cache(maxsize=None)
def isotropic_forms() -> tensors_3d.ClosedForms3D:
    return tensors_3d.closed_forms({})


@lru_cache(maxsize=None)
def harmonic_forms() -> tensors_3d.ClosedForms3D:
    return tensors_3d.closed_forms(None)


ISOTROPIC_DESCRIPTION = """\
The density of contact directions is uniform on the sphere, xi(theta, phi) = 1/(4 pi) (eq. 17b),
and the averages of eqs. (29)-(31) are exact moments over the sphere
((1/4pi) int n1^a n2^b n3^c dOmega = (a-1)!!(b-1)!!(c-1)!!/(a+b+c+1)!!, ``grainmech.derive.sphere``).
In Lame form C^M_ijkl = lambda delta_ij delta_kl + mu (delta_ik delta_jl + delta_il delta_jk) with
lambda = l^2 N_p (k_n - k_s)/15 and mu = l^2 N_p (2 k_n + 3 k_s)/30."""

HARMONICS_DESCRIPTION = """\
The density of contact directions on the sphere (eq. 17b) is written in real 4pi-normalised
spherical harmonics,

    xi(n) = (1/4pi) [1 + sum_{l,m} a_lm Y_lm(n)],   a_lm = int xi Y_lm dOmega,

and the keyword-only arguments a2_m2, ..., a6_6 (COEFFICIENTS; default 0: isotropic) are its 27
coefficients of degrees 2, 4, 6.  These closed forms are exact for *every* normalised density:
the integrands of eqs. (29)-(31) are polynomials in n of even degree <= 6, so by orthogonality
only the constant and the harmonics of degrees 2, 4, 6 of xi survive the integral; odd degrees
and degrees above 6 never contribute.  ``Y_lm = N_lm P_l^|m|(cos theta) (cos m phi | 1 | sin |m| phi)``,
``N_lm = sqrt((2 - delta_m0)(2l + 1)(l - |m|)!/(l + |m|)!)``, no Condon-Shortley phase."""


def _spec(name, command, title, description, kind, text, functions, params=(), kwarg_default=None, extra=None,
          data=()):
    ex = {"reshapes": RESHAPES, "docs": {k: DOCS[k] for k in RESHAPES}}
    ex.update(extra or {})
    return ModuleSpec(name=name, command=command, title=title, description=description, density_kind=kind,
                      density_text=text, functions=functions, params=tuple(params), harmonics="none", extra=ex,
                      dim=3, param_default=kwarg_default, data=tuple(data))


def isotropic_spec() -> ModuleSpec:
    """The committed module ``generated/closed_forms_3d.py``."""
    return _spec("closed_forms_3d", codegen.PACKAGE_COMMAND,
                 "Closed forms of eqs. (29)-(31) in three dimensions, isotropic density on the sphere (eq. 17b).",
                 ISOTROPIC_DESCRIPTION, "sphere/isotropic", "1/(4*pi)", function_specs(isotropic_forms()))


def harmonics_spec() -> ModuleSpec:
    """The committed module ``generated/harmonics_3d.py``."""
    return _spec("harmonics_3d", codegen.PACKAGE_COMMAND,
                 "Closed forms of eqs. (29)-(31) in three dimensions, any density on the sphere by its spherical-"
                 "harmonic coefficients (exact).", HARMONICS_DESCRIPTION, "sphere/harmonics",
                 "(1/(4*pi))*(1 + sum a_lm Y_lm), l = 2, 4, 6",
                 function_specs(harmonic_forms()) + (Y_spec(),), params=sphere.COEFF_NAMES, kwarg_default="0.0",
                 extra={"coefficients": sphere.COEFF_NAMES})


def template_source() -> str:
    """The source of the template of every generated module (part of each module's inputs hash)."""
    return codegen.template_source(TEMPLATE)


def package_modules() -> dict[str, str]:
    """``{file name: text}`` of the committed 3-D modules of ``generated/``."""
    return {f"{s.name}.py": render(s) for s in (isotropic_spec(), harmonics_spec())}


# --------------------------------------------------------------------------- a user's density


def _check_param_names(params, text: str) -> None:
    for p in params:
        if p in RESERVED or hasattr(builtins, p) or p.startswith("_"):
            raise ValueError(f"xi = {text!r}: parameter name {p!r} is reserved in generated 3-D modules "
                             f"(it clashes with {sorted(RESERVED)} or a Python builtin); rename it")


def density_forms(text: str, normalize: bool = False, report=None):
    """(closed forms, SphereDensity) of a user density ``xi(theta, phi)`` (exact coefficients substituted)."""
    d = sphere.parse_density(text, normalize=normalize)
    _check_param_names(d.params, text)
    if report is not None:
        for n in d.notes:
            report(n)
    return tensors_3d.closed_forms(d.coeffs_used()), d


USER_DESCRIPTION = """\
Density of contact directions on the sphere (eq. 17b), as given to ``grainmech derive --dim 3 --xi``:

    xi(theta, phi) = {text}{normalised}

Its spherical-harmonic coefficients of degrees 2, 4, 6 are exact (``grainmech.derive.sphere``:
term-by-term integration of the trigonometric polynomial, no quadrature) and are substituted into
the closed forms of ``generated/harmonics_3d.py``, which are exact for every density.
{coeffs}{params}{notes}"""


def density_spec(text: str, name: str, command: str, normalize: bool = False, report=None) -> ModuleSpec:
    """The module ``NAME.py`` of a user density (``grainmech derive --dim 3 --xi TEXT --name NAME``)."""
    cf, d = density_forms(text, normalize, report)
    used = {k: v for k, v in d.coeffs_used().items() if v != 0}
    coeffs = ("\nNon-zero coefficients: " + ", ".join(f"{k} = {v}" for k, v in used.items()) + ".\n") if used else \
        "\nAll coefficients of degrees 2, 4, 6 vanish: these are the isotropic closed forms.\n"
    params = ("\nEvery function takes the density's free parameters as keyword-only arguments: "
              + ", ".join(d.params) + " (arrays broadcast with the other arguments).\n") if d.params else ""
    notes = "".join(f"\nNote: {n}" for n in d.notes)
    # the text and the command stand in the docstring and the header where they are plain text;
    # otherwise (a comment with quotes or backslashes, a folder name with a newline) they are data only
    plain = codegen.is_plain_text(text) and codegen.is_plain_text(command)
    shown = text if plain else "DENSITY (the text as given, below)"
    desc = USER_DESCRIPTION.format(text=shown, normalised="\n\nnormalised (--normalize) to integrate to 1."
                                   if normalize else "", coeffs=coeffs, params=params, notes=notes).rstrip()
    return _spec(name, command if plain else codegen.PACKAGE_COMMAND,
                 f"Closed forms of eqs. (29)-(31) in three dimensions for xi(theta, phi) = {shown}.",
                 desc, "sphere/expression", text, function_specs(cf), params=d.params, kwarg_default=None,
                 extra={"normalize": normalize}, data=() if plain else (("DENSITY", text), ("COMMAND", command)))
