"""generated/dispersion_2d.py (derived in derive/continuum.py) against direct numerical plane-wave substitution.

Reference: the plane wave ``u = a e^{i k.x}``, ``psi = b e^{i k.x}`` substituted numerically (complex
numpy) into the strain, relative deformation and gradients of eqs. (1)-(4) with the full-index
tensors of ``grainmech.derive.notation`` (a different route from the symbolic Hessian of the Voigt
forms): ``grad u = i a k``, ``grad grad u = -a k k``, ``gamma = grad u - psi``, ``grad psi = i b k``;
the energy's Hermitian matrix ``L^H C L`` and the kinetic one ``diag(rho, rho, rho ell2 x 4)``.
"""

import numpy as np
import pytest

from grainmech.derive import notation
from grainmech.generated import dispersion_2d as gen
from grainmech.runtime.assembly import paper_assembly
from grainmech.runtime.mechanics.dispersion import THICKNESS, KG_PER_M3, bloch_system, micro_inertia
from grainmech.runtime.packing import tridisperse

rng = np.random.default_rng(7)


def spd(n, scale):
    X = rng.standard_normal((n, n))
    return scale * (X @ X.T / n + 0.2 * np.eye(n))


def plane_wave_matrices(C_M, C_m, A, k, rho, ell2):
    """Numerical substitution: columns of L are the fields of unit amplitudes (a1, a2, b11, b22, b12, b21)."""
    CM = notation.C_M_full(C_M)
    Cm = notation.C_m_full(C_m)
    Af = notation.A_full(A)
    nz = 6
    eps, gam, kap, grad2 = [], [], [], []
    for p in range(nz):
        z = np.zeros(nz, dtype=complex)
        z[p] = 1.0
        a = z[:2]
        b = np.zeros((2, 2), dtype=complex)
        for n, (i, j) in enumerate(notation.PAIRS_m):
            b[i, j] = z[2 + n]
        gu = 1j * np.outer(a, k)                                  # u_i,j
        eps.append(0.5 * (gu + gu.T))
        gam.append(gu - b)                                        # eq. (1)
        kap.append(1j * np.einsum("ij,k->ijk", b, k))              # psi_ij,k
        grad2.append(-np.einsum("i,j,k->ijk", a, k, k))            # u_i,jk
    eps, gam, kap, grad2 = map(np.array, (eps, gam, kap, grad2))
    K_M = np.einsum("pij,ijkl,qkl->pq", eps.conj(), CM, eps)
    K_m = np.einsum("pij,ijkl,qkl->pq", gam.conj(), Cm, gam)
    K_A = np.einsum("pijk,ijklmn,qlmn->pq", kap.conj(), Af, kap)
    K_g = np.einsum("pijk,ijklmn,qlmn->pq", grad2.conj(), Af, grad2)
    r = rho * KG_PER_M3
    cauchy = K_M[:2, :2] / r
    grad = (K_M + K_g)[:2, :2] / r
    Km = K_M + K_m + K_A
    T = np.diag([1, 1, 1j, 1j, 1j, 1j])                          # b = i b'
    Km = T.conj().T @ Km @ T
    s = 1 / np.sqrt(r * np.array([1, 1, ell2, ell2, ell2, ell2]))
    return cauchy, grad, s[:, None] * Km * s[None, :]


def test_generated_functions_match_numerical_plane_wave_substitution():
    for _ in range(3):
        C_M, C_m, A = spd(3, 10.0), spd(4, 5.0), spd(8, 1e-3)
        k = rng.uniform(-3, 3, 2)
        rho, ell2 = 2300.0, 0.06
        c_ref, g_ref, m_ref = plane_wave_matrices(C_M, C_m, A, k, rho, ell2)
        assert np.max(np.abs(c_ref.imag)) < 1e-9 * np.abs(c_ref).max()
        assert np.max(np.abs(m_ref.imag)) < 1e-9 * np.abs(m_ref).max()
        np.testing.assert_allclose(gen.cauchy(C_M, k, rho), c_ref.real, rtol=1e-12, atol=1e-12 * np.abs(c_ref).max())
        np.testing.assert_allclose(gen.strain_gradient(C_M, A, k, rho), g_ref.real, rtol=1e-12,
                                   atol=1e-12 * np.abs(g_ref).max())
        np.testing.assert_allclose(gen.micromorphic(C_M, C_m, A, k, rho, ell2), m_ref.real, rtol=1e-12,
                                   atol=1e-12 * np.abs(m_ref).max())


def test_cauchy_isotropic_wave_speeds_by_hand():
    """Isotropic C^M (lambda + 2 mu, lambda, mu on the diagonal): c_P = sqrt(C11/rho), c_S = sqrt(C33/rho)."""
    lam, mu = 3.0, 7.0                                       # GPa
    C = np.array([[lam + 2 * mu, lam, 0], [lam, lam + 2 * mu, 0], [0, 0, mu]])
    rho = 2000.0
    k = 2.0 * np.array([np.cos(0.3), np.sin(0.3)])             # 1/mm
    w2 = np.linalg.eigvalsh(gen.cauchy(C, k, rho))
    # SI: C in Pa, k in 1/m
    ref = np.sort([mu * 1e9 * (2e3) ** 2 / rho, (lam + 2 * mu) * 1e9 * (2e3) ** 2 / rho])
    np.testing.assert_allclose(w2, ref, rtol=1e-13)


def test_micromorphic_cutoffs_at_k_zero_are_C_m_over_micro_inertia():
    C_M, C_m, A = spd(3, 10.0), spd(4, 5.0), spd(8, 1e-3)
    rho, ell2 = 2650.0, 0.0625
    D = gen.micromorphic(C_M, C_m, A, np.zeros(2), rho, ell2)
    w2 = np.linalg.eigvalsh(D)
    ref = np.linalg.eigvalsh(C_m) / (rho * 1e-15 * ell2)
    np.testing.assert_allclose(w2[2:], np.sort(ref), rtol=1e-12)
    np.testing.assert_allclose(w2[:2], 0.0, atol=1e-12 * ref.max())


def test_generated_functions_broadcast_and_check_shapes():
    C_M = np.broadcast_to(spd(3, 10.0), (5, 3, 3))
    k = rng.uniform(-1, 1, (5, 2))
    out = gen.cauchy(C_M, k, 2650.0)
    assert out.shape == (5, 2, 2)
    np.testing.assert_allclose(out[3], gen.cauchy(C_M[3], k[3], 2650.0), rtol=1e-15)
    with pytest.raises(ValueError, match="C_M"):
        gen.cauchy(np.eye(2), k, 2650.0)


@pytest.mark.parametrize("asm", [paper_assembly("B"), tridisperse(32, 2, overlap=1e-2)], ids=["B", "packing"])
def test_micro_inertia_gives_the_grains_rotational_kinetic_energy(asm):
    """Decision (docs/dispersion.md): 1/2 rho_bar ell2 |psi_t|^2 V of a micro-rotation psi = w (e2 e1 - e1 e2)
    equals sum over the load-bearing grains of I w^2 / 2, I = m R^2 / 2 (the discrete model's inertia)."""
    bs = bloch_system(asm, k_n=17.5, k_s=8.75)
    w = 3.0
    psi2 = 2 * w**2
    lhs = 0.5 * bs.mean_density * micro_inertia(bs) * psi2 * bs.volume
    alive = bs.system.load_bearing
    m = 2650.0 * KG_PER_M3 * np.pi * asm.radii[alive] ** 2 * THICKNESS
    rhs = np.sum(0.5 * (m * asm.radii[alive] ** 2 / 2) * w**2)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-13)
    # and the rotational masses of the Bloch system are those I
    np.testing.assert_allclose(np.sum(bs.mass[bs.kind == 2]), np.sum(m * asm.radii[alive] ** 2 / 2), rtol=1e-13)
