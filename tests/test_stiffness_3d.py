"""Sphere kinematics (conventions, "3-D discrete model"): B, D, the tangent frame, rigid modes.

Expected values are the contact kinematics written out by hand below (dense loops with
np.cross), the frame-free contact energy, and the 2-D kinematics of the same disks; never
grainmech.runtime.mechanics.stiffness itself.
"""

import numpy as np
import pytest
from helpers import assert_kinematic_matrix_matches

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.assembly.lattices import fcc
from grainmech.runtime.mechanics.contacts import Contacts, find_contacts
from grainmech.runtime.mechanics.stiffness import (contact_stiffness, energy, kinematic_matrix,
                                                  stiffness_block_matrix, stiffness_matrix, tangent_frame)


def _random_spheres(n=40, seed=0, box=4.0):
    """Polydisperse spheres at random in a periodic box, overlapping: a disordered 3-D contact network."""
    rng = np.random.default_rng(seed)
    x = rng.random((n, 3)) * box
    r = 0.45 + 0.3 * rng.random(n)
    return Assembly(centres=x, radii=r, cell=np.eye(3) * box)


def _cluster():
    """Five touching spheres of different radii in a large box (no contact crosses the cell edge)."""
    rng = np.random.default_rng(3)
    R = np.array([0.5, 0.7, 0.4, 0.6, 0.55])
    x = [np.array([10.0, 10.0, 10.0])]
    for k in range(1, 5):
        d = np.array([1.0, 0.0, 0.0]) + 0.6 * rng.standard_normal(3)   # a bent chain: only k-1 touches k
        d /= np.linalg.norm(d)
        x.append(x[k - 1] + (R[k - 1] + R[k]) * d)        # sphere k touches sphere k-1
    return Assembly(centres=np.array(x), radii=R, cell=np.eye(3) * 20.0)


def _dense_q(c: Contacts, radii, u):
    """q_c = (delta.n, delta.t1, delta.t2, theta.n, theta.t1, theta.t2), delta = du - (R_a w_a + R_b w_b) x n."""
    u = u.reshape(-1, 6)
    q = np.zeros(6 * c.n_contacts)
    t1s, t2s = tangent_frame(c.normal)
    for k in range(c.n_contacts):
        a, b = c.a[k], c.b[k]
        n = c.l[k] / np.linalg.norm(c.l[k])
        delta = (u[b, :3] - u[a, :3]) - np.cross(radii[a] * u[a, 3:] + radii[b] * u[b, 3:], n)
        theta = u[b, 3:] - u[a, 3:]
        frame = (n, t1s[k], t2s[k])
        q[6 * k:6 * k + 6] = [delta @ e for e in frame] + [theta @ e for e in frame]
    return q


def test_tangent_frame_is_orthonormal_right_handed_and_deterministic():
    rng = np.random.default_rng(0)
    n = rng.standard_normal((500, 3))
    n = np.vstack([n, np.eye(3), -np.eye(3), [[1, 1, 0], [1, 1, 1], [0, -1, 1]]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    t1, t2 = tangent_frame(n)
    F = np.stack([n, t1, t2], axis=1)                       # rows n, t1, t2
    np.testing.assert_allclose(F @ F.transpose(0, 2, 1), np.broadcast_to(np.eye(3), F.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(F), 1.0, atol=1e-14)
    # e = the axis of smallest |n_k|, first on ties: for n = e3, t1 = e1 (e1 and e2 tie, e1 first)
    t1z, t2z = tangent_frame(np.array([[0.0, 0.0, 1.0]]))
    np.testing.assert_array_equal(t1z, [[1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(t2z, [[0.0, 1.0, 0.0]])


def test_kinematic_matrix_matches_hand_written_sphere_kinematics():
    c = assert_kinematic_matrix_matches(_random_spheres(), _dense_q, dofs=6)
    assert c.n_contacts > 40


def test_two_sphere_contact_rows_by_hand():
    # a at 0 with R = 1, b at (0, 0, 3) with R = 2: n = e3, t1 = e1, t2 = e2 (the frame's rule)
    # delta = du - (wa + 2 wb) x e3 = du - ((w2a + 2 w2b), -(w1a + 2 w1b), 0)
    c = Contacts(a=np.array([0]), b=np.array([1]), shift=np.zeros((1, 3)), l=np.array([[0.0, 0.0, 3.0]]))
    B = kinematic_matrix(c, np.array([1.0, 2.0]), 2).toarray()
    E = np.zeros((6, 12))
    E[0, [2, 8]] = -1, 1                          # delta.n = u3b - u3a
    E[1, [0, 6, 4, 10]] = -1, 1, -1, -2           # delta.t1 = u1b - u1a - (w2a + 2 w2b)
    E[2, [1, 7, 3, 9]] = -1, 1, 1, 2              # delta.t2 = u2b - u2a + (w1a + 2 w1b)
    E[3, [5, 11]] = -1, 1                         # theta.n = w3b - w3a
    E[4, [3, 9]] = -1, 1                          # theta.t1
    E[5, [4, 10]] = -1, 1                         # theta.t2
    np.testing.assert_array_equal(B, E)


def test_energy_does_not_depend_on_the_tangent_frame():
    asm = _random_spheres(seed=2)
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    rng = np.random.default_rng(5)
    kn, ks, G, Gt = (rng.random(c.n_contacts) + 0.1 for _ in range(4))
    k = contact_stiffness(c.n_contacts, kn, ks, 0.0, G, G_t=Gt, dim=3)
    u = rng.standard_normal(6 * asm.n_grains)
    W = energy(kinematic_matrix(c, asm.radii, asm.n_grains) @ u, stiffness_block_matrix(k))
    # frame-free: 1/2 [K_n (delta.n)^2 + K_s |delta_t|^2 + G_t (theta.n)^2 + G |theta_t|^2] per contact
    U = u.reshape(-1, 6)
    expected = 0.0
    for m in range(c.n_contacts):
        a, b = c.a[m], c.b[m]
        n = c.normal[m]
        d = U[b, :3] - U[a, :3] - np.cross(asm.radii[a] * U[a, 3:] + asm.radii[b] * U[b, 3:], n)
        th = U[b, 3:] - U[a, 3:]
        dn, tn = d @ n, th @ n
        expected += 0.5 * (kn[m] * dn**2 + ks[m] * (d @ d - dn**2) + Gt[m] * tn**2 + G[m] * (th @ th - tn**2))
    assert W == pytest.approx(expected, rel=1e-12)


def test_rigid_translations_and_rotations_of_touching_spheres_give_q_zero():
    asm = _cluster()
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    assert c.n_contacts == 4 and not np.any(c.shift)
    B = kinematic_matrix(c, asm.radii, asm.n_grains)
    x0 = np.array([9.0, 11.0, 10.5])
    for axis in range(3):
        t = np.zeros((asm.n_grains, 6))
        t[:, axis] = 1.0
        np.testing.assert_allclose(B @ t.ravel(), 0.0, atol=1e-14)
        omega = np.eye(3)[axis]
        r = np.zeros((asm.n_grains, 6))
        r[:, :3] = np.cross(omega, asm.centres - x0)
        r[:, 3:] = omega
        np.testing.assert_allclose(B @ r.ravel(), 0.0, atol=1e-13)
    # a rotation of one sphere alone is not rigid: it strains its contacts
    w = np.zeros((asm.n_grains, 6))
    w[0, 3] = 1.0
    assert np.abs(B @ w.ravel()).max() > 0.1


def test_reduces_to_the_2d_kinematics_for_planar_motion():
    # a contact with n in the plane x3 = 0, u3 = w1 = w2 = 0: delta = du - (Ra wa + Rb wb) s as in 2-D
    rng = np.random.default_rng(7)
    t = 0.7
    n2 = np.array([np.cos(t), np.sin(t)])
    s = np.array([-n2[1], n2[0]])
    Ra, Rb = 0.6, 0.9
    l = (Ra + Rb) * np.array([n2[0], n2[1], 0.0])
    c = Contacts(a=np.array([0]), b=np.array([1]), shift=np.zeros((1, 3)), l=l[None, :])
    u2 = rng.standard_normal((2, 3))                        # (u1, u2, w) per disk
    u = np.zeros((2, 6))
    u[:, :2], u[:, 5] = u2[:, :2], u2[:, 2]
    q = kinematic_matrix(c, np.array([Ra, Rb]), 2) @ u.ravel()
    t1, t2 = tangent_frame(c.normal)
    delta = q[0] * c.normal[0] + q[1] * t1[0] + q[2] * t2[0]
    theta = q[3] * c.normal[0] + q[4] * t1[0] + q[5] * t2[0]
    delta2 = (u2[1, :2] - u2[0, :2]) - (Ra * u2[0, 2] + Rb * u2[1, 2]) * s
    np.testing.assert_allclose(delta, [delta2[0], delta2[1], 0.0], atol=1e-15)
    np.testing.assert_allclose(theta, [0.0, 0.0, u2[1, 2] - u2[0, 2]], atol=1e-15)


def test_periodic_stiffness_has_exactly_the_three_translations_as_null_space():
    asm = fcc(1, 1, 2)
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    k = contact_stiffness(c.n_contacts, 17.5, 8.75, 0.0, 0.3, G_t=0.1, dim=3)
    S = stiffness_matrix(kinematic_matrix(c, asm.radii, asm.n_grains), stiffness_block_matrix(k)).toarray()
    np.testing.assert_allclose(S, S.T, atol=1e-13)
    ev = np.linalg.eigvalsh(S)
    assert np.sum(ev < 1e-10 * ev.max()) == 3 and ev.min() > -1e-12


def test_D_is_diag_kn_ks_ks_Gt_G_G():
    k = contact_stiffness(2, [1.0, 2.0], [3.0, 4.0], 0.0, [5.0, 6.0], G_t=[7.0, 8.0], dim=3)
    np.testing.assert_array_equal(stiffness_block_matrix(k).toarray(),
                                  np.diag([1, 3, 3, 7, 5, 5, 2, 4, 4, 8, 6, 6]))
    # G_t defaults to G
    np.testing.assert_array_equal(contact_stiffness(1, 1.0, 1.0, G=0.5, dim=3).G_t, [0.5])


@pytest.mark.parametrize("kwargs, match", [
    (dict(k_ns=0.1, dim=3), "k_ns must be 0 for spheres"),
    (dict(G_t=-1.0, dim=3), "G_t >= 0"),
    (dict(G_t=1.0), "spheres only"),
    (dict(dim=4), "dim must be 2"),
])
def test_bad_3d_contact_constants_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        contact_stiffness(3, 17.5, 8.75, **kwargs)


def test_3d_refusals_name_the_first_offending_contact_and_its_value():
    with pytest.raises(ValueError, match=r"contact 2 has K_ns=0\.1$"):
        contact_stiffness(4, 1.0, 1.0, [0.0, 0.0, 0.1, 0.2], dim=3)
    with pytest.raises(ValueError, match=r"^G_t: the contact stiffness must satisfy G_t >= 0; contact 2 has G_t=-1\.0$"):
        contact_stiffness(4, 1.0, 1.0, G_t=[0.0, 0.5, -1.0, -2.0], dim=3)
    # the bound is inclusive: G_t = 0 (a sphere contact without twisting stiffness; the default with G = 0)
    np.testing.assert_array_equal(contact_stiffness(2, 1.0, 1.0, dim=3).G_t, [0.0, 0.0])


def test_subset_keeps_the_twisting_stiffness_of_the_kept_contacts():
    k = contact_stiffness(3, 1.0, 1.0, G=0.5, G_t=[7.0, 8.0, 9.0], dim=3)
    np.testing.assert_array_equal(k.subset(np.array([True, False, True])).G_t, [7.0, 9.0])
    np.testing.assert_array_equal(k.subset(np.array([1])).G_t, [8.0])
    assert contact_stiffness(3, 1.0, 1.0).subset(np.array([0, 2])).G_t is None      # disks have none


def test_tangent_frame_of_integer_normals_is_the_float_frame():
    # n = e3: e1 (first of the tied smallest |n_k|), t1 = e1, t2 = e3 x e1 = e2;
    # n = e1: e2, t1 = e2, t2 = e1 x e2 = e3 (by hand)
    t1, t2 = tangent_frame(np.array([[0, 0, 1], [1, 0, 0]]))
    np.testing.assert_array_equal(t1, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_array_equal(t2, [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def test_sphere_B_has_48_structural_entries_per_contact_and_every_grain_column():
    # per contact: 3 translation rows x 6 (u_a, u_b), 2 tangential rows x 6 (w_a, w_b), 3 theta rows x 6
    # (w_a, w_b) = 18 + 12 + 18 = 48, also where a component of n is zero (explicit entries); a last sphere
    # without contacts still owns its 6 columns
    l = np.array([[0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [0.36, 0.48, 0.8]])
    c = Contacts(a=np.array([0, 0, 1]), b=np.array([1, 2, 2]), shift=np.zeros((3, 3)), l=l)
    B = kinematic_matrix(c, np.array([0.5, 0.5, 0.5, 0.7]), 4)
    assert B.shape == (18, 24) and B.nnz == 48 * 3
    np.testing.assert_array_equal(B.toarray()[:, 18:], 0.0)


def test_sphere_D_is_csr_with_the_diagonal_of_each_contact():
    k = contact_stiffness(2, [1.0, 2.0], [3.0, 4.0], 0.0, [5.0, 6.0], G_t=[7.0, 8.0], dim=3)
    D = stiffness_block_matrix(k)
    assert D.format == "csr"                         # rows are sliced by the callers
    np.testing.assert_array_equal(D[6:12].toarray()[:, 6:], np.diag([2, 4, 4, 8, 6, 6]))
