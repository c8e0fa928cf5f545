"""The contact network's measures (mechanics/contacts.py) on hand-built cases: the spanning rank of clusters
that close on themselves or do not, the grains whose contacts cross the cell edge, the harmonics of the
fabric, the dispatch to the 3-D fabric and the rattler threshold's refusal.

By hand: a cluster inside the cell (a flower of 7 touching disks, a pair, a V of three) closes no loop across
the cell, so its spanning rank is 0 however its grains are numbered; a row of touching disks along x in a
cell as long as the row closes in x only (rank 1), a double row of a hexagonal strip too; a disk touching its
own image along x closes in x (rank 1).  The harmonics of the conventions: ``a_m = 2 sum w cos(m t) / sum w``,
``b_m = 2 sum w sin(m t) / sum w`` with ``w = 1, |l|^2, |l|^4``; at t = 15 deg the sines of 2t, 4t, 6t are
1/2, sqrt(3)/2, 1.  Tolerance 1e-15 absolute on O(1) harmonics: a few roundings.
"""

import math

import numpy as np
import pytest

from grainmech.runtime.mechanics.contacts import (Contacts, Fabric, Fabric3D, crossing_grains, fabric,
                                                  fabric_from_branches, find_contacts, rattlers, spanning_rank)

SQ3 = math.sqrt(3.0)


def _flower(centre=(10.0, 10.0)):
    """A disk of diameter 1 and its 6 touching neighbours (hexagonal), numbered in a scrambled order."""
    ang = np.arange(6) * np.pi / 3 + 0.1
    pts = np.vstack([centre, np.c_[np.cos(ang), np.sin(ang)] + centre])
    return pts[[3, 0, 5, 1, 6, 2, 4]]


def _rank(centres, cell, radius=0.5):
    centres = np.asarray(centres, float)
    c = find_contacts(centres, np.full(len(centres), radius), np.asarray(cell, float))
    return spanning_rank(c, len(centres)), c


def test_a_cluster_inside_the_cell_does_not_span_it():
    rank, c = _rank(_flower(), np.diag([20.0, 20.0]))
    assert c.n_contacts == 12                        # 6 spokes and 6 rim contacts
    assert rank == 0
    # a pair (one contact, no loop) and a V of three (two contacts) in the same cell
    assert _rank([[5.0, 5.0], [6.0, 5.0]], np.diag([20.0, 20.0]))[0] == 0
    assert _rank([[6.0, 5.0], [5.5, 5.0 + SQ3 / 2], [5.0, 5.0]], np.diag([20.0, 20.0]))[0] == 0
    rank, c = _rank([[6.5, 5.0], [5.0, 5.0], [6.0, 5.0]], np.diag([20.0, 20.0]))     # 1 - 2 - 0 in a line
    assert (c.n_contacts, rank) == (2, 0)
    # a ring of 4 around a square of side 1, numbered A = 0, C = 1, B = 2, D = 3: the tree from 0 reaches 1
    # through 2, along the contact (1, 2) whose first grain is the child
    rank, c = _rank([[5.0, 5.0], [6.0, 6.0], [6.0, 5.0], [5.0, 6.0]], np.diag([20.0, 20.0]))
    assert sorted(zip(c.a.tolist(), c.b.tolist())) == [(0, 2), (0, 3), (1, 2), (1, 3)]
    assert rank == 0


def test_no_contacts_have_rank_zero_and_a_disk_touching_its_own_image_spans_one_direction():
    none = Contacts(a=np.zeros(0, int), b=np.zeros(0, int), shift=np.zeros((0, 2)), l=np.zeros((0, 2)))
    assert spanning_rank(none, 3) == 0
    rank, c = _rank([[0.5, 1.5]], np.diag([1.0, 3.0]))
    assert (c.n_contacts, int(c.a[0]), int(c.b[0]), rank) == (1, 0, 0, 1)


def _double_row(n, y0=2.0):
    """A hexagonal strip of two rows of n disks (diameter 1) along x, period n: closes in x only."""
    lower = np.c_[np.arange(n) + 0.5, np.full(n, y0)]
    upper = np.c_[np.arange(n) + 1.0, np.full(n, y0 + SQ3 / 2)]
    return np.vstack([lower, upper])


def test_the_largest_cluster_decides_and_the_others_are_left_out():
    # grains 0-6: a flower away from the strip; grains 7-: a double row spanning x (more contacts)
    strip = _double_row(8)
    centres = np.vstack([_flower(centre=(4.0, 12.0)), strip])
    rank, c = _rank(centres, np.diag([8.0, 20.0]))
    assert rank == 1
    # the strip alone, and numbered first
    assert _rank(strip, np.diag([8.0, 20.0]))[0] == 1
    assert _rank(np.vstack([strip, _flower(centre=(4.0, 12.0))]), np.diag([8.0, 20.0]))[0] == 1


def test_a_lattice_of_small_grains_spans_both_directions():
    # the hexagonal lattice at the scale 1e-4 mm: the cut-off is relative to the branch length
    n = 4
    x = np.array([[i + 0.5 * (j % 2), j * SQ3 / 2] for j in range(n) for i in range(n)]) + 0.25
    cell = np.diag([float(n), n * SQ3 / 2])
    rank, c = _rank(x * 1e-4, cell * 1e-4, radius=0.5e-4)
    assert (c.n_contacts, rank) == (3 * n * n, 2)


def test_crossing_grains_are_those_with_a_contact_through_the_cell_edge():
    # a row of 4 disks along x, period 4: only the contact 3 -> 0 crosses (shift (4, 0))
    centres = np.c_[np.arange(4) + 0.5, np.full(4, 1.5)]
    c = find_contacts(centres, np.full(4, 0.5), np.diag([4.0, 3.0]))
    out = crossing_grains(c, 5)                          # grain 4: no contact at all
    assert out.dtype == bool
    assert out.tolist() == [True, False, False, True, False]
    # a cell of side 1 (shift components of magnitude 1.0) with an interior contact: 0 touches 1 and its image
    centres = np.array([[0.25, 0.5], [0.75, 0.5]])
    c = find_contacts(centres, np.full(2, 0.25), np.diag([1.0, 4.0]))
    assert sorted(map(tuple, c.shift.tolist())) == [(-1.0, 0.0), (0.0, 0.0)]
    assert crossing_grains(c, 3).tolist() == [True, True, False]
    inner = Contacts(a=np.array([0]), b=np.array([1]), shift=np.zeros((1, 2)), l=np.array([[0.5, 0.0]]))
    assert crossing_grains(inner, 2).tolist() == [False, False]


def test_the_harmonics_of_two_contacts_by_hand():
    # contact 1 at 15 deg, |l| = 1 (weights 1, 1, 1); contact 2 at 0 deg, |l| = 2 (weights 1, 4, 16)
    t = math.radians(15.0)
    l = np.array([[math.cos(t), math.sin(t)], [2.0, 0.0]])
    c = Contacts(a=np.array([0, 1]), b=np.array([1, 2]), shift=np.zeros((2, 2)), l=l)
    f = fabric(c, 4.0)
    assert isinstance(f, Fabric)
    assert (f.N_p, f.l2N_p, f.l4N_p) == (0.5, 5.0 / 4.0, 17.0 / 4.0)
    sines = {2: 0.5, 4: SQ3 / 2, 6: 1.0}                  # sin(m t) at t = 15 deg; 0 for contact 2
    cosines = {2: SQ3 / 2, 4: 0.5, 6: 0.0}                # cos(m t); 1 for contact 2
    for h, w2 in ((f.harmonics, 1.0), (f.harmonics_l2, 4.0), (f.harmonics_l4, 16.0)):
        W = 1.0 + w2
        for m in (2, 4, 6):
            assert h[f"b{m}"] == pytest.approx(2 * sines[m] / W, abs=1e-15)
            assert h[f"a{m}"] == pytest.approx(2 * (cosines[m] + w2) / W, abs=1e-15)
    d = f.to_dict()
    assert d == {"N_p": 0.5, "l2N_p": 1.25, "l4N_p": 4.25, "harmonics": f.harmonics,
                 "harmonics_l2": f.harmonics_l2, "harmonics_l4": f.harmonics_l4}


def test_the_fabric_of_3d_contacts_is_the_fabric_of_their_branches():
    # the three axis branches of tests/test_fabric_3d_by_hand.py: N_p = 3/4, l2N_p = 6/4, l4N_p = 18/4
    l = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    c = Contacts(a=np.array([0, 0, 0]), b=np.array([1, 2, 3]), shift=np.zeros((3, 3)), l=l)
    f = fabric(c, 4.0)
    assert isinstance(f, Fabric3D)
    assert (f.N_p, f.l2N_p, f.l4N_p) == (0.75, 1.5, 4.5)
    assert f.coeffs_l2["a2_0"] == pytest.approx(math.sqrt(5) * (-(4 + 1) / 2 + 1) / 6, rel=1e-14)


def test_integer_branches_are_measured_as_floats():
    # 10**10 squared is 1e20, beyond int64 (9.2e18): the branches are converted to float first
    f = fabric_from_branches([[10**10, 0, 0]], 1.0)
    assert (f.N_p, f.l2N_p, f.l4N_p) == (1.0, 1e20, 1e40)


def test_the_rattler_threshold_is_a_non_negative_integer():
    c = Contacts(a=np.array([0]), b=np.array([1]), shift=np.zeros((1, 2)), l=np.array([[1.0, 0.0]]))
    assert rattlers(c, 3, min_contacts=0).tolist() == [False, False, False]   # no grain has fewer than 0
    assert rattlers(c, 3, min_contacts=1).tolist() == [False, False, True]
    for bad in (-1, 1.5):
        with pytest.raises(ValueError) as err:
            rattlers(c, 3, min_contacts=bad)
        assert err.value.args[0] == f"min_contacts must be a non-negative integer, got {bad!r}"


# ---- the contact search ------------------------------------------------------------------------------


def test_the_contacts_of_one_pair_through_four_images_are_sorted_by_shift():
    # grains at (1/4, 1/4) and (3/4, 3/4) of a unit cell, radius 0.36: |l| = sqrt(2)/2 = 0.707 <= 0.72 to grain 1
    # and to its images at the shifts (-1, -1), (-1, 0), (0, -1); a grain's own images are 1 away (> 0.72)
    c = find_contacts(np.array([[0.25, 0.25], [0.75, 0.75]]), np.full(2, 0.36), np.eye(2))
    assert c.a.tolist() == [0, 0, 0, 0] and c.b.tolist() == [1, 1, 1, 1]
    assert c.shift.tolist() == [[-1.0, -1.0], [-1.0, 0.0], [0.0, -1.0], [0.0, 0.0]]
    assert c.l.tolist() == [[-0.5, -0.5], [-0.5, 0.5], [0.5, -0.5], [0.5, 0.5]]
    # the same lattice spanned by the columns (0, -1) and (1, 0): the images come in another order, the list
    # is sorted all the same
    r = find_contacts(np.array([[0.25, 0.25], [0.75, 0.75]]), np.full(2, 0.36), np.array([[0.0, 1.0], [-1.0, 0.0]]))
    assert r.shift.tolist() == c.shift.tolist() and r.l.tolist() == c.l.tolist()


def test_integer_input_gives_float_branches_and_large_grains_are_found():
    # centres, radii and cell as integers: the branch vectors and shifts are floats (mm) all the same
    c = find_contacts(np.array([[2, 2], [6, 2]]), np.array([2, 2]), np.array([[8, 0], [0, 8]]))
    assert (c.l.dtype, c.shift.dtype) == (np.dtype(float), np.dtype(float))
    # radius 2: the candidate radius is 2 r_max = 4, the contacts 0-1 (l = 4 along x) and 0-image of 1
    assert c.shift.tolist() == [[-8.0, 0.0], [0.0, 0.0]] and c.l.tolist() == [[-4.0, 0.0], [4.0, 0.0]]


def test_two_grains_at_the_same_centre_have_no_contact_between_them():
    # a zero branch vector has no normal: the pair is not a contact (the grains' other contacts are)
    c = find_contacts(np.array([[1.0, 1.0], [1.0, 1.0], [2.0, 1.0]]), np.full(3, 0.5), np.diag([8.0, 8.0]))
    assert sorted(zip(c.a.tolist(), c.b.tolist())) == [(0, 2), (1, 2)]


def test_a_grain_wider_than_the_cell_is_refused_by_the_contact_search():
    with pytest.raises(ValueError) as err:
        find_contacts(np.array([[0.5, 0.5]]), np.array([0.75]), np.eye(2))
    assert err.value.args[0] == ("find_contacts: grain 0 has diameter 1.5 mm, more than the periodic cell's smallest "
                                 "width 1 mm: it would overlap periodic images beyond the nearest cells, which the "
                                 "contact search does not see; enlarge the cell (tile it) or shrink the grains")
