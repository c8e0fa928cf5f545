"""How far the fitted continua move with the BLAS kernels and threads (docs/dispersion.md, "Inertia gradients").

    python tools/fit_reproducibility.py [--models inertia_gradient,relaxed_micromorphic] [--out FILE]

For assemblies A and B (``d = 1 mm``, ``K_n = 2 K_s = 17.5 kN/mm``, ``G = 0``) ``wave_models.study`` fits each model
on ``TRAINING_DEG`` and judges it on ``DIRECTIONS_DEG``, once in a fresh process per OpenBLAS kernel family
(``OPENBLAS_CORETYPE`` = Haswell, SkylakeX, Sandybridge: the variable is read when OpenBLAS loads, so only a new
process changes it) and per thread count (``OPENBLAS_NUM_THREADS`` = 1, 2).  Recorded per run: the kernel OpenBLAS
reports (threadpoolctl), the fit record (status, evaluations, cost), the fitted constants and the 1 % / 5 %
wavelengths per judged direction; over the runs: the largest difference of each fitted tensor relative to its
largest entry, of the fitted branches on the judged lines relative to the frequency, and of the validity
wavelengths per direction.
"""

from __future__ import annotations

import argparse
import datetime
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech

CORETYPES = ("Haswell", "SkylakeX", "Sandybridge")
THREADS = (1, 2)
ASSEMBLIES = ("A", "B")
MODELS = ("inertia_gradient", "relaxed_micromorphic")
#: the fitted tensors of each model compared between runs
TENSORS = {"inertia_gradient": ("A", "L", "J"), "relaxed_micromorphic": ("C_e", "C_micro", "mu_c", "mu_e_Lc2", "J")}


def child(models) -> dict:
    """One run in this process: the kernel OpenBLAS reports, and per assembly and model the fit and validity."""
    import numpy as np
    from threadpoolctl import threadpool_info

    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.mechanics import wave_models as wm
    from grainmech.runtime.report.reproduce import K_N
    from grainmech.runtime.report.wave_validity import K_S

    import scipy.optimize  # noqa: F401  (loads scipy's BLAS too, so that threadpool_info lists it)

    blas = [{"api": i.get("internal_api"), "architecture": i.get("architecture"), "threads": i.get("num_threads")}
            for i in threadpool_info() if i.get("user_api") == "blas"]
    out = {"blas": blas, "assemblies": {}}
    for name in ASSEMBLIES:
        r = wm.study(paper_assembly(name), k_n=K_N, k_s=K_S, directions_deg=wm.DIRECTIONS_DEG, models=tuple(models))
        per = {}
        for m in models:
            ident = r["identified"][m]
            per[m] = {"fit": ident["fit"], "constants": {t: ident[t] for t in TENSORS[m]},
                      "omega": [e["models"][m]["omega"] for e in r["directions"]],
                      "wavelength_d": [[v["wavelength_in_diameters"] for v in e["models"][m]["validity"]]
                                       for e in r["directions"]]}
        out["assemblies"][name] = per
    return out


def spread(runs: list[dict], models) -> dict:
    """Over the runs, per assembly and model: the largest relative differences (module docstring)."""
    import numpy as np

    out = {}
    for name in ASSEMBLIES:
        out[name] = {}
        for m in models:
            per = [r["assemblies"][name][m] for r in runs]
            tensors = {}
            for t in TENSORS[m]:
                X = np.array([np.asarray(p["constants"][t], dtype=float) for p in per])
                tensors[t] = float(np.max(np.ptp(X, axis=0)) / np.max(np.abs(X)))
            W = np.array([np.asarray(p["omega"], dtype=float) for p in per])          # [runs, dirs, k, branches]
            with np.errstate(invalid="ignore", divide="ignore"):
                rel = np.ptp(W, axis=0) / np.min(W, axis=0)
            L = np.array([np.asarray(p["wavelength_d"], dtype=float) for p in per])   # [runs, dirs, tol]
            out[name][m] = {
                "tensor_spread_relative": tensors,
                "omega_spread_relative": float(np.nanmax(rel[:, 1:])),   # k = 0 excluded (omega = 0 there)
                "wavelength_1pct_per_direction_d": {"min": np.min(L[:, :, 0], axis=0).tolist(),
                                                   "max": np.max(L[:, :, 0], axis=0).tolist()},
                "wavelength_5pct_per_direction_d": {"min": np.min(L[:, :, 1], axis=0).tolist(),
                                                   "max": np.max(L[:, :, 1], axis=0).tolist()},
                "directions_whose_1pct_wavelength_moved": int(np.sum(np.ptp(L[:, :, 0], axis=0) > 0)),
                "directions_whose_5pct_wavelength_moved": int(np.sum(np.ptp(L[:, :, 1], axis=0) > 0)),
                "status": [p["fit"]["status"] for p in per], "evaluations": [p["fit"]["evaluations"] for p in per],
                "cost": [p["fit"]["cost"] for p in per],
                "max_relative_omega_error_training": [p["fit"]["max_relative_omega_error_training"] for p in per]}
    return out


def write(runs: list[dict], models, out, *, complete: bool) -> None:
    """The record of the runs so far (``complete`` False until every kernel and thread count ran)."""
    from grainmech import strict_json
    from grainmech.runtime.mechanics import wave_models as wm

    doc = {"what": "the fitted continua of A and B under three OpenBLAS kernel families and 1, 2 threads, each run a "
                   "fresh process; spreads over the runs",
           "complete": complete, "directions_deg": list(wm.DIRECTIONS_DEG), "models": list(models),
           "date": datetime.date.today().isoformat(), "spread": spread(runs, models),
           "runs": [{"coretype": r["coretype"], "threads": r["threads"], "blas": r["blas"],
                     "fits": {a: {m: r["assemblies"][a][m]["fit"] for m in models} for a in ASSEMBLIES},
                     "wavelength_d": {a: {m: r["assemblies"][a][m]["wavelength_d"] for m in models}
                                      for a in ASSEMBLIES}} for r in runs]}
    if out:
        from grainmech.atomic import atomic_write_text

        atomic_write_text(Path(out), strict_json.dumps(doc, indent=1) + "\n")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", default=",".join(MODELS), help="comma-separated fitted models")
    p.add_argument("--out", default=None, help="JSON file to write (rewritten after every run)")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    models = tuple(m for m in args.models.split(",") if m)
    unknown = [m for m in models if m not in MODELS]
    if unknown or not models:
        p.error(f"--models: expected some of {', '.join(MODELS)}, got {args.models!r}")
    from grainmech import strict_json

    if args.child:
        print(strict_json.dumps(child(models)))
        return 0
    runs = []
    # one thread under every kernel first, then two: a record cut short still compares the kernels
    for threads in THREADS:
        for core in CORETYPES:
            env = dict(os.environ, OPENBLAS_CORETYPE=core, OPENBLAS_NUM_THREADS=str(threads),
                       OMP_NUM_THREADS=str(threads))
            res = subprocess.run([sys.executable, __file__, "--child", "--models", ",".join(models)], env=env,
                                 capture_output=True, text=True, check=False)
            if res.returncode != 0:
                raise SystemExit(f"the run with OPENBLAS_CORETYPE={core}, {threads} threads failed:\n{res.stderr}")
            run = strict_json.loads(res.stdout.strip().splitlines()[-1], f"the run {core}, {threads} threads")
            run.update(coretype=core, threads=threads)
            runs.append(run)
            print(f"{core}, {threads} thread(s): " + ", ".join(
                f"{a} {m} status {run['assemblies'][a][m]['fit']['status']} "
                f"nfev {run['assemblies'][a][m]['fit']['evaluations']}" for a in ASSEMBLIES for m in models),
                flush=True)
            write(runs, models, args.out, complete=len(runs) == len(THREADS) * len(CORETYPES))
    print(strict_json.dumps(spread(runs, models), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
