"""The lowest optical branch of an assembly and of each continuum, followed by its mode from ``k = 0``.

**Discrete.**  Along a line of wave vectors that starts at ``k = 0`` the lowest optical branch starts from the
lowest nonzero eigenvalue of ``K(0) U = omega^2 M U`` (the rigid translations, and a uniform rotation where no
contact has ``K_s``, are the zero ones: ``omega^2`` below ``ZERO_TOL`` times the largest) with its mode, and is
continued to the next wave vectors by the mode overlap ``|U^H M U|^2`` (:func:`.branches.follow`), not by its
place in the sorted order: where it crosses another branch the followed one is the branch whose mode continues.

**Degenerate cut-off (decision).**  Where the lowest nonzero eigenvalue is ``g``-fold (the frequencies within
``DEGENERATE_TOL``, relative, of it), the basis of its eigenspace at ``k = 0`` is arbitrary, so no single member is
"the" branch.  All ``g`` members are followed and the lowest optical branch is, at each wave vector, the lowest of
the ``g`` followed ones: it does not depend on the basis the eigensolver returned, and ``multiplicity`` says ``g``.

**Continua.**  The models with optical branches (the paper's micromorphic model with micro-inertia, the relaxed
micromorphic and the Cosserat continua, and the acoustic inertia gradient with the optical branch of
:mod:`.optical_hfh`) have their own modes: the lowest optical branch of a model is, of its
``k = 0`` modes with a displacement share below one half (at ``k = 0`` a model's displacement decouples from its
micro fields, so the acoustic modes are pure displacement), the lowest, followed by its own modes (unit mass,
as :func:`.branches.model_pair`), degenerate cut-offs as above.  The Cauchy, strain-gradient and the other
inertia-gradient continua have no optical branch: their entry is ``null`` with ``NO_OPTICAL_REASON``.

**Validity** is :func:`.wave_models.validity` on the one branch: the last ``|k|`` before the first relative error
above the tolerance, as a wavelength in mean diameters.  It starts at the first ``|k| > 0``, so the ``k = 0``
cut-off is judged on its own: where the model's cut-off misses the discrete one by more than the tolerance the
validity is ``null`` with ``CUTOFF_REASON`` (the branch is not followed even at ``k = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: ``omega^2`` at ``k = 0`` below this fraction of the largest counts as a zero (rigid) mode: the zero modes of
#: ``K(0)`` come out of the dense eigensolver at a few ulps of the largest eigenvalue
ZERO_TOL = 1e-9
#: frequencies within this relative distance of the lowest optical cut-off are one degenerate cut-off: far above the
#: dense eigensolver's round-off (a few ulps of the largest eigenvalue), far below a split a 1 % validity can see
DEGENERATE_TOL = 1e-7
#: the models with optical branches, followed by their own modes (the displacement in rows 0, 1 of each mode)
OPTICAL_MODELS = ("micromorphic", "relaxed_micromorphic", "cosserat", "inertia_gradient_optical")
#: why a model has no optical-branch entry
NO_OPTICAL_REASON = ("the model has the displacement as its only field, so its branches are the acoustic ones: "
                     "no optical branch to compare")
#: why an optical validity is null although the model has an optical branch
CUTOFF_REASON = "the model's k = 0 optical cut-off misses the discrete one by more than the tolerance"
#: why the discrete optical branch is not given on a line
NOT_FOLLOWED_REASON = ("the modes were not kept (too many DOFs times wave vectors) or the line does not start at "
                       "k = 0: the lowest optical branch is followed from its k = 0 mode only")
#: what the entry says about a model's k = 0 cut-off
CUTOFF_ORIGIN = {
    "micromorphic": "C^m / (rho_bar ell2) of the identified C^m: not fitted to the spectrum",
    "relaxed_micromorphic": ("exact by construction: the discrete k = 0 optical frequencies with the largest overlap "
                             "with the uniform micro-distortions, taken above the acoustic band (which need not "
                             "include the lowest optical one)"),
    "inertia_gradient_optical": ("exact by construction: the lowest nonzero k = 0 frequency of the cell, with the exact "
                                 "curvature of its branch there (optical_hfh)"),
    "cosserat": ("exact by construction where the uniform rotation is a k = 0 mode of the cell: kappa is the "
                 "condensed stiffness of the uniform rotation, whose static condensation leaves out the "
                 "fluctuations' inertia"),
}


@dataclass(frozen=True)
class OpticalBranch:
    """The lowest optical branch along one line from ``k = 0``.

    ``omega`` [m] rad/s; ``cutoff`` its ``k = 0`` frequency; ``members`` the sorted indices at ``k = 0`` of the
    ``multiplicity`` followed branches it is the lowest of; ``min_overlap`` the smallest step overlap along them.
    """

    omega: np.ndarray
    cutoff: float
    members: tuple[int, ...]
    min_overlap: float

    @property
    def multiplicity(self) -> int:
        return len(self.members)


def lowest_optical(omega0: np.ndarray, candidates: np.ndarray | None = None, nonzero: bool = True) -> tuple[int, ...]:
    """The sorted indices of the lowest nonzero frequency of ``omega0`` [nb] (ascending, rad/s, at ``k = 0``) and
    of those degenerate with it (``DEGENERATE_TOL``), among ``candidates`` (default: all).  ValueError if none.
    ``nonzero=False`` (a model's optical modes, chosen by their fields): the lowest candidate, even a zero one
    (a micro stiffness that vanishes, as the paper-protocol C^m of assembly A)."""
    w = np.asarray(omega0, dtype=float)
    idx = np.arange(w.size) if candidates is None else np.asarray(candidates, dtype=int)
    if w.size == 0 or not np.all(np.isfinite(w)):
        raise ValueError("the k = 0 frequencies must be finite and not empty")
    scale = float(np.max(w ** 2))
    floor = np.sqrt(ZERO_TOL * scale)
    pool = idx[w[idx] > floor] if nonzero else idx
    if pool.size == 0:
        raise ValueError("no nonzero frequency at k = 0 among the computed branches: there is no optical branch")
    w0 = float(np.min(w[pool]))
    return tuple(int(i) for i in pool[np.abs(w[pool] - w0) <= DEGENERATE_TOL * max(w0, floor)])


def follow_optical(omega: np.ndarray, modes: np.ndarray, mass: np.ndarray, k_mag: np.ndarray,
                   candidates: np.ndarray | None = None, nonzero: bool = True) -> OpticalBranch:
    """The lowest optical branch (module docstring) of the branches ``omega`` [m, nb] (ascending per wave vector)
    with modes ``modes`` [m, nd, nb] (``U^H M U = 1`` for the diagonal ``mass`` [nd]) along ``k_mag`` [m], which
    starts at ``k = 0``; ``candidates``, ``nonzero`` as :func:`lowest_optical`."""
    from grainmech.runtime.mechanics import branches

    omega = np.asarray(omega, dtype=float)
    k_mag = np.asarray(k_mag, dtype=float)
    if omega.ndim != 2 or k_mag.shape != (omega.shape[0],):
        raise ValueError(f"omega must be [m, nb] and k_mag [m], got {list(omega.shape)} and {list(k_mag.shape)}")
    if k_mag[0] != 0.0:
        raise ValueError(f"the line must start at k = 0 (the optical branch is followed from its k = 0 mode), "
                         f"got |k| = {k_mag[0]:g} first")
    members = lowest_optical(omega[0], candidates, nonzero)
    tracked = branches.follow(modes, mass, 0)
    followed = tracked.take(omega)[:, list(members)]
    return OpticalBranch(omega=np.min(followed, axis=1), cutoff=float(omega[0, members[0]]), members=members,
                         min_overlap=float(np.min(tracked.min_overlap[list(members)])))


def discrete_optical(disc, mass: np.ndarray, k_mag: np.ndarray) -> OpticalBranch | None:
    """The assembly's lowest optical branch on a line of a :class:`.dispersion.Dispersion` ``disc`` computed with
    its modes, or None where the modes were not kept or the line does not start at ``k = 0``."""
    k_mag = np.asarray(k_mag, dtype=float)
    if disc.modes is None or k_mag.size == 0 or k_mag[0] != 0.0:
        return None
    return follow_optical(disc.omega, disc.modes, mass, k_mag)


def model_modes(model: str, constants, fitted, kv: np.ndarray, rho_bar: float) -> tuple[np.ndarray, np.ndarray]:
    """``(omega [m, nb] ascending, NaN where omega^2 < 0; unit modes [m, nb, nb], the displacement in the first
    ``dim`` rows)`` of a model with optical branches at ``kv`` [m, dim] 1/mm."""
    if model == "micromorphic":
        from grainmech.generated import dispersion_2d as gen
        from grainmech.runtime.mechanics.wave_models import NEEDS

        missing = [c for c in NEEDS[model] if constants.get(c) is None]
        if missing:
            raise ValueError(f"model 'micromorphic' needs {', '.join(missing)}")
        D = gen.micromorphic(constants["C_M"], constants["C_m"], constants["A"], kv, rho_bar, constants["ell2"])
        w2, V = np.linalg.eigh(D)
        with np.errstate(invalid="ignore"):
            return np.where(w2 >= 0, np.sqrt(np.abs(w2)), np.nan), V
    if model in ("relaxed_micromorphic", "inertia_gradient_optical"):
        return fitted.branches(kv)
    if model == "cosserat":
        from grainmech.runtime.mechanics.cosserat import cosserat_omega

        return cosserat_omega(fitted, kv)
    raise ValueError(f"model {model!r} has no optical branch; the models with one are {', '.join(OPTICAL_MODELS)}")


def model_optical(model: str, constants, fitted, kv: np.ndarray, k_mag: np.ndarray, rho_bar: float) -> OpticalBranch:
    """A model's lowest optical branch along a line from ``k = 0`` (module docstring)."""
    w, V = model_modes(model, constants, fitted, kv, rho_bar)
    if np.any(~np.isfinite(w[0])):
        raise IndefiniteCutoff(f"model {model!r} has omega^2 < 0 at k = 0: {INDEFINITE_REASON}")
    share = np.sum(np.abs(V[0, :kv.shape[1], :]) ** 2, axis=0)      # the displacement rows: dim of them
    candidates = np.flatnonzero(share < 0.5)
    return follow_optical(w, V, np.ones(V.shape[1]), k_mag, candidates, nonzero=False)


class IndefiniteCutoff(ValueError):
    """A model whose micro stiffness is indefinite: ``omega^2 < 0`` at ``k = 0``, no optical cut-off."""


#: why a model's optical entry is null when its k = 0 micro stiffness is indefinite
INDEFINITE_REASON = ("the model's k = 0 micro stiffness is indefinite (omega^2 < 0): an unstable model has no "
                     "optical cut-off to compare")


def optical_entry(model: str, constants, fitted, kv, k_mag, rho_bar, discrete: OpticalBranch | None, tolerances,
                  diameter: float) -> dict | None:
    """The ``"optical"`` JSON entry of one model on one line: its lowest optical branch, its ``k = 0`` cut-off
    against the discrete one and the validity at each tolerance (:func:`branch_validity`); ``None`` for a model
    without optical branch (:func:`line_entry` writes ``NO_OPTICAL_REASON`` instead)."""
    if model not in OPTICAL_MODELS:
        return None
    if discrete is None:
        return {"validity": None, "null": NOT_FOLLOWED_REASON}
    try:
        branch = model_optical(model, constants, fitted, kv, k_mag, rho_bar)
    except IndefiniteCutoff:
        return {"validity": None, "null": INDEFINITE_REASON, "discrete_cutoff_rad_s": discrete.cutoff}
    error = abs(branch.cutoff - discrete.cutoff) / discrete.cutoff
    return {"cutoff_rad_s": branch.cutoff, "discrete_cutoff_rad_s": discrete.cutoff, "cutoff_relative_error": error,
            "cutoff_origin": CUTOFF_ORIGIN[model], "multiplicity": branch.multiplicity,
            "min_overlap": branch.min_overlap, "omega": np.where(np.isfinite(branch.omega), branch.omega, None).tolist(),
            "validity": branch_validity(k_mag, discrete.omega, branch.omega, tolerances, diameter)}


def branch_validity(k_mag: np.ndarray, omega_discrete: np.ndarray, omega_model: np.ndarray, tolerances,
                    diameter: float) -> list[dict]:
    """JSON validity of one model branch ``omega_model`` [m] against one discrete branch ``omega_discrete`` [m]
    (rad/s) along ``k_mag`` [m] from ``k = 0``, per tolerance: ``wave_models.validity`` on the one branch, null with
    ``CUTOFF_REASON`` where the ``k = 0`` frequencies differ by more than the tolerance (relative)."""
    from grainmech.runtime.mechanics.wave_models import validity

    k_mag = np.asarray(k_mag, dtype=float)
    wd = np.asarray(omega_discrete, dtype=float)
    wm = np.asarray(omega_model, dtype=float)
    if k_mag.ndim != 1 or wd.shape != k_mag.shape or wm.shape != k_mag.shape or k_mag[0] != 0.0:
        raise ValueError(f"branch_validity needs k_mag [m] from k = 0 and two branches [m], got {list(k_mag.shape)}, "
                         f"{list(wd.shape)}, {list(wm.shape)}")
    if not wd[0] > 0:
        raise ValueError(f"the discrete optical cut-off must be positive, got {float(wd[0])!r}")
    error = abs(wm[0] - wd[0]) / wd[0] if np.isfinite(wm[0]) else np.inf
    out = []
    for t in tolerances:
        if not error <= t:
            out.append({"tol": t, "k_per_mm": None, "omega_rad_s": None, "wavelength_in_diameters": None,
                        "whole_range": False, "null": CUTOFF_REASON})
        else:
            out.append(validity(k_mag, wd[:, None], wm[:, None], t, diameter).to_dict())
    return out


def discrete_entry(branch: OpticalBranch | None) -> dict:
    """The line's discrete lowest optical branch as JSON (or null with ``NOT_FOLLOWED_REASON``)."""
    if branch is None:
        return {"omega": None, "null": NOT_FOLLOWED_REASON}
    return {"omega": branch.omega.tolist(), "cutoff_rad_s": branch.cutoff, "multiplicity": branch.multiplicity,
            "members_at_k0": list(branch.members), "min_overlap": branch.min_overlap,
            "degenerate_rule": "a g-fold k = 0 cut-off: all g members followed, the lowest of them at each k"}


def line_entry(model: str, constants, fitted, refused: str | None, kv, k_mag, rho_bar, discrete: OpticalBranch | None,
               tolerances, diameter: float, training: bool) -> dict:
    """One model's optical entry on one line of ``wave_models.study`` (:func:`optical_entry`), or
    ``{"validity": None, "null": why}`` for a model without optical branch, a refused model, and a fitted model on
    one of its training directions (``wave_models.TRAINING_REASON``)."""
    if model not in OPTICAL_MODELS:
        return {"validity": None, "null": NO_OPTICAL_REASON}
    if refused is not None:
        return {"validity": None, "null": f"the model was refused: {refused}"}
    if training:
        from grainmech.runtime.mechanics.wave_models import TRAINING_REASON

        return {"validity": None, "null": TRAINING_REASON}
    return optical_entry(model, constants, fitted, kv, k_mag, rho_bar, discrete, tolerances, diameter)
