"""Plane-wave spectral functions of sphere cells (runtime.mechanics.spectral, 3-D) against independent references.

* a crystal: on fcc with central springs a translational plane wave is a combination of the three eigenvectors
  ``a_b`` of the closed-form dynamical matrix ``K_n sum_nn (1 - cos k.l) n n^T / m`` (12 neighbours), so its
  measure is exact after at most three Lanczos steps: deltas at those frequencies with weights ``(e.a_b)^2``;
* a packing: the measure from dense ``eigh`` of ``M^-1/2 K(0) M^-1/2`` assembled bond by bond in
  tests/test_dispersion_3d.py (projectors, no tangent frame), with the test vector written here; its moments
  ``v^H Kt^p v`` and its broadened line against the code's.
"""

import numpy as np
import pytest

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics import spectral as spf
from test_dispersion_3d import dense_bloch, fcc_closed_form, fcc_neighbours, sphere_mass

KN, KS = 17.5, 8.75


def frame(k):
    """The polarisations written here: k/|k| and the frame of stiffness.tangent_frame's rule (the axis of the
    smallest |n_k| projected, then n x t1)."""
    n = k / np.linalg.norm(k)
    e = np.zeros(3)
    e[int(np.argmin(np.abs(n)))] = 1.0
    t1 = e - (e @ n) * n
    t1 /= np.linalg.norm(t1)
    return {"longitudinal": n, "transverse1": t1, "transverse2": np.cross(n, t1)}


@pytest.mark.parametrize("lattice_k", [(1, 0, 0), (1, 2, 0), (1, 1, 1), (2, -1, 3)])
def test_fcc_central_springs_each_polarisation_is_the_closed_form_deltas(lattice_k):
    asm = from_spec("fcc:2:2:2")
    a = np.sqrt(2.0)
    k = np.pi / a * np.array(lattice_k, float)          # on the reciprocal lattice of the 2a cube
    m = sphere_mass(0.5)
    Lv = fcc_neighbours()
    lam, A = np.linalg.eigh(sum(KN * (1 - np.cos(k @ l)) * np.outer(l, l) / (l @ l) for l in Lv) / m)
    np.testing.assert_allclose(lam, fcc_closed_form(k, KN, m), rtol=1e-14)    # the same closed form, twice written
    out = spf.spectral_functions(asm, k, k_n=KN, k_s=0.0, n_steps=20)
    assert [f.polarisation for f in out] == ["longitudinal", "transverse1", "transverse2"]
    pol = frame(k)
    checked = []
    for f in out:
        w_ref = (pol[f.polarisation] @ A) ** 2                # weights of the three deltas
        assert max(f.diagnostics["n_steps"]) <= 3              # an invariant subspace of dimension <= 3
        tol = 1e-9 * np.sqrt(lam.max())
        for om in np.sqrt(lam):
            near = np.abs(f.nodes - om) <= tol
            same = np.abs(np.sqrt(lam) - om) <= tol               # a degenerate level (the transverse pair on an axis)
            # the Gauss quadrature of an exact invariant subspace: nodes and weights to round-off of a 3x3
            # tridiagonal (1e-9 of the top frequency for the nodes, 1e-10 absolute on the weights)
            assert abs(f.weights[near].sum() - w_ref[same].sum()) <= 1e-10
        assert f.weights.sum() == pytest.approx(1.0, abs=1e-12)
        levels = {round(float(om) / tol): 0.0 for om in np.sqrt(lam)}
        for om, w in zip(np.sqrt(lam), w_ref):
            levels[round(float(om) / tol)] += w
        carried = [key * tol for key, w in levels.items() if w > 1e-8]
        if len(carried) == 1:                                   # a single delta: the peak is its frequency, no width
            checked.append(f.polarisation)
            assert f.omega == pytest.approx(carried[0], rel=1e-8)
            assert abs(f.gamma) <= 1e-6 * f.eta
    # along a cube axis or a body diagonal each polarisation is an eigenvector: three single deltas
    if lattice_k in ((1, 0, 0), (1, 1, 1)):
        assert checked == ["longitudinal", "transverse1", "transverse2"]


def test_packing_measure_against_dense_eigh_of_the_bond_by_bond_matrix():
    asm = from_spec("spheres:64:0")
    L = asm.cell[0, 0]
    k = 2 * np.pi / L * np.array([1.0, 2.0, 0.0])          # on the reciprocal lattice of the cubic cell
    out = spf.spectral_functions(asm, k, k_n=KN, k_s=KS, n_steps=600)
    K, M = dense_bloch(asm, np.zeros(3), k_n=KN, k_s=KS, G=0.0, G_t=0.0)
    s = 1 / np.sqrt(M)
    Kt = (s[:, None] * K * s[None, :]).real
    lam, Psi = np.linalg.eigh(Kt)
    m = sphere_mass(asm.radii)
    for f in out:
        e = frame(k)[f.polarisation]
        v = np.zeros(6 * asm.n_grains, dtype=complex)
        for g in range(asm.n_grains):
            v[6 * g:6 * g + 3] = np.sqrt(m[g] / m.sum()) * e * np.exp(1j * (k @ asm.centres[g]))
        w = np.abs(Psi.T @ v) ** 2
        om = np.sqrt(np.clip(lam, 0, None))
        # moments: m Gauss points reproduce v^H Kt^p v for p <= 2m - 1; relative round-off grows like p eps |Kt|^p
        for p in range(5):
            exact = float(np.real(v.conj() @ np.linalg.matrix_power(Kt, p) @ v))
            got = float(np.sum(f.weights * f.nodes ** (2 * p)))
            assert got == pytest.approx(exact, rel=1e-9)
        # the broadened line: the quadrature error of the code's eta is exp(-2 BROADENING) of the scale of S
        # (module docstring), here with 600 steps past the 384 DOFs far smaller; the bound is that documented one
        ref = spf.broadened(om, w, f.grid, f.eta)
        np.testing.assert_allclose(f.S, ref, rtol=0, atol=np.exp(-2 * spf.BROADENING) * ref.max())


def test_spectral_refusals_on_spheres():
    asm = from_spec("sc:2:2:2")
    with pytest.raises(ValueError, match=r"^wave vector must be three finite numbers in 1/mm"):
        spf.spectral_function(asm, [np.pi, 0.0], k_n=KN, k_s=KS, G=0.3)
    with pytest.raises(ValueError, match=r"is not on the reciprocal lattice of the cell"):
        spf.spectral_function(asm, [1.0, 0.0, 0.0], k_n=KN, k_s=KS, G=0.3)
    with pytest.raises(ValueError, match=r"^unknown polarisation 'transverse'"):
        spf.spectral_function(asm, [np.pi, 0.0, 0.0], k_n=KN, k_s=KS, G=0.3, polarisation="transverse")
