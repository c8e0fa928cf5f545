"""Index orders and matrix packing of the conventions: the one place they live.

Pure numpy (no sympy import): ``runtime/`` imports this module too.  Every
function works on float arrays and on numpy object arrays of sympy
expressions alike (the scalar type is whatever the array holds), and on
leading batch dimensions: a full-index tensor has shape ``batch + (2,)*r``.

Conventions (``docs/conventions.md``, from the paper's Appendix I):

* ``C^M`` acts on the symmetric strain: a 3x3 matrix over the pairs
  ``(11, 22, 12)`` with the strain vector ``(e11, e22, 2 e12)``, as eq. (35)
  and Tables 1-2.  Because ``C^M_ijkl = l^2 N_p <K_ik n_j n_l>`` (eq. 29) has no
  minor symmetry, the matrix is the one of its minor-symmetric projection
  ``Csym_ijkl = (C_ijkl + C_jikl + C_ijlk + C_jilk) / 4``: the only part a
  symmetric strain can feel (``W = 1/2 e.C.e``).  Where ``C_1212 = C_2121``
  (every isotropic density) ``C^M_33 = (C_1212 + C_1221) / 2``.
* ``C^m`` acts on the non-symmetric ``gamma_ij``: 4x4 over ``(11, 22, 12, 21)``.
* ``A`` relates ``mu_ijk`` to ``phi_l,mn``: 8x8, rows ``(ijk)``, columns
  ``(lmn)``, both in the order ``111, 112, 121, 122, 211, 212, 221, 222``
  (eq. 37), which is the row-major order of the index triple.
"""

from __future__ import annotations

import itertools

import numpy as np

#: The tensors identified on an assembly (eqs. 25-27) and averaged, in the order of Tables 1-3:
#: ``C_M`` (eq. 29), ``C_m`` (eq. 30), ``A = A^g + A^u`` (eq. 31).
TENSORS: tuple[str, ...] = ("C_M", "C_m", "A")
#: The closed forms of the generated modules: ``A`` as its two parts ``A_g`` (eq. 31a), ``A_u`` (eq. 31b).
CLOSED_FORMS: tuple[str, ...] = ("C_M", "C_m", "A_g", "A_u")
#: The harmonics of xi that eqs. (29)-(31) can see (conventions: degree <= 6, odd ones never enter),
#: and their keys ``a_m`` (cos), ``b_m`` (sin) in every dict of harmonics.
HARMONIC_ORDERS: tuple[int, ...] = (2, 4, 6)
HARMONIC_KEYS: tuple[str, ...] = tuple(f"{ab}{m}" for m in HARMONIC_ORDERS for ab in "ab")

#: Index pairs (0-based) of the 3x3 matrix of C^M: (11, 22, 12).
PAIRS_M: tuple[tuple[int, int], ...] = ((0, 0), (1, 1), (0, 1))
#: Index pairs (0-based) of the 4x4 matrix of C^m: (11, 22, 12, 21).
PAIRS_m: tuple[tuple[int, int], ...] = ((0, 0), (1, 1), (0, 1), (1, 0))
#: Index triples (0-based) of the 8x8 matrix of A: 111, 112, ..., 222.
TRIPLES: tuple[tuple[int, int, int], ...] = tuple(itertools.product((0, 1), repeat=3))

#: Labels as printed in the paper (1-based digits).
LABELS_M = tuple(f"{i + 1}{j + 1}" for i, j in PAIRS_M)
LABELS_m = tuple(f"{i + 1}{j + 1}" for i, j in PAIRS_m)
LABELS_A = tuple("".join(str(i + 1) for i in t) for t in TRIPLES)


def _pairs_index(pairs):
    rows = np.array([p[0] for p in pairs])
    cols = np.array([p[1] for p in pairs])
    return rows, cols


def minor_symmetric(C: np.ndarray) -> np.ndarray:
    """Minor-symmetric projection ``(C_ijkl + C_jikl + C_ijlk + C_jilk)/4``, shape ``batch+(2,2,2,2)``."""
    C = np.asarray(C)
    return (C + np.swapaxes(C, -4, -3) + np.swapaxes(C, -2, -1)
            + np.swapaxes(np.swapaxes(C, -4, -3), -2, -1)) / 4


def C_M_matrix(C: np.ndarray) -> np.ndarray:
    """Full ``C^M_ijkl`` ``batch+(2,2,2,2)`` -> 3x3 over (11, 22, 12) acting on (e11, e22, 2 e12)."""
    Cs = minor_symmetric(C)
    i, j = _pairs_index(PAIRS_M)
    return Cs[..., i[:, None], j[:, None], i[None, :], j[None, :]]


def C_M_full(M: np.ndarray) -> np.ndarray:
    """3x3 matrix of C^M -> its minor-symmetric full-index tensor ``batch+(2,2,2,2)``."""
    M = np.asarray(M)
    out = np.zeros(M.shape[:-2] + (2, 2, 2, 2), dtype=M.dtype)
    # every index pair (ij) maps to a Voigt row; (12) and (21) share row 3
    voigt = {(0, 0): 0, (1, 1): 1, (0, 1): 2, (1, 0): 2}
    for (a, b), I in voigt.items():
        for (c, d), J in voigt.items():
            out[..., a, b, c, d] = M[..., I, J]
    return out


def C_m_matrix(C: np.ndarray) -> np.ndarray:
    """Full ``C^m_ijkl`` ``batch+(2,2,2,2)`` -> 4x4 over (11, 22, 12, 21)."""
    C = np.asarray(C)
    i, j = _pairs_index(PAIRS_m)
    return C[..., i[:, None], j[:, None], i[None, :], j[None, :]]


def C_m_full(M: np.ndarray) -> np.ndarray:
    """4x4 matrix of C^m -> full-index tensor ``batch+(2,2,2,2)`` (exact inverse of :func:`C_m_matrix`)."""
    M = np.asarray(M)
    out = np.zeros(M.shape[:-2] + (2, 2, 2, 2), dtype=M.dtype)
    for I, (a, b) in enumerate(PAIRS_m):
        for J, (c, d) in enumerate(PAIRS_m):
            out[..., a, b, c, d] = M[..., I, J]
    return out


def A_matrix(A: np.ndarray) -> np.ndarray:
    """Full ``A_ijklmn`` ``batch+(2,)*6`` -> 8x8, rows (ijk), columns (lmn), order 111..222."""
    A = np.asarray(A)
    return A.reshape(A.shape[:-6] + (8, 8))


def A_full(M: np.ndarray) -> np.ndarray:
    """8x8 matrix of A -> full-index tensor ``batch+(2,)*6``."""
    M = np.asarray(M)
    return M.reshape(M.shape[:-2] + (2,) * 6)


def component_name(tensor: str, row: int, col: int) -> str:
    """Name of a matrix entry as printed in the paper: ``C^M_11``, ``C^m_34``, ``A_112122`` (0-based row/col)."""
    if tensor == "C_M":
        return f"C^M_{row + 1}{col + 1}"
    if tensor == "C_m":
        return f"C^m_{row + 1}{col + 1}"
    if tensor == "A":
        return f"A_{LABELS_A[row]}{LABELS_A[col]}"
    raise ValueError(f"unknown tensor {tensor!r}; expected 'C_M', 'C_m' or 'A'")


def parse_component(name: str) -> tuple[str, int, int]:
    """Inverse of :func:`component_name`: ``'A_112122'`` -> ``('A', 1, 3)`` (0-based)."""
    if name.startswith("C^M_") and len(name) == 6:
        return "C_M", int(name[4]) - 1, int(name[5]) - 1
    if name.startswith("C^m_") and len(name) == 6:
        return "C_m", int(name[4]) - 1, int(name[5]) - 1
    if name.startswith("A_") and len(name) == 8:
        return "A", LABELS_A.index(name[2:5]), LABELS_A.index(name[5:8])
    raise ValueError(f"not a tensor component name: {name!r} (expected e.g. C^M_11, C^m_34, A_112122)")


#: Matrix shape of each tensor kind in the conventions' forms.
MATRIX_SHAPES: dict[str, tuple[int, int]] = {"C_M": (3, 3), "C_m": (4, 4), "A": (8, 8)}
#: Matrix shape of each closed form (A^g and A^u have A's 8x8 form).
CLOSED_FORM_SHAPES: dict[str, tuple[int, int]] = {"C_M": (3, 3), "C_m": (4, 4), "A_g": (8, 8), "A_u": (8, 8)}


def check_matrix(matrix, kind: str) -> np.ndarray:
    """``matrix`` as a float array after checking it is a finite matrix of the shape ``kind`` has."""
    if kind not in MATRIX_SHAPES:
        raise ValueError(f"unknown tensor kind {kind!r}; expected one of {', '.join(MATRIX_SHAPES)}")
    M = np.asarray(matrix, dtype=float)
    shape = MATRIX_SHAPES[kind]
    if M.shape != shape:
        raise ValueError(f"{kind} must be a {shape[0]}x{shape[1]} matrix, got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{kind} has non-finite entries")
    return M
