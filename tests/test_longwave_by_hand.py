"""runtime/mechanics/longwave.py by hand: the spheres' record, refusals and Christoffel matrix, the factor's reuse.

The reference is the fcc crystal of spheres with central springs only (``K_s = 0``: translations only, one grain
per primitive cell, no internal relaxation): ``m omega^2 = sum_b k_n (1 - cos(k.l_b)) n_b n_b`` over the 12
neighbours, so with ``1 - cos x = x^2/2 - x^4/24`` and ``V_g = d^3 / sqrt(2)`` per grain the Christoffel matrix is
``sum_b k_n (u.l_b)^2 n_b n_b / (2 V_g)``, its eigenvalues are ``c`` and, for a non-degenerate branch of
eigenvector ``a``, ``d = -a.(sum_b k_n (u.l_b)^4 n_b n_b / 24).a / V_g`` (written out below, apart from the code).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from grainmech.runtime.assembly import from_spec, hexagonal
from grainmech.runtime.mechanics.dispersion import bloch_system
from grainmech.runtime.mechanics.longwave import long_wave, unit_directions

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
