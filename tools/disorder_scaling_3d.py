"""The gradient constant of jammed sphere packings against the cell size (issue #26 in 3-D), recorded from the
ensemble of a scene.

    python tools/disorder_scaling_3d.py --out docs/bench/disorder_scaling_3d.json
        [--scene runtime/scenes/examples/disorder_scaling_3d.toml] [--store DIR] [--workers N]
        [--compare OLD_RECORD]
    python tools/disorder_scaling_3d.py --relabel docs/bench/disorder_scaling_3d.json
        --out docs/bench/disorder_scaling_3d_relabelled.json

The first form runs the scene's ensemble (``grainmech run``'s :func:`~grainmech.runtime.ensembles.run.run_ensemble`:
the members the store lacks on the embedded Dask cluster; the store defaults to ``out/store`` beside the scene, or
the cwd's for the shipped one) and records, from the store and the ensemble document, every member's long waves
along the scene's direction (``T`` the mean of the transverse pair and ``L`` by polarisation, and the three
branches in ascending ``c``), the per-point statistics of the long waves and spectra, and the laws and verdicts
over ``L = N^(1/3)`` that the ensemble report prints: one code path with ``grainmech run``, so the record and the
scene cannot drift.  ``--compare OLD_RECORD`` sets each member's three sorted branches beside those of the member
of the same ``N``, seed and overlap in a record of the earlier hand loop (``members[].c``, ``.d``: the packing
``spheres:N:SEED:OVERLAP``, ``long_wave`` along x1), with the largest relative differences.

``--relabel RECORD`` re-derives, without computing anything, the laws of such an earlier record under the scenes'
labels: per member ``T = (T1 + T2) / 2`` of its two slower branches and ``L`` its fastest, which is the
polarisation rule wherever the longitudinal branch is the fastest (true of every member the first form recomputed,
and of every member of the record: ``c_L / c_T2 >= 2.29``); the record's smallest such ratio is written beside
the laws.  Written atomically, strict JSON.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech

SCENE = ROOT / "runtime" / "scenes" / "examples" / "disorder_scaling_3d.toml"
KEEP = ("long_wave:", "spectral:")


def member_rows(ens, doc: dict, store) -> list[dict]:
    """Per member of the ensemble document: its size, seed, overlap, status and, when done, its long waves."""
    from grainmech.runtime.ensembles.store import StoreError

    rows = []
    for m, rec in zip(ens.members, doc["members"]):
        a = m.scene.assembly.options if m.scene is not None else {}
        row = {"n_grains": a.get("n_grains"), "seed": m.seed, "overlap": a.get("overlap"), "key": m.key,
               "status": rec["status"], "error": rec["error"], "seconds": rec["seconds"]}
        if rec["status"] == "done":
            try:
                lw = store.get_result(m.key)["payload"]["dispersion"]["long_wave"]
            except (StoreError, KeyError) as exc:
                row.update(status="failed", error=f"its stored result has no long waves: {exc}")
            else:
                row.update(direction=lw["directions"][0], branches=lw["branches"], c=lw["c"][0], d=lw["d"][0],
                           c_sorted=lw["sorted"]["c"][0], d_sorted=lw["sorted"]["d"][0],
                           longitudinal_share=lw["longitudinal_share"][0],
                           transverse_split_c=lw["transverse_split_c"][0])
        rows.append(row)
    return rows


def compare(rows: list[dict], old: dict) -> dict:
    """Each done member's sorted ``c``, ``d`` against the old record's member of the same size, seed and overlap."""
    by = {(r["n_grains"], r["seed"], r["overlap"]): r for r in old["members"] if "error" not in r}
    out = []
    for r in rows:
        o = by.get((r["n_grains"], r["seed"], r["overlap"]))
        if r["status"] != "done" or o is None:
            continue
        rel = {k: max(abs(a - b) / abs(b) for a, b in zip(r[f"{k}_sorted"], o[k])) for k in ("c", "d")}
        out.append({"n_grains": r["n_grains"], "seed": r["seed"], "overlap": r["overlap"],
                    "c_sorted": r["c_sorted"], "d_sorted": r["d_sorted"], "c_old": o["c"], "d_old": o["d"],
                    "max_rel_diff_c": rel["c"], "max_rel_diff_d": rel["d"],
                    "identical": r["c_sorted"] == o["c"] and r["d_sorted"] == o["d"],
                    "longitudinal_is_fastest": r["c"][1] == max(r["c_sorted"])})
    return {"members": out, "n": len(out), "identical": sum(x["identical"] for x in out),
            "max_rel_diff_c": max((x["max_rel_diff_c"] for x in out), default=None),
            "max_rel_diff_d": max((x["max_rel_diff_d"] for x in out), default=None),
            "longitudinal_is_fastest": all(x["longitudinal_is_fastest"] for x in out)}


def run(args) -> dict:
    from grainmech import strict_json
    from grainmech.reading import read_text
    from grainmech.runtime.bench.harness import machine_info
    from grainmech.runtime.ensembles.ensemble import load_ensemble
    from grainmech.runtime.ensembles.run import run_ensemble
    from grainmech.runtime.ensembles.store import Store

    started = time.time()
    ens = load_ensemble(args.scene, store=args.store)
    doc = run_ensemble(ens, n_workers=args.workers, progress=True, write=False)
    rows = member_rows(ens, doc, Store(ens.store))
    c = doc["counts"]
    try:
        scene = Path(args.scene).resolve().relative_to(ROOT).as_posix()
    except ValueError:
        scene = Path(args.scene).name
    rec = {"benchmark": "disorder_scaling_3d", "machine": machine_info(), "scene": scene,
           "ensemble": doc["ensemble"], "version": doc["version"], "counts": c,
           "status": (f"complete: all {c['members']} members done" if c["done"] == c["members"] else
                      f"partial: {c['done']} of the {c['members']} members done; rerunning with the same store "
                      "runs the rest"),
           "units": {"c": "GPa", "d": "kN"}, "members": rows,
           "member_seconds_sum": sum(r["seconds"] or 0.0 for r in rows),
           "points": [{"values": p["values"], "n": p["n"],
                       "statistics": {q: s for q, s in p["statistics"].items() if q.startswith(KEEP)}}
                      for p in doc["points"]],
           "laws": doc["laws"], "wall_seconds": time.time() - started}
    if args.compare:
        old = strict_json.loads(read_text(args.compare, "record", 1 << 30), args.compare)
        rec["comparison"] = {"record": Path(args.compare).name, **compare(rows, old)}
    return rec


def relabel(path: str) -> dict:
    """The laws of an earlier record (three branches by ascending ``c`` per member) with ``T`` the mean of the two
    slower and ``L`` the fastest (module docstring)."""
    import numpy as np

    from grainmech import strict_json
    from grainmech.reading import read_text
    from grainmech.runtime.ensembles import laws
    from grainmech.runtime.ensembles.verdict import study_verdict

    old = strict_json.loads(read_text(path, "record", 1 << 30), path)
    done = [r for r in old["members"] if "error" not in r]
    groups, stats = [], []
    for ov in old["overlaps"]:
        have = [n for n in old["sizes"] if sum(r["overlap"] == ov and r["n_grains"] == n for r in done) >= 2]
        g = {"values": {"assembly.overlap": ov}, "sizes": have, "L": [n ** (1.0 / 3.0) for n in have],
             "L_rule": "N^(1/D)", "d": {}, "damping": []}
        for kind in ("c", "d"):
            for b, name in enumerate(("T", "L")):
                q = f"long_wave:{kind}_[1,0,0]_{b + 1}"
                samples = []
                for n in have:
                    v = np.array([r[kind] for r in done if r["overlap"] == ov and r["n_grains"] == n])
                    samples.append(v[:, :2].mean(axis=1) if name == "T" else v[:, 2])
                    if kind == "d":
                        stats.append({"overlap": ov, "n_grains": n, "quantity": f"d_{name}",
                                      "mean": float(samples[-1].mean()), "std": float(samples[-1].std(ddof=1)),
                                      "n": int(samples[-1].size)})
                g["d"][q] = laws.fit_size_laws_from_samples(g["L"], samples).to_dict()
        g["verdict"] = study_verdict(g, [], 3)
        groups.append(g)
    ratio = min(r["c"][2] / r["c"][1] for r in done)
    return {"benchmark": "disorder_scaling_3d_relabelled", "source": Path(path).name,
            "rule": "T = (T1 + T2) / 2 of the two slower branches, L = the fastest (the polarisation rule where the "
                    "longitudinal branch is the fastest)", "min_c_L_over_c_T2": ratio,
            "sizes": old["sizes"], "seeds": old["seeds"], "overlaps": old["overlaps"],
            "statistics": stats, "laws": groups}


def main(argv=None) -> int:
    from grainmech import strict_json
    from grainmech.atomic import atomic_write_text

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--scene", default=str(SCENE))
    ap.add_argument("--store", default=None)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--compare", metavar="OLD_RECORD", default=None)
    ap.add_argument("--relabel", metavar="RECORD", default=None)
    args = ap.parse_args(argv)
    rec = relabel(args.relabel) if args.relabel else run(args)
    atomic_write_text(Path(args.out), strict_json.dumps(rec, indent=1) + "\n")
    for g in rec["laws"]:
        v = g.get("verdict")
        if v:
            print(g["values"], "gradient constant:", v["gradient_constant"], v["quantities"], "speeds:", v["speeds"])
    if "comparison" in rec:
        cmp_ = rec["comparison"]
        print(f"compared {cmp_['n']} members with {cmp_['record']}: {cmp_['identical']} identical, largest relative "
              f"difference c {cmp_['max_rel_diff_c']}, d {cmp_['max_rel_diff_d']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
