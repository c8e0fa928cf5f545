"""Voigt, Reuss and Hill averages over rotations of a unit cell (Section 4.2, Hill 1952).

The RVE of Section 4.2 is made of unit cells in every orientation ``phi`` in
``[0, 2 pi)`` with equal weight.  A full-index tensor of rank ``r`` rotates as

    T'_{i1..ir}(phi) = Q_{i1 a1} ... Q_{ir ar} T_{a1..ar},   Q = [[cos, -sin], [sin, cos]](phi),

and, viewing an even-rank tensor as a matrix over its first and last ``r/2``
indices (4x4 for rank 4, the row-major reshape of ``[2,2,2,2]``; 8x8 for rank
6, which is exactly the conventions' matrix of ``A``), as ``M'(phi) = R M R^T``
with ``R = Q (x) ... (x) Q`` (``r/2`` factors), an orthogonal matrix.

* Voigt: ``<T'>`` = mean over ``phi`` of the rotated stiffness.
* Reuss: inverse of the mean of the rotated compliances, compliance = the
  Moore-Penrose pseudo-inverse of ``M`` (its inverse restricted to its range).
* Hill: ``(Voigt + Reuss) / 2``.

Exactness (why a few angles are enough).  Each entry of ``T'(phi)`` is a sum
of products of ``r`` entries of ``Q``, each ``cos phi`` or ``+-sin phi``: a
homogeneous trigonometric polynomial of degree ``r``, i.e. a combination of
``exp(i k phi)`` with ``|k| <= r``.  The equispaced trapezoid rule with ``N``
points ``phi_j = 2 pi j / N`` gives ``(1/N) sum_j exp(i k phi_j) = 1`` if ``N``
divides ``k`` and ``0`` otherwise, while the exact mean is ``1`` for ``k = 0``
and ``0`` otherwise; for ``0 < |k| <= r < N`` no such ``k`` is a multiple of
``N``, so the rule is exact whenever ``N >= r + 1``.  We use ``N = r + 2`` by
default.  Since ``R`` is orthogonal, ``pinv(R M R^T) = R pinv(M) R^T``: the
rotated compliance is the rotation of the compliance, again a trigonometric
polynomial of degree ``r``, and the same rule averages it exactly.

Singular tensors (stated, never hidden).  ``C^M`` as a full tensor is its
minor-symmetric projection (``grainmech.derive.notation``): the antisymmetric strain
``(e12 - e21)/sqrt 2`` is always in its null space.  An ``A`` identified by
the experiments of eq. (27) sees only the part of ``psi_ij,k`` symmetric in
``(j, k)`` (``J_jk = l_j l_k / 2`` is symmetric), so its rows/columns 112/121
and 212/221 coincide and ``psi_ijk = v_i e_jk`` (antisymmetric in ``(j, k)``) is
in its null space.  Both null spaces are rotation invariant
(``Q e Q^T = det(Q) e = e``), so every rotated compliance has the same range
and the pseudo-inverse average is the Reuss average of the tensor on that
range.  This is checked, not assumed: the code forms the span ``W`` of the
rotated null spaces (from ``2 r + 1`` equispaced angles, which determine a
trigonometric polynomial of degree ``r``) and returns

    Reuss = Z (Z^T S Z)^{-1} Z^T,   S = <R pinv(M) R^T>,   Z = basis of W-perp,

which is the limit of the Reuss average when the null directions are given a
vanishing stiffness (infinite compliance).  When the null space is invariant
(``W = null(M)``) this is exactly ``pinv(S)``; otherwise the Reuss stiffness is
zero on all of ``W`` and the note says so.  Reuss uses the symmetric part of
``M`` (stiffness tensors of the model are major-symmetric); the asymmetry of
the input is reported in the note.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grainmech.derive import notation


def rotation_matrix(phi) -> np.ndarray:
    """``Q(phi) = [[cos, -sin], [sin, cos]]``, shape ``phi.shape + (2, 2)`` (counter-clockwise)."""
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def rotate(T, phi) -> np.ndarray:
    """Rotate a full-index tensor: ``T'_{i..} = Q_ia Q_jb ... T_{ab..}``.

    ``T`` has shape ``(2,)*r`` for any rank ``r >= 0`` (no batch axes: the rank is
    ``T.ndim``); ``phi`` is a number or an array of angles (rad).  Returns shape
    ``phi.shape + (2,)*r``.
    """
    T = np.asarray(T, dtype=float)
    if any(d != 2 for d in T.shape):
        raise ValueError(f"rotate: a full-index 2-D tensor has shape (2, 2, ...), got {T.shape}")
    phi = np.asarray(phi, dtype=float)
    Q = rotation_matrix(phi)
    b, r = phi.ndim, T.ndim
    out = np.broadcast_to(T, phi.shape + T.shape).copy()
    QT = np.swapaxes(Q, -1, -2).reshape(phi.shape + (1,) * max(r - 1, 0) + (2, 2))
    for p in range(r):
        # bring axis p last, contract with Q^T (out_a Q^T_ai = Q_ia out_a), put it back
        moved = np.moveaxis(out, b + p, -1)
        moved = (moved[..., None, :] @ QT)[..., 0, :]
        out = np.moveaxis(moved, -1, b + p)
    return out


def quadrature_angles(n: int) -> np.ndarray:
    """Equispaced angles ``2 pi j / n``, ``j = 0..n-1``: exact means of trig polynomials of degree < n."""
    return 2.0 * np.pi * np.arange(n) / n


def _check_angles(rank: int, n_angles: int | None) -> int:
    n = rank + 2 if n_angles is None else int(n_angles)
    if n < rank + 1:
        raise ValueError(f"n_angles={n} is too few for a rank-{rank} tensor: the trapezoid rule is exact only "
                         f"for n_angles >= rank + 1 = {rank + 1}")
    return n


def rotation_average(T, n_angles: int | None = None) -> np.ndarray:
    """Exact mean over ``phi in [0, 2pi)`` of ``rotate(T, phi)`` (Voigt average), shape of ``T``."""
    T = np.asarray(T, dtype=float)
    n = _check_angles(T.ndim, n_angles)
    return rotate(T, quadrature_angles(n)).mean(axis=0)


def _kron_rotation(phi: np.ndarray, half: int) -> np.ndarray:
    """``R = Q (x) ... (x) Q`` (``half`` factors), [n, 2^half, 2^half], row-major index order."""
    Q = rotation_matrix(phi)
    R = np.ones(phi.shape + (1, 1))
    for _ in range(half):
        R = np.einsum("nab,nij->naibj", R, Q).reshape(phi.shape + (R.shape[-1] * 2, R.shape[-1] * 2))
    return R


def _orth(A: np.ndarray, rtol: float) -> np.ndarray:
    """Orthonormal basis of the column space of ``A`` (columns with singular value > rtol * scale)."""
    if A.size == 0:
        return np.zeros((A.shape[0], 0))
    U, s, _ = np.linalg.svd(A, full_matrices=False)
    scale = max(float(s[0]) if s.size else 0.0, 1.0)
    return U[:, s > rtol * scale]


@dataclass(frozen=True)
class VRH:
    """Voigt / Reuss / Hill rotation averages of one tensor (conventions' matrix forms).

    Attributes
    ----------
    kind : "C_M" [3, 3], "C_m" [4, 4] or "A" [8, 8].
    voigt, reuss, hill : the averaged matrices.
    voigt_full, reuss_full, hill_full : the same as full-index tensors, [2]*4 or [2]*6.
    rank : rank of the tensor as a symmetric matrix over the full index basis (4x4 or 8x8).
    dim : that matrix's size (4 or 8).
    null_space : [dim, dim - rank] orthonormal basis of its null space (full index basis,
        row-major order of the index pairs / triples).
    null_space_invariant : every rotation maps the null space onto itself, so the
        pseudo-inverse average is well defined.
    soft_span_dim : dimension of the span of the rotated null spaces (= dim - rank when invariant).
    asymmetry : ``|M - M^T| / |M|`` (Frobenius) of the input; Reuss used the symmetric part.
    n_angles : quadrature angles used (exact for ``n_angles >= rank_of_tensor + 1``).
    note : plain-language statement of the above.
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
    n_angles: int
    note: str = field(default="")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "voigt": self.voigt.tolist(), "reuss": self.reuss.tolist(),
                "hill": self.hill.tolist(), "rank": self.rank, "dim": self.dim,
                "null_space": self.null_space.tolist(), "null_space_invariant": self.null_space_invariant,
                "soft_span_dim": self.soft_span_dim, "asymmetry": self.asymmetry,
                "n_angles": self.n_angles, "note": self.note}


def to_full(matrix, kind: str) -> np.ndarray:
    """Conventions' matrix form -> full-index tensor (``C^M``: its minor-symmetric tensor)."""
    M = notation.check_matrix(matrix, kind)
    return {"C_M": notation.C_M_full, "C_m": notation.C_m_full, "A": notation.A_full}[kind](M)


def from_full(T, kind: str) -> np.ndarray:
    """Full-index tensor -> conventions' matrix form."""
    return {"C_M": notation.C_M_matrix, "C_m": notation.C_m_matrix, "A": notation.A_matrix}[kind](T)


def reuss_full(T, n_angles: int | None = None, rcond: float = 1e-10) -> tuple[np.ndarray, dict]:
    """Reuss rotation average of a full-index tensor of even rank, with the null-space diagnostics.

    Returns ``(reuss, info)``; ``info`` has keys rank, dim, null_space,
    null_space_invariant, soft_span_dim, asymmetry (see :class:`VRH`).
    """
    T = np.asarray(T, dtype=float)
    r = T.ndim
    if r % 2 or r == 0:
        raise ValueError(f"Reuss average needs an even-rank tensor, got rank {r}")
    n = _check_angles(r, n_angles)
    half = r // 2
    d = 2 ** half
    M = T.reshape(d, d)
    norm = float(np.linalg.norm(M))
    asym = float(np.linalg.norm(M - M.T) / norm) if norm > 0 else 0.0
    Ms = (M + M.T) / 2
    w, V = np.linalg.eigh(Ms)
    scale = float(np.max(np.abs(w))) if w.size else 0.0
    keep = np.abs(w) > rcond * scale if scale > 0 else np.zeros(d, dtype=bool)
    rank = int(keep.sum())
    null = V[:, ~keep]
    S = (V[:, keep] / w[keep]) @ V[:, keep].T  # pinv on the range
    R = _kron_rotation(quadrature_angles(n), half)
    S_mean = np.einsum("nia,ab,njb->ij", R, S, R) / n
    # span of the rotated null spaces: R(phi) null is a trig polynomial of degree r in phi,
    # so 2r + 1 equispaced samples span all of it
    R_span = _kron_rotation(quadrature_angles(2 * r + 1), half)
    W = _orth(np.concatenate(list(R_span @ null), axis=1) if null.shape[1] else np.zeros((d, 0)), 1e-8)
    invariant = W.shape[1] == null.shape[1]
    Z = _orth(np.eye(d) - W @ W.T, 1e-8) if W.shape[1] else np.eye(d)
    if Z.shape[1]:
        inner = Z.T @ S_mean @ Z
        reuss = Z @ np.linalg.pinv(inner, rcond=rcond, hermitian=True) @ Z.T
    else:
        reuss = np.zeros((d, d))
    info = {"rank": rank, "dim": d, "null_space": null, "null_space_invariant": bool(invariant),
            "soft_span_dim": int(W.shape[1]), "asymmetry": asym}
    return reuss.reshape(T.shape), info


def _null_description(kind: str, null: np.ndarray) -> str:
    if null.shape[1] == 0:
        return "no null space (invertible over the full index basis)"
    labels = {"C_M": ("11", "12", "21", "22"), "C_m": ("11", "12", "21", "22"), "A": notation.LABELS_A}[kind]
    vecs = []
    for v in null.T:
        v = v / v[np.argmax(np.abs(v))]
        terms = [f"{c:+.3g}*{lab}" for c, lab in zip(v, labels) if abs(c) > 1e-9]
        vecs.append("(" + " ".join(terms) + ")")
    return f"null space of dimension {null.shape[1]} spanned by " + ", ".join(vecs)


def vrh(matrix, kind: str, n_angles: int | None = None, rcond: float = 1e-10) -> VRH:
    """Voigt, Reuss and Hill rotation averages of ``matrix`` (Section 4.2).

    ``kind`` is "C_M" (3x3 over (11, 22, 12), strain (e11, e22, 2 e12); averaged as
    its minor-symmetric full tensor), "C_m" (4x4 over (11, 22, 12, 21)) or "A"
    (8x8, rows (ijk), columns (lmn)).  Exact for ``n_angles >= r + 1`` (default
    ``r + 2``; ``r`` = 4 or 6): see the module docstring for the proof and for the
    treatment of singular tensors.
    """
    T = to_full(matrix, kind)
    n = _check_angles(T.ndim, n_angles)
    V_full = rotation_average(T, n)
    R_full, info = reuss_full(T, n, rcond)
    H_full = (V_full + R_full) / 2
    parts = [f"{kind}: rank {info['rank']} of {info['dim']} over the full index basis; "
             + _null_description(kind, info["null_space"]) + "."]
    if info["null_space"].shape[1]:
        if info["null_space_invariant"]:
            parts.append("The null space is rotation invariant: Reuss = inverse of the mean pseudo-inverse "
                         "on the common range (stiffness 0 on the null space).")
        else:
            parts.append(f"The null space is NOT rotation invariant: the rotated null spaces span "
                         f"{info['soft_span_dim']} dimensions, on which the Reuss stiffness is 0 "
                         "(limit of a vanishing stiffness there).")
    if info["asymmetry"] > 1e-12:
        parts.append(f"Input asymmetry |M - M^T|/|M| = {info['asymmetry']:.2e}; Reuss used the symmetric part.")
    parts.append(f"Exact rotation average with {n} equispaced angles.")
    return VRH(kind=kind, voigt=from_full(V_full, kind), reuss=from_full(R_full, kind), hill=from_full(H_full, kind),
               voigt_full=V_full, reuss_full=R_full, hill_full=H_full, rank=info["rank"], dim=info["dim"],
               null_space=info["null_space"], null_space_invariant=info["null_space_invariant"],
               soft_span_dim=info["soft_span_dim"], asymmetry=info["asymmetry"], n_angles=n, note=" ".join(parts))
