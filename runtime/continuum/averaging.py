"""Voigt, Reuss and Hill averages over rotations of a unit cell (Section 4.2, Hill 1952), in 2-D and 3-D.

The RVE of Section 4.2 is made of unit cells in every orientation with equal weight: every angle
``phi`` in 2-D (``grainmech.runtime.continuum.so2``: an equispaced rule, exact for the
trigonometric polynomials the rotated tensors are), every rotation of SO(3) with the Haar measure
in 3-D (``grainmech.runtime.continuum.so3``: the projection onto the isotropic tensors).  What
follows is the same in both dimensions; ``dim`` selects the group and the notation
(``grainmech.derive.notation``).

* Voigt: ``<T'>`` = mean over rotations of the rotated stiffness.
* Reuss: inverse of the mean of the rotated compliances, compliance = the Moore-Penrose
  pseudo-inverse of ``M``, the even-rank tensor as a matrix over its first and last ``r/2``
  indices (its inverse restricted to its range; the packing is orthonormal, so ``pinv(R M R^T) =
  R pinv(M) R^T`` and the compliance rotates as a tensor of the same rank).
* Hill: ``(Voigt + Reuss) / 2``.

Singular tensors (stated, never hidden).  ``C^M`` as a full tensor is its minor-symmetric
projection (``grainmech.derive.notation``): the antisymmetric strains are always in its null
space.  An ``A`` identified by the experiments of eq. (27) sees only the part of ``psi_ij,k``
symmetric in ``(j, k)`` (``J_jk = l_j l_k / 2`` is symmetric), so its rows/columns 112/121 and
212/221 coincide and ``psi_ijk`` antisymmetric in ``(j, k)`` is in its null space.  Both null
spaces are rotation invariant, so every rotated compliance has the same range and the
pseudo-inverse average is the Reuss average of the tensor on that range.  This is checked, not
assumed: the code forms the span ``W`` of the rotated null spaces (the smallest invariant
subspace containing ``null(M)``) and returns

    Reuss = Z (Z^T S Z)^+ Z^T,   S = <R pinv(M) R^T>,   Z = basis of W-perp,

which is the limit of the Reuss average when the null directions are given a vanishing
stiffness (infinite compliance).  When the null space is invariant (``W = null(M)``) this is
exactly ``pinv(S)``; otherwise the Reuss stiffness is zero on all of ``W`` and the note says so.
Reuss uses the symmetric part of ``M`` (stiffness tensors of the model are major-symmetric); the
asymmetry of the input is reported in the note.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from grainmech.derive import notation
from grainmech.runtime.continuum import so2, so3
from grainmech.runtime.continuum.so2 import quadrature_angles, rotate, rotation_average, rotation_matrix  # noqa: F401

#: Dimensions with a rotation group here.
DIMS = (2, 3)


@dataclass(frozen=True)
class VRH:
    """Voigt / Reuss / Hill rotation averages of one tensor (conventions' matrix forms).

    Attributes
    ----------
    kind : "C_M", "C_m" or "A": [3, 3], [4, 4], [8, 8] in 2-D; [6, 6], [9, 9], [27, 27] in 3-D.
    voigt, reuss, hill : the averaged matrices.
    voigt_full, reuss_full, hill_full : the same as full-index tensors, [d]*4 or [d]*6.
    rank : rank of the tensor as a symmetric matrix over the full index basis (d^2 or d^3 square).
    dim : that matrix's size (4 or 8 in 2-D, 9 or 27 in 3-D).
    null_space : [dim, dim - rank] orthonormal basis of its null space (full index basis,
        row-major order of the index pairs / triples).
    null_space_invariant : every rotation maps the null space onto itself, so the
        pseudo-inverse average is well defined.
    soft_span_dim : dimension of the span of the rotated null spaces (= dim - rank when invariant).
    asymmetry : ``|M - M^T| / |M|`` (Frobenius) of the input; Reuss used the symmetric part.
    n_angles : 2-D: quadrature angles used (exact for ``n_angles >= rank_of_tensor + 1``); 3-D: None.
    isotropic : 3-D: the Voigt average as coefficients on ``so3.isotropic_basis`` (for rank 4:
        ``(lambda, mu, mu')`` of ``lambda d_ij d_kl + mu d_ik d_jl + mu' d_il d_jk``); 2-D: None.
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
    n_angles: int | None = None
    isotropic: np.ndarray | None = None
    note: str = field(default="")

    def to_dict(self) -> dict:
        """JSON-ready fields (not the full-index tensors); ``n_angles`` / ``isotropic`` where they apply."""
        out = {"kind": self.kind, "voigt": self.voigt.tolist(), "reuss": self.reuss.tolist(),
               "hill": self.hill.tolist(), "rank": self.rank, "dim": self.dim,
               "null_space": self.null_space.tolist(), "null_space_invariant": self.null_space_invariant,
               "soft_span_dim": self.soft_span_dim, "asymmetry": self.asymmetry}
        if self.n_angles is not None:
            out["n_angles"] = self.n_angles
        if self.isotropic is not None:
            out["isotropic"] = self.isotropic.tolist()
        out["note"] = self.note
        return out


def _check_dim(dim: int) -> int:
    if dim not in DIMS:
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    return dim


def to_full(matrix, kind: str, dim: int = 2) -> np.ndarray:
    """Conventions' matrix form -> full-index tensor (``C^M``: its minor-symmetric tensor)."""
    n = notation.table(_check_dim(dim))
    M = n.check_matrix(matrix, kind)
    return {"C_M": n.C_M_full, "C_m": n.C_m_full, "A": n.A_full}[kind](M)


def from_full(T, kind: str, dim: int = 2) -> np.ndarray:
    """Full-index tensor -> conventions' matrix form."""
    n = notation.table(_check_dim(dim))
    return {"C_M": n.C_M_matrix, "C_m": n.C_m_matrix, "A": n.A_matrix}[kind](T)


def reuss_average(T, dim: int, n_angles: int | None = None, rcond: float = 1e-10) -> tuple[np.ndarray, dict]:
    """Reuss rotation average of a full-index tensor ``T`` [dim]*r of even rank, with the null-space diagnostics.

    ``n_angles`` (2-D only) as in :func:`so2.rotation_average`.  Returns ``(reuss, info)``; ``info``
    has keys rank, dim, null_space, null_space_invariant, soft_span_dim, asymmetry (see :class:`VRH`).
    """
    _check_dim(dim)
    T = np.asarray(T, dtype=float)
    r = T.ndim
    if r % 2 or r == 0:
        raise ValueError(f"Reuss average needs an even-rank tensor, got rank {r}")
    half = r // 2
    if dim == 2:
        n = so2.check_angles(r, n_angles)
        mean = lambda S: so2.matrix_average(S, half, n)  # noqa: E731
        span = lambda V: so3.orth(so2.rotated_columns(V, half)) if V.shape[1] else V  # noqa: E731
    else:
        mean = lambda S: so3.matrix_average(S, half)  # noqa: E731
        span = lambda V: so3.invariant_closure(V, half)  # noqa: E731
    d = dim ** half
    M = T.reshape(d, d)
    norm = float(np.linalg.norm(M))
    asym = float(np.linalg.norm(M - M.T) / norm) if norm > 0 else 0.0
    w, V = np.linalg.eigh((M + M.T) / 2)
    scale = float(np.max(np.abs(w))) if w.size else 0.0
    keep = np.abs(w) > rcond * scale if scale > 0 else np.zeros(d, dtype=bool)
    null = V[:, ~keep]
    S_mean = mean((V[:, keep] / w[keep]) @ V[:, keep].T)  # mean of the rotated pinv on the range
    W = span(null)
    Z = so3.orth(np.eye(d) - W @ W.T) if W.shape[1] else np.eye(d)
    reuss = Z @ np.linalg.pinv(Z.T @ S_mean @ Z, rcond=rcond, hermitian=True) @ Z.T if Z.shape[1] else np.zeros((d, d))
    info = {"rank": int(keep.sum()), "dim": d, "null_space": null,
            "null_space_invariant": bool(W.shape[1] == null.shape[1]), "soft_span_dim": int(W.shape[1]),
            "asymmetry": asym}
    return reuss.reshape(T.shape), info


def reuss_full(T, n_angles: int | None = None, rcond: float = 1e-10) -> tuple[np.ndarray, dict]:
    """Reuss rotation average of a 2-D full-index tensor of even rank: :func:`reuss_average` with ``dim=2``."""
    return reuss_average(T, 2, n_angles, rcond)


def _null_description(null: np.ndarray, dim: int) -> str:
    if null.shape[1] == 0:
        return "no null space (invertible over the full index basis)"
    half = round(np.log(null.shape[0]) / np.log(dim))
    labels = ["".join(str(i + 1) for i in t) for t in itertools.product(range(dim), repeat=half)]
    vecs = []
    for v in null.T:
        v = v / v[np.argmax(np.abs(v))]
        terms = [f"{c:+.3g}*{lab}" for c, lab in zip(v, labels) if abs(c) > 1e-9]
        vecs.append("(" + " ".join(terms) + ")")
    return f"null space of dimension {null.shape[1]} spanned by " + ", ".join(vecs)


def vrh(matrix, kind: str, n_angles: int | None = None, rcond: float = 1e-10, *, dim: int | None = None) -> VRH:
    """Voigt, Reuss and Hill rotation averages of ``matrix`` (Section 4.2).

    ``kind`` is "C_M" (Voigt matrix, strain with engineering shears; averaged as its
    minor-symmetric full tensor), "C_m" or "A" in the matrix forms of ``grainmech.derive.notation``
    for dimension ``dim`` (default: the one the matrix's shape names, ``notation.dim_of_matrix``;
    a ``dim`` given must agree with it).  2-D: exact for ``n_angles >= r + 1`` (default ``r + 2``; ``r`` = 4 or
    6); 3-D: exact by projection (``n_angles`` must be None).  See the module docstring for the
    treatment of singular tensors.
    """
    dim = _check_dim(notation.dim_of_matrix(matrix, kind) if dim is None else dim)
    T = to_full(matrix, kind, dim)
    from grainmech.runtime.bounds import magnitudes

    magnitudes(f"vrh: {kind}", T)
    if dim == 2:
        n = so2.check_angles(T.ndim, n_angles)
        V_full, iso = so2.rotation_average(T, n), None
        how = f"Exact rotation average with {n} equispaced angles."
    else:
        if n_angles is not None:
            raise ValueError("n_angles applies to 2-D averages only (the SO(3) average is an exact projection)")
        n, V_full, iso = None, so3.rotation_average(T), so3.isotropic_coefficients(T)
        how = "Exact SO(3) average by projection onto the isotropic tensors."
    R_full, info = reuss_average(T, dim, n, rcond)
    H_full = (V_full + R_full) / 2
    parts = [f"{kind}{'' if dim == 2 else ' (3-D)'}: rank {info['rank']} of {info['dim']} over the full index basis; "
             + _null_description(info["null_space"], dim) + "."]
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
    parts.append(how)
    from grainmech.runtime.bounds import describe, finite_result

    finite_result(f"vrh of {kind}", {"voigt": V_full, "reuss": R_full}, describe(n_angles=n, dim=dim))
    return VRH(kind=kind, voigt=from_full(V_full, kind, dim), reuss=from_full(R_full, kind, dim),
               hill=from_full(H_full, kind, dim), voigt_full=V_full, reuss_full=R_full, hill_full=H_full,
               rank=info["rank"], dim=info["dim"], null_space=info["null_space"],
               null_space_invariant=info["null_space_invariant"], soft_span_dim=info["soft_span_dim"],
               asymmetry=info["asymmetry"], n_angles=n, isotropic=iso, note=" ".join(parts))


def vrh_all(tensors: dict, rcond: float = 1e-10, *, dim: int | None = None) -> dict[str, VRH]:
    """:func:`vrh` for each of "C_M", "C_m", "A" present (and not None) in ``tensors``."""
    return {k: vrh(tensors[k], k, rcond=rcond, dim=dim) for k in notation.TENSORS if tensors.get(k) is not None}
