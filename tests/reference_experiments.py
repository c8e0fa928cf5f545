"""An independent implementation of the identification experiments of Section 3.2, for the tests.

It is written from the equations and from docs/conventions.md, and shares no code with
``grainmech.runtime.mechanics`` (it imports nothing from grainmech, only numpy):

* contacts by brute force over every pair and the 3 x 3 periodic images, ``|l| <= (R_a + R_b)(1 +
  1e-9)`` ("The discrete model"); rattlers (fewer than 2 contacts) removed iteratively;
* the kinematics of the conventions, contact by contact: ``delta = (u_b - u_a) - (R_a w_a + R_b w_b)
  s``, ``theta = w_b - w_a``, ``s = (-n2, n1)`` (eq. 28), energy ``1/2 delta.K.delta + 1/2 G
  theta^2`` with ``K = k_n n n + k_s s s + k_ns (n s + s n)`` (eqs. 19, 34);
* the imposed deformations of eqs. (3)-(5), index by index: ``delta^M = e.l`` with the strain
  vector ``(e11, e22, 2 e12)``; ``delta^m = gamma.l`` over ``(11, 22, 12, 21)``; ``delta^g_i =
  psi_ij,k J_jk``, ``J = l l / 2`` (eq. 4) and ``theta = e_3jk phi_k,jp l_p`` (eq. 5, with
  ``phi_k,jp = psi_kj,p`` and the permutation symbol written out: ``e_312 = 1``, ``e_321 = -1``),
  over ``111, 112, ..., 222`` (eq. 37);
* the boundary modes of the conventions: ``affine`` (nothing relaxes), ``periodic`` (every DOF
  relaxes), ``paper`` (eqs. 25-27: boundary grains = grains with a contact crossing the cell edge
  unless the assembly carries its own set; immediate neighbours = the other grains touching them;
  C^M: both follow the affine field; C^m and A: boundary fixed, neighbours moved by ``gamma.l0``
  / ``psi.J0`` with ``l0`` from the adjacent boundary grain with the shortest branch, ties by the
  smallest angle in [0, 2 pi), unless the assembly carries its anchors);
* for the periodic A, ``psi.J`` (even in ``l``) imposed from the end that makes the branch point
  into the upper half plane (docs/experiments.md), i.e. ``u_b - u_a = +psi.J`` when ``l = x_b -
  x_a`` points up, ``-psi.J`` when it points down;
* the relaxation by a different algorithm than the code's Schur complement: the energy is the
  squared norm of the weighted residual ``r = D^1/2 q`` (``D^1/2`` from an eigendecomposition of
  each contact's 3 x 3 ``D_c``), minimised over the free DOFs by dense ``numpy.linalg.lstsq`` (SVD); with
  the relaxed residuals ``r_I`` of the unit loads, ``W(lambda) = 1/(2V) |sum_I lambda_I r_I|^2 =
  1/2 lambda.M.lambda`` gives ``M_IJ = r_I.r_J / V``.

Dense and loop-based: meant for a few hundred grains at most.
"""

from __future__ import annotations

import numpy as np

#: index orders of the matrix forms (docs/conventions.md, "Tensors and their matrix forms")
C_M_ORDER = ("11", "22", "12")
C_m_ORDER = ("11", "22", "12", "21")
A_ORDER = ("111", "112", "121", "122", "211", "212", "221", "222")
E3 = {(0, 1): 1.0, (1, 0): -1.0}            # e_3jk: e_312 = +1, e_321 = -1, zero otherwise


def _idx(code):
    return tuple(int(ch) - 1 for ch in code)


def matrix_form(full, tensor):
    """The matrix of a full-index tensor in the conventions' orders: C^M 3x3 of the minor-symmetric
    projection ``(C_ijkl + C_jikl + C_ijlk + C_jilk)/4`` (so ``C^M_33 = (C_1212 + C_1221)/2`` for a
    tensor with ``C_1212 = C_2121``), C^m 4x4, A 8x8 (rows ``ijk``, columns ``lmn``)."""
    if tensor == "C_M":
        sym = (full + full.transpose(1, 0, 2, 3) + full.transpose(0, 1, 3, 2) + full.transpose(1, 0, 3, 2)) / 4
        return np.array([[sym[_idx(p) + _idx(q)] for q in C_M_ORDER] for p in C_M_ORDER])
    order = C_m_ORDER if tensor == "C_m" else A_ORDER
    return np.array([[full[_idx(p) + _idx(q)] for q in order] for p in order])


def brute_force_contacts(centres, radii, cell, rel_tol=1e-9):
    """``(a, b, l, crossing)``: every touching pair once, ``l = x_b + shift - x_a``; ``crossing`` when
    the partner is a periodic image.  A grain touching its own image is kept for one of each pair
    of opposite shifts."""
    x = np.asarray(centres, dtype=float)
    r = np.asarray(radii, dtype=float)
    cell = np.asarray(cell, dtype=float)
    offsets = [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)]
    out = []
    for a in range(len(r)):
        for i, j in offsets:                    # every partner b >= a at once, image by image
            shift = i * cell[:, 0] + j * cell[:, 1]
            b = np.arange(a, len(r)) if (i, j) > (0, 0) else np.arange(a + 1, len(r))  # self-images: half
            l = x[b] + shift - x[a]
            touch = np.hypot(l[:, 0], l[:, 1]) <= (r[a] + r[b]) * (1 + rel_tol)
            out += [(a, int(bb), ll, (i, j) != (0, 0)) for bb, ll in zip(b[touch], l[touch])]
    return out


def load_bearing(contacts, n_grains):
    """Contacts left after removing rattlers (fewer than 2 contacts) one pass after the other."""
    alive = np.ones(n_grains, dtype=bool)
    while True:
        live = [c for c in contacts if alive[c[0]] and alive[c[1]]]
        z = np.zeros(n_grains, dtype=int)
        for a, b, _, _ in live:
            z[a] += 1
            z[b] += 1
        drop = alive & (z < 2)
        if not drop.any():
            return live, alive
        alive &= ~drop


def unit_gradients(tensor):
    """The load parameters of ``tensor`` as a list of per-unit gradients.

    C_M: the symmetric strain ``e`` [2, 2] of ``lambda = (e11, e22, 2 e12)``; C_m: ``gamma`` [2, 2];
    A: ``psi_ijk`` [2, 2, 2]."""
    out = []
    if tensor == "C_M":
        for code in C_M_ORDER:
            e = np.zeros((2, 2))
            i, j = _idx(code)
            e[i, j] = e[j, i] = 1.0 if i == j else 0.5    # lambda_3 = 2 e12 = e12 + e21
            out.append(e)
    elif tensor == "C_m":
        for code in C_m_ORDER:
            g = np.zeros((2, 2))
            g[_idx(code)] = 1.0
            out.append(g)
    else:
        for code in A_ORDER:
            p = np.zeros((2, 2, 2))
            p[_idx(code)] = 1.0
            out.append(p)
    return out


def imposed(tensor, grad, l):
    """Relative displacement and rotation a unit gradient imposes on the branch ``l``: eqs. (4)-(5)."""
    if tensor in ("C_M", "C_m"):
        return np.array([sum(grad[i, j] * l[j] for j in range(2)) for i in range(2)]), 0.0
    J = np.outer(l, l) / 2.0                                                           # eq. (4)
    delta = np.array([sum(grad[i, j, k] * J[j, k] for j in range(2) for k in range(2)) for i in range(2)])
    theta = sum(E3[j, k] * grad[k, j, p] * l[p] for (j, k) in E3 for p in range(2))   # eq. (5)
    return delta, theta


def points_into(l, half_plane="upper"):
    """``'upper'``: angle of ``l`` in [0, pi) (``l2 > 0``, or ``l2 = 0`` and ``l1 > 0``, within
    1e-9 |l|); ``'right'`` (the other rule of docs/experiments.md): angle in [-pi/2, pi/2)."""
    tol = 1e-9 * np.hypot(*l)
    p, q = (l[1], l[0]) if half_plane == "upper" else (l[0], -l[1])
    return p > tol or (abs(p) <= tol and q > 0)


def paper_sets(contacts, alive, boundary=None):
    """Boundary grains and their immediate neighbours (load-bearing grains only)."""
    ng = alive.shape[0]
    if boundary is None:
        bnd = np.zeros(ng, dtype=bool)
        for a, b, _, crossing in contacts:
            if crossing:
                bnd[a] = bnd[b] = True
    else:
        bnd = np.asarray(boundary, dtype=bool).copy()
    bnd &= alive
    nbr = np.zeros(ng, dtype=bool)
    for a, b, _, _ in contacts:
        if bnd[a]:
            nbr[b] = True
        if bnd[b]:
            nbr[a] = True
    return bnd, nbr & ~bnd & alive


def shortest_anchor(contacts, bnd, nbr):
    """``l0`` [ng, 2] (NaN off the neighbours): the branch from the adjacent boundary grain with the
    shortest length (equal within 1e-9 relative: the smallest angle in [0, 2 pi))."""
    cands = {}
    for a, b, l, _ in contacts:
        for g, other, l0 in ((b, a, l), (a, b, -l)):           # l0 = x_neighbour - x_boundary
            if nbr[g] and bnd[other]:
                angle = np.arctan2(l0[1], l0[0]) % (2 * np.pi)
                cands.setdefault(g, []).append((np.hypot(*l0), 0.0 if angle >= 2 * np.pi - 1e-12 else angle, l0))
    out = np.full((nbr.shape[0], 2), np.nan)
    for g, cs in cands.items():
        shortest = min(c[0] for c in cs)
        out[g] = min((c for c in cs if c[0] <= shortest * (1 + 1e-9)), key=lambda c: c[1])[2]
    return out


def relaxed_M(asm, tensor, bc, k_n, k_s, k_ns=0.0, G=0.0, half_plane="upper", eq5_sign=1.0):
    """The matrix ``M`` of ``tensor`` in boundary mode ``bc`` (W = 1/2 lambda.M.lambda per unit volume).

    ``asm`` needs ``centres, radii, cell`` and may carry ``boundary`` and ``anchor_branch`` (used in
    the paper mode); the cell volume is its area times 1 mm.  Uniform constants ``k_n, k_s, k_ns, G``.
    ``half_plane``: the orientation rule of the periodic A; ``eq5_sign = -1`` flips the sign of eq. (5)
    (only to show that a test can see it).
    """
    x, R, cell = np.asarray(asm.centres, float), np.asarray(asm.radii, float), np.asarray(asm.cell, float)
    ng = len(R)
    V = abs(np.linalg.det(cell))
    contacts, alive = load_bearing(brute_force_contacts(x, R, cell), ng)
    grads = unit_gradients(tensor)
    nL = len(grads)
    # contact by contact: residual rows r = D_c^1/2 q_c, q_c = (delta.n, delta.s, theta) linear in the DOFs
    Dc = np.array([[k_n, k_ns, 0.0], [k_ns, k_s, 0.0], [0.0, 0.0, G]])
    w, v = np.linalg.eigh(Dc)
    sqrtD = v @ np.diag(np.sqrt(np.clip(w, 0.0, None))) @ v.T
    Bu = np.zeros((3 * len(contacts), 3 * ng))       # q from the grain DOFs (u1, u2, w)
    Tq = np.zeros((3 * len(contacts), nL))           # q imposed per unit load on every contact
    for c, (a, b, l, _) in enumerate(contacts):
        n = l / np.hypot(*l)
        s = np.array([-n[1], n[0]])
        for vec, row in ((n, 3 * c), (s, 3 * c + 1)):
            Bu[row, 3 * b:3 * b + 2] += vec             # delta = u_b - u_a - (R_a w_a + R_b w_b) s
            Bu[row, 3 * a:3 * a + 2] -= vec
        Bu[3 * c + 1, 3 * a + 2] -= R[a]
        Bu[3 * c + 1, 3 * b + 2] -= R[b]
        Bu[3 * c + 2, 3 * b + 2] += 1.0                 # theta = w_b - w_a
        Bu[3 * c + 2, 3 * a + 2] -= 1.0
        if bc == "paper" and tensor != "C_M":
            continue                                    # eqs. (26)-(27): the load comes from the neighbours
        for L, grad in enumerate(grads):
            delta, theta = imposed(tensor, grad, l)
            theta = eq5_sign * theta
            if tensor == "A" and bc == "periodic" and not points_into(l, half_plane):
                delta = -delta                          # psi.J from the end where l points up
            Tq[3 * c:3 * c + 3, L] = (delta @ n, delta @ s, theta)
    W = np.kron(np.eye(len(contacts)), sqrtD)
    dof_value = np.zeros((3 * ng, nL))                  # prescribed DOF values per unit load
    if bc == "affine":
        free = np.zeros(3 * ng, dtype=bool)
    elif bc == "periodic":
        free = np.repeat(alive, 3)
    else:
        bnd, nbr = paper_sets(contacts, alive, getattr(asm, "boundary", None))
        free = np.repeat(alive & ~bnd & ~nbr, 3)
        if tensor != "C_M":
            l0 = np.full((ng, 2), np.nan)
            if getattr(asm, "anchor_branch", None) is not None:
                l0 = np.asarray(asm.anchor_branch, float).copy()
            missing = nbr & np.isnan(l0).any(axis=1)
            l0[missing] = shortest_anchor(contacts, bnd, nbr)[missing]
            for g in np.flatnonzero(nbr):
                for L, grad in enumerate(grads):
                    dof_value[3 * g:3 * g + 2, L] = imposed(tensor, grad, l0[g])[0]     # eq. (3)
    rhs = W @ (Bu @ dof_value + Tq)
    Af = W @ Bu[:, free]
    if Af.shape[1]:
        u, *_ = np.linalg.lstsq(Af, -rhs, rcond=None)     # SVD: minimum norm on the rigid-body null space
        resid = Af @ u + rhs
    else:
        resid = rhs
    return resid.T @ resid / V
