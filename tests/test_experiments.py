"""The experiments of Section 3.2 (eqs. 25-27) in the paper / periodic / affine modes.

Independent references: tests/reference_experiments.py (written from eqs. 3-5, 19, 25-27 and the
conventions' kinematics, brute-force contacts, relaxation by dense least squares), on small random
periodic packings with K_ns != 0 and G > 0 as well as on lattices; the direct sums of eqs. (14)-(16)
for the affine mode; hand-derived lattice facts.
"""

import numpy as np
import pytest

from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics import factor
from grainmech.runtime.assembly import Assembly, hexagonal, paper_assembly
from grainmech.runtime.mechanics.contacts import Contacts, find_contacts
from grainmech.runtime.mechanics.stiffness import contact_stiffness

import reference_experiments as reference

E2 = np.array([[0.0, 1.0], [-1.0, 0.0]])   # e_12 = 1, e_21 = -1


def vacancy_lattice(nx, ny, vacancies, d=1.0):
    h = hexagonal(nx, ny, d)
    keep = np.ones(h.n_grains, dtype=bool)
    keep[list(vacancies)] = False
    return Assembly(centres=h.centres[keep], radii=h.radii[keep], cell=h.cell)


def system_of(asm, kn=17.5, ks=8.75, kns=0.0, G=0.0, paper=False, contacts=None):
    c = find_contacts(asm.centres, asm.radii, asm.cell) if contacts is None else contacts
    k = contact_stiffness(c.n_contacts, kn, ks, kns, G)
    return ex.build_system(asm.centres, asm.radii, asm.area, c, k,
                           boundary=asm.boundary if paper else None,
                           anchor_branch=asm.anchor_branch if paper else None)


def identify_M(system, tensor, bc, solver="splu"):
    exp = ex.make_experiment(system, tensor, bc)
    return ex.condensation(system, exp, factor.FactorCache(system, solver).get(exp))


# ---- independent reference (tests/reference_experiments.py) -----------------------------------

def random_cell(nx=4, ny=4, seed=7):
    """A small random periodic packing: a hexagonal nx x ny cell with every centre moved by ~0.01 d
    and every radius grown by 0-3 %: overlapping polydisperse disks, no symmetry left to hide a sign."""
    h = hexagonal(nx, ny)
    rng = np.random.default_rng(seed)
    frac = np.linalg.solve(h.cell, (h.centres + 0.01 * rng.standard_normal((nx * ny, 2))).T).T % 1.0
    return Assembly(centres=frac @ h.cell.T, radii=h.radii * (1.0 + 0.03 * rng.random(nx * ny)), cell=h.cell)


CASES = {   # assembly, (k_n, k_s, k_ns, G)
    "random 4x4, K_ns and G": (random_cell, (17.5, 8.75, 2.0, 0.7)),
    "random 4x4 seed 3, K_ns < 0": (lambda: random_cell(seed=3), (17.5, 8.75, -3.0, 0.2)),
    "vacancies 4x4, K_ns = G = 0": (lambda: vacancy_lattice(4, 4, [5, 10]), (17.5, 8.75, 0.0, 0.0)),
    # K_s = K_ns = 0 with G > 0: rotations carry stiffness only through theta, a uniform spin is free
    "random 4x4, K_s = 0, G > 0": (random_cell, (17.5, 0.0, 0.0, 0.5)),
}


@pytest.mark.parametrize("tensor", ["C_M", "C_m", "A"])
@pytest.mark.parametrize("bc", ["periodic", "paper", "affine"])
@pytest.mark.parametrize("case", list(CASES))
def test_experiments_match_the_independent_reference(case, bc, tensor):
    make, (kn, ks, kns, G) = CASES[case]
    asm = make()
    M = identify_M(system_of(asm, kn, ks, kns, G), tensor, bc)
    ref = reference.relaxed_M(asm, tensor, bc, kn, ks, kns, G)
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(M, ref, rtol=0, atol=1e-10 * scale)
    if bc == "periodic":
        # the relaxation matters here (so the comparison exercises the solver)
        aff = reference.relaxed_M(asm, tensor, "affine", kn, ks, kns, G)
        assert np.max(np.abs(aff - M)) > 1e-3 * scale


def test_sign_of_theta_in_eq5_is_visible_on_a_random_packing():
    # The sign of theta = e_3jk psi_kj,p l_p (eq. 5) changes the periodic A when G > 0 and K_ns != 0 on a
    # packing without symmetry: flipping it in the reference moves A by ~1e-2 relative, so the comparison
    # above (1e-10) tells the two signs apart; the code follows the printed sign.
    asm = random_cell()
    kn, ks, kns, G = CASES["random 4x4, K_ns and G"][1]
    printed = reference.relaxed_M(asm, "A", "periodic", kn, ks, kns, G)
    flipped = reference.relaxed_M(asm, "A", "periodic", kn, ks, kns, G, eq5_sign=-1.0)
    scale = np.max(np.abs(printed))
    assert np.max(np.abs(flipped - printed)) > 1e-3 * scale
    M = identify_M(system_of(asm, kn, ks, kns, G), "A", "periodic")
    np.testing.assert_allclose(M, printed, rtol=0, atol=1e-10 * scale)


def test_orientation_rule_of_the_periodic_A_is_visible_on_a_random_packing():
    asm = random_cell()
    kn, ks, kns, G = CASES["random 4x4, K_ns and G"][1]
    system = system_of(asm, kn, ks, kns, G)
    refs = {}
    for rule in ("upper", "right"):
        exp = ex.make_experiment(system, "A", "periodic", orientation=rule)
        M = ex.condensation(system, exp, factor.FactorCache(system, "splu").get(exp))
        refs[rule] = reference.relaxed_M(asm, "A", "periodic", kn, ks, kns, G, half_plane=rule)
        np.testing.assert_allclose(M, refs[rule], rtol=0, atol=1e-10 * np.max(np.abs(refs[rule])))
    # the convention matters (docs/experiments.md: tens of percent)
    assert np.max(np.abs(refs["right"] - refs["upper"])) > 1e-2 * np.max(np.abs(refs["upper"]))


# ---- affine mode = eqs. (14)-(16) summed over contacts ------------------------------------------

def test_affine_mode_equals_direct_sums_of_eqs_14_16():
    asm = vacancy_lattice(4, 4, [3, 9])
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    rng = np.random.default_rng(4)
    kn = 10 + 10 * rng.random(c.n_contacts)
    ks = 8 * rng.random(c.n_contacts)
    kns = 0.3 * np.sqrt(kn * ks) * rng.uniform(-1, 1, c.n_contacts)
    G = rng.random(c.n_contacts)
    system = ex.build_system(asm.centres, asm.radii, asm.area, c, contact_stiffness(c.n_contacts, kn, ks, kns, G))
    V = asm.area
    C = np.zeros((2,) * 4)
    A = np.zeros((2,) * 6)
    for k in range(c.n_contacts):
        l = c.l[k]
        n = l / np.linalg.norm(l)
        s = np.array([-n[1], n[0]])
        K = kn[k] * np.outer(n, n) + ks[k] * np.outer(s, s) + kns[k] * (np.outer(n, s) + np.outer(s, n))  # eq. (19)
        J = np.outer(l, l) / 2
        C += np.einsum("ik,j,l->ijkl", K, l, l) / V                                       # eqs. (14)-(15)
        A += (np.einsum("il,mn,jk->ijklmn", K, J, J)
              + G[k] * np.einsum("ij,lm,k,n->ijklmn", E2, E2, l, l)) / V                 # eq. (16), 2-D
    np.testing.assert_allclose(identify_M(system, "C_M", "affine"), reference.matrix_form(C, "C_M"), atol=1e-12)
    np.testing.assert_allclose(identify_M(system, "C_m", "affine"), reference.matrix_form(C, "C_m"), atol=1e-12)
    np.testing.assert_allclose(identify_M(system, "A", "affine"), reference.matrix_form(A, "A"), atol=1e-12)


# ---- patch tests ---------------------------------------------------------------------------------

def test_uniform_strain_of_perfect_lattice_leaves_grains_at_affine_positions():
    # on a perfect lattice every grain is a centre of symmetry: the affine field is in equilibrium
    # (with K_ns != 0 it is not: the normal forces then carry shear, and all grains spin together)
    system = system_of(hexagonal(4, 4), 17.5, 8.75, 0.0, 0.3)
    exp = ex.make_experiment(system, "C_M", "periodic")
    u = ex.fields(system, exp, factor.FactorCache(system, "splu").get(exp), np.eye(3))
    assert np.max(np.abs(u)) < 1e-12


def test_periodic_rigid_rotation_stores_no_energy_and_grains_spin_with_it():
    # gamma = omega [[0, -1], [1, 0]]: a rigid rotation; touching disks relax by w = omega (no energy)
    system = system_of(vacancy_lattice(4, 4, [5, 10]), 17.5, 8.75, 0.0, 0.4)
    exp = ex.make_experiment(system, "C_m", "periodic")
    fac = factor.FactorCache(system, "splu").get(exp)
    omega = 0.01
    lam = np.array([[0.0], [0.0], [-omega], [omega]])          # (g11, g22, g12, g21)
    assert abs(ex.energies(system, exp, fac, lam)[0]) < 1e-16
    u = ex.fields(system, exp, fac, lam)[:, 0].reshape(-1, 3)
    np.testing.assert_allclose(u[:, 2], omega, atol=1e-13)


@pytest.mark.parametrize("bc", ["periodic", "paper", "affine"])
def test_energy_is_quadratic_in_the_load(bc):
    asm = vacancy_lattice(8, 8, [18, 27, 45])
    system = system_of(asm, 17.5, 8.75, 0.5, 0.2)
    exp = ex.make_experiment(system, "A", bc)
    fac = factor.FactorCache(system, "splu").get(exp)
    lam = np.random.default_rng(0).standard_normal((8, 1))
    W1 = ex.energies(system, exp, fac, lam)[0]
    W3 = ex.energies(system, exp, fac, -3.0 * lam)[0]
    assert W1 > 0
    np.testing.assert_allclose(W3, 9.0 * W1, rtol=1e-12)


def test_paper_C_M_lies_between_periodic_and_affine():
    # more prescribed DOFs -> stiffer: periodic <= paper <= affine (as quadratic forms)
    asm = vacancy_lattice(8, 8, [18, 27, 45])
    system = system_of(asm)
    Ms = {bc: identify_M(system, "C_M", bc) for bc in ("periodic", "paper", "affine")}
    assert np.linalg.eigvalsh(Ms["affine"] - Ms["paper"]).min() > -1e-10
    assert np.linalg.eigvalsh(Ms["paper"] - Ms["periodic"]).min() > -1e-10
    exp = ex.make_experiment(system, "C_M", "paper")
    assert exp.info["n_free_grains"] > 0


# ---- invariances ---------------------------------------------------------------------------------

def _tile(asm, rx, ry):
    a1, a2 = asm.cell[:, 0], asm.cell[:, 1]
    x = np.concatenate([asm.centres + i * a1 + j * a2 for i in range(rx) for j in range(ry)])
    return Assembly(centres=x, radii=np.tile(asm.radii, rx * ry), cell=asm.cell @ np.diag([rx, ry]))


@pytest.mark.parametrize("tensor", ["C_M", "C_m", "A"])
def test_periodic_result_unchanged_by_repeating_the_cell_and_renumbering(tensor):
    asm = vacancy_lattice(2, 4, [0])
    kw = dict(kn=17.5, ks=8.75, kns=1.0, G=0.3)
    M1 = identify_M(system_of(asm, **kw), tensor, "periodic")
    big = _tile(asm, 2, 2)
    M2 = identify_M(system_of(big, **kw), tensor, "periodic")
    perm = np.random.default_rng(5).permutation(big.n_grains)
    shuffled = Assembly(centres=big.centres[perm], radii=big.radii[perm], cell=big.cell)
    M3 = identify_M(system_of(shuffled, **kw), tensor, "periodic")
    scale = np.max(np.abs(M1))
    np.testing.assert_allclose(M2, M1, atol=1e-10 * scale)
    np.testing.assert_allclose(M3, M1, atol=1e-10 * scale)


def test_default_anchor_rule_reproduces_the_paper_anchors_of_B_and_C():
    # Conventions: the branch vectors (d/2, sqrt3 d/2) and (d, 0) of B and C; the default rule
    # (shortest, smallest angle) picks them from the lattice alone.
    for name in "BC":
        asm = paper_assembly(name)
        bare = Assembly(centres=asm.centres, radii=asm.radii, cell=asm.cell, boundary=asm.boundary)
        for tensor in ("C_m", "A"):
            np.testing.assert_allclose(identify_M(system_of(bare, paper=True), tensor, "paper"),
                                       identify_M(system_of(asm, paper=True), tensor, "paper"), atol=1e-12)
        s = system_of(bare, paper=True)
        b, nb = ex.boundary_sets(s)
        l0 = ex.anchor_branches(s, b, nb)
        np.testing.assert_allclose(l0[nb], asm.anchor_branch[nb], atol=1e-12)


def test_paper_mode_with_default_rules_is_independent_of_grain_numbering():
    asm = vacancy_lattice(8, 8, [18, 27, 45])
    perm = np.random.default_rng(2).permutation(asm.n_grains)
    shuffled = Assembly(centres=asm.centres[perm], radii=asm.radii[perm], cell=asm.cell)
    for tensor in ("C_M", "C_m", "A"):
        for rule in ("shortest", "longest"):
            s1, s2 = system_of(asm), system_of(shuffled)
            e1, e2 = ex.make_experiment(s1, tensor, "paper", rule), ex.make_experiment(s2, tensor, "paper", rule)
            M1 = ex.condensation(s1, e1, factor.FactorCache(s1, "splu").get(e1))
            M2 = ex.condensation(s2, e2, factor.FactorCache(s2, "splu").get(e2))
            np.testing.assert_allclose(M2, M1, atol=1e-10 * np.max(np.abs(M1)))


def test_longest_rule_differs_from_default_on_monodisperse_lattice():
    s = system_of(vacancy_lattice(8, 8, [18, 27, 45]))
    b, nb = ex.boundary_sets(s)
    short, long_ = ex.anchor_branches(s, b, nb, "shortest"), ex.anchor_branches(s, b, nb, "longest")
    assert np.all(np.isfinite(short[nb])) and np.all(np.isnan(short[~nb]))
    assert np.any(np.abs(short[nb] - long_[nb]) > 1e-9)


# ---- load-bearing set, floppy modes, factors -----------------------------------------------------

def test_rattler_is_removed_and_does_not_change_the_result():
    base = vacancy_lattice(4, 4, [5])
    vac_site = hexagonal(4, 4).centres[5]
    # a small disk inside the vacancy touching exactly one neighbour (at distance 1 - 0.3 = 0.5 + 0.2)
    nb = hexagonal(4, 4).centres[4]
    x = vac_site + 0.3 * (nb - vac_site) / np.linalg.norm(nb - vac_site)
    asm = Assembly(centres=np.vstack([base.centres, x]), radii=np.append(base.radii, 0.2), cell=base.cell)
    s = system_of(asm)
    assert s.rattlers.tolist() == [asm.n_grains - 1]
    assert not np.any(np.isin(s.dofs // 3, s.rattlers))
    for tensor in ("C_M", "A"):
        np.testing.assert_allclose(identify_M(s, tensor, "periodic"), identify_M(system_of(base), tensor, "periodic"),
                                   atol=1e-10)


def test_chain_has_a_floppy_mode_and_raises():
    n = 6
    chain = Assembly(centres=np.c_[np.arange(n) + 0.5, np.full(n, 2.0)], radii=np.full(n, 0.5),
                     cell=np.diag([float(n), 5.0]))
    for ks in (0.0, 8.75):           # transverse mode / counter-rotating gear mode
        s = system_of(chain, ks=ks)
        assert s.rattlers.size == 0
        exp = ex.make_experiment(s, "C_M", "periodic")
        for solver in ["splu"] + (["cholmod"] if factor.cholmod_available() else []):
            with pytest.raises(factor.FloppyModeError, match="floppy mode.*") as info:
                factor.FactorCache(s, solver).get(exp)
            assert "grain(s)" in str(info.value)


def test_rotations_dropped_without_shear_or_moment_stiffness():
    # K_s = G = 0: affine = relaxed on the perfect lattice = eq. (35) with k_s = 0, l^2 N_p = 2 sqrt 3
    s = system_of(hexagonal(2, 4), kn=17.5, ks=0.0)
    assert not s.rotations and s.dofs.size == 2 * s.n_grains
    kn = 17.5
    ref = 2 * np.sqrt(3) / 8 * np.array([[3 * kn, kn, 0], [kn, 3 * kn, 0], [0, 0, kn]])
    np.testing.assert_allclose(identify_M(s, "C_M", "periodic"), ref, atol=1e-12)


def test_experiments_sharing_a_partition_share_one_factor():
    s = system_of(vacancy_lattice(8, 8, [18, 27, 45]))
    for bc in ("periodic", "paper"):
        cache = factor.FactorCache(s, "splu")
        for tensor in ("C_M", "C_m", "A"):
            cache.get(ex.make_experiment(s, tensor, bc))
        assert len(cache.factors) == 1


@pytest.mark.skipif(not factor.cholmod_available(), reason="scikit-sparse not installed")
def test_cholmod_and_splu_agree():
    s = system_of(vacancy_lattice(8, 8, [18, 27, 45]), kns=1.0, G=0.2)
    for bc in ("periodic", "paper"):
        exp = ex.make_experiment(s, "A", bc)
        M1 = ex.condensation(s, exp, factor.FactorCache(s, "splu").get(exp))
        M2 = ex.condensation(s, exp, factor.FactorCache(s, "cholmod").get(exp))
        np.testing.assert_allclose(M2, M1, atol=1e-11 * np.max(np.abs(M1)))


def test_unknown_names_are_rejected():
    s = system_of(hexagonal(2, 2))
    with pytest.raises(ValueError, match="C_M, C_m, A"):
        ex.make_experiment(s, "C_x", "paper")
    with pytest.raises(ValueError, match="paper, periodic, affine"):
        ex.make_experiment(s, "C_M", "free")
    with pytest.raises(ValueError, match="shortest, longest"):
        ex.anchor_branches(s, *ex.boundary_sets(s), rule="middle")


def test_superlu_failing_on_a_huge_system_says_what_to_install(monkeypatch):
    """SuperLU's gstrf raises SystemError near 1e6 grains (performance notes); the Factor turns
    it into an error that names the size and the optional sparse Cholesky, not a bare SystemError."""
    import scipy.sparse.linalg as sla

    def boom(*a, **k):
        raise SystemError("gstrf was called with invalid arguments")

    monkeypatch.setattr(sla, "splu", boom)
    import scipy.sparse as sp

    K = sp.identity(7, format="csc") * 2.0
    with pytest.raises(factor.SuperLULimitError, match=r"7 free DOFs \(SystemError.*pip install '\.\[fast\]'"):
        factor.Factor(K, solver="splu")


@pytest.mark.parametrize("solver", ["splu"] + (["cholmod"] if factor.cholmod_available() else []))
def test_factor_keeps_the_callers_matrix_unless_told_to_overwrite_it(solver):
    """Factor holds one (scaled) copy of K_ff; by default the caller's K is untouched, with
    overwrite_K=True its arrays are scaled in place; both solve K x = b (checked by hand: K b_true)."""
    import scipy.sparse as sp

    rng = np.random.default_rng(3)
    A = sp.random(40, 40, density=0.1, random_state=4)
    K = sp.csc_matrix(A @ A.T + sp.diags(rng.uniform(1e-3, 1e3, 40)))
    x_true = rng.standard_normal((40, 3))
    b = K @ x_true
    K0 = K.copy()
    f = factor.Factor(K, solver=solver)
    assert (K != K0).nnz == 0
    np.testing.assert_allclose(f.solve(b), x_true, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f.K.toarray(), K0.toarray(), rtol=1e-14, atol=0)
    g = factor.Factor(K, solver=solver, overwrite_K=True)
    assert g.Ks.data is K.data or np.shares_memory(g.Ks.data, K.data)
    np.testing.assert_allclose(g.solve(b), x_true, rtol=1e-9, atol=1e-12)


def test_anchor_tie_break_wraps_angles_just_below_two_pi_to_zero():
    # docs/experiments.md: equal branches are broken by the smallest angle in [0, 2 pi); an angle that
    # rounds to 2 pi (a branch along +x with y = -1e-14) is angle 0.  Grain 0 is the neighbour of the
    # boundary grains 1 and 2 with branches of equal length.
    from types import SimpleNamespace

    def anchor(l1, l2):
        c = Contacts(a=np.array([1, 2]), b=np.array([0, 0]), shift=np.zeros((2, 2)), l=np.array([l1, l2]))
        s = SimpleNamespace(contacts=c, n_grains=3)
        return ex.anchor_branches(s, np.array([False, True, True]), np.array([True, False, False]))[0]

    below = [1.0, -1e-14]                                  # angle 2 pi - 1e-14: wraps to 0
    np.testing.assert_array_equal(anchor(below, [np.cos(0.5), np.sin(0.5)]), below)
    np.testing.assert_array_equal(anchor([np.cos(0.5), np.sin(0.5)], below), below)
    far = [np.cos(-0.5), np.sin(-0.5)]                     # angle 2 pi - 0.5: no wrap
    up = [np.cos(np.pi / 3), np.sin(np.pi / 3)]
    np.testing.assert_array_equal(anchor(far, up), up)


def test_condensation_with_both_prescribed_dofs_and_imposed_deformation():
    # q = B u + T lambda with u_p = P lambda: no built-in experiment has both P and T nonzero, but the
    # Schur complement must hold for any; compare with the energies of the relaxed fields (W = 1/2 l.M.l)
    asm = random_cell()
    system = system_of(asm, 17.5, 8.75, 2.0, 0.7)
    base = ex.make_experiment(system, "C_M", "paper")
    rng = np.random.default_rng(3)
    P = np.zeros_like(base.P)
    presc = system.dofs[base.prescribed]
    P[presc] = rng.standard_normal((presc.size, base.n_load))
    exp = ex.Experiment("C_M", "paper", base.T, base.prescribed, P)
    fac = factor.FactorCache(system, "splu").get(exp)
    M = ex.condensation(system, exp, fac)
    lam = rng.standard_normal((3, 4))
    np.testing.assert_allclose(ex.energies(system, exp, fac, lam), 0.5 * np.einsum("ik,ij,jk->k", lam, M, lam),
                               rtol=1e-10)


def test_orientation_sign_half_planes_and_tolerance():
    # docs/experiments.md: 'upper' = angle in [0, pi), 'right' = angle in [-pi/2, pi/2); a component
    # within 1e-9 |l| of zero counts as zero
    l = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0],
                  [-1.0, 1e-10], [-1e-3, 1e-11], [1.0, -1e-10]])
    np.testing.assert_array_equal(ex.orientation_sign(l, "upper"), [1, -1, 1, -1, -1, 1, 1])
    np.testing.assert_array_equal(ex.orientation_sign(l, "right"), [1, -1, -1, 1, -1, -1, 1])
    # the default is 'upper' (docs/experiments.md)
    np.testing.assert_array_equal(ex.orientation_sign(l), [1, -1, 1, -1, -1, 1, 1])


def test_refusals_name_the_choices():
    with pytest.raises(ValueError, match=r"^unknown tensor 'B'; expected one of C_M, C_m, A$"):
        ex.imposed_delta("B", np.ones((1, 2)))
    with pytest.raises(ValueError, match=r"^unknown orientation 'down'; expected one of upper, right$"):
        ex.orientation_sign(np.ones((1, 2)), "down")
    h = hexagonal(4, 4)                                   # a finite cluster: no contact crosses the cell edge
    cluster = Assembly(centres=h.centres + 1.0, radii=h.radii, cell=10.0 * h.cell)
    with pytest.raises(ValueError, match=r"^paper boundary mode: the assembly has no boundary grains \(no contact "
                                         r"crosses the cell edge and no boundary mask given\)$"):
        ex.make_experiment(system_of(cluster), "C_M", "paper")


def _anchor_system(l):
    """Contacts from boundary grains 0 .. k-1 to the one neighbour k, branch vectors ``l`` [k, dim]."""
    from types import SimpleNamespace

    l = np.asarray(l, dtype=float)
    k = l.shape[0]
    c = Contacts(a=np.arange(k), b=np.full(k, k), shift=np.zeros_like(l), l=l)
    boundary = np.arange(k + 1) < k
    return SimpleNamespace(contacts=c, n_grains=k + 1), boundary, ~boundary


def test_anchor_of_a_single_candidate_and_of_no_neighbour():
    s, boundary, neighbours = _anchor_system([[1.0, 0.0]])
    np.testing.assert_array_equal(ex.anchor_branches(s, boundary, neighbours), [[np.nan, np.nan], [1.0, 0.0]])
    # no neighbour at all: every anchor is undefined, and nothing fails
    np.testing.assert_array_equal(ex.anchor_branches(s, boundary, np.zeros(2, dtype=bool)), np.full((2, 2), np.nan))


@pytest.mark.parametrize("rule, want", [("shortest", [0.95, 0.1, 0.0]), ("longest", [0.9, 0.0, 0.5])])
def test_sphere_anchors_compare_full_3d_lengths(rule, want):
    # |(0.9, 0, 0.5)| = 1.030 > |(0.95, 0.1, 0)| = 0.955, while their in-plane lengths order the other way
    s, boundary, neighbours = _anchor_system([[0.9, 0.0, 0.5], [0.95, 0.1, 0.0]])
    np.testing.assert_allclose(ex.anchor_branches(s, boundary, neighbours, rule)[2], want, rtol=0)


def test_energy_load_cases_by_hand():
    # e_I, then e_I + e_J for I < J (Section 3.2's energy route): n = 3 gives 6 cases
    np.testing.assert_array_equal(ex.energy_load_cases(3), [[1, 0, 0, 1, 1, 0], [0, 1, 0, 1, 0, 1], [0, 0, 1, 0, 1, 1]])
    assert ex.energy_load_cases(1).tolist() == [[1.0]]


def test_energy_method_reports_its_design():
    asm = paper_assembly("B")
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    s = ex.build_system(asm.centres, asm.radii, asm.area, c, contact_stiffness(c.n_contacts, 17.5, 8.75, 1.0, 0.05))
    e = ex.make_experiment(s, "C_m", "periodic")
    M, info = ex.by_energy(s, e, ex.FactorCache(s, "splu").get(e))
    assert set(info) == {"rank", "n_unknowns", "n_cases", "singular_values", "residual"}
    assert (info["rank"], info["n_unknowns"], info["n_cases"], len(info["singular_values"])) == (10, 10, 10, 10)
    # the 10 energies determine the 10 entries exactly: the residual is round-off of the energies
    W = ex.energies(s, e, ex.FactorCache(s, "splu").get(e), ex.energy_load_cases(4))
    assert 0 <= info["residual"] < 1e-12 * np.abs(W).max()


def test_experiment_records_pin_orientation_and_names():
    from grainmech.runtime.mechanics.loads import imposed_q

    # hexagonal 2x2 plus a disk without contacts at index 0: the periodic pin is the first load-bearing grain (1)
    h = hexagonal(2, 2)
    x = np.vstack([[[0.5, np.sqrt(3) / 6]], h.centres])
    r = np.append(0.05, h.radii)
    c = find_contacts(x, r, h.cell)
    s = ex.build_system(x, r, float(np.linalg.det(h.cell)), c, contact_stiffness(c.n_contacts, 17.5, 0.0))
    e = ex.make_experiment(s, "C_M", "periodic")
    assert s.rattlers.tolist() == [0] and s.dofs[e.prescribed].tolist() == [3, 4]       # u1, u2 of grain 1
    assert e.info == {} and (e.tensor, e.bc) == ("C_M", "periodic")
    for bc in ("periodic", "affine"):
        for orientation in ("upper", "right"):
            a = ex.make_experiment(s, "A", bc, orientation=orientation)
            assert (a.tensor, a.bc) == ("A", bc)
            np.testing.assert_array_equal(a.T, imposed_q("A", s.contacts, orientation))
            assert a.info == ({"orientation": orientation} if bc == "periodic" else {})
    assert not np.array_equal(imposed_q("A", s.contacts, "upper"), imposed_q("A", s.contacts, "right"))
    # without an orientation: the default 'upper', as make_experiment's
    np.testing.assert_array_equal(imposed_q("A", s.contacts), ex.make_experiment(s, "A", "periodic").T)


def test_paper_mode_counts_boundary_neighbour_and_free_grains():
    # hexagonal 6x6 plus a disk without contacts in a void: 36 load-bearing grains split into boundary
    # (a contact across the cell edge), neighbours and free grains; the free ones own no prescribed DOF
    h = hexagonal(6, 6)
    x = np.vstack([h.centres, [[2.5, np.sqrt(3) + np.sqrt(3) / 6]]])
    r = np.append(h.radii, 0.05)
    c = find_contacts(x, r, h.cell)
    s = ex.build_system(x, r, float(np.linalg.det(h.cell)), c, contact_stiffness(c.n_contacts, 17.5, 8.75))
    e = ex.make_experiment(s, "C_M", "paper")
    info = e.info
    assert s.rattlers.tolist() == [36]
    assert info["n_boundary"] + info["n_neighbours"] + info["n_free_grains"] == 36
    free_grains = set((s.dofs[~e.prescribed] // 3).tolist())
    assert info["n_free_grains"] == len(free_grains) > 0


def test_paper_mode_names_its_anchor_rule_also_without_neighbours():
    # hexagonal 2x2: every grain has a contact across the cell edge, so all are boundary grains and no
    # anchor is needed; the experiment still records the rule it would use (the default when None)
    h = hexagonal(2, 2)
    c = find_contacts(h.centres, h.radii, h.cell)
    s = ex.build_system(h.centres, h.radii, h.area, c, contact_stiffness(c.n_contacts, 17.5, 8.75))
    for rule, want in ((None, "shortest"), ("shortest", "shortest"), ("longest", "longest")):
        e = ex.make_experiment(s, "C_m", "paper", anchor_rule=rule)
        assert (e.tensor, e.bc, e.anchor_rule, e.info["n_neighbours"]) == ("C_m", "paper", want, 0)
    m = ex.make_experiment(s, "C_M", "paper")
    assert (m.tensor, m.bc, m.anchor_rule) == ("C_M", "paper", None)


def test_anchor_rule_names_a_mix_of_assembly_and_default_anchors():
    # B gives its own anchors; without one of them the experiment fills it by the default rule and says so
    asm = paper_assembly("B")
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    k = contact_stiffness(c.n_contacts, 17.5, 8.75)
    full = ex.build_system(asm.centres, asm.radii, asm.area, c, k, boundary=asm.boundary, anchor_branch=asm.anchor_branch)
    _, neighbours = ex.boundary_sets(full)
    assert ex.make_experiment(full, "C_m", "paper").anchor_rule == "assembly"
    partial = np.array(asm.anchor_branch, dtype=float)
    partial[np.flatnonzero(neighbours)[0]] = np.nan
    s = ex.build_system(asm.centres, asm.radii, asm.area, c, k, boundary=asm.boundary, anchor_branch=partial)
    for rule in ("shortest", "longest"):
        e = ex.make_experiment(s, "A", "paper", anchor_rule=rule)
        assert (e.anchor_rule, e.info["n_default_anchors"]) == (f"assembly+{rule}", 1)


@pytest.mark.parametrize("rule, want", [("shortest", [0.0, 0.6, 0.8]), ("longest", [0.6, 0.0, -0.8])])
def test_sphere_anchors_of_equal_length_are_ordered_by_polar_angle(rule, want):
    # three unit branches: the smallest polar angle (largest n3) for 'shortest', the largest for 'longest';
    # by azimuth alone (0 for two of them) the order would differ
    s, boundary, neighbours = _anchor_system([[1.0, 0.0, 0.0], [0.0, 0.6, 0.8], [0.6, 0.0, -0.8]])
    np.testing.assert_allclose(ex.anchor_branches(s, boundary, neighbours, rule)[3], want, rtol=0)


def test_build_system_refusals_have_exact_words():
    h = hexagonal(2, 2)
    c = find_contacts(h.centres, h.radii, h.cell)
    k2 = contact_stiffness(c.n_contacts, 17.5, 8.75)
    with pytest.raises(ValueError, match=r"^centres of shape \[4, 3\] do not match 2-D contacts$"):
        ex.build_system(np.zeros((4, 3)), h.radii, h.area, c, k2)
    with pytest.raises(ValueError, match=r"^the contact stiffness is for spheres but the contacts are 2-D "
                                         r"\(contact_stiffness\(\.\.\., dim=2\)\)$"):
        ex.build_system(h.centres, h.radii, h.area, c, contact_stiffness(c.n_contacts, 17.5, 8.75, dim=3))
    l3 = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    c3 = Contacts(a=np.array([0, 0]), b=np.array([1, 2]), shift=np.zeros((2, 3)), l=l3)
    with pytest.raises(ValueError, match=r"^the contact stiffness is for disks but the contacts are 3-D "
                                         r"\(contact_stiffness\(\.\.\., dim=3\)\)$"):
        ex.build_system(np.zeros((3, 3)), np.full(3, 0.5), 8.0, c3, contact_stiffness(2, 17.5, 8.75))
    lonely = find_contacts(np.array([[0.5, 0.5], [3.0, 3.0]]), np.array([0.6, 0.6]), np.eye(2) * 10)
    pair = find_contacts(np.array([[0.5, 0.5], [1.5, 0.5]]), np.array([0.5, 0.5]), np.eye(2) * 10)
    assert lonely.n_contacts == 0 and pair.n_contacts == 1
    for cc, x in ((lonely, [[0.5, 0.5], [3.0, 3.0]]), (pair, [[0.5, 0.5], [1.5, 0.5]])):
        with pytest.raises(ValueError, match=r"^no load-bearing contacts: every grain is a rattler \(fewer than 2 "
                                             r"contacts\)$"):
            ex.build_system(np.array(x), np.array([0.5, 0.5]), 100.0, cc, contact_stiffness(cc.n_contacts, 17.5, 8.75))


def test_a_sphere_with_two_contacts_is_a_rattler():
    # four spheres all in contact (three contacts each) and a fifth touching two of them: removed in 3-D
    a = np.array([0, 0, 0, 1, 1, 2, 4, 4])
    b = np.array([1, 2, 3, 2, 3, 3, 0, 1])
    rng = np.random.default_rng(0)
    l = rng.standard_normal((8, 3))
    c = Contacts(a=a, b=b, shift=np.zeros((8, 3)), l=l)
    assert ex.find_rattlers(c, 5, min_contacts=3).tolist() == [4] and ex.find_rattlers(c, 5).tolist() == []
    s = ex.build_system(np.zeros((5, 3)), np.full(5, 0.5), 10.0, c, contact_stiffness(8, 17.5, 8.75, dim=3))
    assert s.rattlers.tolist() == [4] and s.contacts.n_contacts == 6


def test_a_boundary_mask_of_zeros_and_ones_is_a_boolean_mask():
    asm = paper_assembly("B")
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    k = contact_stiffness(c.n_contacts, 17.5, 8.75)
    want = ex.build_system(asm.centres, asm.radii, asm.area, c, k, boundary=asm.boundary, anchor_branch=asm.anchor_branch)
    got = ex.build_system(asm.centres, asm.radii, asm.area, c, k, boundary=np.asarray(asm.boundary).astype(int),
                          anchor_branch=asm.anchor_branch)
    assert got.boundary_mask.dtype == bool
    for tensor in ("C_M", "C_m"):
        e1, e2 = ex.make_experiment(want, tensor, "paper"), ex.make_experiment(got, tensor, "paper")
        np.testing.assert_array_equal(e2.prescribed, e1.prescribed)
        np.testing.assert_array_equal(e2.P, e1.P)


def test_sphere_orientation_rule_tolerance_is_relative_to_each_branch_length():
    from grainmech.runtime.mechanics.loads import orientation_sign

    # the rule (docs/experiments.md): the first component, in the order l3, l2, l1 ('upper'), that is not
    # zero relative to 1e-9 |l| of its own branch decides the sign
    l = np.array([[-1000.0, 0.0, 1e-7],        # l3 = 1e-10 |l|: zero, so l1 < 0 decides: -1
                  [-1e-3, 0.0, 1e-10]])        # l3 = 1e-7 |l|: not zero, it decides: +1
    assert orientation_sign(l, "upper").tolist() == [-1.0, 1.0]


def test_sphere_loads_refuse_unknown_names_with_the_choices():
    from grainmech.runtime.mechanics.loads import imposed_delta, orientation_sign

    l = np.array([[1.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"^unknown tensor 'B'; expected one of C_M, C_m, A$"):
        imposed_delta("B", l)
    with pytest.raises(ValueError, match=r"^unknown orientation 'down'; expected one of upper, right$"):
        orientation_sign(l, "down")
