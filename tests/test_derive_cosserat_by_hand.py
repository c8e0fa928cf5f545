"""``derive/cosserat.py`` by hand: the Cosserat continuum's plane-wave matrix against the plane wave substituted here.

A mutant of derive/ does not change the committed generated/cosserat_2d.py, so these tests call the derivation
itself (tests/test_cosserat.py checks the generated module).  Expected values are independent of the module's
Hessian: the plane wave ``u = a e^{i k.x}``, ``phi = i b' e^{i k.x}`` differentiated here by sympy, its strain,
rotation ``omega = 1/2 (u2,1 - u1,2)``, relative rotation ``r = omega - phi`` and curvature ``phi_,i`` formed
here, and the matrix ``Re(Q^H W Q)`` over the fields of unit amplitudes with the energy's 6x6 block matrix
``[[C, F, 0], [F^T, kappa, 0], [0, 0, B]]``; along e1 with ``F = 0`` the transverse wave and the rotation
couple in a 2x2 block whose determinant is written out by hand.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from grainmech.derive import cosserat

x1, x2 = sp.symbols("x1 x2", real=True)
UNIT = 1e15   # kN s^2/mm^4 in kg/m^3
C = np.array([[30.0, 11.0, 1.5], [11.0, 24.0, -2.0], [1.5, -2.0, 9.0]])
F = np.array([0.8, -1.3, 0.6])
B = np.array([[0.04, 0.011], [0.011, 0.03]])
KAPPA, RHO, J = 4.5, 2650.0, 0.012
K_VEC = np.array([0.62, -0.35])


def value_of(symbol, C_, F_, kappa, B_, k, rho, j):
    """The number standing for a symbol of the module, read from its name (``C_M_ij``, ``B_ij`` 1-based, ``F_n``)."""
    name = str(symbol)
    plain = {"k1": k[0], "k2": k[1], "rho": rho, "j": j, "kappa": kappa}
    if name in plain:
        return plain[name]
    prefix, digits = name.rsplit("_", 1)
    if prefix == "F":
        return F_[int(digits) - 1]
    return {"C_M": C_, "B": B_}[prefix][int(digits[0]) - 1, int(digits[1]) - 1]


def evaluate(M, C_=C, F_=F, kappa=KAPPA, B_=B, k=K_VEC, rho=RHO, j=J):
    subs = {s: sp.Float(value_of(s, C_, F_, kappa, B_, k, rho, j), 30) for s in M.free_symbols}
    return np.array(M.xreplace(subs).evalf(30).tolist(), dtype=float)


def stiffness_by_hand(C_=C, F_=F, kappa=KAPPA, B_=B, k=K_VEC):
    """Re(Q^H W Q), Q the (e11, e22, 2 e12, r, phi_,1, phi_,2) of the three unit amplitudes (a1, a2, b')."""
    phase = sp.exp(sp.I * (k[0] * x1 + k[1] * x2))
    Q = []
    for z in np.eye(3):
        u = [z[0] * phase, z[1] * phase]
        phi = sp.I * z[2] * phase
        d = [[sp.diff(u[i], x) for x in (x1, x2)] for i in range(2)]
        q = [d[0][0], d[1][1], d[0][1] + d[1][0], (d[1][0] - d[0][1]) / 2 - phi, sp.diff(phi, x1), sp.diff(phi, x2)]
        Q.append([complex(sp.N(e.subs({x1: 0, x2: 0}))) for e in q])
    Q = np.array(Q)
    W = np.zeros((6, 6))
    W[:3, :3], W[:3, 3], W[3, :3], W[3, 3], W[4:, 4:] = C_, F_, F_, kappa, B_
    H = Q.conj() @ W @ Q.T
    assert np.abs(H.imag).max() <= 1e-12 * np.abs(H).max()   # real after b = i b' (round-off only)
    return H.real


def dynamical_by_hand(rho=RHO, j=J, **kw):
    m = rho * np.array([1.0, 1.0, j]) / UNIT
    return stiffness_by_hand(**kw) / np.sqrt(np.outer(m, m))


#: sums of a few dozen products of numbers of one magnitude in double precision on both sides: 1e-12 of the
#: largest entry is far above their round-off and far below a wrong term (each term is 1e-3 of it or more)
RTOL = 1e-12


def assert_close(got, want):
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * np.abs(want).max())


def test_the_plane_wave_pieces_by_hand():
    a1, a2 = cosserat.a
    k1, k2, bp = cosserat.k1, cosserat.k2, cosserat.bp
    assert list(cosserat.strain()) == [a1 * k1, a2 * k2, a1 * k2 + a2 * k1]
    assert sp.expand(cosserat.relative_rotation() - (a2 * k1 / 2 - a1 * k2 / 2 - bp)) == 0
    assert list(cosserat.curvature()) == [-k1 * bp, -k2 * bp]
    # the energy at a point: 1/2 e.C.e + r F.e + 1/2 kappa r^2 + 1/2 g.B.g with the pieces above, by hand
    z = {a1: 0.3, a2: -0.7, bp: 0.45}
    e = np.array([0.3 * K_VEC[0], -0.7 * K_VEC[1], 0.3 * K_VEC[1] - 0.7 * K_VEC[0]])
    r = (-0.7 * K_VEC[0] - 0.3 * K_VEC[1]) / 2 - 0.45
    g = -K_VEC * 0.45
    want = 0.5 * e @ C @ e + r * F @ e + 0.5 * KAPPA * r**2 + 0.5 * g @ B @ g
    got = float(evaluate(sp.Matrix([[cosserat.energy().xreplace(z)]]))[0, 0])
    assert abs(got - want) <= 1e-13 * (0.5 * abs(e @ C @ e) + abs(r * F @ e) + KAPPA * r**2)


def test_stiffness_and_dynamical_matrices_are_the_plane_wave_by_hand():
    assert_close(evaluate(cosserat.stiffness_matrix()), stiffness_by_hand())
    assert_close(evaluate(cosserat.dynamical_matrix()), dynamical_by_hand())


def test_along_e1_the_transverse_wave_and_the_rotation_solve_a_hand_2x2_determinant():
    # k = (q, 0), F = 0, C13 = C23 = 0: W = 1/2 C11 (a1 q)^2 + 1/2 C33 (a2 q)^2 + 1/2 kappa (a2 q/2 - b')^2
    # + 1/2 B11 q^2 b'^2; the longitudinal wave rho omega^2 = C11 q^2 and
    # det [[C33 q^2 + kappa q^2/4 - lam, -kappa q/2], [-kappa q/2, kappa + B11 q^2 - lam j]] = 0, lam = rho omega^2
    q = 0.8
    Cd = C.copy()
    Cd[0, 2] = Cd[2, 0] = Cd[1, 2] = Cd[2, 1] = 0.0
    kw = dict(C_=Cd, F_=np.zeros(3), k=np.array([q, 0.0]))
    w2 = np.linalg.eigvalsh(evaluate(cosserat.dynamical_matrix(), **kw))
    a, b_, c = Cd[2, 2] * q**2 + KAPPA * q**2 / 4, -KAPPA * q / 2, KAPPA + B[0, 0] * q**2
    # (a - lam)(c - lam j) - b^2 = j lam^2 - (a j + c) lam + (a c - b^2) = 0
    disc = np.sqrt((a * J + c) ** 2 - 4 * J * (a * c - b_**2))
    lam = np.array([((a * J + c) - disc) / (2 * J), ((a * J + c) + disc) / (2 * J)])
    want = np.sort(np.append(lam, Cd[0, 0] * q**2)) * UNIT / RHO
    # eigvalsh of a symmetric 3x3 of norm ~ max(want): backward error a few eps of the largest eigenvalue
    np.testing.assert_allclose(w2, want, rtol=0, atol=1e-12 * want.max())


def test_symmetric_symbols_are_named_by_the_convention():
    M, entries = cosserat.symmetric_symbols("B", 2)
    assert [(str(s), r, c) for s, r, c in entries] == [("B_11", 0, 0), ("B_12", 0, 1), ("B_22", 1, 1)]
    assert M == M.T and M[1, 0] == sp.Symbol("B_12", real=True) and all(s.is_real for s, _, _ in entries)


ARGS = ("C_M_11", "C_M_12", "C_M_13", "C_M_22", "C_M_23", "C_M_33", "F_1", "F_2", "F_3", "kappa", "B_11", "B_12",
        "B_22", "k1", "k2", "rho", "j")


def test_module_spec_function_arguments_and_wrapper():
    spec = cosserat.module_spec()
    assert spec.name == "cosserat_2d" and spec.command == "grainmech derive"
    assert spec.title == "Plane-wave dispersion of a 2-D Cosserat (micropolar) continuum identified from grain assemblies."
    assert spec.description.startswith("Unknowns: the displacement ``u = (u1, u2)``")
    # the module docstring from its second paragraph to the units, without the blank lines that follow them
    assert spec.description.endswith("makes ``omega^2 = 1e15 K / rho`` in (rad/s)^2.")
    assert "The module is printed" not in spec.description
    assert spec.density_kind == "cosserat" and spec.density_text == ""
    assert spec.extra["template"] == "dispersion.tmpl.py"
    (f,) = spec.functions
    assert f.name == "cosserat" and f.args == ARGS and f.shape == (3, 3) and f.doc == cosserat.DOC
    M = sp.zeros(3, 3)
    for idx, e in f.entries:
        M[idx] = e
    assert_close(evaluate(M), dynamical_by_hand())
    w = spec.extra["wrappers"]
    assert list(w) == ["cosserat"]
    assert w["cosserat"]["params"] == ["C_M", "F", "kappa", "B", "k", "rho", "j"]
    assert w["cosserat"]["sources"] == ([f"C_M[..., {r}, {c}]" for r in range(3) for c in range(r, 3)]
                                        + ["F[..., 0]", "F[..., 1]", "F[..., 2]", "kappa", "B[..., 0, 0]",
                                           "B[..., 0, 1]", "B[..., 1, 1]", "k[..., 0]", "k[..., 1]", "rho", "j"])
    assert w["cosserat"]["checks"] == [{"name": "C_M", "shape": [3, 3], "symmetric": True},
                                       {"name": "F", "shape": [3], "symmetric": False},
                                       {"name": "B", "shape": [2, 2], "symmetric": True},
                                       {"name": "k", "shape": [2], "symmetric": False}]


def test_the_check_matrix_is_the_plane_wave_by_hand():
    got = cosserat.check_matrix(C, F, KAPPA, B, K_VEC, RHO, J)
    assert got.dtype == float
    assert_close(got, dynamical_by_hand())


def test_the_rendered_module_computes_the_plane_wave_by_hand():
    text = cosserat.render()
    namespace: dict = {}
    exec(compile(text, "cosserat_2d.py", "exec"), namespace)
    got = namespace["cosserat"](C, F, KAPPA, B, K_VEC, RHO, J)
    assert_close(got, dynamical_by_hand())
    assert text.startswith('"""Plane-wave dispersion of a 2-D Cosserat (micropolar) continuum')
