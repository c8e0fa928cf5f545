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
