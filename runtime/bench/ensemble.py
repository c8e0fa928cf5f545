"""Benchmark: an ensemble on the embedded Dask cluster against the ideal (sum of member times / workers).

Goal (issue: ensembles on Dask): 64 members of N = 1152 grains (tridisperse packings, seeds 1..64,
the full chain of ``tridisperse_288.toml``: identification of C^M, C^m, A, VRH, inversion) on the
embedded LocalCluster (one single-threaded worker process per core) in at most 1.3x the ideal
time ``sum(member seconds) / workers``; each member's seconds are measured inside its worker (from
the start of :func:`grainmech.runtime.ensembles.member.run_member` to its result written), so the ratio
measures what the cluster adds: scheduling, the store, imports on a fresh worker, idle workers at
the end.  The cluster start is timed apart and not in the ratio (it is paid once per command).

``run(...)`` writes ``<out>/ensemble.json`` atomically (machine, BLAS of the workers, per-member
seconds, wall, ideal, ratio, goal) and returns the document;
``python -m grainmech.runtime.bench.ensemble [--members M] [--grains N] [--out DIR]``.
"""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from grainmech import strict_json

GOAL_RATIO = 1.3

SCENE = """
name = "bench_ensemble"
[assembly]
builder = "tridisperse"
n_grains = {n}
seed = 1
[contacts]
k_n = 17.5
k_s = 8.75
[experiment]
bc = "paper"
[average]
vrh = true
[invert]
enabled = true
density = "isotropic"
[output]
dir = "out"
[ensemble]
seeds = {m}
store = "store"
"""


def _worker_blas() -> list[dict]:
    try:
        import threadpoolctl
    except ImportError:
        return [{"note": "threadpoolctl not installed: BLAS threads unknown"}]
    return [{k: d.get(k) for k in ("user_api", "internal_api", "num_threads", "prefix", "version")}
            for d in threadpoolctl.threadpool_info()]


def machine() -> dict:
    import numpy
    import scipy

    import distributed

    return {"cpu_count": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "numpy": numpy.__version__, "scipy": scipy.__version__, "distributed": distributed.__version__,
            "load_average_start": os.getloadavg() if hasattr(os, "getloadavg") else None,
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE")}


def run(out="bench-results", n_members: int = 64, n_grains: int = 1152, workers: int | None = None) -> dict:
    """Run the ensemble benchmark once in a fresh store; write ``<out>/ensemble.json``; return it."""
    from grainmech.atomic import atomic_write_text
    from grainmech.runtime.ensembles import cluster
    from grainmech.runtime.ensembles.ensemble import load_ensemble
    from grainmech.runtime.ensembles.run import run_ensemble

    doc = {"schema": 1, "benchmark": "ensemble", "machine": machine(), "n_members": n_members,
           "n_grains": n_grains, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
           "command": f"python -m grainmech.runtime.bench.ensemble --members {n_members} --grains {n_grains}"}
    with tempfile.TemporaryDirectory(prefix="grainmech-bench-ensemble-") as tmp:
        scene = Path(tmp) / "bench_ensemble.toml"
        scene.write_text(SCENE.format(n=n_grains, m=n_members), encoding="utf-8")
        ens = load_ensemble(scene)
        t0 = time.perf_counter()
        with cluster.open_client(n_workers=workers) as client:
            client.wait_for_workers(workers or os.cpu_count() or 1, timeout=120)
            start = time.perf_counter() - t0
            n_workers = sum(client.nthreads().values())
            doc["worker_blas"] = client.run(_worker_blas)
            t1 = time.perf_counter()
            res = run_ensemble(ens, client=client, progress=True, write=False)
            wall = time.perf_counter() - t1
    secs = [m["seconds"] for m in res["members"] if m["status"] == "done"]
    ideal = sum(secs) / n_workers
    doc.update(workers=n_workers, cluster_start_s=start, wall_s=wall, member_seconds=secs,
               member_median_s=statistics.median(secs) if secs else None,
               sum_member_s=sum(secs), ideal_s=ideal, ratio=wall / ideal if ideal else None,
               failed=res["counts"]["failed"],
               load_average_end=os.getloadavg() if hasattr(os, "getloadavg") else None,
               goals=[{"what": f"{n_members} members on the embedded cluster within {GOAL_RATIO}x of "
                               "sum(member seconds) / workers", "target": GOAL_RATIO,
                       "measured": wall / ideal if ideal else None,
                       "met": bool(ideal and wall / ideal <= GOAL_RATIO and res["counts"]["failed"] == 0)}])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "ensemble.json", strict_json.dumps(doc, indent=1) + "\n")
    return doc


def main(argv=None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m grainmech.runtime.bench.ensemble", description=__doc__.split("\n")[0])
    p.add_argument("--members", type=int, default=64)
    p.add_argument("--grains", type=int, default=1152)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--out", default="bench-results")
    a = p.parse_args(argv)
    d = run(a.out, a.members, a.grains, a.workers)
    print(f"{d['n_members']} members, N = {d['n_grains']}, {d['workers']} workers: wall {d['wall_s']:.1f} s, "
          f"ideal {d['ideal_s']:.1f} s, ratio {d['ratio']:.3f} (goal <= {GOAL_RATIO}); cluster start "
          f"{d['cluster_start_s']:.1f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
