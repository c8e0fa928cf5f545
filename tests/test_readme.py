"""The README's Python example runs as printed, and its numbers are checked against independent values:
Table 1 of the paper (as printed, `derive/data/paper_tables.csv`) and the hand-derived Lame constants
of a uniform 3-D contact distribution."""

import csv
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _readme_python() -> str:
    text = (ROOT / "README.md").read_text()
    return text.split("From Python:", 1)[1].split("```python", 1)[1].split("```", 1)[0]


def _table1(component: str, assembly: str) -> float:
    rows = (ROOT / "derive" / "data" / "paper_tables.csv").read_text().splitlines()
    for r in csv.DictReader([ln for ln in rows if not ln.startswith("#")]):
        if r["table"] == "1" and r["component"] == component and r["assembly"] == assembly:
            return float(r["value"])
    raise KeyError(component)


def test_the_readme_python_example_runs_and_matches_table_1_and_hand_lame_constants():
    ns: dict = {}
    exec(compile(_readme_python(), "README.md", "exec"), ns)
    # Table 1 prints C^M of assembly B to one decimal (GPa)
    for comp, (i, j) in {"C^M_11": (0, 0), "C^M_22": (1, 1), "C^M_33": (2, 2)}.items():
        assert abs(ns["res"].C_M[i, j] - _table1(comp, "B")) <= 0.05 + 1e-12, comp
    # 3-D isotropic: lambda = l^2 N_p (k_n - k_s)/15, mu = l^2 N_p (2 k_n + 3 k_s)/30 (the average of
    # n_i n_j n_k n_l over the sphere is (d_ij d_kl + d_ik d_jl + d_il d_jk)/15), with l^2 N_p = 1
    k_n, k_s = 17.5, 8.75
    lam, mu = (k_n - k_s) / 15, (2 * k_n + 3 * k_s) / 30
    expected = np.zeros((6, 6))
    expected[:3, :3] = lam
    expected[np.arange(3), np.arange(3)] = lam + 2 * mu
    expected[np.arange(3, 6), np.arange(3, 6)] = mu
    np.testing.assert_allclose(ns["C"], expected, rtol=1e-13, atol=1e-13)
    # Bloch branches: real, ascending, finite
    w = ns["w"]
    assert np.all(np.isfinite(w)) and np.all(np.diff(w, axis=1) >= 0)
