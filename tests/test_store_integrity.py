"""Integrity of the results store (runtime/ensembles/store.py): every entry is checked whole when it is
read, ``grainmech store verify`` reports what fails, and the next ``grainmech run`` recomputes it.

An entry passes only if it is a JSON object without NaN or inf, its key recomputed from its own
recorded inputs and version (the rule of ``key_of``) is the key it is filed under, and its payload
(or npz) has the sha256 it records.  The expected values are independent of the store's code: the
scene's own ``k_n`` (the text the test wrote) for the recorded inputs after a rerun, and C^M_11 of
an isotropic density integrated by hand (:func:`_c11`, eq. 29) for the recomputed payload.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from grainmech.runtime import assembly as am
from grainmech.runtime.cli import main
from grainmech.runtime.ensembles import ensemble as en
from grainmech.runtime.ensembles.run import run_ensemble
from grainmech.runtime.ensembles.store import Store, StoreError, StoreFolderError, key_of

#: a closed-form ensemble (no packing, members of milliseconds): l = 1 mm, N_p = 3 /mm^2, K_n = 10 kN/mm
SCENE = """
name = "integrity"
[fabric]
l = 1.0
N_p = 3.0
[contacts]
k_n = 10.0
k_s = 5.0
[tensors]
wanted = ["C_M"]
[ensemble]
store = "st"
[ensemble.sweep]
"contacts.k_s" = [4.0, 5.0]
"""


def _c11(k_n: float, k_s: float, l: float = 1.0, N_p: float = 3.0) -> float:
    """C^M_11 of an isotropic density in GPa (kN/mm^2): eq. (29) with xi = 1/2pi integrates
    l^2 N_p [K_n cos^4 + K_s cos^2 sin^2] over the circle: l^2 N_p (3 K_n + K_s) / 8."""
    return l * l * N_p * (3.0 * k_n + k_s) / 8.0


def _run(tmp_path, client):
    scene = tmp_path / "integrity.toml"
    if not scene.exists():
        scene.write_text(SCENE)
    ens = en.load_ensemble(scene)
    doc = run_ensemble(ens, client=client, progress=False, write=False)
    return ens, Store(ens.store), doc


def _ran(doc) -> set:
    return {m["key"] for m in doc["members"] if m["ran"]}


def _c11_of(entry: dict) -> float:
    return entry["payload"]["closed_form"]["C_M"]["matrix"][0][0]


def test_edited_k_n_in_the_recorded_inputs_is_reported_and_recomputed(tmp_path, client, capsys):
    ens, store, _ = _run(tmp_path, client)
    k0, k1 = ens.members[0].key, ens.members[1].key
    p = store.result_path(k0)
    doc = json.loads(p.read_text())
    assert doc["inputs"]["contacts"]["k_n"] == 10.0
    doc["inputs"]["contacts"]["k_n"] = 20.0              # the payload and its sha256 untouched
    p.write_text(json.dumps(doc))
    bad = store.verify()
    assert [(k, key) for k, key, _ in bad] == [("results", k0)] and "inputs edited" in bad[0][2]
    assert main(["store", "verify", str(store.root)]) == 1
    assert f"BAD results   {k0[:16]}" in capsys.readouterr().out
    assert [r["status"] for r in en.member_status(ens, store)] == ["corrupt", "done"]
    m1 = store.result_path(k1).stat().st_mtime_ns
    ens, store, doc = _run(tmp_path, client)
    assert _ran(doc) == {k0} and store.verify() == []
    assert store.result_path(k1).stat().st_mtime_ns == m1                 # the intact entry is not rewritten
    entry = store.get_result(k0)
    assert entry["inputs"]["contacts"]["k_n"] == 10.0                     # the scene's k_n again
    assert math.isclose(_c11_of(entry), _c11(10.0, 4.0), rel_tol=1e-12)


@pytest.mark.parametrize("how", ["another entry copied over", "key field forged", "payload edited"])
def test_a_result_whose_content_changed_at_the_same_path_is_reported_and_recomputed(tmp_path, client, how):
    ens, store, _ = _run(tmp_path, client)
    k0, k1 = ens.members[0].key, ens.members[1].key
    p0, p1 = store.result_path(k0), store.result_path(k1)
    if how == "another entry copied over":
        p0.write_text(p1.read_text())
    elif how == "key field forged":                      # self-consistent payload, but the inputs are k1's
        doc = json.loads(p1.read_text())
        doc["key"] = k0
        p0.write_text(json.dumps(doc))
    else:
        doc = json.loads(p0.read_text())
        doc["payload"]["closed_form"]["C_M"]["matrix"][0][0] *= 1.01
        p0.write_text(json.dumps(doc))
    assert [(k, key) for k, key, _ in store.verify()] == [("results", k0)]
    ens, store, doc = _run(tmp_path, client)
    assert _ran(doc) == {k0} and store.verify() == []
    assert math.isclose(_c11_of(store.get_result(k0)), _c11(10.0, 4.0), rel_tol=1e-12)


@pytest.mark.parametrize("text", ["[1, 2, 3]", '"a string"', "null", "3.5", "[]"])
def test_an_entry_that_is_not_a_json_object_is_corrupt_and_recomputed(tmp_path, client, capsys, text):
    ens, store, _ = _run(tmp_path, client)
    k0 = ens.members[0].key
    store.result_path(k0).write_text(text)
    with pytest.raises(StoreError, match="not an entry") as exc:
        store.get_result(k0)
    assert str(store.result_path(k0)) in str(exc.value)
    assert store.status(k0)[0] == "corrupt"
    assert main(["store", "verify", str(store.root)]) == 1
    assert main(["store", "ls", str(store.root)]) == 0                    # listed, no traceback
    capsys.readouterr()
    ens, store, doc = _run(tmp_path, client)
    assert _ran(doc) == {k0} and store.verify() == []


@pytest.mark.parametrize("value", ["NaN", "Infinity", "-Infinity"])
def test_an_entry_holding_nan_or_inf_is_corrupt_and_recomputed(tmp_path, client, value):
    ens, store, _ = _run(tmp_path, client)
    k0 = ens.members[0].key
    p = store.result_path(k0)
    text = p.read_text()
    c11 = json.loads(text)["payload"]["closed_form"]["C_M"]["matrix"][0][0]
    p.write_text(text.replace(repr(c11), value, 1))
    assert value in p.read_text()
    with pytest.raises(StoreError, match="not a number"):
        store.get_result(k0)
    assert [(k, key) for k, key, _ in store.verify()] == [("results", k0)]
    ens, store, doc = _run(tmp_path, client)
    assert _ran(doc) == {k0} and store.verify() == []
    assert math.isclose(_c11_of(store.get_result(k0)), _c11(10.0, 4.0), rel_tol=1e-12)


def test_a_packing_whose_recorded_inputs_were_edited_is_reported(tmp_path):
    s = Store(tmp_path / "st")
    inputs = {"kind": "packing", "builder": "paper", "name": "A"}
    pk = key_of(inputs)
    s.put_packing(pk, inputs, am.paper_assembly("A"))
    assert s.verify() == [] and s.packing_status(pk)[0] == "cached"
    meta = s.packing_meta(pk)
    doc = json.loads(meta.read_text())
    doc["inputs"]["name"] = "B"                           # the npz and its sha256 untouched
    meta.write_text(json.dumps(doc))
    assert [(k, key) for k, key, _ in s.verify()] == [("packings", pk)]
    assert s.packing_status(pk)[0] == "corrupt"
    meta.write_text("[]")
    assert s.packing_status(pk)[0] == "corrupt"


def test_a_store_path_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "store.txt"
    f.write_text("my notes\n")
    with pytest.raises(StoreFolderError, match="not a folder") as exc:
        Store(f)
    assert str(f) in str(exc.value)
    for argv in (["store", "ls", str(f)], ["store", "gc", str(f)], ["store", "verify", str(f)]):
        assert main(argv) == 1
        assert str(f) in capsys.readouterr().err
    (tmp_path / "e.toml").write_text(SCENE)
    assert main(["run", "--plan", "--store", str(f), str(tmp_path / "e.toml")]) == 1
    assert str(f) in capsys.readouterr().err
    assert f.read_text() == "my notes\n"


def test_a_new_store_carries_its_marker_and_is_reopened(tmp_path, client):
    ens, store, _ = _run(tmp_path, client)
    marker = json.loads((store.root / ".grainmech-store").read_text())
    assert marker["grainmech"] == "store"
    ens, store, doc = _run(tmp_path, client)                           # reopened: nothing to recompute
    assert _ran(doc) == set() and doc["counts"]["done"] == 2


def test_a_file_assembly_changed_at_the_same_path_is_a_new_member(tmp_path):
    # the store keys a file assembly by its content (sha256), not by its path: the same path with another
    # content must be computed again, never served the first file's result; the expected keys are compared
    # with each other, and the content hash with hashlib's own
    import hashlib

    from grainmech.runtime.assembly import hexagonal, save
    from grainmech.runtime.ensembles import ensemble as en

    asm_path = tmp_path / "cell.npz"
    save(hexagonal(2, 2), asm_path)
    scene = tmp_path / "ens.toml"
    scene.write_text('name = "f"\n[assembly]\nbuilder = "file"\npath = "cell.npz"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
                     '[tensors]\nwanted = ["C_M"]\n[ensemble]\nstore = "store"\n[ensemble.sweep]\n"contacts.k_s" = [8.75]\n'
                     '[output]\ndir = "out"\n',
                     encoding="utf-8")
    first = en.load_ensemble(scene).members[0]
    assert first.packing_inputs["path"]["sha256"] == hashlib.sha256(asm_path.read_bytes()).hexdigest()
    save(hexagonal(3, 2), asm_path)                      # another assembly under the same name
    second = en.load_ensemble(scene).members[0]
    assert second.packing_key != first.packing_key and second.key != first.key
    save(hexagonal(2, 2), asm_path)                      # the first content again: the first keys again
    again = en.load_ensemble(scene).members[0]
    assert (again.packing_key, again.key) == (first.packing_key, first.key)
