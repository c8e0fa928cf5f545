"""The waves section of the report (runtime.report.waves) on the paper's assemblies."""

import numpy as np

from grainmech.runtime.report.waves import waves_markdown, waves_section


def test_waves_section_on_A_B_C_sets_long_wave_and_paper_A_side_by_side():
    md, data = waves_section(sizes=())
    rows = {r["assembly"]: r for r in data["rows"]}
    for name in "ABC":
        u, s = rows[f"{name} unit cell"], rows[f"{name} 2x2"]
        np.testing.assert_allclose(s["c_x1"], u["c_x1"], rtol=1e-10)
        np.testing.assert_allclose(s["A111111"]["longwave"], u["A111111"]["longwave"], rtol=1e-9)
        # the long-wave constant is the fitted Lambda_11[n1^4]: along x1 the upper (longitudinal) branch's d
        # on these lattices (a_b = e1 at n = e1 and Lambda_11(e1) = A_111111)
        assert np.isclose(u["A111111"]["longwave"], u["d_x1_total"][1], rtol=1e-8)
    assert rows["A unit cell"]["d_range"][1] < 0                  # the hexagonal lattice softens
    assert rows["A unit cell"]["A111111"]["periodic"] > 0          # the experiments' A stiffens
    assert "| assembly | N | c (x1): T, L |" in md and "Size objectivity" in md
    assert "lower (transverse) then upper (longitudinal)" in md and "d = 1 mm" in md
    # round-off is printed as 0: A's unit cell has d inertia of its longitudinal branch ~1e-34 kN against a
    # d total of ~1.8 kN (the hexagonal lattice has no internal relaxation along x1)
    a_row = [ln for ln in md.splitlines() if ln.startswith("| A unit cell |")][0]
    cells = [c.strip() for c in a_row.split("|")]
    assert cells[6].endswith(", 0") and "e-3" not in a_row
    assert waves_markdown(data) == md
    # the consistent long-wave form beside eq. (31a): by hand, the k^4 term of 1 - cos(k.l) is -(k.l)^4/24 against
    # the (k.l)^4/8 of eq. (31a)'s squared second-order term, so A^c = -(1/3) A^g at the same fabric; on A (one
    # grain per primitive cell, no internal relaxation) it is the exact long-wave A_111111 (= d_L along x1)
    for name in "ABC":
        a = rows[f"{name} unit cell"]["A111111"]
        assert np.isclose(a["consistent_fabric"], -a["eq31a_fabric"] / 3, rtol=1e-12)
    assert np.isclose(rows["A unit cell"]["A111111"]["consistent_fabric"], rows["A unit cell"]["d_x1_total"][1],
                      rtol=1e-9)
    assert "consistent closed form, fabric" in md and "d = Lambda - c l^2" in md


def test_seed_statistics_mean_std_and_slope_by_hand():
    from grainmech.runtime.report.waves import seed_markdown, seed_statistics

    def row(n, cT, dL, paper):
        return {"n_grains": n, "c_x1": [cT, 2 * cT], "d_x1_total": [-1.0, dL],
                "A111111": {"longwave": dL, "paper": paper, "periodic": 3.0, "eq31a_fabric": 7.0}}

    rows = [row(100, 1.0, -2.0, 4.0), row(100, 3.0, -4.0, 4.0), row(400, 2.0, -3.0, 2.0), row(400, 2.0, -3.0, 2.0)]
    st = seed_statistics(rows)
    assert st["sizes"] == [100, 400] and st["n_seeds"] == [2, 2]
    q = st["quantities"]["c_T (x1)"]
    assert q["mean"] == [2.0, 2.0] and np.isclose(q["std"][0], np.sqrt(2.0)) and q["std"][1] == 0.0
    assert np.isclose(q["slope"], 0.0)
    # paper A halves when N grows 4 times: slope log(1/2)/log(4) = -1/2
    assert np.isclose(st["quantities"]["A_111111 paper (eq. 27)"]["slope"], -0.5)
    assert st["quantities"]["d_L (x1)"]["mean"] == [-3.0, -3.0]
    md = "\n".join(seed_markdown(st))
    assert "| c_T (x1) | GPa | 2 +- 1.4 | 2 +- 0 | +0.00 |" in md


def _row(angle, lam1, lam5, whole1=False, stable=True, zone=2.0):
    v = lambda lam, tol, whole: {"tol": tol, "k_per_mm": None if lam is None else 2 * np.pi / lam,  # noqa: E731
                                 "omega_rad_s": None if lam is None else 1.0, "wavelength_in_diameters": lam,
                                 "whole_range": whole}
    return {"angle_deg": angle, "zone_boundary_d": zone, "min_overlap": 1.0, "stable": stable,
            "validity": [v(lam1, 0.01, whole1), v(lam5, 0.05, False)]}


def test_validity_summary_and_finding_from_hand_made_rows():
    from grainmech.runtime.report.wave_validity import NO_RANGE_REASON, finding, model_summary

    s = model_summary({"directions": [_row(0.0, 12.0, 5.0), _row(15.0, 14.0, 6.0, whole1=True)]})
    assert s["stable"] is True
    assert s["tolerances"][0] == {"tol": 0.01, "directions": 2, "judged": 2, "to_zone_boundary": 1,
                                  "wavelength_range_d": [12.0, 14.0]}
    missed = model_summary({"directions": [_row(0.0, None, 5.0, stable=False)]})
    assert missed["stable"] is False and missed["tolerances"][0]["wavelength_range_d"] is None
    assert missed["tolerances"][0]["null"] == NO_RANGE_REASON
    assert model_summary({"refused": "B is indefinite"}) == {"refused": "B is indefinite"}

    def case(name, models):
        return {"assembly": name, "models": models, "summary": {m: model_summary(me) for m, me in models.items()}}

    # the lattice: the stable model reaches 2.5 d along 0 deg; along 15 deg it stays within 1 % to the zone
    # boundary at 3.5 d; the unstable one (shorter) is not the best
    lattice = {"cauchy": {"directions": [_row(0.0, 12.0, 5.0), _row(15.0, 13.0, 5.5)]},
               "gradient": {"directions": [_row(0.0, 1.0, 1.0, stable=False), _row(15.0, 1.0, 1.0, stable=False)]},
               "inertia_gradient": {"directions": [_row(0.0, 2.5, 2.0), _row(15.0, 3.5, 3.5, whole1=True, zone=3.5)]},
               "cosserat": {"refused": "B is indefinite"}}
    # A: along 15 deg the range ends at 4 d before the zone boundary: 3 d not reached there
    a = {"cauchy": {"directions": [_row(0.0, 12.0, 5.0), _row(15.0, 12.0, 5.0)]},
         "inertia_gradient": {"directions": [_row(0.0, 2.5, 2.0), _row(15.0, 4.0, 3.0)]}}
    # B and C: Cauchy / best = 20/10, 30/10 (2-3 times) and 40/10, 40/10 (4 times)
    b = {"cauchy": {"directions": [_row(0.0, 20.0, 8.0), _row(15.0, 30.0, 9.0)]},
         "inertia_gradient": {"directions": [_row(0.0, 10.0, 5.0), _row(15.0, 10.0, 5.0)]}}
    c = {"cauchy": {"directions": [_row(0.0, 40.0, 8.0), _row(15.0, 40.0, 9.0)]},
         "micromorphic": {"directions": [_row(0.0, 10.0, 5.0), _row(15.0, 10.0, 5.0)]}}
    data = {"cases": [case("hexagonal, K_s = 0", lattice), case("A", a), case("B", b), case("C", c)]}
    text = finding(data)["text"]
    assert ("On hexagonal, K_s = 0 the best stable model, inertia_gradient, follows the assembly within 1 % down "
            "to 2.5-3.5 d: 3 d or shorter in 1 of 2 judged directions, within 1 % up to the zone boundary (longer "
            "than 3 d) in 1; it reaches 3 d wherever the cell's zone extends that far.") in text
    assert "On A the best stable model, inertia_gradient" in text and "it does not reach 3 d along 15 deg" in text
    assert "On B the best stable model, inertia_gradient, reaches 10 d within 1 %, 2.00-3.00 times shorter" in text
    assert "3 times or more in 1 of 2 directions" in text
    assert "On C the best stable model, micromorphic" in text and "4.00-4.00 times shorter" in text
    assert "3 times or more in every direction" in text


def test_the_wave_validity_record_and_the_report_share_one_summary():
    # tools/wave_validity.py prints the report layer's summary of its record; the record's numbers are those
    # docs/dispersion.md quotes (its table "Validity", inertia-gradient and Cauchy columns)
    import importlib.util
    import json
    from pathlib import Path

    from grainmech.runtime.report.wave_validity import model_summary, summary_lines

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("wave_validity_tool", root / "tools" / "wave_validity.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    doc = json.loads((root / "docs" / "bench" / "wave_validity.json").read_text())
    assert tool.summary(doc) == summary_lines(doc)
    by = {c["assembly"]: c for c in doc["cases"]}
    page = (root / "docs" / "dispersion.md").read_text()
    page = page.split("## Inertia gradients: a stable continuum that softens", 1)[1].split("\n## ", 1)[0]
    for name in ("hexagonal, K_s = 0", "A", "B", "C"):
        cells = []
        for m in ("cauchy", "inertia_gradient"):
            t1, t5 = model_summary(by[name]["models"][m])["tolerances"]
            cells.append("{:.3g}-{:.3g} d / {:.3g}-{:.3g} d".format(*t1["wavelength_range_d"], *t5["wavelength_range_d"]))
        row = [ln for ln in page.splitlines() if ln.startswith(f"| {name} |")][0]
        assert cells[0] in row and cells[1] in row, (name, cells, row)
