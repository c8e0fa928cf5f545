"""Where the converged inertia-gradient fit misses the training branches of B and C (docs/dispersion.md).

    python tools/fit_residuals.py [--out docs/bench/fit_residuals.json]

For assemblies A, B, C (``d = 1 mm``, ``K_n = 2 K_s = 17.5 kN/mm``, ``G = 0``) the fit of ``wave_models.fit_model`` on
its training lines ``TRAINING_DEG``, and per training line and acoustic branch the largest relative frequency error,
the wavelength (mean diameters) of the first training point beyond 1 %, and the wavelength of the cell's zone
boundary; beside them the discrete spectrum at ``k = 0``: the lowest optical frequency against the top of the
acoustic band on the training lines (a local two-field continuum has no branch there to follow).
"""

from __future__ import annotations

import argparse
import datetime
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech

ASSEMBLIES = ("A", "B", "C")


def record() -> dict:
    import numpy as np

    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.mechanics import inertia_gradient as ig
    from grainmech.runtime.mechanics import wave_models as wm
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system, direction, dispersion
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.report.reproduce import K_N, K_S

    out = []
    for name in ASSEMBLIES:
        asm = paper_assembly(name)
        consts = dict(k_n=K_N, k_s=K_S, k_ns=0.0, G=0.0)
        bs = bloch_system(asm, **consts, rho=2650.0)
        d_mean = float(2 * np.mean(bs.system.radii[bs.system.load_bearing]))
        C_M = identify(asm, bc="periodic", tensors=("C_M",), **consts).C_M
        lw = long_wave(None, bloch=bs, **consts)
        b_rec = reciprocal(bs.cell)
        zone = lambda a: zone_boundary(b_rec, (np.cos(np.deg2rad(a)), np.sin(np.deg2rad(a))))  # noqa: E731
        model = wm.fit_model(bs, C_M, lw, zones_of=zone, k_max=None, n_k=32, method="auto", k_n=K_N, k_s=K_S,
                             diameter=d_mean)
        lines, top = [], 0.0
        for ang in wm.TRAINING_DEG:
            kv = direction(ang, zone(ang), 32)
            kmag = np.hypot(kv[:, 0], kv[:, 1])
            _, acoustic, _ = wm.followed_line(bs, kv, kmag, n_branches=2, method="auto", k_n=K_N, k_s=K_S)
            keep = (kmag > 0) & (2 * np.pi / np.where(kmag > 0, kmag * d_mean, 1.0) >= wm.FIT_MIN_WAVELENGTH)
            err = np.abs(model.omega(kv[keep]) / acoustic[keep] - 1.0)           # [points, 2]
            wl = 2 * np.pi / (kmag[keep] * d_mean)
            top = max(top, float(np.max(acoustic[keep])))
            first = [float(wl[np.argmax(err[:, b] > 0.01)]) if np.any(err[:, b] > 0.01) else None for b in (0, 1)]
            lines.append({"angle_deg": ang, "zone_boundary_d": float(2 * np.pi / (zone(ang) * d_mean)),
                          "max_relative_error": np.max(err, axis=0).tolist(),
                          "first_wavelength_beyond_1pct_d": first})
        spectrum = dispersion(None, np.zeros((1, 2)), bloch=bs, n_branches=min(8, bs.n_dofs), k_n=K_N, k_s=K_S).omega[0]
        optical = spectrum[bs.n_acoustic:]
        out.append({"assembly": name, "fit": model.fit, "training_lines": lines,
                    "acoustic_top_rad_s": top, "k0_optical_rad_s": optical.tolist(),
                    "optical_below_acoustic_top": int(np.sum(optical < top)),
                    "rho_bar": bs.mean_density / KG_PER_M3, "determined_d_directions": ig.N_D_DIRECTIONS})
    return {"what": "the converged inertia-gradient fit's error per training line and branch; the k = 0 optical "
                    "frequencies against the top of the training acoustic band",
            "k_n": K_N, "k_s": K_S, "diameter_mm": 1.0, "date": datetime.date.today().isoformat(), "cases": out}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="JSON file to write")
    args = p.parse_args(argv)
    from grainmech import strict_json
    from grainmech.runtime.report.wave_validity import one_blas_thread

    with one_blas_thread():
        doc = record()
    text = strict_json.dumps(doc, indent=1) + "\n"
    if args.out:
        from grainmech.atomic import atomic_write_text

        atomic_write_text(Path(args.out), text)
    for c in doc["cases"]:
        print(c["assembly"], "status", c["fit"]["status"], "optical below the acoustic top:",
              c["optical_below_acoustic_top"])
        for line in c["training_lines"]:
            print(f"  {line['angle_deg']:6.1f} deg  max error {line['max_relative_error']}  first beyond 1 %: "
                  f"{line['first_wavelength_beyond_1pct_d']}  zone {line['zone_boundary_d']:.3g} d")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
