"""Interrupted runs: a run killed at any point leaves its output folder old or new, never missing
or mixed, and the next run cleans the leftovers.

The kills are real (``os._exit`` in a child process at each step of the swap, and SIGKILL of a
scene run at several times); what is checked is the folder a reader finds afterwards.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import CLOSED_FORM_SCENE

from grainmech.runtime.scenes import outdir

ROOT = Path(__file__).resolve().parent.parent
OLD = {"results.json": "old json", "results.md": "old md"}
NEW = {"results.json": "new json", "results.md": "new md", "results.csv": "new csv"}
FIRST_STEPS = ["wrote results.json", "wrote results.md", "wrote results.csv", "before rename", "after rename"]
SWAP_STEPS = ["wrote results.json", "wrote results.csv", "after exchange"]
JOURNAL_STEPS = ["wrote results.md", "journal written", "between renames", "after renames"]

DRIVER = """
import os, sys
from pathlib import Path
from grainmech.runtime.scenes import outdir
kill_at, final, journal = sys.argv[1], Path(sys.argv[2]), sys.argv[3] == "1"
if journal:
    outdir._exchange = lambda a, b: False          # a file system without RENAME_EXCHANGE
outdir._after_step = lambda name: os._exit(9) if name == kill_at else None
texts = {"results.json": "new json", "results.md": "new md", "results.csv": "new csv"}
outdir.write_folder(final, texts, lambda p, t: p.write_text(t))
"""


def _contents(folder: Path) -> dict:
    """The files of an output folder, without grainmech's marker (.grainmech-output)."""
    return ({p.name: p.read_text() for p in folder.iterdir() if p.name != outdir.MARKER}
            if folder.is_dir() else {})


def _kill_during_swap(tmp_path, step, old, journal=False) -> Path:
    final = tmp_path / "out" / "scene"
    if old:
        final.mkdir(parents=True)
        for k, v in OLD.items():
            (final / k).write_text(v)
        outdir.write_marker(final, "scene", files=OLD)   # an earlier output: only such a folder is replaced
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-c", DRIVER, step, str(final), "1" if journal else "0"],
                       capture_output=True, text=True, env=env, timeout=60)
    assert p.returncode == 9, p.stderr        # killed at that step
    return final


@pytest.mark.parametrize("step", FIRST_STEPS)
def test_first_run_killed_leaves_nothing_or_the_new_folder(tmp_path, step):
    final = _kill_during_swap(tmp_path, step, old=False)
    got = _contents(final)
    assert got in ({}, NEW)
    assert (got == NEW) == (step == "after rename")
    outdir.recover(final)
    assert [p.name for p in final.parent.iterdir()] == (["scene"] if got else [])


@pytest.mark.parametrize("step", SWAP_STEPS)
def test_rerun_killed_leaves_the_old_or_the_new_folder(tmp_path, step):
    final = _kill_during_swap(tmp_path, step, old=True)
    got = _contents(final)
    assert got == (NEW if step == "after exchange" else OLD)
    outdir.recover(final)
    assert [p.name for p in final.parent.iterdir()] == ["scene"] and _contents(final) == got


@pytest.mark.parametrize("step", JOURNAL_STEPS)
def test_journal_swap_killed_between_the_renames_is_completed_by_the_next_run(tmp_path, step):
    final = _kill_during_swap(tmp_path, step, old=True, journal=True)
    got = _contents(final)
    if step == "between renames":
        assert got == {}                      # the one moment without the folder: the journal holds the swap
        assert outdir.journal_path(final).is_file()
    else:
        assert got in (OLD, NEW)
    outdir.recover(final)                     # what the next run (or a reader) does first
    after = _contents(final)
    assert after == (OLD if step in ("wrote results.md", "journal written") else NEW)
    assert [p.name for p in final.parent.iterdir()] == ["scene"]


def test_keyboard_interrupt_while_writing_leaves_the_old_folder_and_no_leftovers(tmp_path):
    final = tmp_path / "scene"
    outdir.write_folder(final, OLD, lambda p, t: p.write_text(t))

    def interrupted(p, t):
        if p.name == "results.md":
            raise KeyboardInterrupt
        p.write_text(t)

    with pytest.raises(KeyboardInterrupt):
        outdir.write_folder(final, NEW, interrupted)
    assert _contents(final) == OLD and [p.name for p in tmp_path.iterdir()] == ["scene"]


SCENE = CLOSED_FORM_SCENE + """k_ns = 1.0
G = 0.5
"""


@pytest.mark.parametrize("delay", [0.5, 1.5, 2.5])
def test_scene_run_killed_at_a_random_time_leaves_old_or_new(tmp_path, delay):
    (tmp_path / "s.toml").write_text(SCENE)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "grainmech", "run", "--quiet", str(tmp_path / "s.toml")]
    subprocess.run(cmd, check=True, capture_output=True, env=env, timeout=300)
    final = tmp_path / "out" / "s"
    old = _contents(final)
    assert set(old) == {"results.json", "results.md", "results.csv"}
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    got = _contents(final)
    assert set(got) == set(old)               # never missing, never a partial set of files
    assert got["results.json"].endswith("}\n")
    # a mix would pair one run's JSON with another's Markdown: both carry the same run time
    import json

    sec = json.loads(got["results.json"])["seconds"]
    assert f"run time {sec:.3f} s" in got["results.md"]
    subprocess.run(cmd, check=True, capture_output=True, env=env, timeout=300)
    assert sorted(q.name for q in final.parent.iterdir()) == ["s"]


def test_ctrl_c_of_a_scene_run_exits_130_with_one_line(tmp_path):
    (tmp_path / "s.toml").write_text(SCENE)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    # SIGINT's Python handler installed explicitly: a suite started in the background by a shell without job
    # control inherits SIGINT ignored, and Python then leaves it ignored (a terminal's Ctrl-C is not)
    code = ("import sys, signal, threading, os\n"
            "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
            "from grainmech.runtime.scenes import render\n"
            "orig = render._write_text\n"
            "def slow(fh, text):\n"
            "    os.kill(os.getpid(), signal.SIGINT)\n"
            "    orig(fh, text)\n"
            "render._write_text = slow\n"
            "from grainmech.runtime.cli import main\n"
            f"sys.exit(main(['run', '--quiet', {str(tmp_path / 's.toml')!r}]))\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 130, p.stderr
    assert p.stderr.strip().splitlines() == [f"grainmech run: interrupted"]
    assert not (tmp_path / "out" / "s").exists() and list((tmp_path / "out").iterdir()) == []
