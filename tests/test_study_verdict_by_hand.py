"""The verdict of a disorder-scaling study (runtime/ensembles/verdict.py) on hand-built size-law documents:
which state each quantity gets, how the states combine, which continua stay meaningful, and the spectral
description of the largest cell with its resolved widths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainmech.runtime.ensembles import laws
from grainmech.runtime.ensembles import run as ens_run
from grainmech.runtime.ensembles.verdict import study_verdict, verdict_markdown


def _law(verdict, p_lo=None, p_hi=None):
    return {"verdict": verdict, "reason": "", "fits": {"power": {"params": {"p": {"value": 0.0, "ci_low": p_lo,
                                                                                   "ci_high": p_hi}}}}}


def _group(d):
    return {"values": {"assembly.overlap": 0.01}, "sizes": [288, 1152, 4608], "d": d}


@pytest.mark.parametrize("law, state", [
    (_law("converges"), "converges"),
    (_law("log"), "does not converge"),
    (_law("power", -2.0, -0.5), "converges"),           # the exponent's interval below 0: a limit a
    (_law("power", 0.25, 1.0), "does not converge"),    # above 0: grows
    (_law("power", None, 1.0), "undecided"),             # open: the sign is not fixed
    (_law("power", -1.0, None), "undecided"),
    (_law("power", -1.0, 0.0), "undecided"),             # touching 0 is not below it
    (_law("undecided"), "undecided"),
    ({"skipped": "2 sizes, 3 needed"}, "undecided"),
])
def test_each_size_law_gives_its_state(law, state):
    v = study_verdict(_group({"long_wave:d_0deg_1": law}), [], 2)
    assert v["quantities"] == {"long_wave:d_0deg_1": state} and v["gradient_constant"] == state


def test_states_combine_and_name_the_continua():
    conv, log, und = _law("converges"), _law("log"), _law("undecided")
    # one d without a limit decides; the speeds apart
    v = study_verdict(_group({"long_wave:d_0deg_1": conv, "long_wave:d_0deg_2": log, "long_wave:c_0deg_1": conv}),
                      [], 2)
    assert (v["gradient_constant"], v["speeds"]) == ("does not converge", "converges")
    assert v["continua"] == {"cauchy": "meaningful",
                             "with_d": "the cell at the size measured, not the material: d does not converge"}
    # undecided beside converges is undecided; every d converging is converges
    assert study_verdict(_group({"long_wave:d_0deg_1": conv, "long_wave:d_0deg_2": und}), [], 2)[
        "gradient_constant"] == "undecided"
    v = study_verdict(_group({"long_wave:d_0deg_1": conv, "long_wave:d_0deg_2": conv, "long_wave:c_0deg_1": log}),
                      [], 3)
    assert (v["dim"], v["gradient_constant"], v["speeds"]) == (3, "converges", "does not converge")
    assert v["continua"]["with_d"] == "meaningful: d converges"
    assert v["continua"]["cauchy"].startswith("not established: the long-wave speeds do not settle")
    # no c at all: the speeds are undecided, and Cauchy not established
    v = study_verdict(_group({"long_wave:d_0deg_1": conv}), [], 2)
    assert v["speeds"] == "undecided" and v["continua"]["cauchy"].endswith("undecided")


def _point(n, overlap, rows):
    st = {}
    for pol, tag, k, omega, gamma, spacing in rows:
        st[f"spectral:k_{pol}_k{tag}"] = {"mean": k, "sem": 0.0}
        st[f"spectral:omega_{pol}_k{tag}"] = {"mean": omega, "sem": 1.0}
        st[f"spectral:omega_error_{pol}_k{tag}"] = {"mean": 9.0, "sem": 0.0}
        st[f"spectral:gamma_{pol}_k{tag}"] = {"mean": gamma, "sem": 0.0}
        st[f"spectral:mode_spacing_{pol}_k{tag}"] = {"mean": spacing, "sem": 0.0}
    return {"values": {"assembly.n_grains": n, "assembly.overlap": overlap}, "n": 8, "statistics": st}


def test_the_description_is_the_largest_cells_spectrum_with_resolved_widths():
    pts = [_point(288, 0.01, [("longitudinal", "8", 8.0, 2.0e7, 5.0e5, 1.0e5)]),
           _point(4608, 0.01, [("transverse", "16", 16.0, 2.4e7, 1.0e4, 6.0e4),
                               ("longitudinal", "16", 16.0, 4.0e7, 3.0e6, 4.0e4),
                               ("longitudinal", "8", 8.0, 2.0e7, 4.0e5, 4.0e5)]),      # equal: not above
           _point(4608, 0.001, [("longitudinal", "8", 8.0, 1.0e7, 1.0, 1.0)])]           # another group
    v = study_verdict(_group({"long_wave:d_0deg_2": _law("log")}), pts, 2)
    rows = v["description"]["spectral"]
    assert v["description"]["n_grains"] == 4608
    assert [(r["polarisation"], r["k"], r["resolved"]) for r in rows] == [
        ("longitudinal", 8.0, False), ("longitudinal", 16.0, True), ("transverse", 16.0, False)]
    assert rows[1]["speed_mm_per_s"] == 4.0e7 / 16.0 and rows[1]["gamma"] == 3.0e6 and rows[1]["mode_spacing"] == 4.0e4
    text = "\n".join(verdict_markdown(v))
    assert text.startswith("### Verdict (2-D, assembly.overlap = 0.01)\n\n- **The gradient constant does not "
                           "converge** over N = 288, 1152, 4608: long_wave:d_0deg_2 does not converge.")
    assert "up to |k| = 16 1/mm" in text and "| longitudinal | 16 | 4e+07 | 2.5e+06 | 3e+06 | 4e+04 | yes |" in text
    assert "| transverse | 16 | 2.4e+07 | 1.5e+06 | 1e+04 | 6e+04 | no |" in text
    # a converging d gets no description table; a study without spectra says so when d does not converge
    assert "| polarisation |" not in "\n".join(verdict_markdown(
        study_verdict(_group({"long_wave:d_0deg_2": _law("converges")}), pts, 2)))
    assert "No spectral functions were computed" in "\n".join(verdict_markdown(
        study_verdict(_group({"long_wave:d_0deg_2": _law("log")}), [], 2)))


def test_laws_table_carries_the_verdict_of_log_growing_data():
    # d = a + b ln L exactly at 4 sizes (8 seeds whose scatter has zero mean, so each mean is the law's value
    # to round-off): the log law is preferred, its slope excludes 0, so d does not converge; c constant: converges
    scatter = 1e-5 * np.array([1.0, -1.0, 2.0, -2.0, 0.5, -0.5, 1.5, -1.5])
    pts = []
    for n in (256, 1024, 4096, 16384):
        L = math.sqrt(n)
        st = {}
        for name, centre in (("long_wave:d_0deg_2", -0.01 - 1e-3 * math.log(L)), ("long_wave:c_0deg_2", 16.6)):
            x = centre + scatter
            st[name] = {"n": 8, "mean": float(x.mean()), "sem": float(x.std(ddof=1) / math.sqrt(8))}
        pts.append({"values": {"assembly.n_grains": n}, "n": 8, "statistics": st})
    (grp,) = ens_run.laws_table(pts, 2)
    assert grp["d"]["long_wave:d_0deg_2"]["verdict"] == "log"
    v = grp["verdict"]
    assert v["quantities"] == {"long_wave:d_0deg_2": "does not converge"}
    assert v["speed_quantities"] == {"long_wave:c_0deg_2": "converges"} and v["continua"]["cauchy"] == "meaningful"
    assert laws.fit_size_laws([16.0, 32.0, 64.0, 128.0], [s["statistics"]["long_wave:d_0deg_2"]["mean"] for s in pts],
                              [s["statistics"]["long_wave:d_0deg_2"]["sem"] for s in pts], [8] * 4).verdict == "log"


def test_an_exponent_interval_starting_at_zero_fixes_no_sign():
    # ci_low = 0 exactly is not above 0 (a power law that may be flat): undecided, not growing
    v = study_verdict(_group({"long_wave:d_0deg_1": _law("power", 0.0, 1.0)}), [], 2)
    assert v["gradient_constant"] == "undecided"


def test_spectral_rows_skip_incomplete_and_zero_wave_numbers_in_any_order():
    st = {
        # k = 0: skipped (no phase speed); then a complete entry, which must still be read
        "spectral:k_longitudinal_k0": {"mean": 0.0, "sem": 0.0},
        "spectral:omega_longitudinal_k0": {"mean": 1.0, "sem": 0.0},
        "spectral:gamma_longitudinal_k0": {"mean": 1.0, "sem": 0.0},
        "spectral:k_longitudinal_k0.5": {"mean": 0.5, "sem": 0.0},
        "spectral:omega_longitudinal_k0.5": {"mean": 2.0, "sem": 0.25},
        "spectral:gamma_longitudinal_k0.5": {"mean": 3.0, "sem": 0.0},
        # no width recorded: skipped; no wave number recorded: skipped; no mode spacing: kept, not resolved
        "spectral:k_transverse_k1": {"mean": 1.0, "sem": 0.0},
        "spectral:omega_transverse_k1": {"mean": 5.0, "sem": 0.0},
        "spectral:omega_transverse_k2": {"mean": 6.0, "sem": 0.0},
        "spectral:gamma_transverse_k2": {"mean": 7.0, "sem": 0.0},
        "spectral:k_transverse_k3": {"mean": 3.0, "sem": 0.0},
        "spectral:omega_transverse_k3": {"mean": 9.0, "sem": 0.5},
        "spectral:gamma_transverse_k3": {"mean": 1.0, "sem": 0.0},
    }
    pts = [{"values": {"assembly.n_grains": 4608, "assembly.overlap": 0.01}, "n": 8, "statistics": st}]
    rows = study_verdict(_group({"long_wave:d_0deg_2": _law("log")}), pts, 2)["description"]["spectral"]
    assert rows == [
        {"polarisation": "longitudinal", "k": 0.5, "omega": 2.0, "omega_sem": 0.25, "gamma": 3.0,
         "speed_mm_per_s": 4.0, "mode_spacing": None, "resolved": False},
        {"polarisation": "transverse", "k": 3.0, "omega": 9.0, "omega_sem": 0.5, "gamma": 1.0,
         "speed_mm_per_s": 3.0, "mode_spacing": None, "resolved": False}]


def test_a_group_without_sizes_has_no_largest_cell():
    v = study_verdict({"values": {}, "sizes": [], "d": {"long_wave:d_0deg_1": _law("log")}}, [], 2)
    assert v["description"] == {"n_grains": None, "spectral": []}


def test_the_verdict_block_word_for_word():
    pts = [_point(4608, 0.01, [("longitudinal", "8", 8.0, 2.0e7, 5.0e5, 1.0e5)])]
    st = pts[0]["statistics"]
    del st["spectral:mode_spacing_longitudinal_k8"]                       # printed as "-"
    v = study_verdict(_group({"long_wave:d_0deg_1": _law("converges"), "long_wave:d_0deg_2": _law("log"),
                              "long_wave:c_0deg_1": _law("converges"), "long_wave:c_0deg_2": _law("undecided")}),
                      pts, 2)
    assert verdict_markdown(v) == [
        "### Verdict (2-D, assembly.overlap = 0.01)", "",
        "- **The gradient constant does not converge** over N = 288, 1152, 4608: long_wave:d_0deg_1 converges; "
        "long_wave:d_0deg_2 does not converge.",
        "- The long-wave speeds: undecided (long_wave:c_0deg_1 converges; long_wave:c_0deg_2 undecided).",
        "- Continua: Cauchy (C^M, c) not established: the speeds' size laws are undecided; those whose constants "
        "include d (strain gradient with the long-wave A, inertia gradient, relaxed micromorphic): the cell at the "
        "size measured, not the material: d does not converge.",
        "- What remains as the material's description: the spectral peaks and widths of the largest cell "
        "(N = 4608), mean over its seeds, up to |k| = 8 1/mm:", "",
        "| polarisation | k (1/mm) | omega (rad/s) | omega / k (mm/s) | gamma (rad/s) | mode spacing (rad/s) "
        "| gamma a damping (above the spacing) |", "|---|---|---|---|---|---|---|",
        "| longitudinal | 8 | 2e+07 | 2.5e+06 | 5e+05 | - | no |", ""]
    empty = study_verdict({"values": {}, "sizes": [288], "d": {"long_wave:d_0deg_1": _law("log")}}, [], 3)
    assert verdict_markdown(empty) == [
        "### Verdict (3-D, all)", "",
        "- **The gradient constant does not converge** over N = 288: long_wave:d_0deg_1 does not converge.",
        "- The long-wave speeds: not in this study.",
        "- Continua: Cauchy (C^M, c) not established: the speeds' size laws are undecided; those whose constants "
        "include d (strain gradient with the long-wave A, inertia gradient, relaxed micromorphic): the cell at the "
        "size measured, not the material: d does not converge.",
        "- No spectral functions were computed in this study, so no frequency-dependent description is offered "
        "([ensemble.spectral]).", ""]


def test_a_converging_constant_needs_no_description_and_two_keys_are_listed():
    g = {"values": {"assembly.overlap": 0.01, "contacts.k_s": 8.75}, "sizes": [288, 1152],
         "d": {"long_wave:d_0deg_1": _law("converges")}}
    out = verdict_markdown(study_verdict(g, [], 2))
    assert out[0] == "### Verdict (2-D, assembly.overlap = 0.01, contacts.k_s = 8.75)"
    assert out[-2].startswith("- Continua:") and out[-1] == ""          # nothing after the continua
