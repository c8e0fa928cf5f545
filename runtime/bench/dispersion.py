"""Benchmark of the Bloch dispersion and the long-wave expansion (issue goals, measured side by side).

Goals:

* ``dispersion_1e5_6_branches_32_k_under_2min``: the 6 lowest branches of a 1e5-grain packing at
  32 wave vectors (shift-invert, one complex SuperLU factorisation per wave vector).
* ``long_wave_within_2x_of_identify_C_M``: :func:`grainmech.runtime.mechanics.longwave.long_wave`
  against ``identify(..., bc='periodic', tensors=('C_M',))`` on the same assembly (same factor).

Assemblies: tridisperse packings (``runtime.packing.tridisperse``, seed 1, overlap 1e-2), the
largest ones built as a packing tiled with ``runtime.assembly.tile`` (labelled so: a tiled
supercell has the same sparsity and cost per DOF, but folded, degenerate branches).  Where the
1e5 run is not made, the per-wave-vector time is extrapolated with the exponent fitted on the
measured sizes, and the JSON says ``extrapolated``.

Entry point :func:`run` ``(quick, out_dir, log) -> dict`` (the measurements and ``goals``);
:func:`plot` draws seconds against N.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

SEED = 1
OVERLAP = 1e-2
K_N, K_S = 17.5, 8.75
N_K = 32
N_BRANCHES = 6
GOAL_SECONDS = 120.0
GOAL_RATIO = 2.0
#: (label, packing size, tiles) of the full run; quick runs the first two
SIZES = (("tridisperse", 1152, (1, 1)), ("tridisperse", 4608, (1, 1)), ("tiled", 4608, (2, 2)),
         ("tiled", 4608, (3, 3)))
TARGET = 100_000
#: above this many grains the dispersion is timed on N_K / 4 wave vectors
LARGE = 20_000


def _blas() -> list:
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return ["threadpoolctl not installed"]
    return [{k: d.get(k) for k in ("internal_api", "version", "num_threads", "architecture")} for d in threadpool_info()]


def _assembly(n: int, tiles, cache: Path | None, log):
    from grainmech.runtime.assembly import load, save, tile
    from grainmech.runtime.packing import tridisperse

    f = None if cache is None else cache / f"tridisperse_N{n}_seed{SEED}_overlap{OVERLAP:g}.npz"
    if f is not None and f.is_file():
        a = load(f)
    else:
        t0 = time.perf_counter()
        a = tridisperse(n, SEED, overlap=OVERLAP)
        log(f"dispersion: built tridisperse N={n} in {time.perf_counter() - t0:.1f} s")
        if f is not None:
            save(a, f)
    return a if tuple(tiles) == (1, 1) else tile(a, *tiles)


def _measure(asm, n_k: int, repeats: int) -> dict:
    from grainmech.runtime.mechanics.dispersion import bloch_system, dispersion
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.mechanics.longwave import long_wave

    t0 = time.perf_counter()
    bs = bloch_system(asm, k_n=K_N, k_s=K_S)
    t_build = time.perf_counter() - t0
    d = 2 * float(np.mean(asm.radii))
    t = np.linspace(0, np.pi / 2, n_k)
    mag = np.linspace(0.05, 1.0, n_k) * np.pi / d
    k = mag[:, None] * np.stack([np.cos(t), np.sin(t)], axis=1)
    t0 = time.perf_counter()
    res = dispersion(None, k, k_n=K_N, k_s=K_S, n_branches=N_BRANCHES, bloch=bs, method="sparse", return_modes=False)
    t_disp = time.perf_counter() - t0
    lw_t, id_t = [], []
    for _ in range(repeats):       # side by side, alternating
        t0 = time.perf_counter()
        long_wave(asm, k_n=K_N, k_s=K_S)
        lw_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        identify(asm, k_n=K_N, k_s=K_S, bc="periodic", tensors=("C_M",))
        id_t.append(time.perf_counter() - t0)
    return {"n_grains": int(asm.n_grains), "n_dofs": bs.n_dofs, "assembly": asm.name, "build_s": t_build,
            "dispersion_s": t_disp, "per_wavevector_s": t_disp / n_k, "n_wavevectors": n_k,
            "omega_min_max": [float(res.omega.min()), float(res.omega.max())],
            "long_wave_s": lw_t, "identify_C_M_s": id_t,
            "long_wave_median_s": statistics.median(lw_t), "identify_C_M_median_s": statistics.median(id_t),
            "ratio": statistics.median(lw_t) / statistics.median(id_t)}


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
    n_k = 4 if quick else N_K
    rows = []
    for label, n, tiles in sizes:
        asm = _assembly(n, tiles, cache, log)
        # beyond LARGE grains fewer wave vectors (the time per wave vector is what is extrapolated)
        r = _measure(asm, n_k if asm.n_grains <= LARGE else max(4, n_k // 4), 1 if quick else 3)
        r["source"] = label if label == "tridisperse" else f"tridisperse N={n} tiled {tiles[0]}x{tiles[1]}"
        rows.append(r)
        log(f"dispersion: N={r['n_grains']}: {r['per_wavevector_s']:.3g} s per wave vector, long wave "
            f"{r['long_wave_median_s']:.3g} s vs identify C^M {r['identify_C_M_median_s']:.3g} s (ratio {r['ratio']:.2f})")
    N = np.array([r["n_grains"] for r in rows], dtype=float)
    tk = np.array([r["per_wavevector_s"] for r in rows])
    p = float(np.polyfit(np.log(N[-3:]), np.log(tk[-3:]), 1)[0]) if len(N) >= 2 else None
    measured_target = [r for r in rows if r["n_grains"] >= TARGET]
    if measured_target:
        t32 = measured_target[0]["per_wavevector_s"] * N_K   # scaled to 32 wave vectors
        extrap = False
    else:
        t32 = float(tk[-1] * (TARGET / N[-1]) ** p * N_K) if p is not None else None
        extrap = True
    ratios = [r["ratio"] for r in rows]
    goals = {
        "dispersion_1e5_6_branches_32_k_under_2min": {
            "seconds": t32, "exponent": p, "extrapolated": extrap, "from_n_grains": int(N[-1]),
            "solver": "scipy SuperLU (complex), one factorisation per wave vector",
            "pass": None if t32 is None else bool(t32 < GOAL_SECONDS)},
        "long_wave_within_2x_of_identify_C_M": {
            "ratio_largest": ratios[-1], "ratios": ratios, "n_grains": [int(x) for x in N],
            "extrapolated": True if N[-1] < TARGET else False,
            "pass": bool(max(ratios) <= GOAL_RATIO)},
    }
    machine = {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
               "blas": _blas(), "cpu": platform.processor() or platform.machine(),
               "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
               "OPENBLAS_CORETYPE set": "OPENBLAS_CORETYPE" in os.environ}
    return {"benchmark": "dispersion", "quick": quick, "machine": machine, "k_n": K_N, "k_s": K_S,
            "n_branches": N_BRANCHES, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "series": rows, "goals": goals}


def plot(doc: dict, path, plt):
    """Seconds against N: per wave vector, long wave and identify C^M."""
    rows = doc["series"]
    N = [r["n_grains"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.loglog(N, [r["per_wavevector_s"] for r in rows], "o-", label="dispersion, per wave vector (6 branches)")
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
    """Run, write ``dispersion.json`` (and ``dispersion.png`` with matplotlib) into ``out_dir``."""
    import json

    from grainmech.atomic import atomic_write_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tic = time.perf_counter()
    doc = run(quick, out, print, cache_dir=cache_dir)
    doc["wall_s"] = time.perf_counter() - tic
    doc["command"] = "python -m grainmech.runtime.bench.dispersion" + (" --quick" if quick else "")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        plot(doc, out / "dispersion.png", plt)
        doc["plot"] = "dispersion.png"
    except ImportError:
        doc["plot"] = "matplotlib not installed"
    return atomic_write_text(out / "dispersion.json", json.dumps(doc, indent=1, default=float))


if __name__ == "__main__":  # pragma: no cover
    import sys

    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    cache = next((a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--cache=")), None)
    main(args[0] if args else "docs/bench", "--quick" in sys.argv, cache)
