"""Voigt, Reuss and Hill averages over all rotations SO(3) of 3-D tensors (Section 4.2 in 3-D, Hill 1952).

An RVE made of a unit cell in every orientation ``Q`` in SO(3), with the Haar (uniform) measure.
A full-index tensor of rank ``r`` rotates as ``T'_{i1..ir} = Q_{i1 a1} ... Q_{ir ar} T_{a1..ar}``.

Exactness: projection onto the isotropic tensors.  ``T -> Q . T`` is an orthogonal
representation of SO(3) on ``(R^3)^{(x) r}`` (Frobenius inner product), so its Haar average
``P T = int Q . T dQ`` is the *orthogonal projector onto the tensors fixed by every rotation*
(``P`` is idempotent, self-adjoint and its range is the invariant subspace: the standard
averaging argument).  By the first fundamental theorem of invariant theory for SO(3) (Weyl),
isotropic tensors of even rank are combinations of products of Kronecker deltas (terms with
``e_ijk`` come in pairs, and ``e e`` is a determinant of deltas):

* rank 4: ``d_ij d_kl``, ``d_ik d_jl``, ``d_il d_jk`` (3 tensors, independent);
* rank 6: the 15 products of three deltas over the pairings of six indices (independent in 3-D:
  the first relation among delta products in dimension n appears at rank 2 (n + 1) = 8).

So ``P T = sum_p x_p B_p`` with ``Gram x = (<B_p, T>)_p``: an exact finite computation (no
quadrature, no sampling), valid for any tensor (no symmetry assumed).  The tests check it
against an independent product quadrature over Euler angles and against the closed forms
(the rotation average of ``<K n n>_xi`` is the isotropic closed form, whatever xi is).

* Voigt: ``P T`` of the stiffness.
* Reuss: the inverse of ``P`` of the compliance; compliance = the pseudo-inverse of the
  symmetric part of ``T`` viewed as a matrix over its first and last ``r/2`` indices (9x9,
  27x27; an orthonormal packing, so ``pinv(R M R^T) = R pinv(M) R^T`` and the compliance rotates
  as a tensor of the same rank).
* Hill: ``(Voigt + Reuss) / 2``.

Singular tensors (stated, never hidden).  As in 2-D (``grainmech.runtime.continuum.averaging``),
Reuss is ``Z (Z^T S Z)^+ Z^T``, ``S = P(pinv(M))``, ``Z`` a basis of the orthogonal complement of
``W``, the smallest rotation-invariant subspace containing ``null(M)``: the limit of a vanishing
stiffness on the rotated null spaces.  ``W`` is computed exactly from the Lie algebra: a subspace
is invariant under the connected group SO(3) iff it is invariant under the three infinitesimal
rotations, so ``W`` is the closure of ``null(M)`` under them.  When ``null(M)`` is invariant
(the antisymmetric strains in the null space of ``C^M``; the ``psi`` antisymmetric in ``(j, k)``
of an ``A`` identified by eq. (27)), ``W = null(M)`` and Reuss is the plain pseudo-inverse average.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from grainmech.derive import notation_3d as N3

RANKS = {"C_M": 4, "C_m": 4, "A": 6}
SHAPES = N3.MATRIX_SHAPES


def _pairings(items: tuple[int, ...]):
    if not items:
        yield ()
        return
    a = items[0]
    for k in range(1, len(items)):
        rest = items[1:k] + items[k + 1:]
        for p in _pairings(rest):
            yield ((a, items[k]),) + p


@lru_cache(maxsize=None)
def isotropic_basis(rank: int) -> np.ndarray:
    """The products of Kronecker deltas over all pairings of ``rank`` indices, [n_pairings] + [3]*rank.

    3 tensors for rank 4, 15 for rank 6 (a basis of the isotropic tensors of that rank)."""
    if rank % 2 or rank < 2:
        raise ValueError(f"isotropic basis: rank must be even and >= 2, got {rank}")
    out = []
    for p in _pairings(tuple(range(rank))):
        B = np.zeros((3,) * rank)
        for idx in itertools.product(range(3), repeat=rank):
            if all(idx[a] == idx[b] for a, b in p):
                B[idx] = 1.0
        out.append(B)
    out = np.array(out)
    out.setflags(write=False)
    return out


def rotate(T, Q) -> np.ndarray:
    """``T'_{i..} = Q_ia Q_jb ... T_{ab..}`` for a full-index 3-D tensor ``T`` [3]*r and ``Q`` [..., 3, 3]."""
    T = np.asarray(T, dtype=float)
    Q = np.asarray(Q, dtype=float)
    if any(d != 3 for d in T.shape):
        raise ValueError(f"rotate: a full-index 3-D tensor has shape (3, 3, ...), got {T.shape}")
    if Q.shape[-2:] != (3, 3):
        raise ValueError(f"rotate: Q must have shape [..., 3, 3], got {Q.shape}")
    r = T.ndim
    src, dst = "abcdef"[:r], "ABCDEF"[:r]
    ops = ",".join(f"...{dst[k]}{src[k]}" for k in range(r))
    return np.einsum(f"{ops},{src}->...{dst}", *([Q] * r), T, optimize=True)


def rotation_average(T) -> np.ndarray:
    """Exact Haar mean over SO(3) of the rotated ``T`` [3]*r (even r >= 2): its isotropic projection."""
    T = np.asarray(T, dtype=float)
    B = isotropic_basis(T.ndim)
    flatB = B.reshape(len(B), -1)
    gram = flatB @ flatB.T
    coef = np.linalg.solve(gram, flatB @ T.reshape(-1))
    return (coef @ flatB).reshape(T.shape)


def _generators(half: int) -> list[np.ndarray]:
    """Infinitesimal rotations L_a (x) I.. + I (x) L_a .. on (R^3)^{(x) half}, row-major index order."""
    eps = np.zeros((3, 3, 3))
    for i, j, k in itertools.permutations(range(3)):
        eps[i, j, k] = np.linalg.det(np.eye(3)[[i, j, k]])
    out = []
    for a in range(3):
        L = -eps[a]
        G = np.zeros((3 ** half, 3 ** half))
        for slot in range(half):
            mats = [np.eye(3)] * half
            mats[slot] = L
            K = np.ones((1, 1))
            for m in mats:
                K = np.kron(K, m)
            G += K
        out.append(G)
    return out


def _orth(A: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    if A.size == 0 or A.shape[1] == 0:
        return np.zeros((A.shape[0], 0))
    U, s, _ = np.linalg.svd(A, full_matrices=False)
    return U[:, s > rtol * max(float(s[0]), 1.0)]


def invariant_closure(null: np.ndarray, half: int) -> np.ndarray:
    """Orthonormal basis of the smallest SO(3)-invariant subspace containing the columns of ``null``."""
    W = _orth(null)
    if W.shape[1] == 0:
        return W
    gens = _generators(half)
    while True:
        W2 = _orth(np.concatenate([W] + [g @ W for g in gens], axis=1))
        if W2.shape[1] == W.shape[1]:
            return W
        W = W2


def reuss_full(T, rcond: float = 1e-10) -> tuple[np.ndarray, dict]:
    """Reuss SO(3) average of a full-index tensor of even rank, with the null-space diagnostics."""
    T = np.asarray(T, dtype=float)
    r = T.ndim
    if r % 2 or r == 0:
        raise ValueError(f"Reuss average needs an even-rank tensor, got rank {r}")
    half = r // 2
    d = 3 ** half
    M = T.reshape(d, d)
    norm = float(np.linalg.norm(M))
    asym = float(np.linalg.norm(M - M.T) / norm) if norm > 0 else 0.0
    w, V = np.linalg.eigh((M + M.T) / 2)
    scale = float(np.max(np.abs(w))) if w.size else 0.0
    keep = np.abs(w) > rcond * scale if scale > 0 else np.zeros(d, dtype=bool)
    null = V[:, ~keep]
    S = (V[:, keep] / w[keep]) @ V[:, keep].T
    S_mean = rotation_average(S.reshape(T.shape)).reshape(d, d)
    W = invariant_closure(null, half)
    Z = _orth(np.eye(d) - W @ W.T) if W.shape[1] else np.eye(d)
    reuss = Z @ np.linalg.pinv(Z.T @ S_mean @ Z, rcond=rcond, hermitian=True) @ Z.T if Z.shape[1] else np.zeros((d, d))
    info = {"rank": int(keep.sum()), "dim": d, "null_space": null,
            "null_space_invariant": bool(W.shape[1] == null.shape[1]), "soft_span_dim": int(W.shape[1]),
            "asymmetry": asym}
    return reuss.reshape(T.shape), info


@dataclass(frozen=True)
class VRH3D:
    """Voigt / Reuss / Hill SO(3) averages of one 3-D tensor (conventions' 3-D matrix forms).

    kind : "C_M" [6, 6] (Voigt), "C_m" [9, 9] or "A" [27, 27]; ``*_full``: [3]*4 or [3]*6.
    rank, dim : rank of the tensor as a symmetric matrix over the full index basis (9x9 or 27x27).
    null_space : [dim, dim - rank]; null_space_invariant, soft_span_dim : see the module docstring.
    isotropic : the Voigt average as coefficients on :func:`isotropic_basis` (for rank 4:
        ``(lambda, mu, mu')`` of ``lambda d_ij d_kl + mu d_ik d_jl + mu' d_il d_jk``).
    """

    kind: str
    voigt: np.ndarray
    reuss: np.ndarray
    hill: np.ndarray
    voigt_full: np.ndarray
    reuss_full: np.ndarray
    hill_full: np.ndarray
    rank: int
    dim: int
    null_space: np.ndarray
    null_space_invariant: bool
    soft_span_dim: int
    asymmetry: float
    isotropic: np.ndarray
    note: str = field(default="")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "voigt": self.voigt.tolist(), "reuss": self.reuss.tolist(),
                "hill": self.hill.tolist(), "rank": self.rank, "dim": self.dim,
                "null_space_invariant": self.null_space_invariant, "soft_span_dim": self.soft_span_dim,
                "asymmetry": self.asymmetry, "isotropic": self.isotropic.tolist(), "note": self.note}


def to_full(matrix, kind: str) -> np.ndarray:
    """3-D matrix form -> full-index tensor (``C^M``: its minor-symmetric tensor)."""
    M = N3.check_matrix(matrix, kind)
    return {"C_M": N3.C_M_full, "C_m": N3.C_m_full, "A": N3.A_full}[kind](M)


def from_full(T, kind: str) -> np.ndarray:
    return {"C_M": N3.C_M_matrix, "C_m": N3.C_m_matrix, "A": N3.A_matrix}[kind](T)


def isotropic_coefficients(T) -> np.ndarray:
    """Coefficients of the rotation average of ``T`` on :func:`isotropic_basis` (its pairing order)."""
    T = np.asarray(T, dtype=float)
    B = isotropic_basis(T.ndim).reshape(-1, T.size)
    return np.linalg.solve(B @ B.T, B @ T.reshape(-1))


def vrh(matrix, kind: str, rcond: float = 1e-10) -> VRH3D:
    """Voigt, Reuss and Hill SO(3) averages of a 3-D ``matrix`` of ``kind`` (module docstring)."""
    T = to_full(matrix, kind)
    V = rotation_average(T)
    R, info = reuss_full(T, rcond)
    H = (V + R) / 2
    parts = [f"{kind} (3-D): rank {info['rank']} of {info['dim']} over the full index basis"]
    if info["null_space"].shape[1]:
        parts.append(f"null space of dimension {info['null_space'].shape[1]}, "
                     + ("rotation invariant: Reuss = inverse of the mean pseudo-inverse on the common range"
                        if info["null_space_invariant"] else
                        f"NOT rotation invariant: the rotated null spaces span {info['soft_span_dim']} dimensions, "
                        "on which the Reuss stiffness is 0 (limit of a vanishing stiffness there)"))
    if info["asymmetry"] > 1e-12:
        parts.append(f"input asymmetry |M - M^T|/|M| = {info['asymmetry']:.2e}; Reuss used the symmetric part")
    parts.append("exact SO(3) average by projection onto the isotropic tensors")
    return VRH3D(kind=kind, voigt=from_full(V, kind), reuss=from_full(R, kind), hill=from_full(H, kind),
                 voigt_full=V, reuss_full=R, hill_full=H, rank=info["rank"], dim=info["dim"],
                 null_space=info["null_space"], null_space_invariant=info["null_space_invariant"],
                 soft_span_dim=info["soft_span_dim"], asymmetry=info["asymmetry"],
                 isotropic=isotropic_coefficients(T), note="; ".join(parts) + ".")


def vrh_all(tensors: dict, rcond: float = 1e-10) -> dict[str, VRH3D]:
    """:func:`vrh` for each of "C_M", "C_m", "A" present (and not None) in ``tensors``."""
    return {k: vrh(tensors[k], k, rcond) for k in RANKS if tensors.get(k) is not None}
