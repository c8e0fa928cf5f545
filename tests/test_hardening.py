"""Hostile and broken input to scenes, the density cache, assemblies, invert and the CLI: each is
refused with a clean error of the project's type before any work, or runs to a finite result.

References are hand results (eq. 35: C11 = l^2 N_p (3 k_n + k_s)/8 for the isotropic density)
and the stated rules (positive semi-definite contact stiffness, eq. 33).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import CLOSED_FORM_SCENE

from grainmech.errors import InputError, NonFiniteResultError, RefusedError
from grainmech.runtime.scenes import cache, scene as sc

ROOT = Path(__file__).resolve().parent.parent

CF = CLOSED_FORM_SCENE
EXPR = CF + """
[density]
kind = "expression"
expr = "(1 + 0.25*cos(2*(t - 0.5)))/(2*pi)"
"""


def _write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{name}.toml"
    p.write_text(text, encoding="utf-8")
    return p


def _cli(*args, cwd=ROOT):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "grainmech", *args], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


# ------------------------------------------------------------------------------ the density cache

# (1 + 0.25 cos 2(t - 0.5))/(2 pi), by hand: a2 = 0.25 cos 1, b2 = 0.25 sin 1, every other harmonic 0
EXPR_HARMONICS = {"a2": 0.25 * np.cos(1.0), "b2": 0.25 * np.sin(1.0), "a4": 0.0, "b4": 0.0, "a6": 0.0, "b6": 0.0}


@pytest.fixture(scope="module")
def derived(tmp_path_factory):
    """One expression scene computed once: (scene, path of its entry, the entry's bytes)."""
    tmp = tmp_path_factory.mktemp("cache")
    s = sc.load_scene(_write(tmp, "expr", EXPR + f'[output]\ncache_dir = "c"\n'))
    entry, path, cached = cache.ensure_harmonics(s)
    assert not cached and path is not None
    return s, path, path.read_bytes()


def _variants(good: bytes) -> dict[str, bytes]:
    doc = json.loads(good)
    return {
        "empty": b"",
        "truncated": good[: len(good) // 2],
        "appended statement": good + b"\nopen('PWNED', 'w')\n",
        "edited harmonic": good.replace(repr(doc["harmonics"]["a2"]).encode(), b"0.5", 1),
        "foreign": b"import os\nos.system('echo hi')\n",
        "other key": good.replace(doc["key"].encode(), b"0" * 64),
        "not utf-8": b"\xff\xfe",
    }


def test_the_cache_key_covers_every_derive_source():
    files = cache.derive_sources()
    assert "templates/module.tmpl.py" in files and "density/parser.py" in files and "numerics.py" in files
    assert len(files) == len(set(files))


def test_a_cache_entry_holds_the_harmonics_by_hand(derived):
    s, path, good = derived
    doc = json.loads(good)
    assert doc["method"] == "exact" and doc["A0"] == pytest.approx(1.0, abs=1e-15)
    for k, v in EXPR_HARMONICS.items():
        assert doc["harmonics"][k] == pytest.approx(v, abs=1e-15), k
    # the content's sha256 is the second half of the name, outside the file
    assert path.name == f"{doc['key']}-{hashlib.sha256(good).hexdigest()}.json"


@pytest.mark.parametrize("variant", ["empty", "truncated", "appended statement", "edited harmonic", "foreign",
                                     "other key", "not utf-8"])
def test_a_cache_file_that_fails_verification_is_recomputed_never_used(derived, variant, monkeypatch):
    s, path, good = derived
    path.write_bytes(_variants(good)[variant])        # under the name of the good entry
    entry, p, why = cache.lookup(s)
    assert entry is None and len(why) == 1 and path.name in why[0]
    plan = {st.name: st for st in sc.plan(s)}["derive density module"]
    assert plan.status == "run" and plan.reason.startswith("recompute:") and "not used" in plan.reason
    notices = []
    entry, p2, cached = cache.ensure_harmonics(s, notice=notices.append)
    assert not cached and len(notices) == 1 and "not used" in notices[0] and "\n" not in notices[0]
    for k, v in EXPR_HARMONICS.items():
        assert entry["harmonics"][k] == pytest.approx(v, abs=1e-15), k
    assert p2 == path and path.read_bytes() == good        # the same data under the same name again
    assert cache.lookup(s)[0] is not None


def test_a_tampered_cache_file_is_not_run_and_the_results_are_right(derived, tmp_path):
    s, path, good = derived
    marker = tmp_path / "pwned"
    path.write_bytes(good + f"\nopen({str(marker)!r}, 'w')\n".encode())
    s = replace(s, output=replace(s.output, dir=tmp_path / "out"))
    notes = []
    r = sc.run_scene(s, progress=notes.append)
    assert not marker.exists()
    assert any("not used" in n for n in notes)
    # C^M_11 = l^2 N_p <K_1k n_1 n_k>... by a 4096-point quadrature of eq. (29) (exact: xi has degree 2)
    t = np.linspace(0, 2 * np.pi, 4096, endpoint=False)
    xi = (1 + 0.25 * np.cos(2 * (t - 0.5))) / (2 * np.pi)
    n1, n2 = np.cos(t), np.sin(t)
    C1111 = 3.0 * np.sum((10.0 * n1**4 + 5.0 * n1**2 * n2**2) * xi) * (2 * np.pi / t.size)
    assert np.array(r["closed_form"]["C_M"]["matrix"])[0, 0] == pytest.approx(C1111, rel=1e-12)
    assert path.read_bytes() == good


def test_plan_of_an_expression_scene_names_the_pruned_kernels_the_run_uses(derived):
    s, path, good = derived
    path.write_bytes(good)
    st = {x.name: x for x in sc.plan(s)}
    assert st["derive density module"].status == "skip" and "cached" in st["derive density module"].reason
    assert st["prune k_ns terms"].status == "run"
    assert "C_M_no_kns" in st["prune k_ns terms"].reason and "generated/fourier_2d.py" in st["prune k_ns terms"].reason


def test_cache_dir_that_is_a_file_is_a_clean_error(tmp_path):
    (tmp_path / "c").write_text("x")
    with pytest.raises(InputError, match="cache_dir.*not a folder"):
        sc.load_scene(_write(tmp_path, "s", EXPR + '[output]\ncache_dir = "c"\n'))


# ------------------------------------------------------------------------------ paths

@pytest.mark.parametrize("key, value", [("dir", "../escape"), ("dir", "/elsewhere/out"), ("cache_dir", "../c"),
                                        ("dir", "a/../../b")])
def test_scene_paths_may_not_leave_the_scene_folder(tmp_path, key, value):
    p = _write(tmp_path / "scenes", "s", CF + f'[output]\n{key} = "{value}"\n')
    with pytest.raises(InputError, match=f"\\[output\\] {key}.*leaves the scene's folder"):
        sc.load_scene(p)
    s = sc.load_scene(p, allow_outside=True)
    assert s.output is not None


def test_out_on_the_command_line_replaces_an_outside_output_dir(tmp_path):
    p = _write(tmp_path / "scenes", "s", CF + '[output]\ndir = "../escape"\n')
    s = sc.load_scene(p, out=tmp_path / "chosen")
    assert s.output.dir == (tmp_path / "chosen").resolve()


def test_assembly_path_may_not_leave_the_scene_folder(tmp_path):
    from grainmech.runtime.assembly import paper_assembly, save

    save(paper_assembly("B"), tmp_path / "b.npz")
    text = '[assembly]\nbuilder = "file"\npath = "../b.npz"\n[contacts]\nk_n = 1.0\nk_s = 0.5\n'
    with pytest.raises(InputError, match="leaves the scene's folder"):
        sc.load_scene(_write(tmp_path / "scenes", "s", text))
    assert sc.load_scene(_write(tmp_path / "scenes", "s", text), allow_outside=True).assembly.n_grains == 7


def test_a_shipped_scene_writes_under_the_current_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = sc.load_scene(ROOT / "runtime" / "scenes" / "examples" / "paper_A.toml")
    assert s.output.dir == (tmp_path / "out" / "paper_A").resolve()


# ------------------------------------------------------------------------------ refusals before work

@pytest.mark.parametrize("asm, grains", [('builder = "hexagonal"\nnx = 20000\nny = 20000', 4e8),
                                         ('builder = "paper"\nname = "C"\nrepeat = [3000, 3000]', 9e7),
                                         ('builder = "tridisperse"\nn_grains = 100000000\nseed = 1', 1e8)])
def test_assemblies_too_large_are_refused_by_the_plan_and_the_run(tmp_path, asm, grains, monkeypatch):
    p = _write(tmp_path, "big", f"[assembly]\n{asm}\n[contacts]\nk_n = 1.0\nk_s = 0.5\n")
    s = sc.load_scene(p)
    assert s.refusals and "grains" in s.refusals[0]
    st = {x.name: x for x in sc.plan(s)}["build assembly"]
    assert st.status == "refused"
    assert "REFUSED" in sc.format_plan(s, sc.plan(s))
    import grainmech.runtime.scenes.execute as ex

    monkeypatch.setattr(ex, "build_assembly", lambda a: pytest.fail("built although refused"))
    with pytest.raises(RefusedError):
        sc.run_scene(s)


def test_the_memory_estimate_is_checked_against_the_given_memory(tmp_path):
    from grainmech.runtime.assembly import limits

    p = _write(tmp_path, "mid", '[assembly]\nbuilder = "hexagonal"\nnx = 100\nny = 100\n[contacts]\nk_n = 1.0\nk_s = 0.5\n')
    need = limits.identify_bytes(10_000)
    assert sc.load_scene(p, memory=need).refusals == ()
    r = sc.load_scene(p, memory=need - 1).refusals
    assert r and "needs about" in r[0]


def test_plan_cli_says_refused_and_exits_1(tmp_path):
    p = _write(tmp_path, "big", '[assembly]\nbuilder = "hexagonal"\nnx = 20000\nny = 20000\n'
                                '[contacts]\nk_n = 1.0\nk_s = 0.5\n')
    r = _cli("run", "--plan", str(p))
    assert r.returncode == 1 and "REFUSED" in r.stdout and "Traceback" not in r.stderr


def test_cholmod_without_scikit_sparse_is_refused(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n, *a: None if n == "sksparse" else real(n, *a))
    p = _write(tmp_path, "ch", '[assembly]\nbuilder = "paper"\nname = "B"\n[contacts]\nk_n = 1.0\nk_s = 0.5\n'
                               '[experiment]\nsolver = "cholmod"\n')
    assert any("scikit-sparse" in r for r in sc.load_scene(p).refusals)


def test_tridisperse_options_pass_through_to_the_builder(tmp_path):
    import inspect

    from grainmech.runtime.packing import tridisperse

    p = _write(tmp_path, "t", '[assembly]\nbuilder = "tridisperse"\nn_grains = 64\nseed = 3\noverlap = 1e-2\n'
                              'tol = 1e-5\n[contacts]\nk_n = 1.0\nk_s = 0.5\n')
    s = sc.load_scene(p)
    assert s.assembly.options == {"n_grains": 64, "seed": 3, "overlap": 1e-2, "tol": 1e-5}
    # every keyword of the builder is a scene key, and nothing else
    assert set(inspect.signature(tridisperse).parameters) >= set(s.assembly.options)
    with pytest.raises(InputError, match="does not apply to builder 'tridisperse'"):
        sc.load_scene(_write(tmp_path, "u", '[assembly]\nbuilder = "tridisperse"\nn_grains = 64\nseed = 3\n'
                                            'overlapp = 1e-2\n[contacts]\nk_n = 1.0\nk_s = 0.5\n'))


def test_the_shipped_tridisperse_scene_builds_the_reports_packing():
    from grainmech.runtime.report import reproduce

    s = sc.load_scene(ROOT / "runtime" / "scenes" / "examples" / "tridisperse_288.toml")
    assert s.assembly.options == {"n_grains": 288, "seed": reproduce.SEED, "overlap": reproduce.OVERLAP}
    assert (s.contacts.k_n, s.contacts.k_s) == (reproduce.K_N, reproduce.K_S)


@pytest.mark.parametrize("text, what", [
    # beyond the range of runtime/bounds.py (1e+-30): refused before any work, naming the key
    ("[contacts]\nk_n = 1.7e308\nk_s = 1.7e308\nk_ns = 1e300\n[fabric]\nl = 1.0\nN_p = 10.0\n",
     r"\[contacts\] k_n: 1.7e\+308 .*out of range"),
    ("[contacts]\nk_n = 1.0\nk_s = 1.0\nk_ns = 1e20\n[fabric]\nl = 1.0\nN_p = 1.0\n", "positive semi-definite"),
    ("a = " + "[" * 5000 + "]" * 5000 + "\n", "nested"),
    ("[contacts]\nk_n = 1.0\nk_s = 1.0\n[fabric]\nl = 1.0\nN_p = {a = {b = {c = {d = 1}}}}\n", "nested"),
    ('name = "' + "x" * 300 + '"\n' + CF, "name"),
    ('name = "a\\nb"\n' + CF, "name"),
])
def test_overflowing_or_deep_input_is_a_clean_error_or_a_finite_result(tmp_path, text, what):
    p = _write(tmp_path, "o", text + f'[output]\ndir = "out"\n')
    with pytest.raises(InputError, match=what):
        sc.load_scene(p)
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------ assembly files

def _npz(path, **arrays):
    np.savez_compressed(path, **arrays)
    return path


def test_assembly_archives_are_checked_before_they_are_loaded(tmp_path):
    from grainmech.runtime.assembly import FORMAT, load

    base = dict(format=np.array(FORMAT), version=np.array(1), name=np.array("x"), cell=np.eye(2))
    # 1e8 grains compress to a few hundred kB; the declared shape is refused before decompression
    big = _npz(tmp_path / "big.npz", centres=np.zeros((10**8 // 4, 2)), radii=np.ones(1), **base)
    with pytest.raises(RefusedError, match="declares shape"):
        load(big)
    cplx = _npz(tmp_path / "c.npz", centres=np.full((1, 2), 0.5 + 1j), radii=np.ones(1) * 0.1, **base)
    with pytest.raises(ValueError, match="complex"):
        load(cplx)
    good = _npz(tmp_path / "g.npz", centres=np.full((1, 2), 0.5), radii=np.ones(1) * 0.1, **base)
    data = good.read_bytes()
    (tmp_path / "t.npz").write_bytes(data[: len(data) - 40])
    with pytest.raises(ValueError):
        load(tmp_path / "t.npz")
    (tmp_path / "e.npz").write_bytes(b"")
    with pytest.raises(ValueError):
        load(tmp_path / "e.npz")


def test_assembly_json_nested_or_typed_wrongly_is_a_clean_error(tmp_path):
    from grainmech.runtime.assembly import load

    (tmp_path / "deep.json").write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(ValueError, match="nested too deeply"):
        load(tmp_path / "deep.json")
    doc = dict(format="grainmech-assembly", version=1, name="x", centres=[["0.5", "0.5"]], radii=[0.1],
               cell=[[1, 0], [0, 1]])
    (tmp_path / "s.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="real numeric"):
        load(tmp_path / "s.json")


def test_hexagonal_lattice_size_is_checked_before_allocation():
    from grainmech.runtime.assembly import hexagonal

    with pytest.raises(RefusedError, match="grains"):
        hexagonal(20000, 20000)


def test_paper_assembly_repeat_keeps_the_boundary_sets_of_every_copy():
    # vectorised builder against the definition: the inner (non-boundary) grains of C are 3 per cell
    from grainmech.runtime.assembly import paper_assembly

    one, many = paper_assembly("C"), paper_assembly("C", (3, 2))
    assert (~one.boundary).sum() == 3 and (~many.boundary).sum() == 18
    assert np.isnan(many.anchor_branch[many.boundary]).all() and np.isfinite(many.anchor_branch[~many.boundary]).all()


# ------------------------------------------------------------------------------ invert

def test_invert_refuses_what_is_not_a_stiffness_and_flags_inadmissible_constants():
    from grainmech.generated import closed_forms_2d as iso
    from grainmech.runtime.continuum import invert as iv
    from grainmech.runtime.mechanics.contacts import Fabric

    h = {k: 0.0 for k in ("a2", "b2", "a4", "b4", "a6", "b6")}
    fab = Fabric(N_p=2.0, l2N_p=2.0, l4N_p=2.0, harmonics=h, harmonics_l2=h, harmonics_l4=h)
    CM = np.asarray(iso.C_M(17.5, 8.75, 0.0, 1.0, 2.0))
    with pytest.raises(ValueError, match="not positive semi-definite"):
        iv.invert(-CM, "C_M", fab)
    inv = iv.invert(-CM, "C_M", fab, fit_anyway=True)
    assert inv.constants["K_n^M"] == pytest.approx(-17.5, rel=1e-12)   # exactly -(the constants)
    assert any(s.startswith("K_n^M") for s in inv.inadmissible) and inv.notes
    A = CM.copy()
    A[0, 1] += 1.0
    with pytest.raises(ValueError, match="not symmetric"):
        iv.invert(A, "C_M", fab)
    zero = iv.invert(np.zeros((3, 3)), "C_M", fab)
    assert any("K_n > 0" in s for s in zero.inadmissible)
    for bad in (-1.0, float("nan"), 0.0, 2.0, True):
        with pytest.raises(ValueError, match="rtol"):
            iv.invert(CM, "C_M", fab, rtol=bad)
    assert iv.invert(CM, "C_M", fab).inadmissible == []


# ------------------------------------------------------------------------------ the command line

def test_ctrl_c_is_one_line_and_exit_130(monkeypatch, capsys):
    from grainmech.runtime import cli

    mod = type(sys)("fake_cmd")
    mod.add_arguments = lambda p: None
    mod.run = lambda args: (_ for _ in ()).throw(KeyboardInterrupt())
    monkeypatch.setitem(sys.modules, "fake_cmd", mod)
    monkeypatch.setitem(cli.SUBCOMMANDS, "fake", ("fake_cmd", "x"))
    assert cli.main(["fake"]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "grainmech fake: interrupted"


def test_a_keyerror_is_a_bug_not_a_user_error(monkeypatch):
    from grainmech.runtime import cli

    mod = type(sys)("fake_cmd2")
    mod.add_arguments = lambda p: None
    mod.run = lambda args: {}["missing"]
    monkeypatch.setitem(sys.modules, "fake_cmd2", mod)
    monkeypatch.setitem(cli.SUBCOMMANDS, "fake2", ("fake_cmd2", "x"))
    with pytest.raises(KeyError):
        cli.main(["fake2"])


def test_unwritable_out_is_a_one_line_error(tmp_path):
    (tmp_path / "file").write_text("x")
    p = _write(tmp_path, "s", CF)
    r = _cli("run", "--out", str(tmp_path / "file" / "sub"), str(p))
    assert r.returncode == 1 and "Traceback" not in r.stderr and "error" in r.stderr


def test_a_non_finite_closed_form_is_an_error_naming_the_tensor_and_the_inputs(tmp_path, monkeypatch):
    # inputs within the range of runtime/bounds.py keep eqs. (29)-(31) finite; the check stays for what the range
    # cannot bound (a density parameter whose exp overflows): a poisoned evaluation stands for it here
    from grainmech.runtime.scenes import dims

    p = _write(tmp_path, "o", CF + '[output]\ndir = "out"\n')
    s = sc.load_scene(p)
    real = dims.closed_forms
    monkeypatch.setattr(dims, "closed_forms", lambda *a: {k: np.full_like(v, np.inf) for k, v in real(*a).items()})
    with pytest.raises(NonFiniteResultError, match=r"^o\.toml: closed-form C_M has 9 non-finite entries"):
        sc.run_scene(s)
    assert not (tmp_path / "out").exists()
