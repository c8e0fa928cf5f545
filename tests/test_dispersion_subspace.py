"""method='subspace' of dispersion(): Rayleigh-Ritz on folded long waves (runtime/mechanics/bloch_subspace.py).

References are independent of the subspace code: dense ``numpy.linalg.eigh`` of the Bloch matrix,
the hexagonal lattice's closed form folded into a supercell, the unit cell's spectra at the folded
wave vectors of a tiled supercell, and the shift-invert path.  Every comparison is of the full
lowest set (sorted), so a missed mode shows as a shifted list.
"""

from __future__ import annotations

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly, hexagonal, tile
from grainmech.runtime.mechanics.bloch_subspace import FoldedWaves, reciprocal, reduce_to_zone
from grainmech.runtime.mechanics.dispersion import bloch_system, dispersion
from grainmech.runtime.packing import tridisperse
from helpers import folded_hexagonal_closed_form

KN, KS = 17.5, 8.75
RHO = 2650.0
SQ3 = np.sqrt(3.0)


def disordered(nx: int, ny: int, seed: int) -> Assembly:
    """A disordered periodic assembly of ``nx * ny`` disks in a second: the hexagonal lattice (d = 1 mm) with
    radii 0.5 (1 + 0.02 u) + 0.02 and centres moved by 0.01 u (u uniform in [-1, 1]): every lattice neighbour
    overlaps, by a different amount and along a perturbed direction (the Bloch matrix needs contacts, not
    equilibrium)."""
    a = hexagonal(nx, ny)
    rng = np.random.default_rng(seed)
    r = 0.5 * (1 + 0.02 * rng.uniform(-1, 1, a.n_grains)) + 0.02
    x = a.centres + 0.01 * rng.uniform(-1, 1, a.centres.shape)
    x = np.mod(x, np.diag(a.cell))
    return Assembly(centres=x, radii=r, cell=a.cell, name=f"disordered {nx}x{ny} seed {seed}")


@pytest.fixture(scope="module")
def packing():
    return disordered(12, 12, 3)


def _quarter_turn(asm, n):
    """Wave vectors up to pi/d along a quarter turn (as the benchmark)."""
    d = 2 * float(np.mean(asm.radii))
    t = np.linspace(0, np.pi / 2, n)
    mag = np.linspace(0.05, 1.0, n) * np.pi / d
    return mag[:, None] * np.stack([np.cos(t), np.sin(t)], axis=1)


def test_reduction_to_the_first_zone_by_hand():
    cell = np.array([[2.0, 0.0], [0.0, 4.0]])
    b = reciprocal(cell)
    np.testing.assert_allclose(b, np.diag([np.pi, np.pi / 2]), rtol=1e-15)
    G0, kr = reduce_to_zone(np.array([2.6 * np.pi, -0.4 * np.pi / 2]), b)
    np.testing.assert_allclose(G0, [3 * np.pi, 0.0], atol=1e-14)
    np.testing.assert_allclose(kr, [-0.4 * np.pi, -0.2 * np.pi], atol=1e-14)
    # oblique cell: the nearest lattice point is found among the neighbours of the rounded one
    cell = np.array([[1.0, 0.9], [0.0, 0.3]])
    b = reciprocal(cell)
    rng = np.random.default_rng(0)
    for k in rng.uniform(-40, 40, (20, 2)):
        G0, kr = reduce_to_zone(k, b)
        f = np.linalg.solve(b, G0)
        np.testing.assert_allclose(f, np.round(f), atol=1e-9)
        grid = np.array([[i, j] for i in range(-60, 61) for j in range(-60, 61)], float) @ b.T
        assert kr @ kr <= np.min(np.sum((k - grid) ** 2, axis=1)) + 1e-9


def test_gauge_identity_K_of_k_plus_G_is_D_G_conjugated(packing):
    bs = bloch_system(packing, k_n=KN, k_s=KS, k_ns=0.3, G=0.05)
    b = reciprocal(packing.cell)
    pos = bs.system.centres[bs.system.dofs // 3]
    k_r = np.array([0.31, -0.17])
    for G in (b[:, 0], 2 * b[:, 0] - 3 * b[:, 1]):
        D = np.exp(1j * (pos @ G))
        lhs = bs.K(k_r + G).toarray()
        rhs = np.conj(D)[:, None] * bs.K(k_r).toarray() * D[None, :]
        np.testing.assert_allclose(lhs, rhs, atol=1e-12 * np.abs(lhs).max())


def test_subspace_matches_dense_eigh_on_a_disordered_cell_within_its_estimate():
    a = disordered(18, 16, 3)
    k = _quarter_turn(a, 6)[[1, 3, 5]]
    ref = dispersion(a, k, k_n=KN, k_s=KS, n_branches=6, method="dense")
    res = dispersion(a, k, k_n=KN, k_s=KS, n_branches=6, method="subspace", tol=1e-4)
    d = res.diagnostics
    assert d["paths"] == ["subspace"] * 3 and d["n_subspace"] == 3
    err = np.max(np.abs(res.omega - ref.omega) / ref.omega, axis=1)
    est = np.array(d["omega_error_estimate"])
    assert np.all(err <= est) and np.all(est <= 1e-4)
    assert np.all(err < 2e-6)             # 288 grains, L/d = 17 (measured 1e-7 .. 7e-7)
    # the modes are those of K(k) (not of the reduced k_r): K(k) U = omega^2 M U to the estimate
    bs = bloch_system(a, k_n=KN, k_s=KS)
    for i in (0, 2):
        U = res.modes[i]
        KU = bs.K(k[i]) @ U
        lam = res.omega[i] ** 2
        rq = np.real(np.sum(U.conj() * KU, axis=0))
        np.testing.assert_allclose(rq, lam, rtol=1e-5)
        np.testing.assert_allclose(U.conj().T @ (bs.mass[:, None] * U), np.eye(6), atol=1e-10)


def test_shares_of_subspace_modes_match_dense(packing):
    k = _quarter_turn(packing, 4)[2:3]
    ref = dispersion(packing, k, k_n=KN, k_s=KS, n_branches=2, method="dense")
    res = dispersion(packing, k, k_n=KN, k_s=KS, n_branches=2, method="subspace", tol=0.05)
    np.testing.assert_allclose(res.shares, ref.shares, atol=2e-2)


def test_hexagonal_supercell_against_the_folded_closed_form():
    nx, ny = 16, 18
    a = hexagonal(nx, ny)
    m = RHO * 1e-15 * np.pi * 0.25
    rng = np.random.default_rng(3)
    k = rng.uniform(-3.0, 3.0, (5, 2))
    res = dispersion(a, k, k_n=KN, k_s=0.0, n_branches=6, method="subspace", tol=1e-3)
    assert res.diagnostics["paths"] == ["subspace"] * 5
    for kv, w in zip(k, res.omega):
        # the supercell's spectrum at k is that of k + G over its reciprocal vectors modulo the primitive ones
        ref = np.sqrt(folded_hexagonal_closed_form(kv, a.cell, nx, ny, KN, m)[:6])
        np.testing.assert_allclose(w, ref, rtol=1e-4)


def test_tiled_supercell_against_the_unit_cell_at_the_folded_wave_vectors(packing):
    unit = disordered(8, 8, 5)
    nx, ny = 3, 3
    sup = tile(unit, nx, ny)
    k = _quarter_turn(sup, 4)
    res = dispersion(sup, k, k_n=KN, k_s=KS, n_branches=6, method="subspace", tol=1e-3)
    assert res.diagnostics["paths"] == ["subspace"] * 4
    recip = reciprocal(unit.cell)
    est = np.array(res.diagnostics["omega_error_estimate"])
    for i, kv in enumerate(k):
        folds = [kv + recip[:, 0] * p / nx + recip[:, 1] * q / ny for p in range(nx) for q in range(ny)]
        ref = dispersion(unit, np.array(folds), k_n=KN, k_s=KS, n_branches=6, method="dense")
        low = np.sort(ref.omega.ravel())[:6]
        err = np.abs(res.omega[i] - low) / low
        assert np.all(err <= est[i]), (i, err, est[i])


def test_a_wave_vector_above_the_tolerance_falls_back_to_shift_invert(packing):
    k = _quarter_turn(packing, 3)
    sparse = dispersion(packing, k, k_n=KN, k_s=KS, n_branches=6, method="sparse")
    res = dispersion(packing, k, k_n=KN, k_s=KS, n_branches=6, method="subspace", tol=1e-12)
    d = res.diagnostics
    assert d["n_subspace"] == 0 and all(p.startswith("shift-invert") for p in d["paths"])
    assert d["omega_error_estimate"] == [None, None, None]
    np.testing.assert_allclose(res.omega, sparse.omega, rtol=1e-12)


def test_auto_takes_the_subspace_path_from_its_threshold_only(packing):
    k = _quarter_turn(packing, 2)
    nd = bloch_system(packing, k_n=KN, k_s=KS).n_dofs
    on = dispersion(packing, k, k_n=KN, k_s=KS, dense_limit=10, subspace_min_dofs=nd, tol=0.05)
    off = dispersion(packing, k, k_n=KN, k_s=KS, dense_limit=10, subspace_min_dofs=nd + 1)
    assert on.diagnostics["method"].startswith("subspace") and "paths" in on.diagnostics
    assert off.diagnostics["method"].startswith("shift-invert") and "paths" not in off.diagnostics
    # no K_s: a uniform rotation is a third zero mode, auto does not take the subspace path
    rot = dispersion(packing, k, k_n=KN, k_s=0.0, G=0.05, dense_limit=10, subspace_min_dofs=1)
    assert rot.diagnostics["method"].startswith("shift-invert")


def test_subspace_bad_input_is_a_clear_error(packing):
    k = _quarter_turn(packing, 2)
    for tol in (0.0, -1.0, float("nan"), True, "1e-5"):
        with pytest.raises(ValueError, match="tol"):
            dispersion(packing, k, k_n=KN, k_s=KS, method="subspace", tol=tol)
    with pytest.raises(ValueError, match="uniform-rotation"):
        dispersion(packing, k, k_n=KN, k_s=0.0, G=0.05, method="subspace")
    bs = bloch_system(packing, k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match="cell"):
        FoldedWaves(type(bs)(**{**bs.__dict__, "cell": None}))
    with pytest.raises(ValueError, match="margin"):
        FoldedWaves(bs, margin=0.5)
    with pytest.raises(ValueError, match="unknown method"):
        dispersion(packing, k, k_n=KN, k_s=KS, method="folded")


@pytest.mark.slow
def test_subspace_matches_dense_eigh_on_a_1152_packing():
    a = tridisperse(1152, 2, overlap=1e-2)
    k = _quarter_turn(a, 32)[[2, 29]]
    ref = dispersion(a, k, k_n=KN, k_s=KS, n_branches=6, method="dense", return_modes=False)
    res = dispersion(a, k, k_n=KN, k_s=KS, n_branches=6, method="subspace", tol=0.05, return_modes=False)
    est = np.array(res.diagnostics["omega_error_estimate"])
    err = np.max(np.abs(res.omega - ref.omega) / ref.omega, axis=1)
    assert np.all(err <= est) and np.all(err < 1e-3)


@pytest.mark.slow
def test_subspace_against_shift_invert_on_a_4608_packing():
    a = tridisperse(4608, 1, overlap=1e-2)
    bs = bloch_system(a, k_n=KN, k_s=KS)
    k = _quarter_turn(a, 32)[[0, 13, 31]]
    ref = dispersion(None, k, k_n=KN, k_s=KS, bloch=bs, method="sparse", return_modes=False)
    res = dispersion(None, k, k_n=KN, k_s=KS, bloch=bs, method="subspace", tol=1e-3, return_modes=False)
    est = np.array(res.diagnostics["omega_error_estimate"])
    err = np.max(np.abs(res.omega - ref.omega) / ref.omega, axis=1)
    assert np.all(err <= est) and np.all(err < 1e-4)


def test_documented_tolerance_and_auto_threshold_are_the_code_defaults():
    from pathlib import Path

    from grainmech.runtime.mechanics.bloch_subspace import MARGIN, SUBSPACE_TOL
    from grainmech.runtime.mechanics.dispersion import SUBSPACE_MIN_DOFS

    doc = (Path(__file__).resolve().parents[1] / "docs" / "dispersion.md").read_text()
    assert (SUBSPACE_TOL, SUBSPACE_MIN_DOFS, MARGIN) == (1e-5, None, 2.0)
    for text in ("`tol = 1e-5`", "does not take it (`SUBSPACE_MIN_DOFS = None`", "`margin = 2`"):
        assert text in doc
    # the default 'auto' stays shift-invert above the dense limit
    a = disordered(8, 8, 1)
    res = dispersion(a, [[0.3, 0.1]], k_n=KN, k_s=KS, dense_limit=10)
    assert res.diagnostics["method"].startswith("shift-invert")
