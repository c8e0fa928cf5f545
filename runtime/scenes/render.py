"""Rendering of a scene's results: ``results.json``, ``results.md``, ``results.csv``.

Everything is rendered in memory before anything is written.

One policy for non-finite numbers in every JSON a scene writes: a computed tensor is never NaN
or inf (``execute.check_finite`` raises before rendering); ``null`` appears only where the
schema gives it a meaning (an undetermined inverted constant, listed in ``undetermined``; the
condition number of a rank-deficient design, flagged ``rank_deficient``); any other non-finite
number reaching :func:`jsonable` is an error naming its key, never written.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from grainmech import strict_json

def _labels(kind: str, dim: int = 2) -> tuple[tuple[str, ...], str]:
    """Component labels of the matrix form of ``kind`` (conventions; ``dim = 3``: ``derive/notation_3d``)."""
    if dim == 3:
        from grainmech.derive import notation_3d as notation
    else:
        from grainmech.derive import notation

    return {"C_M": (notation.LABELS_M, "GPa"), "C_m": (notation.LABELS_m, "GPa"), "A": (notation.LABELS_A, "kN")}[kind]


def matrix_doc(kind: str, M) -> dict:
    """The matrix with its labels and unit; a 6x6 C_M, 9x9 C_m or 27x27 A is labelled in 3-D."""
    M = np.asarray(M, dtype=float)
    from grainmech.derive import notation_3d

    labels, unit = _labels(kind, 3 if M.shape == notation_3d.MATRIX_SHAPES[kind] else 2)
    return {"matrix": np.asarray(M, dtype=float).tolist(), "labels": list(labels), "unit": unit}


def jsonable(x, where: str = "results"):
    """``x`` with numpy types made plain; a non-finite float is a NonFiniteResultError naming ``where``."""
    if isinstance(x, dict):
        return {k: jsonable(v, f"{where}.{k}") for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v, f"{where}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        if not math.isfinite(v):
            from grainmech.errors import NonFiniteResultError

            raise NonFiniteResultError(f"{where} is {v}: a non-finite number is never written as data")
        return v
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    return x


# ----------------------------------------------------------------------------- outputs

def _tables(result: dict):
    """Rows (source, tensor, component, value, unit) of every matrix in the results."""
    rows = []

    def add(source, kind, doc):
        M = np.asarray(doc["matrix"])
        for i, a in enumerate(doc["labels"]):
            for j, b in enumerate(doc["labels"]):
                if j >= i:
                    comp = f"{kind}_{a}{b}" if kind == "A" else f"{kind}_{i + 1}{j + 1}"
                    rows.append((source, kind, comp, float(M[i, j]), doc["unit"]))

    for kind, doc in result.get("closed_form", {}).items():
        add("closed_form", kind, doc)
    for kind, doc in result.get("identified", {}).items():
        add("identified", kind, doc)
    for kind, avg in result.get("average", {}).items():
        for which in ("voigt", "reuss", "hill"):
            add(which, kind, avg[which])
    for kind, inv in result.get("inversion", {}).items():
        add("model", kind, inv["model"])
    return rows


def render_csv(result: dict) -> str:
    import csv
    import io

    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(["source", "tensor", "component", "value", "unit"])
    for r in _tables(result):
        wr.writerow([r[0], r[1], r[2], repr(r[3]), r[4]])
    for kind, inv in result.get("inversion", {}).items():
        for name, v in inv["constants"].items():
            unit = "kN mm" if name in ("G", "G_t") else "kN/mm"
            wr.writerow(["inversion", kind, name, "" if v is None else repr(float(v)), unit])
    disp = result.get("dispersion")
    if disp:
        # one row per branch and wave vector: source, direction, "k=<|k|> branch <i>", omega, unit
        for d in disp["directions"]:
            for kk, om in zip(d["k_mm"], d["omega_rad_s"]):
                for i, w in enumerate(om):
                    wr.writerow(["dispersion", direction_label(d), f"k={kk!r}/mm branch {i + 1}",
                                 repr(float(w)), "rad/s"])
        lw = disp.get("long_wave")
        for a, cs, ds in zip(_lw_directions(lw), lw["c"], lw["d"]) if lw else ():
            for i in range(len(cs)):
                name = f"branch {i + 1}" if "branches" not in lw else f"branch {lw['branches'][i]}"
                wr.writerow(["long_wave", a, f"c {name}", repr(float(cs[i])), "GPa"])
                wr.writerow(["long_wave", a, f"d {name}", repr(float(ds[i])), "kN"])
        for m, rows in (disp.get("continua") or {}).get("models", {}).items():
            for row in rows:
                for v in row["validity"] or ():
                    wl = v["wavelength_in_diameters"]
                    wr.writerow(["continua", direction_label(row), f"{m} {100 * v['tol']:g} % wavelength",
                                 "" if wl is None else repr(float(wl)), "mean diameters"])
    return buf.getvalue()


def direction_label(entry: dict) -> str:
    """A dispersion direction in words: ``0 deg`` (disks, ``direction_deg``) or ``[1, 0, 0]`` (spheres, a vector)."""
    if "direction_deg" in entry:
        return f"{entry['direction_deg']:g} deg"
    return "[" + ", ".join(f"{x:g}" for x in entry["direction"]) + "]"


def _lw_directions(lw: dict) -> list[str]:
    """The long-wave directions of a dispersion document in words (:func:`direction_label`)."""
    if "directions_deg" in lw:
        return [f"{a:g} deg" for a in lw["directions_deg"]]
    return [direction_label({"direction": v}) for v in lw["directions"]]


def _md_dispersion(disp: dict) -> list[str]:
    out = [f"## Dispersion (Bloch waves, docs/dispersion.md)", "",
           f"Grain density {disp['rho_kg_m3']:g} kg/m^3 (mean density of the load-bearing grains "
           f"{disp['rho_bar_kg_m3']:.6g} kg/m^3); k in 1/mm, omega in rad/s; {disp['n_dofs']} DOFs.", ""]
    lw = disp.get("long_wave")
    if lw:
        which = (f"acoustic branches {', '.join(lw['branches'])}: {lw['labelling']}" if "branches" in lw
                 else "acoustic branches")
        out += [f"Long waves, rho_bar omega^2 = c k^2 + d k^4 ({which}):", "",
                f"| direction{'' if 'branches' in lw else ' (deg)'} | c (GPa) | d (kN) |", "|---|---|---|"]
        dirs = _lw_directions(lw) if "branches" in lw else [f"{a:g}" for a in lw["directions_deg"]]
        for a, cs, ds in zip(dirs, lw["c"], lw["d"]):
            out.append(f"| {a} | {', '.join(f'{x:.6g}' for x in cs)} | {', '.join(f'{x:.6g}' for x in ds)} |")
        out.append("")
    cont = disp.get("continua")
    if cont:
        out += ["Continua beside the branches (wavelength in mean diameters down to which each follows the acoustic "
                "branches within 1 % / 5 %; docs/dispersion.md):", "",
                "| model | direction | stable | 1 % / 5 % |", "|---|---|---|---|"]
        for m, rows in cont["models"].items():
            for row in rows:
                if row["validity"] is None:
                    why = row.get("refused") or row.get("null", "")
                    out.append(f"| {m} | {direction_label(row)} | {row['stable']} | - ({why}) |")
                    continue
                vals = " / ".join("-" if v["wavelength_in_diameters"] is None else f"{v['wavelength_in_diameters']:.3g}"
                                  for v in row["validity"])
                out.append(f"| {m} | {direction_label(row)} | {row['stable']} | {vals} |")
        out.append("")
    for d in disp["directions"]:
        nb = len(d["labels"])
        out += [f"Direction {direction_label(d)} ({d['method']}; branches: {', '.join(d['labels'])}):", "",
                "| k (1/mm) | " + " | ".join(f"omega {i + 1}" for i in range(nb)) + " |",
                "|---" * (nb + 1) + "|"]
        for kk, om in zip(d["k_mm"], d["omega_rad_s"]):
            out.append(f"| {kk:.6g} | " + " | ".join(f"{w:.6g}" for w in om) + " |")
        out.append("")
    return out


def _md_matrix(doc: dict) -> list[str]:
    labels = doc["labels"]
    lines = ["| | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for lab, row in zip(labels, doc["matrix"]):
        lines.append(f"| **{lab}** | " + " | ".join(f"{v:.6g}" for v in row) + " |")
    return lines


def render_markdown(result: dict) -> str:
    out = [f"# Scene {result['scene']}", ""]
    if result.get("description"):
        out += [result["description"], ""]
    c = result["contacts"]
    three = result.get("dim") == 3
    kc = (f"K_n = {c['k_n']:g}, K_s = {c['k_s']:g} kN/mm, G = {c['G']:g}, G_t = {c['G_t']:g} kN mm (spheres)"
          if three else f"K_n = {c['k_n']:g}, K_s = {c['k_s']:g}, K_ns = {c['k_ns']:g} kN/mm, G = {c['G']:g} kN mm")
    orders = ("(C^M 6x6 over (11, 22, 33, 23, 13, 12) with strain (e11, e22, e33, 2 e23, 2 e13, 2 e12); C^m 9x9 "
              "over (11, 22, 33, 23, 13, 12, 32, 31, 21); A 27x27, rows (ijk), columns (lmn), 111..333)" if three else
              "(C^M over (11, 22, 12) with strain (e11, e22, 2 e12); C^m over (11, 22, 12, 21); A rows (ijk), "
              "columns (lmn))")
    out += [f"- file: `{result['file']}`", f"- contacts: {kc}",
            f"- density: {result['density']['kind']} ({result['density'].get('module', '')})",
            f"- fabric: l^2 N_p = {result['fabric']['l2N_p']:.6g}, l^4 N_p = {result['fabric']['l4N_p']:.6g}",
            f"- run time {result['seconds']:.3f} s; grainmech {result['grainmech_version']}", "",
            f"Units: C in GPa, A in kN; orders of the conventions {orders}.", ""]
    for title, key in (("Closed forms (eqs. 29-31)", "closed_form"), ("Identified (Section 3.2)", "identified")):
        for kind, doc in result.get(key, {}).items():
            out += [f"## {title}: {kind} [{doc['unit']}]", ""] + _md_matrix(doc) + [""]
    for kind, avg in result.get("average", {}).items():
        out += [f"## Hill average (Section 4.2): {kind} [{avg['hill']['unit']}]", ""] + _md_matrix(avg["hill"])
        out += ["", f"Voigt and Reuss in the JSON and CSV. {avg['note']}", ""]
    if result.get("inversion"):
        out += [f"## Grain-pair constants (Section 4.3), from the {result['inversion_source']} tensors", "",
                "| tensor | constants | rel. residual | cond | undetermined |", "|---|---|---|---|---|"]
        for kind, inv in result["inversion"].items():
            cs = ", ".join(f"{k} = {'n/a' if v is None else f'{v:.6g}'}" for k, v in inv["constants"].items())
            out.append(f"| {kind} | {cs} | {inv['rel_residual']:.2e} | {inv['cond']} | "
                       f"{', '.join(inv['undetermined']) or '-'} |")
        out.append("")
    if result.get("dispersion"):
        out += _md_dispersion(result["dispersion"])
    out += ["## Plan as executed", "", "| step | status | reason | seconds |", "|---|---|---|---|"]
    for st in result["plan"]:
        sec = "" if st["seconds"] is None else f"{st['seconds']:.4f}"
        out.append(f"| {st['name']} | {st['status']} | {st['reason']} | {sec} |")
    return "\n".join(out) + "\n"


def render_outputs(result: dict, formats) -> dict[str, str]:
    """``{file name: text}`` of the requested formats (results.json, results.md, results.csv)."""
    texts = {}
    if "json" in formats:
        texts["results.json"] = strict_json.dumps(jsonable(result), indent=1) + "\n"
    if "md" in formats:
        texts["results.md"] = render_markdown(result)
    if "csv" in formats:
        texts["results.csv"] = render_csv(result)
    return texts


def _write_text(fh, text: str) -> None:
    """Write ``text`` in chunks (a seam for tests that simulate a failure mid-write)."""
    for i in range(0, len(text), 65536):
        fh.write(text[i:i + 65536])


def write_atomic(path: Path, text: str) -> None:
    """Write through a temporary file in the same folder, then ``os.replace`` (never half a file)."""
    from grainmech.atomic import atomic_write

    # _write_text is looked up at call time: tests replace it to simulate a failure mid-write
    atomic_write(path, lambda fh: _write_text(fh, text), "w", encoding="utf-8", newline="\n")
