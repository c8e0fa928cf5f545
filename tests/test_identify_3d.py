"""identify() on sphere assemblies (conventions, "3-D discrete model"): C^M 6x6, C^m 9x9, A 27x27.

Independent expected values:
* the affine tensors of SC, BCC and FCC crystals as direct sums over their contacts, written
  below from eqs. (29)-(31) (``K_ik l_j l_l``, ``K_il J_jk J_mn``, ``G_pq e_ijp e_lmq l_k l_n``) with
  the Voigt / C^m / A index orders of the conventions spelled out by hand;
* the affine tensors of a random polydisperse assembly against the generated closed forms
  (``grainmech.generated.harmonics_3d``) at the measured fabric (``contacts.fabric_from_branches``);
* the relaxed periodic C^M of the Bravais crystals equal to the affine one (every site a centre
  of symmetry and S = sum n n isotropic: no net force or moment on a sphere under a uniform strain);
* the periodic C^M, C^m, A of diamond cubic (sites not centres of symmetry) against a dense
  Schur complement built below contact by contact, with a tangent frame of its own.
"""

import itertools
import json

import numpy as np
import pytest

from grainmech.runtime import cli
from grainmech.runtime.assembly import Assembly, from_spec
from grainmech.runtime.assembly.lattices import COORDINATION, bcc, cubic_crystal, diamond, fcc, simple_cubic
from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics.contacts import Contacts, find_contacts
from grainmech.runtime.mechanics.factor import FloppyModeError
from grainmech.runtime.mechanics.identify import identify

KN, KS, G, GT = 17.5, 8.75, 0.3, 0.12
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))                   # 11 22 33 23 13 12
PAIRS9 = VOIGT + ((2, 1), (2, 0), (1, 0))                                   # ... 32 31 21
TRIPLES = list(itertools.product(range(3), repeat=3))                       # 111 112 ... 333
EPS = np.zeros((3, 3, 3))
for (i, j, k), v in {(0, 1, 2): 1, (1, 2, 0): 1, (2, 0, 1): 1, (0, 2, 1): -1, (2, 1, 0): -1, (1, 0, 2): -1}.items():
    EPS[i, j, k] = v


def direct_sums(l, V, kn, ks, Gb, Gt):
    """C^M (6x6 Voigt), C^m (9x9), A = A^g + A^u (27x27) of eqs. (29)-(31) summed over branch vectors l [nc, 3]."""
    C = np.zeros((3,) * 4)
    Ag = np.zeros((3,) * 6)
    Au = np.zeros((3,) * 6)
    I = np.eye(3)
    for lc in l:
        n = lc / np.linalg.norm(lc)
        K = kn * np.outer(n, n) + ks * (I - np.outer(n, n))
        Gpq = Gb * (I - np.outer(n, n)) + Gt * np.outer(n, n)
        C += np.einsum("ik,j,l->ijkl", K, lc, lc)
        Ag += 0.25 * np.einsum("il,j,k,m,n->ijklmn", K, lc, lc, lc, lc)
        Au += np.einsum("pq,lmq,ijp,k,n->ijklmn", Gpq, EPS, EPS, lc, lc)
    C /= V
    Cs = (C + C.transpose(1, 0, 2, 3) + C.transpose(0, 1, 3, 2) + C.transpose(1, 0, 3, 2)) / 4
    CM = np.array([[Cs[a, b, c, d] for (c, d) in VOIGT] for (a, b) in VOIGT])
    Cm = np.array([[C[a, b, c, d] for (c, d) in PAIRS9] for (a, b) in PAIRS9])
    A = (Ag + Au) / V
    AA = np.array([[A[p + q] for q in TRIPLES] for p in TRIPLES])
    return CM, Cm, AA


@pytest.mark.parametrize("build", [simple_cubic, bcc, fcc])
def test_affine_tensors_of_cubic_crystals_are_the_direct_sums_of_eqs_29_31(build):
    asm = build(2, 2, 2, 1.3)
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    kind = asm.name.split()[0]
    assert c.n_contacts == COORDINATION[kind] * asm.n_grains // 2
    np.testing.assert_allclose(c.length, 1.3, rtol=1e-14)
    ident = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="affine")
    CM, Cm, A = direct_sums(c.l, asm.volume, KN, KS, G, GT)
    assert ident.C_M.shape == (6, 6) and ident.C_m.shape == (9, 9) and ident.A.shape == (27, 27)
    np.testing.assert_allclose(ident.C_M, CM, rtol=0, atol=1e-12 * np.abs(CM).max())
    np.testing.assert_allclose(ident.C_m, Cm, rtol=0, atol=1e-12 * np.abs(Cm).max())
    np.testing.assert_allclose(ident.A, A, rtol=0, atol=1e-12 * np.abs(A).max())


def test_fcc_affine_C_M_by_hand():
    # FCC, d = 1: 6 contacts per sphere counted once, n = (1, +-1, 0)/sqrt2 and permutations, V = 1/sqrt2 per
    # sphere. C_ijkl = sqrt2 sum K_ik n_j n_l: C_1111 = sum n1^2 (kn n1^2 + ks (1 - n1^2)) = 4 (kn + ks)/4;
    # C_1122 = C_2112 = (kn - ks) sum n1^2 n2^2 = (kn - ks)/2; C_2323 = sum n3^2 (kn n2^2 + ks (1 - n2^2))
    # = ks + (kn + ks)/2, C_3223 = (kn - ks)/2, so C_44 = (2 C_2323 + 2 C_3223)/4 = (kn + ks)/2
    ident = identify(fcc(2, 2, 2), k_n=KN, k_s=KS, bc="affine", tensors="C_M")
    r2 = np.sqrt(2.0)
    expected = np.zeros((6, 6))
    expected[:3, :3] = r2 * (KN - KS) / 2
    np.fill_diagonal(expected, [r2 * (KN + KS)] * 3 + [r2 * (KN + KS) / 2] * 3)
    np.testing.assert_allclose(ident.C_M, expected, rtol=0, atol=1e-12)


def _random_assembly(seed=0, n=120, box=5.0):
    rng = np.random.default_rng(seed)
    return Assembly(centres=rng.random((n, 3)) * box, radii=0.42 + 0.3 * rng.random(n), cell=np.eye(3) * box,
                    name="random spheres")


def test_affine_random_assembly_equals_the_generated_closed_forms_at_the_measured_fabric():
    from grainmech.generated import harmonics_3d as H
    from grainmech.runtime.mechanics.contacts import fabric_from_branches

    asm = _random_assembly()
    ident = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="affine")
    assert ident.diagnostics["rattlers"]          # the 3-contact rule removes some spheres here
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    keep = ~np.isin(c.a, ident.diagnostics["rattlers"]) & ~np.isin(c.b, ident.diagnostics["rattlers"])
    f = fabric_from_branches(c.l[keep], asm.volume)
    assert f.N_p == pytest.approx(ident.fabric.N_p, rel=1e-15)
    CM = H.C_M(KN, KS, 1.0, f.l2N_p, **f.coeffs_l2)
    Cm = H.C_m(KN, KS, 1.0, f.l2N_p, **f.coeffs_l2)
    A = H.A_g(KN, KS, 1.0, f.l4N_p, **f.coeffs_l4) + H.A_u(G, GT, 1.0, f.l2N_p, **f.coeffs_l2)
    for got, want in ((ident.C_M, CM), (ident.C_m, Cm), (ident.A, A)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    # and A^u alone (k_n only enters A^g): G != G_t is seen
    Au = identify(asm, k_n=KN, k_s=0.0, G=G, G_t=GT, bc="affine", tensors="A").A - \
        identify(asm, k_n=KN, k_s=0.0, bc="affine", tensors="A").A
    want = H.A_u(G, GT, 1.0, f.l2N_p, **f.coeffs_l2)
    np.testing.assert_allclose(Au, want, rtol=0, atol=1e-11 * np.abs(want).max())


@pytest.mark.parametrize("build", [simple_cubic, bcc, fcc])
def test_relaxed_periodic_C_M_of_bravais_crystals_equals_the_affine_one(build):
    asm = build(2, 2, 2)
    per = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="periodic", tensors="C_M")
    aff = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="affine", tensors="C_M")
    np.testing.assert_allclose(per.C_M, aff.C_M, rtol=0, atol=1e-11 * np.abs(aff.C_M).max())


def _frame(n):
    """The test's own tangent frame (not the module's): Gram-Schmidt from a fixed oblique vector."""
    v = np.array([0.31, -0.57, 0.76])
    t1 = v - (v @ n) * n
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def dense_periodic(asm, tensor, kn, ks, Gb, Gt):
    """Dense Schur complement of the periodic experiment, B and T written contact by contact from the conventions:
    q = (delta.n, delta.t1, delta.t2, theta.n, theta.t1, theta.t2), delta = du - (R_a w_a + R_b w_b) x n + imposed,
    theta = w_b - w_a + imposed; the first sphere's translations pinned."""
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    ng, nc = asm.n_grains, c.n_contacts
    nL = {"C_M": 6, "C_m": 9, "A": 27}[tensor]
    B = np.zeros((6 * nc, 6 * ng))
    T = np.zeros((6 * nc, nL))
    D = np.zeros(6 * nc)
    for m in range(nc):
        a, b, lv = c.a[m], c.b[m], c.l[m]
        n = lv / np.linalg.norm(lv)
        t1, t2 = _frame(n)
        Ra, Rb = asm.radii[a], asm.radii[b]
        for r, e in enumerate((n, t1, t2)):
            B[6 * m + r, 6 * a:6 * a + 3] -= e
            B[6 * m + r, 6 * b:6 * b + 3] += e
            # -(R w) x n . e = -R w . (n x e)
            B[6 * m + r, 6 * a + 3:6 * a + 6] -= Ra * np.cross(n, e)
            B[6 * m + r, 6 * b + 3:6 * b + 6] -= Rb * np.cross(n, e)
            B[6 * m + 3 + r, 6 * a + 3:6 * a + 6] -= e
            B[6 * m + 3 + r, 6 * b + 3:6 * b + 6] += e
        D[6 * m:6 * m + 6] = (kn, ks, ks, Gt, Gb, Gb)
        for L in range(nL):
            theta = np.zeros(3)
            if tensor == "C_M":
                e_ = np.zeros((3, 3))
                i, j = VOIGT[L]
                e_[i, j] = e_[j, i] = 1.0 if i == j else 0.5
                delta = e_ @ lv
            elif tensor == "C_m":
                g = np.zeros((3, 3))
                g[PAIRS9[L]] = 1.0
                delta = g @ lv
            else:
                psi = np.zeros((3, 3, 3))
                psi[TRIPLES[L]] = 1.0
                # the half-space rule: the first nonzero of (l3, l2, l1) positive
                first = next(x for x in (lv[2], lv[1], lv[0]) if abs(x) > 1e-9 * np.linalg.norm(lv))
                delta = np.sign(first) * np.einsum("ijk,j,k->i", psi, lv, lv) / 2
                theta = np.einsum("ijk,kjp,p->i", EPS, psi, lv)
            T[6 * m:6 * m + 3, L] = [delta @ e for e in (n, t1, t2)]
            T[6 * m + 3:6 * m + 6, L] = [theta @ e for e in (n, t1, t2)]
    Dm = np.diag(D)
    free = np.ones(6 * ng, dtype=bool)
    free[:3] = False
    Bf = B[:, free]
    K = Bf.T @ Dm @ Bf
    X = Bf.T @ Dm @ T
    return (T.T @ Dm @ T - X.T @ np.linalg.solve(K, X)) / asm.volume


@pytest.mark.parametrize("tensor", ["C_M", "C_m", "A"])
def test_periodic_diamond_cubic_against_a_dense_schur_complement(tensor):
    asm = diamond(1, 1, 1)
    ident = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="periodic", tensors=tensor)
    want = dense_periodic(asm, tensor, KN, KS, G, GT)
    got = ident.tensor(tensor)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())
    if tensor == "C_M":
        aff = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="affine", tensors="C_M").C_M
        # the tetrahedral sites relax: C_44 drops below the affine value (C_11 and C_12 stay: a hydrostatic or
        # uniaxial cubic strain leaves every site in equilibrium by symmetry)
        assert got[3, 3] < aff[3, 3] * (1 - 1e-3)
        assert np.linalg.eigvalsh(got).min() > 0


@pytest.mark.parametrize("bc", ["periodic", "affine", "paper"])
def test_energy_method_equals_condensation(bc):
    asm = diamond(1, 1, 1) if bc != "paper" else fcc(3, 3, 3)
    kw = dict(k_n=KN, k_s=KS, G=G, G_t=GT, bc=bc)
    cond = identify(asm, **kw)
    en = identify(asm, method="energy", **kw)
    for t in ("C_M", "C_m", "A"):
        a, b = cond.tensor(t), en.tensor(t)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-10 * np.abs(a).max())
    M = cond.C_M
    np.testing.assert_allclose(M, M.T, atol=1e-13 * np.abs(M).max())
    assert np.linalg.eigvalsh(M).min() > 0
    assert en.diagnostics["tensors"]["A"]["energy_method"]["n_unknowns"] == 378


def test_paper_mode_C_M_of_fcc_equals_the_affine_one_and_anchors_are_reported():
    # 3x3x3 cells: spheres on the faces cross the edge (boundary), the next layer are neighbours, a core is free;
    # a Bravais lattice is in equilibrium under the affine field, so fixing the boundary changes nothing
    asm = fcc(3, 3, 3)
    pap = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="paper")
    aff = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="affine", tensors="C_M")
    info = pap.diagnostics["tensors"]["C_m"]
    assert info["n_boundary"] > 0 and info["n_neighbours"] > 0 and info["n_free_grains"] > 0
    assert info["anchor_rule"] == "shortest" and "anchor_sensitivity" in info
    np.testing.assert_allclose(pap.C_M, aff.C_M, rtol=0, atol=1e-11 * np.abs(aff.C_M).max())
    assert pap.A.shape == (27, 27) and np.all(np.isfinite(pap.A))


def _three_spheres(l1, l2):
    """Sphere 0 touching spheres 1 and 2 (branches from them l1, l2, equal lengths); 1, 2 boundary."""
    x0 = np.array([5.0, 5.0, 5.0])
    x = np.array([x0, x0 - l1, x0 - l2])
    r = np.full(3, np.linalg.norm(l1) / 2)
    c = find_contacts(x, r, np.eye(3) * 10.0)
    from grainmech.runtime.mechanics.stiffness import contact_stiffness

    k = contact_stiffness(c.n_contacts, KN, KS, dim=3)
    # build the system without the rattler rule (a three-sphere toy): contacts and frame are what matter here
    s = ex.System(contacts=c, stiffness=k, centres=x, radii=r, volume=1000.0, rattlers=np.zeros(0, dtype=np.int64),
                  rotations=True, dofs=np.arange(18), B=None, D=None, S=None)
    return ex.anchor_branches(s, np.array([False, True, True]), np.array([True, False, False]))


def test_anchor_ties_in_3d_take_the_smallest_polar_angle_then_the_smallest_azimuth():
    r2 = np.sqrt(0.5)
    # equal lengths: (r2, 0, r2) has polar angle 45 deg, (0, r2, -r2)... 135 deg -> the first
    l0 = _three_spheres(np.array([0.0, r2, -r2]), np.array([r2, 0.0, r2]))[0]
    np.testing.assert_allclose(l0, [r2, 0.0, r2])
    # same polar angle (90 deg): azimuths 90 and 180 deg -> 90 deg, whatever the round-off of the positions
    l0 = _three_spheres(np.array([-1.0, 0.0, 0.0]), np.array([0.0, 1.0, 1e-17]))[0]
    np.testing.assert_allclose(l0, [0.0, 1.0, 0.0], atol=1e-12)


def test_orientation_half_space_rule():
    l = np.array([[0, 0, 1], [0, 0, -1], [0, 1, 0], [0, -1, 0], [1, 0, 0], [-1, 0, 0], [5, -3, 1e-12]], float)
    np.testing.assert_array_equal(ex.orientation_sign(l, "upper"), [1, -1, 1, -1, 1, -1, -1])
    np.testing.assert_array_equal(ex.orientation_sign(l, "right"), [1, -1, -1, 1, 1, -1, 1])


def test_G_zero_A_sees_only_psi_symmetric_in_jk():
    ident = identify(fcc(1, 1, 1), k_n=KN, k_s=KS, bc="periodic", tensors="A")   # not bipartite: no gear mode
    info = ident.diagnostics["tensors"]["A"]["identifiable"]
    assert info["n_independent"] == 171 and info["max_duplicate_mismatch"] < 1e-12
    assert np.linalg.matrix_rank(ident.A, tol=1e-9 * np.abs(ident.A).max()) <= 18


def test_spec_strings_build_the_crystals():
    for spec, n in (("sc:2:3:1", 6), ("bcc:2:2:2", 16), ("fcc:1:1:2:2.5", 8)):
        asm = from_spec(spec)
        assert asm.dim == 3 and asm.n_grains == n
    assert from_spec("fcc:1:1:2:2.5").radii[0] == 1.25
    with pytest.raises(ValueError, match="NZ must be an integer"):
        from_spec("sc:2:2:x")
    with pytest.raises(ValueError, match="positive integer"):
        from_spec("bcc:0:1:1")
    with pytest.raises(ValueError, match="unknown cubic lattice"):
        cubic_crystal("hcp", 1, 1, 1)


def test_k_ns_with_a_3d_assembly_is_a_clear_error():
    with pytest.raises(ValueError, match="k_ns must be 0 for the 3-D assembly"):
        identify(fcc(1, 1, 1), k_n=KN, k_s=KS, k_ns=1.0)
    with pytest.raises(ValueError, match="G_t .* is for 3-D assemblies"):
        from grainmech.runtime.assembly import hexagonal

        identify(hexagonal(2, 2), k_n=KN, k_s=KS, G_t=0.1)


def test_no_contacts_is_a_clear_error():
    asm = Assembly(centres=np.array([[0.5, 0.5, 0.5], [3.0, 3.0, 3.0]]), radii=np.full(2, 0.4), cell=np.eye(3) * 5)
    with pytest.raises(ValueError, match="has no contacts"):
        identify(asm, k_n=KN, k_s=KS)


def test_frictionless_simple_cubic_is_floppy():
    # central forces only: a row of spheres slides across its own contacts at no energy
    with pytest.raises(FloppyModeError, match="floppy"):
        identify(simple_cubic(2, 2, 2), k_n=KN, k_s=0.0, bc="periodic", tensors="C_M")


def test_a_sheet_spanning_two_directions_is_a_floppy_cell():
    # one square layer of spheres (4 contacts each) in a tall cell: the network spans 2 directions, not 3
    sq = simple_cubic(2, 2, 1)
    asm = Assembly(centres=sq.centres + [0.0, 0.0, 1.0], radii=sq.radii, cell=np.diag([2.0, 2.0, 5.0]))
    with pytest.raises(FloppyModeError, match="in 2 direction\\(s\\), not 3"):
        identify(asm, k_n=KN, k_s=KS, G=G, bc="periodic", tensors="C_M")


def test_rolling_gear_modes_of_a_bipartite_crystal_without_rotational_stiffness_are_floppy():
    # diamond is bipartite: w on one sublattice, -w on the other rolls every contact without sliding
    # (delta = -(R w - R w) x n = 0) and only theta = -2 w, which G = G_t = 0 does not resist
    with pytest.raises(FloppyModeError, match="floppy mode"):
        identify(diamond(1, 1, 1), k_n=KN, k_s=KS, bc="periodic", tensors="C_M")
    assert np.all(np.isfinite(identify(diamond(1, 1, 1), k_n=KN, k_s=KS, G=G, bc="periodic", tensors="C_M").C_M))


def test_memory_estimate_of_spheres_with_superlu_follows_its_benchmark_rows(monkeypatch):
    import importlib.util

    from grainmech.errors import RefusedError
    from grainmech.runtime.assembly import limits

    # docs/bench/identify_3d.json, solver='splu': C^M 0.488 GB at 1303 spheres, 1.589 GB at 2770 (5x CHOLMOD's 0.297)
    for n, peak in ((1303, 0.488e9), (2770, 1.589e9)):
        assert peak <= limits.identify_bytes(n, dim=3, solver="splu") <= 1.5 * peak
    # 'auto' is SuperLU where scikit-sparse is not installed, and is estimated as such
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "sksparse" else real(name, *a))
    assert limits.identify_bytes(10_427, dim=3) == limits.identify_bytes(10_427, dim=3, solver="splu")
    limits.check_grains(10_427, "test", memory=16 * 2**30, dim=3, solver="cholmod")
    with pytest.raises(RefusedError, match=r"with SuperLU, growing as N\^1.55; CHOLMOD \(pip install '.\[fast\]'\)"):
        limits.check_grains(10_427, "test", memory=8 * 2**30, dim=3)


def test_cli_identify_prints_3d_matrices_as_json(capsys):
    assert cli.main(["identify", "--assembly", "fcc:1:1:1", "--k-n", "17.5", "--k-s", "8.75", "--G", "0.3",
                     "--G-t", "0.1", "--bc", "affine", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert np.array(doc["C_M"]).shape == (6, 6) and np.array(doc["A"]).shape == (27, 27)
    C11 = np.sqrt(2.0) * (17.5 + 8.75)
    assert doc["C_M"][0][0] == pytest.approx(C11, rel=1e-12)


@pytest.mark.parametrize("solver", ["splu", "cholmod"])
def test_both_solvers_give_the_dense_result(solver):
    from grainmech.runtime.mechanics.factor import cholmod_available

    if solver == "cholmod" and not cholmod_available():
        pytest.skip("scikit-sparse (CHOLMOD) not installed")
    asm = diamond(1, 1, 1)
    got = identify(asm, k_n=KN, k_s=KS, G=G, G_t=GT, bc="periodic", tensors="C_M", solver=solver)
    assert got.diagnostics["solver"] == [solver]
    want = dense_periodic(asm, "C_M", KN, KS, G, GT)
    np.testing.assert_allclose(got.C_M, want, rtol=0, atol=1e-10 * np.abs(want).max())


def test_memory_estimate_of_spheres_follows_the_benchmark_and_refuses_1e5_on_16_gb():
    from grainmech.errors import RefusedError
    from grainmech.runtime.assembly import limits

    # docs/bench/identify_3d.json (CHOLMOD): 1.53 GB at 10 427 spheres (all three tensors), C^M 2.72 GB at 18 669 and
    # 7.46 GB at 40 462; the estimate is at or above each, and within 1.5x of it
    for n, peak in ((10_427, 1.53e9), (18_669, 2.72e9), (40_462, 7.46e9)):
        assert peak <= limits.identify_bytes(n, dim=3, solver="cholmod") <= 1.5 * peak
    assert limits.identify_bytes(10_000, dim=2) == 10_000 * limits.BYTES_PER_GRAIN      # 2-D unchanged
    limits.check_grains(10_427, "test", memory=16 * 2**30, dim=3, solver="cholmod")
    with pytest.raises(RefusedError, match="spheres needs about"):
        limits.check_grains(102_600, "test", memory=16 * 2**30, dim=3)
    # without a factor (solver='cg') the estimate is linear: 0.29 GB measured at 10 427 spheres (VmHWM)
    assert 0.29e9 <= limits.identify_bytes(10_427, dim=3, solver="cg") < 1e9
    limits.check_grains(102_600, "test", memory=16 * 2**30, dim=3, solver="cg")
    with pytest.raises(RefusedError, match="solver='cg' needs 30 kB per sphere"):
        limits.check_grains(102_600, "test", memory=16 * 2**30, dim=3, solver="cholmod")
