"""The damping laws of runtime/ensembles/laws.py on three wave numbers, against closed forms by hand.

Data: D = 2, ``k = (1, e, e^2)`` (``ln k = 0, 1, 2``), ``sigma = 0.05 Gamma`` (``sigma_y = 0.05``, weight
``w = 400`` on log axes).

* ``Gamma = 2 k^3 exp(eps)`` with ``eps = (0.1, -0.2, 0.1)`` (sum 0, no slope in ``ln k``):
  - rayleigh: ``ln a = ln 2 + mean(eps) = ln 2``; ``chi2 = 400 sum eps^2 = 24`` with 2 dof, so the covariance
    ``1 / (3 w) = 1/1200`` is multiplied by 12 and the half-width of ``ln a`` is ``t_2 sqrt(12/1200)``;
    ``p = exp(-chi2/2)`` (chi-square of 2 dof); AICc ``= chi2 + 2 + 2*1*2/(3-1-1) = 30``; BIC ``chi2 + ln 3``.
  - free: the straight line through ``(x, ln 2 + 3 x + eps)``, ``x = 0, 1, 2`` (mean 1, ``Sxx = 2``):
    slope ``3 + sum (x - 1) eps / 2 = 3``, intercept ``ln 2``, residuals ``eps``, ``chi2 = 24`` with 1 dof (scale 24);
    ``var p = 1 / (w Sxx) = 1/800``, ``var ln a = (1/w) (1/3 + 1/2) = 1/480``; ``p = erfc(sqrt(chi2 / 2))``.
* ``Gamma = 2 k^3`` exactly: the rayleigh and free laws have chi2 = 0 and scale 1.
* ``Gamma = k^3 (2 - 0.5 ln k)`` exactly (``g = 2, 1.5, 1``): the log-enhanced law has chi2 = 0, scale 1, and
  returns ``a = 2``, ``b = 0.5`` and the covariance ``(J^T W J)^-1`` with
  ``J_i = (1/g_i, -ln k_i / g_i)``: ``J^T W J = (400/36) [[61, -88], [-88, 160]]`` (``1/g^2 = 1/4, 4/9, 1``),
  determinant ``(400/36)^2 2016``.

Student t quantiles in closed form: ``t_{0.975, 1} = tan(0.475 pi)``, ``t_{0.975, 2} = 0.95 / sqrt(2 0.975 0.025)``.

Tolerance: the fits are a few dozen operations on numbers of order 1 (QR of a 3x2 matrix, a
Levenberg-Marquardt solve to 1e-15), so 1e-12 relative; the exact data's chi2 is round-off, below 1e-20.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from grainmech.runtime.ensembles import laws

K = np.exp([0.0, 1.0, 2.0])
LK = np.array([0.0, 1.0, 2.0])
EPS_NOISE = np.array([0.1, -0.2, 0.1])
T1 = math.tan(0.475 * math.pi)
T2 = 0.95 / math.sqrt(2 * 0.975 * 0.025)
REL = 1e-12


def _noisy():
    gamma = 2.0 * K ** 3 * np.exp(EPS_NOISE)
    return laws.fit_damping_laws(K, gamma, 0.05 * gamma, 2)


def _exact():
    gamma = K ** 3 * (2.0 - 0.5 * LK)
    return laws.fit_damping_laws(K, gamma, 0.05 * gamma, 2)


def test_rayleigh_law_on_noisy_data_by_hand():
    f = _noisy().fit("rayleigh")
    assert f.params == ("a",) and f.formula == "Gamma = a k^(3)" and f.interval == laws.DAMPING_INTERVAL
    assert f.value("a") == pytest.approx(2.0, rel=REL)
    assert f.chi2 == pytest.approx(24.0, rel=REL) and f.dof == 2
    hw = T2 * math.sqrt(12.0 / 1200.0)
    assert f.ci_low[0] == pytest.approx(2.0 * math.exp(-hw), rel=REL)
    assert f.ci_high[0] == pytest.approx(2.0 * math.exp(hw), rel=REL)
    assert f.p_value == pytest.approx(math.exp(-12.0), rel=1e-9)
    assert f.aicc == pytest.approx(30.0, rel=REL)
    assert f.bic == pytest.approx(24.0 + math.log(3.0), rel=REL)
    assert f.loo is None


def test_free_exponent_law_on_noisy_data_by_hand():
    d = _noisy()
    f = d.fit("free")
    assert f.params == ("a", "p") and f.formula == "Gamma = a k^p"
    assert f.value("a") == pytest.approx(2.0, rel=REL) and f.value("p") == pytest.approx(3.0, rel=REL)
    assert f.chi2 == pytest.approx(24.0, rel=REL) and f.dof == 1
    hw_la, hw_p = T1 * math.sqrt(24.0 / 480.0), T1 * math.sqrt(24.0 / 800.0)
    assert f.ci_low[0] == pytest.approx(2.0 * math.exp(-hw_la), rel=REL)
    assert f.ci_high[0] == pytest.approx(2.0 * math.exp(hw_la), rel=REL)
    assert f.ci_low[1] == pytest.approx(3.0 - hw_p, rel=REL)
    assert f.ci_high[1] == pytest.approx(3.0 + hw_p, rel=REL)
    assert f.p_value == pytest.approx(math.erfc(math.sqrt(12.0)), rel=1e-9)
    assert f.aicc is None                                  # m = k + 1
    assert f.bic == pytest.approx(24.0 + 2 * math.log(3.0), rel=REL)
    assert d.rayleigh_exponent_consistent                  # 3 lies in its own interval
    assert d.dim == 2 and d.to_dict()["fits"]["free"]["params"]["p"]["value"] == pytest.approx(3.0, rel=REL)


def test_exact_data_have_unit_scale_and_the_log_enhanced_covariance_by_hand():
    d = _exact()
    enh = d.fit("log_enhanced")
    assert 0.0 <= enh.chi2 < 1e-20
    assert enh.params == ("a", "b") and enh.formula == "Gamma = k^(3) (a - b ln k)"
    assert enh.value("a") == pytest.approx(2.0, rel=REL) and enh.value("b") == pytest.approx(0.5, rel=REL)
    c = Fraction(36, 400) / 2016
    var_a, var_b = float(c * 160), float(c * 61)
    assert enh.ci_low[0] == pytest.approx(2.0 - T1 * math.sqrt(var_a), rel=REL)
    assert enh.ci_high[0] == pytest.approx(2.0 + T1 * math.sqrt(var_a), rel=REL)
    assert enh.ci_low[1] == pytest.approx(0.5 - T1 * math.sqrt(var_b), rel=REL)
    assert enh.ci_high[1] == pytest.approx(0.5 + T1 * math.sqrt(var_b), rel=REL)
    assert enh.dof == 1
    gamma = 2.0 * K ** 3                                    # exact for the rayleigh and free laws
    d = laws.fit_damping_laws(K, gamma, 0.05 * gamma, 2)
    ray, free = d.fit("rayleigh"), d.fit("free")
    assert 0.0 <= ray.chi2 < 1e-20 and 0.0 <= free.chi2 < 1e-20
    # scale 1 (chi2 = 0): the rayleigh law's ln a has half-width t_2 sqrt(1/1200), the free exponent t_1 sqrt(1/800)
    la = math.log(ray.value("a"))
    assert math.log(ray.ci_high[0]) - la == pytest.approx(T2 * math.sqrt(1 / 1200), rel=1e-10)
    assert free.ci_high[1] - free.value("p") == pytest.approx(T1 * math.sqrt(1 / 800), rel=1e-10)


def test_log_enhanced_fit_of_noisy_data_is_the_least_squares_optimum():
    """On the noisy data the fitted (a, b) make the gradient of chi2 = sum ((y - ln(k^3 (a - b ln k))) / s)^2
    vanish (J^T W r = 0, J as in the module docstring), and the reported chi2 is that sum at (a, b)."""
    gamma = K ** 3 * (2.0 - 0.5 * LK) * np.exp(EPS_NOISE)
    f = laws.fit_damping_laws(K, gamma, 0.05 * gamma, 2).fit("log_enhanced")
    a, b = f.values
    g = a - b * LK
    r = (np.log(gamma) - 3 * LK - np.log(g)) / 0.05
    assert f.chi2 == pytest.approx(float(np.sum(r * r)), rel=1e-10)
    grad = np.array([np.sum(r / g), np.sum(-LK * r / g)]) / 0.05
    # each term is at most |r| / (g s) ~ 5 / 0.05 = 100; a gradient of 1e-6 moves chi2 by < 1e-12 of it
    assert np.all(np.abs(grad) < 1e-6)
    assert f.chi2 > 1.0                                     # the noise is seen: scale chi2 / 1 applies


@pytest.mark.parametrize("gamma, sigma, match", [
    ([1.0, 2.0], [1.0, 1.0, 1.0], r"^gamma must be a 1-D array of 3 values, got shape \(2,\)$"),
    ([1.0, 2.0, 3.0], [1.0, 1.0], r"^sigma must be a 1-D array of 3 values, got shape \(2,\)$"),
    ([1.0, -2.0, 3.0], [1.0, 1.0, 1.0], r"^gamma must be > 0, got -2.0 at index 1$"),
    ([1.0, 2.0, 3.0], [1.0, 0.0, 1.0], r"^sigma must be > 0, got 0.0 at index 1$"),
    ([1.0, 2.0, 3.0], [1.0, np.inf, 1.0], r"^sigma has a non-finite value inf at index 1$"),
    ([1.0, np.nan, 3.0], [1.0, 1.0, 1.0], r"^gamma has a non-finite value nan at index 1$"),
])
def test_damping_refusals_name_the_input(gamma, sigma, match):
    with pytest.raises(ValueError, match=match):
        laws.fit_damping_laws(K, gamma, sigma, 2)
