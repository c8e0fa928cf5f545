"""``runtime/mechanics/cosserat.py`` by hand: the order-by-order matching on condensed matrices built here from
known constants, the records (diagnostics, ``to_dict``), stability at its boundaries and the refusals' words.

A :class:`Condensed` is written directly from the Cosserat plane-wave matrix of chosen constants (numerical
substitution of ``u = a e^{ik.x}``, ``phi = b e^{ik.x}`` into the energy, as in test_cosserat.py, not the
generated function), with terms the Cosserat form has no room for added where a test needs a residual, an
imaginary part or a vanishing order; :func:`match_constants` must return those constants, and the residual and
imaginary part those terms give by hand.
"""

from __future__ import annotations

import re
import time
from dataclasses import replace

import numpy as np
import pytest

from grainmech.derive import notation
from grainmech.runtime.assembly import paper_assembly
from grainmech.runtime.assembly.lattices import fcc
from grainmech.runtime.mechanics import cosserat as cs
from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system

KN, KS, G = 17.5, 8.75, 5.0
T = np.diag([1.0, 1.0, 1j])
VOLUME = 2.5
MASS = np.array([3.0e-12, 3.0e-12, 4.5e-13])     # kN s^2/mm (m, m) and kN s^2 mm (sum I)


def plane_wave_K(C, F, kappa, B, k):
    """The Cosserat ``K(k)`` [3, 3] (GPa, real form ``phi = i phi'``) by substitution: ``u_i,j = i a_i k_j``,
    ``omega = (u2,1 - u1,2)/2``, ``r = omega - phi``, ``phi_,i = i k_i b``, energy
    ``e^H C e + 2 Re(r^* F:e) + kappa |r|^2 + phi_,^H B phi_,``."""
    Cf = notation.C_M_full(C)
    Ft = np.array([[F[0], F[2]], [F[2], F[1]]])
    e, r, g = [], [], []
    for p in range(3):
        z = np.zeros(3, dtype=complex)
        z[p] = 1.0
        gu = 1j * np.outer(z[:2], k)
        e.append(0.5 * (gu + gu.T))
        r.append(0.5 * (gu[1, 0] - gu[0, 1]) - z[2])
        g.append(1j * np.asarray(k) * z[2])
    e, r, g = np.array(e), np.array(r), np.array(g)
    Fe = np.einsum("ij,pij->p", Ft, e)
    K = (np.einsum("pij,ijkl,qkl->pq", e.conj(), Cf, e) + np.outer(r.conj(), Fe) + np.outer(Fe.conj(), r)
         + kappa * np.outer(r.conj(), r) + np.einsum("pi,ij,qj->pq", g.conj(), B, g))
    return T.conj().T @ K @ T


def hand_condensed(C, F, kappa, B, extra=None, mass=MASS, volume=VOLUME):
    """``Condensed`` whose ``H / V`` is the Cosserat matrix of the constants (plus ``extra[p][(a, b)]``, real-form
    [3, 3] coefficients of ``n1^a n2^b``): the orders of the quadratic ``K(t n)`` from ``K(0)``, ``K(+-e)``."""
    K0 = plane_wave_K(C, F, kappa, B, np.zeros(2))

    def parts(k):
        plus, minus = plane_wave_K(C, F, kappa, B, k), plane_wave_K(C, F, kappa, B, -np.asarray(k))
        return 0.5 * (plus - minus), 0.5 * (plus + minus) - K0

    (a1, q1), (a2, q2), (_, q12) = parts([1.0, 0.0]), parts([0.0, 1.0]), parts([1.0, 1.0])
    real = {0: {(0, 0): K0}, 1: {(1, 0): a1, (0, 1): a2}, 2: {(2, 0): q1, (0, 2): q2, (1, 1): q12 - q1 - q2}}
    for p, terms in (extra or {}).items():
        for ab, v in terms.items():
            real[p][ab] = real[p].get(ab, 0) + v
    H = {p: {ab: volume * (T @ v @ T.conj().T) for ab, v in terms.items()} for p, terms in real.items()}
    return cs.Condensed(H=H, mass=np.asarray(mass, dtype=float), volume=volume, diagnostics={"source": "by hand"})


def constants(scale=1.0):
    C = scale * np.array([[30.0, 8.0, 1.5], [8.0, 24.0, -2.0], [1.5, -2.0, 9.0]])
    F = scale * np.array([0.8, -0.5, 0.3])
    return C, F, scale * 6.0, scale * np.array([[0.7, 0.1], [0.1, 0.4]])


# the matching is a least-squares fit of exact data with a design of unit-size columns: round-off of a few ulps
# of the largest constant
TOL = 1e-12


def test_matching_returns_the_constants_of_a_hand_built_condensation():
    C, F, kappa, B = constants()
    c = cs.match_constants(hand_condensed(C, F, kappa, B))
    np.testing.assert_allclose(c.C_M, C, rtol=0, atol=TOL * 30)
    np.testing.assert_allclose(c.F, F, rtol=0, atol=TOL * 30)
    np.testing.assert_allclose(c.kappa, kappa, rtol=TOL)
    np.testing.assert_allclose(c.B, B, rtol=0, atol=TOL * 30)
    # rho = m / V in kg/m^3, j = sum I / m (mm^2)
    np.testing.assert_allclose(c.rho, 3.0e-12 / VOLUME / KG_PER_M3, rtol=1e-15)
    np.testing.assert_allclose(c.j, 0.15, rtol=1e-15)
    assert set(c.residuals) == {"k0", "k1", "k2"} and all(v < TOL for v in c.residuals.values())
    assert c.residual == max(c.residuals.values())
    assert c.stable is True and c.determined == ("kappa", "B", "rho", "j") and c.fitted == ("F", "C_M")
    assert c.diagnostics == {"source": "by hand", "imaginary_part": 0.0, "n_directions": 12}


def test_residual_of_a_term_without_a_cosserat_counterpart_on_few_small_directions():
    # an order-1 term on the translations (odd in k, no Cosserat term: zero on centrosymmetric cells) and small
    # constants, so that the order's norm is below 1: the residual is |D| / |target| over the 7 directions
    C, F, kappa, B = constants(1e-3)
    D1, D2 = np.zeros((3, 3)), np.zeros((3, 3))
    D1[:2, :2] = [[2e-4, 1e-4], [1e-4, -3e-4]]
    D2[:2, :2] = [[-1e-4, 0.0], [0.0, 2e-4]]
    c = cs.match_constants(hand_condensed(C, F, kappa, B, extra={1: {(1, 0): D1, (0, 1): D2}}), n_directions=7)
    t = np.pi * np.arange(7) / 7
    n = np.stack([np.cos(t), np.sin(t)], axis=1)
    Kc = np.array([plane_wave_K(C, F, kappa, B, v) - plane_wave_K(C, F, kappa, B, -v) for v in n]).real / 2
    Dn = n[:, 0, None, None] * D1 + n[:, 1, None, None] * D2
    scale = np.linalg.norm(Kc + Dn)
    assert scale < 1.0
    np.testing.assert_allclose(c.residuals["k1"], np.linalg.norm(Dn) / scale, rtol=1e-10)
    assert c.residuals["k0"] < TOL and c.residuals["k2"] < TOL and c.residual == c.residuals["k1"]
    # the translation term is not in the Cosserat form, so the constants are untouched by it
    np.testing.assert_allclose(c.F, F, rtol=0, atol=TOL * 0.03)
    np.testing.assert_allclose(c.kappa, kappa, rtol=TOL)
    assert c.diagnostics["n_directions"] == 7


def test_vanishing_orders_have_zero_residual_and_an_imaginary_part_is_reported_per_volume():
    # kappa = 0 and F = 0: orders k^0 and k^1 vanish (their residual is 0, not 0/0)
    C, _, _, B = constants()
    extra = np.zeros((3, 3), dtype=complex)
    extra[0, 2], extra[2, 0] = 0.3j, -0.3j    # real form of an order-2 translation-rotation coupling, imaginary
    c = cs.match_constants(hand_condensed(C, np.zeros(3), 0.0, B, extra={2: {(2, 0): extra}}))
    assert c.residuals["k0"] == 0.0 and c.residuals["k1"] == 0.0
    assert c.kappa == pytest.approx(0.0, abs=1e-14) and not c.stable
    # max |Im| over the directions (n1 = 1 at t = 0) per volume: 0.3; the fit reads the real part only
    assert c.diagnostics["imaginary_part"] == pytest.approx(0.3, rel=1e-14)
    np.testing.assert_allclose(c.C_M, C, rtol=0, atol=TOL * 30)
    np.testing.assert_allclose(c.B, B, rtol=0, atol=TOL * 30)


def test_stability_and_refusal_at_the_boundaries_with_exact_words():
    C, F, kappa, B = constants()
    good = cs.match_constants(hand_condensed(C, F, kappa, B))
    assert cs.refusal(good) is None and cs.is_stable(good)
    for kw in ({"rho": 0.5}, {"j": 0.5}, {"rho": 1e-3, "j": 1e-3}):
        assert cs.is_stable(replace(good, **kw)) and cs.refusal(replace(good, **kw)) is None, kw
    for kw, words in (({"rho": 0.0}, "rho = 0 kg/m^3, j = 0.15 mm^2"),
                      ({"j": 0.0}, f"rho = {good.rho:.4g} kg/m^3, j = 0 mm^2"),
                      ({"rho": -2.0}, "rho = -2 kg/m^3, j = 0.15 mm^2")):
        bad = replace(good, **kw)
        assert not cs.is_stable(bad), kw
        assert cs.refusal(bad) == f"the inertia is not positive definite ({words})", kw
    # energy eigenvalues of diag(10, 10, 4) with kappa = -1 and F = 0: -1, 4, 10, 10
    e = replace(good, C_M=np.diag([10.0, 10.0, 4.0]), F=np.zeros(3), kappa=-1.0)
    assert cs.refusal(e) == ("the Cosserat energy [[C, F], [F^T, kappa]] is not positive definite (eigenvalues "
                             "-1, 4, 10, 10 GPa)")
    b = replace(good, B=np.diag([-0.5, 2.0]))
    assert cs.refusal(b) == ("the curvature stiffness B is not positive definite (eigenvalues -0.5, 2 kN): the "
                             "tangential springs soften a rotation gradient more than the rolling stiffness G "
                             "stiffens it")
    assert not cs.is_stable(e) and not cs.is_stable(b)


def test_to_dict_names_every_constant_and_its_unit():
    C, F, kappa, B = constants()
    d = cs.match_constants(hand_condensed(C, F, kappa, B)).to_dict()
    assert d["units"] == {"C_M": "GPa", "F": "GPa", "kappa": "GPa", "B": "kN", "rho": "kg/m^3", "j": "mm^2"}
    assert set(d) == {"units", "C_M", "F", "kappa", "B", "rho", "j", "determined", "fitted", "residual",
                      "residuals", "stable", "diagnostics"}
    np.testing.assert_allclose(d["C_M"], C, rtol=0, atol=TOL * 30)
    np.testing.assert_allclose(d["F"], F, rtol=0, atol=TOL * 30)
    np.testing.assert_allclose(d["B"], B, rtol=0, atol=TOL * 30)
    assert d["kappa"] == pytest.approx(kappa, rel=TOL) and d["j"] == pytest.approx(0.15, rel=1e-15)
    assert d["rho"] == pytest.approx(3.0e-12 / VOLUME / KG_PER_M3, rel=1e-15)
    assert d["determined"] == ["kappa", "B", "rho", "j"] and d["fitted"] == ["F", "C_M"]
    assert set(d["residuals"]) == {"k0", "k1", "k2"} and d["residual"] < TOL and d["stable"] is True
    assert d["diagnostics"]["n_directions"] == 12


def test_condensation_records_its_sizes_solver_and_time():
    bs = bloch_system(paper_assembly("A"), k_n=KN, k_s=KS, G=G)
    t0 = time.perf_counter()
    cond = cs.condense(bs, solver="splu")
    elapsed = time.perf_counter() - t0
    d = cond.diagnostics
    assert set(d) == {"n_grains", "n_dofs", "solver", "n_real_solves", "seconds"}
    # assembly A: two grains per cell, three dofs each
    assert d["n_grains"] == 2 and d["n_dofs"] == 6 and d["solver"] == "splu"
    assert isinstance(d["n_real_solves"], int) and d["n_real_solves"] > 0
    assert 0.0 <= d["seconds"] <= elapsed
    with pytest.raises(ValueError, match="unknown solver 'bogus'"):
        cs.condense(bs, solver="bogus")
    # the identified constants carry the condensation's record
    c = cs.match_constants(cond)
    assert {k: c.diagnostics[k] for k in d} == d


def test_identify_refusals_have_exact_words_and_rho_reaches_the_system():
    with pytest.raises(ValueError, match=r"^identify_cosserat needs an assembly or a Bloch system$"):
        cs.identify_cosserat(k_n=KN, k_s=KS)
    three = r"^the Cosserat continuum is 2-D \(u1, u2, phi\); the assembly is 3-D$"
    with pytest.raises(ValueError, match=three):
        cs.identify_cosserat(fcc(1, 1, 1), k_n=KN, k_s=KS)
    A = paper_assembly("A")
    with pytest.raises(ValueError, match=r"^the assembly has no rotations \(K_s = K_ns = G = 0 on every contact\): "
                                         r"there is no micro-rotation to identify$"):
        cs.identify_cosserat(A, k_n=KN, k_s=0.0)
    with pytest.raises(ValueError, match=r"^the Cosserat energy is not positive definite: no contact has K_s > 0, "
                                         r"so a uniform rotation of the grains costs nothing \(kappa = 0\)$"):
        cs.identify_cosserat(A, k_n=KN, k_s=0.0, G=1.0)
    # rho_bar = rho * (area of the disks) / (cell area): pi/4 per sqrt(3)/2 on the hexagonal lattice
    c = cs.identify_cosserat(A, k_n=KN, k_s=KS, G=G, rho=1000.0)
    np.testing.assert_allclose(c.rho, 1000.0 * np.pi / 4 / (np.sqrt(3) / 2), rtol=1e-13)


def test_omega_refuses_bad_wavevectors_and_keeps_small_frequencies():
    _, _, kappa, B = constants()
    C = np.array([[30.0, 8.0, 0.0], [8.0, 24.0, 0.0], [0.0, 0.0, 9.0]])     # orthotropic: no e11-e12 coupling
    c = replace(cs.match_constants(hand_condensed(C, np.zeros(3), kappa, B)), F=np.zeros(3), rho=2650.0, j=1.0)
    for k, shape in (([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "[2, 3]"), (np.zeros((2, 2, 2)), "[2, 2, 2]")):
        words = f"wavevectors must have shape [m, 2] (1/mm), got {shape}"
        with pytest.raises(ValueError, match=f"^{re.escape(words)}$"):
            cs.cosserat_omega(c, k)
    # a longitudinal wave along x neither shears nor rotates the grains (C_13 = 0, F = 0, omega = 0):
    # omega^2 = C11 k^2 / rho, in rad/s with C11 in Pa, k in 1/m; at k = 1e-7 / mm it is 0.3 rad/s
    kx = 1e-7
    w, _ = cs.cosserat_omega(c, np.array([[kx, 0.0]]))
    wL = kx * 1e3 * np.sqrt(C[0, 0] * 1e9 / 2650.0)
    assert wL < 1.0
    # the rotational eigenvalue kappa / (rho j) is 2e6 (rad/s)^2: eigh's error, eps times it, is 5e-10 of wL^2
    assert np.min(np.abs(w[0] - wL)) < 1e-6 * wL
    # at the zone centre and just off it every frequency is finite and >= 0 (round-off below zero is cut to 0)
    # (eigh's eigenvalues of the acoustic pair at oblique k = 1e-9 / mm with kappa / (rho j) = 2e18 are round-off of
    # either sign)
    k = np.array([[0.0, 0.0], [1e-9, 0.0], [0.0, 1e-9], [1e-9, 1e-9], [3e-9, 1e-9]])
    w, _ = cs.cosserat_omega(replace(c, j=1e-6), k)
    assert np.all(np.isfinite(w)) and np.all(w >= 0)
