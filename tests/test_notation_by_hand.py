"""The index orders and matrix packing of the conventions (derive/notation.py) by hand: leading batch
dimensions, object arrays of sympy expressions, the component names and their inverse, and the refusals.

By hand (docs/conventions.md, "Tensors and their matrix forms"): the Voigt pairs of 2-D are (11, 22, 12),
so the strain vector of ``e`` is ``(e11, e22, e12 + e21)`` and ``C^M_33`` sits at the full indices 1212,
1221, 2112, 2121; ``A`` and ``psi`` are row-major reshapes of their full-index tensors; the minor-symmetric
projection is ``(C_ijkl + C_jikl + C_ijlk + C_jilk) / 4``.  Exact arithmetic on small integers: no tolerance.
"""

import numpy as np
import pytest
import sympy as sp

from grainmech.derive import notation as N

T2, T3 = N.TABLES[2], N.TABLES[3]
RNG = np.random.default_rng(7)


def test_leading_batch_dimensions_are_kept():
    C = RNG.integers(-9, 9, size=(3, 2, 2, 2, 2)).astype(float)
    want = np.array([(c + c.transpose(1, 0, 2, 3) + c.transpose(0, 1, 3, 2) + c.transpose(1, 0, 3, 2)) / 4 for c in C])
    assert np.array_equal(N.minor_symmetric(C), want)
    A = RNG.integers(-9, 9, size=(3,) + (2,) * 6).astype(float)
    assert np.array_equal(T2.A_matrix(A), np.array([a.reshape(8, 8) for a in A]))
    M = RNG.integers(-9, 9, size=(3, 8, 8)).astype(float)
    assert np.array_equal(T2.A_full(M), np.array([m.reshape((2,) * 6) for m in M]))
    p = RNG.integers(-9, 9, size=(3, 2, 2, 2)).astype(float)
    assert np.array_equal(T2.psi_vector(p), np.array([q.reshape(8) for q in p]))
    e = RNG.integers(-9, 9, size=(3, 2, 2)).astype(float)
    assert np.array_equal(T2.strain_vector_M(e), np.array([[x[0, 0], x[1, 1], x[0, 1] + x[1, 0]] for x in e]))
    V = RNG.integers(-9, 9, size=(3, 3, 3)).astype(float)
    full = T2.C_M_full(V)
    assert full.shape == (3, 2, 2, 2, 2)
    for k in range(3):
        assert full[k, 0, 0, 0, 0] == V[k, 0, 0] and full[k, 0, 0, 1, 1] == V[k, 0, 1]
        for idx in ((0, 1, 0, 1), (0, 1, 1, 0), (1, 0, 0, 1), (1, 0, 1, 0)):
            assert full[(k,) + idx] == V[k, 2, 2]


def test_object_arrays_of_sympy_expressions_are_packed_as_they_are():
    a, b = sp.symbols("a b")
    V = np.array([[a, 0, 0], [0, b, 0], [0, 0, a * b]], dtype=object)
    full = T2.C_M_full(V)
    assert full.dtype == object
    assert (full[0, 0, 0, 0], full[1, 1, 1, 1], full[0, 1, 1, 0], full[0, 0, 1, 1]) == (a, b, a * b, 0)


def test_component_names_and_their_inverse():
    assert [T2.component_name("C_M", 0, 2), T2.component_name("C_m", 2, 3), T2.component_name("A", 1, 3)] == [
        "C^M_13", "C^m_34", "A_112122"]
    assert T3.component_name("C_M", 3, 5) == "C^M_46"
    with pytest.raises(ValueError) as err:
        T2.component_name("B", 0, 0)
    assert err.value.args[0] == "unknown tensor 'B'; expected 'C_M', 'C_m' or 'A'"
    assert T2.parse_component("C^M_13") == ("C_M", 0, 2)
    assert T2.parse_component("C^m_34") == ("C_m", 2, 3)
    assert T2.parse_component("A_112122") == ("A", 1, 3)
    for bad in ("C^M_41", "C^M_14", "C^m_51"):                  # 2-D: C^M is 3x3, C^m 4x4
        with pytest.raises(ValueError) as err:
            T2.parse_component(bad)
        assert err.value.args[0] == f"not a tensor component name: {bad!r} (expected e.g. C^M_11, C^m_34, A_112122)"


def test_matrix_checks_and_the_dimension_of_a_matrix():
    M = T2.check_matrix([[1, 0, 0], [0, 1, 0], [0, 0, 1]], "C_M")
    assert M.dtype == float
    with pytest.raises(ValueError) as err:
        T2.check_matrix(np.eye(3), "B")
    assert err.value.args[0] == "unknown tensor kind 'B'; expected one of C_M, C_m, A"
    assert (N.dim_of_matrix(np.eye(3), "C_M"), N.dim_of_matrix(np.eye(27), "A")) == (2, 3)
    with pytest.raises(ValueError) as err:
        N.dim_of_matrix(np.eye(4), "C_M")
    assert err.value.args[0] == "C_M must be a 3x3 (2-D) or 6x6 (3-D) matrix, got shape (4, 4)"
    with pytest.raises(ValueError) as err:
        N.dim_of_matrix(np.eye(4), "B")
    assert err.value.args[0] == "unknown tensor kind 'B'; expected one of C_M, C_m, A"


# The tables of a Notation, written out by hand from docs/conventions.md: built afresh inside the tests (the module's
# TABLES are built at import), for the two dimensions of the module and for hand-made pair lists.
LABELS_A_2D = "111 112 121 122 211 212 221 222".split()
LABELS_A_3D = ("111 112 113 121 122 123 131 132 133 211 212 213 221 222 223 231 232 233 "
               "311 312 313 321 322 323 331 332 333").split()


def _triples(labels):
    # the 0-based index triples of 1-based digit labels: an independent reading of the hand-written labels
    return tuple(tuple(int(c) - 1 for c in lab) for lab in labels)


def _check_tables(n, pairs_M, pairs_m, labels_M, labels_m, labels_A):
    nM, nm, nA = len(pairs_M), len(pairs_m), len(labels_A)
    assert n.PAIRS_M == pairs_M and type(n.PAIRS_M) is tuple
    assert n.PAIRS_m == pairs_m and type(n.PAIRS_m) is tuple
    assert n.TRIPLES == _triples(labels_A) and type(n.TRIPLES) is tuple
    assert n.LABELS_M == tuple(labels_M) and n.LABELS_m == tuple(labels_m) and n.LABELS_A == tuple(labels_A)
    assert n.MATRIX_SHAPES == {"C_M": (nM, nM), "C_m": (nm, nm), "A": (nA, nA)}
    assert list(n.MATRIX_SHAPES) == ["C_M", "C_m", "A"]       # the order the refusals list them in
    assert n.CLOSED_FORM_SHAPES == {"C_M": (nM, nM), "C_m": (nm, nm), "A_g": (nA, nA), "A_u": (nA, nA)}


def test_the_two_dimensions_tables_built_afresh_are_the_conventions():
    n2 = N.Notation(2, ((0, 0), (1, 1), (0, 1)), "", "C^M_11, C^m_34, A_112122")
    _check_tables(n2, ((0, 0), (1, 1), (0, 1)), ((0, 0), (1, 1), (0, 1), (1, 0)),
                  ["11", "22", "12"], ["11", "22", "12", "21"], LABELS_A_2D)
    assert n2.MATRIX_SHAPES == {"C_M": (3, 3), "C_m": (4, 4), "A": (8, 8)}
    voigt3 = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
    n3 = N.Notation(3, voigt3, "3-D ", "C^M_44, C^m_79, A_123321")
    _check_tables(n3, voigt3, voigt3 + ((2, 1), (2, 0), (1, 0)), ["11", "22", "33", "23", "13", "12"],
                  ["11", "22", "33", "23", "13", "12", "32", "31", "21"], LABELS_A_3D)
    assert n3.MATRIX_SHAPES == {"C_M": (6, 6), "C_m": (9, 9), "A": (27, 27)}
    # the module's own tables are these
    for built, table in ((n2, T2), (n3, T3)):
        assert (built.PAIRS_M, built.PAIRS_m, built.TRIPLES, built.LABELS_A) == (
            table.PAIRS_M, table.PAIRS_m, table.TRIPLES, table.LABELS_A)
    assert n3.component_name("A", 5, 21) == "A_123321" and n3.parse_component("C^m_79") == ("C_m", 6, 8)
    with pytest.raises(ValueError) as err:
        n3.parse_component("C^M_77")
    assert err.value.args[0] == "not a 3-D tensor component name: 'C^M_77' (expected e.g. C^M_44, C^m_79, A_123321)"


def test_hand_made_notations_one_dimension_and_reduced_pair_lists():
    n1 = N.Notation(1, ((0, 0),), "1-D ", "C^M_11")
    _check_tables(n1, ((0, 0),), ((0, 0),), ["11"], ["11"], ["111"])
    assert n1.MATRIX_SHAPES == {"C_M": (1, 1), "C_m": (1, 1), "A": (1, 1)}
    assert n1.component_name("A", 0, 0) == "A_111111" and n1.parse_component("C^m_11") == ("C_m", 0, 0)
    with pytest.raises(ValueError) as err:
        n1.parse_component("C^M_12")
    assert err.value.args[0] == "not a 1-D tensor component name: 'C^M_12' (expected e.g. C^M_11)"
    with pytest.raises(ValueError) as err:
        n1.check_matrix(np.eye(2), "C_m")
    assert err.value.args[0] == "1-D C_m must be a 1x1 matrix, got shape (2, 2)"
    # one shear pair only: C^m adds its transpose; the triples are those of the dimension, not of the pairs
    shear = N.Notation(2, ((0, 1),), "", "C^M_11")
    _check_tables(shear, ((0, 1),), ((0, 1), (1, 0)), ["12"], ["12", "21"], LABELS_A_2D)
    assert shear.MATRIX_SHAPES == {"C_M": (1, 1), "C_m": (2, 2), "A": (8, 8)}
    # the pairs keep the order given; the transposes follow in the order of their shear pairs, normal pairs skipped
    mixed = N.Notation(3, ((1, 2), (0, 0), (0, 1), (2, 2)), "", "C^M_11")
    _check_tables(mixed, ((1, 2), (0, 0), (0, 1), (2, 2)), ((1, 2), (0, 0), (0, 1), (2, 2), (2, 1), (1, 0)),
                  ["23", "11", "12", "33"], ["23", "11", "12", "33", "32", "21"], LABELS_A_3D)
    assert mixed.MATRIX_SHAPES == {"C_M": (4, 4), "C_m": (6, 6), "A": (27, 27)}
    # the pairs given as a list are stored as a tuple
    assert N.Notation(2, [(0, 0), (1, 1)], "", "C^M_11").PAIRS_M == ((0, 0), (1, 1))
