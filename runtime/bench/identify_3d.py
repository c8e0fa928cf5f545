"""Benchmark of ``identify`` on sphere assemblies (the 3-D simulator): time and peak memory.

The assemblies are FCC crystals of equal spheres (``grainmech.runtime.assembly.lattices.fcc``,
d = 1 mm) with a seeded random 5 % of their sites vacant (``with_vacancies``, seed 0): a
disordered periodic network with every sphere load-bearing (a jammed polydisperse packing of 1e4
spheres is beyond the packer's time budget, ``docs/packing.md``).  Constants: the paper's ``K_n = 2 K_s = 17.5 kN/mm`` and ``G = 0.3``,
``G_t = 0.1 kN mm``; boundary mode ``periodic`` (one factorisation of ``K_ff`` serves all three
tensors).  Every run is a fresh Python process whose peak memory is its own ``VmHWM``; its
wall time and CPU time (user + system of the identification) are recorded with the load average
around it, because the machine is shared.

Goals of the 3-D issue, measured (never asserted):

* all three tensors (C^M 6x6, C^m 9x9, A 27x27) on 1e4 spheres under 60 s: FCC 14^3 cells
  (10 976 sites, 10 427 spheres), the median of ``repeats`` runs;
* C^M on 1e5 spheres under 10 min and 16 GB with CHOLMOD: FCC 30^3 cells (102 600 spheres).
  A ladder of C^M runs (7^3 .. 22^3 cells) gives the exponents of time and memory in the number
  of spheres over its three largest points (22^3 cells, 40 462 spheres, at the top: up to 17^3 the
  memory exponent came out 1.20, with 22^3 1.28, nearer the 4/3 of nested dissection in 3-D); the
  1e5 run is made only where that fit predicts it within 3x the time goal and within the memory
  goal and 80 % of the machine's memory, else the prediction is recorded as the result
  (``"run": false``);
* the same C^M by conjugate gradients (``solver='cg'``, no factorisation): on the 1e4 crystal beside the
  direct solver's C^M (their largest relative difference), and on the 1e5 one, against the same goal;
* what the default SuperLU reaches: the same C^M ladder with ``solver='splu'`` from small to
  large, stopped after the first step slower than :data:`SPLU_CAP_S`.

``run(out=None, quick=False, log=print)`` returns the result dict and, with ``out`` (a folder),
writes ``out/identify_3d.json`` atomically; ``python -m grainmech.runtime.bench.identify_3d [OUT]
[--quick]`` does the same.  Imports only numpy at import time.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

NAME = "identify_3d"
K_N, K_S, G, G_T = 17.5, 8.75, 0.3, 0.1
VACANCY, SEED = 0.05, 0
CELLS_1E4, CELLS_1E5 = 14, 30
LADDER = (7, 9, 12, 14, 17, 22)
SPLU_LADDER = (4, 5, 7, 9, 12)
SPLU_CAP_S = 120.0
GOAL_ALL_S, GOAL_CM_S, GOAL_CM_GB = 60.0, 600.0, 16.0

_CHILD = r"""
import json, os, resource, sys, time
task = json.loads(sys.argv[1])
t0 = time.perf_counter()
from grainmech.runtime.assembly.lattices import fcc, with_vacancies
from grainmech.runtime.mechanics.identify import identify
import numpy as np
n = task["cells"]
a = with_vacancies(fcc(n, n, n), task["vacancy"], task["seed"])
t1 = time.perf_counter()
c0 = os.times()
load0 = os.getloadavg()
r = identify(a, k_n=task["k_n"], k_s=task["k_s"], G=task["G"], G_t=task["G_t"], bc="periodic",
             tensors=tuple(task["tensors"]), solver=task["solver"])
t2 = time.perf_counter()
c1 = os.times()
hwm = None
for line in open("/proc/self/status"):
    if line.startswith("VmHWM:"):
        hwm = int(line.split()[1]) / 1024.0
d = r.diagnostics
C = r.C_M
out = {"n_spheres": a.n_grains, "cells": n, "build_s": t1 - t0, "identify_s": t2 - t1,
       "identify_cpu_s": (c1.user - c0.user) + (c1.system - c0.system), "load_average_before": list(load0),
       "load_average_after": list(os.getloadavg()), "peak_rss_mb": hwm,
       "self_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
       "n_contacts": d["n_contacts"], "n_dofs": d["n_dofs"], "n_free_dofs": d["n_free_dofs"],
       "factors": d["factors"], "factor_seconds": d["factor_seconds"],
       "solve_seconds": {k: v["solve_seconds"] for k, v in d["tensors"].items()}, "n_rattlers": len(d["rattlers"]),
       "cg_iterations": {k: v["cg_iterations"] for k, v in d["tensors"].items() if "cg_iterations" in v},
       "tensors": task["tensors"]}
if C is not None:
    out["C_M"] = C.tolist()
    out["C_M_min_eigenvalue"] = float(np.linalg.eigvalsh(0.5 * (C + C.T)).min())
    out["C_M_asymmetry"] = float(np.abs(C - C.T).max() / np.abs(C).max())
try:
    import threadpoolctl
    out["blas"] = [{k: (os.path.basename(v) if k == "filepath" else v) for k, v in x.items()
                    if k in ("internal_api", "version", "num_threads", "filepath", "architecture")}
                   for x in threadpoolctl.threadpool_info()]
except ImportError:
    out["blas"] = "threadpoolctl not installed"
open(sys.argv[2], "w").write(json.dumps(out))
"""


def _root_env() -> dict:
    import grainmech

    root = str(Path(grainmech.__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _child(cells: int, tensors, solver: str, timeout: float) -> dict:
    """One identification in a fresh Python: its result dict, or ``{"error": ...}``."""
    task = {"cells": int(cells), "tensors": list(tensors), "solver": solver, "vacancy": VACANCY, "seed": SEED,
            "k_n": K_N, "k_s": K_S, "G": G, "G_t": G_T}
    fd, path = tempfile.mkstemp(prefix="grainmech-bench3d-", suffix=".json")
    os.close(fd)
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(task), path], env=_root_env(),
                              capture_output=True, text=True, timeout=timeout)
        if proc.returncode != 0:
            return {"cells": cells, "solver": solver, "error": f"exit {proc.returncode}: "
                    + " | ".join(proc.stderr.strip().splitlines()[-4:])}
        res = json.loads(Path(path).read_text())
    except subprocess.TimeoutExpired:
        return {"cells": cells, "solver": solver, "error": f"timed out after {timeout:.0f} s"}
    finally:
        if os.path.exists(path):
            os.unlink(path)
    res["solver"] = solver
    res["child_wall_s"] = time.perf_counter() - t0
    return res


def fit_power_law(rows, key, last: int = 3) -> dict | None:
    """Least squares ``log y = a + p log N`` over the ``last`` largest successful rows (the small ones sit on the
    ~0.1 GB and ~1 s floor of the interpreter and the imports, which would lower the exponents)."""
    pts = sorted((r["n_spheres"], r[key]) for r in rows if "error" not in r and r.get(key))[-last:]
    if len(pts) < 2:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    p, a = np.polyfit(x, y, 1)
    return {"exponent": float(p), "log_prefactor": float(a), "points": len(pts)}


def predict(fit: dict | None, n: float) -> float | None:
    return None if fit is None else float(math.exp(fit["log_prefactor"] + fit["exponent"] * math.log(n)))


def spheres_of_cells(cells: int) -> int:
    return 4 * cells**3 - int(round(VACANCY * 4 * cells**3))


def _machine_memory_mb() -> float:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError, AttributeError):
        return 0.0


def run(out=None, quick: bool = False, log=print) -> dict:
    """The three parts (module docstring); ``out``: folder for ``identify_3d.json`` (written atomically)."""
    from grainmech.runtime.bench.harness import machine_info
    from grainmech.runtime.mechanics.factor import cholmod_available

    cells_all = 4 if quick else CELLS_1E4
    repeats = 1 if quick else 3
    ladder = (3, 4, 5) if quick else LADDER
    splu_ladder = (3, 4) if quick else SPLU_LADDER
    solver = "cholmod" if cholmod_available() else "splu"
    res = {"schema": "grainmech-bench/1", "benchmark": NAME, "quick": quick,
           "assembly": (f"FCC crystal, d = 1 mm, {VACANCY:.0%} of the sites vacant at random (seed {SEED}); no "
                        "polydispersity (a jammed sphere packing of 1e4 spheres is beyond the packer's budget)"),
           "constants": {"k_n": K_N, "k_s": K_S, "G": G, "G_t": G_T}, "bc": "periodic",
           "solver_default": solver, "machine": machine_info(), "load_average_at_start": list(os.getloadavg())}

    # 1. all three tensors on 1e4 spheres
    runs = []
    for rep in range(repeats):
        r = _child(cells_all, ["C_M", "C_m", "A"], solver, timeout=1800)
        runs.append(r)
        log(f"3-D identify, all tensors, {r.get('n_spheres', spheres_of_cells(cells_all))} spheres, repeat {rep + 1}: "
            + (r["error"] if "error" in r else f"{r['identify_s']:.1f} s (factor {r['factor_seconds']:.1f} s), "
               f"peak {r['peak_rss_mb']:.0f} MB"))
    ok = [r for r in runs if "error" not in r]
    med = float(np.median([r["identify_s"] for r in ok])) if ok else None
    res["all_tensors"] = {"runs": runs, "median_s": med,
                          "median_cpu_s": float(np.median([r["identify_cpu_s"] for r in ok])) if ok else None,
                          "median_peak_rss_mb": float(np.median([r["peak_rss_mb"] for r in ok])) if ok else None}
    goals = [{"goal": f"C^M, C^m, A on 1e4 spheres under {GOAL_ALL_S:g} s",
              "n_spheres": ok[0]["n_spheres"] if ok else spheres_of_cells(cells_all), "median_s": med,
              "repeats": len(ok), "solver": solver,
              "met": None if med is None else med < GOAL_ALL_S}]

    # 2. C^M ladder with the default solver, fit, and 1e5 if the fit allows it
    rows = []
    for n in ladder:
        r = _child(n, ["C_M"], solver, timeout=1800)
        rows.append(r)
        log(f"3-D identify C^M ({solver}), {n}^3 cells: " + (r["error"] if "error" in r else
            f"{r['n_spheres']} spheres {r['identify_s']:.1f} s, peak {r['peak_rss_mb']:.0f} MB"))
    ft, fm = fit_power_law(rows, "identify_s"), fit_power_law(rows, "peak_rss_mb")
    n5 = spheres_of_cells(4 if quick else CELLS_1E5)
    pred = {"n_spheres": n5, "identify_s": predict(ft, n5), "peak_rss_mb": predict(fm, n5)}
    limit_mb = min(GOAL_CM_GB * 1024.0, 0.8 * _machine_memory_mb())
    feasible = (pred["identify_s"] is not None and pred["peak_rss_mb"] is not None
                and pred["identify_s"] <= 3 * GOAL_CM_S and pred["peak_rss_mb"] <= limit_mb)
    big = None
    if feasible and not quick:
        big = _child(CELLS_1E5, ["C_M"], solver, timeout=3 * GOAL_CM_S)
        log("3-D identify C^M on 1e5 spheres: " + (big["error"] if "error" in big else
            f"{big['identify_s']:.1f} s, peak {big['peak_rss_mb']:.0f} MB"))
    res["C_M_ladder"] = {"solver": solver, "runs": rows, "fit_time": ft, "fit_peak_rss": fm,
                         "prediction_1e5": pred, "memory_limit_mb": limit_mb, "run_1e5": big is not None,
                         "result_1e5": big}
    if big is not None and "error" not in big:
        met = big["identify_s"] < GOAL_CM_S and big["peak_rss_mb"] < GOAL_CM_GB * 1024
        goals.append({"goal": "C^M on 1e5 spheres under 10 min and 16 GB", "n_spheres": big["n_spheres"],
                      "run": True, "seconds": big["identify_s"], "peak_gb": big["peak_rss_mb"] / 1024,
                      "solver": solver, "met": met})
    else:
        goals.append({"goal": "C^M on 1e5 spheres under 10 min and 16 GB", "n_spheres": n5, "run": False,
                      "predicted_seconds": pred["identify_s"],
                      "predicted_peak_gb": None if pred["peak_rss_mb"] is None else pred["peak_rss_mb"] / 1024,
                      "why": ("not run: the fit of the ladder predicts more than 3x the time goal or more memory "
                              "than the goal or 80 % of this machine" if not quick else "quick run"),
                      "solver": solver, "met": False if not quick else None})

    # 3. C^M by conjugate gradients (solver='cg'): at 1e4 spheres beside the direct solver's C^M of part 1, at 1e5
    cg_rows = []
    for n in ((cells_all,) if quick else (cells_all, CELLS_1E5)):
        r = _child(n, ["C_M"], "cg", timeout=1800 if n == cells_all else 3 * GOAL_CM_S)
        if "error" not in r and ok and n == cells_all:
            ref = np.asarray(ok[0]["C_M"])
            r["max_relative_difference_from_direct"] = float(np.abs(np.asarray(r["C_M"]) - ref).max() / np.abs(ref).max())
        cg_rows.append(r)
        log(f"3-D identify C^M (cg), {n}^3 cells: " + (r["error"] if "error" in r else
            f"{r['n_spheres']} spheres {r['identify_s']:.1f} s, {r['cg_iterations']['C_M']} iterations, "
            f"peak {r['peak_rss_mb']:.0f} MB"))
    res["C_M_cg"] = {"solver": "cg", "runs": cg_rows}
    big_cg = next((r for r in cg_rows if r.get("cells") == CELLS_1E5), None)
    if big_cg is not None:
        g = {"goal": "C^M on 1e5 spheres under 10 min and 16 GB, by conjugate gradients (solver='cg')",
             "solver": "cg", "run": True}
        if "error" in big_cg:
            g.update(error=big_cg["error"], met=False)
        else:
            g.update(n_spheres=big_cg["n_spheres"], seconds=big_cg["identify_s"],
                     peak_gb=big_cg["peak_rss_mb"] / 1024, iterations=big_cg["cg_iterations"]["C_M"],
                     met=big_cg["identify_s"] < GOAL_CM_S and big_cg["peak_rss_mb"] < GOAL_CM_GB * 1024)
        goals.append(g)

    # 4. how far the default SuperLU gets
    srows = []
    for n in splu_ladder:
        r = _child(n, ["C_M"], "splu", timeout=4 * SPLU_CAP_S)
        srows.append(r)
        log("3-D identify C^M (splu), %d^3 cells: " % n + (r["error"] if "error" in r else
            f"{r['n_spheres']} spheres {r['identify_s']:.1f} s, peak {r['peak_rss_mb']:.0f} MB"))
        if "error" in r or r["identify_s"] > SPLU_CAP_S:
            break
    done = [r for r in srows if "error" not in r]
    largest = max(done, key=lambda r: r["n_spheres"]) if done else None
    res["splu_ladder"] = {"runs": srows, "cap_s": SPLU_CAP_S, "fit_time": fit_power_law(srows, "identify_s"),
                          "largest": None if largest is None else
                          {k: largest[k] for k in ("n_spheres", "identify_s", "peak_rss_mb", "factor_seconds")}}
    res["load_average_at_end"] = list(os.getloadavg())
    res["goals"] = goals
    if out is not None:
        from grainmech.runtime.bench.harness import write_into

        write_into(out, NAME, res)
    return res


if __name__ == "__main__":
    from grainmech.runtime.bench.harness import module_main

    module_main(run)
