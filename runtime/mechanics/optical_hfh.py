"""The lowest optical branch by high-frequency homogenisation, stabilised by an inertia gradient.

Around its ``k = 0`` cut-off ``omega_0`` a simple (non-degenerate) optical branch of the Bloch problem
``K(k) U = omega^2 M U`` has the exact expansion (second-order perturbation theory; the "high-frequency
homogenisation" of Craster, Kaplunov & Pichugin 2010, Proc. R. Soc. A 466: 2341, for a standing wave at
``k = 0``)::

    omega^2(k) = omega_0^2 + k . T . k + O(k^4)
    T_ij = v^T D2_ij v + Re sum_(m != 0) (v^T D1_i v_m)(v_m^T D1_j v)^* / (omega_0^2 - omega_m^2)   (sym. in ij)

with ``D(k) = M^-1/2 K(k) M^-1/2 = D0 + k_i D1_i + k_i k_j D2_ij + O(k^3)`` (:func:`bloch_expansion`), ``v`` the
mode of ``omega_0`` (``D0 v = omega_0^2 v``) and the sum over every other mode of ``D0``, the acoustic ones
included: their coupling at order ``k`` is what bends the branch.  ``T`` [2, 2] (rad/s)^2 mm^2 is exact, from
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

The model ``inertia_gradient_optical`` of ``wave_models`` is this optical branch beside the determined acoustic
inertia gradient: two fields (displacement, optical amplitude), uncoupled at the order the two expansions keep,
every constant determined.  A ``g``-fold cut-off (``optical.DEGENERATE_TOL``) has no single mode ``v``; it is
refused (a ``g x g`` expansion would be needed).  The dense eigen-decomposition of ``D0`` limits the cell to
``DENSE_LIMIT`` DOFs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: largest cell (DOFs) whose k = 0 spectrum is decomposed densely for the sum over modes
DENSE_LIMIT = 4000
#: why a degenerate lowest optical cut-off is refused
DEGENERATE_REASON = ("the lowest optical cut-off is {g}-fold: the single-branch expansion needs a simple one (a "
                     "g x g expansion of the degenerate modes would be needed)")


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
class OpticalCurvature:
    """The lowest optical branch's exact expansion ``omega^2 = omega0^2 + k . T . k`` (module docstring).

    ``omega0`` rad/s; ``T`` [dim, dim] (rad/s)^2 mm^2; ``mode`` [nd] the ``k = 0`` mode (``M^1/2``-normalised,
    unit); ``index`` its place in the ascending ``k = 0`` spectrum.
    """

    omega0: float
    T: np.ndarray
    mode: np.ndarray
    index: int


def optical_curvature(bs) -> OpticalCurvature:
    """The exact ``omega_0`` and ``T`` of the lowest optical branch of ``bs`` (module docstring).  ValueError for a
    cell above ``DENSE_LIMIT`` DOFs, without optical branch, or with a degenerate lowest cut-off."""
    from grainmech.runtime.mechanics.optical import lowest_optical

    if bs.n_dofs > DENSE_LIMIT:
        raise ValueError(f"the optical expansion decomposes the k = 0 spectrum densely: the cell has {bs.n_dofs} "
                         f"DOFs, more than {DENSE_LIMIT}")
    D0, D1, D2 = bloch_expansion(bs)
    lam, V = np.linalg.eigh(D0)
    members = lowest_optical(np.sqrt(np.clip(lam, 0.0, None)))
    if len(members) != 1:
        raise ValueError(DEGENERATE_REASON.format(g=len(members)))
    (i0,) = members
    v, lam0 = V[:, i0], float(lam[i0])
    others = np.arange(lam.size) != i0
    # the sum over the other modes, mode by mode: couplings <v|D1_i|m>, weights 1 / (lam0 - lam_m)
    c = np.stack([V[:, others].T @ (D1[i] @ v) for i in range(bs.dim)])      # [dim, nd - 1], imaginary
    w = 1.0 / (lam0 - lam[others])
    T = np.empty((bs.dim, bs.dim))
    for i in range(bs.dim):
        for j in range(bs.dim):
            T[i, j] = float(v @ (D2[i][j] @ v)) + float(np.real(np.sum(c[i] * np.conj(c[j]) * w)))
    T = 0.5 * (T + T.T)
    if not (np.isfinite(lam0) and np.all(np.isfinite(T))):
        raise ValueError("the optical expansion is not finite: the k = 0 spectrum has a non-finite value")
    return OpticalCurvature(omega0=float(np.sqrt(lam0)), T=T, mode=v, index=int(i0))


def split_curvature(T: np.ndarray, omega0: float) -> tuple[np.ndarray, np.ndarray]:
    """``(T_+, L)``: the positive part of ``T`` and ``L = -T_- / omega0^2`` (module docstring), both positive
    semi-definite, with ``T_+ - omega0^2 L = T``."""
    T = np.asarray(T, dtype=float)
    ev, E = np.linalg.eigh(0.5 * (T + T.T))
    plus = (E * np.clip(ev, 0.0, None)) @ E.T
    minus = (E * np.clip(ev, None, 0.0)) @ E.T
    return plus, -minus / omega0 ** 2


@dataclass(frozen=True)
class HFHOptical:
    """The stabilised optical branch ``(1 + k . L . k) omega^2 = omega0^2 + k . T_+ . k`` (module docstring)."""

    omega0: float
    T: np.ndarray
    T_plus: np.ndarray
    L: np.ndarray
    determined: tuple = ("omega_0 (the k = 0 spectrum)", "T (exact second-order expansion at k = 0)",
                         "T_+ and L = -T_- / omega_0^2 (the split of T by its eigenvalues)")
    fitted: tuple = ()
    stable: bool = True

    @classmethod
    def from_bloch(cls, bs) -> "HFHOptical":
        cur = optical_curvature(bs)
        plus, L = split_curvature(cur.T, cur.omega0)
        return cls(omega0=cur.omega0, T=cur.T, T_plus=plus, L=L)

    def omega(self, wavevectors) -> np.ndarray:
        """``omega`` [m] rad/s of the optical branch at ``wavevectors`` [m, dim] 1/mm."""
        k = np.asarray(wavevectors, dtype=float)
        num = self.omega0 ** 2 + np.einsum("mi,ij,mj->m", k, self.T_plus, k)
        den = 1.0 + np.einsum("mi,ij,mj->m", k, self.L, k)
        return np.sqrt(num / den)

    def to_dict(self) -> dict:
        return {"rule": "(1 + k.L.k) omega^2 = omega_0^2 + k.T_+.k, T_+ - omega_0^2 L = T (the exact expansion)",
                "omega0_rad_s": self.omega0, "T_rad2_s2_mm2": self.T.tolist(), "T_plus_rad2_s2_mm2":
                self.T_plus.tolist(), "L_mm2": self.L.tolist(), "determined": list(self.determined), "fitted": []}
