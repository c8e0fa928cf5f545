"""Benchmark of what identifying each continuum of ``docs/dispersion.md`` costs against identifying C^M.

``grainmech bench models [--out DIR] [--quick]``: the jammed tridisperse packing of ``N`` grains (seed 1,
overlap 1e-2, the identify benchmark's, cached and checked by SHA-256 in ``DIR/cache``) tiled 2 x 2 with
:func:`grainmech.runtime.assembly.tile` (at ``N = 25000``: 1e5 grains, 297 528 DOFs; the tiled cell has the
sparsity and cost per DOF of a random 1e5 packing), ``K_n = 2 K_s = 17.5 kN/mm``, ``G = 0``.

The baseline is :func:`grainmech.runtime.mechanics.identify.identify` periodic, C^M only (what identifying the
Cauchy continuum costs).  Then, on a fresh Bloch system per repeat, the identification of every model that the
assembly determines, in the order :func:`grainmech.runtime.mechanics.wave_models.study` runs it, each part timed
(wall and CPU seconds; the medians over ``REPEATS``):

* ``bloch_system``: the Bloch system of the cell;
* ``C_M``: :func:`grainmech.runtime.mechanics.identify.periodic_C_M`, which factors the periodic ``K_ff`` once for
  the parts after it (``BlochSystem.factor_cache``);
* ``long_wave``: the exact long-wave ``c`` and ``d`` (:func:`grainmech.runtime.mechanics.longwave.long_wave`)
  and the plane-wave part of A (:func:`grainmech.runtime.mechanics.wave_constants.fit_plane_wave_part`): the
  gradient model and the inertia gradient with ``l^2 = -d/c``;
* ``cosserat``: :func:`grainmech.runtime.mechanics.cosserat.identify_cosserat` (timed also when it refuses the
  packing, as it does at ``G = 0``: the work up to the refusal is the same; ``refused`` records why);
* ``C_m, A (paper)``: :func:`identify` in the paper's boundary mode (another DOF partition: a factorisation of its
  own), and the grains' micro-inertia: the paper's micromorphic model;
* ``one training line``: the inertia-gradient and relaxed micromorphic fits need the acoustic branches along the
  12 training lines of :data:`grainmech.runtime.mechanics.wave_models.TRAINING_DEG` (``N_K`` wave vectors each,
  12 branches followed); one line is timed once and the 12 are its time times 12 (``extrapolated``), the
  least-squares fit itself not included (its size does not grow with the cell).

Goal (issue "Waves, part 2"): every model of a 1e5-grain packing identified in under 3x the time of its C^M.
Judged twice: the models identified from the assembly alone (the median total of the parts above but the training
line, against the baseline's median), and with the fitted models' training lines added.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from grainmech.runtime.bench.harness import K_N, K_S, machine_info

#: the packing tiled 2 x 2 (full run; 1e5 grains) and the quick run's
N_FULL, N_QUICK = 25_000, 1152
#: repeats of each timed part behind its median
REPEATS = 3
#: wave vectors per training line (wave_models.study's default ``n_k``)
N_K = 32
#: the goal's bound on (time of every model) / (time of C^M)
GOAL_RATIO = 3.0
#: the timed parts of the identified models, in the order they run
PARTS = ("bloch_system", "C_M", "long_wave", "cosserat", "C_m, A (paper)")


def _timed(f, repeats: int):
    """``(value of the last call, median wall s, median CPU s, [wall s])``."""
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        out = f()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return out, float(np.median(walls)), float(np.median(cpus)), walls


def run(out_dir=None, cache_dir=None, quick: bool = False, log=print) -> dict:
    from grainmech.runtime.assembly import tile
    from grainmech.runtime.bench.assemblies import cached_packing
    from grainmech.runtime.mechanics import wave_constants as wc
    from grainmech.runtime.mechanics.cosserat import identify_cosserat
    from grainmech.runtime.mechanics.dispersion import bloch_system, direction, micro_inertia
    from grainmech.runtime.mechanics.identify import identify, periodic_C_M
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.mechanics.wave_models import TRAINING_DEG, followed_line

    n = N_QUICK if quick else N_FULL
    repeats = 1 if quick else REPEATS
    cache = Path(cache_dir) if cache_dir else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    base, info = cached_packing(n, cache, log)
    asm = tile(base, 2, 2)
    consts = dict(k_n=K_N, k_s=K_S, k_ns=0.0, G=0.0)
    log(f"models: {asm.n_grains} grains (the {n}-grain packing tiled 2 x 2)")
    parts: dict = {name: [] for name in PARTS}
    refused = {}
    baseline = _timed(lambda: identify(asm, bc="periodic", tensors=("C_M",), **consts).C_M, repeats)
    log(f"models: identify C^M (baseline): {baseline[1]:.2f} s wall, {baseline[2]:.2f} s CPU (median of {repeats})")
    th = np.linspace(0.0, np.pi, 73)[:-1]

    def longwave(bs):
        lw = long_wave(None, bloch=bs, **consts)
        c, d = lw.coefficients(th)
        return wc.fit_plane_wave_part(lw.christoffel(th), d, th)

    def cosserat(bs):
        try:
            return identify_cosserat(bloch=bs, **consts)
        except ValueError as e:
            refused["cosserat"] = str(e)

    totals = []
    for _ in range(repeats):
        bs = None
        w0, c0 = time.perf_counter(), time.process_time()
        for name, f in (("bloch_system", lambda: bloch_system(asm, **consts)), ("C_M", lambda: periodic_C_M(bs)),
                        ("long_wave", lambda: longwave(bs)), ("cosserat", lambda: cosserat(bs)),
                        ("C_m, A (paper)", lambda: (identify(asm, bc="paper", tensors=("C_m", "A"), **consts),
                                                    micro_inertia(bs)))):
            val, wall, cpu, _ = _timed(f, 1)
            if name == "bloch_system":
                bs = val
            parts[name].append((wall, cpu))
        totals.append((time.perf_counter() - w0, time.process_time() - c0))
        log(f"models: identified models: {totals[-1][0]:.2f} s wall, {totals[-1][1]:.2f} s CPU")
    parts = {name: {"wall_seconds": float(np.median([w for w, _ in v])), "cpu_seconds": float(np.median([c for _, c in v])),
                    "repeats_wall_seconds": [w for w, _ in v]} for name, v in parts.items()}
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary

    ang = TRAINING_DEG[0]
    t = np.deg2rad(ang)
    km = zone_boundary(reciprocal(bs.cell), (np.cos(t), np.sin(t)))
    kv = direction(ang, km, N_K)
    kmag = np.hypot(kv[:, 0], kv[:, 1])
    disc, line_wall, line_cpu, _ = _timed(lambda: followed_line(bs, kv, kmag, n_branches=2, method="auto", k_n=K_N,
                                                                  k_s=K_S)[0], 1)
    log(f"models: one training line: {line_wall:.1f} s wall, {line_cpu:.1f} s CPU")
    parts["one training line"] = {"wall_seconds": line_wall, "cpu_seconds": line_cpu}
    base_s, base_cpu = baseline[1], baseline[2]
    identified = float(np.median([w for w, _ in totals]))
    identified_cpu = float(np.median([c for _, c in totals]))
    lines = len(TRAINING_DEG) * line_wall
    ratios = {p: v["wall_seconds"] / base_s for p, v in parts.items()}
    goals = {
        "identified_models_1e5_under_3x_C_M": {
            "ratio": identified / base_s, "ratio_cpu": identified_cpu / base_cpu, "C_M_seconds": base_s,
            "identified_seconds": identified, "n_grains": int(asm.n_grains), "pass": bool(identified / base_s < GOAL_RATIO)},
        "every_model_with_fits_1e5_under_3x_C_M": {
            "ratio": (identified + lines) / base_s, "ratio_cpu": (identified_cpu + 12 * line_cpu) / base_cpu,
            "extrapolated": True, "training_lines": len(TRAINING_DEG), "n_k": N_K, "n_grains": int(asm.n_grains),
            "pass": bool((identified + lines) / base_s < GOAL_RATIO)}}
    return {"benchmark": "models", "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "machine": machine_info(),
            "quick": bool(quick), "k_n": K_N, "k_s": K_S, "packing": info, "tiles": [2, 2],
            "n_grains": int(asm.n_grains), "dofs": int(bs.n_dofs), "repeats": repeats,
            "baseline_identify_C_M": {"wall_seconds": baseline[1], "cpu_seconds": baseline[2],
                                      "repeats_wall_seconds": baseline[3]},
            "identified_models_repeats": [{"wall_seconds": w, "cpu_seconds": c} for w, c in totals], "parts": parts,
            "ratios_to_C_M": ratios, "training_line": {"angle_deg": float(ang), "k_max": float(km), "n_k": N_K,
                                                       "method": disc.diagnostics["method"]},
            "refused": refused, "goals": goals}
