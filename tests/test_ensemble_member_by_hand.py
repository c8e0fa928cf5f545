"""One ensemble member run in this process, without Dask (runtime/ensembles/member.py): the record it returns, the
store entries it writes, its packing built once and reused, its failures and their words, and its spectral payload.

By hand: the paper's assembly A is the hexagonal packing of unit disks, whose C^M (eq. 35, Table 2) is
``sqrt(3)/4 [[3 k_n + k_s, k_n - k_s, 0], [k_n - k_s, 3 k_n + k_s, 0], [0, 0, k_n + k_s]]`` (GPa for k in kN/mm,
a disk 1 mm thick).  Its plane wave ``k = (2 pi, 0)`` /mm (the shortest reciprocal vector of its 1 x sqrt(3) cell
along x1) sees, with central springs only, the dynamical matrix ``K_n sum_nn (1 - cos k.l) n n^T / m``: the
bonds along x1 have ``k.l = 2 pi`` and add nothing, the four others ``k.l = pi``, so ``D = K_n diag(2, 6) / m``,
``m = rho pi / 4`` (``rho`` in kN s^2/mm^4).  Its mode spacing is ``2 pi / (A omega_p sum_q (k / omega_q)^2)``
with ``A = sqrt(3)`` mm^2 (docs/dispersion.md).
"""

import json
import math
import os
import socket
import time

import numpy as np
import pytest

from grainmech.runtime import assembly as am
from grainmech.runtime.assembly import from_spec
from grainmech.runtime.ensembles import ensemble as en
from grainmech.runtime.ensembles import member as mb
from grainmech.runtime.ensembles.store import Store
from grainmech.runtime.scenes import scene as sc
from grainmech.runtime.mechanics.dispersion import bloch_system
from grainmech.runtime.mechanics.spectral import lattice_wavevectors, lattice_wavevectors_3d, spectral_functions
from grainmech.runtime.scenes.schema import ContactsConfig

KN = 17.5
PAPER = f"""
name = "ens"
[assembly]
builder = "paper"
name = "A"
[contacts]
k_n = {KN}
k_s = 8.75
[tensors]
wanted = ["C_M"]
[ensemble.sweep]
"contacts.k_s" = [2.0, 3.0]
"""
CLOSED = ('name = "cf"\n[density]\nkind = "fourier"\ncoefficients = { a2 = 0.1 }\n[fabric]\nl = 1.0\nN_p = 3.0\n'
          '[contacts]\nk_n = 1.0\nk_s = 0.5\n[ensemble.sweep]\n"contacts.k_s" = [0.5]\n')
RECORD_KEYS = {"key", "status", "seconds", "worker", "packing_built", "error"}
# the identified C^M of a two-grain cell solves a well-conditioned 3x3 system: its entries are the closed form to
# a few ulps of the largest, 3 k_n + k_s ~ 55 GPa (1e-12 relative is far above that and far below any mutant)
RTOL = 1e-12


def _worker():
    # at call time: a test process may be forked from the one that imported this module
    return f"{socket.gethostname()}:{os.getpid()}"


def _ensemble(tmp_path, text, name="ens.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return en.load_ensemble(p)


def _hexagonal_C_M(k_n, k_s):
    return math.sqrt(3.0) / 4.0 * np.array([[3 * k_n + k_s, k_n - k_s, 0.0], [k_n - k_s, 3 * k_n + k_s, 0.0],
                                            [0.0, 0.0, k_n + k_s]])


def _scratch_left(store):
    return sorted((store.root / "scratch").iterdir()) if (store.root / "scratch").is_dir() else []


def test_members_run_here_store_their_numbers_and_build_their_packing_once(tmp_path):
    ens = _ensemble(tmp_path, PAPER)
    store = Store(ens.store)
    tasks = [mb.task_of(m, ens.store) for m in ens.members]
    assert tasks[0]["packing_key"] == tasks[1]["packing_key"] and tasks[0]["key"] != tasks[1]["key"]
    for i, (m, task, k_s) in enumerate(zip(ens.members, tasks, (2.0, 3.0))):
        t0 = time.perf_counter()
        rec = mb.run_member(task)
        assert 0 < rec["seconds"] <= time.perf_counter() - t0     # the member's own time, within the call's
        assert set(rec) == RECORD_KEYS
        assert (rec["key"], rec["status"], rec["worker"], rec["error"]) == (m.key, "done", _worker(), None)
        assert rec["packing_built"] is (i == 0)                # the second member reads the first one's packing
        assert isinstance(rec["seconds"], float) and rec["seconds"] > 0
        doc = store.get_result(m.key)
        assert (doc["key"], doc["kind"], doc["label"], doc["worker"]) == (m.key, "result", m.label, _worker())
        assert doc["inputs"] == m.inputs and doc["inputs"]["contacts"]["k_s"] == k_s
        assert doc["packing_built"] is (i == 0) and doc["seconds"] == rec["seconds"]
        pay = doc["payload"]
        assert np.allclose(pay["identified"]["C_M"]["matrix"], _hexagonal_C_M(KN, k_s), rtol=RTOL, atol=RTOL * 60)
        assert pay["assembly"]["n_grains"] == 2 and "spectral" not in pay
        assert pay["steps"][:2] == [{"name": "derive density module", "status": "skip"},
                                    {"name": "build assembly", "status": "run"}]
        # the member's output went to its scratch folder, since removed: the scene's own folder is never written
        assert not os.path.exists(task["out"]) and _scratch_left(store) == []
        assert list((store.root / "running").iterdir()) == []
    # the packing is the store's, built from the builder's inputs
    meta = json.loads(store.packing_meta(tasks[0]["packing_key"]).read_text())
    assert meta["inputs"] == tasks[0]["packing_inputs"] and meta["n_grains"] == 2
    assert store.check_packing(tasks[0]["packing_key"]).is_file()


def test_a_closed_form_member_has_no_packing(tmp_path):
    ens = _ensemble(tmp_path, CLOSED, "cf.toml")
    (m,) = ens.members
    task = mb.task_of(m, ens.store)
    assert task["packing_key"] is None
    rec = mb.run_member(task)
    assert (rec["status"], rec["packing_built"], rec["error"]) == ("done", False, None)
    pay = Store(ens.store).get_result(m.key)["payload"]
    assert "assembly" not in pay and set(pay["closed_form"]) == {"C_M", "C_m", "A"}
    assert not (Store(ens.store).root / "packings").exists()


def test_a_shared_packing_task_builds_once_and_says_why_it_failed(tmp_path):
    ens = _ensemble(tmp_path, PAPER)
    task = mb.task_of(ens.members[0], ens.store)
    t0 = time.perf_counter()
    first = mb.build_packing(task)
    assert 0 < first["seconds"] <= time.perf_counter() - t0
    assert set(first) == {"key", "status", "built", "seconds", "error"}
    assert (first["key"], first["status"], first["built"], first["error"]) == (task["packing_key"], "done", True, None)
    assert isinstance(first["seconds"], float) and first["seconds"] > 0
    # again, and from a task without the optional entries (no --out, no --allow-outside): read from the store
    bare = {k: v for k, v in task.items() if k not in ("out", "allow_outside")}
    again = mb.build_packing(bare)
    assert (again["status"], again["built"], again["error"]) == ("done", False, None)
    assert not os.path.exists(task["out"])
    # a scene that fails to parse: the record names the packing and the error's type and words
    bad = dict(task, toml=task["toml"].replace('"name" = "A"', '"name" = "Z"'))
    with pytest.raises(Exception) as exc:
        sc.parse_scene(bad["toml"], tmp_path / "ens.toml", out=None)
    t0 = time.perf_counter()
    got = mb.build_packing(bad)
    assert 0 < got["seconds"] <= time.perf_counter() - t0
    assert (got["key"], got["status"], got["built"]) == (task["packing_key"], "failed", False)
    assert got["error"] == f"packing: {type(exc.value).__name__}: {exc.value}"
    assert isinstance(got["seconds"], float) and got["seconds"] > 0


def test_a_member_whose_packing_task_failed_records_that_error(tmp_path):
    ens = _ensemble(tmp_path, PAPER)
    m = ens.members[0]
    store = Store(ens.store)
    t0 = time.perf_counter()
    rec = mb.run_member(mb.task_of(m, ens.store), {"status": "failed", "error": "packing: ValueError: floppy"})
    assert 0 < rec["seconds"] <= time.perf_counter() - t0
    assert set(rec) == RECORD_KEYS
    assert (rec["key"], rec["status"], rec["worker"], rec["packing_built"]) == (m.key, "failed", _worker(), False)
    assert rec["error"] == "RuntimeError: packing: ValueError: floppy"
    doc = store.get_failed(m.key)
    assert (doc["key"], doc["kind"], doc["error"], doc["label"], doc["worker"]) == (
        m.key, "failed", rec["error"], m.label, _worker())
    assert doc["inputs"] == m.inputs and doc["seconds"] == rec["seconds"] and rec["seconds"] > 0
    assert doc["traceback"].startswith("Traceback") and doc["traceback"].rstrip().endswith(rec["error"])
    assert not store.result_path(m.key).exists() and not store.packing_npz(m.key).exists()
    assert list((store.root / "running").iterdir()) == [] and _scratch_left(store) == []
    # a packing task that succeeded: the member runs, reading the packing that task stored
    task = mb.task_of(m, ens.store)
    assert mb.build_packing(task)["built"] is True
    rec = mb.run_member(task, {"key": task["packing_key"], "status": "done", "built": True, "seconds": 0.1,
                               "error": None})
    assert (rec["status"], rec["packing_built"]) == ("done", False)
    assert store.get_failed(m.key) is None                   # the result replaces the failure


def test_what_the_scene_run_of_a_member_is_given_and_its_failures(tmp_path, monkeypatch):
    ens = _ensemble(tmp_path, PAPER)
    m = ens.members[0]
    store = Store(ens.store)
    task = mb.task_of(m, ens.store)
    seen = {}

    def run_scene(scene):
        # while it runs: the running marker names the member, its output is the scratch folder, JSON only,
        # its assembly the store's packing
        seen["marker"] = json.loads(store.running_path(m.key).read_text())
        seen["out"], seen["formats"] = scene.output.dir, scene.output.formats
        seen["asm"] = scene.assembly
        seen["scratch"] = scene.output.dir.is_dir()
        return {"identified": {"C_M": {"matrix": [[1.0, None], [0.0, 2.0]]}}, "plan": [], "seconds": 1.0}

    monkeypatch.setattr(sc, "run_scene", run_scene)
    rec = mb.run_member(task)
    assert (seen["marker"]["key"], seen["marker"]["label"], seen["marker"]["pid"]) == (m.key, m.label, os.getpid())
    assert seen["out"] == store.scratch(m.key) and seen["scratch"] and seen["formats"] == ("json",)
    assert (seen["asm"].builder, seen["asm"].path) == ("file", store.packing_npz(task["packing_key"]).resolve())
    assert seen["asm"].n_grains == 2
    # a non-finite entry is the member's error, in the check's words
    assert rec["status"] == "failed" and rec["packing_built"] is True
    assert rec["error"] == "NonFiniteResultError: non-finite result: identified C_M[0][1] = None"
    assert store.get_failed(m.key)["error"] == rec["error"] and not store.result_path(m.key).exists()

    # distinct frames in turn (the traceback module folds a frame repeated more than three times in a row)
    def ping(n):
        if n == 0:
            raise ValueError("deep")
        pong(n - 1)

    def pong(n):
        ping(n - 1)

    monkeypatch.setattr(sc, "run_scene", lambda scene: ping(12))
    rec = mb.run_member(task)
    assert (rec["error"], rec["packing_built"]) == ("ValueError: deep", False)
    # the traceback keeps the six outermost frames only (run_member's first; under mutmut its name has a suffix)
    tb = store.get_failed(m.key)["traceback"]
    frames = [ln for ln in tb.splitlines() if ln.startswith('  File "')]
    assert len(frames) == 6 and 'member.py"' in frames[0] and "run_member" in frames[0] and "in <lambda>" in frames[1]
    assert [f.rsplit(" ", 1)[1] for f in frames[2:]] == ["ping", "pong", "ping", "pong"]
    assert list((store.root / "running").iterdir()) == [] and _scratch_left(store) == []


def _disk_spectral(k_n, spec, rho=2650.0):
    asm = am.paper_assembly("A")
    return mb.spectral_payload(asm, spec, ContactsConfig(k_n=k_n, k_s=0.0), rho)


def test_the_spectral_payload_of_disks_is_the_hexagonal_closed_form():
    spec = {"k": [6.0, 1.0], "direction": 0.0, "steps": 20, "polarisations": ["longitudinal", "transverse"]}
    out = _disk_spectral(KN, spec)
    assert set(out) == {"direction_deg", "steps", "units", "wavevectors", "skipped"}
    assert (out["direction_deg"], out["steps"], out["units"]) == (0.0, 20, {"k": "1/mm", "omega": "rad/s"})
    (skip,) = out["skipped"]
    assert skip == {"k_requested": 1.0, "reason": "|k| = 1 1/mm is nearer to k = 0 than to any other vector of the "
                                                  "cell's reciprocal lattice (shortest 3.6276 1/mm)"}
    (row,) = out["wavevectors"]
    assert set(row) == {"k_requested", "wavevector", "k", "polarisations"} and row["k_requested"] == 6.0
    # the cell's reciprocal vector along x1 (1e-12: 2 pi inv(cell)^T to round-off)
    assert np.allclose(row["wavevector"], [2 * np.pi, 0.0], rtol=0, atol=1e-12)
    assert row["k"] == pytest.approx(2 * np.pi, rel=1e-15)
    m = 2650.0 * 1e-15 * np.pi * 0.25
    want = {"longitudinal": math.sqrt(2 * KN / m), "transverse": math.sqrt(6 * KN / m)}
    pols = row["polarisations"]
    assert list(pols) == ["longitudinal", "transverse"]
    inv = sum((row["k"] / want[p]) ** 2 for p in want)
    for p, v in pols.items():
        assert set(v) == {"omega", "omega_error", "gamma", "gamma_error", "eta", "mode_spacing"}
        # one Gauss node (an eigenvector of D): the Ritz value's round-off, as in tests/test_spectral_3d.py
        assert v["omega"] == pytest.approx(want[p], rel=1e-8) and abs(v["gamma"]) <= 1e-6 * v["eta"]
        # the spacing of the recorded peaks: 2 pi / (A omega sum (k / omega_q)^2), to the peaks' 1e-8
        assert v["mode_spacing"] == pytest.approx(2 * np.pi / (math.sqrt(3.0) * want[p] * inv), rel=1e-7)
    # another density: omega scales as rho^-1/2
    heavy = _disk_spectral(KN, spec, rho=4 * 2650.0)["wavevectors"][0]["polarisations"]
    assert heavy["transverse"]["omega"] == pytest.approx(want["transverse"] / 2, rel=1e-8)
    # one polarisation: no mode spacing (it needs the speeds of both)
    one = _disk_spectral(KN, dict(spec, k=[6.0], polarisations=["transverse"]))
    (row,) = one["wavevectors"]
    assert list(row["polarisations"]) == ["transverse"] and "mode_spacing" not in row["polarisations"]["transverse"]
    assert one["skipped"] == []


def test_a_spectral_member_stores_its_payload(tmp_path):
    text = PAPER.replace('"contacts.k_s" = [2.0, 3.0]', '"contacts.k_s" = [0.0]') + (
        '[ensemble.spectral]\nk = [6.0]\nsteps = 20\n')
    ens = _ensemble(tmp_path, text)
    (m,) = ens.members
    assert mb.run_member(mb.task_of(m, ens.store))["status"] == "done"
    spec = Store(ens.store).get_result(m.key)["payload"]["spectral"]
    m_grain = 2650.0 * 1e-15 * np.pi * 0.25
    got = spec["wavevectors"][0]["polarisations"]
    assert got["longitudinal"]["omega"] == pytest.approx(math.sqrt(2 * KN / m_grain), rel=1e-8)
    assert got["transverse"]["omega"] == pytest.approx(math.sqrt(6 * KN / m_grain), rel=1e-8)


def test_mode_spacings_by_hand_in_both_dimensions():
    # 2-D: |det| = 6 of a left-handed cell, k = 1.5, c = 2, 1: sum (k / omega)^2 = 0.25 + 1 = 1.25
    got = mb.mode_spacings([[2.0, 0.0], [0.0, -3.0]], 1.5, [3.0, 1.5])
    assert got == pytest.approx([2 * np.pi / (6 * 3.0 * 1.25), 2 * np.pi / (6 * 1.5 * 1.25)], rel=4e-16)
    # 3-D: |det| = 2 of a left-handed cell, k = 2, c = 2, 1, 1: sum (k / omega)^3 = 0.125 + 2
    got = mb.mode_spacings([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0]], 2.0, [4.0, 2.0, 2.0])
    want = [2 * np.pi**2 / (2 * w**2 * 2.125) for w in (4.0, 2.0, 2.0)]
    # a handful of roundings in each (the sum, its powers, one division): 4 ulps
    assert got == pytest.approx(want, rel=4 * np.finfo(float).eps)
    assert all(type(s) is float or isinstance(s, np.floating) for s in got)



def test_the_command_lines_out_and_allow_outside_reach_the_members_scene(tmp_path):
    (tmp_path / "scenes").mkdir()
    p = tmp_path / "scenes" / "ens.toml"
    p.write_text(PAPER, encoding="utf-8")
    # --out outside the scene's folder: the member's scene takes it as the command line's, not as the file's dir
    ens = en.load_ensemble(p, store=tmp_path / "store", out=tmp_path / "elsewhere")
    task = mb.task_of(ens.members[0], ens.store)
    assert mb.build_packing(task)["status"] == "done" and mb.run_member(task)["status"] == "done"
    assert not (tmp_path / "elsewhere").exists()
    # a cache folder outside the scene's folder, under --allow-outside: the members are allowed it too
    p.write_text(PAPER + '[output]\ncache_dir = "../cache"\n', encoding="utf-8")
    ens = en.load_ensemble(p, store=tmp_path / "store2", allow_outside=True)
    m = ens.members[1]
    task = mb.task_of(m, ens.store, allow_outside=True)
    assert mb.build_packing(task)["status"] == "done" and mb.run_member(task)["status"] == "done"
    # a task without the flag is not (the safe default), in the scene rule's words
    bare = {k: v for k, v in task.items() if k != "allow_outside"}
    got = mb.build_packing(bare)
    assert got["status"] == "failed" and "leaves the scene's folder" in got["error"]
    rec = mb.run_member(bare)
    assert rec["status"] == "failed" and "leaves the scene's folder" in rec["error"]
    assert rec["error"].startswith("InputError: ")


def test_a_scratch_folder_left_by_a_killed_worker_is_reused(tmp_path):
    # a worker killed mid member leaves its scratch folder; a new worker with the same host and pid (pids are
    # reused) runs that member again in the same folder
    ens = _ensemble(tmp_path, PAPER)
    m = ens.members[0]
    store = Store(ens.store).create()
    stale = store.scratch(m.key)
    stale.mkdir(parents=True)                  # killed before its scene wrote anything
    rec = mb.run_member(mb.task_of(m, ens.store))
    assert (rec["status"], rec["error"]) == ("done", None) and not stale.exists()


def _reference(asm, kv, c, rho, pols, steps, three):
    # the spectral functions of kv on a Bloch system built here with every constant of the contacts
    extra = {"G_t": c.G if c.G_t is None else c.G_t} if three else {}
    bs = bloch_system(asm, k_n=c.k_n, k_s=c.k_s, k_ns=c.k_ns, G=c.G, rho=rho, **extra)
    return {f.polarisation: f.omega for f in spectral_functions(None, kv, k_n=c.k_n, k_s=c.k_s, polarisations=pols,
                                                                n_steps=steps, bloch=bs)}


# the payload and the reference run the same operations on the same arrays: equal to round-off (1e-12 relative);
# every constant varied below moves the peaks by more than 1e-5 relative
SAME = 1e-12


def test_the_spectral_payload_passes_every_constant_and_the_steps_of_disks():
    asm = am.paper_assembly("A")
    pols = ["longitudinal", "transverse"]
    # a skipped |k| first: the next one is still computed
    spec = {"k": [1.0, 6.0], "direction": 0.0, "steps": 2, "polarisations": pols}
    c = ContactsConfig(k_n=KN, k_s=8.0, k_ns=1.0, G=1.0)
    out = mb.spectral_payload(asm, spec, c, 2650.0)
    assert [s["k_requested"] for s in out["skipped"]] == [1.0] and len(out["wavevectors"]) == 1
    kv = lattice_wavevectors(asm.cell, 0.0, [6.0])[0]
    got = {p: v["omega"] for p, v in out["wavevectors"][0]["polarisations"].items()}
    want = _reference(asm, kv, c, 2650.0, pols, 2, False)
    assert got == pytest.approx(want, rel=SAME)
    for other in (_reference(asm, kv, ContactsConfig(k_n=KN, k_s=8.0, G=1.0), 2650.0, pols, 2, False),
                  _reference(asm, kv, c, 2650.0, pols, 1000, False)):       # without k_ns, with 1000 steps
        assert max(abs(got[p] / other[p] - 1) for p in pols) > 1e-5
    # disks record |k| as hypot of the wave vector, the numbers they always had: here it differs from
    # the Euclidean norm in the last bit
    row = mb.spectral_payload(asm, dict(spec, k=[25.0], direction=51.25), ContactsConfig(k_n=KN, k_s=0.0),
                              2650.0)["wavevectors"][0]
    wv = row["wavevector"]
    assert row["k"] == math.hypot(*wv) and math.hypot(*wv) != float(np.linalg.norm(wv))


def test_the_spectral_payload_of_spheres_passes_their_twisting_stiffness():
    asm = from_spec("fcc:2:2:2")
    pols = ["longitudinal", "transverse1", "transverse2"]
    spec = {"k": [2.3], "direction": [1.0, 0.0, 0.0], "steps": 3, "polarisations": pols}
    kv = lattice_wavevectors_3d(asm.cell, [1.0, 0.0, 0.0], [2.3])[0]
    for c in (ContactsConfig(k_n=KN, k_s=8.0, G=2.0, G_t=0.5), ContactsConfig(k_n=KN, k_s=8.0, G=2.0)):
        got = {p: v["omega"] for p, v in mb.spectral_payload(asm, spec, c, 2650.0)["wavevectors"][0][
            "polarisations"].items()}
        assert got == pytest.approx(_reference(asm, kv, c, 2650.0, pols, 3, True), rel=SAME)
    # G_t = 0.5 and G_t = G = 2 differ, and so do G = 2 and G = 0
    a = _reference(asm, kv, ContactsConfig(k_n=KN, k_s=8.0, G=2.0, G_t=0.5), 2650.0, pols, 3, True)
    for c in (ContactsConfig(k_n=KN, k_s=8.0, G=2.0), ContactsConfig(k_n=KN, k_s=8.0, G=0.0, G_t=0.5)):
        assert abs(a["transverse1"] / _reference(asm, kv, c, 2650.0, pols, 3, True)["transverse1"] - 1) > 1e-5
