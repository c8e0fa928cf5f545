"""Minimisers of the soft-grain energy and enthalpy (disks or spheres, ``sys.dim``): L-BFGS, fixed-pressure relaxation, Newton finish."""

from __future__ import annotations

import numpy as np

from grainmech.runtime.packing import kernels
from grainmech.runtime.packing.precondition import REFRESH, box_preconditioner
from grainmech.runtime.packing.soft import dot_product, Soft

#: L-BFGS memory (pairs kept)
MEMORY = 10


class Pairs:
    """The L-BFGS memory of the numpy path: lists of the last ``memory`` pairs ``s, z`` and ``z.s``."""

    def __init__(self, n: int, memory: int):
        self.memory = memory
        self.S, self.Y, self.ZS = [], [], []

    dot = staticmethod(dot_product)

    @staticmethod
    def absmax(p: np.ndarray) -> float:
        return float(np.max(np.abs(p)))

    def reset(self) -> None:
        self.S, self.Y, self.ZS = [], [], []

    def direction(self, g: np.ndarray, H0):
        """``(p, g . p)`` with ``p = -H g`` by the two-loop recursion (initial inverse Hessian ``H0``,
        or the scalar ``s.z / z.z`` of the newest pair when None)."""
        S, Y, ZS = self.S, self.Y, self.ZS
        q = g.copy()
        alphas = []
        for s, z, zs in zip(reversed(S), reversed(Y), reversed(ZS)):
            a = dot_product(s, q) / zs
            alphas.append(a)
            q -= a * z
        if H0 is not None:
            q = H0(q)
        else:
            q *= ZS[-1] / dot_product(Y[-1], Y[-1]) if S else 0.25  # 1 / (z k) with k = 1
        for s, z, zs, a in zip(S, Y, ZS, reversed(alphas)):
            q += (a - dot_product(z, q) / zs) * s
        p = -q
        return p, dot_product(g, p)

    def push(self, t: float, p: np.ndarray, gn: np.ndarray, g: np.ndarray) -> None:
        s, z = t * p, gn - g
        zs = dot_product(s, z)
        if zs > 0:  # z.s is kept: each pair's curvature enters both loops (half the dot products)
            self.S.append(s)
            self.Y.append(z)
            self.ZS.append(zs)
            if len(self.S) > self.memory:
                self.S.pop(0)
                self.Y.pop(0)
                self.ZS.pop(0)


class Ring:
    """The L-BFGS memory of the numba path: the same recursion on a ring of [memory + 1, n] arrays, by
    the compiled loops of :mod:`.kernels` (one call per direction instead of ~60 numpy calls).

    A step's pair is written into the ring's free slot before its curvature ``s . z`` is known, and a
    pair with ``s . z <= 0`` is dropped by leaving that slot free.  (With ``memory`` slots it overwrote
    the oldest pair of a full ring, which the recursion then used with the old pair's ``s . z`` until
    the next pair was kept.)"""

    def __init__(self, n: int, memory: int):
        self.memory = memory
        self.S, self.Y = np.empty((memory + 1, n)), np.empty((memory + 1, n))
        self.ZS, self.alphas = np.empty(memory + 1), np.empty(memory + 1)
        self.head = self.count = 0

    # looked up at call time: the kernels are compiled on first use, not when this module is imported
    @staticmethod
    def dot(a, b):
        return kernels.dot(a, b)

    @staticmethod
    def absmax(p):
        return kernels.absmax(p)

    def reset(self) -> None:
        self.count = 0

    def direction(self, g: np.ndarray, H0):
        ring = (self.S, self.Y, self.ZS, self.head, self.count, self.alphas)
        if H0 is None:
            p = np.empty_like(g)
            return p, kernels.direction(g, *ring, p)
        q = g.copy()
        kernels.two_loop_first(q, *ring)
        q = np.ascontiguousarray(H0(q))
        kernels.two_loop_second(q, *ring)
        p = -q
        return p, kernels.dot(g, p)

    def push(self, t: float, p: np.ndarray, gn: np.ndarray, g: np.ndarray) -> None:
        k = self.head
        zs = kernels.store_pair(float(t), p, gn, g, self.S[k], self.Y[k])  # into the free slot
        if zs > 0:
            self.ZS[k] = zs
            self.head = (k + 1) % self.S.shape[0]
            self.count = min(self.count + 1, self.memory)


def lbfgs(fun, y: np.ndarray, done, cap: float, max_iter: int, memory: int | None = None, precondition=None,
           refresh: int = REFRESH, kernel: str = "numpy"):
    """L-BFGS (Nocedal & Wright 2006, Alg. 7.4) with a line search that trusts the gradient.

    ``precondition``: None (the initial inverse Hessian is the scalar ``s.z / z.z``) or
    ``make(y) -> apply`` (:mod:`grainmech.runtime.packing.precondition`): ``apply(q)`` is the initial
    inverse Hessian times ``q``, rebuilt at the current ``y`` every ``refresh`` iterations.

    ``fun(y) -> (energy, gradient)``; ``done()`` is asked after every accepted step.  Steps move
    no coordinate by more than ``cap``.  Near jamming the energy changes by less than its
    round-off, so a step is accepted on ``energy <= E + 1e-4 t g.p + 1e-10 |E|`` together with
    the curvature bound ``g(y + t p) . p <= 0.9 |g . p|``; otherwise ``t`` shrinks to the
    secant root of the directional derivative.  ``kernel``: the vector algebra by numpy
    (:class:`Pairs`) or by the compiled loops (:class:`Ring`).  Returns ``(y, iterations, done)``.
    """
    E, g = fun(y)
    mem = (Ring if kernel == "numba" else Pairs)(y.shape[0], MEMORY if memory is None else memory)
    dot = mem.dot
    H0 = None
    for it in range(max_iter):
        if done():
            return y, it, True
        if precondition is not None and it % refresh == 0:
            H0 = precondition(y)
        p, gp = mem.direction(g, H0)
        if not gp < 0:  # lost descent: restart from steepest descent
            mem.reset()
            p = -H0(g) if H0 is not None else -0.25 * g
            gp = dot(g, p)
        pm = mem.absmax(p)
        t = min(1.0, cap / pm) if pm > 0 else 1.0
        for _ in range(40):
            step = t                # the step of this trial: after 40 rejected trials the last one is taken,
            yn = y + step * p       # and its secant pair must be that of yn, not of the step cut once more
            En, gn = fun(yn)
            dn = dot(gn, p)
            if En <= E + 1e-4 * step * gp + 1e-10 * abs(E) and dn <= -0.9 * gp:
                break
            t *= min(0.9, max(0.1, -gp / (dn - gp))) if dn > 0 else 0.5
        mem.push(step, p, gn, g)
        y, g, E = yn, gn, En
    return y, max_iter, done()


def relax_box(sys: Soft, x: np.ndarray, tol: float, floor: float, max_iter: int, precondition: bool = False):
    """L-BFGS in the fixed box until ``residual < tol`` or the largest relative overlap is below
    ``floor`` (unjammed); ``precondition``: with the factorised contact stiffness
    (:func:`~grainmech.runtime.packing.precondition.box_preconditioner`).  Returns ``(x, state,
    iterations, done)``."""
    box = {}

    def fun(y):
        F, st, _ = sys.evaluate(y.reshape(-1, sys.dim))
        box["st"] = st
        return st.energy, -F.ravel()

    def done():
        st = box["st"]
        return st.overlap_max < floor or st.residual < tol

    pre = box_preconditioner(sys) if precondition else None
    y, it, ok = lbfgs(fun, x.ravel().copy(), done, 0.1 * float(sys.R.min()), max_iter, precondition=pre,
                       kernel=sys.kernel)
    return y.reshape(-1, sys.dim), box["st"], it, ok


def relax_pressure(sys: Soft, xt: np.ndarray, lam: float, P: float, tol: float, max_iter: int):
    """L-BFGS on the enthalpy ``U + P V`` over the positions and the box (``V = (L0 e^lam)^dim``, the
    area in 2-D): the box follows the packing down to the pressure ``P = sum f . l / (dim V)``
    (the virial pressure; ``dU/dlam = -sum f . l``, so ``dH/dlam = dim P V - sum f . l``) without
    stages of decompression.  Stops when the residual force and ``|1 - sum f . l / (dim P V)|`` are below
    ``tol``.  Returns ``(xt, lam, state, iterations, done)``."""
    n, dim = sys.n, sys.dim
    c = np.sqrt(n) * float(np.mean(2.0 * sys.R))  # lam in length units: its stiffness ~ k
    box = {}

    def fun(y):
        lam_ = y[-1] / c
        e = float(np.exp(lam_))
        F, st, virial = sys.evaluate(y[:-1].reshape(-1, sys.dim), lam_)
        box["st"] = st
        V = (sys.L0 * e) ** dim
        box["mismatch"] = abs(1.0 - virial / (dim * P * V))
        g = np.empty(dim * n + 1)
        g[:-1] = -e * F.ravel()
        g[-1] = (dim * P * V - virial) / c
        return st.energy + P * V, g

    def done():
        return box["st"].residual < tol and box["mismatch"] < tol

    y0 = np.concatenate([xt.ravel(), [c * lam]])
    y, it, ok = lbfgs(fun, y0, done, 0.1 * float(sys.R.min()), max_iter, kernel=sys.kernel)
    return y[:-1].reshape(-1, sys.dim), float(y[-1] / c), box["st"], it, ok


def newton_steps(sys: Soft, x: np.ndarray, tol: float, floor: float, max_iter: int = 12):
    """Newton's method in the fixed box with the sparse stiffness (``splu``, MMD on A^T + A, symmetric
    mode), an energy-decreasing line search on the gradient and a step cap.  It converges
    quadratically once the contact network is final and stable; it gives up (returns ``ok = False``
    and the best state reached, never a worse one) when a step is not a descent direction, when
    the line search has to cut the step below 1/4 without lowering the residual, or when four steps
    have not converged (the tenfold test below compares with the best residual, which from the
    fifth iteration on is the current one or lower, so it holds whenever the residual is positive:
    four Newton steps, then L-BFGS in :func:`finish_in_box`).  Returns ``(x, state, factorisations,
    ok)``."""
    from scipy.sparse.linalg import splu

    st = sys.evaluate(x)[1]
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
        p = lu.solve(st.F.ravel()).reshape(-1, sys.dim)
        gp = -dot_product(st.F.ravel(), p.ravel())
        if not gp < 0:
            return *best, it + 1, False
        pm = float(np.max(np.abs(p)))
        t = t0 = min(1.0, cap / pm)
        for _ in range(8):
            xn = x + t * p
            Fn, stn, _ = sys.evaluate(xn)
            dn = -dot_product(Fn.ravel(), p.ravel())
            if stn.energy <= st.energy + 1e-4 * t * gp + 1e-10 * st.energy and dn <= -0.9 * gp:
                break
            t *= min(0.9, max(0.1, -gp / (dn - gp))) if dn > 0 else 0.5
        else:
            return *best, it + 1, False
        x, st = xn, stn
        if t < 0.25 * t0 and st.residual > best[1].residual:
            return *best, it + 1, False
    return x, st, max_iter, st.residual < tol


def finish_in_box(sys: Soft, x: np.ndarray, tol: float, floor: float, max_iter: int, log, newton: bool = True):
    """Relax in the fixed box to ``residual < tol``: Newton when it converges, otherwise L-BFGS to
    a tenfold smaller residual and Newton again; without ``newton``, L-BFGS alone.  Returns
    ``(x, state, converged)``."""
    if not newton:
        x, st, it, ok = relax_box(sys, x, tol, floor, max_iter)
        log(f"  L-BFGS: {it} iterations, residual {st.residual:.2e}")
        return x, st, ok
    st = sys.evaluate(x)[1]
    for _ in range(40):
        x, st, nf, ok = newton_steps(sys, x, tol, floor)
        log(f"  newton: {nf} factorisations, residual {st.residual:.2e}, converged={ok}")
        if ok or st.overlap_max < floor:
            return x, st, ok
        x, st, it, ok = relax_box(sys, x, max(tol, 0.1 * st.residual), floor, max_iter)
        log(f"  L-BFGS: {it} iterations, residual {st.residual:.2e}")
        if not ok or st.overlap_max < floor:
            return x, st, False
    return x, st, st.residual < tol

