"""The outputs of an ensemble: ``ensemble.json``, ``ensemble.md``, ``ensemble.csv``, ``convergence.png``.

* ``ensemble.json``: the document of :func:`grainmech.runtime.ensembles.run.collect` (members
  with status, error, whether this run computed them; per sweep point the statistics of every
  quantity; the convergence fits).
* ``ensemble.csv``: one row per (sweep point, quantity): the point's values, n, mean, std, sem,
  the 95 % interval and its half-width.
* ``ensemble.md``: members, then per point the Hill averages and inverted constants as
  mean +- half-width, then the N at which each half-width falls below 1 %.
* ``convergence.png`` (only when ``assembly.n_grains`` is swept and matplotlib is installed): mean
  and 95 % band against N on a log axis for the leading components.
* ``ensemble.md``'s laws section opens, per group, with the study's verdict
  (:mod:`grainmech.runtime.ensembles.verdict`): whether the gradient constant converges, the speeds,
  which continua stay meaningful and, when ``d`` does not converge, the spectral peaks and widths of the
  largest cell.
* ``laws.png`` (when the document has laws, :func:`grainmech.runtime.ensembles.run.laws_table`):
  the long-wave ``d`` against the cell size ``L`` with its 95 % band and the fitted laws, and the
  damping ``Gamma(k)`` on log axes with its fitted laws.

Each file is rendered in memory and written atomically (:func:`grainmech.atomic.atomic_write`).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from grainmech import strict_json
from grainmech.atomic import atomic_write, atomic_write_text
from grainmech.runtime.ensembles.verdict import verdict_markdown

#: the quantities drawn in convergence.png (those present)
FIGURE_QUANTITIES = ("hill:C_M_11", "hill:C_M_12", "hill:C_M_33", "hill:C_m_33", "hill:A_111111",
                     "inversion:C_M:K_n^M", "inversion:C_M:K_s^M")


def _g(v) -> str:
    return "" if v is None else f"{v:.6g}"


def render_csv(doc: dict) -> str:
    keys = list(doc["sweep"])
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*keys, "quantity", "n", "mean", "std", "sem", "ci_low", "ci_high", "half_width"])
    for pt in doc["points"]:
        vals = [pt["values"].get(k, "") for k in keys]
        for q, s in pt["statistics"].items():
            w.writerow([*vals, q, s["n"], *("" if s[k] is None else repr(s[k])
                                            for k in ("mean", "std", "sem", "ci_low", "ci_high", "half_width"))])
    return buf.getvalue()


def render_markdown(doc: dict) -> str:
    c = doc["counts"]
    out = [f"# Ensemble {doc['ensemble']}", "",
           f"- file: `{doc['file']}`; store: `{doc['store']}`; {doc['version']}",
           f"- sweep ({doc['mode']}): " + (", ".join(f"{k} = {v}" for k, v in doc["sweep"].items()) or "-")
           + "; seeds: " + ("-" if doc["seeds"] is None else f"{doc['seeds'][0]} per point" if doc["seeds"][0] != "list"
                             else f"{doc['seeds'][1:]} per point"),
           f"- {c['members']} members: {c['done']} done ({c['ran']} computed by this run, {c['skipped']} found in "
           f"the store), {c['failed']} failed", "",
           f"Intervals: {doc['confidence']:.0%} Student-t interval of the mean over the seeds of a point "
           "(mean +- t s / sqrt(n)); C in GPa, A in kN, K in kN/mm, G in kN mm.", "",
           "## Members", "", "| member | status | seconds | worker | error |", "|---|---|---|---|---|"]
    for m in doc["members"]:
        out.append(f"| {m['label']} | {m['status']}{' (ran)' if m['ran'] else ''} | {_g(m['seconds'])} | "
                   f"{m['worker'] or ''} | {(m['error'] or '').replace('|', '/')} |")
    out.append("")
    for pt in doc["points"]:
        title = ", ".join(f"{k} = {v}" for k, v in pt["values"].items()) or "all members"
        out += [f"## Point {title} (n = {pt['n']})", "", "| quantity | mean | std | sem | 95 % interval |",
                "|---|---|---|---|---|"]
        for q, s in pt["statistics"].items():
            if q.startswith(("hill:", "inversion:")) or not any(k.startswith("hill:") for k in pt["statistics"]):
                ci = "" if s["ci_low"] is None else f"[{s['ci_low']:.6g}, {s['ci_high']:.6g}]"
                out.append(f"| {q} | {s['mean']:.6g} | {_g(s['std'])} | {_g(s['sem'])} | {ci} |")
        out.append("")
    for conv in doc["convergence"]:
        rest = ", ".join(f"{k} = {v}" for k, v in conv["values"].items()) or "all"
        out += [f"## Convergence with N ({rest}): N at which the half-width falls below 1 %", "",
                "Relative half-width h = half-width / |mean| fitted as h = c N^b (b: measured slope); "
                "'N^-1/2' anchors h ~ N^-1/2 at the largest N.", "",
                "| quantity | " + " | ".join(f"h at N = {n}" for n in conv["sizes"]) + " | slope b | N_1% (fit) | "
                "N_1% (N^-1/2) |", "|---" * (len(conv["sizes"]) + 4) + "|"]
        for q, f in conv["quantities"].items():
            if q.startswith(("hill:", "inversion:")):
                hs = " | ".join(_g(h) for h in f["rel_half_width"])
                out.append(f"| {q} | {hs} | {_g(f['slope'])} | {_g(f['N_target_fit'])} | {_g(f['N_target_sqrt'])} |")
        out.append("")
    out += laws_markdown(doc.get("laws") or [])
    return "\n".join(out) + "\n"


def _ci(f: dict, p: str) -> str:
    q = f["params"][p]
    return f"{q['value']:.4g} [{_g(q['ci_low']) or 'open'}, {_g(q['ci_high']) or 'open'}]"


def laws_markdown(table: list[dict]) -> list[str]:
    """The section of the fitted laws (:mod:`grainmech.runtime.ensembles.laws`): per group the verdict on
    each long-wave constant over the sizes and the laws of the damping at each size."""
    out = []
    for grp in table:
        rest = ", ".join(f"{k} = {v}" for k, v in grp["values"].items()) or "all"
        out += [f"## Laws over the cell size ({rest})", "",
                f"L = N^(1/D) at N = {', '.join(map(str, grp['sizes']))}; parameters with 95 % intervals "
                "(`grainmech.runtime.ensembles.laws`).", ""]
        if grp.get("verdict"):
            out += verdict_markdown(grp["verdict"])
        if grp["d"]:
            out += ["| quantity | verdict | constant a (chi2, p) | a + b ln L: b | a + b L^p: b, p | BIC const / log "
                    "/ power | leave-one-out const / log / power |", "|---|---|---|---|---|---|---|"]
            for q, r in grp["d"].items():
                if "skipped" in r:
                    out.append(f"| {q} | - | {r['skipped']} | | | | |")
                    continue
                f = r["fits"]
                c = f["constant"]
                out.append(f"| {q} | **{r['verdict']}** | {_ci(c, 'a')} ({c['chi2']:.3g}, {_g(c['p_value'])}) | "
                           f"{_ci(f['log'], 'b')} | {_ci(f['power'], 'b')}; {_ci(f['power'], 'p')} | "
                           + " / ".join(f"{f[n]['bic']:.3g}" for n in ("constant", "log", "power")) + " | "
                           + " / ".join(_g(f[n]["loo"]) or "-" for n in ("constant", "log", "power")) + " |")
            out.append("")
        if grp["damping"]:
            out += ["| N | polarisation | wave numbers (1/mm) | preferred | a k^(D+1): a | k^(D+1) (a - b ln k): b "
                    "| a k^p: p | excluded |", "|---|---|---|---|---|---|---|---|"]
            for row in grp["damping"]:
                n = row["values"].get("assembly.n_grains")
                exc = "; ".join(f"k = {e['k']:.3g}: {e['why']}" for e in row["excluded"]) or "-"
                if "skipped" in row:
                    out.append(f"| {n} | {row['polarisation']} | - | {row['skipped']} | | | | {exc} |")
                    continue
                lw = row["laws"]
                f = lw["fits"]
                out.append(f"| {n} | {row['polarisation']} | {', '.join(f'{k:.3g}' for k in lw['k'])} | "
                           f"{lw['preferred']} | {_ci(f['rayleigh'], 'a')} | {_ci(f['log_enhanced'], 'b')} | "
                           f"{_ci(f['free'], 'p')} | {exc} |")
            out.append("")
    return out


def _size_curve(name: str, f: dict, L):
    import numpy as np

    v = {p: q["value"] for p, q in f["params"].items()}
    if name == "constant":
        return np.full_like(L, v["a"])
    if name == "log":
        return v["a"] + v["b"] * np.log(L)
    return v["a"] + v["b"] * L ** v["p"]


def _damping_curve(name: str, f: dict, k, dim: int):
    import numpy as np

    v = {p: q["value"] for p, q in f["params"].items()}
    if name == "rayleigh":
        return v["a"] * k ** (dim + 1)
    if name == "log_enhanced":
        return k ** (dim + 1) * (v["a"] - v["b"] * np.log(k))
    return v["a"] * k ** v["p"]


def render_laws_figure(doc: dict) -> bytes | None:
    """laws.png: each long-wave ``d`` against ``L`` (mean, 95 % band, the three laws) and each fitted
    ``Gamma(k)`` on log axes (points with their uncertainty, the three laws); None without laws or
    matplotlib."""
    table = [g for g in doc.get("laws") or [] if any("fits" in r for r in g["d"].values())
             or any("laws" in r for r in g["damping"])]
    if not table:
        return None
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    import numpy as np

    panels = [("d", g, q, r) for g in table for q, r in g["d"].items() if "fits" in r and ":d_" in q]
    panels += [("gamma", g, None, r) for g in table for r in g["damping"] if "laws" in r]
    ncol = min(4, len(panels))
    nrow = -(-len(panels) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 3.0 * nrow), squeeze=False)
    flat = list(axes.ravel())
    styles = {"constant": ":", "log": "-", "power": "--", "rayleigh": ":", "log_enhanced": "-", "free": "--"}
    for ax, (kind, g, q, r) in zip(flat, panels):
        rest = ", ".join(f"{k.split('.')[-1]}={v:g}" for k, v in g["values"].items())
        if kind == "d":
            L, m, s, n = (np.asarray(r[x], dtype=float) for x in ("L", "mean", "sem", "n"))
            from scipy.stats import t as student_t

            hw = student_t.ppf(0.5 + r["confidence"] / 2, n - 1) * s
            ax.fill_between(L, m - hw, m + hw, color="0.8", label=f"{r['confidence']:.0%} band")
            ax.plot(L, m, "ko", ms=4)
            x = np.geomspace(L.min(), L.max(), 100)
            for name, f in r["fits"].items():
                ax.plot(x, _size_curve(name, f, x), styles[name], lw=1, label=name)
            ax.set_xscale("log")
            _label_points(ax, L)
            ax.set_xlabel("L = N^(1/D)")
            ax.set_ylabel(f"{q.split(':')[1]} (kN)")
            ax.set_title(f"{q} ({rest}): {r['verdict']}", fontsize=8)
        else:
            lw = r["laws"]
            k, gm, sg = (np.asarray(lw[x], dtype=float) for x in ("k", "gamma", "sigma"))
            ax.errorbar(k, gm, yerr=sg, fmt="ko", ms=4, lw=1)
            x = np.geomspace(k.min(), k.max(), 100)
            for name, f in lw["fits"].items():
                ax.plot(x, _damping_curve(name, f, x, lw["dim"]), styles[name], lw=1, label=name)
            ax.set_xscale("log")
            ax.set_yscale("log")
            _label_points(ax, k)
            ax.set_xlabel("k (1/mm)")
            ax.set_ylabel("Gamma (rad/s)")
            ax.set_title(f"{r['polarisation']}, N={r['values'].get('assembly.n_grains')} ({rest}): "
                         f"{lw['preferred']}", fontsize=8)
        ax.legend(fontsize=6)
    for ax in flat[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(f"{doc['ensemble']}: fitted laws", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _label_points(ax, x) -> None:
    """Ticks of a log axis at the data's own abscissae: the default minor labels of a log axis spanning less
    than a decade print over each other."""
    from matplotlib.ticker import NullFormatter, NullLocator

    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(x, [f"{v:.3g}" for v in x])


def render_figure(doc: dict) -> bytes | None:
    """convergence.png: mean and 95 % band against N (log axis); None without matplotlib or an N sweep."""
    if not doc["convergence"]:
        return None
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    names = [q for q in FIGURE_QUANTITIES if any(q in c["quantities"] for c in doc["convergence"])]
    if not names:
        return None
    from matplotlib.ticker import NullFormatter

    ncol = 4
    nrow = -(-(len(names) + 1) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.3 * ncol, 2.9 * nrow), squeeze=False)
    flat = list(axes.ravel())
    sizes = sorted({n for c in doc["convergence"] for n in c["sizes"]})

    def n_axis(ax):
        ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("N (grains)")

    for ax, q in zip(flat, names):
        for conv in doc["convergence"]:
            pts = [p for p in doc["points"] if q in p["statistics"] and
                   all(p["values"].get(k) == v for k, v in conv["values"].items()) and
                   p["values"].get("assembly.n_grains") in conv["sizes"]]
            pts.sort(key=lambda p: p["values"]["assembly.n_grains"])
            N = [p["values"]["assembly.n_grains"] for p in pts]
            s = [p["statistics"][q] for p in pts]
            mean = [x["mean"] for x in s]
            label = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in conv["values"].items()) or None
            line, = ax.plot(N, mean, "o-", label=label)
            lo = [x["ci_low"] if x["ci_low"] is not None else x["mean"] for x in s]
            hi = [x["ci_high"] if x["ci_high"] is not None else x["mean"] for x in s]
            ax.fill_between(N, lo, hi, color=line.get_color(), alpha=0.25)
        n_axis(ax)
        ax.set_title(q, fontsize=9)
        if len(doc["convergence"]) > 1:
            ax.legend(fontsize=7)
    # the relative half-widths themselves, with the N^-1/2 law through the largest N
    ax = flat[len(names)]
    for q in names:
        for conv in doc["convergence"][:1]:
            f = conv["quantities"].get(q)
            if f and any(h for h in f["rel_half_width"] if h):
                ax.plot(f["sizes"], f["rel_half_width"], "o-", label=q, lw=1)
    ax.plot(sizes, [0.01] * len(sizes), "k--", lw=0.8, label="1 %")
    ax.set_yscale("log")
    n_axis(ax)
    ax.set_title("half-width / |mean|", fontsize=9)
    ax.legend(fontsize=6)
    for ax in flat[len(names) + 1:]:
        ax.set_visible(False)
    fig.suptitle(f"{doc['ensemble']}: mean and {doc['confidence']:.0%} interval over seeds", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def write_outputs(doc: dict, out_dir, formats=("json", "md", "csv"), inputs=None) -> list[str]:
    """Render everything in memory, then write each file atomically into ``out_dir``; the paths.

    ``out_dir`` must pass the rule of every output folder
    (:func:`grainmech.runtime.scenes.outdir.check_replaceable`, with ``inputs``); it is marked as an
    ensemble output listing the files written."""
    from grainmech.runtime.scenes import outdir

    texts = {}
    if "json" in formats:
        texts["ensemble.json"] = strict_json.dumps(doc, indent=1, default=str) + "\n"
    if "md" in formats:
        texts["ensemble.md"] = render_markdown(doc)
    if "csv" in formats:
        texts["ensemble.csv"] = render_csv(doc)
    pngs = {"convergence.png": render_figure(doc), "laws.png": render_laws_figure(doc)}
    out_dir = outdir.prepare_folder(out_dir, "ensemble", inputs, option="[output] dir")
    paths = [str(atomic_write_text(out_dir / name, text)) for name, text in texts.items()]
    for name, png in pngs.items():
        if png is not None:
            paths.append(str(atomic_write(out_dir / name, lambda fh, png=png: fh.write(png))))
    outdir.write_marker(out_dir, "ensemble", files=[Path(q).name for q in paths])
    return paths
