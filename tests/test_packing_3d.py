"""Jammed polydisperse sphere packings (``grainmech.runtime.packing.spheres``): force balance,
rattlers, contact number, packing fraction, reproducibility.

Mechanical checks recompute everything here by brute force over all pairs and all 27 periodic
images of the cubic cell, independently of the code's neighbour lists: harmonic normal forces
``f = k delta n`` with uniform k, the law the packing is relaxed with.
"""

import numpy as np
import pytest
import reference_packing as reference

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics.contacts import find_contacts
from grainmech.runtime.packing import kernels, packing_diagnostics, size_counts, spheres

TOL = 1e-6
N = 200


@pytest.fixture(scope="module")
def packing():
    return spheres(N, 11, tol=TOL)


def _brute_force_network(a):
    """Touching pairs (i, j, image) of all pairs and images, their overlaps and the net harmonic
    force on every sphere, from the definitions alone."""
    x, R, cell = a.centres, a.radii, a.cell
    L = cell[0, 0]
    assert np.allclose(cell, np.diag([L, L, L]))
    offs = np.array([(p, q, s) for p in (-1, 0, 1) for q in (-1, 0, 1) for s in (-1, 0, 1)], dtype=float) * L
    n = x.shape[0]
    F = np.zeros((n, 3))
    pairs = []
    for o in offs:  # 27 images, every ordered pair (i, j + o)
        d = x[None, :, :] + o - x[:, None, :]  # [i, j, 3]: from i to the image of j
        r = np.sqrt((d**2).sum(axis=2))
        if not o.any():
            np.fill_diagonal(r, np.inf)
        sig = R[:, None] + R[None, :]
        delta = sig - r
        touch = r <= sig * (1 + 1e-9)  # find_contacts' default tolerance
        w = np.where(delta > 0, delta, 0.0) / np.where(np.isinf(r), 1.0, r)
        F -= (w[..., None] * d).sum(axis=1)  # each overlapping j pushes i away from it
        ii, jj = np.nonzero(touch)
        pairs.append(np.stack([ii, jj, delta[ii, jj], sig[ii, jj]], axis=1))
    return np.concatenate(pairs), F


def _load_bearing(pairs, n, min_contacts):
    """Iterative removal of spheres with fewer than min_contacts contacts, from the ordered pairs."""
    i, j = pairs[:, 0].astype(int), pairs[:, 1].astype(int)
    alive = np.ones(n, dtype=bool)
    while True:
        keep = alive[i] & alive[j]
        z = np.bincount(i[keep], minlength=n)  # ordered pairs: each contact counted at both ends
        drop = alive & (z < min_contacts)
        if not drop.any():
            return alive, keep
        alive &= ~drop


def test_spheres_are_a_cubic_3d_assembly_of_the_given_sizes(packing):
    assert packing.dim == 3 and packing.centres.shape == (N, 3)
    L = packing.cell[0, 0]
    assert np.array_equal(packing.cell, np.diag([L, L, L]))
    r, counts = np.unique(packing.radii, return_counts=True)
    assert r.tolist() == [0.019, 0.022, 0.028]
    assert counts.tolist() == [104, 52, 44]  # 200 * (0.52, 0.26, 0.22) exactly
    assert packing.name == f"spheres N={N} seed=11"
    # packing fraction by its definition: sum 4/3 pi R^3 / L^3
    assert packing.packing_fraction == pytest.approx(4 / 3 * np.pi * np.sum(packing.radii**3) / L**3, rel=1e-12)


def test_forces_balanced_by_brute_force(packing):
    pairs, F = _brute_force_network(packing)
    delta = pairs[:, 2]
    mean_f = np.maximum(delta, 0).mean()
    # every sphere, rattlers included, is at rest to the tolerance (max |F| / mean contact force)
    assert np.sqrt((F**2).sum(axis=1)).max() / mean_f < 2 * TOL
    # the code's contact list is the brute-force one (each contact seen from both ends)
    c = find_contacts(packing.centres, packing.radii, packing.cell)
    assert 2 * c.n_contacts == pairs.shape[0]
    rep = packing_diagnostics(packing)
    alive, keep = _load_bearing(pairs, N, 2)
    resid = np.sqrt((F[alive] ** 2).sum(axis=1)).max() / np.maximum(delta[keep], 0).mean()
    # to 1e-6, or to round-off (1e-3 tol) for a packing converged far below tol
    assert rep.max_residual == pytest.approx(resid, rel=1e-6, abs=1e-3 * TOL)
    # the documented target: mean relative overlap <delta / (R_a + R_b)> within 1.5x of 1e-4
    rel = delta / pairs[:, 3]
    assert 1e-4 / 1.5 < rel.mean() < 1.5e-4
    assert rep.mean_overlap == pytest.approx(rel.mean(), rel=1e-9)


def test_load_bearing_spheres_are_isostatic_and_rattlers_reported(packing):
    pairs, _ = _brute_force_network(packing)
    # frictionless: a sphere is held by >= dim + 1 = 4 contacts (compressive normal forces must
    # not all lie in one half-space), removed iteratively
    alive, keep = _load_bearing(pairs, N, 4)
    n_live = int(alive.sum())
    n_c = int(keep.sum()) // 2
    rep = packing_diagnostics(packing)
    assert rep.n_rattlers_frictionless == N - n_live
    assert rep.n_rattlers_frictionless < 0.1 * N  # a few per cent (O'Hern et al. 2003, PRE 68 011306)
    z = 2 * n_c / n_live
    assert rep.z_frictionless == pytest.approx(z, rel=1e-12)
    # jammed periodic frictionless packing: N_c >= d (N' - 1) + 1 (Goodrich, Liu & Nagel 2012,
    # PRL 109 095704), so z >= 2d - (2d - 2) / N'; just above jamming z is near the isostatic 2d = 6
    # (z - 2d ~ (phi - phi_J)^(1/2), O'Hern et al. 2003; at overlap 1e-4 within a few per cent)
    assert n_c >= 3 * (n_live - 1) + 1
    assert rep.excess_contacts == n_c - 3 * (n_live - 1)
    assert 6.0 - 4.0 / n_live <= z < 6.3
    assert rep.connected and rep.dim == 3


def test_packing_fraction_in_the_random_close_packing_range(packing):
    # Random close packing of this size distribution.  Desmond & Weeks 2014 (PRE 90 022204,
    # eq. 3): phi_rcp = 0.634 + 0.0658 delta + 0.0857 S delta^2 with delta the polydispersity
    # (std / mean radius) and S the skewness of the radii.  Section 4.2's number fractions:
    f = np.array([0.52, 0.26, 0.22])
    r = np.array([19.0, 22.0, 28.0])
    mean = f @ r  # 21.76 um
    std = np.sqrt(f @ (r - mean) ** 2)  # 3.54 um
    delta = std / mean  # 0.163
    skew = f @ (r - mean) ** 3 / std**3  # 0.96
    phi_rcp = 0.634 + 0.0658 * delta + 0.0857 * skew * delta**2  # 0.647
    assert phi_rcp == pytest.approx(0.647, abs=1e-3)
    # soft-sphere jamming by a quench depends on the protocol by about +-0.01 (Chaudhuri, Berthier
    # & Sastry 2010, PRL 104 165701: 0.648-0.662 for a bidisperse mixture), and a few hundred
    # spheres scatter by about 0.005 (O'Hern et al. 2003); at overlap 1e-4 phi exceeds phi_J by ~1e-4
    rep = packing_diagnostics(packing)
    assert phi_rcp - 0.015 < rep.phi < phi_rcp + 0.02


def test_reproducible_from_the_seed():
    # two independent builds of one seed, one through the textual spec of the CLI
    a, b = spheres(64, 3, overlap=1e-4), from_spec("spheres:64:3:1e-4")
    assert np.array_equal(a.centres, b.centres) and np.array_equal(a.radii, b.radii)
    assert np.array_equal(a.cell, b.cell) and a.name == "spheres N=64 seed=3"
    assert b.name == "spheres N=64 seed=3 overlap=0.0001"          # a spec's packing says its overlap
    # the compiled kernel's packing too (where numba is installed), at rest by brute force
    kernel = "numba" if kernels.HAVE_NUMBA else "numpy"
    d, e = spheres(64, 3, kernel=kernel), spheres(64, 3, kernel=kernel)
    assert np.array_equal(d.centres, e.centres) and np.array_equal(d.cell, e.cell)
    pairs, F = _brute_force_network(d)
    assert np.sqrt((F**2).sum(axis=1)).max() / np.maximum(pairs[:, 2], 0).mean() < 2 * TOL
    c = spheres(64, 4, overlap=1e-3)
    assert not np.array_equal(a.radii, c.radii)  # sizes are assigned to spheres at random


def test_given_distribution_and_fixed_packing_fraction():
    # a 50:50 bidisperse mixture of radius ratio 1.4 (O'Hern et al. 2003) at a fixed packing fraction
    a = spheres(80, 2, radii=(0.5, 0.7), fractions=(0.5, 0.5), phi_target=0.68)
    assert np.unique(a.radii, return_counts=True)[1].tolist() == [40, 40]
    assert a.packing_fraction == pytest.approx(0.68, rel=1e-12)
    assert "radii=[0.5, 0.7]" in a.name
    pairs, F = _brute_force_network(a)
    assert np.sqrt((F**2).sum(axis=1)).max() / np.maximum(pairs[:, 2], 0).mean() < 2 * TOL
    with pytest.raises(ValueError, match="below the jamming point"):
        spheres(80, 2, radii=(0.5, 0.7), fractions=(0.5, 0.5), phi_target=0.55)


@pytest.mark.parametrize("n, fractions, expected", [
    (200, (0.52, 0.26, 0.22), [104, 52, 44]),
    (101, (0.5, 0.5), [51, 50]),          # 50.5, 50.5: the tie goes to the first class
    (10, (0.25, 0.25, 0.5), [3, 2, 5]),   # 2.5, 2.5, 5
    (7, (1.0,), [7]),
])
def test_size_counts_by_largest_remainder(n, fractions, expected):
    assert size_counts(n, fractions).tolist() == expected


@pytest.mark.parametrize("bad, match", [
    (dict(n_grains=32), "n_grains"),
    (dict(seed=-2), "seed"),
    (dict(radii=(0.02, -0.01), fractions=(0.5, 0.5)), "radii"),
    (dict(radii=(0.02, 0.02), fractions=(0.5, 0.5)), "distinct"),
    (dict(radii=(0.02, 0.03), fractions=(0.5, 0.4)), "sum to 1"),
    (dict(radii=(0.02, 0.03), fractions=(1.0,)), "one length"),
    (dict(radii=(0.02, float("nan")), fractions=(0.5, 0.5)), "radii"),
    (dict(radii=("a", 0.03), fractions=(0.5, 0.5)), "numbers"),
    (dict(overlap=0.5), "overlap"),
    (dict(solver="fire"), "solver"),
])
def test_bad_arguments(bad, match):
    kw = dict(n_grains=100, seed=0)
    kw.update(bad)
    with pytest.raises(ValueError, match=match):
        spheres(kw.pop("n_grains"), kw.pop("seed"), **kw)


def test_stiffness_in_3d_is_the_derivative_of_the_forces():
    # the Newton finish's 3-D stiffness against central differences of the net forces
    # (H = -dF/dx) at a random overlapping state of 30 spheres in a periodic cube
    from grainmech.runtime.packing import Soft, box_side

    R, L, x = reference.random_state(7, 30, 0.75, 3)
    assert box_side(R, 0.75, 3) == pytest.approx(L, rel=1e-14)
    sys = Soft(R, L, 3)
    H = sys.hessian(x).toarray() - 1e-8 * np.eye(90)  # without the Newton shift
    num = reference.central_difference_stiffness(lambda y: sys.forces(y)[0], x)
    assert np.abs(H).max() > 0.5
    assert np.max(np.abs(H - num)) < 1e-6 * np.max(np.abs(H))
    assert np.allclose(H, H.T, atol=0)


@pytest.mark.slow
def test_large_sphere_packing_is_jammed():
    # speed is a benchmark (grainmech bench packing, docs/packing.md), never asserted here
    rep = packing_diagnostics(spheres(2000, 1))
    assert rep.connected and rep.max_residual < 2 * TOL
    assert 6.0 - 4.0 / rep.n_grains <= rep.z_frictionless < 6.2
    assert rep.n_rattlers_frictionless < 0.1 * rep.n_grains
    assert 0.632 < rep.phi < 0.667
