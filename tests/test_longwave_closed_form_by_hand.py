"""runtime/mechanics/longwave_closed_form.py where tests/test_longwave_closed_form.py does not look: a lattice whose
branch length is not 1 mm (the rotating form's ``l = sqrt(l4N_p / l2N_p)``, ``N_p = l2N_p^2 / l4N_p``), a rattler
the fabric must leave out, the record's keys and the refusals' words.

References: the tool's exact perturbation of the Bloch matrix (runtime/mechanics/longwave.py, no directional average)
on the hexagonal lattice of 2 mm disks, which has no internal relaxation, so the closed form is its exact ``c`` and
``d``; the fabric of the same lattice without the rattler.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly, hexagonal
from grainmech.runtime.mechanics.longwave import long_wave
from grainmech.runtime.mechanics.longwave_closed_form import closed_form_wave, measured_fabric

KN, KS = 17.5, 8.75
ANGLES = np.array([0.0, 0.3, 1.1])
#: the tool solves with the factorisation of the periodic system (condition number a few 1e2 here): relative
#: round-off below 1e-13, 1e-10 is the bound (as in tests/test_longwave_closed_form.py)
RTOL_TOOL = 1e-10


@pytest.mark.parametrize("k_s, kns, G", [(0.0, 0.0, 0.0), (KS, 2.0, 1.5)])
def test_a_lattice_of_2_mm_disks_is_exact_in_both_forms(k_s, kns, G):
    asm = hexagonal(2, 2, diameter=2.0)
    lw = long_wave(asm, k_n=KN, k_s=k_s, k_ns=kns, G=G)
    c, d = lw.coefficients(ANGLES)
    cf = closed_form_wave(measured_fabric(asm), ANGLES, k_n=KN, k_s=k_s, k_ns=kns, G=G)
    assert cf.rotations is (k_s > 0)
    np.testing.assert_allclose(cf.c, c, rtol=RTOL_TOOL)
    np.testing.assert_allclose(cf.d, d, rtol=RTOL_TOOL, atol=RTOL_TOOL * np.abs(d).max())
    # the branches ascend and their polarisations are orthonormal columns (eigh of a symmetric 2 x 2), to round-off
    assert np.all(np.diff(cf.c, axis=1) >= 0)
    np.testing.assert_allclose(np.einsum("mki,mkj->mij", cf.polarisation, cf.polarisation),
                               np.broadcast_to(np.eye(2), (3, 2, 2)), atol=1e-14)
    np.testing.assert_allclose(cf.n, np.stack([np.cos(ANGLES), np.sin(ANGLES)], axis=1), atol=1e-16)


def test_the_fabric_leaves_out_a_rattler():
    lattice = hexagonal(2, 2)
    # a grain of radius 0.05 in the hole between grains 0, 1 and 2, touching grain 0 only (0.5499 from it, 0.59
    # from the other two): one contact, a rattler
    hole = lattice.centres[[0, 1, 2]].mean(axis=0)
    u = (hole - lattice.centres[0]) / np.linalg.norm(hole - lattice.centres[0])
    small = lattice.centres[0] + 0.5499 * u
    asm = Assembly(centres=np.vstack([lattice.centres, small]), radii=np.append(lattice.radii, 0.05),
                   cell=lattice.cell, name="lattice and a rattler")
    got, want = measured_fabric(asm), measured_fabric(lattice)
    for key in ("l2N_p", "l4N_p"):
        np.testing.assert_allclose(getattr(got, key), getattr(want, key), rtol=1e-14)
    for key in ("harmonics_l2", "harmonics_l4"):
        a, b = getattr(got, key), getattr(want, key)
        assert sorted(a) == sorted(b)
        for h in a:
            np.testing.assert_allclose(a[h], b[h], rtol=0, atol=1e-14)


def test_the_record_and_the_refusals():
    fab = measured_fabric(hexagonal(2, 2))
    cf = closed_form_wave(fab, [0.0, 0.5], k_n=KN, k_s=KS)
    out = cf.to_dict()
    assert list(out) == ["n", "c_GPa", "d_kN", "d_eq31a_kN", "rotations"]
    assert out["n"] == cf.n.tolist() and out["c_GPa"] == cf.c.tolist() and out["d_kN"] == cf.d.tolist()
    assert out["d_eq31a_kN"] == cf.d_eq31a.tolist() and out["rotations"] is True
    # "auto" with k_s = 0 and False are the translational form; True with k_s > 0 the rotating one
    assert closed_form_wave(fab, [0.0], k_n=KN, k_s=0.0).rotations is False
    assert closed_form_wave(fab, [0.0], k_n=KN, k_s=KS, rotations=False).rotations is False
    assert closed_form_wave(fab, [0.0], k_n=KN, k_s=KS, rotations=True).rotations is True
    with pytest.raises(ValueError, match="^" + re.escape("the rotating form eliminates the grain rotations through k_s: "
                                                         "it needs k_s > 0") + "$"):
        closed_form_wave(fab, [0.0], k_n=KN, k_s=0.0, rotations=True)
    for bad in ("yes", None, 1.5):
        with pytest.raises(ValueError, match="^" + re.escape(f"rotations must be 'auto', True or False, got {bad!r}") + "$"):
            closed_form_wave(fab, [0.0], k_n=KN, k_s=KS, rotations=bad)


def _square():
    """The square lattice of 1 mm disks, 2 x 2 sites (a Bravais lattice with one grain per primitive cell, bonds along
    x and y): its fabric has fourth harmonics, which the hexagonal lattice's does not."""
    x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    return Assembly(centres=x, radii=np.full(4, 0.5), cell=2.0 * np.eye(2), name="square 2x2")


def test_the_square_lattices_translational_form_by_hand():
    # per unit area (V = 4 mm^2, four bonds along x and four along y, l = 1 mm) the affine sums are
    #   Gamma  = n_x^2 (k_n e_x e_x + k_s e_y e_y) + n_y^2 (k_n e_y e_y + k_s e_x e_x),
    #   Lambda = -(1/12) [n_x^4 (k_n e_x e_x + k_s e_y e_y) + n_y^4 (k_n e_y e_y + k_s e_x e_x)],
    # both diagonal: the branches are polarised along x and y
    cf = closed_form_wave(measured_fabric(_square()), ANGLES, k_n=KN, k_s=KS, rotations=False)
    cx, sx = np.cos(ANGLES), np.sin(ANGLES)
    gam = np.stack([KN * cx**2 + KS * sx**2, KS * cx**2 + KN * sx**2], axis=1)        # along x, along y
    lam = -np.stack([KN * cx**4 + KS * sx**4, KS * cx**4 + KN * sx**4], axis=1) / 12.0
    order = np.argsort(gam, axis=1)
    # generated closed forms of O(1) numbers: 1e-12 relative (tests/test_longwave_closed_form.py's RTOL_CF)
    np.testing.assert_allclose(cf.c, np.take_along_axis(gam, order, 1), rtol=1e-12)
    np.testing.assert_allclose(cf.d, np.take_along_axis(lam, order, 1), rtol=1e-12)
    assert np.abs(lam[:, 0] - lam[:, 1]).min() > 0.1           # anisotropic: the x and y branches differ


def _rhombic():
    """The rhombic lattice of 1 mm disks at 70 degrees, 2 x 2 sites (four contacts per disk, along a_1 and a_2;
    ``|a_2 - a_1| = 2 sin 35 = 1.15`` mm is no contact): second harmonics too, which the square lattice's lacks."""
    t = np.deg2rad(70.0)
    a1, a2 = np.array([1.0, 0.0]), np.array([np.cos(t), np.sin(t)])
    x = np.array([0.0 * a1, a1, a2, a1 + a2])
    return Assembly(centres=x, radii=np.full(4, 0.5), cell=np.stack([2 * a1, 2 * a2], axis=1), name="rhombic 2x2")


@pytest.mark.parametrize("lattice", [_square, _rhombic])
def test_anisotropic_lattices_rotating_form_is_exact(lattice):
    # Bravais lattices of equal touching disks, one grain per primitive cell: the rotating form is their exact c and d
    asm = lattice()
    c, d = long_wave(asm, k_n=KN, k_s=KS, k_ns=1.0, G=0.5).coefficients(ANGLES)
    cf = closed_form_wave(measured_fabric(asm), ANGLES, k_n=KN, k_s=KS, k_ns=1.0, G=0.5)
    assert cf.rotations
    np.testing.assert_allclose(cf.c, c, rtol=RTOL_TOOL)
    np.testing.assert_allclose(cf.d, d, rtol=RTOL_TOOL, atol=RTOL_TOOL * np.abs(d).max())


def test_a_shear_stiffness_below_one_rotates_the_grains():
    # k_s = 0.5 kN/mm > 0: "auto" and True both take the rotating form (the threshold is k_s > 0, not 1)
    asm = hexagonal(2, 2)
    fab = measured_fabric(asm)
    c, d = long_wave(asm, k_n=KN, k_s=0.5).coefficients(ANGLES)
    for rotations in ("auto", True):
        cf = closed_form_wave(fab, ANGLES, k_n=KN, k_s=0.5, rotations=rotations)
        assert cf.rotations is True
        np.testing.assert_allclose(cf.c, c, rtol=RTOL_TOOL)
        np.testing.assert_allclose(cf.d, d, rtol=RTOL_TOOL, atol=RTOL_TOOL * np.abs(d).max())
