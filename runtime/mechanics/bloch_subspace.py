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
3. Rayleigh-Ritz.  No ``K(k)`` is assembled: ``W = B(k_r) V`` gives ``V^H K V = W^H D W``, and ``K`` is
   applied only to the ``n_b`` Ritz vectors (``B(k_r)^H D W c``).  The contact space is that of
   :class:`.contact_space.ContactSpace` (exact rewritings: the rows of ``D`` that carry no energy
   dropped, ``sqrt(D)`` folded into the rows when ``D`` is diagonal, so ``V^H K V = W^H W``), and
   ``B(k_r) = B_a + Phi(k_r) B_b`` is one sparse matrix per wave vector in a fixed pattern.  The Ritz
   values ``theta_i`` of ``V^H K V c = theta V^H M V c`` are upper bounds of the eigenvalues
   ``lambda_i`` (Courant-Fischer).
4. A-posteriori estimate and one refinement.  With ``r_i = K u_i - theta_i M u_i`` and the same real
   factorisation as preconditioner, ``p_i = R_0 r_i`` (one block solve: the real and imaginary
   parts of the ``n_b`` residuals as ``2 n_b`` columns); for an error in the stiff modes
   ``r_i^H R_0 r_i ~ theta_i - lambda_i``, so ``est_i = r_i^H p_i / theta_i`` estimates the relative
   error of ``theta_i`` (measured: 0.9-1.05 times the true one).  Rayleigh-Ritz on ``[V, p]``
   gives ``theta'_i`` with ``lambda_i <= theta'_i <= theta_i`` (interlacing), so ``est_i`` also
   bounds the error of the refined values, which are typically 1e1-1e2 times better.  A wave vector
   is accepted when ``max_i est_i / 2`` (the relative error of ``omega``) is at most ``tol``.
5. A second stage for the branches whose first estimate is above ``tol``.  Their refined pairs get
   their own residuals ``r'_i`` and estimates ``est'_i = r'_i^H R_0 r'_i / theta'_i`` (one more block
   solve, of those branches only), and Rayleigh-Ritz on ``[V, p, p']`` refines once more
   (``lambda_i <= theta''_i <= theta'_i``), so ``est'_i`` bounds the returned values; the other
   branches keep ``est_i``, which bounds theirs too.  It costs up to half a wave vector more and is
   taken only where the first estimate fails: on random packings the first estimate falls slowly with the
   cell size (docs/dispersion.md, "Performance") while the refined values are already within the
   tolerance.  A wave vector whose second estimate is above ``tol`` too is solved exactly by the
   caller (shift-invert), so the result is always within the tolerance.

What it cannot see: a mode that is not a long wave (an optical branch of a small cell, a
quasi-localised soft mode of a packing) and lies below the ``n_b``-th Ritz value is missed, not
estimated.  The method is for cells whose ``n_b`` lowest modes are folded acoustic waves; the
tests compare the full lowest set with dense ``eigh`` (docs/dispersion.md, "Performance").
"""

from __future__ import annotations

import time

import numpy as np

from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics.longwave import Expansion, inner, total

#: accepted estimate of the relative error of omega (``max_i est_i / 2``)
SUBSPACE_TOL = 1e-5
#: G kept when its lowest Christoffel estimate is at most MARGIN times the n_b-th smallest
MARGIN = 2.0


def reciprocal(cell: np.ndarray) -> np.ndarray:
    """[2, 2] reciprocal basis, columns ``b_j`` with ``a_i . b_j = 2 pi delta_ij`` (``a_i`` the cell's columns)."""
    return 2.0 * np.pi * np.linalg.inv(np.asarray(cell, dtype=float)).T


def _lagrange_reduced(b: np.ndarray) -> np.ndarray:
    """[2, 2] a Lagrange-Gauss reduced basis (columns) of the lattice of the columns of ``b``: ``|u| <= |v|`` and
    ``|u.v| <= |u|^2 / 2``.  For such a basis the lattice point nearest to any ``k`` is a vertex of the basis cell
    that holds ``k``, so it is among the 3 x 3 neighbours of the rounded coordinates (for an oblique basis such
    as ``(1, 0), (0.9, 0.3)`` it can be several steps away from them)."""
    u, v = b[:, 0].astype(float), b[:, 1].astype(float)
    if u @ u > v @ v:
        u, v = v, u
    while True:
        v = v - np.round((u @ v) / (u @ u)) * u
        if v @ v >= u @ u:
            return np.stack([u, v], axis=1)
        u, v = v, u


def reduce_to_zone(k: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(G_0, k_r)`` [2] each: ``k = k_r + G_0`` with ``G_0`` the reciprocal vector nearest to ``k`` (1/mm)."""
    b = _lagrange_reduced(b)
    f = np.round(np.linalg.solve(b, k))
    cand = (f[None, :] + np.array([[i, j] for i in (-1, 0, 1) for j in (-1, 0, 1)], dtype=float)) @ b.T
    d = np.sum((k[None, :] - cand) ** 2, axis=1)
    G0 = cand[int(np.argmin(d))]
    return G0, k - G0


def zone_boundary(b: np.ndarray, n) -> float:
    """Distance (1/mm) from ``k = 0`` to the boundary of the first Brillouin zone along the unit vector ``n``.

    The zone is the set of ``k`` nearer to 0 than to any reciprocal vector ``G`` (columns of ``b``
    and their integer combinations); along ``t n`` the bisector plane of ``G`` is reached at
    ``t = |G|^2 / (2 n.G)`` where ``n.G > 0``, and the boundary is the smallest such ``t``.  The
    candidates are the combinations ``i u + j v`` (``|i|, |j| <= 2``) of the Lagrange-reduced basis,
    which hold every face of the zone of a 2-D lattice."""
    n = np.asarray(n, dtype=float)
    n = n / np.linalg.norm(n)
    r = _lagrange_reduced(np.asarray(b, dtype=float))
    G = np.array([i * r[:, 0] + j * r[:, 1] for i in range(-2, 3) for j in range(-2, 3) if (i, j) != (0, 0)])
    ng = G @ n
    pos = ng > 1e-12 * np.linalg.norm(G, axis=1)
    return float(np.min(np.sum(G[pos] ** 2, axis=1) / (2.0 * ng[pos])))


class FoldedWaves:
    """Correctors and factor shared by every wave vector (built once for one :class:`BlochSystem`).

    ``bs`` : the Bloch system, with its ``cell``; ``solver`` : the real factorisation as ``identify``.
    Attributes: ``Y1i`` [nd, 2, 2] (``y_1 = i Y1i q``), ``Y2`` [nd, 2, 3] (on q1^2, q1 q2, q2^2): the
    correctors; ``H2`` [3, 2, 2] the Christoffel matrix ``H_2(q)`` on the same monomials (kN/mm);
    ``m`` the cell's translational mass, kN s^2/mm; ``b`` [2, 2] the reciprocal basis (columns).
    """

    def __init__(self, bs, solver: str = "auto", margin: float = MARGIN):
        t0 = time.perf_counter()
        if bs.cell is None:
            raise ValueError("method='subspace' needs the Bloch system's cell (build it with bloch_system)")
        if bs.dim != 2:
            raise ValueError("method='subspace' is for disks (2-D): its folded long waves are built on two "
                             f"translations and one rotation per grain; the Bloch system is {bs.dim}-D")
        if bs.n_acoustic != 2:
            raise ValueError("method='subspace': K(0) has a uniform-rotation null mode (rotations kept, no contact "
                             "has K_s); the folded long waves need exactly the two translational acoustic branches")
        if not (np.isfinite(margin) and margin >= 1.0):
            raise ValueError(f"margin must be a finite number >= 1, got {margin!r}")
        self.bs = bs
        self.margin = float(margin)
        system = bs.system
        exp = ex.make_experiment(system, "C_M", "periodic")
        self.factor = bs.factor_cache(solver).get(exp)     # the long waves' factor of the same system, if built
        self.x = Expansion(bs, self.factor, ~exp.prescribed)
        x = self.x
        E = {(0, 0): x.E}
        W1, W2 = x.K(1, E), x.K(2, E)
        # X_1 and X_2 in one block solve (their monomials differ in degree, so the keys do not collide)
        X12 = x.R0({**W1, **W2})
        X1 = {m: X12[m] for m in W1}
        X2 = {m: X12[m] for m in W2}
        Z = x.R0(x.K(1, X1))
        H2 = total((1, inner(E, W2)), (-1, inner(X1, W1)))
        # the expansion's vectors are phased (longwave.Phased: the coefficient of a monomial of degree p is i^p
        # times the stored real one), so y_1 = -X_1 = i (-X1') and y_2 = Z - X_2 = X2' - Z' are real up to i
        # (every monomial of its degree is a key, zero where the cell's symmetry makes a coefficient vanish)
        self.Y1i = np.ascontiguousarray(np.stack([-X1[m] for m in ((1, 0), (0, 1))], axis=-1))
        self.Y2 = np.ascontiguousarray(np.stack([X2[m] - Z[m] for m in ((2, 0), (1, 1), (0, 2))], axis=-1))
        self.H2 = np.stack([H2[m].real for m in ((2, 0), (1, 1), (0, 2))])
        self.E = x.E
        self.m = x.m
        self.b = reciprocal(bs.cell)
        grain = system.dofs // 3
        self.pos = system.centres[grain]
        # [nd, 8] real: E and y_2 of each polarisation a on the monomials 1, q1^2, q1 q2, q2^2 (column 4 a + t),
        # [nd, 4]: y_1 / i on q1, q2 (column 2 a + s); the basis is then two real matrix products
        nd = bs.n_dofs
        # as one complex [nd, 12] array (the y_1 columns times i): the basis is one complex matrix product
        self._Y = np.concatenate([np.concatenate([self.E[:, :, None], self.Y2], axis=2).reshape(nd, 8),
                                  1j * self.Y1i.reshape(nd, 4)], axis=1)
        # the phase D_G per grain (a third of the DOFs), gathered onto the DOFs; kept for the last G used
        # (consecutive wave vectors share most of their G)
        grains, self._dof_grain = np.unique(grain, return_inverse=True)
        self._grain_pos = system.centres[grains]
        self._phases: dict = {}
        self._sqrt_mass = np.sqrt(bs.mass)
        self.cs = self.x.cs
        # the gauge identity needs l_c - (x_b - x_a) to be a cell vector for every contact
        c = system.contacts
        jump = (c.l - (system.centres[c.b] - system.centres[c.a])) @ self.b / (2 * np.pi)
        # to 1e-8 of a cell vector whatever the number of cells crossed (not relative to it, as np.allclose's rtol)
        if np.max(np.abs(jump - np.round(jump)), initial=0.0) > 1e-8:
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
        nd, g = self.E.shape[0], G.shape[0]
        mono = np.stack([np.ones(g), q[:, 0] ** 2, q[:, 0] * q[:, 1], q[:, 1] ** 2])      # [4, g]
        # coefficients of the columns of _Y placing polarisation a of G_j in column 2 j + a
        C = np.zeros((12, g, 2))
        for a in range(2):
            C[4 * a:4 * a + 4, :, a] = mono                                           # E + y_2(q)
            C[8 + 2 * a:10 + 2 * a, :, a] = q.T                                       # y_1(q)
        V = self._Y @ C.reshape(12, 2 * g).astype(complex)
        V.reshape(nd, g, 2)[...] *= self._phase(G)[self._dof_grain][:, :, None]      # D_G
        return V.reshape(nd, 2 * g)

    def _phase(self, G: np.ndarray) -> np.ndarray:
        """[ng, g] ``exp(i G_j.x_g)`` per grain, each ``G_j`` [g, 2] computed once while it stays in use."""
        keys = [tuple(np.round(v, 12)) for v in G]
        phases = {k: self._phases[k] for k in keys if k in self._phases}
        new = [j for j, k in enumerate(keys) if k not in phases]
        if new:
            fresh = np.exp(1j * (self._grain_pos @ G[new].T))
            for i, j in enumerate(new):
                phases[keys[j]] = fresh[:, i]
        self._phases = phases            # only the G of the last wave vector are kept
        return np.stack([phases[k] for k in keys], axis=1)

    # ---- Rayleigh-Ritz in contact space ---------------------------------------------------------------

    @staticmethod
    def _gram(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """``X^H Y`` [a, b] for C-ordered ``X`` [n, a], ``Y`` [n, b] without a conjugated copy of ``X``:
        BLAS computes ``(X^H Y)^T = Y^T conj(X)`` on the Fortran views ``Y.T``, ``X.T``."""
        from scipy.linalg.blas import zgemm

        X = np.ascontiguousarray(X, dtype=complex)
        Y = np.ascontiguousarray(Y, dtype=complex)
        return zgemm(1.0, Y.T, X.T, trans_b=2).T

    @staticmethod
    def _gram_h(X: np.ndarray) -> np.ndarray:
        """``X^H X`` [a, a] Hermitian for C-ordered ``X`` [n, a]: one rank-n update (BLAS zherk, half a
        general product) on the Fortran view ``X.T``, which gives ``X^T conj(X) = conj(X^H X)``."""
        from scipy.linalg.blas import zherk

        X = np.ascontiguousarray(X, dtype=complex)
        U = zherk(1.0, X.T)                        # upper triangle of conj(X^H X)
        A = np.triu(U) + np.triu(U, 1).conj().T
        return A.conj()

    @staticmethod
    def ritz(A: np.ndarray, Mg: np.ndarray):
        """Rayleigh-Ritz of the pencil ``(A, Mg)``: all Ritz values ascending, the coefficients [c, r]."""
        # column scaling: E and correctors differ in size; a zero column (the residual of an exact Ritz pair,
        # e.g. the two zero modes at k_r = 0 with nb = 2) gets s = 0 and is dropped with the dependent ones
        d = np.real(np.diag(Mg))
        s = np.where(d > 0, 1.0 / np.sqrt(np.where(d > 0, d, 1.0)), 0.0)
        A = s[:, None] * (0.5 * (A + A.conj().T)) * s[None, :]
        Mg = s[:, None] * (0.5 * (Mg + Mg.conj().T)) * s[None, :]
        w, Q = np.linalg.eigh(Mg)
        keep = w > 1e-12 * w.max()                              # drop (near-)dependent directions
        T = Q[:, keep] / np.sqrt(w[keep])
        theta, C = np.linalg.eigh(T.conj().T @ A @ T)
        return theta, s[:, None] * (T @ C)

    def solve(self, k_r: np.ndarray, nb: int, tol: float | None = None):
        """The ``nb`` lowest eigenpairs of ``K(k_r) u = lambda M u`` (``k_r`` in the first zone).

        Returns ``(theta [nb], U [nd, nb] with U^H M U = 1, est [nb], info)``: ``theta`` the refined
        Ritz values, ``est`` the estimate of the relative error of the values before the last
        refinement (which bounds the refined ones' error, module docstring point 4), ``info`` sizes
        and ``stages``.  With ``tol`` given and ``est_i / 2 > tol`` for some branches after the first
        refinement, a second stage (point 5 of the module docstring) estimates those branches' refined
        pairs themselves and refines once more.  ``K(k_r) V`` is never formed: ``V^H K V = W^H D W``
        with ``W = B(k_r) V`` (contact space), and ``K`` is applied to the ``nb`` Ritz vectors only.
        """
        cs = self.cs
        G = self.select(k_r, nb)
        V = self.basis(k_r, G)
        Bk, BkH = cs.matrices(k_r)           # S B(k_r) and its conjugate transpose (contact_space)
        W = Bk @ V
        DW = cs.apply_D(W)
        # the search space as blocks [V, P_1, P_2]: S, its contact-space images W = B S and D W, and the pencil
        space = {"S": [V], "W": [W], "DW": [DW],
                 "A": self._gram_h(W) if cs.D is None else self._gram(W, DW),
                 "M": self._gram_h(self._sqrt_mass[:, None] * V)}          # V^H M V
        theta, C = self.ritz(space["A"], space["M"])
        if theta.size < nb:
            raise FloatingPointError(f"the folded-wave basis has rank {theta.size} < {nb} branches")
        est = self._estimate_and_extend(space, Bk, BkH, theta[:nb], C[:, :nb])
        stages = 1
        redo = np.flatnonzero(est / 2.0 > tol) if tol is not None else np.arange(0)
        if redo.size:
            # the second stage, on the branches whose first estimate is above tol only: the others keep theirs,
            # which bounds their refined values as well (Ritz values only fall as the space grows)
            theta, C = self.ritz(space["A"], space["M"])
            est = est.copy()
            est[redo] = self._estimate_and_extend(space, Bk, BkH, theta[redo], C[:, redo])
            stages = 2
        theta2, C2 = self.ritz(space["A"], space["M"])
        C2 = C2[:, :nb]
        # U^H M U = C2^H M2 C2 (= 1 up to round-off): normalised on the small matrix, not on [nd, nb]
        Mg = space["M"]
        C2 = C2 / np.sqrt(np.real(np.einsum("ij,ik,kj->j", C2.conj(), 0.5 * (Mg + Mg.conj().T), C2)))[None, :]
        U2 = _blocks_times(space["S"], C2)
        info = {"n_G": int(G.shape[0]), "basis_columns": int(V.shape[1]), "stages": stages}
        return theta2[:nb], U2, est, info

    def _estimate_and_extend(self, space: dict, Bk, BkH, th: np.ndarray, C: np.ndarray) -> np.ndarray:
        """The estimates ``r^H R_0 r / theta`` of the Ritz pairs ``(th, S C)`` (module docstring point 4), and
        the search space of ``space`` extended in place by their ``p = R_0 r`` (its pencil bordered)."""
        mass = self.bs.mass
        cs = self.cs
        R = BkH @ _blocks_times(space["DW"], C)
        R -= (mass[:, None] * _blocks_times(space["S"], C)) * th[None, :]
        P = self.x.R0({(0, 0): R})[(0, 0)]     # the long-wave expansion's reduced resolvent
        rPr = np.real(np.einsum("ij,ij->j", R.conj(), P))
        scale = max(float(np.max(np.abs(th))), 1e-300)
        est = np.where(th > 1e-12 * scale, np.abs(rPr) / np.where(th > 0, th, 1.0), 0.0)
        # refinement: Rayleigh-Ritz on [S, P]
        WP = Bk @ P
        DWP = cs.apply_D(WP)
        MP = mass[:, None] * P
        WhDP = np.concatenate([self._gram(w, DWP) for w in space["W"]], axis=0)
        ShMP = np.concatenate([self._gram(v, MP) for v in space["S"]], axis=0)
        PhDP = self._gram_h(WP) if cs.D is None else self._gram(WP, DWP)
        space["A"] = np.block([[space["A"], WhDP], [WhDP.conj().T, PhDP]])
        space["M"] = np.block([[space["M"], ShMP], [ShMP.conj().T, self._gram(P, MP)]])
        space["S"].append(P)
        space["W"].append(WP)
        space["DW"].append(DWP)
        return est


def _blocks_times(blocks: list, C: np.ndarray) -> np.ndarray:
    """``[X_1, X_2, ...] C`` for column blocks ``X_j`` [n, c_j] and ``C`` [sum c_j, r], without joining the blocks."""
    out, s = None, 0
    for X in blocks:
        w = X.shape[1]
        term = X @ C[s:s + w]
        out = term if out is None else out + term
        s += w
    return out
