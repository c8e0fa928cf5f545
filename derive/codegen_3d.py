"""Generated numpy modules of the 3-D closed forms (``grainmech.derive.tensors_3d``).

The same three stages as ``grainmech.derive.codegen`` and its pieces: the specs are
:class:`~grainmech.derive.codegen.ModuleSpec` / :class:`~grainmech.derive.codegen.FunctionSpec`,
expressions are printed by :class:`~grainmech.derive.codegen.GrainmechPrinter` after
:func:`sympy.cse`, and every module carries an ``# inputs sha256`` over the payload of
:func:`~grainmech.derive.codegen.inputs_hash` (:func:`inputs_hash`: the 3-D template's source,
and each distinct expression's ``srepr`` computed once).  The
template is ``templates/module_3d.tmpl.py``: the 2-D one states 2-D shapes and signatures in its
docstring and has no keyword-only harmonic coefficients with defaults of this kind.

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
import hashlib
import itertools
import json
from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from jinja2 import Environment, PackageLoader, StrictUndefined

from grainmech.derive import codegen, sphere, tensors_3d
from grainmech.derive.codegen import FunctionSpec, ModuleSpec, _entries

TEMPLATE = "module_3d.tmpl.py"
#: Parameter sets per chunk: 1024 was the fastest of 256, 1024, 4096 for all four 3-D tensors at 1e5 sets
#: (``runtime/bench/closed_forms_3d.py``); the table of distinct entries is then <= 0.6 MB.
CHUNK = 1024
ALIASES = {"C_m_tensor": "C_M_tensor"}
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
    return tuple(FunctionSpec(name, DOCS[name], args, shape, _entries(a)) for name, args, a, shape in parts)


def Y_spec() -> FunctionSpec:
    """The harmonic basis as a generated function of (n1, n2, n3), shape (27,)."""
    entries = tuple(((k,), sp.expand(sphere.Y_poly(l, m).as_expr())) for k, (l, m) in enumerate(sphere.LM))
    return FunctionSpec("Y", DOCS["Y"], ("n1", "n2", "n3"), (27,), entries)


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
and degrees above 6 never contribute.  Y_lm = N_lm P_l^|m|(cos theta) (cos m phi | 1 | sin |m| phi),
N_lm = sqrt((2 - delta_m0)(2l + 1)(l - |m|)!/(l + |m|)!), no Condon-Shortley phase."""


def _spec(name, command, title, description, kind, text, functions, params=(), kwarg_default=None, extra=None):
    ex = {"template": TEMPLATE, "chunk": CHUNK, "kwarg_default": kwarg_default, "reshapes": RESHAPES,
          "aliases": ALIASES}
    ex.update(extra or {})
    return ModuleSpec(name=name, command=command, title=title, description=description, density_kind=kind,
                      density_text=text, functions=functions, params=tuple(params), harmonics="none", extra=ex)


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
                 function_specs(harmonic_forms()) + (Y_spec(),), params=sphere.COEFF_NAMES, kwarg_default="0.0")


# --------------------------------------------------------------------------- printing


@dataclass
class _Printed:
    name: str
    doc: str
    args: tuple
    kwargs: list
    shape: tuple
    arrays: tuple
    cse: list
    values: list
    map: list


def _kwargs(f: FunctionSpec, spec: ModuleSpec) -> list[dict]:
    if f.name == "Y" or not spec.params:
        return []
    return [{"name": p, "default": spec.extra.get("kwarg_default")} for p in spec.params]


def _print_function(f: FunctionSpec, spec: ModuleSpec, printer) -> _Printed:
    # entries equal by symmetry (the same sympy expression) share one column of the value table:
    # CSE and printing see each distinct expression once
    column: dict[sp.Expr, int] = {}
    for _, e in f.entries:
        column.setdefault(e, len(column) + 1)
    distinct = list(column)
    replacements, reduced = sp.cse(distinct, symbols=sp.numbered_symbols("_c"), order="canonical")
    index = {idx: k for k, idx in enumerate(itertools.product(*(range(d) for d in f.shape)))}
    table = [0] * len(index)
    for idx, e in f.entries:
        table[index[idx]] = column[e]
    kwargs = _kwargs(f, spec)
    return _Printed(name=f.name, doc=f.doc, args=f.args, kwargs=kwargs, shape=f.shape,
                    arrays=f.args + tuple(k["name"] for k in kwargs),
                    cse=[(printer.doprint(s), printer.doprint(e)) for s, e in replacements],
                    values=[(k + 1, printer.doprint(e)) for k, e in enumerate(reduced)], map=table)


def inputs_hash(spec: ModuleSpec, template_source: str) -> str:
    """sha256 of a 3-D module's inputs, the payload of :func:`grainmech.derive.codegen.inputs_hash`.

    Every entry's ``srepr`` is hashed, as there, but computed once per distinct expression (the
    729 entries of ``A_g`` have 70 distinct ones; ``srepr`` of each costs milliseconds)."""
    memo: dict[sp.Expr, str] = {}

    def srepr(e):
        if e not in memo:
            memo[e] = sp.srepr(e)
        return memo[e]

    payload = {
        "module": spec.name, "density": {"kind": spec.density_kind, "text": spec.density_text},
        "params": list(spec.params), "template": template_source,
        "printer": {"class": codegen.GrainmechPrinter.__name__, "settings": codegen.GrainmechPrinter.SETTINGS,
                    "aliases": codegen.GrainmechPrinter.ALIASES, "cse": {"symbols": "_c", "order": "canonical"}},
        "functions": [{"name": f.name, "args": list(f.args), "shape": list(f.shape),
                       "entries": [[list(i), srepr(e)] for i, e in f.entries]} for f in spec.functions],
        "extra": spec.extra,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def _environment() -> Environment:
    return Environment(loader=PackageLoader("grainmech.derive", "templates"), undefined=StrictUndefined,
                       keep_trailing_newline=True)


def template_source() -> str:
    """The source of ``templates/module_3d.tmpl.py`` (part of every 3-D module's inputs hash)."""
    env = _environment()
    return env.loader.get_source(env, TEMPLATE)[0]


def render(spec: ModuleSpec) -> str:
    """The text of one generated 3-D module."""
    env = _environment()
    template = env.get_template(TEMPLATE)
    source = template_source()
    printer = codegen.GrainmechPrinter()
    printer.require("numpy.asarray", "numpy.empty", "numpy.broadcast_shapes", "numpy.broadcast_to", "numpy.prod",
                    "numpy.take", "numpy.array", "numpy.intp")
    functions = [_print_function(f, spec, printer) for f in spec.functions]
    by_name = {f.name: f for f in functions}
    reshapes = []
    for name, target in RESHAPES.items():
        t = by_name[target]
        reshapes.append({"name": name, "target": target, "args": t.args, "kwargs": t.kwargs,
                         "shape": (3,) * 6, "doc": DOCS[name]})
    names = [f.name for f in functions] + list(RESHAPES) + list(ALIASES)
    return template.render(spec=spec, functions=functions, imports=printer.imports(),
                           hash=inputs_hash(spec, source), all_names=names, aliases=ALIASES,
                           reshapes=reshapes, chunk=CHUNK,
                           coefficient_names=sphere.COEFF_NAMES if spec.name == "harmonics_3d" else ())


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
    desc = USER_DESCRIPTION.format(text=text, normalised="\n\nnormalised (--normalize) to integrate to 1."
                                   if normalize else "", coeffs=coeffs, params=params, notes=notes).rstrip()
    return _spec(name, command, f"Closed forms of eqs. (29)-(31) in three dimensions for xi(theta, phi) = {text}.",
                 desc, "sphere/expression", text, function_specs(cf), params=d.params, kwarg_default=None,
                 extra={"normalize": normalize})
