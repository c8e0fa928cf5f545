"""The report's numbers by hand: the diameter the printed A implies, units and the near-zero rule, which
differences need a finding, and the paper's computable claims (runtime/report/diameter.py, rows.py,
findings.py, claims.py).

Expected values are the paper's printed tables (``derive/data/paper_tables.csv``), hand arithmetic on small
made-up rows, and the rules the modules' docstrings state (5 % near-zero fraction, 10 % large difference, 5 %
outlier of the diameter fit, half a unit of the last printed digit).  Written for the mutants of
``tools/mutation.py`` ``report_diameter``, ``report_rows``, ``report_findings`` and ``report_claims``
(test_reproduce.py reaches the same functions through a whole reproduction, minutes a run).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainmech.derive import notation, paper_tables
from grainmech.derive.paper_tables import PaperValue
from grainmech.runtime.report import diameter

# the fitted factor is a median of ratios of a few products: a few ulp of round-off; 1e-12 leaves a margin of 1e3
RTOL = 1e-12


# ----------------------------------------------------------------------------- diameter


def test_fit_scale_is_the_median_ratio_with_the_misfit_of_the_entries_within_five_percent():
    # ratios 2, 2, 2.1, 5: median 2.05; misfits 0.05/2, 0.1/4, 0.15/6.3 and 5.9/10 (an outlier, index 3)
    f, misfit, out = diameter.fit_scale([(2.0, 1.0), (4.0, 2.0), (6.3, 3.0), (10.0, 2.0)])
    assert f == pytest.approx(2.05, rel=RTOL)
    assert misfit == pytest.approx(0.025, rel=RTOL)
    assert out == [3] and isinstance(f, float) and isinstance(misfit, float)
    assert all(isinstance(k, int) for k in out)


def test_fit_scale_keeps_an_entry_exactly_at_the_outlier_bound():
    # median 1 of ratios 1, 1, 1, 20/21; the last entry misfits |21 - 20| / 20 = 0.05 exactly: at the bound, kept
    assert diameter.OUTLIER == 0.05
    f, misfit, out = diameter.fit_scale([(1.0, 1.0), (3.0, 3.0), (5.0, 5.0), (20.0, 21.0)])
    assert f == 1.0 and out == [] and misfit == pytest.approx(0.05, rel=RTOL)
    # 21.2 against 20 misfits 6 %: out
    f, misfit, out = diameter.fit_scale([(1.0, 1.0), (3.0, 3.0), (5.0, 5.0), (20.0, 21.2)])
    assert out == [3] and misfit == 0.0
    # a looser bound given keeps it
    assert diameter.fit_scale([(1.0, 1.0), (3.0, 3.0), (5.0, 5.0), (20.0, 21.2)], outlier=0.07)[2] == []


def test_fit_scale_with_every_entry_an_outlier_has_no_misfit():
    # ratios 1 and 3: median 2, misfits |2 - 1| / 1 = 1 and |2 - 3| / 3 = 1/3
    f, misfit, out = diameter.fit_scale([(1.0, 1.0), (3.0, 1.0)])
    assert f == 2.0 and math.isnan(misfit) and out == [0, 1]


def _A_from_printed(name: str, d: float, printed=None) -> np.ndarray:
    """Our A at d = 1 mm (kN) that gives Table 1's printed A (N) exactly at diameter ``d``: printed / (1e3 d^2)."""
    printed = paper_tables.load() if printed is None else printed
    A = np.zeros((8, 8))
    for v in printed:
        if v.table == 1 and v.assembly == name and v.component.startswith("A_"):
            _, i, j = notation.parse_component(v.component)
            A[i, j] = v.value / (1e3 * d * d)
    return A


@pytest.mark.parametrize("name, rows, n", [("B", 4, 13), ("C", 6, 18)])
def test_the_printed_A_of_B_and_C_give_back_the_diameter_they_were_made_at(name, rows, n):
    # Table 1 prints 18 A entries of B and C; 5 of B are 0.0 (A_111211, A_111212, A_112211, A_111222, A_122211)
    # and are not used; at d = 1 / (2 sqrt 3) mm B's cell (4 rows of height sqrt(3)/2 d) is 1 mm high
    d = 1 / (rows / 2 * math.sqrt(3))
    fit = diameter.implied_diameter(name, _A_from_printed(name, d))
    assert set(fit) == {"d", "d2", "n", "misfit", "outliers", "cell_height"}
    assert fit["d"] == pytest.approx(d, rel=RTOL) and fit["d2"] == pytest.approx(d * d, rel=RTOL)
    assert fit["n"] == n and fit["outliers"] == [] and fit["misfit"] < 1e-12
    assert fit["cell_height"] == pytest.approx(1.0, rel=RTOL)


def test_a_mis_printed_entry_is_named_and_does_not_move_the_diameter():
    d = 1 / (2 * math.sqrt(3))
    A = _A_from_printed("B", d)
    _, i, j = notation.parse_component("A_212222")
    A[i, j] *= 2.0                                   # ours twice the printed: misfit 1, an outlier
    fit = diameter.implied_diameter("B", A)
    assert fit["outliers"] == ["A_212222"] and fit["n"] == 13
    assert fit["d"] == pytest.approx(d, rel=RTOL) and fit["misfit"] < 1e-12


def test_assembly_A_has_no_printed_A_and_no_diameter():
    assert diameter.implied_diameter("A", np.ones((8, 8))) is None


def test_only_table_1_s_non_zero_A_of_the_assembly_enter_the_fit():
    # three printed A entries of C at d = 0.5 mm (factor 0.25), ours off by 0, +2 % and -1 %: ratios 0.25 / (1 + e),
    # median 0.25 (the unperturbed one), misfits |e| = 0, 0.02, 0.01; a zero entry, a C^M entry, a Table 3 entry
    # and another assembly's entry, each with a value that would change the median, are not used
    printed = [PaperValue(1, "A_111111", "C", "unit cell", 10.0, "N"),
               PaperValue(1, "A_112112", "C", "unit cell", 20.0, "N"),
               PaperValue(1, "A_122122", "C", "unit cell", 30.0, "N"),
               PaperValue(1, "A_211211", "C", "unit cell", 0.0, "N"),
               PaperValue(1, "C^M_11", "C", "unit cell", 1e6, "GPa"),
               PaperValue(3, "A_212212", "C", "RVE", 1e6, "1e-5 kN"),
               PaperValue(1, "A_212212", "B", "unit cell", 1e6, "N")]
    A = np.full((8, 8), 1e-9)
    for comp, p, e in (("A_111111", 10.0, 0.0), ("A_112112", 20.0, 0.02), ("A_122122", 30.0, -0.01)):
        _, i, j = notation.parse_component(comp)
        A[i, j] = p / (1e3 * 0.25) * (1 + e)
    fit = diameter.implied_diameter("C", A, printed)
    assert fit["n"] == 3 and fit["outliers"] == []
    assert fit["d2"] == pytest.approx(0.25, rel=RTOL) and fit["d"] == pytest.approx(0.5, rel=RTOL)
    assert fit["misfit"] == pytest.approx(0.02, rel=1e-9)   # (1 + e) / (1 + 0) - 1: a few ulp over 0.02
    assert fit["cell_height"] == pytest.approx(6 * math.sqrt(3) / 2 * 0.5, rel=RTOL)
    # assembly A's cell has 2 rows: with printed A entries of its own (none in the paper) its cell is 2 sqrt(3)/2 d
    mine = [PaperValue(1, "A_111111", "A", "unit cell", 10.0, "N")]
    fit = diameter.implied_diameter("A", _A_from_printed("A", 0.5, mine), mine)
    assert fit["d"] == pytest.approx(0.5, rel=RTOL) and fit["cell_height"] == pytest.approx(2 * math.sqrt(3) / 2 * 0.5,
                                                                                            rel=RTOL)


# ----------------------------------------------------------------------------- rows


def test_component_names_map_to_their_tensor_and_anything_else_is_refused():
    from grainmech.runtime.report.rows import tensor_of

    cases = {"C^M_11": "C^M", "C^m_23": "C^m", "A_111112": "A", "K_n^M": "K^M", "K_ns^m": "K^m", "K_s^g": "K^g",
             "G": "G"}
    assert {c: tensor_of(c) for c in cases} == cases
    for bad in ("K_n", "C_11", "GG", "B_11"):
        with pytest.raises(ValueError) as e:
            tensor_of(bad)
        assert str(e.value) == f"not a component name of the report: {bad!r}"


def test_the_documented_units_and_printed_factors():
    from grainmech.runtime.report import rows

    assert rows.RUNTIME_UNITS == {"C^M": "GPa", "C^m": "GPa", "A": "kN", "K^M": "kN/mm", "K^m": "kN/mm",
                                  "K^g": "kN/mm", "G": "kN mm"}
    assert rows.PRINTED_PER_RUNTIME == {("GPa", "GPa"): 1.0, ("kN", "N"): 1e3, ("kN", "1e-5 kN"): 1e5,
                                        ("kN/mm", "kN/mm"): 1.0, ("kN mm", "N mm"): 1e3}
    assert rows.NEAR_ZERO == 0.05 and rows.TENSOR_ORDER == ("C^M", "C^m", "A", "K^M", "K^m", "K^g", "G")


@pytest.mark.parametrize("table, comp, printed, ours, unit, paper_unit, paper", [
    ("1", "A_111111", 8.2, 0.0082, "kN", "N", 8.2e-3),             # Table 1's A in N: 8.2 N = 0.0082 kN
    ("3", "A_111111", 26.0, 2.6e-4, "kN", "1e-5 kN", 2.6e-4),       # Table 3's scaled unit: 26 x 1e-5 kN
    ("1", "C^M_11", 26.5, 26.52, "GPa", "GPa", 26.5),
    ("4", "K_n^M", 15.2, 15.0, "kN/mm", "kN/mm", 15.2),
    ("4", "G", 3.0, 0.003, "kN mm", "N mm", 3e-3),                   # 3 N mm = 0.003 kN mm
])
def test_a_row_keeps_the_runtime_unit_and_prints_in_the_papers(table, comp, printed, ours, unit, paper_unit, paper):
    from grainmech.runtime.report.rows import make_row

    r = make_row(table, comp, "B", "unit cell", printed, ours, paper_unit, note="n")
    assert (r.table, r.component, r.assembly, r.column, r.note) == (table, comp, "B", "unit cell", "n")
    assert r.unit == unit and r.paper_unit == paper_unit
    assert r.paper == pytest.approx(paper, rel=RTOL) and r.ours == ours
    assert r.printed(r.paper) == pytest.approx(printed, rel=RTOL) and r.printed(None) is None
    assert (r.abs_diff, r.rel_diff, r.near_zero, r.scatter) == (None, None, False, None)


def test_a_row_without_a_printed_or_a_finite_value_holds_none():
    from grainmech.runtime.report.rows import make_row

    r = make_row("4", "K_n^m", "A", "inverted", None, float("nan"), "kN/mm")
    assert r.paper is None and r.ours is None and r.note == ""
    assert make_row("4", "K_n^m", "A", "inverted", 1.0, float("inf"), "kN/mm").ours is None
    assert make_row("4", "K_n^m", "A", "inverted", 1.0, None, "kN/mm").ours is None
    r = make_row("4", "K_n^m", "A", "inverted", 1.0, np.float64(2.0), "kN/mm")
    assert r.ours == 2.0 and type(r.ours) is float


def _classified(entries):
    """Rows of (table, component, assembly, column, printed, ours) in GPa, classified."""
    from grainmech.runtime.report.rows import classify, make_row

    rows = [make_row(t, c, a, col, p, o, "GPa") for t, c, a, col, p, o in entries]
    classify(rows)
    return rows


def test_the_near_zero_rule_by_hand():
    # one group (Table 1, C^M, B, unit cell) whose largest printed magnitude is |-20| = 20: the near-zero bound is
    # 5 % of it, 1.0 GPa; C^m of B is another group (largest 2), so its 0.5 GPa entry is not near zero
    r = _classified([("1", "C^M_11", "B", "unit cell", -20.0, -18.0),   # rel (-18 + 20) / 20 = +0.1
                     ("1", "C^M_22", "B", "unit cell", 1.0, 1.5),       # |paper| 1.0 at the bound: not near zero
                     ("1", "C^M_33", "B", "unit cell", 4.0, 0.9),       # ours 0.9 < 1.0: near zero
                     ("1", "C^M_12", "B", "unit cell", 0.0, 0.04),      # printed 0: near zero
                     ("1", "C^M_13", "B", "unit cell", 0.9, 3.0),       # paper 0.9 < 1.0: near zero
                     ("1", "C^m_11", "B", "unit cell", 2.0, 2.5),
                     ("1", "C^m_22", "B", "unit cell", 0.5, 0.4),       # 0.4 > 5 % of 2 = 0.1
                     ("1", "C^M_23", "B", "unit cell", None, 7.0),      # not printed: no difference, no scale
                     ("1", "C^M_23", "C", "unit cell", 3.0, None)])     # not computed: no difference
    by = {(x.component, x.assembly): x for x in r}
    assert by[("C^M_11", "B")].abs_diff == 2.0 and by[("C^M_11", "B")].rel_diff == pytest.approx(0.1, rel=RTOL)
    assert by[("C^M_11", "B")].near_zero is False
    x = by[("C^M_22", "B")]
    assert (x.near_zero, x.abs_diff, x.rel_diff) == (False, 0.5, 0.5)
    for comp, diff in (("C^M_33", 0.9 - 4.0), ("C^M_12", 0.04), ("C^M_13", 3.0 - 0.9)):
        x = by[(comp, "B")]
        assert x.near_zero is True and x.rel_diff is None and x.abs_diff == pytest.approx(diff, rel=RTOL)
    assert by[("C^m_22", "B")].near_zero is False and by[("C^m_22", "B")].rel_diff == pytest.approx(-0.2, rel=RTOL)
    for k in (("C^M_23", "B"), ("C^M_23", "C")):
        assert (by[k].abs_diff, by[k].rel_diff, by[k].near_zero) == (None, None, False)


def test_the_near_zero_scale_is_per_table_assembly_and_column():
    # the same component at 0.5 GPa beside a 20 GPa entry of another table, assembly or column is not near zero
    # there: each group's scale is its own largest printed magnitude (0.5, so 5 % of it is 0.025)
    base = ("1", "C^M_11", "B", "unit cell", 20.0, 20.0)
    for other in (("2", "C^M_22", "B", "unit cell"), ("1", "C^M_22", "C", "unit cell"),
                  ("1", "C^M_22", "B", "RVE")):
        r = _classified([base, (*other, 0.5, 0.45)])
        assert r[1].near_zero is False and r[1].rel_diff == pytest.approx(-0.1, rel=RTOL)
    # within the group it is: 0.45 < 1.0
    r = _classified([base, ("1", "C^M_22", "B", "unit cell", 0.5, 0.45)])
    assert r[1].near_zero is True and r[1].rel_diff is None


def test_the_reproduction_lists_a_table_and_its_json_keeps_runtime_units():
    from grainmech.runtime.report.rows import Reproduction, classify, make_row

    rep = Reproduction(meta={"seed": 1})
    rep.rows = [make_row("1", "A_111111", "B", "unit cell", 8.2, 0.008, "N"),
                make_row("4", "K_n^M", "A", "inverted", 15.2, float("nan"), "kN/mm"),
                make_row("1", "C^M_11", "B", "unit cell", 19.9, 19.0, "GPa")]
    classify(rep.rows)
    rep.rows[2].abs_diff = float("inf")              # a non-finite float is written as null
    rep.findings, rep.claims = [{"topic": "t"}], [{"where": "w"}]
    assert [r.component for r in rep.table("1")] == ["A_111111", "C^M_11"] and rep.table("9") == []
    d = rep.to_json_dict()
    assert set(d) == {"tables", "findings", "claims", "meta"}
    assert d["findings"] == [{"topic": "t"}] and d["claims"] == [{"where": "w"}] and d["meta"] == {"seed": 1}
    assert list(d["tables"]) == ["1", "4"] and len(d["tables"]["1"]) == 2
    a = d["tables"]["1"][0]
    assert set(a) == {"component", "assembly", "column", "paper", "ours", "unit", "paper_unit", "abs_diff",
                      "rel_diff", "near_zero", "note", "scatter", "tensor"}
    assert a["tensor"] == "A" and a["unit"] == "kN" and a["paper_unit"] == "N"
    assert a["paper"] == pytest.approx(8.2e-3, rel=RTOL) and a["ours"] == 0.008
    assert a["rel_diff"] == pytest.approx((0.008 - 8.2e-3) / 8.2e-3, rel=1e-9)   # a difference of nearby numbers
    assert d["tables"]["1"][1]["abs_diff"] is None and d["tables"]["1"][1]["tensor"] == "C^M"
    assert d["tables"]["4"][0]["ours"] is None and d["tables"]["4"][0]["tensor"] == "K^M"
    assert Reproduction().rows == [] and Reproduction().assemblies == {}
