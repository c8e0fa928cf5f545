"""identify(): tensors of Table 1 by the experiments of Section 3.2, both methods, inputs, CLI.

References: eq. (35) with l^2 N_p = 2 sqrt 3 for assembly A (hexagonal: 6 contacts of
length d per grain, 3 per grain counted once, cell area sqrt3/2 d^2 per grain); Table 1
of the paper; the lead's hand derivation for B (one inner grain (1,0) moved by
gamma.l0 against 4 fixed neighbours at +-60, +-120 degrees, S = sum_c K_c =
diag(kn + 3 ks, 3 kn + ks), V = 4 sqrt3 d^2, l0 = (1/2, sqrt3/2) d).
"""

import json

import numpy as np
import pytest

from grainmech.runtime import cli
from grainmech.runtime.assembly import Assembly, hexagonal, paper_assembly
from grainmech.runtime.mechanics.factor import cholmod_available
from grainmech.runtime.mechanics.identify import identify

KN, KS = 17.5, 8.75
SQ3 = np.sqrt(3.0)


def eq35_hexagonal(kn, ks):
    """Eq. (35) for the isotropic density with l^2 N_p = 2 sqrt 3 (assembly A, d = 1)."""
    return 2 * SQ3 / 8 * np.array([[3 * kn + ks, kn - ks, 0], [kn - ks, 3 * kn + ks, 0], [0, 0, kn + ks]])


def vacancy_lattice(nx, ny, vacancies):
    h = hexagonal(nx, ny)
    keep = np.ones(h.n_grains, dtype=bool)
    keep[list(vacancies)] = False
    return Assembly(centres=h.centres[keep], radii=h.radii[keep], cell=h.cell)


@pytest.mark.parametrize("bc", ["paper", "periodic", "affine"])
@pytest.mark.parametrize("method", ["condensation", "energy"])
def test_assembly_A_C_M_is_eq_35_and_table_1(bc, method):
    ident = identify(paper_assembly("A"), k_n=KN, k_s=KS, bc=bc, method=method, tensors=("C_M",))
    np.testing.assert_allclose(ident.C_M, eq35_hexagonal(KN, KS), rtol=0, atol=1e-12)
    # Table 1, assembly A: 26.5, 26.5, 11.4, 3.8 GPa (printed to 3 digits)
    np.testing.assert_allclose(np.round(ident.C_M[[0, 1, 2, 0], [0, 1, 2, 1]], 1), [26.5, 26.5, 11.4, 3.8])
    assert ident.C_m is None and ident.A is None
    assert set(ident.diagnostics["tensors"]) == {"C_M"}


@pytest.mark.parametrize("d", [1.0, 0.5])
def test_assembly_B_C_m_and_A_by_hand_and_table_1(d):
    ident = identify(paper_assembly("B", diameter=d), k_n=KN, k_s=KS, bc="paper")
    S = np.diag([KN + 3 * KS, 3 * KN + KS])
    V = 4 * SQ3 * d**2
    l0 = np.array([0.5, SQ3 / 2]) * d
    Cm = np.einsum("ik,j,l->ijkl", S, l0, l0) / V
    pairs = ((0, 0), (1, 1), (0, 1), (1, 0))
    ref = np.array([[Cm[p + q] for q in pairs] for p in pairs])
    np.testing.assert_allclose(ident.C_m, ref, rtol=0, atol=1e-12)
    # Table 1, assembly B: 1.58 (printed 1.6), 6.63, 4.74, 2.21, 2.73, 3.83 GPa, others 0
    printed = {(0, 0): 1.58, (1, 1): 6.63, (2, 2): 4.74, (3, 3): 2.21, (0, 2): 2.73, (1, 3): 3.83}
    for (i, j), v in printed.items():
        assert round(ident.C_m[i, j], 2) == v
    mask = np.ones((4, 4), bool)
    for i, j in printed:
        mask[i, j] = mask[j, i] = False
    assert np.max(np.abs(ident.C_m[mask])) < 1e-12
    # A_ijklmn = S_il J0_jk J0_mn / V (the neighbour moved by psi.J0), scaling with d^2
    J0 = np.outer(l0, l0) / 2
    A = np.einsum("il,jk,mn->ijklmn", S, J0, J0) / V
    np.testing.assert_allclose(ident.A, A.reshape(8, 8), rtol=0, atol=1e-12)
    # the same three entries written out (J0 = d^2/8 [[1, sqrt3], [sqrt3, 3]]): A_111111 = S_11 J0_11^2 / V,
    # A_222222 = S_22 J0_22^2 / V, A_122122 = S_11 J0_22^2 / V; docs/experiments.md quotes them as
    # 0.0987, 1.243 and 0.888 d^2 kN
    hand = np.array([KN + 3 * KS, 9 * (3 * KN + KS), 9 * (KN + 3 * KS)]) / (256 * SQ3) * d**2
    np.testing.assert_allclose([ident.A[0, 0], ident.A[7, 7], ident.A[3, 3]], hand, rtol=1e-12)
    np.testing.assert_allclose(hand / d**2, [0.0987, 1.243, 0.888], atol=5e-4)
    # C^M of B: 3/4 of A's (conventions), printed 19.9, 8.5, 2.8 GPa
    np.testing.assert_allclose(ident.C_M, 0.75 * eq35_hexagonal(KN, KS), atol=1e-12)


@pytest.mark.parametrize("bc", ["paper", "periodic", "affine"])
def test_energy_and_condensation_agree(bc):
    asm = vacancy_lattice(8, 8, [18, 27, 45])
    kw = dict(k_n=KN, k_s=KS, k_ns=1.0, G=0.3, bc=bc, solver="splu")
    a = identify(asm, method="condensation", **kw)
    b = identify(asm, method="energy", **kw)
    for name in ("C_M", "C_m", "A"):
        Ma, Mb = a.tensor(name), b.tensor(name)
        np.testing.assert_allclose(Mb, Ma, rtol=0, atol=1e-9 * np.max(np.abs(Ma)))
        np.testing.assert_array_equal(Ma, Ma.T)
        em = b.diagnostics["tensors"][name]["energy_method"]
        n = Ma.shape[0]
        assert em["rank"] == em["n_unknowns"] == n * (n + 1) // 2
        assert len(em["singular_values"]) == em["n_unknowns"]


def test_G_zero_makes_A_rows_112_121_identical_and_G_positive_does_not():
    asm = vacancy_lattice(8, 8, [18, 27, 45])
    i112, i121, i212, i221 = 1, 2, 5, 6
    for bc in ("paper", "periodic"):
        a = identify(asm, k_n=KN, k_s=KS, bc=bc, tensors=("A",))
        np.testing.assert_allclose(a.A[i112], a.A[i121], atol=1e-12)
        np.testing.assert_allclose(a.A[i212], a.A[i221], atol=1e-12)
        ident = a.diagnostics["tensors"]["A"]["identifiable"]
        assert ident["n_independent"] == 21 and len(ident["independent"]) == 21
        assert np.linalg.matrix_rank(a.A, tol=1e-9 * np.max(np.abs(a.A))) <= 6
    g = identify(asm, k_n=KN, k_s=KS, G=0.5, bc="periodic", tensors=("A",))
    assert np.max(np.abs(g.A[i112] - g.A[i121])) > 1e-6
    assert g.diagnostics["tensors"]["A"]["identifiable"]["n_independent"] == 36


def test_rattlers_are_reported():
    base = vacancy_lattice(4, 4, [5])
    site, nb = hexagonal(4, 4).centres[5], hexagonal(4, 4).centres[4]
    x = site + 0.3 * (nb - site) / np.linalg.norm(nb - site)       # touches grain 4 only
    asm = Assembly(centres=np.vstack([base.centres, x]), radii=np.append(base.radii, 0.2), cell=base.cell)
    ident = identify(asm, k_n=KN, k_s=KS, bc="periodic")
    assert ident.diagnostics["rattlers"] == [asm.n_grains - 1]
    assert ident.diagnostics["n_contacts"] == ident.diagnostics["n_contacts_found"] - 1
    ref = identify(base, k_n=KN, k_s=KS, bc="periodic")
    np.testing.assert_allclose(ident.C_M, ref.C_M, atol=1e-10)
    assert ident.fabric.N_p == pytest.approx(ref.fabric.N_p)


def test_floppy_assembly_raises_a_clear_error():
    chain = Assembly(centres=np.c_[np.arange(6) + 0.5, np.full(6, 2.0)], radii=np.full(6, 0.5),
                     cell=np.diag([6.0, 5.0]))
    with pytest.raises(ValueError, match="floppy mode"):
        identify(chain, k_n=KN, k_s=KS, bc="periodic")


def test_per_contact_arrays_equal_scalars():
    asm = vacancy_lattice(4, 4, [5, 10])
    a = identify(asm, k_n=KN, k_s=KS, bc="periodic")
    from grainmech.runtime.mechanics.contacts import find_contacts

    c = find_contacts(asm.centres, asm.radii, asm.cell)
    b = identify(asm, k_n=np.full(c.n_contacts, KN), k_s=np.full(c.n_contacts, KS), bc="periodic", contacts=c)
    for name in ("C_M", "C_m", "A"):
        np.testing.assert_allclose(b.tensor(name), a.tensor(name), atol=1e-12)


def test_anchor_and_orientation_sensitivity_reported():
    asm = vacancy_lattice(8, 8, [18, 27, 45])
    d = identify(asm, k_n=KN, k_s=KS, bc="paper").diagnostics["tensors"]
    for name in ("C_m", "A"):
        assert d[name]["anchor_rule"] == "shortest"
        assert d[name]["anchor_sensitivity"]["max_relative_difference"] > 0
    own = identify(paper_assembly("B"), k_n=KN, k_s=KS, bc="paper").diagnostics["tensors"]
    assert own["C_m"]["anchor_rule"] == "assembly" and "anchor_sensitivity" not in own["C_m"]
    per = identify(asm, k_n=KN, k_s=KS, bc="periodic", tensors=("A",)).diagnostics["tensors"]["A"]
    assert "max_relative_difference" in per["orientation_sensitivity"]


def test_shared_factorisation_and_solver_reported():
    asm = vacancy_lattice(8, 8, [18, 27, 45])
    for bc in ("periodic", "paper"):
        d = identify(asm, k_n=KN, k_s=KS, bc=bc, solver="splu").diagnostics
        assert len(d["factors"]) == 1 and d["solver"] == ["splu"]
    d = identify(asm, k_n=KN, k_s=KS, bc="periodic", solver="auto").diagnostics
    assert d["solver"] == (["cholmod"] if cholmod_available() else ["splu"])


@pytest.mark.skipif(cholmod_available(), reason="scikit-sparse is installed")
def test_cholmod_requested_without_scikit_sparse_is_an_error():
    with pytest.raises(ValueError, match="scikit-sparse"):
        identify(paper_assembly("A"), k_n=KN, k_s=KS, solver="cholmod")


@pytest.mark.parametrize("kw, word", [
    (dict(k_n=-1.0, k_s=KS), "K_n > 0"),
    (dict(k_n=KN, k_s=-1.0), "K_s >= 0"),
    (dict(k_n=KN, k_s=KS, k_ns=13.0), "K_ns"),
    (dict(k_n=KN, k_s=KS, G=-0.1), "G >= 0"),
    (dict(k_n=np.inf, k_s=KS), "finite"),
    (dict(k_n=KN, k_s=KS, tensors=("C_M", "B")), "C_M, C_m, A"),
    (dict(k_n=KN, k_s=KS, bc="kinematic"), "paper, periodic, affine"),
    (dict(k_n=KN, k_s=KS, method="guess"), "condensation, energy"),
    (dict(k_n=KN, k_s=KS, solver="magic"), "auto, splu, cholmod"),
])
def test_bad_input_is_rejected(kw, word):
    with pytest.raises(ValueError, match=word):
        identify(paper_assembly("A"), **kw)


def test_to_dict_is_json():
    ident = identify(paper_assembly("B"), k_n=KN, k_s=KS, method="energy")
    d = json.loads(json.dumps(ident.to_dict()))
    np.testing.assert_allclose(d["C_m"], ident.C_m)
    assert d["units"]["A"] == "kN" and d["fabric"]["N_p"] > 0


def test_cli_identify_json_and_table(capsys):
    assert cli.main(["identify", "--assembly", "B", "--tensors", "C_m", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["C_M"] is None and round(out["C_m"][0][0], 2) == 1.58
    assert cli.main(["identify", "--assembly", "A", "--bc", "periodic", "--tensors", "C_M,A"]) == 0
    text = capsys.readouterr().out
    assert "C^M [GPa]" in text and "26.52" in text and "A [N]" in text
    assert cli.main(["identify", "--assembly", "A", "--bc", "nope"]) == 1
    assert "paper, periodic, affine" in capsys.readouterr().err


def test_stiffness_constants_must_be_real_numbers_not_text_booleans_or_complex():
    # np.asarray("17.5", dtype=float) and float(True) would silently turn these into stiffnesses
    for bad in ("17.5", True, 17.5 + 0j):
        with pytest.raises(ValueError, match="k_n must be a real number"):
            identify(paper_assembly("B"), k_n=bad, k_s=8.75)


def test_identify_refuses_what_is_not_an_assembly():
    with pytest.raises(ValueError, match="expected an Assembly"):
        identify(None, k_n=17.5, k_s=8.75)


def test_paper_mode_without_moved_grains_says_the_zero_is_by_construction():
    # assembly A: every grain is a boundary grain (conventions), so eqs. (26)-(27) move nothing and C^m = A = 0
    # exactly, as Table 1 prints; the diagnostics must say that this zero is not a material property
    r = identify(paper_assembly("A"), k_n=17.5, k_s=8.75, bc="paper")
    assert np.all(r.C_m == 0) and np.all(r.A == 0)
    for t in ("C_m", "A"):
        assert "move no grain" in r.diagnostics["tensors"][t]["no_grain_moved"]
    assert "no_grain_moved" not in r.diagnostics["tensors"]["C_M"]
    # B has free grains: no such note
    rb = identify(paper_assembly("B"), k_n=17.5, k_s=8.75, bc="paper", tensors=("C_m",))
    assert "no_grain_moved" not in rb.diagnostics["tensors"]["C_m"]


def _strip_cell(n_rows: int = 2):
    # rows of touching disks along x (period 4 d), separated by a gap in y: the network closes on
    # itself across the cell in x only (a hand-built case: the rank of its windings is 1)
    d = 1.0
    x = np.arange(4) * d + d / 2
    centres = np.array([[xi, 1.0 + 3.0 * j] for j in range(n_rows) for xi in x])
    return Assembly(centres=centres, radii=np.full(len(centres), d / 2), cell=np.diag([4 * d, 3.0 * n_rows]),
                    name="strips")


def test_spanning_rank_counts_the_directions_the_network_closes_in():
    from grainmech.runtime.mechanics.contacts import find_contacts, spanning_rank

    strips = _strip_cell()
    assert spanning_rank(find_contacts(strips.centres, strips.radii, strips.cell), strips.n_grains) == 1
    for asm in (paper_assembly("A"), paper_assembly("B"), hexagonal(4, 4)):
        assert spanning_rank(find_contacts(asm.centres, asm.radii, asm.cell), asm.n_grains) == 2


@pytest.mark.parametrize("bc", ["periodic", "paper"])
def test_a_network_that_does_not_span_the_cell_is_a_floppy_mode_not_a_number(bc):
    from grainmech.runtime.mechanics.factor import FloppyModeError

    with pytest.raises(FloppyModeError, match="spans the periodic cell in 1 direction"):
        identify(_strip_cell(), k_n=17.5, k_s=8.75, bc=bc, tensors=("C_M",))
    # the affine bound stays defined (every grain follows the imposed field)
    r = identify(_strip_cell(), k_n=17.5, k_s=8.75, bc="affine", tensors=("C_M",))
    assert np.isfinite(r.C_M).all()
