"""SIGINT and SIGTERM end an ensemble with the shell's status (130, 143), one line and no traceback,
and leave its store as a rerun expects (the rerun computes what is missing and finishes).

The signals are real: the ensemble runs as ``python -m grainmech run`` in a process group of its own, and the
signal is sent once its members are under way (their "running" markers are in the store), to the
main process alone and, as a terminal's Ctrl-C does, to the whole process group with its workers.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENE = """
name = "sig"
[assembly]
builder = "tridisperse"
n_grains = 64
seed = 1
[contacts]
k_n = 17.5
k_s = 8.75
[tensors]
wanted = ["C_M"]
[ensemble]
seeds = 4
store = "store"
[output]
dir = "out"
"""


def _start(tmp_path: Path) -> subprocess.Popen:
    (tmp_path / "ens.toml").write_text(SCENE, encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    # SIGINT's Python handler installed explicitly, as a terminal's job has it: a suite started in the background
    # by a shell without job control inherits SIGINT ignored, and Python then leaves it ignored (test_interrupt)
    code = ("import runpy, signal, sys\n"
            "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
            "sys.argv = ['grainmech', 'run', 'ens.toml', '--workers', '2']\n"
            "runpy.run_module('grainmech', run_name='__main__')\n")
    return subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            process_group=0)   # its own process group, as a shell job


def _wait_for_members(tmp_path: Path, p: subprocess.Popen, timeout: float = 120.0) -> None:
    running = tmp_path / "store" / "running"
    t0 = time.monotonic()
    while not (running.is_dir() and any(running.iterdir())):
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - t0 < timeout, "no member started"
        time.sleep(0.1)


@pytest.mark.parametrize("sig, status, word, group, rerun", [
    (signal.SIGINT, 130, "interrupted", False, True),
    (signal.SIGTERM, 143, "terminated", False, False),
    (signal.SIGINT, 130, "interrupted", True, False),    # Ctrl-C at a terminal reaches every process
])
def test_a_signal_ends_the_ensemble_with_its_status_and_the_store_reruns(tmp_path, sig, status, word, group, rerun):
    p = _start(tmp_path)
    _wait_for_members(tmp_path, p)
    (os.killpg(p.pid, sig) if group else p.send_signal(sig))
    out, err = p.communicate(timeout=120)
    assert p.returncode == status, err
    assert err.rstrip().endswith(f"grainmech run: {word}") and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()                  # no output of an unfinished ensemble
    if not rerun:
        return
    # the store as a rerun expects it: the rerun finishes every member
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "grainmech", "run", "ens.toml", "--workers", "2", "--json"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr, r.stderr            # a finished ensemble closes its cluster quietly
    doc = json.loads((tmp_path / "out" / "ensemble.json").read_text())
    assert [m["status"] for m in doc["members"]] == ["done"] * 4
