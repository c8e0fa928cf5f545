"""Harmonic soft disks in a periodic square box: neighbour list, forces, stiffness."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SKIN = 0.3  # neighbour-list skin, in units of the smallest radius
NEWTON_SHIFT = 1e-8  # k: added to the stiffness diagonal in Newton steps


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """``a . b`` of two flat arrays without BLAS: np.dot / np.vdot start BLAS threads that stall
    for milliseconds on a loaded 2-core machine (measured: L-BFGS 4x slower); einsum is serial."""
    return float(np.einsum("i,i->", a, b))


class _Soft:
    """Harmonic soft disks (k = 1) in a square periodic box of side ``L0 e^lam``.

    Positions ``xt`` [n, 2] live in the reference box of side ``L0``; the centres are
    ``e^lam xt``.  With ``lam = 0`` this is the fixed box of side ``L0``; the enthalpy
    relaxation lets ``lam`` vary.  The neighbour list (``cKDTree``, periodic) holds the pairs
    closer than ``R_a + R_b + skin`` and is rebuilt only when a pair could have closed the skin.
    """

    def __init__(self, radii: np.ndarray, L0: float):
        self.R = radii
        self.n = radii.shape[0]
        self.L0 = L0
        self.skin = SKIN * float(radii.min())
        self.sig_max = 2.0 * float(radii.max())
        self.ref = None
        self.rebuilds = self.evals = 0

    def _build(self, xt: np.ndarray, lam: float) -> None:
        from scipy.spatial import cKDTree

        L0, e = self.L0, float(np.exp(lam))
        cut = (self.sig_max + self.skin) / e
        if cut >= L0 / 2:
            raise ValueError(f"the cell (side {L0 * e:.4g} mm) is too small for disks of radius "
                             f"{self.R.max()} mm; use more grains")
        xw = np.mod(xt, L0)
        xw[xw >= L0] = 0.0  # np.mod can round up to L0
        pairs = cKDTree(xw, boxsize=L0).query_pairs(cut, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d = xt[j] - xt[i]
        shift = -L0 * np.rint(d / L0)  # image of j nearest to i; fixed until the next rebuild
        d += shift
        sig = self.R[i] + self.R[j]
        keep = np.flatnonzero(e * np.hypot(d[:, 0], d[:, 1]) < sig + self.skin)
        keep = keep[np.lexsort((j[keep], i[keep]))]  # deterministic order of the list
        self.i, self.j, self.sig, self.shift = i[keep], j[keep], sig[keep], shift[keep]
        self._ij = np.concatenate([self.j, self.i])  # bincount targets: +f on j, -f on i
        self.ref = (xt.copy(), lam)
        self.rebuilds += 1

    def _check(self, xt: np.ndarray, lam: float) -> None:
        """Rebuild the list if a pair outside it may overlap now: it was >= sigma + skin apart at
        the build, so it can touch only if the box shrank by the skin or two grains approached
        each other by the rest of it."""
        if self.ref is None:
            self._build(xt, lam)
            return
        x0, lam0 = self.ref
        s = float(np.exp(lam - lam0))
        moved = 2.0 * np.sqrt(2.0) * float(np.max(np.abs(xt - x0))) * float(np.exp(lam))
        if min(s - 1.0, 0.0) * self.sig_max + s * self.skin - moved <= 0.0:
            self._build(xt, lam)

    def pairs(self, xt: np.ndarray, lam: float = 0.0):
        """Overlapping pairs: ``i, j`` [m], ``d = x_j - x_i`` (nearest image, real units) [m, 2],
        ``r``, ``delta = sigma - r > 0`` and ``sigma = R_i + R_j`` [m]."""
        self._check(xt, lam)
        d = xt[self.j] - xt[self.i]
        d += self.shift
        if lam != 0.0:
            d *= np.exp(lam)
        r = np.hypot(d[:, 0], d[:, 1])
        delta = self.sig - r
        m = np.flatnonzero(delta > 0)
        return self.i[m], self.j[m], d[m], r[m], delta[m], self.sig[m]

    def forces(self, xt: np.ndarray, lam: float = 0.0):
        """Net forces ``F`` [n, 2] (``F_j = sum k delta n``, ``n`` from i to j), overlaps ``delta``
        and ``sigma`` of the touching pairs, and the virial ``sum delta r`` (= ``sum f . l``).

        The hot path: over the whole neighbour list with ``max(delta, 0)`` as weights (about 1.25
        pairs per contact), per component on contiguous arrays, one ``bincount`` per component."""
        self.evals += 1
        self._check(xt, lam)
        e = float(np.exp(lam))
        i, j = self.i, self.j
        dx = xt[j, 0] - xt[i, 0]
        dx += self.shift[:, 0]
        dy = xt[j, 1] - xt[i, 1]
        dy += self.shift[:, 1]
        if lam != 0.0:
            dx *= e
            dy *= e
        r = np.hypot(dx, dy)
        delta = self.sig - r
        np.maximum(delta, 0.0, out=delta)
        w = delta / r
        ij = self._ij
        F = np.empty((self.n, 2))
        F[:, 0] = np.bincount(ij, weights=np.concatenate([dx * w, -dx * w]), minlength=self.n)
        F[:, 1] = np.bincount(ij, weights=np.concatenate([dy * w, -dy * w]), minlength=self.n)
        m = delta > 0
        return F, delta[m], self.sig[m], _dot(delta, r)

    def hessian(self, xt: np.ndarray, lam: float = 0.0, *, gauss_newton: bool = False,
                shift: float = NEWTON_SHIFT):
        """Stiffness ``d^2 U / dxt dxt`` [2n, 2n] (csc), rows ``2 a + c`` for grain a, component c.

        Contact block ``k (n n - (delta / r)(I - n n))`` times ``e^(2 lam)`` (the chain rule of
        ``x = e^lam xt``); with ``gauss_newton`` only its first term ``k n n``, which is positive
        semi-definite everywhere (the preconditioner of the finish, :mod:`.precondition`).  ``shift`` is added
        to the diagonal: it lifts the translations and the rattlers' null modes."""
        import scipy.sparse as sp

        i, j, d, r, delta, _ = self.pairs(xt, lam)
        nx, ny = d[:, 0] / r, d[:, 1] / r
        t = np.zeros_like(r) if gauss_newton else delta / r
        e2 = float(np.exp(2.0 * lam))
        K = tuple(e2 * k for k in (nx * nx - t * (1 - nx * nx), nx * ny * (1 + t), nx * ny * (1 + t),
                                   ny * ny - t * (1 - ny * ny)))
        rows, cols, vals = [], [], []
        for p, q, sgn in ((2 * i, 2 * i, 1.0), (2 * j, 2 * j, 1.0), (2 * i, 2 * j, -1.0), (2 * j, 2 * i, -1.0)):
            for a in (0, 1):
                for b in (0, 1):
                    rows.append(p + a)
                    cols.append(q + b)
                    vals.append(sgn * K[2 * a + b])
        n2 = 2 * self.n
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


def _state(F: np.ndarray, delta: np.ndarray, sig: np.ndarray) -> _State:
    if delta.size == 0:
        return _State(F, 0.0, 0.0, 0.0, 0.0)
    rel = delta / sig
    fmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", F, F))))
    return _State(F, 0.5 * _dot(delta, delta), fmax / float(delta.mean()), float(rel.mean()), float(rel.max()))

