"""``grainmech identify``: C^M, C^m, A of an assembly by the discrete experiments of Section 3.2.

Prints labelled tables (components named as in the paper: ``C^M_11``,
``C^m_34``, ``A_112122``; C in GPa, A in N) or, with ``--json``, the
:meth:`grainmech.runtime.mechanics.identify.Identification.to_dict` of the result (A in kN) with
the disk diameter used.

A 3-D assembly (``sc|bcc|fcc:NX:NY:NZ[:D]`` or a sphere file) gives C^M 6x6, C^m 9x9 and A 27x27
in the 3-D orders of the conventions; ``--G-t`` is the twisting stiffness (default ``--G``) and
``--kns`` must stay 0 there.

The paper does not state the disk diameter of its assemblies A, B, C.  They are built with
``--diameter`` (default 1 mm); C^M and C^m do not depend on it, A scales with its square, and the
output says which diameter the paper's printed A of Table 1 implies (unit cells 1 mm high:
``grainmech.runtime.report.diameter``).  Above :data:`LONG` grains the packing and the
identification show progress with an estimate of the time left on a terminal (the estimate scales
the benchmark medians of ``docs/benchmarks.md``); ``--json`` and ``--quiet`` keep stderr silent.
"""

from __future__ import annotations

import argparse

from grainmech import strict_json

DEFAULTS = {"kn": 17.5, "ks": 8.75, "kns": 0.0, "G": 0.0}
#: above this many grains the work shows progress
LONG = 10_000
#: medians of docs/benchmarks.md (2-core machine, 1e5 grains) and their fitted exponents in N: the
#: time-left estimates of the progress line
PACKING_S_1E5, PACKING_EXPONENT = 665.0, 1.28
IDENTIFY_S_1E5, IDENTIFY_EXPONENT = 10.2, 1.06


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from grainmech.runtime.assembly import SPEC_HELP

    parser.add_argument("--assembly", required=True, help=SPEC_HELP)
    parser.add_argument("--bc", default="paper", help="boundary mode: paper (eqs. 25-27), periodic, affine")
    parser.add_argument("--tensors", default="C_M,C_m,A", help="comma-separated subset of C_M,C_m,A")
    parser.add_argument("--kn", "--k-n", dest="kn", type=float, default=DEFAULTS["kn"], help="K_n, kN/mm (default 17.5)")
    parser.add_argument("--ks", "--k-s", dest="ks", type=float, default=DEFAULTS["ks"], help="K_s, kN/mm (default 8.75)")
    parser.add_argument("--kns", "--k-ns", dest="kns", type=float, default=DEFAULTS["kns"],
                        help="K_ns, kN/mm (default 0; 2-D only)")
    parser.add_argument("--G", type=float, default=DEFAULTS["G"], help="moment stiffness G, kN mm (default 0)")
    parser.add_argument("--G-t", dest="G_t", type=float, default=None,
                        help="3-D only: twisting stiffness about the normal G_t, kN mm (default: G)")
    parser.add_argument("--method", default="condensation", help="condensation (Schur complement) or energy")
    parser.add_argument("--solver", default="auto", help="auto, splu, cholmod or cg (conjugate gradients, no factorisation: for cells too large to factor)")
    parser.add_argument("--diameter", type=float, default=None, metavar="D",
                        help="disk diameter of the paper's assemblies A, B, C in mm (default 1; the paper does not "
                             "state it: the output names the one its Table 1 implies)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")
    from grainmech.runtime.cli import plausible

    plausible.add_argument(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _notation(M):
    """The index orders of the matrix ``M``: 2-D (3x3, 4x4, 8x8) or 3-D (6x6, 9x9, 27x27)."""
    from grainmech.derive import notation, notation_3d

    return notation_3d if M.shape[0] in (6, 9, 27) else notation


def _table(name: str, M, unit: str, scale: float = 1.0, note: str = "") -> list[str]:
    notation = _notation(M)
    n = M.shape[0]
    labels = {"C_M": notation.LABELS_M, "C_m": notation.LABELS_m, "A": notation.LABELS_A}[name]
    title = {"C_M": "C^M", "C_m": "C^m", "A": "A"}[name]
    w = 11
    shown = _clean(M) * scale
    lines = [f"{title} [{unit}]" + (f", {note}" if note else ""), " " * 6 + "".join(f"{lab:>{w}}" for lab in labels)]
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
    notation = _notation(M)
    n = M.shape[0]
    M = _clean(M)
    return [f"  {notation.component_name(name, i, j):<10} = {scale * M[i, j]: .6g} {unit}"
            for i in range(n) for j in range(i, n)]


def _build(spec: str, diameter: float | None):
    """The assembly of ``spec`` (A, B, C at ``diameter``), with progress for a large packing."""
    from grainmech.runtime import progress
    from grainmech.runtime.assembly import PAPER_LAYOUTS, from_spec, paper_assembly

    key = str(spec).strip().upper()
    if key in PAPER_LAYOUTS:
        d = 1.0 if diameter is None else float(diameter)
        if not (d > 0 and d < float("inf")):
            raise ValueError(f"--diameter must be a positive number of mm, got {diameter!r}")
        return paper_assembly(key, diameter=d), d
    if diameter is not None:
        raise ValueError(f"--diameter applies to the paper's assemblies A, B, C only, not to {spec!r}")
    head, *rest = str(spec).split(":")
    if head.lower() == "tridisperse" and len(rest) == 2 and rest[0].isdigit() and len(rest[0]) <= 9 and int(rest[0]) > LONG:
        n = int(rest[0])
        with progress.task(f"packing {n} grains", expected_seconds=PACKING_S_1E5 * (n / 1e5) ** PACKING_EXPONENT):
            return from_spec(spec), None
    return from_spec(spec), None


def diameter_lines(name: str, d: float, A) -> list[str]:
    """What the output says about the diameter of assembly ``name`` (A [8, 8] kN computed at ``d``)."""
    from grainmech.runtime.report.diameter import implied_diameter

    lines = [f"disk diameter d = {d:g} mm ({'the default' if d == 1.0 else '--diameter'}; the paper does not "
             "state it): C^M and C^m do not depend on it, A scales with d^2"]
    if A is None:
        return lines
    fit = implied_diameter(name, A / d ** 2)
    if fit is None:
        lines.append("  (Table 1 prints no A for assembly A: it is zero there)")
        return lines
    lines.append(f"  the paper's printed A of {name} (Table 1) implies d = {fit['d']:.4f} mm (a unit cell "
                 f"{fit['cell_height']:.3f} mm high): at that d every A entry is {fit['d2'] / d ** 2:.4g} times the "
                 f"values below; `--diameter {fit['d']:.4f}` computes them there")
    return lines


def run(args) -> int:
    import numpy as np
    from grainmech.derive import notation

    from grainmech.runtime.mechanics.identify import identify

    from grainmech.runtime import progress

    if args.json or args.quiet:
        progress.set_quiet(True)
    tensors = tuple(t.strip() for t in str(args.tensors).split(",") if t.strip())
    from grainmech.runtime.bounds import number

    # every number of the command line checked before anything is built (runtime/bounds.py)
    for opt, v, kw in (("--kn", args.kn, {"positive": True}), ("--ks", args.ks, {"nonnegative": True}),
                       ("--kns", args.kns, {}), ("--G", args.G, {"nonnegative": True}),
                       ("--G-t", getattr(args, "G_t", None), {"nonnegative": True}),
                       ("--diameter", args.diameter, {"positive": True})):
        if v is not None:
            number(opt, v, **kw)
    from grainmech.runtime.cli import plausible

    plausible.warn(args, {"--kn": args.kn, "--ks": args.ks, "--kns": args.kns, "--G": args.G,
                          "--G-t": getattr(args, "G_t", None)})
    asm, diameter = _build(args.assembly, args.diameter)
    kw = dict(k_n=args.kn, k_s=args.ks, k_ns=args.kns, G=args.G, tensors=tensors, bc=args.bc, method=args.method,
              solver=args.solver)
    if getattr(args, "G_t", None) is not None:
        kw["G_t"] = args.G_t
    if asm.n_grains > LONG:
        expected = IDENTIFY_S_1E5 * (asm.n_grains / 1e5) ** IDENTIFY_EXPONENT * len(tensors) / 3
        with progress.task(f"identify {'+'.join(tensors)} on {asm.n_grains} grains", expected_seconds=expected):
            ident = identify(asm, **kw)
    else:
        ident = identify(asm, **kw)
    if args.json:
        out = ident.to_dict()
        if diameter is not None:
            from grainmech.runtime.report.diameter import implied_diameter

            fit = None if ident.A is None else implied_diameter(asm.name, ident.A / diameter ** 2)
            out["diameter_mm"] = diameter
            out["diameter_implied_by_table_1_mm"] = None if fit is None else fit["d"]
        print(strict_json.dumps(out, indent=2))
        return 0
    d = ident.diagnostics
    print(f"assembly {d['assembly']}: {d['n_grains']} grains, {d['n_contacts']} load-bearing contacts, "
          f"{len(d['rattlers'])} rattler(s) removed; bc={ident.bc}, method={ident.method}, "
          f"solver={', '.join(d['solver'])}, "
          + ("setup" if d["solver"] == ["cg"] else "factor") + f" {d['factor_seconds']:.3g} s")
    if not d["rotations"]:
        print("  " + d["rotations_note"])
    for name, entry in d["tensors"].items():
        if "cg_iterations" in entry:
            from grainmech.runtime.mechanics.cg import RTOL

            print(f"  {name}: conjugate gradients, {', '.join(map(str, entry['cg_iterations']))} iteration(s) "
                  f"to a relative residual of {RTOL:.0e}, {entry['solve_seconds']:.3g} s")
        if "no_grain_moved" in entry:
            print(f"  NOTE {name}: {entry['no_grain_moved']}")
    if diameter is not None:
        print("\n".join(diameter_lines(asm.name, diameter, ident.A)))
    for name in notation.TENSORS:
        M = ident.tensor(name)
        if M is None:
            continue
        print()
        if name == "A":
            at = "" if diameter is None else f"at d = {diameter:g} mm" + (" (the default diameter)" if diameter == 1.0 else "")
            print("\n".join(_table(name, M, "N", 1e3, note=at)))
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
        if name == "A" and entry["identifiable"]["n_independent"] < (378 if M.shape[0] == 27 else 36):
            print(f"  {entry['identifiable']['note']}")
    return 0
