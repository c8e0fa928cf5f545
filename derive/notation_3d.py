"""Index orders and matrix packing in 3-D: the 3-D extension of ``grainmech.derive.notation``.

Pure numpy (no sympy import): ``runtime/`` imports this module too.  Every function works on
float arrays and on object arrays of sympy expressions, with leading batch dimensions (a
full-index tensor has shape ``batch + (3,)*r``).  Conventions (``docs/conventions.md``,
"Three dimensions"):

* ``C^M``: 6x6 Voigt matrix over ``(11, 22, 33, 23, 13, 12)`` acting on the engineering strain
  ``(e11, e22, e33, 2 e23, 2 e13, 2 e12)``; it is the matrix of the minor-symmetric projection
  ``(C_ijkl + C_jikl + C_ijlk + C_jilk)/4`` (as in 2-D: eq. (29) has no minor symmetry).  The
  Mandel form (orthonormal basis; shear rows and columns times sqrt 2) is
  :func:`voigt_to_mandel`; it is the one whose matrix inverse is the compliance's.
* ``C^m``: 9x9 over ``(11, 22, 33, 23, 13, 12, 32, 31, 21)`` acting on ``gamma_ij``: the Voigt
  pairs first, then their transposes (the 2-D order (11, 22, 12, 21) extended).
* ``A``: 27x27, rows ``(ijk)``, columns ``(lmn)``, both in the row-major order of the index
  triple ``111, 112, 113, 121, ..., 333`` (the 2-D order 111..222 extended): a reshape of the
  full-index ``[3]*6`` tensor.
"""

from __future__ import annotations

import itertools

import numpy as np

from grainmech.derive.notation import minor_symmetric  # dimension-free

__all__ = ["PAIRS_M", "PAIRS_m", "TRIPLES", "LABELS_M", "LABELS_m", "LABELS_A", "MATRIX_SHAPES", "minor_symmetric",
           "C_M_matrix", "C_M_full", "voigt_to_mandel", "mandel_to_voigt", "C_m_matrix", "C_m_full", "A_matrix",
           "A_full", "strain_vector_M", "gamma_vector", "psi_vector", "component_name", "parse_component",
           "check_matrix"]

#: Voigt pairs (0-based) of C^M: 11, 22, 33, 23, 13, 12.
PAIRS_M: tuple[tuple[int, int], ...] = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
#: Pairs of C^m: the Voigt pairs, then 32, 31, 21.
PAIRS_m: tuple[tuple[int, int], ...] = PAIRS_M + ((2, 1), (2, 0), (1, 0))
#: Triples of A: 111, 112, ..., 333 (row-major).
TRIPLES: tuple[tuple[int, int, int], ...] = tuple(itertools.product(range(3), repeat=3))

LABELS_M = tuple(f"{i + 1}{j + 1}" for i, j in PAIRS_M)
LABELS_m = tuple(f"{i + 1}{j + 1}" for i, j in PAIRS_m)
LABELS_A = tuple("".join(str(i + 1) for i in t) for t in TRIPLES)

#: Matrix shape of each tensor kind in 3-D.
MATRIX_SHAPES: dict[str, tuple[int, int]] = {"C_M": (6, 6), "C_m": (9, 9), "A": (27, 27)}
#: Mandel weights of the Voigt rows: 1 for normal, sqrt 2 for shear.
_MANDEL = np.array([1.0, 1.0, 1.0, np.sqrt(2.0), np.sqrt(2.0), np.sqrt(2.0)])


def _index(pairs):
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def C_M_matrix(C: np.ndarray) -> np.ndarray:
    """Full ``C^M_ijkl`` ``batch+(3,3,3,3)`` -> 6x6 Voigt matrix of its minor-symmetric projection."""
    Cs = minor_symmetric(C)
    i, j = _index(PAIRS_M)
    return Cs[..., i[:, None], j[:, None], i[None, :], j[None, :]]


def C_M_full(M: np.ndarray) -> np.ndarray:
    """6x6 Voigt matrix -> its minor-symmetric full-index tensor ``batch+(3,3,3,3)``."""
    M = np.asarray(M)
    out = np.zeros(M.shape[:-2] + (3,) * 4, dtype=M.dtype)
    voigt = {}
    for I, (a, b) in enumerate(PAIRS_M):
        voigt[(a, b)] = voigt[(b, a)] = I
    for (a, b), I in voigt.items():
        for (c, d), J in voigt.items():
            out[..., a, b, c, d] = M[..., I, J]
    return out


def voigt_to_mandel(M: np.ndarray) -> np.ndarray:
    """6x6 Voigt (engineering shears) -> Mandel (orthonormal) form: ``W M W``, ``W = diag(1,1,1,r2,r2,r2)``."""
    M = np.asarray(M)
    return M * _MANDEL[:, None] * _MANDEL[None, :]


def mandel_to_voigt(M: np.ndarray) -> np.ndarray:
    """Inverse of :func:`voigt_to_mandel`."""
    M = np.asarray(M)
    return M / (_MANDEL[:, None] * _MANDEL[None, :])


def C_m_matrix(C: np.ndarray) -> np.ndarray:
    """Full ``C^m_ijkl`` ``batch+(3,3,3,3)`` -> 9x9 over (11, 22, 33, 23, 13, 12, 32, 31, 21)."""
    C = np.asarray(C)
    i, j = _index(PAIRS_m)
    return C[..., i[:, None], j[:, None], i[None, :], j[None, :]]


def C_m_full(M: np.ndarray) -> np.ndarray:
    """9x9 matrix of C^m -> full-index tensor ``batch+(3,3,3,3)`` (exact inverse of :func:`C_m_matrix`)."""
    M = np.asarray(M)
    out = np.zeros(M.shape[:-2] + (3,) * 4, dtype=M.dtype)
    i, j = _index(PAIRS_m)
    out[..., i[:, None], j[:, None], i[None, :], j[None, :]] = M
    return out


def A_matrix(A: np.ndarray) -> np.ndarray:
    """Full ``A_ijklmn`` ``batch+(3,)*6`` -> 27x27, rows (ijk), columns (lmn), order 111..333."""
    A = np.asarray(A)
    return A.reshape(A.shape[:-6] + (27, 27))


def A_full(M: np.ndarray) -> np.ndarray:
    """27x27 matrix of A -> full-index tensor ``batch+(3,)*6``."""
    M = np.asarray(M)
    return M.reshape(M.shape[:-2] + (3,) * 6)


def strain_vector_M(e: np.ndarray) -> np.ndarray:
    """Symmetric strain ``batch+(3,3)`` -> ``(e11, e22, e33, 2 e23, 2 e13, 2 e12)`` (Voigt, engineering shears)."""
    e = np.asarray(e)
    return np.stack([e[..., 0, 0], e[..., 1, 1], e[..., 2, 2], e[..., 1, 2] + e[..., 2, 1],
                     e[..., 0, 2] + e[..., 2, 0], e[..., 0, 1] + e[..., 1, 0]], axis=-1)


def gamma_vector(g: np.ndarray) -> np.ndarray:
    """``gamma_ij`` ``batch+(3,3)`` -> 9-vector in the order of :data:`PAIRS_m`."""
    g = np.asarray(g)
    i, j = _index(PAIRS_m)
    return g[..., i, j]


def psi_vector(p: np.ndarray) -> np.ndarray:
    """``psi_ij,k`` ``batch+(3,3,3)`` -> 27-vector in the order 111..333."""
    p = np.asarray(p)
    return p.reshape(p.shape[:-3] + (27,))


def component_name(tensor: str, row: int, col: int) -> str:
    """``C^M_44``, ``C^m_79``, ``A_123321`` (0-based row/col of the 3-D matrix forms)."""
    if tensor == "C_M":
        return f"C^M_{row + 1}{col + 1}"
    if tensor == "C_m":
        return f"C^m_{row + 1}{col + 1}"
    if tensor == "A":
        return f"A_{LABELS_A[row]}{LABELS_A[col]}"
    raise ValueError(f"unknown tensor {tensor!r}; expected 'C_M', 'C_m' or 'A'")


def parse_component(name: str) -> tuple[str, int, int]:
    """Inverse of :func:`component_name`."""
    try:
        if name.startswith("C^M_") and len(name) == 6 and all(c in "123456" for c in name[4:]):
            return "C_M", int(name[4]) - 1, int(name[5]) - 1
        if name.startswith("C^m_") and len(name) == 6 and all(c in "123456789" for c in name[4:]):
            return "C_m", int(name[4]) - 1, int(name[5]) - 1
        if name.startswith("A_") and len(name) == 8:
            return "A", LABELS_A.index(name[2:5]), LABELS_A.index(name[5:8])
    except ValueError:
        pass
    raise ValueError(f"not a 3-D tensor component name: {name!r} (expected e.g. C^M_44, C^m_79, A_123321)")


def check_matrix(matrix, kind: str) -> np.ndarray:
    """``matrix`` as a float array after checking it is a finite matrix of the 3-D shape of ``kind``."""
    if kind not in MATRIX_SHAPES:
        raise ValueError(f"unknown tensor kind {kind!r}; expected one of {', '.join(MATRIX_SHAPES)}")
    M = np.asarray(matrix, dtype=float)
    shape = MATRIX_SHAPES[kind]
    if M.shape != shape:
        raise ValueError(f"3-D {kind} must be a {shape[0]}x{shape[1]} matrix, got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{kind} has non-finite entries")
    return M
