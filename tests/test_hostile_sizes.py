"""Hostile sizes: special files, nesting, huge plans and counts are refused quickly with a clear error.

The rules pinned here: every file is read through ``grainmech/reading.py`` (regular files only, a
size limit per kind, nesting bounded before parsing); counts and plans are bounded before anything
is allocated (``runtime/bounds.count``, ``ensemble.MAX_MEMBERS``, ``dispersion.MAX_N_K``,
``so2.MAX_ANGLES``); identical grains are found by sorting.  Cases that could hang (a FIFO,
``/dev/zero``, 200 000 identical grains) run in a subprocess with a timeout: a hang fails the test
instead of stalling the suite.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainmech.errors import InputError, RefusedError
from helpers import ROOT

BIG = 10**400
SCENE = '[assembly]\nbuilder = "tridisperse"\nn_grains = 64\nseed = 1\n[contacts]\nk_n = 1.0\nk_s = 0.5\n'


def _cli(*args, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m grainmech args`` in a fresh interpreter of the checkout; a timeout fails the test (a hang)."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "grainmech", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env=env)


def _refused(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr and ": error: " in proc.stderr, proc.stderr
    for n in needles:
        assert n in proc.stderr, (n, proc.stderr)


# ------------------------------------------------------------------------------ special files

@pytest.fixture
def fifo(tmp_path):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs on this platform")
    p = tmp_path / "pipe.toml"
    os.mkfifo(p)
    return p


def test_a_fifo_is_refused_without_blocking(fifo, tmp_path):
    # nobody writes to the FIFO: an open() for reading would block for ever
    _refused(_cli("run", fifo, timeout=60), "FIFO", "not a regular file")
    _refused(_cli("run", "--plan", fifo, timeout=60), "FIFO")
    _refused(_cli("invert", "--tensors", fifo, timeout=60), "FIFO")
    asm = tmp_path / "pipe.json"
    os.mkfifo(asm)
    _refused(_cli("identify", "--assembly", asm, timeout=60), "FIFO")
    # a symlink is followed: to a FIFO it is refused, to a regular file it is read
    link = tmp_path / "link.toml"
    link.symlink_to(fifo)
    _refused(_cli("run", "--plan", link, timeout=60), "FIFO")


def test_dev_zero_and_a_folder_are_refused(tmp_path):
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero")
    _refused(_cli("run", "/dev/zero", timeout=60), "character device", "not a regular file")
    _refused(_cli("invert", "--tensors", "/dev/zero", timeout=60), "character device")
    _refused(_cli("run", "--plan", tmp_path, timeout=60), "folder")


def test_the_reader_follows_a_symlink_to_a_regular_file_and_bounds_its_size(tmp_path):
    from grainmech.reading import read_bytes, read_text

    f = tmp_path / "a.toml"
    f.write_text("x = 1\n")
    link = tmp_path / "b.toml"
    link.symlink_to(f)
    assert read_text(link, "scene") == "x = 1\n"
    with pytest.raises(RefusedError, match=r"6 bytes is more than the 5 bytes a scene file may have"):
        read_bytes(f, "scene", limit=5)
    with pytest.raises(FileNotFoundError, match="no such scene file"):
        read_bytes(tmp_path / "missing.toml", "scene")


def test_a_scene_above_1_mb_is_refused_before_it_is_read(tmp_path):
    from grainmech.runtime.scenes import scene as sc

    p = tmp_path / "big.toml"
    p.write_text("# " + "x" * 1_000_000 + "\n" + SCENE)
    with pytest.raises(RefusedError, match=r"bytes is more than the 1000000 bytes a scene file may have"):
        sc.load_scene(p)


# ------------------------------------------------------------------------------ nesting

@pytest.mark.parametrize("where", ["scene", "ensemble", "tensors", "assembly"])
def test_documents_nested_100000_deep_are_refused_before_parsing(tmp_path, where):
    deep = "[" * 100_000 + "]" * 100_000
    if where in ("scene", "ensemble"):
        p = tmp_path / "deep.toml"
        p.write_text(("[ensemble]\nseeds = 2\n" if where == "ensemble" else "") + f"a = {deep}\n")
        proc = _cli("run", "--plan", p)
    elif where == "tensors":
        p = tmp_path / "deep.json"
        p.write_text('{"C_M": ' + deep + "}")
        proc = _cli("invert", "--tensors", p)
    else:
        p = tmp_path / "deep.json"
        p.write_text('{"centres": ' + deep + "}")
        proc = _cli("identify", "--assembly", p)
    _refused(proc, "nested too deeply", "arrays or tables 10000", p.name)   # 100000, or 100001 inside an object


def test_brackets_inside_strings_and_comments_do_not_count_as_nesting():
    from grainmech.reading import nesting

    assert nesting('{"a": "[[[[[[", "b": [1, [2]]}') == 3
    assert nesting('name = "[[[["\n# [[[[[[[[\n[section]\nx = [[1], [2]]\n', "toml") == 2


def test_a_density_nested_150_calls_deep_is_a_clean_error(tmp_path):
    text = "cos(" * 150 + "t" + ")" * 150
    proc = _cli("derive", "--xi", text, "--json")
    _refused(proc, "nested too deeply")


# ------------------------------------------------------------------------------ huge plans

def _ensemble(tmp_path, ensemble: str) -> os.PathLike:
    p = tmp_path / "e.toml"
    p.write_text(SCENE + f'[output]\ndir = "out"\n[ensemble]\n{ensemble}')
    return p


@pytest.mark.parametrize("ensemble, what", [
    (f"seeds = {BIG}\n", "an integer of 401 digits seeds per point is more than the 10000 members"),
    ("seeds = 1000\n[ensemble.sweep]\n\"contacts.k_s\" = [" + ", ".join(f"{0.1 + i / 1000:.3f}" for i in range(1000))
     + "]\n", "1000 sweep point(s) x 1000 seed(s) = 1000000 members, more than the 10000"),
    ("seeds = [7, %d]\n" % 2**63, "non-negative integers"),
])
def test_huge_ensembles_are_refused_before_any_member_is_formed(tmp_path, ensemble, what):
    from grainmech.runtime.ensembles import ensemble as en

    with pytest.raises(InputError, match=r"^e\.toml: \[ensemble\]"):
        try:
            en.load_ensemble(_ensemble(tmp_path, ensemble), store=tmp_path / "store")
        except InputError as exc:
            assert what in str(exc), exc
            raise


def test_workers_are_bounded_before_the_plan_or_the_cluster(tmp_path):
    from grainmech.runtime.ensembles import ensemble as en

    cores = os.cpu_count() or 1
    limit = en.MAX_WORKERS_PER_CORE * cores
    proc = _cli("run", _ensemble(tmp_path, "seeds = 2\n"), "--workers", 100_000, timeout=60)
    _refused(proc, f"--workers = 100000 is more than the {limit:,}")
    assert en.check_workers(limit) == limit and en.check_workers(None) is None
    with pytest.raises(InputError, match="must be a positive integer"):
        en.check_workers(0)


@settings(max_examples=10, deadline=None)
@given(n=st.one_of(st.integers(min_value=10_001, max_value=10**12), st.just(BIG), st.integers(max_value=0)))
def test_wave_vector_and_angle_counts_are_bounded_before_allocation(n):
    from grainmech.runtime.continuum.averaging import vrh
    from grainmech.runtime.mechanics.dispersion import direction, path

    with pytest.raises(InputError, match=r"^n "):
        direction(0.0, 1.0, n)
    with pytest.raises(InputError, match=r"^n_per_segment "):
        path([[0.0, 0.0], [1.0, 0.0]], n)
    with pytest.raises((InputError, ValueError), match=r"n_angles"):
        vrh(np.eye(3), "C_M", n_angles=n)


def test_dispersion_nk_100000_and_vrh_of_1e9_angles_are_refused(capsys):
    from grainmech.runtime.cli import main
    from grainmech.runtime.continuum.averaging import vrh

    assert main(["dispersion", "--assembly", "A", "--nk", "100000"]) == 1
    err = capsys.readouterr().err
    assert "--nk = 100000 is more than the 10,000" in err and "Traceback" not in err
    with pytest.raises(InputError, match=r"^n_angles = 1000000000 is more than the 10,000"):
        vrh(np.eye(3), "C_M", n_angles=10**9)
    with pytest.raises(InputError, match=r"^n_angles must be a positive integer, got True"):
        vrh(np.eye(3), "C_M", n_angles=True)


@pytest.mark.parametrize("spec, what", [
    (f"tridisperse:{BIG}:1", "N has 401 digits"),
    ("tridisperse:100000000000000000000:1", "1e+20 grains is more than the 2e+07"),
])
def test_grain_counts_like_10_to_the_400_are_refused(capsys, spec, what):
    from grainmech.runtime.cli import main

    assert main(["identify", "--assembly", spec]) == 1
    err = capsys.readouterr().err
    assert what in err and "Traceback" not in err, err


def test_scene_max_steps_0_and_a_huge_grain_count(tmp_path):
    from grainmech.runtime.packing import tridisperse
    from grainmech.runtime.scenes import scene as sc

    p = tmp_path / "s.toml"
    p.write_text(SCENE.replace("seed = 1\n", "seed = 1\nmax_steps = 0\n"))
    with pytest.raises(InputError, match=r"^s\.toml: \[assembly\] max_steps: must be > 0, got 0"):
        sc.load_scene(p)
    with pytest.raises(InputError, match=r"^max_steps must be a positive integer, got 0"):
        tridisperse(64, 1, max_steps=0)
    p.write_text(SCENE.replace("n_grains = 64", f"n_grains = {BIG}"))
    s = sc.load_scene(p)
    assert any("integer of 401 digits of grains is more than" in r for r in s.refusals), s.refusals


def test_200000_identical_grains_are_refused_quickly(tmp_path):
    # a JSON of 3 MB: a k-d tree of coincident points cannot split and compares every pair
    n = 200_000
    doc = {"format": "grainmech-assembly", "version": 1, "name": "same", "cell": [[1.0, 0.0], [0.0, 1.0]],
           "centres": [[0.5, 0.5]] * n, "radii": [0.001] * n}
    from grainmech.runtime.assembly import FORMAT

    doc["format"] = FORMAT
    p = tmp_path / "same.json"
    p.write_text(json.dumps(doc))
    proc = _cli("identify", "--assembly", p, timeout=60)
    _refused(proc, "grains 0 and 1 are duplicates", f"{n - 1} coincident centre(s)")


def test_reproduce_seeds_and_workers_are_bounded_before_anything_is_planned(tmp_path, capsys):
    from grainmech.runtime.cli import main

    for argv, what in ((["--seeds", str(BIG)], "--seeds = a huge integer is more than the 10000 members"),
                       (["--workers", "100000"], "--workers = 100000 is more than the")):
        assert main(["reproduce", "--out", str(tmp_path / "rep"), *argv]) == 1
        err = capsys.readouterr().err
        assert what in err and "Traceback" not in err, err
    assert not (tmp_path / "rep").exists()
