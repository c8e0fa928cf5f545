"""Validity ranges of every continuum in every direction, branches followed by their modes (docs/dispersion.md).

    python tools/wave_validity.py [--out docs/bench/wave_validity.json]

For the hexagonal lattice with central springs (``K_s = 0``, the 2-grain cell of assembly A) and assemblies
A, B, C of Section 4 (``d = 1 mm``, ``K_n = 2 K_s = 17.5 kN/mm``, ``G = 0``): ``wave_models.study`` along the
judged directions ``wave_models.DIRECTIONS_DEG`` (every 15 deg; the inertia-gradient model is fitted on the
training directions ``TRAINING_DEG``, 7.5 deg away from each), up to the cell's first Brillouin zone, with the
models cauchy, gradient (long-wave A), micromorphic (paper protocol), inertia_gradient_longwave
(``l^2 = -d/c``), inertia_gradient, relaxed_micromorphic
(fitted on the same training directions) and cosserat.  Per
assembly and model: the 1 % and 5 % wavelengths (mean diameters) per direction, whether the range reached the
zone boundary, ``stable``, and for the fitted model its fit record.  The lattices (``LATTICES``), whose 2-grain
cell folds the branches of the 1-grain lattice, are judged once more up to ``k = pi/d`` (wavelength 2 d), the
acoustic branches followed by their modes through the cell's zone boundary.  Writes the JSON (through
``grainmech.atomic``) and prints the summary.  The cases, the rows per model and the summary are the
report's (``grainmech.runtime.report.wave_validity``: ``grainmech reproduce`` shows the same table).
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech

MODELS = ("cauchy", "gradient", "micromorphic", "inertia_gradient_longwave", "inertia_gradient", "relaxed_micromorphic",
          "cosserat")


def cases():
    from grainmech.runtime.report.wave_validity import cases as report_cases

    return report_cases()


#: the lattices whose 2-grain cell folds the branches of a 1-grain lattice: judged a second time up to k = pi/d
#: (wavelength 2 d), the acoustic branches followed by their modes through the cell's zone boundary
LATTICES = ("hexagonal, K_s = 0", "A")


def record() -> dict:
    import math

    from grainmech.runtime.mechanics import wave_models as wm
    from grainmech.runtime.report.reproduce import K_N
    from grainmech.runtime.report.wave_validity import per_model

    out = []
    for name, asm, ks in cases() + [(f"{n}, through the fold", a, k) for n, a, k in cases() if n in LATTICES]:
        k_max = math.pi if "fold" in name else None
        models = ("cauchy", "inertia_gradient_longwave", "inertia_gradient") if "fold" in name else MODELS
        r = wm.study(asm, k_n=K_N, k_s=ks, directions_deg=wm.DIRECTIONS_DEG, models=models, k_max=k_max)
        fit = r.get("identified", {}).get("inertia_gradient", {}).get("fit")
        relaxed = r.get("identified", {}).get("relaxed_micromorphic")
        extra = {} if relaxed is None else {"relaxed_micromorphic_fit": relaxed["fit"],
                                            "relaxed_micromorphic_cutoffs_rad_s": relaxed["cutoffs"]}
        out.append({"assembly": name, "k_s": ks, "models": per_model(r, models), "inertia_gradient_fit": fit, **extra,
                    "training_directions_deg": r["training_directions_deg"], "k_max_per_mm": k_max})
    return {"what": "validity ranges (1 %, 5 %) of the continua along every 15 deg, acoustic branches followed by "
                    "their modes; the inertia-gradient and relaxed micromorphic models judged only on directions they were "
                    "not fitted on",
            "k_n": K_N, "G": 0.0, "diameter_mm": 1.0, "date": datetime.date.today().isoformat(),
            "cases": out}


def summary(doc: dict) -> list[str]:
    from grainmech.runtime.report.wave_validity import summary_lines

    return summary_lines(doc)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="JSON file to write")
    args = p.parse_args(argv)
    from grainmech.runtime.report.wave_validity import one_blas_thread

    with one_blas_thread():
        doc = record()
    if args.out:
        from grainmech.atomic import atomic_write_text

        atomic_write_text(Path(args.out), json.dumps(doc, indent=1, allow_nan=False) + "\n")
    print("\n".join(summary(doc)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
