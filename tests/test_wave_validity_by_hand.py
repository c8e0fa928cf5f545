"""The report's validity table per model (runtime/report/wave_validity.py) on branch records made by hand: the rows
per model and direction, their summaries and text lines, the acoustic pair of a model with optical branches, the
figure's curves, the best stable model, the finding's sentences, the table and the section's data with the study
replaced by a stand-in that returns a hand-made record."""

import math

import numpy as np
import pytest

from grainmech.runtime.mechanics import wave_models
from grainmech.runtime.report import wave_validity as wv


def _v(lam, tol, whole=False):
    """One validity entry as ``Validity.to_dict`` writes it, of wavelength ``lam`` mean diameters (None: no range)."""
    return {"tol": tol, "k_per_mm": None if lam is None else 2 * math.pi / lam,
            "omega_rad_s": None if lam is None else 1000.0, "wavelength_in_diameters": lam, "whole_range": whole}


def _row(angle, lam1, lam5, whole1=False, whole5=False, stable=True):
    """A row of :func:`per_model` (zone boundary and overlap are not read by the summaries)."""
    return {"angle_deg": angle, "zone_boundary_d": 2.0, "min_overlap": 1.0, "stable": stable,
            "validity": [_v(lam1, 0.01, whole1), _v(lam5, 0.05, whole5)]}


def test_the_cases_are_the_central_spring_lattice_and_assemblies_a_b_c():
    from grainmech.runtime.assembly import hexagonal, paper_assembly

    got = wv.cases()
    assert [(name, ks) for name, _, ks in got] == [("hexagonal, K_s = 0", 0.0), ("A", 8.75), ("B", 8.75), ("C", 8.75)]
    refs = [hexagonal(1, 2), paper_assembly("A"), paper_assembly("B"), paper_assembly("C")]
    for (_, asm, _), ref in zip(got, refs):
        assert asm.name == ref.name and asm.n_grains == ref.n_grains
        assert np.array_equal(asm.centres, ref.centres) and np.array_equal(asm.cell, ref.cell)
    assert [a.n_grains for _, a, _ in got] == [2, 2, 7, 10]
    assert wv.MODELS == ("cauchy", "gradient", "micromorphic", "inertia_gradient_longwave", "inertia_gradient",
                         "cosserat")
    assert wv.TOLERANCES == (0.01, 0.05) and (wv.N_K, wv.QUICK_N_K) == (32, 24) and wv.GOAL_D == 3.0
    assert wv.QUICK_DIRECTIONS_DEG == (0.0, 45.0, 90.0) and wv.FIGURE_DIRECTIONS_DEG == (0.0, 45.0)
    assert wv.LATTICE_CASES == ("hexagonal, K_s = 0", "A") and wv.RATIO_CASES == ("B", "C")


def _study_record():
    """A ``wave_models.study`` record by hand: d = 1.25 mm, two directions (zone boundaries 2 and 4 / mm)."""
    v1, v5 = _v(8.0, 0.01), _v(4.0, 0.05, True)
    d0 = {"angle_deg": 0.0, "zone_boundary": 2.0, "acoustic_min_overlap": 0.99, "models": {
        "cauchy": {"stable": True, "validity": [v1, v5]},
        "gradient": {"stable": False, "validity": None, "null": "unstable along 0 deg"},
        "cosserat": {"refused": "", "stable": True, "validity": [v1, v5]},      # an empty refusal refuses nothing
        "micromorphic": {"stable": True, "validity": [v1, v5]}}}
    d1 = {"angle_deg": 15.0, "zone_boundary": 4.0, "acoustic_min_overlap": 0.5, "models": {
        "cauchy": {"stable": False, "validity": [v5, v1]},
        "gradient": {"stable": True, "validity": None},
        "cosserat": {"refused": None, "stable": True, "validity": [v1, v5]},
        "micromorphic": {"refused": "the curvature stiffness is indefinite"}}}
    return {"mean_diameter_mm": 1.25, "directions": [d0, d1]}, v1, v5


def test_per_model_rows_carry_the_zone_boundary_in_diameters_and_a_refusal_replaces_every_row():
    r, v1, v5 = _study_record()
    out = wv.per_model(r, ("micromorphic", "cauchy", "gradient", "cosserat"))
    assert list(out) == ["micromorphic", "cauchy", "gradient", "cosserat"]
    # refused along the second direction: the model's entry is the refusal alone, its first row dropped
    assert out["micromorphic"] == {"refused": "the curvature stiffness is indefinite"}
    # 2 pi / (zone boundary d) = 2 pi / 2.5 and 2 pi / 5 mean diameters
    z0, z1 = 2 * math.pi / 2.5, 2 * math.pi / 5.0
    assert out["cauchy"] == {"directions": [
        {"angle_deg": 0.0, "zone_boundary_d": pytest.approx(z0, rel=1e-15), "min_overlap": 0.99, "stable": True,
         "validity": [v1, v5]},
        {"angle_deg": 15.0, "zone_boundary_d": pytest.approx(z1, rel=1e-15), "min_overlap": 0.5, "stable": False,
         "validity": [v5, v1]}]}
    # a row without validity keeps the model's null (None where the record gives none)
    g = out["gradient"]["directions"]
    assert [row["null"] for row in g] == ["unstable along 0 deg", None] and [row["stable"] for row in g] == [False, True]
    assert all(row["validity"] is None for row in g)
    assert [set(row) for row in out["cosserat"]["directions"]] == [
        {"angle_deg", "zone_boundary_d", "min_overlap", "stable", "validity"}] * 2
    assert wv.per_model(r, ()) == {}


def test_a_summary_counts_judged_directions_and_is_stable_only_if_every_direction_is():
    me = {"directions": [
        {"angle_deg": 0.0, "stable": True, "validity": [_v(12.0, 0.01), _v(None, 0.05), _v(3.0, 0.2, True)]},
        {"angle_deg": 15.0, "stable": False, "validity": None},      # not judged, but unstable
        {"angle_deg": 30.0, "stable": True, "validity": [_v(14.0, 0.01, True), _v(None, 0.05), _v(2.0, 0.2, True)]}]}
    s = wv.model_summary(me, tolerances=(0.01, 0.05, 0.2))
    assert s == {"stable": False, "tolerances": [
        {"tol": 0.01, "directions": 2, "judged": 2, "to_zone_boundary": 1, "wavelength_range_d": [12.0, 14.0]},
        {"tol": 0.05, "directions": 0, "judged": 2, "to_zone_boundary": 0, "wavelength_range_d": None,
         "null": "no judged direction has a range of validity at this tolerance"},
        {"tol": 0.2, "directions": 2, "judged": 2, "to_zone_boundary": 2, "wavelength_range_d": [2.0, 3.0]}]}
    assert wv.NO_RANGE_REASON == "no judged direction has a range of validity at this tolerance"
    # the default tolerances are the table's two; one direction's range is [v, v]
    s = wv.model_summary({"directions": [_row(0.0, 5.0, 2.5, whole5=True)]})
    assert s == {"stable": True, "tolerances": [
        {"tol": 0.01, "directions": 1, "judged": 1, "to_zone_boundary": 0, "wavelength_range_d": [5.0, 5.0]},
        {"tol": 0.05, "directions": 1, "judged": 1, "to_zone_boundary": 1, "wavelength_range_d": [2.5, 2.5]}]}
    assert wv.model_summary({"refused": "indefinite", "directions": []}) == {"refused": "indefinite"}
    # no judged direction at all: every count 0
    s = wv.model_summary({"directions": [{"angle_deg": 0.0, "stable": True, "validity": None}]})
    assert [(t["directions"], t["judged"], t["wavelength_range_d"]) for t in s["tolerances"]] == [(0, 0, None)] * 2


def test_summary_lines_word_for_word():
    doc = {"cases": [
        {"assembly": "X", "models": {"cauchy": {"directions": [_row(0.0, 12.34, None), _row(15.0, 140.0, None,
                                                                                            whole1=True)]},
                                     "cosserat": {"refused": "B is indefinite"},
                                     "gradient": {"directions": [_row(0.0, 3.0, 1.0)]}}},
        {"assembly": "Y", "models": {"inertia_gradient": {"directions": [_row(0.0, 2.0, 1.5, stable=False)]}}}]}
    assert wv.summary_lines(doc) == [
        "X:",
        "  cauchy           1 %: 12.3 .. 140 d over 2 directions (1 to the zone boundary)",
        "  cauchy           5 %: none over 0 directions (0 to the zone boundary)",
        "  cosserat         refused: B is indefinite",
        "  gradient         1 %: 3 .. 3 d over 1 directions (0 to the zone boundary)",
        "  gradient         5 %: 1 .. 1 d over 1 directions (0 to the zone boundary)",
        "Y:",
        "  inertia_gradient 1 %: 2 .. 2 d over 1 directions (0 to the zone boundary), unstable",
        "  inertia_gradient 5 %: 1.5 .. 1.5 d over 1 directions (0 to the zone boundary), unstable"]


def test_one_blas_thread_limits_every_blas_library_to_one_thread_within_it():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    import scipy.linalg  # noqa: F401  (its BLAS is loaded before the outer limit, as the context loads it)

    with threadpoolctl.threadpool_limits(limits=2):
        with wv.one_blas_thread():
            blas = [i for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]
            assert blas and all(i["num_threads"] == 1 for i in blas)


def test_the_acoustic_pair_of_a_model_is_its_two_branches_nearest_the_discrete_pair_at_the_first_nonzero_k():
    e = {"k": [0.0, 1.0, 2.0], "acoustic_omega": [[0.0, 0.0], [100.0, 300.0], [200.0, 600.0]]}
    # two branches: as given, None as NaN
    w = wv.acoustic_pair(e, {"omega": [[0.0, 0.0], [99.0, None], [201.0, 590.0]]})
    assert w.shape == (3, 2) and w.dtype == float and np.isnan(w[1, 1])
    assert np.array_equal(np.nan_to_num(w, nan=-1.0), [[0.0, 0.0], [99.0, -1.0], [201.0, 590.0]])
    # four: at k = 1 (the first nonzero) column 1 (105) is nearest 100 and column 0 (290) nearest 300; column 3 is
    # imaginary there (None, NaN: never chosen); at k = 0 every ratio is 0/0 or x/0 and must not be read
    me = {"omega": [[0.0, 0.0, 50.0, 80.0], [290.0, 105.0, 900.0, None], [580.0, 210.0, 1800.0, 1.0]]}
    w = wv.acoustic_pair(e, me)
    assert np.array_equal(w, [[0.0, 0.0], [290.0, 105.0], [580.0, 210.0]])     # in column order, not pick order
    # both discrete branches nearest one column: that column once; the last discrete branch read is index 1
    w = wv.acoustic_pair(e, {"omega": [[0.0, 1.0, 2.0], [5000.0, 310.0, 120.0], [1.0, 2.0, 3.0]]})
    assert np.array_equal(w, [[1.0, 2.0], [310.0, 120.0], [2.0, 3.0]])
    w = wv.acoustic_pair(e, {"omega": [[0.0, 1.0, 2.0], [5000.0, 150.0, 2000.0], [1.0, 2.0, 3.0]]})
    assert np.array_equal(w, [[1.0], [150.0], [2.0]])
    # integer frequencies (a hand-made record) are read as floats
    w = wv.acoustic_pair(e, {"omega": [[0, 0], [99, 301], [201, 590]]})
    assert w.dtype == float and np.array_equal(w, [[0.0, 0.0], [99.0, 301.0], [201.0, 590.0]])


def test_curves_keep_the_figures_directions_and_each_drawn_models_pair_and_one_percent_limit():
    k = [0.0, 1.0]
    disc = [[0.0, 0.0], [100.0, 200.0]]

    def direction(angle):
        return {"angle_deg": angle, "k": k, "acoustic_omega": disc, "models": {
            "cauchy": {"omega": [[0.0, 0.0], [101.0, None]], "validity": [_v(6.0, 0.01), _v(3.0, 0.05)]},
            "gradient": {"omega": [[0.0, 0.0], [100.0, 190.0]], "validity": None},
            "micromorphic": {"omega": [[0.0, 0.0], [100.0, 200.0]], "validity": [_v(None, 0.01)]},
            "cosserat": {"refused": "indefinite", "omega": disc},
            "inertia_gradient": {"omega": None, "validity": None},
            # after a refused and an undrawn model: an optical branch beside the acoustic pair, which is kept
            "relaxed": {"omega": [[0.0, 0.0, 900.0], [99.0, 205.0, 950.0]], "validity": None}}}

    r = {"directions": [direction(a) for a in (0.0, 45.0 + 1e-10, 2e-9, 1e-9, 90.0)]}
    models = ("cauchy", "gradient", "micromorphic", "cosserat", "inertia_gradient", "relaxed")
    out = wv.curves(r, models)
    # within 1e-9 deg (strictly) of 0 or 45: 1e-9 and 2e-9 are not
    assert [c["angle_deg"] for c in out] == [0.0, 45.0 + 1e-10]
    lim = {"k_per_mm": 2 * math.pi / 6.0, "omega_rad_s": 1000.0, "wavelength_in_diameters": 6.0}
    assert out[0] == {"angle_deg": 0.0, "k_per_mm": k, "acoustic_omega": disc, "models": {
        "cauchy": {"omega": [[0.0, 0.0], [101.0, None]], "limit_1pc": lim},
        "gradient": {"omega": [[0.0, 0.0], [100.0, 190.0]], "limit_1pc": None},
        "micromorphic": {"omega": [[0.0, 0.0], [100.0, 200.0]], "limit_1pc": None},
        "relaxed": {"omega": [[0.0, 0.0], [99.0, 205.0]], "limit_1pc": None}}}
    assert [c["angle_deg"] for c in wv.curves(r, models, directions_deg=(90.0,))] == [90.0]
    assert list(wv.curves(r, ("cauchy",))[0]["models"]) == ["cauchy"]


def test_the_span_prints_one_value_when_both_ends_agree_to_three_digits():
    assert wv.wavelength_span(None) == "-"
    assert wv.wavelength_span([2.0, 3.0]) == "2-3 d" and wv.wavelength_span([2.0, 2.0004]) == "2 d"
    assert wv.wavelength_span([1.2345, 1.2349]) == "1.23 d" and wv.wavelength_span([0.5, 12.5]) == "0.5-12.5 d"


def _case(name, models):
    return {"assembly": name, "models": models, "summary": {m: wv.model_summary(me) for m, me in models.items()}}


def test_the_best_stable_model_has_the_shortest_longest_wavelength_over_directions_with_a_range_everywhere():
    c = _case("X", {
        "cauchy": {"directions": [_row(0.0, 9.0, 5.0), _row(15.0, 5.0, 5.0)]},          # longest 9
        "gradient": {"directions": [_row(0.0, 1.0, 1.0, stable=False), _row(15.0, 1.0, 1.0)]},   # unstable
        "cosserat": {"refused": "indefinite"},
        "micromorphic": {"directions": [_row(0.0, 1.0, 1.0), _row(15.0, None, 1.0)]},  # no 1 % range along 15
        "inertia_gradient_longwave": {"directions": [{"angle_deg": 0.0, "stable": True, "validity": None}]},
        "inertia_gradient": {"directions": [_row(0.0, 4.0, 2.0), _row(15.0, 7.0, 2.0),
                                            {"angle_deg": 30.0, "stable": True, "validity": None}]},  # longest 7
        "relaxed": {"directions": [_row(0.0, 7.0, 1.0), _row(15.0, 2.0, 1.0)]}})       # 7 too: the first kept
    assert wv.best_stable(c) == ("inertia_gradient", {0.0: 4.0, 15.0: 7.0})
    assert wv.best_stable(_case("Y", {"cosserat": {"refused": "indefinite"}})) is None
    assert wv.best_stable(_case("Z", {"a": {"directions": [_row(0.0, 9.0, 5.0)]},
                                      "b": {"directions": [_row(0.0, 8.0, 5.0)]}})) == ("b", {0.0: 8.0})


def _lattices(lattice_models, a_models):
    return [_case("hexagonal, K_s = 0", lattice_models), _case("A", a_models)]


def test_the_finding_sentences_word_for_word():
    # the lattice: no stable model; A: 3.0 d exactly counts as reaching 3 d, 4 d up to the zone boundary is within
    lattice = {"gradient": {"directions": [_row(0.0, 1.0, 1.0, stable=False)]}}
    a = {"inertia_gradient": {"directions": [_row(0.0, 3.0, 2.0, whole1=True), _row(15.0, 4.0, 3.0, whole1=True),
                                             _row(30.0, 2.0, 1.0)]}}
    # B: no Cauchy range; C: Cauchy / best = 6/2 (3.0 exactly), 9/2; a direction without Cauchy's range is skipped
    b = {"inertia_gradient": {"directions": [_row(0.0, 2.0, 1.0)]}}
    c = {"cauchy": {"directions": [_row(0.0, 6.0, 3.0), _row(15.0, 9.0, 3.0), _row(30.0, None, 3.0)]},
         "micromorphic": {"directions": [_row(0.0, 2.0, 1.0), _row(15.0, 2.0, 1.0), _row(30.0, 2.5, 1.0)]}}
    f = wv.finding({"cases": _lattices(lattice, a) + [_case("B", b), _case("C", c)]})
    assert f == {"topic": "Continua beside the assembly", "text":
                 "On hexagonal, K_s = 0 no stable model has a 1 % range in every judged direction. "
                 "On A the best stable model, inertia_gradient, follows the assembly within 1 % down to 2-4 d: 3 d or "
                 "shorter in 2 of 3 judged directions, within 1 % up to the zone boundary (longer than 3 d) in 1; it "
                 "reaches 3 d wherever the cell's zone extends that far. "
                 "On B no stable model and Cauchy both have a 1 % range to compare. "
                 "On C the best stable model, micromorphic, reaches 2-2.5 d within 1 %, 3.00-4.50 times shorter than "
                 "Cauchy's 1 % wavelength per direction, 3 times or more in every direction."}
    # the lattice reaches 2 d; A misses 3 d along 15 and 30 deg (4 d and 5 d short of the zone boundary);
    # B: 2/1 and 4/1 (one of two at 3 or more); C: 2/1 and 2.9/1 (short of 3 everywhere)
    lattice = {"cauchy": {"directions": [_row(0.0, 2.0, 1.0, whole1=True)]}}
    a = {"cauchy": {"directions": [_row(0.0, 3.5, 2.0, whole1=True), _row(15.0, 4.0, 2.0), _row(30.0, 5.0, 2.0)]}}
    b = {"cauchy": {"directions": [_row(0.0, 2.0, 1.0), _row(15.0, 4.0, 1.0)]},
         "inertia_gradient": {"directions": [_row(0.0, 1.0, 1.0), _row(15.0, 1.0, 1.0)]}}
    c = {"cauchy": {"directions": [_row(0.0, 2.0, 1.0), _row(15.0, 2.9, 1.0)]},
         "gradient": {"directions": [_row(0.0, 1.0, 1.0), _row(15.0, 1.0, 1.0)]}}
    text = wv.finding({"cases": _lattices(lattice, a) + [_case("B", b), _case("C", c)]})["text"]
    assert text == (
        "On hexagonal, K_s = 0 the best stable model, cauchy, follows the assembly within 1 % down to 2 d: 3 d or "
        "shorter in 1 of 1 judged directions, within 1 % up to the zone boundary (longer than 3 d) in 0; it reaches "
        "3 d wherever the cell's zone extends that far. "
        "On A the best stable model, cauchy, follows the assembly within 1 % down to 3.5-5 d: 3 d or shorter in 0 of "
        "3 judged directions, within 1 % up to the zone boundary (longer than 3 d) in 1; it does not reach 3 d along "
        "15, 30 deg. "
        "On B the best stable model, inertia_gradient, reaches 1 d within 1 %, 2.00-4.00 times shorter than Cauchy's "
        "1 % wavelength per direction, 3 times or more in 1 of 2 directions. "
        "On C the best stable model, gradient, reaches 1 d within 1 %, 2.00-2.90 times shorter than Cauchy's 1 % "
        "wavelength per direction, short of 3 times in every direction.")


def _table_data(quick):
    models = {"cauchy": {"directions": [_row(0.0, 12.0, 5.0, whole1=True), _row(15.0, 14.0, 5.0)]},
              "gradient": {"directions": [_row(0.0, None, 2.0, stable=False)]},
              "cosserat": {"refused": "|B| is indefinite"}}
    cases = [_case(n, models) for n in ("hexagonal, K_s = 0", "A", "B", "C")]
    return {"quick": quick, "directions_deg": [0.0, 45.0, 90.0] if quick else [15.0 * j for j in range(12)],
            "n_k": 24 if quick else 32, "seconds": 12.4, "cases": cases}


def test_the_table_word_for_word():
    md = wv.validity_markdown(_table_data(True))
    lines = md.split("\n")
    assert lines[0] == "### Where each continuum follows the assembly" and lines[1] == "" and md.endswith(".\n")
    assert lines[2] == (
        "`wave_models.study` on the hexagonal lattice with central springs (`hexagonal(1, 2)`, K_s = 0) and "
        "assemblies A, B, C (K_n = 2 K_s = 17.5 kN/mm, G = 0, d = 1 mm), up to the first Brillouin zone of each "
        "cell; --quick: 3 judged directions (0, 45, 90 deg) with 24 wave vectors each, fewer than the full "
        "reproduction's 12 with 32. The discrete acoustic branches are followed by their modes. Each cell: the range "
        "over the judged directions of the wavelength (mean diameters) of the last |k| within 1 % / 5 % relative "
        "frequency error, and in brackets how many directions stay within it up to the zone boundary. The fitted "
        "inertia-gradient model (inertia_gradient) is fitted on the directions 7.5 + 15 j deg and judged only on the "
        "others; inertia_gradient_longwave has l^2 = -d/c from the long waves (every constant determined, none "
        "fitted); `stable`: energy (and inertia) positive in every judged direction. This part took 12 s.")
    assert lines[2].startswith(
        "`wave_models.study` on the hexagonal lattice with central springs (`hexagonal(1, 2)`, K_s = 0) and "
        "assemblies A, B, C (K_n = 2 K_s = 17.5 kN/mm, G = 0, d = 1 mm), up to the first Brillouin zone of each "
        "cell; --quick: 3 judged directions (0, 45, 90 deg) with 24 wave vectors each, fewer than the full "
        "reproduction's 12 with 32. The discrete acoustic branches are followed by their modes.")
    assert lines[2].endswith("`stable`: energy (and inertia) positive in every judged direction. This part took 12 s.")
    assert lines[3:6] == [
        "", "| case | cauchy | gradient | micromorphic | inertia_gradient_longwave | inertia_gradient | cosserat |",
        "|---|---|---|---|---|---|---|"]
    row = ("12-14 d (1) / 5 d (0); stable | - (0) / 2 d (0); unstable | - | - | - | refused: /B/ is indefinite |")
    assert lines[6:10] == [f"| {n} | " + row for n in ("hexagonal, K_s = 0", "A", "B", "C")]
    assert lines[10] == "" and lines[11].startswith("1. **Continua beside the assembly.** On hexagonal, K_s = 0 the "
                                                     "best stable model, cauchy, follows the assembly within 1 % down "
                                                     "to 12-14 d")
    # a summary with a third tolerance: the table shows the first two
    data = _table_data(True)
    data["cases"][0]["summary"]["cauchy"] = wv.model_summary(
        {"directions": [{"angle_deg": 0.0, "stable": True, "validity": [_v(9.0, 0.01), _v(4.0, 0.05), _v(2.0, 0.2)]}]},
        tolerances=(0.01, 0.05, 0.2))
    assert wv.validity_markdown(data).split("\n")[6].startswith("| hexagonal, K_s = 0 | 9 d (0) / 4 d (0); stable |")
    full = wv.validity_markdown(_table_data(False)).split("\n")[2]
    assert ("up to the first Brillouin zone of each cell; 12 judged directions every 15 deg with 32 wave vectors "
            "each. The discrete") in full


def _stand_in_study(calls):
    def study(asm, **kw):
        calls.append((asm, kw))
        e = {"angle_deg": 0.0, "zone_boundary": math.pi, "acoustic_min_overlap": 0.75, "k": [0.0, 1.0],
             "acoustic_omega": [[0.0, 0.0], [100.0, 200.0]],
             "models": {m: {"stable": True, "validity": [_v(4.0, 0.01, True), _v(2.0, 0.05)],
                            "omega": [[0.0, 0.0], [100.0, 201.0]]} for m in kw["models"]}}
        r = {"mean_diameter_mm": 2.0, "directions": [e]}
        if asm == "lattice":
            r["identified"] = {"inertia_gradient": {"fit": {"cost": 0.5}}}
        return r
    return study


def test_the_sections_data_are_the_studys_rows_summaries_and_curves_per_case(monkeypatch):
    calls = []
    monkeypatch.setattr(wave_models, "study", _stand_in_study(calls))
    monkeypatch.setattr(wv, "cases", lambda: [("hexagonal, K_s = 0", "lattice", 0.0), ("A", "a", 8.75)])
    data = wv.validity_data(quick=True, models=("cauchy",))
    assert [(asm, kw) for asm, kw in calls] == [
        ("lattice", {"k_n": 17.5, "k_s": 0.0, "directions_deg": (0.0, 45.0, 90.0), "models": ("cauchy",), "n_k": 24}),
        ("a", {"k_n": 17.5, "k_s": 8.75, "directions_deg": (0.0, 45.0, 90.0), "models": ("cauchy",), "n_k": 24})]
    seconds = data.pop("seconds")
    assert isinstance(seconds, float) and 0 <= seconds < 60
    cases = data.pop("cases")
    assert data == {"what": "validity ranges (1 %, 5 %) of the continua beside the assembly's acoustic branches, "
                            "followed by their modes, up to the cell's first Brillouin zone; wavelengths in mean "
                            "diameters",
                    "quick": True, "k_n": 17.5, "G": 0.0, "diameter_mm": 1.0, "directions_deg": [0.0, 45.0, 90.0],
                    "n_k": 24, "training_directions_deg": [7.5 + 15.0 * j for j in range(12)], "goal_d": 3.0,
                    "units": {"k": "1/mm", "omega": "rad/s", "wavelength": "mean grain diameters"}}
    # zone boundary pi / mm at d = 2 mm: a wavelength of 2 pi / (2 pi) = 1 diameter
    row = {"angle_deg": 0.0, "zone_boundary_d": 1.0, "min_overlap": 0.75, "stable": True,
           "validity": [_v(4.0, 0.01, True), _v(2.0, 0.05)]}
    summary = {"stable": True, "tolerances": [
        {"tol": 0.01, "directions": 1, "judged": 1, "to_zone_boundary": 1, "wavelength_range_d": [4.0, 4.0]},
        {"tol": 0.05, "directions": 1, "judged": 1, "to_zone_boundary": 0, "wavelength_range_d": [2.0, 2.0]}]}
    curve = {"angle_deg": 0.0, "k_per_mm": [0.0, 1.0], "acoustic_omega": [[0.0, 0.0], [100.0, 200.0]],
             "models": {"cauchy": {"omega": [[0.0, 0.0], [100.0, 201.0]],
                                   "limit_1pc": {"k_per_mm": 2 * math.pi / 4.0, "omega_rad_s": 1000.0,
                                                 "wavelength_in_diameters": 4.0}}}}
    assert cases == [{"assembly": name, "k_s": ks, "mean_diameter_mm": 2.0, "models": {"cauchy": {"directions": [row]}},
                      "summary": {"cauchy": summary}, "inertia_gradient_fit": fit, "curves": [curve]}
                     for name, ks, fit in (("hexagonal, K_s = 0", 0.0, {"cost": 0.5}), ("A", 8.75, None))]
    # the full judgement: every 15 deg with 32 wave vectors, every model by default
    calls.clear()
    full = wv.validity_data()
    assert full["quick"] is False and full["n_k"] == 32 and full["directions_deg"] == [15.0 * j for j in range(12)]
    assert calls[0][1] == {"k_n": 17.5, "k_s": 0.0, "directions_deg": wave_models.DIRECTIONS_DEG, "models": wv.MODELS,
                           "n_k": 32}


def test_the_section_is_the_table_of_its_data(monkeypatch):
    asked = []

    def data(quick=False):
        asked.append(quick)
        return _table_data(quick)

    monkeypatch.setattr(wv, "validity_data", data)
    md, got = wv.validity_section(quick=True)
    assert asked == [True] and got["quick"] is True and got["n_k"] == 24
    assert "| A | 12-14 d (1) / 5 d (0); stable | - (0) / 2 d (0); unstable |" in md and "--quick: 3 judged" in md
    md, got = wv.validity_section()
    assert asked == [True, False] and "12 judged directions every 15 deg with 32 wave vectors each" in md


def test_the_figure_draws_each_branch_in_its_models_style_and_hides_unused_panels():
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgba

    k = [0.0, 0.5, 1.5]                           # not the sample indices, which a line without x would take
    disc = [[0.0, 0.0], [100.0, 200.0], [150.0, 400.0]]
    curve = {"angle_deg": 0.0, "k_per_mm": k, "acoustic_omega": disc, "models": {
        "gradient": {"omega": [[0.0, 0.0], [0.5, -5.0], [None, 380.0]],
                     "limit_1pc": {"k_per_mm": 1.0, "omega_rad_s": 100.0, "wavelength_in_diameters": 2 * math.pi}},
        "relaxed": {"omega": disc, "limit_1pc": None}}}
    other = dict(curve, angle_deg=45.0)
    data = {"cases": [{"assembly": "P", "curves": [curve, other], "summary": {"cosserat": {"refused": "no"}}},
                      {"assembly": "Q", "curves": [curve]}]}
    fig = wv.figure_validity(data)
    try:
        # two distinct angles: two columns, three panels in two rows, the fourth hidden
        assert tuple(fig.get_size_inches()) == pytest.approx((6.6 * 2, 5.4 * 2), rel=1e-12)
        axes = fig.axes
        assert len(axes) == 4 and [ax.get_visible() for ax in axes] == [True, True, True, False]
        ax = axes[0]
        assert ax.get_title() == "P, direction 0 deg" and ax.title.get_fontsize() == 10
        assert axes[2].get_title() == "Q, direction 0 deg"
        lines = ax.get_lines()
        pts = [ln for ln in lines if ln.get_marker() == "o"]
        assert len(pts) == 2 and all(ln.get_markersize() == 3 and ln.get_color() == "k" for ln in pts)
        assert [ln.get_label() for ln in pts][0] == "assembly, acoustic branches (Bloch)"
        assert not pts[1].get_label().startswith("assembly")
        np.testing.assert_array_equal(pts[1].get_ydata(), [0.0, 200.0, 400.0])
        np.testing.assert_array_equal(pts[0].get_xdata(), k)
        g = [ln for ln in lines if ln.get_linestyle() == "--"]                  # gradient's style, colour C1
        assert len(g) == 2 and all(ln.get_color() == "C1" and ln.get_linewidth() == 1.2 for ln in g)
        assert g[0].get_label() == "gradient (1 % to 6.28 d)" and not g[1].get_label().startswith("gradient")
        # omega <= 0 and None are not drawn (NaN)
        assert np.isnan(g[1].get_ydata()[1]) and np.isnan(g[0].get_ydata()[2]) and g[1].get_ydata()[2] == 380.0
        assert np.isnan(g[0].get_ydata()[0]) and g[0].get_ydata()[1] == 0.5          # 0 hidden, 0.5 rad/s drawn
        np.testing.assert_array_equal(g[0].get_xdata(), k)
        rel = [ln for ln in lines if ln.get_linestyle() == "-" and ln.get_marker() in ("None", "", None)]
        assert len(rel) == 2 and all(ln.get_color() == "C1" for ln in rel)      # not in STYLES: C{its index}, "-"
        assert rel[0].get_label() == "relaxed"
        marks = [ln for ln in lines if ln.get_marker() == "D"]
        limit = [ln for ln in marks if len(ln.get_xdata()) == 1]
        assert len(limit) == 1 and (float(limit[0].get_xdata()[0]), float(limit[0].get_ydata()[0])) == (1.0, 100.0)
        assert limit[0].get_markersize() == 7 and limit[0].get_markerfacecolor() == "none"
        assert limit[0].get_markeredgewidth() == 1.5 and limit[0].get_color() == "C1"
        proxy = [ln for ln in marks if len(ln.get_xdata()) == 0]
        assert len(proxy) == 1 and proxy[0].get_color() == "0.4" and proxy[0].get_markersize() == 7
        assert to_rgba(proxy[0].get_markerfacecolor()) == (0.0, 0.0, 0.0, 0.0)          # open, as the limits'
        assert to_rgba(limit[0].get_markerfacecolor()) == (0.0, 0.0, 0.0, 0.0)
        assert proxy[0].get_label() == "last |k| within 1 % (model's colour)"
        assert ax.get_ylim() == pytest.approx((0.0, 400.0 * 1.1), rel=1e-12) and ax.get_xlim() == (0.0, 1.5)
        leg = ax.get_legend()
        texts = [t.get_text() for t in leg.get_texts()]
        assert texts == ["assembly, acoustic branches (Bloch)", "gradient (1 % to 6.28 d)", "relaxed",
                         "last |k| within 1 % (model's colour)", "cosserat: refused (see the table)"]
        assert leg.get_texts()[0].get_fontsize() == 7 and leg._ncols == 2 and not leg.get_frame_on()
        # centred below its own panel (1 pixel: the renderer's rounding)
        rend = fig.canvas.get_renderer()
        for a in axes[:3]:
            lb, ab = a.get_legend().get_window_extent(rend), a.get_window_extent(rend)
            assert abs((lb.x0 + lb.x1) / 2 - (ab.x0 + ab.x1) / 2) < 1.0 and lb.y1 <= ab.y0
        assert "cosserat: refused (see the table)" not in [t.get_text() for t in axes[2].get_legend().get_texts()]
    finally:
        plt.close(fig)


def test_a_figure_of_one_panel_has_one_column():
    import matplotlib.pyplot as plt

    curve = {"angle_deg": 0.0, "k_per_mm": [0.0, 1.0], "acoustic_omega": [[0.0, 0.0], [1.0, 2.0]], "models": {}}
    fig = wv.figure_validity({"cases": [{"assembly": "P", "curves": [curve]}]})
    try:
        assert tuple(fig.get_size_inches()) == pytest.approx((6.6, 5.4), rel=1e-12) and len(fig.axes) == 1
        assert fig.axes[0].get_title() == "P, direction 0 deg"
    finally:
        plt.close(fig)


def test_the_figures_title_size_and_default_line_style_do_not_follow_the_users_matplotlib_settings():
    import matplotlib
    import matplotlib.pyplot as plt

    curve = {"angle_deg": 0.0, "k_per_mm": [0.0, 1.0], "acoustic_omega": [[0.0, 0.0], [1.0, 2.0]],
             "models": {"relaxed": {"omega": [[0.0, 0.0], [1.0, 2.0]], "limit_1pc": None}}}
    with matplotlib.rc_context({"font.size": 14.0, "lines.linestyle": ":"}):
        fig = wv.figure_validity({"cases": [{"assembly": "P", "curves": [curve]}]})
    try:
        ax = fig.axes[0]
        assert ax.title.get_fontsize() == 10
        # a model without a style of its own is drawn solid
        assert [ln.get_linestyle() for ln in ax.get_lines() if ln.get_label() == "relaxed"] == ["-"]
    finally:
        plt.close(fig)
