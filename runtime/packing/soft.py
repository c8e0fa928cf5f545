"""Harmonic soft disks (2-D) or spheres (3-D) in a periodic square or cubic box: neighbour list,
forces, stiffness.  The dimension is the number of columns of the positions; every step is
written once over the ``dim`` components (in 2-D exactly the arithmetic of the disk-only
version, so the disk packings are unchanged bit for bit)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grainmech.runtime.packing import kernels

SKIN = 0.3  # neighbour-list skin, in units of the smallest radius (0.6 measured slower in 3-D: larger lists)
NEWTON_SHIFT = 1e-8  # k: added to the stiffness diagonal in Newton steps


def dot_product(a: np.ndarray, b: np.ndarray) -> float:
    """``a . b`` of two flat arrays without BLAS: np.dot / np.vdot start BLAS threads that stall
    for milliseconds on a loaded 2-core machine (measured: L-BFGS 4x slower); einsum is serial."""
    return float(np.einsum("i,i->", a, b))


def list_cutoff(radii: np.ndarray) -> float:
    """The neighbour list's cut-off at ``lam = 0``: the largest contact distance ``2 R_max`` plus the skin
    (``SKIN R_min``); :class:`Soft` lists the pairs within it, and the compiled kernel orders the grains by
    cells of this side (:func:`~grainmech.runtime.packing.jammed.cell_order`)."""
    return 2.0 * float(radii.max()) + SKIN * float(radii.min())


def _norm(comps) -> np.ndarray:
    """``|d|`` from its components (a sequence of ``dim`` arrays): ``np.hypot`` in 2-D (the disk
    packer's arithmetic, kept for bit-identical disk packings), ``sqrt(sum d_k^2)`` in 3-D."""
    if len(comps) == 2:
        return np.hypot(comps[0], comps[1])
    return np.sqrt(sum(c * c for c in comps))


class Soft:
    """Harmonic soft disks or spheres (k = 1) in a square or cubic periodic box of side ``L0 e^lam``.

    Positions ``xt`` [n, dim] (``dim`` = 2: disks, 3: spheres) live in the reference box of side ``L0``; the centres are
    ``e^lam xt``.  With ``lam = 0`` this is the fixed box of side ``L0``; the enthalpy
    relaxation lets ``lam`` vary.  The neighbour list (``cKDTree``, periodic) holds the pairs
    closer than ``R_a + R_b + skin`` and is rebuilt only when a pair could have closed the skin.
    ``kernel``: ``"numpy"`` or ``"numba"`` (:mod:`.kernels`; the same forces, other round-off).
    """

    def __init__(self, radii: np.ndarray, L0: float, dim: int = 2, kernel: str = "numpy"):
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim!r}")
        self.kernel = kernels.resolve(kernel)
        self.R = radii
        self.n = radii.shape[0]
        self.dim = dim
        self.L0 = L0
        self.skin = SKIN * float(radii.min())
        self.sig_max = 2.0 * float(radii.max())
        self.ref = None
        self.rebuilds = self.evals = 0

    def _build(self, xt: np.ndarray, lam: float) -> None:
        L0, e = self.L0, float(np.exp(lam))
        cut = list_cutoff(self.R) / e  # = (sig_max + skin) / e
        if cut >= L0 / 2:
            raise ValueError(f"the cell (side {L0 * e:.4g} mm) is too small for grains of radius "
                             f"{self.R.max()} mm; use more grains")
        m = int(L0 / cut)
        if self.kernel == "numba" and m >= 3:
            self._build_cells(xt, lam, cut, m)
        else:
            self._build_tree(xt, lam, cut)
        self.ref = (xt.copy(), lam)
        self.rebuilds += 1

    def _build_cells(self, xt: np.ndarray, lam: float, cut: float, m: int) -> None:
        """The compiled cell list (:func:`.kernels.neighbour_list`): the pairs of :meth:`_build_tree`,
        in the same order, without a tree (a tenth of the time at 1e4 grains)."""
        xt = np.ascontiguousarray(xt)
        cap = max(64, 4 * getattr(self, "i", np.empty(0)).size, 8 * self.n)
        while True:
            i, j = np.empty(cap, np.int64), np.empty(cap, np.int64)
            sig, shift = np.empty(cap), np.empty((cap, self.dim))
            k = kernels.neighbour_list(xt, self.L0, cut, self.R, self.skin, float(np.exp(lam)), m, i, j, sig, shift)
            if k >= 0:
                break
            cap *= 2
        self.i, self.j, self.sig, self.shift = i[:k], j[:k], sig[:k], np.ascontiguousarray(shift[:k])
        self._ij = np.concatenate([self.j, self.i])

    def _build_tree(self, xt: np.ndarray, lam: float, cut: float) -> None:
        from scipy.spatial import cKDTree

        L0, e = self.L0, float(np.exp(lam))
        xw = np.mod(xt, L0)
        xw[xw >= L0] = 0.0  # np.mod can round up to L0
        pairs = cKDTree(xw, boxsize=L0).query_pairs(cut, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d = xt[j] - xt[i]
        shift = -L0 * np.rint(d / L0)  # image of j nearest to i; fixed until the next rebuild
        d += shift
        sig = self.R[i] + self.R[j]
        keep = np.flatnonzero(e * _norm([d[:, k] for k in range(self.dim)]) < sig + self.skin)
        keep = keep[np.lexsort((j[keep], i[keep]))]  # deterministic order of the list
        self.i, self.j, self.sig, self.shift = i[keep], j[keep], sig[keep], shift[keep]
        self._ij = np.concatenate([self.j, self.i])  # bincount targets: +f on j, -f on i

    def _check(self, xt: np.ndarray, lam: float) -> None:
        """Rebuild the list if a pair outside it may overlap now: it was >= sigma + skin apart at
        the build, so it can touch only if the box shrank by the skin or two grains approached
        each other by the rest of it."""
        if self.ref is None:
            self._build(xt, lam)
            return
        x0, lam0 = self.ref
        s = float(np.exp(lam - lam0))
        # two grains approach each other by at most twice the largest displacement of a grain.  In
        # 2-D that displacement is bounded by sqrt(2) max|dx_k| (the disk packer's rule, kept: the
        # rebuilds decide the list's layout, and so the round-off of sums over it, so a tighter
        # bound changes the disk packings' bits); in 3-D it is the largest norm itself, which
        # rebuilt the list 227 times instead of 361 in a quench of 3000 spheres (60 s instead of 85 s)
        if self.kernel == "numba":  # the displacement norm in 2-D too (these packings' bits are new anyway)
            moved = 2.0 * kernels.max_move(xt, x0) * float(np.exp(lam))
        elif self.dim == 2:
            dx = xt - x0
            moved = 2.0 * np.sqrt(2.0) * float(np.max(np.abs(dx))) * float(np.exp(lam))
        else:
            dx = xt - x0
            moved = 2.0 * float(np.sqrt(np.max(np.einsum("ij,ij->i", dx, dx)))) * float(np.exp(lam))
        if min(s - 1.0, 0.0) * self.sig_max + s * self.skin - moved <= 0.0:
            self._build(xt, lam)

    def pairs(self, xt: np.ndarray, lam: float = 0.0):
        """Overlapping pairs: ``i, j`` [m], ``d = x_j - x_i`` (nearest image, real units) [m, dim],
        ``r``, ``delta = sigma - r > 0`` and ``sigma = R_i + R_j`` [m]."""
        self._check(xt, lam)
        d = xt[self.j] - xt[self.i]
        d += self.shift
        if lam != 0.0:
            d *= np.exp(lam)
        r = _norm([d[:, k] for k in range(self.dim)])
        delta = self.sig - r
        m = np.flatnonzero(delta > 0)
        return self.i[m], self.j[m], d[m], r[m], delta[m], self.sig[m]

    def forces(self, xt: np.ndarray, lam: float = 0.0):
        """Net forces ``F`` [n, dim] (``F_j = sum k delta n``, ``n`` from i to j), overlaps ``delta``
        and ``sigma`` of the touching pairs, and the virial ``sum delta r`` (= ``sum f . l``).

        The hot path: over the whole neighbour list with ``max(delta, 0)`` as weights (about 1.25
        pairs per contact), per component on contiguous arrays, one ``bincount`` per component."""
        self.evals += 1
        self._check(xt, lam)
        e = float(np.exp(lam))
        i, j = self.i, self.j
        comps = []
        for k in range(self.dim):
            dk = xt[j, k] - xt[i, k]
            dk += self.shift[:, k]
            if lam != 0.0:
                dk *= e
            comps.append(dk)
        r = _norm(comps)
        delta = self.sig - r
        np.maximum(delta, 0.0, out=delta)
        w = delta / r
        ij = self._ij
        F = np.empty((self.n, self.dim))
        for k, dk in enumerate(comps):
            F[:, k] = np.bincount(ij, weights=np.concatenate([dk * w, -dk * w]), minlength=self.n)
        m = delta > 0
        return F, delta[m], self.sig[m], dot_product(delta, r)

    def evaluate(self, xt: np.ndarray, lam: float = 0.0):
        """``(F, state, virial)``: the net forces [n, dim], the :class:`_State` of the touching pairs and
        ``sum delta r``; with the numba kernel in one compiled pass over the neighbour list."""
        if self.kernel == "numpy":
            F, delta, sig, virial = self.forces(xt, lam)
            return F, soft_state(F, delta, sig), virial
        self.evals += 1
        self._check(xt, lam)
        F = np.empty((self.n, self.dim))
        nc, energy, mean_d, mean_rel, max_rel, fmax, virial = kernels.contact_forces(
            xt, self.i, self.j, self.shift, self.sig, float(np.exp(lam)), F)
        if nc == 0:
            return F, _State(F, 0.0, 0.0, 0.0, 0.0), 0.0
        return F, _State(F, energy, fmax / mean_d, mean_rel, max_rel), virial

    def hessian(self, xt: np.ndarray, lam: float = 0.0, *, gauss_newton: bool = False,
                shift: float = NEWTON_SHIFT):
        """Stiffness ``d^2 U / dxt dxt`` [dim n, dim n] (csc), rows ``dim a + c`` for grain a, component c.

        Contact block ``k (n n - (delta / r)(I - n n))`` [dim, dim] times ``e^(2 lam)`` (the chain rule of
        ``x = e^lam xt``); with ``gauss_newton`` only its first term ``k n n``, which is positive
        semi-definite everywhere (the preconditioner of the finish, :mod:`.precondition`).  ``shift`` is added
        to the diagonal: it lifts the translations and the rattlers' null modes."""
        import scipy.sparse as sp

        dim = self.dim
        i, j, d, r, delta, _ = self.pairs(xt, lam)
        nv = [d[:, k] / r for k in range(dim)]
        t = np.zeros_like(r) if gauss_newton else delta / r
        e2 = float(np.exp(2.0 * lam))
        K = [[e2 * ((nv[a] * nv[a] - t * (1 - nv[a] * nv[a])) if a == b else nv[a] * nv[b] * (1 + t))
              for b in range(dim)] for a in range(dim)]
        rows, cols, vals = [], [], []
        for p, q, sgn in ((dim * i, dim * i, 1.0), (dim * j, dim * j, 1.0), (dim * i, dim * j, -1.0),
                          (dim * j, dim * i, -1.0)):
            for a in range(dim):
                for b in range(dim):
                    rows.append(p + a)
                    cols.append(q + b)
                    vals.append(sgn * K[a][b])
        n2 = dim * self.n
        rows.append(np.arange(n2))
        cols.append(np.arange(n2))
        vals.append(np.full(n2, shift))
        return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n2, n2))


@dataclass
class _State:
    F: np.ndarray
    energy: float
    residual: float  # max |F_i| / mean contact force
    overlap: float  # mean delta / sigma over touching pairs
    overlap_max: float


def soft_state(F: np.ndarray, delta: np.ndarray, sig: np.ndarray) -> _State:
    if delta.size == 0:
        return _State(F, 0.0, 0.0, 0.0, 0.0)
    rel = delta / sig
    fmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", F, F))))
    return _State(F, 0.5 * dot_product(delta, delta), fmax / float(delta.mean()), float(rel.mean()), float(rel.max()))

