"""The factorisation backend of the experiments: ``K_ff`` factored once, solved for many right-hand sides.

Moved out of :mod:`grainmech.runtime.mechanics.experiments` (which re-exports these names).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

if TYPE_CHECKING:
    from grainmech.runtime.mechanics.experiments import Experiment, System

SOLVERS = ("auto", "splu", "cholmod", "cg")
#: relative size of a pivot below which K_ff is declared singular (a floppy mode)
PIVOT_TOL = 1e-12
#: relative residual of the solves above which the result is refused
RESIDUAL_TOL = 1e-8


class FloppyModeError(ValueError):
    """``K_ff`` is singular: the load-bearing assembly has a mechanism (floppy mode)."""


# ---- factorisation ---------------------------------------------------------------------------------

def cholmod_available() -> bool:
    try:
        import sksparse.cholmod  # noqa: F401
    except Exception:
        return False
    return True


def null_mode(K: sp.spmatrix) -> np.ndarray:
    """Positions (in K) of the DOFs a near-null vector of the PSD ``K`` moves: shifted inverse iteration.

    Used only to name the grains of a floppy mode in an error message.
    """
    from scipy.sparse.linalg import splu

    n = K.shape[0]
    d = np.abs(K.diagonal())
    eps = 1e-8 * max(float(d.max()), 1e-300)
    lu = splu(sp.csc_matrix(K + eps * sp.eye(n)), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
    x = np.random.default_rng(0).standard_normal(n)
    for _ in range(3):
        x = lu.solve(x)
        x /= np.linalg.norm(x)
    return np.flatnonzero(np.abs(x) > 0.1 * np.abs(x).max())


class SuperLULimitError(RuntimeError):
    """SuperLU failed on a system too large for it (not a floppy mode): use the sparse Cholesky."""


class Factor:
    """A factorisation of the symmetric positive definite ``K_ff``, made once, solved many times.

    ``solver``: 'splu' (``scipy.sparse.linalg.splu`` with ``permc_spec='MMD_AT_PLUS_A'`` and
    ``SymmetricMode``),
    'cholmod' (``sksparse.cholmod.cholesky``), 'auto' (cholmod when importable), or 'cg': no
    factorisation, conjugate gradients on the Jacobi-scaled matrix for every solve
    (:mod:`grainmech.runtime.mechanics.cg`; ``iterative`` is then True and ``iterations`` lists the
    iteration count of each solve), preconditioned by the two-level ``cg.TwoLevel`` when ``coarse``
    [n, m] (a basis of slow modes of ``K``, e.g. ``cg.rigid_aggregates``) is given.  CG does not
    see a mechanism that the loads do not excite (its energy is then still the relaxed one); the
    direct solvers refuse every singular ``K_ff``.
    Raises :class:`FloppyModeError` when ``K_ff`` is singular: SuperLU reports
    an exactly singular factor, or a pivot is below ``PIVOT_TOL`` times the
    largest, or CHOLMOD finds the matrix not positive definite.  ``dof_names``
    [n] (original DOF indices) lets the message name the grains involved, grain ``dof //
    dofs_per_grain`` (3 for disks, 6 for spheres).
    """

    def __init__(self, K: sp.spmatrix, solver: str = "auto", dof_names: np.ndarray | None = None, *,
                 overwrite_K: bool = False, dofs_per_grain: int = 3, coarse: sp.spmatrix | None = None):
        if solver not in SOLVERS:
            raise ValueError(f"unknown solver {solver!r}; expected one of {', '.join(SOLVERS)}")
        if solver == "cholmod" and not cholmod_available():
            raise ValueError("solver='cholmod' needs scikit-sparse (sksparse.cholmod), which is not importable; "
                             "use solver='splu' or 'auto'")
        if solver == "auto":
            solver = "cholmod" if cholmod_available() else "splu"
        # The Factor holds one copy of K_ff, the Jacobi-scaled Ks, scaled in place (in K's own arrays when
        # overwrite_K and K is a float CSC matrix): at 1e6 grains every copy is ~0.6 GB, and holding three
        # during the factorisation (K, its CSC copy, Ks) put SuperLU at 16 647 MiB instead of 16 133 MiB
        Ks = sp.csc_matrix(K, dtype=float, copy=not overwrite_K)
        self.n = Ks.shape[0]
        self.solver = solver if self.n else "none"
        self.dof_names = np.arange(self.n) if dof_names is None else np.asarray(dof_names)
        self.dofs_per_grain = int(dofs_per_grain)
        t0 = time.perf_counter()
        # Jacobi scaling: factor Ks = S K S with S = diag(K)^-1/2, so the pivot test below compares
        # dimensionless pivots (translations ~ K_n and rotations ~ K_s R^2 have different units, and an
        # unscaled 1e-12 test flagged positive definite systems as floppy at K_s/K_n = 1e-9)
        diag = Ks.diagonal() if self.n else np.zeros(0)
        dead = np.flatnonzero(~(diag > 0))
        if dead.size:
            self._floppy(dead, "DOFs with no stiffness at all")
        self.scale = 1.0 / np.sqrt(diag)
        Ks.data *= self.scale[Ks.indices]                           # rows
        Ks.data *= np.repeat(self.scale, np.diff(Ks.indptr))        # columns
        self.Ks = Ks
        self.iterations: list[int] = []
        if self.n == 0:
            self._solve = lambda rhs: np.zeros_like(rhs)
        elif solver == "cg":
            from grainmech.runtime.mechanics.cg import TwoLevel

            # the coarse space of K (rigid motions of boxes of grains) is S^-1 P for the scaled Ks = S K S
            self._precondition = None if coarse is None else TwoLevel(Ks, sp.diags(1.0 / self.scale) @ coarse)
            self._solve = self._unscaled(self._cg)
        elif solver == "splu":
            self._factor_splu()
        else:
            self._factor_cholmod()
        self.seconds = time.perf_counter() - t0

    @property
    def K(self) -> sp.csc_matrix:
        """``K_ff`` itself, rebuilt from ``Ks`` (a new matrix; for error diagnostics and checks)."""
        d = sp.diags(1.0 / self.scale)
        return sp.csc_matrix(d @ self.Ks @ d)

    def _floppy(self, positions: np.ndarray, how: str):
        if positions.size:
            what = f"{positions.size} near-zero pivot(s) at DOFs of grain(s)"
        else:
            positions = null_mode(self.K)
            what = "a null mode (shifted inverse iteration) moving grain(s)"
        grains = np.unique(self.dof_names[positions] // self.dofs_per_grain)
        shown = ", ".join(str(int(g)) for g in grains[:20]) + (" ..." if grains.size > 20 else "")
        raise FloppyModeError(
            f"the stiffness matrix of the {self.n} free DOFs is singular ({how}): {what} {shown}. The "
            f"load-bearing assembly has a floppy mode (a mechanism); add contacts or shear/rotational stiffness, "
            f"or remove those grains.")

    def _factor_splu(self):
        from scipy.sparse.linalg import splu

        try:
            # SymmetricMode with diagonal pivots (K_ff is symmetric positive semi-definite, so no pivoting is
            # needed, as in Cholesky) keeps the symmetric MMD ordering: 1.1 s instead of 405 s for 3e4 DOFs
            # (periodic hexagonal, 1e4 grains). diag_pivot_thresh=0: SuperLU's default threshold 1 still
            # swapped rows whenever an off-diagonal entry was larger (rotation columns, K_s R vs K_s R^2):
            # 18.7 s and 40x the fill on an unscaled tridisperse K_ff of 4608 grains, 0.04 s with it
            lu = splu(self.Ks, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        except RuntimeError as exc:  # "Factor is exactly singular"
            self._floppy(np.arange(0), f"SuperLU: {exc}")
        except (SystemError, MemoryError) as exc:
            # out of memory or SuperLU's 32-bit indices overflowing: the performance notes record SystemError
            # in gstrf at 1e6 grains; this Factor (one scaled copy of K_ff) measured 186-192 s and 15.8 GiB there
            raise SuperLULimitError(
                f"SuperLU could not factor the {self.n} free DOFs ({type(exc).__name__}: {exc}); it needs about 16 GB "
                f"at 1e6 grains (3e6 DOFs), a sparse Cholesky half that. Install the optional one "
                f"(pip install '.[fast]': scikit-sparse's CHOLMOD, needs libsuitesparse-dev) and use "
                f"solver='auto' or 'cholmod', or identify on a smaller assembly.") from exc
        self.fill_nnz = int(lu.L.nnz + lu.U.nnz)
        d = np.abs(lu.U.diagonal())
        small = np.flatnonzero(d < PIVOT_TOL)  # the scaled matrix has unit diagonal
        if small.size:
            # column j of L U is column i of K with perm_c[i] = j
            inv = np.empty_like(lu.perm_c)
            inv[lu.perm_c] = np.arange(lu.perm_c.size)
            self._floppy(inv[small], "SuperLU pivots of the Jacobi-scaled matrix below 1e-12")
        self._solve = self._unscaled(lu.solve)

    def _factor_cholmod(self):
        from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky

        try:
            f = cholesky(self.Ks)
        except CholmodNotPositiveDefiniteError as exc:
            self._floppy(np.arange(0), f"CHOLMOD: {exc}")
        # The pivots L_ii^2, read from the factor as it is (supernodal for these matrices): f.L() would convert it
        # to a simplicial copy and return a scipy copy of that, 1.95x the peak memory of the factorisation itself
        # (18 669 spheres: 5.26 GB instead of 2.69 GB) and slower solves. A supernodal factorisation raises at a
        # non-positive pivot (above); a simplicial one is LDL' and does not stop, so D holds the negative pivot
        # (tests/test_factor.py), which f.L() used to refuse and this test now names.
        dL = f.D()
        small = np.flatnonzero(~(dL >= PIVOT_TOL))  # the scaled matrix has unit diagonal; NaN is small too
        if small.size:
            self._floppy(f.P()[small], "CHOLMOD pivots of the Jacobi-scaled matrix below 1e-12")
        self._solve = self._unscaled(f.solve_A if hasattr(f, "solve_A") else f)

    @property
    def iterative(self) -> bool:
        """True for 'cg': solves are accurate to the CG tolerance, not to round-off."""
        return self.solver == "cg"

    def _cg(self, rhs_scaled):
        from grainmech.runtime.mechanics.cg import CGError, block_cg

        try:
            x, it = block_cg(self.Ks, rhs_scaled, M=self._precondition)
        except CGError as exc:
            raise FloppyModeError(f"the {self.n} free DOFs: {exc}") from exc
        self.iterations.append(it)
        return x

    def apply(self, x: np.ndarray) -> np.ndarray:
        """``K_ff x`` for [n] or [n, k], from the scaled copy (``K = S^-1 Ks S^-1``)."""
        sc = self.scale if x.ndim == 1 else self.scale[:, None]
        return (self.Ks @ (x / sc)) / sc

    def _unscaled(self, solve_scaled):
        """``K^-1 rhs = S Ks^-1 (S rhs)`` from a solver of the scaled matrix."""
        s = self.scale

        def solve(rhs):
            sc = s if rhs.ndim == 1 else s[:, None]
            return sc * np.asarray(solve_scaled(sc * rhs)).reshape(rhs.shape)

        return solve

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``K^{-1} rhs`` for [n] or [n, k]; refuses a relative residual above ``RESIDUAL_TOL``."""
        rhs = np.asarray(rhs, dtype=float)
        if self.n == 0:
            return np.zeros_like(rhs)
        x = np.asarray(self._solve(rhs))
        x = x.reshape(rhs.shape)
        res = self.apply(x) - rhs  # without a copy of K
        scale = np.linalg.norm(rhs)
        if scale > 0 and np.linalg.norm(res) > RESIDUAL_TOL * scale:
            raise FloppyModeError(f"the solve of K_ff has a relative residual {np.linalg.norm(res) / scale:.2e} "
                                  f"> {RESIDUAL_TOL}: K_ff is (nearly) singular, a floppy mode")
        return x


class FactorCache:
    """One :class:`Factor` per DOF partition of a system (experiments sharing a partition share it)."""

    def __init__(self, system: System, solver: str = "auto"):
        self.system = system
        self.solver = solver
        self._factors: dict[bytes, Factor] = {}

    def get(self, exp: Experiment) -> Factor:
        key = exp.partition_key
        if key not in self._factors:
            free = self.system.dofs[~exp.prescribed]
            # a fresh CSC submatrix that only the Factor will hold: it is scaled in place
            coarse = None
            if self.solver == "cg":
                from grainmech.runtime.mechanics.cg import rigid_aggregates

                coarse = rigid_aggregates(self.system.centres, free, self.system.dof_per_grain)
            self._factors[key] = Factor(self.system.S[free][:, free].tocsc(), self.solver, dof_names=free,
                                        overwrite_K=True, dofs_per_grain=self.system.dof_per_grain, coarse=coarse)
        return self._factors[key]

    def cached(self, exp: Experiment) -> bool:
        """Whether ``exp``'s partition has been factored already (its next :meth:`get` costs nothing)."""
        return exp.partition_key in self._factors

    @property
    def factors(self) -> list[Factor]:
        return list(self._factors.values())
