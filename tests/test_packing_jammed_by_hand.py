"""``runtime/packing/jammed.py`` by hand: the protocol's stages, their order, arguments, log lines and refusals.

The minimisers (``relax_box``, ``relax_pressure``, ``finish_in_box``) are replaced by stand-ins that record what
they are asked (positions, box side, tolerance, overlap floor, pressure, iteration limit, Newton or preconditioned
finish) and answer with scripted states (overlap, residual, largest overlap, iterations, converged).  The protocol
around them runs as written: the draws from ``seed``, the box sides, the first pressure, the ladder, the pressure
search's rescaling, the rounds of pressure stage and finish, the checks and the wrap of the centres.  The expected
values are written out here from the protocol's definitions (docs/packing.md, the docstrings): the box side from
``phi L^dim = sum of the grains' areas or volumes``, the first pressure from the contacts found by a brute-force
pair loop over the nearest images, each rescaling ``P *= target / reached`` from the scripted overlaps.  A whole
packing is jammed by the real minimisers in test_packing_by_hand.py (32 disks) and test_packing*.py.

Tolerances: a pressure is a product of a few sums of at most 32 * 31 / 2 terms of order 1e-3 (squared radii):
relative round-off below 1e-13, bound 1e-12; scripted overlaps are powers of two times 1, 1.25, 1.5, 2 or 3, whose
ratios are exact (or within one rounding, 2.2e-16 relative), bound 1e-15; the same bound for a cube root taken by
``cbrt`` here and by a power there (one rounding each) and the centres scaled by it.
"""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from grainmech.runtime.packing import jammed, kernels
from grainmech.runtime.packing.jammed import check_sphere_options, spheres, tridisperse

#: the target overlap of most tests: a power of two, so that 1.25, 1.5, 2 and 3 times it are exact doubles
TARGET = 2.0**-14
#: relative round-off bound of the pressures (module docstring)
P_TOL = 1e-12
#: relative bound of ratios of exactly representable overlaps (module docstring)
EXACT = 1e-15
SECTION_RADII = (0.019, 0.022, 0.028)  # mm, Section 4.2 (docs/conventions.md)


def state(overlap, residual=1e-7, overlap_max=None):
    """A minimiser's state as the protocol reads it (mean and largest relative overlap, residual)."""
    return SimpleNamespace(overlap=overlap, residual=residual,
                           overlap_max=3.0 * overlap if overlap_max is None else overlap_max)


class Stand:
    """Stand-ins for the three minimisers: each call recorded as ``(kind, arguments)``, each answer scripted.

    ``box``: ``(state, iterations, ok)`` or ``(state, iterations, ok, x_out)``; ``pressure``: ``(state, iterations,
    ok, lam_out)``; ``finish``: ``(state, ok)`` or ``(state, ok, x_out)``.  A missing ``x_out`` answers the
    positions as given."""

    def __init__(self, monkeypatch, box=(), pressure=(), finish=()):
        self.box, self.pressure, self.finish = list(box), list(pressure), list(finish)
        self.calls = []
        monkeypatch.setattr(jammed, "relax_box", self.relax_box)
        monkeypatch.setattr(jammed, "relax_pressure", self.relax_pressure)
        monkeypatch.setattr(jammed, "finish_in_box", self.finish_in_box)

    def kinds(self):
        return [k for k, _ in self.calls]

    def of(self, kind):
        return [a for k, a in self.calls if k == kind]

    def relax_box(self, sys, x, tol, floor, max_iter, precondition=False):
        self.calls.append(("box", dict(x=x.copy(), tol=tol, floor=floor, max_iter=max_iter, precondition=precondition,
                                       L=sys.L0, R=sys.R.copy(), dim=sys.dim, kernel=sys.kernel)))
        sys.evals, sys.rebuilds = 5, 2
        st, it, ok, *out = self.box.pop(0)
        return (out[0] if out else x), st, it, ok

    def relax_pressure(self, sys, xt, lam, P, tol, max_iter):
        self.calls.append(("pressure", dict(x=xt.copy(), lam=lam, P=P, tol=tol, max_iter=max_iter, L=sys.L0,
                                            dim=sys.dim, kernel=sys.kernel)))
        st, it, ok, lam_out = self.pressure.pop(0)
        return xt, lam_out, st, it, ok

    def finish_in_box(self, sys, x, tol, floor, max_iter, log, newton=True):
        self.calls.append(("finish", dict(x=x.copy(), tol=tol, floor=floor, max_iter=max_iter, newton=newton,
                                          L=sys.L0, dim=sys.dim, kernel=sys.kernel)))
        sys.evals, sys.rebuilds = 7, 3
        st, ok, *out = self.finish.pop(0)
        log(f"  stand-in finish: residual {st.residual:.2e}")  # the real finish logs its steps through ``log``
        return (out[0] if out else x), st, ok


def draws(n, seed, dim, radii, counts, phi):
    """The documented draws: ``Generator(PCG64(seed))`` permutes the radii, then the centres are uniform in the box
    of side ``L`` where the grains fill ``phi`` (``phi L^2 = pi sum R^2``, ``phi L^3 = 4/3 pi sum R^3``)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    R = rng.permutation(np.repeat(np.array(radii), counts))
    if dim == 2:
        L = math.sqrt(math.pi * float(np.sum(R**2)) / phi)
    else:
        L = (4.0 / 3.0 * math.pi * float(np.sum(R**3)) / phi) ** (1.0 / 3.0)
    return R, L, rng.random((n, dim)) * L


def brute_pairs(x, R, L):
    """Every overlapping pair over the nearest periodic images: ``(sigma, r)`` lists."""
    sig, dist = [], []
    for a in range(len(R)):
        for b in range(a + 1, len(R)):
            d = x[b] - x[a]
            d -= L * np.rint(d / L)
            r = math.sqrt(float(d @ d))
            if r < R[a] + R[b]:
                sig.append(R[a] + R[b])
                dist.append(r)
    return np.array(sig), np.array(dist)


def direct_pressure(x, R, L, dim, target):
    """The first pressure of the direct search: ``sum f . l / (dim V)`` with ``f . l = delta sigma`` per contact,
    ``delta = target sigma``, 1.95 (2-D) or 2.9 (3-D) contacts per grain and the volume at the jamming fraction
    0.845 (2-D) or 0.645 (3-D) (O'Hern et al. 2003)."""
    sig, _ = brute_pairs(x, R, L)
    z, phi_j = (1.95, 0.845) if dim == 2 else (2.9, 0.645)
    if dim == 2:
        V = math.pi * float(np.sum(R**2)) / phi_j
    else:
        V = 4.0 / 3.0 * math.pi * float(np.sum(R**3)) / phi_j
    return target * z * len(R) * float(np.mean(sig**2)) / (dim * V)


def lines(capsys, name):
    """The verbose log's lines without their prefix ``[name    t.tt s]`` (elapsed seconds, width 7, 2 decimals)."""
    out = []
    for line in capsys.readouterr().out.splitlines():
        m = re.fullmatch(r"\[" + re.escape(name) + r" ((?: {3}\d|  \d\d)\.\d\d) s\] (.*)", line)
        assert m, line
        assert 0.0 <= float(m.group(1)) < 60.0
        out.append(m.group(2))
    return out


TRI_COUNTS_32 = [17, 8, 7]  # 32 * (0.52, 0.26, 0.22) = 16.64, 8.32, 7.04: floors 16, 8, 7, one left to 0.64


# --------------------------------------------------------------------------------------- the direct search
def test_direct_search_rescales_the_pressure_and_finishes_in_the_box_it_reached(monkeypatch, capsys):
    R, L, x0 = draws(32, 5, 2, SECTION_RADII, TRI_COUNTS_32, 0.88)
    lams = (0.002, 0.005, 0.01)
    # reached overlaps: 2x (rescale by 1/2), 1.25x (not inside the factor 1.25: rescale by 0.8), 1.2x (inside)
    s = Stand(monkeypatch, box=[(state(0.1, 5e-3), 11, True)],
              pressure=[(state(2 * TARGET, 4e-4), 21, True, lams[0]), (state(1.25 * TARGET, 3e-4), 22, True, lams[1]),
                        (state(1.2 * TARGET, 2e-4), 23, True, lams[2])],
              finish=[(state(1.5 * TARGET, 4e-7), True)])  # 1.5x: the window's edge, accepted
    a = tridisperse(32, 5, overlap=TARGET, max_steps=4321, verbose=True)
    assert s.kinds() == ["box", "pressure", "pressure", "pressure", "finish"]
    quench, p, fin = s.of("box")[0], s.of("pressure"), s.of("finish")[0]
    # the quench: the drawn centres in the box of phi = 0.88, the quench residual 1e-2, the floor 1e-3 overlap
    assert np.array_equal(quench["x"], x0) and np.array_equal(quench["R"], R)
    assert quench["L"] == pytest.approx(L, rel=EXACT) and quench["dim"] == 2 and quench["kernel"] == "numpy"
    assert quench["tol"] == 1e-2 and quench["floor"] == pytest.approx(1e-3 * TARGET, rel=EXACT)
    assert quench["max_iter"] == 4321 and quench["precondition"] is False
    # the pressures: the first from the contacts, then P *= target / reached
    P0 = direct_pressure(x0, R, L, 2, TARGET)
    for got, want in zip([c["P"] for c in p], [P0, P0 / 2, P0 / 2 / 1.25]):
        assert got == pytest.approx(want, rel=P_TOL)
    assert [c["lam"] for c in p] == [0.0, *lams[:2]]
    assert all(c["tol"] == 1e-3 and c["max_iter"] == 4321 and c["dim"] == 2 for c in p)
    assert all(c["L"] == pytest.approx(L, rel=EXACT) and np.array_equal(c["x"], x0) for c in p)
    # the finish in the box of the last lam: side L e^lam, positions e^lam xt, the final tol and the floor
    e = math.exp(lams[2])
    assert fin["L"] == pytest.approx(L * e, rel=EXACT) and np.allclose(fin["x"], x0 * e, rtol=EXACT, atol=0)
    assert fin["tol"] == 1e-6 and fin["floor"] == pytest.approx(1e-3 * TARGET, rel=EXACT)
    assert fin["max_iter"] == 4321 and fin["newton"] is True and fin["dim"] == 2
    # the packing: that box, the finish's positions wrapped into it, the radii as drawn
    assert a.name == "tridisperse N=32 seed=5" and np.array_equal(a.radii, R)
    assert a.cell.shape == (2, 2) and a.cell[0, 1] == a.cell[1, 0] == 0.0
    assert a.cell[0, 0] == a.cell[1, 1] == pytest.approx(L * e, rel=EXACT)
    assert np.allclose(a.centres, np.mod(x0 * e, L * e), rtol=EXACT, atol=0)
    log = lines(capsys, "tridisperse N=32 seed=5")
    P = [c["P"] for c in p]
    assert log == [
        "quench at phi=0.8800: 11 iterations, overlap 1.000e-01, residual 5.00e-03",
        f"at pressure {P[0]:.3e}: 21 iterations, phi={0.88 * math.exp(-2 * 0.002):.6f}, overlap 1.221e-04, "
        "residual 4.00e-04",
        f"at pressure {P[1]:.3e}: 22 iterations, phi={0.88 * math.exp(-2 * 0.005):.6f}, overlap 7.629e-05, "
        "residual 3.00e-04",
        f"at pressure {P[2]:.3e}: 23 iterations, phi={0.88 * math.exp(-2 * 0.01):.6f}, overlap 7.324e-05, "
        "residual 2.00e-04",
        "  stand-in finish: residual 4.00e-07",
        f"final: phi={0.88 * math.exp(-2 * 0.01):.6f} overlap 9.155e-05 residual 4.00e-07 "
        "(7 force evaluations, 3 neighbour lists)",
    ]


def test_quiet_by_default_and_the_final_tolerance_sets_the_coarse_stages(monkeypatch, capsys):
    # tol above 1e-3: the pressure stage runs to tol itself (coarse = max(tol, 1e-3)); the finish to tol
    s = Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
              finish=[(state(TARGET), True)])
    tridisperse(32, 1, overlap=TARGET, tol=0.02)
    assert capsys.readouterr().out == ""
    assert s.of("pressure")[0]["tol"] == 0.02 and s.of("finish")[0]["tol"] == 0.02
    assert s.of("box")[0]["tol"] == 1e-2 and s.of("box")[0]["max_iter"] == 200_000
    assert s.of("finish")[0]["max_iter"] == 200_000 and s.of("pressure")[0]["max_iter"] == 200_000
    # the default overlap, 1e-4: the floor is 1e-7
    s = Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(1e-4), 4, True, 0.0)],
              finish=[(state(1e-4), True)])
    tridisperse(32, 1)
    assert s.of("box")[0]["floor"] == pytest.approx(1e-7, rel=EXACT)
    assert s.of("finish")[0]["floor"] == pytest.approx(1e-7, rel=EXACT) and s.of("finish")[0]["tol"] == 1e-6


def test_quench_tolerance_option_reaches_the_quench(monkeypatch):
    s = Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
              finish=[(state(TARGET), True)])
    tridisperse(32, 1, overlap=TARGET, quench_tol=0.25)
    assert s.of("box")[0]["tol"] == 0.25 and type(s.of("box")[0]["tol"]) is float


def test_the_search_gives_up_after_eight_relaxations_outside_the_factor(monkeypatch):
    s = Stand(monkeypatch, box=[(state(0.1), 3, True)],
              pressure=[(state(2 * TARGET), 4, True, 0.0)] * 9, finish=[(state(TARGET), True)])
    with pytest.raises(RuntimeError) as err:
        tridisperse(32, 2, overlap=TARGET)
    assert str(err.value) == f"tridisperse N=32 seed=2: the jamming search did not reach overlap {TARGET}"
    P = [c["P"] for c in s.of("pressure")]
    assert len(P) == 8 and s.kinds() == ["box"] + ["pressure"] * 8
    assert all(b == pytest.approx(a / 2, rel=EXACT) for a, b in zip(P, P[1:]))


@pytest.mark.parametrize("where, what", [("box", "the quench"), ("pressure", "the pressure relaxation"),
                                         ("finish", "the final relaxation")])
def test_a_stage_that_does_not_converge_is_named(monkeypatch, where, what):
    box = [(state(0.1, 2e-2), 300, where != "box")]
    pressure = [(state(TARGET, 3e-3), 300, where != "pressure", 0.0)]
    finish = [(state(TARGET, 5e-6), where != "finish")]
    Stand(monkeypatch, box=box, pressure=pressure, finish=finish)
    with pytest.raises(RuntimeError) as err:
        tridisperse(32, 3, overlap=TARGET, max_steps=300)
    res = {"box": "2.00e-02", "pressure": "3.00e-03", "finish": "5.00e-06"}[where]
    assert str(err.value) == (f"tridisperse N=32 seed=3: {what} did not converge (residual {res} > tol 1.0e-06 "
                              "within 300 iterations)")


def test_an_unjammed_finish_is_refused_before_its_convergence(monkeypatch):
    # the finish's largest overlap below the floor 1e-3 overlap: the grains came apart (even if "converged")
    Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
          finish=[(state(TARGET, overlap_max=0.5e-3 * TARGET), False)])
    with pytest.raises(ValueError) as err:
        tridisperse(32, 3, overlap=TARGET)
    assert str(err.value) == ("phi_target=None is below the jamming point of this packing (tridisperse N=32 "
                              "seed=3): the relaxed grains do not touch")
    # at the floor itself: not refused (the rule is "below")
    Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
          finish=[(state(TARGET, overlap_max=1e-3 * TARGET), True)])
    assert tridisperse(32, 3, overlap=TARGET).centres.shape == (32, 2)


def test_centres_wrap_into_the_cell_and_one_rounding_to_its_side_is_zero(monkeypatch):
    R, L, x0 = draws(32, 4, 2, SECTION_RADII, TRI_COUNTS_32, 0.88)
    x = x0.copy()
    x[0] = (-1e-20, 0.5 * L)      # mod rounds to L itself: set to 0
    x[1] = (L + 0.25 * L, -0.75 * L)  # other images: 0.25 L, 0.25 L
    Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
          finish=[(state(TARGET), True, x)])
    a = tridisperse(32, 4, overlap=TARGET)
    assert a.centres[0, 0] == 0.0 and a.centres[0, 1] == pytest.approx(0.5 * L, rel=EXACT)
    assert np.allclose(a.centres[1], [0.25 * L, 0.25 * L], rtol=1e-14, atol=0)
    assert np.all((a.centres >= 0.0) & (a.centres < L))


def test_newton_finish_up_to_the_limit_of_unknowns(monkeypatch):
    for limit, newton in ((64, True), (63, False)):  # 32 disks: 64 unknowns
        monkeypatch.setitem(jammed.NEWTON_MAX_DOF, 2, limit)
        s = Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
                  finish=[(state(TARGET), True)])
        tridisperse(32, 1, overlap=TARGET)
        assert s.of("finish")[0]["newton"] is newton


def test_preconditioned_finish_is_the_preconditioned_box_relaxation(monkeypatch, capsys):
    s = Stand(monkeypatch, box=[(state(0.1, 5e-3), 11, True), (state(TARGET, 4e-7), 12, True)],
              pressure=[(state(TARGET, 2e-4), 9, True, 0.0)])
    tridisperse(32, 6, overlap=TARGET, tol=1e-6, max_steps=777, verbose=True, solver="preconditioned")
    assert s.kinds() == ["box", "pressure", "box"]
    fin = s.of("box")[1]
    assert fin["precondition"] is True and fin["tol"] == 1e-6 and fin["max_iter"] == 777
    assert fin["floor"] == pytest.approx(1e-3 * TARGET, rel=EXACT)
    log = lines(capsys, "tridisperse N=32 seed=6")
    assert log[-2:] == ["finish, preconditioned: 12 iterations, residual 4.00e-07",
                        "final: phi=0.880000 overlap 6.104e-05 residual 4.00e-07 (5 force evaluations, 2 neighbour lists)"]


# ------------------------------------------------------------------------------------- rounds of the finish
def test_a_drifted_finish_goes_back_to_the_pressure_stage_from_its_positions(monkeypatch, capsys):
    R, L, x0 = draws(32, 7, 2, SECTION_RADII, TRI_COUNTS_32, 0.88)
    lam = 0.02
    e = math.exp(lam)
    moved = x0 * e + 1e-3  # the first finish's positions (real units, the box of lam)
    s = Stand(monkeypatch, box=[(state(0.1), 3, True)],
              pressure=[(state(TARGET, 2e-4), 4, True, lam), (state(TARGET, 2e-4), 5, True, lam)],
              finish=[(state(3 * TARGET, 4e-7), True, moved), (state(TARGET, 3e-7), True)])
    a = tridisperse(32, 7, overlap=TARGET, verbose=True)
    assert s.kinds() == ["box", "pressure", "finish", "pressure", "finish"]
    p = s.of("pressure")
    assert p[1]["P"] == pytest.approx(p[0]["P"] / 3, rel=EXACT)  # rescaled by target / drifted overlap
    assert np.allclose(p[1]["x"], moved / e, rtol=EXACT, atol=0) and p[1]["lam"] == lam
    assert p[1]["L"] == pytest.approx(L, rel=EXACT)  # the reference box of the enthalpy stage stays
    assert s.of("finish")[1]["L"] == pytest.approx(L * e, rel=EXACT)
    assert a.cell[0, 0] == pytest.approx(L * e, rel=EXACT)
    log = lines(capsys, "tridisperse N=32 seed=7")
    assert "finish drifted to overlap 1.831e-04: back to the pressure stage" in log
    assert log.index("finish drifted to overlap 1.831e-04: back to the pressure stage") == 4
    assert log[2] == "  stand-in finish: residual 4.00e-07" and log[3].startswith("final: phi=")
    assert len(log) == 8 and log[-1].startswith("final: phi=")


def test_a_finish_always_outside_the_window_is_refused_after_three_rounds(monkeypatch, capsys):
    # 1.5 x (1 + 2^-20) outside the window: three rounds of (pressure, finish), then the refusal
    over = 1.5 * (1 + 2.0**-20) * TARGET
    s = Stand(monkeypatch, box=[(state(0.1), 3, True)],
              pressure=[(state(TARGET), 4, True, 0.0)] * 4, finish=[(state(over), True)] * 4)
    with pytest.raises(RuntimeError) as err:
        tridisperse(32, 8, overlap=TARGET, verbose=True)
    assert str(err.value) == (f"tridisperse N=32 seed=8: overlap {over:.3e} is not within 1.5x of {TARGET} after 3 "
                              "rounds of the pressure stage and the finish")
    assert s.kinds() == ["box"] + ["pressure", "finish"] * 3
    # the first two rounds go back to the pressure stage, the last one is refused without saying so
    log = lines(capsys, "tridisperse N=32 seed=8")
    assert [line for line in log if "drifted" in line] == [
        f"finish drifted to overlap {over:.3e}: back to the pressure stage"] * 2
    # below the window by the same factor, likewise
    under = TARGET / (1.5 * (1 + 2.0**-20))
    Stand(monkeypatch, box=[(state(0.1), 3, True)],
          pressure=[(state(TARGET), 4, True, 0.0)] * 4, finish=[(state(under), True)] * 4)
    with pytest.raises(RuntimeError, match="is not within 1.5x"):
        tridisperse(32, 8, overlap=TARGET)


# ---------------------------------------------------------------------------------------------- the ladder
def test_ladder_steps_down_by_tenfold_pressures_from_the_quench_s_virial(monkeypatch, capsys):
    R, L, x0 = draws(32, 9, 2, SECTION_RADII, TRI_COUNTS_32, 0.88)
    s = Stand(monkeypatch, box=[(state(100 * TARGET, 5e-3), 11, True)],
              pressure=[(state(20 * TARGET, 5e-3), 31, True, -0.01), (state(2 * TARGET, 6e-3), 32, True, -0.02),
                        (state(TARGET, 2e-4), 33, True, -0.03)],
              finish=[(state(TARGET, 4e-7), True)])
    tridisperse(32, 9, overlap=TARGET, protocol="ladder", max_steps=999, verbose=True)
    assert s.kinds() == ["box", "pressure", "pressure", "pressure", "finish"]
    sig, r = brute_pairs(x0, R, L)
    P0 = float(np.sum((sig - r) * r)) / (2 * L**2)  # the virial pressure sum f . l / (dim V), k = 1
    p = s.of("pressure")
    # 100x the target: one tenth, 20x: one tenth again, 2x: inside the factor 10, then P *= target / 2 target
    for got, want in zip([c["P"] for c in p], [0.1 * P0, 0.01 * P0, 0.005 * P0]):
        assert got == pytest.approx(want, rel=P_TOL)
    assert [c["tol"] for c in p] == [1e-2, 1e-2, 1e-3]  # the ladder's residual, then the pressure stage's
    assert [c["lam"] for c in p] == [0.0, -0.01, -0.02] and all(c["max_iter"] == 999 for c in p)
    log = lines(capsys, "tridisperse N=32 seed=9")
    assert log[1:3] == [f"ladder at pressure {p[0]['P']:.3e}: 31 iterations, overlap 1.221e-03, residual 5.00e-03",
                        f"ladder at pressure {p[1]['P']:.3e}: 32 iterations, overlap 1.221e-04, residual 6.00e-03"]
    assert log[3].startswith(f"at pressure {p[2]['P']:.3e}: 33 iterations, phi=")


def test_ladder_from_exactly_ten_times_the_target_takes_no_step(monkeypatch):
    R, L, x0 = draws(32, 9, 2, SECTION_RADII, TRI_COUNTS_32, 0.88)
    s = Stand(monkeypatch, box=[(state(10 * TARGET), 11, True)],
              pressure=[(state(TARGET), 33, True, 0.0)], finish=[(state(TARGET), True)])
    tridisperse(32, 9, overlap=TARGET, protocol="ladder", tol=0.05)
    sig, r = brute_pairs(x0, R, L)
    P0 = float(np.sum((sig - r) * r)) / (2 * L**2)
    (p,) = s.of("pressure")
    assert p["P"] == pytest.approx(0.1 * P0, rel=P_TOL) and p["tol"] == 0.05


def test_ladder_residual_is_the_final_one_when_that_is_looser(monkeypatch):
    s = Stand(monkeypatch, box=[(state(100 * TARGET), 11, True)],
              pressure=[(state(2 * TARGET), 31, True, 0.0), (state(TARGET), 33, True, 0.0)],
              finish=[(state(TARGET), True)])
    tridisperse(32, 9, overlap=TARGET, protocol="ladder", tol=0.05)
    assert [c["tol"] for c in s.of("pressure")] == [0.05, 0.05]


def test_a_ladder_step_that_does_not_converge_is_named(monkeypatch):
    Stand(monkeypatch, box=[(state(100 * TARGET), 11, True)], pressure=[(state(20 * TARGET, 0.5), 40, False, 0.0)])
    with pytest.raises(RuntimeError) as err:
        tridisperse(32, 9, overlap=TARGET, protocol="ladder", max_steps=40)
    assert str(err.value) == ("tridisperse N=32 seed=9: the pressure ladder did not converge (residual 5.00e-01 > "
                              "tol 1.0e-06 within 40 iterations)")


# ------------------------------------------------------------------------------------ a fixed packing fraction
def test_fixed_fraction_below_the_quench_decompresses_then_finishes(monkeypatch, capsys):
    R, L, x0 = draws(32, 2, 2, SECTION_RADII, TRI_COUNTS_32, 0.88)
    Lt = math.sqrt(math.pi * float(np.sum(R**2)) / 0.85)
    s = Stand(monkeypatch, box=[(state(0.1, 5e-3), 11, True), (state(0.02, 4e-4, overlap_max=1e-12), 12, True)],
              finish=[(state(0.02, 3e-7, overlap_max=0.05), True)])
    a = tridisperse(32, 2, phi_target=0.85, max_steps=555, verbose=True)
    assert s.kinds() == ["box", "box", "finish"]
    quench, dec = s.of("box")
    fin = s.of("finish")[0]
    assert quench["floor"] == 1e-12 and quench["L"] == pytest.approx(L, rel=EXACT)
    assert dec["L"] == pytest.approx(Lt, rel=EXACT) and np.allclose(dec["x"], x0 * (Lt / L), rtol=EXACT, atol=0)
    assert dec["tol"] == 1e-3 and dec["floor"] == 1e-12 and dec["max_iter"] == 555 and not dec["precondition"]
    assert fin["L"] == pytest.approx(Lt, rel=EXACT) and fin["tol"] == 1e-6 and fin["floor"] == 1e-12
    assert fin["max_iter"] == 555 and fin["newton"] is True
    assert a.cell[0, 0] == pytest.approx(Lt, rel=EXACT)
    assert lines(capsys, "tridisperse N=32 seed=2") == [
        "quench at phi=0.8800: 11 iterations, overlap 1.000e-01, residual 5.00e-03",
        "decompressed to phi=0.8500: 12 iterations, overlap 2.000e-02",
        "  stand-in finish: residual 3.00e-07",
        "final: phi=0.850000 overlap 2.000e-02 residual 3.00e-07 (7 force evaluations, 3 neighbour lists)"]


@pytest.mark.parametrize("phi_target, phi", [(0.9, 0.9), (0.88, 0.88)])
def test_fixed_fraction_at_or_above_the_quench_s_is_quenched_there(monkeypatch, capsys, phi_target, phi):
    R, L, x0 = draws(32, 2, 2, SECTION_RADII, TRI_COUNTS_32, phi)
    s = Stand(monkeypatch, box=[(state(0.1, 5e-3), 11, True)], finish=[(state(0.1, 3e-7), True)])
    a = tridisperse(32, 2, phi_target=phi_target, verbose=True)
    assert s.kinds() == ["box", "finish"]
    assert s.of("box")[0]["L"] == pytest.approx(L, rel=EXACT) and np.array_equal(s.of("box")[0]["x"], x0)
    assert a.cell[0, 0] == pytest.approx(L, rel=EXACT)
    assert lines(capsys, "tridisperse N=32 seed=2")[0] == f"quench at phi={phi:.4f}: 11 iterations, " \
        "overlap 1.000e-01, residual 5.00e-03"


def test_fixed_fraction_where_the_grains_come_apart_is_refused(monkeypatch):
    words = ("phi_target=0.85 is below the jamming point of this packing (tridisperse N=32 seed=2): the relaxed "
             "grains do not touch")
    # after the decompression, the largest overlap below 1e-12
    s = Stand(monkeypatch, box=[(state(0.1), 11, True), (state(0.0, overlap_max=0.5e-12), 12, True)])
    with pytest.raises(ValueError) as err:
        tridisperse(32, 2, phi_target=0.85)
    assert str(err.value) == words and s.kinds() == ["box", "box"]
    # at a fraction above the quench's: the quench's own state is checked
    s = Stand(monkeypatch, box=[(state(0.0, overlap_max=0.0), 11, True)])
    with pytest.raises(ValueError) as err:
        tridisperse(32, 2, phi_target=0.9)
    assert str(err.value) == words.replace("0.85", "0.9") and s.kinds() == ["box"]
    # in the finish
    Stand(monkeypatch, box=[(state(0.1), 11, True), (state(0.02), 12, True)],
          finish=[(state(0.0, overlap_max=0.0), True)])
    with pytest.raises(ValueError) as err:
        tridisperse(32, 2, phi_target=0.85)
    assert str(err.value) == words


def test_a_decompression_that_does_not_converge_is_named(monkeypatch):
    Stand(monkeypatch, box=[(state(0.1), 11, True), (state(0.02, 7e-3), 50, False)])
    with pytest.raises(RuntimeError) as err:
        tridisperse(32, 2, phi_target=0.85, max_steps=50)
    assert str(err.value) == ("tridisperse N=32 seed=2: the decompression did not converge (residual 7.00e-03 > "
                              "tol 1.0e-06 within 50 iterations)")


# ------------------------------------------------------------------------------------------------ spheres
def test_spheres_draws_names_and_passes_every_option_on(monkeypatch, capsys):
    # radii (0.5, 1.0) mm at fractions (0.25, 0.75): 16 and 48 of 64
    R, L, x0 = draws(64, 3, 3, (0.5, 1.0), [16, 48], 0.68)
    s = Stand(monkeypatch, box=[(state(100 * TARGET, 5e-3), 11, True), (state(TARGET, 4e-7), 12, True)],
              pressure=[(state(2 * TARGET, 5e-2), 31, True, 0.0), (state(TARGET, 2e-4), 33, True, 0.01)])
    a = spheres(64, 3, radii=(0.5, 1.0), fractions=(0.25, 0.75), overlap=TARGET, tol=0.04, max_steps=888,
                verbose=True, solver="preconditioned", protocol="ladder", quench_tol=0.3)
    name = "spheres N=64 seed=3 radii=[0.5, 1.0] fractions=[0.25, 0.75]"
    assert a.name == name and np.array_equal(a.radii, R) and a.centres.shape == (64, 3)
    assert s.kinds() == ["box", "pressure", "pressure", "box"]
    quench, fin = s.of("box")
    assert np.allclose(quench["x"], x0, rtol=EXACT, atol=0) and quench["L"] == pytest.approx(L, rel=EXACT)
    assert quench["dim"] == 3
    assert quench["tol"] == 0.3 and quench["max_iter"] == 888
    assert quench["floor"] == pytest.approx(1e-3 * TARGET, rel=EXACT)
    p = s.of("pressure")
    sig, r = brute_pairs(x0, R, L)
    P0 = float(np.sum((sig - r) * r)) / (3 * L**3)
    assert p[0]["P"] == pytest.approx(0.1 * P0, rel=P_TOL) and p[1]["P"] == pytest.approx(0.05 * P0, rel=P_TOL)
    assert [c["tol"] for c in p] == [0.04, 0.04] and p[0]["dim"] == 3
    assert fin["precondition"] is True and fin["tol"] == 0.04 and fin["max_iter"] == 888
    assert fin["L"] == pytest.approx(L * math.exp(0.01), rel=EXACT)
    assert np.allclose(a.cell, np.diag([L * math.exp(0.01)] * 3), rtol=EXACT, atol=0)
    log = lines(capsys, name)
    assert log[0] == "quench at phi=0.6800: 11 iterations, overlap 6.104e-03, residual 5.00e-03"
    assert log[-1] == (f"final: phi={0.68 * math.exp(-3 * 0.01):.6f} overlap 6.104e-05 residual 4.00e-07 "
                       "(5 force evaluations, 2 neighbour lists)")


def test_spheres_of_the_default_sizes_direct_and_at_a_fixed_fraction(monkeypatch, capsys):
    # 64 * (0.52, 0.26, 0.22) = 33.28, 16.64, 14.08: floors 33, 16, 14, the one left to 0.64
    R, L, x0 = draws(64, 4, 3, SECTION_RADII, [33, 17, 14], 0.68)
    s = Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
              finish=[(state(TARGET), True)])
    a = spheres(64, 4, overlap=TARGET)
    assert capsys.readouterr().out == ""  # quiet by default
    assert a.name == "spheres N=64 seed=4" and np.array_equal(a.radii, R)
    assert s.of("box")[0]["tol"] == 1e-2 and s.of("finish")[0]["newton"] is True
    assert s.of("pressure")[0]["P"] == pytest.approx(direct_pressure(x0, R, L, 3, TARGET), rel=P_TOL)
    assert s.of("pressure")[0]["max_iter"] == 200_000 and s.of("finish")[0]["tol"] == 1e-6
    # a fixed fraction below the quench's, 0.66: decompressed to the side of phi L^3 = 4/3 pi sum R^3
    Lt = (4.0 / 3.0 * math.pi * float(np.sum(R**3)) / 0.66) ** (1.0 / 3.0)
    s = Stand(monkeypatch, box=[(state(0.1), 3, True), (state(0.02), 4, True)], finish=[(state(0.02), True)])
    a = spheres(64, 4, phi_target=0.66)
    assert s.kinds() == ["box", "box", "finish"] and s.of("box")[1]["L"] == pytest.approx(Lt, rel=EXACT)
    assert s.of("finish")[0]["floor"] == 1e-12 and a.cell[2, 2] == pytest.approx(Lt, rel=EXACT)


def test_spheres_refuse_a_bad_distribution_by_name(monkeypatch):
    Stand(monkeypatch)
    with pytest.raises(ValueError, match="fractions"):
        spheres(64, 1, radii=(0.5, 1.0), fractions=(0.5, 0.6))
    with pytest.raises(ValueError, match="n_grains must be an integer >= 64, got 63"):
        spheres(63, 1)


# ------------------------------------------------------------------------------ the compiled kernel's order
def test_compiled_kernel_packs_in_cell_order_and_returns_the_drawn_labels(monkeypatch):
    # numba stood in by its plain neighbour list (the direct search lists the quench's contacts): the stand-in
    # minimisers see the grains sorted by cell, the packing comes back in the labels they were drawn with
    monkeypatch.setattr(kernels, "HAVE_NUMBA", True)
    monkeypatch.setitem(kernels.__dict__, "neighbour_list", kernels.SOURCES["neighbour_list"])
    for build, n, seed, dim, radii, counts, phi in ((tridisperse, 32, 5, 2, SECTION_RADII, TRI_COUNTS_32, 0.88),
                                                    (spheres, 64, 4, 3, SECTION_RADII, [33, 17, 14], 0.68)):
        R, L, x0 = draws(n, seed, dim, radii, counts, phi)
        s = Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
                  finish=[(state(TARGET), True)])
        a = build(n, seed, overlap=TARGET, kernel="numba")
        q = s.of("box")[0]
        assert [c["kernel"] for _, c in s.calls] == ["numba"] * 3
        # cells of side >= 2 R_max + 0.3 R_min, numbered along the first axis fastest
        cut = 2 * max(radii) + 0.3 * min(radii)
        m = int(L / cut)
        cell = np.floor(np.mod(x0, L) * (m / L)).astype(int)
        key = sum(cell[:, k] * m**k for k in range(dim))
        order = np.argsort(key, kind="stable")
        assert m >= 2 and not np.array_equal(order, np.arange(n))
        assert np.allclose(q["x"], x0[order], rtol=EXACT, atol=0) and np.array_equal(q["R"], R[order])
        assert np.array_equal(a.radii, R) and np.allclose(a.centres, np.mod(x0, L), rtol=EXACT, atol=0)
        # a fixed fraction below the quench's: the decompression and the finish on the compiled kernel too
        s = Stand(monkeypatch, box=[(state(0.1), 3, True), (state(0.02), 4, True)], finish=[(state(0.02), True)])
        build(n, seed, phi_target=phi - 0.02, kernel="numba")
        assert [c["kernel"] for _, c in s.calls] == ["numba"] * 3


# --------------------------------------------------------------------------------------- refusals' bounds
def test_iteration_limit_and_grain_count_bounds_by_name(monkeypatch):
    check_sphere_options(64, 0, max_steps=10**9)  # the largest limit accepted
    with pytest.raises(ValueError) as err:
        check_sphere_options(64, 0, max_steps=10**9 + 1)
    assert str(err.value) == ("max_steps = 1000000001 is more than the 1,000,000,000 grainmech accepts "
                              "(iterations of each minimisation)")
    with pytest.raises(ValueError) as err:
        check_sphere_options(20_000_001, 0)
    assert str(err.value) == "packing: 2e+07 grains is more than the 2e+07 grainmech builds or reads"
    # a packing needs no identification: a machine too small to identify any assembly still builds one
    from grainmech.runtime.assembly import limits

    monkeypatch.setattr(limits, "machine_memory", lambda: 1)
    assert check_sphere_options(64, 0) is None
    Stand(monkeypatch, box=[(state(0.1), 3, True)], pressure=[(state(TARGET), 4, True, 0.0)],
          finish=[(state(TARGET), True)])
    assert tridisperse(32, 1, overlap=TARGET).centres.shape == (32, 2)


@pytest.mark.parametrize("build, n", [(tridisperse, 32), (spheres, 64)])
def test_every_option_of_the_builders_is_checked_before_any_work(monkeypatch, build, n):
    # stand-ins without answers: an option let through would reach a minimiser and fail otherwise than by name
    Stand(monkeypatch)
    for bad, words in ((dict(max_steps=0), "max_steps must be a positive integer, got 0"),
                       (dict(quench_tol=True), "quench_tol must be None or a residual in (0, 1), got True"),
                       (dict(quench_tol="0.1"), "quench_tol must be None or a residual in (0, 1), got '0.1'"),
                       (dict(protocol="stages"), "protocol must be one of ('direct', 'ladder'), got 'stages'"),
                       (dict(kernel="gpu"), "kernel must be one of ('auto', 'numba', 'numpy'), got 'gpu'"),
                       (dict(solver="fire"), "solver must be one of ('preconditioned', 'lbfgs'), got 'fire'"),
                       (dict(tol=1.0), "tol must be in (0, 1), got 1.0"),
                       (dict(overlap=0.1), "overlap must be in (0, 0.1), got 0.1"),
                       (dict(phi_target=0.5), "phi_target must be a packing fraction in (0.5, 0.99), got 0.5"),
                       (dict(protocol="ladder", phi_target=0.7), "protocol='ladder' searches the pressure of the "
                        "target overlap; with phi_target the packing fraction is fixed and there is no pressure search"),
                       (dict(seed=-1), "seed must be a non-negative integer below 2**63, got -1"),
                       (dict(n_grains=n - 1), f"n_grains must be an integer >= {n}, got {n - 1}")):
        kw = dict(n_grains=n, seed=0)
        kw.update(bad)
        with pytest.raises(ValueError) as err:
            build(kw.pop("n_grains"), kw.pop("seed"), **kw)
        assert str(err.value) == words


def test_cell_order_puts_a_coordinate_rounding_to_the_side_in_the_last_cell():
    from grainmech.runtime.packing.jammed import cell_order

    # box 3, cut 1: cells x + 3 y of side 1.  x = -1e-20 wraps to 3 - 1e-20, which rounds to 3.0 itself: it lies at
    # the far side of the box, in the last cell of its row (2), not in the first cell of the next row (3)
    x = np.array([[0.5, 1.5], [-1e-20, 0.5]])
    assert np.mod(-1e-20, 3.0) == 3.0
    assert cell_order(x, 3.0, 1.0).tolist() == [1, 0]  # cells 3, 2
