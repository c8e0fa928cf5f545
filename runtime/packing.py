"""Jammed periodic disk packings: the tridisperse random assemblies of Section 4.2.

"52% of grains have a radius of 19 um, 26% have a radius of 22 um, and 22% have
[28 um]" (Section 4.2), periodic unit cells, mechanically stable.  The paper
does not say how its packings were made; here (conventions, 'Assemblies of
Section 4'):

* Soft disks with a harmonic repulsion of uniform stiffness ``k``: a contact
  of overlap ``delta = R_a + R_b - |l| > 0`` pushes the two grains apart with
  ``f = k delta`` along ``n`` (the normal law of eq. (19) with a uniform
  ``K_n``), energy ``U = sum k delta^2 / 2``.
* Random centres in a square periodic cell at packing fraction 0.88 (above
  jamming), relaxed by FIRE energy minimisation (Bitzek et al. 2006, PRL 97
  170201), then decompressed affinely and relaxed again, step by step, until
  the mean overlap of the contacts ``<delta / (R_a + R_b)>`` is within a
  factor 1.5 of ``overlap`` (default 1e-4): "just above jamming" (O'Hern et
  al. 2003, PRE 68 011306 protocol, with a secant step on the overlap instead
  of a bisection on the packing fraction).  The last state is relaxed until
  the net force on every grain is below ``tol`` times the mean contact force.
* Vectorised: forces by ``np.bincount`` over a ``cKDTree`` (periodic box)
  neighbour list that is rebuilt when a grain has moved more than half the
  skin.  No Python loop over grains or contacts.

Reproducible: the same ``(n_grains, seed)`` gives bit-identical arrays
(``numpy.random.Generator(PCG64(seed))``, deterministic arithmetic).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from runtime.assembly import Assembly
from runtime.contacts import Contacts, find_contacts, rattlers

#: Section 4.2: radii (mm) and their number fractions
TRIDISPERSE_RADII = (0.019, 0.022, 0.028)
TRIDISPERSE_FRACTIONS = (0.52, 0.26, 0.22)

PHI_START = 0.88  # a random quench here is well above the jamming point (~0.84 in 2-D)
SKIN = 0.3  # neighbour-list skin, in units of the smallest radius


def tridisperse_counts(n_grains: int) -> np.ndarray:
    """Grains of each radius: ``n * (0.52, 0.26, 0.22)`` rounded by largest remainder (ties to
    the smaller radius), so the counts sum to ``n_grains``."""
    exact = np.array(TRIDISPERSE_FRACTIONS) * n_grains
    counts = np.floor(exact + 1e-9).astype(int)
    rem = exact - counts
    order = np.argsort(-np.round(rem, 9), kind="stable")
    counts[order[: n_grains - counts.sum()]] += 1
    return counts


# ---------------------------------------------------------------------------------------------
# soft-disk energy minimisation
# ---------------------------------------------------------------------------------------------


class _Soft:
    """Harmonic soft disks (k = 1) in a square periodic box of side ``L``; forces and neighbours."""

    def __init__(self, radii: np.ndarray, L: float):
        self.R = radii
        self.n = radii.shape[0]
        self.L = L
        self.skin = SKIN * float(radii.min())
        self.i = self.j = self.sig = None
        self.x_ref = None
        self.rebuilds = 0

    def _build(self, x: np.ndarray) -> None:
        from scipy.spatial import cKDTree

        L = self.L
        cut = 2.0 * float(self.R.max()) + self.skin
        if cut >= L / 2:
            raise ValueError(f"the cell (side {L:.4g} mm) is too small for disks of radius {self.R.max()} mm; "
                             "use more grains")
        xw = np.mod(x, L)
        xw[xw >= L] = 0.0  # np.mod can round up to L
        pairs = cKDTree(xw, boxsize=L).query_pairs(cut, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d = x[j] - x[i]
        shift = -L * np.rint(d / L)  # image of j nearest to i; fixed until the next rebuild
        d += shift
        sig = self.R[i] + self.R[j]
        keep = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) < sig + self.skin)
        keep = keep[np.lexsort((j[keep], i[keep]))]  # deterministic order of the list
        self.i, self.j, self.sig, self.shift = i[keep], j[keep], sig[keep], shift[keep]
        self.x_ref = x.copy()
        self.rebuilds += 1

    def pairs(self, x: np.ndarray):
        """Overlapping pairs: ``i, j`` [m], ``d = x_j - x_i`` (nearest image) [m, 2], ``r``, ``delta`` [m]."""
        if self.x_ref is None or np.max(np.abs(x - self.x_ref)) > 0.5 * self.skin / np.sqrt(2.0):
            self._build(x)
        d = x[self.j] - x[self.i]
        d += self.shift
        r = np.hypot(d[:, 0], d[:, 1])
        delta = self.sig - r
        m = np.flatnonzero(delta > 0)
        return self.i[m], self.j[m], d[m], r[m], delta[m], self.sig[m]

    def forces(self, x: np.ndarray):
        """Net forces ``[n, 2]``, overlaps ``delta`` of touching pairs, and ``delta / sigma``."""
        i, j, d, r, delta, sig = self.pairs(x)
        d *= (delta / np.maximum(r, 1e-300))[:, None]  # force on j, away from i
        n = self.n
        F = np.empty((n, 2))
        for c in (0, 1):
            F[:, c] = np.bincount(j, weights=d[:, c], minlength=n) - np.bincount(i, weights=d[:, c], minlength=n)
        return F, delta, delta / sig


@dataclass
class _FireResult:
    x: np.ndarray
    jammed: bool
    converged: bool
    steps: int
    residual: float  # max |F| / mean contact force
    overlap: float  # mean delta / sigma over touching pairs


def _fire(sys: _Soft, x: np.ndarray, tol: float, overlap_floor: float, max_steps: int) -> _FireResult:
    """FIRE minimisation (Bitzek et al. 2006; the parameters of their paper, unit masses).

    Stops when ``max |F_i| < tol * mean(k delta)`` (converged, jammed), when the
    largest relative overlap falls below ``overlap_floor`` (unjammed: the disks
    no longer touch), or after ``max_steps``.
    """
    dt0, dt_max, n_min, f_inc, f_dec, a0, f_a = 0.1, 0.5, 5, 1.1, 0.5, 0.1, 0.99
    x = x.copy()
    v = np.zeros_like(x)
    dt, alpha, n_pos = dt0, a0, 0
    for step in range(max_steps + 1):
        F, delta, rel = sys.forces(x)
        if step % 10 == 0 or step == max_steps:
            if rel.size == 0 or rel.max() < overlap_floor:
                return _FireResult(x, False, True, step, 0.0, float(rel.mean()) if rel.size else 0.0)
            fmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", F, F))))
            mean_f = float(delta.mean())
            if fmax < tol * mean_f:
                return _FireResult(x, True, True, step, fmax / mean_f, float(rel.mean()))
            if step == max_steps:
                return _FireResult(x, True, False, step, fmax / mean_f, float(rel.mean()))
        P = float(np.sum(F * v))  # not np.vdot: BLAS threads stall on a loaded machine
        if P > 0:
            n_pos += 1
            if n_pos > n_min:
                dt = min(dt * f_inc, dt_max)
                alpha *= f_a
        else:
            n_pos = 0
            dt *= f_dec
            alpha = a0
            x -= 0.5 * dt * v
            v[:] = 0.0
        v += dt * F
        vn = np.sqrt(np.sum(v * v))
        fn = np.sqrt(np.sum(F * F))
        if fn > 0:
            v = (1.0 - alpha) * v + (alpha * vn / fn) * F
        x += dt * v
    raise AssertionError("unreachable")


def _side(radii: np.ndarray, phi: float) -> float:
    return float(np.sqrt(np.pi * np.sum(radii**2) / phi))


def tridisperse(n_grains: int, seed: int, *, phi_target: float | None = None, overlap: float = 1e-4,
                tol: float = 1e-6, max_steps: int = 200_000, verbose: bool = False) -> Assembly:
    """A jammed tridisperse periodic packing of Section 4.2, reproducible from ``seed``.

    Parameters
    ----------
    n_grains : number of disks (>= 32); radii 0.019, 0.022, 0.028 mm in counts
        :func:`tridisperse_counts` (52/26/22 %), randomly assigned to grains.
    seed : seed of ``numpy.random.Generator(PCG64(seed))``.
    phi_target : None (default): decompress to just above jamming, where the mean
        relative overlap ``<delta/(R_a+R_b)>`` is within a factor 1.5 of ``overlap``.
        A number: relax at exactly this packing fraction (ValueError if it is below
        the jamming point of the quench, i.e. the disks stop touching).
    overlap : target mean relative overlap of the contacts (how far above jamming).
    tol : the final state has ``max_i |net force on i| < tol * mean contact force``
        (harmonic forces ``k delta``; :func:`packing_diagnostics` recomputes it).

    Returns an :class:`Assembly` named ``"tridisperse N={n} seed={seed}"`` in a
    square cell; ``find_contacts`` with its default tolerance finds every
    overlapping pair.  Rattlers (grains with too few contacts to be held) are kept:
    find them with :func:`runtime.contacts.rattlers`.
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
    n, seed = int(n_grains), int(seed)
    t0 = time.perf_counter()
    rng = np.random.Generator(np.random.PCG64(seed))
    radii = rng.permutation(np.repeat(np.array(TRIDISPERSE_RADII), tridisperse_counts(n)))
    phi = PHI_START if phi_target is None else max(PHI_START, phi_target)
    L = _side(radii, phi)
    x = rng.random((n, 2)) * L
    coarse = max(tol, 1e-3)  # intermediate states need not be relaxed tightly
    log = (lambda *a: print(f"[tridisperse {time.perf_counter() - t0:7.2f} s]", *a)) if verbose else (lambda *a: None)

    def relax(x, L, tol_, floor):
        sys = _Soft(radii, L)
        res = _fire(sys, x, max(tol_, coarse), floor, max_steps)
        if tol_ < coarse and res.jammed:
            res = _fire(sys, res.x, tol_, floor, max_steps)
        log(f"phi={np.pi * np.sum(radii**2) / L**2:.6f} steps={res.steps} jammed={res.jammed} "
            f"overlap={res.overlap:.3e} residual={res.residual:.2e} rebuilds={sys.rebuilds}")
        return res

    if phi_target is not None:
        res = relax(x, L, coarse, 1e-12)
        if phi_target < phi:
            Lt = _side(radii, phi_target)
            res = relax(res.x * (Lt / L), Lt, coarse, 1e-12)
            L = Lt
        if not res.jammed:
            raise ValueError(f"phi_target={phi_target} is below the jamming point of this packing (seed {seed}): "
                             "the relaxed disks do not touch")
        res = relax(res.x, L, tol, 1e-12)
    else:
        floor = 1e-3 * overlap
        res = relax(x, L, coarse, floor)
        slope = 0.5  # d<delta/sigma>/d phi, refined by secants
        for _ in range(60):
            if abs(np.log(res.overlap / overlap)) < np.log(1.5):
                break
            target = max(overlap, res.overlap / 30.0)
            phi_new = phi - (res.overlap - target) / slope
            L_new = _side(radii, phi_new)
            trial = relax(res.x * (L_new / L), L_new, coarse, floor)
            if not trial.jammed:  # stepped below jamming: back to the last jammed state, smaller step
                slope *= 2.0
                continue
            if trial.overlap < res.overlap and phi_new < phi:
                slope = float(np.clip((res.overlap - trial.overlap) / (phi - phi_new), 0.05, 5.0))
            res, phi, L = trial, phi_new, L_new
        else:
            raise RuntimeError(f"tridisperse N={n} seed={seed}: the jamming search did not reach overlap {overlap}")
        res = relax(res.x, L, tol, 1e-12)
    if not res.converged or not res.jammed:
        raise RuntimeError(f"tridisperse N={n} seed={seed}: relaxation did not converge "
                           f"(residual {res.residual:.2e} > tol {tol:.1e} after {res.steps} steps)")
    centres = np.mod(res.x, L)
    centres[centres >= L] = 0.0
    return Assembly(centres=centres, radii=radii, cell=np.diag([L, L]), name=f"tridisperse N={n} seed={seed}")


# ---------------------------------------------------------------------------------------------
# diagnostics
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class JamReport:
    """How jammed an assembly is (see :func:`packing_diagnostics`)."""

    n_grains: int
    phi: float  #: packing fraction sum pi R^2 / area
    n_contacts: int  #: all contacts (find_contacts, default tolerance)
    n_rattlers: int  #: grains with < 2 contacts, removed iteratively (conventions)
    n_rattlers_frictionless: int  #: grains with < 3 contacts, removed iteratively
    z: float  #: mean coordination of the load-bearing grains (2 N_c' / N')
    z_all: float  #: 2 N_c / N over all grains
    excess_contacts: int  #: N_c' - 2 (N' - 1) for the frictionless (< 3) load-bearing set
    mean_overlap: float  #: <delta / (R_a + R_b)> over contacts
    max_overlap: float
    max_residual: float  #: max |net harmonic force| on a load-bearing grain / mean contact force
    connected: bool  #: the load-bearing grains form one contact cluster

    def to_dict(self) -> dict:
        return asdict(self)

    def __str__(self) -> str:
        return (f"N={self.n_grains} phi={self.phi:.5f} contacts={self.n_contacts} z={self.z:.4f} "
                f"(all {self.z_all:.4f}) rattlers={self.n_rattlers} (frictionless {self.n_rattlers_frictionless}) "
                f"excess={self.excess_contacts} overlap mean={self.mean_overlap:.2e} max={self.max_overlap:.2e} "
                f"residual={self.max_residual:.2e} connected={self.connected}")


def packing_diagnostics(assembly: Assembly, contacts: Contacts | None = None) -> JamReport:
    """Jamming diagnostics of an assembly, recomputed from its geometry alone.

    Forces are harmonic with a uniform stiffness: ``f_c = k max(delta_c, 0) n_c``
    (the same law :func:`tridisperse` relaxes); the residual is
    ``max_i |sum_c f_c| / mean_c |f_c|`` over the load-bearing grains (those
    left after :func:`runtime.contacts.rattlers` with ``min_contacts=2``).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    c = find_contacts(assembly.centres, assembly.radii, assembly.cell) if contacts is None else contacts
    n = assembly.n_grains
    R = assembly.radii
    sig = R[c.a] + R[c.b]
    delta = sig - c.length
    rat = rattlers(c, n, min_contacts=2)
    rat3 = rattlers(c, n, min_contacts=3)
    live = ~rat[c.a] & ~rat[c.b]
    live3 = ~rat3[c.a] & ~rat3[c.b]
    n_live = int(np.sum(~rat))
    f = np.maximum(delta, 0.0)[:, None] * c.normal  # on b
    F = np.stack([np.bincount(c.b, weights=f[:, k], minlength=n) - np.bincount(c.a, weights=f[:, k], minlength=n)
                  for k in (0, 1)], axis=1)
    mean_f = float(np.maximum(delta[live], 0).mean()) if live.any() else 0.0
    resid = float(np.hypot(F[~rat, 0], F[~rat, 1]).max() / mean_f) if n_live and mean_f > 0 else float("inf")
    if n_live:
        g = coo_matrix((np.ones(int(live.sum())), (c.a[live], c.b[live])), shape=(n, n))
        n_comp, lab = connected_components(g, directed=False)
        connected = bool(np.unique(lab[~rat]).size == 1)
    else:
        connected = False
    rel = delta / sig
    return JamReport(
        n_grains=n, phi=assembly.packing_fraction, n_contacts=c.n_contacts,
        n_rattlers=int(rat.sum()), n_rattlers_frictionless=int(rat3.sum()),
        z=2.0 * int(live.sum()) / n_live if n_live else 0.0,
        z_all=2.0 * c.n_contacts / n,
        excess_contacts=int(live3.sum()) - 2 * (int(np.sum(~rat3)) - 1),
        mean_overlap=float(rel.mean()) if rel.size else 0.0,
        max_overlap=float(rel.max()) if rel.size else 0.0,
        max_residual=resid, connected=connected)
