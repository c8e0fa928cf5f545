"""The README as a new user meets it: two Quickstart commands, examples that run as printed and give
the values of independent sources, a speed table generated from the recorded benchmarks, links that
resolve, and a length a reader takes in.

References: Table 1 of the paper (as printed, `derive/data/paper_tables.csv`); the isotropic closed
forms by hand (the moments of a uniform circle and sphere); the recorded benchmark runs in
`docs/bench/` (the speed table must be exactly what `grainmech bench --readme` writes from them).
"""

import csv
import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _table1(component: str, assembly: str) -> float:
    rows = (ROOT / "derive" / "data" / "paper_tables.csv").read_text().splitlines()
    for r in csv.DictReader([ln for ln in rows if not ln.startswith("#")]):
        if r["table"] == "1" and r["component"] == component and r["assembly"] == assembly:
            return float(r["value"])
    raise KeyError(component)


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_the_quickstart_is_two_commands_and_the_second_is_ci_s_test_command():
    quick = README.split("## Quickstart", 1)[1].split("```", 2)[1].strip().splitlines()
    assert len(quick) == 2 and "grainmech reproduce" in quick[0] and quick[0].startswith("pip install")
    ci = (ROOT / ".ci" / "run").read_text()
    assert quick[1] in ci.splitlines()


def test_the_readme_python_examples_run_and_give_independent_values():
    ns: dict = {}
    for block in _blocks("python"):
        exec(compile(block, "README.md", "exec"), ns)
    # isotropic 2-D closed form by hand: <n n n n> over the circle = (dd + dd + dd)/8, <n n> = d/2, so with
    # l^2 N_p = 2 sqrt 3: C11 = l^2 N_p (3 k_n + k_s)/8, C12 = l^2 N_p (k_n - k_s)/8, C33 = l^2 N_p (k_n + k_s)/8
    k_n, k_s, L = 17.5, 8.75, 2 * np.sqrt(3)
    np.testing.assert_allclose(ns["C"], [[L * (3 * k_n + k_s) / 8, L * (k_n - k_s) / 8, 0],
                                         [L * (k_n - k_s) / 8, L * (3 * k_n + k_s) / 8, 0],
                                         [0, 0, L * (k_n + k_s) / 8]], rtol=1e-14, atol=1e-13)
    # ... which is Table 1's C^M of the hexagonal assembly A to its printed digit (one decimal in the csv)
    assert abs(ns["C"][0, 0] - _table1("C^M_11", "A")) <= 0.05 + 1e-12
    # Table 1 prints C^M of assembly B to one decimal (GPa)
    for comp, (i, j) in {"C^M_11": (0, 0), "C^M_22": (1, 1), "C^M_33": (2, 2)}.items():
        assert abs(ns["res"].C_M[i, j] - _table1(comp, "B")) <= 0.05 + 1e-12, comp
    # 3-D isotropic: lambda = (k_n - k_s)/15, mu = (2 k_n + 3 k_s)/30 at l^2 N_p = 1 (the average of
    # n_i n_j n_k n_l over the sphere is (d_ij d_kl + d_ik d_jl + d_il d_jk)/15)
    lam, mu = (k_n - k_s) / 15, (2 * k_n + 3 * k_s) / 30
    expected = np.zeros((6, 6))
    expected[:3, :3] = lam
    expected[np.arange(3), np.arange(3)] = lam + 2 * mu
    expected[np.arange(3, 6), np.arange(3, 6)] = mu
    np.testing.assert_allclose(ns["C3"], expected, rtol=1e-13, atol=1e-13)
    # Bloch branches: real, ascending, finite; the fits name the constants of their dimension
    w = ns["w"]
    assert np.all(np.isfinite(w)) and np.all(np.diff(w, axis=1) >= 0)
    assert set(ns["fit"].constants) == {"K_n^M", "K_s^M", "K_ns^M"}
    assert set(ns["fit3"].constants) == {"K_n^M", "K_s^M"}
    assert ns["r"].C_M.shape == (6, 6) and ns["r"].A.shape == (27, 27)


def test_the_speed_table_is_generated_from_the_recorded_runs():
    from grainmech.runtime.bench.summary import README_BEGIN, README_END, readme_table, recorded_docs

    block = README.split(README_BEGIN, 1)[1].split(README_END, 1)[0].strip()
    assert block == readme_table(recorded_docs()), "regenerate it: grainmech bench --readme README.md"
    # every recorded run with goals has its rows (the JSON files are the source, not a copy)
    docs = recorded_docs()
    assert docs and all(f"| {name}" in block for name in docs)


def test_every_command_and_link_of_the_readme_exists():
    from grainmech.runtime.cli import SUBCOMMANDS

    code = "\n".join(re.findall(r"```\w*\n(.*?)```", README, flags=re.S))
    commands = re.findall(r"`grainmech ([a-z][a-z-]+)", README) + re.findall(r"^grainmech ([a-z][a-z-]+)", code, flags=re.M)
    assert {"reproduce", "derive", "check-appendix", "identify", "invert", "dispersion", "run", "bench"} <= set(commands)
    assert set(commands) <= set(SUBCOMMANDS), set(commands) - set(SUBCOMMANDS)
    for link in re.findall(r"\]\(([^)#]+)\)", README):
        assert (ROOT / link).exists(), link
    for path in re.findall(r"`((?:docs|runtime|derive|generated)/[\w/.-]+)`", README):
        assert (ROOT / path).exists(), path


def test_the_readme_is_a_guide_not_a_notebook():
    assert len(README.splitlines()) < 180                   # the goal: under 180 lines
    # no figure of merit typed into the prose: numbers with a time or memory unit appear only in the
    # generated table
    prose = README.split("<!-- speed table", 1)[0] + README.split("<!-- end of speed table -->", 1)[1]
    assert not re.findall(r"\b\d+(?:\.\d+)?\s?(?:s|min|GB|MB|GiB)\b", prose)
