"""grainmech plot-assembly on sphere assemblies: a 3-D scatter with the contact network (optional matplotlib)."""

import subprocess
import sys

import numpy as np
import pytest

from grainmech.runtime.assembly.lattices import fcc


def test_plot_assembly_3d_draws_every_sphere_contact_and_cell_edge():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from grainmech.runtime.report.drawing import plot_assembly

    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    # 4 spheres, 12 contacts each: 24 contacts, of which the 6 between the 4 sites of the cell (each pair touches once
    # inside it) do not cross the cell edge and the other 18 do
    asm = fcc(1, 1, 1)
    plot_assembly(asm, ax)
    fig.canvas.draw()             # the 3-D collections hold their projected segments once drawn
    (points,) = ax.collections[:1]
    assert len(points.get_offsets()) == 4
    contact_lines, cell_lines = ax.collections[1], ax.collections[2]
    assert len(contact_lines.get_segments()) == 24 + 18      # each crossing contact drawn from both ends
    assert len(cell_lines.get_segments()) == 12
    assert "4 spheres, 24 contacts" in ax.get_title()
    plt.close(fig)


def test_plot_assembly_cli_writes_a_png_of_a_3d_spec(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "bcc.png"
    proc = subprocess.run([sys.executable, "-m", "grainmech", "plot-assembly", "bcc:2:2:2", "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
