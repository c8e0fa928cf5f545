"""A reader that closes the pipe (``grainmech --help | head``) ends a command quietly: no traceback,
the status of a program killed by SIGPIPE (141), as any filter in a shell pipeline expects."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("args", [["--help"], ["identify", "--help"], ["check-appendix", "--json"]])
def test_a_closed_pipe_on_stdout_ends_the_command_quietly(args):
    r, w = os.pipe()
    os.close(r)                               # the reader is gone before the first byte is written
    try:
        p = subprocess.run([sys.executable, "-m", "grainmech", *args], stdout=w, stderr=subprocess.PIPE, text=True,
                           env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=120)
    finally:
        os.close(w)
    assert "Traceback" not in p.stderr and "BrokenPipeError" not in p.stderr, p.stderr
    assert p.returncode in (141, 0)           # 0: argparse's own --help exits before Python's final flush
    if args == ["--help"] or args[-1] == "--json":
        assert p.returncode == 141


@pytest.mark.parametrize("command", ["identify", "invert", "dispersion", "plot-assembly"])
def test_every_assembly_option_lists_every_spec(command):
    # the specs from_spec accepts, written here by hand: a --help that lists fewer hides a capability
    p = subprocess.run([sys.executable, "-m", "grainmech", command, "--help"], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="400"), timeout=60)
    assert p.returncode == 0, p.stderr
    text = " ".join(p.stdout.split())
    for spec in ("A | B | C", "hexagonal:NX:NY", "tridisperse:N:SEED", "sc:NX:NY:NZ", "bcc:NX:NY:NZ", "fcc:NX:NY:NZ",
                 "spheres:N:SEED", ".npz"):
        assert spec in text, (command, spec)
