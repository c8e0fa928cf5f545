"""``runtime/packing/relax.py`` by hand: the minimisers' rules on energies small enough to follow step by step.

test_packing_by_hand.py checks the minimisers on chains of disks that converge in one or two steps.  The rules
here are the ones such chains never reach: Newton's give-up decisions and its line search (a direction that is not a
descent, eight rejected trials, a step cut below a quarter without a lower residual, the best state returned),
``finish_in_box``'s L-BFGS rounds between Newton attempts, L-BFGS's restart when its direction is no longer a
descent (an indefinite initial inverse Hessian), the compiled memory (:class:`Ring`), the preconditioned finish and
the enthalpy's scale ``c`` of ``lam``.

The energies are of one coordinate, given by formula or at a few points (a stand-in system with the methods the
minimisers call: ``evaluate``, ``hessian``, ``R``, ``dim``, ``kernel``), so each trial point, acceptance and
decision follows by hand from the rules in the docstrings.  Tolerances: the iterates are sums and products of a few
short decimals (or dyadic fractions, exact in doubles), so 1e-14 on values of order 1 is two orders above their
round-off; where a value is exact in doubles it is compared exactly.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import pytest
import scipy.sparse as sp

from grainmech.runtime.packing import Soft, kernels
from grainmech.runtime.packing.relax import MEMORY, Pairs, Ring, finish_in_box, lbfgs, newton_steps, relax_box, \
    relax_pressure

#: round-off bound of a few operations on numbers of order 1 (module docstring)
TOL = 1e-14

needs_numba = pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="kernel='numba' needs the optional numba")
KERNELS = ["numpy", pytest.param("numba", marks=needs_numba)]


@dataclass
class State:
    """The fields of a packing state the minimisers read."""
    F: np.ndarray
    energy: float
    residual: float
    overlap: float
    overlap_max: float


class Line:
    """A stand-in system of one coordinate: ``points`` maps ``y`` (to 12 digits) to ``(E, dE/dy, d2E/dy2)``,
    ``default`` is returned elsewhere; or ``fun(y) -> (E, dE/dy, d2E/dy2)``.  The force is ``-dE/dy``, the residual
    ``|dE/dy|``, the overlap ``overlap(y)`` (1 unless given).  ``R`` sets the step cap ``0.1 R``.  Every point
    evaluated is kept in ``seen``, every stiffness asked for in ``factorised``.  (``fun`` may also return a gradient
    and a stiffness of several coordinates, positions [n, 1]: the residual is then ``max |dE/dy_i|``.)"""

    dim = 1
    kernel = "numpy"

    def __init__(self, points=None, default=None, fun=None, R=100.0, overlap=None):
        self.points, self.default, self.fun = points or {}, default, fun
        self.R = np.array([R])
        self.overlap = overlap or (lambda y: 1.0)
        self.seen, self.factorised = [], []

    def at(self, x):
        y = float(np.ravel(x)[0])
        if self.fun is not None:
            return self.fun(y)
        return self.points.get(round(y, 12), self.default)

    def evaluate(self, x, lam=0.0):
        y = float(np.ravel(x)[0])
        self.seen.append(y)
        E, g, _ = self.at(x)
        g = np.atleast_1d(np.asarray(g, dtype=float))
        F = -g.reshape(-1, 1)
        return F, State(F, E, float(np.max(np.abs(g))), 1.0, self.overlap(y)), 0.0

    def hessian(self, x, lam=0.0, **kw):
        self.factorised.append(float(np.ravel(x)[0]))
        return sp.csc_matrix(np.atleast_2d(np.asarray(self.at(x)[2], dtype=float)))


def start(y):
    return np.array([[y]])


# ---------------------------------------------------------------------------------------------------- Newton
def test_newton_gives_up_on_a_direction_that_is_not_a_descent():
    # E = -y^2 / 2 (a concave energy): F = y, stiffness -1, so the Newton step K^-1 F = -y points uphill,
    # g.p = -F.p = y^2 > 0: no step, one factorisation, the state it started from
    sys = Line(fun=lambda y: (-0.5 * y * y, -y, -1.0))
    x0 = start(0.5)
    x, st, nf, ok = newton_steps(sys, x0, 1e-9, 1e-12)
    assert x is x0 and (nf, ok) == (1, False) and st.residual == 0.5 and st.energy == -0.125
    assert sys.seen == [0.5] and sys.factorised == [0.5]
    # the same decision where a step along that direction would be accepted: F = 0.5, stiffness -1, p = -0.5,
    # g.p = 0.25; the trial y = -0.5 is never evaluated
    sys = Line({0.0: (0.0, -0.5, -1.0), -0.5: (-1.0, 0.0, 1.0)})
    x, st, nf, ok = newton_steps(sys, start(0.0), 1e-9, 1e-12)
    assert (float(x[0, 0]), nf, ok) == (0.0, 1, False) and sys.seen == [0.0]
    # g.p = 0 exactly, not a descent either: two coordinates, F = (1, 1), stiffness diag(1, -1): p = (1, -1)
    sys = Line(fun=lambda y: (0.0, [-1.0, -1.0], [[1.0, 0.0], [0.0, -1.0]]))
    x, st, nf, ok = newton_steps(sys, np.zeros((2, 1)), 1e-9, 1e-12)
    assert (nf, ok) == (1, False) and not x.any() and sys.seen == [0.0]


def test_newton_returns_the_best_state_and_keeps_the_older_of_two_equal_residuals():
    # from y = 0 (E = 0, dE = -1, K = 1) the step p = 1, t = 1 (cap 0.1 R = 10) is accepted at y = 1
    # (E = -0.5 <= 0 - 1e-4, slope dn = dE(1) p <= 0.9); there the stiffness is -1 and the next direction
    # uphill: Newton gives up after two factorisations with the best state reached
    for g1, best in ((0.5, 1.0), (-1.0, 0.0), (-1.0 + 1e-12, 1.0)):
        # |dE(1)| = 0.5 < 1: y = 1 is better; |dE(1)| = 1: a tie, the older state is kept; just below 1: y = 1
        sys = Line({0.0: (0.0, -1.0, 1.0), 1.0: (-0.5, g1, -1.0)})
        x, st, nf, ok = newton_steps(sys, start(0.0), 1e-9, 1e-12)
        assert (float(x[0, 0]), nf, ok) == (best, 2, False) and st.energy == (-0.5 if best else 0.0)
        assert sys.factorised == [0.0, 1.0]


def test_newton_line_search_halves_or_takes_the_clamped_secant_root():
    # from y = 0 with dE = -1, K = 1: p = 1, g.p = -1, first trial t = 1 (cap 10).  A trial is accepted on
    # E <= E0 + 1e-4 t g.p + 1e-10 E0 and dn = dE(t) p <= 0.9; otherwise t is multiplied by
    # min(0.9, max(0.1, -g.p / (dn - g.p))) if dn > 0, else by 0.5.  Each accepted point here is balanced
    # (dE = 0): converged there, one factorisation
    done = (-1.0, 0.0, 1.0)
    cases = [
        ({1.0: (1.0, -1.0, 1.0), 0.5: done}, [0.0, 1.0, 0.5]),       # energy up, slope falling: halved
        ({1.0: (1.0, 0.0, 1.0), 0.5: done}, [0.0, 1.0, 0.5]),        # dn = 0 is not > 0: halved
        ({1.0: (-1.0, 3.0, 1.0), 0.25: done}, [0.0, 1.0, 0.25]),     # dn = 3 > 0.9: secant 1 / (3 + 1) = 0.25
        ({1.0: (-1.0, 99.0, 1.0), 0.1: done}, [0.0, 1.0, 0.1]),      # secant 0.01 raised to 0.1
        ({1.0: (1.0, 0.05, 1.0), 0.9: done}, [0.0, 1.0, 0.9]),       # secant 1 / 1.05 lowered to 0.9
        ({1.0: (-1e-4 + 1e-12, 0.0, 1.0), 0.5: done}, [0.0, 1.0, 0.5]),  # Armijo: a fall of 1e-4 t |g.p| needed
        ({1.0: (-1.0, 0.9 + 1e-12, 1.0)}, [0.0, 1.0, 1.0 / 1.9]),  # dn just above 0.9 |g.p|: secant 1 / 1.9
        ({1.0: (1.0, -1.0, 1.0), 0.5: (-1e-4, 0.0, 1.0)}, [0.0, 1.0, 0.5]),  # at t = 1/2 a fall of 0.5e-4 suffices
        ({1.0: (1.0, -1.0, 1.0), 0.5: (-1.0, 3.0, 1.0)}, [0.0, 1.0, 0.5, 0.125]),  # halved, then secant 1/4 of 1/2
    ]
    for points, seen in cases:
        points = dict(points)
        points[0.0] = (0.0, -1.0, 1.0)
        sys = Line(points, default=(-1.0, 0.0, 1.0))
        x, st, nf, ok = newton_steps(sys, start(0.0), 1e-9, 1e-12)
        assert sys.seen == pytest.approx(seen, abs=1e-12) and float(x[0, 0]) == pytest.approx(seen[-1], abs=1e-12), (
            points, sys.seen)
        assert ok and nf == 1
    # the curvature bound scales with |g.p|: F = 2, p = 2, g.p = -4, slope 2 at the trial (dE = 1) within 3.6
    sys = Line({0.0: (0.0, -2.0, 1.0), 2.0: (-1.0, 1.0, -1.0)})
    newton_steps(sys, start(0.0), 1e-9, 1e-12)
    assert sys.seen == [0.0, 2.0]
    # both bounds met with equality at t = 1 (E = -1e-4, dn = 0.9): accepted; uphill from there (stiffness -1), so
    # Newton gives up with the better state y = 1 (residual 0.9) after two factorisations
    sys = Line({0.0: (0.0, -1.0, 1.0), 1.0: (-1e-4, 0.9, -1.0)})
    x, st, nf, ok = newton_steps(sys, start(0.0), 1e-9, 1e-12)
    assert sys.seen == [0.0, 1.0] and float(x[0, 0]) == 1.0 and (nf, ok) == (2, False)


def test_newton_energy_allowance_is_relative_to_the_energy():
    # at E0 = 1e6 the allowance 1e-10 E0 = 1e-4 on top of 1e-4 t g.p = -1e-4: a rise of 0 is accepted,
    # a rise of 1e-6 is not (halved); at E0 = 0 no allowance
    for E0, E1, seen in ((1e6, 1e6, [0.0, 1.0]), (1e6, 1e6 + 1e-6, [0.0, 1.0, 0.5]), (0.0, 0.0, [0.0, 1.0, 0.5])):
        sys = Line({0.0: (E0, -1.0, 1.0), 1.0: (E1, 0.0, 1.0), 0.5: (E0 - 1.0, 0.0, 1.0)})
        newton_steps(sys, start(0.0), 1e-9, 1e-12)
        assert sys.seen == seen, (E0, E1, sys.seen)


def test_newton_gives_up_after_eight_rejected_trials_and_the_eighth_is_the_last():
    # every trial up in energy with a falling slope: halved eight times (1, 1/2, ..., 1/128), then no step
    up = (1.0, -1.0, 1.0)
    sys = Line({0.0: (0.0, -1.0, 1.0)}, default=up)
    x0 = start(0.0)
    x, st, nf, ok = newton_steps(sys, x0, 1e-9, 1e-12)
    assert x is x0 and (nf, ok) == (1, False)
    assert sys.seen == [0.0] + [0.5**k for k in range(8)]
    # balanced at the eighth trial, t = 1/128: taken (and converged there)
    sys = Line({0.0: (0.0, -1.0, 1.0), 0.5**7: (-1.0, 0.0, 1.0)}, default=up)
    x, st, nf, ok = newton_steps(sys, x0, 1e-9, 1e-12)
    assert float(x[0, 0]) == 0.5**7 and (nf, ok) == (1, True)
    # balanced only at a ninth, t = 1/256: never tried
    sys = Line({0.0: (0.0, -1.0, 1.0), 0.5**8: (-1.0, 0.0, 1.0)}, default=up)
    x, st, nf, ok = newton_steps(sys, x0, 1e-9, 1e-12)
    assert x is x0 and (nf, ok) == (1, False) and len(sys.seen) == 9


def test_newton_gives_up_on_a_step_cut_below_a_quarter_without_a_lower_residual():
    # the first trial's slope dn = 99: t = 0.1 (the clamp), below 0.25 t0, accepted with |dE| = 2 > 1: the step
    # is taken, then Newton gives up with the state before it (one factorisation)
    base = {0.0: (0.0, -1.0, 1.0), 1.0: (-1.0, 99.0, 1.0)}
    x0 = start(0.0)
    x, st, nf, ok = newton_steps(Line({**base, 0.1: (-1.0, -2.0, 1.0)}), x0, 1e-9, 1e-12)
    assert x is x0 and (nf, ok) == (1, False) and st.residual == 1.0
    # the same cut with |dE| = 0.5 < 1: kept; Newton goes on from y = 0.1 (stiffness -1 there: it gives up with
    # two factorisations and the better state y = 0.1)
    sys = Line({**base, 0.1: (-1.0, -0.5, -1.0)})
    x, st, nf, ok = newton_steps(sys, x0, 1e-9, 1e-12)
    assert float(x[0, 0]) == 0.1 and (nf, ok) == (2, False) and sys.factorised == [0.0, 0.1]
    # |dE| = 1, equal to the best: not above it, so Newton goes on from y = 0.1 (uphill there) and gives up with
    # two factorisations and the older of the two equal states, y = 0
    x, st, nf, ok = newton_steps(Line({**base, 0.1: (-1.0, -1.0, -1.0)}), x0, 1e-9, 1e-12)
    assert x is x0 and (nf, ok) == (2, False)
    # a cut to exactly a quarter (dn = 3: secant 0.25) is not below it: the step stands although |dE| = 2, and
    # Newton goes on from y = 0.25 (uphill there: gives up with two factorisations and the state y = 0)
    sys = Line({0.0: (0.0, -1.0, 1.0), 1.0: (-1.0, 3.0, 1.0), 0.25: (-1.0, -2.0, -1.0)})
    x, st, nf, ok = newton_steps(sys, x0, 1e-9, 1e-12)
    assert x is x0 and (nf, ok) == (2, False) and sys.factorised == [0.0, 0.25]
    # a quarter of a capped first step: t0 = cap / |p| = 0.2 / 1 (R = 2), the secant cut of dn = 3 to 0.05 =
    # t0 / 4 is not below it either
    sys = Line({0.0: (0.0, -1.0, 1.0), 0.2: (-1.0, 3.0, 1.0), 0.05: (-1.0, -2.0, -1.0)}, R=2.0)
    x, st, nf, ok = newton_steps(sys, x0, 1e-9, 1e-12)
    assert sys.seen == [0.0, 0.2, 0.05] and (nf, ok) == (2, False) and sys.factorised == [0.0, 0.05]


def test_newton_keeps_a_full_step_with_a_higher_residual():
    # t = t0 = 1 accepted at y = 1 with |dE| = 2 > 1: not cut, so kept; uphill from there (stiffness -1): Newton
    # gives up with two factorisations and the better state y = 0
    sys = Line({0.0: (0.0, -1.0, 1.0), 1.0: (-1.0, -2.0, -1.0)})
    x, st, nf, ok = newton_steps(sys, start(0.0), 1e-9, 1e-12)
    assert float(x[0, 0]) == 0.0 and (nf, ok) == (2, False) and sys.factorised == [0.0, 1.0]


def test_newton_gives_up_when_four_steps_do_not_lower_the_residual_tenfold():
    # E = y^2 / 2 with a stiffness reported ten times too large: each step goes a tenth of the way, y_k = 0.9^k y0
    # (accepted: E falls by 0.19 of itself, the slope -0.09 y^2 is negative); after four steps the residual is
    # 0.9^4 = 0.66 of the start, not a tenth: Newton gives up there with four factorisations and that best state
    sys = Line(fun=lambda y: (0.5 * y * y, y, 10.0))
    x, st, nf, ok = newton_steps(sys, start(0.01), 1e-12, 1e-15)
    assert (nf, ok) == (4, False) and float(x[0, 0]) == pytest.approx(0.01 * 0.9**4, rel=1e-14)
    assert sys.factorised == pytest.approx([0.01 * 0.9**k for k in range(4)], rel=1e-14)


def test_newton_step_is_capped_at_a_tenth_of_the_smallest_radius():
    # E = (y - 3)^2 / 2 from 0: the Newton step is 3; with R = 2 the cap 0.2 gives t0 = 0.2 / 3, y = 0.2
    sys = Line(fun=lambda y: (0.5 * (y - 3.0) ** 2, y - 3.0, 1.0), R=2.0)
    sys.R = np.array([5.0, 2.0, 7.0])  # the smallest radius
    x, st, nf, ok = newton_steps(sys, start(0.0), 1e-9, 1e-12, max_iter=1)
    assert float(x[0, 0]) == pytest.approx(0.2, abs=TOL) and (nf, ok) == (1, False)
    assert st.residual == pytest.approx(2.8, abs=TOL)


def test_newton_iteration_bound_and_its_last_state():
    # E = y^4 / 4: F = -y^3, K = 3 y^2, Newton step -y / 3: y_k = (2/3)^k (each full step accepted:
    # E falls by the factor 16/81, the slope dn = -(8/27) y^3 y / 3 is negative); residual |y|^3
    sys = Line(fun=lambda y: (0.25 * y**4, y**3, 3.0 * y * y))
    for m in (1, 2, 3):
        x, st, nf, ok = newton_steps(sys, start(1.0), 1e-9, 1e-12, max_iter=m)
        assert float(x[0, 0]) == pytest.approx((2.0 / 3.0) ** m, rel=1e-13) and (nf, ok) == (m, False)
        assert st.residual == pytest.approx((2.0 / 3.0) ** (3 * m), rel=1e-12)
    # converged within the bound: tol 0.09 lies between the residuals of the first and second iterates (0.296, 0.088)
    x, st, nf, ok = newton_steps(sys, start(1.0), 0.09, 1e-12, max_iter=3)
    assert (nf, ok) == (2, True) and float(x[0, 0]) == pytest.approx(4.0 / 9.0, rel=1e-13)
    # max_iter = 0: nothing done, the start's own verdict
    x, st, nf, ok = newton_steps(sys, start(1.0), 1e-9, 1e-12, max_iter=0)
    assert float(x[0, 0]) == 1.0 and (nf, ok) == (0, False)
    x, st, nf, ok = newton_steps(sys, start(1e-4), 1e-9, 1e-12, max_iter=0)
    assert (nf, ok) == (0, True)
    # converged means below tol: a last state at exactly tol is not (the step from 0 to 1, |dE| = 0.5 there)
    sys = Line({0.0: (0.0, -1.0, 1.0), 1.0: (-1.0, -0.5, 1.0)})
    x, st, nf, ok = newton_steps(sys, start(0.0), 0.5, 1e-12, max_iter=1)
    assert float(x[0, 0]) == 1.0 and (nf, ok) == (1, False)
    # a start at exactly tol, or with its overlap exactly at the floor, is factorised
    for tol, overlap in ((1.0, 1.0), (1e-9, 0.5)):
        sys = Line({0.0: (0.0, -1.0, 1.0), 1.0: (-1.0, 0.0, 1.0)}, overlap=lambda y, o=overlap: o)
        x, st, nf, ok = newton_steps(sys, start(0.0), tol, 0.5)
        assert (float(x[0, 0]), nf, ok) == (1.0, 1, True)


def test_newton_stops_below_the_overlap_floor():
    # the overlap is |y| here: y = 1, 2/3, 4/9 is below the floor 0.5 at the second iterate
    sys = Line(fun=lambda y: (0.25 * y**4, y**3, 3.0 * y * y), overlap=abs)
    x, st, nf, ok = newton_steps(sys, start(1.0), 1e-9, 0.5)
    assert (nf, ok) == (2, True) and float(x[0, 0]) == pytest.approx(4.0 / 9.0, rel=1e-13)
    x, st, nf, ok = newton_steps(sys, start(1.0), 1e-9, 4.0 / 9.0)  # not strictly below: one more
    assert (nf, ok) == (3, True)


# -------------------------------------------------------------------------------------------- finish_in_box
def concave_then_convex(y):
    """``E = (y^2 - 1)^2 / 4``: concave for ``|y| < 1/sqrt 3``, minimum 0 at ``y = 1`` (non-negative, as a
    packing's energy: the allowance ``1e-10 E`` of Newton's line search is then a tolerance)."""
    return 0.25 * (y * y - 1.0) ** 2, y**3 - y, 3.0 * y * y - 1.0


def test_finish_in_box_alternates_lbfgs_and_newton():
    # from y = 0.5 (concave: Newton gives up at once, one factorisation, residual |0.125 - 0.5| = 0.375) L-BFGS
    # runs until the residual is below 0.1 * 0.375, then Newton converges from there
    sys = Line(fun=concave_then_convex, R=1.0)
    lines = []
    x, st, ok = finish_in_box(sys, start(0.5), 1e-10, 1e-12, 200, lines.append)
    assert ok and st.residual < 1e-10 and abs(float(x[0, 0]) - 1.0) < 1e-10  # |dE| = 2 |y - 1| near 1
    assert len(lines) == 3, lines
    assert lines[0] == "  newton: 1 factorisations, residual 3.75e-01, converged=False"
    m = re.fullmatch(r"  L-BFGS: (\d+) iterations, residual (\S+)", lines[1])
    assert m and int(m.group(1)) > 0 and 1e-10 <= float(m.group(2)) < 0.0375, lines
    m = re.fullmatch(r"  newton: (\d+) factorisations, residual (\S+), converged=True", lines[2])
    assert m and int(m.group(1)) > 0 and float(m.group(2)) < 1e-10, lines
    # the stiffness is factorised once at the start and then at each step of the second attempt, as logged
    assert sys.factorised[0] == 0.5 and len(sys.factorised) == 1 + int(m.group(1))


def test_finish_in_box_overlap_exactly_at_the_floor_is_not_below_it():
    # the alternation of the test above with the overlap 0.5 everywhere and the floor 0.5: the same three rounds
    sys = Line(fun=concave_then_convex, R=1.0, overlap=lambda y: 0.5)
    lines = []
    x, st, ok = finish_in_box(sys, start(0.5), 1e-10, 0.5, 200, lines.append)
    assert ok and len(lines) == 3 and abs(float(x[0, 0]) - 1.0) < 1e-10


def test_finish_in_box_returns_when_lbfgs_fails_or_reaches_the_floor():
    # L-BFGS allowed one iteration from y = 0.5: not at a tenth of the residual, so no second Newton attempt
    sys = Line(fun=concave_then_convex, R=1.0)
    lines = []
    x, st, ok = finish_in_box(sys, start(0.5), 1e-10, 1e-12, 1, lines.append)
    assert not ok and len(lines) == 2 and lines[1].startswith("  L-BFGS: 1 iterations, residual ")
    # the first L-BFGS step from 0.5 is -dE / 4 = 0.09375 (below the cap 0.1): there
    assert float(x[0, 0]) == pytest.approx(0.59375, abs=TOL)
    # L-BFGS stops on the overlap floor (the overlap |1 - y| below 0.45 from y = 0.55 on): unjammed, not converged
    sys = Line(fun=concave_then_convex, R=1.0, overlap=lambda y: abs(1.0 - y))
    lines = []
    x, st, ok = finish_in_box(sys, start(0.5), 1e-10, 0.45, 200, lines.append)
    assert not ok and len(lines) == 2 and st.overlap_max < 0.45 and float(x[0, 0]) == pytest.approx(0.59375, abs=TOL)
    # Newton's own start below the floor: converged at once (no factorisation, no L-BFGS)
    lines = []
    x, st, ok = finish_in_box(sys, start(0.5), 1e-10, 0.6, 200, lines.append)
    assert ok and lines == ["  newton: 0 factorisations, residual 3.75e-01, converged=True"]


def test_finish_in_box_gives_up_after_forty_rounds():
    # E = |y|^(3/2) (residual 1.5 |y|^(1/2), minimum at 0, where the stiffness grows without bound: L-BFGS
    # approaches it without reaching it) with a stiffness of the wrong sign: Newton gives up on every attempt (its
    # direction is uphill), while each L-BFGS round ends below a tenth of the residual it started from; tol 1e-300
    # is not reached in 40 rounds
    sys = Line(fun=lambda y: (abs(y) ** 1.5, 1.5 * math.copysign(abs(y) ** 0.5, y), -1.0), R=100.0)
    lines = []
    x, st, ok = finish_in_box(sys, start(0.3), 1e-300, 1e-320, 10000, lines.append)
    assert not ok and len(lines) == 80
    assert all(ln.startswith("  newton: 1 factorisations, ") for ln in lines[0::2])
    assert all(ln.startswith("  L-BFGS: ") for ln in lines[1::2])
    # each round ends below a tenth of the residual it started from (1.5 sqrt 0.3 = 0.82): below 1e-40 after 40
    assert 0.0 < st.residual < 1e-40
    # with tol set to that last residual the rounds are the same (every earlier residual is above it, and each
    # L-BFGS round's own tolerance is a tenth of Newton's residual): it ends exactly at tol, which is not converged
    r = st.residual
    sys = Line(fun=lambda y: (abs(y) ** 1.5, 1.5 * math.copysign(abs(y) ** 0.5, y), -1.0), R=100.0)
    lines2 = []
    x, st, ok = finish_in_box(sys, start(0.3), r, 1e-320, 10000, lines2.append)
    assert lines2 == lines and st.residual == r and not ok


def test_finish_in_box_without_newton_is_relax_box():
    sys = Line(fun=concave_then_convex, R=1.0)
    lines = []
    x, st, ok = finish_in_box(sys, start(0.5), 1e-10, 1e-12, 200, lines.append, newton=False)
    assert ok and st.residual < 1e-10 and sys.factorised == [] and len(lines) == 1
    assert re.fullmatch(r"  L-BFGS: \d+ iterations, residual \d\.\d\de-\d\d", lines[0]), lines


# --------------------------------------------------------------------------------------------------- L-BFGS
def bfgs_inverse(H0, pairs):
    """The BFGS inverse Hessian (Nocedal & Wright 2006, eq. 6.17) from ``H0`` over ``pairs`` of (s, z), oldest
    first, in exact fractions: ``H+ = (I - rho s z^T) H (I - rho z s^T) + rho s s^T``."""
    n = len(H0)
    H = [row[:] for row in H0]
    for s, z in pairs:
        rho = 1 / sum(a * b for a, b in zip(s, z))
        V = [[(1 if i == j else 0) - rho * z[i] * s[j] for j in range(n)] for i in range(n)]
        VH = [[sum(V[k][i] * H[k][j] for k in range(n)) for j in range(n)] for i in range(n)]  # V^T H
        H = [[sum(VH[i][k] * V[k][j] for k in range(n)) + rho * s[i] * s[j] for j in range(n)] for i in range(n)]
    return H


@pytest.mark.parametrize("kernel", KERNELS)
def test_lbfgs_restarts_when_an_indefinite_initial_inverse_hessian_loses_the_descent(kernel):
    # E = (y1^2 + 2 y2^2) / 2, H0 = diag(1/4, -1/2) (indefinite), from y = (1, 1/10):
    # step 0: g = (1, 1/5), p = -H0 g = (-1/4, 1/10), g.p = -23/100 < 0; accepted at t = 1: y = (3/4, 1/5)
    # (E from 0.51 to 0.32125; slope -0.1475).  Its pair s = (-1/4, 1/10), z = (-1/4, 1/5).
    # step 1: g = (3/4, 2/5); the BFGS direction -H g with H from H0 and that pair has g.p > 0 (below, exact),
    # so the memory is dropped and p = -H0 g = (-3/16, 1/5), g.p = -49/800: accepted at t = 1, y = (9/16, 2/5)
    # (E from 0.32125 to 0.318203125, slope g(y) . p = -81/256 + 4/25 <= 0.9 * 49/800)
    H0 = [[Fraction(1, 4), Fraction(0)], [Fraction(0), Fraction(-1, 2)]]
    s, z, g1 = [Fraction(-1, 4), Fraction(1, 10)], [Fraction(-1, 4), Fraction(1, 5)], [Fraction(3, 4), Fraction(2, 5)]
    H = bfgs_inverse(H0, [(s, z)])
    assert sum(g1[i] * H[i][j] * g1[j] for i in range(2) for j in range(2)) < 0  # g.p = -g H g > 0: lost

    a = np.array([1.0, 2.0])
    fun = lambda y: (0.5 * float(np.sum(a * y * y)), a * y)  # noqa: E731
    h0 = np.array([0.25, -0.5])
    make = lambda y: (lambda q: h0 * q)  # noqa: E731
    y, it, ok = lbfgs(fun, np.array([1.0, 0.1]), lambda: False, 1e9, 1, precondition=make, kernel=kernel)
    assert np.max(np.abs(y - [0.75, 0.2])) < TOL
    y, it, ok = lbfgs(fun, np.array([1.0, 0.1]), lambda: False, 1e9, 2, precondition=make, kernel=kernel)
    assert np.max(np.abs(y - [0.5625, 0.4])) < TOL and (it, ok) == (2, False)


def lbfgs_trials(points, E0=0.0, default=None, max_iter=1):
    """The points L-BFGS evaluates from y = 0 with ``E = E0``, ``g = 1`` (first direction ``p = -g / 4``, ``g.p =
    -1/4``, trial ``y = -t / 4``; accepted on ``E <= E0 - 2.5e-5 t + 1e-10 |E0|`` and slope ``dn = -g(y) / 4 <=
    0.225``): ``points`` maps a trial ``y`` (to 12 digits) to ``(E, dE/dy)``, elsewhere ``default`` (accepted: ``E0 -
    1``, slope 0).  Returns the trial points and the last iterate."""
    seen = []

    def fun(y):
        seen.append(float(y[0]))
        if len(seen) == 1:
            return E0, np.array([1.0])
        E, g = points.get(round(float(y[0]), 12), default or (E0 - 1.0, 0.0))
        return E, np.array([g])

    y = lbfgs(fun, np.array([0.0]), lambda: False, 1e9, max_iter)[0]
    return seen[1:], float(y[0])


def test_lbfgs_line_search_bounds_met_with_equality_and_its_clamps():
    # the Armijo bound met with equality (E = 1e-4 t g.p at t = 1) and the slope bound (dn = 0.225): accepted
    assert lbfgs_trials({-0.25: (1e-4 * -0.25, 0.0)})[0] == [-0.25]
    assert lbfgs_trials({-0.25: (-1.0, -0.9)})[0] == [-0.25]
    # the slope 0.3 (dE = -1.2) above 0.225: cut to the secant root, factor 0.25 / (0.3 + 0.25)
    trials = lbfgs_trials({-0.25: (-1.0, -1.2)})[0]
    assert trials == pytest.approx([-0.25, -0.25 * 0.25 / 0.55], abs=1e-15)
    # energy up with the slope 0.01 > 0: the secant factor 0.25 / 0.26 lowered to 0.9
    trials = lbfgs_trials({-0.25: (1.0, -0.04)})[0]
    assert trials == pytest.approx([-0.25, -0.225], abs=1e-15)


def test_lbfgs_takes_the_fortieth_trial_when_all_are_rejected():
    # every trial up in energy with a falling slope: halved 39 times after the first, 40 trials in all, and the last
    # is taken as the step (t = 2^-39)
    trials, y = lbfgs_trials({}, default=(1.0, 1.0))
    assert len(trials) == 40 and trials[-1] == y == -0.25 * 0.5**39


def test_lbfgs_pairs_the_taken_fortieth_trial_with_its_own_step():
    # 40 trials rejected (energy up), the last, y40 = -2^-41, taken with the gradient 0.5 there: its pair is
    # s = y40 - 0 and z = 0.5 - 1, so in one dimension the next direction is -(s / z) 0.5 = -2^-41 and the next
    # trial y40 - 2^-41 = -2^-40, exact in binary (a pair with the step cut once more would halve it)
    ys, y40 = [], -0.25 * 0.5 ** 39

    def fun(y):
        v = float(y[0])
        ys.append(v)
        if len(ys) == 1:
            return 0.0, np.array([1.0])
        if len(ys) <= 41:
            return 1.0, np.array([0.5 if v == y40 else 1.0])
        return -1.0, np.array([0.0])

    lbfgs(fun, np.array([0.0]), lambda: False, 1e9, 2)
    assert ys[40] == y40 and ys[41] == -(2.0 ** -40)


@pytest.mark.parametrize("kernel", KERNELS)
def test_lbfgs_at_a_stationary_point_stays_there(kernel):
    # g = 0: g.p = 0 is not a descent, the restart's direction -g / 4 is zero, the step t = 1 stays put and is
    # accepted (E <= E and dn = 0), its pair (z.s = 0) dropped
    y, it, ok = lbfgs(lambda y: (2.0, np.zeros(2)), np.array([0.5, -1.5]), lambda: False, 0.1, 3, kernel=kernel)
    assert y.tolist() == [0.5, -1.5] and (it, ok) == (3, False)


@pytest.mark.parametrize("kernel", KERNELS)
def test_lbfgs_iterates_on_a_quadratic_with_either_memory(kernel):
    # E = y^2 / 2 in one coordinate from 1: the first direction -g / 4 (t = 1: y = 3/4), then the pair
    # s = z = -1/4 gives the exact inverse Hessian s.z / z.z = 1: y = 0 at the second step
    fun = lambda y: (0.5 * float(y @ y), y.copy())  # noqa: E731
    y, it, ok = lbfgs(fun, np.array([1.0]), lambda: False, 1e9, 1, kernel=kernel)
    assert y.tolist() == [0.75]
    y, it, ok = lbfgs(fun, np.array([1.0]), lambda: False, 1e9, 2, kernel=kernel)
    assert y.tolist() == [0.0]
    # with the cap 0.1: 1 - 0.1 k (the direction is -y after the first pair, each step cut to the cap)
    y, it, ok = lbfgs(fun, np.array([1.0]), lambda: False, 0.1, 4, kernel=kernel)
    assert abs(y[0] - 0.6) < TOL


@needs_numba
def test_lbfgs_numba_kernel_uses_the_compiled_memory(monkeypatch):
    calls = []
    direction = kernels.direction

    def counted(*args):
        calls.append(len(args))
        return direction(*args)

    monkeypatch.setattr(kernels, "direction", counted)
    fun = lambda y: (0.5 * float(y @ y), y.copy())  # noqa: E731
    lbfgs(fun, np.array([1.0, 2.0]), lambda: False, 1e9, 2, kernel="numba")
    assert len(calls) == 2
    calls.clear()
    lbfgs(fun, np.array([1.0, 2.0]), lambda: False, 1e9, 2)
    assert calls == []
    # the fixed box and the enthalpy with a system on the compiled path use it too
    x = np.array([[0.5, 2.0], [2.45, 2.0], [4.3, 2.0]])
    for kernel, used in (("numba", True), ("numpy", False)):
        calls.clear()
        relax_box(Soft(np.ones(3), 5.7, kernel=kernel), x, 1e-9, 1e-12, 2)
        assert bool(calls) is used
        calls.clear()
        relax_pressure(Soft(np.ones(3), 5.7, kernel=kernel), x, 0.0, 0.01, 1e-10, 2)
        assert bool(calls) is used


# ----------------------------------------------------------------------------------------------------- Ring
def ring_state(ring):
    return ring.head, ring.count


@needs_numba
def test_ring_keeps_the_newest_pairs_of_positive_curvature():
    # the compiled memory with 2 pairs: 3 slots; a pair is written into the free slot and kept when z.s > 0
    ring = Ring(2, 2)
    assert ring.S.shape == (3, 2) and ring.Y.shape == (3, 2) and ring.ZS.shape == (3,) and ring.memory == 2
    assert ring.alphas.shape[0] >= ring.memory  # one coefficient per pair kept (numba does not check bounds)
    assert ring_state(ring) == (0, 0)
    g = np.array([1.0, 0.0])
    p, gp = ring.direction(np.array([2.0, -4.0]), None)  # no pair: p = -g / 4
    assert p.tolist() == [-0.5, 1.0] and gp == -5.0
    p, gp = ring.direction(np.array([2.0, -4.0]), lambda q: 3.0 * q)
    assert p.tolist() == [-6.0, 12.0] and gp == -60.0
    ring.push(0.5, np.array([2.0, 0.0]), np.array([3.0, 0.0]), g)  # s = (1, 0), z = (2, 0), z.s = 2
    assert ring_state(ring) == (1, 1) and ring.S[0].tolist() == [1.0, 0.0] and ring.Y[0].tolist() == [2.0, 0.0]
    assert ring.ZS[0] == 2.0
    # one pair: the scalar initial inverse Hessian s.z / z.z = 1/2 updated by s = (1, 0), z = (2, 0) (rho = 1/2,
    # V = I - rho z s^T = diag(0, 1)): V^T H V + rho s s^T = diag(0, 1/2) + diag(1/2, 0), so p = -g / 2
    p, gp = ring.direction(np.array([2.0, -4.0]), None)
    assert p.tolist() == [-1.0, 2.0] and gp == -10.0
    ring.push(1.0, np.array([1.0, 0.0]), np.array([1.0, 5.0]), g)  # z = (0, 5): z.s = 0, dropped
    assert ring_state(ring) == (1, 1)
    ring.push(1.0, np.array([0.0, 1.0]), np.array([1.0, 1.0]), g)  # s = (0, 1), z = (0, 1), z.s = 1
    assert ring_state(ring) == (2, 2) and ring.S[1].tolist() == [0.0, 1.0] and ring.ZS[1] == 1.0
    ring.push(1.0, np.array([1.0, 1.0]), np.array([2.0, 2.0]), g)  # z = (1, 2), z.s = 3: slot 2, count stays 2
    assert ring_state(ring) == (0, 2) and ring.S[2].tolist() == [1.0, 1.0] and ring.ZS[2] == 3.0
    ring.push(2.0, np.array([1.0, 0.0]), np.array([0.5, 3.0]), g)  # s = (2, 0), z = (-0.5, 3): z.s = -1, dropped
    assert ring_state(ring) == (0, 2)
    ring.push(0.5, np.array([2.0, 2.0]), np.array([2.0, 1.0]), g)  # s = (1, 1), z = (1, 1): z.s = 2, slot 0
    assert ring_state(ring) == (1, 2) and ring.ZS[0] == 2.0 and ring.Y[0].tolist() == [1.0, 1.0]
    # the direction from the two newest pairs, (1, 1)/(1, 2) and (1, 1)/(1, 1), against the dense update
    H0 = [[Fraction(1), Fraction(0)], [Fraction(0), Fraction(1)]]  # s.z / z.z = 2 / 2 of the newest pair
    pairs = [([Fraction(1), Fraction(1)], [Fraction(1), Fraction(2)]), ([Fraction(1), Fraction(1)],
                                                                         [Fraction(1), Fraction(1)])]
    H = bfgs_inverse(H0, pairs)
    gq = np.array([2.0, -4.0])
    p, gp = ring.direction(gq, None)
    hand = [-float(H[i][0] * 2 + H[i][1] * -4) for i in range(2)]
    assert np.max(np.abs(p - hand)) < TOL and abs(gp - float(gq @ hand)) < TOL
    assert ring.absmax(np.array([0.5, -3.0])) == 3.0 and ring.dot(np.array([1.0, 2.0]), np.array([3.0, 4.0])) == 11.0
    ring.reset()
    assert ring.count == 0
    p, gp = ring.direction(gq, None)
    assert p.tolist() == [-0.5, 1.0]


@needs_numba
def test_ring_direction_with_an_initial_inverse_hessian_after_a_wrap():
    # memory 1: two slots; after two kept pairs the ring has wrapped (head 0) and holds only the newest
    ring, pairs_ = Ring(2, 1), Pairs(2, 1)
    g = np.zeros(2)
    for mem in (ring, pairs_):
        mem.push(1.0, np.array([1.0, 0.0]), np.array([2.0, 0.0]), g)  # s = (1, 0), z = (2, 0)
        mem.push(1.0, np.array([1.0, 1.0]), np.array([1.0, 2.0]), g)  # s = (1, 1), z = (1, 2), z.s = 3
    assert ring_state(ring) == (0, 1)
    H0 = [[Fraction(2), Fraction(0)], [Fraction(0), Fraction(1, 2)]]
    H = bfgs_inverse(H0, [([Fraction(1), Fraction(1)], [Fraction(1), Fraction(2)])])
    gq = np.array([1.0, -3.0])
    hand = [-float(H[i][0] * 1 + H[i][1] * -3) for i in range(2)]
    for mem in (ring, pairs_):
        p, gp = mem.direction(gq, lambda q: np.array([2.0, 0.5]) * q)
        assert np.max(np.abs(p - hand)) < TOL and abs(gp - float(gq @ hand)) < TOL


# ------------------------------------------------------------------------------- enthalpy and preconditioner
def test_relax_pressure_first_step_scales_lam_by_c():
    """The chain of three disks R = 1 in a box of 5.7 at x = 0.5, 2.45, 4.3 (gaps 1.95, 1.85, 1.9; overlaps
    0.05, 0.15, 0.1): forces (0.05, -0.1, 0.05) along x, virial 0.05 1.95 + 0.15 1.85 + 0.1 1.9 = 0.565, and at
    P = 0.01 the area term 2 P V = 0.6498.  The enthalpy's coordinate for the box is ``c lam`` with
    ``c = sqrt(3) mean(2 R) = 2 sqrt 3``; its gradient is ``(2 P V - virial) / c``.  The first direction is
    ``-g / 4``: the disks move by F / 4 (largest 0.025, within the cap 0.1: t = 1) and ``c lam`` by
    ``-0.0848 / (4 c)``, so ``lam = -0.0848 / (4 c^2) = -0.0848 / 48``."""
    sys = Soft(np.ones(3), 5.7)
    x = np.array([[0.5, 2.0], [2.45, 2.0], [4.3, 2.0]])
    xt, lam, st, it, ok = relax_pressure(sys, x, 0.0, 0.01, 1e-10, 1)
    assert (it, ok) == (1, False)
    assert np.max(np.abs(xt - x - 0.25 * np.array([[0.05, 0.0], [-0.1, 0.0], [0.05, 0.0]]))) < 1e-15
    assert lam == pytest.approx(-0.0848 / 48.0, rel=1e-12)  # 0.0848 = 0.6498 - 0.565 to round-off 1e-16
    # the same chain at R = 2 (every length doubled): forces, virial and 2 P V four times larger, c = 4 sqrt 3, so
    # lam = -4 0.0848 / (4 c^2) is the same; the disks move by F / 4, the largest 0.05, within the cap 0.2
    sys = Soft(np.full(3, 2.0), 11.4)
    xt, lam, st, it, ok = relax_pressure(sys, 2.0 * x, 0.0, 0.01, 1e-10, 1)
    # positions up to 8.6: the sum x + p rounds by half an ulp, 8.9e-16, so 4e-15 bounds it with the forces' own
    # round-off
    assert np.max(np.abs(xt - 2.0 * x - 0.5 * np.array([[0.05, 0.0], [-0.1, 0.0], [0.05, 0.0]]))) < 4e-15
    assert lam == pytest.approx(-0.0848 / 48.0, rel=1e-12)
    sys = Soft(np.ones(3), 5.7)
    # started at lam = 0.01 (the box 5.7 e^0.01, positions in the reference box): c lam enters as c 0.01
    xt, lam, st, it, ok = relax_pressure(sys, x, 0.01, 0.01, 1e-10, 0)
    assert lam == pytest.approx(0.01, rel=1e-15) and np.array_equal(xt, x)


class Box:
    """A stand-in for the enthalpy: one coordinate, no force, a residual ``r`` and a virial ``v P dim V`` (so the
    mismatch ``|1 - virial / (dim P V)|`` is ``|1 - v|``, exactly 0 or 1 for ``v`` = 1 or 0)."""

    n, dim, L0, kernel = 1, 1, 1.0, "numpy"
    R = np.array([1.0])

    def __init__(self, r, v, P):
        self.r, self.v, self.P = r, v, P

    def evaluate(self, x, lam=0.0):
        F = np.zeros((1, 1))
        V = (self.L0 * float(np.exp(lam))) ** self.dim
        return F, State(F, 0.0, self.r, 0.0, 1.0), self.v * self.dim * self.P * V


def test_stopping_rules_are_strict_at_their_tolerances():
    # relax_pressure: the residual exactly at tol (mismatch 0), or the mismatch exactly at tol (residual 0): not
    # done; at twice that tol done before any step
    for r, v, tol in ((0.5, 1.0, 0.5), (0.0, 0.0, 1.0)):
        xt, lam, st, it, ok = relax_pressure(Box(r, v, 0.01), start(0.0), 0.0, 0.01, tol, 2)
        assert (it, ok) == (2, False)
        xt, lam, st, it, ok = relax_pressure(Box(r, v, 0.01), start(0.0), 0.0, 0.01, 2.0 * tol, 2)
        assert (it, ok) == (0, True)
    # relax_box: the residual exactly at tol, or the overlap exactly at the floor: not done
    sys = Line(fun=lambda y: (0.0, 0.5, 1.0), overlap=lambda y: 0.5)
    assert relax_box(sys, start(0.0), 0.5, 1e-12, 2)[2:] == (2, False)
    assert relax_box(sys, start(0.0), 1e-9, 0.5, 2)[2:] == (2, False)
    assert relax_box(sys, start(0.0), 0.5 + 1e-12, 1e-12, 2)[2:] == (0, True)


def test_relax_box_preconditioned_takes_the_newton_step_of_the_chain():
    # the chain with the middle disk 0.05 off: along the line the Gauss-Newton stiffness is the stiffness
    # (collinear contacts), so the first direction -(K + SHIFT I)^-1 g is the Newton step but for the shift: the
    # residual falls from 1/3 ... to about SHIFT times it in one iteration; without the preconditioner the first
    # direction is F / 4 (test_packing_by_hand)
    sys = Soft(np.ones(3), 5.7)
    x = np.array([[0.5, 2.0], [2.45, 2.0], [4.3, 2.0]])
    y, st, it, ok = relax_box(sys, x, 1e-9, 1e-12, 1, precondition=True)
    assert (it, ok) == (1, False)
    gaps = np.diff(np.concatenate([y[:, 0], [y[0, 0] + 5.7]]))
    assert np.max(np.abs(gaps - 1.9)) < 2e-3 * 0.05  # the shift 1e-3 leaves 1e-3 of the 0.05 (and round-off)
    assert np.max(np.abs(gaps - 1.9)) > 1e-7  # not the exact step: the shift is there
    y, st, it, ok = relax_box(sys, x, 1e-9, 1e-12, 1)
    gaps = np.diff(np.concatenate([y[:, 0], [y[0, 0] + 5.7]]))
    assert np.max(np.abs(gaps - 1.9)) > 0.01
