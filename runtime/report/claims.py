"""The paper's statements that can be computed, checked one by one (Sections 3.2, 4.1-4.3, 5).

Not only the tables: the text states ratios and relations between constants, which boundary
conditions produced which table, energy expressions, and comparisons between assemblies.  Each
claim here is ``{"where", "claim", "check", "paper", "ours", "verdict"}``: the place and words of
the paper's text as transcribed, what was computed, what the paper's own numbers say, what ours
say, and ``verdict`` one of ``holds``, ``does not hold``, ``holds in the paper's numbers only``,
``holds in ours only``, ``partly``.
"""

from __future__ import annotations

import numpy as np

from grainmech.derive import paper_tables

HOLDS, FAILS, PAPER_ONLY, OURS_ONLY, PARTLY = ("holds", "does not hold", "holds in the paper's numbers only",
                                              "holds in ours only", "partly")


def claim_verdict(paper_ok: bool | None, ours_ok: bool) -> str:
    """A claim's verdict from whether the paper's numbers (None: they state none) and ours satisfy it."""
    if paper_ok is None:
        return HOLDS if ours_ok else FAILS
    return {(True, True): HOLDS, (False, False): FAILS, (True, False): PAPER_ONLY, (False, True): OURS_ONLY}[
        (bool(paper_ok), bool(ours_ok))]


#: a deviation below this fraction of its tensor's largest entry is round-off: printed as 0, with the threshold
ROUND_OFF = 1e-12


def rounded(v: float, scale: float, unit: str) -> str:
    """``v`` in ``unit``, or "0" (and the threshold) when it is round-off of a tensor of size ``scale``."""
    return f"0 {unit} (below {ROUND_OFF:g} of the tensor)" if abs(v) <= ROUND_OFF * scale else f"{v:.2g} {unit}"


def _claim(where, claim, check, paper, ours, verdict) -> dict:
    return {"where": where, "claim": claim, "check": check, "paper": paper, "ours": ours, "verdict": verdict}


def _printed(table: int, assembly: str, column: str | None = None) -> dict:
    return {k: v.value for k, v in paper_tables.lookup(paper_tables.load(), table, assembly, column).items()}


def affine_energy_density(assembly, eps: np.ndarray, k_n: float, k_s: float) -> float:
    """W / V of a uniform strain ``eps`` [2, 2] by a direct sum over contacts (eq. 19 with delta = eps l):
    ``(1/V) sum_c 1/2 (k_n (n.delta)^2 + k_s (s.delta)^2)``, kN/mm^2 = GPa."""
    from grainmech.runtime.mechanics.contacts import find_contacts

    c = find_contacts(assembly.centres, assembly.radii, assembly.cell)
    l = c.l
    n = l / np.linalg.norm(l, axis=1)[:, None]
    s = np.stack([-n[:, 1], n[:, 0]], 1)
    d = l @ eps.T
    w = 0.5 * (k_n * np.einsum("ci,ci->c", n, d) ** 2 + k_s * np.einsum("ci,ci->c", s, d) ** 2)
    V = abs(float(np.linalg.det(assembly.cell)))  # area x thickness 1 mm
    return float(w.sum() / V)


def _packing_fraction(assembly) -> float:
    return float(np.pi * np.sum(assembly.radii ** 2) / abs(np.linalg.det(assembly.cell)))


def check_claims(rep, regular: dict, rve: dict, d2: dict, K_N: float, K_S: float) -> list[dict]:
    """Every computable claim of the text, with verdicts (see the module docstring)."""
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.mechanics.identify import identify

    out = []
    t4 = {(r.component, r.assembly): r for r in rep.table("4")}
    p4 = {name: _printed(4, name) for name in ("A", "B", "C", *map(str, rve))}

    # ---- Section 3.2: the energy expressions (24)-(27) as printed -----------------------------------
    A = paper_assembly("A")
    eps = np.array([[1e-3, 0.0], [0.0, 0.0]])
    w = affine_energy_density(A, eps, K_N, K_S)
    c11 = _printed(1, "A")["C^M_11"]
    out.append(_claim(
        "Section 3.2, eqs. (24)-(27)",
        "W = C^M_ijkl eps_ij eps_kl + C^m_ijkl gamma_ij gamma_kl + A_ijklmn psi_ij,k psi_lm,n (no factor 1/2)",
        f"energy density of assembly A under eps_11 = 1e-3, summed over its contacts (1/2 k delta^2 per contact): "
        f"W = {w:.4e} GPa; read with eq. (25) as printed, C^M_11 = W / eps_11^2 = {w / 1e-6:.2f} GPa, read with "
        f"W = 1/2 C eps eps, C^M_11 = {2 * w / 1e-6:.2f} GPa",
        f"Table 1 prints C^M_11 = {c11:g} GPa",
        f"{2 * w / 1e-6:.2f} GPa (conventions: W = 1/2 e.C.e)",
        "does not hold" if abs(w / 1e-6 - c11) > abs(2 * w / 1e-6 - c11) else HOLDS)
        | {"note": "The tables were computed with W = 1/2 C eps eps; the printed energy expressions drop the 1/2."})

    # ---- Section 3.2: number of independent components of A -----------------------------------------
    ident_B = regular["B"]
    n_ind = ident_B.diagnostics["tensors"]["A"]["identifiable"]["n_independent"]
    out.append(_claim(
        "Section 3.2",
        "A is an 8 x 8 matrix with 36 independent components; eight combinations are the eight components "
        "of psi_ijk and the 26 remaining ones are composed of their combinations; 36 equations, 36 unknowns",
        "a symmetric 8 x 8 matrix has 8 x 9 / 2 = 36 entries: 8 single load cases and 28 pairs (8 + 26 = 34); "
        "and with G = 0 the energy sees only psi_ij,k symmetric in (j, k)",
        "36 = 8 + 26 as printed (the sum is 34)",
        f"36 = 8 + 28; with G = 0 only {n_ind} combinations are independent (identify's diagnostics)",
        PARTLY) | {"note": "The count 36 is right; the 26 should be 28, and with G = 0 the experiments determine "
                           f"only {n_ind} of the 36."})

    # ---- Section 4.1: which boundary conditions produced Table 1 -------------------------------------
    rows = []
    verdicts = {}
    for bc in ("paper", "periodic", "affine"):
        worst = {}
        for name in "BC":
            ident = regular[name] if bc == "paper" else identify(paper_assembly(name), k_n=K_N, k_s=K_S, bc=bc)
            printed = _printed(1, name)
            mats = {"C^M": ident.C_M, "C^m": ident.C_m, "A": 1e3 * ident.A * d2[name]}
            for comp, pv in printed.items():
                from grainmech.derive import notation

                kind, i, j = notation.parse_component(comp)
                t = {"C_M": "C^M", "C_m": "C^m", "A": "A"}[kind]
                worst[t] = max(worst.get(t, 0.0), abs(float(mats[t][i, j]) - pv))
        verdicts[bc] = worst
        rows.append(f"bc={bc}: largest |ours - printed| C^M {worst['C^M']:.2f} GPa, C^m {worst['C^m']:.2f} GPa, "
                    f"A {worst['A']:.1f} N")
    best = min(verdicts, key=lambda b: verdicts[b]["C^m"] + verdicts[b]["C^M"])
    out.append(_claim(
        "Section 4.1 (and Section 3.2)",
        "Discrete simulations of these unit cells with periodic boundary conditions ... stiffness tensors ... "
        "given in Table 1 (Section 3.2: boundary grains and their immediate neighbours are displaced)",
        "Table 1 of B and C recomputed in each boundary mode of the runtime: " + "; ".join(rows),
        "Table 1 (C^M, C^m, A of B and C)",
        f"only bc={best} reproduces C^m (the boundary set of Figure 3, kept fixed, with the neighbours moved as in "
        f"Section 3.2); fully periodic cells miss C^m by up to {verdicts['periodic']['C^m']:.1f} GPa, affine ones "
        f"by {verdicts['affine']['C^m']:.1f} GPa",
        # the claim has two parts: Section 3.2's protocol (which reproduces Table 1) and "periodic boundary
        # conditions" (which do not, for C^m): it holds as a whole only if the periodic mode is the one
        HOLDS if best == "periodic" else PARTLY if best == "paper" else FAILS)
        | {"note": "Tables 2-3 (tridisperse) use the same mode with the default boundary rule; Table 4 inverts "
                   "the tensors of the same runs."})

    # ---- Section 4.1: assembly A has C^m = A = 0 -------------------------------------------------------
    a = regular["A"]
    out.append(_claim(
        "Section 4.1", "For assembly A ... stiffness tensors corresponding to displacement fluctuations and "
        "second gradient terms are zero",
        "largest |C^m| and |A| of assembly A", "Table 1 prints 0 for every C^m of A and no A",
        f"max |C^m| = {np.abs(a.C_m).max():.1e} GPa, max |A| = {np.abs(a.A).max():.1e} kN",
        HOLDS if np.abs(a.C_m).max() < 1e-9 and np.abs(a.A).max() < 1e-9 else FAILS))

    # ---- Section 4.1: isotropy of C^M of A, B, C ------------------------------------------------------
    dev = {}
    pdev = {}
    for name in "ABC":
        C = regular[name].C_M
        dev[name] = max(abs(C[0, 0] - C[1, 1]), abs(C[2, 2] - (C[0, 0] - C[0, 1]) / 2), abs(C[0, 2]), abs(C[1, 2]))
        p = _printed(1, name)
        pdev[name] = max(abs(p["C^M_11"] - p["C^M_22"]), abs(p["C^M_33"] - (p["C^M_11"] - p["C^M_12"]) / 2))
    out.append(_claim(
        "Section 4.1", "Assembly A ... a stiffness tensor with only two independent constants, as is the case for "
        "isotropic materials. Defected assemblies (B and C) are also isotropic",
        "C^M_11 = C^M_22, C^M_33 = (C^M_11 - C^M_12)/2, C^M_13 = C^M_23 = 0",
        "largest deviation in Table 1: " + ", ".join(f"{k} {v:.2f} GPa" for k, v in pdev.items())
        + " (one printed decimal)",
        "largest deviation: " + ", ".join(f"{k} {rounded(v, np.abs(regular[k].C_M).max(), 'GPa')}"
                                          for k, v in dev.items()),
        claim_verdict(max(pdev.values()) <= 0.1, max(dev.values()) < 1e-9))
        | {"note": "C^M only: C^m of B and C is not isotropic (Table 1: C^m_11 = 1.6, C^m_22 = 6.6 GPa for B)."})

    # ---- Section 4.1: A densest, C loosest --------------------------------------------------------------
    phi = {name: _packing_fraction(paper_assembly(name)) for name in "ABC"}
    out.append(_claim(
        "Section 4.1", "Assembly A is the densest of the three, B is intermediate, and C is the loosest",
        "packing fraction (disk area / cell area)", "not printed",
        ", ".join(f"{k} {v:.4f}" for k, v in phi.items()), claim_verdict(None, phi["A"] > phi["B"] > phi["C"])))

    # ---- Section 4.1: fluctuation and second-gradient stiffness increase with defects (B -> C) -------
    pB, pC = _printed(1, "B"), _printed(1, "C")
    cm = [k for k in pB if k.startswith("C^m_") and pB[k] != 0]
    Ak = [k for k in pB if k.startswith("A_") and (pB[k] != 0 or pC.get(k, 0) != 0)]
    up_p = sum(pC[k] > pB[k] for k in cm), sum(abs(pC[k]) > abs(pB[k]) for k in Ak)
    from grainmech.derive import notation

    def ours(name, k):
        kind, i, j = notation.parse_component(k)
        m = {"C_M": regular[name].C_M, "C_m": regular[name].C_m, "A": 1e3 * regular[name].A * d2[name]}[kind]
        return float(m[i, j])

    up_o = sum(ours("C", k) > ours("B", k) for k in cm), sum(abs(ours("C", k)) > abs(ours("B", k)) for k in Ak)
    nB, nC = (float(np.linalg.norm(regular[x].C_m)) for x in "BC")
    aB, aC = (float(np.linalg.norm(1e3 * regular[x].A * d2[x])) for x in "BC")
    out.append(_claim(
        "Section 4.1", "the stiffness components associated with fluctuation and second gradient increase as more "
        "defects are introduced into the assembly",
        f"C of B against C, the nonzero printed entries ({len(cm)} of C^m, {len(Ak)} of A; A of unit cells 1 mm "
        "high)", f"Table 1: {up_p[0]} of {len(cm)} C^m and {up_p[1]} of {len(Ak)} A entries increase",
        f"{up_o[0]} of {len(cm)} C^m and {up_o[1]} of {len(Ak)} A entries increase; the norm of C^m goes "
        f"{nB:.2f} -> {nC:.2f} GPa, that of A {aB:.1f} -> {aC:.1f} N", PARTLY)
        | {"note": "True of C^m, not of every A entry (e.g. A_222222: 103.6 -> 61.4 N as printed)."})

    # ---- Section 4.2: unit cell vs RVE; model results vs RVE; G negligible; K_ns needed -------------
    for n, (ident, hill, inv, model) in rve.items():
        pu, pr, pm = _printed(2, str(n), "unit cell"), _printed(2, str(n), "RVE"), _printed(2, str(n), "model results")
        du = max(abs(pu[k] - pr[k]) for k in pu if k.startswith("C^M_"))
        ou = float(np.abs(ident.C_M - hill["C_M"]).max())
        out.append(_claim(
            f"Section 4.2, N = {n}", "the \"unit cell\" results and the estimated RVEs have small differences",
            "largest |unit cell - RVE| of C^M (GPa)", f"{du:.1f} GPa (Table 2)", f"{ou:.2f} GPa",
            claim_verdict(du < 0.1 * pr["C^M_11"], ou < 0.1 * hill["C_M"][0, 0])))
        rel = {k: float(np.abs(model[k] - hill[k]).max() / np.abs(hill[k]).max()) for k in notation.TENSORS}
        pm_dev = max(abs(pm[k] - pr[k]) for k in pm if k.startswith("C^m_") and k != "C^m_12")
        out.append(_claim(
            f"Section 4.2, N = {n}", "The stiffness tensors for the macroscale displacement gradients and the "
            "fluctuations in displacement gradient show a very good agreement [model results against RVE] ... A "
            "reasonable agreement is also found for the second gradient coefficients",
            "largest |model - RVE| / largest |RVE| per tensor",
            f"C^M, C^m: equal to the printed digit (apart from the copied C^m_12), largest other C^m difference "
            f"{pm_dev:.1f} GPa",
            f"C^M {rel['C_M']:.1e}, C^m {rel['C_m']:.1e}, A {rel['A']:.2f}",
            claim_verdict(pm_dev < 0.15, rel["C_M"] < 0.01 and rel["C_m"] < 0.01)))
        G = inv["A"].constants.get("G", float("nan"))
        kns = inv["C_m"].constants.get("K_ns^m", float("nan"))
        knm = inv["C_m"].constants.get("K_n^m", float("nan"))
        out.append(_claim(
            f"Section 4.2, N = {n}", "the microscale moment stiffness coefficients, G, are negligible (of the order "
            "10^-16 N.mm)", "inverted G of the RVE's A (the grains have G = 0)", "not printed in Table 4",
            f"G = {1e3 * G:.3g} N mm (+- {1e3 * inv['A'].stderr.get('G', float('nan')):.2g})",
            claim_verdict(None, abs(G) * 1e3 < 1e-6))
            | {"note": "A least-squares G absorbs part of the misfit of the isotropic model: not 1e-16 here."})
        out.append(_claim(
            f"Section 4.2, N = {n}", "the need for nonzero coupling terms, K_ns ... of smaller order than K_n and K_s",
            "K_ns^m / K_n^m of the RVE's inversion", f"{p4[str(n)].get('K_ns^m', float('nan')) / p4[str(n)]['K_n^m']:.3f}",
            f"{kns / knm:.3f}", claim_verdict(True, abs(kns / knm) < 0.1)))

    # ---- Section 4.3 ---------------------------------------------------------------------------------------
    knA = p4["A"]["K_n^M"]
    out.append(_claim(
        "Section 4.3", "K_n^M and K_s^M ... for assembly A are 13% smaller than those used in discrete simulations",
        "1 - K^M / 17.5 (and / 8.75)", f"{1 - knA / K_N:.1%}, {1 - p4['A']['K_s^M'] / K_S:.1%}",
        f"{1 - t4[('K_n^M', 'A')].ours / K_N:.1%}, {1 - t4[('K_s^M', 'A')].ours / K_S:.1%}",
        claim_verdict(abs(1 - knA / K_N - 0.13) < 0.01, abs(1 - t4[("K_n^M", "A")].ours / K_N - 0.13) < 0.01))
        | {"note": "Eq. (35) with the measured fabric of a perfect lattice returns the assigned constants exactly; "
                   "the 13 % is the fabric the paper used (see the findings on Table 4)."})
    kM = {x: (p4[x]["K_n^M"], t4[("K_n^M", x)].ours) for x in "ABC"}
    out.append(_claim(
        "Section 4.3", "As the regular assembly becomes more defective (B and C), the constants K_n^M and K_s^M "
        "become smaller", "K_n^M of A, B, C", ", ".join(f"{x} {v[0]:g}" for x, v in kM.items()),
        ", ".join(f"{x} {v[1]:.2f}" for x, v in kM.items()),
        claim_verdict(kM["A"][0] > kM["B"][0] > kM["C"][0], kM["A"][1] > kM["B"][1] + 1e-9 > kM["C"][1] + 2e-9)))
    ratio_p = {x: p4[x]["K_s^M"] / p4[x]["K_n^M"] for x in "ABC"}
    ratio_o = {x: t4[("K_s^M", x)].ours / t4[("K_n^M", x)].ours for x in "ABC"}
    out.append(_claim(
        "Section 4.3", "the ratio K_s^M/K_n^M remains 2, which is the same as that specified in discrete simulations",
        "K_s^M / K_n^M (the simulations: K_s / K_n = 8.75 / 17.5 = 0.5)",
        ", ".join(f"{x} {v:.3f}" for x, v in ratio_p.items()), ", ".join(f"{x} {v:.3f}" for x, v in ratio_o.items()),
        PARTLY) | {"note": "The ratio is preserved (0.5 in both), but it is K_n^M / K_s^M that is 2: the text "
                           "inverts it."})
    km = {x: (p4[x]["K_n^m"], t4[("K_n^m", x)].ours) for x in "BC"}
    out.append(_claim(
        "Section 4.3", "the microscale stiffness constants corresponding to the fluctuation and second gradient "
        "stiffness tensors appear and increase as more defects are introduced", "K_n^m and K_n^g of B and C",
        f"K_n^m {km['B'][0]:g} -> {km['C'][0]:g}, K_n^g {p4['B']['K_n^g']:g} -> {p4['C']['K_n^g']:g}",
        f"K_n^m {km['B'][1]:.2f} -> {km['C'][1]:.2f}, K_n^g {t4[('K_n^g', 'B')].ours:.2f} -> "
        f"{t4[('K_n^g', 'C')].ours:.2f}",
        claim_verdict(km["C"][0] > km["B"][0] and p4["C"]["K_n^g"] > p4["B"]["K_n^g"],
                 km["C"][1] > km["B"][1] and t4[("K_n^g", "C")].ours > t4[("K_n^g", "B")].ours)))
    rm_p = {x: p4[x]["K_s^m"] / p4[x]["K_n^m"] for x in "BC"}
    rm_o = {x: t4[("K_s^m", x)].ours / t4[("K_n^m", x)].ours for x in "BC"}
    out.append(_claim(
        "Section 4.3", "The ratio K_s^m/K_n^m no longer remains the same as that specified in discrete simulations "
        "... a coupling of the normal and shear behavior is also revealed",
        "K_s^m / K_n^m against 0.5, and K_ns^m", ", ".join(f"{x} {v:.2f}, K_ns^m {p4[x]['K_ns^m']:g}" for x, v in rm_p.items()),
        ", ".join(f"{x} {v:.2f}, K_ns^m {t4[('K_ns^m', x)].ours:.3f}" for x, v in rm_o.items()),
        claim_verdict(all(abs(v - 0.5) > 0.05 for v in rm_p.values()), all(abs(v - 0.5) > 0.05 for v in rm_o.values()))))
    sizes = sorted(rve)
    if len(sizes) >= 2:
        kp = [p4[str(n)]["K_n^m"] for n in sizes]
        ko = [t4[("K_n^m", str(n))].ours for n in sizes]
        out.append(_claim(
            "Section 4.3", "Similar observations can be made from the comparison of microscale stiffness constants of "
            "the three irregular assemblies in which smaller particle numbers imply greater microstructural "
            "heterogeneity", f"K_n^m against N = {', '.join(map(str, sizes))}", ", ".join(f"{v:g}" for v in kp),
            ", ".join(f"{v:.2f}" for v in ko),
            claim_verdict(all(a > b for a, b in zip(kp, kp[1:])), all(a > b for a, b in zip(ko, ko[1:])))))
    rs_p = {x: p4[x]["K_n^m"] / p4[x]["K_n^M"] for x in ("B", "C", *map(str, sizes))}
    rs_o = {x: t4[("K_n^m", x)].ours / t4[("K_n^M", x)].ours for x in rs_p}
    out.append(_claim(
        "Section 5", "the stiffness coefficients corresponding to the average displacement gradient terms have the "
        "largest values but the coefficients corresponding to displacement gradient fluctuations are also "
        "significant and of a similar order", "K_n^m / K_n^M",
        ", ".join(f"{x} {v:.2f}" for x, v in rs_p.items()), ", ".join(f"{x} {v:.2f}" for x, v in rs_o.items()),
        claim_verdict(all(0.1 < v < 1 for v in rs_p.values()), all(0.1 < v < 1 for v in rs_o.values()))))
    return out
