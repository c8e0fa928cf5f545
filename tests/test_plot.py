"""grainmech plot-assembly: draws Figures 3-4 style pictures (optional matplotlib extra)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_plot_assembly_writes_a_png(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "b.png"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "grainmech", "plot-assembly", "B", "--out", str(out)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert not list(tmp_path.glob("*.tmp*")), "no temporary file left behind"


def test_plot_assembly_rejects_an_unknown_spec(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "grainmech", "plot-assembly", "nonsense:1", "--out",
                           str(tmp_path / "x.png")], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert proc.returncode != 0
    assert "nonsense" in proc.stderr
    assert not (tmp_path / "x.png").exists()
