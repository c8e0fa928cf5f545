"""Least-squares grain-pair constants (Section 4.3): grainmech.runtime.continuum.invert and `grainmech invert`.

Independent expectations: the tensors of eqs. (29)-(31) by adaptive quadrature
over theta (scipy quad_vec, not derive/ nor generated/) at known constants;
eq. (35) inverted by hand; Table 1 of the paper; the isolated constants
K_n = 2 K_s = 17.5 kN/mm of the discrete runs (Section 4.1).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import quad_vec

from grainmech.derive import notation
from grainmech.runtime.continuum import invert as iv
from grainmech.runtime.mechanics.contacts import Fabric

RNG = np.random.default_rng(43)
KEYS = ("a2", "b2", "a4", "b4", "a6", "b6")
ZERO = {k: 0.0 for k in KEYS}


def e2(i, j):
    return (j - i) if i != j else 0


def quad_matrices(c, fab: Fabric, measured: bool):
    """C^M, C^m, A matrices from eqs. (29)-(31) by quadrature; c = dict with K_n^M .. G.

    Fabric mapping of the conventions: l^2 N_p = l2N_p with harmonics_l2 for C and A^u,
    l^4 N_p = l4N_p with harmonics_l4 for A^g."""
    eps = np.array([[e2(i, j) for j in range(2)] for i in range(2)], dtype=float)

    def xi(t, h):
        h = h if measured else ZERO
        return (1 + sum(h[f"a{m}"] * np.cos(m * t) + h[f"b{m}"] * np.sin(m * t) for m in (2, 4, 6))) / (2 * np.pi)

    def K(t, kn, ks, kns):
        n = np.array([np.cos(t), np.sin(t)])
        s = np.array([-np.sin(t), np.cos(t)])
        return n, kn * np.outer(n, n) + ks * np.outer(s, s) + kns * (np.outer(n, s) + np.outer(s, n))

    def C_of(kn, ks, kns):
        def f(t):
            n, k = K(t, kn, ks, kns)
            return (fab.l2N_p * np.einsum("ik,j,l->ijkl", k, n, n) * xi(t, fab.harmonics_l2)).ravel()
        return quad_vec(f, 0, 2 * np.pi, epsabs=1e-14, epsrel=1e-13)[0].reshape((2,) * 4)

    def fA(t):
        n, k = K(t, c["K_n^g"], c["K_s^g"], c["K_ns^g"])
        Ag = fab.l4N_p / 4 * np.einsum("il,j,k,m,n->ijklmn", k, n, n, n, n) * xi(t, fab.harmonics_l4)
        Au = fab.l2N_p * c["G"] * np.einsum("lm,ij,k,n->ijklmn", eps, eps, n, n) * xi(t, fab.harmonics_l2)
        return (Ag + Au).ravel()

    CM = notation.C_M_matrix(C_of(c["K_n^M"], c["K_s^M"], c["K_ns^M"]))
    Cm = notation.C_m_matrix(C_of(c["K_n^m"], c["K_s^m"], c["K_ns^m"]))
    A = notation.A_matrix(quad_vec(fA, 0, 2 * np.pi, epsabs=1e-14, epsrel=1e-13)[0].reshape((2,) * 6))
    return {"C_M": CM, "C_m": Cm, "A": A}


def random_fabric(amplitude=0.1):
    h = lambda: {k: float(amplitude * RNG.uniform(-1, 1)) for k in KEYS}  # noqa: E731
    return Fabric(N_p=2.1, l2N_p=float(RNG.uniform(1, 4)), l4N_p=float(RNG.uniform(0.01, 1)),
                  harmonics=h(), harmonics_l2=h(), harmonics_l4=h())


def random_constants():
    c = {}
    for sup in ("M", "m", "g"):
        kn = RNG.uniform(1, 20)
        c[f"K_n^{sup}"], c[f"K_s^{sup}"], c[f"K_ns^{sup}"] = kn, RNG.uniform(0.2, 1) * kn, RNG.uniform(-0.3, 0.3) * kn
    c["G"] = RNG.uniform(0.01, 1)
    return c


def sym_jk_projector():
    # psi_ij,k -> its part symmetric in (j, k), in the order 111, 112, 121, 122, 211, 212, 221, 222
    P = np.zeros((8, 8))
    idx = lambda i, j, k: 4 * i + 2 * j + k  # noqa: E731
    for i in range(2):
        for j in range(2):
            for k in range(2):
                P[idx(i, j, k), idx(i, j, k)] += 0.5
                P[idx(i, j, k), idx(i, k, j)] += 0.5
    return P


# ------------------------------------------------------------------ closed forms vs quadrature


@pytest.mark.parametrize("density", ["isotropic", "measured"])
def test_model_matrix_matches_quadrature_of_eqs_29_31(density):
    fab, c = random_fabric(), random_constants()
    expected = quad_matrices(c, fab, density == "measured")
    for kind in ("C_M", "C_m", "A"):
        got = iv.model_matrix(kind, c, fab, density)
        assert np.allclose(got, expected[kind], rtol=1e-10, atol=1e-12), kind


# ------------------------------------------------------------------------------ round trips


@pytest.mark.parametrize("density", ["isotropic", "measured"])
def test_round_trip_constants_from_quadrature_tensors(density):
    for _ in range(2):
        fab, c = random_fabric(), random_constants()
        data = quad_matrices(c, fab, density == "measured")
        for kind, inv in iv.invert_all(data, fab, density).items():
            assert inv.rel_residual < 1e-11, kind
            for name in iv.NAMES[2][kind]:
                if density == "isotropic" and name == "K_ns^M":
                    # an isotropic C^M does not depend on K_ns (eq. 35): named, NaN
                    assert name in inv.undetermined and np.isnan(inv.constants[name])
                    continue
                assert inv.constants[name] == pytest.approx(c[name], rel=1e-10, abs=1e-10 * abs(c[f"K_n^{name[-1]}"])
                                                            if name != "G" else 1e-12), (kind, name)
            if not (density == "isotropic" and kind == "C_M"):
                assert inv.undetermined == []


def test_isotropic_C_M_eq35_inverted_by_hand():
    # eq. (35): C11 + C12 = L kn / 2 and C11 - 3 C12 = L ks / 2
    kn, ks, L = 12.0, 5.0, 2.7
    M = np.array([[L * (3 * kn + ks) / 8, L * (kn - ks) / 8, 0], [L * (kn - ks) / 8, L * (3 * kn + ks) / 8, 0],
                  [0, 0, L * (kn + ks) / 8]])
    fab = Fabric(1.0, L, 1.0, ZERO, ZERO, ZERO)
    inv = iv.invert(M, "C_M", fab)
    assert inv.constants["K_n^M"] == pytest.approx(2 * (M[0, 0] + M[0, 1]) / L, rel=1e-12)
    assert inv.constants["K_s^M"] == pytest.approx(2 * (M[0, 0] - 3 * M[0, 1]) / L, rel=1e-12)
    assert inv.undetermined == ["K_ns^M"] and np.isnan(inv.constants["K_ns^M"])
    assert not np.isfinite(inv.cond) and inv.singular_values[-1] == 0.0


def test_table1_assembly_A_C_M_gives_the_isolated_constants_not_table4():
    # Table 1, assembly A: C11 = 26.5, C12 = 3.8, C33 = 11.4 GPa.  Hexagonal packing of disks of diameter d:
    # 3 contacts per grain (each counted once), |l| = d, grain area sqrt(3)/2 d^2, so l^2 N_p = 2 sqrt 3.
    # The inversion gives back K_n = 17.5, K_s = 8.75 (the paper's Table 4 prints 15.2, 7.6).
    M = np.array([[26.5, 3.8, 0], [3.8, 26.5, 0], [0, 0, 11.4]])
    fab = Fabric(1.0, 2 * np.sqrt(3), 1.0, ZERO, ZERO, ZERO)
    inv = iv.invert(M, "C_M", fab)
    assert inv.constants["K_n^M"] == pytest.approx(17.5, abs=0.1)
    assert inv.constants["K_s^M"] == pytest.approx(8.75, abs=0.1)
    assert inv.rel_residual < 5e-3  # the printed table is rounded to 0.1 GPa


# ------------------------------------------------------------------------ identifiability of G


def test_G_is_identifiable_from_a_jk_symmetric_A():
    # the eq.-(27) experiments give P A P (P: psi symmetric in (j, k)); P A^u P != 0, so G is still determined
    fab, c = random_fabric(), random_constants()
    P = sym_jk_projector()
    for density in ("isotropic", "measured"):
        A = P @ quad_matrices(c, fab, density == "measured")["A"] @ P
        inv = iv.invert(A, "A", fab, density)
        assert inv.subspace == "sym_jk" and inv.undetermined == []
        assert inv.constants["G"] == pytest.approx(c["G"], rel=1e-9)
        assert inv.constants["K_n^g"] == pytest.approx(c["K_n^g"], rel=1e-9)
        assert inv.cond < 50


def test_G_undetermined_without_rotation_gradient():
    # restrict the data to psi symmetric in (j, k) with zero rotation gradient e_ij psi_ij,k = 0 (k = 1, 2):
    # there psi.A^u.psi = G <(e_ij psi_ijk n_k)^2> = 0, so no such data can see G
    P = sym_jk_projector()
    idx = lambda i, j, k: 4 * i + 2 * j + k  # noqa: E731
    cons = np.zeros((8, 2))
    for k in range(2):
        cons[idx(0, 1, k), k], cons[idx(1, 0, k), k] = 1.0, -1.0
    B = P @ cons
    Qb, _ = np.linalg.qr(B)
    Pr = P - Qb @ Qb.T
    fab, c = random_fabric(), random_constants()
    # isotropic density: K_ns^g too acts only through rotation-gradient modes (checked by quadrature of a
    # K_ns^g-only A), so on this subspace both K_ns^g and G are undetermined
    only_kns = {k: 0.0 for k in c}
    only_kns["K_ns^g"] = 1.0
    assert np.abs(Pr @ quad_matrices(only_kns, fab, False)["A"] @ Pr).max() < 1e-14
    assert np.abs(Pr @ quad_matrices(only_kns, fab, True)["A"] @ Pr).max() > 1e-5
    for density, lost in (("isotropic", ["K_ns^g", "G"]), ("measured", ["G"])):
        A = quad_matrices(c, fab, density == "measured")["A"]
        inv = iv.invert(Pr @ A @ Pr, "A", fab, density, subspace=Pr)
        assert inv.undetermined == lost and all(np.isnan(inv.constants[n]) for n in lost)
        assert inv.subspace == "custom"
        for name in ("K_n^g", "K_s^g", "K_ns^g"):
            if name not in lost:
                assert inv.constants[name] == pytest.approx(c[name], rel=1e-9)


def test_zero_tensor_gives_zero_constants_not_undetermined():
    # assembly A's C^m and A vanish (Table 1): all constants are determined and zero
    fab = random_fabric()
    inv = iv.invert(np.zeros((4, 4)), "C_m", fab, "measured")
    assert inv.undetermined == [] and all(v == 0 for v in inv.constants.values()) and inv.rel_residual == 0


# ------------------------------------------------------------------------------------ noise


@pytest.mark.parametrize("kind", ["C_M", "C_m", "A"])
def test_noise_amplification_bounded_by_condition_number(kind):
    # for a consistent full-rank least-squares problem |dx|/|x| <= cond(D) |dy|/|y| (both unscaled and in the
    # column-scaled variables)
    fab, c = random_fabric(), random_constants()
    clean = quad_matrices(c, fab, True)[kind]
    base = iv.invert(clean, kind, fab, "measured")
    names = iv.NAMES[2][kind]
    x = np.array([c[n] for n in names])
    D = iv.design_matrix(kind, fab, "measured")
    scale = np.linalg.norm(D, axis=0)
    i, j = np.triu_indices(clean.shape[0])
    ratios = []
    for eps in (1e-6, 1e-4, 1e-2):
        noisy = clean + eps * np.abs(clean).max() * RNG.normal(size=clean.shape)
        inv = iv.invert(noisy, kind, fab, "measured", fit_anyway=True)  # asymmetric noise on purpose
        dy = ((noisy + noisy.T) / 2 - clean)[i, j]
        y = clean[i, j]
        dx = np.array([inv.constants[n] for n in names]) - x
        rel_y = np.linalg.norm(dy) / np.linalg.norm(y)
        assert np.linalg.norm(dx) / np.linalg.norm(x) <= base.cond_unscaled * rel_y * (1 + 1e-8)
        assert np.linalg.norm(dx * scale) / np.linalg.norm(x * scale) <= base.cond * rel_y * (1 + 1e-8)
        ratios.append(np.linalg.norm(dx * scale) / np.linalg.norm(x * scale) / rel_y)
    print(f"{kind}: cond {base.cond:.3g}, observed amplification {np.round(ratios, 3)}")


def test_stderr_matches_monte_carlo_scatter():
    # i.i.d. noise of std sigma on each fitted (upper-triangle) entry: the reported stderr must match the
    # empirical scatter of the constants over many noisy repeats (to sampling error), and vanish for exact data
    fab, c = random_fabric(), random_constants()
    clean = quad_matrices(c, fab, True)["C_m"]
    assert max(iv.invert(clean, "C_m", fab, "measured").stderr.values()) < 1e-10
    sigma, n_rep = 1e-3, 400
    i, j = np.triu_indices(4)
    xs, ses = [], []
    for _ in range(n_rep):
        E = np.zeros((4, 4))
        E[i, j] = sigma * RNG.normal(size=i.size)
        E = np.triu(E) + np.triu(E, 1).T  # symmetric: each fitted entry gets one draw
        inv = iv.invert(clean + E, "C_m", fab, "measured")
        xs.append([inv.constants[n] for n in iv.NAMES[2]["C_m"]])
        ses.append([inv.stderr[n] for n in iv.NAMES[2]["C_m"]])
    emp = np.std(xs, axis=0)
    rep = np.sqrt(np.mean(np.square(ses), axis=0))
    assert np.allclose(emp, rep, rtol=0.15)


# ------------------------------------------------------------------------------ model tensors


def test_model_tensors_rebuild_the_fitted_tensors():
    fab, c = random_fabric(), random_constants()
    data = quad_matrices(c, fab, False)
    invs = iv.invert_all(data, fab, "isotropic")
    model = iv.model_tensors(invs, fab)
    for kind in data:
        assert np.allclose(model[kind], data[kind], rtol=1e-10, atol=1e-12), kind
    # a jk-symmetric A comes back projected, as the experiment would see it
    P = sym_jk_projector()
    inv = iv.invert(P @ data["A"] @ P, "A", fab)
    assert np.allclose(iv.model_tensors({"A": inv}, fab)["A"], P @ data["A"] @ P, atol=1e-12)


# ---------------------------------------------------------------------------- input and output


def test_to_dict_is_strict_json_and_fabric_from_dict():
    fab = random_fabric()
    inv = iv.invert(quad_matrices(random_constants(), fab, False)["C_M"], "C_M", fab.to_dict())
    d = json.loads(json.dumps(inv.to_dict(), allow_nan=False))
    assert d["constants"]["K_ns^M"] is None and d["undetermined"] == ["K_ns^M"] and d["cond"] is None and d["rank_deficient"]


def test_bad_input_is_a_value_error():
    fab = random_fabric()
    with pytest.raises(ValueError, match="3x3"):
        iv.invert(np.eye(4), "C_M", fab)
    with pytest.raises(ValueError, match="density"):
        iv.invert(np.eye(3), "C_M", fab, "anisotropic")
    with pytest.raises(ValueError, match="missing"):
        iv.invert(np.eye(3), "C_M", {"N_p": 1.0})
    with pytest.raises(ValueError, match="positive"):
        iv.invert(np.eye(3), "C_M", dict(fab.to_dict(), l2N_p=-1.0))
    with pytest.raises(ValueError, match="projector"):
        iv.invert(np.eye(8), "A", fab, subspace=np.ones((8, 8)))


def test_cli_invert_json_and_table(tmp_path, capsys):
    from grainmech.runtime.cli import main

    fab, c = random_fabric(), random_constants()
    data = quad_matrices(c, fab, True)
    f = tmp_path / "tensors.json"
    f.write_text(json.dumps({"C_M": data["C_M"].tolist(), "C_m": data["C_m"].tolist(), "A": None,
                             "fabric": fab.to_dict()}))
    assert main(["invert", "--tensors", str(f), "--density", "measured", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["inversions"]["C_m"]["constants"]["K_ns^m"] == pytest.approx(c["K_ns^m"], rel=1e-9)
    assert "A" not in out["inversions"]
    assert main(["invert", "--tensors", str(f)]) == 0
    text = capsys.readouterr().out
    assert "K_ns^M" in text and "undetermined" in text and "cond" in text
    assert main(["invert", "--tensors", str(tmp_path / "missing.json")]) == 1


# ------------------------------------------------------------------------------- assembly A


def test_assembly_A_inversion_returns_the_isolated_constants():
    # Section 4.1: every grain of A's unit cell is a boundary grain, so C^M is affine and, with the measured
    # fabric, the inversion must give back K_n = 2 K_s = 17.5 kN/mm exactly.  (Table 4 prints 15.2, 7.6: not
    # reproducible with the fabric of a hexagonal packing; see the report.)
    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.mechanics import identify

    r = identify.identify(from_spec("A"), k_n=17.5, k_s=8.75)
    for density in ("isotropic", "measured"):
        inv = iv.invert(r.C_M, "C_M", r.fabric, density)
        assert inv.constants["K_n^M"] == pytest.approx(17.5, rel=1e-10)
        assert inv.constants["K_s^M"] == pytest.approx(8.75, rel=1e-10)
        # 6-fold contact directions: a2 = b2 = a4 = b4 = 0, so C^M cannot see K_ns^M
        assert inv.undetermined == ["K_ns^M"]


# -------------------------------------------------- what the inversion reports (mutation testing)

def test_to_dict_has_every_field_under_its_name():
    # the JSON keys are the interface of `grainmech invert --json`; each value is the attribute, with
    # NaN/inf written as None (the undetermined K_ns^M of an isotropic C^M, eq. 35)
    kn, ks, L = 12.0, 5.0, 2.7
    M = np.array([[L * (3 * kn + ks) / 8, L * (kn - ks) / 8, 0], [L * (kn - ks) / 8, L * (3 * kn + ks) / 8, 0],
                  [0, 0, L * (kn + ks) / 8]])
    M[0, 1] += 1e-6                                     # asymmetric: fitted anyway, with a note
    r = iv.invert(M, "C_M", Fabric(1.0, L, 1.0, ZERO, ZERO, ZERO), fit_anyway=True)
    d = r.to_dict()
    assert set(d) == {"tensor", "constants", "rank_deficient", "inadmissible", "residual", "rel_residual", "cond",
                      "cond_unscaled", "cond_determined", "singular_values", "singular_values_unscaled",
                      "undetermined", "density", "subspace", "asymmetry", "n_entries", "min_norm", "stderr", "notes",
                      "null_reasons"}
    assert d["tensor"] == "C_M" and d["density"] == "isotropic" and d["subspace"] == "full" and d["n_entries"] == 6
    assert d["constants"]["K_ns^M"] is None and d["stderr"]["K_ns^M"] is None and d["undetermined"] == ["K_ns^M"]
    assert d["constants"]["K_n^M"] == pytest.approx(kn, rel=1e-6) and d["rank_deficient"] is True
    assert d["cond"] is None and d["cond_unscaled"] is None and d["inadmissible"] == []
    # every null says why (strict_json's convention): the undetermined constant and its stderr, the two
    # condition numbers of the rank-deficient design, and nothing else
    assert set(d["null_reasons"]) == {"constants.K_ns^M", "stderr.K_ns^M", "cond", "cond_unscaled"}
    assert d["null_reasons"]["constants.K_ns^M"].startswith("undetermined")
    assert "rank deficient" in d["null_reasons"]["cond"]
    assert d["notes"][0].startswith("C_M is not symmetric") and d["notes"][0].endswith("symmetric part was fitted")
    assert r.asymmetry == pytest.approx(np.linalg.norm(M - M.T) / np.linalg.norm(M), rel=1e-12)
    for key in ("residual", "rel_residual", "cond_determined", "asymmetry"):
        assert d[key] == getattr(r, key), key
    assert d["min_norm"] == r.min_norm and d["stderr"]["K_n^M"] == r.stderr["K_n^M"]
    assert d["singular_values"][0] == r.singular_values[0] and d["singular_values"][-1] is not None
    assert d["singular_values_unscaled"] == [float(s) for s in r.singular_values_unscaled]
    json.dumps(d, allow_nan=False)


def test_invert_all_passes_fit_anyway_to_every_kind_and_the_subspace_to_A_only():
    fab, c = random_fabric(), random_constants()
    data = {k: iv.model_matrix(k, c, fab, "measured") for k in ("C_M", "C_m", "A")}
    P = sym_jk_projector()
    data["A"] = P @ data["A"] @ P                        # what the experiments of eq. (27) see
    skew = dict(data, C_M=data["C_M"] + np.triu(np.ones((3, 3)), 1) * 1e-3 * np.abs(data["C_M"]).max())
    with pytest.raises(ValueError, match="not symmetric"):
        iv.invert_all(skew, fab, "measured")             # refused by default
    r = iv.invert_all(skew, fab, "measured", fit_anyway=True)
    assert "symmetric part was fitted" in r["C_M"].notes[0]
    # "auto" detects the (j, k)-symmetric A; "full" is taken by A only (C^M, C^m keep "auto": no sym_jk there)
    assert iv.invert_all(data, fab, "measured")["A"].subspace == "sym_jk"
    r = iv.invert_all(data, fab, "measured", subspace="full")
    assert r["A"].subspace == "full" and r["C_M"].subspace == "full" and r["C_m"].subspace == "full"
    r = iv.invert_all(data, fab, "measured", subspace="sym_jk")
    assert r["A"].subspace == "sym_jk" and r["C_M"].subspace == "full"


def test_model_tensors_use_the_density_asked_for():
    # constants fitted on isotropic data, tensors rebuilt with the measured density: quadrature of eqs. (29)-(31)
    fab, c = random_fabric(), random_constants()
    invs = iv.invert_all(quad_matrices(c, fab, False), fab, "isotropic")
    invs["C_M"] = iv.invert(quad_matrices(c, fab, False)["C_M"], "C_M", fab)
    c_iso = dict(c, **{"K_ns^M": invs["C_M"].min_norm["K_ns^M"]})  # undetermined: the min-norm value is rebuilt
    expected = quad_matrices(c_iso, fab, True)
    got = iv.model_tensors(invs, fab, density="measured")
    for kind in ("C_m", "A", "C_M"):
        assert np.allclose(got[kind], expected[kind], rtol=1e-9, atol=1e-10), kind
    iso = iv.model_tensors(invs, fab)
    assert np.allclose(iso["C_m"], quad_matrices(c, fab, False)["C_m"], rtol=1e-9, atol=1e-10)


def test_is_sym_jk_compares_rows_and_columns_to_a_tolerance_relative_to_the_largest_entry():
    P = sym_jk_projector()
    A = 1e6 * (P @ random_spd_8() @ P)
    A[1, 0] += 1e-6                                      # 1e-12 of the largest entry: symmetric to rtol = 1e-9
    assert iv.is_sym_jk(A)
    assert not iv.is_sym_jk(A, rtol=1e-14)
    # rows 112 and 121 equal but columns not: not symmetric (both sides must be)
    u = P @ np.arange(1.0, 9.0)
    v = np.arange(1.0, 9.0) ** 2
    assert iv.is_sym_jk(np.outer(u, P @ v)) and not iv.is_sym_jk(np.outer(u, v)) and not iv.is_sym_jk(np.outer(v, u))
    # the bound is inclusive: a difference of exactly rtol * max|A| passes, in rows and in columns
    B = np.zeros((8, 8))
    B[0, 0], B[1, 0] = 1.0, 0.5
    assert iv.is_sym_jk(B, rtol=0.5) and iv.is_sym_jk(B.T, rtol=0.5)
    assert not iv.is_sym_jk(B, rtol=0.25) and not iv.is_sym_jk(B.T, rtol=0.25)


def random_spd_8():
    X = RNG.normal(size=(8, 8))
    return X @ X.T


def test_inadmissible_constants_are_named_with_their_rule():
    fab = Fabric(1.0, 2.0, 1.5, ZERO, ZERO, ZERO)
    names = iv.NAMES[2]["A"]
    words = iv.inadmissible_constants("A", dict(zip(names, [10.0, 4.0, 1.0, -0.5])))
    assert words == ["G = -0.5 breaks G >= 0"]
    assert iv.inadmissible_constants("C_M", {"K_n^M": -2.0, "K_s^M": 1.0, "K_ns^M": 0.0}) == ["K_n^M = -2 breaks K_n > 0"]
    assert iv.inadmissible_constants("C_m", {"K_n^m": 2.0, "K_s^m": -1.0, "K_ns^m": 0.0}) == ["K_s^m = -1 breaks K_s >= 0"]
    assert iv.inadmissible_constants("C_M", {"K_n^M": 1.0, "K_s^M": 1.0, "K_ns^M": 2.0}) == [
        "K_n^M K_s^M = 1 < K_ns^M^2 = 4: K_n K_s >= K_ns^2 (positive semi-definite contact stiffness)"]
    # through the inversion: an A whose rotational stiffness is negative (fitted anyway, flagged)
    A = iv.model_matrix("A", [10.0, 4.0, 1.0, -0.5], fab)
    r = iv.invert(A, "A", fab, fit_anyway=True)
    assert len(r.inadmissible) == 1 and r.inadmissible[0].startswith("G = -0.5") and r.inadmissible[0].endswith(
        " breaks G >= 0")


def test_inadmissible_words_name_the_constants_and_the_product_of_the_psd_rule():
    # K_n K_s = 2 * 0.5 = 1 < K_ns^2 = 9 (K_n / K_s = 4 and 2 K_ns = 6 would print otherwise)
    assert iv.inadmissible_constants("C_M", {"K_n^M": 2.0, "K_s^M": 0.5, "K_ns^M": 3.0}) == [
        "K_n^M K_s^M = 1 < K_ns^M^2 = 9: K_n K_s >= K_ns^2 (positive semi-definite contact stiffness)"]
    # an undetermined (NaN) constant is neither flagged nor hides the others
    assert iv.inadmissible_constants("C_M", {"K_n^M": -1.0, "K_s^M": 1.0, "K_ns^M": float("nan")}) == [
        "K_n^M = -1 breaks K_n > 0"]
    assert iv.inadmissible_constants("C_M", {"K_n^M": float("nan"), "K_s^M": 1.0, "K_ns^M": 0.0}) == []
    assert iv.inadmissible_constants("A", {"K_n^g": 1.0, "K_s^g": 1.0, "K_ns^g": 0.0, "G": float("nan")}) == []
    assert iv.inadmissible_constants("A", {"K_n^g": 1.0, "K_s^g": 0.0, "K_ns^g": 0.0, "G": 0.0}) == []


def test_fit_design_zero_columns_are_relative_to_the_largest_column():
    # columns of norm 2.2e6 and 1e-8: the second is <= rtol * 2.2e6, so it counts as zero: its constant is
    # undetermined, whatever its absolute size
    D = np.array([[1e6, 1e-8], [2e6, 0.0], [0.0, 0.0]])
    y = D @ np.array([3.0, 5.0])
    fit = iv.fit_design(D, y, ("a", "b"), 1e-10)
    assert fit["undetermined"] == ["b"] and np.isnan(fit["constants"]["b"])
    assert fit["constants"]["a"] == pytest.approx(3.0, rel=1e-12)


def test_fit_design_truncates_at_rtol_of_the_largest_singular_value_and_reports_its_conditioning():
    # unit columns at 60 degrees: the scaled design has singular values sqrt(1 +- cos 60) = sqrt(1.5), sqrt(0.5)
    c, s = np.cos(np.pi / 3), np.sin(np.pi / 3)
    D = 4.0 * np.array([[1.0, c], [0.0, s], [0.0, 0.0]])
    y = D @ np.array([1.0, 2.0])
    fit = iv.fit_design(D, y, ("a", "b"), 1e-10)
    np.testing.assert_allclose(fit["singular_values"], [np.sqrt(1.5), np.sqrt(0.5)], rtol=1e-14)
    assert fit["cond_determined"] == pytest.approx(np.sqrt(3.0), rel=1e-14) and fit["undetermined"] == []
    np.testing.assert_allclose([fit["constants"]["a"], fit["constants"]["b"]], [1.0, 2.0], rtol=1e-13)
    # rtol = 0.6: sqrt(0.5) <= 0.6 sqrt(1.5) is cut, both constants share that null vector
    cut = iv.fit_design(D, y, ("a", "b"), 0.6)
    assert cut["undetermined"] == ["a", "b"] and cut["cond_determined"] == 1.0
    # orthogonal unit columns: singular values 1, 1, nothing cut
    fit = iv.fit_design(np.eye(3)[:, :2] * 7.0, np.array([7.0, 14.0, 0.0]), ("a", "b"), 1e-10)
    assert fit["undetermined"] == [] and fit["constants"] == {"a": 1.0, "b": 2.0}


def test_fit_design_of_a_zero_design_determines_nothing():
    y = np.array([3.0, 4.0, 0.0])
    fit = iv.fit_design(np.zeros((3, 2)), y, ("a", "b"), 1e-10)
    assert fit["undetermined"] == ["a", "b"] and all(np.isnan(v) for v in fit["constants"].values())
    assert fit["residual"] == 5.0 and fit["rel_residual"] == 1.0 and fit["min_norm"] == {"a": 0.0, "b": 0.0}
    assert np.isnan(fit["cond_determined"]) and fit["cond"] == float("inf")


def test_fit_design_standard_errors_are_those_of_the_normal_equations():
    # s^2 = |r|^2 / (n - p), cov = s^2 (D^T D)^-1: written here from the normal equations, not the SVD
    D = np.array([[1.0, 0.0], [1.0, 1.0], [1.0, 3.0]]) * np.array([2.0, 0.5])
    y = np.array([1.0, 2.0, 2.5])
    fit = iv.fit_design(D, y, ("a", "b"), 1e-10)
    x = np.linalg.solve(D.T @ D, D.T @ y)
    r = D @ x - y
    se = np.sqrt(np.diag(np.linalg.inv(D.T @ D)) * (r @ r) / 1)
    np.testing.assert_allclose([fit["stderr"]["a"], fit["stderr"]["b"]], se, rtol=1e-12)
    np.testing.assert_allclose([fit["constants"]["a"], fit["constants"]["b"]], x, rtol=1e-12)
    np.testing.assert_allclose(fit["singular_values_unscaled"], np.linalg.svd(D, compute_uv=False), rtol=1e-14)
    # no spare equation (n = p): the scatter is unknown, NaN
    sq = iv.fit_design(D[:2], y[:2], ("a", "b"), 1e-10)
    assert all(np.isnan(v) for v in sq["stderr"].values()) and sq["residual"] < 1e-14


def test_check_input_measures_the_asymmetry_and_refuses_in_these_words():
    M = np.array([[2.0, 1.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 1.0]]) * 1e-3   # small: the tests are relative
    asym = np.linalg.norm(M - M.T) / np.linalg.norm(M)                         # sqrt(2) / sqrt(15)
    assert asym == pytest.approx(np.sqrt(2.0 / 15.0), rel=1e-14)
    with pytest.raises(ValueError) as e:
        iv.check_input(M, "C_M", False)
    assert str(e.value) == (f"C_M is not symmetric: |M - M^T| / |M| = {asym:.3g} > 1e-08; a stiffness is symmetric "
                            "(fit its symmetric part with fit_anyway=True)")
    a, notes = iv.check_input(M, "C_M", True)
    assert a == pytest.approx(asym, rel=1e-14)
    assert notes == [f"C_M is not symmetric: |M - M^T| / |M| = {asym:.3g} > 1e-08; its symmetric part was fitted"]
    assert iv.check_input(np.zeros((3, 3)), "C_M", False) == (0.0, [])


def test_check_input_refuses_one_negative_eigenvalue_relative_to_the_largest():
    # eigenvalues -1e-3, 2e-3, 3e-3: one negative one is enough, however small the matrix
    Q = np.linalg.qr(RNG.normal(size=(3, 3)))[0]
    M = Q @ np.diag([-1e-3, 2e-3, 3e-3]) @ Q.T
    M = (M + M.T) / 2
    with pytest.raises(ValueError) as e:
        iv.check_input(M, "C_m", False)
    ev = np.linalg.eigvalsh(M)
    assert str(e.value) == (f"C_m is not positive semi-definite: its lowest eigenvalue is {ev[0]:.6g} (largest "
                            f"|eigenvalue| {ev[-1]:.6g}); a stiffness stores no negative energy (fit it anyway with "
                            "fit_anyway=True)")
    assert f"{-1e-3:.6g}" in str(e.value) and f"{3e-3:.6g}" in str(e.value)
    _, notes = iv.check_input(M, "C_m", True)
    assert notes == [f"C_m is not positive semi-definite: its lowest eigenvalue is {ev[0]:.6g} (largest "
                     f"|eigenvalue| {ev[-1]:.6g}); fitted anyway"]
    # round-off: -1e-6 against a largest eigenvalue of 1e3 is within PSD_RTOL = 1e-8 relative (bound 1e-5)
    assert iv.check_input(np.diag([1e3, 1.0, -1e-6]), "C_M", False) == (0.0, [])


def test_sym_jk_subspace_is_for_A_only():
    fab, c = random_fabric(), random_constants()
    with pytest.raises(ValueError) as e:
        iv.invert(iv.model_matrix("C_M", c, fab), "C_M", fab, subspace="sym_jk")
    assert str(e.value) == "subspace 'sym_jk' applies to A only"
    A = iv.model_matrix("A", c, fab)
    assert iv.invert(A, "A", fab, subspace="sym_jk").subspace == "sym_jk"
    assert iv.invert(A, "A", fab, subspace="full").subspace == "full"


def test_rtol_and_subspace_and_fabric_are_refused_in_these_words():
    fab, c = random_fabric(), random_constants()
    M = iv.model_matrix("C_M", c, fab)
    for bad in (0, 0.0, 1, 1.0, 1.5, "0.1", True, None):
        with pytest.raises(ValueError) as e:
            iv.invert(M, "C_M", fab, rtol=bad)
        assert str(e.value) == f"rtol must be a number in (0, 1), got {bad!r}"
    with pytest.raises(ValueError) as e:
        iv.invert(M, "C_M", fab, subspace="half")
    assert str(e.value) == "subspace must be 'auto', 'full', 'sym_jk' or a projector matrix, got 'half'"
    A = iv.model_matrix("A", c, fab)
    # a projector of the wrong size, one asymmetric by 1e-10 where it is 0, one idempotent only to 1e-9
    P = sym_jk_projector()
    P_asym = P.copy()
    P_asym[0, 7] += 1e-10
    E = np.zeros((3, 3))
    E[0, 1] = E[1, 0] = 1e-9
    for kind, data, proj in (("A", A, np.eye(3)), ("A", A, P_asym), ("C_M", M, np.eye(3) + E)):
        with pytest.raises(ValueError) as e:
            iv.invert(data, kind, fab, subspace=proj)
        d = data.shape[0]
        assert str(e.value) == f"subspace for {kind} must be a symmetric idempotent {d}x{d} projector"
    assert iv.invert(A, "A", fab, subspace=P).subspace == "custom"
    with pytest.raises(ValueError) as e:
        iv.model_matrix("C_M", c, 3)
    assert str(e.value) == "fabric must be a Fabric or a dict of Fabric.to_dict(), got int"
    with pytest.raises(ValueError) as e:
        iv.model_matrix("C_M", c, dict(fab.to_dict(), N_p="x"))
    assert str(e.value) == "fabric['N_p'] must be a number, got 'x'"


def test_cond_determined_is_the_ratio_of_the_extreme_retained_singular_values():
    # three columns with distinct singular values once scaled to unit norm: s_max / s_min, from numpy's SVD here
    D = np.array([[1.0, 0.3, 0.1], [0.0, 1.0, 0.4], [0.0, 0.0, 1.0], [0.2, 0.0, 0.0]]) * np.array([3.0, 0.2, 7.0])
    s = np.linalg.svd(D / np.linalg.norm(D, axis=0), compute_uv=False)
    fit = iv.fit_design(D, D @ np.array([1.0, -2.0, 0.5]), ("a", "b", "c"), 1e-10)
    assert len(set(np.round(s, 6))) == 3
    assert fit["cond_determined"] == pytest.approx(s[0] / s[2], rel=1e-12)
    # a misfit smaller than 1 is still relative: rel_residual = |r| / |y| = 1 for a zero design
    small = iv.fit_design(np.zeros((3, 2)), np.array([0.3, 0.4, 0.0]), ("a", "b"), 1e-10)
    assert small["rel_residual"] == pytest.approx(1.0, rel=1e-15)


def test_fabric_dicts_are_read_key_by_key_and_refused_in_these_words():
    fab = random_fabric()
    c = random_constants()
    # Fabric.to_dict() gives the same closed forms; missing harmonic keys are 0
    for kind in ("C_M", "C_m", "A"):
        np.testing.assert_array_equal(iv.model_matrix(kind, c, fab.to_dict(), "measured"),
                                      iv.model_matrix(kind, c, fab, "measured"))
    part = dict(fab.to_dict(), harmonics_l2={"a2": fab.harmonics_l2["a2"]}, harmonics_l4={})
    full = Fabric(fab.N_p, fab.l2N_p, fab.l4N_p, fab.harmonics, dict(ZERO, a2=fab.harmonics_l2["a2"]), ZERO)
    np.testing.assert_array_equal(iv.model_matrix("A", c, part, "measured"), iv.model_matrix("A", c, full, "measured"))
    d = fab.to_dict()
    cases = [(dict(d, N_p=0.0), "fabric['N_p'] must be positive and finite, got 0.0"),
             (dict(d, harmonics=[1.0]), f"fabric['harmonics'] must be a dict with keys {notation.HARMONIC_KEYS}"),
             (dict(d, harmonics_l2={"a2": "x"}), "fabric['harmonics_l2']['a2'] must be a number, got 'x'"),
             (dict(d, harmonics_l4={"b6": float("inf")}), "fabric['harmonics_l4']['b6'] is not finite")]
    for f, words in cases:
        with pytest.raises(ValueError) as e:
            iv.model_matrix("C_M", c, f)
        assert str(e.value) == words
    with pytest.raises(ValueError) as e:
        iv.model_matrix("C_M", [1.0, 2.0], fab)
    assert str(e.value) == "C_M needs 3 constants ('K_n^M', 'K_s^M', 'K_ns^M'), got 2"
    with pytest.raises(ValueError) as e:
        iv.model_matrix("C_X", c, fab)
    assert str(e.value) == "unknown tensor kind 'C_X'; expected one of C_M, C_m, A"
