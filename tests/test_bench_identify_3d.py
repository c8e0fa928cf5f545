"""The identify-3d benchmark's bookkeeping: the power-law fit behind its 1e5 prediction, and (slow) a quick run."""

import math

import pytest

from grainmech.runtime.bench import identify_3d as b


def test_fit_recovers_an_exact_power_law_from_the_largest_rows():
    # y = 2 N^1.5 on the three largest rows; the small row sits on a floor and must not enter the fit
    rows = [{"n_spheres": 100, "t": 50.0}] + [{"n_spheres": n, "t": 2.0 * n**1.5} for n in (1000, 4000, 9000)]
    rows.append({"n_spheres": 20000, "error": "timed out"})
    fit = b.fit_power_law(rows, "t")
    assert fit["points"] == 3 and fit["exponent"] == pytest.approx(1.5, rel=1e-12)
    assert b.predict(fit, 1e5) == pytest.approx(2.0 * 1e5**1.5, rel=1e-10)
    assert b.fit_power_law(rows[:1], "t") is None and b.predict(None, 10) is None


def test_sphere_counts_of_the_fcc_cells_with_vacancies():
    # 4 sites per conventional cell, 5 % removed (rounded)
    assert b.spheres_of_cells(14) == 10976 - round(0.05 * 10976) == 10427
    assert b.spheres_of_cells(30) == 102600
    assert math.isclose(b.GOAL_CM_GB * 1024, 16384.0)


@pytest.mark.slow
def test_quick_run_reports_both_goals(tmp_path):
    res = b.run(out=tmp_path, quick=True, log=lambda *_: None)
    assert (tmp_path / "identify_3d.json").exists()
    assert [g["goal"] for g in res["goals"]] == ["C^M, C^m, A on 1e4 spheres under 60 s",
                                                 "C^M on 1e5 spheres under 10 min and 16 GB"]
    assert all("error" not in r for r in res["C_M_ladder"]["runs"])
    # the iterative C^M against the direct solver's of the same crystal (a different algorithm)
    assert res["C_M_cg"]["runs"][0]["max_relative_difference_from_direct"] < 1e-10
