"""``derive/continuum.py`` by hand: each continuum's plane-wave matrices against the plane wave substituted here.

A mutant of derive/ does not change the committed generated/dispersion_2d.py, so these tests call the derivation
itself (tests/test_dispersion_continuum.py checks the generated module).  Expected values are independent of
the module's Voigt forms and Hessians: the plane wave ``u = a e^{i k.x}`` (``psi = i b' e^{i k.x}``, ``P = i P'
e^{i k.x}``) is differentiated here by sympy in ``x1, x2``, its strain, relative deformation, gradients, skew part
and Curl are formed index by index with the full-index tensors of ``grainmech.derive.notation``, and each matrix
is ``Re(Q^H C Q)`` over the fields ``Q`` of unit amplitudes; the symbols' names are read back by their own
convention (``C_M_ij`` 1-based, ``A_<ijk><lmn>``), and the module's specification by the names and words it
must have.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp

from grainmech.derive import continuum, notation

rng = np.random.default_rng(11)
x1, x2 = sp.symbols("x1 x2", real=True)


def spd(n, scale):
    X = rng.standard_normal((n, n))
    return scale * (X @ X.T / n + 0.3 * np.eye(n))


#: generic numbers (no symmetry, no zero entry): matrices of the conventions, a wave vector, densities
NUM = {"C_M": spd(3, 20.0), "C_m": spd(4, 8.0), "A": spd(8, 0.5), "L": spd(4, 0.3), "J": spd(8, 0.05),
       "C_e": spd(3, 15.0), "C_micro": spd(3, 30.0), "Jm": spd(4, 0.2), "mu_c": 2.5, "mu_e_Lc2": 0.7,
       "k": np.array([0.37, -0.81]), "rho": 2650.0, "ell2": 0.013}
UNIT = 1e15   # kN s^2/mm^4 in kg/m^3


def value_of(symbol: sp.Symbol) -> float:
    """The number standing for a symbol of the module, read from its name by the naming convention."""
    name = str(symbol)
    if name in ("k1", "k2"):
        return NUM["k"][int(name[1]) - 1]
    if name in ("rho", "ell2", "mu_c", "mu_e_Lc2"):
        return NUM[name]
    if name.startswith("A_"):   # A_<ijk><lmn>, the labels 111..222
        row, col = notation.LABELS_A.index(name[2:5]), notation.LABELS_A.index(name[5:8])
        return NUM["A"][row, col]
    prefix, digits = name.rsplit("_", 1)
    return NUM[prefix][int(digits[0]) - 1, int(digits[1]) - 1]


def evaluate(M: sp.Matrix) -> np.ndarray:
    subs = {s: sp.Float(value_of(s), 30) for s in M.free_symbols}
    return np.array(M.xreplace(subs).evalf(30).tolist(), dtype=float)


# ---------------------------------------------------------------- the plane wave substituted here

def plane_wave(amplitude, k):
    phase = sp.exp(sp.I * (k[0] * x1 + k[1] * x2))
    return [sp.sympify(c) * phase for c in amplitude]


def grad(f):
    """d f / d x_j at x = 0 (the common phase factor is 1 there)."""
    return [sp.diff(f, x) for x in (x1, x2)]


def at0(e):
    return complex(sp.N(e.subs({x1: 0, x2: 0})))


def fields(z, k):
    """For amplitudes z = (a1, a2, b'11, b'22, b'12, b'21): u_i,j; u_i,jk; the micro field B_ij = i b'_ij and
    B_ij,k (the micromorphic psi and the relaxed model's P alike), as complex numpy arrays at x = 0."""
    u = plane_wave(z[:2], k)
    B = np.empty((2, 2), dtype=object)
    for n, (i, j) in enumerate(notation.PAIRS_m):
        B[i, j] = plane_wave([sp.I * z[2 + n]], k)[0]
    du = np.array([[at0(d) for d in grad(u[i])] for i in range(2)])
    ddu = np.array([[[at0(sp.diff(u[i], a, b)) for b in (x1, x2)] for a in (x1, x2)] for i in range(2)])
    Bv = np.array([[at0(B[i, j]) for j in range(2)] for i in range(2)])
    dB = np.array([[[at0(d) for d in grad(B[i, j])] for j in range(2)] for i in range(2)])
    return du, ddu, Bv, dB


def unit_fields(k, n):
    return [fields([1 if q == p else 0 for q in range(6)], k) for p in range(n)]


def form(Q, C):
    """Re(Q^H C Q) for Q [p, ...] of p unit amplitudes and C a full-index tensor (or None for the identity)."""
    Q = np.asarray(Q).reshape(len(Q), -1)
    C = np.eye(Q.shape[1]) if C is None else np.asarray(C).reshape(Q.shape[1], Q.shape[1])
    H = Q.conj() @ C @ Q.T
    assert np.abs(H.imag).max() <= 1e-12 * max(np.abs(H).max(), 1.0)   # real after b = i b' (round-off only)
    return H.real


def sym(t):
    return 0.5 * (t + np.swapaxes(t, -1, -2))


@functools.lru_cache(maxsize=None)
def reference(name):
    """The plane-wave matrix of model ``name`` by substitution, read-only (cached: it reads only NUM and notation's
    full-index forms, and the sympy substitution is the slow part of these tests)."""
    out = substituted(name)
    out.setflags(write=False)
    return out


def substituted(name):
    k = NUM["k"]
    CM = notation.C_M_full(NUM["C_M"])
    Af = notation.A_full(NUM["A"])
    if name in ("cauchy", "strain_gradient"):
        F = unit_fields(k, 2)
        K = form([sym(f[0]) for f in F], CM)
        if name == "strain_gradient":
            K = K + form([f[1] for f in F], Af)      # u_i,jk A u_l,mn
        return UNIT / NUM["rho"] * K
    if name == "micromorphic":
        F = unit_fields(k, 6)
        K = (form([sym(f[0]) for f in F], CM) + form([f[0] - f[2] for f in F], notation.C_m_full(NUM["C_m"]))
             + form([f[3] for f in F], Af))          # e, gamma = grad u - psi (eq. 1), psi_ij,k
        m = NUM["rho"] * np.array([1, 1] + [NUM["ell2"]] * 4) / UNIT
        return K / np.sqrt(np.outer(m, m))
    if name == "gradient_inertia":
        # velocity fields of the same plane wave: I + L on v_i,j + J on v_i,jk (per unit mass)
        F = unit_fields(k, 2)
        L4 = notation.C_m_full(NUM["L"])
        return form([np.eye(2)[p] for p in range(2)], None) + form([f[0] for f in F], L4) + form(
            [f[1] for f in F], notation.A_full(NUM["J"]))
    if name == "relaxed_micromorphic":
        F = unit_fields(k, 6)
        g = [f[0] - f[2] for f in F]                 # grad u - P
        skew = [0.5 * (x - x.T) for x in g]
        curl = [np.array([f[3][i, 1, 0] - f[3][i, 0, 1] for i in range(2)]) for f in F]   # P_i2,1 - P_i1,2
        K = (form([sym(x) for x in g], notation.C_M_full(NUM["C_e"])) + 2 * NUM["mu_c"] * form(skew, None)
             + form([sym(f[2]) for f in F], notation.C_M_full(NUM["C_micro"])) + NUM["mu_e_Lc2"] * form(curl, None))
        return UNIT / NUM["rho"] * K
    if name == "relaxed_inertia":
        M = np.zeros((6, 6))
        M[:2, :2] = np.eye(2)
        M[2:, 2:] = NUM["Jm"]
        return M
    raise KeyError(name)


#: sums of at most 64 products of numbers of one magnitude, in double precision on both sides: 1e-12 of the
#: largest entry is a few hundred times their round-off and far below a wrong term (entries of 1e-2 or more of it)
RTOL = 1e-12


@pytest.mark.parametrize("name", continuum.MODELS)
def test_dynamical_matrices_are_the_plane_wave_substituted_by_hand(name):
    got = evaluate(continuum.dynamical_matrices()[name])
    want = reference(name)
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * np.abs(want).max())


def test_stiffness_and_kinetic_matrices_by_hand():
    K, T = continuum.stiffness_matrices(), continuum.kinetic_matrices()
    assert set(K) == {"cauchy", "strain_gradient", "micromorphic", "relaxed_micromorphic"}
    assert set(T) == {"gradient_inertia", "relaxed_inertia"}
    rho = NUM["rho"]
    for name in ("cauchy", "strain_gradient", "relaxed_micromorphic"):
        want = reference(name) * rho / UNIT
        np.testing.assert_allclose(evaluate(K[name]), want, rtol=0, atol=RTOL * np.abs(want).max())
    m = np.array([1, 1] + [NUM["ell2"]] * 4)
    want = reference("micromorphic") * np.sqrt(np.outer(m, m)) * rho / UNIT
    np.testing.assert_allclose(evaluate(K["micromorphic"]), want, rtol=0, atol=RTOL * np.abs(want).max())
    for name in T:
        want = reference(name)
        np.testing.assert_allclose(evaluate(T[name]), want, rtol=0, atol=RTOL * np.abs(want).max())


def test_the_pieces_of_the_plane_wave_by_hand():
    a1, a2 = continuum.a
    b11, b22, b12, b21 = continuum.b
    k1, k2 = continuum.k1, continuum.k2
    assert list(continuum.strain_voigt()) == [a1 * k1, a2 * k2, a1 * k2 + a2 * k1]
    assert list(continuum.second_gradient_vector()) == [-a * p * q for a in (a1, a2) for p in (k1, k2)
                                                        for q in (k1, k2)]
    assert list(continuum.relative_deformation()) == [a1 * k1 - b11, a2 * k2 - b22, a1 * k2 - b12, a2 * k1 - b21]
    assert list(continuum.micro_gradient()) == [-b11 * k1, -b11 * k2, -b12 * k1, -b12 * k2, -b21 * k1, -b21 * k2,
                                                -b22 * k1, -b22 * k2]
    assert list(continuum.velocity_gradient()) == [a1 * k1, a2 * k2, a1 * k2, a2 * k1]


def test_symmetric_matrices_of_symbols_are_named_by_the_convention():
    M, entries = continuum.sym_matrix("C_M", ("11", "22", "12"))
    assert [(str(s), i, j) for s, i, j in entries] == [("C_M_11", 0, 0), ("C_M_12", 0, 1), ("C_M_13", 0, 2),
                                                       ("C_M_22", 1, 1), ("C_M_23", 1, 2), ("C_M_33", 2, 2)]
    assert M.shape == (3, 3) and M == M.T and all(s.is_real for s, _, _ in entries)
    assert M[2, 0] == sp.Symbol("C_M_13", real=True)
    A, entries = continuum.sym_matrix("A", ("111", "112"))
    assert [str(s) for s, _, _ in entries] == ["A_111111", "A_111112", "A_112112"] and A[1, 0] == entries[1][0]


# ---------------------------------------------------------------- the generated module's specification

def names(prefix, n):
    return tuple(f"{prefix}_{i}{j}" for i in range(1, n + 1) for j in range(i, n + 1))


A_NAMES = tuple(f"A_{r}{c}" for i, r in enumerate(notation.LABELS_A) for c in notation.LABELS_A[i:])


def test_module_spec_functions_arguments_and_wrappers(monkeypatch):
    # the dynamical matrices replaced by symbols of their own (the derivation is checked above) plus every argument
    # of the model: the spec must list each argument once, in the kernel's order, and carry the entries as they are
    def stand_in(name, shape, symbols):
        extra = sum(sp.Symbol(n, positive=True) if n in ("rho", "ell2") else sp.Symbol(n, real=True) for n in symbols)
        return sp.Matrix(*shape, lambda i, j: sp.Symbol(f"{name}{i}{j}") + extra)

    k = ("k1", "k2")
    args = {"cauchy": names("C_M", 3) + k + ("rho",),
            "strain_gradient": names("C_M", 3) + A_NAMES + k + ("rho",),
            "micromorphic": names("C_M", 3) + names("C_m", 4) + A_NAMES + k + ("rho", "ell2"),
            "gradient_inertia": names("L", 4) + names("J", 8) + k,
            "relaxed_micromorphic": names("C_e", 3) + names("C_micro", 3) + ("mu_c", "mu_e_Lc2") + k + ("rho",),
            "relaxed_inertia": names("Jm", 4)}
    shapes = {"cauchy": (2, 2), "strain_gradient": (2, 2), "gradient_inertia": (2, 2)}
    D = {name: stand_in(name, shapes.get(name, (6, 6)), args[name]) for name in continuum.MODELS}
    monkeypatch.setattr(continuum, "dynamical_matrices", lambda: D)
    spec = continuum.module_spec()
    assert spec.name == "dispersion_2d" and spec.command == "grainmech derive"
    assert spec.density_kind == "dispersion" and spec.density_text == ""
    assert spec.title == ("Plane-wave dispersion of the Cauchy, strain-gradient, micromorphic, inertia-gradient and "
                          "relaxed micromorphic continua (Misra & Poorsolhjouy 2015; Askes et al. 2008; Neff et al. 2014).")
    # the module docstring from its second paragraph to the units, without the blank lines that follow them
    assert spec.description.startswith("Plane wave ``u = a exp(i(k.x - omega t))``")
    assert spec.description.endswith("makes ``omega^2 = 1e15 K / rho`` in (rad/s)^2.")
    assert "(e) relaxed micromorphic" in spec.description and "The module is printed" not in spec.description
    assert spec.extra["template"] == "dispersion.tmpl.py"
    assert tuple(f.name for f in spec.functions) == continuum.MODELS
    params = {"cauchy": ["C_M", "k", "rho"], "strain_gradient": ["C_M", "A", "k", "rho"],
              "micromorphic": ["C_M", "C_m", "A", "k", "rho", "ell2"], "gradient_inertia": ["L", "J", "k"],
              "relaxed_micromorphic": ["C_e", "C_micro", "mu_c", "mu_e_Lc2", "k", "rho"], "relaxed_inertia": ["J"]}
    for f in spec.functions:
        assert f.args == args[f.name], f.name
        assert f.shape == shapes.get(f.name, (6, 6)) and f.doc == continuum.DOCS[f.name]
        assert dict(f.entries) == {(i, j): D[f.name][i, j] for i in range(f.shape[0]) for j in range(f.shape[1])}
        w = spec.extra["wrappers"][f.name]
        assert w["params"] == params[f.name]
        # one source per kernel argument, read from the wrapper's parameters
        assert len(w["sources"]) == len(f.args)
    w = spec.extra["wrappers"]
    assert w["cauchy"]["sources"] == [f"C_M[..., {i}, {j}]" for i in range(3) for j in range(i, 3)] + [
        "k[..., 0]", "k[..., 1]", "rho"]
    assert w["micromorphic"]["sources"][-2:] == ["rho", "ell2"]
    assert w["micromorphic"]["sources"][6:16] == [f"C_m[..., {i}, {j}]" for i in range(4) for j in range(i, 4)]
    assert w["strain_gradient"]["sources"][6] == "A[..., 0, 0]" and w["strain_gradient"]["sources"][7] == "A[..., 0, 1]"
    assert w["gradient_inertia"]["sources"][10:12] == ["J[..., 0, 0]", "J[..., 0, 1]"]
    assert w["gradient_inertia"]["sources"][-2:] == ["k[..., 0]", "k[..., 1]"]
    assert w["relaxed_micromorphic"]["sources"][6:] == [f"C_micro[..., {i}, {j}]" for i in range(3) for j in range(i, 3)] + [
        "mu_c", "mu_e_Lc2", "k[..., 0]", "k[..., 1]", "rho"]
    assert w["relaxed_inertia"]["sources"] == [f"J[..., {i}, {j}]" for i in range(4) for j in range(i, 4)]
    checks = {name: [(c["name"], tuple(c["shape"]), c["symmetric"]) for c in w[name]["checks"]] for name in w}
    sym_checks = {"C_M": (3, 3), "C_m": (4, 4), "A": (8, 8), "L": (4, 4), "C_e": (3, 3), "C_micro": (3, 3)}
    for name, params_ in params.items():
        want = []
        for p in params_:
            if p == "k":
                want.append(("k", (2,), False))
            elif p == "J":
                want.append(("J", (8, 8) if name == "gradient_inertia" else (4, 4), True))
            elif p in sym_checks:
                want.append((p, sym_checks[p], True))
        assert checks[name] == want, name
    for c in (c for name in w for c in w[name]["checks"]):
        assert isinstance(c["shape"], list)   # JSON-ready in the spec (its inputs hash)


def test_the_check_matrix_is_the_plane_wave_by_hand():
    for name in ("cauchy", "strain_gradient", "micromorphic"):
        got = continuum.plane_wave_check_matrix(name, NUM["C_M"], NUM["C_m"], NUM["A"], NUM["k"], NUM["rho"],
                                                NUM["ell2"])
        want = reference(name)
        assert got.dtype == float
        np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * np.abs(want).max())


def test_render_renders_the_module_spec(monkeypatch):
    seen = []
    monkeypatch.setattr(continuum, "module_spec", lambda: "the spec")
    monkeypatch.setattr(continuum, "render_spec", lambda spec: seen.append(spec) or "the text")
    assert continuum.render() == "the text" and seen == ["the spec"]


def test_render_spec_prints_a_module_that_computes_the_plane_wave_by_hand():
    # the Cosserat continuum's spec (the smallest plane-wave module) through this module's rendering: along e1 with
    # F = 0 and C13 = C23 = 0 its matrix is, by hand, diag(C11 q^2, .) with the 2x2 block of (u2, phi'):
    # [[C33 q^2 + kappa q^2/4, -kappa q/(2 sqrt j)], [., (kappa + B11 q^2)/j]], times 1e15/rho
    from grainmech.derive import codegen, cosserat

    spec = cosserat.module_spec()
    text = continuum.render_spec(spec)
    namespace: dict = {}
    exec(compile(text, "cosserat_2d.py", "exec"), namespace)
    q, kappa, rho, j = 0.8, 4.5, 2650.0, 0.012
    C = np.array([[30.0, 11.0, 0.0], [11.0, 24.0, 0.0], [0.0, 0.0, 9.0]])
    Bm = np.array([[0.04, 0.011], [0.011, 0.03]])
    want = UNIT / rho * np.array([[C[0, 0] * q**2, 0, 0],
                                  [0, C[2, 2] * q**2 + kappa * q**2 / 4, -kappa * q / 2 / np.sqrt(j)],
                                  [0, -kappa * q / 2 / np.sqrt(j), (kappa + Bm[0, 0] * q**2) / j]])
    got = namespace["cosserat"](C, np.zeros(3), kappa, Bm, np.array([q, 0.0]), rho, j)
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * np.abs(want).max())
    # the header carries the hash of the spec with the template's source (and the templates it imports)
    assert f"# inputs sha256: {codegen.inputs_hash(spec, codegen.template_source('dispersion.tmpl.py'))}" in text
    assert namespace["__all__"] == ["cosserat"] and namespace["CHUNK"] == codegen.CHUNK
    # the wrapper checks each array against the shape of the conventions, printed as a tuple
    for line in ('C_M = _array(C_M, "C_M", (3, 3), True)', 'F = _array(F, "F", (3,), False)',
                 'B = _array(B, "B", (2, 2), True)', 'k = _array(k, "k", (2,), False)'):
        assert f"    {line}\n" in text, line
