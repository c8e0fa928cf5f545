"""The paper's computable claims (runtime/report/claims.py) on hand-made inputs, every field of every claim whole.

``check_claims`` reads the regular assemblies' tensors, the tridisperse members' tensors and inversions and Table 4's
rows; here all of them are made by hand from the printed Tables 1, 2 and 4 (``derive/data/paper_tables.csv``) with
offsets of a few binary fractions, so each largest difference, count, ratio and verdict is hand arithmetic on the
printed numbers (worked in the comments).  The other boundary modes' identification is a stand-in that refuses any
argument but an assembly of the paper, the given spring constants and a mode other than the paper's.  The claims'
``claim`` texts are the sentences of the paper as transcribed (its words, with ``...`` for what is left out); the
notes are the report's wording, their numbers those of Tables 1 and 4.  Each verdict's two sides are given inputs on
both sides of its bound (and at the bound where a double can sit there exactly), and the boundary modes are given
three orders of their misfits, one where each mode fits best.  Written for the mutants of ``tools/mutation.py``
``report_claims`` (tests/test_report_numbers_by_hand.py runs the same function on the real identification of
assemblies A, B and C).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from grainmech.derive import notation, paper_tables
from grainmech.runtime.report import claims
from grainmech.runtime.report.rows import Reproduction, make_row

K_N, K_S = 17.5, 8.75
#: eq. (35) on the hexagonal lattice of unit disks: l^2 N_p = 2 sqrt 3 (3 contacts of length 1 mm per sqrt(3)/2 mm^2)
L2NP_HEX = 2 * math.sqrt(3)
#: the A of B and C are compared as those of unit cells 1 mm high: d^2 = 1/12 and 1/27 mm^2
D2 = {"B": 1 / 12, "C": 1 / 27}
ZERO = "0 GPa (below 1e-12 of the tensor)"
#: the printed tables, read once: check_claims reads them some thirty times a call (a CSV parse each)
PRINTED = paper_tables.load()
#: assemblies A, B, C of the paper, built once (check_claims builds eight a call, most of its time)
_ASSEMBLIES: dict = {}


def _paper_assembly(name: str):
    from grainmech.runtime.assembly import builders

    if name not in _ASSEMBLIES:
        _ASSEMBLIES[name] = builders.paper_assembly(name)
    return _ASSEMBLIES[name]

CLAIM_ENERGY = ("W = C^M_ijkl eps_ij eps_kl + C^m_ijkl gamma_ij gamma_kl + A_ijklmn psi_ij,k psi_lm,n "
                "(no factor 1/2)")
CLAIM_36 = ("A is an 8 x 8 matrix with 36 independent components; eight combinations are the eight components of "
            "psi_ijk and the 26 remaining ones are composed of their combinations; 36 equations, 36 unknowns")
CLAIM_BC = ("Discrete simulations of these unit cells with periodic boundary conditions ... stiffness tensors ... given "
            "in Table 1 (Section 3.2: boundary grains and their immediate neighbours are displaced)")
NOTE_BC = ("Tables 2-3 (tridisperse) use the same mode with the default boundary rule; Table 4 inverts the tensors of "
           "the same runs.")


def _paper_A(v: float, d2: float) -> float:
    """``a`` (kN mm) with ``1e3 a d2`` as close to ``v`` as a double next to ``v / (1e3 d2)`` gets (equal where one
    is), as check_claims forms the printed unit (N, unit cell 1 mm high): so a tie between B and C stays a tie."""
    a = v / (1e3 * d2)
    for _ in range(8):
        if 1e3 * a * d2 == v:
            return a
        a = np.nextafter(a, math.inf if 1e3 * a * d2 < v else -math.inf)
    return v / (1e3 * d2)


def _table1(name: str, offsets: dict | None = None) -> SimpleNamespace:
    """C^M, C^m, A of Table 1 for assembly ``name`` as matrices (both triangles), plus ``offsets`` (printed unit)."""
    printed = {k: v.value for k, v in paper_tables.lookup(PRINTED, 1, name).items()}
    for k, d in (offsets or {}).items():
        printed[k] += d
    m = {"C_M": np.zeros((3, 3)), "C_m": np.zeros((4, 4)), "A": np.zeros((8, 8))}
    for comp, v in printed.items():
        kind, i, j = notation.parse_component(comp)
        m[kind][i, j] = m[kind][j, i] = v if kind != "A" else _paper_A(v, D2[name])
    return SimpleNamespace(C_M=m["C_M"], C_m=m["C_m"], A=m["A"],
                           diagnostics={"tensors": {"A": {"identifiable": {"n_independent": 21}}}})


#: the paper mode (the runs' own tensors): B off by 0.25 in C^M_12, 0.5 in C^m_22, 2 N in A_222222; C off by 0.5 in
#: C^M_11 and C^M_22, -0.25 in C^m_33, -1 N in A_111111; Table 1's tie A_212222 = A_221222 = 59.8 N of B and C
#: moved to 59.75 N in both, which a double of A gives back exactly at both d^2 (59.8 N is not one at 1/27), and
#: where a factor 1.001 for the 1e3 of the printed unit would break the tie (C above B)
TIE = {"A_212222": -0.05, "A_221222": -0.05}
PAPER_OFF = {"B": {"C^M_12": 0.25, "C^m_22": 0.5, "A_222222": 2.0, **TIE},
             "C": {"C^M_11": 0.5, "C^M_22": 0.5, "C^m_33": -0.25, "A_111111": -1.0, **TIE}}
#: the other modes (the stand-in for identify): largest misfits C^M 3.5, C^m 17.5, A 300 N (periodic) and C^M 0.25,
#: C^m 18, A 330 N (affine), the C^m and A largest in B
OTHER_OFF = {"periodic": {"B": {"C^M_11": 3.5, "C^m_22": 17.5, "A_222222": 300.0},
                          "C": {"C^m_11": 9.0, "A_111111": 60.0}},
             "affine": {"B": {"C^M_12": 0.25, "C^m_22": 18.0, "A_222222": 330.0}, "C": {"C^m_11": 10.0}}}


def _regular(paper_off=None) -> dict:
    # A: an exactly isotropic C^M (C_33 = (26.5 - 3.5) / 2 = 11.5) and C^m = A = 0
    A = SimpleNamespace(C_M=np.array([[26.5, 3.5, 0.0], [3.5, 26.5, 0.0], [0.0, 0.0, 11.5]]), C_m=np.zeros((4, 4)),
                        A=np.zeros((8, 8)))
    off = PAPER_OFF if paper_off is None else paper_off
    return {"A": A, "B": _table1("B", off.get("B")), "C": _table1("C", off.get("C"))}


def _stand_in_identify(other_off: dict, k_n_given: float, k_s_given: float, calls: list | None):
    """identify() of the other boundary modes: Table 1 plus ``other_off[bc][name]``; anything but an assembly B or
    C of the paper, the spring constants given to check_claims and a mode of ``other_off`` is refused."""

    def identify(assembly, *, k_n: float, k_s: float, bc: str):
        if (k_n, k_s) != (k_n_given, k_s_given) or bc not in other_off or assembly.name not in ("B", "C"):
            raise ValueError(f"unexpected identify({assembly.name!r}, k_n={k_n}, k_s={k_s}, bc={bc!r})")
        if calls is not None:
            calls.append((assembly.name, bc))
        return _table1(assembly.name, other_off[bc].get(assembly.name))

    return identify


#: Table 4 as "ours" (kN/mm) of the base case
OURS4 = {("K_n^M", "A"): 17.5, ("K_s^M", "A"): 8.75, ("K_n^M", "B"): 12.0, ("K_s^M", "B"): 6.0,
         ("K_n^M", "C"): 10.0, ("K_s^M", "C"): 5.0, ("K_n^m", "B"): 2.5, ("K_s^m", "B"): 1.25,
         ("K_ns^m", "B"): 0.1, ("K_n^g", "B"): 0.9, ("K_n^m", "C"): 4.0, ("K_s^m", "C"): 2.4,
         ("K_ns^m", "C"): -0.2, ("K_n^g", "C"): 1.2, ("K_n^M", "288"): 16.0, ("K_n^m", "288"): 4.0,
         ("K_n^M", "576"): 18.0, ("K_n^m", "576"): 3.0, ("K_n^M", "1152"): 14.0, ("K_n^m", "1152"): 3.5}


def _rep(ours4: dict) -> Reproduction:
    rep = Reproduction(meta={"seed": 2015})
    rep.rows = [make_row("4", c, a, "inverted", 1.0, v, "kN/mm") for (c, a), v in ours4.items()]
    return rep


def _member(dC_M, model_off, G=None, G_err=None, kns=None, knm=None):
    """(ident, hill, inversions, model) of a tridisperse size: the RVE's C^M has largest entry 100 GPa, C^m 100 GPa,
    A 1e-3 kN mm; ident and the model results are the RVE's with one [0, 0] entry moved by the given offsets."""
    hill = {"C_M": np.array([[100.0, 20.0, 0.0], [20.0, 100.0, 0.0], [0.0, 0.0, 40.0]]),
            "C_m": np.diag([100.0, 50.0, 25.0, 25.0]), "A": np.full((8, 8), 1e-3)}
    model = {k: v.copy() for k, v in hill.items()}
    for k, d in model_off.items():
        model[k][0, 0] += d
    ident = SimpleNamespace(C_M=hill["C_M"] + np.diag([dC_M, 0.0, 0.0]))
    inv = {"A": SimpleNamespace(constants={} if G is None else {"G": G},
                                stderr={} if G_err is None else {"G": G_err}),
           "C_m": SimpleNamespace(constants={k: v for k, v in (("K_ns^m", kns), ("K_n^m", knm)) if v is not None})}
    return ident, hill, inv, model


def _rve():
    # 288: ident 1 GPa off (of 100: within 10 %); the model's C^M 1 % off exactly (the bound, not within it), A 30 %
    # 576: ident 10 GPa off (10 % of 100 exactly: not within); model 0.5 % off in C^M and C^m
    # 1152: ident 5 GPa off; model's C^m 1 % off exactly (101 - 100 = 1, 1 / 100 = 0.01: not within)
    # the G error 1.249e-9 kN mm: 1.2e-06 N mm to two digits (1.3e-06 if its unit factor were 1001)
    return {288: _member(1.0, {"C_M": 1.0, "C_m": 0.0, "A": 3e-4}, G=2e-9, G_err=1.249e-9, kns=0.2, knm=4.0),
            # G = 1e-6 N mm exactly in the bound's product |G| 1e3 (the double just below 1e-9 kN mm)
            576: _member(10.0, {"C_M": 0.5, "C_m": 0.5, "A": 0.0}, G=9.999999999999999e-10, G_err=5e-10,
                         kns=-1.0, knm=4.0),
            # no G in the inversion (a NaN G and error); K_ns^m / K_n^m = 0.4 / 4 = 0.1 exactly: not within 0.1
            1152: _member(5.0, {"C_M": 0.5, "C_m": 1.0, "A": 0.0}, kns=0.4, knm=4.0)}


def _claims(monkeypatch, regular=None, rve=None, ours4=None, other_off=None, k_n=K_N, k_s=K_S, calls=None):
    # check_claims imports identify when it runs: the module's attribute is what it reads
    monkeypatch.setattr(paper_tables, "load", lambda: PRINTED)
    monkeypatch.setattr("grainmech.runtime.assembly.paper_assembly", _paper_assembly)
    monkeypatch.setattr("grainmech.runtime.mechanics.identify.identify", _stand_in_identify(OTHER_OFF if other_off is None else other_off,
                                                                  k_n, k_s, calls))
    return claims.check_claims(_rep(OURS4 if ours4 is None else ours4), _regular() if regular is None else regular,
                               _rve() if rve is None else rve, dict(D2), k_n, k_s)


def _frob(entries: dict, diag: set) -> float:
    # the Frobenius norm of a symmetric matrix from its upper-triangle entries: an off-diagonal one counts twice
    return math.sqrt(sum(v * v * (1 if k in diag else 2) for k, v in entries.items()))


def test_every_claim_whole_on_hand_made_runs(monkeypatch):
    calls = []
    out = _claims(monkeypatch, calls=calls)
    # each other mode identifies B and C once, after the paper mode read the runs (regular)
    reg = _regular()
    for k in ("212222", "221222"):
        _, i, j = notation.parse_component("A_" + k)
        assert 1e3 * reg["B"].A[i, j] * D2["B"] == 1e3 * reg["C"].A[i, j] * D2["C"] == 59.75
        assert 1.001e3 * reg["C"].A[i, j] * D2["C"] > 1.001e3 * reg["B"].A[i, j] * D2["B"]
    assert calls == [("B", "periodic"), ("C", "periodic"), ("B", "affine"), ("C", "affine")]

    # eq. (35): C_11 = 2 sqrt 3 (3 K_n + K_s) / 8 = 26.52 GPa, W / V = 1/2 C_11 eps^2
    c11 = L2NP_HEX * (3 * K_N + K_S) / 8
    w = 0.5 * c11 * 1e-6
    # Table 1, B -> C, ours: C^m 11 (1.6 -> 7.6), 22 (7.1 -> 8.8), 33 (4.7 -> 6.05), 44 (2.2 -> 7.6) rise, 13 and 24
    # tie (4 of 6); A in magnitude: 111111 (8.2 -> 59.4), 211211 and the five that B prints as 0 (7 of 18; 212222
    # and 221222 tie at 59.75)
    cmB = {"11": 1.6, "22": 7.1, "33": 4.7, "44": 2.2, "13": 2.7, "24": 3.8}
    cmC = {"11": 7.6, "22": 8.8, "33": 6.05, "44": 7.6, "12": -0.3, "13": 2.7, "24": 3.8, "34": -0.3}
    diag4 = {"11", "22", "33", "44"}
    aB = {"111111": 8.2, "112112": 24.7, "122122": 74, "211211": 11.5, "212212": 34.5, "222222": 105.6,
          "111112": 14.2, "111122": 24.7, "112122": 42.7, "211212": 19.9, "211222": 34.5, "212222": 59.75,
          "221222": 59.75}
    aC = {"111111": 59.4, "112112": 14.6, "122122": 43.9, "211211": 56.5, "212212": 20.5, "222222": 61.4,
          "111112": 4.2, "111122": 7.3, "111211": 1.7, "111212": -1.5, "112211": -1.5, "111222": -2.5,
          "122211": -2.5, "112122": 25.3, "211212": 5.9, "211222": 10.2, "212222": 59.75, "221222": 59.75}
    diag8 = {"111111", "112112", "122122", "211211", "212212", "222222"}
    norms = (f"{_frob(cmB, diag4):.2f} -> {_frob(cmC, diag4):.2f} GPa, that of A {_frob(aB, diag8):.1f} -> "
             f"{_frob(aC, diag8):.1f} N")
    phi = (math.pi / 2 / math.sqrt(3), 7 * math.pi / 4 / (4 * math.sqrt(3)), 10 * math.pi / 4 / (6 * math.sqrt(3)))

    def sized(n, du, ou, v_small, rel, v_agree, g, v_g, kns_p, kns_o, v_kns):
        return [
            {"where": f"Section 4.2, N = {n}",
             "claim": "the \"unit cell\" results and the estimated RVEs have small differences",
             "check": "largest |unit cell - RVE| of C^M (GPa)", "paper": f"{du} GPa (Table 2)", "ours": ou,
             "verdict": v_small},
            {"where": f"Section 4.2, N = {n}",
             "claim": "The stiffness tensors for the macroscale displacement gradients and the fluctuations in "
                      "displacement gradient show a very good agreement [model results against RVE] ... A reasonable "
                      "agreement is also found for the second gradient coefficients",
             "check": "largest |model - RVE| / largest |RVE| per tensor",
             "paper": "C^M, C^m: equal to the printed digit (apart from the copied C^m_12), largest other C^m "
                      "difference 0.0 GPa",
             "ours": rel, "verdict": v_agree},
            {"where": f"Section 4.2, N = {n}",
             "claim": "the microscale moment stiffness coefficients, G, are negligible (of the order 10^-16 N.mm)",
             "check": "inverted G of the RVE's A (the grains have G = 0)", "paper": "not printed in Table 4",
             "ours": g, "verdict": v_g,
             "note": "A least-squares G absorbs part of the misfit of the isotropic model: not 1e-16 here."},
            {"where": f"Section 4.2, N = {n}",
             "claim": "the need for nonzero coupling terms, K_ns ... of smaller order than K_n and K_s",
             "check": "K_ns^m / K_n^m of the RVE's inversion", "paper": kns_p, "ours": kns_o, "verdict": v_kns}]

    expected = [
        {"where": "Section 3.2, eqs. (24)-(27)", "claim": CLAIM_ENERGY,
         "check": "energy density of assembly A under eps_11 = 1e-3, summed over its contacts (1/2 k delta^2 per "
                  f"contact): W = {w:.4e} GPa; read with eq. (25) as printed, C^M_11 = W / eps_11^2 = 13.26 GPa, "
                  "read with W = 1/2 C eps eps, C^M_11 = 26.52 GPa",
         "paper": "Table 1 prints C^M_11 = 26.5 GPa", "ours": "26.52 GPa (conventions: W = 1/2 e.C.e)",
         "verdict": "does not hold",
         "note": "The tables were computed with W = 1/2 C eps eps; the printed energy expressions drop the 1/2."},
        {"where": "Section 3.2", "claim": CLAIM_36,
         "check": "a symmetric 8 x 8 matrix has 8 x 9 / 2 = 36 entries: 8 single load cases and 28 pairs (8 + 26 = "
                  "34); and with G = 0 the energy sees only psi_ij,k symmetric in (j, k)",
         "paper": "36 = 8 + 26 as printed (the sum is 34)",
         "ours": "36 = 8 + 28; with G = 0 only 21 combinations are independent (identify's diagnostics)",
         "verdict": "partly",
         "note": "The count 36 is right; the 26 should be 28, and with G = 0 the experiments determine only 21 of "
                 "the 36."},
        {"where": "Section 4.1 (and Section 3.2)", "claim": CLAIM_BC,
         "check": "Table 1 of B and C recomputed in each boundary mode of the runtime: "
                  "bc=paper: largest |ours - printed| C^M 0.50 GPa, C^m 0.50 GPa, A 2.0 N; "
                  "bc=periodic: largest |ours - printed| C^M 3.50 GPa, C^m 17.50 GPa, A 300.0 N; "
                  "bc=affine: largest |ours - printed| C^M 0.25 GPa, C^m 18.00 GPa, A 330.0 N",
         "paper": "Table 1 (C^M, C^m, A of B and C)",
         "ours": "only bc=paper reproduces C^m (the boundary set of Figure 3, kept fixed, with the neighbours moved "
                 "as in Section 3.2); fully periodic cells miss C^m by up to 17.5 GPa, affine ones by 18.0 GPa",
         "verdict": "partly", "note": NOTE_BC},
        {"where": "Section 4.1",
         "claim": "For assembly A ... stiffness tensors corresponding to displacement fluctuations and second "
                  "gradient terms are zero",
         "check": "largest |C^m| and |A| of assembly A", "paper": "Table 1 prints 0 for every C^m of A and no A",
         "ours": "max |C^m| = 0.0e+00 GPa, max |A| = 0.0e+00 kN", "verdict": "holds"},
        # Table 1: A 11.4 against (26.5 - 3.8) / 2 = 11.35, B 8.5 against 8.55, C 7.6 = (17.7 - 2.5) / 2; ours: A
        # exact, B 8.5 against (19.9 - 3.05) / 2 = 8.425, C |17.7 + 0.5 - 2.5| / 2 - 7.6 = 0.25
        {"where": "Section 4.1",
         "claim": "Assembly A ... a stiffness tensor with only two independent constants, as is the case for "
                  "isotropic materials. Defected assemblies (B and C) are also isotropic",
         "check": "C^M_11 = C^M_22, C^M_33 = (C^M_11 - C^M_12)/2, C^M_13 = C^M_23 = 0",
         "paper": "largest deviation in Table 1: A 0.05 GPa, B 0.05 GPa, C 0.00 GPa (one printed decimal)",
         "ours": f"largest deviation: A {ZERO}, B 0.075 GPa, C 0.25 GPa",
         "verdict": "holds in the paper's numbers only",
         "note": "C^M only: C^m of B and C is not isotropic (Table 1: C^m_11 = 1.6, C^m_22 = 6.6 GPa for B)."},
        # 2, 7 and 10 disks of radius 1/2 in cells of 1 x sqrt 3, 2 x 2 sqrt 3 and 2 x 3 sqrt 3
        {"where": "Section 4.1", "claim": "Assembly A is the densest of the three, B is intermediate, and C is the "
                                          "loosest",
         "check": "packing fraction (disk area / cell area)", "paper": "not printed",
         "ours": "A {:.4f}, B {:.4f}, C {:.4f}".format(*phi), "verdict": "holds"},
        {"where": "Section 4.1",
         "claim": "the stiffness components associated with fluctuation and second gradient increase as more "
                  "defects are introduced into the assembly",
         "check": "C of B against C, the nonzero printed entries (6 of C^m, 18 of A; A of unit cells 1 mm high)",
         "paper": "Table 1: 4 of 6 C^m and 7 of 18 A entries increase",
         "ours": f"4 of 6 C^m and 7 of 18 A entries increase; the norm of C^m goes {norms}", "verdict": "partly",
         "note": "True of C^m, not of every A entry (e.g. A_222222: 103.6 -> 61.4 N as printed)."},
        # Table 2, |unit cell - RVE| of C^M: 288: 0.3 (C^M_13); 576: 0.2 (C^M_13); 1152: 0.2 (C^M_11); every model
        # result equals the RVE's printed C^m but C^m_12; Table 4's K_ns^m / K_n^m: -0.0049 / 3.6, -0.026 / 2.3,
        # 0.011 / 1.7
        *sized(288, "0.3", "1.00 GPa", "holds", "C^M 1.0e-02, C^m 0.0e+00, A 0.30", "holds in the paper's numbers only",
               "G = 2e-06 N mm (+- 1.2e-06)", "does not hold", "-0.001", "0.050", "holds"),
        *sized(576, "0.2", "10.00 GPa", "holds in the paper's numbers only", "C^M 5.0e-03, C^m 5.0e-03, A 0.00",
               "holds", "G = 1e-06 N mm (+- 5e-07)", "does not hold", "-0.011", "-0.250",
               "holds in the paper's numbers only"),
        *sized(1152, "0.2", "5.00 GPa", "holds", "C^M 5.0e-03, C^m 1.0e-02, A 0.00", "holds in the paper's numbers only",
               "G = nan N mm (+- nan)", "does not hold", "0.006", "0.100", "holds in the paper's numbers only"),
        # Table 4: 1 - 15.2 / 17.5 = 1 - 7.6 / 8.75 = 13.1 %
        {"where": "Section 4.3",
         "claim": "K_n^M and K_s^M ... for assembly A are 13% smaller than those used in discrete simulations",
         "check": "1 - K^M / 17.5 (and / 8.75)", "paper": "13.1%, 13.1%", "ours": "0.0%, 0.0%",
         "verdict": "holds in the paper's numbers only",
         "note": "Eq. (35) with the measured fabric of a perfect lattice returns the assigned constants exactly; the "
                 "13 % is the fabric the paper used (see the findings on Table 4)."},
        {"where": "Section 4.3",
         "claim": "As the regular assembly becomes more defective (B and C), the constants K_n^M and K_s^M become "
                  "smaller",
         "check": "K_n^M of A, B, C", "paper": "A 15.2, B 10.9, C 8.4", "ours": "A 17.50, B 12.00, C 10.00",
         "verdict": "holds"},
        # K_s^M / K_n^M: 7.6 / 15.2, 5.4 / 10.9 = 0.4954, 4.2 / 8.4
        {"where": "Section 4.3",
         "claim": "the ratio K_s^M/K_n^M remains 2, which is the same as that specified in discrete simulations",
         "check": "K_s^M / K_n^M (the simulations: K_s / K_n = 8.75 / 17.5 = 0.5)",
         "paper": "A 0.500, B 0.495, C 0.500", "ours": "A 0.500, B 0.500, C 0.500", "verdict": "partly",
         "note": "The ratio is preserved (0.5 in both), but it is K_n^M / K_s^M that is 2: the text inverts it."},
        {"where": "Section 4.3",
         "claim": "the microscale stiffness constants corresponding to the fluctuation and second gradient stiffness "
                  "tensors appear and increase as more defects are introduced",
         "check": "K_n^m and K_n^g of B and C", "paper": "K_n^m 2 -> 3.3, K_n^g 0.3 -> 0.4",
         "ours": "K_n^m 2.50 -> 4.00, K_n^g 0.90 -> 1.20", "verdict": "holds"},
        # K_s^m / K_n^m: 1.7 / 2, 3 / 3.3; ours 1.25 / 2.5, 2.4 / 4
        {"where": "Section 4.3",
         "claim": "The ratio K_s^m/K_n^m no longer remains the same as that specified in discrete simulations ... "
                  "a coupling of the normal and shear behavior is also revealed",
         "check": "K_s^m / K_n^m against 0.5, and K_ns^m", "paper": "B 0.85, K_ns^m 0.26, C 0.91, K_ns^m 0.23",
         "ours": "B 0.50, K_ns^m 0.100, C 0.60, K_ns^m -0.200", "verdict": "holds in the paper's numbers only"},
        # K_n^m printed 3.6, 2.3, 1.7 falls; ours 4, 3, 3.5 does not
        {"where": "Section 4.3",
         "claim": "Similar observations can be made from the comparison of microscale stiffness constants of the "
                  "three irregular assemblies in which smaller particle numbers imply greater microstructural "
                  "heterogeneity",
         "check": "K_n^m against N = 288, 576, 1152", "paper": "3.6, 2.3, 1.7", "ours": "4.00, 3.00, 3.50",
         "verdict": "holds in the paper's numbers only"},
        # K_n^m / K_n^M: 2 / 10.9, 3.3 / 8.4, 3.6 / 16.8, 2.3 / 17.1, 1.7 / 16.8; ours 2.5 / 12, 4 / 10, 4 / 16,
        # 3 / 18, 3.5 / 14
        {"where": "Section 5",
         "claim": "the stiffness coefficients corresponding to the average displacement gradient terms have the "
                  "largest values but the coefficients corresponding to displacement gradient fluctuations are also "
                  "significant and of a similar order",
         "check": "K_n^m / K_n^M", "paper": "B 0.18, C 0.39, 288 0.21, 576 0.13, 1152 0.10",
         "ours": "B 0.21, C 0.40, 288 0.25, 576 0.17, 1152 0.25", "verdict": "holds"},
    ]
    assert len(out) == len(expected)
    for got, want in zip(out, expected):
        assert got == want


@pytest.mark.parametrize("factor, read, with_half, sec43", [
    # springs twice as stiff: W / eps_11^2 = 1/2 C_11 = 2 sqrt 3 (3 35 + 17.5) / 16 = 26.52 GPa, the printed 26.5,
    # against 53.04 with the 1/2; Section 4.3 against the springs given: 1 - 15.2 / 35 = 1 - 7.6 / 17.5 = 56.6 %,
    # ours 1 - 17.5 / 35 = 50 %
    (2.0, "26.52", "53.04", ("56.6%, 56.6%", "50.0%, 50.0%")),
    # 1.5 times: 19.89 GPa, 6.61 from 26.5, against 39.78 with the 1/2, 13.28 from it (and 26.5 itself is nearer
    # 39.78 than 26.5 is); 1 - 15.2 / 26.25 = 42.1 %, 1 - 17.5 / 26.25 = 33.3 %
    (1.5, "19.89", "39.78", ("42.1%, 42.1%", "33.3%, 33.3%")),
])
def test_the_energy_claim_holds_read_without_the_half(monkeypatch, factor, read, with_half, sec43):
    k_n, k_s = factor * K_N, factor * K_S
    out = _claims(monkeypatch, k_n=k_n, k_s=k_s)
    e = out[0]
    c11 = L2NP_HEX * (3 * k_n + k_s) / 8
    assert e["check"].endswith(f"W = {0.5 * c11 * 1e-6:.4e} GPa; read with eq. (25) as printed, C^M_11 = W / "
                               f"eps_11^2 = {read} GPa, read with W = 1/2 C eps eps, C^M_11 = {with_half} GPa")
    assert (e["ours"], e["verdict"]) == (f"{with_half} GPa (conventions: W = 1/2 e.C.e)", "holds")
    assert (out[-7]["paper"], out[-7]["ours"], out[-7]["verdict"]) == (*sec43, "does not hold")


def test_the_affine_energy_density_does_not_depend_on_the_disks_size():
    # disks of diameter 2: contacts twice as long, a quarter of them per area, l^2 N_p = 2 sqrt 3 as for diameter 1
    from grainmech.runtime.assembly import builders

    w = claims.affine_energy_density(builders.paper_assembly("A", diameter=2.0), np.array([[1e-3, 0.0], [0.0, 0.0]]),
                                     K_N, K_S)
    # a sum of a few contacts' energies: a few ulp; 1e-12 leaves a margin of 1e3
    assert w == pytest.approx(0.5 * L2NP_HEX * (3 * K_N + K_S) / 8 * 1e-6, rel=1e-12)


@pytest.mark.parametrize("paper, periodic, affine, best, verdict", [
    # sums C^M + C^m: 2.25, 2.5, 2 (affine); C^m alone or C^m - C^M would pick periodic, C^M alone paper
    ((0.25, 2.0), (2.0, 0.5), (1.0, 1.0), "affine", "does not hold"),
    # sums 2.5, 1.75, 2.25 (periodic); C^M alone would pick affine, C^m - C^M or the largest sum paper
    ((1.0, 1.5), (0.5, 1.25), (0.25, 2.0), "periodic", "holds"),
])
def test_the_mode_that_fits_best_is_the_smallest_sum_of_the_c_misfits(monkeypatch, paper, periodic, affine, best,
                                                                       verdict):
    def off(dCM, dCm):
        # the misfit in B; C fits exactly
        return {"B": {"C^M_11": dCM, "C^m_44": dCm}, "C": {}}

    others = {"periodic": off(*periodic), "affine": off(*affine)}
    out = _claims(monkeypatch, regular=_regular(off(*paper)), other_off=others)
    bc = out[2]
    rows = "; ".join(f"bc={m}: largest |ours - printed| C^M {cm:.2f} GPa, C^m {cmm:.2f} GPa, A 0.0 N"
                     for m, (cm, cmm) in zip(("paper", "periodic", "affine"), (paper, periodic, affine)))
    assert bc["check"] == "Table 1 of B and C recomputed in each boundary mode of the runtime: " + rows
    assert bc["ours"] == (f"only bc={best} reproduces C^m (the boundary set of Figure 3, kept fixed, with the "
                          "neighbours moved as in Section 3.2); fully periodic cells miss C^m by up to "
                          f"{periodic[1]:.1f} GPa, affine ones by {affine[1]:.1f} GPa")
    assert bc["verdict"] == verdict


def test_a_mode_s_largest_misfit_is_the_largest_of_b_and_c_from_zero(monkeypatch):
    # the largest misfits sit in C, below 1 (a largest started from 1 would show); A 0.5 N in C of the paper mode
    off = {"B": {}, "C": {"C^M_33": -0.75, "C^m_13": 0.25, "A_212222": 0.5}}
    others = {"periodic": off, "affine": {"B": {"C^m_11": -0.5}, "C": {}}}
    bc = _claims(monkeypatch, regular=_regular(off), other_off=others)[2]
    assert bc["check"].split(": ", 1)[1] == (
        "bc=paper: largest |ours - printed| C^M 0.75 GPa, C^m 0.25 GPa, A 0.5 N; "
        "bc=periodic: largest |ours - printed| C^M 0.75 GPa, C^m 0.25 GPa, A 0.5 N; "
        "bc=affine: largest |ours - printed| C^M 0.00 GPa, C^m 0.50 GPa, A 0.0 N")
    # paper and periodic tie at 1.0 and the first in the modes' order is taken; affine 0.5 is the least
    assert bc["ours"].startswith("only bc=affine reproduces C^m") and bc["verdict"] == "does not hold"


@pytest.mark.parametrize("entry, value, ours, verdict", [
    (None, None, ZERO, "holds"),                                            # every assembly isotropic
    ((0, 0), 26.75, "0.25 GPa", "holds in the paper's numbers only"),       # C_11 - C_22
    ((1, 1), 26.0, "0.5 GPa", "holds in the paper's numbers only"),         # C_22 - C_11
    ((2, 2), 12.25, "0.75 GPa", "holds in the paper's numbers only"),       # C_33 - (C_11 - C_12) / 2
    ((0, 1), 4.5, "0.5 GPa", "holds in the paper's numbers only"),          # 11.5 - (26.5 - 4.5) / 2
    ((0, 2), 1.5, "1.5 GPa", "holds in the paper's numbers only"),          # C_13
    ((1, 2), 0.75, "0.75 GPa", "holds in the paper's numbers only"),        # C_23
    ((2, 0), 0.75, ZERO, "holds"),                                          # the lower triangle is not read
    ((0, 2), 2.5e-11, ZERO, "holds"),                                       # 1e-12 of 26.5 = 2.65e-11: round-off
    ((0, 2), 1e-10, "1e-10 GPa", "holds"),                                  # above round-off, below 1e-9
    ((0, 2), 1e-9, "1e-09 GPa", "holds in the paper's numbers only"),       # at 1e-9: not below it
])
def test_the_isotropy_of_c_m_by_each_deviation(monkeypatch, entry, value, ours, verdict):
    # B and C isotropic exactly in binary (C_33 = (C_11 - C_12) / 2: (20 - 3) / 2, (17.5 - 2.5) / 2); A's C^M
    # (26.5, 3.5, 11.5) with one entry changed
    regular = _regular()
    regular["B"].C_M = np.array([[20.0, 3.0, 0.0], [3.0, 20.0, 0.0], [0.0, 0.0, 8.5]])
    regular["C"].C_M = np.array([[17.5, 2.5, 0.0], [2.5, 17.5, 0.0], [0.0, 0.0, 7.5]])
    if entry is not None:
        regular["A"].C_M[entry] = value
    iso = _claims(monkeypatch, regular=regular)[4]
    assert iso["ours"] == f"largest deviation: A {ours}, B {ZERO}, C {ZERO}"
    assert iso["verdict"] == verdict


@pytest.mark.parametrize("cm, a, verdict", [
    (2e-9, 0.0, "does not hold"), (0.0, 2e-9, "does not hold"), (1e-9, 0.0, "does not hold"),
    (0.0, 1e-9, "does not hold"), (-5e-10, 5e-10, "holds")])
def test_assembly_a_has_no_fluctuation_or_second_gradient_stiffness_below_1e_9(monkeypatch, cm, a, verdict):
    regular = _regular()
    regular["A"].C_m[3, 2] = cm
    regular["A"].A[7, 1] = a
    c = _claims(monkeypatch, regular=regular)[3]
    assert c["ours"] == f"max |C^m| = {abs(cm):.1e} GPa, max |A| = {abs(a):.1e} kN" and c["verdict"] == verdict


@pytest.mark.parametrize("ours4, index, verdict", [
    ({("K_n^M", "A"): 15.2}, -7, "holds"),                                 # 1 - 15.2 / 17.5 = 13.1 %
    ({("K_n^M", "A"): 12.0}, -7, "holds in the paper's numbers only"),     # 31.4 %
    # K^M falling by 1.5e-9 and 1e-9 more than the 1e-9 and 2e-9 it must fall by
    ({("K_n^M", "B"): 10.0 + 1.5e-9}, -6, "holds"),
    ({("K_n^M", "B"): 10.0 + 1e-9}, -6, "holds in the paper's numbers only"),   # B + 1e-9 == C + 2e-9 exactly
    ({("K_n^M", "B"): 10.0 + 0.5e-9}, -6, "holds in the paper's numbers only"),
    ({("K_n^M", "A"): 12.0 + 1e-9}, -6, "holds in the paper's numbers only"),   # A == B + 1e-9 exactly
    ({("K_n^M", "A"): 12.0}, -6, "holds in the paper's numbers only"),
    ({("K_n^M", "A"): 12.0 - 1e-9}, -6, "holds in the paper's numbers only"),
    # ours on either side of the printed 15.2, 10.9, 8.4 (the paper's side reads the printed ones only)
    ({("K_n^M", "A"): 10.0}, -6, "holds in the paper's numbers only"),
    ({("K_n^M", "B"): 16.0}, -6, "holds"),
    ({("K_n^M", "C"): 11.0}, -6, "holds"),
    ({("K_n^m", "C"): 1.5}, -4, "holds in the paper's numbers only"),      # below the printed 2 of B
    ({("K_n^m", "B"): 3.5}, -4, "holds"),                                  # above the printed 3.3 of C
    ({("K_n^g", "C"): 0.8}, -4, "holds in the paper's numbers only"),      # K_n^g falls
    ({("K_n^m", "C"): 2.5}, -4, "holds in the paper's numbers only"),      # K_n^m stays
    ({("K_n^g", "C"): 0.9}, -4, "holds in the paper's numbers only"),      # K_n^g stays
    ({("K_s^m", "B"): 1.0}, -3, "holds"),                                  # B 0.4 and C 0.6: both 0.1 from 0.5
    ({("K_s^m", "B"): 1.5}, -3, "holds"),                                  # B 0.6
    ({("K_s^m", "C"): 2.0}, -3, "holds in the paper's numbers only"),      # C 0.5
    ({("K_n^m", "1152"): 2.5}, -2, "holds"),                               # 4, 3, 2.5
    ({("K_n^m", "576"): 4.0, ("K_n^m", "1152"): 2.5}, -2, "holds in the paper's numbers only"),   # 4 = 4
    ({("K_n^m", "1152"): 3.0}, -2, "holds in the paper's numbers only"),   # 3 = 3
    ({("K_n^m", "576"): 18.0}, -1, "holds in the paper's numbers only"),   # 18 / 18 = 1: not below 1
    ({("K_n^m", "576"): 20.0}, -1, "holds in the paper's numbers only"),
    ({("K_n^M", "1152"): 16.0, ("K_n^m", "1152"): 1.6}, -1, "holds in the paper's numbers only"),  # 0.1 exactly
    ({("K_n^M", "1152"): 16.0, ("K_n^m", "1152"): 1.5}, -1, "holds in the paper's numbers only"),
    ({("K_n^m", "B"): 1.0}, -1, "holds in the paper's numbers only"),     # B 1 / 12 = 0.083
])
def test_section_4_3_and_5_verdicts_on_both_sides_of_their_bounds(monkeypatch, ours4, index, verdict):
    out = _claims(monkeypatch, ours4={**OURS4, **ours4})
    assert out[index]["verdict"] == verdict


def test_the_k_n_m_order_needs_two_sizes_and_reads_consecutive_ones(monkeypatch):
    rve = _rve()
    # one size: no claim on the order of sizes; the sizes' order is that of N, not of the members given
    out = _claims(monkeypatch, rve={576: rve[576]})
    assert [c["where"] for c in out][-3:] == ["Section 4.3", "Section 4.3", "Section 5"]
    assert not any(c["claim"].startswith("Similar observations") for c in out)
    assert out[-1]["paper"] == "B 0.18, C 0.39, 576 0.13" and out[-1]["ours"] == "B 0.21, C 0.40, 576 0.17"
    out = _claims(monkeypatch, rve={1152: rve[1152], 288: rve[288]})
    assert [c["where"] for c in out][7:15] == ["Section 4.2, N = 1152"] * 4 + ["Section 4.2, N = 288"] * 4
    order = out[-2]
    assert (order["check"], order["paper"], order["ours"]) == ("K_n^m against N = 288, 1152", "3.6, 1.7", "4.00, 3.50")
    assert order["verdict"] == "holds"


def test_missing_inverted_constants_read_as_nan(monkeypatch):
    rve = _rve()
    rve[288] = _member(1.0, {}, G=None, G_err=None, kns=None, knm=4.0)
    # 9.996e-10 kN mm: |G| 1e3 = 9.996e-7 N mm, below 1e-6 (but not with a factor 1001)
    rve[576] = _member(1.0, {}, G=9.996e-10, G_err=None, kns=0.2, knm=None)
    out = _claims(monkeypatch, rve=rve)
    g288, k288, g576, k576 = out[9], out[10], out[13], out[14]
    assert (g288["ours"], g288["verdict"]) == ("G = nan N mm (+- nan)", "does not hold")
    assert (k288["ours"], k288["verdict"]) == ("nan", "holds in the paper's numbers only")
    assert (g576["ours"], g576["verdict"]) == ("G = 1e-06 N mm (+- nan)", "holds")
    assert (k576["ours"], k576["verdict"]) == ("nan", "holds in the paper's numbers only")
