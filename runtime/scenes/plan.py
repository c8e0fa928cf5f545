"""The plan of a scene: the steps :func:`grainmech.runtime.scenes.execute.run_scene` runs, what it
skips, and why; ``grainmech run --plan`` prints it without any heavy work.
"""

from __future__ import annotations

from grainmech.runtime.scenes.cache import CONFIRM_TOL, densities_dir, lookup
from grainmech.runtime.scenes.schema import TENSORS, ContactsConfig, Scene, Step

# ----------------------------------------------------------------------------- plan

def _fmt_k(c: ContactsConfig) -> str:
    return f"K_n = {c.k_n:g}, K_s = {c.k_s:g}, K_ns = {c.k_ns:g} kN/mm, G = {c.G:g} kN mm"


def _rotations_dropped(c: ContactsConfig) -> bool:
    return c.k_s == 0 and c.k_ns == 0 and c.G == 0


def _module_label(scene: Scene) -> str:
    k = scene.density.kind
    if k == "isotropic":
        return "generated/closed_forms_2d.py"
    return "generated/fourier_2d.py"        # fourier, measured, and expression (its cached harmonics)


#: The k_ns-free kernels of every generated module (``grainmech.derive.codegen.function_specs``).
PRUNED = {"C_M": "C_M_no_kns", "C_m": "C_m_no_kns", "A_g": "A_g_no_kns"}


def _pruned_names(scene: Scene, wanted_fns) -> tuple[dict[str, str] | None, str]:
    """``({fn: fn_no_kns}, where)`` of the pruned (k_ns-free) kernels the run will call, or
    ``(None, why)`` when the module lacks one.

    The committed modules are imported (numpy only): ``generated/closed_forms_2d.py`` for the
    isotropic density, ``generated/fourier_2d.py`` for every other (an expression density enters it
    through its cached harmonics).  ``_closed_forms`` calls them whenever k_ns = 0 and the module has them.
    """
    names = {f: PRUNED[f] for f in wanted_fns}
    from grainmech.generated import closed_forms_2d, fourier_2d

    iso = scene.density.kind == "isotropic"
    label, mod = ("closed_forms_2d", closed_forms_2d) if iso else ("fourier_2d", fourier_2d)
    missing = [n for n in names.values() if not hasattr(mod, n)]
    return (None, f"generated/{label}.py has no {', '.join(missing)}") if missing else \
        (names, f"generated/{label}.py")


def plan(scene: Scene) -> list[Step]:
    """What :func:`run_scene` will do, step by step, and what it skips and why (no heavy work)."""
    if scene.dim == 3:
        from grainmech.runtime.scenes.scene_3d import plan_3d

        return plan_3d(scene)        # spheres: the same step names, the 3-D modules and sizes
    s: list[Step] = []
    c, d, wanted = scene.contacts, scene.density, scene.tensors.wanted
    asm = scene.assembly

    # -- density -> closed-form module
    if d.kind == "isotropic":
        s.append(Step("derive density module", "skip", "isotropic density: the committed "
                      "generated/closed_forms_2d.py (eqs. 35-37) is used; nothing to derive"))
    elif d.kind == "fourier":
        coeffs = ", ".join(f"{k} = {v:g}" for k, v in d.coefficients.items()) or "all zero"
        s.append(Step("derive density module", "skip", f"Fourier density ({coeffs}): the committed "
                      "generated/fourier_2d.py (exact in a2..b6) is used; nothing to derive"))
    elif d.kind == "measured":
        s.append(Step("derive density module", "skip", "measured density: the harmonics of the assembly's "
                      "contact directions go into the committed generated/fourier_2d.py; nothing to derive"))
    else:
        entry, p, why = lookup(scene)          # InputError for a cache folder that is a link
        at = ", ".join(f"{k} = {v:g}" for k, v in d.params.items())
        what = f"xi = {d.expr!r}" + (f" at {at}" if at else "") + (" (normalised)" if d.normalize else "")
        if entry is not None:
            s.append(Step("derive density module", "skip", f"cached: {p} holds the harmonics a2..b6 of {what} "
                          "(data: key = sha256 of the density text, normalize flag, parameter values, grainmech "
                          "version, derive sources; the file's sha256 in its name; confirmed by a quadrature of xi "
                          f"to {CONFIRM_TOL:g}); evaluated by the committed generated/fourier_2d.py"))
        elif not why:
            s.append(Step("derive density module", "run", f"derive: no cached harmonics for {what}; reduce xi to "
                          "a2..b6 (grainmech.derive.density: exact, else the trapezoid rule), write them as JSON "
                          f"to {densities_dir(scene)} (when a quadrature of xi confirms them); evaluated by the "
                          "committed generated/fourier_2d.py"))
        else:
            s.append(Step("derive density module", "run", f"recompute: the cached harmonics of {what} are not "
                          f"used ({'; '.join(why)}); a cache file is never imported: the harmonics are computed "
                          "again and written as JSON; evaluated by the committed generated/fourier_2d.py"))

    # -- assembly and experiments
    if asm is None:
        for name in ("build assembly", "contacts and fabric", "identification experiments"):
            s.append(Step(name, "skip", "closed-form-only scene (no [assembly]): no assembly is built and "
                          "scipy.sparse / the solvers are never imported"))
    else:
        opts = ", ".join(f"{k} = {list(v) if isinstance(v, tuple) else v}" for k, v in asm.options.items())
        what = f"assembly file {asm.path}" if asm.builder == "file" else f"builder {asm.builder} ({opts})"
        what += f": {asm.n_grains} grains" if asm.n_grains else ""
        if scene.refusals:
            s.append(Step("build assembly", "refused", "; ".join(scene.refusals)))
        else:
            s.append(Step("build assembly", "run", what))
        s.append(Step("contacts and fabric", "run", "periodic neighbour search; N_p, l^2 N_p, l^4 N_p, harmonics"))
        if _rotations_dropped(c):
            s.append(Step("rotational DOFs", "skip", "K_s = 0 and G = 0 (so K_ns = 0): no energy depends on a "
                          "rotation; identify drops the w DOFs (2 DOFs per grain instead of 3)"))
        else:
            s.append(Step("rotational DOFs", "run", f"kept (K_s = {c.k_s:g}, K_ns = {c.k_ns:g}, G = {c.G:g}): "
                          "3 DOFs per grain (u1, u2, w)"))
        bc = scene.experiment.bc
        s += experiment_steps(wanted, lambda t: f"bc = {bc}, method = {scene.experiment.method}"
                              + ("; where the assembly carries no anchor branches identify also runs the "
                                 "'longest' anchor rule (same partition) for the sensitivity report"
                                 if bc == "paper" and t != "C_M" and asm.builder != "paper" else ""))
        s.append(factorisation_step(scene, "grain", ", ".join(wanted) + (" (one partition)" if len(wanted) > 1
                                                                         else "")))

    # -- closed forms (eqs. 29-31)
    geom = ("l, N_p of [fabric]" if asm is None else
            "the measured fabric (l^2 N_p, l^4 N_p" + (", harmonics" if d.kind == "measured" else "") + ")")
    s += closed_form_steps({"C_M": "closed form C_M (eqs. 29, 35)", "C_m": "closed form C_m (eqs. 30, 36)"}, wanted,
                           f"{_module_label(scene)} at {_fmt_k(c)}, {geom}")
    if "A" in wanted:
        s.append(Step("closed form A^g (eqs. 31a, 37)", "run", f"{_module_label(scene)}, {geom}"))
        if c.G == 0:
            s.append(Step("closed form A^u (eqs. 31b, 37)", "skip",
                          "G = 0: A^u is linear in G and vanishes identically; not evaluated (A = A^g)"))
        else:
            s.append(Step("closed form A^u (eqs. 31b, 37)", "run", f"G = {c.G:g} kN mm: A = A^g + A^u"))
    else:
        s.append(Step("closed form A (eq. 31)", "skip", f"A is not in [tensors] wanted = {list(wanted)}"))
    fns = [f for t in wanted for f in {"C_M": ["C_M"], "C_m": ["C_m"], "A": ["A_g"]}[t]]
    if c.k_ns == 0:
        pruned, where = _pruned_names(scene, fns)
        if pruned:
            s.append(Step("prune k_ns terms", "run", "k_ns = 0: the pruned kernels "
                          + ", ".join(pruned.values()) + f" of {where} are evaluated (no k_ns terms computed)"))
        else:
            s.append(Step("prune k_ns terms", "skip", f"k_ns = 0, but {where}: the full generated functions are "
                          "evaluated with k_ns = 0; nothing is pruned"))
    else:
        s.append(Step("prune k_ns terms", "skip", f"k_ns = {c.k_ns:g} != 0: the k_ns terms are needed"))

    # -- averaging, inversion, outputs
    subject = "identified unit-cell tensors" if asm is not None else "closed-form tensors"
    if not scene.average.vrh:
        s.append(Step("VRH rotation average (Section 4.2)", "skip", "[average] vrh = false"))
    elif asm is None and d.kind == "isotropic":
        s.append(Step("VRH rotation average (Section 4.2)", "skip", "isotropic density: the closed forms are "
                      "rotation invariant, so Voigt = Reuss = Hill = the tensor itself; not computed"))
    else:
        s.append(Step("VRH rotation average (Section 4.2)", "run", f"Voigt, Reuss, Hill of the {subject}: "
                      + ", ".join(wanted)))
    if not scene.invert.enabled:
        s.append(Step("invert to grain-pair constants (Section 4.3)", "skip", "[invert] enabled = false"))
    else:
        src = ("closed-form tensors" if asm is None else "Hill averages" if _invert_hill(scene)
               else "identified unit-cell tensors")
        s.append(Step("invert to grain-pair constants (Section 4.3)", "run",
                      f"least squares on the {src}, density = {scene.invert.density}: " + ", ".join(wanted)))
    s += _dispersion_steps(scene)
    s.append(Step("write outputs", "run", f"{', '.join(scene.output.formats)} into {scene.output.dir} "
                  "(written into a new folder beside it, then swapped in whole: old or new, never mixed)"))
    if scene.refusals and asm is None:
        s.insert(0, Step("scene", "refused", "; ".join(scene.refusals)))
    return s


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
    kmax = f"{dp.k_max:g}/mm" if dp.k_max > 0 else "pi/d (d the mean grain diameter)"
    dirs = ", ".join(f"{a:g}" for a in dp.directions)
    how = {"auto": "dense eigh up to 1500 DOFs, else shift-invert with one complex factorisation per wave vector",
           "dense": "dense eigh", "sparse": "shift-invert with one complex factorisation per wave vector",
           "subspace": "Rayleigh-Ritz on folded long waves with one real factorisation, shift-invert where its "
                       "error estimate exceeds the tolerance"}[dp.method]
    out = [Step("dispersion (Bloch waves)", "run", f"{dp.branches} lowest branches at {dp.n_k} wave vectors from "
                f"k = 0 to {kmax} along {dirs} deg, rho = {dp.rho:g} kg/m^3 (rattlers removed; method "
                f"{dp.method}: {how})")]
    if dp.long_wave:
        out.append(Step("long-wave expansion", "run", "exact c k^2 + d k^4 of the acoustic branches along "
                        f"{dirs} deg (one real factorisation of the periodic mode, 16 solves)"))
    else:
        out.append(Step("long-wave expansion", "skip", "[dispersion] long_wave = false"))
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


def _invert_hill(scene: Scene) -> bool:
    return scene.invert.source == "hill" or (scene.invert.source == "auto" and scene.average.vrh)
