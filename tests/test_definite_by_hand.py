"""Definiteness checks (runtime/mechanics/definite.py) on matrices whose eigenvalues are written out by hand.

The symmetric part of ``[[1, 4], [0, 1]]`` is ``[[1, 2], [2, 1]]``, eigenvalues -1 and 3 (indefinite), while a
solver that read one triangle of the unsymmetrised matrix would see ``diag(1, 1)`` or ``[[1, 4], [4, 1]]``
(eigenvalues -3, 5): both triangles are tried.  Diagonal matrices put an eigenvalue just above or below the
relative tolerance ``TOL = 1e-12`` of the largest magnitude (factors 2 and 1/2 of the threshold, far outside the
eigensolver's round-off of a diagonal matrix, which is exact).
"""

from __future__ import annotations

import numpy as np
import pytest

from grainmech.runtime.mechanics import definite


def test_the_tolerance_is_documented_as_1e_12():
    assert definite.TOL == 1e-12


@pytest.mark.parametrize("T", [[[1.0, 4.0], [0.0, 1.0]], [[1.0, 0.0], [4.0, 1.0]]])
def test_the_symmetric_part_decides(T):
    assert not definite.positive_definite(T)
    assert not definite.positive_semidefinite(T)
    # the antisymmetric part alone does not count: [[2, 1], [-1, 2]] has symmetric part 2 I
    assert definite.positive_definite([[2.0, 1.0], [-1.0, 2.0]])


@pytest.mark.parametrize("scale", [1.0, 1e-20, 1e20])
def test_positive_definite_at_the_relative_tolerance(scale):
    d = np.diag
    assert definite.positive_definite(scale * d([1.0, 2.0]))
    assert definite.positive_definite(scale * d([2e-12, 1.0]))           # twice the threshold of |w|_max = 1
    assert not definite.positive_definite(scale * d([0.5e-12, 1.0]))     # half of it: singular, not positive
    assert not definite.positive_definite(scale * d([0.0, 1.0]))
    assert not definite.positive_definite(scale * d([-1.0, 3.0]))
    # the threshold is relative to the largest magnitude, a negative eigenvalue's included
    assert not definite.positive_definite(scale * d([2e-12, 1.0, -1.0]))
    # an explicit tolerance: 1e-3 of |w|_max
    assert definite.positive_definite(scale * d([2e-3, 1.0]), tol=1e-3)
    assert not definite.positive_definite(scale * d([0.5e-3, 1.0]), tol=1e-3)


@pytest.mark.parametrize("scale", [1.0, 1e-20, 1e20])
def test_positive_semidefinite_at_the_relative_tolerance(scale):
    d = np.diag
    assert definite.positive_semidefinite(scale * d([0.0, 1.0]))
    assert definite.positive_semidefinite(scale * d([-0.5e-12, 1.0]))    # half the threshold below 0: round-off
    assert not definite.positive_semidefinite(scale * d([-2e-12, 1.0]))  # twice it: negative
    assert not definite.positive_semidefinite(scale * d([-1.0, 3.0]))
    assert definite.positive_semidefinite(scale * d([-0.5e-3, 1.0]), tol=1e-3)
    assert not definite.positive_semidefinite(scale * d([-2e-3, 1.0]), tol=1e-3)


def test_the_zero_matrix_is_semidefinite_and_not_definite():
    Z = np.zeros((3, 3))
    assert definite.positive_semidefinite(Z) is True
    assert definite.positive_definite(Z) is False


def test_a_batch_is_definite_when_every_member_is():
    good = np.array([np.diag([1.0, 2.0]), [[2.0, 1.0], [1.0, 2.0]]])      # eigenvalues 1, 2 and 1, 3
    bad = np.array([np.diag([1.0, 2.0]), [[1.0, 2.0], [2.0, 1.0]]])       # the second has -1
    assert definite.positive_definite(good) is True
    assert definite.positive_definite(bad) is False
    assert definite.positive_semidefinite(bad) is False
    # the members are symmetrised one by one (swap of the last two axes, not a transpose of the batch): the
    # second member [[1, 4], [0, 1]] has symmetric part [[1, 2], [2, 1]]
    mixed = np.array([np.diag([1.0, 2.0]), [[1.0, 4.0], [0.0, 1.0]]])
    assert definite.positive_semidefinite(mixed) is False
    # integer input is read as floats
    assert definite.positive_definite([[2, 1], [1, 2]]) is True


def test_an_eigenvalue_exactly_at_the_tolerance():
    # eigvalsh returns a diagonal matrix's entries exactly, and 1e-12 * 1.0 is 1e-12: "above" and "not below" the
    # threshold are decided at equality, as the docstrings say
    assert definite.positive_definite(np.diag([1e-12, 1.0])) is False             # not above: singular
    assert definite.positive_semidefinite(np.diag([-1e-12, 1.0])) is True         # not below: round-off
