"""The report as Markdown and CSV: tables grouped by tensor, in the paper's units, notes written once.

Every table set beside the paper is in the paper's printed unit, named in its header (the JSON
keeps the runtime units, :mod:`.rows`).  Within a table the rows are grouped by tensor (C^M,
C^m, A; K^M, K^m, K^g, G), never interleaved.  A note that applies to several rows is written once
under the table and referenced by a letter.  Near-zero entries show the absolute difference
only (:data:`.rows.NEAR_ZERO`).
"""

from __future__ import annotations

import csv
import io
import math

from grainmech.runtime.report.rows import NEAR_ZERO, TENSOR_ORDER, Reproduction, Row

TABLE_TITLES = {
    "1": "Table 1: regular unit cells A, B, C",
    "2": "Table 2: tridisperse assemblies, C^M and C^m",
    "3": "Table 3: tridisperse assemblies, A",
    "4": "Table 4: inverted grain-pair constants",
}
TRANSCRIPTION = ("The paper's values are those of its text as transcribed (`derive/data/paper_tables.csv`, "
                 "typos included).")
NEAR_ZERO_NOTE = (f"Entries that the paper prints as 0, or where either side is below {NEAR_ZERO:.0%} of the largest "
                  "printed value of the same tensor and column, show the absolute difference only: a relative "
                  "difference there measures the printed rounding, not the agreement.")


#: a value below this fraction of the largest entry of its tensor is round-off: printed as 0 in the tables
ROUND_OFF = 1e-12


def _fmt(x, digits: int = 4, scale: float = 0.0) -> str:
    if x is None:
        return ""
    if isinstance(x, float) and not math.isfinite(x):
        return "nan"
    if scale > 0 and abs(x) <= ROUND_OFF * scale:
        return "0"
    return f"{x:.{digits}g}"


def _groups(rows: list[Row]) -> list[tuple[str, list[Row]]]:
    by: dict[str, list[Row]] = {}
    for r in rows:
        by.setdefault(r.tensor, []).append(r)
    return [(t, by[t]) for t in TENSOR_ORDER if t in by]


#: one order of the grain-pair constants in every table (Table 4's, the closed forms' arguments)
CONSTANT_ORDER = ("K_n", "K_s", "K_ns", "G", "G_t")


def _constant_rank(component: str) -> int:
    base = component.split("^")[0]
    return CONSTANT_ORDER.index(base) if base in CONSTANT_ORDER else len(CONSTANT_ORDER)


def _order(rows: list[Row]) -> list[Row]:
    """Within a tensor: by assembly, then column, then (Table 4) the constants in :data:`CONSTANT_ORDER`;
    otherwise in the order they were computed (a packing's constants come back from the store in the
    order of its canonical JSON, alphabetical, which would differ from the lattices')."""
    asm = list(dict.fromkeys(r.assembly for r in rows))
    col = list(dict.fromkeys(r.column for r in rows))
    return sorted(rows, key=lambda r: (asm.index(r.assembly), col.index(r.column),
                                       _constant_rank(r.component) if r.table == "4" else 0))


def _scatter_cells(r: Row) -> tuple[str, str]:
    """``mean +- CI half-width (n)`` and the verdict with the prediction half-width, printed units."""
    sc = r.scatter
    if sc is None:
        return "", ""
    if sc["half_width"] is None:
        return f"{_fmt(r.printed(sc['mean']))} (n = 1)", ""
    mean = f"{_fmt(r.printed(sc['mean']))} +- {_fmt(r.printed(sc['half_width']), 2)} ({sc['n']})"
    verdict = "zero by symmetry" if sc.get("zero") else "" if sc["verdict"] is None else f"{sc['verdict']} (+-{_fmt(r.printed(sc['prediction_half_width']), 2)})"
    return mean, verdict


def scatter_note(rep: Reproduction) -> str:
    seeds = rep.meta.get("seeds") or [rep.meta.get("seed")]
    return (f"'ours' is the packing of seed {rep.meta['seed']}; 'mean +- 95 % CI (n)' is the mean over the n seeds "
            f"{seeds[0]}-{seeds[-1]} with the half-width of its 95 % Student-t confidence interval; 'scatter' "
            "says whether the paper's value (one packing of its own) lies within the 95 % prediction interval of "
            "one packing, mean +- the half-width given (t s sqrt(1 + 1/n), widened by half a unit of the printed "
            "digit), or outside it.")


def table_markdown(rep: Reproduction, name: str) -> str:
    rows = rep.table(name)
    lines = [f"## {TABLE_TITLES[name]}", ""]
    seeded = any(r.scatter is not None for r in rows)
    if seeded:
        lines += [scatter_note(rep), ""]
    lines += [f"Values below {ROUND_OFF:g} of the largest entry of their tensor (the same assembly and column) are "
              "round-off and printed as 0; the CSV keeps them as computed.", ""]
    notes: dict[str, str] = {}
    for tensor, group in _groups(rows):
        unit = group[0].paper_unit
        scale: dict = {}
        for r in group:
            if r.ours is not None:
                scale[(r.assembly, r.column)] = max(scale.get((r.assembly, r.column), 0.0), abs(r.printed(r.ours)))
        extra = f" mean +- 95 % CI (n) [{unit}] | scatter [{unit}] |" if seeded else ""
        lines += [f"### {tensor} [{unit}]", ""]
        if name == "1" and tensor == "A" and any(f"diameter_fit_mm_{a}" in rep.meta for a in "BC"):
            # A scales with d^2 and the paper states no diameter: say at which one 'ours' is
            fits = ", ".join(f"{a} at d = {rep.meta[f'diameter_fit_mm_{a}']:.4g} mm" for a in "BC"
                             if f"diameter_fit_mm_{a}" in rep.meta)
            lines += [f"'ours' of {fits}: the disk diameters the printed A implies (A scales with d^2 and the "
                      "paper states no diameter; the findings on the diameter).", ""]
        lines += [f"| component | assembly | column | paper [{unit}] | ours [{unit}] | difference [{unit}] | "
                  "rel. difference |" + extra + " note |",
                  "|---|---|---|---|---|---|---|" + ("---|---|" if seeded else "") + "---|"]
        for r in _order(group):
            mark = ""
            if r.note:
                mark = notes.setdefault(r.note, "abcdefghijklmnopqrstuvwxyz"[len(notes)])
            rel = "" if r.rel_diff is None else f"{r.rel_diff:+.1%}"
            cells = " {} | {} |".format(*_scatter_cells(r)) if seeded else ""
            s = scale.get((r.assembly, r.column), 0.0)
            lines.append(f"| {r.component} | {r.assembly} | {r.column} | {_fmt(r.printed(r.paper))} | "
                         f"{_fmt(r.printed(r.ours), scale=s)} | {_fmt(r.printed(r.abs_diff), 3, scale=s)} | {rel} |{cells} "
                         f"{f'({mark})' if mark else ''} |")
        lines.append("")
    for text, mark in notes.items():
        lines.append(f"({mark}) {text}.")
    if notes:
        lines.append("")
    return "\n".join(lines)


def table_csv(rep: Reproduction, name: str) -> str:
    """The table in the paper's units (the column ``unit`` names it), grouped by tensor; the seeds'
    columns (mean, CI half-width, n, prediction half-width, verdict) are empty where no seeds were run."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["tensor", "component", "assembly", "column", "paper", "ours", "abs_diff", "rel_diff", "unit",
                "mean", "ci_half_width", "n_seeds", "prediction_half_width", "scatter", "note"])
    num = lambda r, v: "" if v is None else repr(r.printed(v))  # noqa: E731
    for tensor, group in _groups(rep.table(name)):
        for r in _order(group):
            sc = r.scatter or {}
            w.writerow([tensor, r.component, r.assembly, r.column, num(r, r.paper), num(r, r.ours),
                        num(r, r.abs_diff), "" if r.rel_diff is None else repr(r.rel_diff), r.paper_unit,
                        num(r, sc.get("mean")), num(r, sc.get("half_width")), sc.get("n", ""),
                        num(r, sc.get("prediction_half_width")), sc.get("verdict") or "", r.note])
    return buf.getvalue()


#: abbreviations after which a full stop does not end a sentence
_ABBREVIATIONS = ("eq.", "eqs.", "e.g.", "i.e.", "fig.", "sec.", "cf.", "vs.", "al.")   # in any case


def sentences(text: str) -> list[str]:
    """``text`` split into its sentences (a full stop, then a space and a capital letter or a symbol that
    starts a sentence here: ``K_n``, ``A_``, ``C^M``), never after an abbreviation of :data:`_ABBREVIATIONS`."""
    import re

    out, start = [], 0
    for m in re.finditer(r"\.\s+(?=[A-Z(])", text):
        head = text[start:m.start() + 1]
        if head.split()[-1].lower() in _ABBREVIATIONS:
            continue
        out.append(head.strip())
        start = m.end()
    tail = text[start:].strip()
    return out + ([tail] if tail else [])


def finding_lines(k: int, f: dict) -> list[str]:
    """One finding as a reader takes it in: its headline (topic and first sentence), the rest of its
    sentences as a list, and its table (``f["table"]``: header and rows) if it has one."""
    first, *rest = sentences(f["text"]) or [""]
    lines = [f"{k}. **{f['topic']}.** {first}"]
    lines += [f"   - {s}" for s in rest]
    table = f.get("table")
    if table:
        header, rows = table
        lines += ["", "   | " + " | ".join(header) + " |", "   |" + "---|" * len(header)]
        lines += ["   | " + " | ".join(str(c) for c in row) + " |" for row in rows]
        lines.append("")
    return lines


def findings_markdown(rep: Reproduction, appendix_findings: list[str] | None = None) -> str:
    lines = ["## Findings: where our results and the paper differ, and why", ""]
    for k, f in enumerate(rep.findings, 1):
        lines += finding_lines(k, f)
    if appendix_findings:
        lines += ["", "### The appendix matrices (`grainmech check-appendix`)", ""]
        for text in appendix_findings:      # each a headline sentence, the rest of it as a list under it
            first, *rest = sentences(text) or [""]
            lines += [f"- {first}"] + [f"  - {s}" for s in rest]
    return "\n".join(lines) + "\n"


def claims_markdown(rep: Reproduction) -> str:
    lines = ["## The paper's statements, checked", "",
             "Statements of the paper's text (Sections 3.2-5) that can be computed, with the paper's own numbers "
             "and ours.", "",
             "| where | the paper says | checked | paper's numbers | ours | verdict |", "|---|---|---|---|---|---|"]
    for c in rep.claims:
        cells = [c["where"], c["claim"], c["check"] + (f". {c['note']}" if c.get("note") else ""), c["paper"],
                 c["ours"], c["verdict"]]
        lines.append("| " + " | ".join(str(x).replace("|", "/") for x in cells) + " |")
    return "\n".join(lines) + "\n"


def _seeds_text(m: dict) -> str:
    s = m.get("seeds") or [m["seed"]]
    return f"{s[0]}" if len(s) == 1 else f"{s[0]}-{s[-1]} ({len(s)} per size)"


def _store_text(m: dict) -> str:
    e = m.get("ensemble")
    if not e:
        return ""
    c = e["counts"]
    return (f"; {c['members']} ensemble members, {c['ran']} computed by this run, {c['skipped']} found in the "
            f"results store, {c['failed']} failed")


def header(rep: Reproduction, k_n: float) -> str:
    m = rep.meta
    return "\n".join([
        "# grainmech reproduction of Misra & Poorsolhjouy (2015), Section 4", "",
        f"K_n = 2 K_s = {k_n} kN/mm, K_ns = G = 0; tridisperse sizes {m['sizes']}, seeds {_seeds_text(m)} (the "
        f"'ours' column: seed {m['seed']}), mean contact overlap {m['overlap']:g}; run time {m['seconds']:.1f} s"
        + _store_text(m) + ".", "",
        f"Units: each table is in the paper's printed units, named in its headers (C in GPa; Table 1's A in N; "
        f"Table 3 in 1e-5 kN; K in kN/mm; G in N mm); `report.json` keeps the runtime units (GPa, kN, kN/mm, "
        f"kN mm). {TRANSCRIPTION} {NEAR_ZERO_NOTE}", ""])
