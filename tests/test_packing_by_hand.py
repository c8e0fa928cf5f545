"""``runtime/packing/`` by hand: sizes, the soft-grain forces and stiffness, the preconditioner, the minimisers.

Each check is on a handful of grains placed by hand, against values written out here: the counts of a size
distribution by largest remainder, the overlaps, forces, energy and virial of three or four contacts (one across
the periodic boundary), the contact stiffness ``k (n n - (delta / r)(I - n n))`` of one pair, the neighbour list's
rebuild rule at its thresholds, the stopping rules of the minimisers on states that already satisfy them.  The
packings themselves are checked in test_packing.py and test_packing_3d.py (brute-force force balance).

Tolerances: positions are of order 10 mm with round-off 2e-15; the forces and energies below are sums of at most
four products of such numbers, so 1e-12 (relative or absolute, on values of order 0.01-1) bounds their round-off by
two orders of magnitude.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainmech.runtime.packing import Soft, kernels
from grainmech.runtime.packing.precondition import SHIFT, box_preconditioner
from grainmech.runtime.packing.sizes import (TRIDISPERSE_FRACTIONS, TRIDISPERSE_RADII, check_distribution,
                                             size_counts, tridisperse_counts)
from grainmech.runtime.packing.soft import NEWTON_SHIFT, SKIN, dot_product, list_cutoff, soft_state

#: round-off bound of the sums of a few products of numbers of order 1-10 (module docstring)
TOL = 1e-12


# ---------------------------------------------------------------------------------------------- sizes
@pytest.mark.parametrize("n, fractions, expected", [
    # 4 * (0.3, 0.6, 0.1) = 1.2, 2.4, 0.4: floors 1, 2, 0, one left for the largest remainder; 0.4 and 0.4 tie
    # (0.1 * 4 is 0.39999999999999997 in doubles against 2.4 - 2 = 0.3999999999999999: rounded to 9 digits they
    # are equal) and the earlier class takes it
    (4, (0.3, 0.6, 0.1), [1, 3, 0]),
    (4, (0.6, 0.1, 0.3), [3, 0, 1]),  # 2.4, 0.4, 1.2: the tie 0.4 / 0.4 to the first class
    (8, (0.1, 0.7, 0.2), [1, 6, 1]),  # 0.8, 5.6, 1.6: remainders 0.8, 0.6, 0.6; two left: class 0, then 1 by the tie
    (3, (0.5, 0.5), [2, 1]),          # 1.5, 1.5: the tie to the earlier class
    (100, (0.29, 0.71), [29, 71]),    # 0.29 * 100 = 28.999999999999996 counts as 29
    (5, (0.2, 0.2, 0.2, 0.2, 0.2), [1, 1, 1, 1, 1]),  # exact: nothing left over
    (7, (1.0,), [7]),
])
def test_size_counts_by_largest_remainder(n, fractions, expected):
    c = size_counts(n, fractions)
    assert c.tolist() == expected and int(c.sum()) == n


def test_tridisperse_counts_are_section_4_2_s():
    # 50 * (0.52, 0.26, 0.22) = 26, 13, 11 exactly; 10 -> 5.2, 2.6, 2.2: floors 5, 2, 2, the one left to 2.6
    assert tridisperse_counts(50).tolist() == [26, 13, 11]
    assert tridisperse_counts(10).tolist() == [5, 3, 2]
    assert TRIDISPERSE_RADII == (0.019, 0.022, 0.028) and TRIDISPERSE_FRACTIONS == (0.52, 0.26, 0.22)


def test_check_distribution_returns_floats_and_names_each_fault():
    r, f = check_distribution([1, 2], np.array([0.25, 0.75]))
    assert r == (1.0, 2.0) and f == (0.25, 0.75)
    assert all(type(v) is float for v in (*r, *f))
    # a sum within 1e-9 of 1 is accepted (the fractions are as given, not renormalised)
    assert check_distribution((0.1, 0.2), (0.5, 0.5 + 0.9e-9))[1] == (0.5, 0.5 + 0.9e-9)
    cases = [
        ((1.0, "x"), (0.5, 0.5), "radii and fractions must be sequences of numbers, got (1.0, 'x') and (0.5, 0.5)"),
        (None, (1.0,), "radii and fractions must be sequences of numbers, got None and (1.0,)"),
        ((1.0, 2.0), (0.5, None), "radii and fractions must be sequences of numbers, got (1.0, 2.0) and (0.5, None)"),
        ((True, 2.0), (0.5, 0.5), "radii and fractions must be numbers, not booleans"),
        ((1.0, 2.0), (0.5, True), "radii and fractions must be numbers, not booleans"),
        ((), (), "radii and fractions must be non-empty and of one length, got 0 and 0"),
        ((1.0, 2.0), (1.0,), "radii and fractions must be non-empty and of one length, got 2 and 1"),
        ((1.0, 0.0), (0.5, 0.5), "radii must be positive finite lengths (mm), got (1.0, 0.0)"),
        ((1.0, -2.0), (0.5, 0.5), "radii must be positive finite lengths (mm), got (1.0, -2.0)"),
        ((1.0, math.inf), (0.5, 0.5), "radii must be positive finite lengths (mm), got (1.0, inf)"),
        ((math.nan, 1.0), (0.5, 0.5), "radii must be positive finite lengths (mm), got (nan, 1.0)"),
        ((1.0, 1.0), (0.5, 0.5), "radii must be distinct, got (1.0, 1.0)"),
        ((1.0, 2.0), (1.0, 0.0), "fractions must be positive finite numbers, got (1.0, 0.0)"),
        ((1.0, 2.0), (1.5, -0.5), "fractions must be positive finite numbers, got (1.5, -0.5)"),
        ((1.0, 2.0), (math.nan, 0.5), "fractions must be positive finite numbers, got (nan, 0.5)"),
        ((1.0, 2.0), (0.5, math.inf), "fractions must be positive finite numbers, got (0.5, inf)"),
        ((1.0, 2.0), (0.5, 0.6), "fractions must sum to 1, got (0.5, 0.6) (sum 1.1)"),
        ((1.0, 2.0), (0.25, 0.5), "fractions must sum to 1, got (0.25, 0.5) (sum 0.75)"),
    ]
    for radii, fractions, words in cases:
        with pytest.raises(ValueError) as err:
            check_distribution(radii, fractions)
        assert str(err.value) == words
    with pytest.raises(ValueError, match=r"^fractions must sum to 1, got \(0\.5, 0\.499999998"):
        check_distribution((1.0, 2.0), (0.5, 0.5 - 2e-9))  # 2e-9 off: beyond the 1e-9 allowed


# ----------------------------------------------------------------------------------- soft grains
#: five disks in a periodic box of side 10 mm placed by hand (module docstring of the test below)
L5 = 10.0
R5 = np.array([1.0, 0.5, 0.8, 0.5, 0.5])
X5 = np.array([[0.5, 2.0], [1.7, 2.0], [0.5, 3.6], [2.8, 2.0], [9.3, 2.0]])


def test_dot_product_and_the_list_cut_off():
    assert dot_product(np.array([1.0, 2.0, -3.0]), np.array([4.0, 0.5, 2.0])) == 4.0 + 1.0 - 6.0
    assert isinstance(dot_product(np.array([1.0]), np.array([2.0])), float)
    # 2 R_max + SKIN R_min
    assert list_cutoff(R5) == pytest.approx(2.0 * 1.0 + SKIN * 0.5, rel=1e-15)
    assert SKIN == 0.3 and NEWTON_SHIFT == 1e-8


def assert_five_disks_state_and_list(sys, st):
    """The five disks' residual and overlaps (docstring of the test below) and their neighbour list: the four pairs
    within sigma + skin, ordered by (i, j), with the image of j nearest to i."""
    assert st.residual == pytest.approx(0.3 / (0.8 / 3), rel=TOL)
    assert st.overlap == pytest.approx((0.2 + 0.2 / 1.8 + 0.2) / 3, rel=TOL)
    assert st.overlap_max == pytest.approx(0.2, rel=TOL)
    assert sys.i.tolist() == [0, 0, 0, 1] and sys.j.tolist() == [1, 2, 4, 3]
    assert sys.sig.tolist() == [1.5, 1.8, 1.5, 1.0]
    assert sys.shift.tolist() == [[0.0, 0.0], [0.0, 0.0], [-10.0, 0.0], [0.0, 0.0]]


def test_forces_energy_and_virial_of_five_disks_by_hand():
    """Pairs by hand (d = x_j - x_i at the nearest image, sigma = R_i + R_j, delta = sigma - r):

    (0, 1): d = (1.2, 0),    r = 1.2, sigma = 1.5, delta = 0.3
    (0, 2): d = (0, 1.6),    r = 1.6, sigma = 1.8, delta = 0.2
    (0, 4): d = (-1.2, 0),   r = 1.2, sigma = 1.5, delta = 0.3  (8.8 - 10: across the boundary)
    (1, 3): d = (1.1, 0),    r = 1.1, sigma = 1.0: apart, but within the skin (1.1 < 1.0 + 0.3 * 0.5)
    the others are farther than sigma + skin.

    F_j = sum delta n (n from i to j), F_i the opposite: F_0 = (-0.3 + 0.3, -0.2), F_1 = (0.3, 0),
    F_2 = (0, 0.2), F_3 = 0, F_4 = (-0.3, 0); energy sum delta^2 / 2 = 0.11; virial sum delta r = 1.04;
    residual max |F| / mean delta = 0.3 / (0.8 / 3); overlaps delta / sigma = 0.2, 1/9, 0.2."""
    sys = Soft(R5, L5)
    F_hand = np.array([[0.0, -0.2], [0.3, 0.0], [0.0, 0.2], [0.0, 0.0], [-0.3, 0.0]])
    F, delta, sig, virial = sys.forces(X5)
    assert np.max(np.abs(F - F_hand)) < TOL
    assert np.allclose(delta, [0.3, 0.2, 0.3], rtol=0, atol=TOL) and sig.tolist() == [1.5, 1.8, 1.5]
    assert virial == pytest.approx(0.36 + 0.32 + 0.36, rel=TOL)
    F2, st, virial2 = sys.evaluate(X5)
    assert np.array_equal(F2, F) and virial2 == virial
    assert st.energy == pytest.approx(0.5 * (0.09 + 0.04 + 0.09), rel=TOL)
    assert_five_disks_state_and_list(sys, st)
    assert sys.rebuilds == 1 and sys.evals == 2
    # the touching pairs with their geometry
    i, j, d, r, dl, sg = sys.pairs(X5)
    assert i.tolist() == [0, 0, 0] and j.tolist() == [1, 2, 4]
    assert np.max(np.abs(d - [[1.2, 0.0], [0.0, 1.6], [-1.2, 0.0]])) < TOL
    assert np.max(np.abs(r - [1.2, 1.6, 1.2])) < TOL and np.max(np.abs(dl - [0.3, 0.2, 0.3])) < TOL
    assert sg.tolist() == [1.5, 1.8, 1.5]
    # the distance is numpy's hypot in 2-D, bit for bit (the disk packings' arithmetic, docs/packing.md)
    assert np.array_equal(r, np.hypot(d[:, 0], d[:, 1]))


def test_forces_in_a_box_scaled_by_e_to_the_lambda():
    # centres e^lam xt: every distance times e = exp(0.05) = 1.0512711; the pair (1, 3) is then 1.156 apart,
    # beyond sigma + skin = 1.15, so a list built at this lam drops it
    lam = 0.05
    e = math.exp(lam)
    sys = Soft(R5, L5)
    F, st, virial = sys.evaluate(X5, lam)
    dl = np.array([1.5 - 1.2 * e, 1.8 - 1.6 * e, 1.5 - 1.2 * e])
    F_hand = np.array([[0.0, -dl[1]], [dl[0], 0.0], [0.0, dl[1]], [0.0, 0.0], [-dl[2], 0.0]])
    assert np.max(np.abs(F - F_hand)) < TOL
    assert st.energy == pytest.approx(0.5 * np.sum(dl**2), rel=TOL)
    assert virial == pytest.approx(dl[0] * 1.2 * e + dl[1] * 1.6 * e + dl[2] * 1.2 * e, rel=TOL)
    assert sys.i.tolist() == [0, 0, 0] and sys.j.tolist() == [1, 2, 4]
    i, j, d, r, delta, sig = sys.pairs(X5, lam)
    assert np.max(np.abs(d - e * np.array([[1.2, 0.0], [0.0, 1.6], [-1.2, 0.0]]))) < TOL


def test_centres_outside_the_box_and_a_coordinate_that_wraps_to_the_side():
    # the same five disks moved by whole periods, and one coordinate at -1e-17, which np.mod maps to 10.0
    # itself (the tree accepts only [0, L)): the same forces
    X = X5 + np.array([[10.0, -20.0], [0.0, 0.0], [-10.0, 10.0], [30.0, 0.0], [0.0, 0.0]])
    X[4, 1] = -1e-17  # 2.0 -> about 0: grain 4 moves away from the others, touching nothing
    sys = Soft(R5, L5)
    F, delta, sig, _ = sys.forces(X)
    F_hand = np.array([[0.3, -0.2], [0.3, 0.0], [0.0, 0.2], [0.0, 0.0], [0.0, 0.0]])
    F_hand[0, 0] = -0.3
    assert np.max(np.abs(F - F_hand)) < TOL and np.allclose(delta, [0.3, 0.2], rtol=0, atol=TOL)


def test_spheres_forces_stiffness_and_distance():
    """Two spheres R = 1 in a cube of side 10: d = (1.2, 0.9, 0.8), r = 1.7, delta = 0.3, n = d / 1.7;
    a third sphere apart.  F_1 = 0.3 n = -F_0; energy 0.045; virial 0.51; the contact block
    k (n n - t (I - n n)) with t = delta / r."""
    R = np.array([1.0, 1.0, 1.0])
    x = np.array([[2.0, 2.0, 2.0], [3.2, 2.9, 2.8], [7.0, 7.0, 7.0]])
    sys = Soft(R, 10.0, dim=3)
    n = np.array([1.2, 0.9, 0.8]) / 1.7
    F, st, virial = sys.evaluate(x)
    assert np.max(np.abs(F - np.array([-0.3 * n, 0.3 * n, np.zeros(3)]))) < TOL
    assert st.energy == pytest.approx(0.045, rel=TOL) and virial == pytest.approx(0.51, rel=TOL)
    assert st.overlap == pytest.approx(0.15, rel=TOL) and st.residual == pytest.approx(1.0, rel=TOL)
    i, j, d, r, delta, sig = sys.pairs(x)
    assert np.array_equal(r, np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]))
    t = 0.3 / 1.7
    K = np.outer(n, n) - t * (np.eye(3) - np.outer(n, n))
    H = sys.hessian(x, shift=0.0).toarray()
    ref = np.zeros((9, 9))
    ref[0:3, 0:3] = ref[3:6, 3:6] = K
    ref[0:3, 3:6] = ref[3:6, 0:3] = -K
    assert np.max(np.abs(H - ref)) < TOL
    HG = sys.hessian(x, gauss_newton=True, shift=0.25).toarray()
    ref = np.zeros((9, 9))
    ref[0:3, 0:3] = ref[3:6, 3:6] = np.outer(n, n)
    ref[0:3, 3:6] = ref[3:6, 0:3] = -np.outer(n, n)
    assert np.max(np.abs(HG - ref - 0.25 * np.eye(9))) < TOL


def _two_disks():
    # R = 1 at (2, 2) and (2.96, 3.28): d = (0.96, 1.28) = 1.6 (0.6, 0.8), delta = 0.4, t = delta / r = 0.25
    return Soft(np.array([1.0, 1.0]), 10.0), np.array([[2.0, 2.0], [2.96, 3.28]])


def test_stiffness_of_one_contact_by_hand():
    # n n = [[.36, .48], [.48, .64]], I - n n = [[.64, -.48], [-.48, .36]]:
    # K = n n - 0.25 (I - n n) = [[0.2, 0.6], [0.6, 0.55]]; H = [[K, -K], [-K, K]] + shift I
    sys, x = _two_disks()
    K = np.array([[0.2, 0.6], [0.6, 0.55]])
    H = sys.hessian(x).toarray()
    assert np.max(np.abs(H - (np.block([[K, -K], [-K, K]]) + NEWTON_SHIFT * np.eye(4)))) < TOL
    G = np.array([[0.36, 0.48], [0.48, 0.64]])
    HG = sys.hessian(x, gauss_newton=True, shift=0.5).toarray()
    assert np.max(np.abs(HG - (np.block([[G, -G], [-G, G]]) + 0.5 * np.eye(4)))) < TOL


def test_stiffness_in_a_scaled_box_is_the_derivative_of_the_forces():
    # d^2 U / dxt dxt with x = e^lam xt: e^(2 lam) times the block at the scaled geometry (r = 1.6 e, the same n,
    # t = (2 - 1.6 e) / (1.6 e)), every entry, the off-diagonal ones too; checked against central differences of
    # the gradient dU/dxt = -e F (F the force in real units)
    sys, x = _two_disks()
    lam = 0.1
    e = math.exp(lam)
    t = (2.0 - 1.6 * e) / (1.6 * e)
    nn = np.array([[0.36, 0.48], [0.48, 0.64]])
    K = e * e * (nn - t * (np.eye(2) - nn))
    H = sys.hessian(x, lam, shift=0.0).toarray()
    assert np.max(np.abs(H - np.block([[K, -K], [-K, K]]))) < TOL
    h = 1e-6  # central differences: error ~ h^2 |U'''| ~ 1e-12 plus round-off 1e-16 / h ~ 1e-10
    num = np.empty((4, 4))
    for k in range(4):
        dx = np.zeros(4)
        dx[k] = h
        Fp = sys.forces(x + dx.reshape(2, 2), lam)[0].ravel()
        Fm = sys.forces(x - dx.reshape(2, 2), lam)[0].ravel()
        num[:, k] = -e * (Fp - Fm) / (2 * h)
    assert np.max(np.abs(H - num)) < 1e-8


def test_preconditioner_solves_the_shifted_gauss_newton_stiffness():
    # apply(v) = (K_GN + shift I)^-1 v with K_GN of the one contact above, solved densely here
    sys, x = _two_disks()
    G = np.array([[0.36, 0.48], [0.48, 0.64]])
    v = np.array([1.0, -2.0, 0.5, 3.0])
    for shift in (SHIFT, 0.5):
        apply = box_preconditioner(sys, shift) if shift != SHIFT else box_preconditioner(sys)
        A = np.block([[G, -G], [-G, G]]) + shift * np.eye(4)
        # condition number <= (2 + shift) / shift = 2001: a relative error below 2001 * 1e-15
        ref = np.linalg.solve(A, v)
        assert np.max(np.abs(apply(x.ravel())(v) - ref)) < 1e-11 * np.max(np.abs(ref))
    assert SHIFT == 1e-3


def test_dimension_and_box_size_refused_by_name():
    with pytest.raises(ValueError, match=r"^dim must be 2 or 3, got 4$"):
        Soft(np.array([1.0]), 10.0, dim=4)
    # the list's cut-off 2 R_max + 0.3 R_min = 2.3 must be below half the side: 4.6 / 2 = 2.3 is refused
    sys = Soft(np.array([1.0, 1.0]), 4.6)
    with pytest.raises(ValueError) as err:
        sys.forces(np.array([[1.0, 1.0], [3.0, 1.0]]))
    assert str(err.value) == "the cell (side 4.6 mm) is too small for grains of radius 1.0 mm; use more grains"
    Soft(np.array([1.0, 1.0]), 4.61).forces(np.array([[1.0, 1.0], [3.0, 1.0]]))
    # at lam the side is L0 e^lam and the cut-off in the reference box 2.3 / e^lam: a box of 5 shrunk to 4.5
    with pytest.raises(ValueError, match=r"^the cell \(side 4\.5 mm\) is too small"):
        Soft(np.array([1.0, 1.0]), 5.0).forces(np.array([[1.0, 1.0], [3.0, 1.0]]), math.log(4.5 / 5.0))
    Soft(np.array([1.0, 1.0]), 5.0).forces(np.array([[1.0, 1.0], [3.0, 1.0]]), math.log(4.7 / 5.0))


def test_no_contact_state_is_zero():
    sys = Soft(np.array([1.0, 1.0]), 10.0)
    F, st, virial = sys.evaluate(np.array([[2.0, 2.0], [5.0, 2.0]]))
    assert not F.any() and virial == 0.0
    assert (st.energy, st.residual, st.overlap, st.overlap_max) == (0.0, 0.0, 0.0, 0.0)
    st = soft_state(F, np.empty(0), np.empty(0))
    assert (st.energy, st.residual, st.overlap, st.overlap_max) == (0.0, 0.0, 0.0, 0.0) and st.F is F
    # one contact: energy delta^2 / 2, residual max |F| / mean delta, overlaps delta / sigma
    F = np.array([[0.3, 0.4], [0.0, -0.1]])
    st = soft_state(F, np.array([0.2, 0.4]), np.array([2.0, 1.0]))
    assert st.energy == pytest.approx(0.1, rel=TOL) and st.residual == pytest.approx(0.5 / 0.3, rel=TOL)
    assert st.overlap == pytest.approx(0.25, rel=TOL) and st.overlap_max == pytest.approx(0.4, rel=TOL)


def _rebuilt(dim, move, lam=0.0):
    """Rebuilds of the list of two far grains (R = 1, box 10) after one grain moves by ``move`` at ``lam``."""
    x = np.full((2, dim), 2.0)
    x[1, 0] = 7.0
    sys = Soft(np.ones(2), 10.0, dim=dim)
    sys.forces(x)
    assert sys.rebuilds == 1
    y = x.copy()
    y[0] += move
    sys.forces(y, lam)
    return sys.rebuilds - 1


def test_neighbour_list_rebuilt_when_a_pair_may_have_closed_the_skin():
    # skin 0.3 (R_min = 1).  2-D: two grains approach by at most 2 sqrt(2) max |dx_k|: rebuilt from
    # max |dx_k| = 0.3 / (2 sqrt 2) = 0.10607 on
    assert _rebuilt(2, [0.106, 0.0]) == 0 and _rebuilt(2, [0.0, -0.1061]) == 1
    assert _rebuilt(2, [0.1, 0.1]) == 0  # the largest component counts (the norm would be 0.1414)
    # 3-D: twice the largest displacement's norm: 2 |(0.086,) * 3| = 0.2979 < 0.3 <= 2 |(0.087,) * 3| = 0.3014
    assert _rebuilt(3, [0.086, 0.086, 0.086]) == 0 and _rebuilt(3, [0.087, -0.087, 0.087]) == 1
    # the box shrinks by s = e^lam: rebuilt once (s - 1) sigma_max + s skin <= 0, s <= 2 / 2.3, lam <= -0.13976
    assert _rebuilt(2, [0.0, 0.0], -0.139) == 0 and _rebuilt(2, [0.0, 0.0], -0.1400) == 1
    assert _rebuilt(3, [0.0, 0.0, 0.0], -0.139) == 0 and _rebuilt(3, [0.0, 0.0, 0.0], -0.1400) == 1
    # a growing box: the skin and the moves both scale by s, so the bound on the move stays 0.10607
    assert _rebuilt(2, [0.0, 0.0], 0.5) == 0
    assert _rebuilt(2, [0.106, 0.0], 0.5) == 0 and _rebuilt(2, [0.107, 0.0], 0.5) == 1
    assert _rebuilt(3, [0.086, 0.086, 0.086], 0.5) == 0 and _rebuilt(3, [0.087, 0.087, 0.087], 0.5) == 1


def test_a_contact_made_after_a_rebuild_is_seen():
    # two disks 3.0 apart, outside the list (cut-off 2.3), moved to 1.5 apart: the list is rebuilt and the
    # overlap 0.5 gives the force 0.5 along x on each
    sys = Soft(np.ones(2), 10.0)
    x = np.array([[2.0, 2.0], [5.0, 2.0]])
    assert not sys.forces(x)[0].any() and sys.i.size == 0
    F = sys.forces(x + np.array([[1.5, 0.0], [0.0, 0.0]]))[0]
    assert np.max(np.abs(F - [[-0.5, 0.0], [0.5, 0.0]])) < TOL and sys.rebuilds == 2


# ------------------------------------------------------------------------------------------ minimisers
def _chain(dx=0.0):
    """Three disks R = 1 on a line of a box of side 5.7, spacing 1.9 = 5.7 / 3 (overlap 0.1 each), the middle one
    moved by ``dx`` along the line: the forces stay along x, so the disks stay on the line (the chain buckles
    only if displaced across it), and the balanced state is the equal spacing."""
    sys = Soft(np.ones(3), 5.7)
    return sys, np.array([[0.5, 2.0], [2.4 + dx, 2.0], [4.3, 2.0]])


def _gaps(x, L):
    g = np.diff(np.concatenate([x[:, 0], [x[0, 0] + L]]))
    return g


def test_memory_keeps_the_newest_pairs_of_positive_curvature():
    from grainmech.runtime.packing.relax import Pairs

    mem = Pairs(2, 2)
    g = np.array([1.0, 0.0])
    # no pair yet: p = -g / 4 (1 / (z k) with k = 1), g . p = -|g|^2 / 4
    p, gp = mem.direction(np.array([2.0, -4.0]), None)
    assert p.tolist() == [-0.5, 1.0] and gp == -5.0
    p, gp = mem.direction(np.array([2.0, -4.0]), lambda q: 3.0 * q)
    assert p.tolist() == [-6.0, 12.0] and gp == -60.0
    mem.push(0.5, np.array([2.0, 0.0]), np.array([3.0, 0.0]), g)  # s = (1, 0), z = (2, 0), z.s = 2
    mem.push(1.0, np.array([0.0, 1.0]), np.array([1.0, 1.0]), g)  # s = (0, 1), z = (0, 1), z.s = 1
    mem.push(1.0, np.array([1.0, 0.0]), np.array([1.0, 5.0]), g)  # z = (0, 5) orthogonal to s: z.s = 0, dropped
    mem.push(1.0, np.array([1.0, 0.0]), np.array([0.5, 0.0]), g)  # z.s = -0.5: dropped
    assert [s.tolist() for s in mem.S] == [[1.0, 0.0], [0.0, 1.0]] and mem.ZS == [2.0, 1.0]
    mem.push(1.0, np.array([1.0, 1.0]), np.array([2.0, 2.0]), g)  # z = (1, 2), z.s = 3: the oldest pair goes
    assert [s.tolist() for s in mem.S] == [[0.0, 1.0], [1.0, 1.0]] and [z.tolist() for z in mem.Y] == [[0.0, 1.0],
                                                                                                       [1.0, 2.0]]
    assert mem.ZS == [1.0, 3.0] and mem.absmax(np.array([0.5, -3.0])) == 3.0
    mem.reset()
    assert mem.S == [] and mem.Y == [] and mem.ZS == []


def _quadratic(a):
    """``E = a y.y / 2``, gradient ``a y``."""
    return lambda y: (0.5 * a * float(y @ y), a * y)


def test_lbfgs_steps_are_capped_and_the_line_search_takes_the_secant_root():
    from grainmech.runtime.packing.relax import lbfgs

    never = lambda: False  # noqa: E731
    # E = y.y / 2 from (10, 0) with the cap 0.1: the first direction -g / 4, then the exact inverse Hessian
    # (s.z / z.z = 1), each step cut to the cap: 10 - 0.1 k after k iterations
    y, it, ok = lbfgs(_quadratic(1.0), np.array([10.0, 0.0]), never, 0.1, 5)
    assert np.max(np.abs(y - [9.5, 0.0])) < 1e-13 and (it, ok) == (5, False)
    # E = 100 y^2 / 2 from 1 without a cap: p = -25; t = 1 overshoots to -24 (energy up, slope dn = 60000 > 0),
    # the secant factor 2500 / 62500 = 0.04 is raised to 0.1: t = 0.1, y = -1.5 still up (dn = 3750), factor
    # 2500 / 6250 = 0.4: t = 0.04, y = 1 - 25 * 0.04 = 0, the minimum, accepted
    y, it, ok = lbfgs(_quadratic(100.0), np.array([1.0]), never, 1e9, 1)
    assert abs(y[0]) < 1e-14 and (it, ok) == (1, False)
    # done() is asked before each step: already done, nothing moves
    y0 = np.array([3.0, 4.0])
    y, it, ok = lbfgs(_quadratic(1.0), y0, lambda: True, 0.1, 5)
    assert np.array_equal(y, y0) and (it, ok) == (0, True)
    state = {"n": 0}

    def done_after_two():
        state["n"] += 1
        return state["n"] > 2

    y, it, ok = lbfgs(_quadratic(1.0), np.array([10.0, 0.0]), done_after_two, 0.1, 5)
    assert np.max(np.abs(y - [9.8, 0.0])) < 1e-13 and (it, ok) == (2, True)
    y, it, ok = lbfgs(_quadratic(1.0), np.array([10.0, 0.0]), never, 0.1, 0)
    assert y.tolist() == [10.0, 0.0] and (it, ok) == (0, False)


def _table(points, default):
    """``fun(y)`` of a one-coordinate energy given at a few points by hand: ``{y: (E, dE/dy)}`` (the trial
    points are products of a few short decimals: looked up to 12 digits)."""
    def fun(y):
        E, g = points.get(round(float(y[0]), 12), default)
        return E, np.array([g])
    return fun


def test_lbfgs_acceptance_rule_by_hand():
    # from y = 0 with E = 0 and g = 1 the first trial is y = -0.25 (p = -g / 4, g.p = -0.25); accepted when
    # E(-0.25) <= E + 1e-4 t g.p + 1e-10 |E| and its slope dn = g(-0.25) p <= 0.9 |g.p| = 0.225
    from grainmech.runtime.packing.relax import lbfgs

    def step(points, E0=0.0):
        return float(lbfgs(_table(points, (E0, 1.0)), np.array([0.0]), lambda: False, 1e9, 1)[0][0])

    assert step({-0.25: (-1.0, 0.0)}) == -0.25
    # energy up with a falling slope (dn = -0.25 <= 0): halved to -0.125, accepted there
    assert step({-0.25: (1.0, 1.0), -0.125: (-1.0, 0.0)}) == -0.125
    # energy up by 1e-5 with nothing to gain by the Armijo term: refused (dn = 0: halved)
    assert step({-0.25: (1e-5, 0.0), -0.125: (-1.0, 0.0)}) == -0.125
    # the slope rising too steeply at the trial (g = -3: dn = 0.75 > 0.225) though the energy fell: cut to the
    # secant root of the slope, factor 0.25 / (0.75 + 0.25) = 0.25: y = -0.0625; with dn = 0.2 accepted
    assert step({-0.25: (-1.0, -3.0), -0.0625: (-0.5, 0.0)}) == pytest.approx(-0.0625, rel=1e-15)
    assert step({-0.25: (-1.0, -0.8), -0.0625: (-0.5, 0.0)}) == -0.25
    # a relative allowance of 1e-10 |E| (the energy's round-off near jamming): at E = 1e6 a rise of 5e-5 is within
    # 1e-4 - 0.25e-4 = 7.5e-5 and accepted, a rise of 9e-5 is not
    assert step({-0.25: (1e6 + 5e-5, 0.0), -0.125: (0.0, 0.0)}, 1e6) == -0.25
    assert step({-0.25: (1e6 + 9e-5, 0.0), -0.125: (0.0, 0.0)}, 1e6) == -0.125
    assert step({-0.25: (-1e6 + 5e-5, 0.0), -0.125: (-2e6, 0.0)}, -1e6) == -0.25  # |E|, not E


def test_lbfgs_preconditioner_is_rebuilt_every_refresh_iterations():
    from grainmech.runtime.packing.relax import lbfgs

    built = []

    def make(y):
        built.append(y.copy())
        return lambda q: 0.5 * q  # the exact inverse Hessian of E = y.y (gradient 2 y)

    y, it, ok = lbfgs(lambda y: (float(y @ y), 2.0 * y), np.array([0.04, -0.02]), lambda: False, 1.0, 5,
                      precondition=make, refresh=2)
    assert len(built) == 3 and built[0].tolist() == [0.04, -0.02]  # iterations 0, 2 and 4
    # its first step is the exact Newton step: at the minimum
    assert np.max(np.abs(built[1])) < 1e-15 and (it, ok) == (5, False)
    built.clear()
    lbfgs(lambda y: (float(y @ y), 2.0 * y), np.array([0.04, -0.02]), lambda: False, 1.0, 5, precondition=make)
    assert len(built) == 1  # REFRESH = 10


def test_lbfgs_memory_bounds_the_pairs_used():
    # on E = sum a_k y_k^2 / 2 with a = 1, 2, ..., 6 the direction after m steps uses m pairs: with memory 1 only the
    # newest, so the iterates differ from those with memory 10 from the third step on (the pair from the first step is
    # dropped), and memory 10 is the default
    from grainmech.runtime.packing.relax import MEMORY, lbfgs

    a = np.arange(1.0, 7.0)

    def fun(y):
        return 0.5 * float(np.sum(a * y * y)), a * y

    y0 = np.ones(6)
    full = lbfgs(fun, y0, lambda: False, 1e9, 4)[0]
    assert np.array_equal(lbfgs(fun, y0, lambda: False, 1e9, 4, memory=MEMORY)[0], full) and MEMORY == 10
    one = lbfgs(fun, y0, lambda: False, 1e9, 4, memory=1)[0]
    assert np.max(np.abs(one - full)) > 1e-3


def test_relax_box_stops_on_balance_or_on_the_overlap_floor():
    from grainmech.runtime.packing.relax import relax_box

    # balanced already (equal gaps 1.9: the net forces cancel to round-off): no iteration
    sys, x = _chain()
    y, st, it, ok = relax_box(sys, x, 1e-8, 1e-12, 100)
    assert (it, ok) == (0, True) and np.array_equal(y, x) and st.residual < 1e-14
    assert st.energy == pytest.approx(3 * 0.1**2 / 2, rel=1e-12) and st.overlap == pytest.approx(0.05, rel=1e-12)
    # the middle disk moved by 0.05: relaxed back to equal gaps (the chain may translate along itself);
    # residual < 1e-9 with stiffness k = 1 per contact bounds the gaps' error by about 1e-10
    sys, x = _chain(0.05)
    assert sys.evaluate(x)[1].residual == pytest.approx(0.1 / ((0.05 + 0.15 + 0.1) / 3), rel=1e-12)
    y, st, it, ok = relax_box(sys, x, 1e-9, 1e-12, 100)
    assert ok and 0 < it < 100 and st.residual < 1e-9
    assert np.max(np.abs(_gaps(y, 5.7) - 1.9)) < 1e-8 and np.array_equal(y[:, 1], x[:, 1])
    # steps capped at 0.1 R_min: one iteration moves no disk by more than 0.1 (the first direction is F / 4)
    sys, x = _chain(0.05)
    y, st, it, ok = relax_box(sys, x, 1e-9, 1e-12, 1)
    assert (it, ok) == (1, False)
    assert np.max(np.abs(y - x - 0.25 * np.array([[0.05, 0.0], [-0.1, 0.0], [0.05, 0.0]]))) < 1e-15
    # the overlap floor: two disks overlapping by 0.2 are pushed apart until their overlap is below it, whatever tol
    sys = Soft(np.ones(2), 10.0)
    x = np.array([[2.0, 2.0], [3.8, 2.0]])
    y, st, it, ok = relax_box(sys, x, 1e-300, 1e-6, 200)
    assert ok and it > 0 and st.overlap_max < 1e-6
    assert y[1, 0] - y[0, 0] > 2.0 * (1 - 1e-6) and abs(y[0, 0] + y[1, 0] - 5.8) < 1e-12  # pushed apart evenly
    # not there within the iterations allowed: done is False (the first step, F / 4 = 0.05 on each, halves the
    # overlap)
    y, st, it, ok = relax_box(sys, x, 1e-300, 1e-6, 1)
    assert (it, ok) == (1, False) and st.overlap_max == pytest.approx(0.1 / 2.0, rel=1e-12)


def test_relax_pressure_finds_the_box_of_the_virial_pressure():
    """The chain of three disks under pressure P: in a box of side 3 s (gaps s, overlaps 2 - s) the virial is
    3 (2 - s) s and the area 9 s^2, so P = 3 (2 - s) s / (2 9 s^2) gives s = 2 / (1 + 6 P): 1.886792... at
    P = 0.01, lam = log(3 s / 5.7); the mismatch |1 - virial / (2 P V)| has slope about 9 in s, so tol = 1e-10
    bounds s to about 1e-11."""
    from grainmech.runtime.packing.relax import relax_pressure

    sys, x = _chain(0.05)
    P = 0.01
    s = 2.0 / (1.0 + 6.0 * P)
    xt, lam, st, it, ok = relax_pressure(sys, x, 0.0, P, 1e-10, 500)
    assert ok and 0 < it < 500 and st.residual < 1e-10
    assert lam == pytest.approx(math.log(3.0 * s / 5.7), abs=1e-9)
    assert np.max(np.abs(_gaps(xt, 5.7) * math.exp(lam) - s)) < 1e-8 and np.array_equal(xt[:, 1], x[:, 1])
    assert st.overlap == pytest.approx((2.0 - s) / 2.0, rel=1e-8)
    # started from a lam of its own (the box 5.7 e^-0.01): the same box
    xt2, lam2, st2, it2, ok2 = relax_pressure(sys, x * math.exp(0.01), -0.01, P, 1e-10, 500)
    assert ok2 and lam2 == pytest.approx(math.log(3.0 * s / 5.7), abs=1e-9)
    # in 3-D: four spheres on a line of a cube of side 7.6 (gaps 1.9): V = (4 s)^3, virial 4 (2 - s) s = 3 P 64 s^3,
    # solved here by bisection
    sys3 = Soft(np.ones(4), 7.6, dim=3)
    x3 = np.array([[0.5, 2.0, 2.0], [2.45, 2.0, 2.0], [4.3, 2.0, 2.0], [6.2, 2.0, 2.0]])
    lo, hi = 1.0, 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 4 * (2 - mid) * mid > 3 * P * 64 * mid**3 else (lo, mid)
    xt3, lam3, st3, it3, ok3 = relax_pressure(sys3, x3, 0.0, P, 1e-10, 500)
    assert ok3 and lam3 == pytest.approx(math.log(4.0 * lo / 7.6), abs=1e-9)
    # the iteration bound: not converged in 2 iterations
    assert relax_pressure(sys, x, 0.0, P, 1e-10, 2)[4] is False


def test_finish_in_box_by_newton_and_by_lbfgs():
    from grainmech.runtime.packing.relax import finish_in_box

    for newton, word in ((True, "newton"), (False, "L-BFGS")):
        sys, x = _chain(0.05)
        lines = []
        y, st, ok = finish_in_box(sys, x, 1e-9, 1e-12, 200, lines.append, newton=newton)
        assert ok and st.residual < 1e-9 and np.max(np.abs(_gaps(y, 5.7) - 1.9)) < 1e-8
        assert lines and all(line.startswith(f"  {word}: ") for line in lines)
    # Newton on the chain: the energy is quadratic along the line, so one factorisation reaches the tolerance
    # (but for the shift 1e-8 k on the diagonal, which leaves a residual of about 1e-8)
    sys, x = _chain(0.05)
    lines = []
    finish_in_box(sys, x, 1e-6, 1e-12, 200, lines.append)
    assert len(lines) == 1
    import re
    assert re.fullmatch(r"  newton: 1 factorisations, residual \d\.\d\de-\d\d, converged=True", lines[0]), lines
    # already balanced, or unjammed (overlap below the floor): no factorisation
    sys, x = _chain()
    lines = []
    y, st, ok = finish_in_box(sys, x, 1e-9, 1e-12, 200, lines.append)
    assert ok and np.array_equal(y, x) and re.fullmatch(r"  newton: 0 factorisations, residual .*, converged=True",
                                                        lines[0])
    sys = Soft(np.ones(2), 10.0)
    y, st, ok = finish_in_box(sys, np.array([[2.0, 2.0], [5.0, 2.0]]), 1e-9, 1e-12, 200, lines.append)
    assert ok and st.overlap_max == 0.0


# ---------------------------------------------------------------------------------------------- jammed
def test_protocol_options_refused_by_name_before_any_work():
    from grainmech.runtime.packing.jammed import check_sphere_options, tridisperse

    cases = [
        (dict(n_grains=63), "n_grains must be an integer >= 64, got 63"),
        (dict(n_grains=64.5), "n_grains must be an integer >= 64, got 64.5"),
        (dict(n_grains=True), "n_grains must be an integer >= 64, got True"),
        (dict(seed=-1), "seed must be a non-negative integer below 2**63, got -1"),
        (dict(seed=2**63), "seed must be a non-negative integer below 2**63, got 9223372036854775808"),
        (dict(seed=1.5), "seed must be a non-negative integer below 2**63, got 1.5"),
        (dict(seed=True), "seed must be a non-negative integer below 2**63, got True"),
        (dict(seed=10**30), "seed must be a non-negative integer below 2**63, got an integer of 31 digits"),
        (dict(seed=-10**20), "seed must be a non-negative integer below 2**63, got an integer of 22 digits"),
        (dict(phi_target=0.5), "phi_target must be a packing fraction in (0.5, 0.99), got 0.5"),
        (dict(phi_target=0.99), "phi_target must be a packing fraction in (0.5, 0.99), got 0.99"),
        (dict(overlap=0.0), "overlap must be in (0, 0.1), got 0.0"),
        (dict(overlap=0.1), "overlap must be in (0, 0.1), got 0.1"),
        (dict(tol=0.0), "tol must be in (0, 1), got 0.0"),
        (dict(tol=1.0), "tol must be in (0, 1), got 1.0"),
        (dict(quench_tol=True), "quench_tol must be None or a residual in (0, 1), got True"),
        (dict(quench_tol="0.1"), "quench_tol must be None or a residual in (0, 1), got '0.1'"),
        (dict(quench_tol=1), "quench_tol must be None or a residual in (0, 1), got 1"),
        (dict(quench_tol=0.0), "quench_tol must be None or a residual in (0, 1), got 0.0"),
        (dict(solver="fire"), "solver must be one of ('preconditioned', 'lbfgs'), got 'fire'"),
        (dict(kernel="gpu"), "kernel must be one of ('auto', 'numba', 'numpy'), got 'gpu'"),
        (dict(protocol="stages"), "protocol must be one of ('direct', 'ladder'), got 'stages'"),
        (dict(protocol="ladder", phi_target=0.7), "protocol='ladder' searches the pressure of the target overlap; "
         "with phi_target the packing fraction is fixed and there is no pressure search"),
        (dict(max_steps=0), "max_steps must be a positive integer, got 0"),
    ]
    for bad, words in cases:
        kw = dict(n_grains=64, seed=0)
        kw.update(bad)
        with pytest.raises(ValueError) as err:
            check_sphere_options(kw.pop("n_grains"), kw.pop("seed"), **kw)
        assert str(err.value) == words
    # just inside every bound: accepted
    for ok in (dict(phi_target=0.5001), dict(phi_target=0.9899), dict(overlap=0.0999), dict(tol=0.999),
               dict(quench_tol=0.999), dict(quench_tol=1e-9), dict(seed=2**63 - 1), dict(n_grains=64.0),
               dict(max_steps=1), dict(protocol="ladder"), dict(solver="preconditioned"), dict(kernel="numpy")):
        kw = dict(n_grains=64, seed=0)
        kw.update(ok)
        assert check_sphere_options(kw.pop("n_grains"), kw.pop("seed"), **kw) is None
    with pytest.raises(ValueError, match=r"^n_grains must be an integer >= 32, got 31$"):
        tridisperse(31, 0)


def test_box_side_is_the_packing_fraction_s_definition():
    from grainmech.runtime.packing.jammed import box_side

    R = np.array([1.0, 2.0])
    # 2-D: phi L^2 = pi (1 + 4); 3-D: phi L^3 = 4/3 pi (1 + 8)
    assert box_side(R, 0.5) == pytest.approx(math.sqrt(math.pi * 5 / 0.5), rel=1e-15)
    assert box_side(R, 0.5, 2) == box_side(R, 0.5)
    assert box_side(R, 0.6, 3) == pytest.approx((4.0 / 3.0 * math.pi * 9 / 0.6) ** (1 / 3), rel=1e-15)
    assert isinstance(box_side(R, 0.6, 3), float)


def test_cell_order_on_a_hand_made_grid():
    from grainmech.runtime.packing.jammed import cell_order

    # box 3, cut 1: 3 x 3 cells of side 1, numbered x + 3 y; centres given out of order, one outside the box
    # (x = -0.5 is cell 2 of its row), one at the side itself (3.0 wraps to cell 0), one at 2.9999 (cell 2)
    x = np.array([[2.5, 2.5], [0.5, 0.5], [-0.5, 0.5], [1.5, 0.2], [3.0, 1.5], [0.2, 0.7], [2.9999, 0.1]])
    # cells: 8, 0, 2, 1, 3, 0, 2 -> order 1, 5 (cell 0, stable), 3, 2, 6, 4, 0
    assert cell_order(x, 3.0, 1.0).tolist() == [1, 5, 3, 2, 6, 4, 0]
    # a cut longer than the box: one cell, the labels as given
    assert cell_order(x, 3.0, 5.0).tolist() == list(range(7))
    # 3-D, cells x + 2 y + 4 z of side 1.5 (cut 1.4 in a box of 3)
    y = np.array([[0.1, 0.1, 2.0], [2.0, 0.1, 0.1], [0.1, 2.0, 0.1], [2.0, 2.0, 2.0], [0.1, 0.1, 0.1]])
    assert cell_order(y, 3.0, 1.4).tolist() == [4, 1, 2, 0, 3]


def test_a_small_packing_s_name_sizes_and_cell():
    from grainmech.runtime.packing.jammed import tridisperse

    a = tridisperse(32, 5)
    assert a.name == "tridisperse N=32 seed=5" and a.centres.shape == (32, 2)
    # 32 * (0.52, 0.26, 0.22) = 16.64, 8.32, 7.04: floors 16, 8, 7, the one left to 0.64
    assert np.unique(a.radii, return_counts=True)[1].tolist() == [17, 8, 7]
    L = a.cell[0, 0]
    assert np.array_equal(a.cell, np.diag([L, L])) and np.all((a.centres >= 0) & (a.centres < L))


# ------------------------------------------------------------------------------- edges of the rules
def test_size_counts_ties_to_nine_digits_and_in_class_order_among_many():
    from fractions import Fraction

    # remainders 0.4999999996 and 0.5000000004 differ by less than 1e-9: a tie, to the earlier class
    assert size_counts(1, (0.4999999996, 0.5000000004)).tolist() == [1, 0]
    assert size_counts(1, (0.499999998, 0.500000002)).tolist() == [0, 1]  # 4e-9 apart: the larger one
    # 34 classes with n f in quarters (n = 36): the units left go by remainder, equal remainders in class order,
    # written here with exact fractions and Python's stable sort (numpy's default sort is not stable beyond 16)
    v = [2.0, 0.5, 0.25, 0.25, 1.5, 0.25, 0.25, 0.25, 2.0, 2.0, 1.0, 1.0, 2.0, 1.0, 1.5, 0.5, 0.25, 1.5, 0.25, 0.5,
         2.0, 2.0, 0.5, 2.0, 0.25, 0.5, 2.0, 2.0, 0.5, 0.25, 2.0, 1.0, 0.25, 2.0]
    n = 36
    exact = [Fraction(x) for x in v]
    counts = [int(x) for x in exact]
    left = n - sum(counts)
    for k in sorted(range(len(v)), key=lambda k: -(exact[k] - int(exact[k])))[:left]:
        counts[k] += 1
    assert size_counts(n, [x / n for x in v]).tolist() == counts


def test_rebuild_rule_edges():
    # the box's shrink term scales with sigma_max = 2 R_max: with R = 0.5 (skin 0.15) the threshold is again
    # s <= 1 / 1.15 (lam <= -0.1398); at lam = -0.1 no rebuild
    x = np.array([[2.0, 2.0], [7.0, 2.0]])
    for lam, rebuilt in ((-0.1, 0), (-0.1400, 1)):
        sys = Soft(np.full(2, 0.5), 10.0)
        sys.forces(x)
        sys.forces(x, lam)
        assert sys.rebuilds - 1 == rebuilt
    # s = e^(lam - lam0) from the lam of the last build: built at -0.1, asked again at -0.1, nothing to rebuild
    sys = Soft(np.ones(2), 10.0)
    sys.forces(x, -0.1)
    sys.forces(x, -0.1)
    sys.forces(x + np.array([[0.05, 0.0], [0.0, 0.0]]), -0.1)
    assert sys.rebuilds == 1
    # the slack exactly 0 rebuilds: R = 2.5, skin 0.75 = 2 |(0.375, 0, 0)| (all exact in binary), 3-D
    sys = Soft(np.full(2, 2.5), 20.0, dim=3)
    y = np.array([[2.0, 2.0, 2.0], [12.0, 2.0, 2.0]])
    sys.forces(y)
    sys.forces(y + np.array([[0.375, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    assert sys.rebuilds == 2
    # a grain at -1e-17 (np.mod maps it to the side, 10.0, which the tree refuses) is put at 0 for the search: its
    # contact with a grain at y = 8.5 (1.5 apart through the boundary, overlap 0.5) is found
    sys = Soft(np.ones(2), 10.0)
    F = sys.forces(np.array([[5.0, -1e-17], [5.0, 8.5]]))[0]
    assert np.max(np.abs(F - [[0.0, 0.5], [0.0, -0.5]])) < TOL


def test_scaled_box_at_lam_one_and_a_pair_exactly_touching():
    # lam = 1: distances times e; two disks 0.6 apart in the reference box are 0.6 e = 1.631 apart, overlap
    # 2 - 0.6 e, pushing along x
    sys = Soft(np.ones(2), 10.0)
    x = np.array([[2.0, 2.0], [2.6, 2.0]])
    e = math.e
    i, j, d, r, delta, sig = sys.pairs(x, 1.0)
    assert np.max(np.abs(r - 0.6 * e)) < TOL and np.max(np.abs(delta - (2.0 - 0.6 * e))) < TOL
    F = sys.forces(x, 1.0)[0]
    assert np.max(np.abs(F - [[-(2.0 - 0.6 * e), 0.0], [2.0 - 0.6 * e, 0.0]])) < TOL
    # exactly touching (r = sigma = 2, delta = 0): not a contact, so no block in the stiffness, no force
    sys = Soft(np.ones(2), 10.0)
    x = np.array([[2.0, 2.0], [4.0, 2.0]])
    assert sys.pairs(x)[0].size == 0
    assert np.array_equal(sys.hessian(x, shift=0.0).toarray(), np.zeros((4, 4)))


# ------------------------------------------------------------------------- the compiled path (numba)
needs_numba = pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="kernel='numba' needs the optional numba")


@needs_numba
def test_compiled_path_gives_the_five_disks_by_hand():
    # the same forces, state and virial as the numpy path's hand values, and the same neighbour list from the cell
    # list (box 10, cut-off 2.15: 4 cells a side)
    sys = Soft(R5, L5, kernel="numba")
    F, st, virial = sys.evaluate(X5)
    F_hand = np.array([[0.0, -0.2], [0.3, 0.0], [0.0, 0.2], [0.0, 0.0], [-0.3, 0.0]])
    assert np.max(np.abs(F - F_hand)) < TOL and virial == pytest.approx(1.04, rel=TOL)
    assert st.F is F and st.energy == pytest.approx(0.11, rel=TOL)
    assert_five_disks_state_and_list(sys, st)
    assert sys.rebuilds == 1 and sys.evals == 1
    sys.evaluate(X5)
    assert sys.evals == 2
    # in the box scaled by e^0.05: the pair (1, 3) drops out of the list, the overlaps shrink
    e = math.exp(0.05)
    sys = Soft(R5, L5, kernel="numba")
    F, st, virial = sys.evaluate(X5, 0.05)
    dl = np.array([1.5 - 1.2 * e, 1.8 - 1.6 * e, 1.5 - 1.2 * e])
    assert np.max(np.abs(F - [[0.0, -dl[1]], [dl[0], 0.0], [0.0, dl[1]], [0.0, 0.0], [-dl[2], 0.0]])) < TOL
    assert virial == pytest.approx(float(np.sum(dl * e * np.array([1.2, 1.6, 1.2]))), rel=TOL)
    assert sys.i.tolist() == [0, 0, 0]


@needs_numba
def test_compiled_path_without_contacts_and_its_rebuild_rule():
    sys = Soft(np.ones(2), 10.0, kernel="numba")
    F, st, virial = sys.evaluate(np.array([[2.0, 2.0], [5.0, 2.0]]))
    assert not F.any() and virial == 0.0 and st.F is F
    assert (st.energy, st.residual, st.overlap, st.overlap_max) == (0.0, 0.0, 0.0, 0.0)

    def rebuilt(move, lam=0.0, dim=2):
        x = np.full((2, dim), 2.0)
        x[1, 0] = 7.0
        s = Soft(np.ones(2), 10.0, dim=dim, kernel="numba")
        s.evaluate(x)
        y = x.copy()
        y[0] += move
        s.evaluate(y, lam)
        return s.rebuilds - 1

    # twice the largest displacement's norm in 2-D too: 2 |(0.1, 0.1)| = 0.283 < 0.3, 2 |(0.149, 0)| = 0.298,
    # 2 |(0.151, 0)| = 0.302 (the numpy path's 2 sqrt 2 max |dx_k| would rebuild at 0.107)
    assert rebuilt([0.1, 0.1]) == 0 and rebuilt([0.149, 0.0]) == 0 and rebuilt([0.151, 0.0]) == 1
    assert rebuilt([0.149, 0.0], 0.5) == 0 and rebuilt([0.0, -0.151], 0.5) == 1  # moves and skin both scale by s
    assert rebuilt([0.0, 0.0], -0.139) == 0 and rebuilt([0.0, 0.0], -0.1400) == 1
    assert rebuilt([0.086, 0.086, 0.086], dim=3) == 0 and rebuilt([0.087, 0.087, 0.087], dim=3) == 1


def test_minimisers_cap_a_step_at_a_tenth_of_the_smallest_radius():
    # three disks R = 0.5 in a box of 2.85, the middle one 0.4 off its place: overlap 0.45 with its right
    # neighbour, so the first direction F / 4 moves it by 0.1125; the cap 0.1 R_min = 0.05 cuts the step to that
    from grainmech.runtime.packing.relax import relax_box, relax_pressure

    sys = Soft(np.full(3, 0.5), 2.85)
    x = np.array([[0.25, 1.0], [1.6, 1.0], [2.15, 1.0]])
    y, st, it, ok = relax_box(sys, x, 1e-9, 1e-12, 1)
    assert (it, ok) == (1, False) and abs(np.max(np.abs(y - x)) - 0.05) < 1e-15
    # the enthalpy's first step too (lam in length units c = sqrt(3) mean(2 R) moves less than the disk)
    xt, lam, st, it, ok = relax_pressure(sys, x, 0.0, 0.01, 1e-10, 1)
    assert (it, ok) == (1, False) and abs(np.max(np.abs(xt - x)) - 0.05) < 1e-15
    assert 0 < abs(math.sqrt(3.0) * lam) < 0.05


@needs_numba
def test_compiled_cell_list_grows_its_arrays_for_a_dense_cluster():
    # 40 disks R = 1 within 0.5 of one point: every pair, 780 of them, is listed, more than the first capacity
    # max(64, 8 n) = 320, so the arrays are doubled until they fit; the list is the tree's, and forces() (the numpy
    # pass over the list) works on the compiled path's list too
    rng = np.random.default_rng(3)
    x = 5.0 + 0.5 * (rng.random((40, 2)) - 0.5)
    fast, tree = Soft(np.ones(40), 10.0, kernel="numba"), Soft(np.ones(40), 10.0)
    F = fast.forces(x)[0]
    F_tree = tree.forces(x)[0]
    assert fast.i.size == 780 and np.array_equal(fast.i, tree.i) and np.array_equal(fast.j, tree.j)
    assert np.max(np.abs(F - F_tree)) < TOL * np.max(np.abs(F_tree))
