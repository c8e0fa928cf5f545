"""Dispersion of large cells by Rayleigh-Ritz on folded long waves: one real factorisation for all wave vectors.

The problem is ``K(k) U = omega^2 M U`` of :mod:`grainmech.runtime.mechanics.dispersion`.  Three exact
facts and one approximation make its lowest branches cheap when the cell is much larger than a grain.

1. Reduction to the first Brillouin zone.  With ``G`` a reciprocal vector of the cell (``G.a = 2 pi n``
   for every cell vector ``a``) and ``D_G = diag(exp(i G.x_g))`` (each grain's phase on its DOFs),
   ``l_c - (x_b - x_a)`` is a cell vector, so ``B(k + G) = P^H B(k) D_G`` with ``P`` the diagonal phase
   ``exp(i G.x_a)`` of each contact row, and

       K(k_r + G) = D_G^H K(k_r) D_G,     U(k) = D_G^H U(k_r)                    (exact).

   ``k`` is reduced to ``k_r = k - G_0`` with ``G_0`` the nearest reciprocal vector; the spectrum is
   that of ``K(k_r)``, whose contact phases are ``|k_r.l_c| <= pi |l| / L`` (small).
2. Folded long waves.  For a cell much larger than a grain the lowest modes at ``k_r`` are the
   acoustic waves of wave vector ``q = k_r + G`` for the few ``G`` with the smallest ``|q|``.  In the
   gauge of ``K(q)`` such a mode is ``E a + y_1(q) a + y_2(q) a + O(q^3)`` (``E`` the uniform
   translations, ``a`` the polarisation): the Schur complement of :mod:`.longwave` gives, with its
   reduced resolvent ``R_0`` and ``X_1 = R_0 K_1 E``, ``X_2 = R_0 K_2 E``, ``Z = R_0 K_1 X_1``,

       y_1 = -X_1(q),    y_2 = Z(q) - X_2(q)                    (polynomials in q, degree 1 and 2),

   k-independent correctors computed once with the real factorisation of the periodic
   identification (16 real solves, the same as :func:`.longwave.long_wave`).  In the gauge of
   ``K(k_r)`` the mode is ``D_G (E + y_1(q) + y_2(q)) a``: two basis columns per ``G``.  The ``G`` are
   those whose lowest Christoffel estimate ``eig(H_2(q))/m`` is at most ``margin`` times the
   ``n_b``-th smallest estimate over all ``G``.
3. Rayleigh-Ritz.  ``K(k_r)`` is applied to the basis ``V`` through ``B_a V + Phi(k_r) B_b V`` (the
   pattern and the matrices are fixed; no ``K(k)`` is assembled); the Ritz values ``theta_i`` of
   ``V^H K V c = theta V^H M V c`` are upper bounds of the eigenvalues ``lambda_i`` (Courant-Fischer).
4. A-posteriori estimate and one refinement.  With ``r_i = K u_i - theta_i M u_i`` and the same real
   factorisation as preconditioner, ``p_i = R_0 r_i``; for an error in the stiff modes
   ``r_i^H R_0 r_i ~ theta_i - lambda_i``, so ``est_i = r_i^H p_i / theta_i`` estimates the relative
   error of ``theta_i`` (measured: 0.9-1.05 times the true one).  Rayleigh-Ritz on ``[V, p]``
   gives ``theta'_i`` with ``lambda_i <= theta'_i <= theta_i`` (interlacing), so ``est_i`` also
   bounds the error of the refined values, which are typically 1e2 times better.  A wave vector is
   accepted when ``max_i est_i / 2`` (the relative error of ``omega``) is at most ``tol``; otherwise
   the caller solves it exactly (shift-invert), so the result is always within the tolerance.

What it cannot see: a mode that is not a long wave (an optical branch of a small cell, a
quasi-localised soft mode of a packing) and lies below the ``n_b``-th Ritz value is missed, not
estimated.  The method is for cells whose ``n_b`` lowest modes are folded acoustic waves; the
tests compare the full lowest set with dense ``eigh`` (docs/dispersion.md, "Performance").
"""

from __future__ import annotations

import time

import numpy as np

from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics.longwave import _Expansion, _inner, _sum

#: accepted estimate of the relative error of omega (``max_i est_i / 2``)
SUBSPACE_TOL = 1e-5
#: G kept when its lowest Christoffel estimate is at most MARGIN times the n_b-th smallest
MARGIN = 2.0


def reciprocal(cell: np.ndarray) -> np.ndarray:
    """[2, 2] reciprocal basis, columns ``b_j`` with ``a_i . b_j = 2 pi delta_ij`` (``a_i`` the cell's columns)."""
    return 2.0 * np.pi * np.linalg.inv(np.asarray(cell, dtype=float)).T


def reduce_to_zone(k: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(G_0, k_r)`` [2] each: ``k = k_r + G_0`` with ``G_0`` the reciprocal vector nearest to ``k`` (1/mm)."""
    f = np.round(np.linalg.solve(b, k))
    cand = (f[None, :] + np.array([[i, j] for i in (-1, 0, 1) for j in (-1, 0, 1)], dtype=float)) @ b.T
    d = np.sum((k[None, :] - cand) ** 2, axis=1)
    G0 = cand[int(np.argmin(d))]
    return G0, k - G0


class FoldedWaves:
    """Correctors and factor shared by every wave vector (built once for one :class:`BlochSystem`).

    ``bs`` : the Bloch system, with its ``cell``; ``solver`` : the real factorisation as ``identify``.
    Attributes: ``Y1`` [2, nd, 2] (monomials q1, q2), ``Y2`` [3, nd, 2] (q1^2, q1 q2, q2^2) of
    ``y_1``, ``y_2``; ``H2`` [3, 2, 2] of the Christoffel matrix ``H_2(q)`` (kN/mm); ``m`` kN s^2/mm.
    """

    def __init__(self, bs, solver: str = "auto", margin: float = MARGIN):
        t0 = time.perf_counter()
        if bs.cell is None:
            raise ValueError("method='subspace' needs the Bloch system's cell (build it with bloch_system)")
        if bs.n_acoustic != 2:
            raise ValueError("method='subspace': K(0) has a uniform-rotation null mode (rotations kept, no contact "
                             "has K_s); the folded long waves need exactly the two translational acoustic branches")
        if not (np.isfinite(margin) and margin >= 1.0):
            raise ValueError(f"margin must be a finite number >= 1, got {margin!r}")
        self.bs = bs
        self.margin = float(margin)
        system = bs.system
        exp = ex.make_experiment(system, "C_M", "periodic")
        self.factor = ex.FactorCache(system, solver).get(exp)
        self.x = _Expansion(bs, self.factor, ~exp.prescribed)
        x = self.x
        E = {(0, 0): x.E.astype(complex)}
        W1, W2 = x.K(1, E), x.K(2, E)
        X1 = x.R0(W1)
        X2 = x.R0(W2)
        Z = x.R0(x.K(1, X1))
        H2 = _sum((1, _inner(E, x.K(2, E))), (-1, _inner(X1, W1)))
        zero = np.zeros((bs.n_dofs, 2), dtype=complex)
        self.Y1 = np.stack([-X1.get(m, zero) for m in ((1, 0), (0, 1))])
        self.Y2 = np.stack([Z.get(m, zero) - X2.get(m, zero) for m in ((2, 0), (1, 1), (0, 2))])
        self.H2 = np.stack([H2.get(m, np.zeros((2, 2))).real for m in ((2, 0), (1, 1), (0, 2))])
        self.E = x.E
        self.m = x.m
        self.b = reciprocal(bs.cell)
        grain = system.dofs // 3
        self.pos = system.centres[grain]
        self.B = x.B
        self.BaT = bs.B_a.T.tocsr()
        self.BbT = x.BbT
        # the gauge identity needs l_c - (x_b - x_a) to be a cell vector for every contact
        c = system.contacts
        jump = (c.l - (system.centres[c.b] - system.centres[c.a])) @ self.b / (2 * np.pi)
        if not np.allclose(jump, np.round(jump), atol=1e-8):
            raise ValueError("method='subspace': a branch vector is not x_b - x_a plus a cell vector")
        self.setup_seconds = time.perf_counter() - t0
        self.n_setup_solves = int(x.n_solves)

    # ---- basis -------------------------------------------------------------------------------------

    def _estimates(self, q: np.ndarray) -> np.ndarray:
        """[g, 2] Christoffel estimates ``eig(H_2(q))/m`` (omega^2 of the two acoustic waves at ``q`` [g, 2])."""
        H = (q[:, 0, None, None] ** 2 * self.H2[0] + (q[:, 0] * q[:, 1])[:, None, None] * self.H2[1]
             + q[:, 1, None, None] ** 2 * self.H2[2])
        return np.linalg.eigvalsh(H) / self.m

    def select(self, k_r: np.ndarray, nb: int) -> np.ndarray:
        """[g, 2] the reciprocal vectors ``G`` of the basis at ``k_r`` (module docstring, point 2)."""
        R = max(2, int(np.ceil(np.sqrt(nb))))
        while True:
            i = np.arange(-R, R + 1, dtype=float)
            idx = np.stack(np.meshgrid(i, i, indexing="ij"), axis=-1).reshape(-1, 2)
            G = idx @ self.b.T
            est = self._estimates(k_r[None, :] + G)
            cut = self.margin * np.sort(est.ravel())[nb - 1]
            keep = est[:, 0] <= cut
            # every kept G strictly inside the window, and the window's edge above the cut: complete
            if np.all(np.abs(idx[keep]).max(axis=1) < R) and np.all(est[np.abs(idx).max(axis=1) == R, 0] > cut):
                return G[keep]
            R *= 2

    def basis(self, k_r: np.ndarray, G: np.ndarray) -> np.ndarray:
        """[nd, 2 g] complex: ``D_G (E + y_1(q) + y_2(q))`` for each ``G`` [g, 2], ``q = k_r + G``."""
        q = k_r[None, :] + G
        mono1 = q.T                                                     # [2, g]
        mono2 = np.stack([q[:, 0] ** 2, q[:, 0] * q[:, 1], q[:, 1] ** 2])  # [3, g]
        V = (self.E[:, None, :] + np.einsum("mg,mdj->dgj", mono1, self.Y1)
             + np.einsum("mg,mdj->dgj", mono2, self.Y2))                 # [nd, g, 2]
        V *= np.exp(1j * (self.pos @ G.T))[:, :, None]
        return V.reshape(V.shape[0], -1)

    # ---- Rayleigh-Ritz ------------------------------------------------------------------------------

    def _apply(self, phase: np.ndarray, V: np.ndarray) -> np.ndarray:
        """``K(k_r) V`` [nd, c] with ``phase`` [3 nc] = exp(i k_r.l) on each contact row; no K(k) assembled."""
        bs = self.bs
        BbV = bs.B_b @ V
        W = self.B @ V + (phase - 1.0)[:, None] * BbV          # (B_a + Phi B_b) V, B = B_a + B_b
        DW = bs.system.D @ W
        return self.BaT @ DW + self.BbT @ (np.conj(phase)[:, None] * DW)

    def _ritz(self, V: np.ndarray, KV: np.ndarray):
        """Rayleigh-Ritz of ``(V^H K V, V^H M V)``: all Ritz values ascending, the coefficients [c, r]."""
        mass = self.bs.mass
        A = V.conj().T @ KV
        Mg = V.conj().T @ (mass[:, None] * V)
        s = 1.0 / np.sqrt(np.real(np.diag(Mg)))                 # column scaling: E and correctors differ in size
        A = s[:, None] * (0.5 * (A + A.conj().T)) * s[None, :]
        Mg = s[:, None] * (0.5 * (Mg + Mg.conj().T)) * s[None, :]
        w, Q = np.linalg.eigh(Mg)
        keep = w > 1e-12 * w.max()                              # drop (near-)dependent directions
        T = Q[:, keep] / np.sqrt(w[keep])
        theta, C = np.linalg.eigh(T.conj().T @ A @ T)
        return theta, s[:, None] * (T @ C)

    def solve(self, k_r: np.ndarray, nb: int):
        """The ``nb`` lowest eigenpairs of ``K(k_r) u = lambda M u`` (``k_r`` in the first zone).

        Returns ``(theta [nb], U [nd, nb] with U^H M U = 1, est [nb], info)``: ``theta`` the refined
        Ritz values, ``est`` the estimate of the relative error of the unrefined ones (which bounds
        the refined ones' error, module docstring point 4), ``info`` sizes and seconds.
        """
        bs = self.bs
        mass = bs.mass
        G = self.select(k_r, nb)
        V = self.basis(k_r, G)
        phase = np.repeat(np.exp(1j * (bs.l @ k_r)), 3)
        KV = self._apply(phase, V)
        theta, C = self._ritz(V, KV)
        if theta.size < nb:
            raise FloatingPointError(f"the folded-wave basis has rank {theta.size} < {nb} branches")
        U, KU = V @ C[:, :nb], KV @ C[:, :nb]
        th = theta[:nb]
        R = KU - th[None, :] * (mass[:, None] * U)
        P = self.x.R0({(0, 0): R})[(0, 0)]
        rPr = np.real(np.sum(R.conj() * P, axis=0))
        scale = max(float(np.max(np.abs(th))), 1e-300)
        with np.errstate(divide="ignore", invalid="ignore"):
            est = np.where(th > 1e-12 * scale, np.abs(rPr) / np.where(th > 0, th, 1.0), 0.0)
        # refinement: Rayleigh-Ritz on [V, P]
        V2 = np.concatenate([V, P], axis=1)
        KV2 = np.concatenate([KV, self._apply(phase, P)], axis=1)
        theta2, C2 = self._ritz(V2, KV2)
        U2 = V2 @ C2[:, :nb]
        U2 /= np.sqrt(np.real(np.sum(U2.conj() * (mass[:, None] * U2), axis=0)))[None, :]
        info = {"n_G": int(G.shape[0]), "basis_columns": int(V.shape[1])}
        return theta2[:nb], U2, est, info
