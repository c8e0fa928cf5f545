"""The results store (runtime/ensembles/store.py, runtime/cli/store.py): hashes, verify, gc, and an
ensemble run that is killed, rerun (only the unfinished members run), tampered and healed."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from grainmech.runtime import assembly as am
from grainmech.runtime.cli import main
from grainmech.runtime.ensembles import ensemble as en
from grainmech.runtime.ensembles.run import run_ensemble
from grainmech.runtime.ensembles.store import Store, StoreError, canonical, key_of, sha256_text

ROOT = Path(__file__).resolve().parents[1]


def _entries(tmp_path):
    # each entry records the inputs its key was made from (verify recomputes the key from them)
    s = Store(tmp_path / "st")
    p_inputs = {"kind": "packing", "builder": "paper", "name": "A"}
    pk = key_of(p_inputs)
    s.put_packing(pk, p_inputs, am.paper_assembly("A"))
    r_inputs = {"kind": "member", "packing": pk}
    rk = key_of(r_inputs)
    s.put_result(rk, r_inputs, {"identified": {"C_M": {"matrix": [[1.5, 0.25], [0.25, 2.0]]}}}, seconds=0.1)
    return s, pk, rk


def test_key_is_the_sha256_of_the_canonical_inputs_and_version():
    a = key_of({"x": 1, "y": [1.0, "s"]})
    assert a == key_of({"y": [1.0, "s"], "x": 1})          # key order does not matter
    assert a != key_of({"x": 2, "y": [1.0, "s"]})
    assert len(a) == 64 and int(a, 16) >= 0
    assert canonical({"b": 1, "a": [0.5]}) == '{"a":[0.5],"b":1}'


def test_entries_round_trip_and_verify_clean(tmp_path):
    s, pk, rk = _entries(tmp_path)
    assert s.get_result(rk)["payload"]["identified"]["C_M"]["matrix"][0] == [1.5, 0.25]
    np.testing.assert_array_equal(am.load(s.check_packing(pk)).centres, am.paper_assembly("A").centres)
    assert s.verify() == [] and s.status(rk) == ("done", "") and s.packing_status(pk)[0] == "cached"
    doc = json.loads(s.result_path(rk).read_text())
    assert doc["payload_sha256"] == sha256_text(canonical(doc["payload"]))


def test_verify_detects_a_tampered_result_a_truncated_result_and_a_truncated_packing(tmp_path):
    s, pk, rk = _entries(tmp_path)
    p = s.result_path(rk)
    p.write_text(p.read_text().replace("1.5", "1.6"))
    bad = s.verify()
    assert [(k, key) for k, key, _ in bad] == [("results", rk)] and "tampered" in bad[0][2]
    assert s.status(rk)[0] == "corrupt"
    p.write_text(p.read_text()[:40])
    with pytest.raises(StoreError, match="truncated"):
        s.get_result(rk)
    npz = s.packing_npz(pk)
    npz.write_bytes(npz.read_bytes()[:100])
    kinds = {k for k, _, _ in s.verify()}
    assert kinds == {"results", "packings"} and s.packing_status(pk)[0] == "corrupt"


def test_an_npz_without_its_meta_is_an_interrupted_write(tmp_path):
    s, pk, _ = _entries(tmp_path)
    s.packing_meta(pk).unlink()
    assert s.packing_status(pk)[0] == "corrupt"
    with pytest.raises(StoreError, match="interrupted write"):
        s.check_packing(pk)


def test_gc_removes_what_is_not_referred_to_and_stray_files(tmp_path):
    s, pk, rk = _entries(tmp_path)
    other = key_of({"kind": "member", "packing": None, "other": 1})
    s.put_result(other, {}, {"x": 1})
    (s.root / "results" / rk[:2] / f".{rk}.json.abc.tmp").write_text("half")
    s.mark_running(other, "a member of a scene that changed")
    s.mark_running(rk, "a member still referred to")
    gone = s.gc({pk, rk}, dry_run=True)
    assert s.result_path(other) in gone and s.result_path(other).is_file()
    gone = s.gc({pk, rk})
    assert not s.result_path(other).exists() and s.result_path(rk).is_file() and s.packing_npz(pk).is_file()
    assert not list(s.root.rglob("*.tmp"))
    assert not s.running_path(other).exists() and s.running_path(rk).is_file()


def test_store_cli_verify_exits_1_on_a_bad_entry(tmp_path, capsys):
    s, pk, rk = _entries(tmp_path)
    assert main(["store", "verify", str(s.root)]) == 0
    assert "2 entries checked, 0 bad" in capsys.readouterr().out
    s.result_path(rk).write_text("{")
    assert main(["store", "verify", str(s.root)]) == 1
    assert f"BAD results   {rk[:16]}" in capsys.readouterr().out
    assert main(["store", "ls", str(s.root)]) == 0
    out = capsys.readouterr().out
    assert pk[:16] in out and "builder = paper" in out


# ----------------------------------------------------------------------------- a real run, interrupted

SCENE = """
name = "interrupted"
[assembly]
builder = "tridisperse"
n_grains = 32
seed = 5
[contacts]
k_n = 17.5
k_s = 8.75
[tensors]
wanted = ["C_M"]
[ensemble]
seeds = 2
store = "st"
"""


def _kill_after_first_result(scene: Path, store: Path) -> None:
    """``grainmech run`` with one worker, killed (SIGKILL, whole process group) once a member finished
    and the next one started."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "grainmech", "run", str(scene), "--workers", "1", "--quiet"],
                            cwd=ROOT, env=env, process_group=0, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        t_end = time.time() + 120
        while time.time() < t_end and proc.poll() is None:
            done = list((store / "results").glob("*/*.json")) if (store / "results").is_dir() else []
            under_way = list((store / "running").glob("*.json")) if (store / "running").is_dir() else []
            if done and under_way:   # one member finished, the next one started
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(30)


def test_interrupted_run_reruns_only_unfinished_members_and_tampered_entries_are_recomputed(tmp_path, client):
    scene = tmp_path / "interrupted.toml"
    scene.write_text(SCENE, encoding="utf-8")
    ens = en.load_ensemble(scene)
    store = Store(ens.store)
    _kill_after_first_result(scene, store.root)
    before = en.member_status(ens, store)
    status = [r["status"] for r in before]
    finished = {m.key for m, s in zip(ens.members, status) if s == "done"}
    assert status == ["done", "interrupted"], status   # the member under way left its running marker
    plan = en.format_plan(ens, before)
    assert "1 done (skipped), 1 to run (1 interrupted" in plan
    mtimes = {k: store.result_path(k).stat().st_mtime_ns for k in finished}

    doc = run_ensemble(ens, client=client, progress=False, write=False)
    ran = {m["key"] for m in doc["members"] if m["ran"]}
    assert ran == {m.key for m in ens.members} - finished
    assert {k: store.result_path(k).stat().st_mtime_ns for k in finished} == mtimes
    assert doc["counts"]["done"] == 2 and store.verify() == []
    payloads = {m.key: store.get_result(m.key)["payload"] for m in ens.members}

    # tamper with a result and truncate the packing of the same member: verify sees both, a rerun heals
    # them by recomputing that member only
    k0, k1 = ens.members[0].key, ens.members[1].key
    p = store.result_path(k0)
    doc0 = json.loads(p.read_text())
    doc0["payload"]["identified"]["C_M"]["matrix"][0][0] *= 1.01
    p.write_text(json.dumps(doc0))
    npz = store.packing_npz(ens.members[0].packing_key)
    npz.write_bytes(npz.read_bytes()[:200])
    assert {(k, key) for k, key, _ in store.verify()} == {("results", k0), ("packings", ens.members[0].packing_key)}
    assert [r["status"] for r in en.member_status(ens, store)] == ["corrupt", "done"]
    m1 = store.result_path(k1).stat().st_mtime_ns
    doc = run_ensemble(ens, client=client, progress=False, write=False)
    assert {m["key"] for m in doc["members"] if m["ran"]} == {k0}
    assert store.result_path(k1).stat().st_mtime_ns == m1
    assert store.verify() == []
    assert {m.key: store.get_result(m.key)["payload"] for m in ens.members} == payloads
