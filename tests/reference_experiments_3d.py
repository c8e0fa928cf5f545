"""An independent implementation of the identification experiments on sphere assemblies, for the tests.

The 3-D counterpart of ``tests/reference_experiments.py``: written from the equations and from
docs/conventions.md ("Three dimensions", "3-D discrete model"), it shares no code with
``grainmech.runtime.mechanics`` (it imports nothing from grainmech, only numpy):

* contacts by brute force over every pair and the 3 x 3 x 3 periodic images, ``|l| <= (R_a +
  R_b)(1 + 1e-9)``, ``l = x_b + shift - x_a``, a sphere touching its own image kept for one of each
  pair of opposite shifts; rattlers (fewer than 3 contacts) removed iteratively;
* the kinematics of the conventions, contact by contact, written without a tangent frame:
  ``delta = (u_b - u_a) - (R_a w_a + R_b w_b) x n`` (the cross product written out with the
  permutation symbol), ``theta = w_b - w_a``, energy ``1/2 K_n (delta.n)^2 + 1/2 K_s |P delta|^2 +
  1/2 G_t (theta.n)^2 + 1/2 G |P theta|^2`` with the tangent projector ``P = I - n n`` (the code
  uses a frame ``(n, t1, t2)`` and ``D_c = diag(K_n, K_s, K_s, G_t, G, G)``: the same energy);
* the imposed deformations of eqs. (3)-(5) index by index: ``delta^M = e.l`` with the strain vector
  ``(e11, e22, e33, 2 e23, 2 e13, 2 e12)``; ``delta^m = gamma.l`` over ``(11, 22, 33, 23, 13, 12, 32,
  31, 21)``; ``delta^g_i = psi_ijk J_jk``, ``J = l l / 2`` (eq. 4) and ``theta_i = e_ijk phi_k,jp l_p``
  with ``phi_k,jp = psi_kj,p`` (eq. 5), over ``111, 112, ..., 333`` (row-major);
* the boundary modes ``affine`` (nothing relaxes) and ``periodic`` (every DOF of the load-bearing
  spheres relaxes); for the periodic A, ``psi.J`` (even in ``l``) imposed from the end that makes
  the branch point into the upper half space: ``l3 > 0``, or ``l3 = 0`` and ``l2 > 0``, or ``l3 = l2
  = 0`` and ``l1 > 0`` (zero within 1e-9 |l|);
* the relaxation as dense least squares: the energy is the squared norm of the weighted residual
  ``r`` (8 rows per contact: ``sqrt(K_n) n.delta``, ``sqrt(K_s) P delta``, ``sqrt(G_t) n.theta``,
  ``sqrt(G) P theta``; ``P`` is a projector, so ``|sqrt(K_s) P delta|^2 = K_s |P delta|^2``),
  minimised over the free DOFs by ``numpy.linalg.lstsq`` (SVD, minimum norm on the rigid and
  floppy null space); with the relaxed residuals ``r_I`` of the unit loads, ``M_IJ = r_I.r_J / V``.

Dense and loop-based: meant for a few hundred spheres at most.
"""

from __future__ import annotations

import itertools

import numpy as np

#: index orders of the matrix forms (docs/conventions.md, "Matrix forms in 3-D")
C_M_ORDER = ("11", "22", "33", "23", "13", "12")
C_m_ORDER = ("11", "22", "33", "23", "13", "12", "32", "31", "21")
A_ORDER = tuple("".join(t) for t in itertools.product("123", repeat=3))     # 111, 112, ..., 333


#: the nonzero entries of the permutation symbol e_ijk (indices 0, 1, 2): +1 on the even permutations of
#: (0, 1, 2), -1 on the odd ones
EPS = {(0, 1, 2): 1.0, (1, 2, 0): 1.0, (2, 0, 1): 1.0, (0, 2, 1): -1.0, (2, 1, 0): -1.0, (1, 0, 2): -1.0}


def levi_civita(i, j, k):
    """e_ijk: :data:`EPS`, 0 where two indices are equal."""
    return EPS.get((i, j, k), 0.0)


def cross(a, b):
    """``(a x b)_i = e_ijk a_j b_k``."""
    return np.array([sum(levi_civita(i, j, k) * a[j] * b[k] for j in range(3) for k in range(3))
                     for i in range(3)])


def _idx(code):
    return tuple(int(ch) - 1 for ch in code)


def matrix_form(full, tensor):
    """The matrix of a full-index tensor in the conventions' orders: C^M 6x6 of the minor-symmetric
    projection, C^m 9x9, A 27x27 (rows ``ijk``, columns ``lmn``)."""
    if tensor == "C_M":
        sym = (full + full.transpose(1, 0, 2, 3) + full.transpose(0, 1, 3, 2) + full.transpose(1, 0, 3, 2)) / 4
        return np.array([[sym[_idx(p) + _idx(q)] for q in C_M_ORDER] for p in C_M_ORDER])
    order = C_m_ORDER if tensor == "C_m" else A_ORDER
    return np.array([[full[_idx(p) + _idx(q)] for q in order] for p in order])


def brute_force_contacts(centres, radii, cell, rel_tol=1e-9):
    """``(a, b, l)``: every touching pair once, ``l = x_b + shift - x_a``.  A sphere touching its own
    image is kept for the shifts whose first nonzero offset is positive (one of each opposite pair)."""
    x = np.asarray(centres, dtype=float)
    r = np.asarray(radii, dtype=float)
    cell = np.asarray(cell, dtype=float)
    out = []
    for a in range(len(r)):
        for off in itertools.product((-1, 0, 1), repeat=3):
            shift = cell @ np.array(off, dtype=float)           # columns of the cell are the lattice vectors
            first = next((o for o in off if o != 0), 0)
            partners = range(a, len(r)) if first > 0 else range(a + 1, len(r))
            for b in partners:
                l = x[b] + shift - x[a]
                if np.sqrt(l @ l) <= (r[a] + r[b]) * (1 + rel_tol):
                    out.append((a, b, l))
    return out


def load_bearing(contacts, n_grains, min_contacts=3):
    """Contacts left after removing rattlers (fewer than ``min_contacts``) one pass after the other."""
    alive = np.ones(n_grains, dtype=bool)
    while True:
        live = [c for c in contacts if alive[c[0]] and alive[c[1]]]
        z = np.zeros(n_grains, dtype=int)
        for a, b, _ in live:
            z[a] += 1
            z[b] += 1
        drop = alive & (z < min_contacts)
        if not drop.any():
            return live, alive
        alive &= ~drop


def unit_gradients(tensor):
    """The load parameters of ``tensor`` as per-unit gradients: C_M the symmetric strain ``e`` [3, 3] of
    ``lambda = (e11, e22, e33, 2 e23, 2 e13, 2 e12)``; C_m ``gamma`` [3, 3]; A ``psi_ijk`` [3, 3, 3]."""
    out = []
    if tensor == "C_M":
        for code in C_M_ORDER:
            e = np.zeros((3, 3))
            i, j = _idx(code)
            e[i, j] = e[j, i] = 1.0 if i == j else 0.5          # lambda = 2 e_ij = e_ij + e_ji
            out.append(e)
    elif tensor == "C_m":
        for code in C_m_ORDER:
            g = np.zeros((3, 3))
            g[_idx(code)] = 1.0
            out.append(g)
    else:
        for code in A_ORDER:
            p = np.zeros((3, 3, 3))
            p[_idx(code)] = 1.0
            out.append(p)
    return out


def imposed(tensor, grad, l, eq5_sign=1.0):
    """Relative displacement and rotation a unit gradient imposes on the branch ``l``: eqs. (3)-(5)."""
    if tensor in ("C_M", "C_m"):
        return np.array([sum(grad[i, j] * l[j] for j in range(3)) for i in range(3)]), np.zeros(3)
    J = np.outer(l, l) / 2.0                                                                # eq. (4)
    delta = np.array([np.sum(grad[i] * J) for i in range(3)])                              # psi_ijk J_jk
    theta = np.zeros(3)
    for (i, j, k), e in EPS.items():                            # eq. (5): theta_i = e_ijk psi_kj,p l_p
        theta[i] += e * (grad[k, j, :] @ l)
    return delta, eq5_sign * theta


def points_up(l):
    """The half-space rule of the periodic A: the first of ``l3, l2, l1`` that is not zero (within
    1e-9 |l|) is positive."""
    tol = 1e-9 * np.sqrt(l @ l)
    for p in (l[2], l[1], l[0]):
        if abs(p) > tol:
            return p > 0
    return False


def relaxed_M(asm, tensor, bc, k_n, k_s, G=0.0, G_t=None, eq5_sign=1.0, rotation_sign=1.0):
    """The matrix ``M`` of ``tensor`` in boundary mode ``bc`` ('affine' or 'periodic'), ``W = 1/2
    lambda.M.lambda`` per unit volume.

    ``asm`` needs ``centres`` [n, 3], ``radii`` [n] and ``cell`` [3, 3] (columns the lattice vectors);
    ``V = |det cell|``.  Uniform constants ``k_n, k_s, G, G_t`` (``G_t`` defaults to ``G``).
    ``eq5_sign = -1`` flips the sign of eq. (5), ``rotation_sign = -1`` the sign of the rotation term of
    ``delta`` (``+ (R_a w_a + R_b w_b) x n``): only to show that a test can see them.
    """
    if bc not in ("affine", "periodic"):
        raise ValueError(f"reference: bc must be 'affine' or 'periodic', got {bc!r}")
    G_t = G if G_t is None else G_t
    x, R, cell = np.asarray(asm.centres, float), np.asarray(asm.radii, float), np.asarray(asm.cell, float)
    ng = len(R)
    V = abs(np.linalg.det(cell))
    contacts, alive = load_bearing(brute_force_contacts(x, R, cell), ng)
    grads = unit_gradients(tensor)
    nL = len(grads)
    I3 = np.eye(3)
    rows_u = []                                      # residual rows as functions of the 6 ng DOFs
    rows_t = []                                      # the same rows evaluated on the imposed deformation
    for a, b, l in contacts:
        n = l / np.sqrt(l @ l)
        P = I3 - np.outer(n, n)
        # d(delta)/d(DOFs) [3, 6 ng] and d(theta)/d(DOFs) [3, 6 ng]: columns 6g..6g+2 = u_g, 6g+3..6g+5 = w_g
        dd = np.zeros((3, 6 * ng))
        dt = np.zeros((3, 6 * ng))
        dd[:, 6 * b:6 * b + 3] += I3
        dd[:, 6 * a:6 * a + 3] -= I3
        for k in range(3):                           # -(R w) x n for a unit w_k: -R (e_k x n)
            ek_x_n = cross(I3[k], n)
            dd[:, 6 * a + 3 + k] -= rotation_sign * R[a] * ek_x_n
            dd[:, 6 * b + 3 + k] -= rotation_sign * R[b] * ek_x_n
        dt[:, 6 * b + 3:6 * b + 6] += I3
        dt[:, 6 * a + 3:6 * a + 6] -= I3
        rows_u.append(np.vstack([np.sqrt(k_n) * n @ dd, np.sqrt(k_s) * P @ dd,
                                 np.sqrt(G_t) * n @ dt, np.sqrt(G) * P @ dt]))
        sign = -1.0 if (tensor == "A" and bc == "periodic" and not points_up(l)) else 1.0
        T = np.zeros((8, nL))
        for L, grad in enumerate(grads):
            delta, theta = imposed(tensor, grad, l, eq5_sign)
            delta = sign * delta                      # psi.J from the end where l points up
            T[:, L] = np.concatenate([[np.sqrt(k_n) * n @ delta], np.sqrt(k_s) * P @ delta,
                                      [np.sqrt(G_t) * n @ theta], np.sqrt(G) * P @ theta])
        rows_t.append(T)
    Bw = np.vstack(rows_u)
    rhs = np.vstack(rows_t)
    free = np.repeat(alive, 6) if bc == "periodic" else np.zeros(6 * ng, dtype=bool)
    Af = Bw[:, free]
    if Af.shape[1]:
        u, *_ = np.linalg.lstsq(Af, -rhs, rcond=None)
        resid = Af @ u + rhs
    else:
        resid = rhs
    return resid.T @ resid / V
