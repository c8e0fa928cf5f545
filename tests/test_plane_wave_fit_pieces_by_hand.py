"""``runtime/mechanics/plane_wave_fit.py`` by hand: the reduced second-gradient order and its embedding, the soft-l1
loss and its slope at points where they are closed forms, the plane-wave maps at an integer wave vector, the
Cholesky parametrisation and its gradient (against central differences written here), the 2x2 eigenpairs.

Tolerances: the maps and the factor are products of small integers (exact in floating point); the loss is a few
operations on numbers of order one (a few eps); the central differences of a quadratic in ``R`` are exact up to
round-off (the third derivative vanishes), bounded by ``eps |f| / h``.
"""

from __future__ import annotations

import numpy as np
import pytest

from grainmech.runtime.mechanics import plane_wave_fit as pwf

EPS = np.finfo(float).eps
# the second-gradient order 111, 112, 121, 122, 211, 212, 221, 222 written out
TRIPLES = tuple((i, j, k) for i in range(2) for j in range(2) for k in range(2))


def test_reduced_order_and_embedding_by_hand():
    """``v = E z``: ``v_i11 = z_i1``, ``v_i12 = v_i21 = z_i2``, ``v_i22 = z_i3``; ``W`` is ``E`` with the shared
    column halved, so ``W^T E = I`` and ``W T6 W^T`` gives the plane-wave form ``v.T.v = z.T6.z``."""
    E = np.zeros((8, 6))
    for r, (i, j, k) in enumerate(TRIPLES):
        E[r, 3 * i + j + k] = 1.0               # (j, k) = 11 -> 0, 12 and 21 -> 1, 22 -> 2
    assert np.array_equal(pwf.E, E)
    W = E.copy()
    W[:, [1, 4]] /= 2.0
    assert np.array_equal(pwf.W, W)
    assert np.array_equal(pwf.W.T @ pwf.E, np.eye(6))
    rng = np.random.default_rng(1)
    T6 = rng.normal(size=(6, 6))
    z = rng.normal(size=6)
    v = E @ z
    # sums of 64 products of numbers of order one
    assert abs(v @ (pwf.W @ T6 @ pwf.W.T) @ v - z @ T6 @ z) <= 64 * EPS * np.sum(np.abs(T6)) * np.max(np.abs(z)) ** 2


def test_soft_l1_and_its_slope_in_closed_form():
    """At ``r = +-f``: ``s = sqrt(2)``, ``soft_l1 = +-f sqrt(2 / (sqrt(2) + 1))``, slope ``sqrt(2 / (sqrt(2) + 1))
    (sqrt(2) + 1) / (2 sqrt(2))``; at 0 the loss is 0 and its slope 1; with another scale ``f`` the same forms."""
    root = np.sqrt(2.0 / (np.sqrt(2.0) + 1.0))
    slope = root * (np.sqrt(2.0) + 1.0) / (2.0 * np.sqrt(2.0))
    f = pwf.F_SCALE
    assert f == 0.01
    got = pwf.soft_l1(np.array([-f, 0.0, f]))
    assert np.allclose(got, [-f * root, 0.0, f * root], rtol=4 * EPS, atol=0)
    assert np.allclose(pwf.soft_l1_slope(np.array([-f, 0.0, f])), [slope, 1.0, slope], rtol=4 * EPS, atol=0)
    # another scale: r = 3 with f = 3 is the same point of the curve, scaled
    assert pwf.soft_l1(np.array([3.0]), f=3.0)[0] == pytest.approx(3.0 * root, rel=4 * EPS)
    assert pwf.soft_l1_slope(np.array([3.0]), f=3.0)[0] == pytest.approx(slope, rel=4 * EPS)
    # far out the cost grows linearly: soft_l1(r)^2 = 2 f^2 (sqrt(1 + (r/f)^2) - 1) at r = 100 f: s = sqrt(10001)
    s = np.sqrt(10001.0)
    assert pwf.soft_l1([100 * f])[0] ** 2 == pytest.approx(2 * f * f * (s - 1.0), rel=8 * EPS)
    assert pwf.soft_l1_slope([100 * f])[0] == pytest.approx(np.sqrt(2 / (s + 1)) * (s + 1) / (2 * s), rel=8 * EPS)
    # lists and integers are taken as floats
    assert pwf.soft_l1([0, 0])[0] == 0.0 and pwf.soft_l1_slope([0])[0] == 1.0


def test_plane_wave_maps_at_an_integer_wave_vector():
    """``k = (2, 3)``: ``q = (k1^2, k1 k2, k2^2) = (4, 6, 9)``; ``z = Z a`` is ``(a1 q, a2 q)`` and ``u = U a`` is
    ``(a1 k1, a2 k2, a1 k2, a2 k1)``; the second wave vector ``(-1, 5)``."""
    k = np.array([[2.0, 3.0], [-1.0, 5.0]])
    Z = pwf.second_gradient_maps(k)
    U = pwf.velocity_gradient_maps(k)
    assert Z.shape == (2, 6, 2) and U.shape == (2, 4, 2)
    a = np.array([7.0, -2.0])
    assert np.array_equal(Z[0] @ a, [28.0, 42.0, 63.0, -8.0, -12.0, -18.0])
    assert np.array_equal(Z[1] @ a, [7.0, -35.0, 175.0, -2.0, 10.0, -50.0])
    assert np.array_equal(U[0] @ a, [14.0, -6.0, 21.0, -4.0])
    assert np.array_equal(U[1] @ a, [-7.0, -10.0, 35.0, 2.0])
    # z is the reduced form of v_ijk = a_i k_j k_k
    v = np.array([a[i] * k[0, j] * k[0, kk] for i, j, kk in TRIPLES])
    assert np.array_equal(pwf.E @ (Z[0] @ a), v)


def test_quadratic_maps_by_index_sums():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(3, 4, 2))
    T = rng.normal(size=(4, 4))
    T = T + T.T
    want = np.zeros((3, 2, 2))
    for m in range(3):
        for i in range(2):
            for l in range(2):
                want[m, i, l] = sum(X[m, p, i] * T[p, q] * X[m, q, l] for p in range(4) for q in range(4))
    # sums of 16 products of numbers of order one
    assert np.max(np.abs(pwf.quadratic_maps(X, T) - want)) <= 16 * 8 * EPS * np.max(np.abs(T))


def test_factor_from_its_lower_triangle():
    """``theta = (1, 2, 3)``, ``n = 2``: ``R = [[1, 0], [2, 3]]``, ``s R R^T = s [[1, 2], [2, 13]]``; ``n = 3`` fills
    the rows in numpy's ``tril_indices`` order."""
    R, T = pwf.from_factor(np.array([1.0, 2.0, 3.0]), 2, 0.5)
    assert np.array_equal(R, [[1.0, 0.0], [2.0, 3.0]])
    assert np.array_equal(T, [[0.5, 1.0], [1.0, 6.5]])
    R, T = pwf.from_factor(np.arange(1.0, 7.0), 3, 1.0)
    assert np.array_equal(R, [[1.0, 0.0, 0.0], [2.0, 3.0, 0.0], [4.0, 5.0, 6.0]])
    assert np.array_equal(T, R @ R.T)


def test_cholesky_gradient_by_hand_and_by_central_differences():
    """``f(R) = z.(s R R^T).z = s |R^T z|^2``: ``df/dR_pq = 2 s z_p (R^T z)_q``.  For ``R = [[1, 0], [2, 3]]``,
    ``z = (1, -1)``, ``s = 2``: ``R^T z = (-1, -3)``, so at (0, 0), (1, 0), (1, 1): ``(-4, 4, 12)``."""
    R = np.array([[1.0, 0.0], [2.0, 3.0]])
    assert np.array_equal(pwf.cholesky_gradient(np.array([1.0, -1.0]), R, 2.0), [-4.0, 4.0, 12.0])
    # a batch [2, 3] of vectors against central differences of s |R^T z|^2 (a quadratic: only round-off)
    rng = np.random.default_rng(3)
    n, s = 3, 0.7
    R = np.tril(rng.normal(size=(n, n)))
    z = rng.normal(size=(2, 3, n))
    got = pwf.cholesky_gradient(z, R, s)
    assert got.shape == (2, 3, 6)
    h = 1e-3
    for t, (p, q) in enumerate(zip(*np.tril_indices(n))):
        dR = np.zeros((n, n))
        dR[p, q] = h
        f = lambda RR: s * np.sum((z @ RR) ** 2, axis=-1)
        fd = (f(R + dR) - f(R - dR)) / (2 * h)
        assert np.max(np.abs(got[..., t] - fd)) <= 100 * EPS * np.max(np.abs(f(R))) / h


def test_eigenpairs_of_two_by_two_problems():
    """Diagonal ``K = diag(1, 4)``, ``M = I``: for ``lambda = 1`` row 0 of ``K - lambda M`` vanishes and the null
    vector comes from row 1 (``(3, 0)`` normalised: ``(1, 0)``); for ``lambda = 4`` from row 0 (``(0, -3)``:
    ``(0, -1)``).  A full pair: ``K = [[2, 1], [1, 2]]``, ``M = diag(1, 4)``: ``det(K - lambda M) = 4 lambda^2
    - 10 lambda + 3``, ``lambda = (5 -+ sqrt(13)) / 4``, null vectors ``(1, lambda - 2)`` scaled to ``a.M.a = 1``."""
    K = np.diag([1.0, 4.0])[None]
    M = np.eye(2)[None]
    a = pwf.eigenpairs_2x2(K, M, np.array([[1.0, 4.0]]))
    assert np.array_equal(a[0], [[1.0, 0.0], [0.0, -1.0]])
    K = np.array([[[2.0, 1.0], [1.0, 2.0]]])
    M = np.diag([1.0, 4.0])[None]
    lam = (5.0 + np.array([-1.0, 1.0]) * np.sqrt(13.0)) / 4.0
    a = pwf.eigenpairs_2x2(np.repeat(K, 2, axis=0), np.repeat(M, 2, axis=0), np.stack([lam, lam]))
    assert a.shape == (2, 2, 2)
    for b in range(2):
        v = np.array([1.0, lam[b] - 2.0])
        v /= np.sqrt(v @ M[0] @ v)
        col = a[0][:, b]
        # a null vector up to its sign (every use of a is quadratic in it); entries of order one: a few eps
        assert min(np.max(np.abs(col - v)), np.max(np.abs(col + v))) <= 8 * EPS
        assert np.max(np.abs(a[1][:, b] - col)) == 0.0
    # a mass metric that is not the identity: a.M.a = 1 for every column
    rng = np.random.default_rng(4)
    X = rng.normal(size=(5, 2, 2))
    K = X @ np.swapaxes(X, 1, 2)
    Y = rng.normal(size=(5, 2, 2))
    M = np.eye(2) + 0.3 * Y @ np.swapaxes(Y, 1, 2)
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real, axis=-1)
    a = pwf.eigenpairs_2x2(K, M, lam)
    norms = np.einsum("mib,mij,mjb->mb", a, M, a)
    assert np.max(np.abs(norms - 1.0)) <= 16 * EPS
    res = np.einsum("mij,mjb->mib", K, a) - np.einsum("mij,mjb->mib", M, a) * lam[:, None, :]
    # the residual of a null vector of a 2x2 matrix built from its own rows: round-off of |K| |a|
    assert np.max(np.abs(res)) <= 1e-12 * np.max(np.abs(K))
