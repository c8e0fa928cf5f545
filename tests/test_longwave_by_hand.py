"""runtime/mechanics/longwave.py by hand: the spheres' record, refusals and Christoffel matrix, the factor's reuse.

The reference is the fcc crystal of spheres with central springs only (``K_s = 0``: translations only, one grain
per primitive cell, no internal relaxation): ``m omega^2 = sum_b k_n (1 - cos(k.l_b)) n_b n_b`` over the 12
neighbours, so with ``1 - cos x = x^2/2 - x^4/24`` and ``V_g = d^3 / sqrt(2)`` per grain the Christoffel matrix is
``sum_b k_n (u.l_b)^2 n_b n_b / (2 V_g)``, its eigenvalues are ``c`` and, for a non-degenerate branch of
eigenvector ``a``, ``d = -a.(sum_b k_n (u.l_b)^4 n_b n_b / 24).a / V_g`` (written out below, apart from the code).

The parts of ``d`` (``LongWave.coefficient_parts``, ``branch_parts``) are also checked on hand-made 2x2 and 3x3
matrices whose levels, eigenvectors and parts are worked out by hand in the tests: an exactly degenerate 2-D
``H_2`` without coupling, pairs split on either side of the relative degeneracy bound at levels of 1e-3 and 1e3
kN/mm, and an accidental degeneracy whose ``S``, ``I``, ``C`` on the level are not multiples of the identity.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from grainmech.runtime.assembly import from_spec, hexagonal
from grainmech.runtime.mechanics.dispersion import bloch_system
from grainmech.runtime.mechanics.longwave import DEGENERATE_RTOL, LongWave, branch_parts, long_wave, unit_directions

KN = 17.5
RHO = 2650.0
#: the 12 branch vectors of fcc at contact distance d = 1 mm: (+-1, +-1, 0) / sqrt 2 and permutations
FCC_L = np.array([s for s in itertools.product((-1.0, 0.0, 1.0), repeat=3) if np.count_nonzero(s) == 2]) / np.sqrt(2)
V_GRAIN = 1.0 / np.sqrt(2.0)          # mm^3: the cubic cell (sqrt 2 mm)^3 holds four grains


def _fcc_c_d(u):
    """(c [3] ascending, d [3]) of the fcc crystal along the unit vector u by the sums over its 12 neighbours."""
    n = FCC_L / np.linalg.norm(FCC_L, axis=1)[:, None]
    x = FCC_L @ u
    C = sum(KN * xi**2 / 2 * np.outer(e, e) for xi, e in zip(x, n)) / V_GRAIN
    D = -sum(KN * xi**4 / 24 * np.outer(e, e) for xi, e in zip(x, n)) / V_GRAIN
    c, a = np.linalg.eigh(C)
    return c, np.einsum("ib,ij,jb->b", a, D, a), C


@pytest.fixture(scope="module")
def fcc():
    """The cubic cell of fcc (4 spheres of d = 1 mm), central springs: its Bloch system and long waves."""
    bs = bloch_system(from_spec("fcc:1:1:1"), k_n=KN, k_s=0.0, rho=RHO)
    return bs, long_wave(None, k_n=KN, k_s=0.0, bloch=bs)


def test_the_spheres_record_is_the_fcc_closed_form(fcc):
    _, lw = fcc
    # a direction of three unequal components, given with length 2 sqrt(14): three distinct branches
    n = np.array([[2.0, 4.0, 6.0]])
    u = n[0] / np.linalg.norm(n[0])
    c, d, _ = _fcc_c_d(u)
    assert np.min(np.diff(c)) > 0.1 * c[-1]
    rec = lw.to_dict_directions(n)
    assert list(rec) == ["units", "directions", "c", "d", "rho_bar", "diagnostics"]
    assert rec["units"] == {"c": "GPa", "d": "kN (GPa mm^2)", "rho_bar": "kg/m^3"}
    # round-off of the sums over contacts and the 3 x 3 eigenproblem: 1e-12 relative
    np.testing.assert_allclose(rec["directions"], [u], rtol=1e-14)
    np.testing.assert_allclose(rec["c"], [c], rtol=1e-12)
    np.testing.assert_allclose(rec["d"], [d], rtol=1e-10)
    # the grains' density in kg/m^3: four of rho pi d^3 / 6 in (sqrt 2 d)^3
    assert rec["rho_bar"] == pytest.approx(RHO * np.pi / 6.0 * 4 / 2**1.5, rel=1e-12)
    assert rec["diagnostics"] == lw.diagnostics and rec["diagnostics"]["n_grains"] == 4
    # the Christoffel matrix along a cube axis given as a non-unit vector: sqrt 2 k_n diag(1/2, 1, 1/2)
    np.testing.assert_allclose(lw.christoffel([[0.0, 3.0, 0.0]])[0], _fcc_c_d(np.array([0.0, 1.0, 0.0]))[2],
                               atol=1e-12 * KN)
    np.testing.assert_allclose(lw.christoffel([[0.0, 3.0, 0.0]])[0], np.sqrt(2) * KN * np.diag([0.5, 1.0, 0.5]),
                               atol=1e-12 * KN)


def test_the_spheres_refusals_in_these_words(fcc):
    bs, lw = fcc
    no_direction = ("a zero (or non-finite) wave vector has no direction: the long-wave expansion needs a "
                    "direction n != 0")
    for bad in ([[0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [[np.nan, 1.0, 0.0]]):
        with pytest.raises(ValueError) as err:
            lw.coefficients(bad)
        assert str(err.value) == no_direction
    with pytest.raises(ValueError) as err:
        lw.to_dict([0.0, 90.0])
    assert str(err.value) == ("LongWave.to_dict takes angles, which are 2-D directions; for spheres use "
                              "to_dict_directions with vectors [m, 3]")
    # rotations kept (G > 0) but no K_s: a uniform rotation is a null mode of K(0)
    with pytest.raises(ValueError) as err:
        long_wave(from_spec("fcc:1:1:1"), k_n=KN, k_s=0.0, G=0.3)
    assert str(err.value) == ("long-wave expansion: K(0) has a uniform-rotation null mode (rotations carry stiffness "
                              "but no contact has K_s > 0); only the three translational acoustic branches are "
                              "expanded")


def test_a_second_expansion_of_one_bloch_system_reuses_its_factor():
    bs = bloch_system(from_spec("fcc:1:1:1"), k_n=KN, k_s=0.0, rho=RHO)
    first = long_wave(None, k_n=KN, k_s=0.0, bloch=bs)
    second = long_wave(None, k_n=KN, k_s=0.0, bloch=bs)
    assert first.diagnostics["factor_reused"] is False and second.diagnostics["factor_reused"] is True


def test_angles_default_to_disks_and_the_record_holds_them_as_floats():
    # unit_directions' default dimension is 2: an angle is a direction of the plane
    np.testing.assert_allclose(unit_directions(0.5), [[np.cos(0.5), np.sin(0.5)]], rtol=1e-15)
    np.testing.assert_allclose(unit_directions([3.0, 4.0]), [[0.6, 0.8]], rtol=1e-15)
    lw = long_wave(hexagonal(2, 2), k_n=KN, k_s=0.0, rho=RHO)
    rec = lw.to_dict([0, 90])
    assert rec["angles_deg"] == [0.0, 90.0] and all(type(a) is float for a in rec["angles_deg"])


def test_the_twisting_stiffness_reaches_the_bloch_system_it_builds():
    # long_wave builds its Bloch system from the constants given: a negative G_t is refused there, by name
    with pytest.raises(ValueError) as err:
        long_wave(from_spec("fcc:1:1:1"), k_n=KN, k_s=8.75, G=0.3, G_t=-1.0)
    assert str(err.value) == "G_t: the contact stiffness must satisfy G_t >= 0; contact 0 has G_t=-1.0"


def test_an_exactly_degenerate_two_branch_level_without_coupling_has_no_coupling_part():
    # H_2(n) = 3 (n.n) I, H_4(n) = 5 (n.n)^2 I, J(n) = 0.5 (n.n) I, H_3 = 0: both branches are one exactly
    # degenerate level (gap 0) with zero coupling, so by hand c = 3/V, stiffness 5/V, inertia -(3/m) 0.5/V and
    # coupling 0 (not 0/0) for every direction, m = 2 kN s^2/mm, V = 4 mm^2
    eye, zero = np.eye(2, dtype=complex), np.zeros((2, 2), dtype=complex)
    lw = LongWave(H2={(2, 0): 3 * eye, (1, 1): zero, (0, 2): 3 * eye}, H3={(3, 0): zero, (0, 3): zero},
                  H4={(4, 0): 5 * eye, (2, 2): 10 * eye, (0, 4): 5 * eye}, J={(2, 0): 0.5 * eye, (0, 2): 0.5 * eye},
                  mass=2.0, volume=4.0)
    c, parts = lw.coefficient_parts(np.array([[1.0, 0.0], [0.0, 1.0], [3.0, 4.0], [1.0, 1.0]]))
    # bound: n is normalised to within 2 ulp of 1, so n.n and (n.n)^2 are 1 to 1e-15
    np.testing.assert_allclose(c, np.full((4, 2), 0.75), rtol=1e-14)
    np.testing.assert_allclose(parts["stiffness"], np.full((4, 2), 1.25), rtol=1e-14)
    np.testing.assert_allclose(parts["inertia"], np.full((4, 2), -0.1875), rtol=1e-14)
    assert np.array_equal(parts["coupling"], np.zeros((4, 2)))


def test_an_exactly_degenerate_two_branch_level_coupled_at_k3_is_refused():
    # the level of the test above with H_3(n) = n1^3 [[0, i], [-i, 0]]: along x1 the degenerate pair is coupled
    # (|H3_01|^2 = 1), so omega^2 splits linearly in k and d would be +-inf; along x2 H_3 vanishes
    from grainmech.errors import NonFiniteResultError

    eye, zero = np.eye(2, dtype=complex), np.zeros((2, 2), dtype=complex)
    lw = LongWave(H2={(2, 0): 3 * eye, (1, 1): zero, (0, 2): 3 * eye},
                  H3={(3, 0): np.array([[0, 1j], [-1j, 0]]), (0, 3): zero},
                  H4={(4, 0): 5 * eye, (2, 2): 10 * eye, (0, 4): 5 * eye}, J={(2, 0): 0.5 * eye, (0, 2): 0.5 * eye},
                  mass=2.0, volume=4.0)
    c, parts = lw.coefficient_parts(np.array([[0.0, 1.0]]))
    assert np.array_equal(parts["coupling"], np.zeros((1, 2)))
    with pytest.raises(NonFiniteResultError) as e:
        lw.coefficient_parts(np.array([[0.0, 1.0], [1.0, 0.0]]))
    assert str(e.value) == ("long-wave d along n = [1.0, 0.0]: the two acoustic branches are degenerate (c = 0.75 GPa) "
                            "and coupled at order k^3, so their omega^2 has no k^4 term (the branches split linearly "
                            "in k) and d does not exist there")


def _pair_split(s, split, g=1.0):
    """Inputs of ``branch_parts``: levels ``s (1, 1 + split, 3)`` on the axes (``a = I``), ``H_3 = i g`` between the
    first two branches only (Hermitian), ``H_4 = diag(2, 5, 7)``, ``J = 0``, ``m = V = 1``."""
    h = s * np.array([[1.0, 1.0 + split, 3.0]])
    H3 = np.zeros((1, 3, 3), dtype=complex)
    H3[0, 0, 1], H3[0, 1, 0] = 1j * g, -1j * g
    return h, np.eye(3)[None], H3, np.diag([2.0, 5.0, 7.0])[None].astype(complex), np.zeros((1, 3, 3)), 1.0, 1.0


@pytest.mark.parametrize("s", [1e-3, 1e3])
def test_a_pair_split_by_more_than_the_relative_bound_is_two_levels_at_every_scale(s):
    # split 1e-7 relative to the largest level 3 s (above DEGENERATE_RTOL = 1e-9): two levels, so by the
    # non-degenerate formula the coupling part of branch 0 is |H3_01|^2 / (h_0 - h_1) and of branch 1 the opposite
    assert DEGENERATE_RTOL == 1e-9
    h, a, H3, H4, J, m, V = _pair_split(s, 1e-7)
    parts = branch_parts(h, a, H3, H4, J, m, V)
    gap = h[0, 0] - h[0, 1]
    # bound: one division of the same doubles by hand and in the code (to round-off of the 1x1 level's eigh)
    np.testing.assert_allclose(parts["coupling"], [[1.0 / gap, -1.0 / gap, 0.0]], rtol=1e-12)
    np.testing.assert_allclose(parts["stiffness"], [[2.0, 5.0, 7.0]], rtol=1e-15)
    assert np.array_equal(parts["inertia"], np.zeros((1, 3)))


@pytest.mark.parametrize("s", [1e-3, 1e3])
def test_a_pair_split_by_less_than_the_relative_bound_is_one_level_at_every_scale(s):
    # split 1e-11 relative: one level, whose W = diag(2, 5) (H_3 inside a level is not carried, and nothing couples
    # it to the third branch), so no coupling part and the stiffness 2, 5 on the axes
    parts = branch_parts(*_pair_split(s, 1e-11))
    assert np.array_equal(parts["coupling"], np.zeros((1, 3)))
    # bound: eigh of a diagonal 2x2 returns its axes to round-off
    np.testing.assert_allclose(parts["stiffness"], [[2.0, 5.0, 7.0]], rtol=1e-15)


def _accidental_level():
    """Inputs of ``branch_parts`` whose first two branches are one accidental level ``h = 1`` (the third ``h = 3``),
    ``m = 2``, ``V = 4``: on the level ``S = [[4, 1], [1, 1.5]]``, ``I = -(1/2) J = [[-2, -1], [-1, -1]]``,
    ``C = v v^H / (1 - 3)`` with ``v = (2i, i)``: ``[[-2, -1], [-1, -0.5]]``, none a multiple of the identity."""
    h = np.array([1.0, 1.0, 3.0])
    H4 = np.array([[4.0, 1.0, 0.7], [1.0, 1.5, 0.0], [0.7, 0.0, 6.0]])
    J = np.array([[4.0, 2.0, 0.3], [2.0, 2.0, 0.0], [0.3, 0.0, 1.0]])
    H3 = 1j * np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 1.0], [-2.0, -1.0, 0.0]])
    return h, H3, H4, J


def test_an_accidental_degeneracy_is_read_on_the_eigenvectors_of_its_level_matrix():
    # W = S + I + C = [[0, -1], [-1, 0]]: eigenvalues -1 on b = (1, 1)/sqrt 2 and +1 on (1, -1)/sqrt 2, so each part
    # is (X_00 + X_11)/2 +- X_01 there: S 3.75, 1.75; I -2.5, -0.5; C -2.25, -0.25.  The third branch alone:
    # S = 6, I = -(3/2) 1 = -1.5, C = (|2i|^2 + |i|^2) / (3 - 1) = 2.5.  All over V = 4.
    h, H3, H4, J = _accidental_level()
    # the same problem in a rotated frame: eigenvectors a = Q, matrices Q X Q^T (Q orthogonal, by Rodrigues)
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    Q = np.eye(3) + np.sin(0.7) * K + (1.0 - np.cos(0.7)) * K @ K
    rot = lambda X: Q @ X @ Q.T  # noqa: E731
    parts = branch_parts(np.stack([h, h]), np.stack([np.eye(3), Q]), np.stack([H3, rot(H3)]),
                         np.stack([H4, rot(H4)]), np.stack([J, rot(J)]), 2.0, 4.0)
    expected = {"stiffness": [3.75, 1.75, 6.0], "inertia": [-2.5, -0.5, -1.5], "coupling": [-2.25, -0.25, 2.5]}
    for name, values in expected.items():
        # bound: entries of order 1 through 3x3 rotations and a 2x2 eigh, round-off 1e-15 each
        np.testing.assert_allclose(parts[name], np.array([values, values]) / 4.0, rtol=1e-12, atol=1e-14,
                                   err_msg=name)
