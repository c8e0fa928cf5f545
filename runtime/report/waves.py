"""Report section: the paper-protocol A beside the assembly's own long waves, and which one is a material constant.

For A, B, C (unit cell and a supercell) and tridisperse packings of growing N it sets side by side:

* ``c`` and ``d`` of the acoustic branches along x1 (``rho_bar omega^2 = c k^2 + d k^4``,
  :mod:`grainmech.runtime.mechanics.longwave`), ``d`` split into its static stiffness, inertia and
  coupling parts;
* ``A_111111`` four ways: the plane-wave combination ``Lambda_11[n1^4]`` (which is exactly
  A_111111 in a strain-gradient continuum) fitted to the long-wave ``d(n)``
  (:mod:`grainmech.runtime.mechanics.wave_constants`), the paper protocol (eq. 27, ``bc='paper'``),
  the periodic mode, and eq. (31a) evaluated with the measured fabric (``l^4 N_p`` and the
  ``|l|^4``-weighted harmonics);
* Table 3's printed unit-cell A_111111 where the paper has the size;
* with ``validity``, where each continuum (cauchy, gradient, micromorphic, inertia_gradient, cosserat)
  follows the acoustic branches of the hexagonal lattice and of A, B, C
  (:mod:`grainmech.runtime.report.wave_validity`).

:func:`waves_section` returns ``(markdown, data)``; ``grainmech reproduce`` can append the
markdown to its report.
"""

from __future__ import annotations

import numpy as np

from grainmech.runtime.report import paper_tables
# the report's grain-pair constants and packings (one source)
from grainmech.runtime.report.reproduce import K_N, K_S, OVERLAP, SEED

SIZES = (288, 1152, 4608)
QUICK_SIZES = (288,)
#: directions of the plane-wave fit (radians), a half turn
ANGLES = np.linspace(0.0, np.pi, 73)[:-1]


def assembly_row(asm, label: str, printed, size: int | None) -> dict:
    """The section's record of one assembly: long-wave ``c``, ``d`` and its parts along x1, ``d`` over the
    directions, A_111111 the ways of the module docstring, the fit's diagnostics; ``printed`` (the paper's
    tables) gives Table 3's value at ``size`` grains (None: no printed size)."""
    from grainmech.generated import fourier_2d
    from grainmech.runtime.mechanics import wave_constants as wc
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.mechanics.longwave import long_wave

    lw = long_wave(asm, k_n=K_N, k_s=K_S)
    c0, parts0 = lw.coefficient_parts(np.array([0.0]))
    c, d = lw.coefficients(ANGLES)
    fit = wc.fit_plane_wave_part(lw.christoffel(ANGLES), d, ANGLES)
    _, parts = lw.coefficient_parts(ANGLES)
    fit_static = wc.fit_plane_wave_part(lw.christoffel(ANGLES), parts["stiffness"], ANGLES)
    paper = identify(asm, k_n=K_N, k_s=K_S, bc="paper", tensors=("A",))
    periodic = identify(asm, k_n=K_N, k_s=K_S, bc="periodic", tensors=("A",))
    fab = paper.fabric
    h = fab.harmonics_l4
    A_cf = fourier_2d.A_g(K_N, K_S, 0.0, 1.0, fab.l4N_p, **h)
    from grainmech.runtime.mechanics.longwave_closed_form import A_consistent

    A_c = A_consistent(fab, k_n=K_N, k_s=K_S)          # the consistent long-wave form, -(1/3) A^g (derive/longwave.py)
    table3 = None
    if size is not None:
        v = paper_tables.lookup(printed, 3, str(size), "unit cell").get("A_111111")
        table3 = None if v is None else v.value / paper_tables.UNIT_FACTORS[v.unit]
    return {"assembly": label, "n_grains": int(asm.n_grains), "c_x1": c0[0].tolist(),
            "d_x1": {k: v[0].tolist() for k, v in parts0.items()},
            "d_x1_total": (parts0["stiffness"] + parts0["inertia"] + parts0["coupling"])[0].tolist(),
            "d_range": [float(d.min()), float(d.max())],
            "A111111": {"longwave": float(fit.values[0]), "longwave_static": float(fit_static.values[0]),
                        "longwave_determined": bool(fit.determined[0]),
                        "paper": float(paper.A[0, 0]), "periodic": float(periodic.A[0, 0]),
                        "eq31a_fabric": float(A_cf[0, 0]), "consistent_fabric": float(A_c[0, 0]),
                        "table3": table3},
            "fit": {"rank": fit.rank, "condition": fit.condition, "residual": fit.residual},
            "orientation_sensitivity": periodic.diagnostics["tensors"]["A"]["orientation_sensitivity"][
                "max_relative_difference"]}


def waves_data(quick: bool = False, sizes=None, seeds=(SEED,), assemblies=None) -> dict:
    """Rows for A, B, C (unit cell and 2x2) and the tridisperse packings ``sizes`` x ``seeds``;
    ``assemblies`` ``{(n, seed): Assembly}`` reuses packings already built (the report's own)."""
    from grainmech.runtime.assembly import paper_assembly, tile
    from grainmech.runtime.packing import tridisperse

    printed = paper_tables.load()
    sizes = (QUICK_SIZES if quick else SIZES) if sizes is None else tuple(sizes)
    rows = []
    for name in "ABC":
        unit = paper_assembly(name)
        rows.append(assembly_row(unit, f"{name} unit cell", printed, None))
        rows.append(assembly_row(tile(unit, 2, 2), f"{name} 2x2", printed, None))
    for n in sizes:
        for seed in seeds:
            asm = (assemblies or {}).get((n, seed)) or tridisperse(n, seed, overlap=OVERLAP)
            rows.append(assembly_row(asm, f"tridisperse N={n} seed={seed}", printed, n))
    return {"k_n": K_N, "k_s": K_S, "overlap": OVERLAP, "rows": rows,
            "units": {"c": "GPa", "d": "kN (GPa mm^2)", "A": "kN"}}


#: a value below this fraction of the largest magnitude of its row's quantity is round-off: printed as 0
ROUND_OFF = 1e-12


def _fmt(x, digits=4, scale: float = 0.0):
    if x is None:
        return "-"
    if scale > 0 and abs(x) <= ROUND_OFF * scale:
        return "0"
    return f"{x:.{digits}g}"


def waves_markdown(data: dict) -> str:
    rows = data["rows"]
    lines = ["## Waves: the long-wave constants of the assemblies beside the A of the experiments", "",
             "`rho_bar omega^2 = c k^2 + d k^4` for the acoustic branches along x1 (exact perturbation of the "
             "Bloch matrix, `grainmech dispersion`). `d` is split into its static stiffness part, the inertia "
             "of the fluctuation field, and the k^3 coupling. A_111111 is the plane-wave combination "
             "Lambda_11[n1^4] of the strain-gradient continuum fitted to d(n) over a half turn (12 of 15 "
             "combinations determined), beside the experiments of eq. (27) (paper), the periodic mode and eq. (31a) "
             "with the measured fabric.", "",
             "Units: c in GPa, d and A in kN. Each pair is the two acoustic branches, lower (transverse) then "
             "upper (longitudinal). A, B and C are built with the disk diameter d = 1 mm: d and A scale with "
             "d^2 (Table 1's A of B and C are those of the smaller diameters the findings infer), c does not. "
             f"A value below {ROUND_OFF:g} of the largest magnitude of its row (c, d) is round-off and printed as 0.",
             "",
             "| assembly | N | c (x1): T, L | d total (x1): T, L | d static | d inertia | d coupling | A_111111 long "
             "waves (static part) | paper (eq. 27) | periodic | eq. (31a), fabric | consistent closed form, fabric | "
             "Table 3 unit cell |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        a = r["A111111"]
        dd = r["d_x1"]
        d_scale = max(abs(x) for v in (r["d_x1_total"], dd["stiffness"], dd["inertia"]) for x in v)
        c_scale = max(abs(x) for x in r["c_x1"])
        pair = lambda v, s: ", ".join(_fmt(x, scale=s) for x in v)  # noqa: E731
        lines.append(f"| {r['assembly']} | {r['n_grains']} | {pair(r['c_x1'], c_scale)} | "
                     f"{pair(r['d_x1_total'], d_scale)} | {pair(dd['stiffness'], d_scale)} | "
                     f"{pair(dd['inertia'], d_scale)} | {pair(dd['coupling'], d_scale)} | "
                     f"{_fmt(a['longwave'])} ({_fmt(a['longwave_static'])}) | {_fmt(a['paper'])} | "
                     f"{_fmt(a['periodic'])} | {_fmt(a['eq31a_fabric'])} | {_fmt(a.get('consistent_fabric'))} | "
                     f"{_fmt(a['table3'])} |")
    lines += ["", *findings(data)]
    pk = [r for r in rows if r["assembly"].startswith("tridisperse")]
    stats = seed_statistics(pk) if pk else None
    if stats is not None and max(stats["n_seeds"]) > 1:
        lines += ["", "Over the seeds (mean +- sample standard deviation; x1 branches: T lower, L upper):", "",
                  *seed_markdown(stats)]
    return "\n".join(lines) + "\n"


def findings(data: dict) -> list[str]:
    """Sentences with the numbers: which A is a material constant."""
    rows = data["rows"]
    out = []
    by = {r["assembly"]: r for r in rows}
    same = []
    for name in "ABC":
        u, s = by[f"{name} unit cell"], by[f"{name} 2x2"]
        rel = lambda x, y: abs(x - y) / max(abs(y), 1e-300)  # noqa: E731
        same.append((name, rel(s["A111111"]["longwave"], u["A111111"]["longwave"]),
                     rel(s["A111111"]["paper"], u["A111111"]["paper"]) if u["A111111"]["paper"] else float("nan")))
    fmt_rel = lambda x: "both 0" if x != x else f"{x:.1e}"  # noqa: E731
    out.append("- Size objectivity on A, B, C: the long-wave A_111111 of the 2x2 supercell differs from the unit cell's "
               "by " + ", ".join(f"{n}: {x:.1e}" for n, x, _ in same) + " (relative; round-off), as do c and d. "
               "The paper protocol gives " + ", ".join(f"{n}: {fmt_rel(y)}" for n, _, y in same) + " there too, "
               "but only because the supercell repeats the paper's own boundary set in every copy; with the "
               "default boundary rule (the packings below) it falls with the cell size.")
    pk = [r for r in rows if r["assembly"].startswith("tridisperse")]
    if pk:
        ns = [r["n_grains"] for r in pk]
        out.append("- Tridisperse packings, N = " + ", ".join(map(str, ns)) + ": long-wave A_111111 "
                   + ", ".join(_fmt(r["A111111"]["longwave"], 3) for r in pk) + " kN (static part "
                   + ", ".join(_fmt(r["A111111"]["longwave_static"], 3) for r in pk) + "); paper protocol "
                   + ", ".join(_fmt(r["A111111"]["paper"], 3) for r in pk) + "; periodic "
                   + ", ".join(_fmt(r["A111111"]["periodic"], 3) for r in pk) + " (orientation sensitivity "
                   + ", ".join(f"{r['orientation_sensitivity']:.2g}" for r in pk) + "); eq. (31a) with the fabric "
                   + ", ".join(_fmt(r["A111111"]["eq31a_fabric"], 3) for r in pk) + ".")
        if len(pk) >= 2:
            slope = lambda key: float(np.polyfit(np.log(ns), np.log(np.abs([r["A111111"][key] for r in pk])), 1)[0])  # noqa: E731
            out.append(f"- Growth with N (log-log slope): long waves {slope('longwave'):+.2f}, paper protocol "
                       f"{slope('paper'):+.2f}, periodic {slope('periodic'):+.2f}.")
    neg = [r["assembly"] for r in rows if r["d_range"][1] < 0]
    mixed = [r["assembly"] for r in rows if r["d_range"][0] < 0 < r["d_range"][1]]
    out.append("- Sign: d < 0 in every direction (softening) on " + (", ".join(neg) or "none") + "; of both signs on "
               + (", ".join(mixed) or "none") + ". A positive semi-definite A (the experiments' A, eq. 31) gives "
               "d >= 0: a strain-gradient continuum with it and classical inertia stiffens where the assemblies "
               "soften. The split of d into a static and an inertia part does not decide which continuum applies: "
               "with an inertia gradient, rho (1 + l^2 k^2) omega^2 = c k^2 + Lambda k^4 gives d = Lambda - c l^2, so "
               "a stable Lambda >= 0 carries d < 0 for any split. The consistent closed form (the k^4 term of the "
               "grain-pair energy with the third-order relative displacement, A^c = -(1/3) A^g) softens too: on a "
               "lattice with one grain per cell it is d exactly.")
    out.append("- Which is a material constant: the long-wave constants (c, d and the 12 plane-wave combinations of A) "
               "are properties of the periodic material (the same for every supercell, by construction of the "
               "Bloch expansion); the paper-protocol A measures the boundary layer of one cell and falls with its "
               "size; the periodic-mode A settles with N but depends on the orientation convention of psi.J.")
    return out


#: quantities of :func:`seed_statistics`: (label, unit, row -> value)
SEED_QUANTITIES = (
    ("c_T (x1)", "GPa", lambda r: r["c_x1"][0]),
    ("c_L (x1)", "GPa", lambda r: r["c_x1"][1]),
    ("d_T (x1)", "kN", lambda r: r["d_x1_total"][0]),
    ("d_L (x1)", "kN", lambda r: r["d_x1_total"][1]),
    ("A_111111 long waves", "kN", lambda r: r["A111111"]["longwave"]),
    ("A_111111 paper (eq. 27)", "kN", lambda r: r["A111111"]["paper"]),
    ("A_111111 periodic", "kN", lambda r: r["A111111"]["periodic"]),
    ("A_111111 eq. (31a), fabric", "kN", lambda r: r["A111111"]["eq31a_fabric"]),
)


def seed_statistics(rows) -> dict:
    """Mean and sample standard deviation over the seeds of each packing size, and the log-log slope of
    ``|mean|`` against N, for the quantities of :data:`SEED_QUANTITIES`.

    ``rows``: the tridisperse rows of :func:`waves_data` (``n_grains`` and the row keys).  Returns
    ``{"sizes": [N...], "n_seeds": [...], "quantities": {label: {"unit", "mean", "std", "slope"}}}``;
    ``std`` is None for a single seed, ``slope`` None for a single size.
    """
    by: dict = {}
    for r in rows:
        by.setdefault(int(r["n_grains"]), []).append(r)
    sizes = sorted(by)
    out = {"sizes": sizes, "n_seeds": [len(by[n]) for n in sizes], "quantities": {}}
    for label, unit, get in SEED_QUANTITIES:
        vals = [np.array([get(r) for r in by[n]], dtype=float) for n in sizes]
        mean = [float(v.mean()) for v in vals]
        std = [float(v.std(ddof=1)) if v.size > 1 else None for v in vals]
        slope = (float(np.polyfit(np.log(sizes), np.log(np.abs(mean)), 1)[0])
                 if len(sizes) > 1 and all(m != 0 for m in mean) else None)
        out["quantities"][label] = {"unit": unit, "mean": mean, "std": std, "slope": slope}
    return out


def seed_markdown(stats: dict) -> list[str]:
    """The table of :func:`seed_statistics`: mean +- standard deviation over the seeds per size."""
    sizes = stats["sizes"]
    lines = ["| quantity | unit | " + " | ".join(f"N = {n} ({k} seeds)" for n, k in zip(sizes, stats["n_seeds"]))
             + " | slope in N |", "|---|---|" + "---|" * len(sizes) + "---|"]
    for label, q in stats["quantities"].items():
        cells = [f"{m:.4g}" + ("" if s is None else f" +- {s:.2g}") for m, s in zip(q["mean"], q["std"])]
        slope = "-" if q["slope"] is None else f"{round(q['slope'], 2) + 0.0:+.2f}"   # no "-0.00"
        lines.append(f"| {label} | {q['unit']} | " + " | ".join(cells) + f" | {slope} |")
    return lines


def waves_section(quick: bool = False, sizes=None, seeds=(SEED,), assemblies=None,
                  validity: bool = False) -> tuple[str, dict]:
    """``(markdown, data)`` of the section (see the module docstring); ``validity`` appends where each
    continuum follows the assembly (:mod:`grainmech.runtime.report.wave_validity`, fewer directions and
    wave vectors with ``quick``), its data under ``data["validity"]``."""
    data = waves_data(quick=quick, sizes=sizes, seeds=seeds, assemblies=assemblies)
    md = waves_markdown(data)
    if validity:
        from grainmech.runtime.report.wave_validity import validity_section

        part, data["validity"] = validity_section(quick=quick)
        md += "\n" + part
    return md, data
