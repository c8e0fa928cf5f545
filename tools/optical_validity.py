"""The lowest optical branch of every continuum and the band gaps, against the Bloch spectrum (docs/dispersion.md).

    python tools/optical_validity.py [--out docs/bench/optical_validity.json]

Cases: the hexagonal lattice (``hexagonal(1, 2)``, the 2-grain cell of assembly A) with central springs
(``K_s = 0``, rotations dropped) and with ``K_s = 0``, ``G > 0`` (rotations kept, the uniform one free), and
assemblies A (the hexagonal lattice with ``K_s > 0``), B and C of Section 4, ``K_n = 2 K_s = 17.5 kN/mm`` (the
paper's only ratio), each at the paper's ``G = 0`` and at ``G = 2 K_s R^2 = 4.375 kN mm`` (the rolling stiffness
of docs/bench/cosserat.json, where the Cosserat energy is positive definite); ``d = 1 mm``.

Per case ``wave_models.study`` along ``wave_models.DIRECTIONS_DEG`` (every 15 deg, 32 wave vectors from 0 to the
cell's first Brillouin zone boundary, every branch of the cell) with the models cauchy, gradient (long-wave A),
micromorphic (paper protocol), relaxed_micromorphic (fitted on ``TRAINING_DEG``, judged on the others) and
cosserat (refused at ``G = 0``) and inertia_gradient_optical (the exact cut-off and curvature,
``optical_hfh.py``); the other inertia-gradient models have no optical branch (and its fit is not needed
for one).  Recorded: each direction's discrete lowest optical branch (followed from its k = 0 mode,
``optical.py``) and each model's optical entry (cut-off, its error, the 1 % / 5 % wavelengths or why null);
the complete and directional band gaps of the discrete spectrum and of every model (``band_gaps.py``, edges with
their sampling uncertainty), and the comparison (matched, missed, spurious); the discrete gaps once more on a
finer sampling (``FINE_DIRECTIONS`` x ``FINE_N_K``), which says whether a narrow gap is a sampling artefact.  Writes the JSON through
``grainmech.atomic`` with the machine (``bench.harness.machine_info``) and prints the markdown tables.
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

KN, KS, R = 17.5, 8.75, 0.5
G_LIFTED = 2 * KS * R**2
MODELS = ("cauchy", "gradient", "micromorphic", "relaxed_micromorphic", "cosserat", "inertia_gradient_optical")
TOLERANCES = (0.01, 0.05)
#: "A, B, C have no gap in their lowest 12 branches at G = 0": the record says which gaps lie there
LOWEST = 12


def cases():
    from grainmech.runtime.assembly import hexagonal, paper_assembly

    hexa = hexagonal(1, 2)
    out = [("hexagonal, K_s = 0", hexa, 0.0, 0.0), ("hexagonal, K_s = 0, G > 0", hexa, 0.0, G_LIFTED)]
    for name in ("A", "B", "C"):
        asm = paper_assembly(name)
        out += [(name, asm, KS, 0.0), (f"{name}, G > 0", asm, KS, G_LIFTED)]
    return out


def _array(rows):
    import numpy as np

    return np.array([[np.nan if x is None else x for x in row] for row in rows], dtype=float)


def _sorted_bands(w):
    import numpy as np

    # a continuum's omega is ascending with NaN (omega^2 < 0) first; NaN sorted last keeps the finite ones ascending
    # and leaves "no branch" where no wave propagates
    return np.sort(w, axis=-1)


def gaps_record(r: dict, models) -> dict:
    import numpy as np

    from grainmech.runtime.mechanics import band_gaps as bg

    disc = np.stack([_array(e["omega"]) for e in r["directions"]])
    dgaps = bg.gaps(disc)
    out = {"n_branches": int(disc.shape[2]), "top_rad_s": bg.top(disc),
           "complete": [g.to_dict() for g in dgaps],
           "in_lowest_branches": {"n": LOWEST, "gaps": [g.to_dict() for g in dgaps if g.below + 1 < LOWEST]},
           "directional": {str(e["angle_deg"]): [g.to_dict() for g in gl]
                           for e, gl in zip(r["directions"], bg.directional_gaps(disc))},
           "models": {}}
    for m in models:
        first = r["directions"][0]["models"][m]
        if first.get("omega") is None:
            out["models"][m] = {"gaps": None, "null": first.get("refused", "no branches")}
            continue
        w = _sorted_bands(np.stack([_array(e["models"][m]["omega"]) for e in r["directions"]]))
        mgaps = bg.gaps(w)
        ceiling = min(bg.top(disc), bg.top(w))
        out["models"][m] = {"n_branches": int(w.shape[2]), "top_rad_s": bg.top(w),
                            "complete": [g.to_dict() for g in mgaps],
                            "comparison": bg.compare(dgaps, mgaps, ceiling)}
    return out


def optical_record(r: dict, models) -> dict:
    from grainmech.runtime.mechanics import optical

    lines = []
    for e in r["directions"]:
        d = {k: v for k, v in e["optical"]["discrete"].items() if k != "omega"}
        per = {m: {k: v for k, v in e["optical"]["models"][m].items() if k != "omega"} for m in models}
        per["inertia_gradient"] = {"validity": None, "null": optical.NO_OPTICAL_REASON}
        lines.append({"angle_deg": e["angle_deg"], "discrete": d, "models": per})
    return {"lines": lines}


#: why a case has no continua: its cell's uniform rotation is free
FREE_ROTATION_REASON = ("no contact has K_s > 0 while the rotations carry stiffness (G > 0): the uniform rotation is "
                        "a third zero mode, which the long-wave expansion (and with it every identified continuum) "
                        "refuses; only the discrete spectrum is recorded")


def discrete_only(bs, ks, G) -> dict:
    """The discrete part of ``wave_models.study``'s result (branches, lowest optical branch) on the judged lines."""
    import numpy as np

    from grainmech.runtime.mechanics import optical
    from grainmech.runtime.mechanics import wave_models as wm
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary
    from grainmech.runtime.mechanics.dispersion import direction, dispersion

    b = reciprocal(bs.cell)
    lines = []
    for ang in wm.DIRECTIONS_DEG:
        t = np.deg2rad(ang)
        kv = direction(ang, zone_boundary(b, (np.cos(t), np.sin(t))), 32)
        kmag = np.hypot(kv[:, 0], kv[:, 1])
        disc = dispersion(None, kv, bloch=bs, n_branches=bs.n_dofs, k_n=KN, k_s=ks, G=G, return_modes=True,
                          method="dense")
        lines.append({"angle_deg": float(ang), "omega": disc.omega.tolist(), "models": {},
                      "shares": wm.shares_entry(disc.shares)["shares"],
                      "optical": {"discrete": optical.discrete_entry(optical.discrete_optical(disc, bs.mass, kmag)),
                                  "models": {}}})
    return {"mean_diameter_mm": float(2 * np.mean(bs.system.radii[bs.system.load_bearing])), "directions": lines}


#: the finer sampling of the discrete spectrum that checks its gaps: every 3.75 deg over [0, 180) (omega(-k) =
#: omega(k)), 64 wave vectors to the zone boundary
FINE_DIRECTIONS, FINE_N_K = 48, 64


def fine_gaps(bs, ks, G) -> dict:
    """The discrete spectrum's complete gaps on the finer sampling (every branch, dense)."""
    import numpy as np

    from grainmech.runtime.mechanics import band_gaps as bg
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary
    from grainmech.runtime.mechanics.dispersion import direction, dispersion

    b = reciprocal(bs.cell)
    w = []
    for ang in 180.0 * np.arange(FINE_DIRECTIONS) / FINE_DIRECTIONS:
        t = np.deg2rad(ang)
        kv = direction(ang, zone_boundary(b, (np.cos(t), np.sin(t))), FINE_N_K)
        w.append(dispersion(None, kv, bloch=bs, n_branches=bs.n_dofs, k_n=KN, k_s=ks, G=G, return_modes=False,
                            method="dense").omega)
    return {"directions": FINE_DIRECTIONS, "n_k": FINE_N_K, "complete": [g.to_dict() for g in bg.gaps(np.stack(w))]}


def k0_character(bs, r: dict, ks: float, G: float) -> dict:
    """What the lowest optical mode at k = 0 is: its rotational share of the kinetic energy (the study's shares at
    k = 0) and its overlap (0..1) with the uniform micro-distortions ``u_g = P (x_g - x_bar)`` (the fields of the
    micromorphic continua, ``relaxed_micromorphic.discrete_cutoffs``), beside the k = 0 spectrum."""
    from grainmech.runtime.mechanics import relaxed_micromorphic as rm

    e = r["directions"][0]
    members = e["optical"]["discrete"].get("members_at_k0") or []
    cut = rm.discrete_cutoffs(bs, k_n=KN, k_s=ks, G=G, method="dense")
    return {"members": members, "rotational_share": [e["shares"][0][i][2] for i in members],
            "micro_distortion_overlap": [float(cut["spectrum_weights"][i]) for i in members],
            "k0_spectrum_rad_s": [float(x) for x in cut["spectrum"]],
            "k0_micro_distortion_overlaps": [float(x) for x in cut["spectrum_weights"]]}


def record() -> dict:
    from grainmech.runtime.bench.harness import machine_info
    from grainmech.runtime.mechanics import wave_models as wm
    from grainmech.runtime.mechanics.dispersion import bloch_system

    out = []
    for name, asm, ks, G in cases():
        t0 = time.perf_counter()
        bs = bloch_system(asm, k_n=KN, k_s=ks, G=G)
        nd = bs.n_dofs
        if bs.n_acoustic == 2:
            models = MODELS
            r = wm.study(asm, k_n=KN, k_s=ks, G=G, directions_deg=wm.DIRECTIONS_DEG, n_branches=nd, models=MODELS,
                         tolerances=TOLERANCES)
        else:
            models = ()
            r = discrete_only(bs, ks, G)
        relaxed = r.get("identified", {}).get("relaxed_micromorphic", {})
        out.append({"assembly": name, "k_s": ks, "G": G, "n_dofs": nd, "k0_lowest_optical": k0_character(bs, r, ks, G),
                    **({} if models else {"models_null": FREE_ROTATION_REASON}),
                    "mean_diameter_mm": r["mean_diameter_mm"], "optical": optical_record(r, models),
                    "gaps": gaps_record(r, models), "gaps_fine_sampling": fine_gaps(bs, ks, G),
                    "relaxed_micromorphic_cutoffs_rad_s": relaxed.get("cutoffs"),
                    "cosserat": r.get("identified", {}).get("cosserat", {}).get("refused", "identified"),
                    "seconds": time.perf_counter() - t0})
        print(f"{name}: {out[-1]['seconds']:.0f} s", file=sys.stderr)
    return {"benchmark": "optical_validity",
            "what": "the lowest optical branch of the assembly (followed from its k = 0 mode) against each continuum's, "
                    "validity 1 % / 5 %; complete and directional band gaps of the Bloch spectrum and of each "
                    "continuum, sampled on the judged directions up to the zone boundary",
            "command": "python tools/optical_validity.py --out docs/bench/optical_validity.json",
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "machine": machine_info(), "units": {"omega": "rad/s", "G": "kN mm", "k_s": "kN/mm"},
            "k_n": KN, "diameter_mm": 1.0, "n_k": 32, "directions_deg": list(wm.DIRECTIONS_DEG),
            "training_directions_deg": list(wm.TRAINING_DEG), "tolerances": list(TOLERANCES), "cases": out}


def _range(values) -> str:
    vals = [v for v in values if v is not None]
    if not vals:
        return "-"
    lo, hi = min(vals), max(vals)
    return f"{lo:.3g} d" if abs(hi - lo) < 1e-9 * hi else f"{lo:.3g}-{hi:.3g} d"


def optical_rows(doc: dict) -> list[str]:
    rows = ["| case | discrete lowest optical cut-off (1e6 rad/s) | micromorphic: cut-off error; 1 % / 5 % | "
            "relaxed micromorphic | Cosserat | inertia_gradient_optical |", "|---|---|---|---|---|---|"]
    for c in doc["cases"]:
        lines = c["optical"]["lines"]
        cut = lines[0]["discrete"].get("cutoff_rad_s")
        cells = []
        for m in ("micromorphic", "relaxed_micromorphic", "cosserat", "inertia_gradient_optical"):
            if m not in lines[0]["models"]:
                cells.append("- (no continuum: free uniform rotation)")
                continue
            judged = [ln["models"][m] for ln in lines if "discrete_cutoff_rad_s" in ln["models"][m]]
            if not judged:
                why = lines[0]["models"][m].get("null", "")
                cells.append("refused" if "refused" in why else "-")
                continue
            errs = [j.get("cutoff_relative_error") for j in judged if j.get("cutoff_relative_error") is not None]
            if not errs:
                cells.append("indefinite (omega^2 < 0 at k = 0)")
                continue
            v1 = [j["validity"][0]["wavelength_in_diameters"] for j in judged if j.get("validity")]
            v5 = [j["validity"][1]["wavelength_in_diameters"] for j in judged if j.get("validity")]
            cells.append(f"{100 * min(errs):.3g} %; {_range(v1)} / {_range(v5)}")
        rows.append(f"| {c['assembly']} | {cut / 1e6:.4g} | " + " | ".join(cells) + " |")
    return rows


def _gap_text(g) -> str:
    return (f"{g['lower_rad_s'] / 1e6:.4g}-{g['upper_rad_s'] / 1e6:.4g} ({100 * g['relative_width']:.2g} %"
            f"{'' if g['resolved'] else ', unresolved'})")


def gap_rows(doc: dict) -> list[str]:
    rows = ["| case | bands | complete gaps (1e6 rad/s, relative width) | finer sampling | in the lowest 12 | models: "
            "matched / missed / spurious |", "|---|---|---|---|---|---|"]
    for c in doc["cases"]:
        g = c["gaps"]
        comp = "; ".join(_gap_text(x) for x in g["complete"]) or "none"
        fine = "; ".join(_gap_text(x) for x in c["gaps_fine_sampling"]["complete"]) or "none"
        low = "; ".join(_gap_text(x) for x in g["in_lowest_branches"]["gaps"]) or "none"
        mods = []
        for m, v in g["models"].items():
            if v.get("comparison") is None:
                continue
            cm = v["comparison"]
            mods.append(f"{m} {len(cm['matched'])}/{len(cm['missed'])}/{len(cm['spurious'])}")
        rows.append(f"| {c['assembly']} | {g['n_branches']} | {comp} | {fine} | {low} | {', '.join(mods)} |")
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="JSON file to write")
    args = p.parse_args(argv)
    from grainmech.runtime.report.wave_validity import one_blas_thread

    with one_blas_thread():
        doc = record()
    doc["markdown"] = optical_rows(doc) + [""] + gap_rows(doc)
    if args.out:
        from grainmech import strict_json
        from grainmech.atomic import atomic_write_text

        atomic_write_text(Path(args.out), strict_json.dumps(doc, indent=1) + "\n")
    print("\n".join(doc["markdown"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
