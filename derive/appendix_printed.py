"""Appendix I of the paper as printed (eqs. 35-37), entry by entry, and the printed numbers of Tables 2-4
that test it: the data that :mod:`grainmech.derive.appendix` compares with the derivation.

The matrices are typed from the paper's text as transcribed (``data/appendix_I.txt``) as sympy
expressions in the symbols of :mod:`grainmech.derive.tensors`; entries the transcription garbles
are :class:`Illegible`, entries it lacks :class:`Missing`, eq. (36)'s named constants :class:`Named`.
The table values come from ``data/paper_tables.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from grainmech.derive.tensors import N_p, k_n, k_ns, k_s, l


# ---------------------------------------------------------------------------
# markers for entries that are not a legible formula
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Illegible:
    """An entry the transcription garbled: ``raw`` is its text at that place, ``reading`` our guess (not used)."""

    raw: str
    reading: str = ""


@dataclass(frozen=True)
class Missing:
    """An entry (or a whole matrix) that the transcription of the paper does not contain."""

    why: str


@dataclass(frozen=True)
class Named:
    """A named constant printed in place of a formula (eq. 36: ``C^m_11`` ..)."""

    name: str


# ---------------------------------------------------------------------------
# eq. (35): C^M
# ---------------------------------------------------------------------------

#: Eq. (35) as printed: the three constants ...
C_M_CONSTANTS: dict[str, sp.Expr] = {
    "C11": sp.Rational(1, 8) * l**2 * N_p * (3 * k_n + k_s),
    "C33": sp.Rational(1, 8) * l**2 * N_p * (k_n + k_s),
    "C12": sp.Rational(1, 8) * l**2 * N_p * (k_n - k_s),
}
#: ... and the matrix pattern (acting on the printed vector (eps11, eps22, eps12)).
C_M_PATTERN = (("C11", "C12", "0"),
               ("C12", "C11", "0"),
               ("0", "0", "C33"))


def printed_C_M() -> list[list[sp.Expr]]:
    """Eq. (35): the printed 3x3 C^M, ``[3, 3]`` list of sympy expressions."""
    return [[sp.Integer(0) if name == "0" else C_M_CONSTANTS[name] for name in row] for row in C_M_PATTERN]


# ---------------------------------------------------------------------------
# eq. (36): C^m
# ---------------------------------------------------------------------------

#: The transcription of eq. (36) after its second row: about 25 rows of repeated C^m_12 .. C^m_14
#: fragments, no fourth column structure; the first ones are kept here.
C_m_TRANSCRIBED_AFTER_ROW2 = (r"C_{12}^{m} & C_{13}^{m} & C_{13}^{m} & C_{12}^{m} \\ "
                      r"C_{13}^{m} & C_{13}^{m} & C_{12}^{m} & C_{12}^{m} \\ "
                      r"C_{14}^{m} & C_{12}^{m} & C_{33}^{m} & C_{12}^{m} \\ "
                      r"C_{14}^{m} & C_{12}^{m} & C_{33}^{m} & C_{12}^{m} \\ ...")


def printed_C_m() -> list[list[object]]:
    """Eq. (36) as far as legible: rows 1-2 as named constants, rows 3-4 :class:`Illegible`."""
    ill = Illegible(raw=C_m_TRANSCRIBED_AFTER_ROW2,
                    reading="probably C13 C13 C33 C34 / C14 C14 C34 C44 (the transcription repeats fragments)")
    return [[Named("C^m_11"), Named("C^m_12"), Named("C^m_13"), Named("C^m_14")],
            [Named("C^m_12"), Named("C^m_11"), Named("C^m_13"), Named("C^m_14")],
            [ill] * 4,
            [ill] * 4]


def printed_C_m_constants() -> dict[str, object]:
    """Values of eq. (36)'s named constants that the paper gives.

    Eq. (36)'s own formulas are not in the transcription.  The paper states below eq. (37)
    that C^M and C^m "are formally similar ... the only difference" being the
    grain-pair constants, so ``C^m_1111 = C^M_1111`` and ``C^m_1122 = C^M_1122``
    follow from eq. (35) (these two components are not changed by C^M's
    symmetrisation).  ``C^m_13 = C^m_1112`` and ``C^m_14 = C^m_1121`` carry k_ns,
    which eq. (35) symmetrises away: their formulas are missing.
    """
    return {"C^m_11": C_M_CONSTANTS["C11"], "C^m_12": C_M_CONSTANTS["C12"],
            "C^m_13": Missing("eq. (36)'s formula for C^m_13 is not in the transcription"),
            "C^m_14": Missing("eq. (36)'s formula for C^m_14 is not in the transcription")}


# ---------------------------------------------------------------------------
# eq. (37): A^g (and the missing A^u)
# ---------------------------------------------------------------------------

#: Eq. (37): the printed prefactor of [A^g]_8x8.
A_G_PRINTED_PREFACTOR = sp.Rational(1, 16) * l**4 * N_p

#: The transcribed text of eq. (37)'s A^g matrix, one line per transcribed row (superscripts ^{g} removed):
#: nine lines for eight rows.
def transcribed_text() -> str:
    """Appendix I from eq. (35) on, as transcribed (``derive/data/appendix_I.txt``; its header says whence)."""
    from importlib import resources

    text = resources.files("grainmech.derive").joinpath("data/appendix_I.txt").read_text(encoding="utf-8")
    return "\n".join(ln for ln in text.splitlines() if not ln.startswith("#"))


def transcribed_A_g_lines() -> tuple[str, ...]:
    """The rows of eq. (37)'s A^g matrix in the transcription, ``^{g}`` removed (nine lines for eight rows)."""
    import re

    m = re.search(r"\\frac\{1\}\{16\} l\^\{4\} N_\{p\}.*?\\begin\{matrix\}(.*?)\\end\{matrix\}", transcribed_text(), re.S)
    if m is None:
        raise ValueError("data/appendix_I.txt: eq. (37)'s A^g matrix not found")
    return tuple(x.strip().replace("^{g}", "") for x in m.group(1).split(r"\\") if x.strip())



#: How the nine transcribed lines map to the eight rows (1-based), with the reason.
A_G_ROW_READING = (
    "Transcribed lines 1-3 are rows 1-3 (8 entries each, clean).",
    "Line 4 repeats line 3 verbatim and is taken as a duplicate of the transcription: line 5 carries row 4's "
    "diagonal k_n + 5k_s in column 4, so line 5 is row 4.",
    "Row 4 (line 5) has 7 entries: columns 4-7 line up with the diagonal, columns 1-3 are "
    "scrambled ('+k_n', 'k_n - k_s', 'k_n - 2k_ns'), column 8 is absent.",
    "Row 5 (line 6): column 1 reads '+k_ns' (coefficient lost; probably '4k_ns' with the 4 "
    "read as '+', as printed symmetrically at row 1, column 5).",
    "Row 6 (line 7) has 9 entries: columns 1-6 are read left-aligned (the stray '+' before "
    "column 1's k_n - k_s is dropped); the last three entries cannot be assigned to columns 7-8.",
    "Row 7 (line 8) is clean.",
    "Row 8 (line 9) has 9 entries: columns 1-3 left-aligned, columns 5-8 right-aligned (ending "
    "in the diagonal 5k_n + k_s); the two entries between ('-k_s', '-2k_ns') are column 4, illegible.",
)


def printed_A_g_entries() -> list[list[object]]:
    """Eq. (37): the entries of [A^g] inside the printed prefactor, ``[8, 8]``, rows as printed."""
    kn, ks, kns = k_n, k_s, k_ns
    z = sp.Integer(0)
    r6_tail = Illegible(raw="-2k_{ns}^{g} & k_{n}^{g} + k_{s}^{g} & -2k_{ns}^{g}",
                        reading="three entries for two columns; probably k_n + k_s, -2k_ns as row 7")
    return [
        [5 * kn + ks, -2 * kns, -2 * kns, kn + ks, 4 * kns, kn - ks, kn - ks, z],
        [-2 * kns, kn + ks, kn + ks, -2 * kns, kn - ks, z, z, kn - ks],
        [-2 * kns, kn + ks, kn + ks, -2 * kns, kn - ks, z, z, kn - ks],
        [Illegible("+k_{n}^{g}", "probably k_n + k_s"),
         Illegible("k_{n}^{g} - k_{s}^{g}", "probably -2k_ns"),
         Illegible("k_{n}^{g} - 2k_{ns}^{g}", "probably -2k_ns"),
         kn + 5 * ks, z, kn - ks, kn - ks,
         Illegible("", "absent: the transcribed row has 7 entries")],
        [Illegible("+k_{ns}^{g}", "probably 4k_ns"),
         kn - ks, kn - ks, z, kn + 5 * ks, -2 * kns, -2 * kns, kn + ks],
        [kn - ks, z, z, kn - ks, -2 * kns, kn + ks, r6_tail, r6_tail],
        [kn - ks, z, z, kn - ks, -2 * kns, kn + ks, kn + ks, -2 * kns],
        [z, kn - ks, kn - ks, Illegible("-k_{s}^{g} & -2k_{ns}^{g}", "probably -4k_ns"),
         kn + ks, -2 * kns, -2 * kns, 5 * kn + ks],
    ]


def printed_A_g() -> list[list[object]]:
    """Eq. (37): [A^g] as printed, prefactor ``(1/16) l^4 N_p`` multiplied in, ``[8, 8]``."""
    return [[A_G_PRINTED_PREFACTOR * e if isinstance(e, sp.Expr) else e for e in row]
            for row in printed_A_g_entries()]


#: Eq. (37)'s A^u: the transcription has "and" after A^g followed by the closing remarks.
A_U_MISSING = Missing("eq. (37)'s [A^u] is absent from the transcription ('and' followed by nothing)")

# ---------------------------------------------------------------------------
# Tables 3-4 (the few printed numbers that test the k_ns signs of A^g)
# ---------------------------------------------------------------------------

#: Table 3's entries of the i = l = 2 block (and i = l = 1) that test the k_ns signs of eq. (37)
TABLE_3_SIGN_ENTRIES = ("A_111112", "A_112122", "A_111211", "A_122222", "A_211212", "A_212222", "A_221222")


def printed_value(table: int, component: str, assembly: int, column: str) -> float:
    """One number of the paper's Tables 2-4 as printed (``derive/data/paper_tables.csv``)."""
    from grainmech.derive import paper_tables

    return paper_tables.value(_tables(), table, component, str(assembly), column)


@lru_cache(maxsize=1)
def _tables():
    from grainmech.derive import paper_tables

    return tuple(paper_tables.load())


def table_4_K_g(N: int) -> tuple[float, float, float]:
    """Table 4, K^g of a tridisperse assembly (kN/mm): (k_n, k_s, k_ns)."""
    return tuple(printed_value(4, c, N, "inverted") for c in ("K_n^g", "K_s^g", "K_ns^g"))


def table_3_model(N: int) -> dict[str, float]:
    """Table 3, column "model results" (1e-5 kN): A computed by the authors from Table 4's constants."""
    return {c: printed_value(3, c, N, "model results") for c in ("A_111111",) + TABLE_3_SIGN_ENTRIES}


#: Section 4.2: radii 19, 22, 28 um in proportions 52, 26, 22 %.
RADII_UM = ((19.0, 0.52), (22.0, 0.26), (28.0, 0.22))
