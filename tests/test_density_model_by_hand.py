"""A density's constructors and parameter checks (derive/density/model.py) on cases worked by hand: the
Fourier constructor's words and source, the isotropic density's source, the refusals of parameter values,
the words of a density without exact harmonics, and the numbers of an exact density at parameter values.

By hand: ``b_2 = 2 int_0^{2 pi} (1 + e sin 2t)/(2 pi) sin 2t dt = e`` and every other harmonic of it up to
order 2 vanishes, ``A0 = 1``; exact harmonics carry the error bound 0.
"""

import math
import re

import pytest
import sympy as sp

from grainmech.derive import density as D
from grainmech.derive.density.model import check_values

P = D.parse_density


def _raises(fn, *args, **kw):
    with pytest.raises(ValueError) as err:
        fn(*args, **kw)
    return err.value.args[0]


def test_the_fourier_constructor_names_its_source_and_refuses_in_words():
    assert D.fourier({"b3": -0.25, "a2": 0.5}).source == "fourier(a2=0.5, b3=-0.25)"
    assert _raises(D.fourier, {"c2": 0.5}) == ("unknown Fourier coefficient 'c2': expected a1, b1, a2, b2, ... "
                                               "(a_m cos mt, b_m sin mt)")
    assert _raises(D.fourier, {"a2": "x"}) == "Fourier coefficient 'a2' must be a real number, got 'x'"
    assert _raises(D.fourier, {"a2": float("inf")}) == "Fourier coefficient 'a2' must be finite, got inf"
    assert D.isotropic().source == "isotropic"


def test_parameter_values_are_checked_by_name():
    e = P("(1+e*cos(t))/(2*pi)")
    assert check_values(e, {"e": 0.5}) == {"e": 0.5}
    assert _raises(check_values, e, {"e": 0.5, "f": 1, "g": 2}) == (
        "unknown parameter(s) 'f', 'g' for xi = '(1+e*cos(t))/(2*pi)'; its parameters are ['e']")
    assert _raises(check_values, P("1/(2*pi)"), {"f": 1}) == (
        "unknown parameter(s) 'f' for xi = '1/(2*pi)'; its parameters are none")
    assert _raises(check_values, P("(1+a*e*cos(t))/(2*pi)"), {}) == (
        "missing value(s) for parameter(s) 'a', 'e' of xi = '(1+a*e*cos(t))/(2*pi)'")
    assert _raises(check_values, e, {"e": "x"}) == "parameter 'e' must be a number, got 'x'"


def test_a_density_with_parameters_and_no_exact_harmonics_says_what_to_do():
    assert _raises(P("exp(e*cos(t)**3)").harmonics) == (
        "xi = 'exp(e*cos(t)**3)' has free parameters (e) and is neither a trigonometric polynomial nor of von Mises "
        "type C*exp(B*cos(k*t + c)), so it has no exact harmonics; give the parameters values and use "
        "harmonics_numeric(values)")


def test_exact_harmonics_at_parameter_values():
    a, b, err = P("(1+e*sin(2*t))/(2*pi)").harmonics_numeric({"e": 0.5}, order=2)
    assert a.tolist() == [1.0, 0.0, 0.0] and b.tolist() == [0.0, 0.0, 0.5] and err == 0.0


def test_odd_harmonics_are_named_exact_or_numeric_and_round_off_is_not_one():
    h = P("(1 + 0.5*cos(t) + 0.25*sin(3*t) + 0.1*cos(5*t))/(2*pi)").harmonics()
    assert h.method == "exact"
    assert h.notes == ["odd harmonics a1, b3, a5 are present in xi; they do not contribute to (29)-(31)"]
    # 1/(2 + cos 2t) is even under t -> t + pi: its odd harmonics vanish, numerically up to round-off, which
    # is not reported; 1/(2 + cos t) has a_1, a_3, a_5 of 2 (2 - sqrt 3)^m / sqrt 3 in the unit of A0 = 1
    assert not any("odd" in n for n in P("sqrt(3)/(2*pi*(2+cos(2*t)))").harmonics().notes)
    notes = P("sqrt(3)/(2*pi*(2+cos(t)))").harmonics().notes
    assert notes[1] == "odd harmonics a1, a3, a5 are present in xi; they do not contribute to (29)-(31)"


def test_harmonics_notes_and_numeric_harmonics_by_hand():
    assert P("(1 + a2*cos(2*t))/(2*pi)").harmonics().notes == [
        "parameter(s) a2 have the names of harmonic symbols: substitute these harmonics simultaneously "
        "(subs(..., simultaneous=True) or xreplace)"]
    text = _raises(P("(1+a*e*cos(t))**64*(1+cos(3*t))**64*(1+sin(5*t))**64").harmonics)
    assert text.startswith("xi = '(1+a*e*cos(t))**64*(1+cos(3*t))**64*(1+sin(5*t))**64' has free parameters (a, e) "
                           "and is too large to reduce exactly (more than ")
    assert text.endswith("; give the parameters values and use harmonics_numeric(values)")
    # 1/(2 + sin t): A0 = 2 pi / sqrt 3, b_1 = 2 int sin t/(2 + sin t) dt = 4 pi (1 - 2/sqrt 3)
    h = P("1/(2+sin(t))").harmonics()
    assert h.method == "numeric"
    assert sorted(map(str, h.coeffs)) == ["a1", "a2", "a3", "a4", "a5", "a6", "b1", "b2", "b3", "b4", "b5", "b6"]
    assert float(h.A0) == pytest.approx(2 * math.pi / math.sqrt(3), rel=1e-13)
    assert float({str(k): v for k, v in h.coeffs.items()}["b1"]) == pytest.approx(4 * math.pi * (1 - 2 / math.sqrt(3)),
                                                                                   rel=1e-12)
    assert re.fullmatch(r"no closed form: trapezoid rule, \|error\| <= \S+ \(difference of the N and N/2 point "
                        r"estimates\)", h.notes[0])


def test_a_density_built_directly_is_checked_in_words():
    # what Density itself refuses (the parser refuses the same earlier, in its own words): a non-sympy expression,
    # an unknown kind, parameters other than the free symbols, the imaginary unit, and each infinity
    a = sp.Symbol("a", real=True)

    def refusal(expr, params=(), kind="expression"):
        return _raises(D.Density, expr=expr, params=params, source="s", kind=kind)

    assert refusal("x") == "Density.expr must be a sympy expression, got str"
    assert refusal(D.t, kind="other") == "Density.kind must be isotropic, fourier or expression, got 'other'"
    assert refusal(a * D.t) == "Density.params () differ from the free symbols (a,) of xi"
    assert refusal(sp.I * D.t) == "xi = I*t is not real: it contains the imaginary unit"
    for expr, shown in ((sp.zoo * D.t, "zoo*t"), (sp.nan, "nan"), (sp.oo * D.t, "oo*t"), (-sp.oo * D.t, "-oo*t")):
        assert refusal(expr) == f"xi = {shown} is not finite (a division by zero?)"
    assert D.Density(expr=a * D.t, params=(a,), source="s", kind="expression").params == (a,)
