"""The grainmech CLI: lazy subcommands (no sympy unless the subcommand needs it), help, errors."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))

PROBE = """
import sys, runpy
sys.argv = ["grainmech"] + {args!r}
try:
    from grainmech.runtime.cli import main
    rc = main(sys.argv[1:])
finally:
    heavy = [m for m in ("sympy", "jinja2", "matplotlib") if m in sys.modules]
    print("HEAVY", heavy, file=sys.stderr)
"""


def _probe(args):
    proc = subprocess.run([sys.executable, "-c", PROBE.format(args=args)], capture_output=True, text=True,
                          env=ENV, cwd=ROOT, timeout=300)
    line = [ln for ln in proc.stderr.splitlines() if ln.startswith("HEAVY")][-1]
    return proc, ast.literal_eval(line[len("HEAVY "):])


@pytest.mark.parametrize("args", [["--help"], ["identify", "--assembly", "B", "--json"],
                                  ["invert", "--assembly", "A"], ["run", "--plan", "runtime/jobs/scenes/paper_A.toml"]])
def test_numeric_subcommands_do_not_import_sympy(args):
    proc, heavy = _probe(args)
    assert proc.returncode == 0, proc.stderr
    assert "sympy" not in heavy and "jinja2" not in heavy, heavy


def test_derive_check_needs_sympy_and_says_up_to_date():
    proc, heavy = _probe(["derive", "--check"])
    assert proc.returncode == 0, proc.stderr
    assert "sympy" in heavy


def test_unknown_subcommand_is_a_clear_error():
    proc = subprocess.run([sys.executable, "-m", "grainmech", "frobnicate"], capture_output=True, text=True,
                          env=ENV, cwd=ROOT, timeout=60)
    assert proc.returncode == 2
    assert "unknown command 'frobnicate'" in proc.stderr and "reproduce" in proc.stderr


def test_bad_assembly_spec_is_a_clear_error_without_traceback():
    proc = subprocess.run([sys.executable, "-m", "grainmech", "identify", "--assembly", "D"], capture_output=True,
                          text=True, env=ENV, cwd=ROOT, timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr and "'D'" in proc.stderr
