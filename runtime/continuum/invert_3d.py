"""Grain-pair constants from 3-D stiffness tensors by linear least squares (Section 4.3 in 3-D).

The 3-D closed forms (``generated/closed_forms_3d.py``, ``generated/harmonics_3d.py``) are
linear in the grain-pair constants, so a measured 3-D tensor gives them by linear least squares
on a design matrix whose columns are the closed forms at unit constants:

* ``C^M`` (6x6 Voigt)  -> ``K_n^M, K_s^M``;
* ``C^m`` (9x9)        -> ``K_n^m, K_s^m``;
* ``A = A^g + A^u`` (27x27) -> ``K_n^g, K_s^g, G, G_t``.

There is no ``K_ns`` in 3-D (``grainmech.derive.tensors_3d``: a tangent-plane isotropic contact
has none).  Fabric (:class:`Fabric3D`): ``l = 1`` and ``N_p = l2N_p`` for ``C^M``, ``C^m`` and
``A^u`` (``l^2 N_p -> sum |l|^2 / V``), ``N_p = l4N_p`` for ``A^g``; ``density="isotropic"`` uses
``xi = 1/(4 pi)`` (right for an SO(3)-averaged RVE, ``grainmech.runtime.continuum.averaging_3d``),
``density="measured"`` the spherical-harmonic coefficients of the contact directions weighted by
``|l|^2`` (``coeffs_l2``: ``C^M``, ``C^m``, ``A^u``) and ``|l|^4`` (``coeffs_l4``: ``A^g``), the
weights with which the closed forms reproduce an assembly's affine tensors exactly.

Fit, weighting and diagnostics are those of 2-D (``grainmech.runtime.continuum.invert``): the
symmetric part of the data, its upper triangle one equation per entry with weight 1, columns
scaled to unit norm, a truncated SVD (relative singular values ``<= rtol`` are the numerical
null space), constants with a component ``> 1e-8`` in a null vector ``undetermined`` and NaN,
condition numbers, residuals and standard errors; the result is the 2-D
:class:`~grainmech.runtime.continuum.invert.Inversion`.  An ``A`` identified by experiments that
see only ``psi_ij,k`` symmetric in ``(j, k)`` is fitted against ``P (A^g + A^u) P``
(``subspace="auto"`` detects it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grainmech.derive import notation_3d as N3
from grainmech.runtime.continuum.invert import Inversion, check_input, check_rtol, constants_vector, fit_design

NAMES: dict[str, tuple[str, ...]] = {
    "C_M": ("K_n^M", "K_s^M"),
    "C_m": ("K_n^m", "K_s^m"),
    "A": ("K_n^g", "K_s^g", "G", "G_t"),
}
SHAPES = N3.MATRIX_SHAPES
DENSITIES = ("isotropic", "measured")


def _coefficient_names() -> tuple[str, ...]:
    from grainmech.generated import harmonics_3d

    return harmonics_3d.COEFFICIENTS


@dataclass(frozen=True)
class Fabric3D:
    """Fabric of a 3-D assembly: ``N_p`` contacts per volume, ``l2N_p = sum |l|^2 / V``,
    ``l4N_p = sum |l|^4 / V``, and the harmonic coefficients ``a_lm`` (names of
    ``harmonics_3d.COEFFICIENTS``) of the contact directions weighted by |l|^2 and |l|^4."""

    N_p: float
    l2N_p: float
    l4N_p: float
    coeffs_l2: dict = field(default_factory=dict)
    coeffs_l4: dict = field(default_factory=dict)

    def __post_init__(self):
        for k in ("N_p", "l2N_p", "l4N_p"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float, np.floating)) and np.isfinite(v) and v > 0):
                raise ValueError(f"Fabric3D.{k} must be positive and finite, got {v!r}")
        names = set(_coefficient_names())
        for k in ("coeffs_l2", "coeffs_l4"):
            c = getattr(self, k)
            bad = sorted(set(c) - names)
            if bad:
                raise ValueError(f"Fabric3D.{k}: unknown coefficients {bad} (expected names like a2_m1)")
            if not all(np.isfinite(float(v)) for v in c.values()):
                raise ValueError(f"Fabric3D.{k} has non-finite coefficients")

    def to_dict(self) -> dict:
        return {"N_p": self.N_p, "l2N_p": self.l2N_p, "l4N_p": self.l4N_p,
                "coeffs_l2": dict(self.coeffs_l2), "coeffs_l4": dict(self.coeffs_l4)}


def fabric_from_branches(branches, volume: float) -> Fabric3D:
    """:class:`Fabric3D` of contacts with branch vectors ``branches`` [n, 3] in a volume ``volume``.

    Each contact is counted once; its direction and the opposite one give the same even harmonics,
    so the sign of a branch vector does not matter.  ``a_lm = sum w Y_lm(n) / sum w`` with
    ``w = |l|^2`` (resp. ``|l|^4``): then ``l2N_p <f>_xi = sum |l|^2 f(n) / V`` for every
    polynomial ``f`` of degree <= 6 that eqs. (29)-(31) average."""
    from grainmech.generated import harmonics_3d

    L = np.asarray(branches, dtype=float)
    if L.ndim != 2 or L.shape[1] != 3 or L.shape[0] == 0:
        raise ValueError(f"branches must be a non-empty [n, 3] array, got shape {L.shape}")
    if not np.all(np.isfinite(L)):
        raise ValueError("branches has non-finite entries")
    if not (np.isfinite(volume) and volume > 0):
        raise ValueError(f"volume must be positive and finite, got {volume!r}")
    r2 = np.einsum("ij,ij->i", L, L)
    if np.any(r2 == 0):
        raise ValueError(f"branch vector {int(np.argmin(r2))} has zero length")
    n = L / np.sqrt(r2)[:, None]
    Y = harmonics_3d.Y(n[:, 0], n[:, 1], n[:, 2])
    names = harmonics_3d.COEFFICIENTS
    c2 = r2 @ Y / r2.sum()
    c4 = (r2**2) @ Y / (r2**2).sum()
    return Fabric3D(N_p=len(L) / volume, l2N_p=float(r2.sum() / volume), l4N_p=float((r2**2).sum() / volume),
                    coeffs_l2=dict(zip(names, map(float, c2))), coeffs_l4=dict(zip(names, map(float, c4))))


def _check(kind: str, density: str) -> None:
    if density not in DENSITIES:
        raise ValueError(f"density must be one of {DENSITIES}, got {density!r}")
    if kind not in NAMES:
        raise ValueError(f"unknown tensor kind {kind!r}; expected one of {', '.join(NAMES)}")


def model_matrix(kind: str, constants, fabric: Fabric3D, density: str = "isotropic") -> np.ndarray:
    """The 3-D closed form of ``kind`` at ``constants`` (sequence in :data:`NAMES` order or dict).

    Shapes [6, 6], [9, 9], [27, 27]; ``A`` is ``A^g + A^u``."""
    _check(kind, density)
    if not isinstance(fabric, Fabric3D):
        raise ValueError(f"fabric must be a Fabric3D, got {type(fabric).__name__}")
    c = constants_vector(kind, NAMES[kind], constants)
    if density == "isotropic":
        from grainmech.generated import closed_forms_3d as f

        h2 = h4 = {}
    else:
        from grainmech.generated import harmonics_3d as f

        h2, h4 = dict(fabric.coeffs_l2), dict(fabric.coeffs_l4)
    if kind == "C_M":
        return f.C_M(c[0], c[1], 1.0, fabric.l2N_p, **h2)
    if kind == "C_m":
        return f.C_m(c[0], c[1], 1.0, fabric.l2N_p, **h2)
    return f.A_g(c[0], c[1], 1.0, fabric.l4N_p, **h4) + f.A_u(c[2], c[3], 1.0, fabric.l2N_p, **h2)


def projector_sym_jk() -> np.ndarray:
    """[27, 27] orthogonal projector onto ``psi_ij,k`` symmetric in ``(j, k)`` (order 111..333)."""
    P = np.zeros((27, 27))
    for a, (i, j, k) in enumerate(N3.TRIPLES):
        P[a, a] += 0.5
        P[a, N3.TRIPLES.index((i, k, j))] += 0.5
    return P


def is_sym_jk(A, rtol: float = 1e-9) -> bool:
    """``A`` is unchanged by the projector onto (j, k)-symmetric psi on both sides (to ``rtol * max|A|``)."""
    A = np.asarray(A, dtype=float)
    P = projector_sym_jk()
    return bool(np.max(np.abs(P @ A @ P - A)) <= rtol * max(float(np.max(np.abs(A))), np.finfo(float).tiny))


def _projector(kind: str, data: np.ndarray, subspace):
    if isinstance(subspace, str):
        if subspace == "full":
            return None, "full"
        if subspace == "sym_jk":
            if kind != "A":
                raise ValueError("subspace 'sym_jk' applies to A only")
            return projector_sym_jk(), "sym_jk"
        if subspace == "auto":
            return (projector_sym_jk(), "sym_jk") if kind == "A" and is_sym_jk(data) else (None, "full")
        raise ValueError(f"subspace must be 'auto', 'full', 'sym_jk' or a projector matrix, got {subspace!r}")
    P = np.asarray(subspace, dtype=float)
    d = SHAPES[kind][0]
    if P.shape != (d, d) or not np.allclose(P, P.T, atol=1e-12) or not np.allclose(P @ P, P, atol=1e-10):
        raise ValueError(f"subspace for 3-D {kind} must be a symmetric idempotent {d}x{d} projector")
    return P, "custom"


def _triu(M: np.ndarray) -> np.ndarray:
    i, j = np.triu_indices(M.shape[-1])
    return M[..., i, j]


def design_matrix(kind: str, fabric: Fabric3D, density: str = "isotropic", projector=None) -> np.ndarray:
    """Columns = upper triangles of the closed form at unit constants, [n_entries, n_constants]."""
    cols = []
    for k in range(len(NAMES[kind])):
        e = np.zeros(len(NAMES[kind]))
        e[k] = 1.0
        M = model_matrix(kind, e, fabric, density)
        if projector is not None:
            M = projector @ M @ projector
        cols.append(_triu(M))
    return np.stack(cols, axis=1)


def invert(matrix, kind: str, fabric: Fabric3D, density: str = "isotropic", subspace="auto",
           rtol: float = 1e-10, fit_anyway: bool = False) -> Inversion:
    """Constants of the 3-D ``kind`` from its matrix (module docstring); an :class:`Inversion`.

    The input checks (symmetric, positive semi-definite unless ``fit_anyway``) and the least-squares
    fit are those of the 2-D :func:`grainmech.runtime.continuum.invert.invert`."""
    _check(kind, density)
    check_rtol(rtol)
    M = N3.check_matrix(matrix, kind)
    asym, notes = check_input(M, kind, fit_anyway)
    S = (M + M.T) / 2
    P, sub = _projector(kind, S, subspace)
    if P is not None:
        S = P @ S @ P
    y = _triu(S)
    fit = fit_design(design_matrix(kind, fabric, density, P), y, NAMES[kind], rtol)
    return Inversion(tensor=kind, density=density, subspace=sub, projector=P, asymmetry=asym, notes=notes,
                     inadmissible=inadmissible_3d(fit["constants"]), **fit)


def inadmissible_3d(constants: dict) -> list[str]:
    """Determined 3-D constants that no grain pair can have: negative normal, tangential or
    rotational stiffness (K_n > 0; K_s, G, G_t >= 0)."""
    out = []
    for name, v in constants.items():
        if np.isnan(v):
            continue
        if name.startswith("K_n") and not v > 0:
            out.append(f"{name} = {v:.6g} breaks K_n > 0")
        elif not name.startswith("K_n") and v < 0:
            out.append(f"{name} = {v:.6g} breaks {name.split('^')[0]} >= 0")
    return out


def invert_all(tensors: dict, fabric: Fabric3D, density: str = "isotropic", subspace="auto",
               fit_anyway: bool = False) -> dict[str, Inversion]:
    """:func:`invert` for each of "C_M", "C_m", "A" present (and not None) in ``tensors``."""
    return {k: invert(tensors[k], k, fabric, density, subspace if k == "A" else "auto", fit_anyway=fit_anyway)
            for k in NAMES if tensors.get(k) is not None}


def model_tensors(inversions: dict[str, Inversion], fabric: Fabric3D, density: str | None = None) -> dict:
    """The 3-D tensors rebuilt from the inverted constants (``min_norm``; projected where the fit was)."""
    out = {}
    for kind, inv in inversions.items():
        M = model_matrix(kind, inv.min_norm, fabric, density or inv.density)
        if inv.projector is not None:
            M = inv.projector @ M @ inv.projector
        out[kind] = M
    return out
