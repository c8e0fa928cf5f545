"""derive/appendix.py by hand: the entry-by-entry verdicts on hand-made printed/derived pairs.

The pairs are small matrices written here in two symbols; each expected entry (printed and derived
text, status, note), factor, count, table line and record is written out by hand from the rules of
the module's docstring.  The contact stiffness of eq. (34) and two entries of eq. (31a) are worked
out by hand from eq. (28) with the isotropic averages <c^6> = 5/16, <c^4 s^2> = 1/16, <c^5 s> = 0.
The whole report (entries, factors, findings in their words) is built from hand-made closed forms,
hypotheses and Tables 2-4 chosen so that every count, ratio, vote and length follows by hand; the
hypotheses' rearrangements are read off numbered arrays.
"""

from __future__ import annotations

import types

import numpy as np
import sympy as sp

from grainmech.derive.appendix import (AppendixReport, Entry, STATUSES, common_factor, compare, compare_matrix,
                                       compare_with, derive_A_g, factored_str, hypotheses, hypothesis_matrices,
                                       hypothesis_scores, mirror_rows, prefactor_evidence, signed_K,
                                       table3_sign_evidence)
from grainmech.derive.appendix_printed import (A_G_ROW_READING, A_U_MISSING, C_M_CONSTANTS, Illegible, Missing, Named,
                                               printed_A_g_entries, printed_C_M)
from grainmech.derive.average import c, s
from grainmech.derive.tensors import G, N_p, k_n, k_ns, k_s, l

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


# ---------------------------------------------------------------------------
# the hypotheses, their scores, the tables' evidence and the whole report, from hand-made inputs
# ---------------------------------------------------------------------------

ROW_ORDERS = ("ijk", "ikj", "jik", "jki", "kij", "kji")      # the six orders of three indices, lexicographic
COL_ORDERS = ("lmn", "lnm", "mln", "mnl", "nlm", "nml")
SIX = ("conventions", "s_reversed", "coupling_reversed", "K22_coupling_reversed", "rows_i2_by_relabelling",
       "transposed")


def _bits(r):
    """Row (or column) r of the 8x8 matrix as its three 0-based indices: r = 4 i + 2 j + k."""
    return r >> 2, (r >> 1) & 1, r & 1


def test_hypothesis_matrices_of_numbered_arrays():
    # base[i, j, k, l, m, n] = 32 i + 16 j + 8 k + 4 l + 2 m + n: entry (r, c) of its 8x8 matrix is 8 r + c
    base = np.arange(64, dtype=object).reshape((2,) * 6)
    H = hypothesis_matrices(base, base + 100, base + 200, base + 300)
    assert list(H) == list(SIX) + [f"index_order_{r}_{c}" for r in ROW_ORDERS for c in COL_ORDERS
                                   if (r, c) != ("ijk", "lmn")]
    assert [H[k][0] for k in SIX] == [
        "eqs. (28), (31a), (34) as in docs/conventions.md",
        "s = (sin t, -cos t) instead of eq. (28)'s (-sin t, cos t)",
        "k_ns -> -k_ns in eqs. (33)-(34)",
        "the k_ns term of K_22 alone with the opposite sign (a slip in one component)",
        "rows 211..222 copied from rows 111..122 by 1<->2 relabelling, keeping k_ns "
        "(a reflection reverses the (n, s) handedness and so k_ns)",
        "rows (lmn) and columns (ijk) swapped"]
    assert H["index_order_jik_lmn"][0] == "rows ordered by (j, i, k), columns by (l, m, n)"
    assert H["index_order_kji_nml"][0] == "rows ordered by (k, j, i), columns by (n, m, l)"
    for r in range(8):
        i, j, k = _bits(r)
        for c in range(8):
            l_, m, n = _bits(c)
            assert H["conventions"][1][r, c] == 8 * r + c
            assert H["s_reversed"][1][r, c] == 8 * r + c + 100
            assert H["coupling_reversed"][1][r, c] == 8 * r + c + 200
            assert H["K22_coupling_reversed"][1][r, c] == 8 * r + c + 300
            # rows i = 2 from the index with every 1 <-> 2: row 7 - r, column 7 - c
            assert H["rows_i2_by_relabelling"][1][r, c] == (8 * r + c if r < 4 else 63 - 8 * r - c)
            assert H["transposed"][1][r, c] == 8 * c + r
            # rows ordered by (j, i, k): row (i, j, k) holds base's row (j, i, k)
            assert H["index_order_jik_lmn"][1][r, c] == 8 * (4 * j + 2 * i + k) + c
            # rows by (k, i, j): position 2 of base's row is i, position 0 is j, position 1 is k
            assert H["index_order_kij_lmn"][1][r, c] == 8 * (4 * j + 2 * k + i) + c
            # columns by (n, m, l): base's column with its indices reversed
            assert H["index_order_ijk_nml"][1][r, c] == 8 * r + (4 * n + 2 * m + l_)
    assert all(isinstance(M, sp.Matrix) and M.shape == (8, 8) for _, M in H.values())


def test_hypotheses_of_the_derivation_by_hand():
    # eq. (31a) by hand with <c^6> = 5/16, <c^4 s^2> = 1/16 (docstring): A_111111 = (l^4 N_p/4)(5 k_n + k_s)/16;
    # A_111112 = (l^4 N_p/4) <K_11 c^3 s> = (l^4 N_p/4) 2 k_ns <c^4 s^2> times the sign of K_11's coupling
    # (-1 by eq. 34, +1 with s or k_ns reversed); A_211212 = (l^4 N_p/4) <K_22 c^3 s>, K_22's coupling +1 by
    # eq. (34); A_122121 = (l^4 N_p/4) <K_11 c s^3> = -(l^4 N_p/4) 2 k_ns <c^2 s^4>
    H = hypotheses()
    assert len(H) == 41
    q = l**4 * N_p / 32
    expected = {  # name: (A_111111, A_111112 at (1, 2), A_211212 at (5, 6))
        "conventions": (5 * k_n + k_s, -k_ns, k_ns),
        "s_reversed": (5 * k_n + k_s, k_ns, -k_ns),
        "coupling_reversed": (5 * k_n + k_s, k_ns, -k_ns),
        "K22_coupling_reversed": (5 * k_n + k_s, -k_ns, -k_ns),
        # row 5 (211) from row 4's flipped index 122 and column 6 (212) from column 3's 121: A_122121
        "rows_i2_by_relabelling": (5 * k_n + k_s, -k_ns, -k_ns),
    }
    for name, (a11, a12, a56) in expected.items():
        M = H[name][1]
        assert sp.expand(M[0, 0] - a11 * q / 2) == 0, name
        assert sp.expand(M[0, 1] - a12 * q) == 0, name
        assert sp.expand(M[4, 5] - a56 * q) == 0, name


PREF = l**4 * N_p / 64        # eq. (31a)'s prefactor: the printed (1/16) l^4 N_p over the factor 4


def _legible_scaled(entries, fill):
    """8x8: PREF times each legible printed entry, ``fill[(row, col)]`` (1-based) times PREF elsewhere."""
    return sp.Matrix(8, 8, lambda i, j: PREF * (entries[i][j] if isinstance(entries[i][j], sp.Expr)
                                                else fill.get((i + 1, j + 1), 0)))


def test_hypothesis_scores_by_hand():
    # printed entries 8 r + c with (1, 2) and (8, 8) illegible: 62 legible; with factor 2 a legible entry stands
    # for (8 r + c) l^4 N_p / 32
    P = [[sp.Integer(8 * r + c) for c in range(8)] for r in range(8)]
    P[0][1], P[7][7] = Illegible("?"), Missing("lost")
    exact = sp.Matrix(8, 8, lambda r, c: (8 * r + c) * l**4 * N_p / 32)
    two_off = exact.copy()
    two_off[6, 0] += k_n                       # (7, 1)
    two_off[1, 2] = -two_off[1, 2]             # (2, 3)
    other_illegible = exact.copy()
    other_illegible[0, 1] = other_illegible[7, 7] = k_s
    hyps = {"zero": ("only the first entry", sp.zeros(8, 8)), "two_off": ("two entries off", two_off),
            "exact": ("every entry", exact), "illegible_differ": ("the illegible ones differ", other_illegible)}
    scores = hypothesis_scores(P, sp.Integer(2), hyps)
    assert [s_[:4] for s_ in scores] == [("exact", "every entry", 62, 62),
                                          ("illegible_differ", "the illegible ones differ", 62, 62),
                                          ("two_off", "two entries off", 60, 62),
                                          ("zero", "only the first entry", 1, 62)]
    assert scores[0][4] == [] and scores[1][4] == [] and scores[2][4] == [(2, 3), (7, 1)]
    # the zero matrix reproduces entry (1, 1) = 0 only
    assert scores[3][4] == [(r + 1, c + 1) for r in range(8) for c in range(8) if (r, c) not in ((0, 0), (0, 1), (7, 7))]


# Tables 2-4 by hand (table, component, N, column) -> value; chosen so every number below follows by hand
VALUES = {}
for _N, (_C11, _kng, _ksg, _a0) in {288: (1.0, 3.0, 1.0, 163.94401), 576: (0.08, 3.0, 1.0, 20.0),
                                     1152: (1.0, 1.0, 1.0, 10.0)}.items():
    VALUES.update({(4, "K_n^M", _N, "inverted"): 2.5, (4, "K_s^M", _N, "inverted"): 0.5,
                   (2, "C^M_11", _N, "model results"): _C11, (4, "K_n^g", _N, "inverted"): _kng,
                   (4, "K_s^g", _N, "inverted"): _ksg, (3, "A_111111", _N, "model results"): _a0})
VALUES.update({(4, "K_ns^g", 576, "inverted"): 0.5, (4, "K_ns^g", 1152, "inverted"): 0.25})
for _comp, _tv in {"A_111112": (0.1, 0.1), "A_112122": (0.2, 0.2), "A_111211": (0.3, 0.3), "A_122222": (0.4, 0.4),
                   "A_211212": (2.0, 0.5), "A_212222": (-3.0, 1.0), "A_221222": (4.375, 2.0)}.items():
    VALUES.update({(3, _comp, 576, "model results"): _tv[0], (3, _comp, 1152, "model results"): _tv[1]})


def value(table, component, N, column):
    return VALUES[(table, component, N, column)]


SIGN_HEAD = ("Table 3's 'model results' (computed by the authors from Table 4's K^g) follow the derived k_ns signs "
             "in {} of {} entries of the i=l=2 block where eq. (37) prints -2k_ns (N = 576, 1152; the i=l=1 block "
             "and row 1's 4k_ns agree with both): ")


def test_table3_sign_evidence_by_hand():
    # positions (0-based) of Table 3's entries: 111112 (0,1), 112122 (1,3), 111211 (0,4), 122222 (3,7),
    # 211212 (4,5), 212222 (5,7), 221222 (6,7); both choices have A_111111 = k_n + k_s
    derived = sp.zeros(8, 8)
    derived[0, 0] = k_n + k_s
    derived[0, 1], derived[1, 3], derived[0, 4] = k_ns, k_n, k_s - k_ns      # the same in both: no vote
    derived[4, 5] = derived[5, 7] = k_ns
    derived[6, 7] = 2 * k_ns
    printed = derived.copy()
    printed[4, 5] = printed[5, 7] = -k_ns
    printed[6, 7] = 3 * k_ns / 2
    # N = 576: k^g = (3, 1, 0.5), A_111111 = 20: an entry c k_ns is predicted as 20 c 0.5 / 4 = 2.5 c;
    # 211212: +2.5 / -2.5 against +2.0 (derived); 212222: +2.5 / -2.5 against -3.0 (printed);
    # 221222: +5.0 / +3.75 against 4.375, equally far: the tie goes to printed.
    # N = 1152: k^g = (1, 1, 0.25), A_111111 = 10: c k_ns -> 10 c 0.25 / 2 = 1.25 c; 211212: +1.25 / -1.25 against
    # +0.5 (derived); 212222: the same against +1.0 (derived); 221222: +2.5 / +1.875 against +2.0 (printed; the two
    # differ by 0.625, less than 1: a vote)
    assert table3_sign_evidence(derived, printed, value) == SIGN_HEAD.format(3, 6) + "; ".join([
        "A_211212(N=576): table +2.0, derived +2.50, printed -2.50",
        "A_212222(N=576): table -3.0, derived +2.50, printed -2.50",
        "A_221222(N=576): table +4.4, derived +5.00, printed +3.75",
        "A_211212(N=1152): table +0.5, derived +1.25, printed -1.25",
        "A_212222(N=1152): table +1.0, derived +1.25, printed -1.25",
        "A_221222(N=1152): table +2.0, derived +2.50, printed +1.88"])
    # the same choices: no entry votes
    assert table3_sign_evidence(derived, derived, value) == SIGN_HEAD.format(0, 0)


def _prefactor_text(lengths, two_r):
    return ("Tables 2-4 cannot fix A^g's prefactor (l^4 N_p of the assemblies is not printed): the length "
            "sqrt(l^4N_p / l^2N_p) they imply is "
            + ", ".join(f"N={N} {p}: {x} um" for N, pair in zip((288, 576, 1152), lengths)
                        for p, x in zip(("1/16", "1/64"), pair))
            + f", against l ~ 2<R> = {two_r} um; the printed 1/16 is closer but the spread between assemblies "
              "(factor 2) makes this inconclusive.")


def test_prefactor_evidence_by_hand():
    # l^2 N_p = C^M_11 8 / (3 K_n^M + K_s^M) = C^M_11 (3 2.5 + 0.5 = 8); l^4 N_p = A_111111 1e-5 16 / (5 k_n^g + k_s^g)
    # (x 4 for 1/64: the length x 2).  N = 288: 163.94401e-5 16/16 / 1 -> 1000 sqrt = 40.49 um (40, 81);
    # N = 576: 20e-5 / 0.08 = 0.0025 -> 50 um (50, 100); N = 1152: 10e-5 16/6 = 2.667e-4 -> 16.33 um (16, 33);
    # radii 10 and 30 um in equal parts: 2 <R> = 40.0 um
    assert prefactor_evidence(value, ((10.0, 0.5), (30.0, 0.5))) == _prefactor_text(
        [("40", "81"), ("50", "100"), ("16", "33")], "40.0")
    # the paper's radii by default: 2 (19 0.52 + 22 0.26 + 28 0.22) = 43.52 um
    assert prefactor_evidence(value).endswith(", against l ~ 2<R> = 43.5 um; the printed 1/16 is closer but the "
                                              "spread between assemblies (factor 2) makes this inconclusive.")


C_M_FINDING = ("Eq. (35) C^M agrees with the derivation entry by entry (factor 1). Its printed strain vector is "
               "(eps11, eps22, eps12); with that literal vector tau12 = (C_1212 + C_1221) eps12 = 2 C33 eps12, so "
               "the printed C33 = l^2N_p(k_n+k_s)/8 presumes the engineering shear 2 eps12 of docs/conventions.md "
               "(a notational slip of the paper, not a different C33).")
HYPOTHESES_TAIL = ("Reversing s (eq. 28) or the coupling sign (eqs. 33-34) flips every k_ns entry, including the "
                   "(i=l=1) block and row 1's 4k_ns that the paper prints as we derive them; no transposition or "
                   "index order helps (A^g is symmetric and its n-factors commute).")
VERDICT = ("Verdict on the k_ns signs: a typo of the paper, not a convention of ours. Both hypotheses that reproduce "
           "every legible entry are slips confined to the i=l=2 block (the garbled '+k_ns' at (5,1) and '-k_s' at "
           "(8,4) point to 4k_ns and -4k_ns, i.e. a symmetric matrix with only K_22's coupling sign slipped), and the "
           "paper's own computations used our signs: ")
# the printed A^g's 56 legible entries hold 12 zeros (row 1: column 8; rows 2, 3: 6, 7; row 4: 5; row 5: 4;
# rows 6, 7: 2, 3; row 8: 1), so 44 legible nonzero entries; the illegible: (4,1-3), (4,8), (5,1), (6,7-8), (8,4)
ILLEGIBLE_FILL = {(5, 1): 4 * k_ns, (8, 4): -4 * k_ns, (6, 8): 7 * k_ns}      # the others 0


def _findings(C_m_text, ratio_count, mismatch, scores_text, K22_pred, rows_pred, sign, nonzero_A_u):
    return ([C_M_FINDING,
             "Eq. (36) C^m: the formulas of its constants are not in the transcription; only rows 1-2 of the pattern "
             "are legible (rows 3-4 are repeated fragments, 8 entries illegible). The legible pattern (C11 C12 C13 "
             "C14 / C12 C11 C13 C14) is consistent with the derivation, which gives " + C_m_text + ". The printed "
             "stress vector (s11, s22, s12, s12) should end in s21.",
             "A^g factor 4: (1/16) l^4 N_p (5k_n + k_s) is l^4 N_p <K_11 n1^4> = l^4 N_p (5k_n+k_s)/16 without the "
             "1/4 of eq. (31a); the 1/4 is dropped, not moved (it is in no entry: the ratio is 4 for "
             f"{ratio_count} legible nonzero entries, and -4 for the rest). We keep eq. (31a) with its 1/4.",
             "Eq. (37), how the transcribed rows are read: " + " ".join(A_G_ROW_READING)]
            + mismatch
            + ["Hypotheses for the A^g mismatches, re-derived with grainmech.derive.average.average (legible entries "
               "reproduced): " + scores_text + HYPOTHESES_TAIL,
               "K22_coupling_reversed predicts, for illegible entries (x 64/(l^4N_p)): " + K22_pred + ".",
               "rows_i2_by_relabelling predicts, for illegible entries (x 64/(l^4N_p)): " + rows_pred + ".",
               VERDICT + sign,
               _prefactor_text([("40", "81"), ("50", "100"), ("16", "33")], "43.5"),
               f"A^u (eq. 37) is missing from the transcription: all 64 entries recorded as missing; the derivation "
               f"(eq. 31b) has {nonzero_A_u} nonzero entries, +-G l^2 N_p/2 at (ijk, lmn) with i != j, l != m, "
               "k = n."])


def _closed_forms(A_g):
    """Hand-made closed forms: C^M half the printed one, C^m with distinct entries, A^u with three nonzero entries."""
    C11, C12 = C_M_CONSTANTS["C11"], C_M_CONSTANTS["C12"]
    C_m = sp.Matrix([[C11, C12, k_n, k_s], [C12, C11, 2 * k_n, 2 * k_s], [0, 0, 3 * k_n, 5 * k_n],
                     [0, 0, 7 * k_n, 11 * k_n]])
    A_u = sp.zeros(8, 8)
    A_u[0, 1], A_u[2, 3], A_u[7, 7] = G, 2 * G, k_n
    return types.SimpleNamespace(C_M=sp.Matrix(printed_C_M()) / 2, C_m=C_m, A_g=A_g, A_u=A_u)


def test_report_of_hand_made_closed_forms_with_two_sign_slips():
    E = printed_A_g_entries()
    A_g = _legible_scaled(E, ILLEGIBLE_FILL)
    A_g[4, 5], A_g[5, 4] = -A_g[4, 5], -A_g[5, 4]            # (5,6), (6,5): +2 k_ns where -2 k_ns is printed
    zero = sp.zeros(8, 8)
    hyps = {"conventions": ("as derived", A_g), "K22_coupling_reversed": ("K_22 slipped", _legible_scaled(E, ILLEGIBLE_FILL)),
            "rows_i2_by_relabelling": ("rows mirrored", _legible_scaled(E, {(5, 1): k_n, (8, 4): k_s, (4, 8): 2 * k_n,
                                                                             (6, 8): 3 * k_s})),
            "transposed": ("zero", zero)}
    hyps.update({f"z{k}": ("zero", zero) for k in range(1, 7)})
    r = compare_with(_closed_forms(A_g), hyps, value)
    assert [e.matrix for e in r.entries] == ["C^M"] * 9 + ["C^m"] * 16 + ["A^g"] * 64 + ["A^u"] * 64
    assert [(e.row, e.col) for e in r.entries[25:89]] == [(i, j) for i in range(1, 9) for j in range(1, 9)]
    assert r.counts() == {
        "C^M": {"equal": 0, "equal up to the common factor": 9, "mismatch": 0, "illegible": 0, "missing": 0},
        # C^m_13 and C^m_14 differ between rows 1 and 2 of the derived matrix: mismatches
        "C^m": {"equal": 4, "equal up to the common factor": 0, "mismatch": 4, "illegible": 8, "missing": 0},
        "A^g": {"equal": 0, "equal up to the common factor": 54, "mismatch": 2, "illegible": 8, "missing": 0},
        "A^u": {"equal": 0, "equal up to the common factor": 0, "mismatch": 0, "illegible": 0, "missing": 64}}
    assert [(e.matrix, e.row, e.col) for e in r.mismatches()] == [
        ("C^m", 1, 3), ("C^m", 1, 4), ("C^m", 2, 3), ("C^m", 2, 4), ("A^g", 5, 6), ("A^g", 6, 5)]
    assert {e.note for e in r.entries if e.matrix == "A^u"} == {A_U_MISSING.why}
    assert r.factors == [
        {"matrix": "C^M", "factor": "2", "explanation": "ratio printed/derived of 5 of 5 legible nonzero entries"},
        {"matrix": "C^m", "factor": "1", "explanation": "ratio printed/derived of 4 of 4 entries with a known value "
                                                       "(C^m_11, C^m_12 from eq. (35) via the 'formally similar' remark)"},
        {"matrix": "A^g", "factor": "4",
         "explanation": "ratio printed/derived of 42 of 44 legible nonzero entries; printed prefactor (1/16) l^4 N_p vs "
                        "derived N_p*l**4/64: eq. (37) drops the 1/4 of eq. (31a) (J_mn J_jk = (l^4/4) n n n n with "
                        "J = l l/2, eq. 4); the entries carry no compensating 1/4"},
        {"matrix": "A^u", "factor": "none", "explanation": A_U_MISSING.why}]
    # (5,6), (6,5): printed (1/16) l^4 N_p (-2 k_ns) / 4 against derived (1/64) l^4 N_p (+2 k_ns)
    slip = "printed -N_p*k_ns*l**4/32 vs derived N_p*k_ns*l**4/32"
    mismatch = [f"A^g mismatches (after the factor): (5,6) {slip}, (6,5) {slip}: all are k_ns entries of the i = l = 2 "
                "block (rows and columns 211..222) printed -2k_ns where the derivation gives +2k_ns; the printed "
                "matrix stays symmetric."]
    # scores: the two slips 56 of 56, as derived 54 (not the two slips), a zero matrix the 12 zeros; the first 8
    scores = ("K22_coupling_reversed 56/56, rows_i2_by_relabelling 56/56, conventions 54/56, transposed 12/56, "
              "z1 12/56, z2 12/56, z3 12/56, z4 12/56. Fully explained by: K22_coupling_reversed (K_22 slipped); "
              "rows_i2_by_relabelling (rows mirrored). ")
    # Table 3: only 211212 (0-based (4,5)) differs between the two; 5 k_n + k_s = 16 and 6 at N = 576, 1152, the
    # entry 2 k_ns = 1 and 0.5: 20 / 16 = +1.25 against +2.0 and 10 0.5 / 6 = +0.83 against +0.5, both derived
    sign = SIGN_HEAD.format(2, 2) + ("A_211212(N=576): table +2.0, derived +1.25, printed -1.25; "
                                     "A_211212(N=1152): table +0.5, derived +0.83, printed -0.83")
    assert r.findings == _findings("C^m_13 = k_n, C^m_14 = k_s = -C^m_13, C^m_33 = C^m_44 = 3*k_n, C^m_34 = 5*k_n",
                                   "42 of 44", mismatch, scores,
                                   "(5,1) 4*k_ns, (8,4) -4*k_ns, (4,8) 0, (6,8) 7*k_ns",
                                   "(5,1) k_n, (8,4) k_s, (4,8) 2*k_n, (6,8) 3*k_s", sign, 3)


def test_report_without_mismatches_or_a_full_hypothesis():
    E = printed_A_g_entries()
    A_g = _legible_scaled(E, ILLEGIBLE_FILL)
    near = A_g.copy()
    near[1, 1] += PREF * k_n                                 # (2,2) off: 55 of 56
    hyps = {"conventions": ("as derived", near), "K22_coupling_reversed": ("K_22 slipped", near),
            "rows_i2_by_relabelling": ("rows mirrored", sp.zeros(8, 8))}
    r = compare_with(_closed_forms(A_g), hyps, value)
    assert r.counts()["A^g"] == {"equal": 0, "equal up to the common factor": 56, "mismatch": 0, "illegible": 8,
                                 "missing": 0}
    scores = ("conventions 55/56, K22_coupling_reversed 55/56, rows_i2_by_relabelling 12/56. "
              "No hypothesis explains every legible entry. ")
    assert r.findings == _findings("C^m_13 = k_n, C^m_14 = k_s = -C^m_13, C^m_33 = C^m_44 = 3*k_n, C^m_34 = 5*k_n",
                                   "44 of 44", [], scores, "(5,1) 4*k_ns, (8,4) -4*k_ns, (4,8) 0, (6,8) 7*k_ns",
                                   "(5,1) 0, (8,4) 0, (4,8) 0, (6,8) 0", SIGN_HEAD.format(0, 0), 3)


def test_compare_is_the_report_of_the_derivation():
    # hand counts of the transcription (test_appendix.py): eq. (35) equal as printed, eq. (36) 8 illegible,
    # eq. (37) 49 equal after the factor 4, 7 k_ns signs, 8 illegible, A^u missing
    r = compare()
    counts = r.counts()
    assert counts["C^M"]["equal"] == 9
    assert counts["C^m"]["illegible"] == 8
    assert counts["A^g"] == {"equal": 0, "equal up to the common factor": 49, "mismatch": 7, "illegible": 8,
                             "missing": 0}
    assert counts["A^u"]["missing"] == 64
    assert [f["factor"] for f in r.factors] == ["1", "1", "4", "none"]
    assert len(r.findings) == 11
