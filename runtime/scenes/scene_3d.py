"""Scenes of sphere (3-D) assemblies: the plan, the closed forms and the result header in 3-D.

A scene whose ``[assembly]`` is 3-D (builder ``"crystal"``, or a file whose centres are [n, 3])
runs the same chain as a 2-D one (conventions, "Three dimensions" and "3-D discrete model"):

* identification of ``C_M`` [6, 6], ``C_m`` [9, 9], ``A`` [27, 27] by
  ``grainmech.runtime.mechanics.identify`` (6 DOF per sphere; ``G_t`` the twisting stiffness,
  no ``k_ns``);
* the closed forms of eqs. (29)-(31) on the sphere with the measured fabric
  (:class:`~grainmech.runtime.mechanics.contacts.Fabric3D`): ``generated/closed_forms_3d.py``
  for the isotropic density ``xi = 1/(4 pi)``, ``generated/harmonics_3d.py`` with the measured
  spherical-harmonic coefficients (weighted by ``|l|^2``: C^M, C^m, A^u; by ``|l|^4``: A^g, the
  weights with which the closed forms reproduce the affine tensors exactly);
* the exact SO(3) Voigt / Reuss / Hill averages (``averaging.vrh``) and the least-squares
  inversion to ``K_n, K_s`` (C^M, C^m) and ``K_n^g, K_s^g, G, G_t`` (A) (``invert``).

The step names are those of :func:`grainmech.runtime.scenes.plan.plan`, so
:func:`grainmech.runtime.scenes.execute.run_scene` runs either plan.
"""

from __future__ import annotations

import numpy as np

from grainmech.runtime.scenes.plan import _invert_hill, closed_form_steps, experiment_steps, factorisation_step
from grainmech.runtime.scenes.schema import ContactsConfig, Scene, Step

#: units and matrix orders of a 3-D result (conventions, "Matrix forms in 3-D")
UNITS_3D = {"lengths": "mm", "k_n, k_s": "kN/mm", "G, G_t": "kN mm", "C_M": "GPa", "C_m": "GPa", "A": "kN"}
ORDERS_3D = {"C_M": "(11, 22, 33, 23, 13, 12) acting on (e11, e22, e33, 2 e23, 2 e13, 2 e12)",
             "C_m": "(11, 22, 33, 23, 13, 12, 32, 31, 21)",
             "A": "rows (ijk), columns (lmn): 111, 112, 113, 121, ..., 333 (row-major)"}


def G_t_of(c: ContactsConfig) -> float:
    """The twisting stiffness of a sphere contact: ``G_t`` of [contacts], default ``G``."""
    return c.G if c.G_t is None else c.G_t


def fmt_k_3d(c: ContactsConfig) -> str:
    return f"K_n = {c.k_n:g}, K_s = {c.k_s:g} kN/mm, G = {c.G:g}, G_t = {G_t_of(c):g} kN mm"


def module_label_3d(scene: Scene) -> str:
    return "generated/closed_forms_3d.py" if scene.density.kind == "isotropic" else "generated/harmonics_3d.py"


def closed_form_module_3d(scene: Scene):
    """The committed 3-D module of the scene's density (isotropic or measured; validated)."""
    if scene.density.kind == "isotropic":
        from grainmech.generated import closed_forms_3d as mod
    else:
        from grainmech.generated import harmonics_3d as mod
    return mod


def closed_forms_3d(scene: Scene, mod, fabric) -> dict[str, np.ndarray]:
    """Eqs. (29)-(31) on the sphere for the wanted tensors at the measured ``fabric`` (a Fabric3D).

    ``l = 1``, ``N_p = l2N_p`` for C^M, C^m and A^u, ``N_p = l4N_p`` for A^g; the measured density
    passes the coefficients weighted by ``|l|^2`` resp. ``|l|^4``.  Shapes [6, 6], [9, 9], [27, 27];
    ``A = A^g + A^u`` (A^u only when G or G_t is nonzero: it is linear in them).
    """
    c = scene.contacts
    h2, h4 = ((dict(fabric.coeffs_l2), dict(fabric.coeffs_l4)) if scene.density.kind == "measured" else ({}, {}))
    out = {}
    if "C_M" in scene.tensors.wanted:
        out["C_M"] = np.asarray(mod.C_M(c.k_n, c.k_s, 1.0, fabric.l2N_p, **h2))
    if "C_m" in scene.tensors.wanted:
        out["C_m"] = np.asarray(mod.C_m(c.k_n, c.k_s, 1.0, fabric.l2N_p, **h2))
    if "A" in scene.tensors.wanted:
        A = np.asarray(mod.A_g(c.k_n, c.k_s, 1.0, fabric.l4N_p, **h4))
        if c.G != 0 or G_t_of(c) != 0:
            A = A + np.asarray(mod.A_u(c.G, G_t_of(c), 1.0, fabric.l2N_p, **h2))
        out["A"] = A
    return out


def result_header_3d(scene: Scene) -> dict:
    """The keys of a 3-D result that differ from 2-D: dimension, units, matrix orders, contacts."""
    c = scene.contacts
    return {"dim": 3, "units": dict(UNITS_3D), "orders": dict(ORDERS_3D),
            "contacts": {"k_n": c.k_n, "k_s": c.k_s, "G": c.G, "G_t": G_t_of(c)}}


def plan_3d(scene: Scene) -> list[Step]:
    """What ``run_scene`` does for a sphere assembly, step by step (no heavy work; step names of ``plan``)."""
    s: list[Step] = []
    c, d, wanted, asm = scene.contacts, scene.density, scene.tensors.wanted, scene.assembly
    s.append(Step("derive density module", "skip", f"{d.kind} density on the sphere: the committed "
                  f"{module_label_3d(scene)} is used" + (" with the measured spherical-harmonic coefficients "
                  "(degrees 2, 4, 6) of the contact directions" if d.kind == "measured" else "")
                  + "; nothing to derive"))
    opts = ", ".join(f"{k} = {v}" for k, v in asm.options.items())
    what = f"assembly file {asm.path}" if asm.builder == "file" else f"builder {asm.builder} ({opts})"
    what += (f": {asm.n_grains} spheres" if asm.n_grains else "") + " (3-D)"
    if scene.refusals:
        s.append(Step("build assembly", "refused", "; ".join(scene.refusals)))
    else:
        s.append(Step("build assembly", "run", what))
    s.append(Step("contacts and fabric", "run", "periodic neighbour search (cKDTree); N_p, l^2 N_p, l^4 N_p, "
                  "spherical-harmonic coefficients weighted by |l|^2 and |l|^4"))
    if c.k_s == 0 and c.G == 0 and G_t_of(c) == 0:
        s.append(Step("rotational DOFs", "skip", "K_s = G = G_t = 0: no energy depends on a rotation; identify "
                      "drops the w DOFs (3 DOFs per sphere instead of 6)"))
    else:
        s.append(Step("rotational DOFs", "run", f"kept (K_s = {c.k_s:g}, G = {c.G:g}, G_t = {G_t_of(c):g}): "
                      "6 DOFs per sphere (u1, u2, u3, w1, w2, w3)"))
    size = {"C_M": "6x6", "C_m": "9x9", "A": "27x27"}
    s += experiment_steps(wanted, lambda t: f"{size[t]}, bc = {scene.experiment.bc}, method = "
                                            f"{scene.experiment.method}")
    s.append(factorisation_step(scene, "sphere", ", ".join(wanted)))
    geom = "the measured fabric (l^2 N_p, l^4 N_p" + (", coefficients" if d.kind == "measured" else "") + ")"
    label = module_label_3d(scene)
    s += closed_form_steps({"C_M": "closed form C_M (eq. 29, 6x6)", "C_m": "closed form C_m (eq. 30, 9x9)"}, wanted,
                           f"{label} at {fmt_k_3d(c)}, {geom}")
    if "A" in wanted:
        s.append(Step("closed form A^g (eq. 31a, 27x27)", "run", f"{label}, {geom}"))
        if c.G == 0 and G_t_of(c) == 0:
            s.append(Step("closed form A^u (eq. 31b, 27x27)", "skip", "G = G_t = 0: A^u is linear in G, G_t and "
                          "vanishes identically; not evaluated (A = A^g)"))
        else:
            s.append(Step("closed form A^u (eq. 31b, 27x27)", "run", f"G = {c.G:g}, G_t = {G_t_of(c):g} kN mm: "
                          "A = A^g + A^u"))
    else:
        s.append(Step("closed form A (eq. 31)", "skip", f"A is not in [tensors] wanted = {list(wanted)}"))
    if not scene.average.vrh:
        s.append(Step("VRH rotation average (Section 4.2)", "skip", "[average] vrh = false"))
    else:
        s.append(Step("VRH rotation average (Section 4.2)", "run", "exact SO(3) Voigt, Reuss, Hill "
                      "(averaging) of the identified unit-cell tensors: " + ", ".join(wanted)))
    if not scene.invert.enabled:
        s.append(Step("invert to grain-pair constants (Section 4.3)", "skip", "[invert] enabled = false"))
    else:
        from grainmech.runtime.continuum.invert import names

        src = "Hill averages" if _invert_hill(scene) else "identified unit-cell tensors"
        s.append(Step("invert to grain-pair constants (Section 4.3)", "run",
                      f"least squares (invert) on the {src}, density = {scene.invert.density}: "
                      + ", ".join(f"{t} -> {', '.join(names(t, 3))}" for t in wanted)))
    s.append(Step("write outputs", "run", f"{', '.join(scene.output.formats)} into {scene.output.dir} "
                  "(written into a new folder beside it, then swapped in whole: old or new, never mixed)"))
    return s
