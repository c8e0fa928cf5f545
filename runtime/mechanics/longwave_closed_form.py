"""The consistent long-wave closed form at an assembly's measured fabric, beside eq. (31a).

``generated/longwave_2d.py`` (derived in ``derive/longwave.py``) gives the plane-wave coefficients of
granular micromechanics with the relative displacement ``delta = U (exp(i k.l) - 1)`` kept to every
term of order ``k^4``::

    rho omega^2 U = (Gamma(k) + Lambda(k)) U + O(k^6),
    Gamma_il  = l^2 N_p <K_il (k.n)^2>                 (eq. 29, full-index C, translating grains),
    Lambda_il = -(l^4 N_p/12) <K_il (k.n)^4> = A^c_ijklmn k_j k_k k_m k_n,
    A^c       = A^g + A^x = -(1/3) A^g                 (A^g of eq. 31a; A^x = -(4/3) A^g couples
                                                        delta_1 with delta_3).

With rotating grains (``k_s > 0``: the discrete model keeps ``w``) the rotations of a Bravais lattice
of equal touching disks are eliminated exactly: ``Gamma^r``, ``Lambda^r`` and the rotational inertia
``J^r``, ``d_b = a_b.(Lambda^r - c_b J^r).a_b``.  For each branch ``b`` (``c_b``, ``a_b`` the
eigenpairs of ``Gamma``): ``d_b = a_b.Lambda.a_b`` (consistent) and ``d^g_b = a_b.Lambda^g.a_b`` with
``Lambda^g = A^g n n n n`` (eq. 31a) at the same polarisation.

Fabric (conventions, "Averaging and inversion"): ``Gamma`` at ``l = 1``, ``N_p = l2N_p`` with the
``|l|^2``-weighted harmonics, ``Lambda`` and ``Lambda^g`` at ``N_p = l4N_p`` with the ``|l|^4``-weighted
ones: then the translational form is the exact ``k^2`` and ``k^4`` term of ``(1/V) sum_c 2 (1 - cos
k.l_c) K_c``, the affine (every grain on the plane wave, no rotation) Bloch matrix of any assembly.
The rotating form needs one branch length: ``l = sqrt(l4N_p / l2N_p)``, ``N_p = l2N_p^2 / l4N_p``
(both exact where all ``|l|`` are equal) and the ``|l|^4``-weighted harmonics.

Where it is exact: a Bravais lattice with one grain per cell (the hexagonal lattice, assembly A) has
no internal relaxation, so the closed form is its exact ``c`` and ``d`` (``k_s = 0``: translational;
``k_s > 0``: rotating).  In cells with several inequivalent grains (B, C, packings) the grains
relax non-affinely (``H_2`` and ``J`` of ``grainmech.runtime.mechanics.longwave``): the exact ``d``
then has the fluctuation field's static part, its inertia and the ``k^3`` coupling, which no
directional average of the contacts carries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grainmech.runtime.mechanics.longwave import unit_directions


@dataclass(frozen=True)
class ClosedFormWave:
    """``c`` [m, 2] GPa, ``d`` [m, 2] kN (consistent), ``d_eq31a`` [m, 2] kN (eq. 31a at the same
    polarisations), ``polarisation`` [m, 2, 2] (columns ``a_b``), branches by ascending ``c``;
    ``rotations``: the grain rotations were eliminated (rotating form)."""

    n: np.ndarray
    c: np.ndarray
    d: np.ndarray
    d_eq31a: np.ndarray
    polarisation: np.ndarray
    rotations: bool

    def to_dict(self) -> dict:
        return {"n": self.n.tolist(), "c_GPa": self.c.tolist(), "d_kN": self.d.tolist(),
                "d_eq31a_kN": self.d_eq31a.tolist(), "rotations": self.rotations}


def measured_fabric(assembly):
    """The fabric (``contacts.Fabric``) of the load-bearing contacts of a 2-D assembly (rattlers with fewer
    than 2 contacts removed iteratively, as the discrete model does), over the cell's area."""
    from grainmech.runtime.mechanics.contacts import fabric, find_contacts, rattlers
    from grainmech.runtime.mechanics.experiments import subset_contacts

    c = find_contacts(assembly.centres, assembly.radii, assembly.cell)
    dead = rattlers(c, assembly.n_grains)
    c = subset_contacts(c, ~dead[c.a] & ~dead[c.b])
    return fabric(c, assembly.volume)


def _branch(P: np.ndarray, M: np.ndarray) -> np.ndarray:
    return np.einsum("mkb,mkl,mlb->mb", P, M, P)


def A_consistent(fabric, *, k_n, k_s, k_ns=0.0) -> np.ndarray:
    """``A^c = -(l^4 N_p/12) <K n n n n> = -(1/3) A^g`` [8, 8] kN at the measured fabric (``l4N_p``, ``|l|^4`` weights)."""
    from grainmech.generated import longwave_2d

    return longwave_2d.A_consistent(k_n, k_s, k_ns, 1.0, fabric.l4N_p, **fabric.harmonics_l4)


def closed_form_wave(fabric, n, *, k_n, k_s, k_ns=0.0, G=0.0, rotations="auto") -> ClosedFormWave:
    """``c`` and ``d`` of the consistent closed form, and eq. (31a)'s ``d``, for directions ``n`` (angles [m]
    in radians or vectors [m, 2]) at a measured ``fabric`` (module docstring).

    ``rotations``: ``"auto"`` eliminates the grain rotations when ``k_s > 0`` (as the discrete model
    keeps them), ``True`` / ``False`` force the rotating / translational form.  The rotating form
    needs ``k_s > 0`` (ValueError otherwise).
    """
    from grainmech.generated import longwave_2d as L

    n = unit_directions(n)
    k1, k2 = n[:, 0], n[:, 1]
    h2, h4 = fabric.harmonics_l2, fabric.harmonics_l4
    if rotations == "auto":
        rotations = k_s > 0
    if rotations not in (True, False):
        raise ValueError(f"rotations must be 'auto', True or False, got {rotations!r}")
    Lg = L.lambda_eq31a(k_n, k_s, k_ns, 1.0, fabric.l4N_p, k1, k2, **h4)
    if rotations:
        if not k_s > 0:
            raise ValueError("the rotating form eliminates the grain rotations through k_s: it needs k_s > 0")
        l = np.sqrt(fabric.l4N_p / fabric.l2N_p)
        N_p = fabric.l2N_p ** 2 / fabric.l4N_p
        args = (k_n, k_s, k_ns, G, l, N_p, k1, k2)
        Gam = L.christoffel_rotating(*args, **h4)
        c, P = np.linalg.eigh(Gam)
        d = _branch(P, L.lambda_rotating(*args, **h4)) - c * _branch(P, L.inertia_rotating(*args, **h4))
    else:
        Gam = L.christoffel_affine(k_n, k_s, k_ns, 1.0, fabric.l2N_p, k1, k2, **h2)
        c, P = np.linalg.eigh(Gam)
        d = _branch(P, L.lambda_consistent(k_n, k_s, k_ns, 1.0, fabric.l4N_p, k1, k2, **h4))
    return ClosedFormWave(n=n, c=c, d=d, d_eq31a=_branch(P, Lg), polarisation=P, rotations=bool(rotations))
