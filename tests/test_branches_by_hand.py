"""The branches followed by mode overlap (runtime/mechanics/branches.py) on modes built by hand.

Every expected value below is worked out by hand in the comment beside it: overlaps of two-component
complex modes under a diagonal mass, a pair of modes rotated by an angle (overlap ``cos^2``), plane-wave
weights of translations and rotations.  Tolerance: the values are sums of two to six products of
numbers of order 1, so a few ulps (``4 eps`` relative, ``4 eps`` absolute for a zero).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainmech.runtime.mechanics import branches

EPS = np.finfo(float).eps


def test_overlaps_conjugate_the_first_modes_and_weight_by_the_mass():
    """M = diag(2, 3); u = (1, i)/sqrt 5, v = (1, -i)/sqrt 5, w = (1/sqrt 2, 0) (each U^H M U = 1):
    u^H M v = (2 + (-i) 3 (-i)) / 5 = -1/5 -> 1/25; u^H M u = 1; w^H M v = w^H M u = 2/sqrt 10 -> 2/5."""
    mass = np.array([2.0, 3.0])
    u = np.array([1.0, 1j]) / math.sqrt(5.0)
    v = np.array([1.0, -1j]) / math.sqrt(5.0)
    w = np.array([1.0 / math.sqrt(2.0), 0.0])
    O = branches.overlaps(np.stack([u, w], axis=1), np.stack([v, u], axis=1), mass)
    assert O.shape == (2, 2)
    assert np.allclose(O, [[1 / 25, 1.0], [2 / 5, 2 / 5]], rtol=4 * EPS, atol=4 * EPS)


def _rotating_modes(theta):
    """Three wave vectors, identity mass: e1, e2 at the ends; in the middle (-sin, cos) first and (cos, sin)
    second, so the sorted order swaps there and each step has overlap cos^2 theta with its continuation."""
    s, c = math.sin(theta), math.cos(theta)
    ends = np.eye(2)
    middle = np.array([[-s, c], [c, s]])
    return np.stack([ends, middle, ends]), c * c


def test_follow_forward_and_backward_with_the_smallest_overlap():
    modes, c2 = _rotating_modes(0.3)
    t = branches.follow(modes, np.ones(2))            # start 0 by default
    # from e1 (branch 0) the best continuation at k_1 is column 1 (overlap c^2), then e1 again at k_2
    assert t.order.tolist() == [[0, 1], [1, 0], [0, 1]]
    assert np.allclose(t.min_overlap, [c2, c2], rtol=4 * EPS, atol=0)
    t = branches.follow(modes, np.ones(2), start=1)
    # branch 0 is (-sin, cos) at k_1: it continues as e2 both ways
    assert t.order.tolist() == [[1, 0], [0, 1], [1, 0]]
    assert np.allclose(t.min_overlap, [c2, c2], rtol=4 * EPS, atol=0)
    t = branches.follow(modes, np.ones(2), start=2)
    assert t.order.tolist() == [[0, 1], [1, 0], [0, 1]]
    assert np.allclose(t.min_overlap, [c2, c2], rtol=4 * EPS, atol=0)


def test_follow_on_one_wave_vector_and_the_smallest_overlap_per_branch():
    t = branches.follow(np.eye(2)[None], np.ones(2), start=0)
    assert t.order.tolist() == [[0, 1]]
    assert t.min_overlap.tolist() == [1.0, 1.0]
    # branch 0 keeps e1 exactly; branch 1 turns from e2 to (e2 + e3)/sqrt 2 (overlap 1/2), branch 2 to
    # (e3 - e2)/sqrt 2 (overlap 1/2): the smallest overlaps are per branch
    a = np.eye(3)
    b = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [0.0, 1.0, 1.0]]) / np.array([1.0, math.sqrt(2), math.sqrt(2)])
    t = branches.follow(np.stack([a, b]), np.ones(3), start=0)
    assert t.order.tolist() == [[0, 1, 2], [0, 1, 2]]
    assert np.allclose(t.min_overlap, [1.0, 0.5, 0.5], rtol=4 * EPS, atol=0)


def test_take_reorders_values_with_trailing_axes():
    order = np.array([[0, 1], [1, 0]])
    t = branches.Tracked(order=order, min_overlap=np.ones(2))
    values = np.arange(8.0).reshape(2, 2, 2)            # [m, nb, 2]
    got = t.take(values)
    assert got.tolist() == [[[0.0, 1.0], [2.0, 3.0]], [[6.0, 7.0], [4.0, 5.0]]]
    assert t.take([[1.0, 2.0], [3.0, 4.0]]).tolist() == [[1.0, 2.0], [4.0, 3.0]]


def test_follow_refuses_bad_shapes_and_starts():
    with pytest.raises(ValueError, match=r"^modes must be \[m, n_dofs, n_branches\], got shape \[2, 2\]$"):
        branches.follow(np.eye(2), np.ones(2))
    modes = np.stack([np.eye(2)] * 3)
    for bad in (-1, 3):
        with pytest.raises(ValueError, match=rf"^start must be a wave vector index in \[0, 3\), got {bad}$"):
            branches.follow(modes, np.ones(2), start=bad)


# 2-D degrees of freedom (u1, u2, theta) of two grains of mass 2 and 3 and rotational inertias 5, 7
KIND = np.array([0, 1, 2, 0, 1, 2])
MASS = np.array([2.0, 2.0, 5.0, 3.0, 3.0, 7.0])


def _modes():
    """Columns (each U^H M U = 1) and their plane-wave weights |sum_g m_g U_g|^2 / (2 + 3) by hand:
    x translation (1, 0, 0, 1, 0, 0)/sqrt 5 -> 25/25 = 1; y translation likewise -> 1; grain 1 alone
    along x (1/sqrt 2 on u1) -> (2/sqrt 2)^2 / 5 = 2/5; a rotation of grain 2 (1/sqrt 7) -> 0;
    x and y together ((1, 1, 0, 1, 1, 0)/sqrt 10) -> (25/10 + 25/10) / 5 = 1."""
    cols = np.zeros((6, 5))
    cols[[0, 3], 0] = 1 / math.sqrt(5)
    cols[[1, 4], 1] = 1 / math.sqrt(5)
    cols[0, 2] = 1 / math.sqrt(2)
    cols[5, 3] = 1 / math.sqrt(7)
    cols[[0, 1, 3, 4], 4] = 1 / math.sqrt(10)
    return cols, np.array([1.0, 1.0, 2 / 5, 0.0, 1.0])


def test_plane_wave_weight_counts_both_translations_over_the_grains_mass():
    cols, expected = _modes()
    w = branches.plane_wave_weight(cols, MASS, KIND)
    assert np.allclose(w, expected, rtol=4 * EPS, atol=4 * EPS)
    # leading axes broadcast: the same columns at two wave vectors, the second with a phase e^{i 0.7}
    w = branches.plane_wave_weight(np.stack([cols, np.exp(0.7j) * cols]), list(MASS.astype(int)), list(KIND))
    assert w.shape == (2, 5)
    assert np.allclose(w, [expected, expected], rtol=4 * EPS, atol=4 * EPS)


def test_acoustic_picks_the_largest_weights_at_the_first_positive_k_in_sorted_order():
    cols, _ = _modes()
    # weights at k_1: columns (grain alone 2/5, rotation 0, y 1, x 1, grain alone 2/5)
    at_k1 = cols[:, [2, 3, 1, 0, 2]]
    modes = np.stack([cols[:, [3, 2, 2, 2, 2]], at_k1, cols[:, [3, 3, 3, 3, 3]]])
    start, picked = branches.acoustic(modes, MASS, KIND, [0.0, 0.5, 1.0])
    assert start == 1
    assert picked.tolist() == [2, 3]
    start, picked = branches.acoustic(modes, MASS, KIND, [0.0, 0.5, 1.0], n_acoustic=3)
    assert picked.tolist() == [0, 2, 3]                 # the tie 2/5 at 0 and 4: the first one
    start, picked = branches.acoustic(modes, MASS, KIND, [0.0, 0.0, 1.0], n_acoustic=1)
    assert (start, picked.tolist()) == (2, [0])         # k_2: all rotations, weight 0: the first
    with pytest.raises(ValueError, match=r"^the line holds no wave vector with \|k\| > 0: no branch can be followed$"):
        branches.acoustic(modes, MASS, KIND, [0.0, 0.0, 0.0])


def test_acoustic_picks_the_first_of_tied_weights():
    """Four columns of weight 2/5 then four translations of weight 1: the largest n are the first n
    translations (columns 4, 5, 6 for n = 3), and one more reaches into the first of the 2/5 ones."""
    cols, _ = _modes()
    at_k1 = cols[:, [2, 2, 2, 2, 0, 1, 0, 1]]
    modes = np.stack([at_k1, at_k1])
    for n, expected in ((1, [4]), (2, [4, 5]), (3, [4, 5, 6]), (5, [0, 4, 5, 6, 7])):
        assert branches.acoustic(modes, MASS, KIND, [0.0, 1.0], n_acoustic=n)[1].tolist() == expected


def test_acoustic_branches_follow_from_the_first_positive_k_and_take_the_lowest_at_zero():
    cols, _ = _modes()
    x, y, rot = cols[:, 0], cols[:, 1], cols[:, 3]
    # k_0 = 0: (x, rot, y); k_1: (rot, y, x); k_2: (y, x, rot): the acoustic pair at k_1 is sorted 1 (y), 2 (x)
    modes = np.stack([np.stack([x, rot, y], axis=1), np.stack([rot, y, x], axis=1), np.stack([y, x, rot], axis=1)])
    omega = np.array([[0.0, 0.5, 5.0], [1.0, 2.0, 6.0], [3.0, 4.0, 7.0]])       # sorted per wave vector
    followed, overlap = branches.acoustic_branches(omega, modes, MASS, KIND, [0.0, 1.0, 2.0])
    # y: (k_1) 2.0, (k_2) 3.0; x: 6.0, 4.0; at k = 0 the two lowest there: 0.0, 0.5
    assert followed.tolist() == [[0.0, 0.5], [2.0, 6.0], [3.0, 4.0]]
    assert overlap.tolist() == [1.0, 1.0]
    # one branch: the tie of y and x (weight 1 each) goes to the first, y
    followed, overlap = branches.acoustic_branches(omega, modes, MASS, KIND, [0.0, 1.0, 2.0], n_acoustic=1)
    assert followed.tolist() == [[0.0], [2.0], [3.0]]
    assert overlap.tolist() == [1.0]
    # no k = 0 sampled: nothing replaced
    followed, _ = branches.acoustic_branches(omega[1:], modes[1:], MASS, KIND, [1.0, 2.0])
    assert followed.tolist() == [[2.0, 6.0], [3.0, 4.0]]


def test_model_pair_picks_the_three_displacement_branches_of_a_sphere_continuum():
    """Six branches over (u1, u2, u3, phi'1, phi'2, phi'3): at every k the modes are unit vectors, the displacement
    ones in the columns 1, 3, 4 of the ascending order (hand-placed), the rotations in 0, 2, 5; with n_acoustic = 3
    the triple is omega[:, [1, 3, 4]], and at k = 0 the three lowest."""
    k = np.array([0.0, 0.1, 0.2])
    omega = np.array([[0.0, 0.0, 0.0, 5.0, 5.0, 5.0], [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [1.5, 2.5, 3.5, 4.5, 5.5, 6.5]])
    modes = np.zeros((3, 6, 6))
    for col, row in zip((1, 3, 4, 0, 2, 5), range(6)):     # displacement rows 0, 1, 2 to columns 1, 3, 4
        modes[1:, row, col] = 1.0
    modes[0] = np.eye(6)
    triple = branches.model_pair(omega, modes, k, n_acoustic=3)
    np.testing.assert_array_equal(triple[1:], omega[1:, [1, 3, 4]])
    np.testing.assert_array_equal(triple[0], [0.0, 0.0, 0.0])
    assert branches.model_pair(omega, modes, k).shape == (3, 2)      # the disks' pair by default
