"""The load parameters of the identification experiments (Section 3.2): the imposed contact deformation.

Per unit load parameter ``lambda``: the relative displacement ``delta`` and rotation ``theta``
of eqs. (3)-(5) for a branch vector ``l`` (:func:`imposed_delta`, spheres
:func:`imposed_delta_3d`), the orientation rule of the even ``psi.J``
(:func:`orientation_sign`), and their projection on the contact frame, ``T`` of ``q = B u + T
lambda`` (:func:`imposed_q`).  Split out of :mod:`grainmech.runtime.mechanics.experiments`, which
re-exports these names; the index orders are those of ``grainmech.derive.notation`` and
``notation_3d``.
"""

from __future__ import annotations

import numpy as np

from grainmech.derive import notation, notation_3d
from grainmech.runtime.mechanics.contacts import Contacts
from grainmech.runtime.mechanics.stiffness import tangent_frame

TENSORS = notation.TENSORS


# ---- load parameters -------------------------------------------------------------------------------

def imposed_delta(tensor: str, l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relative displacement ``delta`` [m, nL, 2] and rotation ``theta`` [m, nL] per unit load parameter.

    ``l`` [m, 2] branch vectors.  ``C_M``: ``delta = e.l`` for ``lambda = (e11,
    e22, 2 e12)``; ``C_m``: ``delta = gamma.l`` (eq. 4); ``A``: ``delta_i =
    psi_ijk J_jk``, ``J = l l/2`` (eq. 4), ``theta = (psi_21p - psi_12p) l_p`` (eq. 5).
    ``l`` [m, 3] (spheres): :func:`imposed_delta_3d`, ``theta`` [m, nL, 3].
    """
    l = np.asarray(l, dtype=float)
    if l.ndim == 2 and l.shape[1] == 3:
        return imposed_delta_3d(tensor, l)
    m = l.shape[0]
    if tensor == "C_M":
        grads = np.zeros((3, 2, 2))
        grads[0, 0, 0] = 1.0
        grads[1, 1, 1] = 1.0
        grads[2, 0, 1] = grads[2, 1, 0] = 0.5   # lambda_3 = 2 e12
        return np.einsum("Lij,mj->mLi", grads, l), np.zeros((m, 3))
    if tensor == "C_m":
        grads = np.zeros((4, 2, 2))
        for L, (i, j) in enumerate(((0, 0), (1, 1), (0, 1), (1, 0))):
            grads[L, i, j] = 1.0
        return np.einsum("Lij,mj->mLi", grads, l), np.zeros((m, 4))
    if tensor == "A":
        J = 0.5 * l[:, :, None] * l[:, None, :]               # [m, 2, 2]
        psi = np.eye(8).reshape(8, 2, 2, 2)                    # [L, i, j, k], order 111..222
        delta = np.einsum("Lijk,mjk->mLi", psi, J)
        theta = np.einsum("Lk,mk->mL", psi[:, 1, 0, :] - psi[:, 0, 1, :], l)
        return delta, theta
    raise ValueError(f"unknown tensor {tensor!r}; expected one of {', '.join(TENSORS)}")


def imposed_delta_3d(tensor: str, l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spheres: ``delta`` [m, nL, 3] and ``theta`` [m, nL, 3] per unit load parameter, ``l`` [m, 3].

    ``C_M``: ``delta = e.l``, ``lambda = (e11, e22, e33, 2 e23, 2 e13, 2 e12)``; ``C_m``:
    ``delta = gamma.l`` over the 9 pairs ``11, 22, 33, 23, 13, 12, 32, 31, 21``; ``A``:
    ``lambda = psi_ijk`` (order 111..333), ``delta_i = psi_ijk J_jk``, ``J = l l/2`` (eq. 4), and
    ``theta_i = e_ijk psi_kj,p l_p`` (eq. 5 in 3-D; its third component is the 2-D rule).
    """
    m = l.shape[0]
    if tensor == "C_M":
        grads = np.zeros((6, 3, 3))
        for L, (i, j) in enumerate(notation_3d.PAIRS_M):
            grads[L, i, j] = grads[L, j, i] = 1.0 if i == j else 0.5   # engineering shears 2 e_ij
        return np.einsum("Lij,mj->mLi", grads, l), np.zeros((m, 6, 3))
    if tensor == "C_m":
        grads = np.zeros((9, 3, 3))
        for L, (i, j) in enumerate(notation_3d.PAIRS_m):
            grads[L, i, j] = 1.0
        return np.einsum("Lij,mj->mLi", grads, l), np.zeros((m, 9, 3))
    if tensor == "A":
        # lambda_L = psi_abc for L = (a, b, c) in the order 111..333: a unit psi_abc gives delta_i =
        # delta_ia J_bc and theta_i = e_iba l_c (theta_i = e_ijk psi_kj,p l_p with k = a, j = b, p = c);
        # written by index arrays instead of an einsum over the 27 unit tensors (8x faster at 1e4 spheres)
        ta, tb, tc = np.array(notation_3d.TRIPLES).T
        J = 0.5 * l[:, :, None] * l[:, None, :]                # [m, 3, 3]
        delta = np.zeros((m, 27, 3))
        delta[:, np.arange(27), ta] = J[:, tb, tc]
        eps = np.zeros((3, 3, 3))
        eps[0, 1, 2] = eps[1, 2, 0] = eps[2, 0, 1] = 1.0
        eps[0, 2, 1] = eps[2, 1, 0] = eps[1, 0, 2] = -1.0
        theta = l[:, tc][:, :, None] * eps[:, tb, ta].T[None, :, :]
        return delta, theta
    raise ValueError(f"unknown tensor {tensor!r}; expected one of {', '.join(TENSORS)}")


ORIENTATIONS = ("upper", "right")


def orientation_sign(l: np.ndarray, orientation: str = "upper") -> np.ndarray:
    """[m] +1 where the branch ``l`` points into the chosen half plane, else -1.

    ``'upper'``: angle of ``l`` in [0, pi) (``l2 > 0``, or ``l2 = 0`` and
    ``l1 > 0``, within ``1e-9 |l|``); ``'right'``: angle in [-pi/2, pi/2).

    Spheres (``l`` [m, 3]), the half-space rule: ``'upper'``: ``l3 > 0``, or ``l3 = 0`` and
    ``l2 > 0``, or ``l3 = l2 = 0`` and ``l1 > 0`` (the 2-D rule on the plane ``l3 = 0``);
    ``'right'``: ``l1 > 0``, or ``l1 = 0`` and ``l2 < 0``, or ``l1 = l2 = 0`` and ``l3 > 0``
    (the 2-D rule, then the vertical); zero within ``1e-9 |l|``.
    """
    l = np.asarray(l, dtype=float)
    if l.ndim == 2 and l.shape[1] == 3:
        return _orientation_sign_3d(l, orientation)
    tol = 1e-9 * np.hypot(l[:, 0], l[:, 1])
    if orientation == "upper":
        p, q = l[:, 1], l[:, 0]
    elif orientation == "right":
        p, q = l[:, 0], -l[:, 1]
    else:
        raise ValueError(f"unknown orientation {orientation!r}; expected one of {', '.join(ORIENTATIONS)}")
    pos = (p > tol) | ((np.abs(p) <= tol) & (q > 0))
    return np.where(pos, 1.0, -1.0)


def _orientation_sign_3d(l: np.ndarray, orientation: str) -> np.ndarray:
    """The half-space rule of :func:`orientation_sign` for [m, 3] branches."""
    if orientation == "upper":
        comps = (l[:, 2], l[:, 1], l[:, 0])
    elif orientation == "right":
        comps = (l[:, 0], -l[:, 1], l[:, 2])
    else:
        raise ValueError(f"unknown orientation {orientation!r}; expected one of {', '.join(ORIENTATIONS)}")
    tol = 1e-9 * np.linalg.norm(l, axis=1)
    pos = np.zeros(l.shape[0], dtype=bool)
    undecided = np.ones(l.shape[0], dtype=bool)
    for p in comps:               # the first component that is not zero decides
        pos |= undecided & (p > tol)
        undecided &= np.abs(p) <= tol
    return np.where(pos, 1.0, -1.0)


def imposed_q(tensor: str, contacts: Contacts, orientation: str = "upper") -> np.ndarray:
    """``T`` [3 nc, nL]: the per-contact imposed ``q = (delta.n, delta.s, theta)`` per unit load parameter
    (spheres: [6 nc, nL], ``q`` of six rows).

    ``delta = e.l`` and ``gamma.l`` are odd in ``l``, so they do not depend on
    which end of a contact is ``a``.  ``psi.J`` is even in ``l``: the relative
    displacement it prescribes depends on the grain the Taylor expansion
    (eqs. 2-3) starts from.  For ``A`` it is therefore imposed from the end
    that makes ``l`` point into the ``orientation`` half plane (see
    :func:`orientation_sign`): a geometric choice, independent of the grain
    numbering and of repeating the cell.  It matters only in the ``periodic``
    mode (the ``affine`` energy is even in each ``delta``); :func:`identify`
    reports the change under the other choice.
    """
    delta, theta = imposed_delta(tensor, contacts.l)
    if tensor == "A":
        delta = delta * orientation_sign(contacts.l, orientation)[:, None, None]
    if contacts.dim == 3:
        # q_c = (delta.n, delta.t1, delta.t2, theta.n, theta.t1, theta.t2), the frame of the kinematic matrix
        n = contacts.normal
        frame = (n,) + tangent_frame(n)
        T = np.empty((6 * contacts.n_contacts, delta.shape[1]))
        for r, e in enumerate(frame):
            T[r::6] = np.einsum("mLi,mi->mL", delta, e)
            T[3 + r::6] = np.einsum("mLi,mi->mL", theta, e)
        return T
    n, s = contacts.normal, contacts.tangent
    T = np.empty((3 * contacts.n_contacts, delta.shape[1]))
    T[0::3] = np.einsum("mLi,mi->mL", delta, n)
    T[1::3] = np.einsum("mLi,mi->mL", delta, s)
    T[2::3] = theta
    return T
