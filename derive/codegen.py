"""Print the closed forms of eqs. (29)-(31) as numpy modules and render them with jinja2.

The three stages stay apart (pystencils / devito style):

1. derive: :func:`grainmech.derive.tensors.closed_forms` gives the matrices of eqs. (35)-(37)
   and the full-index tensors of eqs. (29)-(31) as sympy expressions;
2. print: :class:`GrainmechPrinter`, a :class:`sympy.printing.numpy.NumPyPrinter`
   subclass, prints every expression (after :func:`sympy.cse` over all entries of one
   function) and records the modules it needs in ``module_imports``;
3. render: the jinja2 template ``templates/module.tmpl.py`` lays the statements out and
   writes the recorded imports at the module head.

One pipeline serves 2-D and 3-D: a :class:`ModuleSpec` says its dimension, which selects the
kernel layout (:data:`KERNELS`) and the docstring's paragraph on shapes (:data:`SHAPES_DOC`); the
2-D and 3-D specs are built by ``grainmech.derive.codegen_2d`` and ``grainmech.derive.codegen_3d``.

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
import inspect
import itertools
import json
import keyword
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp
from jinja2 import Environment, PackageLoader, StrictUndefined

from grainmech.derive import numerics
from grainmech.derive.average import EVEN_ORDERS, HARMONIC_SYMBOLS
from grainmech.derive.printer import GrainmechPrinter, Ive, bessel_to_ive  # noqa: F401  (public here too)

#: Template of every generated module.
TEMPLATE = "module.tmpl.py"
#: Names a generated module uses for itself; a density parameter may not take them.
RESERVED_NAMES = frozenset({"k_n", "k_s", "k_ns", "G", "l", "N_p", "t", "np", "scipy", "out", "xi",
                            "batch", "total", "m", "_T", "_N_TRAPEZOID", "HARMONICS", "harmonics", "_xi",
                            "ive", "IVE_ASYMPTOTIC_FROM", "DENSITY", "COMMAND", "NOTES"}
                           | {str(s) for pair in HARMONIC_SYMBOLS.values() for s in pair})
#: The Fourier harmonics of the generated Fourier module, in signature order.
FOURIER_SYMBOLS: tuple[sp.Symbol, ...] = tuple(s for m in EVEN_ORDERS for s in HARMONIC_SYMBOLS[m])
#: Points of the trapezoid rule of user modules without exact harmonics (call-time quadrature).
N_TRAPEZOID = 256

#: Generated names that are the same function: eq. (30) is formally eq. (29) (Appendix I), so the
#: full-index C^m is C^M's tensor, printed once.
FUNCTION_ALIASES = {"C_m_tensor": "C_M_tensor"}
#: Longest module name ``grainmech derive --name`` accepts (file names stay far below 255 bytes).
MAX_MODULE_NAME = 100
#: Modules a generated module must never shadow when its folder is on sys.path.
SHADOWED = frozenset(sys.stdlib_module_names) | {"numpy", "scipy", "sympy", "jinja2", "grainmech", "mpmath"}
#: Parameter sets per chunk in the generated functions (``grainmech bench derive`` measures it; in 3-D
#: 1024 was the fastest of 256, 1024, 4096 for all four tensors at 1e5 sets, ``runtime/bench/closed_forms_3d.py``).
CHUNK = 1024

#: How a module's kernels fill their output, per dimension: ``"entries"`` assigns each non-zero entry
#: (2-D: at most 64 entries a function); ``"table"`` computes each distinct entry once and scatters
#: them with one ``np.take`` (3-D: 729 entries of A_g share 70 distinct values by symmetry).
KERNELS = {2: "entries", 3: "table"}
#: The module docstring's paragraph on shapes and index orders, per dimension.
SHAPES_DOC = {
    2: """\
Every function takes numbers or arrays that broadcast together and returns a float array of
shape ``np.broadcast(*arguments).shape + shape``: ``C_M`` [..., 3, 3], ``C_m`` [..., 4, 4],
``A_g``, ``A_u`` [..., 8, 8] (index orders of ``grainmech.derive.notation``: (11, 22, 12) with strain
(e11, e22, 2 e12); (11, 22, 12, 21); rows (ijk), columns (lmn), 111..222), and the full-index
tensors ``C_M_tensor``, ``C_m_tensor`` [..., 2, 2, 2, 2], ``A_g_tensor``, ``A_u_tensor``
[..., 2, 2, 2, 2, 2, 2] (indices 0-based).""",
    3: """\
Every function takes numbers or arrays that broadcast together and returns a float array of
shape ``np.broadcast(*arguments).shape + shape``: ``C_M`` [..., 6, 6] (Voigt order 11, 22, 33,
23, 13, 12 acting on (e11, e22, e33, 2 e23, 2 e13, 2 e12)), ``C_m`` [..., 9, 9] (order 11, 22,
33, 23, 13, 12, 32, 31, 21), ``A_g``, ``A_u`` [..., 27, 27] (rows (ijk), columns (lmn), order
111, 112, ..., 333), and the full-index tensors ``C_M_tensor``, ``C_m_tensor`` [..., 3, 3, 3, 3],
``A_g_tensor``, ``A_u_tensor`` [..., 3, 3, 3, 3, 3, 3] (indices 0-based; index orders of
``grainmech.derive.notation_3d``).  The contact stiffness is the 3-D form of eq. 34,
K_ij = k_n n_i n_j + k_s (delta_ij - n_i n_j) (no k_ns in 3-D: ``grainmech.derive.tensors_3d``), the
rotational stiffness G_pq = G (delta_pq - n_p n_q) + G_t n_p n_q.""",
}
#: The comment on ``CHUNK`` in a module, per kernel layout.
CHUNK_DOC = {
    "entries": "#: Sets per chunk: each function evaluates its batch in chunks of this many parameter sets, so\n"
               "#: the common subexpressions stay in cache (a whole 1e6-set batch makes every one a 8 MB array).",
    "table": "#: Sets per chunk: each function evaluates its batch in chunks of this many parameter sets, so\n"
             "#: the common subexpressions and the table of distinct entries stay in cache.",
}
#: numpy names the template itself uses, per kernel layout.
_TEMPLATE_NUMPY = {
    "entries": ("numpy.asarray", "numpy.zeros", "numpy.broadcast_shapes", "numpy.broadcast_to", "numpy.prod"),
    "table": ("numpy.asarray", "numpy.empty", "numpy.broadcast_shapes", "numpy.broadcast_to", "numpy.prod",
              "numpy.take", "numpy.array", "numpy.intp"),
}


# --------------------------------------------------------------------------- specs

@dataclass(frozen=True)
class FunctionSpec:
    """One generated function: its name, signature, docstring and entries ``index -> expr``."""

    name: str
    doc: str
    args: tuple[str, ...]
    shape: tuple[int, ...]
    entries: tuple[tuple[tuple[int, ...], sp.Expr], ...]
    #: False for a function of its own arguments only (the harmonic basis ``Y``): no density parameters
    takes_params: bool = True


@dataclass(frozen=True)
class ModuleSpec:
    """Everything that determines a generated module's text (and its inputs hash).

    ``harmonics`` says where ``a2..b6`` come from inside the functions: ``"none"`` (substituted
    away), ``"arguments"`` (keyword-only arguments defaulting to 0), ``"constants"`` (baked
    numeric values, ``harmonic_values``), ``"exact"`` (the exact expressions ``harmonic_exprs`` in
    ``params``, evaluated at call time) or ``"trapezoid"`` (computed at call time from the
    printed density ``xi_expr`` in ``t`` and ``params``).  ``extra["reshapes"]`` (name -> matrix
    function) adds functions that reshape a matrix to its full-index tensor; ``extra["coefficients"]``
    names the module's harmonic coefficients (``COEFFICIENTS``).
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
    #: ``harmonics == "exact"``: a2..b6 as exact expressions in ``params`` (evaluated at call time)
    harmonic_exprs: tuple = ()
    #: ``(NAME, text)``: user text (the density as typed, the command) written only as ``NAME = repr(text)``
    data: tuple[tuple[str, str], ...] = ()
    #: dimension of the closed forms: selects the kernel layout (:data:`KERNELS`) and the shapes paragraph
    dim: int = 2
    #: default of the keyword-only density parameters (``harmonics == "none"``): None (required) or a literal
    param_default: str | None = None


def matrix_entries(a) -> tuple[tuple[tuple[int, ...], sp.Expr], ...]:
    arr = np.asarray(a, dtype=object) if not isinstance(a, sp.MatrixBase) else np.array(a.tolist(), dtype=object)
    out = []
    for idx in np.ndindex(arr.shape):
        e = sp.sympify(arr[idx])
        if e != 0:
            out.append((tuple(int(i) for i in idx), e))
    return tuple(out)


PACKAGE_COMMAND = "grainmech derive"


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
    #: kernel layout "entries": (index, code) of each non-zero entry
    assignments: list[tuple[str, str]] = field(default_factory=list)
    #: kernel layout "table": (column, code) of each distinct entry, and entry -> column (0: zero)
    values: list[tuple[int, str]] = field(default_factory=list)
    map: list[int] = field(default_factory=list)


def _kwargs(f: FunctionSpec, spec: ModuleSpec) -> list[dict]:
    if spec.harmonics == "arguments":
        return [{"name": str(s), "default": "0.0"} for s in FOURIER_SYMBOLS]
    if spec.harmonics in ("trapezoid", "exact", "none") and f.takes_params:
        return [{"name": p, "default": spec.param_default} for p in spec.params]
    return []


def print_function(f: FunctionSpec, spec: ModuleSpec, printer: GrainmechPrinter, kernel: str = "entries") -> _Printed:
    exprs = [bessel_to_ive(e) for _, e in f.entries]
    free = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
    uses_harmonics = any(s in free for s in FOURIER_SYMBOLS)
    kwargs = _kwargs(f, spec)
    out = _Printed(name=f.name, doc=f.doc, args=f.args, kwargs=kwargs, shape=f.shape,
                   arrays=f.args + tuple(k["name"] for k in kwargs),
                   harmonics_call=spec.harmonics in ("trapezoid", "constants", "exact") and uses_harmonics, cse=[])
    if kernel == "entries":
        replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_c"), order="canonical")
        out.assignments = [(", ".join(str(i) for i in idx), printer.doprint(e))
                           for (idx, _), e in zip(f.entries, reduced)]
    else:
        # entries equal by symmetry (the same expression) share one column of the value table:
        # CSE and printing see each distinct expression once
        column: dict[sp.Expr, int] = {}
        for e in exprs:
            column.setdefault(e, len(column) + 1)
        replacements, reduced = sp.cse(list(column), symbols=sp.numbered_symbols("_c"), order="canonical")
        index = {idx: k for k, idx in enumerate(itertools.product(*(range(d) for d in f.shape)))}
        out.map = [0] * len(index)
        for (idx, _), e in zip(f.entries, exprs):
            out.map[index[idx]] = column[e]
        out.values = [(k + 1, printer.doprint(e)) for k, e in enumerate(reduced)]
    out.cse = [(printer.doprint(s), printer.doprint(e)) for s, e in replacements]
    return out


def environment() -> Environment:
    return Environment(loader=PackageLoader("grainmech.derive", "templates"), undefined=StrictUndefined,
                       keep_trailing_newline=True)


def inputs_hash(spec: ModuleSpec, template_source: str) -> str:
    """sha256 of a module's inputs: density, template source, printer settings, expressions' srepr.

    ``srepr`` is computed once per distinct expression (the 729 entries of a 3-D ``A_g`` have 70
    distinct ones; ``srepr`` of each costs milliseconds)."""
    memo: dict[sp.Expr, str] = {}

    def srepr(e):
        if e not in memo:
            memo[e] = sp.srepr(e)
        return memo[e]

    payload = {
        "module": spec.name, "density": {"kind": spec.density_kind, "text": spec.density_text},
        "params": list(spec.params), "harmonics": spec.harmonics,
        "harmonic_values": [repr(float(v)) for v in spec.harmonic_values],
        "xi": sp.srepr(spec.xi_expr) if spec.xi_expr is not None else None,
        "harmonic_exprs": [sp.srepr(e) for e in spec.harmonic_exprs],
        "normalize": spec.normalize, "n_trapezoid": N_TRAPEZOID if spec.harmonics == "trapezoid" else None,
        "dim": spec.dim, "param_default": spec.param_default,
        "template": template_source,
        "printer": {"class": GrainmechPrinter.__name__, "settings": GrainmechPrinter.SETTINGS,
                    "aliases": GrainmechPrinter.ALIASES, "cse": {"symbols": "_c", "order": "canonical"}},
        "functions": [{"name": f.name, "args": list(f.args), "shape": list(f.shape), "takes_params": f.takes_params,
                       "entries": [[list(i), srepr(e)] for i, e in f.entries]} for f in spec.functions],
        "extra": spec.extra, "data": [list(d) for d in spec.data],
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def template_source(name: str = TEMPLATE) -> str:
    """The source of ``templates/NAME`` and of the templates it imports (part of every module's inputs hash)."""
    from jinja2 import meta

    env = environment()
    source = env.loader.get_source(env, name)[0]
    parts = [source] + [template_source(ref) for ref in sorted(meta.find_referenced_templates(env.parse(source)))]
    return "\n".join(parts)


#: Title, description and command of a module are project text, never user text: printable ASCII
#: lines without backslashes or triple quotes (user text goes into ``ModuleSpec.data``).
_PROJECT_TEXT = re.compile(r"[ -~\n]*\Z")


def is_plain_text(text: str, multiline: bool = False) -> bool:
    """``text`` can stand in a module's docstring or header comment as it is: printable ASCII without
    backslashes or triple quotes, on one line unless ``multiline``."""
    return bool(_PROJECT_TEXT.match(text)) and '"""' not in text and "\\" not in text and (multiline or "\n" not in text)


def _check_project_text(spec: ModuleSpec) -> None:
    for what, text in (("title", spec.title), ("description", spec.description), ("command", spec.command)):
        if not is_plain_text(text, multiline=what == "description"):
            raise ValueError(f"internal error: the {what} of module {spec.name!r} is not plain project text; "
                             "user text belongs in ModuleSpec.data")
    for name, text in spec.data:
        if not (name.isidentifier() and name.isupper()) or not isinstance(text, str):
            raise ValueError(f"internal error: module data {name!r} must be an upper-case name and a string")


def check_module_name(name: str) -> str:
    """``name`` if it can name a generated module ``NAME.py``; else ValueError saying why.

    An ASCII identifier that is not a keyword, at most :data:`MAX_MODULE_NAME` characters, and not
    the name of a module it would shadow when imported (the standard library, numpy, scipy, ...).
    """
    if not isinstance(name, str) or not name.isascii() or not name.isidentifier() or keyword.iskeyword(name):
        raise ValueError(f"module name {name!r} is not a Python identifier (ASCII letters, digits, underscores; "
                         "not starting with a digit; not a keyword)")
    if len(name) > MAX_MODULE_NAME:
        raise ValueError(f"module name is {len(name)} characters long; at most {MAX_MODULE_NAME} are accepted")
    if name in SHADOWED:
        raise ValueError(f"module name {name!r} would shadow the module {name!r} of Python or a dependency "
                         "wherever the folder is on sys.path; choose another name")
    return name


def render(spec: ModuleSpec) -> str:
    """The text of one generated module, 2-D or 3-D (compiled once here, so a broken module is never written)."""
    _check_project_text(spec)
    env = environment()
    template = env.get_template(TEMPLATE)
    kernel = KERNELS[spec.dim]
    printer = GrainmechPrinter()
    printer.require(*_TEMPLATE_NUMPY[kernel])
    functions = [print_function(f, spec, printer, kernel) for f in spec.functions]
    by_name = {f.name: f for f in functions}
    reshapes = [{"name": name, "target": target, "args": by_name[target].args, "kwargs": by_name[target].kwargs,
                 "shape": (spec.dim,) * 6, "rows": spec.dim ** 3, "dim": spec.dim, "doc": spec.extra["docs"][name]}
                for name, target in spec.extra.get("reshapes", {}).items()]
    aliases = {a: f for a, f in FUNCTION_ALIASES.items() if f in by_name}
    xi_code = None
    harmonic_code = [printer.doprint(bessel_to_ive(e)) for e in spec.harmonic_exprs]
    if spec.harmonics == "exact":
        printer.require("numpy.broadcast", "numpy.broadcast_to")
    if spec.harmonics == "trapezoid":
        printer.require("numpy.linspace", "numpy.pi", "numpy.cos", "numpy.sin", "numpy.broadcast_to")
        xi_code = printer.doprint(bessel_to_ive(spec.xi_expr))
    text = template.render(
        spec=spec, functions=functions, imports=printer.imports(), hash=inputs_hash(spec, template_source()),
        all_names=[f.name for f in spec.functions] + [r["name"] for r in reshapes] + list(aliases),
        aliases=aliases, reshapes=reshapes, kernel=kernel, shapes_doc=spec.extra.get("shapes_doc", SHAPES_DOC[spec.dim]),
        chunk_doc=CHUNK_DOC[kernel], allocate="zeros" if kernel == "entries" else "empty",
        coefficient_names=spec.extra.get("coefficients", ()),
        xi_code=xi_code, harmonic_code=harmonic_code, n_trapezoid=N_TRAPEZOID,
        harmonic_names=tuple(str(s) for s in FOURIER_SYMBOLS),
        harmonic_values=[repr(float(v)) for v in spec.harmonic_values], uses_ive=printer.uses_ive, chunk=CHUNK,
        ive_switch=repr(numerics.IVE_ASYMPTOTIC_FROM), ive_source=inspect.getsource(numerics.ive).rstrip(),
        data=[(name, repr(text)) for name, text in spec.data],
    )
    compile(text, f"{spec.name}.py", "exec")   # SyntaxError here is a bug of the generator, never the user's
    return text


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
    from grainmech.derive import codegen_2d, codegen_3d  # the specs of each dimension (they import this module)
    from grainmech.derive import continuum  # plane-wave dispersion: its own template, this printer and hash
    from grainmech.derive import cosserat  # the Cosserat continuum's plane waves (the dispersion template)
    from grainmech.derive import cosserat_3d  # its 3-D sibling for sphere assemblies (the same template)
    from grainmech.derive import longwave  # the consistent long-wave closed form (k^4 terms of delta)

    out = codegen_2d.package_modules()
    out.update(codegen_3d.package_modules())
    out[f"{continuum.MODULE}.py"] = continuum.render()
    out[f"{cosserat.MODULE}.py"] = cosserat.render()
    out[f"{cosserat_3d.MODULE}.py"] = cosserat_3d.render()
    out[f"{longwave.MODULE}.py"] = longwave.render()
    return out


#: Entry points of the user-density analysis (grainmech.derive.user_density), reachable here too.
_USER_DENSITY_NAMES = ("UserDensity", "analyse_density", "density_forms", "density_spec", "substituted_forms")
#: The 2-D specs (grainmech.derive.codegen_2d), reachable here too.
_SPEC_2D_NAMES = ("ARGS_K", "ARGS_U", "ARGS_K0", "FUNCTION_DOCS", "function_specs", "fourier_forms", "isotropic_forms",
                  "ISOTROPIC_DESCRIPTION", "FOURIER_DESCRIPTION", "isotropic_spec", "fourier_spec")


def __getattr__(name):
    # lazy: user_density and codegen_2d import this module, so they cannot be imported at the top
    if name in _USER_DENSITY_NAMES:
        from grainmech.derive import user_density

        return getattr(user_density, name)
    if name in _SPEC_2D_NAMES:
        from grainmech.derive import codegen_2d

        return getattr(codegen_2d, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
