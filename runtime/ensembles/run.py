"""Run an ensemble: what the store lacks on Dask, then statistics and outputs.

:func:`run_ensemble` reads the store first (:func:`grainmech.runtime.ensembles.ensemble.member_status`):
finished members are skipped, interrupted, failed and corrupt ones (a hash that does not match)
are computed again, bad-input members are recorded with their error.  The rest run as Dask tasks
(:mod:`grainmech.runtime.ensembles.cluster`).  Then every result is read back from the store (its hash
checked), the statistics of :mod:`grainmech.runtime.ensembles.stats` are computed per sweep point, and
``ensemble.json``, ``ensemble.md``, ``ensemble.csv`` (and ``convergence.png`` when N is swept and
matplotlib is installed) are written into the scene's ``[output] dir``
(:mod:`grainmech.runtime.ensembles.report`).
"""

from __future__ import annotations

import contextlib
import time

from grainmech.runtime import progress as progress_mod
from grainmech.runtime.ensembles import cluster, stats
from grainmech.runtime.ensembles.ensemble import SEED_KEY, Ensemble, member_status
from grainmech.runtime.ensembles.member import task_of
from grainmech.runtime.ensembles.store import Store, StoreError, code_version
from grainmech.runtime.scenes import outdir
from grainmech.runtime.scenes.validate import scene_inputs

N_KEY = "assembly.n_grains"
RERUN = ("todo", "failed", "interrupted", "corrupt")


def run_ensemble(ens: Ensemble, *, client=None, scheduler: str | None = None, n_workers: int | None = None,
                 progress: bool = True, stream=None, write: bool = True) -> dict:
    """Compute the members the store lacks, then the statistics; returns the ``ensemble.json`` document.

    ``client``: an open ``distributed.Client`` to use (else :func:`cluster.open_client` with
    ``scheduler`` / ``n_workers``).  ``progress``: report through :mod:`grainmech.runtime.progress`
    on ``stream`` (stderr): members ended of those to run, running, failed, time left (nothing
    when False or when that module is quiet).
    """
    return run_ensembles([ens], client=client, scheduler=scheduler, n_workers=n_workers, progress=progress,
                         stream=stream, write=write)[0]


def run_ensembles(ensembles: list[Ensemble], *, client=None, scheduler: str | None = None,
                  n_workers: int | None = None, progress: bool = True, stream=None, write: bool = True,
                  label: str | None = None, weight=None, weight_unit: str | None = None) -> list[dict]:
    """:func:`run_ensemble` for several ensembles as one Dask job (their members interleave on the
    workers, one cluster, one progress line); the documents in the order of ``ensembles``.

    ``label``: the progress line's (default: the ensembles' names); ``weight(member)``: the
    member's share of the work in the progress line's units (default 1 each), so that the time
    left weighs large members more; with weights, the heaviest members are submitted first;
    ``weight_unit`` names that unit in the line ("units of work (1 = ...)").
    """
    from grainmech.runtime.ensembles.ensemble import check_workers

    check_workers(n_workers, "n_workers")
    t0 = time.perf_counter()
    prepared, tasks, weights = [], [], []
    for ens in ensembles:
        store = Store(ens.store).create()
        if write:
            # the ensemble's outputs go into [output] dir: the rule of every output folder, before any work
            outdir.check_replaceable(ens.base.output.dir, dict(scene_inputs(ens.base), **{"the store": store.root}),
                                     option="[output] dir")
        before = member_status(ens, store)
        todo = [m for m, r in zip(ens.members, before) if r["status"] in RERUN]
        keys = [m.key for m in ens.members if m.key] + [m.packing_key for m in ens.members if m.packing_key]
        store.put_refs(ens.name, ens.path, keys)
        for m in todo:
            t = task_of(m, store.root, ens.allow_outside)
            t["packing_cached"] = m.packing_key is not None and store.packing_status(m.packing_key)[0] == "cached"
            tasks.append(t)
            weights.append(1.0 if weight is None else float(weight(m)))
        prepared.append((ens, store, before))
    if weight is not None:
        # heaviest first: Dask starts tasks in the order submitted, so the longest member does not end last alone
        order = sorted(range(len(tasks)), key=lambda i: -weights[i])
        tasks, weights = [tasks[i] for i in order], [weights[i] for i in order]
    records: list[dict] = []
    if tasks:
        n_all = sum(len(e.members) for e in ensembles)
        with contextlib.ExitStack() as stack:
            job = None
            if progress:
                name = label or "ensemble " + ", ".join(e.name for e in ensembles)
                # a weighted total counts work (a member of N grains weighs what the caller says), else members
                job = stack.enter_context(progress_mod.task(
                    f"{name}: {len(tasks)} members to run ({n_all - len(tasks)} in the store)",
                    total=sum(weights) if weight is not None else len(tasks), stream=stream,
                    unit=(weight_unit or "units of work") if weight is not None else "members"))
                job.set_info(cluster.member_info(0, 0))
            if client is None:
                client = stack.enter_context(cluster.open_client(cluster.scheduler_address(scheduler), n_workers))
            records = cluster.execute(client, tasks, job, weights)
    ran = {r["key"]: r for r in records}
    docs = []
    for ens, store, before in prepared:
        doc = collect(ens, store, before, ran)
        doc["seconds"] = time.perf_counter() - t0
        if write:
            from grainmech.runtime.ensembles.report import write_outputs

            doc["outputs"] = write_outputs(doc, ens.base.output.dir, ens.base.output.formats,
                                           inputs=dict(scene_inputs(ens.base), **{"the store": store.root}))
        docs.append(doc)
    return docs


def collect(ens: Ensemble, store: Store, before: list[dict], ran: dict) -> dict:
    """Members (status, error, whether this run computed them), statistics per point, convergence."""
    members, payloads = [], {}
    for m, row in zip(ens.members, before):
        rec = {"index": m.index, "label": m.label, "overrides": m.overrides, "point": dict(m.point), "seed": m.seed,
               "key": m.key, "packing_key": m.packing_key, "status_before": row["status"],
               "ran": m.key in ran, "seconds": None, "worker": None, "error": None}
        if m.error is not None:
            rec.update(status="failed", error=m.error)
        else:
            r = ran.get(m.key)
            try:
                entry = store.get_result(m.key)
                payloads[m.index] = entry["payload"]
                rec.update(status="done", seconds=entry.get("seconds"), worker=entry.get("worker"))
            except StoreError as exc:
                failed = store.get_failed(m.key)
                err = (r or {}).get("error") or (failed or {}).get("error") or str(exc)
                rec.update(status="failed", error=err)
            if r is not None:
                rec["worker"] = r.get("worker") or rec["worker"]
        members.append(rec)
    points = []
    for p in ens.points:
        idx = [m.index for m in ens.members if m.point == p and m.index in payloads]
        pt = {"values": dict(p), "members": [m.index for m in ens.members if m.point == p], "n": len(idx),
              "statistics": stats.point_statistics([payloads[i] for i in idx]) if idx else {}}
        points.append(pt)
    return {"ensemble": ens.name, "file": str(ens.path), "store": str(ens.store), "version": code_version(),
            "mode": ens.mode, "sweep": ens.sweep, "seeds": None if ens.seeds is None else list(ens.seeds),
            "confidence": stats.CONFIDENCE, "members": members, "points": points,
            "convergence": convergence_table(points), "laws": laws_table(points, ens.base.dim),
            "counts": {"members": len(members), "ran": sum(r["ran"] for r in members),
                       "skipped": sum(r["status_before"] == "done" for r in members),
                       "done": sum(r["status"] == "done" for r in members),
                       "failed": sum(r["status"] == "failed" for r in members)}}


def convergence_table(points: list[dict]) -> list[dict]:
    """For each setting of the swept keys other than N: every quantity's relative half-width
    against N and its fits (:func:`stats.convergence`); empty unless ``assembly.n_grains`` is swept
    over at least two sizes."""
    out = []
    for rest, pts in _size_groups(points):
        if len(pts) < 2:
            continue
        rel = [stats.relative_half_widths(p["statistics"]) for p in pts]
        names = list(dict.fromkeys(k for p in pts for k in p["statistics"]))
        sizes = [p["values"][N_KEY] for p in pts]
        out.append({"values": rest, "sizes": sizes,
                    "quantities": {k: stats.convergence(sizes, [r.get(k) for r in rel]) for k in names}})
    return out


def _size_groups(points: list[dict]) -> list[tuple[dict, list[dict]]]:
    """The points grouped by the swept keys other than N (and the seed), each group sorted by N."""
    groups: dict[tuple, list[dict]] = {}
    for pt in points:
        if N_KEY not in pt["values"] or not pt["statistics"]:
            continue
        rest = tuple((k, v) for k, v in pt["values"].items() if k not in (N_KEY, SEED_KEY))
        groups.setdefault(rest, []).append(pt)
    return [(dict(rest), sorted(pts, key=lambda p: p["values"][N_KEY])) for rest, pts in groups.items()]


def size_laws(pts: list[dict], dim: int) -> dict:
    """:func:`laws.fit_size_laws` of every long-wave ``c`` and ``d`` over the sizes of ``pts`` (one group of
    :func:`_size_groups`), the cell size taken as ``L = N^(1/dim)`` (the cell's width in grains up to a
    constant factor, which shifts ``a`` of the log law and rescales ``b`` of the power law only); a quantity
    that lacks a standard error at some size is listed with the reason instead."""
    from grainmech.runtime.ensembles import laws

    names = [q for q in dict.fromkeys(k for p in pts for k in p["statistics"]) if q.startswith("long_wave:")]
    out = {}
    for q in names:
        have = [p for p in pts if q in p["statistics"] and p["statistics"][q]["sem"]]
        if len(have) < laws.MIN_POINTS:
            out[q] = {"skipped": f"{len(have)} sizes with a standard error (2 seeds or more), "
                                 f"{laws.MIN_POINTS} needed"}
            continue
        st = [p["statistics"][q] for p in have]
        L = [p["values"][N_KEY] ** (1.0 / dim) for p in have]
        out[q] = laws.fit_size_laws(L, [s["mean"] for s in st], [s["sem"] for s in st],
                                    [s["n"] for s in st]).to_dict()
    return out


def damping_data(stat: dict, polarisation: str) -> dict:
    """The ``Gamma(k)`` of one point's statistics for ``polarisation``: per distinct lattice ``|k|`` the mean
    ``gamma`` and its uncertainty ``sqrt(sem^2 + mean(gamma_error)^2)`` (the seeds' scatter and the spectral
    resolution's estimate, :mod:`grainmech.runtime.mechanics.spectral`), keeping the points whose mean width
    exceeds the cell's mean mode spacing (below it the width is a plane wave split over a few modes, not a
    damping; docs/dispersion.md).  ``{"k", "gamma", "sigma", "excluded": [{"k", "gamma", "why"}]}``."""
    import math

    prefix = f"spectral:gamma_{polarisation}_k"
    used, excluded, seen = [], [], set()
    for q in stat:
        if not q.startswith(prefix):
            continue
        tag = q[len(prefix):]
        k = stat[f"spectral:k_{polarisation}_k{tag}"]["mean"]
        if round(k, 9) in seen:
            continue                              # two requested |k| on one lattice vector of these cells
        seen.add(round(k, 9))
        g = stat[q]["mean"]
        err = stat.get(f"spectral:gamma_error_{polarisation}_k{tag}", {}).get("mean", 0.0)
        spacing = stat.get(f"spectral:mode_spacing_{polarisation}_k{tag}", {}).get("mean")
        if not g > 0:
            excluded.append({"k": k, "gamma": g, "why": "width not positive"})
        elif spacing is not None and g <= spacing:
            excluded.append({"k": k, "gamma": g, "why": f"below the mode spacing {spacing:.3g} rad/s"})
        else:
            used.append((k, g, math.hypot(stat[q]["sem"] or 0.0, err)))
    used.sort()
    return {"k": [u[0] for u in used], "gamma": [u[1] for u in used], "sigma": [u[2] for u in used],
            "excluded": excluded}


def damping_laws(pt: dict, dim: int) -> list[dict]:
    """:func:`laws.fit_damping_laws` of each polarisation of one point (:func:`damping_data`), or why not."""
    from grainmech.runtime.ensembles import laws

    from grainmech.runtime.mechanics.spectral import POLARISATIONS_BY_DIM

    out = []
    for pol in POLARISATIONS_BY_DIM[dim]:
        data = damping_data(pt["statistics"], pol)
        if not data["k"] and not data["excluded"]:
            continue
        row = {"values": pt["values"], "polarisation": pol, "excluded": data["excluded"]}
        if len(data["k"]) < laws.MIN_POINTS or not all(s > 0 for s in data["sigma"]):
            row["skipped"] = (f"{len(data['k'])} wave numbers with a damping above the mode spacing and an "
                              f"uncertainty, {laws.MIN_POINTS} needed")
        else:
            row["laws"] = laws.fit_damping_laws(data["k"], data["gamma"], data["sigma"], dim).to_dict()
        out.append(row)
    return out


def laws_table(points: list[dict], dim: int) -> list[dict]:
    """Per setting of the swept keys other than N: the laws of the long-wave constants over the sizes
    (:func:`size_laws`, with 3 sizes or more), of the damping ``Gamma(k)`` at each size
    (:func:`damping_laws`) and, with the size laws, the study's verdict
    (:func:`grainmech.runtime.ensembles.verdict.study_verdict`); empty when no member computed long waves
    or spectral functions."""
    from grainmech.runtime.ensembles.verdict import study_verdict

    out = []
    for rest, pts in _size_groups(points):
        d = size_laws(pts, dim) if len(pts) >= 3 else {}
        g = [row for p in pts for row in damping_laws(p, dim)]
        if d or g:
            grp = {"values": rest, "sizes": [p["values"][N_KEY] for p in pts],
                   "L": [p["values"][N_KEY] ** (1.0 / dim) for p in pts], "L_rule": "N^(1/D)", "d": d, "damping": g}
            if d:
                grp["verdict"] = study_verdict(grp, pts, dim)
            out.append(grp)
    return out
