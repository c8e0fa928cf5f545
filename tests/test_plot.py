"""grainmech plot-assembly: draws Figures 3-4 style pictures (optional matplotlib extra)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_plot_assembly_writes_a_png(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "b.png"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "grainmech", "plot-assembly", "B", "--out", str(out)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert not list(tmp_path.glob("*.tmp*")), "no temporary file left behind"


def test_plot_assembly_rejects_an_unknown_spec(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "grainmech", "plot-assembly", "nonsense:1", "--out",
                           str(tmp_path / "x.png")], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert proc.returncode != 0
    assert "nonsense" in proc.stderr
    assert not (tmp_path / "x.png").exists()


def _legend_labels(fig):
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    for ax in fig.axes:
        if ax.get_legend() is not None:
            labels += [t.get_text() for t in ax.get_legend().get_texts()]
    return labels


def test_assembly_drawing_has_a_legend_for_every_colour_and_line():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.report.drawing import COLOURS, plot_assembly

    ax = plot_assembly(paper_assembly("B"))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    # assembly B (Figure 3, middle): 5 boundary grains and 2 inner grains, each touching the boundary
    assert any(x.startswith("boundary grains") for x in labels)
    assert any(x.startswith("neighbours of boundary grains") for x in labels)
    assert any(x.startswith("contacts") for x in labels) and "periodic cell" in labels
    faces = {tuple(map(float, f)) for f in ax.collections[0].get_facecolors()}
    assert faces == {COLOURS["boundary"], COLOURS["neighbour"]}  # no colour without its legend entry


def test_report_figures_have_legends_units_and_labelled_outliers():
    pytest.importorskip("matplotlib")
    from grainmech.runtime.report import figures
    from grainmech.runtime.report.rows import Reproduction, classify, make_row

    fig3 = figures.figure_regular()
    labels = _legend_labels(fig3)
    assert {"periodic cell", "contacts (branch vectors)"} <= set(labels)
    # rows made by hand: Table 1 prints A_212222 of C as 59.8 N; a value of 35.4 N is a large difference
    rep = Reproduction(rows=[make_row("1", "A_212222", "C", "unit cell", 59.8, 35.4e-3, "N"),
                             make_row("1", "A_111111", "C", "unit cell", 60.4, 60.4e-3, "N"),
                             make_row("1", "C^M_11", "A", "unit cell", 26.5, 26.52, "GPa"),
                             make_row("4", "K_n^M", "A", "inverted", 15.2, 17.5, "kN/mm")])
    classify(rep.rows)
    fig = figures.figure_comparison(rep)
    panels = {ax.get_title(): ax for ax in fig.axes if ax.get_title()}
    a = panels["A, Table 1 (N)"]
    assert a.get_xlabel() == "paper [N]" and a.get_ylabel() == "ours [N]"
    assert [t.get_text() for t in a.texts] == ["A_212222 C"]          # the outlier is named, the match is not
    assert {"C, unit cell", "ours = paper"} <= {t.get_text() for t in a.get_legend().get_texts()}
    assert panels["K (Table 4)"].get_xlabel() == "paper [kN/mm]"
    assert panels["C^M"].get_ylabel() == "ours [GPa]"
