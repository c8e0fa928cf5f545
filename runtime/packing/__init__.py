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
  jamming), quenched by L-BFGS energy minimisation (Nocedal & Wright 2006,
  Alg. 7.4; a line search that trusts the gradient where the energy is below
  its round-off).  Then, instead of stages of decompression and relaxation,
  one L-BFGS minimisation of the enthalpy ``U + P A`` over the positions and
  the cell size (the fixed-pressure protocol of jamming studies, e.g.
  Dagois-Bohy et al. 2012, PRL 109 095703): the cell grows to the pressure
  ``P`` that gives a mean overlap ``<delta / (R_a + R_b)>`` near ``overlap``
  (default 1e-4, "just above jamming"; ``P`` is rescaled and the minimisation
  repeated until the overlap is within a factor 1.25).  The last state is
  relaxed in the fixed cell until the net force on every grain is below
  ``tol`` times the mean contact force: Newton steps on the sparse stiffness
  (``splu``) once the contact network has settled, L-BFGS in between.
* With ``phi_target``: the quench at max(0.88, phi_target), an affine
  decompression to ``phi_target`` and the same fixed-cell relaxation.
* Vectorised: forces by ``np.bincount`` over a ``cKDTree`` (periodic box)
  neighbour list that is rebuilt only when a pair outside it could touch.
  No Python loop over grains or contacts; no BLAS calls on the hot path.

Reproducible: the same ``(n_grains, seed)`` gives bit-identical arrays
(``numpy.random.Generator(PCG64(seed))``, deterministic arithmetic).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.mechanics.contacts import Contacts, find_contacts, rattlers

#: Section 4.2: radii (mm) and their number fractions
TRIDISPERSE_RADII = (0.019, 0.022, 0.028)
TRIDISPERSE_FRACTIONS = (0.52, 0.26, 0.22)

PHI_START = 0.88  # a random quench here is well above the jamming point (~0.84 in 2-D)
SKIN = 0.3  # neighbour-list skin, in units of the smallest radius
PHI_JAM = 0.845  # about where these packings jam (O'Hern et al. 2003: ~0.84 in 2-D); sets the first pressure
NEWTON_SHIFT = 1e-8  # k: added to the stiffness diagonal in Newton steps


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


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """``a . b`` of two flat arrays without BLAS: np.dot / np.vdot start BLAS threads that stall
    for milliseconds on a loaded 2-core machine (measured: L-BFGS 4x slower); einsum is serial."""
    return float(np.einsum("i,i->", a, b))


class _Soft:
    """Harmonic soft disks (k = 1) in a square periodic box of side ``L0 e^lam``.

    Positions ``xt`` [n, 2] live in the reference box of side ``L0``; the centres are
    ``e^lam xt``.  With ``lam = 0`` this is the fixed box of side ``L0``; the enthalpy
    relaxation lets ``lam`` vary.  The neighbour list (``cKDTree``, periodic) holds the pairs
    closer than ``R_a + R_b + skin`` and is rebuilt only when a pair could have closed the skin.
    """

    def __init__(self, radii: np.ndarray, L0: float):
        self.R = radii
        self.n = radii.shape[0]
        self.L0 = L0
        self.skin = SKIN * float(radii.min())
        self.sig_max = 2.0 * float(radii.max())
        self.ref = None
        self.rebuilds = self.evals = 0

    def _build(self, xt: np.ndarray, lam: float) -> None:
        from scipy.spatial import cKDTree

        L0, e = self.L0, float(np.exp(lam))
        cut = (self.sig_max + self.skin) / e
        if cut >= L0 / 2:
            raise ValueError(f"the cell (side {L0 * e:.4g} mm) is too small for disks of radius "
                             f"{self.R.max()} mm; use more grains")
        xw = np.mod(xt, L0)
        xw[xw >= L0] = 0.0  # np.mod can round up to L0
        pairs = cKDTree(xw, boxsize=L0).query_pairs(cut, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d = xt[j] - xt[i]
        shift = -L0 * np.rint(d / L0)  # image of j nearest to i; fixed until the next rebuild
        d += shift
        sig = self.R[i] + self.R[j]
        keep = np.flatnonzero(e * np.hypot(d[:, 0], d[:, 1]) < sig + self.skin)
        keep = keep[np.lexsort((j[keep], i[keep]))]  # deterministic order of the list
        self.i, self.j, self.sig, self.shift = i[keep], j[keep], sig[keep], shift[keep]
        self._ij = np.concatenate([self.j, self.i])  # bincount targets: +f on j, -f on i
        self.ref = (xt.copy(), lam)
        self.rebuilds += 1

    def _check(self, xt: np.ndarray, lam: float) -> None:
        """Rebuild the list if a pair outside it may overlap now: it was >= sigma + skin apart at
        the build, so it can touch only if the box shrank by the skin or two grains approached
        each other by the rest of it."""
        if self.ref is None:
            self._build(xt, lam)
            return
        x0, lam0 = self.ref
        s = float(np.exp(lam - lam0))
        moved = 2.0 * np.sqrt(2.0) * float(np.max(np.abs(xt - x0))) * float(np.exp(lam))
        if min(s - 1.0, 0.0) * self.sig_max + s * self.skin - moved <= 0.0:
            self._build(xt, lam)

    def pairs(self, xt: np.ndarray, lam: float = 0.0):
        """Overlapping pairs: ``i, j`` [m], ``d = x_j - x_i`` (nearest image, real units) [m, 2],
        ``r``, ``delta = sigma - r > 0`` and ``sigma = R_i + R_j`` [m]."""
        self._check(xt, lam)
        d = xt[self.j] - xt[self.i]
        d += self.shift
        if lam != 0.0:
            d *= np.exp(lam)
        r = np.hypot(d[:, 0], d[:, 1])
        delta = self.sig - r
        m = np.flatnonzero(delta > 0)
        return self.i[m], self.j[m], d[m], r[m], delta[m], self.sig[m]

    def forces(self, xt: np.ndarray, lam: float = 0.0):
        """Net forces ``F`` [n, 2] (``F_j = sum k delta n``, ``n`` from i to j), overlaps ``delta``
        and ``sigma`` of the touching pairs, and the virial ``sum delta r`` (= ``sum f . l``).

        The hot path: over the whole neighbour list with ``max(delta, 0)`` as weights (about 1.25
        pairs per contact), per component on contiguous arrays, one ``bincount`` per component."""
        self.evals += 1
        self._check(xt, lam)
        e = float(np.exp(lam))
        i, j = self.i, self.j
        dx = xt[j, 0] - xt[i, 0]
        dx += self.shift[:, 0]
        dy = xt[j, 1] - xt[i, 1]
        dy += self.shift[:, 1]
        if lam != 0.0:
            dx *= e
            dy *= e
        r = np.hypot(dx, dy)
        delta = self.sig - r
        np.maximum(delta, 0.0, out=delta)
        w = delta / r
        ij = self._ij
        F = np.empty((self.n, 2))
        F[:, 0] = np.bincount(ij, weights=np.concatenate([dx * w, -dx * w]), minlength=self.n)
        F[:, 1] = np.bincount(ij, weights=np.concatenate([dy * w, -dy * w]), minlength=self.n)
        m = delta > 0
        return F, delta[m], self.sig[m], _dot(delta, r)

    def hessian(self, x: np.ndarray):
        """Stiffness matrix ``d^2 U / dx dx`` [2n, 2n] (csc) of the fixed box (``lam = 0``), contact
        block ``k (n n - (delta / r)(I - n n))``, rows ``2 a + c`` for grain a, component c."""
        import scipy.sparse as sp

        i, j, d, r, delta, _ = self.pairs(x)
        nx, ny = d[:, 0] / r, d[:, 1] / r
        t = delta / r
        K = (nx * nx - t * (1 - nx * nx), nx * ny * (1 + t), nx * ny * (1 + t), ny * ny - t * (1 - ny * ny))
        rows, cols, vals = [], [], []
        for p, q, sgn in ((2 * i, 2 * i, 1.0), (2 * j, 2 * j, 1.0), (2 * i, 2 * j, -1.0), (2 * j, 2 * i, -1.0)):
            for a in (0, 1):
                for b in (0, 1):
                    rows.append(p + a)
                    cols.append(q + b)
                    vals.append(sgn * K[2 * a + b])
        n2 = 2 * self.n
        rows.append(np.arange(n2))
        cols.append(np.arange(n2))
        vals.append(np.full(n2, NEWTON_SHIFT))  # lifts translations and rattlers' null modes
        return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n2, n2))


@dataclass
class _State:
    F: np.ndarray
    energy: float
    residual: float  # max |F_i| / mean contact force
    overlap: float  # mean delta / sigma over touching pairs
    overlap_max: float


def _state(F: np.ndarray, delta: np.ndarray, sig: np.ndarray) -> _State:
    if delta.size == 0:
        return _State(F, 0.0, 0.0, 0.0, 0.0)
    rel = delta / sig
    fmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", F, F))))
    return _State(F, 0.5 * _dot(delta, delta), fmax / float(delta.mean()), float(rel.mean()), float(rel.max()))


def _lbfgs(fun, y: np.ndarray, done, cap: float, max_iter: int, memory: int = 10):
    """L-BFGS (Nocedal & Wright 2006, Alg. 7.4) with a line search that trusts the gradient.

    ``fun(y) -> (energy, gradient)``; ``done()`` is asked after every accepted step.  Steps move
    no coordinate by more than ``cap``.  Near jamming the energy changes by less than its
    round-off, so a step is accepted on ``energy <= E + 1e-4 t g.p + 1e-10 |E|`` together with
    the curvature bound ``g(y + t p) . p <= 0.9 |g . p|``; otherwise ``t`` shrinks to the
    secant root of the directional derivative.  Returns ``(y, iterations, done)``.
    """
    E, g = fun(y)
    S, Y = [], []
    for it in range(max_iter):
        if done():
            return y, it, True
        q = g.copy()
        alphas = []
        for s, z in zip(reversed(S), reversed(Y)):
            a = _dot(s, q) / _dot(z, s)
            alphas.append(a)
            q -= a * z
        q *= _dot(S[-1], Y[-1]) / _dot(Y[-1], Y[-1]) if S else 0.25  # 1 / (z k) with k = 1
        for (s, z), a in zip(zip(S, Y), reversed(alphas)):
            q += (a - _dot(z, q) / _dot(z, s)) * s
        p = -q
        gp = _dot(g, p)
        if not gp < 0:  # lost descent: restart from steepest descent
            S, Y = [], []
            p = -0.25 * g
            gp = _dot(g, p)
        pm = float(np.max(np.abs(p)))
        t = min(1.0, cap / pm) if pm > 0 else 1.0
        for _ in range(40):
            yn = y + t * p
            En, gn = fun(yn)
            dn = _dot(gn, p)
            if En <= E + 1e-4 * t * gp + 1e-10 * abs(E) and dn <= -0.9 * gp:
                break
            t *= min(0.9, max(0.1, -gp / (dn - gp))) if dn > 0 else 0.5
        s, z = t * p, gn - g
        if _dot(s, z) > 0:
            S.append(s)
            Y.append(z)
            if len(S) > memory:
                S.pop(0)
                Y.pop(0)
        y, g, E = yn, gn, En
    return y, max_iter, done()


def _relax_box(sys: _Soft, x: np.ndarray, tol: float, floor: float, max_iter: int):
    """L-BFGS in the fixed box until ``residual < tol`` or the largest relative overlap is below
    ``floor`` (unjammed).  Returns ``(x, state, iterations, done)``."""
    box = {}

    def fun(y):
        F, delta, sig, _ = sys.forces(y.reshape(-1, 2))
        box["st"] = st = _state(F, delta, sig)
        return st.energy, -F.ravel()

    def done():
        st = box["st"]
        return st.overlap_max < floor or st.residual < tol

    y, it, ok = _lbfgs(fun, x.ravel().copy(), done, 0.1 * float(sys.R.min()), max_iter)
    return y.reshape(-1, 2), box["st"], it, ok


def _relax_pressure(sys: _Soft, xt: np.ndarray, lam: float, P: float, tol: float, max_iter: int):
    """L-BFGS on the enthalpy ``U + P A`` over the positions and the box (``A = (L0 e^lam)^2``):
    the box follows the packing down to the pressure ``P = sum f . l / (2 A)`` without stages of
    decompression.  Stops when the residual force and ``|1 - sum f . l / (2 P A)|`` are below
    ``tol``.  Returns ``(xt, lam, state, iterations, done)``."""
    n = sys.n
    c = np.sqrt(n) * float(np.mean(2.0 * sys.R))  # lam in length units: its stiffness ~ k
    box = {}

    def fun(y):
        lam_ = y[-1] / c
        e = float(np.exp(lam_))
        F, delta, sig, virial = sys.forces(y[:-1].reshape(-1, 2), lam_)
        box["st"] = st = _state(F, delta, sig)
        A = (sys.L0 * e) ** 2
        box["mismatch"] = abs(1.0 - virial / (2.0 * P * A))
        g = np.empty(2 * n + 1)
        g[:-1] = -e * F.ravel()
        g[-1] = (2.0 * P * A - virial) / c
        return st.energy + P * A, g

    def done():
        return box["st"].residual < tol and box["mismatch"] < tol

    y0 = np.concatenate([xt.ravel(), [c * lam]])
    y, it, ok = _lbfgs(fun, y0, done, 0.1 * float(sys.R.min()), max_iter)
    return y[:-1].reshape(-1, 2), float(y[-1] / c), box["st"], it, ok


def _newton(sys: _Soft, x: np.ndarray, tol: float, floor: float, max_iter: int = 12):
    """Newton's method in the fixed box with the sparse stiffness (``splu``, MMD on A^T + A, symmetric
    mode), an energy-decreasing line search on the gradient and a step cap.  It converges
    quadratically once the contact network is final and stable; it gives up (returns ``ok = False``
    and the best state reached, never a worse one) when a step is not a descent direction, when
    the line search has to cut the step below 1/4 without lowering the residual, or when the
    residual has not dropped tenfold in four steps.  Returns ``(x, state, factorisations, ok)``."""
    from scipy.sparse.linalg import splu

    F, delta, sig, _ = sys.forces(x)
    st = _state(F, delta, sig)
    best = (x, st)
    cap = 0.1 * float(sys.R.min())
    for it in range(max_iter):
        if st.residual < best[1].residual:
            best = (x, st)
        if st.residual < tol or st.overlap_max < floor:
            return x, st, it, True
        if it >= 4 and st.residual > 0.1 * best[1].residual:
            return *best, it, False
        lu = splu(sys.hessian(x), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
        p = lu.solve(st.F.ravel()).reshape(-1, 2)
        gp = -_dot(st.F.ravel(), p.ravel())
        if not gp < 0:
            return *best, it + 1, False
        pm = float(np.max(np.abs(p)))
        t = t0 = min(1.0, cap / pm)
        for _ in range(8):
            xn = x + t * p
            Fn, dn_, sn_, _ = sys.forces(xn)
            stn = _state(Fn, dn_, sn_)
            dn = -_dot(Fn.ravel(), p.ravel())
            if stn.energy <= st.energy + 1e-4 * t * gp + 1e-10 * st.energy and dn <= -0.9 * gp:
                break
            t *= min(0.9, max(0.1, -gp / (dn - gp))) if dn > 0 else 0.5
        else:
            return *best, it + 1, False
        x, st = xn, stn
        if t < 0.25 * t0 and st.residual > best[1].residual:
            return *best, it + 1, False
    return x, st, max_iter, st.residual < tol


def _finish(sys: _Soft, x: np.ndarray, tol: float, floor: float, max_iter: int, log):
    """Relax in the fixed box to ``residual < tol``: Newton when it converges, otherwise L-BFGS to
    a tenfold smaller residual and Newton again.  Returns ``(x, state, converged)``."""
    F, delta, sig, _ = sys.forces(x)
    st = _state(F, delta, sig)
    for _ in range(40):
        x, st, nf, ok = _newton(sys, x, tol, floor)
        log(f"  newton: {nf} factorisations, residual {st.residual:.2e}, converged={ok}")
        if ok or st.overlap_max < floor:
            return x, st, ok
        x, st, it, ok = _relax_box(sys, x, max(tol, 0.1 * st.residual), floor, max_iter)
        log(f"  L-BFGS: {it} iterations, residual {st.residual:.2e}")
        if not ok or st.overlap_max < floor:
            return x, st, False
    return x, st, st.residual < tol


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
    phi_target : None (default): just above jamming, where the mean relative overlap
        ``<delta/(R_a+R_b)>`` is within a factor 1.5 of ``overlap``.
        A number: relax at exactly this packing fraction (ValueError if it is below
        the jamming point of the quench, i.e. the disks stop touching).
    overlap : target mean relative overlap of the contacts (how far above jamming).
    tol : the final state has ``max_i |net force on i| < tol * mean contact force``
        (harmonic forces ``k delta``; :func:`packing_diagnostics` recomputes it).
    max_steps : iteration limit of each minimisation (RuntimeError beyond it).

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
    left after :func:`grainmech.runtime.mechanics.contacts.rattlers` with ``min_contacts=2``).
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
