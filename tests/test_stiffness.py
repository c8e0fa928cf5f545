"""Contact kinematics B, contact stiffness D and S = B^T D B (Section 3.1, eqs. 19, 23).

Expected values come from the conventions' contact kinematics written out by
hand below (dense loops), never from grainmech.runtime.mechanics.stiffness itself.
"""

import re

import numpy as np
import pytest
from helpers import assert_kinematic_matrix_matches

from grainmech.runtime.assembly import Assembly, hexagonal
from grainmech.runtime.mechanics.contacts import Contacts, find_contacts
from grainmech.runtime.mechanics.stiffness import contact_stiffness, energy, kinematic_matrix, stiffness_block_matrix, stiffness_matrix


def _disordered(seed=0):
    """Hexagonal 4x4 with radii shrunk at random: a disordered, still periodic contact network."""
    h = hexagonal(4, 4)
    rng = np.random.default_rng(seed)
    r = h.radii * (1.0 + 0.02 * rng.random(h.n_grains))   # overlaps of up to 2 %
    return Assembly(centres=h.centres, radii=r, cell=h.cell)


def _dense_q(c: Contacts, radii, u):
    """q_c = (delta.n, delta.s, theta) with delta = (u_b - u_a) - (R_a w_a + R_b w_b) s (conventions)."""
    u = u.reshape(-1, 3)
    q = np.zeros(3 * c.n_contacts)
    for k in range(c.n_contacts):
        a, b = c.a[k], c.b[k]
        L = np.hypot(*c.l[k])
        n = c.l[k] / L
        s = np.array([-n[1], n[0]])
        delta = (u[b, :2] - u[a, :2]) - (radii[a] * u[a, 2] + radii[b] * u[b, 2]) * s
        q[3 * k:3 * k + 3] = (delta @ n, delta @ s, u[b, 2] - u[a, 2])
    return q


def test_kinematic_matrix_matches_hand_written_contact_kinematics():
    assert_kinematic_matrix_matches(_disordered(), _dense_q, dofs=3)


def test_two_disk_contact_rows_by_hand():
    # disks a at (0,0) R=1 and b at (0,3) R=2: l = (0,3), n = (0,1), s = (-1,0)
    c = Contacts(a=np.array([0]), b=np.array([1]), shift=np.zeros((1, 2)), l=np.array([[0.0, 3.0]]))
    B = kinematic_matrix(c, np.array([1.0, 2.0]), 2).toarray()
    expected = np.array([
        # u1a  u2a  wa    u1b  u2b  wb
        [0.0, -1.0, 0.0, 0.0, 1.0, 0.0],     # delta.n = u2b - u2a
        [1.0, 0.0, -1.0, -1.0, 0.0, -2.0],   # delta.s = -(u1b - u1a) - (1 wa + 2 wb)
        [0.0, 0.0, -1.0, 0.0, 0.0, 1.0],     # theta = wb - wa
    ])
    np.testing.assert_array_equal(B, expected)


def test_rigid_translation_stores_no_energy():
    asm = _disordered()
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    k = contact_stiffness(c.n_contacts, 17.5, 8.75, 1.0, 0.3)
    B, D = kinematic_matrix(c, asm.radii, asm.n_grains), stiffness_block_matrix(k)
    u = np.tile([0.37, -1.2, 0.0], asm.n_grains)
    assert np.max(np.abs(B @ u)) < 1e-14
    assert abs(energy(B @ u, D)) < 1e-25


@pytest.mark.parametrize("x0", [(0.0, 0.0), (3.3, -7.1)])
def test_rigid_rotation_of_touching_disks_stores_no_energy(x0):
    # a finite cluster (no periodic images): a hexagonal patch in a big cell
    h = hexagonal(4, 4)
    cell = 10.0 * h.cell
    asm = Assembly(centres=h.centres + 1.0, radii=h.radii, cell=cell)
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    assert np.all(c.shift == 0.0) and c.n_contacts > 20
    omega = 0.013
    x = asm.centres - np.asarray(x0)
    u = np.column_stack([-omega * x[:, 1], omega * x[:, 0], np.full(asm.n_grains, omega)]).ravel()
    k = contact_stiffness(c.n_contacts, 17.5, 8.75, 2.0, 0.5)
    q = kinematic_matrix(c, asm.radii, asm.n_grains) @ u
    assert np.max(np.abs(q)) < 1e-14
    assert abs(energy(q, stiffness_block_matrix(k))) < 1e-28


def test_rigid_rotation_of_overlapping_disks_strains_the_shear_spring():
    # delta.s = omega (|l| - R_a - R_b) by hand when the disks overlap
    R = 0.6
    c = Contacts(a=np.array([0]), b=np.array([1]), shift=np.zeros((1, 2)), l=np.array([[1.0, 0.0]]))
    x = np.array([[0.0, 0.0], [1.0, 0.0]])
    omega = 0.1
    u = np.column_stack([-omega * x[:, 1], omega * x[:, 0], [omega, omega]]).ravel()
    q = kinematic_matrix(c, np.array([R, R]), 2) @ u
    np.testing.assert_allclose(q, [0.0, omega * (1.0 - 2 * R), 0.0], atol=1e-15)


def test_stiffness_matrix_is_BtDB_and_symmetric_psd():
    asm = _disordered(3)
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    rng = np.random.default_rng(2)
    kn = 10 + rng.random(c.n_contacts)
    ks = 5 * rng.random(c.n_contacts)
    kns = 0.5 * np.sqrt(kn * ks) * rng.uniform(-1, 1, c.n_contacts)
    k = contact_stiffness(c.n_contacts, kn, ks, kns, rng.random(c.n_contacts))
    B, D = kinematic_matrix(c, asm.radii, asm.n_grains), stiffness_block_matrix(k)
    S = stiffness_matrix(B, D).toarray()
    # D block of contact 0 by hand (eq. 19 in the local frame)
    np.testing.assert_array_equal(D[:3, :3].toarray(), [[kn[0], kns[0], 0], [kns[0], ks[0], 0], [0, 0, k.G[0]]])
    np.testing.assert_allclose(S, S.T, atol=1e-12)
    assert np.linalg.eigvalsh(S).min() > -1e-10
    u = rng.standard_normal(S.shape[0])
    q = _dense_q(c, asm.radii, u)
    Dd = D.toarray()
    np.testing.assert_allclose(0.5 * u @ S @ u, 0.5 * q @ Dd @ q, rtol=1e-12)


@pytest.mark.parametrize("kw, word", [
    (dict(k_n=0.0, k_s=1.0), "K_n > 0"),
    (dict(k_n=1.0, k_s=-1.0), "K_s >= 0"),
    (dict(k_n=1.0, k_s=1.0, k_ns=2.0), "K_ns^2"),
    (dict(k_n=1.0, k_s=1.0, G=-1.0), "G >= 0"),
    (dict(k_n=np.nan, k_s=1.0), "finite"),
    (dict(k_n=np.ones(3), k_s=1.0), "shape"),
])
def test_contact_stiffness_rejects_bad_constants(kw, word):
    with pytest.raises(ValueError, match=word.replace("^", r"\^")):
        contact_stiffness(5, **kw)


def test_contact_stiffness_defaults_and_broadcasting():
    # eq. (19) without K_ns and G: both default to zero; scalars and lists become float [nc] arrays
    k = contact_stiffness(3, 17, [8, 8, 9])
    for name, want in (("k_n", [17.0] * 3), ("k_s", [8.0, 8.0, 9.0]), ("k_ns", [0.0] * 3), ("G", [0.0] * 3)):
        arr = getattr(k, name)
        assert arr.dtype == np.float64, name
        np.testing.assert_array_equal(arr, want)


@pytest.mark.parametrize("name", ["k_n", "k_s", "k_ns", "G"])
def test_contact_stiffness_errors_name_the_parameter_contact_and_value(name):
    good = dict(k_n=np.full(4, 2.0), k_s=np.full(4, 1.0), k_ns=np.zeros(4), G=np.zeros(4))
    bad = {"k_n": -1.0, "k_s": -0.5, "k_ns": 3.0, "G": -2.0}[name]
    kw = {**good, name: np.where(np.arange(4) == 2, bad, good[name])}      # only contact 2 is wrong
    rule = {"k_n": "K_n > 0", "k_s": "K_s >= 0", "G": "G >= 0",
            "k_ns": "K_n K_s >= K_ns^2 (positive semi-definite contact stiffness)"}[name]
    with pytest.raises(ValueError, match=rf"^{name}: the contact stiffness must satisfy {re.escape(rule)}; contact 2 "
                                         rf"has .*{name.replace('k_', 'K_')}={bad!r}"):
        contact_stiffness(4, **kw)
    kw = {**good, name: np.where(np.arange(4) == 3, np.inf, good[name])}   # one non-finite value
    with pytest.raises(ValueError, match=rf"^{name} must be finite; contact 3 has inf$"):
        contact_stiffness(4, **kw)
    with pytest.raises(ValueError, match=rf"^{name} must be a real number or an array of real numbers, got 'soft' \(str\)$"):
        contact_stiffness(4, **{**good, name: "soft"})


def test_positive_semi_definite_bound_is_inclusive_within_1e_12():
    # K_n K_s >= K_ns^2: the bound itself is admissible (a rank-one D_c), and rounding of 1e-13 relative
    # too; 1e-9 beyond it is refused
    for kns in (3.0, 3.0 * (1 + 4e-14)):
        contact_stiffness(1, 3.0, 3.0, kns)
        contact_stiffness(1, 9.0, 1.0, -kns)
    with pytest.raises(ValueError, match="K_ns"):
        contact_stiffness(1, 3.0, 3.0, 3.0 * (1 + 1e-9))


def test_energy_is_half_q_D_q_per_column():
    rng = np.random.default_rng(5)
    k = contact_stiffness(4, 10 + rng.random(4), 5 + rng.random(4), rng.random(4), rng.random(4))
    D = stiffness_block_matrix(k).toarray()
    q = rng.standard_normal((12, 3))
    np.testing.assert_allclose(energy(q, stiffness_block_matrix(k)), [0.5 * c @ D @ c for c in q.T], rtol=1e-14)
    np.testing.assert_allclose(energy(q[:, 0], stiffness_block_matrix(k)), 0.5 * q[:, 0] @ D @ q[:, 0], rtol=1e-14)


def test_small_integer_index_types_do_not_overflow():
    # 3 g + 2 overflows int8 from grain 42 on: the rows and columns are built in int64 whatever the
    # index type of the contact list
    h = hexagonal(8, 8)
    c = find_contacts(h.centres, h.radii, h.cell)
    small = Contacts(a=c.a.astype(np.int8), b=c.b.astype(np.int8), shift=c.shift, l=c.l)
    B = kinematic_matrix(c, h.radii, h.n_grains)
    np.testing.assert_array_equal(kinematic_matrix(small, h.radii, h.n_grains).toarray(), B.toarray())


def test_no_contacts_give_empty_matrices():
    k = contact_stiffness(0, 1.0, 1.0)
    assert stiffness_block_matrix(k).shape == (0, 0)


def test_dimension_and_G_t_refusals_have_exact_words():
    from grainmech.runtime.mechanics.stiffness import dofs_per_grain

    assert (dofs_per_grain(2), dofs_per_grain(3)) == (3, 6)
    with pytest.raises(ValueError, match=r"^contacts of dimension 4: grainmech models disks \(2\) and spheres \(3\)$"):
        dofs_per_grain(4)
    with pytest.raises(ValueError, match=r"^G_t \(twisting stiffness about the normal\) exists for spheres only; a 2-D "
                                         r"contact has one rotation, whose stiffness is G$"):
        contact_stiffness(3, 1.0, 1.0, G_t=1.0)


@pytest.mark.parametrize("value, tail", [(np.array(["a", "b"]), r"\(ndarray, dtype <U1\)"),
                                         (np.array([1j, 2.0]), r"\(ndarray, dtype complex128\)"),
                                         (1j, r"\(complex\)")])
def test_a_non_real_array_is_refused_with_its_type_and_dtype(value, tail):
    # the message names the Python type, and the dtype for an array (not for a scalar)
    with pytest.raises(ValueError, match=rf"^k_s must be a real number or an array of real numbers, got .* {tail}$"):
        contact_stiffness(2, 1.0, value)
