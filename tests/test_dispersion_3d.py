"""Bloch dispersion and exact long waves of sphere assemblies (3-D) against independent references.

References written here from the equations, none from the code under test:
* fcc with central springs (``K_s = G = 0``): ``m omega^2 U = K_n sum_nn (1 - cos k.l) n n^T U`` over the
  12 nearest neighbours of the primitive lattice; the conventional cell (4 spheres) folds it by the
  3 reciprocal vectors ``(2 pi/a) e_i`` that the fcc reciprocal (bcc) lattice does not have;
* any sphere cell with tangential springs and rotations: a dense Bloch matrix assembled bond by bond in
  a Python loop, neighbours found by brute force, from the relative motion written with projectors
  ``K_n n n + K_s (I - n n)`` and ``G_t n n + G (I - n n)`` (no tangent frame, no ``kinematic_matrix_3d``);
* folding: the spectrum of a 2x2x2 supercell at ``k`` is the union of the unit cell's at ``k + G``;
* long waves: ``c(n)`` against the Christoffel matrix of the periodic C^M of ``identify`` (static
  condensation, another code path) and, for fcc central springs, the closed form ``C11 = 2 C12 = 2 C44
  = 2 K_n / a``; ``d(n)`` against the ``k^4`` term of the closed form (``1 - cos x = x^2/2 - x^4/24 + ...``);
* a random packing: shift-invert against dense eigh, and the expansion against a Richardson
  extrapolation of the lowest branches at small ``k``.
"""

import itertools

import numpy as np
import pytest

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system, dispersion
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.mechanics.longwave import long_wave

KN, KS = 17.5, 8.75
#: the eigensolver of disks only (bloch_subspace.py), which sphere assemblies refuse
DISKS_ONLY_METHOD = "subspace"
RHO = 2650.0
SQ2 = np.sqrt(2.0)
#: general wave vectors (1/mm), off every symmetry axis, and the three kinds of cube axis
K_GENERAL = np.array([[0.3, 0.7, -1.1], [1.9, 0.2, 0.45], [-2.2, 1.3, 0.6], [0.05, -0.9, 2.7]])
K_AXES = np.array([[1.1, 0.0, 0.0], [0.8, 0.8, 0.0], [0.7, 0.7, 0.7]])


def sphere_mass(R):
    """m = rho 4/3 pi R^3 in kN s^2/mm (1 kg/m^3 = 1e-15 kN s^2/mm^4)."""
    return RHO * 1e-15 * 4.0 / 3.0 * np.pi * R**3


def fcc_neighbours(d=1.0):
    """The 12 nearest-neighbour branch vectors of fcc of contact distance d: d/sqrt2 (+-1, +-1, 0) and permutations."""
    out = [np.array(s, float) * d / SQ2 for s in itertools.product((-1, 0, 1), repeat=3) if np.count_nonzero(s) == 2]
    assert len(out) == 12
    return np.array(out)


def fcc_closed_form(k, k_n, m):
    """omega^2 [3] of the primitive fcc lattice with central springs at wave vector k."""
    L = fcc_neighbours()
    n = L / np.linalg.norm(L, axis=1)[:, None]
    D = sum(k_n * (1 - np.cos(k @ l)) * np.outer(e, e) for l, e in zip(L, n))
    return np.linalg.eigvalsh(D / m)


def bond_list(asm):
    """Every touching (or overlapping) pair once, by brute force over the 27 images: (a, b, l) with l the branch
    vector from a to the image of b."""
    x, R, cell = asm.centres, asm.radii, asm.cell
    bonds = []
    for a in range(len(R)):
        for b in range(a, len(R)):
            for s in itertools.product((-1, 0, 1), repeat=3):
                l = x[b] + cell @ np.array(s, float) - x[a]
                if a == b and (not any(s) or tuple(s) < (0, 0, 0)):
                    continue           # a sphere and its own image: each bond once (s and -s are one bond)
                if np.linalg.norm(l) <= (R[a] + R[b]) * (1 + 1e-9):
                    bonds.append((a, b, l))
    return bonds


def cross_matrix(n):
    """[n]_x with [n]_x w = n x w."""
    return np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])


def dense_bloch(asm, k, k_n, k_s, G, G_t, rotations=True):
    """(K(k), M) dense, bond by bond: delta = u_b - u_a - (R_a w_a + R_b w_b) x n = u_b - u_a + [n]_x (R_a w_a + R_b w_b),
    theta = w_b - w_a, energy delta^H (K_n nn + K_s (I - nn)) delta + theta^H (G_t nn + G (I - nn)) theta, phase
    exp(i k.l) on the b end."""
    ng = len(asm.radii)
    per = 6 if rotations else 3
    K = np.zeros((per * ng, per * ng), dtype=complex)
    for a, b, l in bond_list(asm):
        n = l / np.linalg.norm(l)
        nn = np.outer(n, n)
        ph = np.exp(1j * (k @ l))
        Ra, Rb = asm.radii[a], asm.radii[b]
        # rows: delta (3), theta (3); columns: the DOFs of a, then b (times the phase)
        La = np.zeros((6, per), dtype=complex)
        Lb = np.zeros((6, per), dtype=complex)
        La[:3, :3], Lb[:3, :3] = -np.eye(3), np.eye(3)
        if rotations:
            La[:3, 3:], Lb[:3, 3:] = Ra * cross_matrix(n), Rb * cross_matrix(n)
            La[3:, 3:], Lb[3:, 3:] = -np.eye(3), np.eye(3)
        Lb = Lb * ph
        Dl = np.zeros((6, 6))
        Dl[:3, :3] = k_n * nn + k_s * (np.eye(3) - nn)
        Dl[3:, 3:] = G_t * nn + G * (np.eye(3) - nn)
        cols_a = slice(per * a, per * a + per)
        cols_b = slice(per * b, per * b + per)
        Lfull = np.zeros((6, per * ng), dtype=complex)
        Lfull[:, cols_a] += La
        Lfull[:, cols_b] += Lb
        K += Lfull.conj().T @ Dl @ Lfull
    m = sphere_mass(asm.radii)
    diag = np.concatenate([[mg] * 3 + ([0.4 * mg * R**2] * 3 if rotations else []) for mg, R in zip(m, asm.radii)])
    return K, diag


def dense_omega2(asm, k, **kw):
    K, M = dense_bloch(asm, k, **kw)
    s = 1 / np.sqrt(M)
    return np.linalg.eigvalsh(s[:, None] * K * s[None, :])


# ---- fcc central springs: the closed form, every branch -------------------------------------------------------

def test_fcc_central_springs_every_branch_matches_the_folded_closed_form():
    asm = from_spec("fcc:1:1:1")
    a = SQ2
    k = np.vstack([K_GENERAL, K_AXES])
    res = dispersion(asm, k, k_n=KN, k_s=0.0, n_branches=12)
    assert res.diagnostics["rotations"] is False and res.omega.shape == (7, 12)
    m = sphere_mass(0.5)
    folds = [np.zeros(3)] + [2 * np.pi / a * e for e in np.eye(3)]
    for kv, w in zip(k, res.omega):
        ref = np.sort(np.concatenate([fcc_closed_form(kv + G, KN, m) for G in folds]))
        # eigh is backward stable: |d lambda| <= c n eps |K| with n = 12 DOFs, so 1e-12 of the largest omega^2
        # bounds the eigensolver and the round-off of the 1/sqrt2 normals by orders of magnitude
        np.testing.assert_allclose(w**2, ref, rtol=0, atol=1e-12 * ref.max())


# ---- tangential springs and rotations: the dense bond-by-bond reference -----------------------------------

@pytest.mark.parametrize("spec,G,G_t", [("sc:1:1:1", 0.0, 0.0), ("sc:1:1:1", 0.3, 0.1), ("bcc:1:1:1", 0.3, 0.1),
                                        ("fcc:1:1:1", 0.0, 0.0), ("fcc:1:1:1", 0.3, 0.1)])
def test_crystals_with_tangential_springs_and_rotations_match_the_bond_by_bond_matrix(spec, G, G_t):
    asm = from_spec(spec)
    res = dispersion(asm, np.vstack([K_GENERAL, K_AXES]), k_n=KN, k_s=KS, G=G, G_t=G_t,
                     n_branches=6 * asm.n_grains)
    assert res.diagnostics["rotations"] is True and res.diagnostics["dim"] == 3
    for kv, w in zip(res.wavevectors, res.omega):
        ref = dense_omega2(asm, kv, k_n=KN, k_s=KS, G=G, G_t=G_t)
        # the same backward-stability bound on at most 24 DOFs; the rotary inertia 2/5 m R^2 enters the
        # reference independently, so a wrong inertia or lever arm misses by orders more than this
        np.testing.assert_allclose(w**2, np.clip(ref, 0, None), rtol=0, atol=1e-11 * ref.max())


def test_sphere_mass_rotary_inertia_and_the_acoustic_count():
    bs = bloch_system(from_spec("bcc:1:1:1"), k_n=KN, k_s=KS, G=0.3)
    m = sphere_mass(0.5)
    # 2 spheres x (u1, u2, u3, w1, w2, w3): m on the translations, 2/5 m R^2 on every rotation, in that order
    np.testing.assert_allclose(bs.mass, np.tile([m, m, m, 0.1 * m, 0.1 * m, 0.1 * m], 2), rtol=1e-15)
    np.testing.assert_array_equal(bs.kind, np.tile(np.arange(6), 2))
    assert bs.dim == 3 and bs.n_acoustic == 3
    a = 2 / np.sqrt(3)
    assert bs.mean_density == pytest.approx(2 * m / a**3, rel=1e-14)     # two spheres per conventional cube
    # K_s = 0 with G > 0: the rotations are kept and the three uniform rotations are free: six zero branches at k = 0
    bs0 = bloch_system(from_spec("fcc:1:1:1"), k_n=KN, k_s=0.0, G=0.3)
    assert bs0.system.rotations and bs0.n_acoustic == 6
    w = dispersion(None, [[0.0, 0.0, 0.0]], bloch=bs0, k_n=KN, k_s=0.0, n_branches=7).omega[0]
    assert np.all(w[:6] <= 1e-6 * w[6]) and w[6] > 0       # round-off zeros below a finite optical branch
    # central springs alone: rotations dropped as in identify, three acoustic branches
    assert bloch_system(from_spec("fcc:1:1:1"), k_n=KN, k_s=0.0).n_acoustic == 3


def test_shares_of_a_longitudinal_and_a_transverse_mode_along_a_cube_axis():
    asm = from_spec("fcc:1:1:1")
    res = dispersion(asm, [[0.6, 0.0, 0.0]], k_n=KN, k_s=0.0, n_branches=3)
    # along [100] with central springs the lowest pair is transverse (c = C44) and the third longitudinal (C11):
    # shares are exactly (0, 1, 0) and (1, 0, 0) up to round-off of the normalised modes
    np.testing.assert_allclose(res.shares[0], [[0, 1, 0], [0, 1, 0], [1, 0, 0]], atol=1e-12)
    assert res.labels == ("acoustic",) * 3


# ---- folding -------------------------------------------------------------------------------------------------

def test_a_2x2x2_supercell_has_the_unit_cell_spectrum_at_the_folded_wave_vectors():
    one, eight = from_spec("fcc:1:1:1"), from_spec("fcc:2:2:2")
    a = SQ2
    kv = np.array([0.41, -0.77, 1.3])
    consts = dict(k_n=KN, k_s=KS, G=0.3, G_t=0.1)
    big = dispersion(eight, [kv], n_branches=192, **consts).omega[0]
    folds = [np.pi / a * np.array(s, float) for s in itertools.product((0, 1), repeat=3)]
    small = dispersion(one, [kv + G for G in folds], n_branches=24, **consts).omega
    ref = np.sort(small.ravel())
    # both dense eigh: backward-stable on 192 and 24 DOFs, 1e-11 of the largest omega^2 bounds both
    np.testing.assert_allclose(big**2, ref**2, rtol=0, atol=1e-11 * ref.max() ** 2)


# ---- long waves ------------------------------------------------------------------------------------------------

def unit(v):
    v = np.atleast_2d(np.asarray(v, float))
    return v / np.linalg.norm(v, axis=1)[:, None]


N_DIRS = unit([[1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 2, 3], [3, -1, 2], [-2, 1, 4], [0.2, 0.9, -0.4]])


def voigt_christoffel(C, n):
    """eigenvalues of Gamma_ik = C_ijkl n_j n_l with C [6, 6] in the order 11, 22, 33, 23, 13, 12 (engineering
    shears): the full tensor written entry by entry."""
    pair = {(0, 0): 0, (1, 1): 1, (2, 2): 2, (1, 2): 3, (2, 1): 3, (0, 2): 4, (2, 0): 4, (0, 1): 5, (1, 0): 5}
    Cf = np.zeros((3, 3, 3, 3))
    for i, j, k, l in itertools.product(range(3), repeat=4):
        Cf[i, j, k, l] = C[pair[i, j], pair[k, l]]
    return np.linalg.eigvalsh(np.einsum("ijkl,mj,ml->mik", Cf, n, n))


def test_fcc_central_springs_long_waves_against_the_closed_form_c_and_d():
    asm = from_spec("fcc:1:1:1")
    lw = long_wave(asm, k_n=KN, k_s=0.0)
    c, d = lw.coefficients(N_DIRS)
    a = SQ2
    C11, C12 = 2 * KN / a, KN / a          # C11 = 2 C12 = 2 C44 = 2 K_n / a (Cauchy relation, one sphere per site)
    C = np.zeros((6, 6))
    C[:3, :3] = C12
    np.fill_diagonal(C[:3, :3], C11)
    C[3:, 3:] = np.eye(3) * C12
    np.testing.assert_allclose(c, voigt_christoffel(C, N_DIRS), rtol=1e-10)
    # d: rho_bar omega^2 = (K_n / V_p) sum_nn [(k.l)^2/2 - (k.l)^4/24] n n^T, V_p = a^3/4 per sphere; d_b is the
    # eigenvalue of the k^4 matrix on each eigenspace of the k^2 one (degenerate pairs along the cube axes)
    L = fcc_neighbours()
    e = L / np.linalg.norm(L, axis=1)[:, None]
    Vp = a**3 / 4
    for n, cb, db in zip(N_DIRS, c, d):
        D2 = sum(KN * (n @ l) ** 2 / 2 * np.outer(u, u) for l, u in zip(L, e)) / Vp
        D4 = sum(-KN * (n @ l) ** 4 / 24 * np.outer(u, u) for l, u in zip(L, e)) / Vp
        h, v = np.linalg.eigh(D2)
        want = []
        i = 0
        while i < 3:
            j = i + 1
            while j < 3 and h[j] - h[i] < 1e-9 * h[-1]:
                j += 1
            want += list(np.linalg.eigvalsh(v[:, i:j].T @ D4 @ v[:, i:j]))
            i = j
        np.testing.assert_allclose(cb, h, rtol=1e-10)
        # the k^4 term by the expansion: real solves and products, round-off ~1e-14 of |d|; 1e-10 as the brief asks
        np.testing.assert_allclose(db, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())


@pytest.mark.parametrize("spec,G,G_t", [("sc:1:1:1", 0.0, 0.0), ("bcc:1:1:1", 0.3, 0.1), ("fcc:1:1:1", 0.0, 0.0),
                                        ("fcc:1:1:1", 0.3, 0.1)])
def test_long_wave_c_is_the_christoffel_matrix_of_the_periodic_C_M(spec, G, G_t):
    asm = from_spec(spec)
    lw = long_wave(asm, k_n=KN, k_s=KS, G=G, G_t=G_t)
    C_M = identify(asm, bc="periodic", tensors=("C_M",), k_n=KN, k_s=KS, G=G, G_t=G_t).C_M
    c, _ = lw.coefficients(N_DIRS)
    # touching contacts: H_2 / V is exactly the Christoffel matrix of the relaxed periodic C^M; both are
    # solves of a well-conditioned real system (cond ~ K_n / K_s), round-off far below 1e-10
    np.testing.assert_allclose(c, voigt_christoffel(C_M, N_DIRS), rtol=1e-10)
    assert lw.dim == 3 and lw.rho_bar == pytest.approx(asm.n_grains * sphere_mass(0.5) / asm.volume, rel=1e-14)


def test_gear_modes_of_a_bipartite_crystal_without_rolling_stiffness_are_refused_by_the_long_waves():
    from grainmech.runtime.mechanics.factor import FloppyModeError

    with pytest.raises(FloppyModeError, match="singular"):
        long_wave(from_spec("bcc:1:1:1"), k_n=KN, k_s=KS)


# ---- a random sphere packing ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def packing():
    return from_spec("spheres:64:0")


@pytest.mark.parametrize("solver", ["splu", "cholmod"])
def test_packing_shift_invert_agrees_with_dense_eigh(packing, solver):
    from grainmech.runtime.mechanics.factor import cholmod_available

    if solver == "cholmod" and not cholmod_available():
        pytest.skip("scikit-sparse (CHOLMOD) not installed")
    bs = bloch_system(packing, k_n=KN, k_s=KS)
    zone = np.pi / packing.cell[0, 0]
    k = np.array([[0.0, 0.0, 0.0], [0.3, 0.1, -0.2], [-0.5, 0.8, 0.4]]) * zone
    d = dispersion(None, k, bloch=bs, k_n=KN, k_s=KS, n_branches=8, method="dense")
    s = dispersion(None, k, bloch=bs, k_n=KN, k_s=KS, n_branches=8, method="sparse", solver=solver)
    # shift-invert with tol = 0 converges to ARPACK's machine precision on (Kt - sigma I)^-1: the eigenvalues of
    # Kt to ~1e-12 of its norm; the bound of the 2-D test (1e-9 relative, 1e-6 of the largest omega for the
    # zero modes at k = 0, whose omega = sqrt(round-off) is all noise)
    np.testing.assert_allclose(s.omega, d.omega, rtol=1e-9, atol=1e-6 * d.omega.max())
    assert d.diagnostics["n_dofs"] == 6 * (64 - d.diagnostics["n_rattlers"]) and s.diagnostics["solver"] == solver


def test_packing_long_waves_against_a_richardson_extrapolation_of_the_lowest_branches(packing):
    bs = bloch_system(packing, k_n=KN, k_s=KS)
    lw = long_wave(None, bloch=bs, k_n=KN, k_s=KS)
    n = unit([[1, 2, 3], [0.2, 0.9, -0.4]])
    c, d = lw.coefficients(n)
    zone = np.pi / packing.cell[0, 0]
    _, parts = lw.coefficient_parts(n)
    for nv, cb, db, inertia in zip(n, c, d, parts["inertia"]):
        eps = 0.03 * zone
        ks = eps * np.arange(1, 5)
        w = dispersion(None, ks[:, None] * nv[None, :], bloch=bs, k_n=KN, k_s=KS, n_branches=3).omega
        f = bs.mean_density * w**2 / ks[:, None] ** 2          # = c + d k^2 + e k^4 + g k^6 + ...
        # the cubic in k^2 through the four points: c and d with the k^4 and k^6 terms eliminated
        coef = np.linalg.solve(np.vander(ks**2, 4, increasing=True), f)
        # c: truncation (the k^8 term, ~1e-11 here) and round-off of eigh (~1e-16 of the largest omega^2 of the
        # cell, 1e4 times the acoustic ones at these k) stay below 1e-8
        np.testing.assert_allclose(coef[0], cb, rtol=1e-8)
        # d is a correction d k^2 / c ~ 1e-3 of f here: the same round-off divided by it is ~1e-7 of d; 1e-4 is
        # the bound, still a hundred times below the fluctuation field's inertia part of d, which a wrong
        # expansion would lose
        np.testing.assert_allclose(coef[1], db, rtol=1e-4)
        assert np.all(np.abs(inertia) > 1e-2 * np.abs(db))


# ---- bad input -----------------------------------------------------------------------------------------------

def test_wave_vectors_of_the_wrong_dimension_are_refused_by_name():
    with pytest.raises(ValueError, match=r"^wavevectors are 2-D \(\[m, 2\]\) but the assembly has spheres \(3-D"):
        dispersion(from_spec("sc:1:1:1"), [[0.1, 0.2]], k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match=r"^wavevectors are 3-D \(\[m, 3\]\) but the assembly has disks \(2-D"):
        dispersion(from_spec("A"), [[0.1, 0.2, 0.3]], k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match=r"^method='subspace' is for disks \(2-D\)"):
        # the disks' folded-wave method, refused before it is reached (so no test of bloch_subspace.py)
        dispersion(from_spec("sc:1:1:1"), [[0.1, 0.2, 0.3]], k_n=KN, k_s=KS, method=DISKS_ONLY_METHOD)
    with pytest.raises(ValueError, match=r"^G_t \(twisting stiffness about the normal\) exists for spheres only"):
        bloch_system(from_spec("A"), k_n=KN, k_s=KS, G_t=0.1)
    with pytest.raises(ValueError, match=r"^k_ns must be 0 for spheres"):
        bloch_system(from_spec("sc:1:1:1"), k_n=KN, k_s=KS, k_ns=1.0)
    with pytest.raises(ValueError, match=r"^3-D directions must be vectors \[m, 3\]"):
        long_wave(from_spec("sc:1:1:1"), k_n=KN, k_s=KS).coefficients([0.3])
    with pytest.raises(ValueError, match=r"^LongWave.to_dict takes angles"):
        long_wave(from_spec("sc:1:1:1"), k_n=KN, k_s=KS).to_dict([0.0])
    from grainmech.runtime.mechanics.dispersion import micro_inertia

    with pytest.raises(ValueError, match=r"^micro_inertia: the micromorphic continuum is 2-D only"):
        micro_inertia(bloch_system(from_spec("sc:1:1:1"), k_n=KN, k_s=KS))


def test_unit_conversion_of_the_sphere_mass():
    # rho in kg/m^3 times 1e-15 is kN s^2/mm^4: a 1 mm sphere of quartz is 1.3875e-6 kg = 1.3875e-12 kN s^2/mm
    assert KG_PER_M3 == 1e-15
    bs = bloch_system(from_spec("sc:1:1:1"), k_n=KN, k_s=KS)
    assert bs.mass[0] == pytest.approx(2650 * (4 / 3) * np.pi * 0.125 * 1e-9 * 1e-6, rel=1e-14)
