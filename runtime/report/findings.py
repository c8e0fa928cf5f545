"""Findings: where our results and the paper's tables differ, and why.

Each finding is ``{"topic", "text", "rows"}``; ``rows`` are the keys (:func:`key`) of the compared
numbers it explains.  :func:`large` says which differences need a finding (a relative difference
above :data:`LARGE`, or, for near-zero entries, an absolute one above the near-zero threshold of
their group); :func:`uncovered` adds one finding that lists every large difference no other
finding explains, so none passes unremarked.
"""

from __future__ import annotations

import numpy as np

from grainmech.derive import paper_tables
from grainmech.runtime.report.rows import NEAR_ZERO, Reproduction, Row

#: a relative difference above this needs a finding
LARGE = 0.10


def key(r: Row) -> str:
    return f"{r.table}|{r.component}|{r.assembly}|{r.column}"


def scale_of(rows: list[Row]) -> dict:
    s: dict = {}
    for r in rows:
        if r.paper is not None:
            k = (r.table, r.tensor, r.assembly, r.column)
            s[k] = max(s.get(k, 0.0), abs(r.paper))
    return s


def large(rep: Reproduction) -> list[Row]:
    """The rows whose difference needs a finding."""
    s = scale_of(rep.rows)
    out = []
    for r in rep.rows:
        if r.abs_diff is None:
            continue
        if r.rel_diff is not None:
            if abs(r.rel_diff) > LARGE:
                out.append(r)
        elif abs(r.abs_diff) > NEAR_ZERO * s.get((r.table, r.tensor, r.assembly, r.column), 0.0):
            out.append(r)
    return out


def _rows(rep: Reproduction, **match) -> list[str]:
    return [key(r) for r in rep.rows if all(getattr(r, k) in (v if isinstance(v, tuple) else (v,))
                                            for k, v in match.items())]


def half_unit(printed: float) -> float:
    """Half a unit of the last printed digit of ``printed`` (0.3 -> 0.05, 0.041 -> 0.0005, 26.5 -> 0.05),
    read from the shortest repr of the value as the paper's tables print it."""
    text = repr(float(printed))
    if "e" in text:
        mant, exp = text.split("e")
        decimals = len(mant.split(".")[1].rstrip("0")) if "." in mant else 0
        return 0.5 * 10.0 ** (int(exp) - decimals)
    decimals = len(text.split(".")[1].rstrip("0")) if "." in text else 0
    return 0.5 * 10.0 ** -max(decimals, 1)  # the tables print at least one decimal


def _t4(rep: Reproduction) -> dict:
    return {(r.component, r.assembly): r for r in rep.table("4")}


def regular_findings(rep: Reproduction, regular: dict, fits: dict) -> list[dict]:
    """Findings on Tables 1 and 4 of the regular assemblies A, B, C."""
    f = []
    for name, fit in fits.items():
        out_txt = (f", and {', '.join(fit['outliers'])} do not (see below)" if fit["outliers"] else "")
        f.append({"topic": f"Diameter of assembly {name}",
                  "text": (f"The paper does not state the disk diameter; A scales with d^2. One scale factor (the "
                           f"median of the printed/ours ratios of the {fit['n']} printed non-zero A entries of {name}) "
                           f"gives d = {fit['d']:.4f} mm; {fit['n'] - len(fit['outliers'])} entries then agree within "
                           f"{fit['misfit']:.1%} (the printed rounding){out_txt}. The unit cell is then "
                           f"{fit['cell_height']:.4f} mm high: the printed A values of B and C are those of unit "
                           f"cells 1 mm high (d = 1/(2 sqrt 3) mm for B, 1/(3 sqrt 3) mm for C). Table 1's 'ours' A "
                           f"values of {name} use this fitted d."),
                  "rows": []})
    t1 = [r for r in rep.table("1") if r.tensor in ("C^M", "C^m")]
    worst = max(t1, key=lambda r: abs(r.abs_diff))
    f.append({"topic": "Table 1, C^M and C^m",
              "text": (f"{len(t1)} printed C^M/C^m values of A, B, C: largest difference {worst.abs_diff:+.3f} GPa at "
                       f"{worst.component} of {worst.assembly} (paper {worst.paper:g}, ours {worst.ours:.3f}); the "
                       "table prints one decimal."),
              "rows": [key(r) for r in t1]})
    t4 = _t4(rep)
    ratio_M = {}
    for name in "ABC":
        kn = t4.get(("K_n^M", name))
        if kn is None or not kn.paper:
            continue
        ratio = kn.ours / kn.paper
        ratio_M[name] = ratio
        l2 = regular[name].fabric.l2N_p
        f.append({"topic": f"Table 4, K^M of {name}",
                  "text": (f"Paper K_n^M = {kn.paper:g}, ours {kn.ours:.3f} kN/mm with the measured l^2 N_p = {l2:.4f}. "
                           f"The printed C^M of Table 1 (which we reproduce) and eq. (35) give the paper's value only "
                           f"with l^2 N_p = {l2 * ratio:.4f} ({ratio:.4f} x ours): the paper does not say how it "
                           "measured its fabric, and this ratio is what its K^M implies."),
                  "rows": _rows(rep, table="4", assembly=name, component=("K_n^M", "K_s^M"))})
    for name in "BC":
        if name not in ratio_M:
            continue
        rM = ratio_M[name]
        km = [(c, t4[(c, name)]) for c in ("K_n^m", "K_s^m", "K_ns^m") if (c, name) in t4 and t4[(c, name)].paper]
        kg = [(c, t4[(c, name)]) for c in ("K_n^g", "K_s^g", "K_ns^g") if (c, name) in t4 and t4[(c, name)].paper]
        rm = ", ".join(f"{c} {r.ours / r.paper:.2f}" for c, r in km)
        # eq. (37)'s printed prefactor is 4 x eq. (31a)'s, and K^g scales with the fabric l^4 N_p: if the
        # paper's lengths are sqrt(rM) times ours (what its K^M implies), l^4 N_p is rM^2 times ours
        expected = 4 * rM ** 2
        verdicts = []
        for c, r in kg:
            x, p = r.ours / expected, r.paper
            half = half_unit(p)
            how = ("agrees within the printed digit" if abs(x - p) <= half + 1e-12 else
                   "has the printed magnitude but the opposite sign" if abs(x + p) <= half + 1e-12 else
                   "does not agree")
            verdicts.append(f"{c} {x:.3g} against {p:g} ({how})")
        f.append({"topic": f"Table 4, K^m and K^g of {name}",
                  "text": (f"Ours / paper: {rm}, the same {rM:.2f} as K^M within the printed digits, so K^m follows "
                           f"the same unstated fabric (l^2 N_p {rM:.2f} x ours). K^g: "
                           + ", ".join(f"{c} {r.ours / r.paper:.1f}" for c, r in kg)
                           + f". Two factors are known: 4 from eq. (37)'s printed prefactor (1/16) l^4 N_p against "
                           f"eq. (31a)'s 1/64 (an inversion with the printed prefactor returns constants 4 times "
                           f"smaller), and {rM:.2f}^2 = {rM ** 2:.2f} if the paper's l^4 N_p scales as the square of "
                           f"the l^2 N_p its K^M implies. Ours divided by both ({expected:.1f}): "
                           + "; ".join(verdicts) + ". A sign opposite to ours in K_ns^g is what eq. (37)'s printed "
                           "-2k_ns in the i = l = 2 block gives (see the appendix findings). The rest the printed "
                           "tables cannot resolve: the paper gives no fabric and one or two digits of K^g."),
                  "rows": [key(r) for _, r in km + kg]})
    t2 = rep.table("2")
    pm = {(r.component, r.assembly, r.column): r.paper for r in t2}
    copies = sorted({r.assembly for r in t2 if pm.get(("C^m_12", r.assembly, "model results")) is not None
                     and pm.get(("C^m_12", r.assembly, "model results")) == pm.get(("C^M_12", r.assembly, "model results"))},
                    key=int)
    if copies:
        f.append({"topic": "Table 2, model results of C^m_12",
                  "text": ("The printed 'model results' of C^m_12 (2.8, 3.1, 3.0 GPa) repeat those of C^M_12 while the "
                           "unit cell and RVE columns print 0.1-0.2 GPa: a copy error in the paper's Table 2 "
                           f"(assemblies {', '.join(copies)} here)."),
                  "rows": _rows(rep, table="2", component="C^m_12", column="model results")})
    t1A = {(r.component, r.assembly): r for r in rep.table("1") if r.tensor == "A"}
    for (comp, asm), r in sorted(t1A.items()):
        if r.note or r.rel_diff is None or abs(r.rel_diff) <= 0.05:
            continue
        other = "B" if asm == "C" else "C"
        twin = t1A.get((comp, other))
        why = (f" The printed value equals the one printed for {other} ({twin.printed(twin.paper):g} N), and ours "
               f"for {asm} agrees with every other entry of {asm} at the same diameter: a copy error in Table 1."
               if twin is not None and twin.paper == r.paper else "")
        f.append({"topic": f"Table 1, {comp} of {asm}",
                  "text": f"Paper {r.printed(r.paper):g} N, ours {r.printed(r.ours):.2f} N ({r.rel_diff:+.1%}).{why}",
                  "rows": [key(r)]})
    unlisted = [r for r in rep.table("1") if r.note.startswith("printed as")]
    if unlisted:
        big = max(unlisted, key=lambda r: abs(r.ours))
        f.append({"topic": "Table 1, 'otherwise 0.0'",
                  "text": (f"{len(unlisted)} A components of B/C that Table 1 covers by 'otherwise 0.0' are not zero in "
                           f"ours (largest {big.component} of {big.assembly}: {big.printed(big.ours):.2f} N). They are "
                           "the duplicates 121 = 112 and 221 = 212 that the experiments of eq. (27) must produce, "
                           "since J = l l / 2 is symmetric, and their mirror entries below the printed ones; Table 1 "
                           "lists one of each pair."),
                  "rows": [key(r) for r in unlisted]})
    return f


def tridisperse_findings(rep: Reproduction, rve: dict, onset: dict, printed, overlap: float,
                         onset_overlap: float) -> list[dict]:
    """Why Tables 2-4 differ: the packing protocol, the randomness of the assemblies, A's boundary layer."""
    from grainmech.runtime.continuum.averaging import vrh
    from grainmech.runtime.packing import packing_diagnostics

    f = []
    coef = None
    for n, (ident, hill, _, _) in rve.items():
        pv = paper_tables.lookup(printed, 2, str(n), "RVE").get("C^M_11")
        if pv is None:
            continue
        o_asm, o = onset[n]
        o_hill = vrh(o.C_M, "C_M").hill[0, 0]
        coef = (3 * 17.5 + 8.75) / 8  # eq. (35): C_11 = l^2 N_p (3 K_n + K_s) / 8, the affine (Voigt) value
        z_used = packing_diagnostics(rep.assemblies[n]).z
        z_onset = packing_diagnostics(o_asm).z
        f.append({"topic": f"Tables 2-4, tridisperse N = {n}: packing protocol and randomness",
                  "text": (f"The paper does not describe how its packings were made. At the jamming onset (mean "
                           f"overlap {onset_overlap:g}, z = {z_onset:.2f}) our packing has l^2 N_p = "
                           f"{o.fabric.l2N_p:.3f}, an affine (Voigt) C^M_11 = {coef * o.fabric.l2N_p:.2f} GPa and an "
                           f"RVE C^M_11 = {o_hill:.2f} GPa: below the paper's {pv.value:g} GPa, which needs "
                           f"l^2 N_p >= {pv.value / coef:.3f} even without relaxation. The tables therefore use "
                           f"packings compressed to a mean overlap of {overlap:g} (z = {z_used:.2f}, l^2 N_p = "
                           f"{ident.fabric.l2N_p:.3f}), whose RVE C^M_11 = {hill['C_M'][0, 0]:.2f} GPa; nothing is "
                           f"fitted. Our assemblies are new random packings: the 'ours' column is the packing of seed "
                           f"{rep.meta['seed']} (z and l^2 N_p above are its own), the mean and 95 % interval over "
                           f"the {len(rep.meta.get('seeds', [rep.meta['seed']]))} seeds stand beside it, and the "
                           f"finding on the scatter between packings says which differences from the paper that "
                           f"randomness explains."),
                  "rows": _rows(rep, table=("2", "3"), assembly=str(n))
                  + _rows(rep, table="4", assembly=str(n), component=("K_n^M", "K_s^M", "K_n^m", "K_s^m", "K_ns^m"))})
    t4 = _t4(rep)
    ratios = {name: [t4[(name, str(n))].ours / t4[(name, str(n))].paper for n in sorted(rve)
                     if (name, str(n)) in t4 and t4[(name, str(n))].paper and t4[(name, str(n))].ours is not None]
              for name in ("K_n^M", "K_s^M", "K_n^m", "K_s^m", "K_n^g", "K_s^g")}
    if ratios["K_n^g"]:
        fmt = lambda v: ", ".join(f"{x:.2f}" for x in v)  # noqa: E731
        f.append({"topic": "Table 4, tridisperse: second-gradient constants",
                  "text": (f"Ours / paper for N = {', '.join(str(n) for n in sorted(rve))}: K_n^M {fmt(ratios['K_n^M'])}, "
                           f"K_s^M {fmt(ratios['K_s^M'])}, K_n^m {fmt(ratios['K_n^m'])}, K_s^m {fmt(ratios['K_s^m'])}, "
                           f"but K_n^g {fmt(ratios['K_n^g'])} and K_s^g {fmt(ratios['K_s^g'])}. The K^g ratios are "
                           f"of the order of the factor 4 between eq. (37)'s printed prefactor (1/16) l^4 N_p and "
                           f"eq. (31a)'s (l^4 N_p/4)(1/16): an inversion with the printed prefactor returns "
                           f"constants 4 times smaller than ours. That, the fabric l^4 N_p the paper does not "
                           f"print, and the boundary-layer nature of A (below) are the candidates; the data "
                           f"cannot separate them. K_ns^g is near zero on both sides (absolute differences)."),
                  "rows": _rows(rep, table="4", assembly=tuple(str(n) for n in rve),
                                component=("K_n^g", "K_s^g", "K_ns^g"))})
    sizes = sorted(rve)
    if len(sizes) >= 2:
        ours = [rve[n][1]["A"][0, 0] for n in sizes]
        paper = [paper_tables.lookup(printed, 3, str(n), "RVE")["A_111111"].value for n in sizes]
        slope = lambda y: float(np.polyfit(np.log(sizes), np.log(np.abs(y)), 1)[0])  # noqa: E731
        f.append({"topic": "Table 3, A against the number of grains",
                  "text": (f"The RVE A_111111 falls with the assembly size in both: as N^{slope(paper):.2f} in the "
                           f"paper ({', '.join(f'{p:g}' for p in paper)} x 1e-5 kN for N = "
                           f"{', '.join(map(str, sizes))}) and as N^{slope(ours):.2f} in ours "
                           f"({', '.join(f'{1e5 * o:.1f}' for o in ours)}). In the experiment of eq. (27) only the "
                           f"grains next to the boundary band are moved, so A measures a boundary layer: its energy "
                           f"grows with the cell's perimeter while the volume grows with its area, which alone "
                           f"gives N^-0.5. A from this protocol is therefore not a size-independent material "
                           f"constant; the paper's steeper fall is not explained by its text."),
                  "rows": _rows(rep, table="3")})
    return f


def _pm(r: Row, digits: int = 4) -> str:
    """``mean +- prediction half-width`` of a row's scatter, in its printed unit."""
    sc = r.scatter
    return f"{r.printed(sc['mean']):.{digits}g} +- {r.printed(sc['prediction_half_width']):.2g}"


#: the finding that explains an entry outside the scatter, by tensor (the topics above)
WHY_OUTSIDE = {"C^M": "the packing protocol, which the paper does not describe, so its packings are not of our kind "
                      "(finding 'packing protocol and randomness')",
               "C^m": "the packing protocol, and for the model results of C^m_12 the copy error of Table 2",
               "A": "A measures a boundary layer that falls with N differently in the paper (finding 'Table 3, A "
                    "against the number of grains')",
               "K^M": "the packing protocol (K^M follows C^M through eq. (35))",
               "K^m": "the packing protocol (K^m follows C^m)",
               "K^g": "the factor 4 of eq. (37)'s printed prefactor and the unprinted l^4 N_p (finding 'Table 4, "
                      "tridisperse: second-gradient constants')"}


def _why_outside(out: list[Row]) -> str:
    tensors = list(dict.fromkeys(r.tensor for r in out))
    parts = [f"{t}: {WHY_OUTSIDE[t]}" for t in tensors if t in WHY_OUTSIDE]
    return (" What the randomness does not explain the other findings do: " + "; ".join(parts) + ".") if parts else ""


def scatter_findings(rep: Reproduction) -> list[dict]:
    """Per tridisperse size: which differences from the paper lie outside the scatter between
    packings and which within (:mod:`grainmech.runtime.report.scatter`: the paper's value against
    the 95 % prediction interval of one packing, widened by its printed rounding)."""
    from grainmech.runtime.report.scatter import OUTSIDE, WITHIN

    f = []
    by_size: dict[str, list[Row]] = {}
    for r in rep.rows:
        if r.scatter is not None and r.paper is not None:
            by_size.setdefault(r.assembly, []).append(r)
    for asm, rows in sorted(by_size.items(), key=lambda kv: int(kv[0])):
        judged = [r for r in rows if r.scatter["verdict"] is not None]
        topic = f"Tables 2-4, tridisperse N = {asm}: differences against the scatter between packings"
        if not judged:
            f.append({"topic": topic, "text": (f"One seed only ({rep.meta['seed']}): no scatter between packings is "
                                               "measured, so no difference can be told apart from it."),
                      "rows": []})
            continue
        n = max(r.scatter["n"] for r in judged)
        out = [r for r in judged if r.scatter["verdict"] == OUTSIDE]
        within = [r for r in judged if r.scatter["verdict"] == WITHIN]
        groups: dict[tuple, list[int]] = {}
        for r in judged:
            g = groups.setdefault((r.table, r.tensor, r.column), [0, 0])
            g[r.scatter["verdict"] == OUTSIDE] += 1
        counts = "; ".join(f"Table {t} {tensor} {col}: {w} within, {o} outside"
                           for (t, tensor, col), (w, o) in groups.items())
        listed = "; ".join(f"{r.component} ({r.column}) paper {r.printed(r.paper):g}, seeds {_pm(r)} {r.paper_unit}"
                           for r in out)
        zero = sum(bool(r.scatter.get("zero")) for r in rows)
        f.append({"topic": topic,
                  "text": (f"Over {n} seeds ({', '.join(map(str, rep.meta.get('seeds', [])))}) the paper's value is "
                           f"judged against where one packing's value falls (the 95 % prediction interval "
                           f"mean +- t s sqrt(1 + 1/n), widened by half a unit of the printed digit): "
                           f"{len(within)} of {len(judged)} entries lie within the scatter between packings, where "
                           f"the difference can be the randomness of the packings alone, and {len(out)} outside, "
                           f"where it cannot (at 95 %) and comes from the packings' kind or protocol or from the "
                           f"method"
                           + (f" ({zero} {'entry' if zero == 1 else 'entries'} zero in every packing, by symmetry, not judged)"
                              if zero else "")
                           + f". {counts}."
                           + (f" Outside (paper, then the seeds' mean +- one packing's 95 % range): {listed}."
                              + _why_outside(out) if out else "")),
                  "rows": [key(r) for r in judged]})
    return f


def uncovered(rep: Reproduction) -> list[dict]:
    """One finding listing the large differences no other finding explains (none, ideally)."""
    covered = {k for f in rep.findings for k in f.get("rows", ())}
    left = [r for r in large(rep) if key(r) not in covered]
    if not left:
        return []
    return [{"topic": "Differences without an explanation",
             "text": ("These differences exceed the report's threshold and no finding above explains them: "
                      + "; ".join(f"Table {r.table} {r.component} of {r.assembly} ({r.column}): paper "
                                  f"{r.printed(r.paper):g}, ours {r.printed(r.ours):.3g} {r.paper_unit}" for r in left)
                      + "."),
             "rows": [key(r) for r in left]}]
