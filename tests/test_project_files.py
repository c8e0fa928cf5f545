"""The project's files speak of the project: no path of one machine, no notes about how the work was done.

The expected value is the rule of CONTRIBUTING.md itself: no committed text names an absolute path
outside the repository, or speaks of how the work on it was organised.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# written in pieces so that this file does not contain them
FORBIDDEN = ("/" + "work/", "/" + "tmp/", "sess" + "ion", "HELPERS" + ".md", "/" + "root/", "/" + "home/")


def _files():
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, timeout=60, check=True)
        names = [ROOT / x for x in out.stdout.splitlines()]
    except (OSError, subprocess.CalledProcessError):
        names = [p for p in ROOT.rglob("*") if p.is_file() and ".git" not in p.parts]
    return [p for p in names if p.is_file() and p.suffix not in (".png", ".npz")]


def test_no_file_names_a_path_outside_the_project():
    bad = []
    for p in _files():
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for word in FORBIDDEN:
            if word.lower() in text.lower():
                bad.append(f"{p.relative_to(ROOT)}: {word!r}")
    assert not bad, bad


def test_contributing_explains_tests_regeneration_checks_and_benchmarks():
    text = (ROOT / "CONTRIBUTING.md").read_text()
    for command in ("python -m pytest -q", "-m slow", "python -m grainmech derive", "derive --check",
                    "grainmech bench"):
        assert command in text, command
    assert "independently" in text and "Layout rules" in text
