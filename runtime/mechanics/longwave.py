"""Exact long-wave expansion of the acoustic branches: ``rho_bar omega^2 = c(n) k^2 + d(n) k^4 + O(k^6)``.

The Bloch matrix of :mod:`grainmech.runtime.mechanics.dispersion`, ``K(k) = B(k)^H D B(k)`` with
``B(k) = B_a + diag(exp(i k.l)) B_b``, is expanded along a direction ``n`` (``k = eps n``)::

    B(eps) = sum_p eps^p B_p,   B_0 = B,   B_p = (i^p / p!) diag((n.l)^p) B_b   (p >= 1),
    K(eps) = sum_p eps^p K_p,   K_p = sum_{a+b=p} B_a^H D B_b.

``K_0 = S`` (eq. 23) has the uniform translations ``E`` [nd, 2] as null space.  Writing a mode
as ``U = E a + Q y`` with ``Q`` the M-orthogonal complement of ``E`` and eliminating ``y``
(Schur complement, exact) gives the 2x2 problem ``H_eff(lambda, eps) a = lambda m a``
(``m`` = translational mass of the cell), with the reduced resolvent
``R_0 = Q (Q^H K_0 Q)^-1 Q^H``: the solution of ``K_0 x = r - M E (E^H r)/m`` with zero
mass-weighted mean translation, computed with the factorisation of the periodic
identification (``experiments.make_experiment(system, 'C_M', 'periodic')``: one grain pinned).
With ``W_p = K_p E``, ``X_1 = R_0 W_1``, ``X_2 = R_0 W_2``, ``Y = K_1 X_1``::

    H_2 = E^H K_2 E - X_1^H W_1
    H_3 = E^H K_3 E - X_1^H W_2 - W_2^H X_1 + X_1^H K_1 X_1
    H_4 = E^H K_4 E - X_1^H W_3 - W_3^H X_1 - W_2^H X_2 + X_1^H K_1 X_2 + X_2^H K_1 X_1
          + X_1^H K_2 X_1 - Y^H R_0 Y
    J   = X_1^H M X_1                                      (inertia of the fluctuation field)
    H_eff = eps^2 H_2 + eps^3 H_3 + eps^4 H_4 - lambda eps^2 J + O(eps^5).

So ``lambda = eps^2 h_i/m + eps^4 nu4_i``, ``h_i, a_i`` the eigenpairs of ``H_2``, and::

    nu4_i = [a_i^H (H_4 - (h_i/m) J) a_i + sum_{j != i} |a_j^H H_3 a_i|^2 / (h_i - h_j)] / m,
    c_i = h_i / V,   d_i = m nu4_i / V,   rho_bar = m / V.

``H_2 / V`` is the Christoffel matrix ``C_ijkl n_j n_l`` of the relaxed periodic gradient
stiffness (the periodic ``C^M`` where the contacts touch; overlapping contacts couple the
antisymmetric gradient through ``delta = omega (|l| - R_a - R_b) s``, which the report
quantifies).  Every ``K_p`` is a polynomial in ``n``: all right-hand sides are solved once
per monomial (4 for ``X_1``, 6 for ``X_2``, 6 for ``R_0 Y``: 16 solves with one real
factorisation, as two block solves, ``X_1`` with ``X_2`` and then ``R_0 Y``), and ``c(n)``, ``d(n)``
for any number of directions are small dense contractions.  No finite differences in ``k`` and no
fit.  Speed (the values are those of the plain formulas up to round-off): the products with ``K_p``
run in the contact space of :class:`.contact_space.ContactSpace` (rows of ``D`` without energy
dropped, ``sqrt(D)`` in the rows when ``D`` is diagonal), all monomials of a polynomial vector in
one sparse product, and each ``X^H Y`` as one product of the stacked columns.  Every vector of the
expansion is held in real arithmetic: ``B_p`` carries the phase ``i^p`` and ``R_0`` is real, so the
coefficient of every monomial of degree ``p`` in ``W_p``, ``X_1``, ``X_2``, ``Y``, ... is ``i^p`` times a
real vector (``K_p = i^p K'_p`` with ``K'_p = sum_{a+b=p} (-1)^a B'_a^T D B'_b`` real, ``B'_p = B_p / i^p``).
The real vectors are stored and the phases are put back only in the small matrices ``X^H Y``
(:func:`inner`): half the memory traffic of complex vectors, and no complex copy of the sparse
matrices in their products.

Spheres (3-D): the same expansion with ``E`` [nd, 3] (the three uniform translations), polynomials in
``n = (n1, n2, n3)`` (monomials keyed by their three exponents) and the 3x3 problem; ``R_0`` is the solve of
the 3-D periodic identification.  Where ``H_2`` has a repeated eigenvalue (the two transverse branches
along a cube axis or diagonal of a cubic crystal) the ``k^4`` term is the eigenvalue problem of the
effective matrix restricted to that eigenspace (degenerate perturbation theory, :func:`branch_parts`), so
``d`` does not depend on the arbitrary basis ``eigh`` returns there.

Units: ``c`` in GPa (kN/mm^2), ``d`` in GPa mm^2 = kN, ``rho_bar`` in kN s^2/mm^4 (x 1e15 for
kg/m^3); with ``k`` in 1/mm, ``omega^2 = (c k^2 + d k^4) / rho_bar`` is in (rad/s)^2.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics.contact_space import ContactSpace
from grainmech.runtime.mechanics.dispersion import BlochSystem, KG_PER_M3, RHO_DEFAULT, bloch_system

#: A polynomial in the direction n = (n1, n2): {(p, q): coefficient array} for n1^p n2^q (spheres: n = (n1, n2, n3),
#: keys (p, q, r) for n1^p n2^q n3^r).
Poly = dict
#: A polynomial vector of the expansion, {(p, q): real array v}: it stands for sum i^(p+q) n1^p n2^q v (the
#: phase of a coefficient is that of its degree, module docstring).
Phased = dict


def _add(out: Poly, key, value) -> None:
    out[key] = out[key] + value if key in out else value


def _kplus(a: tuple, b: tuple) -> tuple:
    """The key of the product of two monomials: their exponents added."""
    return tuple(x + y for x, y in zip(a, b))


def _B_weights(l: np.ndarray, p: int) -> Poly:
    """Real row weights of ``B'_p = B_p / i^p = (1/p!) diag((n.l)^p) B_b`` as a polynomial: {(q, p-q): [r]},
    ``l`` [r, 2] the branch vector of each contact-space row; spheres (``l`` [r, 3]) by the multinomial
    expansion of ``(n.l)^p``: {(q, s, p-q-s): (1/p!) p!/(q! s! (p-q-s)!) l1^q l2^s l3^(p-q-s)}."""
    c = 1.0 / math.factorial(p)
    if l.shape[1] == 2:
        l1, l2 = l[:, 0], l[:, 1]
        return {(q, p - q): c * math.comb(p, q) * l1**q * l2 ** (p - q) for q in range(p + 1)}
    l1, l2, l3 = l[:, 0], l[:, 1], l[:, 2]
    return {(q, s, p - q - s): c * math.comb(p, q) * math.comb(p - q, s) * l1**q * l2**s * l3 ** (p - q - s)
            for q in range(p + 1) for s in range(p - q + 1)}


class Expansion:
    """The operators ``K_p`` applied to polynomial vectors (through the row weights of ``B_p``), and ``R_0``.

    The contact space is that of :class:`.contact_space.ContactSpace`: the rows of ``D`` that carry
    energy, scaled by ``sqrt(D)`` when ``D`` is diagonal (then ``K_p = sum B_a^H B_b`` with no ``D``).
    Vectors are :data:`Phased` (real arrays, the phase ``i^degree`` implied).
    """

    def __init__(self, bs: BlochSystem, factor: ex.Factor, free: np.ndarray):
        self.bs = bs
        self.cs = cs = ContactSpace(bs)
        self.B = (cs.Ba + cs.Bb).tocsr()
        self.Bb = cs.Bb
        self.BbT = cs.Bb.T.tocsr()
        self.BT = self.B.T.tocsr()
        self.D = cs.D                    # None: absorbed into the rows of B
        self.factor = factor
        self._free_idx = np.flatnonzero(free)
        nd = bs.n_dofs
        self.dim = dim = bs.dim
        self.E = np.zeros((nd, dim))
        for i in range(dim):
            self.E[bs.kind == i, i] = 1.0
        self.m = float(bs.mass[bs.kind == 0].sum())
        # the projections of R_0 with E and M E on a [grain, DOF, column] view: every active grain has the
        # same DOFs in the same order, (u1, u2, w) or (u1, u2); spheres (u1, u2, u3, w1, w2, w3) or
        # (u1, u2, u3) (experiments.build_system)
        self._per = per = (3 if dim == 2 else 6) if bs.system.rotations else dim
        if not np.array_equal(bs.kind, np.tile(np.arange(per), nd // per)):  # pragma: no cover - invariant
            raise RuntimeError("long-wave expansion: the DOFs are not the same per grain")
        self._Mt = bs.mass.reshape(-1, per)[:, :dim]        # [ng, dim] translational masses
        self._w = w = {p: _B_weights(cs.l, p) for p in range(1, 5)}
        # the row weights of K'_p = sum_{a+b=p} (-1)^a B'_a^T D B'_b, gathered by the product each multiplies
        # (the weights of a row are those of its contact, so they commute with D, block diagonal per contact):
        #   b = p (a = 0):        B^T   D diag(w_p)     B_b X      -> to_B
        #   a = p (b = 0):        B_b^T diag((-1)^p w_p) D B X    -> to_Bb
        #   a, b >= 1:            B_b^T diag(c_p) D B_b X,  c_p = sum_{a=1}^{p-1} (-1)^a w_a w_{p-a}
        self._signed = {p: {k: (-1.0) ** p * v for k, v in w[p].items()} for p in w}
        self._cross: dict = {}
        for p in range(2, 5):
            c: Poly = {}
            for a in range(1, p):
                for ka, va in w[a].items():
                    for kb, vb in w[p - a].items():
                        _add(c, _kplus(ka, kb), (-1.0) ** a * va * vb)
            self._cross[p] = c
        self.n_solves = 0
        self._applied: dict = {}   # id(X) -> (X, D B X, D B_b X); X kept alive so its id stays unique

    def K(self, p: int, X: Phased) -> Phased:
        """``K_p X`` (phased: ``K'_p X = sum_{a+b=p} (-1)^a B'_a^T D B'_b X``): the products ``D B X``, ``D B_b X``
        once per X, the row weights of each term gathered (``__init__``), then one ``B^T`` and one ``B_b^T``
        product of all output monomials."""
        key = id(X)
        if key not in self._applied:
            BX, BbX = _apply(self.B, X), _apply(self.Bb, X)
            if self.D is not None:
                BX = {k: self.D @ v for k, v in BX.items()}
                BbX = {k: self.D @ v for k, v in BbX.items()}
            self._applied[key] = (X, BX, BbX)
        _, DBX, DBbX = self._applied[key]
        to_B: Phased = {}     # contact-space vectors to multiply by B^T
        to_Bb: Phased = {}    # ... by B_b^T
        for target, vectors, weights in ((to_B, DBbX, self._w[p]), (to_Bb, DBX, self._signed[p]),
                                         (to_Bb, DBbX, self._cross.get(p, {}))):
            for kx, v in vectors.items():
                for kw, w in weights.items():
                    _add(target, _kplus(kx, kw), w[:, None] * v)
        out: Phased = {}
        for part in (_apply(self.BT, to_B), _apply(self.BbT, to_Bb)):
            for k, v in part.items():
                _add(out, k, v)
        return out

    def R0(self, X: Poly) -> Poly:
        """``R_0 r``: project out ``M E``, solve the pinned ``K_0``, remove the mass-weighted mean translation.
        ``R_0`` is real, so it maps a phased polynomial to one (real in, real out); complex columns (the
        residuals of :mod:`.bloch_subspace`) are solved as their real and imaginary parts."""
        m = self.m
        keys = list(X)
        cols = [X[k] for k in keys]
        widths = [c.shape[1] for c in cols]
        r = np.concatenate(cols, axis=1)
        rv = r.reshape(-1, self._per, r.shape[1])[:, :self.dim]   # r -= M E (E^T r) / m in place on the translations
        rv -= self._Mt[:, :, None] * (rv.sum(axis=0) / m)[None]
        cplx = np.iscomplexobj(r)
        rr = np.concatenate([r.real, r.imag], axis=1) if cplx else r
        # skip the columns that vanish (a monomial whose coefficient is zero by the cell's symmetry)
        used = np.flatnonzero(np.any(rr != 0.0, axis=0))
        self.n_solves += used.size
        sol = np.zeros((self.bs.n_dofs, rr.shape[1]))
        f = self._free_idx
        if used.size == rr.shape[1]:
            sol[f] = self.factor.solve(rr[f])                    # one block solve of all columns
        elif used.size:
            sol[np.ix_(f, used)] = self.factor.solve(rr[np.ix_(f, used)])
        x = sol[:, : r.shape[1]] + 1j * sol[:, r.shape[1]:] if cplx else sol
        xv = x.reshape(-1, self._per, x.shape[1])[:, :self.dim]   # x -= E (E^T M x) / m: the mass-weighted mean translation
        xv -= (np.einsum("ga,gac->ac", self._Mt, xv) / m)[None]
        out, s = {}, 0
        for k, w in zip(keys, widths):
            out[k] = x[:, s:s + w]
            s += w
        return out


def _stack(X: Poly) -> tuple[list, np.ndarray, list]:
    """``(keys, [n, sum of widths], widths)``: the columns of every monomial side by side."""
    keys = list(X)
    return keys, np.concatenate([X[k] for k in keys], axis=1), [X[k].shape[1] for k in keys]


def _split(keys: list, A: np.ndarray, widths: list) -> Poly:
    """The inverse of :func:`_stack`: the columns of ``A`` [n, sum of widths] back into monomials."""
    out, s = {}, 0
    for k, w in zip(keys, widths):
        out[k] = A[:, s:s + w]
        s += w
    return out


def _apply(M, X: Poly) -> Poly:
    """``M X`` for every monomial of ``X`` in one sparse product (all columns at once)."""
    if not X:
        return {}
    keys, A, widths = _stack(X)
    return _split(keys, M @ A, widths)


def inner(X: Phased, Y: Phased) -> Poly:
    """``X^H Y`` of two phased polynomial vectors as a polynomial of complex [c_x, c_y] matrices: one
    product of the stacked real columns, then the phase ``conj(i^|k_x|) i^|k_y| = i^(|k_y| - |k_x|)``
    of each pair of monomials."""
    kx, A, wx = _stack(X)
    ky, B, wy = _stack(Y)
    G = A.T @ B
    out: Poly = {}
    sx = 0
    for k1, w1 in zip(kx, wx):
        sy = 0
        for k2, w2 in zip(ky, wy):
            phase = _I_POW[(sum(k2) - sum(k1)) % 4]
            _add(out, _kplus(k1, k2), phase * G[sx:sx + w1, sy:sy + w2])
            sy += w2
        sx += w1
    return out


#: i^0, i^1, i^2, i^3
_I_POW = (1.0 + 0j, 1j, -1.0 + 0j, -1j)


def total(*terms: tuple[float, Poly]) -> Poly:
    out: Poly = {}
    for c, P in terms:
        for k, v in P.items():
            _add(out, k, c * v)
    return out


def _herm(P: Poly) -> Poly:
    return {k: v.conj().T for k, v in P.items()}


def evaluate(P: Poly, n: np.ndarray) -> np.ndarray:
    """Evaluate a polynomial of [dim, dim] matrices at the directions ``n`` [m, dim]: [m, dim, dim]."""
    n = np.atleast_2d(np.asarray(n, dtype=float))
    dim = n.shape[1]
    out = 0
    for key, v in P.items():
        mono = n[:, 0] ** key[0] * n[:, 1] ** key[1]
        for j in range(2, dim):
            mono = mono * n[:, j] ** key[j]
        out = out + mono[:, None, None] * v[None]
    return np.broadcast_to(out, (n.shape[0], dim, dim)).copy() if np.isscalar(out) else out


@dataclass(frozen=True)
class LongWave:
    """Polynomial coefficients of the expansion (see the module docstring), for any direction.

    ``H2, H3, H4, J`` : {(p, q): [2, 2] complex} polynomials in ``n`` (degrees 2, 3, 4, 2); spheres
    {(p, q, r): [3, 3] complex};
    ``mass`` kN s^2/mm, ``volume`` mm^3; ``diagnostics`` sizes, solves, seconds.
    """

    H2: Poly
    H3: Poly
    H4: Poly
    J: Poly
    mass: float
    volume: float
    diagnostics: dict = field(default_factory=dict)

    @property
    def dim(self) -> int:
        """2 (disks: two acoustic branches) or 3 (spheres: three)."""
        return len(next(iter(self.H2)))

    @property
    def rho_bar(self) -> float:
        """Mean density of the load-bearing grains, kN s^2/mm^4 (x 1e15 for kg/m^3)."""
        return self.mass / self.volume

    def christoffel(self, n) -> np.ndarray:
        """``H_2(n)/V`` [m, dim, dim] GPa: the Christoffel matrix of the relaxed periodic stiffness."""
        return evaluate(self.H2, unit_directions(n, self.dim)).real / self.volume

    def coefficients(self, n) -> tuple[np.ndarray, np.ndarray]:
        """``(c, d)`` [m, dim] for the unit directions ``n`` [m, dim] (disks also angles [m] in radians):
        ``rho_bar omega^2 = c k^2 + d k^4``, c in GPa, d in GPa mm^2 = kN, branches by ascending ``c``."""
        c, parts = self.coefficient_parts(n)
        return c, parts["stiffness"] + parts["inertia"] + parts["coupling"]

    def coefficient_parts(self, n) -> tuple[np.ndarray, dict]:
        """``(c, parts)``: ``d`` split into ``stiffness`` (``a.H_4.a / V``, a static fourth-order
        stiffness), ``inertia`` (``-(c/rho_bar) a.J.a / V``, the fluctuation field's inertia) and
        ``coupling`` (second order in the ``k^3`` term ``H_3``), each [m, 2] kN."""
        n = unit_directions(n, self.dim)
        H2 = evaluate(self.H2, n)
        H3 = evaluate(self.H3, n)
        H4 = evaluate(self.H4, n)
        J = evaluate(self.J, n)
        h, a = np.linalg.eigh(0.5 * (H2 + np.conj(np.swapaxes(H2, -1, -2))))
        m = self.mass
        c = h / self.volume
        if self.dim == 3:
            return c, branch_parts(h, a, H3, H4, J, m, self.volume)
        parts = {p: np.empty_like(c) for p in ("stiffness", "inertia", "coupling")}
        for i in range(2):
            ai = a[:, :, i]
            aj = a[:, :, 1 - i]
            stiff = np.einsum("mk,mkl,ml->m", ai.conj(), H4, ai).real
            inert = -(h[:, i] / m) * np.einsum("mk,mkl,ml->m", ai.conj(), J, ai).real
            gap = h[:, i] - h[:, 1 - i]
            coupling = np.abs(np.einsum("mk,mkl,ml->m", aj.conj(), H3, ai)) ** 2
            split = (gap == 0.0) & (coupling != 0.0)
            if np.any(split):
                # a degenerate pair coupled at k^3 splits linearly in k: omega^2 has no k^4 term, and d would be inf
                j = int(np.argmax(split))
                from grainmech.errors import NonFiniteResultError

                raise NonFiniteResultError(
                    f"long-wave d along n = {n[j].tolist()}: the two acoustic branches are degenerate (c = "
                    f"{c[j, i]:.6g} GPa) and coupled at order k^3, so their omega^2 has no k^4 term (the branches "
                    "split linearly in k) and d does not exist there")
            with np.errstate(divide="ignore", invalid="ignore"):
                second = np.where(coupling == 0.0, 0.0, coupling / gap)
            parts["stiffness"][:, i] = stiff / self.volume
            parts["inertia"][:, i] = inert / self.volume
            parts["coupling"][:, i] = second / self.volume
        return c, parts

    def to_dict(self, angles_deg) -> dict:
        if self.dim != 2:
            raise ValueError("LongWave.to_dict takes angles, which are 2-D directions; for spheres use "
                             "to_dict_directions with vectors [m, 3]")
        t = np.deg2rad(np.atleast_1d(np.asarray(angles_deg, dtype=float)))
        # as direction vectors: two angles passed as an array [2] would read as one vector (see _unit)
        c, d = self.coefficients(np.stack([np.cos(t), np.sin(t)], axis=1))
        return {"units": {"c": "GPa", "d": "kN (GPa mm^2)", "rho_bar": "kg/m^3"},
                "angles_deg": np.asarray(angles_deg, dtype=float).tolist(), "c": c.tolist(), "d": d.tolist(),
                "rho_bar": self.rho_bar / KG_PER_M3, "diagnostics": self.diagnostics}


    def to_dict_directions(self, directions) -> dict:
        """The JSON of ``c``, ``d`` at the directions ``directions`` [m, dim] (unit or not; spheres' form)."""
        n = unit_directions(directions, self.dim)
        c, d = self.coefficients(n)
        return {"units": {"c": "GPa", "d": "kN (GPa mm^2)", "rho_bar": "kg/m^3"},
                "directions": n.tolist(), "c": c.tolist(), "d": d.tolist(),
                "rho_bar": self.rho_bar / KG_PER_M3, "diagnostics": self.diagnostics}


#: eigenvalues of ``H_2`` closer than this (relative to the largest) are one degenerate level (:func:`branch_parts`):
#: round-off of a cubic crystal's equal transverse pair is ~1e-15, and a pair split by more than 1e-9 is
#: resolved by the non-degenerate formula (whose coupling terms are then divided by that gap)
DEGENERATE_RTOL = 1e-9


def branch_parts(h, a, H3, H4, J, m, V) -> dict:
    """The parts of ``d`` [m, dim] (as :meth:`LongWave.coefficient_parts`) for any number of branches, from
    ``h`` [m, dim] the eigenvalues of ``H_2`` at each direction (ascending), ``a`` [m, dim, dim] their eigenvectors
    (columns), ``H3``, ``H4``, ``J`` [m, dim, dim] at the same directions, the mass ``m`` and the volume ``V``; with
    degenerate levels of ``H_2`` treated exactly: on the eigenspace ``P`` of a level ``h`` the ``k^4`` term
    is the Hermitian matrix ``W = P^H (H_4 - (h/m) J) P + sum_{j outside} P^H H_3 a_j a_j^H H_3 P / (h - h_j)``
    whose eigenvalues are the level's ``m nu4`` (``H_3`` inside a level would split it at order ``k^3``;
    it vanishes on centrosymmetric cells, and is not carried); each part is read on ``W``'s eigenvectors."""
    nm, dim = h.shape
    parts = {p: np.empty((nm, dim)) for p in ("stiffness", "inertia", "coupling")}
    for r in range(nm):
        hr, ar = h[r], a[r]
        scale = max(float(np.max(np.abs(hr))), 1e-300)
        i = 0
        while i < dim:
            j = i + 1
            while j < dim and hr[j] - hr[i] <= DEGENERATE_RTOL * scale:
                j += 1
            P = ar[:, i:j]
            hl = float(np.mean(hr[i:j]))
            out = [q for q in range(dim) if not i <= q < j]
            S = P.conj().T @ H4[r] @ P
            I_ = -(hl / m) * (P.conj().T @ J[r] @ P)
            C = np.zeros((j - i, j - i), dtype=complex)
            for q in out:
                v = P.conj().T @ H3[r] @ ar[:, q]
                C = C + np.outer(v, v.conj()) / (hl - hr[q])
            W = S + I_ + C
            _, b = np.linalg.eigh(0.5 * (W + W.conj().T))
            for name, X in (("stiffness", S), ("inertia", I_), ("coupling", C)):
                parts[name][r, i:j] = np.einsum("kb,kl,lb->b", b.conj(), X, b).real / V
            i = j
    return parts


def unit_directions(n, dim: int = 2) -> np.ndarray:
    """Unit directions [m, 2] from angles (a scalar or [m], radians) or vectors [m, 2]; an array [2] is one vector.
    ``dim = 3``: vectors [m, 3] (or one [3]) only, a 3-D direction has no single angle."""
    n = np.asarray(n, dtype=float)
    if dim == 3:
        n = np.atleast_2d(n)
        if n.ndim != 2 or n.shape[-1] != 3:
            raise ValueError(f"3-D directions must be vectors [m, 3], got shape {list(n.shape)}")
        norm = np.linalg.norm(n, axis=1)
        if np.any(~(norm > 0)) or not np.all(np.isfinite(norm)):
            raise ValueError("a zero (or non-finite) wave vector has no direction: the long-wave expansion needs a "
                             "direction n != 0")
        return n / norm[:, None]
    if n.ndim <= 1 and (n.ndim == 0 or n.shape[-1] != 2):
        t = np.atleast_1d(n)
        return np.stack([np.cos(t), np.sin(t)], axis=1)
    n = np.atleast_2d(n)
    if n.shape[-1] != 2:
        raise ValueError(f"directions must be angles [m] (radians) or vectors [m, 2], got shape {list(n.shape)}")
    norm = np.hypot(n[:, 0], n[:, 1])
    if np.any(~(norm > 0)) or not np.all(np.isfinite(norm)):
        raise ValueError("a zero (or non-finite) wave vector has no direction: the long-wave expansion needs a "
                         "direction n != 0")
    return n / norm[:, None]


def long_wave(assembly, *, k_n, k_s, k_ns=0.0, G=0.0, rho=RHO_DEFAULT, solver="auto",
              bloch: BlochSystem | None = None, G_t=None) -> LongWave:
    """The exact ``k^2`` and ``k^4`` coefficients of the acoustic branches of ``assembly`` (module docstring).

    Parameters as :func:`grainmech.runtime.mechanics.dispersion.dispersion`; ``solver`` as
    ``identify``.  Disks (two acoustic branches) and spheres (three).  Raises ValueError where the
    expansion does not apply (a uniform rotation in the null space of ``K(0)``: rotations kept but
    no contact has ``K_s``), and FloppyModeError where ``K(0)`` has another zero mode (the gear
    modes of a bipartite sphere crystal with ``G = G_t = 0``).
    """
    t0 = time.perf_counter()
    bs = bloch if bloch is not None else bloch_system(assembly, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, rho=rho, G_t=G_t)
    if bs.n_acoustic != bs.dim:
        raise ValueError("long-wave expansion: K(0) has a uniform-rotation null mode (rotations carry stiffness "
                         f"but no contact has K_s > 0); only the {('two', 'three')[bs.dim - 2]} translational acoustic "
                         "branches are expanded")
    system = bs.system
    exp = ex.make_experiment(system, "C_M", "periodic")
    free_dofs = system.dofs[~exp.prescribed]
    reused = bs.factor_cache(solver).cached(exp)
    factor = bs.factor_cache(solver).get(exp)      # shared with the other users of the Bloch system
    free = ~exp.prescribed
    t_factor = time.perf_counter() - t0
    x = Expansion(bs, factor, free)
    E = {(0,) * bs.dim: x.E}
    W1, W2, W3 = x.K(1, E), x.K(2, E), x.K(3, E)
    # X_1 and X_2 in one block solve (monomials of degrees 1 and 2: the keys do not collide)
    X12 = x.R0({**W1, **W2})
    X1 = {k: X12[k] for k in W1}
    X2 = {k: X12[k] for k in W2}
    Y = x.K(1, X1)
    Z = x.R0(Y)
    K1X1 = Y
    K1X2 = x.K(1, X2)
    K2X1 = x.K(2, X1)
    H2 = total((1, inner(E, W2)), (-1, inner(X1, W1)))
    H3 = total((1, inner(E, W3)), (-1, inner(X1, W2)), (-1, inner(W2, X1)), (1, inner(X1, K1X1)))
    X1hK1X2 = inner(X1, K1X2)
    H4 = total((1, inner(E, x.K(4, E))), (-1, inner(X1, W3)), (-1, inner(W3, X1)), (-1, inner(W2, X2)),
              (1, X1hK1X2), (1, _herm(X1hK1X2)), (1, inner(X1, K2X1)), (-1, inner(Y, Z)))
    MX1 = {k: bs.mass[:, None] * v for k, v in X1.items()}
    J = inner(X1, MX1)
    if factor.n != free_dofs.size:  # pragma: no cover - consistency of the experiment's partition
        raise RuntimeError("factor and free DOFs disagree")
    diag = {"n_grains": int(system.n_grains), "n_rattlers": int(system.rattlers.size), "n_dofs": bs.n_dofs,
            "n_contacts": int(system.contacts.n_contacts), "solver": factor.solver, "factor_seconds": float(factor.seconds),
            "factor_reused": bool(reused),
            "n_real_solves": int(x.n_solves), "setup_seconds": t_factor, "seconds": time.perf_counter() - t0,
            "rho_bar_kg_m3": bs.mean_density / KG_PER_M3}
    from grainmech.runtime.bounds import describe, finite_result

    finite_result("long_wave", {"H2": H2, "H3": H3, "H4": H4, "J": J}, describe(
        assembly=getattr(assembly, "name", None), k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, rho=bs.rho,
        **({} if G_t is None else {"G_t": G_t})))
    return LongWave(H2=H2, H3=H3, H4=H4, J=J, mass=x.m, volume=bs.volume, diagnostics=diag)
