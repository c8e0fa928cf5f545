"""Branches followed by their modes, not by their sorted order.

Sorted frequencies swap branches wherever two of them cross: on assembly A along x1 the longitudinal
acoustic branch crosses the rotational one near ``k d = 1.8``, and a comparison of sorted branches
there measures the crossing, not a continuum.  A branch is instead continued from one wave vector to
the next by the overlap of its mode with the next modes::

    O_pq = |U_p(k_i)^H M U_q(k_{i+1})|^2        (``U^H M U = 1``, ``0 <= O_pq <= 1``),

assigned one to one with the largest total overlap (``scipy.optimize.linear_sum_assignment``).  The
Bloch phase of :mod:`grainmech.runtime.mechanics.dispersion` sits on the contacts' ``b`` ends, so a
mode's amplitudes are the envelope of the wave and vary continuously with ``k``: the overlap of a
branch with itself from one sampled ``k`` to the next is close to 1 where the sampling resolves it
(``min_overlap`` reports the smallest along each branch).

The acoustic branches are those with the largest weight in the uniform translation (the continuum's
plane wave, :func:`plane_wave_weight`) at the first sampled ``k > 0``; from there they are followed by
overlap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Tracked:
    """Branches in followed order.

    ``order`` [m, nb] int: the sorted index of each followed branch at each wave vector;
    ``min_overlap`` [nb]: the smallest overlap of each branch from one wave vector to the next (1 at most).
    """

    order: np.ndarray
    min_overlap: np.ndarray

    def take(self, values: np.ndarray) -> np.ndarray:
        """``values`` [m, nb, ...] (sorted per wave vector) in followed order."""
        v = np.asarray(values)
        idx = self.order.reshape(self.order.shape + (1,) * (v.ndim - 2))
        return np.take_along_axis(v, idx, axis=1)


def overlaps(U0: np.ndarray, U1: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """``O_pq = |U0_p^H M U1_q|^2`` [nb, nb] for modes [nd, nb] normalised by ``U^H M U = 1``."""
    return np.abs(U0.conj().T @ (np.asarray(mass)[:, None] * U1)) ** 2


def follow(modes: np.ndarray, mass: np.ndarray, start: int = 0) -> Tracked:
    """Follow every branch from wave vector ``start`` along the sampled line (both ways).

    ``modes`` [m, nd, nb] complex with ``U^H M U = 1`` (``Dispersion.modes``), ``mass`` [nd] the diagonal of M.
    At ``start`` the branches are in sorted order.
    """
    from scipy.optimize import linear_sum_assignment

    modes = np.asarray(modes)
    if modes.ndim != 3:
        raise ValueError(f"modes must be [m, n_dofs, n_branches], got shape {list(modes.shape)}")
    m, _, nb = modes.shape
    if not 0 <= start < m:
        raise ValueError(f"start must be a wave vector index in [0, {m}), got {start}")
    order = np.empty((m, nb), dtype=int)
    order[start] = np.arange(nb)
    worst = np.ones(nb)
    for step in (1, -1):
        i = start
        while 0 <= i + step < m:
            prev = modes[i][:, order[i]]
            O = overlaps(prev, modes[i + step], mass)
            rows, cols = linear_sum_assignment(-O)
            order[i + step] = cols[np.argsort(rows)]
            worst = np.minimum(worst, O[np.arange(nb), order[i + step]])
            i += step
    return Tracked(order=order, min_overlap=worst)


def plane_wave_weight(modes: np.ndarray, mass: np.ndarray, kind: np.ndarray, dim: int = 2) -> np.ndarray:
    """``|sum_g m_g U_g|^2 / sum_g m_g`` [..., nb]: the weight of each mode (``U^H M U = 1``) in the uniform
    translation, the plane wave of the continuum (1 for a rigid translation, 0 for an out-of-phase mode).

    ``modes`` [..., nd, nb]; ``mass``, ``kind`` [nd] as in :class:`~grainmech.runtime.mechanics.dispersion.BlochSystem`;
    ``dim`` the translations per grain (kinds ``0 .. dim-1``: 2 for disks, 3 for spheres).
    """
    modes = np.asarray(modes)
    mass = np.asarray(mass, dtype=float)
    total = 0.0
    for axis in range(dim):
        rows = np.flatnonzero(np.asarray(kind) == axis)
        total = total + np.abs(np.einsum("d,...dn->...n", mass[rows], modes[..., rows, :])) ** 2
    return total / mass[np.asarray(kind) == 0].sum()


def acoustic(modes: np.ndarray, mass: np.ndarray, kind: np.ndarray, k_mag: np.ndarray,
             n_acoustic: int = 2, dim: int = 2) -> tuple[int, np.ndarray]:
    """``(start, branches)``: the first sampled ``k > 0`` and the sorted indices there of the ``n_acoustic``
    branches with the largest :func:`plane_wave_weight`, ascending (``modes`` [m, nd, nb], ``k_mag`` [m])."""
    k_mag = np.asarray(k_mag, dtype=float)
    positive = np.flatnonzero(k_mag > 0)
    if positive.size == 0:
        raise ValueError("the line holds no wave vector with |k| > 0: no branch can be followed")
    start = int(positive[0])
    weight = plane_wave_weight(np.asarray(modes)[start], mass, kind, dim)
    picked = np.sort(np.argsort(-weight, kind="stable")[:n_acoustic])
    return start, picked


def model_pair(omega: np.ndarray, modes: np.ndarray, k_mag: np.ndarray, n_acoustic: int = 2) -> np.ndarray:
    """The acoustic pair [m, 2] of a continuum's branches ``omega`` [m, nb] (ascending per wave vector) with unit
    eigenvectors ``modes`` [m, nb, nb] whose first two rows are the displacement, along a line ``k_mag`` [m]: the
    two branches with the largest displacement share at the first ``|k| > 0``, followed by mode overlap (unit
    mass), ascending there; at ``k = 0`` the two lowest.  ``n_acoustic = 3``: the three acoustic branches of a
    sphere continuum [m, 3], whose first three rows are the displacement."""
    n = int(n_acoustic)
    omega = np.asarray(omega)
    k_mag = np.asarray(k_mag, dtype=float)
    positive = np.flatnonzero(k_mag > 0)
    if positive.size == 0:
        raise ValueError("the line holds no wave vector with |k| > 0: no branch can be followed")
    start = int(positive[0])
    share = np.sum(np.abs(np.asarray(modes)[start, :n, :]) ** 2, axis=0)
    picked = np.sort(np.argsort(-share, kind="stable")[:n])
    pair = follow(modes, np.ones(np.shape(modes)[1]), start).take(omega)[:, picked]
    zero = k_mag == 0
    pair[zero] = omega[zero][:, :n]
    return pair


def acoustic_branches(omega: np.ndarray, modes: np.ndarray, mass: np.ndarray, kind: np.ndarray,
                      k_mag: np.ndarray, n_acoustic: int = 2, dim: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``(omega_acoustic [m, n_acoustic], min_overlap [n_acoustic])``: the acoustic branches along a line,
    followed by their modes from the first ``k > 0``; at ``k = 0`` (if sampled) their frequencies are the
    lowest ones there (zero).  ``dim``: the translations per grain (3 for spheres, whose three acoustic
    branches are asked with ``n_acoustic = 3``)."""
    start, picked = acoustic(modes, mass, kind, k_mag, n_acoustic, dim)
    tracked = follow(modes, mass, start)
    followed = tracked.take(omega)[:, picked]
    zero = np.asarray(k_mag) == 0
    followed[zero] = np.asarray(omega)[zero][:, :n_acoustic]
    return followed, tracked.min_overlap[picked]
