"""3-D closed forms (eqs. 29-31 on the sphere, eq. 17b) against independent values.

* the isotropic C^M against the Lame constants of granular micromechanics, derived by hand;
* every generated 3-D function against a product Gauss rule on the sphere (Gauss-Legendre in
  cos theta x trapezoid in phi, exact for the polynomial integrands here) with spherical
  harmonics from scipy.special.sph_harm_y (not this project's polynomials), to 1e-12;
* the real harmonic basis against scipy; the exact moments against the quadrature.
"""

from __future__ import annotations

import importlib.util
import itertools
import math

import numpy as np
import pytest
import scipy.special as ss

from grainmech.derive import notation_3d as N3
from grainmech.derive import sphere
from grainmech.generated import closed_forms_3d as iso
from grainmech.generated import harmonics_3d as harm

# ---------------------------------------------------------------- independent references


def real_sh_scipy(l, m, theta, phi):
    """Real 4pi-normalised Y_lm without the Condon-Shortley phase, from scipy's complex orthonormal ones."""
    y = ss.sph_harm_y(l, abs(m), theta, phi)   # includes (-1)^m
    cs = (-1.0) ** abs(m)
    if m == 0:
        return np.sqrt(4 * np.pi) * y.real
    if m > 0:
        return np.sqrt(4 * np.pi) * np.sqrt(2) * cs * y.real
    return np.sqrt(4 * np.pi) * np.sqrt(2) * cs * y.imag


def sphere_rule(n_x=12, n_phi=28):
    """Product rule: Gauss-Legendre in x = cos theta (exact to degree 23), trapezoid in phi (exact to 27)."""
    x, wx = np.polynomial.legendre.leggauss(n_x)
    ph = np.arange(n_phi) * 2 * np.pi / n_phi
    X, P = np.meshgrid(x, ph, indexing="ij")
    W = np.outer(wx, np.full(n_phi, 2 * np.pi / n_phi))
    th = np.arccos(X)
    n = np.stack([np.sin(th) * np.cos(P), np.sin(th) * np.sin(P), X], axis=-1)
    return n.reshape(-1, 3), W.reshape(-1), th.reshape(-1), P.reshape(-1)


RULE = sphere_rule()


def xi_at_rule(coeffs):
    """xi at the rule's nodes from {(l, m): a_lm}, harmonics from scipy."""
    _, _, th, ph = RULE
    xi = np.ones(th.shape)
    for (l, m), a in coeffs.items():
        xi = xi + a * real_sh_scipy(l, m, th, ph)
    return xi / (4 * np.pi)


def levi(i, j, k):
    return (i - j) * (j - k) * (k - i) / 2


E = np.array([[[levi(i, j, k) for k in range(3)] for j in range(3)] for i in range(3)])


def reference_tensors(coeffs, kn, ks, G, Gt, l, Np):
    """Quadrature of eqs. (29), (31a), (31b) as written, K = kn nn + ks (I - nn), G_pq = G (I - nn) + Gt nn."""
    n, w, _, _ = RULE
    wx = w * xi_at_rule(coeffs)
    I = np.eye(3)
    nn = np.einsum("qi,qj->qij", n, n)
    K = kn * nn + ks * (I - nn)
    Gq = G * (I - nn) + Gt * nn
    C = l**2 * Np * np.einsum("q,qik,qj,ql->ijkl", wx, K, n, n)
    Ag = l**4 * Np / 4 * np.einsum("q,qil,qj,qk,qm,qn->ijklmn", wx, K, n, n, n, n)
    Au = l**2 * Np * np.einsum("q,qpr,lmr,ijp,qk,qn->ijklmn", wx, Gq, E, E, n, n)
    return C, Ag, Au


VOIGT = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
PAIRS9 = VOIGT + [(2, 1), (2, 0), (1, 0)]


def hand_voigt(C):
    """6x6 by hand: entry (I, J) = (C_ijkl + C_jikl + C_ijlk + C_jilk)/4 for the Voigt pairs."""
    M = np.zeros((6, 6))
    for I, (i, j) in enumerate(VOIGT):
        for J, (k, m) in enumerate(VOIGT):
            M[I, J] = (C[i, j, k, m] + C[j, i, k, m] + C[i, j, m, k] + C[j, i, m, k]) / 4
    return M


def hand_9(C):
    return np.array([[C[i, j, k, m] for (k, m) in PAIRS9] for (i, j) in PAIRS9])


def random_coeffs(rng, odd=True, scale=0.05):
    out = {}
    for l in range(1, 7):
        if l % 2 and not odd:
            continue
        for m in range(-l, l + 1):
            out[(l, m)] = rng.uniform(-scale, scale)
    return out


def close(a, b, tol=1e-12):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    err = np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)
    assert err <= tol, f"relative error {err:.2e} > {tol:.0e}"


# ---------------------------------------------------------------- the checks


def test_isotropic_C_M_is_the_classical_lame_form():
    # Hand derivation (cf. Chang & Misra, J. Eng. Mech. 116 (1990); Walton, J. Mech. Phys. Solids 35 (1987),
    # whose uniform-distribution constants have this structure): with <n_i n_j> = delta_ij / 3 and
    # <n_i n_j n_k n_l> = (d_ij d_kl + d_ik d_jl + d_il d_jk)/15, eq. (29) with K = kn nn + ks (I - nn) gives
    # C_ijkl = l^2 N_p [(kn - ks)(d_ij d_kl + d_ik d_jl + d_il d_jk)/15 + ks d_ik d_jl / 3]; its minor-symmetric
    # part is lambda d_ij d_kl + mu (d_ik d_jl + d_il d_jk) with
    #   lambda = l^2 N_p (kn - ks)/15,  mu = l^2 N_p [(kn - ks)/15 + ks/6] = l^2 N_p (2 kn + 3 ks)/30.
    # (Checks: kn = ks gives lambda = 0, mu = kn l^2 N_p / 6; ks = 0 gives nu = lambda / (2 (lambda + mu)) = 1/4,
    # the central-force Cauchy value.)
    kn, ks, l, Np = 17.5, 6.3, 1.3, 2.1
    lam = l**2 * Np * (kn - ks) / 15
    mu = l**2 * Np * (2 * kn + 3 * ks) / 30
    expected = np.zeros((6, 6))
    expected[:3, :3] = lam
    expected[np.arange(3), np.arange(3)] = lam + 2 * mu
    expected[np.arange(3, 6), np.arange(3, 6)] = mu
    close(iso.C_M(kn, ks, l, Np), expected, 1e-14)
    close(harm.C_M(kn, ks, l, Np), expected, 1e-14)
    C0 = iso.C_M(1.0, 0.0, 1.0, 1.0)
    nu = C0[0, 1] / (2 * (C0[0, 1] + C0[3, 3]))
    assert abs(nu - 0.25) < 1e-15


def test_real_harmonics_match_scipy_and_are_orthonormal():
    n, w, th, ph = RULE
    for (l, m) in [(1, 0), (1, -1)] + list(sphere.LM):
        p = sphere.Y_poly(l, m)
        mine = sum(float(k) * n[:, 0] ** a * n[:, 1] ** b * n[:, 2] ** c for (a, b, c), k in p.terms())
        np.testing.assert_allclose(mine, real_sh_scipy(l, m, th, ph), rtol=0, atol=1e-12)
    Y = harm.Y(n[:, 0], n[:, 1], n[:, 2])
    ref = np.stack([real_sh_scipy(l, m, th, ph) for l, m in sphere.LM], axis=-1)
    np.testing.assert_allclose(Y, ref, rtol=0, atol=1e-12)
    gram = np.einsum("q,qa,qb->ab", w / (4 * np.pi), ref, ref)
    np.testing.assert_allclose(gram, np.eye(27), atol=1e-13)


def test_exact_moments_match_quadrature():
    n, w, _, _ = RULE
    for a, b, c in itertools.product(range(5), repeat=3):
        if a + b + c > 8:
            continue
        q = np.sum(w * n[:, 0] ** a * n[:, 1] ** b * n[:, 2] ** c) / (4 * np.pi)
        assert abs(float(sphere.moment(a, b, c)) - q) < 1e-14, (a, b, c)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_harmonics_module_matches_quadrature_for_random_densities(seed):
    rng = np.random.default_rng(seed)
    coeffs = random_coeffs(rng)          # odd degrees included: they must drop out
    kn, ks, G, Gt, l, Np = rng.uniform(0.5, 3.0, 6)
    kw = {sphere.coefficient_name(*lm): v for lm, v in coeffs.items() if lm[0] % 2 == 0}
    C, Ag, Au = reference_tensors(coeffs, kn, ks, G, Gt, l, Np)
    close(harm.C_M_tensor(kn, ks, l, Np, **kw), C)
    close(harm.C_m_tensor(kn, ks, l, Np, **kw), C)
    close(harm.C_M(kn, ks, l, Np, **kw), hand_voigt(C))
    close(harm.C_m(kn, ks, l, Np, **kw), hand_9(C))
    close(harm.A_g_tensor(kn, ks, l, Np, **kw), Ag)
    close(harm.A_g(kn, ks, l, Np, **kw), Ag.reshape(27, 27))
    close(harm.A_u_tensor(G, Gt, l, Np, **kw), Au)
    close(harm.A_u(G, Gt, l, Np, **kw), Au.reshape(27, 27))


def test_isotropic_module_matches_quadrature():
    kn, ks, G, Gt, l, Np = 2.0, 0.7, 0.3, 1.1, 1.4, 0.9
    C, Ag, Au = reference_tensors({}, kn, ks, G, Gt, l, Np)
    close(iso.C_M_tensor(kn, ks, l, Np), C)
    close(iso.C_m_tensor(kn, ks, l, Np), C)
    close(iso.C_M(kn, ks, l, Np), hand_voigt(C))
    close(iso.C_m(kn, ks, l, Np), hand_9(C))
    close(iso.A_g(kn, ks, l, Np), Ag.reshape(27, 27))
    close(iso.A_g_tensor(kn, ks, l, Np), Ag)
    close(iso.A_u(G, Gt, l, Np), Au.reshape(27, 27))
    close(iso.A_u_tensor(G, Gt, l, Np), Au)


def test_generated_functions_broadcast_and_chunk():
    rng = np.random.default_rng(5)
    n = 2 * harm.CHUNK + 52                   # three chunks, the last one partial
    kn, ks, l, Np = rng.uniform(0.5, 2, (4, n))
    a = rng.uniform(-0.05, 0.05, n)
    out = harm.A_g(kn, ks, l, Np, a4_m2=a)
    assert out.shape == (n, 27, 27)
    for k in (0, harm.CHUNK, n - 1):
        close(out[k], harm.A_g(kn[k], ks[k], l[k], Np[k], a4_m2=a[k]), 1e-15)
    assert iso.C_M(np.ones((2, 3)), 0.5, 1.0, 1.0).shape == (2, 3, 6, 6)


def test_notation_round_trips_and_mandel():
    rng = np.random.default_rng(3)
    C = rng.normal(size=(3, 3, 3, 3))
    Cs = (C + C.transpose(1, 0, 2, 3) + C.transpose(0, 1, 3, 2) + C.transpose(1, 0, 3, 2)) / 4
    np.testing.assert_array_equal(N3.C_M_matrix(C), hand_voigt(C))
    np.testing.assert_allclose(N3.C_M_full(N3.C_M_matrix(C)), Cs, atol=1e-15)
    np.testing.assert_array_equal(N3.C_m_full(N3.C_m_matrix(C)), C)
    np.testing.assert_array_equal(N3.C_m_matrix(C), hand_9(C))
    # Mandel: the energy e.C.e in the orthonormal basis; its inverse is the compliance's Mandel matrix
    e = rng.normal(size=(3, 3))
    e = (e + e.T) / 2
    W = np.einsum("ij,ijkl,kl->", e, Cs, e)
    v = N3.strain_vector_M(e)
    assert abs(v @ N3.C_M_matrix(C) @ v - W) < 1e-12
    vm = np.array([e[0, 0], e[1, 1], e[2, 2], *(np.sqrt(2) * np.array([e[1, 2], e[0, 2], e[0, 1]]))])
    assert abs(vm @ N3.voigt_to_mandel(N3.C_M_matrix(C)) @ vm - W) < 1e-12
    np.testing.assert_allclose(N3.mandel_to_voigt(N3.voigt_to_mandel(N3.C_M_matrix(C))), N3.C_M_matrix(C))
    A = rng.normal(size=(3,) * 6)
    np.testing.assert_array_equal(N3.A_full(N3.A_matrix(A)), A)
    assert N3.A_matrix(A)[N3.LABELS_A.index("123"), N3.LABELS_A.index("321")] == A[0, 1, 2, 2, 1, 0]
    assert N3.parse_component(N3.component_name("A", 5, 21)) == ("A", 5, 21)
    assert N3.parse_component("C^m_79") == ("C_m", 6, 8)


def test_axisymmetric_fabric_by_hand():
    # xi = (1 + a P2(cos theta))/(4 pi) with P2 = Y_20 / sqrt 5 (N_20 = sqrt 5): a_20 = a / sqrt 5, nothing else
    d = sphere.axisymmetric_fabric(0.8)
    assert set(d.coeffs) == {(2, 0)}
    assert abs(float(d.coeffs[(2, 0)]) - 0.8 / math.sqrt(5)) < 1e-15
    # its C^M: <n3^4> = int (1 + a P2) x^4 dx / 2 = 1/5 + a (3/7 - 1/5)/2 ... by hand for C_3333 with ks = 0
    a = 0.8
    m4 = 1 / 5 + a * (3 * (1 / 7) - 1 / 5) / 2     # (1/2) int_{-1}^{1} x^4 (1 + a (3x^2 - 1)/2) dx
    kw = d.coefficients()
    assert set(kw) == set(harm.COEFFICIENTS)
    assert abs(harm.C_M(1.0, 0.0, 1.0, 1.0, **kw)[2, 2] - m4) < 1e-15
    for bad in (-1.5, 2.5):
        with pytest.raises(ValueError, match="xi < 0"):
            sphere.axisymmetric_fabric(bad)
    with pytest.raises(ValueError, match="traceless"):
        sphere.fabric_tensor(np.eye(3))


def test_user_text_densities_exact_coefficients_vs_quadrature():
    text = "(1 + 0.3*sin(theta)**2*cos(2*phi) + 0.2*cos(theta) + 0.1*sin(theta)*cos(theta)*sin(phi))/(4*pi)"
    d = sphere.parse_density(text)
    n, w, th, ph = RULE
    xi = (1 + 0.3 * np.sin(th) ** 2 * np.cos(2 * ph) + 0.2 * np.cos(th)
          + 0.1 * np.sin(th) * np.cos(th) * np.sin(ph)) / (4 * np.pi)
    for l in range(1, 7):
        for m in range(-l, l + 1):
            q = np.sum(w * xi * real_sh_scipy(l, m, th, ph))
            assert abs(float(d.coeffs.get((l, m), 0)) - q) < 1e-13, (l, m)
    assert any("odd-degree" in s for s in d.notes)
    # with a free parameter: symbolic coefficients, and the normalisation requirement
    dp = sphere.parse_density("(1 + e*(3*cos(theta)**2 - 1))/(4*pi)")
    assert dp.params == ("e",)
    assert abs(dp.values(e=0.25)[sphere.LM.index((2, 0))] - 0.25 * 2 / math.sqrt(5)) < 1e-15


@pytest.mark.parametrize("text, match", [
    ("(1 + cos(2*t))/(4*pi)", "2-D angle"),
    ("exp(cos(theta))/(4*pi)", "not a trigonometric polynomial"),
    ("1 + cos(theta)", "integrates to"),
    ("(1 + 2*cos(theta))/(4*pi)", "negative"),
    ("(1 + cos(theta/2))/(4*pi)", "not a trigonometric polynomial"),
    ("__import__('os')", "unsupported"),
    ("(cos(theta)**2)**13", "too large"),
])
def test_user_text_rejected(text, match):
    with pytest.raises(ValueError, match=match):
        sphere.parse_density(text)


def test_normalize_option():
    d = sphere.parse_density("2 + 2*cos(theta)**2", normalize=True)
    # int (2 + 2 cos^2) dOmega = 4 pi (2 + 2/3); xi = (1 + cos^2)/(4 pi (4/3)) = (1 + (1/3 + (2/3) P2))... a_20
    # = int xi Y_20 = sqrt 5 * (2/3)/(4/3) * <P2 P2> = sqrt5 * (1/2) / 5
    assert abs(float(d.coeffs[(2, 0)]) - math.sqrt(5) / 10) < 1e-15
    assert any("normalised" in s for s in d.notes)


def test_user_module_matches_harmonics_module(tmp_path):
    from grainmech.derive import codegen_3d

    text = "(1 + e*sin(theta)**2*cos(2*phi))/(4*pi)"
    spec = codegen_3d.density_spec(text, "xi_user3d", "grainmech derive --dim 3 ...")
    path = tmp_path / "xi_user3d.py"
    path.write_text(codegen_3d.render(spec))
    sp_ = importlib.util.spec_from_file_location("xi_user3d", path)
    mod = importlib.util.module_from_spec(sp_)
    sp_.loader.exec_module(mod)
    d = sphere.parse_density(text)
    vals = dict(zip(sphere.COEFF_NAMES, d.values(e=0.4)))
    close(mod.C_M(1.5, 0.5, 1.0, 2.0, e=0.4), harm.C_M(1.5, 0.5, 1.0, 2.0, **vals), 1e-14)
    close(mod.A_g(1.5, 0.5, 1.0, 2.0, e=0.4), harm.A_g(1.5, 0.5, 1.0, 2.0, **vals), 1e-14)
    # independent: sin^2 cos 2phi = Re (n1 + i n2)^2 = Y_22 / (3 N_22), N_22 = sqrt(5/12): a_22 = e / (3 N_22)
    assert abs(vals["a2_2"] - 0.4 / (3 * math.sqrt(5 / 12))) < 1e-15


def test_odd_harmonics_are_noted_and_dropped():
    d = sphere.from_harmonics({(1, 0): 0.2, "a3_m1": 0.1, (2, 0): 0.1})
    assert any("odd-degree" in s for s in d.notes)
    used = d.coeffs_used()
    assert set(k for k, v in used.items() if v != 0) == {sphere.COEFF_SYMBOLS[sphere.LM.index((2, 0))]}
    with pytest.raises(ValueError, match="1 <= l <= 6"):
        sphere.from_harmonics({(7, 0): 0.1})
    with pytest.raises(ValueError, match="negative"):
        sphere.from_harmonics({(2, 0): 2.0})
    with pytest.raises(ValueError, match="not finite"):
        sphere.from_harmonics({"a2_0": float("nan")})
    with pytest.raises(ValueError, match="must be a number"):
        sphere.from_harmonics({"a2_0": "x"})
    with pytest.raises(ValueError, match="form a<l>_<m>"):
        sphere.from_harmonics({"b2_0": 0.1})
