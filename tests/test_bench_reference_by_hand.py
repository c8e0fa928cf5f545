"""runtime/bench/reference.py by hand: the reference integrands at hand angles, the rules, the density, and the
four tensors against the closed forms of eq. (35) and Appendix I worked out here and scipy quadrature.

Isotropic averages used below (xi = 1/(2 pi)): <c^4> = 3/8, <c^2 s^2> = 1/8, <c^6> = 5/16, <c^4 s^2> = 1/16,
<c^2> = 1/2; for the von Mises density exp(kappa cos 2(t - t0)) / (2 pi I_0(kappa)) with t0 = 0,
<cos 2t> = I_1/I_0 and <cos 4t> = I_2/I_0, so <c^4> = 3/8 + I_1/(2 I_0) + I_2/(8 I_0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import iv

from grainmech.runtime.bench.reference import (BASIS_KEYS, COEFFICIENTS, DEGREE, SHAPES, independent_integrands,
                                               integrand_basis, max_rel_error, monomial_coefficients, quad_all,
                                               quadrature_all, quadrature_rule, reference_all)



@pytest.fixture(autouse=True)
def fresh_coefficients():
    """Each test computes the monomial coefficients itself (not from an earlier test's cache)."""
    COEFFICIENTS.clear()
    yield


# one parameter set: k_n = 2, k_s = 1, k_ns = 0.5, G = 3, l = 1.5, N_p = 4 (so l^2 N_p = 9, l^4 N_p = 20.25)
P1 = {"k_n": np.array([2.0]), "k_s": np.array([1.0]), "k_ns": np.array([0.5]), "G": np.array([3.0]),
      "l": np.array([1.5]), "N_p": np.array([4.0])}


def isotropic_by_hand():
    """Eq. (35) and Appendix I's A^g_111111, A^u entries for P1: values by hand."""
    l2, l4 = 9.0, 20.25
    return {"C_M00": l2 * (3 * 2 + 1) / 8, "C_M01": l2 * (2 - 1) / 8, "C_M22": l2 * (2 + 1) / 8,
            "C_M02": 0.0,    # k_ns <c^3 s>-type terms vanish on the isotropic density
            "A_g00": l4 * (5 * 2 + 1) / 64, "A_u22": 3.0 * l2 / 2, "A_u24": -3.0 * l2 / 2}


def check_isotropic(out, tol):
    h = isotropic_by_hand()
    got = {"C_M00": out["C_M"][0, 0, 0], "C_M01": out["C_M"][0, 0, 1], "C_M22": out["C_M"][0, 2, 2],
           "C_M02": out["C_M"][0, 0, 2], "A_g00": out["A_g"][0, 0, 0], "A_u22": out["A_u"][0, 2, 2],
           "A_u24": out["A_u"][0, 2, 4]}
    for k, v in h.items():
        assert got[k] == pytest.approx(v, rel=tol, abs=tol * 10), k


def test_integrands_at_zero_angle_by_hand():
    # t = 0: n = (1, 0), s = (0, 1)
    b = integrand_basis(0.0)
    assert set(b) == set(BASIS_KEYS) and len(BASIS_KEYS) == 10
    e = np.zeros((3, 3)); e[0, 0] = 1.0
    assert np.array_equal(b[("C_M", "k_n")][0], e)                 # K = n n: only C_1111 = 1
    e = np.zeros((4, 4)); e[3, 3] = 1.0
    assert np.array_equal(b[("C_m", "k_s")][0], e)                 # K = s s: only C_2121 = 1 (column 21)
    e = np.zeros((8, 8)); e[0, 0] = 0.25
    assert np.array_equal(b[("A_g", "k_n")][0], e)                 # K_11 n1^4 / 4
    e = np.zeros((8, 8)); e[2, 2] = e[4, 4] = 1.0; e[2, 4] = e[4, 2] = -1.0
    assert np.array_equal(b[("A_u", "G")][0], e)                   # e_lm e_ij n_k n_n with k = n = 1


def test_integrands_at_a_quarter_turn_and_the_coupling_part():
    # t = pi/4: n = (1, 1)/sqrt 2, s = (-1, 1)/sqrt 2; K_ns = n s + s n = [[-1, 0], [0, 1]]
    b = integrand_basis(np.array([np.pi / 4, 0.0]))
    assert b[("C_M", "k_ns")].shape == (2, 3, 3)
    # C_1111 = K_11 n1 n1 = -1/2, C_2222 = +1/2, C_1122 = K_12 n1 n2 = 0
    assert b[("C_M", "k_ns")][0, 0, 0] == pytest.approx(-0.5, abs=1e-15)     # products of cos, sin: round-off
    assert b[("C_M", "k_ns")][0, 1, 1] == pytest.approx(0.5, abs=1e-15)
    assert b[("C_M", "k_ns")][0, 0, 1] == pytest.approx(0.0, abs=1e-15)
    # A^g_111111 = K_11 n1^4 / 4 = -1 * 1/4 / 4
    assert b[("A_g", "k_ns")][0, 0, 0] == pytest.approx(-1 / 16, abs=1e-15)
    assert b[("A_g", "k_s")][0, 0, 0] == pytest.approx(0.5 / 16, abs=1e-15)  # K_s11 = s1^2 = 1/2
    # at t = 0, K_ns = [[0, 1], [1, 0]]: only C_1121 = C_2111 = 1, so (11, 12) = (C_1112 + C_1121)/2 = 1/2
    e = np.zeros((3, 3)); e[0, 2] = e[2, 0] = 0.5
    assert np.array_equal(b[("C_M", "k_ns")][1], e)


def test_quadrature_rules_by_hand():
    t, w = quadrature_rule("trapezoid", 4)
    assert np.allclose(t, [0, np.pi / 2, np.pi, 3 * np.pi / 2], rtol=0, atol=1e-15)
    assert np.allclose(w, [np.pi / 2] * 4, rtol=0, atol=1e-15)
    t, w = quadrature_rule("gauss", 2)
    assert np.allclose(t, [np.pi * (1 - 3 ** -0.5), np.pi * (1 + 3 ** -0.5)], rtol=0, atol=1e-14)
    assert np.allclose(w, [np.pi, np.pi], rtol=0, atol=1e-14)
    # 2 Gauss points integrate t^3 exactly: (2 pi)^4 / 4
    assert np.sum(w * t ** 3) == pytest.approx((2 * np.pi) ** 4 / 4, rel=1e-13)


@pytest.mark.parametrize("rule,n", [("trapezoid", 16), ("gauss", 40)])
def test_quadrature_all_isotropic_against_the_closed_forms(rule, n):
    # trapezoid with 16 points is exact for the degree-6 trig polynomial; Gauss-Legendre with 40 nodes on the
    # period converges far below 1e-12 for these entire integrands
    out = quadrature_all(rule, n, P1, 1, None, np.zeros(1))
    assert {k: v.shape for k, v in out.items()} == {"C_M": (1, 3, 3), "C_m": (1, 4, 4), "A_g": (1, 8, 8),
                                                    "A_u": (1, 8, 8)}
    check_isotropic(out, 1e-12)


def test_quadrature_all_von_mises_against_the_bessel_ratios_and_chunks():
    # three sets (the second with t0 = pi/2: the roles of cos and sin swap; the third at t0 = 0.3), chunk of 1:
    # each set on its own
    kappa = 2.0
    p = {k: np.repeat(v, 3) for k, v in P1.items()}
    p["k_s"] = np.zeros(3); p["k_ns"] = np.zeros(3); p["k_n"] = np.ones(3)
    out = quadrature_all("trapezoid", 64, p, 3, kappa, np.array([0.0, np.pi / 2, 0.3]), chunk=1)
    c4 = 3 / 8 + iv(1, kappa) / (2 * iv(0, kappa)) + iv(2, kappa) / (8 * iv(0, kappa))
    s4 = 3 / 8 - iv(1, kappa) / (2 * iv(0, kappa)) + iv(2, kappa) / (8 * iv(0, kappa))
    # 64 trapezoid points on exp(2 cos 2t) times a trig polynomial: error below 1e-15 relative
    assert out["C_M"][0, 0, 0] == pytest.approx(9.0 * c4, rel=1e-13)
    assert out["C_M"][1, 0, 0] == pytest.approx(9.0 * s4, rel=1e-13)
    assert out["C_M"][1, 1, 1] == pytest.approx(9.0 * c4, rel=1e-13)
    # t0 = 0.3: <c^4> by scipy quad of the density written here
    xi = lambda t: math.exp(kappa * math.cos(2 * (t - 0.3))) / (2 * math.pi * iv(0, kappa))  # noqa: E731
    c4_03 = quad(lambda t: math.cos(t) ** 4 * xi(t), 0, 2 * math.pi, epsabs=0, epsrel=1e-13, limit=200)[0]
    assert out["C_M"][2, 0, 0] == pytest.approx(9.0 * c4_03, rel=1e-11)     # quad's epsrel 1e-13, O(1) integrand
    # an odd moment tells the density at t0 = 0.3 from the one at -0.3: C_(11)(12) = l^2 N_p <c^3 s> with K = n n
    c3s_03 = quad(lambda t: math.cos(t) ** 3 * math.sin(t) * xi(t), 0, 2 * math.pi, epsabs=0, epsrel=1e-13,
                  limit=200)[0]
    assert c3s_03 > 0.05
    assert out["C_M"][2, 0, 2] == pytest.approx(9.0 * c3s_03, rel=1e-11)


def test_monomial_coefficients_by_hand():
    co = monomial_coefficients()
    assert DEGREE == {"C_M": 4, "C_m": 4, "A_g": 6, "A_u": 2}
    assert SHAPES == {"C_M": (3, 3), "C_m": (4, 4), "A_g": (8, 8), "A_u": (8, 8)}
    assert co[("C_M", "k_n")].shape == (5, 9) and co[("A_g", "k_n")].shape == (7, 64) and co[("A_u", "G")].shape == (3, 64)
    # C_1111: k_n c^4, k_s s^2 c^2, k_ns (-2 c s) c^2; coefficients of cos^(d-q) sin^q, q = 0..4
    assert co[("C_M", "k_n")][:, 0].tolist() == [1, 0, 0, 0, 0]
    assert co[("C_M", "k_s")][:, 0].tolist() == [0, 0, 1, 0, 0]
    assert co[("C_M", "k_ns")][:, 0].tolist() == [0, -2, 0, 0, 0]
    # A^g_111111 = k_n c^6 / 4; A^u_(121,121) = c^2
    assert co[("A_g", "k_n")][:, 0].tolist() == [0.25, 0, 0, 0, 0, 0, 0]
    assert co[("A_u", "G")][:, 18].tolist() == [1, 0, 0]


# quad_all and reference_all in separate tests: a mutant of one runs only the tests that call it
def test_quad_all_against_the_closed_forms():
    out, seconds = quad_all(P1, np.array([0]), None, np.zeros(1))
    assert seconds >= 0.0
    check_isotropic(out, 1e-12)          # quad at epsrel 1e-13 on polynomials in cos, sin


def test_reference_all_against_the_closed_forms():
    ref = reference_all(P1, np.array([0]), None, np.zeros(1))
    check_isotropic(ref, 1e-14)          # 30-digit moments, rounded once to doubles


def von_mises_c1111(kappa, t0):
    """C_1111 of P1 on the von Mises density (kappa, t0) from its moments by scipy quad written here."""
    xi = lambda t: math.exp(kappa * math.cos(2 * (t - t0))) / (2 * math.pi * iv(0, kappa))  # noqa: E731
    c4 = quad(lambda t: math.cos(t) ** 4 * xi(t), 0, 2 * math.pi, epsabs=0, epsrel=1e-13, limit=200)[0]
    c2s2 = quad(lambda t: (math.cos(t) * math.sin(t)) ** 2 * xi(t), 0, 2 * math.pi, epsabs=0, epsrel=1e-13,
                limit=200)[0]
    c3s = quad(lambda t: math.cos(t) ** 3 * math.sin(t) * xi(t), 0, 2 * math.pi, epsabs=0, epsrel=1e-13, limit=200)[0]
    # C_1111 = l^2 N_p (k_n <c^4> + k_s <c^2 s^2> - 2 k_ns <c^3 s>)
    return 9.0 * (2 * c4 + 1 * c2s2 - 2 * 0.5 * c3s)


def test_quad_all_von_mises_against_scipy_quadrature():
    t0s = np.array([9.9, 0.3])          # the second set is the one asked for
    got_q, _ = quad_all({k: np.repeat(v, 2) for k, v in P1.items()}, np.array([1]), 3.0, t0s)
    # both sides at quad's epsrel 1e-13 on O(1) integrands
    assert got_q["C_M"][0, 0, 0] == pytest.approx(von_mises_c1111(3.0, 0.3), rel=1e-11)


def test_reference_all_von_mises_against_scipy_quadrature():
    # at 15 digits (the default 30 costs 2 s a call on this density): moments to about 1e-15, quad's epsrel 1e-13
    t0s = np.array([9.9, 0.3])
    got_r = reference_all({k: np.repeat(v, 2) for k, v in P1.items()}, np.array([1]), 3.0, t0s, dps=15)
    assert got_r["C_M"][0, 0, 0] == pytest.approx(von_mises_c1111(3.0, 0.3), rel=1e-11)


def test_max_rel_error_by_hand():
    ref = {k: np.full((2,) + s, 2.0) for k, s in SHAPES.items()}
    ref["A_u"][1] = 0.0                          # a zero tensor: its error is absolute
    vals = {k: v.copy() for k, v in ref.items()}
    assert max_rel_error(vals, ref) == 0.0
    vals["C_m"][0, 1, 2] = 2.1                   # 0.1 / 2
    assert max_rel_error(vals, ref) == pytest.approx(0.05, rel=1e-12)
    vals["A_u"][1, 0, 0] = 0.3                   # 0.3 / 1 (scale of a zero tensor)
    assert max_rel_error(vals, ref) == pytest.approx(0.3, rel=1e-12)
    # rows: the values of the sets asked for, against a reference of those sets only
    big = {k: np.concatenate([np.full((1,) + SHAPES[k], 7.0), v]) for k, v in vals.items()}
    assert max_rel_error(big, ref, rows=[1, 2]) == pytest.approx(0.3, rel=1e-12)
    # the first set's values (all 7) against the first reference set (2, and C_m's 2.1 against 2): 5 / 2
    assert max_rel_error(big, ref, rows=[0, 2]) == pytest.approx(2.5, rel=1e-12)
    # a reference below 1 in magnitude is still its own scale: 0.1 off 0.5 is 0.2
    half = {k: np.full((1,) + s, 0.5) for k, s in SHAPES.items()}
    off = {k: v + 0.1 for k, v in half.items()}
    assert max_rel_error(off, half) == pytest.approx(0.2, rel=1e-12)


# three sets whose constants all differ (so no set's tensors equal another's) and whose von Mises orientations
# differ: a value computed for the wrong set, or not computed, cannot match
P3 = {"k_n": np.array([2.0, 1.0, 3.0]), "k_s": np.array([1.0, 0.25, 0.5]), "k_ns": np.array([0.5, -0.75, 0.2]),
      "G": np.array([3.0, 0.5, -1.5]), "l": np.array([1.5, 1.0, 0.8]), "N_p": np.array([4.0, 6.0, 5.0])}
T0 = np.array([0.3, 1.1, -0.7])


def dense_reference(p, i, kappa, t0, n=256):
    """Eqs. (29)-(31) of set ``i`` from the full-index integrands written here, by a 256-point periodic trapezoid
    rule (exact for the degree-6 trigonometric polynomials times 1/(2 pi); for the von Mises density at kappa <= 3
    its Fourier coefficients I_k(kappa)/I_0(kappa) are below 1e-60 past k = 128: the rule's error is round-off),
    packed by the conventions' matrices (derive/notation.py)."""
    from grainmech.derive import notation

    t = 2 * np.pi * np.arange(n) / n
    w = np.full(n, 2 * np.pi / n)
    xi = (np.full(n, 1 / (2 * np.pi)) if kappa is None
          else np.exp(kappa * np.cos(2 * (t - t0[i]))) / (2 * np.pi * iv(0, kappa)))
    nn = np.stack([np.cos(t), np.sin(t)], 1)
    ss = np.stack([-np.sin(t), np.cos(t)], 1)
    K = (p["k_n"][i] * nn[:, :, None] * nn[:, None, :] + p["k_s"][i] * ss[:, :, None] * ss[:, None, :]
         + p["k_ns"][i] * (nn[:, :, None] * ss[:, None, :] + ss[:, :, None] * nn[:, None, :]))
    e = np.array([[0.0, 1.0], [-1.0, 0.0]])
    wx = w * xi
    l2, l4 = p["l"][i] ** 2 * p["N_p"][i], p["l"][i] ** 4 * p["N_p"][i]
    C = l2 * np.einsum("t,tik,tj,tl->ijkl", wx, K, nn, nn)                            # K_ik n_j n_l
    Ag = l4 / 4 * np.einsum("t,til,tj,tk,tm,tn->ijklmn", wx, K, nn, nn, nn, nn)       # K_il n_j n_k n_m n_n / 4
    Au = l2 * p["G"][i] * np.einsum("t,lm,ij,tk,tn->ijklmn", wx, e, e, nn, nn)        # G e_lm e_ij n_k n_n
    return {"C_M": notation.C_M_matrix(C), "C_m": notation.C_m_matrix(C), "A_g": notation.A_matrix(Ag),
            "A_u": notation.A_matrix(Au)}


def check_against_dense(out, rows, sets, kappa, t0, tol):
    """Every entry of the four tensors of ``out`` row ``rows[j]`` against the dense reference of set ``sets[j]``,
    relative to the tensor's largest entry."""
    for r, i in zip(rows, sets):
        ref = dense_reference(P3, i, kappa, t0)
        for k in SHAPES:
            scale = np.max(np.abs(ref[k]))
            assert scale > 0.1, k
            assert out[k][r].shape == SHAPES[k]
            assert np.max(np.abs(out[k][r] - ref[k])) <= tol * scale, (k, r, i)


def poison_heap(m):
    """Fill and free many arrays of the sizes ``quadrature_all`` allocates for ``m`` sets, so that memory it leaves
    unwritten holds NaN (not the values of an earlier identical call)."""
    junk = [np.full((m,) + s, np.nan) for _ in range(40) for s in SHAPES.values()]
    del junk


def test_quadrature_all_writes_every_set_of_every_chunk():
    # three sets in chunks of 1 and of 2 (the last chunk short), the heap filled with NaN before each call
    for chunk in (1, 2):
        poison_heap(3)
        out = quadrature_all("trapezoid", 64, P3, 3, 2.0, T0, chunk=chunk)
        check_against_dense(out, [0, 1, 2], [0, 1, 2], 2.0, T0, 1e-13)   # 64 points: the rule's error < 1e-15
    poison_heap(3)
    out = quadrature_all("trapezoid", 16, P3, 3, None, T0, chunk=1)    # 16 points: exact on the isotropic density
    check_against_dense(out, [0, 1, 2], [0, 1, 2], None, T0, 1e-13)


def test_quad_all_two_sets_of_three_against_the_dense_reference():
    # the sets 2 and 0 in that order: row r holds set idx[r]; quad at epsrel 1e-13 on smooth integrands
    out, seconds = quad_all(P3, np.array([2, 0]), 3.0, T0)
    assert seconds > 0.0
    assert {k: v.shape for k, v in out.items()} == {k: (2,) + s for k, s in SHAPES.items()}
    check_against_dense(out, [0, 1], [2, 0], 3.0, T0, 1e-12)


def test_quad_all_isotropic_against_the_dense_reference():
    out, _ = quad_all(P3, np.array([1]), None, T0)
    check_against_dense(out, [0], [1], None, T0, 1e-12)


def test_reference_all_von_mises_against_the_dense_reference():
    # set 2 alone, t0 = -0.7 (a negative orientation: its breakpoints are not reduced mod pi), at 15 digits:
    # the moments to about 1e-15, so 1e-13 of the tensor's scale bounds the sum of rounded terms
    out = reference_all(P3, np.array([2]), 3.0, T0, dps=15)
    assert {k: v.shape for k, v in out.items()} == {k: (1,) + s for k, s in SHAPES.items()}
    check_against_dense(out, [0], [2], 3.0, T0, 1e-13)


def test_reference_all_isotropic_against_the_dense_reference():
    out = reference_all(P3, np.array([1]), None, T0)
    check_against_dense(out, [0], [1], None, T0, 1e-13)


def test_independent_integrands_against_the_formulas_at_hand_values():
    import sympy as sp

    t, entries = independent_integrands()
    assert t.is_real
    syms = {s.name: s for e in entries.values() for s in sp.sympify(e).free_symbols}
    assert set(syms) == {"t", "k_n", "k_s", "k_ns", "G", "l", "N_p"}
    assert all(syms[k].is_real for k in ("k_n", "k_s", "k_ns", "G")) and syms["l"].is_positive and syms["N_p"].is_positive
    assert len(entries) == 16 + 64 + 64
    assert {k[0] for k in entries} == {"C", "A_g", "A_u"}
    # the integrands without the density, at set 0 of P3 and three angles, against dense_reference's formulas
    # at one node with weight 1 / xi: a 1-point "rule" returns the integrand itself
    vals = {syms[k]: float(P3[k][0]) for k in ("k_n", "k_s", "k_ns", "G", "l", "N_p")}
    keys = list(entries)
    f = sp.lambdify(t, [sp.sympify(entries[k]).subs(vals) for k in keys], "math")
    for angle in (0.0, 0.4, 2.5):
        got = dict(zip(keys, f(angle)))
        n = np.array([math.cos(angle), math.sin(angle)])
        s = np.array([-math.sin(angle), math.cos(angle)])
        K = 2.0 * np.outer(n, n) + 1.0 * np.outer(s, s) + 0.5 * (np.outer(n, s) + np.outer(s, n))
        e = np.array([[0.0, 1.0], [-1.0, 0.0]])
        C = 9.0 * np.einsum("ik,j,l->ijkl", K, n, n)
        Ag = 20.25 / 4 * np.einsum("il,j,k,m,n->ijklmn", K, n, n, n, n)
        Au = 9.0 * 3.0 * np.einsum("lm,ij,k,n->ijklmn", e, e, n, n)
        for name, full in (("C", C), ("A_g", Ag), ("A_u", Au)):
            for idx in np.ndindex(full.shape):
                # products of a few O(1) floats: round-off
                assert got[(name, idx)] == pytest.approx(full[idx], rel=1e-13, abs=1e-13), (name, idx)


def test_integrands_read_single_precision_angles_in_double():
    # a float32 angle is read as the double it is; the integrands are double products (round-off 1e-15), not the
    # float32 cosines (1e-7)
    t32 = np.array([0.4], dtype=np.float32)
    t = float(t32[0])
    b = integrand_basis(t32)
    assert b[("C_M", "k_n")].dtype == np.float64
    assert b[("C_M", "k_n")][0, 0, 0] == pytest.approx(math.cos(t) ** 4, rel=1e-15, abs=0)
    assert b[("A_g", "k_s")][0, 0, 0] == pytest.approx(math.sin(t) ** 2 * math.cos(t) ** 4 / 4, rel=1e-14, abs=0)


def test_monomial_coefficients_refuse_integrands_that_are_not_dyadic(monkeypatch):
    # the guard against a wrong basis: integrands a third of the true ones have coefficients k/3072, whose nearest
    # multiple of 1/1024 is 1/3072 to 1/1536 away (far above the 1e-9 round-off bound and below 1)
    from grainmech.runtime.bench import reference

    true = reference.integrand_basis
    monkeypatch.setattr(reference, "integrand_basis", lambda t: {k: v / 3.0 for k, v in true(t).items()})
    try:
        with pytest.raises(AssertionError) as err:
            monomial_coefficients()
        assert str(err.value) == "integrand coefficients are not dyadic rationals"
    finally:
        COEFFICIENTS.clear()


def test_quad_all_times_its_own_work():
    import time

    before = time.perf_counter()
    _, seconds = quad_all(P1, np.array([0]), None, np.zeros(1))
    after = time.perf_counter()
    assert 0.0 < seconds <= after - before
