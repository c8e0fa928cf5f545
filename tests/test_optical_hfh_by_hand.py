"""The lowest optical branch by high-frequency homogenisation (runtime/mechanics/optical_hfh.py), against values
obtained apart from it: the triangular lattice's closed-form dispersion expanded by sympy at the point its
2-grain cell folds to k = 0, finite differences of the dense Bloch spectrum, and the split done by hand."""

import numpy as np
import pytest
import sympy as sp

from grainmech.runtime.assembly import hexagonal, paper_assembly
from grainmech.runtime.mechanics import optical_hfh as hfh
from grainmech.runtime.mechanics.dispersion import bloch_system, dispersion

KN, KS = 17.5, 8.75


def primitive_curvature():
    """``T / (K/m)`` [2, 2] of the lower branch of the triangular lattice (spacing 1 mm, central springs ``K``,
    bonds at 0, 60, 120 deg) at the M point ``Q = (0, 2 pi / sqrt 3)``, and its ``omega^2 / (K/m)`` there, by
    sympy: ``D(q) = sum_j 2 (1 - cos q.e_j) e_j e_j^T`` (K/m = 1); the lower eigenvalue of ``D(Q + t n)``,
    ``lam0 + a t + b t^2``, is the root of ``det(D - lam I)`` order by order in ``t`` (no square root to expand)."""
    t, a, b = sp.symbols("t a b", real=True)
    bonds = [sp.Matrix([sp.cos(x), sp.sin(x)]) for x in (0, sp.pi / 3, 2 * sp.pi / 3)]
    Q = sp.Matrix([0, 2 * sp.pi / sp.sqrt(3)])

    def lower(n):
        q = Q + t * sp.Matrix(n)
        D = sum((2 * (1 - sp.cos((q.T * e)[0])) * e * e.T for e in bonds), sp.zeros(2, 2))
        D = D.applyfunc(lambda x: sp.series(x, t, 0, 3).removeO())
        lam0 = min(sp.Matrix(D.subs(t, 0)).eigenvals())              # D(Q) = diag(2, 6)
        p = sp.expand((D - (lam0 + a * t + b * t ** 2) * sp.eye(2)).det())
        sol = sp.solve([p.coeff(t, 1), p.coeff(t, 2).subs(a, sp.solve(p.coeff(t, 1), a)[0])], [a, b], dict=True)
        return lam0, sp.nsimplify(sp.simplify(sol[0][b]))

    lam0, t11 = lower((1, 0))
    _, t22 = lower((0, 1))
    _, tdd = lower((1 / sp.sqrt(2), 1 / sp.sqrt(2)))        # n.T.n = (T11 + T22) / 2 + T12
    t12 = sp.simplify(tdd - (t11 + t22) / 2)
    return float(lam0), np.array([[float(t11), float(t12)], [float(t12), float(t22)]])


def test_the_triangular_lattices_folded_branch_has_the_curvature_of_its_closed_form():
    bs = bloch_system(hexagonal(1, 2), k_n=KN, k_s=0.0)      # central springs: translations only, 4 DOFs
    assert bs.n_dofs == 4 and np.allclose(bs.cell, [[1.0, 0.0], [0.0, np.sqrt(3)]], rtol=0, atol=1e-15)
    km = KN / bs.mass[0]
    lam0, T = primitive_curvature()
    cur = hfh.optical_expansion(bs)
    # the 2-grain cell's dense 4 x 4 eigen-decomposition: round-off a few ulps of the largest eigenvalue, 6 K/m
    assert cur.omega0 ** 2 / km == pytest.approx(lam0, rel=1e-12) and lam0 == pytest.approx(2.0, rel=1e-15)
    np.testing.assert_allclose(cur.T / km, T, rtol=0, atol=1e-11)
    np.testing.assert_allclose(np.linalg.eigvalsh(T), [-3 / 8, 7 / 8], rtol=0, atol=1e-14)   # sympy's exact values


def branch_by_differences(bs, n, omega0, h):
    """``n.T.n`` from the dense Bloch spectrum: the eigenvalue nearest ``omega0^2`` at ``k = h n`` and ``h n / 2``,
    ``(omega^2 - omega0^2) / k^2`` Richardson-extrapolated (error O(h^4) beside O(h^2))."""
    def f(s):
        w = dispersion(None, np.array([[s * n[0], s * n[1]]]), bloch=bs, n_branches=bs.n_dofs, k_n=KN, k_s=KS,
                       method="dense").omega[0]
        w2 = w[np.argmin(np.abs(w ** 2 - omega0 ** 2))] ** 2
        return (w2 - omega0 ** 2) / s ** 2

    return (4 * f(h / 2) - f(h)) / 3


@pytest.mark.parametrize("name, G", [("A", 4.375), ("B", 0.0), ("C", 4.375)])
def test_the_curvature_is_the_dense_spectrums_along_three_directions(name, G):
    bs = bloch_system(paper_assembly(name), k_n=KN, k_s=KS, G=G)
    cur = hfh.optical_expansion(bs)
    scale = np.max(np.abs(cur.T))
    for ang in (0.0, 50.0, 110.0):          # no symmetry direction of B or C: a sign error in T12 shows
        n = np.array([np.cos(np.deg2rad(ang)), np.sin(np.deg2rad(ang))])
        got = n @ cur.T @ n
        # h = 1e-2 /mm: Richardson leaves (h/k_zone)^4 ~ 1e-9 of the quartic term; round-off of the dense solve,
        # 1e-15 of the largest omega^2 (at most 100 omega0^2 here) over h^2 T: below 1e-6 of T
        assert got == pytest.approx(branch_by_differences(bs, n, cur.omega0, 1e-2), abs=1e-6 * scale)


def test_the_split_by_hand_and_the_stable_branch():
    plus, L = hfh.split_curvature(np.diag([2.0, -3.0]), 2.0)
    # a diagonal T: its eigen-decomposition is exact up to signs and order, the parts to an ulp or so
    np.testing.assert_allclose(plus, np.diag([2.0, 0.0]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(L, np.diag([0.0, 0.75]), rtol=0, atol=1e-15)
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s], [s, c]])
    plus, L = hfh.split_curvature(R @ np.diag([2.0, -3.0]) @ R.T, 2.0)
    # rotated: the parts rotate with T (round-off of a 2 x 2 eigen-decomposition, a few ulps of 3)
    np.testing.assert_allclose(plus, R @ np.diag([2.0, 0.0]) @ R.T, rtol=0, atol=1e-14)
    np.testing.assert_allclose(L, R @ np.diag([0.0, 0.75]) @ R.T, rtol=0, atol=1e-14)
    model = hfh.HFHOptical(omega0=2.0, W=R @ np.diag([2.0, -3.0]) @ R.T, W_plus=plus, L=L)
    n = np.array([c, s]), np.array([-s, c])
    # along the positive axis omega^2 = 4 + 2 k^2; along the negative one 4 / (1 + 0.75 k^2): by hand
    k = np.array([0.0, 0.5, 3.0, 1e3])
    np.testing.assert_allclose(model.omega(k[:, None] * n[0]) ** 2, 4 + 2 * k ** 2, rtol=1e-13)
    np.testing.assert_allclose(model.omega(k[:, None] * n[1]) ** 2, 4 / (1 + 0.75 * k ** 2), rtol=1e-13)
    assert model.stable and model.fitted == ()


def test_on_the_assemblies_the_model_is_stable_and_exact_to_order_k2():
    for name, G in (("A", 0.0), ("B", 4.375)):
        bs = bloch_system(paper_assembly(name), k_n=KN, k_s=KS, G=G)
        m = hfh.HFHOptical.from_bloch(bs)
        # PSD up to the round-off of the 2 x 2 split E diag E^T: a few ulps of the largest eigenvalue, on any
        # BLAS kernel (an exact zero eigenvalue comes out as +-1e-31 of a scale of 1)
        for P in (m.W_plus, m.L):
            ev = np.linalg.eigvalsh(P)
            assert np.all(ev >= -1e-14 * np.max(np.abs(ev)))
        assert m.g == 1
        np.testing.assert_allclose(m.W_plus - m.omega0 ** 2 * m.L, m.W, rtol=0, atol=1e-12 * np.max(np.abs(m.W)))
        ang = np.deg2rad(np.arange(0, 180, 7.0))
        n = np.column_stack([np.cos(ang), np.sin(ang)])
        assert np.all(np.isfinite(m.omega(1e4 * n))) and np.all(m.omega(1e4 * n) > 0)
        k = 1e-4        # (omega^2 - omega0^2) / k^2 = n.T.n + O(k^2 |T| |L|): 1e-8 relative here
        got = (m.omega(k * n) ** 2 - m.omega0 ** 2) / k ** 2
        np.testing.assert_allclose(got, np.einsum("mi,ij,mj->m", n, m.W, n), rtol=0, atol=1e-6 * np.max(np.abs(m.W)))


def test_a_linear_splitting_and_a_cell_too_large_are_refused(monkeypatch):
    # the 2 x 2 supercell of the 2-grain cell folds two branches onto k = 0 that cross there with opposite slopes:
    # a 2-fold cut-off with a linear splitting (a few per cent of omega_0^2 at the scale 1/|l|, far above round-off)
    bs = bloch_system(hexagonal(2, 2), k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match=r"^the 2-fold lowest optical cut-off splits linearly in \|k\| \(\|H1\| k = "
                                         r"0\.0\d+ of omega_0\^2 at the cell's scale 1/\|l\|\): a linear coupling is not "
                                         r"modelled, the energy would not be positive by construction$"):
        hfh.optical_expansion(bs)
    monkeypatch.setattr(hfh, "DENSE_LIMIT", 5)
    bs = bloch_system(hexagonal(1, 2), k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match=r"the cell has 6 DOFs, more than 5"):
        hfh.optical_expansion(bs)


def degenerate_by_differences(bs, n, omega0, g, h):
    """The ``g`` eigenvalues of ``H2(n)`` from the dense Bloch spectrum: the ``g`` values of ``omega^2`` nearest
    ``omega0^2`` at ``k = h n`` and ``h n / 2``, sorted, ``(omega^2 - omega0^2) / k^2`` Richardson-extrapolated."""
    def f(s):
        w2 = dispersion(None, s * np.asarray(n)[None, :], bloch=bs, n_branches=bs.n_dofs, k_n=KN, k_s=KS,
                        method="dense").omega[0] ** 2
        near = np.sort(w2[np.argsort(np.abs(w2 - omega0 ** 2))[:g]])
        return (near - omega0 ** 2) / s ** 2

    return (4 * f(h / 2) - f(h)) / 3


def test_the_simple_cubic_rotations_cut_off_by_hand_and_their_3_branches_by_differences():
    from grainmech.runtime.assembly.lattices import simple_cubic

    bs = bloch_system(simple_cubic(1, 1, 1), k_n=KN, k_s=KS)
    m, inertia = bs.mass[bs.kind == 0][0], bs.mass[bs.kind == 3][0]
    assert inertia == pytest.approx(0.4 * m * 0.5 ** 2, rel=1e-15)     # a solid sphere, R = 0.5 mm
    ex = hfh.optical_expansion(bs)
    # the uniform rotation w: 3 contacts per sphere, each stretched tangentially by 2 R (w x n), so the energy per
    # sphere is 2 K_s R^2 sum_j |w x e_j|^2 = 4 K_s R^2 |w|^2 and omega_0^2 = 8 K_s R^2 / I (= 20 K_s / m)
    assert ex.g == 3 and ex.omega0 ** 2 == pytest.approx(8 * KS * 0.25 / inertia, rel=1e-12)
    scale = np.max(np.abs(ex.H2))
    for n in ((1.0, 0.0, 0.0), (1.0, 2.0, 3.0), (-2.0, 0.5, 1.0)):
        n = np.array(n) / np.linalg.norm(n)
        got = np.linalg.eigvalsh(np.einsum("i,j,ijab->ab", n, n, ex.H2))
        # bound as in the 2-D test: Richardson at h = 1e-2 /mm, round-off 1e-15 of omega_max^2 over h^2
        np.testing.assert_allclose(got, degenerate_by_differences(bs, n, ex.omega0, 3, 1e-2), rtol=0, atol=1e-6 * scale)
    model = hfh.HFHOptical.from_bloch(bs)
    w, Y = model.branches(np.array([[0.0, 0.0, 0.0], [1e3, 2e3, -5e2]]))
    assert w.shape == (2, 3) and np.allclose(w[0], ex.omega0, rtol=1e-15) and np.all(np.isfinite(w[1]) & (w[1] > 0))
    np.testing.assert_allclose(np.einsum("mab,mac->mbc", Y, Y), np.broadcast_to(np.eye(3), (2, 3, 3)), atol=1e-14)


def test_the_study_entry_is_determined_stable_and_exact_at_the_cut_off():
    from grainmech.runtime.mechanics.wave_models import study

    r = study(paper_assembly("A"), k_n=KN, k_s=KS, G=4.375, directions_deg=(30.0,), n_k=8,
              models=("inertia_gradient_optical", "inertia_gradient_longwave"))
    ident = r["identified"]["inertia_gradient_optical"]
    assert ident["fitted"] == [] and "H2 (exact second-order expansion at k = 0)" in ident["determined"]
    (e,) = r["directions"]
    mine, lw = e["models"]["inertia_gradient_optical"], e["models"]["inertia_gradient_longwave"]
    assert mine["stable"] is True and mine["validity"] == lw["validity"]     # the acoustic part is that model
    opt = e["optical"]["models"]["inertia_gradient_optical"]
    # the same k = 0 eigenvalue from two dense decompositions (D0 of the expansion, K(0) with M): a few ulps apart
    assert opt["cutoff_relative_error"] < 1e-12 and opt["validity"][1]["wavelength_in_diameters"] is not None
    assert e["optical"]["discrete"]["cutoff_rad_s"] == pytest.approx(opt["cutoff_rad_s"], rel=1e-12)


def test_the_documented_table_is_the_recorded_one():
    """docs/dispersion.md quotes docs/bench/optical_hfh.json (written by tools/optical_hfh.py) row for row, and the
    goal's verdict per case is the record's."""
    from pathlib import Path

    from grainmech import strict_json

    root = Path(__file__).resolve().parents[1]
    rec = strict_json.loads((root / "docs" / "bench" / "optical_hfh.json").read_text())
    page = (root / "docs" / "dispersion.md").read_text()
    rows = rec["markdown"][2:]
    assert len(rows) == 13 and all(r in page for r in rows)
    met = {c["case"] for c in rec["cases"] if c.get("goal_6d_at_5pct", {}).get("met")}
    assert met == {"hexagonal, K_s = 0", "A, G > 0", "sc", "bcc (G = 0.3, G_t = 0.1 kN mm)", "fcc",
                   "fcc (G = G_t = 0.3 kN mm)"}
    assert ("met on the hexagonal cell with central\n  springs, on A at `G > 0` and on the four cubic crystals, in "
            "every direction; not met on A at `G = 0`, B, C and\n  the sphere packing") in page


def test_the_3d_study_and_the_command_carry_the_optical_entry(capsys):
    import json

    from grainmech.runtime.assembly.lattices import simple_cubic
    from grainmech.runtime.cli import main
    from grainmech.runtime.mechanics.wave_models_3d import study_3d

    asm = simple_cubic(1, 1, 1)
    r = study_3d(asm, k_n=KN, k_s=KS, directions=((1.0, 2.0, 3.0),), n_k=8,
                 models=("cauchy", "inertia_gradient_optical"))
    (e,) = r["directions"]
    bs = bloch_system(asm, k_n=KN, k_s=KS)
    w0 = np.sqrt(8 * KS * 0.25 / bs.mass[bs.kind == 3][0])               # the uniform rotation, by hand (above)
    assert e["optical"]["discrete"]["cutoff_rad_s"] == pytest.approx(w0, rel=1e-12)
    assert e["optical"]["discrete"]["multiplicity"] == 3
    opt = e["optical"]["models"]["inertia_gradient_optical"]
    assert opt["cutoff_rad_s"] == pytest.approx(w0, rel=1e-12) and opt["cutoff_relative_error"] < 1e-12
    assert e["models"]["inertia_gradient_optical"]["stable"] is True
    assert r["identified"]["inertia_gradient_optical"]["optical"]["multiplicity"] == 3
    assert "optical" not in study_3d(asm, k_n=KN, k_s=KS, directions=((1.0, 0.0, 0.0),), n_k=4)["directions"][0]
    args = ["dispersion", "--assembly", "sc:1:1:1", "--nk", "8", "--direction", "1,2,3", "--models",
            "inertia_gradient_optical"]
    assert main(args + ["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["directions"][0]["optical"]["discrete"]["cutoff_rad_s"] == pytest.approx(w0, rel=1e-12)
    assert main(args) == 0
    text = capsys.readouterr().out
    assert f"lowest optical branch: cut-off {w0:.5g} rad/s at k = 0, followed by its mode" in text


def test_the_expansion_is_free_of_the_units_scale_and_its_modes_are_the_cut_offs():
    """Scale invariance, by hand: on the central-spring cell omega_0^2 / (K/m) and T / (K/m) do not depend on K (a
    stiffness of 1e-9 kN/mm puts every omega^2 below 1, where a clip of the zero modes' round-off at 1 instead of 0
    would turn them into cut-offs); with the diameter doubled (m x 4, |l| x 2) T / (K/m) is 4 times larger
    (mm^2), and the linear splitting of hexagonal(2, 2), measured at the scale 1/|l|, is unchanged."""
    for kn in (KN, 1e-9):
        bs = bloch_system(hexagonal(1, 2), k_n=kn, k_s=0.0)
        km = kn / bs.mass[0]
        ex = hfh.optical_expansion(bs)
        assert ex.omega0 ** 2 / km == pytest.approx(2.0, rel=1e-12)
        np.testing.assert_allclose(np.linalg.eigvalsh(ex.T / km), [-3 / 8, 7 / 8], rtol=0, atol=1e-11)
        # the modes: K(0) u = omega_0^2 M u for u = M^-1/2 v, unit in the mass norm (v^T v = 1)
        u = ex.modes / np.sqrt(bs.mass)[:, None]
        res = bs.K(np.zeros(2)).toarray().real @ u - ex.omega0 ** 2 * bs.mass[:, None] * u
        # round-off of the 4 x 4 eigen-decomposition: a few ulps of the largest term, 6 K/m m |u|
        assert np.max(np.abs(res)) <= 1e-12 * ex.omega0 ** 2 * np.max(bs.mass) * np.max(np.abs(u))
        assert ex.modes.shape == (4, 1)
        np.testing.assert_allclose(ex.modes.T @ ex.modes, np.eye(1), rtol=0, atol=1e-14)
    bs2 = bloch_system(hexagonal(1, 2, diameter=2.0), k_n=KN, k_s=0.0)
    np.testing.assert_allclose(np.linalg.eigvalsh(hfh.optical_expansion(bs2).T / (KN / bs2.mass[0])),
                               [-3 / 2, 7 / 2], rtol=0, atol=1e-10)
    texts = []
    for d in (1.0, 2.0):
        with pytest.raises(ValueError) as err:
            hfh.optical_expansion(bloch_system(hexagonal(2, 2, diameter=d), k_n=KN, k_s=KS))
        texts.append(str(err.value))
    assert texts[0] == texts[1]


def test_the_dense_limit_is_inclusive(monkeypatch):
    monkeypatch.setattr(hfh, "DENSE_LIMIT", 6)
    assert hfh.optical_expansion(bloch_system(hexagonal(1, 2), k_n=KN, k_s=KS)).g == 1     # 6 DOFs: at the limit


def test_the_model_record_by_hand():
    model = hfh.HFHOptical(omega0=2.0, W=np.diag([2.0, -3.0]), W_plus=np.diag([2.0, 0.0]), L=np.diag([0.0, 0.75]))
    assert model.to_dict() == {
        "rule": ("K(k) x = omega^2 M(k) x, K = omega_0^2 I + (k x I)^T W_+ (k x I), M = I + (k x I)^T L (k x I), "
                 "W_+ - omega_0^2 L = W (the exact expansion)"),
        "omega0_rad_s": 2.0, "multiplicity": 1, "W_rad2_s2_mm2": [[2.0, 0.0], [0.0, -3.0]],
        "W_plus_rad2_s2_mm2": [[2.0, 0.0], [0.0, 0.0]], "L_mm2": [[0.0, 0.0], [0.0, 0.75]],
        "determined": ["omega_0 and its modes (the k = 0 spectrum)", "H2 (exact second-order expansion at k = 0)",
                       "W_+ and L = -W_- / omega_0^2 (the split of W by its eigenvalues)"],
        "fitted": [], "T_rad2_s2_mm2": [[2.0, 0.0], [0.0, -3.0]]}
    three = hfh.HFHOptical(omega0=1.0, W=np.eye(6), W_plus=np.eye(6), L=np.zeros((6, 6)), g=3)
    assert three.to_dict()["multiplicity"] == 3 and "T_rad2_s2_mm2" not in three.to_dict()
    with pytest.raises(ValueError, match=r"^T is the curvature of a simple cut-off; this one is 3-fold: use H2$"):
        hfh.OpticalExpansion(omega0=1.0, H2=np.zeros((2, 2, 3, 3)), modes=np.zeros((9, 3)), members=(3, 4, 5)).T


def test_the_linear_splitting_is_measured_against_central_differences_of_the_bloch_matrix():
    """The refusal's number, ``max_i |V^T D1_i V| / max |l| / omega_0^2``, with ``D1_i`` from central differences of
    ``K(k)`` (``BlochSystem.K``, not the expansion) at ``k = +- h e_i`` and ``V`` the 2-fold modes of ``K(0)``; for
    two modes ``V^T D1_i V`` is imaginary and antisymmetric, so its largest entry does not depend on their basis."""
    import re

    bs = bloch_system(hexagonal(2, 2), k_n=KN, k_s=KS)
    s = 1 / np.sqrt(bs.mass)
    D = lambda k: s[:, None] * bs.K(np.asarray(k, dtype=float)).toarray() * s[None, :]    # noqa: E731
    lam, V = np.linalg.eigh(D((0.0, 0.0)).real)
    i0 = int(np.flatnonzero(lam > 1e-9 * lam.max())[0])
    VS, lam0 = V[:, i0:i0 + 2], lam[i0]
    h = 1e-4       # central differences: error h^2 |D3| ~ 1e-8 of D1, round-off 1e-16 |D| / h ~ 1e-12
    h1 = max(np.max(np.abs(VS.T @ ((D(h * e) - D(-h * e)) / (2 * h)) @ VS)) for e in np.eye(2))
    expected = h1 / np.max(np.linalg.norm(bs.l, axis=1)) / lam0
    with pytest.raises(ValueError) as err:
        hfh.optical_expansion(bs)
    got = float(re.search(r"\(\|H1\| k = ([0-9.e+-]+) of", str(err.value)).group(1))
    assert got == pytest.approx(float(f"{expected:.3g}"), rel=0)


def test_the_3d_acoustic_part_by_its_formula_and_the_records():
    """``LongWaveInertiaGradient3D.omega`` is ``sqrt(c k^2 / (rho_bar (1 + l^2 k^2)))`` with ``l^2 = -d/c`` where
    ``d < 0`` (else 0), written out here from the long waves' ``c``, ``d`` per direction; ``k = 0`` gives 0."""
    from grainmech.runtime.assembly.lattices import simple_cubic
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.mechanics.wave_models import OpticalInertiaGradient
    from grainmech.runtime.mechanics.wave_models_3d import LongWaveInertiaGradient3D

    asm = simple_cubic(1, 1, 1)
    bs = bloch_system(asm, k_n=KN, k_s=KS)
    lw = long_wave(None, bloch=bs, k_n=KN, k_s=KS)
    rho_bar = bs.mean_density / KG_PER_M3
    model = LongWaveInertiaGradient3D(lw, rho_bar)
    n = np.array([[1.0, 2.0, 3.0], [-2.0, 0.5, 1.0]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    k = np.array([0.3, 2.5])                                  # one |k| below 1 /mm, one above
    c, d = lw.coefficients(n)
    l2 = np.where(d < 0, -d / c, 0.0)
    expected = np.sqrt(c * k[:, None] ** 2 / (bs.mean_density * (1 + l2 * k[:, None] ** 2)))
    # rho_bar in kg/m^3 times KG_PER_M3 is bs.mean_density: the same product, a few ulps apart
    np.testing.assert_allclose(model.omega(k[:, None] * n), expected, rtol=1e-14)
    np.testing.assert_array_equal(model.omega(np.zeros((1, 3))), np.zeros((1, 3)))
    assert model.to_dict() == {"model": "inertia_gradient_longwave", "fitted": [], "rho_bar": rho_bar,
                               "determined": ["c(n), d(n) (exact long waves)", "l^2(n) = -d/c where d < 0, else 0",
                                              "rho_bar"]}
    both = OpticalInertiaGradient(model, hfh.HFHOptical.from_bloch(bs))
    doc = both.to_dict()
    assert doc["model"] == "inertia_gradient_optical" and doc["acoustic"] == model.to_dict()
    assert doc["optical"]["multiplicity"] == 3 and doc["fitted"] == []


def test_a_refused_optical_model_in_3d_is_named_in_every_entry(monkeypatch):
    from grainmech.runtime.assembly.lattices import simple_cubic
    from grainmech.runtime.mechanics.wave_models_3d import study_3d

    asm = simple_cubic(1, 1, 1)
    r = study_3d(asm, k_n=KN, k_s=KS, directions=((1.0, 2.0, 3.0),), n_k=8,
                 models=("inertia_gradient_optical", "inertia_gradient_longwave"))
    me = r["directions"][0]["models"]["inertia_gradient_optical"]
    lw = r["directions"][0]["models"]["inertia_gradient_longwave"]
    # its acoustic part is the long-wave inertia gradient (l^2 = -d/c > 0 on a branch here): the same validity
    assert max(lw["l2"]) > 0 and me["validity"] == lw["validity"] and me["omega"] == lw["omega"]
    assert me["stable"] is True and me["fitted"] == [] and me["determined"] == [
        "c(n), d(n) (exact long waves)", "l^2(n) = -d/c where d < 0, else 0", "rho_bar",
        "omega_0 and its modes (the k = 0 spectrum)", "H2 (exact second-order expansion at k = 0)",
        "W_+ and L = -W_- / omega_0^2 (the split of W by its eigenvalues)"]
    monkeypatch.setattr(hfh, "DENSE_LIMIT", 5)               # sc has 6 DOFs: refused
    why = "the optical expansion decomposes the k = 0 spectrum densely: the cell has 6 DOFs, more than 5"
    r = study_3d(asm, k_n=KN, k_s=KS, directions=((1.0, 0.0, 0.0), (1.0, 1.0, 1.0)), n_k=4,
                 models=("inertia_gradient_optical", "cauchy"))          # the refused one first: cauchy follows
    assert r["identified"] == {"inertia_gradient_optical": {"refused": why}}
    for e in r["directions"]:
        assert e["models"]["inertia_gradient_optical"] == {"stable": False, "refused": why, "omega": None,
                                                           "validity": None}
        assert e["models"]["cauchy"]["validity"] is not None
        assert e["optical"]["models"]["inertia_gradient_optical"] == {"validity": None,
                                                                      "null": f"the model was refused: {why}"}
        assert e["optical"]["discrete"]["multiplicity"] == 3
