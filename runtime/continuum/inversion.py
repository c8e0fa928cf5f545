"""The least-squares inversion to grain-pair constants (Section 4.3), in 2-D and 3-D alike.

The closed forms of eqs. (29)-(31) (``generated/``) are linear in the grain-pair constants, so
a measured tensor ``M`` (a unit cell's, or an RVE's from ``grainmech.runtime.continuum.averaging``)
gives them by linear least squares on a design matrix whose columns are the closed forms at unit
constants.  What is per dimension is the :class:`Model`: the constants' names, the closed forms
at given constants (the tables of ``grainmech.runtime.continuum.models``), the
fabric type and the admissibility rule; this module is the driver they share.

Fit and weighting.  The data matrix is symmetrised, ``(M + M^T)/2`` (the model is
major-symmetric; the input's asymmetry is reported), and every entry of its upper triangle
including the diagonal is one equation with weight 1: entries equal by major symmetry count
once, in the conventions' matrix forms (so in 2-D the ``C^M_33`` entry is ``(C_1212 + C_1221)/2``
of the strain ``(e11, e22, 2e12)``).

The ``A`` experiments of eq. (27) see only the part of ``psi_ij,k`` symmetric in ``(j, k)``:
such an ``A`` has identical rows/columns ``(ijk)`` and ``(ikj)``.  With ``subspace="auto"``
(default) such an ``A`` is fitted against ``P (A^g + A^u) P``, ``P`` the projector onto
``(j,k)``-symmetric ``psi`` (:meth:`Model.projector_sym_jk`): the part of the model the
experiment can see.

Diagnostics (never silent numbers).  Columns are scaled to unit norm (the constants have
different units: ``K`` in kN/mm, ``G`` in kN mm); a column of norm ``<= rtol * max column norm``
counts as zero.  From the SVD of the scaled design, singular values ``<= rtol * s_max`` span the
numerical null space; a constant with a component ``> 1e-8`` in a null vector cannot be
determined by the data, is named in ``undetermined`` and returned as NaN.  The others are the
unique least-squares values (the minimum-norm solution, stored in ``min_norm`` for rebuilding
the model tensor, which does not depend on the undetermined part).

Admissibility (never silent nonsense).  The input must be a stiffness: symmetric (to
:data:`SYMMETRY_RTOL` relative) and positive semi-definite (its lowest eigenvalue not below
``-PSD_RTOL`` times the largest magnitude); otherwise the inversion raises ValueError unless
``fit_anyway=True`` (then the symmetric part is fitted and the finding is in ``notes``).  A
determined constant that breaks the model's admissibility rule is named in ``inadmissible``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from grainmech.derive import notation

#: Relative asymmetry ``|M - M^T| / |M|`` above which the input is not a stiffness.
SYMMETRY_RTOL = 1e-8
#: Lowest eigenvalue of the input allowed, relative to its largest magnitude (round-off of a PSD matrix).
PSD_RTOL = 1e-8
DENSITIES = ("isotropic", "measured")


#: the reasons of the nulls of :meth:`Inversion.to_dict`
UNDETERMINED_REASON = "undetermined: the data do not determine this constant (it is named in 'undetermined')"
RANK_DEFICIENT_REASON = "the design matrix is rank deficient, so its condition number is infinite ('rank_deficient')"
NO_SPARE_REASON = "no spare equations (n_entries equals the rank), so the residual gives no standard error"
NOT_FINITE_REASON = "not a finite number"


@dataclass(frozen=True)
class Inversion:
    """Least-squares grain-pair constants of one tensor, with diagnostics (Section 4.3).

    Attributes
    ----------
    tensor : "C_M", "C_m" or "A".
    constants : name -> value (Table 4 names), NaN for the undetermined ones.
    residual : ``|D x - y|_2`` over the fitted entries (units of the tensor).
    rel_residual : ``residual / |y|`` (0 when ``y = 0``).
    cond : ``np.linalg.cond`` of the column-scaled design matrix (inf when rank deficient).
    singular_values : of the column-scaled design matrix, descending.
    undetermined : names of the constants the data cannot determine.
    density : "isotropic" or "measured".
    cond_unscaled, singular_values_unscaled : the same for the unscaled design matrix.
    cond_determined : ``s_max / s_min`` over the retained singular values (the
        error amplification of the determined constants, scaled variables).
    min_norm : the minimum-norm least-squares constants (finite everywhere; the
        fitted tensor is ``D @ min_norm`` whatever the undetermined part is).
    subspace : "full", "sym_jk" (A fitted on (j,k)-symmetric psi) or "custom".
    asymmetry : ``|M - M^T| / |M|`` of the input (the fit used the symmetric part).
    n_entries : number of fitted equations.
    stderr : name -> standard error of the constant, ``s sqrt(diag((D^T D)^+))`` with
        ``s^2 = residual^2 / (n_entries - rank)``: the scatter the fit would have if the residual
        were independent noise on the entries.  A measured tensor's misfit is not noise, so read it
        as "a constant smaller than its stderr is not resolved by this data"; NaN when undetermined
        or when there are no spare equations.
    """

    tensor: str
    constants: dict
    residual: float
    rel_residual: float
    cond: float
    singular_values: np.ndarray
    undetermined: list
    density: str
    cond_unscaled: float = float("nan")
    singular_values_unscaled: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cond_determined: float = float("nan")
    min_norm: dict = field(default_factory=dict)
    subspace: str = "full"
    projector: np.ndarray | None = None
    asymmetry: float = 0.0
    n_entries: int = 0
    stderr: dict = field(default_factory=dict)
    #: determined constants that break the admissibility rule, in words ("K_n^M = -17.5: K_n > 0")
    inadmissible: list = field(default_factory=list)
    #: findings about the input (asymmetric or indefinite and fitted anyway)
    notes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """JSON-ready dict with one policy for non-finite numbers: ``None`` (JSON null) for an undetermined
        constant (named in ``undetermined``) and its standard error, for a standard error without spare
        equations, and for the condition numbers of a rank-deficient design (``rank_deficient`` true); each
        null's reason is stated under ``"null_reasons"`` (``{"constants.K_ns^M": "..."}``, the convention of
        :mod:`grainmech.strict_json`), present only when there is a null.  No NaN or inf is ever in it."""
        reasons: dict[str, str] = {}
        undetermined = set(self.undetermined)

        def num(v, path: str, reason: str):
            v = float(v)
            if np.isfinite(v):
                return v
            reasons[path] = reason
            return None

        def constant_reason(name: str) -> str:
            return (UNDETERMINED_REASON if name in undetermined else
                    "not a finite number (the fit returned no value for it)")

        def stderr_reason(name: str) -> str:
            return UNDETERMINED_REASON if name in undetermined else NO_SPARE_REASON

        doc = {"tensor": self.tensor,
               "constants": {k: num(v, f"constants.{k}", constant_reason(k)) for k, v in self.constants.items()},
               "rank_deficient": bool(not np.isfinite(self.cond)), "inadmissible": list(self.inadmissible),
               "residual": num(self.residual, "residual", NOT_FINITE_REASON),
               "rel_residual": num(self.rel_residual, "rel_residual", NOT_FINITE_REASON),
               "cond": num(self.cond, "cond", RANK_DEFICIENT_REASON),
               "cond_unscaled": num(self.cond_unscaled, "cond_unscaled", RANK_DEFICIENT_REASON),
               "cond_determined": num(self.cond_determined, "cond_determined", NOT_FINITE_REASON),
               "singular_values": [num(s, f"singular_values.{i}", NOT_FINITE_REASON)
                                   for i, s in enumerate(self.singular_values)],
               "singular_values_unscaled": [float(s) for s in self.singular_values_unscaled],
               "undetermined": list(self.undetermined), "density": self.density, "subspace": self.subspace,
               "asymmetry": self.asymmetry, "n_entries": self.n_entries,
               "min_norm": {k: float(v) for k, v in self.min_norm.items()},
               "stderr": {k: num(v, f"stderr.{k}", stderr_reason(k)) for k, v in self.stderr.items()},
               "notes": list(self.notes)}
        if reasons:
            doc["null_reasons"] = reasons
        return doc


def check_input(M: np.ndarray, kind: str, fit_anyway: bool) -> tuple[float, list[str]]:
    """Relative asymmetry of ``M`` and the notes of fitting it anyway; ValueError when it is not a
    stiffness (asymmetric or indefinite) and ``fit_anyway`` is False."""
    norm = float(np.linalg.norm(M))
    asym = float(np.linalg.norm(M - M.T) / norm) if norm > 0 else 0.0
    notes = []
    if asym > SYMMETRY_RTOL:
        msg = f"{kind} is not symmetric: |M - M^T| / |M| = {asym:.3g} > {SYMMETRY_RTOL:g}"
        if not fit_anyway:
            raise ValueError(msg + "; a stiffness is symmetric (fit its symmetric part with fit_anyway=True)")
        notes.append(msg + "; its symmetric part was fitted")
    ev = np.linalg.eigvalsh((M + M.T) / 2)
    scale = float(np.max(np.abs(ev))) if ev.size else 0.0
    if scale > 0 and ev[0] < -PSD_RTOL * scale:
        msg = f"{kind} is not positive semi-definite: its lowest eigenvalue is {ev[0]:.6g} (largest |eigenvalue| {scale:.6g})"
        if not fit_anyway:
            raise ValueError(msg + "; a stiffness stores no negative energy (fit it anyway with fit_anyway=True)")
        notes.append(msg + "; fitted anyway")
    return asym, notes


def constants_vector(kind: str, names, constants) -> list[float]:
    """The grain-pair constants ``names`` of ``kind`` as floats, from a dict keyed by name or a sequence
    in that order (2-D and 3-D alike)."""
    c = [float(constants[n]) for n in names] if isinstance(constants, dict) else [float(v) for v in constants]
    if len(c) != len(names):
        raise ValueError(f"{kind} needs {len(names)} constants {tuple(names)}, got {len(c)}")
    return c


def check_rtol(rtol) -> None:
    """``rtol`` of :func:`fit_design`: a number in (0, 1)."""
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float, np.floating)) or not (0 < rtol < 1):
        raise ValueError(f"rtol must be a number in (0, 1), got {rtol!r}")


def fit_design(D: np.ndarray, y: np.ndarray, names, rtol: float) -> dict:
    """Least squares ``D x = y`` for the constants ``names`` (Section 4.3), in 2-D and 3-D alike.

    Columns scaled to unit norm (zero columns, below ``rtol`` of the largest, left out); truncated
    SVD at ``rtol`` of the largest singular value = the minimum-norm solution; a constant with a
    component in the numerical null space is undetermined (NaN in ``constants``). Returns the fields
    of :class:`Inversion` that the fit decides (residuals, condition numbers, standard errors)."""
    colnorm = np.linalg.norm(D, axis=0)
    zero_col = colnorm <= rtol * max(float(colnorm.max()), np.finfo(float).tiny)
    scale = np.where(zero_col, 1.0, colnorm)
    Ds = np.where(zero_col[None, :], 0.0, D / scale)
    U, s, Vt = np.linalg.svd(Ds, full_matrices=False)
    s_max = float(s[0]) if s.size else 0.0
    keep = s > rtol * s_max if s_max > 0 else np.zeros_like(s, dtype=bool)
    # solution in scaled variables, truncated SVD = minimum-norm least squares
    xs = Vt[keep].T @ ((U[:, keep].T @ y) / s[keep])
    x = xs / scale
    null = Vt[~keep]  # rows: null vectors in scaled variables
    undetermined = np.any(np.abs(null) > 1e-8, axis=0) if null.size else np.zeros(len(names), dtype=bool)
    resid = float(np.linalg.norm(D @ x - y))
    ynorm = float(np.linalg.norm(y))
    dof = int(y.size) - int(keep.sum())
    if dof > 0 and keep.any():
        cov = (Vt[keep].T / s[keep] ** 2) @ Vt[keep] * (resid**2 / dof)  # scaled variables
        se = np.sqrt(np.diag(cov)) / scale
    else:
        se = np.full(len(names), np.nan)
    se = np.where(undetermined, np.nan, se)
    with np.errstate(divide="ignore"):
        cond = float(np.linalg.cond(Ds)) if np.all(s > 0) else float("inf")
        cond_u = float(np.linalg.cond(D))
    return dict(
        constants={n: (float("nan") if undetermined[k] else float(x[k])) for k, n in enumerate(names)},
        residual=resid, rel_residual=resid / ynorm if ynorm > 0 else 0.0, cond=cond, singular_values=s,
        undetermined=[n for k, n in enumerate(names) if undetermined[k]], cond_unscaled=cond_u,
        singular_values_unscaled=np.linalg.svd(D, compute_uv=False),
        cond_determined=float(s_max / s[keep][-1]) if keep.any() else float("nan"),
        min_norm={n: float(x[k]) for k, n in enumerate(names)}, n_entries=int(y.size),
        stderr={n: float(se[k]) for k, n in enumerate(names)})


def _triu(M: np.ndarray) -> np.ndarray:
    i, j = np.triu_indices(M.shape[-1])
    return M[..., i, j]


@dataclass(frozen=True)
class Model:
    """What the inversion of one dimension needs, and the inversion written once over it.

    ``names``: kind -> constant names (Table 4), in the order of the closed forms' arguments
    (``A``: those of ``A^g``, the ``C`` ones, then those of ``A^u``); ``fabric``: the fabric
    argument, checked (or converted) to the dimension's fabric type, which has ``l2N_p``,
    ``l4N_p`` and the harmonics of the contact directions weighted by ``|l|^2`` and ``|l|^4``
    under the attribute names ``weights``; ``modules``: density -> the generated module of the
    closed forms; ``inadmissible(kind, constants)``: the determined constants that break the
    admissibility rule, in words.

    Fabric (conventions, 'Averaging and inversion'): ``l = 1`` and ``N_p = l2N_p`` for ``C^M``,
    ``C^m`` and ``A^u`` (so ``l^2 N_p -> sum |l|^2 / V``), ``N_p = l4N_p`` for ``A^g`` (so
    ``l^4 N_p / 4 -> l4N_p / 4``); the measured density with the ``|l|^2``-weighted harmonics for
    ``C^M``, ``C^m``, ``A^u`` and the ``|l|^4``-weighted ones for ``A^g``: the weights that make
    the closed forms reproduce an assembly's affine tensors exactly.
    """

    dim: int
    names: dict
    fabric: Callable
    modules: dict
    weights: tuple[str, str]
    inadmissible: Callable

    def evaluate(self, kind: str, c: list[float], fab, density: str) -> np.ndarray:
        """The closed form of ``kind`` at the constants ``c`` (floats in ``names`` order), ``A = A^g + A^u``."""
        f = importlib.import_module(self.modules[density])
        h2, h4 = ({}, {}) if density == "isotropic" else (dict(getattr(fab, w)) for w in self.weights)
        if kind == "C_M":
            return f.C_M(*c, 1.0, fab.l2N_p, **h2)
        if kind == "C_m":
            return f.C_m(*c, 1.0, fab.l2N_p, **h2)
        n_K = len(self.names["C_M"])
        return f.A_g(*c[:n_K], 1.0, fab.l4N_p, **h4) + f.A_u(*c[n_K:], 1.0, fab.l2N_p, **h2)

    @property
    def notation(self) -> notation.Notation:
        return notation.table(self.dim)

    def _check(self, kind: str, density: str) -> None:
        if density not in DENSITIES:
            raise ValueError(f"density must be one of {DENSITIES}, got {density!r}")
        if kind not in self.names:
            raise ValueError(f"unknown tensor kind {kind!r}; expected one of {', '.join(self.names)}")

    def model_matrix(self, kind: str, constants, fabric, density: str = "isotropic") -> np.ndarray:
        """The closed form (eqs. 29-31) of ``kind`` at the given constants, in the conventions' matrix form.

        ``constants``: a sequence in the order of the kind's names or a dict keyed by those names.
        ``A`` is ``A^g + A^u``."""
        self._check(kind, density)
        fab = self.fabric(fabric)
        return self.evaluate(kind, constants_vector(kind, self.names[kind], constants), fab, density)

    def _jk_pairs(self) -> list[tuple[int, int]]:
        t = self.notation.TRIPLES
        return [(a, t.index((i, k, j))) for a, (i, j, k) in enumerate(t) if j < k]

    def projector_sym_jk(self) -> np.ndarray:
        """Orthogonal projector onto ``psi_ij,k`` symmetric in ``(j, k)``, [d^3, d^3] (order of ``notation.TRIPLES``)."""
        P = np.eye(self.dim ** 3)
        for a, b in self._jk_pairs():
            P[a, a] = P[b, b] = P[a, b] = P[b, a] = 0.5
        return P

    def is_sym_jk(self, A, rtol: float = 1e-9) -> bool:
        """Rows and columns ``(ijk)`` and ``(ikj)`` of ``A`` coincide (to ``rtol * max|A|``)."""
        A = np.asarray(A, dtype=float)
        tol = rtol * max(float(np.max(np.abs(A))), np.finfo(float).tiny)
        return all(np.all(np.abs(A[a] - A[b]) <= tol) and np.all(np.abs(A[:, a] - A[:, b]) <= tol)
                   for a, b in self._jk_pairs())

    def _projector(self, kind: str, data: np.ndarray, subspace) -> tuple[np.ndarray | None, str]:
        if isinstance(subspace, str):
            if subspace == "full":
                return None, "full"
            if subspace == "sym_jk":
                if kind != "A":
                    raise ValueError("subspace 'sym_jk' applies to A only")
                return self.projector_sym_jk(), "sym_jk"
            if subspace == "auto":
                if kind == "A" and self.is_sym_jk(data):
                    return self.projector_sym_jk(), "sym_jk"
                return None, "full"
            raise ValueError(f"subspace must be 'auto', 'full', 'sym_jk' or a projector matrix, got {subspace!r}")
        P = np.asarray(subspace, dtype=float)
        d = self.notation.MATRIX_SHAPES[kind][0]
        if P.shape != (d, d) or not np.allclose(P, P.T, atol=1e-12) or not np.allclose(P @ P, P, atol=1e-10):
            raise ValueError(f"subspace for {self.notation.prefix}{kind} must be a symmetric idempotent {d}x{d} projector")
        return P, "custom"

    def design_matrix(self, kind: str, fabric, density: str = "isotropic", projector=None) -> np.ndarray:
        """Columns = upper triangles (incl. diagonal) of the closed form at unit constants, [n_entries, n_constants]."""
        n = len(self.names[kind])
        cols = []
        for k in range(n):
            M = self.model_matrix(kind, np.eye(n)[k], fabric, density)
            if projector is not None:
                M = projector @ M @ projector
            cols.append(_triu(M))
        return np.stack(cols, axis=1)

    def invert(self, matrix, kind: str, fabric, density: str = "isotropic", subspace="auto", rtol: float = 1e-10,
               fit_anyway: bool = False) -> Inversion:
        """Constants of ``kind`` from its matrix ``matrix`` (Section 4.3): see the module docstring.

        ``rtol`` (0 < rtol < 1) is the relative threshold of zero columns and singular values;
        ``fit_anyway`` fits an asymmetric or indefinite input instead of refusing it.
        """
        self._check(kind, density)
        check_rtol(rtol)
        M = self.notation.check_matrix(matrix, kind)
        from grainmech.runtime.bounds import describe, finite_result, magnitudes

        magnitudes(f"invert: {kind}", M)  # before any eigen or SVD solver sees it
        asym, notes = check_input(M, kind, fit_anyway)
        S = (M + M.T) / 2
        P, sub = self._projector(kind, S, subspace)
        if P is not None:
            S = P @ S @ P
        fit = fit_design(self.design_matrix(kind, fabric, density, P), _triu(S), self.names[kind], rtol)
        # an undetermined constant is NaN in ``constants`` by design (written as null with its reason): the
        # minimum-norm solution has every constant and must be finite
        finite_result(f"invert: constants of {kind}", fit["min_norm"], describe(density=density))
        return Inversion(tensor=kind, density=density, subspace=sub, projector=P, asymmetry=asym,
                         inadmissible=self.inadmissible(kind, fit["constants"]), notes=notes, **fit)

    def invert_all(self, tensors: dict, fabric, density: str = "isotropic", subspace="auto",
                   fit_anyway: bool = False) -> dict[str, Inversion]:
        """:meth:`invert` for each of "C_M", "C_m", "A" present (and not None) in ``tensors``."""
        return {k: self.invert(tensors[k], k, fabric, density, subspace if k == "A" else "auto",
                               fit_anyway=fit_anyway)
                for k in self.names if tensors.get(k) is not None}

    def model_tensors(self, inversions: dict[str, Inversion], fabric, density: str | None = None) -> dict:
        """The tensors rebuilt from the inverted constants ("model results" of Tables 2-3).

        Uses each inversion's ``min_norm`` constants (an undetermined constant does not change
        the fitted tensor) and its own density unless ``density`` is given.  An ``A`` fitted on
        the ``(j, k)``-symmetric subspace is returned projected, ``P (A^g + A^u) P``: the tensor
        the experiment of eq. (27) would measure.
        """
        out = {}
        for kind, inv in inversions.items():
            M = self.model_matrix(kind, inv.min_norm, fabric, density or inv.density)
            if inv.projector is not None:
                M = inv.projector @ M @ inv.projector
            out[kind] = M
        return out

    def functions(self) -> tuple:
        """The module-level functions of a dimension's inversion module, in the order
        ``model_matrix, projector_sym_jk, is_sym_jk, design_matrix, invert, invert_all, model_tensors``."""
        return (self.model_matrix, self.projector_sym_jk, self.is_sym_jk, self.design_matrix, self.invert,
                self.invert_all, self.model_tensors)
