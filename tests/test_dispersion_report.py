"""The waves section of the report (runtime.report.waves) on the paper's assemblies."""

import numpy as np

from grainmech.runtime.report.waves import waves_markdown, waves_section


def test_waves_section_on_A_B_C_sets_long_wave_and_paper_A_side_by_side():
    md, data = waves_section(sizes=())
    rows = {r["assembly"]: r for r in data["rows"]}
    for name in "ABC":
        u, s = rows[f"{name} unit cell"], rows[f"{name} 2x2"]
        np.testing.assert_allclose(s["c_x1"], u["c_x1"], rtol=1e-10)
        np.testing.assert_allclose(s["A111111"]["longwave"], u["A111111"]["longwave"], rtol=1e-9)
        # the long-wave constant is the fitted Lambda_11[n1^4]: along x1 the upper (longitudinal) branch's d
        # on these lattices (a_b = e1 at n = e1 and Lambda_11(e1) = A_111111)
        assert np.isclose(u["A111111"]["longwave"], u["d_x1_total"][1], rtol=1e-8)
    assert rows["A unit cell"]["d_range"][1] < 0                  # the hexagonal lattice softens
    assert rows["A unit cell"]["A111111"]["periodic"] > 0          # the experiments' A stiffens
    assert "| assembly | N | c (x1): T, L |" in md and "Size objectivity" in md
    assert "lower (transverse) then upper (longitudinal)" in md and "d = 1 mm" in md
    # round-off is printed as 0: A's unit cell has d inertia of its longitudinal branch ~1e-34 kN against a
    # d total of ~1.8 kN (the hexagonal lattice has no internal relaxation along x1)
    a_row = [ln for ln in md.splitlines() if ln.startswith("| A unit cell |")][0]
    cells = [c.strip() for c in a_row.split("|")]
    assert cells[6].endswith(", 0") and "e-3" not in a_row
    assert waves_markdown(data) == md
    # the consistent long-wave form beside eq. (31a): by hand, the k^4 term of 1 - cos(k.l) is -(k.l)^4/24 against
    # the (k.l)^4/8 of eq. (31a)'s squared second-order term, so A^c = -(1/3) A^g at the same fabric; on A (one
    # grain per primitive cell, no internal relaxation) it is the exact long-wave A_111111 (= d_L along x1)
    for name in "ABC":
        a = rows[f"{name} unit cell"]["A111111"]
        assert np.isclose(a["consistent_fabric"], -a["eq31a_fabric"] / 3, rtol=1e-12)
    assert np.isclose(rows["A unit cell"]["A111111"]["consistent_fabric"], rows["A unit cell"]["d_x1_total"][1],
                      rtol=1e-9)
    assert "consistent closed form, fabric" in md and "d = Lambda - c l^2" in md


def test_seed_statistics_mean_std_and_slope_by_hand():
    from grainmech.runtime.report.waves import seed_markdown, seed_statistics

    def row(n, cT, dL, paper):
        return {"n_grains": n, "c_x1": [cT, 2 * cT], "d_x1_total": [-1.0, dL],
                "A111111": {"longwave": dL, "paper": paper, "periodic": 3.0, "eq31a_fabric": 7.0}}

    rows = [row(100, 1.0, -2.0, 4.0), row(100, 3.0, -4.0, 4.0), row(400, 2.0, -3.0, 2.0), row(400, 2.0, -3.0, 2.0)]
    st = seed_statistics(rows)
    assert st["sizes"] == [100, 400] and st["n_seeds"] == [2, 2]
    q = st["quantities"]["c_T (x1)"]
    assert q["mean"] == [2.0, 2.0] and np.isclose(q["std"][0], np.sqrt(2.0)) and q["std"][1] == 0.0
    assert np.isclose(q["slope"], 0.0)
    # paper A halves when N grows 4 times: slope log(1/2)/log(4) = -1/2
    assert np.isclose(st["quantities"]["A_111111 paper (eq. 27)"]["slope"], -0.5)
    assert st["quantities"]["d_L (x1)"]["mean"] == [-3.0, -3.0]
    md = "\n".join(seed_markdown(st))
    assert "| c_T (x1) | GPa | 2 +- 1.4 | 2 +- 0 | +0.00 |" in md
