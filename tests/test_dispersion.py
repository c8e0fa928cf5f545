"""Bloch dispersion of assemblies (runtime.mechanics.dispersion) against independent references.

References written here from the equations:
* the monatomic hexagonal lattice with central springs: ``m omega^2`` are the eigenvalues of
  ``sum_b 2 k_n (1 - cos k.l_b) n_b n_b`` over its three bond directions (a textbook result);
  the rectangular 2-grain cell of ``hexagonal(1, 2)`` folds it by ``b2 = (0, 2 pi/(sqrt 3 d))``;
* the Bloch matrix built contact by contact from the conventions' kinematics (a Python loop, in
  the test only), with ``exp(i k.l)`` on the ``b`` end;
* folding: the full spectrum of an nx x ny supercell at ``k`` is the union of the unit cell's
  spectra at ``k + G`` over the supercell's reciprocal vectors that the unit cell does not have;
* ``k -> 0``: ``rho_bar omega^2 / k^2`` against the Christoffel matrix of the periodic C^M that
  ``identify`` computes (a different code path: static condensation of the load cases).
"""

import re

import numpy as np
import pytest

from grainmech.derive import notation
from helpers import hexagonal_closed_form
from grainmech.runtime.assembly import Assembly, hexagonal, paper_assembly, tile
from grainmech.runtime.mechanics.contacts import find_contacts
from grainmech.runtime.mechanics.dispersion import (KG_PER_M3, bloch_system, direction, dispersion, path,
                                                    split_kinematic_matrix)
from grainmech.runtime.mechanics.factor import cholmod_available
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.mechanics.stiffness import kinematic_matrix
from grainmech.runtime.packing import tridisperse

KN, KS = 17.5, 8.75
RHO = 2650.0
SQ3 = np.sqrt(3.0)


@pytest.fixture(scope="module")
def packing():
    return tridisperse(32, 3, overlap=1e-2)


def test_monatomic_hexagonal_central_springs_matches_closed_form_to_1e_12():
    a = hexagonal(1, 2)
    m = RHO * 1e-15 * np.pi * 0.25          # kN s^2/mm for R = 0.5 mm, t = 1 mm
    k = np.random.default_rng(1).uniform(-5.0, 5.0, (12, 2))
    res = dispersion(a, k, k_n=KN, k_s=0.0, n_branches=4)
    b2 = np.array([0.0, 2 * np.pi / SQ3])
    for kv, w in zip(k, res.omega):
        ref = np.sort(np.concatenate([hexagonal_closed_form(kv, KN, m), hexagonal_closed_form(kv + b2, KN, m)]))
        np.testing.assert_allclose(w**2, ref, rtol=1e-12, atol=1e-12 * ref.max())
    assert res.diagnostics["rotations"] is False     # K_s = G = 0: rotations dropped as in identify


def test_split_kinematic_matrix_sums_to_B(packing):
    c = find_contacts(packing.centres, packing.radii, packing.cell)
    Ba, Bb = split_kinematic_matrix(c, packing.radii, packing.n_grains)
    B = kinematic_matrix(c, packing.radii, packing.n_grains)
    assert abs(Ba + Bb - B).max() < 1e-15


def reference_bloch_matrix(bs, k):
    """K(k) contact by contact: delta = u_b e^{ik.l} - u_a - (R_a w_a + R_b w_b e^{ik.l}) s, theta = ..."""
    s = bs.system
    nd = bs.n_dofs
    pos = {int(g): i for i, g in enumerate(s.dofs)}
    K = np.zeros((nd, nd), dtype=complex)
    c = s.contacts
    for j in range(c.n_contacts):
        a, b, l = int(c.a[j]), int(c.b[j]), c.l[j]
        n = l / np.linalg.norm(l)
        t = np.array([-n[1], n[0]])
        ph = np.exp(1j * k @ l)
        row = np.zeros((3, nd), dtype=complex)   # q = (delta.n, delta.s, theta)
        def put(r, g, comp, v):
            if 3 * g + comp in pos:
                row[r, pos[3 * g + comp]] += v
        for comp in (0, 1):
            put(0, a, comp, -n[comp]); put(0, b, comp, n[comp] * ph)
            put(1, a, comp, -t[comp]); put(1, b, comp, t[comp] * ph)
        put(1, a, 2, -s.radii[a]); put(1, b, 2, -s.radii[b] * ph)
        put(2, a, 2, -1.0); put(2, b, 2, ph)
        D = np.array([[s.stiffness.k_n[j], s.stiffness.k_ns[j], 0], [s.stiffness.k_ns[j], s.stiffness.k_s[j], 0],
                      [0, 0, s.stiffness.G[j]]])
        K += row.conj().T @ D @ row
    return K


@pytest.mark.parametrize("G, kns", [(0.0, 0.0), (0.003, 2.0)])
def test_bloch_matrix_equals_contact_by_contact_reference(packing, G, kns):
    bs = bloch_system(packing, k_n=KN, k_s=KS, k_ns=kns, G=G)
    for k in ([3.1, -7.4], [40.0, 15.0]):
        K = bs.K(np.array(k)).toarray()
        ref = reference_bloch_matrix(bs, np.array(k))
        assert np.max(np.abs(K - ref)) < 1e-12 * np.max(np.abs(ref))
    # k = 0 is the stiffness matrix S of eq. (23)
    S = bs.system.S[bs.system.dofs][:, bs.system.dofs].toarray()
    assert np.max(np.abs(bs.K(np.zeros(2)).toarray() - S)) < 1e-13 * np.abs(S).max()


def test_masses_and_rotational_inertia_in_consistent_units():
    bs = bloch_system(paper_assembly("A"), k_n=KN, k_s=KS, rho=RHO)
    m = RHO * np.pi * (0.5e-3) ** 2 * 1e-3          # kg, from SI lengths
    m_unit = m / 1e6                                  # kN s^2/mm = 1e6 kg
    np.testing.assert_allclose(bs.mass[bs.kind == 0], m_unit, rtol=1e-14)
    np.testing.assert_allclose(bs.mass[bs.kind == 2], m_unit * 0.25 / 2, rtol=1e-14)
    np.testing.assert_allclose(bs.mean_density / KG_PER_M3, RHO * np.pi / (2 * SQ3), rtol=1e-14)


@pytest.mark.parametrize("name, tiles", [("B", (2, 2)), ("C", (1, 2)), ("A", (3, 2))])
def test_supercell_spectrum_is_the_folded_unit_cell_spectrum(name, tiles):
    unit = paper_assembly(name)
    nx, ny = tiles
    sup = tile(unit, nx, ny)
    k = np.array([0.37, -0.81])
    full_sup = bloch_system(sup, k_n=KN, k_s=KS, G=0.05).n_dofs
    res = dispersion(sup, k, k_n=KN, k_s=KS, G=0.05, n_branches=full_sup, method="dense")
    recip = 2 * np.pi * np.linalg.inv(unit.cell).T     # columns: reciprocal vectors of the unit cell
    folds = [k + recip[:, 0] * p / nx + recip[:, 1] * q / ny for p in range(nx) for q in range(ny)]
    nd = bloch_system(unit, k_n=KN, k_s=KS, G=0.05).n_dofs
    ref = dispersion(unit, np.array(folds), k_n=KN, k_s=KS, G=0.05, n_branches=nd, method="dense")
    np.testing.assert_allclose(res.omega[0], np.sort(ref.omega.ravel()), rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("solver", ["splu", "cholmod"])
def test_sparse_shift_invert_matches_dense(packing, solver):
    if solver == "cholmod" and not cholmod_available():
        pytest.skip("scikit-sparse (CHOLMOD) not installed")
    k = np.array([[0.0, 0.0], [2.0, 1.0], [-9.0, 30.0], [2.0, 1.0]])
    d = dispersion(packing, k, k_n=KN, k_s=KS, n_branches=6, method="dense")
    s = dispersion(packing, k, k_n=KN, k_s=KS, n_branches=6, method="sparse", solver=solver)
    np.testing.assert_allclose(s.omega, d.omega, rtol=1e-9, atol=1e-6 * d.omega.max())
    assert "shift-invert" in s.diagnostics["method"] and s.diagnostics["solver"] == solver
    if solver == "cholmod":   # one ordering and symbolic analysis for every wave vector
        assert s.diagnostics["symbolic_analyses"] == 1


def christoffel(C_M, n):
    Cf = notation.C_M_full(C_M)
    return np.linalg.eigvalsh(np.einsum("ijkl,mj,ml->mik", Cf, n, n))


def converges(lim_of, ref, eps_pair, tol=1e-4):
    """Relative errors of lim_of(eps) against ref at two eps: both small and shrinking as eps^2."""
    e = [np.max(np.abs(lim_of(eps) - ref) / ref.max()) for eps in eps_pair]
    ratio = (eps_pair[0] / eps_pair[1]) ** 2
    assert e[1] < tol and 0.7 * ratio < e[0] / e[1] < 1.3 * ratio, e
    return e


@pytest.mark.parametrize("name", ["A", "B", "C"])
def test_long_waves_tend_to_christoffel_of_periodic_C_M_on_A_B_C(name):
    asm = paper_assembly(name)
    th = np.array([0.0, 0.5, 1.3, 2.2])
    n = np.stack([np.cos(th), np.sin(th)], axis=1)
    bs = bloch_system(asm, k_n=KN, k_s=KS)
    rho_bar = RHO * KG_PER_M3 * np.pi * np.sum(asm.radii**2) / asm.area
    C = identify(asm, k_n=KN, k_s=KS, bc="periodic", tensors=("C_M",)).C_M

    def lim(eps):
        res = dispersion(None, eps * n, k_n=KN, k_s=KS, n_branches=2, bloch=bs)
        assert res.labels == ("acoustic", "acoustic")
        return rho_bar * res.omega**2 / eps**2

    converges(lim, christoffel(C, n), (2e-2, 1e-2))


def test_long_waves_on_a_packing_tend_to_christoffel_of_relaxed_gradient_stiffness(packing):
    """On a packing the contacts overlap (|l| < R_a + R_b): a rigid rotation then strains the tangential
    springs, and the antisymmetric displacement gradient of a plane wave couples to the strain.  The
    limit is the Christoffel matrix of the relaxed *full-gradient* periodic stiffness (identify's
    periodic C^m, gamma.l on every contact); it differs from the periodic C^M's by O(overlap K_s/K_n)
    (here 3e-4) and equals it when K_s = 0."""
    th = np.array([0.0, 0.7, 1.9])
    n = np.stack([np.cos(th), np.sin(th)], axis=1)
    d = 2 * packing.radii.mean()
    for ks in (KS, 0.0):
        bs = bloch_system(packing, k_n=KN, k_s=ks)
        ident = identify(packing, k_n=KN, k_s=ks, bc="periodic", tensors=("C_M", "C_m"))
        full = np.linalg.eigvalsh(np.einsum("ijkl,mj,ml->mik", notation.C_m_full(ident.C_m), n, n))

        def lim(eps):
            res = dispersion(None, eps * n, k_n=KN, k_s=ks, n_branches=2, bloch=bs)
            return bs.mean_density * res.omega**2 / eps**2

        converges(lim, full, (2e-2 / d, 1e-2 / d), tol=1e-3)
        gap = np.max(np.abs(full - christoffel(ident.C_M, n)) / full.max())
        if ks == 0.0:
            assert gap < 1e-12
        else:
            assert 1e-5 < gap < 2e-3


def test_mode_shares_and_labels_on_hexagonal_lattice():
    k = direction(0.0, 0.5, 3, k_min=0.1)
    res = dispersion(paper_assembly("A"), k, k_n=KN, k_s=KS, n_branches=6)
    np.testing.assert_allclose(res.shares.sum(axis=2), 1.0, rtol=1e-12)
    # along x1 on the hexagonal lattice the lowest branch is transverse, the second longitudinal
    assert np.all(res.shares[:, 0, 1] > 0.99) and np.all(res.shares[:, 1, 0] > 0.99)
    assert res.labels[:2] == ("acoustic", "acoustic") and set(res.labels[2:]) == {"optical"}
    # modes are M-orthonormal
    bs = bloch_system(paper_assembly("A"), k_n=KN, k_s=KS)
    U = res.modes[1]
    np.testing.assert_allclose(U.conj().T @ (bs.mass[:, None] * U), np.eye(6), atol=1e-10)


def test_path_and_direction_helpers():
    p = path([[0, 0], [1, 0], [1, 1]], 4)
    assert p.shape == (9, 2) and np.allclose(p[4], [1, 0]) and np.allclose(p[-1], [1, 1])
    d = direction(90.0, 2.0, 3)
    # cos(deg2rad(90)) = cos(pi/2 (1 + 2 u)) <= 2 u pi/2 = 3.5e-16 per unit |k| (u = eps / 2), times |k| <= 2: 7e-16
    np.testing.assert_allclose(d, [[0, 0], [0, 1], [0, 2]], atol=1e-15)


def test_bad_input_is_a_clear_error():
    A = paper_assembly("A")
    with pytest.raises(ValueError, match="rho"):
        dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS, rho=-1.0)
    with pytest.raises(ValueError, match=r"\[m, 2\]"):
        dispersion(A, [[0.1, 0, 0]], k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match="n_branches"):
        dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS, n_branches=7)
    with pytest.raises(ValueError, match="finite"):
        dispersion(A, [[np.nan, 0]], k_n=KN, k_s=KS)
    lonely = Assembly(centres=[[0.5, 0.5]], radii=[0.1], cell=np.eye(2) * 10)
    with pytest.raises(ValueError, match="no contacts"):
        dispersion(lonely, [[0.1, 0]], k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match="direction"):
        direction(0.0, 0.0, 3)
    with pytest.raises(ValueError, match="solver"):
        dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS, method="sparse", n_branches=2, solver="lapack")


def test_micro_inertia_counts_only_the_load_bearing_grains():
    # hexagonal 2x2 (R = 0.5) plus a disk of R = 0.05 in a triangular void (inscribed radius 1/sqrt 3 - 1/2 =
    # 0.077): a rattler without contacts.  ell2 = sum m R^2/4 / sum m over the load-bearing disks = 0.5^2/4;
    # with the rattler's mass it would be lower
    h = hexagonal(2, 2)
    asm = Assembly(centres=np.vstack([h.centres, [[0.5, SQ3 / 6]]]), radii=np.append(h.radii, 0.05), cell=h.cell)
    from grainmech.runtime.mechanics.dispersion import micro_inertia

    bs = bloch_system(asm, k_n=KN, k_s=KS)
    assert bs.system.rattlers.tolist() == [4]
    assert micro_inertia(bs) == pytest.approx(0.0625, rel=1e-14)


def test_dispersion_to_dict_names_units_shares_labels_and_diagnostics():
    import json

    k = np.array([[0.5, 0.0], [0.0, 1.0]])
    res = dispersion(paper_assembly("A"), k, k_n=KN, k_s=KS, n_branches=3)
    d = json.loads(json.dumps(res.to_dict()))
    assert set(d) == {"units", "wavevectors", "omega", "shares", "labels", "diagnostics"}
    assert d["units"] == {"wavevectors": "1/mm", "omega": "rad/s"}
    assert d["wavevectors"] == [[0.5, 0.0], [0.0, 1.0]]
    np.testing.assert_array_equal(d["omega"], res.omega)
    assert d["shares"]["order"] == ["longitudinal", "transverse", "rotational"]
    np.testing.assert_array_equal(d["shares"]["values"], res.shares)
    assert d["labels"] == ["acoustic", "acoustic", "optical"]
    assert d["diagnostics"]["n_dofs"] == 6 and d["diagnostics"]["method"] == "dense (numpy.linalg.eigh)"


@pytest.mark.parametrize("points", [[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], [0.0, 1.0], [[0.0, 0.0]]],
                         ids=["3 components", "1-D", "one point"])
def test_path_refuses_anything_but_two_or_more_points_of_two_components(points):
    with pytest.raises(ValueError, match=r"^a path needs at least two points \[p, 2\], got shape "):
        path(points, 3)


def test_path_points_by_hand_and_its_refusals():
    # (0,0) -> (2,0) -> (2,1), two wave vectors per segment, the last point included
    np.testing.assert_array_equal(path([[0, 0], [2, 0], [2, 1]], 2), [[0, 0], [1, 0], [2, 0], [2, 0.5], [2, 1]])
    np.testing.assert_array_equal(path([[0.0, 0.0], [1.0, 3.0]], 1), [[0, 0], [1, 3]])   # one per segment
    for bad in (0, 2.5, -1):
        with pytest.raises(ValueError, match=rf"^n_per_segment must be a positive integer, got {bad!r}$"):
            path([[0, 0], [1, 0]], bad)


def test_direction_counts_and_refusals():
    np.testing.assert_array_equal(direction(0.0, 2.0, 1, k_min=0.5), [[0.5, 0.0]])    # n = 1: k_min alone
    for bad in (0, 1.5):
        with pytest.raises(ValueError, match=rf"^n must be a positive integer, got {bad!r}$"):
            direction(0.0, 2.0, bad)


def test_wavevectors_are_checked_and_returned_as_floats():
    A = paper_assembly("A")
    res = dispersion(A, [[1, 0]], k_n=KN, k_s=KS, n_branches=2)
    assert res.wavevectors.dtype == np.float64 and res.wavevectors.tolist() == [[1.0, 0.0]]
    with pytest.raises(ValueError, match=r"^wavevectors must be a numeric array \[m, 2\] in 1/mm, got "):
        dispersion(A, [["a", "b"]], k_n=KN, k_s=KS)
    for bad, shape in (([0.1, 0.2, 0.3], "[3]"), (np.zeros((0, 2)), "[0, 2]")):
        with pytest.raises(ValueError, match=rf"^wavevectors must have shape \[m, 2\] \(1/mm\), got {re.escape(shape)}$"):
            dispersion(A, bad, k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match=r"^wavevectors must be finite$"):
        dispersion(A, [[np.inf, 0.0]], k_n=KN, k_s=KS)


def test_mode_shares_by_their_definition_off_the_axes_and_at_unit_k():
    # L = sum_g m_g |n.U_g|^2, T = sum_g m_g |n_perp.U_g|^2, R = sum_g I_g |w_g|^2 over the total, grain by grain
    # (U from the solver, the shares written out here), along 30 degrees where n has two nonzero components
    n = np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
    k = np.outer([0.3, 1.0, 2.5], n)                 # |k| = 1 exactly in the middle
    res = dispersion(paper_assembly("B"), k, k_n=KN, k_s=KS, G=0.05, n_branches=5)
    bs = bloch_system(paper_assembly("B"), k_n=KN, k_s=KS, G=0.05)
    g_of = {int(d): i for i, d in enumerate(res.dofs)}
    assert np.all(np.isfinite(res.shares))
    for i in range(3):
        for b in range(5):
            U = res.modes[i][:, b]
            L = T = R = 0.0
            for g in set(int(d) // 3 for d in res.dofs):
                u = np.array([U[g_of[3 * g]], U[g_of[3 * g + 1]]])
                m, I = bs.mass[g_of[3 * g]], bs.mass[g_of[3 * g + 2]]
                L += m * abs(n @ u) ** 2
                T += m * abs(np.array([-n[1], n[0]]) @ u) ** 2
                R += I * abs(U[g_of[3 * g + 2]]) ** 2
            np.testing.assert_allclose(res.shares[i, b], np.array([L, T, R]) / (L + T + R), rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("name, nb", [("B", 3), ("C", 2)])
def test_sparse_solver_with_few_branches_on_small_cells_matches_dense(name, nb):
    # fewer branches than ARPACK's default k = 6, and cells of 21 and 30 DOFs (ncv = min(n - 1, 24));
    # the modes are M-orthonormal and give the dense shares
    asm = paper_assembly(name)
    k = np.array([[0.3, -0.2], [1.1, 0.7]])
    d = dispersion(asm, k, k_n=KN, k_s=KS, G=0.05, n_branches=nb, method="dense")
    s = dispersion(asm, k, k_n=KN, k_s=KS, G=0.05, n_branches=nb, method="sparse", solver="splu")
    assert s.omega.shape == (2, nb)
    np.testing.assert_allclose(s.omega, d.omega, rtol=1e-9)
    bs = bloch_system(asm, k_n=KN, k_s=KS, G=0.05)
    for U in s.modes:
        np.testing.assert_allclose(U.conj().T @ (bs.mass[:, None] * U), np.eye(nb), atol=1e-10)
    np.testing.assert_allclose(s.shares, d.shares, atol=1e-8)


def test_solver_choice_and_its_refusal_without_scikit_sparse(monkeypatch):
    from grainmech.runtime.mechanics import dispersion as dsp
    from grainmech.runtime.mechanics import factor

    monkeypatch.setattr(factor, "cholmod_available", lambda: False)
    assert dsp.ShiftInvertFactor("auto").solver == "splu" and dsp.ShiftInvertFactor("splu").solver == "splu"
    with pytest.raises(ValueError, match=r"^solver='cholmod' needs scikit-sparse \(sksparse\.cholmod\), which is not "
                                         r"importable; use solver='splu' or 'auto'$"):
        dsp.ShiftInvertFactor("cholmod")
    with pytest.raises(ValueError, match=r"^unknown solver 'lapack'; expected 'auto', 'splu' or 'cholmod'$"):
        dsp.ShiftInvertFactor("lapack")
    monkeypatch.setattr(factor, "cholmod_available", lambda: True)
    assert dsp.ShiftInvertFactor("auto").solver == "cholmod" and dsp.ShiftInvertFactor("cholmod").solver == "cholmod"
    assert dsp.ShiftInvertFactor("splu").solver == "splu"                   # asked for, not auto-chosen
    dense = dispersion(paper_assembly("A"), [[0.3, 0.1]], k_n=KN, k_s=KS, n_branches=2).diagnostics
    assert dense["solver"] is None and dense["symbolic_analyses"] is None     # the dense path makes no factor
    f = dsp.ShiftInvertFactor("cholmod")
    assert f.n_analyses == 0 and f._pattern is None and f._symbolic is None
    # the sparse path with the default solver (auto) runs where scikit-sparse is absent
    monkeypatch.setattr(factor, "cholmod_available", lambda: False)
    res = dispersion(paper_assembly("B"), [[0.3, 0.1]], k_n=KN, k_s=KS, n_branches=2, method="sparse")
    assert res.diagnostics["solver"] == "splu" and res.diagnostics["symbolic_analyses"] is None


def test_dispersion_passes_k_ns_and_G_to_the_bloch_matrix():
    # omega^2 against the eigenvalues of M^-1/2 K(k) M^-1/2 with K built contact by contact (reference above)
    asm = paper_assembly("B")
    k = np.array([0.7, -0.4])
    res = dispersion(asm, k, k_n=KN, k_s=KS, k_ns=3.0, G=0.05, n_branches=6)
    bs = bloch_system(asm, k_n=KN, k_s=KS, k_ns=3.0, G=0.05)
    assert np.all(bs.system.stiffness.k_ns == 3.0) and np.all(bs.system.stiffness.G == 0.05)
    s = 1.0 / np.sqrt(bs.mass)
    ref = np.linalg.eigvalsh(s[:, None] * reference_bloch_matrix(bs, k) * s[None, :])[:6]
    np.testing.assert_allclose(res.omega[0] ** 2, ref, rtol=1e-10)


def test_branch_count_method_and_dense_limit():
    A, B = paper_assembly("A"), paper_assembly("B")
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match=rf"^n_branches must be a positive integer, got {bad!r}$"):
            dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS, n_branches=bad)
    assert dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS, n_branches=1).omega.shape == (1, 1)
    assert dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS).omega.shape == (1, 6)     # six branches by default
    with pytest.raises(ValueError, match=r"^unknown method 'qr'; expected 'auto', 'dense', 'sparse' or 'subspace'$"):
        dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS, method="qr")
    # 'auto' is dense up to and including dense_limit DOFs (A has 6)
    for limit, word in ((6, "dense"), (5, "shift-invert")):
        res = dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS, n_branches=2, dense_limit=limit)
        assert res.diagnostics["method"].startswith(word)
    # the sparse path: ARPACK needs n_branches + 1 < ncv <= n_dofs - 1, so B (21 DOFs) takes at most 18
    assert dispersion(B, [[0.3, 0.1]], k_n=KN, k_s=KS, n_branches=18, method="sparse").omega.shape == (1, 18)
    with pytest.raises(ValueError, match=r"^n_branches = 19 needs the dense solver for 21 DOFs \(method='dense'\)$"):
        dispersion(B, [[0.3, 0.1]], k_n=KN, k_s=KS, n_branches=19, method="sparse")
    assert dispersion(A, [[0.1, 0]], k_n=KN, k_s=KS, n_branches=2, return_modes=False).modes is None


def test_sparse_shift_is_just_below_zero_by_the_mean_diagonal():
    # sigma = -1e-7 mean(diag(M^-1/2 K M^-1/2)) at the first wave vector, K from the contact-by-contact reference
    asm = paper_assembly("B")
    k = np.array([[0.3, 0.1], [1.0, 0.0]])
    res = dispersion(asm, k, k_n=KN, k_s=KS, n_branches=3, method="sparse", solver="splu")
    bs = bloch_system(asm, k_n=KN, k_s=KS)
    want = -1e-7 * np.mean(np.diag(reference_bloch_matrix(bs, k[0])).real / bs.mass)
    assert res.diagnostics["sigma"] == pytest.approx(want, rel=1e-12)


def test_a_stiffness_that_is_not_positive_semi_definite_is_refused():
    # D -> -D makes K negative semi-definite: omega^2 = -(eigenvalues of the real system); with k_n = 1e-22 every
    # |omega^2| is below 1e-9, so the bound must be relative to the largest |omega^2|, not absolute
    import dataclasses

    bs = bloch_system(paper_assembly("A"), k_n=1e-22, k_s=0.0)
    neg = dataclasses.replace(bs, system=dataclasses.replace(bs.system, D=-bs.system.D))
    with pytest.raises(FloatingPointError, match=r"^negative omega\^2 = -\d\.\d{3}e-1\d \(relative -1\.00e\+00\): "
                                                 r"the stiffness matrix is not positive semi-definite$"):
        dispersion(None, [[0.3, 0.1]], k_n=KN, k_s=KS, n_branches=4, bloch=neg)


def test_diagnostics_name_every_size_and_choice():
    from types import SimpleNamespace

    h = hexagonal(2, 2)
    asm = Assembly(centres=np.vstack([h.centres, [[0.5, SQ3 / 6]]]), radii=np.append(h.radii, 0.05), cell=h.cell,
                   name="hex+rattler")
    import time

    before = time.perf_counter()
    d = dispersion(asm, [[0.2, 0.1]], k_n=KN, k_s=KS, rho=2000.0, n_branches=2).diagnostics
    elapsed = time.perf_counter() - before
    # 4 load-bearing disks with 6 contacts each (12 contacts), 3 DOFs each; rho_bar = 2000 pi 0.25 4 / (2 sqrt 3)
    want = {"assembly": "hex+rattler", "n_grains": 5, "n_rattlers": 1, "n_contacts": 12, "n_dofs": 12,
            "rotations": True, "method": "dense (numpy.linalg.eigh)", "solver": None, "symbolic_analyses": None,
            "sigma": None, "rho": 2000.0, "n_acoustic": 2}
    assert {key: d[key] for key in want} == want
    assert d["rho_bar_kg_m3"] == pytest.approx(2000.0 * np.pi * 0.25 * 4 / (2 * SQ3), rel=1e-14)
    assert 0 < d["seconds"] <= elapsed and set(d) == set(want) | {"rho_bar_kg_m3", "seconds"}   # its own duration
    s = dispersion(paper_assembly("B"), [[0.2, 0.1]], k_n=KN, k_s=0.0, n_branches=2, method="sparse",
                   solver="splu").diagnostics
    assert (s["method"], s["solver"], s["rotations"], s["n_acoustic"]) == (
        "shift-invert Arnoldi, one complex SuperLU per k", "splu", False, 2)
    # an assembly object without a name, and a prebuilt Bloch system without an assembly
    bare = SimpleNamespace(centres=h.centres, radii=h.radii, cell=h.cell, area=float(np.linalg.det(h.cell)))
    assert dispersion(bare, [[0.2, 0.1]], k_n=KN, k_s=KS, n_branches=2).diagnostics["assembly"] == "assembly"
    bs = bloch_system(h, k_n=KN, k_s=KS)
    assert dispersion(None, [[0.2, 0.1]], k_n=KN, k_s=KS, n_branches=2, bloch=bs).diagnostics["assembly"] == "assembly"


def test_soft_contacts_keep_their_small_omega():
    # m omega^2 of the hexagonal closed form also when every omega^2 is far below 1 (k_n = 1e-22 kN/mm)
    m = RHO * 1e-15 * np.pi * 0.25
    k = np.array([0.9, 0.4])
    res = dispersion(hexagonal(1, 2), k, k_n=1e-22, k_s=0.0, n_branches=4)
    b2 = np.array([0.0, 2 * np.pi / SQ3])
    ref = np.sort(np.concatenate([hexagonal_closed_form(k, 1e-22, m), hexagonal_closed_form(k + b2, 1e-22, m)]))
    np.testing.assert_allclose(res.omega[0] ** 2, ref, rtol=1e-10)


def test_density_and_empty_assembly_refusals_have_exact_words():
    A = paper_assembly("A")
    for bad in ("dense", None):
        with pytest.raises(ValueError, match=rf"^rho must be a grain density in kg/m\^3, got {re.escape(repr(bad))}$"):
            bloch_system(A, k_n=KN, k_s=KS, rho=bad)
    for bad in (0.0, -2650.0, np.inf, np.nan):
        with pytest.raises(ValueError, match=rf"^rho must be a positive finite grain density in kg/m\^3, got "
                                             rf"{re.escape(repr(bad))}$"):
            bloch_system(A, k_n=KN, k_s=KS, rho=bad)
    assert bloch_system(A, k_n=KN, k_s=KS, rho="2650").rho == 2650.0      # a number written as text is a number
    assert bloch_system(A, k_n=KN, k_s=KS, rho=0.5).rho == 0.5            # any positive density
    from types import SimpleNamespace

    bare = SimpleNamespace(centres=np.array([[0.5, 0.5]]), radii=np.array([0.1]), cell=np.eye(2) * 10, area=100.0)
    with pytest.raises(ValueError, match=r"^assembly '' has no contacts: no wave propagates$"):
        bloch_system(bare, k_n=KN, k_s=KS)
    lonely = Assembly(centres=[[0.5, 0.5]], radii=[0.1], cell=np.eye(2) * 10, name="lonely")
    with pytest.raises(ValueError, match=r"^assembly 'lonely' has no contacts: no wave propagates$"):
        bloch_system(lonely, k_n=KN, k_s=KS)


def test_split_kinematic_matrix_with_small_integer_indices():
    # 3 g + 2 overflows int8 from grain 42 on: the split is built in int64 whatever the index type
    h = hexagonal(8, 8)
    c = find_contacts(h.centres, h.radii, h.cell)
    from grainmech.runtime.mechanics.contacts import Contacts

    small = Contacts(a=c.a.astype(np.int8), b=c.b.astype(np.int8), shift=c.shift, l=c.l)
    for big, little in zip(split_kinematic_matrix(c, h.radii, h.n_grains), split_kinematic_matrix(small, h.radii, h.n_grains)):
        np.testing.assert_array_equal(little.toarray(), big.toarray())


def test_modes_are_kept_by_default_up_to_the_documented_entry_count(monkeypatch):
    import grainmech.runtime.mechanics.dispersion as dm

    # the docstring of dispersion() names the limit: m * n_dofs <= 2e6 entries
    assert dm.MODES_LIMIT == 2_000_000
    asm = paper_assembly("B")
    nd = bloch_system(asm, k_n=KN, k_s=KS).n_dofs
    k = direction(0.0, 1.0, 3)
    monkeypatch.setattr(dm, "MODES_LIMIT", 3 * nd)          # exactly at the limit: kept
    assert dispersion(asm, k, k_n=KN, k_s=KS, n_branches=2).modes is not None
    monkeypatch.setattr(dm, "MODES_LIMIT", 3 * nd - 1)      # one entry over: dropped
    assert dispersion(asm, k, k_n=KN, k_s=KS, n_branches=2).modes is None


def test_a_non_finite_eigenvalue_is_an_error_naming_omega_squared(monkeypatch):
    import grainmech.runtime.mechanics.dispersion as dm

    real = dm.dense_eigen

    def poisoned(Kt, nb):
        w, V = real(Kt, nb)
        return np.r_[w[:-1], np.nan], V
    monkeypatch.setattr(dm, "dense_eigen", poisoned)
    from grainmech.errors import NonFiniteResultError

    # the one finiteness check of runtime/bounds.py: the quantity, the entry and the inputs behind it
    with pytest.raises(NonFiniteResultError, match=r"^dispersion omega\^2 has 2 non-finite entries \(nan at \[0, 1\]\) "
                                                   r"for assembly='B', k_n=.*wavevectors in \[0, 1\]"):
        dispersion(paper_assembly("B"), direction(0.0, 1.0, 2), k_n=KN, k_s=KS, n_branches=2)
