"""Helpers and scene texts shared by several test modules (imported as ``helpers``: pytest puts this
folder on ``sys.path``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

#: a closed-form scene (no [assembly]): l = 1 mm, N_p = 3 /mm^2, K_n = 10, K_s = 5 kN/mm; [contacts]
#: comes last, so a test may append keys to it (k_ns, G)
CLOSED_FORM_SCENE = """
[fabric]
l = 1.0
N_p = 3.0
[contacts]
k_n = 10.0
k_s = 5.0
"""


def hermitian_tridiagonal(n, seed, extra=()):
    """A complex Hermitian positive definite sparse matrix [n, n] in csc (a random tridiagonal, plus the pairs
    ``extra``), diagonally dominant by 2 (condition number below ~10): a Bloch-like pattern built by hand."""
    import scipy.sparse as sp

    rng = np.random.default_rng(seed)
    off = rng.normal(size=n - 1) + 1j * rng.normal(size=n - 1)
    T = sp.diags([off.conj(), off], [-1, 1], shape=(n, n), format="lil")
    for i, j in extra:
        T[i, j], T[j, i] = 0.5j, -0.5j
    return sp.csc_matrix(T + sp.eye(n) * (2.0 + 2.0 * np.abs(T).sum(axis=1).A.ravel().max()))


def hexagonal_dynamical_matrix(k, kn, m, d=1.0):
    """``sum_b 2 k_n (1 - cos k.l_b) n_b n_b / m`` [2, 2] of the monatomic hexagonal lattice with central springs
    (bond length ``d``, grain mass ``m``) over its three bond directions 60 degrees apart (a textbook result)."""
    D = np.zeros((2, 2))
    for t in (0.0, np.pi / 3, 2 * np.pi / 3):
        n = np.array([np.cos(t), np.sin(t)])
        D += 2.0 * kn * (1.0 - np.cos(d * k @ n)) * np.outer(n, n)
    return D / m


def hexagonal_closed_form(k, kn, m, d=1.0):
    """``omega^2`` of the monatomic hexagonal lattice with central springs: the eigenvalues of
    :func:`hexagonal_dynamical_matrix`."""
    return np.linalg.eigvalsh(hexagonal_dynamical_matrix(k, kn, m, d))


def folded_hexagonal_closed_form(k, cell, nx, ny, kn, m):
    """The sorted ``omega^2`` of the ``nx x ny`` hexagonal supercell of ``cell`` at ``k``: those of the lattice at
    ``k + p b_1 + r b_2`` for ``p < nx``, ``r < ny`` (``b`` the supercell's reciprocal basis, from ``cell``),
    one pair of branches per grain."""
    b = 2 * np.pi * np.linalg.inv(cell).T
    return np.sort(np.concatenate([hexagonal_closed_form(k + p * b[:, 0] + r * b[:, 1], kn, m)
                                   for p in range(nx) for r in range(ny)]))


def assert_imports_leave_out(modules: str, banned: tuple[str, ...], timeout: float = 120) -> None:
    """Import ``modules`` (comma-separated) in a fresh interpreter of the checkout and fail if any of
    ``banned`` was imported with them."""
    code = (f"import sys, {modules}; bad = [m for m in {banned!r} if m in sys.modules]; "
            "assert not bad, bad")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, p.stderr


def assert_kinematic_matrix_matches(asm, dense_q, dofs: int):
    """B of eq. (23) on ``asm``'s contacts against ``dense_q(contacts, radii, u)``, the contact kinematics
    written out by hand in the calling test, for 3 random DOF vectors (``dofs`` per grain, per contact).
    Returns the contacts."""
    from grainmech.runtime.mechanics.contacts import find_contacts
    from grainmech.runtime.mechanics.stiffness import kinematic_matrix

    c = find_contacts(asm.centres, asm.radii, asm.cell)
    B = kinematic_matrix(c, asm.radii, asm.n_grains)
    assert B.shape == (dofs * c.n_contacts, dofs * asm.n_grains)
    rng = np.random.default_rng(1)
    for _ in range(3):
        u = rng.standard_normal(dofs * asm.n_grains)
        np.testing.assert_allclose(B @ u, dense_q(c, asm.radii, u), rtol=0, atol=1e-13)
    return c


EPS = np.finfo(float).eps


def ritz_residual_bound(K, mass, U, theta, p: int, n: int) -> np.ndarray:
    """[nb] a first-order bound on ``||K u_j - theta_j M u_j||_2`` for Ritz pairs ``(theta_j, u_j)`` of a
    ``p``-column search space computed in floating point (``K`` dense, ``mass`` the diagonal of ``M``):
    ``p (n + p) eps (||K||_2 + |theta_j| ||M||_2) ||u_j||_2``.

    The pencil ``(S^H K S, S^H M S)`` is formed from inner products of length ``<= n`` (each entry within
    ``n eps |s_a|^T |K| |s_b|``, Higham, *Accuracy and Stability*, eq. 3.5; ``p`` columns: ``p n`` in the
    2-norm on M-normalised columns), its ``p x p`` Hermitian eigenproblem is backward stable within ``p^2 eps``
    of its norm (Wilkinson's worst case for Householder tridiagonalisation), and the caller's own ``K @ U``
    adds ``n eps |K| |U|``; the errors of the pencil carry over to the residual through ``M S`` on a basis
    that is M-orthonormal up to column scaling.  A wrong vector (a wrong block, coefficient or normalisation)
    leaves a residual of the order of ``||K|| ||u||`` itself, ``1 / (p (n + p) eps)`` times the bound."""
    K = np.asarray(K)
    scale = np.linalg.norm(K, 2) + np.abs(theta) * float(np.max(mass))
    return p * (n + p) * EPS * scale * np.linalg.norm(U, axis=0)


def largest_eigenvalue(K, mass) -> float:
    """``lambda_max`` of the pencil ``(K, diag(mass))``, the 2-norm of ``M^-1/2 K M^-1/2`` (dense)."""
    import scipy.linalg as sl

    K = np.asarray(K)
    return float(sl.eigh(K, np.diag(mass), eigvals_only=True, subset_by_index=[K.shape[0] - 1] * 2)[0])


def eigenvalue_roundoff(lam_max: float, *lengths: int) -> float:
    """A bound on the absolute round-off of an eigenvalue of a symmetric-definite pencil whose largest
    eigenvalue is ``lam_max``, summed over computations whose inner products have the given ``lengths``
    (a dense ``eigh`` of order n: n; a Rayleigh-Ritz whose pencil is summed over a contact space of n_c
    rows: n_c): ``sum 2 sqrt(n) eps lam_max``.

    A backward-stable solver returns the exact eigenvalues of ``M^-1/2 K M^-1/2 + E``, and Weyl's theorem
    moves each by at most ``||E||_2``, a multiple of ``eps lam_max`` (so the relative error of ``lambda_i``
    is that multiple times its condition number ``lam_max / lambda_i``).  The multiple: the probabilistic
    bound of Higham & Mary (SIAM J. Sci. Comput. 41, 2019) for sums of length n with independent zero-mean
    rounding errors, ``c sqrt(n) u`` (``u = eps / 2``) except with a probability that falls like
    ``exp(-c^2 / 2)``, here with ``c = 4``; not the worst case ``n u``, which for a pencil summed over 1296
    contact rows reaches the errors the checks are there to catch."""
    return sum(2.0 * np.sqrt(n) for n in lengths) * EPS * lam_max


def overlapping_texts(fig) -> list[tuple[str, str]]:
    """Pairs of visible, non-empty text artists of ``fig`` whose extents (from the figure's renderer) overlap:
    titles, axis labels, annotations, texts and legend texts.  Tick labels are left out: matplotlib's locators
    and ``tight_layout`` place them, and those outside the view limits keep stale positions without being drawn."""
    from matplotlib.text import Text

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    texts, seen = [], set()
    ticks = {id(lab) for ax in fig.axes for lab in ax.get_xticklabels() + ax.get_yticklabels()
             + ax.get_xticklabels(minor=True) + ax.get_yticklabels(minor=True)}
    for t in fig.findobj(Text):
        if id(t) in seen or id(t) in ticks or not t.get_visible() or not str(t.get_text()).strip():
            continue
        seen.add(id(t))
        texts.append((str(t.get_text()), t.get_window_extent(renderer)))
    out = []
    for i in range(len(texts)):
        for j in range(i + 1, len(texts)):
            if texts[i][1].overlaps(texts[j][1]) and texts[i][1].width > 0 and texts[j][1].width > 0:
                out.append((texts[i][0], texts[j][0]))
    return out
