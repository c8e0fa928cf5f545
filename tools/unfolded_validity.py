"""Validity ranges of the determined continua against the unfolded acoustic branches, past the cells' first zone
(docs/dispersion.md, "Through the fold: the unfolded branches").

    python tools/unfolded_validity.py [--out docs/bench/unfolded_validity.json]
    python tools/unfolded_validity.py --table docs/bench/unfolded_validity.json     # the docs' table

For the cases of the reproduction's validity table (``grainmech.runtime.report.wave_validity.cases``: the hexagonal
lattice with central springs, assemblies A, B, C; ``d = 1 mm``, ``K_n = 2 K_s = 17.5 kN/mm``, ``G = 0``) along
every 15 degrees, and for the sphere crystals of tools/waves_3d.py and a 64-sphere packing (``CASES_3D``) along
the 13 symmetry axes of the cube and 3 general directions: :func:`grainmech.runtime.mechanics.unfold.study_unfolded`
from ``k = 0`` to a wavelength of 2 mean diameters (``N_K`` wave vectors), Cauchy and the long-wave inertia
gradient (``l^2 = -d/c``).  Per case
and model: the 1 % and 5 % wavelengths over the directions, how many ranges stop at a branch's end rather than at
a model error, the ratio of Cauchy's 1 % wavelength to the inertia gradient's per direction, and where the
unfolded branches end.  Written atomically, strict JSON; prints the summary.
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech

#: wave vectors per direction from k = 0 to k d = pi
N_K = 256


def span(values) -> list | None:
    v = [x for x in values if x is not None]
    return [min(v), max(v)] if v else None


def summarise(r: dict) -> dict:
    """Per model the range of the 1 % and 5 % wavelengths (mean diameters) over the directions, the directions
    whose range stops at a branch end; the per-direction ratio Cauchy / inertia gradient at 1 %; the branch ends."""
    from grainmech.runtime.mechanics.unfold import MODELS

    out = {"models": {}}
    for m in MODELS:
        rows = [e["models"][m]["validity"] for e in r["directions"]]
        out["models"][m] = {f"{int(round(100 * v['tol']))}%": {
            "wavelength_d": span(row[i]["wavelength_in_diameters"] for row in rows),
            "limited_by_end": sum(bool(row[i]["limited_by_end"]) for row in rows)}
            for i, v in enumerate(rows[0])}
    ratio = [e["models"]["cauchy"]["validity"][0]["wavelength_in_diameters"]
             / e["models"]["inertia_gradient_longwave"]["validity"][0]["wavelength_in_diameters"]
             for e in r["directions"]]
    out["ratio_cauchy_over_inertia_gradient_1%"] = [min(ratio), max(ratio)]
    out["end_wavelength_d"] = span(x for e in r["directions"] for x in e["end_wavelength_d"])
    out["directions_with_an_end"] = sum(any(x is not None for x in e["end_k"]) for e in r["directions"])
    return out


def table(doc: dict) -> list[str]:
    """The markdown rows of docs/dispersion.md "Through the fold": per case the 1 % / 5 % ranges of both models
    (3 significant digits), the ratio at 1 % and where the branches end."""
    g = lambda x: f"{x:.3g}"                                           # noqa: E731
    rng = lambda s: "-" if s is None else (f"{g(s[0])} d" if g(s[0]) == g(s[1]) else f"{g(s[0])}-{g(s[1])} d")  # noqa: E731
    rows = ["| assembly | Cauchy 1 % / 5 % | inertia gradient, determined, 1 % / 5 % | Cauchy / inertia gradient at 1 % "
            "| ranges stopped by a branch end (1 % / 5 %) | branches end at |", "|---|---|---|---|---|---|"]
    for c in doc["cases"]:
        s = c["summary"]
        m = s["models"]
        lo, hi = s["ratio_cauchy_over_inertia_gradient_1%"]
        ends = "never" if s["end_wavelength_d"] is None else (
            f"{rng(s['end_wavelength_d'])} ({s['directions_with_an_end']} of {len(c['directions'])} directions)")
        rows.append(f"| {c['assembly']} | {rng(m['cauchy']['1%']['wavelength_d'])} / {rng(m['cauchy']['5%']['wavelength_d'])} "
                    f"| {rng(m['inertia_gradient_longwave']['1%']['wavelength_d'])} / "
                    f"{rng(m['inertia_gradient_longwave']['5%']['wavelength_d'])} | {lo:.2f}-{hi:.2f} "
                    f"| {m['inertia_gradient_longwave']['1%']['limited_by_end']} / "
                    f"{m['inertia_gradient_longwave']['5%']['limited_by_end']} | {ends} |")
    return rows


#: the sphere crystals of tools/waves_3d.py and one packing small enough for dense decompositions:
#: (name, spec, k_s, G, G_t); bcc needs a rolling stiffness (with G = G_t = 0 its rotations have gear modes)
CASES_3D = (("sc", "sc:1:1:1", 8.75, 0.0, 0.0),
            ("bcc (G = 0.3, G_t = 0.1 kN mm)", "bcc:1:1:1", 8.75, 0.3, 0.1),
            ("fcc", "fcc:1:1:1", 8.75, 0.0, 0.0),
            ("fcc, K_s = 0", "fcc:1:1:1", 0.0, 0.0, 0.0),
            ("spheres:64:0", "spheres:64:0", 8.75, 0.0, 0.0))


def cases():
    """``[(name, assembly, k_s, G, G_t)]``: the reproduction's disk cases (G = 0), then the sphere cases."""
    from grainmech.runtime.assembly.spec import from_spec
    from grainmech.runtime.report.wave_validity import cases as disk_cases

    return ([(n, a, ks, 0.0, None) for n, a, ks in disk_cases()]
            + [(n, from_spec(s), ks, g, gt) for n, s, ks, g, gt in CASES_3D])


def record() -> dict:
    from grainmech.runtime.mechanics.unfold import study_unfolded
    from grainmech.runtime.mechanics.wave_models import DIRECTIONS_DEG
    from grainmech.runtime.mechanics.wave_models_3d import DIRECTIONS_3D
    from grainmech.runtime.report.reproduce import K_N

    out = []
    for name, asm, ks, g, gt in cases():
        t0 = time.perf_counter()
        r = study_unfolded(asm, k_n=K_N, k_s=ks, G=g, G_t=gt, directions_deg=DIRECTIONS_DEG, directions=DIRECTIONS_3D,
                           n_k=N_K)
        # per direction the ranges and the branch ends; the branches themselves (n_k x 2 per line and model) are
        # what study_unfolded returns, not kept here
        lines = [{("angle_deg" if "angle_deg" in e else "direction"): e.get("angle_deg", e.get("direction")),
                  "end_wavelength_d": e["end_wavelength_d"],
                  "polarisations": e["polarisations"],
                  "models": {m: v["validity"] for m, v in e["models"].items()}} for e in r["directions"]]
        out.append({"assembly": name, "k_s": ks, "G": g, "G_t": gt, "seconds": time.perf_counter() - t0,
                    "mean_diameter_mm": r["mean_diameter_mm"], "summary": summarise(r), "directions": lines})
    return {"what": "validity ranges (1 %, 5 %) of the determined continua against the unfolded acoustic branches "
                    "(the dominant Bloch mode of each branch's plane wave) along every 15 deg, to a wavelength of 2 d",
            "k_n": K_N, "G": 0.0, "diameter_mm": 1.0, "n_k": N_K, "date": datetime.date.today().isoformat(),
            "cases": out}


def main(argv=None) -> int:
    from grainmech import strict_json
    from grainmech.atomic import atomic_write_text

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="JSON file to write")
    p.add_argument("--table", metavar="RECORD", default=None,
                   help="print the docs' table of a record instead of computing one")
    args = p.parse_args(argv)
    if args.table:
        from grainmech.reading import read_text

        print("\n".join(table(strict_json.loads(read_text(args.table, "record", 1 << 26), args.table))))
        return 0
    doc = record()
    for c in doc["cases"]:
        print(c["assembly"], strict_json.dumps(c["summary"]))
    if args.out:
        atomic_write_text(Path(args.out), strict_json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
