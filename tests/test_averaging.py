"""Voigt / Reuss / Hill rotation averages (Section 4.2): grainmech.runtime.continuum.averaging.

Independent expectations: hand rotation Q T Q^T, scipy.integrate.quad_vec over
the angle, the hand formulas of eq. (35), quadrature of eqs. (29)-(31) with an
isotropic density, a hexagonal lattice summed by hand over its six contact
directions, and the energy ordering Voigt >= Hill >= Reuss (Hill 1952).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad_vec

from grainmech.derive import notation
from grainmech.runtime.continuum import averaging as av

RNG = np.random.default_rng(20150101)


def Q(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def e2(i, j):
    return (j - i) if i != j else 0


def quad_tensors(kn, ks, kns, G, L2, L4, harm=None):
    """Eqs. (29)-(31) by adaptive quadrature over theta (independent of derive/ and generated/).

    Returns (C [2]*4, A_g [2]*6, A_u [2]*6) with xi = (1/2pi)(1 + sum a_m cos + b_m sin)."""
    harm = harm or {}
    eps = np.array([[e2(i, j) for j in range(2)] for i in range(2)], dtype=float)

    def xi(t):
        return (1 + sum(harm.get(f"a{m}", 0) * np.cos(m * t) + harm.get(f"b{m}", 0) * np.sin(m * t)
                        for m in (2, 4, 6))) / (2 * np.pi)

    def K(t):
        n = np.array([np.cos(t), np.sin(t)])
        s = np.array([-np.sin(t), np.cos(t)])
        return n, kn * np.outer(n, n) + ks * np.outer(s, s) + kns * (np.outer(n, s) + np.outer(s, n))

    def fC(t):
        n, k = K(t)
        return (L2 * np.einsum("ik,j,l->ijkl", k, n, n) * xi(t)).ravel()

    def fAg(t):
        n, k = K(t)
        return (L4 / 4 * np.einsum("il,j,k,m,n->ijklmn", k, n, n, n, n) * xi(t)).ravel()

    def fAu(t):
        n, _ = K(t)
        return (L2 * G * np.einsum("lm,ij,k,n->ijklmn", eps, eps, n, n) * xi(t)).ravel()

    opts = dict(epsabs=1e-13, epsrel=1e-12)
    C = quad_vec(fC, 0, 2 * np.pi, **opts)[0].reshape((2,) * 4)
    Ag = quad_vec(fAg, 0, 2 * np.pi, **opts)[0].reshape((2,) * 6)
    Au = quad_vec(fAu, 0, 2 * np.pi, **opts)[0].reshape((2,) * 6)
    return C, Ag, Au


def random_spd(n, rank=None):
    X = RNG.normal(size=(n, rank or n))
    return X @ X.T + (0 if rank else 0.1 * np.eye(n))


# ------------------------------------------------------------------------------- rotate


def test_rotate_vector_counter_clockwise():
    # e1 rotated by +90 degrees is e2 (active, counter-clockwise rotation)
    # cos(fl(pi/2)) = 6.1e-17 <= u pi/2 (u = eps / 2), and the other entry within a few u of 1
    assert np.allclose(av.rotate(np.array([1.0, 0.0]), np.pi / 2), [0.0, 1.0], atol=1e-15)


def test_rotate_rank2_is_Q_T_Qt():
    T = RNG.normal(size=(2, 2))
    for phi in (0.3, -1.2, 2.5):
        assert np.allclose(av.rotate(T, phi), Q(phi) @ T @ Q(phi).T, atol=1e-14)


@pytest.mark.parametrize("rank", [1, 2, 3, 4, 5, 6])
def test_rotate_then_unrotate_is_identity(rank):
    T = RNG.normal(size=(2,) * rank)
    phi = 0.7231
    assert np.allclose(av.rotate(av.rotate(T, phi), -phi), T, atol=1e-13)
    # composition: R(a) R(b) = R(a + b)
    assert np.allclose(av.rotate(av.rotate(T, 0.4), 1.1), av.rotate(T, 1.5), atol=1e-13)


def test_rotate_rank4_against_explicit_sum():
    # T'_ijkl = Q_ia Q_jb Q_kc Q_ld T_abcd written out with einsum in the test
    T = RNG.normal(size=(2,) * 4)
    q = Q(0.9)
    assert np.allclose(av.rotate(T, 0.9), np.einsum("ia,jb,kc,ld,abcd->ijkl", q, q, q, q, T), atol=1e-14)


def test_rotate_batch_of_angles_and_bad_shape():
    T = RNG.normal(size=(2, 2, 2))
    phis = np.array([0.1, 0.2, 0.3])
    out = av.rotate(T, phis)
    assert out.shape == (3, 2, 2, 2)
    assert np.allclose(out[1], av.rotate(T, 0.2))
    with pytest.raises(ValueError, match="shape"):
        av.rotate(np.zeros((3, 3)), 0.1)


# ---------------------------------------------------------------- exactness of the average


@pytest.mark.parametrize("rank", [4, 6])
def test_rotation_average_equals_quadrature_over_phi(rank):
    T = RNG.normal(size=(2,) * rank)
    expected = quad_vec(lambda p: av.rotate(T, p).ravel(), 0, 2 * np.pi, epsabs=1e-13)[0].reshape(T.shape) / (2 * np.pi)
    for n in (rank + 1, rank + 2, 3 * rank):
        assert np.allclose(av.rotation_average(T, n), expected, atol=1e-12)


def test_too_few_angles_is_refused_and_would_alias():
    T = RNG.normal(size=(2,) * 4)
    with pytest.raises(ValueError, match="rank \\+ 1"):
        av.rotation_average(T, 4)
    # with N = r = 4 the harmonic exp(4 i phi) aliases to the mean: the rule is no longer exact
    phis = 2 * np.pi * np.arange(4) / 4
    wrong = av.rotate(T, phis).mean(axis=0)
    assert not np.allclose(wrong, av.rotation_average(T), atol=1e-6)


def test_reuss_equals_quadrature_of_rotated_compliances_C_m():
    # full-rank C^m: Reuss = inv( (1/2pi) int inv(R M R^T) dphi ), matrix inverse over (11, 12, 21, 22)
    M4 = random_spd(4)
    Cm = notation.C_m_matrix(M4.reshape(2, 2, 2, 2))
    T = M4.reshape(2, 2, 2, 2)
    Sbar = quad_vec(lambda p: np.linalg.inv(av.rotate(T, p).reshape(4, 4)).ravel(), 0, 2 * np.pi,
                    epsabs=1e-13)[0].reshape(4, 4) / (2 * np.pi)
    expected = notation.C_m_matrix(np.linalg.inv(Sbar).reshape(2, 2, 2, 2))
    assert np.allclose(av.vrh(Cm, "C_m").reuss, expected, rtol=1e-10, atol=1e-12)


def test_reuss_C_M_equals_voigt_notation_inverse_average():
    # C^M is singular as a 4x4 (antisymmetric strain); in the 3x3 (e11, e22, 2 e12) form it is invertible:
    # Reuss = inv of the quadrature mean of inv(3x3 of the rotated tensor), an independent route
    M = random_spd(3)
    T = notation.C_M_full(M)
    Sbar = quad_vec(lambda p: np.linalg.inv(notation.C_M_matrix(av.rotate(T, p))).ravel(), 0, 2 * np.pi,
                    epsabs=1e-13)[0].reshape(3, 3) / (2 * np.pi)
    assert np.allclose(av.vrh(M, "C_M").reuss, np.linalg.inv(Sbar), rtol=1e-10, atol=1e-12)


# ------------------------------------------------------------------ isotropic fixed points


def test_vrh_of_isotropic_C_M_eq35_is_itself():
    # eq. (35): C11 = L(3kn + ks)/8, C33 = L(kn + ks)/8, C12 = L(kn - ks)/8 (L = l^2 N_p)
    kn, ks, L = 17.5, 8.75, 3.4641
    C11, C33, C12 = L * (3 * kn + ks) / 8, L * (kn + ks) / 8, L * (kn - ks) / 8
    M = np.array([[C11, C12, 0], [C12, C11, 0], [0, 0, C33]])
    r = av.vrh(M, "C_M")
    for X in (r.voigt, r.reuss, r.hill):
        assert np.allclose(X, M, atol=1e-12)
    assert r.rank == 3 and r.null_space_invariant


def test_vrh_of_isotropic_C_m_and_A_by_quadrature_is_itself():
    kn, ks, kns, G = 3.3, 3.0, 0.23, 0.05
    C, Ag, Au = quad_tensors(kn, ks, kns, G, L2=2.0, L4=0.7)
    Cm = notation.C_m_matrix(C)
    A = notation.A_matrix(Ag + Au)
    for M, kind in ((Cm, "C_m"), (A, "A"), (notation.C_M_matrix(C), "C_M")):
        r = av.vrh(M, kind)
        for X in (r.voigt, r.reuss, r.hill):
            assert np.allclose(X, M, atol=1e-11), kind


def test_vrh_of_hexagonal_C_M_is_itself_and_eq35():
    # hexagonal lattice: six contact directions k pi/3, sum_c K_ik n_j n_l l^2 / V by hand; rank-4 tensors
    # with 6-fold symmetry are isotropic in 2-D, so the average changes nothing
    kn, ks, w = 17.5, 8.75, 0.37  # w = l^2 / V per direction
    C = np.zeros((2,) * 4)
    for k in range(6):
        t = k * np.pi / 3
        n, s = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
        K = kn * np.outer(n, n) + ks * np.outer(s, s)
        C += w * np.einsum("ik,j,l->ijkl", K, n, n)
    M = notation.C_M_matrix(C)
    r = av.vrh(M, "C_M")
    for X in (r.voigt, r.reuss, r.hill):
        assert np.allclose(X, M, atol=1e-12)
    L = 6 * w  # l^2 N_p
    assert np.allclose(M, [[L * (3 * kn + ks) / 8, L * (kn - ks) / 8, 0],
                           [L * (kn - ks) / 8, L * (3 * kn + ks) / 8, 0], [0, 0, L * (kn + ks) / 8]], atol=1e-12)


# -------------------------------------------------------------------------- energy order


@pytest.mark.parametrize("kind,n", [("C_M", 3), ("C_m", 4), ("A", 8)])
def test_voigt_hill_reuss_energy_ordering(kind, n):
    for _ in range(3):
        M = random_spd(n)
        r = av.vrh(M, kind)
        v = RNG.normal(size=(500, n))
        eV, eH, eR = (np.einsum("ni,ij,nj->n", v, X, v) for X in (r.voigt, r.hill, r.reuss))
        tol = 1e-10 * np.abs(eV).max()
        assert np.all(eV >= eH - tol) and np.all(eH >= eR - tol)
        assert np.all(eR > 0)


def test_energy_ordering_jk_symmetric_A():
    # an A as the eq.-(27) experiments give it: rows/columns 112 = 121 and 212 = 221
    P = np.eye(8)
    for a, b in ((1, 2), (5, 6)):
        P[a, a] = P[b, b] = P[a, b] = P[b, a] = 0.5
    A = P @ random_spd(8) @ P
    r = av.vrh(A, "A")
    assert r.rank == 6 and r.null_space.shape == (8, 2) and r.null_space_invariant
    # null space = psi antisymmetric in (j, k): P annihilates it
    assert np.allclose(P @ r.null_space, 0, atol=1e-12)
    v = RNG.normal(size=(500, 8))
    eV, eH, eR = (np.einsum("ni,ij,nj->n", v, X, v) for X in (r.voigt, r.hill, r.reuss))
    assert np.all(eV >= eH - 1e-10) and np.all(eH >= eR - 1e-10)
    # Reuss keeps the common null space and stays positive on the range
    assert np.allclose(r.reuss @ r.null_space, 0, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(P @ r.reuss @ P)[2:] > 0)


def test_C_M_null_space_is_the_antisymmetric_strain():
    r = av.vrh(random_spd(3), "C_M")
    assert r.rank == 3 and r.null_space.shape == (4, 1) and r.null_space_invariant
    v = r.null_space[:, 0] / r.null_space[1, 0]
    assert np.allclose(v, [0, 1, -1, 0], atol=1e-12)  # order (11, 12, 21, 22)
    assert "rotation invariant" in r.note


def test_non_invariant_null_space_gives_zero_reuss_on_the_rotated_span():
    # generic rank-3 C^m: its null vector rotates, the rotated null vectors span more than one direction;
    # Reuss (limit of a vanishing stiffness on them) is zero on that span and says so
    M4 = random_spd(4, rank=3)
    Cm = notation.C_m_matrix(M4.reshape(2, 2, 2, 2))
    r = av.vrh(Cm, "C_m")
    assert r.rank == 3 and not r.null_space_invariant and r.soft_span_dim > 1
    assert "NOT rotation invariant" in r.note
    n0 = r.null_space[:, 0]
    R4 = r.reuss_full.reshape(4, 4)
    for phi in (0.3, 1.0, 2.2):
        q = Q(phi)
        assert np.allclose(R4 @ (np.kron(q, q) @ n0), 0, atol=1e-10)
    v = RNG.normal(size=(200, 4))
    eV, eR = (np.einsum("ni,ij,nj->n", v, X, v) for X in (r.voigt, r.reuss))
    assert np.all(eV >= eR - 1e-10)


def test_bad_input():
    with pytest.raises(ValueError, match="3x3"):
        av.vrh(np.eye(4), "C_M")
    with pytest.raises(ValueError, match="kind"):
        av.vrh(np.eye(3), "C_X")
    with pytest.raises(ValueError, match="non-finite"):
        av.vrh(np.full((3, 3), np.nan), "C_M")


# ---------------------------------------------------------------- what vrh() reports (mutation testing)

def test_vrh_reports_every_field_and_its_note():
    # an asymmetric C_m with the null vector e_21 (order 11, 12, 21, 22 of the full index basis): its
    # description, the asymmetry |M - M^T|/|M| computed here, the default and the chosen angle counts
    M = np.diag([3.0, 2.0, 1.0, 0.0])                      # over (11, 22, 12, 21): gamma_21 costs nothing
    M[0, 1] = 0.5
    r = av.vrh(M, "C_m")
    assert r.kind == "C_m" and r.dim == 4 and r.rank == 3 and r.n_angles == 6     # default r + 2
    asym = np.linalg.norm(M - M.T) / np.linalg.norm(M)
    assert r.asymmetry == pytest.approx(asym, rel=1e-14)
    assert r.note.startswith("C_m: rank 3 of 4 over the full index basis; null space of dimension 1 "
                             "spanned by (+1*21).")
    assert f"Input asymmetry |M - M^T|/|M| = {asym:.2e}; Reuss used the symmetric part." in r.note
    assert r.note.endswith("Exact rotation average with 6 equispaced angles.")
    np.testing.assert_allclose(r.voigt_full, av.rotation_average(av.to_full(M, "C_m")), atol=1e-14)
    np.testing.assert_allclose(r.hill_full, (r.voigt_full + r.reuss_full) / 2, atol=1e-14)
    d = r.to_dict()
    assert set(d) == {"kind", "voigt", "reuss", "hill", "rank", "dim", "null_space", "null_space_invariant",
                      "soft_span_dim", "asymmetry", "n_angles", "note"}
    for key in ("kind", "rank", "dim", "null_space_invariant", "soft_span_dim", "asymmetry", "n_angles", "note"):
        assert d[key] == getattr(r, key), key
    for key in ("voigt", "reuss", "hill", "null_space"):
        np.testing.assert_array_equal(d[key], getattr(r, key))
    assert av.vrh(M, "C_m", n_angles=9).n_angles == 9
    assert "9 equispaced angles" in av.vrh(M, "C_m", n_angles=9).note


def test_vrh_notes_of_invariant_and_non_invariant_null_spaces():
    r = av.vrh(random_spd(3), "C_M")                       # the antisymmetric strain: invariant
    assert ("null space of dimension 1 spanned by (-1*12 +1*21)." in r.note
            or "null space of dimension 1 spanned by (+1*12 -1*21)." in r.note)
    assert ("The null space is rotation invariant: Reuss = inverse of the mean pseudo-inverse on the common "
            "range (stiffness 0 on the null space).") in r.note
    assert "asymmetry" not in r.note and r.asymmetry == 0.0
    g = av.vrh(np.diag([3.0, 2.0, 1.0, 0.0]), "C_m")      # e_21 rotates: not invariant
    assert (f"The null space is NOT rotation invariant: the rotated null spaces span {g.soft_span_dim} "
            "dimensions, on which the Reuss stiffness is 0 (limit of a vanishing stiffness there).") in g.note
    p = av.vrh(random_spd(4), "C_m")                        # positive definite: no null space at all
    assert p.null_space.shape == (4, 0) and p.null_space_invariant and p.soft_span_dim == 0
    assert "no null space (invertible over the full index basis)" in p.note
    assert "null space is" not in p.note


def test_reuss_of_the_zero_tensor_is_zero_and_eigenvalues_below_rcond_are_null():
    z = av.vrh(np.zeros((4, 4)), "C_m")
    assert z.rank == 0 and z.null_space.shape == (4, 4) and z.asymmetry == 0.0
    np.testing.assert_array_equal(z.reuss, np.zeros((4, 4)))
    # eigenvalue 1e-9 of 100: below rcond = 1e-10 relative? no (1e-11 relative is below): rank 3
    M = np.diag([100.0, 50.0, 20.0, 1e-9])
    assert av.vrh(M, "C_m").rank == 3
    assert av.vrh(M, "C_m", rcond=1e-12).rank == 4


def test_reuss_full_refuses_odd_ranks_and_too_few_angles():
    for T in (np.ones((2, 2, 2)), np.float64(1.0)):
        with pytest.raises(ValueError, match=rf"^Reuss average needs an even-rank tensor, got rank {np.ndim(T)}$"):
            av.reuss_full(T)
    with pytest.raises(ValueError, match=r"^n_angles=4 is too few for a rank-4 tensor: .* n_angles >= rank \+ 1 = 5$"):
        av.reuss_full(np.ones((2,) * 4), n_angles=4)


def test_one_vrh_for_both_dimensions():
    # the dimension is read from the matrix (C_M 6x6 is 3-D) and selects the group; n_angles belongs to
    # the 2-D rule only; a dimension given against the shape is refused
    M = np.diag([5.0, 4.0, 3.0, 1.0, 1.0, 1.0])
    r = av.vrh(M, "C_M", dim=3)
    assert r.n_angles is None and r.isotropic.shape == (3,) and r.note.startswith("C_M (3-D): rank 6 of 9")
    np.testing.assert_array_equal(r.voigt, av.vrh(M, "C_M").voigt)
    assert "n_angles" not in r.to_dict() and "isotropic" in r.to_dict()
    assert av.vrh(np.eye(3), "C_M").n_angles is not None                      # 3x3: the 2-D rule
    with pytest.raises(ValueError, match=r"^C_M must be a 3x3 \(2-D\) or 6x6 \(3-D\) matrix, got shape \(5, 5\)$"):
        av.vrh(np.eye(5), "C_M")
    with pytest.raises(ValueError):
        av.vrh(M, "C_M", dim=2)
    with pytest.raises(ValueError, match="n_angles applies to 2-D"):
        av.vrh(M, "C_M", n_angles=6, dim=3)
    with pytest.raises(ValueError, match="dim must be 2 or 3"):
        av.vrh(np.eye(3), "C_M", dim=4)
    out = av.vrh_all({"C_M": random_spd(3), "C_m": None})
    assert set(out) == {"C_M"} and out["C_M"].n_angles == 6


def test_3d_isotropic_coefficients_and_exact_3d_note():
    # T = lam d_ij d_kl + mu d_ik d_jl + mu' d_il d_jk is isotropic: its coefficients are (lam, mu, mu')
    # in the pairing order of so3.isotropic_basis, and its Voigt average is itself
    lam, mu, mu2 = 1.5, 0.7, 0.2
    d = np.eye(3)
    T = (lam * np.einsum("ij,kl->ijkl", d, d) + mu * np.einsum("ik,jl->ijkl", d, d)
         + mu2 * np.einsum("il,jk->ijkl", d, d))
    r = av.vrh(av.from_full(T, "C_m", 3), "C_m", dim=3)
    np.testing.assert_allclose(r.isotropic, [lam, mu, mu2], atol=1e-14)
    assert r.to_dict()["isotropic"] == r.isotropic.tolist()
    np.testing.assert_allclose(r.voigt_full, T, atol=1e-14)
    assert r.note == ("C_m (3-D): rank 9 of 9 over the full index basis; no null space (invertible over the "
                      "full index basis). Exact SO(3) average by projection onto the isotropic tensors.")
    with pytest.raises(ValueError, match=r"^n_angles applies to 2-D averages only \(the SO\(3\) average is an "
                                         r"exact projection\)$"):
        av.vrh(av.from_full(T, "C_m", 3), "C_m", n_angles=6, dim=3)


def test_asymmetry_of_a_small_tensor_and_the_exact_2d_notes():
    # |M| < 1: the asymmetry |M - M^T|/|M| is still reported (computed here by hand)
    M = 1e-3 * np.array([[3.0, 0.5, 0, 0], [0, 2.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 0]])
    r = av.vrh(M, "C_m")
    asym = np.sqrt(0.5**2 + 0.5**2) / np.sqrt(9 + 0.25 + 4 + 1)        # |M - M^T| / |M|, the 1e-3 cancels
    assert r.asymmetry == pytest.approx(asym, rel=1e-14)
    # the null vector e_21 (a rank-2 tensor e2 (x) e1) rotates in its deviatoric part (2 dimensions,
    # angle 2 phi) and its antisymmetric part (1, fixed): its rotations span 3 dimensions
    assert r.soft_span_dim == 3
    assert r.note == ("C_m: rank 3 of 4 over the full index basis; null space of dimension 1 spanned by (+1*21). "
                      "The null space is NOT rotation invariant: the rotated null spaces span 3 dimensions, on which "
                      "the Reuss stiffness is 0 (limit of a vanishing stiffness there). "
                      f"Input asymmetry |M - M^T|/|M| = {asym:.2e}; Reuss used the symmetric part. "
                      "Exact rotation average with 6 equispaced angles.")
    p = av.vrh(np.diag([4.0, 3.0, 2.0, 1.0]), "C_m")
    assert p.note == ("C_m: rank 4 of 4 over the full index basis; no null space (invertible over the full index "
                      "basis). Exact rotation average with 6 equispaced angles.")
    # two null vectors e_12, e_21 of a diagonal matrix: both listed, comma separated
    two = av.vrh(np.diag([3.0, 2.0, 0.0, 0.0]), "C_m")
    assert ("null space of dimension 2 spanned by (+1*12), (+1*21)." in two.note
            or "null space of dimension 2 spanned by (+1*21), (+1*12)." in two.note)


def test_span_of_a_rotated_rank_6_null_vector_is_four_dimensional():
    # (R^2)^(x)3 under R(phi) = Q (x) Q (x) Q splits into frequencies 1 (three pairs) and 3 (one pair): the
    # orbit of a generic vector spans 2 dimensions in each frequency, 4 in all; Reuss is zero there
    X = RNG.normal(size=(8, 7))
    r = av.vrh(X @ X.T, "A")
    assert r.rank == 7 and r.soft_span_dim == 4 and not r.null_space_invariant
    n0 = r.null_space[:, 0]
    for phi in (0.4, 1.3, 2.9):
        q = Q(phi)
        assert np.allclose(r.reuss @ (np.kron(np.kron(q, q), q) @ n0), 0, atol=1e-9)


def test_reuss_defaults_and_rcond_of_every_entry_point():
    # full-rank C^m: Reuss = inverse of the quadrature mean of the rotated inverses (as above), through
    # reuss_full, reuss_average and vrh_all with their default rcond
    M4 = random_spd(4)
    T = M4.reshape(2, 2, 2, 2)
    Sbar = quad_vec(lambda p: np.linalg.inv(av.rotate(T, p).reshape(4, 4)).ravel(), 0, 2 * np.pi,
                    epsabs=1e-13)[0].reshape(4, 4) / (2 * np.pi)
    expected = np.linalg.inv(Sbar).reshape(T.shape)
    np.testing.assert_allclose(av.reuss_full(T)[0], expected, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(av.reuss_average(T, 2)[0], expected, rtol=1e-10, atol=1e-12)
    Cm = notation.C_m_matrix(T)
    np.testing.assert_allclose(av.vrh_all({"C_m": Cm})["C_m"].reuss, notation.C_m_matrix(expected),
                               rtol=1e-10, atol=1e-12)
    # from_full / to_full default to 2-D
    np.testing.assert_array_equal(av.from_full(T, "C_m"), Cm)
    # an eigenvalue 1e-11 relative is null at the default rcond = 1e-10, kept at 1e-12: every entry point
    # passes rcond on
    D = np.diag([100.0, 50.0, 20.0, 1e-9])
    TD = av.to_full(D, "C_m")
    assert av.reuss_full(TD)[1]["rank"] == 3 and av.reuss_full(TD, rcond=1e-12)[1]["rank"] == 4
    assert av.vrh_all({"C_m": D})["C_m"].rank == 3 and av.vrh_all({"C_m": D}, rcond=1e-12)["C_m"].rank == 4


def test_vrh_all_in_3d_is_the_3d_average():
    # dim is passed on: an isotropic 3-D C_m (lam, mu, mu') is its own Reuss average
    lam, mu, mu2 = 1.5, 0.7, 0.2
    d = np.eye(3)
    T = (lam * np.einsum("ij,kl->ijkl", d, d) + mu * np.einsum("ik,jl->ijkl", d, d)
         + mu2 * np.einsum("il,jk->ijkl", d, d))
    out = av.vrh_all({"C_m": av.from_full(T, "C_m", 3)}, dim=3)
    assert out["C_m"].dim == 9 and out["C_m"].n_angles is None
    np.testing.assert_allclose(out["C_m"].reuss_full, T, atol=1e-12)
