"""Ensemble statistics (runtime/ensembles/stats.py) against hand-computed values on fixed numbers."""

import math

import pytest
from grainmech.errors import NonFiniteResultError

from grainmech.runtime.ensembles import stats

# Student's t quantiles t_{0.975, nu} from the standard table (Abramowitz & Stegun 26.7)
T975 = {1: 12.7062047, 2: 4.3026527, 3: 3.1824463}


def test_summary_of_four_numbers_matches_hand_computation():
    s = stats.summary([1.0, 2.0, 3.0, 4.0])
    # mean 10/4; squared deviations 2.25 + 0.25 + 0.25 + 2.25 = 5, variance 5/3
    std = math.sqrt(5.0 / 3.0)
    sem = std / 2.0
    hw = T975[3] * sem
    assert s["n"] == 4
    assert s["mean"] == pytest.approx(2.5, abs=1e-15)
    assert s["std"] == pytest.approx(1.2909944487358056, rel=1e-14)
    assert s["std"] == pytest.approx(std, rel=1e-14)
    assert s["sem"] == pytest.approx(0.6454972243679028, rel=1e-14)
    assert s["half_width"] == pytest.approx(hw, rel=1e-7)
    assert s["half_width"] == pytest.approx(2.0542603, rel=1e-6)
    assert s["ci_low"] == pytest.approx(2.5 - hw, rel=1e-7)
    assert s["ci_high"] == pytest.approx(2.5 + hw, rel=1e-7)


def test_summary_of_two_and_three_numbers_uses_t_with_n_minus_1_degrees():
    s = stats.summary([10.0, 12.0])          # mean 11, s = sqrt(2), sem = 1
    assert s["mean"] == 11.0 and s["sem"] == pytest.approx(1.0, rel=1e-15)
    assert s["half_width"] == pytest.approx(T975[1], rel=1e-7)
    s = stats.summary([7.0, 7.5, 9.5])       # mean 8, deviations -1, -0.5, 1.5: var = 3.5/2
    assert s["mean"] == pytest.approx(8.0, abs=1e-15)
    assert s["std"] == pytest.approx(math.sqrt(1.75), rel=1e-14)
    assert s["half_width"] == pytest.approx(T975[2] * math.sqrt(1.75) / math.sqrt(3), rel=1e-7)


def test_summary_of_one_member_has_only_a_mean():
    s = stats.summary([3.25])
    assert s["mean"] == 3.25 and s["std"] is None and s["half_width"] is None and s["ci_low"] is None


def test_summary_rejects_non_finite_and_empty():
    with pytest.raises(NonFiniteResultError, match="non-finite"):
        stats.summary([1.0, float("nan")])
    with pytest.raises(ValueError, match="non-empty"):
        stats.summary([])


def _payload(c11, c12, c33, kn):
    M = [[c11, c12, 0.0], [c12, c11, 0.0], [0.0, 0.0, c33]]
    doc = {"matrix": M, "labels": ["11", "22", "12"], "unit": "GPa"}
    return {"identified": {"C_M": doc}, "average": {"C_M": {"hill": doc}},
            "inversion": {"C_M": {"constants": {"K_n^M": kn, "K_s^M": None}}}}


def test_point_statistics_over_members_name_every_component():
    st = stats.point_statistics([_payload(10.0, 3.0, 3.5, 17.0), _payload(12.0, 4.0, 4.0, 18.0)])
    # upper triangle of a 3x3: 6 components per source, and the determined constant only
    assert {k for k in st if k.startswith("hill:")} == {f"hill:C_M_{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3) if j >= i}
    assert "inversion:C_M:K_s^M" not in st
    assert st["identified:C_M_11"]["mean"] == 11.0
    assert st["hill:C_M_12"]["mean"] == 3.5
    assert st["inversion:C_M:K_n^M"]["half_width"] == pytest.approx(T975[1] * 0.5, rel=1e-7)


def test_relative_half_width_of_a_zero_component_uses_the_tensor_scale():
    st = stats.point_statistics([_payload(10.0, 3.0, 3.5, 17.0), _payload(12.0, 4.0, 4.0, 18.0)])
    rel = stats.relative_half_widths(st)
    assert rel["hill:C_M_11"] == pytest.approx(T975[1] * 1.0 / 11.0, rel=1e-7)
    # C_M_13 is 0 in both members: its half-width 0 is measured against max |mean| = 11
    assert rel["hill:C_M_13"] == 0.0


def test_convergence_recovers_the_N_to_the_minus_half_law():
    sizes = [100, 400, 1600]
    h = [0.2 * n ** -0.5 for n in sizes]     # 0.02, 0.01, 0.005
    c = stats.convergence(sizes, h)
    assert c["slope"] == pytest.approx(-0.5, rel=1e-12)
    assert c["c"] == pytest.approx(0.2, rel=1e-12)
    assert c["N_target_fit"] == pytest.approx(400.0, rel=1e-10)        # 0.2 N^-1/2 = 0.01
    assert c["N_target_sqrt"] == pytest.approx(1600 * (0.005 / 0.01) ** 2, rel=1e-12)


def test_convergence_with_a_measured_slope_of_minus_one():
    c = stats.convergence([100, 1000], [0.1, 0.01])
    assert c["slope"] == pytest.approx(-1.0, rel=1e-12)
    assert c["N_target_fit"] == pytest.approx(1000.0, rel=1e-10)
    assert c["N_target_sqrt"] == pytest.approx(1000.0, rel=1e-12)


def test_convergence_without_decrease_or_with_one_size_gives_no_fit():
    assert stats.convergence([100, 1000], [0.01, 0.02])["N_target_fit"] is None
    one = stats.convergence([288], [0.05])
    assert one["slope"] is None and one["N_target_sqrt"] == pytest.approx(288 * 25, rel=1e-12)
    assert stats.convergence([288, 576], [None, None])["N_target_sqrt"] is None


def test_prediction_half_width_of_one_more_member_is_t_s_sqrt_1_plus_1_over_n():
    # [1, 2, 3, 4]: s = sqrt(5/3), n = 4, t_{0.975, 3} = 3.1824463: t s sqrt(5/4)
    s = stats.summary([1.0, 2.0, 3.0, 4.0])
    assert stats.prediction_half_width(s) == pytest.approx(T975[3] * math.sqrt(5 / 3) * math.sqrt(1.25), rel=1e-7)
    # [10, 12]: s = sqrt 2, t_{0.975, 1} = 12.7062047: 12.706 sqrt(2) sqrt(3/2) = 12.706 sqrt(3)
    assert stats.prediction_half_width(stats.summary([10.0, 12.0])) == pytest.approx(T975[1] * math.sqrt(3), rel=1e-7)
    assert stats.prediction_half_width(stats.summary([5.0])) is None


def test_convergence_fit_whose_target_overflows_a_float_is_none():
    """A relative half-width that falls by a factor 1 - 1e-12 over a doubling of N: h = c N^b with b ~ -1.4e-12,
    N_1% = (0.01 / c)^(1/b) ~ 10^(1e12) is no float; the fit says none (as for b >= 0), never inf."""
    out = stats.convergence([100, 200], [0.5, 0.5 * (1 - 1e-12)])
    assert out["slope"] < 0 and out["N_target_fit"] is None
    # a slope the float range holds: (0.01 / c)^(1/b) by hand, h = 0.5 (N / 100)^-0.5 -> N = 100 * 50^2
    good = stats.convergence([100, 400], [0.5, 0.25])
    assert good["N_target_fit"] == pytest.approx(100 * 50**2, rel=1e-12)   # a 2-point polyfit in logs: round-off



def test_long_wave_names_and_quantities_of_sphere_members():
    """Spheres: the direction is a vector as the scene gives it, branch 1 the transverse pair's mean and 2 the
    longitudinal branch (docs/dispersion.md, "3-D labels of the acoustic branches"); disks keep their angle."""
    from grainmech.runtime.ensembles.stats import long_wave_name, quantities

    assert long_wave_name("d", [1.0, 0.0, 0.0], 2) == "long_wave:d_[1,0,0]_2"
    assert long_wave_name("c", (1, 1.5, -2), 1) == "long_wave:c_[1,1.5,-2]_1"
    assert long_wave_name("d", 90.0, 1) == "long_wave:d_90deg_1"
    q = quantities({"dispersion": {"long_wave": {"directions": [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]],
                                                 "c": [[180.0, 430.0], [181.0, 431.0]],
                                                 "d": [[-0.03, -0.12], [-0.031, -0.121]]}}})
    assert q == {"long_wave:c_[1,0,0]_1": 180.0, "long_wave:c_[1,0,0]_2": 430.0, "long_wave:c_[0,1,1]_1": 181.0,
                 "long_wave:c_[0,1,1]_2": 431.0, "long_wave:d_[1,0,0]_1": -0.03, "long_wave:d_[1,0,0]_2": -0.12,
                 "long_wave:d_[0,1,1]_1": -0.031, "long_wave:d_[0,1,1]_2": -0.121}

