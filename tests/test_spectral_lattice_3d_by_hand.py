"""``spectral.lattice_wavevectors_3d`` by hand: the reciprocal lattice vector of a sphere cell nearest to ``|k| n``.

References written here: on a cubic cell of side 0.5 mm the reciprocal lattice is ``4 pi`` times the integer
vectors, so the nearest one to ``|k| e_x`` is ``4 pi round(|k| / 4 pi) e_x``; on an oblique cell the nearest vector
is found by brute force over the integer coordinates in [-12, 12]^3 (every vector within the magnitudes used,
below 30 1/mm, against a shortest reciprocal vector above 6 1/mm), and each case is one whose rounded
coordinates are not the nearest vector, so the search about them is what finds it (one case per coordinate and
sign).  The refusals' words are the module's, written out.
"""

import itertools

import numpy as np
import pytest

from grainmech.runtime.mechanics.spectral import lattice_wavevectors_3d

#: an upper-triangular cell whose reciprocal vectors are far from orthogonal (columns are the cell vectors)
OBLIQUE = np.array([[1.0, 0.45, 0.3], [0.0, 1.0, 0.4], [0.0, 0.0, 1.0]])
#: (direction, |k|, offset of the nearest vector's coordinates from the rounded ones): one per coordinate and sign
CASES = [((-0.847, 0.205, -0.491), 18.397, (-1, 0, 0)), ((-0.264, 0.897, 0.356), 12.756, (0, -1, 0)),
         ((0.464, 0.548, -0.696), 27.42, (0, 0, -1)), ((0.516, 0.644, 0.564), 6.077, (1, 0, 0)),
         ((-0.083, -0.474, -0.877), 19.653, (0, 1, 0)), ((0.201, -0.158, 0.967), 28.553, (0, 0, 1))]


def brute_nearest(cell, k):
    b = 2.0 * np.pi * np.linalg.inv(cell).T                 # columns b_j with a_i . b_j = 2 pi delta_ij
    ints = np.array(list(itertools.product(range(-12, 13), repeat=3)), dtype=float)
    d = np.sum((ints @ b.T - k) ** 2, axis=1)
    order = np.argsort(d)
    return ints[order[0]], b @ ints[order[0]], (d[order[1]] - d[order[0]]) / d[order[0]]


def test_on_a_cubic_cell_the_nearest_vector_is_the_rounded_multiple_of_4_pi():
    cell = 0.5 * np.eye(3)
    q = 4.0 * np.pi                                           # 12.566 1/mm
    got = lattice_wavevectors_3d(cell, (2.5, 0.0, 0.0), [10.0, 19.0, 25.0, 40.0])
    want = np.array([[q, 0, 0], [2 * q, 0, 0], [2 * q, 0, 0], [3 * q, 0, 0]])
    # round-off only: 2 pi inv(0.5 I) is 4 pi to 1 ulp, times integers below 4
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14 * 3 * q)
    assert got.shape == (4, 3) and got.dtype == float
    # a direction of any length, the order of the magnitudes kept, a scalar magnitude read as one
    np.testing.assert_allclose(lattice_wavevectors_3d(cell, [0, 0, 7], 30.0), [[0, 0, 2 * q]], rtol=0, atol=1e-13)
    np.testing.assert_allclose(lattice_wavevectors_3d(cell, [0, -3, 0], [40.0, 13.0]), [[0, -3 * q, 0], [0, -q, 0]],
                               rtol=0, atol=1e-13)
    # along (1, 1, 0) at |k| = 4 pi sqrt 2: the vector (q, q, 0) itself
    np.testing.assert_allclose(lattice_wavevectors_3d(cell, (1, 1, 0), [q * np.sqrt(2)]), [[q, q, 0]], rtol=0,
                               atol=1e-13)


@pytest.mark.parametrize("direction, mag, offset", CASES)
def test_the_search_about_the_rounded_coordinates_finds_the_nearest_vector_of_an_oblique_cell(direction, mag, offset):
    v = np.array(direction)
    k = mag * v / np.linalg.norm(v)
    ints, want, margin = brute_nearest(OBLIQUE, k)
    rounded = np.round(OBLIQUE.T @ k / (2.0 * np.pi))
    assert tuple(ints - rounded) == offset and margin > 0.05   # the rounded coordinates are not the answer
    got = lattice_wavevectors_3d(OBLIQUE, direction, [mag])
    # the same lattice point: its coordinates are integers, so round-off of the inverse (1e-15 relative) is all
    np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-13 * mag)
    # several magnitudes at once: each row is its own nearest vector
    both = lattice_wavevectors_3d(OBLIQUE, direction, [mag, 2.0 * mag])
    np.testing.assert_allclose(both[0], want, rtol=0, atol=1e-13 * mag)
    np.testing.assert_allclose(both[1], brute_nearest(OBLIQUE, 2.0 * k)[1], rtol=0, atol=2e-13 * mag)


def test_a_magnitude_nearer_to_zero_is_refused_naming_it_and_the_shortest_reciprocal_vector():
    # a cell whose shortest reciprocal column (4.87100 1/mm) is not its shortest row (4.94143)
    cell = np.array([[0.9, 0.2, 0.0], [0.0, 1.3, 0.1], [0.1, 0.0, 0.7]])
    b = 2.0 * np.pi * np.linalg.inv(cell).T
    shortest = np.min(np.linalg.norm(b, axis=0))
    assert f"{shortest:.6g}" == "4.871" and f"{np.min(np.linalg.norm(b, axis=1)):.6g}" == "4.94143"
    assert np.all(np.linalg.norm(lattice_wavevectors_3d(cell, (1, 0, 0), [20.0]), axis=1) > 10)
    with pytest.raises(ValueError) as e:
        lattice_wavevectors_3d(cell, (1.0, 0.0, 0.0), [20.0, 1.25, 0.5])
    assert str(e.value) == ("|k| = 1.25 1/mm is nearer to k = 0 than to any other vector of the cell's reciprocal "
                            "lattice (shortest 4.871 1/mm)")


@pytest.mark.parametrize("direction, magnitudes", [
    ((1.0, 0.0), [20.0]), ((1.0, 0.0, 0.0, 0.0), [20.0]), ((np.nan, 0.0, 1.0), [20.0]), ((0.0, 0.0, 0.0), [20.0]),
    ((1.0, 0.0, 0.0), [[20.0]]), ((1.0, 0.0, 0.0), []), ((1.0, 0.0, 0.0), [20.0, np.inf]),
    ((1.0, 0.0, 0.0), [20.0, 0.0]), ((1.0, 0.0, 0.0), [-20.0])])
def test_a_direction_or_magnitude_that_is_not_one_is_refused_in_words(direction, magnitudes):
    with pytest.raises(ValueError) as e:
        lattice_wavevectors_3d(np.eye(3), direction, magnitudes)
    assert str(e.value) == (f"lattice_wavevectors_3d needs a finite nonzero direction [3] and positive finite |k|, "
                            f"got direction={direction!r}, magnitudes={magnitudes!r}")
