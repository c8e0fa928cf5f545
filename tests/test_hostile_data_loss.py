"""No command deletes what it did not write (runtime/scenes/outdir.py, runtime/ensembles/store.py).

Each probe plants files a user owns (a scene, a ``thesis.tex`` beside it, an assembly file, a
folder of someone else's) and points a command at them the way a mistyped path, a hostile scene
or a planted file would.  The expected values are the planted files themselves: they are written
by the test and must be there afterwards, byte for byte; the command must exit non-zero with a
message that names the path.  Positive controls show that the same commands still replace what
they wrote.  The spellings and folder contents are generated with hypothesis (derandomised).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from helpers import CLOSED_FORM_SCENE
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grainmech.runtime import assembly as am
from grainmech.runtime.cli import main
from grainmech.runtime.ensembles.store import Store, StoreFolderError, key_of
from grainmech.runtime.scenes import outdir

THESIS = "\\documentclass{article}\\begin{document}four years of work\\end{document}\n"
#: a pid above the kernel's pid_max (32768 by default, 4194304 at most): no process has it
DEAD_PID = 4194305 + 999999

SETTINGS = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _snapshot(folder: Path) -> dict:
    """Every file under ``folder`` (links not followed) with its bytes: what must survive."""
    out = {}
    for dirpath, dirs, files in os.walk(folder):
        for f in files:
            p = Path(dirpath) / f
            out[str(p.relative_to(folder))] = p.read_bytes() if not p.is_symlink() else b"link:" + os.fsencode(
                os.readlink(p))
    return out


def _scene_folder(root: Path, name: str = "cf", output: str | None = None, extra: str = "") -> Path:
    """A scene folder as a user has it: the scene file and a thesis beside it."""
    root.mkdir(parents=True, exist_ok=True)
    text = f'name = "{name}"\n' + CLOSED_FORM_SCENE + extra
    if output is not None:
        text += f"\n[output]\ndir = {json.dumps(output)}\n"
    (root / f"{name}.toml").write_text(text)
    (root / "thesis.tex").write_text(THESIS)
    return root / f"{name}.toml"


def _refused(capsys, argv, path) -> str:
    """Run ``argv``; it must exit non-zero naming ``path``; returns the message."""
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc != 0, err
    assert str(Path(path).resolve()) in err or str(path) in err, err
    return err


# --------------------------------------------------------------- the scene's folder as the output

#: spellings of the scene's own folder, from the issue and generated
SCENE_FOLDER = [".", "", "sub/..", "./", "./sub/../.", "sub/../sub/.."]


def _spelling():
    seg = st.sampled_from([".", "sub/..", "a/b/../..", "./."])
    return st.builds(lambda parts, slash: "/".join(parts) + ("/" if slash else ""),
                     st.lists(seg, min_size=1, max_size=4), st.booleans())


@pytest.mark.parametrize("spelling", SCENE_FOLDER)
def test_output_dir_spelling_the_scene_folder_is_refused_and_the_folder_survives(tmp_path, capsys, spelling):
    scene = _scene_folder(tmp_path / "work", output=spelling)
    (tmp_path / "work" / "sub").mkdir()
    before = _snapshot(tmp_path / "work")
    err = _refused(capsys, ["run", str(scene)], tmp_path / "work")
    assert "[output] dir" in err and "holds the scene file" in err
    assert _snapshot(tmp_path / "work") == before


@SETTINGS
@given(spelling=_spelling())
def test_any_spelling_of_the_scene_folder_is_refused(capsys, spelling):
    with tempfile.TemporaryDirectory() as d:
        work = Path(d) / "work"
        scene = _scene_folder(work, output=spelling)
        for sub in ("sub", "a/b"):
            (work / sub).mkdir(parents=True, exist_ok=True)
        before = _snapshot(work)
        _refused(capsys, ["run", str(scene)], work)
        assert _snapshot(work) == before


@SETTINGS
@given(ups=st.integers(1, 3), through=st.sampled_from(["", "sub/", "./"]))
def test_an_ancestor_of_the_scene_folder_is_refused_even_with_allow_outside(capsys, ups, through):
    with tempfile.TemporaryDirectory() as d:
        work = Path(d) / "a" / "b" / "c" / "work"
        scene = _scene_folder(work, output=through + "../" * ups + ("../" if through == "sub/" else ""))
        (work / "sub").mkdir()
        before = _snapshot(Path(d))
        _refused(capsys, ["run", "--allow-outside", str(scene)], work.parents[ups - 1])
        assert _snapshot(Path(d)) == before


@pytest.mark.parametrize("which", ["folder", "parent", "symlink"])
def test_out_naming_the_scene_folder_or_one_above_it_is_refused(tmp_path, capsys, which):
    scene = _scene_folder(tmp_path / "work")
    target = {"folder": tmp_path / "work", "parent": tmp_path, "symlink": tmp_path / "link"}[which]
    if which == "symlink":
        (tmp_path / "link").symlink_to(tmp_path / "work")      # compared with links resolved
    before = _snapshot(tmp_path)
    _refused(capsys, ["run", "--out", str(target), str(scene)], tmp_path / "work" if which != "parent" else tmp_path)
    assert _snapshot(tmp_path) == before


@pytest.mark.parametrize("how", ["--out", "[output] dir"])
def test_an_output_folder_holding_the_assembly_file_is_refused(tmp_path, capsys, how):
    work = tmp_path / "work"
    (work / "data").mkdir(parents=True)
    am.save(am.paper_assembly("A"), work / "data" / "cell.npz")
    text = ('name = "fromfile"\n[assembly]\nbuilder = "file"\npath = "data/cell.npz"\n'
            "[contacts]\nk_n = 10.0\nk_s = 5.0\n")
    if how == "[output] dir":
        text += '[output]\ndir = "data"\n'
    (work / "fromfile.toml").write_text(text)
    before = _snapshot(work)
    argv = ["run", "--out", str(work / "data"), str(work / "fromfile.toml")] if how == "--out" else \
        ["run", str(work / "fromfile.toml")]
    err = _refused(capsys, argv, work / "data")
    assert "the assembly file" in err
    assert _snapshot(work) == before


def test_an_output_folder_holding_the_cache_is_refused(tmp_path, capsys):
    scene = _scene_folder(tmp_path / "work", extra='\n[output]\ncache_dir = "out/cache"\n')
    (tmp_path / "work" / "out" / "cache").mkdir(parents=True)
    (tmp_path / "work" / "out" / "cache" / "densities").mkdir()
    before = _snapshot(tmp_path / "work")
    err = _refused(capsys, ["run", "--out", str(tmp_path / "work" / "out"), str(scene)], tmp_path / "work" / "out")
    assert "the cache folder" in err
    assert _snapshot(tmp_path / "work") == before


@SETTINGS
@given(name=st.text(st.characters(whitelist_categories=("Ll", "Lu", "Nd"), whitelist_characters="._-"),
                    min_size=1, max_size=12).filter(lambda s: s not in (".", "..", outdir.MARKER, "results.md")),
       marked_other=st.booleans())
def test_a_folder_with_a_file_grainmech_did_not_write_is_never_replaced(capsys, name, marked_other):
    with tempfile.TemporaryDirectory() as d:
        scene = _scene_folder(Path(d) / "work")
        target = Path(d) / "target"
        target.mkdir()
        (target / name).write_text("someone else's")
        if marked_other:                   # a marked output folder where a user has put a file since
            outdir.write_marker(target, "scene", files=["results.md"])
        before = _snapshot(Path(d))
        err = _refused(capsys, ["run", "--out", str(target), str(scene)], target)
        assert "choose another output folder" in err
        assert _snapshot(Path(d)) == before


def test_an_output_grainmech_wrote_is_still_replaced(tmp_path, capsys):
    # positive control: the rule refuses foreign folders, not the tool's own outputs
    scene = _scene_folder(tmp_path / "work")
    assert main(["run", "--quiet", str(scene)]) == 0
    out = tmp_path / "work" / "out" / "cf"
    first = (out / "results.json").read_text()
    scene.write_text(scene.read_text().replace("k_n = 10.0", "k_n = 12.0"))
    assert main(["run", "--quiet", str(scene)]) == 0
    assert (out / "results.json").read_text() != first
    assert json.loads((out / outdir.MARKER).read_text())["name"] == "cf"
    assert (tmp_path / "work" / "thesis.tex").read_text() == THESIS
    assert sorted(p.name for p in (tmp_path / "work" / "out").iterdir()) == ["cf"]


# ------------------------------------------------------------------------------- swap journals

@pytest.mark.parametrize("journal", [
    {"new": "sibling", "old": "sibling"},                              # the probe
    {"new": "../sibling", "old": "cf.old-1-0000abcd"},
    {"new": "cf.new-1-0000abcd", "old": "cf.old-2-0000abcd"},          # two runs' names
    {"new": "cf.new-1-0000abcd/../../sibling", "old": "cf.old-1-0000abcd"},
    ["sibling"],
    "not json",
])
def test_a_planted_journal_is_not_followed(tmp_path, capsys, journal):
    scene = _scene_folder(tmp_path / "work")
    out = tmp_path / "work" / "out"
    (out / "sibling").mkdir(parents=True)
    (out / "sibling" / "data.csv").write_text("1,2,3\n")
    (out / "cf.swap").write_text(journal if isinstance(journal, str) else json.dumps(journal))
    before = _snapshot(tmp_path / "work")
    err = _refused(capsys, ["run", str(scene)], out / "cf.swap")
    assert "not a swap journal grainmech wrote" in err
    assert _snapshot(tmp_path / "work") == before


def test_a_journal_that_is_a_link_is_not_followed(tmp_path, capsys):
    scene = _scene_folder(tmp_path / "work")
    out = tmp_path / "work" / "out"
    out.mkdir(parents=True)
    (tmp_path / "elsewhere.json").write_text(json.dumps({"new": "cf.new-1-0000abcd", "old": "cf.old-1-0000abcd"}))
    (out / "cf.swap").symlink_to(tmp_path / "elsewhere.json")
    before = _snapshot(tmp_path)
    _refused(capsys, ["run", str(scene)], out / "cf.swap")
    assert _snapshot(tmp_path) == before


# ------------------------------------------------------------------------------------ leftovers

@pytest.mark.parametrize("other", ["x.old-999999-k", f"x.old-{DEAD_PID}-abcdef01", f"x.new-{DEAD_PID}-0badf00d"])
def test_leftover_cleanup_of_x_never_touches_the_outputs_of_a_scene_named_like_a_leftover(tmp_path, capsys, other):
    work = tmp_path / "work"
    # the other scene's outputs, made by grainmech itself (marked with their own name)
    other_scene = _scene_folder(work, name=other)
    assert main(["run", "--quiet", str(other_scene)]) == 0
    # and a folder of the exact pattern that a user made (no marker)
    (work / "out" / f"x.old-{DEAD_PID}-12345678").mkdir()
    (work / "out" / f"x.old-{DEAD_PID}-12345678" / "notes.txt").write_text("mine")
    before = _snapshot(work / "out")
    scene = _scene_folder(work, name="x")
    assert main(["run", "--quiet", str(scene)]) == 0, capsys.readouterr().err
    after = _snapshot(work / "out")
    assert {k: v for k, v in after.items() if not k.startswith("x/")} == before


def test_a_real_leftover_of_the_same_scene_is_removed(tmp_path):
    # positive control: a dead run's temporary folder of this output, marked for it, goes
    final = tmp_path / "out" / "x"
    left = final.with_name(f"x.new-{DEAD_PID}-0123abcd")
    left.mkdir(parents=True)
    outdir.write_marker(left, "scene", name="x")
    (left / "results.json").write_text("{}")
    outdir.recover(final)
    assert not left.exists()


# ------------------------------------------------------------------------ other output commands

@pytest.mark.parametrize("argv", [
    ["reproduce", "--quick", "--quiet", "--out", "{d}"],
    ["bench", "closed-forms", "--quick", "--quiet", "--out", "{d}"],
    ["derive", "--xi", "1/(2*pi)", "--name", "iso", "--out", "{d}"],
    ["dispersion", "--assembly", "A", "--out", "{d}"],
])
def test_every_output_command_refuses_a_folder_it_did_not_write(tmp_path, capsys, argv):
    d = tmp_path / "thesis"
    d.mkdir()
    (d / "thesis.tex").write_text(THESIS)
    before = _snapshot(tmp_path)
    _refused(capsys, [a.replace("{d}", str(d)) for a in argv], d)
    assert _snapshot(tmp_path) == before


# ---------------------------------------------------------------------------------- store gc

def _store_with_entry(root: Path) -> tuple[Store, str]:
    """A store holding one result entry, whose key does not start like :data:`KEY`."""
    s = Store(root).create()
    inputs = next(i for i in ({"kind": "member", "n": n} for n in range(10)) if not key_of(i).startswith(KEY[:2]))
    key = key_of(inputs)
    s.put_result(key, inputs, {"x": 1.0})
    return s, key


def _outside(tmp_path: Path, key_like: str) -> Path:
    """A folder outside the store with files named like store entries."""
    o = tmp_path / "outside"
    (o / key_like[:2]).mkdir(parents=True, exist_ok=True)
    for f in (o / f"{key_like}.json", o / key_like[:2] / f"{key_like}.json", o / f"{key_like}.npz",
              o / "thesis.tex", o / f".{key_like}.json.abc123.tmp"):
        f.write_text("not the store's")
    return o


KEY = "ab" + "0" * 62


@pytest.mark.parametrize("link", ["scratch", "running", "failed", "results", "packings", "results/ab",
                                  "packings/ab", "results/..", "packings/..", "file"])
def test_gc_never_follows_a_link_out_of_the_store(tmp_path, capsys, link):
    s, key = _store_with_entry(tmp_path / "st")
    o = _outside(tmp_path, KEY)
    target = {"results/..": tmp_path, "packings/..": tmp_path}.get(link, o)
    if link in ("results/..", "packings/.."):
        (s.root / link.split("/")[0] / "ab").parent.mkdir(parents=True, exist_ok=True)
        (s.root / link.split("/")[0] / "ab").symlink_to(target)         # <kind>/ab -> the store's parent
        (tmp_path / f"{KEY}.json").write_text("beside the store")
        (tmp_path / f"{KEY}.npz").write_text("beside the store")
    elif link == "file":
        (s.root / "results" / "ab").mkdir(parents=True)
        (s.root / "results" / "ab" / f"{KEY}.json").symlink_to(o / f"{KEY}.json")
    else:
        p = s.root / link
        if p.exists():
            shutil.rmtree(p)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.symlink_to(o)
    before = {k: v for k, v in _snapshot(tmp_path).items() if not k.startswith("st/")}
    assert main(["store", "gc", str(s.root)]) == 0, capsys.readouterr().err
    after = {k: v for k, v in _snapshot(tmp_path).items() if not k.startswith("st/")}
    assert after == before                                   # nothing outside the store went
    if link != "results":                                    # (there the test replaced the store's results)
        assert not s.result_path(key).exists()              # the store's own unreferenced entry did go


def test_gc_removes_the_stores_own_strays(tmp_path):
    # positive control: a temporary file of an interrupted write and a dead member's scratch folder go
    s, key = _store_with_entry(tmp_path / "st")
    tmp = s.result_path(key).with_name(f".{key}.json.x1y2z3.tmp")
    tmp.write_text("{")
    scratch = s.root / "scratch" / f"{key[:16]}.host.{DEAD_PID}"
    scratch.mkdir(parents=True)
    (scratch / "results.json").write_text("{}")
    gone = s.gc(keep={key})
    assert set(gone) == {tmp, scratch} and s.result_path(key).is_file()


@pytest.mark.parametrize("action", ["gc", "ls", "verify"])
def test_store_commands_refuse_a_folder_that_is_not_a_store(tmp_path, capsys, action):
    d = tmp_path / "notastore"
    (d / "scratch").mkdir(parents=True)
    (d / "scratch" / "thesis.tex").write_text(THESIS)
    (d / "results" / "ab").mkdir(parents=True)
    (d / "results" / "ab" / f"{KEY}.json").write_text("{}")
    (d / "running").mkdir()
    (d / "running" / f"{KEY}.json").write_text("{}")
    before = _snapshot(tmp_path)
    err = _refused(capsys, ["store", action, str(d)], d)
    assert "not a grainmech store" in err
    assert _snapshot(tmp_path) == before


def test_an_empty_folder_without_the_marker_is_not_collected_either(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    _refused(capsys, ["store", "gc", str(tmp_path / "empty")], tmp_path / "empty")
    with pytest.raises(StoreFolderError, match="not a grainmech store"):
        Store(tmp_path / "empty").gc(keep=set())


def test_an_ensemble_store_in_a_users_folder_is_refused(tmp_path, capsys):
    # [ensemble] store = "." would make the scene's folder a store that gc collects
    work = tmp_path / "work"
    work.mkdir()
    (work / "thesis.tex").write_text(THESIS)
    (work / "ens.toml").write_text('[assembly]\nbuilder = "paper"\nname = "A"\n[contacts]\nk_n = 10.0\n'
                                   'k_s = 5.0\n[ensemble]\nstore = "."\n[ensemble.sweep]\n"contacts.k_s" = [4.0, 5.0]\n')
    before = _snapshot(work)
    err = _refused(capsys, ["run", "--plan", str(work / "ens.toml")], work)
    assert "not a grainmech store" in err
    assert _snapshot(work) == before


def test_a_leftover_name_with_a_pid_past_any_pid_max_is_handled(tmp_path):
    # a name of the exact pattern whose pid does not fit the system's pid type: no process, no crash
    final = tmp_path / "out" / "x"
    left = final.with_name("x.old-" + "9" * 30 + "-0123abcd")
    left.mkdir(parents=True)
    (left / "notes.txt").write_text("mine")                # not marked: it stays
    outdir.recover(final)
    assert (left / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("content", [[], [f".{outdir.MARKER}.k3j9x2.tmp"]])
def test_a_dead_runs_folder_killed_before_its_marker_is_removed(tmp_path, content):
    # a run killed between mkdir and its marker's rename leaves an empty folder, or one holding only the
    # marker's temporary file: the next run removes it (test_interrupt's random kill reaches this state)
    final = tmp_path / "out" / "x"
    left = final.with_name(f"x.new-{DEAD_PID}-0123abcd")
    left.mkdir(parents=True)
    for name in content:
        (left / name).write_text('{"grainmech": "out')
    outdir.recover(final)
    assert not left.exists()


@pytest.mark.parametrize("content", [["notes.txt"], [f".{outdir.MARKER}.k3j9x2.tmp", "notes.txt"], ["sub/"],
                                     [f".{outdir.MARKER}"]])
def test_an_unmarked_folder_with_anything_else_in_it_stays(tmp_path, content):
    # the same name with a user's file, a folder, or a marker that does not name x (a broken one): kept whole
    final = tmp_path / "out" / "x"
    left = final.with_name(f"x.new-{DEAD_PID}-0123abcd")
    left.mkdir(parents=True)
    for name in content:
        if name.endswith("/"):
            (left / name).mkdir()
        else:
            (left / name).write_text("mine")
    before = sorted(q.name for q in left.iterdir())
    outdir.recover(final)
    assert sorted(q.name for q in left.iterdir()) == before


def test_a_link_named_like_the_markers_temporary_file_keeps_the_folder(tmp_path):
    final = tmp_path / "out" / "x"
    left = final.with_name(f"x.new-{DEAD_PID}-0123abcd")
    left.mkdir(parents=True)
    target = tmp_path / "thesis.tex"
    target.write_text("mine")
    (left / f".{outdir.MARKER}.k3j9x2.tmp").symlink_to(target)
    outdir.recover(final)
    assert left.exists() and target.read_text() == "mine"
