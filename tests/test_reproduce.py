"""The README's Quickstart job, `grainmech reproduce`, checked against the paper's Table 1.

Expected values come from the paper (Table 1 as printed, one decimal) and from hand
derivations (eq. 35 with l^2 N_p = 2 sqrt 3 for the hexagonal packing), never from the code.
"""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "reproduction"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "grainmech", "reproduce", "--quick", "--json", "--no-figures",
                           "--out", str(out)], capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "", "--json is quiet: no progress lines"
    return out, json.loads(proc.stdout)


def _row(payload, table, component, assembly, column=None):
    rows = [r for r in payload["tables"][table] if r["component"] == component and r["assembly"] == assembly
            and (column is None or r["column"] == column)]
    assert len(rows) == 1, (table, component, assembly, rows)
    return rows[0]


def test_quickstart_writes_every_table_and_the_report(quick_report):
    out, payload = quick_report
    for name in ("report.md", "findings.md", "appendix.md", "report.json",
                 "table1.md", "table1.csv", "table2.md", "table2.csv", "table3.md", "table3.csv",
                 "table4.md", "table4.csv"):
        assert (out / name).is_file(), name
    assert set(payload) == {"tables", "findings", "claims"}
    assert (out / "claims.md").is_file()
    assert set(payload["tables"]) == {"1", "2", "3", "4"}
    for rows in payload["tables"].values():
        for r in rows:
            assert {"component", "assembly", "paper", "ours", "rel_diff"} <= set(r)
    assert payload["findings"], "the report must list where it differs from the paper"
    # no temporary folders left beside the output
    assert not [p for p in out.parent.iterdir() if ".new-" in p.name or ".old-" in p.name]


@pytest.mark.parametrize("component,assembly,paper", [
    ("C^M_11", "A", 26.5), ("C^M_33", "A", 11.4), ("C^M_12", "A", 3.8),
    ("C^M_11", "B", 19.9), ("C^M_33", "B", 8.5), ("C^M_11", "C", 17.7),
    ("C^m_11", "B", 1.6), ("C^m_22", "B", 6.6), ("C^m_33", "B", 4.7), ("C^m_44", "B", 2.2),
    ("C^m_13", "B", 2.7), ("C^m_24", "B", 3.8),
    ("C^m_11", "C", 7.6), ("C^m_22", "C", 8.8), ("C^m_33", "C", 6.3), ("C^m_12", "C", -0.3),
])
def test_table_1_stiffness_matches_the_paper_to_its_printed_digits(quick_report, component, assembly, paper):
    _, payload = quick_report
    r = _row(payload, "1", component, assembly)
    assert r["paper"] == paper
    # Table 1 prints one decimal: agreement within half a unit of the last digit (+ rounding slack)
    assert abs(r["ours"] - paper) <= 0.05 + 1e-9, r


def test_hexagonal_C_M_is_eq_35_with_l2Np_2sqrt3(quick_report):
    _, payload = quick_report
    l2Np = 2 * math.sqrt(3)
    kn, ks = 17.5, 8.75
    assert _row(payload, "1", "C^M_11", "A")["ours"] == pytest.approx(l2Np * (3 * kn + ks) / 8, rel=1e-12)
    assert _row(payload, "1", "C^M_33", "A")["ours"] == pytest.approx(l2Np * (kn + ks) / 8, rel=1e-12)


def test_assembly_A_inverts_to_the_contact_constants(quick_report):
    # eq. (35) with the measured fabric inverts the affine C^M of a perfect lattice exactly
    _, payload = quick_report
    assert _row(payload, "4", "K_n^M", "A")["ours"] == pytest.approx(17.5, rel=1e-9)
    assert _row(payload, "4", "K_s^M", "A")["ours"] == pytest.approx(8.75, rel=1e-9)


def test_the_printed_A_of_B_and_C_imply_unit_cells_one_mm_high(quick_report):
    out, _ = quick_report
    meta = json.loads((out / "report.json").read_text())["meta"]
    # B: 4 rows of height sqrt(3)/2 d; C: 6 rows (conventions); 1 mm high cells
    assert meta["diameter_fit_mm_B"] == pytest.approx(1 / (2 * math.sqrt(3)), rel=5e-3)
    assert meta["diameter_fit_mm_C"] == pytest.approx(1 / (3 * math.sqrt(3)), rel=5e-3)


def test_tridisperse_rows_are_reported_beside_the_paper(quick_report):
    _, payload = quick_report
    r = _row(payload, "2", "C^M_11", "288", "RVE")
    assert r["paper"] == 17.7 and r["ours"] > 0
    # the RVE is isotropic: Hill averages have C_11 = C_22 (exact rotation average)
    r22 = _row(payload, "2", "C^M_22", "288", "RVE")
    assert r22["ours"] == pytest.approx(r["ours"], rel=1e-12)


def test_compressed_packings_reach_the_papers_C_M_and_onset_ones_cannot(quick_report):
    # docs/conventions.md: the report packs to a mean overlap of 1e-2 because the jamming-onset
    # packings' affine bound is below Table 2; the paper's RVE C^M_11 = 17.7 GPa (N = 288)
    _, payload = quick_report
    topics = {f["topic"]: f["text"] for f in payload["findings"]}
    assert "Tables 2-4, tridisperse N = 288: packing protocol and randomness" in topics
    r = _row(payload, "2", "C^M_11", "288", "RVE")
    assert abs(r["ours"] - 17.7) / 17.7 < 0.05
    k = _row(payload, "4", "K_n^M", "288")
    assert abs(k["ours"] - 16.8) / 16.8 < 0.05


def test_json_keeps_runtime_units_and_tables_use_the_papers(quick_report):
    # Table 1 prints A_111111 of B as 8.2 N (the paper's text); the JSON keeps kN, the table N
    out, payload = quick_report
    r = _row(payload, "1", "A_111111", "B")
    assert (r["unit"], r["paper_unit"], r["tensor"]) == ("kN", "N", "A")
    assert r["paper"] == pytest.approx(8.2e-3, rel=1e-12)
    t3 = _row(payload, "3", "A_111111", "288", "RVE")   # Table 3: 257.9 x 1e-5 kN
    assert (t3["unit"], t3["paper_unit"]) == ("kN", "1e-5 kN") and t3["paper"] == pytest.approx(257.9e-5)
    md = (out / "table1.md").read_text()
    assert "### A [N]" in md and "| A_111111 | B | unit cell | 8.2 |" in md
    assert "### A [1e-5 kN]" in (out / "table3.md").read_text()
    assert "paper [kN/mm]" in (out / "table4.md").read_text()


def test_tables_are_grouped_by_tensor_and_notes_written_once(quick_report):
    out, _ = quick_report
    md = (out / "table1.md").read_text()
    heads = [ln for ln in md.splitlines() if ln.startswith("### ")]
    assert heads == ["### C^M [GPa]", "### C^m [GPa]", "### A [N]"]
    # every row sits under the header of its own tensor
    current = None
    for ln in md.splitlines():
        if ln.startswith("### "):
            current = ln.split()[1]
        elif ln.startswith("| C^M_") or ln.startswith("| C^m_") or ln.startswith("| A_"):
            assert ln[2:].startswith(current), (current, ln)
    # the 'otherwise 0.0' note of 16 rows is written once, as a footnote
    assert md.count("otherwise 0.0") == 1
    assert "OCR" not in (out / "report.md").read_text().split("## The appendix")[0]


def test_near_zero_entries_have_no_relative_difference(quick_report):
    _, payload = quick_report
    for rows in payload["tables"].values():
        for r in rows:
            if r["paper"] == 0.0:
                assert r["rel_diff"] is None and r["near_zero"] is True, r
    # Table 4 prints K_ns^m = -4.9e-3 for N = 288 beside K_n^m = 3.6: near zero (< 5 % of 3.6)
    k = _row(payload, "4", "K_ns^m", "288")
    assert k["near_zero"] and k["rel_diff"] is None and k["abs_diff"] is not None


def test_every_large_difference_has_a_finding(quick_report):
    # threshold of the report: 10 % relative, or 5 % of the group's largest printed value when near zero
    _, payload = quick_report
    covered = {k for f in payload["findings"] for k in f["rows"]}
    scale = {}
    for t, rows in payload["tables"].items():
        for r in rows:
            if r["paper"] is not None:
                g = (t, r["tensor"], r["assembly"], r["column"])
                scale[g] = max(scale.get(g, 0.0), abs(r["paper"]))
    for t, rows in payload["tables"].items():
        for r in rows:
            if r["abs_diff"] is None:
                continue
            big = (abs(r["rel_diff"]) > 0.10 if r["rel_diff"] is not None
                   else abs(r["abs_diff"]) > 0.05 * scale[(t, r["tensor"], r["assembly"], r["column"])])
            if big:
                assert f"{t}|{r['component']}|{r['assembly']}|{r['column']}" in covered, r
    assert not [f for f in payload["findings"] if f["topic"] == "Differences without an explanation"]
    topics = {f["topic"] for f in payload["findings"]}
    assert {"Table 4, K^m and K^g of B", "Table 4, K^m and K^g of C"} <= topics


def test_claims_of_the_text_are_checked(quick_report):
    _, payload = quick_report
    claims = payload["claims"]
    assert all(set(c) >= {"where", "claim", "check", "paper", "ours", "verdict"} for c in claims)
    by = {c["claim"][:40]: c for c in claims}
    energy = [c for c in claims if c["where"].startswith("Section 3.2, eqs. (24)")][0]
    # hand derivation: W/V of eps_11 = 1e-3 on the hexagonal lattice is 1/2 C_1111 eps^2 with eq. (35),
    # C_1111 = 2 sqrt 3 (3 k_n + k_s)/8 = 26.52 GPa: the printed W = C eps eps is off by the factor 2
    c11 = 2 * math.sqrt(3) * (3 * 17.5 + 8.75) / 8
    assert f"C^M_11 = W / eps_11^2 = {c11 / 2:.2f} GPa" in energy["check"]
    assert energy["verdict"] == "does not hold"
    assert any("26 remaining" in c["claim"] and "28" in c["ours"] for c in claims)
    bc = [c for c in claims if "periodic boundary conditions" in c["claim"]][0]
    assert "only bc=paper" in bc["ours"]
    # the verdict agrees with its own row: periodic cells do not reproduce C^m, so the claim that Table 1 comes
    # from periodic boundary conditions holds only in part (Section 3.2's protocol does reproduce it)
    miss = float(bc["ours"].split("fully periodic cells miss C^m by up to ")[1].split(" GPa")[0])
    assert miss > 1.0 and bc["verdict"] == "partly"
    ratio = [c for c in claims if "K_s^M/K_n^M remains 2" in c["claim"]][0]
    assert ratio["verdict"] == "partly" and "A 0.500" in ratio["ours"]
    assert len(by) == len(claims) >= 15


# ---- Tables 2-4 over seeds: intervals, verdicts, the store -------------------------------------------

T975 = {1: 12.7062047, 3: 3.1824463}   # Student's t quantiles (Abramowitz & Stegun 26.7)


def _members(out):
    """The member results in the report's store, read as plain JSON: {(kind, N, seed): payload}."""
    found = {}
    for f in (out / "store" / "results").glob("*/*.json"):
        doc = json.loads(f.read_text())
        label = doc["label"]        # "#i assembly.n_grains = N, assembly.seed = S"
        n = int(label.split("assembly.n_grains = ")[1].split(",")[0])
        seed = int(label.split("assembly.seed = ")[1])
        kind = "main" if "inversion" in doc["payload"] else "onset"
        found[(kind, n, seed)] = doc["payload"]
    return found


def test_quick_runs_two_seeds_of_N_288_and_the_onset_packing_through_the_store(quick_report):
    out, payload = quick_report
    members = _members(out)
    assert set(members) == {("main", 288, 2015), ("main", 288, 2016), ("onset", 288, 2015)}
    meta = json.loads((out / "report.json").read_text())["meta"]
    assert meta["seeds"] == [2015, 2016] and meta["seed"] == 2015 and meta["sizes"] == [288]
    assert meta["ensemble"]["counts"] == {"members": 3, "ran": 3, "skipped": 0, "failed": 0}
    # the 'ours' column is seed 2015's member, entry for entry
    m = members[("main", 288, 2015)]
    assert _row(payload, "2", "C^M_11", "288", "RVE")["ours"] == m["average"]["C_M"]["hill"]["matrix"][0][0]
    assert _row(payload, "2", "C^M_33", "288", "unit cell")["ours"] == m["identified"]["C_M"]["matrix"][2][2]
    assert _row(payload, "4", "K_n^M", "288")["ours"] == m["inversion"]["C_M"]["constants"]["K_n^M"]


@pytest.mark.parametrize("table,component,column,get", [
    ("2", "C^M_11", "RVE", lambda p: p["average"]["C_M"]["hill"]["matrix"][0][0]),
    ("2", "C^M_33", "unit cell", lambda p: p["identified"]["C_M"]["matrix"][2][2]),
    ("2", "C^m_11", "model results", lambda p: p["inversion"]["C_m"]["model"]["matrix"][0][0]),
    ("3", "A_111111", "RVE", lambda p: p["average"]["A"]["hill"]["matrix"][0][0]),
    ("4", "K_n^M", None, lambda p: p["inversion"]["C_M"]["constants"]["K_n^M"]),
])
def test_seed_intervals_are_hand_t_intervals_of_the_member_values(quick_report, table, component, column, get):
    out, payload = quick_report
    members = _members(out)
    x = [get(members[("main", 288, s)]) for s in (2015, 2016)]
    mean = (x[0] + x[1]) / 2
    s = abs(x[0] - x[1]) / math.sqrt(2)          # n = 2: sum of squared deviations (x0 - x1)^2 / 2
    sc = _row(payload, table, component, "288", column)["scatter"]
    assert sc["n"] == 2 and sc["seeds"] == [2015, 2016]
    assert sc["mean"] == pytest.approx(mean, rel=1e-14)
    assert sc["std"] == pytest.approx(s, rel=1e-12)
    assert sc["half_width"] == pytest.approx(T975[1] * s / math.sqrt(2), rel=1e-7)
    assert sc["ci_low"] == pytest.approx(mean - T975[1] * s / math.sqrt(2), rel=1e-7)
    assert sc["prediction_half_width"] == pytest.approx(T975[1] * s * math.sqrt(1.5), rel=1e-7)


def test_tables_print_mean_and_interval_beside_the_paper_and_findings_judge_the_scatter(quick_report):
    out, payload = quick_report
    r = _row(payload, "2", "C^M_11", "288", "RVE")
    sc = r["scatter"]
    md = (out / "table2.md").read_text()
    line = [ln for ln in md.splitlines() if ln.startswith("| C^M_11 | 288 | RVE |")][0]
    assert f"| {sc['mean']:.4g} +- {T975[1] * sc['std'] / math.sqrt(2):.2g} (2) |" in line
    assert f"| {sc['verdict']} (+-{sc['prediction_half_width']:.2g}) |" in line
    csv_head = (out / "table2.csv").read_text().splitlines()[0]
    assert csv_head.endswith("mean,ci_half_width,n_seeds,prediction_half_width,scatter,note")
    f = [f for f in payload["findings"] if f["topic"] == "Tables 2-4, tridisperse N = 288: differences against the "
                                                          "scatter between packings"]
    assert len(f) == 1
    # the printed C^m_12 'model results' is a copy of C^M_12 (2.8 GPa against ours ~0.2): outside any scatter
    c = _row(payload, "2", "C^m_12", "288", "model results")
    assert c["scatter"]["verdict"] == "outside" and any(r[0] == "Table 2 C^m model results" and "C^m_12 2.8 vs" in r[3] for r in f[0]["table"][1])
    # the RVE's C^M_13 is zero by the symmetry of the rotation average in every packing: not judged
    z = _row(payload, "2", "C^M_13", "288", "RVE")["scatter"]
    assert z["zero"] is True and z["verdict"] is None


def test_a_rerun_computes_only_what_the_store_lacks(quick_report, tmp_path, client):
    import shutil

    from grainmech.runtime.ensembles.store import Store
    from grainmech.runtime.report import reproduce, seeds

    out, payload = quick_report
    kw = dict(overlap=reproduce.OVERLAP, onset_overlap=reproduce.ONSET_OVERLAP, k_n=reproduce.K_N,
              k_s=reproduce.K_S)
    store = tmp_path / "store"
    shutil.copytree(out / "store", store)
    again = seeds.run_seeds(store, (288,), (2015, 2016), **kw)      # nothing to run: no cluster is started
    assert again.counts == {"members": 3, "ran": 0, "skipped": 3, "failed": 0}
    # the 2016 member's result removed (an interrupted run): only it runs again, to the same numbers
    main, _ = seeds.run_seed_ensembles(store, (288,), (2015, 2016), kw["overlap"], kw["onset_overlap"], kw["k_n"],
                               kw["k_s"])
    m2016 = [m for m in main.members if m.seed == 2016][0]
    before = Store(store).get_result(m2016.key)["payload"]
    (store / "results" / m2016.key[:2] / f"{m2016.key}.json").unlink()
    rerun = seeds.run_seeds(store, (288,), (2015, 2016), client=client, **kw)
    assert rerun.counts == {"members": 3, "ran": 1, "skipped": 2, "failed": 0}
    assert rerun.payloads[(288, 2016)]["average"] == before["average"]
    assert rerun.payloads[(288, 2016)]["inversion"] == before["inversion"]


def _constructed(values_by_component: dict, paper: dict, seeds=(1, 2, 3, 4)):
    from grainmech.runtime.report import scatter
    from grainmech.runtime.report.findings import key
    from grainmech.runtime.report.rows import Reproduction, classify, make_row

    rep = Reproduction(meta={"seed": seeds[0], "seeds": list(seeds)})
    for comp, p in paper.items():
        rep.rows.append(make_row("2", comp, "288", "RVE", p, values_by_component[comp][0], "GPa"))
    classify(rep.rows)
    scatter.attach(rep.rows, {key(r): dict(zip(seeds, values_by_component[r.component])) for r in rep.rows})
    return rep


def test_scatter_verdicts_on_constructed_values_follow_the_prediction_interval_and_the_rounding():
    from grainmech.runtime.report import findings

    # members [1, 2, 3, 4] GPa: mean 2.5, s = sqrt(5/3); one packing's 95 % range
    # t_{0.975,3} s sqrt(1 + 1/4) = 4.5934; the paper's one-decimal rounding adds 0.05
    vals = [1.0, 2.0, 3.0, 4.0]
    pred = T975[3] * math.sqrt(5 / 3) * math.sqrt(1.25)
    ci = T975[3] * math.sqrt(5 / 3) / 2
    assert 4.59 < pred < 4.60 and 2.05 < ci < 2.06
    paper = {"C^M_11": 6.9, "C^M_22": 7.1, "C^M_33": 7.2, "C^M_12": 4.5, "C^M_13": 0.0}
    rep = _constructed({"C^M_11": vals, "C^M_22": vals, "C^M_33": vals, "C^M_12": vals,
                        "C^M_13": [0.0, 1e-18, -1e-18, 0.0]}, paper)
    by = {r.component: r.scatter for r in rep.rows}
    assert by["C^M_11"]["verdict"] == "within"          # |6.9 - 2.5| = 4.4 < 4.593
    assert by["C^M_22"]["verdict"] == "within"          # 4.6: outside 4.593, inside 4.593 + 0.05 (rounding)
    assert by["C^M_33"]["verdict"] == "outside"         # 4.7 > 4.643
    assert by["C^M_12"]["verdict"] == "within" and by["C^M_12"]["paper_in_ci"] is True   # 2.0 < 2.054 + 0.05
    assert by["C^M_11"]["paper_in_ci"] is False
    assert by["C^M_13"]["zero"] is True and by["C^M_13"]["verdict"] is None
    for sc in by.values():
        assert sc["rounding"] == pytest.approx(0.05)
    f = findings.scatter_findings(rep)
    assert len(f) == 1 and f[0]["topic"] == ("Tables 2-4, tridisperse N = 288: differences against the scatter "
                                             "between packings")
    # the headline says the counts; the table the entries outside, per group
    assert f[0]["text"].startswith("3 of 4 entries lie within the scatter between packings") and \
        ", 1 outside." in f[0]["text"]
    header, rows = f[0]["table"]
    assert header[:3] == ["table, tensor, column", "within", "outside"]
    outside = " ".join(str(r[3]) for r in rows)
    assert f"C^M_33 7.2 vs 2.5 +- {pred:.2g} GPa" in outside and "C^M_11" not in outside
    assert "1 entry is zero in every packing, by symmetry, and not judged." in f[0]["text"]
    # rendered as a headline, a list and a table, not one paragraph
    from grainmech.runtime.report.render import finding_lines

    lines = finding_lines(1, f[0])
    assert lines[0].startswith("1. **Tables 2-4") and lines[1].startswith("   - ")
    assert any(ln.startswith("   | Table 2 C^M RVE | ") for ln in lines)


def test_one_seed_gives_no_verdict_and_the_finding_says_so():
    from grainmech.runtime.report import findings

    rep = _constructed({"C^M_11": [17.0]}, {"C^M_11": 17.7}, seeds=(2015,))
    sc = rep.rows[0].scatter
    assert sc["n"] == 1 and sc["half_width"] is None and sc["verdict"] is None
    f = findings.scatter_findings(rep)
    assert "One seed only (2015)" in f[0]["text"]


def test_the_seeds_and_the_store_place_are_the_documented_ones():
    # docs/ensembles.md "The reproduction": 8 seeds per size, --quick 2 seeds of N = 288, the store in OUT/store
    from grainmech.runtime.report import reproduce, seeds

    assert (seeds.DEFAULT_SEEDS, seeds.QUICK_SEEDS, reproduce.QUICK_SIZES) == (8, 2, (288,))
    doc = (ROOT / "docs" / "ensembles.md").read_text()
    section = doc.split("## The reproduction (`grainmech reproduce`)", 1)[1].split("\n## ", 1)[0]
    assert "every size for 8 seeds" in section and "`--quick`: 2 seeds of N = 288" in section
    assert "`OUT/store/` (default `reproduction/store/`)" in section


def test_bad_reproduce_options_are_refused_before_any_work(tmp_path, capsys):
    from grainmech.runtime.cli import main

    out = tmp_path / "rep"
    assert main(["reproduce", "--seeds", "0", "--out", str(out)]) != 0
    assert "--seeds: expected an integer >= 1, got 0" in capsys.readouterr().err
    assert main(["reproduce", "--workers", "0", "--out", str(out)]) != 0
    assert "--workers: expected an integer >= 1, got 0" in capsys.readouterr().err
    # a store inside the report folder, other than OUT/store, would be replaced with the report
    assert main(["reproduce", "--store", str(out / "elsewhere"), "--out", str(out)]) != 0
    assert "which each run replaces whole" in capsys.readouterr().err
    assert not out.exists()


def test_table_1_says_at_which_diameter_its_A_is(quick_report):
    # the printed A of B and C are those of unit cells 1 mm high (findings): d = 1/(2 sqrt 3) and 1/(3 sqrt 3) mm
    # by hand, to the rounding of the printed A (1e-3 mm); the table's header line names the diameters it used
    out, _ = quick_report
    md = (out / "table1.md").read_text()
    meta = json.loads((out / "report.json").read_text())["meta"]
    for name, d in (("B", 1 / (2 * math.sqrt(3))), ("C", 1 / (3 * math.sqrt(3)))):
        fit = meta[f"diameter_fit_mm_{name}"]
        assert abs(fit - d) < 1e-3 and f"{name} at d = {fit:.4g} mm" in md


def _cauchy_limit_by_hand(k_n: float, k_s: float, branch: int) -> float:
    """|k| [1/mm] where Cauchy's frequency leaves the discrete one of the monatomic hexagonal lattice (bond
    d = 1 mm along x1) by 1 %, along x1, on one branch (0: longitudinal, u1; 1: transverse, u2): the dynamical matrix
    sum_b 2 (1 - cos k.l_b) (k_n n n + k_s t t) / m over the three bond directions, diagonal along x1, and
    Cauchy's omega^2 = c k^2 with c its k -> 0 limit (the mass cancels in the ratio)."""
    from scipy.optimize import brentq

    def omega2(k):
        D = np.zeros((2, 2))
        for t in (0.0, np.pi / 3, 2 * np.pi / 3):
            n, tt = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
            D += 2.0 * (1.0 - np.cos(k * n[0])) * (k_n * np.outer(n, n) + k_s * np.outer(tt, tt))
        return D[branch, branch]

    c = omega2(1e-4) / 1e-8
    return brentq(lambda k: np.sqrt(c * k * k / omega2(k)) - 1.01, 0.05, 2.0)


def test_the_waves_section_sets_every_continuum_beside_the_assembly(quick_report):
    out, _ = quick_report
    doc = json.loads((out / "report.json").read_text())
    val = doc["waves"]["validity"]
    assert val["quick"] is True and val["directions_deg"] == [0.0, 45.0, 90.0]
    cases = {c["assembly"]: c for c in val["cases"]}
    assert list(cases) == ["hexagonal, K_s = 0", "A", "B", "C"]
    for name, c in cases.items():
        assert set(c["summary"]) == {"cauchy", "gradient", "micromorphic", "inertia_gradient_longwave", "inertia_gradient",
                                     "cosserat"}
        # G = 0: the Cosserat energy is indefinite on A, B, C, and the lattice has no rotations at all (K_s = 0)
        why = c["summary"]["cosserat"]["refused"]
        assert ("curvature stiffness B is not positive definite" in why) if name != "hexagonal, K_s = 0" \
            else "no rotations" in why
        for m in ("cauchy", "micromorphic", "inertia_gradient_longwave", "inertia_gradient"):
            s = c["summary"][m]
            assert s["stable"] is True and [t["tol"] for t in s["tolerances"]] == [0.01, 0.05]
            lo, hi = s["tolerances"][0]["wavelength_range_d"]
            assert 2.0 <= lo <= hi and s["tolerances"][0]["directions"] == 3
        # the strain-gradient model with the long-wave A (which softens: an indefinite A) is unstable
        assert c["summary"]["gradient"]["stable"] is False
    # Cauchy's 1 % limit along x1, by hand from the closed-form lattice dispersion: on the lattice (K_s = 0) the
    # longitudinal branch leaves first; the sampled |k| (24 from 0 to the zone boundary) is the last one before
    # the hand limit, so the reported wavelength is at least 2 pi / k* and less than 2 pi / (k* - step)
    for name, k_s in (("hexagonal, K_s = 0", 0.0), ("A", 8.75)):
        row = [r for r in cases[name]["models"]["cauchy"]["directions"] if r["angle_deg"] == 0.0][0]
        k_star = min(_cauchy_limit_by_hand(17.5, k_s, b) for b in ((0, 1) if k_s == 0.0 else (0,)))
        step = 2 * np.pi / row["zone_boundary_d"] / (val["n_k"] - 1)
        lam = row["validity"][0]["wavelength_in_diameters"]
        assert lam >= 2 * np.pi / k_star * (1 - 1e-9)
        if k_s == 0.0:              # on A the transverse branch turns the grains (not this closed form): only the bound of the longitudinal one
            assert lam < 2 * np.pi / (k_star - step)
    md = (out / "waves.md").read_text()
    assert "### Where each continuum follows the assembly" in md and "--quick: 3 judged directions" in md
    assert "fewer than the full reproduction's 12 with 32" in md
    assert "**Continua beside the assembly.**" in md and "times shorter than Cauchy's 1 % wavelength" in md
    assert "refused: identify_cosserat" in md
