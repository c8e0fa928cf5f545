"""Benchmark ``solvers``: the condensed system ``K_ff`` of the paper's boundary mode with its 15
right-hand sides (3 + 4 + 8 load parameters), on the identify benchmark's packings: the runtime's
``Factor`` once for all cases against the same factorisation made anew per load case (the paper's
route) and against plain ``spsolve`` per case, SuperLU with MMD_AT_PLUS_A against COLAMD, CHOLMOD
(scikit-sparse, optional) and CG with a smoothed-aggregation AMG preconditioner (pyamg, optional);
time against residual.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from grainmech.runtime import progress
from grainmech.runtime.bench.harness import K_N, K_S, fit_exponent, machine_line, blas_info, run_child, save_png
from grainmech.runtime.bench.assemblies import BENCH_OVERLAP, BENCH_SEED, TRI_SIZES, assembly_for, cached_packing
from grainmech.derive import notation


def condensed_system(n: int, cache_dir: str | None = None):
    """``K_ff`` [nf, nf], the 15 right-hand sides ``X`` [nf, 15] of the paper mode (C^M, C^m, A) and the
    rigid-body modes ``R`` [nf, 3] of the free DOFs, on the cached tridisperse packing of ``n`` grains."""
    from grainmech.runtime.mechanics import experiments as ex
    from grainmech.runtime.mechanics.contacts import find_contacts
    from grainmech.runtime.mechanics.stiffness import contact_stiffness

    a = assembly_for("tridisperse", n, cache_dir)
    c = find_contacts(a.centres, a.radii, a.cell)
    k = contact_stiffness(c.n_contacts, K_N, K_S)
    system = ex.build_system(a.centres, a.radii, a.area, c, k, boundary=a.boundary, anchor_branch=a.anchor_branch)
    cols, free = [], None
    for tensor in notation.TENSORS:
        e = ex.make_experiment(system, tensor, "paper")
        f = system.dofs[~e.prescribed]
        if free is None:
            free = f
        elif not np.array_equal(f, free):
            raise AssertionError("the paper mode's three experiments share one DOF partition")
        Q = system.B @ e.P + e.T
        cols.append((system.B.T @ (system.D @ Q))[free])
    K = system.S[free][:, free].tocsc()
    # near-null space for smoothed aggregation: translations x, y and the rigid rotation
    # (u = w e_z x x, w), the modes of a free elastic body; with pyamg's default (constants only)
    # CG needed 77-126 iterations per load case. They are cg.rigid_aggregates with one box holding every
    # grain: the same span, orthonormal, the rotation about the centroid (pyamg fits the candidates per
    # aggregate, so only their span enters its tentative prolongator)
    from grainmech.runtime.mechanics.cg import rigid_aggregates

    R = rigid_aggregates(system.centres, free, system.dof_per_grain, grains_per_aggregate=system.n_grains).toarray()
    return a, K, np.concatenate(cols, axis=1), R


def _residual(K, x, b) -> float:
    r = K @ x - b
    return float(np.max(np.linalg.norm(r, axis=0) / np.maximum(np.linalg.norm(b, axis=0), 1e-300)))


def _child_solver(n: int, method: str, max_cases: int | None = None, cache_dir: str | None = None) -> dict:
    t0 = time.perf_counter()
    a, K, X, R = condensed_system(n, cache_dir)
    out = {"n_grains": int(a.n_grains), "n_free_dofs": int(K.shape[0]), "nnz": int(K.nnz), "n_rhs": int(X.shape[1]),
           "build_s": time.perf_counter() - t0, "method": method}
    import scipy.sparse as sp
    import scipy.sparse.linalg as sla

    from grainmech.runtime.mechanics.experiments import Factor

    if method in ("factor_once", "cholmod"):
        # the runtime's own path: Jacobi scaling, SuperLU (MMD_AT_PLUS_A, SymmetricMode, diagonal pivots)
        # or CHOLMOD, one factorisation, all right-hand sides in one solve
        t1 = time.perf_counter()
        f = Factor(K, solver="splu" if method == "factor_once" else "cholmod")
        t2 = time.perf_counter()
        x = f.solve(X)
        t3 = time.perf_counter()
        out.update(factor_s=t2 - t1, solve_s=t3 - t2, total_s=t3 - t1, residual=_residual(K, x, X),
                   solver=f.solver, note="grainmech.runtime.mechanics.experiments.Factor")
        if method == "factor_once":
            out["fill_nnz"] = int(f.fill_nnz)
        else:
            out["blas"] = blas_info()
    elif method == "factor_per_case":
        # the same factorisation made anew for every load case (the paper's one experiment per case)
        cases = X.shape[1] if max_cases is None else min(max_cases, X.shape[1])
        t1 = time.perf_counter()
        xs = [Factor(K, solver="splu").solve(X[:, j]) for j in range(cases)]
        t2 = time.perf_counter()
        per = (t2 - t1) / cases
        out.update(cases_timed=cases, per_case_s=per, total_s=per * X.shape[1], extrapolated=cases < X.shape[1],
                   energy_method_52_cases_s=per * 52, residual=_residual(K, np.stack(xs, 1), X[:, :cases]),
                   note="grainmech.runtime.mechanics.experiments.Factor(solver='splu') re-made for each load case")
    elif method == "splu_colamd":
        # the runtime's SuperLU call with SuperLU's default column ordering instead of MMD_AT_PLUS_A
        d = 1.0 / np.sqrt(K.diagonal())
        Ks = (sp.diags(d) @ K @ sp.diags(d)).tocsc()
        t1 = time.perf_counter()
        lu = sla.splu(Ks, permc_spec="COLAMD", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        t2 = time.perf_counter()
        x = d[:, None] * lu.solve(d[:, None] * X)
        t3 = time.perf_counter()
        out.update(factor_s=t2 - t1, solve_s=t3 - t2, total_s=t3 - t1, permc_spec="COLAMD",
                   fill_nnz=int(lu.L.nnz + lu.U.nnz), residual=_residual(K, x, X))
    elif method == "pyamg_cg":
        import pyamg

        t1 = time.perf_counter()
        ml = pyamg.smoothed_aggregation_solver(K.tocsr(), B=R, symmetry="symmetric")
        t2 = time.perf_counter()
        xs, its = [], []
        for j in range(X.shape[1]):
            resid: list = []
            xs.append(ml.solve(X[:, j], tol=1e-10, accel="cg", maxiter=2000, residuals=resid))
            its.append(len(resid))
        t3 = time.perf_counter()
        x = np.stack(xs, axis=1)
        out.update(setup_s=t2 - t1, solve_s=t3 - t2, total_s=t3 - t1, iterations=its, residual=_residual(K, x, X),
                   tol=1e-10, levels=len(ml.levels))
    elif method == "spsolve_per_case":
        cases = X.shape[1] if max_cases is None else min(max_cases, X.shape[1])
        t1 = time.perf_counter()
        xs = [sla.spsolve(K, X[:, j]) for j in range(cases)]
        t2 = time.perf_counter()
        per = (t2 - t1) / cases
        out.update(cases_timed=cases, per_case_s=per, total_s=per * X.shape[1], extrapolated=cases < X.shape[1],
                   energy_method_52_cases_s=per * 52,
                   residual=_residual(K, np.stack(xs, 1), X[:, :cases]),
                   note="scipy.sparse.linalg.spsolve (SuperLU, default COLAMD) re-factoring for each load case")
    else:
        raise ValueError(f"unknown method {method!r}")
    return out


def bench_solvers(quick: bool = False, max_grains: int | None = None, out_dir: Path | None = None,
                  log=progress.message) -> dict:
    from grainmech.runtime.mechanics.experiments import cholmod_available

    cache = Path(out_dir) / "cache" if out_dir else None
    if cache:
        cache.mkdir(parents=True, exist_ok=True)
    cap = max_grains if max_grains else (300 if quick else 100_000)
    sizes = [s for s in ((288,) if quick else TRI_SIZES) if s <= cap]
    for n in sizes:  # packings built (or loaded) before any timed child
        cached_packing(n, cache, log)
    methods = ["factor_once", "factor_per_case", "splu_colamd", "spsolve_per_case"]
    have = {"cholmod": cholmod_available(), "pyamg": True}
    try:
        import pyamg  # noqa: F401
    except ImportError:
        have["pyamg"] = False
    if have["cholmod"]:
        methods.append("cholmod")
    if have["pyamg"]:
        methods.append("pyamg_cg")
    res: dict = {"benchmark": "solvers", "quick": quick, "available": have, "methods": methods,
                 "problem": "K_ff of the paper boundary mode (boundary grains + immediate neighbours prescribed) and "
                            "its 15 right-hand sides (C^M 3, C^m 4, A 8) on the identify benchmark's tridisperse packings "
                            f"(seed {BENCH_SEED}, overlap {BENCH_OVERLAP:g}), K_n = 2 K_s = 17.5 kN/mm; one fresh "
                            "process per (size, method); pyamg: smoothed aggregation with the three rigid-body "
                            "modes as near-null space, CG to rtol 1e-10",
                 "rows": []}
    # progress in grains solved per method (time grows about linearly in N: docs/benchmarks.md)
    with progress.task("bench solvers", total=sum(sizes) * len(methods)) as job:
        for n in sizes:
            for m in methods:
                task = {"kind": "solver", "n": n, "method": m, "cache_dir": str(cache) if cache else None}
                if m == "spsolve_per_case" and n > 5000:
                    task["max_cases"] = 2 if n < 50000 else 1  # minutes per case at 1e5 grains
                if m == "factor_per_case" and n > 5000:
                    task["max_cases"] = 3
                r = run_child(task, timeout=3000)
                res["rows"].append(r)
                job.advance(n, note=f"solvers N={n} {m}: " + (r["error"] if "error" in r else
                                                             f"{r['total_s']:.2f} s, residual {r['residual']:.1e}, "
                                                             f"{r['peak_rss_mb']:.0f} MB"))
    ok = [r for r in res["rows"] if "error" not in r]
    res["ratios"] = []
    pairs = {  # name: (slower, faster) -- each a ratio of total seconds measured in this run
        "per_case_over_factor_once": ("factor_per_case", "factor_once"),
        "naive_spsolve_per_case_over_factor_once": ("spsolve_per_case", "factor_once"),
        "colamd_over_mmd": ("splu_colamd", "factor_once"),
        "splu_over_cholmod": ("factor_once", "cholmod"),
        "pyamg_cg_over_factor_once": ("pyamg_cg", "factor_once"),
    }
    for n in sizes:
        by = {r["method"]: r for r in ok if r.get("n_grains") == n}
        row = {"n_grains": n}
        for key, (slow, fast) in pairs.items():
            if slow in by and fast in by:
                row[key] = by[slow]["total_s"] / by[fast]["total_s"]
        row["extrapolated"] = [m for m in ("factor_per_case", "spsolve_per_case") if by.get(m, {}).get("extrapolated")]
        res["ratios"].append(row)
    for m in methods:
        pts = [(r["n_grains"], r["total_s"]) for r in ok if r["method"] == m]
        if pts:
            res.setdefault("fits", {})[m] = fit_exponent([a for a, _ in pts], [b for _, b in pts])
    big = [r for r in res["ratios"] if "per_case_over_factor_once" in r]
    res["goals"] = {}
    if big:
        top = big[-1]
        res["goals"]["factor_once_10x_faster_than_per_case"] = {
            "n_grains": top["n_grains"], "ratio": top["per_case_over_factor_once"],
            "comparison": "grainmech.runtime.mechanics.experiments.Factor(solver='splu') once + 15 solves vs the same factorisation "
                          "made anew for each of the 15 load cases (the paper's one experiment per case)",
            "naive_spsolve_ratio": top.get("naive_spsolve_per_case_over_factor_once"),
            "extrapolated": top["extrapolated"],
            "all_ratios": {str(r["n_grains"]): r["per_case_over_factor_once"] for r in big},
            "pass": top["per_case_over_factor_once"] >= 10}
    return res


def plot_solvers(res: dict, path: Path, plt) -> Path:
    ok = [r for r in res["rows"] if "error" not in r]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for j, m in enumerate(res["methods"]):
        pts = sorted((r["n_grains"], r["total_s"], r["residual"]) for r in ok if r["method"] == m)
        if not pts:
            continue
        ax[0].plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=3, label=m, color=f"C{j}")
        ax[1].plot([max(p[2], 1e-17) for p in pts], [p[1] for p in pts], "o", label=m, color=f"C{j}")
    for a in ax:
        a.set_yscale("log")
    ax[0].set_xscale("log"); ax[0].set_xlabel("grains"); ax[0].set_ylabel("seconds, 15 right-hand sides")
    ax[1].set_xscale("log"); ax[1].set_xlabel("max relative residual")
    ax[0].legend(fontsize=7)
    fig.suptitle(machine_line(res) + "  (per-case methods above 5e3 grains extrapolated from 1-3 timed cases)",
                 fontsize=8)
    out = save_png(fig, path)
    plt.close(fig)
    return out
