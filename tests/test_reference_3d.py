"""The 3-D periodic and affine tensors of disordered sphere assemblies against an independent reference.

Reference: tests/reference_experiments_3d.py (imports nothing from grainmech): brute-force contacts
over the 27 periodic images, the conventions' kinematics written without a tangent frame
(``delta = du - (R_a w_a + R_b w_b) x n``, ``theta = w_b - w_a``, tangent projector ``I - n n``),
eqs. (3)-(5) index by index with the permutation symbol, the half-space rule of the periodic A, and
the relaxation as dense least squares (SVD) instead of the code's sparse Schur complement.

Assemblies without a symmetry that could hide a sign: a 2x2x2 FCC crystal with two vacancies,
every centre moved by ~0.01 d and every radius grown by 0-3 % (polydisperse, overlapping), and two
jammed 64-sphere packings of Section 4.2's sizes (``packing.spheres``; seed 1 at overlap 1e-4 has two
rattlers, so the rattler rule is compared too).  ``G = 0.3 != G_t = 0.1``, so a swap of the bending
and twisting stiffness is visible.

Tolerance: both sides solve the same symmetric positive semi-definite problem with backward-stable
methods, so their difference is bounded by ``c cond(K_ff) eps |M|`` with a modest ``c`` (the size of
the sums); ``cond(K_ff)`` measured on the non-null space of these cells: 4e1 (FCC), 4.6e3 (jammed),
so ``cond eps`` <= 1e-12 and ``1e-10 max|M|`` leaves ``c`` up to 100.  Measured differences: below
1e-15 relative on every case.

What the comparison sees (measured by applying each one-line change to the code and comparing with
the reference; relative to max|M|, against the tolerance 1e-10):

* the sign of one sphere's rotation in ``delta.t1`` (``kinematic_matrix_3d``): C^M 1.1e-2, C^m 1.3e-1,
  A 1.4e-1 (FCC); 4.4e-3, 1.8e-1, 3.0e-3 (jammed, overlap 1e-2);
* the sign of both rotations in ``delta.t2``: C^M 2.5e-2, C^m 4.0e-1 (FCC);
* a left-handed frame ``t2 = t1 x n`` or ``theta`` negated in eq. (5): A 1.0e-2 (FCC), 1.1e-3
  (jammed); C^M and C^m do not change (with no imposed rotation, ``w -> -w`` maps one model on the
  other: the flip is visible only through eq. 5's imposed ``theta``, tested below);
* ``G`` and ``G_t`` swapped in ``D_c``: C^M 9.7e-4, A 6.9e-2 (FCC); A 3.8e-1 (jammed);
* the half-space rule deciding on ``l2`` before ``l3``: A 3.2e-1 (FCC), 3.9e-3 (jammed);
* one sign of the permutation symbol in eq. (5): A 3.5e-1 (FCC), 2.0 (jammed).
"""

import functools

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.assembly.lattices import fcc
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.packing import spheres

import reference_experiments_3d as reference

TOL = 1e-10          # relative to max|M|: the error bound of the module docstring


def jittered_fcc(seed=5):
    """A 2x2x2 FCC cell (32 sites) without sites 3 and 17, centres moved by 0.01 d (normal), radii grown
    by 0-3 % (uniform): 139 contacts, no rattler, no symmetry left."""
    f = fcc(2, 2, 2)
    rng = np.random.default_rng(seed)
    keep = np.ones(f.n_grains, dtype=bool)
    keep[[3, 17]] = False
    x = f.centres[keep] + 0.01 * rng.standard_normal((int(keep.sum()), 3))
    x = (np.linalg.solve(f.cell, x.T).T % 1.0) @ f.cell.T       # back into the cell
    return Assembly(centres=x, radii=f.radii[keep] * (1.0 + 0.03 * rng.random(int(keep.sum()))), cell=f.cell)


ASSEMBLIES = {
    "jittered FCC with vacancies": jittered_fcc,
    "jammed 64, overlap 1e-2": lambda: spheres(64, 1, overlap=1e-2),
    "jammed 64, overlap 1e-4 (2 rattlers)": lambda: spheres(64, 1, overlap=1e-4),
}
STIFFNESS = {   # k_n, k_s, G, G_t
    "K_s, G, G_t": (17.5, 8.75, 0.3, 0.1),
    # K_s = 0: the uniform rotation is free and the code pins it; rotations still carry G, G_t
    "K_s = 0": (17.5, 0.0, 0.3, 0.1),
}


@functools.lru_cache(maxsize=None)
def assembly(name):
    return ASSEMBLIES[name]()


@functools.lru_cache(maxsize=None)
def code(name, stiff, bc):
    kn, ks, G, Gt = STIFFNESS[stiff]
    return identify(assembly(name), k_n=kn, k_s=ks, G=G, G_t=Gt, bc=bc)


@functools.lru_cache(maxsize=None)
def ref(name, stiff, tensor, bc, **flip):
    kn, ks, G, Gt = STIFFNESS[stiff]
    return reference.relaxed_M(assembly(name), tensor, bc, kn, ks, G, Gt, **flip)


@pytest.mark.parametrize("bc", ["periodic", "affine"])
@pytest.mark.parametrize("stiff", list(STIFFNESS))
@pytest.mark.parametrize("name", list(ASSEMBLIES))
def test_3d_tensors_match_the_independent_reference(name, stiff, bc):
    got = code(name, stiff, bc)
    for tensor, shape in (("C_M", (6, 6)), ("C_m", (9, 9)), ("A", (27, 27))):
        want = ref(name, stiff, tensor, bc)
        M = getattr(got, tensor)
        assert M.shape == shape
        np.testing.assert_allclose(M, want, rtol=0, atol=TOL * np.max(np.abs(want)), err_msg=tensor)
        if bc == "periodic":
            # the relaxation matters here (10 % to 75 % of max|M| measured), so the comparison exercises it
            aff = ref(name, stiff, tensor, "affine")
            assert np.max(np.abs(aff - M)) > 1e-2 * np.max(np.abs(M)), tensor


def test_3d_rattlers_are_the_reference_ones():
    # brute force: spheres with fewer than 3 contacts, removed until none is left
    asm = assembly("jammed 64, overlap 1e-4 (2 rattlers)")
    _, alive = reference.load_bearing(reference.brute_force_contacts(asm.centres, asm.radii, asm.cell),
                                      asm.n_grains)
    got = code("jammed 64, overlap 1e-4 (2 rattlers)", "K_s, G, G_t", "periodic").diagnostics["rattlers"]
    assert got == [int(g) for g in np.flatnonzero(~alive)]
    assert len(got) == 2


@pytest.mark.parametrize("name", ["jittered FCC with vacancies", "jammed 64, overlap 1e-2"])
@pytest.mark.parametrize("flip", ["eq5_sign", "rotation_sign"])
def test_sign_flips_of_the_3d_kinematics_are_visible_in_the_periodic_A(name, flip):
    # The sign of eq. (5)'s theta and the sign of the rotation term of delta change the periodic A on these
    # cells by 1.0e-2 (FCC) and 1.1e-3 (jammed) relative: 1e7 times the tolerance of the comparison above.
    A = code(name, "K_s, G, G_t", "periodic").A
    flipped = ref(name, "K_s, G, G_t", "A", "periodic", **{flip: -1.0})
    assert np.max(np.abs(flipped - A)) > 1e-4 * np.max(np.abs(A))


def test_reference_cross_product_and_half_space_rule_by_hand():
    # the reference's own building blocks: e1 x e2 = e3, e2 x e1 = -e3; the half-space rule on the axes
    e = np.eye(3)
    np.testing.assert_array_equal(reference.cross(e[0], e[1]), e[2])
    np.testing.assert_array_equal(reference.cross(e[1], e[0]), -e[2])
    assert reference.points_up(np.array([5.0, -3.0, 1e-3]))           # l3 > 0 decides
    assert not reference.points_up(np.array([5.0, -3.0, 1e-12]))      # l3 = 0 within 1e-9 |l|: l2 < 0
    assert reference.points_up(np.array([-5.0, 1e-8, 0.0]))           # l2 = 1e-8 > 1e-9 |l| = 5e-9
    assert not reference.points_up(np.array([-1.0, 0.0, 0.0]))
