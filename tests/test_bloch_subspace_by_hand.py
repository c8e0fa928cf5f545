"""runtime/mechanics/bloch_subspace.py by hand: the distance to the first Brillouin zone's boundary, and the
refusal of a sphere assembly's Bloch system in its words.

``zone_boundary`` is what ``grainmech dispersion``, the scenes and ``wave_models.study`` sample up to; the
subspace tests (test_dispersion_subspace*.py) do not call it.  The reference is the zone's definition, found
apart from the code's formula and its reduced basis: ``t n`` is in the zone while it is at least as near to 0
as to every reciprocal vector, each of ``i b_1 + j b_2`` with ``|i|, |j| <= 30`` of the basis as given (not
reduced), and the boundary is found by bisection on ``t``.
"""

from __future__ import annotations

import numpy as np
import pytest

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics.bloch_subspace import FoldedWaves, reciprocal, zone_boundary
from grainmech.runtime.mechanics.dispersion import bloch_system

_IJ = np.array([(i, j) for i in range(-30, 31) for j in range(-30, 31) if (i, j) != (0, 0)], dtype=float)


def _boundary_by_bisection(b, n):
    """[m] the largest ``t`` with ``|t u| <= |t u - G|`` for every listed ``G`` (``u = n / |n|``, ``n`` [m, 2]),
    by bisection down to adjacent doubles (all directions at once)."""
    n = np.asarray(n, dtype=float)
    u = n / np.hypot(n[:, 0], n[:, 1])[:, None]
    G = _IJ @ np.asarray(b, dtype=float).T

    def inside(t):
        x = t[:, None] * u
        return np.all(np.sum((x[:, None, :] - G[None]) ** 2, axis=2) >= np.sum(x * x, axis=1)[:, None], axis=1)

    lo, hi = np.zeros(len(u)), np.ones(len(u))
    while np.any(inside(hi)):
        hi = np.where(inside(hi), 2.0 * hi, hi)
    # a point t u equidistant from 0 and G has |G| <= 2 t: only those G can bound the zone below hi
    G = G[np.hypot(G[:, 0], G[:, 1]) <= 2.0 * hi.max()]
    for _ in range(1100):                   # at most ~1100 halvings separate two doubles of one binade
        mid = 0.5 * (lo + hi)
        if np.all((mid == lo) | (mid == hi)):
            break
        ok = inside(mid)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return lo


#: columns b_1, b_2: rectangular, the triangular lattice's, an oblique one and two whose reduced basis is
#: several steps from the given one (b_2 nearly b_1, and b_2 = 3 b_1 plus a short vector)
BASES = {
    "rectangular": np.diag([1.0, 2.5]),
    "triangular": reciprocal(np.array([[1.3, 0.65], [0.0, 1.3 * np.sqrt(3) / 2]])),
    "oblique": np.array([[1.0, 0.4], [0.0, 0.8]]),
    "near_parallel": np.array([[1.0, 0.99], [0.0, 0.05]]),
    "unreduced": np.array([[1.0, 3.2], [0.0, 0.7]]),
}


@pytest.mark.parametrize("name", sorted(BASES))
def test_zone_boundary_is_the_zones_definition_in_every_direction(name):
    # 24 directions given as vectors of length 3 (the direction is normalised, the length read nowhere) at
    # 7.5 deg steps from 1 deg, so no direction is perpendicular to a reciprocal vector of these bases; the
    # bisection ends at adjacent doubles, the code's formula is a few roundings: 1e-12 relative
    b = BASES[name]
    a = np.deg2rad(1.0 + 7.5 * np.arange(24))
    n = 3.0 * np.stack([np.cos(a), np.sin(a)], axis=1)
    want = _boundary_by_bisection(b, n)
    got = np.array([zone_boundary(b, tuple(v)) for v in n])
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_zone_boundary_along_the_basis_vectors_and_perpendicular_to_them():
    # a rectangular lattice along its axes: pi/Lx and pi/Ly (in units of the reciprocal spacings: half the
    # spacing); integer directions of any length, and an integer basis; along (0, 1) the vectors (i, 0) are
    # perpendicular to n (n.G = 0 exactly) and are no face
    b = np.array([[2, 0], [0, 5]])
    assert zone_boundary(b, (7, 0)) == pytest.approx(1.0, rel=1e-15)
    assert zone_boundary(b, [0, 4]) == pytest.approx(2.5, rel=1e-15)
    assert zone_boundary(b, (-1, 0)) == pytest.approx(1.0, rel=1e-15)
    # along the diagonal of a square lattice of spacing 1: the corner (1/2, 1/2), at sqrt(2)/2
    assert zone_boundary(np.eye(2), (2, 2)) == pytest.approx(np.sqrt(0.5), rel=1e-15)
    # the triangular lattice of spacing 1 (vectors at 0, 60, 120 deg): a face at 1/2 along each of them, a corner at
    # (1/2) / cos(30 deg) = 1/sqrt(3) halfway between two
    tri = np.array([[1.0, 0.5], [0.0, np.sqrt(3) / 2]])
    assert zone_boundary(tri, (1, 0)) == pytest.approx(0.5, rel=1e-15)
    assert zone_boundary(tri, (0.5, np.sqrt(3) / 2)) == pytest.approx(0.5, rel=1e-15)
    assert zone_boundary(tri, (np.sqrt(3) / 2, 0.5)) == pytest.approx(1 / np.sqrt(3), rel=1e-14)
    assert zone_boundary(tri, (0, 1)) == pytest.approx(1 / np.sqrt(3), rel=1e-14)


def test_folded_waves_refuse_a_sphere_assembly_in_these_words():
    # a simple cubic crystal of spheres: its Bloch system has a cell and three acoustic branches; the refusal is the
    # dimension's, whole
    bs = bloch_system(from_spec("sc:1:1:1"), k_n=17.5, k_s=8.75)
    assert bs.dim == 3 and bs.cell is not None
    with pytest.raises(ValueError) as err:
        FoldedWaves(bs)
    assert str(err.value) == ("method='subspace' is for disks (2-D): its folded long waves are built on two "
                              "translations and one rotation per grain; the Bloch system is 3-D")
