"""Exact long-wave expansion (runtime.mechanics.longwave) against a high-precision fit of exact branches.

Reference: the Bloch matrix built in mpmath (32 digits) contact by contact from the conventions'
kinematics, its two lowest eigenvalues (``mpmath.eighe``) at four small ``|k|`` along a direction,
and the polynomial ``lambda/k^2 = p0 + p1 k^2 + p2 k^4 + p3 k^6`` through them (exact
interpolation, truncation ~k^8): ``c = rho_bar p0``, ``d = rho_bar p1``.  Independent of the
perturbation code (no reduced resolvent, no factorisation, no polynomial bookkeeping).
"""

import mpmath as mp
import numpy as np
import pytest

from grainmech.runtime.assembly import paper_assembly
from grainmech.runtime.mechanics.dispersion import bloch_system, dispersion
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.mechanics.longwave import long_wave
from grainmech.runtime.packing import tridisperse
from grainmech.derive import notation

KN, KS = 17.5, 8.75


def mp_lowest_two(bs, k):
    """The two lowest eigenvalues of M^-1/2 K(k) M^-1/2 in mpmath (k an mp 2-vector)."""
    s = bs.system
    nd = bs.n_dofs
    pos = {int(g): i for i, g in enumerate(s.dofs)}
    K = mp.zeros(nd, nd)
    c = s.contacts
    for j in range(c.n_contacts):
        a, b = int(c.a[j]), int(c.b[j])
        l = [mp.mpf(float(x)) for x in c.l[j]]
        L = mp.sqrt(l[0] ** 2 + l[1] ** 2)
        n = [l[0] / L, l[1] / L]
        t = [-n[1], n[0]]
        ph = mp.expj(k[0] * l[0] + k[1] * l[1])
        rows = [dict(), dict(), dict()]

        def put(r, g, comp, v):
            if 3 * g + comp in pos:
                i = pos[3 * g + comp]
                rows[r][i] = rows[r].get(i, 0) + v
        for comp in (0, 1):
            put(0, a, comp, -n[comp]); put(0, b, comp, n[comp] * ph)
            put(1, a, comp, -t[comp]); put(1, b, comp, t[comp] * ph)
        put(1, a, 2, -mp.mpf(float(s.radii[a]))); put(1, b, 2, -mp.mpf(float(s.radii[b])) * ph)
        put(2, a, 2, mp.mpf(-1)); put(2, b, 2, ph)
        D = [[KN, s.stiffness.k_ns[j], 0], [s.stiffness.k_ns[j], s.stiffness.k_s[j], 0], [0, 0, s.stiffness.G[j]]]
        for r1 in range(3):
            for r2 in range(3):
                if D[r1][r2] == 0:
                    continue
                dv = mp.mpf(float(D[r1][r2]))
                for i, u in rows[r1].items():
                    for jj, v in rows[r2].items():
                        K[i, jj] += mp.conj(u) * dv * v
    m = [mp.mpf(float(x)) for x in bs.mass]
    for i in range(nd):
        for jj in range(nd):
            K[i, jj] /= mp.sqrt(m[i] * m[jj])
    E = mp.eighe(K, eigvals_only=True)
    return sorted(E)[:2]


def mp_coefficients(bs, theta, d):
    mp.mp.dps = 32
    n = [mp.cos(mp.mpf(theta)), mp.sin(mp.mpf(theta))]
    eps = [mp.mpf(j) * mp.mpf("1e-3") / mp.mpf(d) for j in (1, 2, 3, 4)]
    lam = [mp_lowest_two(bs, [e * n[0], e * n[1]]) for e in eps]
    rho_bar = mp.mpf(float(bs.mean_density))
    out = []
    for br in range(2):
        A = mp.matrix([[e ** (2 * p) for p in range(4)] for e in eps])
        y = mp.matrix([lam[i][br] / eps[i] ** 2 for i in range(4)])
        p = mp.lu_solve(A, y)
        out.append((float(rho_bar * p[0]), float(rho_bar * p[1])))
    return np.array(out)


@pytest.mark.parametrize("name, thetas", [("B", (0.9,)), pytest.param("C", (0.0, 0.9), marks=pytest.mark.slow)])
def test_expansion_matches_mpmath_fit_on_paper_assemblies(name, thetas):
    asm = paper_assembly(name)
    bs = bloch_system(asm, k_n=KN, k_s=KS, G=0.01)
    lw = long_wave(None, k_n=KN, k_s=KS, bloch=bs)
    for theta in thetas:
        ref = mp_coefficients(bs, theta, 1.0)
        c, d = lw.coefficients(np.array([theta]))
        np.testing.assert_allclose(c[0], ref[:, 0], rtol=1e-10)
        np.testing.assert_allclose(d[0], ref[:, 1], rtol=1e-6, atol=1e-8 * np.abs(ref[:, 1]).max())


@pytest.mark.slow
def test_expansion_matches_mpmath_fit_on_a_packing_with_coupling():
    """A packing (no symmetry: H_3 != 0, the k^3 coupling enters d at second order) with K_ns."""
    asm = tridisperse(32, 5, overlap=1e-2)
    bs = bloch_system(asm, k_n=KN, k_s=KS, k_ns=3.0)
    lw = long_wave(None, k_n=KN, k_s=KS, bloch=bs)
    assert max(np.abs(v).max() for v in lw.H3.values()) > 1e-6
    theta = 0.4
    ref = mp_coefficients(bs, theta, 2 * asm.radii.mean())
    c, d = lw.coefficients(np.array([theta]))
    np.testing.assert_allclose(c[0], ref[:, 0], rtol=1e-10)
    np.testing.assert_allclose(d[0], ref[:, 1], rtol=1e-6, atol=1e-8 * np.abs(ref[:, 1]).max())


def test_monatomic_chain_limit_of_hexagonal_lattice_central_springs():
    """Central springs on the hexagonal lattice: no fluctuation (every grain a centre of symmetry), so
    d(n) is the k^4 term of 2 k_n (1 - cos k.l) = k_n (k.l)^2 - k_n (k.l)^4/12: per unit area
    Lambda(n) = -(k_n/12) sum_b (n.l_b)^4 n_b n_b / A_grain, A_grain = sqrt3/2 d^2."""
    asm = paper_assembly("A")
    lw = long_wave(asm, k_n=KN, k_s=0.0)
    for theta in (0.0, 0.3, 1.0):
        n = np.array([np.cos(theta), np.sin(theta)])
        G2 = np.zeros((2, 2))
        L4 = np.zeros((2, 2))
        for t in (0.0, np.pi / 3, 2 * np.pi / 3):
            b = np.array([np.cos(t), np.sin(t)])
            G2 += KN * (n @ b) ** 2 * np.outer(b, b)
            L4 += -KN / 12 * (n @ b) ** 4 * np.outer(b, b)
        area = np.sqrt(3) / 2
        h, a = np.linalg.eigh(G2 / area)
        c, d = lw.coefficients(np.array([theta]))
        np.testing.assert_allclose(c[0], h, rtol=1e-12)
        np.testing.assert_allclose(d[0], [a[:, i] @ (L4 / area) @ a[:, i] for i in range(2)], rtol=1e-10)


def test_christoffel_of_expansion_is_periodic_C_M_on_B():
    asm = paper_assembly("B")
    lw = long_wave(asm, k_n=KN, k_s=KS)
    C = notation.C_M_full(identify(asm, k_n=KN, k_s=KS, bc="periodic", tensors=("C_M",)).C_M)
    th = np.linspace(0, np.pi, 5)
    n = np.stack([np.cos(th), np.sin(th)], axis=1)
    np.testing.assert_allclose(lw.christoffel(th), np.einsum("ijkl,mj,ml->mik", C, n, n), atol=1e-12 * np.abs(C).max())


def test_zero_direction_is_an_error():
    lw = long_wave(paper_assembly("A"), k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match="direction"):
        lw.coefficients(np.array([[0.0, 0.0]]))


def test_d_with_its_k3_coupling_matches_a_double_precision_fit_of_exact_branches():
    """On a packing H_3 != 0 and the coupling is 0.15-0.6 % of d here: d against the k^2 coefficient of
    rho_bar omega^2 / k^2 = c + d k^2 + e k^4 fitted through the dense Bloch branches at k d = 0.01, 0.02,
    0.03 (exact solution of three equations; truncation O(k^6), rounding ~1e-6 relative on d)."""
    asm = tridisperse(32, 5, overlap=1e-2)
    bs = bloch_system(asm, k_n=KN, k_s=KS, k_ns=3.0)
    lw = long_wave(None, k_n=KN, k_s=KS, bloch=bs)
    theta = 0.4
    c, parts = lw.coefficient_parts(np.array([theta]))
    c, d = lw.coefficients(np.array([theta]))
    assert np.all(np.abs(parts["coupling"][0]) > 1e-3 * np.abs(d[0]))      # the coupling matters here
    # real solves (module docstring): 2 x 2 monomial columns for X_1, 3 x 2 for X_2, 3 x 2 for R_0 Y
    assert lw.diagnostics["n_real_solves"] == 4 + 6 + 6
    eps = np.array([0.01, 0.02, 0.03]) / (2 * asm.radii.mean())
    n = np.array([np.cos(theta), np.sin(theta)])
    omega = dispersion(None, eps[:, None] * n, k_n=KN, k_s=KS, n_branches=2, bloch=bs, method="dense").omega
    fit = np.linalg.solve(np.stack([np.ones(3), eps**2, eps**4], axis=1), bs.mean_density * omega**2 / eps[:, None]**2)
    np.testing.assert_allclose(c[0], fit[0], rtol=1e-8)
    np.testing.assert_allclose(d[0], fit[1], rtol=1e-4)


def test_long_wave_to_dict_gives_c_d_and_the_density_per_angle():
    import json

    asm = paper_assembly("B")
    lw = long_wave(asm, k_n=KN, k_s=KS)
    out = json.loads(json.dumps(lw.to_dict([0.0, 30.0])))
    assert set(out) == {"units", "angles_deg", "c", "d", "rho_bar", "diagnostics"}
    assert out["units"] == {"c": "GPa", "d": "kN (GPa mm^2)", "rho_bar": "kg/m^3"}
    assert out["angles_deg"] == [0.0, 30.0]
    # two angles are two directions (an array [2] of angles is not read as one vector)
    c, d = lw.coefficients(np.array([[1.0, 0.0], [np.sqrt(3) / 2, 0.5]]))
    assert np.shape(out["c"]) == (2, 2)
    np.testing.assert_allclose(out["c"], c, rtol=1e-13)
    np.testing.assert_allclose(out["d"], d, rtol=1e-12)
    # rho_bar = rho pi sum R^2 / area: 7 disks of R = 0.5 in the 2 x 2 sqrt 3 cell of B
    assert out["rho_bar"] == pytest.approx(2650.0 * np.pi * 0.25 * 7 / (4 * np.sqrt(3)), rel=1e-12)
    assert out["diagnostics"]["n_dofs"] == 21


def test_evaluate_a_polynomial_by_hand_and_the_empty_one_as_zeros():
    from grainmech.runtime.mechanics.longwave import evaluate

    n = np.array([[1.0, 0.0], [0.0, 1.0], [0.6, 0.8]])
    P = {(2, 0): np.eye(2), (1, 1): np.array([[0.0, 1.0], [1.0, 0.0]])}       # n1^2 I + n1 n2 (e1 e2 + e2 e1)
    want = np.array([np.eye(2) * a**2 + np.array([[0.0, 1.0], [1.0, 0.0]]) * a * b for a, b in n])
    np.testing.assert_allclose(evaluate(P, n), want, rtol=1e-15)
    z = evaluate({}, n)
    assert isinstance(z, np.ndarray) and z.shape == (3, 2, 2)
    np.testing.assert_array_equal(z, np.zeros((3, 2, 2)))


def test_directions_as_angles_vectors_or_a_scalar_and_their_refusals():
    lw = long_wave(paper_assembly("B"), k_n=KN, k_s=KS)
    t = np.arctan2(0.8, 0.6)
    c_angle, d_angle = lw.coefficients(np.array([t]))
    for n in (np.array([0.6, 0.8]), np.array([3.0, 4.0]), [[3, 4]]):          # one vector, any length
        c, d = lw.coefficients(n)
        assert c.shape == (1, 2)
        np.testing.assert_allclose(c, c_angle, rtol=1e-13)
        np.testing.assert_allclose(d, d_angle, rtol=1e-12)
    c3, _ = lw.coefficients(np.array([[1.0, 0.0], [0.0, 2.0], [0.6, 0.8]]))  # three vectors
    np.testing.assert_allclose(c3[2], c_angle[0], rtol=1e-13)
    np.testing.assert_allclose(c3[:2], lw.coefficients(np.array([0.0, np.pi / 2, 1.0]))[0][:2], rtol=1e-13)
    assert lw.coefficients(t)[0].shape == (1, 2)                               # a scalar angle
    with pytest.raises(ValueError, match=r"^directions must be angles \[m\] \(radians\) or vectors \[m, 2\], "
                                         r"got shape \[1, 3\]$"):
        lw.coefficients(np.array([[1.0, 0.0, 0.0]]))
    with pytest.raises(ValueError, match=r"^a zero \(or non-finite\) wave vector has no direction: the long-wave "
                                         r"expansion needs a direction n != 0$"):
        lw.coefficients(np.array([[0.6, 0.8], [0.0, 0.0]]))


def test_long_wave_refusals_density_and_timings():
    import time

    A = paper_assembly("A")
    with pytest.raises(ValueError, match=r"^long-wave expansion: K\(0\) has a uniform-rotation null mode \(rotations "
                                         r"carry stiffness but no contact has K_s > 0\); only the two translational "
                                         r"acoustic branches are expanded$"):
        long_wave(A, k_n=KN, k_s=0.0, G=0.05)
    with pytest.raises(ValueError, match="lapack"):
        long_wave(A, k_n=KN, k_s=KS, solver="lapack")
    before = time.perf_counter()
    lw = long_wave(A, k_n=KN, k_s=KS, rho=1000.0)
    elapsed = time.perf_counter() - before
    # rho_bar = rho pi R^2 / (sqrt 3 / 2 d^2) per disk of A, in kN s^2/mm^4 (1 kg/m^3 = 1e-15)
    assert lw.rho_bar == pytest.approx(1000.0e-15 * np.pi * 0.25 / (np.sqrt(3) / 2), rel=1e-13)
    diag = lw.diagnostics
    assert 0 < diag["setup_seconds"] <= diag["seconds"] <= elapsed and 0 <= diag["factor_seconds"] <= elapsed
    # every size by hand: hexagonal 2x2 (12 contacts, 4 disks x 3 DOFs) plus a rattler in a void
    from grainmech.runtime.assembly import Assembly, hexagonal

    h = hexagonal(2, 2)
    asm = Assembly(centres=np.vstack([h.centres, [[0.5, np.sqrt(3) / 6]]]), radii=np.append(h.radii, 0.05),
                   cell=h.cell)
    d = long_wave(asm, k_n=KN, k_s=KS, solver="splu").diagnostics
    assert set(d) == {"n_grains", "n_rattlers", "n_dofs", "n_contacts", "solver", "factor_seconds", "factor_reused",
                      "n_real_solves", "setup_seconds", "seconds", "rho_bar_kg_m3"}
    assert d["factor_reused"] is False                   # a system of its own: it factored K_ff itself
    assert (d["n_grains"], d["n_rattlers"], d["n_dofs"], d["n_contacts"], d["solver"]) == (5, 1, 12, 12, "splu")
    assert d["rho_bar_kg_m3"] == pytest.approx(2650.0 * np.pi * 0.25 * 4 / (2 * np.sqrt(3)), rel=1e-13)
    # hexagonal A is centrosymmetric: no k^3 coupling (round-off only), d finite also with K_s = K_n
    c, parts = long_wave(A, k_n=KN, k_s=KN).coefficient_parts(np.linspace(0, np.pi, 7))
    assert np.all(np.isfinite(parts["coupling"])) and np.abs(parts["coupling"]).max() < 1e-20 * np.abs(c).max()


def test_k_ns_and_G_reach_the_expansion_against_a_fit_of_exact_branches():
    # long_wave builds its own Bloch system from k_ns and G: c and d against the k^2 coefficients of the dense
    # branches of that assembly with those constants (fit as above, k d = 0.01 .. 0.03)
    asm = paper_assembly("B")
    lw = long_wave(asm, k_n=KN, k_s=KS, k_ns=2.0, G=0.05)
    bs = bloch_system(asm, k_n=KN, k_s=KS, k_ns=2.0, G=0.05)
    theta = 0.7
    c, d = lw.coefficients(np.array([theta]))
    eps = np.array([0.01, 0.02, 0.03])
    n = np.array([np.cos(theta), np.sin(theta)])
    omega = dispersion(None, eps[:, None] * n, k_n=KN, k_s=KS, n_branches=2, bloch=bs, method="dense").omega
    fit = np.linalg.solve(np.stack([np.ones(3), eps**2, eps**4], axis=1), bs.mean_density * omega**2 / eps[:, None]**2)
    np.testing.assert_allclose(c[0], fit[0], rtol=1e-8)
    np.testing.assert_allclose(d[0], fit[1], rtol=1e-4)


def test_R0_is_real_in_real_out_and_solves_only_the_columns_that_do_not_vanish():
    """``Expansion.R0`` against a dense ``R_0`` (the pseudo-inverse of ``K(0)`` between the projections that
    remove ``M E`` and the mass-weighted mean translation): a real block gives a real block, a complex one
    is solved as its real and imaginary parts, and a column (or part) that is zero costs no solve."""
    from grainmech.runtime.mechanics import experiments as ex
    from grainmech.runtime.mechanics.longwave import Expansion

    asm = tridisperse(32, 5, overlap=1e-2)
    bs = bloch_system(asm, k_n=KN, k_s=KS, k_ns=3.0, G=0.2)
    exp = ex.make_experiment(bs.system, "C_M", "periodic")
    x = Expansion(bs, ex.FactorCache(bs.system, "splu").get(exp), ~exp.prescribed)
    M = bs.mass
    Pr = np.eye(bs.n_dofs) - (M[:, None] * x.E) @ x.E.T / x.m
    R0 = Pr.T @ np.linalg.pinv(bs.K(np.zeros(2)).toarray().real) @ Pr
    r = np.random.default_rng(3).standard_normal((bs.n_dofs, 3))
    r[:, 1] = 0.0
    out = x.R0({(1, 0): r.copy()})[(1, 0)]
    assert out.dtype == np.float64 and x.n_solves == 2 and np.all(out[:, 1] == 0.0)
    np.testing.assert_allclose(out, R0 @ r, atol=1e-10 * np.abs(R0 @ r).max())
    c = np.stack([r[:, 0], 1j * r[:, 2], np.zeros(bs.n_dofs)], axis=1)
    outc = x.R0({(0, 0): c.copy()})[(0, 0)]
    assert np.iscomplexobj(outc) and x.n_solves == 2 + 2
    np.testing.assert_allclose(outc, R0 @ c, atol=1e-10 * np.abs(R0 @ c).max())
