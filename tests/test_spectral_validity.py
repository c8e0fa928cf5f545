"""The continua judged against spectral peaks (runtime/mechanics/spectral_validity.py): on a perfect lattice the
peaks are the Bloch frequencies of its closed form; the wave vectors, the labels and the refusals by hand."""

import re

import numpy as np
import pytest

from grainmech.runtime.assembly.spec import from_spec
from grainmech.runtime.mechanics import spectral_validity as sv

K_N = 17.5


def _hexagonal_x1(k):
    """omega [m, 2] (T, L) rad/s of the central-spring hexagonal lattice (bonds of a = 1 mm at 0, 60, 120 deg,
    disks of radius 0.5 mm, 1 mm thick, rho = 2650 kg/m^3) along x1: D(k) = (K/m) sum_b 2 (1 - cos k.a_b) n_b n_b,
    so omega_L^2 = (2K/m) [(1 - cos k) + 2 (1 - cos k/2) / 4] and omega_T^2 = (2K/m) 2 (1 - cos k/2) 3/4."""
    m = 2650.0 * np.pi * 0.5e-3 ** 2 * 1e-3          # kg
    K = K_N * 1e6                                     # N/m
    wl = 2 * K / m * ((1 - np.cos(k)) + 0.5 * (1 - np.cos(k / 2)))
    wt = 2 * K / m * 1.5 * (1 - np.cos(k / 2))
    return np.sqrt(np.column_stack([wt, wl]))


def test_the_peaks_of_a_lattice_are_its_closed_form_bloch_frequencies_and_validity_follows_them():
    r = sv.study_spectral(from_spec("hexagonal:8:4"), k_n=K_N, k_s=0.0, directions_deg=(0.0,), min_wavelength_d=2.0)
    e = r["directions"][0]
    # the record by hand: 8 x 4 disks of diameter 1 mm, density 2650 kg/m^3 times the hexagonal packing fraction
    # pi / (2 sqrt 3) (1e-12 relative: the sum of the disks' masses over the cell's area), spf.N_STEPS Lanczos steps
    from grainmech.runtime.mechanics.spectral import N_STEPS

    assert {key: v for key, v in r.items() if key not in ("directions", "rho_bar")} == {
        "assembly": "hexagonal 8x4", "n_grains": 32, "mean_diameter_mm": 1.0, "n_steps": N_STEPS,
        "min_wavelength_d": 2.0, "tolerances": [0.01, 0.05],
        "units": {"k": "1/mm", "omega": "rad/s", "gamma": "rad/s", "wavelength": "mean grain diameters"}}
    assert r["rho_bar"] == pytest.approx(2650 * np.pi / (2 * np.sqrt(3)), rel=1e-12)
    assert set(e) == {"angle_deg", "k", "peaks", "ioffe_regel_k", "models"} and e["angle_deg"] == 0.0
    assert set(e["models"]) == set(sv.MODELS) and len(r["directions"]) == 1
    k = np.array(e["k"])
    # 8 cells along x1: g = 2 pi / 8 mm, down to a wavelength of 2 d = 2 mm: p = 1 .. 4
    np.testing.assert_allclose(k, 2 * np.pi / 8 * np.arange(1, 5), rtol=1e-14)
    hand = _hexagonal_x1(k)
    got = np.column_stack([e["peaks"]["transverse"]["omega"], e["peaks"]["longitudinal"]["omega"]])
    # along a mirror line each plane wave is one Bloch mode: one Gauss node of weight 1 (exact to round-off of
    # the recursion, relative 1e-12 in docs/dispersion.md); the peak is found by a root of S_eta' (1e-9 with room)
    np.testing.assert_allclose(got, hand, rtol=1e-9)
    assert max(e["peaks"]["longitudinal"]["gamma"] + e["peaks"]["transverse"]["gamma"]) < 1e-6 * hand.min()
    assert e["ioffe_regel_k"] == {"transverse": None, "longitudinal": None}
    from grainmech.runtime.mechanics.wave_models import validity

    for m in sv.MODELS:
        me = e["models"][m]
        assert me["longitudinal_share"] == pytest.approx(1.0, abs=1e-12)   # x1 is a mirror line: pure modes
        for i, t in enumerate((0.01, 0.05)):
            assert me["validity"][i]["resolved_to_k"] is None and me["validity"][i]["decided"] is True
            want = validity(k, hand, np.array(me["omega"]), t, 1.0).to_dict()
            got_v = {key: me["validity"][i][key] for key in want}
            assert got_v == pytest.approx(want) if want["k_per_mm"] is not None else got_v == want
    # the inertia gradient's transverse branch by hand: rho (1 + l^2 k^2) omega^2 = c k^2 with l^2 = 1/48 mm^2
    # (tests/test_wave_models_by_hand.py), c k^2 / rho the k^2 term of omega_T^2 above: (2K/m) (3/2) (k/2)^2 / 2
    m = 2650.0 * np.pi * 0.5e-3 ** 2 * 1e-3
    wt = np.sqrt(2 * K_N * 1e6 / m * 0.1875 * k ** 2 / (1 + k ** 2 / 48))
    np.testing.assert_allclose(np.array(e["models"]["inertia_gradient_longwave"]["omega"])[:, 0], wt, rtol=1e-9)


def test_wave_vectors_along_a_direction_are_the_shortest_reciprocal_vector_and_its_multiples():
    cell = from_spec("hexagonal:8:4").cell                 # 8 mm x 2 sqrt(3) mm (4 rows of height sqrt(3) / 2)
    np.testing.assert_allclose(sv.direction_wavevectors(cell, 90.0, 2), [[0, 2 * np.pi / (2 * np.sqrt(3))],
                                                                         [0, 4 * np.pi / (2 * np.sqrt(3))]], atol=1e-14)
    # at 30 deg: i b_1 + j b_2 with b = (2 pi / 8, 0), (0, 2 pi / (2 sqrt 3)) is along (cos 30, sin 30) first for
    # (i, j) = (4, 1): (pi, pi / sqrt 3)
    np.testing.assert_allclose(sv.direction_wavevectors(cell, 30.0, 1), [[np.pi, np.pi / np.sqrt(3)]], atol=1e-14)
    with pytest.raises(ValueError, match="no reciprocal vector of the cell lies along 10 deg"):
        sv.direction_wavevectors(cell, 10.0, 1)
    for bad in (0, 10_001, 2.0):
        with pytest.raises(ValueError, match="p_max must be an integer"):
            sv.direction_wavevectors(cell, 0.0, bad)


def test_refusals_name_the_input_before_any_work():
    hexa = from_spec("hexagonal:8:4")
    with pytest.raises(ValueError, match="unknown model 'relaxed'"):
        sv.study_spectral(hexa, k_n=K_N, k_s=0.0, models=("relaxed",))
    with pytest.raises(ValueError, match="min_wavelength_d must be a number >= 2"):
        sv.study_spectral(hexa, k_n=K_N, k_s=0.0, min_wavelength_d=1.5)
    with pytest.raises(ValueError, match="shorter than 40 mean diameters along 0 deg"):
        sv.study_spectral(hexa, k_n=K_N, k_s=0.0, min_wavelength_d=40.0)
    fcc = from_spec("fcc:1:1:1")
    with pytest.raises(ValueError, match="^" + re.escape("study_spectral judges the continua of disk assemblies "
                                                         f"(2-D); {fcc.name!r} is 3-D") + "$"):
        sv.study_spectral(fcc, k_n=K_N, k_s=8.75)
    with pytest.raises(ValueError, match="^" + re.escape("unknown model 'relaxed'; expected some of cauchy, "
                                                         "inertia_gradient_longwave") + "$"):
        sv.study_spectral(hexa, k_n=K_N, k_s=0.0, models=("relaxed",))
    with pytest.raises(ValueError, match="^" + re.escape("the cell is shorter than 40 mean diameters along 0 deg: no "
                                                         "plane wave on its reciprocal lattice is that long") + "$"):
        sv.study_spectral(hexa, k_n=K_N, k_s=0.0, min_wavelength_d=40.0)


def test_ioffe_regel_is_the_first_wave_that_decays_within_a_wavelength():
    k = np.array([1.0, 2.0, 3.0])
    assert sv.ioffe_regel(k, [10.0, 10.0, 10.0], [1.0, 10 / np.pi, 5.0]) == 2.0     # gamma = omega / pi: at
    assert sv.ioffe_regel(k, [10.0, 10.0, 10.0], [1.0, 3.0, 3.1]) is None           # 3.1 < 10 / pi = 3.18


def test_a_range_is_decided_where_the_peaks_resolve_the_first_miss():
    err = np.array([0.001, 0.004, 0.02, 0.03])
    assert sv.range_decided(err, 0.01, np.array([3])) is True        # first miss at 2, resolved there
    assert sv.range_decided(err, 0.01, np.array([2, 3])) is False    # the miss is where the peaks blur
    assert sv.range_decided(err, 0.01, np.array([], dtype=int)) is True
    assert sv.range_decided(err, 0.05, np.array([3])) is False       # never misses, but not resolved throughout
    assert sv.range_decided(err, 0.05, np.array([], dtype=int)) is True
    assert sv.range_decided(np.array([0.001, np.nan]), 0.01, np.array([], dtype=int)) is True   # NaN is a miss
    assert sv.range_decided(np.array([0.001, np.nan]), 0.01, np.array([1])) is False


def test_the_pages_packing_table_is_the_record():
    """docs/dispersion.md's table of "Packings: the continua against the spectral peaks" quotes
    docs/bench/spectral_validity.json."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    doc = json.loads((root / "docs" / "bench" / "spectral_validity.json").read_text())
    page = (root / "docs" / "dispersion.md").read_text()
    table = page.split("### Packings: the continua against the spectral peaks")[1].split("\n\n* ")[0]
    rows = [line for line in table.splitlines() if line.startswith("| ") and "seed" in line]

    def cell(v):
        w = v["wavelength_in_diameters"]
        return ("-" if w is None else f"{w:.3g} d") + ("" if v["decided"] else " (blur)")

    want = []
    for c in doc["cases"]:
        for e in c["directions"]:
            cm, ig = (e["models"][m]["validity"] for m in ("cauchy", "inertia_gradient_longwave"))
            want.append((f"{c['n_grains']}, seed", f"| {e['angle_deg']:g} |", f"{cell(cm[0])} / {cell(cm[1])}",
                         f"{cell(ig[0])} / {cell(ig[1])}"))
    assert len(rows) == len(want)
    for line, parts in zip(rows, want):
        for part in parts:
            assert part in line, (line, part)


def test_density_steps_and_the_default_shortest_wavelength_reach_the_study():
    # rho = 5300 kg/m^3 doubles every grain's mass: the lattice's peaks are the closed form over sqrt 2; the default
    # shortest wavelength of 4 d keeps p = 1, 2 of the 8 mm cell (8 / 4); 8 d keeps p = 1 only
    r = sv.study_spectral(from_spec("hexagonal:8:4"), k_n=K_N, k_s=0.0, rho=5300.0, directions_deg=(0.0,),
                          n_steps=200)
    e = r["directions"][0]
    k = np.array(e["k"])
    np.testing.assert_allclose(k, 2 * np.pi / 8 * np.arange(1, 3), rtol=1e-14)
    got = np.column_stack([e["peaks"]["transverse"]["omega"], e["peaks"]["longitudinal"]["omega"]])
    np.testing.assert_allclose(got, _hexagonal_x1(k) / np.sqrt(2), rtol=1e-9)      # as in the lattice test above
    assert r["n_steps"] == 200 and r["min_wavelength_d"] == 4.0
    assert r["rho_bar"] == pytest.approx(5300 * np.pi / (2 * np.sqrt(3)), rel=1e-12)   # as above
    one = sv.study_spectral(from_spec("hexagonal:8:4"), k_n=K_N, k_s=0.0, directions_deg=(0.0,), min_wavelength_d=8.0)
    np.testing.assert_allclose(one["directions"][0]["k"], [2 * np.pi / 8], rtol=1e-14)
