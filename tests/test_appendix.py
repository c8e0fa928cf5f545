"""Appendix I as printed (eqs. 35-37) against independent derivations (derive/appendix.py).

Expected values come from ``sympy.integrate`` over t of the integrands of
eqs. (29)-(31a) written out here from eqs. (28) and (34), from hand counts of
the transcribed text of eq. (37) (``derive/data/appendix_I.txt``, shipped with the
package), and from that text itself; never from the code's own output.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

from grainmech.derive import appendix

ROOT = Path(__file__).resolve().parents[1]

t = sp.Symbol("t", real=True)
kn, ks, kns = sp.symbols("k_n k_s k_ns", real=True)
l, Np = sp.symbols("l N_p", positive=True)
# eq. (28)
n = (sp.cos(t), sp.sin(t))
sv = (-sp.sin(t), sp.cos(t))


def K(i, j, s_sign=1):
    """Eq. (34): K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j), s -> s_sign * s."""
    s_ = [s_sign * x for x in sv]
    return kn * n[i] * n[j] + ks * s_[i] * s_[j] + kns * (n[i] * s_[j] + s_[i] * n[j])


def iso_avg(f):
    """Isotropic xi = 1/(2 pi): (1/2pi) int_0^{2pi} f dt by sympy.integrate."""
    return sp.simplify(sp.integrate(sp.expand(f), (t, 0, 2 * sp.pi)) / (2 * sp.pi))


def C_full(i, j, k, m):
    """Eq. (29): l^2 N_p <K_ik n_j n_l>."""
    return l**2 * Np * iso_avg(K(i, k) * n[j] * n[m])


def A_g_full(idx, s_sign=1):
    """Eq. (31a): (l^4 N_p / 4) <K_il n_j n_k n_m n_n>, idx = (i, j, k, l, m, n) 0-based."""
    i, j, k, m, p, q = idx
    return l**4 * Np / 4 * iso_avg(K(i, m, s_sign) * n[j] * n[k] * n[p] * n[q])


def triple(label):
    return tuple(int(ch) - 1 for ch in label)


@pytest.fixture(scope="module")
def report():
    return appendix.compare()


def _entry(report, matrix, row, col):
    (e,) = [x for x in report.entries if (x.matrix, x.row, x.col) == (matrix, row, col)]
    return e


def test_eq35_transcription_equals_integrated_C_M():
    # hand derivation: C11 = C_1111, C12 = C_1122, C33 = (C_1212 + C_1221)/2 (conventions, engineering shear)
    C11 = C_full(0, 0, 0, 0)
    C12 = C_full(0, 0, 1, 1)
    C33 = (C_full(0, 1, 0, 1) + C_full(0, 1, 1, 0)) / 2
    assert sp.simplify(C11 - l**2 * Np * (3 * kn + ks) / 8) == 0
    assert sp.simplify(appendix.C_M_CONSTANTS["C11"] - C11) == 0
    assert sp.simplify(appendix.C_M_CONSTANTS["C12"] - C12) == 0
    assert sp.simplify(appendix.C_M_CONSTANTS["C33"] - C33) == 0
    P = appendix.printed_C_M()
    # the printed pattern of eq. (35)
    assert P[0][0] == P[1][1] == appendix.C_M_CONSTANTS["C11"]
    assert P[0][1] == P[1][0] == appendix.C_M_CONSTANTS["C12"]
    assert P[2][2] == appendix.C_M_CONSTANTS["C33"]
    assert all(P[i][j] == 0 for i, j in ((0, 2), (1, 2), (2, 0), (2, 1)))


def test_A_g_printed_prefactor_is_4_times_eq_31a(report):
    # A^g_111111 = (l^4 N_p/4)(1/2pi) int K_11 n1^4 dt = l^4 N_p (5k_n + k_s)/64 (sympy.integrate)
    a = A_g_full((0, 0, 0, 0, 0, 0))
    assert sp.simplify(a - l**4 * Np * (5 * kn + ks) / 64) == 0
    printed = appendix.printed_A_g()[0][0]          # (1/16) l^4 N_p (5k_n + k_s) as printed
    assert sp.simplify(printed / a) == 4
    (f,) = [x for x in report.factors if x["matrix"] == "A^g"]
    assert f["factor"] == "4"
    assert {x["matrix"]: x["factor"] for x in report.factors}["C^M"] == "1"


def test_entries_marked_equal_are_equal_and_up_to_the_factor_only_with_it(report):
    factor = {f["matrix"]: sp.sympify(f["factor"]) for f in report.factors if f["factor"] != "none"}
    equal = [e for e in report.entries if e.status == "equal"]
    scaled = [e for e in report.entries if e.status == "equal up to the common factor"]
    assert equal and scaled
    for e in equal:      # equal as printed, no factor
        assert sp.simplify(e.printed_expr - e.derived_expr) == 0, e
    for e in scaled:     # A^g: printed = 4 x derived (eq. 37's 1/16 against eq. 31a's 1/64), never equal as printed
        assert factor[e.matrix] == 4
        assert sp.simplify(e.printed_expr / 4 - e.derived_expr) == 0, e
        assert e.derived_expr == 0 or sp.simplify(e.printed_expr - e.derived_expr) != 0, e
    # re-check a few against sympy.integrate (independent of grainmech.derive.average)
    for row, col in ((1, 5), (2, 2), (4, 4), (5, 2), (7, 6), (8, 8)):
        e = _entry(report, "A^g", row, col)
        assert e.status == "equal up to the common factor"
        idx = triple(appendix.notation.LABELS_A[row - 1]) + triple(appendix.notation.LABELS_A[col - 1])
        assert sp.simplify(e.printed_expr / 4 - A_g_full(idx)) == 0, (row, col)
    e = _entry(report, "C^m", 2, 1)                   # C^m_12 = C^m_2211
    assert e.status == "equal" and sp.simplify(e.printed_expr - C_full(1, 1, 0, 0)) == 0


def test_A_g_mismatches_are_the_k_ns_signs_of_the_i2_l2_block(report):
    # hand reading of the transcription of eq. (37): -2k_ns at these places where +2k_ns is expected
    expected = {(5, 6), (5, 7), (6, 5), (7, 5), (7, 8), (8, 6), (8, 7)}
    got = {(e.row, e.col) for e in report.entries if e.matrix == "A^g" and e.status == "mismatch"}
    assert got == expected
    # the derived sign, by sympy.integrate: A_211212 = (l^4N_p/4) <K_22 n1^3 n2> = + k_ns l^4 N_p / 32
    d = A_g_full(triple("211") + triple("212"))
    assert sp.simplify(d - kns * l**4 * Np / 32) == 0
    for r, c in expected:
        e = _entry(report, "A^g", r, c)
        assert sp.simplify(e.printed_expr / 4 + e.derived_expr) == 0
    # reversing s (eq. 28) flips every k_ns entry, also the i=l=1 block printed as derived: not the explanation
    assert sp.simplify(A_g_full(triple("111") + triple("112"), s_sign=-1) + A_g_full(triple("111") + triple("112"))) == 0
    assert sp.simplify(_entry(report, "A^g", 1, 2).printed_expr / 4 - A_g_full(triple("111") + triple("112"))) == 0


def test_hypothesis_K22_slip_reproduces_every_legible_entry():
    # a K_22 whose k_ns term has the opposite sign, integrated by sympy for the mismatched (5,6) entry
    i, j, k, m, p, q = triple("211") + triple("212")
    K22_slip = kn * n[1] ** 2 + ks * sv[1] ** 2 - 2 * kns * n[1] * sv[1]
    slip = l**4 * Np / 4 * iso_avg(K22_slip * n[j] * n[k] * n[p] * n[q])
    printed = appendix.printed_A_g()[4][5]
    assert sp.simplify(printed / 4 - slip) == 0
    desc, H = appendix.hypotheses()["K22_coupling_reversed"]
    P = appendix.printed_A_g()
    for r in range(8):
        for c in range(8):
            if isinstance(P[r][c], sp.Expr):
                assert sp.expand(P[r][c] / 4 - H[r, c]) == 0, (r + 1, c + 1)


def test_illegible_and_missing_counts(report):
    counts = report.counts()
    # hand count of the transcription of eq. (37): row 4 cols 1-3 and 8, row 5 col 1, row 6 cols 7-8, row 8 col 4
    assert counts["A^g"] == {"equal": 0, "equal up to the common factor": 49, "mismatch": 7, "illegible": 8,
                             "missing": 0}
    assert {(e.row, e.col) for e in report.entries if e.matrix == "A^g" and e.status == "illegible"} == {
        (4, 1), (4, 2), (4, 3), (4, 8), (5, 1), (6, 7), (6, 8), (8, 4)}
    assert counts["C^m"]["illegible"] == 8        # rows 3-4 of eq. (36)
    assert counts["A^u"]["missing"] == 64 and sum(counts["A^u"].values()) == 64
    assert counts["C^M"]["equal"] == 9


def test_transcribed_lines_are_the_papers_text():
    # the shipped transcription (derive/data/appendix_I.txt), read here with its own regular expression
    text = (ROOT / "derive" / "data" / "appendix_I.txt").read_text()
    assert "doi:10.2140/memocs.2015.3.285" in text.splitlines()[0]
    m = re.search(r"\\frac\{1\}\{16\} l\^\{4\} N_\{p\}.*?\\begin\{matrix\}(.*?)\\end\{matrix\}", text, re.S)
    lines = [x.strip().replace("^{g}", "") for x in m.group(1).split(r"\\") if x.strip()]
    assert tuple(lines) == appendix.transcribed_A_g_lines()
    assert [len(x.split("&")) for x in lines] == [8, 8, 8, 8, 7, 8, 9, 8, 9]

    def parse(cell):  # a tiny LaTeX reader for the clean rows: "5k_{n} + k_{s}" -> 5*k_n + k_s
        cell = re.sub(r"(\d)k", r"\1*k", cell.replace("_{ns}", "_ns").replace("_{n}", "_n").replace("_{s}", "_s"))
        return sp.sympify(cell, locals={"k_n": kn, "k_s": ks, "k_ns": kns})

    entries = appendix.printed_A_g_entries()
    for row, line in ((1, 1), (2, 2), (3, 3), (7, 8)):   # clean rows: row -> transcribed line
        assert [parse(x) for x in lines[line - 1].split("&")] == entries[row - 1]


def test_json_schema(report):
    d = report.to_json_dict()
    json.dumps(d)
    assert set(d) == {"entries", "factors", "findings"}
    for e in d["entries"]:
        assert set(e) == {"matrix", "row", "col", "printed", "derived", "status", "note"}
        assert e["matrix"] in ("C^M", "C^m", "A^g", "A^u")
        size = {"C^M": 3, "C^m": 4, "A^g": 8, "A^u": 8}[e["matrix"]]
        assert 1 <= e["row"] <= size and 1 <= e["col"] <= size
        assert e["status"] in ("equal", "equal up to the common factor", "mismatch", "illegible", "missing")
        assert isinstance(e["printed"], str) and isinstance(e["derived"], str)
        if e["status"] == "illegible":
            assert e["printed"] == "ILLEGIBLE" and "transcribed as" in e["note"]
    assert len(d["entries"]) == 9 + 16 + 64 + 64
    for f in d["factors"]:
        assert set(f) == {"matrix", "factor", "explanation"}
    assert all(isinstance(x, str) for x in d["findings"]) and d["findings"]
    table = report.to_table()
    assert "A^g" in table and "findings:" in table
    # the note of the 64 missing A^u entries is written once, with its count
    entries_and_notes = table.split("common factors")[0]
    assert entries_and_notes.count("[A^u] is absent from the transcription") == 1 and "(64 entries)" in table


def test_cli_check_appendix_json_runs():
    out = subprocess.run([sys.executable, "-m", "grainmech", "check-appendix", "--json"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert len(d["entries"]) == 153
    g = {(e["row"], e["col"]): e for e in d["entries"] if e["matrix"] == "A^g"}
    assert g[(5, 6)]["status"] == "mismatch" and g[(1, 1)]["status"] == "equal up to the common factor"
    strict = subprocess.run([sys.executable, "-m", "grainmech", "check-appendix", "--strict"], cwd=ROOT,
                            capture_output=True, text=True, timeout=120)
    # the 7 k_ns signs of eq. (37) (test above) are mismatches: --strict fails and names them
    assert strict.returncode == 1 and "common factors" in strict.stdout
    assert "7 printed entries mismatch" in strict.stderr and "A^g(5,6)" in strict.stderr
