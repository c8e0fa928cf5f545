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

All matrices are built as one COO triple (no Python loop over contacts) and
converted once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from grainmech.runtime.mechanics.admissibility import rules
from grainmech.runtime.mechanics.contacts import Contacts


@dataclass(frozen=True)
class ContactStiffness:
    """Grain-pair constants of eq. (19), one value per contact, [nc] float each.

    ``k_n`` > 0, ``k_s`` >= 0, ``k_n k_s >= k_ns^2`` (so every ``D_c`` is
    positive semi-definite), ``G`` >= 0; kN/mm for the forces, kN mm for ``G``.
    """

    k_n: np.ndarray
    k_s: np.ndarray
    k_ns: np.ndarray
    G: np.ndarray

    @property
    def n_contacts(self) -> int:
        return int(self.k_n.shape[0])

    def subset(self, keep: np.ndarray) -> "ContactStiffness":
        """The constants of the contacts selected by ``keep`` ([nc] bool or an index array)."""
        return ContactStiffness(self.k_n[keep], self.k_s[keep], self.k_ns[keep], self.G[keep])

    @property
    def rotations_carry_stiffness(self) -> bool:
        """False when ``K_s = K_ns = 0`` and ``G = 0`` on every contact: then no energy depends on ``w``."""
        return bool(np.any(self.k_s != 0) or np.any(self.k_ns != 0) or np.any(self.G != 0))


def contact_stiffness(n_contacts: int, k_n, k_s, k_ns=0.0, G=0.0) -> ContactStiffness:
    """Broadcast and validate the constants of eq. (19) to [nc] arrays.

    Each of ``k_n, k_s, k_ns, G`` is a scalar or an [nc] array.  Raises
    ValueError naming the offending parameter (and the first offending contact).
    """
    out = {}
    for name, value in (("k_n", k_n), ("k_s", k_s), ("k_ns", k_ns), ("G", G)):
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
        out[name] = arr.copy()
    checks = rules(out["k_n"], out["k_s"], out["k_ns"], out["G"])  # the one rule (admissibility.py)
    for name, bad, rule in checks:
        if bad.any():
            c = int(np.argmax(bad))
            raise ValueError(f"{name}: the contact stiffness must satisfy {rule}; contact {c} has "
                             f"K_n={float(out['k_n'][c])!r}, K_s={float(out['k_s'][c])!r}, "
                             f"K_ns={float(out['k_ns'][c])!r}, G={float(out['G'][c])!r}")
    return ContactStiffness(**out)


def kinematic_matrix(contacts: Contacts, radii: np.ndarray, n_grains: int) -> sp.csr_matrix:
    """``B`` [3 nc, 3 ng] with ``q = B u``, ``q_c = (delta.n, delta.s, theta)`` (Section 3.1, eqs. 18-21).

    Rows of contact ``c``::

        3c   : -n.u_a + n.u_b
        3c+1 : -s.u_a + s.u_b - R_a w_a - R_b w_b
        3c+2 : -w_a + w_b

    A self-image contact (``a == b``) is handled by the COO summation of duplicates.
    """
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


def stiffness_block_matrix(k: ContactStiffness) -> sp.csr_matrix:
    """``D`` [3 nc, 3 nc]: block diagonal of ``D_c = [[K_n, K_ns, 0], [K_ns, K_s, 0], [0, 0, G]]`` (eq. 19)."""
    nc = k.n_contacts
    c3 = 3 * np.arange(nc, dtype=np.int64)
    rows = np.concatenate([c3, c3 + 1, c3, c3 + 1, c3 + 2])
    cols = np.concatenate([c3, c3 + 1, c3 + 1, c3, c3 + 2])
    vals = np.concatenate([k.k_n, k.k_s, k.k_ns, k.k_ns, k.G])
    return sp.coo_matrix((vals, (rows, cols)), shape=(3 * nc, 3 * nc)).tocsr()


def stiffness_matrix(B: sp.spmatrix, D: sp.spmatrix) -> sp.csr_matrix:
    """Eq. (23): ``S = B^T D B`` [3 ng, 3 ng], symmetric positive semi-definite."""
    B = sp.csr_matrix(B)
    return (B.T @ (D @ B)).tocsr()


def energy(q: np.ndarray, D: sp.spmatrix) -> np.ndarray:
    """``1/2 q.D.q`` for ``q`` [3 nc] or for each column of ``q`` [3 nc, k]."""
    q = np.asarray(q, dtype=float)
    return 0.5 * np.einsum("i...,i...->...", q, D @ q)
