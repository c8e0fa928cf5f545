"""The lowest optical branch of the determined model ``inertia_gradient_optical`` against the Bloch spectrum.

    python tools/optical_hfh.py [--out docs/bench/optical_hfh.json]

The cases of ``tools/optical_validity.py`` (the hexagonal 2-grain cell with central springs, with and without
``G``; assemblies A, B, C at ``G = 0`` and ``G = 2 K_s R^2``; ``K_n = 2 K_s = 17.5 kN/mm``, ``d = 1 mm``), judged
the same way: ``wave_models.study`` along ``wave_models.DIRECTIONS_DEG`` (every 15 deg, 32 wave vectors to the
cell's first Brillouin zone boundary, every branch), the discrete lowest optical branch followed from its
``k = 0`` mode, the model's optical branch (``runtime/mechanics/optical_hfh.py``: the exact cut-off and curvature,
the negative part of the curvature as an inertia gradient) and its 1 % / 5 % wavelengths.  Nothing is fitted,
so every direction is a judged one.  Recorded per case: the cut-off, the eigenvalues of ``T / omega_0^2`` (mm^2),
per direction the two wavelengths, their range over the directions, and issue #25's goal (within 5 % from
``k = 0`` down to a wavelength of 6 d) per case: met when the 5 % wavelength is at most 6 d in every direction.
In 3-D (``CASES_3D``: the cubic crystals of ``tools/waves_3d.py`` and a 64-sphere packing, ``d = 1 mm``) the same
through ``wave_models_3d.study_3d`` along ``wave_models_3d.DIRECTIONS_3D`` (the 13 symmetry axes of the cube and
three general directions); their cut-offs are degenerate (the ``g`` branches of ``optical_hfh``).
Writes the JSON through ``grainmech.atomic`` and prints the markdown table.
"""

from __future__ import annotations

import argparse
import datetime
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech
sys.path.insert(0, str(ROOT / "tools"))

#: issue #25's goal for the lowest optical branch: within 5 % down to this wavelength (mean diameters)
GOAL_WAVELENGTH_D = 6.0
GOAL_TOL = 0.05
#: (name, spec, k_s, G, G_t) of the 3-D cases
CASES_3D = (("sc", "sc:1:1:1", 8.75, 0.0, 0.0),
            ("bcc (G = 0.3, G_t = 0.1 kN mm)", "bcc:1:1:1", 8.75, 0.3, 0.1),
            ("fcc", "fcc:1:1:1", 8.75, 0.0, 0.0),
            ("fcc (G = G_t = 0.3 kN mm)", "fcc:1:1:1", 8.75, 0.3, 0.3),
            ("spheres:64:0", "spheres:64:0", 8.75, 0.0, 0.0))


def case_record(name, asm, ks, G, G_t=None) -> dict:
    import numpy as np
    from optical_validity import KN

    from grainmech.runtime.mechanics import wave_models as wm
    from grainmech.runtime.mechanics import wave_models_3d as w3

    try:
        if asm.dim == 3:
            r = w3.study_3d(asm, k_n=KN, k_s=ks, G=G, G_t=G_t, directions=w3.DIRECTIONS_3D, n_branches=10 ** 6,
                            models=("inertia_gradient_optical",), method="dense")
        else:
            r = wm.study(asm, k_n=KN, k_s=ks, G=G, directions_deg=wm.DIRECTIONS_DEG, n_branches=10 ** 6,
                         models=("inertia_gradient_optical",), method="dense")
    except ValueError as e:
        return {"case": name, "refused": str(e)}
    ident = r["identified"]["inertia_gradient_optical"]
    if "refused" in ident:
        return {"case": name, "refused": ident["refused"]}
    opt = ident["optical"]
    w0 = opt["omega0_rad_s"]
    lines = []
    for e in r["directions"]:
        entry = e["optical"]["models"]["inertia_gradient_optical"]
        lines.append({"direction": e.get("angle_deg", e.get("direction")), "discrete_min_overlap": e["optical"]["discrete"]["min_overlap"],
                      "cutoff_relative_error": entry["cutoff_relative_error"],
                      "validity": [{k: v[k] for k in ("tol", "wavelength_in_diameters", "whole_range")}
                                   for v in entry["validity"]]})
    per_tol = {}
    for i, tol in enumerate((0.01, 0.05)):
        wl = [ln["validity"][i]["wavelength_in_diameters"] for ln in lines]
        per_tol[str(tol)] = {"min": min(x for x in wl if x is not None) if any(x is not None for x in wl) else None,
                             "max": None if any(x is None for x in wl) else max(wl)}
    worst = per_tol[str(GOAL_TOL)]["max"]
    return {"case": name, "cutoff_rad_s": w0, "multiplicity": opt["multiplicity"], "W_over_omega0_sq_eigenvalues_mm2":
            (np.linalg.eigvalsh(np.array(opt["W_rad2_s2_mm2"])) / w0 ** 2).tolist(),
            "lines": lines, "wavelength_range_d": per_tol,
            "goal_6d_at_5pct": {"worst_direction_wavelength_d": worst,
                                "met": worst is not None and worst <= GOAL_WAVELENGTH_D}}


def markdown(cases) -> str:
    import numpy as np

    rows = ["| case | cut-off (1e6 rad/s), multiplicity | eig W / omega_0^2 (mm^2) | 1 % wavelength (d) | 5 % wavelength (d) "
            "| 5 % to 6 d in every direction |", "|---|---|---|---|---|---|"]
    for c in cases:
        if "refused" in c:
            rows.append(f"| {c['case']} | - | - | - | - | refused: {c['refused']} |")
            continue
        ev = ", ".join(f"{x:.4g}" for x in np.unique(np.round(c["W_over_omega0_sq_eigenvalues_mm2"], 4)))
        rng = [c["wavelength_range_d"][t] for t in ("0.01", "0.05")]
        cell = [f"{r['min']:.3g}-{r['max']:.3g}" if r["max"] is not None else "not reached in some direction"
                for r in rng]
        goal = c["goal_6d_at_5pct"]
        rows.append(f"| {c['case']} | {c['cutoff_rad_s'] / 1e6:.4g}, {c['multiplicity']} | {ev} | {cell[0]} | {cell[1]} | "
                    f"{'met' if goal['met'] else 'not met'} (worst {goal['worst_direction_wavelength_d']:.3g} d) |")
    return "\n".join(rows)


def main(argv=None) -> int:
    import optical_validity as ov

    from grainmech import strict_json
    from grainmech.atomic import atomic_write_text
    from grainmech.runtime.bench.harness import machine_info

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "optical_hfh.json"))
    args = ap.parse_args(argv)
    from grainmech.runtime.assembly.spec import from_spec

    cases = [case_record(*c) for c in ov.cases()]
    cases += [case_record(name, from_spec(spec), ks, G, G_t) for name, spec, ks, G, G_t in CASES_3D]
    rec = {"benchmark": "optical_hfh", "command": "python tools/optical_hfh.py --out docs/bench/optical_hfh.json",
           "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "machine": machine_info(), "k_n": ov.KN, "goal": {"tol": GOAL_TOL, "wavelength_d": GOAL_WAVELENGTH_D},
           "cases": cases, "markdown": markdown(cases).splitlines()}
    atomic_write_text(Path(args.out), strict_json.dumps(rec, indent=1) + "\n")
    print(markdown(cases))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
