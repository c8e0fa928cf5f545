"""``grainmech dispersion --unfold``: the determined continua against a cell's acoustic branches unfolded past its
first zone (runtime/mechanics/unfold.py; docs/dispersion.md, "Through the fold: the unfolded branches").

Per ``--direction`` (disks: default every 15 degrees over a half turn; spheres: vectors, default the cube axes
``1,0,0``, ``1,1,0``, ``1,1,1``) ``--nk`` wave vectors from ``k = 0`` to a
wavelength of 2 mean diameters: per model (Cauchy, the long-wave inertia gradient) the wavelengths down to which it
follows the unfolded branches within 1 % and 5 %, whether a range stopped at a branch's end, and where the
branches end.  Dense decompositions: cells of up to a few hundred grains.
"""

from __future__ import annotations

def run_unfold(args) -> int:
    from grainmech import strict_json
    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.mechanics.unfold import MODELS, study_unfolded
    from grainmech.runtime.mechanics.wave_models import DIRECTIONS_DEG
    from grainmech.runtime.mechanics.wave_models_3d import DEFAULT_DIRECTIONS

    asm = from_spec(args.assembly)
    if asm.dim == 2:
        where = {"directions_deg": tuple(args.direction or DIRECTIONS_DEG)}
    else:
        where = {"directions": tuple(args.direction or DEFAULT_DIRECTIONS)}
    r = study_unfolded(asm, k_n=args.kn, k_s=args.ks, k_ns=args.kns, G=args.G, G_t=args.G_t, rho=args.rho,
                       n_k=args.nk, **where)
    if args.json:
        print(strict_json.dumps(r, indent=1))
        return 0
    print(f"assembly {r['assembly']}: unfolded acoustic branches to a wavelength of 2 d (d = {r['mean_diameter_mm']:.4g} "
          f"mm), a branch ending where no mode holds more than {r['dominant']:g} of its plane wave; wavelengths in d")
    for e in r["directions"]:
        ends = ", ".join("none" if w is None else f"{w:.3g} d" for w in e["end_wavelength_d"])
        cells = []
        for m in MODELS:
            v1, v5 = e["models"][m]["validity"][:2]
            cells.append(f"{m} 1 % {_wavelength(v1)} / 5 % {_wavelength(v5)}")
        where = f"{e['angle_deg']:6.1f} deg" if "angle_deg" in e else "[" + ",".join(f"{x:g}" for x in e["direction"]) + "]"
        print(f"  {where}  ends {ends};  " + ";  ".join(cells))
    return 0


def _wavelength(v: dict) -> str:
    if v["wavelength_in_diameters"] is None:
        return "none"
    return f"{v['wavelength_in_diameters']:.3g}" + (" (at a branch end)" if v["limited_by_end"] else "")
