"""``grainmech invert``: grain-pair constants from stiffness tensors (Section 4.3, Table 4).

Input: ``--tensors FILE.json`` as printed by ``grainmech identify --json``
(keys ``C_M``, ``C_m``, ``A``: nested lists or null; ``fabric``: the keys of
``Fabric.to_dict()``), or ``--assembly SPEC`` to identify first with the
paper's ``K_n = 2 K_s = 17.5 kN/mm`` (``grainmech.runtime.mechanics.identify``).  Prints the
constants with residuals, condition numbers and the undetermined constants
(``grainmech.runtime.continuum.invert``), or one JSON object with ``--json``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

#: K in kN/mm; G in kN mm (A in kN = G l^2 N_p with l^2 N_p = sum |l|^2 / V, V = area x 1 mm)
UNITS = {"K": "kN/mm", "G": "kN mm"}
# the "+-" printed beside a constant is its least-squares standard error (grainmech.runtime.continuum.invert.Inversion.stderr)


def add_arguments(p) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--tensors", metavar="FILE.json", help="output of `grainmech identify --json`")
    src.add_argument("--assembly", metavar="SPEC", help="identify on this assembly first (A | B | C | hexagonal:NX:NY[:D] "
                                                         "| tridisperse:N:SEED | file), K_n = 2 K_s = 17.5 kN/mm")
    p.add_argument("--density", choices=("isotropic", "measured"), default="isotropic",
                   help="isotropic closed forms (RVE; default) or the measured harmonics of the contact directions")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")


def _load_tensors(path: str) -> dict:
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--tensors {path}: no such file")
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"--tensors {path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"--tensors {path}: expected a JSON object with keys C_M, C_m, A, fabric")
    if "fabric" not in data:
        raise ValueError(f"--tensors {path}: no 'fabric' key (expected the output of `grainmech identify --json`)")
    if all(data.get(k) is None for k in ("C_M", "C_m", "A")):
        raise ValueError(f"--tensors {path}: none of C_M, C_m, A is given")
    return data


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "undetermined"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.6g}"


def run(args) -> int:
    import numpy as np

    from grainmech.runtime.continuum import invert as iv

    if args.assembly is not None:
        try:
            from grainmech.runtime.mechanics import identify as idf
        except ImportError:
            print("grainmech invert: --assembly needs grainmech.runtime.mechanics.identify, which is not available yet; "
                  "use --tensors FILE.json", flush=True)
            return 2
        from grainmech.runtime.assembly import from_spec

        ident = idf.identify(from_spec(args.assembly), k_n=17.5, k_s=8.75)
        data = ident.to_dict()
        source = f"assembly {args.assembly} (identified, K_n = 2 K_s = 17.5 kN/mm)"
    else:
        data = _load_tensors(args.tensors)
        source = args.tensors
    fabric = iv.as_fabric(data["fabric"])
    tensors = {}
    for k in ("C_M", "C_m", "A"):
        if data.get(k) is not None:
            try:
                tensors[k] = np.asarray(data[k], dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{source}: {k} is not a numeric matrix") from None
    inversions = iv.invert_all(tensors, fabric, args.density)
    if args.json:
        out = {"source": source, "density": args.density, "inversions": {k: v.to_dict() for k, v in inversions.items()}}
        print(json.dumps(out, indent=2, allow_nan=False))
        return 0
    lines = [f"grain-pair constants from {source}; density: {args.density}", ""]
    for kind, inv in inversions.items():
        lines.append(f"{kind}  (fit on {inv.n_entries} entries, subspace {inv.subspace})")
        for name, v in inv.constants.items():
            se = inv.stderr.get(name, float("nan"))
            se_txt = "" if math.isnan(v) or math.isnan(se) else f" +- {se:.2g}"
            lines.append(f"  {name:<8} {_fmt(v):>14}{se_txt:<12}  {UNITS['G' if name == 'G' else 'K']}")
        lines.append(f"  residual {inv.residual:.3e}   relative residual {inv.rel_residual:.3e}")
        lines.append(f"  cond (column-scaled) {_fmt(inv.cond)}   cond (unscaled) {_fmt(inv.cond_unscaled)}   "
                     f"cond (determined part) {_fmt(inv.cond_determined)}")
        lines.append("  singular values (scaled): " + ", ".join(f"{s:.3e}" for s in inv.singular_values))
        lines.append("  undetermined: " + (", ".join(inv.undetermined) if inv.undetermined else "none"))
        if inv.asymmetry > 1e-12:
            lines.append(f"  input asymmetry |M - M^T|/|M| = {inv.asymmetry:.2e} (fitted its symmetric part)")
        lines.append("")
    print("\n".join(lines).rstrip())
    return 0
