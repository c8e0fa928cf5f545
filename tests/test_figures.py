"""Figures a reviewer would accept: no two texts overlap (their extents from matplotlib's renderer), labels stay
inside their axes, and a model branch that turns imaginary is named in the legend instead of drawn along
omega = 0.  The figures are built from hand-made data, so the expected layout does not come from the code."""

from __future__ import annotations

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from helpers import overlapping_texts  # noqa: E402


def _crowded_report():
    # Table 1 and 3 entries whose paper and ours values sit close together and differ by > 10 %: every one is a
    # candidate label, and their labels would overlap if all were drawn
    from grainmech.runtime.report.rows import Reproduction, classify, make_row

    rep = Reproduction()
    rng = np.random.default_rng(3)
    comps = [f"C^M_{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3) if i <= j]
    for a in ("A", "B", "C"):
        for c in comps:
            p = float(rng.uniform(10, 12))
            rep.rows.append(make_row("1", c, a, "unit cell", round(p, 1), p * 1.3, "GPa"))
    rep.rows.append(make_row("1", "C^m_14", "B", "unit cell", 0.0, 5.0, "GPa",
                             note="printed as 'otherwise 0.0'"))
    for n in ("288", "576"):
        for c in ("A_111111", "A_112112", "A_122122", "A_211211", "A_212212", "A_222222"):
            p = float(rng.uniform(200, 210))
            rep.rows.append(make_row("3", c, n, "RVE", round(p, 1), 1e-5 * p * 0.5, "1e-5 kN"))
    classify(rep.rows)
    return rep


def test_the_comparison_figure_labels_only_what_fits_and_nothing_overlaps():
    from grainmech.runtime.report.figures import figure_comparison

    fig = figure_comparison(_crowded_report())
    try:
        assert overlapping_texts(fig) == []
        labels = [t for ax in fig.axes for t in ax.texts if "C^" in t.get_text() or "A_" in t.get_text()]
        assert labels, "the largest differences are labelled"
        assert not any("C^m_14" in t.get_text() for t in fig.axes[1].texts)   # 'otherwise 0.0': shown, not labelled
        r = fig.canvas.get_renderer()
        for t in labels:
            box, ext = t.axes.get_window_extent(r), t.get_window_extent(r)
            assert box.x0 <= ext.x0 and ext.x1 <= box.x1 and box.y0 <= ext.y0 and ext.y1 <= box.y1
    finally:
        plt.close(fig)


def test_an_imaginary_model_branch_is_named_in_the_legend_not_drawn_at_zero():
    from grainmech.runtime.cli.dispersion import dispersion_figure

    k = np.linspace(0.0, 2.0, 5)
    omega = np.stack([1000 * k, 2000 * k], axis=1)
    grad = [[0.0, 0.0], [900.0, 1900.0], [1500.0, 3500.0], [None, 5000.0], [None, 7000.0]]   # imaginary from k = 1.5
    r = {"assembly": "hand-made", "directions": [{"angle_deg": 0.0, "k": k.tolist(), "omega": omega.tolist(),
                                                  "models": {"cauchy": {"omega": omega.tolist()},
                                                             "gradient": {"omega": grad}}}]}
    fig = dispersion_figure(r)
    try:
        ax = fig.axes[0]
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "gradient: a branch imaginary or absent from |k| = 1.5/mm on" in legend
        assert not any("cauchy:" in t for t in legend)                    # a real model gets no such entry
        # the imaginary part of the branch is not drawn (no point along omega = 0): the first gradient line
        first = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"][0]
        x, y = np.asarray(first.get_xdata(), float), np.asarray(first.get_ydata(), float)
        assert np.all(np.isnan(y[x >= 1.5])) and np.all(y[(x > 0) & (x < 1.5)] > 0)
        leg = ax.get_legend().get_window_extent(fig.canvas.get_renderer())
        assert leg.y1 <= ax.get_window_extent(fig.canvas.get_renderer()).y0    # the legend is below the data
        assert overlapping_texts(fig) == []
    finally:
        plt.close(fig)


def test_a_periodic_contact_is_drawn_as_two_half_segments_meeting_at_the_boundary():
    # a 3-D crystal of 2x2x2 FCC cells: every contact through a face of the cell crosses it; by hand, the two
    # halves of a crossing contact have length |l|/2 each and their far ends are one periodic image apart
    from grainmech.runtime.assembly.lattices import fcc
    from grainmech.runtime.mechanics.contacts import find_contacts
    from grainmech.runtime.report.drawing import contact_segments

    asm = fcc(2, 2, 2)
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    cross = np.any(c.shift != 0, axis=1)
    seg = contact_segments(asm.centres, c)
    k = int(cross.sum())
    assert k > 0 and seg.shape == (c.n_contacts + k, 2, 3)
    halves_a, halves_b = seg[c.n_contacts - k:c.n_contacts], seg[c.n_contacts:]
    L = np.linalg.norm(c.l[cross], axis=1)
    np.testing.assert_allclose(np.linalg.norm(halves_a[:, 1] - halves_a[:, 0], axis=1), L / 2, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(halves_b[:, 1] - halves_b[:, 0], axis=1), L / 2, rtol=1e-12)
    # the two far ends differ by a lattice vector of the cell (the same boundary point seen from both sides)
    frac = np.linalg.solve(asm.cell, (halves_a[:, 1] - halves_b[:, 1]).T).T
    np.testing.assert_allclose(frac, np.round(frac), atol=1e-9)
    # no segment leaves the cell by more than half a contact
    lo, hi = asm.centres.min(0) - L.max() / 2 - 1e-9, asm.centres.max(0) + L.max() / 2 + 1e-9
    assert np.all(seg >= lo) and np.all(seg <= hi)


def test_a_benchmark_title_fits_its_figure():
    # the machine line of a benchmark (every BLAS library with its path) is longer than any figure is wide
    from grainmech.runtime.bench.harness import suptitle

    fig, ax = plt.subplots(figsize=(8, 4))
    try:
        t = suptitle(fig, "Machine: 2 cores, Intel(R) Xeon(R) Processor; BLAS: " + "openblas 0.3.31 (SkylakeX) " * 12)
        fig.canvas.draw()
        ext, box = t.get_window_extent(fig.canvas.get_renderer()), fig.bbox
        assert box.x0 <= ext.x0 and ext.x1 <= box.x1 and "\n" in t.get_text()
    finally:
        plt.close(fig)


def _validity_data():
    # two cases, two directions each: the discrete acoustic pair as omega = 1000 k, 2000 k (1/mm, rad/s), a model
    # drawn on it with its 1 % limit, one without a limit, and a third branch of a model that is not acoustic
    k = np.linspace(0.0, 2.0, 9)
    disc = np.stack([1000 * k, 2000 * k], axis=1).tolist()
    pair = np.stack([1000 * k, 2000 * k * (1 + 0.02 * k)], axis=1).tolist()
    curves = [{"angle_deg": a, "k_per_mm": k.tolist(), "acoustic_omega": disc,
               "models": {"cauchy": {"omega": pair, "limit_1pc": {"k_per_mm": 0.5, "omega_rad_s": 1000.0,
                                                                   "wavelength_in_diameters": 4 * np.pi}},
                          "inertia_gradient": {"omega": disc, "limit_1pc": None}}} for a in (0.0, 45.0)]
    refused = {"cosserat": {"refused": "the curvature stiffness is indefinite"}}
    return {"cases": [{"assembly": name, "curves": curves, "summary": refused} for name in ("lattice", "cell")]}


def test_the_continua_figure_has_a_panel_per_case_and_direction_and_its_legends_cover_no_data():
    from grainmech.runtime.report.wave_validity import figure_validity

    fig = figure_validity(_validity_data())
    try:
        axes = [ax for ax in fig.axes if ax.get_visible()]
        assert [ax.get_title() for ax in axes] == ["lattice, direction 0 deg", "lattice, direction 45 deg",
                                                   "cell, direction 0 deg", "cell, direction 45 deg"]
        r = fig.canvas.get_renderer()
        for ax in axes:
            assert (ax.get_xlabel(), ax.get_ylabel()) == ("|k| [1/mm]", "omega [rad/s]")
            legend = [t.get_text() for t in ax.get_legend().get_texts()]
            assert "cauchy (1 % to 12.6 d)" in legend and "inertia_gradient" in legend
            assert any("within 1 %" in t for t in legend) and "cosserat: refused (see the table)" in legend
            # the 1 % limit is marked on the model's line, at the |k| and omega of the data
            marks = [ln for ln in ax.get_lines() if ln.get_marker() == "D" and len(ln.get_xdata()) == 1]
            assert [(float(ln.get_xdata()[0]), float(ln.get_ydata()[0])) for ln in marks] == [(0.5, 1000.0)]
            leg = ax.get_legend().get_window_extent(r)
            assert leg.y1 <= ax.get_window_extent(r).y0                                    # below the data
            page = fig.bbox
            assert page.x0 <= leg.x0 and leg.x1 <= page.x1 and page.y0 <= leg.y0          # inside the figure
        assert overlapping_texts(fig) == []
    finally:
        plt.close(fig)
