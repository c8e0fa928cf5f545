"""Smoke test of ``grainmech bench all --quick``: the JSON schema and the errors it reports.

Speed is measured, never asserted here.  The benchmark's own accuracy columns (generated closed
forms against ``scipy.integrate.quad`` and a 30-digit ``mpmath.quad`` reference,
``grainmech.runtime.bench.reference``) are themselves checked against values obtained apart from
the benchmark: hand derivations of eq. (35) for the isotropic and the von Mises density (Bessel
functions, Jacobi-Anger), hand counts of the problem sizes, eq. (35)'s affine (Voigt) bound, and
``identify()`` run here on the benchmark's own cached packing.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from grainmech.runtime import cli
from grainmech.runtime.bench.benchmarks import (SHAPES, integrand_basis, monomial_coefficients, quadrature_all, reference_all,
                           write_json)

MACHINE_KEYS = {"cpu_count", "python", "numpy", "scipy", "blas", "openblas_coretype_set", "optional"}


def _finite_numbers(x, path="$"):
    """Every float in a JSON document is finite (write_json refuses NaN / inf, but check the text too)."""
    if isinstance(x, dict):
        for k, v in x.items():
            _finite_numbers(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            _finite_numbers(v, f"{path}[{i}]")
    elif isinstance(x, float):
        assert math.isfinite(x), path


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    # the four benchmarks of the 2-D core (`bench all` also runs the 3-D, packing, dispersion and
    # ensemble benchmarks, which have tests of their own)
    for name in ("derive", "closed-forms", "identify", "solvers"):
        assert cli.main(["bench", name, "--quick", "--out", str(out)]) == 0
    docs = {p.stem: json.loads(p.read_text()) for p in out.glob("*.json")}
    return out, docs


def test_quick_run_writes_one_json_per_benchmark_with_machine_info(quick_run):
    out, docs = quick_run
    assert set(docs) == {"derive", "closed_forms", "identify", "solvers"}
    assert not list(out.glob(".*.tmp")), "temporary files left behind (writes must be atomic)"
    for name, d in docs.items():
        assert d["schema"] == "grainmech-bench/1"
        assert d["quick"] is True
        assert MACHINE_KEYS <= set(d["machine"]), name
        assert d["machine"]["cpu_count"] >= 1
        assert d["machine"]["blas"]["libraries"], "the BLAS in use must be named"
        assert "goals" in d
        for goal in d["goals"].values():
            assert isinstance(goal, dict)
        _finite_numbers(d)
        if d["plot"] and d["plot"].endswith(".png"):
            assert (out / d["plot"]).stat().st_size > 0


def test_derive_benchmark_checks_itself_against_sympy_integrate_and_quad(quick_run):
    d = quick_run[1]["derive"]
    # sympy.integrate over t of the independently written integrands agrees with the derivation
    assert d["sympy_integrate_isotropic"]["mismatches_vs_derive"] == 0
    assert d["sympy_integrate_isotropic"]["n_entries_timed"] >= 1
    ev = d["evaluation"]
    assert ev["agreement_generated_vs_quad"] < 1e-12   # scipy.integrate.quad per entry
    assert ev["agreement_lambdify_vs_generated"] < 1e-12
    for key in ("write_baseline", "generated_isotropic", "generated_fourier", "lambdify_isotropic"):
        assert ev[key]["repeats"] >= 1 and ev[key]["median"] > 0
    assert ev["quad_isotropic"]["extrapolated"] is True


def test_closed_forms_agree_with_mpmath_and_quad_to_1e_12(quick_run):
    d = quick_run[1]["closed_forms"]
    assert "kappa=10" in d["densities"]
    for label, e in d["densities"].items():
        gen = e["methods"][0]
        assert gen["method"] == "generated"
        assert gen["max_rel_error"] < 1e-12, label          # vs 30-digit mpmath reference
        assert e["agreement_generated_vs_quad"] < 1e-12, label
        for m in e["methods"]:
            assert m["time"]["median"] > 0
    # the trapezoid rule is exact for the isotropic density once n > 6 (integrands of degree <= 6)
    iso = {m["n_points"]: m["max_rel_error"] for m in d["densities"]["isotropic"]["methods"]
           if m["method"] == "trapezoid"}
    assert iso[8] < 1e-13


def test_solver_residuals_are_small_and_each_row_says_which_path_ran(quick_run):
    d = quick_run[1]["solvers"]
    assert {"factor_once", "factor_per_case", "splu_colamd", "spsolve_per_case"} <= set(d["methods"])
    assert set(d["available"]) == {"cholmod", "pyamg"}
    for r in d["rows"]:
        assert "error" not in r, r.get("error")
        tol = 1e-6 if r["method"] == "pyamg_cg" else 1e-9
        assert r["residual"] < tol, r["method"]
        assert r["peak_rss_mb"] > 0


def test_identify_rows_ran_and_rve_errors_are_finite(quick_run):
    d = quick_run[1]["identify"]
    assert "tridisperse_packing" in d
    for source, s in d["series"].items():
        for r in s["rows"]:
            assert "error" not in r, r.get("error")
            assert r["identify_s"] > 0 and r["peak_rss_mb"] > 0
        rve = s.get("rve_error_vs_largest")
        if rve:
            last = rve["rows"][-1]
            assert last["n_grains"] == rve["largest_n"]
            assert last["C_M"] == 0.0      # the largest against itself


def test_quadrature_basis_matches_the_isotropic_closed_form_by_hand():
    # Hand derivation: for xi = 1/(2 pi), <n1^4> = 3/8, <n1^2 n2^2> = 1/8, so the k_n part of
    # C^M_11 is 3/8 and the k_s part 1/8 (eq. 35: C_11 = l^2 N_p (3 k_n + k_s)/8).
    p = {"k_n": np.array([1.0]), "k_s": np.array([0.0]), "k_ns": np.array([0.0]), "G": np.array([0.0]),
         "l": np.array([1.0]), "N_p": np.array([1.0])}
    v = quadrature_all("trapezoid", 16, p, 1, None, np.zeros(1))
    assert v["C_M"][0, 0, 0] == pytest.approx(3 / 8, rel=1e-14)
    p["k_n"], p["k_s"] = np.array([0.0]), np.array([1.0])
    v = quadrature_all("trapezoid", 16, p, 1, None, np.zeros(1))
    assert v["C_M"][0, 0, 0] == pytest.approx(1 / 8, rel=1e-14)
    ref = reference_all(p, np.arange(1), None, np.zeros(1))
    assert ref["C_M"][0, 0, 0] == pytest.approx(1 / 8, rel=1e-25)


def test_monomial_coefficients_reproduce_the_integrands():
    coefs = monomial_coefficients()
    t = np.array([0.3, 1.1, 2.5, 4.0])
    basis = integrand_basis(t)
    for (name, k), c in coefs.items():
        d = c.shape[0] - 1
        V = np.stack([np.cos(t) ** (d - q) * np.sin(t) ** q for q in range(d + 1)], 1)
        np.testing.assert_allclose(V @ c, basis[(name, k)].reshape(len(t), -1), atol=1e-14)
    assert set(SHAPES) == {"C_M", "C_m", "A_g", "A_u"}


def test_write_json_refuses_nan_and_leaves_no_partial_file(tmp_path):
    target = tmp_path / "x.json"
    write_json(target, {"a": 1.0})
    write_json(target, {"a": np.float64(2.0), "b": np.arange(3)})
    assert json.loads(target.read_text()) == {"a": 2.0, "b": [0, 1, 2]}
    write_json(target, {"bad": float("nan")})    # non-finite floats become strings, never NaN tokens
    assert json.loads(target.read_text()) == {"bad": "nan"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.json"]


def test_summary_lists_every_goal_and_judges_none_of_a_quick_run(quick_run):
    out, docs = quick_run
    text = (out / "summary.md").read_text()
    assert "Machine:" in text and "BLAS:" in text
    assert "{" not in text and "'" + "method" + "'" not in text, "no raw Python dicts in the summary"
    # the BLAS is described completely: kernels, threads, threading layer and library file (threadpoolctl)
    if docs["derive"]["machine"]["blas"]["source"].startswith("threadpoolctl"):
        blas = text.split("BLAS: ")[1].split("\n")[0]
        assert "kernels" in blas and "thread" in blas and ("OPENBLAS_CORETYPE" in blas)
    rows = [ln for ln in text.splitlines() if ln.startswith("| ") and not ln.startswith("| benchmark")]
    for name, d in docs.items():
        for goal, g in d["goals"].items():
            mine = [r for r in rows if r.startswith(f"| {name} |") and f"| {goal}" in r]
            assert mine, (name, goal)
            flags = ([v["pass"] for v in g.values() if isinstance(v, dict) and "pass" in v]
                     or ([g["pass"]] if "pass" in g else []))
            shown = [r.rstrip(" |").rsplit("| ", 1)[-1] for r in mine]
            assert d["quick"] and shown == ["not judged (--quick)"] * max(len(flags), 1), (name, goal, shown)
            assert "FAIL" not in "".join(mine)
            assert g.get("judged") is False


def test_reference_matches_eq_35_for_a_von_mises_density_by_hand():
    # xi = exp(kappa cos 2t) / (2 pi I0(kappa)): <cos 2t> = I1/I0, <cos 4t> = I2/I0 (Jacobi-Anger), and with
    # k_ns = 0, C^M_11 = l^2 N_p <k_n cos^4 + k_s cos^2 sin^2>, cos^4 = 3/8 + cos 2t / 2 + cos 4t / 8,
    # cos^2 sin^2 = 1/8 - cos 4t / 8 (hand derivation)
    from scipy.special import iv

    kappa, kn, ks = 10.0, 17.5, 8.75
    p = {"k_n": np.array([kn]), "k_s": np.array([ks]), "k_ns": np.array([0.0]), "G": np.array([0.0]),
         "l": np.array([0.05]), "N_p": np.array([400.0])}
    r1, r2 = iv(1, kappa) / iv(0, kappa), iv(2, kappa) / iv(0, kappa)
    hand = 0.05**2 * 400 * (kn * (3 / 8 + r1 / 2 + r2 / 8) + ks * (1 / 8 - r2 / 8))
    ref = reference_all(p, np.arange(1), kappa, np.zeros(1))
    assert ref["C_M"][0, 0, 0] == pytest.approx(hand, rel=1e-13)


def test_derive_benchmark_problem_size_is_the_four_tensors(quick_run):
    # hand count: C^M 3x3 + C^m 4x4 + A^g 8x8 + A^u 8x8 = 153 doubles per parameter set
    ev = quick_run[1]["derive"]["evaluation"]
    assert ev["output_bytes"] == ev["n_sets"] * (9 + 16 + 64 + 64) * 8


def test_identify_benchmark_reports_what_identify_computes_within_the_voigt_bound(quick_run):
    # independent of the benchmark: identify() run here on the packing the benchmark cached, and eq. (35)'s
    # affine bound C^M_11 <= l^2 N_p (3 K_n + K_s) / 8 (the relaxed energy is below the affine one)
    from grainmech.runtime.assembly import load
    from grainmech.runtime.mechanics.identify import identify

    out, docs = quick_run
    row = [r for r in docs["identify"]["series"]["auto"]["rows"] if r["n_grains"] == 288][0]
    (npz,) = list((out / "cache").glob("tridisperse_N288_*.npz"))
    here = identify(load(npz), k_n=17.5, k_s=8.75, bc="paper")
    np.testing.assert_allclose(row["C_M"], here.C_M, rtol=1e-10, atol=1e-12)
    l2Np = here.fabric.l2N_p
    assert 0 < row["C_M"][0][0] <= l2Np * (3 * 17.5 + 8.75) / 8 * (1 + 1e-12)


def test_solver_benchmark_solves_the_15_load_cases_of_the_paper_mode(quick_run):
    # hand count of Section 3.2's load parameters: eps (3), gamma (4), psi (8)
    rows = quick_run[1]["solvers"]["rows"]
    assert rows and all(r["n_rhs"] == 3 + 4 + 8 for r in rows if "n_rhs" in r)


def test_summary_reads_goals_listed_the_way_some_benchmark_modules_write_them():
    """A stored JSON whose goals are a list (``[{"what": ..., "met": ...}]``, as the ensemble and 3-D
    identify benchmarks write them) is summarised goal by goal, its verdict read from ``met``."""
    from grainmech.runtime.bench.summary import summary_markdown

    doc = {"created": "2026-12-16", "wall_s": 1.0, "machine": {},
           "goals": [{"what": "64 members within 1.3x", "target": 1.3, "measured": 1.02, "met": True},
                     {"goal": "C^M on 1e4 spheres under 60 s", "median_s": 72.0, "met": False}]}
    rows = [r for r in summary_markdown({"ens": doc}).splitlines() if r.startswith("| ens |")]
    assert len(rows) == 2
    assert "64 members within 1.3x" in rows[0] and rows[0].rstrip(" |").endswith("pass")
    assert "C^M on 1e4 spheres under 60 s" in rows[1] and "FAIL" in rows[1]


def test_a_cached_bench_packing_is_used_only_if_its_sha256_matches(tmp_path, monkeypatch):
    import hashlib

    from grainmech.runtime.assembly import save
    from grainmech.runtime.bench import assemblies
    from grainmech.runtime.packing import tridisperse

    built = []
    real = tridisperse

    def counting(n, seed, **kw):
        built.append(n)
        return real(n, seed, **kw)

    monkeypatch.setattr("grainmech.runtime.packing.tridisperse", counting)
    logs = []
    a, info = assemblies.cached_packing(96, tmp_path, log=logs.append)
    assert built == [96] and info["built_in_this_run"]
    # the recorded hash, computed here from the arrays' bytes
    assert info["sha256"] == hashlib.sha256(a.centres.tobytes() + a.radii.tobytes() + a.cell.tobytes()).hexdigest()
    b, info2 = assemblies.cached_packing(96, tmp_path, log=logs.append)
    assert built == [96] and not info2["built_in_this_run"] and np.array_equal(a.centres, b.centres)
    f = tmp_path / "tridisperse_N96_seed1_overlap0.01.npz"
    # another valid packing in its place: refused by the hash, rebuilt, the original bits back
    save(real(96, 2, overlap=1e-2), f)
    c, info3 = assemblies.cached_packing(96, tmp_path, log=logs.append)
    assert built == [96, 96] and info3["built_in_this_run"] and np.array_equal(a.centres, c.centres)
    assert "does not match its recorded SHA-256" in logs[-2]
    # a truncated file, and a record without a hash: rebuilt too
    f.write_bytes(f.read_bytes()[:200])
    assemblies.cached_packing(96, tmp_path, log=logs.append)
    rec = json.loads(f.with_suffix(".json").read_text())
    del rec["sha256"]
    f.with_suffix(".json").write_text(json.dumps(rec))
    assemblies.cached_packing(96, tmp_path, log=logs.append)
    assert built == [96] * 4
