"""The plan of a scene: the steps :func:`grainmech.runtime.scenes.execute.run_scene` runs, what it
skips, and why; ``grainmech run --plan`` prints it without any heavy work.
"""

from __future__ import annotations

from grainmech.runtime.scenes.cache import CONFIRM_TOL, densities_dir, lookup
from grainmech.derive import notation
from grainmech.runtime.scenes import dims
from grainmech.runtime.scenes.schema import TENSORS, Scene, Step

# ----------------------------------------------------------------------------- plan

#: The k_ns-free kernels of every generated module (``grainmech.derive.codegen.function_specs``).
PRUNED = {"C_M": "C_M_no_kns", "C_m": "C_m_no_kns", "A_g": "A_g_no_kns"}


def _pruned_names(scene: Scene, wanted_fns) -> tuple[dict[str, str] | None, str]:
    """``({fn: fn_no_kns}, where)`` of the pruned (k_ns-free) kernels the run will call, or
    ``(None, why)`` when the module lacks one.

    The committed modules are imported (numpy only): ``generated/closed_forms_2d.py`` for the
    isotropic density, ``generated/fourier_2d.py`` for every other (an expression density enters it
    through its cached harmonics).  ``dims.closed_forms`` calls them whenever k_ns = 0 and the module has them.
    """
    names = {f: PRUNED[f] for f in wanted_fns}
    from grainmech.generated import closed_forms_2d, fourier_2d

    iso = scene.density.kind == "isotropic"
    label, mod = ("closed_forms_2d", closed_forms_2d) if iso else ("fourier_2d", fourier_2d)
    missing = [n for n in names.values() if not hasattr(mod, n)]
    return (None, f"generated/{label}.py has no {', '.join(missing)}") if missing else \
        (names, f"generated/{label}.py")


def plan(scene: Scene) -> list[Step]:
    """What :func:`run_scene` will do, step by step, and what it skips and why (no heavy work).

    One plan for disks and spheres: the dimension is the scene's (its assembly's), and what it
    changes (words, sizes, the constants that exist, the modules) comes from :data:`dims.DIMS`."""
    s: list[Step] = []
    c, d, wanted = scene.contacts, scene.density, scene.tensors.wanted
    asm, dim = scene.assembly, scene.dim
    t = dims.DIMS[dim]
    label = dims.module_label(scene)

    # -- density -> closed-form module
    s.append(_density_step(scene))

    # -- assembly and experiments
    if asm is None:
        for name in ("build assembly", "contacts and fabric", "identification experiments"):
            s.append(Step(name, "skip", "closed-form-only scene (no [assembly]): no assembly is built and "
                          "scipy.sparse / the solvers are never imported"))
    else:
        opts = ", ".join(f"{k} = {list(v) if isinstance(v, tuple) else v}" for k, v in asm.options.items())
        what = f"assembly file {asm.path}" if asm.builder == "file" else f"builder {asm.builder} ({opts})"
        what += (f": {asm.n_grains} {t.grain}s" if asm.n_grains else "") + t.solid
        if scene.refusals:
            s.append(Step("build assembly", "refused", "; ".join(scene.refusals)))
        else:
            s.append(Step("build assembly", "run", what))
        s.append(Step("contacts and fabric", "run", t.contacts))
        if dims.rotations_dropped(c, dim):
            s.append(Step("rotational DOFs", "skip", f"{dims.rotation_free_constants(dim)}: no energy depends on a "
                          f"rotation; identify drops the w DOFs ({t.dofs_dropped})"))
        else:
            s.append(Step("rotational DOFs", "run", f"kept ({dims.rotations_kept(c, dim)}): {t.dofs}"))
        bc = scene.experiment.bc
        size = {k: f"{a}x{b}, " for k, (a, b) in notation.table(dim).MATRIX_SHAPES.items()} if dim == 3 else {}
        s += experiment_steps(wanted, lambda k: f"{size.get(k, '')}bc = {bc}, method = {scene.experiment.method}"
                              + ("; where the assembly carries no anchor branches identify also runs the "
                                 "'longest' anchor rule (same partition) for the sensitivity report"
                                 if dim == 2 and bc == "paper" and k != "C_M" and asm.builder != "paper" else ""))
        s.append(factorisation_step(scene, t.grain, ", ".join(wanted) + (" (one partition)" if dim == 2 and
                                                                         len(wanted) > 1 else "")))

    # -- closed forms (eqs. 29-31)
    geom = ("l, N_p of [fabric]" if asm is None else
            "the measured fabric (l^2 N_p, l^4 N_p" + (f", {t.fabric_extra}" if d.kind == "measured" else "") + ")")
    s += closed_form_steps(t.steps, wanted, f"{label} at {dims.fmt_k(c, dim)}, {geom}")
    if "A" in wanted:
        s.append(Step(t.steps["A_g"], "run", f"{label}, {geom}"))
        if dims.a_u_vanishes(c, dim):
            zero = "G = G_t = 0: A^u is linear in G, G_t" if dim == 3 else "G = 0: A^u is linear in G"
            s.append(Step(t.steps["A_u"], "skip", f"{zero} and vanishes identically; not evaluated (A = A^g)"))
        else:
            s.append(Step(t.steps["A_u"], "run", f"{dims.a_u_constants(c, dim)}: A = A^g + A^u"))
    else:
        s.append(Step("closed form A (eq. 31)", "skip", f"A is not in [tensors] wanted = {list(wanted)}"))
    if dim == 2:                          # 3-D contacts have no k_ns (derive/tensors_3d.py)
        s.append(_prune_step(scene, wanted))

    # -- averaging, inversion, outputs
    subject = "identified unit-cell tensors" if asm is not None else "closed-form tensors"
    if not scene.average.vrh:
        s.append(Step("VRH rotation average (Section 4.2)", "skip", "[average] vrh = false"))
    elif asm is None and d.kind == "isotropic":
        s.append(Step("VRH rotation average (Section 4.2)", "skip", "isotropic density: the closed forms are "
                      "rotation invariant, so Voigt = Reuss = Hill = the tensor itself; not computed"))
    else:
        s.append(Step("VRH rotation average (Section 4.2)", "run", f"{t.average} of the {subject}: "
                      + ", ".join(wanted)))
    if not scene.invert.enabled:
        s.append(Step("invert to grain-pair constants (Section 4.3)", "skip", "[invert] enabled = false"))
    else:
        src = ("closed-form tensors" if asm is None else "Hill averages" if invert_from_hill(scene)
               else "identified unit-cell tensors")
        if dim == 3:
            from grainmech.runtime.continuum.invert import names

            fitted = ", ".join(f"{k} -> {', '.join(names(k, 3))}" for k in wanted)
            s.append(Step("invert to grain-pair constants (Section 4.3)", "run",
                          f"least squares (invert) on the {src}, density = {scene.invert.density}: {fitted}"))
        else:
            s.append(Step("invert to grain-pair constants (Section 4.3)", "run",
                          f"least squares on the {src}, density = {scene.invert.density}: " + ", ".join(wanted)))
    s += _dispersion_steps(scene)
    s.append(Step("write outputs", "run", f"{', '.join(scene.output.formats)} into {scene.output.dir} "
                  "(written into a new folder beside it, then swapped in whole: old or new, never mixed)"))
    if scene.refusals and asm is None:
        s.insert(0, Step("scene", "refused", "; ".join(scene.refusals)))
    return s


def _density_step(scene: Scene) -> Step:
    """The density's step: which committed module serves it, and for an expression whether its
    harmonics are cached (read only as data, :mod:`grainmech.runtime.scenes.cache`)."""
    d, name = scene.density, "derive density module"
    if scene.dim == 3:
        return Step(name, "skip", f"{d.kind} density on the sphere: the committed {dims.module_label(scene)} is used"
                    + (" with the measured spherical-harmonic coefficients (degrees 2, 4, 6) of the contact "
                       "directions" if d.kind == "measured" else "") + "; nothing to derive")
    if d.kind == "isotropic":
        return Step(name, "skip", "isotropic density: the committed generated/closed_forms_2d.py (eqs. 35-37) is "
                    "used; nothing to derive")
    if d.kind == "fourier":
        coeffs = ", ".join(f"{k} = {v:g}" for k, v in d.coefficients.items()) or "all zero"
        return Step(name, "skip", f"Fourier density ({coeffs}): the committed generated/fourier_2d.py (exact in "
                    "a2..b6) is used; nothing to derive")
    if d.kind == "measured":
        return Step(name, "skip", "measured density: the harmonics of the assembly's contact directions go into "
                    "the committed generated/fourier_2d.py; nothing to derive")
    entry, p, why = lookup(scene)          # InputError for a cache folder that is a link
    at = ", ".join(f"{k} = {v:g}" for k, v in d.params.items())
    what = f"xi = {d.expr!r}" + (f" at {at}" if at else "") + (" (normalised)" if d.normalize else "")
    if entry is not None:
        return Step(name, "skip", f"cached: {p} holds the harmonics a2..b6 of {what} (data: key = sha256 of the "
                    "density text, normalize flag, parameter values, grainmech version, derive sources; the file's "
                    f"sha256 in its name; confirmed by a quadrature of xi to {CONFIRM_TOL:g}); evaluated by the "
                    "committed generated/fourier_2d.py")
    if not why:
        return Step(name, "run", f"derive: no cached harmonics for {what}; reduce xi to a2..b6 "
                    "(grainmech.derive.density: exact, else the trapezoid rule), write them as JSON to "
                    f"{densities_dir(scene)} (when a quadrature of xi confirms them); evaluated by the committed "
                    "generated/fourier_2d.py")
    return Step(name, "run", f"recompute: the cached harmonics of {what} are not used ({'; '.join(why)}); a cache "
                "file is never imported: the harmonics are computed again and written as JSON; evaluated by the "
                "committed generated/fourier_2d.py")


def _prune_step(scene: Scene, wanted) -> Step:
    """k_ns = 0 (2-D): the pruned kernels of the module are evaluated, or why not."""
    c = scene.contacts
    if c.k_ns != 0:
        return Step("prune k_ns terms", "skip", f"k_ns = {c.k_ns:g} != 0: the k_ns terms are needed")
    pruned, where = _pruned_names(scene, [{"C_M": "C_M", "C_m": "C_m", "A": "A_g"}[k] for k in wanted])
    if pruned:
        return Step("prune k_ns terms", "run", "k_ns = 0: the pruned kernels " + ", ".join(pruned.values())
                    + f" of {where} are evaluated (no k_ns terms computed)")
    return Step("prune k_ns terms", "skip", f"k_ns = 0, but {where}: the full generated functions are evaluated "
                "with k_ns = 0; nothing is pruned")


#: the identification experiment of each tensor (Section 3.2)
EXPERIMENT_EQS = {"C_M": "eq. 25", "C_m": "eq. 26", "A": "eq. 27"}


def experiment_steps(wanted, detail) -> list[Step]:
    """The steps of the experiments of eqs. (25)-(27), one per tensor: run (``detail(tensor)`` says how) when
    the tensor is wanted, else skipped."""
    return [Step(f"experiment {t} ({EXPERIMENT_EQS[t]})", "run", detail(t)) if t in wanted else
            Step(f"experiment {t} ({EXPERIMENT_EQS[t]})", "skip", f"{t} is not in [tensors] wanted: its load "
                 "cases are not run") for t in TENSORS]


def factorisation_step(scene: Scene, grain: str, shared: str) -> Step:
    """The factorisation of K_ff, one per DOF partition of the boundary mode (``grain``: "grain" or "sphere";
    ``shared``: the tensors whose load cases share it)."""
    bc = scene.experiment.bc
    if bc == "affine":
        return Step("factorisation", "skip", "bc = affine: every DOF is prescribed; nothing to factor")
    part = (f"boundary {grain}s and their immediate neighbours prescribed, the rest free" if bc == "paper"
            else f"one {grain}'s translations pinned, every other DOF free")
    return Step("factorisation", "run", f"solver = {scene.experiment.solver}; one factorisation of K_ff per DOF "
                f"partition ({part}): shared by {shared}")


def closed_form_steps(names: dict[str, str], wanted, detail: str) -> list[Step]:
    """The closed forms of C_M and C_m (eqs. 29-30), steps named by ``names``: run (``detail``) when wanted."""
    return [Step(names[t], "run", detail) if t in wanted else
            Step(names[t], "skip", f"{t} is not in [tensors] wanted = {list(wanted)}") for t in ("C_M", "C_m")]


def _dispersion_steps(scene: Scene) -> list[Step]:
    """[dispersion]: the Bloch branches and the long-wave expansion, or why they are skipped."""
    dp = scene.dispersion
    if not dp.enabled:
        why = "no [dispersion] section" if scene.assembly is not None else "closed-form-only scene (no [assembly])"
        return [Step("dispersion (Bloch waves)", "skip", f"{why}: no wave is computed"),
                Step("long-wave expansion", "skip", f"{why}")]
    kmax = f"{dp.k_max:g}/mm" if dp.k_max > 0 else "the boundary of the cell's first Brillouin zone"
    three = scene.dim == 3
    dirs = (", ".join("[" + ", ".join(f"{x:g}" for x in v) + "]" for v in dp.directions) if three
            else ", ".join(f"{a:g}" for a in dp.directions) + " deg")
    how = {"auto": "dense eigh up to 1500 DOFs, else shift-invert with one complex factorisation per wave vector",
           "dense": "dense eigh", "sparse": "shift-invert with one complex factorisation per wave vector",
           "subspace": "Rayleigh-Ritz on folded long waves with one real factorisation, shift-invert where its "
                       "error estimate exceeds the tolerance"}[dp.method]
    out = [Step("dispersion (Bloch waves)", "run", f"{dp.branches} lowest branches at {dp.n_k} wave vectors from "
                f"k = 0 to {kmax} along {dirs}, rho = {dp.rho:g} kg/m^3 (rattlers removed; method "
                f"{dp.method}: {how})")]
    if dp.long_wave:
        out.append(Step("long-wave expansion", "run", "exact c k^2 + d k^4 of the acoustic branches along "
                        f"{dirs} (one real factorisation of the periodic mode, 16 solves)"
                        + ("; spheres: L by its polarisation, T the mean of the transverse pair "
                           "(runtime/mechanics/longwave_labels.py)" if three else "")))
    else:
        out.append(Step("long-wave expansion", "skip", "[dispersion] long_wave = false"))
    if dp.models:
        out.append(Step("continua beside the branches", "run", f"{', '.join(dp.models)} along {dirs}: stable, "
                        "1 % and 5 % validity ranges against the acoustic branches followed by their modes "
                        "(fitted models on their own training directions)"))
    return out


def format_plan(scene: Scene, steps: list[Step]) -> str:
    lines = [f"scene {scene.name} ({scene.path})"]
    w = max(len(st.name) for st in steps)
    for st in steps:
        t = "" if st.seconds is None else f"  [{st.seconds:.3f} s]"
        lines.append(f"  {st.status.upper():4}  {st.name:<{w}}  {st.reason}{t}")
    n_run = sum(st.status == "run" for st in steps)
    n_ref = sum(st.status == "refused" for st in steps)
    if n_ref:
        lines.append(f"REFUSED: {n_ref} step(s) cannot run on this machine; nothing will run")
    else:
        lines.append(f"{n_run} steps run, {len(steps) - n_run} skipped")
    return "\n".join(lines)


def invert_from_hill(scene: Scene) -> bool:
    """The inversion fits the Hill averages ([invert] source = hill, or auto with [average] vrh)."""
    return scene.invert.source == "hill" or (scene.invert.source == "auto" and scene.average.vrh)
