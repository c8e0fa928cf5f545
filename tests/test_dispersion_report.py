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
    assert "| assembly | N | c (x1) |" in md and "Size objectivity" in md
    assert waves_markdown(data) == md
