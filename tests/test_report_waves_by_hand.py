"""runtime/report/waves.py by hand: the section's table rows, findings and seed statistics from hand-made rows.

The rows are records in the shape ``waves_data`` writes, with round numbers; every expected cell,
sentence fragment, mean, standard deviation and slope is worked out here by hand.
"""

from __future__ import annotations

import math

import pytest

from grainmech.runtime.report.waves import (ROUND_OFF, SEED_QUANTITIES, findings, seed_markdown, seed_statistics,
                                            waves_markdown)


def row(label, n=1, c=(1.0, 2.0), total=(-1.0, 0.5), stiffness=(0.5, 0.5), inertia=(-1.0, 0.0),
        coupling=(0.0, 0.0), d_range=(0.0, 1.0), longwave=1.0, static=0.5, paper=2.0, periodic=3.0, eq31a=4.0,
        consistent=5.0, table3=None, orientation=0.5):
    A = {"longwave": longwave, "longwave_static": static, "longwave_determined": True, "paper": paper,
         "periodic": periodic, "eq31a_fabric": eq31a, "table3": table3}
    if consistent is not None:
        A["consistent_fabric"] = consistent
    return {"assembly": label, "n_grains": n, "c_x1": list(c),
            "d_x1": {"stiffness": list(stiffness), "inertia": list(inertia), "coupling": list(coupling)},
            "d_x1_total": list(total), "d_range": list(d_range), "A111111": A, "orientation_sensitivity": orientation}


def abc_rows():
    # long-wave A of unit cell vs 2x2: A 2 vs 2 (0), B 4 vs 5 (0.25), C 0 vs 0 (0);
    # paper: A 2 vs 3 (0.5), B unit cell 0 ("both 0"), C -2 vs -1 (0.5)
    return [row("A unit cell", longwave=2.0, paper=2.0, d_range=(-2.0, -1.0)),
            row("A 2x2", n=4, longwave=2.0, paper=3.0, d_range=(-1.0, 1.0)),
            row("B unit cell", longwave=4.0, paper=0.0, d_range=(-1.0, 0.0)),
            row("B 2x2", n=4, longwave=5.0, paper=0.0),
            row("C unit cell", longwave=0.5, paper=-2.0, d_range=(-3.0, -1.0)),
            row("C 2x2", n=4, longwave=1.0, paper=-1.0, d_range=(-1.0, 2.0))]


def test_table_row_cells_round_off_relative_to_the_rows_scale():
    # d scale: the largest of total, static and inertia (1.0), not the coupling (4.0): 2e-12 is kept, 1e-13 printed 0
    r = row("A unit cell", c=(1.5e-12, 2.0), total=(-1.0, 0.5), stiffness=(2e-12, 0.5), inertia=(-1.0, 1e-13),
            coupling=(4.0, 0.0), longwave=1.23456, static=0.5, table3=0.123456)
    rows = abc_rows()
    rows[0] = r
    lines = waves_markdown({"rows": rows}).split("\n")
    assert "| A unit cell | 1 | 0, 2 | -1, 0.5 | 2e-12, 0.5 | -1, 0 | 4, 0 | 1.235 (0.5) | 2 | 3 | 4 | 5 | 0.1235 |" in lines
    assert ROUND_OFF == 1e-12


def test_table_row_of_a_row_without_the_consistent_form_or_table3():
    rows = abc_rows()
    rows[1] = row("A 2x2", n=4, longwave=2.0, static=1e-13, paper=-0.0, consistent=None, c=(0.0, 3.0),
                  coupling=(1e-12, -1e-12))
    lines = waves_markdown({"rows": rows}).split("\n")
    # 1e-12 exactly at the bound (1e-12 of the scale 1.0) is round-off; the A columns have no scale: 1e-13 and -0 stay
    assert "| A 2x2 | 4 | 0, 3 | -1, 0.5 | 0.5, 0.5 | -1, 0 | 0, 0 | 2 (1e-13) | -0 | 3 | 4 | - | - |" in lines


def test_markdown_head_and_findings_follow_the_table():
    text = waves_markdown({"rows": abc_rows()})
    assert text.endswith("\n") and not text.endswith("\n\n")
    lines = text[:-1].split("\n")
    assert lines[0] == "## Waves: the long-wave constants of the assemblies beside the A of the experiments"
    assert lines[1] == ""
    assert lines[2] == (
        "`rho_bar omega^2 = c k^2 + d k^4` for the acoustic branches along x1 (exact perturbation of the "
        "Bloch matrix, `grainmech dispersion`). `d` is split into its static stiffness part, the inertia "
        "of the fluctuation field, and the k^3 coupling. A_111111 is the plane-wave combination "
        "Lambda_11[n1^4] of the strain-gradient continuum fitted to d(n) over a half turn (12 of 15 "
        "combinations determined), beside the experiments of eq. (27) (paper), the periodic mode and eq. (31a) "
        "with the measured fabric.")
    assert lines[3] == "" and lines[5] == ""
    assert lines[4] == (
        "Units: c in GPa, d and A in kN. Each pair is the two acoustic branches, lower (transverse) then "
        "upper (longitudinal). A, B and C are built with the disk diameter d = 1 mm: d and A scale with "
        "d^2 (Table 1's A of B and C are those of the smaller diameters the findings infer), c does not. "
        "A value below 1e-12 of the largest magnitude of its row (c, d) is round-off and printed as 0.")
    assert lines[6] == (
        "| assembly | N | c (x1): T, L | d total (x1): T, L | d static | d inertia | d coupling | A_111111 long "
        "waves (static part) | paper (eq. 27) | periodic | eq. (31a), fabric | consistent closed form, fabric | "
        "Table 3 unit cell |")
    assert lines[7] == "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    assert len(lines) == 8 + 6 + 1 + 3      # 6 rows, a blank line, 3 findings (no packings: no seed table)
    assert lines[14] == ""
    assert lines[15:] == findings({"rows": abc_rows()})
    assert "Over the seeds" not in text


def test_findings_on_the_unit_cells_and_signs():
    out = findings({"rows": abc_rows()})
    assert len(out) == 3
    assert out[0].startswith("- Size objectivity on A, B, C: the long-wave A_111111 of the 2x2 supercell differs from "
                             "the unit cell's by A: 0.0e+00, B: 2.5e-01, C: 1.0e+00 (relative; round-off), as do c "
                             "and d. The paper protocol gives A: 5.0e-01, B: both 0, C: 5.0e-01 there too, "
                             "but only because the supercell repeats the paper's own boundary set in every copy; "
                             "with the default boundary rule (the packings below) it falls with the cell size.")
    # d_range (-2, -1): softening everywhere; (-1, 1): both signs; (-1, 0) and (0, 1): neither
    assert out[1] == (
        "- Sign: d < 0 in every direction (softening) on A unit cell, C unit cell; of both signs on A 2x2, C 2x2. "
        "A positive semi-definite A (the experiments' A, eq. 31) gives "
        "d >= 0: a strain-gradient continuum with it and classical inertia stiffens where the assemblies "
        "soften. The split of d into a static and an inertia part does not decide which continuum applies: "
        "with an inertia gradient, rho (1 + l^2 k^2) omega^2 = c k^2 + Lambda k^4 gives d = Lambda - c l^2, so "
        "a stable Lambda >= 0 carries d < 0 for any split. The consistent closed form (the k^4 term of the "
        "grain-pair energy with the third-order relative displacement, A^c = -(1/3) A^g) softens too: on a "
        "lattice with one grain per cell it is d exactly.")
    assert out[2] == (
        "- Which is a material constant: the long-wave constants (c, d and the 12 plane-wave combinations of A) "
        "are properties of the periodic material (the same for every supercell, by construction of the "
        "Bloch expansion); the paper-protocol A measures the boundary layer of one cell and falls with its "
        "size; the periodic-mode A settles with N but depends on the orientation convention of psi.J.")


def test_findings_without_any_sign_and_with_packings():
    rows = [dict(r, d_range=[0.0, 1.0]) for r in abc_rows()]
    rows += [row("tridisperse N=288 seed=1", n=288, longwave=1.0, static=0.2502, paper=2.0, periodic=-3.0,
                 eq31a=0.5, orientation=0.0123),
             row("tridisperse N=1152 seed=1", n=1152, longwave=4.0, static=1.0, paper=1.0, periodic=-12.0,
                 eq31a=0.2502, orientation=0.5)]
    for r_ in rows[-2:]:                 # a fourth significant digit, which the sentence (3 digits) drops
        r_["A111111"]["longwave"] *= 1.001
        r_["A111111"]["paper"] *= 1.001
        r_["A111111"]["periodic"] *= 1.001
    out = findings({"rows": rows})
    assert len(out) == 5
    assert out[1] == ("- Tridisperse packings, N = 288, 1152: long-wave A_111111 1, 4 kN (static part 0.25, 1); "
                      "paper protocol 2, 1; periodic -3, -12 (orientation sensitivity 0.012, 0.5); "
                      "eq. (31a) with the fabric 0.5, 0.25.")
    # slopes: log(4)/log(4) = 1; log(1/2)/log(4) = -0.5; |-12/-3| = 4: +1
    assert out[2] == "- Growth with N (log-log slope): long waves +1.00, paper protocol -0.50, periodic +1.00."
    assert out[3].startswith("- Sign: d < 0 in every direction (softening) on none; of both signs on none. ")
    # one packing: no slope sentence
    assert len(findings({"rows": rows[:-1]})) == 4


def _seed_rows():
    # N = 288: two seeds, every quantity 1 and 3 (mean 2, std sqrt 2); N = 1152: one seed, every quantity 8
    def r(n, v):
        return row("tridisperse", n=n, c=(v, v), total=(v, v), longwave=v, paper=v, periodic=v, eq31a=v)
    return [r(288, 1.0), r(1152, 8.0), r(288, 3.0)]


def test_seed_statistics_by_hand():
    st = seed_statistics(_seed_rows())
    assert st["sizes"] == [288, 1152] and st["n_seeds"] == [2, 1]
    assert list(st["quantities"]) == [q[0] for q in SEED_QUANTITIES]
    assert [q[:2] for q in SEED_QUANTITIES] == [
        ("c_T (x1)", "GPa"), ("c_L (x1)", "GPa"), ("d_T (x1)", "kN"), ("d_L (x1)", "kN"),
        ("A_111111 long waves", "kN"), ("A_111111 paper (eq. 27)", "kN"), ("A_111111 periodic", "kN"),
        ("A_111111 eq. (31a), fabric", "kN")]
    for label, q in st["quantities"].items():
        assert q["unit"] == ("GPa" if label.startswith("c_") else "kN")
        assert q["mean"] == [2.0, 8.0]
        assert q["std"][1] is None
        # sqrt(((1-2)^2 + (3-2)^2) / 1); a 2-point std and a 2-point log fit: a few ulps
        assert q["std"][0] == pytest.approx(math.sqrt(2.0), rel=1e-14)
        assert q["slope"] == pytest.approx(1.0, rel=1e-12)       # log(8/2) / log(1152/288)


def test_seed_statistics_pick_each_quantity_from_its_key():
    rows = [row("t", n=10, c=(1.0, 2.0), total=(3.0, 4.0), longwave=5.0, paper=6.0, periodic=7.0, eq31a=8.0)]
    st = seed_statistics(rows)
    assert [q["mean"] for q in st["quantities"].values()] == [[float(v)] for v in range(1, 9)]
    assert all(q["std"] == [None] and q["slope"] is None for q in st["quantities"].values())


def test_seed_statistics_slope_needs_two_sizes_and_nonzero_means():
    rows = [row("t", n=10, c=(0.0, 1.0)), row("t", n=100, c=(5.0, 10.0))]
    q = seed_statistics(rows)["quantities"]
    assert q["c_T (x1)"]["slope"] is None                      # a zero mean: no logarithm
    assert q["c_L (x1)"]["slope"] == pytest.approx(1.0, rel=1e-12)   # log(10)/log(10)


def test_seed_table_by_hand():
    stats = {"sizes": [288, 1152], "n_seeds": [2, 1],
             "quantities": {"q1": {"unit": "kN", "mean": [2.0, 8.0], "std": [math.sqrt(2.0), None], "slope": 1.234},
                            "q2": {"unit": "GPa", "mean": [123456.0, -0.5], "std": [0.0123, None], "slope": None},
                            "q3": {"unit": "kN", "mean": [1.0, 1.0], "std": [None, None], "slope": -0.001}}}
    assert seed_markdown(stats) == [
        "| quantity | unit | N = 288 (2 seeds) | N = 1152 (1 seeds) | slope in N |",
        "|---|---|---|---|---|",
        "| q1 | kN | 2 +- 1.4 | 8 | +1.23 |",
        "| q2 | GPa | 1.235e+05 +- 0.012 | -0.5 | - |",
        "| q3 | kN | 1 | 1 | +0.00 |",      # -0.001 rounds to -0.0: printed without the sign
    ]


def test_markdown_appends_the_seed_table_only_with_several_seeds():
    rows = abc_rows() + _seed_rows()
    text = waves_markdown({"rows": rows})
    lines = text[:-1].split("\n")
    assert lines[0] == "## Waves: the long-wave constants of the assemblies beside the A of the experiments"
    assert lines[8].startswith("| A unit cell | 1 | ")
    k = lines.index("Over the seeds (mean +- sample standard deviation; x1 branches: T lower, L upper):")
    assert lines[k - 1] == "" and lines[k + 1] == ""
    assert lines[k + 2:] == seed_markdown(seed_statistics(_seed_rows()))
    one = abc_rows() + _seed_rows()[:2]
    assert "Over the seeds" not in waves_markdown({"rows": one})
