"""The Bloch matrix in contact space: ``K(k) = B(k)^H D B(k)`` as products with ``B(k)``, ``B(k)^H`` only.

:mod:`grainmech.runtime.mechanics.dispersion` writes ``K(k) = B(k)^H D B(k)`` with
``B(k) = B_a + Phi(k) B_b`` [3 nc, nd] and ``D`` [3 nc, 3 nc] block-diagonal (eq. 19,
``D_c = [[K_n, K_ns, 0], [K_ns, K_s, 0], [0, 0, G]]``).  Two exact rewritings make the products
with ``K`` cheaper when many columns are applied (the subspace method and the long-wave expansion):

1. Rows of ``D`` that are zero (the rotation row ``3c+2`` of every contact when ``G = 0``) carry no
   energy: ``B^H D B`` is unchanged when they are dropped from ``B`` and ``D``, one third of the
   contact space for ``G = 0``.
2. When what is left of ``D`` is diagonal (``K_ns = 0``) with entries ``d >= 0``,
   ``D = S^2`` with ``S = diag(sqrt(d))``, and ``K(k) = (S B(k))^H (S B(k))``: the rows of ``B_a`` and
   ``B_b`` are scaled once, ``D`` drops out of every product, and a Gram matrix ``V^H K V`` is
   ``W^H W`` with ``W = S B(k) V`` (half the work of a general product, a Hermitian rank-k update).
   Otherwise (``K_ns != 0``) the kept rows of ``D`` stay as a sparse matrix ``D_r``.

``S`` commutes with ``Phi(k)`` (both act per contact), so the scaled ``B_a``, ``B_b`` give
``S B(k) = S B_a + Phi(k) S B_b``, assembled per wave vector in a fixed CSR pattern (the union of
both ends; the phase changes only the values), and its conjugate transpose in the same
pattern read as CSC: the products with ``B(k)`` and ``B(k)^H`` are one sparse product each.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


class ContactSpace:
    """``S B_a``, ``S B_b`` on the energy-carrying contact rows, and ``S B(k)`` per wave vector.

    ``bs`` : a :class:`~grainmech.runtime.mechanics.dispersion.BlochSystem`.  Attributes:
    ``rows`` [r] the kept rows of the contact space (of ``3 nc``), ``contact`` [r] their contact,
    ``Ba``, ``Bb`` [r, nd] csr real (scaled by ``S`` when ``D`` is diagonal), ``D`` [r, r] csr or
    None (then ``K(k) = B(k)^H B(k)`` with these scaled rows), ``l`` [r, 2] mm the branch vector of
    each row's contact.
    """

    def __init__(self, bs):
        D = sp.csr_matrix(bs.system.D)
        n3 = D.shape[0]
        live = np.zeros(n3, dtype=bool)
        live[np.repeat(np.arange(n3), np.diff(D.indptr))[D.data != 0]] = True
        self.rows = np.flatnonzero(live)
        self.contact = self.rows // (3 if bs.dim == 2 else 6)   # rows of q per contact (stiffness.Q_PER_CONTACT)
        Dr = D[self.rows][:, self.rows].tocsr()
        d = Dr.diagonal()
        off = (Dr - sp.diags(d)).tocsr()
        off.eliminate_zeros()
        Ba = bs.B_a[self.rows].tocsr()
        Bb = bs.B_b[self.rows].tocsr()
        if off.nnz == 0 and np.all(d >= 0):
            s = sp.diags(np.sqrt(d))
            Ba, Bb = (s @ Ba).tocsr(), (s @ Bb).tocsr()
            self.D = None
        else:
            self.D = Dr
        self.Ba, self.Bb = Ba, Bb
        self.l = bs.l[self.contact]
        self.shape = Ba.shape
        self._A = None              # the pattern of S B(k), built by the first call of matrices()

    def _pattern(self) -> None:
        r, nd = self.shape
        Ba, Bb = self.Ba, self.Bb
        # the union pattern of both ends, and each end's coefficients in its order (0 where the end has no entry;
        # both ends in one entry for a contact of a grain with its own image): S B(k) = A + Phi(k) B in place
        ca, cb = Ba.tocoo(), Bb.tocoo()
        key = np.concatenate([ca.row.astype(np.int64) * nd + ca.col, cb.row.astype(np.int64) * nd + cb.col])
        uk, inv = np.unique(key, return_inverse=True)
        inv = inv.ravel()
        self._A = np.bincount(inv[: ca.nnz], ca.data, uk.size).astype(complex)
        self._B = np.bincount(inv[ca.nnz:], cb.data, uk.size)
        row, col = np.divmod(uk, nd)
        itype = np.int32 if max(nd, r, uk.size) < 2**31 else np.int64
        self._indices = col.astype(itype)
        self._indptr = np.searchsorted(row, np.arange(r + 1)).astype(itype)
        self._row_nnz = np.diff(self._indptr)

    def phase(self, k: np.ndarray) -> np.ndarray:
        """[r] ``exp(i k.l_c)`` of each kept row's contact."""
        return np.exp(1j * (self.l @ np.asarray(k, dtype=float)))

    def matrices(self, k: np.ndarray) -> tuple[sp.csr_matrix, sp.csc_matrix]:
        """``(S B(k), (S B(k))^H)`` [r, nd] csr and [nd, r] csc (a view of the conjugate), complex, for one
        wave vector ``k`` [2] (1/mm)."""
        if self._A is None:
            self._pattern()
        data = self._A + np.repeat(self.phase(k), self._row_nnz) * self._B
        Bk = sp.csr_matrix((data, self._indices, self._indptr), shape=self.shape)
        BkH = sp.csc_matrix((np.conj(data), self._indices, self._indptr), shape=self.shape[::-1])
        return Bk, BkH

    def apply_D(self, W: np.ndarray) -> np.ndarray:
        """``D_r W`` (``W`` itself when ``D`` was absorbed into the rows)."""
        return W if self.D is None else self.D @ W
