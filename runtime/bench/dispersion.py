"""Benchmark of the Bloch dispersion and the long-wave expansion (issue goals, measured side by side).

Goals:

* ``dispersion_1e5_6_branches_32_k_under_2min``: the 6 lowest branches of a 1e5-grain packing at
  32 wave vectors with ``method='subspace'`` (Rayleigh-Ritz on folded long waves, one real
  factorisation; default tolerance, fallbacks counted), its setup included, its omegas compared
  with the shift-invert path (one complex factorisation per wave vector: SuperLU, or CHOLMOD with
  one symbolic analysis for all wave vectors), timed side by side on wave vectors of the same 32.
  At every size the subspace path runs with the default tolerance: its time includes its fallbacks.
* ``long_wave_within_2x_of_identify_C_M``: :func:`grainmech.runtime.mechanics.longwave.long_wave`
  against ``identify(..., bc='periodic', tensors=('C_M',))`` on the same assembly with the same
  factorisation backend, alternating.

Assemblies: tridisperse packings (``runtime.packing.tridisperse``, seed 1, overlap 1e-2: the identify
benchmark's, cached and verified by SHA-256 in ``DIR/cache``) of 1152, 4608, 10 000 and 100 000 grains, and
beside the last the 4608-grain packing tiled 5 x 5 with ``runtime.assembly.tile`` (labelled so: a tiled
supercell has the same sparsity and cost per DOF, but folded, degenerate branches).  The goals are judged
on the random 1e5 packing; a fresh cache folder spends about 12 minutes building it first.  Above
``LARGE`` grains fewer wave vectors are timed and the 32-wave-vector time is the per-wave-vector
median times 32 (the JSON says from how many).

Entry point :func:`run` ``(quick, out_dir, log) -> dict`` (the measurements and ``goals``);
:func:`plot` draws seconds against N.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

K_N, K_S = 17.5, 8.75
N_K = 32
N_BRANCHES = 6
GOAL_SECONDS = 120.0
GOAL_RATIO = 2.0
#: (label, packing size, tiles) of the full run; quick runs the first two.  The goals are judged on the
#: random 1e5 packing (the last row); the tiled cell beside it has the same size and a known long-wave spectrum
SIZES = (("tridisperse", 1152, (1, 1)), ("tridisperse", 4608, (1, 1)), ("tridisperse", 10000, (1, 1)),
         ("tiled", 4608, (5, 5)), ("tridisperse", 100_000, (1, 1)))
TARGET = 100_000
#: above this many grains the dispersion is timed on a few wave vectors (per solver) and the
#: long-wave comparison with the fallback solver is made once
LARGE = 20_000
LARGE_SEL = {"cholmod": [0, N_K - 1], "splu": [0]}


def _blas() -> list:
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return ["threadpoolctl not installed"]
    return [{k: d.get(k) for k in ("internal_api", "version", "num_threads", "architecture")} for d in threadpool_info()]


def _assembly(n: int, tiles, cache: Path | None, log):
    """The packing of ``n`` grains, cached and verified by :func:`grainmech.runtime.bench.assemblies.cached_packing`
    (the identify benchmark's packings: the same seed and overlap), tiled ``tiles``."""
    from grainmech.runtime.assembly import tile
    from grainmech.runtime.bench.assemblies import cached_packing

    a = cached_packing(n, cache, log)[0]
    return a if tuple(tiles) == (1, 1) else tile(a, *tiles)


def _solvers() -> tuple[str, ...]:
    from grainmech.runtime.mechanics.factor import cholmod_available

    return ("cholmod", "splu") if cholmod_available() else ("splu",)


def _wavevectors(asm, n_k: int) -> np.ndarray:
    d = 2 * float(np.mean(asm.radii))
    t = np.linspace(0, np.pi / 2, n_k)
    mag = np.linspace(0.05, 1.0, n_k) * np.pi / d
    return mag[:, None] * np.stack([np.cos(t), np.sin(t)], axis=1)


def _accepted(diag: dict, stage: int) -> int:
    """Wave vectors the subspace path accepted after ``stage`` stages (dispersion diagnostics)."""
    return int(sum(p == "subspace" and st == stage for p, st in zip(diag["paths"], diag["stages"])))


def measure(asm, n_k: int, repeats: int, solvers=None, large: bool = False) -> dict:
    """One assembly: the dispersion with each solver on the same wave vectors (the first ``n_k`` of the
    benchmark's 32 (every ``32 / n_k``-th), ``LARGE_SEL`` above ``LARGE`` grains), the subspace path on all 32,
    then long wave against identify C^M."""
    from grainmech.runtime.mechanics.dispersion import bloch_system, dispersion
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.mechanics.longwave import long_wave

    from grainmech.runtime.mechanics.bloch_subspace import SUBSPACE_TOL

    solvers = _solvers() if solvers is None else tuple(solvers)
    t0 = time.perf_counter()
    bs = bloch_system(asm, k_n=K_N, k_s=K_S)
    t_build = time.perf_counter() - t0
    k32 = _wavevectors(asm, N_K)
    disp, omegas, chosen = {}, {}, {}
    for solver in solvers:
        # shift-invert on wave vectors of the 32: every (32 / n_k)-th, or the first and the last at 1e5
        sel = LARGE_SEL[solver] if large else list(range(0, N_K, N_K // n_k))[:n_k]
        chosen[solver] = sel
        t0 = time.perf_counter()
        res = dispersion(None, k32[sel], k_n=K_N, k_s=K_S, n_branches=N_BRANCHES, bloch=bs, method="sparse",
                         return_modes=False, solver=solver)
        t = time.perf_counter() - t0
        omegas[solver] = res.omega
        disp[solver] = {"seconds": t, "n_wavevectors": len(sel), "wavevector_indices": sel,
                        "per_wavevector_s": t / len(sel),
                        "omega_min_max": [float(res.omega.min()), float(res.omega.max())],
                        "method": res.diagnostics["method"]}
    if len(solvers) > 1:
        common = sorted(set(chosen[solvers[0]]) & set(chosen[solvers[1]]))
        a = omegas[solvers[0]][[chosen[solvers[0]].index(i) for i in common]]
        b = omegas[solvers[1]][[chosen[solvers[1]].index(i) for i in common]]
        agree = float(np.max(np.abs(a - b) / b))
    else:
        agree = None
    # the subspace path on all 32 wave vectors with the default tolerance, its fallbacks to shift-invert counted
    # in the time: where it pays and where it does not
    tol = SUBSPACE_TOL
    t0, c0 = time.perf_counter(), time.process_time()
    sub = dispersion(None, k32, k_n=K_N, k_s=K_S, n_branches=N_BRANCHES, bloch=bs, method="subspace", tol=tol,
                     return_modes=False)
    t_sub, c_sub = time.perf_counter() - t0, time.process_time() - c0
    d = sub.diagnostics
    ref_s = solvers[0]
    err = np.max(np.abs(sub.omega[chosen[ref_s]] - omegas[ref_s]) / omegas[ref_s], axis=1)
    est = [e for e in d["omega_error_estimate"] if e is not None]
    subspace = {"seconds": t_sub, "cpu_seconds": c_sub, "n_wavevectors": N_K, "per_wavevector_s": t_sub / N_K,
                "setup_s": d["setup_seconds"], "tol": tol, "n_subspace": d["n_subspace"],
                "n_fallback": N_K - d["n_subspace"], "n_G": d["n_G"], "stages": d["stages"],
                "n_accepted_first_stage": _accepted(d, 1), "n_accepted_second_stage": _accepted(d, 2),
                "omega_error_estimate_max": max(est) if est else None,
                "n_within_default_tol": int(sum(e is not None and e <= SUBSPACE_TOL for e in d["omega_error_estimate"])),
                "omega_error_vs_shift_invert": {"reference": ref_s, "wavevector_indices": chosen[ref_s],
                                                "max_relative": err.tolist(),
                                                "estimate": [d["omega_error_estimate"][i] for i in chosen[ref_s]]},
                "speedup_per_wavevector": disp[ref_s]["per_wavevector_s"] / (t_sub / N_K)}
    lw_t = {s: [] for s in solvers}
    id_t = {s: [] for s in solvers}
    lw_c = {s: [] for s in solvers}
    id_c = {s: [] for s in solvers}
    for solver in solvers:
        reps = 1 if (large and solver != solvers[0]) else repeats
        for _ in range(reps):       # side by side, alternating; CPU time beside wall time (a shared machine)
            t0, c0 = time.perf_counter(), time.process_time()
            long_wave(asm, k_n=K_N, k_s=K_S, solver=solver)
            lw_t[solver].append(time.perf_counter() - t0)
            lw_c[solver].append(time.process_time() - c0)
            t0, c0 = time.perf_counter(), time.process_time()
            identify(asm, k_n=K_N, k_s=K_S, bc="periodic", tensors=("C_M",), solver=solver)
            id_t[solver].append(time.perf_counter() - t0)
            id_c[solver].append(time.process_time() - c0)
    main_s = solvers[0]
    med = statistics.median
    return {"n_grains": int(asm.n_grains), "n_dofs": bs.n_dofs, "assembly": asm.name, "build_s": t_build,
            "solver": main_s, "dispersion": disp, "subspace": subspace, "omega_max_relative_difference_between_solvers": agree,
            "dispersion_s": disp[main_s]["seconds"], "per_wavevector_s": disp[main_s]["per_wavevector_s"],
            "n_wavevectors": disp[main_s]["n_wavevectors"], "omega_min_max": disp[main_s]["omega_min_max"],
            "long_wave_s": lw_t, "identify_C_M_s": id_t, "long_wave_cpu_s": lw_c, "identify_C_M_cpu_s": id_c,
            "ratio_cpu": med(lw_c[main_s]) / med(id_c[main_s]),
            "long_wave_median_s": med(lw_t[main_s]), "identify_C_M_median_s": med(id_t[main_s]),
            "ratio": med(lw_t[main_s]) / med(id_t[main_s]),
            "ratio_by_solver": {s: med(lw_t[s]) / med(id_t[s]) for s in solvers}}


def run(quick: bool = False, out_dir=None, log=print, cache_dir=None) -> dict:
    """Measure both goals; returns the JSON-ready result (``series``, ``goals``, ``machine``).

    Packings are cached in ``cache_dir`` (default ``out_dir/cache``)."""
    import os
    import platform

    import scipy

    cache = None
    if cache_dir is not None or out_dir is not None:
        cache = Path(cache_dir) if cache_dir is not None else Path(out_dir) / "cache"
        cache.mkdir(parents=True, exist_ok=True)
    sizes = SIZES[:2] if quick else SIZES
    n_k = 4 if quick else 8
    rows = []
    load_start = os.getloadavg()
    for label, n, tiles in sizes:
        asm = _assembly(n, tiles, cache, log)
        r = measure(asm, n_k, 1 if quick else 3, large=asm.n_grains > LARGE)
        r["source"] = label if label == "tridisperse" else f"tridisperse N={n} tiled {tiles[0]}x{tiles[1]}"
        r["load_average"] = list(os.getloadavg())
        rows.append(r)
        sb = r["subspace"]
        log(f"dispersion: N={r['n_grains']}: " + ", ".join(
            f"{s} {v['per_wavevector_s']:.3g} s per wave vector" for s, v in r["dispersion"].items())
            + f"; subspace {sb['per_wavevector_s']:.3g} s per wave vector (32, setup {sb['setup_s']:.3g} s, "
            f"{sb['n_fallback']} fallbacks), omega error vs shift-invert "
            f"{max(sb['omega_error_vs_shift_invert']['max_relative']):.2e}"
            + f"; long wave / identify C^M: " + ", ".join(f"{s} {x:.2f}" for s, x in r["ratio_by_solver"].items()))
    N = np.array([r["n_grains"] for r in rows], dtype=float)
    # the shift-invert time per wave vector against N over the random packings (the growth of its factorisation)
    rand = [r for r in rows if r["source"] == "tridisperse"]
    Nr = np.array([r["n_grains"] for r in rand], dtype=float)
    tk = np.array([r["per_wavevector_s"] for r in rand])
    p = float(np.polyfit(np.log(Nr[-3:]), np.log(tk[-3:]), 1)[0]) if len(Nr) >= 2 else None
    measured_target = [r for r in rows if r["n_grains"] >= TARGET]
    from grainmech.runtime.mechanics.bloch_subspace import SUBSPACE_TOL

    # the random packing of the target size if there is one (the tiled cell's folded branches are easier)
    big = next((r for r in measured_target if r["source"] == "tridisperse"),
               measured_target[0] if measured_target else rows[-1])
    if measured_target:
        t32 = big["per_wavevector_s"] * N_K   # shift-invert, scaled to 32 wave vectors
    else:
        t32 = float(tk[-1] * (TARGET / Nr[-1]) ** p * N_K) if p is not None else None
    sub = big["subspace"]
    sub_err = max(sub["omega_error_vs_shift_invert"]["max_relative"])
    ratios = [r["ratio"] for r in rows]
    goals = {
        "dispersion_1e5_6_branches_32_k_under_2min": {
            "seconds": sub["seconds"], "cpu_seconds": sub["cpu_seconds"],
            "method": "subspace (32 wave vectors measured, setup included)",
            "n_grains": big["n_grains"], "source": big["source"], "extrapolated": not measured_target,
            "tol": sub["tol"],
            "n_subspace": sub["n_subspace"], "n_fallback": sub["n_fallback"],
            "omega_error_vs_shift_invert_max": sub_err,
            "pass": bool(measured_target) and bool(sub["seconds"] < GOAL_SECONDS) and bool(sub_err <= SUBSPACE_TOL),
            "also": [{"source": r["source"], "n_grains": r["n_grains"], "seconds": r["subspace"]["seconds"],
                      "n_fallback": r["subspace"]["n_fallback"]} for r in measured_target if r is not big],
            "shift_invert": {"seconds": t32, "exponent": p, "extrapolated": not measured_target,
                             "from_n_grains": int(big["n_grains"]),
                             "solver": big["dispersion"][big["solver"]]["method"],
                             "from_n_wavevectors": big["n_wavevectors"],
                             "per_wavevector_s_by_solver": {s: v["per_wavevector_s"] for s, v in big["dispersion"].items()},
                             "under_goal": None if t32 is None else bool(t32 < GOAL_SECONDS)}},
        "long_wave_within_2x_of_identify_C_M": {
            "ratio_largest": ratios[-1], "ratio_largest_cpu": rows[-1]["ratio_cpu"], "ratios": ratios,
            "n_grains": [int(x) for x in N],
            "ratios_by_solver": [r["ratio_by_solver"] for r in rows],
            "extrapolated": True if N[-1] < TARGET else False,
            "pass": bool(ratios[-1] <= GOAL_RATIO), "judged_at_n_grains": int(N[-1])},
    }
    machine = {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
               "blas": _blas(), "cpu": platform.processor() or platform.machine(),
               "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
               "OPENBLAS_CORETYPE set": "OPENBLAS_CORETYPE" in os.environ, "cpu_count": os.cpu_count(),
               "load_average_at_start": list(load_start), "solvers": list(_solvers())}
    return {"benchmark": "dispersion", "quick": quick, "machine": machine, "k_n": K_N, "k_s": K_S,
            "n_branches": N_BRANCHES, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "series": rows, "goals": goals}


def plot(doc: dict, path, plt):
    """Seconds against N: per wave vector, long wave and identify C^M."""
    rows = doc["series"]
    N = [r["n_grains"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.loglog(N, [r["per_wavevector_s"] for r in rows], "o-", label="dispersion, shift-invert, per wave vector")
    ax.loglog(N, [r["subspace"]["per_wavevector_s"] for r in rows], "D-",
              label="dispersion, subspace, per wave vector (setup included)")
    ax.loglog(N, [r["long_wave_median_s"] for r in rows], "s-", label="long-wave expansion")
    ax.loglog(N, [r["identify_C_M_median_s"] for r in rows], "^-", label="identify C^M (periodic)")
    ax.set_xlabel("grains N")
    ax.set_ylabel("seconds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(out_dir: str = "docs/bench", quick: bool = False, cache_dir=None) -> Path:
    """Run, write ``dispersion.json`` (the form ``grainmech bench dispersion`` writes) and ``dispersion.png``
    (with matplotlib) into ``out_dir``."""
    from grainmech.runtime.bench.harness import machine_info, write_json
    from grainmech.runtime.bench.summary import harness_record

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    machine = machine_info()
    tic = time.perf_counter()
    res = run(quick, out, print, cache_dir=cache_dir)
    doc = harness_record("dispersion", res, machine, time.perf_counter() - tic,
                         "python -m grainmech.runtime.bench.dispersion" + (" --quick" if quick else ""))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        plot(doc, out / "dispersion.png", plt)
        doc["plot"] = "dispersion.png"
    except ImportError:
        doc["plot"] = "matplotlib not installed"
    return write_json(out / "dispersion.json", doc)


if __name__ == "__main__":  # pragma: no cover
    import sys

    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    cache = next((a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--cache=")), None)
    main(args[0] if args else "docs/bench", "--quick" in sys.argv, cache)
