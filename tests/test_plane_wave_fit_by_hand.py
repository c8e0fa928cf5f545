"""The plane-wave fit of A (wave_constants.fit_plane_wave_part) on designs written by hand.

``d_b(n) = a_b.Lambda(n).a_b`` with ``Lambda_il(n) = sum_p lambda_{il,p} n1^(4-p) n2^p`` (module
docstring), ``a_b`` the unit eigenvectors of the Christoffel matrix by ascending eigenvalue.

* Two directions, x and y, isotropic Christoffel ``diag(c11, c33)`` / ``diag(c33, c11)`` (c11 > c33):
  along x the slow branch moves along y (``d_0 = Lambda_22(e1) = lambda_22,0``), the fast one along x
  (``d_1 = lambda_11,0``); along y ``d_0 = lambda_11,4``, ``d_1 = lambda_22,4``.  So exactly those 4
  of the 15 sums are determined, each by one equation: rank 4, the column-scaled design is 4 unit
  rows (singular values 1), the other 11 columns are zero, the fit reproduces the 4 values and
  leaves the rest at 0 (minimum norm), residual 0.
* Many directions with a generic Christoffel field: all 15 determined; the values are the least
  squares solution of the design built here from the formula, the residual its relative misfit.

Tolerance: the values come out of an SVD of a matrix of entries <= 1 and are O(1e-3) kN, so an
absolute 1e-17 kN (1e-14 relative) bounds the rounding of the 4x15 case; 1e-10 relative for the
least squares of the generic case (its condition number, measured, is below 1e3).
"""

import numpy as np
import pytest

from grainmech.runtime.mechanics import wave_constants as wc

C11, C33 = 30.0, 10.0
INDEX = {(i, l, p): r for r, ((i, l), p) in enumerate((pair, p) for pair in ((0, 0), (0, 1), (1, 1)) for p in range(5))}


def test_two_axes_determine_four_sums():
    angles = np.array([0.0, np.pi / 2])
    chris = np.array([np.diag([C11, C33]), np.diag([C33, C11])])
    lam = {(0, 0, 0): 3e-3, (1, 1, 0): 5e-3, (0, 0, 4): -2e-3, (1, 1, 4): 7e-3}       # kN
    d = np.array([[lam[1, 1, 0], lam[0, 0, 0]],       # along x: slow branch along y, fast along x
                  [lam[0, 0, 4], lam[1, 1, 4]]])      # along y: slow along x, fast along y
    fit = wc.fit_plane_wave_part(chris, d, angles)
    det = sorted(INDEX[key] for key in lam)
    assert det == [0, 4, 10, 14]
    want = np.zeros(15)
    for key, v in lam.items():
        want[INDEX[key]] = v
    np.testing.assert_allclose(fit.values, want, rtol=0, atol=1e-17)
    assert fit.rank == 4
    np.testing.assert_allclose(fit.singular_values, np.ones(4), rtol=0, atol=1e-15)
    assert fit.condition == pytest.approx(1.0, abs=1e-15)
    mask = np.zeros(15, dtype=bool)
    mask[det] = True
    assert fit.determined.dtype == bool and fit.determined.tolist() == mask.tolist()
    # the null space: 11 orthonormal rows spanning the 11 undetermined sums
    assert fit.null_space.shape == (11, 15)
    np.testing.assert_allclose(fit.null_space @ fit.null_space.T, np.eye(11), rtol=0, atol=1e-14)
    np.testing.assert_allclose(fit.null_space[:, mask], 0.0, rtol=0, atol=1e-15)
    assert fit.residual <= 1e-14
    np.testing.assert_allclose(fit.d_fit, d, rtol=0, atol=1e-17)
    assert np.array_equal(fit.d, d) and np.array_equal(fit.angles, angles)
    assert fit.notes == ["plane waves determine 4 of the 15 combinations; the null space mixes "
                         + ", ".join(wc.NAMES[i] for i in range(15) if not mask[i])]
    out = fit.to_dict()
    assert out == {"names": list(wc.NAMES), "values_kN": fit.values.tolist(), "rank": 4,
                   "singular_values": fit.singular_values.tolist(), "condition": fit.condition,
                   "determined": mask.tolist(), "null_space": fit.null_space.tolist(),
                   "residual": fit.residual, "notes": fit.notes}


def design_by_hand(chris, angles):
    """Rows d_b per unit sum: [2 m, 15], branch 0 of every angle first (the module's row order)."""
    _, a = np.linalg.eigh(chris)
    rows = np.zeros((2, len(angles), 15))
    for m, t in enumerate(angles):
        n1, n2 = np.cos(t), np.sin(t)
        for b in range(2):
            v = a[m, :, b]
            for (i, l, p), r in INDEX.items():
                mono = n1 ** (4 - p) * n2**p
                rows[b, m, r] = mono * (v[i] * v[l] if i == l else 2 * v[i] * v[l])   # Lambda_12 = Lambda_21
    return rows.reshape(2 * len(angles), 15)


def test_generic_christoffel_field_determines_all_fifteen():
    rng = np.random.default_rng(4)
    angles = np.linspace(0.0, np.pi, 25)[:-1]
    M = rng.standard_normal((24, 2, 2))
    chris = M @ M.transpose(0, 2, 1) + 0.5 * np.eye(2)            # symmetric positive definite, no symmetry
    d = 1e-3 * rng.standard_normal((24, 2))                       # |d| < 1 kN: the residual is relative to |d|
    fit = wc.fit_plane_wave_part(chris, d, angles)
    X = design_by_hand(chris, angles)
    y = np.concatenate([d[:, 0], d[:, 1]])
    assert np.linalg.matrix_rank(X) == 15 and np.linalg.cond(X / np.linalg.norm(X, axis=0)) < 1e3
    v, *_ = np.linalg.lstsq(X, y, rcond=None)
    np.testing.assert_allclose(fit.values, v, rtol=1e-10, atol=1e-10 * np.abs(v).max())
    assert fit.rank == 15 and fit.notes == [] and fit.null_space.shape == (0, 15)
    assert fit.determined.dtype == bool and fit.determined.tolist() == [True] * 15
    r = np.linalg.norm(X @ v - y) / np.linalg.norm(y)
    assert 0.1 < r < 1                                             # a real misfit: 48 equations, 15 unknowns
    assert fit.residual == pytest.approx(r, rel=1e-9)
    np.testing.assert_allclose(fit.d_fit, (X @ v).reshape(2, -1).T, rtol=0, atol=1e-10 * np.abs(d).max())
    # the module's design matrix is the one written here
    np.testing.assert_allclose(wc.design_matrix(chris, np.stack([np.cos(angles), np.sin(angles)], axis=1)), X,
                               rtol=0, atol=1e-14)


def test_integer_inputs_are_kept_as_floats():
    # angles (radians) and d (kN) are stored as given, in float: integer input is read as the same numbers
    fit = wc.fit_plane_wave_part(np.array([np.diag([C11, C33])] * 2), np.array([[1, 2], [3, 4]]), np.array([0, 3]))
    assert fit.angles.dtype == float and fit.d.dtype == float
    assert fit.angles.tolist() == [0.0, 3.0] and fit.d.tolist() == [[1.0, 2.0], [3.0, 4.0]]
