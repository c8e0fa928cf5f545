"""Print the closed forms of eqs. (29)-(31) as numpy modules and render them with jinja2.

The three stages stay apart (pystencils / devito style):

1. derive: :func:`grainmech.derive.tensors.closed_forms` gives the matrices of eqs. (35)-(37)
   and the full-index tensors of eqs. (29)-(31) as sympy expressions;
2. print: :class:`GrainmechPrinter`, a :class:`sympy.printing.numpy.NumPyPrinter`
   subclass, prints every expression (after :func:`sympy.cse` over all entries of one
   function) and records the modules it needs in ``module_imports``;
3. render: the jinja2 template ``templates/module.tmpl.py`` lays the statements out and
   writes the recorded imports at the module head.

Generated functions are numpy-only and vectorised: all arguments broadcast together and a
function returns ``np.broadcast(*args).shape + shape`` (``(3, 3)`` for ``C_M``, ``(4, 4)``
for ``C_m``, ``(8, 8)`` for ``A_g`` / ``A_u``, ``(2,)*4`` / ``(2,)*6`` for the tensors);
zero entries are never assigned (``out`` starts as ``np.zeros``).

Each module carries a header naming the command that regenerates it and
``# inputs sha256: <hash>`` over its inputs: the density (kind and text), the template
sources, the printer settings and the ``srepr`` of every expression before CSE.  The sympy
version is not hashed, so the hash is stable across sympy upgrades as long as the derived
expressions are; but the *rendered text* can still change with the sympy version (CSE's
choice and order of subexpressions and the printer's term order are known to change
between releases).  ``grainmech derive --check`` therefore compares the rendered text,
byte for byte, and says whether a difference comes with a changed inputs hash (the inputs
changed) or not (only the printing changed, e.g. another sympy version); the generated
functions are verified numerically, not textually, by ``tests/test_closed_forms.py``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import sympy as sp
from jinja2 import Environment, PackageLoader, StrictUndefined
from sympy.printing.numpy import NumPyPrinter

from grainmech.derive import tensors
from grainmech.derive.average import EVEN_ORDERS, HARMONIC_SYMBOLS

#: Template of every generated module.
TEMPLATE = "module.tmpl.py"
#: Names a generated module uses for itself; a density parameter may not take them.
RESERVED_NAMES = frozenset({"k_n", "k_s", "k_ns", "G", "l", "N_p", "t", "np", "scipy", "out", "xi",
                            "batch", "total", "m", "_T", "_N_TRAPEZOID", "HARMONICS", "harmonics", "_xi"}
                           | {str(s) for pair in HARMONIC_SYMBOLS.values() for s in pair})
#: The Fourier harmonics of the generated Fourier module, in signature order.
FOURIER_SYMBOLS: tuple[sp.Symbol, ...] = tuple(s for m in EVEN_ORDERS for s in HARMONIC_SYMBOLS[m])
#: Points of the trapezoid rule of user modules without exact harmonics (call-time quadrature).
N_TRAPEZOID = 256

ARGS_K = ("k_n", "k_s", "k_ns", "l", "N_p")
ARGS_U = ("G", "l", "N_p")
#: Generated names that are the same function: eq. (30) is formally eq. (29) (Appendix I), so the
#: full-index C^m is C^M's tensor, printed once.
FUNCTION_ALIASES = {"C_m_tensor": "C_M_tensor"}
#: Signature of the pruned kernels ``*_no_kns``: the closed forms with k_ns = 0 substituted, so a
#: scene with no normal-tangential coupling evaluates none of its terms (issue: skip what is not needed).
ARGS_K0 = ("k_n", "k_s", "l", "N_p")
#: From this argument on, generated modules evaluate ive(nu, x) by its large-argument expansion
#: (4 terms: the next is below 1e-30 relative there) since scipy.special.ive returns NaN from 2**30 on.
IVE_ASYMPTOTIC_FROM = 1e8
#: Parameter sets per chunk in the generated functions (``grainmech bench derive`` measures it).
CHUNK = 1024


class Ive(sp.Function):
    """Exponentially scaled modified Bessel function ``ive(nu, x) = I_nu(x) exp(-|x|)`` (scipy.special.ive)."""

    nargs = 2


def bessel_to_ive(expr: sp.Expr) -> sp.Expr:
    """Write ``besseli(nu, x)`` as ``Ive(nu, x) exp(|x|)`` so that ratios ``I_m/I_0`` cancel the exponentials.

    ``I_m(kappa)/I_0(kappa)`` then prints as ``ive(m, kappa)/ive(0, kappa)``, which stays finite
    where ``iv`` overflows (kappa > ~700) and keeps full relative precision.
    """
    expr = sp.sympify(expr)
    if not expr.has(sp.besseli):
        return expr
    return sp.powsimp(expr.replace(sp.besseli, lambda nu, x: Ive(nu, x) * sp.exp(sp.Abs(x))), combine="exp")


class GrainmechPrinter(NumPyPrinter):
    """NumPyPrinter writing ``np.`` for numpy, ``scipy.special.ive`` for Bessel I, recording imports.

    ``module_imports`` (inherited) maps each module to the names used from it; :meth:`imports`
    turns it into the import statements the template writes at the module head.
    """

    #: Printer settings: part of every generated module's inputs hash.
    SETTINGS = {"fully_qualified_modules": True, "standard": "python3", "precision": 17,
                "inline": True, "strict": True, "allow_unknown_functions": False}
    #: Import aliases.
    ALIASES = {"numpy": "np"}

    def __init__(self):
        super().__init__(dict(self.SETTINGS))
        self.uses_ive = False

    def _module_format(self, fqn, register=True):
        module, _, name = fqn.rpartition(".")
        root = module.split(".")[0]
        if root in self.ALIASES:
            if register:
                self.module_imports[root].add(fqn[len(root) + 1:])
            return self.ALIASES[root] + fqn[len(root):]
        return super()._module_format(fqn, register)

    def _print_Ive(self, expr):
        # _ive is scipy.special.ive with its large-argument expansion where scipy returns NaN
        # (x >= 2**30); the template defines it whenever scipy.special is imported
        nu, x = expr.args
        self.uses_ive = True
        self._module_format('scipy.special.ive')
        return f"_ive({self._print(nu)}, {self._print(x)})"

    def _print_besseli(self, expr):
        return self._print(bessel_to_ive(expr))

    def require(self, *fqns: str) -> None:
        """Record names the template itself uses (``np.zeros``, ``np.broadcast``, ...)."""
        for fqn in fqns:
            self._module_format(fqn)

    def imports(self) -> list[dict]:
        """``[{"module": "numpy", "alias": "np"}, ...]``, sorted, for the template."""
        return [{"module": m, "alias": self.ALIASES.get(m)} for m in sorted(self.module_imports)]


# --------------------------------------------------------------------------- specs

@dataclass(frozen=True)
class FunctionSpec:
    """One generated function: its name, signature, docstring and entries ``index -> expr``."""

    name: str
    doc: str
    args: tuple[str, ...]
    shape: tuple[int, ...]
    entries: tuple[tuple[tuple[int, ...], sp.Expr], ...]


@dataclass(frozen=True)
class ModuleSpec:
    """Everything that determines a generated module's text (and its inputs hash).

    ``harmonics`` says where ``a2..b6`` come from inside the functions: ``"none"`` (substituted
    away), ``"arguments"`` (keyword-only arguments defaulting to 0), ``"constants"`` (baked
    numeric values, ``harmonic_values``) or ``"trapezoid"`` (computed at call time from the
    printed density ``xi_expr`` in ``t`` and ``params``).
    """

    name: str
    command: str
    title: str
    description: str
    density_kind: str
    density_text: str
    functions: tuple[FunctionSpec, ...]
    params: tuple[str, ...] = ()
    harmonics: str = "none"
    harmonic_values: tuple[float, ...] = ()
    xi_expr: sp.Expr | None = None
    normalize: bool = False
    extra: dict = field(default_factory=dict)


def _entries(a) -> tuple[tuple[tuple[int, ...], sp.Expr], ...]:
    arr = np.asarray(a, dtype=object) if not isinstance(a, sp.MatrixBase) else np.array(a.tolist(), dtype=object)
    out = []
    for idx in np.ndindex(arr.shape):
        e = sp.sympify(arr[idx])
        if e != 0:
            out.append((tuple(int(i) for i in idx), e))
    return tuple(out)


FUNCTION_DOCS = {
    "C_M": "Eqs. (29), (35): C^M as the 3x3 matrix over (11, 22, 12) acting on (e11, e22, 2 e12).\n\n"
           "The matrix of the minor-symmetric projection of ``l^2 N_p <K_ik n_j n_l>`` (``grainmech.derive.notation``).",
    "C_m": "Eqs. (30), (36): C^m as the 4x4 matrix over (11, 22, 12, 21) acting on gamma_ij.",
    "A_g": "Eqs. (31a), (37): A^g as the 8x8 matrix, rows (ijk), columns (lmn), order 111..222.",
    "A_u": "Eqs. (31b), (37): A^u as the 8x8 matrix, rows (ijk), columns (lmn), order 111..222.",
    "C_M_tensor": "Eq. (29): the full-index (unsymmetrised) C^M_ijkl = l^2 N_p <K_ik n_j n_l>, [2, 2, 2, 2].",
    "A_g_tensor": "Eq. (31a): the full-index A^g_ijklmn = (l^4 N_p / 4) <K_il n_j n_k n_m n_n>, [2]*6.",
    "A_u_tensor": "Eq. (31b): the full-index A^u_ijklmn = l^2 N_p <G e_lm3 e_ij3 n_k n_n>, [2]*6.",
}


def function_specs(cf: tensors.ClosedForms) -> tuple[FunctionSpec, ...]:
    """The eight generated functions of one set of closed forms, in module order."""
    mats = cf.matrices()
    parts = [("C_M", ARGS_K, mats["C_M"], (3, 3)), ("C_m", ARGS_K, mats["C_m"], (4, 4)),
             ("A_g", ARGS_K, mats["A_g"], (8, 8)), ("A_u", ARGS_U, mats["A_u"], (8, 8)),
             ("C_M_tensor", ARGS_K, cf.C_tensor, (2,) * 4),
             ("A_g_tensor", ARGS_K, cf.A_g_tensor, (2,) * 6), ("A_u_tensor", ARGS_U, cf.A_u_tensor, (2,) * 6)]
    specs = [FunctionSpec(name, FUNCTION_DOCS[name], args, shape, _entries(a)) for name, args, a, shape in parts]
    # pruned kernels: k_ns = 0 substituted before printing, so their terms are never computed
    kns = tensors.k_ns
    for name, a, shape in (("C_M", mats["C_M"], (3, 3)), ("C_m", mats["C_m"], (4, 4)), ("A_g", mats["A_g"], (8, 8))):
        pruned = a.subs(kns, 0)
        doc = FUNCTION_DOCS[name] + "\n\nPruned kernel: the same closed form with k_ns = 0 substituted (no k_ns terms)."
        specs.append(FunctionSpec(f"{name}_no_kns", doc, ARGS_K0, shape, _entries(pruned)))
    return tuple(specs)


@lru_cache(maxsize=None)
def fourier_forms() -> tensors.ClosedForms:
    """Closed forms in the symbols a2..b6 (cached for the run)."""
    return tensors.closed_forms(None)


@lru_cache(maxsize=None)
def isotropic_forms() -> tensors.ClosedForms:
    """Closed forms of the isotropic density (cached for the run)."""
    return tensors.closed_forms(tensors.isotropic_harmonics())


PACKAGE_COMMAND = "grainmech derive"

ISOTROPIC_DESCRIPTION = """\
The density of contact directions is uniform, xi(t) = 1/(2 pi) (eq. 17a), and the
directional averages of eqs. (29)-(31) are done exactly (``grainmech.derive.average``): these are the
closed forms of eqs. (35)-(37).  With n = (cos t, sin t), s = (-sin t, cos t) (eq. 28) and
K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j) (eq. 34), one set
(k_n, k_s, k_ns) per kind M, m, g, and the moment stiffness G for A^u."""

FOURIER_DESCRIPTION = """\
The density of contact directions is written in its Fourier form (eq. 17a generalised)

    xi(t) = (1/2pi) [1 + sum_m (a_m cos m t + b_m sin m t)],  a_m = 2 int xi cos(m t) dt,
                                                              b_m = 2 int xi sin(m t) dt,

and the keyword-only arguments a2, b2, a4, b4, a6, b6 (default 0: isotropic) are its
harmonics of order 2, 4, 6.  These closed forms are exact for *every* normalised density, not
an approximation: the integrands of eqs. (29)-(31) are even trigonometric polynomials of degree
<= 6 (K n n has degree 4, K n n n n degree 6, n n degree 2; each a product of an even number of
cos t / sin t factors), so by orthogonality only the constant and the harmonics 2, 4, 6 of xi
survive the integral; odd harmonics and harmonics above 6 never contribute.  With
n = (cos t, sin t), s = (-sin t, cos t) (eq. 28) and
K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j) (eq. 34)."""


def isotropic_spec() -> ModuleSpec:
    """The committed module ``generated/closed_forms_2d.py``."""
    return ModuleSpec(
        name="closed_forms_2d", command=PACKAGE_COMMAND,
        title="Closed forms of eqs. (29)-(31), Misra & Poorsolhjouy (2015) Appendix I, isotropic density.",
        description=ISOTROPIC_DESCRIPTION, density_kind="isotropic", density_text="1/(2*pi)",
        functions=function_specs(isotropic_forms()))


def fourier_spec() -> ModuleSpec:
    """The committed module ``generated/fourier_2d.py``."""
    return ModuleSpec(
        name="fourier_2d", command=PACKAGE_COMMAND,
        title="Closed forms of eqs. (29)-(31), Misra & Poorsolhjouy (2015) Appendix I, any density "
              "(even Fourier form, exact).",
        description=FOURIER_DESCRIPTION, density_kind="fourier",
        density_text="(1/(2*pi))*(1 + a2*cos(2*t) + b2*sin(2*t) + a4*cos(4*t) + b4*sin(4*t) + a6*cos(6*t) + b6*sin(6*t))",
        functions=function_specs(fourier_forms()), harmonics="arguments")


# --------------------------------------------------------------------------- printing

@dataclass
class _Printed:
    name: str
    doc: str
    args: tuple[str, ...]
    kwargs: list[dict]
    shape: tuple[int, ...]
    arrays: tuple[str, ...]
    harmonics_call: bool
    cse: list[tuple[str, str]]
    assignments: list[tuple[str, str]]


def _print_function(f: FunctionSpec, spec: ModuleSpec, printer: GrainmechPrinter) -> _Printed:
    exprs = [bessel_to_ive(e) for _, e in f.entries]
    free = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
    uses_harmonics = any(s in free for s in FOURIER_SYMBOLS)
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_c"), order="canonical")
    kwargs: list[dict] = []
    if spec.harmonics == "arguments":
        kwargs = [{"name": str(s), "default": "0.0"} for s in FOURIER_SYMBOLS]
    if spec.harmonics in ("trapezoid",) or (spec.harmonics == "none" and spec.params):
        kwargs = [{"name": p, "default": None} for p in spec.params]
    arrays = f.args + tuple(k["name"] for k in kwargs)
    return _Printed(
        name=f.name, doc=f.doc, args=f.args, kwargs=kwargs, shape=f.shape, arrays=arrays,
        harmonics_call=spec.harmonics in ("trapezoid", "constants") and uses_harmonics,
        cse=[(printer.doprint(s), printer.doprint(e)) for s, e in replacements],
        assignments=[(", ".join(str(i) for i in idx), printer.doprint(e))
                     for (idx, _), e in zip(f.entries, reduced)],
    )


def _environment() -> Environment:
    return Environment(loader=PackageLoader("grainmech.derive", "templates"), undefined=StrictUndefined,
                       keep_trailing_newline=True)


def inputs_hash(spec: ModuleSpec, template_source: str) -> str:
    """sha256 of a module's inputs: density, template source, printer settings, expressions' srepr."""
    payload = {
        "module": spec.name, "density": {"kind": spec.density_kind, "text": spec.density_text},
        "params": list(spec.params), "harmonics": spec.harmonics,
        "harmonic_values": [repr(float(v)) for v in spec.harmonic_values],
        "xi": sp.srepr(spec.xi_expr) if spec.xi_expr is not None else None,
        "normalize": spec.normalize, "n_trapezoid": N_TRAPEZOID if spec.harmonics == "trapezoid" else None,
        "template": template_source,
        "printer": {"class": GrainmechPrinter.__name__, "settings": GrainmechPrinter.SETTINGS,
                    "aliases": GrainmechPrinter.ALIASES, "cse": {"symbols": "_c", "order": "canonical"}},
        "functions": [{"name": f.name, "args": list(f.args), "shape": list(f.shape),
                       "entries": [[list(i), sp.srepr(e)] for i, e in f.entries]} for f in spec.functions],
        "extra": spec.extra,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def render(spec: ModuleSpec) -> str:
    """The text of one generated module."""
    env = _environment()
    template = env.get_template(TEMPLATE)
    source = env.loader.get_source(env, TEMPLATE)[0]
    printer = GrainmechPrinter()
    printer.require("numpy.asarray", "numpy.zeros", "numpy.broadcast_shapes", "numpy.broadcast_to", "numpy.prod")
    functions = [_print_function(f, spec, printer) for f in spec.functions]
    xi_code = None
    if spec.harmonics == "trapezoid":
        printer.require("numpy.linspace", "numpy.pi", "numpy.cos", "numpy.sin", "numpy.broadcast_to")
        xi_code = printer.doprint(bessel_to_ive(spec.xi_expr))
    return template.render(
        spec=spec, functions=functions, imports=printer.imports(), hash=inputs_hash(spec, source),
        all_names=[f.name for f in spec.functions] + list(FUNCTION_ALIASES),
        aliases=FUNCTION_ALIASES, xi_code=xi_code, n_trapezoid=N_TRAPEZOID,
        harmonic_names=tuple(str(s) for s in FOURIER_SYMBOLS),
        harmonic_values=[repr(float(v)) for v in spec.harmonic_values], uses_ive=printer.uses_ive, chunk=CHUNK,
        ive_switch=repr(IVE_ASYMPTOTIC_FROM),
    )


def header_hash(text: str) -> str | None:
    """The ``# inputs sha256:`` value of a generated module's text, or None."""
    for line in text.splitlines()[:60]:
        if line.startswith("# inputs sha256: "):
            return line.split(": ", 1)[1].strip()
    return None


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory and ``os.replace``."""
    from grainmech.atomic import atomic_write_text

    atomic_write_text(path, text)


def package_modules() -> dict[str, str]:
    """``{file name: text}`` of the committed modules of ``generated/``."""
    from grainmech.derive import continuum  # plane-wave dispersion: its own template, this printer and hash

    out = {f"{spec.name}.py": render(spec) for spec in (isotropic_spec(), fourier_spec())}
    out[f"{continuum.MODULE}.py"] = continuum.render()
    return out


# --------------------------------------------------------------------------- a user's density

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
    try:
        h = d.harmonics()
    except ValueError:
        h = None  # free parameters and no exact harmonics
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
            notes.append(f"xi >= 0 (eq. 17a) only where {D._pretty(cond)}; the module does not check this")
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
    sub = lambda e: sp.expand(sp.sympify(e).xreplace(subs))  # noqa: E731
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
Density of contact directions (eq. 17a), as given to ``grainmech derive --xi``:

    xi(t) = {text}{normalised}

{how}
The closed forms are those of ``generated/fourier_2d.py`` (eqs. 29-31 in the harmonics a2..b6 of
xi, exact for every density: the integrands are even trigonometric polynomials of degree <= 6)
{subst}.  n = (cos t, sin t), s = (-sin t, cos t) (eq. 28),
K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j) (eq. 34).
{params}{notes}"""


def density_spec(text: str, name: str, command: str, normalize: bool = False, report=None) -> ModuleSpec:
    """The module ``NAME.py`` of a user density (``grainmech derive --xi TEXT --name NAME``)."""
    u = analyse_density(text, normalize, report)
    params_doc = ""
    if u.params:
        params_doc = ("\nEvery function takes the density's free parameters as keyword-only arguments: "
                      + ", ".join(u.params) + " (arrays broadcast with the other arguments).\n")
    notes_doc = "".join(f"\nNote: {n}" for n in u.notes)
    if u.method == "exact" and not u.params:
        how = ("Its harmonics are exact (sympy, ``grainmech.derive.density``) and have no free parameter: they are "
               "evaluated to double precision (30 digits, then rounded) and baked in as HARMONICS, so these "
               "functions are exact up to rounding.")
        subst = "evaluated at the constants HARMONICS"
    elif u.method == "exact":
        how = ("Its harmonics are exact (sympy, ``grainmech.derive.density``) and are substituted into the Fourier "
               "forms, so these functions are exact too.")
        subst = "with the exact harmonics substituted"
        if any(e.has(Ive) for e in _harmonic_subs(u).values()):
            how += ("\nBessel functions I_nu are evaluated as exponentially scaled ``scipy.special.ive`` "
                    "(ratios I_m/I_0 as ive(m)/ive(0): no overflow for large arguments), so this module "
                    "imports scipy.special; the two committed modules of generated/ are numpy-only.")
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
        text=text, normalised="\n\nnormalised (--normalize) to integrate to 1." if normalize else "",
        how=how, subst=subst, params=params_doc, notes=notes_doc).rstrip()
    if u.method == "exact" and u.params:
        cf = substituted_forms(_harmonic_subs(u))
        harmonics, values, xi_expr = "none", (), None
    elif u.method in ("exact", "numeric"):
        cf = fourier_forms()
        harmonics, xi_expr = "constants", None
        values = tuple(float(sp.N(u.harmonics.coeffs.get(s, 0), 30)) for s in FOURIER_SYMBOLS)
    else:
        cf = fourier_forms()
        harmonics, values, xi_expr = "trapezoid", (), u.density.expr
    return ModuleSpec(
        name=name, command=command,
        title=f"Closed forms of eqs. (29)-(31), Misra & Poorsolhjouy (2015) Appendix I, for xi(t) = {text}.",
        description=description, density_kind=f"expression/{u.method}", density_text=text,
        functions=function_specs(cf), params=u.params, harmonics=harmonics, harmonic_values=values,
        xi_expr=xi_expr, normalize=normalize,
        extra={"error_bound": repr(float(u.harmonics.error_bound)) if u.harmonics is not None else None})
