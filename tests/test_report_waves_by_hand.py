"""runtime/report/waves.py by hand: the section's table rows, findings and seed statistics from hand-made rows; the
rows of assemblies A and B against eq. (35), eq. (31a) and the consistent closed form, the section's assembly.

The rows are records in the shape ``waves_data`` writes, with round numbers; every expected cell,
sentence fragment, mean, standard deviation and slope is worked out here by hand.
"""

from __future__ import annotations

import math

import numpy as np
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


# ---- the rows themselves: assembly_row, waves_data, waves_section on the paper's small assemblies ----------------------

SQRT3 = math.sqrt(3.0)
K_N, K_S = 17.5, 8.75            # the report's grain-pair constants (kN/mm), as docs/dispersion.md states them


def closed_form_A():
    """Assembly A (the hexagonal lattice of 1 mm disks, 2 grains per cell) by hand and by the consistent closed form.

    Hand: 6 contacts per grain, 3 per grain and cell area sqrt(3)/2 mm^2, so l^2 N_p = l^4 N_p = 2 sqrt(3);
    eq. (35): c_T(x1) = C_1212 = l^2 N_p (k_n + k_s)/8, c_L(x1) = C_1111 = l^2 N_p (3 k_n + k_s)/8 (the rotations
    eliminated, the symmetric shear stiffness remains).  Eq. (31a): A^g_111111 = (l^4 N_p/4) <K_11 n1^4> with
    <c^6> = (2 + 4/64)/6 and <s^2 c^4> = (4 * 3/64)/6 over the six directions, A^c = -A^g/3.  ``d`` over the
    directions and its inertia part by the rotating closed form of derive/longwave.py (generated/longwave_2d.py,
    not the Bloch perturbation the row runs): ``d = Lambda^r - c J^r`` per branch."""
    from grainmech.generated import longwave_2d as L
    from grainmech.runtime.mechanics.longwave_closed_form import closed_form_wave, measured_fabric
    from grainmech.runtime.report.waves import ANGLES

    l2Np = 2 * SQRT3
    Ag = l2Np / 4 * (K_N * (2 + 4 / 64) / 6 + K_S * (12 / 64) / 6)
    fab = measured_fabric(_paper("A"))
    w0 = closed_form_wave(fab, np.array([0.0]), k_n=K_N, k_s=K_S)
    J = L.inertia_rotating(K_N, K_S, 0.0, 0.0, 1.0, l2Np, np.array([1.0]), np.array([0.0]), **fab.harmonics_l4)
    J_T = float(J[0, 1, 1])          # the T branch along x1 is polarised along x2
    d_all = closed_form_wave(fab, ANGLES, k_n=K_N, k_s=K_S).d
    return {"c": [l2Np * (K_N + K_S) / 8, l2Np * (3 * K_N + K_S) / 8], "Ag": Ag, "d": w0.d[0].tolist(),
            "inertia_T": -l2Np * (K_N + K_S) / 8 * J_T, "d_range": [float(d_all.min()), float(d_all.max())]}


def _paper(name):
    from grainmech.runtime.assembly import paper_assembly

    return paper_assembly(name)


def _tile2(a):
    from grainmech.runtime.assembly import tile

    return tile(a, 2, 2)


def _identify(asm, bc):
    from grainmech.runtime.mechanics.identify import identify

    return identify(asm, k_n=K_N, k_s=K_S, bc=bc, tensors=("A",))


def close(x, y, rel):
    return abs(x - y) <= rel * max(abs(y), 1e-300)


ROW_KEYS = {"assembly", "n_grains", "c_x1", "d_x1", "d_x1_total", "d_range", "A111111", "fit", "orientation_sensitivity"}
A_KEYS = {"longwave", "longwave_static", "longwave_determined", "paper", "periodic", "eq31a_fabric",
          "consistent_fabric", "table3"}


def test_row_of_assembly_A_by_hand_and_by_the_closed_form():
    from grainmech.runtime.report import paper_tables, reproduce
    from grainmech.runtime.report.waves import assembly_row

    assert (reproduce.K_N, reproduce.K_S) == (K_N, K_S)
    h = closed_form_A()
    r = assembly_row(_paper("A"), "A unit cell", paper_tables.load(), None)
    assert set(r) == ROW_KEYS and set(r["A111111"]) == A_KEYS and set(r["d_x1"]) == {"stiffness", "inertia", "coupling"}
    assert r["assembly"] == "A unit cell" and r["n_grains"] == 2 and type(r["n_grains"]) is int
    # the perturbation and the closed forms agree to 6e-16 on A (docs/dispersion.md); 1e-10 bounds their round-off
    for got, want in zip(r["c_x1"], h["c"]):
        assert close(got, want, 1e-10)
    for got, want in zip(r["d_x1_total"], h["d"]):
        assert close(got, want, 1e-10)
    # T: inertia -c J^r, the rest static; L (polarised along x1): no rotation, no inertia; no k^3 coupling on a
    # centro-symmetric lattice (round-off: 1e-12 of the row's d)
    assert close(r["d_x1"]["inertia"][0], h["inertia_T"], 1e-10)
    assert close(r["d_x1"]["stiffness"][0], h["d"][0] - h["inertia_T"], 1e-10)
    assert close(r["d_x1"]["stiffness"][1], h["d"][1], 1e-10)
    assert abs(r["d_x1"]["inertia"][1]) < 1e-12 and max(map(abs, r["d_x1"]["coupling"])) < 1e-12
    assert all(type(x) is float for v in r["d_x1"].values() for x in v)
    assert close(r["d_range"][0], h["d_range"][0], 1e-10) and close(r["d_range"][1], h["d_range"][1], 1e-10)
    a = r["A111111"]
    assert close(a["eq31a_fabric"], h["Ag"], 1e-12)                 # sums of a few doubles
    assert close(a["consistent_fabric"], -h["Ag"] / 3, 1e-12)
    # one grain per primitive cell: the L branch along x1 is d = A^c_111111 = Lambda_11[n1^4], static and total
    assert close(a["longwave"], -h["Ag"] / 3, 1e-10) and close(a["longwave_static"], -h["Ag"] / 3, 1e-10)
    assert a["longwave_determined"] is True
    # every grain of A is a boundary grain of the paper's set: eq. (27) imposes the whole field, A vanishes
    assert a["paper"] == 0.0
    per = _identify(_paper("A"), "periodic")
    assert close(a["periodic"], float(per.A[0, 0]), 1e-12)
    assert r["orientation_sensitivity"] == per.diagnostics["tensors"]["A"]["orientation_sensitivity"][
        "max_relative_difference"]
    assert 0.0 < r["orientation_sensitivity"] < 1.0
    assert a["table3"] is None
    # 12 of the 15 plane-wave combinations are determined by d(n) (docs/dispersion.md); a quartic form: no residual
    assert r["fit"]["rank"] == 12
    assert 1.0 < r["fit"]["condition"] < 100.0 and 0.0 <= r["fit"]["residual"] < 1e-12


def test_row_of_B_and_its_supercell_with_a_printed_size():
    from grainmech.runtime.report import paper_tables
    from grainmech.runtime.report.waves import assembly_row

    printed = paper_tables.load()
    u = assembly_row(_paper("B"), "B unit cell", printed, 4608)     # a size Table 3 does not print
    s = assembly_row(_tile2(_paper("B")), "B 2x2", printed, 288)
    assert (u["n_grains"], s["n_grains"]) == (7, 28)       # 2 x 4 sites, one vacant; four copies
    # size objectivity of the long waves: the supercell's c, d and their parts are the unit cell's (round-off)
    for key in ("c_x1", "d_x1_total", "d_range"):
        for x, y in zip(s[key], u[key]):
            assert close(x, y, 1e-9), key
    for part in ("stiffness", "inertia"):
        for x, y in zip(s["d_x1"][part], u["d_x1"][part]):
            assert close(x, y, 1e-9), part
    for r in (u, s):
        d = r["d_x1"]
        # the total is the sum of the three parts (B's grains are not all alike: an inertia part on both branches)
        for j in range(2):
            assert close(r["d_x1_total"][j], d["stiffness"][j] + d["inertia"][j] + d["coupling"][j], 1e-14)
            assert abs(d["inertia"][j]) > 0.1
        # the L branch along x1 is polarised along x1: Lambda_11[n1^4] = A_111111 is its d, total and static
        assert close(r["A111111"]["longwave"], r["d_x1_total"][1], 1e-9)
        assert close(r["A111111"]["longwave_static"], d["stiffness"][1], 1e-9)
        assert r["d_range"][0] <= min(r["d_x1_total"]) and max(r["d_x1_total"]) <= r["d_range"][1]
        assert close(r["A111111"]["consistent_fabric"], -r["A111111"]["eq31a_fabric"] / 3, 1e-12)
    assert close(u["A111111"]["paper"], float(_identify(_paper("B"), "paper").A[0, 0]), 1e-12)
    assert u["A111111"]["paper"] > 0.0
    # Table 3 of the paper prints the unit-cell A_111111 of the 288-grain packing as 206.9 (x 1e-5 kN), none at 4608
    assert u["A111111"]["table3"] is None
    assert s["A111111"]["table3"] == pytest.approx(206.9e-5, rel=1e-15)   # one division of two printed numbers


def vacancies(drop):
    """hexagonal(4, 4) (16 sites, cell 4 x 2 sqrt(3) mm) without the sites ``drop``."""
    from grainmech.runtime.assembly import Assembly, hexagonal

    h = hexagonal(4, 4)
    keep = np.setdiff1d(np.arange(h.n_grains), drop)
    return Assembly(centres=h.centres[keep], radii=h.radii[keep], cell=h.cell, name="vacancies")


def test_rows_of_hexagonal_cells_with_vacancies():
    from grainmech.runtime.assembly import hexagonal
    from grainmech.runtime.report import paper_tables
    from grainmech.runtime.report.waves import assembly_row

    x = hexagonal(4, 4).centres
    assert np.allclose(x[1] - x[0], [1.0, 0.0]) and np.allclose(x[4] - x[0], [0.5, SQRT3 / 2])
    printed = paper_tables.load()
    # sites 0 and 4 (neighbours along 60 deg) vacant: of the 16 bonds of each direction (0, 60, 120 deg) each
    # vacancy takes 2, the shared 60 deg bond once: 12, 13, 12 bonds of length 1 in the area 8 sqrt(3).  Eq. (31a):
    # A^g_111111 = (1/(4 area)) sum_b K_11 c^4 with K_11 = k_n c^2 + k_s s^2 (k_ns = 0): k_n at 0 deg,
    # (k_n + 3 k_s)/64 at 60 and 120 deg.  Its bonds are not mirror-symmetric about x1 (13 at 60 deg, 12 at 120),
    # so a k_ns term (-2 k_ns c^5 s) would not vanish here
    pair = assembly_row(vacancies([0, 4]), "pair", printed, None)
    assert pair["n_grains"] == 14
    Ag = (12 * K_N + 25 * (K_N + 3 * K_S) / 64) / (4 * 8 * SQRT3)
    assert close(pair["A111111"]["eq31a_fabric"], Ag, 1e-12)             # sums of a few doubles
    assert close(pair["A111111"]["consistent_fabric"], -Ag / 3, 1e-12)
    # sites 0, 1, 4 (a triangle) vacant: 11 bonds of each direction; no centre of inversion, so the k^3 coupling
    # enters d, and the total is the sum of the three parts
    tri = assembly_row(vacancies([0, 1, 4]), "triangle", printed, None)
    assert close(tri["A111111"]["eq31a_fabric"], (11 * K_N + 22 * (K_N + 3 * K_S) / 64) / (4 * 8 * SQRT3), 1e-12)
    d = tri["d_x1"]
    assert min(abs(x) for x in d["coupling"]) > 1e-3
    for j in range(2):
        assert close(tri["d_x1_total"][j], d["stiffness"][j] + d["inertia"][j] + d["coupling"][j], 1e-14)


@pytest.fixture
def fake_packings(monkeypatch):
    """Stand-ins for the tridisperse packing builder (a packing takes seconds to jam) and for the row of an
    assembly (measured by the two tests above): each records its arguments; the row is the assembly's name, grain
    count and the arguments it was given."""
    from grainmech.runtime import packing
    from grainmech.runtime.report import waves

    calls = []

    def tridisperse(n, seed, overlap):
        calls.append((n, seed, overlap))
        return _paper("A")

    def assembly_row(asm, label, printed, size):
        return {"assembly": label, "n_grains": int(asm.n_grains), "name": asm.name, "printed": printed,
                "size": size}
    monkeypatch.setattr(packing, "tridisperse", tridisperse)
    monkeypatch.setattr(waves, "assembly_row", assembly_row)
    return calls


def test_waves_data_rows_of_the_paper_assemblies_and_the_packings(fake_packings):
    from grainmech.runtime.report import paper_tables
    from grainmech.runtime.report.waves import waves_data

    mine = _paper("B")
    data = waves_data(sizes=[1152, 288], seeds=(7, 9), assemblies={(288, 9): mine})
    assert set(data) == {"k_n", "k_s", "overlap", "rows", "units"}
    assert data["k_n"] == K_N and data["k_s"] == K_S and data["overlap"] == 1e-2
    assert data["units"] == {"c": "GPa", "d": "kN (GPa mm^2)", "A": "kN"}
    labels = [r["assembly"] for r in data["rows"]]
    assert labels == ["A unit cell", "A 2x2", "B unit cell", "B 2x2", "C unit cell", "C 2x2",
                      "tridisperse N=1152 seed=7", "tridisperse N=1152 seed=9", "tridisperse N=288 seed=7",
                      "tridisperse N=288 seed=9"]
    # A: 1 x 2 sites; B: 2 x 4, one vacant; C: 2 x 6, two vacant; the 2x2 supercells four times; the packings
    # built by the stand-in are A (2 grains), the one passed in is B (7)
    assert [r["n_grains"] for r in data["rows"]] == [2, 8, 7, 28, 10, 40, 2, 2, 2, 7]
    assert [r["name"] for r in data["rows"][:6:2]] == ["A", "B", "C"]
    assert data["rows"][9]["name"] == "B"
    assert fake_packings == [(1152, 7, 1e-2), (1152, 9, 1e-2), (288, 7, 1e-2)]
    # Table 3's size for the packings only; the paper's tables as loaded
    assert [r["size"] for r in data["rows"]] == [None] * 6 + [1152, 1152, 288, 288]
    printed = paper_tables.load()
    assert all(r["printed"] == printed for r in data["rows"])


def test_waves_data_sizes_by_default_quick_and_seed(fake_packings, monkeypatch):
    from grainmech.runtime.report import waves
    from grainmech.runtime.report.reproduce import SEED

    assert (waves.SIZES, waves.QUICK_SIZES) == ((288, 1152, 4608), (288,))
    monkeypatch.setattr(waves, "SIZES", (20, 30))         # only the sizes' source is changed, not the rows
    monkeypatch.setattr(waves, "QUICK_SIZES", (40,))
    rows = [r["assembly"] for r in waves.waves_data()["rows"][6:]]
    assert rows == [f"tridisperse N=20 seed={SEED}", f"tridisperse N=30 seed={SEED}"]
    assert [r["assembly"] for r in waves.waves_data(quick=True)["rows"][6:]] == [f"tridisperse N=40 seed={SEED}"]
    assert [r["assembly"] for r in waves.waves_data(quick=True, sizes=())["rows"]][-1] == "C 2x2"
    assert fake_packings == [(20, SEED, 1e-2), (30, SEED, 1e-2), (40, SEED, 1e-2)]


def test_waves_section_with_and_without_validity(fake_packings, monkeypatch):
    from grainmech.runtime.report import wave_validity, waves

    asked = []

    def validity_section(quick):
        asked.append(quick)
        return "## Validity\n", {"models": ["cauchy"]}
    monkeypatch.setattr(wave_validity, "validity_section", validity_section)
    monkeypatch.setattr(waves, "waves_markdown", lambda data: f"table of {len(data['rows'])} rows\n")
    md, data = waves.waves_section(sizes=[50], seeds=(3,))
    assert "validity" not in data and asked == []
    assert [r["assembly"] for r in data["rows"]][-1] == "tridisperse N=50 seed=3"
    assert md == "table of 7 rows\n"
    md, data = waves.waves_section(quick=True, sizes=(), validity=True)
    assert asked == [True]
    assert data["validity"] == {"models": ["cauchy"]}
    assert md == "table of 6 rows\n\n## Validity\n"
    md, data = waves.waves_section(sizes=(), assemblies={(50, 3): _paper("C")}, validity=True)
    assert asked == [True, False]
    # quick without sizes: the quick sizes
    monkeypatch.setattr(waves, "SIZES", (70,))
    monkeypatch.setattr(waves, "QUICK_SIZES", (60,))
    md, data = waves.waves_section(quick=True, seeds=(3,), assemblies={(60, 3): _paper("C")})
    assert [r["assembly"] for r in data["rows"]][6:] == ["tridisperse N=60 seed=3"]
    md, data = waves.waves_section(sizes=(50,), seeds=(3,), assemblies={(50, 3): _paper("C")})
    assert data["rows"][-1]["name"] == "C"
    assert fake_packings == [(50, 3, 1e-2)]
