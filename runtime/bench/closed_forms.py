"""Benchmark ``closed-forms``: generated closed forms (``generated/fourier_2d`` with the exact von Mises
harmonics of ``grainmech.derive.density``) against lambdify and against trapezoid / Gauss-Legendre
quadrature with n points and ``scipy.integrate.quad``: time for many parameter sets against the max
relative error to the 30-digit reference of :mod:`.reference`.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from grainmech.runtime import progress
from grainmech.runtime.bench.harness import machine_line, save_png, timed
from grainmech.runtime.bench.reference import max_rel_error, quad_all, quadrature_all, reference_all
from grainmech.runtime.bench.evaluators import generated_all, lambdified, random_params, write_baseline
from grainmech.derive import notation


def bench_closed_forms(quick: bool = False, log=progress.message) -> dict:
    """Time for 1e6 parameter sets (all four tensors) against max relative error.

    Generated closed forms, ``sympy.lambdify``, trapezoid and Gauss-Legendre rules of n points
    (vectorised: one BLAS product per chunk, :func:`quadrature_all`) and per-entry
    ``scipy.integrate.quad`` (timed on a few sets, extrapolated), for the isotropic density and
    von Mises densities of concentration 1, 10, 100, 1000.  The error of every method is
    measured against :func:`reference_all` on ``n_ref`` sets first; then each quadrature rule
    is timed once at 1e6 sets, and the cheapest rule of each family reaching 1e-12 is timed
    ``reps`` times (its median enters the goal).
    """
    import grainmech.generated.closed_forms_2d as iso_mod
    import grainmech.generated.fourier_2d as four_mod
    from grainmech.derive import codegen
    from grainmech.derive.density import von_mises_harmonics

    n = 10_000 if quick else 1_000_000
    n_ref = 1 if quick else 8
    n_quad = 1 if quick else 3
    # 5 repeats: at 1e6 sets the first call of a method often takes 2-4x longer (fresh pages for its
    # 1.2 GB of outputs on this VM), so the median of 3 could land on a slow call
    reps = 1 if quick else 5
    ns = (8, 32, 64) if quick else (8, 16, 24, 32, 40, 48, 56, 64, 96, 128, 192, 256, 384, 512)
    p = random_params(n, seed=1)
    t0 = np.random.default_rng(3).uniform(0.0, np.pi, n)
    p_ref = {k: v[:n_ref] for k, v in p.items()}
    lam_four = lambdified(codegen.fourier_forms(), fourier=True)
    write = timed(lambda: write_baseline(n), reps)
    res: dict = {"benchmark": "closed-forms", "quick": quick, "n_sets": n, "repeats": reps,
                 "n_reference_sets": n_ref, "quadrature_points": list(ns),
                 "error_metric": "max over reference sets and the four tensors of max|X - X_ref| / max|X_ref|",
                 "reference": "mpmath.quad at 30 digits of the moments int cos^p sin^q xi dt (breakpoints at the "
                              "peaks), times the integrands' exact monomial coefficients",
                 "parameter_sets": "random k_n, k_s, k_ns, G, l, N_p and a random orientation t0 per set "
                                   "(von Mises xi = exp(kappa cos 2(t - t0)) / (2 pi I0(kappa)))",
                 "write_baseline": write,
                 "write_baseline_note": "allocating and filling the output arrays of the four tensors (1.22 GB at 1e6 "
                                        "sets): the floor of any method that returns them",
                 "densities": {}}
    idx = np.arange(n_ref)
    densities = (("isotropic", None), ("kappa=1", 1.0), ("kappa=10", 10.0), ("kappa=100", 100.0),
                 ("kappa=1000", 1000.0))
    if quick:  # the goal's density and the isotropic one only
        densities = (densities[0], densities[2])

    def harmonics(kappa, sl):
        a, b = von_mises_harmonics(kappa, t0[sl], m=2, order=6)
        return {f"a{j}": a[:, j] for j in notation.HARMONIC_ORDERS} | {f"b{j}": b[:, j] for j in notation.HARMONIC_ORDERS}

    for label, kappa in densities:
        tic = time.perf_counter()
        ref = reference_all(p, idx, kappa, t0)
        entry: dict = {"kappa": kappa, "reference_s": time.perf_counter() - tic, "methods": []}

        if kappa is None:
            gen = lambda sl=slice(None): generated_all(iso_mod, p, sl)  # noqa: E731
            gen_label = "generated closed_forms_2d"
        else:
            def gen(sl=slice(None), kappa=kappa):
                return generated_all(four_mod, {k: v[sl] for k, v in p.items()}, **harmonics(kappa, sl))
            gen_label = "generated fourier_2d + von_mises_harmonics"
            entry["harmonics_only"] = timed(lambda: harmonics(kappa, slice(None)), reps)
        tm = timed(lambda: gen(), reps)
        err = max_rel_error(gen(slice(0, n_ref)), ref)
        entry["methods"].append({"method": "generated", "label": gen_label, "time": tm, "max_rel_error": err})

        def lam(sl=slice(None), kappa=kappa):
            m = len(t0[sl])
            h = ({k: np.zeros(m) for k in notation.HARMONIC_KEYS} if kappa is None
                 else harmonics(kappa, sl))
            return lam_four({k: v[sl] for k, v in p.items()}, h, m)
        tl = timed(lambda: lam(), 1)
        entry["methods"].append({"method": "lambdify", "label": "sympy.lambdify of the raw Fourier expressions",
                                 "time": tl, "max_rel_error": max_rel_error(lam(slice(0, n_ref)), ref)})
        # quadrature: errors on the reference sets first, then times at n sets
        errs = {(rule, k): max_rel_error(quadrature_all(rule, k, p_ref, n_ref, kappa, t0[:n_ref]), ref)
                for rule in ("trapezoid", "gauss") for k in ns}
        cheapest = {}
        for rule in ("trapezoid", "gauss"):
            ok = [k for k in ns if errs[(rule, k)] <= 1e-12]
            cheapest[rule] = min(ok) if ok else None
        for rule in ("trapezoid", "gauss"):
            for k in ns:
                r_ = reps if k == cheapest[rule] else 1
                tq = timed(lambda: quadrature_all(rule, k, p, n, kappa, t0), r_)
                entry["methods"].append({"method": rule, "n_points": k, "time": tq, "max_rel_error": errs[(rule, k)]})
        qv, qs = quad_all(p, np.arange(n_quad), kappa, t0)
        entry["methods"].append({"method": "scipy_quad", "label": "scipy.integrate.quad per entry, epsrel 1e-13",
                                 "n_sets_timed": n_quad, "timed_s": qs, "extrapolated": True,
                                 "time": {"median": qs * n / n_quad, "repeats": 1},
                                 "max_rel_error": max_rel_error(qv, {k: v[:n_quad] for k, v in ref.items()})})
        g = entry["methods"][0]
        entry["agreement_generated_vs_quad"] = max_rel_error(gen(slice(0, n_quad)), qv)
        best = None
        for mth in entry["methods"]:
            if mth["method"] in ("trapezoid", "gauss") and mth.get("n_points") == cheapest[mth["method"]]:
                if best is None or mth["time"]["median"] < best["time"]["median"]:
                    best = mth
        if best is not None:
            entry["cheapest_quadrature_at_1e-12"] = {
                "method": best["method"], "n_points": best["n_points"], "time_s": best["time"]["median"],
                "repeats": best["time"]["repeats"], "max_rel_error": best["max_rel_error"],
                "ratio_over_generated": best["time"]["median"] / g["time"]["median"],
                "ratio_over_write_baseline": best["time"]["median"] / write["median"]}
        else:
            entry["cheapest_quadrature_at_1e-12"] = None
        entry["generated_over_write_baseline"] = g["time"]["median"] / write["median"]
        entry["ratio_scipy_quad_over_generated"] = entry["methods"][-1]["time"]["median"] / g["time"]["median"]
        res["densities"][label] = entry
        cq = entry["cheapest_quadrature_at_1e-12"]
        best_txt = ("no rule reached 1e-12" if cq is None else
                    f"cheapest rule at 1e-12: {cq['method']} n={cq['n_points']}, {cq['time_s']:.3f} s "
                    f"({cq['ratio_over_generated']:.1f}x generated)")
        log(f"closed-forms {label}: generated {g['time']['median']:.3f} s, max rel. error {g['max_rel_error']:.1e}; "
            + best_txt)
    k10 = res["densities"]["kappa=10"]
    best = k10["cheapest_quadrature_at_1e-12"]
    res["goals"] = {"generated_100x_faster_than_quadrature_at_1e-12_kappa10": {
        "scipy_quad": {"ratio": k10["ratio_scipy_quad_over_generated"],
                       "pass": k10["ratio_scipy_quad_over_generated"] >= 100,
                       "max_rel_error": k10["methods"][-1]["max_rel_error"]},
        "vectorised_quadrature": None if best is None else {
            "ratio": best["ratio_over_generated"], "pass": best["ratio_over_generated"] >= 100,
            "method": f"{best['method']} n={best['n_points']}",
            "upper_bound_of_any_method_returning_the_tensors": best["ratio_over_write_baseline"],
            "note": "the ratio that a method costing only the output writes would reach against this rule; "
                    "below 100, the goal cannot be met against a BLAS-vectorised fixed rule by any code that "
                    "returns the four tensors"},
        "generated_max_rel_error": k10["methods"][0]["max_rel_error"]}}
    return res


def plot_closed_forms(res: dict, path: Path, plt) -> Path:
    dens = res["densities"]
    fig, axes = plt.subplots(1, len(dens), figsize=(4.2 * len(dens), 4), sharey=True)
    for ax, (label, e) in zip(np.atleast_1d(axes), dens.items()):
        for rule, mk in (("trapezoid", "o-"), ("gauss", "s-")):
            pts = [(m["max_rel_error"], m["time"]["median"], m["n_points"]) for m in e["methods"] if m["method"] == rule]
            x = [max(a, 1e-17) for a, _, _ in pts]
            ax.plot(x, [b for _, b, _ in pts], mk, ms=3, label=rule)
            for a, b, c in pts[::2]:
                ax.annotate(str(c), (max(a, 1e-17), b), fontsize=6)
        for m, mk in (("generated", "*"), ("lambdify", "^"), ("scipy_quad", "x")):
            for r in (r for r in e["methods"] if r["method"] == m):
                ax.plot(max(r["max_rel_error"], 1e-17), r["time"]["median"], mk, ms=10, label=m)
        ax.axvline(1e-12, color="grey", lw=0.5)
        ax.set_xscale("log"); ax.set_yscale("log"); ax.set_title(label); ax.set_xlabel("max relative error")
    np.atleast_1d(axes)[0].set_ylabel(f"seconds for {res['n_sets']:.0e} sets (4 tensors)")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.suptitle(machine_line(res) + "   (scipy_quad extrapolated from a subsample)", fontsize=8)
    out = save_png(fig, path)
    plt.close(fig)
    return out
