"""Validity ranges of the 3-D continua on sphere crystals and a sphere packing (docs/dispersion.md, "3-D: sphere
assemblies").

    python tools/waves_3d.py [--out docs/bench/waves_3d.json] [--n-k 32]

Cases (``d = 1 mm`` crystals, conventional cubic cells; ``K_n = 17.5``, ``K_s = 8.75 kN/mm``): ``sc:1:1:1`` and
``fcc:1:1:1`` with ``G = G_t = 0``; ``bcc:1:1:1`` with ``G = 0.3``, ``G_t = 0.1 kN mm`` (with ``G = G_t = 0`` its two
sublattices roll as gears at no cost, a zero mode of ``K(0)`` besides the translations that the long waves
refuse); ``fcc:1:1:1`` with central springs (``K_s = 0``); and the packings ``spheres:64:0`` and
``spheres:256:0`` (64 and 256 jammed tridisperse spheres, mean relative overlap 1e-2; the larger one, 1536
DOFs, on the shift-invert path).  For each: ``wave_models_3d.study_3d`` along the 13
symmetry axes of the cube and three general directions (``wave_models_3d.DIRECTIONS_3D``), ``n_k`` wave
vectors up to the cell's first Brillouin zone, models ``cauchy`` and ``inertia_gradient_longwave``; per model
the 1 % and 5 % wavelengths (mean diameters) per direction and their smallest, median and largest, whether
the range reached the zone boundary, and the run time of the case.  Writes the JSON (``grainmech.strict_json``,
atomically) with the machine (``runtime/bench/harness.machine_info``) and prints the summary.
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech

K_N, K_S = 17.5, 8.75
#: (name, spec, k_s, G, G_t)
CASES = (("sc", "sc:1:1:1", K_S, 0.0, 0.0),
         ("bcc (G = 0.3, G_t = 0.1 kN mm)", "bcc:1:1:1", K_S, 0.3, 0.1),
         ("fcc", "fcc:1:1:1", K_S, 0.0, 0.0),
         ("fcc, K_s = 0", "fcc:1:1:1", 0.0, 0.0, 0.0),
         ("spheres:64:0", "spheres:64:0", K_S, 0.0, 0.0),
         ("spheres:256:0", "spheres:256:0", K_S, 0.0, 0.0))
MODELS = ("cauchy", "inertia_gradient_longwave")


def per_model(r: dict, model: str) -> dict:
    """The 1 % and 5 % wavelengths of one model over the directions of a study, and their spread."""
    import numpy as np

    out = {}
    for i, tol in enumerate((0.01, 0.05)):
        vals = [e["models"][model]["validity"][i] for e in r["directions"]]
        lam = [v["wavelength_in_diameters"] for v in vals]
        known = [x for x in lam if x is not None]
        out[f"{tol:g}"] = {"wavelength_d": lam, "whole_range": [v["whole_range"] for v in vals],
                           "min_d": min(known) if known else None, "median_d": float(np.median(known)) if known else None,
                           "max_d": max(known) if known else None}
    return out


def record(n_k: int = 32) -> dict:
    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.bench.harness import machine_info
    from grainmech.runtime.mechanics import wave_models_3d as w3

    cases = []
    for name, spec, ks, G, G_t in CASES:
        t0 = time.perf_counter()
        asm = from_spec(spec)
        r = w3.study_3d(asm, k_n=K_N, k_s=ks, G=G, G_t=G_t, directions=w3.DIRECTIONS_3D, n_k=n_k, models=MODELS)
        seconds = time.perf_counter() - t0
        cases.append({"case": name, "spec": spec, "assembly": r["assembly"], "k_s": ks, "G": G, "G_t": G_t,
                      "n_grains": int(asm.n_grains), "n_dofs": r["long_wave"]["diagnostics"]["n_dofs"],
                      "mean_diameter_mm": r["mean_diameter_mm"], "rho_bar_kg_m3": r["rho_bar"],
                      "directions": [e["direction"] for e in r["directions"]],
                      "zone_boundary_per_mm": [e["zone_boundary"] for e in r["directions"]],
                      "acoustic_min_overlap": [e["acoustic_min_overlap"] for e in r["directions"]],
                      "long_wave_c_GPa": r["long_wave"]["c"], "long_wave_d_kN": r["long_wave"]["d"],
                      "christoffel_of_C_M_GPa": r["long_wave"]["christoffel_of_C_M"],
                      "models": {m: per_model(r, m) for m in MODELS}, "seconds": seconds})
    return {"schema": "grainmech-bench/1", "benchmark": "waves_3d",
            "what": "validity ranges (1 %, 5 % relative frequency error on all three acoustic branches, followed by "
                    "their modes) of the Cauchy continuum and the long-wave inertia gradient on sphere assemblies, "
                    "along the 13 symmetry axes of the cube and 3 general directions, up to the cell's first "
                    "Brillouin zone",
            "k_n": K_N, "n_k": n_k, "rho_kg_m3": 2650.0, "date": datetime.date.today().isoformat(),
            "machine": machine_info(), "cases": cases}


def summary(doc: dict) -> list[str]:
    lines = [f"{'case':<32} {'model':<27} {'1 %: min / median / max (d)':<30} {'5 %: min / median / max (d)':<30} s"]
    for c in doc["cases"]:
        for m, v in c["models"].items():
            cells = []
            for tol in ("0.01", "0.05"):
                x = v[tol]
                cells.append("-" if x["min_d"] is None else f"{x['min_d']:.3g} / {x['median_d']:.3g} / {x['max_d']:.3g}")
            lines.append(f"{c['case']:<32} {m:<27} {cells[0]:<30} {cells[1]:<30} {c['seconds']:.1f}")
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="JSON file to write")
    p.add_argument("--n-k", dest="n_k", type=int, default=32, help="wave vectors per direction (default 32)")
    args = p.parse_args(argv)
    from grainmech.runtime.report.wave_validity import one_blas_thread

    with one_blas_thread():
        doc = record(args.n_k)
    if args.out:
        from grainmech import strict_json
        from grainmech.atomic import atomic_write_text

        atomic_write_text(Path(args.out), strict_json.dumps(doc, indent=1) + "\n")
    print("\n".join(summary(doc)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
