"""Ensemble scenes (runtime/ensembles/: ensemble.py, member.py, cluster.py, run.py): the [ensemble] section, the
plan, and runs end to end on a real LocalCluster of 2 worker processes, one of which is killed."""

import json
import os
import signal
import threading
import time
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from grainmech.errors import InputError
from grainmech.runtime import assembly as am
from grainmech.runtime.ensembles import ensemble as en
from grainmech.runtime.scenes import scene as sc
from grainmech.runtime.ensembles.run import run_ensemble
from grainmech.runtime.ensembles.store import Store

PAPER = """
name = "ens"
[assembly]
builder = "paper"
name = "A"
[contacts]
k_n = 17.5
k_s = 8.75
[invert]
enabled = true
source = "unit_cell"
"""

TRI = """
name = "tri"
[assembly]
builder = "tridisperse"
n_grains = 32
seed = 3
[contacts]
k_n = 17.5
k_s = 8.75
[tensors]
wanted = ["C_M"]
[invert]
enabled = true
"""


def _write(tmp_path, text, name="ens.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# ----------------------------------------------------------------------------- the section

def test_product_sweep_with_seeds_expands_every_combination(tmp_path):
    p = _write(tmp_path, TRI + '[ensemble]\nseeds = 3\n[ensemble.sweep]\n"assembly.n_grains" = [32, 64]\n'
                                '"contacts.k_s" = [4.0, 8.0]\n')
    ens = en.load_ensemble(p)
    assert len(ens.members) == 2 * 2 * 3 and len(ens.points) == 4
    m = ens.members[4]   # (32, 8.0), second seed
    assert m.overrides == {"assembly.n_grains": 32, "contacts.k_s": 8.0, "assembly.seed": 4}
    a = m.scene.assembly
    assert a.n_grains == 32 and a.options["seed"] == 4 and m.scene.contacts.k_s == 8.0
    assert m.point == (("assembly.n_grains", 32), ("contacts.k_s", 8.0))
    assert len({x.key for x in ens.members}) == 12
    # the packing does not depend on k_s: two members per packing
    assert len({x.packing_key for x in ens.members}) == 6


def test_zip_sweep_pairs_values_and_seed_lists(tmp_path):
    p = _write(tmp_path, TRI + '[ensemble]\nmode = "zip"\nseeds = [7, 11]\n[ensemble.sweep]\n'
                                '"assembly.n_grains" = [32, 64]\n"contacts.k_s" = [4.0, 8.0]\n')
    ens = en.load_ensemble(p)
    got = [(m.scene.assembly.n_grains, m.scene.contacts.k_s, m.seed) for m in ens.members]
    assert got == [(32, 4.0, 7), (32, 4.0, 11), (64, 8.0, 7), (64, 8.0, 11)]


def test_a_table_entry_can_be_swept(tmp_path):
    text = ('[density]\nkind = "fourier"\ncoefficients = { a2 = 0.1 }\n[fabric]\nl = 1.0\nN_p = 3.0\n'
            '[contacts]\nk_n = 1.0\nk_s = 0.5\n[ensemble.sweep]\n"density.coefficients.a2" = [0.0, 0.2]\n')
    ens = en.load_ensemble(_write(tmp_path, text))
    assert [m.scene.density.coefficients["a2"] for m in ens.members] == [0.0, 0.2]


@pytest.mark.parametrize("section, message", [
    ('[ensemble.sweep]\n"contacts.ks" = [1.0]\n', "did you mean 'k_s'"),
    ('[ensemble.sweep]\n"output.dir" = ["a"]\n', "outputs change no number"),
    ('[ensemble.sweep]\n"contacts" = [1.0]\n', "dotted key"),
    ('[ensemble]\nmode = "zip"\n[ensemble.sweep]\n"contacts.k_s" = [1.0, 2.0]\n"contacts.k_n" = [1.0]\n', "one length"),
    ('[ensemble]\nseeds = 2\n[ensemble.sweep]\n"assembly.seed" = [1, 2]\n', "give the seeds one way"),
    ('[ensemble]\nmode = "grid"\nseeds = 2\n', "unknown value 'grid'"),
    ('[ensemble]\nseed = 2\n', "did you mean 'seeds'"),
    ('[ensemble]\nseeds = 0\n', "integer >= 1"),
    ('[ensemble.sweep]\n"contacts.k_s" = []\n', "non-empty array"),
    ('[ensemble.sweep]\n"contacts.k_s" = [1.0, 1.0]\n', "listed twice"),
])
def test_a_bad_ensemble_section_is_an_error_naming_the_key(tmp_path, section, message):
    with pytest.raises(InputError, match=message) as exc:   # the project's error type (a ValueError)
        en.load_ensemble(_write(tmp_path, TRI + section))
    assert str(exc.value).startswith("ens.toml: [ensemble]")


def test_a_member_with_bad_values_is_bad_input_and_the_others_are_not(tmp_path):
    ens = en.load_ensemble(_write(tmp_path, TRI + '[ensemble.sweep]\n"contacts.k_s" = [8.0, -1.0]\n'
                                                  '"assembly.n_grains" = [32, 0]\n'))
    errors = [m.error for m in ens.members]
    assert errors[0] is None
    assert "k_s" in errors[2] and "must satisfy K_s >= 0" in errors[2]
    assert "n_grains" in errors[1] and "must be > 0" in errors[1]


def test_member_toml_round_trips(tmp_path):
    doc = {"name": "x", "assembly": {"builder": "paper", "name": "A", "repeat": [1, 2]},
           "density": {"kind": "expression", "expr": 'exp(k*cos(2*t))/(2*pi*besseli(0, "k"))\n',
                       "params": {"k": 1e-05}}, "contacts": {"k_n": float("inf"), "k_s": 8.75, "G": 0}}
    assert tomllib.loads(en.to_toml(doc)) == doc


def test_plan_lists_members_what_they_compute_and_the_store(tmp_path):
    p = _write(tmp_path, PAPER + '[ensemble]\nstore = "st"\n[ensemble.sweep]\n"contacts.k_s" = [4.375, 8.75]\n')
    ens = en.load_ensemble(p)
    store = Store(ens.store)
    assert ens.store == (tmp_path / "st").resolve()
    text = en.format_plan(ens, en.member_status(ens, store))
    assert "#0 contacts.k_s = 4.375" in text and "#1 contacts.k_s = 8.75" in text
    assert "experiment C_M (eq. 25)" in text and "0 done (skipped), 2 to run" in text


def test_ensemble_help_lists_the_cluster_options(capsys):
    from grainmech.runtime.cli import main

    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    assert "--scheduler" in out and "GRAINMECH_SCHEDULER" in out and "--json" in out


# ----------------------------------------------------------------------------- on a LocalCluster

def test_members_on_the_cluster_equal_the_scene_run_directly(tmp_path, client):
    good = am.save(am.paper_assembly("B"), tmp_path / "B.npz")
    (tmp_path / "bad.npz").write_bytes(b"not an npz archive")
    text = PAPER + '[ensemble.sweep]\n"contacts.k_s" = [4.375, 8.75, -2.0]\n'
    ens = en.load_ensemble(_write(tmp_path, text))
    doc = run_ensemble(ens, client=client, progress=False)
    assert doc["counts"] == {"members": 3, "ran": 2, "skipped": 0, "done": 2, "failed": 1}
    assert "must satisfy K_s >= 0" in doc["members"][2]["error"]
    store = Store(ens.store)
    for m in ens.members[:2]:
        # the direct run writes elsewhere: a scene's run swaps in its whole output folder
        direct = sc.run_scene(replace(m.scene, output=replace(m.scene.output, dir=tmp_path / f"direct{m.index}")))
        got = store.get_result(m.key)["payload"]
        for t in ("C_M", "C_m", "A"):
            np.testing.assert_array_equal(got["identified"][t]["matrix"], direct["identified"][t]["matrix"])
            assert got["inversion"][t]["constants"] == direct["inversion"][t]["constants"]
        # a point of one member: its mean is its value
        pt = next(p for p in doc["points"] if p["values"] == {"contacts.k_s": m.scene.contacts.k_s})
        assert pt["statistics"]["identified:C_M_11"]["mean"] == direct["identified"]["C_M"]["matrix"][0][0]
    out = ens.base.output.dir
    def no_constant(name):   # NaN, Infinity: never in a JSON of grainmech
        raise AssertionError(f"{name} in ensemble.json")

    assert json.loads((out / "ensemble.json").read_text(), parse_constant=no_constant)["counts"]["done"] == 2
    one = next(p for p in doc["points"] if p["values"] == {"contacts.k_s": 4.375})["statistics"]
    assert one["identified:C_M_11"]["n"] == 1 and one["identified:C_M_11"]["half_width"] is None  # null: one member
    assert (out / "ensemble.md").is_file() and (out / "ensemble.csv").read_text().startswith("contacts.k_s,quantity")
    # a member with an unreadable assembly file is refused by the scene validation before any work and
    # is reported as failed beside the others
    text2 = ('[assembly]\nbuilder = "file"\npath = "B.npz"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
             '[ensemble.sweep]\n"assembly.path" = ["B.npz", "bad.npz"]\n')
    ens2 = en.load_ensemble(_write(tmp_path, text2, "files.toml"))
    doc2 = run_ensemble(ens2, client=client, progress=False)
    assert [m["status"] for m in doc2["members"]] == ["done", "failed"]
    assert "not a readable .npz" in doc2["members"][1]["error"]
    assert ens2.members[1].key is None and "not a readable .npz" in ens2.members[1].error
    assert good.is_file()


def _killer(store_root, done: threading.Event, killed: list):
    """Kill (SIGKILL) the worker process of the first member seen running."""
    running = store_root / "running"
    t_end = time.time() + 60
    while not done.is_set() and time.time() < t_end:
        for f in running.glob("*.json") if running.is_dir() else []:
            try:
                info = json.loads(f.read_text())
            except ValueError:
                continue
            time.sleep(0.05)  # let it get into its packing
            os.kill(info["pid"], signal.SIGKILL)
            killed.append(info)
            return
        time.sleep(0.02)


def test_a_worker_killed_mid_member_gives_the_numbers_of_an_uninterrupted_run(tmp_path, client):
    # members of 256 grains (packing and identification take about a second): the kill, 0.05 s after a member's
    # "running" marker appears, lands inside it on a fast machine too (32 grains could finish first)
    text = TRI.replace("n_grains = 32", "n_grains = 256") + '[ensemble]\nseeds = 2\nstore = "STORE"\n'
    ref = en.load_ensemble(_write(tmp_path, text.replace("STORE", "ref")))
    ref_doc = run_ensemble(ref, client=client, progress=False, write=False)
    ens = en.load_ensemble(_write(tmp_path, text.replace("STORE", "killed"), "killed.toml"))
    done, killed = threading.Event(), []
    th = threading.Thread(target=_killer, args=(ens.store, done, killed), daemon=True)
    th.start()
    try:
        doc = run_ensemble(ens, client=client, progress=False, write=False)
    finally:
        done.set()
        th.join(5)
    assert killed, "no member was seen running"
    assert doc["counts"]["done"] == 2 and doc["counts"]["failed"] == 0
    pid = killed[0]["pid"]
    # the killed member was finished by a worker other than the one killed
    key = killed[0]["key"]
    assert Store(ens.store).get_result(key)["worker"].split(":")[1] != str(pid)
    for a, b in zip(ref.members, ens.members):
        assert a.key == b.key
        pa, pb = Store(ref.store).get_result(a.key)["payload"], Store(ens.store).get_result(b.key)["payload"]
        assert pa == pb
    assert ref_doc["points"][0]["statistics"] == doc["points"][0]["statistics"]
    client.wait_for_workers(2, timeout=60)   # the nanny restarted the killed worker


def test_the_example_of_docs_ensembles_md_expands_as_documented(tmp_path):
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "ensembles.md").read_text(encoding="utf-8")
    example = text.split("```toml\n", 1)[1].split("```", 1)[0]
    ens = en.load_ensemble(_write(tmp_path, example, "tridisperse_convergence.toml"))
    assert len(ens.members) == 3 * 2 * 4 and len(ens.points) == 6
    assert sorted({m.seed for m in ens.members}) == [2015, 2016, 2017, 2018]
    assert ens.store == (tmp_path / "out" / "store").resolve()
    # the two messages quoted in the docs
    for line in text.split("```\nens.toml: ", 1)[1].split("```", 1)[0].strip().splitlines():
        msg = line.removeprefix("ens.toml: ")
        bad = TRI + ('[ensemble.sweep]\n"contacts.ks" = [1.0]\n' if "ks" in msg else
                     '[ensemble]\nmode = "zip"\n[ensemble.sweep]\n"contacts.k_s" = [1.0, 2.0]\n"contacts.k_n" = [1.0]\n')
        with pytest.raises(ValueError) as exc:
            en.load_ensemble(_write(tmp_path, bad))
        assert str(exc.value) == "ens.toml: " + msg


def test_progress_goes_through_the_one_mechanism_with_members_running_failed_and_time_left(monkeypatch):
    import io

    from grainmech.runtime import progress
    from grainmech.runtime.ensembles import cluster

    class Tty(io.StringIO):
        def isatty(self):
            return True

    class Future:
        def __init__(self, record):
            self.record = record

        def done(self):
            return True

        def result(self):
            if isinstance(self.record, Exception):
                raise self.record
            return self.record

        def release(self):
            pass

    class Client:
        def __init__(self, records):
            self.records = iter(records)

        def submit(self, fn, *args, **kw):
            return Future(next(self.records))

        def nthreads(self):
            return {"w1": 1, "w2": 1}

    tasks = [{"key": f"k{i}", "packing_key": None, "label": f"#{i}", "store": "/nonexistent"} for i in range(3)]
    done = {"status": "done", "seconds": 1.0, "worker": "w", "packing_built": False, "error": None}
    records = [dict(done, key="k0"), dict(done, key="k1", status="failed", error="ValueError: floppy"),
               RuntimeError("worker lost")]
    # elsewhere than on a terminal (a log, a pipe): no progress, only the failures
    log = io.StringIO()
    with progress.task("ensemble e", total=3, stream=log, unit="members") as job:
        out = cluster.execute(Client(records), tasks, job)
    text = log.getvalue().splitlines()
    assert [r["status"] for r in out] == ["done", "failed", "failed"]
    assert out[2]["error"] == "RuntimeError: worker lost"
    assert text == ["member #1 failed: ValueError: floppy", "member #2 failed: RuntimeError: worker lost"]
    # the time left is the mechanism's: elapsed x (total - done) / done
    t = progress.Task("x", total=10)
    t.done, t.t0 = 4, t.t0 - 30.0
    t.set_info(cluster.member_info(2, 1))
    assert t.line().startswith("x, 4 of 10, 2 running, 1 failed, 30 s elapsed, about 45 s left")
    # a terminal gets the live line, redrawn
    tty = Tty()
    with progress.task("ensemble e", total=1, stream=tty, unit="members") as job:
        cluster.execute(Client([dict(done, key="k0")]), tasks[:1], job)
    assert "\r\033[Kensemble e, 1 of 1 members, 0 running, 0 failed" in tty.getvalue()
    # quiet (--json, --quiet): nothing
    quiet = io.StringIO()
    monkeypatch.setattr(progress, "_state", {"quiet": True, "stack": []})
    with progress.task("ensemble e", total=1, stream=quiet) as job:
        cluster.execute(Client([dict(done, key="k0")]), tasks[:1], job)
    assert quiet.getvalue() == ""


def test_cli_json_on_an_existing_scheduler_from_the_environment(tmp_path, client, capsys, monkeypatch):
    from grainmech.runtime.cli import main

    p = _write(tmp_path, PAPER.replace('name = "A"', 'name = "C"') + '[ensemble.sweep]\n"contacts.k_s" = [2.0, 3.0]\n')
    monkeypatch.setenv("GRAINMECH_SCHEDULER", client.scheduler.address)
    assert main(["run", str(p), "--json"]) == 0
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert doc["counts"]["done"] == 2 and cap.err == ""       # --json: no progress line
    workers = {f"{w['host']}:{w['pid']}" for w in client.run(lambda: {"host": __import__("socket").gethostname(),
                                                                         "pid": os.getpid()}).values()}
    assert {m["worker"] for m in doc["members"]} <= workers   # ran on that cluster's workers
    monkeypatch.delenv("GRAINMECH_SCHEDULER")
    assert main(["run", str(p), "--plan"]) == 0
    assert "2 done (skipped), 0 to run" in capsys.readouterr().out
    assert main(["run", str(p), "--scheduler", client.scheduler.address, "--quiet"]) == 0
    assert "2 done (0 computed now, 2 from the store)" in capsys.readouterr().out


def test_seeds_need_a_seeded_builder(tmp_path):
    with pytest.raises(ValueError, match="only \\[assembly\\] builder = 'tridisperse' or 'spheres' takes a seed; this scene's builder is 'paper'"):
        en.load_ensemble(_write(tmp_path, PAPER + "[ensemble]\nseeds = 2\n"))


def test_a_non_finite_tensor_entry_fails_the_member():
    from grainmech.runtime.ensembles.member import check_result_finite

    doc = {"matrix": [[1.0, None], [0.0, 2.0]], "labels": ["a", "b"], "unit": "GPa"}
    from grainmech.errors import NonFiniteResultError

    with pytest.raises(NonFiniteResultError, match=r"non-finite result: identified C_M\[0\]\[1\] = None"):
        check_result_finite({"identified": {"C_M": doc}})
    check_result_finite({"identified": {"C_M": {"matrix": [[1.0]]}}, "average": {"C_M": {"hill": {"matrix": [[1.0]]}}}})


# ----------------------------------------------------------------------------- the hardened scene rules

def test_sweepable_keys_are_the_keys_the_scene_validation_accepts(tmp_path):
    import inspect

    from grainmech.runtime.packing import tridisperse

    # [assembly] of a builder: "builder" and the parameters of the builder function itself
    want = ("builder",) + tuple(inspect.signature(tridisperse).parameters)
    assert en.sweepable_keys("assembly", "tridisperse") == want
    assert en.sweepable_keys("contacts") == ("k_n", "k_s", "k_ns", "G", "G_t")
    # a builder option that no key list names (overlap) can be swept; a key of another builder cannot
    ens = en.load_ensemble(_write(tmp_path, TRI + '[ensemble.sweep]\n"assembly.overlap" = [1e-3, 1e-2]\n'))
    assert [m.scene.assembly.options["overlap"] for m in ens.members] == [1e-3, 1e-2]
    with pytest.raises(InputError, match=r"\[ensemble\] sweep 'assembly.nx': builder 'tridisperse' has no key 'nx'"):
        en.load_ensemble(_write(tmp_path, TRI + '[ensemble.sweep]\n"assembly.nx" = [2, 4]\n'))


def test_the_store_of_a_scene_stays_inside_its_folder_unless_allowed(tmp_path):
    (tmp_path / "scenes").mkdir()
    p = _write(tmp_path / "scenes", TRI + '[ensemble]\nseeds = 1\nstore = "../elsewhere"\n')
    with pytest.raises(InputError, match=r"\[ensemble\] store: '../elsewhere' leaves the scene's folder"):
        en.load_ensemble(p)
    assert en.load_ensemble(p, allow_outside=True).store == (tmp_path / "elsewhere").resolve()
    # the command line's --store is the user's own choice, as --out is
    assert en.load_ensemble(p, store=tmp_path / "cli").store == (tmp_path / "cli").resolve()


def test_the_command_lines_out_may_be_anywhere_and_a_scene_files_dir_stays_inside(tmp_path, client, capsys):
    from grainmech.runtime.cli import main
    from grainmech.runtime.scenes.outdir import OutputFolderError

    (tmp_path / "scenes").mkdir()
    two = TRI.replace("[invert]\nenabled = true\n", "")
    sweep = '[ensemble.sweep]\n"contacts.k_s" = [4.0, 8.0]\n'    # one packing shared: built by its own task
    p = _write(tmp_path / "scenes", two + sweep)
    other, store = tmp_path / "elsewhere" / "out", tmp_path / "store"
    # a scene outside the package, --out outside its folder: the members are not bad input
    ens = en.load_ensemble(p, store=store, out=other)
    assert [m.error for m in ens.members] == [None, None] and ens.base.output.dir == other.resolve()
    # where the outputs go changes no key
    assert [m.key for m in ens.members] == [m.key for m in en.load_ensemble(p, store=store).members]
    assert main(["run", str(p), "--out", str(other), "--store", str(store), "--scheduler",
                 client.scheduler.address, "--quiet"]) == 0
    assert "2 done (2 computed now, 0 from the store), 0 failed" in capsys.readouterr().out
    assert json.loads((other / "ensemble.json").read_text())["counts"]["done"] == 2
    # a folder named inside the scene file stays inside the scene's folder; --out replaces it
    own = _write(tmp_path / "scenes", two + '[output]\ndir = "../x"\n' + sweep, "own.toml")
    with pytest.raises(InputError, match=r"\[output\] dir: '../x' leaves the scene's folder"):
        en.load_ensemble(own, store=store)
    assert [m.error for m in en.load_ensemble(own, store=store, out=other).members] == [None, None]
    # from the command line too, never the scene's folder nor a folder above it
    for bad in (tmp_path / "scenes", tmp_path):
        with pytest.raises(OutputFolderError, match="the scene file"):
            run_ensemble(en.load_ensemble(p, store=store, out=bad), client=client, progress=False)


def test_a_member_reads_only_packings_inside_the_store(tmp_path):
    root = tmp_path / "store"
    (root / "packings").mkdir(parents=True)
    inside = am.save(am.paper_assembly("A"), root / "packings" / "A.npz")
    outside = am.save(am.paper_assembly("A"), tmp_path / "A.npz")
    a = sc.store_assembly(inside, root)
    assert a.builder == "file" and a.path == inside.resolve() and a.n_grains == am.paper_assembly("A").n_grains
    for p in (outside, root / ".." / "A.npz"):
        with pytest.raises(InputError, match="leaves the scene's folder"):
            sc.store_assembly(p, root)


def test_the_embedded_cluster_says_nothing_when_another_cluster_holds_the_dashboard_port():
    # `grainmech reproduce --json` and `run --json` keep stderr clean although another cluster (another
    # user's, or this suite's shared one) holds distributed's default HTTP port 8787
    import socket
    import warnings

    from grainmech.runtime.ensembles.cluster import open_client

    holder = socket.socket()
    try:
        holder.bind(("", 8787))
        holder.listen()
    except OSError:
        pass      # taken already: the situation under test
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with open_client(n_workers=1) as c:
                assert c.submit(sum, [1, 2]).result(timeout=60) == 3
        assert not [w for w in caught if "already in use" in str(w.message)]
    finally:
        holder.close()
