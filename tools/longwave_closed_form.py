"""The consistent long-wave closed form beside eq. (31a) and the exact long-wave expansion (docs/dispersion.md).

    python tools/longwave_closed_form.py [--out docs/bench/longwave_closed_form.json]

For the hexagonal lattice with central springs (``K_s = 0``), assemblies A, B, C of Section 4 (``d = 1 mm``,
``K_n = 2 K_s = 17.5 kN/mm``) and a tridisperse packing (288 grains, seed 2015, overlap 1e-2), along x1
and x2, per acoustic branch (T lower, L upper): the exact ``c`` and ``d`` of
``runtime.mechanics.longwave.long_wave``, and at the measured fabric
(``runtime.mechanics.longwave_closed_form``) the closed-form ``c``, eq. (31a)'s ``d`` (``a.A^g n n n n.a`` at the polarisations of translating grains),
the consistent ``d`` of translating grains (``A^c = -(1/3) A^g``) and, where ``K_s > 0``, of rotating
grains (rotations eliminated).  Writes the JSON (through ``grainmech.atomic``) and prints the table.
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
DIRECTIONS = {"x1": 0.0, "x2": 1.5707963267948966}


def rows() -> list[dict]:
    import numpy as np

    from grainmech.runtime.assembly import hexagonal, paper_assembly
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.mechanics.longwave_closed_form import closed_form_wave, measured_fabric
    from grainmech.runtime.packing import tridisperse

    cases = [("hexagonal, K_s = 0", hexagonal(4, 4), 0.0), ("A", paper_assembly("A"), KS),
             ("B", paper_assembly("B"), KS), ("C", paper_assembly("C"), KS),
             ("tridisperse 288", tridisperse(288, 2015, overlap=1e-2), KS)]
    out = []
    t = np.array(list(DIRECTIONS.values()))
    angles = np.stack([np.cos(t), np.sin(t)], axis=1)   # as vectors: an array [2] of angles would read as one vector
    for label, asm, ks in cases:
        lw = long_wave(asm, k_n=KN, k_s=ks)
        c, parts = lw.coefficient_parts(angles)
        d = parts["stiffness"] + parts["inertia"] + parts["coupling"]
        fab = measured_fabric(asm)
        tr = closed_form_wave(fab, angles, k_n=KN, k_s=ks, rotations=False)
        rot = closed_form_wave(fab, angles, k_n=KN, k_s=ks) if ks > 0 else None
        best = rot if rot is not None else tr
        for i, direction in enumerate(DIRECTIONS):
            for b, branch in enumerate(("T", "L")):
                out.append({
                    "assembly": label, "n_grains": int(asm.n_grains), "k_s": ks, "direction": direction,
                    "branch": branch, "c_exact": float(c[i, b]), "c_closed_form": float(best.c[i, b]),
                    "c_closed_form_translating": float(tr.c[i, b]),
                    "d_eq31a": float(tr.d_eq31a[i, b]), "d_consistent_translating": float(tr.d[i, b]),
                    "d_consistent_rotating": None if rot is None else float(rot.d[i, b]),
                    "d_exact": float(d[i, b]),
                    "d_exact_parts": {k: float(v[i, b]) for k, v in parts.items()}})
    return out


def markdown(table: list[dict]) -> str:
    def f(v):
        return "-" if v is None else f"{v:.4g}"

    lines = ["| assembly | dir. | branch | c exact | c closed form (translating) | d eq. (31a) | d consistent, translating "
             "| d consistent, rotating | d exact (static / inertia / k^3) |", "|" + "---|" * 9]
    for r in table:
        p = r["d_exact_parts"]
        lines.append(f"| {r['assembly']} | {r['direction']} | {r['branch']} | {f(r['c_exact'])} | "
                     f"{f(r['c_closed_form'])} ({f(r['c_closed_form_translating'])}) | {f(r['d_eq31a'])} | {f(r['d_consistent_translating'])} | "
                     f"{f(r['d_consistent_rotating'])} | {f(r['d_exact'])} ({f(p['stiffness'])} / "
                     f"{f(p['inertia'])} / {f(p['coupling'])}) |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="JSON file to write (default: print only)")
    args = ap.parse_args(argv)
    table = rows()
    text = markdown(table)
    print(text)
    if args.out:
        from grainmech.atomic import atomic_write_text

        payload = {"benchmark": "longwave_closed_form", "command": "python tools/longwave_closed_form.py --out "
                   + args.out, "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                   "units": {"c": "GPa", "d": "kN (GPa mm^2)"}, "k_n": KN, "diameter_mm": 1.0, "rows": table,
                   "markdown": text}
        atomic_write_text(Path(args.out), json.dumps(payload, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
