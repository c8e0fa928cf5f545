"""Benchmark of plane-wave spectral functions (:mod:`grainmech.runtime.mechanics.spectral`) on large cells.

``grainmech bench spectral [--out DIR] [--quick]`` (or ``python -m grainmech.runtime.bench.spectral [OUT]
[--cache=DIR] [--n=25000]``): the jammed tridisperse packing of ``n`` grains (seed 1, overlap 1e-2, the identify
benchmark's, cached and checked by SHA-256 in ``DIR/cache``) and the same packing tiled 2 x 2 with
:func:`grainmech.runtime.assembly.tile` (``4 n`` grains; at ``n = 25000`` 1e5).

1. Time: the longitudinal and the transverse spectral function (one Lanczos sweep of 4 columns, the default
   ``N_STEPS`` steps) at one wave vector of each cell, wall and CPU seconds, the Bloch system's setup apart.  On
   the tiled cell the wave vector is a reciprocal vector of the tiled cell that is not one of the unit cell's
   (odd coordinates), so the plane wave is not periodic on the unit cell and the sweep sees the whole cell; the
   tiled cell's sweep is timed ``REPEATS`` times (the median is the goal's figure), then the longitudinal one
   alone (2 columns).  Goal (issue "Disorder"): both spectral functions of one 1e5-grain cell at one wave vector
   under 60 s, judged on the median wall time of the tiled cell (its CPU time beside it).
2. Spectra: ``omega``, ``gamma`` and their uncertainties of both polarisations on the ``n``-grain packing along x1 at
   ``k = p b_1`` for ``p`` in ``P_LIST``, and at two of them with twice the steps (a check of the uncertainty).

Writes ``OUT/spectral.json`` (default ``docs/bench``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from grainmech.runtime.bench.harness import K_N, K_S, machine_info, write_into

P_LIST = (1, 2, 4, 8, 16, 32)
P_CHECK = (4, 8)
#: timed sweeps of the tiled cell behind the goal's median (the machine is shared: one sweep can be 2x another)
REPEATS = 3
#: the goal: seconds for both polarisations at one wave vector of a 1e5-grain cell
GOAL_SECONDS = 60.0
#: ``--quick``: a small packing and one sweep, a smoke run whose goal is not judged
QUICK_N = 1152


def _one(asm, k, bs, n_steps, polarisations=("longitudinal", "transverse")):
    from grainmech.runtime.mechanics import spectral as spf

    w0, c0 = time.perf_counter(), time.process_time()
    res = spf.spectral_functions(asm, k, k_n=K_N, k_s=K_S, n_steps=n_steps, bloch=bs, polarisations=polarisations)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    rows = [{"polarisation": r.polarisation, "omega": r.omega, "omega_error": r.omega_error, "gamma": r.gamma,
             "gamma_error": r.gamma_error, "eta": r.eta, "speed_mm_per_s": r.omega / float(np.hypot(*k)),
             "weight_at_zero": r.diagnostics["weight_at_zero"], "n_steps": r.diagnostics["n_steps"]} for r in res]
    return {"wavevector": [float(v) for v in k], "k": float(np.hypot(*k)), "n_steps": int(n_steps),
            "wall_seconds": wall, "cpu_seconds": cpu, "lanczos_seconds": res[0].diagnostics["lanczos_seconds"],
            "omega_max": res[0].diagnostics["omega_max"], "spectra": rows}


def _setup(asm):
    from grainmech.runtime.mechanics.dispersion import bloch_system

    w0, c0 = time.perf_counter(), time.process_time()
    bs = bloch_system(asm, k_n=K_N, k_s=K_S)
    return bs, {"grains": int(asm.n_grains), "dofs": int(bs.n_dofs), "contacts": int(bs.system.contacts.n_contacts),
                "setup_wall_seconds": time.perf_counter() - w0, "setup_cpu_seconds": time.process_time() - c0}


def run(out_dir=None, cache_dir=None, n: int = 25_000, log=print, quick: bool = False) -> dict:
    import os

    from grainmech.runtime.assembly import tile
    from grainmech.runtime.bench.assemblies import cached_packing
    from grainmech.runtime.mechanics import spectral as spf
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal

    if quick:
        n = QUICK_N
    repeats = 1 if quick else REPEATS
    doc = {"benchmark": "spectral", "quick": bool(quick), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "machine": machine_info(),
           "k_n": K_N, "k_s": K_S, "rho": 2650.0, "n_steps_default": spf.N_STEPS, "broadening": spf.BROADENING}
    cache = Path(cache_dir) if cache_dir else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    asm, info = cached_packing(n, cache, log)
    doc["packing"] = info
    b = reciprocal(asm.cell)
    bs, meta = _setup(asm)
    log(f"spectral: {n} grains, {meta['dofs']} DOFs")
    timing = {"packing": dict(meta, **_one(asm, b[:, 0] * 8, bs, spf.N_STEPS))}
    big = tile(asm, 2, 2)
    bb = reciprocal(big.cell)
    bsb, metab = _setup(big)
    log(f"spectral: tiled 2 x 2, {big.n_grains} grains, {metab['dofs']} DOFs")
    sweeps = []
    for _ in range(repeats):
        sweeps.append(_one(big, bb[:, 0] * 15 + bb[:, 1] * 1, bsb, spf.N_STEPS))
        sweeps[-1]["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
        log(f"spectral: tiled cell, both polarisations: {sweeps[-1]['wall_seconds']:.1f} s wall, "
            f"{sweeps[-1]['cpu_seconds']:.1f} s CPU")
    med = int(np.argsort([r["wall_seconds"] for r in sweeps])[len(sweeps) // 2])
    timing["tiled"] = dict(metab, **sweeps[med])
    timing["tiled"]["repeats_wall_seconds"] = [r["wall_seconds"] for r in sweeps]
    timing["tiled"]["repeats_cpu_seconds"] = [r["cpu_seconds"] for r in sweeps]
    timing["tiled_longitudinal_only"] = _one(big, bb[:, 0] * 15 + bb[:, 1] * 1, bsb, spf.N_STEPS, ("longitudinal",))
    timing["tiled_longitudinal_only"]["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    del bsb, big
    doc["timing"] = timing
    tiled = timing["tiled"]
    doc["goals"] = {"spectral_function_1e5_cell_one_wavevector_under_60s": {
        "median_wall_seconds": tiled["wall_seconds"], "cpu_seconds": tiled["cpu_seconds"],
        "n_grains": tiled["grains"], "dofs": tiled["dofs"], "repeats": repeats, "polarisations": 2,
        "n_steps": tiled["n_steps"], "pass": bool(tiled["wall_seconds"] < GOAL_SECONDS)}}
    spectra = []
    for p in (P_LIST[:2] if quick else P_LIST):
        spectra.append(_one(asm, b[:, 0] * p, bs, spf.N_STEPS))
        log(f"spectral: p = {p}: " + ", ".join(f"{r['polarisation'][0]} omega {r['omega']:.4e} gamma {r['gamma']:.3e}"
                                              f" +- {r['gamma_error']:.1e}" for r in spectra[-1]["spectra"]))
    doc["spectra_x1"] = spectra
    doc["check_twice_the_steps"] = [_one(asm, b[:, 0] * p, bs, 2 * spf.N_STEPS) for p in (P_CHECK[:1] if quick else P_CHECK)]
    doc["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    if out_dir is not None:
        write_into(out_dir, "spectral", doc)
    return doc


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    args = [a for a in argv if not a.startswith("--")]
    cache = next((a.split("=", 1)[1] for a in argv if a.startswith("--cache=")), None)
    n = int(next((a.split("=", 1)[1] for a in argv if a.startswith("--n=")), 25_000))
    run(args[0] if args else "docs/bench", cache, n)


if __name__ == "__main__":
    main()
