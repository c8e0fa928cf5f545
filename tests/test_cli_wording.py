"""What `grainmech invert` says matches what it computed: the model named in a poor fit is the one
fitted, and the statement about the grain size is the scaling law of the tensors (checked here on
assembly B at two diameters: C^M and C^m do not change, A scales with d^2, so the K of every tensor
is size-free and a G fitted to A scales with d^2)."""

from __future__ import annotations

import numpy as np

from grainmech.runtime.assembly import paper_assembly
from grainmech.runtime.cli import main
from grainmech.runtime.mechanics.identify import identify


def _cli(capsys, *args) -> str:
    assert main(list(args)) == 0
    return capsys.readouterr().out


def test_a_poor_fit_names_the_model_that_was_fitted(capsys):
    iso = _cli(capsys, "invert", "--assembly", "C")
    meas = _cli(capsys, "invert", "--assembly", "C", "--density", "measured")
    assert "the isotropic model explains only" in iso
    assert "the isotropic model" not in meas
    if "explains only" in meas:
        assert "the measured model explains only" in meas


def test_the_diameter_sentence_is_the_scaling_law_of_the_tensors(capsys):
    a, b = (identify(paper_assembly("B", diameter=d), k_n=17.5, k_s=8.75, bc="paper") for d in (1.0, 0.5))
    np.testing.assert_allclose(b.C_M, a.C_M, rtol=1e-12, atol=1e-12 * np.abs(a.C_M).max())
    np.testing.assert_allclose(b.C_m, a.C_m, rtol=1e-12, atol=1e-12 * np.abs(a.C_m).max())
    np.testing.assert_allclose(b.A, 0.25 * a.A, rtol=1e-10, atol=1e-12 * np.abs(a.A).max())
    out = _cli(capsys, "invert", "--assembly", "B")
    assert "the disk diameter changes none of the K constants; A and a G fitted to it scale with d^2" in out


def test_a_packing_spec_packs_at_the_report_s_overlap_and_says_so():
    # the default of a spec is the report's overlap (Tables 2-4), written here by hand: 1e-2
    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.packing import tridisperse
    from grainmech.runtime.report.reproduce import OVERLAP

    assert OVERLAP == 1e-2
    a, b = from_spec("tridisperse:32:5"), tridisperse(32, 5, overlap=1e-2)
    assert np.array_equal(a.centres, b.centres) and a.name == "tridisperse N=32 seed=5 overlap=0.01"
    c = from_spec("tridisperse:32:5:1e-4")
    assert np.array_equal(c.centres, tridisperse(32, 5, overlap=1e-4).centres) and c.name.endswith("overlap=0.0001")
    import pytest

    with pytest.raises(ValueError, match="OVERLAP must be in"):
        from_spec("tridisperse:32:5:0.5")


def test_values_outside_the_plausible_range_of_their_unit_are_named_and_can_be_silenced(capsys):
    # the slips of the issue, each against the range written by hand in runtime/cli/plausible.py
    assert main(["identify", "--assembly", "A", "--tensors", "C_M", "--kn", "17500000", "--json"]) == 0
    err = capsys.readouterr().err
    assert "warning: --kn 1.75e+07 is outside the plausible range 1e-06 ... 10000 kN/mm" in err and "N/mm" in err
    assert main(["identify", "--assembly", "A", "--tensors", "C_M", "--kn", "17500000", "--json",
                 "--no-unit-warnings"]) == 0
    assert capsys.readouterr().err == ""
    from grainmech.runtime.cli.plausible import warnings_for

    (rho,) = warnings_for({"--rho": 2.65})
    assert "--rho 2.65" in rho and "g/cm^3" in rho
    (angle,) = warnings_for({}, directions=[1.5708])
    assert "looks like radians (90 degrees)" in angle
    assert warnings_for({"--kn": 17.5, "--rho": 2650.0, "--G": 0.0}, directions=[0.0, 90.0, 30.0, 2.0]) == []


def test_table_4_orders_the_constants_alike_for_lattices_and_packings():
    # the order of Table 4 as printed (K_n, K_s, K_ns), written here by hand, whatever order the rows come in:
    # a packing's constants come back from the store's canonical (alphabetical) JSON as K_n, K_ns, K_s
    from grainmech.runtime.report.render import table_markdown
    from grainmech.runtime.report.rows import Reproduction, make_row

    rep = Reproduction()
    for asm, names in (("A", ("K_n^M", "K_s^M", "K_ns^M")), ("288", ("K_n^M", "K_ns^M", "K_s^M"))):
        rep.rows += [make_row("4", n, asm, "inverted", 1.0, 1.0, "kN/mm") for n in names]
    md = table_markdown(rep, "4")
    for asm in ("A", "288"):
        got = [ln.split("|")[1].strip() for ln in md.splitlines() if ln.startswith("| K_") and f"| {asm} |" in ln]
        assert got == ["K_n^M", "K_s^M", "K_ns^M"], (asm, got)


def test_round_off_is_printed_as_zero_with_its_threshold():
    # assembly A's C^M is isotropic to round-off (a perfect hexagonal lattice): its claim row prints 0 with
    # the threshold, not 7e-15 GPa; the threshold is 1e-12 of the tensor (written here by hand)
    from grainmech.runtime.report import claims

    assert claims.ROUND_OFF == 1e-12
    text = claims.rounded(7.1e-15, 26.5, "GPa"), claims.rounded(0.01, 26.5, "GPa")
    assert text == ("0 GPa (below 1e-12 of the tensor)", "0.01 GPa")


def test_a_long_finding_is_a_headline_and_a_list():
    # sentences split by hand: a full stop and a capital letter, never after "eq." or "e.g."
    from grainmech.runtime.report.render import finding_lines, sentences

    text = "Eq. (37) prints 1/16, e.g. in row 1. The 1/4 of eq. (31a) is dropped. K_ns entries flip."
    assert sentences(text) == ["Eq. (37) prints 1/16, e.g. in row 1.", "The 1/4 of eq. (31a) is dropped.",
                               "K_ns entries flip."]
    lines = finding_lines(3, {"topic": "Eq. (37)", "text": text})
    assert lines == ["3. **Eq. (37).** Eq. (37) prints 1/16, e.g. in row 1.", "   - The 1/4 of eq. (31a) is dropped.",
                     "   - K_ns entries flip."]


def test_tables_print_round_off_as_zero_and_say_so_once():
    # C^M_13 of a lattice is 0 by symmetry; a computed 1e-17 GPa beside C^M_11 = 26.5 GPa is round-off (below
    # 1e-12 of the tensor, the threshold written here by hand); the CSV keeps the computed value
    from grainmech.runtime.report.render import table_csv, table_markdown
    from grainmech.runtime.report.rows import Reproduction, classify, make_row

    rep = Reproduction()
    rep.rows += [make_row("1", "C^M_11", "A", "unit cell", 26.5, 26.52, "GPa"),
                 make_row("1", "C^M_13", "A", "unit cell", 0.0, 9.968e-18, "GPa")]
    classify(rep.rows)
    md = table_markdown(rep, "1")
    row = [ln for ln in md.splitlines() if ln.startswith("| C^M_13 |")][0]
    assert "e-18" not in row and "| 0 | 0 |" in row
    assert md.count("are round-off and printed as 0") == 1 and "1e-12" in md
    assert "9.968e-18" in table_csv(rep, "1")
