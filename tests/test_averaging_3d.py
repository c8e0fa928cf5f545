"""SO(3) averages (Voigt, Reuss, Hill) and the 3-D inversion against independent values.

* an Euler-angle product quadrature over SO(3) (trapezoid in alpha, gamma; Gauss-Legendre in
  cos beta), exact for the rotated tensors' polynomial entries, written here with its own einsum;
* Hill's (1952) closed-form Voigt and Reuss moduli of a cubic crystal;
* the closed forms: the rotation average of <K n n>_xi is the isotropic closed form for every xi;
* inversion round trips and a direct sum over contacts for the measured fabric.
"""

from __future__ import annotations

import numpy as np
import pytest

from grainmech.derive import notation_3d as N3
from grainmech.generated import closed_forms_3d as iso
from grainmech.generated import harmonics_3d as harm
from grainmech.runtime.continuum import averaging as av
from grainmech.runtime.continuum import so3
from grainmech.runtime.continuum import invert as inv
from grainmech.runtime.mechanics.contacts import Fabric3D, fabric_from_branches


def euler_rule(n_ag=8, n_b=6):
    """ZYZ Euler rotations and Haar weights: exact for rotated tensors of rank <= 6 (degree <= 6 per angle)."""
    a = np.arange(n_ag) * 2 * np.pi / n_ag
    x, wx = np.polynomial.legendre.leggauss(n_b)
    b = np.arccos(x)

    def Rz(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])

    def Ry(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])

    Qs, ws = [], []
    for al in a:
        for k, be in enumerate(b):
            for ga in a:
                Qs.append(Rz(al) @ Ry(be) @ Rz(ga))
                ws.append(wx[k] / 2 / n_ag**2)
    return np.array(Qs), np.array(ws)


QS, WS = euler_rule()


def quad_average(T):
    """Sum over the rule of R M R^T, R = Q (x) Q (x) .. (r/2 factors), M = T as a matrix (row-major)."""
    half = T.ndim // 2
    M = T.reshape(3**half, 3**half)
    out = np.zeros_like(M)
    for Q, w in zip(QS, WS):
        R = Q
        for _ in range(half - 1):
            R = np.kron(R, Q)
        out += w * R @ M @ R.T
    return out.reshape(T.shape)


def test_rule_is_a_rotation_design():
    assert abs(WS.sum() - 1) < 1e-14
    assert np.allclose(np.einsum("qij,qkj->qik", QS, QS), np.eye(3))


@pytest.mark.parametrize("rank", [4, 6])
def test_rotation_average_equals_so3_quadrature(rank):
    rng = np.random.default_rng(rank)
    T = rng.normal(size=(3,) * rank)      # no symmetry at all
    np.testing.assert_allclose(so3.rotation_average(T), quad_average(T), atol=1e-13)


def test_isotropic_tensor_unchanged_and_rotation_invariance():
    rng = np.random.default_rng(1)
    C = iso.C_M_tensor(2.0, 0.7, 1.0, 1.5)
    np.testing.assert_allclose(so3.rotation_average(C), C, atol=1e-14)
    T = rng.normal(size=(3,) * 6)
    Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    np.testing.assert_allclose(so3.rotation_average(so3.rotate(T, Q)), so3.rotation_average(T), atol=1e-13)


def test_voigt_of_any_density_is_the_isotropic_closed_form():
    # the mean over rotations of xi is 1/(4 pi), and eqs. (29)-(31) are linear in xi
    rng = np.random.default_rng(2)
    kw = {n: rng.uniform(-0.05, 0.05) for n in harm.COEFFICIENTS}
    kn, ks, G, Gt, l, Np = 2.0, 0.6, 0.3, 0.9, 1.2, 1.7
    r = av.vrh(harm.C_M(kn, ks, l, Np, **kw), "C_M")
    np.testing.assert_allclose(r.voigt, iso.C_M(kn, ks, l, Np), atol=1e-14)
    r = av.vrh(harm.C_m(kn, ks, l, Np, **kw), "C_m")
    np.testing.assert_allclose(r.voigt, iso.C_m(kn, ks, l, Np), atol=1e-14)
    A = harm.A_g(kn, ks, l, Np, **kw) + harm.A_u(G, Gt, l, Np, **kw)
    r = av.vrh(A, "A")
    np.testing.assert_allclose(r.voigt, iso.A_g(kn, ks, l, Np) + iso.A_u(G, Gt, l, Np), atol=1e-14)


def test_cubic_crystal_voigt_and_reuss_moduli_of_hill():
    # Hill (1952): cubic C11, C12, C44: K_V = K_R = (C11 + 2 C12)/3, mu_V = (C11 - C12 + 3 C44)/5,
    # mu_R = 5 (C11 - C12) C44 / (4 C44 + 3 (C11 - C12))
    C11, C12, C44 = 5.0, 2.0, 0.8
    M = np.zeros((6, 6))
    M[:3, :3] = C12
    M[np.arange(3), np.arange(3)] = C11
    M[np.arange(3, 6), np.arange(3, 6)] = C44
    r = av.vrh(M, "C_M")
    K = (C11 + 2 * C12) / 3
    muV = (C11 - C12 + 3 * C44) / 5
    muR = 5 * (C11 - C12) * C44 / (4 * C44 + 3 * (C11 - C12))

    def lame(k, mu):
        out = np.zeros((6, 6))
        out[:3, :3] = k - 2 * mu / 3
        out[np.arange(3), np.arange(3)] = k + 4 * mu / 3
        out[np.arange(3, 6), np.arange(3, 6)] = mu
        return out

    np.testing.assert_allclose(r.voigt, lame(K, muV), atol=1e-13)
    np.testing.assert_allclose(r.reuss, lame(K, muR), atol=1e-13)
    np.testing.assert_allclose(r.hill, (lame(K, muV) + lame(K, muR)) / 2, atol=1e-13)
    assert r.null_space_invariant and r.rank == 6 and "rotation invariant" in r.note
    # isotropic coefficients of the Voigt average: lambda, mu, mu
    np.testing.assert_allclose(r.isotropic, [K - 2 * muV / 3, muV, muV], atol=1e-13)


def test_reuss_with_a_non_invariant_null_space_is_stated():
    T = np.zeros((3, 3, 3, 3))
    T[0, 0, 0, 0] = 1.0                   # rank 1: its null space is not rotation invariant
    r = av.vrh(N3.C_m_matrix(T), "C_m")
    assert not r.null_space_invariant and r.soft_span_dim == 9
    np.testing.assert_allclose(r.reuss, 0.0, atol=1e-15)
    assert "NOT rotation invariant" in r.note


def test_reuss_of_a_sym_jk_A_has_an_invariant_null_space():
    # an A seen only through psi symmetric in (j, k): psi antisymmetric in (j, k) (9 dimensions) is its null
    # space, and Q maps it onto itself, so Reuss is the plain pseudo-inverse average
    P = inv.projector_sym_jk(3)
    fab = Fabric3D(N_p=1.0, l2N_p=1.0, l4N_p=1.0)
    A = P @ inv.model_matrix("A", [9.0, 3.0, 0.4, 0.7], fab) @ P
    r = av.vrh(A, "A")
    assert r.rank == 18 and r.null_space_invariant and r.soft_span_dim == 9
    np.testing.assert_allclose(P @ r.reuss @ P, r.reuss, atol=1e-12)
    # Reuss <= Voigt on the range (Hill 1952): Voigt - Reuss is positive semi-definite
    assert np.linalg.eigvalsh((r.voigt - r.reuss + (r.voigt - r.reuss).T) / 2).min() > -1e-12


def test_inversion_round_trip_isotropic():
    fab = Fabric3D(N_p=3.0, l2N_p=2.5, l4N_p=2.2)
    truth = {"C_M": [17.5, 8.75], "C_m": [12.0, 4.0], "A": [9.0, 3.0, 0.4, 0.7]}
    for kind, c in truth.items():
        M = inv.model_matrix(kind, c, fab)
        r = inv.invert(M, kind, fab)
        np.testing.assert_allclose([r.constants[n] for n in inv.NAMES[3][kind]], c, rtol=1e-12)
        assert r.rel_residual < 1e-13 and not r.undetermined and np.isfinite(r.cond)


def test_measured_fabric_reproduces_direct_sums_and_inverts():
    rng = np.random.default_rng(4)
    L = rng.normal(size=(40, 3)) * rng.uniform(0.8, 1.2, (40, 1))
    L[:, 2] *= 1.6                       # anisotropic
    V = 7.0
    fab = fabric_from_branches(L, V)
    kn, ks = 3.0, 1.2
    # direct sum: C_ijkl = (1/V) sum K_ik l_j l_l, K = kn nn + ks (I - nn)
    n = L / np.linalg.norm(L, axis=1)[:, None]
    K = kn * np.einsum("ci,ck->cik", n, n) + ks * (np.eye(3) - np.einsum("ci,ck->cik", n, n))
    C = np.einsum("cik,cj,cl->ijkl", K, L, L) / V
    np.testing.assert_allclose(inv.model_matrix("C_m", [kn, ks], fab, "measured"), N3.C_m_matrix(C), atol=1e-12)
    Ag = np.einsum("cil,cj,ck,cm,cn->ijklmn", K, L, L, L, L) / (4 * V)
    np.testing.assert_allclose(harm.A_g(kn, ks, 1.0, fab.l4N_p, **fab.coeffs_l4), N3.A_matrix(Ag), atol=1e-12)
    r = inv.invert(N3.C_M_matrix(C), "C_M", fab, "measured")
    np.testing.assert_allclose([r.constants["K_n^M"], r.constants["K_s^M"]], [kn, ks], rtol=1e-11)


def test_sym_jk_subspace_and_undetermined_constants():
    fab = Fabric3D(N_p=1.0, l2N_p=1.0, l4N_p=1.0)
    c = [9.0, 3.0, 0.4, 0.7]
    P = inv.projector_sym_jk(3)
    A = P @ inv.model_matrix("A", c, fab) @ P
    r = inv.invert(A, "A", fab)
    assert r.subspace == "sym_jk"
    np.testing.assert_allclose([r.constants[k] for k in inv.NAMES[3]["A"]], c, rtol=1e-11)
    # a projector onto psi symmetric in (i, j) removes A^u entirely: G and G_t are undetermined
    Pij = np.zeros((27, 27))
    for a, (i, j, k) in enumerate(N3.TRIPLES):
        Pij[a, a] += 0.5
        Pij[a, N3.TRIPLES.index((j, i, k))] += 0.5
    r = inv.invert(Pij @ inv.model_matrix("A", c, fab) @ Pij, "A", fab, subspace=Pij)
    assert set(r.undetermined) == {"G", "G_t"} and np.isnan(r.constants["G"])
    np.testing.assert_allclose([r.constants["K_n^g"], r.constants["K_s^g"]], c[:2], rtol=1e-11)


def test_bad_input():
    fab = Fabric3D(N_p=1.0, l2N_p=1.0, l4N_p=1.0)
    with pytest.raises(ValueError, match="6x6"):
        inv.invert(np.eye(3), "C_M", fab)
    with pytest.raises(ValueError, match="non-finite"):
        av.vrh(np.full((6, 6), np.nan), "C_M")
    with pytest.raises(ValueError, match="positive"):
        Fabric3D(N_p=-1.0, l2N_p=1.0, l4N_p=1.0)
    with pytest.raises(ValueError, match="zero length"):
        fabric_from_branches(np.zeros((2, 3)), 1.0)


def test_inversion_refuses_what_is_not_a_stiffness_and_flags_inadmissible_constants():
    # as in 2-D: an asymmetric or indefinite tensor is refused unless fit_anyway; a negative K_n is flagged
    fab = Fabric3D(N_p=3.0, l2N_p=2.5, l4N_p=2.2)
    M = inv.model_matrix("C_M", [17.5, 8.75], fab)
    skew = M.copy()
    skew[0, 1] += 1.0
    with pytest.raises(ValueError, match="not symmetric"):
        inv.invert(skew, "C_M", fab)
    assert "symmetric part was fitted" in inv.invert(skew, "C_M", fab, fit_anyway=True).notes[0]
    with pytest.raises(ValueError, match="not positive semi-definite"):
        inv.invert(-M, "C_M", fab)
    r = inv.invert(-M, "C_M", fab, fit_anyway=True)
    # -C^M is the model of (-17.5, -8.75): both constants are inadmissible
    np.testing.assert_allclose([r.constants["K_n^M"], r.constants["K_s^M"]], [-17.5, -8.75], rtol=1e-12)
    assert any("K_n^M" in x for x in r.inadmissible) and any("K_s^M" in x for x in r.inadmissible)
    with pytest.raises(ValueError, match="rtol"):
        inv.invert(M, "C_M", fab, rtol=float("nan"))


# ---------------------------------------------------------------- so3 helpers (mutation testing)


def test_orth_keeps_singular_values_above_rtol_times_max_of_s_max_and_one():
    from grainmech.runtime.continuum import so3

    # one column: itself, normalised
    u = so3.orth(np.array([[3.0], [4.0], [0.0]]))
    np.testing.assert_allclose(np.abs(u[:, 0]), [0.6, 0.8, 0.0], atol=1e-15)
    # no column, or an empty matrix: [d, 0]
    assert so3.orth(np.zeros((5, 0))).shape == (5, 0)
    # s = (1e4, 1e-5): the cut rtol * s_max = 1e-4 drops 1e-5
    assert so3.orth(np.diag([1e4, 1e-5, 0.0])).shape == (3, 1)
    # s = (1, 1.5e-8): the cut rtol * max(s_max, 1) = 1e-8 keeps 1.5e-8; s = (0.5, 5e-9): cut 1e-8 drops it
    assert so3.orth(np.diag([1.0, 1.5e-8])).shape == (2, 2)
    assert so3.orth(np.diag([0.5, 5e-9])).shape == (2, 1)


def test_rotate_a_batch_of_rotations_and_its_refusals():
    from grainmech.runtime.continuum import so3

    rng = np.random.default_rng(5)
    T = rng.normal(size=(3, 3))
    Qs = np.array([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(4)])
    out = so3.rotate(T, Qs)
    assert out.shape == (4, 3, 3)
    for Q, X in zip(Qs, out):
        np.testing.assert_allclose(X, Q @ T @ Q.T, atol=1e-14)          # rank 2: Q T Q^T by hand
    with pytest.raises(ValueError, match=r"^rotate: a full-index 3-D tensor has shape \(3, 3, \.\.\.\), got \(2, 2\)$"):
        so3.rotate(np.zeros((2, 2)), Qs[0])
    with pytest.raises(ValueError, match=r"^rotate: Q must have shape \[\.\.\., 3, 3\], got \(2, 2\)$"):
        so3.rotate(T, np.eye(2))


def test_rotations_of_one_generic_null_vector_span_all_nine_dimensions():
    # R^3 (x) R^3 = spins 0 + 1 + 2 (dimensions 1, 3, 5), each once: the orbit of a vector with a part in each
    # spans the whole space, so one null vector of a generic rank-8 C^m makes the Reuss average zero
    rng = np.random.default_rng(6)
    X = rng.normal(size=(9, 8))
    r = av.vrh(N3.C_m_matrix((X @ X.T).reshape((3,) * 4)), "C_m")
    assert r.rank == 8 and r.null_space.shape == (9, 1)
    assert r.soft_span_dim == 9 and not r.null_space_invariant
    np.testing.assert_allclose(r.reuss, 0.0, atol=1e-12)


def test_isotropic_basis_of_rank_2_is_the_identity_and_the_cache_is_read_only():
    from grainmech.runtime.continuum import so3

    np.testing.assert_array_equal(so3.isotropic_basis(2), [np.eye(3)])
    T = np.arange(9.0).reshape(3, 3)
    np.testing.assert_allclose(so3.rotation_average(T), np.trace(T) / 3 * np.eye(3), atol=1e-14)  # <Q T Q^T> = tr T / 3 I
    assert [so3.isotropic_basis(r).shape[0] for r in (4, 6)] == [3, 15]
    assert not so3.isotropic_basis(4).flags.writeable          # the cached array cannot be changed by a caller
    for rank in (0, 3, 5):
        with pytest.raises(ValueError, match=rf"^isotropic basis: rank must be even and >= 2, got {rank}$"):
            so3.isotropic_basis(rank)
