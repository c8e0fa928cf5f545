"""`grainmech dispersion` samples the cell's first Brillouin zone unless --kmax says otherwise, and warns
when a requested range passes it in every direction (beyond the zone a cell's branches are folded).

References, by hand: the zone of a rectangular cell Lx x Ly is |k1| <= pi/Lx, |k2| <= pi/Ly (so along 45 deg
in a square cell its corner, at pi sqrt 2 / L); the zone of the triangular lattice of spacing a is a regular
hexagon whose faces are pi / a / cos(30 deg) = 2 pi / (sqrt 3 a) from the origin, its corners 4 pi / (3 a).
"""

from __future__ import annotations

import numpy as np
import pytest

from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary


def test_zone_boundary_of_rectangular_and_triangular_lattices_by_hand():
    b = reciprocal(np.diag([2.0, 3.0]))
    assert zone_boundary(b, (1, 0)) == pytest.approx(np.pi / 2.0, rel=1e-14)
    assert zone_boundary(b, (0, 1)) == pytest.approx(np.pi / 3.0, rel=1e-14)
    assert zone_boundary(reciprocal(np.eye(2) * 1.5), (1, 1)) == pytest.approx(np.pi * np.sqrt(2) / 1.5, rel=1e-14)
    a = 1.3
    tri = np.array([[a, a / 2], [0.0, a * np.sqrt(3) / 2]])          # columns: the primitive vectors
    bt = reciprocal(tri)
    # along a primitive vector the zone ends at a corner, perpendicular to it at a face
    assert zone_boundary(bt, (1, 0)) == pytest.approx(4 * np.pi / (3 * a), rel=1e-13)
    assert zone_boundary(bt, (0, 1)) == pytest.approx(2 * np.pi / (np.sqrt(3) * a), rel=1e-13)


def test_the_study_samples_the_zone_by_default_and_warns_when_asked_past_it():
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.mechanics.wave_models import study

    asm = paper_assembly("B")
    Lx, Ly = np.diag(asm.cell)                                      # B's cell is rectangular (Figure 3)
    r = study(asm, k_n=17.5, k_s=8.75, n_k=4, directions_deg=(0.0, 90.0), models=("cauchy",))
    (e0, e90) = r["directions"]
    assert e0["k_max"] == pytest.approx(np.pi / Lx, rel=1e-12) and e90["k_max"] == pytest.approx(np.pi / Ly, rel=1e-12)
    assert max(e0["k"]) == pytest.approx(np.pi / Lx, rel=1e-12) and r["warnings"] == []
    past = study(asm, k_n=17.5, k_s=8.75, n_k=4, directions_deg=(0.0, 90.0), models=("cauchy",), k_max=10.0)
    assert len(past["warnings"]) == 1 and "folded" in past["warnings"][0]
    inside = study(asm, k_n=17.5, k_s=8.75, n_k=4, directions_deg=(0.0,), models=("cauchy",), k_max=0.5)
    assert inside["warnings"] == [] and max(inside["directions"][0]["k"]) == pytest.approx(0.5)


def test_a_scene_samples_the_zone_by_default_too(tmp_path):
    # [dispersion] k_max = 0 is the same rule as the command line's: B's rectangular cell, by hand pi/Lx, pi/Ly
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.scenes import scene as sc

    p = tmp_path / "w.toml"
    p.write_text('name = "w"\n[assembly]\nbuilder = "paper"\nname = "B"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
                 '[tensors]\nwanted = ["C_M"]\n[dispersion]\ndirections = [0.0, 90.0]\nn_k = 3\nbranches = 2\n'
                 'long_wave = false\n[output]\ndir = "out"\n', encoding="utf-8")
    res = sc.run_scene(sc.load_scene(p))
    Lx, Ly = np.diag(paper_assembly("B").cell)
    d0, d90 = res["dispersion"]["directions"]
    assert d0["k_max_mm"] == pytest.approx(np.pi / Lx, rel=1e-12) and max(d0["k_mm"]) == pytest.approx(np.pi / Lx)
    assert d90["k_max_mm"] == pytest.approx(np.pi / Ly, rel=1e-12)
    assert res["dispersion"]["k_max_mm"] is None and "Brillouin" in res["dispersion"]["k_max_rule"]
