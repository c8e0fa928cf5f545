"""derive/appendix.py by hand: the entry-by-entry verdicts on hand-made printed/derived pairs.

The pairs are small matrices written here in two symbols; each expected entry (printed and derived
text, status, note), factor, count, table line and record is written out by hand from the rules of
the module's docstring.  The contact stiffness of eq. (34) and two entries of eq. (31a) are worked
out by hand from eq. (28) with the isotropic averages <c^6> = 5/16, <c^4 s^2> = 1/16, <c^5 s> = 0.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from grainmech.derive.appendix import (AppendixReport, Entry, STATUSES, common_factor, compare_matrix,
                                       derive_A_g, factored_str, mirror_rows, signed_K)
from grainmech.derive.appendix_printed import Illegible, Missing, Named
from grainmech.derive.average import c, s
from grainmech.derive.tensors import N_p, k_n, k_ns, k_s, l

x, y = sp.symbols("x y")

# a 2 x 4 pair: ratios printed/derived 2 (twice) and 4 over the three legible nonzero pairs, so the factor is 2
PRINTED_A = [[2 * x, Illegible("+k", "4k"), Illegible("-k"), 5 * x],
             [Named("C1"), Named("C2"), Named("C2"), 2 * x * y]]
DERIVED_A = sp.Matrix([[x, y, y, 0], [x, 2 * y, 3 * y, x * y]])
NAMED_A = {"C1": 4 * x, "C2": Missing("not printed")}
C2_NOTE = "not printed; the pattern puts C2 at (2,2), (2,3): derived entries there DIFFER"
EXPECTED_A = [
    (1, 1, "2*x", "x", "equal up to the common factor", ""),
    (1, 2, "ILLEGIBLE", "y", "illegible", "transcribed as '+k'; 4k"),
    (1, 3, "ILLEGIBLE", "y", "illegible", "transcribed as '-k'"),
    (1, 4, "5*x", "0", "mismatch", "derived is 0"),
    (2, 1, "C1 = 4*x", "x", "mismatch", "printed/derived = 4"),
    (2, 2, "C2", "2*y", "mismatch", C2_NOTE),
    (2, 3, "C2", "3*y", "mismatch", C2_NOTE),
    (2, 4, "2*x*y", "x*y", "equal up to the common factor", ""),
]


def _rows(entries):
    return [(e.matrix, e.row, e.col, e.printed, e.derived, e.status, e.note) for e in entries]


def test_entries_of_a_hand_made_pair_with_a_common_factor():
    entries, factor, count, total = compare_matrix("M", PRINTED_A, DERIVED_A, NAMED_A)
    assert (factor, count, total) == (2, 2, 3)
    assert _rows(entries) == [("M",) + e for e in EXPECTED_A]
    # the expressions travel with the entries: printed as read (before the factor), derived as given
    assert [e.printed_expr for e in entries] == [2 * x, None, None, 5 * x, 4 * x, None, None, 2 * x * y]
    assert [e.derived_expr for e in entries] == [x, y, y, 0, x, 2 * y, 3 * y, x * y]


def test_factor_one_reads_equal_and_a_named_constant_without_value_is_missing():
    printed = [[x, Named("C3"), sp.sin(x) ** 2 + sp.cos(x) ** 2]]
    derived = sp.Matrix([[x, y, 1]])
    entries, factor, count, total = compare_matrix("N", printed, derived)
    assert (factor, count, total) == (1, 2, 2)
    assert _rows(entries) == [
        ("N", 1, 1, "x", "x", "equal", ""),
        # no value and no reason given for C3: only the pattern is checked
        ("N", 1, 2, "C3", "y", "missing", "; the pattern puts C3 at (1,2): derived entries there are equal"),
        ("N", 1, 3, "sin(x)**2 + cos(x)**2", "1", "equal", ""),    # equal after simplification
    ]


def test_a_named_constant_whose_entries_agree_is_missing_not_mismatched():
    printed = [[Named("C"), Missing("row lost")], [x, Named("C")]]
    derived = sp.Matrix([[2 * y, y], [x, 2 * y]])
    entries, factor, count, total = compare_matrix("P", printed, derived, {"C": Missing("no formula")})
    assert (factor, count, total) == (1, 1, 1)
    note = "no formula; the pattern puts C at (1,1), (2,2): derived entries there are equal"
    assert _rows(entries) == [("P", 1, 1, "C", "2*y", "missing", note),
                              ("P", 1, 2, "MISSING", "y", "missing", "row lost"),
                              ("P", 2, 1, "x", "x", "equal", ""),
                              ("P", 2, 2, "C", "2*y", "missing", note)]
    assert [e.printed_expr for e in entries] == [None, None, x, None]
    assert [e.derived_expr for e in entries] == [2 * y, y, x, 2 * y]


def test_common_factor_counts_only_pairs_with_both_nonzero():
    assert common_factor([]) == (1, 0, 0)
    assert common_factor([(sp.Integer(0), x), (x, sp.Integer(0))]) == (1, 0, 0)
    assert common_factor([(3 * x, x), (-3 * y, y), (3 * y, y), (sp.Integer(0), x)]) == (3, 2, 3)
    assert common_factor([(x * (y + 1), x * y + x)]) == (1, 1, 1)      # ratios simplified before counting


def test_factored_text():
    assert factored_str(sp.Integer(0)) == "0"
    assert factored_str(2 * x + 2 * y) == "2*(x + y)"
    assert factored_str(x ** 2 - y ** 2) == "(x - y)*(x + y)"


def test_signed_contact_stiffness_by_hand():
    # eq. (34) with n = (c, s), t = (-s, c) (eq. 28)
    K = signed_K()
    assert sp.expand(K[0][0] - (k_n * c**2 + k_s * s**2 - 2 * k_ns * c * s)) == 0
    assert sp.expand(K[0][1] - ((k_n - k_s) * c * s + k_ns * (c**2 - s**2))) == 0
    assert sp.expand(K[1][0] - K[0][1]) == 0
    assert sp.expand(K[1][1] - (k_n * s**2 + k_s * c**2 + 2 * k_ns * c * s)) == 0
    # t -> -t flips the coupling of every entry (as k_ns -> -k_ns does)
    for Kf in (signed_K(s_sign=-1), signed_K(coupling_sign=-1)):
        assert sp.expand(Kf[0][0] - (k_n * c**2 + k_s * s**2 + 2 * k_ns * c * s)) == 0
        assert sp.expand(Kf[0][1] - ((k_n - k_s) * c * s - k_ns * (c**2 - s**2))) == 0
        assert sp.expand(Kf[1][1] - (k_n * s**2 + k_s * c**2 - 2 * k_ns * c * s)) == 0
    # the K_22 slip alone: K_11 and K_12 as eq. (34), K_22's coupling reversed
    K22 = signed_K(k22_coupling_sign=-1)
    assert sp.expand(K22[0][0] - K[0][0]) == 0 and sp.expand(K22[0][1] - K[0][1]) == 0
    assert sp.expand(K22[1][1] - (k_n * s**2 + k_s * c**2 - 2 * k_ns * c * s)) == 0
    # both: every coupling reversed but K_22's, reversed twice
    both = signed_K(coupling_sign=-1, k22_coupling_sign=-1)
    assert sp.expand(both[0][0] - (k_n * c**2 + k_s * s**2 + 2 * k_ns * c * s)) == 0
    assert sp.expand(both[1][1] - K[1][1]) == 0


def test_A_g_entries_by_hand():
    # (l^4 N_p / 4) <K_11 c^4> = (l^4 N_p / 4)(5 k_n + k_s)/16; (l^4 N_p / 4) <K_11 c^3 s> = (l^4 N_p / 4)(-2 k_ns / 16);
    # (l^4 N_p / 4) <K_22 s^3 c> = (l^4 N_p / 4)(2 k_ns / 16)
    A = derive_A_g()
    assert A.shape == (2,) * 6
    assert sp.expand(A[0, 0, 0, 0, 0, 0] - l**4 * N_p * (5 * k_n + k_s) / 64) == 0
    assert sp.expand(A[1, 1, 1, 1, 1, 1] - l**4 * N_p * (5 * k_n + k_s) / 64) == 0
    assert sp.expand(A[0, 0, 0, 0, 0, 1] + l**4 * N_p * k_ns / 32) == 0
    assert sp.expand(A[1, 1, 1, 1, 1, 0] - l**4 * N_p * k_ns / 32) == 0
    # K_12 enters through (i, l) = (1, 2): (l^4 N_p / 4) <K_12 c^4> = (l^4 N_p / 4)(k_n - k_s) <c^5 s> + k_ns (<c^6> - <c^4 s^2>)
    assert sp.expand(A[0, 0, 0, 1, 0, 0] - l**4 * N_p * k_ns / 16) == 0
    B = derive_A_g(k22_coupling_sign=-1)
    assert sp.expand(B[0, 0, 0, 0, 0, 1] + l**4 * N_p * k_ns / 32) == 0      # K_11 as eq. (34)
    assert sp.expand(B[1, 1, 1, 1, 1, 0] + l**4 * N_p * k_ns / 32) == 0      # K_22's coupling reversed


def test_mirror_rows_copies_rows_i2_from_the_all_flipped_index():
    A = np.arange(64, dtype=object).reshape((2,) * 6)
    B = mirror_rows(A)
    # flat index n of a [2]*6 array is its index read in binary; flipping every index is 63 - n
    assert B.reshape(-1).tolist() == list(range(32)) + [63 - n for n in range(32, 64)]
    assert A.reshape(-1).tolist() == list(range(64))          # the input is not changed


def _report_A():
    entries, *_ = compare_matrix("M", PRINTED_A, DERIVED_A, NAMED_A)
    return AppendixReport(entries, [{"matrix": "M", "factor": "2", "explanation": "ratio 2 of 3"}], ["F1"])


def test_counts_mismatches_and_record():
    r = _report_A()
    assert STATUSES == ("equal", "equal up to the common factor", "mismatch", "illegible", "missing")
    assert r.counts() == {"M": {"equal": 0, "equal up to the common factor": 2, "mismatch": 4, "illegible": 2,
                                "missing": 0}}
    assert [(e.row, e.col) for e in r.mismatches()] == [(1, 4), (2, 1), (2, 2), (2, 3)]
    d = r.to_json_dict()
    assert list(d) == ["entries", "factors", "findings"]
    assert d["entries"][4] == {"matrix": "M", "row": 2, "col": 1, "printed": "C1 = 4*x", "derived": "x",
                               "status": "mismatch", "note": "printed/derived = 4"}
    assert [list(e) for e in d["entries"]] == [["matrix", "row", "col", "printed", "derived", "status", "note"]] * 8
    assert d["factors"] == [{"matrix": "M", "factor": "2", "explanation": "ratio 2 of 3"}]
    assert d["findings"] == ["F1"]
    # the records are copies: changing one leaves the report alone
    d["factors"][0]["factor"] = "3"
    d["findings"].append("F2")
    assert r.factors[0]["factor"] == "2" and r.findings == ["F1"]


def test_table_of_a_hand_made_report():
    # widths by hand: matrix 6, row 3, col 3, status 29, printed 9 ("ILLEGIBLE"), derived 7 ("derived")
    def line(m, r, c_, st, p, d, note):
        return f"{m:6}  {r:3}  {c_:3}  {st:29}  {p:9}  {d:7}  {note}".rstrip()

    eq, mm = "equal up to the common factor", "mismatch"
    expected = [
        line("matrix", "row", "col", "status", "printed", "derived", "note"),
        "------  ---  ---  -----------------------------  ---------  -------  ----",
        line("M", "1", "1", eq, "2*x", "x", ""),
        line("M", "1", "2", "illegible", "ILLEGIBLE", "y", "transcribed as '+k'; 4k"),
        line("M", "1", "3", "illegible", "ILLEGIBLE", "y", "transcribed as '-k'"),
        line("M", "1", "4", mm, "5*x", "0", "derived is 0"),
        line("M", "2", "1", mm, "C1 = 4*x", "x", "printed/derived = 4"),
        line("M", "2", "2", mm, "C2", "2*y", "[1]"),
        line("M", "2", "3", mm, "C2", "3*y", "[1]"),
        line("M", "2", "4", eq, "2*x*y", "x*y", ""),
        "",
        "notes:",
        f"  [1] (2 entries) {C2_NOTE}",
        "",
        "common factors (printed = factor x derived; entries equal after it read 'equal up to the common factor'):",
        "  M: 2  (ratio 2 of 3)",
        "",
        "counts:",
        "  M: equal up to the common factor 2, mismatch 4, illegible 2",
        "",
        "findings:",
        "  - F1",
    ]
    assert _report_A().to_table().split("\n") == expected


def test_table_cuts_long_cells_and_has_no_notes_without_shared_notes():
    e1 = Entry("ABCDEFGH", 1, 2, "p" * 45, "d" * 41, "equal", "n" * 50)
    e2 = Entry("ABCDEFGH", 10, 2, "q", "e", "missing", "")
    r = AppendixReport([e1, e2], [], ["F"])
    lines = r.to_table().split("\n")
    # matrix capped at 6, status "missing" 7, printed and derived capped at 40, the note never cut
    assert lines[0] == "matrix  row  col  status   " + "printed".ljust(40) + "  " + "derived".ljust(40) + "  note"
    assert lines[1] == "------  ---  ---  -------  " + "-" * 40 + "  " + "-" * 40 + "  ----"
    assert lines[2] == "ABC...  1    2    equal    " + "p" * 37 + "...  " + "d" * 37 + "...  " + "n" * 50
    assert lines[3] == "ABC...  10   2    missing  q" + " " * 41 + "e"
    # row and column numbers are capped at 3 characters too
    wide = AppendixReport([Entry("M", 1234, 5678, "p", "d", "equal")], [], []).to_table().split("\n")
    assert wide[0] == "matrix  row  col  status  printed  derived  note"
    assert wide[2] == "M       ...  ...  equal   p        d"
    assert lines[4:] == ["", "common factors (printed = factor x derived; entries equal after it read "
                         "'equal up to the common factor'):", "", "counts:", "  ABCDEFGH: equal 1, missing 1",
                         "", "findings:", "  - F"]


def test_entry_record_and_equality_ignore_the_expressions():
    a = Entry("M", 1, 2, "x", "y", "equal", "", x, y)
    b = Entry("M", 1, 2, "x", "y", "equal", "", y, x)
    assert a == b
    assert "printed_expr" not in repr(a) and "derived_expr" not in repr(a)
    assert a.to_json_dict() == {"matrix": "M", "row": 1, "col": 2, "printed": "x", "derived": "y", "status": "equal",
                                "note": ""}
    assert Entry("M", 1, 2, "x", "y", "equal").note == ""
