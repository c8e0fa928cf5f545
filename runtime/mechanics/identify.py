"""Identification of C^M, C^m and A on an assembly by the discrete experiments of Section 3.2 (eqs. 24-27).

:func:`identify` runs, for each requested tensor, the experiment of
:mod:`grainmech.runtime.mechanics.experiments` in the chosen boundary mode and returns the
matrices of the conventions (``W = 1/2 e.C.e``):

* ``C_M`` [3, 3] over ``(11, 22, 12)`` acting on ``(e11, e22, 2 e12)``, GPa;
* ``C_m`` [4, 4] over ``(11, 22, 12, 21)``, GPa;
* ``A`` [8, 8] over ``111..222``, kN.

Units: lengths mm, ``k_n, k_s, k_ns`` kN/mm, ``G`` kN mm, thickness 1 mm, so
``V`` = cell area x 1 mm (mm^3) and ``sum k l^2 / V`` is kN/mm^2 = GPa,
``sum k l^4 / V`` is kN.

Two methods, which agree to round-off:

* ``condensation``: the Schur complement ``M = (1/V)[Q^T D Q - X^T K_ff^{-1} X]``,
  all components at once.
* ``energy``: the paper's route: energies of the load cases ``e_I`` and
  ``e_I + e_J`` (I < J), each solved separately, then least squares for the
  n(n+1)/2 entries of the symmetric ``M`` (rank and singular values in the
  diagnostics).

With ``G = 0`` the energy sees only the part of ``psi_ij,k`` symmetric in
``(j, k)`` (``J = l l/2`` is symmetric and theta carries no stiffness): rows and
columns 112 and 121 of ``A`` (and 212 and 221) are then identical, ``A`` has
rank <= 6 and only 21 combinations are independent; the diagnostics list them.

Spheres (a 3-D assembly; conventions "3-D discrete model"): the same call with
``G_t`` (twisting stiffness, default ``G``) and without ``k_ns`` (a nonzero one is
an error) returns ``C_M`` [6, 6] over ``(11, 22, 33, 23, 13, 12)`` acting on
``(e11, e22, e33, 2 e23, 2 e13, 2 e12)``, ``C_m`` [9, 9] over ``(11, 22, 33, 23,
13, 12, 32, 31, 21)``, ``A`` [27, 27] over ``111..333``; ``V`` is the cell volume,
the fabric a :class:`grainmech.runtime.mechanics.contacts.Fabric3D`.  With ``G =
G_t = 0``, ``A`` sees only the 18 combinations of ``psi_ij,k`` symmetric in
``(j, k)``: 171 independent entries.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from grainmech.derive import notation
from grainmech.runtime.bounds import describe, finite_result
from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics import factor as fa
from grainmech.runtime.mechanics.contacts import Contacts, Fabric, Fabric3D, fabric as measure_fabric, find_contacts, spanning_rank  # noqa: F401
from grainmech.runtime.mechanics.stiffness import contact_stiffness

METHODS = ("condensation", "energy")


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`: tensors (None where not requested), fabric, diagnostics.

    ``C_M`` [3, 3] GPa, ``C_m`` [4, 4] GPa, ``A`` [8, 8] kN; ``fabric`` of the
    load-bearing contacts; ``diagnostics`` a JSON-ready dict (see :func:`identify`).
    Spheres: ``C_M`` [6, 6], ``C_m`` [9, 9], ``A`` [27, 27], ``fabric`` a ``Fabric3D``.
    """

    C_M: np.ndarray | None
    C_m: np.ndarray | None
    A: np.ndarray | None
    fabric: "Fabric | Fabric3D"
    diagnostics: dict = field(default_factory=dict)
    bc: str = "paper"
    method: str = "condensation"

    def tensor(self, name: str) -> np.ndarray | None:
        if name not in ex.TENSORS:
            raise ValueError(f"unknown tensor {name!r}; expected one of {', '.join(ex.TENSORS)}")
        return getattr(self, name)

    def to_dict(self) -> dict:
        """JSON-ready: matrices as nested lists with their units, fabric, diagnostics."""
        out = {"bc": self.bc, "method": self.method, "units": {"C_M": "GPa", "C_m": "GPa", "A": "kN"}}
        for name in ex.TENSORS:
            m = getattr(self, name)
            out[name] = None if m is None else np.asarray(m).tolist()
        out["fabric"] = self.fabric.to_dict()
        out["diagnostics"] = self.diagnostics
        return out


def _check_choice(value, allowed, what):
    if value not in allowed:
        raise ValueError(f"unknown {what} {value!r}; expected one of {', '.join(map(str, allowed))}")


def identifiable_components(M: np.ndarray | None = None, G_zero: bool = True, dim: int = 2) -> dict:
    """Which components of ``A`` the experiments determine independently.

    With ``G = 0``: the energy depends on ``psi_ij,k`` only through its part
    symmetric in ``(j, k)``: 6 combinations ``psi_1(11), psi_1(12), psi_1(22),
    psi_2(11), psi_2(12), psi_2(22)``, hence 21 independent entries of the 8x8
    ``A``; the rest follow from ``A[:, 112] = A[:, 121]`` and
    ``A[:, 212] = A[:, 221]`` (same for rows).  With ``G > 0`` all 36 are independent.

    ``dim = 3`` (``G_zero``: ``G = G_t = 0``): 18 combinations ``psi_i(jk)``, ``j <= k``, hence
    171 independent entries of the 27x27 ``A``; the rest follow from ``A[:, ijk] = A[:, ikj]``.
    """
    if dim == 3:
        return _identifiable_components_3d(M, G_zero)
    labels = notation.LABELS_A
    if not G_zero:
        return {"n_independent": 36, "duplicates": [], "note": "G > 0: all 36 entries of the symmetric A are independent"}
    reps = ["111", "112", "122", "211", "212", "222"]
    idx = [labels.index(r) for r in reps]
    indep = [notation.component_name("A", idx[i], idx[j]) for i in range(6) for j in range(i, 6)]
    out = {"n_independent": len(indep), "independent": indep,
           "duplicates": ["121 = 112 (rows and columns)", "221 = 212 (rows and columns)"],
           "note": ("G = 0: the energy sees only psi_ij,k symmetric in (j, k) (J = l l/2 symmetric, theta carries "
                    "no stiffness), so A has rank <= 6 and 21 independent combinations")}
    if M is not None:
        i112, i121, i212, i221 = (labels.index(x) for x in ("112", "121", "212", "221"))
        scale = max(float(np.max(np.abs(M))), 1e-300)
        out["max_duplicate_mismatch"] = float(max(np.max(np.abs(M[i112] - M[i121])),
                                                  np.max(np.abs(M[i212] - M[i221]))) / scale)
    return out


def _identifiable_components_3d(M, G_zero: bool) -> dict:
    from grainmech.derive import notation_3d as N3

    labels = N3.LABELS_A
    if not G_zero:
        return {"n_independent": 378, "duplicates": [],
                "note": "G or G_t > 0: all 378 entries of the symmetric 27x27 A are independent"}
    reps = [t for t in N3.TRIPLES if t[1] <= t[2]]
    idx = [N3.TRIPLES.index(t) for t in reps]
    indep = [N3.component_name("A", idx[i], idx[j]) for i in range(len(idx)) for j in range(i, len(idx))]
    dup = [(N3.TRIPLES.index((i, k, j)), N3.TRIPLES.index((i, j, k))) for (i, j, k) in N3.TRIPLES if j > k]
    out = {"n_independent": len(indep), "independent": indep,
           "duplicates": [f"{labels[a]} = {labels[b]} (rows and columns)" for a, b in dup],
           "note": ("G = G_t = 0: the energy sees only psi_ij,k symmetric in (j, k) (J = l l/2 symmetric, theta "
                    "carries no stiffness), so A has rank <= 18 and 171 independent combinations")}
    if M is not None:
        scale = max(float(np.max(np.abs(M))), 1e-300)
        out["max_duplicate_mismatch"] = float(max(np.max(np.abs(M[a] - M[b])) for a, b in dup) / scale)
    return out


def identify(assembly, *, k_n, k_s, k_ns=0.0, G=0.0, tensors=notation.TENSORS, bc="paper",
             method="condensation", solver="auto", contacts: Contacts | None = None, G_t=None) -> Identification:
    """Identify the requested tensors on ``assembly`` by the experiments of eqs. (25)-(27).

    Parameters
    ----------
    assembly : :class:`grainmech.runtime.assembly.Assembly` (its ``boundary`` and
        ``anchor_branch`` are used by ``bc='paper'``).
    k_n, k_s, k_ns, G : grain-pair constants of eq. (19), scalars or [nc]
        arrays over ``contacts`` (kN/mm; G in kN mm).  K_n > 0, K_s >= 0,
        K_n K_s >= K_ns^2, G >= 0, finite.  Spheres: ``k_ns`` must be 0.
    G_t : spheres only, the twisting stiffness about ``n`` (kN mm, >= 0; default ``G``).
    tensors : any of 'C_M', 'C_m', 'A'; only their load cases are run.
    bc : 'paper' (eqs. 25-27), 'periodic' (relaxed homogenisation) or 'affine' (Voigt).
    method : 'condensation' (Schur complement) or 'energy' (the paper's energies + least squares).
    solver : 'auto', 'splu', 'cholmod' or 'cg' (iterative, for cells too large to factor: ``Factor``).
    contacts : precomputed contacts (default ``find_contacts`` of the assembly).

    Notes
    -----
    Diagnostics: ``n_grains``, ``n_contacts`` (load-bearing), ``rattlers``
    (grain indices removed), ``rotations`` (whether ``w`` DOFs were kept),
    ``n_dofs``, ``n_free_dofs`` per tensor, ``solver`` and ``factor_seconds``
    per factorisation, ``energy_method`` (rank, singular values) when
    ``method='energy'``, ``anchor`` (rule and, for the default rule, the max
    relative change of C^m / A under the 'longest' rule), ``identifiable``
    (components of A) and the ``paper`` boundary set sizes.
    """
    t_start = time.perf_counter()
    from grainmech.runtime.assembly import Assembly
    from grainmech.runtime.assembly.limits import check_grains

    if not isinstance(assembly, Assembly):
        raise ValueError(f"identify: expected an Assembly (grainmech.runtime.assembly), got "
                         f"{type(assembly).__name__}")
    dim = assembly.dim
    if dim == 3 and np.any(np.asarray(k_ns, dtype=float) != 0):
        raise ValueError(f"identify: k_ns must be 0 for the 3-D assembly {assembly.name!r}: a sphere contact is "
                         "isotropic in its tangent plane and has no K_ns (docs/conventions.md, 'Three dimensions')")
    if dim == 2 and G_t is not None:
        raise ValueError(f"identify: G_t (twisting stiffness) is for 3-D assemblies; {assembly.name!r} is 2-D")
    # the memory estimate against this machine, before contacts or matrices are allocated
    check_grains(assembly.n_grains, f"identify on assembly {assembly.name!r}", dim=assembly.dim, solver=solver)
    if isinstance(tensors, str):
        tensors = (tensors,)
    tensors = tuple(tensors)
    for t in tensors:
        _check_choice(t, ex.TENSORS, "tensor")
    if not tensors:
        raise ValueError(f"no tensor requested; expected some of {', '.join(ex.TENSORS)}")
    _check_choice(bc, ex.BOUNDARY_MODES, "boundary mode")
    _check_choice(method, METHODS, "method")
    _check_choice(solver, fa.SOLVERS, "solver")
    if solver == "cholmod" and not fa.cholmod_available():
        raise ValueError("solver='cholmod' needs scikit-sparse (sksparse.cholmod), which is not importable; "
                         "use solver='splu' or 'auto'")
    if contacts is None:
        contacts = find_contacts(assembly.centres, assembly.radii, assembly.cell)
    if contacts.n_contacts == 0:
        raise ValueError(f"assembly {assembly.name!r} has no contacts")
    if dim == 3:
        stiff = contact_stiffness(contacts.n_contacts, k_n, k_s, k_ns, G, G_t=G_t, dim=3)
    else:
        stiff = contact_stiffness(contacts.n_contacts, k_n, k_s, k_ns, G)
    # assembly.volume: the cell area x 1 mm in 2-D (the same number as assembly.area), |det cell| in 3-D
    system = ex.build_system(assembly.centres, assembly.radii, assembly.volume, contacts, stiff,
                             boundary=getattr(assembly, "boundary", None) if bc == "paper" else None,
                             anchor_branch=getattr(assembly, "anchor_branch", None) if bc == "paper" else None)
    if bc != "affine":
        # a network that does not close on itself across the cell in both directions carries no macroscopic
        # strain there: the periodic C^M would be singular and the paper mode's would come from its
        # prescribed boundary alone; both are mechanisms of the whole cell, not material constants
        rank = spanning_rank(system.contacts, assembly.n_grains)
        if rank < dim:
            grains = np.unique(np.concatenate([system.contacts.a, system.contacts.b]))
            names = ", ".join(str(int(g)) for g in grains[:10]) + (", ..." if grains.size > 10 else "")
            raise fa.FloppyModeError(
                f"floppy mode of the whole cell: the load-bearing contact network of assembly "
                f"{getattr(assembly, 'name', 'assembly')!r} (grain(s) {names}) spans the periodic cell in {rank} "
                f"direction(s), not {dim}, so it cannot carry a macroscopic strain (bc={bc!r}); only the affine "
                "bound (bc='affine') is defined")
    cache = fa.FactorCache(system, solver)
    diag: dict = {
        "assembly": getattr(assembly, "name", "assembly"),
        "n_grains": int(assembly.n_grains),
        "n_contacts": int(system.contacts.n_contacts),
        "n_contacts_found": int(contacts.n_contacts),
        "rattlers": [int(g) for g in system.rattlers],
        "rotations": bool(system.rotations),
        "n_dofs": int(system.dofs.size),
        "bc": bc, "method": method,
    }
    if dim == 3:
        diag["dim"] = 3
        diag["rattler_rule"] = f"fewer than {ex.RATTLER_MIN_CONTACTS[3]} contacts"
    if not system.rotations:
        diag["rotations_note"] = ("K_s = K_ns = G = 0 on every contact: rotations carry no stiffness, w DOFs dropped"
                                  if dim == 2 else
                                  "K_s = G = G_t = 0 on every contact: rotations carry no stiffness, w DOFs dropped")
    results: dict = {t: None for t in ex.TENSORS}
    per_tensor: dict = {}
    for t in tensors:
        exp = ex.make_experiment(system, t, bc)
        factor = cache.get(exp)
        entry = {"n_free_dofs": int((~exp.prescribed).sum()), "n_prescribed_dofs": int(exp.prescribed.sum()),
                 "solver": factor.solver if factor.n else "none (no free DOFs)"}
        entry.update(exp.info)
        if bc == "paper" and t != "C_M" and not exp.info.get("n_neighbours", 1):
            # eqs. (26)-(27) move the immediate neighbours of the boundary grains; with none (every grain is a
            # boundary grain, as in the paper's assembly A) nothing is loaded: the tensor is exactly zero by
            # the definition of the experiment, as Table 1 prints for A, and says nothing about the material
            entry["no_grain_moved"] = (f"every load-bearing grain is a boundary grain, so eqs. (26)-(27) move no "
                                       f"grain: {t} = 0 by construction of the experiment, not a material "
                                       "property; use a larger cell or bc='periodic'")
        t0 = time.perf_counter()
        if method == "condensation":
            M = ex.condensation(system, exp, factor)
        else:
            M, info = ex.by_energy(system, exp, factor)
            entry["energy_method"] = info
        entry["solve_seconds"] = time.perf_counter() - t0
        if factor.iterative:
            entry["cg_iterations"] = list(factor.iterations)
        if exp.anchor_rule is not None:
            entry["anchor_rule"] = exp.anchor_rule
            if exp.anchor_rule == "shortest":
                alt = ex.make_experiment(system, t, bc, anchor_rule="longest")
                Ma = ex.condensation(system, alt, cache.get(alt))
                scale = float(np.max(np.abs(M)))
                entry["anchor_sensitivity"] = {
                    "alternative_rule": "longest",
                    "max_relative_difference": float(np.max(np.abs(Ma - M)) / scale) if scale > 0 else 0.0}
        if t == "A" and bc == "periodic":
            alt = ex.make_experiment(system, t, bc, orientation="right")
            Ma = ex.condensation(system, alt, cache.get(alt))
            scale = float(np.max(np.abs(M)))
            entry["orientation_sensitivity"] = {
                "orientation": "upper", "alternative": "right",
                "max_relative_difference": float(np.max(np.abs(Ma - M)) / scale) if scale > 0 else 0.0,
                "note": ("psi.J is even in l: the periodic A depends on which end of each contact the imposed "
                         "relative displacement starts from (here: l in the upper half plane)")}
        if t == "A":
            G_zero = not np.any(system.stiffness.G != 0)
            if dim == 3:
                G_zero = G_zero and not np.any(system.stiffness.G_t != 0)
            entry["identifiable"] = identifiable_components(M, G_zero=G_zero, dim=dim)
        results[t] = M
        per_tensor[t] = entry
    diag["tensors"] = per_tensor
    diag["n_free_dofs"] = {t: e["n_free_dofs"] for t, e in per_tensor.items()}
    diag["factors"] = [{"solver": f.solver, "n": int(f.n), "seconds": float(f.seconds)} for f in cache.factors]
    diag["solver"] = sorted({f.solver for f in cache.factors if f.n}) or ["none (no free DOFs)"]
    diag["factor_seconds"] = float(sum(f.seconds for f in cache.factors))
    diag["seconds"] = time.perf_counter() - t_start
    fab = measure_fabric(system.contacts, assembly.volume)     # the area in 2-D (thickness 1 mm), the volume in 3-D
    finite_result("identify", {t: results[t] for t in ex.TENSORS}, describe(
        assembly=getattr(assembly, "name", "assembly"), k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, G_t=G_t, bc=bc, method=method))
    return Identification(C_M=results["C_M"], C_m=results["C_m"], A=results["A"], fabric=fab,
                          diagnostics=diag, bc=bc, method=method)


def periodic_C_M(bloch, solver: str = "auto") -> np.ndarray:
    """The periodic C^M [3, 3] (spheres [6, 6]) of a Bloch system's load-bearing system: what
    ``identify(assembly, bc='periodic', tensors=('C_M',)).C_M`` returns for the assembly and constants the
    system was built from, by the same condensation, with the factor of ``bloch.factor_cache(solver)`` that the
    long waves and the Cosserat condensation of the same system use (one factorisation for all three).
    FloppyModeError where the contact network does not span the cell, as ``identify``."""
    system = bloch.system
    rank = spanning_rank(system.contacts, system.n_grains)
    if rank < system.dim:
        raise fa.FloppyModeError(f"floppy mode of the whole cell: the load-bearing contact network spans the "
                                 f"periodic cell in {rank} direction(s), not {system.dim}, so it cannot carry a "
                                 "macroscopic strain (bc='periodic')")
    exp = ex.make_experiment(system, "C_M", "periodic")
    C_M = ex.condensation(system, exp, bloch.factor_cache(solver).get(exp))
    finite_result("periodic_C_M", {"C_M": C_M}, describe(n_grains=int(system.n_grains)))
    return C_M
