"""``derive/longwave.py`` by hand: the consistent long-wave closed form against lattices expanded independently.

A mutant of derive/ does not change the committed generated/longwave_2d.py, so these tests call the derivation
itself.  Expected values are independent of the module:

* the 1-D chain along e1 (every contact direction +-e1: harmonics ``a2 = a4 = a6 = 2``, ``b_m = 0``), whose
  plane-wave matrix ``N_p 2 (1 - cos k1 l) K(e1)`` and whose rotations are eliminated by hand below, written
  as exact sympy expressions;
* Bravais lattices of equal touching disks (the hexagonal lattice, three contacts per cell, only ``a6 = 2``;
  a rhombic lattice with contacts along 0 and ``beta = arccos(1/3)``, every harmonic a2..b6 nonzero): their
  Bloch matrix over ``(u1, u2, w)`` is built here from the conventions' kinematics (``delta = (u_b - u_a) -
  (R_a w_a + R_b w_b) s``, ``theta = w_b - w_a``, ``R = l/2``) with no expansion at all, and its Taylor
  coefficients in ``k`` are taken by the trapezoidal rule on a circle in the complex plane (Cauchy's formula);
  the tensors by direct sums over the contacts;
* the generated module's specification by the names, shapes and words it must have.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import sympy as sp

from grainmech.derive import codegen, longwave
from grainmech.derive.average import HARMONIC_SYMBOLS
from grainmech.derive.tensors import G, N_p, k_n, k_ns, k_s, l

k1, k2 = longwave.k1, longwave.k2

# ---------------------------------------------------------------- the 1-D chain by hand

#: the chain's density: contacts along +-e1 only, a_m = 2 int xi cos(m t) dt = cos 0 + cos(m pi) = 2
CHAIN = {sym: (2 if name == 0 else 0) for m in (2, 4, 6) for name, sym in enumerate(HARMONIC_SYMBOLS[m])}
#: K(e1) of eq. (34) with n = e1, s = e2, and K s
K_E1 = sp.Matrix([[k_n, k_ns], [k_ns, k_s]])
V_S = sp.Matrix([k_ns, k_s])


#: two points of the constants and the wave vector (exact rationals): two rational functions of these symbols
#: that agree at both are taken equal (a wrong factor or term moves them at any point off its zero set)
POINTS = [{k_n: sp.Rational(7, 2), k_s: sp.Rational(5, 3), k_ns: sp.Rational(-2, 7), G: sp.Rational(3, 11),
           l: sp.Rational(13, 10), N_p: sp.Rational(17, 5), k1: sp.Rational(3, 4), k2: sp.Rational(-5, 9)},
          {k_n: sp.Rational(2, 1), k_s: sp.Rational(9, 4), k_ns: sp.Rational(5, 6), G: sp.Rational(1, 7),
           l: sp.Rational(4, 5), N_p: sp.Rational(3, 2), k1: sp.Rational(-6, 5), k2: sp.Rational(2, 3)}]


def assert_same(got, want):
    """Exact equality of two expressions (or matrices) at the chain's harmonics and the rational POINTS."""
    got, want = sp.Matrix(got), sp.Matrix(want)
    assert got.shape == want.shape
    for point in POINTS:
        at = {**CHAIN, **point}
        assert got.xreplace(at) == want.xreplace(at), (got, want)


def test_the_chain_translations_by_hand():
    # per contact 2 (1 - cos k1 l) K(e1) = (k1 l)^2 K - (k1 l)^4 K / 12 + ..., times N_p contacts per area;
    # the second-order term alone (eq. 31a) is |delta_2|^2 = (k1 l)^4 / 4
    assert_same(longwave.christoffel_affine(), l**2 * N_p * k1**2 * K_E1)
    assert_same(longwave.lambda_consistent(), -l**4 * N_p * k1**4 * K_E1 / 12)
    assert_same(longwave.lambda_eq31a(), l**4 * N_p * k1**4 * K_E1 / 4)


def test_the_chain_rotation_terms_by_hand():
    # H_Uw = i N_p l sin(k1 l) K s, H_ww = N_p ((l^2/2)(1 + cos k1 l) k_s + 2 G (1 - cos k1 l)), expanded
    t = longwave.rotation_terms()
    assert set(t) == {"a1", "a3", "r0", "r2"}
    assert_same(t["a1"], l**2 * N_p * k1 * V_S)
    assert_same(t["a3"], -l**4 * N_p * k1**3 * V_S / 6)
    assert_same([t["r0"]], [l**2 * N_p * k_s])
    assert_same([t["r2"]], [-l**4 * N_p * k1**2 * k_s / 4 + G * l**2 * N_p * k1**2])


def test_the_chain_with_its_rotations_eliminated_by_hand():
    # the Schur complement H_UU - H_Uw H_wU / (H_ww - rho omega^2 l^2/8) of the chain, written out:
    # k^2: l^2 N_p k1^2 (K - v v^T / k_s) = l^2 N_p k1^2 diag(k_n - k_ns^2/k_s, 0);
    # k^4: -(l^4 N_p/12) K + (l^4 N_p/(3 k_s) - l^4 N_p/(4 k_s) + G l^2 N_p / k_s^2) v v^T, times k1^4;
    # the inertia of the eliminated rotation: (l^2/8) k1^2 v v^T / k_s^2
    f = longwave.rotating_forms()
    assert set(f) == {"Gamma", "Lambda", "J"}
    vv = V_S * V_S.T
    assert_same(f["Gamma"], l**2 * N_p * k1**2 * sp.Matrix([[k_n - k_ns**2 / k_s, 0], [0, 0]]))
    assert_same(f["Lambda"], k1**4 * (-l**4 * N_p * K_E1 / 12 + l**4 * N_p * vv / (12 * k_s)
                                            + G * l**2 * N_p * vv / k_s**2))
    assert_same(f["J"], l**2 * k1**2 * vv / (8 * k_s**2))


def test_the_chain_tensors_by_hand():
    # <K_il n_j n_k n_m n_n> of the chain: K(e1)_il where j = k = m = n = 1, else 0
    for tensor, factor in ((longwave.A_consistent_tensor(), -sp.Rational(1, 12)),
                           (longwave.A_coupling_tensor(), -sp.Rational(1, 3))):
        assert tensor.shape == (2,) * 6
        want = np.empty((2,) * 6, dtype=object)
        for idx in itertools.product(range(2), repeat=6):
            i, j, k, m, p, q = idx
            want[idx] = factor * l**4 * N_p * K_E1[i, m] if (j, k, p, q) == (0, 0, 0, 0) else 0
        assert_same(sp.Matrix(tensor.reshape(8, 8)), sp.Matrix(want.reshape(8, 8)))


# ---------------------------------------------------------------- Bravais lattices, expanded apart from the module

CONSTANTS = {"k_n": 3.0, "k_s": 1.0, "k_ns": 0.5, "G": 0.2, "l": 1.5}
#: contact directions of one cell (the other half of the neighbours is -n): the hexagonal lattice, and a rhombic
#: one whose second neighbour sits at beta = arccos(1/3) = 70.5 deg (|l_1 - l_2| = 2 l sin(beta/2) > l: no third
#: contact), cell area l^2 sin(60 deg) and l^2 sin(beta)
LATTICES = {"hexagonal": ([0.0, np.pi / 3, 2 * np.pi / 3], np.sqrt(3) / 2),
            "rhombic": ([0.0, np.arccos(1 / 3)], np.sqrt(8) / 3)}
#: the harmonics each lattice's forms are derived with: the hexagonal lattice's a2, b2, a4, b4 and b6 vanish, so its
#: forms need a6 alone (``orders=(6,)``, every other harmonic left out of the derivation, not substituted); the
#: rhombic lattice's are those of the default call (the 1-D chain's too), whose derivation is cached once
ORDERS = {"hexagonal": (6,), "rhombic": (2, 4, 6)}
ARGS = {"hexagonal": ((6,),), "rhombic": ()}
#: two directions of k, neither on a mirror line of either lattice
K_HATS = [np.array([np.cos(0.4), np.sin(0.4)]), np.array([np.cos(2.2), np.sin(2.2)])]


def lattice(name):
    angles, sin_cell = LATTICES[name]
    n = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    s = np.stack([-n[:, 1], n[:, 0]], axis=1)
    K = (CONSTANTS["k_n"] * np.einsum("ci,cj->cij", n, n) + CONSTANTS["k_s"] * np.einsum("ci,cj->cij", s, s)
         + CONSTANTS["k_ns"] * (np.einsum("ci,cj->cij", n, s) + np.einsum("ci,cj->cij", s, n)))
    area = CONSTANTS["l"] ** 2 * sin_cell
    # xi = (1/(2 nc)) sum over the 2 nc neighbours: a_m = 2 <cos m t> = (2/nc) sum_c cos(m t_c) for even m
    nc = len(angles)
    harmonics = {}
    for m in ORDERS[name]:
        a, b = HARMONIC_SYMBOLS[m]
        harmonics[a] = 2.0 / nc * np.cos(m * np.asarray(angles)).sum()
        harmonics[b] = 2.0 / nc * np.sin(m * np.asarray(angles)).sum()
    return n, s, K, area, harmonics


def bloch(name, eps, k_hat):
    """The lattice's plane-wave matrix per unit area over (u1, u2, w) at k = eps k_hat (eps complex allowed:
    exp(-i theta) stands for the conjugate, so the matrix is analytic in eps)."""
    n, s, K, area, _ = lattice(name)
    L, g = CONSTANTS["l"], CONSTANTS["G"]
    H = np.zeros((3, 3), dtype=complex)
    for c in range(len(n)):
        theta = eps * L * (k_hat @ n[c])
        e, ec = np.exp(1j * theta), np.exp(-1j * theta)
        # delta = U (e - 1) - (l/2) (w + w e) s, theta_rel = w (e - 1): the neighbour at +l n is the image of the grain
        B = np.hstack([(e - 1) * np.eye(2), (-(L / 2) * (1 + e) * s[c])[:, None]])
        Bc = np.hstack([(ec - 1) * np.eye(2), (-(L / 2) * (1 + ec) * s[c])[:, None]])
        b, bc = np.array([0, 0, e - 1]), np.array([0, 0, ec - 1])
        H += (Bc.T @ K[c] @ B + g * np.outer(bc, b)) / area
    return H


#: Cauchy's formula on the circle |eps| = RADIUS with N_CIRCLE points: the coefficient of eps^m has an aliasing
#: error of the order (RADIUS / R)^N_CIRCLE, R the distance to the nearest singularity (the zeros of H_ww, at
#: |eps l| of order pi: R / RADIUS > 5 here, so below 1e-40), and a round-off of a few eps_machine times
#: max |f| / RADIUS^m, i.e. ~1e-15 / RADIUS^2 relative to the eps^2 and eps^4 coefficients of these matrices
RADIUS, N_CIRCLE = 0.3, 64


def taylor(f, orders):
    z = RADIUS * np.exp(2j * np.pi * np.arange(N_CIRCLE) / N_CIRCLE)
    vals = np.array([f(x) for x in z])
    return {m: np.einsum("p,p...->...", z ** (-m), vals) / N_CIRCLE for m in orders}


#: 1e-15 / RADIUS^2 ~ 1e-14 relative round-off of the coefficients (above), and the same of the code's
#: expressions evaluated in double precision: 1e-11 leaves three orders of margin and is far below any
#: wrong rational factor (1/12 against 1/13, 1/8 against 1/9: a few per cent)
RTOL = 1e-11


def code_value(expr, name, k_hat):
    """A form of the module at the lattice's harmonics, N_p = contacts per cell / cell area and k = k_hat (a
    symbol left over, such as a harmonic outside the lattice's ORDERS, fails the conversion to float)."""
    n, _, _, area, harmonics = lattice(name)
    subs = {sym: sp.Float(v, 30) for sym, v in harmonics.items()}
    subs.update({sp.Symbol(key, real=True) if key != "l" else l: sp.Float(v, 30) for key, v in CONSTANTS.items()})
    subs.update({N_p: sp.Float(len(n) / area, 30), k1: sp.Float(k_hat[0], 30), k2: sp.Float(k_hat[1], 30)})
    M = expr if isinstance(expr, sp.MatrixBase) else sp.Matrix([[expr]])
    return np.array(M.xreplace(subs).evalf(30).tolist(), dtype=float)


def assert_close(got, want):
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * np.abs(want).max())


@pytest.mark.parametrize("name", sorted(LATTICES))
def test_lattice_translations_are_the_taylor_coefficients_of_its_bloch_matrix(name):
    for k_hat in K_HATS:
        c = taylor(lambda x: bloch(name, x, k_hat)[:2, :2], (2, 4))
        assert_close(code_value(longwave.christoffel_affine(*ARGS[name]), name, k_hat), c[2].real)
        assert_close(code_value(longwave.lambda_consistent(*ARGS[name]), name, k_hat), c[4].real)
        # eq. (31a): |delta_2|^2 = (k.l)^4 / 4 per contact, summed directly
        n, _, K, area, _ = lattice(name)
        want = np.einsum("c,cij->ij", (CONSTANTS["l"] * (n @ k_hat)) ** 4 / 4, K) / area
        assert_close(code_value(longwave.lambda_eq31a(*ARGS[name]), name, k_hat), want)


@pytest.mark.parametrize("name", sorted(LATTICES))
def test_lattice_rotation_terms_are_the_taylor_coefficients_of_its_bloch_matrix(name):
    t = longwave.rotation_terms(*ARGS[name])
    for k_hat in K_HATS:
        h = taylor(lambda x: bloch(name, x, k_hat)[:2, 2], (1, 3))
        w = taylor(lambda x: bloch(name, x, k_hat)[2, 2], (0, 2))
        # H_Uw = i (a_1 + a_3) + O(k^5), H_ww = r_0 + r_2 + O(k^4)
        assert_close(code_value(t["a1"], name, k_hat)[:, 0], h[1].imag)
        assert_close(code_value(t["a3"], name, k_hat)[:, 0], h[3].imag)
        assert_close(code_value(t["r0"], name, k_hat)[0, 0], w[0].real)
        assert_close(code_value(t["r2"], name, k_hat)[0, 0], w[2].real)


@pytest.mark.parametrize("name", sorted(LATTICES))
def test_lattice_with_rotations_eliminated_is_the_taylor_expansion_of_its_schur_complement(name):
    f = longwave.rotating_forms(*ARGS[name])
    L = CONSTANTS["l"]

    def schur(x):   # rho omega^2 = 0: H_UU - H_Uw H_wU / H_ww
        H = bloch(name, x, k_hat)
        return H[:2, :2] - np.outer(H[:2, 2], H[2, :2]) / H[2, 2]

    def inertia(x):   # -d/d(rho omega^2) of the Schur complement with H_ww - rho omega^2 l^2/8, at 0
        H = bloch(name, x, k_hat)
        return np.outer(H[:2, 2], H[2, :2]) * (L**2 / 8) / H[2, 2] ** 2

    for k_hat in K_HATS:
        c, j = taylor(schur, (2, 4)), taylor(inertia, (2,))
        assert_close(code_value(f["Gamma"], name, k_hat), c[2].real)
        assert_close(code_value(f["Lambda"], name, k_hat), c[4].real)
        assert_close(code_value(f["J"], name, k_hat), j[2].real)


@pytest.mark.parametrize("name", sorted(LATTICES))
def test_lattice_tensors_are_direct_sums_over_its_contacts(name):
    n, _, K, area, harmonics = lattice(name)
    # N_p <K_il n_j n_k n_m n_n> l^4 = (1/area) sum_c l^4 K_il n_j n_k n_m n_n (the -n neighbours give the same)
    moment = np.einsum("cil,cj,ck,cm,cn->ijklmn", K, n, n, n, n) * CONSTANTS["l"] ** 4 / area
    for tensor, factor in ((longwave.A_consistent_tensor(*ARGS[name]), -1 / 12), (longwave.A_coupling_tensor(*ARGS[name]), -1 / 3)):
        got = code_value(sp.Matrix(tensor.reshape(8, 8)), name, K_HATS[0]).reshape((2,) * 6)
        assert_close(got, factor * moment)


# ---------------------------------------------------------------- the generated module's specification

NAMES = ("A_consistent", "A_coupling", "A_consistent_tensor", "christoffel_affine", "lambda_consistent",
         "lambda_eq31a", "christoffel_rotating", "lambda_rotating", "inertia_rotating")


def test_function_specs_name_shape_arguments_and_entries(monkeypatch):
    # each form replaced by symbols of its own name (the derivation is checked above): the specs must carry
    # them as they are, the tensors as the 8x8 matrices of eq. (37)'s order, rows (ijk), columns (lmn), 111..222
    def tensor(name):
        out = np.empty((2,) * 6, dtype=object)
        for idx in itertools.product(range(2), repeat=6):
            out[idx] = sp.Symbol(name + "".join(str(i + 1) for i in idx))
        return out

    def matrix(name):
        return sp.Matrix(2, 2, lambda i, j: sp.Symbol(f"{name}{i + 1}{j + 1}"))

    monkeypatch.setattr(longwave, "A_consistent_tensor", lambda: tensor("c"))
    monkeypatch.setattr(longwave, "A_coupling_tensor", lambda: tensor("x"))
    for name in ("christoffel_affine", "lambda_consistent", "lambda_eq31a"):
        monkeypatch.setattr(longwave, name, lambda name=name: matrix(name))
    monkeypatch.setattr(longwave, "rotating_forms", lambda: {n: matrix(n) for n in ("Gamma", "Lambda", "J")})
    longwave.function_specs.cache_clear()
    try:
        specs = longwave.function_specs()
    finally:
        longwave.function_specs.cache_clear()
    assert tuple(f.name for f in specs) == NAMES
    K = ("k_n", "k_s", "k_ns", "l", "N_p")
    args = [K] * 3 + [K + ("k1", "k2")] * 3 + [("k_n", "k_s", "k_ns", "G", "l", "N_p", "k1", "k2")] * 3
    shapes = [(8, 8), (8, 8), (2,) * 6] + [(2, 2)] * 6
    want = {}
    for name, letter in (("A_consistent", "c"), ("A_coupling", "x")):
        want[name] = {(4 * i + 2 * j + k, 4 * m + 2 * p + q): sp.Symbol(f"{letter}{i + 1}{j + 1}{k + 1}{m + 1}{p + 1}{q + 1}")
                      for i, j, k, m, p, q in itertools.product(range(2), repeat=6)}
    want["A_consistent_tensor"] = {idx: sp.Symbol("c" + "".join(str(i + 1) for i in idx))
                                   for idx in itertools.product(range(2), repeat=6)}
    for name, form in (("christoffel_affine", "christoffel_affine"), ("lambda_consistent", "lambda_consistent"),
                       ("lambda_eq31a", "lambda_eq31a"), ("christoffel_rotating", "Gamma"),
                       ("lambda_rotating", "Lambda"), ("inertia_rotating", "J")):
        want[name] = {(i, j): sp.Symbol(f"{form}{i + 1}{j + 1}") for i in range(2) for j in range(2)}
    for f, a, shape in zip(specs, args, shapes):
        assert f.args == a and f.shape == shape, f.name
        assert f.doc == longwave.DOCS[f.name]
        assert dict(f.entries) == want[f.name], f.name


def test_module_spec_names_the_module_its_density_and_its_shapes(monkeypatch):
    monkeypatch.setattr(longwave, "function_specs", lambda: ("the", "functions"))
    spec = longwave.module_spec()
    assert spec.name == "longwave_2d" and spec.command == "grainmech derive"
    assert spec.title == ("Consistent long-wave closed form of granular micromechanics (k^4 terms of the relative "
                          "displacement), any density.")
    assert spec.description == longwave.DESCRIPTION and spec.extra == {"shapes_doc": longwave.SHAPES_DOC}
    assert spec.density_kind == "fourier" and spec.harmonics == "arguments"
    assert spec.functions == ("the", "functions")
    # the printed density is the Fourier form of eq. (17a) with a2..b6
    t = sp.Symbol("t")
    xi = (1 + sum(sp.Symbol(f"a{m}") * sp.cos(m * t) + sp.Symbol(f"b{m}") * sp.sin(m * t) for m in (2, 4, 6))) / (2 * sp.pi)
    assert sp.expand(sp.sympify(spec.density_text) - xi) == 0


def test_render_renders_the_module_spec_with_codegen(monkeypatch):
    seen = []
    monkeypatch.setattr(longwave, "module_spec", lambda: "the spec")
    monkeypatch.setattr(codegen, "render", lambda spec: seen.append(spec) or "the text")
    assert longwave.render() == "the text" and seen == ["the spec"]
