"""The acoustic branches of a periodic cell unfolded past its first Brillouin zone, by the plane-wave weights of its
Bloch modes.

Beyond the first zone of a cell of several grains (assemblies B and C of Section 4.1) its Bloch branches are folded:
a wave vector ``k`` and ``k + G`` (``G`` on the reciprocal lattice) have the same spectrum, so the branch a
continuum's plane wave should be compared with is not "the n-th lowest".  A continuum's plane wave
``u(x) = e exp(i k.x)`` is a vector of the cell's Bloch space at ``k``: with the Bloch amplitudes of
:meth:`grainmech.runtime.mechanics.dispersion.BlochSystem.K` (the displacement of grain ``a`` is
``U_a exp(i k.x_a)``, so the branch vectors carry the phases) it is the uniform translation ``U_a = e`` of every
grain, no rotation.  Its weights on the Bloch modes ``v_j`` (``K(k) v_j = omega_j^2 M v_j``, ``v^H M v = 1``)::

    w_j(k, e) = |v_j^H M q|^2,   q = (e on every grain's translation) / sqrt(sum of the grains' masses),

sum to 1 over the modes (``q^H M q = 1``).  This is the cell's spectral function of that plane wave (the
dynamic structure factor of :mod:`grainmech.runtime.mechanics.spectral`, there at ``k`` on the reciprocal lattice
of a large cell) without a broadening: a sum of deltas at the Bloch frequencies.  On a lattice whose cell holds
copies of one grain (assembly A, the 2-grain cell of the hexagonal lattice) one mode carries the whole weight at
every ``k``: the 1-grain lattice's branch, unfolded exactly.

**The unfolded branch** (decision): per continuum branch ``b`` the probe ``e_b`` is that branch's long-wave
polarisation (the eigenvector of the relaxed Christoffel matrix ``H_2(n)/V`` of
:mod:`grainmech.runtime.mechanics.longwave` along the line's direction, branches by ascending ``c``: the order
of the Cauchy and the long-wave inertia-gradient branches), and the discrete branch at ``k`` is the frequency of
the mode that carries the largest weight ``w_j(k, e_b)``, where that weight exceeds ``DOMINANT`` (1/2: then one
mode is the plane wave's, and no other can be).  Where no mode does, the plane wave is split between modes (at a
gap of the folded bands, or where its polarisation has turned away from ``e_b``): the branch ends there for the
comparison, and ``end_k`` names the first such ``|k|``.
"""

from __future__ import annotations

import numpy as np

#: a mode is the plane wave's branch when it carries more than this share of the plane wave's weight
DOMINANT = 0.5


def probes(bs, polarisations: np.ndarray) -> np.ndarray:
    """``[nd, p]`` real: the plane waves' Bloch vectors ``q`` (module docstring) for the unit polarisations
    ``polarisations`` [p, dim], each of unit M-norm."""
    e = np.asarray(polarisations, dtype=float)
    trans = bs.kind < bs.dim
    total = float(bs.mass[bs.kind == 0].sum())
    q = np.zeros((bs.n_dofs, e.shape[0]))
    q[trans] = e[:, bs.kind[trans]].T / np.sqrt(total)
    return q


def weights(bs, k, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(omega [nd] rad/s ascending, w [nd, p])``: the Bloch frequencies at one wave vector ``k`` [dim] 1/mm
    (dense: the cells this module serves have tens to hundreds of DOFs) and the weights of the probes ``q``
    [nd, p] on their modes, summed over each degenerate level (:func:`level_sums`); FloatingPointError where an
    ``omega^2`` is negative beyond the eigensolver's round-off."""
    s = 1.0 / np.sqrt(bs.mass)
    A = bs.K(np.asarray(k, dtype=float)).toarray() * s[:, None] * s[None, :]      # M^-1/2 K M^-1/2
    lam, Y = np.linalg.eigh(A)
    # v_j = M^-1/2 y_j, so v_j^H M q = y_j^H M^1/2 q
    w = np.abs(Y.conj().T @ (np.sqrt(bs.mass)[:, None] * q)) ** 2
    # K(k) is positive semi-definite: a negative lambda is eigh's round-off, which is bounded by a modest multiple
    # of n eps |A| (the allowance below takes 64), or the sign of a defect in K
    floor = 64 * A.shape[0] * np.finfo(float).eps * max(float(np.max(np.abs(lam))), 1e-300)
    if not np.all(np.isfinite(lam)) or np.any(lam < -floor):
        raise FloatingPointError(f"Bloch omega^2 at k = {np.asarray(k).tolist()} /mm: min {lam.min():.3e} is "
                                 "negative beyond round-off or not finite: the stiffness is not positive semi-definite")
    return np.sqrt(np.maximum(lam, 0.0)), level_sums(lam, w, floor)     # rad/s: K in kN/mm, M in kN s^2/mm


def level_sums(lam: np.ndarray, w: np.ndarray, tol: float) -> np.ndarray:
    """``w`` [n, p] with each row replaced by the sum over its level: the modes whose ``lam`` (ascending) lie
    within ``tol`` of their neighbour's.  Within an exactly degenerate level the eigensolver's basis is arbitrary
    (on assembly A at the cell's zone boundary, ``k`` and ``k - G`` carry the one lattice branch twice), so only the
    level's total weight is a property of the cell."""
    start = np.concatenate([[True], np.diff(lam) > tol])
    level = np.cumsum(start) - 1
    sums = np.zeros((int(level[-1]) + 1, w.shape[1]))
    np.add.at(sums, level, w)
    return sums[level]


def unfolded_branches(bs, wavevectors, polarisations) -> dict:
    """Along the wave vectors ``wavevectors`` [m, dim] 1/mm (``|k|`` ascending, every ``k != 0``), per probe
    polarisation ``polarisations`` [p, dim]: ``omega`` [m, p] rad/s of the dominant mode (NaN where no mode carries
    more than ``DOMINANT``), ``omega_max_weight`` [m, p] the frequency of the mode with the largest weight (that
    branch where it is dominant), ``weight`` [m, p] its share, and ``end_k`` [p] the first ``|k|`` without a dominant
    mode (None: there is one at every ``k``)."""
    kv = np.asarray(wavevectors, dtype=float)
    if kv.ndim != 2 or kv.shape[1] != bs.dim or kv.shape[0] == 0:
        raise ValueError(f"wavevectors must be [m, {bs.dim}] with m >= 1, got shape {kv.shape}")
    kmag = np.linalg.norm(kv, axis=1)
    if not np.all(np.isfinite(kv)) or np.any(kmag <= 0):
        raise ValueError("every wave vector must be finite and nonzero: at k = 0 a plane wave is a rigid translation, "
                         "whose weight is shared by the zero modes")
    q = probes(bs, polarisations)
    m, p = kv.shape[0], q.shape[1]
    top = np.zeros((m, p))
    weight = np.zeros((m, p))
    for i in range(m):                 # one dense eigen-decomposition per wave vector, every probe at once
        w_i, W = weights(bs, kv[i], q)
        j = np.argmax(W, axis=0)
        weight[i] = W[j, np.arange(p)]
        top[i] = w_i[j]
    omega = np.where(weight > DOMINANT, top, np.nan)
    ends = []
    for b in range(p):
        lost = np.flatnonzero(~(weight[:, b] > DOMINANT))
        ends.append(None if lost.size == 0 else float(kmag[lost[0]]))
    return {"k": kmag, "omega": omega, "omega_max_weight": top, "weight": weight, "end_k": ends}


def stopped_by_end(k: np.ndarray, k_last: float, first_end: float | None) -> bool:
    """Whether a validity range along ``k`` [m] (ascending), whose last ``|k|`` within tolerance is ``k_last`` (NaN:
    none), stops at a branch's end rather than at a model error: the first ``|k|`` after it, where the comparison
    failed, is at or past ``first_end``, the first ``|k|`` without a dominant mode (None: the branches never end).
    A range over the whole line has nothing after it."""
    if first_end is None:
        return False
    after = k[k > k_last] if k_last == k_last else k
    return bool(after.size and after[0] >= first_end)


#: the continua judged against the unfolded branches: those whose constants the cell determines, none fitted
MODELS = ("cauchy", "inertia_gradient_longwave")


def study_unfolded(assembly, *, k_n, k_s, k_ns=0.0, G=0.0, G_t=None, rho=2650.0, directions_deg=(0.0, 90.0),
                   directions=((1, 0, 0), (1, 1, 0), (1, 1, 1)), min_wavelength_d=2.0, n_k=96,
                   tolerances=(0.01, 0.05)) -> dict:
    """Per direction (disks: ``directions_deg``, angles; spheres: ``directions``, vectors ``[n1, n2, n3]``) the
    unfolded acoustic branches of a cell from ``k = 0`` to the wavelength
    ``min_wavelength_d`` mean diameters (``n_k`` wave vectors), the determined continua's branches (``MODELS``) and
    their validity (:func:`grainmech.runtime.mechanics.wave_models.validity`: a wave vector where a branch has no
    dominant mode counts as a miss, so a range ends at the first miss or the first branch end; ``limited_by_end``
    says which).  JSON-ready (per direction ``omega_max_weight`` and ``weight``: the branch is the first where the
    second exceeds ``dominant``); numbers in the units their names give."""
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system, direction, direction_3d
    from grainmech.runtime.mechanics.identify import periodic_C_M
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.mechanics.wave_models import LongWaveInertiaGradient, model_omega, validity
    from grainmech.runtime.mechanics.wave_models_3d import LongWaveInertiaGradient3D, cauchy_omega

    dim = assembly.dim
    if dim == 3 and k_ns != 0:
        raise ValueError("k_ns must be 0 for spheres: a contact isotropic in its tangent plane has no K_ns")
    if dim == 2 and G_t is not None:
        raise ValueError("G_t (twisting) is for spheres; disks have one rotation and G only")
    if not (isinstance(min_wavelength_d, (int, float)) and np.isfinite(min_wavelength_d) and min_wavelength_d >= 2):
        # below 2 d the plane wave aliases on the grains (k d > pi): not a wave a continuum describes
        raise ValueError(f"min_wavelength_d must be a number >= 2 (mean diameters), got {min_wavelength_d!r}")
    if not (isinstance(n_k, (int, np.integer)) and 2 <= n_k <= 4096):
        raise ValueError(f"n_k must be an integer in 2..4096, got {n_k!r}")
    consts = dict(k_n=k_n, k_s=k_s, k_ns=k_ns, G=G) if dim == 2 else dict(k_n=k_n, k_s=k_s, G=G, G_t=G_t)
    line = (lambda where, k_max: direction(where, k_max, int(n_k))) if dim == 2 else \
        (lambda where, k_max: direction_3d(where, k_max, int(n_k)))
    wheres = [float(a) for a in directions_deg] if dim == 2 else [[float(x) for x in v] for v in directions]
    for where in wheres:
        line(where, 1.0)                # a bad direction is refused before the Bloch system is built
    bs = bloch_system(assembly, rho=rho, **consts)
    if bs.n_dofs > 600:
        raise ValueError(f"study_unfolded decomposes the Bloch matrix densely at every wave vector: {bs.n_dofs} DOFs "
                         "is a cell for the spectral functions (spectral_validity), not for unfolding")
    rho_bar = bs.mean_density / KG_PER_M3
    d_mean = float(2 * np.mean(bs.system.radii[bs.system.load_bearing]))
    C_M = periodic_C_M(bs)
    lw = long_wave(None, bloch=bs, **consts)
    continua = ({"cauchy": lambda kv: model_omega("cauchy", {"C_M": C_M}, kv, rho_bar),
                 "inertia_gradient_longwave": LongWaveInertiaGradient(lw, rho_bar).omega} if dim == 2 else
                {"cauchy": lambda kv: cauchy_omega(C_M, kv, rho_bar),
                 "inertia_gradient_longwave": LongWaveInertiaGradient3D(lw, rho_bar).omega})
    k_max = 2 * np.pi / (min_wavelength_d * d_mean)
    out = {"assembly": assembly.name, "units": {"k": "1/mm", "omega": "rad/s"},
           "mean_diameter_mm": d_mean, "rho_bar": rho_bar, "k_max": k_max, "dominant": DOMINANT,
           "directions": []}
    for where in wheres:
        kv = line(where, k_max)[1:]                              # k = 0 has no plane wave to unfold
        _, E = np.linalg.eigh(lw.christoffel(kv[:1])[0])         # long-wave polarisations, ascending c (n = k / |k|)
        disc = unfolded_branches(bs, kv, E.T)
        entry = {("angle_deg" if dim == 2 else "direction"): where, "k": disc["k"].tolist(), "omega_max_weight": disc["omega_max_weight"].tolist(),
                 "weight": disc["weight"].tolist(), "polarisations": E.T.tolist(),
                 "end_k": disc["end_k"], "end_wavelength_d": [None if e is None else 2 * np.pi / (e * d_mean)
                                                              for e in disc["end_k"]],
                 "models": {}}
        first_end = min((e for e in disc["end_k"] if e is not None), default=None)
        for m in MODELS:
            w = continua[m](kv)
            rows = []
            for tol in tolerances:
                v = validity(disc["k"], disc["omega"], w, tol, d_mean, n_acoustic=dim)
                rows.append({**v.to_dict(), "limited_by_end": stopped_by_end(disc["k"], v.k, first_end)})
            entry["models"][m] = {"omega": w.tolist(), "validity": rows}
        out["directions"].append(entry)
    return out
