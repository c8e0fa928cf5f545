"""Periodic contact detection (Section 3.1): contact list with image shifts, fabric, rattlers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grainmech.derive import notation


@dataclass(frozen=True)
class Contacts:
    """Each contact once, between grain ``a`` and grain ``b`` (possibly a periodic image).

    Attributes
    ----------
    a, b : [nc] int, grain indices (``a != b`` or a self-image contact).
    shift : [nc, dim] float, mm: the periodic image offset of ``b``, so the
        branch vector is ``l = centres[b] + shift - centres[a]``.
    l : [nc, dim] float, mm, branch vectors (dim = 2 for disks, 3 for spheres).
    """

    a: np.ndarray
    b: np.ndarray
    shift: np.ndarray
    l: np.ndarray

    @property
    def n_contacts(self) -> int:
        return int(self.a.shape[0])

    @property
    def dim(self) -> int:
        return int(self.l.shape[1])

    @property
    def length(self) -> np.ndarray:
        return np.hypot.reduce(self.l, axis=1)   # hypot: correctly rounded, the packings' overlaps rely on it

    @property
    def normal(self) -> np.ndarray:
        """``n = l/|l|``, [nc, dim]."""
        return self.l / self.length[:, None]

    @property
    def tangent(self) -> np.ndarray:
        """``s = (-n2, n1)``, eq. (28), [nc, 2]: 2-D only (in 3-D the tangent plane has no preferred
        direction; see ``grainmech.runtime.mechanics.stiffness`` for the frame used there)."""
        if self.dim != 2:
            raise ValueError("the tangent s of eq. (28) is defined for 2-D contacts only")
        n = self.normal
        return np.stack([-n[:, 1], n[:, 0]], axis=1)


def find_contacts(centres: np.ndarray, radii: np.ndarray, cell: np.ndarray, rel_tol: float = 1e-9) -> Contacts:
    """Disks or spheres that touch or overlap: ``|l| <= (R_a + R_b)(1 + rel_tol)``, each pair once, periodic.

    ``centres`` [n, dim], ``cell`` [dim, dim] (columns the lattice vectors), dim = 2 or 3.
    Neighbour search with ``scipy.spatial.cKDTree`` over the grains and their
    ``3^dim`` periodic images (works for any cell, rectangular or oblique), never
    an all-pairs loop.  A contact between ``a`` and an image of ``b`` is kept
    once: pairs with ``a < b`` for every shift, and ``a == b`` (a grain touching
    its own image, possible only in tiny cells) for half of the shifts (those whose
    first nonzero offset is positive).  Returned sorted by ``(a, b, shift)`` so the
    list does not depend on the order the tree reports pairs.
    """
    from scipy.spatial import cKDTree

    from grainmech.runtime.assembly import image_offsets
    from grainmech.runtime.assembly.core import check_images

    centres = np.asarray(centres, dtype=float)
    radii = np.asarray(radii, dtype=float)
    cell = np.asarray(cell, dtype=float)
    n, dim = centres.shape
    # the search sees the 3^dim nearest images only: a grain wider than the cell would overlap more
    check_images(radii, cell, "find_contacts")
    # the 3^dim block of images; index = image * n + grain
    offs = image_offsets(dim)
    shifts = offs @ cell.T  # [3^dim, dim]
    images = (centres[None, :, :] + shifts[:, None, :]).reshape(-1, dim)
    r_max = float(radii.max())
    tree = cKDTree(images)
    base = cKDTree(centres)
    # candidate pairs: a real grain against every image within 2 r_max (1 + tol)
    pairs = base.query_ball_tree(tree, r=2.0 * r_max * (1.0 + rel_tol))
    a = np.repeat(np.arange(n), [len(p) for p in pairs])
    j = np.fromiter((q for p in pairs for q in p), dtype=np.int64, count=int(sum(len(p) for p in pairs)))
    img, b = np.divmod(j, n)
    shift = shifts[img]
    lvec = centres[b] + shift - centres[a]
    dist = np.hypot.reduce(lvec, axis=1)
    touching = dist <= (radii[a] + radii[b]) * (1.0 + rel_tol)
    not_self = dist > 0.0
    # each contact once: a < b, or a == b with the image offset's first nonzero component positive
    o = offs[img]
    first_nonzero = np.take_along_axis(o, np.argmax(o != 0, axis=1)[:, None], axis=1)[:, 0]
    half = first_nonzero > 0
    keep = touching & not_self & ((a < b) | ((a == b) & half))
    a, b, shift, lvec = a[keep], b[keep], shift[keep], lvec[keep]
    order = np.lexsort(tuple(shift[:, k] for k in range(dim - 1, -1, -1)) + (b, a))
    return Contacts(a=a[order], b=b[order], shift=shift[order], l=lvec[order])


@dataclass(frozen=True)
class Fabric:
    """Fabric of an assembly (Section 4.3, conventions 'Averaging and inversion').

    ``N_p`` contacts per unit area [1/mm^2]; ``l2N_p = sum |l|^2 / area`` [-];
    ``l4N_p = sum |l|^4 / area`` [mm^2].  ``harmonics*`` are the even
    harmonics ``a2, b2, a4, b4, a6, b6`` of the measured density of contact
    directions (each contact counts for ``n`` and ``-n``, so odd ones vanish):
    ``a_m = 2 sum_c w_c cos(m t_c) / sum_c w_c``, with weights ``w = 1``,
    ``|l|^2`` and ``|l|^4``.  With the ``|l|^2`` weights, eq. (29) with
    ``l^2 N_p = l2N_p`` reproduces the affine (Voigt) ``C^M`` of the assembly
    exactly; with ``|l|^4`` weights eq. (31a) reproduces the affine ``A^g``.
    """

    N_p: float
    l2N_p: float
    l4N_p: float
    harmonics: dict
    harmonics_l2: dict
    harmonics_l4: dict

    def to_dict(self) -> dict:
        return {"N_p": self.N_p, "l2N_p": self.l2N_p, "l4N_p": self.l4N_p, "harmonics": self.harmonics,
                "harmonics_l2": self.harmonics_l2, "harmonics_l4": self.harmonics_l4}


def _harmonics(theta: np.ndarray, w: np.ndarray) -> dict:
    out = {}
    for m in notation.HARMONIC_ORDERS:
        out[f"a{m}"] = float(2.0 * np.sum(w * np.cos(m * theta)) / np.sum(w))
        out[f"b{m}"] = float(2.0 * np.sum(w * np.sin(m * theta)) / np.sum(w))
    return out


def fabric(contacts: Contacts, measure: float):
    """Fabric of a contact list in a cell of the given ``measure``: the area (mm^2) in 2-D, a
    :class:`Fabric`; the volume (mm^3) in 3-D, a :class:`Fabric3D` (:func:`fabric_from_branches`).
    The dimension is the contacts' own."""
    if contacts.dim == 3:
        return fabric_from_branches(contacts.l, measure)
    area = measure
    L2 = np.sum(contacts.l**2, axis=1)
    theta = np.arctan2(contacts.l[:, 1], contacts.l[:, 0])
    return Fabric(
        N_p=contacts.n_contacts / area,
        l2N_p=float(L2.sum() / area),
        l4N_p=float((L2**2).sum() / area),
        harmonics=_harmonics(theta, np.ones_like(L2)),
        harmonics_l2=_harmonics(theta, L2),
        harmonics_l4=_harmonics(theta, L2**2),
    )


def coefficient_names() -> tuple[str, ...]:
    """The names of the spherical-harmonic coefficients of a 3-D fabric (``harmonics_3d.COEFFICIENTS``)."""
    from grainmech.generated import harmonics_3d

    return harmonics_3d.COEFFICIENTS


@dataclass(frozen=True)
class Fabric3D:
    """Fabric of a 3-D assembly: ``N_p`` contacts per volume, ``l2N_p = sum |l|^2 / V``,
    ``l4N_p = sum |l|^4 / V``, and the harmonic coefficients ``a_lm`` (names of
    ``harmonics_3d.COEFFICIENTS``) of the contact directions weighted by ``|l|^2`` and ``|l|^4``."""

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
        names = set(coefficient_names())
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


def coordination(contacts: Contacts, n_grains: int, active: np.ndarray | None = None) -> np.ndarray:
    """Contacts per grain, [n_grains] int.  A grain touching its own periodic image counts it
    twice (it touches the image on either side).  With ``active`` ([n] bool), only contacts
    between two active grains count."""
    a, b = contacts.a, contacts.b
    if active is not None:
        keep = active[a] & active[b]
        a, b = a[keep], b[keep]
    return np.bincount(a, minlength=n_grains) + np.bincount(b, minlength=n_grains)


def rattlers(contacts: Contacts, n_grains: int, min_contacts: int = 2) -> np.ndarray:
    """Grains that cannot carry load: [n_grains] bool, True for a rattler.

    Iteratively removes grains with fewer than ``min_contacts`` contacts among the
    grains still present (conventions: in 2-D with tangential stiffness a grain with
    fewer than 2 contacts cannot carry load; 3 is the frictionless criterion), until
    every remaining grain has at least ``min_contacts``.  Each pass is vectorised
    (``np.bincount``); the number of passes is the depth of the removal cascade.
    """
    if int(min_contacts) != min_contacts or min_contacts < 0:
        raise ValueError(f"min_contacts must be a non-negative integer, got {min_contacts!r}")
    removed = np.zeros(n_grains, dtype=bool)
    while True:
        z = coordination(contacts, n_grains, ~removed)
        new = ~removed & (z < min_contacts)
        if not new.any():
            return removed
        removed |= new


def crossing_grains(contacts: Contacts, n_grains: int) -> np.ndarray:
    """Grains with a contact crossing the cell edge (a nonzero image shift): [n_grains] bool.
    The conventions' default boundary set of the ``paper`` boundary mode."""
    out = np.zeros(n_grains, dtype=bool)
    cross = np.any(contacts.shift != 0.0, axis=1)
    out[contacts.a[cross]] = True
    out[contacts.b[cross]] = True
    return out


def spanning_rank(contacts: Contacts, n_grains: int, grains: np.ndarray | None = None) -> int:
    """In how many independent directions (0 to dim) the contact network of ``grains`` (default: every
    grain with a contact) closes on itself across the periodic cell.

    The largest connected cluster is unwrapped along a breadth-first spanning tree (positions ``u``
    with ``u_b - u_a = l`` on every tree contact, summed to the root by pointer doubling); every
    other contact of the cluster then closes a loop whose winding ``(x_b + shift) - x_a - (u_b - u_a)``
    is a lattice vector of the cell. The rank of those windings is the number of directions in which
    the network percolates: a periodic network can carry a macroscopic strain only where it does, so a
    rank below dim means the periodic C^M is singular and the paper mode's boundary holds up grains
    that the cell's interior does not connect.
    """
    import scipy.sparse as sps
    from scipy.sparse import csgraph

    if contacts.n_contacts == 0:
        return 0
    a, b = contacts.a, contacts.b
    g = sps.coo_matrix((np.ones(a.size), (a, b)), shape=(n_grains, n_grains)).tocsr()
    n_comp, label = csgraph.connected_components(g, directed=False)
    sizes = np.bincount(label[np.concatenate([a, b])], minlength=n_comp)
    big = int(np.argmax(sizes))
    on = label[a] == big
    ca, cb, cl = a[on], b[on], contacts.l[on]
    self_image = ca == cb            # a grain touching its own image: a loop of winding l by itself
    wind = [cl[self_image]]
    ca, cb, cl = ca[~self_image], cb[~self_image], cl[~self_image]
    if ca.size:
        # a spanning tree of the cluster: the breadth-first predecessors, and for each tree pair the first
        # contact between the two grains (several contacts may join a pair through different images)
        order, pred = csgraph.breadth_first_order(g, int(ca[0]), directed=False, return_predecessors=True)
        child = order[1:]
        key = np.minimum(ca, cb) * n_grains + np.maximum(ca, cb)
        uniq, first = np.unique(key, return_index=True)
        want = np.minimum(pred[child], child) * n_grains + np.maximum(pred[child], child)
        k_tree = first[np.searchsorted(uniq, want)]
        in_tree = np.zeros(ca.size, dtype=bool)
        in_tree[k_tree] = True
        # unwrap: u_child - u_parent = the tree contact's branch vector, oriented parent -> child; the sum
        # along each path to the root by pointer doubling (log2(depth) vectorised steps, no loop over grains)
        parent = np.arange(n_grains)
        parent[child] = pred[child]
        u = np.zeros((n_grains, contacts.dim))
        u[child] = np.where((ca[k_tree] == pred[child])[:, None], cl[k_tree], -cl[k_tree])
        while np.any(parent[parent] != parent):
            u += u[parent] * (parent != np.arange(n_grains))[:, None]
            parent = parent[parent]
        ra, rb = ca[~in_tree], cb[~in_tree]
        wind.append(cl[~in_tree] - (u[rb] - u[ra]))
    W = np.vstack(wind)
    if W.size == 0:
        return 0
    scale = float(np.max(np.abs(contacts.l)))
    sv = np.linalg.svd(W, compute_uv=False)
    return int(np.sum(sv > 1e-6 * scale * np.sqrt(W.shape[0])))
