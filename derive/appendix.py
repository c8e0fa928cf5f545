"""Appendix I as printed (eqs. 35-37), entry by entry, and its comparison with the derivation.

The printed entries and table numbers are in :mod:`grainmech.derive.appendix_printed` (re-exported
here); this module re-derives, compares and explains.

The paper's closed forms for the isotropic density ``xi = 1/(2 pi)``:

* eq. (35): ``C^M`` 3x3 over ``(11, 22, 12)`` with ``C11 = l^2 N_p (3k_n + k_s)/8``,
  ``C12 = l^2 N_p (k_n - k_s)/8``, ``C33 = l^2 N_p (k_n + k_s)/8``;
* eq. (36): ``C^m`` 4x4 over ``(11, 22, 12, 21)``, printed as a pattern of named
  constants ``C^m_11 .. C^m_14`` whose formulas are not in the transcription; only the
  first two rows are legible;
* eq. (37): ``A^g`` 8x8 over ``111 .. 222`` with the prefactor ``(1/16) l^4 N_p``;
  rows 4, 5, 6 and 8 are partly garbled in the transcription, and ``A^u`` is missing
  ("and" followed by nothing).

The transcription is data built directly as sympy expressions in the symbols of
:mod:`grainmech.derive.tensors` (``k_n, k_s, k_ns, G, l, N_p``; the paper's superscripts
M, m, g are dropped because each matrix involves one kind only).  Entries that
cannot be read are :class:`Illegible` (with the transcribed snippet), entries the
copy does not contain are :class:`Missing`, and eq. (36)'s named constants are
:class:`Named`.

:func:`compare` finds, for each matrix, the constant ratio printed/derived that
explains most legible nonzero entries (the *factor*, reported separately), then
compares every entry after removing it, and tests hypotheses for the
mismatches by re-deriving ``A^g`` (eq. 31a) under alternative conventions with
:func:`grainmech.derive.average.average`.  Its decisions are taken by functions of their inputs
(:func:`compare_with` of the closed forms and the hypotheses, :func:`hypothesis_matrices`,
:func:`hypothesis_scores`, :func:`table3_sign_evidence`, :func:`prefactor_evidence` of the tables), so each
can be checked on small hand-made inputs without the derivation.
"""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp

from grainmech.derive import notation
from grainmech.derive.average import average, c, isotropic, s
from grainmech.derive.tensors import G, N_p, closed_forms, isotropic_harmonics, k_n, k_ns, k_s, l

from grainmech.derive.appendix_printed import (  # noqa: F401  (the printed data, re-exported)
    A_G_PRINTED_PREFACTOR, A_G_ROW_READING, A_U_MISSING, C_M_CONSTANTS, C_M_PATTERN, RADII_UM,
    TABLE_3_SIGN_ENTRIES, C_m_TRANSCRIBED_AFTER_ROW2, Illegible, Missing, Named, printed_A_g, printed_A_g_entries,
    printed_C_M, printed_C_m, printed_C_m_constants, table_3_model, table_4_K_g, transcribed_A_g_lines,
    transcribed_text, printed_value)

#: Status of a compared entry: ``equal`` (printed = derived), ``equal up to the common factor``
#: (printed = factor x derived, the factor of its matrix reported apart), ``mismatch``,
#: ``illegible`` (the transcription garbles it), ``missing`` (the transcription does not hold it).
EQUAL, EQUAL_UP_TO_FACTOR = "equal", "equal up to the common factor"
STATUSES = (EQUAL, EQUAL_UP_TO_FACTOR, "mismatch", "illegible", "missing")


# ---------------------------------------------------------------------------
# re-derivations of A^g under alternative conventions (hypotheses for mismatches)
# ---------------------------------------------------------------------------


def signed_K(s_sign: int = 1, coupling_sign: int = 1, k22_coupling_sign: int = 1):
    """Eq. (34) with optional sign changes: s -> s_sign * s (eq. 28), k_ns -> coupling_sign * k_ns (eq. 33),
    and the k_ns term of K_22 alone multiplied by ``k22_coupling_sign``."""
    n = (c, s)
    t = (-s * s_sign, c * s_sign)
    K = [[k_n * n[i] * n[j] + k_s * t[i] * t[j] + coupling_sign * k_ns * (n[i] * t[j] + t[i] * n[j])
          for j in range(2)] for i in range(2)]
    if k22_coupling_sign != 1:
        K[1][1] = k_n * n[1] ** 2 + k_s * t[1] ** 2 + k22_coupling_sign * coupling_sign * 2 * k_ns * n[1] * t[1]
    return K


def derive_A_g(**signs) -> np.ndarray:
    """Eq. (31a), isotropic: ``(l^4 N_p/4) <K_il n_j n_k n_m n_n>`` as ``[2]*6`` with the signs of :func:`signed_K`."""
    K = signed_K(**signs)
    n = (c, s)
    out = np.empty((2,) * 6, dtype=object)
    for i, j, k, m, p, q in itertools.product(range(2), repeat=6):
        out[i, j, k, m, p, q] = sp.expand(l**4 * N_p / 4 * isotropic(average(K[i][m] * n[j] * n[k] * n[p] * n[q])))
    return out


def mirror_rows(A: np.ndarray) -> np.ndarray:
    """Rows i = 2 rebuilt from rows i = 1 by relabelling 1 <-> 2 *without* the k_ns sign change a reflection implies."""
    B = A.copy()
    flip = lambda idx: tuple(1 - x for x in idx)  # noqa: E731
    for idx in itertools.product(range(2), repeat=6):
        if idx[0] == 1:
            B[idx] = A[flip(idx)]
    return B


@lru_cache(maxsize=None)
def hypotheses() -> dict[str, tuple[str, sp.Matrix]]:
    """Alternative derivations of the isotropic A^g 8x8: name -> (description, matrix)."""
    return hypothesis_matrices(derive_A_g(), derive_A_g(s_sign=-1), derive_A_g(coupling_sign=-1),
                               derive_A_g(k22_coupling_sign=-1))


def hypothesis_matrices(base: np.ndarray, s_reversed: np.ndarray, coupling_reversed: np.ndarray,
                        k22_coupling_reversed: np.ndarray) -> dict[str, tuple[str, sp.Matrix]]:
    """The hypotheses of :func:`hypotheses` from the ``[2]*6`` arrays of :func:`derive_A_g` (eq. 31a as derived,
    then with ``s_sign=-1``, ``coupling_sign=-1``, ``k22_coupling_sign=-1``): name -> (description, 8x8 matrix).
    The mirrored rows, the transposition and the 35 other index orders are rearrangements of ``base``."""
    M = lambda a: sp.Matrix(notation.A_matrix(a).tolist())  # noqa: E731
    out = {
        "conventions": ("eqs. (28), (31a), (34) as in docs/conventions.md", M(base)),
        "s_reversed": ("s = (sin t, -cos t) instead of eq. (28)'s (-sin t, cos t)", M(s_reversed)),
        "coupling_reversed": ("k_ns -> -k_ns in eqs. (33)-(34)", M(coupling_reversed)),
        "K22_coupling_reversed": ("the k_ns term of K_22 alone with the opposite sign (a slip in one component)",
                                  M(k22_coupling_reversed)),
        "rows_i2_by_relabelling": ("rows 211..222 copied from rows 111..122 by 1<->2 relabelling, keeping k_ns "
                                   "(a reflection reverses the (n, s) handedness and so k_ns)", M(mirror_rows(base))),
        "transposed": ("rows (lmn) and columns (ijk) swapped", M(base).T),
    }
    for pr in itertools.permutations(range(3)):
        for pc in itertools.permutations(range(3)):
            if pr == (0, 1, 2) and pc == (0, 1, 2):
                continue
            a = np.transpose(base, pr + tuple(3 + x for x in pc))
            name = "index_order_" + "".join("ijk"[x] for x in pr) + "_" + "".join("lmn"[x] for x in pc)
            out[name] = (f"rows ordered by ({', '.join('ijk'[x] for x in pr)}), columns by "
                         f"({', '.join('lmn'[x] for x in pc)})", M(a))
    return out


# ---------------------------------------------------------------------------
# the comparison
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Entry:
    """One printed entry beside the derived one; row, col 1-based as in the paper."""

    matrix: str
    row: int
    col: int
    printed: str
    derived: str
    status: str
    note: str = ""
    printed_expr: sp.Expr | None = field(default=None, compare=False, repr=False)
    derived_expr: sp.Expr | None = field(default=None, compare=False, repr=False)

    def to_json_dict(self) -> dict:
        return {"matrix": self.matrix, "row": self.row, "col": self.col, "printed": self.printed,
                "derived": self.derived, "status": self.status, "note": self.note}


@dataclass
class AppendixReport:
    """Result of :func:`compare`: entries, one common factor per matrix, findings in words."""

    entries: list[Entry]
    factors: list[dict]
    findings: list[str]

    def counts(self) -> dict[str, dict[str, int]]:
        out: dict[str, dict[str, int]] = {}
        for e in self.entries:
            out.setdefault(e.matrix, {st: 0 for st in STATUSES})[e.status] += 1
        return out

    def to_json_dict(self) -> dict:
        return {"entries": [e.to_json_dict() for e in self.entries],
                "factors": [dict(f) for f in self.factors],
                "findings": list(self.findings)}

    def mismatches(self) -> list[Entry]:
        return [e for e in self.entries if e.status == "mismatch"]

    def to_table(self) -> str:
        """Plain text: one line per entry; a note shared by several entries is written once, below."""
        notes: dict[str, int] = {}
        for e in self.entries:
            if e.note:
                notes[e.note] = notes.get(e.note, 0) + 1
        marks = {t: f"[{k}]" for k, t in enumerate((t for t, n in notes.items() if n > 1), 1)}
        head = ("matrix", "row", "col", "status", "printed", "derived", "note")
        rows = [(e.matrix, str(e.row), str(e.col), e.status, e.printed, e.derived, marks.get(e.note, e.note))
                for e in self.entries]
        cap = (6, 3, 3, 29, 40, 40, 0)
        widths = [min(max(len(r[i]) for r in rows + [head]), cap[i] or 10**6) for i in range(len(head))]

        def fmt(r):
            cells = []
            for i, x in enumerate(r):
                if cap[i] and len(x) > widths[i]:
                    x = x[: widths[i] - 3] + "..."
                cells.append(x.ljust(widths[i]) if i < len(r) - 1 else x)
            return "  ".join(cells).rstrip()

        lines = [fmt(head), "  ".join("-" * w for w in widths[:-1]) + "  ----"]
        lines += [fmt(r) for r in rows]
        if marks:
            lines += ["", "notes:"] + [f"  {m} ({notes[t]} entries) {t}" for t, m in marks.items()]
        lines += ["", "common factors (printed = factor x derived; entries equal after it read "
                  f"'{EQUAL_UP_TO_FACTOR}'):"]
        lines += [f"  {f['matrix']}: {f['factor']}  ({f['explanation']})" for f in self.factors]
        lines += ["", "counts:"]
        lines += [f"  {m}: " + ", ".join(f"{k} {v}" for k, v in cnt.items() if v) for m, cnt in self.counts().items()]
        lines += ["", "findings:"] + [f"  - {x}" for x in self.findings]
        return "\n".join(lines)


def factored_str(e: sp.Expr) -> str:
    return str(sp.factor(e)) if e != 0 else "0"


def common_factor(pairs: list[tuple[sp.Expr, sp.Expr]]) -> tuple[sp.Expr, int, int]:
    """The most frequent ratio printed/derived over legible pairs with both nonzero: (ratio, how many, of how many)."""
    ratios = [sp.simplify(p / d) for p, d in pairs if p != 0 and d != 0]
    if not ratios:
        return sp.Integer(1), 0, 0
    ratio, count = Counter(ratios).most_common(1)[0]
    return ratio, count, len(ratios)


def compare_matrix(name: str, printed: list[list[object]], derived: sp.Matrix,
                    named: dict[str, object] | None = None) -> tuple[list[Entry], sp.Expr, int, int]:
    named = named or {}

    def value(p):
        if isinstance(p, Named):
            v = named.get(p.name, Missing(f"no value for {p.name}"))
            return v if isinstance(v, sp.Expr) else None
        return p if isinstance(p, sp.Expr) else None

    pairs = [(value(printed[i][j]), derived[i, j]) for i in range(derived.rows) for j in range(derived.cols)
             if value(printed[i][j]) is not None]
    factor, count, total = common_factor(pairs)
    # positions of each named constant, to check eq. (36)'s pattern where the value is unknown
    positions: dict[str, list[tuple[int, int]]] = {}
    for i, row in enumerate(printed):
        for j, p in enumerate(row):
            if isinstance(p, Named):
                positions.setdefault(p.name, []).append((i, j))
    entries = []
    for i in range(derived.rows):
        for j in range(derived.cols):
            p, d = printed[i][j], derived[i, j]
            v = value(p)
            ds = factored_str(d)
            if isinstance(p, Illegible):
                note = f"transcribed as '{p.raw}'" + (f"; {p.reading}" if p.reading else "")
                entries.append(Entry(name, i + 1, j + 1, "ILLEGIBLE", ds, "illegible", note, None, d))
                continue
            if v is None:  # missing: a whole matrix, or a named constant without formula
                if isinstance(p, Named):
                    same = [derived[a, b] for a, b in positions[p.name]]
                    consistent = all(sp.simplify(x - same[0]) == 0 for x in same)
                    where = ", ".join(f"({a + 1},{b + 1})" for a, b in positions[p.name])
                    why = named.get(p.name).why if isinstance(named.get(p.name), Missing) else ""
                    note = (f"{why}; the pattern puts {p.name} at {where}: derived entries there "
                            + ("are equal" if consistent else "DIFFER"))
                    entries.append(Entry(name, i + 1, j + 1, p.name, ds, "missing" if consistent else "mismatch",
                                         note, None, d))
                else:
                    entries.append(Entry(name, i + 1, j + 1, "MISSING", ds, "missing", p.why, None, d))
                continue
            ok = sp.simplify(v / factor - d) == 0
            ps = factored_str(v) if not isinstance(p, Named) else f"{p.name} = {factored_str(v)}"
            note = ""
            if not ok:
                r = sp.simplify(v / d) if d != 0 else None
                note = f"printed/derived = {r}" if r is not None else "derived is 0"
            status = "mismatch" if not ok else EQUAL if factor == 1 else EQUAL_UP_TO_FACTOR
            entries.append(Entry(name, i + 1, j + 1, ps, ds, status, note, v, d))
    return entries, factor, count, total


def hypothesis_scores(printed_entries: list[list[object]], factor: sp.Expr,
                      hyps: dict[str, tuple[str, sp.Matrix]]) -> list[tuple[str, str, int, int, list]]:
    """For each hypothesis of ``hyps`` (:func:`hypotheses`): how many legible printed A^g entries (after ``factor``)
    it reproduces, as (name, description, reproduced, legible, the 1-based positions it misses), most first."""
    legible = [(i, j, printed_entries[i][j] * A_G_PRINTED_PREFACTOR / factor)
               for i in range(8) for j in range(8) if isinstance(printed_entries[i][j], sp.Expr)]
    out = []
    for name, (desc, H) in hyps.items():
        bad = [(i + 1, j + 1) for i, j, v in legible if sp.expand(v - H[i, j]) != 0]
        out.append((name, desc, len(legible) - len(bad), len(legible), bad))
    out.sort(key=lambda x: -x[2])
    return out


def table3_sign_evidence(derived: sp.Matrix, printed: sp.Matrix, value) -> str:
    """Which k_ns signs of A^g did the authors' own "model results" (Table 3) use?

    ``derived`` and ``printed`` are A^g 8x8 under the two sign choices (:func:`hypotheses`' ``conventions`` and
    ``K22_coupling_reversed``); ``value(table, component, N, column)`` reads Tables 3-4 as printed
    (:func:`printed_value`).  Each entry of :data:`TABLE_3_SIGN_ENTRIES` is predicted as ``A_111111`` of the table
    times the entry's ratio to ``A_111111`` at Table 4's K^g, and votes for the closer choice where the two differ."""
    votes = Counter()
    detail = []
    for N in (576, 1152):  # N = 288's k_ns^g (1.2e-4) is too small to move the printed digit
        kn, ks, kns = (value(4, c_, N, "inverted") for c_ in ("K_n^g", "K_s^g", "K_ns^g"))
        vals = {k_n: kn, k_s: ks, k_ns: kns}
        a0 = value(3, "A_111111", N, "model results")  # the ratio to A_111111 removes l^4 N_p
        for comp in TABLE_3_SIGN_ENTRIES:
            tv = value(3, comp, N, "model results")
            _, r, cc = notation.parse_component(comp)
            pd = a0 * float((derived[r, cc] / derived[0, 0]).subs(vals))
            pp = a0 * float((printed[r, cc] / printed[0, 0]).subs(vals))
            who = "derived" if abs(pd - tv) < abs(pp - tv) else "printed"
            if abs(pd - pp) > 1e-12:  # only entries where the two sign choices differ can vote
                votes[who] += 1
                detail.append(f"{comp}(N={N}): table {tv:+.1f}, derived {pd:+.2f}, printed {pp:+.2f}")
    return (f"Table 3's 'model results' (computed by the authors from Table 4's K^g) follow the derived k_ns "
            f"signs in {votes['derived']} of {sum(votes.values())} entries of the i=l=2 block where eq. (37) "
            f"prints -2k_ns (N = 576, 1152; the i=l=1 block and row 1's 4k_ns agree with both): " + "; ".join(detail))


def prefactor_evidence(value, radii=RADII_UM) -> str:
    """Implied length sqrt(l^4N_p / l^2N_p) from Tables 2-4 under the printed 1/16 and the derived 1/64.

    ``value(table, component, N, column)`` reads Tables 2-4 as printed (:func:`printed_value`); ``radii`` are
    (radius in um, proportion) pairs (:data:`RADII_UM`)."""
    mean_r = sum(r * w for r, w in radii)
    parts = []
    for N in (288, 576, 1152):
        knM, ksM = (value(4, c_, N, "inverted") for c_ in ("K_n^M", "K_s^M"))
        l2Np = value(2, "C^M_11", N, "model results") * 8 / (3 * knM + ksM)   # eq. (35), kN/mm^2 per kN/mm
        kng, ksg = (value(4, c_, N, "inverted") for c_ in ("K_n^g", "K_s^g"))
        l4Np_16 = value(3, "A_111111", N, "model results") * 1e-5 * 16 / (5 * kng + ksg)  # eq. (37) as printed
        for pref, l4Np in (("1/16", l4Np_16), ("1/64", 4 * l4Np_16)):
            parts.append(f"N={N} {pref}: {1000 * np.sqrt(l4Np / l2Np):.0f} um")
    return ("Tables 2-4 cannot fix A^g's prefactor (l^4 N_p of the assemblies is not printed): the length "
            "sqrt(l^4N_p / l^2N_p) they imply is " + ", ".join(parts)
            + f", against l ~ 2<R> = {2 * mean_r:.1f} um; the printed 1/16 is closer but the spread between "
              "assemblies (factor 2) makes this inconclusive.")


def compare() -> AppendixReport:
    """Compare eqs. (35)-(37) as printed with the derivation (``closed_forms(isotropic_harmonics())``)."""
    return compare_with(closed_forms(isotropic_harmonics()), hypotheses())


def compare_with(cf, hyps: dict[str, tuple[str, sp.Matrix]], value=printed_value) -> AppendixReport:
    """The report of :func:`compare` for derived closed forms ``cf`` (``C_M`` 3x3, ``C_m`` 4x4, ``A_g`` and ``A_u``
    8x8 sympy matrices, as :func:`grainmech.derive.tensors.closed_forms` gives), the hypotheses ``hyps`` (as
    :func:`hypotheses`, with ``conventions``, ``K22_coupling_reversed`` and ``rows_i2_by_relabelling``) and the
    tables read by ``value`` (:func:`printed_value`), against eqs. (35)-(37) as printed."""
    entries: list[Entry] = []
    factors: list[dict] = []
    findings: list[str] = []

    # eq. (35)
    e, f, n, tot = compare_matrix("C^M", printed_C_M(), cf.C_M)
    entries += e
    factors.append({"matrix": "C^M", "factor": str(f),
                    "explanation": f"ratio printed/derived of {n} of {tot} legible nonzero entries"})
    findings.append("Eq. (35) C^M agrees with the derivation entry by entry (factor 1). Its printed strain vector "
                    "is (eps11, eps22, eps12); with that literal vector tau12 = (C_1212 + C_1221) eps12 = "
                    "2 C33 eps12, so the printed C33 = l^2N_p(k_n+k_s)/8 presumes the engineering shear "
                    "2 eps12 of docs/conventions.md (a notational slip of the paper, not a different C33).")

    # eq. (36)
    e, f, n, tot = compare_matrix("C^m", printed_C_m(), cf.C_m, printed_C_m_constants())
    entries += e
    factors.append({"matrix": "C^m", "factor": str(f),
                    "explanation": f"ratio printed/derived of {n} of {tot} entries with a known value "
                                   "(C^m_11, C^m_12 from eq. (35) via the 'formally similar' remark)"})
    findings.append("Eq. (36) C^m: the formulas of its constants are not in the transcription; only rows 1-2 of the pattern "
                    "are legible (rows 3-4 are repeated fragments, 8 entries illegible). The legible pattern "
                    "(C11 C12 C13 C14 / C12 C11 C13 C14) is consistent with the derivation, which gives "
                    f"C^m_13 = {factored_str(cf.C_m[0, 2])}, C^m_14 = {factored_str(cf.C_m[0, 3])} = -C^m_13, "
                    f"C^m_33 = C^m_44 = {factored_str(cf.C_m[2, 2])}, C^m_34 = {factored_str(cf.C_m[2, 3])}. The printed "
                    "stress vector (s11, s22, s12, s12) should end in s21.")

    # eq. (37), A^g
    pe = printed_A_g_entries()
    e, f, n, tot = compare_matrix("A^g", printed_A_g(), cf.A_g)
    entries += e
    d111 = cf.A_g[0, 0]
    factors.append({"matrix": "A^g", "factor": str(f),
                    "explanation": f"ratio printed/derived of {n} of {tot} legible nonzero entries; printed "
                                   f"prefactor (1/16) l^4 N_p vs derived {factored_str(d111 / (5 * k_n + k_s))}: "
                                   "eq. (37) drops the 1/4 of eq. (31a) (J_mn J_jk = (l^4/4) n n n n with "
                                   "J = l l/2, eq. 4); the entries carry no compensating 1/4"})
    findings.append(f"A^g factor {f}: (1/16) l^4 N_p (5k_n + k_s) is l^4 N_p <K_11 n1^4> = l^4 N_p (5k_n+k_s)/16 "
                    "without the 1/4 of eq. (31a); the 1/4 is dropped, not moved (it is in no entry: the ratio "
                    f"is {f} for {n} of {tot} legible nonzero entries, and -{f} for the rest). "
                    "We keep eq. (31a) with its 1/4.")
    findings.append("Eq. (37), how the transcribed rows are read: " + " ".join(A_G_ROW_READING))
    mism = [x for x in e if x.status == "mismatch"]
    if mism:
        findings.append("A^g mismatches (after the factor): " + ", ".join(
            f"({x.row},{x.col}) printed {sp.factor(x.printed_expr / f)} vs derived {x.derived}" for x in mism)
            + ": all are k_ns entries of the i = l = 2 block (rows and columns 211..222) printed -2k_ns where "
              "the derivation gives +2k_ns; the printed matrix stays symmetric.")
    scores = hypothesis_scores(pe, f, hyps)
    full = [s_ for s_ in scores if s_[2] == s_[3]]
    top = ", ".join(f"{nm} {ok}/{tot_}" for nm, _, ok, tot_, _ in scores[:8])
    findings.append("Hypotheses for the A^g mismatches, re-derived with grainmech.derive.average.average (legible entries "
                    "reproduced): " + top + ". "
                    + ("Fully explained by: " + "; ".join(f"{nm} ({d})" for nm, d, *_ in full) + ". "
                       if full else "No hypothesis explains every legible entry. ")
                    + "Reversing s (eq. 28) or the coupling sign (eqs. 33-34) flips every k_ns entry, including "
                      "the (i=l=1) block and row 1's 4k_ns that the paper prints as we derive them; no transposition "
                      "or index order helps (A^g is symmetric and its n-factors commute).")
    for nm in ("K22_coupling_reversed", "rows_i2_by_relabelling"):
        H = hyps[nm][1]
        pred = ", ".join(f"({i + 1},{j + 1}) {factored_str(H[i, j] * 64 / (l**4 * N_p))}"
                         for i, j in ((4, 0), (7, 3), (3, 7), (5, 7)))
        findings.append(f"{nm} predicts, for illegible entries (x 64/(l^4N_p)): {pred}.")
    findings.append("Verdict on the k_ns signs: a typo of the paper, not a convention of ours. Both hypotheses "
                    "that reproduce every legible entry are slips confined to the i=l=2 block (the garbled "
                    "'+k_ns' at (5,1) and '-k_s' at (8,4) point to 4k_ns and -4k_ns, i.e. a symmetric matrix "
                    "with only K_22's coupling sign slipped), and the paper's own computations used our signs: "
                    + table3_sign_evidence(hyps["conventions"][1], hyps["K22_coupling_reversed"][1], value))
    findings.append(prefactor_evidence(value))

    # eq. (37), A^u
    e, *_ = compare_matrix("A^u", [[A_U_MISSING] * 8 for _ in range(8)], cf.A_u)
    entries += e
    factors.append({"matrix": "A^u", "factor": "none", "explanation": A_U_MISSING.why})
    nz = sum(1 for x in cf.A_u if x != 0)
    findings.append(f"A^u (eq. 37) is missing from the transcription: all 64 entries recorded as missing; the derivation "
                    f"(eq. 31b) has {nz} nonzero entries, +-G l^2 N_p/2 at (ijk, lmn) with i != j, l != m, k = n.")
    return AppendixReport(entries=entries, factors=factors, findings=findings)
