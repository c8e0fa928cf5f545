"""Execution of a scene: the plan's steps in order, then the outputs.

sympy is imported (inside ``derive``) only to validate or derive an expression density, and
scipy's sparse solvers only when an assembly is identified.
"""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from grainmech.errors import NonFiniteResultError, RefusedError
from grainmech.runtime.scenes import dims, outdir
from grainmech.runtime.scenes.cache import ensure_harmonics, grainmech_version
from grainmech.runtime.scenes.plan import PRUNED, invert_from_hill, plan
from grainmech.runtime.scenes.render import jsonable, matrix_doc, render_outputs, write_atomic
from grainmech.runtime.scenes.schema import BUILDERS, AssemblyConfig, Scene, Step, harmonic_names
from grainmech.runtime.scenes.validate import scene_inputs
from grainmech.derive import notation

# ----------------------------------------------------------------------------- run

def check_finite(name: str, M, scene: Scene, source: str) -> np.ndarray:
    """``M`` as a float array, or :class:`NonFiniteResultError` naming the tensor and the inputs."""
    a = np.asarray(M, dtype=float)
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        d = scene.density
        dens = d.kind + (f" {d.coefficients}" if d.kind == "fourier" else
                         f" {d.expr!r} with {d.params}" if d.kind == "expression" else "")
        geom = (f"l = {scene.fabric.l:g} mm, N_p = {scene.fabric.N_p:g}/mm^2" if scene.fabric is not None
                else "the measured fabric")
        raise NonFiniteResultError(
            f"{scene.path.name}: {source} {name} has {int(bad.sum())} non-finite entries (first at {list(idx)}: "
            f"{a[idx]}); inputs: {dims.fmt_k(scene.contacts, scene.dim)}, "
            f"density {dens}, {geom}: the numbers overflow "
            "double precision; nothing was written")
    return a


def _density_harmonics(scene: Scene, harmonics: dict | None = None) -> dict:
    """a2..b6 of the scene's own density (closed-form scenes: for the inversion's 'measured' design);
    ``harmonics``: those of an expression density, from its cache entry."""
    d = scene.density
    if d.kind == "isotropic":
        return {k: 0.0 for k in harmonic_names()}
    if d.kind == "fourier":
        return {k: float(d.coefficients.get(k, 0.0)) for k in harmonic_names()}
    if harmonics is not None:
        return dict(harmonics)
    from grainmech.derive import density as dens

    a, b, _ = dens.parse_density(d.expr).harmonics_numeric(d.params or None, order=6)
    a0 = a[0] if d.normalize else 1.0
    return {f"{ab}{m}": float((a if ab == "a" else b)[m] / a0) for m in notation.HARMONIC_ORDERS for ab in ("a", "b")}


def build_assembly(a: AssemblyConfig):
    """The builder of ``a.builder`` called with the scene's options (or the file loaded)."""
    import importlib

    module, name = BUILDERS[a.builder]
    fn = getattr(importlib.import_module(module), name)
    return fn(a.path) if a.builder == "file" else fn(**a.options)


class _Clock:
    """Runs the steps of a plan in order, timing each, reporting progress."""

    def __init__(self, steps: list[Step], progress):
        self.by_name = {st.name: st for st in steps}
        self.progress = progress

    def start(self, name: str) -> Step:
        st = self.by_name[name]
        if self.progress:
            self.progress(f"{st.name}: {st.reason}")
        st._t0 = time.perf_counter()
        return st

    def stop(self, st: Step, extra: float = 0.0) -> None:
        st.seconds = time.perf_counter() - st._t0 + extra
        del st._t0

    def find(self, prefix: str) -> Step | None:
        return next((st for n, st in self.by_name.items() if n.startswith(prefix)), None)


def progress_notice(progress):
    """One-line notices (a cache file regenerated) go where the progress goes, else to stderr."""
    if progress is not None:
        return progress
    import sys

    return lambda msg: print(f"grainmech: {msg}", file=sys.stderr)


def run_scene(scene: Scene, progress=None) -> dict:
    """Execute :func:`plan` and write the outputs; returns the results (the JSON document).

    ``progress(message)`` (e.g. ``print`` to stderr) is called before each step that runs.
    """
    if scene.refusals:
        raise RefusedError("; ".join(scene.refusals))
    t_start = time.perf_counter()
    steps = plan(scene)
    clock = _Clock(steps, progress)
    wanted = scene.tensors.wanted
    result: dict = {"scene": scene.name, "description": scene.description, "file": str(scene.path),
                    "grainmech_version": grainmech_version(),
                    **dims.result_header(scene), "density": _density_doc(scene)}
    if scene.dim == 3:
        result["dim"] = 3

    harmonics = None
    st = clock.by_name["derive density module"]
    if scene.density.kind == "expression":
        # checked now (not when planned): a cache file that changed since is not used, only data is read
        if st.status == "run":
            st = clock.start(st.name)
        entry, path, cached = ensure_harmonics(scene, notice=progress_notice(progress))
        if st.status == "run":
            clock.stop(st)
        elif not cached:            # never let the plan claim what did not happen
            st.status = "run"
            st.reason += "; when the run started the entry was not usable: the harmonics were computed again"
        harmonics = entry["harmonics"]
        result["density"].update(harmonics=dict(harmonics), harmonics_method=entry["method"], A0=entry["A0"],
                                 error_bound=entry["error_bound"], cache=None if path is None else str(path))
    mod = dims.closed_form_module(scene)
    result["density"]["module"] = dims.module_label(scene)
    prune = clock.by_name.get("prune k_ns terms")
    if prune is not None and prune.status == "run" and not all(hasattr(mod, f) for f in PRUNED.values()):
        prune.status = "skip"       # never let the plan claim what did not happen
        prune.reason += "; the module has no pruned kernels: the full functions ran with k_ns = 0"

    fabric = None
    ident = None
    if scene.assembly is not None:
        from grainmech.runtime.mechanics.contacts import find_contacts
        from grainmech.runtime.mechanics.identify import identify

        st = clock.start("build assembly")
        asm = build_assembly(scene.assembly)
        clock.stop(st)
        st = clock.start("contacts and fabric")
        contacts = find_contacts(asm.centres, asm.radii, asm.cell)
        clock.stop(st)
        for t in wanted:
            clock.start(clock.find(f"experiment {t}").name)
        fac = clock.by_name.get("factorisation")
        c = scene.contacts
        t0 = time.perf_counter()
        ident = identify(asm, k_n=c.k_n, k_s=c.k_s, k_ns=c.k_ns, G=c.G, tensors=wanted, bc=scene.experiment.bc,
                         method=scene.experiment.method, solver=scene.experiment.solver, contacts=contacts,
                         G_t=c.G_t)
        wall = time.perf_counter() - t0
        diag = ident.diagnostics
        for t in wanted:
            est = clock.find(f"experiment {t}")
            del est._t0
            est.seconds = float(diag["tensors"][t].get("solve_seconds", 0.0))
        if fac is not None:
            factors = [f for f in diag.get("factors", []) if f["n"]]
            fac.seconds = float(diag.get("factor_seconds", 0.0))
            fac.reason += (f"; executed: {len(factors)} factorisation(s) ("
                           + ", ".join(f"{f['solver']}, n = {f['n']}" for f in factors)
                           + f") for {len(wanted)} experiment(s)") if factors else "; executed: no free DOFs"
        rot = clock.by_name["rotational DOFs"]
        if bool(diag.get("rotations")) != (rot.status == "run"):  # never let the plan claim what did not happen
            rot.status = "run" if diag.get("rotations") else "skip"
            rot.reason += f"; identify reported rotations = {diag.get('rotations')}"
        fabric = ident.fabric
        result["assembly"] = {"config": jsonable(asdict(scene.assembly)), "name": asm.name,
                              "n_grains": asm.n_grains,
                              **({"volume_mm3": asm.volume} if asm.dim == 3 else {"area_mm2": asm.area}),
                              "packing_fraction": asm.packing_fraction, "identify_seconds": wall}
        result["identified"] = {t: matrix_doc(t, check_finite(t, getattr(ident, t), scene, "identified"))
                                for t in wanted}
        result["identify_diagnostics"] = diag
        result["fabric"] = fabric.to_dict()
    else:
        result["fabric"] = {"l": scene.fabric.l, "N_p": scene.fabric.N_p, "l2N_p": scene.fabric.l2N_p,
                            "l4N_p": scene.fabric.l4N_p, "source": "[fabric]"}

    cf_steps = [clock.find(f"closed form {t}") for t in ("C_M", "C_m", "A^g", "A^u")]
    cf_steps = [x for x in cf_steps if x is not None and x.status == "run"]
    t0 = time.perf_counter()
    if progress:
        for x in cf_steps:
            progress(f"{x.name}: {x.reason}")
    with np.errstate(all="ignore"):      # overflow is reported by check_finite, naming the tensor
        forms = dims.closed_forms(scene, mod, fabric, harmonics)
        closed = {t: check_finite(t, M, scene, "closed-form") for t, M in forms.items()}
    dt = (time.perf_counter() - t0) / max(len(cf_steps), 1)
    for x in cf_steps:
        x.seconds = dt
    result["closed_form"] = {t: matrix_doc(t, M) for t, M in closed.items()}

    primary = {t: getattr(ident, t) for t in wanted} if ident is not None else closed
    st = clock.by_name["VRH rotation average (Section 4.2)"]
    hill = None
    if st.status == "run":
        from grainmech.runtime.continuum.averaging import vrh      # the dimension is the tensors' own

        st = clock.start(st.name)
        avg = {t: vrh(M, t) for t, M in primary.items()}
        for t, a in avg.items():
            for which in ("voigt", "reuss", "hill"):
                check_finite(t, getattr(a, which), scene, f"{which.capitalize()} average of the")
        clock.stop(st)
        hill = {t: a.hill for t, a in avg.items()}
        result["average"] = {t: {"voigt": matrix_doc(t, a.voigt), "reuss": matrix_doc(t, a.reuss),
                                 "hill": matrix_doc(t, a.hill), "rank": a.rank, "note": a.note}
                             for t, a in avg.items()}
    st = clock.by_name["invert to grain-pair constants (Section 4.3)"]
    if st.status == "run":
        from grainmech.runtime.continuum import invert as inv

        st = clock.start(st.name)
        fab = fabric if fabric is not None else _closed_fabric(scene, harmonics)
        source = hill if (ident is not None and invert_from_hill(scene)) else primary
        res = inv.invert_all(source, fab, scene.invert.density)      # the dimension is the fabric's
        models = inv.model_tensors(res, fab)
        model = {t: check_finite(t, M, scene, "model (inverted constants)") for t, M in models.items()}
        clock.stop(st)
        result["inversion"] = {t: dict(r.to_dict(), model=matrix_doc(t, model[t])) for t, r in res.items()}
        result["inversion_source"] = ("hill" if source is hill else "identified" if ident is not None
                                      else "closed_form")

    if scene.dispersion.enabled and scene.dim == 3:
        from grainmech.runtime.scenes.dispersion_3d import dispersion_3d

        result["dispersion"] = dispersion_3d(scene, asm, clock)
    elif scene.dispersion.enabled:
        result["dispersion"] = _dispersion(scene, asm, clock)

    st = clock.start("write outputs")
    result["seconds"] = time.perf_counter() - t_start
    result["plan"] = [asdict(x) for x in steps]
    texts = render_outputs(result, scene.output.formats)   # everything rendered before anything is written
    # swapped in whole (old or new, never mixed), and only over a folder it may replace (outdir.check_replaceable)
    outdir.write_folder(scene.output.dir, texts, write_atomic, kind="scene", inputs=scene_inputs(scene))
    clock.stop(st)
    result["plan"] = [asdict(x) for x in steps]
    result["outputs"] = [str(scene.output.dir / f) for f in texts]
    return result


def nan_to_none(x):
    """The kinetic-energy shares are NaN for L and T at k = 0 (no direction): null in the outputs."""
    if isinstance(x, list):
        return [nan_to_none(v) for v in x]
    return None if x != x else x


def continua(asm, dp, c) -> dict:
    """[dispersion] models: per model and direction ``stable`` and the validity ranges (``wave_models.study``)."""
    from grainmech.runtime.mechanics.wave_models import study

    r = study(asm, k_n=c.k_n, k_s=c.k_s, k_ns=c.k_ns, G=c.G, rho=dp.rho, directions_deg=dp.directions,
              k_max=dp.k_max if dp.k_max > 0 else None, n_k=dp.n_k, models=dp.models, method=dp.method)
    return continua_document(r, dp.models, lambda e: {"direction_deg": e["angle_deg"]})


def continua_document(r: dict, models, where) -> dict:
    """The ``continua`` part of a scene's dispersion document from a study ``r`` (``wave_models.study`` or
    ``wave_models_3d.study_3d``): per model and direction ``where(entry)`` (the direction's key), ``stable``, the
    validity ranges (or why none), and the lowest optical branch where the model has one that was judged (its
    cut-off, error and validity; no branches)."""
    per = {}
    for m in models:
        rows = []
        for e in r["directions"]:
            me = e["models"][m]
            row = {**where(e), "stable": me["stable"], "validity": me["validity"],
                   **{k: me[k] for k in ("refused", "null") if k in me}}
            opt = (e.get("optical") or {}).get("models", {}).get(m)
            if opt is not None and "cutoff_rad_s" in opt:
                row["optical"] = {k: v for k, v in opt.items() if k != "omega"}
            rows.append(row)
        per[m] = rows
    return {"models": per, "training_directions_deg": r.get("training_directions_deg", []),
            "identified": r.get("identified", {}), "warnings": r["warnings"]}


def branch_entry(where: dict, res, k_mag, k_max: float, zone: float) -> dict:
    """One direction's Bloch branches in a scene's ``dispersion`` document (disks and spheres): ``where`` names
    the direction, ``res`` the :class:`~grainmech.runtime.mechanics.dispersion.Dispersion` at ``|k|`` = ``k_mag``."""
    from grainmech.runtime.mechanics.dispersion import SHARES_NULL_REASON

    return {**where, "k_max_mm": k_max, "zone_boundary_mm": zone, "k_mm": np.asarray(k_mag).tolist(),
            "omega_rad_s": res.omega.tolist(), "labels": list(res.labels),
            "shares_LTR": nan_to_none(res.shares.tolist()), "method": res.diagnostics["method"],
            **({"shares_null": SHARES_NULL_REASON} if np.isnan(res.shares).any() else {})}


def dispersion_document(dp, bs, branches: list) -> dict:
    """The head of a scene's ``dispersion`` document: densities, the ``k_max`` rule, units, the branches."""
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3

    return {"rho_kg_m3": dp.rho, "rho_bar_kg_m3": bs.mean_density / KG_PER_M3,
            "k_max_mm": dp.k_max if dp.k_max > 0 else None,
            "k_max_rule": "given" if dp.k_max > 0 else "the first Brillouin zone of the cell along each direction",
            "units": {"k": "1/mm", "omega": "rad/s", "c": "GPa", "d": "kN (GPa mm^2)"},
            "n_dofs": bs.n_dofs, "directions": branches}


def long_wave_skipped(clock, dp, bs) -> bool:
    """Whether the plan's long-wave step is skipped, marking it so: asked for, but ``K(0)`` has a
    uniform-rotation null mode, so the expansion does not apply (never let the plan claim what did not happen)."""
    if not (dp.long_wave and bs.n_acoustic != bs.dim):
        return False
    step = clock.by_name["long-wave expansion"]
    step.status = "skip"
    step.reason = ("K(0) has a uniform-rotation null mode (rotations carry stiffness, no contact has K_s): the "
                   f"expansion covers the {('two', 'three')[bs.dim - 2]} translational acoustic branches only")
    return True


def _dispersion(scene: Scene, asm, clock: _Clock) -> dict:
    """[dispersion]: the branches along each direction and (``long_wave``) the exact ``c``, ``d`` there."""
    from grainmech.runtime.mechanics.dispersion import bloch_system, direction, dispersion

    dp, c = scene.dispersion, scene.contacts
    st = clock.start("dispersion (Bloch waves)")
    bs = bloch_system(asm, k_n=c.k_n, k_s=c.k_s, k_ns=c.k_ns, G=c.G, rho=dp.rho)
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary

    # k_max = 0: along each direction the boundary of the cell's first Brillouin zone, beyond which the
    # branches are folded (the rule of `grainmech dispersion`, wave_models.study)
    b_rec = reciprocal(bs.cell)
    branches = []
    for angle in dp.directions:
        zone = zone_boundary(b_rec, (np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle))))
        k_max = dp.k_max if dp.k_max > 0 else zone
        k = direction(angle, k_max, dp.n_k)
        res = dispersion(None, k, k_n=c.k_n, k_s=c.k_s, n_branches=dp.branches, bloch=bs, return_modes=False,
                         method=dp.method)
        branches.append(branch_entry({"direction_deg": angle}, res, np.hypot(k[:, 0], k[:, 1]), k_max, zone))
    out = dispersion_document(dp, bs, branches)
    clock.stop(st)
    if not long_wave_skipped(clock, dp, bs) and dp.long_wave:
        from grainmech.runtime.mechanics.longwave import long_wave

        st = clock.start("long-wave expansion")
        lw = long_wave(asm, k_n=c.k_n, k_s=c.k_s, k_ns=c.k_ns, G=c.G, rho=dp.rho, bloch=bs,
                       solver=scene.experiment.solver)
        t = np.deg2rad(np.asarray(dp.directions, dtype=float))
        cc, dd = lw.coefficients(np.stack([np.cos(t), np.sin(t)], axis=1))   # unit vectors [m, 2]
        out["long_wave"] = {"directions_deg": list(dp.directions), "c": cc.tolist(), "d": dd.tolist()}
        clock.stop(st)
    if dp.models:
        st = clock.start("continua beside the branches")
        out["continua"] = continua(asm, dp, c)
        clock.stop(st)
    for b in branches:
        check_finite("omega", b["omega_rad_s"], scene, "dispersion")
    return out


def _closed_fabric(scene: Scene, harmonics: dict | None = None):
    from grainmech.runtime.mechanics.contacts import Fabric

    f = scene.fabric
    h = _density_harmonics(scene, harmonics)
    return Fabric(N_p=f.N_p, l2N_p=f.l2N_p, l4N_p=f.l4N_p, harmonics=h, harmonics_l2=h, harmonics_l4=h)


def _density_doc(scene: Scene) -> dict:
    d = scene.density
    out = {"kind": d.kind}
    if d.kind == "fourier":
        out["coefficients"] = dict(d.coefficients)
    if d.kind == "expression":
        out.update(expr=d.expr, params=dict(d.params), normalize=d.normalize)
    return out
