"""The input ranges and the finiteness check of results (runtime/bounds.py), by hand: each rule at its edge, with
the exact words of each refusal and the text of the range."""

from __future__ import annotations

import numpy as np
import pytest

from grainmech.errors import InputError, NonFiniteResultError
from grainmech.runtime import bounds

RANGE = ("of magnitude at most 1e+30 (and, if positive, at least 1e-30), so that the products of up to ten inputs "
         "the model forms stay within float64's range (1e+-300)")


def _raises(exc, text, f, *args, **kw):
    with pytest.raises(exc) as info:
        f(*args, **kw)
    assert str(info.value) == text
    return info.value


def test_the_range_and_its_text():
    assert (bounds.MAX_MAGNITUDE, bounds.MIN_MAGNITUDE) == (1e30, 1e-30)
    assert bounds.RANGE_TEXT == RANGE


def test_number_accepts_reals_in_range_as_floats():
    for value, want in ((3, 3.0), (np.int64(-7), -7.0), (np.float32(0.5), 0.5), (1e30, 1e30), (-1e30, -1e30),
                        (10**30, 1e30), (0.0, 0.0), (1e-40, 1e-40)):
        got = bounds.number("x", value)
        assert type(got) is float and got == want
    assert bounds.number("r", 1e-30, positive=True) == 1e-30          # the edges themselves are in range
    assert bounds.number("r", 1e30, positive=True) == 1e30
    assert bounds.number("g", 0.0, nonnegative=True) == 0.0
    assert bounds.number("g", 1e-40, nonnegative=True) == 1e-40       # no floor without positive
    # the integer equal to the float 1e30 (1000000000000000019884624838656) is the bound itself: in range
    assert bounds.number("k", int(1e30)) == 1e30


def test_number_refusals_have_exact_words():
    _raises(InputError, "rho must be a real number kg/m^3, got True (bool)", bounds.number, "rho", True, unit=" kg/m^3")
    b = np.bool_(True)                                                  # numpy's bool: its repr and type name
    _raises(InputError, f"rho must be a real number, got {b!r} ({type(b).__name__})", bounds.number, "rho", b)
    _raises(InputError, "k must be a real number, got '1' (str)", bounds.number, "k", "1")
    _raises(InputError, "k must be a real number, got None (NoneType)", bounds.number, "k", None)
    _raises(InputError, "k must be a real number, got (1+0j) (complex)", bounds.number, "k", 1 + 0j)
    _raises(InputError, f"k = an integer of 32 digits is out of range: it must be {RANGE}", bounds.number, "k", 10**31)
    _raises(InputError, f"k = an integer of 401 digits is out of range: it must be {RANGE}", bounds.number, "k",
            10**400)
    _raises(InputError, f"k = an integer of 32 digits is out of range: it must be {RANGE}", bounds.number, "k", -(10**31))
    _raises(InputError, "k must be a finite number mm, got nan", bounds.number, "k", float("nan"), unit=" mm")
    _raises(InputError, "k must be a finite number, got inf", bounds.number, "k", np.inf)
    _raises(InputError, "k must be a finite number, got -inf", bounds.number, "k", -np.inf)
    _raises(InputError, "r must be positive mm, got 0.0", bounds.number, "r", 0, positive=True, unit=" mm")
    _raises(InputError, "r must be positive, got -1.0", bounds.number, "r", -1.0, positive=True)
    _raises(InputError, "g must be >= 0 kN, got -1e-40", bounds.number, "g", -1e-40, nonnegative=True, unit=" kN")
    _raises(InputError, f"k = 1.5e+30 is out of range: it must be {RANGE}", bounds.number, "k", 1.5e30)
    _raises(InputError, f"k = -1.5e+30 kN is out of range: it must be {RANGE}", bounds.number, "k", -1.5e30,
            unit=" kN")
    _raises(InputError, f"r = 5e-31 mm is out of range: it must be {RANGE}", bounds.number, "r", 5e-31,
            positive=True, unit=" mm")


def test_show_names_huge_integers_by_their_digits_and_cuts_long_texts():
    assert bounds.show_value(10**20) == str(10**20)                          # 21 digits but not above 10**20
    assert bounds.show_value(10**20 + 1) == "an integer of 21 digits"
    assert bounds.show_value(-(10**25)) == "an integer of 26 digits"
    assert bounds.show_value(True) == "True"
    assert bounds.show_value("a" * 60) == repr("a" * 60)[:57] + "..."        # 62 characters with the quotes
    assert bounds.show_value("a" * 58) == repr("a" * 58)                     # exactly 60: kept whole
    assert bounds.show_value("a" * 59) == repr("a" * 59)[:57] + "..."        # 61: cut


def test_magnitudes_names_the_first_offending_entry():
    bounds.magnitudes("C", [0.0, 1e-33, -1e30, 1e30])                  # round-off level entries pass without floor
    bounds.magnitudes("R", [0.0, 1e-30, 1e30], floor=True)             # 0 and the edges pass with it
    _raises(InputError, f"C (entry 2) = -2e+30 is out of range: it must be {RANGE}", bounds.magnitudes, "C",
            [1.0, 5.0, -2e30])
    _raises(InputError, f"C (entry 1) = 1e+31 is out of range: it must be {RANGE}", bounds.magnitudes, "C",
            [1.0, 1e31, -2e30])
    _raises(InputError, f"radii (grain 2) = 1e-31 is out of range: it must be {RANGE}", bounds.magnitudes, "radii",
            np.array([0.5, 0.0, 1e-31]), what="grain", floor=True)
    _raises(InputError, f"A (entry [1, 0]) = 2e+31 is out of range: it must be {RANGE}", bounds.magnitudes, "A",
            np.array([[1.0, 2.0], [2e31, 3e31]]))
    _raises(InputError, f"k = 2e+31 is out of range: it must be {RANGE}", bounds.magnitudes, "k", 2e31)


def test_count_bounds_and_words():
    assert bounds.count("n", 3) == 3 and type(bounds.count("n", np.int64(3))) is int
    assert bounds.count("n", 0, minimum=0) == 0
    assert bounds.count("n", 10, 1, 10) == 10                           # the maximum itself is accepted
    _raises(InputError, "n must be a positive integer, got 0", bounds.count, "n", 0)
    _raises(InputError, "n must be an integer >= 2, got 1", bounds.count, "n", 1, minimum=2)
    _raises(InputError, "n must be a positive integer, got True", bounds.count, "n", True)
    _raises(InputError, f"n must be a positive integer, got {np.bool_(True)!r}", bounds.count, "n", np.bool_(True))
    _raises(InputError, "n must be a positive integer, got 3.0", bounds.count, "n", 3.0)
    _raises(InputError, "n = 11 is more than the 10 grainmech accepts", bounds.count, "n", 11, 1, 10)
    _raises(InputError, "seeds = 1001 is more than the 1,000 grainmech accepts (memory)", bounds.count, "seeds",
            1001, maximum=1000, why="memory")
    _raises(InputError, "seeds = an integer of 401 digits is more than the 1,000 grainmech accepts",
            bounds.count, "seeds", 10**400, 1, 1000)
    _raises(InputError, "n must be a positive integer, got an integer of 401 digits", bounds.count, "n", -(10**400))


def test_finite_result_names_the_quantity_the_entry_and_the_inputs():
    bounds.finite_result("C", None)
    bounds.finite_result("C", np.eye(2))
    bounds.finite_result("C", {"a": None, "b": [1.0]})
    bounds.finite_result("n", np.array([1, 2]))                          # integers are finite
    bounds.finite_result("names", np.array(["a", "b"]))
    tail = "; a non-finite result is never returned as data"
    _raises(NonFiniteResultError, "C has 1 non-finite entry (nan at [1, 0]) for k_n=1" + tail,
            bounds.finite_result, "C", np.array([[1.0, 2.0], [np.nan, 3.0]]), "k_n=1")
    _raises(NonFiniteResultError, "C has 2 non-finite entries (inf at [1])" + tail,
            bounds.finite_result, "C", [1.0, np.inf, -np.inf])
    _raises(NonFiniteResultError, "omega has 1 non-finite entry (nan)" + tail, bounds.finite_result, "omega",
            float("nan"))
    _raises(NonFiniteResultError, "z has 1 non-finite entry ((nan+0j) at [0])" + tail, bounds.finite_result, "z",
            np.array([complex(np.nan, 0.0)]))
    _raises(NonFiniteResultError, "out['A'] has 1 non-finite entry (inf at [0])" + tail, bounds.finite_result,
            "out", {"c": [1.0], "A": [np.inf]})
    _raises(NonFiniteResultError, "A has 1 non-finite entry (inf at [0]) for x=1" + tail, bounds.finite_result,
            "", {"A": [np.inf]}, "x=1")
    _raises(NonFiniteResultError, "parts[1] has 1 non-finite entry (nan at [1])" + tail, bounds.finite_result,
            "parts", [np.zeros(1), np.array([0.0, np.nan])])
    _raises(NonFiniteResultError, "parts[2] has 1 non-finite entry (nan)" + tail, bounds.finite_result,
            "parts", [np.zeros(1), None, np.nan])
    _raises(NonFiniteResultError, "parts[1] has 1 non-finite entry (inf)" + tail, bounds.finite_result,
            "parts", (None, np.inf))
    bounds.finite_result("parts", [np.zeros(2), None, 1.0])             # a ragged sequence with an absent value
    _raises(NonFiniteResultError, "parts[2] has 1 non-finite entry (nan) for x=1" + tail, bounds.finite_result,
            "parts", [np.zeros(1), None, np.nan], "x=1")


def test_describe_writes_arrays_as_their_range():
    text = bounds.describe(assembly="A", k_n=17.5, radii=np.array([0.25, 0.5]), counts=[3, 1, 2], skip=None,
                           flag=True, empty=np.zeros(0), names=["a"])
    assert text == ("assembly='A', k_n=17.5, radii in [0.25, 0.5], counts in [1, 3], flag=True, "
                    "empty=array([], dtype=float64), names=['a']")
    assert bounds.describe() == ""
    assert bounds.describe(x=1e-7) == "x=1e-07"
    assert bounds.describe(x=np.float64(2.5), n=np.int64(4)) == "x=2.5, n=np.int64(4)"
