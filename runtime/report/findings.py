"""Section 4 end to end: Tables 1-4 beside the paper, and the findings.

Pipeline (the paper's order): assemblies -> identification experiments
(Section 3.2, ``grainmech.runtime.mechanics.identify``) -> RVE averaging (Section 4.2,
``grainmech.runtime.continuum.averaging``) -> inversion to grain-pair constants (Section 4.3,
``grainmech.runtime.continuum.invert``) -> comparison with the printed tables
(``grainmech.runtime.report.paper_tables``).

Decisions, each visible in the report:

* Tables 1 and 4 (regular assemblies): ``bc="paper"`` with the assembly's own
  boundary set (conventions).  The disk diameter of A, B, C is not stated in
  the paper; C^M and C^m do not depend on it and A scales with ``d^2``, so A is
  computed at ``d = 1 mm`` and the diameter the printed A values imply is fitted
  (one least-squares factor over all printed non-zero A entries of B and C) and
  reported; the "ours" column of A in Table 1 uses that fitted diameter.
* Tables 2-4 (tridisperse): our assemblies are new random packings (the paper's
  are not available), so differences there include the randomness of the
  assemblies; the unit-cell tensors use ``bc="paper"`` with the default
  boundary rule, the RVE is the Hill average, model results are the closed
  forms evaluated with the inverted constants and the measured fabric.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from grainmech.derive import notation
from grainmech.runtime.report import paper_tables

K_N, K_S = 17.5, 8.75  # kN/mm, the paper's runs: K_n = 2 K_s = 17.5, K_ns = G = 0
SEED = 2015
#: Mean relative overlap of the tridisperse packings (``grainmech.runtime.packing.tridisperse(overlap=...)``).
#: The paper does not describe its packing protocol. Packings at the jamming onset (overlap 1e-4,
#: z ~ 4.0) have a Voigt bound below the paper's C^M, so the paper's assemblies are compressed;
#: 1e-2 (z ~ 4.5) is the round value we use, and the report compares it with the onset packings.
OVERLAP = 1e-2
ONSET_OVERLAP = 1e-4
SIZES = (288, 576, 1152)
QUICK_SIZES = (288,)
#: rows of the minimal periodic cells of A, B, C (conventions: 1 x 2, 2 x 4, 2 x 6 sites)
PAPER_ROWS = {"A": 2, "B": 4, "C": 6}


@dataclass
class Row:
    """One compared number: ``rel_diff = (ours - paper) / |paper|`` (None where the paper prints 0)."""

    table: str
    component: str
    assembly: str
    column: str
    paper: float | None
    ours: float | None
    unit: str
    rel_diff: float | None = None
    abs_diff: float | None = None
    note: str = ""

    def __post_init__(self):
        if self.paper is not None and self.ours is not None:
            self.abs_diff = self.ours - self.paper
            self.rel_diff = None if self.paper == 0 else (self.ours - self.paper) / abs(self.paper)


@dataclass
class Reproduction:
    rows: list[Row] = field(default_factory=list)
    findings: list[dict] = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    #: the tridisperse assemblies built for Tables 2-4 (for the figures; not serialised)
    assemblies: dict = field(default_factory=dict, repr=False)

    def table(self, name: str) -> list[Row]:
        return [r for r in self.rows if r.table == name]

    def to_json_dict(self) -> dict:
        tables = {}
        for r in self.rows:
            d = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(r).items()}
            tables.setdefault(d.pop("table"), []).append(d)
        return {"tables": tables, "findings": self.findings, "meta": self.meta}


def _progress(msg: str, quiet: bool) -> None:
    if not quiet:
        print(f"[grainmech reproduce] {msg}", file=sys.stderr, flush=True)


def _entries(kind: str, M: np.ndarray):
    """(name, value) of every entry of an upper triangle of a tensor matrix, named as in the paper."""
    n = M.shape[0]
    for i in range(n):
        for j in range(i, n):
            yield notation.component_name(kind, i, j), float(M[i, j])


def _value_of(component: str, mats: dict[str, np.ndarray]) -> float:
    kind, i, j = notation.parse_component(component)
    return float(mats[kind][i, j])


def _fit_scale(pairs: list[tuple[float, float]], outlier: float = 0.05) -> tuple[float, float, list[int]]:
    """Robust factor f with paper ~ f * ours: the median of the ratios (one mis-printed entry must not
    move it), the max relative misfit of the entries within ``outlier`` of it, and the outliers' indices."""
    p = np.array([a for a, _ in pairs])
    o = np.array([b for _, b in pairs])
    f = float(np.median(p / o))
    rel = np.abs(f * o - p) / np.abs(p)
    out = [int(k) for k in np.flatnonzero(rel > outlier)]
    inl = rel[rel <= outlier]
    return f, float(inl.max()) if inl.size else float("nan"), out


def reproduce(quick: bool = False, quiet: bool = False, sizes=None, seed: int = SEED) -> Reproduction:
    """Run Section 4: Tables 1-4 and the findings."""
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.continuum.averaging import vrh
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.continuum import invert

    t0 = time.perf_counter()
    printed = paper_tables.load()
    out = Reproduction()
    sizes = tuple(sizes) if sizes is not None else (QUICK_SIZES if quick else SIZES)
    out.meta = {"K_n": K_N, "K_s": K_S, "K_ns": 0.0, "G": 0.0, "seed": seed, "sizes": list(sizes),
                "quick": bool(quick), "overlap": OVERLAP}

    # ---- Table 1 and Table 4 (regular assemblies) -------------------------------------------------
    regular = {}
    for name in "ABC":
        _progress(f"assembly {name}: identification experiments (bc=paper)", quiet)
        ident = identify(paper_assembly(name), k_n=K_N, k_s=K_S, bc="paper")
        regular[name] = ident
    # the diameter the printed A values imply (A ~ d^2; ours computed at d = 1 mm, in N), per assembly
    d2 = {"A": 1.0}
    for name in "BC":
        comps = [(comp, pv) for comp, pv in paper_tables.lookup(printed, 1, name).items()
                 if comp.startswith("A_") and pv.value != 0]
        pairs = [(pv.value, 1e3 * _value_of(comp, {"A": regular[name].A})) for comp, pv in comps]
        d2[name], misfit, outliers = _fit_scale(pairs)
        d = math.sqrt(d2[name])
        ny = PAPER_ROWS[name]
        height = ny * math.sqrt(3) / 2 * d
        out.meta[f"diameter_fit_mm_{name}"] = d
        out.findings.append({
            "topic": f"diameter of assembly {name}",
            "text": (f"The paper does not state the disk diameter; A scales with d^2. One scale factor (the median "
                     f"of the printed/ours ratios of the {len(pairs)} printed non-zero A entries of {name}) gives d = {d:.4f} mm; "
                     f"{len(pairs) - len(outliers)} entries then agree within {misfit:.1%} (the printed rounding)"
                     + (f", and {', '.join(comps[k][0] for k in outliers)} do not (see below)" if outliers else "")
                     + f". Its {ny}-row unit cell is then "
                     f"{ny} (sqrt 3/2) d = {height:.4f} mm high: the printed A values of B and C are those of unit "
                     f"cells 1 mm high (d = 1/(2 sqrt 3) mm for B, 1/(3 sqrt 3) mm for C). Table 1's 'ours' A "
                     f"values of {name} use this fitted d."),
        })
    for name in "ABC":
        ident = regular[name]
        mats = {"C_M": ident.C_M, "C_m": ident.C_m, "A": ident.A * d2[name]}
        listed = paper_tables.lookup(printed, 1, name)
        for comp, pv in listed.items():
            scale = paper_tables.UNIT_FACTORS[pv.unit]
            out.rows.append(Row("1", comp, name, "unit cell", pv.value, scale * _value_of(comp, mats), pv.unit))
    out.rows.extend(_table1_unlisted(regular, printed, d2))

    # ---- Tables 2-3 (tridisperse) ------------------------------------------------------------------
    from grainmech.runtime.packing import tridisperse

    rve = {}
    for n in sizes:
        _progress(f"tridisperse N={n}: jammed packing (seed {seed}, mean overlap {OVERLAP:g})", quiet)
        asm = tridisperse(n, seed, overlap=OVERLAP)
        out.assemblies[n] = asm
        _progress(f"tridisperse N={n}: identification experiments (bc=paper)", quiet)
        ident = identify(asm, k_n=K_N, k_s=K_S, bc="paper")
        hill = {kind: vrh(getattr(ident, kind), kind).hill for kind in ("C_M", "C_m", "A")}
        inv = invert.invert_all(hill, ident.fabric)
        model = invert.model_tensors(inv, ident.fabric)
        rve[n] = (ident, hill, inv, model)
        for table, kind, unit in (("2", "C_M", "GPa"), ("2", "C_m", "GPa"), ("3", "A", "1e-5 kN")):
            scale = paper_tables.UNIT_FACTORS[unit]
            for column, mats in (("unit cell", {kind: getattr(ident, kind)}), ("RVE", {kind: hill[kind]}),
                                 ("model results", {kind: model[kind]})):
                for comp, pv in paper_tables.lookup(printed, int(table), str(n), column).items():
                    if notation.parse_component(comp)[0] != kind:
                        continue
                    out.rows.append(Row(table, comp, str(n), column, pv.value, scale * _value_of(comp, mats), unit))

    # ---- Table 4 -----------------------------------------------------------------------------------
    for name in "ABC":
        ident = regular[name]
        kinds = ("C_M",) if name == "A" else ("C_M", "C_m", "A")
        for kind in kinds:
            mat = ident.A * d2[name] if kind == "A" else getattr(ident, kind)
            fab = ident.fabric if kind != "A" else _scaled_fabric(ident.fabric, d2[name])
            res = invert.invert(mat, kind, fab)
            _table4_rows(out, name, res, printed)
    for n, (_, _, inv, _) in rve.items():
        for res in inv.values():
            _table4_rows(out, str(n), res, printed)

    out.findings.extend(_findings(out, regular, printed))
    out.findings.extend(_tridisperse_findings(out, rve, printed, seed, quiet))
    out.meta["seconds"] = time.perf_counter() - t0
    return out


def _scaled_fabric(fab, d2: float):
    """The fabric of the same assembly with every length scaled by ``sqrt(d2)``."""
    from dataclasses import replace

    return replace(fab, N_p=fab.N_p / d2, l4N_p=fab.l4N_p * d2)


def _table4_rows(out: Reproduction, assembly: str, res, printed) -> None:
    listed = paper_tables.lookup(printed, 4, assembly)
    for name, value in res.constants.items():
        pv = listed.get(name)
        note = "undetermined by the data" if name in res.undetermined else ""
        out.rows.append(Row("4", name, assembly, "inverted", None if pv is None else pv.value,
                            None if not np.isfinite(value) else float(value), "kN/mm", note=note))


def _table1_unlisted(regular, printed, d2) -> list[Row]:
    """Components Table 1 covers by 'otherwise 0.0' that are not zero in ours (A of B and C)."""
    rows = []
    for name in "BC":
        listed = paper_tables.lookup(printed, 1, name)
        A = 1e3 * regular[name].A * d2[name]
        for comp, val in _entries("A", A):
            if comp in listed or abs(val) < 1e-9 * np.abs(A).max():
                continue
            rows.append(Row("1", comp, name, "unit cell", 0.0, val, "N",
                            note="printed as 'otherwise 0.0'"))
    return rows


def _tridisperse_findings(out: Reproduction, rve: dict, printed, seed: int, quiet: bool) -> list[dict]:
    """Why Tables 2-4 differ: the packing protocol (compression) and the randomness of the assemblies."""
    from grainmech.runtime.continuum.averaging import vrh
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.packing import packing_diagnostics, tridisperse

    f = []
    for n, (ident, hill, _, _) in rve.items():
        pv = paper_tables.lookup(printed, 2, str(n), "RVE").get("C^M_11")
        if pv is None:
            continue
        _progress(f"tridisperse N={n}: packing at the jamming onset for comparison", quiet)
        onset = tridisperse(n, seed, overlap=ONSET_OVERLAP)
        o = identify(onset, k_n=K_N, k_s=K_S, bc="paper", tensors=("C_M",))
        o_hill = vrh(o.C_M, "C_M").hill[0, 0]
        coef = (3 * K_N + K_S) / 8  # eq. (35): C_11 = l^2 N_p (3 K_n + K_s) / 8, the affine (Voigt) value
        z_used = packing_diagnostics(out.assemblies[n]).z
        z_onset = packing_diagnostics(onset).z
        f.append({"topic": f"Tables 2-4, tridisperse N = {n}: packing protocol",
                  "text": (f"The paper does not describe how its packings were made. At the jamming onset (mean "
                           f"overlap {ONSET_OVERLAP:g}, z = {z_onset:.2f}) our packing has l^2 N_p = "
                           f"{o.fabric.l2N_p:.3f}, an affine (Voigt) C^M_11 = {coef * o.fabric.l2N_p:.2f} GPa and an "
                           f"RVE C^M_11 = {o_hill:.2f} GPa: below the paper's {pv.value} GPa, which needs "
                           f"l^2 N_p >= {pv.value / coef:.3f} even without relaxation. The tables therefore use "
                           f"packings compressed to a mean overlap of {OVERLAP:g} (z = {z_used:.2f}, l^2 N_p = "
                           f"{ident.fabric.l2N_p:.3f}), whose RVE C^M_11 = {hill['C_M'][0, 0]:.2f} GPa; the other "
                           f"components are not fitted. Our assemblies are new random packings, so the rest of "
                           f"the difference is the randomness of the assemblies.")})
    t4 = {(r.component, r.assembly): r for r in out.table("4")}
    ratios = {name: [t4[(name, str(n))].ours / t4[(name, str(n))].paper for n in sorted(rve)
                     if (name, str(n)) in t4 and t4[(name, str(n))].paper and t4[(name, str(n))].ours is not None]
              for name in ("K_n^M", "K_s^M", "K_n^m", "K_s^m", "K_n^g", "K_s^g")}
    if ratios["K_n^g"]:
        fmt = lambda v: ", ".join(f"{x:.2f}" for x in v)  # noqa: E731
        f.append({"topic": "Table 4, tridisperse: second-gradient constants",
                  "text": (f"Ours / paper for N = {', '.join(str(n) for n in sorted(rve))}: K_n^M {fmt(ratios['K_n^M'])}, "
                           f"K_s^M {fmt(ratios['K_s^M'])}, K_n^m {fmt(ratios['K_n^m'])}, K_s^m {fmt(ratios['K_s^m'])}, "
                           f"but K_n^g {fmt(ratios['K_n^g'])} and K_s^g {fmt(ratios['K_s^g'])}. The K^g ratios are "
                           f"of the order of the factor 4 between eq. (37)'s printed prefactor (1/16) l^4 N_p and "
                           f"eq. (31a)'s (l^4 N_p/4)(1/16): an inversion with the printed prefactor returns "
                           f"constants 4 times smaller than ours. That, the fabric l^4 N_p the paper does not "
                           f"print, and the boundary-layer nature of A (below) are the candidates; the data "
                           f"cannot separate them.")})
    sizes = sorted(rve)
    if len(sizes) >= 2:
        ours = [rve[n][1]["A"][0, 0] for n in sizes]
        paper = [paper_tables.lookup(printed, 3, str(n), "RVE")["A_111111"].value for n in sizes]
        slope = lambda y: float(np.polyfit(np.log(sizes), np.log(np.abs(y)), 1)[0])  # noqa: E731
        f.append({"topic": "Table 3, A against the number of grains",
                  "text": (f"The RVE A_111111 falls with the assembly size in both: as N^{slope(paper):.2f} in the "
                           f"paper ({', '.join(f'{p:g}' for p in paper)} x 1e-5 kN for N = "
                           f"{', '.join(map(str, sizes))}) and as N^{slope(ours):.2f} in ours "
                           f"({', '.join(f'{1e5 * o:.1f}' for o in ours)}). In the experiment of eq. (27) only the "
                           f"grains next to the boundary band are moved, so A measures a boundary layer: its energy "
                           f"grows with the cell's perimeter while the volume grows with its area, which alone "
                           f"gives N^-0.5. A from this protocol is therefore not a size-independent material "
                           f"constant; the paper's steeper fall is not explained by its text.")})
    return f


def _findings(out: Reproduction, regular, printed) -> list[dict]:
    f = []
    # Table 1 C^M of A against eq. (35)
    t1 = [r for r in out.table("1") if r.component.startswith("C^")]
    worst = max(t1, key=lambda r: abs(r.abs_diff))
    f.append({"topic": "Table 1, C^M and C^m",
              "text": (f"{len(t1)} printed C^M/C^m values of A, B, C: largest difference "
                       f"{worst.abs_diff:+.3f} GPa at {worst.component} of {worst.assembly} "
                       f"(paper {worst.paper}, ours {worst.ours:.3f}); the table prints one decimal.")})
    # Table 4 regular: implied fabric
    for name in "ABC":
        ours = {r.component: r for r in out.table("4") if r.assembly == name}
        kn = ours.get("K_n^M")
        if kn is not None and kn.paper:
            ratio = kn.ours / kn.paper
            l2 = regular[name].fabric.l2N_p
            f.append({"topic": f"Table 4, K^M of {name}",
                      "text": (f"Paper K_n^M = {kn.paper}, ours {kn.ours:.3f} kN/mm with the measured "
                               f"l^2 N_p = {l2:.4f}. The printed C^M of Table 1 and eq. (35) give the paper's value "
                               f"only with l^2 N_p = {l2 * ratio:.4f} ({ratio:.4f} x ours): the paper's fabric "
                               f"measure is not stated, and this ratio is what it implies.")})
    # Table 2 model results of C^m_12 equal C^M_12
    t2 = [r for r in out.rows if r.table == "2"]
    pm = {(r.component, r.assembly, r.column): r.paper for r in t2}
    copies = [a for a in {r.assembly for r in t2}
              if pm.get(("C^m_12", a, "model results")) == pm.get(("C^M_12", a, "model results"))]
    if copies:
        f.append({"topic": "Table 2, model results of C^m_12",
                  "text": ("The printed 'model results' of C^m_12 (2.8, 3.1, 3.0 GPa) repeat those of C^M_12 while "
                           "the unit cell and RVE columns print 0.1-0.2 GPa: a copy error in the paper's Table 2 "
                           f"(assemblies {', '.join(sorted(copies, key=int))}).")})
    t1A = {(r.component, r.assembly): r for r in out.table("1") if r.component.startswith("A_")}
    for (comp, asm), r in sorted(t1A.items()):
        if r.note or r.rel_diff is None or abs(r.rel_diff) <= 0.05:
            continue
        other = "B" if asm == "C" else "C"
        twin = t1A.get((comp, other))
        why = (f" The printed value equals the one printed for {other} ({twin.paper}), and ours for {asm} agrees "
               f"with every other entry of {asm} at the same diameter: a copy error in Table 1."
               if twin is not None and twin.paper == r.paper else "")
        f.append({"topic": f"Table 1, {comp} of {asm}",
                  "text": f"Paper {r.paper} N, ours {r.ours:.2f} N ({r.rel_diff:+.1%}).{why}"})
    unlisted = [r for r in out.table("1") if r.note.startswith("printed as")]
    if unlisted:
        big = max(unlisted, key=lambda r: abs(r.ours))
        f.append({"topic": "Table 1, 'otherwise 0.0'",
                  "text": (f"{len(unlisted)} A components of B/C that Table 1 covers by 'otherwise 0.0' are not zero "
                           f"in ours (largest {big.component} of {big.assembly}: {big.ours:.2f} N). Many are the "
                           "duplicates 121 = 112 and 221 = 212 that the experiments of eq. (27) must produce, "
                           "since J = l l / 2 is symmetric; Table 1 lists one of each pair.")})
    return f


# ---- writing ---------------------------------------------------------------------------------------

TABLE_TITLES = {
    "1": "Table 1: regular unit cells A, B, C (C in GPa, A in N)",
    "2": "Table 2: tridisperse assemblies, C^M and C^m (GPa)",
    "3": "Table 3: tridisperse assemblies, A (1e-5 kN)",
    "4": "Table 4: inverted grain-pair constants (kN/mm)",
}


def _fmt(x, digits=4):
    if x is None:
        return ""
    if isinstance(x, float) and not np.isfinite(x):
        return "nan"
    return f"{x:.{digits}g}"


def table_markdown(rep: Reproduction, name: str) -> str:
    lines = [f"## {TABLE_TITLES[name]}", "",
             "| component | assembly | column | paper | ours | difference | rel. difference | note |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rep.table(name):
        rel = "" if r.rel_diff is None else f"{r.rel_diff:+.1%}"
        lines.append(f"| {r.component} | {r.assembly} | {r.column} | {_fmt(r.paper)} | {_fmt(r.ours)} | "
                     f"{_fmt(r.abs_diff, 3)} | {rel} | {r.note} |")
    return "\n".join(lines) + "\n"


def table_csv(rep: Reproduction, name: str) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["component", "assembly", "column", "paper", "ours", "abs_diff", "rel_diff", "unit", "note"])
    for r in rep.table(name):
        w.writerow([r.component, r.assembly, r.column, "" if r.paper is None else r.paper,
                    "" if r.ours is None else repr(r.ours), "" if r.abs_diff is None else repr(r.abs_diff),
                    "" if r.rel_diff is None else repr(r.rel_diff), r.unit, r.note])
    return buf.getvalue()


def findings_markdown(rep: Reproduction, appendix_findings: list[str] | None = None) -> str:
    lines = ["## Findings: where our results and the paper differ, and why", ""]
    for k, f in enumerate(rep.findings, 1):
        lines.append(f"{k}. **{f['topic']}.** {f['text']}")
    if appendix_findings:
        lines += ["", "### The appendix matrices (`grainmech check-appendix`)", ""]
        lines += [f"- {t}" for t in appendix_findings]
    return "\n".join(lines) + "\n"


def write_figures(rep: Reproduction, folder) -> str:
    """Figures like the paper's 3 and 4 (assemblies) and paper-vs-ours scatter plots.

    Returns a note for the report (what was drawn, or why nothing was).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return "Figures skipped: matplotlib is not installed (pip install 'grainmech[plot]')."
    from pathlib import Path

    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.cli.plot import plot_assembly
    from grainmech.runtime.packing import tridisperse

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.5))
    for ax, name in zip(axes, "ABC"):
        plot_assembly(paper_assembly(name, repeat=(2, 2)), ax=ax)
        ax.set_title(f"assembly {name} (2x2 unit cells)")
    fig.tight_layout()
    fig.savefig(folder / "figure3_regular_assemblies.png", dpi=110)
    plt.close(fig)

    sizes = rep.meta["sizes"]
    fig, axes = plt.subplots(1, len(sizes), figsize=(4.5 * len(sizes), 4.5), squeeze=False)
    for ax, n in zip(axes[0], sizes):
        asm = rep.assemblies.get(n) or tridisperse(n, rep.meta["seed"])
        plot_assembly(asm, ax=ax)
        ax.set_title(f"tridisperse N = {n}")
    fig.tight_layout()
    fig.savefig(folder / "figure4_tridisperse_assemblies.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 4, figsize=(18, 4.5))
    for ax, name in zip(axes, ("1", "2", "3", "4")):
        rows = [r for r in rep.table(name) if r.paper is not None and r.ours is not None]
        p = np.array([r.paper for r in rows])
        o = np.array([r.ours for r in rows])
        ax.scatter(p, o, s=12)
        lo, hi = (min(p.min(), o.min()), max(p.max(), o.max())) if rows else (0, 1)
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
        ax.set_xlabel("paper")
        ax.set_ylabel("ours")
        ax.set_title(TABLE_TITLES[name].split(":")[0])
    fig.tight_layout()
    fig.savefig(folder / "paper_vs_ours.png", dpi=110)
    plt.close(fig)
    return "Figures: figures/figure3_regular_assemblies.png, figures/figure4_tridisperse_assemblies.png, figures/paper_vs_ours.png."
