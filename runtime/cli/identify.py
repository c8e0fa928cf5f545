"""``grainmech identify``: C^M, C^m, A of an assembly by the discrete experiments of Section 3.2.

Prints labelled tables (components named as in the paper: ``C^M_11``,
``C^m_34``, ``A_112122``; C in GPa, A in kN and N) or, with ``--json``, the
:meth:`grainmech.runtime.mechanics.identify.Identification.to_dict` of the result.
"""

from __future__ import annotations

import argparse

DEFAULTS = {"kn": 17.5, "ks": 8.75, "kns": 0.0, "G": 0.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--assembly", required=True,
                        help="A | B | C | hexagonal:NX:NY[:D] | tridisperse:N:SEED | FILE.npz | FILE.json")
    parser.add_argument("--bc", default="paper", help="boundary mode: paper (eqs. 25-27), periodic, affine")
    parser.add_argument("--tensors", default="C_M,C_m,A", help="comma-separated subset of C_M,C_m,A")
    parser.add_argument("--kn", type=float, default=DEFAULTS["kn"], help="K_n, kN/mm (default 17.5)")
    parser.add_argument("--ks", type=float, default=DEFAULTS["ks"], help="K_s, kN/mm (default 8.75)")
    parser.add_argument("--kns", type=float, default=DEFAULTS["kns"], help="K_ns, kN/mm (default 0)")
    parser.add_argument("--G", type=float, default=DEFAULTS["G"], help="moment stiffness G, kN mm (default 0)")
    parser.add_argument("--method", default="condensation", help="condensation (Schur complement) or energy")
    parser.add_argument("--solver", default="auto", help="auto, splu or cholmod")
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")


def _table(name: str, M, unit: str, scale: float = 1.0) -> list[str]:
    from grainmech.derive import notation

    n = M.shape[0]
    labels = {"C_M": notation.LABELS_M, "C_m": notation.LABELS_m, "A": notation.LABELS_A}[name]
    title = {"C_M": "C^M", "C_m": "C^m", "A": "A"}[name]
    w = 11
    shown = _clean(M) * scale
    lines = [f"{title} [{unit}]", " " * 6 + "".join(f"{lab:>{w}}" for lab in labels)]
    for i in range(n):
        lines.append(f"{labels[i]:>6}" + "".join(f" {shown[i, j]:>{w - 1}.4g}" for j in range(n)))
    return lines


def _clean(M):
    """Entries below 1e-12 of the largest shown as 0 (round-off of exact zeros)."""
    import numpy as np

    M = np.array(M, dtype=float)
    M[np.abs(M) < 1e-12 * max(float(np.max(np.abs(M))), 1e-300)] = 0.0
    return M


def _entries(name: str, M, unit: str, scale: float = 1.0) -> list[str]:
    """The upper triangle as ``name = value`` lines (paper's component names)."""
    from grainmech.derive import notation

    n = M.shape[0]
    M = _clean(M)
    return [f"  {notation.component_name(name, i, j):<10} = {scale * M[i, j]: .6g} {unit}"
            for i in range(n) for j in range(i, n)]


def run(args) -> int:
    import json

    import numpy as np

    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.mechanics.identify import identify

    tensors = tuple(t.strip() for t in str(args.tensors).split(",") if t.strip())
    asm = from_spec(args.assembly)
    ident = identify(asm, k_n=args.kn, k_s=args.ks, k_ns=args.kns, G=args.G, tensors=tensors, bc=args.bc,
                     method=args.method, solver=args.solver)
    if args.json:
        print(json.dumps(ident.to_dict(), indent=2))
        return 0
    d = ident.diagnostics
    print(f"assembly {d['assembly']}: {d['n_grains']} grains, {d['n_contacts']} load-bearing contacts, "
          f"{len(d['rattlers'])} rattler(s) removed; bc={ident.bc}, method={ident.method}, "
          f"solver={', '.join(d['solver'])}, factor {d['factor_seconds']:.3g} s")
    if not d["rotations"]:
        print("  " + d["rotations_note"])
    for name in ("C_M", "C_m", "A"):
        M = ident.tensor(name)
        if M is None:
            continue
        print()
        if name == "A":
            print("\n".join(_table(name, M, "N", 1e3)))
        else:
            print("\n".join(_table(name, M, "GPa")))
        entry = d["tensors"][name]
        sens = entry.get("anchor_sensitivity")
        if sens:
            print(f"  anchor rule {entry['anchor_rule']}: max relative change under the "
                  f"'{sens['alternative_rule']}' rule {sens['max_relative_difference']:.3g}")
        elif "anchor_rule" in entry:
            print(f"  anchor rule: {entry['anchor_rule']}")
        if "energy_method" in entry:
            em = entry["energy_method"]
            sv = np.asarray(em["singular_values"])
            print(f"  energy method: rank {em['rank']} of {em['n_unknowns']}, singular values "
                  f"{sv.min():.3g}..{sv.max():.3g}, residual {em['residual']:.2g}")
        if name == "A" and entry["identifiable"]["n_independent"] < 36:
            print(f"  {entry['identifiable']['note']}")
    return 0
