"""What a scene says and computes per dimension: disks (2-D) and spheres (3-D), as tables.

The plan (:mod:`grainmech.runtime.scenes.plan`) and the execution (:mod:`grainmech.runtime.scenes.execute`)
are written once; they read the scene's dimension (``Scene.dim``, from its assembly) and take from
here what differs: the words and sizes of the plan's steps, the units and matrix orders of the
results, the contact constants that exist (``k_ns`` in 2-D, the twisting stiffness ``G_t`` in 3-D),
the committed module of the closed forms and their evaluation at the measured fabric
(conventions, "Three dimensions" and "3-D discrete model").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grainmech.runtime.scenes.schema import ContactsConfig, Scene


@dataclass(frozen=True)
class DimText:
    """The words of one dimension in the plan and the results."""

    grain: str            # "grain" | "sphere"
    solid: str            # suffix of the assembly's size: "" | " (3-D)"
    contacts: str         # what the contact step measures
    dofs: str             # the DOFs kept with rotations
    dofs_dropped: str     # the DOFs without them
    fabric_extra: str     # the density's share of the measured fabric: "harmonics" | "coefficients"
    steps: dict           # tensor -> the closed-form step's name
    average: str          # the VRH step's text
    units: dict
    orders: dict


DIMS: dict[int, DimText] = {
    2: DimText(grain="grain", solid="", contacts="periodic neighbour search; N_p, l^2 N_p, l^4 N_p, harmonics",
               dofs="3 DOFs per grain (u1, u2, w)", dofs_dropped="2 DOFs per grain instead of 3",
               fabric_extra="harmonics",
               steps={"C_M": "closed form C_M (eqs. 29, 35)", "C_m": "closed form C_m (eqs. 30, 36)",
                      "A_g": "closed form A^g (eqs. 31a, 37)", "A_u": "closed form A^u (eqs. 31b, 37)"},
               average="Voigt, Reuss, Hill",
               units={"lengths": "mm", "k_n, k_s, k_ns": "kN/mm", "G": "kN mm", "C_M": "GPa", "C_m": "GPa",
                      "A": "kN"},
               orders={"C_M": "(11, 22, 12) acting on (e11, e22, 2 e12)", "C_m": "(11, 22, 12, 21)",
                       "A": "rows (ijk), columns (lmn): 111, 112, 121, 122, 211, 212, 221, 222"}),
    3: DimText(grain="sphere", solid=" (3-D)",
               contacts="periodic neighbour search (cKDTree); N_p, l^2 N_p, l^4 N_p, spherical-harmonic "
                        "coefficients weighted by |l|^2 and |l|^4",
               dofs="6 DOFs per sphere (u1, u2, u3, w1, w2, w3)", dofs_dropped="3 DOFs per sphere instead of 6",
               fabric_extra="coefficients",
               steps={"C_M": "closed form C_M (eq. 29, 6x6)", "C_m": "closed form C_m (eq. 30, 9x9)",
                      "A_g": "closed form A^g (eq. 31a, 27x27)", "A_u": "closed form A^u (eq. 31b, 27x27)"},
               average="exact SO(3) Voigt, Reuss, Hill (averaging)",
               units={"lengths": "mm", "k_n, k_s": "kN/mm", "G, G_t": "kN mm", "C_M": "GPa", "C_m": "GPa",
                      "A": "kN"},
               orders={"C_M": "(11, 22, 33, 23, 13, 12) acting on (e11, e22, e33, 2 e23, 2 e13, 2 e12)",
                       "C_m": "(11, 22, 33, 23, 13, 12, 32, 31, 21)",
                       "A": "rows (ijk), columns (lmn): 111, 112, 113, 121, ..., 333 (row-major)"}),
}


def G_t_of(c: ContactsConfig) -> float:
    """The twisting stiffness of a sphere contact: ``G_t`` of [contacts], default ``G``."""
    return c.G if c.G_t is None else c.G_t


def fmt_k(c: ContactsConfig, dim: int) -> str:
    """The contact constants of the dimension, in words with units."""
    if dim == 3:
        return f"K_n = {c.k_n:g}, K_s = {c.k_s:g} kN/mm, G = {c.G:g}, G_t = {G_t_of(c):g} kN mm"
    return f"K_n = {c.k_n:g}, K_s = {c.k_s:g}, K_ns = {c.k_ns:g} kN/mm, G = {c.G:g} kN mm"


def rotations_dropped(c: ContactsConfig, dim: int) -> bool:
    """No energy depends on a rotation (identify drops the rotational DOFs)."""
    return c.k_s == 0 and c.G == 0 and (G_t_of(c) == 0 if dim == 3 else c.k_ns == 0)


def rotations_kept(c: ContactsConfig, dim: int) -> str:
    """The constants that keep the rotations, in words."""
    if dim == 3:
        return f"K_s = {c.k_s:g}, G = {c.G:g}, G_t = {G_t_of(c):g}"
    return f"K_s = {c.k_s:g}, K_ns = {c.k_ns:g}, G = {c.G:g}"


def rotation_free_constants(dim: int) -> str:
    return "K_s = G = G_t = 0" if dim == 3 else "K_s = 0 and G = 0 (so K_ns = 0)"


def a_u_vanishes(c: ContactsConfig, dim: int) -> bool:
    """A^u (eq. 31b) is linear in the rotational constants: zero when they all are."""
    return c.G == 0 and (dim == 2 or G_t_of(c) == 0)


def a_u_constants(c: ContactsConfig, dim: int) -> str:
    return f"G = {c.G:g}, G_t = {G_t_of(c):g} kN mm" if dim == 3 else f"G = {c.G:g} kN mm"


def module_label(scene: Scene) -> str:
    """The committed module whose closed forms the scene evaluates."""
    k = scene.density.kind
    if scene.dim == 3:
        return "generated/closed_forms_3d.py" if k == "isotropic" else "generated/harmonics_3d.py"
    return "generated/closed_forms_2d.py" if k == "isotropic" else "generated/fourier_2d.py"


def closed_form_module(scene: Scene):
    """The committed module of the closed forms: nothing is ever imported from a cache or a scene folder
    (an expression density enters ``generated/fourier_2d.py`` through its harmonics)."""
    iso = scene.density.kind == "isotropic"
    if scene.dim == 3:
        from grainmech.generated import closed_forms_3d, harmonics_3d

        return closed_forms_3d if iso else harmonics_3d
    from grainmech.generated import closed_forms_2d, fourier_2d

    return closed_forms_2d if iso else fourier_2d


def result_header(scene: Scene) -> dict:
    """The dimension's keys of a result document: its units, matrix orders and contact constants
    (``G_t`` of spheres in place of ``k_ns``)."""
    from dataclasses import asdict

    t, c = DIMS[scene.dim], scene.contacts
    contacts = ({"k_n": c.k_n, "k_s": c.k_s, "G": c.G, "G_t": G_t_of(c)} if scene.dim == 3 else asdict(c))
    return {"units": dict(t.units), "orders": dict(t.orders), "contacts": contacts}


def closed_forms(scene: Scene, mod, fabric, harmonics: dict | None = None) -> dict[str, np.ndarray]:
    """Eqs. (29)-(31) for the wanted tensors; ``A = A^g`` (``+ A^u`` only when a rotational constant is
    nonzero: it is linear in them).

    Geometry: closed-form scenes (2-D only) use [fabric] ``l, N_p``; assembly scenes the measured
    fabric with ``l = 1``, ``N_p = l^2 N_p`` (C^M, C^m, A^u) and ``N_p = l^4 N_p`` (A^g), and for the
    measured density the harmonics (2-D) or spherical-harmonic coefficients (3-D) weighted by ``|l|^2``
    and ``|l|^4`` (``grainmech.runtime.continuum.models``' convention).  2-D: ``harmonics`` are a2..b6
    of an expression density (its cache entry), the keyword arguments of ``generated/fourier_2d.py``;
    with ``k_ns = 0`` the pruned kernels ``<name>_no_kns`` are called where the module has them.
    """
    c, d, wanted = scene.contacts, scene.density, scene.tensors.wanted
    if scene.dim == 3:
        h2, h4 = (dict(fabric.coeffs_l2), dict(fabric.coeffs_l4)) if d.kind == "measured" else ({}, {})
        C_args, A_args, u_args = (c.k_n, c.k_s, 1.0, fabric.l2N_p), (c.k_n, c.k_s, 1.0, fabric.l4N_p), \
            (c.G, G_t_of(c), 1.0, fabric.l2N_p)

        def kernel(name):
            return getattr(mod, name)
    else:
        extra = dict(d.coefficients) if d.kind == "fourier" else dict(harmonics) if d.kind == "expression" else {}
        if scene.assembly is None:
            lC, nC, lA, nA = scene.fabric.l, scene.fabric.N_p, scene.fabric.l, scene.fabric.N_p
            h2 = h4 = extra
        else:
            lC, nC, lA, nA = 1.0, fabric.l2N_p, 1.0, fabric.l4N_p
            h2, h4 = (dict(fabric.harmonics_l2), dict(fabric.harmonics_l4)) if d.kind == "measured" else (extra, extra)
        C_args, A_args, u_args = (c.k_n, c.k_s, c.k_ns, lC, nC), (c.k_n, c.k_s, c.k_ns, lA, nA), (c.G, lC, nC)

        def kernel(name):
            # k_ns = 0: call the pruned kernel <name>_no_kns (no k_ns terms computed) where the module has it
            pruned = getattr(mod, f"{name}_no_kns", None) if c.k_ns == 0 else None
            if pruned is not None:
                return lambda kn, ks, kns, l, N_p, **kw: pruned(kn, ks, l, N_p, **kw)
            return getattr(mod, name)

    out = {}
    if "C_M" in wanted:
        out["C_M"] = np.asarray(kernel("C_M")(*C_args, **h2))
    if "C_m" in wanted:
        out["C_m"] = np.asarray(kernel("C_m")(*C_args, **h2))
    if "A" in wanted:
        A = np.asarray(kernel("A_g")(*A_args, **h4))
        if not a_u_vanishes(c, scene.dim):
            A = A + np.asarray(mod.A_u(*u_args, **h2))
        out["A"] = A
    return out
