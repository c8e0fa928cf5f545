"""The candidate laws of d(L) and Gamma(k) (runtime/ensembles/laws.py) against data of known constants,
exponents and logarithms; their intervals' coverage over seeded draws; the verdicts; bad input; and the
ensemble wiring (the spectral section, the member quantities, the small shipped scene end to end)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, stats

from grainmech.runtime.ensembles import laws
from grainmech.runtime.ensembles import run as ens_run
from grainmech.runtime.ensembles.ensemble import spectral_config
from grainmech.runtime.ensembles.stats import long_wave_name, quantities, spectral_name

ROOT = Path(__file__).resolve().parents[1]
L4 = np.array([12.0, 24.0, 48.0, 96.0])
EPS = np.finfo(float).eps


def _binomial_bounds(n: int, p: float = 0.95, tail: float = 1e-3) -> tuple[float, float]:
    """Coverage fractions outside which n draws at true coverage p fall with probability 2 * tail."""
    return stats.binom.ppf(tail, n, p) / n, stats.binom.ppf(1 - tail, n, p) / n


# ----------------------------------------------------------------------------- exact data

def test_exact_log_data_recovered_to_round_off():
    a, b = -0.0087, -0.0011
    y = a + b * np.log(L4)
    r = laws.fit_size_laws(L4, y, np.full(4, 1e-4), np.full(4, 8))
    f = r.fit("log")
    # the solve of a 2x2 system with columns 1 and ln L (<= 4.6): round-off of y times the condition number
    tol = 1e3 * EPS * abs(a)
    assert abs(f.value("a") - a) <= tol and abs(f.value("b") - b) <= tol
    assert f.chi2 <= (1e3 * EPS * abs(a) / 1e-4) ** 2 * 4


def test_exact_power_data_recovered():
    a, b, p = -0.0095, 0.051, -0.52
    y = a + b * L4 ** p
    f = laws.fit_size_laws(L4, y, np.full(4, 1e-5), np.full(4, 8)).fit("power")
    # the exponent is found by a bounded scalar search to xatol = 1e-10; a, b follow it linearly
    assert abs(f.value("p") - p) <= 1e-8
    assert abs(f.value("b") - b) <= 1e-8 and abs(f.value("a") - a) <= 1e-9


def test_exact_constant_data_give_zero_slopes():
    y = np.full(4, -0.01)
    r = laws.fit_size_laws(L4, y, np.full(4, 1e-4), np.full(4, 8))
    assert abs(r.fit("constant").value("a") + 0.01) <= 10 * EPS * 0.01
    assert abs(r.fit("log").value("b")) <= 1e3 * EPS * 0.01
    assert r.verdict == "converges"


def test_exact_damping_laws_recovered():
    k = np.geomspace(1.0, 16.0, 6)
    g = 3.0 * k ** 3
    f = laws.fit_damping_laws(k, g, 0.01 * g, 2)
    # ln of values of order 1e4 and their exponent: round-off of the 1-parameter fit in log space
    assert abs(f.fit("rayleigh").value("a") - 3.0) <= 1e3 * EPS * 3.0
    assert abs(f.fit("free").value("p") - 3.0) <= 1e3 * EPS * 3.0
    assert f.rayleigh_exponent_consistent and not f.log_term
    g = k ** 3 * (5.0 - 1.0 * np.log(k))
    e = laws.fit_damping_laws(k, g, 0.01 * g, 2)
    assert abs(e.fit("log_enhanced").value("a") - 5.0) <= 1e-9 and abs(e.fit("log_enhanced").value("b") - 1.0) <= 1e-9
    assert e.preferred == "log_enhanced" and e.log_term
    g3 = 0.7 * k ** 4
    assert abs(laws.fit_damping_laws(k, g3, 0.01 * g3, 3).fit("rayleigh").value("a") - 0.7) <= 1e3 * EPS


# ----------------------------------------------------------------------------- noisy data, intervals, verdicts

def _log_samples(rng, a=-0.01, b=-0.001, sigma=1e-3, seeds=8):
    return [a + b * math.log(L) + sigma * rng.standard_normal(seeds) for L in L4]


def test_log_law_slope_interval_covers_95_percent_of_200_draws():
    rng = np.random.default_rng(2026)
    hits = sum(laws.fit_size_laws_from_samples(L4, _log_samples(rng)).fit("log").contains("b", -0.001)
               for _ in range(200))
    lo, hi = _binomial_bounds(200)            # 0.905 .. 0.98: P(outside | coverage 0.95) = 2e-3
    assert lo <= hits / 200 <= hi


def test_constant_interval_covers_95_percent_of_200_draws():
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(200):
        s = [-0.01 + 1e-3 * (1 + (i == 3)) * rng.standard_normal(8) for i in range(4)]   # one size twice as noisy
        hits += laws.fit_size_laws_from_samples(L4, s).fit("constant").contains("a", -0.01)
    lo, hi = _binomial_bounds(200)
    assert lo <= hits / 200 <= hi


def test_verdicts_on_synthetic_constant_log_and_power_data():
    rng = np.random.default_rng(11)
    # constant data: rejected (p < 0.05) or a slope's interval excluding 0 (each ~5 %), so by the union bound
    # "converges" in at least 85 % of draws; 100 draws fall below 0.74 with probability < 1e-3 at 0.85
    conv = [laws.fit_size_laws_from_samples(L4, [-0.01 + 1e-3 * rng.standard_normal(8) for _ in L4]).verdict
            for _ in range(100)]
    assert conv.count("converges") / 100 >= stats.binom.ppf(1e-3, 100, 0.85) / 100
    log = laws.fit_size_laws_from_samples(L4, _log_samples(rng, sigma=2e-4))
    assert log.verdict == "log" and log.fit("log").contains("b", -0.001)
    assert not log.fit("log").contains("b", 0.0)
    L6 = np.array([8.0, 16.0, 32.0, 64.0, 128.0, 256.0])
    pw = laws.fit_size_laws_from_samples(L6, [-0.0095 + 0.051 * L ** -0.52 + 1e-5 * rng.standard_normal(8)
                                              for L in L6])
    assert pw.verdict == "power" and pw.fit("power").contains("p", -0.52) and pw.fit("power").contains("b", 0.051)
    assert pw.fit("power").loo < pw.fit("log").loo
    d = pw.to_dict()
    assert d["verdict"] == "power" and set(d["fits"]) == {"constant", "log", "power"}


def test_free_exponent_interval_coverage_matches_its_expected_value():
    # expected coverage of t_nu * max(1, sqrt(chi2/nu)) intervals with exact sigma: E[2 Phi(t max(1, sqrt(X/nu))) - 1],
    # X ~ chi2_nu independent of the estimate (linear least squares), by quadrature
    k = np.geomspace(1.0, 16.0, 6)
    nu = k.size - 2
    t = stats.t.ppf(0.975, nu)
    expected = integrate.quad(lambda x: (2 * stats.norm.cdf(t * max(1.0, math.sqrt(x / nu))) - 1)
                              * stats.chi2.pdf(x, nu), 0, np.inf)[0]
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(200):
        g = 3.0 * k ** 3 * np.exp(0.1 * rng.standard_normal(k.size))
        hits += laws.fit_damping_laws(k, g, 0.1 * g, 2).fit("free").contains("p", 3.0)
    lo, hi = stats.binom.ppf(1e-3, 200, expected) / 200, stats.binom.ppf(1 - 1e-3, 200, expected) / 200
    assert lo <= hits / 200 <= hi


def test_noisy_log_enhanced_damping_recovered_within_intervals():
    rng = np.random.default_rng(5)
    k = np.geomspace(1.0, 32.0, 8)
    g = k ** 3 * (5.0 - 1.0 * np.log(k)) * np.exp(0.02 * rng.standard_normal(k.size))
    f = laws.fit_damping_laws(k, g, 0.02 * g, 2)
    e = f.fit("log_enhanced")
    assert e.contains("a", 5.0) and e.contains("b", 1.0)
    assert f.preferred == "log_enhanced" and not f.rayleigh_exponent_consistent


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("L, mean, sem, n, match", [
    ([12, 24], [1, 2], [1, 1], [8, 8], "at least 3 cell sizes"),
    ([12, 24, 0], [1, 2, 3], [1, 1, 1], [8, 8, 8], "L must be > 0"),
    ([12, 24, -48], [1, 2, 3], [1, 1, 1], [8, 8, 8], "L must be > 0"),
    ([12, 24, 48], [1, np.nan, 3], [1, 1, 1], [8, 8, 8], "mean has a non-finite value"),
    ([12, 24, np.inf], [1, 2, 3], [1, 1, 1], [8, 8, 8], "L has a non-finite value"),
    ([12, 24, 48], [1, 2, 3], [1, 0, 1], [8, 8, 8], "sem must be > 0"),
    ([12, 24, 48], [1, 2, 3], [1, 1, 1], [8, 1, 8], "n must be integers >= 2"),
    ([12, 24, 24], [1, 2, 3], [1, 1, 1], [8, 8, 8], "L must be distinct"),
    ([12, 24, 48], [1, 2], [1, 1, 1], [8, 8, 8], "mean must be a 1-D array of 3"),
])
def test_bad_size_input_is_a_clear_error(L, mean, sem, n, match):
    with pytest.raises(ValueError, match=match):
        laws.fit_size_laws(L, mean, sem, n)


def test_bad_damping_input_is_a_clear_error():
    k = [1.0, 2.0, 4.0]
    with pytest.raises(ValueError, match="gamma must be > 0"):
        laws.fit_damping_laws(k, [1.0, -1.0, 2.0], [1, 1, 1], 2)
    with pytest.raises(ValueError, match="k must be > 0"):
        laws.fit_damping_laws([0.0, 2.0, 4.0], [1, 1, 1], [1, 1, 1], 2)
    with pytest.raises(ValueError, match="at least 3 wave numbers"):
        laws.fit_damping_laws([1.0, 2.0], [1, 1], [1, 1], 2)
    with pytest.raises(ValueError, match="dim must be 2 or 3"):
        laws.fit_damping_laws(k, [1, 1, 1], [1, 1, 1], 4)
    with pytest.raises(ValueError, match="samples\\[1\\]: at least 2 seeds"):
        laws.fit_size_laws_from_samples([1, 2, 3], [[1, 2], [1], [3, 4]])


# ----------------------------------------------------------------------------- the ensemble wiring

def test_spectral_section_refusals_name_the_key():
    p = Path("ens.toml")
    assert spectral_config(p, None) is None
    assert spectral_config(p, {"k": [4, 8]})["steps"] == 1000
    for t, match in [({"k": []}, "spectral 'k'"), ({"k": [0.0]}, "spectral 'k'"), ({"k": [1, 1]}, "spectral 'k'"),
                     ({"k": [1], "steps": 1}, "spectral 'steps'"), ({"k": [1], "direction": float("nan")},
                                                                     "spectral 'direction'"),
                     ({"k": [1], "polarisations": ["shear"]}, "spectral 'polarisations'"),
                     ({"k": [1], "kk": 2}, "did you mean 'k'")]:
        with pytest.raises(ValueError, match=match):
            spectral_config(p, t)


def test_member_quantities_of_long_waves_and_spectra_by_hand():
    payload = {"dispersion": {"long_wave": {"directions_deg": [0.0, 90.0], "c": [[6.7, 16.2], [6.6, 15.8]],
                                            "d": [[-0.002, -0.009], [-0.0021, -0.008]]}},
               "spectral": {"wavevectors": [{"k_requested": 8.0, "k": 8.8, "polarisations": {
                   "longitudinal": {"omega": 2e7, "omega_error": 1e4, "gamma": 2e5, "gamma_error": 1e4,
                                    "eta": 1e3, "mode_spacing": 3e4}}}]}}
    q = quantities(payload)
    assert q[long_wave_name("d", 90.0, 1)] == -0.0021 and q["long_wave:c_0deg_2"] == 16.2
    assert q[spectral_name("gamma", "longitudinal", 8.0)] == 2e5 and q["spectral:k_longitudinal_k8"] == 8.8
    assert q["spectral:mode_spacing_longitudinal_k8"] == 3e4


def test_damping_data_drops_widths_below_the_mode_spacing_and_duplicate_wave_vectors():
    def s(mean, sem=None):
        return {"mean": mean, "sem": sem}

    stat = {}
    for tag, k, g, sp in [("4", 4.4, 1e3, 5e3), ("8", 8.8, 3e4, 5e3), ("9", 8.8, 3e4, 5e3), ("16", 17.6, 2e5, 5e3)]:
        stat.update({f"spectral:gamma_longitudinal_k{tag}": s(g, 0.3 * g),
                     f"spectral:k_longitudinal_k{tag}": s(k),
                     f"spectral:gamma_error_longitudinal_k{tag}": s(0.4 * g),
                     f"spectral:mode_spacing_longitudinal_k{tag}": s(sp)})
    d = ens_run.damping_data(stat, "longitudinal")
    assert d["k"] == [8.8, 17.6] and d["excluded"][0]["k"] == 4.4
    assert d["sigma"][0] == pytest.approx(0.5 * 3e4, rel=4 * EPS)          # hypot(0.3, 0.4) = 0.5


def test_small_disorder_scaling_scene_reports_laws(tmp_path):
    from grainmech.runtime.ensembles.ensemble import load_ensemble
    from grainmech.runtime.ensembles.run import run_ensemble

    scene = tmp_path / "disorder_scaling_small.toml"         # its outputs go to out/ beside it
    scene.write_text((ROOT / "runtime/scenes/examples/disorder_scaling_small.toml").read_text())
    ens = load_ensemble(scene, store=tmp_path / "store")
    assert all(m.inputs["spectral"]["k"][0] == 13.0 and m.inputs["dispersion"]["long_wave"] for m in ens.members)
    doc = run_ensemble(ens, n_workers=1, progress=False)
    assert doc["counts"]["failed"] == 0
    (grp,) = doc["laws"]
    assert grp["sizes"] == [32, 64, 128]
    r = grp["d"]["long_wave:d_0deg_2"]
    assert r["verdict"] in ("converges", "log", "power", "undecided") and len(r["mean"]) == 3
    text = (tmp_path / "out" / "disorder_scaling_small" / "ensemble.md").read_text()
    assert "## Laws over the cell size" in text and "long_wave:d_0deg_2" in text


def test_the_reduced_studys_tables_in_docs_are_those_of_its_record():
    """docs/dispersion.md "Reduced study": every number of its two tables is the record's
    (docs/bench/disorder_scaling.json), formatted as the page prints it."""
    import json

    rec = json.loads((ROOT / "docs/bench/disorder_scaling.json").read_text(encoding="utf-8"))
    text = (ROOT / "docs/dispersion.md").read_text(encoding="utf-8")
    section = text[text.index("**Reduced study**"):text.index("**In 3-D**")]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in section.splitlines() if line.startswith("| d_")]
    g = lambda x: f"{x:.4g}"                                        # noqa: E731
    assert rec["status"] == "complete: all 64 members done"
    qs = {"d_L": "long_wave:d_0deg_2", "d_T": "long_wave:d_0deg_1"}
    pts = {(p["values"]["assembly.overlap"], p["values"]["assembly.n_grains"]): p["statistics"] for p in rec["points"]}
    sizes = (288, 1152, 4608, 18432)
    means = [r for r in rows if len(r) == 2 + len(sizes)]
    fits = [r for r in rows if len(r) == 8]
    assert len(means) == len(fits) == 4
    for name, ov, *cells in means:
        st = [pts[(float(ov), n)][qs[name]] for n in sizes]
        assert cells == [f"{g(s['mean'])} +- {s['std']:.2g}" for s in st]

    def ci(f, k):
        v = f["params"][k]
        lo, hi = v["ci_low"], v["ci_high"]
        return f"{g(v['value'])} [{'open' if lo is None else g(lo)}, {'open' if hi is None else g(hi)}]"

    groups = {g_["values"]["assembly.overlap"]: g_ for g_ in rec["laws"]}
    for name, ov, *cells in fits:
        r = groups[float(ov)]["d"][qs[name]]
        c, lg, pw = (r["fits"][k] for k in ("constant", "log", "power"))
        assert cells == [f"{ci(c, 'a')}; {c['chi2']:.3g}, {c['p_value']:.2g}",
                         f"{ci(lg, 'b')}; {lg['chi2']:.3g}, {lg['p_value']:.2g}", ci(pw, "p"),
                         f"{c['bic']:.3g} / {lg['bic']:.3g} / {pw['bic']:.3g}", f"{c['loo']:.3g} / {lg['loo']:.3g}",
                         f"**{r['verdict']}**"]


def test_the_sphere_studys_table_in_docs_is_that_of_its_record():
    """docs/dispersion.md "In 3-D": every number of its table is the record's
    (docs/bench/disorder_scaling_3d.json), formatted as the page prints it."""
    import json

    rec = json.loads((ROOT / "docs/bench/disorder_scaling_3d.json").read_text(encoding="utf-8"))
    text = (ROOT / "docs/dispersion.md").read_text(encoding="utf-8")
    section = text[text.index("**In 3-D**"):text.index("**The verdict**")]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in section.splitlines() if line.startswith("| d_")]
    assert rec["status"] == "complete" and len(rows) == 3 * len(rec["overlaps"])
    stats = {(st["overlap"], st["n_grains"]): st for st in rec["statistics"]}
    groups = {g["values"]["assembly.overlap"]: g for g in rec["laws"]}
    for name, ov, *cells in rows:
        ov = float(ov)
        means, (p_const, verdict) = cells[:-2], cells[-2:]
        assert means == [f"{stats[(ov, n)][name]['mean']:.4g} +- {stats[(ov, n)][name]['std']:.2g}" for n in rec["sizes"]]
        r = groups[ov]["d"][f"long_wave:d_x1_{name[2:]}"]
        assert p_const == f"{r['fits']['constant']['p_value']:.2g}" and verdict == f"**{r['verdict']}**"
