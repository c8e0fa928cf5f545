"""The lowest optical branch by high-frequency homogenisation, stabilised by an inertia gradient.

Around its ``k = 0`` cut-off ``omega_0`` a simple (non-degenerate) optical branch of the Bloch problem
``K(k) U = omega^2 M U`` has the exact expansion (second-order perturbation theory; the "high-frequency
homogenisation" of Craster, Kaplunov & Pichugin 2010, Proc. R. Soc. A 466: 2341, for a standing wave at
``k = 0``)::

    omega^2(k) = omega_0^2 + k . T . k + O(k^4)
    T_ij = v^T D2_ij v + Re sum_(m != 0) (v^T D1_i v_m)(v_m^T D1_j v)^* / (omega_0^2 - omega_m^2)   (sym. in ij)

with ``D(k) = M^-1/2 K(k) M^-1/2 = D0 + k_i D1_i + k_i k_j D2_ij + O(k^3)`` (:func:`bloch_expansion`), ``v`` the
mode of ``omega_0`` (``D0 v = omega_0^2 v``) and the sum over every other mode of ``D0``, the acoustic ones
included: their coupling at order ``k`` is what bends the branch.  ``T`` [dim, dim] (rad/s)^2 mm^2 is exact, from
the assembly alone; nothing is fitted.

**Stable continuum (decision).**  ``omega_0^2 + k . T . k`` turns negative at large ``k`` in every direction
where ``T`` is negative (the optical branches of A and of the hexagonal cell fall), so the truncated expansion
is not a stable continuum.  As for the acoustic branches (``wave_models.LongWaveInertiaGradient``), the negative
part goes into inertia: with ``T = T_+ + T_-`` split by the eigenvalues of ``T`` (``T_+`` positive, ``T_-``
negative semi-definite) and ``L = -T_- / omega_0^2``, the optical field ``phi`` obeys::

    (1 + k . L . k) omega^2 = omega_0^2 + k . T_+ . k

a micro-inertia with a positive semi-definite gradient ``L`` and a stiffness with positive semi-definite
gradient ``T_+``: both forms positive, so ``omega^2 > 0`` at every ``k``, and the expansion to order ``k^2`` is
``omega_0^2 + k . T . k``, the exact one.  The split is the one that keeps both gradients as small as the
expansion allows (no part of ``T`` is moved where it does not have to go).

**Degenerate cut-off.**  A ``g``-fold cut-off (``optical.DEGENERATE_TOL``; the rotations of the cubic crystals
are 3- and 6-fold) has no single mode but a ``g``-dimensional eigenspace ``V`` [nd, g], and the same perturbation
gives a ``g x g`` matrix (quasi-degenerate perturbation theory, ``a, b`` the members)::

    H(k) = omega_0^2 I + k_i H1_i + k_i k_j H2_ij,   H1_i = V^T D1_i V,
    H2_ij,ab = v_a^T D2_ij v_b + Re sum_(m not in V) (v_a^T D1_i v_m)(v_m^T D1_j v_b)^* / (omega_0^2 - omega_m^2)

(symmetrised in ``ij`` and ``ab``), whose eigenvalues are the ``g`` branches to order ``k^2``.  Its quadratic
part is one symmetric matrix ``W`` [dim g, dim g], ``W_(ia),(jb) = H2_ij,ab``, so that ``k . H2 . k = (k x I)^T
W (k x I)``; ``W`` is split by its eigenvalues as ``T`` above (``g = 1``: ``W = T``): ``K(k) = omega_0^2 I + (k x
I)^T W_+ (k x I)``, ``M(k) = I + (k x I)^T L (k x I)``, ``L = -W_- / omega_0^2``, both positive semi-definite,
and the ``g`` branches solve ``K(k) x = omega^2 M(k) x``.  The split does not depend on the basis of ``V``.  A
linear term ``H1`` (a splitting linear in ``|k|``, which a cell with a centre of inversion does not have) is
refused: ``K(k)`` would not be positive by construction.  The dense eigen-decomposition of ``D0`` limits the
cell to ``DENSE_LIMIT`` DOFs.

The model ``inertia_gradient_optical`` of ``wave_models`` and ``wave_models_3d`` is these optical branches beside
the determined acoustic inertia gradient: two fields (displacement, optical amplitudes), uncoupled at the order
the two expansions keep, every constant determined; its lowest optical branch is the lowest of the ``g``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: largest cell (DOFs) whose k = 0 spectrum is decomposed densely for the sum over modes
DENSE_LIMIT = 4000
#: a linear term ``max |H1_i| / max |l|`` (its size at the cell's scale) below this fraction of ``omega_0^2`` is
#: round-off: the couplings come out of a dense decomposition at a few ulps of the largest eigenvalue, at most
#: ~1e3 omega_0^2 in the cells here
LINEAR_TOL = 1e-9
#: why a degenerate cut-off whose modes couple at order k is refused
LINEAR_REASON = ("the {g}-fold lowest optical cut-off splits linearly in |k| (|H1| k = {h:.3g} of omega_0^2 at the "
                 "cell's scale 1/|l|): a linear coupling is not modelled, the energy would not be positive by "
                 "construction")


def bloch_expansion(bs) -> tuple[np.ndarray, list[sp.csr_matrix], list[list[sp.csr_matrix]]]:
    """``(D0 [nd, nd] real, D1 [dim] of [nd, nd], D2 [dim][dim] of [nd, nd])`` of the mass-normalised Bloch
    matrix ``D(k) = M^-1/2 K(k) M^-1/2 = D0 + k_i D1_i + k_i k_j D2_ij + O(k^3)`` of a
    :class:`.dispersion.BlochSystem` ``bs``.

    ``K(k) = B(k)^H D B(k)`` with ``B(k) = B_a + diag(exp(i l . k)) B_b`` (``dispersion.BlochSystem.K``), so with
    ``B0 = B_a + B_b``, ``B1_i = diag(l_i) B_b`` and ``B2_ij = diag(l_i l_j) B_b`` (``exp(i x) = 1 + i x - x^2/2``)::

        K1_i  = i (B0^T D B1_i - B1_i^T D B0)
        K2_ij = (B1_i^T D B1_j + B1_j^T D B1_i) / 2 - (B0^T D B2_ij + B2_ij^T D B0) / 2

    ``D1_i`` is imaginary and antisymmetric (Hermitian), ``D2_ij`` real and symmetric, ``D2_ij = D2_ji``.
    """
    from grainmech.runtime.mechanics.dispersion import Q_PER_CONTACT

    q = Q_PER_CONTACT[bs.dim]
    D = bs.system.D
    B0 = (bs.B_a + bs.B_b).tocsr()
    s = sp.diags(1.0 / np.sqrt(bs.mass))
    B1 = [sp.diags(np.repeat(bs.l[:, i], q)) @ bs.B_b for i in range(bs.dim)]

    def norm(K):
        return (s @ K @ s).tocsr()

    D1 = [norm(1j * (B0.T @ D @ B1[i] - B1[i].T @ D @ B0)) for i in range(bs.dim)]
    D2 = [[None] * bs.dim for _ in range(bs.dim)]
    for i in range(bs.dim):
        for j in range(i, bs.dim):
            B2 = sp.diags(np.repeat(bs.l[:, i] * bs.l[:, j], q)) @ bs.B_b
            K2 = 0.5 * (B1[i].T @ D @ B1[j] + B1[j].T @ D @ B1[i]) - 0.5 * (B0.T @ D @ B2 + B2.T @ D @ B0)
            D2[i][j] = D2[j][i] = norm(K2)
    D0 = norm(B0.T @ D @ B0).toarray()
    return 0.5 * (D0 + D0.T), D1, D2


@dataclass(frozen=True)
class OpticalExpansion:
    """The lowest optical branches' exact expansion ``H(k) = omega0^2 I + k_i k_j H2_ij`` (module docstring).

    ``omega0`` rad/s; ``H2`` [dim, dim, g, g] (rad/s)^2 mm^2, symmetric in ``ij`` and in ``ab``; ``modes`` [nd, g]
    the ``k = 0`` modes (``M^1/2``-normalised, orthonormal); ``members`` their places in the ascending ``k = 0``
    spectrum.  ``T`` [dim, dim] is ``H2[..., 0, 0]`` of a simple cut-off (``g = 1``).
    """

    omega0: float
    H2: np.ndarray
    modes: np.ndarray
    members: tuple

    @property
    def g(self) -> int:
        return len(self.members)

    @property
    def T(self) -> np.ndarray:
        if self.g != 1:
            raise ValueError(f"T is the curvature of a simple cut-off; this one is {self.g}-fold: use H2")
        return self.H2[:, :, 0, 0]

    @property
    def W(self) -> np.ndarray:
        """``W`` [dim g, dim g], ``W_(ia),(jb) = H2_ij,ab``."""
        dim, g = self.H2.shape[0], self.g
        return self.H2.transpose(0, 2, 1, 3).reshape(dim * g, dim * g)


def optical_expansion(bs) -> OpticalExpansion:
    """The exact ``omega_0`` and ``H2`` of the lowest optical branches of ``bs`` (module docstring).  ValueError
    for a cell above ``DENSE_LIMIT`` DOFs, without optical branch, or whose degenerate modes couple at order k."""
    from grainmech.runtime.mechanics.optical import lowest_optical

    if bs.n_dofs > DENSE_LIMIT:
        raise ValueError(f"the optical expansion decomposes the k = 0 spectrum densely: the cell has {bs.n_dofs} "
                         f"DOFs, more than {DENSE_LIMIT}")
    D0, D1, D2 = bloch_expansion(bs)
    lam, V = np.linalg.eigh(D0)
    members = lowest_optical(np.sqrt(np.clip(lam, 0.0, None)))
    S = np.array(members)
    VS = V[:, S]
    lam0 = float(np.mean(lam[S]))
    others = np.setdiff1d(np.arange(lam.size), S)
    dim, g = bs.dim, S.size
    scale = 1.0 / float(np.max(np.linalg.norm(bs.l, axis=1)))
    h1 = max(float(np.max(np.abs(VS.T @ (D1[i] @ VS)))) for i in range(dim)) * scale / lam0
    if g > 1 and h1 > LINEAR_TOL:
        raise ValueError(LINEAR_REASON.format(g=g, h=h1))
    # the sum over the other modes: couplings <m|D1_i|v_a> [dim, n - g, g], weights 1 / (lam0 - lam_m)
    c = np.stack([V[:, others].T @ (D1[i] @ VS) for i in range(dim)])
    w = 1.0 / (lam0 - lam[others])
    H2 = np.empty((dim, dim, g, g))
    for i in range(dim):
        for j in range(dim):
            H2[i, j] = VS.T @ (D2[i][j] @ VS) + np.real(np.einsum("ma,m,mb->ab", np.conj(c[i]), w, c[j]))
    H2 = 0.5 * (H2 + H2.transpose(1, 0, 2, 3))
    # finite by construction: eigh refuses a non-finite D0, and every weight's denominator exceeds
    # DEGENERATE_TOL omega_0^2 (the modes closer than that are members)
    H2 = 0.5 * (H2 + H2.transpose(0, 1, 3, 2))
    return OpticalExpansion(omega0=float(np.sqrt(lam0)), H2=H2, modes=VS, members=tuple(int(i) for i in S))


def split_curvature(W: np.ndarray, omega0: float) -> tuple[np.ndarray, np.ndarray]:
    """``(W_+, L)``: the positive part of the symmetric ``W`` (``T`` of a simple cut-off) and
    ``L = -W_- / omega0^2`` (module docstring), both positive semi-definite, with ``W_+ - omega0^2 L = W``."""
    W = np.asarray(W, dtype=float)
    ev, E = np.linalg.eigh(0.5 * (W + W.T))
    plus = (E * np.clip(ev, 0.0, None)) @ E.T
    minus = (E * np.clip(ev, None, 0.0)) @ E.T
    return plus, -minus / omega0 ** 2


@dataclass(frozen=True)
class HFHOptical:
    """The stabilised optical branches ``K(k) x = omega^2 M(k) x`` (module docstring): ``W_plus``, ``L``
    [dim g, dim g]; for ``g = 1`` the scalar ``(1 + k.L.k) omega^2 = omega0^2 + k.T_+.k``."""

    omega0: float
    W: np.ndarray
    W_plus: np.ndarray
    L: np.ndarray
    g: int = 1
    determined: tuple = ("omega_0 and its modes (the k = 0 spectrum)", "H2 (exact second-order expansion at k = 0)",
                         "W_+ and L = -W_- / omega_0^2 (the split of W by its eigenvalues)")
    fitted: tuple = ()
    stable: bool = True

    @classmethod
    def from_bloch(cls, bs) -> "HFHOptical":
        ex = optical_expansion(bs)
        plus, L = split_curvature(ex.W, ex.omega0)
        return cls(omega0=ex.omega0, W=ex.W, W_plus=plus, L=L, g=ex.g)

    def branches(self, wavevectors) -> tuple[np.ndarray, np.ndarray]:
        """``(omega [m, g] ascending rad/s, unit modes [m, g, g])`` at ``wavevectors`` [m, dim] 1/mm."""
        k = np.asarray(wavevectors, dtype=float)
        g = self.g
        kI = np.einsum("mi,ab->miab", k, np.eye(g)).reshape(k.shape[0], -1, g)      # (k x I) [m, dim g, g]
        K = self.omega0 ** 2 * np.eye(g) + np.einsum("mpa,pq,mqb->mab", kI, self.W_plus, kI)
        M = np.eye(g) + np.einsum("mpa,pq,mqb->mab", kI, self.L, kI)
        # M = R R^T (Cholesky, M positive definite): the branches are those of R^-1 K R^-T, its modes R^T x, unit
        R = np.linalg.cholesky(M)
        Ri = np.linalg.inv(R)
        w2, Y = np.linalg.eigh(Ri @ K @ np.swapaxes(Ri, -1, -2))
        return np.sqrt(w2), Y

    def omega(self, wavevectors) -> np.ndarray:
        """``omega`` [m] rad/s of the lowest optical branch at ``wavevectors`` [m, dim] 1/mm."""
        return self.branches(wavevectors)[0][:, 0]

    def to_dict(self) -> dict:
        out = {"rule": ("K(k) x = omega^2 M(k) x, K = omega_0^2 I + (k x I)^T W_+ (k x I), M = I + (k x I)^T L (k x I), "
                        "W_+ - omega_0^2 L = W (the exact expansion)"),
               "omega0_rad_s": self.omega0, "multiplicity": self.g, "W_rad2_s2_mm2": self.W.tolist(),
               "W_plus_rad2_s2_mm2": self.W_plus.tolist(), "L_mm2": self.L.tolist(),
               "determined": list(self.determined), "fitted": []}
        if self.g == 1:
            out["T_rad2_s2_mm2"] = self.W.tolist()
        return out
