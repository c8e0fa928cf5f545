"""The 3-D continua and the sphere study (runtime.mechanics.wave_models_3d) against values written out by hand.

References written here, none from the code under test:

* ``P(k)`` entry by entry from ``e_ij = (k_i a_j + k_j a_i) / 2`` in the Voigt order ``11, 22, 33, 23, 13, 12``
  with engineering shears;
* the Christoffel matrix of a cubic ``C`` (``Gamma_ii = C11 n_i^2 + C44 (1 - n_i^2)``, ``Gamma_ij = (C12 + C44)
  n_i n_j``) and, for a C with all 21 entries, the sum ``C_ijkl k_j k_l`` over the fourth-order tensor filled from
  the Voigt matrix by a loop (``C_ijkl = C_IJ``, ``I`` the Voigt index of ``ij``);
* ``l^2 = -d / c`` where ``d < 0`` by hand, and fcc with central springs along ``[100]``: ``m omega^2 = K_n (1 -
  cos(k a / 2)) diag(4, 2, 2)`` (8 of the 12 neighbours have ``k.l = +-k a / 2``, ``a = sqrt 2``), so ``rho_bar
  omega^2 = c k^2 + d k^4 + ...`` with ``c = (2, 2, 4) K_n / a^3`` and ``d = -c / 24`` (``1 - cos x = x^2/2 -
  x^4/24``): ``l^2 = 1/24`` on every branch;
* the zone boundary of a sheared cell by brute force over ``|i|, |j|, |k| <= 6``;
* the alignment of degenerate levels: modes rotated inside a level come back to the previous ones exactly, and
  otherwise to ``P Q`` with ``Q`` the unitary polar factor of ``P^H M U_sel`` (``scipy.linalg.polar``).

Tolerances: sums of a few products of numbers of order 1-100 (1e-14 relative); eigenvalues of 3x3 and 24x24
Hermitian matrices (``eigh``: 1e-12 of the largest); the unitary factors of 2x2 SVDs (1e-14).
"""

import itertools
import warnings

import numpy as np
import pytest
import scipy.linalg

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics import wave_models_3d as w3

KN = 17.5
RHO = 2650.0
A_FCC = np.sqrt(2.0)                                   # conventional cube of fcc:1:1:1 (contact distance 1)
M_SPHERE = RHO * 1e-15 * 4.0 / 3.0 * np.pi * 0.5**3    # kN s^2/mm, radius 0.5
RHO_BAR = 4 * M_SPHERE / A_FCC**3                      # kN s^2/mm^4 (4 spheres per cube)
VOIGT = {(0, 0): 0, (1, 1): 1, (2, 2): 2, (1, 2): 3, (2, 1): 3, (0, 2): 4, (2, 0): 4, (0, 1): 5, (1, 0): 5}


# ---- strain operator and Christoffel matrix ----------------------------------------------------------------------

def test_strain_operator_entry_by_entry():
    a, b, c = 0.3, -1.7, 2.9
    want = np.array([[a, 0, 0],          # e11 = k1 a1
                     [0, b, 0],          # e22
                     [0, 0, c],          # e33
                     [0, c, b],          # 2 e23 = k2 a3 + k3 a2
                     [c, 0, a],          # 2 e13 = k1 a3 + k3 a1
                     [b, a, 0]])         # 2 e12 = k1 a2 + k2 a1
    P = w3.strain_operator([a, b, c])   # one vector: a batch of one
    assert P.shape == (1, 6, 3) and P.dtype == float
    np.testing.assert_array_equal(P[0], want)
    Pi = w3.strain_operator(np.array([[1, 2, 3], [0, 0, 0]]))   # integers are read as floats
    assert Pi.dtype == float
    np.testing.assert_array_equal(Pi[1], np.zeros((6, 3)))
    np.testing.assert_array_equal(Pi[0][3:], [[0, 3, 2], [3, 0, 1], [2, 1, 0]])


def test_christoffel_of_a_cubic_tensor_off_the_axes():
    C11, C12, C44 = 30.0, 11.0, 7.0
    C = np.zeros((6, 6))
    C[:3, :3] = C12
    C[[0, 1, 2], [0, 1, 2]] = C11
    C[[3, 4, 5], [3, 4, 5]] = C44
    n = np.array([[0.2, -0.6, 0.7], [1.0, 2.0, -3.0]])
    G = w3.christoffel(C, n)
    for g, v in zip(G, n):
        want = (C12 + C44) * np.outer(v, v)
        want[np.diag_indices(3)] = C11 * v**2 + C44 * (v @ v - v**2)
        np.testing.assert_allclose(g, want, rtol=1e-14)     # a few products of numbers of order 1-30


def test_christoffel_of_a_fully_anisotropic_tensor_against_the_fourth_order_sum():
    rng = np.random.default_rng(4)
    S = rng.normal(size=(6, 6))
    C = S @ S.T + 6 * np.eye(6)                          # symmetric, all 21 entries distinct
    Cf = np.zeros((3, 3, 3, 3))
    for i, j, k, l in itertools.product(range(3), repeat=4):
        Cf[i, j, k, l] = C[VOIGT[i, j], VOIGT[k, l]]
    kv = np.array([[0.4, 1.1, -0.8]])
    want = np.einsum("ijkl,j,l->ik", Cf, kv[0], kv[0])
    np.testing.assert_allclose(w3.christoffel(C, kv)[0], want, rtol=1e-13, atol=1e-13 * np.abs(want).max())
    with pytest.raises(ValueError, match=r"^C\^M of spheres is \[6, 6\] \(Voigt\), got shape \[6, 5\]$"):
        w3.christoffel(C[:, :5], kv)


def test_cauchy_branches_are_zero_at_k_zero_and_nan_where_c_is_not_positive_definite():
    C = np.diag([30.0, 30.0, 30.0, -4.0, 9.0, 9.0])     # C44 < 0 along one shear: not positive definite
    k = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # the negative omega^2 is a NaN, not a warning
        w = w3.cauchy_omega(C, k, 1000.0)
    rho = 1000.0 * 1e-15
    np.testing.assert_array_equal(w[0], [0.0, 0.0, 0.0])    # Gamma(0) = 0 exactly: omega = 0, not NaN
    # along x: Gamma = diag(C11, C66, C55) k^2 = diag(30, 9, 9) * 4; along y: diag(C66, C11, C44) * 9
    np.testing.assert_allclose(w[1], np.sqrt(np.array([9.0, 9.0, 30.0]) * 4 / rho), rtol=1e-14)
    assert np.isnan(w[2, 0])
    np.testing.assert_allclose(w[2, 1:], np.sqrt(np.array([9.0, 30.0]) * 9 / rho), rtol=1e-14)


# ---- the long-wave inertia gradient -------------------------------------------------------------------------------

def test_inertia_lengths_by_hand_and_the_refusal_names_the_smallest_c():
    c = np.array([[4.0, 8.0, 16.0], [2.0, 5.0, 0.5]])
    d = np.array([[-1.0, 0.0, 2.0], [-0.5, -1e-3, 0.0]])
    l2 = w3.inertia_lengths(c, d)
    np.testing.assert_array_equal(l2, [[0.25, 0.0, 0.0], [0.25, 2e-4, 0.0]])      # c = 0.5 < 1 is accepted
    assert not np.any(np.signbit(l2))                   # d = 0 gives +0, not -0/c
    l2i = w3.inertia_lengths([1, 2, 4], [-1, -1, -2])   # integers are read as floats
    np.testing.assert_array_equal(l2i, [1.0, 0.5, 0.5])
    with pytest.raises(ValueError, match=r"^the long-wave inertia gradient needs c > 0 on every acoustic branch \(a "
                                         r"positive definite Christoffel matrix\); got min c = -0\.25 GPa$"):
        w3.inertia_lengths(np.array([3.0, -0.25, 0.0]), np.zeros(3))
    with pytest.raises(ValueError, match=r"got min c = 0 GPa$"):
        w3.inertia_lengths(np.array([3.0, 0.0, 1.0]), np.zeros(3))


def test_inertia_gradient_branches_keep_their_order():
    c, l2 = [40.0, 10.0, 20.0], [0.0, 0.5, 0.25]        # not ascending: each branch is its own
    w = w3.inertia_gradient_omega(c, l2, [2.0], 500.0)
    rho = 500.0 * 1e-15
    want = np.sqrt(np.array([40.0 * 4, 10.0 * 4 / 3.0, 20.0 * 4 / 2.0]) / rho)    # c k^2 / (1 + l^2 k^2)
    np.testing.assert_allclose(w, [want], rtol=1e-15)


# ---- reciprocal basis and zone boundary ---------------------------------------------------------------------------

SHEARED = np.array([[1.0, 0.0, 0.0], [0.9, 0.5, 0.0], [0.3, 0.2, 0.8]]).T    # columns a1, a2, a3


def test_reciprocal_basis_of_a_sheared_cell():
    b = w3.reciprocal_3d(SHEARED)
    np.testing.assert_allclose(SHEARED.T @ b, 2 * np.pi * np.eye(3), atol=1e-14)   # a_i . b_j = 2 pi delta_ij


def brute_zone_boundary(cell, n):
    n = np.asarray(n, float) / np.linalg.norm(n)
    b = 2 * np.pi * np.linalg.inv(cell).T
    best = np.inf
    for ijk in itertools.product(range(-6, 7), repeat=3):
        if any(ijk):
            G = b @ np.array(ijk, float)
            if G @ n > 1e-9:
                best = min(best, (G @ G) / (2 * (G @ n)))
    return best


@pytest.mark.parametrize("n", [(1, 0, 0), (0, 3, 0), (0, 0, 1), (1, 1, 1), (-2, 1, 0.5), (0.3, -1, 2)])
def test_zone_boundary_of_a_sheared_cell_by_brute_force(n):
    z = w3.zone_boundary_3d(SHEARED, n)
    assert z == pytest.approx(brute_zone_boundary(SHEARED, n), rel=1e-13)


def test_zone_boundary_of_a_cube_along_an_axis_divides_by_no_zero():
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # the faces parallel to n (n.G = 0) are left out
        z = w3.zone_boundary_3d(2.0 * np.eye(3), [0, 5, 0])
    assert z == pytest.approx(np.pi / 2.0, rel=1e-15)


# ---- degenerate levels ----------------------------------------------------------------------------------------------

MASS = np.array([1.0, 2.0, 3.0, 4.0])


def m_orthonormal(seed):
    """Four modes [4, 4], complex, orthonormal in the mass inner product ``U^H diag(MASS) U = I``."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)) + 1j * rng.normal(size=(4, 4)))
    return Q / np.sqrt(MASS)[:, None]


def unitary2(t, phase):
    return np.array([[np.cos(t), -np.sin(t) * np.exp(1j * phase)], [np.sin(t), np.cos(t) * np.exp(1j * phase)]])


def test_align_degenerate_undoes_rotations_on_both_sides_of_the_start_and_along_the_chain():
    U = m_orthonormal(0)
    modes = np.stack([U.copy() for _ in range(4)])
    for j, (t, ph) in zip((0, 2, 3), ((0.7, 0.3), (-1.1, 2.0), (0.4, -0.9))):
        modes[j][:, 1:3] = U[:, 1:3] @ unitary2(t, ph)   # the pair at columns 1, 2 in another basis
    omega = np.array([[1.0, 2.0, 2.0, 3.0]] * 4)
    out = w3.align_degenerate(omega, modes, MASS, 1)
    for j in range(4):
        np.testing.assert_allclose(out[j], U, atol=1e-14)     # 2x2 SVDs of unitary matrices: round-off
    np.testing.assert_array_equal(modes[0][:, 1:3], U[:, 1:3] @ unitary2(0.7, 0.3))   # the input is not changed


def test_align_degenerate_takes_the_previous_modes_of_largest_overlap_in_their_order():
    U = m_orthonormal(1)
    a = np.deg2rad(30.0)
    # the level (columns 0, 1) spans cos a U1 + sin a U0 and U3: overlaps with the previous modes 0.25, 0.75, 0, 1,
    # so it is aligned to the previous modes 1 and 3, in that order
    P = np.stack([np.cos(a) * U[:, 1] + np.sin(a) * U[:, 0], U[:, 3]], axis=1) @ unitary2(0.5, 1.0)
    nxt = np.concatenate([P, U[:, [2]] * np.exp(0.4j), U[:, [0]]], axis=1)
    modes = np.stack([U, nxt])
    omega = np.array([[1.0, 2.0, 3.0, 4.0], [1.5, 1.5, 2.5, 3.5]])
    out = w3.align_degenerate(omega, modes, MASS, 0)
    Csel = P.conj().T @ (MASS[:, None] * U[:, [1, 3]])
    Q, _ = scipy.linalg.polar(Csel)                     # Csel = Q H, H Hermitian positive semi-definite
    np.testing.assert_allclose(out[1][:, :2], P @ Q, atol=1e-14)
    np.testing.assert_array_equal(out[1][:, 2:], nxt[:, 2:])       # single levels untouched


def test_a_level_is_the_run_within_the_tolerance_of_its_first_member_relative_to_the_largest():
    U = m_orthonormal(2)
    # omega^2 = 1, 1 + 5e-8, 1 + 1.2e-7, 100: tol = 1e-9 * 100, so columns 0, 1 are one level and column 2 is
    # alone (1.2e-7 above the level's first member), though it is within tol of column 1; in omega (largest 10)
    # the same gaps are 2.5e-8 and 6e-8 against 1e-8: the level is one of omega^2, not of omega
    lam = np.array([1.0, 1.0 + 5e-8, 1.0 + 1.2e-7, 100.0])
    nxt = U.copy()
    nxt[:, :2] = U[:, :2] @ unitary2(0.8, 0.2)
    nxt[:, 2] = U[:, 2] * np.exp(1.3j)                   # a phase only: a single level keeps it
    modes = np.stack([U, nxt])
    omega = np.sqrt(np.stack([lam, lam]))
    out = w3.align_degenerate(omega, modes, MASS, 0)
    np.testing.assert_allclose(out[1][:, :2], U[:, :2], atol=1e-14)
    np.testing.assert_array_equal(out[1][:, 2:], nxt[:, 2:])
    # round-off apart (1e-15 relative) at small omega is still one level: the tolerance is relative
    # (omega^2 ~ 1e-12: an absolute floor of the tolerance at 1e-9 would make all four one level)
    small = 1e-6 * np.sqrt(np.stack([[1.0, 1.0 + 1e-15, 3.0, 4.0]] * 2))
    nxt2 = U * np.exp(1j * np.array([0.0, 0.0, 0.7, -0.5]))[None, :]
    nxt2[:, :2] = U[:, :2] @ unitary2(-0.6, 0.9)
    out2 = w3.align_degenerate(small, np.stack([U, nxt2]), MASS, 0)
    np.testing.assert_allclose(out2[1][:, :2], U[:, :2], atol=1e-14)
    np.testing.assert_array_equal(out2[1][:, 2:], nxt2[:, 2:])


def level_of_two(rows):
    """``X`` [4, 2] with orthonormal columns, rows 0, 1 as given and rows 2, 3 completing them (``X[3, 0] = 0``):
    the level's modes are ``U X``, so ``|X[j]|^2`` is the overlap of previous mode ``j`` with the level."""
    (p, q), (r, _) = rows
    a2 = -np.sqrt(1 - p**2 - r**2)
    b2 = -p * q / a2
    b3 = np.sqrt(1 - q**2 - b2**2)
    X = np.array([[p, q], [r, 0.0], [a2, b2], [0.0, b3]])
    np.testing.assert_allclose(X.T @ X, np.eye(2), atol=1e-15)
    return X


@pytest.mark.parametrize("rows, chosen", [
    # |X_j|^2 = 0.5, 0.5625, 0.521, 0.417: previous modes 1, 2 (their sums |X_j1| + |X_j2| would choose 0, 2)
    (((0.5, 0.5), (0.75, 0.0)), [1, 2]),
    # |X_j|^2 = 0.4525, 0.4356, 0.475, 0.637: previous modes 2, 3 (the cubes |X_j1|^3 + |X_j2|^3 would choose 1, 3)
    (((0.5, 0.45), (0.66, 0.0)), [2, 3]),
])
def test_the_overlap_of_a_previous_mode_with_a_level_is_its_squared_norm(rows, chosen):
    U = m_orthonormal(3)
    X = level_of_two(rows)
    sq = np.sum(X**2, axis=1)
    assert set(np.argsort(-sq)[:2]) == set(chosen)
    P = U @ X
    nxt = np.concatenate([P, U[:, [0]], U[:, [1]]], axis=1)
    omega = np.array([[1.0, 2.0, 3.0, 4.0], [1.5, 1.5, 2.5, 3.5]])
    out = w3.align_degenerate(omega, np.stack([U, nxt]), MASS, 0)
    Q, _ = scipy.linalg.polar(P.conj().T @ (MASS[:, None] * U[:, chosen]))
    np.testing.assert_allclose(out[1][:, :2], P @ Q, atol=1e-14)


# ---- a sphere crystal: fcc with central springs along [100] ------------------------------------------------------

def fcc_100(k):
    """omega [m, 3] ascending of fcc central springs along [100] (module docstring)."""
    k = np.asarray(k, float)
    s = KN * (1 - np.cos(k * A_FCC / 2))[:, None] * np.array([2.0, 2.0, 4.0])[None, :]
    return np.sqrt(s / M_SPHERE)


def test_study_of_fcc_along_a_cube_axis_by_hand():
    import time

    asm = from_spec("fcc:1:1:1")
    t0 = time.perf_counter()
    r = w3.study_3d(asm, k_n=KN, k_s=0.0, directions=[(2, 0, 0)], n_k=5, n_branches=4)
    elapsed = time.perf_counter() - t0
    assert r["assembly"] == "fcc 1x1x1" and r["dim"] == 3 and r["rho"] == RHO
    assert r["units"] == {"k": "1/mm", "omega": "rad/s", "c": "GPa", "d": "kN", "rho_bar": "kg/m^3", "l2": "mm^2"}
    assert r["constants"] == {"k_n": KN, "k_s": 0.0, "G": 0.0, "G_t": 0.0, "C_M": "periodic",
                              "c, d": "exact long-wave expansion"}
    assert r["rho_bar"] == pytest.approx(RHO_BAR / 1e-15, rel=1e-14)
    assert r["mean_diameter_mm"] == 1.0 and r["k_max"] is None and r["warnings"] == []
    assert r["k_max_rule"] == "the first Brillouin zone of the cell along each direction"
    # C^M of fcc central springs: C11 = 2 C12 = 2 C44 = 2 K_n / a
    C11, C12 = 2 * KN / A_FCC, KN / A_FCC
    want_C = np.zeros((6, 6))
    want_C[:3, :3] = C12
    want_C[[0, 1, 2], [0, 1, 2]] = C11
    want_C[[3, 4, 5], [3, 4, 5]] = C12
    np.testing.assert_allclose(r["C_M"], want_C, atol=1e-12 * C11)        # static condensation: round-off
    c = np.array([2.0, 2.0, 4.0]) * KN / A_FCC**3
    lw = r["long_wave"]
    assert lw["directions"] == [[1.0, 0.0, 0.0]]
    np.testing.assert_allclose(lw["c"], [c], rtol=1e-12)
    np.testing.assert_allclose(lw["d"], [-c / 24], rtol=1e-9)        # the k^4 term: two solves, 1e-9
    np.testing.assert_allclose(lw["christoffel_of_C_M"], [[C12, C12, C11]], rtol=1e-12)
    assert lw["diagnostics"]["n_dofs"] == 12       # central springs: no stiffness on the rotations, 4 x 3 DOFs
    (e,) = r["directions"]
    zone = np.pi / A_FCC
    assert e["direction"] == [2.0, 0.0, 0.0] and e["unit"] == [1.0, 0.0, 0.0]
    assert e["k_max"] == e["zone_boundary"] == pytest.approx(zone, rel=1e-15)
    k = np.linspace(0, zone, 5)
    np.testing.assert_allclose(e["k"], k, rtol=1e-15)
    assert e["method"].startswith("dense") and np.shape(e["omega"]) == (5, 4) and len(e["labels"]) == 4
    assert np.shape(e["shares"]) == (5, 4, 3) and "shares_null" in e
    ref = fcc_100(k)
    top = ref.max()
    assert e["acoustic_followed"] is True and len(e["acoustic_min_overlap"]) == 3 and "acoustic_note" not in e
    np.testing.assert_allclose(e["acoustic_omega"], ref, rtol=1e-10, atol=1e-6 * top)   # eigh round-off at k = 0
    np.testing.assert_allclose(e["long_wave"]["c"], c, rtol=1e-12)
    np.testing.assert_allclose(e["long_wave"]["d"], -c / 24, rtol=1e-9)
    cau, ig = e["models"]["cauchy"], e["models"]["inertia_gradient_longwave"]
    assert set(e["models"]) == {"cauchy", "inertia_gradient_longwave"}
    assert cau["stable"] is True and cau["determined"] == ["C_M (periodic)", "rho_bar"] and cau["fitted"] == []
    assert ig["stable"] is True and ig["fitted"] == []
    assert ig["determined"] == ["c(n), d(n) (exact long waves)", "rho_bar"]
    np.testing.assert_allclose(ig["l2"], [1 / 24] * 3, rtol=1e-9)
    w_c = np.sqrt(c / RHO_BAR)[None, :] * k[:, None]
    w_ig = np.sqrt(c[None, :] * k[:, None] ** 2 / (RHO_BAR * (1 + k[:, None] ** 2 / 24)))
    np.testing.assert_allclose(cau["omega"], w_c, rtol=1e-12)
    np.testing.assert_allclose(ig["omega"], w_ig, rtol=1e-9)
    for model, w in (("cauchy", w_c), ("inertia_gradient_longwave", w_ig)):
        for tol, got in zip((0.01, 0.05), e["models"][model]["validity"]):
            err = np.max(np.abs(w[1:] - ref[1:]) / ref[1:], axis=1)
            bad = np.flatnonzero(err > tol)
            last = k.size - 1 if bad.size == 0 else bad[0]     # index in k of the last k within tol (k[1:] shifted)
            assert got["tol"] == tol and got["whole_range"] == (bad.size == 0)
            assert got["k_per_mm"] == pytest.approx(k[last], rel=1e-12)
            assert got["omega_rad_s"] == pytest.approx(ref[last, 2], rel=1e-10)
            assert got["wavelength_in_diameters"] == pytest.approx(2 * np.pi / k[last], rel=1e-12)
    assert 0 < r["seconds"] <= elapsed


def test_at_the_zone_boundary_the_acoustic_branches_are_not_the_three_lowest():
    # n_k = 2: the first k > 0 is the conventional cell's zone boundary pi / a along [100], where a folded pair
    # meets the transverse acoustic pair (four branches at K_n (2 - 2 cos(pi/2)) / m) and the longitudinal acoustic
    # one lies above them: the three are picked by their uniform translation, not by order
    asm = from_spec("fcc:1:1:1")
    r = w3.study_3d(asm, k_n=KN, k_s=0.0, directions=[(1, 0, 0)], n_k=2, models=[])
    (e,) = r["directions"]
    want = np.sqrt(KN * np.array([2.0, 2.0, 4.0]) / M_SPHERE)
    np.testing.assert_allclose(e["acoustic_omega"][1], want, rtol=1e-12)      # eigh of a 12x12: round-off
    np.testing.assert_allclose(e["omega"][1][:4], [want[0]] * 4, rtol=1e-12)   # the four lowest sorted


def test_study_with_one_model_a_given_k_max_and_its_warning():
    asm = from_spec("fcc:1:1:1")
    z100, z110 = np.pi / A_FCC, np.pi                   # the cube's zone along [100] and [110]
    r = w3.study_3d(asm, k_n=KN, k_s=4.0, G=0.3, directions=[(1, 0, 0), (1, 1, 0)], n_k=2, models=["cauchy"],
                    k_max=2.5, tolerances=(0.2,))
    assert r["constants"]["G_t"] == 0.3 and r["constants"]["k_s"] == 4.0        # G_t defaults to G
    assert r["k_max"] == 2.5 and r["k_max_rule"] == "given" and r["warnings"] == []   # inside the zone along [110]
    assert [e["k_max"] for e in r["directions"]] == [2.5, 2.5]
    assert [e["zone_boundary"] for e in r["directions"]] == [pytest.approx(z100, rel=1e-15),
                                                            pytest.approx(z110, rel=1e-15)]
    assert all(list(e["models"]) == ["cauchy"] and len(e["models"]["cauchy"]["validity"]) == 1
               for e in r["directions"])
    r = w3.study_3d(asm, k_n=KN, k_s=4.0, G_t=0.1, directions=[(1, 1, 0)], n_k=2, models=[], k_max=3.2)
    assert r["constants"]["G_t"] == 0.1 and r["directions"][0]["models"] == {}
    assert r["warnings"] == ["k_max = 3.2/mm passes the first Brillouin zone of the cell along every direction: "
                             "beyond it the discrete branches are folded, and every validity range compares the "
                             "continua with folded branches"]
    # at the zone boundary itself (to 1e-9) it does not pass it
    r = w3.study_3d(asm, k_n=KN, k_s=4.0, directions=[(1, 0, 0)], n_k=2, models=[], k_max=z100 * (1 + 5e-10))
    assert r["warnings"] == []


def test_study_refusals_name_what_is_wrong():
    sc = from_spec("sc:1:1:1")
    with pytest.raises(ValueError, match=r"^study_3d is for sphere assemblies \(3-D\); 'A' is 2-D: use "
                                         r"wave_models\.study$"):
        w3.study_3d(from_spec("A"), k_n=KN, k_s=1.0)
    with pytest.raises(ValueError, match=r"^unknown dispersion method 'qr' for spheres; expected 'auto', 'dense' or "
                                         r"'sparse' \('subspace' is for disks\)$"):
        w3.study_3d(sc, k_n=KN, k_s=1.0, method="qr")
    with pytest.raises(ValueError, match=r"^study_3d needs at least one direction$"):
        w3.study_3d(sc, k_n=KN, k_s=1.0, directions=[])
    for bad in ((1, 0), (np.nan, 1.0, 0.0), (0, 0, 0)):       # integers are shown as the floats they are read as
        with pytest.raises(ValueError, match=r"^a 3-D direction is a finite nonzero vector of three components, "
                                             rf"got \[{', '.join(str(float(x)) for x in bad)}\]$"):
            w3.study_3d(sc, k_n=KN, k_s=1.0, directions=[bad])
    with pytest.raises(ValueError, match=r"^unknown model 'foo'; for a 3-D assembly expected some of cauchy, "
                                         r"inertia_gradient_longwave, inertia_gradient_optical, cosserat$"):
        w3.refuse_plane_models(("cauchy", "foo"), "x")
    with pytest.raises(ValueError, match=r"^model 'relaxed_micromorphic' is 2-D only \(its micro-distortion has the "
                                         r"plane's four components\); 'x' is a 3-D assembly \(spheres\), whose models "
                                         r"are cauchy, inertia_gradient_longwave, inertia_gradient_optical, cosserat$"):
        w3.refuse_plane_models(["relaxed_micromorphic"], "x")
    w3.refuse_plane_models(w3.MODELS_3D, "x")


# ---- followed_line: how many branches, which solver, modes kept or not --------------------------------------------

def test_followed_line_branch_count_solver_and_the_modes_limit(monkeypatch):
    from grainmech.runtime.mechanics import dispersion as dm
    from grainmech.runtime.mechanics.dispersion import bloch_system

    bs = bloch_system(from_spec("fcc:1:1:1"), k_n=KN, k_s=4.0)          # 24 DOFs
    # general wave vectors: no degenerate level, on which ARPACK with nb = n_dofs - 3 can find no shift to apply
    kv = np.array([[0.3, 0.7, -1.1], [1.9, 0.2, 0.45]])
    kmag = np.linalg.norm(kv, axis=1)
    disc, ac, ov = w3.followed_line(bs, kv, kmag, n_branches=2, method="dense")
    assert disc.omega.shape == (2, 24) and ov is not None                # at least FOLLOW_BRANCHES = 24
    disc, ac, ov = w3.followed_line(bs, kv, kmag, n_branches=30, method="sparse")
    assert disc.omega.shape == (2, 21) and "shift-invert" in disc.diagnostics["method"]    # n_dofs - 3
    monkeypatch.setattr(dm, "DENSE_LIMIT", 24)                           # auto: dense up to DENSE_LIMIT DOFs
    assert w3.followed_line(bs, kv, kmag, n_branches=2, method="auto")[0].omega.shape == (2, 24)
    monkeypatch.setattr(dm, "DENSE_LIMIT", 23)
    assert w3.followed_line(bs, kv, kmag, n_branches=2, method="auto")[0].omega.shape == (2, 21)
    # modes kept while m * n_dofs * nb <= 8 MODES_LIMIT: 2 * 24 * 24 = 1152 = 8 * 144
    monkeypatch.setattr(dm, "MODES_LIMIT", 144)
    disc, ac, ov = w3.followed_line(bs, kv, kmag, n_branches=6, method="dense")
    assert disc.modes is not None and ov is not None and ov.shape == (3,)
    monkeypatch.setattr(dm, "MODES_LIMIT", 143)
    disc, ac, ov = w3.followed_line(bs, kv, kmag, n_branches=6, method="dense")
    assert disc.modes is None and ov is None
    np.testing.assert_array_equal(ac, disc.omega[:, :3])


def test_study_without_modes_names_why_the_acoustic_branches_are_the_lowest(monkeypatch):
    from grainmech.runtime.mechanics import dispersion as dm

    monkeypatch.setattr(dm, "MODES_LIMIT", 1)
    r = w3.study_3d(from_spec("fcc:1:1:1"), k_n=KN, k_s=4.0, directions=[(1, 1, 1)], n_k=2, models=["cauchy"])
    (e,) = r["directions"]
    assert e["acoustic_followed"] is False and e["acoustic_min_overlap"] is None
    assert e["acoustic_note"] == ("the modes were not kept (too many DOFs times wave vectors), so the acoustic "
                                  "branches are the three lowest sorted ones")
    np.testing.assert_array_equal(e["acoustic_omega"], np.array(e["omega"])[:, :3])


def test_study_defaults_on_an_fcc_crystal():
    r = w3.study_3d(from_spec("fcc:1:1:1"), k_n=KN, k_s=4.0)          # 24 DOFs: 6 branches of them reported
    assert [e["direction"] for e in r["directions"]] == [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]]
    for e in r["directions"]:
        assert len(e["k"]) == 32 and np.shape(e["omega"]) == (32, 6) and len(e["labels"]) == 6
        assert e["method"].startswith("dense")
        assert list(e["models"]) == ["cauchy", "inertia_gradient_longwave"]
        for m in e["models"].values():
            assert [v["tol"] for v in m["validity"]] == [0.01, 0.05]
    assert r["constants"]["G"] == 0.0 and r["constants"]["G_t"] == 0.0 and r["rho"] == 2650.0


def test_study_refuses_an_object_without_name_or_dimension_as_a_2d_assembly():
    from types import SimpleNamespace

    with pytest.raises(ValueError, match=r"^study_3d is for sphere assemblies \(3-D\); 'assembly' is 2-D: use "
                                         r"wave_models\.study$"):
        w3.study_3d(SimpleNamespace(), k_n=KN, k_s=1.0)
    with pytest.raises(ValueError, match=r"^study_3d is for sphere assemblies \(3-D\); 'assembly' is 4-D"):
        w3.study_3d(SimpleNamespace(dim=4), k_n=KN, k_s=1.0)
    asm = from_spec("sc:1:1:1")
    with pytest.raises(ValueError, match=r"^model 'gradient' is 2-D only .*; 'assembly' is a 3-D assembly"):
        w3.study_3d(SimpleNamespace(dim=3, **{k: getattr(asm, k) for k in ("centres", "radii", "cell")}),
                    k_n=KN, k_s=1.0, models=["gradient"])


def test_study_passes_density_rolling_and_twisting_stiffness_to_every_part():
    # the record against the modules it calls, each called here directly with the same constants (each is checked
    # against its own references in test_dispersion_3d, test_identify_3d and test_bloch_eigen_by_hand): a
    # constant dropped on its way changes C^M, c, d or the branches by far more than round-off
    from grainmech.runtime.mechanics.dispersion import dispersion, direction_3d
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.mechanics.longwave import long_wave

    asm = from_spec("fcc:1:1:1")
    kw = dict(k_n=KN, k_s=4.0, G=0.3, G_t=0.05)
    r = w3.study_3d(asm, **kw, rho=1000.0, directions=[(1, 2, 3)], n_k=3, n_branches=24)
    assert r["rho_bar"] == pytest.approx(4 * M_SPHERE / RHO * 1000.0 / A_FCC**3 / 1e-15, rel=1e-14)
    C = identify(asm, bc="periodic", tensors=("C_M",), **kw).C_M
    np.testing.assert_allclose(r["C_M"], C, rtol=1e-13, atol=1e-13 * np.abs(C).max())   # the same solve
    u = np.array([[1.0, 2.0, 3.0]]) / np.sqrt(14.0)
    c, d = long_wave(asm, **kw).coefficients(u)
    np.testing.assert_allclose(r["long_wave"]["c"], c, rtol=1e-12)
    np.testing.assert_allclose(r["long_wave"]["d"], d, rtol=1e-10)
    (e,) = r["directions"]
    kv = direction_3d(u[0], e["zone_boundary"], 3)
    want = dispersion(asm, kv, **kw, rho=1000.0, n_branches=24, method="dense").omega
    np.testing.assert_allclose(e["omega"], want, rtol=1e-12, atol=1e-6 * want.max())   # zeros at k = 0: noise


def test_study_takes_both_eigensolvers_by_name():
    r = w3.study_3d(from_spec("fcc:1:1:1"), k_n=KN, k_s=4.0, directions=[(1, 2, 3)], n_k=2, models=[], method="dense")
    assert r["directions"][0]["method"] == "dense (numpy.linalg.eigh)"
    # two cells of fcc (48 DOFs): ARPACK takes 24 of them on every wave vector, k = 0 included
    r = w3.study_3d(from_spec("fcc:2:1:1"), k_n=KN, k_s=4.0, directions=[(1, 2, 3)], n_k=2, models=[],
                    method="sparse")
    assert r["directions"][0]["method"].startswith("shift-invert")


def test_study_asks_identify_for_the_periodic_c_m_with_every_constant(monkeypatch):
    # on the cubic crystals C^M does not depend on G, G_t or the boundary conditions (uniform strain turns no
    # sphere of a centrosymmetric site); on a packing it does (64 spheres: G moves C^M by 4e-3, G_t by 8e-5, the
    # paper's boundary conditions by 0.16, relative), which a study takes seconds to show: the call is checked
    from grainmech.runtime.mechanics import identify as ident

    calls = []
    real = ident.identify

    def spy(assembly, **kw):
        calls.append(kw)
        return real(assembly, **kw)

    monkeypatch.setattr(ident, "identify", spy)
    w3.study_3d(from_spec("fcc:1:1:1"), k_n=KN, k_s=4.0, G=0.3, G_t=0.05, directions=[(1, 0, 0)], n_k=2, models=[])
    assert calls == [dict(bc="periodic", tensors=("C_M",), k_n=KN, k_s=4.0, G=0.3, G_t=0.05)]


def test_large_spheres_keep_their_acoustic_branches_among_slow_rotations():
    # fcc with spheres of radius 10 mm: a uniform rotation has mass-weighted "weight" I / m = 0.4 R^2 = 40 mm^2
    # in its rotation rows, so counting rotation rows as translations would pick rotations; below the first
    # optical branch the acoustic ones are the three lowest
    from grainmech.runtime.assembly import Assembly

    f = from_spec("fcc:1:1:1")
    big = Assembly(centres=20 * f.centres, radii=20 * f.radii, cell=20 * f.cell, name="fcc R = 10 mm")
    r = w3.study_3d(big, k_n=KN, k_s=4.0, G=0.01, directions=[(1, 2, 3)], n_k=4, models=[],
                    k_max=0.2 * w3.zone_boundary_3d(big.cell, (1, 2, 3)))
    (e,) = r["directions"]
    w = np.array(e["omega"])
    assert np.all(w[:, 2] < 0.5 * w[:, 3])                 # the three lowest are far below the optical ones
    np.testing.assert_array_equal(np.sort(e["acoustic_omega"], axis=1)[1:], w[1:, :3])
