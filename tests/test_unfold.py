"""The unfolded acoustic branches (runtime/mechanics/unfold.py) against the one-grain lattice's closed form, the
supercell of a cell, and hand-made levels.

Expected values: the central-spring hexagonal lattice's dynamical matrix written here from its six bonds
(``D(k) = K_n sum_b (1 - cos k.l_b) n_b n_b^T``, one grain per cell, ``omega^2`` its eigenvalues over the grain's
mass); a cell and its supercell carry the same plane wave (the supercell's spectrum at ``k`` holds the cell's at
``k`` and at ``k`` plus the supercell's reciprocal vectors, on which the plane wave has no weight).
"""

from __future__ import annotations

import numpy as np
import pytest

from grainmech.runtime.assembly import hexagonal, paper_assembly
from grainmech.runtime.assembly.builders import tile
from grainmech.runtime.mechanics import unfold
from grainmech.runtime.mechanics.dispersion import bloch_system

K_N = 17.5
EPS = np.finfo(float).eps


def lattice_omega2(k: np.ndarray, k_n: float, mass: float, d: float = 1.0) -> np.ndarray:
    """``[m, 2]`` ascending: the one-grain hexagonal lattice with central springs, by its six bonds."""
    t = np.deg2rad(60.0 * np.arange(6))
    n = np.stack([np.cos(t), np.sin(t)], axis=1)
    phase = 1.0 - np.cos(d * k @ n.T)                                       # [m, 6]
    D = k_n * np.einsum("mb,bi,bj->mij", phase, n, n)
    return np.linalg.eigvalsh(D) / mass


def lines(angles_deg, k_max: float, n: int) -> np.ndarray:
    k = np.linspace(k_max / n, k_max, n)
    return np.concatenate([k[:, None] * np.array([np.cos(np.deg2rad(a)), np.sin(np.deg2rad(a))]) for a in angles_deg])


def test_the_two_grain_cell_unfolds_to_the_one_grain_lattice():
    """Assembly A's 2-grain cell with central springs, through its zone boundary (pi/d along x1) to k d = pi: one
    mode (one level at the fold, where k and k - G carry the lattice branch twice) holds the whole plane wave, at
    the lattice's frequency."""
    bs = bloch_system(hexagonal(1, 2), k_n=K_N, k_s=0.0)
    kv = lines((0.0, 30.0, 45.0, 90.0), np.pi, 24)
    r = unfold.unfolded_branches(bs, kv, np.eye(2))
    mass = float(bs.mass[bs.kind == 0][0])
    exact = lattice_omega2(kv, K_N, mass)
    lam_max = 2 * 3 * K_N / mass * 2          # Gershgorin bound of M^-1/2 K M^-1/2 on the 2-grain cell
    bound = 64 * 4 * EPS * lam_max            # eigh's error of an eigenvalue of a 4 x 4 Hermitian matrix
    # the probes x1, x2 need not be the branches' polarisations: where a probe has a dominant mode, its frequency
    # is one of the lattice's two
    got = r["omega"] ** 2
    dist = np.min(np.abs(got[:, :, None] - exact[:, None, :]), axis=2)
    assert np.isfinite(got).any(axis=0).all()
    assert np.max(dist[np.isfinite(got)]) <= bound
    # along the polarisations of the lattice's branches the weight is the whole plane wave
    for a in (0.0, 30.0, 90.0):              # mirror lines: longitudinal and transverse are exact polarisations
        n = np.array([np.cos(np.deg2rad(a)), np.sin(np.deg2rad(a))])
        kl = lines((a,), np.pi, 24)
        ra = unfold.unfolded_branches(bs, kl, np.array([[-n[1], n[0]], n]))
        assert ra["end_k"] == [None, None]
        np.testing.assert_allclose(ra["weight"], 1.0, rtol=0, atol=64 * 4 * EPS)
        ex = lattice_omega2(kl, K_N, mass)
        got_a = ra["omega"] ** 2
        # the transverse probe's frequency is one of the two lattice branches, the longitudinal one the other
        assert np.max(np.abs(np.sort(got_a, axis=1) - ex)) <= bound


def test_a_supercell_unfolds_to_its_cells_branches():
    """B and its 2 x 1 and 1 x 2 supercells: the same dominant frequency and weight for every probe at every k, up
    to the round-off of the larger eigen-decomposition."""
    asm = paper_assembly("B")
    kv = lines((0.0, 40.0, 90.0), 2.5, 9)
    probes = np.array([[1.0, 0.0], [0.0, 1.0], [np.cos(0.4), np.sin(0.4)]])
    ref = unfold.unfolded_branches(bloch_system(asm, k_n=K_N, k_s=8.75), kv, probes)
    for nx, ny in ((2, 1), (1, 2)):
        bs = bloch_system(tile(asm, nx, ny), k_n=K_N, k_s=8.75)
        got = unfold.unfolded_branches(bs, kv, probes)
        s = 1.0 / np.sqrt(bs.mass)
        spectra = np.array([np.linalg.eigvalsh(bs.K(k).toarray() * s[:, None] * s[None, :]) for k in kv])
        lam_max = float(spectra.max())
        n = bs.n_dofs
        err = 64 * n * EPS * lam_max                  # eigh's error of an eigenvalue of an n x n Hermitian matrix
        gaps = np.diff(spectra, axis=1)
        gap = float(gaps[gaps > 1e3 * err].min())     # the smallest split between distinct levels
        np.testing.assert_array_equal(np.isfinite(ref["omega"]), np.isfinite(got["omega"]))
        both = np.isfinite(ref["omega"])
        assert np.max(np.abs(got["omega"][both] ** 2 - ref["omega"][both] ** 2)) <= err
        # a weight |v^H M q|^2 moves by at most twice the eigenvector's error, err / gap (Davis-Kahan)
        assert np.max(np.abs(got["weight"] - ref["weight"])) <= 2 * err / gap
        assert got["end_k"] == ref["end_k"]


def test_the_probes_are_unit_plane_waves():
    """q^T M q = 1 for any unit polarisation: sum_a m_a |e|^2 / sum_a m_a (no weight on the rotations)."""
    bs = bloch_system(paper_assembly("C"), k_n=K_N, k_s=8.75)
    e = np.array([[1.0, 0.0], [0.6, 0.8]])
    q = unfold.probes(bs, e)
    np.testing.assert_allclose(np.einsum("ip,i,ip->p", q, bs.mass, q), 1.0, rtol=0, atol=8 * bs.n_dofs * EPS)
    assert np.all(q[bs.kind >= 2] == 0.0)
    # 0.6 / sqrt(total) over 1 / sqrt(total): two roundings of one division each
    np.testing.assert_allclose(q[bs.kind == 0, 1] / q[bs.kind == 0, 0], 0.6, rtol=4 * EPS, atol=0)


def test_level_sums_by_hand():
    lam = np.array([0.0, 1.0, 1.0 + 1e-14, 2.0, 3.0, 3.0])
    w = np.array([[0.1], [0.2], [0.3], [0.05], [0.15], [0.2]])
    np.testing.assert_array_equal(unfold.level_sums(lam, w, 1e-12)[:, 0], [0.1, 0.5, 0.5, 0.05, 0.35, 0.35])
    # a split above the tolerance keeps the modes apart
    np.testing.assert_array_equal(unfold.level_sums(lam, w, 1e-15)[:, 0], [0.1, 0.2, 0.3, 0.05, 0.35, 0.35])


def test_the_branch_ends_where_no_mode_holds_half_the_plane_wave():
    """B along x2: ``end_k`` is the first |k| whose largest weight is at most DOMINANT, and omega is NaN from the
    first such k on exactly where the weight is at most DOMINANT."""
    bs = bloch_system(paper_assembly("B"), k_n=K_N, k_s=8.75)
    kv = lines((90.0,), np.pi, 48)
    r = unfold.unfolded_branches(bs, kv, np.eye(2))
    for b in range(2):
        w = r["weight"][:, b]
        lost = ~(w > unfold.DOMINANT)
        assert lost.any()                                       # B's vacancies open gaps: its branches end
        assert r["end_k"][b] == pytest.approx(float(np.linalg.norm(kv[np.argmax(lost)])), rel=0, abs=0)
        np.testing.assert_array_equal(np.isnan(r["omega"][:, b]), lost)


def test_study_unfolded_on_the_lattice_matches_the_closed_form_and_never_ends():
    r = unfold.study_unfolded(hexagonal(1, 2), k_n=K_N, k_s=0.0, directions_deg=(0.0, 90.0), n_k=40)
    assert [e["end_k"] for e in r["directions"]] == [[None, None], [None, None]]
    bs = bloch_system(hexagonal(1, 2), k_n=K_N, k_s=0.0)
    mass = float(bs.mass[bs.kind == 0][0])
    for e in r["directions"]:
        kv = np.asarray(e["k"])[:, None] * np.array([np.cos(np.deg2rad(e["angle_deg"])), np.sin(np.deg2rad(e["angle_deg"]))])
        exact = lattice_omega2(kv, K_N, mass)
        assert np.min(e["weight"]) > unfold.DOMINANT
        got = np.sort(np.asarray(e["omega_max_weight"]) ** 2, axis=1)
        assert np.max(np.abs(got - exact)) <= 64 * 4 * EPS * (12 * K_N / mass)
        for m in unfold.MODELS:
            assert not any(v["limited_by_end"] for v in e["models"][m]["validity"])
        # k_max is the wavelength 2 d: k d = pi
        assert e["k"][-1] == pytest.approx(np.pi, rel=1e-15)


def test_a_range_that_reaches_a_branch_end_says_so():
    """At a tolerance of 100 % no model misses before B's branches end along x2, so every range stops at the last
    |k| before the first end."""
    r = unfold.study_unfolded(paper_assembly("B"), k_n=K_N, k_s=8.75, directions_deg=(90.0,), n_k=48,
                              tolerances=(1.0,))
    e = r["directions"][0]
    k = np.asarray(e["k"])
    first_end = min(x for x in e["end_k"] if x is not None)
    last = k[k < first_end][-1]
    for m in unfold.MODELS:
        v = e["models"][m]["validity"][0]
        assert v["limited_by_end"] is True
        assert v["k_per_mm"] == last


@pytest.mark.parametrize("kv, match", [
    (np.zeros((1, 2)), "nonzero"),
    (np.array([[1.0, np.inf]]), "finite"),
    (np.ones((2, 3)), r"\[m, 2\]"),
    (np.ones((0, 2)), "m >= 1"),
])
def test_bad_wave_vectors_are_refused(kv, match):
    bs = bloch_system(hexagonal(1, 2), k_n=K_N, k_s=0.0)
    with pytest.raises(ValueError, match=match):
        unfold.unfolded_branches(bs, kv, np.eye(2))


@pytest.mark.parametrize("kwargs, match", [
    ({"min_wavelength_d": 1.5}, "min_wavelength_d must be a number >= 2"),
    ({"min_wavelength_d": float("nan")}, "min_wavelength_d must be a number >= 2"),
    ({"n_k": 1}, "n_k must be an integer in 2..4096"),
    ({"n_k": 2.5}, "n_k must be an integer in 2..4096"),
])
def test_bad_study_arguments_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        unfold.study_unfolded(hexagonal(1, 2), k_n=K_N, k_s=0.0, **kwargs)


def test_the_conventional_fcc_cell_unfolds_to_the_primitive_lattice():
    """fcc:1:1:1 (four spheres in the cubic cell) with central springs, along the cube's three axes to k d = pi:
    the plane wave of each long-wave polarisation sits on one level, at the primitive one-sphere fcc lattice's
    frequencies (tests/test_dispersion_3d.py's closed form over its 12 bonds)."""
    from test_dispersion_3d import fcc_closed_form

    from grainmech.runtime.assembly.spec import from_spec

    asm = from_spec("fcc:1:1:1")
    r = unfold.study_unfolded(asm, k_n=K_N, k_s=0.0, directions=((1, 0, 0), (1, 1, 0), (1, 1, 1)), n_k=25)
    bs = bloch_system(asm, k_n=K_N, k_s=0.0)
    mass = float(bs.mass[0])
    for e in r["directions"]:
        assert e["end_k"] == [None, None, None]
        n = np.asarray(e["direction"]) / np.linalg.norm(e["direction"])
        kv = np.asarray(e["k"])[:, None] * n
        exact = np.array([fcc_closed_form(k, K_N, mass) for k in kv])
        got = np.sort(np.asarray(e["omega_max_weight"]) ** 2, axis=1)
        lam_max = 2 * 12 * K_N / mass                      # Gershgorin: 12 bonds, each at most 2 K_n / m
        assert np.max(np.abs(got - exact)) <= 64 * bs.n_dofs * EPS * lam_max
        np.testing.assert_allclose(e["weight"], 1.0, rtol=0, atol=64 * bs.n_dofs * EPS)
        for m in unfold.MODELS:
            assert len(e["models"][m]["omega"][0]) == 3


def test_sphere_options_and_large_cells_are_refused():
    from grainmech.runtime.assembly.spec import from_spec

    with pytest.raises(ValueError, match="k_ns must be 0 for spheres"):
        unfold.study_unfolded(from_spec("sc:1:1:1"), k_n=K_N, k_s=8.75, k_ns=1.0)
    with pytest.raises(ValueError, match="a finite nonzero vector of three components"):
        unfold.study_unfolded(from_spec("sc:1:1:1"), k_n=K_N, k_s=8.75, directions=((0, 0, 0),))
    with pytest.raises(ValueError, match="G_t"):
        unfold.study_unfolded(hexagonal(1, 2), k_n=K_N, k_s=8.75, G_t=1.0)
    with pytest.raises(ValueError, match="spectral functions"):
        unfold.study_unfolded(hexagonal(16, 14), k_n=K_N, k_s=8.75)     # 224 grains, 672 DOFs


def test_the_documented_table_is_the_recorded_one():
    """docs/dispersion.md "Through the fold" quotes docs/bench/unfolded_validity.json (tools/unfolded_validity.py):
    per case the models' ranges (3 significant digits), the ratio and the branch ends stand in its row."""
    from pathlib import Path

    from grainmech import strict_json

    root = Path(__file__).resolve().parents[1]
    rec = strict_json.loads((root / "docs/bench/unfolded_validity.json").read_text(encoding="utf-8"))
    page = (root / "docs/dispersion.md").read_text(encoding="utf-8")
    section = page[page.index("**Through the fold: the unfolded branches**"):page.index("**In the reproduction.**")]
    rows = {r.split("|")[1].strip(): r for r in section.splitlines() if r.startswith("| ") and not r.startswith("| assembly")}
    g = lambda x: f"{x:.3g}"                                                   # noqa: E731
    assert set(rows) == {c["assembly"] for c in rec["cases"]}
    for c in rec["cases"]:
        row = rows[c["assembly"]]
        for m in unfold.MODELS:
            for tol in ("1%", "5%"):
                lo, hi = (min(v), max(v)) if (v := [e["models"][m][0 if tol == "1%" else 1]["wavelength_in_diameters"]
                                                     for e in c["directions"]]) else (None, None)
                assert (f"{g(lo)}-{g(hi)} d" if g(lo) != g(hi) else f"{g(lo)} d") in row
        ratio = [e["models"]["cauchy"][0]["wavelength_in_diameters"]
                 / e["models"]["inertia_gradient_longwave"][0]["wavelength_in_diameters"] for e in c["directions"]]
        assert f"| {min(ratio):.2f}-{max(ratio):.2f} |" in row
        ends = [x for e in c["directions"] for x in e["end_wavelength_d"] if x is not None]
        assert ("never" in row) if not ends else (f"{g(min(ends))}" in row and f"{g(max(ends))}" in row)


def test_the_command_line_prints_the_lattices_unfolded_branches_as_strict_json(capsys):
    """``grainmech dispersion --unfold --json`` on the central-spring lattice: the branches are the one-grain
    lattice's closed form at every |k| to k d = pi, and no branch ends."""
    import json

    from grainmech.runtime import cli

    assert cli.main(["dispersion", "--assembly", "hexagonal:1:2", "--ks", "0", "--unfold", "--direction", "90",
                     "--nk", "9", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    (e,) = doc["directions"]
    k = np.asarray(e["k"])
    np.testing.assert_allclose(k, np.pi * np.arange(1, 9) / 8, rtol=4 * EPS)
    bs = bloch_system(hexagonal(1, 2), k_n=K_N, k_s=0.0)
    exact = lattice_omega2(k[:, None] * np.array([0.0, 1.0]), K_N, float(bs.mass[bs.kind == 0][0]))
    got = np.sort(np.asarray(e["omega_max_weight"]) ** 2, axis=1)
    assert np.max(np.abs(got - exact)) <= 64 * 4 * EPS * (12 * K_N / float(bs.mass[0]))
    assert e["end_k"] == [None, None]


def test_the_command_line_prints_every_direction_in_text(capsys):
    from grainmech.runtime import cli

    assert cli.main(["dispersion", "--assembly", "sc:1:1:1", "--unfold", "--nk", "6"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out[1:]] == ["[1,0,0]", "[1,1,0]", "[1,1,1]"]

    assert cli.main(["dispersion", "--assembly", "B", "--unfold", "--nk", "6"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("assembly B: unfolded acoustic branches to a wavelength of 2 d (d = 1 mm)")
    assert [float(line.split()[0]) for line in out[1:]] == [15.0 * j for j in range(12)]


@pytest.mark.parametrize("extra, words", [
    (["--assembly", "sc:1:1:1", "--kns", "1"], "--kns must be 0 for spheres"),
    (["--assembly", "B", "--Gt", "1"], "--Gt is for spheres"),
    (["--assembly", "sc:1:1:1", "--direction", "30"], "direction"),
    (["--assembly", "B", "--kmax", "2"], "--unfold takes --direction and --nk"),
    (["--assembly", "B", "--models", "cauchy"], "--unfold takes --direction and --nk"),
    (["--assembly", "B", "--path", "0,0;1,0"], "--unfold takes --direction and --nk"),
    (["--assembly", "B", "--nk", "1"], "--nk"),
    (["--assembly", "B", "--kn", "-1"], "--kn"),
    (["--assembly", "B", "--direction", "1,0,0"], "direction"),
])
def test_the_command_line_refuses_what_unfold_does_not_take(extra, words, capsys):
    from grainmech.runtime import cli

    assert cli.main(["dispersion", "--unfold"] + extra) != 0
    assert words in capsys.readouterr().err
