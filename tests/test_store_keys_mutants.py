"""The store's keys (runtime/ensembles/store.py) against values written out by hand.

Every expected key here is ``hashlib.sha256`` of a canonical JSON text typed into the test (sorted
keys, no spaces: the rule of docs/ensembles.md, "Keys"), never the store's own output; the code
version of a checkout is rebuilt from its documented rule (the relative path, a NUL, the bytes, a
NUL, for the top-level ``grainmech/*.py`` and then each numeric source folder in order) on a small
tree made for the test.  Written for the surviving mutants of ``tools/mutation.py store``.
"""

import hashlib
import importlib.metadata
import json

import pytest

import grainmech
from grainmech.runtime.ensembles import store as st
from grainmech.runtime.ensembles.store import Store, StoreError

VERSION = "grainmech 0.0-test"


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@pytest.fixture
def fixed_version(monkeypatch):
    """Entries and keys made under a code version the test names (key_of reads code_version at call time)."""
    monkeypatch.setattr(st, "code_version", lambda: VERSION)
    return VERSION


@pytest.fixture
def fresh_code_version():
    st.code_version.cache_clear()
    yield
    st.code_version.cache_clear()


# ----------------------------------------------------------------------------- canonical and the hashes

def test_canonical_is_sorted_at_every_level_without_spaces():
    doc = {"z": {"b": 2, "a": [1, {"y": 0.5, "x": "s"}]}, "a": True, "m": None}
    assert st.canonical(doc) == '{"a":true,"m":null,"z":{"a":[1,{"x":"s","y":0.5}],"b":2}}'
    assert st.canonical({"k": "é"}) == '{"k":"\\u00e9"}'


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_canonical_refuses_nan_and_inf(bad):
    with pytest.raises(ValueError):
        st.canonical({"x": [1.0, bad]})


def test_sha256_text_of_known_vectors():
    # FIPS 180-2, appendix B.1 ("abc"); the empty string
    assert st.sha256_text("abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    assert st.sha256_text("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    assert st.sha256_text("é") == hashlib.sha256(b"\xc3\xa9").hexdigest()   # UTF-8 bytes


def test_sha256_file_of_known_vectors_and_of_several_chunks(tmp_path):
    p = tmp_path / "abc.bin"
    p.write_bytes(b"abc")
    assert st.sha256_file(p) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    p.write_bytes(b"")
    assert st.sha256_file(p) == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    data = bytes(range(256)) * (3 * 4096 + 17)          # 3 MiB and a bit: more than one read
    p.write_bytes(data)
    assert st.sha256_file(str(p)) == hashlib.sha256(data).hexdigest()


# ----------------------------------------------------------------------------- key_of

def test_key_of_is_the_sha256_of_the_canonical_inputs_and_version_written_out(fixed_version):
    inputs = {"packing": "ab" * 32, "contacts": {"k_s": 8.75, "k_n": 17.5}, "kind": "member"}
    text = ('{"inputs":{"contacts":{"k_n":17.5,"k_s":8.75},"kind":"member","packing":"' + "ab" * 32 + '"},'
            '"version":"grainmech 0.0-test"}')
    assert st.key_of(inputs) == _sha(text)
    assert st.key_of({}) == _sha('{"inputs":{},"version":"grainmech 0.0-test"}')


def test_installed_code_version_is_the_distribution_version(fresh_code_version):
    try:
        installed = importlib.metadata.version("grainmech")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("grainmech is not installed (a bare checkout): the source rule applies")
    assert st.code_version() == f"grainmech {installed}"
    assert st.key_of({"x": 1}) == _sha('{"inputs":{"x":1},"version":"grainmech ' + installed + '"}')


# ----------------------------------------------------------------------------- the code version of a checkout

def _tree(root):
    """A small checkout: top-level grainmech/*.py, numeric sources (nested too), and code that is not keyed."""
    files = {
        "grainmech/__init__.py": b"__version__ = '9.8.7'\n",
        "grainmech/atomic.py": b"# atomic\n",
        "grainmech/sub/not_top_level.py": b"# only grainmech/*.py itself\n",
        "derive/a.py": b"A = 1\n",
        "generated/g.py": b"G = 2\n",
        "runtime/mechanics/m.py": b"M = 3\n",
        "runtime/mechanics/deep/n.py": b"N = 4\n",
        "runtime/ensembles/e.py": b"E = 5\n",
        "runtime/cli/c.py": b"# the command line computes no number\n",
        "runtime/mechanics/notes.txt": b"not python\n",
    }
    for rel, data in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    return files


def _by_hand(files, order):
    h = hashlib.sha256()
    for rel in order:
        h.update(rel.encode() + b"\0" + files[rel] + b"\0")
    return f"grainmech 9.8.7 (source {h.hexdigest()[:16]})"


def _as_checkout(monkeypatch, root):
    def not_installed(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", not_installed)
    monkeypatch.setattr(grainmech, "__file__", str(root / "grainmech" / "__init__.py"))
    monkeypatch.setattr(grainmech, "__version__", "9.8.7")


def test_checkout_code_version_hashes_the_numeric_sources_in_order(tmp_path, monkeypatch, fresh_code_version):
    files = _tree(tmp_path)
    _as_checkout(monkeypatch, tmp_path)
    # grainmech/*.py sorted, then derive, generated, runtime/mechanics (sorted, recursive), runtime/ensembles
    order = ["grainmech/__init__.py", "grainmech/atomic.py", "derive/a.py", "generated/g.py",
             "runtime/mechanics/deep/n.py", "runtime/mechanics/m.py", "runtime/ensembles/e.py"]
    got = st.code_version()
    assert got == _by_hand(files, order)
    assert len(got.split("(source ")[1].rstrip(")")) == 16


def test_checkout_code_version_changes_with_numeric_code_only(tmp_path, monkeypatch, fresh_code_version):
    files = _tree(tmp_path)
    _as_checkout(monkeypatch, tmp_path)
    before = st.code_version()
    st.code_version.cache_clear()
    (tmp_path / "runtime/cli/c.py").write_bytes(b"# edited\n")
    (tmp_path / "grainmech/sub/not_top_level.py").write_bytes(b"# edited\n")
    assert st.code_version() == before
    st.code_version.cache_clear()
    (tmp_path / "derive/a.py").write_bytes(b"A = 10\n")
    files["derive/a.py"] = b"A = 10\n"
    order = ["grainmech/__init__.py", "grainmech/atomic.py", "derive/a.py", "generated/g.py",
             "runtime/mechanics/deep/n.py", "runtime/mechanics/m.py", "runtime/ensembles/e.py"]
    assert st.code_version() == _by_hand(files, order) != before


# ----------------------------------------------------------------------------- the key check of an entry

def _result(tmp_path, inputs):
    s = Store(tmp_path / "st")
    text = '{"inputs":' + inputs + ',"version":"grainmech 0.0-test"}'
    key = _sha(text)
    s.put_result(key, json.loads(inputs), {"x": 1.5})
    return s, key


def test_an_entry_filed_under_the_hand_made_key_reads_clean(tmp_path, fixed_version):
    s, key = _result(tmp_path, '{"a":1,"b":[0.5,"s"]}')
    doc = s.get_result(key)
    assert doc["key"] == key and doc["version"] == VERSION and doc["inputs"] == {"a": 1, "b": [0.5, "s"]}
    assert doc["payload_sha256"] == _sha('{"x":1.5}')
    assert s.verify() == [] and s.status(key) == ("done", "")


def test_an_entry_naming_another_key_is_refused_with_that_key(tmp_path, fixed_version):
    s, key = _result(tmp_path, '{"a":1}')
    p = s.result_path(key)
    doc = json.loads(p.read_text())
    doc["key"] = "0123456789abcdef" * 4
    p.write_text(json.dumps(doc))
    with pytest.raises(StoreError) as exc:
        s.get_result(key)
    assert str(exc.value) == f"result {key[:12]}: {p} names key 0123456789ab"
    doc.pop("key")
    p.write_text(json.dumps(doc))
    with pytest.raises(StoreError) as exc:
        s.get_result(key)
    assert str(exc.value) == f"result {key[:12]}: {p} names key None"


def test_edited_inputs_or_version_give_the_recomputed_key_in_the_refusal(tmp_path, fixed_version):
    s, key = _result(tmp_path, '{"a":1}')
    p = s.result_path(key)
    doc = json.loads(p.read_text())
    doc["inputs"] = {"a": 2}
    p.write_text(json.dumps(doc))
    edited = _sha('{"inputs":{"a":2},"version":"grainmech 0.0-test"}')
    want = (f"result {key[:12]}: the key of its recorded inputs and version is {edited[:12]}, "
            f"not {key[:12]} (inputs edited) in {p}")
    with pytest.raises(StoreError) as exc:
        s.get_result(key)
    assert str(exc.value) == want
    assert s.verify() == [("results", key, want)]
    doc["inputs"] = {"a": 1}
    doc["version"] = "grainmech 0.0-other"
    p.write_text(json.dumps(doc))
    other = _sha('{"inputs":{"a":1},"version":"grainmech 0.0-other"}')
    with pytest.raises(StoreError, match=f"version is {other[:12]}, not {key[:12]} "):
        s.get_result(key)


@pytest.mark.parametrize("field", ["inputs", "version"])
def test_an_entry_without_its_inputs_or_version_has_no_recorded_key(tmp_path, fixed_version, field):
    s, key = _result(tmp_path, '{"a":1}')
    p = s.result_path(key)
    doc = json.loads(p.read_text())
    doc.pop(field)
    p.write_text(json.dumps(doc))
    want = (f"result {key[:12]}: the key of its recorded inputs and version is none (missing), "
            f"not {key[:12]} (inputs edited) in {p}")
    with pytest.raises(StoreError) as exc:
        s.get_result(key)
    assert str(exc.value) == want


def test_a_packing_meta_is_checked_by_the_same_rule(tmp_path, fixed_version):
    from grainmech.runtime import assembly as am

    s = Store(tmp_path / "st")
    key = _sha('{"inputs":{"builder":"paper","name":"A"},"version":"grainmech 0.0-test"}')
    npz = s.put_packing(key, {"builder": "paper", "name": "A"}, am.paper_assembly("A"))
    meta = s.packing_meta(key)
    doc = json.loads(meta.read_text())
    assert doc["sha256"] == hashlib.sha256(npz.read_bytes()).hexdigest()
    assert s.check_packing(key) == npz and s.verify() == []
    doc["inputs"]["name"] = "B"
    meta.write_text(json.dumps(doc))
    edited = _sha('{"inputs":{"builder":"paper","name":"B"},"version":"grainmech 0.0-test"}')
    with pytest.raises(StoreError) as exc:
        s.check_packing(key)
    assert str(exc.value) == (f"packing {key[:12]}: the key of its recorded inputs and version is {edited[:12]}, "
                              f"not {key[:12]} (inputs edited) in {meta}")


# ----------------------------------------------------------------------------- a file builder's packing key

def test_a_file_packing_is_keyed_on_the_sha256_of_the_file_bytes(tmp_path, fixed_version):
    from grainmech.runtime import assembly as am
    from grainmech.runtime.ensembles import ensemble as en
    from grainmech.runtime.scenes import scene as sc

    keys = {}
    for name in ("A", "B"):
        am.save(am.paper_assembly(name), tmp_path / f"{name}.npz")
        text = f'[assembly]\nbuilder = "file"\npath = "{name}.npz"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
        scene = sc.parse_scene(text, tmp_path / f"{name}.toml")
        digest = hashlib.sha256((tmp_path / f"{name}.npz").read_bytes()).hexdigest()
        inputs = en.packing_inputs(scene)
        assert inputs == {"kind": "packing", "builder": "file", "path": {"sha256": digest}}
        keys[name] = st.key_of(inputs)
        assert keys[name] == _sha('{"inputs":{"builder":"file","kind":"packing","path":{"sha256":"' + digest + '"}},'
                                  '"version":"grainmech 0.0-test"}')
    assert keys["A"] != keys["B"]
