"""The continua's branches beside the assembly's, and the range where each model follows them.

Models (generated/dispersion_2d.py, derived in derive/continuum.py):

* ``cauchy``: C^M only;
* ``gradient``: C^M and A (strain gradient);
* ``micromorphic``: C^M, C^m, A and the grains' micro-inertia ``ell2``
  (:func:`grainmech.runtime.mechanics.dispersion.micro_inertia`);
* ``inertia_gradient_longwave``: per acoustic branch ``b`` and direction ``n``,
  ``rho_bar (1 + l_b^2 k^2) omega^2 = c_b k^2`` with the exact long-wave ``c_b(n)``, ``d_b(n)``
  (:mod:`grainmech.runtime.mechanics.longwave`) and ``l_b^2 = -d_b / c_b`` where ``d_b < 0`` (else 0), static
  ``Lambda = 0`` (:class:`LongWaveInertiaGradient`): every constant determined, none fitted, stable by
  construction; the disks' form of ``wave_models_3d``'s model of the same name;
* ``inertia_gradient_optical``: ``inertia_gradient_longwave`` for the acoustic branches and, as a second
  field, the lowest optical branch ``(1 + k.L.k) omega^2 = omega_0^2 + k.T_+.k`` with the exact ``k = 0`` cut-off
  and curvature ``T``, the ``g`` branches of a ``g``-fold cut-off alike
  (:mod:`grainmech.runtime.mechanics.optical_hfh`, high-frequency homogenisation stabilised by an inertia
  gradient): every constant determined, stable by construction (:class:`OpticalInertiaGradient`);
* ``inertia_gradient``: C^M, a PSD A and PSD inertia gradients L, J
  (:mod:`grainmech.runtime.mechanics.inertia_gradient`: C^M and the long-wave d determined, the rest
  fitted on the training directions ``TRAINING_DEG``, judged on the others);
* ``relaxed_micromorphic``: displacement and a micro-distortion with four optical branches
  (:mod:`grainmech.runtime.mechanics.relaxed_micromorphic`: C^M, the long-wave d and the k = 0 optical cut-offs
  determined, the rest fitted on ``TRAINING_DEG``, judged on the others);
* ``cosserat``: the grains' rotation as a micro-rotation (:mod:`grainmech.runtime.mechanics.cosserat`,
  every constant determined by condensation; refused where its energy is indefinite).

:func:`validity` compares the acoustic branches of a model with the discrete ones along a line of
wave vectors from ``k = 0``: a model is valid up to the last ``|k|`` before the first relative
frequency error above the tolerance (1 % and 5 % in the reports), given as the frequency ``omega``
(rad/s) and the wavelength ``2 pi / |k|`` in mean grain diameters.  The discrete acoustic branches are
followed by their modes (:mod:`grainmech.runtime.mechanics.branches`), not taken as the two lowest.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np

from grainmech.generated import dispersion_2d as gen
from grainmech.runtime.mechanics import optical
from grainmech.runtime.mechanics import wave_constants as wc

MODELS = ("cauchy", "gradient", "micromorphic", "inertia_gradient_longwave", "inertia_gradient", "relaxed_micromorphic",
          "cosserat", "inertia_gradient_optical")
#: the models whose every constant is determined by the assembly, with their own branch functions
DETERMINED_MODELS = ("cosserat", "inertia_gradient_longwave", "inertia_gradient_optical")
#: the models fitted on the training directions and judged only on the others
FITTED_MODELS = ("inertia_gradient", "relaxed_micromorphic")
#: the models of generated/dispersion_2d.py that model_omega evaluates from their constants
CONSTANT_MODELS = ("cauchy", "gradient", "micromorphic")
#: constants each model needs
NEEDS = {"cauchy": ("C_M",), "gradient": ("C_M", "A"), "micromorphic": ("C_M", "C_m", "A", "ell2")}
#: directions (deg) of the inertia-gradient model's training lines: every 15 deg offset by 7.5 deg, so the
#: default judged directions (multiples of 15 deg, ``DIRECTIONS_DEG``) are never training data
TRAINING_DEG = tuple(7.5 + 15.0 * j for j in range(12))
DIRECTIONS_DEG = tuple(15.0 * j for j in range(12))
#: shortest wavelength (in mean diameters) of the inertia-gradient model's training points
FIT_MIN_WAVELENGTH = 2.5
#: discrete branches computed on each line, so that the followed acoustic branches stay among them
FOLLOW_BRANCHES = 12


def effective_A(values: np.ndarray) -> np.ndarray:
    """An 8x8 A [kN] whose plane-wave sums (wave_constants.combinations) are ``values`` [15]:
    each sum spread evenly over its C(4, p) index arrangements (the totally symmetric choice)."""
    from math import comb

    values = np.asarray(values, dtype=float)
    Af = np.zeros((2,) * 6)
    for r, ((i, l), p) in enumerate(product(wc.PAIRS, wc.POWERS)):
        for j, k, m, q in product((0, 1), repeat=4):
            if j + k + m + q == p:
                Af[i, j, k, l, m, q] = values[r] / comb(4, p)
                Af[l, m, q, i, j, k] = values[r] / comb(4, p)
    return Af.reshape(8, 8)


def model_omega(model: str, constants: dict, wavevectors: np.ndarray, rho_bar_kg_m3: float,
                acoustic_only: bool = False) -> np.ndarray:
    """Branches ``omega`` [m, nb] rad/s (ascending) of a continuum model at ``wavevectors`` [m, 2] 1/mm.

    ``constants``: ``C_M`` [3, 3] GPa, ``C_m`` [4, 4] GPa, ``A`` [8, 8] kN, ``ell2`` mm^2, as the
    model needs (ValueError naming a missing one); ``rho_bar_kg_m3`` the continuum's density.
    Negative ``omega^2`` (an indefinite A at large k) gives NaN: no propagating wave.
    ``acoustic_only``: of the micromorphic model's six branches keep the two whose modes carry the
    largest macro-displacement share (its acoustic pair).
    """
    if model not in CONSTANT_MODELS:
        raise ValueError(f"unknown model {model!r}; expected one of {', '.join(CONSTANT_MODELS)}")
    missing = [c for c in NEEDS[model] if constants.get(c) is None]
    if missing:
        raise ValueError(f"model {model!r} needs {', '.join(missing)}, which {'was' if len(missing) == 1 else 'were'} "
                         f"not identified for it")
    k = np.asarray(wavevectors, dtype=float)
    if model == "cauchy":
        D = gen.cauchy(constants["C_M"], k, rho_bar_kg_m3)
    elif model == "gradient":
        D = gen.strain_gradient(constants["C_M"], constants["A"], k, rho_bar_kg_m3)
    else:
        D = gen.micromorphic(constants["C_M"], constants["C_m"], constants["A"], k, rho_bar_kg_m3, constants["ell2"])
    w2, V = np.linalg.eigh(D)
    if acoustic_only and model == "micromorphic":
        # the two branches whose modes are mostly macro displacement (u1, u2): the model's acoustic pair,
        # whatever the optical cut-offs C^m / (rho ell2) are (zero on assembly A, whose C^m vanishes)
        share = np.sum(V[..., :2, :] ** 2, axis=-2)
        pick = np.sort(np.argsort(-share, axis=-1)[..., :2], axis=-1)
        w2 = np.take_along_axis(w2, pick, axis=-1)
    with np.errstate(invalid="ignore"):
        return np.where(w2 >= 0, np.sqrt(np.abs(w2)), np.nan)


@dataclass(frozen=True)
class LongWaveInertiaGradient:
    """The inertia gradient determined by the long waves (module docstring): ``long_wave`` a
    :class:`grainmech.runtime.mechanics.longwave.LongWave` (its ``coefficients``), ``rho_bar`` kg/m^3."""

    long_wave: object
    rho_bar: float
    determined: tuple = ("c(n)", "d(n)", "l^2(n) = -d/c where d < 0, else 0")
    fitted: tuple = ()
    stable: bool = True     # c > 0 (checked in omega) and l^2 >= 0: energy and inertia positive

    def omega(self, wavevectors) -> np.ndarray:
        """``omega`` [m, 2] rad/s at ``wavevectors`` [m, 2] 1/mm, each branch keeping its long-wave identity
        (ascending ``c`` along each wave vector's direction; at ``k = 0`` both are 0)."""
        from grainmech.runtime.mechanics.wave_models_3d import inertia_lengths

        k = np.asarray(wavevectors, dtype=float)
        kmag = np.hypot(k[:, 0], k[:, 1])
        n = np.where(kmag[:, None] > 0, k / np.where(kmag > 0, kmag, 1.0)[:, None], np.array([1.0, 0.0]))
        c, d = self.long_wave.coefficients(n)
        l2 = inertia_lengths(c, d)
        from grainmech.runtime.mechanics.dispersion import KG_PER_M3

        k2 = kmag[:, None] ** 2
        return np.sqrt(c * k2 / (self.rho_bar * KG_PER_M3 * (1.0 + l2 * k2)))

    def to_dict(self) -> dict:
        return {"model": "inertia_gradient_longwave", "determined": list(self.determined), "fitted": [],
                "rule": "rho_bar (1 + l^2 k^2) omega^2 = c k^2 per acoustic branch, l^2 = -d/c where d < 0",
                "rho_bar": self.rho_bar}


@dataclass(frozen=True)
class OpticalInertiaGradient:
    """``inertia_gradient_optical`` (module docstring): the determined acoustic inertia gradient ``acoustic`` (a
    :class:`LongWaveInertiaGradient`) and the stabilised optical branch ``optical`` (an
    :class:`.optical_hfh.HFHOptical`), two fields uncoupled at the order of their expansions."""

    acoustic: LongWaveInertiaGradient
    optical: object
    fitted: tuple = ()
    stable: bool = True     # both parts positive by construction

    @property
    def determined(self) -> tuple:
        return tuple(self.acoustic.determined) + tuple(self.optical.determined)

    def omega(self, wavevectors) -> np.ndarray:
        """``omega`` [m, 2] rad/s, the acoustic pair (:meth:`LongWaveInertiaGradient.omega`)."""
        return self.acoustic.omega(wavevectors)

    def branches(self, wavevectors) -> tuple[np.ndarray, np.ndarray]:
        """``(omega [m, nb] ascending, unit modes [m, nb, nb])``: the acoustic branches (the first rows of a mode:
        the displacement, ``dim`` of them) and the ``g`` optical ones (the other rows, the optical amplitudes)."""
        ac = self.acoustic.omega(wavevectors)
        wo, Y = self.optical.branches(wavevectors)
        m, na, g = ac.shape[0], ac.shape[1], wo.shape[1]
        w = np.column_stack([ac, wo])
        modes = np.zeros((m, na + g, na + g))
        modes[:, :na, :na] = np.eye(na)
        modes[:, na:, na:] = Y
        order = np.argsort(w, axis=1, kind="stable")
        return np.take_along_axis(w, order, axis=1), np.take_along_axis(modes, order[:, None, :], axis=2)

    def to_dict(self) -> dict:
        return {"model": "inertia_gradient_optical", "determined": list(self.determined), "fitted": [],
                "acoustic": self.acoustic.to_dict(), "optical": self.optical.to_dict()}


@dataclass(frozen=True)
class Validity:
    """Where a model follows the discrete acoustic branches within ``tol`` (relative frequency error).

    ``k`` 1/mm (NaN when even the first sampled ``|k|`` misses), ``omega`` rad/s (the discrete
    frequency of the upper acoustic branch there), ``wavelength_d`` = 2 pi / (k d) with ``d``
    the mean grain diameter; ``whole_range`` True when the model never left the tolerance.
    """

    tol: float
    k: float
    omega: float
    wavelength_d: float
    whole_range: bool

    def to_dict(self) -> dict:
        """JSON-ready: where the model misses even the first ``|k|`` (NaN), ``k_per_mm``, ``omega_rad_s`` and
        ``wavelength_in_diameters`` are null and ``null`` says why (docs/conventions.md, "JSON")."""
        if self.k != self.k:
            return {"tol": self.tol, "k_per_mm": None, "omega_rad_s": None, "wavelength_in_diameters": None,
                    "whole_range": self.whole_range, "null": MISSED_REASON}
        return {"tol": self.tol, "k_per_mm": self.k, "omega_rad_s": self.omega, "wavelength_in_diameters": self.wavelength_d,
                "whole_range": self.whole_range}


#: Why a validity range is null in the JSON document.
MISSED_REASON = "the model misses the tolerance even at the first sampled |k| > 0: no range of validity"


def shares_entry(shares: np.ndarray) -> dict:
    """``{"shares": [...]}`` with the undefined L and T shares at k = 0 as null, and ``shares_null`` saying why."""
    from grainmech.runtime.mechanics.dispersion import SHARES_NULL_REASON, shares_doc

    doc = shares_doc(shares)
    return {"shares": doc["values"], **({"shares_null": SHARES_NULL_REASON} if "null" in doc else {})}


def validity(k_mag: np.ndarray, omega_discrete: np.ndarray, omega_model: np.ndarray, tol: float,
             diameter: float, n_acoustic: int = 2) -> Validity:
    """Validity of a model along one line: ``k_mag`` [m] ascending 1/mm, ``omega_*`` [m, >= 1] rad/s, their
    first ``n_acoustic`` columns compared one to one (the acoustic branches: 2 for disks, 3 for spheres; or one
    branch, the lowest optical one of :mod:`.optical`); the frequency reported is the last compared column's."""
    k_mag = np.asarray(k_mag, dtype=float)
    wd = np.asarray(omega_discrete, dtype=float)[:, :n_acoustic]
    wm = np.asarray(omega_model, dtype=float)[:, :n_acoustic]
    ok_k = k_mag > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        err = np.max(np.abs(wm - wd) / wd, axis=1)
    bad = ok_k & ~(err <= tol)                     # NaN (no propagating wave) counts as a miss
    idx = np.flatnonzero(ok_k)
    first_bad = np.flatnonzero(bad)
    if first_bad.size == 0:
        last = idx[-1]
        whole = True
    else:
        good = idx[idx < first_bad[0]]
        if good.size == 0:
            return Validity(tol, float("nan"), float("nan"), float("nan"), False)
        last = good[-1]
        whole = False
    kk = float(k_mag[last])
    return Validity(tol, kk, float(wd[last, -1]), float(2 * np.pi / (kk * diameter)), whole)


#: where the gradient model's A and the micromorphic model's C^m, A come from
A_SOURCES = ("longwave", "paper", "periodic")
MICRO_SOURCES = ("paper", "periodic")


def study(assembly, *, k_n, k_s, k_ns=0.0, G=0.0, rho=2650.0, directions_deg=(0.0, 90.0), k_max=None, n_k=32,
          n_branches=6, models=CONSTANT_MODELS, A_from="longwave", micro_from="paper", tolerances=(0.01, 0.05),
          method="auto") -> dict:
    """Discrete branches, continuum branches and validity ranges of ``assembly`` along ``directions_deg``.

    ``k_max`` 1/mm (default: along each direction the boundary of the cell's first Brillouin zone,
    ``bloch_subspace.zone_boundary``; beyond it a cell's branches are folded, so a continuum, whose
    branches are not, would be compared with folded ones); ``n_k`` wave vectors per direction from 0.
    A ``k_max`` past the zone boundary in every direction adds a warning to the result's ``warnings``.  C^M is the periodic one (the exact
    k -> 0 limit on touching contacts); the gradient model's A is ``A_from`` ('longwave': the
    effective A of the plane-wave fit of the expansion's d(n); 'paper' / 'periodic': identify's);
    the micromorphic model's C^m and A are identify's in the ``micro_from`` mode.
    ``method`` is the eigensolver of the discrete branches, passed to ``dispersion`` (one of its
    ``METHODS``; each direction's entry names the one used).
    Returns a JSON-ready dict (numbers in the units of each field's name).
    """
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system, direction, dispersion, micro_inertia
    from grainmech.runtime.mechanics.identify import identify, periodic_C_M
    from grainmech.runtime.mechanics.longwave import long_wave

    from grainmech.runtime.mechanics.dispersion import METHODS

    if getattr(assembly, "dim", 2) == 3:
        raise ValueError(f"wave_models.study compares the continua of disk assemblies (2-D); {getattr(assembly, 'name', '')!r} "
                         "is a 3-D assembly (spheres): use wave_models_3d.study_3d")
    if method not in METHODS:
        raise ValueError(f"unknown dispersion method {method!r}; expected one of {', '.join(METHODS)}")
    for m in models:
        if m not in MODELS:
            raise ValueError(f"unknown model {m!r}; expected some of {', '.join(MODELS)}")
    if A_from not in A_SOURCES:
        raise ValueError(f"unknown A source {A_from!r}; expected one of {', '.join(A_SOURCES)}")
    if micro_from not in MICRO_SOURCES:
        raise ValueError(f"the micromorphic model needs C^m, which the long waves do not identify; micro_from must "
                         f"be one of {', '.join(MICRO_SOURCES)}, got {micro_from!r}")
    bs = bloch_system(assembly, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, rho=rho)
    d_mean = float(2 * np.mean(bs.system.radii[bs.system.load_bearing]))
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary

    b_rec = reciprocal(bs.cell)
    zones = {float(a): zone_boundary(b_rec, (np.cos(np.deg2rad(a)), np.sin(np.deg2rad(a)))) for a in directions_deg}
    rho_bar = bs.mean_density / KG_PER_M3
    consts = dict(k_n=k_n, k_s=k_s, k_ns=k_ns, G=G)
    C_M = periodic_C_M(bs)       # the periodic factor, shared with the long waves and the Cosserat condensation
    lw = long_wave(None, bloch=bs, **consts)
    th = np.linspace(0.0, np.pi, 73)[:-1]
    c, d = lw.coefficients(th)
    fit = wc.fit_plane_wave_part(lw.christoffel(th), d, th)
    A_of = {"longwave": effective_A(fit.values)}
    need_paper = (A_from == "paper") or ("micromorphic" in models and micro_from == "paper")
    need_periodic = (A_from == "periodic") or ("micromorphic" in models and micro_from == "periodic")
    micro = {}
    for bc, needed in (("paper", need_paper), ("periodic", need_periodic)):
        if needed:
            ident = identify(assembly, bc=bc, tensors=("C_m", "A"), **consts)
            A_of[bc] = ident.A
            micro[bc] = ident.C_m
    ell2 = micro_inertia(bs)
    per_model = {"cauchy": {"C_M": C_M}, "gradient": {"C_M": C_M, "A": A_of[A_from]},
                 "micromorphic": {"C_M": C_M, "C_m": micro.get(micro_from), "A": A_of.get(micro_from), "ell2": ell2}}
    out = {"assembly": getattr(assembly, "name", "assembly"), "units": {"k": "1/mm", "omega": "rad/s", "c": "GPa",
                                                                        "d": "kN", "rho_bar": "kg/m^3", "ell2": "mm^2"},
           "rho": rho, "rho_bar": rho_bar, "mean_diameter_mm": d_mean, "ell2": ell2,
           "k_max": None if k_max is None else float(k_max),
           "k_max_rule": "the first Brillouin zone of the cell along each direction" if k_max is None else "given",
           "constants": {"C_M": "periodic", "A (gradient)": A_from, "C_m, A (micromorphic)": micro_from},
           "long_wave": {"angles_deg": np.rad2deg(th).tolist(), "c": c.tolist(), "d": d.tolist(),
                         "plane_wave_fit": fit.to_dict(), "diagnostics": lw.diagnostics},
           "directions": []}
    folded = [a for a, z in zones.items() if k_max is not None and k_max > z * (1 + 1e-9)]
    out["warnings"] = ([f"k_max = {k_max:g}/mm passes the first Brillouin zone of the cell along every direction "
                        "(boundary " + ", ".join(f"{z:.4g}/mm at {a:g} deg" for a, z in zones.items()) + "): "
                        "beyond it the discrete branches are folded, and every validity range compares the "
                        "continua with folded branches"] if folded and len(folded) == len(zones) else [])
    fitted = {}
    if "inertia_gradient" in models:
        fitted["inertia_gradient"] = fit_model(bs, C_M, lw, zones_of=lambda a: zone_boundary(b_rec, _unit(a)),
                                               k_max=k_max, n_k=n_k, method=method, k_n=k_n, k_s=k_s,
                                               diameter=d_mean)
    if "relaxed_micromorphic" in models:
        fitted["relaxed_micromorphic"] = fit_model(bs, C_M, lw, zones_of=lambda a: zone_boundary(b_rec, _unit(a)),
                                                   k_max=k_max, n_k=n_k, method=method, k_n=k_n, k_s=k_s,
                                                   diameter=d_mean, model="relaxed_micromorphic", k_ns=k_ns, G=G)
    if "inertia_gradient_longwave" in models:
        fitted["inertia_gradient_longwave"] = LongWaveInertiaGradient(lw, rho_bar)
    refused = {}
    if "inertia_gradient_optical" in models:
        from grainmech.runtime.mechanics.optical_hfh import HFHOptical

        try:
            fitted["inertia_gradient_optical"] = OpticalInertiaGradient(LongWaveInertiaGradient(lw, rho_bar),
                                                                         HFHOptical.from_bloch(bs))
        except ValueError as e:
            refused["inertia_gradient_optical"] = str(e)
    if "cosserat" in models:
        from grainmech.runtime.mechanics.cosserat import identify_cosserat

        try:
            fitted["cosserat"] = identify_cosserat(bloch=bs, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G)
        except ValueError as e:
            refused["cosserat"] = str(e)
    out["training_directions_deg"] = list(TRAINING_DEG) if set(FITTED_MODELS) & set(models) else []
    if fitted or refused:
        # the identified constants of the models that are not plain tensors, with what was determined and fitted
        out["identified"] = {**{m: c.to_dict() for m, c in fitted.items()}, **{m: {"refused": why} for m, why in refused.items()}}
    for ang in directions_deg:
        km = zones[float(ang)] if k_max is None else float(k_max)
        kv = direction(float(ang), km, int(n_k))
        kmag = np.hypot(kv[:, 0], kv[:, 1])
        disc, acoustic, overlap = followed_line(bs, kv, kmag, n_branches=n_branches, method=method, k_n=k_n, k_s=k_s)
        entry = {"angle_deg": float(ang), "k_max": km, "zone_boundary": zones[float(ang)],
                 "method": disc.diagnostics["method"], "k": kmag.tolist(),
                 "omega": disc.omega[:, :n_branches].tolist(),
                 "labels": list(disc.labels[:n_branches]), **shares_entry(disc.shares[:, :n_branches]),
                 "acoustic_followed": overlap is not None,
                 "acoustic_min_overlap": None if overlap is None else float(np.min(overlap)),
                 "acoustic_omega": acoustic.tolist(), "models": {}}
        if overlap is None:
            entry["acoustic_note"] = FOLLOW_NOTE
        for m in models:
            entry["models"][m] = model_entry(m, per_model.get(m), fitted.get(m), refused.get(m), kv, kmag, acoustic,
                                             rho_bar, tolerances, d_mean, float(ang))
        # beside the acoustic validity: the lowest optical branch, followed from its k = 0 mode (optical.py)
        lowest = optical.discrete_optical(disc, bs.mass, kmag)
        entry["optical"] = {"discrete": optical.discrete_entry(lowest), "models": {m: optical.line_entry(
            m, per_model.get(m), fitted.get(m), refused.get(m), kv, kmag, rho_bar, lowest, tolerances, d_mean,
            training=m in FITTED_MODELS and training_direction(float(ang))) for m in models}}
        out["directions"].append(entry)
    return out


#: why the acoustic branches of a line are the two lowest, not followed
FOLLOW_NOTE = ("the modes were not kept (too many DOFs times wave vectors), so the acoustic branches are the two "
               "lowest sorted ones; a crossing with an optical branch is then measured as a model error")
#: why a fitted model is not judged along one of its training directions
TRAINING_REASON = "a training direction of the fit: a fitted model is judged only on directions it never saw"


def _unit(angle_deg: float) -> tuple[float, float]:
    t = np.deg2rad(float(angle_deg))
    return (float(np.cos(t)), float(np.sin(t)))


def followed_line(bs, kv, kmag, *, n_branches, method, k_n, k_s):
    """``(Dispersion, acoustic omega [m, 2], min overlap [2] or None)`` along one line of wave vectors: the
    discrete branches (at least ``FOLLOW_BRANCHES``) and the acoustic pair followed by its modes."""
    from grainmech.runtime.mechanics import branches
    from grainmech.runtime.mechanics.dispersion import MODES_LIMIT, dispersion

    nb = min(max(int(n_branches), FOLLOW_BRANCHES), bs.n_dofs)
    keep = kv.shape[0] * bs.n_dofs * nb <= MODES_LIMIT * 8
    disc = dispersion(None, kv, bloch=bs, n_branches=nb, k_n=k_n, k_s=k_s, return_modes=keep, method=method)
    if disc.modes is None or bs.n_acoustic != 2:
        return disc, disc.omega[:, :2], None
    acoustic, overlap = branches.acoustic_branches(disc.omega, disc.modes, bs.mass, bs.kind, kmag)
    return disc, acoustic, overlap


def fit_model(bs, C_M, lw, *, zones_of, k_max, n_k, method, k_n, k_s, diameter, model="inertia_gradient",
              k_ns=0.0, G=0.0):
    """The inertia-gradient (or relaxed micromorphic) model fitted on the lines ``TRAINING_DEG`` (points with
    wavelength at least ``FIT_MIN_WAVELENGTH`` diameters), with the exact long-wave ``d`` imposed (and for the
    relaxed micromorphic model the discrete k = 0 optical cut-offs)."""
    from grainmech.runtime.mechanics import inertia_gradient as ig
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3, direction

    ks, ws = [], []
    for ang in TRAINING_DEG:
        km = zones_of(ang) if k_max is None else float(k_max)
        kv = direction(ang, km, int(n_k))
        kmag = np.hypot(kv[:, 0], kv[:, 1])
        _, acoustic, _ = followed_line(bs, kv, kmag, n_branches=2, method=method, k_n=k_n, k_s=k_s)
        with np.errstate(divide="ignore"):
            keep = (kmag > 0) & (2 * np.pi / (kmag * diameter) >= FIT_MIN_WAVELENGTH)
        ks.append(kv[keep])
        ws.append(acoustic[keep])
    _, d = lw.coefficients(ig.d_directions())
    if model == "relaxed_micromorphic":
        from dataclasses import replace

        from grainmech.runtime.mechanics import relaxed_micromorphic as rm

        cut = rm.discrete_cutoffs(bs, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, method=method,
                                  above=float(np.max(np.vstack(ws))))
        fitted = rm.fit_relaxed_micromorphic(C_M, bs.mean_density / KG_PER_M3, d, cut["omega"], np.vstack(ks),
                                             np.vstack(ws), diameter=diameter)
        fit = dict(fitted.fit, training_directions_deg=list(TRAINING_DEG), fit_min_wavelength_d=FIT_MIN_WAVELENGTH,
                   cutoff_overlaps=cut["weights"].tolist(), cutoffs_above_rad_s=cut["above"], k0_spectrum_rad_s=cut["spectrum"].tolist(),
                   k0_spectrum_overlaps=cut["spectrum_weights"].tolist())
        return replace(fitted, fit=fit)
    model = ig.fit_inertia_gradient(C_M, bs.mean_density / KG_PER_M3, d, np.vstack(ks), np.vstack(ws), diameter=diameter)
    fit = dict(model.fit, training_directions_deg=list(TRAINING_DEG), fit_min_wavelength_d=FIT_MIN_WAVELENGTH)
    return ig.InertiaGradient(model.C_M, model.A, model.L, model.J, model.rho_bar, fit=fit)


def constants_stable(model: str, constants: dict) -> bool:
    """Energy positive (C^M positive definite; A, C^m positive semi-definite where the model has them)."""
    from grainmech.runtime.mechanics.definite import positive_definite, positive_semidefinite

    return positive_definite(constants["C_M"]) and all(
        positive_semidefinite(constants[name]) for name in {"gradient": ("A",), "micromorphic": ("C_m", "A")}.get(model, ()))


def model_acoustic(model: str, constants, fitted, kv, kmag, rho_bar):
    """``(omega [m, nb] all branches (NaN where omega^2 < 0), acoustic pair [m, 2])`` of a model on a line."""
    if model in CONSTANT_MODELS:
        return model_omega(model, constants, kv, rho_bar), model_omega(model, constants, kv, rho_bar, acoustic_only=True)
    if model in ("inertia_gradient", "inertia_gradient_longwave"):
        w = fitted.omega(kv)
        return w, w
    if model == "inertia_gradient_optical":
        return fitted.branches(kv)[0], fitted.omega(kv)
    if model == "relaxed_micromorphic":
        return fitted.branches(kv)[0], fitted.omega(kv)
    from grainmech.runtime.mechanics import branches
    from grainmech.runtime.mechanics.cosserat import cosserat_omega

    w, V = cosserat_omega(fitted, kv)
    return w, branches.model_pair(w, V, kmag)


def training_direction(angle: float) -> bool:
    """Whether ``angle`` (deg) is one of ``TRAINING_DEG`` (modulo 180 deg: ``k`` and ``-k`` are one line)."""
    return any(abs(((angle - t) + 90.0) % 180.0 - 90.0) < 1e-9 for t in TRAINING_DEG)


def model_entry(model, constants, fitted, refused, kv, kmag, acoustic, rho_bar, tolerances, d_mean, angle):
    """One model's JSON entry along one line: branches, ``stable``, validity (or why there is none)."""
    if refused is not None:
        return {"stable": False, "refused": refused, "omega": None, "validity": None}
    w, pair = model_acoustic(model, constants, fitted, kv, kmag, rho_bar)
    if model in CONSTANT_MODELS:
        stable = constants_stable(model, constants)
    else:
        stable = bool(fitted.stable)
    entry = {"stable": stable, "omega": np.where(np.isfinite(w), w, None).tolist()}
    if model in FITTED_MODELS:
        entry["determined"] = list(fitted.determined)
        entry["fitted"] = list(fitted.fitted)
        if training_direction(angle):
            return dict(entry, validity=None, null=TRAINING_REASON)
    if model in DETERMINED_MODELS:
        entry["determined"] = list(fitted.determined)
        entry["fitted"] = list(fitted.fitted)
    entry["validity"] = [validity(kmag, acoustic, pair, t, d_mean).to_dict() for t in tolerances]
    return entry
