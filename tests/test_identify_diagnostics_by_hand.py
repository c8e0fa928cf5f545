"""What identify() reports beside the tensors, by hand: its refusals word for word, the diagnostics' keys and
counts, the identifiable components of A, and the anchor and orientation sensitivities against the
independent reference (tests/reference_experiments.py).

Counts by hand: a hexagonal n x m lattice of equal disks has 6 contacts per grain, 3 per grain counted once;
a grain has 3 DOFs (u1, u2, w) with rotations, 2 without (K_s = K_ns = G = 0); the periodic mode fixes the
translation of one grain (dim DOFs), the affine mode every DOF.  An FCC cell of 4 spheres has 12 contacts per
sphere, 24 counted once, 3 DOFs per sphere without rotations.  The identifiable components of A
(docs/conventions.md): with G = 0 the 2-D A sees 6 combinations psi_1(11), psi_1(12), psi_1(22), psi_2(11),
psi_2(12), psi_2(22): 21 independent entries; in 3-D with G = G_t = 0, 18 combinations: 171.
Sensitivities: M is linear in the constants, so a relative difference does not depend on their scale; the
expected values come from the reference, which relaxes by dense least squares (tolerance 1e-9 relative:
two different algorithms on a matrix of condition below 1e3 in double precision).
"""

import time

import numpy as np
import pytest

import reference_experiments as reference
from grainmech.runtime.assembly import Assembly, hexagonal, paper_assembly
from grainmech.runtime.assembly import limits
from grainmech.runtime.assembly.lattices import fcc
from grainmech.runtime.mechanics import identify as idm
from grainmech.runtime.mechanics.identify import identifiable_components, identify

KN, KS = 17.5, 8.75


def vacancy_lattice(nx, ny, vacancies, name="vacancies"):
    h = hexagonal(nx, ny)
    keep = np.ones(h.n_grains, dtype=bool)
    keep[list(vacancies)] = False
    return Assembly(centres=h.centres[keep], radii=h.radii[keep], cell=h.cell, name=name)


# ---- refusals, word for word ---------------------------------------------------------------------------


@pytest.mark.parametrize("kw,text", [
    (dict(tensors=("C_x",)), "unknown tensor 'C_x'; expected one of C_M, C_m, A"),
    (dict(tensors=()), "no tensor requested; expected some of C_M, C_m, A"),
    (dict(bc="free"), "unknown boundary mode 'free'; expected one of paper, periodic, affine"),
    (dict(method="guess"), "unknown method 'guess'; expected one of condensation, energy"),
    (dict(solver="lu"), "unknown solver 'lu'; expected one of auto, splu, cholmod, cg"),
])
def test_refusals_name_the_choice_and_the_allowed_values(kw, text):
    with pytest.raises(ValueError) as err:
        identify(paper_assembly("B"), k_n=KN, k_s=KS, **kw)
    assert err.value.args[0] == text


def test_refusals_of_what_is_not_an_assembly_and_of_k_ns_on_spheres():
    with pytest.raises(ValueError) as err:
        identify("B", k_n=KN, k_s=KS)
    assert err.value.args[0] == "identify: expected an Assembly (grainmech.runtime.assembly), got str"
    with pytest.raises(ValueError) as err:
        identify(fcc(1, 1, 1), k_n=KN, k_s=KS, k_ns=0.5)
    assert err.value.args[0] == (
        "identify: k_ns must be 0 for the 3-D assembly 'fcc 1x1x1': a sphere contact is isotropic in its tangent "
        "plane and has no K_ns (docs/conventions.md, 'Three dimensions')")
    # the text "0" is 0 as a float, so it passes the sphere rule and is refused as what it is: not a number
    with pytest.raises(ValueError, match="^k_ns must be a real number"):
        identify(fcc(1, 1, 1), k_n=KN, k_s=KS, k_ns="0")


def test_cholmod_without_scikit_sparse_is_refused_before_any_work(monkeypatch):
    monkeypatch.setattr(idm.fa, "cholmod_available", lambda: False)
    with pytest.raises(ValueError) as err:
        identify(paper_assembly("B"), k_n=KN, k_s=KS, solver="cholmod")
    assert err.value.args[0] == ("solver='cholmod' needs scikit-sparse (sksparse.cholmod), which is not importable; "
                                 "use solver='splu' or 'auto'")
    # before any work: a cell that is a floppy mode is refused for the solver first, not for its network
    with pytest.raises(ValueError) as err:
        identify(_row(4, "row 4"), k_n=KN, k_s=KS, bc="periodic", solver="cholmod")
    assert err.value.args[0].startswith("solver='cholmod' needs scikit-sparse")


def test_the_memory_refusal_names_the_assembly_the_spheres_and_the_solver_rule(monkeypatch):
    monkeypatch.setattr(limits, "machine_memory", lambda: 2**30)   # 1 GiB
    big = 200_000                                                     # spheres with solver='cg'
    need = big * limits.BYTES_PER_SPHERE_CG
    assert need > 2**30
    asm = fcc(1, 1, 1)
    monkeypatch.setattr(type(asm), "n_grains", property(lambda self: big))
    with pytest.raises(ValueError) as err:
        identify(asm, k_n=KN, k_s=KS, solver="cg")
    assert err.value.args[0] == (
        f"identify on assembly 'fcc 1x1x1': identifying {big:.3g} spheres needs about {need / 2**30:.3g} GiB "
        f"({limits.BYTES_PER_SPHERE_CG // 1000} kB per sphere with solver='cg'), more than this machine's 1 GiB")


def _row(n, name):
    """n touching disks of diameter 1 along x in a cell n x 3: closes on itself in x only (spanning rank 1)."""
    return Assembly(centres=np.c_[np.arange(n) + 0.5, np.full(n, 1.5)], radii=np.full(n, 0.5),
                    cell=np.diag([float(n), 3.0]), name=name)


@pytest.mark.parametrize("n,names", [(4, "0, 1, 2, 3"), (10, "0, 1, 2, 3, 4, 5, 6, 7, 8, 9"),
                                     (11, "0, 1, 2, 3, 4, 5, 6, 7, 8, 9, ...")])
def test_the_floppy_cell_refusal_names_at_most_ten_grains(n, names):
    from grainmech.runtime.mechanics.factor import FloppyModeError

    with pytest.raises(FloppyModeError) as err:
        identify(_row(n, f"row {n}"), k_n=KN, k_s=KS, bc="periodic", tensors=("C_M",))
    assert err.value.args[0] == (
        f"floppy mode of the whole cell: the load-bearing contact network of assembly 'row {n}' (grain(s) {names}) "
        "spans the periodic cell in 1 direction(s), not 2, so it cannot carry a macroscopic strain "
        "(bc='periodic'); only the affine bound (bc='affine') is defined")


# ---- diagnostics ---------------------------------------------------------------------------------------


def _check_times(d, wall):
    for entry in d["tensors"].values():
        assert 0.0 <= entry["solve_seconds"] <= d["seconds"]
    assert 0.0 <= d["factor_seconds"] <= d["seconds"] <= wall
    assert d["factor_seconds"] == sum(f["seconds"] for f in d["factors"])


def test_periodic_diagnostics_of_a_frictionless_hexagonal_lattice():
    t0 = time.perf_counter()
    r = identify(hexagonal(2, 2), k_n=KN, k_s=0.0, bc="periodic")
    wall = time.perf_counter() - t0
    d = r.diagnostics
    assert (r.bc, r.method) == ("periodic", "condensation")
    assert set(d) == {"assembly", "n_grains", "n_contacts", "n_contacts_found", "rattlers", "rotations", "n_dofs",
                      "bc", "method", "rotations_note", "tensors", "n_free_dofs", "factors", "solver",
                      "factor_seconds", "seconds"}
    assert (d["assembly"], d["n_grains"], d["n_contacts"], d["n_contacts_found"]) == ("hexagonal 2x2", 4, 12, 12)
    assert (d["rattlers"], d["rotations"], d["n_dofs"], d["bc"], d["method"]) == ([], False, 8, "periodic",
                                                                                    "condensation")
    assert d["rotations_note"] == ("K_s = K_ns = G = 0 on every contact: rotations carry no stiffness, "
                                   "w DOFs dropped")
    assert d["n_free_dofs"] == {"C_M": 6, "C_m": 6, "A": 6}
    for t in ("C_M", "C_m", "A"):
        e = d["tensors"][t]
        assert (e["n_free_dofs"], e["n_prescribed_dofs"], e["solver"]) == (6, 2, "splu")
        assert "energy_method" not in e and "anchor_sensitivity" not in e
        assert ("orientation_sensitivity" in e) == (t == "A")
    assert [set(f) for f in d["factors"]] == [{"solver", "n", "seconds"}]
    assert (d["factors"][0]["solver"], d["factors"][0]["n"], d["solver"]) == ("splu", 6, ["splu"])
    o = d["tensors"]["A"]["orientation_sensitivity"]
    assert set(o) == {"orientation", "alternative", "max_relative_difference", "note"}
    assert (o["orientation"], o["alternative"]) == ("upper", "right")
    assert o["note"] == ("psi.J is even in l: the periodic A depends on which end of each contact the imposed "
                         "relative displacement starts from (here: l in the upper half plane)")
    _check_times(d, wall)


def test_affine_diagnostics_have_no_free_dofs_and_say_so():
    r = identify(hexagonal(2, 2), k_n=KN, k_s=KS, bc="affine", tensors=("C_M",), method="energy")
    d = r.diagnostics
    assert (r.bc, r.method, d["bc"], d["method"]) == ("affine", "energy", "affine", "energy")
    assert "rotations_note" not in d and "dim" not in d and "rattler_rule" not in d
    e = d["tensors"]["C_M"]
    assert (e["n_free_dofs"], e["n_prescribed_dofs"], e["solver"]) == (0, 12, "none (no free DOFs)")
    assert d["solver"] == ["none (no free DOFs)"]
    assert e["energy_method"]["n_cases"] == 6           # e_I and e_I + e_J, I < J, of 3 components


def test_cg_diagnostics_list_the_iterations_of_each_solve():
    d = identify(hexagonal(2, 2), k_n=KN, k_s=KS, bc="periodic", tensors=("C_M",), solver="cg").diagnostics
    e = d["tensors"]["C_M"]
    assert d["solver"] == ["cg"] and e["solver"] == "cg"
    its = e["cg_iterations"]
    assert isinstance(its, list) and its and all(isinstance(i, int) and 0 <= i <= 9 for i in its)   # 9 free DOFs


def test_sphere_diagnostics_name_the_dimension_the_rattler_rule_and_the_rotation_note():
    t0 = time.perf_counter()
    r = identify(fcc(1, 1, 1), k_n=KN, k_s=0.0, bc="periodic", tensors=("C_M",))
    wall = time.perf_counter() - t0
    d = r.diagnostics
    assert (d["dim"], d["rattler_rule"]) == (3, "fewer than 3 contacts")
    assert (d["n_grains"], d["n_contacts"], d["n_dofs"], d["n_free_dofs"]) == (4, 24, 12, {"C_M": 9})
    assert d["rotations_note"] == "K_s = G = G_t = 0 on every contact: rotations carry no stiffness, w DOFs dropped"
    _check_times(d, wall)
    with_rot = identify(fcc(1, 1, 1), k_n=KN, k_s=KS, bc="periodic", tensors=("C_M",)).diagnostics
    assert "rotations_note" not in with_rot and with_rot["n_dofs"] == 24


def test_paper_mode_without_moved_grains_says_so_in_full():
    d = identify(paper_assembly("A"), k_n=KN, k_s=KS, bc="paper", tensors=("C_m",)).diagnostics["tensors"]["C_m"]
    assert d["no_grain_moved"] == ("every load-bearing grain is a boundary grain, so eqs. (26)-(27) move no grain: "
                                   "C_m = 0 by construction of the experiment, not a material property; use a "
                                   "larger cell or bc='periodic'")


# ---- identifiable components of A ----------------------------------------------------------------------

REPS_2D = ["111", "112", "122", "211", "212", "222"]


def test_identifiable_components_in_2d():
    assert identifiable_components(G_zero=False) == {
        "n_independent": 36, "duplicates": [], "note": "G > 0: all 36 entries of the symmetric A are independent"}
    out = identifiable_components()                      # defaults: G = 0, 2-D
    assert out == {
        "n_independent": 21,
        "independent": [f"A_{REPS_2D[i]}{REPS_2D[j]}" for i in range(6) for j in range(i, 6)],
        "duplicates": ["121 = 112 (rows and columns)", "221 = 212 (rows and columns)"],
        "note": ("G = 0: the energy sees only psi_ij,k symmetric in (j, k) (J = l l/2 symmetric, theta carries no "
                 "stiffness), so A has rank <= 6 and 21 independent combinations")}
    # rows 112 (index 1) and 121 (index 2) differ by 0.25 in one column, rows 212 and 221 are equal;
    # the largest entry 0.5: mismatch 0.25 / 0.5
    M = np.full((8, 8), 0.25)
    M[2, 3] = 0.5
    assert identifiable_components(M)["max_duplicate_mismatch"] == 0.5
    M = np.full((8, 8), 0.25)
    M[6, 3] = 0.5                                       # the same in rows 212 / 221
    assert identifiable_components(M)["max_duplicate_mismatch"] == 0.5


def test_identifiable_components_in_3d():
    assert identifiable_components(G_zero=False, dim=3) == {
        "n_independent": 378, "duplicates": [],
        "note": "G or G_t > 0: all 378 entries of the symmetric 27x27 A are independent"}
    out = identifiable_components(dim=3)
    reps = [f"{i}{j}{k}" for i in "123" for j in "123" for k in "123" if j <= k]
    assert len(reps) == 18
    assert set(out) == {"n_independent", "independent", "duplicates", "note"}
    assert out["n_independent"] == 171
    assert out["independent"] == [f"A_{reps[a]}{reps[b]}" for a in range(18) for b in range(a, 18)]
    assert out["duplicates"] == [f"{i}{k}{j} = {i}{j}{k} (rows and columns)"
                                 for i in "123" for j, k in (("2", "1"), ("3", "1"), ("3", "2"))]
    assert out["note"] == ("G = G_t = 0: the energy sees only psi_ij,k symmetric in (j, k) (J = l l/2 symmetric, "
                           "theta carries no stiffness), so A has rank <= 18 and 171 independent combinations")
    M = np.full((27, 27), 0.25)
    M[3, 0] = 0.5                                       # row 121 (index 3) against row 112 (index 1)
    assert identifiable_components(M, dim=3)["max_duplicate_mismatch"] == 0.5


def test_a_twisting_stiffness_alone_makes_every_sphere_A_entry_independent():
    r = identify(fcc(1, 1, 1), k_n=KN, k_s=KS, G=0.0, G_t=0.3, bc="periodic", tensors=("A",))
    assert r.diagnostics["tensors"]["A"]["identifiable"]["n_independent"] == 378
    r = identify(fcc(1, 1, 1), k_n=KN, k_s=KS, G=0.0, G_t=0.0, bc="periodic", tensors=("A",))
    assert r.diagnostics["tensors"]["A"]["identifiable"]["n_independent"] == 171


# ---- the result object ---------------------------------------------------------------------------------


def test_identification_to_dict_and_tensor():
    r = identify(paper_assembly("B"), k_n=KN, k_s=KS, bc="paper", tensors=("C_m",))
    d = r.to_dict()
    assert set(d) == {"bc", "method", "units", "C_M", "C_m", "A", "fabric", "diagnostics"}
    assert (d["bc"], d["method"]) == ("paper", "condensation")
    assert d["units"] == {"C_M": "GPa", "C_m": "GPa", "A": "kN"}
    assert d["C_M"] is None and d["A"] is None and d["C_m"] == r.C_m.tolist()
    assert d["diagnostics"] is r.diagnostics
    with pytest.raises(ValueError) as err:
        r.tensor("C")
    assert err.value.args[0] == "unknown tensor 'C'; expected one of C_M, C_m, A"


# ---- sensitivities against the reference ---------------------------------------------------------------


def _longest_anchors(asm):
    """The 'longest' rule of experiments.anchor_branches on a monodisperse assembly, written out: every branch
    from an adjacent boundary grain has the same length, so the tie goes to the largest angle in [0, 2 pi)."""
    x, R, cell = np.asarray(asm.centres, float), np.asarray(asm.radii, float), np.asarray(asm.cell, float)
    contacts, alive = reference.load_bearing(reference.brute_force_contacts(x, R, cell), len(R))
    bnd, nbr = reference.paper_sets(contacts, alive)
    best = {}
    for a, b, l, _ in contacts:
        for g, other, l0 in ((b, a, l), (a, b, -l)):
            if nbr[g] and bnd[other]:
                angle = np.arctan2(l0[1], l0[0]) % (2 * np.pi)
                angle = 0.0 if angle >= 2 * np.pi - 1e-12 else angle
                if g not in best or angle > best[g][0]:
                    best[g] = (angle, l0)
    out = np.full((len(R), 2), np.nan)
    for g, (_, l0) in best.items():
        out[g] = l0
    return out


class _WithAnchors:
    def __init__(self, asm, anchors):
        self.centres, self.radii, self.cell, self.anchor_branch = asm.centres, asm.radii, asm.cell, anchors


@pytest.mark.parametrize("scale", [1.0, 1e-3])
def test_anchor_sensitivity_is_the_reference_relative_difference_of_the_two_rules(scale):
    asm = vacancy_lattice(6, 6, [14])
    kn, ks = KN * scale, KS * scale
    d = identify(asm, k_n=kn, k_s=ks, bc="paper", tensors=("C_m",)).diagnostics["tensors"]["C_m"]
    assert d["anchor_rule"] == "shortest"
    s = d["anchor_sensitivity"]
    assert set(s) == {"alternative_rule", "max_relative_difference"} and s["alternative_rule"] == "longest"
    M = reference.relaxed_M(asm, "C_m", "paper", kn, ks)
    Ma = reference.relaxed_M(_WithAnchors(asm, _longest_anchors(asm)), "C_m", "paper", kn, ks)
    want = np.max(np.abs(Ma - M)) / np.max(np.abs(M))
    assert want > 0.01
    assert s["max_relative_difference"] == pytest.approx(want, rel=1e-9)


def test_anchor_sensitivity_of_a_zero_tensor_is_zero():
    # every grain of the hexagonal 2x2 cell crosses the cell edge: all are boundary grains, C_m = 0 exactly
    d = identify(hexagonal(2, 2), k_n=KN, k_s=KS, bc="paper", tensors=("C_m",)).diagnostics["tensors"]["C_m"]
    assert d["anchor_rule"] == "shortest"
    assert d["anchor_sensitivity"]["max_relative_difference"] == 0.0


@pytest.mark.parametrize("scale", [1.0, 1e-3])
def test_orientation_sensitivity_is_the_reference_relative_difference_of_the_two_half_planes(scale):
    asm = vacancy_lattice(4, 4, [5])
    kn, ks = KN * scale, KS * scale
    o = identify(asm, k_n=kn, k_s=ks, bc="periodic", tensors=("A",)).diagnostics["tensors"]["A"]
    A = reference.relaxed_M(asm, "A", "periodic", kn, ks, half_plane="upper")
    Ar = reference.relaxed_M(asm, "A", "periodic", kn, ks, half_plane="right")
    want = np.max(np.abs(Ar - A)) / np.max(np.abs(A))
    assert want > 0.01
    assert o["orientation_sensitivity"]["max_relative_difference"] == pytest.approx(want, rel=1e-9)


def test_orientation_sensitivity_of_a_zero_periodic_A_is_zero_not_nan(monkeypatch):
    # No accepted assembly has a periodic A that is exactly zero (K_n > 0 loads every contact of a spanning
    # network), so the guard of the relative difference is reached through a condensation that returns the zero
    # tensor of the right shape: 0 / 0 must read as "no difference" (0.0), not NaN and not 1.
    from grainmech.runtime.mechanics import experiments

    real = experiments.condensation
    monkeypatch.setattr(experiments, "condensation", lambda *a, **kw: 0.0 * real(*a, **kw))
    r = identify(hexagonal(2, 2), k_n=KN, k_s=KS, bc="periodic", tensors=("A",))
    assert not np.any(r.A)
    o = r.diagnostics["tensors"]["A"]["orientation_sensitivity"]
    assert o["max_relative_difference"] == 0.0


def test_periodic_C_M_of_a_bloch_system_is_the_reference_relaxed_C_M_with_one_shared_factor():
    from grainmech.runtime.mechanics.dispersion import bloch_system

    asm = vacancy_lattice(4, 4, [5])
    want = reference.relaxed_M(asm, "C_M", "periodic", KN, KS)
    for solver in ("auto", "splu"):
        bs = bloch_system(asm, k_n=KN, k_s=KS)
        got = idm.periodic_C_M(bs, solver)
        # two relaxations (Schur complement, dense least squares) of a matrix of condition below 1e3: 1e-9 relative
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())
        cache = bs.factor_cache(solver)
        assert len(cache.factors) == 1 and [f.solver for f in cache.factors] == ["splu"]
    assert len(bloch_system(asm, k_n=KN, k_s=KS).factor_cache("auto").factors) == 0     # made on first use only
    bs = bloch_system(asm, k_n=KN, k_s=KS)
    idm.periodic_C_M(bs)                                                   # the solver is 'auto' by default
    assert len(bs.factor_cache("auto").factors) == 1


def test_a_non_finite_periodic_C_M_is_an_error_naming_the_tensor_and_the_grain_count(monkeypatch):
    # a Bloch system of checked constants gives a finite C^M, so the check is reached through a condensation
    # that returns the tensor with one entry poisoned
    from grainmech.errors import NonFiniteResultError
    from grainmech.runtime.mechanics import experiments
    from grainmech.runtime.mechanics.dispersion import bloch_system

    real = experiments.condensation

    def poisoned(*args, **kwargs):
        M = real(*args, **kwargs)
        M[0, 1] = np.nan
        return M
    monkeypatch.setattr(experiments, "condensation", poisoned)
    with pytest.raises(NonFiniteResultError) as e:
        idm.periodic_C_M(bloch_system(vacancy_lattice(4, 4, [5]), k_n=KN, k_s=KS))
    assert str(e.value) == ("periodic_C_M['C_M'] has 1 non-finite entry (nan at [0, 1]) for n_grains=15; a non-finite "
                            "result is never returned as data")


def test_periodic_C_M_of_a_network_spanning_one_direction_is_a_floppy_mode_in_words():
    from grainmech.runtime.mechanics.dispersion import bloch_system
    from grainmech.runtime.mechanics.factor import FloppyModeError

    chain = Assembly(centres=np.array([[0.5, 5.0], [1.5, 5.0]]), radii=np.array([0.5, 0.5]),
                     cell=np.diag([2.0, 10.0]), name="chain")
    with pytest.raises(FloppyModeError) as e:
        idm.periodic_C_M(bloch_system(chain, k_n=KN, k_s=KS))
    assert str(e.value) == ("floppy mode of the whole cell: the load-bearing contact network spans the periodic cell "
                            "in 1 direction(s), not 2, so it cannot carry a macroscopic strain (bc='periodic')")
