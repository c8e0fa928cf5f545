"""Generated closed forms of eqs. (29)-(31) against independent references.

References, none of them derive code:
* direct numerical quadrature of (29)-(31) with ``scipy.integrate.quad`` of the integrand
  ``K(t) ... xi(t)``, built here in numpy from eq. (34) in its matrix form ``R Kloc R^T``;
* the uniform (periodic) trapezoid rule: for a density with harmonics up to 8 the integrands
  are trigonometric polynomials of degree <= 14, so 32 points integrate them exactly up to
  rounding (the trapezoid rule with N points is exact below degree N);
* ``sympy.integrate`` over t of the integrand (a sample of isotropic entries);
* the hand values of eq. (35) printed in the paper.
"""

from __future__ import annotations

import importlib.util
import math
import warnings

import numpy as np
import pytest
from scipy import integrate

from grainmech.derive import notation
from grainmech.generated import closed_forms_2d as iso
from grainmech.generated import fourier_2d as four

RTOL = 1e-12
RNG = np.random.default_rng(20150601)


# --------------------------------------------------------------------------- independent reference

def stiffness(t, k_n, k_s, k_ns):
    """Eq. (34) as printed: K = [n s] [[k_n, k_ns], [k_ns, k_s]] [n s]^T, shape [..., 2, 2]."""
    t = np.asarray(t, dtype=float)
    c, s = np.cos(t), np.sin(t)
    R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # columns n = (c, s), s = (-s, c), eq. (28)
    Kloc = np.array([[k_n, k_ns], [k_ns, k_s]])
    return R @ Kloc @ np.swapaxes(R, -1, -2)


def normal(t):
    t = np.asarray(t, dtype=float)
    return np.stack([np.cos(t), np.sin(t)], -1)


EPS = np.array([[0.0, 1.0], [-1.0, 0.0]])  # e_ij3


def integrands(t, xi, p):
    """Integrands of (29), (31a), (31b) at angles t [n]: C [n,2,2,2,2], A^g [n,(2,)*6], A^u [n,(2,)*6]."""
    K = stiffness(t, p["k_n"], p["k_s"], p["k_ns"])
    n = normal(t)
    w = xi(t)
    C = p["l"] ** 2 * p["N_p"] * np.einsum("tik,tj,tl,t->tijkl", K, n, n, w)
    Ag = p["l"] ** 4 * p["N_p"] / 4 * np.einsum("til,tj,tk,tm,tn,t->tijklmn", K, n, n, n, n, w)
    Au = p["l"] ** 2 * p["N_p"] * p["G"] * np.einsum("lm,ij,tk,tn,t->tijklmn", EPS, EPS, n, n, w)
    return C, Ag, Au


def trapezoid_reference(xi, p, n_points=32):
    """(29)-(31) by the periodic trapezoid rule with n_points points (exact for trig polynomials of degree < n_points)."""
    t = np.arange(n_points) * (2 * np.pi / n_points)
    return tuple(a.sum(axis=0) * (2 * np.pi / n_points) for a in integrands(t, xi, p))


def _quad(f):
    with warnings.catch_warnings():
        # entries that vanish exactly cannot reach a relative tolerance with epsabs=0
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        return integrate.quad(f, 0.0, 2 * np.pi, epsabs=0.0, epsrel=1e-13, limit=200)[0]


def quad_reference(xi, p):
    """(29)-(31) entry by entry with scipy.integrate.quad (epsabs=0, epsrel=1e-13, limit=200).

    The scalar integrands are written out with math.cos/sin (fast); K from eq. (34) as R Kloc R^T.
    """
    def frame(t):
        c, s = math.cos(t), math.sin(t)
        R = ((c, -s), (s, c))
        Kl = ((p["k_n"], p["k_ns"]), (p["k_ns"], p["k_s"]))
        K = [[sum(R[i][a] * Kl[a][b] * R[j][b] for a in range(2) for b in range(2)) for j in range(2)]
             for i in range(2)]
        return K, (c, s), float(xi(t))

    C = np.zeros((2,) * 4)
    for i, j, k, m in np.ndindex(C.shape):
        def f(t, i=i, j=j, k=k, m=m):
            K, n, w = frame(t)
            return K[i][k] * n[j] * n[m] * w
        C[i, j, k, m] = p["l"] ** 2 * p["N_p"] * _quad(f)
    Ag = np.zeros((2,) * 6)
    Au = np.zeros((2,) * 6)
    for i, j, k, L, m, q in np.ndindex(Ag.shape):
        def g(t, i=i, j=j, k=k, L=L, m=m, q=q):
            K, n, w = frame(t)
            return K[i][L] * n[j] * n[k] * n[m] * n[q] * w
        Ag[i, j, k, L, m, q] = p["l"] ** 4 * p["N_p"] / 4 * _quad(g)
        if EPS[L, m] * EPS[i, j] != 0:
            def u(t, k=k, q=q):
                _, n, w = frame(t)
                return n[k] * n[q] * w
            Au[i, j, k, L, m, q] = p["l"] ** 2 * p["N_p"] * p["G"] * EPS[L, m] * EPS[i, j] * _quad(u)
    return C, Ag, Au


def matrices(C, Ag, Au):
    """Hand packing of the conventions (not grainmech.derive.notation): C^M over (11,22,12) of the minor-symmetric
    projection, C^m over (11,22,12,21), A as rows (ijk), columns (lmn) in order 111..222."""
    Cs = (C + C.transpose(1, 0, 2, 3) + C.transpose(0, 1, 3, 2) + C.transpose(1, 0, 3, 2)) / 4
    pM = [(0, 0), (1, 1), (0, 1)]
    pm = [(0, 0), (1, 1), (0, 1), (1, 0)]
    CM = np.array([[Cs[a, b, c, d] for (c, d) in pM] for (a, b) in pM])
    Cm = np.array([[C[a, b, c, d] for (c, d) in pm] for (a, b) in pm])
    triples = [(i, j, k) for i in range(2) for j in range(2) for k in range(2)]
    A8 = lambda A: np.array([[A[r + c] for c in triples] for r in triples])  # noqa: E731
    return {"C_M": CM, "C_m": Cm, "A_g": A8(Ag), "A_u": A8(Au)}


def random_stiffness(rng=RNG):
    """Random grain-pair constants, k_ns of either sign."""
    return {"k_n": rng.uniform(0.5, 20), "k_s": rng.uniform(0.1, 15), "k_ns": rng.uniform(-5, 5),
            "G": rng.uniform(0, 3), "l": rng.uniform(0.5, 2), "N_p": rng.uniform(0.1, 3)}


def fourier_density(coeffs):
    """xi = (1/2pi)[1 + sum_m a_m cos mt + b_m sin mt], coeffs {m: (a_m, b_m)}."""
    return lambda t: (1 + sum(a * np.cos(m * t) + b * np.sin(m * t) for m, (a, b) in coeffs.items())) / (2 * np.pi)


def call_all(module, p, **kw):
    K = (p["k_n"], p["k_s"], p["k_ns"], p["l"], p["N_p"])
    U = (p["G"], p["l"], p["N_p"])
    return ({"C_M": module.C_M(*K, **kw), "C_m": module.C_m(*K, **kw), "A_g": module.A_g(*K, **kw),
             "A_u": module.A_u(*U, **kw)},
            {"C_M_tensor": module.C_M_tensor(*K, **kw), "C_m_tensor": module.C_m_tensor(*K, **kw),
             "A_g_tensor": module.A_g_tensor(*K, **kw), "A_u_tensor": module.A_u_tensor(*U, **kw)})


def assert_close(got, ref, rtol=RTOL, what=""):
    scale = np.max(np.abs(ref))
    err = np.max(np.abs(np.asarray(got) - ref))
    assert err <= rtol * scale, f"{what}: max error {err:.3e} > {rtol} * {scale:.3e}"


def check_module_against(module, xi, p, reference, **kw):
    C, Ag, Au = reference
    mats, tens = call_all(module, p, **kw)
    for name, ref in matrices(C, Ag, Au).items():
        assert mats[name].shape == ref.shape
        assert_close(mats[name], ref, what=name)
    assert_close(tens["C_M_tensor"], C, what="C_M_tensor")
    assert_close(tens["C_m_tensor"], C, what="C_m_tensor")
    assert_close(tens["A_g_tensor"], Ag, what="A_g_tensor")
    assert_close(tens["A_u_tensor"], Au, what="A_u_tensor")


# --------------------------------------------------------------------------- isotropic and Fourier modules

def isotropic_xi(t):
    return np.full_like(np.asarray(t, dtype=float), 1 / (2 * np.pi))


@pytest.mark.parametrize("seed", [0, 1])
def test_isotropic_module_matches_quadrature_and_trapezoid(seed):
    p = random_stiffness(np.random.default_rng(seed))
    check_module_against(iso, isotropic_xi, p, quad_reference(isotropic_xi, p))
    check_module_against(iso, isotropic_xi, p, trapezoid_reference(isotropic_xi, p, 16))


def random_fourier_coeffs(rng, orders=range(1, 9), amp=0.05):
    """Random harmonics 1..8 with sum |a|+|b| <= 0.8 < 1, so xi > 0 everywhere."""
    return {m: (rng.uniform(-amp, amp), rng.uniform(-amp, amp)) for m in orders}


@pytest.mark.parametrize("seed", [3, 4])
def test_fourier_module_matches_quadrature_for_random_densities(seed):
    rng = np.random.default_rng(seed)
    p = random_stiffness(rng)
    coeffs = random_fourier_coeffs(rng, orders=(2, 4, 6), amp=0.15)
    xi = fourier_density(coeffs)
    kw = {f"{ab}{m}": coeffs[m][k] for m in (2, 4, 6) for k, ab in enumerate("ab")}
    check_module_against(four, xi, p, quad_reference(xi, p), **kw)
    check_module_against(four, xi, p, trapezoid_reference(xi, p, 14), **kw)


def test_odd_harmonics_and_harmonics_above_6_never_contribute():
    # xi has harmonics 1..8; the Fourier module sees only 2, 4, 6 and must still be exact
    rng = np.random.default_rng(7)
    p = random_stiffness(rng)
    coeffs = random_fourier_coeffs(rng)
    xi = fourier_density(coeffs)
    assert xi(np.linspace(0, 2 * np.pi, 1000)).min() > 0
    kw = {f"{ab}{m}": coeffs[m][k] for m in (2, 4, 6) for k, ab in enumerate("ab")}
    check_module_against(four, xi, p, trapezoid_reference(xi, p, 32), **kw)


def test_fourier_module_with_zero_harmonics_equals_isotropic_module():
    p = random_stiffness(np.random.default_rng(11))
    m_iso, t_iso = call_all(iso, p)
    m_four, t_four = call_all(four, p)
    for k in m_iso:
        assert_close(m_four[k], m_iso[k], rtol=1e-15, what=k)
    for k in t_iso:
        assert_close(t_four[k], t_iso[k], rtol=1e-15, what=k)


# --------------------------------------------------------------------------- sympy.integrate and eq. (35)

def test_isotropic_entries_match_sympy_integrate():
    import sympy as sp

    t = sp.Symbol("t", real=True)
    kn, ks, kns, G, l, Np = sp.symbols("k_n k_s k_ns G l N_p", real=True)
    n = sp.Matrix([sp.cos(t), sp.sin(t)])
    R = sp.Matrix([[sp.cos(t), -sp.sin(t)], [sp.sin(t), sp.cos(t)]])
    K = R * sp.Matrix([[kn, kns], [kns, ks]]) * R.T  # eq. (34)
    xi = 1 / (2 * sp.pi)
    avg = lambda f: sp.integrate(sp.expand(f * xi), (t, 0, 2 * sp.pi))  # noqa: E731
    p = random_stiffness(np.random.default_rng(5))
    vals = {kn: p["k_n"], ks: p["k_s"], kns: p["k_ns"], G: p["G"], l: p["l"], Np: p["N_p"]}
    C = iso.C_M_tensor(p["k_n"], p["k_s"], p["k_ns"], p["l"], p["N_p"])
    Ag = iso.A_g_tensor(p["k_n"], p["k_s"], p["k_ns"], p["l"], p["N_p"])
    Au = iso.A_u_tensor(p["G"], p["l"], p["N_p"])
    # eq. (29): C_ijkl = l^2 N_p <K_ik n_j n_l>
    for (i, j, k, m) in [(0, 0, 0, 0), (0, 1, 0, 1), (0, 1, 1, 0), (0, 0, 0, 1)]:
        ref = float((l**2 * Np * avg(K[i, k] * n[j] * n[m])).subs(vals))
        assert C[i, j, k, m] == pytest.approx(ref, rel=1e-13, abs=1e-14)
    # eq. (31a): A^g_ijklmn = (l^4 N_p / 4) <K_il n_j n_k n_m n_n>
    for idx in [(0, 0, 0, 0, 0, 0), (0, 0, 0, 1, 0, 1), (0, 0, 0, 0, 1, 1), (1, 0, 0, 0, 0, 0)]:
        i, j, k, L, m, nn = idx
        ref = float((l**4 * Np / 4 * avg(K[i, L] * n[j] * n[k] * n[m] * n[nn])).subs(vals))
        assert Ag[idx] == pytest.approx(ref, rel=1e-13, abs=1e-14)
    # eq. (31b): A^u_ijklmn = l^2 N_p <G e_lm3 e_ij3 n_k n_n>, here (i,j,k,l,m,n) = (1,2,1,1,2,1) 1-based
    e = lambda a, b: (b - a) if a != b else 0  # noqa: E731
    for idx in [(0, 1, 0, 0, 1, 0), (0, 1, 1, 1, 0, 1), (0, 1, 0, 1, 0, 1)]:
        i, j, k, L, m, nn = idx
        ref = float((l**2 * Np * G * e(L, m) * e(i, j) * avg(n[k] * n[nn])).subs(vals))
        assert Au[idx] == pytest.approx(ref, rel=1e-13, abs=1e-14)


def test_isotropic_C_M_matches_eq_35_hand_values():
    rng = np.random.default_rng(35)
    kn, ks, kns, l, Np = rng.uniform(0.5, 10, 5)
    M = iso.C_M(kn, ks, kns, l, Np)
    # eq. (35) of the paper
    C11 = l**2 * Np * (3 * kn + ks) / 8
    C33 = l**2 * Np * (kn + ks) / 8
    C12 = l**2 * Np * (kn - ks) / 8
    ref = np.array([[C11, C12, 0], [C12, C11, 0], [0, 0, C33]])
    assert_close(M, ref, rtol=1e-15, what="C_M vs eq. (35)")


# --------------------------------------------------------------------------- invariants

def admissible(rng):
    kn, ks = rng.uniform(0.1, 10, 2)
    kns = rng.uniform(-1, 1) * np.sqrt(kn * ks)  # k_n k_s >= k_ns^2
    return {"k_n": kn, "k_s": ks, "k_ns": kns, "G": rng.uniform(0, 3), "l": rng.uniform(0.5, 2),
            "N_p": rng.uniform(0.1, 3)}


@pytest.mark.parametrize("module", [iso, four], ids=["isotropic", "fourier"])
def test_major_symmetry_and_positive_semidefinite_for_admissible_stiffness(module):
    rng = np.random.default_rng(99)
    for _ in range(20):
        p = admissible(rng)
        kw = {}
        if module is four:
            c = random_fourier_coeffs(rng, orders=(2, 4, 6), amp=0.15)
            kw = {f"{ab}{m}": c[m][k] for m in (2, 4, 6) for k, ab in enumerate("ab")}
        mats, _ = call_all(module, p, **kw)
        mats["A"] = mats["A_g"] + mats["A_u"]
        for name, M in mats.items():
            scale = np.max(np.abs(M))
            assert np.max(np.abs(M - M.T)) <= 1e-14 * scale, f"{name} not major-symmetric"
            assert np.linalg.eigvalsh(M).min() >= -1e-12 * scale, f"{name} not positive semi-definite"


@pytest.mark.parametrize("module", [iso, four], ids=["isotropic", "fourier"])
def test_full_index_round_trip_through_notation(module):
    p = random_stiffness(np.random.default_rng(13))
    kw = {"a2": 0.1, "b2": -0.05, "a4": 0.03, "b6": 0.02} if module is four else {}
    mats, tens = call_all(module, p, **kw)
    np.testing.assert_allclose(notation.C_M_matrix(tens["C_M_tensor"]), mats["C_M"], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(notation.C_m_matrix(tens["C_m_tensor"]), mats["C_m"], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(notation.C_m_full(mats["C_m"]), tens["C_m_tensor"], rtol=1e-14, atol=1e-15)
    for k in ("A_g", "A_u"):
        np.testing.assert_array_equal(notation.A_matrix(tens[f"{k}_tensor"]), mats[k])
        np.testing.assert_array_equal(notation.A_full(mats[k]), tens[f"{k}_tensor"])
    # C_M_full gives the minor-symmetric tensor: its matrix is C_M again
    np.testing.assert_allclose(notation.C_M_matrix(notation.C_M_full(mats["C_M"])), mats["C_M"], rtol=1e-14)


def test_broadcasting_shapes():
    k_n = np.linspace(1, 2, 5).reshape(5, 1)
    l = np.linspace(0.5, 1.5, 3)
    out = iso.C_M(k_n, 1.0, 0.2, l, 2.0)
    assert out.shape == (5, 3, 3, 3)
    assert out[4, 2] == pytest.approx(iso.C_M(k_n[4, 0], 1.0, 0.2, l[2], 2.0), rel=1e-15)
    assert iso.C_m(k_n, 1.0, 0.2, l, 2.0).shape == (5, 3, 4, 4)
    assert iso.A_g(k_n, 1.0, 0.2, l, 2.0).shape == (5, 3, 8, 8)
    assert iso.A_u(k_n, l, 2.0).shape == (5, 3, 8, 8)
    assert iso.C_M_tensor(k_n, 1.0, 0.2, l, 2.0).shape == (5, 3, 2, 2, 2, 2)
    assert iso.A_g_tensor(k_n, 1.0, 0.2, l, 2.0).shape == (5, 3) + (2,) * 6
    assert iso.A_u_tensor(1.0, l, 2.0).shape == (3,) + (2,) * 6
    assert iso.C_M(1.0, 1.0, 0.0, 1.0, 1.0).shape == (3, 3)
    a2 = np.array([0.0, 0.1]).reshape(2, 1, 1)
    out = four.A_g(k_n, 1.0, 0.2, l, 2.0, a2=a2)
    assert out.shape == (2, 5, 3, 8, 8)
    np.testing.assert_allclose(out[1, 3, 1], four.A_g(k_n[3, 0], 1.0, 0.2, l[1], 2.0, a2=0.1), rtol=1e-15)
    assert out.dtype == np.float64


# --------------------------------------------------------------------------- user density modules

def _import_file(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def derive_user_module(tmp_path, xi_text, name, *extra):
    from grainmech.runtime.cli import main

    rc = main(["derive", "--xi", xi_text, "--name", name, "--out", str(tmp_path), *extra])
    assert rc == 0
    return _import_file(tmp_path / f"{name}.py", f"_user_{name}")


@pytest.fixture(scope="module")
def cos2_module(tmp_path_factory):
    return derive_user_module(tmp_path_factory.mktemp("cos2"), "(1 + e*cos(2*(t - t0)))/(2*pi)", "cos2")


@pytest.mark.parametrize("e,t0", [(0.3, 0.4), (-0.9, 2.0), (0.0, 0.0)])
def test_user_module_cos2_density_matches_quadrature(cos2_module, e, t0):
    rng = np.random.default_rng(int(1000 * (e + 2)))
    p = random_stiffness(rng)
    xi = lambda t: (1 + e * np.cos(2 * (t - t0))) / (2 * np.pi)  # noqa: E731
    check_module_against(cos2_module, xi, p, quad_reference(xi, p), e=e, t0=t0)
    check_module_against(cos2_module, xi, p, trapezoid_reference(xi, p, 14), e=e, t0=t0)


def test_user_module_cos2_broadcasts_over_parameters(cos2_module):
    e = np.array([0.1, 0.5]).reshape(2, 1)
    out = cos2_module.C_M(1.0, 0.5, 0.1, 1.0, 1.0, e=e, t0=np.array([0.0, 0.3, 1.0]))
    assert out.shape == (2, 3, 3, 3)
    np.testing.assert_allclose(out[1, 2], cos2_module.C_M(1.0, 0.5, 0.1, 1.0, 1.0, e=0.5, t0=1.0), rtol=1e-14)


def von_mises(kappa, t0):
    """xi(t) = exp(kappa cos 2(t - t0)) / (2 pi I0(kappa)): the axial von Mises density (period pi)."""
    from scipy.special import i0

    return lambda t: np.exp(kappa * np.cos(2 * (t - t0))) / (2 * np.pi * i0(kappa))


@pytest.fixture(scope="module")
def von_mises_module(tmp_path_factory):
    return derive_user_module(tmp_path_factory.mktemp("vm"), VON_MISES_TEXT, "von_mises", "--normalize")


VON_MISES_TEXT = "exp(kappa*cos(2*(t - t0)))"


@pytest.mark.parametrize("kappa", [1.0, 10.0])
def test_user_module_von_mises_matches_quadrature(von_mises_module, kappa):
    t0 = 0.7
    p = random_stiffness(np.random.default_rng(int(kappa)))
    xi = von_mises(kappa, t0)
    check_module_against(von_mises_module, xi, p, quad_reference(xi, p), kappa=kappa, t0=t0)
    # the density is not a trigonometric polynomial: 256 points leave an aliasing error far below 1e-16
    check_module_against(von_mises_module, xi, p, trapezoid_reference(xi, p, 256), kappa=kappa, t0=t0)


def test_user_module_without_parameters_bakes_its_harmonics(tmp_path):
    # kappa fixed: a density with no free parameter
    mod = derive_user_module(tmp_path, "exp(10*cos(2*(t - 1/2)))", "vm10", "--normalize")
    p = random_stiffness(np.random.default_rng(17))
    xi = von_mises(10.0, 0.5)
    check_module_against(mod, xi, p, quad_reference(xi, p))


def test_user_module_von_mises_does_not_overflow_for_huge_kappa(von_mises_module):
    # kappa = 1e4: I_0(kappa) overflows a double; the module uses ive ratios.  For kappa -> oo xi tends
    # to half-weight deltas at t0 and t0 + pi, so C -> l^2 N_p K_ik(t0) n_j(t0) n_l(t0) (hand limit,
    # eq. 29 with xi = [delta(t - t0) + delta(t - t0 - pi)]/2), with relative corrections O(1/kappa).
    t0 = 0.3
    p = random_stiffness(np.random.default_rng(21))
    C = von_mises_module.C_M_tensor(p["k_n"], p["k_s"], p["k_ns"], p["l"], p["N_p"], kappa=1e4, t0=t0)
    assert np.all(np.isfinite(C))
    K = stiffness(t0, p["k_n"], p["k_s"], p["k_ns"])
    n = normal(t0)
    ref = p["l"] ** 2 * p["N_p"] * np.einsum("ik,j,l->ijkl", K, n, n)
    assert_close(C, ref, rtol=1e-3, what="kappa -> oo limit")


def test_user_module_parametric_density_without_closed_form_uses_call_time_trapezoid(tmp_path):
    # xi = exp(a sin^2 t) / Z(a), Z(a) = 2 pi exp(a/2) I0(a/2) (since sin^2 = (1 - cos 2t)/2 and
    # int exp(x cos u) du = 2 pi I0(x)): a reference normalisation independent of the module.
    from scipy.special import i0

    mod = derive_user_module(tmp_path, "exp(a*sin(t)**2)", "esin", "--normalize")
    assert hasattr(mod, "harmonics")
    for a in (0.5, 2.0):
        xi = lambda t, a=a: np.exp(a * np.sin(t) ** 2) / (2 * np.pi * np.exp(a / 2) * i0(a / 2))  # noqa: E731
        p = random_stiffness(np.random.default_rng(int(10 * a)))
        check_module_against(mod, xi, p, quad_reference(xi, p), a=a)


def test_user_module_unnormalised_parametric_density_raises_at_call_time(tmp_path):
    mod = derive_user_module(tmp_path, "exp(a*sin(t)**2)", "esin_raw")
    with pytest.raises(ValueError, match="integrates to"):
        mod.C_M(1.0, 1.0, 0.0, 1.0, 1.0, a=1.0)
    # a = 0 gives exp(0) = 1, which integrates to 2 pi: still not 1
    with pytest.raises(ValueError, match="--normalize"):
        mod.A_u(1.0, 1.0, 1.0, a=0.0)


def test_user_module_numeric_density_bakes_harmonics_with_error_bound(tmp_path):
    from scipy.special import i0

    mod = derive_user_module(tmp_path, "exp(sin(t)**2)", "esin1", "--normalize")
    assert "|error| <=" in mod.__doc__
    assert len(mod.HARMONICS) == 6
    xi = lambda t: np.exp(np.sin(t) ** 2) / (2 * np.pi * np.exp(0.5) * i0(0.5))  # noqa: E731  (as above, a = 1)
    p = random_stiffness(np.random.default_rng(23))
    check_module_against(mod, xi, p, quad_reference(xi, p))


def test_user_module_normalised_von_mises_text_needs_no_flag(tmp_path):
    mod = derive_user_module(tmp_path, "exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))", "vm_text")
    p = random_stiffness(np.random.default_rng(29))
    xi = von_mises(3.0, -0.4)
    check_module_against(mod, xi, p, trapezoid_reference(xi, p, 256), kappa=3.0, t0=-0.4)


@pytest.mark.parametrize("module", [iso, four], ids=["isotropic", "fourier"])
def test_pruned_no_kns_kernels_match_quadrature_with_k_ns_zero(module):
    # reference: quadrature of eqs. (29)-(31a) with k_ns = 0 (independent of the generated code)
    rng = np.random.default_rng(11)
    p = dict(random_stiffness(rng), k_ns=0.0)
    coeffs = {2: (0.2, -0.1), 4: (0.05, 0.1), 6: (-0.05, 0.02)} if module is four else {}
    kw = {f"{ab}{m}": v for m, pair in coeffs.items() for ab, v in zip("ab", pair)}
    C, Ag, Au = quad_reference(fourier_density(coeffs), p)
    ref = matrices(C, Ag, Au)
    args = (p["k_n"], p["k_s"], p["l"], p["N_p"])
    for name in ("C_M", "C_m", "A_g"):
        got = getattr(module, f"{name}_no_kns")(*args, **kw)
        assert_close(got, ref[name], what=f"{name}_no_kns")


def test_batches_larger_than_a_chunk_match_quadrature_at_sampled_sets():
    # the generated functions evaluate in chunks of CHUNK sets: check sets on both sides of chunk edges
    rng = np.random.default_rng(5)
    n = 2 * four.CHUNK + 7
    P = {k: rng.uniform(0.5, 2.0, n) for k in ("k_n", "k_s", "l", "N_p", "G")}
    P["k_ns"] = rng.uniform(-0.3, 0.3, n)
    h = {"a2": 0.2, "b2": -0.1, "a4": 0.05, "b4": 0.1, "a6": -0.05, "b6": 0.02}
    K = (P["k_n"], P["k_s"], P["k_ns"], P["l"], P["N_p"])
    got = {"C_M": four.C_M(*K, **h), "C_m": four.C_m(*K, **h), "A_g": four.A_g(*K, **h),
           "A_u": four.A_u(P["G"], P["l"], P["N_p"], **h)}
    xi = fourier_density({2: (0.2, -0.1), 4: (0.05, 0.1), 6: (-0.05, 0.02)})
    for i in (0, four.CHUNK - 1, four.CHUNK, 2 * four.CHUNK + 6):
        ref = matrices(*quad_reference(xi, {k: float(v[i]) for k, v in P.items()}))
        for name in got:
            assert_close(got[name][i], ref[name], what=f"{name} set {i}")


def test_notation_tables_pack_both_dimensions_by_hand():
    # the 2-D table gets the members the 3-D one had: Mandel weights (1, 1, sqrt 2), engineering strain
    n2 = notation.table(2)
    M = np.arange(1.0, 10.0).reshape(3, 3)
    r2 = np.sqrt(2.0)
    # entries times 1, sqrt 2 or 2 (sqrt 2 rounded alike on both sides; each side <= 2 roundings): <= 2 eps = 4.4e-16
    np.testing.assert_allclose(n2.voigt_to_mandel(M), np.diag([1, 1, r2]) @ M @ np.diag([1, 1, r2]), rtol=1e-15)
    np.testing.assert_allclose(n2.mandel_to_voigt(n2.voigt_to_mandel(M)), M, rtol=1e-15)
    e = np.array([[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(n2.strain_vector_M(e), [1.0, 4.0, 5.0])
    np.testing.assert_array_equal(n2.gamma_vector(e), [1.0, 4.0, 2.0, 3.0])
    np.testing.assert_array_equal(n2.psi_vector(np.arange(8.0).reshape(2, 2, 2)), np.arange(8.0))
    assert notation.table(3).MATRIX_SHAPES == {"C_M": (6, 6), "C_m": (9, 9), "A": (27, 27)}
    assert notation.table(3).LABELS_m[6:] == ("32", "31", "21") and notation.TABLES[2] is n2
    with pytest.raises(ValueError, match="dimension must be 2 or 3"):
        notation.table(4)
    # 2-D names outside the 3x3 / 4x4 matrices are refused in words, not by int() or index()
    for bad in ("C^M_44", "C^m_05", "A_113111"):
        with pytest.raises(ValueError, match="not a tensor component name"):
            notation.parse_component(bad)
