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

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "reproduction"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "grainmech", "reproduce", "--quick", "--json", "--no-figures",
                           "--out", str(out)], capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr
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
    assert set(payload) == {"tables", "findings"}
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
    assert "Tables 2-4, tridisperse N = 288: packing protocol" in topics
    r = _row(payload, "2", "C^M_11", "288", "RVE")
    assert abs(r["ours"] - 17.7) / 17.7 < 0.05
    k = _row(payload, "4", "K_n^M", "288")
    assert abs(k["ours"] - 16.8) / 16.8 < 0.05
