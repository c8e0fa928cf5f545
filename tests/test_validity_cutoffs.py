"""The validity range of the continua (wave_models.validity) at its cut-offs, on hand-made branches.

``validity`` reports the last ``|k|`` before the first sample whose relative frequency error
``max_b |omega_model - omega_discrete| / omega_discrete`` over the two acoustic branches is above
the tolerance (docs/dispersion.md, "Validity range of each continuum"; 1 % and 5 % in the
reports).  The branches here are written by hand so that each error is known exactly: the
discrete frequencies are 100 and 200 rad/s (times an integer), the model's differ by whole
rad/s, so ``|dw| / w`` is the correctly rounded quotient of two small integers, which is the
double nearest to the decimal (``1/100 == 0.01``, ``5/100 == 0.05``): "at the cut-off" is exact.
"""

import math

import numpy as np
import pytest

from grainmech.runtime.mechanics.wave_models import validity

K = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])          # 1/mm, ascending, k = 0 first (not judged)
DIAMETER = 0.04                                     # mm


def branches(errors_lower, errors_upper, third=None):
    """Discrete branches [6, 3] (100 m and 200 m rad/s for sample m, a third branch far off) and a model
    whose lower / upper acoustic branches deviate by the given relative errors (in whole rad/s of the
    base 100 / 200: ``omega_model = omega_d + e omega_d``)."""
    m = np.arange(K.size, dtype=float)
    wd = np.stack([100.0 * m, 200.0 * m, 1e4 + m], axis=1)
    wd[0] = 0.0                                      # the k = 0 row: zero frequencies (0/0 is not judged)
    el = np.concatenate([[0.0], errors_lower])
    eu = np.concatenate([[0.0], errors_upper])
    wm = np.stack([wd[:, 0] * (1 + el), wd[:, 1] * (1 + eu), wd[:, 2] * (3.0 if third is None else third)], axis=1)
    return wd, wm


def expected(last):
    """The report of a range that ends at sample ``last``: k, the discrete upper acoustic frequency there,
    the wavelength 2 pi / (k d) in diameters."""
    k = K[last]
    return k, 200.0 * last, 2 * math.pi / (k * DIAMETER)


@pytest.mark.parametrize("tol", [0.01, 0.05])
def test_error_exactly_at_the_cut_off_is_inside(tol):
    # sample 3 has exactly tol on the lower branch (tol * 100 m rad/s off 100 m, m = 3: 3 or 15 rad/s of 300),
    # sample 4 just above tol on the upper branch (by 1e-6 relative): the range ends at sample 3
    wd, wm = branches([0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0])
    wm[3, 0] = wd[3, 0] + round(tol * 300)                 # |dw|/w = 3/300 = 0.01 or 15/300 = 0.05: exact
    assert abs(wm[3, 0] - wd[3, 0]) / wd[3, 0] == tol
    wm[4, 1] = wd[4, 1] * (1 + tol * (1 + 1e-6))
    v = validity(K, wd, wm, tol, DIAMETER)
    k, omega, wl = expected(3)
    assert (v.k, v.omega, v.tol, v.whole_range) == (k, omega, tol, False)
    assert v.wavelength_d == pytest.approx(wl, rel=1e-15)    # 2 pi / (k d) to rounding


@pytest.mark.parametrize("tol", [0.01, 0.05])
def test_just_below_and_just_above_each_cut_off(tol):
    below, above = tol * (1 - 1e-6), tol * (1 + 1e-6)
    # errors: below on both branches up to sample 4, above at sample 5 (lower branch only): ends at 4
    wd, wm = branches([below, 0.0, below, 0.0, above], [0.0, below, below, below, 0.0])
    v = validity(K, wd, wm, tol, DIAMETER)
    assert (v.k, v.omega, v.whole_range) == (expected(4)[0], expected(4)[1], False)
    # the same with the miss on the upper branch at sample 2: ends at sample 1, later good samples do not count
    wd, wm = branches([below, 0.0, below, 0.0, 0.0], [0.0, above, 0.0, 0.0, 0.0])
    v = validity(K, wd, wm, tol, DIAMETER)
    assert (v.k, v.omega, v.whole_range) == (expected(1)[0], expected(1)[1], False)
    # every sample just below: the whole range, reported at the last sample
    wd, wm = branches([below] * 5, [below] * 5)
    v = validity(K, wd, wm, tol, DIAMETER)
    assert (v.k, v.omega, v.whole_range) == (expected(5)[0], expected(5)[1], True)


def test_the_two_cut_offs_of_the_reports_on_one_model():
    # errors 0.5 %, 0.99999 %, 1.00001 %, 4.9999 %, 5.0001 % (growing with k, as a model leaving the assembly):
    # 1 % holds to sample 2, 5 % to sample 4
    errs = [0.005, 0.0099999, 0.0100001, 0.049999, 0.050001]
    wd, wm = branches(errs, [0.0] * 5)
    v1, v5 = validity(K, wd, wm, 0.01, DIAMETER), validity(K, wd, wm, 0.05, DIAMETER)
    assert (v1.k, v1.omega) == (K[2], 400.0)
    assert (v5.k, v5.omega) == (K[4], 800.0)
    assert v1.wavelength_d == pytest.approx(2 * math.pi / (1.0 * 0.04), rel=1e-15)
    assert v5.wavelength_d == pytest.approx(2 * math.pi / (2.0 * 0.04), rel=1e-15)


def test_errors_of_either_sign_count_and_the_third_branch_does_not():
    # a model below the assembly by just more than 1 % misses as one above it does; the third column
    # (an optical branch, 200 % off) is not an acoustic branch and is ignored
    wd, wm = branches([0.0, -0.0100001, 0.0, 0.0, 0.0], [0.0] * 5)
    v = validity(K, wd, wm, 0.01, DIAMETER)
    assert (v.k, v.whole_range) == (K[1], False)
    wd, wm = branches([-0.0099999] * 5, [0.0099999] * 5, third=3.0)
    assert validity(K, wd, wm, 0.01, DIAMETER).whole_range


def test_a_model_without_a_wave_or_missing_at_the_first_sample():
    # NaN (omega^2 < 0: no propagating wave) counts as a miss
    wd, wm = branches([0.0] * 5, [0.0] * 5)
    wm[3, 1] = np.nan
    v = validity(K, wd, wm, 0.05, DIAMETER)
    assert (v.k, v.omega, v.whole_range) == (K[2], 400.0, False)
    # a miss at the first sample after k = 0: nothing is valid, every number NaN
    wd, wm = branches([0.0100001, 0.0, 0.0, 0.0, 0.0], [0.0] * 5)
    v = validity(K, wd, wm, 0.01, DIAMETER)
    assert math.isnan(v.k) and math.isnan(v.omega) and math.isnan(v.wavelength_d) and not v.whole_range
    assert v.to_dict()["whole_range"] is False and v.to_dict()["tol"] == 0.01


def test_to_dict_names_every_field():
    wd, wm = branches([0.0] * 5, [0.0] * 5)
    v = validity(K, wd, wm, 0.05, DIAMETER)
    assert v.to_dict() == {"tol": 0.05, "k_per_mm": 2.5, "omega_rad_s": 1000.0,
                           "wavelength_in_diameters": 2 * math.pi / (2.5 * 0.04), "whole_range": True}
