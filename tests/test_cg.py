"""solver='cg': conjugate gradients for K_ff (runtime/mechanics/cg.py) against direct solves.

References: scipy's sparse LU (``spsolve``) for the linear solves; ``identify`` with the direct
solver SuperLU for the tensors (a different algorithm on the same equations); for the stationary
energy form of ``condensation``, the size of its error: a solve error ``e`` of relative size
``eps`` moves ``X^T K^-1 X`` by ``e^T K e`` (order ``eps^2``), the plain ``X^T Y`` by order ``eps``.
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.assembly.lattices import fcc, with_vacancies
from grainmech.runtime.mechanics import cg
from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics.contacts import find_contacts
from grainmech.runtime.mechanics.factor import Factor, FloppyModeError
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.mechanics.stiffness import contact_stiffness
from grainmech.runtime.packing import tridisperse

KN, KS = 17.5, 8.75


def _spd(n, seed):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.05, random_state=rng)
    return (A @ A.T + sp.eye(n) * 0.1).tocsr()


def test_block_cg_matches_spsolve_column_by_column_with_a_zero_column():
    A = _spd(200, 0)
    B = np.random.default_rng(1).normal(size=(200, 4))
    B[:, 2] = 0.0
    X, it = cg.block_cg(A, B, rtol=1e-12)
    for j in range(4):
        ref = sla.spsolve(A.tocsc(), B[:, j])
        assert np.allclose(X[:, j], ref, rtol=0, atol=1e-9 * max(1.0, np.abs(ref).max()))
    assert np.all(X[:, 2] == 0.0)
    assert 0 < it <= 200 + 50          # CG's finite termination, plus round-off
    x1, _ = cg.block_cg(A, B[:, 0], rtol=1e-12)
    assert x1.shape == (200,) and np.allclose(x1, X[:, 0], atol=1e-9)


def test_block_cg_on_an_inconsistent_singular_system_names_the_failure():
    # diag(1, ..., 1, 0) with a load on the zero row: no solution. CG solves the regular part in one
    # step; the next directions fall into the null vector (p.A.p -> 0, then <= 0 in round-off): a breakdown, named
    n = 50
    A = sp.diags(np.r_[np.ones(n - 1), 0.0]).tocsr()
    b = np.ones(n)
    with pytest.raises(cg.CGError, match=r"broke down .*right-hand side\(s\) 0: .*floppy mode"):
        cg.block_cg(A, b)
    # a slowly converging system cut short: the iteration bound, named
    A2 = sp.diags(np.linspace(1e-6, 1.0, 400)).tocsr()
    with pytest.raises(cg.CGError, match=r"reached maxiter = 5 after 5 iterations"):
        cg.block_cg(A2, np.ones(400), maxiter=5)


def test_block_cg_stall_rule_compares_with_the_residual_a_window_earlier(monkeypatch):
    # CG on a spectrum spread over six decades lowers its residual by far less than 2x in 3 iterations at
    # first; with a window of 3 that counts as stalled (with the default window of 500 it converges)
    monkeypatch.setattr(cg, "STALL_WINDOW", 3)
    A = sp.diags(np.linspace(1e-6, 1.0, 400)).tocsr()
    with pytest.raises(cg.CGError, match=r"stalled \(less than 2x lower over the last 3 iterations\)"):
        cg.block_cg(A, np.ones(400), maxiter=100000)


def _random_packing_2d():
    return tridisperse(64, 1)


@pytest.mark.parametrize("bc", ["periodic", "paper"])
def test_cg_equals_the_direct_solver_on_a_random_packing_with_kns_and_G(bc):
    a = _random_packing_2d()
    kw = dict(k_n=KN, k_s=KS, k_ns=2.0, G=0.3, bc=bc)
    direct = identify(a, solver="splu", **kw)
    it = identify(a, solver="cg", **kw)
    for t in ("C_M", "C_m", "A"):
        x, y = getattr(direct, t), getattr(it, t)
        assert np.abs(x - y).max() <= 1e-12 * np.abs(x).max(), t
    assert it.diagnostics["solver"] == ["cg"]
    assert all(n > 0 for n in it.diagnostics["tensors"]["C_M"]["cg_iterations"])


def test_cg_equals_the_direct_solver_on_spheres_both_methods():
    a = with_vacancies(fcc(3, 3, 3), 0.05, 0)
    kw = dict(k_n=KN, k_s=KS, G=0.3, G_t=0.1, bc="periodic", tensors=("C_M",))
    direct = identify(a, solver="splu", **kw)
    for method in ("condensation", "energy"):
        it = identify(a, solver="cg", method=method, **kw)
        assert np.abs(it.C_M - direct.C_M).max() <= 1e-12 * np.abs(direct.C_M).max(), method


def test_condensation_with_an_iterative_solve_is_accurate_to_second_order(monkeypatch):
    a = _random_packing_2d()
    c = find_contacts(a.centres, a.radii, a.cell)
    k = contact_stiffness(c.n_contacts, KN, KS, 2.0, 0.3)
    s = ex.build_system(a.centres, a.radii, a.volume, c, k)
    e = ex.make_experiment(s, "C_M", "periodic")
    free = s.dofs[~e.prescribed]
    K = s.S[free][:, free].tocsc()
    exact = ex.condensation(s, e, Factor(K, "splu"))
    eps = 1e-5
    monkeypatch.setattr(cg, "RTOL", eps)
    f = Factor(K, "cg")
    monkeypatch.setattr(f, "solve", lambda rhs: f._solve(np.asarray(rhs, dtype=float)))
    approx = ex.condensation(s, e, f)
    err = np.abs(approx - exact).max() / np.abs(exact).max()
    # the first-order form X^T Y would be off by ~eps; the stationary one by ~eps^2 times the conditioning
    Q = ex.imposed_loads(s, e)
    X = (s.B.T @ (s.D @ Q))[free]
    Y = f._solve(X)
    first_order = np.abs((Q.T @ (s.D @ Q) - X.T @ Y) / s.volume - exact).max() / np.abs(exact).max()
    assert first_order > 10 * err
    assert err < 1e-7


def test_cg_refuses_a_floppy_cell_with_the_floppy_mode_error():
    chain = Assembly(centres=np.c_[np.arange(6) + 0.5, np.full(6, 2.0)], radii=np.full(6, 0.5),
                     cell=np.diag([6.0, 5.0]))
    with pytest.raises(FloppyModeError, match="floppy mode"):
        identify(chain, k_n=KN, k_s=KS, bc="periodic", solver="cg")


def _rigid_motion(centres, dofs, dpg, omega, t):
    """u = t + omega x x, w = omega at the DOFs (global index dpg g + component), written out per dimension."""
    g, comp = dofs // dpg, dofs % dpg
    x = centres[g]
    v = np.zeros(dofs.size)
    if centres.shape[1] == 2:
        u = np.c_[t[0] - omega * x[:, 1], t[1] + omega * x[:, 0]]
        for i in range(2):
            v[comp == i] = u[comp == i, i]
        v[comp == 2] = omega
    else:
        u = t + np.cross(omega, x)
        for i in range(3):
            v[comp == i] = u[comp == i, i]
            v[comp == 3 + i] = omega[i]
    return v


@pytest.mark.parametrize("dim", [2, 3])
def test_rigid_aggregates_are_orthonormal_and_hold_every_rigid_motion_of_the_cell(dim):
    rng = np.random.default_rng(3)
    ng, dpg = 300, (3 if dim == 2 else 6)
    centres = rng.uniform(0, 10, size=(ng, dim))
    dofs = np.setdiff1d(np.arange(dpg * ng), [0, 1, 2][:dim])          # one grain's translations pinned
    P = cg.rigid_aggregates(centres, dofs, dpg, grains_per_aggregate=20).toarray()
    assert np.allclose(P.T @ P, np.eye(P.shape[1]), atol=1e-12)
    n_boxes = round((ng / 20) ** (1 / dim)) ** dim
    assert P.shape[1] == n_boxes * (3 if dim == 2 else 6)
    for _ in range(3):
        omega = rng.normal() if dim == 2 else rng.normal(size=3)
        v = _rigid_motion(centres, dofs, dpg, omega, rng.normal(size=dim))
        assert np.linalg.norm(v - P @ (P.T @ v)) <= 1e-12 * np.linalg.norm(v)


def test_rigid_aggregates_keep_only_the_motions_a_box_can_carry():
    # translation DOFs only (6 per sphere, rotations dropped): a box of one sphere carries its 3 translations,
    # a box of two carries 3 translations and the 2 rotations about axes across their chord (the rotation
    # about the chord moves neither centre)
    corners = np.array([[i, j, k] for i in (0.0, 9.0) for j in (0.0, 9.0) for k in (0.0, 9.0)])
    dofs = (6 * np.arange(8)[:, None] + np.arange(3)).ravel()
    P = cg.rigid_aggregates(corners, dofs, 6, grains_per_aggregate=1)
    assert P.shape == (24, 24)
    pair = np.array([[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]])
    P2 = cg.rigid_aggregates(pair, np.r_[0, 1, 2, 6, 7, 8], 6, grains_per_aggregate=2)
    assert P2.shape == (6, 5)
    assert np.allclose(P2.toarray().T @ P2.toarray(), np.eye(5))


def test_two_level_preconditioned_cg_matches_spsolve_in_fewer_iterations():
    # 1303 spheres: 150-odd iterations without the coarse space (their count grows with the cell), ~55 with
    # boxes of 32 (the default boxes of 128 pay off on larger cells, where the coarse matrix would be large)
    a = with_vacancies(fcc(7, 7, 7), 0.05, 0)
    c = find_contacts(a.centres, a.radii, a.cell)
    k = contact_stiffness(c.n_contacts, KN, KS, 0.0, 0.3, G_t=0.1, dim=3)
    s = ex.build_system(a.centres, a.radii, a.volume, c, k)
    e = ex.make_experiment(s, "C_M", "periodic")
    free = s.dofs[~e.prescribed]
    K = s.S[free][:, free].tocsc()
    b = (s.B.T @ (s.D @ ex.imposed_loads(s, e)))[free]
    ref = Factor(K, "splu").solve(b)
    # CG runs on the Jacobi-scaled matrix, as in Factor: Ks = S K S, S = diag(K)^-1/2, x = S y
    sc = 1.0 / np.sqrt(K.diagonal())
    Ks = (sp.diags(sc) @ K @ sp.diags(sc)).tocsc()
    plain, it_plain = cg.block_cg(Ks, sc[:, None] * b, rtol=1e-12)
    pre = cg.TwoLevel(Ks, sp.diags(1.0 / sc) @ cg.rigid_aggregates(s.centres, free, 6, grains_per_aggregate=32))
    two, it_two = cg.block_cg(Ks, sc[:, None] * b, rtol=1e-12, M=pre)
    for y in (plain, two):
        x = sc[:, None] * y
        assert np.abs(x - ref).max() <= 1e-8 * np.abs(ref).max()
    assert it_two < it_plain / 2


def test_cli_identify_with_cg_reports_the_iterations_and_the_hand_fcc_C11(capsys):
    from grainmech.runtime import cli

    assert cli.main(["identify", "--assembly", "fcc:3:3:3", "--k-n", "17.5", "--k-s", "8.75", "--bc", "periodic",
                     "--solver", "cg", "--tensors", "C_M", "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    # FCC of touching unit spheres, periodic = affine: C11 = sqrt 2 (k_n + k_s) (docs/conventions.md, 3-D checks)
    assert abs(out["C_M"][0][0] - np.sqrt(2.0) * (KN + KS)) < 1e-9
    assert cli.main(["identify", "--assembly", "fcc:3:3:3", "--k-n", "17.5", "--k-s", "8.75", "--bc", "periodic",
                     "--solver", "cg", "--tensors", "C_M"]) == 0
    text = capsys.readouterr().out
    assert "solver=cg, setup" in text and "C_M: conjugate gradients," in text and "1e-10" in text


def test_block_cg_refuses_a_non_finite_right_hand_side_instead_of_returning_zeros():
    A = _spd(20, 4)
    B = np.ones((20, 3))
    B[5, 1] = np.nan
    with pytest.raises(ValueError, match=r"non-finite entries in column\(s\) 1"):
        cg.block_cg(A, B)


# ---- block_cg and TwoLevel against a textbook (P)CG and dense linear algebra --------------------------------

def _textbook_pcg(A, b, rtol, maxiter, M=None):
    """Preconditioned CG (Saad, Iterative Methods, Alg. 9.1), one right-hand side: (x, iterations, ||r||/||b||)."""
    A = A.toarray()
    x = np.zeros_like(b)
    r = b.copy()
    z = r if M is None else M @ r
    p = z.copy()
    it = 0
    while np.linalg.norm(r) > rtol * np.linalg.norm(b) and it < maxiter:
        Ap = A @ p
        alpha = (r @ z) / (p @ Ap)
        x = x + alpha * p
        r_new = r - alpha * Ap
        z_new = r_new if M is None else M @ r_new
        beta = (r_new @ z_new) / (r @ z)
        r, z = r_new, z_new
        p = z + beta * p
        it += 1
    return x, it, np.linalg.norm(r) / np.linalg.norm(b)


def test_block_cg_iterates_as_textbook_cg_with_and_without_a_preconditioner():
    # per column the same iteration count as one textbook run; the block's count is the largest.  An iteration
    # count is compared exactly, so the residual histories of the two implementations must agree far better than
    # the distance of the last two residuals from rtol: on _spd(80, 7) itself (cond 74, 58 .. 64 iterations of 80,
    # where finite-precision CG has lost orthogonality) they differed by up to 70 % between OpenBLAS kernel
    # families and the counts by one (the textbook's 63 against 64 under Nehalem).  Shifted by 1 (cond 7.6) CG
    # converges in 24 .. 26 iterations, the histories agree to 4 digits on SkylakeX, Haswell, Sandybridge and
    # Nehalem kernels, and the residuals before and at the stop are >= 6 % above and >= 50 % below rtol
    A = (_spd(80, 7) + sp.eye(80)).tocsr()
    rng = np.random.default_rng(8)
    B = rng.normal(size=(80, 3))
    B[:, 1] *= 1e-3                                          # a scale that must not change the relative test
    # an explicit SPD preconditioner that changes the count (9 .. 10 iterations, cond 1.4; Jacobi would not here)
    Minv = np.linalg.inv(A.toarray() + 0.5 * np.eye(80))
    Minv = 0.5 * (Minv + Minv.T)
    for M in (None, Minv):
        ref = [_textbook_pcg(A, B[:, j], 1e-9, 1000, M) for j in range(3)]
        X, it = cg.block_cg(A, B, rtol=1e-9, M=None if M is None else (lambda R: Minv @ R))
        assert it == max(r[1] for r in ref)
        for j in range(3):
            np.testing.assert_allclose(X[:, j], ref[j][0], rtol=1e-7, atol=1e-9 * np.abs(ref[j][0]).max())
            assert np.linalg.norm(A @ X[:, j] - B[:, j]) <= 1e-9 * np.linalg.norm(B[:, j])
        x1, it1 = cg.block_cg(A, B[:, 1], rtol=1e-9, M=None if M is None else (lambda R: Minv @ R))
        assert it1 == ref[1][1] == (24 if M is None else 9)      # the preconditioner is applied
    # the default tolerance is RTOL = 1e-10
    _, it_default = cg.block_cg(A, B[:, 0])
    assert it_default == _textbook_pcg(A, B[:, 0], 1e-10, 1000)[1]


def test_block_cg_default_iteration_bound_is_10_sqrt_n_plus_100():
    # a spectrum over eight decades: CG needs far more than 10 sqrt(400) + 100 = 300 iterations
    A = sp.diags(np.geomspace(1e-8, 1.0, 400)).tocsr()
    with pytest.raises(cg.CGError, match=r"^CG reached maxiter = 300 after 300 iterations with relative residual"):
        cg.block_cg(A, np.ones(400))
    # the message gives the relative residual after the last iteration (textbook CG, 5 iterations; after 300
    # on this spectrum the round-off of the two recurrences differs)
    A5 = sp.diags(np.linspace(1e-6, 1.0, 400)).tocsr()
    _, it, relres = _textbook_pcg(A5, np.ones(400), 1e-10, 5)
    assert it == 5
    with pytest.raises(cg.CGError) as info:
        cg.block_cg(A5, np.ones(400), maxiter=5)
    assert str(info.value) == (
        f"CG reached maxiter = 5 after 5 iterations with relative residual {relres:.2e} > 1e-10 in right-hand "
        f"side(s) 0: K_ff is singular for these loads (a floppy mode) or too ill-conditioned for CG; use a direct "
        f"solver (solver='auto')")


def test_block_cg_names_at_most_ten_failing_columns():
    A = sp.diags(np.linspace(1e-6, 1.0, 400)).tocsr()
    B = np.ones((400, 12))
    B[:, 3] = 0.0                                            # converged from the start: not named
    with pytest.raises(cg.CGError, match=r"in right-hand side\(s\) 0, 1, 2, 4, 5, 6, 7, 8, 9, 10: K_ff"):
        cg.block_cg(A, B, maxiter=5)


def test_two_level_preconditioner_is_r_plus_the_coarse_correction():
    A = _spd(30, 9)
    P = sp.csr_matrix(np.random.default_rng(10).normal(size=(30, 4)))
    pre = cg.TwoLevel(A, P)
    assert pre.n_coarse == 4
    R = np.random.default_rng(11).normal(size=(30, 2))
    Pd, Ad = P.toarray(), A.toarray()
    ref = R + Pd @ np.linalg.solve(Pd.T @ Ad @ Pd, Pd.T @ R)
    np.testing.assert_allclose(pre(R), ref, rtol=1e-12, atol=1e-12)
    # no coarse space: the identity, as a new array
    empty = cg.TwoLevel(A, sp.csr_matrix((30, 0)))
    assert empty.n_coarse == 0
    Z = empty(R)
    assert Z is not R
    np.testing.assert_array_equal(Z, R)


@pytest.mark.parametrize("dim", [2, 3])
def test_one_box_holding_every_grain_is_the_rigid_motions_of_the_body(dim):
    # the near-null space that the solvers benchmark hands pyamg: grains_per_aggregate = the grain count
    rng = np.random.default_rng(12)
    ng, dpg = 50, (3 if dim == 2 else 6)
    centres = rng.uniform(0, 10, size=(ng, dim))
    dofs = np.setdiff1d(np.arange(dpg * ng), [4, 7, 20])
    P = cg.rigid_aggregates(centres, dofs, dpg, grains_per_aggregate=ng).toarray()
    assert P.shape == (dofs.size, 3 if dim == 2 else 6)
    for _ in range(3):
        omega = rng.normal() if dim == 2 else rng.normal(size=3)
        v = _rigid_motion(centres, dofs, dpg, omega, rng.normal(size=dim))
        assert np.linalg.norm(v - P @ (P.T @ v)) <= 1e-12 * np.linalg.norm(v)


@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_rigid_aggregates_bin_the_grains_into_the_boxes_of_the_bounding_box(scale):
    # a 4 x 4 grid far from the origin (x in 100.5..103.5, y in -7..-1, spacing 1 and 2; and 100 times
    # smaller), 4 grains per box: 2 x 2 boxes, the quadrants; every column lives on one quadrant, and each
    # quadrant carries its own rigid motions (translations and the rotation) and nothing else
    ix, iy = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
    centres = scale * np.c_[100.5 + ix.ravel(), -7.0 + 2.0 * iy.ravel()]
    quadrant = 2 * (ix.ravel() // 2) + iy.ravel() // 2
    dofs = np.arange(48)
    P = cg.rigid_aggregates(centres, dofs, 3, grains_per_aggregate=4).toarray()
    assert P.shape == (48, 12)
    grain = dofs // 3
    for col in P.T:
        assert np.unique(quadrant[grain[col != 0]]).size == 1
    for q in range(4):
        rows = quadrant[grain] == q
        cols = np.flatnonzero(np.abs(P[rows]).sum(axis=0) > 0)
        assert cols.size == 3
        Pq = P[np.ix_(rows, cols)]
        for omega, t in [(0.0, (1.0, 0.0)), (0.0, (0.0, 1.0)), (1.0, (0.0, 0.0))]:
            v = _rigid_motion(centres, dofs[rows], 3, omega, np.array(t))
            assert np.linalg.norm(v - Pq @ (Pq.T @ v)) <= 1e-12 * np.linalg.norm(v)


def test_rigid_aggregates_of_one_grain_per_box_and_of_partial_or_no_dofs():
    # 4 disks, 1 grain per box: 2 x 2 boxes of one disk each, 3 motions each (u1, u2, w of the disk)
    centres = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0], [4.0, 4.0]])
    P = cg.rigid_aggregates(centres, np.arange(12), 3, grains_per_aggregate=1)
    assert P.shape == (12, 12)
    np.testing.assert_allclose(np.abs(P.toarray()) @ np.ones(12), np.ones(12), atol=1e-12)   # one unit entry per DOF
    # grain 1 with only u2 and w free (u1 prescribed), one box: the modes are written per component
    dofs = np.array([0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11])
    P = cg.rigid_aggregates(centres, dofs, 3, grains_per_aggregate=4).toarray()
    assert P.shape == (11, 3)
    v = _rigid_motion(centres, dofs, 3, 0.7, np.array([0.2, -0.3]))
    assert np.linalg.norm(v - P @ (P.T @ v)) <= 1e-12 * np.linalg.norm(v)
    # no free DOF (every DOF prescribed, as in the affine experiment): an empty [0, 0] space
    assert cg.rigid_aggregates(centres, np.zeros(0, dtype=int), 3).shape == (0, 0)


def test_rigid_aggregates_drop_the_motion_a_pair_cannot_carry_also_on_a_large_scale():
    # two spheres 5e6 apart, translations only: the rotation about their chord moves nothing (5 columns);
    # its singular value is round-off of the others (~1e-16 of 1e7), below the cut 1e-10 of the largest
    pair = np.array([[0.0, 0.0, 0.0], [5e6, 5e6, 5e6]])
    P = cg.rigid_aggregates(pair, np.r_[0, 1, 2, 6, 7, 8], 6, grains_per_aggregate=2)
    assert P.shape == (6, 5)


def test_block_cg_takes_integer_right_hand_sides_and_names_ten_non_finite_columns():
    A = _spd(20, 4)
    b = np.arange(20) - 5
    x, _ = cg.block_cg(A, b)
    assert x.dtype == float
    np.testing.assert_allclose(x, np.linalg.solve(A.toarray(), b.astype(float)), rtol=1e-8, atol=1e-9)
    B = np.ones((20, 13))
    B[2, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12]] = np.inf
    with pytest.raises(ValueError, match=r"^CG: the right-hand side has non-finite entries in column\(s\) "
                                         r"0, 1, 2, 3, 4, 5, 6, 7, 8, 9$"):
        cg.block_cg(A, B)


def test_block_cg_stall_rule_by_a_textbook_history(monkeypatch):
    # the rule: stop at the first iteration i > W whose relative residual h_i exceeds h_(i-W) / 2. Twenty
    # eigenvalues in [1, 4] and five in [1e-7, 1e-6] (load 1e-4 on those): the residual falls 3x an iteration
    # until the small ones dominate; with W = 3 the textbook history first fails the rule at iteration 11
    # (compared with other entries of the history: at 5, 10, 12 or 15)
    monkeypatch.setattr(cg, "STALL_WINDOW", 3)
    A = sp.diags(np.r_[np.linspace(1.0, 4.0, 20), np.linspace(1e-7, 1e-6, 5)]).tocsr()
    b = np.r_[np.ones(20), 1e-4 * np.ones(5)]
    h = [_textbook_pcg(A, b, 1e-10, i)[2] for i in range(1, 20)]          # h[i - 1] after i iterations
    stall = next(i for i in range(4, 20) if h[i - 1] > 0.5 * h[i - 1 - 3])
    assert stall == 11
    with pytest.raises(cg.CGError) as info:
        cg.block_cg(A, b, maxiter=1000)
    assert str(info.value) == (
        f"CG stalled (less than 2x lower over the last 3 iterations) after 11 iterations with relative residual "
        f"{h[10]:.2e} > 1e-10 in right-hand side(s) 0: K_ff is singular for these loads (a floppy mode) or too "
        f"ill-conditioned for CG; use a direct solver (solver='auto')")


def test_block_cg_breakdown_names_the_columns_their_residual_and_the_iteration():
    # A = diag(1, 0, 1/2). Column (1, 1, 0): one step gives r = (-1, 1, 0), then p = (0, 2, 0) with p.A.p = 0;
    # column (2, 2, 0) the same doubled; both are named, with |r|^2 / |b|^2 = 2/2 (the largest of each),
    # after 1 iteration. Column (1, 0, 0) has converged; column (1, 0, 1) is still active with p.A.p = 12/81
    A = sp.diags([1.0, 0.0, 0.5]).tocsr()
    B = np.array([[1.0, 1.0, 2.0, 1.0], [1.0, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    with pytest.raises(cg.CGError) as info:
        cg.block_cg(A, B)
    assert str(info.value) == (
        "CG broke down (a search direction with p.K.p <= 0) after 1 iterations with relative residual 1.00e+00 "
        "> 1e-10 in right-hand side(s) 0, 2: K_ff is singular for these loads (a floppy mode) or too "
        "ill-conditioned for CG; use a direct solver (solver='auto')")
    # no iteration allowed: nothing has been measured, the residual is reported as infinite
    with pytest.raises(cg.CGError, match=r"reached maxiter = 0 after 0 iterations with relative residual inf "):
        cg.block_cg(A, B[:, [1]], maxiter=0)


def test_a_column_that_converges_first_is_frozen_at_any_scale():
    # column 0 (an eigenvector, scaled to 1e12) converges in one iteration, column 1 needs many more: the
    # frozen column must not move afterwards (its residual stays at its tolerance relative to its own size)
    A = _spd(60, 13)
    Ad = A.toarray()
    w, V = np.linalg.eigh(Ad)
    B = np.c_[1e12 * V[:, 0], np.random.default_rng(14).normal(size=60)]
    X, it = cg.block_cg(A, B, rtol=1e-10)
    assert it > 5
    for j in range(2):
        assert np.linalg.norm(Ad @ X[:, j] - B[:, j]) <= 1e-10 * np.linalg.norm(B[:, j])
    np.testing.assert_allclose(X[:, 0], 1e12 * V[:, 0] / w[0], rtol=1e-9)
