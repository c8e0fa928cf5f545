"""The consistent long-wave closed form (derive/longwave.py -> generated/longwave_2d.py) and its evaluation
at a measured fabric (runtime/mechanics/longwave_closed_form.py).

References, each independent of the closed form: sympy.series of the closed-form dispersion of the 1-D
chain and of the hexagonal lattice (with and without grain rotations, the Bloch matrices written out
by hand below), direct sums over an assembly's contacts, the tool's exact perturbation of the Bloch
matrix (runtime/mechanics/longwave.py, which never averages over directions), and the hand derivation
``1/4 - 1/3 = -1/12`` that relates the consistent tensor to eq. (31a).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from grainmech.generated import fourier_2d
from grainmech.generated import longwave_2d as L
from grainmech.runtime.assembly import hexagonal, paper_assembly
from grainmech.runtime.mechanics.contacts import find_contacts
from grainmech.runtime.mechanics.longwave import long_wave
from grainmech.runtime.mechanics.longwave_closed_form import A_consistent, closed_form_wave, measured_fabric
from grainmech.runtime.packing import tridisperse

KN, KS = 17.5, 8.75
#: Round-off bound of the generated closed forms against exact sympy numbers: each entry is a sum of
#: a few dozen products of O(1) numbers, so its relative error is a few 1e-16; 1e-12 leaves 1e3 margin.
RTOL_CF = 1e-12
#: The tool's expansion solves with the factorisation of the periodic system (condition number of the
#: stiffness of a few 1e2 on these cells): its relative round-off is below 1e-13; 1e-10 is the bound.
RTOL_TOOL = 1e-10
ANGLES = np.array([0.0, np.pi / 2, 0.3, 1.1, 2.5])
HARMONIC_KEYS = ("a2", "b2", "a4", "b4", "a6", "b6")


def _concentrated(t0: float) -> dict:
    """Harmonics of all contacts along +-(cos t0, sin t0): a_m = 2 cos(m t0), b_m = 2 sin(m t0) (eq. 17a)."""
    return {f"{ab}{m}": 2.0 * (np.cos(m * t0) if ab == "a" else np.sin(m * t0)) for m in (2, 4, 6) for ab in "ab"}


@pytest.mark.parametrize("t0", [0.0, 0.4])
def test_chain_gives_minus_K_a3_over_12_for_normal_and_tangential_springs(t0):
    # 1-D chain, spacing a, springs K per bond, cell a x 1 mm: rho omega^2 = (2K/a)(1 - cos qa); its
    # series (sympy) is K a q^2 - K a^3 q^4/12.  A density concentrated on the chain's direction is
    # the chain as a 2-D fabric: l = a, N_p = 1/a; the normal branch sees k_n, the transverse one k_s.
    q, a, K = sp.symbols("q a K", positive=True)
    ser = sp.series(2 * K / a * (1 - sp.cos(q * a)), q, 0, 6).removeO()
    c_ref, d_ref = ser.coeff(q, 2), ser.coeff(q, 4)
    assert sp.simplify(d_ref + K * a**3 / 12) == 0
    av, kn, ks = 1.3, 17.5, 3.0
    h = _concentrated(t0)
    n = np.array([np.cos(t0), np.sin(t0)])
    s = np.array([-np.sin(t0), np.cos(t0)])
    Gam = L.christoffel_affine(kn, ks, 0.0, av, 1 / av, n[0], n[1], **h)
    Lam = L.lambda_consistent(kn, ks, 0.0, av, 1 / av, n[0], n[1], **h)
    for pol, k in ((n, kn), (s, ks)):
        sub = {a: av, K: k}
        assert pol @ Gam @ pol == pytest.approx(float(c_ref.subs(sub)), rel=RTOL_CF)
        assert pol @ Lam @ pol == pytest.approx(float(d_ref.subs(sub)), rel=RTOL_CF)
    assert n @ Lam @ s == pytest.approx(0.0, abs=RTOL_CF * kn)


def _hex_bloch_series(d, kn, ks, kns, G, rotations):
    """The hexagonal lattice's Bloch matrix per unit area, written out by hand, as sympy: one grain per
    primitive cell (area sqrt3/2 d^2), bonds l_b = d (cos t_b, sin t_b), t_b = 0, 60, 120 deg; with
    rotations the DOFs (U1, U2, w) and delta_b = U (e^{i th} - 1) - (d/2) w (1 + e^{i th}) s_b."""
    eps, k1, k2 = sp.symbols("eps k1 k2", real=True)
    area = sp.sqrt(3) / 2 * d**2
    H = sp.zeros(3 if rotations else 2)
    for tb in (0, sp.pi / 3, 2 * sp.pi / 3):
        nb = sp.Matrix([sp.cos(tb), sp.sin(tb)])
        sb = sp.Matrix([-sp.sin(tb), sp.cos(tb)])
        Kb = kn * nb * nb.T + ks * sb * sb.T + kns * (nb * sb.T + sb * nb.T)
        th = eps * d * (k1 * nb[0] + k2 * nb[1])
        H[:2, :2] += 2 * (1 - sp.cos(th)) * Kb
        if rotations:
            Ks = Kb * sb
            for i in range(2):
                H[i, 2] += sp.I * d * sp.sin(th) * Ks[i]
                H[2, i] += -sp.I * d * sp.sin(th) * Ks[i]
            H[2, 2] += d**2 / 2 * (1 + sp.cos(th)) * (sb.T * Kb * sb)[0, 0] + 2 * G * (1 - sp.cos(th))
    return H / area, eps, k1, k2


def _hex_harmonics():
    return {**{k: 0.0 for k in HARMONIC_KEYS}, "a6": 2.0}   # 3 bond directions 60 deg apart: only cos 6t survives


def test_hexagonal_central_springs_k2_and_k4_matrices_equal_the_series_of_the_bloch_closed_form():
    # m omega^2 = eig sum_b 2 k_n (1 - cos k.l_b) n_b n_b (per unit area), expanded by sympy to eps^4
    d = sp.Rational(13, 10)
    H, eps, k1, k2 = _hex_bloch_series(d, sp.Rational(35, 2), 0, 0, 0, rotations=False)
    ser = H.applyfunc(lambda e: sp.series(e, eps, 0, 6).removeO())
    H2 = ser.applyfunc(lambda e: e.coeff(eps, 2))
    H4 = ser.applyfunc(lambda e: e.coeff(eps, 4))
    dv = float(d)
    N_p = 3 / (np.sqrt(3) / 2 * dv**2)
    h = _hex_harmonics()
    for t in ANGLES:
        sub = {k1: np.cos(t), k2: np.sin(t)}
        ref2 = np.array(H2.subs(sub).evalf(30).tolist(), dtype=float)
        ref4 = np.array(H4.subs(sub).evalf(30).tolist(), dtype=float)
        got2 = L.christoffel_affine(KN, 0.0, 0.0, dv, N_p, np.cos(t), np.sin(t), **h)
        got4 = L.lambda_consistent(KN, 0.0, 0.0, dv, N_p, np.cos(t), np.sin(t), **h)
        np.testing.assert_allclose(got2, ref2, rtol=0, atol=RTOL_CF * np.abs(ref2).max())
        np.testing.assert_allclose(got4, ref4, rtol=0, atol=RTOL_CF * np.abs(ref4).max())
        # the hexagon's sixth moments are not isotropic: the isotropic density misses a6 = 2 at k^4 (not at k^2)
        iso4 = L.lambda_consistent(KN, 0.0, 0.0, dv, N_p, np.cos(t), np.sin(t))
        assert np.abs(iso4 - ref4).max() > 1e-3 * np.abs(ref4).max()
        iso2 = L.christoffel_affine(KN, 0.0, 0.0, dv, N_p, np.cos(t), np.sin(t))
        np.testing.assert_allclose(iso2, ref2, rtol=0, atol=RTOL_CF * np.abs(ref2).max())


def _branch_series(H, eps, direction, rho=1):
    """Exact c_b, d_b of det(H(eps) - lambda M) = 0 with lambda = x2 eps^2 + x4 eps^4 (rho = 1, rotational
    inertia rho d^2/8 for disks of radius d/2): the eps^4 coefficient fixes x2, the eps^6 one x4."""
    k1, k2 = sorted((s for s in H.free_symbols if s.name in ("k1", "k2")), key=lambda s: s.name)
    Hd = H.subs({k1: direction[0], k2: direction[1]})
    x2, x4 = sp.symbols("x2 x4")
    lam = x2 * eps**2 + x4 * eps**4
    n = Hd.shape[0]
    M = sp.diag(*([rho, rho] + ([rho * D2 / 8] if n == 3 else [])))
    p = sp.expand(sp.series((Hd - lam * M).det(method="berkowitz"), eps, 0, 7 if n == 3 else 7).removeO())
    lead = 4
    out = []
    for r in sp.solve(sp.expand(p.coeff(eps, lead)), x2):
        x4v = sp.solve(sp.expand(p.coeff(eps, lead + 2).subs(x2, r)), x4)[0]
        out.append((float(r), float(x4v)))
    return sorted(out)


D2 = sp.Rational(1)   # d^2 of the rotating hexagonal lattice below (d = 1 mm)


@pytest.mark.parametrize("kns, G", [(0.0, 0.0), (2.0, 1.5)])
@pytest.mark.parametrize("angle", [0.0, np.pi / 2])
def test_hexagonal_with_rotating_grains_matches_the_series_of_its_3x3_bloch_matrix(angle, kns, G):
    # with k_s > 0 the grains rotate: (U1, U2, w) Bloch matrix written out by hand, its acoustic branches
    # expanded exactly by sympy (characteristic polynomial, lambda = x2 eps^2 + x4 eps^4)
    H, eps, k1, k2 = _hex_bloch_series(sp.Integer(1), sp.Rational(35, 2), sp.Rational(35, 4),
                                       sp.nsimplify(kns), sp.nsimplify(G), rotations=True)
    direction = (sp.Integer(1), sp.Integer(0)) if angle == 0.0 else (sp.Integer(0), sp.Integer(1))
    ref = _branch_series(H, eps, direction)
    N_p = 3 / (np.sqrt(3) / 2)
    n = np.array([[np.cos(angle), np.sin(angle)]])
    args = (KN, KS, kns, G, 1.0, N_p, n[:, 0], n[:, 1])
    h = _hex_harmonics()
    c, P = np.linalg.eigh(L.christoffel_rotating(*args, **h))
    dd = (np.einsum("mkb,mkl,mlb->mb", P, L.lambda_rotating(*args, **h), P)
          - c * np.einsum("mkb,mkl,mlb->mb", P, L.inertia_rotating(*args, **h), P))
    for b in range(2):
        assert c[0, b] == pytest.approx(ref[b][0], rel=RTOL_CF)
        assert dd[0, b] == pytest.approx(ref[b][1], rel=RTOL_CF, abs=RTOL_CF * abs(ref[1][1]))


def test_consistent_tensor_is_A_g_plus_coupling_and_minus_one_third_of_eq_31a():
    # hand derivation (derive/longwave.py): |delta_2|^2 + 2 Re(delta_1^* delta_3) = theta^4 (1/4 - 1/3),
    # so A^c = A^g + A^x with A^x = -(4/3) A^g, A^c = -(1/3) A^g; eq. (31a)'s A^g from fourier_2d
    rng = np.random.default_rng(7)
    for _ in range(3):
        h = dict(zip(HARMONIC_KEYS, 0.3 * rng.standard_normal(6)))
        kn, ks, kns, l, N_p = 17.5, 8.75, 1.2, 1.3, 0.8
        Ag = fourier_2d.A_g(kn, ks, kns, l, N_p, **h)
        Ac = L.A_consistent(kn, ks, kns, l, N_p, **h)
        Ax = L.A_coupling(kn, ks, kns, l, N_p, **h)
        tol = RTOL_CF * np.abs(Ag).max()
        np.testing.assert_allclose(Ac, -Ag / 3, rtol=0, atol=tol)
        np.testing.assert_allclose(Ac, Ag + Ax, rtol=0, atol=tol)
        # Lambda_il(n) = A^c_ijklmn n_j n_k n_m n_n, and eq. (31a)'s Lambda^g = -3 Lambda^c
        T = L.A_consistent_tensor(kn, ks, kns, l, N_p, **h)
        n = np.array([np.cos(0.7), np.sin(0.7)])
        Lam = L.lambda_consistent(kn, ks, kns, l, N_p, n[0], n[1], **h)
        np.testing.assert_allclose(np.einsum("ijklmn,j,k,m,n->il", T, n, n, n, n), Lam, rtol=0, atol=tol)
        np.testing.assert_allclose(L.lambda_eq31a(kn, ks, kns, l, N_p, n[0], n[1], **h), -3 * Lam, rtol=0, atol=tol)


def _tool(asm, **k):
    lw = long_wave(asm, **k)
    return lw.coefficients(ANGLES)


def test_hexagonal_lattice_central_springs_equals_the_tools_exact_perturbation():
    # k_s = 0: the discrete model drops the rotations; the lattice has no internal relaxation (one grain per
    # primitive cell), so the translational closed form at the measured fabric is its exact c and d
    asm = hexagonal(4, 4)
    c, d = _tool(asm, k_n=KN, k_s=0.0)
    cf = closed_form_wave(measured_fabric(asm), ANGLES, k_n=KN, k_s=0.0)
    assert not cf.rotations
    np.testing.assert_allclose(cf.c, c, rtol=RTOL_TOOL)
    np.testing.assert_allclose(cf.d, d, rtol=RTOL_TOOL)
    assert np.all(cf.d < 0) and np.all(cf.d_eq31a > 0)   # the lattice softens; eq. (31a) stiffens
    np.testing.assert_allclose(cf.d_eq31a, -3 * cf.d, rtol=RTOL_CF)


@pytest.mark.parametrize("kns, G", [(0.0, 0.0), (2.0, 1.5)])
def test_assembly_A_with_rotating_grains_equals_the_tools_exact_perturbation(kns, G):
    # k_s > 0: the grains rotate.  The rotating closed form (rotations eliminated exactly) is A's exact
    # c and d; the translational form is not: its c_T resists the rigid rotation (full-index C of eq. 29)
    asm = paper_assembly("A")
    c, d = _tool(asm, k_n=KN, k_s=KS, k_ns=kns, G=G)
    fab = measured_fabric(asm)
    cf = closed_form_wave(fab, ANGLES, k_n=KN, k_s=KS, k_ns=kns, G=G)
    assert cf.rotations
    np.testing.assert_allclose(cf.c, c, rtol=RTOL_TOOL)
    np.testing.assert_allclose(cf.d, d, rtol=RTOL_TOOL, atol=RTOL_TOOL * np.abs(d).max())
    tr = closed_form_wave(fab, ANGLES, k_n=KN, k_s=KS, k_ns=kns, G=G, rotations=False)
    assert np.all(tr.c[:, 0] > 1.5 * c[:, 0])          # 18.9 against 11.4 GPa for k_ns = 0
    assert np.abs(tr.d - d).max() > 0.1 * np.abs(d).max()


def _affine_sums(asm, n):
    """Direct sums over the contacts: (1/V) sum_c (n.l)^2 K_c and -(1/12 V) sum_c (n.l)^4 K_c, the k^2 and k^4
    terms of the affine Bloch matrix (1/V) sum_c 2 (1 - cos k.l_c) K_c (no directional average)."""
    con = find_contacts(asm.centres, asm.radii, asm.cell)
    ln = con.l @ n
    nn = np.einsum("ci,cj->cij", con.normal, con.normal)
    ss = np.einsum("ci,cj->cij", con.tangent, con.tangent)
    K = KN * nn + KS * ss
    return (np.einsum("c,cij->ij", ln**2, K) / asm.volume, -np.einsum("c,cij->ij", ln**4, K) / (12 * asm.volume))


@pytest.mark.parametrize("which", ["B", "packing"])
def test_translational_form_is_the_affine_expansion_of_any_assembly_and_disorder_moves_the_exact_d(which):
    # where they must agree: at the measured fabric the translational closed form is the k^2, k^4 term of
    # the affine Bloch matrix of any assembly exactly (the directional averages of degree <= 6 are exact
    # sums).  Where they differ: B (a non-Bravais cell) and a packing relax non-affinely, so the tool's
    # exact c and d differ from every directional average.
    asm = paper_assembly("B") if which == "B" else tridisperse(32, 5, overlap=1e-2)
    fab = measured_fabric(asm)
    cf = closed_form_wave(fab, ANGLES, k_n=KN, k_s=KS, rotations=False)
    if which == "B":   # the packing has no rattler-free guarantee beyond the fabric's own removal
        for t, c_cf, P in zip(ANGLES, cf.c, cf.polarisation):
            n = np.array([np.cos(t), np.sin(t)])
            H2, H4 = _affine_sums(asm, n)
            np.testing.assert_allclose(P.T @ H2 @ P, np.diag(c_cf), rtol=0, atol=RTOL_CF * np.abs(H2).max())
            H4_cf = L.lambda_consistent(KN, KS, 0.0, 1.0, fab.l4N_p, n[0], n[1], **fab.harmonics_l4)
            np.testing.assert_allclose(H4_cf, H4, rtol=0, atol=RTOL_CF * np.abs(H4).max())
    c, d = _tool(asm, k_n=KN, k_s=KS)
    rot = closed_form_wave(fab, ANGLES, k_n=KN, k_s=KS)
    assert np.abs(rot.c - c).max() > 0.05 * np.abs(c).max()
    assert np.abs(rot.d - d).max() > 0.1 * np.abs(d).max()


def test_A_consistent_at_the_measured_fabric_is_minus_a_third_of_eq_31a_and_refusals():
    fab = measured_fabric(paper_assembly("C"))
    Ag = fourier_2d.A_g(KN, KS, 0.0, 1.0, fab.l4N_p, **fab.harmonics_l4)   # eq. (31a) as the report evaluates it
    np.testing.assert_allclose(A_consistent(fab, k_n=KN, k_s=KS), -Ag / 3, rtol=0, atol=RTOL_CF * np.abs(Ag).max())
    with pytest.raises(ValueError, match="k_s > 0"):
        closed_form_wave(fab, ANGLES, k_n=KN, k_s=0.0, rotations=True)
    with pytest.raises(ValueError, match="rotations"):
        closed_form_wave(fab, ANGLES, k_n=KN, k_s=KS, rotations="yes")
    with pytest.raises(ValueError, match="has no direction"):
        closed_form_wave(fab, np.zeros((1, 2)), k_n=KN, k_s=KS)


def test_the_docs_table_script_records_the_exact_d_where_the_closed_form_is_exact(tmp_path):
    # tools/longwave_closed_form.py writes docs/bench/longwave_closed_form.json; checked against the hand
    # derivation (eq. 31a = -3 x the translational consistent d: 1/4 against -1/12) and, on the hexagonal
    # lattice and A, against its own exact column, where the closed form must agree
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / "longwave_closed_form.py"
    spec = importlib.util.spec_from_file_location("longwave_closed_form_tool", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    out = tmp_path / "lw.json"
    assert tool.main(["--out", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert {r["assembly"] for r in rows} == {"hexagonal, K_s = 0", "A", "B", "C", "tridisperse 288"}
    for r in rows:
        assert r["d_eq31a"] == pytest.approx(-3 * r["d_consistent_translating"], rel=RTOL_CF)
        if r["assembly"] in ("hexagonal, K_s = 0", "A"):
            best = r["d_consistent_rotating"] if r["k_s"] > 0 else r["d_consistent_translating"]
            assert best == pytest.approx(r["d_exact"], rel=RTOL_TOOL)
            assert r["c_closed_form"] == pytest.approx(r["c_exact"], rel=RTOL_TOOL)
