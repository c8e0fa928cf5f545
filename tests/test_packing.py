"""Jammed tridisperse packings (Section 4.2): proportions, reproducibility, mechanical stability.

Mechanical checks recompute everything here by brute force over all pairs (minimum image in
the square cell), independently of the code's neighbour lists: harmonic normal forces
``f = k delta n`` with uniform k, the law the packing is relaxed with.
"""

import numpy as np
import pytest
import reference_packing as reference

from grainmech.runtime.mechanics.contacts import find_contacts, rattlers
from grainmech.runtime.packing import kernels, packing_diagnostics, tridisperse, tridisperse_counts

TOL = 1e-6
#: the force kernels to test: numpy always, the compiled one where numba is installed
KERNELS = ["numpy"] + (["numba"] if kernels.HAVE_NUMBA else [])


@pytest.mark.parametrize("n, expected", [
    # n * (0.52, 0.26, 0.22) by hand, largest remainder: 288 -> 149.76, 74.88, 63.36
    (288, [150, 75, 63]),
    (576, [299, 150, 127]),   # 299.52, 149.76, 126.72
    (1152, [599, 300, 253]),  # 599.04, 299.52, 253.44
    (100, [52, 26, 22]),
    (33, [17, 9, 7]),         # 17.16, 8.58, 7.26
])
def test_counts_follow_section_4_2(n, expected):
    assert tridisperse_counts(n).tolist() == expected


@pytest.fixture(scope="module", params=[{}, {"protocol": "ladder"}, {"quench_tol": 0.1}],
                ids=["direct", "ladder", "quench_tol=0.1"])
def packing(request):
    # the default protocol, the pressure ladder and a looser quench: the same jamming checks for all
    return tridisperse(288, 7, tol=TOL, **request.param)


def _brute_force_network(a):
    x, R = a.centres, a.radii
    L = a.cell[0, 0]
    assert np.allclose(a.cell, np.diag([L, L]))
    d = x[None, :, :] - x[:, None, :]
    d -= L * np.rint(d / L)
    r = np.hypot(d[..., 0], d[..., 1])
    sig = R[:, None] + R[None, :]
    np.fill_diagonal(r, np.inf)
    delta = sig - r
    touch = r <= sig * (1 + 1e-9)  # find_contacts' default tolerance
    f = np.where(delta > 0, delta, 0.0)[..., None] * d / np.where(np.isinf(r), 1.0, r)[..., None]
    F = -f.sum(axis=1)  # net force on i: each overlapping j pushes i along -(x_j - x_i)
    return touch, delta, F


def test_sizes_and_name(packing):
    r, counts = np.unique(packing.radii, return_counts=True)
    assert r.tolist() == [0.019, 0.022, 0.028]
    assert counts.tolist() == [150, 75, 63]
    assert packing.name == "tridisperse N=288 seed=7"


def test_mechanically_stable(packing):
    touch, delta, F = _brute_force_network(packing)
    n = packing.n_grains
    # load-bearing set by an independent iterative removal of grains with < 2 contacts
    alive = np.ones(n, dtype=bool)
    while True:
        z = (touch & alive[None, :] & alive[:, None]).sum(axis=1)
        drop = alive & (z < 2)
        if not drop.any():
            break
        alive &= ~drop
    live_pairs = touch & alive[None, :] & alive[:, None]
    mean_f = np.maximum(delta[live_pairs], 0).mean()
    resid = np.hypot(F[alive, 0], F[alive, 1]).max() / mean_f
    assert resid < 2 * TOL  # the code converges max|F| / mean f over all touching pairs to TOL
    # every grain, rattlers included, is at rest
    assert np.hypot(F[:, 0], F[:, 1]).max() / mean_f < 2 * TOL
    # overlaps are small and positive: just above jamming
    assert 0 < np.max(delta[touch]) / 0.038 < 1e-2
    # the documented target: mean relative overlap <delta / (R_a + R_b)> within 1.5x of 1e-4
    sig = packing.radii[:, None] + packing.radii[None, :]
    rel = (delta / sig)[touch & (delta > 0)]
    assert 1e-4 / 1.5 < rel.mean() < 1.5e-4
    # coordination of the load-bearing grains: above 3 (frictional isostatic), near 4 (frictionless)
    z_mean = live_pairs.sum() / alive.sum()
    assert 3.0 < z_mean < 5.0
    assert 3.9 < z_mean < 4.3
    # the code's contact list and rattler set agree with the brute force
    c = find_contacts(packing.centres, packing.radii, packing.cell)
    assert c.n_contacts == touch.sum() // 2
    assert np.array_equal(~rattlers(c, n), alive)
    rep = packing_diagnostics(packing)
    assert rep.z == pytest.approx(z_mean, rel=1e-12)
    # to 1e-6, or to round-off (1e-3 tol) for a packing converged far below tol
    assert rep.max_residual == pytest.approx(resid, rel=1e-6, abs=1e-3 * TOL)
    assert rep.connected
    assert rep.n_rattlers == n - alive.sum()
    # O'Hern et al. 2003: random jamming of 2-D polydisperse disks at phi ~ 0.84
    assert 0.82 < rep.phi < 0.86
    assert rep.phi == pytest.approx(np.pi * np.sum(packing.radii**2) / packing.area)


def test_no_rattler_left_in_the_load_bearing_set(packing):
    c = find_contacts(packing.centres, packing.radii, packing.cell)
    rat = rattlers(c, packing.n_grains)
    keep = ~rat[c.a] & ~rat[c.b]
    z = np.bincount(c.a[keep], minlength=packing.n_grains) + np.bincount(c.b[keep], minlength=packing.n_grains)
    assert np.all(z[~rat] >= 2)
    assert rat.sum() < 0.1 * packing.n_grains


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_order_sorts_the_grains_by_cell(dim):
    # a permutation under which the cells of side >= cut, counted row-major with the first axis fastest,
    # never decrease, computed here from each grain's cell by brute force (centres outside the box too)
    from grainmech.runtime.packing.jammed import cell_order

    rng = np.random.default_rng(dim)
    L, cut, n = 10.0, 1.3, 400
    x = rng.random((n, dim)) * L + rng.integers(-1, 2, size=(n, dim)) * L
    o = cell_order(x, L, cut)
    assert np.array_equal(np.sort(o), np.arange(n))
    m = 7  # int(10 / 1.3): cells of side 10/7 >= 1.3
    cells = [tuple(int(np.floor((v % L) / (L / m))) for v in row) for row in x[o]]
    keys = [sum(c[k] * m**k for k in range(dim)) for c in cells]
    assert keys == sorted(keys) and len(set(keys)) > 0.5 * m**dim
    same = [k for k in range(n - 1) if keys[k] == keys[k + 1]]
    assert all(o[k] < o[k + 1] for k in same)  # stable within a cell


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="the cell order is the compiled kernel's")
def test_compiled_kernel_returns_the_grains_with_their_drawn_labels():
    # the numba path packs the grains in cell order and gives them back as drawn: grain k has the
    # radius the seed gave grain k (the numpy path draws the same radii and keeps its labels)
    a, b = tridisperse(96, 3, kernel="numba"), tridisperse(96, 3)
    assert np.array_equal(a.radii, b.radii)
    touch, delta, F = _brute_force_network(a)
    assert np.hypot(F[:, 0], F[:, 1]).max() / np.maximum(delta[touch], 0).mean() < 2 * TOL


@pytest.mark.parametrize("kernel", KERNELS)
def test_reproducible_from_the_seed(kernel):
    a, b = tridisperse(96, 3, kernel=kernel), tridisperse(96, 3, kernel=kernel)
    assert np.array_equal(a.centres, b.centres) and np.array_equal(a.radii, b.radii)
    assert np.array_equal(a.cell, b.cell)
    # each kernel's packing is at rest by the brute-force force balance
    touch, delta, F = _brute_force_network(a)
    assert np.hypot(F[:, 0], F[:, 1]).max() / np.maximum(delta[touch], 0).mean() < 2 * TOL
    c = tridisperse(96, 4, kernel=kernel)
    assert not np.array_equal(a.centres, c.centres)
    assert not np.array_equal(a.radii, c.radii)  # sizes are assigned to grains at random


def test_fixed_packing_fraction():
    a = tridisperse(96, 2, phi_target=0.87)
    assert a.packing_fraction == pytest.approx(0.87, rel=1e-12)
    assert packing_diagnostics(a).max_residual < 2 * TOL
    with pytest.raises(ValueError, match="below the jamming point"):
        tridisperse(96, 2, phi_target=0.75)


@pytest.mark.parametrize("bad", [dict(n_grains=10), dict(n_grains=100.5), dict(seed=-1),
                                 dict(phi_target=1.2), dict(overlap=0.0), dict(tol=0.0)])
def test_bad_arguments(bad):
    kw = dict(n_grains=100, seed=0)
    kw.update(bad)
    with pytest.raises(ValueError):
        tridisperse(kw.pop("n_grains"), kw.pop("seed"), **kw)


@pytest.mark.slow
@pytest.mark.parametrize("n", [1152, 4608])
def test_large_packings_are_jammed(n):
    # speed is a benchmark (grainmech bench packing, docs/packing.md), never asserted here
    rep = packing_diagnostics(tridisperse(n, 1))
    assert rep.connected and rep.max_residual < 2 * TOL and 3.9 < rep.z < 4.3
    assert rep.n_rattlers < 0.1 * n


def test_preconditioned_finish_reaches_the_same_tolerance():
    # solver="preconditioned" (the finish by preconditioned L-BFGS) against the same brute-force
    # force balance as the default solver's packings, and its seeded reproducibility
    a = tridisperse(96, 3, solver="preconditioned")
    b = tridisperse(96, 3, solver="preconditioned")
    assert np.array_equal(a.centres, b.centres) and np.array_equal(a.cell, b.cell)
    touch, delta, F = _brute_force_network(a)
    mean_f = np.maximum(delta[touch], 0).mean()
    assert np.hypot(F[:, 0], F[:, 1]).max() / mean_f < 2 * TOL
    with pytest.raises(ValueError, match="solver"):
        tridisperse(96, 3, solver="fire")


def test_pressure_ladder_is_reproducible_and_refuses_a_fixed_fraction():
    # protocol="ladder": seeded bit for bit like the default (its jamming checks: the packing
    # fixture), and named errors for an unknown protocol and for a ladder at a fixed fraction
    a, b = tridisperse(96, 3, protocol="ladder"), tridisperse(96, 3, protocol="ladder")
    assert np.array_equal(a.centres, b.centres) and np.array_equal(a.cell, b.cell)
    touch, delta, F = _brute_force_network(a)
    assert np.hypot(F[:, 0], F[:, 1]).max() / np.maximum(delta[touch], 0).mean() < 2 * TOL
    with pytest.raises(ValueError, match="protocol"):
        tridisperse(96, 3, protocol="stages")
    # the default stays the direct relaxation: the ladder is not at least as good at every size
    import inspect
    from pathlib import Path

    from grainmech.runtime.packing import spheres

    for build in (tridisperse, spheres):
        assert inspect.signature(build).parameters["protocol"].default == "direct"
    docs = (Path(__file__).resolve().parents[1] / "docs" / "packing.md").read_text()
    assert 'the default stays\n`protocol="direct"`' in docs
    with pytest.raises(ValueError, match="phi_target"):
        tridisperse(96, 3, protocol="ladder", phi_target=0.87)


def test_quench_tolerance_option():
    # quench_tol: seeded bit for bit; None is the dimension's QUENCH_TOL (the default packings unchanged);
    # its jamming checks: the packing fixture; bad values refused with a named error
    from grainmech.runtime.packing import jammed, spheres

    a, b = tridisperse(96, 3, quench_tol=0.1), tridisperse(96, 3, quench_tol=0.1)
    assert np.array_equal(a.centres, b.centres) and np.array_equal(a.cell, b.cell)
    touch, delta, F = _brute_force_network(a)
    assert np.hypot(F[:, 0], F[:, 1]).max() / np.maximum(delta[touch], 0).mean() < 2 * TOL
    c = tridisperse(96, 3, quench_tol=jammed.QUENCH_TOL[2])
    d = tridisperse(96, 3)
    assert np.array_equal(c.centres, d.centres) and not np.array_equal(a.centres, d.centres)
    for build in (tridisperse, spheres):
        for bad in (0.0, 1.0, -0.1, True, "0.1", float("nan")):
            with pytest.raises(ValueError, match="quench_tol"):
                build(96, 3, quench_tol=bad)


def test_newton_finish_only_up_to_the_dimension_s_size_limit(monkeypatch):
    # NEWTON_MAX_DOF: packings with more unknowns (dim * n) are finished by L-BFGS alone; the packing is then
    # balanced to the same tol by the brute-force check, and below the limit the default packing is unchanged
    from grainmech.runtime.packing import jammed

    seen = []
    real = jammed.finish_in_box

    def finish(*args, **kwargs):
        seen.append(kwargs["newton"])
        return real(*args, **kwargs)

    monkeypatch.setattr(jammed, "finish_in_box", finish)
    d = tridisperse(96, 3)
    assert seen == [True] and 2 * 96 <= jammed.NEWTON_MAX_DOF[2]
    monkeypatch.setitem(jammed.NEWTON_MAX_DOF, 2, 2 * 96 - 1)
    a = tridisperse(96, 3)
    assert seen == [True, False]
    touch, delta, F = _brute_force_network(a)
    assert np.hypot(F[:, 0], F[:, 1]).max() / np.maximum(delta[touch], 0).mean() < 2 * TOL
    monkeypatch.setitem(jammed.NEWTON_MAX_DOF, 2, 2 * 96)
    b = tridisperse(96, 3)
    assert seen[-1] is True and np.array_equal(b.centres, d.centres)


def test_newton_stiffness_is_the_derivative_of_the_forces():
    # the Newton finish's stiffness matrix against central differences of the net forces (the
    # definition H = -dF/dx), at a random overlapping state of 40 disks in a periodic box
    from grainmech.runtime.packing import Soft

    R, L, x = reference.random_state(5, 40, 0.9, 2)
    sys = Soft(R, L)
    H = sys.hessian(x).toarray() - 1e-8 * np.eye(80)  # without the Newton shift
    num = reference.central_difference_stiffness(lambda y: sys.forces(y)[0], x)
    assert np.max(np.abs(H - num)) < 1e-6 * np.max(np.abs(H))
    assert np.allclose(H, H.T, atol=0)


def test_gauss_newton_stiffness_drops_only_the_tension_term():
    # K_GN = sum_c k n n per contact block, written here from the definition, against the code's
    from grainmech.runtime.packing import Soft

    R, L, x = reference.random_state(6, 30, 0.9, 2)
    sys = Soft(R, L)
    K = sys.hessian(x, gauss_newton=True, shift=0.0).toarray()
    ref = np.zeros((60, 60))
    for a in range(30):
        for b in range(30):
            if a == b:
                continue
            d = x[b] - x[a]
            d -= L * np.rint(d / L)
            r = np.hypot(*d)
            if r < R[a] + R[b]:
                nn = np.outer(d, d) / r**2
                ref[2 * a:2 * a + 2, 2 * a:2 * a + 2] += nn / 2  # each pair seen twice (a, b) and (b, a)
                ref[2 * b:2 * b + 2, 2 * b:2 * b + 2] += nn / 2
                ref[2 * a:2 * a + 2, 2 * b:2 * b + 2] -= nn
    assert np.abs(ref).max() > 0.5
    assert np.allclose(K, ref, atol=1e-12)
    assert np.linalg.eigvalsh(K).min() > -1e-12  # positive semi-definite: a valid preconditioner


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("dim, phi", [(2, 0.9), (3, 0.7)])
def test_force_pass_against_brute_force(kernel, dim, phi):
    # the minimisers' one call per step (forces, state, virial) against a brute-force sum over all
    # pairs, in the reference box and in a box scaled by e^lam (the enthalpy relaxation's variable)
    from grainmech.runtime.packing import Soft

    R, L, x = reference.random_state(8, 60, phi, dim)
    sys = Soft(R, L, dim, kernel)
    for lam in (0.0, 0.004):
        e = np.exp(lam)
        F, st, virial = sys.evaluate(x, lam)
        F_ref, energy, vir, delta, sig = reference.pair_forces(e * x, R, e * L)
        assert delta.size > 50
        assert np.max(np.abs(F - F_ref)) < 1e-13 * np.max(np.abs(F_ref))
        assert st.energy == pytest.approx(energy, rel=1e-12)
        assert virial == pytest.approx(vir, rel=1e-12)
        assert st.overlap == pytest.approx(np.mean(delta / sig), rel=1e-12)
        assert st.overlap_max == pytest.approx(np.max(delta / sig), rel=1e-12)
        f_max = np.sqrt(np.max(np.sum(F_ref**2, axis=1)))
        assert st.residual == pytest.approx(f_max / np.mean(delta), rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_lbfgs_direction_is_the_bfgs_inverse_hessian(kernel):
    # the two-loop recursion against the BFGS inverse-Hessian update written out densely
    # (Nocedal & Wright 2006, eq. 6.17: H+ = (I - rho s z^T) H (I - rho z s^T) + rho s s^T) from
    # H0 = (s.z / z.z) I of the newest pair, over the last `memory` pairs only
    from grainmech.runtime.packing.relax import Pairs, Ring

    rng = np.random.default_rng(9)
    n, memory = 12, 4
    A = rng.standard_normal((n, n))
    A = A @ A.T + n * np.eye(n)  # a positive definite Hessian: every pair has z.s > 0
    mem = (Ring if kernel == "numba" else Pairs)(n, memory)
    pairs = []
    for _ in range(6):
        g, p, t = rng.standard_normal(n), rng.standard_normal(n), 0.3
        gn = g + t * A @ p
        mem.push(t, p, gn, g)
        pairs.append((t * p, gn - g))
    pairs = pairs[-memory:]
    # a step of negative curvature (z.s < 0) with the memory full: its pair is dropped, and the direction
    # is still that of the kept pairs (the compiled ring used to write it over its oldest pair)
    g, p, t = rng.standard_normal(n), rng.standard_normal(n), 0.3
    mem.push(t, p, g - t * A @ p, g)
    s_new, z_new = pairs[-1]
    H = (s_new @ z_new) / (z_new @ z_new) * np.eye(n)
    for s, z in pairs:
        rho = 1.0 / (s @ z)
        V = np.eye(n) - rho * np.outer(z, s)
        H = V.T @ H @ V + rho * np.outer(s, s)
    g = rng.standard_normal(n)
    p, gp = mem.direction(g, None)
    assert np.allclose(p, -H @ g, rtol=1e-12, atol=1e-14)
    assert gp == pytest.approx(-g @ H @ g, rel=1e-12)
    # with a given initial inverse Hessian instead of the scalar one
    H0 = np.diag(rng.random(n) + 0.5)
    H = H0.copy()
    for s, z in pairs:
        rho = 1.0 / (s @ z)
        V = np.eye(n) - rho * np.outer(z, s)
        H = V.T @ H @ V + rho * np.outer(s, s)
    p, gp = mem.direction(g, lambda q: H0 @ q)
    assert np.allclose(p, -H @ g, rtol=1e-12, atol=1e-14)


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="the fused store is numba's")
@pytest.mark.parametrize("n", [1, 3, 8, 1001])
def test_fused_pair_store_is_the_separate_passes(n):
    # the L-BFGS pair of a step: the rows written are numpy's t * p and gn - g, and s . z is the
    # kernel's own dot of the stored rows, bit for bit (the value the recursion computes from them),
    # and the exact dot to round-off
    rng = np.random.default_rng(n)
    p, gn, g = rng.standard_normal(n), rng.standard_normal(n), rng.standard_normal(n)
    s, z = np.empty(n), np.empty(n)
    zs = kernels.store_pair(0.37, p, gn, g, s, z)
    assert np.array_equal(s, 0.37 * p) and np.array_equal(z, gn - g)
    assert zs == kernels.dot(s, z)
    assert zs == pytest.approx(float(np.sum((0.37 * p) * (gn - g))), rel=1e-12, abs=1e-14)


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="the cell list is numba's")
@pytest.mark.parametrize("dim, phi, n", [(2, 0.9, 300), (3, 0.7, 400), (2, 0.9, 24), (3, 0.7, 120)])
def test_cell_list_finds_the_tree_pairs(dim, phi, n):
    # the compiled cell list against scipy's periodic cKDTree: the same pairs, images and order,
    # from centres outside the reference box too, in a box scaled by e^lam.  The small cases have
    # 3 cells a side, where the offsets -1 and +1 name the two other cells of a row: a pair of
    # cells visited twice (or not at all) by the half stencil would show as a pair too many (or missing)
    from grainmech.runtime.packing import Soft

    R, L, x = reference.random_state(10, n, phi, dim)
    x = x + np.random.default_rng(11).integers(-2, 3, size=x.shape) * L  # other periodic images
    sys = Soft(R, L, dim, "numba")
    for lam in (0.0, 0.01, -0.003):
        cut = (sys.sig_max + sys.skin) / np.exp(lam)
        sys._build_tree(x, lam, cut)
        tree = (sys.i, sys.j, sys.sig, sys.shift)
        assert int(L / cut) >= 3 and tree[0].size > n
        assert (int(L / cut) == 3) == (n < 200)
        sys._build_cells(x, lam, cut, int(L / cut))
        for a, b in zip(tree, (sys.i, sys.j, sys.sig, sys.shift)):
            assert np.array_equal(a, b)


def test_kernel_choice(monkeypatch):
    # the default is the numpy path, so the packings of Tables 2-4 stay as they were (docs/packing.md)
    import inspect
    from pathlib import Path

    from grainmech.runtime.packing import spheres

    for build in (tridisperse, spheres):
        assert inspect.signature(build).parameters["kernel"].default == "numpy"
    docs = (Path(__file__).resolve().parents[1] / "docs" / "packing.md").read_text()
    assert 'default stays `kernel="numpy"`' in docs
    with pytest.raises(ValueError, match="kernel"):
        tridisperse(96, 3, kernel="cuda")
    assert kernels.resolve("numpy") == "numpy"
    assert kernels.resolve("auto") == ("numba" if kernels.HAVE_NUMBA else "numpy")
    monkeypatch.setattr(kernels, "HAVE_NUMBA", False)  # as without the optional dependency
    assert kernels.resolve("auto") == "numpy"
    with pytest.raises(ValueError, match="numba"):
        tridisperse(96, 3, kernel="numba")


def test_size_distribution_is_the_conventions_one():
    # one source of truth for Section 4.2's sizes, as docs/conventions.md states them
    from pathlib import Path

    from grainmech.runtime.packing import TRIDISPERSE_FRACTIONS, TRIDISPERSE_RADII

    text = (Path(__file__).resolve().parents[1] / "docs" / "conventions.md").read_text()
    assert "52 % radius 19 um, 26 % 22 um, 22 % 28 um" in text
    assert TRIDISPERSE_RADII == (0.019, 0.022, 0.028)  # mm
    assert TRIDISPERSE_FRACTIONS == (0.52, 0.26, 0.22)


def test_a_finish_that_leaves_the_overlap_window_goes_back_to_the_pressure_stage(monkeypatch):
    """The fixed-cell finish can settle into a network of another overlap (contacts open while it
    searches without the pressure; ``spheres(500, 2, kernel="numba")`` ended at 4.6e-5 for a target
    of 1e-4): the protocol then runs the pressure stage again from there and finishes anew, at most
    ``FINISH_ROUNDS`` times.  The drift is simulated by reporting the first finish's overlap as a
    third of the true one; the packing that comes out is then checked by the brute-force balance."""
    import dataclasses

    from grainmech.runtime.packing import jammed

    real_finish, real_pressure = jammed.finish_in_box, jammed.relax_pressure
    calls = []

    def finish(*args, **kwargs):
        x, st, ok = real_finish(*args, **kwargs)
        calls.append("finish")
        if calls.count("finish") == 1:
            st = dataclasses.replace(st, overlap=st.overlap / 3)
        return x, st, ok

    def pressure(*args, **kwargs):
        calls.append("pressure")
        return real_pressure(*args, **kwargs)

    monkeypatch.setattr(jammed, "finish_in_box", finish)
    monkeypatch.setattr(jammed, "relax_pressure", pressure)
    a = tridisperse(96, 3)
    first = calls.index("finish")
    assert "pressure" in calls[first + 1:] and calls.count("finish") == 2 and calls[-1] == "finish"
    touch, delta, F = _brute_force_network(a)
    assert np.hypot(F[:, 0], F[:, 1]).max() / np.maximum(delta[touch], 0).mean() < 2 * TOL
    mean_overlap = np.mean(delta[touch] / np.add.outer(a.radii, a.radii)[touch])
    assert abs(np.log(mean_overlap / 1e-4)) < np.log(1.5)

    # a finish that always drifts: refused after FINISH_ROUNDS rounds, by name
    def drifting(*args, **kwargs):
        x, st, ok = real_finish(*args, **kwargs)
        return x, dataclasses.replace(st, overlap=st.overlap / 3), ok

    monkeypatch.setattr(jammed, "finish_in_box", drifting)
    with pytest.raises(RuntimeError, match=f"not within 1.5x of 0.0001 after {jammed.FINISH_ROUNDS} rounds"):
        tridisperse(96, 3)


@pytest.mark.slow
def test_spheres_whose_finish_drifted_are_packed():
    """``spheres(500, 2, kernel="numba")``: the finish ended at overlap 4.6e-5 (target 1e-4) before the
    protocol went back to the pressure stage; now a jammed packing in the window."""
    pytest.importorskip("numba")
    from grainmech.runtime.packing import spheres

    rep = packing_diagnostics(spheres(500, 2, kernel="numba"))
    assert abs(np.log(rep.mean_overlap / 1e-4)) < np.log(1.5)
    assert rep.max_residual < 2e-6 and rep.excess_contacts >= 1
