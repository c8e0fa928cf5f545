"""``derive/codegen.py``, ``codegen_2d.py`` and ``codegen_3d.py`` by hand: small specs rendered in memory.

A mutant of the generator changes the committed generated/ modules, which ``grainmech derive --check`` sees
but a test of generated/ does not (it imports the committed text).  So these tests render small expressions
through the generator's public functions into source text in memory and then (a) check the text's documented
structure (the header naming the regenerating command and the inputs hash, imports limited to numpy, user text
only as a ``repr``) and (b) load the rendered source with ``compile``/``exec`` into a fresh namespace (the
project's own template output, never user text) and compare its numbers with the sympy expressions evaluated
here (``evalf`` at 30 digits, or ``sympy.lambdify`` on large batches), so a mutant that changes a printed
coefficient, an argument order, a shape or an index map is seen.  The full symbolic derivation is run only
where it is fast (the isotropic closed forms, under a second); the specs that take it are checked on stand-in
closed forms whose entries are written here.  Expected closed forms are the paper's eq. (35) and the Lame form
of the isotropic sphere, derived by hand in the comments.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import importlib.resources
import inspect
import json
import types

import jinja2
import numpy as np
import pytest
import scipy.special
import sympy as sp

from grainmech.derive import codegen, codegen_2d, codegen_3d, numerics, sphere, tensors, tensors_3d, user_density
from grainmech.derive.codegen import FunctionSpec, ModuleSpec
from grainmech.derive.printer import GrainmechPrinter

k_n, k_s, k_ns, l, N_p, G, G_t, e, t = sp.symbols("k_n k_s k_ns l N_p G G_t e t", real=True)
a2, b2, a4, b4, a6, b6 = codegen.FOURIER_SYMBOLS
ARGS = ("k_n", "k_s", "l", "N_p")

#: Relative bound of the rendered numpy code against 30-digit evalf: a handful of double roundings
#: (each <= 1.1e-16) on values of order 1; 1e-13 leaves room for the cancellation in (k_n - k_s)**2.
RTOL = 1e-13


def load(text: str, name: str = "hand") -> types.ModuleType:
    """The rendered source executed into a fresh module (the template's own output, not user text)."""
    module = types.ModuleType(name)
    exec(compile(text, f"{name}.py", "exec"), module.__dict__)
    return module


def spec(functions, name="hand", **kw) -> ModuleSpec:
    kw = {"command": "grainmech derive", "title": "Hand-made closed forms.",
          "description": "Small expressions of tests/test_codegen_by_hand.py.", "density_kind": "isotropic",
          "density_text": "1/(2*pi)", **kw}
    return ModuleSpec(name=name, functions=tuple(functions), **kw)


def evalf(expr, values: dict) -> float:
    return float(sp.sympify(expr).evalf(30, subs={sp.Symbol(k, real=True): sp.Float(v, 30) for k, v in values.items()}))


#: A 2x3 function with zero entries (0, 1) and (1, 0), a rational coefficient, sqrt, pi, exp and a shared
#: subexpression (k_n - k_s) that CSE factors out.
F_ENTRIES = {(0, 0): l**2 * N_p * (3 * k_n + k_s) / 8, (0, 2): sp.sqrt(2) * k_n * k_s / (k_n + k_s),
             (1, 1): sp.pi * l**4 * N_p * (k_n - k_s) / 16 + (k_n - k_s)**2,
             (1, 2): -sp.Rational(1, 3) * k_s**3 + sp.exp(-k_n) * (k_n - k_s)}


def F_spec(name="F"):
    return FunctionSpec(name, "A hand-made 2x3 function.", ARGS, (2, 3), tuple(F_ENTRIES.items()))


# --------------------------------------------------------------------------- matrix_entries

def test_matrix_entries_keeps_the_nonzero_entries_with_integer_indices_in_row_major_order():
    M = sp.Matrix([[k_n, 0], [0, 2]])
    assert codegen.matrix_entries(M) == (((0, 0), k_n), ((1, 1), sp.Integer(2)))
    arr = np.zeros((2, 1, 2), dtype=object)
    arr[1, 0, 0], arr[0, 0, 1] = 3, k_s - k_s + l
    out = codegen.matrix_entries(arr)
    assert out == (((0, 0, 1), l), ((1, 0, 0), sp.Integer(3)))
    assert all(type(i) is int for idx, _ in out for i in idx)
    assert all(isinstance(v, sp.Basic) for _, v in out)        # sympified: 3 is sp.Integer(3)
    assert codegen.matrix_entries([[0, 0], [0, 0]]) == ()
    assert codegen.matrix_entries([[1, 0]]) == (((0, 0), sp.Integer(1)),)


# --------------------------------------------------------------------------- the 2-D "entries" kernel

def test_a_2d_function_computes_its_entries_and_leaves_the_zeros():
    m = load(codegen.render(spec([F_spec()])))
    kn = np.array([[1.0], [2.5], [0.7]])                 # [3, 1]
    ks = np.array([0.3, 1.9])                            # [2]
    out = m.F(kn, ks, 1.3, 2.0)
    assert out.shape == (3, 2, 2, 3) and out.dtype == np.float64
    for i in range(3):
        for j in range(2):
            vals = {"k_n": kn[i, 0], "k_s": ks[j], "l": 1.3, "N_p": 2.0}
            for (r, c) in np.ndindex(2, 3):
                want = evalf(F_ENTRIES[(r, c)], vals) if (r, c) in F_ENTRIES else 0.0
                assert out[i, j, r, c] == pytest.approx(want, rel=RTOL, abs=0.0)
    # numbers: one parameter set, shape (2, 3)
    one = m.F(1.0, 0.5, 1.0, 1.0)
    assert one.shape == (2, 3) and one[0, 0] == pytest.approx(3.5 / 8, rel=RTOL)


def test_a_batch_of_several_chunks_is_evaluated_set_by_set():
    m = load(codegen.render(spec([F_spec()])))
    assert m.CHUNK == codegen.CHUNK == 1024
    n = 2 * m.CHUNK + 3                                   # three chunks, the last one of 3 sets
    kn = np.linspace(0.5, 3.0, n)
    ks = np.linspace(2.0, 0.1, n)
    lv = np.linspace(0.8, 1.2, n)
    out = m.F(kn, ks, lv, 3.0)
    assert out.shape == (n, 2, 3)
    for idx, expr in F_ENTRIES.items():
        f = sp.lambdify((k_n, k_s, l, N_p), expr, modules="numpy")
        np.testing.assert_allclose(out[(slice(None),) + idx], f(kn, ks, lv, 3.0), rtol=RTOL, atol=0)
    assert not out[:, 0, 1].any() and not out[:, 1, 0].any()


def test_the_2d_module_text_has_the_documented_structure():
    s = spec([F_spec(), FunctionSpec("Z", "All zero.", ("k_n",), (2,), ())])
    text = codegen.render(s)
    lines = text.splitlines()
    # header: the regenerating command and the inputs hash over the spec and the templates
    assert "# Generated by grainmech derive: grainmech derive. Do not edit." in lines
    h = codegen.inputs_hash(s, codegen.template_source())
    assert f"# inputs sha256: {h}" in lines and codegen.header_hash(text) == h
    tree = ast.parse(text)
    doc = ast.get_docstring(tree, clean=False)
    assert doc.startswith("Hand-made closed forms.\n\nSmall expressions of tests/test_codegen_by_hand.py.\n\n")
    assert codegen.SHAPES_DOC[2] in doc and doc.endswith("This module needs numpy only.\n")
    imports = [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert [(a.name, a.asname) for n in imports for a in n.names] == [("numpy", "np")]
    assert codegen.CHUNK_DOC["entries"] in text
    assert "    out = np.zeros((n,) + shape)\n" in text                # entries never assigned stay 0
    m = load(text)
    assert m.__all__ == ["F", "Z"]
    assert np.array_equal(m.Z(np.ones(4)), np.zeros((4, 2)))
    # CSE names are the hashed setting's "_c" prefix (no density parameter may start with "_")
    kernel = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "_F")
    local = [n.targets[0].id for n in kernel.body if isinstance(n, ast.Assign) and isinstance(n.targets[0], ast.Name)]
    assert local and all(name.startswith("_c") and name[2:].isdigit() for name in local)
    assert [a.arg for a in kernel.args.args] == ["out", *ARGS]


def test_print_function_lays_out_entries_by_default():
    p = codegen.print_function(F_spec(), spec([]), GrainmechPrinter())
    assert [index for index, _ in p.assignments] == ["0, 0", "0, 2", "1, 1", "1, 2"]
    assert p.values == [] and p.map == [] and p.arrays == ARGS and p.harmonics_call is False


def test_shapes_doc_from_extra_replaces_the_paragraph_of_the_dimension():
    text = codegen.render(spec([F_spec()], extra={"shapes_doc": "Shapes: written here."}))
    doc = ast.get_docstring(ast.parse(text), clean=False)
    assert "Shapes: written here.  This module needs numpy only." in doc and codegen.SHAPES_DOC[2] not in doc


def test_c_m_tensor_is_an_alias_of_c_m_tensor_only_where_that_function_exists():
    text = codegen.render(spec([F_spec("C_M_tensor")]))
    assert text.endswith("\nC_m_tensor = C_M_tensor\n")     # the template's last newline kept
    m = load(text)
    assert m.C_m_tensor is m.C_M_tensor and m.__all__ == ["C_M_tensor", "C_m_tensor"]
    m = load(codegen.render(spec([F_spec("C_M")])))
    assert not hasattr(m, "C_m_tensor") and m.__all__ == ["C_M"]


# --------------------------------------------------------------------------- the harmonics of a density

HARM = {(0,): k_n * (1 + a2) + k_s * b2, (1,): a4 - b4 + 2 * a6 * b6}
NO_HARM = {(0,): k_n * l}


def harmonic_specs():
    return [FunctionSpec("H", "Uses the harmonics.", ("k_n", "k_s"), (2,), tuple(HARM.items())),
            FunctionSpec("P", "No harmonics.", ("k_n", "l"), (1,), tuple(NO_HARM.items()))]


def harmonic_values(h):
    return {str(s): v for s, v in zip(codegen.FOURIER_SYMBOLS, h)}


def test_harmonics_as_keyword_arguments_default_to_zero():
    m = load(codegen.render(spec(harmonic_specs(), harmonics="arguments")))
    sig = inspect.signature(m.H)
    kw = [p for p in sig.parameters.values() if p.kind is p.KEYWORD_ONLY]
    assert [p.name for p in kw] == ["a2", "b2", "a4", "b4", "a6", "b6"] and all(p.default == 0.0 for p in kw)
    assert list(sig.parameters)[:2] == ["k_n", "k_s"]
    h = (0.1, -0.2, 0.3, 0.05, -0.4, 0.25)
    got = m.H(1.5, 0.5, **harmonic_values(h))
    want = [evalf(HARM[(i,)], {"k_n": 1.5, "k_s": 0.5, **harmonic_values(h)}) for i in range(2)]
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=0)
    np.testing.assert_allclose(m.H(1.5, 0.5), [1.5, 0.0], rtol=RTOL, atol=0)     # isotropic by default


def test_baked_harmonics_enter_only_the_functions_that_use_them():
    h = (0.1, -0.2, 0.3, 0.05, -0.4, 0.25)
    text = codegen.render(spec(harmonic_specs(), harmonics="constants", harmonic_values=h))
    m = load(text)
    assert m.HARMONICS == h
    assert "a2, b2, a4, b4, a6, b6 = HARMONICS" in text
    assert list(inspect.signature(m.H).parameters) == ["k_n", "k_s"]
    want = [evalf(HARM[(i,)], {"k_n": 1.5, "k_s": 0.5, **harmonic_values(h)}) for i in range(2)]
    np.testing.assert_allclose(m.H(1.5, 0.5), want, rtol=RTOL, atol=0)
    # the kernel of P has no harmonics among its arguments
    tree = ast.parse(text)
    kernels = {n.name: [a.arg for a in n.args.args] for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert kernels["_P"] == ["out", "k_n", "l"]
    assert kernels["_H"] == ["out", "k_n", "k_s", "a2", "b2", "a4", "b4", "a6", "b6"]
    assert m.P(2.0, 3.0) == pytest.approx([6.0], rel=RTOL)


def test_exact_harmonics_in_the_parameters_are_evaluated_at_call_time():
    exprs = (e / 2, sp.Integer(0), e**2 / 4, sp.Integer(0), sp.Integer(0), -e)
    s = spec(harmonic_specs(), harmonics="exact", params=("e",), harmonic_exprs=exprs)
    m = load(codegen.render(s))
    assert m.__all__ == ["H", "P", "harmonics"]
    ev = np.array([0.2, 0.6])
    hs = m.harmonics(e=ev)
    assert len(hs) == 6 and all(np.shape(v) == (2,) for v in hs)
    np.testing.assert_allclose(np.array(hs), [ev / 2, 0 * ev, ev**2 / 4, 0 * ev, 0 * ev, -ev], rtol=RTOL, atol=0)
    got = m.H(1.5, 0.5, e=ev)
    for i, v in enumerate(ev):
        h = (v / 2, 0.0, v**2 / 4, 0.0, 0.0, -v)
        want = [evalf(HARM[(j,)], {"k_n": 1.5, "k_s": 0.5, **harmonic_values(h)}) for j in range(2)]
        np.testing.assert_allclose(got[i], want, rtol=RTOL, atol=1e-15)   # atol: a4 - b4 + 2 a6 b6 of 0.04 and 0.0
    # the density parameter is a required keyword of every function that takes parameters
    for f in (m.H, m.P):
        p = inspect.signature(f).parameters["e"]
        assert p.kind is p.KEYWORD_ONLY and p.default is p.empty


def test_trapezoid_harmonics_of_a_printed_density():
    xi = (1 + e * sp.cos(2 * t) + e**2 * sp.sin(4 * t) / 2) / (2 * sp.pi)
    m = load(codegen.render(spec(harmonic_specs(), harmonics="trapezoid", params=("e",), xi_expr=xi)))
    assert m._N_TRAPEZOID == codegen.N_TRAPEZOID == 256
    # a_m = 2 int xi cos(m t) dt: a2 = e, b4 = e^2 / 2, the rest 0; the 256-point rule is exact for these
    # trigonometric polynomials, so the bound is the rounding of 256-term means (1e-15 absolute)
    np.testing.assert_allclose(np.array(m.harmonics(e=0.5)), [0.5, 0, 0, 0.125, 0, 0], rtol=0, atol=1e-14)
    h = (0.5, 0.0, 0.0, 0.125, 0.0, 0.0)
    want = [evalf(HARM[(j,)], {"k_n": 1.5, "k_s": 0.5, **harmonic_values(h)}) for j in range(2)]
    # the harmonics' 1e-15 rounding times k_n = 1.5 and the sum of four terms: 1e-13 absolute is a wide bound
    np.testing.assert_allclose(m.H(1.5, 0.5, e=0.5), want, rtol=0, atol=1e-13)
    with pytest.raises(ValueError, match=r"xi\(t\) < 0 for some t"):
        m.harmonics(e=1.5)
    scaled = load(codegen.render(spec(harmonic_specs(), harmonics="trapezoid", params=("e",), xi_expr=2 * xi)))
    with pytest.raises(ValueError, match="not 1 \\(eq. 17a\\); regenerate with --normalize"):
        scaled.harmonics(e=0.5)
    normed = load(codegen.render(spec(harmonic_specs(), harmonics="trapezoid", params=("e",), xi_expr=2 * xi,
                                      normalize=True)))
    np.testing.assert_allclose(np.array(normed.harmonics(e=0.5)), [0.5, 0, 0, 0.125, 0, 0], rtol=0, atol=1e-14)


def test_a_bessel_ratio_is_printed_with_the_scaled_function_and_scipy_is_imported():
    ratio = sp.besseli(1, k_n) / sp.besseli(0, k_n)
    text = codegen.render(spec([FunctionSpec("R", "I_1/I_0.", ("k_n",), (1,), (((0,), ratio),))]))
    doc = ast.get_docstring(ast.parse(text), clean=False)
    assert doc.endswith("This module needs numpy and scipy.special.\n")
    assert "import scipy.special\n" in text and "_ive(1, k_n)" in text
    # numerics.ive's source verbatim, then its alias (the one implementation of the scaled Bessel function)
    assert "\n\n\n" + inspect.getsource(numerics.ive).rstrip() + "\n\n\n_ive = ive\n" in text
    m = load(text)
    assert m.IVE_ASYMPTOTIC_FROM == numerics.IVE_ASYMPTOTIC_FROM
    x = np.array([0.5, 30.0, 800.0, 3e9])
    want = [float((sp.besseli(1, sp.Float(v, 30)) / sp.besseli(0, sp.Float(v, 30))).evalf(30)) for v in x]
    # ive is scipy's below 1e8 (a few ulps) and the expansion above it (next term < 1e-30)
    np.testing.assert_allclose(m.R(x)[:, 0], want, rtol=1e-14, atol=0)


# --------------------------------------------------------------------------- the 3-D "table" kernel

#: [3, 3] with equal entries by symmetry: (0, 1) = (1, 0) and (0, 0) = (1, 1); columns in first appearance;
#: (k_n - k_s) shared by two distinct values
TABLE = {(0, 0): k_n + 2 * k_s, (0, 1): l * (k_n - k_s), (1, 0): l * (k_n - k_s), (1, 1): k_n + 2 * k_s,
         (2, 2): sp.sqrt(3) * N_p * l**2 * (k_n - k_s)}


def table_spec(**kw):
    return spec([FunctionSpec("T", "A 3x3 table.", ARGS, (3, 3), tuple(TABLE.items()))], dim=3, **kw)


def test_the_3d_kernel_computes_each_distinct_entry_once_and_scatters_it():
    text = codegen.render(table_spec())
    m = load(text)
    # row-major entries (0,0) (0,1) (1,0) (1,1) (2,2): distinct values 1, 2, 3 in order of appearance
    assert m._MAP_T.tolist() == [1, 2, 0, 2, 1, 0, 0, 0, 3] and m._MAP_T.dtype == np.intp
    assert "    v = np.empty((len(out), 4))\n" in text and "    out = np.empty((n,) + shape)\n" in text
    assert codegen.CHUNK_DOC["table"] in text and codegen.SHAPES_DOC[3] in text
    # the shared subexpression (k_n - k_s) of the distinct values gets a name of the hashed "_c" prefix
    kernel = next(n for n in ast.parse(text).body if isinstance(n, ast.FunctionDef) and n.name == "_T")
    local = [n.targets[0].id for n in kernel.body if isinstance(n, ast.Assign) and isinstance(n.targets[0], ast.Name)]
    assert local[-1] == "v" and local[:-1] and all(x.startswith("_c") and x[2:].isdigit() for x in local[:-1])
    kn, ks = np.array([1.0, 2.0, 0.5]), np.array([[0.25], [1.5]])
    out = m.T(kn, ks, 1.2, 3.0)
    assert out.shape == (2, 3, 3, 3)
    for i in range(2):
        for j in range(3):
            vals = {"k_n": kn[j], "k_s": ks[i, 0], "l": 1.2, "N_p": 3.0}
            for idx in np.ndindex(3, 3):
                want = evalf(TABLE[idx], vals) if idx in TABLE else 0.0
                assert out[i, j][idx] == pytest.approx(want, rel=RTOL, abs=0.0)
    n = codegen.CHUNK + 5
    kn = np.linspace(0.2, 4.0, n)
    big = m.T(kn, 1.0, 1.0, 1.0)
    np.testing.assert_allclose(big[:, 1, 1], kn + 2.0, rtol=RTOL, atol=0)
    np.testing.assert_allclose(big[:, 0, 1], kn - 1.0, rtol=RTOL, atol=1e-15)   # atol: kn - 1 near kn = 1
    assert not big[:, 2, 0].any()


def test_a_3d_reshape_is_the_row_major_tensor_of_its_matrix_and_passes_the_parameters():
    entries = (((0, 0), k_n * (1 + e)), ((5, 13), 2 * l * e), ((26, 25), N_p - k_s))
    fn = FunctionSpec("A_g", "A 27x27 matrix.", ARGS, (27, 27), entries)
    s = spec([fn], dim=3, params=("e",), param_default="0.0",
             extra={"reshapes": {"A_g_tensor": "A_g"}, "docs": {"A_g_tensor": "The tensor."},
                    "coefficients": ("c1", "c2")})
    text = codegen.render(s)
    m = load(text)
    assert m.__all__ == ["A_g", "A_g_tensor"] and m.COEFFICIENTS == ("c1", "c2")
    one = load(codegen.render(spec([fn], dim=3, params=("e",), param_default="0.0",
                                   extra={"reshapes": {"A_g_tensor": "A_g"}, "docs": {"A_g_tensor": "The tensor."},
                                          "coefficients": ("c1",)})))
    assert one.COEFFICIENTS == ("c1",)          # a tuple of one name, not the string "c1"
    assert "the 27x27 matrix is the [3]*6 tensor" in inspect.getdoc(m.A_g_tensor)
    assert inspect.getdoc(m.A_g_tensor).startswith("The tensor.")
    p = inspect.signature(m.A_g_tensor).parameters["e"]
    assert p.kind is p.KEYWORD_ONLY and p.default == 0.0
    T = m.A_g_tensor(1.5, 0.5, 2.0, 3.0, e=0.25)
    assert T.shape == (3,) * 6
    # (ijk) = 9 i + 3 j + k: 5 = (0, 1, 2), 13 = (1, 1, 1), 26 = (2, 2, 2), 25 = (2, 2, 1)
    assert T[0, 0, 0, 0, 0, 0] == pytest.approx(1.5 * 1.25, rel=RTOL)
    assert T[0, 1, 2, 1, 1, 1] == pytest.approx(2 * 2.0 * 0.25, rel=RTOL)
    assert T[2, 2, 2, 2, 2, 1] == pytest.approx(3.0 - 0.5, rel=RTOL)
    assert np.count_nonzero(T) == 3
    assert m.A_g(1.5, 0.5, 2.0, 3.0)[0, 0] == pytest.approx(1.5, rel=RTOL)      # e = 0.0 by default


def test_a_function_of_its_own_arguments_takes_no_density_parameters():
    y = FunctionSpec("Y", "Own arguments.", ("n1",), (1,), (((0,), 3 * sp.Symbol("n1")),), takes_params=False)
    m = load(codegen.render(spec([y], dim=3, params=("e",), param_default=None)))
    assert list(inspect.signature(m.Y).parameters) == ["n1"]
    assert m.Y(0.5) == pytest.approx([1.5], rel=RTOL)


# --------------------------------------------------------------------------- user text, names, headers

def test_user_text_is_data_and_the_header_points_at_it():
    s = spec([F_spec()], data=(("DENSITY", "1/(2*pi) # '''"), ("COMMAND", "grainmech derive --xi 'x\\n'")))
    text = codegen.render(s)
    assert "# Generated by grainmech derive; the command that regenerates it is COMMAND below. Do not edit.\n" in text
    assert "# Generated by grainmech derive: grainmech derive." not in text
    assert f"DENSITY = {'1/(2*pi) # ' + chr(39) * 3!r}\n" in text
    m = load(text)
    assert m.DENSITY == "1/(2*pi) # '''" and m.COMMAND == "grainmech derive --xi 'x\\n'"


@pytest.mark.parametrize("what", ["title", "command"])
def test_project_text_with_a_newline_backslash_or_triple_quote_is_refused(what):
    for bad in ("a\nb", "a\\b", 'a"""b', "caf\u00e9"):
        with pytest.raises(ValueError) as exc:
            codegen.render(spec([], **{what: bad}))
        assert str(exc.value) == (f"internal error: the {what} of module 'hand' is not plain project text; "
                                  "user text belongs in ModuleSpec.data")


def test_the_description_may_have_lines_and_data_needs_upper_case_string_names():
    assert codegen.render(spec([], description="two\nlines")).count("two\nlines") == 1
    with pytest.raises(ValueError, match="the description of module 'hand' is not plain"):
        codegen.render(spec([], description="a\\b"))
    for name, text in (("density", "x"), ("D-X", "x"), ("DENSITY", 3)):
        with pytest.raises(ValueError) as exc:
            codegen.render(spec([], data=((name, text),)))
        assert str(exc.value) == f"internal error: module data {name!r} must be an upper-case name and a string"


def test_is_plain_text_rules():
    assert codegen.is_plain_text("Closed forms of eqs. (29)-(31): k_n ~ 'x' \"y\"")
    assert codegen.is_plain_text("")
    assert not codegen.is_plain_text("a\nb") and codegen.is_plain_text("a\nb", multiline=True)
    for bad in ('a"""b', "a\\b", "a\tb", "a\x7f", "\u03be", "a\rb"):
        assert not codegen.is_plain_text(bad, multiline=True), bad


def test_module_names():
    assert codegen.check_module_name("x" * 100) == "x" * 100
    assert codegen.check_module_name("aniso_2") == "aniso_2"
    with pytest.raises(ValueError) as exc:
        codegen.check_module_name("x" * 101)
    assert str(exc.value) == "module name is 101 characters long; at most 100 are accepted"
    for bad in ("2x", "class", "caf\u00e9", "a-b", 3):
        with pytest.raises(ValueError) as exc:
            codegen.check_module_name(bad)
        assert str(exc.value) == (f"module name {bad!r} is not a Python identifier (ASCII letters, digits, "
                                  "underscores; not starting with a digit; not a keyword)")
    for shadow in ("numpy", "json", "grainmech", "mpmath", "jinja2"):
        with pytest.raises(ValueError) as exc:
            codegen.check_module_name(shadow)
        assert str(exc.value) == (f"module name {shadow!r} would shadow the module {shadow!r} of Python or a "
                                  "dependency wherever the folder is on sys.path; choose another name")


def test_header_hash_reads_the_first_sixty_lines():
    h = "ab" * 32
    assert codegen.header_hash("x\n" * 59 + f"# inputs sha256: {h}  \n") == h      # line 60, trailing blanks cut
    assert codegen.header_hash("x\n" * 60 + f"# inputs sha256: {h}\n") is None      # line 61
    assert codegen.header_hash("# inputs sha256:: x\n") is None
    assert codegen.header_hash("# inputs sha256: a: b\n") == "a: b"


def test_write_atomic_writes_the_text(tmp_path):
    p = tmp_path / "m.py"
    codegen.write_atomic(p, "x = 1\n")
    codegen.write_atomic(p, "x = 2\n")
    assert p.read_text() == "x = 2\n" and sorted(q.name for q in tmp_path.iterdir()) == ["m.py"]


# --------------------------------------------------------------------------- the inputs hash and templates

def test_template_source_is_the_template_and_the_templates_it_imports():
    folder = importlib.resources.files("grainmech.derive") / "templates"
    module, chunked = ((folder / n).read_text(encoding="utf-8") for n in ("module.tmpl.py", "chunked.tmpl.py"))
    assert codegen.template_source() == module + "\n" + chunked
    assert codegen.template_source("chunked.tmpl.py") == chunked
    assert codegen_3d.template_source() == module + "\n" + chunked
    env = codegen.environment()
    assert env.get_template("chunked.tmpl.py").module.chunked("zeros").endswith("return out.reshape(batch + shape)")
    # a variable the render does not pass is an error, never an empty string in a module
    with pytest.raises(jinja2.UndefinedError, match="'spec' is undefined"):
        env.get_template(codegen.TEMPLATE).render()
    with pytest.raises(jinja2.UndefinedError, match="'hash' is undefined"):   # a bare name too, not only attributes
        env.from_string("# inputs sha256: {{ hash }}").render()


def hash_of(payload) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def printer_payload():
    return {"class": "GrainmechPrinter", "settings": GrainmechPrinter.SETTINGS, "aliases": {"numpy": "np"},
            "cse": {"symbols": "_c", "order": "canonical"}}


def test_inputs_hash_is_the_sha256_of_the_documented_payload():
    f = FunctionSpec("F", "doc", ("k_n", "l"), (2,), (((0,), k_n * l), ((1,), k_n)))
    s = spec([f], name="hand2")
    payload = {"module": "hand2", "density": {"kind": "isotropic", "text": "1/(2*pi)"}, "params": [],
               "harmonics": "none", "harmonic_values": [], "xi": None, "harmonic_exprs": [], "normalize": False,
               "n_trapezoid": None, "dim": 2, "param_default": None, "template": "T", "printer": printer_payload(),
               "functions": [{"name": "F", "args": ["k_n", "l"], "shape": [2], "takes_params": True,
                              "entries": [[[0], sp.srepr(k_n * l)], [[1], sp.srepr(k_n)]]}],
               "extra": {}, "data": []}
    assert codegen.inputs_hash(s, "T") == hash_of(payload)
    # every other field enters too: a trapezoid density in 3-D with parameters, values, extra and data
    y = FunctionSpec("Y", "doc", ("n1",), (1,), (((0,), 2 * k_n),), takes_params=False)
    xi = (1 + e * sp.cos(2 * t)) / (2 * sp.pi)
    s = spec([y, y], name="hand3", density_kind="expression", density_text="xi", params=("e",),
             harmonics="trapezoid", harmonic_values=(1,), xi_expr=xi, harmonic_exprs=(e / 2,), normalize=True,
             dim=3, param_default="0.0", extra={"k": [1]}, data=(("DENSITY", "x"),))
    fn = {"name": "Y", "args": ["n1"], "shape": [1], "takes_params": False, "entries": [[[0], sp.srepr(2 * k_n)]]}
    payload = {"module": "hand3", "density": {"kind": "expression", "text": "xi"}, "params": ["e"],
               "harmonics": "trapezoid", "harmonic_values": ["1.0"], "xi": sp.srepr(xi),
               "harmonic_exprs": [sp.srepr(e / 2)], "normalize": True, "n_trapezoid": 256, "dim": 3,
               "param_default": "0.0", "template": "U", "printer": printer_payload(), "functions": [fn, fn],
               "extra": {"k": [1]}, "data": [["DENSITY", "x"]]}
    assert codegen.inputs_hash(s, "U") == hash_of(payload)


# --------------------------------------------------------------------------- the module entry points

def test_package_modules_joins_the_2d_3d_and_continuum_modules(monkeypatch):
    from grainmech.derive import continuum, cosserat, cosserat_3d, longwave

    monkeypatch.setattr(codegen_2d, "package_modules", lambda: {"a_2d.py": "A", "b_2d.py": "B"})
    monkeypatch.setattr(codegen_3d, "package_modules", lambda: {"c_3d.py": "C"})
    for mod, text in ((continuum, "D"), (cosserat, "E"), (cosserat_3d, "G"), (longwave, "F")):
        monkeypatch.setattr(mod, "render", lambda text=text: text)
    assert codegen.package_modules() == {"a_2d.py": "A", "b_2d.py": "B", "c_3d.py": "C",
                                         f"{continuum.MODULE}.py": "D", f"{cosserat.MODULE}.py": "E",
                                         f"{cosserat_3d.MODULE}.py": "G", f"{longwave.MODULE}.py": "F"}
    assert (continuum.MODULE, cosserat.MODULE, cosserat_3d.MODULE, longwave.MODULE) == (
        "dispersion_2d", "cosserat_2d", "cosserat_3d", "longwave_2d")


def test_names_of_the_user_density_and_the_2d_specs_are_reachable_from_codegen():
    assert codegen.analyse_density is user_density.analyse_density
    assert codegen.density_spec is user_density.density_spec
    assert codegen.ARGS_K is codegen_2d.ARGS_K and codegen.fourier_spec is codegen_2d.fourier_spec
    with pytest.raises(AttributeError) as exc:
        codegen.no_such_name
    assert str(exc.value) == "module 'grainmech.derive.codegen' has no attribute 'no_such_name'"


# --------------------------------------------------------------------------- codegen_2d

def stand_in_2d():
    """Closed forms with entries written here: each matrix has a k_ns-only entry, a mixed one and a zero."""
    def mat(n, scale):
        M = sp.zeros(n, n)
        M[0, 0], M[0, n - 1], M[n - 1, 1] = scale * k_ns, scale * (k_n + k_ns), scale * l * k_s
        return M

    C_t, Ag_t, Au_t = (np.zeros(s, dtype=object) for s in ((2,) * 4, (2,) * 6, (2,) * 6))
    C_t[0, 1, 0, 1], Ag_t[1, 0, 1, 0, 1, 1], Au_t[1, 1, 1, 1, 1, 1] = k_n * l, k_ns * N_p, G * N_p
    Au = sp.zeros(8, 8)
    Au[2, 5] = G * l**2
    return types.SimpleNamespace(matrices=lambda: {"C_M": mat(3, 1), "C_m": mat(4, 2), "A_g": mat(8, 3), "A_u": Au},
                                 C_tensor=C_t, A_g_tensor=Ag_t, A_u_tensor=Au_t)


def test_2d_function_specs_and_the_pruned_kernels():
    specs = codegen_2d.function_specs(stand_in_2d())
    K, U, K0 = ("k_n", "k_s", "k_ns", "l", "N_p"), ("G", "l", "N_p"), ("k_n", "k_s", "l", "N_p")
    assert [(f.name, f.args, f.shape) for f in specs] == [
        ("C_M", K, (3, 3)), ("C_m", K, (4, 4)), ("A_g", K, (8, 8)), ("A_u", U, (8, 8)), ("C_M_tensor", K, (2,) * 4),
        ("A_g_tensor", K, (2,) * 6), ("A_u_tensor", U, (2,) * 6),
        ("C_M_no_kns", K0, (3, 3)), ("C_m_no_kns", K0, (4, 4)), ("A_g_no_kns", K0, (8, 8))]
    by = {f.name: f for f in specs}
    assert dict(by["C_m"].entries) == {(0, 0): 2 * k_ns, (0, 3): 2 * (k_n + k_ns), (3, 1): 2 * l * k_s}
    assert dict(by["A_u"].entries) == {(2, 5): G * l**2}
    assert dict(by["A_g_tensor"].entries) == {(1, 0, 1, 0, 1, 1): k_ns * N_p}
    assert dict(by["C_M_tensor"].entries) == {(0, 1, 0, 1): k_n * l}
    assert dict(by["A_u_tensor"].entries) == {(1,) * 6: G * N_p}
    # the pruned kernels: k_ns = 0 substituted, so the k_ns-only entry is gone
    assert dict(by["A_g_no_kns"].entries) == {(0, 7): 3 * k_n, (7, 1): 3 * l * k_s}
    assert dict(by["C_M_no_kns"].entries) == {(0, 2): k_n, (2, 1): l * k_s}
    assert dict(by["C_m_no_kns"].entries) == {(0, 3): 2 * k_n, (3, 1): 2 * l * k_s}
    for f in specs:
        base = f.name.removesuffix("_no_kns")
        assert f.doc.startswith(codegen_2d.FUNCTION_DOCS[base]) and f.takes_params
        pruned = "\n\nPruned kernel: the same closed form with k_ns = 0 substituted (no k_ns terms)."
        assert f.doc.endswith(pruned) == f.name.endswith("_no_kns")


def test_isotropic_2d_forms_are_eq_35_and_the_rendered_module_computes_them():
    cf = codegen_2d.isotropic_forms()
    l, N_p = tensors.l, tensors.N_p          # positive symbols of the derivation
    # eq. (35): <c^4> = 3/8, <c^2 s^2> = 1/8 under xi = 1/(2 pi); the k_ns terms are odd in c s and vanish:
    # C11 = l^2 N_p (3 k_n + k_s)/8, C12 = l^2 N_p (k_n - k_s)/8, C33 = (C1212 + C1221)/2 = l^2 N_p (k_n + k_s)/8
    C = l**2 * N_p / 8 * sp.Matrix([[3 * k_n + k_s, k_n - k_s, 0], [k_n - k_s, 3 * k_n + k_s, 0], [0, 0, k_n + k_s]])
    assert sp.simplify(cf.C_M - C) == sp.zeros(3, 3)
    s = codegen_2d.isotropic_spec()
    assert (s.name, s.command, s.density_kind, s.harmonics, s.dim) == ("closed_forms_2d", "grainmech derive",
                                                                       "isotropic", "none", 2)
    assert sp.sympify(s.density_text) == 1 / (2 * sp.pi)
    assert s.title.startswith("Closed forms of eqs. (29)-(31)") and s.title.endswith("isotropic density.")
    assert s.description == codegen_2d.ISOTROPIC_DESCRIPTION
    m = load(codegen.render(s), "closed_forms_2d")
    assert m.__all__ == [f.name for f in codegen_2d.function_specs(cf)] + ["C_m_tensor"]
    kn, ks, kns, lv, Np = 17.5, 8.75, 1.5, 2.0, 0.3
    want = np.array(C.subs({k_n: kn, k_s: ks, l: lv, N_p: Np}).tolist(), dtype=float)
    # atol: the zero entries C13, C23 (no term printed, or k_ns terms cancelling in the simplified form)
    np.testing.assert_allclose(m.C_M(kn, ks, kns, lv, Np), want, rtol=RTOL, atol=1e-15)
    np.testing.assert_allclose(m.C_M_no_kns(kn, ks, lv, Np), want, rtol=RTOL, atol=1e-15)
    # the tensor's C_1212 = l^2 N_p (k_n + 3 k_s)/8 (the unsymmetrised shear entry)
    assert m.C_m_tensor(kn, ks, kns, lv, Np)[0, 1, 0, 1] == pytest.approx(lv**2 * Np * (kn + 3 * ks) / 8, rel=RTOL)


def test_the_fourier_2d_spec(monkeypatch):
    monkeypatch.setattr(codegen_2d, "fourier_forms", stand_in_2d)
    s = codegen_2d.fourier_spec()
    assert (s.name, s.command, s.density_kind, s.harmonics, s.dim) == ("fourier_2d", "grainmech derive", "fourier",
                                                                       "arguments", 2)
    xi = sp.sympify(s.density_text, locals={str(x): x for x in (t, a2, b2, a4, b4, a6, b6)})
    assert sp.expand(xi * 2 * sp.pi - (1 + sum(a * sp.cos(m * t) + b * sp.sin(m * t)
                                              for m, a, b in ((2, a2, b2), (4, a4, b4), (6, a6, b6))))) == 0
    assert s.title.startswith("Closed forms of eqs. (29)-(31)") and s.title.endswith("(even Fourier form, exact).")
    assert s.description == codegen_2d.FOURIER_DESCRIPTION
    assert [f.name for f in s.functions] == [f.name for f in codegen_2d.function_specs(stand_in_2d())]


def test_fourier_forms_average_against_the_trapezoid_rule():
    cf = codegen_2d.fourier_forms()
    l, N_p = tensors.l, tensors.N_p
    h = dict(zip(codegen.FOURIER_SYMBOLS, (0.3, -0.2, 0.1, 0.15, -0.05, 0.08)))
    vals = {k_n: 2.0, k_s: 0.7, k_ns: 0.4, l: 1.1, N_p: 0.9, **h}
    # C^M_1111 = l^2 N_p <K_11 n1 n1>, K_11 = k_n c^2 + k_s s^2 - 2 k_ns c s (eq. 34); the integrand is a
    # trigonometric polynomial of degree 10, which the 64-point periodic trapezoid rule integrates exactly
    tt = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    c, s = np.cos(tt), np.sin(tt)
    xi = (1 + sum(float(h[a]) * np.cos(m * tt) + float(h[b]) * np.sin(m * tt)
                  for m, a, b in ((2, a2, b2), (4, a4, b4), (6, a6, b6)))) / (2 * np.pi)
    K11 = 2.0 * c**2 + 0.7 * s**2 - 2 * 0.4 * c * s
    want = 1.1**2 * 0.9 * 2 * np.pi * np.mean(K11 * c * c * xi)
    # the rounding of a 64-term mean of values of order 1: 1e-13 relative is a wide bound
    assert float(cf.C_M[0, 0].subs(vals)) == pytest.approx(want, rel=1e-13)


def test_2d_package_modules_renders_the_two_specs(monkeypatch):
    small = {n: spec([F_spec()], name=n) for n in ("iso_hand", "fourier_hand")}
    monkeypatch.setattr(codegen_2d, "isotropic_spec", lambda: small["iso_hand"])
    monkeypatch.setattr(codegen_2d, "fourier_spec", lambda: small["fourier_hand"])
    out = codegen_2d.package_modules()
    assert sorted(out) == ["fourier_hand.py", "iso_hand.py"]
    for name, text in out.items():
        assert load(text).F(1.0, 0.5, 1.0, 1.0)[0, 0] == pytest.approx(3.5 / 8, rel=RTOL)


# --------------------------------------------------------------------------- codegen_3d

def stand_in_3d():
    def mat(n, sym):
        M = sp.zeros(n, n)
        M[0, 0], M[n - 1, 2] = sym * l, k_s * N_p
        return M

    C_t = np.zeros((3,) * 4, dtype=object)
    C_t[2, 1, 0, 2] = k_n * N_p
    return types.SimpleNamespace(matrices=lambda: {"C_M": mat(6, k_n), "C_m": mat(9, k_s), "A_g": mat(27, k_n),
                                                   "A_u": mat(27, G_t)}, C_tensor=C_t)


def test_3d_function_specs():
    specs = codegen_3d.function_specs(stand_in_3d())
    K, U = ("k_n", "k_s", "l", "N_p"), ("G", "G_t", "l", "N_p")
    assert (tensors_3d.ARGS_K, tensors_3d.ARGS_U) == (K, U)
    assert [(f.name, f.args, f.shape) for f in specs] == [("C_M", K, (6, 6)), ("C_m", K, (9, 9)),
                                                          ("A_g", K, (27, 27)), ("A_u", U, (27, 27)),
                                                          ("C_M_tensor", K, (3,) * 4)]
    by = {f.name: f for f in specs}
    assert dict(by["C_m"].entries) == {(0, 0): k_s * l, (8, 2): k_s * N_p}
    assert dict(by["A_u"].entries) == {(0, 0): G_t * l, (26, 2): k_s * N_p}
    assert dict(by["C_M_tensor"].entries) == {(2, 1, 0, 2): k_n * N_p}
    assert all(f.doc == codegen_3d.DOCS[f.name] and f.takes_params for f in specs)


def real_Y(lm, n):
    """Real 4pi-normalised Y_lm at unit vectors n [m, 3] from scipy's associated Legendre function (its
    Condon-Shortley phase (-1)^m removed): N_lm P_l^|m|(cos theta) (cos m phi | 1 | sin |m| phi)."""
    deg, order = lm
    am = abs(order)
    theta, phi = np.arccos(n[:, 2]), np.arctan2(n[:, 1], n[:, 0])
    N = np.sqrt((2 - (order == 0)) * (2 * deg + 1) * scipy.special.factorial(deg - am)
                / scipy.special.factorial(deg + am))
    P = (-1) ** am * scipy.special.lpmv(am, deg, np.cos(theta))
    az = np.cos(am * phi) if order > 0 else (np.ones_like(phi) if order == 0 else np.sin(am * phi))
    return N * P * az


def test_the_harmonic_basis_Y_rendered_against_scipy():
    y = codegen_3d.Y_spec()
    assert (y.name, y.args, y.shape, y.takes_params, y.doc) == ("Y", ("n1", "n2", "n3"), (27,), False,
                                                                codegen_3d.DOCS["Y"])
    assert [i for (i,), _ in y.entries] == list(range(27))
    rng = np.random.default_rng(5)
    n = rng.standard_normal((7, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    m = load(codegen.render(spec([y], dim=3, params=sphere.COEFF_NAMES, param_default="0.0")))
    got = m.Y(n[:, 0], n[:, 1], n[:, 2])
    assert got.shape == (7, 27)
    want = np.stack([real_Y(lm, n) for lm in sphere.LM], axis=1)
    # degree <= 6 polynomials of values <= ~4 in double precision against scipy's recurrence: 1e-12 absolute
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_isotropic_3d_forms_are_the_lame_form_and_the_rendered_module_computes_them():
    cf = codegen_3d.isotropic_forms()
    l, N_p = tensors_3d.l, tensors_3d.N_p
    # <n_i n_j n_k n_l> = (d_ij d_kl + d_ik d_jl + d_il d_jk)/15 on the sphere; with
    # K_ik = k_n n_i n_k + k_s (d_ik - n_i n_k): C_ijkl = l^2 N_p [k_s d_ik/3 d_jl + (k_n - k_s)(..)/15],
    # whose minor-symmetric part is lambda = l^2 N_p (k_n - k_s)/15, mu = l^2 N_p (2 k_n + 3 k_s)/30
    lam, mu = l**2 * N_p * (k_n - k_s) / 15, l**2 * N_p * (2 * k_n + 3 * k_s) / 30
    C = sp.zeros(6, 6)
    for i in range(3):
        for j in range(3):
            C[i, j] = lam + (2 * mu if i == j else 0)
        C[3 + i, 3 + i] = mu
    assert sp.simplify(cf.C_M - C) == sp.zeros(6, 6)
    s = codegen_3d.isotropic_spec()
    assert (s.name, s.command, s.density_kind, s.density_text, s.harmonics, s.dim, s.param_default, s.params,
            s.data) == ("closed_forms_3d", "grainmech derive", "sphere/isotropic", "1/(4*pi)", "none", 3, None, (), ())
    docs = {name: codegen_3d.DOCS[name] for name in ("A_g_tensor", "A_u_tensor")}
    assert s.extra == {"reshapes": {"A_g_tensor": "A_g", "A_u_tensor": "A_u"}, "docs": docs}
    assert s.title.startswith("Closed forms of eqs. (29)-(31) in three dimensions") and s.title.endswith("(eq. 17b).")
    assert s.description == codegen_3d.ISOTROPIC_DESCRIPTION
    m = load(codegen.render(s), "closed_forms_3d")
    assert m.__all__ == ["C_M", "C_m", "A_g", "A_u", "C_M_tensor", "A_g_tensor", "A_u_tensor", "C_m_tensor"]
    vals = {k_n: 17.5, k_s: 8.75, l: 2.0, N_p: 0.3}
    want = np.array(C.subs(vals).tolist(), dtype=float)
    np.testing.assert_allclose(m.C_M(17.5, 8.75, 2.0, 0.3), want, rtol=RTOL, atol=1e-15)   # atol: the zero entries
    Ag = m.A_g(17.5, 8.75, 2.0, 0.3)
    np.testing.assert_array_equal(m.A_g_tensor(17.5, 8.75, 2.0, 0.3), Ag.reshape((3,) * 6))
    # A^g_111111 = (l^4 N_p / 4) <K_11 n1^4> = (l^4 N_p / 4)(k_n <n1^6> + k_s <n1^4 - n1^6>), <n1^6> = 1/7, <n1^4> = 1/5
    assert Ag[0, 0] == pytest.approx(2.0**4 * 0.3 / 4 * (17.5 / 7 + 8.75 * (1 / 5 - 1 / 7)), rel=RTOL)


def test_the_harmonics_3d_spec(monkeypatch):
    monkeypatch.setattr(codegen_3d, "harmonic_forms", stand_in_3d)
    s = codegen_3d.harmonics_spec()
    assert (s.name, s.command, s.density_kind, s.harmonics, s.dim, s.param_default) == (
        "harmonics_3d", "grainmech derive", "sphere/harmonics", "none", 3, "0.0")
    assert s.params == sphere.COEFF_NAMES and len(s.params) == 27 and s.params[0] == "a2_m2"
    assert s.extra["coefficients"] == sphere.COEFF_NAMES and s.extra["reshapes"] == codegen_3d.RESHAPES
    assert [f.name for f in s.functions] == ["C_M", "C_m", "A_g", "A_u", "C_M_tensor", "Y"]
    assert s.density_text == "(1/(4*pi))*(1 + sum a_lm Y_lm), l = 2, 4, 6"
    assert s.title.startswith("Closed forms of eqs. (29)-(31) in three dimensions") and s.title.endswith("(exact).")
    assert s.description == codegen_3d.HARMONICS_DESCRIPTION


def test_harmonic_forms_at_one_coefficient_by_hand():
    cf = codegen_3d.harmonic_forms()
    l, N_p = tensors_3d.l, tensors_3d.N_p
    # at a2_0 = x, the other coefficients 0: xi = (1 + x Y_20)/4pi with Y_20 = sqrt(5)/2 (3 n3^2 - 1).  With
    # k_s = 0, K_33 n3 n3 = k_n n3^4, so C^M_3333 = l^2 N_p k_n <n3^4>_xi, and over the sphere <n3^4> = 1/5,
    # <n3^6> = 1/7: <n3^4>_xi = 1/5 + x sqrt(5)/2 (3/7 - 1/5) = 1/5 + 4 sqrt(5) x / 35
    x = sp.Symbol("a2_0", real=True)
    entry = cf.C_M[2, 2].subs({k_s: 0, l: 1, N_p: 1}).subs({s: 0 for s in cf.C_M[2, 2].free_symbols
                                                            if str(s) in sphere.COEFF_NAMES and s != x})
    assert sp.simplify(entry - k_n * (sp.Rational(1, 5) + 4 * sp.sqrt(5) * x / 35)) == 0


def test_3d_package_modules_renders_the_two_specs(monkeypatch):
    small = {n: table_spec(name=n) for n in ("iso3_hand", "harm3_hand")}
    monkeypatch.setattr(codegen_3d, "isotropic_spec", lambda: small["iso3_hand"])
    monkeypatch.setattr(codegen_3d, "harmonics_spec", lambda: small["harm3_hand"])
    out = codegen_3d.package_modules()
    assert sorted(out) == ["harm3_hand.py", "iso3_hand.py"]
    for text in out.values():
        assert load(text).T(1.0, 0.5, 1.0, 1.0)[2, 2] == pytest.approx(np.sqrt(3) / 2, rel=RTOL)


@pytest.mark.parametrize("name", ["k_n", "G_t", "n2", "COEFFICIENTS", "a4_m3", "out", "sum", "phi_"])
def test_3d_parameter_names_that_clash_are_refused(name):
    text = f"(1 + {name}*(3*cos(theta)**2 - 1))/(4*pi)"      # <3 cos^2 - 1> = 0: normalised for every value
    if name == "phi_":
        assert codegen_3d.density_forms(text)[1].params == ("phi_",)
        return
    with pytest.raises(ValueError) as exc:
        codegen_3d.density_forms(text)
    assert str(exc.value) == (f"xi = {text!r}: parameter name {name!r} is reserved in generated 3-D modules "
                              f"(it clashes with {sorted(codegen_3d.RESERVED)} or a Python builtin); rename it")
    assert {"k_n", "G_t", "n1", "theta", "phi", "M", "a6_6", "xi", "harmonics"} <= codegen_3d.RESERVED


def test_3d_density_forms_report_the_notes():
    seen = []
    cf, d = codegen_3d.density_forms("(1 + e*cos(theta)**2)/(4*pi)", normalize=True, report=seen.append)
    assert seen == list(d.notes) and seen[0] == "normalised: divided by int xi dOmega = e/3 + 1"
    assert d.params == ("e",)
    cf0, d0 = codegen_3d.density_forms("(1 + 0*theta)/(4*pi)", report=seen.append)
    assert d0.notes == () and len(seen) == 2
    with pytest.raises(ValueError) as exc:     # not normalised unless asked for
        codegen_3d.density_forms("1/(2*pi)")
    assert str(exc.value) == ("xi = '1/(2*pi)' integrates to 2 over the sphere, not 1 (eq. 17b); normalise it "
                              "(--normalize)")
    assert sp.simplify(cf0.C_M - codegen_3d.isotropic_forms().C_M) == sp.zeros(6, 6)


#: The paragraph of every 3-D user module's description on how its coefficients are obtained.
BODY_3D = ("Its spherical-harmonic coefficients of degrees 2, 4, 6 are exact (``grainmech.derive.sphere``:\n"
           "term-by-term integration of the trigonometric polynomial, no quadrature) and are substituted into\n"
           "the closed forms of ``generated/harmonics_3d.py``, which are exact for every density.")


def test_3d_user_density_spec_in_plain_text_and_as_data():
    text = "(1 + e*cos(theta)**2)/(4*pi)"
    command = "grainmech derive --dim 3 --xi '(1 + e*cos(theta)**2)/(4*pi)' --name u3 --normalize"
    seen = []
    s = codegen_3d.density_spec(text, "u3", command, normalize=True, report=seen.append)
    assert seen == ["normalised: divided by int xi dOmega = e/3 + 1", "xi >= 0 (eq. 17b) is not checked for free "
                    "parameters"]
    assert (s.name, s.command, s.density_kind, s.density_text, s.params, s.param_default, s.dim, s.harmonics,
            s.data) == ("u3", command, "sphere/expression", text, ("e",), None, 3, "none", ())
    assert s.extra["normalize"] is True and s.extra["reshapes"] == codegen_3d.RESHAPES
    assert s.title == f"Closed forms of eqs. (29)-(31) in three dimensions for xi(theta, phi) = {text}."
    assert s.description == (
        "Density of contact directions on the sphere (eq. 17b), as given to ``grainmech derive --dim 3 --xi``:\n\n"
        f"    xi(theta, phi) = {text}\n\nnormalised (--normalize) to integrate to 1.\n\n"
        + BODY_3D + "\n\nNon-zero coefficients: a2_0 = 2*sqrt(5)*e/(5*e + 15).\n\n"
        "Every function takes the density's free parameters as keyword-only arguments: e (arrays broadcast with "
        "the other arguments).\n\n"
        "Note: normalised: divided by int xi dOmega = e/3 + 1\n"
        "Note: xi >= 0 (eq. 17b) is not checked for free parameters")
    m = load(codegen.render(s), "u3")
    p = inspect.signature(m.C_M).parameters["e"]
    assert p.kind is p.KEYWORD_ONLY and p.default is p.empty
    # e = 0: the isotropic Lame form, C_11 = lambda + 2 mu = l^2 N_p (3 k_n + 2 k_s)/15
    assert m.C_M(15.0, 3.0, 1.0, 1.0, e=0.0)[0, 0] == pytest.approx(3 + 0.4, rel=RTOL)
    # a density on two lines (not one line of plain text) and no parameter: data, the package command, the
    # isotropic sentence
    quoted = "(1 + 0*theta)/\n(4*pi)"
    q = codegen_3d.density_spec(quoted, "q3", "grainmech derive --dim 3")
    assert q.data == (("DENSITY", quoted), ("COMMAND", "grainmech derive --dim 3"))
    assert q.command == "grainmech derive" and q.params == () and q.extra["normalize"] is False
    assert q.title == ("Closed forms of eqs. (29)-(31) in three dimensions for xi(theta, phi) = "
                       "DENSITY (the text as given, below).")
    assert q.description == (
        "Density of contact directions on the sphere (eq. 17b), as given to ``grainmech derive --dim 3 --xi``:\n\n"
        "    xi(theta, phi) = DENSITY (the text as given, below)\n\n" + BODY_3D + "\n\n"
        "All coefficients of degrees 2, 4, 6 vanish: these are the isotropic closed forms.")
    nl = codegen_3d.density_spec("(1 + 0*theta)/(4*pi)", "n3", "grainmech derive --out 'a\nb'")
    assert nl.data[1] == ("COMMAND", "grainmech derive --out 'a\nb'") and nl.command == "grainmech derive"


def test_inputs_of_the_3d_helpers_are_the_codegen_ones():
    assert codegen_3d.render is codegen.render and codegen_3d.TEMPLATE == codegen.TEMPLATE
    assert codegen_3d.ALIASES == {"C_m_tensor": "C_M_tensor"} and codegen_3d.CHUNK == codegen.CHUNK
    assert dataclasses.is_dataclass(codegen_3d.isotropic_spec())
    assert tensors.k_ns == k_ns


def test_3d_user_density_with_two_parameters_and_two_coefficients():
    text = "(1 + e*(3*cos(theta)**2 - 1) + g*sin(theta)**2*cos(2*phi))/(4*pi)"
    s = codegen_3d.density_spec(text, "u2", "grainmech derive --dim 3")
    # a_lm = int xi Y_lm dOmega: Y_20 = sqrt(5)/2 (3 cos^2 - 1) and Y_22 = sqrt(15)/2 sin^2 cos 2 phi, so
    # e (3 cos^2 - 1) = (2 e / sqrt 5) Y_20 and g sin^2 cos 2 phi = (2 g / sqrt 15) Y_22 (<Y_lm^2> = 1)
    assert s.description == (
        "Density of contact directions on the sphere (eq. 17b), as given to ``grainmech derive --dim 3 --xi``:\n\n"
        f"    xi(theta, phi) = {text}\n\n" + BODY_3D + "\n\n"
        "Non-zero coefficients: a2_0 = 2*sqrt(5)*e/5, a2_2 = 2*sqrt(15)*g/15.\n\n"
        "Every function takes the density's free parameters as keyword-only arguments: e, g (arrays broadcast with "
        "the other arguments).\n\nNote: xi >= 0 (eq. 17b) is not checked for free parameters")
    assert s.params == ("e", "g") and s.command == "grainmech derive --dim 3" and s.extra["normalize"] is False
