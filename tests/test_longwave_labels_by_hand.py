"""The 3-D labels of the acoustic branches (runtime/mechanics/longwave_labels.py) on arrays written out by hand: the
labelling rule row by row, its refusals' words and bounds, the longitudinal shares of a Christoffel matrix whose
eigenvectors are the axes, and the labelled record of a stand-in for the long waves."""

import numpy as np
import pytest

from grainmech.runtime.mechanics.longwave_labels import (BRANCHES, LABELLING, label_branches, labelled_coefficients,
                                                         longitudinal_shares)


def test_each_row_takes_its_own_longitudinal_branch_and_averages_the_other_two():
    # three rows with L at index 2, 0 and 1: T is the mean of the other two of the same row
    c = [[1.0, 2.0, 10.0], [9.0, 3.0, 4.0], [5.0, 8.0, 6.0]]
    d = [[-1.0, -3.0, -7.0], [-2.0, -4.0, -8.0], [-6.0, -9.0, -10.0]]
    share = [[0.1, 0.2, 0.7], [0.8, 0.1, 0.1], [0.3, 0.6, 0.1]]
    out = label_branches(c, d, share)
    assert BRANCHES == ("T", "L")
    # by hand: T = (1 + 2) / 2, (3 + 4) / 2, (5 + 6) / 2; L = 10, 9, 8 (exact in binary)
    assert out["c"].tolist() == [[1.5, 10.0], [3.5, 9.0], [5.5, 8.0]]
    assert out["d"].tolist() == [[-2.0, -7.0], [-6.0, -2.0], [-8.0, -9.0]]
    assert out["longitudinal_branch"].tolist() == [2, 0, 1]
    assert out["longitudinal_share"].tolist() == [0.7, 0.8, 0.6]
    assert out["transverse_split_c"].tolist() == [1.0, 1.0, 1.0]
    assert set(out) == {"c", "d", "longitudinal_branch", "longitudinal_share", "transverse_split_c"}
    assert out["c"].shape == (3, 2) and out["d"].shape == (3, 2)


def test_the_split_is_the_absolute_difference_and_integers_are_read_as_floats():
    # the pair (0, 2) of row 0 in decreasing c: |3 - 7| = 4, not -4
    out = label_branches([[7, 1, 3]], [[1, 2, 4]], [[0, 1, 0]])
    assert out["transverse_split_c"].tolist() == [4.0] and out["c"].tolist() == [[5.0, 1.0]]
    assert out["d"].tolist() == [[2.5, 2.0]] and out["c"].dtype == float
    # integer inputs give float records throughout (the split and the share are not integers)
    assert out["transverse_split_c"].dtype == float and out["longitudinal_share"].dtype == float
    # one row given as a flat [3]: read as [1, 3]
    flat = label_branches([1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    assert flat["c"].tolist() == [[1.5, 3.0]]


def test_shares_at_the_round_off_allowance_are_accepted_and_beyond_it_refused():
    c = [[1.0, 2.0, 3.0]]
    ok = label_branches(c, c, [[-1e-12, 1 + 1e-12, 0.0]])       # exactly at the 1e-12 allowance on both sides
    assert ok["longitudinal_branch"].tolist() == [1]
    for bad in ([[-1e-11, 0.5, 0.5]], [[0.0, 1 + 1e-11, 0.0]], [[np.nan, 0.5, 0.5]], [[np.inf, 0.0, 0.0]]):
        with pytest.raises(ValueError, match=r"^longitudinal shares must be finite numbers in \[0, 1\]$"):
            label_branches(c, c, bad)


def test_the_shape_refusal_names_the_three_shapes():
    msg = r"^label_branches needs c, d, share of one shape \[m, 3\], got \[1, 3\], \[1, 2\], \[1, 3\]$"
    with pytest.raises(ValueError, match=msg):
        label_branches([[1.0, 2.0, 3.0]], [[1.0, 2.0]], [[0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match=r"got \[1, 4\], \[1, 4\], \[1, 4\]"):
        label_branches([[1.0] * 4], [[1.0] * 4], [[0.25] * 4])
    with pytest.raises(ValueError, match=r"got \[2, 3\], \[2, 3\], \[1, 3\]"):
        label_branches([[1.0, 2.0, 3.0]] * 2, [[1.0, 2.0, 3.0]] * 2, [[0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match=r"got \[1, 2, 3\], \[1, 2, 3\], \[1, 2, 3\]"):
        x = np.zeros((1, 2, 3))
        label_branches(x, x, x)


class _LongWaves:
    """A stand-in for LongWave of spheres: H_2 the constant matrix diag(1, 2, 3) plus an antisymmetric part (which
    the Hermitian part drops), coefficients fixed by hand; records the directions it is asked at."""
    dim = 3

    def __init__(self):
        S = np.array([[0.0, 0.5, -0.25], [-0.5, 0.0, 0.75], [0.25, -0.75, 0.0]])
        self.H2 = {(0, 0, 0): np.diag([1.0, 2.0, 3.0]) + S}
        self.asked = None

    def coefficients(self, n):
        self.asked = np.array(n)
        m = len(n)
        return np.tile([1.0, 2.0, 3.0], (m, 1)), np.tile([-1.0, -2.0, -4.0], (m, 1))


def test_longitudinal_shares_are_the_squared_components_along_the_eigenvectors():
    # the eigenvectors of diag(1, 2, 3) are the axes in ascending order: |n . e_i|^2 = n_i^2
    lw = _LongWaves()
    n = np.array([[1.0, 2.0, 2.0], [0.0, 0.0, 5.0]])          # lengths 3 and 5: made unit first
    share = longitudinal_shares(lw, n)
    # 1e-14: eigh's eigenvectors of a diagonal matrix, a few ulps from the axes
    np.testing.assert_allclose(share, [[1 / 9, 4 / 9, 4 / 9], [0.0, 0.0, 1.0]], rtol=0, atol=1e-14)
    assert share.shape == (2, 3)


def test_labelled_coefficients_label_the_sorted_branches_by_their_shares():
    lw = _LongWaves()
    out = labelled_coefficients(lw, [[0.0, 3.0, 4.0]])        # shares (0, 9/25, 16/25): L is branch 2
    np.testing.assert_allclose(lw.asked, [[0.0, 0.6, 0.8]], rtol=0, atol=1e-15)   # unit before coefficients
    assert out["longitudinal_branch"].tolist() == [2]
    assert out["c"].tolist() == [[1.5, 3.0]] and out["d"].tolist() == [[-1.5, -4.0]]
    assert out["c_sorted"].tolist() == [[1.0, 2.0, 3.0]] and out["d_sorted"].tolist() == [[-1.0, -2.0, -4.0]]
    # 1e-14: as above
    np.testing.assert_allclose(out["shares"], [[0.0, 0.36, 0.64]], rtol=0, atol=1e-14)
    assert set(out) == {"c", "d", "longitudinal_branch", "longitudinal_share", "transverse_split_c", "c_sorted",
                        "d_sorted", "shares"}
    assert LABELLING.startswith("L: the branch whose Christoffel eigenvector is most nearly along the direction")


def test_labelled_coefficients_refuse_disks_with_the_reason():
    lw = _LongWaves()
    lw.dim = 2
    with pytest.raises(ValueError, match=r"^labelled_coefficients labels the three acoustic branches of spheres; "
                                         r"disks have two \(branch 1 and 2 by ascending c\)$"):
        labelled_coefficients(lw, [[1.0, 0.0, 0.0]])
    assert lw.asked is None
