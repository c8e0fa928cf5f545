"""The jammed tridisperse packing protocol (quench, fixed pressure, finish)."""

from __future__ import annotations

import numpy as np

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.packing.relax import _finish, _relax_box, _relax_pressure
from grainmech.runtime.packing.sizes import TRIDISPERSE_RADII, tridisperse_counts
from grainmech.runtime.packing.soft import _Soft

PHI_START = 0.88  # a random quench here is well above the jamming point (~0.84 in 2-D)
SOLVERS = ("preconditioned", "lbfgs")  #: values of tridisperse(solver=...)
PHI_JAM = 0.845  # about where these packings jam (O'Hern et al. 2003: ~0.84 in 2-D); sets the first pressure


def _side(radii: np.ndarray, phi: float) -> float:
    return float(np.sqrt(np.pi * np.sum(radii**2) / phi))


def tridisperse(n_grains: int, seed: int, *, phi_target: float | None = None, overlap: float = 1e-4,
                tol: float = 1e-6, max_steps: int = 200_000, verbose: bool = False,
                solver: str = "lbfgs") -> Assembly:
    """A jammed tridisperse periodic packing of Section 4.2, reproducible from ``seed``.

    Parameters
    ----------
    n_grains : number of disks (>= 32); radii 0.019, 0.022, 0.028 mm in counts
        :func:`tridisperse_counts` (52/26/22 %), randomly assigned to grains.
    seed : seed of ``numpy.random.Generator(PCG64(seed))``.
    phi_target : None (default): just above jamming, where the mean relative overlap
        ``<delta/(R_a+R_b)>`` is within a factor 1.5 of ``overlap``.
        A number: relax at exactly this packing fraction (ValueError if it is below
        the jamming point of the quench, i.e. the disks stop touching).
    overlap : target mean relative overlap of the contacts (how far above jamming).
    tol : the final state has ``max_i |net force on i| < tol * mean contact force``
        (harmonic forces ``k delta``; :func:`packing_diagnostics` recomputes it).
    max_steps : iteration limit of each minimisation (RuntimeError beyond it).
    verbose : print each stage's iterations, overlap, residual and elapsed time.
    solver : ``"lbfgs"`` (default): plain L-BFGS for the quench and the pressure relaxation,
        Newton steps on the sparse stiffness with L-BFGS in between for the finish.
        ``"preconditioned"``: the same stages, the finish (from a residual of 1e-3 to ``tol``) by
        L-BFGS preconditioned with the factorised contact stiffness
        (:mod:`grainmech.runtime.packing.precondition`): 12-31 iterations at N <= 1152 but about
        1000 at N = 4608, overlap 1e-4, and 0.77-1.10x the default's speed in
        ``grainmech bench packing`` (docs/packing.md), so not the default.
        Both reach the same ``tol``.

    Returns an :class:`Assembly` named ``"tridisperse N={n} seed={seed}"`` in a
    square cell; ``find_contacts`` with its default tolerance finds every
    overlapping pair.  Rattlers (grains with too few contacts to be held) are kept:
    find them with :func:`grainmech.runtime.mechanics.contacts.rattlers`.
    """
    import time

    if int(n_grains) != n_grains or n_grains < 32:
        raise ValueError(f"n_grains must be an integer >= 32, got {n_grains!r}")
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if phi_target is not None and not (0.5 < phi_target < 0.99):
        raise ValueError(f"phi_target must be a packing fraction in (0.5, 0.99), got {phi_target!r}")
    if not (0 < overlap < 0.1):
        raise ValueError(f"overlap must be in (0, 0.1), got {overlap!r}")
    if not (0 < tol < 1):
        raise ValueError(f"tol must be in (0, 1), got {tol!r}")
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    pre = solver == "preconditioned"
    n, seed = int(n_grains), int(seed)
    t0 = time.perf_counter()
    rng = np.random.Generator(np.random.PCG64(seed))
    radii = rng.permutation(np.repeat(np.array(TRIDISPERSE_RADII), tridisperse_counts(n)))
    phi = PHI_START if phi_target is None else max(PHI_START, phi_target)
    L = _side(radii, phi)
    x = rng.random((n, 2)) * L
    coarse = max(tol, 1e-3)  # intermediate states need not be relaxed tightly
    log = (lambda *a: print(f"[tridisperse {time.perf_counter() - t0:7.2f} s]", *a)) if verbose else (lambda *a: None)

    def fail(what, st):
        raise RuntimeError(f"tridisperse N={n} seed={seed}: {what} did not converge "
                           f"(residual {st.residual:.2e} > tol {tol:.1e} within {max_steps} iterations)")

    floor = 1e-12 if phi_target is not None else 1e-3 * overlap
    sys = _Soft(radii, L)
    x, st, it, ok = _relax_box(sys, x, 1e-2, floor, max_steps)  # the quench
    log(f"quench at phi={phi:.4f}: {it} iterations, overlap {st.overlap:.3e}, residual {st.residual:.2e}")
    if not ok:
        fail("the quench", st)
    if phi_target is not None:
        if phi_target < phi:
            Lt = _side(radii, phi_target)
            x, L = x * (Lt / L), Lt
            sys = _Soft(radii, L)
            x, st, it, ok = _relax_box(sys, x, coarse, floor, max_steps)
            log(f"decompressed to phi={phi_target:.4f}: {it} iterations, overlap {st.overlap:.3e}")
        if st.overlap_max < floor:
            raise ValueError(f"phi_target={phi_target} is below the jamming point of this packing (seed {seed}): "
                             "the relaxed disks do not touch")
        if not ok:
            fail("the decompression", st)
    else:
        # the pressure that gives the target overlap: sum f.l / 2A = N_c <delta sigma> / 2A with
        # about 1.95 contacts per grain and phi ~ 0.845 at jamming (2-D tridisperse); refined below
        i, j = sys.pairs(x)[:2]
        P = overlap * 1.95 * n * float(np.mean((radii[i] + radii[j]) ** 2)) / (2.0 * _side(radii, PHI_JAM) ** 2)
        xt, lam, sysp = x, 0.0, _Soft(radii, L)
        for _ in range(8):
            xt, lam, st, it, ok = _relax_pressure(sysp, xt, lam, P, coarse, max_steps)
            log(f"at pressure {P:.3e}: {it} iterations, phi={phi * np.exp(-2 * lam):.6f}, "
                f"overlap {st.overlap:.3e}, residual {st.residual:.2e}")
            if not ok:
                fail("the pressure relaxation", st)
            if abs(np.log(st.overlap / overlap)) < np.log(1.25):
                break
            P *= overlap / st.overlap  # overlap ~ pressure near jamming
        else:
            raise RuntimeError(f"tridisperse N={n} seed={seed}: the jamming search did not reach overlap {overlap}")
        L = L * float(np.exp(lam))
        x = xt * float(np.exp(lam))
        sys = _Soft(radii, L)
    if pre:
        x, st, it, ok = _relax_box(sys, x, tol, floor, max_steps, precondition=True)
        log(f"finish, preconditioned: {it} iterations, residual {st.residual:.2e}")
    else:
        x, st, ok = _finish(sys, x, tol, floor, max_steps, log)
    log(f"final: phi={np.pi * np.sum(radii**2) / L**2:.6f} overlap {st.overlap:.3e} residual {st.residual:.2e} "
        f"({sys.evals} force evaluations, {sys.rebuilds} neighbour lists)")
    if st.overlap_max < floor:
        raise ValueError(f"phi_target={phi_target} is below the jamming point of this packing (seed {seed}): "
                         "the relaxed disks do not touch")
    if not ok:
        fail("the final relaxation", st)
    if phi_target is None and abs(np.log(st.overlap / overlap)) > np.log(1.5):
        raise RuntimeError(f"tridisperse N={n} seed={seed}: overlap {st.overlap:.3e} is not within 1.5x of {overlap}")
    centres = np.mod(x, L)
    centres[centres >= L] = 0.0
    return Assembly(centres=centres, radii=radii, cell=np.diag([L, L]), name=f"tridisperse N={n} seed={seed}")

