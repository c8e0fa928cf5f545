"""Plane-wave spectral functions (runtime/mechanics/spectral.py) against values they do not compute themselves.

References:
- the monatomic hexagonal lattice with central springs (``K_s = 0``): a plane wave of wave vector ``k`` is a Bloch
  wave of the one-grain primitive cell, so its measure is the eigen-decomposition of the 2 x 2 matrix
  ``sum_b 2 k_n (1 - cos k.n_b) n_b n_b / m`` (bond length 1 mm, a textbook result written out in the test):
  along x1 (a mirror line) a single delta of weight 1, in a general direction two deltas weighted by ``(e.a_i)^2``;
- dense ``numpy.linalg.eigh`` of ``M^-1/2 K(0) M^-1/2`` on a jammed 288-disk packing: moments and the broadened
  function ``sum_n |<v, psi_n>|^2 L_eta(omega - omega_n)`` written out in the test;
- exact folding: on a cell tiled ``p x q`` a plane wave on the unit cell's reciprocal lattice stays in the
  sector of the unit cell's periodic fields, so its measure is the unit cell's;
- a synthetic Lorentzian and a damped harmonic oscillator of known centre and width for the line-shape step.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import hexagonal_dynamical_matrix

from grainmech.runtime.assembly import Assembly, hexagonal, tile
from grainmech.runtime.mechanics import spectral as spf
from grainmech.runtime.mechanics.dispersion import bloch_system

KN, KS = 17.5, 8.75
RHO = 2650.0
M_GRAIN = RHO * 1e-15 * np.pi * 0.25          # a disk of d = 1 mm, t = 1 mm, kN s^2/mm


def _hex_matrix(k):
    """The central-spring hexagonal lattice's dynamical matrix at ``k`` (d = 1 mm; tests/helpers.py)."""
    return hexagonal_dynamical_matrix(k, KN, M_GRAIN)


@pytest.fixture(scope="module")
def packing288():
    from grainmech.runtime.packing import tridisperse

    a = tridisperse(288, 1, overlap=1e-2)
    bs = bloch_system(a, k_n=KN, k_s=KS, rho=RHO)
    lam, psi = np.linalg.eigh(spf.normalised_stiffness(bs).toarray())
    return a, bs, np.sqrt(np.clip(lam, 0.0, None)), psi


@pytest.mark.parametrize("p", [1, 3, 4])
def test_a_lattice_plane_wave_along_a_mirror_line_is_one_delta_at_the_bloch_frequency(p):
    asm = hexagonal(8, 8)
    b1 = 2 * np.pi / 8.0                                  # the 8 x 8 cell is diag(8, 8 sqrt(3)/2) mm
    k = np.array([p * b1, 0.0])
    D = _hex_matrix(k)
    assert abs(D[0, 1]) < 1e-9 * D[0, 0]                  # the mirror y -> -y: e1 and e2 are the polarisations
    for pol, w2 in (("longitudinal", D[0, 0]), ("transverse", D[1, 1])):
        r = spf.spectral_function(asm, k, k_n=KN, k_s=0.0, rho=RHO, polarisation=pol, n_steps=50)
        # the plane wave is an eigenvector: each recursion stops after one step, one node of weight 1
        assert all(s == 1 for s in r.diagnostics["n_steps"] if s)
        np.testing.assert_allclose(r.weights.sum(), 1.0, rtol=1e-14)
        np.testing.assert_allclose(r.nodes, np.sqrt(w2), rtol=1e-12)
        np.testing.assert_allclose(r.omega, np.sqrt(w2), rtol=1e-12)
        # a delta broadened by a Lorentzian of width eta has FWHM eta: width 0 to round-off (root finding to 1e-14)
        assert abs(r.gamma) <= 1e-9 * r.eta and r.gamma_error <= 1e-9 * r.eta
        assert r.omega_error <= 1e-12 * r.omega


def test_a_lattice_plane_wave_in_a_general_direction_is_two_deltas_weighted_by_its_polarisations():
    asm = hexagonal(8, 8)
    b = 2 * np.pi * np.linalg.inv(asm.cell).T
    k = b @ np.array([1.0, 2.0])
    w2, a = np.linalg.eigh(_hex_matrix(k))
    e = k / np.linalg.norm(k)
    for pol, ev in (("longitudinal", e), ("transverse", np.array([-e[1], e[0]]))):
        r = spf.spectral_function(asm, k, k_n=KN, k_s=0.0, rho=RHO, polarisation=pol, n_steps=50)
        assert all(s <= 2 for s in r.diagnostics["n_steps"])    # a two-dimensional invariant subspace
        big = r.weights > 1e-12
        # the two Bloch frequencies of the primitive cell, weights (e.a_i)^2 (both cos and sin parts summed)
        np.testing.assert_allclose(np.sort(r.nodes[big]), np.repeat(np.sqrt(w2), big.sum() // 2), rtol=1e-11)
        for wi, ai in zip(w2, a.T):
            near = np.abs(r.nodes - np.sqrt(wi)) < 1e-9 * np.sqrt(wi)
            np.testing.assert_allclose(r.weights[near].sum(), (ev @ ai) ** 2, atol=1e-12)


def test_test_vectors_are_mass_weighted_plane_waves_normalised_and_orthogonal(packing288):
    a, bs, _, _ = packing288
    b = 2 * np.pi * np.linalg.inv(a.cell).T
    k = b @ np.array([2.0, -1.0])
    V = spf.plane_waves(bs, k)
    vL, vT = V[:, 0] + 1j * V[:, 1], V[:, 2] + 1j * V[:, 3]
    # by hand: v_g = sqrt(m_g / sum m) e exp(i k.x_g) on u1, u2 of each load-bearing grain, zero on rotations
    grains = bs.system.dofs[bs.kind == 0] // 3
    R = bs.system.radii[grains]
    m = RHO * 1e-15 * np.pi * R ** 2
    ph = np.exp(1j * (bs.system.centres[grains] @ k)) * np.sqrt(m / m.sum())
    e = k / np.linalg.norm(k)
    for v, ev in ((vL, e), (vT, np.array([-e[1], e[0]]))):
        np.testing.assert_allclose(v[bs.kind == 0], ev[0] * ph, atol=1e-15)
        np.testing.assert_allclose(v[bs.kind == 1], ev[1] * ph, atol=1e-15)
        assert np.all(v[bs.kind == 2] == 0)
        np.testing.assert_allclose(np.vdot(v, v).real, 1.0, rtol=1e-14)
    assert abs(np.vdot(vL, vT)) < 1e-15                    # e_L . e_T = 0 on every grain


def test_moments_and_broadened_function_equal_those_of_dense_eigh(packing288):
    a, bs, om, psi = packing288
    b = 2 * np.pi * np.linalg.inv(a.cell).T
    for n in ([1.0, 0.0], [3.0, 0.0], [2.0, 2.0], [0.0, 5.0]):
        k = b @ np.array(n)
        V = spf.plane_waves(bs, k)
        for m in (40, 200):
            res = spf.spectral_functions(a, k, k_n=KN, k_s=KS, rho=RHO, n_steps=m, bloch=bs)
            for j, r in enumerate(res):
                w = (psi.T @ V[:, 2 * j]) ** 2 + (psi.T @ V[:, 2 * j + 1]) ** 2      # |<v, psi_n>|^2
                # Gauss quadrature: the moments of lambda = omega^2 up to degree 2m - 1 (scaled by omega_max^2p);
                # the recursion has no reorthogonalisation, round-off measured 2e-15
                s = om.max() ** 2
                for p in range(0, 2 * m, 7):
                    got = np.sum(r.weights * (r.nodes ** 2 / s) ** p)
                    want = np.sum(w * (om ** 2 / s) ** p)
                    assert abs(got - want) <= 1e-12, (n, m, p, got, want)
                # the broadened function: the quadrature error is about exp(-2 BROADENING) of its maximum
                # (module docstring; measured 0.44 exp(-2 BROADENING) here), the bound taken twice that
                h = 0.5 * r.eta
                want_S = (w[None, :] * (h / np.pi) / ((r.grid[:, None] - om[None, :]) ** 2 + h * h)).sum(axis=1)
                err = np.max(np.abs(r.S - want_S)) / want_S.max()
                assert err <= 2 * np.exp(-2 * spf.BROADENING), (n, m, err)
                # peak and width from the exact measure at the same eta: within the stated uncertainty
                wp, g = spf.peak_and_width(om, w, r.eta, 1.05 * om.max())
                assert abs(r.omega - wp) <= max(r.omega_error, 1e-6 * wp), (n, m, r.omega, wp, r.omega_error)
                assert abs(r.gamma - g) <= max(r.gamma_error, 1e-6 * wp), (n, m, r.gamma, g, r.gamma_error)


def test_a_tiled_cell_has_the_measure_of_its_unit_cell_at_the_unit_cells_reciprocal_vectors(packing288):
    a, bs, _, _ = packing288
    big = tile(a, 2, 3)
    b = 2 * np.pi * np.linalg.inv(a.cell).T
    k = b @ np.array([1.0, 1.0])
    small = spf.spectral_functions(a, k, k_n=KN, k_s=KS, rho=RHO, n_steps=120, bloch=bs)
    # the same eta for both (the default follows each recursion's omega_max)
    tiled = spf.spectral_functions(big, k, k_n=KN, k_s=KS, rho=RHO, n_steps=120, eta=small[0].eta)
    for s, t in zip(small, tiled):
        # the Krylov space of a plane wave periodic on the unit cell stays in the unit cell's periodic fields: the
        # same measure in exact arithmetic; without reorthogonalisation the two recursions part after the loss of
        # orthogonality, and the measures agree to the method's accuracy (2 exp(-2 BROADENING) of S_eta's maximum,
        # eta = BROADENING omega_max / m) and the peaks and widths within their stated uncertainties
        np.testing.assert_allclose(t.S, s.S, rtol=0, atol=2 * np.exp(-2 * spf.BROADENING) * s.S.max())
        assert abs(t.omega - s.omega) <= s.omega_error + t.omega_error
        assert abs(t.gamma - s.gamma) <= s.gamma_error + t.gamma_error


@pytest.mark.parametrize("shape", ["lorentzian", "dho"])
def test_peak_and_width_of_a_known_line(shape):
    Om, Gam = 3.0, 0.12
    w = np.linspace(1e-4, 12.0, 24_001)                           # spacing 5e-4: 240 nodes per Gamma, 40 per eta
    if shape == "lorentzian":
        dens = (Gam / (2 * np.pi)) / ((w - Om) ** 2 + Gam ** 2 / 4)
    else:
        # S ~ Gamma w^2 / ((w^2 - Om^2)^2 + Gamma^2 w^2): its maximum is at Om and its half maximum at
        # w^2 - Om^2 = +- Gamma w, i.e. w = (+- Gamma + sqrt(Gamma^2 + 4 Om^2)) / 2: FWHM = Gamma exactly
        dens = Gam * w ** 2 / ((w ** 2 - Om ** 2) ** 2 + Gam ** 2 * w ** 2)
    weights = dens / dens.sum()
    eta = 0.02
    wp, g = spf.peak_and_width(w, weights, eta, 12.0)
    if shape == "lorentzian":
        # Lorentzian widths add under convolution: FWHM(S_eta) - eta = Gamma; the tails cut at 0 and 12 and the
        # node spacing leave 1e-4 of Gamma
        assert abs(wp - Om) <= 1e-4 * Gam and abs(g - Gam) <= 1e-3 * Gam
    else:
        # the DHO is a Lorentzian of FWHM Gamma to O(Gamma / Om) = 4 %: the width to 1 %, the peak to 2e-3 Gamma
        assert abs(wp - Om) <= 2e-2 * Gam and abs(g - Gam) <= 1e-2 * Gam


def test_bad_wave_vectors_and_options_are_refused_before_any_work():
    asm = hexagonal(8, 8)
    off = np.array([2 * np.pi / 8 * 1.5, 0.0])
    with pytest.raises(ValueError, match=re.escape("wave vector (1.178097245, 0) 1/mm is not on the reciprocal "
                                                   "lattice of the cell: its coordinates a_i.k / 2 pi = (1.5, 0) "
                                                   "are not integers within 1e-09")):
        spf.spectral_function(asm, off, k_n=KN, k_s=0.0)
    with pytest.raises(ValueError, match=r"the nearest lattice vector is \((1.570796327|0.7853981634), 0\) 1/mm"):
        spf.check_wavevector(asm.cell, off)
    with pytest.raises(ValueError, match=r"is the zero of the reciprocal lattice"):
        spf.spectral_function(asm, [0.0, 0.0], k_n=KN, k_s=0.0)
    with pytest.raises(ValueError, match=r"unknown polarisation 'shear'"):
        spf.spectral_function(asm, [2 * np.pi / 8, 0.0], k_n=KN, k_s=0.0, polarisation="shear")
    with pytest.raises(ValueError, match=r"n_steps must be an integer >= 2, got 1"):
        spf.spectral_function(asm, [2 * np.pi / 8, 0.0], k_n=KN, k_s=0.0, n_steps=1)
    with pytest.raises(ValueError, match=r"eta must be a positive finite broadening in rad/s, got -1.0"):
        spf.spectral_function(asm, [2 * np.pi / 8, 0.0], k_n=KN, k_s=0.0, eta=-1.0)
    with pytest.raises(ValueError, match=r"wave vector must be two finite numbers in 1/mm"):
        spf.spectral_function(asm, [np.nan, 0.0], k_n=KN, k_s=0.0)
    spheres = Assembly(centres=np.array([[0.5, 0.5, 0.5]]), radii=np.array([0.5]), cell=np.eye(3), name="one sphere")
    # spheres have three polarisations (tests/test_spectral_3d.py); a disk's 'transverse' is not one of them
    with pytest.raises(ValueError, match=r"unknown polarisation 'transverse'; expected 'longitudinal' or "
                                         r"'transverse1' or 'transverse2' \(spheres\)"):
        spf.spectral_function(spheres, [2 * np.pi, 0.0, 0.0], k_n=KN, k_s=0.0, polarisation="transverse")


def test_lattice_wavevectors_are_the_nearest_reciprocal_vectors_in_the_requested_direction():
    cell = np.array([[2.0, 0.5], [0.0, 1.5]])
    b = 2 * np.pi * np.linalg.inv(cell).T                        # by definition, a_i . b_j = 2 pi delta_ij
    grid = np.array([[i, j] for i in range(-30, 31) for j in range(-30, 31)], float) @ b.T
    for ang, mag in ((0.0, 7.0), (37.0, 11.0), (-120.0, 5.0)):
        want = mag * np.array([np.cos(np.deg2rad(ang)), np.sin(np.deg2rad(ang))])
        got = spf.lattice_wavevectors(cell, ang, [mag])[0]
        best = grid[np.argmin(np.sum((grid - want) ** 2, axis=1))]
        np.testing.assert_allclose(got, best, atol=1e-12)
        spf.check_wavevector(cell, got)                            # on the lattice
    with pytest.raises(ValueError, match=r"\|k\| = 0.1 1/mm is nearer to k = 0"):
        spf.lattice_wavevectors(cell, 0.0, [0.1])


@pytest.mark.slow
def test_a_tiled_cell_of_1e5_grains_has_its_unit_cells_spectral_function():
    """The 4608-grain packing tiled 5 x 5 (115 200 grains) at a reciprocal vector of the unit cell: the same measure
    as the unit cell's (exact folding); the unit cell's is itself checked against dense eigh above at 288 grains."""
    from grainmech.runtime.packing import tridisperse

    a = tridisperse(4608, 1, overlap=1e-2)
    big = tile(a, 5, 5)
    b = 2 * np.pi * np.linalg.inv(a.cell).T
    k = b @ np.array([4.0, 0.0])
    s = spf.spectral_function(a, k, k_n=KN, k_s=KS, rho=RHO, n_steps=400)
    t = spf.spectral_function(big, k, k_n=KN, k_s=KS, rho=RHO, n_steps=400, eta=s.eta)
    # as the fast tiled test: S_eta to the method's accuracy, peak and width within the stated uncertainties
    np.testing.assert_allclose(t.S, s.S, rtol=0, atol=2 * np.exp(-2 * spf.BROADENING) * s.S.max())
    assert abs(t.omega - s.omega) <= s.omega_error + t.omega_error
    assert abs(t.gamma - s.gamma) <= s.gamma_error + t.gamma_error


def test_the_command_line_prints_strict_json_with_the_lattice_bloch_frequencies_and_names_a_bad_wave_vector():
    import json
    import subprocess
    import sys

    from helpers import ROOT

    k = 2 * np.pi / 8.0
    cmd = [sys.executable, "-m", "grainmech", "dispersion", "--assembly", "hexagonal:8:8", "--ks", "0", "--spectral",
           "--steps", "20", "--wavevector", f"{k!r},0", "--json"]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    D = _hex_matrix(np.array([k, 0.0]))
    got = {r["polarisation"]: r for r in doc["spectra"]}
    # the closed-form Bloch frequencies along the mirror line x1 (D diagonal there), width 0 to round-off
    np.testing.assert_allclose(got["longitudinal"]["omega"], np.sqrt(D[0, 0]), rtol=1e-12)
    np.testing.assert_allclose(got["transverse"]["omega"], np.sqrt(D[1, 1]), rtol=1e-12)
    assert all(abs(r["gamma"]) <= 1e-9 * r["eta"] for r in doc["spectra"])
    bad = subprocess.run(cmd[:-3] + ["--wavevector", "1.2,0"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0
    assert "wave vector (1.2, 0) 1/mm is not on the reciprocal lattice of the cell" in bad.stderr


def test_documented_defaults_are_the_code_defaults():
    import argparse

    from helpers import ROOT

    from grainmech.runtime.cli.dispersion import add_arguments

    doc = (ROOT / "docs" / "dispersion.md").read_text()
    assert (spf.N_STEPS, spf.BROADENING, spf.LATTICE_TOL, spf.INVARIANT_TOL) == (1000, 4.0, 1e-9, 1e-12)
    for text in ("`BROADENING = 4`", "`m = N_STEPS = 1000`", "`LATTICE_TOL = 1e-9`", "`beta_j <= 1e-12 |Kt|_1`",
                 "[--steps 1000]"):
        assert text in doc, text
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert parser.parse_args(["--assembly", "A"]).steps == spf.N_STEPS       # the CLI's default is the module's
