"""Compiled kernels of the packer's hot path (numba, optional): the contact forces with the state
of the packing in one pass, the L-BFGS two-loop recursion, dot products and the neighbour-list
displacement test.

The first-order loops of the packer spend tens of thousands of iterations near jamming (31 000
in the pressure stage of 4608 disks at overlap 1e-4), each a force evaluation and an L-BFGS
direction over a few thousand grains: small numpy calls whose overhead, not their arithmetic,
set the time (docs/packing.md, "Where the time goes").  These kernels do the same arithmetic in
one compiled loop per step.  They are serial, and only the dot product has a fast-math flag
(reassociation, whose order is fixed when it is compiled for the CPU), so they are deterministic:
the same seed gives the same packing bit for bit on one machine, but not the same bits as the
numpy path (other summation orders), so a packing is reproducible from its seed and its kernel
(``kernel=`` of :func:`~grainmech.runtime.packing.tridisperse` and :func:`~grainmech.runtime.packing.spheres`).

``numba`` is the optional extra ``grainmech[fast-packing]``.  The packer's default is the numpy
path (``kernel="numpy"``: the packings of Tables 2-4 stay as they were); ``kernel="auto"`` takes
numba where it is installed and the numpy path otherwise.
"""

from __future__ import annotations

import importlib.util

import numpy as np

# numba is found, not imported: importing it costs ~1 s, and only kernel="numba" needs it (the kernels are
# compiled on first use, :func:`__getattr__`)
HAVE_NUMBA = importlib.util.find_spec("numba") is not None
KERNELS = ("auto", "numba", "numpy")  #: values of ``kernel=``


def resolve(kernel: str) -> str:
    """``"numba"`` or ``"numpy"`` for a ``kernel=`` value (``"auto"``: numba where installed)."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    if kernel == "auto":
        return "numba" if HAVE_NUMBA else "numpy"
    if kernel == "numba" and not HAVE_NUMBA:
        raise ValueError("kernel='numba' needs the optional dependency numba (pip install 'grainmech[fast-packing]')")
    return kernel


def _dot_py(a, b):
    """``a . b`` [n], compiled with reassociation allowed (and only that: ``fastmath={"reassoc"}``, no
    assumption about NaN or infinity), so that LLVM vectorises the sum: 2-3x faster than the four scalar
    accumulators it replaced at 9 216 unknowns (docs/packing.md, "Kernels").  The vector width is fixed
    when the kernel is compiled for this machine's CPU, so the order of the sum, and with it every packing
    of the kernel, is the same bit for bit from run to run on one machine."""
    s = 0.0
    for k in range(a.shape[0]):
        s += a[k] * b[k]
    return s


def _absmax_py(a):
    m = 0.0
    for k in range(a.shape[0]):
        v = abs(a[k])
        if v > m:
            m = v
    return m


def _forces_py(x, i, j, shift, sig, e, F):
    """Net forces ``F`` [n, dim] (overwritten) of the listed pairs at centres ``e x`` [n, dim], and
    ``(contacts, energy, mean delta, mean delta / sigma, max delta / sigma, max |F_a|, virial)``:
    the quantities of ``soft._state`` and ``sum delta r`` in one pass (``f = k delta n``, k = 1).
    The components are scalars (``dz = 0`` in 2-D), so the pair loop keeps them in registers."""
    n, dim = x.shape
    three = dim == 3
    F[:] = 0.0
    nc = 0
    s_d = s_d2 = s_rel = vir = 0.0
    rel_max = 0.0
    dz = 0.0
    for p in range(i.shape[0]):
        a = i[p]
        b = j[p]
        dx = (x[b, 0] - x[a, 0] + shift[p, 0]) * e
        dy = (x[b, 1] - x[a, 1] + shift[p, 1]) * e
        if three:
            dz = (x[b, 2] - x[a, 2] + shift[p, 2]) * e
        r = np.sqrt(dx * dx + dy * dy + dz * dz)
        delta = sig[p] - r
        if delta > 0.0:
            w = delta / r
            F[b, 0] += dx * w
            F[a, 0] -= dx * w
            F[b, 1] += dy * w
            F[a, 1] -= dy * w
            if three:
                F[b, 2] += dz * w
                F[a, 2] -= dz * w
            nc += 1
            s_d += delta
            s_d2 += delta * delta
            rel = delta / sig[p]
            s_rel += rel
            rel_max = max(rel, rel_max)
            vir += delta * r
    f2max = 0.0
    for a in range(n):
        f2 = F[a, 0] * F[a, 0] + F[a, 1] * F[a, 1]
        if three:
            f2 += F[a, 2] * F[a, 2]
        f2max = max(f2, f2max)
    if nc == 0:
        return 0, 0.0, 0.0, 0.0, 0.0, np.sqrt(f2max), 0.0
    return nc, 0.5 * s_d2, s_d / nc, s_rel / nc, rel_max, np.sqrt(f2max), vir


def _max_move_py(x, x0):
    """Largest displacement norm ``max_a |x_a - x0_a|`` of [n, dim] positions."""
    n, dim = x.shape
    m = 0.0
    for a in range(n):
        s = 0.0
        for c in range(dim):
            v = x[a, c] - x0[a, c]
            s += v * v
        if s > m:
            m = s
    return np.sqrt(m)


def _two_loop_first_py(q, S, Y, ZS, head, count, alphas):
    """First loop of the L-BFGS recursion (Nocedal & Wright 2006, Alg. 7.4) on ``q`` in place, newest
    pair first; pairs in the ring ``S, Y`` [memory, n] ending before slot ``head``."""
    m = S.shape[0]
    for k in range(count):
        s = (head - 1 - k) % m
        a = _dot(S[s], q) / ZS[s]
        alphas[k] = a
        ys = Y[s]
        for t in range(q.shape[0]):
            q[t] -= a * ys[t]


def _two_loop_second_py(q, S, Y, ZS, head, count, alphas):
    """Second loop of the recursion on ``q`` in place, oldest pair first."""
    m = S.shape[0]
    for k in range(count - 1, -1, -1):
        s = (head - 1 - k) % m
        b = alphas[k] - _dot(Y[s], q) / ZS[s]
        ss = S[s]
        for t in range(q.shape[0]):
            q[t] += b * ss[t]


def _direction_py(g, S, Y, ZS, head, count, alphas, p):
    """``p = -H g`` [n] by the two-loop recursion with the scalar initial inverse Hessian
    ``s.z / z.z`` of the newest pair (0.25 = 1 / (4 k) without pairs); returns ``g . p``."""
    for t in range(g.shape[0]):
        p[t] = g[t]
    _two_loop_first(p, S, Y, ZS, head, count, alphas)
    if count > 0:
        s = (head - 1) % S.shape[0]
        gamma = ZS[s] / _dot(Y[s], Y[s])
    else:
        gamma = 0.25
    for t in range(p.shape[0]):
        p[t] *= gamma
    _two_loop_second(p, S, Y, ZS, head, count, alphas)
    for t in range(p.shape[0]):
        p[t] = -p[t]
    return _dot(g, p)


def _store_pair_py(t, p, gn, g, s, z):
    """The L-BFGS pair of a step: ``s = t p``, ``z = gn - g`` (rows of the ring, [n]) in one pass, and
    ``s . z`` by :func:`_dot` of the stored rows (the value the recursion computes from them)."""
    for k in range(p.shape[0]):
        s[k] = t * p[k]
        z[k] = gn[k] - g[k]
    return _dot(s, z)


def _offsets_py(keys, count, nbins):
    """[nbins + 1] the first index of each bin in a counting sort of ``keys[:count]`` (values in [0, nbins))."""
    start = np.zeros(nbins + 1, np.int64)
    for t in range(count):
        start[keys[t] + 1] += 1
    for c in range(nbins):
        start[c + 1] += start[c]
    return start


def _neighbour_list_py(xt, L0, cut, R, skin, e, m, out_i, out_j, out_sig, out_shift):
    """The neighbour list by a cell list, for ``soft._Soft``: pairs ``i < j`` with ``e |d| < R_i + R_j +
    skin``, ``d = x_j - x_i + shift`` at the nearest image (``shift = -L0 rint((x_j - x_i) / L0)``,
    as the numpy path computes it), sorted by ``(i, j)``.

    ``m`` >= 3 cells per side of length ``L0 / m >= cut`` (every pair closer than ``cut`` is in
    adjacent cells); positions ``xt`` [n, dim] of the reference box, not necessarily wrapped.
    Each pair of cells is visited once (a cell with itself and with the 13 (3-D) or 4 (2-D)
    neighbours of the forward half of the stencil; for ``m >= 3`` no two offsets name the same
    cell), so each candidate pair is tested once, in the orientation ``i < j``; the pairs are then
    sorted by ``i`` (counting sort) and by ``j`` within each ``i`` (a few per grain).  Half the
    distance tests of a sweep over all 3^dim neighbours per grain, and no sorted insertion of
    every candidate: 2-3x faster at 3 000-1e5 grains (docs/packing.md), the same list.
    Writes into ``out_*`` (capacity ``out_i.size``) and returns the number of pairs, or -1 when
    the capacity is too small."""
    n, dim = xt.shape
    h = L0 / m
    ncell = m ** dim
    cell = np.empty(n, np.int64)
    for a in range(n):
        c = 0
        for k in range(dim - 1, -1, -1):
            u = xt[a, k] - L0 * np.floor(xt[a, k] / L0)
            q = int(u / h)
            q = min(max(q, 0), m - 1)
            c = c * m + q
        cell[a] = c
    start = _offsets(cell, n, ncell)
    fill = start[:-1].copy()
    members = np.empty(n, np.int64)
    for a in range(n):
        members[fill[cell[a]]] = a
        fill[cell[a]] += 1
    # the forward half of the offsets -1, 0, 1 per axis: those whose last non-zero component is +1
    half = (3 ** dim - 1) // 2
    stencil = np.empty((half, dim), np.int64)
    o = np.empty(dim, np.int64)
    ns = 0
    for s in range(3 ** dim):
        t = s
        for k in range(dim):
            o[k] = t % 3 - 1
            t //= 3
        last = 0
        for k in range(dim):
            if o[k] != 0:
                last = o[k]
        if last > 0:
            for k in range(dim):
                stencil[ns, k] = o[k]
            ns += 1
    cap = out_i.shape[0]
    ti = np.empty(cap, np.int64)  # the pairs in the order found
    tj = np.empty(cap, np.int64)
    q = np.empty(dim, np.int64)
    count = 0
    # the candidate test without a division or a square root per pair: the image by a product with
    # 1 / L0 (it differs from the quotient's only where a component is L0 / 2 away, beyond the
    # cut-off either way), and the squared distance against a bound loose by 1e-9, so that the exact
    # test below runs on the few pairs near the cut-off only and decides as before: the same list
    inv = 1.0 / L0
    e2 = e * e
    # the distance is the same bits in either orientation (x_b - x_a = -(x_a - x_b) exactly, and rint is odd),
    # so each candidate is measured from the grain of the outer loop, whose coordinates and radius are
    # loaded once, and oriented i < j when it is kept.  The cells are counted off digit by digit and the
    # neighbour's index wrapped by a comparison: no integer division per cell
    three = dim == 3
    for k in range(dim):
        q[k] = 0
    for c0 in range(ncell):
        for s in range(-1, half):  # s = -1: the cell with itself
            c2 = c0
            if s >= 0:
                c2 = 0
                for k in range(dim - 1, -1, -1):
                    v = q[k] + stencil[s, k]
                    if v >= m:
                        v -= m
                    elif v < 0:
                        v += m
                    c2 = c2 * m + v
            for p in range(start[c0], start[c0 + 1]):
                ap = members[p]
                xa0, xa1 = xt[ap, 0], xt[ap, 1]
                xa2 = xt[ap, 2] if three else 0.0
                ra = R[ap] + skin
                w0 = p + 1 if s < 0 else start[c2]
                for w in range(w0, start[c2 + 1]):
                    bw = members[w]
                    d0 = xt[bw, 0] - xa0
                    d0 -= L0 * np.rint(d0 * inv)
                    d1 = xt[bw, 1] - xa1
                    d1 -= L0 * np.rint(d1 * inv)
                    r2 = d0 * d0 + d1 * d1
                    if three:
                        d2 = xt[bw, 2] - xa2
                        d2 -= L0 * np.rint(d2 * inv)
                        r2 += d2 * d2
                    s2 = ra + R[bw]
                    if e2 * r2 < s2 * s2 * (1.0 + 1e-9):
                        a, b = min(ap, bw), max(ap, bw)
                        s2 = R[a] + R[b] + skin  # summed again in the list's order: the exact test's bits
                        if e * np.sqrt(r2) < s2:
                            if count >= cap:
                                return -1
                            ti[count] = a
                            tj[count] = b
                            count += 1
        k = 0  # the next cell: q counts c0 in base m, the first axis fastest
        q[0] += 1
        while k < dim - 1 and q[k] == m:
            q[k] = 0
            k += 1
            q[k] += 1
    # by i (counting sort), by j within each i (insertion into runs of a few pairs): the tree's order
    off = _offsets(ti, count, n)
    end = off[:-1].copy()
    for t in range(count):
        a, b = ti[t], tj[t]
        u = end[a]
        while u > off[a] and out_j[u - 1] > b:
            out_j[u] = out_j[u - 1]
            u -= 1
        out_j[u] = b
        end[a] += 1
    for a in range(n):
        for u in range(off[a], off[a + 1]):
            b = out_j[u]
            out_i[u] = a
            out_sig[u] = R[a] + R[b]
            for k in range(dim):
                out_shift[u, k] = -L0 * np.rint((xt[b, k] - xt[a, k]) / L0)
    return count


#: the compiled kernels, by public name, and the plain functions they are compiled from (public: the tests run the
#: plain functions themselves, which is what numba compiles)
SOURCES = {"absmax": _absmax_py, "contact_forces": _forces_py, "max_move": _max_move_py,
            "neighbour_list": _neighbour_list_py, "direction": _direction_py, "store_pair": _store_pair_py}
#: the helpers the kernels call by these global names, and their plain functions
HELPERS = {"_dot": _dot_py, "_offsets": _offsets_py, "_two_loop_first": _two_loop_first_py,
            "_two_loop_second": _two_loop_second_py}
#: the one kernel compiled with a fast-math flag: reassociation, which lets its sum vectorise (:func:`_dot_py`)
_FASTMATH = {"_dot": {"reassoc"}}
#: the plain helpers stand in until compilation (the plain functions above call them by these names)
_dot, _offsets, _two_loop_first, _two_loop_second = _dot_py, _offsets_py, _two_loop_first_py, _two_loop_second_py


def _compile() -> None:
    """Import numba and compile every kernel (the helpers first: numba binds the globals a kernel calls when it
    compiles it)."""
    if not HAVE_NUMBA:
        raise ValueError("kernel='numba' needs the optional dependency numba (pip install 'grainmech[fast-packing]')")
    import numba

    g = globals()
    for name, f in {**HELPERS, **SOURCES}.items():
        g[name] = numba.njit(cache=True, nogil=True, fastmath=_FASTMATH.get(name, False))(f)
    g["dot"], g["two_loop_first"], g["two_loop_second"] = g["_dot"], g["_two_loop_first"], g["_two_loop_second"]


def __getattr__(name: str):
    """``kernels.dot``, ``kernels.contact_forces``, ...: compiled on first access (PEP 562)."""
    if name in SOURCES or name in ("dot", "two_loop_first", "two_loop_second"):
        _compile()
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
