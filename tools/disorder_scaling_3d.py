"""The gradient constant of jammed sphere packings against the cell size (issue #26 in 3-D), recorded.

    python tools/disorder_scaling_3d.py --out docs/bench/disorder_scaling_3d.json [--sizes 500 1000 2000 4000]
        [--seeds 6] [--overlaps 0.01 0.001]

Per size ``N``, seed and mean overlap: the packing ``spheres:N:SEED:OVERLAP``, its exact long-wave
coefficients along x1 (:func:`grainmech.runtime.mechanics.longwave.long_wave`, three acoustic branches by
ascending ``c``: two transverse, one longitudinal), then per overlap the size laws of every ``c`` and ``d``
over ``L = N^(1/3)`` (:func:`grainmech.runtime.ensembles.laws.fit_size_laws_from_samples`) and the study's
verdict (:func:`grainmech.runtime.ensembles.verdict.study_verdict`, the rule the ensemble report applies).
The scenes do not take ``[dispersion]`` on spheres yet, so this loop over members stands in for the
ensemble (``docs/dispersion.md``, "Gradient constant against the cell size"); a member that cannot be
packed or is floppy is recorded with its error and the others go on.  Contacts ``K_n = 17.5``,
``K_s = 8.75`` kN/mm, ``G = G_t = 0``.  Written atomically, strict JSON.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech

K_N, K_S = 17.5, 8.75
BRANCHES = ("T1", "T2", "L")


def member(n: int, seed: int, overlap: float) -> dict:
    """One packing's long waves along x1, or its error."""
    import numpy as np

    from grainmech.runtime.assembly.spec import from_spec
    from grainmech.runtime.mechanics.longwave import long_wave

    spec = f"spheres:{n}:{seed}:{overlap:g}"
    t0 = time.perf_counter()
    try:
        asm = from_spec(spec)
        t1 = time.perf_counter()
        lw = long_wave(asm, k_n=K_N, k_s=K_S)
        c, d = lw.coefficients(np.array([[1.0, 0.0, 0.0]]))
    except Exception as exc:                    # recorded: the other members go on
        return {"spec": spec, "n_grains": n, "seed": seed, "overlap": overlap, "error": f"{type(exc).__name__}: {exc}",
                "seconds": time.perf_counter() - t0}
    t2 = time.perf_counter()
    return {"spec": spec, "n_grains": n, "seed": seed, "overlap": overlap, "c": c[0].tolist(), "d": d[0].tolist(),
            "n_rattlers": lw.diagnostics.get("n_rattlers"), "pack_seconds": t1 - t0, "long_wave_seconds": t2 - t1,
            "seconds": t2 - t0}


def laws_group(rows: list[dict], overlap: float, sizes: list[int]) -> dict:
    """The size laws of every c and d of one overlap, in the shape of ``run.laws_table``'s groups, and the
    verdict."""
    import numpy as np

    from grainmech.runtime.ensembles import laws
    from grainmech.runtime.ensembles.verdict import study_verdict

    done = [r for r in rows if r["overlap"] == overlap and "error" not in r]
    have = [n for n in sizes if sum(r["n_grains"] == n for r in done) >= 2]
    group = {"values": {"assembly.overlap": overlap}, "sizes": have, "L": [n ** (1.0 / 3.0) for n in have],
             "L_rule": "N^(1/D)", "d": {}, "damping": []}
    for kind in ("c", "d"):
        for b, name in enumerate(BRANCHES):
            q = f"long_wave:{kind}_x1_{name}"
            samples = [np.array([r[kind][b] for r in done if r["n_grains"] == n]) for n in have]
            if len(have) < laws.MIN_POINTS:
                group["d"][q] = {"skipped": f"{len(have)} sizes with 2 or more members, {laws.MIN_POINTS} needed"}
                continue
            group["d"][q] = laws.fit_size_laws_from_samples(group["L"], samples).to_dict()
    if group["d"]:
        group["verdict"] = study_verdict(group, [], 3)
    return group


def statistics(rows: list[dict], overlap: float, sizes: list[int]) -> list[dict]:
    """Per size: the members done and failed, mean and sample standard deviation of each c and d."""
    import numpy as np

    out = []
    for n in sizes:
        done = [r for r in rows if r["overlap"] == overlap and r["n_grains"] == n and "error" not in r]
        row = {"n_grains": n, "overlap": overlap, "done": len(done),
               "failed": sum(r["overlap"] == overlap and r["n_grains"] == n and "error" in r for r in rows)}
        for kind in ("c", "d"):
            for b, name in enumerate(BRANCHES):
                x = np.array([r[kind][b] for r in done])
                row[f"{kind}_{name}"] = ({"mean": float(x.mean()), "std": float(x.std(ddof=1))} if x.size >= 2 else None)
        out.append(row)
    return out


def main(argv=None) -> int:
    from grainmech import strict_json
    from grainmech.atomic import atomic_write_text
    from grainmech.runtime.bench.harness import machine_info

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 1000, 2000, 4000])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--overlaps", type=float, nargs="+", default=[0.01, 0.001])
    args = ap.parse_args(argv)
    started = time.time()
    plan = [(ov, n, seed) for ov in args.overlaps for n in args.sizes for seed in range(1, args.seeds + 1)]
    rows = []

    def record() -> dict:
        # written after every member, so a run stopped early leaves a record of what it did, and says so
        status = ("complete" if len(rows) == len(plan) else
                  f"partial: {len(rows)} of the {len(plan)} members planned (overlaps, sizes, seeds in that order)")
        return {"benchmark": "disorder_scaling_3d", "machine": machine_info(), "status": status,
                "contacts": {"k_n": K_N, "k_s": K_S, "G": 0.0, "G_t": 0.0}, "direction": [1.0, 0.0, 0.0],
                "branches": list(BRANCHES), "units": {"c": "GPa", "d": "kN"},
                "sizes": args.sizes, "seeds": args.seeds, "overlaps": args.overlaps, "members": rows,
                "statistics": [s for ov in args.overlaps for s in statistics(rows, ov, args.sizes)],
                "laws": [laws_group(rows, ov, args.sizes) for ov in args.overlaps],
                "wall_seconds": time.time() - started}

    for overlap, n, seed in plan:
        r = member(n, seed, overlap)
        rows.append(r)
        print(r["spec"], "error: " + r["error"] if "error" in r else
              f"c {[round(v, 3) for v in r['c']]} d {[round(v, 5) for v in r['d']]} {r['seconds']:.1f} s",
              flush=True)
        doc = record()
        atomic_write_text(Path(args.out), strict_json.dumps(doc, indent=1) + "\n")
    for g in doc["laws"]:
        v = g.get("verdict")
        if v:
            print(g["values"], "gradient constant:", v["gradient_constant"], v["quantities"], "speeds:", v["speeds"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
