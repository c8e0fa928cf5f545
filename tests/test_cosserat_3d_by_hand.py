"""The 3-D Cosserat modules by hand: ``derive/cosserat_3d.py`` (the plane-wave matrix, its spec and rendering) and
``runtime/mechanics/cosserat_3d.py`` (constants matched on a condensed cell, stability, refusals, branches).

The reference is the plane-wave Hessian written here with numpy from the energy of the module docstrings::

    W = 1/2 e.C.e + r.F.e + 1/2 r.kappa.r + 1/2 g.B.g,   e'_J = a_p k_q + a_q k_p (a_p k_p on the diagonal),
    r' = (k x a)/2 - b',   g_(3i+j) = -k_j b'_i,

over ``z = (a1, a2, a3, b'1, b'2, b'3)``: with ``e' = Ee z``, ``r' = Er z``, ``g = Eg z`` (matrices filled here entry by
entry, the cross product as its skew matrix), ``K = Ee^T C Ee + Er^T F Ee + Ee^T F^T Er + Er^T kappa Er + Eg^T B Eg``,
and its orders in ``k`` taken term by term (``Ee``, ``Eg`` and ``Er``'s ``k x a`` are linear in ``k``, ``Er``'s ``-b'``
is not).  A mutant of derive/ does not change the committed generated/cosserat_3d.py, so the derive tests call the
derivation itself.  The runtime's matching is checked on hand-made condensed cells: a stand-in whose ``at(p, n)`` is
``V T K_p(n) T^H`` of chosen constants (``T = diag(1, 1, 1, i, i, i)``), so the match must give those constants back,
with terms the Cosserat form has no place for added where their residual is known.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import sympy as sp

from grainmech.derive import cosserat_3d as d3
from grainmech.errors import NonFiniteResultError
from grainmech.runtime.assembly import hexagonal
from grainmech.runtime.assembly.lattices import simple_cubic
from grainmech.runtime.mechanics import cosserat_3d as c3
from grainmech.runtime.mechanics.dispersion import RHO_DEFAULT, bloch_system

UNIT = 1e15          # kN s^2/mm^4 in kg/m^3
EPS = np.finfo(float).eps
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
rng = np.random.default_rng(3103)


def spd(n, scale):
    X = rng.standard_normal((n, n))
    return scale * (X @ X.T / n + 0.5 * np.eye(n))


def symmetrised_by_hand(B):
    """``S[(i j), (k l)] = (B[(i j), (k l)] + B[(i l), (k j)]) / 2`` by loops over the four indices."""
    S = np.zeros((9, 9))
    for i in range(3):
        for jj in range(3):
            for kk in range(3):
                for ll in range(3):
                    S[3 * i + jj, 3 * kk + ll] = 0.5 * (B[3 * i + jj, 3 * kk + ll] + B[3 * i + ll, 3 * kk + jj])
    return S


# constants of a general (triclinic, non-centrosymmetric) continuum; B symmetric and symmetric under j <-> l
E9 = spd(9, 10.0)
C0, F0, KAPPA0 = E9[:6, :6].copy(), E9[6:, :6].copy(), E9[6:, 6:].copy()
B0 = symmetrised_by_hand(spd(9, 0.5))
RHO0, J0 = 2300.0, 0.07
K0 = np.array([0.62, -0.35, 0.41])


def cross_matrix(k):
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def linear_pieces(k):
    """``Ee`` [6, 6], ``Er1`` [3, 6] (the ``(k x a)/2`` part), ``Er0`` [3, 6] (the ``-b'`` part), ``Eg`` [9, 6]."""
    Ee = np.zeros((6, 6))
    for J, (p, q) in enumerate(VOIGT):
        if p == q:
            Ee[J, p] = k[p]
        else:
            Ee[J, p], Ee[J, q] = k[q], k[p]
    Er1 = np.zeros((3, 6))
    Er1[:, :3] = cross_matrix(k) / 2
    Er0 = np.zeros((3, 6))
    Er0[:, 3:] = -np.eye(3)
    Eg = np.zeros((9, 6))
    for i in range(3):
        for jj in range(3):
            Eg[3 * i + jj, 3 + i] = -k[jj]
    return Ee, Er1, Er0, Eg


def orders_by_hand(C, F, kappa, B, k):
    """``K_0, K_1(k), K_2(k)`` [6, 6]: the terms of ``K`` of each degree in ``k``."""
    Ee, Er1, Er0, Eg = linear_pieces(k)
    K0 = Er0.T @ kappa @ Er0
    K1 = Er0.T @ F @ Ee + Ee.T @ F.T @ Er0 + Er0.T @ kappa @ Er1 + Er1.T @ kappa @ Er0
    K2 = Ee.T @ C @ Ee + Er1.T @ F @ Ee + Ee.T @ F.T @ Er1 + Er1.T @ kappa @ Er1 + Eg.T @ B @ Eg
    return K0, K1, K2


def stiffness_by_hand(C=C0, F=F0, kappa=KAPPA0, B=B0, k=K0):
    return sum(orders_by_hand(C, F, kappa, B, k))


def dynamical_by_hand(C=C0, F=F0, kappa=KAPPA0, B=B0, k=K0, rho=RHO0, j=J0):
    m = rho * np.array([1.0, 1.0, 1.0, j, j, j]) / UNIT
    return stiffness_by_hand(C, F, kappa, B, k) / np.sqrt(np.outer(m, m))


#: sums of a few dozen products of numbers of one magnitude on both sides: 1e-12 of the largest entry is far above
#: their round-off and far below a wrong term (each term of the constants above is 1e-3 of the largest or more)
RTOL = 1e-12


def assert_close(got, want):
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * np.abs(want).max())


def value_of(name, C, F, kappa, B, k, rho, j):
    """The number of a symbol of derive/cosserat_3d.py, read from its name (1-based indices)."""
    plain = {"k1": k[0], "k2": k[1], "k3": k[2], "rho": rho, "j": j}
    if name in plain:
        return plain[name]
    prefix, digits = name.rsplit("_", 1)
    return {"C_M": C, "F": F, "kappa": kappa, "B": B}[prefix][int(digits[0]) - 1, int(digits[1]) - 1]


def evaluate(M, C=C0, F=F0, kappa=KAPPA0, B=B0, k=K0, rho=RHO0, j=J0):
    subs = {s: sp.Float(value_of(str(s), C, F, kappa, B, k, rho, j), 30) for s in M.free_symbols}
    return np.array(M.xreplace(subs).evalf(30).tolist(), dtype=float)


# ---- derive/cosserat_3d.py ---------------------------------------------------------------------------------------

def test_the_plane_wave_pieces_by_hand():
    a1, a2, a3 = d3.a
    k1, k2, k3 = d3.k
    b1, b2, b3 = d3.bp
    assert list(d3.strain()) == [a1 * k1, a2 * k2, a3 * k3, a2 * k3 + a3 * k2, a1 * k3 + a3 * k1, a1 * k2 + a2 * k1]
    # (k x a)/2 - b' by components
    want = [(k2 * a3 - k3 * a2) / 2 - b1, (k3 * a1 - k1 * a3) / 2 - b2, (k1 * a2 - k2 * a1) / 2 - b3]
    assert all(sp.expand(g - w) == 0 for g, w in zip(d3.relative_rotation(), want))
    assert list(d3.curvature()) == [-k1 * b1, -k2 * b1, -k3 * b1, -k1 * b2, -k2 * b2, -k3 * b2,
                                    -k1 * b3, -k2 * b3, -k3 * b3]
    assert d3.UNKNOWNS == (a1, a2, a3, b1, b2, b3)


def test_the_energy_at_a_point_by_hand():
    z = np.array([0.3, -0.7, 0.2, 0.45, -0.15, 0.6])
    Ee, Er1, Er0, Eg = linear_pieces(K0)
    e, r, g = Ee @ z, (Er1 + Er0) @ z, Eg @ z
    want = 0.5 * e @ C0 @ e + r @ F0 @ e + 0.5 * r @ KAPPA0 @ r + 0.5 * g @ B0 @ g
    W = d3.energy().xreplace(dict(zip(d3.UNKNOWNS, [sp.Float(v, 30) for v in z])))
    got = float(evaluate(sp.Matrix([[W]]))[0, 0])
    # the four terms in double precision against 30 digits: a few ulps of the largest term
    assert abs(got - want) <= 1e-13 * (abs(e @ C0 @ e) + abs(r @ F0 @ e) + abs(r @ KAPPA0 @ r) + abs(g @ B0 @ g))


def test_stiffness_and_dynamical_matrices_are_the_plane_wave_by_hand():
    assert_close(evaluate(d3.stiffness_matrix()), stiffness_by_hand())
    assert_close(evaluate(d3.dynamical_matrix()), dynamical_by_hand())
    # j apart from 1 on each rotation row and column: sqrt(j) once per side
    assert_close(evaluate(d3.dynamical_matrix(), j=4.0), dynamical_by_hand(j=4.0))


def test_the_check_matrix_is_the_plane_wave_by_hand():
    got = d3.check_matrix(C0.tolist(), F0.tolist(), KAPPA0.tolist(), B0.tolist(), K0.tolist(), RHO0, J0)
    assert got.dtype == float and got.shape == (6, 6)
    assert_close(got, dynamical_by_hand())


ARGS = tuple([f"C_M_{r + 1}{c + 1}" for r in range(6) for c in range(r, 6)]
             + [f"F_{r + 1}{c + 1}" for r in range(3) for c in range(6)]
             + [f"kappa_{r + 1}{c + 1}" for r in range(3) for c in range(r, 3)]
             + [f"B_{r + 1}{c + 1}" for r in range(9) for c in range(r, 9)] + ["k1", "k2", "k3", "rho", "j"])
SOURCES = ([f"C_M[..., {r}, {c}]" for r in range(6) for c in range(r, 6)]
           + [f"F[..., {r}, {c}]" for r in range(3) for c in range(6)]
           + [f"kappa[..., {r}, {c}]" for r in range(3) for c in range(r, 3)]
           + [f"B[..., {r}, {c}]" for r in range(9) for c in range(r, 9)]
           + ["k[..., 0]", "k[..., 1]", "k[..., 2]", "rho", "j"])


def test_module_spec_function_arguments_and_wrapper():
    spec = d3.module_spec()
    assert spec.name == "cosserat_3d" and spec.command == "grainmech derive"
    assert d3.module_spec("grainmech derive --dim 3").command == "grainmech derive --dim 3"
    assert spec.title == ("Plane-wave dispersion of a 3-D Cosserat (micropolar) continuum identified from sphere "
                          "assemblies.")
    assert spec.description.startswith("Unknowns: the displacement ``u = (u1, u2, u3)``")
    # the module docstring from its second paragraph to the units, without the blank lines that follow them
    assert spec.description.endswith("makes ``omega^2 = 1e15 K / rho`` in (rad/s)^2.")
    assert "The module is printed" not in spec.description and "\n\n\n" not in spec.description
    assert spec.density_kind == "cosserat_3d" and spec.density_text == ""
    assert spec.extra["template"] == "dispersion.tmpl.py"
    (f,) = spec.functions
    assert f.name == "cosserat" and f.args == ARGS and f.shape == (6, 6) and f.doc == d3.DOC
    M = sp.zeros(6, 6)
    for idx, e in f.entries:
        M[idx] = e
    assert_close(evaluate(M), dynamical_by_hand())
    w = spec.extra["wrappers"]
    assert list(w) == ["cosserat"]
    assert w["cosserat"]["params"] == ["C_M", "F", "kappa", "B", "k", "rho", "j"]
    assert w["cosserat"]["sources"] == SOURCES
    assert w["cosserat"]["checks"] == [{"name": "C_M", "shape": [6, 6], "symmetric": True},
                                       {"name": "F", "shape": [3, 6], "symmetric": False},
                                       {"name": "kappa", "shape": [3, 3], "symmetric": True},
                                       {"name": "B", "shape": [9, 9], "symmetric": True},
                                       {"name": "k", "shape": [3], "symmetric": False}]


def test_the_rendered_module_computes_the_plane_wave_by_hand():
    text = d3.render()
    namespace: dict = {}
    exec(compile(text, "cosserat_3d.py", "exec"), namespace)
    got = namespace["cosserat"](C0, F0, KAPPA0, B0, K0, RHO0, J0)
    assert_close(got, dynamical_by_hand())
    assert text.startswith('"""Plane-wave dispersion of a 3-D Cosserat (micropolar) continuum')
    with pytest.raises(ValueError, match="F must have shape"):
        namespace["cosserat"](C0, F0.T, KAPPA0, B0, K0, RHO0, J0)


# ---- runtime/mechanics/cosserat_3d.py: the pieces --------------------------------------------------------------

def test_unpack_reads_the_upper_triangles_row_by_row_in_parameter_order():
    C, F, kappa, B = c3.unpack(np.arange(90.0))
    assert C[0, 0] == 0 and C[0, 5] == 5 and C[1, 1] == 6 and C[1, 5] == 10 and C[5, 5] == 20 and C[5, 0] == 5
    assert F.shape == (3, 6) and F[0, 0] == 21 and F[0, 5] == 26 and F[1, 0] == 27 and F[2, 5] == 38
    assert kappa[0, 0] == 39 and kappa[0, 2] == 41 and kappa[1, 1] == 42 and kappa[2, 2] == 44 and kappa[2, 0] == 41
    assert B[0, 0] == 45 and B[0, 8] == 53 and B[1, 1] == 54 and B[8, 8] == 89 and B[8, 0] == 53
    for M in (C, kappa, B):
        assert np.array_equal(M, M.T)


def test_unit_directions_and_the_real_form():
    n = c3.unit_directions()
    assert n.shape == (16, 3)
    np.testing.assert_array_equal(n[0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(n[13], np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0), rtol=0, atol=EPS)
    np.testing.assert_allclose(n[15], np.array([-2.0, 1.0, 4.0]) / np.sqrt(21.0), rtol=0, atol=EPS)
    # T^H H T with T = diag(1, 1, 1, i, i, i): the (u, phi) blocks times -i, the (phi, u) ones times i
    H = np.arange(36.0).reshape(6, 6) + 0j
    want = H.copy()
    want[:3, 3:] *= 1j
    want[3:, :3] *= -1j
    np.testing.assert_array_equal(c3.real_form(H), want)


def test_stiffness_parts_are_the_orders_of_k_by_hand():
    theta = np.concatenate([C0[np.triu_indices(6)], F0.reshape(-1), KAPPA0[np.triu_indices(3)], B0[np.triu_indices(9)]])
    n = np.array([[0.3, -0.5, 0.81], [1.0, 0.0, 0.0]])
    parts = c3.stiffness_parts(theta, n)
    for m in range(2):
        for p, want in enumerate(orders_by_hand(C0, F0, KAPPA0, B0, n[m])):
            np.testing.assert_allclose(parts[p][m], want, rtol=0, atol=RTOL * np.abs(want).max() + 1e-300)


def test_the_curvature_projection_by_loops():
    B = rng.standard_normal((9, 9))
    np.testing.assert_allclose(c3.symmetrise_curvature(B), symmetrised_by_hand(B), rtol=0, atol=EPS * 4)
    np.testing.assert_array_equal(c3.symmetrise_curvature(np.eye(9, dtype=int)), symmetrised_by_hand(np.eye(9)))


# ---- the matching on hand-made condensed cells ---------------------------------------------------------------

T = np.diag([1.0, 1.0, 1.0, 1j, 1j, 1j])


class HandCell:
    """A condensed cell (the interface :func:`.cosserat_3d.match_constants` reads): ``at(p, n)`` = ``V T K_p T^H``
    of chosen constants, plus ``extra[p](n)`` [6, 6] complex, terms given in the real form."""

    def __init__(self, C, F, kappa, B, volume=2.0, mass=(3.0, 3.0, 3.0, 0.6, 0.6, 0.6), extra=None, n_grains=7):
        self.constants = (C, F, kappa, B)
        self.volume = volume
        self.mass = np.array(mass)
        self.extra = extra or {}
        self.diagnostics = {"n_grains": n_grains, "solver": "hand"}

    def real_orders(self, p, n):
        return np.array([orders_by_hand(*self.constants, row)[p] + self.extra.get(p, lambda r: 0)(row) for row in n])

    def at(self, p, n):
        with np.errstate(invalid="ignore"):      # an inf of the non-finite cells times a zero of T is NaN, as meant
            return self.volume * (T @ self.real_orders(p, np.atleast_2d(n)) @ T.conj().T)


def test_the_match_gives_the_constants_of_a_hand_cell_back():
    cell = HandCell(C0, F0, KAPPA0, B0)
    c = c3.match_constants(cell)
    # least squares on exact data of 16 directions, design columns of one magnitude: 1e-10 of the largest entry
    # bounds the round-off of the normal equations' solution (condition of the designs ~1e2)
    for got, want in ((c.C_M, C0), (c.F, F0), (c.kappa, KAPPA0), (c.B, B0)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())
    # rho = m / V in kg/m^3 and j = I / m: one or two correctly rounded divisions
    assert c.rho == pytest.approx(1.5e15, rel=4 * EPS) and c.j == pytest.approx(0.2, rel=4 * EPS)
    assert set(c.residuals) == {"k0", "k1", "k2"} and c.residual == max(c.residuals.values()) < 1e-12
    assert c.determined == ("kappa", "B", "rho", "j") and c.fitted == ("F", "C_M")
    assert c.stable is True
    assert set(c.diagnostics) == {"n_grains", "solver", "imaginary_part", "n_directions"}
    assert c.diagnostics["n_grains"] == 7 and c.diagnostics["solver"] == "hand" and c.diagnostics["n_directions"] == 16
    assert c.diagnostics["imaginary_part"] < 1e-12


def test_a_cell_with_kappa_zero_has_zero_residuals_where_nothing_is_to_fit_and_is_unstable():
    cell = HandCell(C0, np.zeros((3, 6)), np.zeros((3, 3)), B0)
    c = c3.match_constants(cell)
    # no order k^0 and k^1 at all: their residuals are 0 by definition, not 0/0
    assert c.residuals["k0"] == 0.0 and c.residuals["k1"] == 0.0 and c.residuals["k2"] < 1e-12
    np.testing.assert_allclose(c.C_M, C0, rtol=0, atol=1e-10 * np.abs(C0).max())
    assert c.stable is False and np.array_equal(c.kappa, np.zeros((3, 3)))


def test_terms_without_a_cosserat_place_stay_in_the_residuals_and_the_imaginary_part_is_reported():
    """An odd order-1 term on the translation block (n.c) S, S symmetric, is orthogonal to every column of F's and
    kappa's design (they fill the translation-rotation blocks only), so the fit keeps F and its residual is
    ``|X| / |K_1 + X|`` over the 16 directions; an imaginary 0.125 on the order-2 translation block (in the real
    form, divided by V = 2 exactly) is what ``imaginary_part`` reports."""
    S = np.array([[1.0, 0.2, -0.3], [0.2, 0.5, 0.1], [-0.3, 0.1, 2.0]])
    c_vec = np.array([0.4, -1.1, 0.7])

    def x1(n):
        X = np.zeros((6, 6))
        X[:3, :3] = (n @ c_vec) * S
        return X

    def x2(n):
        X = np.zeros((6, 6), dtype=complex)
        X[:3, :3] = 0.125j
        return X

    cell = HandCell(C0, F0, KAPPA0, B0, extra={1: x1, 2: x2})
    c = c3.match_constants(cell)
    n = c3.unit_directions()
    K1 = np.array([orders_by_hand(C0, F0, KAPPA0, B0, row)[1] for row in n])
    X = np.array([x1(row) for row in n])
    want = np.linalg.norm(X) / np.linalg.norm(K1 + X)
    assert 0.05 < want < 1
    # the residual of a least-squares fit whose other part is exact: round-off of the fit relative to |K_1|
    assert c.residuals["k1"] == pytest.approx(want, rel=1e-10)
    assert c.residual == c.residuals["k1"] and c.residuals["k0"] < 1e-12 and c.residuals["k2"] < 1e-12
    np.testing.assert_allclose(c.F, F0, rtol=0, atol=1e-10 * np.abs(F0).max())
    assert c.diagnostics["imaginary_part"] == pytest.approx(0.125, rel=1e-12)
    # the residual is relative: the same cell at 1e-4 of its stiffness (every order's norm below 1) has the same one
    small = HandCell(1e-4 * C0, 1e-4 * F0, 1e-4 * KAPPA0, 1e-4 * B0, extra={1: lambda n: 1e-4 * x1(n)})
    assert np.linalg.norm(1e-4 * (K1 + X)) < 1
    assert c3.match_constants(small).residuals["k1"] == pytest.approx(want, rel=1e-10)


def test_the_match_refuses_a_disk_condensation_and_names_a_non_finite_one():
    cell = HandCell(C0, F0, KAPPA0, B0, mass=(1.0, 1.0, 0.1))
    with pytest.raises(ValueError, match=re.escape(
            "a 3-D Cosserat match needs the condensation of a sphere cell onto 6 macro fields, got 3")):
        c3.match_constants(cell)
    bad = HandCell(C0, F0, KAPPA0, B0, n_grains=5, extra={2: lambda n: np.full((6, 6), np.nan)})
    with pytest.raises(NonFiniteResultError, match=r"^cosserat_3d constants\['C_M'\] has .* for 5 spheres; "):
        c3.match_constants(bad)
    bad.diagnostics = {}
    with pytest.raises(NonFiniteResultError, match=r"for \? spheres"):
        c3.match_constants(bad)
    # an inf in order k^0 (or k^1) makes kappa (or F) non-finite: named as such, before the next order uses it
    for p, name in ((0, "kappa"), (1, "F")):
        def x(n):
            X = np.zeros((6, 6))
            X[4, 4 if p == 0 else 1] = np.inf
            return X

        with pytest.raises(NonFiniteResultError, match=rf"^cosserat_3d constants\['{name}'\] has .* for 7 spheres; "):
            c3.match_constants(HandCell(C0, F0, KAPPA0, B0, extra={p: x}))


# ---- stability and refusals -------------------------------------------------------------------------------------

def constants(C=None, F=None, kappa=None, B=None, rho=1000.0, j=0.25):
    return c3.CosseratConstants3D(
        C_M=np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]) if C is None else C, F=np.zeros((3, 6)) if F is None else F,
        kappa=np.diag([1.5, 2.5, 3.5]) if kappa is None else kappa, B=np.diag(np.arange(1.0, 10.0)) if B is None else B,
        rho=rho, j=j, determined=("kappa", "B", "rho", "j"), fitted=("F", "C_M"), residual=0.0,
        residuals={"k0": 0.0, "k1": 0.0, "k2": 0.0}, stable=True)


def test_stability_needs_each_part_positive():
    assert c3.is_stable(constants()) and c3.refusal(constants()) is None
    assert not c3.is_stable(constants(kappa=np.diag([1.0, -1.0, 2.0])))
    assert not c3.is_stable(constants(B=np.diag([1.0] * 8 + [-1.0])))
    assert not c3.is_stable(constants(rho=0.0)) and not c3.is_stable(constants(j=0.0))
    assert not c3.is_stable(constants(rho=-1.0)) and not c3.is_stable(constants(j=-1.0))
    # any positive inertia, however small in these units
    assert c3.is_stable(constants(rho=0.5, j=0.25)) and c3.refusal(constants(rho=0.5, j=0.25)) is None
    assert c3.refusal(constants(rho=0.0)).startswith("the inertia is not positive definite (rho = 0 kg/m^3")
    # a coupling F that makes [[C, F^T], [F, kappa]] indefinite although C and kappa are positive:
    # e = e1, r = -e1 gives C_11 - 2 F_11 + kappa_11 = 1 - 4 + 1.5 < 0
    F = np.zeros((3, 6))
    F[0, 0] = 2.0
    assert not c3.is_stable(constants(F=F))
    assert c3.refusal(constants(F=F)).startswith("the Cosserat energy [[C, F^T], [F, kappa]] is not positive definite")


def test_the_refusals_name_the_constant_and_its_eigenvalues():
    assert c3.refusal(constants(kappa=np.diag([-1.0, 2.0, 3.0]))) == (
        "the Cosserat energy [[C, F^T], [F, kappa]] is not positive definite "
        "(eigenvalues -1, 1, 2, 2, 3, 3, 4, 5, 6 GPa)")
    assert c3.refusal(constants(B=np.diag([0.5, -0.25] + [1.0] * 7))) == (
        "the curvature stiffness B is not positive definite (eigenvalues -0.25, 0.5, 1, 1, 1, 1, 1, 1, 1 kN): the "
        "tangential springs soften a rotation gradient more than the rolling stiffness G (and the twisting G_t) "
        "stiffen it")
    assert c3.refusal(constants(rho=-12.5, j=0.03125)) == (
        "the inertia is not positive definite (rho = -12.5 kg/m^3, j = 0.03125 mm^2)")
    assert c3.refusal(constants(rho=12.5, j=0.0)) == "the inertia is not positive definite (rho = 12.5 kg/m^3, j = 0 mm^2)"
    # energy first, then B, then the inertia
    assert c3.refusal(constants(kappa=-np.eye(3), B=-np.eye(9), rho=-1.0)).startswith("the Cosserat energy")
    assert c3.refusal(constants(B=-np.eye(9), rho=-1.0)).startswith("the curvature stiffness B")


def test_the_record_has_its_keys_units_and_plain_types():
    c = constants()
    doc = c.to_dict()
    assert list(doc) == ["units", "C_M", "F", "kappa", "B", "rho", "j", "determined", "fitted", "residual",
                         "residuals", "stable", "diagnostics"]
    assert doc["units"] == {"C_M": "GPa", "F": "GPa", "kappa": "GPa", "B": "kN", "rho": "kg/m^3", "j": "mm^2"}
    assert doc["C_M"][5][5] == 6.0 and doc["kappa"][2][2] == 3.5 and doc["B"][8][8] == 9.0 and doc["F"] == [[0.0] * 6] * 3
    assert doc["rho"] == 1000.0 and doc["j"] == 0.25 and type(doc["rho"]) is float
    assert doc["determined"] == ["kappa", "B", "rho", "j"] and doc["fitted"] == ["F", "C_M"]
    assert doc["residuals"] == {"k0": 0.0, "k1": 0.0, "k2": 0.0} and doc["residual"] == 0.0
    assert doc["stable"] is True and doc["diagnostics"] == {}


# ---- branches ------------------------------------------------------------------------------------------------------

def test_the_branches_are_the_hand_dynamical_matrix_eigenpairs():
    c = constants(C=C0, F=F0, kappa=KAPPA0, B=B0, rho=RHO0, j=J0)
    k = np.array([K0, [0.0, 0.0, 0.0], [-0.2, 0.9, 0.05]])
    w, V = c3.cosserat_omega_3d(c, k.tolist())
    assert w.shape == (3, 6) and V.shape == (3, 6, 6)
    for m in range(3):
        D = dynamical_by_hand(k=k[m])
        w2 = np.linalg.eigvalsh(D)
        want = np.sqrt(np.clip(w2, 0.0, None))
        # a 6x6 symmetric eigenproblem: a few ulps of the largest eigenvalue (omega^2 ~ 1e13 here)
        np.testing.assert_allclose(w[m] ** 2, want**2, rtol=0, atol=1e-12 * w2.max())
        # unit eigenvectors of D
        np.testing.assert_allclose(D @ V[m], V[m] * w2[None], rtol=0, atol=1e-12 * w2.max())
    # k = 0: three translations at exactly zero (the translation rows of D vanish), rotations at kappa / (rho j)
    np.testing.assert_array_equal(w[1, :3], 0.0)
    np.testing.assert_allclose(w[1, 3:] ** 2, np.linalg.eigvalsh(KAPPA0) * UNIT / (RHO0 * J0), rtol=1e-12)
    # |k| = 1e-9 1/mm: the acoustic omega^2 (~1e-5 (rad/s)^2) is below the eigensolver's round-off (eps times the
    # largest, ~1e-2), which may come out negative: the branches are still finite, at least 0 and that small
    w, _ = c3.cosserat_omega_3d(c, [[1e-9, 2e-9, -1e-9], [0.0, 3e-9, 1e-9]])
    top = np.linalg.eigvalsh(dynamical_by_hand(k=np.zeros(3))).max()
    assert np.all(np.isfinite(w)) and np.all(w >= 0) and np.all(w[:, :3] ** 2 <= 1e-12 * top)


def test_the_branches_refuse_unstable_constants_and_bad_wavevectors_by_name():
    with pytest.raises(ValueError, match=re.escape("cosserat_omega_3d: the inertia is not positive definite (rho = 1000")):
        c3.cosserat_omega_3d(constants(j=-0.5), np.zeros((1, 3)))
    with pytest.raises(ValueError, match=re.escape("cosserat_omega_3d: the curvature stiffness B")):
        c3.cosserat_omega_3d(constants(B=-np.eye(9)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match=re.escape("wavevectors must have shape [m, 3] (1/mm), got [1, 2]")):
        c3.cosserat_omega_3d(constants(), np.zeros((1, 2)))
    with pytest.raises(ValueError, match=re.escape("wavevectors must have shape [m, 3] (1/mm), got [3]")):
        c3.cosserat_omega_3d(constants(), [0.1, 0.2, 0.3])


# ---- identify_cosserat_3d's inputs and refusals --------------------------------------------------------------------

KN, KS, G, GT = 17.5, 8.75, 5.0, 3.0


def sc_B(G_, G_t, k_s=KS, d=1.0):
    """Simple cubic lattice, by hand (tests/test_cosserat_3d.py): ``B[(i a), (k a)] = D_ik / d``,
    ``D = G_t n n + (G - K_s R^2)(I - n n)``, ``n = e_a``."""
    B = np.zeros((9, 9))
    for a in range(3):
        n = np.eye(3)[a]
        D = G_t * np.outer(n, n) + (G_ - k_s * (d / 2) ** 2) * (np.eye(3) - np.outer(n, n))
        for i in range(3):
            for kk in range(3):
                B[3 * i + a, 3 * kk + a] = D[i, kk] / d
    return B


def test_identify_passes_every_constant_to_the_bloch_system():
    sc = simple_cubic(1, 1, 1)
    # one sphere, sparse products: a few hundred ulps of the largest entry
    tol = 1e3 * EPS
    c = c3.identify_cosserat_3d(sc, k_n=KN, k_s=KS, G=G, G_t=GT, rho=1000.0)
    np.testing.assert_allclose(c.B, sc_B(G, GT), rtol=0, atol=tol * G)
    np.testing.assert_allclose(c.rho, 1000.0 * np.pi / 6, rtol=tol)
    np.testing.assert_allclose(c.C_M[0, 0], KN, rtol=tol)
    # G_t omitted: the Bloch system's default, G_t = G; rho omitted: RHO_DEFAULT
    c = c3.identify_cosserat_3d(sc, k_n=KN, k_s=KS, G=G)
    np.testing.assert_allclose(c.B, sc_B(G, G), rtol=0, atol=tol * G)
    np.testing.assert_allclose(c.rho, RHO_DEFAULT * np.pi / 6, rtol=tol)
    # a prebuilt Bloch system is used as it is (the constants given beside it are not read)
    bs = bloch_system(sc, k_n=KN, k_s=KS, G=G, G_t=GT, rho=1000.0)
    c = c3.identify_cosserat_3d(bloch=bs, k_n=1.0, k_s=1.0)
    np.testing.assert_allclose(c.B, sc_B(G, GT), rtol=0, atol=tol * G)


def test_identify_refusals_in_their_words():
    sc = simple_cubic(1, 1, 1)
    with pytest.raises(ValueError, match="^identify_cosserat_3d needs an assembly or a Bloch system$"):
        c3.identify_cosserat_3d(k_n=KN, k_s=KS)
    disks = hexagonal(1, 2)
    with pytest.raises(ValueError, match=re.escape(
            "the 3-D Cosserat continuum is for spheres (u, phi with 3 components each); the assembly is 2-D: use "
            "cosserat.identify_cosserat")):
        c3.identify_cosserat_3d(disks, k_n=KN, k_s=KS, G=G)
    with pytest.raises(ValueError, match="^the 3-D Cosserat continuum is for spheres; the assembly is 2-D$"):
        c3.identify_cosserat_3d(bloch=bloch_system(disks, k_n=KN, k_s=KS, G=G), k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match=re.escape(
            "the assembly has no rotations (K_s = G = G_t = 0 on every contact): there is no micro-rotation to "
            "identify")):
        c3.identify_cosserat_3d(sc, k_n=KN, k_s=0.0)
    with pytest.raises(ValueError, match=re.escape(
            "the Cosserat energy is not positive definite: no contact has K_s > 0, so a uniform rotation of the "
            "spheres costs nothing (kappa = 0)")):
        c3.identify_cosserat_3d(sc, k_n=KN, k_s=0.0, G=G)
    with pytest.raises(ValueError, match=r"^identify_cosserat_3d: the curvature stiffness B is not positive definite "
                                         r"\(eigenvalues .* kN\): the tangential springs soften"):
        c3.identify_cosserat_3d(sc, k_n=KN, k_s=KS)
