"""Grain-pair constants from stiffness tensors by linear least squares (Section 4.3, Table 4).

The closed forms of eqs. (29)-(31) (``generated/``) are linear in the grain-pair
constants, so a measured tensor ``M`` (a unit cell's, or an RVE's from
``grainmech.runtime.continuum.averaging``) gives them by linear least squares on a design matrix
whose columns are the closed forms at unit constants:

* ``C^M`` (eq. 29, 3x3)  -> ``K_n^M, K_s^M, K_ns^M``;
* ``C^m`` (eq. 30, 4x4)  -> ``K_n^m, K_s^m, K_ns^m``;
* ``A = A^g + A^u`` (eq. 31, 8x8) -> ``K_n^g, K_s^g, K_ns^g, G``.

Fabric (conventions, 'Averaging and inversion'): ``l = 1`` and ``N_p = l2N_p``
for ``C^M``, ``C^m`` and ``A^u`` (so ``l^2 N_p -> sum |l|^2 / area``), ``N_p =
l4N_p`` for ``A^g`` (so ``l^4 N_p / 4 -> l4N_p / 4``).  ``density="isotropic"``
uses ``grainmech.generated.closed_forms_2d`` (``xi = 1/2pi``, right for an RVE);
``density="measured"`` uses ``grainmech.generated.fourier_2d`` with the measured
harmonics of the contact directions: ``harmonics_l2`` for ``C^M``, ``C^m``,
``A^u`` and ``harmonics_l4`` for ``A^g`` (the weights that make the closed form
reproduce the assembly's affine tensors exactly).

Fit, weighting, diagnostics and the input checks are those of the dimension-free driver
``grainmech.runtime.continuum.inversion`` (this module is its 2-D :class:`~grainmech.runtime.continuum.inversion.Model`).

The ``A`` experiments of eq. (27) see only the part of ``psi_ij,k`` symmetric
in ``(j, k)``: such an ``A`` has identical rows/columns 112/121 and 212/221.
``A^g`` is symmetric in ``(j, k)`` and ``(m, n)`` already, but ``A^u`` (built on
``e_ij``) is not.  With ``subspace="auto"`` (default) such a symmetric ``A`` is
fitted against ``P (A^g + A^u) P``, ``P`` the projector onto ``(j,k)``-symmetric
``psi``: the part of the model the experiment can see.  ``P A^u P`` is not zero
(the gradient of the rotation ``e_ij u_i,jk`` of a second gradient ``u_i,jk``)
and is independent of the three ``A^g`` columns, so ``G`` stays identifiable
from such an ``A`` (the smallest relative singular value of the scaled design is
0.21 for an isotropic density, cond about 4.8); it is undetermined only for
data restricted to psi with no rotation gradient, ``e_ij psi_ij,k = 0`` (pass
that projector as ``subspace``); ``K_ns^g`` remains determined by such data
(``P A_g(K_ns^g = 1) P`` keeps entries half the size of ``A_g``'s k_ns column;
``tests/test_stress.py`` pins both).

Admissibility.  The input must be a stiffness: symmetric (to
:data:`SYMMETRY_RTOL` relative) and positive semi-definite (its lowest eigenvalue not below
``-PSD_RTOL`` times the largest magnitude); otherwise :func:`invert` raises ValueError unless
``fit_anyway=True`` (then the symmetric part is fitted and the finding is in ``notes``).  The
fitted constants are checked against the one rule of
``grainmech.runtime.mechanics.admissibility`` (``K_n > 0``, ``K_s >= 0``, ``G >= 0``,
``K_n K_s >= K_ns^2``); a determined constant that breaks it is named in ``inadmissible``
(e.g. a negative K_n from -C^M, K_n = 0 from a zero matrix): such numbers are not grain-pair
constants of any assembly.
"""

from __future__ import annotations

import numpy as np

from grainmech.derive import notation
from grainmech.runtime.continuum.inversion import (DENSITIES, PSD_RTOL, SYMMETRY_RTOL, Inversion, Model,  # noqa: F401
                                                   check_input, check_rtol, constants_vector, fit_design)
from grainmech.runtime.mechanics.contacts import Fabric

#: Constant names (Table 4) per tensor kind, in the order of the closed forms' arguments.
NAMES: dict[str, tuple[str, ...]] = {
    "C_M": ("K_n^M", "K_s^M", "K_ns^M"),
    "C_m": ("K_n^m", "K_s^m", "K_ns^m"),
    "A": ("K_n^g", "K_s^g", "K_ns^g", "G"),
}
SHAPES = notation.MATRIX_SHAPES
HARMONIC_KEYS = notation.HARMONIC_KEYS


def as_fabric(f) -> Fabric:
    """A :class:`Fabric`, or the dict of ``Fabric.to_dict()`` (validated) -> Fabric."""
    if isinstance(f, Fabric):
        return f
    if not isinstance(f, dict):
        raise ValueError(f"fabric must be a Fabric or a dict of Fabric.to_dict(), got {type(f).__name__}")
    missing = [k for k in ("N_p", "l2N_p", "l4N_p", "harmonics", "harmonics_l2", "harmonics_l4") if k not in f]
    if missing:
        raise ValueError(f"fabric is missing the keys {missing}")
    out = {}
    for k in ("N_p", "l2N_p", "l4N_p"):
        try:
            v = float(f[k])
        except (TypeError, ValueError):
            raise ValueError(f"fabric[{k!r}] must be a number, got {f[k]!r}") from None
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"fabric[{k!r}] must be positive and finite, got {v}")
        out[k] = v
    for k in ("harmonics", "harmonics_l2", "harmonics_l4"):
        h = f[k]
        if not isinstance(h, dict):
            raise ValueError(f"fabric[{k!r}] must be a dict with keys {HARMONIC_KEYS}")
        hh = {}
        for key in HARMONIC_KEYS:
            try:
                hh[key] = float(h.get(key, 0.0))
            except (TypeError, ValueError):
                raise ValueError(f"fabric[{k!r}][{key!r}] must be a number, got {h.get(key)!r}") from None
            if not np.isfinite(hh[key]):
                raise ValueError(f"fabric[{k!r}][{key!r}] is not finite")
        out[k] = hh
    return Fabric(**out)


def inadmissible_constants(kind: str, constants: dict) -> list[str]:
    """The determined constants of ``kind`` that break the admissibility rule, in words."""
    from grainmech.runtime.mechanics.admissibility import rules

    names = NAMES[kind]
    val = {n.split("^")[0]: constants[n] for n in names}          # K_n, K_s, K_ns (, G)
    k_n, k_s, k_ns, G = val["K_n"], val["K_s"], val["K_ns"], val.get("G", 0.0)
    out = []
    label = {"k_n": names[0], "k_s": names[1], "G": "G"}  # K_ns is named in the words of its own rule
    # the words use products, not ``**``: a Python float's ``**`` raises OverflowError past 1.3e154, where the
    # rule itself (square roots first) still decides
    for key, bad, rule in rules(k_n, k_s, 0.0 if np.isnan(k_ns) else k_ns, 0.0 if np.isnan(G) else G):
        v = {"k_n": k_n, "k_s": k_s, "k_ns": k_ns, "G": G}[key]
        if key == "k_ns" and (np.isnan(k_n) or np.isnan(k_s) or np.isnan(k_ns)):
            continue
        if not np.isnan(v) and bool(bad):
            out.append(f"{label[key]} = {v:.6g} breaks {rule}" if key != "k_ns" else
                       f"{names[0]} {names[1]} = {k_n * k_s:.6g} < {names[2]}^2 = {k_ns * k_ns:.6g}: {rule}")
    return out


#: The 2-D model of the inversion driver.
MODEL = Model(dim=2, names=NAMES, fabric=as_fabric,
              modules={"isotropic": "grainmech.generated.closed_forms_2d", "measured": "grainmech.generated.fourier_2d"},
              weights=("harmonics_l2", "harmonics_l4"), inadmissible=inadmissible_constants)
(model_matrix, projector_sym_jk, is_sym_jk, design_matrix, invert, invert_all,
 model_tensors) = MODEL.functions()
