"""The dimension of an assembly is a parameter: 3-D spheres through the same Assembly, contacts and IO."""

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly, image_offsets, load, save, tile
from grainmech.runtime.mechanics.contacts import find_contacts, spanning_rank


def _random_spheres(n=40, seed=3, L=4.0):
    rng = np.random.default_rng(seed)
    return Assembly(centres=rng.random((n, 3)) * L, radii=rng.uniform(0.3, 0.6, n), cell=np.eye(3) * L, name="r")


def _brute_contacts(x, r, cell, tol=1e-9):
    """Every pair (a <= b) and every image offset in {-1,0,1}^3, by a plain triple loop."""
    out = set()
    n = len(r)
    for a in range(n):
        for b in range(a, n):
            for o in image_offsets(3):
                if a == b and not (o[np.flatnonzero(o)[0]] > 0 if o.any() else False):
                    continue
                l = x[b] + cell @ o - x[a]
                if np.linalg.norm(l) <= (r[a] + r[b]) * (1 + tol):
                    out.add((a, b, tuple(np.round(cell @ o, 12))))
    return out


def test_sphere_assembly_validates_and_measures():
    asm = _random_spheres()
    assert asm.dim == 3
    assert asm.volume == pytest.approx(64.0, rel=1e-15)
    assert asm.packing_fraction == pytest.approx(4 / 3 * np.pi * np.sum(asm.radii**3) / 64.0, rel=1e-15)
    with pytest.raises(ValueError, match="volume, not an area"):
        asm.area
    with pytest.raises(ValueError, match=r"centres must have shape \[n, 3\]"):
        Assembly(centres=np.zeros((2, 2)), radii=[1.0, 1.0], cell=np.eye(3) * 5)
    with pytest.raises(ValueError, match=r"cell must have shape \[2, 2\] \(disks\) or \[3, 3\]"):
        Assembly(centres=np.zeros((1, 4)), radii=[1.0], cell=np.eye(4))
    with pytest.raises(ValueError, match="duplicates"):
        Assembly(centres=[[0.1, 0.1, 0.1], [0.1, 0.1, 0.1]], radii=[1.0, 1.0], cell=np.eye(3) * 5)
    with pytest.raises(ValueError, match="own periodic image"):
        Assembly(centres=[[0.0, 0.0, 0.0]], radii=[1.0], cell=np.diag([5.0, 5.0, 1e-12]))


def test_sphere_contacts_match_a_brute_force_search():
    asm = _random_spheres()
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    got = {(int(a), int(b), tuple(np.round(s, 12))) for a, b, s in zip(c.a, c.b, c.shift)}
    assert got == _brute_contacts(asm.centres, asm.radii, asm.cell)
    # two hypot steps (each within 1 u, u = eps / 2) against sqrt of three squares summed (2.5 u): <= 4.5 u = 5e-16
    # relative (measured 2.2e-16), not a BLAS result
    np.testing.assert_allclose(c.length, np.linalg.norm(c.l, axis=1), rtol=1e-15)
    with pytest.raises(ValueError, match="2-D contacts only"):
        c.tangent


def test_simple_cubic_contacts_self_images_and_spanning():
    # one sphere of diameter 1 in a unit cube touches its own six images: three contacts kept once each
    asm = Assembly(centres=[[0.0, 0.0, 0.0]], radii=[0.5], cell=np.eye(3))
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    assert c.n_contacts == 3
    assert sorted(map(tuple, np.abs(c.l))) == sorted(map(tuple, np.eye(3)))
    assert spanning_rank(c, 1) == 3
    big = tile(asm, 2, 3, 4)
    cb = find_contacts(big.centres, big.radii, big.cell)
    assert big.n_grains == 24 and cb.n_contacts == 3 * 24   # 6 neighbours per sphere, each contact once
    assert spanning_rank(cb, 24) == 3
    np.testing.assert_allclose(big.cell, np.diag([2.0, 3.0, 4.0]))


def test_sphere_assembly_round_trips(tmp_path):
    asm = _random_spheres(n=7)
    for suffix in (".npz", ".json"):
        back = load(save(asm, tmp_path / f"a{suffix}"))
        assert back.dim == 3
        np.testing.assert_array_equal(back.centres, asm.centres)
        np.testing.assert_array_equal(back.cell, asm.cell)


def test_two_dimensional_tile_refuses_a_third_count():
    asm = Assembly(centres=[[0.0, 0.0]], radii=[0.5], cell=np.eye(2))
    with pytest.raises(ValueError, match="no third direction"):
        tile(asm, 2, 2, 2)
