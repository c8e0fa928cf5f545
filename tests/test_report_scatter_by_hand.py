"""The report's scatter between packings and its seed ensembles (runtime/report/scatter.py, seeds.py) by hand.

Small arrays whose mean, standard deviation and Student quantiles are written out in closed form: with
one degree of freedom t is the Cauchy quantile ``tan(pi (p - 1/2))``, with two ``(2p - 1) / sqrt(2 p (1 -
p))`` (p = 0.975), so no value comes from scipy or from the code under test.  The ensembles' scene text
is typed out and read back with ``tomllib``; the members' payloads are small documents written here.
Written for the mutants of ``tools/mutation.py scatter`` (test_reproduce.py reaches the same functions
through a whole reproduction, minutes a run).
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from grainmech.errors import InputError
from grainmech.runtime.report import scatter as sc
from grainmech.runtime.report import seeds
from grainmech.runtime.report.findings import key
from grainmech.runtime.report.rows import make_row

T1 = math.tan(0.475 * math.pi)                    # t_{0.975, 1}
T2 = 0.95 / math.sqrt(2 * 0.975 * 0.025)          # t_{0.975, 2}
# scipy's quantile and these closed forms agree to a few ulp (4e-16 relative, measured); 1e-12 leaves the
# round-off of the few products below (each a few ulp) a margin of 1e3
RTOL = 1e-12


# ----------------------------------------------------------------------------- scatter

def test_the_record_of_three_values_by_hand():
    # values 1, 2, 3: mean 2, s = 1; interval of the mean t2 / sqrt(3); one more packing t2 sqrt(1 + 1/3)
    r = sc.scatter([1.0, 2.0, 3.0], paper=2.5, rounding=0, seeds=(7, 8, 9))
    assert set(r) == {"n", "mean", "std", "sem", "half_width", "ci_low", "ci_high", "prediction_half_width",
                      "rounding", "seeds", "verdict", "paper_in_ci", "paper_minus_mean", "zero"}
    assert r["n"] == 3 and r["mean"] == 2.0 and r["std"] == 1.0
    assert r["sem"] == pytest.approx(1 / math.sqrt(3), rel=RTOL)
    assert r["half_width"] == pytest.approx(T2 / math.sqrt(3), rel=RTOL)
    assert r["prediction_half_width"] == pytest.approx(T2 * math.sqrt(4 / 3), rel=RTOL)
    assert r["rounding"] == 0.0 and isinstance(r["rounding"], float)
    assert r["seeds"] == [7, 8, 9] and r["zero"] is False
    assert r["paper_minus_mean"] == 0.5 and r["paper_in_ci"] is True and r["verdict"] == "within"


def _paper_at(offset_of_pred_and_rounding, values=(1.0, 2.0, 3.0), rounding=0.0):
    # the paper's value at mean + offset, the offset written from the hand-made prediction half-width
    pred = T2 * math.sqrt(4 / 3)
    return 2.0 + offset_of_pred_and_rounding(pred, rounding)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_verdict_follows_the_prediction_interval_widened_by_the_rounding(sign):
    pred = T2 * math.sqrt(4 / 3)                   # 4.968...
    hw = T2 / math.sqrt(3)                         # 2.484...
    # 1e-6 relative margins: far beyond the 1e-12 the quantiles are known to, far below every gap tested
    cases = [(pred * (1 - 1e-6), 0.0, "within", False), (pred * (1 + 1e-6), 0.0, "outside", False),
             (pred + 0.05, 0.1, "within", False),                   # outside the interval, inside its rounding
             (pred + 0.15, 0.1, "outside", False),
             (hw * (1 - 1e-6), 0.0, "within", True), (hw * (1 + 1e-6), 0.0, "within", False),
             (hw + 0.05, 0.1, "within", True)]                      # the rounding widens the interval of the mean too
    for d, rounding, verdict, in_ci in cases:
        r = sc.scatter([1.0, 2.0, 3.0], 2.0 + sign * d, rounding)
        assert r["verdict"] == verdict, (d, rounding)
        assert r["paper_in_ci"] is in_ci, (d, rounding)
        assert r["paper_minus_mean"] == pytest.approx(sign * d, rel=1e-15, abs=1e-15)
        assert r["rounding"] == rounding


def test_without_a_rounding_the_interval_is_not_widened():
    pred = T2 * math.sqrt(4 / 3)
    r = sc.scatter([1.0, 2.0, 3.0], paper=2.0 + pred + 0.5)
    assert r["rounding"] == 0.0 and r["verdict"] == "outside"


def test_one_seed_or_no_paper_value_gives_no_verdict():
    r = sc.scatter([4.0], paper=4.0)
    assert (r["n"], r["mean"], r["std"], r["half_width"], r["prediction_half_width"]) == (1, 4.0, None, None, None)
    assert (r["verdict"], r["paper_in_ci"], r["paper_minus_mean"], r["seeds"]) == (None, None, None, None)
    r = sc.scatter([1.0, 3.0], paper=None, seeds=[1, 2])
    assert r["prediction_half_width"] == pytest.approx(T1 * math.sqrt(2) * math.sqrt(1.5), rel=RTOL)
    assert (r["verdict"], r["paper_in_ci"], r["paper_minus_mean"], r["seeds"]) == (None, None, None, [1, 2])


def test_an_entry_zero_in_every_packing_has_no_verdict():
    # at most 1e-9 of the group's largest printed value (1.0 here): zero, judged by nobody
    r = sc.scatter([1e-9, 0.0, -1e-9], paper=5.0, scale=1.0)
    assert r["zero"] is True and r["verdict"] is None and r["paper_in_ci"] is None and r["paper_minus_mean"] is None
    assert r["mean"] == 0.0
    assert sc.scatter([0.0, -0.5e-9], paper=5.0, scale=1.0)["zero"] is True
    assert sc.scatter([2e-9, 0.0, 0.0], paper=0.0, scale=1.0)["zero"] is False
    assert sc.scatter([-5.0, -6.0], paper=0.0, scale=1.0)["zero"] is False              # magnitudes, not values
    assert sc.scatter([0.0, 1e-12, 5.0], paper=0.0, scale=1e3)["zero"] is False         # the largest magnitude
    assert sc.scatter([2e-9, 1e-9], paper=0.0, scale=2.0)["zero"] is True              # 2e-9 <= 1e-9 * 2
    # no scale (a group without printed values): never zero, even for zeros
    r = sc.scatter([0.0, 0.0, 0.0], paper=0.0, scale=0.0)
    assert r["zero"] is False and r["verdict"] == "within" and r["paper_in_ci"] is True   # |d| = 0 at both widths 0
    assert sc.scatter([0.0, 0.0], paper=0.0)["zero"] is False


# ----------------------------------------------------------------------------- attach and verdicts

def _rows():
    # Table 1's A in N (printed = 1e3 x runtime kN): 26.5 N printed is 0.0265 kN, half a unit 0.05 N = 5e-5 kN
    return [make_row("1", "A_111111", "A", "RVE", 26.5, 0.03, "N"),
            make_row("1", "A_111122", "A", "RVE", 40.0, 0.04, "N"),
            make_row("1", "A_112222", "A", "RVE", None, 0.0, "N"),            # no printed value
            make_row("1", "A_111111", "B", "RVE", 2.0, 0.002, "N"),           # another assembly: its own scale
            make_row("2", "C^M_11", "288", "RVE", 6.9, 2.5, "GPa"),
            make_row("2", "C^M_22", "288", "RVE", 7.0, 2.5, "GPa")]


def test_attach_gives_each_sampled_row_its_record_with_the_rounding_and_scale_of_its_group():
    rows = _rows()
    samples = {key(rows[0]): {11: 0.0265, 12: 0.0267},
               key(rows[2]): {11: 0.0, 12: 1e-14},
               key(rows[3]): {11: 1e-14, 12: 0.0},
               key(rows[4]): {11: 1.0, 12: 2.0, 13: 3.0},
               key(rows[5]): {}}                                               # no seeds: left without a record
    sc.attach(rows, samples)
    r0 = rows[0].scatter
    assert r0["seeds"] == [11, 12] and r0["n"] == 2 and r0["mean"] == pytest.approx(0.0266, rel=1e-14)
    assert r0["rounding"] == pytest.approx(5e-5, rel=1e-12)
    assert r0["paper_minus_mean"] == pytest.approx(0.0265 - 0.0266, rel=1e-10)
    assert rows[1].scatter is None and rows[5].scatter is None
    # a row without a printed value: no rounding, no verdict; zero against its group's largest printed 40 N
    assert rows[2].scatter["rounding"] == 0.0 and rows[2].scatter["verdict"] is None
    assert rows[2].scatter["zero"] is True
    # assembly B's scale is its own 2 N = 0.002 kN: 1e-14 <= 1e-9 * 0.002
    assert rows[3].scatter["zero"] is True and rows[3].scatter["verdict"] is None
    r4 = rows[4].scatter                                                # 6.9 - 2 = 4.9 < 4.968 + 0.05
    assert r4["rounding"] == pytest.approx(0.05, rel=1e-12) and r4["verdict"] == "within"
    assert r4["paper_minus_mean"] == pytest.approx(4.9, rel=1e-15)


def test_attach_zero_rule_uses_the_scale_of_the_group():
    # a group without any printed value has no scale: never zero
    rows = [make_row("2", "C^M_13", "576", "RVE", None, 0.0, "GPa")]
    sc.attach(rows, {key(rows[0]): {1: 0.0, 2: 1e-12}})
    assert rows[0].scatter["zero"] is False and rows[0].scatter["verdict"] is None
    rows = [make_row("2", "C^M_13", "288", "RVE", 0.0, 0.0, "GPa"), make_row("2", "C^M_11", "288", "RVE", 6.9, 2.5, "GPa")]
    sc.attach(rows, {key(rows[0]): {1: 5e-9, 2: -6e-9}})
    assert rows[0].scatter["zero"] is True             # 6e-9 <= 1e-9 * 6.9
    rows = [make_row("2", "C^M_13", "288", "RVE", 0.0, 0.0, "GPa"), make_row("2", "C^M_11", "288", "RVE", 6.9, 2.5, "GPa")]
    sc.attach(rows, {key(rows[0]): {1: 5e-9, 2: -7e-9}})
    assert rows[0].scatter["zero"] is False            # 7e-9 > 6.9e-9


def test_verdicts_groups_the_judged_rows_in_order():
    rows = _rows()
    rows[0].scatter = {"verdict": "outside"}
    rows[1].scatter = {"verdict": None}
    rows[3].scatter = {"verdict": "within"}
    rows[4].scatter = {"verdict": "outside"}
    rows[5].scatter = {}
    got = sc.verdicts(rows)
    assert list(got) == ["within", "outside"]
    assert got["within"] == [rows[3]] and got["outside"] == [rows[0], rows[4]]
    assert sc.verdicts([]) == {"within": [], "outside": []}


# ----------------------------------------------------------------------------- the seed ensembles' scenes

MAIN_TEXT = '''name = "reproduce_tridisperse"
description = "grainmech reproduce: the tridisperse packings of Tables 2-4 over seeds"

[assembly]
builder = "tridisperse"
n_grains = 288
seed = 5
overlap = 0.0125

[contacts]
k_n = 17.5
k_s = 8.75

[tensors]
wanted = ["C_M", "A"]

[experiment]
bc = "paper"

[average]
vrh = true

[invert]
enabled = true
density = "isotropic"

[ensemble]
mode = "product"
store = "."
seeds = [5, 6]
[ensemble.sweep]
"assembly.n_grains" = [288, 576]
'''


def test_scene_text_written_out():
    # sizes and seeds as floats and numpy integers: the text holds integers
    got = seeds.scene_text("reproduce_tridisperse", 0.0125, 17.5, 8.75, (288.0, np.int64(576)), (5.0, 6),
                           ("C_M", "A"), True)
    assert got == MAIN_TEXT
    doc = tomllib.loads(got)
    assert doc["ensemble"]["seeds"] == [5, 6] and doc["ensemble"]["sweep"]["assembly.n_grains"] == [288, 576]
    short = seeds.scene_text("o", 0.02, 1.0, 0.5, (288,), (5,), ("C_M",), False)
    assert short == (MAIN_TEXT.replace('"reproduce_tridisperse"', '"o"').replace("0.0125", "0.02")
                     .replace("17.5", "1.0").replace("8.75", "0.5").replace('["C_M", "A"]', '["C_M"]')
                     .replace('[invert]\nenabled = true\ndensity = "isotropic"\n\n', "")
                     .replace("[5, 6]", "[5]").replace("[288, 576]", "[288]"))
    assert "[invert]" not in short


def test_the_seed_ensembles_are_written_into_the_store_and_loaded(tmp_path):
    from grainmech.derive import notation

    store = tmp_path / "st"
    main, onset = seeds.run_seed_ensembles(store, (288, 576), (5, 6, 7), 0.0125, 0.001, 17.5, 8.75)
    assert (store / ".grainmech-store").is_file()
    text = (store / "reproduce_tridisperse.toml").read_text()
    doc = tomllib.loads(text)
    assert doc["name"] == "reproduce_tridisperse" and doc["assembly"]["overlap"] == 0.0125
    assert doc["tensors"]["wanted"] == list(notation.TENSORS) and doc["invert"]["enabled"] is True
    assert doc["ensemble"]["seeds"] == [5, 6, 7]
    odoc = tomllib.loads((store / "reproduce_onset.toml").read_text())
    assert odoc["name"] == "reproduce_onset" and odoc["assembly"]["overlap"] == 0.001
    assert odoc["tensors"]["wanted"] == ["C_M"] and "invert" not in odoc and odoc["ensemble"]["seeds"] == [5]
    assert odoc["contacts"] == {"k_n": 17.5, "k_s": 8.75}
    assert sorted((m.seed, m.scene.assembly.options["n_grains"]) for m in main.members) == [
        (5, 288), (5, 576), (6, 288), (6, 576), (7, 288), (7, 576)]
    assert sorted((m.seed, m.scene.assembly.options["n_grains"]) for m in onset.members) == [(5, 288), (5, 576)]
    assert main.store == store and onset.store == store
    # the same scene again: the file is left as it is; another scene: rewritten
    before = (store / "reproduce_tridisperse.toml").stat().st_ino
    again, _ = seeds.run_seed_ensembles(store, (288, 576), (5, 6, 7), 0.0125, 0.001, 17.5, 8.75)
    assert (store / "reproduce_tridisperse.toml").stat().st_ino == before
    assert [m.key for m in again.members] == [m.key for m in main.members]
    other, _ = seeds.run_seed_ensembles(store, (288,), (5,), 0.0125, 0.001, 17.5, 8.75)
    assert tomllib.loads((store / "reproduce_tridisperse.toml").read_text())["ensemble"]["seeds"] == [5]
    assert len(other.members) == 1


# ----------------------------------------------------------------------------- a member's payload read back

def _payload():
    fabric = {"N_p": 2.5, "l2N_p": 0.75, "l4N_p": 0.125, "harmonics": {"a2": 0.1}, "harmonics_l2": {"a2": 0.2},
              "harmonics_l4": {"a2": 0.3}}
    inv = {"tensor": "C_M", "constants": {"K_n^M": 17.5, "K_s^M": None}, "rank_deficient": True,
           "residual": 0.5, "rel_residual": None, "cond": None, "singular_values": [2.0, None],
           "undetermined": ["K_s^M"], "density": "isotropic", "cond_unscaled": 3.0, "cond_determined": None,
           "min_norm": {"K_n^M": 17.5, "K_s^M": 0.0}, "subspace": "full", "asymmetry": 0.25, "n_entries": 6,
           "stderr": {"K_n^M": 0.5, "K_s^M": None}, "inadmissible": ["K_s^M < 0"], "notes": ["a note"]}
    return {"identified": {"C_M": {"matrix": [[1, 2], [2, 5]]}, "A": {"matrix": [[3.5]]}, "C_m": {"matrix": [[6]]}},
            "fabric": fabric,
            "average": {"C_M": {"hill": {"matrix": [[1.5, 0], [0, 2]]}}},
            "inversion": {"C_M": dict(inv, model={"matrix": [[4, 0], [0, 4]]})}}


def test_member_tensors_reads_the_identified_matrices_and_the_fabric():
    t = seeds.member_tensors(_payload())
    assert t.C_M.dtype == float and t.C_M.tolist() == [[1.0, 2.0], [2.0, 5.0]]
    assert t.C_m.tolist() == [[6.0]] and t.A.tolist() == [[3.5]]
    assert seeds.member_tensors(dict(_payload(), identified={"C_M": {"matrix": [[1]]}})).C_m is None
    f = t.fabric
    assert (f.N_p, f.l2N_p, f.l4N_p) == (2.5, 0.75, 0.125)
    assert (f.harmonics, f.harmonics_l2, f.harmonics_l4) == ({"a2": 0.1}, {"a2": 0.2}, {"a2": 0.3})


def test_nan_and_matrix():
    assert math.isnan(seeds.nan_of(None)) and seeds.nan_of(3) == 3.0 and isinstance(seeds.nan_of(3), float)
    assert seeds.nan_of("2.5") == 2.5
    m = seeds.as_matrix({"matrix": [[1, 2]]})
    assert m.dtype == float and m.shape == (1, 2)


def test_inversion_reads_nulls_back_as_nan_and_a_rank_deficient_null_cond_as_inf():
    doc = _payload()["inversion"]["C_M"]
    inv = seeds.inversion(doc)
    assert inv.tensor == "C_M" and inv.constants["K_n^M"] == 17.5 and math.isnan(inv.constants["K_s^M"])
    assert inv.residual == 0.5 and math.isnan(inv.rel_residual)
    assert inv.cond == math.inf
    assert inv.singular_values[0] == 2.0 and math.isnan(inv.singular_values[1]) and inv.singular_values.shape == (2,)
    assert inv.undetermined == ["K_s^M"] and inv.density == "isotropic"
    assert inv.cond_unscaled == 3.0 and math.isnan(inv.cond_determined)
    assert inv.min_norm == {"K_n^M": 17.5, "K_s^M": 0.0} and inv.subspace == "full"
    assert inv.asymmetry == 0.25 and inv.n_entries == 6
    assert inv.stderr["K_n^M"] == 0.5 and math.isnan(inv.stderr["K_s^M"])
    assert inv.inadmissible == ["K_s^M < 0"] and inv.notes == ["a note"]
    # a null cond of a full-rank fit is a number that was not finite, not a rank deficiency
    assert math.isnan(seeds.inversion(dict(doc, rank_deficient=False)).cond)
    assert seeds.inversion(dict(doc, cond=12.0)).cond == 12.0
    assert seeds.inversion(dict(doc, cond=12.0, rank_deficient=False)).cond == 12.0
    full = seeds.inversion(dict(doc, rel_residual=0.125, cond_determined=4.0, subspace="sym_jk"))
    assert (full.rel_residual, full.cond_determined, full.subspace) == (0.125, 4.0, "sym_jk")


def test_rve_of_gives_the_tensors_the_averages_the_inversions_and_the_models():
    ident, hill, inv, model = seeds.rve_of(_payload())
    assert ident.C_M.tolist() == [[1.0, 2.0], [2.0, 5.0]]
    assert list(hill) == ["C_M"] and hill["C_M"].dtype == float and hill["C_M"].tolist() == [[1.5, 0.0], [0.0, 2.0]]
    assert list(inv) == ["C_M"] and inv["C_M"].constants["K_n^M"] == 17.5
    assert list(model) == ["C_M"] and model["C_M"].dtype == float and model["C_M"].tolist() == [[4.0, 0.0], [0.0, 4.0]]


# ----------------------------------------------------------------------------- run_seeds on a prepared store

def _member_payload(value):
    return {"identified": {"C_M": {"matrix": [[float(value)]], "labels": ["11"]}}}


@pytest.fixture
def prepared(tmp_path, monkeypatch):
    """A store holding the results of every member but those ``todo`` names, and the first seed's packings (one
    hexagonal cell of n x 2 grains per size and ensemble, so that the one read back is known); the members left to
    run go to a stand-in for the Dask execution that records a result, or a failure for the keys in ``fail``.  The
    progress line and the cluster are stand-ins too, which record what they were given."""
    import contextlib

    from grainmech.runtime import assembly as am
    from grainmech.runtime.ensembles import run as run_mod
    from grainmech.runtime.ensembles.store import Store

    store = tmp_path / "st"
    sizes, seed_list = (288, 576), (5, 6)
    state = {"calls": [], "clients": [], "opened": [], "progress": []}

    def prepare(todo=(), fail=(), packings=True):
        main, onset = seeds.run_seed_ensembles(store, sizes, seed_list, 0.0125, 0.001, 17.5, 8.75)
        s = Store(store)
        state["members"] = {}
        for name, ens in (("main", main), ("onset", onset)):
            for m in ens.members:
                n = m.scene.assembly.options["n_grains"]
                state["members"][(name, n, m.seed)] = m
                if (name, n, m.seed) not in todo:
                    s.put_result(m.key, m.inputs, _member_payload(n + m.seed + (0.5 if name == "onset" else 0)))
                if packings and m.seed == 5:
                    cells = {("main", 288): 2, ("main", 576): 3, ("onset", 288): 4, ("onset", 576): 5}
                    s.put_packing(m.packing_key, m.packing_inputs, am.hexagonal(cells[(name, n)], 2))
        state["fail"] = {state["members"][k].key for k in fail}
        return s

    def execute(client, tasks, job=None, weights=None, poll=0.25):
        s = Store(store)
        state["clients"].append(client)
        state["calls"].append([(t["label"], w) for t, w in zip(tasks, weights)])
        out = []
        for t in tasks:
            if t["key"] in state["fail"]:
                s.put_failed(t["key"], t["inputs"], "boom")
                out.append({"key": t["key"], "error": "boom"})
            else:
                s.put_result(t["key"], t["inputs"], _member_payload(-1.0))
                out.append({"key": t["key"], "error": None})
        return out

    class Job:
        def set_info(self, info):
            pass

    @contextlib.contextmanager
    def task(label, total=None, *, expected_seconds=None, stream=None, unit=None):
        state["progress"].append((label, total, unit))
        yield Job()

    @contextlib.contextmanager
    def open_client(scheduler=None, n_workers=None):
        state["opened"].append((scheduler, n_workers))
        yield "the cluster"

    monkeypatch.setattr(run_mod.cluster, "execute", execute)
    monkeypatch.setattr(run_mod.cluster, "open_client", open_client)
    monkeypatch.setattr(run_mod.progress_mod, "task", task)
    monkeypatch.delenv("GRAINMECH_SCHEDULER", raising=False)
    state["prepare"], state["store"], state["sizes"], state["seeds"] = prepare, store, sizes, seed_list
    return state


CLIENT = object()


def _run(state, sizes=None, **kw):
    kw.setdefault("client", CLIENT)
    return seeds.run_seeds(state["store"], sizes or state["sizes"], state["seeds"], overlap=0.0125,
                           onset_overlap=0.001, k_n=17.5, k_s=8.75, **kw)


def test_run_seeds_reads_every_member_and_the_first_seed_packings(prepared):
    import time

    prepared["prepare"](todo=[("main", 576, 6), ("main", 288, 6), ("onset", 288, 5)], fail=[("main", 288, 6)])
    t0 = time.perf_counter()
    out = _run(prepared)
    elapsed = time.perf_counter() - t0
    # the heaviest first: the onset packing of 288 grains weighs 3 x 288 / 288, a member of N grains N / 288
    m = prepared["members"]
    assert prepared["calls"] == [[(m[("onset", 288, 5)].label, 3.0), (m[("main", 576, 6)].label, 2.0),
                                  (m[("main", 288, 6)].label, 1.0)]]
    assert prepared["clients"] == [CLIENT] and prepared["opened"] == []
    assert prepared["progress"] == [("tridisperse packings (2 seeds x N = 288, 576, and the jamming onset): 3 members "
                                     "to run (3 in the store)", 6.0,
                                     "units of work (1 = a packing of 288 grains and its identification)")]
    assert (out.sizes, out.seeds, out.store) == ((288, 576), (5, 6), str(prepared["store"].resolve()))
    assert sorted(out.payloads) == [(288, 5), (576, 5), (576, 6)]
    assert out.payloads[(576, 5)] == _member_payload(576 + 5) and out.payloads[(576, 6)] == _member_payload(-1.0)
    assert out.failed == {(288, 6): "boom"}
    assert sorted(out.onset) == [288, 576]
    assert out.onset[288] == _member_payload(-1.0) and out.onset[576] == _member_payload(576 + 5.5)
    assert {n: a.n_grains for n, a in out.assemblies.items()} == {288: 2 * 2, 576: 3 * 2}
    assert {n: a.n_grains for n, a in out.onset_assemblies.items()} == {288: 4 * 2, 576: 5 * 2}
    assert out.counts == {"members": 6, "ran": 3, "skipped": 3, "failed": 1}
    assert 0 < out.seconds <= elapsed
    # the ensembles' own outputs are not written (the report writes its own)
    assert sorted(p.name for p in prepared["store"].iterdir()) == [
        ".grainmech-store", "failed", "packings", "refs", "reproduce_onset.toml", "reproduce_tridisperse.toml", "results"]


def test_run_seeds_with_everything_stored_runs_nothing(prepared):
    prepared["prepare"]()
    out = _run(prepared, client=None)
    assert prepared["calls"] == [] and prepared["opened"] == [] and prepared["progress"] == []
    assert out.counts == {"members": 6, "ran": 0, "skipped": 6, "failed": 0} and out.failed == {}


def test_run_seeds_without_a_client_opens_one_on_the_scheduler_and_workers_given(prepared):
    prepared["prepare"](todo=[("main", 288, 6)])
    out = _run(prepared, client=None, scheduler="tcp://example:8786", n_workers=2)
    assert prepared["opened"] == [("tcp://example:8786", 2)] and prepared["clients"] == ["the cluster"]
    assert out.counts["ran"] == 1
    with pytest.raises(InputError, match="n_workers"):
        _run(prepared, client=None, n_workers=10 ** 6)


def test_run_seeds_refuses_when_the_first_seed_or_an_onset_packing_failed(prepared):
    prepared["prepare"](todo=[("main", 288, 5), ("onset", 576, 5)], fail=[("main", 288, 5), ("onset", 576, 5)])
    with pytest.raises(RuntimeError) as exc:
        _run(prepared)
    store = prepared["store"].resolve()
    # the onset failure of N = 576 is not a failure of the main member of N = 576 (done here)
    assert str(exc.value) == (f"the report's own members failed (the store {store} keeps their errors): "
                              "N = 288, seed 5: boom; onset packing N = 576: boom")


@pytest.mark.parametrize("which", ["main", "onset"])
def test_run_seeds_refuses_a_failed_first_seed_or_onset_packing_alone(prepared, which):
    prepared["prepare"](todo=[(which, 576, 5)], fail=[(which, 576, 5)])
    with pytest.raises(RuntimeError) as exc:
        _run(prepared)
    what = "N = 576, seed 5: boom" if which == "main" else "onset packing N = 576: boom"
    assert str(exc.value).endswith(f"keeps their errors): {what}")


def test_a_failed_later_seed_does_not_stop_the_report(prepared):
    prepared["prepare"](todo=[("main", 576, 6)], fail=[("main", 576, 6)])
    out = _run(prepared)
    assert out.failed == {(576, 6): "boom"} and sorted(out.payloads) == [(288, 5), (288, 6), (576, 5)]


def test_a_size_that_is_bad_input_is_named_by_its_sweep_value(prepared):
    prepared["prepare"]()
    with pytest.raises(RuntimeError) as exc:
        _run(prepared, sizes=(288, 0))
    msg = str(exc.value)
    assert "N = 0, seed 5: bad input: " in msg and "; onset packing N = 0: bad input: " in msg
    assert "n_grains: must be > 0, got 0" in msg


def test_run_seeds_refuses_a_lost_packing_of_the_first_seed(prepared):
    prepared["prepare"](packings=False)
    with pytest.raises(RuntimeError) as exc:
        _run(prepared)
    label = prepared["members"][("main", 288, 5)].label
    assert str(exc.value).startswith(f"the store lost the packing of {label}: packing ")
    assert str(exc.value).endswith(": no entry")
