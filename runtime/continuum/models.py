"""The per-dimension tables of the inversion (Section 4.3): constant names, fabric types, closed-form
modules and admissibility rules, for disks (2-D) and spheres (3-D).

The driver (:mod:`grainmech.runtime.continuum.inversion`) is written once; :data:`MODELS` holds what
differs between the dimensions, and :func:`grainmech.runtime.continuum.invert.invert` picks the
entry from the fabric it is given.

2-D (disks, ``grainmech.runtime.mechanics.contacts.Fabric``)
------------------------------------------------------------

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
``inversion.SYMMETRY_RTOL`` relative) and positive semi-definite (its lowest eigenvalue not below
``-inversion.PSD_RTOL`` times the largest magnitude); otherwise :func:`invert` raises ValueError unless
``fit_anyway=True`` (then the symmetric part is fitted and the finding is in ``notes``).  The
fitted constants are checked against the one rule of
``grainmech.runtime.mechanics.admissibility`` (``K_n > 0``, ``K_s >= 0``, ``G >= 0``,
``K_n K_s >= K_ns^2``); a determined constant that breaks it is named in ``inadmissible``
(e.g. a negative K_n from -C^M, K_n = 0 from a zero matrix): such numbers are not grain-pair
constants of any assembly.

3-D (spheres, ``grainmech.runtime.mechanics.contacts.Fabric3D``)
-----------------------------------------------------------------

The 3-D closed forms (``generated/closed_forms_3d.py``, ``generated/harmonics_3d.py``) are
linear in the grain-pair constants, so a measured 3-D tensor gives them by linear least squares
on a design matrix whose columns are the closed forms at unit constants:

* ``C^M`` (6x6 Voigt)  -> ``K_n^M, K_s^M``;
* ``C^m`` (9x9)        -> ``K_n^m, K_s^m``;
* ``A = A^g + A^u`` (27x27) -> ``K_n^g, K_s^g, G, G_t``.

There is no ``K_ns`` in 3-D (``grainmech.derive.tensors_3d``: a tangent-plane isotropic contact
has none).  Fabric (:class:`Fabric3D`): ``l = 1`` and ``N_p = l2N_p`` for ``C^M``, ``C^m`` and
``A^u`` (``l^2 N_p -> sum |l|^2 / V``), ``N_p = l4N_p`` for ``A^g``; ``density="isotropic"`` uses
``xi = 1/(4 pi)`` (right for an SO(3)-averaged RVE, ``grainmech.runtime.continuum.averaging``),
``density="measured"`` the spherical-harmonic coefficients of the contact directions weighted by
``|l|^2`` (``coeffs_l2``: ``C^M``, ``C^m``, ``A^u``) and ``|l|^4`` (``coeffs_l4``: ``A^g``), the
weights with which the closed forms reproduce an assembly's affine tensors exactly.

Fit, weighting, diagnostics and input checks are those of 2-D: one driver,
``grainmech.runtime.continuum.inversion`` (the symmetric part of the data, its upper
triangle one equation per entry with weight 1, columns scaled to unit norm, a truncated SVD,
undetermined constants NaN, condition numbers, residuals and standard errors; the result is an
:class:`~grainmech.runtime.continuum.inversion.Inversion`).  An ``A`` identified by experiments that
see only ``psi_ij,k`` symmetric in ``(j, k)`` is fitted against ``P (A^g + A^u) P``
(``subspace="auto"`` detects it).
"""

from __future__ import annotations

import numpy as np

from grainmech.derive import notation
from grainmech.runtime.continuum.inversion import Model
from grainmech.runtime.mechanics.contacts import Fabric, Fabric3D

#: Constant names (Table 4) per dimension and tensor kind, in the order of the closed forms' arguments.
NAMES: dict[int, dict[str, tuple[str, ...]]] = {
    2: {"C_M": ("K_n^M", "K_s^M", "K_ns^M"),
        "C_m": ("K_n^m", "K_s^m", "K_ns^m"),
        "A": ("K_n^g", "K_s^g", "K_ns^g", "G")},
    3: {"C_M": ("K_n^M", "K_s^M"),
        "C_m": ("K_n^m", "K_s^m"),
        "A": ("K_n^g", "K_s^g", "G", "G_t")},
}
HARMONIC_KEYS = notation.HARMONIC_KEYS


def as_fabric(f) -> Fabric:
    """A :class:`Fabric`, or the dict of ``Fabric.to_dict()`` (validated) -> Fabric."""
    from grainmech.runtime.bounds import number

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
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"fabric[{k!r}] must be a number, got {f[k]!r}") from None
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"fabric[{k!r}] must be positive and finite, got {v}")
        out[k] = number(f"fabric[{k!r}]", v, positive=True)
    for k in ("harmonics", "harmonics_l2", "harmonics_l4"):
        h = f[k]
        if not isinstance(h, dict):
            raise ValueError(f"fabric[{k!r}] must be a dict with keys {HARMONIC_KEYS}")
        hh = {}
        for key in HARMONIC_KEYS:
            try:
                hh[key] = float(h.get(key, 0.0))
            except (TypeError, ValueError, OverflowError):
                raise ValueError(f"fabric[{k!r}][{key!r}] must be a number, got {h.get(key)!r}") from None
            if not np.isfinite(hh[key]):
                raise ValueError(f"fabric[{k!r}][{key!r}] is not finite")
            number(f"fabric[{k!r}][{key!r}]", hh[key])   # the range of runtime/bounds.py, before any SVD
        out[k] = hh
    return Fabric(**out)


def as_fabric_3d(fabric) -> Fabric3D:
    """A :class:`Fabric3D`, or the dict of ``Fabric3D.to_dict()`` (validated by the class) -> Fabric3D."""
    if isinstance(fabric, dict) and not isinstance(fabric, Fabric3D):
        keys = {"N_p", "l2N_p", "l4N_p", "coeffs_l2", "coeffs_l4"}
        if set(fabric) != keys:
            raise ValueError(f"a 3-D fabric dict has exactly the keys {sorted(keys)}, got {sorted(fabric)}")
        return Fabric3D(**fabric)
    if not isinstance(fabric, Fabric3D):
        raise ValueError(f"fabric must be a Fabric3D, got {type(fabric).__name__}")
    return fabric


def inadmissible_constants(kind: str, constants: dict) -> list[str]:
    """The determined constants of ``kind`` that break the admissibility rule, in words."""
    from grainmech.runtime.mechanics.admissibility import rules

    names = NAMES[2][kind]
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



#: The inversion of each dimension: the driver's :class:`~grainmech.runtime.continuum.inversion.Model`.
MODELS: dict[int, Model] = {
    2: Model(dim=2, names=NAMES[2], fabric=as_fabric,
             modules={"isotropic": "grainmech.generated.closed_forms_2d",
                      "measured": "grainmech.generated.fourier_2d"},
             weights=("harmonics_l2", "harmonics_l4"), inadmissible=inadmissible_constants),
    3: Model(dim=3, names=NAMES[3], fabric=as_fabric_3d,
             modules={"isotropic": "grainmech.generated.closed_forms_3d",
                      "measured": "grainmech.generated.harmonics_3d"},
             weights=("coeffs_l2", "coeffs_l4"), inadmissible=lambda kind, c: inadmissible_3d(c)),
}


def dim_of_fabric(fabric) -> int:
    """3 for a :class:`Fabric3D` (or its ``to_dict()``, which has ``coeffs_l2``), else 2: the 2-D
    model's own check (:func:`as_fabric`) then accepts a :class:`Fabric` or its dict, or names what is wrong."""
    return 3 if isinstance(fabric, Fabric3D) or (isinstance(fabric, dict) and "coeffs_l2" in fabric) else 2


#: The dimension of a tensor from its shape (``grainmech.derive.notation.dim_of_matrix``).
dim_of_matrix = notation.dim_of_matrix
