"""grainmech.derive.average and grainmech.derive.tensors against sympy.integrate and numerical quadrature."""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from grainmech.derive import average, tensors
from grainmech.derive.density import parse_density

T = sp.Symbol("t", real=True)


@pytest.mark.parametrize("p,q", [(0, 0), (2, 0), (0, 2), (4, 0), (2, 2), (4, 2), (3, 1), (6, 0), (1, 0)])
def test_moments_match_sympy_integrate(p, q):
    ref = sp.integrate(sp.cos(T) ** p * sp.sin(T) ** q, (T, 0, 2 * sp.pi)) / (2 * sp.pi)
    assert sp.simplify(average.moment(p, q) - ref) == 0


def test_monomial_average_with_harmonics_matches_quadrature():
    # xi = (1/2pi)(1 + a2 cos 2t + b2 sin 2t + a4 cos 4t + b4 sin 4t + a6 cos 6t + b6 sin 6t)
    h = {"a2": 0.3, "b2": -0.2, "a4": 0.1, "b4": 0.05, "a6": -0.07, "b6": 0.02}
    xi = lambda t: (1 + sum(h[f"a{m}"] * np.cos(m * t) + h[f"b{m}"] * np.sin(m * t) for m in (2, 4, 6))) / (2 * np.pi)
    subs = {average.HARMONIC_SYMBOLS[m][k]: h[f"{'ab'[k]}{m}"] for m in (2, 4, 6) for k in (0, 1)}
    for p, q in [(4, 0), (3, 1), (2, 2), (1, 3), (6, 0), (5, 1), (3, 3), (2, 4)]:
        got = float(average.monomial_average(p, q).subs(subs))
        # equispaced trapezoid rule: exact for trigonometric polynomials of degree < 64
        t = np.arange(64) * (2 * np.pi / 64)
        ref = float(np.mean(np.cos(t) ** p * np.sin(t) ** q * xi(t)) * 2 * np.pi)
        assert got == pytest.approx(ref, rel=1e-12, abs=1e-14)


def test_parameter_named_like_a_harmonic_is_not_substituted_twice():
    # xi = (1 + a4 cos 2t)/(2 pi): its a2 is the parameter a4 and its a4 harmonic is 0
    d = parse_density("(1 + a4*cos(2*t))/(2*pi)")
    cf = tensors.closed_forms(d.harmonics().coeffs)
    val = 0.4
    (a4,) = d.params
    got = float(cf.C_M[0, 0].subs({a4: val, tensors.k_n: 1, tensors.k_s: 0, tensors.l: 1, tensors.N_p: 1}))
    # C^M_1111 with k_s = 0: <cos^4 t> under xi, by quadrature
    ref = quad(lambda t: np.cos(t) ** 4 * (1 + val * np.cos(2 * t)) / (2 * np.pi), 0, 2 * np.pi, epsrel=1e-13)[0]
    assert got == pytest.approx(ref, rel=1e-12)
