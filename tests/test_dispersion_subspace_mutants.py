"""The folded-wave subspace path against values it does not compute itself (docs/testing.md, bloch_subspace).

Written for the mutants of ``runtime/mechanics/bloch_subspace.py`` and of the subspace branch of
``dispersion()`` that ``test_dispersion_subspace.py`` let survive.  Only the public names are called
(``reciprocal``, ``reduce_to_zone``, ``FoldedWaves(bs, solver=, margin=)`` with ``select``, ``basis``,
``solve``, and ``dispersion(..., method="subspace", tol=, subspace_min_dofs=)``).  The references:

- the reciprocal basis from ``a_i . b_j = 2 pi delta_ij`` and the zone by brute force over a grid of
  reciprocal vectors;
- the hexagonal lattice of equal disks with ``K_s = 0`` (one grain per primitive cell, every grain a
  centre of symmetry): no internal relaxation, so the long-wave correctors vanish, the folded wave of
  ``G`` is ``exp(i G.x_g)`` on each grain's translation, and the Christoffel matrix per grain is
  ``sum_b k_n (q.n_b)^2 n_b n_b = (3/8) k_n (|q|^2 I + 2 q q)`` over the three contact directions
  ``n_b`` 60 degrees apart (``sum_b n_i n_j n_k n_l = (3/8)(d_ij d_kl + d_ik d_jl + d_il d_jk)``): the
  estimates ``(3/8) k_n |q|^2 / m_g`` (transverse) and ``(9/8) k_n |q|^2 / m_g`` (longitudinal);
- its dispersion ``m_g omega^2 = eig sum_b 2 k_n (1 - cos k.n_b) n_b n_b`` folded into the supercell;
- dense ``numpy.linalg.eigh`` of the Bloch matrix ``K(k)`` assembled by :func:`bloch_system`.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from grainmech.runtime.assembly import hexagonal
from grainmech.runtime.mechanics.bloch_subspace import FoldedWaves, reciprocal, reduce_to_zone
from grainmech.runtime.mechanics.dispersion import bloch_system
from helpers import eigenvalue_roundoff, folded_hexagonal_closed_form, largest_eigenvalue, ritz_residual_bound

KN = 17.5
RHO = 2650.0
M_GRAIN = RHO * 1e-15 * np.pi * 0.25          # a disk of d = 1 mm, t = 1 mm, kN s^2/mm


@pytest.fixture(scope="module")
def hex4():
    """The hexagonal 4 x 4 cell (16 grains, 48 contacts) with ``K_s = 0``: translations only (32 DOFs)."""
    bs = bloch_system(hexagonal(4, 4), k_n=KN, k_s=0.0, rho=RHO)
    return bs, FoldedWaves(bs)


def test_reciprocal_basis_of_an_oblique_cell_by_its_definition():
    cell = np.array([[1.3, 0.9], [0.2, 0.7]])          # columns a_1, a_2; not symmetric, not diagonal
    b = reciprocal(cell)
    np.testing.assert_allclose(cell.T @ b, 2 * np.pi * np.eye(2), atol=1e-13)
    # the hexagonal cell by hand: diag(nx d, ny sqrt(3)/2 d)
    np.testing.assert_allclose(reciprocal(hexagonal(4, 6).cell), np.diag([2 * np.pi / 4, 4 * np.pi / (6 * np.sqrt(3))]),
                               rtol=1e-15)
    # integer input is a float cell
    np.testing.assert_allclose(reciprocal(np.array([[2, 1], [0, 3]])), 2 * np.pi * np.linalg.inv([[2.0, 1.0], [0.0, 3.0]]).T)


def test_zone_reduction_by_brute_force_on_an_oblique_cell():
    cell = np.array([[1.0, 0.95], [0.0, 0.25]])          # strongly oblique: rounding the coordinates is not enough
    b = 2 * np.pi * np.linalg.inv(cell).T                  # by its definition, not by reciprocal()
    grid = np.array([[i, j] for i in range(-80, 81) for j in range(-80, 81)], float) @ b.T
    rng = np.random.default_rng(7)
    for k in rng.uniform(-30, 30, (25, 2)):
        G0, k_r = reduce_to_zone(k, b)
        best = grid[np.argmin(np.sum((k - grid) ** 2, axis=1))]
        np.testing.assert_allclose(G0, best, atol=1e-9)
        np.testing.assert_allclose(k_r, k - best, atol=1e-9)


def _nearest_by_enumeration(k, b):
    """``(d^2, (i, j))``: the lattice point ``i b_1 + j b_2`` nearest to ``k`` for ``b = [[b11, b12], [0, b22]]`` (b_1
    along x), by enumerating every point within the distance ``R`` of the rounded one: rows ``j`` with
    ``|j b22 - k_y| <= R``, in each row the ``i`` with ``|i b11 + j b12 - k_x| <= R``."""
    f = np.round(np.linalg.solve(b, k))
    R = np.linalg.norm(k - b @ f) + 1e-12
    best = (np.inf, None)
    for j in range(int(np.floor((k[1] - R) / b[1, 1])), int(np.ceil((k[1] + R) / b[1, 1])) + 1):
        x0 = k[0] - j * b[0, 1]
        for i in range(int(np.floor((x0 - R) / b[0, 0])), int(np.ceil((x0 + R) / b[0, 0])) + 1):
            d2 = float(np.sum((k - b @ [i, j]) ** 2))
            best = min(best, (d2, (i, j)), key=lambda x: x[0])
    return best[0], np.array(best[1], float), f


@pytest.mark.parametrize("b2, span", [((0.5, 0.8), 15), ((-0.45, 0.85), 15), ((0.9, 0.3), 15), ((0.99, 0.05), 3),
                                      ((-3.7, 0.02), 3)])
def test_zone_reduction_finds_the_nearest_reciprocal_vector_of_oblique_bases(b2, span):
    # the first three: the nearest vector is, for some k, one step off the rounded coordinates along b_1 or b_2
    # (either sign), so each of these neighbours must be a candidate; the last two are so oblique (b_2 - b_1 far
    # shorter than b_1 and b_2) that it is up to 2 and 18 steps off them (measured; the 3 x 3 neighbours of the
    # rounded coordinates missed it for 9 and 54 of these 60 wave vectors)
    b = np.array([[1.0, b2[0]], [0.0, b2[1]]])
    steps = set()
    for k in np.random.default_rng(11).uniform(-span, span, (60, 2)):
        G0, k_r = reduce_to_zone(k, b)
        d2, ij, f = _nearest_by_enumeration(k, b)
        np.testing.assert_allclose(k_r @ k_r, d2, rtol=1e-9, atol=1e-12)     # as near as the nearest
        c = np.linalg.solve(b, G0)
        np.testing.assert_allclose(c, np.round(c), atol=1e-6)                # a reciprocal vector
        np.testing.assert_allclose(k_r, k - G0, atol=1e-12)
        steps.add(tuple(int(s) for s in ij - f))
    if b2[1] >= 0.3:
        assert steps >= {(0, 0), (0, 1), (0, -1)} or steps >= {(0, 0), (1, 0), (-1, 0)}, steps
    else:
        assert max(max(abs(s) for s in st) for st in steps) > 1, steps


def _hex_estimates(q):
    """[g, 2] ``(3/8, 9/8) k_n |q|^2 / m_g``: the two Christoffel estimates of the hexagonal lattice by hand."""
    q2 = np.sum(q**2, axis=1)
    return np.stack([3 / 8 * KN * q2, 9 / 8 * KN * q2], axis=1) / M_GRAIN


def _brute_selection(k_r, b, nb, margin, R=12, estimates=_hex_estimates):
    i = np.arange(-R, R + 1, dtype=float)
    G = np.stack(np.meshgrid(i, i, indexing="ij"), axis=-1).reshape(-1, 2) @ b.T
    est = estimates(k_r[None, :] + G)
    cut = margin * np.sort(est.ravel())[nb - 1]
    return G[est[:, 0] <= cut]


def _rows(G):
    return G[np.lexsort((G[:, 1], G[:, 0]))]


@pytest.mark.parametrize("nb, margin, k_frac", [(6, 2.0, (0.31, -0.12)), (1, 1.0, (0.07, 0.41)), (4, 1.0, (0.07, 0.41)),
                                                (12, 3.5, (-0.23, 0.18)), (30, 2.0, (0.44, 0.02))])
def test_selection_of_G_is_the_hand_christoffel_cut_on_the_hexagonal_lattice(nb, margin, k_frac):
    bs = bloch_system(hexagonal(4, 4), k_n=KN, k_s=0.0, rho=RHO)
    fw = FoldedWaves(bs, margin=margin)
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    k_r = b @ np.array(k_frac)
    got = fw.select(k_r, nb)
    want = _brute_selection(k_r, b, nb, margin)
    assert got.shape == want.shape, (got.shape, want.shape)
    np.testing.assert_allclose(_rows(got), _rows(want), atol=1e-12)


def test_folded_waves_of_the_hexagonal_lattice_are_plane_waves_on_the_translations(hex4):
    bs, fw = hex4
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    k_r = b @ np.array([0.21, -0.33])
    G = np.array([[0, 0], [1, 0], [-1, 2], [3, -1]], float) @ b.T
    V = fw.basis(k_r, G)
    assert V.shape == (bs.n_dofs, 2 * G.shape[0]) and V.dtype == complex
    x = bs.system.centres[bs.system.dofs // 3]
    kind = bs.system.dofs % 3
    want = np.zeros(V.shape, dtype=complex)
    for j, g in enumerate(G):
        for a in (0, 1):
            want[kind == a, 2 * j + a] = np.exp(1j * (x[kind == a] @ g))
    np.testing.assert_allclose(V, want, atol=1e-12)


def _hex_closed_form(k_r, cell, nx, ny, n):
    """The ``n`` lowest ``omega^2`` of the hexagonal ``nx x ny`` supercell at ``k_r`` (``helpers``)."""
    return folded_hexagonal_closed_form(k_r, cell, nx, ny, KN, M_GRAIN)[:n]


def test_ritz_values_on_the_hexagonal_lattice_are_the_folded_closed_form(hex4):
    # the plane waves are exact eigenvectors of a lattice of one grain per primitive cell: the Ritz values are
    # the eigenvalues themselves, the residuals vanish and so do the estimates
    bs, fw = hex4
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    for frac, nb in (((0.21, -0.33), 6), ((0.5, 0.0), 4), ((-0.37, 0.08), 9)):
        k_r = b @ np.array(frac)
        theta, U, est, info = fw.solve(k_r, nb)
        np.testing.assert_allclose(theta, _hex_closed_form(k_r, bs.cell, 4, 4, nb), rtol=1e-10)
        assert theta.shape == (nb,) and U.shape == (bs.n_dofs, nb) and est.shape == (nb,)
        assert np.all(np.abs(est) < 1e-12)
        K = bs.K(k_r).toarray()
        # eigenvectors up to round-off: the residual of each column within the first-order bound of a Ritz pair of
        # the p = basis + nb columns (one refinement) with Gram sums over the 48 contact rows (helpers); measured
        # 0.4 .. 170 eps ||K|| ||u_j|| on five OpenBLAS kernel families, the bound p (48 + p) = 448 .. 2449 times
        # that, i.e. <= 6e-13 ||K|| ||u_j||, far below the O(||K|| ||u_j||) of a wrong vector (the entrywise atol
        # this replaces, 1e-9 theta_max m_max, was 0.75 eps ||K|| ||U||: below the round-off of the entries that
        # vanish by polarisation, each a sum of 12 terms of ~1e6)
        p = info["basis_columns"] + nb
        res = np.linalg.norm(K @ U - bs.mass[:, None] * U * theta[None, :], axis=0)
        bound = ritz_residual_bound(K, bs.mass, U, theta, p, fw.cs.shape[0])
        assert np.all(res <= bound), (res, bound)
        np.testing.assert_allclose(U.conj().T @ (bs.mass[:, None] * U), np.eye(nb), atol=1e-10)
        assert info == {"n_G": len(_brute_selection(k_r, b, nb, 2.0)),
                        "basis_columns": 2 * len(_brute_selection(k_r, b, nb, 2.0)), "stages": 1}


def _disordered(nx, ny, seed):
    """The hexagonal lattice with radii ``0.5 (1 + 0.02 u) + 0.02`` and centres moved by ``0.01 u`` (u uniform in
    [-1, 1]): every neighbour overlaps by a different amount along a perturbed direction."""
    from grainmech.runtime.assembly import Assembly

    a = hexagonal(nx, ny)
    rng = np.random.default_rng(seed)
    r = 0.5 * (1 + 0.02 * rng.uniform(-1, 1, a.n_grains)) + 0.02
    x = np.mod(a.centres + 0.01 * rng.uniform(-1, 1, a.centres.shape), np.diag(a.cell))
    return Assembly(centres=x, radii=r, cell=a.cell, name=f"disordered {nx}x{ny} seed {seed}")


@pytest.fixture(scope="module")
def disordered12():
    """144 disordered grains with rotations (``K_ns``, ``G`` > 0): 432 DOFs, 16 setup solves."""
    bs = bloch_system(_disordered(12, 12, 3), k_n=KN, k_s=8.75, k_ns=0.3, G=0.05, rho=RHO)
    return bs, FoldedWaves(bs)


def _dense_pencil(bs, k_r):
    import scipy.linalg as sl

    K = bs.K(k_r).toarray()
    return K, sl.eigh(K, np.diag(bs.mass), eigvals_only=True)


def test_solve_against_dense_eigh_and_the_estimate_against_an_independent_rayleigh_ritz(disordered12):
    import scipy.linalg as sl

    bs, fw = disordered12
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    for frac, nb in (((0.21, -0.33), 6), ((0.45, 0.1), 4)):
        k_r = b @ np.array(frac)
        theta, U, est, info = fw.solve(k_r, nb)
        K, lam_all = _dense_pencil(bs, k_r)
        lam = lam_all[:nb]
        # the unrefined Ritz values: Rayleigh-Ritz of the dense pencil on the folded-wave basis
        V = fw.basis(k_r, fw.select(k_r, nb))
        t_u = sl.eigh(V.conj().T @ K @ V, V.conj().T @ (bs.mass[:, None] * V), eigvals_only=True)[:nb]
        err_u = (t_u - lam) / lam
        assert np.all(err_u > 1e-7)                      # a basis of long waves only: not exact
        # est estimates the relative error of the unrefined values (measured 0.7 .. 1.2 of it)
        assert np.all((est > 0.5 * err_u) & (est < 1.5 * err_u)), (est, err_u)
        # the refined values: lambda <= theta <= unrefined (interlacing), and better (measured 5 to 35 times)
        err = (theta - lam) / lam
        # up to the round-off of the two eigenvalue computations (helpers.eigenvalue_roundoff: <= 1.1e-11 lambda_i
        # here, while the refined values stay >= 6e-8 lambda_i above lambda_i and > 5e-8 lambda_i below t_u)
        slack = eigenvalue_roundoff(lam_all[-1], bs.n_dofs, fw.cs.shape[0])
        assert np.all(theta - lam >= -slack) and np.all(theta <= t_u + slack) and np.all(err < 0.5 * err_u)
        assert np.all(theta - lam <= est * lam + slack)
        # the Ritz vectors of K(k_r), M-orthonormal
        np.testing.assert_allclose(U.conj().T @ (bs.mass[:, None] * U), np.eye(nb), atol=1e-10)
        rq = np.real(np.sum(U.conj() * (K @ U), axis=0))
        np.testing.assert_allclose(rq, theta, rtol=1e-10)
        assert info["basis_columns"] == V.shape[1] == 2 * info["n_G"]


def test_at_the_zone_centre_the_acoustic_pair_is_zero_with_a_zero_estimate(disordered12):
    bs, fw = disordered12
    theta, U, est, info = fw.solve(np.zeros(2), 6)
    _, lam = _dense_pencil(bs, np.zeros(2))
    scale = lam[5]
    np.testing.assert_allclose(theta[:2], 0.0, atol=1e-12 * scale)
    assert np.all(est[:2] == 0.0) and np.all(est[2:] > 1e-6)
    np.testing.assert_allclose(theta[2:], lam[2:6], rtol=1e-5)


def test_folded_waves_refusals_have_exact_words():
    import dataclasses

    from grainmech.runtime.mechanics.contacts import find_contacts

    asm = hexagonal(4, 4)
    bs = bloch_system(asm, k_n=KN, k_s=2.0, rho=RHO)
    with pytest.raises(ValueError, match=r"^method='subspace' needs the Bloch system's cell \(build it with "
                                         r"bloch_system\)$"):
        FoldedWaves(dataclasses.replace(bs, cell=None))
    with pytest.raises(ValueError, match="^" + re.escape(
            "method='subspace': K(0) has a uniform-rotation null mode (rotations kept, no contact has K_s); the "
            "folded long waves need exactly the two translational acoustic branches") + "$"):
        FoldedWaves(bloch_system(asm, k_n=KN, k_s=0.0, G=0.05, rho=RHO))
    for margin, shown in ((0.5, "0.5"), (float("nan"), "nan"), (float("inf"), "inf"), (-3.0, "-3.0"),
                          (0.999999, "0.999999")):
        with pytest.raises(ValueError, match=f"^margin must be a finite number >= 1, got {shown}$"):
            FoldedWaves(bs, margin=margin)
    with pytest.raises(ValueError, match=r"^unknown solver 'bogus'"):
        FoldedWaves(bs, solver="bogus")
    # a branch vector moved by a tenth of a grain: x_b - x_a + l is no longer a cell vector
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    l = c.l.copy()
    l[5] += [0.0, 0.1]
    moved = bloch_system(asm, k_n=KN, k_s=2.0, rho=RHO, contacts=dataclasses.replace(c, l=l))
    with pytest.raises(ValueError, match=r"^method='subspace': a branch vector is not x_b - x_a plus a cell vector$"):
        FoldedWaves(moved)
    # ... and by a whole cell vector it still is
    l = c.l.copy()
    l[5] += asm.cell[:, 1]
    FoldedWaves(bloch_system(asm, k_n=KN, k_s=2.0, rho=RHO, contacts=dataclasses.replace(c, l=l)))
    # the bound is 1e-8 of a cell vector, not relative to the cells crossed: two cells and 1e-6 more is refused
    l = c.l.copy()
    l[5] += 2.000001 * asm.cell[:, 1]
    with pytest.raises(ValueError, match="a branch vector is not x_b - x_a plus a cell vector"):
        FoldedWaves(bloch_system(asm, k_n=KN, k_s=2.0, rho=RHO, contacts=dataclasses.replace(c, l=l)))


def _zone_by_brute_force(k, b, R=40):
    i = np.arange(-R, R + 1, dtype=float)
    grid = np.stack(np.meshgrid(i, i, indexing="ij"), axis=-1).reshape(-1, 2) @ b.T
    return k - grid[np.argmin(np.sum((k - grid) ** 2, axis=1))]


def test_dispersion_subspace_on_the_hexagonal_lattice_by_hand():
    from grainmech.runtime.mechanics.dispersion import dispersion

    asm = hexagonal(4, 4)
    b = 2 * np.pi * np.linalg.inv(asm.cell).T
    # inside the zone, on the zone's edge, and several zones out (k = k_r + G_0)
    k = np.array([[0.3, -0.2], [0.5 * b[0, 0], 0.1], [2.9, 4.4], [-7.3, 1.6]])
    res = dispersion(asm, k, k_n=KN, k_s=0.0, rho=RHO, n_branches=6, method="subspace")
    d = res.diagnostics
    assert d["paths"] == ["subspace"] * 4 and d["n_subspace"] == 4
    assert d["tol"] == 1e-5 and type(d["tol"]) is float and d["margin"] == 2.0
    # at most 16 real solves: X_1 (2 monomials), X_2 and Z (3 each), two columns each (fewer where a
    # right-hand side vanishes, as on this lattice)
    assert type(d["setup_real_solves"]) is int and 0 < d["setup_real_solves"] <= 16
    assert 0.0 < d["setup_seconds"] <= d["seconds"]
    assert all(0.0 <= e < 1e-12 for e in d["omega_error_estimate"])
    assert d["n_G"] == [len(_brute_selection(_zone_by_brute_force(kv, b), b, 6, 2.0)) for kv in k]
    assert d["method"] == "subspace: Rayleigh-Ritz on folded long waves, one real factorisation, shift-invert fallback"
    assert res.labels == ("acoustic", "acoustic", "optical", "optical", "optical", "optical")
    bs = bloch_system(asm, k_n=KN, k_s=0.0, rho=RHO)
    for i, kv in enumerate(k):
        # the supercell's spectrum at k itself (not reduced): the folded closed form
        np.testing.assert_allclose(res.omega[i], np.sqrt(_hex_closed_form(kv, asm.cell, 4, 4, 6)), rtol=1e-10)
        # the modes are those of K(k), M-orthonormal
        U = res.modes[i]
        np.testing.assert_allclose(bs.K(kv) @ U, bs.mass[:, None] * U * res.omega[i] ** 2,
                                   atol=1e-9 * res.omega[i].max() ** 2 * bs.mass.max())
        np.testing.assert_allclose(U.conj().T @ (bs.mass[:, None] * U), np.eye(6), atol=1e-10)
    off = dispersion(asm, k, k_n=KN, k_s=0.0, rho=RHO, n_branches=6, method="subspace", return_modes=False)
    assert off.modes is None
    np.testing.assert_allclose(off.omega, res.omega, rtol=1e-12)


def _dense_stages(bs, fw, k_r, nb, tol=0.0):
    """The two stages of ``FoldedWaves.solve`` recomputed with dense matrices and a dense ``R_0`` (the
    pseudo-inverse of ``K(0)`` between the projections that remove ``M E`` and the mass-weighted mean
    translation), the second on the branches whose first estimate is above ``2 tol``:
    ``(lam, [(theta, est) of stage 1 and of stage 2 (est of every branch: the first where not redone)],
    theta of the second refinement)``."""
    import scipy.linalg as sl

    M = bs.mass
    E = fw.E
    Pr = np.eye(bs.n_dofs) - (M[:, None] * E) @ E.T / fw.m
    R0 = Pr.T @ np.linalg.pinv(bs.K(np.zeros(2)).toarray()) @ Pr
    K, lam = _dense_pencil(bs, k_r)

    def ritz(S):
        t, C = sl.eigh(S.conj().T @ K @ S, S.conj().T @ (M[:, None] * S))
        return t[:nb], S @ C[:, :nb]

    S = fw.basis(k_r, fw.select(k_r, nb))
    stages, redo = [], np.arange(nb)
    for _ in range(2):
        t, U = ritz(S)
        R = K @ U[:, redo] - M[:, None] * U[:, redo] * t[redo]
        P = R0 @ R
        est = stages[-1][1].copy() if stages else np.zeros(nb)
        est[redo] = np.real(np.sum(R.conj() * P, axis=0)) / t[redo]
        stages.append((t, est))
        S = np.concatenate([S, P], axis=1)
        redo = np.flatnonzero(est / 2 > tol)
    return lam[:nb], stages, ritz(S)[0]


def test_the_second_stage_estimates_the_refined_pairs_and_refines_them_again(disordered12):
    bs, fw = disordered12
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    partial = False
    for frac, nb in (((0.21, -0.33), 6), ((0.45, 0.1), 4), ((0.1, 0.05), 6)):
        k_r = b @ np.array(frac)
        lam, ((t1, est1), (t2, est2)), t3 = _dense_stages(bs, fw, k_r, nb)
        theta, U, est, info = fw.solve(k_r, nb, tol=1e-30)        # no estimate is that small: two stages
        assert info["stages"] == 2
        np.testing.assert_allclose(est, est2, rtol=1e-6)
        np.testing.assert_allclose(theta, t3, rtol=1e-10)
        np.testing.assert_allclose(U.conj().T @ (bs.mass[:, None] * U), np.eye(nb), atol=1e-10)
        # est' estimates the error of the once-refined values (measured 0.53 .. 1.66 of it), and bounds the
        # returned ones, which interlace below them (measured 10 to 1000 times better than est')
        err2, err3 = (t2 - lam) / lam, (theta - lam) / lam
        K = bs.K(k_r).toarray()
        slack = eigenvalue_roundoff(largest_eigenvalue(K, bs.mass), bs.n_dofs, fw.cs.shape[0])     # (below)
        # ... up to the round-off of the computed err2, which is all of err2 on the two converged acoustic branches
        # at (0.1, 0.05) (1.6e-13 against est' = 2.9e-12 under Nehalem kernels with two threads)
        assert np.all((est2 > 0.4 * (err2 - slack / lam)) & (est2 < 2.0 * (err2 + slack / lam))), (est2, err2)
        # lambda <= theta <= t2 in exact arithmetic; each side computed within eigenvalue_roundoff (helpers: the dense
        # eigh of order 432, the Ritz pencil summed over the 1296 contact rows), 2.5e-14 lambda_max in all, relative
        # 2.5e-14 lambda_max / lambda_i: 1.3e-12 .. 1.5e-10 here (lambda_max / lambda_i 52 .. 5845); measured
        # |theta - lambda| <= 2.4 eps lambda_max on the converged branches on five kernel families (a fixed 1e-12
        # of lambda_i failed on AVX2 kernels).  The largest bounds are those of the two acoustic branches at
        # (0.1, 0.05), converged to round-off (est 3e-12, last gain 3e-12); every other branch gains >= 3.6e-8 in
        # its last refinement and ends >= 45 bounds above lambda, so a pencil that puts a Ritz value below lambda
        # by a fraction of that gain is caught
        # and est bounds the error of exact arithmetic: the computed theta - lambda carries the same round-off
        # (3.6e-12 lambda against est = 2.9e-12 on the converged acoustic branch under Nehalem kernels)
        assert np.all(theta - lam >= -slack) and np.all(theta <= t2 + slack), (theta - lam, theta - t2, slack)
        assert np.all(theta - lam <= est * lam + slack), (err3, est)
        # a tolerance between the branches' first estimates: the second stage on those above it only
        tol = 1e-6
        redo = est1 / 2 > tol
        if redo.any() and not redo.all():
            lam_p, ((_, est1_p), (_, est2_p)), t3_p = _dense_stages(bs, fw, k_r, nb, tol=tol)
            th_p, _, est_p, info_p = fw.solve(k_r, nb, tol=tol)
            assert info_p["stages"] == 2
            np.testing.assert_allclose(est_p, est2_p, rtol=1e-6)
            np.testing.assert_allclose(est_p[~redo], est1[~redo], rtol=1e-6)
            np.testing.assert_allclose(th_p, t3_p, rtol=1e-10)
            assert np.all(th_p - lam <= est_p * lam + slack)
            partial = True
        # the first stage alone: a tolerance it meets, or none, is one stage with the first estimate
        for tol in (None, 1.0):
            th1, U1, e1, info1 = fw.solve(k_r, nb, tol=tol)
            assert info1["stages"] == 1
            np.testing.assert_allclose(e1, est1, rtol=1e-6)
            assert np.all(th1 <= t1 + slack) and np.all(th1 >= t2 - slack)      # th1 = t2 up to round-off (above)
    assert partial                     # (0.1, 0.05): first estimates 1.9e-8 .. 2.2e-4


def test_each_wave_vector_takes_the_path_its_estimates_allow_and_the_estimate_is_the_omega_error(disordered12):
    from grainmech.runtime.mechanics.dispersion import dispersion

    bs, fw = disordered12
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    fracs = [(0.05, 0.3), (0.1, 0.05), (0.5, 0.5)]
    G_out = b @ np.array([2.0, -1.0])                       # the same reduced k, two zones out
    k = np.array([b @ np.array(f) + G_out for f in fracs])
    # the independent estimates of the omega error, est / 2 of the two stages (dense pencil):
    # stage 1 measured 8.1e-5, 1.15e-4, 2.2e-5: tol = 1e-4 accepts the first and the last at once,
    # the second after its second stage (2.5e-7 at most); tol = 1e-9 none
    dense = [_dense_stages(bs, fw, kv - G_out, 6, tol=1e-4) for kv in k]
    first = [float(np.max(st[1][0][1])) / 2 for st in dense]
    second = [float(np.max(st[1][1][1])) / 2 for st in dense]
    assert first[0] < 1e-4 < first[1] and first[2] < 1e-4 and second[1] < 1e-4
    res = dispersion(None, k, k_n=KN, k_s=8.75, bloch=bs, n_branches=6, method="subspace", tol=1e-4)
    d = res.diagnostics
    assert d["paths"] == ["subspace"] * 3 and d["n_subspace"] == 3 and d["stages"] == [1, 2, 1]
    np.testing.assert_allclose(d["omega_error_estimate"], [first[0], second[1], first[2]], rtol=1e-6)
    assert len(d["n_G"]) == 3 and all(type(n) is int and n >= 1 for n in d["n_G"])
    for i, kv in enumerate(k):
        _, lam = _dense_pencil(bs, kv)
        err = np.abs(res.omega[i] / np.sqrt(lam[:6]) - 1.0)
        assert np.all(err <= d["omega_error_estimate"][i]), (i, err)
    # a tolerance below both estimates: every wave vector goes to shift-invert, named by its second estimate
    second = [float(np.max(_dense_stages(bs, fw, kv - G_out, 6, tol=1e-9)[1][1][1])) / 2 for kv in k]
    res = dispersion(None, k, k_n=KN, k_s=8.75, bloch=bs, n_branches=6, method="subspace", tol=1e-9)
    d = res.diagnostics
    assert d["n_subspace"] == 0 and d["stages"] == [2, 2, 2] and d["omega_error_estimate"] == [None] * 3
    assert d["paths"] == ["shift-invert (estimate %.1e > tol)" % e for e in second]
    for i, kv in enumerate(k):
        _, lam = _dense_pencil(bs, kv)
        assert np.all(np.abs(res.omega[i] / np.sqrt(lam[:6]) - 1.0) <= 1e-10)


def test_auto_needs_the_dof_threshold_a_sparse_size_and_a_cell(hex4):
    import dataclasses

    from grainmech.runtime.mechanics.dispersion import dispersion

    bs, _ = hex4
    k = [[0.3, -0.2]]
    kw = dict(k_n=KN, k_s=0.0, n_branches=4)
    # above the dense limit, from the threshold on: subspace
    on = dispersion(None, k, bloch=bs, dense_limit=10, subspace_min_dofs=bs.n_dofs - 1, **kw)
    assert on.diagnostics["method"].startswith("subspace") and on.diagnostics["paths"] == ["subspace"]
    # within the dense limit the dense solver wins whatever the threshold
    dense = dispersion(None, k, bloch=bs, subspace_min_dofs=1, **kw)
    assert dense.diagnostics["method"] == "dense (numpy.linalg.eigh)" and "paths" not in dense.diagnostics
    # without a cell: shift-invert, not an error
    nocell = dispersion(None, k, bloch=dataclasses.replace(bs, cell=None), dense_limit=10, subspace_min_dofs=1, **kw)
    assert nocell.diagnostics["method"].startswith("shift-invert") and "paths" not in nocell.diagnostics
    want = np.sqrt(_hex_closed_form(np.array(k[0]), bs.cell, 4, 4, 4))
    for r in (on, dense, nocell):
        np.testing.assert_allclose(r.omega[0], want, rtol=1e-9)


def test_subspace_tol_and_branch_count_refusals_have_exact_words(hex4):
    from grainmech.runtime.mechanics.dispersion import dispersion

    bs, _ = hex4
    k = [[0.3, -0.2]]
    for tol in (0, -1e-3, float("inf"), float("nan"), False, "1e-5"):
        with pytest.raises(ValueError, match=r"^tol must be a positive finite relative error of omega, got "
                                             + re.escape(repr(tol)) + "$"):
            dispersion(None, k, bloch=bs, k_n=KN, k_s=0.0, method="subspace", tol=tol)
    # an integer and a numpy float are tolerances; the reported one is a float
    for tol in (1, np.float64(0.5)):
        d = dispersion(None, k, bloch=bs, k_n=KN, k_s=0.0, n_branches=4, method="subspace", tol=tol).diagnostics
        assert d["tol"] == float(tol) and type(d["tol"]) is float and d["paths"] == ["subspace"]
    # the subspace path has the sparse path's bound (its fallback is shift-invert): at most n_dofs - 3 branches
    with pytest.raises(ValueError, match=r"^n_branches = 30 needs the dense solver for 32 DOFs \(method='dense'\)$"):
        dispersion(None, k, bloch=bs, k_n=KN, k_s=0.0, n_branches=30, method="subspace")
    r = dispersion(None, k, bloch=bs, k_n=KN, k_s=0.0, n_branches=29, method="subspace")
    np.testing.assert_allclose(r.omega[0], np.sqrt(np.clip(_hex_closed_form(np.array(k[0]), bs.cell, 4, 4, 29), 0, None)),
                               rtol=1e-8)


def test_estimates_are_unit_free_and_the_zero_modes_are_told_apart_from_the_spectrum_scale():
    # with grains 1e25 times denser every omega^2 is 1e25 times smaller (M scales, K does not) and every relative
    # error estimate is the same: the zero modes at k = 0 are recognised relative to the largest Ritz value
    asm = _disordered(12, 12, 3)
    out = []
    for rho in (RHO, RHO * 1e25):
        bs = bloch_system(asm, k_n=KN, k_s=8.75, k_ns=0.3, G=0.05, rho=rho)
        fw = FoldedWaves(bs)
        out.append([fw.solve(k_r, 6) for k_r in (np.zeros(2), np.array([0.1, 0.05]))])
    for (t1, _, e1, _), (t2, _, e2, _) in zip(*out):
        np.testing.assert_allclose(t2[2:] * 1e25, t1[2:], rtol=1e-9)
        np.testing.assert_allclose(e2, e1, rtol=1e-6, atol=0.0)
    assert np.all(out[1][0][2][:2] == 0.0) and np.all(out[1][0][2][2:] > 1e-6)


def test_more_branches_than_the_folded_basis_spans_is_an_error(hex4):
    # 16 grains: the plane waves of the 16 reciprocal vectors modulo the primitive ones span all 32 DOFs
    bs, fw = hex4
    theta = fw.solve(np.array([0.1, 0.05]), 32)[0]
    np.testing.assert_allclose(theta, _hex_closed_form(np.array([0.1, 0.05]), bs.cell, 4, 4, 32), rtol=1e-9)
    with pytest.raises(FloatingPointError, match=r"^the folded-wave basis has rank 32 < 33 branches$"):
        fw.solve(np.array([0.1, 0.05]), 33)


def test_two_branches_at_the_zone_centre_are_the_two_zero_modes(disordered12):
    # at k_r = 0 with nb <= 2 the basis is the uniform translations alone, exact zero modes whose residual vanishes
    # identically: the refinement must drop that zero column (it used to make the Rayleigh-Ritz NaN:
    # LinAlgError "Eigenvalues did not converge")
    from grainmech.runtime.mechanics.dispersion import dispersion

    bs, fw = disordered12
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    k = np.array([[0.0, 0.0], b @ [3.0, -2.0], [0.1, 0.05]])          # the centre of the first and of a far zone
    for nb in (1, 2):
        res = dispersion(None, k, bloch=bs, k_n=KN, k_s=8.75, n_branches=nb, method="subspace")
        assert res.diagnostics["paths"] == ["subspace"] * 3
        assert np.all(res.omega[:2] == 0.0) and res.diagnostics["omega_error_estimate"][:2] == [0.0, 0.0]
        _, lam = _dense_pencil(bs, k[2])
        err = np.abs(res.omega[2] / np.sqrt(lam[:nb]) - 1.0)
        assert np.all(err <= res.diagnostics["omega_error_estimate"][2]) and np.all(err < 1e-6)
    theta, U, est, info = fw.solve(np.zeros(2), 2)
    assert np.all(theta == 0.0) and np.all(est == 0.0) and info == {"n_G": 1, "basis_columns": 2, "stages": 1}
    np.testing.assert_allclose(U.conj().T @ (bs.mass[:, None] * U), np.eye(2), atol=1e-12)
    # the uniform translations themselves (mass-normalised), up to a rotation of the degenerate pair
    E = np.zeros((bs.n_dofs, 2))
    E[bs.kind == 0, 0] = E[bs.kind == 1, 1] = 1.0
    m = bs.mass[bs.kind == 0].sum()
    np.testing.assert_allclose(np.abs(np.linalg.det(E.T @ (bs.mass[:, None] * U))), m, rtol=1e-12)


def test_the_long_wave_pair_is_third_order_accurate_against_dense_eigh():
    # the folded wave of G = 0 is the acoustic mode up to O(q^3) (module docstring, point 2): the Rayleigh-Ritz
    # values of the pair (dense K, dense pencil) then err by O(q^6) on omega^2 ~ q^2, a relative O(q^4): 16
    # times smaller for half the wave vector (a corrector wrong at second order would give O(q^2): 4 times)
    import scipy.linalg as sl

    bs = bloch_system(_disordered(8, 8, 2), k_n=KN, k_s=8.75, k_ns=0.3, G=0.05, rho=RHO)
    fw = FoldedWaves(bs)
    d = np.array([np.cos(0.4), np.sin(0.4)])              # both components, unequal
    errs = []
    for q in (0.1, 0.05, 0.025):
        K = bs.K(q * d).toarray()
        lam = sl.eigh(K, np.diag(bs.mass), eigvals_only=True)[:2]
        V = fw.basis(q * d, np.zeros((1, 2)))
        t = sl.eigh(V.conj().T @ K @ V, V.conj().T @ (bs.mass[:, None] * V), eigvals_only=True)
        errs.append((t - lam) / lam)
    errs = np.array(errs)                                  # measured 1.4e-7 .. 2e-10, ratios 15.6 .. 16.7
    assert np.all(errs > 0) and np.all(errs[0] < 1e-6)
    ratio = errs[:-1] / errs[1:]
    assert np.all((ratio > 12) & (ratio < 20)), ratio


#: a lattice without a mirror line: one grain per primitive cell (a_1, a_2), contacts along a_1, a_2, a_2 - a_1
#: (0, 75.5 and 127.7 degrees), in the rectangular cell [4 a_1, 8 a_2 - 2 a_1]
TILT_A = (np.array([1.0, 0.0]), np.array([0.25, 0.97]), np.array([-0.75, 0.97]))
TILT_R = 0.62                                         # in contact at 1, 1.002 and 1.226 mm; the next is 1.58 mm


@pytest.fixture(scope="module")
def tilted():
    from grainmech.runtime.assembly import Assembly

    cell = np.array([[4.0, 0.0], [0.0, 8 * 0.97]])
    x = np.mod([i * TILT_A[0] + j * TILT_A[1] for j in range(8) for i in range(4)], np.diag(cell))
    asm = Assembly(centres=x, radii=np.full(len(x), TILT_R), cell=cell, name="tilted lattice")
    bs = bloch_system(asm, k_n=KN, k_s=0.0, rho=RHO)
    assert bs.system.contacts.n_contacts == 3 * 32 and bs.n_dofs == 64
    return bs, FoldedWaves(bs)


def _tilted_estimates(q):
    """[g, 2] ``eig sum_b k_n (q.a_b)^2 n_b n_b / m_g`` over the three bond directions of the tilted lattice."""
    m = RHO * 1e-15 * np.pi * TILT_R**2
    H = sum(KN * (q @ a)[:, None, None] ** 2 * np.outer(a, a)[None] / (a @ a) for a in TILT_A)
    return np.linalg.eigvalsh(H) / m


@pytest.mark.parametrize("nb, margin, k_frac", [(6, 2.0, (0.31, -0.12)), (6, 2.0, (0.31, 0.12)), (3, 1.0, (0.17, 0.41)),
                                                (10, 1.5, (-0.42, 0.27)), (20, 2.0, (0.05, -0.45))])
def test_selection_of_G_on_a_lattice_without_a_mirror_line(tilted, nb, margin, k_frac):
    bs, _ = tilted
    fw = FoldedWaves(bs, margin=margin)
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    k_r = b @ np.array(k_frac)
    want = _brute_selection(k_r, b, nb, margin, estimates=_tilted_estimates)
    got = fw.select(k_r, nb)
    assert got.shape == want.shape, (got.shape, want.shape)
    np.testing.assert_allclose(_rows(got), _rows(want), atol=1e-12)


def test_ritz_values_on_the_tilted_lattice_are_the_dense_spectrum(tilted):
    bs, fw = tilted
    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    for frac, nb in (((0.31, -0.12), 6), ((0.31, 0.12), 6), ((-0.4, 0.45), 8)):
        k_r = b @ np.array(frac)
        theta, U, est, info = fw.solve(k_r, nb)
        _, lam = _dense_pencil(bs, k_r)
        np.testing.assert_allclose(theta, lam[:nb], rtol=1e-10)
        assert np.all(np.abs(est) < 1e-12)


@pytest.fixture(scope="module")
def packing64():
    """A jammed tridisperse packing of 64 grains with rotations: the relaxation moves the Christoffel matrix by
    38 % from the affine one (the ``X_1`` term of ``H_2``)."""
    from grainmech.runtime.packing import tridisperse

    bs = bloch_system(tridisperse(64, 1, overlap=1e-2), k_n=KN, k_s=8.75, k_ns=0.3, G=0.05, rho=RHO)
    return bs, FoldedWaves(bs)


def _christoffel_by_schur_complement(bs):
    """``H_2`` [3, 2, 2] on q1^2, q1 q2, q2^2 without the expansion: the dense Schur complement ``S(q)`` of
    ``K(q)`` onto the uniform translations ``E`` (the complement M-orthogonal to them) is ``H_2(q) + O(q^4)``;
    Richardson on ``S(t d)/t^2`` at t = 0.02 and 0.01 leaves O(t^4)."""
    import scipy.linalg as sl

    E = np.zeros((bs.n_dofs, 2))
    E[bs.kind == 0, 0] = E[bs.kind == 1, 1] = 1.0
    Q = sl.null_space(E.T * bs.mass[None, :])

    def S(q):
        K = bs.K(q).toarray()
        KEQ = E.T @ K @ Q
        return E.T @ K @ E - KEQ @ np.linalg.solve(Q.T @ K @ Q, KEQ.conj().T)

    def H(d, t=0.02):
        return np.real(4 * S(t / 2 * d) / (t / 2) ** 2 - S(t * d) / t**2) / 3

    c11, c22 = H(np.array([1.0, 0.0])), H(np.array([0.0, 1.0]))
    c12 = 2 * H(np.array([1.0, 1.0]) / np.sqrt(2)) - c11 - c22
    return np.stack([c11, c12, c22])


@pytest.mark.parametrize("nb, margin, k_frac", [(6, 2.0, (0.31, -0.12)), (4, 1.0, (0.21, 0.4)), (8, 1.3, (-0.45, 0.1)),
                                                (12, 2.0, (0.02, 0.03)), (3, 1.0, (0.5, -0.5))])
def test_selection_of_G_on_a_packing_against_the_dense_christoffel_matrix(packing64, nb, margin, k_frac):
    bs, _ = packing64
    H2 = _christoffel_by_schur_complement(bs)
    m = bs.mass[bs.kind == 0].sum()

    def estimates(q):
        H = q[:, 0, None, None] ** 2 * H2[0] + (q[:, 0] * q[:, 1])[:, None, None] * H2[1] + q[:, 1, None, None] ** 2 * H2[2]
        return np.linalg.eigvalsh(H) / m

    b = 2 * np.pi * np.linalg.inv(bs.cell).T
    k_r = b @ np.array(k_frac)
    want = _brute_selection(k_r, b, nb, margin, estimates=estimates)
    # no G within 1e-4 of the cut (the reference is accurate to ~1e-8): the comparison is not a tie-break
    i = np.arange(-12, 13, dtype=float)
    G = np.stack(np.meshgrid(i, i, indexing="ij"), axis=-1).reshape(-1, 2) @ b.T
    est = estimates(k_r[None, :] + G)
    cut = margin * np.sort(est.ravel())[nb - 1]
    near = np.abs(est[:, 0] / cut - 1.0) < 1e-4
    assert not np.any(near & ~np.isclose(est[:, 0], cut, rtol=1e-12))
    got = FoldedWaves(bs, margin=margin).select(k_r, nb) if margin != 2.0 else packing64[1].select(k_r, nb)
    assert got.shape == want.shape, (got.shape, want.shape)
    np.testing.assert_allclose(_rows(got), _rows(want), atol=1e-12)


def test_the_mutation_targets_of_the_subspace_path_run_every_test_file_that_reaches_it():
    # tools/mutation.py runs a target against its own test files only: a test file that reaches the subspace path
    # and is not listed would be blind to its mutants (docs/testing.md, bloch_subspace)
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("_mutation_tool_subspace", root / "tools" / "mutation.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    reach = sorted(f"tests/{p.name}" for p in (root / "tests").glob("test_*.py")
                   if any(w in p.read_text() for w in ("FoldedWaves", 'method="subspace"', "subspace_min_dofs")))
    assert reach == ["tests/test_bloch_subspace_by_hand.py", "tests/test_dispersion_subspace.py",
                     "tests/test_dispersion_subspace_mutants.py"]
    files, tests = tool.TARGETS["bloch_subspace"]
    assert files == ["src/grainmech/runtime/mechanics/bloch_subspace.py"] and tests == reach
    assert set(reach) <= set(tool.TARGETS["dispersion"][1])
