"""The Cosserat continuum (derive/cosserat.py -> generated/cosserat_2d.py) and its identification from assemblies
(runtime/mechanics/cosserat.py), each against a reference written here from the equations.

References:
* the generated matrix against a numerical plane-wave substitution with complex fields (full-index C of
  ``grainmech.derive.notation``, ``omega`` and ``phi_,i`` written out), a different route from the symbolic Hessian;
* the hexagonal lattice: its 3x3 Bloch matrix written contact by contact for the primitive one-grain cell and
  expanded with ``sympy.series`` (orders k^0, k^1, k^2 of the condensed matrix, which for a Bravais lattice are those
  of the primitive cell), the hand values ``kappa = 2 sqrt3 K_s``, ``B = sqrt3 (G - K_s d^2/4)``, the closed-form
  affine C^M ``l^2 N_p (3 k_n + k_s, k_n - k_s, k_n + k_s)/8`` and the exact k = 0 rotational frequency;
* B and C: the condensation against a dense Schur complement at finite k with an explicit M-orthogonal complement,
  and the Cauchy limit ``C - F F^T / kappa`` against identify's periodic C^M;
* a 2 x 2 supercell (size objectivity) and the refusals.
"""

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from grainmech import strict_json
from grainmech.derive import notation
from grainmech.generated import cosserat_2d as gen
from grainmech.runtime.assembly import paper_assembly, tile
from grainmech.runtime.assembly.lattices import fcc
from grainmech.runtime.mechanics import cosserat as cs
from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system
from grainmech.runtime.mechanics.identify import identify

KN, KS, KNS = 17.5, 8.75, 2.0
G = 5.0            # kN mm, above K_s R^2 = 2.19 kN mm: a positive curvature stiffness on A, B and C
EPS = np.finfo(float).eps
rng = np.random.default_rng(25)


def spd(n, scale):
    X = rng.standard_normal((n, n))
    return scale * (X @ X.T / n + 0.3 * np.eye(n))


def plane_wave_matrix(C, F, kappa, B, k, rho, j):
    """Numerical substitution: ``u = a e^{ik.x}``, ``phi = b e^{ik.x}`` for unit complex amplitudes
    ``(a1, a2, b)``; ``u_i,j = i a_i k_j``, ``omega = (u2,1 - u1,2)/2``, ``r = omega - phi``, ``phi_,i = i k_i b``;
    the Hermitian energy ``e^H C e + 2 Re(r^* F:e) + kappa |r|^2 + phi_,^H B phi_,``; then ``b = i b'`` and
    ``M^-1/2 . M^-1/2`` with ``M = rho diag(1, 1, j)`` in kN s^2/mm^4."""
    Cf = notation.C_M_full(C)
    Ft = np.array([[F[0], F[2]], [F[2], F[1]]])
    e, r, g = [], [], []
    for p in range(3):
        z = np.zeros(3, dtype=complex)
        z[p] = 1.0
        gu = 1j * np.outer(z[:2], k)                      # u_i,j
        e.append(0.5 * (gu + gu.T))
        r.append(0.5 * (gu[1, 0] - gu[0, 1]) - z[2])
        g.append(1j * k * z[2])
    e, r, g = np.array(e), np.array(r), np.array(g)
    Fe = np.einsum("ij,pij->p", Ft, e)
    K = (np.einsum("pij,ijkl,qkl->pq", e.conj(), Cf, e) + np.outer(r.conj(), Fe) + np.outer(Fe.conj(), r)
         + kappa * np.outer(r.conj(), r) + np.einsum("pi,ij,qj->pq", g.conj(), B, g))
    T = np.diag([1, 1, 1j])
    K = T.conj().T @ K @ T
    s = 1 / np.sqrt(rho * KG_PER_M3 * np.array([1, 1, j]))
    return s[:, None] * K * s[None, :]


def test_generated_matrix_matches_numerical_plane_wave_substitution():
    for _ in range(4):
        E4 = spd(4, 10.0)
        C, F, kappa = E4[:3, :3], E4[:3, 3], E4[3, 3]
        B = spd(2, 0.5)
        k = rng.uniform(-3, 3, 2)
        rho, j = 2300.0, 0.07
        ref = plane_wave_matrix(C, F, kappa, B, k, rho, j)
        # entries are sums of a few products of O(1) numbers: a few ulps of the largest entry
        scale = np.abs(ref).max()
        assert np.abs(ref.imag).max() < 1e-14 * scale
        np.testing.assert_allclose(gen.cosserat(C, F, kappa, B, k, rho, j), ref.real, rtol=0, atol=1e-13 * scale)


def test_generated_wrapper_checks_and_broadcasts():
    C, F, B = spd(3, 10.0), rng.standard_normal(3), spd(2, 1.0)
    k = rng.uniform(-1, 1, (4, 2))
    out = gen.cosserat(C, F, 3.0, B, k, 2650.0, 0.1)
    assert out.shape == (4, 3, 3)
    np.testing.assert_array_equal(out[2], gen.cosserat(C, F, 3.0, B, k[2], 2650.0, 0.1))
    with pytest.raises(ValueError, match="F must have shape"):
        gen.cosserat(C, F[:2], 3.0, B, k, 2650.0, 0.1)
    with pytest.raises(ValueError, match="B must be finite"):
        gen.cosserat(C, F, 3.0, B * np.nan, k, 2650.0, 0.1)


def hexagonal_bloch_series(k_n, k_s, k_ns, G_, d=1.0):
    """Orders eps^0, eps^1, eps^2 of the primitive cell's 3x3 Bloch matrix at ``k = eps n`` (sympy), per area.

    One disk of radius d/2, contacts ``l = d (cos t, sin t)``, t = 0, 60, 120 deg; ``q = (n.delta, s.delta, theta)``
    with ``delta = U (e^{ik.l} - 1) - R W (1 + e^{ik.l}) s``, ``theta = W (e^{ik.l} - 1)``; ``K = sum B^H D B``.
    The phase is its Taylor polynomial ``1 + i x - x^2/2`` (``x = eps k.l``): exact for the orders up to eps^2."""
    eps, n1, n2 = sp.symbols("eps n1 n2", real=True)
    R = sp.Rational(1, 2) * d
    D = sp.Matrix([[k_n, k_ns, 0], [k_ns, k_s, 0], [0, 0, G_]])
    K = sp.zeros(3, 3)
    for t in (0, sp.pi / 3, 2 * sp.pi / 3):
        n = sp.Matrix([sp.cos(t), sp.sin(t)])
        s = sp.Matrix([-sp.sin(t), sp.cos(t)])
        x = eps * d * (n1 * n[0] + n2 * n[1])
        ph = 1 + sp.I * x - x**2 / 2
        Bc = sp.Matrix([[n[0] * (ph - 1), n[1] * (ph - 1), -R * (1 + ph) * (s.T * n)[0]],
                        [s[0] * (ph - 1), s[1] * (ph - 1), -R * (1 + ph)],
                        [0, 0, ph - 1]])
        K += Bc.H * D * Bc
    area = sp.sqrt(3) / 2 * d**2
    orders = []
    for p in range(3):
        Kp = K.applyfunc(lambda e: sp.expand(e).coeff(eps, p))
        orders.append(sp.lambdify((n1, n2), Kp / area, "numpy"))
    return orders


def test_hexagonal_lattice_constants_by_hand():
    c = cs.identify_cosserat(paper_assembly("A"), k_n=KN, k_s=KS, G=G)
    # hand values (d = 1 mm): l^2 N_p = sum_c |l|^2 / area = 3 / (sqrt3/2) = 2 sqrt3
    l2Np = 2 * np.sqrt(3)
    C_hand = l2Np / 8 * np.array([[3 * KN + KS, KN - KS, 0], [KN - KS, 3 * KN + KS, 0], [0, 0, KN + KS]])
    # the condensation's round-off: a few ulps of the largest entry per order, from a handful of sparse products
    tol = 1e3 * EPS
    np.testing.assert_allclose(c.kappa, 2 * np.sqrt(3) * KS, rtol=tol)
    np.testing.assert_allclose(c.B, np.sqrt(3) * (G - KS / 4) * np.eye(2), rtol=0, atol=tol * abs(c.kappa))
    np.testing.assert_allclose(c.C_M, C_hand, rtol=0, atol=tol * C_hand.max())
    np.testing.assert_allclose(c.F, 0.0, atol=tol * c.kappa)
    np.testing.assert_allclose(c.rho, 2650.0 * np.pi / 4 / (np.sqrt(3) / 2), rtol=tol)
    np.testing.assert_allclose(c.j, 0.5**2 / 2, rtol=tol)
    assert c.stable and c.determined == ("kappa", "B", "rho", "j") and c.fitted == ("F", "C_M")
    assert c.residual < tol


def test_hexagonal_orders_equal_the_primitive_cells_bloch_series_also_with_k_ns():
    """A (two grains per cell) with K_ns: the identified Cosserat K(k) equals the k^0, k^1, k^2 terms of the
    one-grain cell's Bloch matrix, entry by entry (complex form, b = i b' undone)."""
    c = cs.identify_cosserat(paper_assembly("A"), k_n=KN, k_s=KS, k_ns=KNS, G=G)
    series = hexagonal_bloch_series(sp.Rational(35, 2), sp.Rational(35, 4), 2, 5)
    T = np.diag([1, 1, 1j])
    theta = np.concatenate([c.C_M[np.triu_indices(3)], c.F, [c.kappa], [c.B[0, 0], c.B[0, 1], c.B[1, 1]]])
    for t in np.linspace(0.1, np.pi, 5):
        n = np.array([np.cos(t), np.sin(t)])
        parts = cs.stiffness_parts(theta, n[None])
        for p in range(3):
            ref = np.array(series[p](n[0], n[1]), dtype=complex)
            model = T @ parts[p][0] @ T.conj().T
            np.testing.assert_allclose(model, ref, rtol=0, atol=1e3 * EPS * np.abs(ref).max() + 1e-300)
    assert c.residual < 1e3 * EPS


def test_rotational_frequency_at_k_zero_equals_the_discrete_one():
    """omega_r^2 = kappa / (rho j) equals K(0)_ww / I of the 3x3 Bloch matrix: K_ww = sum_c K_s (2R)^2 = 3 K_s d^2
    per grain, I = m R^2 / 2, m = rho pi R^2 t."""
    c = cs.identify_cosserat(paper_assembly("A"), k_n=KN, k_s=KS, G=G)
    R, rho = 0.5, 2650.0
    m = rho * KG_PER_M3 * np.pi * R**2
    w2_hand = 3 * KS * 1.0 / (m * R**2 / 2)
    w, _ = cs.cosserat_omega(c, np.zeros((1, 2)))
    np.testing.assert_allclose(w[0, 2] ** 2, w2_hand, rtol=1e3 * EPS)
    np.testing.assert_allclose(w[0, :2], 0.0, atol=1e-6 * w[0, 2])


@pytest.mark.parametrize("name", ["A", "B", "C"])
def test_cauchy_limit_equals_the_periodic_C_M(name):
    asm = paper_assembly(name)
    c = cs.identify_cosserat(asm, k_n=KN, k_s=KS, k_ns=KNS, G=G)
    CM = identify(asm, bc="periodic", tensors=("C_M",), k_n=KN, k_s=KS, k_ns=KNS, G=G).C_M
    bs = bloch_system(asm, k_n=KN, k_s=KS, k_ns=KNS, G=G)
    free = np.ones(bs.n_dofs, dtype=bool)
    free[:2] = False                                     # one grain's translations pinned, as the factor
    cond = np.linalg.cond(bs.K(np.zeros(2)).real.toarray()[np.ix_(free, free)])
    # two solves with the pinned K_0 and a few products: 100 eps cond(K_0) relative to the largest entry
    np.testing.assert_allclose(c.cauchy, CM, rtol=0, atol=100 * EPS * cond * np.abs(CM).max())
    assert c.residual < 100 * EPS * cond


def test_condensation_is_the_schur_complement_to_second_order_on_B():
    """H(k) = E^H K V, V = E - Q (Q^H K Q)^-1 Q^H K E with an explicit M-orthogonal complement Q (dense), against
    H_0 + eps H_1 + eps^2 H_2: the difference falls at least as eps^3 (an error in H_1 or H_2 would leave eps or eps^2)."""
    bs = bloch_system(paper_assembly("B"), k_n=KN, k_s=KS, k_ns=KNS, G=G)
    cond = cs.condense(bs)
    E = cs.macro_fields(bs)
    Q = scipy.linalg.null_space((bs.mass[:, None] * E).T)
    n = np.array([np.cos(0.7), np.sin(0.7)])
    errs = []
    for eps in (0.04, 0.02):
        K = bs.K(eps * n).toarray()
        V = E - Q @ np.linalg.solve(Q.conj().T @ K @ Q, Q.conj().T @ K @ E)
        H = E.T @ K @ V
        Hexp = sum(eps**p * cond.at(p, n[None])[0] for p in range(3))
        errs.append(np.abs(H - Hexp).max() / np.abs(H).max())
    assert errs[1] < errs[0] / 6, errs      # order >= 2.6: the eps^3 (or eps^4) remainder
    assert errs[1] < 1e-3


def test_a_supercell_has_the_same_constants():
    asm = paper_assembly("A")
    c1 = cs.identify_cosserat(asm, k_n=KN, k_s=KS, k_ns=KNS, G=G)
    c2 = cs.identify_cosserat(tile(asm, 2, 2), k_n=KN, k_s=KS, k_ns=KNS, G=G)
    for name in ("C_M", "F", "kappa", "B", "rho", "j"):
        a, b = np.asarray(getattr(c1, name)), np.asarray(getattr(c2, name))
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * max(np.abs(c1.C_M).max(), 1.0), err_msg=name)


def test_refusals_name_what_is_wrong():
    A = paper_assembly("A")
    with pytest.raises(ValueError, match="2-D"):
        cs.identify_cosserat(fcc(1, 1, 1), k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match="no rotations"):
        cs.identify_cosserat(A, k_n=KN, k_s=0.0)
    with pytest.raises(ValueError, match="kappa = 0"):
        cs.identify_cosserat(A, k_n=KN, k_s=0.0, G=1.0)
    # G = 0: B = -sqrt3 K_s d^2 / 4 (the hand value above), refused by name
    with pytest.raises(ValueError, match="curvature stiffness B"):
        cs.identify_cosserat(A, k_n=KN, k_s=KS)
    c = cs.match_constants(cs.condense(bloch_system(A, k_n=KN, k_s=KS)))
    assert not c.stable
    np.testing.assert_allclose(c.B, -np.sqrt(3) * KS / 4 * np.eye(2), atol=1e3 * EPS * c.kappa)
    good = cs.identify_cosserat(A, k_n=KN, k_s=KS, G=G)
    from dataclasses import replace

    with pytest.raises(ValueError, match="inertia"):
        cs.cosserat_omega(replace(good, j=-0.1), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="energy"):
        cs.cosserat_omega(replace(good, kappa=-1.0), np.zeros((1, 2)))


def test_omega_ascending_modes_orthonormal_and_json_strict():
    c = cs.identify_cosserat(paper_assembly("B"), k_n=KN, k_s=KS, G=G)
    k = np.array([[0.3, 0.1], [1.0, -2.0], [0.0, 3.0]])
    w, V = cs.cosserat_omega(c, k)
    assert w.shape == (3, 3) and V.shape == (3, 3, 3) and np.all(np.diff(w, axis=1) >= 0)
    np.testing.assert_allclose(np.einsum("mab,mac->mbc", V, V), np.broadcast_to(np.eye(3), (3, 3, 3)), atol=1e-14)
    doc = strict_json.loads(strict_json.dumps(c.to_dict()))
    assert doc["stable"] is True and doc["units"]["B"] == "kN" and len(doc["C_M"]) == 3


def test_the_documented_validity_table_is_the_recorded_one():
    """docs/dispersion.md quotes docs/bench/cosserat.json (written by tools/cosserat_validity.py): every row of the
    recorded table stands in the page as it is."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    doc = strict_json.loads((root / "docs" / "bench" / "cosserat.json").read_text())
    page = (root / "docs" / "dispersion.md").read_text()
    rows = [r for r in doc["markdown"].splitlines()[2:]]
    assert len(rows) == 8 and all(r in page for r in rows)
    assert f"G = {doc['G']:g} kN mm" in page
