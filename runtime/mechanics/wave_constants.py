"""Which part of the strain-gradient tensor A plane waves determine, and what the assemblies' long waves say.

A strain-gradient continuum (eqs. 14, 16 with ``phi_i,jk = u_i,jk``) carries the plane wave
``u = a e^{i k n.x}`` with

    rho omega^2 a = (k^2 Gamma(n) + k^4 Lambda(n)) a,
    Gamma_il(n) = C_ijlm n_j n_m,    Lambda_il(n) = A_ijklmn n_j n_k n_m n_n,

so, to order ``k^4``, each acoustic branch is ``rho omega^2 = c_b k^2 + d_b k^4`` with ``c_b`` the
eigenvalues of ``Gamma(n)``, ``a_b`` its unit eigenvectors and ``d_b(n) = a_b.Lambda(n).a_b``
(first-order perturbation).  ``Lambda(n)`` is a symmetric 2x2 matrix of quartic forms in ``n``:
it sees only the 15 sums

    lambda_{il,p} = sum of A_{ijk lmn} over the arrangements of (j, k, m, n) with p indices = 2
                    (i <= l in {1, 2}, p = 0..4),  Lambda_il(n) = sum_p lambda_{il,p} n1^(4-p) n2^p,

out of the 36 entries of the symmetric 8x8 A (21 with G = 0): the rest (how A splits between
``(j, k)`` and ``(m, n)`` beyond their total symmetrisation) does not enter any bulk plane wave.
The branches see only the diagonal ``a_b.Lambda.a_b``; whether the 15 sums are determined by
``d_b(n)`` over all directions, and how well, is the rank and conditioning of the linear map
:func:`design_matrix`, reported by :func:`fit_plane_wave_part`.

Sign: a positive semi-definite A gives ``Lambda(n) >= 0``, hence ``d_b >= 0`` (stiffening).  The
discrete ``d`` of :mod:`grainmech.runtime.mechanics.longwave` has two parts a strain-gradient
continuum does not have: ``-(c/rho) J`` (the inertia of the fluctuation field, a micro-inertia;
negative) and the second-order ``k^3`` coupling.  The fit therefore returns an *effective* A
(plane-wave part), which may be indefinite.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product

import numpy as np

from grainmech.derive import notation

#: (i, l) pairs (0-based) of the symmetric 2x2 Lambda and the powers p of n2 in n1^(4-p) n2^p.
PAIRS = ((0, 0), (0, 1), (1, 1))
POWERS = (0, 1, 2, 3, 4)
#: Names of the 15 plane-wave combinations, e.g. ``Lambda_12[n1^3 n2]``.
NAMES = tuple(f"Lambda_{i + 1}{l + 1}[n1^{4 - p} n2^{p}]" for (i, l) in PAIRS for p in POWERS)
#: relative singular value below which a combination counts as not determined
RANK_TOL = 1e-10


def quartic(A: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``Lambda_il(n) = A_ijklmn n_j n_k n_m n_n`` [m, 2, 2] for A [8, 8] (kN) and unit directions n [m, 2]."""
    Af = notation.A_full(0.5 * (np.asarray(A, dtype=float) + np.asarray(A, dtype=float).T))
    return np.einsum("ijklmn,aj,ak,am,an->ail", Af, n, n, n, n)


def combinations(A: np.ndarray) -> np.ndarray:
    """The 15 plane-wave sums ``lambda_{il,p}`` [15] (order of :data:`NAMES`) of an 8x8 A, kN."""
    Af = notation.A_full(0.5 * (np.asarray(A, dtype=float) + np.asarray(A, dtype=float).T))
    out = []
    for (i, l) in PAIRS:
        for p in POWERS:
            total = 0.0
            for j, k, m, q in product((0, 1), repeat=4):
                if j + k + m + q == p:
                    total += Af[i, j, k, l, m, q]
            out.append(total)
    return np.array(out)


def _basis_quartic(n: np.ndarray) -> np.ndarray:
    """[m, 15, 2, 2]: Lambda(n) for a unit value of each combination."""
    m = n.shape[0]
    out = np.zeros((m, 15, 2, 2))
    for r, ((i, l), p) in enumerate(product(PAIRS, POWERS)):
        mono = n[:, 0] ** (4 - p) * n[:, 1] ** p
        out[:, r, i, l] = mono
        out[:, r, l, i] = mono
    return out


def design_matrix(christoffel: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Rows ``d_b(n)`` per unit combination: [2 m, 15] for Christoffel matrices [m, 2, 2] at directions n [m, 2]."""
    _, a = np.linalg.eigh(christoffel)
    Bq = _basis_quartic(n)
    rows = [np.einsum("mk,mrkl,ml->mr", a[:, :, b], Bq, a[:, :, b]) for b in range(2)]
    return np.concatenate(rows, axis=0)


def plane_wave_d(A: np.ndarray, christoffel: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``d_b(n) = a_b.Lambda(n).a_b`` [m, 2] (kN) of a strain-gradient continuum, branches by ascending c."""
    _, a = np.linalg.eigh(christoffel)
    L = quartic(A, n)
    return np.stack([np.einsum("mk,mkl,ml->m", a[:, :, b], L, a[:, :, b]) for b in range(2)], axis=1)


@dataclass(frozen=True)
class PlaneWaveFit:
    """The plane-wave part of A fitted to the discrete ``d(n)``: see :func:`fit_plane_wave_part`.

    ``values`` [15] kN (minimum-norm least squares, order :data:`NAMES`); ``singular_values``
    [15] of the column-scaled design matrix; ``rank``; ``determined`` [15] bool (no component in
    the numerical null space); ``null_space`` [15 - rank, 15] (orthonormal rows, in the combinations themselves); ``residual`` relative 2-norm of
    ``d - d_fit``; ``angles`` [m] radians; ``d``, ``d_fit`` [m, 2] kN.
    """

    values: np.ndarray
    singular_values: np.ndarray
    rank: int
    determined: np.ndarray
    null_space: np.ndarray
    residual: float
    angles: np.ndarray
    d: np.ndarray
    d_fit: np.ndarray
    notes: list = field(default_factory=list)

    @property
    def condition(self) -> float:
        """Ratio of the largest to the smallest retained singular value."""
        s = self.singular_values[: self.rank]
        return float(s[0] / s[-1]) if self.rank else float("inf")

    def to_dict(self) -> dict:
        return {"names": list(NAMES), "values_kN": self.values.tolist(), "rank": self.rank,
                "singular_values": self.singular_values.tolist(), "condition": self.condition,
                "determined": self.determined.tolist(), "null_space": self.null_space.tolist(),
                "residual": self.residual, "notes": list(self.notes)}


def fit_plane_wave_part(christoffel: np.ndarray, d: np.ndarray, angles: np.ndarray) -> PlaneWaveFit:
    """Least squares for the 15 combinations from the branches' ``d_b`` at ``angles`` [m] (radians).

    ``christoffel`` [m, 2, 2] GPa and ``d`` [m, 2] kN from :meth:`LongWave.christoffel` and
    :meth:`LongWave.coefficients`.  Minimum-norm solution on the numerical range (relative
    singular values above :data:`RANK_TOL`); combinations with a component in the null space are
    ``determined = False``.
    """
    angles = np.asarray(angles, dtype=float)
    n = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    X = design_matrix(christoffel, n)
    y = np.concatenate([d[:, 0], d[:, 1]])
    scale = np.linalg.norm(X, axis=0)
    # a column at rounding level (a monomial that vanishes at every sampled direction but for round-off, as
    # n1^3 n2 at 0 and pi/2, where cos(pi/2) = 6e-17) is a zero column: scaled to unit norm it would be
    # 'determined' by the round-off (values of 1e45 kN measured)
    scale[scale <= RANK_TOL * scale.max()] = 1.0
    U, s, Vt = np.linalg.svd(X / scale, full_matrices=True)
    rank = int(np.sum(s > RANK_TOL * s[0]))
    coef = Vt[:rank].T @ ((U[:, :rank].T @ y) / s[:rank])
    values = coef / scale
    null = Vt[rank:] / scale[None, :]            # null vectors of X itself (unscaled combinations)
    if null.size:
        null = np.linalg.qr(null.T)[0].T
    determined = np.all(np.abs(null) < 1e-8, axis=0) if null.size else np.ones(15, dtype=bool)
    d_fit = (X @ values).reshape(2, -1).T
    res = float(np.linalg.norm(d_fit - d) / max(np.linalg.norm(d), 1e-300))
    notes = []
    if rank < 15:
        notes.append(f"plane waves determine {rank} of the 15 combinations; the null space mixes "
                     + ", ".join(NAMES[i] for i in np.flatnonzero(~determined)))
    return PlaneWaveFit(values=values, singular_values=s, rank=rank, determined=determined,
                        null_space=null, residual=res, angles=angles, d=np.asarray(d, dtype=float),
                        d_fit=d_fit, notes=notes)
