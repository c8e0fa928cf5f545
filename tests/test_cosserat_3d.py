"""The 3-D Cosserat continuum (derive/cosserat_3d.py -> generated/cosserat_3d.py) and its identification from sphere
assemblies (runtime/mechanics/cosserat_3d.py), each against a reference written here from the equations.

References:
* the generated matrix against a plane-wave substitution done here with sympy: complex fields
  ``u = a e^{ik.x}``, ``phi = b e^{ik.x}`` differentiated by ``sympy.diff``, ``omega_i = 1/2 eps_ijk u_k,j`` with
  ``sympy.LeviCivita``, the Hermitian energy of the complex wave (a different route from the real Hessian of derive);
* the simple cubic lattice of touching spheres (one sphere per cell, diameter d = 1 mm, R = d/2, V = d^3, three
  contacts ``l = d e_a``), by hand: a uniform rotation ``w`` slides each contact by ``-d w x n``, so
  ``kappa = K_s d^2 sum_a (I - e_a e_a) / V = (2 K_s / d) I``; the rotation block of the Bloch matrix at order
  ``k^2`` is ``sum_c (k.l)^2 (D_theta - K_s R^2 (I - n n)) / V`` (``theta = w (e^{ik.l} - 1)``,
  ``|1 + e^{ik.l}|^2 = 4 - (k.l)^2 + ...``), so ``B[(i a), (k a)] = (G_t n n + (G - K_s R^2)(I - n n))_ik / d``; the
  translation block ``sum_c (k.l)^2 (K_n n n + K_s (I - n n)) / V`` less the ``kappa/4 |k x a|^2`` of ``omega``
  gives ``C_11 = K_n / d``, ``C_12 = 0``, ``C_44 = K_s / (2 d)``; ``F = 0`` (cubic: an axial vector times a
  symmetric tensor has no invariant); ``rho = rho_s pi / 6``, ``j = 2/5 R^2``;
* the Bloch spectrum (dense generalised eigenproblem of ``K(k)``, ``M``): the rotational cut-off of the one-sphere
  cell, the acoustic branches at small ``k``; the condensation against a dense Schur complement with an explicit
  M-orthogonal complement; the Cauchy limit against identify's periodic C^M; supercells (size objectivity).
"""

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from grainmech import strict_json
from grainmech.generated import cosserat_3d as gen
from grainmech.runtime.assembly import paper_assembly
from grainmech.runtime.assembly.lattices import fcc, simple_cubic
from grainmech.runtime.mechanics import cosserat_3d as c3
from grainmech.runtime.mechanics.cosserat import condense, macro_fields
from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system
from grainmech.runtime.mechanics.identify import identify

KN, KS = 17.5, 8.75
G, GT = 5.0, 3.0     # kN mm: G above K_s R^2 = 2.19 kN mm, G_t apart from G so that its place in B is seen
RHO = 2650.0
EPS = np.finfo(float).eps
rng = np.random.default_rng(2525)


def spd(n, scale):
    X = rng.standard_normal((n, n))
    return scale * (X @ X.T / n + 0.3 * np.eye(n))


def sympy_plane_wave_matrix(C, F, kappa, B, k, rho, j):
    """``M^-1/2 T^H K T M^-1/2`` of the complex plane wave, K the Hermitian energy matrix over ``(a, b)``."""
    x = sp.symbols("x1:4", real=True)
    z = sp.symbols("z1:7")
    phase = sp.exp(sp.I * sum(sp.nsimplify(k[i]) * x[i] for i in range(3)))
    u = [z[i] * phase for i in range(3)]
    phi = [z[3 + i] * phase for i in range(3)]
    at0 = {xi: 0 for xi in x}
    grad = [[sp.diff(u[i], x[jj]).subs(at0) for jj in range(3)] for i in range(3)]          # u_i,j
    eps_ = [[(grad[p][q] + grad[q][p]) / 2 for q in range(3)] for p in range(3)]
    e = [eps_[0][0], eps_[1][1], eps_[2][2], 2 * eps_[1][2], 2 * eps_[0][2], 2 * eps_[0][1]]
    omega = [sum(sp.LeviCivita(i, jj, kk) * grad[kk][jj] for jj in range(3) for kk in range(3)) / 2
             for i in range(3)]
    r = [omega[i] - phi[i].subs(at0) for i in range(3)]
    g = [sp.diff(phi[i], x[jj]).subs(at0) for i in range(3) for jj in range(3)]           # phi_i,j row-major
    jac = lambda v: np.array(sp.Matrix(v).jacobian(sp.Matrix(z)).evalf(), dtype=complex)  # noqa: E731
    Ee, Er, Eg = jac(e), jac(r), jac(g)
    H = lambda X: X.conj().T  # noqa: E731
    K = H(Ee) @ C @ Ee + H(Er) @ F @ Ee + H(Ee) @ F.T @ Er + H(Er) @ kappa @ Er + H(Eg) @ B @ Eg
    T = np.diag([1, 1, 1, 1j, 1j, 1j])
    K = H(T) @ K @ T
    s = 1 / np.sqrt(rho * KG_PER_M3 * np.array([1, 1, 1, j, j, j]))
    return s[:, None] * K * s[None, :]


def test_generated_matrix_matches_a_sympy_plane_wave_substitution():
    for _ in range(2):
        E9 = spd(9, 10.0)
        C, F, kappa = E9[:6, :6], E9[6:, :6], E9[6:, 6:]
        B = spd(9, 0.5)                  # not symmetric under j <-> l: every entry of B is exercised
        k = np.round(rng.uniform(-3, 3, 3), 3)
        rho, j = 2300.0, 0.07
        ref = sympy_plane_wave_matrix(C, F, kappa, B, k, rho, j)
        # entries are sums of a few dozen products of O(1) numbers: a few hundred ulps of the largest entry
        scale = np.abs(ref).max()
        assert np.abs(ref.imag).max() < 1e-13 * scale
        np.testing.assert_allclose(gen.cosserat(C, F, kappa, B, k, rho, j), ref.real, rtol=0, atol=1e-13 * scale)


def test_generated_wrapper_checks_shapes():
    C, F, kappa, B = spd(6, 10.0), rng.standard_normal((3, 6)), spd(3, 5.0), spd(9, 1.0)
    k = rng.uniform(-1, 1, (4, 3))
    out = gen.cosserat(C, F, kappa, B, k, RHO, 0.1)
    assert out.shape == (4, 6, 6)
    with pytest.raises(ValueError, match="F must have shape"):
        gen.cosserat(C, F.T, kappa, B, k, RHO, 0.1)
    with pytest.raises(ValueError, match="B must have shape"):
        gen.cosserat(C, F, kappa, B[:8, :8], k, RHO, 0.1)


def sc_hand(k_n, k_s, G_, G_t, d=1.0):
    """The hand constants of the simple cubic lattice (module docstring)."""
    R = d / 2
    C = np.zeros((6, 6))
    C[:3, :3] = np.eye(3) * k_n / d
    C[3:, 3:] = np.eye(3) * k_s / (2 * d)
    B = np.zeros((9, 9))
    for a in range(3):
        n = np.eye(3)[a]
        D = G_t * np.outer(n, n) + (G_ - k_s * R**2) * (np.eye(3) - np.outer(n, n))
        for i in range(3):
            for kk in range(3):
                B[3 * i + a, 3 * kk + a] = D[i, kk] / d
    return C, (2 * k_s / d) * np.eye(3), B


def test_simple_cubic_constants_by_hand():
    c = c3.identify_cosserat_3d(simple_cubic(1, 1, 1), k_n=KN, k_s=KS, G=G, G_t=GT, rho=RHO)
    C_hand, kappa_hand, B_hand = sc_hand(KN, KS, G, GT)
    # one sphere per cell (no fluctuation to solve for) and a few sparse products: a few hundred ulps of the
    # largest entry of each order
    tol = 1e3 * EPS
    np.testing.assert_allclose(c.kappa, kappa_hand, rtol=0, atol=tol * kappa_hand.max())
    np.testing.assert_allclose(c.C_M, C_hand, rtol=0, atol=tol * C_hand.max())
    np.testing.assert_allclose(c.B, B_hand, rtol=0, atol=tol * np.abs(B_hand).max())
    np.testing.assert_allclose(c.F, 0.0, atol=tol * kappa_hand.max())
    np.testing.assert_allclose(c.rho, RHO * np.pi / 6, rtol=tol)
    np.testing.assert_allclose(c.j, 2 / 5 * 0.5**2, rtol=tol)
    assert c.stable and c.residual < tol
    assert c.determined == ("kappa", "B", "rho", "j") and c.fitted == ("F", "C_M")


def test_simple_cubic_with_G_zero_is_refused_for_its_curvature_stiffness():
    """G = G_t = 0 on touching spheres: B = -K_s R^2 (I - n n) / d per axis (the hand value), indefinite."""
    sc = simple_cubic(1, 1, 1)
    with pytest.raises(ValueError, match="curvature stiffness B is not positive definite"):
        c3.identify_cosserat_3d(sc, k_n=KN, k_s=KS)
    c = c3.match_constants(condense(bloch_system(sc, k_n=KN, k_s=KS)))
    _, _, B_hand = sc_hand(KN, KS, 0.0, 0.0)
    np.testing.assert_allclose(c.B, B_hand, rtol=0, atol=1e3 * EPS * np.abs(B_hand).max())
    assert not c.stable and np.linalg.eigvalsh(c.B)[0] < 0
    # G above K_s R^2 but no twisting stiffness: B is singular on the twist of each axis, refused as well
    with pytest.raises(ValueError, match="curvature stiffness B"):
        c3.identify_cosserat_3d(sc, k_n=KN, k_s=KS, G=G, G_t=0.0)


def test_central_springs_only_are_refused_by_name():
    sc = simple_cubic(1, 1, 1)
    with pytest.raises(ValueError, match="no rotations"):
        c3.identify_cosserat_3d(sc, k_n=KN, k_s=0.0)
    with pytest.raises(ValueError, match="kappa = 0"):
        c3.identify_cosserat_3d(sc, k_n=KN, k_s=0.0, G=G)
    with pytest.raises(ValueError, match="spheres"):
        c3.identify_cosserat_3d(paper_assembly("A"), k_n=KN, k_s=KS, G=G)


def bloch_omega(bs, k):
    """Ascending omega [nd] rad/s of the dense generalised eigenproblem ``K(k) U = omega^2 M U``."""
    w2 = scipy.linalg.eigh(bs.K(k).toarray(), np.diag(bs.mass), eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None))


def test_rotational_cut_off_is_the_bloch_one_of_the_one_sphere_cell():
    """omega_r^2 = kappa / (rho j) against the three optical frequencies of K(0): K_ww = 2 K_s d^2 I per sphere
    (three contacts, each sliding by d w x n), I = 2/5 m R^2, so omega^2 = 20 K_s / m by hand as well."""
    sc = simple_cubic(1, 1, 1)
    bs = bloch_system(sc, k_n=KN, k_s=KS, G=G, G_t=GT, rho=RHO)
    c = c3.identify_cosserat_3d(bloch=bs, k_n=KN, k_s=KS)
    w, _ = c3.cosserat_omega_3d(c, np.zeros((1, 3)))
    ref = bloch_omega(bs, np.zeros(3))
    m = RHO * KG_PER_M3 * np.pi / 6
    # round-off of a 6x6 eigenproblem and of the identification: 1e3 ulps relative
    np.testing.assert_allclose(w[0, 3:], ref[3:], rtol=1e3 * EPS)
    np.testing.assert_allclose(w[0, 3:] ** 2, 20 * KS / m, rtol=1e3 * EPS)
    np.testing.assert_allclose(w[0, :3], 0.0, atol=1e-6 * w[0, 3])


@pytest.mark.parametrize("make, n_sph", [(lambda: simple_cubic(1, 1, 1), 1), (lambda: fcc(1, 1, 1), 4)])
def test_acoustic_branches_follow_the_bloch_ones_to_second_order(make, n_sph):
    """The continuum keeps the orders k^0..k^2 of the condensed matrix: the acoustic omega's relative error is
    O(k^2) (the next even order, k^4 in omega^2 against k^2), so halving k divides it by about 4."""
    bs = bloch_system(make(), k_n=KN, k_s=KS, G=G, G_t=GT, rho=RHO)
    c = c3.identify_cosserat_3d(bloch=bs, k_n=KN, k_s=KS)
    n = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    errs = []
    for kd in (0.1, 0.05):
        w, _ = c3.cosserat_omega_3d(c, kd * n[None])
        ref = bloch_omega(bs, kd * n)
        errs.append(np.abs(w[0, :3] - ref[:3]) / ref[:3])
        if n_sph == 1:       # no fluctuation: the rotational branches too, their error k^4 relative
            assert np.all(np.abs(w[0, 3:] - ref[3:]) / ref[3:] < kd**4)
    errs = np.array(errs)
    # the second-order term (k d)^2 times a constant of order 1, well below 1 % at k d = 0.1
    assert np.all(errs[0] < 1e-2), errs
    # the ratio of an O(k^2) error at k and k/2 is 4 up to its own O(k^2) change (a few per cent here)
    assert np.all((errs[0] / errs[1] > 3.5) & (errs[0] / errs[1] < 4.5)), errs


def test_condensation_is_the_schur_complement_to_second_order_on_fcc():
    """H(k) = E^T K V, V = E - Q (Q^H K Q)^-1 Q^H K E with an explicit M-orthogonal complement Q (dense), against
    H_0 + eps H_1 + eps^2 H_2: the difference falls at least as eps^3."""
    bs = bloch_system(fcc(1, 1, 1), k_n=KN, k_s=KS, G=G, G_t=GT, rho=RHO)
    cond = condense(bs)
    E = macro_fields(bs)
    assert E.shape == (bs.n_dofs, 6)
    Q = scipy.linalg.null_space((bs.mass[:, None] * E).T)
    n = np.array([0.3, -0.5, 0.81])
    n = n / np.linalg.norm(n)
    errs = []
    for eps in (0.04, 0.02):
        K = bs.K(eps * n).toarray()
        V = E - Q @ np.linalg.solve(Q.conj().T @ K @ Q, Q.conj().T @ K @ E)
        H = E.T @ K @ V
        Hexp = sum(eps**p * cond.at(p, n[None])[0] for p in range(3))
        errs.append(np.abs(H - Hexp).max() / np.abs(H).max())
    assert errs[1] < errs[0] / 6, errs      # order >= 2.6: the eps^3 (or eps^4) remainder
    assert errs[1] < 1e-3


@pytest.mark.parametrize("make", [lambda: simple_cubic(1, 1, 1), lambda: fcc(1, 1, 1)])
def test_cauchy_limit_equals_the_periodic_C_M(make):
    asm = make()
    c = c3.identify_cosserat_3d(asm, k_n=KN, k_s=KS, G=G, G_t=GT)
    CM = identify(asm, bc="periodic", tensors=("C_M",), k_n=KN, k_s=KS, G=G, G_t=GT).C_M
    bs = bloch_system(asm, k_n=KN, k_s=KS, G=G, G_t=GT)
    free = np.ones(bs.n_dofs, dtype=bool)
    free[:3] = False                                     # one sphere's translations pinned, as the factor
    cond = np.linalg.cond(bs.K(np.zeros(3)).real.toarray()[np.ix_(free, free)])
    # two solves with the pinned K_0 and a few products: 100 eps cond(K_0) relative to the largest entry
    np.testing.assert_allclose(c.cauchy, CM, rtol=0, atol=100 * EPS * cond * np.abs(CM).max())
    assert c.residual < 100 * EPS * cond


@pytest.mark.parametrize("small, large", [((simple_cubic, (1, 1, 1)), (simple_cubic, (2, 2, 2))),
                                          ((fcc, (1, 1, 1)), (fcc, (2, 1, 1)))])
def test_a_supercell_has_the_same_constants(small, large):
    c1 = c3.identify_cosserat_3d(small[0](*small[1]), k_n=KN, k_s=KS, G=G, G_t=GT)
    c2 = c3.identify_cosserat_3d(large[0](*large[1]), k_n=KN, k_s=KS, G=G, G_t=GT)
    scale = max(np.abs(c1.C_M).max(), np.abs(c1.kappa).max(), 1.0)
    for name in ("C_M", "F", "kappa", "B"):
        a, b = np.asarray(getattr(c1, name)), np.asarray(getattr(c2, name))
        # both are the same infinite crystal: only the round-off of two condensations (the brief's 1e-10)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-10 * scale, err_msg=name)
    np.testing.assert_allclose([c2.rho, c2.j], [c1.rho, c1.j], rtol=1e-12)


def test_refusals_omega_shapes_and_strict_json():
    c = c3.identify_cosserat_3d(fcc(1, 1, 1), k_n=KN, k_s=KS, G=G, G_t=GT)
    from dataclasses import replace

    with pytest.raises(ValueError, match="inertia"):
        c3.cosserat_omega_3d(replace(c, j=-0.1), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="energy"):
        c3.cosserat_omega_3d(replace(c, kappa=-np.eye(3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match=r"shape \[m, 3\]"):
        c3.cosserat_omega_3d(c, np.zeros((1, 2)))
    w, V = c3.cosserat_omega_3d(c, np.array([[0.3, 0.1, 0.0], [1.0, -2.0, 0.5]]))
    assert w.shape == (2, 6) and np.all(np.diff(w, axis=1) >= 0)
    np.testing.assert_allclose(np.einsum("mab,mac->mbc", V, V), np.broadcast_to(np.eye(6), (2, 6, 6)), atol=1e-14)
    doc = strict_json.loads(strict_json.dumps(c.to_dict()))
    assert doc["stable"] is True and len(doc["B"]) == 9 and len(doc["F"]) == 3 and len(doc["F"][0]) == 6


def test_the_curvature_projection_keeps_the_plane_wave_matrix():
    """B and (B_ijkl + B_ilkj)/2 give the same K_c(k) (the other part is a null Lagrangian for plane waves), and the
    projection of a contact sum D_ik l_j l_l leaves it unchanged."""
    C, F, kappa = spd(6, 10.0), rng.standard_normal((3, 6)), spd(3, 5.0)
    B = spd(9, 1.0)
    k = rng.uniform(-1, 1, (5, 3))
    Bs = c3.symmetrise_curvature(B)
    ref = gen.cosserat(C, F, kappa, B, k, RHO, 0.1)
    # the same sums in another order: a few ulps of the largest entry
    np.testing.assert_allclose(gen.cosserat(C, F, kappa, Bs, k, RHO, 0.1), ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    D, l = spd(3, 1.0), rng.standard_normal(3)
    Bc = np.einsum("ik,j,l->ijkl", D, l, l).reshape(9, 9)
    np.testing.assert_allclose(c3.symmetrise_curvature(Bc), Bc, rtol=0, atol=1e-15 * np.abs(Bc).max())


# ---- the model of the sphere studies and of `grainmech dispersion --models cosserat` -----------------------------

def test_study_3d_carries_the_cosserat_branches_and_their_validity():
    """On sc:1:1:1 (one sphere, no fluctuation) the model's six branches at k = 0 are 0 and the hand cut-off
    sqrt(20 K_s / m); its acoustic triple follows the dense Bloch branches of the same line to O(k^2)."""
    from grainmech.runtime.mechanics import wave_models_3d as w3

    r = w3.study_3d(simple_cubic(1, 1, 1), k_n=KN, k_s=KS, G=G, G_t=GT, rho=RHO, directions=[(1, 2, 3)], n_k=8,
                    models=("cosserat",))
    assert r["identified"]["cosserat"]["stable"] is True
    e = r["directions"][0]
    me = e["models"]["cosserat"]
    assert me["stable"] is True and me["fitted"] == ["F", "C_M"] and len(me["validity"]) == 2
    w = np.array(me["omega"])
    assert w.shape == (8, 6)
    m = RHO * KG_PER_M3 * np.pi / 6
    # the identification's and a 6x6 eigenproblem's round-off: 1e3 ulps relative to the cut-off
    np.testing.assert_allclose(w[0], [0, 0, 0] + [np.sqrt(20 * KS / m)] * 3, rtol=1e3 * EPS,
                               atol=1e-6 * np.sqrt(20 * KS / m))
    bs = bloch_system(simple_cubic(1, 1, 1), k_n=KN, k_s=KS, G=G, G_t=GT, rho=RHO)
    k1 = e["k"][1] * np.array(e["unit"])
    ref = bloch_omega(bs, k1)[:3]
    kd = e["k"][1]          # d = 1 mm
    # the O(k^2) relative error of the acoustic branches (the test above): (k d)^2 / 10 bounds it on this lattice
    assert np.all(np.abs(np.sort(w[1, :3]) - ref) / ref < kd**2 / 10)
    v = me["validity"][0]
    assert v["tol"] == 0.01 and v["k_per_mm"] is not None and v["k_per_mm"] >= e["k"][1]


def test_study_3d_refuses_the_cosserat_model_by_name_where_B_is_indefinite():
    from grainmech.runtime.mechanics import wave_models_3d as w3

    r = w3.study_3d(simple_cubic(1, 1, 1), k_n=KN, k_s=KS, directions=[(1, 0, 0)], n_k=4,
                    models=("cauchy", "cosserat"))
    why = r["identified"]["cosserat"]["refused"]
    assert "curvature stiffness B is not positive definite" in why
    me = r["directions"][0]["models"]["cosserat"]
    assert me == {"stable": False, "refused": why, "omega": None, "validity": None}
    assert r["directions"][0]["models"]["cauchy"]["validity"] is not None


@pytest.mark.parametrize("spec, G_", [("sc:1:1:1", "5"), ("bcc:1:1:1", "5"), ("fcc:1:1:1", "5"), ("spheres:64:3", "5"),
                                      ("fcc:1:1:1", "0")])
def test_cli_dispersion_models_cosserat_on_crystals_and_a_packing(capsys, spec, G_):
    """G = 5 kN mm is above K_s R^2 on every assembly (2.19 kN mm on the crystals, R = 0.5 mm; far more on the
    packing's R ~ 0.02 mm): stable; fcc at G = 0: refused for B by name, as sc by hand."""
    import json

    from grainmech.runtime.cli import main

    code = main(["dispersion", "--assembly", spec, "--G", G_, "--models", "cauchy,cosserat", "--direction", "1,1,0",
                 "--nk", "6", "--json"])
    out = capsys.readouterr().out
    assert code == 0
    r = json.loads(out)
    me = r["directions"][0]["models"]["cosserat"]
    ident = r["identified"]["cosserat"]
    if G_ == "0":
        assert "curvature stiffness B is not positive definite" in ident["refused"]
        assert me == {"stable": False, "refused": ident["refused"], "omega": None, "validity": None}
        return
    assert me["stable"] is True and np.shape(me["omega"]) == (6, 6) and len(me["validity"]) == 2
    assert ident["stable"] is True and len(ident["B"]) == 9


def test_the_documented_table_is_the_recorded_one():
    """docs/dispersion.md quotes docs/bench/cosserat_3d.json (written by tools/cosserat_3d.py): every row of the
    recorded table stands in the page as it is, and the crystals' recorded G* is the simple cubic hand value
    K_s R^2 (G = G_t: B's smallest eigenvalue min(G_t, G - K_s R^2) / d), to the bisection's 4 K_s R^2 / 2^30."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    doc = strict_json.loads((root / "docs" / "bench" / "cosserat_3d.json").read_text())
    page = (root / "docs" / "dispersion.md").read_text()
    rows = doc["markdown"].splitlines()[2:]
    assert len(rows) == 3 * len(doc["assemblies"]) and all(r in page for r in rows)
    sc = next(a for a in doc["assemblies"] if a["assembly"] == "sc:1:1:1")
    assert sc["G_star_over_K_s_R2"] == pytest.approx(1.0, abs=4 / 2**30 * 2)


def test_a_non_finite_condensation_is_an_error_and_a_disk_condensation_is_refused():
    from grainmech.errors import NonFiniteResultError
    from grainmech.runtime.mechanics.cosserat import Condensed

    H = {p: {(0, 0, 0): np.eye(6, dtype=complex)} for p in range(3)}
    H[2][(0, 0, 0)][4, 4] = np.nan
    with pytest.raises(NonFiniteResultError, match=r"cosserat_3d constants\['C_M'\] has .* non-finite"):
        c3.match_constants(Condensed(H=H, mass=np.ones(6), volume=1.0, diagnostics={"n_grains": 1}))
    with pytest.raises(ValueError, match="6 macro fields, got 3"):
        c3.match_constants(Condensed(H={}, mass=np.ones(3), volume=1.0))
