"""The pieces of runtime/mechanics/spectral.py against values written out by hand.

References (none computed by the module under test):
- the Lanczos coefficients of ``diag(0, 1, ..., N - 1)`` from the uniform vector: the recurrence of the discrete
  Chebyshev polynomials, ``alpha_j = (N - 1)/2``, ``beta_j^2 = j^2 (N^2 - j^2) / (4 (4 j^2 - 1))``, and an
  invariant subspace after ``N`` steps;
- the Gauss measure of a 2 x 2 tridiagonal ``[[a, b], [b, c]]``: nodes ``(a + c)/2 +- sqrt(((a - c)/2)^2 + b^2)``,
  weights ``b^2 / (b^2 + (theta - a)^2)``;
- a Lorentzian of full width ``eta``: ``2 / (pi eta)`` per unit weight at its centre, half that at ``+- eta/2``;
- the four-grain hexagonal cell ``hexagonal(2, 2)`` with central springs along its mirror line x1: the Bloch matrix
  ``sum_b 2 k_n (1 - cos k.n_b) n_b n_b / m`` of the one-grain primitive cell (tests/test_spectral.py), diagonal
  there, and the test vectors' cosine and sine weights ``(1/4) sum_g cos^2(k.x_g)`` at the four sites by hand;
- the exact words of every refusal.
"""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import hexagonal_dynamical_matrix

from grainmech.runtime.assembly import hexagonal
from grainmech.runtime.mechanics import spectral as spf
from grainmech.runtime.mechanics.dispersion import bloch_system

KN = 17.5
RHO = 2650.0
M_GRAIN = RHO * 1e-15 * np.pi * 0.25          # a disk of d = 1 mm, t = 1 mm, kN s^2/mm


def _hex_matrix(k):
    """The central-spring hexagonal lattice's dynamical matrix at ``k`` (d = 1 mm; tests/helpers.py)."""
    return hexagonal_dynamical_matrix(k, KN, M_GRAIN)


def _lorentzian(omega, nodes, weights, eta):
    h = 0.5 * eta
    return np.sum(weights * (h / np.pi) / ((np.asarray(omega)[..., None] - nodes) ** 2 + h * h), axis=-1)


# --- polarisations and the reciprocal lattice -------------------------------------------------------------------

def test_polarisation_vectors_by_hand():
    e = spf.polarisation_vectors([3.0, 4.0])
    assert list(e) == ["longitudinal", "transverse"]
    np.testing.assert_allclose(e["longitudinal"], [0.6, 0.8], rtol=0, atol=1e-16)       # k / |k|, |k| = 5
    np.testing.assert_allclose(e["transverse"], [-0.8, 0.6], rtol=0, atol=1e-16)        # (-n_2, n_1)
    e3 = spf.polarisation_vectors([1.0, 2.0, 2.0])
    assert list(e3) == ["longitudinal", "transverse1", "transverse2"]
    n, t1, t2 = e3["longitudinal"], e3["transverse1"], e3["transverse2"]
    np.testing.assert_allclose(n, [1 / 3, 2 / 3, 2 / 3], rtol=0, atol=1e-16)          # |k| = 3
    # an orthonormal right-handed frame (n, t1, t2): n x t1 = t2; round-off of unit vectors, a few ulps
    np.testing.assert_allclose(np.array([n, t1, t2]) @ np.array([n, t1, t2]).T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(np.cross(n, t1), t2, atol=1e-15)


def test_lattice_coordinates_of_an_oblique_cell():
    cell = np.array([[2.0, 0.5], [0.0, 1.5]])                 # columns a_1 = (2, 0), a_2 = (0.5, 1.5)
    k = np.array([0.3, -0.7])
    # n_i = a_i . k / 2 pi written out per column
    want = np.array([2.0 * 0.3, 0.5 * 0.3 + 1.5 * -0.7]) / (2 * np.pi)
    np.testing.assert_allclose(spf.lattice_coordinates(cell, k), want, rtol=1e-15)
    np.testing.assert_allclose(spf.lattice_coordinates(cell.tolist(), k.tolist()), want, rtol=1e-15)


def test_check_wavevector_words_and_tolerance():
    cell = np.array([[2.0, 0.5], [0.0, 1.5]])
    b = 2 * np.pi * np.linalg.inv(cell).T                     # a_i . b_j = 2 pi delta_ij
    k = b @ np.array([1.0, -2.0])
    out = spf.check_wavevector(cell, list(k))
    assert isinstance(out, np.ndarray) and out.dtype == float
    np.testing.assert_array_equal(out, k)
    off = k + b @ np.array([2e-9, 0.0])                       # coordinate 1 off by 2e-9
    with pytest.raises(ValueError, match="within 1e-09"):
        spf.check_wavevector(cell, off)
    np.testing.assert_array_equal(spf.check_wavevector(cell, off, tol=1e-8), off)
    bad = b @ np.array([1.4, -2.0])
    # the nearest lattice vector is b (1, -2): written with 10 significant digits
    near = b @ np.array([1.0, -2.0])
    text = "(" + ", ".join(f"{x:.10g}" for x in near) + ")"
    with pytest.raises(ValueError, match=re.escape(f"the nearest lattice vector is {text} 1/mm")):
        spf.check_wavevector(cell, bad)
    with pytest.raises(ValueError, match=re.escape("are not integers within 0.1;")):
        spf.check_wavevector(cell, bad, tol=0.1)
    with pytest.raises(ValueError, match="^" + re.escape("wave vector must be two numbers in 1/mm, got 'ab'")):
        spf.check_wavevector(cell, "ab")
    with pytest.raises(ValueError, match="^" + re.escape("wave vector must be two finite numbers in 1/mm, got [1.0, 2.0, "
                                                   "3.0]")):
        spf.check_wavevector(cell, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="^" + re.escape("wave vector must be two finite numbers in 1/mm, got [inf, 0.0]")):
        spf.check_wavevector(cell, [np.inf, 0.0])
    with pytest.raises(ValueError, match="^" + re.escape("wave vector must be three finite numbers in 1/mm")):
        spf.check_wavevector(np.eye(3), [1.0, 2.0])
    with pytest.raises(ValueError, match="^" + re.escape("wave vector (0, 0) 1/mm is the zero of the reciprocal lattice: a "
                                                   "plane wave at k = 0 is a rigid translation")):
        spf.check_wavevector(cell, [0.0, 0.0])
    # a vector within the tolerance of zero is the zero vector too
    with pytest.raises(ValueError, match="is the zero of the reciprocal lattice"):
        spf.check_wavevector(cell, b @ np.array([1e-10, 0.0]))


def test_lattice_wavevectors_refusals_name_the_shortest_reciprocal_vector():
    cell = np.array([[2.0, 0.5], [0.0, 1.5]])
    b = 2 * np.pi * np.linalg.inv(cell).T
    shortest = min(np.hypot(*b[:, 0]), np.hypot(*b[:, 1]))
    with pytest.raises(ValueError, match="^" + re.escape(f"|k| = 0.1 1/mm is nearer to k = 0 than to any other vector of "
                                                   f"the cell's reciprocal lattice (shortest {shortest:.6g} 1/mm)")):
        spf.lattice_wavevectors(cell, 0.0, [7.0, 0.1])
    for angle, mags in ((np.nan, [1.0]), (0.0, []), (0.0, [[1.0]]), (0.0, [-1.0]), (0.0, [0.0]), (0.0, [np.inf]),
                        (np.inf, 1.0)):
        with pytest.raises(ValueError, match=r"^lattice_wavevectors needs a finite angle and positive finite \|k\|"):
            spf.lattice_wavevectors(cell, angle, mags)
    got = spf.lattice_wavevectors(cell, 90.0, 7.0)            # a scalar |k| is one magnitude
    assert got.shape == (1, 2)


# --- the recursion and its quadrature ----------------------------------------------------------------------------

def test_lanczos_on_equally_spaced_nodes_is_the_discrete_chebyshev_recurrence():
    N = 4
    A = np.diag(np.arange(N, dtype=float))
    V0 = np.stack([3.0 * np.ones(N), [1.0, 1.0, 0.0, 0.0]], axis=1)   # scaling does not matter; column 2: {0, 1}
    alpha, beta, steps = spf.lanczos(A, V0, 6, 3.0)
    assert alpha.shape == beta.shape == (6, 2)
    j = np.arange(1, N)
    # uniform weights on 0..N-1: alpha_j = (N - 1)/2, beta_j^2 = j^2 (N^2 - j^2) / (4 (4 j^2 - 1)); then the Krylov
    # space is the whole space (beta_N = 0 to round-off, below 1e-12 |A|): round-off of a few ulps of |A| = 3
    np.testing.assert_allclose(alpha[:N, 0], 1.5, rtol=0, atol=1e-14)
    np.testing.assert_allclose(beta[:N - 1, 0] ** 2, j**2 * (N**2 - j**2) / (4.0 * (4.0 * j**2 - 1.0)), rtol=1e-14)
    # the second column spans the eigenvectors of 0 and 1: alpha = 1/2, 1/2, beta_1 = 1/2, invariant after 2 steps
    np.testing.assert_allclose(alpha[:2, 1], 0.5, rtol=0, atol=1e-15)
    np.testing.assert_allclose(beta[0, 1], 0.5, rtol=1e-15)
    assert steps.tolist() == [4, 2]
    assert beta[N - 1, 0] <= 1e-12 * 3.0 and beta[1, 1] <= 1e-12 * 3.0
    # after a column stops its coefficients stay zero
    assert np.all(alpha[N:, 0] == 0) and np.all(beta[N:, 0] == 0)
    assert np.all(alpha[2:, 1] == 0) and np.all(beta[2:, 1] == 0)


def test_lanczos_stops_where_beta_falls_below_the_tolerance_times_the_norm_bound():
    A = np.diag(np.arange(4, dtype=float))
    # INVARIANT_TOL * 1e12 = 1: beta_1 = sqrt(1.25) > 1 goes on, beta_2 = sqrt(0.8) <= 1 stops after step 2
    alpha, beta, steps = spf.lanczos(A, np.ones((4, 1)), 5, 1e12)
    assert steps.tolist() == [2]
    np.testing.assert_allclose(beta[:2, 0] ** 2, [1.25, 0.8], rtol=1e-14)
    assert np.all(alpha[2:] == 0) and np.all(beta[2:] == 0)
    # with the bound just below beta_2 / INVARIANT_TOL step 2 goes on, and beta_3 = sqrt(0.45) stops it after step 3
    _, _, steps = spf.lanczos(A, np.ones((4, 1)), 5, np.sqrt(0.8) / 1e-12 * (1 - 1e-9))
    assert steps.tolist() == [3]
    # a full run without an invariant subspace in reach keeps the requested steps
    _, _, steps = spf.lanczos(np.diag(np.arange(8, dtype=float)), np.ones((8, 1)), 3, 7.0)
    assert steps.tolist() == [3]


def test_lanczos_refusals():
    A = np.eye(3)
    with pytest.raises(ValueError, match="^a Lanczos start vector is zero$"):
        spf.lanczos(A, np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]), 3, 1.0)
    B = np.array([[1.0, np.nan, 0.0], [np.nan, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(FloatingPointError, match="^the Lanczos recursion produced non-finite coefficients$"):
        spf.lanczos(B, np.ones((3, 1)), 3, 1.0)


def test_lanczos_of_the_zero_matrix_stops_after_one_step():
    # beta_1 = 0 = INVARIANT_TOL * 0: an invariant subspace at once (the test is <=), alpha_1 = 0
    alpha, beta, steps = spf.lanczos(np.zeros((3, 3)), np.ones((3, 1)), 4, 0.0)
    assert steps.tolist() == [1] and np.all(alpha == 0) and np.all(beta == 0)


def test_lanczos_refuses_an_overflowing_beta_with_finite_alphas():
    # A = [[0, 1e200], [1e200, 0]] from e_1, one step: alpha_1 = 0 (finite), beta_1 = sqrt(1e400) = inf
    A = np.array([[0.0, 1e200], [1e200, 0.0]])
    with np.errstate(over="ignore", invalid="ignore"), \
            pytest.raises(FloatingPointError, match="^the Lanczos recursion produced non-finite coefficients$"):
        spf.lanczos(A, np.array([[1.0], [0.0]]), 1, 1e200)


def test_gauss_measure_of_a_two_by_two_tridiagonal():
    a, c, b = 1.0, 3.0, 1.0
    theta, w = spf.gauss_measure(np.array([a, c]), np.array([b]))
    r = np.sqrt(((a - c) / 2) ** 2 + b**2)
    want_t = np.array([(a + c) / 2 - r, (a + c) / 2 + r])                       # 2 -+ sqrt(2)
    np.testing.assert_allclose(theta, want_t, rtol=1e-15)
    np.testing.assert_allclose(w, b**2 / (b**2 + (want_t - a) ** 2), rtol=1e-14)
    np.testing.assert_allclose(w.sum(), 1.0, rtol=1e-15)
    t1, w1 = spf.gauss_measure(np.array([2.5]), np.zeros(0))
    assert t1.tolist() == [2.5] and w1.tolist() == [1.0]
    # the one-node measure is a copy: changing it leaves the input alone
    src = np.array([2.5])
    t1, _ = spf.gauss_measure(src, np.zeros(0))
    t1[0] = 0.0
    assert src[0] == 2.5


# --- line shape --------------------------------------------------------------------------------------------------

def test_broadened_is_a_unit_area_lorentzian_of_full_width_eta():
    eta = 0.4
    S = spf.broadened(np.array([3.0]), np.array([0.25]), np.array([3.0, 3.2, 2.8]), eta)
    # 0.25 * 2 / (pi eta) at the centre, half of it at +- eta/2
    np.testing.assert_allclose(S, 0.25 * 2 / (np.pi * eta) * np.array([1.0, 0.5, 0.5]), rtol=1e-15)
    # more nodes than one block of 4096, omega of shape [2, 3]: the sum written out in the test; rounding of a sum
    # of 5000 positive terms
    rng = np.random.default_rng(3)
    nodes, weights = rng.uniform(0, 10, 5000), rng.uniform(0, 1, 5000)
    om = np.array([[0.0, 2.0, 5.0], [7.5, 9.9, 12.0]])
    got = spf.broadened(nodes, weights, om, 0.3)
    assert got.shape == (2, 3)
    np.testing.assert_allclose(got, _lorentzian(om, nodes, weights, 0.3), rtol=1e-12)


def test_peak_and_width_of_one_delta_anywhere_on_the_axis():
    eta = 0.2
    h = eta / 2
    # a delta: peak at the node, FWHM = eta, so gamma = 0; root finding to 1e-14 relative
    # (the last: inside the search grid's first step, 1.8 / 2047 rad/s, so the maximum's bracket starts at 0)
    for w0, hi in ((3.0, 5.0), (3.0, 3.0), (0.3 * h, 1.0), (0.4 * 1.8 / 2047, 1.0)):
        wp, g = spf.peak_and_width(np.array([w0]), np.array([1.0]), eta, hi)
        assert abs(wp - w0) <= 1e-12 * max(w0, eta), (w0, wp)
        assert abs(g) <= 1e-10 * eta, (w0, g)
    # on a scale of 1e-6 rad/s (eta = 1e-7) the half maxima are found relative to it, not to 1e-12 rad/s absolute
    wp, g = spf.peak_and_width(np.array([1e-6]), np.array([1.0]), 1e-7, 2e-6)
    assert abs(wp - 1e-6) <= 1e-12 * 1e-6 and abs(g) <= 1e-9 * 1e-7
    # at 0.3 h the half maximum is not reached below the peak (S(0) = S_max / 1.09): the width is twice the upper
    # half width, h, and gamma is 0 again (checked above); at 0 itself the peak is the grid's first point
    wp, g = spf.peak_and_width(np.array([0.0]), np.array([1.0]), eta, 1.0)
    assert wp == 0.0 and abs(g) <= 1e-10 * eta


def test_the_larger_of_two_nearly_equal_lines_is_found_between_grid_points():
    # weights 0.5001 and 0.4999, eta = 1e-4 on [0, 3]: the search grid (200 000 points, 0.15 eta apart) holds a sample
    # at the lighter line's centre and none within 0.5 eta / 8 of the heavier one's, where S_eta is 2 % lower than at
    # its centre: the heavier line is the larger maximum (by 2e-4 of it; the other line's tail, (h / Delta)^2 ~ 1e-9,
    # does not change that), found to the root finder's 1e-15 relative; the tail widens it by about (h / Delta)^2 eta
    eta, hi = 1e-4, 3.0
    step = (hi + 4 * eta) / 199_999
    nodes = np.array([68_250.5 * step, 136_500 * step])
    wp, g = spf.peak_and_width(nodes, np.array([0.5001, 0.4999]), eta, hi)
    assert abs(wp - nodes[0]) <= 1e-12 and abs(g) <= 1e-8 * eta


def test_the_lower_half_maximum_of_the_upper_line_is_next_to_it():
    # weights 0.4 at 1 and 0.6 at 2, eta = 0.1: the lower line rises above half the upper one's maximum, so S_eta
    # crosses that level three times below the peak; the width is the upper line's (the crossing next to it), which
    # is eta to (h / Delta)^2 ~ 3e-3 of eta
    wp, g = spf.peak_and_width(np.array([1.0, 2.0]), np.array([0.4, 0.6]), 0.1, 2.0)
    assert abs(wp - 2.0) <= 1e-3 and abs(g) <= 1e-2 * 0.1


def test_peak_and_width_of_two_lines_is_the_larger_one():
    nodes, weights, eta = np.array([1.0, 2.0]), np.array([0.7, 0.3]), 0.1
    wp, g = spf.peak_and_width(nodes, weights, eta, 2.0)
    # the maximum near 1 by dense sampling of the Lorentzian sum written out here (spacing 1e-7 about the node: the
    # other line's tail moves it by ~1e-4 eta), and its two half maxima by bisection on the same sum
    w = np.linspace(0.99, 1.01, 200_001)
    S = _lorentzian(w, nodes, weights, eta)
    want = w[np.argmax(S)]
    assert abs(wp - want) <= 2e-7
    half = 0.5 * _lorentzian(np.array([wp]), nodes, weights, eta)[0]

    def bisect(lo, hi):
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if (_lorentzian(np.array([mid]), nodes, weights, eta)[0] - half) * \
                    (_lorentzian(np.array([lo]), nodes, weights, eta)[0] - half) > 0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    fwhm = bisect(wp + 0.5 * eta + 0.02, wp) - bisect(wp - 0.5 * eta - 0.02, wp)
    # the width of the bisected half maxima to 1e-12 (both roots to ~1e-15)
    assert abs(g - (fwhm - eta)) <= 1e-12
    assert g > 0                                              # the other line's tail widens it


# --- the spectral functions of a small lattice --------------------------------------------------------------------

def _hex4():
    return hexagonal(2, 2)                                    # cell diag(2, sqrt 3) mm, 4 grains, 1 per primitive cell


def test_spectral_functions_of_the_four_grain_lattice_by_hand():
    asm = _hex4()
    k = np.array([np.pi, 0.0])                                # 2 pi / 2: the cell's first reciprocal vector along x1
    D = _hex_matrix(k)
    assert abs(D[0, 1]) <= 1e-12 * D[0, 0]                    # the mirror line: e1 and e2 are the polarisations
    import time

    before = time.perf_counter()
    res = spf.spectral_functions(asm, list(k), k_n=KN, k_s=0.0, rho=RHO, n_steps=10, n_grid=7)
    elapsed = time.perf_counter() - before
    assert [r.polarisation for r in res] == ["longitudinal", "transverse"]
    omega_max = np.sqrt(max(D[0, 0], D[1, 1]))
    eta = spf.BROADENING * omega_max / 10
    for r, w2 in zip(res, (D[0, 0], D[1, 1])):
        w0 = np.sqrt(w2)
        # the sites' phases k.x_g = 0, pi, pi/2, 3 pi/2: cosine and sine parts each carry weight
        # (1/4) sum cos^2 = (1/4) sum sin^2 = 1/2, each one node at the Bloch frequency
        np.testing.assert_allclose(r.nodes, [w0, w0], rtol=1e-12)
        np.testing.assert_allclose(r.weights, [0.5, 0.5], rtol=1e-13)
        np.testing.assert_allclose(r.omega, w0, rtol=1e-12)
        assert abs(r.gamma) <= 1e-9 * r.eta
        np.testing.assert_allclose(r.eta, eta, rtol=1e-12)
        np.testing.assert_allclose(r.grid, np.linspace(0.0, omega_max, 7), rtol=1e-12)
        np.testing.assert_allclose(r.S, _lorentzian(r.grid, np.array([w0]), np.array([1.0]), eta), rtol=1e-11)
        np.testing.assert_array_equal(r.wavevector, k)
        d = r.diagnostics
        assert d["n_steps"] == [1, 1] and d["n_steps_requested"] == 10
        np.testing.assert_allclose(d["omega_max"], omega_max, rtol=1e-12)
        assert d["weight_at_zero"] == 0.0
        np.testing.assert_allclose(d["weight_total"], 1.0, rtol=1e-14)
        assert (d["n_dofs"], d["n_grains"]) == (8, 4)
        np.testing.assert_allclose(d["omega_coarse"], w0, rtol=1e-12)
        assert abs(d["gamma_coarse"]) <= 1e-9 * r.eta
        assert r.omega_error <= 1e-12 * w0 and r.gamma_error <= 1e-9 * r.eta
        assert d["method"] == "Lanczos (no reorthogonalisation) on M^-1/2 K(0) M^-1/2, cosine and sine waves"
        assert 0 <= d["lanczos_seconds"] <= d["seconds"] <= elapsed
        out = r.to_dict()
        assert list(out) == ["wavevector", "polarisation", "units", "omega", "omega_error", "gamma", "gamma_error",
                             "eta", "diagnostics", "nodes", "weights", "grid", "S"]
        assert out["units"] == {"wavevector": "1/mm", "omega": "rad/s", "S": "s/rad"}
        assert out["wavevector"] == k.tolist() and out["polarisation"] == r.polarisation
        assert (out["omega"], out["gamma"], out["eta"]) == (r.omega, r.gamma, r.eta)
        assert (out["omega_error"], out["gamma_error"]) == (r.omega_error, r.gamma_error)
        assert out["nodes"] == r.nodes.tolist() and out["weights"] == r.weights.tolist()
        assert out["grid"] == r.grid.tolist() and out["S"] == r.S.tolist() and out["diagnostics"] is d
        assert list(r.to_dict(measure=False)) == list(out)[:9]


def test_a_sine_part_that_vanishes_on_every_grain_gets_no_recursion():
    asm = _hex4()
    k = np.array([2 * np.pi, 0.0])                            # phases 0, 2 pi, pi, 3 pi: sin(k.x_g) = 0 on every grain
    D = _hex_matrix(k)
    # by hand: the bond along x1 has 1 - cos(2 pi) = 0, the two at 60 degrees 1 - cos(pi) = 2: D = diag(2, 6) k_n / m
    np.testing.assert_allclose(np.diag(D), [2 * KN / M_GRAIN, 6 * KN / M_GRAIN], rtol=1e-12)
    r = spf.spectral_function(asm, k, k_n=KN, k_s=0.0, rho=RHO, polarisation="transverse", n_steps=4, eta=5e5)
    assert r.diagnostics["n_steps"] == [1, 0]
    np.testing.assert_allclose(r.nodes, [np.sqrt(6 * KN / M_GRAIN)], rtol=1e-12)
    np.testing.assert_allclose(r.weights, [1.0], rtol=1e-14)
    assert r.eta == 5e5 and isinstance(r.eta, float)
    # omega_max over every column of the sweep, here the transverse one only
    np.testing.assert_allclose(r.diagnostics["omega_max"], np.sqrt(6 * KN / M_GRAIN), rtol=1e-12)


def test_spectral_functions_refusals_have_exact_words():
    asm = _hex4()
    k = [np.pi, 0.0]
    kw = dict(k_n=KN, k_s=0.0)
    for steps in (1, True, 3.0, "4"):
        with pytest.raises(ValueError, match="^" + re.escape(f"n_steps must be an integer >= 2, got {steps!r}")):
            spf.spectral_functions(asm, k, n_steps=steps, **kw)
    for eta in (0.0, -1.0, np.inf, np.nan, True, "1"):
        with pytest.raises(ValueError, match="^" + re.escape(f"eta must be a positive finite broadening in rad/s, got "
                                                       f"{eta!r}")):
            spf.spectral_functions(asm, k, eta=eta, **kw)
    for n_grid in (1, True, 3.0):
        with pytest.raises(ValueError, match="^" + re.escape(f"n_grid must be an integer >= 2, got {n_grid!r}")):
            spf.spectral_functions(asm, k, n_grid=n_grid, **kw)
    with pytest.raises(ValueError, match="^" + re.escape("the spectral function needs a 2-D or 3-D periodic cell (disks or "
                                                   "spheres), got a cell of shape None")):
        spf.spectral_functions(SimpleNamespace(cell=None), k, **kw)
    with pytest.raises(ValueError, match=re.escape("got a cell of shape [4, 4]")):
        spf.spectral_functions(SimpleNamespace(cell=np.eye(4)), k, **kw)
    with pytest.raises(ValueError, match=re.escape("got a cell of shape None")):
        spf.spectral_functions(object(), k, **kw)
    with pytest.raises(ValueError, match="^" + re.escape("unknown polarisation 'transverse1'; expected 'longitudinal' or "
                                                   "'transverse'") + "$"):
        spf.spectral_functions(asm, k, polarisations=["transverse1"], **kw)
    for pols in ((), ("transverse", "transverse")):
        with pytest.raises(ValueError, match="^" + re.escape(f"polarisations must be distinct and not empty, got {pols!r}")):
            spf.spectral_functions(asm, k, polarisations=pols, **kw)
    # an integer eta and n_steps / n_grid of numpy's integer type are accepted; a string is one polarisation
    r = spf.spectral_functions(asm, k, eta=2, n_steps=np.int64(3), n_grid=np.int32(2), polarisations="transverse",
                               **kw)
    assert len(r) == 1 and r[0].eta == 2.0 and r[0].grid.size == 2 and r[0].diagnostics["n_steps_requested"] == 3
    # the smallest accepted values: 2 steps, an eta below 1 rad/s, 2 grid points
    r = spf.spectral_functions(asm, k, eta=0.5, n_steps=2, n_grid=2, **kw)
    assert r[0].eta == 0.5 and r[0].diagnostics["n_steps_requested"] == 2 and r[0].grid.size == 2


def test_plane_waves_refuse_an_unknown_polarisation():
    bs = bloch_system(_hex4(), k_n=KN, k_s=0.0, rho=RHO)
    with pytest.raises(ValueError, match="^" + re.escape("unknown polarisation 'shear'; expected 'longitudinal' or "
                                                   "'transverse'") + "$"):
        spf.plane_waves(bs, [np.pi, 0.0], ("shear",))
    V = spf.plane_waves(bs, [np.pi, 0.0])                     # the default: both polarisations, cos and sin each
    assert V.shape == (8, 4)


# --- the one-polarisation wrapper passes every option on ------------------------------------------------------------

def _dense_moments(K, mass, v, p_max):
    """``v^H Kt^p v`` for ``p = 0..p_max`` from dense ``eigh`` of ``Kt = M^-1/2 K M^-1/2`` written here."""
    s = 1.0 / np.sqrt(mass)
    lam, psi = np.linalg.eigh((s[:, None] * K * s[None, :]).real)
    w = np.abs(psi.T @ v) ** 2
    return np.array([np.sum(w * lam**p) for p in range(p_max + 1)]), lam.max()


def _code_moments(r, p_max):
    return np.array([np.sum(r.weights * r.nodes ** (2 * p)) for p in range(p_max + 1)])


def test_spectral_function_of_disks_passes_k_ns_G_rho_bloch_and_n_grid():
    asm = _hex4()
    k = np.array([np.pi, 2 * np.pi / np.sqrt(3.0)])           # b_1 + b_2: off the mirror lines
    rho = 3000.0
    for kw in (dict(k_ns=2.0, G=1.5, rho=rho), dict()):       # the second: the defaults k_ns = G = 0, rho = 2650
        bs = bloch_system(asm, k_n=KN, k_s=8.75, **{"k_ns": 0.0, "G": 0.0, "rho": 2650.0, **kw})
        B = (bs.B_a + bs.B_b).toarray()
        K = B.T @ bs.system.D.toarray() @ B                   # K(0) = B^T D B (eq. 23 at zero wave vector)
        # the transverse test vector by hand: sqrt(m_g / sum m) e exp(i k.x_g) on u1, u2; e = (-k2, k1)/|k|
        e = np.array([-k[1], k[0]]) / np.linalg.norm(k)
        grain = bs.system.dofs // 3
        trans = bs.kind < 2
        total = bs.mass[bs.kind == 0].sum()
        v = np.where(trans, np.sqrt(bs.mass / total) * e[np.minimum(bs.kind, 1)], 0.0) \
            * np.exp(1j * (bs.system.centres[grain] @ k))
        want, lam_max = _dense_moments(K, bs.mass, v, 4)
        scale = lam_max ** np.arange(5)
        r = spf.spectral_function(asm, k, k_n=KN, k_s=8.75, polarisation="transverse", n_steps=30, n_grid=5, **kw)
        # 12 DOFs: 30 steps hold the whole measure; its moments to round-off of |Kt|^p (1e-12 of each scale)
        np.testing.assert_allclose(_code_moments(r, 4) / scale, want / scale, rtol=0, atol=1e-12)
        assert r.grid.size == 5 and r.polarisation == "transverse"
        # a prebuilt Bloch system: the assembly and the constants are not read
        rb = spf.spectral_function(None, k, k_n=None, k_s=None, polarisation="transverse", n_steps=30, bloch=bs)
        np.testing.assert_allclose(_code_moments(rb, 4) / scale, want / scale, rtol=0, atol=1e-12)
        assert rb.grid.size == 1024                           # the default n_grid
    assert spf.spectral_functions(asm, k, k_n=KN, k_s=0.0, n_steps=4)[0].grid.size == 1024
    # the default polarisation is the longitudinal one
    assert spf.spectral_function(asm, k, k_n=KN, k_s=0.0, n_steps=4).polarisation == "longitudinal"


def test_spectral_function_of_spheres_passes_G_and_G_t():
    from test_dispersion_3d import dense_bloch, sphere_mass

    from grainmech.runtime.assembly import from_spec

    # three cells a side: k.a = 2 pi / 3 (at 2 cells every lattice vector sits where the translation-rotation
    # coupling, ~ sin k.a, vanishes, and G_t would not reach the wave)
    asm = from_spec("sc:3:3:3")
    L = asm.cell[0, 0]
    k = 2 * np.pi / L * np.array([1.0, 1.0, 0.0])
    # transverse1 is z here (tangent_frame's rule: the axis of the smallest |n_k|): u_z couples to the rotations
    # about x and y through the shear of the y and x bonds, and those rotations twist the x and y bonds (G_t)
    e = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(spf.polarisation_vectors(k)["transverse1"], e, atol=1e-16)
    m = sphere_mass(asm.radii)
    v = np.zeros(6 * asm.n_grains, dtype=complex)
    for g in range(asm.n_grains):
        v[6 * g:6 * g + 3] = np.sqrt(m[g] / m.sum()) * e * np.exp(1j * (k @ asm.centres[g]))
    prev = None
    for G, G_t in ((0.3, 0.2), (0.3, 0.9)):
        K, M = dense_bloch(asm, np.zeros(3), k_n=KN, k_s=8.75, G=G, G_t=G_t)
        want, lam_max = _dense_moments(K, M, v, 4)
        scale = lam_max ** np.arange(5)
        r = spf.spectral_function(asm, k, k_n=KN, k_s=8.75, G=G, G_t=G_t, polarisation="transverse1", n_steps=200)
        # 162 DOFs: 200 steps hold the whole measure; moments to 1e-12 of each scale (round-off of |Kt|^p)
        np.testing.assert_allclose(_code_moments(r, 4) / scale, want / scale, rtol=0, atol=1e-12)
        if prev is not None:                                  # G_t is seen by this wave: the reference moves
            assert np.abs(want - prev).max() > 1e-6 * np.abs(want).max()
        prev = want


# --- two deltas: the coarse measure of the first m/2 steps, the sine column that vanishes, sorting ----------------

def _peak_and_fwhm(nodes, weights, eta, near):
    """The maximum of the Lorentzian sum written here near ``near`` (bounded Brent search, to 1e-4 rad/s) and its
    full width at half maximum by bisection on each side (to round-off)."""
    from scipy.optimize import minimize_scalar

    def S(x):
        return float(_lorentzian(np.array([x]), nodes, weights, eta)[0])
    wp = minimize_scalar(lambda x: -S(x), bounds=(near - eta, near + eta), method="bounded",
                         options={"xatol": 1e-4}).x
    half = 0.5 * S(wp)

    def cross(inside, outside):
        for _ in range(200):
            mid = 0.5 * (inside + outside)
            inside, outside = (mid, outside) if S(mid) > half else (inside, mid)
        return 0.5 * (inside + outside)
    return wp, cross(wp, wp + 2 * eta) - cross(wp, wp - 2 * eta)


def test_two_deltas_and_their_coarse_measure_against_the_lorentzian_sum_by_hand():
    asm = _hex4()
    k = np.array([np.pi, 2 * np.pi / np.sqrt(3.0)])           # b_1 + b_2: off the mirror lines
    w2, a = np.linalg.eigh(_hex_matrix(k))
    e = k / np.linalg.norm(k)
    nodes, weights = np.sqrt(w2), (e @ a) ** 2                # 5.02e6, 6.48e6 rad/s; weights 4/7, 3/7
    eta = 2e5
    r = spf.spectral_function(asm, k, k_n=KN, k_s=0.0, rho=RHO, n_steps=4, eta=eta)
    # a two-dimensional invariant subspace: each column stops after 2 steps, and the coarse measure (the first
    # m/2 = 2 steps) is the same two deltas, broadened by 2 eta
    assert r.diagnostics["n_steps"] == [2, 2]
    assert r.nodes.shape == (4,) and np.all(np.diff(r.nodes) >= 0)           # ascending
    np.testing.assert_allclose(r.nodes, np.repeat(nodes, 2), rtol=1e-12)
    for i in range(2):
        np.testing.assert_allclose(r.weights[2 * i:2 * i + 2].sum(), weights[i], rtol=0, atol=1e-12)
    wp, fwhm = _peak_and_fwhm(nodes, weights, eta, nodes[0])
    wc, fwhm_c = _peak_and_fwhm(nodes, weights, 2 * eta, nodes[0])
    # the maxima to the search's 1e-4 rad/s and the root finders' 1e-14 relative: 1e-9 of omega (5e-3 rad/s);
    # the other line's tail moves them by 24 and 390 rad/s (h^4 / Delta^3), far beyond that
    tol = 1e-9 * nodes[0]
    assert abs(r.omega - wp) <= tol and abs(r.diagnostics["omega_coarse"] - wc) <= tol
    assert abs(wp - wc) > 100.0
    assert abs(r.gamma - (fwhm - eta)) <= tol and abs(r.diagnostics["gamma_coarse"] - (fwhm_c - 2 * eta)) <= tol
    assert abs(r.omega_error - abs(wp - wc)) <= 2 * tol
    assert abs(r.gamma_error - abs((fwhm - eta) - (fwhm_c - 2 * eta))) <= 2 * tol
    # three steps: the coarse measure is one step, one node per column at the plane wave's Rayleigh quotient
    # e.D.e (a one-grain primitive cell maps each cosine or sine wave to the same wave of polarisation D e)
    r3 = spf.spectral_function(asm, k, k_n=KN, k_s=0.0, rho=RHO, n_steps=3, eta=eta)
    np.testing.assert_allclose(r3.diagnostics["omega_coarse"], np.sqrt(e @ _hex_matrix(k) @ e), rtol=1e-12)
    assert abs(r3.diagnostics["gamma_coarse"]) <= 1e-9 * eta


def test_a_vanishing_sine_column_beside_a_cosine_column_of_two_nodes():
    asm = _hex4()
    # k = (2 pi, 4 pi / sqrt 3): k.x_g = 0, 2 pi, 3 pi, 5 pi at the four sites (sine zero), and off the mirror lines
    k = np.array([2 * np.pi, 4 * np.pi / np.sqrt(3.0)])
    w2, a = np.linalg.eigh(_hex_matrix(k))
    e = k / np.linalg.norm(k)
    r = spf.spectral_function(asm, k, k_n=KN, k_s=0.0, rho=RHO, n_steps=6)
    assert r.diagnostics["n_steps"] == [2, 0]
    np.testing.assert_allclose(r.nodes, np.sqrt(w2), rtol=1e-12)
    np.testing.assert_allclose(r.weights, (e @ a) ** 2, rtol=0, atol=1e-12)
    assert np.all((e @ a) ** 2 > 0.1)                         # two nodes of weight


def test_a_soft_lattice_below_one_rad_per_second():
    # k_n = 1e-20 kN/mm: omega^2 = k_n / m ~ 1e-8 (rad/s)^2, every node below 1 rad/s; still a positive measure
    asm = _hex4()
    k = np.array([np.pi, 0.0])
    D = _hex_matrix(k) * (1e-20 / KN)
    r = spf.spectral_function(asm, k, k_n=1e-20, k_s=0.0, rho=RHO, n_steps=4)
    np.testing.assert_allclose(r.nodes, [np.sqrt(D[0, 0])] * 2, rtol=1e-12)
    assert r.nodes.max() < 1.0
    # the peak and the half maxima are found relative to the scale (1e-4 rad/s here), not to 1e-12 rad/s absolute
    np.testing.assert_allclose(r.omega, np.sqrt(D[0, 0]), rtol=1e-12)
    assert abs(r.gamma) <= 1e-9 * r.eta


def _with_D(bs, D):
    import dataclasses

    return dataclasses.replace(bs, system=dataclasses.replace(bs.system, D=D))


def test_a_stiffness_without_positive_frequency_or_with_a_negative_one_is_refused():
    import scipy.sparse as sps

    bs = bloch_system(_hex4(), k_n=KN, k_s=0.0, rho=RHO)
    k = [np.pi, 2 * np.pi / np.sqrt(3.0)]
    with pytest.raises(FloatingPointError, match=r"^the spectral measure has no positive frequency: K\(0\) carries no "
                                                 r"stiffness$"):
        spf.spectral_function(None, k, k_n=None, k_s=None, n_steps=4, bloch=_with_D(bs, bs.system.D * 0.0))
    # one contact's normal stiffness made -10 k_n: K(0) indefinite, with weight of the plane wave on a negative mode
    d = bs.system.D.diagonal().copy()
    d[0] = -10 * KN
    with pytest.raises(FloatingPointError, match=r"^negative omega\^2 = -\d\.\d{3}e\+\d\d in the spectral measure: "
                                                 r"K\(0\) is not positive semi-definite$"):
        spf.spectral_function(None, k, k_n=None, k_s=None, n_steps=8, bloch=_with_D(bs, sps.diags(d).tocsr()))


def test_the_weight_at_zero_is_the_plane_waves_share_of_the_uniform_translations():
    from grainmech.runtime.assembly import paper_assembly

    # assembly C (10 equal disks, a cell with vacancies): the zero modes are the two uniform translations
    # t_i = sqrt(m) e_i / sqrt(M), so the weight at omega = 0 is sum_i |<v, t_i>|^2 = |sum_g m_g exp(i k.x_g)|^2 / M^2
    asm = paper_assembly("C")
    b = 2 * np.pi * np.linalg.inv(asm.cell).T
    k = b @ np.array([1.0, 0.0])
    m = asm.radii**2
    want = abs(np.sum(m * np.exp(1j * (asm.centres @ k)))) ** 2 / m.sum() ** 2
    assert want > 0.01
    r = spf.spectral_function(asm, k, k_n=KN, k_s=8.75, rho=RHO, n_steps=40)
    # the Gauss nodes of the zero modes lie within 1e-6 omega_max of 0 (not at 0 exactly); their weight to round-off
    np.testing.assert_allclose(r.diagnostics["weight_at_zero"], want, rtol=0, atol=1e-13)


def test_the_invariance_test_is_relative_to_the_largest_row_sum_of_kt():
    import dataclasses

    # grain 0 of the four-grain lattice made heavier by 5e-12: the cosine wave along x1 is no longer exactly an
    # eigenvector, its first beta is about 2e-12 |Kt|_1, above INVARIANT_TOL |Kt|_1 (the recursion goes on) and
    # below 1e-12 times the sum of all |Kt_ij| (8 |Kt|_1 here), so the norm is the largest row sum
    bs = bloch_system(_hex4(), k_n=KN, k_s=0.0, rho=RHO)
    mass = bs.mass.copy()
    mass[bs.system.dofs // 3 == 0] *= 1 + 5e-12
    heavy = dataclasses.replace(bs, mass=mass)
    B = (heavy.B_a + heavy.B_b).toarray()
    Kt = (B.T @ heavy.system.D.toarray() @ B) / np.sqrt(np.outer(mass, mass))
    k = np.array([np.pi, 0.0])
    grain = heavy.system.dofs // 3
    q = np.where(heavy.kind == 0, np.sqrt(mass), 0.0) * np.cos(heavy.system.centres[grain] @ k)
    q /= np.linalg.norm(q)
    w = Kt @ q
    beta = np.linalg.norm(w - (q @ w) * q)
    row, total = np.abs(Kt).sum(axis=1).max(), np.abs(Kt).sum()
    assert 1.5e-12 * row < beta < 0.5e-12 * total             # inside the window, by a factor 1.5 or more
    r = spf.spectral_function(None, k, k_n=None, k_s=None, n_steps=6, bloch=heavy)
    assert r.diagnostics["n_steps"][0] >= 2 and r.diagnostics["n_steps"][1] == 1


def test_a_line_between_the_samples_of_a_coarse_grid_is_found_by_the_eta_grid():
    # eta = 0.01 on [0, 4.86] (searched to 4.9): the search grid has 8 points per eta (3920 points).  The heavier line
    # (0.6) sits halfway between two points of a 50-point grid of [0, 4.9] (0.1 apart), the lighter one (0.4) on one:
    # a 50-point grid would see the heavier line only at 10 h from its centre, 1 % of its peak, and give the lighter
    # one.  The lighter line's slope at 1.95 away moves the maximum by ~6e-11 (its slope over the heavier line's
    # curvature), its tail widens the line by ~5e-6 of eta
    eta, hi = 0.01, 4.86
    step50 = (hi + 4 * eta) / 49
    nodes = np.array([10.5 * step50, 30 * step50])
    wp, g = spf.peak_and_width(nodes, np.array([0.6, 0.4]), eta, hi)
    assert abs(wp - nodes[0]) <= 1e-8 and abs(g) <= 1e-4 * eta
