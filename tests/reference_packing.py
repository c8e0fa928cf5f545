"""Independent references for the packer's tests (numpy only, nothing from grainmech).

* :func:`random_state`: ``n`` grains of Section 4.2's radii at random in a periodic square (2-D)
  or cube (3-D) of packing fraction ``phi``, the side from its definition
  ``phi = sum pi R^2 / L^2`` or ``sum 4/3 pi R^3 / L^3``;
* :func:`pair_forces`: harmonic forces ``f = k delta n`` (k = 1) by brute force over all pairs at
  the minimum image (the cell holds more than twice the largest contact distance), with the
  energy ``sum delta^2 / 2``, the virial ``sum delta r`` and the overlaps of the touching pairs;
* :func:`central_difference_stiffness`: ``H = -dF/dx`` by central differences of a force function.
"""

import numpy as np


def random_state(seed: int, n: int, phi: float, dim: int):
    """``(R [n], L, x [n, dim])``: random centres of Section 4.2's radii at packing fraction ``phi``."""
    rng = np.random.default_rng(seed)
    R = rng.choice([0.019, 0.022, 0.028], size=n)
    L = (np.pi * np.sum(R**2) / phi) ** 0.5 if dim == 2 else (4.0 / 3.0 * np.pi * np.sum(R**3) / phi) ** (1 / 3)
    return R, L, rng.random((n, dim)) * L


def pair_forces(x: np.ndarray, R: np.ndarray, L: float):
    """``(F [n, dim], energy, virial, delta, sigma)`` of every overlapping pair, by brute force."""
    d = x[None, :, :] - x[:, None, :]  # [i, j, dim]: from i to j
    d -= L * np.rint(d / L)
    r = np.sqrt((d**2).sum(axis=2))
    np.fill_diagonal(r, np.inf)
    sig = R[:, None] + R[None, :]
    delta = np.maximum(sig - r, 0.0)
    F = -(delta[..., None] * d / np.where(np.isinf(r), 1.0, r)[..., None]).sum(axis=1)
    iu = np.triu_indices(x.shape[0], 1)
    touch = delta[iu] > 0
    dl, sg, rr = delta[iu][touch], sig[iu][touch], r[iu][touch]
    return F, 0.5 * np.sum(dl**2), np.sum(dl * rr), dl, sg


def central_difference_stiffness(forces, x: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """``-dF/dx`` [dim n, dim n] by central differences of ``forces(x) -> F`` [n, dim]."""
    m = x.size
    num = np.empty((m, m))
    for k in range(m):
        e = np.zeros(m)
        e[k] = h
        Fp = forces(x + e.reshape(x.shape)).ravel()
        Fm = forces(x - e.reshape(x.shape)).ravel()
        num[:, k] = -(Fp - Fm) / (2 * h)
    return num
