"""Contact kinematics and the assembly stiffness of Section 3.1: ``B``, ``D`` and ``S = B^T D B`` (eq. 23).

Degrees of freedom (conventions, "The discrete model"): three per grain,
``(u1, u2, w)``, grain ``g`` owning columns ``3g, 3g+1, 3g+2``.

Contact ``c`` between grains ``a`` and ``b`` (``b`` possibly a periodic image)
has the branch vector ``l = x_b + shift - x_a``, ``n = l/|l|`` and
``s = (-n2, n1)`` (eq. 28).  Its local deformation vector is

    q_c = (delta.n, delta.s, theta),
    delta = (u_b - u_a) - (R_a w_a + R_b w_b) s,    theta = w_b - w_a,

owning rows ``3c, 3c+1, 3c+2`` of the kinematic matrix ``B`` [3 nc, 3 ng]
(``q = B u``).  The contact stiffness of eq. (19) in the local ``(n, s)``
frame is ``D_c = [[K_n, K_ns, 0], [K_ns, K_s, 0], [0, 0, G]]``; ``D`` is the
block-diagonal [3 nc, 3 nc] matrix of all ``D_c``.  The energy of the cell is
``1/2 q.D.q`` and the stiffness matrix of eq. (23) is ``S = B^T D B``.

Because ``s.n = 0`` the rotations do not enter ``delta.n``; a rigid rotation
``u_g = omega e3 x (x_g - x0)``, ``w_g = omega`` gives
``delta = omega (|l| - R_a - R_b) s``, which vanishes for touching disks.

Spheres (3-D; conventions, "3-D discrete model"): six DOFs per sphere,
``(u1, u2, u3, w1, w2, w3)``, sphere ``g`` owning columns ``6g .. 6g+5``;

    delta = (u_b - u_a) - (R_a w_a + R_b w_b) x n,    theta = w_b - w_a,
    q_c = (delta.n, delta.t1, delta.t2, theta.n, theta.t1, theta.t2),

rows ``6c .. 6c+5``, with the deterministic right-handed tangent frame
``(n, t1, t2)`` of :func:`tangent_frame`, and ``D_c = diag(K_n, K_s, K_s, G_t, G, G)``.
With ``w = w e3`` and ``n`` in the plane, ``e3 x n = s`` and this is the 2-D delta.
A rigid rotation ``u_g = omega x (x_g - x0)``, ``w_g = omega`` gives
``delta = (|l| - R_a - R_b) omega x n``: zero for touching spheres.  The energy does
not depend on the tangent frame because ``K_s`` and ``G`` are isotropic in the
tangent plane (``D_c`` restricted to it is a multiple of the identity).

All matrices are built as one COO triple (no Python loop over contacts) and
converted once.  The dimension is the contacts' (``Contacts.dim``); only the
per-dimension tables below and the local frame differ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from grainmech.runtime.bounds import magnitudes
from grainmech.runtime.mechanics.admissibility import rules
from grainmech.runtime.mechanics.contacts import Contacts


#: DOFs per grain: (u1, u2, w) for disks, (u1, u2, u3, w1, w2, w3) for spheres.
DOFS_PER_GRAIN = {2: 3, 3: 6}
#: the translation DOFs among them (local offsets); the rest are rotations.
TRANSLATION_DOFS = {2: (0, 1), 3: (0, 1, 2)}
#: rows of q per contact: (delta.n, delta.s, theta) / (delta.n, delta.t1, delta.t2, theta.n, theta.t1, theta.t2).
Q_PER_CONTACT = {2: 3, 3: 6}


def dofs_per_grain(dim: int) -> int:
    """3 (disks) or 6 (spheres); a ValueError for any other dimension."""
    if dim not in DOFS_PER_GRAIN:
        raise ValueError(f"contacts of dimension {dim}: grainmech models disks (2) and spheres (3)")
    return DOFS_PER_GRAIN[dim]


@dataclass(frozen=True)
class ContactStiffness:
    """Grain-pair constants of eq. (19), one value per contact, [nc] float each.

    ``k_n`` > 0, ``k_s`` >= 0, ``k_n k_s >= k_ns^2`` (so every ``D_c`` is
    positive semi-definite), ``G`` >= 0; kN/mm for the forces, kN mm for ``G``.
    ``G_t`` >= 0 (kN mm, spheres only): the twisting stiffness about ``n``
    (conventions: ``G_pq = G (delta - nn) + G_t nn``); None for disks.
    """

    k_n: np.ndarray
    k_s: np.ndarray
    k_ns: np.ndarray
    G: np.ndarray
    G_t: np.ndarray | None = None

    @property
    def n_contacts(self) -> int:
        return int(self.k_n.shape[0])

    def subset(self, keep: np.ndarray) -> "ContactStiffness":
        """The constants of the contacts selected by ``keep`` ([nc] bool or an index array)."""
        return ContactStiffness(self.k_n[keep], self.k_s[keep], self.k_ns[keep], self.G[keep],
                                None if self.G_t is None else self.G_t[keep])

    @property
    def rotations_carry_stiffness(self) -> bool:
        """False when ``K_s = K_ns = 0`` and ``G = 0`` (and ``G_t = 0``) on every contact: then no energy
        depends on ``w``."""
        twist = self.G_t is not None and bool(np.any(self.G_t != 0))
        return bool(np.any(self.k_s != 0) or np.any(self.k_ns != 0) or np.any(self.G != 0) or twist)


def contact_stiffness(n_contacts: int, k_n, k_s, k_ns=0.0, G=0.0, *, G_t=None, dim: int = 2) -> ContactStiffness:
    """Broadcast and validate the constants of eq. (19) to [nc] arrays.

    Each of ``k_n, k_s, k_ns, G`` (and ``G_t``) is a scalar or an [nc] array.
    ``dim = 3`` (spheres): ``k_ns`` must be 0 (the conventions: a tangent-plane
    isotropic contact has no ``K_ns``) and ``G_t`` defaults to ``G``; ``dim = 2``
    refuses ``G_t`` (a disk has no twist).  Raises ValueError naming the
    offending parameter (and the first offending contact).
    """
    if dim not in DOFS_PER_GRAIN:
        raise ValueError(f"contact_stiffness: dim must be 2 (disks) or 3 (spheres), got {dim!r}")
    if dim == 2 and G_t is not None:
        raise ValueError("G_t (twisting stiffness about the normal) exists for spheres only; a 2-D contact has "
                         "one rotation, whose stiffness is G")
    out = {}
    named = [("k_n", k_n), ("k_s", k_s), ("k_ns", k_ns), ("G", G)]
    if dim == 3:
        named.append(("G_t", G if G_t is None else G_t))
    for name, value in named:
        # a stiffness is a real number: text ("17.5"), booleans and complex values are refused, not converted
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":
            raise ValueError(f"{name} must be a real number or an array of real numbers, got {value!r} "
                             f"({type(value).__name__}{'' if raw.ndim == 0 else ', dtype ' + str(raw.dtype)})")
        arr = raw.astype(float)
        if arr.ndim == 0:
            arr = np.full(n_contacts, float(arr))
        elif arr.shape != (n_contacts,):
            raise ValueError(f"{name} must be a scalar or have shape [{n_contacts}] (one value per contact), "
                             f"got shape {list(arr.shape)}")
        bad = ~np.isfinite(arr)
        if bad.any():
            raise ValueError(f"{name} must be finite; contact {int(np.argmax(bad))} has {float(arr[bad][0])!r}")
        magnitudes(name, arr, "contact")  # the range of runtime/bounds.py: no product overflows
        out[name] = arr.copy()
    if dim == 3:
        bad = out["k_ns"] != 0
        if bad.any():
            raise ValueError(f"k_ns must be 0 for spheres (3-D): a contact isotropic in its tangent plane has no "
                             f"K_ns, which needs a preferred tangent direction (docs/conventions.md, 'Three "
                             f"dimensions'); contact {int(np.argmax(bad))} has K_ns={float(out['k_ns'][bad][0])!r}")
        bad = ~(out["G_t"] >= 0)
        if bad.any():
            raise ValueError(f"G_t: the contact stiffness must satisfy G_t >= 0; contact {int(np.argmax(bad))} has "
                             f"G_t={float(out['G_t'][bad][0])!r}")
    checks = rules(out["k_n"], out["k_s"], out["k_ns"], out["G"])  # the one rule (admissibility.py)
    for name, bad, rule in checks:
        if bad.any():
            c = int(np.argmax(bad))
            raise ValueError(f"{name}: the contact stiffness must satisfy {rule}; contact {c} has "
                             f"K_n={float(out['k_n'][c])!r}, K_s={float(out['k_s'][c])!r}, "
                             f"K_ns={float(out['k_ns'][c])!r}, G={float(out['G'][c])!r}")
    return ContactStiffness(**out)


def tangent_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tangent frame ``(t1, t2)`` [nc, 3] each of unit normals ``n`` [nc, 3]: ``(n, t1, t2)`` right-handed.

    Deterministic: ``e`` is the coordinate axis with the smallest ``|n_k|`` (the first such axis
    on ties), ``t1 = (e - (e.n) n)/|...|``, ``t2 = n x t1``.  ``|e.n| <= 1/sqrt 3``, so the
    projection never degenerates.  Any frame gives the same energy (the tangential stiffness is
    isotropic); this one only fixes the rows of ``B``.
    """
    n = np.asarray(n, dtype=float)
    k = np.argmin(np.abs(n), axis=1)
    e = np.zeros_like(n)
    e[np.arange(n.shape[0]), k] = 1.0
    t1 = e - np.sum(e * n, axis=1)[:, None] * n
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n, t1)


def kinematic_matrix(contacts: Contacts, radii: np.ndarray, n_grains: int) -> sp.csr_matrix:
    """``B`` [3 nc, 3 ng] with ``q = B u``, ``q_c = (delta.n, delta.s, theta)`` (Section 3.1, eqs. 18-21).

    Spheres (``contacts.dim == 3``): ``B`` [6 nc, 6 ng], see :func:`kinematic_matrix_3d`.

    Rows of contact ``c``::

        3c   : -n.u_a + n.u_b
        3c+1 : -s.u_a + s.u_b - R_a w_a - R_b w_b
        3c+2 : -w_a + w_b

    A self-image contact (``a == b``) is handled by the COO summation of duplicates.
    """
    if contacts.dim == 3:
        return kinematic_matrix_3d(contacts, radii, n_grains)
    radii = np.asarray(radii, dtype=float)
    a = np.asarray(contacts.a, dtype=np.int64)
    b = np.asarray(contacts.b, dtype=np.int64)
    nc = a.shape[0]
    n = contacts.normal
    s = contacts.tangent
    c3 = 3 * np.arange(nc, dtype=np.int64)
    ones = np.ones(nc)
    # 14 entries per contact: (row offset, column grain, column offset, value)
    rows = np.concatenate([c3, c3, c3, c3,                                   # delta.n
                           c3 + 1, c3 + 1, c3 + 1, c3 + 1, c3 + 1, c3 + 1,   # delta.s
                           c3 + 2, c3 + 2])                                   # theta
    cols = np.concatenate([3 * a, 3 * a + 1, 3 * b, 3 * b + 1,
                           3 * a, 3 * a + 1, 3 * b, 3 * b + 1, 3 * a + 2, 3 * b + 2,
                           3 * a + 2, 3 * b + 2])
    vals = np.concatenate([-n[:, 0], -n[:, 1], n[:, 0], n[:, 1],
                           -s[:, 0], -s[:, 1], s[:, 0], s[:, 1], -radii[a], -radii[b],
                           -ones, ones])
    return sp.coo_matrix((vals, (rows, cols)), shape=(3 * nc, 3 * n_grains)).tocsr()


def kinematic_matrix_3d(contacts: Contacts, radii: np.ndarray, n_grains: int) -> sp.csr_matrix:
    """``B`` [6 nc, 6 ng] of spheres: ``q_c = (delta.n, delta.t1, delta.t2, theta.n, theta.t1, theta.t2)``.

    ``delta = (u_b - u_a) - (R_a w_a + R_b w_b) x n``, ``theta = w_b - w_a``, ``(t1, t2)`` of
    :func:`tangent_frame`.  With ``(w x n).t = w.(n x t)``, ``n x t1 = t2`` and ``n x t2 = -t1``,
    the rows of contact ``c`` are::

        6c   : -n.u_a + n.u_b
        6c+1 : -t1.u_a + t1.u_b - R_a t2.w_a - R_b t2.w_b
        6c+2 : -t2.u_a + t2.u_b + R_a t1.w_a + R_b t1.w_b
        6c+3 .. 6c+5 : -e.w_a + e.w_b for e = n, t1, t2

    Built as [nc, 6, 12] local blocks over ``(u_a, w_a, u_b, w_b)``, of which the 48 structural
    entries per contact (18 of ``delta`` on the translations, 12 of ``delta.t`` and 18 of ``theta`` on the
    rotations) go into one COO triple (duplicates of a self-image contact summed).
    """
    rows, cols, vals, _ = _local_blocks_3d(contacts, radii)
    return sp.coo_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(6 * rows.shape[0], 6 * n_grains)).tocsr()


def _local_blocks_3d(contacts: Contacts, radii: np.ndarray):
    """``(rows, cols, vals, end)`` [nc, 48] each: the structural entries of :func:`kinematic_matrix_3d`, and
    ``end`` [48] (0: the entry is on grain ``a``, 1: on grain ``b``)."""
    radii = np.asarray(radii, dtype=float)
    a = np.asarray(contacts.a, dtype=np.int64)
    b = np.asarray(contacts.b, dtype=np.int64)
    nc = a.shape[0]
    n = contacts.normal
    t1, t2 = tangent_frame(n)
    Ra, Rb = radii[a][:, None], radii[b][:, None]
    L = np.zeros((nc, 6, 12))
    for r, e in enumerate((n, t1, t2)):
        L[:, r, 0:3], L[:, r, 6:9] = -e, e                    # translations
        L[:, 3 + r, 3:6], L[:, 3 + r, 9:12] = -e, e           # theta.e
    L[:, 1, 3:6], L[:, 1, 9:12] = -Ra * t2, -Rb * t2          # delta.t1 from the rotations
    L[:, 2, 3:6], L[:, 2, 9:12] = Ra * t1, Rb * t1            # delta.t2 from the rotations
    pattern = np.zeros((6, 12), dtype=bool)
    pattern[0:3, 0:3] = pattern[0:3, 6:9] = True
    pattern[1:3, 3:6] = pattern[1:3, 9:12] = True
    pattern[3:6, 3:6] = pattern[3:6, 9:12] = True
    r_loc, c_loc = np.nonzero(pattern)
    col_grain = np.where(c_loc < 6, 0, 1)                    # 0: grain a, 1: grain b
    ends = np.stack([a, b], axis=1)                          # [nc, 2]
    rows = 6 * np.arange(nc, dtype=np.int64)[:, None] + r_loc[None, :]
    cols = 6 * ends[:, col_grain] + (c_loc % 6)[None, :]
    return rows, cols, L[:, r_loc, c_loc], col_grain


def kinematic_ends_3d(contacts: Contacts, radii: np.ndarray, n_grains: int) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``(B_a, B_b)`` [6 nc, 6 ng]: the entries of :func:`kinematic_matrix_3d` on the ``a`` end and on the ``b``
    end of each contact (``B_a + B_b = B``), for the Bloch phase of the ``b`` end (dispersion)."""
    rows, cols, vals, end = _local_blocks_3d(contacts, radii)
    shape = (6 * rows.shape[0], 6 * n_grains)
    return tuple(sp.coo_matrix((vals[:, end == e].ravel(), (rows[:, end == e].ravel(), cols[:, end == e].ravel())),
                               shape=shape).tocsr() for e in (0, 1))


def stiffness_block_matrix(k: ContactStiffness) -> sp.csr_matrix:
    """``D`` [3 nc, 3 nc]: block diagonal of ``D_c = [[K_n, K_ns, 0], [K_ns, K_s, 0], [0, 0, G]]`` (eq. 19).

    Spheres (``k.G_t`` given): ``D`` [6 nc, 6 nc] diagonal, ``D_c = diag(K_n, K_s, K_s, G_t, G, G)``
    over ``(delta.n, delta.t1, delta.t2, theta.n, theta.t1, theta.t2)``.
    """
    nc = k.n_contacts
    if k.G_t is not None:
        return sp.diags(np.stack([k.k_n, k.k_s, k.k_s, k.G_t, k.G, k.G], axis=1).ravel(), format="csr")
    c3 = 3 * np.arange(nc, dtype=np.int64)
    rows = np.concatenate([c3, c3 + 1, c3, c3 + 1, c3 + 2])
    cols = np.concatenate([c3, c3 + 1, c3 + 1, c3, c3 + 2])
    vals = np.concatenate([k.k_n, k.k_s, k.k_ns, k.k_ns, k.G])
    return sp.coo_matrix((vals, (rows, cols)), shape=(3 * nc, 3 * nc)).tocsr()


def stiffness_matrix(B: sp.spmatrix, D: sp.spmatrix) -> sp.csr_matrix:
    """Eq. (23): ``S = B^T D B`` [3 ng, 3 ng] (spheres: [6 ng, 6 ng]), symmetric positive semi-definite."""
    B = sp.csr_matrix(B)
    return (B.T @ (D @ B)).tocsr()


def energy(q: np.ndarray, D: sp.spmatrix) -> np.ndarray:
    """``1/2 q.D.q`` for ``q`` [3 nc] (spheres [6 nc]) or for each column of ``q`` [3 nc, k]."""
    q = np.asarray(q, dtype=float)
    return 0.5 * np.einsum("i...,i...->...", q, D @ q)
