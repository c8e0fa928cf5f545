"""The results store's methods (runtime/ensembles/store.py) on temporary folders, called directly (no Dask).

What is cached, verified, recomputed and garbage-collected is decided by these methods: each test builds
the folder it needs file by file (the layout of docs/ensembles.md, "The results store") and compares with
the paths, texts, verdicts and refusal words written out here, never with the store's own output.  Every
key is a sha256 of a canonical JSON text typed into the test under a code version the test names.
Written for the surviving mutants of ``tools/mutation.py store``.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import subprocess
import sys

import pytest

import grainmech
from grainmech.runtime import assembly as am
from grainmech.runtime.ensembles import store as st
from grainmech.runtime.ensembles.store import Store, StoreError, StoreFolderError

VERSION = "grainmech 0.0-test"
MARKER_TEXT = '{"grainmech": "store"}'
K1 = "1a" + "0" * 62
K2 = "2b" + "1" * 62
K3 = "1a" + "f" * 62          # shares its two-character folder with K1


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@pytest.fixture(autouse=True)
def fixed_version(monkeypatch):
    monkeypatch.setattr(st, "code_version", lambda: VERSION)


def _store(tmp_path, name="st") -> Store:
    root = tmp_path / name
    root.mkdir()
    (root / ".grainmech-store").write_text(MARKER_TEXT)
    return Store(root)


def _key(inputs_text: str) -> str:
    return _sha('{"inputs":' + inputs_text + ',"version":"grainmech 0.0-test"}')


def _dead_pid() -> int:
    """The pid of a child that has ended and been reaped (no process has it, barring reuse)."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


@pytest.fixture
def live_pid():
    """The pid of a running child (a member under way on this machine); it is asked with signal 0 only, so it
    must still be running when the test ends."""
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        yield child.pid
        assert child.poll() is None, "the member's process was signalled"
    finally:
        child.kill()
        child.wait()


def _touch(path, text="x"):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# ----------------------------------------------------------------------------- opening a folder as a store

def test_an_absent_folder_is_a_store_that_is_not_made_until_created(tmp_path):
    s = Store(tmp_path / "a" / "b")
    assert s.root == tmp_path.resolve() / "a" / "b" and not s.root.exists()
    assert s.create() is s
    marker = (s.root / ".grainmech-store").read_text()
    assert marker == ('{\n "grainmech": "store",\n "version": "' + grainmech.__version__ + '",\n "layout": [\n'
                      '  "packings",\n  "results",\n  "failed",\n  "running",\n  "refs",\n  "scratch"\n ]\n}\n')
    assert os.listdir(s.root) == [".grainmech-store"]


def test_the_root_is_expanded_and_resolved(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    (tmp_path / "x").mkdir()
    s = Store("~/x/../st")
    assert s.root == tmp_path.resolve() / "st"


def test_create_keeps_an_existing_marker_as_it_is(tmp_path):
    s = _store(tmp_path)
    assert s.create() is s
    assert (s.root / ".grainmech-store").read_text() == MARKER_TEXT


def test_an_empty_folder_is_accepted_and_marked_by_the_first_write(tmp_path):
    (tmp_path / "st").mkdir()
    s = Store(tmp_path / "st")
    assert not s.is_marked()
    s.put_refs("scene", "scene.toml", [K2, K1, K2])
    assert s.is_marked()
    assert json.loads((s.root / ".grainmech-store").read_text())["layout"] == list(st.KINDS)


def test_the_marker_is_written_once_by_the_writes_of_one_store(tmp_path, monkeypatch):
    calls = []
    original = Store.create
    monkeypatch.setattr(Store, "create", lambda self: (calls.append(1), original(self))[1])
    s = Store(tmp_path / "st")
    s.put_failed(K1, {}, "e1")
    s.put_failed(K2, {}, "e2")
    s.mark_running(K1, "m")
    assert calls == [1]


def test_a_file_and_an_unmarked_folder_are_refused_naming_them(tmp_path):
    f = _touch(tmp_path / "notes.txt")
    with pytest.raises(StoreFolderError) as exc:
        Store(f)
    assert str(exc.value) == (f"store {f}: exists and is not a folder; a store is a folder "
                              "(give a new or empty folder, or an existing store)")
    d = tmp_path / "d"
    _touch(d / "thesis.tex")
    with pytest.raises(StoreFolderError) as exc:
        Store(d)
    assert str(exc.value) == (f"store {d}: not empty and not a grainmech store (no .grainmech-store marker); a "
                              "store's gc deletes files, so only a folder the store created is used as one: give a "
                              "new or empty folder, or an existing store")
    assert (d / "thesis.tex").read_text() == "x"
    (d / ".grainmech-store").write_text(MARKER_TEXT)
    assert Store(d).root == d.resolve()                               # marked: accepted with its other files


@pytest.mark.parametrize("text", ['{"grainmech": "other"}', '["grainmech", "store"]', '{"grainmech": ', "",
                                  '{"version": "store"}'])
def test_a_marker_that_does_not_say_store_does_not_mark(tmp_path, text):
    (tmp_path / "st").mkdir()
    (tmp_path / "st" / ".grainmech-store").write_text(text)
    s = Store.__new__(Store)
    s.root = (tmp_path / "st").resolve()
    assert s.is_marked() is False
    with pytest.raises(StoreFolderError, match="not empty and not a grainmech store"):
        Store(tmp_path / "st")


def test_a_marker_that_is_a_link_or_a_folder_does_not_mark(tmp_path):
    good = _touch(tmp_path / "elsewhere.json", MARKER_TEXT)
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / ".grainmech-store").symlink_to(good)
    (tmp_path / "b" / ".grainmech-store").mkdir(parents=True)
    for name in ("a", "b"):
        s = Store.__new__(Store)
        s.root = (tmp_path / name).resolve()
        assert s.is_marked() is False
    assert _store(tmp_path, "c").is_marked() is True


def test_require_marked_names_the_missing_folder_and_the_missing_marker(tmp_path):
    s = Store(tmp_path / "none")
    with pytest.raises(StoreFolderError) as exc:
        s.require_marked()
    assert str(exc.value) == f"store {s.root}: no such store folder"
    s.root.mkdir()
    with pytest.raises(StoreFolderError) as exc:
        s.require_marked()
    assert str(exc.value) == (f"store {s.root}: not a grainmech store (no .grainmech-store marker); nothing is read "
                              "or removed there")
    with pytest.raises(StoreFolderError, match="no .grainmech-store marker"):
        s.gc(set())
    s.create()
    assert s.require_marked() is None


# ----------------------------------------------------------------------------- what the store owns

def test_own_accepts_regular_files_and_folders_under_the_root_only(tmp_path):
    s = _store(tmp_path)
    f = _touch(s.root / "results" / "1a" / "f.json")
    assert s._own(f) is True and s._own(f, "dir") is False
    assert s._own(f.parent, "dir") is True and s._own(f.parent) is False
    assert s._own(s.root / "results" / "1a" / "absent.json") is False
    assert s._own(_touch(tmp_path / "outside.json")) is False                     # not under the root
    # lexically under the root, resolving out of it through '..'
    assert s._own(s.root / "results" / ".." / ".." / "outside.json") is False
    # a file in place of a folder on the way
    assert s._own(s.root / "results" / "1a" / "f.json" / "g.json") is False


def test_own_refuses_links_to_files_and_through_linked_folders(tmp_path):
    s = _store(tmp_path)
    inside = _touch(s.root / "results" / "1a" / "f.json")
    (s.root / "results" / "1a" / "link.json").symlink_to(inside)
    assert s._own(s.root / "results" / "1a" / "link.json") is False
    (s.root / "results" / "2b").symlink_to(s.root / "results" / "1a", target_is_directory=True)
    assert s._own(s.root / "results" / "2b" / "f.json") is False                  # the folder on the way is a link
    assert s._own(s.root / "results" / "2b", "dir") is False


# ----------------------------------------------------------------------------- paths

def test_the_paths_of_a_key_are_those_of_the_layout(tmp_path):
    s = _store(tmp_path)
    r = s.root
    assert s.packing_npz(K1) == r / "packings" / "1a" / f"{K1}.npz"
    assert s.packing_meta(K1) == r / "packings" / "1a" / f"{K1}.json"
    assert s.result_path(K2) == r / "results" / "2b" / f"{K2}.json"
    assert s.failed_path(K2) == r / "failed" / f"{K2}.json"
    assert s.running_path(K2) == r / "running" / f"{K2}.json"
    assert s.refs_path("my scene") == r / "refs" / "my scene.json"
    assert s.scratch(K2) == r / "scratch" / f"2b11111111111111.{socket.gethostname()}.{os.getpid()}"


# ----------------------------------------------------------------------------- writing

def test_a_failed_entry_is_written_as_sorted_indented_json(tmp_path):
    s = _store(tmp_path)
    p = s.put_failed(K1, {"b": 1, "a": [0.5]}, "it broke", traceback="tb")
    assert p == s.failed_path(K1)
    assert p.read_text() == ('{\n "error": "it broke",\n "inputs": {\n  "a": [\n   0.5\n  ],\n  "b": 1\n },\n'
                             f' "key": "{K1}",\n "kind": "failed",\n "traceback": "tb",\n'
                             ' "version": "grainmech 0.0-test"\n}\n')
    assert s.get_failed(K1)["error"] == "it broke"


def test_a_write_refuses_nan(tmp_path):
    s = _store(tmp_path)
    with pytest.raises(ValueError):
        s.put_failed(K1, {"x": float("nan")}, "e")
    assert not s.failed_path(K1).exists()


def test_a_result_records_its_payload_and_the_sha256_of_its_canonical_text(tmp_path):
    s = _store(tmp_path)
    key = _key('{"m":1}')
    p = s.put_result(key, {"m": 1}, {"z": [1.5, 2], "a": {"y": "s", "b": None}}, seconds=2.5, worker="w")
    assert p == s.result_path(key)
    doc = json.loads(p.read_text())
    assert doc == {"key": key, "kind": "result", "inputs": {"m": 1}, "version": VERSION,
                   "payload_sha256": _sha('{"a":{"b":null,"y":"s"},"z":[1.5,2]}'),
                   "payload": {"z": [1.5, 2], "a": {"y": "s", "b": None}}, "seconds": 2.5, "worker": "w"}
    assert s.get_result(key) == doc and s.status(key) == ("done", "")


def test_a_result_removes_the_failed_entry_of_its_key_unless_that_is_a_link(tmp_path):
    s = _store(tmp_path)
    key = _key('{"m":2}')
    s.put_failed(key, {"m": 2}, "first try failed")
    assert s.status(key) == ("failed", "first try failed")
    s.put_result(key, {"m": 2}, {"x": 1})
    assert not s.failed_path(key).exists() and s.status(key) == ("done", "")
    other = _key('{"m":3}')
    target = _touch(tmp_path / "not_the_store.json", '{"error": "kept"}')
    s.failed_path(other).symlink_to(target)
    s.put_result(other, {"m": 3}, {"x": 1})
    assert s.failed_path(other).is_symlink() and target.read_text() == '{"error": "kept"}'


def test_a_packing_is_saved_with_its_meta(tmp_path):
    s = Store(tmp_path / "st")
    key = _key('{"builder":"paper","name":"A"}')
    a = am.paper_assembly("A")
    npz = s.put_packing(key, {"builder": "paper", "name": "A"}, a)
    assert npz == s.root / "packings" / key[:2] / f"{key}.npz" and s.is_marked()
    assert json.loads(s.packing_meta(key).read_text()) == {
        "key": key, "kind": "packing", "inputs": {"builder": "paper", "name": "A"}, "version": VERSION,
        "sha256": hashlib.sha256(npz.read_bytes()).hexdigest(), "n_grains": a.n_grains}
    assert s.check_packing(key) == npz and s.packing_status(key) == ("cached", "")
    # a packing rebuilt in place (a corrupt entry recomputed) and another in the same folder
    npz.write_bytes(b"truncated")
    assert s.put_packing(key, {"builder": "paper", "name": "A"}, a) == npz and s.check_packing(key) == npz
    other = key[:2] + "0" * 62
    assert s.put_packing(other, {}, a).parent == npz.parent


def test_running_markers_and_refs(tmp_path):
    s = _store(tmp_path)
    s.mark_running(K1, "seed 3")
    doc = json.loads(s.running_path(K1).read_text())
    assert set(doc) == {"key", "label", "host", "pid", "started"}
    assert (doc["key"], doc["label"], doc["host"], doc["pid"]) == (K1, "seed 3", socket.gethostname(), os.getpid())
    assert isinstance(doc["started"], float) and doc["started"] > 1.7e9          # seconds since 1970, after 2023
    assert s.status(K1) == ("interrupted", "started, never finished (a worker or the run stopped)")
    s.clear_running(K1)
    assert not s.running_path(K1).exists() and s.status(K1) == ("todo", "")
    s.clear_running(K1)                                                          # nothing there: no error
    target = _touch(tmp_path / "elsewhere.json")
    s.running_path(K2).symlink_to(target)
    s.clear_running(K2)
    assert s.running_path(K2).is_symlink() and target.exists()
    assert s.put_refs("sc", tmp_path / "sc.toml", [K2, K1, K2]) == s.root / "refs" / "sc.json"
    assert json.loads((s.root / "refs" / "sc.json").read_text()) == {"scene": str(tmp_path / "sc.toml"),
                                                                       "keys": [K1, K2]}


# ----------------------------------------------------------------------------- reading: each read checks its hash

def _packing(tmp_path):
    s = _store(tmp_path)
    key = _key('{"builder":"paper","name":"A"}')
    s.put_packing(key, {"builder": "paper", "name": "A"}, am.paper_assembly("A"))
    return s, key


def test_check_packing_names_each_way_an_entry_fails(tmp_path):
    s, key = _packing(tmp_path)
    npz, meta = s.packing_npz(key), s.packing_meta(key)
    k12 = key[:12]
    good_meta, good_npz = meta.read_text(), npz.read_bytes()
    want_sha = hashlib.sha256(good_npz).hexdigest()

    npz.write_bytes(good_npz[:-1])
    got = hashlib.sha256(good_npz[:-1]).hexdigest()
    with pytest.raises(StoreError) as exc:
        s.check_packing(key)
    assert str(exc.value) == (f"packing {k12}: sha256 of {key}.npz is {got[:12]}, its meta says {want_sha[:12]} "
                              "(tampered or truncated)")
    assert s.packing_status(key) == ("corrupt", str(exc.value))

    npz.unlink()
    with pytest.raises(StoreError) as exc:
        s.check_packing(key)
    assert str(exc.value) == f"packing {k12}: {key}.npz is missing"

    npz.write_bytes(good_npz)
    doc = json.loads(good_meta)
    doc["sha256"] = None
    meta.write_text(json.dumps(doc))
    with pytest.raises(StoreError) as exc:
        s.check_packing(key)
    assert str(exc.value) == f"packing {k12}: {meta} records no sha256 of its npz"

    meta.write_text("[1]")
    with pytest.raises(StoreError) as exc:
        s.check_packing(key)
    assert str(exc.value) == f"packing {k12}: {meta} holds a JSON list, not an entry (a JSON object)"

    meta.unlink()
    with pytest.raises(StoreError) as exc:
        s.check_packing(key)
    assert str(exc.value) == f"packing {k12}: no entry (npz without meta: an interrupted write)"
    assert s.packing_status(key) == ("corrupt", str(exc.value))
    npz.unlink()
    with pytest.raises(StoreError) as exc:
        s.check_packing(key)
    assert str(exc.value) == f"packing {k12}: no entry"
    assert s.packing_status(key) == ("todo", "")
    meta.write_text(good_meta)                                                     # a meta without its npz
    assert s.packing_status(key) == ("corrupt", f"packing {k12}: {key}.npz is missing")


def test_get_result_names_each_way_an_entry_fails(tmp_path):
    s = _store(tmp_path)
    key = _key('{"m":1}')
    k12 = key[:12]
    p = s.put_result(key, {"m": 1}, {"x": 1.5})
    good = json.loads(p.read_text())

    with pytest.raises(StoreError) as exc:
        s.get_result(K1)
    assert str(exc.value) == f"result {K1[:12]}: no entry"
    assert s.status(K1) == ("todo", "")

    doc = dict(good, payload={"x": 1.25})
    p.write_text(json.dumps(doc))
    got = _sha('{"x":1.25}')
    with pytest.raises(StoreError) as exc:
        s.get_result(key)
    recorded = _sha('{"x":1.5}')
    assert str(exc.value) == f"result {k12}: payload sha256 {got[:12]} != recorded {recorded[:12]} (tampered)"
    assert s.status(key) == ("corrupt", str(exc.value))

    for broken in (dict(good, payload=[1.5]), dict(good, payload_sha256=None),
                   {k: v for k, v in good.items() if k != "payload"}):
        p.write_text(json.dumps(broken))
        with pytest.raises(StoreError) as exc:
            s.get_result(key)
        assert str(exc.value) == f"result {k12}: {p} lacks its payload or payload_sha256; truncated?"

    p.write_text('{"key": ')
    with pytest.raises(StoreError) as exc:
        s.get_result(key)
    assert str(exc.value) == (f"result {k12}: unreadable {p} (JSONDecodeError: Expecting value: line 1 column 9 "
                              "(char 8)); truncated or edited?")

    p.write_text(json.dumps(good).replace("1.5", "NaN"))
    with pytest.raises(StoreError) as exc:
        s.get_result(key)
    assert str(exc.value) == (f"result {k12}: unreadable {p} (ValueError: NaN is not a number a store entry may "
                              "hold); truncated or edited?")
    p.write_text(json.dumps(good).replace("1.5", "-Infinity"))
    with pytest.raises(StoreError, match="-Infinity is not a number a store entry may hold"):
        s.get_result(key)
    p.write_text('"a string"')
    with pytest.raises(StoreError) as exc:
        s.get_result(key)
    assert str(exc.value) == f"result {k12}: {p} holds a JSON str, not an entry (a JSON object)"
    p.write_text(json.dumps(good))
    assert s.get_result(key) == good


@pytest.mark.parametrize("text", ["", "[1, 2]", '{"error": NaN}', '{"error": '])
def test_a_failed_entry_that_is_not_a_json_object_without_nan_is_none(tmp_path, text):
    s = _store(tmp_path)
    _touch(s.failed_path(K1), text)
    assert s.get_failed(K1) is None and s.status(K1) == ("todo", "")


def test_status_puts_a_result_before_a_failure_and_a_failure_before_a_running_marker(tmp_path):
    s = _store(tmp_path)
    key = _key('{"m":1}')
    s.mark_running(key, "m")
    _touch(s.failed_path(key), '{"kind": "failed"}')                 # a failure without its error
    assert s.status(key) == ("failed", "")
    _touch(s.failed_path(key), '{"error": 12}')
    assert s.status(key) == ("failed", "12")
    p = s.put_result(key, {"m": 1}, {"x": 1})
    _touch(s.failed_path(key), '{"error": "old"}')
    assert s.status(key) == ("done", "")
    p.write_text("{}")
    assert s.status(key) == ("corrupt", f"result {key[:12]}: {p} lacks its payload or payload_sha256; truncated?")


# ----------------------------------------------------------------------------- inventory, verify, remove, gc

def test_entries_lists_the_store_own_names_only_in_order(tmp_path):
    s = _store(tmp_path)
    r = s.root
    for key in (K3, K1):
        _touch(r / "packings" / "1a" / f"{key}.npz")
        _touch(r / "packings" / "1a" / f"{key}.json")
    _touch(r / "results" / "2b" / f"{K2}.json")
    _touch(r / "results" / "1a" / f"{K1}.json")
    _touch(r / "failed" / f"{K2}.json")
    # not the store's: wrong folder, wrong stem, wrong suffix, a folder named like an entry, a link
    _touch(r / "results" / "2b" / f"{K1}.json")                      # K1 belongs under 1a/
    _touch(r / "results" / "1A" / ("1A" + "0" * 62 + ".json"))
    _touch(r / "results" / "1a" / ("1a" + "0" * 61 + ".json"))      # 63 hex digits
    _touch(r / "results" / "1a" / f"{K3}.txt")
    _touch(r / "results" / "1abc" / f"{K3}.json")
    (r / "results" / "1a" / f"{K3}.json").mkdir()
    (r / "failed" / f"{K3}.json").symlink_to(_touch(tmp_path / "x.json"))
    _touch(r / "failed" / "notakey.json")
    _touch(r / "failed" / "1a" / f"{K1}.json")                       # failed entries are flat
    _touch(r / "running" / f"{K1}.json")
    got = [(kind, key, [p.relative_to(r).as_posix() for p in paths]) for kind, key, paths in s.entries()]
    assert got == [
        ("packings", K1, [f"packings/1a/{K1}.json", f"packings/1a/{K1}.npz"]),
        ("packings", K3, [f"packings/1a/{K3}.json", f"packings/1a/{K3}.npz"]),
        ("results", K1, [f"results/1a/{K1}.json"]),
        ("results", K2, [f"results/2b/{K2}.json"]),
        ("failed", K2, [f"failed/{K2}.json"]),
    ]


def test_entries_skips_kind_folders_that_are_links_or_files(tmp_path):
    s = _store(tmp_path)
    real = tmp_path / "real"
    _touch(real / "1a" / f"{K1}.json")
    _touch(real / f"{K1}.json")
    (s.root / "results").symlink_to(real, target_is_directory=True)
    (s.root / "failed").symlink_to(real, target_is_directory=True)
    _touch(s.root / "packings")                                       # a file where a folder should be
    (real / "2b").mkdir()
    (s.root / "x").mkdir()
    assert list(s.entries()) == []
    assert s.verify() == [] and s.gc(set()) == []
    assert (real / "1a" / f"{K1}.json").exists() and (real / f"{K1}.json").exists()


def test_entries_skips_a_two_digit_folder_that_is_a_link_or_a_file(tmp_path):
    s = _store(tmp_path)
    _touch(tmp_path / "real" / f"{K1}.json")
    (s.root / "results").mkdir()
    (s.root / "results" / "1a").symlink_to(tmp_path / "real", target_is_directory=True)
    _touch(s.root / "packings" / "2b")
    assert list(s.entries()) == []


def test_verify_reports_each_bad_entry_with_its_reason(tmp_path):
    s, pk = _packing(tmp_path)
    rk = _key('{"m":1}')
    s.put_result(rk, {"m": 1}, {"x": 1})
    s.put_failed(K2, {}, "e")                                         # failed entries are not checked
    assert s.verify() == []
    s.packing_npz(pk).unlink()
    s.result_path(rk).write_text("[]")
    assert s.verify() == [("packings", pk, f"packing {pk[:12]}: {pk}.npz is missing"),
                          ("results", rk, f"result {rk[:12]}: {s.result_path(rk)} holds a JSON list, not an entry "
                                          "(a JSON object)")]


def test_remove_deletes_the_regular_files_of_one_entry(tmp_path):
    s = _store(tmp_path)
    files = {kind: [_touch(p) for p in paths] for kind, paths in
             (("packings", [s.packing_npz(K1), s.packing_meta(K1)]), ("results", [s.result_path(K1)]),
              ("failed", [s.failed_path(K1)]))}
    assert s.remove("results", K1) == files["results"] and not s.result_path(K1).exists()
    assert s.packing_npz(K1).exists() and s.failed_path(K1).exists()
    assert s.remove("packings", K1) == files["packings"]
    assert s.remove("failed", K1) == files["failed"] and s.remove("failed", K1) == []
    s.failed_path(K2).symlink_to(_touch(tmp_path / "keep.json"))
    assert s.remove("failed", K2) == [] and (tmp_path / "keep.json").exists() and s.failed_path(K2).is_symlink()
    for bad in ("../x", K1.upper(), K1[:63], K1 + "0", " " + K1):
        with pytest.raises(StoreError) as exc:
            s.remove("results", bad)
        assert str(exc.value) == f"{bad!r} is not a store key"


def test_stray_files_are_temporaries_dead_scratch_folders_and_unreferred_markers(tmp_path, live_pid):
    s = _store(tmp_path)
    r = s.root
    host, dead = socket.gethostname(), _dead_pid()
    tmps = [_touch(r / f".{K1}.json.ab_9Z.tmp"), _touch(r / "failed" / f".{K1}.json.x1.tmp"),
            _touch(r / "running" / f".{K1}.json.x2.tmp"), _touch(r / "refs" / ".sc.json.x3.tmp"),
            _touch(r / "packings" / f".{K1}.npz.x4.tmp"), _touch(r / "packings" / "1a" / f".{K1}.npz.x5.tmp"),
            _touch(r / "results" / f".{K1}.json.x6.tmp"), _touch(r / "results" / "2b" / f".{K2}.json.x7.tmp")]
    # not temporaries of the store: another suffix, no leading dot, a folder, outside the store's folders, a link
    _touch(r / f".{K1}.txt.ab.tmp")
    _touch(r / f"{K1}.json.ab.tmp")
    (r / f".{K1}.json.cd.tmp").mkdir()
    _touch(r / "results" / "zz" / f".{K1}.json.x8.tmp")
    _touch(r / "scratch" / f".{K1}.json.x9.tmp")
    (r / "failed" / f".{K2}.json.y.tmp").symlink_to(_touch(tmp_path / "keep.tmp"))
    stem = K1[:16]
    mine = r / "scratch" / f"{stem}.{host}.{live_pid}"
    gone = r / "scratch" / f"{stem}.{host}.{dead}"
    away = r / "scratch" / f"{stem}.another-host.{live_pid}"
    swap = r / "scratch" / f"{stem}.{host}.{dead}.new-12-0123abcd"
    swap_mine = r / "scratch" / f"{stem}.{host}.{live_pid}.old-7-89abcdef"
    for d in (mine, gone, away, swap, swap_mine):
        d.mkdir(parents=True)
    (r / "scratch" / f"{K1[:15]}.{host}.{dead}").mkdir()             # 15 hex digits: not a scratch name
    (r / "scratch" / f"{stem}.{host}.{dead}.new-12-0123abc").mkdir()  # a 7-digit tag
    _touch(r / "scratch" / f"{stem}.{host}.{dead}.x")                 # a file
    (r / "scratch" / f"{stem}.{host}.1x").symlink_to(gone, target_is_directory=True)
    _touch(r / "running" / f"{K1}.json")
    _touch(r / "running" / f"{K2}.json")
    _touch(r / "running" / "notakey.json")
    want = sorted(tmps[:1]) + [tmps[1], tmps[2], tmps[3], tmps[4], tmps[5], tmps[6], tmps[7]]
    scratch = sorted([gone, away, swap])
    assert s.stray_files() == want + scratch
    assert s.stray_files(keep={K1}) == want + scratch + [r / "running" / f"{K2}.json"]
    assert s.stray_files(keep=set()) == want + scratch + [r / "running" / f"{K1}.json", r / "running" / f"{K2}.json"]


def test_no_stray_files_in_an_absent_store(tmp_path):
    assert Store(tmp_path / "none").stray_files(set()) == []


def test_gc_removes_unreferred_entries_and_stray_files_and_keeps_the_rest(tmp_path):
    s = _store(tmp_path)
    r = s.root
    keep_files = [_touch(s.packing_npz(K1)), _touch(s.packing_meta(K1)), _touch(s.result_path(K1)),
                  _touch(s.running_path(K1)), _touch(r / "refs" / "sc.json")]
    old = [_touch(s.packing_npz(K3)), _touch(s.packing_meta(K3)), _touch(s.result_path(K2)), _touch(s.failed_path(K2))]
    tmp = _touch(r / "results" / f".{K2}.json.q.tmp")
    dead = r / "scratch" / f"{K2[:16]}.{socket.gethostname()}.{_dead_pid()}"
    _touch(dead / "out" / "results.json")
    marker = _touch(s.running_path(K2))
    plan = s.gc({K1}, dry_run=True)
    want = [s.packing_meta(K3), s.packing_npz(K3), s.result_path(K2), s.failed_path(K2), tmp, dead, marker]
    assert plan == want
    assert all(p.exists() for p in want + keep_files)
    # a removal lists what remove() deleted, in its order (the npz, then its meta)
    assert s.gc({K1}) == [s.packing_npz(K3), s.packing_meta(K3)] + want[2:]
    assert not any(os.path.lexists(p) for p in want)
    assert all(p.exists() for p in keep_files) and s.is_marked()
    assert s.gc({K1}) == []


def test_gc_removes_the_folder_of_a_dead_member_without_following_links_in_it(tmp_path):
    s = _store(tmp_path)
    outside = _touch(tmp_path / "precious" / "data.txt")
    dead = s.root / "scratch" / f"{K2[:16]}.{socket.gethostname()}.{_dead_pid()}"
    dead.mkdir(parents=True)
    (dead / "link").symlink_to(outside.parent, target_is_directory=True)
    assert s.gc(set()) == [dead]
    assert not dead.exists() and outside.read_text() == "x"


# ----------------------------------------------------------------------------- is a member's process alive

def test_pid_alive_by_hand(live_pid, monkeypatch):
    assert st.pid_alive(live_pid) is True      # (the fixture checks that nothing was sent to it)
    assert st.pid_alive(os.getpid()) is True
    assert st.pid_alive(1) is True             # init: alive (signalled as root, PermissionError otherwise)
    assert st.pid_alive(_dead_pid()) is False
    assert st.pid_alive(0) is False           # os.kill(0, 0) signals the own process group: not a member's pid
    assert st.pid_alive(2 ** 64) is False     # OverflowError: no such pid

    def refused(pid, sig):
        raise PermissionError(1, "Operation not permitted")

    def bad(pid, sig):
        raise ValueError("bad pid")

    # os.kill restored before the fixture ends its child
    with monkeypatch.context() as m:
        m.setattr(st.os, "kill", refused)
        assert st.pid_alive(4321) is True      # a process of another user exists
        m.setattr(st.os, "kill", bad)
        assert st.pid_alive(4321) is False
