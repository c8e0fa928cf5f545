"""The verdict of a disorder-scaling study (issue #26, item 3): is the gradient constant a material constant?

One verdict per group of an ensemble's laws (:func:`grainmech.runtime.ensembles.run.laws_table`: one
setting of the swept keys other than N, e.g. one distance from jamming), from the verdicts of the size
laws of :mod:`grainmech.runtime.ensembles.laws`, in the ensemble's dimension D:

* ``gradient_constant``: ``"converges"`` when the size law of every long-wave ``d`` converges (its verdict
  is ``converges``, or ``power`` with the exponent's interval below 0); ``"does not converge"`` when one of
  them follows a law without a limit over the sizes (``log``, whose slope then excludes 0, or ``power``
  with the exponent's interval above 0); ``"undecided"`` otherwise (the sizes reject a constant without
  resolving a law, or tell nothing);
* ``speeds``: the same for the long-wave ``c``, which Cauchy's continuum needs;
* ``description``: what the study offers as the material's description when ``d`` is not a constant of
  it: per polarisation of the largest cell, the spectral peaks ``omega(k)`` with their widths
  ``gamma(k)`` and the phase speed ``omega / k``, up to the largest wave number measured there (a
  frequency-dependent speed and damping, not a ``k^4`` coefficient);
* ``continua``: which continua of docs/dispersion.md stay meaningful: those built on ``C^M`` and ``c``
  alone (Cauchy) when the speeds converge; those whose constants include ``d`` (the strain gradient with
  the long-wave ``A``, the inertia gradient, the relaxed micromorphic model fitted to ``d``) only when the
  gradient constant converges, else they describe the cell at the size measured, not the material.

Decision: a power law that tends to a limit (``p``'s interval below 0) is a converging ``d``, with the
limit its ``a``; the verdict then names it ``"converges"`` with the limit in the words.  Pure functions of
the laws' documents (no numpy): the ensemble report and the record (``tools/disorder_scaling.py``) call
the same :func:`study_verdict`.
"""

from __future__ import annotations

def _quantity_state(r: dict) -> str:
    """"converges", "does not converge" or "undecided" for one size-law document (``SizeLaws.to_dict``, or a
    skipped one), from its verdict and, for a power law, the interval of its exponent."""
    if "skipped" in r:
        return "undecided"
    if r["verdict"] == "converges":
        return "converges"
    if r["verdict"] == "log":
        return "does not converge"        # preferred with a slope whose interval excludes 0 (laws.size_verdict)
    if r["verdict"] == "power":
        p = r["fits"]["power"]["params"]["p"]
        if p["ci_high"] is not None and p["ci_high"] < 0:
            return "converges"
        if p["ci_low"] is not None and p["ci_low"] > 0:
            return "does not converge"
    return "undecided"


def _combine(states: list[str]) -> str:
    if not states:
        return "undecided"
    if "does not converge" in states:
        return "does not converge"
    return "converges" if all(s == "converges" for s in states) else "undecided"


def _spectral_rows(point: dict) -> list[dict]:
    """Per polarisation and requested ``|k|`` of one point: ``k``, ``omega``, ``gamma``, ``speed`` (omega / k)
    and the cell's mode spacing as the seeds' means, and ``resolved``: the width exceeds the mode spacing
    (below it a width is a plane wave split over a few modes, not a damping: the rule of
    :func:`grainmech.runtime.ensembles.run.damping_data`); sorted by polarisation and ``k``."""
    st = point["statistics"]
    rows = []
    for q, s in st.items():
        if not q.startswith("spectral:omega_") or q.startswith("spectral:omega_error_"):
            continue
        pol, tag = q[len("spectral:omega_"):].rsplit("_k", 1)
        k = st.get(f"spectral:k_{pol}_k{tag}", {}).get("mean")
        g = st.get(f"spectral:gamma_{pol}_k{tag}", {}).get("mean")
        if k is None or g is None or not k > 0:
            continue
        spacing = st.get(f"spectral:mode_spacing_{pol}_k{tag}", {}).get("mean")
        rows.append({"polarisation": pol, "k": k, "omega": s["mean"], "omega_sem": s["sem"], "gamma": g,
                     "speed_mm_per_s": s["mean"] / k, "mode_spacing": spacing,
                     "resolved": spacing is not None and g > spacing})
    return sorted(rows, key=lambda r: (r["polarisation"], r["k"]))


def study_verdict(group: dict, points: list[dict], dim: int) -> dict:
    """The verdict of one laws group (module docstring); ``points`` are the ensemble's points (for the
    spectral peaks of the largest cell of the group)."""
    d = {q: _quantity_state(r) for q, r in group["d"].items() if q.startswith("long_wave:d_")}
    c = {q: _quantity_state(r) for q, r in group["d"].items() if q.startswith("long_wave:c_")}
    gradient, speeds = _combine(list(d.values())), _combine(list(c.values()))
    largest = max(group["sizes"]) if group["sizes"] else None
    mine = [p for p in points if p["values"].get("assembly.n_grains") == largest
            and all(p["values"].get(k) == v for k, v in group["values"].items())]
    spectral = _spectral_rows(mine[0]) if mine else []
    continua = {"cauchy": "meaningful" if speeds == "converges" else
                ("not established: the long-wave speeds do not settle over these sizes" if speeds != "undecided"
                 else "not established: the speeds' size laws are undecided"),
                "with_d": ("meaningful: d converges" if gradient == "converges" else
                           "the cell at the size measured, not the material: d " + gradient)}
    return {"dim": dim, "values": group["values"], "sizes": group["sizes"], "gradient_constant": gradient,
            "quantities": d, "speeds": speeds, "speed_quantities": c,
            "description": {"n_grains": largest, "spectral": spectral}, "continua": continua}


def _num(x: float) -> str:
    return f"{x:.4g}"


def verdict_markdown(v: dict) -> list[str]:
    """The verdict block of the ensemble report for one :func:`study_verdict`."""
    rest = ", ".join(f"{k} = {val}" for k, val in v["values"].items()) or "all"
    out = [f"### Verdict ({v['dim']}-D, {rest})", "",
           f"- **The gradient constant {v['gradient_constant']}** over N = "
           f"{', '.join(map(str, v['sizes']))}: " + "; ".join(f"{q} {s}" for q, s in v["quantities"].items()) + ".",
           (f"- The long-wave speeds: {v['speeds']} ("
            + "; ".join(f"{q} {s}" for q, s in v["speed_quantities"].items()) + ")."
            if v["speed_quantities"] else "- The long-wave speeds: not in this study."),
           f"- Continua: Cauchy (C^M, c) {v['continua']['cauchy']}; those whose constants include d (strain "
           f"gradient with the long-wave A, inertia gradient, relaxed micromorphic): {v['continua']['with_d']}."]
    rows = v["description"]["spectral"]
    if v["gradient_constant"] != "converges" and rows:
        out += [f"- What remains as the material's description: the spectral peaks and widths of the largest cell "
                f"(N = {v['description']['n_grains']}), mean over its seeds, up to |k| = "
                f"{_num(max(r['k'] for r in rows))} 1/mm:", "",
                "| polarisation | k (1/mm) | omega (rad/s) | omega / k (mm/s) | gamma (rad/s) | mode spacing (rad/s) "
                "| gamma a damping (above the spacing) |", "|---|---|---|---|---|---|---|"]
        out += [f"| {r['polarisation']} | {_num(r['k'])} | {_num(r['omega'])} | {_num(r['speed_mm_per_s'])} | "
                f"{_num(r['gamma'])} | {'-' if r['mode_spacing'] is None else _num(r['mode_spacing'])} | "
                f"{'yes' if r['resolved'] else 'no'} |" for r in rows]
    elif v["gradient_constant"] != "converges":
        out.append("- No spectral functions were computed in this study, so no frequency-dependent description "
                   "is offered ([ensemble.spectral]).")
    return out + [""]
