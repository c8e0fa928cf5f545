"""Figures of the report: the assemblies (as the paper's Figures 3-4) and paper against ours per tensor.

Each figure function returns a matplotlib ``Figure`` (tests read its legends); :func:`write_figures`
saves them.  Every colour, line style and marker has a legend entry.  The comparison figure has one
panel per tensor (C^M, C^m, A, K), both axes in the paper's printed unit of that tensor, the
line ours = paper, and every large difference (:func:`grainmech.runtime.report.findings.large`)
labelled with its component and assembly.  The convergence figure (:func:`figure_convergence`,
two sizes or more) draws leading entries of Tables 2-4 against N on a log axis: the mean over the
seeds with its 95 % confidence band and the wider band where one packing's value falls
(:mod:`grainmech.runtime.report.scatter`), the report's own seed and the paper's values.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from grainmech.runtime.report.findings import key, large
from grainmech.runtime.report.rows import Reproduction

#: marker per column of the tables
MARKERS = {"unit cell": "o", "RVE": "s", "model results": "^", "inverted": "D"}
#: panels of the comparison: title -> (tensors, tables)
PANELS = {"C^M": (("C^M",), ("1", "2")), "C^m": (("C^m",), ("1", "2")), "A, Table 1 (N)": (("A",), ("1",)),
          "A, Table 3 (1e-5 kN)": (("A",), ("3",)), "K (Table 4)": (("K^M", "K^m", "K^g"), ("4",))}


#: at most this many labelled points per panel (the largest differences; the rest are in the tables)
MAX_LABELS = 10


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_regular():
    """Figure 3: assemblies A, B, C (2 x 2 unit cells each)."""
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.report.drawing import plot_assembly

    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 5.5))
    for ax, name in zip(axes, "ABC"):
        plot_assembly(paper_assembly(name, repeat=(2, 2)), ax=ax, title=f"assembly {name} (2 x 2 unit cells)")
    _one_legend(fig, axes)
    return fig


def _one_legend(fig, axes) -> None:
    """The panels' legends merged into one figure legend below them (every entry once)."""
    handles: dict = {}
    for ax in axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        for h, t in zip(leg.legend_handles, leg.get_texts()):
            handles.setdefault(t.get_text(), h)
        leg.remove()
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=3, fontsize=8, frameon=False)


def figure_tridisperse(rep: Reproduction):
    """Figure 4: the tridisperse packings of the report."""
    from grainmech.runtime.report.drawing import plot_assembly
    from grainmech.runtime.packing import tridisperse

    plt = _plt()
    sizes = rep.meta["sizes"]
    fig, axes = plt.subplots(1, len(sizes), figsize=(5 * len(sizes), 5.8), squeeze=False)
    for ax, n in zip(axes[0], sizes):
        asm = rep.assemblies.get(n) or tridisperse(n, rep.meta["seed"], overlap=rep.meta["overlap"])
        plot_assembly(asm, ax=ax, title=f"tridisperse N = {n}")
    _one_legend(fig, axes[0])
    return fig


#: offsets (points) tried in turn for a label beside its point: right-up, right-down, left-up, left-down, above, below
_OFFSETS = ((3, 3, "left", "bottom"), (3, -3, "left", "top"), (-3, 3, "right", "bottom"), (-3, -3, "right", "top"),
            (0, 6, "center", "bottom"), (0, -6, "center", "top"))


def place_labels(ax, labels) -> int:
    """Annotate ``labels`` (``[(xy, text)]``, the most important first) where each fits: inside the axes and
    clear of every label placed before it, trying the offsets of :data:`_OFFSETS`; a label that fits nowhere
    is left out (its point stays; the report's findings list every difference).  Returns how many were placed.
    The extents come from the figure's renderer, so the layout must be final (axes limits set) first."""
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    box = ax.get_window_extent(renderer)
    placed: list = []
    for xy, text in labels:
        for dx, dy, ha, va in _OFFSETS:
            a = ax.annotate(text, xy, fontsize=6, xytext=(dx, dy), textcoords="offset points", ha=ha, va=va)
            ext = a.get_window_extent(renderer)
            inside = (ext.x0 >= box.x0 and ext.x1 <= box.x1 and ext.y0 >= box.y0 and ext.y1 <= box.y1)
            if inside and not any(ext.overlaps(e) for e in placed):
                placed.append(ext)
                break
            a.remove()
    return len(placed)


def figure_comparison(rep: Reproduction):
    """Paper (x) against ours (y), one panel per tensor, in the paper's units; large differences labelled."""
    plt = _plt()
    flagged = {key(r) for r in large(rep)}
    fig, grid = plt.subplots(2, 3, figsize=(16, 13))
    axes = grid.ravel()
    axes[-1].axis("off")
    assemblies = list(dict.fromkeys(r.assembly for r in rep.rows))
    colours = {a: plt.cm.tab10(k % 10) for k, a in enumerate(assemblies)}
    pending = []
    for ax, (title, (tensors, tables)) in zip(axes, PANELS.items()):
        rows = [r for r in rep.rows if r.tensor in tensors and r.table in tables
                and r.paper is not None and r.ours is not None]
        unit = rows[0].paper_unit if rows else ""
        seen = set()
        for r in rows:
            lab = f"{r.assembly}, {r.column}"
            ax.scatter(r.printed(r.paper), r.printed(r.ours), s=18, marker=MARKERS[r.column],
                       color=colours[r.assembly], label=None if lab in seen else lab, zorder=3)
            seen.add(lab)
        # label the largest differences; entries at the same point (duplicates such as A_112122 =
        # A_121122) share one label
        # entries Table 1 covers by "otherwise 0.0" are not differences the paper printed: shown, not labelled
        worst = sorted((r for r in rows if key(r) in flagged and "otherwise 0.0" not in r.note),
                       key=lambda r: -abs(r.abs_diff))[:MAX_LABELS]
        spots: dict = {}
        for r in worst:
            xy = (r.printed(r.paper), r.printed(r.ours))
            spots.setdefault((round(xy[0], 6), round(xy[1], 6)), (xy, []))[1].append(f"{r.component} {r.assembly}")
        if rows:
            v = np.array([[r.printed(r.paper), r.printed(r.ours)] for r in rows])
            lo, hi = float(v.min()), float(v.max())
            ax.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="ours = paper", zorder=1)
        pending.append((ax, [(xy, ", ".join(dict.fromkeys(names))) for xy, names in spots.values()]))
        ax.set_xlabel(f"paper [{unit}]")
        ax.set_ylabel(f"ours [{unit}]")
        ax.set_title(title)
        if rows:
            # below the axes, so that no point hides behind it
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False,
                      title=f"assembly, column (labelled: the largest differences, up to {MAX_LABELS}, where "
                            "a label fits)", title_fontsize=7)
        else:
            ax.text(0.5, 0.5, "no compared values", ha="center", va="center", transform=ax.transAxes)
    fig.tight_layout()
    for ax, labels in pending:          # after the layout: the labels are placed where they fit in the final axes
        place_labels(ax, labels)
    return fig


#: entries of the convergence figure: (table, component, column)
CONVERGENCE = (("2", "C^M_11", "RVE"), ("2", "C^M_33", "RVE"), ("2", "C^m_11", "RVE"), ("2", "C^m_33", "RVE"),
               ("3", "A_111111", "RVE"), ("4", "K_n^M", "inverted"), ("4", "K_n^m", "inverted"),
               ("4", "K_n^g", "inverted"))


def convergence_series(rep: Reproduction, table: str, component: str, column: str) -> list:
    """The rows of one entry over the tridisperse sizes that have a scatter record, by N."""
    rows = [r for r in rep.rows if r.table == table and r.component == component and r.column == column
            and r.scatter is not None and r.assembly.isdigit()]
    return sorted(rows, key=lambda r: int(r.assembly))


def figure_convergence(rep: Reproduction):
    """Entries of Tables 2-4 against N (log axis): mean, 95 % CI band, one packing's 95 % range, the
    report's seed and the paper; None with fewer than two sizes."""
    series = [(spec, convergence_series(rep, *spec)) for spec in CONVERGENCE]
    series = [(spec, rows) for spec, rows in series if len(rows) >= 2]
    if not series:
        return None
    from matplotlib.ticker import NullFormatter

    plt = _plt()
    ncol = 4
    nrow = -(-len(series) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.2 * nrow + 0.8), squeeze=False)
    flat = list(axes.ravel())
    seeds = rep.meta.get("seeds") or [rep.meta["seed"]]
    for ax, ((table, comp, column), rows) in zip(flat, series):
        N = [int(r.assembly) for r in rows]
        mean = np.array([r.printed(r.scatter["mean"]) for r in rows])
        hw = np.array([r.printed(r.scatter["half_width"] or 0.0) for r in rows])
        pw = np.array([r.printed(r.scatter["prediction_half_width"] or 0.0) for r in rows])
        ax.fill_between(N, mean - pw, mean + pw, color="tab:blue", alpha=0.12, label="one packing's 95 % range")
        ax.fill_between(N, mean - hw, mean + hw, color="tab:blue", alpha=0.35, label="95 % CI of the mean")
        ax.plot(N, mean, "o-", color="tab:blue", ms=4, label=f"mean over {len(seeds)} seeds")
        ax.plot(N, [r.printed(r.ours) for r in rows], "s", color="tab:orange", ms=4, mfc="none",
                label=f"seed {rep.meta['seed']} ('ours')")
        paper = [(n, r.printed(r.paper)) for n, r in zip(N, rows) if r.paper is not None]
        if paper:
            ax.plot(*zip(*paper), "kx", ms=6, label="paper")
        ax.set_xscale("log")
        ax.set_xticks(N, [str(n) for n in N])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("N (grains)")
        ax.set_ylabel(f"[{rows[0].paper_unit}]")
        ax.set_title(f"Table {table}: {comp} ({column})", fontsize=9)
        ax.legend(fontsize=6)
    for ax in flat[len(series):]:
        ax.set_visible(False)
    _one_legend(fig, flat[:len(series)])
    return fig


def write_figures(rep: Reproduction, folder, extra=()) -> str:
    """Save the figures (PNG, atomically) into ``folder``, then those of ``extra`` (``(name, make)`` pairs,
    ``make()`` a Figure or None); returns a note for the report."""
    try:
        plt = _plt()
    except ImportError:
        return "Figures skipped: matplotlib is not installed (pip install 'grainmech[plot]')."
    from grainmech.atomic import atomic_write

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    names = []
    for name, make in (("figure3_regular_assemblies.png", figure_regular),
                       ("figure4_tridisperse_assemblies.png", lambda: figure_tridisperse(rep)),
                       ("paper_vs_ours_by_tensor.png", lambda: figure_comparison(rep)),
                       ("convergence_with_N.png", lambda: figure_convergence(rep)), *extra):
        fig = make()
        if fig is None:
            continue
        try:
            atomic_write(folder / name, lambda fh: fig.savefig(fh, format="png", dpi=110))
        finally:
            plt.close(fig)
        names.append(f"figures/{name}")
    return "Figures: " + ", ".join(names) + "."
