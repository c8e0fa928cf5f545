"""runtime/mechanics/bloch_subspace.py by hand: the distance to the first Brillouin zone's boundary, and the
refusal of a sphere assembly's Bloch system in its words.

``zone_boundary`` is what ``grainmech dispersion``, the scenes and ``wave_models.study`` sample up to; the
subspace tests (test_dispersion_subspace*.py) do not call it.  The reference is the zone's definition, found
apart from the code's formula and its reduced basis: ``t n`` is in the zone while it is at least as near to 0
as to every reciprocal vector, each of ``i b_1 + j b_2`` with ``|i|, |j| <= 30`` of the basis as given (not
reduced), and the boundary is found by bisection on ``t``.

``FoldedWaves.ritz`` (the Rayleigh-Ritz step of every wave vector) is checked on small pencils made here: a basis
whose columns' M-norms are far below 1 (and far apart) against the same basis unscaled, with the Ritz values of
``scipy.linalg.eigh`` of the dense unscaled pencil, and a unit-diagonal Gram whose smallest eigenvalue is just below
or above the cut of near-dependent directions, with the Ritz values from the 2x2 determinant by hand.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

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


@pytest.mark.parametrize("scale", [(1e-12, 1e-1, 1e-4), (1e6, 1.0, 1e-6), (1.0, 1.0, 1.0)])
def test_ritz_values_do_not_depend_on_the_size_of_the_basis_columns(scale):
    # the span of V diag(t) is that of V, so its Ritz values and Ritz vectors are those of the unscaled pencil,
    # whatever the columns' M-norms (here 4e-23 .. 4e13 kN s^2/mm; in the first set all below 1, the smallest
    # 3e-22 of the largest: without the column scaling the cut of near-dependent directions would drop it)
    rng = np.random.default_rng(3)
    V0 = rng.standard_normal((6, 3)) + 1j * rng.standard_normal((6, 3))
    mass = rng.uniform(0.5, 2.0, 6)
    R = rng.standard_normal((6, 6))
    K = R @ R.T + 6.0 * np.eye(6)                  # positive definite
    ref, C0 = scipy.linalg.eigh(V0.conj().T @ K @ V0, V0.conj().T @ (mass[:, None] * V0))
    V = V0 * np.asarray(scale)[None, :]
    theta, C = FoldedWaves.ritz(V.conj().T @ K @ V, V.conj().T @ (mass[:, None] * V))
    assert theta.shape == (3,)
    # bound: a well-conditioned 3x3 pencil (Ritz values 5.1, 6.9, 15.4) after the scaling, round-off 1e-15 each
    np.testing.assert_allclose(theta, ref, rtol=1e-12)
    U, U0 = V @ C, V0 @ C0
    # M-normalised, and each Ritz vector that of the unscaled pencil up to its phase (distinct Ritz values)
    np.testing.assert_allclose(U.conj().T @ (mass[:, None] * U), np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.abs(np.diag(U.conj().T @ (mass[:, None] * U0))), np.ones(3), rtol=1e-12)


@pytest.mark.parametrize("power", [40, 38])
def test_ritz_drops_a_direction_dependent_to_below_1e_12_of_the_largest_gram_eigenvalue(power):
    # unit-diagonal Gram [[1, r], [r, 1]], r = 1 - e: eigenvalues e and 2 - e on (1, -1) and (1, 1) / sqrt 2.
    # The cut keeps a direction above 1e-12 times the largest (2 - e): e = 2^-40 = 9.1e-13 is dropped, leaving the
    # Ritz value of (1, 1) alone, (a + 2 b + c) / (2 (1 + r)); e = 2^-38 = 3.6e-12 is kept, and the Ritz values
    # are the roots of det(A - theta M) = (1 - r^2) theta^2 - (a + c - 2 b r) theta + (a c - b^2)
    a, b, c = 3.0, 1.0, 2.0
    e = 2.0**-power
    r = 1.0 - e                                   # exact in binary
    theta, _ = FoldedWaves.ritz(np.array([[a, b], [b, c]], dtype=complex),
                                np.array([[1.0, r], [r, 1.0]], dtype=complex))
    if power == 40:
        assert theta.shape == (1,)
        # bound: a 2x2 eigh of entries of order 1, round-off 1e-15
        np.testing.assert_allclose(theta, [(a + 2 * b + c) / (2 * (1 + r))], rtol=1e-13)
        return
    qa, qb, qc = e * (2.0 - e), a + c - 2 * b * r, a * c - b * b
    disc = np.sqrt(qb * qb - 4 * qa * qc)
    assert theta.shape == (2,)
    # bounds: the small root is well conditioned (round-off 1e-15); the large one, (a - 2b + c) / (2 e) = 4e11,
    # rests on the Gram's eigenvalue e = 3.6e-12, which eigh gives to 2 eps = 4.4e-16 absolute: 1.2e-4 relative
    np.testing.assert_allclose(theta[0], 2 * qc / (qb + disc), rtol=1e-12)
    np.testing.assert_allclose(theta[1], (qb + disc) / (2 * qa), rtol=1e-3)
