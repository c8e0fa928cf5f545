"""Packaging: one import namespace, and the wheel works for a new user outside the checkout.

References: the layout of the repository itself (every package folder must be in the wheel, under
``grainmech``), and the commands of the README's Quickstart run from a fresh virtual environment.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_package_folder_installs_under_the_grainmech_namespace():
    cfg = _pyproject()["tool"]["setuptools"]
    packages, dirs = set(cfg["packages"]), cfg["package-dir"]
    assert all(p == "grainmech" or p.startswith("grainmech.") for p in packages)
    assert set(dirs) == {"grainmech", "grainmech.derive", "grainmech.generated", "grainmech.runtime"}
    # every folder of the checkout that holds an __init__.py (or package data) is a listed package
    found = set()
    for top, name in (("grainmech", "grainmech"), ("derive", "grainmech.derive"),
                      ("generated", "grainmech.generated"), ("runtime", "grainmech.runtime")):
        assert dirs[name] == top
        for init in (ROOT / top).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / top)
            found.add(".".join((name,) + rel.parts))
    assert found <= packages, sorted(found - packages)
    data = cfg["package-data"]
    for pkg, folder, pattern in (("grainmech.derive.data", "derive/data", "*.csv"),
                                 ("grainmech.derive.data", "derive/data", "*.txt"),
                                 ("grainmech.derive.templates", "derive/templates", "*.tmpl.py"),
                                 ("grainmech.runtime.scenes.examples", "runtime/scenes/examples", "*.toml")):
        assert pkg in packages and pattern in data[pkg], (pkg, pattern)
        assert list((ROOT / folder).glob(pattern)), folder


def _run(cmd, cwd, env=None, timeout=900):
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env, timeout=timeout)
    assert proc.returncode == 0, (cmd, proc.stdout[-2000:], proc.stderr[-2000:])
    return proc


@pytest.mark.slow
def test_the_wheel_in_a_fresh_venv_runs_the_quickstart_outside_the_checkout(tmp_path):
    # pip as configured on this machine (its index); no network is needed where the index is local
    # built from a copy of the checkout: setuptools writes build/ and *.egg-info into the tree it builds
    import shutil

    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", "build", "*.egg-info", "__pycache__",
                                                             ".pytest_cache", "bench-results", "reproduction"))
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(src), "-w", str(wheels)], cwd=tmp_path)
    (wheel,) = list(wheels.glob("grainmech-*.whl"))
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], cwd=tmp_path)
    py = venv / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "-q", str(wheel)], cwd=tmp_path, timeout=1800)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    # one namespace: nothing generic at the top of site-packages
    site = Path(_run([str(py), "-c", "import grainmech, os; print(os.path.dirname(os.path.dirname(grainmech.__file__)))"],
                     cwd=outside, env=env).stdout.strip())
    assert (site / "grainmech" / "derive" / "data" / "paper_tables.csv").is_file()
    assert not any((site / name).exists() for name in ("derive", "generated", "runtime"))
    helptext = _run([str(py), "-m", "grainmech", "--help"], cwd=outside, env=env).stdout
    assert "reproduce" in helptext and "check-appendix" in helptext
    _run([str(py), "-c", "from grainmech.generated.closed_forms_2d import C_M; print(C_M(17.5, 8.75, 0.0, 1.0, 1.0))"],
         cwd=outside, env=env)
    grainmech = venv / "bin" / "grainmech"
    old = os.umask(0o022)
    try:
        proc = _run([str(grainmech), "reproduce", "--quick"], cwd=outside, env=env)
    finally:
        os.umask(old)
    report = outside / "reproduction"
    assert (report / "report.md").is_file() and (report / "claims.md").is_file()
    assert stat.S_IMODE(report.stat().st_mode) == 0o755
    assert stat.S_IMODE((report / "report.json").stat().st_mode) == 0o644
    assert "wrote" in proc.stderr
    # derive --check: outside a checkout it checks (and names) the installed package; inside this
    # checkout it checks the checkout, although another copy is installed
    out = _run([str(grainmech), "derive", "--check"], cwd=outside, env=env).stdout
    assert "not inside a grainmech checkout" in out and str(site / "grainmech" / "generated") in out
    inside = _run([str(grainmech), "derive", "--check"], cwd=ROOT / "docs", env=env).stdout
    assert f"checking the checkout {ROOT}" in inside and f"checking {ROOT / 'generated'}" in inside
