"""A user's density for ``grainmech derive --xi`` (derive/user_density.py) on cases worked by hand: how its
harmonics are obtained (exact, numeric, trapezoid), the notes and refusals in their exact words, the
normalisation, the parameter names a generated module reserves, the metadata of ``--json`` and the module spec.

By hand: ``xi = (1 + e cos 2t)/(2 pi)`` has ``A0 = 1``, ``a_2 = 2 int xi cos 2t dt = e`` and no other harmonic,
and ``xi >= 0`` for every t exactly when ``|e| <= 1`` (its minimum is ``(1 - |e|)/(2 pi)``);
``(1 + (2 + e^2) cos 2t)/(2 pi)`` is negative at ``t = pi/2`` for every e (``1 - 2 - e^2 < 0``);
``(2 + sin(e) cos 2t)/(4 pi) >= (2 - 1)/(4 pi) > 0`` for every e; ``exp(a sin^3 t)`` is neither a
trigonometric polynomial nor of von Mises type.  ``int_0^{2 pi} dt/(2 + cos t) = 2 pi / sqrt 3``
and ``int_0^{2 pi} cos(m t)/(2 + cos t) dt = (2 pi / sqrt 3) r^m`` with ``r = sqrt 3 - 2`` (the standard
integral ``2 pi / sqrt(a^2 - b^2) ((sqrt(a^2 - b^2) - a)/b)^m``), so the normalised ``xi = (sqrt 3 / 2 pi)/(2 +
cos t)`` has ``a_m = 2 r^m`` and ``sin`` harmonics 0.  The von Mises density ``exp(k cos 2t)/(2 pi I_0(k))`` has
``a_{2j} = 2 I_j(k)/I_0(k)`` (Jacobi-Anger).
"""

import math

import pytest
import sympy as sp

from grainmech.derive import user_density as U
from grainmech.derive.codegen import FOURIER_SYMBOLS, N_TRAPEZOID, RESERVED_NAMES, fourier_forms

a2, b2, a4, b4, a6, b6 = FOURIER_SYMBOLS
e = sp.Symbol("e", real=True)
t = sp.Symbol("t", real=True)
R = math.sqrt(3) - 2


def _raises(fn, *args, **kw):
    with pytest.raises(ValueError) as err:
        fn(*args, **kw)
    return err.value.args[0]


def test_the_harmonic_symbols_are_the_even_ones_up_to_6_and_the_trapezoid_has_256_points():
    # the order the spec's values and expressions follow, and the grid the words below quote
    assert [str(s) for s in FOURIER_SYMBOLS] == ["a2", "b2", "a4", "b4", "a6", "b6"]
    assert N_TRAPEZOID == 256


def test_an_exact_density_without_parameters():
    notes = []
    u = U.analyse_density("(1 + cos(2*t))/(2*pi)", report=notes.append)
    assert (u.text, u.params, u.method, u.normalize, u.notes) == ("(1 + cos(2*t))/(2*pi)", (), "exact", False, ())
    assert notes == []
    assert u.harmonics.method == "exact" and u.harmonics.coeffs[a2] == 1 and u.harmonics.coeffs[b2] == 0
    assert sp.simplify(u.density.expr - (1 + sp.cos(2 * t)) / (2 * sp.pi)) == 0


def test_an_exact_density_with_a_parameter_reports_where_it_is_nonnegative():
    notes = []
    u = U.analyse_density("(1 + e*cos(2*t))/(2*pi)", report=notes.append)
    assert (u.params, u.method) == (("e",), "exact")
    assert u.harmonics.coeffs[a2] == e and u.harmonics.coeffs[a4] == 0
    assert u.notes == ("xi >= 0 (eq. 17a) only where |e| <= 1; the module does not check this",)
    assert notes == list(u.notes)
    # >= 0 for every e: no note; negative for every e: refused
    assert U.analyse_density("(2 + sin(e)*cos(2*t))/(4*pi)").notes == ()
    assert _raises(U.analyse_density, "(1 + (2 + e**2)*cos(2*t))/(2*pi)") == (
        "xi = '(1 + (2 + e**2)*cos(2*t))/(2*pi)' is negative at some angle for every value of (e) (eq. 17a)")
    assert _raises(U.analyse_density, "(1 + (2 + e**2 + f**2)*cos(2*t))/(2*pi)") == (
        "xi = '(1 + (2 + e**2 + f**2)*cos(2*t))/(2*pi)' is negative at some angle for every value of (e, f) (eq. 17a)")
    # a cubic in cos t: sympy's rule for one harmonic does not apply, so the sign is not decided
    u = U.analyse_density("(1 + a*e*cos(t)**3)/(2*pi)")
    assert u.params == ("a", "e")
    assert u.notes == ("odd harmonics a1, a3 are present in xi; they do not contribute to (29)-(31)",
                       "xi >= 0 could not be decided for all parameter values; the module does not check it")


def test_normalisation_is_checked_or_done():
    assert _raises(U.analyse_density, "(1 + e*cos(2*t))") == (
        "xi = '(1 + e*cos(2*t))' is not normalised: int_0^2pi xi dt = 6.28318530718, not 1 within 1e-10 (eq. 17a); "
        "rescale it with --normalize (grainmech.derive.density.normalized)")
    u = U.analyse_density("(1 + e*cos(2*t))", normalize=True)
    assert u.normalize is True
    assert sp.simplify(u.density.expr - (1 + e * sp.cos(2 * t)) / (2 * sp.pi)) == 0
    assert u.harmonics.coeffs[a2] == e                    # the harmonics of the normalised density
    assert u.notes == ("normalised: xi = (e*cos(2*t) + 1)/(2*pi)",
                       "xi >= 0 (eq. 17a) only where |e| <= 1; the module does not check this")


def test_a_numeric_density_bakes_trapezoid_harmonics_with_their_bound():
    u = U.analyse_density("1/(2+cos(t))", normalize=True)
    assert u.method == "numeric" and u.params == ()
    # the normalising constant sqrt 3 / (2 pi) = 0.275664447710896...
    assert u.notes[0] == "normalised: xi = 0.275664447710896/(cos(t) + 2)"
    bound = u.harmonics.error_bound
    assert 0 <= bound <= 1e-13
    assert u.notes[1] == ("no closed-form harmonics: a2..b6 computed by the trapezoid rule and baked in, "
                          f"|error| <= {bound:.2e}")
    assert u.notes[2:] == ("odd harmonics a1, a3, a5 are present in xi; they do not contribute to (29)-(31)",)
    for m, (a, b) in ((2, (a2, b2)), (4, (a4, b4)), (6, (a6, b6))):
        # the trapezoid rule converges geometrically (ratio |r| = 0.27 per point): round-off of a few eps remains
        assert float(u.harmonics.coeffs[a]) == pytest.approx(2 * R**m, abs=1e-14)
        assert float(u.harmonics.coeffs[b]) == pytest.approx(0.0, abs=1e-14)
    # a numeric density that is negative somewhere is refused at the angle of its minimum: 1/(2 + cos(t - 1))
    # lies between 1/3 (at t = 1) and 1, so minus 1/2 it is negative about t = 1; its integral is
    # 2 pi / sqrt 3 - pi, so the normalised value there is (1/3 - 1/2) / (2 pi / sqrt 3 - pi) = -0.342931
    assert _raises(U.analyse_density, "(1/(2+cos(t-1)) - 0.5)/(2*pi)", normalize=True) == (
        "xi = 'normalized((1/(2+cos(t-1)) - 0.5)/(2*pi); {})' is negative at t = 1.000000 rad (57.296 deg): "
        "xi = -0.342931; a density of contact directions must be >= 0 (eq. 17a)")


def test_a_density_with_parameters_and_no_closed_form_is_left_to_the_trapezoid_rule_at_call_time():
    for normalize, how in ((False, "checking int xi dt = 1 there"), (True, "normalising xi there")):
        u = U.analyse_density("exp(a*sin(t)**3)/(2*pi)", normalize=normalize)
        assert (u.method, u.harmonics, u.params) == ("trapezoid", None, ("a",))
        assert u.notes == (
            "xi has free parameters (a) and no closed-form harmonics: the module evaluates xi with numpy and "
            f"computes a2..b6 by the 256-point trapezoid rule at call time, {how}",
            "xi >= 0 could not be decided for all parameter values; the module checks it at its quadrature points")
        assert u.density.expr == sp.exp(sp.Symbol("a", real=True) * sp.sin(t) ** 3) / (2 * sp.pi)
    assert U.analyse_density("exp(a*b*sin(t)**3)/(2*pi)").notes[0].startswith(
        "xi has free parameters (a, b) and no closed-form harmonics")


def test_reserved_parameter_names_are_refused_in_words():
    names = sorted(RESERVED_NAMES)
    for name in ("np", "a2", "k_n", "sum", "max"):        # generated names, harmonic symbols, Python builtins
        text = f"(1 + {name}*cos(2*t))/(2*pi)"
        assert _raises(U.analyse_density, text) == (
            f"xi = {text!r}: parameter name {name!r} is reserved in generated modules (it clashes with {names} or "
            "a Python builtin); rename it")
    assert U.analyse_density("(1 + np1*cos(2*t))/(2*pi)").params == ("np1",)


def test_inadmissible_texts_are_refused_before_the_harmonics():
    assert _raises(U.analyse_density, "tan(t)**2") == (
        "xi = 'tan(t)**2' is not integrable on the circle: it is infinite or undefined at t in {pi/2, 3*pi/2} "
        "(a density of eq. 17a is finite at every angle)")
    deep = "cos(" * 150 + "t" + ")" * 150                 # within the parser's depth bound, past sympy's recursion
    assert _raises(U.analyse_density, deep) == (
        f"xi = {deep[:57] + '...'!r} is nested too deeply for the symbolic reduction (sympy recursed past Python's "
        "limit); write it with fewer nested function calls")


def test_the_metadata_of_an_exact_and_a_trapezoid_density():
    reported = []
    forms, meta = U.density_forms("(1 + e*cos(2*t))/(2*pi)", report=reported.append)
    assert reported == ["xi >= 0 (eq. 17a) only where |e| <= 1; the module does not check this"]
    assert meta == {"density": "(1 + e*cos(2*t))/(2*pi)", "kind": "expression", "params": ["e"], "method": "exact",
                    "normalize": False,
                    "notes": ["xi >= 0 (eq. 17a) only where |e| <= 1; the module does not check this"],
                    "harmonics": {"a2": "e", "b2": "0", "a4": "0", "b4": "0", "a6": "0", "b6": "0"}}
    # the forms are the Fourier forms at a2 = e (sympy's subs, not the module's xreplace)
    ref = fourier_forms()
    subs = {a2: e, b2: 0, a4: 0, b4: 0, a6: 0, b6: 0}
    for name in ("C_M", "C_m", "A_g", "A_u"):
        got, want = getattr(forms, name), getattr(ref, name)
        assert got.shape == want.shape and (got - want.subs(subs)).applyfunc(sp.expand).is_zero_matrix, name
    for name in ("C_tensor", "A_g_tensor", "A_u_tensor"):
        got, want = getattr(forms, name), getattr(ref, name)
        assert got.shape == want.shape
        assert all(sp.expand(g - sp.sympify(w).subs(subs)) == 0 for g, w in zip(got.flat, want.flat))
    forms, meta = U.density_forms("exp(a*sin(t)**3)/(2*pi)", normalize=True)
    assert forms == fourier_forms()
    assert (meta["method"], meta["params"], meta["normalize"]) == ("trapezoid", ["a"], True)
    assert meta["harmonics"] == {str(s): "computed at call time (trapezoid rule)" for s in FOURIER_SYMBOLS}
    assert "error_bound" not in meta


def test_the_metadata_of_a_numeric_and_a_von_mises_density():
    forms, meta = U.density_forms("1/(2+cos(t))", normalize=True)
    assert meta["method"] == "numeric" and meta["kind"] == "expression" and meta["normalize"] is True
    assert 0 <= meta["error_bound"] <= 1e-13
    assert float(meta["harmonics"]["a2"]) == pytest.approx(2 * R**2, abs=1e-14)   # as above
    assert float(meta["harmonics"]["b6"]) == pytest.approx(0.0, abs=1e-14)
    # the Bessel functions of a von Mises density reach the forms as exponentially scaled ive ratios
    _, meta = U.density_forms("exp(k*cos(2*t))/(2*pi*besseli(0,k))")
    assert meta["harmonics"] == {"a2": "2*Ive(1, k)/Ive(0, k)", "b2": "0", "a4": "2*Ive(2, k)/Ive(0, k)", "b4": "0",
                                 "a6": "2*Ive(3, k)/Ive(0, k)", "b6": "0"}
    assert meta["notes"] == ["von Mises factor: xi has harmonics of every even order; only the even ones up to 6 "
                             "enter (29)-(31)"]


INTRO = ("Density of contact directions (eq. 17a): xi(t) is the text of the constant ``DENSITY`` below, as given to\n"
         "``grainmech derive --xi`` (kept verbatim as data, never as code or comment)")
FORMS = ("The closed forms are those of ``generated/fourier_2d.py`` (eqs. 29-31 in the harmonics a2..b6 of\n"
         "xi, exact for every density: the integrands are even trigonometric polynomials of degree <= 6)\n")
TAIL = (".  n = (cos t, sin t), s = (-sin t, cos t) (eq. 28),\n"
        "K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j) (eq. 34).")


def test_the_spec_of_an_exact_density_without_parameters_bakes_its_harmonics():
    s = U.density_spec("(1 + cos(2*t))/(2*pi)", "u1", "grainmech derive --xi X --name u1")
    assert s.name == "u1" and s.command == "grainmech derive --xi (the exact command: COMMAND)"
    assert s.title == ("Closed forms of eqs. (29)-(31), Misra & Poorsolhjouy (2015) Appendix I, for the density in "
                       "``DENSITY``.")
    assert s.description == (
        INTRO + ".\n\nIts harmonics are exact (sympy, ``grainmech.derive.density``) and have no free parameter: they "
        "are evaluated to double precision (30 digits, then rounded) and baked in as HARMONICS, so these functions "
        "are exact up to rounding.\n" + FORMS + "evaluated at the constants HARMONICS" + TAIL)
    assert (s.density_kind, s.density_text, s.harmonics) == ("expression/exact", "(1 + cos(2*t))/(2*pi)", "constants")
    assert s.harmonic_values == (1.0, 0.0, 0.0, 0.0, 0.0, 0.0) and s.harmonic_exprs == () and s.xi_expr is None
    assert (s.params, s.normalize) == ((), False)
    assert s.data == (("DENSITY", "(1 + cos(2*t))/(2*pi)"), ("COMMAND", "grainmech derive --xi X --name u1"))
    assert s.extra == {"error_bound": "0.0"}
    assert [f.name for f in s.functions][:2] == ["C_M", "C_m"]
    # the 30-digit value of an irrational harmonic, rounded once: 1/sqrt(2) to the nearest double
    s = U.density_spec("(1 + sqrt(2)/2*cos(2*t))/(2*pi)", "u1b", "c")
    assert s.harmonic_values[0] == 0.7071067811865476 == math.sqrt(0.5)
    # a_2 = 1/(11 pi) = 0.0289372623803446049...: its nearest double is 0.028937262380344605, one ulp below the
    # 0.02893726238034461 that a 53-bit evaluation (sympy's default 15 digits) rounds to, so only the 30 digits
    # rounded once give it; the nearest double checked here against 1/(11 pi) at 40 digits (mpmath, not sympy)
    import mpmath

    with mpmath.workdps(40):
        exact = mpmath.mpf(1) / (11 * mpmath.pi)
        near = 0.028937262380344605
        ulp = math.ulp(near)
        assert abs(mpmath.mpf(near) - exact) < ulp / 2 < abs(mpmath.mpf(near + ulp) - exact)
    s = U.density_spec("(1 + cos(2*t)/(11*pi))/(2*pi)", "u1c", "c")
    assert s.harmonic_values == (near, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_the_spec_of_an_exact_density_with_parameters_evaluates_its_harmonics_at_call_time():
    s = U.density_spec("(1 + e*cos(2*t) + e*f*sin(4*t))/(2*pi)", "u2", "c")
    f = sp.Symbol("f", real=True)
    assert (s.harmonics, s.params, s.harmonic_values, s.xi_expr) == ("exact", ("e", "f"), (), None)
    assert s.harmonic_exprs == (e, 0, 0, e * f, 0, 0)
    assert s.description == (
        INTRO + ".\n\nIts harmonics are exact (sympy, ``grainmech.derive.density``); ``harmonics`` evaluates them at "
        "the parameters of each call and the Fourier forms use them, so these functions are exact too.\n" + FORMS
        + "evaluated at those exact harmonics" + TAIL + "\n\nEvery function takes the density's free parameters as "
        "keyword-only arguments: e, f (arrays broadcast with the other arguments).\n\nNotes of the derivation: NOTES "
        "below.")
    assert s.data[2][0] == "NOTES" and s.data[2][1].startswith("xi >= 0")
    assert s.extra == {"error_bound": "0.0"} and s.density_kind == "expression/exact"
    # Bessel functions: the module imports scipy.special, which the description says
    s = U.density_spec("exp(k*cos(2*t))/(2*pi*besseli(0,k))", "u3", "c")
    assert s.harmonics == "exact" and s.params == ("k",)
    assert ("so these functions are exact too.\nBessel functions I_nu are evaluated as exponentially scaled "
            "``scipy.special.ive`` (ratios I_m/I_0 as ive(m)/ive(0): no overflow for large arguments), so this module "
            "imports scipy.special; the committed modules of generated/ are numpy-only.\nThe closed forms"
            in s.description)
    k = sp.Symbol("k", real=True)
    assert sp.simplify(s.harmonic_exprs[0] - 2 * sp.besseli(1, k) / sp.besseli(0, k)) == 0
    assert s.harmonic_exprs[1] == 0


def test_the_spec_of_a_numeric_density_bakes_its_trapezoid_harmonics():
    s = U.density_spec("1/(2+cos(t))", "u4", "c", normalize=True)
    assert (s.harmonics, s.density_kind, s.normalize) == ("constants", "expression/numeric", True)
    for got, want in zip(s.harmonic_values, (2 * R**2, 0, 2 * R**4, 0, 2 * R**6, 0)):
        assert got == pytest.approx(want, abs=1e-14)      # the trapezoid rule's round-off, as above
    bound = float(s.extra["error_bound"])
    assert 0 <= bound <= 1e-13
    assert (INTRO + ", normalised (--normalize) to integrate to 1.\n\nIt has no closed-form harmonics and no free "
            "parameters: a2..b6 were computed by the trapezoid rule and are baked in as HARMONICS; |error| <= "
            f"{bound:.2e} (difference of the N and N/2 point estimates).\n" + FORMS + "evaluated at the constants "
            "HARMONICS" + TAIL + "\n\nNotes of the derivation: NOTES below.") == s.description


def test_the_spec_of_a_parametric_density_without_closed_form_prints_xi():
    s = U.density_spec("exp(a*sin(t)**3)/(2*pi)", "u5", "c")
    assert (s.harmonics, s.density_kind, s.harmonic_values, s.harmonic_exprs) == ("trapezoid", "expression/trapezoid",
                                                                                 (), ())
    assert s.xi_expr == sp.exp(sp.Symbol("a", real=True) * sp.sin(t) ** 3) / (2 * sp.pi)
    assert s.extra == {"error_bound": None}
    assert s.data[2] == ("NOTES", "xi has free parameters (a) and no closed-form harmonics: the module evaluates xi with "
                         "numpy and computes a2..b6 by the 256-point trapezoid rule at call time, checking int xi dt = 1 "
                         "there\nxi >= 0 could not be decided for all parameter values; the module checks it at its "
                         "quadrature points")
    assert ("It has free parameters and no closed-form harmonics: the functions evaluate xi with numpy and compute "
            "a2..b6 by the 256-point periodic trapezoid rule at call time (``harmonics``), exact for trigonometric "
            "polynomials of degree < 250, otherwise with the aliasing error of harmonics of order >= 250 "
            "(geometrically small for a smooth xi).\n" + FORMS + "evaluated at those harmonics" + TAIL) in s.description
    assert s.description.startswith(INTRO + ".\n\n")


def test_the_module_name_is_checked_before_the_density():
    with pytest.raises(ValueError) as err:
        U.density_spec("not a density ((", "1bad", "c")
    assert "1bad" in err.value.args[0] and "xi" not in err.value.args[0]
