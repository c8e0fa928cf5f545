"""packing_diagnostics on unbalanced and defected lattices, every number computed by hand here.

The base is a square (2-D) or simple cubic (3-D) periodic lattice of spacing 1 and radius
``R = (1 + o)/2``: every nearest-neighbour contact overlaps by ``o``, no other pair touches (the
diagonal sqrt 2 > 1 + o), and every grain is balanced.  Then one grain is displaced, removed, or a
grain is added, and the report is compared with the force balance written out contact by contact
(harmonic law ``f = k max(delta, 0) n``, ``k = 1``; the residual is relative to the mean contact
force, so ``k`` cancels).

Tolerance: coordinates are at most 3, so each length and overlap carries an absolute rounding error
of a few ulps of 3 (4.4e-16); the forces compared are >= 1e-3, so ``rel=1e-10`` bounds the error of
a handful of such terms with a wide margin.  Counts are compared exactly.
"""

import math

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.packing import packing_diagnostics

O = 0.01          # overlap of every lattice contact
R = (1 + O) / 2
REL = 1e-10       # see the module docstring


def lattice(n, dim, extra=(), extra_radii=(), drop=(), move=None):
    """``n^dim`` sites at integer coordinates + 0.5 in a cube of side ``n``; ``drop`` site indices removed,
    ``move = (site, vector)`` displaced, extra grains appended."""
    sites = np.array(np.meshgrid(*[np.arange(n) + 0.5] * dim, indexing="ij")).reshape(dim, -1).T
    radii = np.full(len(sites), R)
    if move is not None:
        sites[move[0]] += move[1]
    keep = np.ones(len(sites), dtype=bool)
    keep[list(drop)] = False
    x = np.vstack([sites[keep]] + [np.reshape(e, (1, dim)) for e in extra])
    r = np.concatenate([radii[keep], np.asarray(extra_radii, dtype=float)])
    return Assembly(centres=x, radii=r, cell=float(n) * np.eye(dim))


def site(n, *idx):
    """Index of the site at integer coordinates ``idx`` (row-major, as ``lattice`` builds them)."""
    return int(np.ravel_multi_index(idx, (n,) * len(idx)))


@pytest.mark.parametrize("dim", [2, 3])
def test_balanced_lattice(dim):
    n = 3
    rep = packing_diagnostics(lattice(n, dim))
    N, nc = n**dim, dim * n**dim                     # dim contacts per site (one per axis, periodic)
    assert (rep.n_grains, rep.n_contacts, rep.n_rattlers, rep.n_rattlers_frictionless) == (N, nc, 0, 0)
    assert rep.z == rep.z_all == rep.z_frictionless == 2 * dim
    assert rep.excess_contacts == nc - dim * (N - 1)            # = dim
    ball = math.pi * R**2 if dim == 2 else 4 / 3 * math.pi * R**3
    assert rep.phi == pytest.approx(N * ball / n**dim, rel=REL)
    assert rep.mean_overlap == pytest.approx(O / (2 * R), rel=REL)
    assert rep.max_overlap == pytest.approx(O / (2 * R), rel=REL)
    assert rep.max_residual < 1e-12                   # exact balance up to the rounding of the lengths
    assert rep.connected and rep.dim == dim


@pytest.mark.parametrize("dim,axis", [(2, 0), (2, 1), (3, 0), (3, 2)])
def test_one_grain_displaced(dim, axis):
    # Grain g at the centre moved by s along the axis (x below; every force of the displaced grain and its
    # neighbours along the axis, so the largest force has a z component in 3-D when the axis is z).  Its contact ahead: overlap o + s; behind: o - s; each of the
    # 2 (dim - 1) transverse neighbours at distance sqrt(1 + s^2): overlap t = 1 + o - sqrt(1 + s^2), its force
    # on g of x-component t s / sqrt(1 + s^2).  Net force on g: (o - s) - (o + s) + 2 (dim - 1) t s / sqrt(1 + s^2);
    # the neighbours ahead and behind get s each, the transverse ones t s / sqrt(1 + s^2) in x and t / sqrt(1 + s^2)
    # - o across: both smaller than |F_g|.
    n, s = 3, 1e-3
    g = site(n, *([1] * dim))
    move = np.zeros(dim)
    move[axis] = s
    rep = packing_diagnostics(lattice(n, dim, move=(g, move)))
    N, nc = n**dim, dim * n**dim
    h = math.sqrt(1 + s * s)
    t = 1 + O - h
    F_g = abs(-2 * s + 2 * (dim - 1) * t * s / h)
    F_side = math.hypot(t * s / h, t / h - O)
    assert F_side < F_g and s < F_g
    overlaps = (nc - 2 - 2 * (dim - 1)) * [O] + [O + s, O - s] + 2 * (dim - 1) * [t]
    mean_f = sum(overlaps) / nc
    assert rep.max_residual == pytest.approx(F_g / mean_f, rel=REL)
    assert rep.mean_overlap == pytest.approx(mean_f / (2 * R), rel=REL)
    assert rep.max_overlap == pytest.approx((O + s) / (2 * R), rel=REL)
    assert (rep.n_contacts, rep.n_rattlers, rep.n_rattlers_frictionless, rep.excess_contacts) == (nc, 0, 0, dim)
    assert rep.connected


@pytest.mark.parametrize("dim", [2, 3])
def test_vacancy(dim):
    # One site removed from a 4^dim lattice: its 2 dim neighbours lose one contact each, so each is pushed
    # towards the hole by the unbalanced force o of the opposite contact: residual o / o = 1.  They keep
    # 2 dim - 1 >= dim + 1 contacts, so nothing rattles; contacts dim n^dim - 2 dim.
    n = 4
    rep = packing_diagnostics(lattice(n, dim, drop=[site(n, *([1] * dim))]))
    N, nc = n**dim - 1, dim * n**dim - 2 * dim
    assert (rep.n_grains, rep.n_contacts, rep.n_rattlers, rep.n_rattlers_frictionless) == (N, nc, 0, 0)
    assert rep.max_residual == pytest.approx(1.0, rel=REL)
    assert rep.z == pytest.approx(2 * nc / N, rel=1e-15) and rep.z_all == rep.z == rep.z_frictionless
    assert rep.excess_contacts == nc - dim * (N - 1)
    assert rep.phi == pytest.approx(N * math.pi * R**2 / n**2 if dim == 2 else N * 4 / 3 * math.pi * R**3 / n**3,
                                    rel=REL)
    assert rep.connected


def test_overlapping_extra_grain_at_a_plaquette_centre():
    # A disk of radius r at the centre of a square plaquette overlaps its 4 corners by e = R + r - sqrt(2)/2
    # (and nothing else: the next sites are at sqrt(10)/2 > R + r).  It is balanced by symmetry; each corner
    # gets e along the diagonal on top of its balanced lattice contacts: residual e / mean, mean over the
    # 2 n^2 + 4 contacts.  The largest relative overlap is the extra grain's, e / (R + r).
    n, r = 3, 0.25
    e = R + r - math.sqrt(2) / 2
    rep = packing_diagnostics(lattice(n, 2, extra=[(1.0, 1.0)], extra_radii=[r]))
    nc = 2 * n * n + 4
    mean_f = (2 * n * n * O + 4 * e) / nc
    assert (rep.n_grains, rep.n_contacts, rep.n_rattlers, rep.n_rattlers_frictionless) == (n * n + 1, nc, 0, 0)
    assert rep.max_residual == pytest.approx(e / mean_f, rel=REL)
    assert rep.max_overlap == pytest.approx(e / (R + r), rel=REL)
    assert rep.mean_overlap == pytest.approx((2 * n * n * O / (2 * R) + 4 * e / (R + r)) / nc, rel=REL)
    assert rep.z == pytest.approx(2 * nc / (n * n + 1), rel=1e-15)
    assert rep.excess_contacts == nc - 2 * (n * n + 1 - 1)
    assert rep.phi == pytest.approx((n * n * math.pi * R**2 + math.pi * r**2) / n**2, rel=REL)


def test_rattlers_with_one_and_with_two_contacts():
    # Two small disks of radius 0.1 (R + 0.1 = 0.605):
    # X at (0.7, 0.7), on the diagonal near the site (0.5, 0.5): distance 0.2 sqrt 2 = 0.283, overlap ex; the
    # next sites are at sqrt(0.68) = 0.825 and 0.8 sqrt 2: one contact.
    # Y at (2.0, 1.8): the sites (1.5, 1.5) and (2.5, 1.5) at sqrt(0.34) = 0.583, overlap ey; (1.5, 2.5) and
    # (2.5, 2.5) at sqrt(0.74) = 0.860: two contacts.
    rx = ry = 0.1
    ex = R + rx - 0.2 * math.sqrt(2)
    ey = R + ry - math.sqrt(0.34)
    asm = lattice(3, 2, extra=[(0.7, 0.7), (2.0, 1.8)], extra_radii=[rx, ry])
    rep = packing_diagnostics(asm)
    n_lat, nc_lat = 9, 18
    assert rep.n_contacts == nc_lat + 3
    # the conventions' rule (< 2): X rattles, Y carries load; the frictionless rule (< 3): both rattle
    assert (rep.n_rattlers, rep.n_rattlers_frictionless) == (1, 2)
    assert rep.z == pytest.approx(2 * (nc_lat + 2) / (n_lat + 1), rel=1e-15)
    assert rep.z_all == pytest.approx(2 * (nc_lat + 3) / (n_lat + 2), rel=1e-15)
    assert rep.z_frictionless == pytest.approx(2 * nc_lat / n_lat, rel=1e-15)
    assert rep.excess_contacts == nc_lat - 2 * (n_lat - 1)
    # forces on the load-bearing grains (the rattler X's push on its corner counts, X itself does not):
    # the corner (0.5, 0.5) gets ex along the diagonal; Y gets 2 ey (0.3 / sqrt 0.34) upwards; its two
    # corners ey each.  The mean is over the load-bearing contacts (lattice and Y's).
    mean_f = (nc_lat * O + 2 * ey) / (nc_lat + 2)
    F_max = max(ex, 2 * ey * 0.3 / math.sqrt(0.34), ey)
    assert F_max == ex
    assert rep.max_residual == pytest.approx(F_max / mean_f, rel=REL)
    assert rep.connected


def test_two_separate_chains_are_not_connected_and_a_chain_has_no_frictionless_backbone():
    # Two rows of 3 disks along x in a 3 x 6 cell, at y = 0.5 and y = 3.5: each disk touches its two row
    # neighbours (2 contacts: load-bearing under the < 2 rule), the rows do not touch.  Two clusters.
    x = [(i + 0.5, y) for y in (0.5, 3.5) for i in range(3)]
    asm = Assembly(centres=np.array(x), radii=np.full(6, R), cell=np.diag([3.0, 6.0]))
    rep = packing_diagnostics(asm)
    assert (rep.n_contacts, rep.n_rattlers, rep.n_rattlers_frictionless) == (6, 0, 6)
    assert rep.z == 2.0 and rep.z_frictionless == 0.0
    assert not rep.connected
    assert rep.max_residual < 1e-12
    # no grain is left in the frictionless set: no jammed network, so no excess contact (the formula
    # N_c' - dim (N' - 1) would give +dim for N' = 0, which reads as jammed)
    assert rep.excess_contacts == 0
    one_row = Assembly(centres=np.array(x[:3]), radii=np.full(3, R), cell=np.diag([3.0, 6.0]))
    rep = packing_diagnostics(one_row)
    assert rep.connected and rep.n_rattlers_frictionless == 3 and rep.excess_contacts == 0


def test_no_load_bearing_grain():
    # two disks far apart: no contact, both rattle; residual infinite (no force to compare with), not connected,
    # and no warning on the way (no mean of an empty set is taken)
    import warnings

    asm = Assembly(centres=np.array([[0.5, 0.5], [2.0, 2.0]]), radii=np.full(2, 0.3), cell=4.0 * np.eye(2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rep = packing_diagnostics(asm)
    assert (rep.n_contacts, rep.n_rattlers, rep.z, rep.z_all, rep.mean_overlap, rep.max_overlap) == (0, 2, 0.0, 0.0, 0.0, 0.0)
    assert rep.max_residual == math.inf and rep.connected is False and rep.excess_contacts == 0
    # one pair touching (1 contact each): both rattle under either rule, the same report
    pair = Assembly(centres=np.array([[0.5, 0.5], [1.1, 0.5]]), radii=np.full(2, 0.3), cell=4.0 * np.eye(2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rep = packing_diagnostics(pair)
    assert (rep.n_contacts, rep.n_rattlers, rep.max_residual, rep.connected) == (1, 2, math.inf, False)


def test_touching_lattice_has_no_force_to_compare_with():
    # spacing 1 and radius 0.5 exactly: every contact touches (overlap 0, exactly: 2 R - 1 = 0), no force at all;
    # the residual relative to a mean force of 0 is infinite, not 0/0
    n = 3
    x = np.array(np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5, indexing="ij")).reshape(2, -1).T
    rep = packing_diagnostics(Assembly(centres=x, radii=np.full(n * n, 0.5), cell=float(n) * np.eye(2)))
    assert (rep.n_contacts, rep.mean_overlap, rep.max_overlap, rep.max_residual) == (18, 0.0, 0.0, math.inf)


def test_given_contacts_are_the_ones_judged_and_to_dict():
    # the balanced 3x3 lattice judged with one of its contacts left out of the list passed: its two grains
    # each miss the force o of that contact, so the residual is o / o = 1 and there are 17 contacts
    from grainmech.runtime.mechanics.contacts import Contacts, find_contacts

    asm = lattice(3, 2)
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    keep = np.arange(c.n_contacts) != 0
    sub = Contacts(a=c.a[keep], b=c.b[keep], shift=c.shift[keep], l=c.l[keep])
    rep = packing_diagnostics(asm, contacts=sub)
    assert rep.n_contacts == 17 and rep.max_residual == pytest.approx(1.0, rel=REL)
    d = rep.to_dict()
    assert d == {"n_grains": 9, "phi": rep.phi, "n_contacts": 17, "n_rattlers": 0, "n_rattlers_frictionless": 0,
                 "z": 2 * 17 / 9, "z_all": 2 * 17 / 9, "excess_contacts": 17 - 2 * 8, "mean_overlap": rep.mean_overlap,
                 "max_overlap": rep.max_overlap, "max_residual": rep.max_residual, "connected": True, "dim": 2,
                 "z_frictionless": 2 * 17 / 9}
    assert rep.phi == pytest.approx(9 * math.pi * R**2 / 9, rel=REL)
    assert rep.mean_overlap == pytest.approx(O / (2 * R), rel=REL)
