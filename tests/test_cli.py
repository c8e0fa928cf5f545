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
                                  ["invert", "--assembly", "A"], ["run", "--plan", "runtime/scenes/examples/paper_A.toml"]])
def test_numeric_subcommands_do_not_import_sympy(args):
    proc, heavy = _probe(args)
    assert proc.returncode == 0, proc.stderr
    assert "sympy" not in heavy and "jinja2" not in heavy, heavy


def test_derive_check_needs_sympy_and_checks_the_checkout_it_runs_in():
    # run from a subfolder of the checkout, it names the checkout's generated/ (the installed-copy and
    # outside-a-checkout cases are the wheel test's, tests/test_install.py)
    proc = subprocess.run([sys.executable, "-c", PROBE.format(args=["derive", "--check"])], capture_output=True,
                          text=True, env=ENV, cwd=ROOT / "docs", timeout=300)
    heavy = ast.literal_eval([ln for ln in proc.stderr.splitlines() if ln.startswith("HEAVY")][-1][len("HEAVY "):])
    assert proc.returncode == 0, proc.stderr
    assert "sympy" in heavy
    assert f"checking {ROOT / 'generated'} against the derivation in {ROOT / 'derive'}" in proc.stdout
    assert "up to date" in proc.stdout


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


def _derive(args, cwd=ROOT, env=ENV):
    return subprocess.run([sys.executable, "-m", "grainmech", "derive", *args], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=300)


def test_derive_out_is_created_when_missing_and_a_file_is_refused(tmp_path):
    target = tmp_path / "new" / "deeper"
    proc = _derive(["--xi", "(1 + cos(2*t))/(2*pi)", "--name", "m2", "--out", str(target)])
    assert proc.returncode == 0, proc.stderr
    assert (target / "m2.py").is_file()
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    proc = _derive(["--xi", "1/(2*pi)", "--name", "m", "--out", str(a_file)])
    assert proc.returncode == 1
    assert f"--out {a_file} is a file" in proc.stderr and "does not exist" not in proc.stderr


def test_a_flat_long_sum_is_called_too_deep_not_nested():
    from grainmech.derive.density import parse_density

    with pytest.raises(ValueError) as err:
        parse_density("(" + "+".join(["t"] * 250) + ")/(2*pi)")
    assert "a sum of more than 200 terms" in str(err.value)


def test_a_density_is_checked_on_0_2pi_not_beyond():
    # xi = t / (2 pi^2) is >= 0 on [0, 2 pi) and integrates to 1 there (eq. 17a); below 0 it would be
    # negative, but the density is defined on [0, 2 pi) only
    import numpy as np

    from grainmech.derive.density import check_nonnegative, parse_density

    assert check_nonnegative(parse_density("t/(2*pi**2)")) is None
    with pytest.raises(ValueError) as err:   # (1 - 1.5 cos t)/(2 pi) < 0 around t = 0: the message's t is in range
        check_nonnegative(parse_density("(1 - 1.5*cos(t + 0.3))/(2*pi)"))
    t = float(str(err.value).split("at t = ")[1].split(" rad")[0])
    assert 0 <= t < 2 * np.pi
    assert abs(np.cos(t + 0.3) - 1) < 1e-8       # the minimum of 1 - 1.5 cos(t + 0.3) is at t = -0.3 (mod 2 pi)


def test_von_mises_note_says_even_harmonics_only():
    from grainmech.derive.density import parse_density

    d = parse_density("exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))")
    notes = " ".join(d.harmonics().notes)
    # Jacobi-Anger: exp(kappa cos 2u) = I_0(kappa) + 2 sum_n I_n(kappa) cos(2 n u): even orders only
    assert "every even order" in notes and "every order;" not in notes


def _cli(*args):
    proc = subprocess.run([sys.executable, "-m", "grainmech", *args], capture_output=True, text=True, env=ENV,
                          cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_identify_names_the_diameter_and_the_one_table_1_implies():
    # B's unit cell has 4 rows of height (sqrt 3 / 2) d (conventions); Table 1's A is that of a cell 1 mm
    # high, i.e. d = 1/(2 sqrt 3) = 0.2887 mm; the default d = 1 mm is said to be the default
    out = _cli("identify", "--assembly", "B", "--tensors", "A")
    assert "disk diameter d = 1 mm (the default" in out
    d = float(out.split("implies d = ")[1].split(" mm")[0])
    assert abs(d - 1 / (2 * 3 ** 0.5)) < 2e-3
    assert "A [N], at d = 1 mm (the default diameter)" in out
    # at the implied diameter A_111111 is Table 1's 8.2 N (printed with one decimal)
    at = _cli("identify", "--assembly", "B", "--tensors", "A", "--diameter", f"{1 / (2 * 3 ** 0.5):.6f}")
    row = [ln.split() for ln in at.splitlines() if ln.split()[:1] == ["111"] and len(ln.split()) == 9][0]
    assert abs(float(row[1]) - 8.2) <= 0.05 + 1e-3


def test_invert_explains_its_output():
    a = _cli("invert", "--assembly", "A")
    assert "+- : the least-squares standard error" in a and "cond inf" in a
    assert "K_ns^M is undetermined" in a
    # assembly A: every grain of its unit cell is a boundary grain (Section 4.1), so C^m = A = 0
    assert "C_m is exactly zero (in assembly A every grain of the unit cell is a boundary grain" in a
    assert "A is exactly zero" in a
    c = _cli("invert", "--assembly", "C")
    assert "relative residual 0.48" in c and "isotropic model explains only" in c
    assert "G = 0.112" in c and "not resolved" in c and "the simulation used G = 0" in c


def test_json_silences_progress_for_that_command_only():
    # a --json run must not leave the process quiet: the next command (here a progress line) still reports
    import io

    from grainmech.runtime import progress
    from grainmech.runtime.cli import main

    assert not progress.is_quiet()
    assert main(["identify", "--assembly", "A", "--tensors", "C_M", "--json"]) == 0
    assert not progress.is_quiet()
    log = io.StringIO()
    progress.message("wrote x", stream=log)           # a result line: written unless quiet
    assert log.getvalue() == "wrote x\n"
