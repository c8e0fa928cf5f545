"""Index orders and matrix packing of the conventions, in 2-D and 3-D: the one place they live.

Pure numpy (no sympy import): ``runtime/`` imports this module too.  Every function works on
float arrays and on numpy object arrays of sympy expressions alike (the scalar type is whatever
the array holds), and on leading batch dimensions: a full-index tensor has shape
``batch + (d,)*r`` in dimension ``d``.  The orders are tables (:class:`Notation`, one per
dimension in :data:`TABLES`; :func:`table` picks one); the packing is the same code for both.

Conventions (``docs/conventions.md``, from the paper's Appendix I, and its "Three dimensions"):

* ``C^M`` acts on the symmetric strain: a matrix over the Voigt pairs with the engineering
  strain, ``(11, 22, 12)`` and ``(e11, e22, 2 e12)`` in 2-D (eq. 35, Tables 1-2);
  ``(11, 22, 33, 23, 13, 12)`` and ``(e11, e22, e33, 2 e23, 2 e13, 2 e12)`` in 3-D.  Because
  ``C^M_ijkl = l^2 N_p <K_ik n_j n_l>`` (eq. 29) has no minor symmetry, the matrix is the one of
  its minor-symmetric projection ``Csym_ijkl = (C_ijkl + C_jikl + C_ijlk + C_jilk) / 4``: the
  only part a symmetric strain can feel (``W = 1/2 e.C.e``).  Where ``C_1212 = C_2121`` (every
  isotropic density) ``C^M_33 = (C_1212 + C_1221) / 2`` in 2-D.  The Mandel form (orthonormal
  basis: shear rows and columns times sqrt 2) is :meth:`Notation.voigt_to_mandel`; it is the one
  whose matrix inverse is the compliance's.
* ``C^m`` acts on the non-symmetric ``gamma_ij``: the Voigt pairs, then their transposes:
  4x4 over ``(11, 22, 12, 21)``; 9x9 over ``(11, 22, 33, 23, 13, 12, 32, 31, 21)``.
* ``A`` relates ``mu_ijk`` to ``phi_l,mn``: rows ``(ijk)``, columns ``(lmn)``, both in the
  row-major order of the index triple (``111, 112, 121, 122, 211, 212, 221, 222``, eq. 37; in
  3-D ``111, 112, 113, 121, ..., 333``): a reshape of the full-index ``[d]*6`` tensor, 8x8 or 27x27.

The module-level names (``PAIRS_M``, ``C_M_matrix``, ``check_matrix``, ...) are those of the
2-D table, as the paper's; ``grainmech.derive.notation_3d`` holds the 3-D table's.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

#: The tensors identified on an assembly (eqs. 25-27) and averaged, in the order of Tables 1-3:
#: ``C_M`` (eq. 29), ``C_m`` (eq. 30), ``A = A^g + A^u`` (eq. 31).
TENSORS: tuple[str, ...] = ("C_M", "C_m", "A")
#: The closed forms of the generated modules: ``A`` as its two parts ``A_g`` (eq. 31a), ``A_u`` (eq. 31b).
CLOSED_FORMS: tuple[str, ...] = ("C_M", "C_m", "A_g", "A_u")
#: The harmonics of xi that eqs. (29)-(31) can see in 2-D (conventions: degree <= 6, odd ones never
#: enter), and their keys ``a_m`` (cos), ``b_m`` (sin) in every dict of harmonics.
HARMONIC_ORDERS: tuple[int, ...] = (2, 4, 6)
HARMONIC_KEYS: tuple[str, ...] = tuple(f"{ab}{m}" for m in HARMONIC_ORDERS for ab in "ab")


def minor_symmetric(C: np.ndarray) -> np.ndarray:
    """Minor-symmetric projection ``(C_ijkl + C_jikl + C_ijlk + C_jilk)/4``, shape ``batch+(d,d,d,d)``."""
    C = np.asarray(C)
    return (C + np.swapaxes(C, -4, -3) + np.swapaxes(C, -2, -1)
            + np.swapaxes(np.swapaxes(C, -4, -3), -2, -1)) / 4


def _index(pairs) -> tuple[np.ndarray, np.ndarray]:
    return np.array([p[0] for p in pairs], dtype=np.intp), np.array([p[1] for p in pairs], dtype=np.intp)


def _pair_matrix(C: np.ndarray, pairs) -> np.ndarray:
    """``M[..., p, q] = C[..., i_p, j_p, i_q, j_q]`` for the index pairs ``(i_p, j_p)`` of ``pairs``:
    a four-index tensor ``batch+(d,)*4`` -> its matrix ``batch+(n, n)`` over ``pairs``."""
    i, j = _index(pairs)
    return C[..., i[:, None], j[:, None], i[None, :], j[None, :]]


def _pair_full(M: np.ndarray, pairs, dim: int, minor: bool) -> np.ndarray:
    """The inverse of :func:`_pair_matrix`: ``batch+(n, n)`` -> ``batch+(dim,)*4``, zero off ``pairs``;
    ``minor``: each entry also at the swapped pairs ``(j, i)`` (the minor-symmetric tensor of a Voigt matrix)."""
    M = np.asarray(M)
    out = np.zeros(M.shape[:-2] + (dim,) * 4, dtype=M.dtype)
    i, j = _index(pairs)
    orders = ((i, j), (j, i)) if minor else ((i, j),)
    for a, b in orders:
        for c, d in orders:
            out[..., a[:, None], b[:, None], c[None, :], d[None, :]] = M
    return out


def _digits(t) -> str:
    return "".join(str(i + 1) for i in t)


@dataclass(frozen=True)
class Notation:
    """The index orders of one dimension ``dim`` and the packing between matrix and full-index forms.

    ``voigt``: the Voigt pairs (0-based) of ``C^M``, normal ones first; ``C^m`` adds the transposes
    of the shear pairs; ``A`` takes the index triples in row-major order.  ``prefix`` and
    ``examples`` only word the error messages.
    """

    dim: int
    voigt: tuple[tuple[int, int], ...]
    prefix: str
    examples: str
    PAIRS_M: tuple[tuple[int, int], ...] = field(init=False)
    PAIRS_m: tuple[tuple[int, int], ...] = field(init=False)
    TRIPLES: tuple[tuple[int, int, int], ...] = field(init=False)
    LABELS_M: tuple[str, ...] = field(init=False)
    LABELS_m: tuple[str, ...] = field(init=False)
    LABELS_A: tuple[str, ...] = field(init=False)
    #: Matrix shape of each tensor kind in the conventions' forms.
    MATRIX_SHAPES: dict = field(init=False)
    #: Matrix shape of each closed form (A^g and A^u have A's form).
    CLOSED_FORM_SHAPES: dict = field(init=False)

    def __post_init__(self):
        d = self.dim
        pairs_M = tuple(self.voigt)
        pairs_m = pairs_M + tuple((j, i) for i, j in pairs_M if i != j)
        triples = tuple(itertools.product(range(d), repeat=3))
        nM, nm, nA = len(pairs_M), len(pairs_m), d ** 3
        for name, value in (("PAIRS_M", pairs_M), ("PAIRS_m", pairs_m), ("TRIPLES", triples),
                            ("LABELS_M", tuple(map(_digits, pairs_M))), ("LABELS_m", tuple(map(_digits, pairs_m))),
                            ("LABELS_A", tuple(map(_digits, triples))),
                            ("MATRIX_SHAPES", {"C_M": (nM, nM), "C_m": (nm, nm), "A": (nA, nA)}),
                            ("CLOSED_FORM_SHAPES", {"C_M": (nM, nM), "C_m": (nm, nm), "A_g": (nA, nA),
                                                    "A_u": (nA, nA)})):
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ packing

    def C_M_matrix(self, C: np.ndarray) -> np.ndarray:
        """Full ``C^M_ijkl`` ``batch+(d,)*4`` -> Voigt matrix of its minor-symmetric projection
        (2-D: 3x3 over (11, 22, 12) acting on (e11, e22, 2 e12); 3-D: 6x6)."""
        return _pair_matrix(minor_symmetric(C), self.PAIRS_M)

    def C_M_full(self, M: np.ndarray) -> np.ndarray:
        """Voigt matrix of C^M -> its minor-symmetric full-index tensor ``batch+(d,)*4``."""
        # every index pair (ij) maps to a Voigt row: (ij) and (ji) share it
        return _pair_full(M, self.PAIRS_M, self.dim, minor=True)

    def C_m_matrix(self, C: np.ndarray) -> np.ndarray:
        """Full ``C^m_ijkl`` ``batch+(d,)*4`` -> matrix over PAIRS_m (2-D: 4x4 over (11, 22, 12, 21))."""
        return _pair_matrix(np.asarray(C), self.PAIRS_m)

    def C_m_full(self, M: np.ndarray) -> np.ndarray:
        """Matrix of C^m -> full-index tensor ``batch+(d,)*4`` (exact inverse of :meth:`C_m_matrix`)."""
        return _pair_full(M, self.PAIRS_m, self.dim, minor=False)

    def A_matrix(self, A: np.ndarray) -> np.ndarray:
        """Full ``A_ijklmn`` ``batch+(d,)*6`` -> d^3 x d^3, rows (ijk), columns (lmn), row-major order."""
        A = np.asarray(A)
        n = self.dim ** 3
        return A.reshape(A.shape[:-6] + (n, n))

    def A_full(self, M: np.ndarray) -> np.ndarray:
        """Matrix of A -> full-index tensor ``batch+(d,)*6``."""
        M = np.asarray(M)
        return M.reshape(M.shape[:-2] + (self.dim,) * 6)

    def _mandel(self) -> np.ndarray:
        return np.array([1.0 if i == j else np.sqrt(2.0) for i, j in self.PAIRS_M])

    def voigt_to_mandel(self, M: np.ndarray) -> np.ndarray:
        """Voigt (engineering shears) -> Mandel (orthonormal) form: ``W M W``, ``W`` = 1 (normal), sqrt 2 (shear)."""
        w = self._mandel()
        return np.asarray(M) * w[:, None] * w[None, :]

    def mandel_to_voigt(self, M: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`voigt_to_mandel`."""
        w = self._mandel()
        return np.asarray(M) / (w[:, None] * w[None, :])

    def strain_vector_M(self, e: np.ndarray) -> np.ndarray:
        """Strain ``batch+(d,d)`` -> its Voigt vector with engineering shears (``e_ij + e_ji`` off the diagonal)."""
        e = np.asarray(e)
        return np.stack([e[..., i, i] if i == j else e[..., i, j] + e[..., j, i] for i, j in self.PAIRS_M], axis=-1)

    def gamma_vector(self, g: np.ndarray) -> np.ndarray:
        """``gamma_ij`` ``batch+(d,d)`` -> vector in the order of PAIRS_m."""
        g = np.asarray(g)
        i, j = _index(self.PAIRS_m)
        return g[..., i, j]

    def psi_vector(self, p: np.ndarray) -> np.ndarray:
        """``psi_ij,k`` ``batch+(d,d,d)`` -> d^3-vector in the row-major order of TRIPLES."""
        p = np.asarray(p)
        return p.reshape(p.shape[:-3] + (self.dim ** 3,))

    # ------------------------------------------------------------------ names and checks

    def component_name(self, tensor: str, row: int, col: int) -> str:
        """Name of a matrix entry as printed in the paper: ``C^M_11``, ``C^m_34``, ``A_112122`` (0-based row/col)."""
        if tensor == "C_M":
            return f"C^M_{row + 1}{col + 1}"
        if tensor == "C_m":
            return f"C^m_{row + 1}{col + 1}"
        if tensor == "A":
            return f"A_{self.LABELS_A[row]}{self.LABELS_A[col]}"
        raise ValueError(f"unknown tensor {tensor!r}; expected 'C_M', 'C_m' or 'A'")

    def parse_component(self, name: str) -> tuple[str, int, int]:
        """Inverse of :meth:`component_name`: ``'A_112122'`` -> ``('A', 1, 3)`` (0-based)."""
        for kind, head in (("C_M", "C^M_"), ("C_m", "C^m_")):
            digits = "123456789"[:self.MATRIX_SHAPES[kind][0]]
            if name.startswith(head) and len(name) == 6 and all(c in digits for c in name[4:]):
                return kind, int(name[4]) - 1, int(name[5]) - 1
        if name.startswith("A_") and len(name) == 8 and name[2:5] in self.LABELS_A and name[5:8] in self.LABELS_A:
            return "A", self.LABELS_A.index(name[2:5]), self.LABELS_A.index(name[5:8])
        raise ValueError(f"not a {self.prefix}tensor component name: {name!r} (expected e.g. {self.examples})")

    def check_matrix(self, matrix, kind: str) -> np.ndarray:
        """``matrix`` as a float array after checking it is a finite matrix of the shape ``kind`` has."""
        if kind not in self.MATRIX_SHAPES:
            raise ValueError(f"unknown tensor kind {kind!r}; expected one of {', '.join(self.MATRIX_SHAPES)}")
        M = np.asarray(matrix, dtype=float)
        shape = self.MATRIX_SHAPES[kind]
        if M.shape != shape:
            raise ValueError(f"{self.prefix}{kind} must be a {shape[0]}x{shape[1]} matrix, got shape {M.shape}")
        if not np.all(np.isfinite(M)):
            raise ValueError(f"{kind} has non-finite entries")
        return M


#: The notation of each dimension: 2-D (the paper's) and 3-D.
TABLES: dict[int, Notation] = {
    2: Notation(2, ((0, 0), (1, 1), (0, 1)), "", "C^M_11, C^m_34, A_112122"),
    3: Notation(3, ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)), "3-D ", "C^M_44, C^m_79, A_123321"),
}


def table(dim: int) -> Notation:
    """The :class:`Notation` of dimension ``dim`` (2 or 3)."""
    if dim not in TABLES:
        raise ValueError(f"dimension must be 2 or 3, got {dim!r}")
    return TABLES[dim]


def dim_of_matrix(matrix, kind: str) -> int:
    """The dimension whose matrix form of ``kind`` has the shape of ``matrix``: the shapes differ
    between the dimensions (C_M 3x3 / 6x6, C_m 4x4 / 9x9, A 8x8 / 27x27), so a tensor says its own."""
    shape = tuple(np.shape(matrix))
    for dim, n in TABLES.items():
        if n.MATRIX_SHAPES.get(kind) == shape:
            return dim
    if kind not in TABLES[2].MATRIX_SHAPES:
        raise ValueError(f"unknown tensor kind {kind!r}; expected one of {', '.join(TABLES[2].MATRIX_SHAPES)}")
    (a, b), (c, d) = TABLES[2].MATRIX_SHAPES[kind], TABLES[3].MATRIX_SHAPES[kind]
    raise ValueError(f"{kind} must be a {a}x{b} (2-D) or {c}x{d} (3-D) matrix, got shape {shape}")


# the paper's (2-D) names at module level
_2D = TABLES[2]
#: Index pairs (0-based) of the 3x3 matrix of C^M: (11, 22, 12).
PAIRS_M = _2D.PAIRS_M
#: Index pairs (0-based) of the 4x4 matrix of C^m: (11, 22, 12, 21).
PAIRS_m = _2D.PAIRS_m
#: Index triples (0-based) of the 8x8 matrix of A: 111, 112, ..., 222.
TRIPLES = _2D.TRIPLES
#: Labels as printed in the paper (1-based digits).
LABELS_M, LABELS_m, LABELS_A = _2D.LABELS_M, _2D.LABELS_m, _2D.LABELS_A
MATRIX_SHAPES: dict[str, tuple[int, int]] = _2D.MATRIX_SHAPES
CLOSED_FORM_SHAPES: dict[str, tuple[int, int]] = _2D.CLOSED_FORM_SHAPES
C_M_matrix, C_M_full = _2D.C_M_matrix, _2D.C_M_full
C_m_matrix, C_m_full = _2D.C_m_matrix, _2D.C_m_full
A_matrix, A_full = _2D.A_matrix, _2D.A_full
component_name, parse_component, check_matrix = _2D.component_name, _2D.parse_component, _2D.check_matrix
