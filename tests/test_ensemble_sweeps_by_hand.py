"""The ensemble's sweeps, seeds, member plan, size bound and TOML text (runtime/ensembles/ensemble.py) by hand.

Each expected member list, refusal text and TOML line is written out here from the rules of docs/ensembles.md
(a product or zip of the swept values, the seeds per point counted from the base seed, one value per
normalised key: 8 and 8.0 are one value, True and 1 are not); no Dask, no packing is built.  Written for the
mutants of ``tools/mutation.py ensemble``.
"""

from __future__ import annotations

import json
import re
import tomllib

import pytest

from grainmech.errors import InputError
from grainmech.runtime.ensembles import ensemble as en
from grainmech.runtime.ensembles.store import Store

TRI = """name = "tri"
[assembly]
builder = "tridisperse"
n_grains = 32
seed = 3
[contacts]
k_n = 17.5
k_s = 8.75
[tensors]
wanted = ["C_M"]
"""


def _ens(tmp_path, section, base=TRI, **kw):
    p = tmp_path / "e.toml"
    p.write_text(base + section, encoding="utf-8")
    return en.parse_ensemble(p.read_text(), p, store=tmp_path / "st", **kw)


def _refusal(tmp_path, section, base=TRI):
    with pytest.raises(InputError) as exc:
        _ens(tmp_path, section, base)
    return str(exc.value)


# ----------------------------------------------------------------------------- sweep values

@pytest.mark.parametrize("values, shown", [("[8, 8.0]", "8 and 8.0"), ("[0.0, -0.0]", "0.0 and -0.0"),
                                           ("[4.0, 8, 8.0]", "8 and 8.0")])
def test_equal_values_after_normalisation_are_refused_with_both_spellings(tmp_path, values, shown):
    got = _refusal(tmp_path, f'[ensemble.sweep]\n"contacts.k_s" = {values}\n')
    assert got == (f"e.toml: [ensemble] sweep 'contacts.k_s': {shown} are the same value (listed twice in {values}): "
                   "each sweep value must differ")


def test_a_boolean_a_string_and_a_number_are_three_values():
    assert en.sweep_values(None, "k", [1, True, "1", 1.5]) == [1, True, "1", 1.5]
    assert en.sweep_values(None, "k", [0, False]) == [0, False]


def test_long_lists_and_huge_integers_are_shortened_in_the_refusal(tmp_path):
    vals = list(range(10)) + [3]                                      # 11 values: the first 10 are shown
    got = _refusal(tmp_path, f'[ensemble.sweep]\n"assembly.n_grains" = {vals}\n')
    assert got.endswith("3 and 3 are the same value (listed twice in [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, ...]): "
                        "each sweep value must differ")
    assert en.fmt_list(list(range(10))) == "[0, 1, 2, 3, 4, 5, 6, 7, 8, 9]"
    big = 10 ** 20
    assert en.fmt_value(big) == repr(big) and en.fmt_value(-big) == repr(-big)
    assert en.fmt_value(big + 1) == "an integer of 21 digits" and en.fmt_value(-big - 1) == "an integer of 21 digits"
    assert en.fmt_value(True) == "True" and en.fmt_value(1e30) == "1e+30"


@pytest.mark.parametrize("v, what", [("[]", "expected a non-empty array of values, got []"),
                                     ("4.0", "expected a non-empty array of values, got 4.0"),
                                     ("[1.0, [2.0]]", "expected scalar values (number, string, boolean), got [2.0]"),
                                     ("[1.0, {a = 1}]", "expected scalar values (number, string, boolean), got {'a': 1}")])
def test_sweep_arrays_that_are_not_lists_of_scalars_are_refused(tmp_path, v, what):
    assert _refusal(tmp_path, f'[ensemble.sweep]\n"contacts.k_s" = {v}\n') == f"e.toml: [ensemble] sweep 'contacts.k_s': {what}"


# ----------------------------------------------------------------------------- seeds

@pytest.mark.parametrize("v, what", [
    ("true", "expected a number of seeds per point (integer >= 1) or an array of seeds, got True"),
    ("1.5", "expected a number of seeds per point (integer >= 1) or an array of seeds, got 1.5"),
    ('"2"', "expected a number of seeds per point (integer >= 1) or an array of seeds, got '2'"),
    ("0", "expected an integer >= 1, got 0"),
    ("-3", "expected an integer >= 1, got -3"),
    ("10001", "10001 seeds per point is more than the 10000 members an ensemble may have"),
    ("[]", "expected an array of distinct non-negative integers, got []"),
    ("[1, 1]", "expected an array of distinct non-negative integers, got [1, 1]"),
    ("[-1]", "expected an array of distinct non-negative integers, got [-1]"),
    ("[true]", "expected an array of distinct non-negative integers, got [True]"),
    ("[1.0]", "expected an array of distinct non-negative integers, got [1.0]"),
    ("[9223372036854775808]", "expected an array of distinct non-negative integers, got [9223372036854775808]")])
def test_bad_seeds_are_refused_naming_them(tmp_path, v, what):
    assert _refusal(tmp_path, f"[ensemble]\nseeds = {v}\n") == f"e.toml: [ensemble] seeds: {what}"


def test_seeds_at_their_bounds_are_accepted():
    assert en.parse_seeds(None, None) is None
    assert en.parse_seeds(None, 1) == (1,) and en.parse_seeds(None, 10_000) == (10_000,)
    assert en.parse_seeds(None, [0, 9223372036854775807]) == ("list", 0, 9223372036854775807)


def test_seeds_per_point_count_up_from_the_base_seed_and_a_list_is_used_as_given(tmp_path):
    ens = _ens(tmp_path, '[ensemble]\nseeds = 3\n[ensemble.sweep]\n"contacts.k_s" = [4.0, 8]\n')
    got = [(m.index, m.point, m.seed, m.overrides) for m in ens.members]
    assert got == [(0, (("contacts.k_s", 4.0),), 3, {"contacts.k_s": 4.0, "assembly.seed": 3}),
                   (1, (("contacts.k_s", 4.0),), 4, {"contacts.k_s": 4.0, "assembly.seed": 4}),
                   (2, (("contacts.k_s", 4.0),), 5, {"contacts.k_s": 4.0, "assembly.seed": 5}),
                   (3, (("contacts.k_s", 8),), 3, {"contacts.k_s": 8, "assembly.seed": 3}),
                   (4, (("contacts.k_s", 8),), 4, {"contacts.k_s": 8, "assembly.seed": 4}),
                   (5, (("contacts.k_s", 8),), 5, {"contacts.k_s": 8, "assembly.seed": 5})]
    assert ens.points == [(("contacts.k_s", 4.0),), (("contacts.k_s", 8),)]
    assert ens.seeds == (3,) and ens.mode == "product" and ens.sweep == {"contacts.k_s": [4.0, 8]}
    assert [m.scene.assembly.options["seed"] for m in ens.members] == [3, 4, 5, 3, 4, 5]
    assert ens.members[1].label == "#1 contacts.k_s = 4, assembly.seed = 4"
    ens = _ens(tmp_path, "[ensemble]\nseeds = [9, 2]\n")
    assert [(m.point, m.seed) for m in ens.members] == [((), 9), ((), 2)] and ens.seeds == ("list", 9, 2)
    assert ens.points == [()] and ens.members[0].label == "#0 assembly.seed = 9"


def test_without_a_base_seed_the_seeds_count_from_zero_and_the_first_listed_seed_validates_the_base(tmp_path):
    base = TRI.replace("seed = 3\n", "")
    ens = _ens(tmp_path, "[ensemble]\nseeds = 2\n", base=base)
    assert [m.seed for m in ens.members] == [0, 1] and ens.base.assembly.options["seed"] == 0
    ens = _ens(tmp_path, "[ensemble]\nseeds = [7, 8]\n", base=base)
    assert [m.seed for m in ens.members] == [7, 8] and ens.base.assembly.options["seed"] == 7


def test_a_swept_seed_without_seeds_is_the_members_seed(tmp_path):
    ens = _ens(tmp_path, '[ensemble]\nmode = "zip"\n[ensemble.sweep]\n"assembly.seed" = [5, 6]\n'
                         '"contacts.k_s" = [4.0, 8.0]\n')
    assert [(m.point, m.seed) for m in ens.members] == [((("contacts.k_s", 4.0),), 5), ((("contacts.k_s", 8.0),), 6)]
    assert [m.scene.assembly.options["seed"] for m in ens.members] == [5, 6]
    assert _refusal(tmp_path, '[ensemble]\nseeds = 2\n[ensemble.sweep]\n"assembly.seed" = [5, 6]\n') == (
        "e.toml: [ensemble] seeds: both seeds and a sweep of 'assembly.seed': give the seeds one way")


# ----------------------------------------------------------------------------- modes and the size bound

def test_zip_needs_arrays_of_one_length_and_product_multiplies(tmp_path):
    assert _refusal(tmp_path, '[ensemble]\nmode = "zip"\n[ensemble.sweep]\n"contacts.k_s" = [4.0, 8.0]\n'
                              '"contacts.k_n" = [17.5]\n') == (
        "e.toml: [ensemble] sweep: mode = 'zip' needs arrays of one length, got contacts.k_s: 2, contacts.k_n: 1")
    ens = _ens(tmp_path, '[ensemble.sweep]\n"contacts.k_s" = [4.0, 8.0]\n"contacts.k_n" = [17.5, 20.0, 30.0]\n')
    assert [m.point for m in ens.members] == [(("contacts.k_s", a), ("contacts.k_n", b))
                                              for a in (4.0, 8.0) for b in (17.5, 20.0, 30.0)]
    assert [m.seed for m in ens.members] == [None] * 6
    assert _refusal(tmp_path, '[ensemble]\nmode = "Zip"\n') == (
        "e.toml: [ensemble] mode: unknown value 'Zip'; expected 'product' or 'zip'")
    assert _refusal(tmp_path, "[ensemble]\nseeds = 1\nstore = 3\n") == "e.toml: [ensemble] store: expected a folder name, got 3"
    assert _refusal(tmp_path, "[ensemble]\nmode = \"zip\"\n") == (
        "e.toml: [ensemble]: nothing to sweep: give [ensemble.sweep] keys and/or seeds")


def test_the_member_count_is_bounded_before_any_member_is_formed(tmp_path):
    vals = ", ".join(str(1.0 + i) for i in range(101))
    got = _refusal(tmp_path, f'[ensemble]\nseeds = 100\n[ensemble.sweep]\n"contacts.k_s" = [{vals}]\n')
    assert got == ("e.toml: [ensemble]: 101 sweep point(s) x 100 seed(s) = 10100 members, more than the 10000 an "
                   "ensemble may have (checked before any member is formed); split the study into several ensembles")
    seeds = ", ".join(str(i) for i in range(100))
    got = _refusal(tmp_path, f'[ensemble]\nseeds = [{seeds}]\n[ensemble.sweep]\n"contacts.k_s" = [{vals}]\n')
    assert got.startswith("e.toml: [ensemble]: 101 sweep point(s) x 100 seed(s) = 10100 members")
    n = ", ".join(str(1.0 + i) for i in range(10_001))
    got = _refusal(tmp_path, f'[ensemble]\nmode = "zip"\n[ensemble.sweep]\n"contacts.k_s" = [{n}]\n')
    assert got.startswith("e.toml: [ensemble]: 10001 sweep point(s) x 1 seed(s) = 10001 members")


# ----------------------------------------------------------------------------- TOML text of a member

def test_toml_values_and_documents_written_out():
    assert [en.toml_value(v) for v in (True, False, 3, -0.0, 2.5, float("inf"), -float("inf"), "a\"b")] == [
        "true", "false", "3", "-0.0", "2.5", "inf", "-inf", '"a\\"b"']
    assert en.toml_value(float("nan")) == "nan"
    assert en.toml_value([1, (2.0, "x")]) == '[1, [2.0, "x"]]'
    assert en.toml_value({"k": 1, 2: False}) == '{"k" = 1, "2" = false}'
    with pytest.raises(TypeError, match="cannot write NoneType as TOML"):
        en.toml_value(None)
    with pytest.raises(TypeError, match="cannot write object as TOML"):
        en.toml_value(object())
    doc = {"name": "n", "contacts": {"k_n": 17.5}, "seed": 3, "tensors": {"wanted": ["C_M"]}}
    text = en.to_toml(doc)
    assert text == '"name" = "n"\n"seed" = 3\n\n["contacts"]\n"k_n" = 17.5\n\n["tensors"]\n"wanted" = ["C_M"]\n'
    assert tomllib.loads(text) == doc


def test_set_refuses_a_value_where_a_table_is_needed():
    d = {"a": {"b": 1}}
    en.set_dotted(d, ("a", "c", "d"), 2)
    assert d == {"a": {"b": 1, "c": {"d": 2}}}
    with pytest.raises(InputError) as exc:
        en.set_dotted(d, ("a", "b", "x"), 3)
    assert str(exc.value) == "a.b.x: b is not a table in the scene"


def test_fmt_of_plan_values():
    assert [en.fmt_number(v) for v in (8.0, 0.125, 1e-7, "s", True, False, 3)] == ["8", "0.125", "1e-07", "'s'", "true",
                                                                             "false", "3"]


# ----------------------------------------------------------------------------- status and plan

def test_member_status_reads_the_store_and_a_corrupt_packing_makes_a_done_member_corrupt(tmp_path):
    ens = _ens(tmp_path, '[ensemble.sweep]\n"contacts.k_s" = [4.0, -1.0, 8.0]\n')
    s = Store(ens.store)
    ok, bad, other = ens.members
    assert bad.error is not None and bad.error.startswith("bad input: ")
    s.put_result(ok.key, ok.inputs, {"x": 1})
    s.put_failed(other.key, other.inputs, "it broke")
    rows = en.member_status(ens, s)
    assert [(r["index"], r["status"], r["detail"], r["packing"], r["key"]) for r in rows] == [
        (0, "done", "", "todo", ok.key), (1, "bad input", bad.error, "-", None), (2, "failed", "it broke", "todo", other.key)]
    assert rows[1]["computes"] == [] and rows[0]["computes"] == rows[2]["computes"] != []
    assert rows[0]["label"] == "#0 contacts.k_s = 4"
    # the packing of the done member present but tampered: the member is recomputed with it
    s.packing_npz(ok.packing_key).parent.mkdir(parents=True)
    s.packing_npz(ok.packing_key).write_bytes(b"not an npz")
    rows = en.member_status(ens, s)
    assert rows[0]["status"] == "corrupt" and rows[0]["packing"] == "corrupt"
    assert rows[0]["detail"] == f"packing {ok.packing_key[:12]}: no entry (npz without meta: an interrupted write)"


def test_plan_counts_and_actions(tmp_path):
    ens = _ens(tmp_path, '[ensemble]\nseeds = [1, 2]\n[ensemble.sweep]\n"contacts.k_s" = [4.0, -1.0]\n')
    s = Store(ens.store)
    m = ens.members
    s.put_result(m[0].key, m[0].inputs, {"x": 1})
    s.put_failed(m[1].key, m[1].inputs, "e")
    text = en.format_plan(ens, en.member_status(ens, s))
    lines = text.splitlines()
    assert lines[0] == f"ensemble tri ({(tmp_path / 'e.toml').resolve()})"
    assert lines[1] == "  sweep (product): contacts.k_s = [4, -1]; seeds: [1, 2] per point"
    assert lines[2] == f"  4 members at 2 sweep point(s); store {ens.store}"
    assert lines[-1] == "1 done (skipped), 1 to run (0 interrupted, 1 failed before, 0 corrupt), 2 bad input"
    body = [ln for ln in lines if ln.startswith("  #")]
    bad = "(bad input: e.toml: [contacts] k_s: K_s = -1 must satisfy K_s >= 0 (kN/mm))"
    assert [re.split(r"\s{2,}", ln.strip()) for ln in body] == [
        ["#0 contacts.k_s = 4, assembly.seed = 1", "done", "todo", "skip", "as #0"],
        ["#1 contacts.k_s = 4, assembly.seed = 2", "failed", "todo", "rerun", "as #0", "(e)"],
        ["#2 contacts.k_s = -1, assembly.seed = 1", "bad input", "-", "fail", bad],
        ["#3 contacts.k_s = -1, assembly.seed = 2", "bad input", "-", "fail", bad]]
    # the columns start where the longest label ("#2 contacts.k_s = -1, assembly.seed = 1", 39 characters) ends, two spaces after it
    assert body[0].index("done") == 2 + 39 + 2 and body[0].index("skip") == 2 + 39 + 2 + 11 + 2 + 7 + 2
    ens = _ens(tmp_path, "[ensemble]\nseeds = 2\n")
    assert en.format_plan(ens, en.member_status(ens, Store(ens.store))).splitlines()[1] == (
        "  sweep (product): (none); seeds: 2 per point")
    assert json.loads(json.dumps([m.key for m in ens.members])) == [m.key for m in ens.members]


# ----------------------------------------------------------------------------- [ensemble.spectral]

def _spectral_refusal(t):
    from pathlib import Path

    with pytest.raises(InputError) as exc:
        en.spectral_config(Path("d/e.toml"), t)
    return str(exc.value)


def test_spectral_defaults_and_values_written_out():
    from pathlib import Path

    p = Path("e.toml")
    assert en.spectral_config(p, None) is None
    assert en.spectral_config(p, {"k": [4, 8.5]}) == {"k": [4.0, 8.5], "direction": 0.0, "steps": 1000,
                                                        "polarisations": ["longitudinal", "transverse"]}
    got = en.spectral_config(p, {"k": [1e-3], "direction": 30, "steps": 2, "polarisations": ["transverse"]})
    assert got == {"k": [0.001], "direction": 30.0, "steps": 2, "polarisations": ["transverse"]}
    assert isinstance(got["direction"], float) and isinstance(got["k"][0], float)
    assert en.spectral_config(p, {"k": [float(i + 1) for i in range(64)], "steps": 100_000})["steps"] == 100_000
    assert en.spectral_config(p, {"k": [1], "direction": -720.5})["direction"] == -720.5


@pytest.mark.parametrize("t, want", [
    ([1.0], "spectral: expected a table (k, direction, steps, polarisations), got [1.0]"),
    ({"k": [1], "kk": 2}, "spectral 'kk': unknown key; did you mean 'k'? valid keys: k, direction, steps, polarisations"),
    ({"k": [1], "zzzz": 2}, "spectral 'zzzz': unknown key; valid keys: k, direction, steps, polarisations"),
    ({}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got None"),
    ({"k": 4.0}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got 4.0"),
    ({"k": []}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got []"),
    ({"k": [1.0, 0.0]}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got [1.0, 0.0]"),
    ({"k": [-1.0]}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got [-1.0]"),
    ({"k": [True]}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got [True]"),
    ({"k": ["1"]}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got ['1']"),
    ({"k": [float("inf")]}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got [inf]"),
    ({"k": [float("nan")]}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got [nan]"),
    ({"k": [2, 2.0]}, "spectral 'k': expected 1 to 64 distinct positive finite wave numbers in 1/mm, got [2, 2.0]"),
    ({"k": [1], "direction": True}, "spectral 'direction': expected a finite angle in degrees, got True"),
    ({"k": [1], "direction": "0"}, "spectral 'direction': expected a finite angle in degrees, got '0'"),
    ({"k": [1], "direction": float("inf")}, "spectral 'direction': expected a finite angle in degrees, got inf"),
    ({"k": [1], "steps": 1}, "spectral 'steps': expected an integer from 2 to 100000, got 1"),
    ({"k": [1], "steps": 100_001}, "spectral 'steps': expected an integer from 2 to 100000, got 100001"),
    ({"k": [1], "steps": 10.0}, "spectral 'steps': expected an integer from 2 to 100000, got 10.0"),
    ({"k": [1], "steps": True}, "spectral 'steps': expected an integer from 2 to 100000, got True"),
    ({"k": [1], "polarisations": "transverse"},
     "spectral 'polarisations': expected distinct names among longitudinal, transverse, got 'transverse'"),
    ({"k": [1], "polarisations": []}, "spectral 'polarisations': expected distinct names among longitudinal, "
                                      "transverse, got []"),
    ({"k": [1], "polarisations": ["transverse", "transverse"]},
     "spectral 'polarisations': expected distinct names among longitudinal, transverse, got ['transverse', 'transverse']"),
    ({"k": [1], "polarisations": ["shear"]},
     "spectral 'polarisations': expected distinct names among longitudinal, transverse, got ['shear']")])
def test_spectral_refusals_word_for_word(t, want):
    assert _spectral_refusal(t) == f"e.toml: [ensemble] {want}"


def test_a_bad_spectral_section_is_refused_naming_the_scene_file(tmp_path):
    assert _refusal(tmp_path, "[ensemble]\nseeds = 1\n[ensemble.spectral]\nk = []\n").startswith(
        "e.toml: [ensemble] spectral 'k': expected 1 to 64 distinct")


def test_spectral_k_count_bound():
    ks = [float(i + 1) for i in range(65)]
    assert _spectral_refusal({"k": ks}).startswith("e.toml: [ensemble] spectral 'k': expected 1 to 64 distinct")


# ----------------------------------------------------------------------------- swept keys

@pytest.mark.parametrize("dotted, want", [
    ("contacts", "expected a dotted key 'section.key' (e.g. 'assembly.n_grains', 'contacts.k_s', "
                 "'density.params.kappa')"),
    ("contacts.", "expected a dotted key 'section.key' (e.g. 'assembly.n_grains', 'contacts.k_s', "
                  "'density.params.kappa')"),
    (".k_s", "expected a dotted key 'section.key' (e.g. 'assembly.n_grains', 'contacts.k_s', "
             "'density.params.kappa')"),
    ("contact.k_s", "unknown section 'contact'; did you mean 'contacts'? sections that can be swept: "),
    ("output.dir", "unknown section 'output'; outputs change no number; "),
    ("contacts.k_q", "unknown key 'k_q' of [contacts]; did you mean 'k_s'? valid keys: "),
    ("contacts.k_s.x", "[contacts] k_s is not a table; only density.coefficients.NAME, density.params.NAME take a "
                       "third part"),
    ("density.params", "[density] params is a table: sweep one entry, 'density.params.NAME'"),
    ("density.params.a.b", "too many parts")])
def test_swept_keys_are_checked_word_for_word(tmp_path, dotted, want):
    got = _refusal(tmp_path, f'[ensemble.sweep]\n"{dotted}" = [1.0]\n')
    assert got.startswith(f"e.toml: [ensemble] sweep '{dotted}': {want}")


def test_the_sections_that_can_be_swept_are_all_but_output(tmp_path):
    from grainmech.runtime.scenes import scene as sc

    got = _refusal(tmp_path, '[ensemble.sweep]\n"qqq.k_s" = [1.0]\n')
    valid = [s for s in sc.SECTIONS if s != "output"]
    assert got == (f"e.toml: [ensemble] sweep 'qqq.k_s': unknown section 'qqq'; sections that can be swept: "
                   f"{', '.join(valid)}")
    got = _refusal(tmp_path, '[ensemble.sweep]\n"contacts.zzzz" = [1.0]\n')
    assert got == (f"e.toml: [ensemble] sweep 'contacts.zzzz': unknown key 'zzzz' of [contacts]; valid keys: "
                   f"{', '.join(sc.section_keys('contacts'))}")


def test_a_key_of_another_builder_is_refused_naming_the_builders_keys(tmp_path):
    from grainmech.runtime.scenes import scene as sc

    got = _refusal(tmp_path, '[ensemble.sweep]\n"assembly.nx" = [2, 4]\n')
    own = ("builder",) + tuple(k for k in sc.builder_keys("tridisperse") if k != "builder")
    assert got == f"e.toml: [ensemble] sweep 'assembly.nx': builder 'tridisperse' has no key 'nx'; its keys: {', '.join(own)}"
    assert en.sweepable_keys("assembly", "tridisperse") == own
    every = en.sweepable_keys("assembly")
    assert every[0] == "builder" and len(set(every)) == len(every)
    assert set(every) == {"builder"} | {k for b in sc.BUILDERS for k in sc.builder_keys(b)}
    assert en.sweepable_keys("contacts") == tuple(sc.section_keys("contacts"))


# ----------------------------------------------------------------------------- the section and the base scene

@pytest.mark.parametrize("section, want", [
    ('[ensemble]\nsed = 2\n', "e.toml: [ensemble] sed: unknown key; did you mean 'seeds'? valid keys: mode, seeds, "
                               "sweep, store, spectral"),
    ('[ensemble]\nsweep = 2\n', "e.toml: [ensemble] sweep: expected a table of dotted keys -> arrays, got 2"),
    ('ensemble = 2\n', "e.toml: no [ensemble] table")])
def test_the_section_itself_is_checked(tmp_path, section, want):
    assert _refusal(tmp_path, section, base=section.startswith("ensemble") and "" or TRI) == want


def test_seeds_need_the_seeded_builder_and_spectra_need_disks(tmp_path):
    paper = 'name = "p"\n[assembly]\nbuilder = "paper"\nname = "A"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
    assert _refusal(tmp_path, "[ensemble]\nseeds = 2\n", base=paper) == (
        "e.toml: [ensemble] seeds: only [assembly] builder = 'tridisperse' or 'spheres' takes a seed; this scene's "
        "builder is 'paper'")
    ens = _ens(tmp_path, '[ensemble]\n[ensemble.spectral]\nk = [1.0]\n[ensemble.sweep]\n"contacts.k_s" = [4.0]\n',
               base=paper)
    assert ens.members[0].inputs["spectral"] == {"k": [1.0], "direction": 0.0, "steps": 1000,
                                                 "polarisations": ["longitudinal", "transverse"]}


def test_the_store_folder_is_the_command_lines_else_the_sections_else_the_default(tmp_path, monkeypatch):
    p = tmp_path / "e.toml"
    p.write_text(TRI + '[ensemble]\nseeds = 1\nstore = "here/st"\n', encoding="utf-8")
    assert en.parse_ensemble(p.read_text(), p).store == (tmp_path / "here" / "st").resolve()
    monkeypatch.setenv("HOME", str(tmp_path / "h"))
    assert en.parse_ensemble(p.read_text(), p, store="~/x").store == (tmp_path / "h" / "x").resolve()
    p.write_text(TRI + "[ensemble]\nseeds = 1\n", encoding="utf-8")
    monkeypatch.delenv("GRAINMECH_STORE", raising=False)
    assert en.parse_ensemble(p.read_text(), p).store == (tmp_path / "out" / "store").resolve()
    assert en.default_store(p) == tmp_path.resolve() / "out" / "store"
    monkeypatch.setenv("GRAINMECH_STORE", "~/shared")
    assert en.default_store(p) == tmp_path / "h" / "shared"
    assert en.parse_ensemble(p.read_text(), p).store == (tmp_path / "h" / "shared").resolve()
    assert en.load_ensemble(p, store=tmp_path / "s2").store == (tmp_path / "s2").resolve()


def test_a_packaged_scene_resolves_against_the_working_folder(tmp_path, monkeypatch):
    from pathlib import Path

    from grainmech.runtime.scenes import scene as sc

    monkeypatch.chdir(tmp_path)
    pkg = Path(sc.__file__).resolve().parent
    assert en.base_dir(pkg / "x.toml") == tmp_path
    assert en.base_dir(tmp_path / "d" / "x.toml") == (tmp_path / "d").resolve()


def test_member_inputs_and_the_resolved_document(tmp_path):
    ens = _ens(tmp_path, '[output]\ndir = "res"\ncache_dir = "cache"\n[ensemble]\nseeds = 1\n')
    m = ens.members[0]
    assert m.doc["output"]["dir"] == str((tmp_path / "res").resolve())
    assert m.doc["output"]["cache_dir"] == str((tmp_path / "cache").resolve())
    assert set(m.inputs) == {"kind", "packing", "density", "contacts", "fabric", "tensors", "experiment", "average",
                             "invert"}
    assert m.inputs["kind"] == "member" and m.inputs["packing"] == m.packing_key
    assert m.inputs["contacts"]["k_s"] == 8.75 and m.inputs["tensors"]["wanted"] == ["C_M"]
    assert m.packing_inputs["kind"] == "packing" and m.packing_inputs["builder"] == "tridisperse"
    assert m.packing_inputs["n_grains"] == 32 and m.packing_inputs["seed"] == 3 and "verbose" not in m.packing_inputs


# ----------------------------------------------------------------------------- the plan, line by line

def test_the_plan_text_line_by_line(tmp_path):
    from grainmech.runtime.scenes import scene as sc

    ens = _ens(tmp_path, '[ensemble]\nmode = "zip"\nseeds = 2\n[ensemble.sweep]\n"invert.enabled" = [false, true]\n'
                         '"average.vrh" = [true, false]\n')
    s = Store(ens.store)
    m0, m1, m2, m3 = ens.members
    s.mark_running(m0.key, "m0")                                         # interrupted
    s.result_path(m2.key).parent.mkdir(parents=True, exist_ok=True)
    s.result_path(m2.key).write_text("{}")                               # corrupt
    s.put_result(m3.key, m3.inputs, {"x": 1})                            # done
    lines = en.format_plan(ens, en.member_status(ens, s)).splitlines()
    labels = ["#0 invert.enabled = false, average.vrh = true, assembly.seed = 3",
              "#1 invert.enabled = false, average.vrh = true, assembly.seed = 4",
              "#2 invert.enabled = true, average.vrh = false, assembly.seed = 3",
              "#3 invert.enabled = true, average.vrh = false, assembly.seed = 4"]
    w = max(len(x) for x in labels)
    steps = [x for x in sc.plan(m0.scene) if x.name != "write outputs"]
    plan = ["  " + x for x in sc.format_plan(m0.scene, steps).splitlines()[1:]]
    assert plan and not any("write outputs" in x for x in plan)
    detail = f"result {m2.key[:12]}: {s.result_path(m2.key)} lacks its payload or payload_sha256; truncated?"
    other = "-VRH rotation average (Section 4.2); +invert to grain-pair constants (Section 4.3)"
    want = [f"ensemble tri ({(tmp_path / 'e.toml').resolve()})",
            "  sweep (zip): invert.enabled = [false, true], average.vrh = [true, false]; seeds: 2 per point",
            f"  4 members at 2 sweep point(s); store {ens.store}", "",
            "each member runs the scene plan (member #0):"] + plan + [
            "  (each member writes its packing (npz) and result (JSON) into the store; the ensemble writes "
            f"ensemble.json, ensemble.md, ensemble.csv into {ens.base.output.dir})", "",
            f"  {'member'.ljust(w)}  store        packing  action     computes",
            f"  {labels[0].ljust(w)}  interrupted  todo     rerun      as #0  (started, never finished (a worker or "
            "the run stopped))",
            f"  {labels[1].ljust(w)}  todo         todo     run        as #0",
            f"  {labels[2].ljust(w)}  corrupt      todo     recompute  {other}  ({detail})",
            f"  {labels[3].ljust(w)}  done         todo     skip       {other}", "",
            "1 done (skipped), 3 to run (1 interrupted, 0 failed before, 1 corrupt), 0 bad input"]
    assert lines == want


def test_a_plan_whose_members_are_all_bad_input_has_no_scene_plan(tmp_path):
    ens = _ens(tmp_path, '[ensemble.sweep]\n"contacts.k_s" = [-1.0, -2.0]\n')
    lines = en.format_plan(ens, en.member_status(ens, Store(ens.store))).splitlines()
    assert lines[3] == "" and lines[4].startswith("  member ") and "each member runs" not in "\n".join(lines)
    assert lines[-1] == "0 done (skipped), 0 to run (0 interrupted, 0 failed before, 0 corrupt), 2 bad input"


# ----------------------------------------------------------------------------- more of the section, members and inputs

CLOSED = ('name = "cf"\n[density]\nkind = "fourier"\ncoefficients = { a2 = 0.1 }\n[fabric]\nl = 1.0\nN_p = 3.0\n'
          '[contacts]\nk_n = 1.0\nk_s = 0.5\n')


def test_a_close_key_is_suggested_down_to_half_similarity(tmp_path):
    # difflib's ratio of "mxxe" and "mode" is 2 x 2 / 8 = 0.5, the cut-off
    assert _refusal(tmp_path, "[ensemble]\nmxxe = 1\n") == (
        "e.toml: [ensemble] mxxe: unknown key; did you mean 'mode'? valid keys: mode, seeds, sweep, store, spectral")


def test_a_file_without_the_section_or_with_bad_toml_is_refused_naming_the_file(tmp_path):
    assert _refusal(tmp_path, "") == "e.toml: no [ensemble] table"
    with pytest.raises(InputError) as exc:
        _ens(tmp_path, "[ensemble\n")
    assert str(exc.value).startswith("e.toml")


def test_a_store_outside_the_scene_folder_needs_allow_outside(tmp_path):
    d = tmp_path / "sc"
    d.mkdir()
    p = d / "e.toml"
    p.write_text(TRI + '[ensemble]\nseeds = 1\nstore = "../st"\n', encoding="utf-8")
    with pytest.raises(InputError, match="store"):
        en.parse_ensemble(p.read_text(), p)
    assert en.parse_ensemble(p.read_text(), p, allow_outside=True).store == (tmp_path / "st").resolve()


def test_the_command_lines_out_reaches_every_member_and_allow_outside_too(tmp_path):
    d = tmp_path / "sc"
    d.mkdir()
    p = d / "e.toml"
    p.write_text(TRI + '[ensemble]\nseeds = 2\n', encoding="utf-8")
    ens = en.load_ensemble(p, store=tmp_path / "st", out=tmp_path / "o")
    assert ens.base.output.dir == (tmp_path / "o").resolve()
    assert [m.error for m in ens.members] == [None, None]
    assert [m.scene.output.dir for m in ens.members] == [(tmp_path / "o").resolve()] * 2
    p.write_text(TRI + '[output]\ndir = "../o2"\n[ensemble]\nseeds = 2\n', encoding="utf-8")
    ens = en.load_ensemble(p, store=tmp_path / "st", allow_outside=True)
    assert [m.error for m in ens.members] == [None, None] and ens.allow_outside is True
    assert [m.scene.output.dir for m in ens.members] == [(tmp_path / "o2").resolve()] * 2


def test_a_scene_file_larger_than_the_bound_is_refused(tmp_path):
    p = tmp_path / "e.toml"
    p.write_text(TRI + "[ensemble]\nseeds = 1\n" + "#" * 1_000_000 + "\n", encoding="utf-8")
    with pytest.raises(ValueError) as exc:
        en.load_ensemble(p, store=tmp_path / "st")
    assert str(exc.value) == f"{p}: {p.stat().st_size} bytes is more than the 1000000 bytes a scene file may have"


def test_a_seed_for_a_builder_that_takes_none_is_the_members_bad_input(tmp_path):
    ens = _ens(tmp_path, '[ensemble]\nseeds = [3]\n[ensemble.sweep]\n"assembly.builder" = ["tridisperse", "paper"]\n')
    assert ens.members[0].error is None
    assert ens.members[1].error == ("bad input: assembly.seed = 3 but builder 'paper' takes no seed (only "
                                    "'tridisperse' or 'spheres' do)")
    assert (ens.members[1].scene, ens.members[1].key) == (None, None)


def test_a_closed_form_member_has_no_packing(tmp_path):
    ens = _ens(tmp_path, '[ensemble.sweep]\n"contacts.k_s" = [0.5, 0.25]\n', base=CLOSED)
    m = ens.members[0]
    assert m.packing_inputs is None and m.packing_key is None and m.inputs["packing"] is None
    rows = en.member_status(ens, Store(ens.store))
    assert [(r["status"], r["packing"], r["detail"]) for r in rows] == [("todo", "-", ""), ("todo", "-", "")]


def test_a_file_assembly_is_read_from_its_absolute_path(tmp_path):
    from grainmech.runtime import assembly as am

    am.save(am.hexagonal(2, 2), tmp_path / "cell.npz")
    base = 'name = "f"\n[assembly]\nbuilder = "file"\npath = "cell.npz"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
    ens = _ens(tmp_path, '[ensemble.sweep]\n"contacts.k_s" = [8.75]\n', base=base)
    assert ens.members[0].doc["assembly"]["path"] == str((tmp_path / "cell.npz").resolve())
    assert ens.members[0].error is None


def test_the_steps_a_member_computes_are_the_plans_run_steps_without_the_outputs(tmp_path):
    from grainmech.runtime.scenes import scene as sc

    ens = _ens(tmp_path, "[ensemble]\nseeds = 1\n")
    rows = en.member_status(ens, Store(ens.store))
    plan = sc.plan(ens.members[0].scene)
    assert any(s.name == "write outputs" and s.status == "run" for s in plan)
    assert rows[0]["computes"] == [s.name for s in plan if s.status == "run" and s.name != "write outputs"]
    assert any(s.status != "run" for s in plan)


def test_a_dispersion_section_enters_the_members_inputs(tmp_path):
    base = TRI + "[dispersion]\nenabled = true\n"
    try:
        ens = _ens(tmp_path, "[ensemble]\nseeds = 1\n", base=base)
    except InputError as exc:
        pytest.fail(f"a [dispersion] scene: {exc}")
    d = ens.members[0].inputs["dispersion"]
    assert d["enabled"] is True and "models" not in d
    assert "dispersion" not in _ens(tmp_path, "[ensemble]\nseeds = 1\n").members[0].inputs


def test_the_continua_of_a_dispersion_section_enter_its_key_only_when_named(tmp_path):
    base = TRI + '[dispersion]\nenabled = true\nmodels = ["cauchy"]\n'
    d = _ens(tmp_path, "[ensemble]\nseeds = 1\n", base=base).members[0].inputs["dispersion"]
    assert d["models"] == ["cauchy"] and d["enabled"] is True


# ----------------------------------------------------------------------------- workers and ensemble files

def test_workers_are_bounded_by_four_per_core(monkeypatch):
    monkeypatch.setattr(en.os, "cpu_count", lambda: 3)
    assert en.check_workers(None) is None
    assert en.check_workers(1) == 1 and en.check_workers(12) == 12
    with pytest.raises(InputError) as exc:
        en.check_workers(13)
    assert str(exc.value) == ("--workers = 13 is more than the 12 grainmech accepts (4 single-threaded worker processes "
                              "per core of this machine's 3)")
    with pytest.raises(InputError) as exc:
        en.check_workers(0, "n_workers")
    assert str(exc.value) == "n_workers must be a positive integer, got 0"
    monkeypatch.setattr(en.os, "cpu_count", lambda: None)              # unknown: one core
    assert en.check_workers(4) == 4
    with pytest.raises(InputError, match=r"the 4 grainmech accepts \(4 single-threaded worker processes per core of "
                                         r"this machine's 1\)"):
        en.check_workers(5)


def test_is_ensemble_only_for_a_readable_toml_file_with_an_ensemble_table(tmp_path):
    cases = {"yes.toml": TRI + "[ensemble]\nseeds = 1\n", "scene.toml": TRI, "value.toml": TRI + "ensemble = 1\n",
             "bad.toml": "[ensemble\n"}
    for name, text in cases.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    assert [en.is_ensemble(tmp_path / n) for n in cases] == [True, False, False, False]
    assert en.is_ensemble(str(tmp_path / "yes.toml")) is True
    assert en.is_ensemble(tmp_path / "absent.toml") is False and en.is_ensemble(tmp_path) is False
    (tmp_path / "big.toml").write_text("[ensemble]\n" + "#" * 1_000_001, encoding="utf-8")
    assert en.is_ensemble(tmp_path / "big.toml") is False


# ----------------------------------------------------------------------------- counts, builders, spectra by dimension

FCC = ('name = "fcc"\n[assembly]\nbuilder = "crystal"\nkind = "fcc"\nnx = 2\nny = 2\nnz = 2\ndiameter = 1.0\n'
       '[contacts]\nk_n = 17.5\nk_s = 8.75\n[density]\nkind = "measured"\n[experiment]\nbc = "periodic"\n')


def test_the_member_count_of_a_zip_and_of_a_seed_list_without_a_sweep(tmp_path):
    a = ", ".join(str(1.0 + i) for i in range(101))
    b = ", ".join(str(20.0 + i) for i in range(101))
    got = _refusal(tmp_path, f'[ensemble]\nmode = "zip"\nseeds = 100\n[ensemble.sweep]\n"contacts.k_s" = [{a}]\n'
                             f'"contacts.k_n" = [{b}]\n')
    assert got.startswith("e.toml: [ensemble]: 101 sweep point(s) x 100 seed(s) = 10100 members, more than the 10000")
    seeds = ", ".join(str(i) for i in range(10_001))
    got = _refusal(tmp_path, f"[ensemble]\nseeds = [{seeds}]\n")
    assert got.startswith("e.toml: [ensemble]: 1 sweep point(s) x 10001 seed(s) = 10001 members, more than the 10000")


def test_the_member_bound_is_met_with_equality(tmp_path, monkeypatch):
    monkeypatch.setattr(en, "MAX_MEMBERS", 4)
    # a product of 2 x 3 values is 6 points
    assert _refusal(tmp_path, '[ensemble.sweep]\n"contacts.k_s" = [1.0, 2.0]\n"contacts.k_n" = [20.0, 30.0, 40.0]\n') \
        .startswith("e.toml: [ensemble]: 6 sweep point(s) x 1 seed(s) = 6 members, more than the 4")
    assert len(_ens(tmp_path, "[ensemble]\nseeds = [1, 2, 3, 4]\n").members) == 4
    assert _refusal(tmp_path, "[ensemble]\nseeds = [1, 2, 3, 4, 5]\n").startswith(
        "e.toml: [ensemble]: 1 sweep point(s) x 5 seed(s) = 5 members, more than the 4 an ensemble may have")


def test_a_swept_builder_lifts_the_builder_checks_to_each_member(tmp_path):
    ens = _ens(tmp_path, '[ensemble.sweep]\n"assembly.builder" = ["tridisperse", "paper"]\n"assembly.name" = ["A"]\n')
    assert [m.error is None for m in ens.members] == [False, False]     # each builder refuses the other's keys
    paper = 'name = "p"\n[assembly]\nbuilder = "paper"\nname = "A"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
    ens = _ens(tmp_path, '[ensemble]\nseeds = [1]\n[ensemble.sweep]\n"assembly.builder" = ["paper", "tridisperse"]\n',
               base=paper)
    assert ens.members[0].error == ("bad input: assembly.seed = 1 but builder 'paper' takes no seed (only "
                                    "'tridisperse' or 'spheres' do)")
    assert ens.members[1].error is not None and ens.members[1].error.startswith("bad input: ")


def test_seeds_and_spectra_of_a_scene_without_disks_are_refused_naming_what_it_has(tmp_path):
    assert _refusal(tmp_path, "[ensemble]\nseeds = 2\n", base=CLOSED) == (
        "e.toml: [ensemble] seeds: only [assembly] builder = 'tridisperse' or 'spheres' takes a seed; this scene's "
        "builder is none (no [assembly])")
    spectral = '[ensemble]\n[ensemble.spectral]\nk = [1.0]\n[ensemble.sweep]\n"contacts.k_s" = [0.5]\n'
    assert _refusal(tmp_path, spectral, base=CLOSED) == (
        "e.toml: [ensemble] spectral: the spectral function is that of an assembly's plane waves; this scene has "
        "no [assembly]")
    # spheres take it (docs/ensembles.md): the direction is a vector, the polarisations the three of 3-D
    assert _ens(tmp_path, spectral, base=FCC).members[0].inputs["spectral"]["polarisations"] == [
        "longitudinal", "transverse1", "transverse2"]
    assert _ens(tmp_path, '[ensemble.sweep]\n"contacts.k_s" = [0.5]\n', base=FCC).members[0].error is None


def test_a_packing_key_holds_every_parameter_of_its_builder_with_the_defaults():
    import inspect

    from grainmech.runtime.packing import tridisperse

    defaults = {k: p.default for k, p in inspect.signature(tridisperse).parameters.items()
                if k not in ("n_grains", "seed", "verbose")}
    assert "tol" in defaults and "verbose" in inspect.signature(tridisperse).parameters
    from pathlib import Path

    from grainmech.runtime.scenes import scene as sc

    scene = sc.parse_scene(TRI, Path("x.toml"))
    assert en.packing_inputs(scene) == {"kind": "packing", "builder": "tridisperse", "n_grains": 32, "seed": 3,
                                        **defaults}


def test_a_plan_without_seeds_says_so(tmp_path):
    ens = _ens(tmp_path, '[ensemble.sweep]\n"contacts.k_s" = [4.0, 0.5]\n')
    assert en.format_plan(ens, en.member_status(ens, Store(ens.store))).splitlines()[1] == (
        "  sweep (product): contacts.k_s = [4, 0.5]; seeds: -")


# ----------------------------------------------------------------------------- a member's task and payload (member.py)

def test_a_members_task_is_its_keys_inputs_and_scene_text(tmp_path):
    from grainmech.runtime.ensembles.member import task_of

    ens = _ens(tmp_path, "[ensemble]\nseeds = [4]\n")
    m = ens.members[0]
    t = task_of(m, tmp_path / "st")
    assert set(t) == {"key", "packing_key", "label", "inputs", "packing_inputs", "toml", "scene_path", "store",
                      "allow_outside", "out"}
    assert (t["key"], t["packing_key"], t["label"]) == (m.key, m.packing_key, "#0 assembly.seed = 4")
    assert t["inputs"] == m.inputs and t["packing_inputs"] == m.packing_inputs
    assert tomllib.loads(t["toml"]) == m.doc and tomllib.loads(t["toml"])["assembly"]["seed"] == 4
    assert t["scene_path"] == str(m.scene.path) and t["store"] == str(tmp_path / "st")
    assert t["allow_outside"] is False and task_of(m, "s", allow_outside=1)["allow_outside"] is True
    assert t["out"] == str(m.scene.output.dir)


def test_the_payload_drops_what_differs_from_run_to_run():
    from grainmech.runtime.ensembles.member import member_payload

    result = {"seconds": 1.5, "outputs": ["a"], "file": "x.toml", "identified": {"C_M": 1},
              "plan": [{"name": "build", "status": "run", "detail": "d"}, {"name": "invert", "status": "skip"}],
              "identify_diagnostics": {"seconds": 2.0, "factor_seconds": 3.0, "n": 4,
                                       "tensors": {"C_M": {"solve_seconds": 1.0, "cases": 3}},
                                       "factors": [{"seconds": 0.5, "nnz": 10}, {"nnz": 11}]},
              "assembly": {"n_grains": 8, "identify_seconds": 1.0, "config": {"a": 1}}}
    assert member_payload(result) == {
        "identified": {"C_M": 1},
        "identify_diagnostics": {"n": 4, "tensors": {"C_M": {"cases": 3}}, "factors": [{"nnz": 10}, {"nnz": 11}]},
        "assembly": {"n_grains": 8},
        "steps": [{"name": "build", "status": "run"}, {"name": "invert", "status": "skip"}]}
    # diagnostics of timings only leave an empty table; a result without a plan has no steps
    assert member_payload({"identify_diagnostics": {"seconds": 1.0}, "x": 1}) == {"identify_diagnostics": {}, "x": 1,
                                                                            "steps": []}
    assert member_payload({"identify_diagnostics": None}) == {"identify_diagnostics": None, "steps": []}
    assert result["identify_diagnostics"]["seconds"] == 2.0             # the result itself is left as it was


@pytest.mark.parametrize("payload, want", [
    ({"identified": {"C_M": {"matrix": [[1.0, None]]}}}, "non-finite result: identified C_M[0][1] = None"),
    ({"closed_form": {"A": {"matrix": [[1.0], [float("nan")]]}}}, "non-finite result: closed_form A[1][0] = nan"),
    ({"average": {"C_m": {"hill": {"matrix": [[float("-inf")]]}}}}, "non-finite result: hill C_m[0][0] = -inf")])
def test_a_non_finite_entry_is_the_members_error_naming_it(payload, want):
    from grainmech.errors import NonFiniteResultError
    from grainmech.runtime.ensembles.member import check_result_finite

    with pytest.raises(NonFiniteResultError) as exc:
        check_result_finite(payload)
    assert str(exc.value) == want
    assert check_result_finite({"identified": {"C_M": {"matrix": [[1.0, 2]]}}, "average": {}}) is None
    assert check_result_finite({"closed_form": {"C_M": {"matrix": [[1.0]]}}}) is None        # no average computed
