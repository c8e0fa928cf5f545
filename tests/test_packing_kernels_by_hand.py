"""``runtime/packing/kernels.py`` by hand: the plain functions the compiled kernels are made from, run as Python.

numba compiles these same functions (``kernel="numba"``); without numba the suite never runs them, since the
packer's default is the numpy path.  Each is checked here on small inputs against a reference written in the
test: forces and the packing's state summed pair by pair, the L-BFGS direction from the dense inverse-Hessian
update (Nocedal & Wright 2006, eq. 6.17), the neighbour list by testing every pair at its nearest image.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from grainmech.runtime.packing import kernels as K

#: the plain functions numba compiles, by the names the module gives them
PLAIN = {**K.HELPERS, **K.SOURCES}
dot, absmax, max_move, store_pair = PLAIN["_dot"], PLAIN["absmax"], PLAIN["max_move"], PLAIN["store_pair"]
offsets, contact_forces, direction, neighbour_list = (PLAIN["_offsets"], PLAIN["contact_forces"], PLAIN["direction"],
                                                      PLAIN["neighbour_list"])


def test_kernel_names_resolve_and_refuse():
    assert K.resolve("numpy") == "numpy"
    assert K.resolve("auto") == ("numba" if K.HAVE_NUMBA else "numpy")
    with pytest.raises(ValueError, match=r"^kernel must be one of \('auto', 'numba', 'numpy'\), got 'gpu'$"):
        K.resolve("gpu")
    if K.HAVE_NUMBA:
        assert K.resolve("numba") == "numba"
    else:
        words = r"^kernel='numba' needs the optional dependency numba \(pip install 'grainmech\[fast-packing\]'\)$"
        with pytest.raises(ValueError, match=words):
            K.resolve("numba")
        with pytest.raises(ValueError, match=words):
            K.contact_forces     # noqa: B018  (compiled on first access)
    if not K.HAVE_NUMBA:
        for name in ("dot", "two_loop_first", "two_loop_second", "direction", "neighbour_list"):
            with pytest.raises(ValueError, match="needs the optional dependency numba"):
                getattr(K, name)
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        K.nothing            # noqa: B018


def test_dot_absmax_max_move_store_pair_and_offsets_by_hand():
    assert dot(np.array([1.0, 2.0, 3.0]), np.array([4.0, -5.0, 6.0])) == 12.0
    assert absmax(np.array([-3.0, 2.0, 1.0])) == 3.0
    assert absmax(np.array([0.5, -0.7])) == 0.7
    assert absmax(np.zeros(0)) == 0.0
    x0 = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    x = x0 + np.array([[0.3, 0.4], [0.0, -0.1], [-0.6, 0.8]])      # moves 0.5, 0.1, 1.0
    assert max_move(x, x0) == pytest.approx(1.0, rel=1e-15)
    assert max_move(x0, x0) == 0.0
    s, z = np.empty(3), np.empty(3)
    sz = store_pair(0.5, np.array([2.0, -4.0, 1.0]), np.array([1.0, 1.0, 1.0]), np.array([0.0, 3.0, -1.0]), s, z)
    np.testing.assert_array_equal(s, [1.0, -2.0, 0.5])
    np.testing.assert_array_equal(z, [1.0, -2.0, 2.0])
    assert sz == 1.0 + 4.0 + 1.0
    # a counting sort of the first three keys (2, 0, 2) into 3 bins: sizes 1, 0, 2
    start = offsets(np.array([2, 0, 2, 1]), 3, 3)
    assert start.dtype == np.int64 and start.tolist() == [0, 1, 1, 3]


def _forces_reference(x, i, j, shift, sig, e):
    """Pair by pair: d = e (x_j - x_i + shift), delta = sig - |d|; a touching pair pushes j by delta d/|d|."""
    F = np.zeros_like(x)
    deltas, rels, rs = [], [], []
    for a, b, sh, s in zip(i, j, shift, sig):
        d = (x[b] - x[a] + sh) * e
        r = np.linalg.norm(d)
        if s - r > 0:
            F[b] += (s - r) * d / r
            F[a] -= (s - r) * d / r
            deltas.append(s - r)
            rels.append((s - r) / s)
            rs.append(r)
    deltas, rels, rs = map(np.array, (deltas, rels, rs))
    fmax = np.max(np.linalg.norm(F, axis=1))
    if not len(deltas):
        return F, (0, 0.0, 0.0, 0.0, 0.0, fmax, 0.0)
    return F, (len(deltas), 0.5 * np.sum(deltas**2), deltas.mean(), rels.mean(), rels.max(), fmax,
               np.sum(deltas * rs))


@pytest.mark.parametrize("dim", [2, 3])
def test_contact_forces_and_state_pair_by_pair(dim):
    rng = np.random.default_rng(dim)
    x = rng.uniform(0, 1, (5, dim))
    i = np.array([0, 0, 1, 2, 3, 1])
    j = np.array([1, 2, 3, 4, 4, 4])
    shift = np.zeros((6, dim))
    shift[2, 0], shift[0, dim - 1] = -1.0, 1.0                     # two touching pairs across the cell
    e = 0.9
    r = np.array([np.linalg.norm((x[b] - x[a] + s) * e) for a, b, s in zip(i, j, shift)])
    sig = r * np.array([1.05, 0.9, 1.2, 1.01, 0.5, 1.3])         # four touching pairs, two apart
    F = np.full_like(x, 7.0)                                      # overwritten
    got = contact_forces(x, i, j, shift, sig, e, F)
    F_ref, state = _forces_reference(x, i, j, shift, sig, e)
    # sums of at most six products of numbers below 2: round-off below 1e-15
    np.testing.assert_allclose(F, F_ref, rtol=0, atol=1e-15)
    assert got[0] == state[0] == 4
    np.testing.assert_allclose(got[1:], state[1:], rtol=1e-13, atol=0)
    # no touching pair: no contacts, zero state, zero forces
    F = np.full_like(x, 7.0)
    assert contact_forces(x, i, j, shift, 0.5 * r, e, F) == (0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert not F.any()


def _inverse_hessian(pairs, gamma, n):
    """H = V^T H V + rho s s^T, V = I - rho y s^T, rho = 1 / y.s, from H_0 = gamma I, oldest pair first."""
    H = gamma * np.eye(n)
    for s, y in pairs:
        rho = 1.0 / (y @ s)
        V = np.eye(n) - rho * np.outer(y, s)
        H = V.T @ H @ V + rho * np.outer(s, s)
    return H


def test_lbfgs_direction_is_minus_the_dense_inverse_hessian_times_the_gradient():
    rng = np.random.default_rng(7)
    n, memory = 5, 4
    A = rng.standard_normal((n, n))
    A = A @ A.T + n * np.eye(n)                                   # y = A s keeps y.s > 0
    S, Y, ZS = np.zeros((memory, n)), np.zeros((memory, n)), np.zeros(memory)
    pairs = []
    head = 0
    for _ in range(8):                                            # eight pairs through a ring of four: it wraps
        s = rng.standard_normal(n)
        y = A @ s
        ZS[head] = store_pair(1.0, s, y, np.zeros(n), S[head], Y[head])
        pairs.append((s, y))
        head = (head + 1) % memory
    g = rng.standard_normal(n)
    for count in (0, 1, 3, 4):
        kept = pairs[len(pairs) - count:] if count else []
        gamma = (kept[-1][1] @ kept[-1][0]) / (kept[-1][1] @ kept[-1][1]) if count else 0.25
        want = -_inverse_hessian(kept, gamma, n) @ g
        p, alphas = np.empty(n), np.empty(memory)
        gp = direction(g, S, Y, ZS, head, count, alphas, p)
        # a handful of rank-two updates of a matrix of condition ~10: round-off of 1e-14 of |p|
        np.testing.assert_allclose(p, want, rtol=0, atol=1e-13 * np.linalg.norm(want))
        assert gp == pytest.approx(g @ want, rel=1e-12)


def _pairs_reference(xt, L0, R, skin, e):
    out = []
    for a, b in itertools.combinations(range(len(xt)), 2):
        d = xt[b] - xt[a]
        d = d - L0 * np.rint(d / L0)
        if e * np.linalg.norm(d) < R[a] + R[b] + skin:
            out.append((a, b, R[a] + R[b], -L0 * np.rint((xt[b] - xt[a]) / L0)))
    return out


def _poison_small_arrays(dim):
    """Leave freed int64 blocks of the stencil's size holding 2^40 in numpy's cache of small allocations, so that a
    stencil row the kernel leaves unwritten (``np.empty``) is an absurd offset, not an earlier call's valid one."""
    blocks = [np.full(((3**dim - 1) // 2, dim), 2**40, np.int64) for _ in range(16)]
    del blocks


@pytest.mark.parametrize("dim, n, m, e, L0, radii", [
    (2, 70, 4, 1.1, 2.0, (0.08, 0.17)), (3, 90, 3, 1.1, 2.0, (0.08, 0.17)), (2, 40, 5, 1.1, 2.0, (0.08, 0.17)),
    (2, 60, 4, 0.9, 2.0, (0.08, 0.17)), (3, 70, 3, 0.9, 2.0, (0.08, 0.17)),
    (2, 50, 4, 1.1, 8.0, (0.5, 0.9)), (3, 60, 3, 1.1, 8.0, (0.5, 1.2)),       # cells longer than 1 mm, sums > 1
    (2, 60, 4, 1.1, 0.5, (0.02, 0.04)),                                       # a box shorter than 1 mm
])
def test_neighbour_list_is_every_pair_within_reach_at_its_nearest_image(dim, n, m, e, L0, radii):
    rng = np.random.default_rng(10 * dim + m)
    skin = 0.05
    R = rng.uniform(*radii, n)
    # positions of the reference box, not wrapped: some below 0 and above L0, and one a hair below 0, whose wrapped
    # coordinate rounds to L0 itself (the last cell, not one past it)
    xt = rng.uniform(-0.25 * L0, 1.25 * L0, (n, dim))
    xt[0, 0], xt[0, 1] = -1e-17, 0.95 * L0
    assert L0 / m >= (2 * R.max() + skin) / e                     # the kernel's requirement on the cells
    ref = _pairs_reference(xt, L0, R, skin, e)
    cap = len(ref) + 5
    out_i, out_j = np.full(cap, -1, np.int64), np.full(cap, -1, np.int64)
    out_sig, out_shift = np.zeros(cap), np.zeros((cap, dim))
    _poison_small_arrays(dim)
    count = neighbour_list(xt, L0, L0 / m, R, skin, e, m, out_i, out_j, out_sig, out_shift)
    assert count == len(ref) > 20
    assert list(zip(out_i[:count].tolist(), out_j[:count].tolist())) == [(a, b) for a, b, _, _ in ref]
    np.testing.assert_array_equal(out_sig[:count], [s for _, _, s, _ in ref])
    np.testing.assert_array_equal(out_shift[:count], [sh for _, _, _, sh in ref])
    # too small a capacity: -1
    small = len(ref) - 1
    args = (np.zeros(small, np.int64), np.zeros(small, np.int64), np.zeros(small), np.zeros((small, dim)))
    assert neighbour_list(xt, L0, L0 / m, R, skin, e, m, *args) == -1


def test_neighbour_list_keeps_a_pair_just_inside_the_cut_off():
    # two grains 1e-10 (relative) inside the reach R_1 + R_2 + skin: the loose squared test must not drop them
    L0, skin, e, R = 2.0, 0.05, 1.0, np.array([0.1, 0.12, 0.1])
    reach = R[0] + R[1] + skin
    xt = np.array([[0.3, 0.5], [0.3 + reach * (1 - 1e-10), 0.5], [1.3, 1.5]])
    out = (np.zeros(4, np.int64), np.zeros(4, np.int64), np.zeros(4), np.zeros((4, 2)))
    _poison_small_arrays(2)
    assert neighbour_list(xt, L0, 0.5, R, skin, e, 4, *out) == 1
    assert (out[0][0], out[1][0]) == (0, 1)


def test_compile_binds_every_kernel_with_its_flags(monkeypatch):
    # what numba is asked for, with a stand-in numba whose njit records its flags and returns the plain function
    # (so the check runs with or without numba, and under mutation testing, whose rewritten functions numba could
    # not compile): every helper before the kernels that call it, cached, without the GIL, fast-math only for
    # the dot product (reassociation), each bound under its public name, dot and the two-loop halves too
    import sys
    import types

    calls = []

    def njit(**flags):
        def bind(f):
            calls.append((f, flags))
            return f
        return bind

    monkeypatch.setitem(sys.modules, "numba", types.SimpleNamespace(njit=njit))
    monkeypatch.setattr(K, "HAVE_NUMBA", True)
    names = [*K.HELPERS, *K.SOURCES, "dot", "two_loop_first", "two_loop_second"]
    g = vars(K)
    before = {n: g[n] for n in names if n in g}
    try:
        for n in names:
            g.pop(n, None)
        assert K.contact_forces is K.SOURCES["contact_forces"]  # compiled on first access
        plain = {**K.HELPERS, **K.SOURCES}
        assert [f for f, _ in calls] == list(plain.values())
        assert list(plain)[:4] == ["_dot", "_offsets", "_two_loop_first", "_two_loop_second"]
        for (f, flags), name in zip(calls, plain):
            want = {"reassoc"} if name == "_dot" else False
            assert flags == {"cache": True, "nogil": True, "fastmath": want}, name
            assert g[name] is f
        assert K.dot is K.HELPERS["_dot"] and K.two_loop_first is K.HELPERS["_two_loop_first"]
        assert K.two_loop_second is K.HELPERS["_two_loop_second"]
        for name in K.SOURCES:
            assert getattr(K, name) is K.SOURCES[name]
    finally:
        for n in names:
            if n in before:
                g[n] = before[n]
            else:
                g.pop(n, None)
    # without numba the first access names the extra
    monkeypatch.setattr(K, "HAVE_NUMBA", False)
    g.pop("direction", None)
    try:
        with pytest.raises(ValueError, match=r"^kernel='numba' needs the optional dependency numba \(pip install "
                                             r"'grainmech\[fast-packing\]'\)$"):
            K.direction  # noqa: B018
    finally:
        if "direction" in before:
            g["direction"] = before["direction"]
