"""derive/printer.py by hand: the printed text of small sympy expressions and the imports it records.

Every expected string is written out by hand from the printer's rules (``np.`` for numpy, ``_ive`` for
the scaled Bessel function, Python 3 operators); the expected imports are the names those strings use.
"""

from __future__ import annotations

import pytest
import sympy as sp
from sympy.printing.codeprinter import PrintMethodNotImplementedError

from grainmech.derive.printer import GrainmechPrinter, Ive, bessel_to_ive

x, y = sp.symbols("x y", positive=True)
r = sp.Symbol("r", real=True)


def test_numpy_functions_print_under_the_alias_and_are_recorded():
    p = GrainmechPrinter()
    assert p.doprint(sp.sin(x) + sp.sqrt(x)) == "np.sqrt(x) + np.sin(x)"
    assert dict(p.module_imports) == {"numpy": {"sin", "sqrt"}}
    assert p.imports() == [{"module": "numpy", "alias": "np"}]
    assert p.uses_ive is False


def test_a_submodule_name_keeps_its_path_after_the_alias():
    p = GrainmechPrinter()
    p.require("numpy.linalg.norm", "numpy.zeros")
    assert dict(p.module_imports) == {"numpy": {"linalg.norm", "zeros"}}
    assert p.imports() == [{"module": "numpy", "alias": "np"}]


def test_a_module_without_alias_is_recorded_under_its_full_name():
    p = GrainmechPrinter()
    p.require("scipy.special.ive")
    assert dict(p.module_imports) == {"scipy.special": {"ive"}}
    assert p.imports() == [{"module": "scipy.special", "alias": None}]
    assert p.uses_ive is False          # only printing an Ive says the template must define _ive


def test_ive_prints_as_the_template_helper_and_records_scipy_special():
    p = GrainmechPrinter()
    assert p.doprint(Ive(1, x) / Ive(0, x)) == "_ive(1, x)/_ive(0, x)"
    assert p.uses_ive is True
    assert dict(p.module_imports) == {"scipy.special": {"ive"}}
    # sorted: numpy before scipy.special whatever the order of use
    assert p.doprint(sp.cos(x) * Ive(2, x ** 2)) == "np.cos(x)*_ive(2, x**2)"
    assert p.imports() == [{"module": "numpy", "alias": "np"}, {"module": "scipy.special", "alias": None}]


def test_ive_takes_two_arguments():
    with pytest.raises(TypeError, match="exactly 2 arguments"):
        Ive(1)


def test_bessel_ratio_cancels_the_exponentials():
    assert bessel_to_ive(sp.besseli(1, x) / sp.besseli(0, x)) == Ive(1, x) / Ive(0, x)
    # I_2(r) = exp(|r|) ive(2, r) for a real r of either sign
    assert bessel_to_ive(sp.besseli(2, r)) == sp.exp(sp.Abs(r)) * Ive(2, r)
    # two arguments: the exponentials combine into one
    assert bessel_to_ive(sp.besseli(1, x) * sp.besseli(1, y)) == sp.exp(x + y) * Ive(1, x) * Ive(1, y)
    # only exponentials are combined: x**a y**a stays two powers (not (x y)**a)
    a = sp.Symbol("a")
    assert bessel_to_ive(sp.besseli(1, x) * x ** a * y ** a) == sp.exp(x) * Ive(1, x) * sp.Mul(x ** a, y ** a)
    assert sp.srepr(bessel_to_ive(sp.besseli(1, x) * x ** a * y ** a)) == sp.srepr(sp.exp(x) * Ive(1, x) * x ** a * y ** a)


def test_an_expression_without_bessel_comes_back_unchanged_and_text_is_sympified():
    e = sp.exp(x) * sp.exp(y)        # not combined: bessel_to_ive leaves other exponentials alone
    assert bessel_to_ive(e) is e
    assert bessel_to_ive("x + 1") == sp.Symbol("x") + 1
    assert bessel_to_ive("besseli(1, x)/besseli(0, x)") == Ive(1, sp.Symbol("x")) / Ive(0, sp.Symbol("x"))


def test_a_bessel_function_printed_directly_is_one_factor():
    # I_1(x) / I_0(x) printed without bessel_to_ive first: each I_nu(x) is exp(x) ive(nu, x) as one
    # factor, so the quotient is (exp(x) ive(1, x)) / (exp(x) ive(0, x)), not exp(x) ive(1, x) / exp(x) * ive(0, x)
    p = GrainmechPrinter()
    text = p.doprint(sp.besseli(1, x) / sp.besseli(0, x))
    assert text == "(np.exp(x)*_ive(1, x))/(np.exp(x)*_ive(0, x))"
    assert p.uses_ive is True
    assert dict(p.module_imports) == {"numpy": {"exp"}, "scipy.special": {"ive"}}


def test_the_settings_are_strict_python3_fully_qualified():
    assert GrainmechPrinter.SETTINGS == {"fully_qualified_modules": True, "standard": "python3", "precision": 17,
                                         "inline": True, "strict": True, "allow_unknown_functions": False}
    assert GrainmechPrinter.ALIASES == {"numpy": "np"}
    p = GrainmechPrinter()
    assert p.doprint(sp.Rational(1, 3) + x) == "x + 1/3"      # python3: true division
    assert p.doprint(sp.pi * x) == "np.pi*x"
    with pytest.raises(PrintMethodNotImplementedError, match="Unsupported by .*GrainmechPrinter.*: f"):
        p.doprint(sp.Function("f")(x))
