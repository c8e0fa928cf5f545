"""Report section part: where each continuum follows the assembly's acoustic branches (docs/dispersion.md,
"Inertia gradients: a stable continuum that softens" and "Cosserat continuum").

For the hexagonal lattice with central springs (``hexagonal(1, 2)``, ``K_s = 0``) and assemblies A, B, C
(``K_n = 2 K_s = 17.5 kN/mm``, ``G = 0``, ``d = 1 mm``) :func:`grainmech.runtime.mechanics.wave_models.study`
runs along the judged directions up to the cell's first Brillouin zone with the models cauchy, gradient
(long-wave A), micromorphic (paper protocol), inertia_gradient_longwave (``l^2 = -d/c``, every constant
determined), inertia_gradient (fitted on ``TRAINING_DEG``, judged on the others) and cosserat (refused where its energy is indefinite).  Per case and model: the range over the
judged directions of the 1 % and 5 % wavelengths (mean diameters), how many directions stay within the
tolerance up to the zone boundary, and ``stable``.

:func:`per_model` and :func:`model_summary` are shared with ``tools/wave_validity.py`` (the record
``docs/bench/wave_validity.json``); :func:`validity_section` is the report's part, :func:`figure_validity`
its figure (drawn from the section's data alone).
"""

from __future__ import annotations

import contextlib
import math
import time

import numpy as np

from grainmech.runtime.report.reproduce import K_N, K_S

MODELS = ("cauchy", "gradient", "micromorphic", "inertia_gradient_longwave", "inertia_gradient", "cosserat")
TOLERANCES = (0.01, 0.05)
#: wave vectors per judged direction: as the record (full) and fewer (--quick)
N_K, QUICK_N_K = 32, 24
#: the judged directions of --quick (multiples of 15 deg: never a training direction of the fitted model)
QUICK_DIRECTIONS_DEG = (0.0, 45.0, 90.0)
#: directions drawn in the figure, one panel per case and direction
FIGURE_DIRECTIONS_DEG = (0.0, 45.0)
#: the wavelength (mean diameters) a continuum is asked to reach within 1 % (issue #25)
GOAL_D = 3.0
#: the cases of the finding: the lattices asked to reach GOAL_D, the disordered cells compared with Cauchy
LATTICE_CASES = ("hexagonal, K_s = 0", "A")
RATIO_CASES = ("B", "C")


def cases():
    """``[(name, assembly, K_s)]``: the hexagonal lattice with central springs and assemblies A, B, C."""
    from grainmech.runtime.assembly import hexagonal, paper_assembly

    return [("hexagonal, K_s = 0", hexagonal(1, 2), 0.0), ("A", paper_assembly("A"), K_S),
            ("B", paper_assembly("B"), K_S), ("C", paper_assembly("C"), K_S)]


def per_model(r: dict, models) -> dict:
    """Per model of a ``study`` result ``r``: ``{"refused": why}`` or ``{"directions": [rows]}``, a row per
    judged direction with the zone boundary's wavelength (mean diameters), the followed pair's smallest
    overlap, ``stable`` and the validity at each tolerance (a direction without one keeps its ``null``)."""
    out = {}
    d_mean = r["mean_diameter_mm"]
    for m in models:
        rows = []
        for e in r["directions"]:
            me = e["models"][m]
            if me.get("refused"):
                out[m] = {"refused": me["refused"]}
                break
            row = {"angle_deg": e["angle_deg"], "zone_boundary_d": 2 * math.pi / (e["zone_boundary"] * d_mean),
                   "min_overlap": e["acoustic_min_overlap"], "stable": me["stable"], "validity": me["validity"]}
            if me["validity"] is None:
                row["null"] = me.get("null")
            rows.append(row)
        else:
            out[m] = {"directions": rows}
    return out


#: why a summary's wavelength range is null
NO_RANGE_REASON = "no judged direction has a range of validity at this tolerance"


def model_summary(me: dict, tolerances=TOLERANCES) -> dict:
    """One model's entry of :func:`per_model` summarised over its judged directions: per tolerance the
    range ``[min, max]`` of the wavelengths (mean diameters; null with ``null`` saying why when none),
    how many directions have one, how many stay within it to the zone boundary; ``stable`` in every one."""
    if "refused" in me:
        return {"refused": me["refused"]}
    judged = [row for row in me["directions"] if row["validity"] is not None]
    out = {"stable": all(row["stable"] for row in me["directions"]), "tolerances": []}
    for i, tol in enumerate(tolerances):
        vals = [row["validity"][i]["wavelength_in_diameters"] for row in judged]
        vals = [v for v in vals if v is not None]
        t = {"tol": tol, "directions": len(vals), "judged": len(judged),
             "to_zone_boundary": sum(bool(row["validity"][i]["whole_range"]) for row in judged)}
        if vals:
            t["wavelength_range_d"] = [min(vals), max(vals)]
        else:
            t.update(wavelength_range_d=None, null=NO_RANGE_REASON)
        out["tolerances"].append(t)
    return out


def summary_lines(doc: dict) -> list[str]:
    """The record's (or the section's) cases as text lines, one per model and tolerance."""
    lines = []
    for c in doc["cases"]:
        lines.append(f"{c['assembly']}:")
        for m, me in c["models"].items():
            s = model_summary(me)
            if "refused" in s:
                lines.append(f"  {m:<16} refused: {s['refused']}")
                continue
            for t in s["tolerances"]:
                rng = t["wavelength_range_d"]
                span = "none" if rng is None else f"{rng[0]:.3g} .. {rng[1]:.3g} d"
                lines.append(f"  {m:<16} {100 * t['tol']:g} %: {span} over {t['directions']} directions "
                             f"({t['to_zone_boundary']} to the zone boundary){'' if s['stable'] else ', unstable'}")
    return lines


def one_blas_thread():
    """A context pinning BLAS to one thread (threadpoolctl, if installed; else nothing): the fit's small
    dense algebra runs several times slower on two threads of a shared machine than on one."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    import scipy.linalg  # noqa: F401  (loads scipy's own BLAS, so that the limit reaches it too)
    import scipy.optimize  # noqa: F401

    return threadpool_limits(limits=1)


def acoustic_pair(e: dict, me: dict) -> np.ndarray:
    """A model's two branches nearest the discrete acoustic pair at the first ``|k| > 0`` (its acoustic pair;
    the micromorphic model has optical ones too), NaN where imaginary."""
    w = np.array([[np.nan if x is None else x for x in row] for row in me["omega"]], dtype=float)
    if w.shape[1] <= 2:
        return w
    ref = np.asarray(e["acoustic_omega"], dtype=float)
    i = int(np.flatnonzero(np.asarray(e["k"]) > 0)[0])
    pick = [int(np.nanargmin(np.abs(w[i] / ref[i, b] - 1.0))) for b in range(2)]
    return w[:, sorted(set(pick))]


def curves(r: dict, models, directions_deg=FIGURE_DIRECTIONS_DEG) -> list[dict]:
    """The figure's data of one ``study`` result: per direction in ``directions_deg`` the discrete acoustic
    branches (followed by their modes), each model's acoustic pair and its 1 % limit (``k``, ``omega``)."""
    out = []
    for e in r["directions"]:
        if not any(abs(e["angle_deg"] - a) < 1e-9 for a in directions_deg):
            continue
        entry = {"angle_deg": e["angle_deg"], "k_per_mm": e["k"], "acoustic_omega": e["acoustic_omega"],
                 "models": {}}
        for m in models:
            me = e["models"][m]
            if me.get("refused") or me.get("omega") is None:
                continue
            w = acoustic_pair(e, me)
            v = (me.get("validity") or [None])[0]
            entry["models"][m] = {"omega": np.where(np.isfinite(w), w, None).tolist(),
                                  "limit_1pc": None if not v or v["k_per_mm"] is None
                                  else {"k_per_mm": v["k_per_mm"], "omega_rad_s": v["omega_rad_s"],
                                        "wavelength_in_diameters": v["wavelength_in_diameters"]}}
        out.append(entry)
    return out


def validity_data(quick: bool = False, models=MODELS) -> dict:
    """The section's data: per case the per-model rows (:func:`per_model`), their summaries and the figure's
    curves; ``quick`` judges ``QUICK_DIRECTIONS_DEG`` with ``QUICK_N_K`` wave vectors each."""
    from grainmech.runtime.mechanics import wave_models as wm

    directions = QUICK_DIRECTIONS_DEG if quick else wm.DIRECTIONS_DEG
    n_k = QUICK_N_K if quick else N_K
    t0 = time.perf_counter()
    out = []
    with one_blas_thread():
        for name, asm, ks in cases():
            r = wm.study(asm, k_n=K_N, k_s=ks, directions_deg=directions, models=models, n_k=n_k)
            pm = per_model(r, models)
            fit = r.get("identified", {}).get("inertia_gradient", {}).get("fit")
            out.append({"assembly": name, "k_s": ks, "mean_diameter_mm": r["mean_diameter_mm"],
                        "models": pm, "summary": {m: model_summary(me) for m, me in pm.items()},
                        "inertia_gradient_fit": fit, "curves": curves(r, models)})
    return {"what": "validity ranges (1 %, 5 %) of the continua beside the assembly's acoustic branches, followed "
                    "by their modes, up to the cell's first Brillouin zone; wavelengths in mean diameters",
            "quick": bool(quick), "k_n": K_N, "G": 0.0, "diameter_mm": 1.0, "directions_deg": list(directions),
            "n_k": n_k, "training_directions_deg": list(wm.TRAINING_DEG), "goal_d": GOAL_D,
            "units": {"k": "1/mm", "omega": "rad/s", "wavelength": "mean grain diameters"},
            "seconds": time.perf_counter() - t0, "cases": out}


def wavelength_span(rng) -> str:
    """``[lo, hi]`` mean diameters as the table prints it: ``lo-hi d``, one value when both agree to 3 digits,
    ``-`` for None."""
    if rng is None:
        return "-"
    lo, hi = rng
    return f"{lo:.3g} d" if f"{lo:.3g}" == f"{hi:.3g}" else f"{lo:.3g}-{hi:.3g} d"


def best_stable(case: dict):
    """``(model, its 1 % wavelengths per direction {angle: value})`` of the stable model whose longest 1 %
    wavelength over the judged directions is shortest; None when no stable model has a range everywhere."""
    best = None
    for m, me in case["models"].items():
        s = case["summary"][m]
        if "refused" in s or not s["stable"]:
            continue
        vals = {row["angle_deg"]: row["validity"][0]["wavelength_in_diameters"]
                for row in me["directions"] if row["validity"] is not None}
        if not vals or any(v is None for v in vals.values()):
            continue
        if best is None or max(vals.values()) < max(best[1].values()):
            best = (m, vals)
    return best


def finding(data: dict) -> dict:
    """The finding ``{"topic", "text"}``: does the best stable model reach ``GOAL_D`` on the lattices, and how
    many times shorter than Cauchy's is its 1 % wavelength on B and C, from the computed numbers."""
    by = {c["assembly"]: c for c in data["cases"]}
    parts = []
    for name in LATTICE_CASES:
        c = by[name]
        b = best_stable(c)
        if b is None:
            parts.append(f"On {name} no stable model has a 1 % range in every judged direction.")
            continue
        m, vals = b
        rows = {row["angle_deg"]: row for row in c["models"][m]["directions"] if row["validity"] is not None}
        short = [a for a, v in vals.items() if v <= GOAL_D]
        zone = [a for a, v in vals.items() if v > GOAL_D and rows[a]["validity"][0]["whole_range"]]
        missed = [a for a in vals if a not in short and a not in zone]
        verdict = ("it reaches 3 d wherever the cell's zone extends that far" if not missed else
                   f"it does not reach 3 d along {', '.join(f'{a:g}' for a in missed)} deg")
        parts.append(f"On {name} the best stable model, {m}, follows the assembly within 1 % down to "
                     f"{wavelength_span([min(vals.values()), max(vals.values())])}: {GOAL_D:g} d or shorter in {len(short)} "
                     f"of {len(vals)} judged directions, within 1 % up to the zone boundary (longer than "
                     f"{GOAL_D:g} d) in {len(zone)}; {verdict}.")
    for name in RATIO_CASES:
        c = by[name]
        b = best_stable(c)
        cauchy = {row["angle_deg"]: row["validity"][0]["wavelength_in_diameters"]
                  for row in c["models"].get("cauchy", {}).get("directions", []) if row["validity"] is not None}
        if b is None or not cauchy:
            parts.append(f"On {name} no stable model and Cauchy both have a 1 % range to compare.")
            continue
        m, vals = b
        ratios = [cauchy[a] / v for a, v in vals.items() if cauchy.get(a) is not None]
        lo, hi = min(ratios), max(ratios)
        if lo >= GOAL_D:
            goal = f", {GOAL_D:g} times or more in every direction"
        elif hi < GOAL_D:
            goal = f", short of {GOAL_D:g} times in every direction"
        else:
            goal = f", {GOAL_D:g} times or more in {sum(x >= GOAL_D for x in ratios)} of {len(ratios)} directions"
        parts.append(f"On {name} the best stable model, {m}, reaches {wavelength_span([min(vals.values()), max(vals.values())])} "
                     f"within 1 %, {lo:.2f}-{hi:.2f} times shorter than Cauchy's 1 % wavelength per direction{goal}.")
    return {"topic": "Continua beside the assembly", "text": " ".join(parts)}


def validity_markdown(data: dict) -> str:
    """The table of validity ranges, its notes and the finding."""
    from grainmech.runtime.report.render import finding_lines

    dirs = data["directions_deg"]
    mode = (f"--quick: {len(dirs)} judged directions ({', '.join(f'{a:g}' for a in dirs)} deg) with {data['n_k']} "
            f"wave vectors each, fewer than the full reproduction's 12 with 32" if data["quick"] else
            f"{len(dirs)} judged directions every 15 deg with {data['n_k']} wave vectors each")
    lines = ["### Where each continuum follows the assembly", "",
             f"`wave_models.study` on the hexagonal lattice with central springs (`hexagonal(1, 2)`, K_s = 0) and "
             f"assemblies A, B, C (K_n = 2 K_s = {K_N} kN/mm, G = 0, d = 1 mm), up to the first Brillouin zone of "
             f"each cell; {mode}. The discrete acoustic branches are followed by their modes. Each cell: the "
             "range over the judged directions of the wavelength (mean diameters) of the last |k| within 1 % / "
             "5 % relative frequency error, and in brackets how many directions stay within it up to the zone "
             "boundary. The fitted inertia-gradient model (inertia_gradient) is fitted on the directions 7.5 + 15 j "
             "deg and judged only on the others; inertia_gradient_longwave has l^2 = -d/c from the long waves "
             "(every constant determined, none fitted); `stable`: energy (and inertia) positive in every judged "
             f"direction. This part took "
             f"{data['seconds']:.0f} s.", "",
             "| case | " + " | ".join(MODELS) + " |", "|---|" + "---|" * len(MODELS)]
    for c in data["cases"]:
        cells = []
        for m in MODELS:
            s = c["summary"].get(m)
            if s is None:
                cells.append("-")
            elif "refused" in s:
                cells.append("refused: " + s["refused"].replace("|", "/"))
            else:
                t1, t5 = s["tolerances"][:2]
                cells.append(f"{wavelength_span(t1['wavelength_range_d'])} ({t1['to_zone_boundary']}) / "
                             f"{wavelength_span(t5['wavelength_range_d'])} ({t5['to_zone_boundary']}); "
                             f"{'stable' if s['stable'] else 'unstable'}")
        lines.append(f"| {c['assembly']} | " + " | ".join(cells) + " |")
    lines += ["", *finding_lines(1, finding(data))]
    return "\n".join(lines) + "\n"


def validity_section(quick: bool = False) -> tuple[str, dict]:
    """``(markdown, data)`` of the validity part of the waves section."""
    data = validity_data(quick=quick)
    return validity_markdown(data), data


#: line style per model (as ``grainmech dispersion --plot``)
STYLES = {"cauchy": "-", "gradient": "--", "micromorphic": ":", "inertia_gradient_longwave": (0, (1, 1)),
          "inertia_gradient": "-.", "cosserat": (0, (5, 1))}


def figure_validity(data: dict):
    """A panel per case and direction of :data:`FIGURE_DIRECTIONS_DEG`: the discrete acoustic branches
    (followed by their modes) as points, every model's acoustic pair as a line, its 1 % limit marked on it;
    the legend below each panel, so that it covers no data."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(c, e) for c in data["cases"] for e in c["curves"]]
    ncol = max(1, len({e["angle_deg"] for _, e in panels}))
    nrow = -(-len(panels) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.6 * ncol, 5.4 * nrow), squeeze=False)
    flat = list(axes.ravel())
    for ax, (c, e) in zip(flat, panels):
        k = np.asarray(e["k_per_mm"], dtype=float)
        w = np.asarray(e["acoustic_omega"], dtype=float)
        for b in range(w.shape[1]):
            ax.plot(k, w[:, b], "o", ms=3, color="k", label="assembly, acoustic branches (Bloch)" if b == 0 else None)
        for j, (m, me) in enumerate(e["models"].items()):
            colour = f"C{list(STYLES).index(m) if m in STYLES else j}"
            wm = np.array([[np.nan if x is None else x for x in row] for row in me["omega"]], dtype=float)
            lim = me["limit_1pc"]
            lab = m + ("" if lim is None else f" (1 % to {lim['wavelength_in_diameters']:.3g} d)")
            for b in range(wm.shape[1]):
                ax.plot(k, np.where(wm[:, b] > 0, wm[:, b], np.nan), linestyle=STYLES.get(m, "-"), lw=1.2,
                        color=colour, label=lab if b == 0 else None)
            if lim is not None:
                ax.plot([lim["k_per_mm"]], [lim["omega_rad_s"]], "D", ms=7, mfc="none", mew=1.5, color=colour)
        ax.plot([], [], "D", ms=7, mfc="none", color="0.4", label="last |k| within 1 % (model's colour)")
        for m, s in c.get("summary", {}).items():
            if "refused" in s:
                ax.plot([], [], " ", label=f"{m}: refused (see the table)")
        ax.set_ylim(0, float(np.nanmax(w)) * 1.1)
        ax.set_xlim(0, float(k.max()))
        ax.set_xlabel("|k| [1/mm]")
        ax.set_ylabel("omega [rad/s]")
        ax.set_title(f"{c['assembly']}, direction {e['angle_deg']:g} deg", fontsize=10)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False)
    for ax in flat[len(panels):]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig
