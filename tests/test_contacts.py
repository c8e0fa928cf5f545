"""Periodic contact search, fabric and rattlers against exact lattice results and brute force."""

import itertools

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly, hexagonal
from grainmech.runtime.mechanics.contacts import Contacts, coordination, crossing_grains, fabric, find_contacts, rattlers


def _contacts(a):
    return find_contacts(a.centres, a.radii, a.cell)


@pytest.mark.parametrize("nx, ny", [(1, 2), (2, 2), (3, 4), (4, 6)])
def test_hexagonal_coordination_six_and_exact_l2Np(nx, ny):
    # close-packed lattice, d = 1: every disk touches 6 neighbours at distance 1, i.e. 3 contacts
    # per grain; area per grain sqrt(3)/2, so l^2 N_p = 3 / (sqrt 3 / 2) = 2 sqrt 3 and
    # l^4 N_p = 2 sqrt 3 (|l| = 1), N_p = 2 sqrt 3 per mm^2.  Independent of the repetition.
    a = hexagonal(nx, ny, 1.0)
    c = _contacts(a)
    assert c.n_contacts == 3 * a.n_grains
    assert np.all(coordination(c, a.n_grains) == 6)
    f = fabric(c, a.area)
    assert f.l2N_p == pytest.approx(2 * np.sqrt(3), rel=1e-12)
    assert f.l4N_p == pytest.approx(2 * np.sqrt(3), rel=1e-12)
    assert f.N_p == pytest.approx(2 * np.sqrt(3), rel=1e-12)
    # six directions 60 degrees apart: harmonics 2 and 4 vanish, the 6th is 2 cos(6 * 0) = 2
    assert f.harmonics["a2"] == pytest.approx(0, abs=1e-12)
    assert f.harmonics["a4"] == pytest.approx(0, abs=1e-12)
    assert f.harmonics["a6"] == pytest.approx(2, abs=1e-12)


def test_hexagonal_diameter_scales_l4Np_only():
    # |l| = d: l^2 N_p is scale free (2 sqrt 3), l^4 N_p = 2 sqrt 3 d^2
    c = _contacts(hexagonal(2, 4, 0.3))
    f = fabric(c, hexagonal(2, 4, 0.3).area)
    assert f.l2N_p == pytest.approx(2 * np.sqrt(3), rel=1e-12)
    assert f.l4N_p == pytest.approx(2 * np.sqrt(3) * 0.09, rel=1e-12)


def _random_disks(n, cell, seed, rmin=0.05, rmax=0.12):
    rng = np.random.default_rng(seed)
    frac = rng.random((n, 2))
    return frac @ np.asarray(cell).T, rng.uniform(rmin, rmax, n)


def _canonical(c: Contacts, x):
    # the multiset of branch vectors, each as +l and -l, sorted
    L = np.concatenate([c.l, -c.l])
    L = np.round(L, 10)
    return L[np.lexsort((L[:, 1], L[:, 0]))]


def test_renumbering_permutes_contacts_only():
    cell = np.diag([1.0, 1.2])
    x, r = _random_disks(60, cell, 1)
    c = find_contacts(x, r, cell)
    assert c.n_contacts > 30
    p = np.random.default_rng(2).permutation(60)
    cp = find_contacts(x[p], r[p], cell)
    assert cp.n_contacts == c.n_contacts
    assert np.array_equal(_canonical(c, x), _canonical(cp, x[p]))
    # the same grain pairs, in the original numbering
    pairs = {tuple(sorted((int(a), int(b)))) for a, b in zip(c.a, c.b)}
    pairs_p = {tuple(sorted((int(p[a]), int(p[b])))) for a, b in zip(cp.a, cp.b)}
    assert pairs == pairs_p


def _brute_force(x, r, cell, rel_tol=1e-9, reach=2):
    """All pairs against images -reach..reach in each lattice direction (test-only reference)."""
    found = set()
    n = len(r)
    for a, b in itertools.product(range(n), range(n)):
        for i, j in itertools.product(range(-reach, reach + 1), repeat=2):
            s = i * cell[:, 0] + j * cell[:, 1]
            l = x[b] + s - x[a]
            dist = np.hypot(*l)
            if dist == 0 or dist > (r[a] + r[b]) * (1 + rel_tol):
                continue
            key = min((a, b, i, j), (b, a, -i, -j))
            found.add(key)
    return found


@pytest.mark.parametrize("shear", [0.0, 0.35, -0.5])
def test_oblique_cell_matches_brute_force(shear):
    cell = np.array([[1.0, shear], [0.0, 0.9]])  # columns are the lattice vectors
    x, r = _random_disks(25, cell, 5)
    c = find_contacts(x, r, cell)
    inv = np.linalg.inv(cell)
    got = set()
    for a, b, s in zip(c.a, c.b, c.shift):
        i, j = np.rint(inv @ s).astype(int)
        got.add(min((int(a), int(b), int(i), int(j)), (int(b), int(a), -int(i), -int(j))))
    expected = _brute_force(x, r, cell)
    assert len(expected) > 10
    assert got == expected
    assert c.n_contacts == len(expected)  # each contact once


def test_gap_exactly_at_the_tolerance_is_a_contact():
    # binary fractions: distance 1 + 2^-10 equals (R_a + R_b)(1 + rel_tol) exactly in floating point
    tol = 2.0**-10
    cell = np.diag([4.0, 4.0])
    x = np.array([[0.5, 2.0], [1.5 + tol, 2.0]])
    r = np.array([0.5, 0.5])
    assert find_contacts(x, r, cell, rel_tol=tol).n_contacts == 1
    x_far = x.copy()
    x_far[1, 0] = np.nextafter(x[1, 0], 10.0)
    assert find_contacts(x_far, r, cell, rel_tol=tol).n_contacts == 0
    # default tolerance: exact touching is a contact, a gap of 2e-9 relative is not
    assert find_contacts(np.array([[0.5, 2.0], [1.5, 2.0]]), r, cell).n_contacts == 1
    assert find_contacts(np.array([[0.5, 2.0], [1.5 + 2e-9, 2.0]]), r, cell).n_contacts == 0


def test_contact_across_the_edge_has_the_image_shift():
    cell = np.diag([2.0, 2.0])
    x = np.array([[0.1, 1.0], [1.95, 1.0]])
    c = find_contacts(x, np.array([0.1, 0.1]), cell)
    assert c.n_contacts == 1
    assert np.allclose(c.shift[0], [-2.0, 0.0]) and np.allclose(c.l[0], [-0.15, 0.0])
    assert crossing_grains(c, 2).tolist() == [True, True]


def _contacts_from_pairs(pairs):
    p = np.array(pairs)
    z = np.zeros((len(p), 2))
    return Contacts(a=p[:, 0], b=p[:, 1], shift=z, l=z + 1.0)


def test_rattlers_cascade():
    # triangle 0-1-2 with a dangling chain 2-3-4 and an isolated grain 5: removing 4 (1 contact)
    # leaves 3 with 1 contact, so 3, 4 and 5 are rattlers; the triangle (2 contacts each) is not
    c = _contacts_from_pairs([(0, 1), (1, 2), (0, 2), (2, 3), (3, 4)])
    assert rattlers(c, 6).tolist() == [False, False, False, True, True, True]
    # with the frictionless criterion (3 contacts) nothing survives
    assert rattlers(c, 6, min_contacts=3).all()
    # a self-image contact counts twice: a single grain touching its images left and right
    assert not rattlers(_contacts_from_pairs([(0, 0)]), 1).any()
    with pytest.raises(ValueError):
        rattlers(c, 6, min_contacts=-1)


def test_rattler_in_a_lattice_vacancy():
    # a small disk in a hexagonal vacancy touches nothing; every lattice disk keeps >= 5 contacts
    a = hexagonal(4, 4, 1.0)
    keep = np.ones(a.n_grains, dtype=bool)
    keep[5] = False
    x = np.vstack([a.centres[keep], a.centres[5]])
    r = np.concatenate([a.radii[keep], [0.2]])
    b = Assembly(centres=x, radii=r, cell=a.cell)
    rat = rattlers(_contacts(b), b.n_grains)
    assert rat.tolist() == [False] * (b.n_grains - 1) + [True]


def test_harmonic_keys_are_the_conventions_and_notations():
    # conventions: only a_m, b_m for m = 2, 4, 6 enter eqs. (29)-(31); one list of keys for the whole tool
    from grainmech.derive import notation

    assert notation.HARMONIC_KEYS == ("a2", "b2", "a4", "b4", "a6", "b6")
    f = fabric(_contacts(hexagonal(2, 2)), 1.0)
    for h in (f.harmonics, f.harmonics_l2, f.harmonics_l4):
        assert tuple(h) == notation.HARMONIC_KEYS
