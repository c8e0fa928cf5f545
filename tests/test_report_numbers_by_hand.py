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


# ----------------------------------------------------------------------------- findings


def _rep(entries, meta=None):
    """A classified reproduction of (table, component, assembly, column, printed, ours in the runtime unit,
    printed unit[, note]) rows."""
    from grainmech.runtime.report.rows import Reproduction, classify, make_row

    rep = Reproduction(meta=meta or {"seed": 2015, "seeds": [2015, 2016]})
    rep.rows = [make_row(t, c, a, col, p, o, u, *rest) for t, c, a, col, p, o, u, *rest in entries]
    classify(rep.rows)
    return rep


def test_a_row_s_key_names_table_component_assembly_and_column():
    from grainmech.runtime.report import findings

    rep = _rep([("2", "C^M_11", "288", "RVE", 20.0, 19.0, "GPa")])
    assert findings.key(rep.rows[0]) == "2|C^M_11|288|RVE"
    assert findings.LARGE == 0.10


def test_large_differences_by_the_relative_and_the_near_zero_rules():
    from grainmech.runtime.report import findings

    # group scale 20 GPa (near-zero bound 1.0 GPa): rel 1/10 exactly at LARGE is not large, 1.5 / 10 and -4 / 20
    # are; near zero (printed 0) the absolute difference decides: 1.0 at the bound is not large, 1.5 and -1.5 are
    rep = _rep([("1", "C^M_11", "B", "unit cell", 20.0, 16.0, "GPa"),
                ("1", "C^M_22", "B", "unit cell", 10.0, 11.0, "GPa"),
                ("1", "C^M_33", "B", "unit cell", 10.0, 11.5, "GPa"),
                ("1", "C^M_12", "B", "unit cell", 0.0, 1.0, "GPa"),
                ("1", "C^M_13", "B", "unit cell", 0.0, 1.5, "GPa"),
                ("1", "C^M_23", "B", "unit cell", 0.0, -1.5, "GPa"),
                ("1", "C^m_11", "B", "unit cell", None, 5.0, "GPa"),
                # another group (C): its own scale 2, bound 0.1; 0.15 near zero is large there
                ("1", "C^M_11", "C", "unit cell", 2.0, 2.0, "GPa"),
                ("1", "C^M_12", "C", "unit cell", 0.0, 0.15, "GPa")])
    got = [findings.key(r) for r in findings.large(rep)]
    assert got == ["1|C^M_11|B|unit cell", "1|C^M_33|B|unit cell", "1|C^M_13|B|unit cell", "1|C^M_23|B|unit cell",
                   "1|C^M_12|C|unit cell"]
    # a near-zero row whose group has no printed scale (printed 0 only): any difference is large
    assert [r.component for r in findings.large(_rep([("4", "K_ns^g", "B", "inverted", 0.0, 1e-9, "kN/mm")]))] == \
        ["K_ns^g"]
    assert findings.scale_of(rep.rows) == {("1", "C^M", "B", "unit cell"): 20.0, ("1", "C^M", "C", "unit cell"): 2.0}


@pytest.mark.parametrize("printed, half", [(0.3, 0.05), (0.041, 0.0005), (26.5, 0.05), (74.0, 0.05), (0.0, 0.05),
                                           (-1.5, 0.05), (123.456, 0.0005), (1e-05, 5e-06), (1.5e-07, 5e-09),
                                           (2.25e-05, 5e-08), (1e16, 5e15), (3, 0.05)])
def test_half_a_unit_of_the_last_printed_digit(printed, half):
    from grainmech.runtime.report.findings import half_unit

    # repr: '1e-05' has no decimals (half 0.5e-5), '1.5e-07' one (0.5e-8), '2.25e-05' two (0.5e-7); the tables
    # print at least one decimal, so 74 is read as 74.0
    assert half_unit(printed) == pytest.approx(half, rel=RTOL)


def test_uncovered_lists_the_large_differences_no_finding_explains():
    from grainmech.runtime.report import findings

    rep = _rep([("1", "A_111111", "B", "unit cell", 8.2, 0.0123, "N"),       # 12.3 N against 8.2: +50 %
                ("3", "A_111111", "288", "RVE", 26.0, 4.0e-4, "1e-5 kN"),     # 40 against 26
                ("4", "K_n^M", "A", "inverted", 15.2, 17.5, "kN/mm"),
                ("4", "K_s^M", "A", "inverted", 7.6, 7.7, "kN/mm")])          # 1.3 %: not large
    rep.findings = [{"topic": "t", "text": "x", "rows": ["4|K_n^M|A|inverted"]}, {"topic": "no rows", "text": "y"}]
    (f,) = findings.uncovered(rep)
    assert f["topic"] == "Differences without an explanation"
    assert f["text"] == ("These differences exceed the report's threshold and no finding above explains them: "
                         "Table 1 A_111111 of B (unit cell): paper 8.2, ours 12.3 N; "
                         "Table 3 A_111111 of 288 (RVE): paper 26, ours 40 1e-5 kN.")
    assert f["rows"] == ["1|A_111111|B|unit cell", "3|A_111111|288|RVE"]
    rep.findings.append({"topic": "u", "text": "z", "rows": ["1|A_111111|B|unit cell", "3|A_111111|288|RVE"]})
    assert findings.uncovered(rep) == []


def _regular_case():
    from types import SimpleNamespace

    # Table 1: C^M / C^m beside the paper (largest |difference| -0.3 GPa at C^M_11 of B); A in N, ours in kN;
    # Table 4: K_n^M of A 20 -> ours 17.5 (ratio 0.875), of B 10 -> 12.5 (1.25), of C printed 0 (no ratio);
    # Table 2: model results of C^m_12 copied from C^M_12 for 288 and 1152, not for 576
    rep = _rep([("1", "C^M_11", "B", "unit cell", 19.9, 19.6, "GPa"),
                ("1", "C^m_11", "B", "unit cell", 1.6, 1.75, "GPa"),
                ("1", "C^M_11", "C", "unit cell", 17.7, 17.9, "GPa"),
                ("1", "A_111111", "B", "unit cell", 8.2, 0.0083, "N"),
                ("1", "A_212222", "B", "unit cell", 59.8, 0.035, "N"),
                ("1", "A_212222", "C", "unit cell", 59.8, 0.0601, "N"),
                ("1", "A_221222", "B", "unit cell", 59.8, 0.0598, "N"),
                ("1", "A_221222", "C", "unit cell", 59.8, 0.030, "N"),
                ("1", "A_112112", "B", "unit cell", 24.7, 0.0247, "N"),
                ("1", "A_112112", "C", "unit cell", 14.6, 0.020, "N"),
                ("1", "A_111211", "B", "unit cell", 0.0, 0.0021, "N", "printed as 'otherwise 0.0'"),
                ("1", "A_121121", "C", "unit cell", 0.0, -0.0043, "N", "printed as 'otherwise 0.0'"),
                ("1", "A_111212", "C", "unit cell", 30.0, 0.01, "N", "another note"),
                ("4", "K_n^M", "A", "inverted", 20.0, 17.5, "kN/mm"),
                ("4", "K_s^M", "A", "inverted", 10.0, 8.75, "kN/mm"),
                ("4", "K_n^m", "A", "inverted", 1.0, 0.0, "kN/mm"),
                ("4", "K_n^M", "B", "inverted", 10.0, 12.5, "kN/mm"),
                ("4", "K_s^M", "B", "inverted", 5.0, 6.25, "kN/mm"),
                ("4", "K_n^M", "C", "inverted", 0.0, 9.0, "kN/mm"),
                ("4", "K_n^m", "B", "inverted", 5.0, 6.0, "kN/mm"),
                ("4", "K_s^m", "B", "inverted", 2.0, 2.5, "kN/mm"),
                ("4", "K_ns^m", "B", "inverted", 0.0, 0.1, "kN/mm"),
                ("4", "K_n^g", "B", "inverted", 2.0, 12.5, "kN/mm"),       # / (4 x 1.25^2) = 2.0: agrees
                ("4", "K_s^g", "B", "inverted", 1.0, -6.25, "kN/mm"),      # -1.0: the opposite sign
                ("4", "K_ns^g", "B", "inverted", 0.3, 1.25, "kN/mm"),      # 0.2 against 0.3: does not agree
                ("4", "K_n^g", "C", "inverted", 2.0, 12.5, "kN/mm"),
                ("2", "C^m_12", "288", "model results", 2.8, 0.2, "GPa"),
                ("2", "C^M_12", "288", "model results", 2.8, 2.7, "GPa"),
                ("2", "C^m_12", "576", "model results", 0.2, 0.2, "GPa"),
                ("2", "C^M_12", "576", "model results", 3.1, 3.0, "GPa"),
                ("2", "C^m_12", "1152", "model results", 3.0, 0.2, "GPa"),
                ("2", "C^M_12", "1152", "model results", 3.0, 2.9, "GPa"),
                ("2", "C^m_12", "1152", "RVE", 3.0, 0.2, "GPa"),
                ("2", "C^M_12", "1152", "RVE", 3.0, 2.9, "GPa")])
    regular = {name: SimpleNamespace(fabric=SimpleNamespace(l2N_p=l2)) for name, l2 in
               (("A", 4.0), ("B", 2.0), ("C", 1.0))}
    fits = {"B": {"d": 0.288675, "n": 13, "outliers": ["A_212222", "A_221222"], "misfit": 0.0042, "cell_height": 1.0},
            "C": {"d": 0.19245, "n": 18, "outliers": [], "misfit": 0.012, "cell_height": 0.99999}}
    return rep, regular, fits


def test_the_regular_assemblies_findings_by_hand():
    from grainmech.runtime.report import findings

    rep, regular, fits = _regular_case()
    f = findings.regular_findings(rep, regular, fits)
    topics = [x["topic"] for x in f]
    assert topics == ["Diameter of assembly B", "Diameter of assembly C", "Table 1, C^M and C^m",
                      "Table 4, K^M of A", "Table 4, K^M of B", "Table 4, K^m and K^g of B",
                      "Table 2, model results of C^m_12", "Table 1, A_112112 of C", "Table 1, A_212222 of B",
                      "Table 1, A_221222 of C",
                      "Table 1, 'otherwise 0.0'"]
    by = {x["topic"]: x for x in f}
    tail = ("The unit cell is then {h} mm high: the printed A values of B and C are those of unit cells 1 mm high "
            "(d = 1/(2 sqrt 3) mm for B, 1/(3 sqrt 3) mm for C). Table 1's 'ours' A values of {n} use this fitted d.")
    assert by["Diameter of assembly B"] == {
        "topic": "Diameter of assembly B", "rows": [],
        "text": "The paper does not state the disk diameter; A scales with d^2. One scale factor (the median of the "
                "printed/ours ratios of the 13 printed non-zero A entries of B) gives d = 0.2887 mm; 11 entries then "
                "agree within 0.4% (the printed rounding), and A_212222, A_221222 do not (see below). "
                + tail.format(h="1.0000", n="B")}
    assert by["Diameter of assembly C"]["text"] == (
        "The paper does not state the disk diameter; A scales with d^2. One scale factor (the median of the "
        "printed/ours ratios of the 18 printed non-zero A entries of C) gives d = 0.1925 mm; 18 entries then agree "
        "within 1.2% (the printed rounding). " + tail.format(h="1.0000", n="C"))
    t1 = by["Table 1, C^M and C^m"]
    assert t1["text"] == ("3 printed C^M/C^m values of A, B, C: largest difference -0.300 GPa at C^M_11 of B (paper "
                          "19.9, ours 19.600); the table prints one decimal.")
    assert t1["rows"] == ["1|C^M_11|B|unit cell", "1|C^m_11|B|unit cell", "1|C^M_11|C|unit cell"]
    kA = by["Table 4, K^M of A"]
    assert kA["text"] == ("Paper K_n^M = 20, ours 17.500 kN/mm with the measured l^2 N_p = 4.0000. The printed C^M of "
                          "Table 1 (which we reproduce) and eq. (35) give the paper's value only with l^2 N_p = 3.5000 "
                          "(0.8750 x ours): the paper does not say how it measured its fabric, and this ratio is what "
                          "its K^M implies.")
    assert kA["rows"] == ["4|K_n^M|A|inverted", "4|K_s^M|A|inverted"]
    assert "l^2 N_p = 2.5000 (1.2500 x ours)" in by["Table 4, K^M of B"]["text"]
    kg = by["Table 4, K^m and K^g of B"]
    # rM = 1.25, 4 rM^2 = 6.25
    assert kg["text"] == (
        "Ours / paper: K_n^m 1.20, K_s^m 1.25, the same 1.25 as K^M within the printed digits, so K^m follows the "
        "same unstated fabric (l^2 N_p 1.25 x ours). K^g: K_n^g 6.2, K_s^g -6.2, K_ns^g 4.2. Two factors are known: "
        "4 from eq. (37)'s printed prefactor (1/16) l^4 N_p against eq. (31a)'s 1/64 (an inversion with the printed "
        "prefactor returns constants 4 times smaller), and 1.25^2 = 1.56 if the paper's l^4 N_p scales as the square "
        "of the l^2 N_p its K^M implies. Ours divided by both (6.2): K_n^g 2 against 2 (agrees within the printed "
        "digit); K_s^g -1 against 1 (has the printed magnitude but the opposite sign); K_ns^g 0.2 against 0.3 (does "
        "not agree). A sign opposite to ours in K_ns^g is what eq. (37)'s printed -2k_ns in the i = l = 2 block "
        "gives (see the appendix findings). The rest the printed tables cannot resolve: the paper gives no fabric "
        "and one or two digits of K^g.")
    assert kg["rows"] == ["4|K_n^m|B|inverted", "4|K_s^m|B|inverted", "4|K_n^g|B|inverted", "4|K_s^g|B|inverted",
                          "4|K_ns^g|B|inverted"]
    t2 = by["Table 2, model results of C^m_12"]
    assert t2["text"].endswith("a copy error in the paper's Table 2 (assemblies 288, 1152 here).")
    assert t2["text"].startswith("The printed 'model results' of C^m_12 (2.8, 3.1, 3.0 GPa) repeat those of C^M_12 "
                                 "while the unit cell and RVE columns print 0.1-0.2 GPa:")
    assert t2["rows"] == ["2|C^m_12|288|model results", "2|C^m_12|576|model results", "2|C^m_12|1152|model results"]
    # A_112112 of C: 20 N against 14.6 (+37.0 %), B prints another value; A_212222 of B: 35 against 59.8 (-41.5 %),
    # which C prints too
    assert by["Table 1, A_112112 of C"] == {"topic": "Table 1, A_112112 of C", "rows": ["1|A_112112|C|unit cell"],
                                            "text": "Paper 14.6 N, ours 20.00 N (+37.0%)."}
    assert by["Table 1, A_212222 of B"]["text"] == (
        "Paper 59.8 N, ours 35.00 N (-41.5%). The printed value equals the one printed for C (59.8 N), and ours for "
        "B agrees with every other entry of B at the same diameter: a copy error in Table 1.")
    assert by["Table 1, A_221222 of C"]["text"] == (
        "Paper 59.8 N, ours 30.00 N (-49.8%). The printed value equals the one printed for B (59.8 N), and ours for "
        "C agrees with every other entry of C at the same diameter: a copy error in Table 1.")
    un = by["Table 1, 'otherwise 0.0'"]
    assert un["text"] == ("2 A components of B/C that Table 1 covers by 'otherwise 0.0' are not zero in ours "
                          "(largest A_121121 of C: -4.30 N). They are the duplicates 121 = 112 and 221 = 212 that the "
                          "experiments of eq. (27) must produce, since J = l l / 2 is symmetric, and their mirror "
                          "entries below the printed ones; Table 1 lists one of each pair.")
    assert un["rows"] == ["1|A_111211|B|unit cell", "1|A_121121|C|unit cell"]


def test_the_sign_verdict_of_k_g_holds_at_half_a_printed_unit():
    # printed 1e16 (repr '1e+16': half a unit 5e15, which a double holds exactly, as 1.5e16, 0.5e16, 9.375e16):
    # ours 9.375e16 / 6.25 = 1.5e16 is exactly half a unit above it: agrees; -1.5e16 is the opposite sign at it
    from grainmech.runtime.report import findings

    rep, regular, fits = _regular_case()
    for r in rep.rows:
        if (r.component, r.assembly) in (("K_n^g", "B"), ("K_s^g", "B")):
            r.paper = 1e16
            r.ours = 9.375e16 if r.component == "K_n^g" else -9.375e16
    text = {x["topic"]: x["text"] for x in findings.regular_findings(rep, regular, {})}["Table 4, K^m and K^g of B"]
    assert ("K_n^g 1.5e+16 against 1e+16 (agrees within the printed digit); K_s^g -1.5e+16 against 1e+16 (has the "
            "printed magnitude but the opposite sign)") in text


def test_without_printed_ratios_the_regular_findings_say_less():
    from grainmech.runtime.report import findings

    rep, regular, fits = _regular_case()
    rep.rows = [r for r in rep.rows if r.table == "1" and r.tensor != "A"]
    f = findings.regular_findings(rep, regular, {})
    assert [x["topic"] for x in f] == ["Table 1, C^M and C^m"]


def _isotropic_C(c11: float, c12: float) -> np.ndarray:
    # 2-D isotropic Voigt matrix (engineering shear): C_33 = (C_11 - C_12) / 2; its rotation average is itself
    return np.array([[c11, c12, 0.0], [c12, c11, 0.0], [0.0, 0.0, (c11 - c12) / 2]])


def _A11(a11: float) -> np.ndarray:
    A = np.full((8, 8), 1e-5)
    A[0, 0] = a11
    return A


def _printed_with_other_columns(*more):
    # other columns of Tables 2 and 3 printed after the RVE's, with values no finding of the RVE may show
    return paper_tables.load() + [PaperValue(2, "C^M_11", "288", "unit cell", 99.0, "GPa"),
                                  PaperValue(3, "A_111111", "288", "unit cell", 1.0, "1e-5 kN"), *more]


def _tridisperse_case():
    from types import SimpleNamespace

    from grainmech.runtime.assembly import paper_assembly

    def res(l2, C_M=None, A11=None):
        return SimpleNamespace(fabric=SimpleNamespace(l2N_p=l2), C_M=C_M, A=None if A11 is None else np.full((8, 8), A11))

    # ratios ours / paper in Table 4: K^M and K^m 0.5 at 288 and 0.25 at 576, K^g 4 and 8 (K_s^g of 576 not computed)
    entries = []
    for n, (rM, rg) in (("288", (0.5, 4.0)), ("576", (0.25, 8.0))):
        for comp, p in (("K_n^M", 16.0), ("K_s^M", 8.0), ("K_n^m", 4.0), ("K_s^m", 2.0), ("K_ns^m", 0.5),
                        ("K_n^g", 1.0), ("K_s^g", 0.5), ("K_ns^g", 0.001)):
            ours = p * (rg if comp.endswith("^g") else rM)
            entries.append(("4", comp, n, "inverted", p, None if (comp, n) == ("K_s^g", "576") else ours, "kN/mm"))
        entries += [("2", "C^M_11", n, "RVE", 17.7, 17.0, "GPa"), ("3", "A_111111", n, "RVE", 257.9, 4e-4, "1e-5 kN")]
    entries.append(("4", "K_n^g", "B", "inverted", 1.0, 2.0, "kN/mm"))          # a regular assembly's: not listed
    rep = _rep(entries, meta={"seed": 2015, "seeds": [2015, 2016, 2017]})
    rep.assemblies = {288: paper_assembly("A"), 576: paper_assembly("A")}      # hexagonal: z = 6
    # the RVE results (Hill C^M_11, A_111111) and the onset packings (assembly C of the paper: z = 4.8)
    # (A_111111 of 288 is 40.0499 x 1e-5 kN: printed 40.0, where one part in 1e5 more would print 40.1)
    rve = {576: (res(3.5), {"C_M": _isotropic_C(18.0, 5.0), "A": _A11(2e-4)}, None, None),
           288: (res(3.0), {"C_M": _isotropic_C(17.0, 5.0), "A": _A11(4.00499e-4)}, None, None)}
    onset = {n: (paper_assembly("C"), res(2.5, C_M=_isotropic_C(20.0, 6.0))) for n in (288, 576)}
    return rep, rve, onset


def test_the_tridisperse_findings_by_hand():
    from grainmech.runtime.report import findings

    rep, rve, onset = _tridisperse_case()
    f = findings.tridisperse_findings(rep, rve, onset, _printed_with_other_columns(), 5e-3, 1e-3)
    assert [x["topic"] for x in f] == ["Tables 2-4, tridisperse N = 576: packing protocol and randomness",
                                       "Tables 2-4, tridisperse N = 288: packing protocol and randomness",
                                       "Table 4, tridisperse: second-gradient constants",
                                       "Table 3, A against the number of grains"]
    # eq. (35)'s affine coefficient (3 x 17.5 + 8.75) / 8 = 7.65625: 2.5 x it = 19.140625; Table 2 prints C^M_11 =
    # 17.7 GPa for N = 288 (17.7 / 7.65625 = 2.3118) and 19 for N = 576 (2.4816)
    assert f[1]["text"] == (
        "The paper does not describe how its packings were made. At the jamming onset (mean overlap 0.001, z = 4.80) "
        "our packing has l^2 N_p = 2.500, an affine (Voigt) C^M_11 = 19.14 GPa and an RVE C^M_11 = 20.00 GPa: below "
        "the paper's 17.7 GPa, which needs l^2 N_p >= 2.312 even without relaxation. The tables therefore use "
        "packings compressed to a mean overlap of 0.005 (z = 6.00, l^2 N_p = 3.000), whose RVE C^M_11 = 17.00 GPa; "
        "nothing is fitted. Our assemblies are new random packings: the 'ours' column is the packing of seed 2015 "
        "(z and l^2 N_p above are its own), the mean and 95 % interval over the 3 seeds stand beside it, and the "
        "finding on the scatter between packings says which differences from the paper that randomness explains.")
    assert "below the paper's 19 GPa, which needs l^2 N_p >= 2.482" in f[0]["text"]
    assert "(z = 6.00, l^2 N_p = 3.500), whose RVE C^M_11 = 18.00 GPa" in f[0]["text"]
    assert f[1]["rows"] == (["2|C^M_11|288|RVE", "3|A_111111|288|RVE"]
                            + [f"4|{c}|288|inverted" for c in ("K_n^M", "K_s^M", "K_n^m", "K_s^m", "K_ns^m")])
    assert f[2]["text"].startswith("Ours / paper for N = 288, 576: K_n^M 0.50, 0.25, K_s^M 0.50, 0.25, K_n^m 0.50, "
                                   "0.25, K_s^m 0.50, 0.25, but K_n^g 4.00, 8.00 and K_s^g 4.00. The K^g ratios are "
                                   "of the order of the factor 4")
    assert f[2]["rows"] == [f"4|{c}|{n}|inverted" for n in ("288", "576") for c in ("K_n^g", "K_s^g", "K_ns^g")]
    # two sizes: the fitted slope is the line through both points, log(y2 / y1) / log(576 / 288)
    sp = math.log(100.2 / 257.9) / math.log(2.0)
    assert f"{math.log(2e-4 / 4.00499e-4) / math.log(2.0):.2f}" == "-1.00"
    assert f[3]["text"].startswith(f"The RVE A_111111 falls with the assembly size in both: as N^{sp:.2f} in the "
                                   "paper (257.9, 100.2 x 1e-5 kN for N = 288, 576) and as N^-1.00 in ours (40.0, "
                                   "20.0). In the experiment of eq. (27)")
    assert sp == pytest.approx(-1.364, abs=1e-3)
    assert f[3]["rows"] == ["3|A_111111|288|RVE", "3|A_111111|576|RVE"]


def test_a_size_without_a_printed_table_2_has_no_protocol_finding_and_the_next_one_has():
    from grainmech.runtime.report import findings

    rep, rve, onset = _tridisperse_case()
    printed = _printed_with_other_columns(PaperValue(3, "A_111111", "100", "RVE", 500.0, "1e-5 kN"))
    f = findings.tridisperse_findings(rep, {100: rve[288], 288: rve[288]}, {288: onset[288]}, printed, 5e-3, 1e-3)
    assert [x["topic"] for x in f] == ["Tables 2-4, tridisperse N = 288: packing protocol and randomness",
                                       "Table 4, tridisperse: second-gradient constants",
                                       "Table 3, A against the number of grains"]
    assert "(500, 257.9 x 1e-5 kN for N = 100, 288)" in f[2]["text"]


def test_one_tridisperse_size_without_a_printed_table_2_gives_no_finding():
    from grainmech.runtime.report import findings

    rep, rve, onset = _tridisperse_case()
    rep.rows = [r for r in rep.rows if r.table != "4"]
    f = findings.tridisperse_findings(rep, {100: rve[288]}, {100: onset[288]}, paper_tables.load(), 5e-3, 1e-3)
    assert f == []


def _scattered(meta, verdicts):
    """Rows of N = 288 (one seed: no verdict) and N = 1152 with made-up scatter records: component -> (verdict,
    mean, prediction half-width), all in the runtime unit; C^M_13 is zero in every packing."""
    rep = _rep([("2", "C^M_11", "1152", "RVE", 19.0, 17.0, "GPa"), ("2", "C^M_22", "1152", "RVE", 19.0, 18.9, "GPa"),
                ("2", "C^M_12", "1152", "RVE", 3.0, 3.1, "GPa"), ("2", "C^M_33", "1152", "RVE", 8.0, 6.0, "GPa"),
                ("3", "A_111111", "1152", "RVE", 100.2, 5e-4, "1e-5 kN"),
                ("4", "G", "1152", "inverted", 3.0, 0.001, "N mm"), ("4", "K_n^M", "1152", "inverted", 17.0, 16.9,
                                                                      "kN/mm"),
                ("2", "C^M_13", "1152", "RVE", 0.0, 0.0, "GPa"), ("2", "C^M_11", "288", "RVE", None, 17.0, "GPa"),
                ("2", "C^M_12", "288", "RVE", 4.0, 4.1, "GPa")], meta=meta)
    for r in rep.rows:
        if r.assembly == "288" and r.paper is not None:
            r.scatter = {"verdict": None, "n": 1, "mean": 4.1, "prediction_half_width": None, "zero": False}
        elif r.component in verdicts and r.paper is not None:
            v, mean, half = verdicts[r.component]
            r.scatter = {"verdict": v, "n": 3, "mean": mean, "prediction_half_width": half, "zero": False}
        elif r.component == "C^M_13":
            r.scatter = {"verdict": None, "n": 3, "mean": 0.0, "prediction_half_width": 0.0, "zero": True}
        elif r.paper is None:                      # not printed: not judged, whatever its record says
            r.scatter = {"verdict": "outside", "n": 9, "mean": 1.0, "prediction_half_width": 1.0, "zero": False}
    return rep


WITHIN_TEXT = ("Within, the difference can be the randomness of the packings alone; outside it cannot (at 95 %) and "
               "comes from the packings' kind or protocol or from the method. The paper's value is judged against "
               "where one packing's value falls: the 95 % prediction interval mean +- t s sqrt(1 + 1/n), widened by "
               "half a unit of the printed digit.")


def test_the_scatter_finding_names_what_explains_the_entries_outside():
    from grainmech.runtime.report import findings
    from grainmech.runtime.report.scatter import OUTSIDE, WITHIN

    verdicts = {"C^M_11": (OUTSIDE, 17.123456, 0.5), "C^M_33": (OUTSIDE, 6.0, 0.25), "A_111111": (OUTSIDE, 4e-4, 1e-5),
                "G": (OUTSIDE, 0.001, 1e-4), "C^M_22": (WITHIN, 18.9, 0.5), "C^M_12": (WITHIN, 3.1, 0.5),
                "K_n^M": (WITHIN, 16.9, 0.5)}
    f = findings.scatter_findings(_scattered({"seed": 1, "seeds": [1, 2, 3]}, verdicts))
    # sorted by size as numbers: 288 (its one printed row has no verdict: one seed) before 1152
    assert [x["topic"] for x in f] == [f"Tables 2-4, tridisperse N = {n}: differences against the scatter between "
                                       "packings" for n in (288, 1152)]
    assert f[0]["text"] == ("One seed only (1): no scatter between packings is measured, so no difference can be "
                            "told apart from it.") and f[0]["rows"] == []
    assert f[1]["text"] == (
        "3 of 7 entries lie within the scatter between packings (over 3 seeds, 1, 2, 3), 4 outside. " + WITHIN_TEXT
        + " 1 entry is zero in every packing, by symmetry, and not judged. What the randomness does not explain the "
        "other findings do: C^M: the packing protocol, which the paper does not describe, so its packings are not of "
        "our kind (finding 'packing protocol and randomness'); A: A measures a boundary layer that falls with N "
        "differently in the paper (finding 'Table 3, A against the number of grains').")
    header, rows = f[1]["table"]
    assert header == ["table, tensor, column", "within", "outside", "entries outside: paper, seeds' mean +- one "
                      "packing's 95 % range"]
    # C^M_11: paper 19 against 17.12 (four digits) +- 0.5 GPa; A: 100.2 x 1e-5 kN against 40 +- 1; G: 3 N mm
    # against 1 +- 0.1; K^M: none outside
    assert rows == [["Table 2 C^M RVE", 2, 2, "C^M_11 19 vs 17.12 +- 0.5 GPa; C^M_33 8 vs 6 +- 0.25 GPa"],
                    ["Table 3 A RVE", 0, 1, "A_111111 100.2 vs 40 +- 1 1e-5 kN"],
                    ["Table 4 G inverted", 0, 1, "G 3 vs 1 +- 0.1 N mm"],
                    ["Table 4 K^M inverted", 1, 0, "-"]]
    assert f[1]["rows"] == ["2|C^M_11|1152|RVE", "2|C^M_22|1152|RVE", "2|C^M_12|1152|RVE", "2|C^M_33|1152|RVE",
                            "3|A_111111|1152|RVE", "4|G|1152|inverted", "4|K_n^M|1152|inverted"]


def test_the_scatter_finding_without_entries_outside_or_zero_or_a_list_of_seeds():
    from grainmech.runtime.report import findings
    from grainmech.runtime.report.scatter import OUTSIDE, WITHIN

    # only G outside, which no other finding explains: no explanation sentence; C^M_13 not zero this time
    verdicts = {"C^M_11": (WITHIN, 17.0, 0.5), "G": (OUTSIDE, 0.001, 1e-4)}
    rep = _scattered({"seed": 1}, verdicts)
    rep.rows[[r.component for r in rep.rows].index("C^M_13")].scatter["zero"] = False
    f = findings.scatter_findings(rep)
    assert f[1]["text"] == ("1 of 2 entries lie within the scatter between packings (over 3 seeds, ), 1 outside. "
                            + WITHIN_TEXT)
    verdicts["G"] = (WITHIN, 0.001, 1e-4)
    rep = _scattered({"seed": 1, "seeds": [4, 5, 6]}, verdicts)
    for r in rep.rows:
        if r.component == "C^M_13":
            r.scatter["verdict"], r.scatter["zero"] = WITHIN, True
    f = findings.scatter_findings(rep)
    assert f[1]["text"] == ("3 of 3 entries lie within the scatter between packings (over 3 seeds, 4, 5, 6), 0 outside. "
                            + WITHIN_TEXT + " 1 entry is zero in every packing, by symmetry, and not judged.")
    rep.rows[[r.component for r in rep.rows].index("C^M_11")].scatter["zero"] = True
    assert findings.scatter_findings(rep)[1]["text"].endswith(
        " 2 entries are zero in every packing, by symmetry, and not judged.")


# ----------------------------------------------------------------------------- claims

K_N, K_S = 17.5, 8.75
#: eq. (35) on the hexagonal lattice of unit disks (3 contacts of length 1 mm per grain of area sqrt(3)/2 mm^2):
#: l^2 N_p = 2 sqrt 3, C_11 = l^2 N_p (3 K_n + K_s) / 8, C_33 = l^2 N_p (K_n + K_s) / 8
L2NP_HEX = 2 * math.sqrt(3)


def test_the_affine_energy_density_of_the_hexagonal_lattice_is_eq_35_s():
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.report import claims

    A = paper_assembly("A")
    c11, c33 = L2NP_HEX * (3 * K_N + K_S) / 8, L2NP_HEX * (K_N + K_S) / 8
    # W / V = 1/2 C_11 eps_11^2; a shear eps_12 = eps_21 = 1e-3 (engineering 2e-3): 1/2 C_33 (2e-3)^2
    w = claims.affine_energy_density(A, np.array([[1e-3, 0.0], [0.0, 0.0]]), K_N, K_S)
    assert w == pytest.approx(0.5 * c11 * 1e-6, rel=RTOL) and isinstance(w, float)
    w = claims.affine_energy_density(A, np.array([[0.0, 1e-3], [1e-3, 0.0]]), K_N, K_S)
    assert w == pytest.approx(0.5 * c33 * 4e-6, rel=RTOL)
    # k_s alone, for a strain whose contact deltas are all tangential: a rotation (antisymmetric eps) moves every
    # contact by |l| theta along s, so W / V = 1/2 k_s theta^2 N_p |l|^2 = 1/2 k_s theta^2 2 sqrt 3
    w = claims.affine_energy_density(A, np.array([[0.0, -1e-3], [1e-3, 0.0]]), K_N, K_S)
    assert w == pytest.approx(0.5 * K_S * 1e-6 * L2NP_HEX, rel=RTOL)


def test_verdict_names_and_the_round_off_rule():
    from grainmech.runtime.report import claims

    assert (claims.HOLDS, claims.FAILS, claims.PAPER_ONLY, claims.OURS_ONLY, claims.PARTLY) == (
        "holds", "does not hold", "holds in the paper's numbers only", "holds in ours only", "partly")
    # at the bound exactly (1e-12 of a tensor of size 1): round-off
    assert claims.rounded(1e-12, 1.0, "GPa") == "0 GPa (below 1e-12 of the tensor)"
    assert claims.rounded(-2.5e-12, 1.0, "N") == "-2.5e-12 N"


def _claims_case():
    from types import SimpleNamespace

    from grainmech.derive.notation import TENSORS
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.mechanics.identify import identify

    regular = {n: identify(paper_assembly(n), k_n=K_N, k_s=K_S, bc="paper") for n in "ABC"}
    # the printed A of B and C are those of unit cells 1 mm high: d = 1 / (2 sqrt 3) and 1 / (3 sqrt 3) mm
    d2 = {"B": 1 / 12, "C": 1 / 27}
    ours4 = {("K_n^M", "A"): 17.5, ("K_s^M", "A"): 8.75, ("K_n^M", "B"): 12.0, ("K_s^M", "B"): 6.0,
             ("K_n^M", "C"): 10.0, ("K_s^M", "C"): 5.0, ("K_n^m", "B"): 2.5, ("K_s^m", "B"): 1.25,
             ("K_ns^m", "B"): 0.1, ("K_n^g", "B"): 0.9, ("K_n^m", "C"): 4.0, ("K_s^m", "C"): 2.4,
             ("K_ns^m", "C"): -0.2, ("K_n^g", "C"): 1.2, ("K_n^M", "288"): 16.0, ("K_n^m", "288"): 4.0,
             ("K_n^M", "576"): 18.0, ("K_n^m", "576"): 4.5}
    rep = _rep([("4", c, a, "inverted", 1.0, v, "kN/mm") for (c, a), v in ours4.items()])

    def case(C_M_off, G, kns, knm, model_off):
        hill = {"C_M": _isotropic_C(17.0, 5.0), "C_m": np.diag([4.0, 4.0, 3.0, 3.0]), "A": np.full((8, 8), 1e-3)}
        model = {k: v.copy() for k, v in hill.items()}
        for k, off in model_off.items():
            model[k][0, 0] += off
        assert set(model) == set(TENSORS)
        ident = SimpleNamespace(C_M=hill["C_M"] + np.diag([C_M_off, 0.0, 0.0]))
        inv = {"A": SimpleNamespace(constants={"G": G}, stderr={"G": G / 2}),
               "C_m": SimpleNamespace(constants={"K_ns^m": kns, "K_n^m": knm})}
        return ident, hill, inv, model

    # 288: ident within 0.05 GPa of the RVE, model within 1e-3, 2e-3 and 0.3 of it; G = 2e-9 kN mm; K_ns^m / K_n^m
    # = 0.05; 576: ident 5 GPa off, G = 5e-10 kN mm, K_ns^m / K_n^m = -0.25
    rve = {288: case(0.05, 2e-9, 0.2, 4.0, {"C_M": 0.017, "C_m": 0.008, "A": 3e-4}),
           576: case(5.0, 5e-10, -1.0, 4.0, {"C_M": 0.34, "C_m": 0.0, "A": 0.0})}
    return rep, regular, rve, d2


def test_the_claims_of_the_text_by_hand():
    from grainmech.runtime.report import claims

    rep, regular, rve, d2 = _claims_case()
    out = claims.check_claims(rep, regular, rve, d2, K_N, K_S)
    assert all(set(c) >= {"where", "claim", "check", "paper", "ours", "verdict"} for c in out)
    where = [c["where"] for c in out]
    sizes = [f"Section 4.2, N = {n}" for n in (288, 576) for _ in range(4)]
    assert where == (["Section 3.2, eqs. (24)-(27)", "Section 3.2", "Section 4.1 (and Section 3.2)"]
                     + ["Section 4.1"] * 4 + sizes + ["Section 4.3"] * 6 + ["Section 5"])
    by = {}
    for c in out:
        by.setdefault(c["where"], []).append(c)

    # the energy: W / V = 1/2 C_11 eps^2 on the lattice, C_11 = 2 sqrt 3 (3 K_n + K_s) / 8 = 26.52 GPa
    c11 = L2NP_HEX * (3 * K_N + K_S) / 8
    w = 0.5 * c11 * 1e-6
    e = by["Section 3.2, eqs. (24)-(27)"][0]
    assert e["check"] == ("energy density of assembly A under eps_11 = 1e-3, summed over its contacts (1/2 k delta^2 "
                          f"per contact): W = {w:.4e} GPa; read with eq. (25) as printed, C^M_11 = W / eps_11^2 = "
                          f"{c11 / 2:.2f} GPa, read with W = 1/2 C eps eps, C^M_11 = {c11:.2f} GPa")
    assert f"{c11:.2f}" == "26.52" and e["paper"] == "Table 1 prints C^M_11 = 26.5 GPa"
    assert e["ours"] == "26.52 GPa (conventions: W = 1/2 e.C.e)" and e["verdict"] == "does not hold"
    assert e["note"] == "The tables were computed with W = 1/2 C eps eps; the printed energy expressions drop the 1/2."
    assert e["claim"].startswith("W = C^M_ijkl eps_ij eps_kl + C^m_ijkl")

    # 36 = 8 + 28; psi_ij,k symmetric in (j, k) has 2 x 3 = 6 components, whose quadratic forms have 6 x 7 / 2 = 21
    n36, bc, cmA, iso, dense, incr = by["Section 3.2"][0], by["Section 4.1 (and Section 3.2)"][0], *by["Section 4.1"]
    assert n36["paper"] == "36 = 8 + 26 as printed (the sum is 34)" and n36["verdict"] == "partly"
    assert n36["ours"] == "36 = 8 + 28; with G = 0 only 21 combinations are independent (identify's diagnostics)"
    assert n36["note"].endswith("with G = 0 the experiments determine only 21 of the 36.")

    # docs/paper_findings: only the paper's boundary mode reproduces C^m of Table 1
    assert bc["ours"].startswith("only bc=paper reproduces C^m (the boundary set of Figure 3") and bc["verdict"] == "partly"
    assert [p.split(":")[0] for p in bc["check"].split(": ", 1)[1].split("; ")] == ["bc=paper", "bc=periodic",
                                                                                     "bc=affine"]
    assert bc["paper"] == "Table 1 (C^M, C^m, A of B and C)"

    # a perfect lattice has C^m = A = 0 to round-off
    assert cmA["verdict"] == "holds" and cmA["ours"].startswith("max |C^m| = ") and " GPa, max |A| = " in cmA["ours"]
    # isotropy: Table 1 deviates by 0.05 GPa (A: C_33 11.4 against (26.5 - 3.8) / 2 = 11.35; B: 8.5 against 8.55;
    # C: 7.6 = (17.7 - 2.5) / 2); the lattices are isotropic to round-off
    assert iso["paper"] == "largest deviation in Table 1: A 0.05 GPa, B 0.05 GPa, C 0.00 GPa (one printed decimal)"
    zero = "0 GPa (below 1e-12 of the tensor)"
    assert iso["ours"] == f"largest deviation: A {zero}, B {zero}, C {zero}" and iso["verdict"] == "holds"
    # packing fractions: 2, 7 and 10 disks of radius 1/2 in cells of 1 x sqrt 3, 2 x 2 sqrt 3 and 2 x 3 sqrt 3
    phi = (math.pi / 2 / math.sqrt(3), 7 * math.pi / 4 / (4 * math.sqrt(3)), 10 * math.pi / 4 / (6 * math.sqrt(3)))
    assert dense["ours"] == "A {:.4f}, B {:.4f}, C {:.4f}".format(*phi) and dense["verdict"] == "holds"
    assert dense["paper"] == "not printed"
    # Table 1, B -> C: C^m 11, 22, 33, 44 rise, 13 and 24 stay (4 of 6); A: 111111, 211211 and the five B prints as
    # 0.0 rise in magnitude (7 of 18)
    assert incr["check"] == ("C of B against C, the nonzero printed entries (6 of C^m, 18 of A; A of unit cells 1 mm "
                             "high)")
    assert incr["paper"] == "Table 1: 4 of 6 C^m and 7 of 18 A entries increase" and incr["verdict"] == "partly"

    # Section 4.2 for N = 288: Table 2's largest |unit cell - RVE| of C^M is 0.3 GPa (C^M_13), its model results
    # equal the RVE's in every C^m but the copied C^m_12
    small, agree, G, kns = by["Section 4.2, N = 288"]
    assert (small["paper"], small["ours"], small["verdict"]) == ("0.3 GPa (Table 2)", "0.05 GPa", "holds")
    assert agree["paper"].endswith("largest other C^m difference 0.0 GPa")
    assert agree["ours"] == "C^M 1.0e-03, C^m 2.0e-03, A 0.30" and agree["verdict"] == "holds"
    assert G["ours"] == "G = 2e-06 N mm (+- 1e-06)" and G["verdict"] == "does not hold"
    # Table 4: K_ns^m / K_n^m = -0.0049 / 3.6
    assert (kns["paper"], kns["ours"], kns["verdict"]) == ("-0.001", "0.050", "holds")
    small, agree, G, kns = by["Section 4.2, N = 576"]
    assert small["ours"] == "5.00 GPa" and small["verdict"] == "holds in the paper's numbers only"
    assert agree["ours"] == "C^M 2.0e-02, C^m 0.0e+00, A 0.00" and agree["verdict"] == "holds in the paper's numbers only"
    assert G["ours"] == "G = 5e-07 N mm (+- 2.5e-07)" and G["verdict"] == "holds"
    assert kns["ours"] == "-0.250" and kns["verdict"] == "holds in the paper's numbers only"

    s43 = by["Section 4.3"]
    # K^M of A: 1 - 15.2 / 17.5 = 1 - 7.6 / 8.75 = 13.1 %; ours the assigned constants exactly
    assert (s43[0]["paper"], s43[0]["ours"], s43[0]["verdict"]) == ("13.1%, 13.1%", "0.0%, 0.0%",
                                                                    "holds in the paper's numbers only")
    assert (s43[1]["paper"], s43[1]["ours"], s43[1]["verdict"]) == ("A 15.2, B 10.9, C 8.4", "A 17.50, B 12.00, C 10.00",
                                                                    "holds")
    assert s43[2]["paper"] == "A 0.500, B 0.495, C 0.500" and s43[2]["ours"] == "A 0.500, B 0.500, C 0.500"
    assert s43[2]["verdict"] == "partly"
    assert s43[3]["paper"] == "K_n^m 2 -> 3.3, K_n^g 0.3 -> 0.4"
    assert s43[3]["ours"] == "K_n^m 2.50 -> 4.00, K_n^g 0.90 -> 1.20" and s43[3]["verdict"] == "holds"
    # K_s^m / K_n^m: paper 1.7 / 2 and 3 / 3.3, ours 1.25 / 2.5 (= 0.5 as assigned) and 2.4 / 4
    assert s43[4]["paper"] == "B 0.85, K_ns^m 0.26, C 0.91, K_ns^m 0.23"
    assert s43[4]["ours"] == "B 0.50, K_ns^m 0.100, C 0.60, K_ns^m -0.200"
    assert s43[4]["verdict"] == "holds in the paper's numbers only"
    # K_n^m against N: printed 3.6, 2.3 falls; ours 4.0, 4.5 rises
    assert (s43[5]["check"], s43[5]["paper"], s43[5]["ours"]) == ("K_n^m against N = 288, 576", "3.6, 2.3", "4.00, 4.50")
    assert s43[5]["verdict"] == "holds in the paper's numbers only"
    # K_n^m / K_n^M: printed 2 / 10.9, 3.3 / 8.4, 3.6 / 16.8, 2.3 / 17.1; ours 2.5 / 12, 4 / 10, 4 / 16, 4.5 / 18
    s5 = by["Section 5"][0]
    assert s5["paper"] == "B 0.18, C 0.39, 288 0.21, 576 0.13" and s5["ours"] == "B 0.21, C 0.40, 288 0.25, 576 0.25"
    assert s5["verdict"] == "holds"


def test_rows_after_one_without_a_value_are_classified_too():
    # a row not printed (or not computed) first: the rows after it still get their differences
    r = _classified([("2", "C^m_11", "288", "RVE", None, 1.0), ("2", "C^m_22", "288", "RVE", 2.0, None),
                     ("2", "C^m_11", "576", "RVE", 2.0, 3.0)])
    assert (r[2].abs_diff, r[2].rel_diff, r[2].near_zero) == (1.0, 0.5, False)


def test_the_k_findings_of_b_and_c_do_not_depend_on_the_assembly_before():
    # A (then B) without a printed K_n^M: B and C (then C) still get their findings; C's K_ns^m is printed (its
    # ratio listed), its K_s^g not computed (left out); C's ratio rM = 0.5, 4 rM^2 = 1: x = ours
    from grainmech.runtime.report import findings

    rep, regular, fits = _regular_case()
    rep.rows = [r for r in rep.rows if r.table == "1" and r.tensor != "A"] + _rep([
        ("4", "K_n^M", "A", "inverted", 0.0, 17.5, "kN/mm"),
        ("4", "K_n^M", "B", "inverted", 10.0, 12.5, "kN/mm"),
        ("4", "K_n^M", "C", "inverted", 8.0, 4.0, "kN/mm"),
        ("4", "K_n^m", "C", "inverted", 2.0, 1.0, "kN/mm"),
        ("4", "K_ns^m", "C", "inverted", 0.2, 0.1, "kN/mm"),
        # half a unit 0.05 of 0.5: 0.55 and -0.55 differ from 0.5 and -0.5 by 0.05 up to one ulp (5e-17)
        ("4", "K_n^g", "C", "inverted", 0.5, 0.55, "kN/mm"),
        ("4", "K_ns^g", "C", "inverted", 0.5, -0.55, "kN/mm")]).rows
    topics = [x["topic"] for x in findings.regular_findings(rep, regular, {})]
    assert topics == ["Table 1, C^M and C^m", "Table 4, K^M of B", "Table 4, K^M of C", "Table 4, K^m and K^g of B",
                      "Table 4, K^m and K^g of C"]
    text = {x["topic"]: x for x in findings.regular_findings(rep, regular, {})}["Table 4, K^m and K^g of C"]
    assert text["text"].startswith("Ours / paper: K_n^m 0.50, K_ns^m 0.50, the same 0.50 as K^M")
    assert ("Ours divided by both (1.0): K_n^g 0.55 against 0.5 (agrees within the printed digit); K_ns^g -0.55 "
            "against 0.5 (has the printed magnitude but the opposite sign).") in text["text"]
    assert text["rows"] == ["4|K_n^m|C|inverted", "4|K_ns^m|C|inverted", "4|K_n^g|C|inverted", "4|K_ns^g|C|inverted"]
    rep.rows = [r for r in rep.rows if (r.component, r.assembly) != ("K_n^M", "B")]
    topics = [x["topic"] for x in findings.regular_findings(rep, regular, {})]
    assert topics == ["Table 1, C^M and C^m", "Table 4, K^M of C", "Table 4, K^m and K^g of C"]


def test_an_A_entry_needs_a_finding_above_five_percent_only():
    from grainmech.runtime.report import findings

    rep, regular, fits = _regular_case()
    t1A = [r for r in rep.rows if r.table == "1" and r.tensor == "A" and not r.note]
    for r in t1A:
        r.rel_diff = 0.05                          # at the bound: no finding
    rep.rows[rep.rows.index(t1A[0])].rel_diff = -0.05
    topics = [x["topic"] for x in findings.regular_findings(rep, regular, fits)]
    assert not [t for t in topics if t.startswith("Table 1, A_")]
    t1A[1].rel_diff = -0.0500001
    topics = [x["topic"] for x in findings.regular_findings(rep, regular, fits)]
    assert [t for t in topics if t.startswith("Table 1, A_")] == [f"Table 1, {t1A[1].component} of {t1A[1].assembly}"]


def test_a_claims_verdict_for_each_pair_of_sides():
    # the four combinations of the paper's numbers and ours, and a claim the paper gives no numbers for
    from grainmech.runtime.report import claims

    assert claims.claim_verdict(True, True) == "holds"
    assert claims.claim_verdict(False, False) == "does not hold"
    assert claims.claim_verdict(True, False) == "holds in the paper's numbers only"
    assert claims.claim_verdict(False, True) == "holds in ours only"
    assert claims.claim_verdict(None, True) == "holds" and claims.claim_verdict(None, False) == "does not hold"
    # numpy booleans, as the checks produce them, read as their truth values
    assert claims.claim_verdict(np.bool_(False), np.bool_(True)) == "holds in ours only"
