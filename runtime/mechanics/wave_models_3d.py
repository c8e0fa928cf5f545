"""Continua beside the Bloch branches of sphere assemblies (3-D), and the range where each follows them.

The 3-D sibling of :mod:`grainmech.runtime.mechanics.wave_models` (docs/dispersion.md, "3-D: sphere
assemblies").  Models:

* ``cauchy``: the periodic ``C^M`` [6, 6] (Voigt order ``11, 22, 33, 23, 13, 12`` with engineering
  shears, conventions "3-D discrete model"), plane waves ``u = a exp(i k.x)`` with the Christoffel
  matrix ``Gamma_ik(k) = C_ijkl k_j k_l``: ``rho_bar omega^2 a = Gamma(k) a``, three branches.
* ``inertia_gradient_longwave``: per acoustic branch ``b`` along ``n``,
  ``rho_bar (1 + l_b^2 k^2) omega^2 = c_b k^2`` with ``c_b``, ``d_b`` the exact long-wave coefficients
  (:mod:`grainmech.runtime.mechanics.longwave`) and ``l_b^2 = -d_b / c_b`` where ``d_b < 0`` (else 0);
  the static fourth-order term ``Lambda = 0``.  Its expansion ``rho_bar omega^2 = c k^2 - c l^2 k^4 + ...``
  has the assembly's ``d`` where the assembly softens; every constant is determined (none fitted),
  and it is stable by construction (``c > 0``, ``l^2 >= 0``: positive energy and inertia).
* ``inertia_gradient_optical``: ``inertia_gradient_longwave`` and the ``g`` lowest optical branches of a
  ``g``-fold cut-off with their exact ``k = 0`` frequency and curvature, the falling part as an inertia gradient
  (:mod:`grainmech.runtime.mechanics.optical_hfh`; the cubic crystals' rotations are 3- and 6-fold); every
  constant determined.  With it each line has an ``optical`` entry: the assembly's lowest optical branch followed
  from its ``k = 0`` mode and the model's, as in 2-D (:mod:`grainmech.runtime.mechanics.optical`).
* ``cosserat``: the spheres' rotations as a micro-rotation [3] (:mod:`grainmech.runtime.mechanics.cosserat_3d`,
  every constant determined by condensation, ``C`` and ``F`` by least squares on the condensed orders; refused by
  name where its energy is indefinite).  Its six branches are the entry's ``omega``; the three acoustic ones,
  picked by their displacement share at the first ``|k| > 0`` and followed by their modes, are judged.

The models of the plane (``gradient``, ``micromorphic``, the fitted ``inertia_gradient``,
``relaxed_micromorphic``) are written for disks (generated/dispersion_2d.py and the modules beside it) and
refuse spheres by name.

Validity (:func:`wave_models.validity` with three branches): along a line from ``k = 0`` the last
``|k|`` before the first relative frequency error above the tolerance on any of the three acoustic
branches, these followed by their modes (:mod:`grainmech.runtime.mechanics.branches`), the basis of each
exactly degenerate level first aligned with the previous wave vector's modes (:func:`align_degenerate`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from grainmech.runtime.mechanics.wave_models import shares_entry, validity

MODELS_3D = ("cauchy", "inertia_gradient_longwave", "inertia_gradient_optical", "cosserat")
#: the models of a study when none are named (the optical one needs the dense k = 0 spectrum, optical_hfh)
DEFAULT_MODELS_3D = ("cauchy", "inertia_gradient_longwave")
#: the models of the plane and why they are not built for spheres
PLANE_ONLY = {
    "gradient": "its A is the 8x8 plane strain-gradient tensor of generated/dispersion_2d.py",
    "micromorphic": "its C^m, A and micro-inertia are those of disks (generated/dispersion_2d.py)",
    "inertia_gradient": "the fitted inertia gradient has the plane tensors L, J of inertia_gradient.py; "
                        "for spheres use inertia_gradient_longwave",
    "relaxed_micromorphic": "its micro-distortion has the plane's four components",
}
#: the 13 symmetry axes of the cube (3 four-fold <100>, 6 two-fold <110>, 4 three-fold <111>) and three general
#: directions, so a packing (no symmetry) is judged off the axes too
CUBE_AXES = ((1, 0, 0), (0, 1, 0), (0, 0, 1),
             (1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1),
             (1, 1, 1), (1, 1, -1), (1, -1, 1), (-1, 1, 1))
GENERAL_DIRECTIONS = ((1, 2, 3), (3, -1, 2), (-2, 1, 4))
DIRECTIONS_3D = CUBE_AXES + GENERAL_DIRECTIONS
#: default directions of ``grainmech dispersion`` on spheres: one axis of each kind
DEFAULT_DIRECTIONS = ((1, 0, 0), (1, 1, 0), (1, 1, 1))
#: discrete branches computed on each line, so that the followed acoustic branches stay among them: twice the
#: disks' 12, since a conventional cubic cell folds the acoustic branches into triples (fcc's longitudinal branch
#: along [111] is the 15th sorted one near its zone boundary)
FOLLOW_BRANCHES = 24


@dataclass(frozen=True)
class LongWaveInertiaGradient3D:
    """``inertia_gradient_longwave`` of spheres at any wave vectors: ``long_wave`` a
    :class:`grainmech.runtime.mechanics.longwave.LongWave` of spheres, ``rho_bar`` kg/m^3."""

    long_wave: object
    rho_bar: float
    determined: tuple = ("c(n), d(n) (exact long waves)", "l^2(n) = -d/c where d < 0, else 0", "rho_bar")

    def omega(self, wavevectors) -> np.ndarray:
        """``omega`` [m, 3] rad/s at ``wavevectors`` [m, 3] 1/mm, the branches by ascending ``c`` of each one's
        direction (at ``k = 0`` all three are 0)."""
        from grainmech.runtime.mechanics.dispersion import KG_PER_M3

        k = np.asarray(wavevectors, dtype=float)
        kmag = np.linalg.norm(k, axis=1)
        n = np.where(kmag[:, None] > 0, k / np.where(kmag > 0, kmag, 1.0)[:, None], np.array([1.0, 0.0, 0.0]))
        c, d = self.long_wave.coefficients(n)
        k2 = kmag[:, None] ** 2
        return np.sqrt(c * k2 / (self.rho_bar * KG_PER_M3 * (1.0 + inertia_lengths(c, d) * k2)))

    def to_dict(self) -> dict:
        return {"model": "inertia_gradient_longwave", "determined": list(self.determined), "fitted": [],
                "rho_bar": self.rho_bar}


def refuse_plane_models(models, name: str) -> None:
    """A ValueError naming the first model of ``models`` that is not built for spheres (or is unknown)."""
    for m in models:
        if m in PLANE_ONLY:
            raise ValueError(f"model {m!r} is 2-D only ({PLANE_ONLY[m]}); {name!r} is a 3-D assembly (spheres), "
                             f"whose models are {', '.join(MODELS_3D)}")
        if m not in MODELS_3D:
            raise ValueError(f"unknown model {m!r}; for a 3-D assembly expected some of {', '.join(MODELS_3D)}")


def strain_operator(k: np.ndarray) -> np.ndarray:
    """``P(k)`` [m, 6, 3]: the Voigt strain ``lambda = P a`` of the gradient ``k a^T`` (``e_ij = (k_i a_j + k_j a_i)/2``,
    ``lambda = (e11, e22, e33, 2 e23, 2 e13, 2 e12)``) for wave vectors or directions ``k`` [m, 3]."""
    k = np.atleast_2d(np.asarray(k, dtype=float))
    P = np.zeros((k.shape[0], 6, 3))
    for r in range(3):
        P[:, r, r] = k[:, r]
    for r, (i, j) in zip((3, 4, 5), ((1, 2), (0, 2), (0, 1))):
        P[:, r, i] = k[:, j]
        P[:, r, j] = k[:, i]
    return P


def christoffel(C_M: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``Gamma(k) = P(k)^T C^M P(k)`` [m, 3, 3], i.e. ``Gamma_ik = C_ijkl k_j k_l`` (GPa for unit ``k``)."""
    C = np.asarray(C_M, dtype=float)
    if C.shape != (6, 6):
        raise ValueError(f"C^M of spheres is [6, 6] (Voigt), got shape {list(C.shape)}")
    P = strain_operator(k)
    return np.einsum("mri,rs,msj->mij", P, C, P)


def cauchy_omega(C_M: np.ndarray, wavevectors: np.ndarray, rho_bar_kg_m3: float) -> np.ndarray:
    """The three Cauchy branches ``omega`` [m, 3] rad/s ascending at ``wavevectors`` [m, 3] (1/mm), ``C_M`` GPa;
    NaN where ``omega^2 < 0`` (a C^M that is not positive definite)."""
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3

    w2 = np.linalg.eigvalsh(christoffel(C_M, wavevectors)) / (rho_bar_kg_m3 * KG_PER_M3)
    with np.errstate(invalid="ignore"):
        return np.where(w2 >= 0, np.sqrt(np.abs(w2)), np.nan)


def inertia_lengths(c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``l^2`` [..., 3] mm^2 of the long-wave inertia gradient: ``-d/c`` where ``d < 0``, else 0 (``c > 0``)."""
    c, d = np.asarray(c, dtype=float), np.asarray(d, dtype=float)
    if not np.all(c > 0):
        raise ValueError("the long-wave inertia gradient needs c > 0 on every acoustic branch (a positive "
                         f"definite Christoffel matrix); got min c = {float(np.min(c)):.3g} GPa")
    return np.where(d < 0, -d / c, 0.0)


def inertia_gradient_omega(c: np.ndarray, l2: np.ndarray, k_mag: np.ndarray, rho_bar_kg_m3: float) -> np.ndarray:
    """``omega`` [m, 3] rad/s of ``rho_bar (1 + l^2 k^2) omega^2 = c k^2`` along one direction (``c`` [3] GPa,
    ``l2`` [3] mm^2, ``k_mag`` [m] 1/mm), each branch keeping its long-wave identity (not re-sorted)."""
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3

    k2 = np.asarray(k_mag, dtype=float)[:, None] ** 2
    return np.sqrt(np.asarray(c)[None, :] * k2 / (rho_bar_kg_m3 * KG_PER_M3 * (1.0 + np.asarray(l2)[None, :] * k2)))


def reciprocal_3d(cell: np.ndarray) -> np.ndarray:
    """[3, 3] reciprocal basis, columns ``b_j`` with ``a_i . b_j = 2 pi delta_ij``."""
    return 2.0 * np.pi * np.linalg.inv(np.asarray(cell, dtype=float)).T


def zone_boundary_3d(cell: np.ndarray, n) -> float:
    """Distance (1/mm) from ``k = 0`` to the boundary of the cell's first Brillouin zone along ``n`` [3]: the
    smallest ``|G|^2 / (2 n.G)`` over ``n.G > 0``, ``G = i b1 + j b2 + k b3`` with ``|i|, |j|, |k| <= 2`` (every
    face of the zone of a cell whose basis is near orthogonal, as the cubic cells of the crystals and packings)."""
    n = np.asarray(n, dtype=float)
    n = n / np.linalg.norm(n)
    b = reciprocal_3d(cell)
    r = np.arange(-2, 3)
    ijk = np.array(np.meshgrid(r, r, r, indexing="ij")).reshape(3, -1).T
    ijk = ijk[np.any(ijk != 0, axis=1)]
    G = ijk @ b.T
    ng = G @ n
    pos = ng > 1e-12 * np.linalg.norm(G, axis=1)
    return float(np.min(np.sum(G[pos] ** 2, axis=1) / (2.0 * ng[pos])))


#: eigenvalues ``omega^2`` closer than this (relative to the largest at the wave vector) are one degenerate level
#: for :func:`align_degenerate`: a cubic crystal's equal pairs and triples differ by round-off (~1e-15)
DEGENERATE_RTOL = 1e-9


def align_degenerate(omega: np.ndarray, modes: np.ndarray, mass: np.ndarray, start: int) -> np.ndarray:
    """The modes [m, nd, nb] with the basis of every degenerate level rotated, from ``start`` outwards, to follow
    the modes of the previous wave vector as closely as possible.

    On a level of multiplicity ``g`` (a cubic crystal's transverse pair along a cube axis, its folded triples
    along a body diagonal) ``eigh`` returns an arbitrary orthonormal basis, and following branches by overlap from
    it can jump.  Any unitary rotation ``P Q`` of the level's modes ``P`` [nd, g] is again a set of eigenvectors of
    the same frequency; with ``C = P^H M U_prev`` restricted to the ``g`` previous modes it overlaps most, the polar
    factor ``Q = W V^H`` of ``C = W S V^H`` makes ``(P Q)^H M U_sel = V S V^H`` Hermitian positive: the rotated basis
    is the one nearest to the previous modes.  Frequencies do not change; only the basis of exactly degenerate
    levels does, so non-degenerate branches are followed exactly as before."""
    modes = np.array(modes, copy=True)
    omega = np.asarray(omega)
    m = modes.shape[0]
    mass = np.asarray(mass, dtype=float)
    for step in (1, -1):
        i = start
        while 0 <= i + step < m:
            j = i + step
            lam = omega[j] ** 2
            tol = DEGENERATE_RTOL * max(float(np.max(lam)), 1e-300)
            a = 0
            while a < lam.size:
                b = a + 1
                while b < lam.size and lam[b] - lam[a] <= tol:
                    b += 1
                if b - a > 1:
                    P = modes[j][:, a:b]
                    C = P.conj().T @ (mass[:, None] * modes[i])          # [g, nb]
                    sel = np.sort(np.argsort(-np.sum(np.abs(C) ** 2, axis=0), kind="stable")[: b - a])
                    W, _, Vh = np.linalg.svd(C[:, sel])
                    modes[j][:, a:b] = P @ (W @ Vh)
                a = b
            i = j
    return modes


def followed_line(bs, kv, kmag, *, n_branches, method, k_n=None, k_s=None):
    """``(Dispersion, acoustic omega [m, 3], min overlap [3] or None)`` along one line: the discrete branches (at
    least ``FOLLOW_BRANCHES``) and the three acoustic ones followed by their modes."""
    from grainmech.runtime.mechanics import branches
    from grainmech.runtime.mechanics.dispersion import DENSE_LIMIT, MODES_LIMIT, dispersion

    dense = method == "dense" or (method == "auto" and bs.n_dofs <= DENSE_LIMIT)
    # shift-invert Arnoldi finds at most n_dofs - 3 eigenpairs (dispersion)
    nb = min(max(int(n_branches), FOLLOW_BRANCHES), bs.n_dofs if dense else bs.n_dofs - 3)
    keep = kv.shape[0] * bs.n_dofs * nb <= MODES_LIMIT * 8
    disc = dispersion(None, kv, bloch=bs, n_branches=nb, k_n=k_n, k_s=k_s, return_modes=keep, method=method)
    if disc.modes is None or bs.n_acoustic != 3:
        return disc, disc.omega[:, :3], None
    start, _ = branches.acoustic(disc.modes, bs.mass, bs.kind, kmag, 3, 3)
    modes = align_degenerate(disc.omega, disc.modes, bs.mass, start)
    acoustic, overlap = branches.acoustic_branches(disc.omega, modes, bs.mass, bs.kind, kmag, n_acoustic=3, dim=3)
    return disc, acoustic, overlap


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.any(v != 0):
        raise ValueError(f"a 3-D direction is a finite nonzero vector of three components, got {v.tolist()!r}")
    return v / np.linalg.norm(v)


def study_3d(assembly, *, k_n, k_s, G=0.0, G_t=None, rho=2650.0, directions=DEFAULT_DIRECTIONS, k_max=None, n_k=32,
             n_branches=6, models=DEFAULT_MODELS_3D, tolerances=(0.01, 0.05), method="auto") -> dict:
    """Discrete branches, continuum branches and validity ranges of a sphere assembly along ``directions`` [m, 3].

    ``k_max`` 1/mm (default: along each direction the boundary of the cell's first Brillouin zone); ``n_k`` wave
    vectors per direction from 0; ``method`` the eigensolver of the discrete branches ('auto', 'dense' or
    'sparse').  C^M is the periodic one; ``c``, ``d`` the exact long-wave ones.  Returns a JSON-ready dict.
    """
    from grainmech.runtime.mechanics.definite import positive_definite
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system, direction_3d
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.mechanics.longwave import long_wave

    t0 = time.perf_counter()
    name = getattr(assembly, "name", "assembly")
    if getattr(assembly, "dim", 2) != 3:
        raise ValueError(f"study_3d is for sphere assemblies (3-D); {name!r} is {getattr(assembly, 'dim', 2)}-D: use "
                         "wave_models.study")
    models = tuple(models)
    refuse_plane_models(models, name)
    if method not in ("auto", "dense", "sparse"):
        raise ValueError(f"unknown dispersion method {method!r} for spheres; expected 'auto', 'dense' or 'sparse' "
                         "('subspace' is for disks)")
    units = [_unit(v) for v in directions]
    if not units:
        raise ValueError("study_3d needs at least one direction")
    bs = bloch_system(assembly, k_n=k_n, k_s=k_s, G=G, G_t=G_t, rho=rho)
    d_mean = float(2 * np.mean(bs.system.radii[bs.system.load_bearing]))
    rho_bar = bs.mean_density / KG_PER_M3
    C_M = identify(assembly, bc="periodic", tensors=("C_M",), k_n=k_n, k_s=k_s, G=G, G_t=G_t).C_M
    lw = long_wave(None, bloch=bs, k_n=k_n, k_s=k_s, G=G, G_t=G_t)
    c_all, d_all = lw.coefficients(np.array(units))
    out = {"assembly": name, "dim": 3,
           "units": {"k": "1/mm", "omega": "rad/s", "c": "GPa", "d": "kN", "rho_bar": "kg/m^3", "l2": "mm^2"},
           "constants": {"k_n": k_n, "k_s": k_s, "G": G, "G_t": G if G_t is None else G_t, "C_M": "periodic",
                         "c, d": "exact long-wave expansion"},
           "rho": rho, "rho_bar": rho_bar, "mean_diameter_mm": d_mean, "C_M": np.asarray(C_M).tolist(),
           "k_max": None if k_max is None else float(k_max),
           "k_max_rule": "the first Brillouin zone of the cell along each direction" if k_max is None else "given",
           "long_wave": {"directions": [u.tolist() for u in units], "c": c_all.tolist(), "d": d_all.tolist(),
                         "christoffel_of_C_M": np.linalg.eigvalsh(christoffel(C_M, np.array(units))).tolist(),
                         "diagnostics": lw.diagnostics},
           "directions": [], "warnings": []}
    stable_c = bool(positive_definite(np.asarray(C_M)))
    optical_model, optical_refused = None, None
    if "inertia_gradient_optical" in models:
        from grainmech.runtime.mechanics.optical_hfh import HFHOptical
        from grainmech.runtime.mechanics.wave_models import OpticalInertiaGradient

        try:
            optical_model = OpticalInertiaGradient(LongWaveInertiaGradient3D(lw, rho_bar), HFHOptical.from_bloch(bs))
            out["identified"] = {"inertia_gradient_optical": optical_model.to_dict()}
        except ValueError as e:
            optical_refused = str(e)
            out["identified"] = {"inertia_gradient_optical": {"refused": optical_refused}}
    cosserat, cosserat_refused = None, None
    if "cosserat" in models:
        from grainmech.runtime.mechanics.cosserat_3d import identify_cosserat_3d

        try:
            cosserat = identify_cosserat_3d(bloch=bs, k_n=k_n, k_s=k_s)
            out.setdefault("identified", {})["cosserat"] = cosserat.to_dict()
        except ValueError as e:
            cosserat_refused = str(e)
            out.setdefault("identified", {})["cosserat"] = {"refused": cosserat_refused}
    zones = [zone_boundary_3d(bs.cell, u) for u in units]
    if k_max is not None and all(k_max > z * (1 + 1e-9) for z in zones):
        out["warnings"].append(f"k_max = {k_max:g}/mm passes the first Brillouin zone of the cell along every "
                               "direction: beyond it the discrete branches are folded, and every validity range "
                               "compares the continua with folded branches")
    for v, u, z, c, d in zip(directions, units, zones, c_all, d_all):
        km = z if k_max is None else float(k_max)
        kv = direction_3d(u, km, int(n_k))
        kmag = np.linalg.norm(kv, axis=1)
        disc, acoustic, overlap = followed_line(bs, kv, kmag, n_branches=n_branches, method=method, k_n=k_n, k_s=k_s)
        entry = {"direction": [float(x) for x in v], "unit": u.tolist(), "k_max": km, "zone_boundary": z,
                 "method": disc.diagnostics["method"], "k": kmag.tolist(),
                 "omega": disc.omega[:, :n_branches].tolist(), "labels": list(disc.labels[:n_branches]),
                 **shares_entry(disc.shares[:, :n_branches]),
                 "acoustic_followed": overlap is not None,
                 "acoustic_min_overlap": None if overlap is None else overlap.tolist(),
                 "acoustic_omega": acoustic.tolist(), "long_wave": {"c": c.tolist(), "d": d.tolist()}, "models": {}}
        if overlap is None:
            entry["acoustic_note"] = ("the modes were not kept (too many DOFs times wave vectors), so the acoustic "
                                      "branches are the three lowest sorted ones")
        for m in models:
            if m == "inertia_gradient_optical" and optical_refused is not None:
                entry["models"][m] = {"stable": False, "refused": optical_refused, "omega": None, "validity": None}
                continue
            if m == "cosserat":
                entry["models"][m] = cosserat_entry(cosserat, cosserat_refused, kv, kmag, acoustic, tolerances, d_mean)
                continue
            if m == "cauchy":
                w = cauchy_omega(C_M, kv, rho_bar)
                me = {"stable": stable_c, "determined": ["C_M (periodic)", "rho_bar"], "fitted": []}
            else:   # the long-wave inertia gradient, alone or as the acoustic part of the optical model
                l2 = inertia_lengths(c, d)
                w = inertia_gradient_omega(c, l2, kmag, rho_bar)
                determined = (list(optical_model.determined) if m == "inertia_gradient_optical"
                              else ["c(n), d(n) (exact long waves)", "rho_bar"])
                me = {"stable": True, "determined": determined, "fitted": [], "l2": l2.tolist()}
            me["omega"] = np.where(np.isfinite(w), w, None).tolist()
            me["validity"] = [validity(kmag, acoustic, w, t, d_mean, n_acoustic=3).to_dict() for t in tolerances]
            entry["models"][m] = me
        if "inertia_gradient_optical" in models:
            from grainmech.runtime.mechanics import optical

            lowest = optical.discrete_optical(disc, bs.mass, kmag)
            entry["optical"] = {"discrete": optical.discrete_entry(lowest), "models": {
                "inertia_gradient_optical": optical.line_entry(
                    "inertia_gradient_optical", None, optical_model, optical_refused, kv, kmag, rho_bar, lowest,
                    tolerances, d_mean, training=False)}}
        out["directions"].append(entry)
    out["seconds"] = time.perf_counter() - t0
    return out


def cosserat_entry(constants, refused, kv, kmag, acoustic, tolerances, d_mean) -> dict:
    """The ``cosserat`` model's JSON entry along one line: its six branches, ``stable``, and the validity of its
    three acoustic branches (:func:`.branches.model_pair`), or why it was refused."""
    if refused is not None:
        return {"stable": False, "refused": refused, "omega": None, "validity": None}
    from grainmech.runtime.mechanics import branches
    from grainmech.runtime.mechanics.cosserat_3d import cosserat_omega_3d

    w, V = cosserat_omega_3d(constants, kv)
    triple = branches.model_pair(w, V, kmag, n_acoustic=3)
    return {"stable": bool(constants.stable), "determined": list(constants.determined),
            "fitted": list(constants.fitted), "omega": w.tolist(),
            "validity": [validity(kmag, acoustic, triple, t, d_mean, n_acoustic=3).to_dict() for t in tolerances]}
