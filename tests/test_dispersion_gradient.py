"""The plane-wave part of the strain-gradient A (runtime.mechanics.wave_constants) and size objectivity.

References: the generated strain-gradient dispersion (generated/dispersion_2d.py, eigenvalues of
``Gamma k^2 + Lambda k^4``) at small k, an independent route to ``d_b = a_b.Lambda.a_b``; the
hand count of the null space (isotropic Gamma: Lambda(n) = q(n) (n n_perp + n_perp n), q any
quadratic form, is invisible to both branches: 3 of the 15 combinations); supercells, which are
the same material, give the same long-wave constants as the unit cell.
"""

import numpy as np
import pytest

from grainmech.derive import notation
from grainmech.generated import dispersion_2d as gen
from grainmech.runtime.assembly import paper_assembly, tile
from grainmech.runtime.mechanics import wave_constants as wc
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.mechanics.longwave import long_wave

KN, KS = 17.5, 8.75
rng = np.random.default_rng(3)
TH = np.linspace(0.0, np.pi, 37)[:-1]
N = np.stack([np.cos(TH), np.sin(TH)], axis=1)


def random_psd(n, scale):
    X = rng.standard_normal((n, n))
    return scale * (X @ X.T / n + 0.1 * np.eye(n))


def test_plane_wave_d_is_the_k4_term_of_the_generated_strain_gradient_branches():
    C_M, A = random_psd(3, 10.0), random_psd(8, 1e-2)
    Ch = np.einsum("ijkl,mj,ml->mik", notation.C_M_full(C_M), N, N)
    c = np.linalg.eigvalsh(Ch)
    d = wc.plane_wave_d(A, Ch, N)
    rho = 2650.0
    for eps in (1e-2,):
        w2 = np.linalg.eigvalsh(gen.strain_gradient(C_M, A, eps * N, rho))
        d_num = (rho * 1e-15 * w2 - c * eps**2) / eps**4
        np.testing.assert_allclose(d_num, d, rtol=1e-3, atol=1e-3 * np.abs(d).max())


def test_combinations_rebuild_the_quartic_form():
    A = random_psd(8, 1.0)
    lam = wc.combinations(A)
    L = wc.quartic(A, N)
    rebuilt = np.zeros_like(L)
    for r, ((i, l), p) in enumerate([(pair, p) for pair in wc.PAIRS for p in wc.POWERS]):
        mono = N[:, 0] ** (4 - p) * N[:, 1] ** p * lam[r]
        rebuilt[:, i, l] += mono
        if i != l:
            rebuilt[:, l, i] += mono
    np.testing.assert_allclose(rebuilt, L, atol=1e-12)


def test_plane_waves_determine_12_of_15_combinations_isotropic_null_space_by_hand():
    C = np.array([[3.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 1.0]])
    Ch = np.einsum("ijkl,mj,ml->mik", notation.C_M_full(C), N, N)
    A = random_psd(8, 1.0)
    fit = wc.fit_plane_wave_part(Ch, wc.plane_wave_d(A, Ch, N), TH)
    assert fit.rank == 12 and fit.residual < 1e-12 and fit.condition < 10
    # the fitted part reproduces A's combinations up to the null space
    diff = fit.values - wc.combinations(A)
    assert np.linalg.norm(diff - fit.null_space.T @ (fit.null_space @ diff)) < 1e-10 * np.linalg.norm(wc.combinations(A))
    # hand null space: Lambda(n) = q(n) (n n_perp + n_perp n) for q = n1^2, n1 n2, n2^2
    for q in ((2, 0), (1, 1), (0, 2)):
        vec = np.zeros(15)
        # (n n_perp + n_perp n) = [[-2 n1 n2, n1^2 - n2^2], [., 2 n1 n2]], times n1^q0 n2^q1
        for (i, l), terms in (((0, 0), [(-2, 1)]), ((0, 1), [(1, 0), (-1, 2)]), ((1, 1), [(2, 1)])):
            for coef, p in terms:
                vec[wc.PAIRS.index((i, l)) * 5 + p + q[1]] += coef
        assert np.linalg.norm(fit.null_space @ vec) > 0.999 * np.linalg.norm(vec)


@pytest.mark.parametrize("name, tiles", [("A", (2, 3)), ("B", (3, 2)), ("C", (2, 1))])
def test_long_wave_constants_are_the_same_for_unit_cell_and_supercells(name, tiles):
    unit = paper_assembly(name)
    c1, d1 = long_wave(unit, k_n=KN, k_s=KS).coefficients(TH)
    c2, d2 = long_wave(tile(unit, *tiles), k_n=KN, k_s=KS).coefficients(TH)
    np.testing.assert_allclose(c2, c1, rtol=1e-10)
    np.testing.assert_allclose(d2, d1, rtol=1e-8, atol=1e-10 * np.abs(d1).max())


def test_hexagonal_lattice_softens_while_identified_psd_A_stiffens():
    """The sign question on assembly A: d < 0 in every direction (the lattice softens), but the A of the
    periodic experiments (positive semi-definite) predicts d > 0."""
    asm = paper_assembly("A")
    lw = long_wave(asm, k_n=KN, k_s=KS)
    _, d = lw.coefficients(TH)
    assert np.all(d < 0)
    A = identify(asm, k_n=KN, k_s=KS, bc="periodic", tensors=("A",)).A
    assert np.min(np.linalg.eigvalsh(0.5 * (A + A.T))) > -1e-12 * np.abs(A).max()
    assert np.all(wc.plane_wave_d(A, lw.christoffel(TH), N) > 0)
