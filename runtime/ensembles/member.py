"""One ensemble member, as a Dask task: build (or reuse) its packing, run its scene, store the result.

:func:`run_member` runs in a worker process.  Its argument and its return value are small
(a task description of a few hundred bytes; a record of status, seconds and worker): the packing
(npz) and the result (JSON) go to the store (:mod:`grainmech.runtime.ensembles.store`), never through
the scheduler.  A member that fails for its own reason (bad input found late, a floppy assembly, a
solver error, a non-finite result) is recorded in the store with its error and returns a
``failed`` record; a worker that dies leaves the member's "running" marker behind and Dask runs the
task again on another worker, where it recomputes everything from its inputs, so the numbers are
those of an uninterrupted run.
"""

from __future__ import annotations

import os
import shutil
import socket
import time
import traceback
from pathlib import Path

import numpy as np


def task_of(member, store_root, allow_outside: bool = False) -> dict:
    """The (small, plain) description of ``member`` that travels to a worker (``allow_outside``: the
    ensemble's --allow-outside, under which the member's scene paths were validated)."""
    from grainmech.runtime.ensembles.ensemble import to_toml

    return {"key": member.key, "packing_key": member.packing_key, "label": member.label,
            "inputs": member.inputs, "packing_inputs": member.packing_inputs,
            "toml": to_toml(member.doc), "scene_path": str(member.scene.path), "store": str(store_root),
            "allow_outside": bool(allow_outside), "out": str(member.scene.output.dir)}


def _build(scene):
    """The assembly of the member's [assembly]: the scene's own builder with its validated options."""
    from grainmech.runtime.scenes.execute import build_assembly

    return build_assembly(scene.assembly)


def _packing(store, task: dict, scene) -> tuple[Path, bool]:
    """The npz of the member's packing: from the store if it is there and intact, else built and stored."""
    from grainmech.runtime.ensembles.store import StoreError

    key = task["packing_key"]
    try:
        return store.check_packing(key), False
    except StoreError:
        pass
    return store.put_packing(key, task["packing_inputs"], _build(scene)), True


def build_packing(task: dict) -> dict:
    """A Dask task that builds one packing shared by several members before they start (so no two
    workers build the same packing); returns ``{key, status, seconds, error}``."""
    from grainmech.runtime.scenes import scene as sc
    from grainmech.runtime.ensembles.store import Store

    t0 = time.perf_counter()
    try:
        # the output folder the main process validated (the command line's --out may be anywhere); a member
        # never writes it
        out = task.get("out")
        scene = sc.parse_scene(task["toml"], Path(task["scene_path"]), out=None if out is None else Path(out),
                               allow_outside=task.get("allow_outside", False))
        _, built = _packing(Store(task["store"]), task, scene)
        return {"key": task["packing_key"], "status": "done", "built": built, "seconds": time.perf_counter() - t0,
                "error": None}
    except Exception as exc:  # reported by each member that needs it
        return {"key": task["packing_key"], "status": "failed", "built": False, "seconds": time.perf_counter() - t0,
                "error": f"packing: {type(exc).__name__}: {exc}"}


def member_payload(result: dict) -> dict:
    """The numbers of a scene result, without what differs from run to run (timings, paths)."""
    drop = ("seconds", "outputs", "file", "plan")
    out = {k: v for k, v in result.items() if k not in drop}
    diag = dict(out.get("identify_diagnostics") or {})
    for k in [k for k in diag if k.endswith("seconds")]:
        diag.pop(k)
    if "tensors" in diag:
        diag["tensors"] = {t: {k: v for k, v in d.items() if not k.endswith("seconds")}
                           for t, d in diag["tensors"].items()}
    if "factors" in diag:
        diag["factors"] = [{k: v for k, v in f.items() if not k.endswith("seconds")} for f in diag["factors"]]
    if out.get("identify_diagnostics"):
        out["identify_diagnostics"] = diag      # without its timings, even when nothing else is left
    if "assembly" in out:
        out["assembly"] = {k: v for k, v in out["assembly"].items() if k not in ("identify_seconds", "config")}
    out["steps"] = [{"name": s["name"], "status": s["status"]} for s in result.get("plan", [])]
    return out


def spectral_payload(asm, spec: dict, contacts, rho: float) -> dict:
    """The member's plane-wave spectral functions for ``[ensemble.spectral]`` ``spec``
    (:func:`grainmech.runtime.ensembles.spectral_section.spectral_config`): per requested ``|k|`` the cell's nearest
    reciprocal-lattice vector along ``spec["direction"]``, and per polarisation the peak ``omega``, the width
    ``gamma`` and their uncertainties (rad/s, :mod:`grainmech.runtime.mechanics.spectral`).  A ``|k|`` nearer to
    0 than to any lattice vector of this cell (shorter than half its smallest one) is listed under
    ``skipped`` with the reason; one Bloch system serves every wave vector.  Spheres (a ``direction`` vector [3]):
    the nearest vector of the 3-D reciprocal lattice, the polarisations ``longitudinal``, ``transverse1``,
    ``transverse2`` of :mod:`grainmech.runtime.mechanics.spectral` (a fixed frame of ``k``, not sorted by anything
    measured, so each transverse one is unbiased) and the twisting stiffness of the scene."""
    from grainmech.runtime.mechanics.dispersion import bloch_system
    from grainmech.runtime.mechanics.spectral import lattice_wavevectors, lattice_wavevectors_3d, spectral_functions

    three = isinstance(spec["direction"], list)
    extra = {}
    if three:
        from grainmech.runtime.scenes.dims import G_t_of

        extra["G_t"] = G_t_of(contacts)
    bs = bloch_system(asm, k_n=contacts.k_n, k_s=contacts.k_s, k_ns=contacts.k_ns, G=contacts.G, rho=rho, **extra)
    rows, skipped = [], []
    for k_req in spec["k"]:
        try:
            kv = (lattice_wavevectors_3d if three else lattice_wavevectors)(bs.cell, spec["direction"], [k_req])[0]
        except ValueError as exc:
            skipped.append({"k_requested": k_req, "reason": str(exc)})
            continue
        fns = spectral_functions(None, kv, k_n=contacts.k_n, k_s=contacts.k_s, polarisations=spec["polarisations"],
                                 n_steps=spec["steps"], bloch=bs)
        k = float(np.linalg.norm(kv)) if three else float(np.hypot(*kv))   # disks: the numbers they always had
        pols = {f.polarisation: {"omega": f.omega, "omega_error": f.omega_error, "gamma": f.gamma,
                                 "gamma_error": f.gamma_error, "eta": f.eta} for f in fns}
        if len(pols) == bs.dim:
            for v, spacing in zip(pols.values(), mode_spacings(bs.cell, k, [v["omega"] for v in pols.values()])):
                v["mode_spacing"] = spacing
        rows.append({"k_requested": k_req, "wavevector": kv.tolist(), "k": k, "polarisations": pols})
    return {("direction" if three else "direction_deg"): spec["direction"], "steps": spec["steps"],
            "units": {"k": "1/mm", "omega": "rad/s"}, "wavevectors": rows, "skipped": skipped}


def mode_spacings(cell, k: float, omegas) -> list[float]:
    """The cell's mode spacing ``1 / g(omega)`` near each peak ``omega`` of ``omegas`` (one per polarisation, rad/s)
    at ``|k| = k``: the acoustic density of states of a cell of area ``A`` (disks) or volume ``V`` (spheres) with
    the speeds ``c_p = omega_p / k``, ``g = A omega sum_p c_p^-2 / (2 pi)`` in 2-D and
    ``g = V omega^2 sum_p c_p^-3 / (2 pi^2)`` in 3-D (docs/dispersion.md): a width below it is a plane wave split
    over a few modes, not a damping."""
    size = abs(float(np.linalg.det(np.asarray(cell, dtype=float))))
    dim = int(np.shape(cell)[0])
    inv = sum((k / w) ** dim for w in omegas)
    if dim == 2:
        return [2.0 * np.pi / (size * w * inv) for w in omegas]
    return [2.0 * np.pi ** 2 / (size * w ** 2 * inv) for w in omegas]


def check_result_finite(payload: dict) -> None:
    """A non-finite tensor entry (written as null by the scene's JSON) is the member's error."""
    import math

    for src in ("identified", "closed_form"):
        for kind, doc in payload.get(src, {}).items():
            _finite_matrix(f"{src} {kind}", doc["matrix"], math)
    for kind, avg in payload.get("average", {}).items():
        _finite_matrix(f"hill {kind}", avg["hill"]["matrix"], math)


def _finite_matrix(what: str, M, math) -> None:
    for i, row in enumerate(M):
        for j, v in enumerate(row):
            if v is None or not math.isfinite(v):
                from grainmech.errors import NonFiniteResultError

                raise NonFiniteResultError(f"non-finite result: {what}[{i}][{j}] = {v!r}")


def run_member(task: dict, packing: dict | None = None) -> dict:
    """Compute one member and store it; returns ``{key, status, seconds, worker, packing_built, error}``.

    ``status`` is "done" or "failed" (the error is in the record and in ``<store>/failed/``).
    ``packing``: the record of the :func:`build_packing` task this member waited for, if any (a
    failed packing fails the member with its error instead of building it again).
    """
    from dataclasses import replace

    from grainmech.runtime.scenes import scene as sc
    from grainmech.runtime.ensembles.store import Store

    t0 = time.perf_counter()
    store = Store(task["store"])
    key = task["key"]
    worker = f"{socket.gethostname()}:{os.getpid()}"
    store.mark_running(key, task["label"])
    scratch = store.scratch(key)
    built = False
    try:
        if packing is not None and packing["status"] != "done":
            raise RuntimeError(packing["error"])
        scene_path = Path(task["scene_path"])
        scratch.mkdir(parents=True, exist_ok=True)
        # The member's own paths are checked by the scene rule (inside the scene's folder); its output goes
        # to a scratch folder of the store, given the way the command line's --out is.
        scene = sc.parse_scene(task["toml"], scene_path, out=scratch, allow_outside=task.get("allow_outside", False))
        run = replace(scene, output=replace(scene.output, formats=("json",)))
        if scene.assembly is not None:
            npz, built = _packing(store, task, scene)
            # The packing is read from the store, the one folder besides the scene's that a member may
            # read: store_assembly refuses a path that leaves the store root and checks the file's declared
            # sizes before loading it, and _packing returned it only after its sha256 matched the store's
            # record.  No other path of the scene is allowed out of its folder by this.
            run = replace(run, assembly=sc.store_assembly(npz, store.root, file=scene_path.name))
        result = sc.run_scene(run)
        payload = member_payload(result)
        spec = task["inputs"].get("spectral")
        if spec is not None:
            payload["spectral"] = spectral_payload(_build(run), spec, scene.contacts, scene.dispersion.rho)
        check_result_finite(payload)
        seconds = time.perf_counter() - t0
        store.put_result(key, task["inputs"], payload, label=task["label"], seconds=seconds, worker=worker,
                         packing_built=built)
        return {"key": key, "status": "done", "seconds": seconds, "worker": worker, "packing_built": built,
                "error": None}
    except Exception as exc:  # a member's own failure: recorded, and the others go on
        seconds = time.perf_counter() - t0
        error = f"{type(exc).__name__}: {exc}"
        store.put_failed(key, task["inputs"], error, label=task["label"], worker=worker, seconds=seconds,
                         traceback=traceback.format_exc(limit=6))
        return {"key": key, "status": "failed", "seconds": seconds, "worker": worker, "packing_built": built,
                "error": error}
    finally:
        store.clear_running(key)
        shutil.rmtree(scratch, ignore_errors=True)
