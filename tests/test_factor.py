"""The factorisation backend ``Factor`` / ``FactorCache`` (runtime/mechanics/factor.py) on small hand-made matrices.

References: matrices whose solution, fill and singular directions are known by hand (diagonal and
block-diagonal ``K`` with one 2x2 block), numpy's dense solve, and the words of the refusals as
documented in the docstrings.  The experiments' use of the backend is tested in test_experiments.py.
"""

import numpy as np
import pytest
import scipy.sparse as sp

from grainmech.runtime.mechanics import factor
from grainmech.runtime.mechanics.factor import Factor, FactorCache, FloppyModeError

needs_cholmod = pytest.mark.skipif(not factor.cholmod_available(), reason="scikit-sparse (CHOLMOD) not installed")

TAIL = (". The load-bearing assembly has a floppy mode (a mechanism); add contacts or shear/rotational "
        "stiffness, or remove those grains.")


def _with_block(n, i, block, diag=2.0):
    """diag * I [n, n] with the 2x2 ``block`` at DOFs i, i + 1 (CSC)."""
    K = sp.lil_matrix((n, n))
    K.setdiag(diag)
    K[i:i + 2, i:i + 2] = block
    return K.tocsc()


def _spd(n, seed):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.2, random_state=rng)
    return sp.csc_matrix(A @ A.T + sp.diags(rng.uniform(0.5, 2.0, n)))


def test_refusals_of_the_solver_name_have_exact_words(monkeypatch):
    K = sp.identity(3, format="csc")
    with pytest.raises(ValueError, match=r"^unknown solver 'lu'; expected one of auto, splu, cholmod, cg$"):
        Factor(K, "lu")
    monkeypatch.setattr(factor, "cholmod_available", lambda: False)
    with pytest.raises(ValueError, match=r"^solver='cholmod' needs scikit-sparse \(sksparse\.cholmod\), which is "
                                         r"not importable; use solver='splu' or 'auto'$"):
        Factor(K, "cholmod")
    f = Factor(K, "auto")                           # auto without CHOLMOD: SuperLU
    assert f.solver == "splu" and not f.iterative


def test_cholmod_available_is_false_when_the_import_fails(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_sksparse(name, *a, **k):
        if name.startswith("sksparse"):
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_sksparse)
    assert factor.cholmod_available() is False


def test_an_empty_system_solves_to_zeros_of_the_right_hand_sides_shape():
    f = Factor(sp.csc_matrix((0, 0)), "splu")
    assert f.n == 0 and f.solver == "none" and f.dof_names.shape == (0,)
    for rhs in (np.zeros(0), np.zeros((0, 4)), np.zeros((0, 2), dtype=int)):
        x = f.solve(rhs)
        assert x.shape == rhs.shape and x.dtype == float


@pytest.mark.parametrize("solver", ["splu", "cg"])
def test_a_single_dof_is_solved(solver):
    f = Factor(sp.csc_matrix(np.array([[4.0]])), solver)
    np.testing.assert_allclose(f.solve(np.array([2.0])), [0.5], rtol=1e-12)
    np.testing.assert_allclose(f.solve(np.array([[2.0, -8.0]])), [[0.5, -2.0]], rtol=1e-12)


@pytest.mark.parametrize("solver", ["splu", "cg"])
def test_solve_and_apply_match_numpy_for_vectors_blocks_and_integer_input(solver):
    K = _spd(30, 1)
    Kd = K.toarray()
    f = Factor(K, solver)
    assert f.n == 30 and f.solver == solver and f.iterative == (solver == "cg")
    b = np.arange(30) - 7                                    # integer right-hand side
    x = f.solve(b)
    assert x.shape == (30,) and x.dtype == float
    np.testing.assert_allclose(x, np.linalg.solve(Kd, b.astype(float)), rtol=1e-8, atol=1e-10)
    B = np.random.default_rng(2).standard_normal((30, 3))
    X = f.solve(B)
    assert X.shape == (30, 3)
    np.testing.assert_allclose(X, np.linalg.solve(Kd, B), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(f.apply(B), Kd @ B, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(f.apply(B[:, 0]), Kd @ B[:, 0], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(f.K.toarray(), Kd, rtol=1e-14, atol=0)
    np.testing.assert_allclose(f.Ks.diagonal(), 1.0, rtol=1e-14)   # Jacobi scaled: unit diagonal
    np.testing.assert_allclose(f.scale, 1.0 / np.sqrt(np.diag(Kd)), rtol=1e-15)
    assert f.seconds >= 0.0
    if solver == "cg":
        assert len(f.iterations) == 2 and all(it > 0 for it in f.iterations)
    else:
        assert f.iterations == []


def test_superlu_fill_of_a_block_diagonal_matrix_by_hand():
    # 8x8 diagonal with one 2x2 block: L and U each hold the 8 diagonal entries and one off-diagonal entry
    f = Factor(_with_block(8, 4, [[3.0, 1.0], [1.0, 3.0]]), "splu")
    assert f.fill_nnz == 18
    assert Factor(sp.diags(np.arange(1.0, 6.0)).tocsc(), "splu").fill_nnz == 10


def test_dofs_without_stiffness_are_named_by_grain():
    # zero, negative and NaN diagonals: DOF names 30..35 at 3 DOFs per grain are grains 10 and 11
    K = sp.diags([1.0, 0.0, 1.0, -1.0, np.nan, 1.0]).tocsc()
    with pytest.raises(FloppyModeError) as info:
        Factor(K, "splu", dof_names=np.arange(30, 36))
    assert str(info.value) == ("the stiffness matrix of the 6 free DOFs is singular (DOFs with no stiffness at all): "
                               "3 near-zero pivot(s) at DOFs of grain(s) 10, 11" + TAIL)
    with pytest.raises(FloppyModeError, match=r"grain\(s\) 5, 7, 8" + "\\."):
        Factor(K, "splu", dof_names=np.array([0, 10, 2, 14, 17, 3]), dofs_per_grain=2)


def test_more_than_twenty_grains_are_cut_with_dots():
    n = 25
    K = sp.diags(np.zeros(n)).tocsc()
    with pytest.raises(FloppyModeError) as info:
        Factor(K, "splu", dof_names=3 * np.arange(n))
    msg = str(info.value)
    assert ("25 near-zero pivot(s) at DOFs of grain(s) " + ", ".join(str(g) for g in range(20)) + " ..." + TAIL) in msg
    with pytest.raises(FloppyModeError) as info:
        Factor(sp.diags(np.zeros(20)).tocsc(), "splu", dof_names=3 * np.arange(20))
    assert ", ".join(str(g) for g in range(20)) + TAIL in str(info.value)


def test_an_exactly_singular_block_is_named_by_its_null_mode():
    # [[3, 3], [3, 3]] at DOFs 4, 5: LU's second pivot is exactly 0; the null vector (1, -1) moves DOFs 4 and 5,
    # named 14 and 15, i.e. grains 4 and 5 at 3 DOFs per grain
    K = _with_block(8, 4, [[3.0, 3.0], [3.0, 3.0]])
    with pytest.raises(FloppyModeError) as info:
        Factor(K, "splu", dof_names=np.arange(10, 18))
    assert str(info.value) == ("the stiffness matrix of the 8 free DOFs is singular (SuperLU: Factor is exactly "
                               "singular): a null mode (shifted inverse iteration) moving grain(s) 4, 5" + TAIL)


def test_null_mode_positions_by_hand():
    # K = diag(1, 1, 1, 1, 1) + a rank-one block: the near-null vector of [[1, 1], [1, 1]] at DOFs 1, 3 is
    # (1, -1)/sqrt 2 there; every other DOF has unit stiffness, its component decays by 1e-8 per iteration
    K = sp.lil_matrix((5, 5))
    K.setdiag(1.0)
    K[1, 3] = K[3, 1] = 1.0
    assert list(factor.null_mode(K.tocsc())) == [1, 3]
    # a null DOF of a large stiffness: eps is relative to the largest diagonal entry
    K2 = sp.diags([1e6, 1e6, 0.0, 1e6]).tocsc()
    assert list(factor.null_mode(K2)) == [2]
    # and at a tiny stiffness scale (1e-9): a shift of 1e-8 absolute, or 1e-8 / 1e-9, would swamp K itself
    assert list(factor.null_mode(1e-9 * K.tocsc())) == [1, 3]
    # a stiffness at exactly the shift 1e-8 (of the largest diagonal entry, 1): K + eps I stays regular
    pos = factor.null_mode(sp.diags([1.0, 1e-8, 0.0]).tocsc())
    assert 2 in pos and 0 not in pos
    # at 1e-15 the inverse iteration amplifies by 1e23 a step: the iterate is normalised every step
    assert list(factor.null_mode(1e-15 * K.tocsc())) == [1, 3]
    # K = I - v v^T / |v|^2 with v = (1, 1, 1, 1, 0.15): DOF 4 moves by 0.15 of the others, above the cut at
    # 0.1 of the largest component of the unit null vector (0.075 against 0.050)
    v = np.array([1.0, 1.0, 1.0, 1.0, 0.15])
    assert list(factor.null_mode(sp.csc_matrix(np.eye(5) - np.outer(v, v) / (v @ v)))) == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("solver, delta, floppy", [
    ("splu", 1e-13, True), ("splu", 1e-11, False),
    pytest.param("cholmod", 1e-13, True, marks=needs_cholmod),
    pytest.param("cholmod", 1e-9, False, marks=needs_cholmod)])
def test_the_pivot_test_is_on_the_jacobi_scaled_matrix_at_1e_12(solver, delta, floppy):
    # the block 1e6 [[1, 1 - delta], [1 - delta, 1]] (scaled: [[1, 1 - delta], ...]) has the scaled pivot
    # 1 - (1 - delta)^2 = 2 delta: 2e-13 is below PIVOT_TOL = 1e-12, 2e-11 is not (unscaled it would be 2e-5);
    # for CHOLMOD the pivot is the square of L's diagonal entry (at 2e-11, conditioning 1e11, CHOLMOD's
    # residual 2e-7 is refused by the residual bound; 2e-9 solves to it)
    K = _with_block(8, 4, 1e6 * np.array([[1.0, 1.0 - delta], [1.0 - delta, 1.0]]))
    name = {"splu": "SuperLU", "cholmod": "CHOLMOD"}[solver]
    if floppy:
        with pytest.raises(FloppyModeError) as info:
            Factor(K, solver, dofs_per_grain=1)
        msg = str(info.value)
        assert msg.startswith(f"the stiffness matrix of the 8 free DOFs is singular ({name} pivots of the "
                              "Jacobi-scaled matrix below 1e-12): 1 near-zero pivot(s) at DOFs of grain(s) ")
        assert msg.endswith(TAIL)
        assert msg[:-len(TAIL)].rsplit(" ", 1)[1] in ("4", "5")   # one DOF of the block, by its original index
    else:
        f = Factor(K, solver, dofs_per_grain=1)
        assert f.solver == solver
        b = np.ones(8)
        np.testing.assert_allclose(f.apply(f.solve(b)), b, rtol=0, atol=1e-8)


def test_the_pivot_is_named_by_the_original_index_under_a_reordering():
    # a dense 6x6 SPD matrix with the singular pair at DOFs 0, 1: SuperLU orders the columns, and the small
    # pivot's column is mapped back to DOF 0 or 1 (never to a position in the permuted order)
    rng = np.random.default_rng(0)
    A = rng.standard_normal((6, 6))
    K = A @ A.T + 6 * np.eye(6)
    K[0, :], K[:, 0] = K[1, :], K[:, 1]                     # row and column 0 := row and column 1
    K[0, 0] = K[1, 1] * (1 + 1e-14)
    Ks = sp.csc_matrix(K)
    with pytest.raises(FloppyModeError) as info:
        Factor(Ks, "splu", dofs_per_grain=1)
    grains = str(info.value)[:-len(TAIL)].rsplit("grain(s) ", 1)[1]
    assert set(grains.split(", ")) <= {"0", "1"}


def test_superlu_memory_errors_say_what_to_install(monkeypatch):
    import scipy.sparse.linalg as sla

    def boom(*a, **k):
        raise MemoryError("out of memory")

    monkeypatch.setattr(sla, "splu", boom)
    with pytest.raises(factor.SuperLULimitError) as info:
        Factor(sp.identity(5, format="csc") * 2.0, "splu")
    assert str(info.value) == (
        "SuperLU could not factor the 5 free DOFs (MemoryError: out of memory); it needs about 16 GB at 1e6 grains "
        "(3e6 DOFs), a sparse Cholesky half that. Install the optional one (pip install '.[fast]': scikit-sparse's "
        "CHOLMOD, needs libsuitesparse-dev) and use solver='auto' or 'cholmod', or identify on a smaller assembly.")
    assert isinstance(info.value.__cause__, MemoryError)


def test_a_residual_above_1e_8_is_refused_with_its_value():
    K = sp.diags([1.0, 4.0, 9.0]).tocsc()
    f = Factor(K, "splu")
    b = np.array([1.0, 4.0, 9.0])
    np.testing.assert_allclose(f.solve(b), np.ones(3), rtol=1e-15)
    # a solve off by 0.5 in the first component: residual |K dx| / |b| = 0.5 / sqrt(98)
    f._solve = lambda rhs: np.array([1.5, 1.0, 1.0])
    with pytest.raises(FloppyModeError) as info:
        f.solve(b)
    assert str(info.value) == (f"the solve of K_ff has a relative residual {0.5 / np.sqrt(98.0):.2e} > 1e-08: "
                               "K_ff is (nearly) singular, a floppy mode")
    # the bound is relative: the same error on a right-hand side 1e3 times smaller is refused too
    f._solve = lambda rhs: np.array([1.5e-3, 1e-3, 1e-3])
    with pytest.raises(FloppyModeError, match=rf"relative residual {0.5 / np.sqrt(98.0):.2e} > 1e-08"):
        f.solve(1e-3 * b)
    # just inside the bound: 0.5e-8 relative
    f._solve = lambda rhs: np.array([1.0 + 0.5e-8 * np.sqrt(98.0), 1.0, 1.0])
    f.solve(b)
    # a zero right-hand side has no relative residual: its exact solution zero is returned
    f._solve = lambda rhs: np.zeros(3)
    np.testing.assert_array_equal(f.solve(np.zeros(3)), np.zeros(3))


def test_cg_breakdown_is_a_floppy_mode_error_naming_the_free_dofs():
    # diag(1, 1, 0) passes the diagonal test only with a tiny positive entry; make it singular off the diagonal
    K = _with_block(6, 2, [[1.0, 1.0], [1.0, 1.0]])
    b = np.zeros(6)
    b[2] = 1.0                                               # a load on the null vector (1, -1)/sqrt 2
    f = Factor(K, "cg")
    with pytest.raises(FloppyModeError, match=r"^the 6 free DOFs: CG broke down"):
        f.solve(b)


def test_cg_with_a_coarse_space_uses_the_two_level_preconditioner():
    from grainmech.runtime.mechanics.cg import TwoLevel

    K = _spd(40, 5)
    coarse = sp.csr_matrix(np.random.default_rng(6).standard_normal((40, 4)))
    f = Factor(K, "cg", coarse=coarse)
    assert isinstance(f._precondition, TwoLevel) and f._precondition.n_coarse == 4
    # the coarse space of the scaled matrix S K S is S^-1 coarse
    sc = 1.0 / np.sqrt(K.diagonal())
    np.testing.assert_allclose(f._precondition.P.toarray(), coarse.toarray() / sc[:, None], rtol=1e-14)
    b = np.arange(40.0)
    np.testing.assert_allclose(f.solve(b), np.linalg.solve(K.toarray(), b), rtol=1e-8, atol=1e-10)
    assert Factor(K, "cg")._precondition is None


def test_factor_cache_one_factor_per_partition_and_cg_gets_the_rigid_aggregates():
    from grainmech.runtime.assembly import hexagonal
    from grainmech.runtime.mechanics import experiments as ex
    from grainmech.runtime.mechanics.cg import TwoLevel, rigid_aggregates
    from grainmech.runtime.mechanics.contacts import find_contacts
    from grainmech.runtime.mechanics.stiffness import contact_stiffness

    a = hexagonal(4, 4)
    c = find_contacts(a.centres, a.radii, a.cell)
    s = ex.build_system(a.centres, a.radii, a.area, c, contact_stiffness(c.n_contacts, 17.5, 8.75, 1.0, 0.2))
    periodic = ex.make_experiment(s, "C_M", "periodic")
    affine = ex.make_experiment(s, "C_M", "affine")
    cache = FactorCache(s, "splu")
    f1 = cache.get(periodic)
    assert cache.get(ex.make_experiment(s, "A", "periodic")) is f1      # the same partition
    f2 = cache.get(affine)
    assert cache.factors == [f1, f2] and f1.solver == "splu"
    free = s.dofs[~periodic.prescribed]
    np.testing.assert_array_equal(f1.dof_names, free)
    assert f1.dofs_per_grain == 3
    np.testing.assert_allclose(f1.K.toarray(), s.S.toarray()[np.ix_(free, free)], rtol=1e-14, atol=1e-14)
    assert f2.n == 0 and f2.solver == "none"                          # affine: every DOF prescribed
    # the default solver is 'auto': CHOLMOD when importable, else SuperLU
    assert FactorCache(s).get(periodic).solver == ("cholmod" if factor.cholmod_available() else "splu")
    assert FactorCache(s, "cg").get(affine).n == 0                     # an empty coarse space, no solve
    g = FactorCache(s, "cg").get(periodic)
    assert g.solver == "cg" and isinstance(g._precondition, TwoLevel)
    P = rigid_aggregates(s.centres, free, 3).toarray()
    np.testing.assert_allclose(g._precondition.P.toarray(), P * np.sqrt(f1.K.diagonal())[:, None], rtol=1e-12,
                               atol=1e-14)




@needs_cholmod
def test_cholmod_names_the_null_mode_of_a_matrix_that_is_not_positive_definite():
    # CHOLMOD stops at the zero pivot of [[3, 3], [3, 3]] (not positive definite): the null vector (1, -1) at
    # DOFs 4, 5 (named 14, 15: grains 4 and 5) is found by the shifted inverse iteration
    K = _with_block(8, 4, [[3.0, 3.0], [3.0, 3.0]])
    with pytest.raises(FloppyModeError) as info:
        Factor(K, "cholmod", dof_names=np.arange(10, 18))
    msg = str(info.value)
    assert msg.startswith("the stiffness matrix of the 8 free DOFs is singular (CHOLMOD: ")
    assert msg.endswith("): a null mode (shifted inverse iteration) moving grain(s) 4, 5" + TAIL)


@needs_cholmod
def test_cholmod_names_the_negative_pivot_of_an_indefinite_matrix_without_converting_the_factor(monkeypatch):
    # [[1, 2], [2, 1]] at DOFs 4, 5 has the pivots 1 and 1 - 2^2 = -3 (by hand): CHOLMOD's simplicial LDL' of this
    # small matrix does not stop there, D holds -3, and the pivot test names grain 5 from it alone
    import sksparse.cholmod

    real = sksparse.cholmod.cholesky

    class Unconverted:                   # the factor, with its conversion to a simplicial L refused
        def __init__(self, f):
            self.f = f

        def __getattr__(self, name):
            if name in ("L", "L_D", "LD"):
                raise AssertionError("the pivot test must not convert the factor")
            return getattr(self.f, name)

    monkeypatch.setattr(sksparse.cholmod, "cholesky", lambda A: Unconverted(real(A)))
    K = _with_block(8, 4, [[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(FloppyModeError) as info:
        Factor(K, "cholmod", dof_names=np.arange(10, 18))
    assert str(info.value).startswith("the stiffness matrix of the 8 free DOFs is singular (CHOLMOD pivots of the "
                                      "Jacobi-scaled matrix below 1e-12): 1 near-zero pivot(s) at DOFs of grain(s) 5.")


def test_twenty_one_grains_are_cut_with_dots():
    with pytest.raises(FloppyModeError) as info:
        Factor(sp.diags(np.zeros(21)).tocsc(), "splu", dof_names=3 * np.arange(21))
    assert ", ".join(str(g) for g in range(20)) + " ..." + TAIL in str(info.value)


def test_factor_cache_of_spheres_names_grains_by_six_dofs():
    from grainmech.runtime.assembly.lattices import fcc
    from grainmech.runtime.mechanics import experiments as ex
    from grainmech.runtime.mechanics.contacts import find_contacts
    from grainmech.runtime.mechanics.stiffness import contact_stiffness

    a = fcc(2, 2, 2)
    c = find_contacts(a.centres, a.radii, a.cell)
    s = ex.build_system(a.centres, a.radii, a.volume, c,
                        contact_stiffness(c.n_contacts, 17.5, 8.75, 0.0, 0.3, G_t=0.1, dim=3))
    f = FactorCache(s, "splu").get(ex.make_experiment(s, "C_M", "periodic"))
    assert s.dof_per_grain == 6 and f.dofs_per_grain == 6


def test_superlu_orders_an_arrow_matrix_by_minimum_degree_without_fill():
    # an arrow (one hub coupled to 49 leaves), renumbered at random: minimum degree eliminates the leaves
    # first and the hub last, so L and U keep the pattern: 50 diagonal + 49 hub entries each, 4 n - 2 in all
    # (the natural or a column ordering of A^T A, which is dense here, fills L and U)
    n = 50
    A = sp.lil_matrix((n, n))
    A.setdiag(float(n))
    A[0, 1:] = 1.0
    A[1:, 0] = 1.0
    p = np.random.default_rng(0).permutation(n)
    K = sp.csc_matrix(A.tocsc()[p][:, p])
    assert Factor(K, "splu").fill_nnz == 4 * n - 2


@needs_cholmod
def test_auto_chooses_cholmod_when_it_is_importable():
    f = Factor(_spd(20, 3), "auto")
    assert f.solver == "cholmod"
    b = np.arange(20.0)
    np.testing.assert_allclose(f.solve(b), np.linalg.solve(_spd(20, 3).toarray(), b), rtol=1e-8)


def test_an_integer_matrix_is_factored_as_floats():
    # K = [[2, 1], [1, 2]] as integers: K^-1 (3, 3) = (1, 1)
    f = Factor(sp.csc_matrix(np.array([[2, 1], [1, 2]])), "splu")
    np.testing.assert_allclose(f.solve(np.array([3.0, 3.0])), [1.0, 1.0], rtol=1e-14)


def test_the_default_solver_is_auto_and_the_factorisation_time_is_measured():
    import time

    K = _spd(20, 3)
    t0 = time.perf_counter()
    f = Factor(K)
    elapsed = time.perf_counter() - t0
    assert f.solver == ("cholmod" if factor.cholmod_available() else "splu")
    assert 0.0 <= f.seconds <= elapsed                     # a part of the constructor's own time
