"""Jamming diagnostics of an assembly (disks or spheres), recomputed from its geometry alone."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.mechanics.contacts import Contacts, find_contacts, rattlers


@dataclass(frozen=True)
class JamReport:
    """How jammed an assembly is (see :func:`packing_diagnostics`)."""

    n_grains: int
    phi: float  #: packing fraction (sum pi R^2 / area in 2-D, sum 4/3 pi R^3 / volume in 3-D)
    n_contacts: int  #: all contacts (find_contacts, default tolerance)
    n_rattlers: int  #: grains with < 2 contacts, removed iteratively (conventions)
    n_rattlers_frictionless: int  #: grains with < dim + 1 contacts, removed iteratively
    z: float  #: mean coordination of the load-bearing grains (2 N_c' / N', the < 2 rule)
    z_all: float  #: 2 N_c / N over all grains
    excess_contacts: int  #: N_c' - dim (N' - 1) for the frictionless (< dim + 1) load-bearing set; 0 when that set
    #: is empty (no jammed network: the formula would give +dim, which reads as jammed)
    mean_overlap: float  #: <delta / (R_a + R_b)> over contacts
    max_overlap: float
    max_residual: float  #: max ``|net harmonic force|`` on a load-bearing grain / mean contact force
    connected: bool  #: the load-bearing grains form one contact cluster
    dim: int = 2  #: 2 (disks) or 3 (spheres)
    z_frictionless: float = 0.0  #: mean coordination of the frictionless (< dim + 1) load-bearing set

    def to_dict(self) -> dict:
        return asdict(self)

    def __str__(self) -> str:
        return (f"N={self.n_grains} phi={self.phi:.5f} contacts={self.n_contacts} z={self.z:.4f} "
                f"(all {self.z_all:.4f}) rattlers={self.n_rattlers} (frictionless {self.n_rattlers_frictionless}) "
                f"excess={self.excess_contacts} overlap mean={self.mean_overlap:.2e} max={self.max_overlap:.2e} "
                f"residual={self.max_residual:.2e} connected={self.connected}")


def packing_diagnostics(assembly: Assembly, contacts: Contacts | None = None) -> JamReport:
    """Jamming diagnostics of an assembly of disks or spheres, recomputed from its geometry alone.

    Forces are harmonic with a uniform stiffness: ``f_c = k max(delta_c, 0) n_c``
    (the same law :func:`tridisperse` and :func:`spheres` relax); the residual is
    ``max_i |sum_c f_c| / mean_c |f_c|`` over the load-bearing grains (those
    left after :func:`grainmech.runtime.mechanics.contacts.rattlers` with ``min_contacts=2``).

    Two rattler criteria, both by iterative removal: ``n_rattlers`` the conventions' rule
    (fewer than 2 contacts, for grains with tangential stiffness), ``n_rattlers_frictionless``
    fewer than ``dim + 1``: with normal forces only, a grain is held (its contact forces,
    all compressive, balance and stop every translation) only by at least ``dim + 1`` contacts
    whose normals do not lie in one half-space, i.e. 3 for disks and 4 for spheres.  The jammed
    frictionless network is that set: its contact number is at least ``dim (N' - 1) + 1``
    (Goodrich, Liu & Nagel 2012, PRL 109 095704; ``excess_contacts`` >= 1) and its mean
    coordination ``z_frictionless`` tends to the isostatic ``2 dim`` at jamming.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    c = find_contacts(assembly.centres, assembly.radii, assembly.cell) if contacts is None else contacts
    n, dim = assembly.n_grains, assembly.dim
    R = assembly.radii
    sig = R[c.a] + R[c.b]
    delta = sig - c.length
    rat = rattlers(c, n, min_contacts=2)
    rat3 = rattlers(c, n, min_contacts=dim + 1)
    live = ~rat[c.a] & ~rat[c.b]
    live3 = ~rat3[c.a] & ~rat3[c.b]
    n_live = int(np.sum(~rat))
    n_live3 = int(np.sum(~rat3))
    f = np.maximum(delta, 0.0)[:, None] * c.normal  # on b
    F = np.stack([np.bincount(c.b, weights=f[:, k], minlength=n) - np.bincount(c.a, weights=f[:, k], minlength=n)
                  for k in range(dim)], axis=1)
    mean_f = float(np.maximum(delta[live], 0).mean()) if live.any() else 0.0
    Fl = F[~rat]
    fnorm = np.hypot(Fl[:, 0], Fl[:, 1]) if dim == 2 else np.sqrt(np.einsum("ij,ij->i", Fl, Fl))
    resid = float(fnorm.max() / mean_f) if n_live and mean_f > 0 else float("inf")
    if n_live:
        g = coo_matrix((np.ones(int(live.sum())), (c.a[live], c.b[live])), shape=(n, n))
        n_comp, lab = connected_components(g, directed=False)
        connected = bool(np.unique(lab[~rat]).size == 1)
    else:
        connected = False
    rel = delta / sig
    return JamReport(
        n_grains=n, phi=assembly.packing_fraction, n_contacts=c.n_contacts,
        n_rattlers=int(rat.sum()), n_rattlers_frictionless=int(rat3.sum()),
        z=2.0 * int(live.sum()) / n_live if n_live else 0.0,
        z_all=2.0 * c.n_contacts / n,
        excess_contacts=int(live3.sum()) - dim * (n_live3 - 1) if n_live3 else 0,
        mean_overlap=float(rel.mean()) if rel.size else 0.0,
        max_overlap=float(rel.max()) if rel.size else 0.0,
        max_residual=resid, connected=connected, dim=dim,
        z_frictionless=2.0 * int(live3.sum()) / n_live3 if n_live3 else 0.0)
