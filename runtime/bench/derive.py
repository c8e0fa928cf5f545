"""Benchmark ``derive``: the exact derivation of eqs. (29)-(31) + code generation (a fresh process per
repeat, so no ``lru_cache`` is warm) against the same entries done with ``sympy.integrate`` over t;
and the generated functions for many parameter sets against ``sympy.lambdify`` of the raw
expressions, per-entry ``scipy.integrate.quad`` and the time to merely write outputs of the same
shapes.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from grainmech.runtime import progress
from grainmech.runtime.bench.harness import machine_line, run_child, save_png, timed
from grainmech.runtime.bench.reference import SHAPES, independent_integrands, max_rel_error, quad_all
from grainmech.runtime.bench.evaluators import chunked_generated, generated_all, lambdified, random_params, write_baseline
from grainmech.derive import notation


def many_parameter_density(n_params: int) -> str:
    """A user density with ``n_params`` free parameters (issue goal: 40 in under 10 s): a trigonometric
    polynomial of ``n_params / 2`` phase-shifted terms ``c_i cos(m_i t - p_i)``, m_i = 1..6, small enough
    to stay non-negative."""
    terms = " + ".join(f"c{i}*cos({i % 6 + 1}*t - p{i})" for i in range(n_params // 2))
    return f"(1 + ({terms})/1000)/(2*pi)"


def _child_derive(which: str) -> dict:
    t0 = time.perf_counter()
    import jinja2  # noqa: F401
    import sympy  # noqa: F401
    t1 = time.perf_counter()
    from grainmech.derive import codegen
    t2 = time.perf_counter()
    if which.startswith("params:"):
        spec = codegen.density_spec(many_parameter_density(int(which.split(":")[1])), "many",
                                    "grainmech bench derive")
    else:
        spec = codegen.isotropic_spec() if which == "isotropic" else codegen.fourier_spec()
    t3 = time.perf_counter()
    text = codegen.render(spec)
    t4 = time.perf_counter()
    return {"import_sympy_jinja2_s": t1 - t0, "import_derive_s": t2 - t1, "derive_s": t3 - t2, "render_s": t4 - t3,
            "derive_render_s": t4 - t2, "lines": len(text.splitlines())}


def _child_integrate(which: str, max_entries: int | None, seed: int = 0, expand: bool = True) -> dict:
    """sympy.integrate over t of every (or a sample of) full-index entry, timed, checked against derive."""
    import random

    import sympy as sp

    from grainmech.derive import codegen
    from grainmech.derive.average import HARMONIC_SYMBOLS

    t, entries = independent_integrands()
    xi = 1 / (2 * sp.pi)
    if which == "fourier":
        xi = xi * (1 + sum(HARMONIC_SYMBOLS[m][0] * sp.cos(m * t) + HARMONIC_SYMBOLS[m][1] * sp.sin(m * t)
                           for m in (2, 4, 6)))
    keys = list(entries)
    nonzero = [k for k in keys if entries[k] != 0]
    sample = keys
    if max_entries is not None and max_entries < len(nonzero):
        # a spread over the three tensors, deterministic
        rng = random.Random(seed)
        per = {name: [k for k in keys if k[0] == name and entries[k] != 0] for name in ("C", "A_g", "A_u")}
        sample = []
        while len(sample) < max_entries:
            for name in ("C", "A_g", "A_u"):
                if len(sample) < max_entries and per[name]:
                    sample.append(per[name].pop(rng.randrange(len(per[name]))))
    forms = codegen.isotropic_forms() if which == "isotropic" else codegen.fourier_forms()
    table = {"C": forms.C_tensor, "A_g": forms.A_g_tensor, "A_u": forms.A_u_tensor}
    times, mismatches = [], 0
    syms = sorted(set().union(*(sp.sympify(e).free_symbols for e in entries.values())) - {t}, key=str)
    syms += [s for m in (2, 4, 6) for s in HARMONIC_SYMBOLS[m]]
    rng = random.Random(1)
    point = {s: sp.Rational(rng.randint(1, 97), rng.randint(1, 13)) for s in syms}
    for key in sample:
        f = sp.expand(entries[key] * xi) if expand else entries[key] * xi
        t0 = time.perf_counter()
        val = sp.integrate(f, (t, 0, 2 * sp.pi))
        times.append(time.perf_counter() - t0)
        expected = sp.sympify(table[key[0]][key[1]])
        if sp.nsimplify(sp.simplify((val - expected).subs(point))) != 0:
            mismatches += 1
    total = float(sum(times))
    sampled = len(sample) < len(keys)
    return {"which": which, "expand": expand, "n_entries_total": len(keys), "n_entries_nonzero": len(nonzero),
            "n_entries_timed": len(sample),
            "timed_s": total, "extrapolated_total_s": total * len(nonzero) / max(1, len(sample)) if sampled else total,
            "extrapolated": sampled, "mismatches_vs_derive": mismatches,
            "note": ("integrand expanded, then " if expand else "integrand as written (not expanded), ")
                    + "sympy.integrate(f, (t, 0, 2*pi)) per full-index entry (16 of C, 64 of A^g, 64 of A^u: the "
                    "entries the derivation produces); a sample is drawn from the nonzero entries and scaled to "
                    "their number (zero integrands cost nothing)"}


def bench_derive(quick: bool = False, log=progress.message) -> dict:
    import sympy

    from grainmech.derive import codegen

    reps = 1 if quick else 3
    res: dict = {"benchmark": "derive", "quick": quick}
    # (a) derivation + code generation, fresh process each repeat (no warm lru_cache)
    for which in ("isotropic", "fourier"):
        runs = [run_child({"kind": "derive", "which": which}, timeout=600) for _ in range(reps)]
        ok = [r for r in runs if "error" not in r]
        if not ok:
            res[f"derive_{which}"] = {"error": runs[0].get("error")}
            continue
        res[f"derive_{which}"] = {
            "repeats": len(ok),
            **{f"{k}_median": float(np.median([r[k] for r in ok]))
               for k in ("import_sympy_jinja2_s", "import_derive_s", "derive_s", "render_s", "derive_render_s")},
            "fresh_process_total_median_s": float(np.median([r["import_sympy_jinja2_s"] + r["import_derive_s"]
                                                             + r["derive_render_s"] for r in ok])),
        }
        log(f"derive {which}: derive+render {res[f'derive_{which}']['derive_render_s_median']:.3f} s")
    # (a') a user density with many free parameters (derivation time must not grow with their number)
    for n_params in (10, 40):
        runs = [run_child({"kind": "derive", "which": f"params:{n_params}"}, timeout=600) for _ in range(reps)]
        ok = [r for r in runs if "error" not in r]
        res[f"derive_user_{n_params}_params"] = ({"error": runs[0].get("error")} if not ok else {
            "repeats": len(ok), "derive_render_s_median": float(np.median([r["derive_render_s"] for r in ok]))})
    # (b) sympy.integrate of the same entries (fresh process; a sample, extrapolated, where stated)
    iso_entries = 6 if quick else None
    res["sympy_integrate_isotropic"] = run_child({"kind": "integrate", "which": "isotropic",
                                                  "max_entries": iso_entries}, timeout=3000)
    res["sympy_integrate_isotropic_as_written"] = run_child({"kind": "integrate", "which": "isotropic",
                                                             "max_entries": 3 if quick else None, "expand": False},
                                                            timeout=3000)
    if quick:
        res["sympy_integrate_fourier"] = {"skipped": "not run with --quick (about 20-40 s per entry)"}
    else:
        res["sympy_integrate_fourier"] = run_child({"kind": "integrate", "which": "fourier", "max_entries": 3},
                                                   timeout=3000)
    for which, key in (("isotropic", "isotropic"), ("fourier", "fourier"), ("isotropic", "isotropic_as_written")):
        d, s = res.get(f"derive_{which}", {}), res.get(f"sympy_integrate_{key}", {})
        if "derive_render_s_median" in d and "extrapolated_total_s" in s:
            s["ratio_sympy_integrate_over_derive_render"] = s["extrapolated_total_s"] / d["derive_render_s_median"]
    # (c) the generated functions for many parameter sets
    import grainmech.generated.closed_forms_2d as iso_mod
    import grainmech.generated.fourier_2d as four_mod

    n = 20_000 if quick else 1_000_000
    r_eval = 2 if quick else 5
    p = random_params(n, seed=0)
    rng = np.random.default_rng(7)
    harm = {h: rng.uniform(-0.15, 0.15, n) for h in notation.HARMONIC_KEYS}
    ev: dict = {"n_sets": n, "repeats": r_eval, "tensors": list(SHAPES),
                "output_bytes": int(n * sum(np.prod(s) for s in SHAPES.values()) * 8)}
    ev["write_baseline"] = timed(lambda: write_baseline(n), r_eval)
    ev["generated_isotropic"] = timed(lambda: generated_all(iso_mod, p), r_eval)
    ev["generated_fourier"] = timed(lambda: generated_all(four_mod, p, **harm), r_eval)
    ev["generated_isotropic_chunked_8192"] = timed(lambda: chunked_generated(iso_mod, p, n), r_eval)
    ev["generated_fourier_chunked_8192"] = timed(lambda: chunked_generated(four_mod, p, n, **harm), r_eval)
    lam_iso = lambdified(codegen.isotropic_forms(), fourier=False)
    lam_four = lambdified(codegen.fourier_forms(), fourier=True)
    ev["lambdify_isotropic"] = timed(lambda: lam_iso(p, {}, n), max(1, r_eval // 2))
    ev["lambdify_fourier"] = timed(lambda: lam_four(p, harm, n), max(1, r_eval // 2))
    n_quad = 1 if quick else 8
    idx = np.arange(n_quad)
    qv, qs = quad_all(p, idx, None, np.zeros(n))
    ev["quad_isotropic"] = {"n_sets_timed": n_quad, "entries_per_set": int(sum(np.prod(s) for s in SHAPES.values())),
                            "timed_s": qs, "extrapolated_s": qs * n / n_quad, "extrapolated": True,
                            "note": "scipy.integrate.quad per matrix entry (epsrel 1e-13), timed on a subsample of "
                                    "parameter sets and scaled linearly to n_sets"}
    gv = generated_all(iso_mod, p, slice(0, n_quad))
    lv = lam_iso({k: v[:n_quad] for k, v in p.items()}, {}, n_quad)
    ev["agreement_generated_vs_quad"] = max_rel_error(gv, qv)
    ev["agreement_lambdify_vs_generated"] = max_rel_error(lv, gv)
    base = ev["write_baseline"]["median"]
    ev["ratios"] = {
        "generated_isotropic_over_write": ev["generated_isotropic"]["median"] / base,
        "generated_fourier_over_write": ev["generated_fourier"]["median"] / base,
        "generated_isotropic_chunked_over_write": ev["generated_isotropic_chunked_8192"]["median"] / base,
        "lambdify_isotropic_over_generated": ev["lambdify_isotropic"]["median"] / ev["generated_isotropic"]["median"],
        "lambdify_fourier_over_generated": ev["lambdify_fourier"]["median"] / ev["generated_fourier"]["median"],
        "quad_over_generated_isotropic": ev["quad_isotropic"]["extrapolated_s"] / ev["generated_isotropic"]["median"],
    }
    res["evaluation"] = ev
    log(f"derive: generated iso {ev['generated_isotropic']['median']:.3f} s for {n} sets; "
        f"write {base:.3f} s; ratio {ev['ratios']['generated_isotropic_over_write']:.2f}")
    # goals
    d_iso, s_iso = res.get("derive_isotropic", {}), res.get("sympy_integrate_isotropic", {})
    goals = {}
    if "derive_render_s_median" in d_iso:
        goals["isotropic_derive_codegen_under_1s"] = {
            "value_s": d_iso["derive_render_s_median"], "pass": d_iso["derive_render_s_median"] < 1.0,
            "note": "derivation + rendering in a fresh process, sympy/jinja2 import excluded "
                    f"(import adds {d_iso['import_sympy_jinja2_s_median']:.2f} s)"}
    if "ratio_sympy_integrate_over_derive_render" in s_iso:
        goals["isotropic_50x_faster_than_sympy_integrate"] = {
            "ratio": s_iso["ratio_sympy_integrate_over_derive_render"],
            "pass": s_iso["ratio_sympy_integrate_over_derive_render"] >= 50,
            "extrapolated": s_iso.get("extrapolated", False),
            "baseline": "sympy.integrate of the expanded integrands (the faster way to call it)",
            "ratio_vs_unexpanded_integrands": res.get("sympy_integrate_isotropic_as_written", {}).get(
                "ratio_sympy_integrate_over_derive_render")}
    d40 = res.get("derive_user_40_params", {})
    if "derive_render_s_median" in d40:
        goals["user_density_40_parameters_under_10s"] = {
            "value_s": d40["derive_render_s_median"], "pass": d40["derive_render_s_median"] < 10.0,
            "value_s_10_parameters": res.get("derive_user_10_params", {}).get("derive_render_s_median"),
            "note": "density_spec + render of many_parameter_density(40) in a fresh process, imports excluded"}
    goals["four_tensors_within_3x_of_writing_outputs"] = {
        "ratio": ev["ratios"]["generated_isotropic_over_write"],
        "pass": ev["ratios"]["generated_isotropic_over_write"] <= 3.0,
        "ratio_fourier": ev["ratios"]["generated_fourier_over_write"],
        "ratio_chunked": ev["ratios"]["generated_isotropic_chunked_over_write"], "n_sets": n}
    res["goals"] = goals
    res["sympy"] = sympy.__version__
    return res


def plot_derive(res: dict, path: Path, plt) -> Path:
    ev = res["evaluation"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    labels, vals = [], []
    for which in ("isotropic", "fourier"):
        d, s = res.get(f"derive_{which}", {}), res.get(f"sympy_integrate_{which}", {})
        if "derive_render_s_median" in d:
            labels.append(f"{which}\nderive+codegen"); vals.append(d["derive_render_s_median"])
        if "extrapolated_total_s" in s:
            labels.append(f"{which}\nsympy.integrate" + ("*" if s.get("extrapolated") else ""))
            vals.append(s["extrapolated_total_s"])
    ax[0].bar(range(len(vals)), vals, color=["C0", "C3"] * 2)
    ax[0].set_xticks(range(len(vals)), labels, fontsize=8)
    ax[0].set_yscale("log"); ax[0].set_ylabel("seconds"); ax[0].set_title("derivation (* extrapolated)")
    items = [("write outputs", ev["write_baseline"]["median"]),
             ("generated iso", ev["generated_isotropic"]["median"]),
             ("generated iso\nchunked", ev["generated_isotropic_chunked_8192"]["median"]),
             ("generated fourier", ev["generated_fourier"]["median"]),
             ("lambdify iso", ev["lambdify_isotropic"]["median"]),
             ("lambdify fourier", ev["lambdify_fourier"]["median"]),
             ("quad iso*", ev["quad_isotropic"]["extrapolated_s"])]
    ax[1].bar(range(len(items)), [v for _, v in items], color="C0")
    ax[1].set_xticks(range(len(items)), [k for k, _ in items], fontsize=7, rotation=30)
    ax[1].set_yscale("log"); ax[1].set_ylabel("seconds")
    ax[1].set_title(f"C_M, C_m, A_g, A_u for {ev['n_sets']:.0e} parameter sets")
    fig.suptitle(machine_line(res))
    out = save_png(fig, path)
    plt.close(fig)
    return out
