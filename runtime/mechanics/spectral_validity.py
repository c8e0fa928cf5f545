"""The continua of a disordered cell judged against its plane-wave spectral functions, to short wavelengths.

Beyond the first Brillouin zone of a cell of 1e3-1e4 grains the Bloch branches are folded many times and a
disordered cell has no branch a continuum could follow (docs/dispersion.md, "Inertia gradients"); what it does
have at every wave vector ``k`` on its reciprocal lattice is the spectral function of the longitudinal and the
transverse plane wave (:mod:`grainmech.runtime.mechanics.spectral`), whose peak ``omega(k)`` is the frequency of
the coherent (ensemble-mean) wave and whose width ``gamma(k)`` its attenuation.  A continuum is judged here by
its branches against those peaks:

* the discrete reference: per polarisation the peak ``omega`` at ``k = p g`` for ``p = 1, 2, ...`` down to the
  wavelength ``min_wavelength_d`` mean diameters, ``g`` the shortest reciprocal vector along the direction (x1
  or x2 of a rectangular cell: ``2 pi / L``), with its uncertainty ``omega_error`` and width ``gamma``;
* the models (constants of the infinite periodic medium, none fitted): ``cauchy`` (the periodic C^M,
  Christoffel branches) and ``inertia_gradient_longwave`` (``rho_bar (1 + l^2 k^2) omega^2 = c k^2``,
  ``l^2 = -d/c`` from the exact long waves, :class:`grainmech.runtime.mechanics.wave_models.LongWaveInertiaGradient`);
* the polarisation of each model branch (decision): the two branches by ascending ``c``, labelled by the
  Christoffel eigenvectors of C^M at the direction: the branch whose eigenvector has the larger longitudinal
  share ``(a.n)^2`` is the longitudinal one (``longitudinal_share`` in the result; 0.5 would be a tie, which no
  packing of the record comes near);
* validity (:func:`grainmech.runtime.mechanics.wave_models.validity`): the last ``|k|`` before the first relative
  error ``|omega_model - omega| / omega`` above the tolerance on either polarisation, as a wavelength in mean
  diameters; where the peak's own uncertainty exceeds a third of the tolerance the entry names that ``|k|``
  (``resolved_to_k``), and ``decided`` says whether the peaks resolve the tolerance at the wave vector where the
  model first misses (the range is then the model's, not a limit of one cell's spectra);
* the Ioffe-Regel wave number: the first ``|k|`` where ``gamma >= omega / pi`` (the coherent wave decays within
  one wavelength) per polarisation, beyond which no continuum's plane wave describes the cell.
"""

from __future__ import annotations

import numpy as np

#: the models judged here (every constant determined by the cell, none fitted)
MODELS = ("cauchy", "inertia_gradient_longwave")
#: the two polarisations in the order of the comparison's columns (the lower branch first)
COLUMNS = ("transverse", "longitudinal")
#: a peak resolves a tolerance when its uncertainty is at most this fraction of it
RESOLVED_FRACTION = 1.0 / 3.0


def direction_wavevectors(cell, angle_deg: float, p_max: int) -> np.ndarray:
    """``[p_max, 2]`` 1/mm: ``p g`` for ``p = 1 .. p_max``, ``g`` the shortest nonzero reciprocal vector of ``cell``
    parallel to ``(cos angle, sin angle)``; ValueError when no reciprocal vector within 64 of the basis' shortest
    lies along it (an irrational direction of the cell)."""
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal

    if not (isinstance(p_max, (int, np.integer)) and 1 <= p_max <= 10_000):
        raise ValueError(f"p_max must be an integer in 1..10000, got {p_max!r}")
    b = reciprocal(cell)
    t = np.deg2rad(float(angle_deg))
    n = np.array([np.cos(t), np.sin(t)])
    ij = np.stack(np.meshgrid(np.arange(-64, 65), np.arange(-64, 65), indexing="ij"), axis=-1).reshape(-1, 2)
    g = ij[np.any(ij != 0, axis=1)].astype(float) @ b.T          # every nonzero lattice vector in the window
    gn = np.linalg.norm(g, axis=1)
    along = np.flatnonzero(np.abs(g @ n - gn) <= 1e-12 * gn)
    if along.size == 0:
        raise ValueError(f"no reciprocal vector of the cell lies along {angle_deg:g} deg within 64 basis steps: "
                         "a plane wave along it is not periodic on the cell")
    best = g[along[np.argmin(gn[along])]]
    return np.arange(1, p_max + 1, dtype=float)[:, None] * best[None, :]


def model_columns(model: str, constants: dict, kv: np.ndarray, rho_bar: float) -> tuple[np.ndarray, float]:
    """``(omega [m, 2] rad/s in the order of COLUMNS, longitudinal share of the upper branch)`` of a model along
    one direction; ``constants``: ``C_M`` [3, 3] GPa and, for the inertia gradient, ``long_wave``."""
    from grainmech.generated import dispersion_2d as gen
    from grainmech.runtime.mechanics.wave_models import LongWaveInertiaGradient, model_omega

    n = kv[-1] / np.linalg.norm(kv[-1])
    # the Christoffel matrix of C^M at n (any |k|: the eigenvectors do not depend on it)
    _, V = np.linalg.eigh(gen.cauchy(constants["C_M"], n[None, :], rho_bar)[0])
    share = (V[:, 1] @ n) ** 2                    # eigh ascends: column 1 is the upper branch
    if model == "cauchy":
        w = model_omega("cauchy", constants, kv, rho_bar)
    elif model == "inertia_gradient_longwave":
        w = LongWaveInertiaGradient(constants["long_wave"], rho_bar).omega(kv)
    else:
        raise ValueError(f"unknown model {model!r}; expected one of {', '.join(MODELS)}")
    return (w if share >= 0.5 else w[:, ::-1]), float(share)


def range_decided(err: np.ndarray, tol: float, unresolved: np.ndarray) -> bool:
    """Whether a validity range is the model's: the peaks resolve ``tol`` at the first wave vector where the
    relative error ``err`` [m] passes it (NaN counts as a miss), or at every wave vector when it never does;
    ``unresolved`` the ascending indices where the peaks' uncertainty exceeds ``RESOLVED_FRACTION tol``."""
    miss = np.flatnonzero(~(np.asarray(err) <= tol))
    if miss.size == 0:
        return bool(np.size(unresolved) == 0)
    return bool(np.size(unresolved) == 0 or miss[0] < unresolved[0])


def ioffe_regel(k_mag: np.ndarray, omega: np.ndarray, gamma: np.ndarray):
    """The first ``|k|`` (1/mm) with ``gamma >= omega / pi``, or None when every sampled wave stays coherent."""
    hit = np.flatnonzero(np.asarray(gamma) >= np.asarray(omega) / np.pi)
    return None if hit.size == 0 else float(np.asarray(k_mag)[hit[0]])


def study_spectral(assembly, *, k_n, k_s, k_ns=0.0, G=0.0, rho=2650.0, directions_deg=(0.0, 90.0),
                   min_wavelength_d=4.0, models=MODELS, tolerances=(0.01, 0.05), n_steps=None) -> dict:
    """Per direction the spectral peaks of both polarisations at ``k = p g`` (``p = 1, 2, ...`` while the
    wavelength is at least ``min_wavelength_d`` mean diameters), each model's branches and their validity (module
    docstring).  JSON-ready; numbers in the units their names give."""
    from grainmech.runtime.mechanics import spectral as spf
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system
    from grainmech.runtime.mechanics.identify import periodic_C_M
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.mechanics.wave_models import validity

    if getattr(assembly, "dim", 2) != 2:
        raise ValueError(f"study_spectral judges the continua of disk assemblies (2-D); {getattr(assembly, 'name', '')!r}"
                         " is 3-D")
    for m in models:
        if m not in MODELS:
            raise ValueError(f"unknown model {m!r}; expected some of {', '.join(MODELS)}")
    steps = spf.N_STEPS if n_steps is None else int(n_steps)
    if not (isinstance(min_wavelength_d, (int, float)) and np.isfinite(min_wavelength_d) and min_wavelength_d >= 2):
        # below 2 d the plane wave aliases on the grains (k d > pi): not a wave a continuum describes
        raise ValueError(f"min_wavelength_d must be a number >= 2 (mean diameters), got {min_wavelength_d!r}")
    g_of = {float(a): direction_wavevectors(assembly.cell, a, 1)[0] for a in directions_deg}   # checked first
    consts = dict(k_n=k_n, k_s=k_s, k_ns=k_ns, G=G)
    bs = bloch_system(assembly, rho=rho, **consts)
    rho_bar = bs.mean_density / KG_PER_M3
    d_mean = float(2 * np.mean(bs.system.radii[bs.system.load_bearing]))
    kv_of = {}
    for a, g in g_of.items():
        p_max = int(np.floor(2 * np.pi / (min_wavelength_d * d_mean * np.linalg.norm(g)) + 1e-9))
        if p_max < 1:
            raise ValueError(f"the cell is shorter than {min_wavelength_d:g} mean diameters along {a:g} deg: no "
                             "plane wave on its reciprocal lattice is that long")
        kv_of[a] = direction_wavevectors(assembly.cell, a, p_max)
    constants = {"C_M": periodic_C_M(bs),        # one factor of the periodic K_ff for C^M and the long waves
                 "long_wave": long_wave(None, bloch=bs, **consts)}
    out = {"assembly": getattr(assembly, "name", "assembly"), "n_grains": int(assembly.n_grains),
           "mean_diameter_mm": d_mean, "rho_bar": rho_bar, "n_steps": steps,
           "min_wavelength_d": float(min_wavelength_d), "tolerances": list(tolerances),
           "units": {"k": "1/mm", "omega": "rad/s", "gamma": "rad/s", "wavelength": "mean grain diameters"},
           "directions": []}
    for ang, kv in kv_of.items():
        kmag = np.linalg.norm(kv, axis=1)
        peaks = {p: {"omega": [], "omega_error": [], "gamma": [], "gamma_error": []} for p in COLUMNS}
        for k in kv:
            for r in spf.spectral_functions(None, k, k_n=k_n, k_s=k_s, bloch=bs, n_steps=steps,
                                            polarisations=COLUMNS):
                for key in ("omega", "omega_error", "gamma", "gamma_error"):
                    peaks[r.polarisation][key].append(float(getattr(r, key)))
        wd = np.column_stack([peaks[p]["omega"] for p in COLUMNS])
        werr = np.column_stack([peaks[p]["omega_error"] for p in COLUMNS])
        unresolved = {t: np.flatnonzero(np.max(werr / wd, axis=1) > RESOLVED_FRACTION * t) for t in tolerances}
        entry = {"angle_deg": ang, "k": kmag.tolist(), "peaks": peaks,
                 "ioffe_regel_k": {p: ioffe_regel(kmag, peaks[p]["omega"], peaks[p]["gamma"]) for p in COLUMNS},
                 "models": {}}
        for m in models:
            w, share = model_columns(m, constants, kv, rho_bar)
            vals = []
            with np.errstate(invalid="ignore", divide="ignore"):
                err = np.max(np.abs(w - wd) / wd, axis=1)
            for t in tolerances:
                v = validity(kmag, wd, w, t, d_mean).to_dict()
                u = unresolved[t]
                v["resolved_to_k"] = None if u.size == 0 else float(kmag[u[0]])
                v["decided"] = range_decided(err, t, u)
                vals.append(v)
            entry["models"][m] = {"omega": w.tolist(), "longitudinal_share": share, "validity": vals}
        out["directions"].append(entry)
    return out
