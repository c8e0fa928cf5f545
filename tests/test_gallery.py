"""Every gallery example (examples/plot_*.py) runs and ends in a figure.

Each example checks its own key number with an assert against a value obtained independently of
the code it shows: Table 1 of the paper (``plot_04``), ``scipy.integrate.quad`` of eqs. (29) and
(31a) (``plot_01``, ``plot_03``), the hand values of eq. (35) and the trapezoid rule (``plot_02``),
the static Christoffel speeds against the Bloch eigenvalues (``plot_05``), the FCC hand derivation
(``plot_06``), a recomputation of every member and ``scipy.stats.t`` (``plot_07``), the central-spring
lattice's inertia lengths expanded by hand (``plot_08``), its closed-form frequencies (``plot_09``). So running an
example here is a test of what it shows. The documentation build runs the same scripts
(sphinx-gallery); ``test_docs_build_without_warnings`` builds the site with ``-W``.
"""

from __future__ import annotations

import runpy
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("plot_*.py"))
#: examples that take more than about 20 s on 2 shared cores (CONTRIBUTING.md: the default suite stays fast)
SLOW: set[str] = set()


def test_there_is_an_example_per_use_case():
    # the use cases of the documentation's gallery, one script each
    topics = ("derive", "generated", "appendix", "identify", "dispersion", "3d", "ensemble")
    names = [p.stem for p in EXAMPLES]
    for topic in topics:
        assert any(topic in n for n in names), topic


@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem, marks=[pytest.mark.slow] if p.name in SLOW else [])
                                  for p in EXAMPLES])
def test_example_runs_and_ends_in_a_figure(path, tmp_path, monkeypatch):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    plt.close("all")
    with warnings.catch_warnings():
        # plt.show() under Agg says that it cannot show: the figure is what the test looks at
        warnings.filterwarnings("ignore", message=".*non-interactive.*", category=UserWarning)
        runpy.run_path(str(path), run_name="__main__")
    try:
        numbers = plt.get_fignums()
        assert numbers, f"{path.name} ends without a figure"
        fig = plt.figure(numbers[-1])
        assert any(ax.has_data() for ax in fig.axes), f"{path.name}: its last figure is empty"
        fig.savefig(tmp_path / "figure.png")
        assert (tmp_path / "figure.png").stat().st_size > 0
    finally:
        plt.close("all")
    # an example writes nothing into the folder it runs in (temporary folders only)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figure.png"]


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("sphinx_gallery")
    pytest.importorskip("myst_parser")
    out = tmp_path / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           "-d", str(tmp_path / "doctrees"), str(ROOT / "docs" / "site"), str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=3600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    for page in ("index.html", "api.html", "auto_examples/index.html"):
        assert (out / page).is_file(), page
    assert len(list((out / "auto_examples").glob("plot_*.html"))) == len(EXAMPLES)
