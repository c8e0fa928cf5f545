"""The jammed packing protocol (quench, fixed pressure, finish), one for disks and spheres.

:func:`tridisperse` builds Section 4.2's disk packings, :func:`spheres` polydisperse sphere
packings in a cubic cell; both run :func:`_jam`, whose every step takes the dimension from the
positions (``dim`` columns).  Only the constants that describe the jamming point differ by
dimension (:data:`PHI_START`, :data:`PHI_JAM`, :data:`CONTACTS_AT_JAMMING`).
"""

from __future__ import annotations

import time

import numpy as np

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.assembly.limits import check_grains
from grainmech.runtime.packing.kernels import resolve
from grainmech.runtime.packing.relax import finish_in_box, relax_box, relax_pressure
from grainmech.runtime.packing.sizes import (TRIDISPERSE_FRACTIONS, TRIDISPERSE_RADII, check_distribution,
                                             size_counts, tridisperse_counts)
from grainmech.runtime.packing.soft import Soft, list_cutoff

SOLVERS = ("preconditioned", "lbfgs")  #: values of tridisperse(solver=...) and spheres(solver=...)
#: values of tridisperse(protocol=...) and spheres(protocol=...): the pressure search in one
#: relaxation from the quench ("direct", the default) or down a ladder of pressures ("ladder")
PROTOCOLS = ("direct", "ladder")
#: the ladder: each intermediate pressure is this fraction of the one before, starting from the
#: quench's virial pressure, until the target overlap is less than a factor 1 / LADDER_FACTOR away
LADDER_FACTOR = 0.1
#: residual of the ladder's intermediate relaxations (the last one, at the target pressure, to 1e-3):
#: handed to the finish at 1e-2 or 3e-3 a packing lost half its overlap in the fixed cell (docs/packing.md)
LADDER_TOL = 1e-2
#: random quench here, above jamming (2-D: ~0.84, O'Hern et al. 2003; 3-D: ~0.64-0.66).  In 3-D
#: the margin is small on purpose: from 0.72 the enthalpy relaxation of 500 spheres at overlap
#: 1e-4 needed 10 006 iterations, from 0.68 4 282 (docs/packing.md)
PHI_START = {2: 0.88, 3: 0.68}
#: about where the packings jam (O'Hern et al. 2003, PRE 68 011306: ~0.84 in 2-D, ~0.64 in 3-D);
#: with CONTACTS_AT_JAMMING it sets the first pressure of the search, which is then refined
PHI_JAM = {2: 0.845, 3: 0.645}
#: contacts per grain at jamming: z/2 with z ~ 2 dim (isostatic) less the rattlers
CONTACTS_AT_JAMMING = {2: 1.95, 3: 2.9}
#: residual (max net force / mean contact force) of the quench (``quench_tol=None``); 0.1 was measured: 1.3-1.5x
#: fewer iterations in 3-D at overlap 1e-2, 1.1-1.2x at 1e-4, the pressure stage spending most of what the quench
#: saves, none in 2-D (docs/packing.md, "The quench tolerance"), so it is an option
QUENCH_TOL = {2: 1e-2, 3: 1e-2}
#: largest number of unknowns (dim * n) of a packing finished by Newton steps; above it the finish is L-BFGS
#: alone.  3-D: a sparse LU of the 3-D stiffness fills in far more than in 2-D (SuperLU, MMD: 0.1 s at 500
#: spheres, 8 s at 4000, 120 s at 13 500).  2-D: 70 s per factorisation at 1e5 disks (7.0e7 entries), three
#: in the finish of tridisperse(100_000, 1, overlap=1e-2, kernel="numba"), none of them converging: 203 s of
#: its 659 s (docs/packing.md); every packing up to 25 000 disks is finished as before
NEWTON_MAX_DOF = {2: 50_000, 3: 6000}
#: the finished packing's mean overlap must lie within this factor of the target (``overlap``)
OVERLAP_WINDOW = 1.5
#: rounds of (pressure stage, fixed-cell finish) while the finish leaves the overlap window
FINISH_ROUNDS = 3
#: the fewest spheres of spheres(): a cubic cell must hold twice the largest contact distance
MIN_SPHERES = 64


def box_side(radii: np.ndarray, phi: float, dim: int = 2) -> float:
    """Side of the square (2-D) or cubic (3-D) cell where ``radii`` fill the fraction ``phi``."""
    if dim == 2:
        return float(np.sqrt(np.pi * np.sum(radii**2) / phi))
    return float(np.cbrt(4.0 / 3.0 * np.pi * np.sum(radii**3) / phi))


def _check_common(n_grains, seed, phi_target, overlap, tol, solver, n_min: int, kernel: str = "numpy",
                  protocol: str = "direct", quench_tol=None, max_steps: int = 1) -> None:
    from grainmech.runtime.bounds import count

    # each minimisation needs at least one step (0 ran none and ended in a RuntimeError of the relaxation)
    count("max_steps", max_steps, 1, 10**9, "iterations of each minimisation")
    if isinstance(n_grains, bool) or int(n_grains) != n_grains or n_grains < n_min:
        raise ValueError(f"n_grains must be an integer >= {n_min}, got {n_grains!r}")
    check_grains(int(n_grains), "packing", identify=False)
    if isinstance(seed, bool) or int(seed) != seed or seed < 0 or seed >= 2**63:
        raise ValueError(f"seed must be a non-negative integer below 2**63, got "
                         f"{seed if abs(int(seed)) < 10**20 else 'an integer of %d digits' % len(str(int(seed)))}")
    if phi_target is not None and not (0.5 < phi_target < 0.99):
        raise ValueError(f"phi_target must be a packing fraction in (0.5, 0.99), got {phi_target!r}")
    if not (0 < overlap < 0.1):
        raise ValueError(f"overlap must be in (0, 0.1), got {overlap!r}")
    if not (0 < tol < 1):
        raise ValueError(f"tol must be in (0, 1), got {tol!r}")
    if quench_tol is not None and (isinstance(quench_tol, bool) or not isinstance(quench_tol, (int, float))
                                   or not (0 < quench_tol < 1)):
        raise ValueError(f"quench_tol must be None or a residual in (0, 1), got {quench_tol!r}")
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    resolve(kernel)  # a named error for an unknown kernel, or numba asked for and absent
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    if protocol == "ladder" and phi_target is not None:
        raise ValueError("protocol='ladder' searches the pressure of the target overlap; with phi_target the "
                         "packing fraction is fixed and there is no pressure search")


def check_sphere_options(n_grains, seed, *, phi_target=None, overlap=1e-4, tol=1e-6, max_steps=200_000,
                         solver="lbfgs", kernel="numpy", protocol="direct", quench_tol=None) -> None:
    """The checks :func:`spheres` makes of its options before any work (at least :data:`MIN_SPHERES` spheres, an
    overlap in (0, 0.1), ...), for a caller that validates them before it builds (a scene, an ensemble's members);
    ValueError whose message starts with the option's name."""
    _check_common(n_grains, seed, phi_target, overlap, tol, solver, MIN_SPHERES, kernel, protocol, quench_tol,
                  max_steps)


def tridisperse(n_grains: int, seed: int, *, phi_target: float | None = None, overlap: float = 1e-4,
                tol: float = 1e-6, max_steps: int = 200_000, verbose: bool = False,
                solver: str = "lbfgs", kernel: str = "numpy", protocol: str = "direct",
                quench_tol: float | None = None) -> Assembly:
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
    kernel : ``"numpy"`` (default), ``"numba"`` or ``"auto"`` (numba where it is installed): the
        force pass, neighbour list and L-BFGS algebra in numpy or compiled
        (:mod:`grainmech.runtime.packing.kernels`, the extra ``grainmech[fast-packing]``).  The
        same protocol and tolerances, each bit for bit reproducible from ``seed``, but other
        round-off, so other packings of the same statistics: the default keeps every packing the
        project has built (those of Tables 2-4 among them) unchanged (docs/packing.md).
    protocol : ``"direct"`` (default): one enthalpy relaxation from the quench at the pressure of
        the target overlap.  ``"ladder"``: from the quench's virial pressure down by factors of
        :data:`LADDER_FACTOR`, each intermediate relaxation to a residual of :data:`LADDER_TOL`,
        then the same last relaxation and finish; other packings of the same statistics.
        Measured (numba kernel, overlap 1e-4): 1.2-2.2x faster at N = 4608 (seeds 1-4),
        0.7-1.5x at N = 1152 (docs/packing.md), so an option, not the default.
    quench_tol : residual at which the quench from random centres stops (stage 1); None (default):
        :data:`QUENCH_TOL` of the dimension (1e-2 for disks).  A looser one (0.1) hands the search for
        a stable network to the pressure stage sooner; the same final ``tol`` and checks, other
        packings of the same statistics (measured in docs/packing.md, "The quench tolerance").

    Returns
    -------
    Assembly
        named ``"tridisperse N={n} seed={seed}"`` in a
        square cell; ``find_contacts`` with its default tolerance finds every
        overlapping pair.  Rattlers (grains with too few contacts to be held) are kept:
        find them with :func:`grainmech.runtime.mechanics.contacts.rattlers`.
    """
    _check_common(n_grains, seed, phi_target, overlap, tol, solver, 32, kernel, protocol, quench_tol, max_steps)
    n, seed = int(n_grains), int(seed)
    rng = np.random.Generator(np.random.PCG64(seed))
    radii = rng.permutation(np.repeat(np.array(TRIDISPERSE_RADII), tridisperse_counts(n)))
    return _jam(radii, rng, 2, f"tridisperse N={n} seed={seed}", phi_target=phi_target, overlap=overlap,
                tol=tol, max_steps=max_steps, verbose=verbose, solver=solver, kernel=kernel, protocol=protocol,
                quench_tol=quench_tol)


def spheres(n_grains: int, seed: int, *, radii=TRIDISPERSE_RADII, fractions=TRIDISPERSE_FRACTIONS,
            phi_target: float | None = None, overlap: float = 1e-4, tol: float = 1e-6,
            max_steps: int = 200_000, verbose: bool = False, solver: str = "lbfgs",
            kernel: str = "numpy", protocol: str = "direct", quench_tol: float | None = None) -> Assembly:
    """A jammed polydisperse periodic sphere packing in a cubic cell, reproducible from ``seed``.

    The protocol of :func:`tridisperse` in three dimensions: harmonic soft spheres
    (``f = k delta n``), random centres at packing fraction 0.68 quenched by L-BFGS, one L-BFGS
    minimisation of the enthalpy ``U + P V`` over the positions and the cell size at the pressure
    that gives the mean relative overlap ``overlap``, and the fixed-cell finish (Newton steps on
    the sparse stiffness) to ``tol``.

    Parameters
    ----------
    n_grains : number of spheres (>= 64).
    seed : seed of ``numpy.random.Generator(PCG64(seed))``.
    radii, fractions : the discrete size distribution: radii (mm) and their number fractions
        (summing to 1); counts by largest remainder (:func:`~grainmech.runtime.packing.sizes.size_counts`),
        randomly assigned to spheres.  Default: Section 4.2's tridisperse sizes as spheres
        (52 % radius 19 um, 26 % 22 um, 22 % 28 um), the distribution of the 2-D packings.
    phi_target, overlap, tol, max_steps, verbose, solver, kernel, protocol, quench_tol : as in :func:`tridisperse`
        (``protocol="ladder"`` in 3-D, overlap 1e-4: 0.9-1.4x at 500 spheres, seeds 1-4, where it also
        jammed seed 2, on which the direct protocol raises; 2.1x in CPU time at 2000 spheres, seed 1,
        one run each, not side by side; docs/packing.md).

    Returns
    -------
    Assembly
        with [n, 3] centres and a cubic [3, 3] cell, named
        ``"spheres N={n} seed={seed}"`` (the radii and fractions appended when they are not the
        default).  Rattlers are kept; :func:`packing_diagnostics` reports them (spheres with fewer
        than 4 = dim + 1 contacts cannot be held by frictionless contacts).
    """
    _check_common(n_grains, seed, phi_target, overlap, tol, solver, MIN_SPHERES, kernel, protocol, quench_tol,
                  max_steps)
    rs, fs = check_distribution(radii, fractions)
    n, seed = int(n_grains), int(seed)
    rng = np.random.Generator(np.random.PCG64(seed))
    R = rng.permutation(np.repeat(np.array(rs), size_counts(n, fs)))
    name = f"spheres N={n} seed={seed}"
    if (rs, fs) != (TRIDISPERSE_RADII, TRIDISPERSE_FRACTIONS):
        name += f" radii={list(rs)} fractions={list(fs)}"
    return _jam(R, rng, 3, name, phi_target=phi_target, overlap=overlap, tol=tol, max_steps=max_steps,
                verbose=verbose, solver=solver, kernel=kernel, protocol=protocol, quench_tol=quench_tol)


def _jam(radii: np.ndarray, rng: np.random.Generator, dim: int, name: str, *, phi_target, overlap, tol,
         max_steps, verbose, solver, kernel="numpy", protocol="direct", quench_tol=None) -> Assembly:
    """The protocol of :func:`tridisperse` for ``dim`` = 2 or 3; ``rng`` draws the first centres."""
    pre = solver == "preconditioned"
    kernel = resolve(kernel)
    n = radii.shape[0]
    t0 = time.perf_counter()
    phi = PHI_START[dim] if phi_target is None else max(PHI_START[dim], phi_target)
    L = box_side(radii, phi, dim)
    x = rng.random((n, dim)) * L
    # the compiled kernel works on the grains in cell order (labels restored at the end): its force pass
    # gathers and scatters by grain, and random labels make those accesses random in memory
    drawn = radii
    order = cell_order(x, L, list_cutoff(radii)) if kernel == "numba" else None
    if order is not None:
        x, radii = x[order], radii[order]
    coarse = max(tol, 1e-3)  # intermediate states need not be relaxed tightly
    log = (lambda *a: print(f"[{name} {time.perf_counter() - t0:7.2f} s]", *a)) if verbose else (lambda *a: None)

    def fail(what, st):
        raise RuntimeError(f"{name}: {what} did not converge "
                           f"(residual {st.residual:.2e} > tol {tol:.1e} within {max_steps} iterations)")

    def unjammed():
        return ValueError(f"phi_target={phi_target} is below the jamming point of this packing ({name}): "
                          "the relaxed grains do not touch")

    floor = 1e-12 if phi_target is not None else 1e-3 * overlap

    def finish(sys, x):
        """The fixed-cell relaxation to ``tol`` and its checks; returns ``(x, state)``."""
        if pre:
            x, st, it, ok = relax_box(sys, x, tol, floor, max_steps, precondition=True)
            log(f"finish, preconditioned: {it} iterations, residual {st.residual:.2e}")
        else:
            x, st, ok = finish_in_box(sys, x, tol, floor, max_steps, log, newton=dim * n <= NEWTON_MAX_DOF[dim])
        log(f"final: phi={phi * (box_side(radii, phi, dim) / L) ** dim:.6f} overlap {st.overlap:.3e} "
            f"residual {st.residual:.2e} ({sys.evals} force evaluations, {sys.rebuilds} neighbour lists)")
        if st.overlap_max < floor:
            raise unjammed()
        if not ok:
            fail("the final relaxation", st)
        return x, st

    sys = Soft(radii, L, dim, kernel)
    qtol = QUENCH_TOL[dim] if quench_tol is None else float(quench_tol)
    x, st, it, ok = relax_box(sys, x, qtol, floor, max_steps)  # the quench
    log(f"quench at phi={phi:.4f}: {it} iterations, overlap {st.overlap:.3e}, residual {st.residual:.2e}")
    if not ok:
        fail("the quench", st)
    if phi_target is not None:
        if phi_target < phi:
            Lt = box_side(radii, phi_target, dim)
            x, L = x * (Lt / L), Lt
            sys = Soft(radii, L, dim, kernel)
            x, st, it, ok = relax_box(sys, x, coarse, floor, max_steps)
            log(f"decompressed to phi={phi_target:.4f}: {it} iterations, overlap {st.overlap:.3e}")
        if st.overlap_max < floor:
            raise unjammed()
        if not ok:
            fail("the decompression", st)
    else:
        # the pressure that gives the target overlap: sum f.l / (dim V) = N_c <delta sigma> / (dim V)
        # with CONTACTS_AT_JAMMING contacts per grain at PHI_JAM; refined below
        xt, lam, sysp = x, 0.0, Soft(radii, L, dim, kernel)
        if protocol == "ladder":
            # the quench is a packing at its virial pressure (residual 1e-2): down from there, each
            # stage started from a state near a stable network at a higher pressure
            P, ov = sys.evaluate(x)[2] / (dim * L**dim), st.overlap
            while overlap / ov < LADDER_FACTOR:
                P *= LADDER_FACTOR
                xt, lam, st, it, ok = relax_pressure(sysp, xt, lam, P, max(tol, LADDER_TOL), max_steps)
                log(f"ladder at pressure {P:.3e}: {it} iterations, overlap {st.overlap:.3e}, "
                    f"residual {st.residual:.2e}")
                if not ok:
                    fail("the pressure ladder", st)
                ov = st.overlap
            P *= overlap / ov  # overlap ~ pressure near jamming
        else:
            i, j = sys.pairs(x)[:2]
            P = (overlap * CONTACTS_AT_JAMMING[dim] * n * float(np.mean((radii[i] + radii[j]) ** 2))
                 / (dim * box_side(radii, PHI_JAM[dim], dim) ** dim))
        L0 = L
        for rounds in range(FINISH_ROUNDS):
            for _ in range(8):
                xt, lam, st, it, ok = relax_pressure(sysp, xt, lam, P, coarse, max_steps)
                log(f"at pressure {P:.3e}: {it} iterations, phi={phi * np.exp(-dim * lam):.6f}, "
                    f"overlap {st.overlap:.3e}, residual {st.residual:.2e}")
                if not ok:
                    fail("the pressure relaxation", st)
                if abs(np.log(st.overlap / overlap)) < np.log(1.25):
                    break
                P *= overlap / st.overlap  # overlap ~ pressure near jamming
            else:
                raise RuntimeError(f"{name}: the jamming search did not reach overlap {overlap}")
            L = L0 * float(np.exp(lam))
            x = xt * float(np.exp(lam))
            sys = Soft(radii, L, dim, kernel)
            x, st = finish(sys, x)
            if abs(np.log(st.overlap / overlap)) <= np.log(OVERLAP_WINDOW) or rounds == FINISH_ROUNDS - 1:
                break
            # the fixed-cell finish settled into a network of another overlap (contacts opened while it
            # searched without the pressure): back to the pressure stage from there, P rescaled
            log(f"finish drifted to overlap {st.overlap:.3e}: back to the pressure stage")
            xt = x / float(np.exp(lam))
            P *= overlap / st.overlap
    if phi_target is not None:
        x, st = finish(sys, x)
    if phi_target is None and abs(np.log(st.overlap / overlap)) > np.log(OVERLAP_WINDOW):
        raise RuntimeError(f"{name}: overlap {st.overlap:.3e} is not within {OVERLAP_WINDOW:g}x of {overlap} "
                           f"after {FINISH_ROUNDS} rounds of the pressure stage and the finish")
    centres = np.mod(x, L)
    centres[centres >= L] = 0.0
    if order is not None:  # back to the labels the grains were drawn with: grain order[k] was packed as k
        centres[order] = centres.copy()
        radii = drawn
    return Assembly(centres=centres, radii=radii, cell=np.diag([L] * dim), name=name)


def cell_order(x: np.ndarray, L: float, cut: float) -> np.ndarray:
    """[n] the grains of centres ``x`` [n, dim] in a square or cubic box of side ``L`` sorted by the cell of side
    at least ``cut`` they lie in, cells in row-major order (the first axis fastest), a stable sort within a cell.

    Neighbours then have nearby labels (within about one row of cells), so the compiled force pass reads and
    writes the positions and forces of a pair from nearby memory: 1.6x faster per pass at the jammed state of
    1e5 disks (docs/packing.md, "Kernels").  From the random centres to the jammed state a grain moves half a
    cell side (the median; 99 % of them within 1.5 sides, at 1 152 and 4 608 disks), so neighbours keep nearby
    labels and one ordering at the start serves the whole protocol."""
    n, dim = x.shape
    m = max(1, int(L / cut))
    c = np.clip(np.floor(np.mod(x, L) * (m / L)).astype(np.int64), 0, m - 1)
    key = np.zeros(n, np.int64)
    for k in range(dim - 1, -1, -1):
        key = key * m + c[:, k]
    return np.argsort(key, kind="stable")

