"""Ensemble statistics (runtime/ensembles/stats.py): refusals, names, grouping and the convergence fit's
edge cases against values worked out by hand.  Written for the surviving mutants of
``tools/mutation.py stats``."""

import math

import pytest
from grainmech.errors import NonFiniteResultError

from grainmech.runtime.ensembles import stats

# Student's t quantile t_{0.975, 1} (Abramowitz & Stegun 26.7)
T975_1 = 12.7062047


def test_summary_refuses_a_2d_array_and_names_its_shape():
    with pytest.raises(ValueError) as exc:
        stats.summary([[1.0, 2.0], [3.0, 4.0]])
    assert str(exc.value) == "expected a non-empty 1-D array of values, got shape (2, 2)"
    with pytest.raises(ValueError) as exc:
        stats.summary([])
    assert str(exc.value) == "expected a non-empty 1-D array of values, got shape (0,)"
    with pytest.raises(ValueError):
        stats.summary(2.0)


def test_summary_names_the_first_three_non_finite_values():
    with pytest.raises(NonFiniteResultError) as exc:
        stats.summary([1.0, float("nan"), float("inf"), 2.0, -float("inf"), float("nan")])
    assert str(exc.value) == "non-finite values [nan, inf, -inf] cannot be averaged"


def test_summary_of_one_member_is_exactly_the_mean_and_nothing_else():
    assert stats.summary([3.25]) == {"n": 1, "mean": 3.25, "std": None, "sem": None, "half_width": None,
                                     "ci_low": None, "ci_high": None}
    s = stats.summary([1, 3])                   # integers: mean 2, s = sqrt(2), sem = 1
    assert s["n"] == 2 and s["mean"] == 2.0 and s["std"] == pytest.approx(math.sqrt(2.0), rel=1e-15)
    assert s["ci_low"] == pytest.approx(2.0 - T975_1, rel=1e-7) and s["ci_high"] == pytest.approx(2.0 + T975_1, rel=1e-7)


def _doc(M, labels):
    return {"matrix": M, "labels": labels}


def test_quantities_name_A_by_its_labels_and_read_a_closed_form_scene():
    A = _doc([[1.0, 2.0], [2.0, 3.0]], ["111", "112"])
    C = _doc([[4.0, 5.0], [5.0, 6.0]], ["11", "22"])
    q = stats.quantities({"closed_form": {"A": A, "C_M": C}})
    assert q == {"closed_form:A_111111": 1.0, "closed_form:A_111112": 2.0, "closed_form:A_112112": 3.0,
                 "closed_form:C_M_11": 4.0, "closed_form:C_M_12": 5.0, "closed_form:C_M_22": 6.0}
    # "identified" wins over "closed_form" when both are there; no average, no inversion: nothing else
    q = stats.quantities({"identified": {"C_M": C}, "closed_form": {"A": A}})
    assert q == {"identified:C_M_11": 4.0, "identified:C_M_12": 5.0, "identified:C_M_22": 6.0}
    assert stats.quantities({}) == {}


def test_a_quantity_missing_from_a_member_is_summarised_over_the_others():
    def payload(kn, ks):
        return {"inversion": {"C_M": {"constants": {"K_n^M": kn, "K_s^M": ks}}}}

    st = stats.point_statistics([payload(17.0, None), payload(18.0, 4.0), payload(19.0, None)])
    assert list(st) == ["inversion:C_M:K_n^M", "inversion:C_M:K_s^M"]
    assert st["inversion:C_M:K_n^M"]["n"] == 3 and st["inversion:C_M:K_n^M"]["mean"] == 18.0
    assert st["inversion:C_M:K_s^M"] == {"n": 1, "mean": 4.0, "std": None, "sem": None, "half_width": None,
                                         "ci_low": None, "ci_high": None}
    assert stats.relative_half_widths(st)["inversion:C_M:K_s^M"] is None


def _s(mean, hw):
    return {"n": 2, "mean": mean, "half_width": hw}


def test_relative_half_widths_group_by_tensor_and_source():
    # C_M (largest |mean| 0.5) and C_m (largest 100) are separate tensors; hill:C_M is another source
    st = {"identified:C_M_11": _s(0.5, 0.05), "identified:C_M_13": _s(0.0, 0.01),
          "identified:C_m_11": _s(100.0, 1.0), "identified:C_m_13": _s(0.0, 2.0),
          "hill:C_M_11": _s(-0.25, 0.05), "hill:C_M_13": _s(0.0, 0.1),
          "inversion:C_M:K_n^M": _s(20.0, 2.0), "inversion:C_M:K_s^M": _s(0.0, 1.0)}
    rel = stats.relative_half_widths(st)
    assert rel["identified:C_M_11"] == pytest.approx(0.1, rel=1e-15)
    assert rel["identified:C_M_13"] == pytest.approx(0.02, rel=1e-15)        # 0.01 / 0.5
    assert rel["identified:C_m_13"] == pytest.approx(0.02, rel=1e-15)        # 2 / 100
    assert rel["hill:C_M_13"] == pytest.approx(0.4, rel=1e-15)               # 0.1 / 0.25
    # an inverted constant is its own group: a zero one has no scale
    assert rel["inversion:C_M:K_n^M"] == pytest.approx(0.1, rel=1e-15)
    assert rel["inversion:C_M:K_s^M"] is None


def test_relative_half_width_of_an_all_zero_tensor_is_none():
    rel = stats.relative_half_widths({"hill:C_M_11": _s(0.0, 0.0), "hill:C_M_12": _s(0.0, 0.5)})
    assert rel == {"hill:C_M_11": None, "hill:C_M_12": None}


def test_convergence_leaves_out_zero_and_missing_half_widths_and_anchors_at_the_largest_measured_N():
    c = stats.convergence([100, 400, 1600, 6400], [0.02, 0.01, 0.0, None])
    assert c["sizes"] == [100.0, 400.0, 1600.0, 6400.0]
    assert c["rel_half_width"] == [0.02, 0.01, 0.0, None]
    assert c["target"] == 0.01
    # the fit over 100 and 400 only: slope -1/2, c = 0.2, N_1% = 400; the N^-1/2 law anchored at N = 400
    assert c["slope"] == pytest.approx(-0.5, rel=1e-12) and c["c"] == pytest.approx(0.2, rel=1e-12)
    assert c["N_target_fit"] == pytest.approx(400.0, rel=1e-10)
    assert c["N_target_sqrt"] == pytest.approx(400.0, rel=1e-12)


def test_convergence_without_any_measured_half_width():
    c = stats.convergence([100, 400], [0.0, None])
    assert c == {"sizes": [100.0, 400.0], "rel_half_width": [0.0, None], "slope": None, "c": None,
                 "N_target_fit": None, "N_target_sqrt": None, "target": 0.01}


def test_a_quantity_without_half_width_does_not_stop_the_others():
    # the one-member quantity comes first: the ones after it still get their relative half-width
    st = {"identified:C_M_11": {"n": 1, "mean": 2.0, "half_width": None},
          "identified:C_M_22": _s(4.0, 0.4), "hill:C_M_11": _s(5.0, 0.25)}
    rel = stats.relative_half_widths(st)
    assert rel["identified:C_M_11"] is None
    assert rel["identified:C_M_22"] == pytest.approx(0.1, rel=1e-15)
    assert rel["hill:C_M_11"] == pytest.approx(0.05, rel=1e-15)


def test_convergence_reports_integer_sizes_as_floats():
    c = stats.convergence([100, 400], [0.02, 0.01])
    assert c["sizes"] == [100.0, 400.0] and all(type(v) is float for v in c["sizes"])
    assert type(c["N_target_sqrt"]) is float


def test_convergence_with_a_slope_of_exactly_zero_gives_no_fitted_N():
    # h = 1 at both sizes: log h = 0, so the least-squares slope is exactly 0 (b >= 0: no convergence)
    c = stats.convergence([100, 400], [1.0, 1.0])
    assert c["slope"] == 0.0 and c["c"] == 1.0
    assert c["N_target_fit"] is None
    assert c["N_target_sqrt"] == pytest.approx(400 * (1.0 / 0.01) ** 2, rel=1e-15)


def test_a_component_exactly_at_the_zero_fraction_counts_as_zero_by_symmetry():
    # the rule of stats.ZERO_FRACTION, "at or below 1e-6 of the tensor's largest |mean|", at its boundary by hand:
    # a mean of exactly 1e-6 beside 1.0 is referred to the largest mean (h / 1.0), one just above to its own
    from grainmech.runtime.ensembles import stats

    assert stats.ZERO_FRACTION == 1e-6
    at = stats.relative_half_widths({"identified:C_M_11": {"mean": 1.0, "half_width": 0.5},
                                     "identified:C_M_13": {"mean": 1e-6, "half_width": 2e-7}})
    assert at["identified:C_M_13"] == pytest.approx(2e-7 / 1.0, rel=1e-12)
    above = stats.relative_half_widths({"identified:C_M_11": {"mean": 1.0, "half_width": 0.5},
                                        "identified:C_M_13": {"mean": 1.5e-6, "half_width": 3e-7}})
    assert above["identified:C_M_13"] == pytest.approx(0.2, rel=1e-12)
