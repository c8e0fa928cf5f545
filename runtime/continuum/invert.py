"""Grain-pair constants from stiffness tensors by linear least squares (Section 4.3, Table 4), in 2-D and 3-D.

One set of functions for both dimensions: each reads the dimension from the fabric it is given (a
:class:`~grainmech.runtime.mechanics.contacts.Fabric` of disks or a
:class:`~grainmech.runtime.mechanics.contacts.Fabric3D` of spheres, or their ``to_dict()``), or from
the shape of the matrix where no fabric is involved, and takes what differs between the dimensions
(constant names, closed-form modules, fabric weights, admissibility) from the tables of
:mod:`grainmech.runtime.continuum.models`.  The fit, its weighting and diagnostics are the driver's,
:mod:`grainmech.runtime.continuum.inversion`; both are described in their docstrings.
"""

from __future__ import annotations

from grainmech.runtime.continuum.inversion import (DENSITIES, PSD_RTOL, SYMMETRY_RTOL, Inversion,  # noqa: F401
                                                   check_input, check_rtol, constants_vector, fit_design)
from grainmech.runtime.continuum.models import (MODELS, NAMES, as_fabric, dim_of_fabric,  # noqa: F401
                                                dim_of_matrix, inadmissible_3d, inadmissible_constants)
from grainmech.runtime.mechanics.contacts import Fabric, Fabric3D  # noqa: F401


def model_of(fabric):
    """The inversion :class:`~grainmech.runtime.continuum.inversion.Model` of the fabric's dimension."""
    return MODELS[dim_of_fabric(fabric)]


def names(kind: str, dim: int = 2) -> tuple[str, ...]:
    """The constants (Table 4 names) fitted to a tensor of ``kind`` in ``dim`` dimensions."""
    if dim not in NAMES:
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    if kind not in NAMES[dim]:
        raise ValueError(f"unknown tensor kind {kind!r}; expected one of {', '.join(NAMES[dim])}")
    return NAMES[dim][kind]


def invert(matrix, kind: str, fabric, density: str = "isotropic", subspace="auto", rtol: float = 1e-10,
           fit_anyway: bool = False) -> Inversion:
    """Constants of ``kind`` from its ``matrix`` at the assembly's ``fabric`` (Section 4.3;
    :meth:`Model.invert <grainmech.runtime.continuum.inversion.Model.invert>`)."""
    return model_of(fabric).invert(matrix, kind, fabric, density, subspace, rtol, fit_anyway)


def invert_all(tensors: dict, fabric, density: str = "isotropic", subspace="auto",
               fit_anyway: bool = False) -> dict[str, Inversion]:
    """:func:`invert` for each of "C_M", "C_m", "A" present (and not None) in ``tensors``."""
    return model_of(fabric).invert_all(tensors, fabric, density, subspace, fit_anyway)


def model_matrix(kind: str, constants, fabric, density: str = "isotropic"):
    """The closed form (eqs. 29-31) of ``kind`` at the given constants and fabric (``A = A^g + A^u``)."""
    return model_of(fabric).model_matrix(kind, constants, fabric, density)


def design_matrix(kind: str, fabric, density: str = "isotropic", projector=None):
    """Columns = upper triangles of the closed form at unit constants, [n_entries, n_constants]."""
    return model_of(fabric).design_matrix(kind, fabric, density, projector)


def model_tensors(inversions: dict[str, Inversion], fabric, density: str | None = None) -> dict:
    """The tensors rebuilt from the inverted constants ("model results" of Tables 2-3)."""
    return model_of(fabric).model_tensors(inversions, fabric, density)


def projector_sym_jk(dim: int = 2):
    """Orthogonal projector onto ``psi_ij,k`` symmetric in ``(j, k)``, [d^3, d^3]."""
    if dim not in MODELS:
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    return MODELS[dim].projector_sym_jk()


def is_sym_jk(A, rtol: float = 1e-9) -> bool:
    """Rows and columns ``(ijk)`` and ``(ikj)`` of ``A`` (8x8 or 27x27) coincide (to ``rtol * max|A|``)."""
    return MODELS[dim_of_matrix(A, "A")].is_sym_jk(A, rtol)
