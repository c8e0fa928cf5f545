"""``grainmech invert``: grain-pair constants from stiffness tensors (Section 4.3, Table 4).

Input: ``--tensors FILE.json`` as printed by ``grainmech identify --json``
(keys ``C_M``, ``C_m``, ``A``: nested lists or null; ``fabric``: the keys of
``Fabric.to_dict()``), or ``--assembly SPEC`` to identify first with the
paper's ``K_n = 2 K_s = 17.5 kN/mm`` (``grainmech.runtime.mechanics.identify``).  Prints the
constants with residuals, condition numbers and the undetermined constants
(``grainmech.runtime.continuum.invert``), or one JSON object with ``--json``.

Spheres (a 3-D assembly, e.g. ``--assembly fcc:2:2:2``, or the JSON of ``grainmech identify`` on
one, recognised by its 3-D fabric): the same constants are identified (``k_ns`` does not exist
in 3-D; ``G = G_t = 0``) and inverted by ``grainmech.runtime.continuum.invert`` (the 3-D tables of ``continuum.models``):
``C_M`` [6, 6] -> ``K_n^M, K_s^M``, ``C_m`` [9, 9] -> ``K_n^m, K_s^m``, ``A`` [27, 27] ->
``K_n^g, K_s^g, G, G_t``, with the same diagnostics and explanations as in 2-D.

The table explains itself (:func:`explain`): what ``+-`` means, what an infinite condition number
means, which constants the data cannot determine and why, when a tensor is zero (every constant
is then 0 because the data hold no stiffness, not because the grain pairs have none), and when
the isotropic model fits a tensor badly (a large relative residual: the constants are then a
least-squares projection, and a constant smaller than twice its ``+-`` is not resolved, like the
G = 0.11 kN mm of assembly C whose grains have G = 0).
"""

from __future__ import annotations

import math
from pathlib import Path
from grainmech import strict_json
from grainmech.derive import notation

#: K in kN/mm; G (and G_t in 3-D) in kN mm (A in kN = G l^2 N_p with ``l^2 N_p = sum |l|^2 / V``, V = area x 1 mm)
UNITS = {"K": "kN/mm", "G": "kN mm"}
#: keys of a 3-D fabric (``contacts.Fabric3D.to_dict()``), by which a --tensors file is recognised as 3-D
FABRIC_3D_KEYS = ("N_p", "l2N_p", "l4N_p", "coeffs_l2", "coeffs_l4")
#: the assumed grain-pair constants of --assembly (the paper's runs)
SIMULATED = {"K_n": 17.5, "K_s": 8.75, "K_ns": 0.0, "G": 0.0, "G_t": 0.0}
#: a relative residual above this means the isotropic model does not describe the tensor
BAD_FIT = 0.1
#: what each tensor's experiment measures (for the zero-tensor explanation)
MEASURES = {"C_M": "macro-strain", "C_m": "fluctuation", "A": "second-gradient"}

LEGEND = [
    "+- : the least-squares standard error of the constant, s sqrt(diag((D^T D)^+)) with s^2 = residual^2 / "
    "(equations - rank): the scatter the fit would have if its residual were noise. A measured tensor's misfit "
    "is not noise: read it as 'a constant smaller than twice its +- is not resolved by these data'. '+- 0' with "
    "residual 0 means the fit is exact, not that the constant is known beyond the data.",
    "cond inf : the fit's matrix is singular because some constant does not enter the model tensor at all "
    "(listed as undetermined); 'cond (determined part)' is the error amplification of the other constants.",
]


def add_arguments(p) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--tensors", metavar="FILE.json", help="output of `grainmech identify --json`")
    from grainmech.runtime.assembly import SPEC_HELP

    src.add_argument("--assembly", metavar="SPEC", help=f"identify on this assembly first, with K_n = 2 K_s = 17.5 "
                                                         f"kN/mm: {SPEC_HELP}")
    p.add_argument("--density", choices=("isotropic", "measured"), default="isotropic",
                   help="isotropic closed forms (RVE; default) or the measured harmonics of the contact directions")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--fit-anyway", action="store_true",
                   help="fit a tensor that is not symmetric or not positive semi-definite (its symmetric part; "
                        "the finding is printed) instead of refusing it")


def _load_tensors(path: str) -> dict:
    from grainmech.reading import read_text

    # a regular file of at most 10 MB, nesting bounded before parsing, NaN/Infinity refused
    data = strict_json.loads(read_text(Path(path), "tensors"), f"--tensors {path}")
    if not isinstance(data, dict):
        raise ValueError(f"--tensors {path}: expected a JSON object with keys C_M, C_m, A, fabric")
    if "fabric" not in data:
        raise ValueError(f"--tensors {path}: no 'fabric' key (expected the output of `grainmech identify --json`)")
    if all(data.get(k) is None for k in notation.TENSORS):
        raise ValueError(f"--tensors {path}: none of C_M, C_m, A is given")
    return data


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "undetermined"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.6g}"


def explain(kind: str, inv, tensor, assembly: str | None = None) -> list[str]:
    """Lines that say what the numbers of one inversion mean (see the module docstring)."""
    import numpy as np

    out = []
    for name in inv.undetermined:
        why = ("the 3-D closed forms, eqs. 29-31 on the sphere" if np.asarray(tensor).shape[0] in (6, 9, 27)
               else "eqs. 35-37; k_ns cancels in the symmetric C^M")
        out.append(f"  {name} is undetermined: it does not enter the {inv.density} model of {kind} ({why}), so no "
                   "tensor determines it; hence cond = inf.")
    M = np.asarray(tensor, dtype=float)
    if M.size and float(np.max(np.abs(M))) == 0.0:
        why = (" (in assembly A every grain of the unit cell is a boundary grain, so the experiment moves no "
               "grain relative to the imposed field)" if assembly and assembly.strip().upper() == "A" else "")
        out.append(f"  {kind} is exactly zero{why}: every constant fits as 0 with +- 0. The data hold no "
                   f"{MEASURES.get(kind, '')} stiffness; it says nothing about the stiffness of the grain "
                   "pairs.")
        return out
    if inv.rel_residual > BAD_FIT:
        fit = ("closest isotropic fit to an anisotropic tensor" if inv.density == "isotropic" else
               "closest fit of the closed forms at the measured fabric, which do not describe this tensor")
        out.append(f"  relative residual {inv.rel_residual:.2f}: the {inv.density} model explains only "
                   f"{1 - inv.rel_residual ** 2:.0%} of the squared norm of this {kind}; the constants are the "
                   f"{fit}, not grain-pair properties.")
    weak = [n for n, v in inv.constants.items()
            if n not in inv.undetermined and math.isfinite(inv.stderr.get(n, float("nan")))
            and inv.stderr[n] > 0 and abs(v) < 2 * inv.stderr[n]]
    for n in weak:
        v, se = inv.constants[n], inv.stderr[n]
        sim = SIMULATED.get(n.split("^")[0]) if assembly else None
        known = f" (the simulation used {n.split('^')[0]} = {sim:g})" if sim is not None else ""
        out.append(f"  {n} = {v:.3g} +- {se:.2g} is not resolved (|value| < 2 x its +-){known}: it absorbs part of "
                   "the misfit.")
    return out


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

        asm = from_spec(args.assembly)
        ident = idf.identify(asm, k_n=17.5, k_s=8.75)
        data = ident.to_dict()
        # C^M, C^m do not depend on the grain size, A scales with d^2 and so does the G fitted to it
        # (A^u = G l^2 N_p <...>, l^2 N_p size-free in 2-D), while K^g = A^g / (l^4 N_p / 4) does not
        source = (f"assembly {args.assembly} (identified with K_n = 2 K_s = 17.5 kN/mm, K_ns = G = 0; the disk "
                  "diameter changes none of the K constants; A and a G fitted to it scale with d^2)" if asm.dim == 2
                  else f"assembly {args.assembly} (spheres, 3-D; identified with K_n = 2 K_s = 17.5 kN/mm, "
                  "G = G_t = 0; the K constants do not depend on the sphere diameter)")
    else:
        data = _load_tensors(args.tensors)
        source = args.tensors
    three = _is_3d(data, source)
    fabric = _fabric_3d(data["fabric"], source) if three else iv.as_fabric(data["fabric"])
    tensors = {}
    for k in notation.TENSORS:
        if data.get(k) is not None:
            try:
                tensors[k] = np.asarray(data[k], dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{source}: {k} is not a numeric matrix") from None
    inversions = iv.invert_all(tensors, fabric, args.density, fit_anyway=args.fit_anyway)   # the fabric's dimension
    if args.json:
        out = {"source": source, "density": args.density, "dim": 3 if three else 2,
               "inversions": {k: v.to_dict() for k, v in inversions.items()}}
        print(strict_json.dumps(out, indent=2))
        return 0
    lines = [f"grain-pair constants from {source}; density: {args.density}"
             + (" (3-D spheres: C_M 6x6, C_m 9x9, A 27x27)" if three else ""), ""]
    lines += [f"note: {x}" for x in LEGEND] + [""]
    for kind, inv in inversions.items():
        lines.append(f"{kind}  (fit on {inv.n_entries} entries, subspace {inv.subspace})")
        for name, v in inv.constants.items():
            se = inv.stderr.get(name, float("nan"))
            se_txt = "" if math.isnan(v) or math.isnan(se) else f" +- {se:.2g}"
            lines.append(f"  {name:<8} {_fmt(v):>14}{se_txt:<12}  {UNITS['G' if name in ('G', 'G_t') else 'K']}")
        lines.append(f"  residual {inv.residual:.3e}   relative residual {inv.rel_residual:.3e}")
        lines.append(f"  cond (column-scaled) {_fmt(inv.cond)}   cond (unscaled) {_fmt(inv.cond_unscaled)}   "
                     f"cond (determined part) {_fmt(inv.cond_determined)}")
        lines.append("  singular values (scaled): " + ", ".join(f"{s:.3e}" for s in inv.singular_values))
        lines.append("  undetermined: " + (", ".join(inv.undetermined) if inv.undetermined else "none"))
        if inv.inadmissible:
            lines.append("  INADMISSIBLE (not a stiffness a grain pair can have): " + "; ".join(inv.inadmissible))
        lines += [f"  note: {n}" for n in inv.notes]
        if inv.asymmetry > 1e-12:
            lines.append(f"  input asymmetry |M - M^T|/|M| = {inv.asymmetry:.2e} (fitted its symmetric part)")
        lines += explain(kind, inv, tensors[kind], args.assembly)
        lines.append("")
    print("\n".join(lines).rstrip())
    return 0


def _is_3d(data: dict, source: str) -> bool:
    """Tensors of spheres: a 3-D fabric (``Fabric3D.to_dict()`` keys) or a 6x6 C_M; a mixture is an error."""
    f = data.get("fabric")
    fab3 = isinstance(f, dict) and "coeffs_l2" in f
    shape3 = [k for k in notation.TENSORS if isinstance(data.get(k), list) and len(data[k]) in (6, 9, 27)]
    if shape3 and not fab3:
        raise ValueError(f"{source}: {shape3[0]} has the 3-D size {len(data[shape3[0]])} but the fabric is not a 3-D "
                         f"one (expected the keys {', '.join(FABRIC_3D_KEYS)})")
    return fab3


def _fabric_3d(f: dict, source: str):
    """``contacts.Fabric3D`` from its ``to_dict()`` (every key checked; a ValueError names the file)."""
    from grainmech.runtime.mechanics.contacts import Fabric3D

    missing = [k for k in FABRIC_3D_KEYS if k not in f]
    if missing:
        raise ValueError(f"{source}: the 3-D fabric is missing the keys {missing}")
    try:
        vals = {k: float(f[k]) for k in ("N_p", "l2N_p", "l4N_p")}
        coeffs = {k: {str(n): float(v) for n, v in dict(f[k]).items()} for k in ("coeffs_l2", "coeffs_l4")}
        return Fabric3D(**vals, **coeffs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{source}: 3-D fabric: {exc}") from None
