"""Continuum branches beside the discrete ones (runtime.mechanics.wave_models): validity ranges, inputs."""

import numpy as np
import pytest

from grainmech.runtime.assembly import paper_assembly
from grainmech.runtime.mechanics import wave_constants as wc
from grainmech.runtime.mechanics.wave_models import effective_A, model_omega, study, validity


def test_effective_A_has_the_requested_plane_wave_sums():
    v = np.random.default_rng(0).standard_normal(15)
    A = effective_A(v)
    np.testing.assert_allclose(A, A.T, atol=1e-15)
    np.testing.assert_allclose(wc.combinations(A), v, rtol=1e-13, atol=1e-13)


def test_validity_by_hand():
    k = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    wd = np.array([[0, 0], [1, 2], [2, 4], [3, 6], [4, 8]], dtype=float)
    wm = wd * np.array([1, 1.001, 1.02, 1.004, 1.2])[:, None]   # the 1 % range ends at k = 1 (error 2 % at k = 2)
    v1 = validity(k, wd, wm, 0.01, diameter=0.5)
    assert v1.k == 1.0 and v1.omega == 2.0 and np.isclose(v1.wavelength_d, 2 * np.pi / 0.5) and not v1.whole_range
    v5 = validity(k, wd, wm, 0.05, diameter=0.5)
    assert v5.k == 3.0 and not v5.whole_range
    assert validity(k, wd, wm, 0.5, diameter=0.5).whole_range


def test_a_model_without_its_constants_is_a_clear_error():
    with pytest.raises(ValueError, match="needs C_m"):
        model_omega("micromorphic", {"C_M": np.eye(3), "A": np.eye(8), "ell2": 0.1}, np.zeros((1, 2)), 2650.0)
    with pytest.raises(ValueError, match="long waves do not identify"):
        study(paper_assembly("A"), k_n=17.5, k_s=8.75, micro_from="longwave")


def test_study_on_B_cauchy_is_exact_at_long_waves_and_gradient_reaches_further():
    r = study(paper_assembly("B"), k_n=17.5, k_s=8.75, n_k=64, directions_deg=(0.0,))
    e = r["directions"][0]
    wd = np.array(e["omega"])[:, :2]
    wc_ = np.array(e["models"]["cauchy"]["omega"], dtype=float)
    rel = np.abs(wc_[1:3, :2] - wd[1:3]) / wd[1:3]          # first two samples, k and 2k
    np.testing.assert_allclose(rel[1] / rel[0], 4.0, rtol=0.1)   # the Cauchy error is O(k^2): exact as k -> 0
    vc = e["models"]["cauchy"]["validity"][0]["k_per_mm"]
    vg = e["models"]["gradient"]["validity"][0]["k_per_mm"]
    assert vg >= vc


def test_cli_dispersion_json_and_errors(capsys, tmp_path):
    import json

    from grainmech.runtime.cli import main

    assert main(["dispersion", "--assembly", "A", "--nk", "8", "--direction", "30", "--json",
                 "--out", str(tmp_path)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["directions"][0]["angle_deg"] == 30.0 and len(r["directions"][0]["omega"]) == 8
    assert set(r["directions"][0]["models"]) == {"cauchy", "gradient", "micromorphic"}
    assert json.loads((tmp_path / "dispersion.json").read_text())["assembly"] == "A"
    assert main(["dispersion", "--assembly", "A", "--models", "cauchy,elastic"]) == 1
    assert "unknown model 'elastic'" in capsys.readouterr().err
    assert main(["dispersion", "--assembly", "A", "--path", "0,0;1"]) == 1
    assert "--path point 2" in capsys.readouterr().err
    assert main(["dispersion", "--assembly", "A", "--rho", "-3"]) == 1
    assert "rho" in capsys.readouterr().err


def test_benchmark_measurement_on_a_small_supercell():
    """The benchmark's measurement routine (runtime.bench.dispersion) on a tiled B: keys, sparse branches."""
    from grainmech.runtime.assembly import tile
    from grainmech.runtime.bench.dispersion import measure

    r = measure(tile(paper_assembly("B"), 3, 3), n_k=2, repeats=1)
    assert r["n_grains"] == 63 and r["n_wavevectors"] == 2
    assert r["per_wavevector_s"] > 0 and r["ratio"] > 0
    assert r["omega_min_max"][0] > 0          # k != 0 in the benchmark's wave vectors
