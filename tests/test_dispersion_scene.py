"""The [dispersion] section of scene files: validation, the plan (skipped unless asked for), the run
against the closed-form dispersion of the monatomic hexagonal lattice, the rendered outputs."""

import json

import numpy as np
import pytest

from grainmech.errors import InputError
from helpers import hexagonal_closed_form
from grainmech.runtime.scenes import scene as sc

KN = 17.5
RHO = 2650.0
SQ3 = np.sqrt(3.0)

BASE = """
name = "hex"
[assembly]
builder = "hexagonal"
nx = 1
ny = 2
[contacts]
k_n = 17.5
k_s = 0.0
[tensors]
wanted = ["C_M"]
[average]
vrh = false
[output]
dir = "out"
formats = ["json", "md", "csv"]
"""


def _parse(tmp_path, extra: str):
    p = tmp_path / "hex.toml"
    p.write_text(BASE + extra)
    return sc.load_scene(p)


def test_dispersion_is_skipped_in_the_plan_unless_asked_for(tmp_path):
    steps = {s.name: s for s in sc.plan(_parse(tmp_path, ""))}
    assert steps["dispersion (Bloch waves)"].status == "skip"
    assert "no [dispersion] section" in steps["dispersion (Bloch waves)"].reason
    steps = {s.name: s for s in sc.plan(_parse(tmp_path, "[dispersion]\ndirections = [0.0]\nn_k = 3\n"))}
    assert steps["dispersion (Bloch waves)"].status == "run"
    assert "at 3 wave vectors" in steps["dispersion (Bloch waves)"].reason
    assert steps["long-wave expansion"].status == "run"
    steps = {s.name: s for s in sc.plan(_parse(tmp_path, "[dispersion]\nenabled = false\n"))}
    assert steps["dispersion (Bloch waves)"].status == "skip"


@pytest.mark.parametrize("extra, match", [
    ("[dispersion]\nrho = -1.0\n", r"\[dispersion\] rho: expected a positive grain density"),
    ("[dispersion]\nn_k = 1\n", r"\[dispersion\] n_k: expected an integer >= 2"),
    ("[dispersion]\nk_max = -2.0\n", r"\[dispersion\] k_max: expected k_max >= 0"),
    ("[dispersion]\ndirections = []\n", r"\[dispersion\] directions: expected a non-empty array"),
    ("[dispersion]\ndirections = ['x']\n", r"\[dispersion\] directions: expected a number"),
    ("[dispersion]\nbranch = 3\n", r"\[dispersion\]"),
    ("[dispersion]\nbranches = 0\n", r"\[dispersion\] branches: expected an integer >= 1"),
])
def test_bad_dispersion_section_is_a_clear_error(tmp_path, extra, match):
    with pytest.raises(InputError, match=match):
        _parse(tmp_path, extra)


def test_dispersion_needs_an_assembly(tmp_path):
    p = tmp_path / "cf.toml"
    p.write_text('[contacts]\nk_n = 1.0\nk_s = 0.5\n[fabric]\nl = 1.0\nN_p = 1.0\n[dispersion]\nn_k = 3\n')
    with pytest.raises(InputError, match=r"\[dispersion\].*no \[assembly\]"):
        sc.load_scene(p)


def test_scene_dispersion_matches_the_hexagonal_closed_form(tmp_path):
    """Central springs on the 2-grain cell of the hexagonal lattice (rotations dropped): the branches are
    the closed form at k and at the folded k + b2, b2 = (0, 2 pi / sqrt 3) (d = 1 mm)."""
    s = _parse(tmp_path, "[dispersion]\ndirections = [0.0, 90.0]\nk_max = 2.0\nn_k = 5\nbranches = 4\n")
    r = sc.run_scene(s)
    m = RHO * 1e-15 * np.pi * 0.25          # kN s^2/mm: R = 0.5 mm, t = 1 mm
    b2 = np.array([0.0, 2 * np.pi / SQ3])
    for d in r["dispersion"]["directions"]:
        t = np.deg2rad(d["direction_deg"])
        for kk, om in zip(d["k_mm"], d["omega_rad_s"]):
            kv = kk * np.array([np.cos(t), np.sin(t)])
            ref = np.sort(np.concatenate([hexagonal_closed_form(kv, KN, m), hexagonal_closed_form(kv + b2, KN, m)]))
            np.testing.assert_allclose(np.square(om), ref, rtol=1e-12, atol=1e-12 * ref.max())
        np.testing.assert_allclose(d["k_mm"], np.linspace(0.0, 2.0, 5), rtol=0, atol=1e-15)
    # long waves: c = rho_bar omega^2/k^2 as k -> 0 of the closed form, 1 - cos x ~ x^2/2:
    # eigenvalues of sum_b k_n (e.n_b)^2 n_b n_b per grain area sqrt(3)/2 mm^2 (t = 1 mm)
    lw = r["dispersion"]["long_wave"]
    area = SQ3 / 2.0
    bonds = [np.array([np.cos(a), np.sin(a)]) for a in (0.0, np.pi / 3, 2 * np.pi / 3)]
    for e, c in zip((np.array([1.0, 0.0]), np.array([0.0, 1.0])), lw["c"]):
        D2 = sum(KN * (e @ n) ** 2 * np.outer(n, n) for n in bonds)
        np.testing.assert_allclose(c, np.linalg.eigvalsh(D2) / area, rtol=1e-10)
    steps = {x["name"]: x for x in r["plan"]}
    assert steps["dispersion (Bloch waves)"]["seconds"] is not None
    out = s.output.dir
    doc = json.loads((out / "results.json").read_text())
    assert doc["dispersion"]["units"]["omega"] == "rad/s"
    md = (out / "results.md").read_text()
    assert "## Dispersion (Bloch waves" in md and "| direction (deg) | c (GPa) | d (kN) |" in md
    csv = (out / "results.csv").read_text().splitlines()
    assert sum(line.startswith("dispersion,") for line in csv) == 2 * 5 * 4
    assert sum(line.startswith("long_wave,") for line in csv) == 2 * 2 * 2


def test_scene_continua_beside_the_branches(tmp_path):
    """[dispersion] models: each model's stable flag and validity per direction, in the plan, JSON, md and csv;
    the Cauchy model's 1 % wavelength on the central-spring lattice is where its branch leaves the closed form by
    1 % (bracketed by the sampled |k| by hand)."""
    s = _parse(tmp_path, "[dispersion]\ndirections = [0.0]\nn_k = 16\nbranches = 4\nmodels = [\"cauchy\", \"cosserat\"]\n")
    steps = {x.name: x for x in sc.plan(s)}
    assert steps["continua beside the branches"].status == "run"
    r = sc.run_scene(s)
    cont = r["dispersion"]["continua"]["models"]
    assert cont["cosserat"][0]["validity"] is None and "no rotations" in cont["cosserat"][0]["refused"]
    (row,) = cont["cauchy"]
    assert row["stable"] is True
    # by hand: along x1 the Cauchy branches are omega = k sqrt(eig(sum_b k_n (n_b.e1)^2 n_b n_b) / m) (the k -> 0
    # limit of the closed form, grain area sqrt(3)/2 mm^2 cancelling), the discrete ones the closed form; the 1 %
    # wavelength is the last sampled |k| before the first relative error above 1 %
    m = RHO * 1e-15 * np.pi * 0.25
    k = np.array(r["dispersion"]["directions"][0]["k_mm"])[1:]
    bonds = [np.array([np.cos(a), np.sin(a)]) for a in (0.0, np.pi / 3, 2 * np.pi / 3)]
    speeds = np.sqrt(np.linalg.eigvalsh(sum(KN * n[0] ** 2 * np.outer(n, n) for n in bonds)) / m)
    disc = np.sqrt(np.sort(np.stack([hexagonal_closed_form(np.array([kk, 0.0]), KN, m) for kk in k]), axis=1))
    err = np.max(np.abs(speeds * k[:, None] - disc) / disc, axis=1)
    first_bad = np.flatnonzero(err > 0.01)[0]
    assert np.all(np.abs(err - 0.01) > 1e-3)      # no sampled |k| sits at the cut-off: the comparison is exact
    assert row["validity"][0]["k_per_mm"] == pytest.approx(k[first_bad - 1], rel=1e-12)
    out = s.output.dir
    assert "Continua beside the branches" in (out / "results.md").read_text()
    assert sum(line.startswith("continua,") for line in (out / "results.csv").read_text().splitlines()) == 2


def test_scene_models_are_validated(tmp_path):
    with pytest.raises(InputError, match=r"\[dispersion\] models: unknown model 'relaxed'"):
        _parse(tmp_path, '[dispersion]\nmodels = ["relaxed"]\n')
    with pytest.raises(InputError, match=r"\[dispersion\] models: a model is named twice"):
        _parse(tmp_path, '[dispersion]\nmodels = ["cauchy", "cauchy"]\n')
    with pytest.raises(InputError, match=r"\[dispersion\] models: expected an array"):
        _parse(tmp_path, '[dispersion]\nmodels = "cauchy"\n')
