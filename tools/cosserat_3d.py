"""Where the identified 3-D Cosserat continuum follows the acoustic branches of sphere assemblies (docs/dispersion.md).

    python tools/cosserat_3d.py [--out docs/bench/cosserat_3d.json]

The crystals ``sc:1:1:1``, ``bcc:1:1:1``, ``fcc:1:1:1`` (``d = 1 mm``) and the packings ``spheres:64:1``,
``spheres:64:2``, with ``K_n = 2 K_s = 17.5 kN/mm`` and the rolling and twisting stiffness ``G = G_t = 2 K_s R^2``
(``R`` the mean radius of the load-bearing spheres: twice the value below which the simple cubic lattice's
curvature stiffness B is indefinite).  Per assembly:

* the constants' diagnostics (residuals of the orders k^0..k^2, the smallest eigenvalue of B, the largest |F|);
* ``G*``: the smallest ``G = G_t`` at which the identified continuum is stable (bisection on ``[0, 4 K_s R^2]``, a
  cell with a floppy mode counting as unstable), in units of ``K_s R^2``, and what happens at ``G = G_t = 0``;
* along the default directions ``(1, 0, 0), (1, 1, 0), (1, 1, 1)`` with 32 wave vectors to the zone boundary
  (``wave_models_3d.study_3d``): the validity ranges at 1 % and 5 % (the shortest wavelength in mean diameters,
  ``wave_models.validity`` with three acoustic branches) of ``cauchy``, ``inertia_gradient_longwave`` and
  ``cosserat``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech (grainmech/__init__.py finds derive/, runtime/ beside it)

KN, KS = 17.5, 8.75
ASSEMBLIES = ("sc:1:1:1", "bcc:1:1:1", "fcc:1:1:1", "spheres:64:1", "spheres:64:2")
MODELS = ("cauchy", "inertia_gradient_longwave", "cosserat")
N_K = 32
TOLERANCES = (0.01, 0.05)
BISECTION_STEPS = 30


def constants(asm, G):
    """The identified constants at ``G = G_t`` (not refused: ``match_constants``), or the error's words."""
    from grainmech.runtime.mechanics import cosserat_3d as c3
    from grainmech.runtime.mechanics.dispersion import bloch_system

    try:
        return c3.match_constants(c3.condense(bloch_system(asm, k_n=KN, k_s=KS, G=G, G_t=G))), None
    except Exception as e:      # a floppy cell (FloppyModeError) or a refusal: recorded as unstable with its words
        return None, f"{type(e).__name__}: {e}"


def threshold(asm, scale):
    """The smallest stable ``G = G_t`` in ``[0, 4 scale]`` by bisection (None if even ``4 scale`` is unstable)."""
    def ok(G):
        c, _ = constants(asm, G)
        return c is not None and c.stable

    lo, hi = 0.0, 4.0 * scale
    if not ok(hi):
        return None
    if ok(lo):
        return 0.0
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def measure_one(spec: str) -> dict:
    import numpy as np

    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.mechanics.cosserat_3d import refusal
    from grainmech.runtime.mechanics.dispersion import bloch_system
    from grainmech.runtime.mechanics.wave_models_3d import study_3d

    asm = from_spec(spec)
    bs = bloch_system(asm, k_n=KN, k_s=KS, G=1.0)
    R = float(np.mean(bs.system.radii[bs.system.load_bearing]))
    scale = KS * R**2
    G = 2.0 * scale
    c, err = constants(asm, G)
    c0, err0 = constants(asm, 0.0)
    at_zero = err0 if c0 is None else (refusal(c0) or "stable")
    g_star = threshold(asm, scale)
    r = study_3d(asm, k_n=KN, k_s=KS, G=G, G_t=G, models=MODELS, n_k=N_K, tolerances=TOLERANCES)
    lines = []
    for e in r["directions"]:
        # per model the shortest wavelength (mean diameters) of each tolerance; None: refused (no validity)
        validity = {m: None if e["models"][m]["validity"] is None else
                    [v["wavelength_in_diameters"] for v in e["models"][m]["validity"]] for m in MODELS}
        lines.append({"direction": e["direction"], "validity_d": validity,
                      "stable": {m: e["models"][m]["stable"] for m in MODELS}})
    return {"assembly": spec, "n_spheres": int(bs.system.n_grains), "mean_radius_mm": R, "G_kN_mm": G,
            "K_s_R2_kN_mm": scale, "G_star_over_K_s_R2": None if g_star is None else g_star / scale,
            "at_G_zero": at_zero,
            "constants": None if c is None else {"residuals": c.residuals, "stable": c.stable,
                                                 "B_min_eigenvalue_kN": float(np.linalg.eigvalsh(c.B)[0]),
                                                 "F_max_GPa": float(np.abs(c.F).max()),
                                                 "kappa_eigenvalues_GPa": np.linalg.eigvalsh(c.kappa).tolist()},
            "refused": err, "lines": lines, "seconds": r["seconds"]}


def fmt(x):
    return "-" if x is None else f"{x:.3g} d"


def markdown(doc) -> str:
    head = ["| assembly, direction | G*/(K_s R^2) | residual k^1 / k^2 | " + " | ".join(
        f"{m} 1 % / 5 %" for m in MODELS) + " |", "|---|---|---|" + "---|" * len(MODELS)]
    rows = []
    for a in doc["assemblies"]:
        gs = "-" if a["G_star_over_K_s_R2"] is None else f"{a['G_star_over_K_s_R2']:.3f}"
        res = a["constants"]["residuals"] if a["constants"] else None
        rs = "-" if res is None else f"{res['k1']:.1e} / {res['k2']:.1e}"
        for ln in a["lines"]:
            d = ",".join(f"{x:g}" for x in ln["direction"])
            cells = []
            for m in MODELS:
                v = ln["validity_d"][m]
                cells.append("refused" if v is None else f"{fmt(v[0])} / {fmt(v[1])}")
            rows.append(f"| {a['assembly']}, [{d}] | {gs} | {rs} | " + " | ".join(cells) + " |")
    return "\n".join(head + rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="JSON file to write (default: print only)")
    args = ap.parse_args(argv)
    doc = {"assemblies": [measure_one(s) for s in ASSEMBLIES]}
    text = markdown(doc)
    print(text)
    for a in doc["assemblies"]:
        print(f"{a['assembly']}: G = G_t = 0: {a['at_G_zero']}")
    if args.out:
        from grainmech import strict_json
        from grainmech.atomic import atomic_write_text

        payload = {"benchmark": "cosserat_3d", "command": "python tools/cosserat_3d.py --out " + args.out,
                   "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                   "units": {"G": "kN mm", "B": "kN", "F": "GPa", "validity": "shortest wavelength in mean diameters"},
                   "k_n": KN, "k_s": KS, "G_rule": "G = G_t = 2 K_s R^2", "n_k": N_K, "tolerances": list(TOLERANCES),
                   "models": list(MODELS), **doc, "markdown": text}
        atomic_write_text(Path(args.out), strict_json.dumps(json.loads(json.dumps(payload)), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
