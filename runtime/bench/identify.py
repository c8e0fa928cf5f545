"""Benchmark ``identify``: ``grainmech.runtime.mechanics.identify.identify`` on jammed tridisperse
packings (288 to 1e5 grains; 1e6 as the 1e5 packing tiled 2 x 5), each size and tensor set in a
fresh subprocess whose peak RSS is its own VmHWM (tracemalloc misses C allocations; a child's
``ru_maxrss`` keeps the parent's peak); the error of the RVE (Hill-averaged) tensors against the
largest assembly; the fitted exponent of time in N.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from grainmech.runtime import progress
from grainmech.runtime.bench.harness import K_N, K_S, fit_exponent, machine_line, vm_hwm_mb, run_child, save_png
from grainmech.runtime.bench.assemblies import BENCH_OVERLAP, BENCH_SEED, TILED_FROM, TILES, TRI_SIZES, assembly_for, cached_packing
from grainmech.derive import notation


def _child_identify(source: str, n: int, tensors: list, cache_dir: str | None, solver: str = "auto",
                    bc: str = "paper") -> dict:
    from grainmech.runtime.mechanics.identify import identify

    t0 = time.perf_counter()
    a = assembly_for(source, n, cache_dir)
    t1 = time.perf_counter()
    rss_before = vm_hwm_mb()  # this process's own peak so far (ru_maxrss would include the parent's)
    r = identify(a, k_n=K_N, k_s=K_S, tensors=tuple(tensors), bc=bc, solver=solver)
    t2 = time.perf_counter()
    out = {"n_grains": int(a.n_grains), "assembly": a.name, "load_s": t1 - t0, "identify_s": t2 - t1,
           "solver": _diag_solver(r.diagnostics),
           "peak_rss_before_identify_mb": rss_before, "tensors": tensors, "bc": bc,
           "diagnostics": {k: v for k, v in r.diagnostics.items() if k != "rattlers"},
           "n_rattlers": len(r.diagnostics.get("rattlers", []))}
    from grainmech.runtime.continuum.averaging import vrh

    for name in notation.TENSORS:
        m = getattr(r, name)
        if m is not None:
            out[name] = np.asarray(m).tolist()
            try:
                out[name + "_hill"] = vrh(np.asarray(m), name).hill.tolist()
            except Exception as exc:  # a singular tensor the averaging refuses
                out[name + "_hill_error"] = str(exc)
    return out


def _diag_solver(d: dict) -> str | None:
    """The solver(s) identify() used, from its diagnostics (per tensor)."""
    found: set = set()
    for v in [d.get("solver")] + [t.get("solver") for t in d.get("tensors", {}).values() if isinstance(t, dict)]:
        if isinstance(v, (list, tuple)):
            found.update(str(x) for x in v)
        elif v is not None:
            found.add(str(v))
    return ",".join(sorted(found)) or None


def _rve_errors(rows: list) -> dict | None:
    """Hill averages of each N against the largest assembly: ``||H(N) - H(big)||_F / ||H(big)||_F``."""
    full = sorted((r for r in rows if r["tensors"] == ["C_M", "C_m", "A"]), key=lambda r: r["n_grains"])
    if len(full) < 2:
        return None
    big = full[-1]
    out = {"largest_n": big["n_grains"], "metric": "||Hill(N) - Hill(largest)||_F / ||Hill(largest)||_F "
           "(grainmech.runtime.continuum.averaging.vrh over rotations)", "rows": []}
    for r in full:
        e = {"n_grains": r["n_grains"]}
        for name in notation.TENSORS:
            h, hb = r.get(name + "_hill"), big.get(name + "_hill")
            if h is not None and hb is not None:
                e[name] = float(np.linalg.norm(np.subtract(h, hb)) / np.linalg.norm(hb))
        out["rows"].append(e)
    return out


def bench_identify(quick: bool = False, max_grains: int | None = None, out_dir: Path | None = None, log=progress.message) -> dict:
    """Time and peak memory of ``identify()`` against N on jammed tridisperse packings (Section 4.2).

    Series ``auto`` (the default solver choice: CHOLMOD when scikit-sparse is importable) for
    each tensor alone and all three; series ``splu`` (the default install's SuperLU) for all
    three when CHOLMOD is available (otherwise ``auto`` already is SuperLU); C^M on 1e6 grains
    (the 1e5 packing tiled 2 x 5).  Each run is a fresh child process.
    """
    from grainmech.runtime.mechanics.experiments import cholmod_available

    cache = Path(out_dir) / "cache" if out_dir else None
    if cache:
        cache.mkdir(parents=True, exist_ok=True)
    cap = max_grains if max_grains else (300 if quick else 1_000_000)
    sizes = [s for s in ((288,) if quick else TRI_SIZES) if s <= cap]
    sets = [["C_M"], ["C_m"], ["A"], ["C_M", "C_m", "A"]]
    have_cholmod = cholmod_available()
    res: dict = {"benchmark": "identify", "quick": quick, "bc": "paper", "method": "condensation",
                 "k_n": K_N, "k_s": K_S, "cholmod_available": have_cholmod, "series": {},
                 "assemblies": f"tridisperse(N, seed={BENCH_SEED}, overlap={BENCH_OVERLAP:g}) (grainmech.runtime.packing), "
                               f"jammed periodic packings at the report's mean overlap; 1e6 grains: the "
                               f"{TILED_FROM} packing tiled {TILES[0]}x{TILES[1]} (grainmech.runtime.assembly.tile)",
                 "memory": "peak RSS of a fresh child process per run (its VmHWM), including the "
                           "Python + numpy + scipy baseline and the assembly"}
    packing = {}
    for n in sizes:  # built (or loaded) here, before any timed child, so no child pays for a packing
        _, info = cached_packing(n, cache, log)
        packing[n] = info
    fit = fit_exponent(list(packing), [v["seconds"] for v in packing.values()], lo=1e2, hi=1e6)
    res["tridisperse_packing"] = {"packings": {str(k): v for k, v in packing.items()}, "fit": fit,
                                  "note": "build time of grainmech.runtime.packing.tridisperse, measured once when the packing "
                                          "was built (built_in_this_run says whether in this run) and cached in "
                                          "DIR/cache; not part of identify_s"}
    series = {"auto": sets if not quick else sets[-1:]}
    if have_cholmod:
        series["splu"] = sets[-1:]
    # progress in grains identified (time grows about linearly in N: docs/benchmarks.md)
    total = sum(n * len(ts) for ts in series.values() for n in sizes)
    with progress.task("bench identify", total=total) as job:
        for solver, tsets in series.items():
            rows = []
            for n in sizes:
                for ts in tsets:
                    r = run_child({"kind": "identify", "source": "tridisperse", "n": n, "tensors": ts,
                                   "cache_dir": str(cache) if cache else None, "solver": solver}, timeout=3600)
                    r["tensors"] = ts
                    rows.append(r)
                    job.advance(n, note=f"identify N={n} {'+'.join(ts)} solver={solver}: "
                                + (r["error"] if "error" in r else f"{r['identify_s']:.2f} s ({r['solver']}), "
                                                                     f"{r['peak_rss_mb']:.0f} MB"))
            ok = [r for r in rows if "error" not in r]
            fits = {}
            for ts in tsets:
                pts = [(r["n_grains"], r["identify_s"]) for r in ok if r["tensors"] == ts]
                if pts:
                    fits["+".join(ts)] = fit_exponent([a for a, _ in pts], [b for _, b in pts])
            res["series"][solver] = {"rows": rows, "fits": fits, "rve_error_vs_largest": _rve_errors(ok),
                                     "label": "solver='auto' (CHOLMOD when importable)" if solver == "auto" else
                                              "solver='splu' (SuperLU: the default install's path)"}
    # 1e6 grains, C^M only: the default choice (CHOLMOD when importable) and the default install's SuperLU
    if not quick and cap >= 1_000_000:
        for solver in (["cholmod"] if have_cholmod else []) + ["splu"]:
            r = run_child({"kind": "identify", "source": "tiled", "n": TILED_FROM * TILES[0] * TILES[1],
                           "tensors": ["C_M"], "cache_dir": str(cache) if cache else None, "solver": solver},
                          timeout=1800)
            r["tensors"] = ["C_M"]
            res.setdefault("C_M_1e6", {})[solver] = r
            log(f"identify 1e6 C_M {solver}: " + (r.get("error") or f"{r['identify_s']:.1f} s, "
                                                              f"{r['peak_rss_mb']:.0f} MB"))
    goals = {}
    auto = [r for r in res["series"].get("auto", {}).get("rows", []) if "error" not in r]
    fitv = res["series"].get("auto", {}).get("fits", {}).get("C_M+C_m+A")
    if fitv:
        goals["growth_no_faster_than_N^1.5"] = {"exponent": fitv["exponent"], "range": fitv["range"],
                                                "solver": ",".join(sorted({str(r["solver"]) for r in auto})),
                                                "pass": fitv["exponent"] <= 1.5}
    fits = res["series"].get("splu", {}).get("fits", {}).get("C_M+C_m+A")
    if fits:
        goals["growth_no_faster_than_N^1.5_splu"] = {"exponent": fits["exponent"], "range": fits["range"],
                                                     "solver": "splu", "pass": fits["exponent"] <= 1.5}
    for solver, c6 in res.get("C_M_1e6", {}).items():
        key = f"C_M_1e6_under_10min_16GB_{solver}"
        if "identify_s" in c6:
            # "16 GB" read as 16 GiB: peak_rss_mb is in MiB (VmHWM kB / 1024); 16e9 bytes would be 15 259 MiB
            goals[key] = {"seconds": c6["identify_s"], "peak_rss_mb": c6["peak_rss_mb"], "n_grains": c6["n_grains"],
                          "solver": c6.get("solver"), "memory_limit_mib": 16384,
                          "within_16e9_bytes": c6["peak_rss_mb"] * 2**20 < 16e9,
                          "pass": c6["identify_s"] < 600 and c6["peak_rss_mb"] < 16384}
        else:
            goals[key] = {"solver": solver, "pass": False, "why": c6.get("error")}
    res["goals"] = goals
    return res


def plot_identify(res: dict, path: Path, plt) -> Path:
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for source, s in res["series"].items():
        ok = [r for r in s["rows"] if "error" not in r]
        for j, ts in enumerate(sorted({"+".join(r["tensors"]) for r in ok})):
            pts = sorted((r["n_grains"], r["identify_s"], r["peak_rss_mb"]) for r in ok if "+".join(r["tensors"]) == ts)
            mk = "o-" if source == "auto" else "s--"
            ax[0].plot([p[0] for p in pts], [p[1] for p in pts], mk, ms=3, label=f"{source} {ts}", color=f"C{j}")
            ax[1].plot([p[0] for p in pts], [p[2] for p in pts], mk, ms=3, color=f"C{j}")
    for solver, c6 in res.get("C_M_1e6", {}).items():
        if "identify_s" in c6:
            mk = "k*" if solver == "cholmod" else "b*"
            ax[0].plot([c6["n_grains"]], [c6["identify_s"]], mk, ms=10, label=f"tiled tridisperse C_M ({solver})")
            ax[1].plot([c6["n_grains"]], [c6["peak_rss_mb"]], mk, ms=10)
    n = np.array([1e3, 1e6])
    ax[0].plot(n, 0.5 * (n / 1e4) ** 1.5, "k:", lw=0.8, label="N^1.5")
    for a in ax:
        a.set_xscale("log"); a.set_yscale("log"); a.set_xlabel("grains")
    ax[0].set_ylabel("identify() seconds"); ax[1].set_ylabel("peak RSS of the child process, MB")
    ax[0].legend(fontsize=6)
    fig.suptitle(machine_line(res), fontsize=8)
    out = save_png(fig, path)
    plt.close(fig)
    return out
