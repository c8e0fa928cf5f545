"""Pieces of the density pipeline on cases worked by hand: the exact non-negativity condition of a density with free
parameters (derive/density/checks.py, eq. 17a), read at parameter values on both sides of each boundary, and the
numpy evaluation of xi and of t-free expressions (derive/density/model.py).

By hand: a t-free ``xi = c/(2 pi)`` is ``>= 0`` exactly for ``c >= 0`` and ``(c^2 - 1)/(2 pi)`` for ``|c| >= 1``;
``C exp(B cos k t)`` has the sign of ``C`` (the exponential is positive), so ``c exp(..)`` needs ``c >= 0``,
``c^2 exp(..)``, ``|c| exp(..)``, ``exp(c) exp(..)`` and ``I_0(k)^-1 exp(..)`` none (each factor is ``>= 0``:
``I_0(x) = sum (x/2)^(2j) / j!^2 > 0`` for real x), ``c^3 exp(..)`` and ``sqrt(c)^3 exp(..)`` need ``c >= 0``,
``I_1(c) exp(..)`` has the sign of ``I_1(c)`` (odd in c), ``log(c)^2`` is real only for ``c > 0``; a single
harmonic ``(A + a cos 2t)/(2 pi)`` has the minimum ``(A - |a|)/(2 pi)``, so ``(c + cos 2t)/(2 pi) >= 0`` exactly
for ``c >= 1``, ``(c + 2 cos 2t)/(2 pi)`` for ``c >= 2`` and ``c cos t`` only for ``c = 0``.  Two harmonics, a sum of a constant and a von Mises factor, or a polynomial times a von Mises
factor are not decided (None).
"""

import math
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp

from grainmech.derive import density as D
from grainmech.derive.density.model import evaluate

P = D.parse_density
a, c, k = (sp.Symbol(n, real=True) for n in "ack")


def _raises(fn, *args, **kw):
    with pytest.raises(ValueError) as err:
        fn(*args, **kw)
    return err.value.args[0]


def _at(cond, **values):
    """The condition at parameter values, as a Python bool (sympy decides a relational of numbers)."""
    return bool(cond.subs({sp.Symbol(n, real=True): v for n, v in values.items()}))


POINTS = (-3, -2, -1, -0.5, 0, 0.5, 1, 1.7, 2, 3, 6.5)


def _is(cond, rule):
    """``cond`` is a condition on c alone (solved for it) that holds exactly where ``rule(c)`` does."""
    assert cond.free_symbols == {c}, cond
    # solved: every relation compares c itself with a number (not c^2 - 1 >= 0, say)
    for rel in cond.atoms(sp.core.relational.Relational):
        assert c in rel.args and all(x == c or x.is_number for x in rel.args), cond
    assert [_at(cond, c=v) for v in POINTS] == [bool(rule(v)) for v in POINTS], cond


def test_a_density_free_of_t_is_solved_for_its_one_parameter():
    assert D.nonnegativity_condition(P("1/(2*pi)")) is sp.true
    assert D.nonnegativity_condition(P("-1/(2*pi)")) is sp.false
    cond = D.nonnegativity_condition(P("c/(2*pi)"))
    _is(cond, lambda v: v >= 0)
    assert isinstance(cond, sp.Rel) and set(cond.args) == {sp.Integer(0), c}   # solved for c: not c/(2 pi) >= 0
    _is(D.nonnegativity_condition(P("(c**2 - 1)/(2*pi)")), lambda v: abs(v) >= 1)
    # two parameters: left as the inequality, not solved
    assert D.nonnegativity_condition(P("a*c/(2*pi)")) == sp.Ge(a * c / (2 * sp.pi), 0)


def test_a_von_mises_factor_has_the_sign_of_its_coefficient():
    _is(D.nonnegativity_condition(P("c*exp(k*cos(2*t))")), lambda v: v >= 0)
    for text in ("c**2*exp(k*cos(2*t))", "abs(c)*exp(k*cos(2*t))", "exp(c)*exp(k*cos(2*t))",
                 "exp(k*cos(2*t))/besseli(0,k)", "besseli(0,c)*exp(k*cos(2*t))", "sin(c)**2*exp(k*cos(t))"):
        assert D.nonnegativity_condition(P(text)) is sp.true, text
    for text in ("c**3*exp(k*cos(2*t))", "sqrt(c)**3*exp(k*cos(2*t))", "besseli(0,c)*c*exp(k*cos(2*t))",
                 "abs(a)*c*exp(k*cos(2*t))"):
        # the factors known >= 0 (|a|, I_0(c)) are dropped, so the rest is solved for its one parameter
        _is(D.nonnegativity_condition(P(text)), lambda v: v >= 0)
    _is(D.nonnegativity_condition(P("(c-1)*(c-3)*exp(k*cos(2*t))")), lambda v: v <= 1 or v >= 3)
    # I_1(c) is not known >= 0: its sign is the condition
    assert D.nonnegativity_condition(P("besseli(1,c)*exp(k*cos(2*t))")) == sp.Ge(sp.besseli(1, c), 0)
    # exp(sqrt(c)) and log(c)^2 are >= 0 only where sqrt(c) and log(c) are real
    _is(D.nonnegativity_condition(P("exp(sqrt(c))*exp(k*cos(2*t))")), lambda v: v >= 0)
    _is(D.nonnegativity_condition(P("log(c)**2*exp(k*cos(2*t))")), lambda v: v > 0)


def test_one_harmonic_needs_its_constant_at_least_its_amplitude():
    _is(D.nonnegativity_condition(P("(c + cos(2*t))/(2*pi)")), lambda v: v >= 1)
    # amplitude 2: c >= 2 (c^2 >= 4, not c^3 >= 4); without the 1/(2 pi) the coefficient of z^2 is exactly 1
    _is(D.nonnegativity_condition(P("(c + 2*cos(2*t))/(2*pi)")), lambda v: v >= 2)
    _is(D.nonnegativity_condition(P("c + 2*cos(2*t)")), lambda v: v >= 2)
    # no constant term: c cos t >= 0 for every t only at c = 0
    _is(D.nonnegativity_condition(P("c*cos(t)")), lambda v: v == 0)
    _is(D.nonnegativity_condition(P("c*(sin(t)**2 + cos(t)**2)/(2*pi)")), lambda v: v >= 0)   # harmonics cancel


def test_undecided_shapes_give_none():
    for text in ("(1 + c*cos(t) + c*cos(2*t))/(2*pi)", "c + exp(k*cos(t))", "(1 + cos(t))*exp(k*cos(t))",
                 "exp(c*sin(t)**3)"):
        assert D.nonnegativity_condition(P(text)) is None, text


# -- the numpy evaluation of xi and of t-free expressions (derive/density/model.py) --------------------------------
# By hand: 1/(2 pi) = 0.15915494309189535; (1 + e cos t)/(2 pi) at e = 1/2, t = 0 is 1.5/(2 pi); I_0(k) e^-k at
# k = 1e4 is 1/sqrt(2 pi 1e4) (1 + 1/(8e4) + ...) = 0.0039894726746...; a - b at a = 3, b = 1 is 2.


def test_xi_in_numpy_names_its_parameters_and_keeps_the_shape_of_t():
    f = P("(1 + e*cos(t))/(2*pi)").numpy_function()
    out = f(np.array([[0.0, math.pi]]), e=0.5)
    assert out.shape == (1, 2) and out.dtype == float
    np.testing.assert_allclose(out, [[1.5 / (2 * math.pi), 0.5 / (2 * math.pi)]], rtol=1e-15)
    # a list of angles (one an exact fraction), an integer value: read as floats
    np.testing.assert_allclose(f([0.0, Fraction(1, 2)], e=1), [2 / (2 * math.pi), (1 + math.cos(0.5)) / (2 * math.pi)],
                               rtol=1e-15)
    assert _raises(f, np.zeros(2)) == "xi takes the parameters ['e']: missing ['e'], unknown []"
    assert _raises(f, np.zeros(2), e=0.5, f=1) == "xi takes the parameters ['e']: missing [], unknown ['f']"
    # a constant xi is broadcast to the angles' shape (lambdify returns one number), as a copy that may be written
    g = P("1/(2*pi)").numpy_function()
    out = g(np.zeros((2, 3)))
    assert out.shape == (2, 3) and np.all(out == 1 / (2 * math.pi))
    out[0, 0] = 5.0
    assert g(np.zeros(1))[0] == 1 / (2 * math.pi)
    # a large concentration does not overflow: exp(k cos 2t)/(2 pi I_0(k)) at t = 0 is e^k / (2 pi I_0(k)) =
    # 1 / (2 pi ive(0, k)) = sqrt(2 pi k) / (2 pi) (1 - 1/(8k) + ...) at k = 1e4: 15.91549 ... * 2.5066 = 39.8937
    vm = P("exp(k*cos(2*t))/(2*pi*besseli(0,k))").numpy_function()
    val = vm(np.array([0.0, math.pi / 2]), k=1e4)
    assert val[0] == pytest.approx(math.sqrt(2 * math.pi * 1e4) / (2 * math.pi) / (1 + 1 / 8e4 + 9 / (2 * 6.4e9)),
                                   rel=1e-12)    # I_0 e^-k ~ (1 + 1/(8k) + 9/(2 (8k)^2)) / sqrt(2 pi k), next 1e-14
    assert val[1] == 0.0                          # e^-2k underflows to 0, no NaN


def test_a_t_free_expression_at_parameter_values():
    a, b, k = (sp.Symbol(n, real=True) for n in "abk")
    assert evaluate(a - b, {"a": 3.0, "b": 1.0}) == 2.0     # arguments by name (sorted), not by position
    assert evaluate(b - a, {"b": 1.0, "a": 3.0}) == -2.0
    assert evaluate(sp.Integer(7) / 2, {}) == 3.5
    # I_0(k) e^-k at k = 1e4 (DLMF 10.40.1: (1 + 1/(8k) + 9/(2 (8k)^2)) / sqrt(2 pi k), next term 1e-14 relative)
    assert evaluate(sp.besseli(0, k) * sp.exp(-k), {"k": 1e4}) == pytest.approx(
        (1 + 1 / 8e4 + 9 / (2 * 6.4e9)) / math.sqrt(2 * math.pi * 1e4), rel=1e-12)
    assert _raises(evaluate, sp.sqrt(a), {"a": -1.0}) == "sqrt(a) is not a finite real number for {'a': -1.0}"
    assert _raises(evaluate, sp.log(a), {"a": 0.0}) == "log(a) is not a finite real number for {'a': 0.0}"
    # a pole at the value given: refused in words (Python floats would raise ZeroDivisionError)
    assert _raises(evaluate, 1 / a, {"a": 0.0}) == "1/a is not a finite real number for {'a': 0.0}"
    d = P("(1 + cos(2*t)/e)/(2*pi)")
    assert _raises(d.harmonics_numeric, {"e": 0}) == "1/e is not a finite real number for {'e': 0.0}"
    np.testing.assert_allclose(d.harmonics_numeric({"e": 0.5})[0], [1, 0, 2, 0, 0, 0, 0], rtol=0, atol=1e-15)


# -- the sampled non-negativity check's refinement (derive/density/checks.py) ---------------------------------------
# By hand: 1 + cos(t - 1)/2 has its valley 0.5 at t = 1 + pi = 4.14 and rises through 0.92 at t = 5.55; a Gaussian
# of depth 0.2 and width 0.2 at 5.6 makes a shallow local minimum (0.74 at the sample t_56 = 5.498 of 64), far above
# the valley; a Gaussian of depth 2 and width 0.003 at t = 5.55 lies between the samples t_56 and t_57 = 5.596
# (each more than 15 widths away, where it is below 1e-90), so no sample sees it.  At 5.55 xi = 1 + cos(4.55)/2 -
# 0.2 exp(-(0.05/0.2)^2) - 2 = 0.91916 - 0.18788 - 2 = -1.26872.

HIDDEN = "1 + 0.5*cos(t - 1) - 0.2*exp(-((t - 5.6)/0.2)**2) - 2*exp(-((t - 5.55)/0.003)**2)"


def test_a_dip_between_samples_next_to_a_shallow_local_minimum_is_found():
    # every sampled local minimum is refined, not only the lowest samples (the valley's 21 samples below 0.74 would
    # crowd out the shallow one) nor the first minimum in t: the refinement within one spacing of t_56 finds the dip
    text = _raises(D.check_nonnegative, P(HIDDEN), n_samples=64)
    assert text == (f"xi = {HIDDEN!r} is negative at t = 5.550000 rad (317.992 deg): xi = -1.26872; a density of "
                    "contact directions must be >= 0 (eq. 17a)")
    # the sampled minimum alone is 0.5: the same density sampled without the dip is nonnegative
    assert D.check_nonnegative(P(HIDDEN.rsplit(" - 2*exp", 1)[0]), n_samples=64) is None


def test_a_dip_just_before_a_full_turn_is_reported_in_0_to_2_pi():
    # 1 - cos(t)/2 has its one sampled minimum at t_0 = 0; a dip of depth 2 at t = -0.02 (written periodic, with
    # sin((t + 0.02)/2), width 0.003) lies between t_63 = -0.098 and t_0: the refinement about t_0 finds it at a
    # negative angle, reported as 2 pi - 0.02 = 6.263185 rad (358.854 deg); xi there is 1 - cos(0.02)/2 - 2 =
    # -1.4999 (1 - 0.49990 - 2)
    text = "1 - 0.5*cos(t) - 2*exp(-(sin((t + 0.02)/2)/0.0015)**2)"
    assert _raises(D.check_nonnegative, P(text), n_samples=64) == (
        f"xi = {text!r} is negative at t = 6.263185 rad (358.854 deg): xi = -1.4999; a density of contact directions "
        "must be >= 0 (eq. 17a)")


# -- a pole on the circle (derive/density/checks.py) ------------------------------------------------------------------
# By hand: tan^2 t is infinite at pi/2 and 3 pi/2, 1/sin t at 0, pi and 2 pi, 1/(1 + cos t) at pi, |1/(t - 1)| at 1;
# sqrt(cos t) is not real where cos t < 0, on (pi/2, 3 pi/2); (1 + cos t)/(2 pi) and 1/(2 + cos t) are finite.


def test_a_density_infinite_or_undefined_somewhere_on_the_circle_is_refused_with_the_angles():
    for text, where in (("tan(t)**2", "{pi/2, 3*pi/2}"), ("1/sin(t)", "{0, pi, 2*pi}"), ("1/(1+cos(t))", "{pi}"),
                        ("abs(1/(t-1))", "{1}")):
        assert _raises(D.check_integrable, P(text)) == (
            f"xi = {text!r} is not integrable on the circle: it is infinite or undefined at t in {where} (a density "
            "of eq. 17a is finite at every angle)")
    assert "Interval.open(pi/2, 3*pi/2)" in _raises(D.check_integrable, P("sqrt(cos(t))"))


def test_a_finite_or_undecided_density_passes_the_pole_check():
    # finite everywhere; a parameter in the denominator (1/(2 + a cos t) has poles only for |a| >= 2): not decided
    for text in ("(1+cos(t))/(2*pi)", "1/(2+cos(t))", "1/(2+a*cos(t))", "exp(k*cos(2*t))/(2*pi*besseli(0,k))"):
        assert D.check_integrable(P(text)) is None, text
    # the zeros of cos t - t/10 (one near t = 1.43) have no closed form: sympy leaves them as a set of conditions,
    # which is not decided, so the check passes and the sampled checks remain (the docstring's rule)
    assert D.check_integrable(P("1/(cos(t) - t/10)")) is None


# -- the exact reduction's arguments and products (derive/density/reduce.py) -----------------------------------------
# By hand: cos(2t + 1) = cos 1 cos 2t - sin 1 sin 2t, so (1 + cos(2t + 1))/(2 pi) has a_2 = cos 1, b_2 = -sin 1;
# sin(-3t) = -sin 3t: b_3 = -1; cos(2(t - a)) has a_2 = cos 2a, b_2 = sin 2a.  Jacobi-Anger, exp(cos x) = I_0(1) +
# 2 sum I_n(1) cos(n x): exp(cos(-2t + 1)) = exp(cos(2t - 1)) has a_2 = 2 pi 2 I_1(1) cos 1 and b_2 = 4 pi I_1(1) sin 1;
# exp(cos 2t) exp(2 cos 2t) = exp(3 cos 2t) has A0 = 2 pi I_0(3), a_2 = 4 pi I_1(3).  cos(t/2), cos(t^2) are no
# harmonics.


def test_the_arguments_of_the_trigonometric_functions_are_integer_multiples_of_t_plus_a_phase():
    e1 = sp.Symbol("a", real=True)
    for text, want in (("(1 + cos(2*t + 1))/(2*pi)", {"a2": sp.cos(1), "b2": -sp.sin(1)}),
                       ("(1 + sin(-3*t))/(2*pi)", {"b3": -1}),
                       ("(1 + cos(2*(t - a)))/(2*pi)", {"a2": sp.cos(2 * e1), "b2": sp.sin(2 * e1)}),
                       ("exp(cos(-2*t+1))", {"a2": 4 * sp.pi * sp.cos(1) * sp.besseli(1, 1),
                                             "b2": 4 * sp.pi * sp.sin(1) * sp.besseli(1, 1)})):
        h = P(text).harmonics(order=3)
        assert h.method == "exact", text
        got = {str(s): v for s, v in h.coeffs.items() if v != 0}
        assert set(got) == set(want) and all(sp.simplify(got[n] - want[n]) == 0 for n in want), (text, got)
    for text in ("(1 + cos(t/2))/(2*pi)", "(2 + cos(t**2))/(2*pi)", "exp(cos(t/3))"):
        assert P(text).harmonics(order=2).method == "numeric", text


def test_a_product_of_von_mises_factors_with_one_argument_adds_their_concentrations():
    from grainmech.derive.density.reduce import exact_harmonics
    from grainmech.derive.density.symbols import t as T

    # sympy merges exp(a) exp(b) in a text, so the product is built unevaluated: exp(cos 2t) exp(3 cos 2t) =
    # exp(4 cos 2t) has A0 = 2 pi I_0(4), a_2 = 4 pi I_1(4) and no odd harmonic (the concentration 3 differs from
    # the multiple 2 of t, so adding the multiple instead gives I(3))
    A0, coeffs, _ = exact_harmonics(sp.Mul(sp.exp(sp.cos(2 * T)), sp.exp(3 * sp.cos(2 * T)), evaluate=False), 2)
    assert sp.simplify(A0 - 2 * sp.pi * sp.besseli(0, 4)) == 0
    assert {str(s): sp.simplify(v) for s, v in coeffs.items()} == {"a1": 0, "b1": 0, "a2": 4 * sp.pi * sp.besseli(1, 4),
                                                                 "b2": 0}
    # a von Mises factor first, a polynomial after it: exp(cos t) cos t has A0 = int exp(cos t) cos t dt = 2 pi I_1(1)
    A0, _, _ = exact_harmonics(sp.Mul(sp.exp(sp.cos(T)), sp.cos(T), evaluate=False), 1)
    assert sp.simplify(A0 - 2 * sp.pi * sp.besseli(1, 1)) == 0
    # factors of different arguments (cos t and cos 2t) are not reduced: the numeric path takes them
    assert exact_harmonics(sp.Mul(sp.exp(sp.cos(T)), sp.exp(2 * sp.cos(2 * T)), evaluate=False), 2) is None
    h = P("((1+cos(t))*exp(cos(2*t)))**2*((1+sin(t))*exp(cos(t)))**2").harmonics(order=2)
    assert h.method == "numeric"


def test_a_parameter_named_ive_and_concentrations_past_scipys_range():
    # a parameter may be named like the scaled Bessel function the numpy code calls: xi = ive exp(k cos 2t) /
    # (2 pi I_0(k)) has a_2 = 2 ive I_1(k)/I_0(k) (Jacobi-Anger) and xi(0) = ive e^k / (2 pi I_0(k)); at ive = 1,
    # k = 2: a_2 = 2 I_1(2)/I_0(2) = 1.39554931593, xi(0) = 0.51588541202 (mpmath); 1e-10 covers the 11 digits
    d = P("ive*exp(k*cos(2*t))/(2*pi*besseli(0,k))")
    a, b, _ = d.harmonics_numeric({"ive": 1.0, "k": 2.0})
    assert a[2] == pytest.approx(1.39554931593, rel=1e-10) and b[2] == 0.0
    assert d.numpy_function()(np.array([0.0]), ive=1.0, k=2.0)[0] == pytest.approx(0.51588541202, rel=1e-10)
    # k = 1e10, where scipy's ive is NaN: the module's expansion, I_0(k) e^-k = (1 + 1/(8k)) / sqrt(2 pi k)
    k = sp.Symbol("k", real=True)
    assert evaluate(sp.besseli(0, k) * sp.exp(-k), {"k": 1e10}) == pytest.approx(
        (1 + 1 / 8e10) / math.sqrt(2 * math.pi * 1e10), rel=1e-14)
    vm = P("exp(k*cos(2*t))/(2*pi*besseli(0,k))").numpy_function()
    assert vm(np.array([0.0]), k=1e10)[0] == pytest.approx(math.sqrt(2 * math.pi * 1e10) / (2 * math.pi), rel=1e-10)
