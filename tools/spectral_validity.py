"""The continua of disordered packings judged against their plane-wave spectral functions, recorded.

    python tools/spectral_validity.py --out docs/bench/spectral_validity.json [--packings 1152:1 1152:2 ...]

Per packing ``tridisperse:N:SEED`` (mean overlap 1e-2, ``K_n = 2 K_s = 17.5 kN/mm``, ``G = 0``):
:func:`grainmech.runtime.mechanics.spectral_validity.study_spectral` along x1 and x2 down to a wavelength of
4 mean diameters: the spectral peaks of both polarisations, the Cauchy and the long-wave inertia-gradient
branches, their 1 % and 5 % wavelengths and the Ioffe-Regel wave number; then per model the range over the
packings and directions, and the ratio of Cauchy's wavelength to the inertia gradient's.  Written atomically,
strict JSON (docs/dispersion.md, "Packings: the continua against the spectral peaks").
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech

PACKINGS = ("1152:1", "1152:2", "1152:3", "4608:1", "10000:1")
K_N, K_S = 17.5, 8.75


def record(packings) -> dict:
    from grainmech.runtime.assembly.spec import from_spec
    from grainmech.runtime.mechanics.spectral_validity import study_spectral

    cases = []
    for p in packings:
        t0 = time.perf_counter()
        r = study_spectral(from_spec(f"tridisperse:{p}"), k_n=K_N, k_s=K_S)
        r["seconds"] = time.perf_counter() - t0
        cases.append(r)
        print(f"{r['assembly']}: {r['seconds']:.0f} s", flush=True)
    return {"what": "continua against the spectral peaks of tridisperse packings along x1 and x2 (wavelengths of "
                    "at least 4 mean diameters); validity at 1 % and 5 %", "k_n": K_N, "k_s": K_S, "G": 0.0,
            "date": datetime.date.today().isoformat(), "cases": cases, "summary": summary(cases)}


def summary(cases) -> dict:
    """Per model and tolerance the range of the wavelengths (mean diameters) over packings and directions,
    with the number of (packing, direction) pairs that miss even the first wave vector; the ratio
    Cauchy / inertia gradient where both have one."""
    out = {}
    models = cases[0]["directions"][0]["models"].keys()
    tols = cases[0]["tolerances"]
    for m in models:
        out[m] = {}
        for i, t in enumerate(tols):
            vals = [d["models"][m]["validity"][i]["wavelength_in_diameters"] for c in cases for d in c["directions"]]
            got = [v for v in vals if v is not None]
            out[m][f"{t:g}"] = {"range_d": [min(got), max(got)] if got else None, "missed": len(vals) - len(got)}
    ratios = {}
    for i, t in enumerate(tols):
        r = [d["models"]["cauchy"]["validity"][i]["wavelength_in_diameters"]
             / d["models"]["inertia_gradient_longwave"]["validity"][i]["wavelength_in_diameters"]
             for c in cases for d in c["directions"]
             if d["models"]["cauchy"]["validity"][i]["wavelength_in_diameters"] is not None
             and d["models"]["inertia_gradient_longwave"]["validity"][i]["wavelength_in_diameters"] is not None]
        ratios[f"{t:g}"] = [min(r), max(r)] if r else None
    out["cauchy_over_inertia_gradient"] = ratios
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="JSON file to write")
    p.add_argument("--packings", nargs="+", default=list(PACKINGS), help="N:SEED of each tridisperse packing")
    args = p.parse_args(argv)
    doc = record(args.packings)
    if args.out:
        from grainmech.atomic import atomic_write_text

        atomic_write_text(Path(args.out), json.dumps(doc, indent=1, allow_nan=False) + "\n")
    print(json.dumps(doc["summary"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
