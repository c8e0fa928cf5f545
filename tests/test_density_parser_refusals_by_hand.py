"""The words and columns of the density parser's refusals (derive/density/parser.py), counted by hand.

Columns are 1-based in the user's text; a segment longer than 40 characters is cut to its first 37 and
``...``; the expression tree may be 200 levels deep (``-`` applied 200 times to ``t`` puts ``t`` at level 200);
``**`` refuses an exponent above 64 in magnitude, a result above 20000 bits (a 401-digit integer to the 64th
is about 85000 bits) and a negative power of zero.
"""

import pytest
import sympy as sp

from grainmech.derive import density as D


def _refusal(text):
    with pytest.raises(ValueError) as err:
        D.parse_density(text)
    return err.value.args[0]


@pytest.mark.parametrize("op", ["==", "!=", "<", "<=", ">", ">=", "is", "is not", "in", "not in"])
def test_every_comparison_is_refused_by_its_operator(op):
    assert _refusal(f"t {op} 1") == f"unsupported comparison {op!r} at column 3 in xi expression"


def test_columns_count_from_the_start_of_the_text_across_lines():
    assert _refusal("1\n+ t == 2") == "unsupported comparison '==' at column 7 in xi expression"
    assert _refusal("  t == 1") == "unsupported comparison '==' at column 5 in xi expression"


def test_constants_that_are_not_numbers_and_numbers_out_of_range():
    assert _refusal("'x'") == "unsupported string literal \"'x'\" at column 1 in xi expression"
    assert _refusal("True") == "unsupported constant 'True' at column 1 in xi expression"
    assert _refusal("1e999") == "number out of range '1e999' at column 1 in xi expression"


def test_the_depth_limit_is_200_levels():
    assert D.parse_density("-" * 200 + "t").expr == D.t                 # an even count of minus signs
    assert _refusal("-" * 201 + "t") == (
        "expression too deep: more than 200 operations nested or chained (a sum of more than 200 terms is a chain "
        "that deep) near 't' at column 202 in xi expression")


def test_powers_refused_and_a_long_segment_cut_to_40_characters():
    assert _refusal("7**1000000") == "exponent too large (|exponent| > 64): '1000000' at column 4 in xi expression"
    big = "1" + "0" * 400
    assert _refusal(big + "**64") == f"number too large: {big[:37] + '...'!r} at column 1 in xi expression"
    assert _refusal("0**-1") == "division by zero: '0**-1' at column 1 in xi expression"
    assert D.parse_density("2**-1").expr == D.parse_density("1/2").expr


def test_a_power_of_exactly_20000_bits_is_accepted_and_one_bit_count_more_refused():
    # 2^624 has 625 bits (188 digits): to the 32nd that counts 32 x 625 = 20000 bits, the bound itself (the
    # power is 2^19968, 19969 bits); to the 33rd 20625 bits, refused.  The same for the denominator of 1/2^624
    big = str(2**624)
    assert D.parse_density(big + "**32").expr == 2**19968
    assert D.parse_density("(1/" + big + ")**32").expr * 2**19968 == 1
    assert _refusal(big + "**33") == f"number too large: {(big + '**33')[:37] + '...'!r} at column 1 in xi expression"


def test_a_keyword_argument_is_named_where_it_stands():
    # the outer call is checked before its arguments: its keyword, not the inner one, at column 18
    assert _refusal("sin(cos(t, k=1), k=2)") == "unsupported keyword argument 'k=' at column 18 in xi expression"
    assert _refusal("sin(t, k=1) + cos(t, k=2)") == "unsupported keyword argument 'k=' at column 8 in xi expression"
    # spaces around '=': the keyword's text is not found, the column is the one after the last argument
    assert _refusal("cos(t, x = 2)") == "unsupported keyword argument 'x=' at column 8 in xi expression"


@pytest.mark.parametrize("text,words", [
    ("cos", "function name used as a variable: 'cos' at column 1"),
    ("_a", "unsupported name '_a' at column 1"),
    ("not t", "unsupported operator 'not' at column 1"),
    ("~t", "unsupported operator '~' at column 1"),
    ("t % 2", "unsupported operator '%' at column 3"),
    ("t // 2", "unsupported operator '//' at column 3"),
    ("t @ 2", "unsupported operator '@' at column 3"),
    ("t ^ 2", "unsupported operator '^' at column 3"),
    ("t | 2", "unsupported operator '|' at column 3"),
    ("t & 2", "unsupported operator '&' at column 3"),
    ("t << 2", "unsupported operator '<<' at column 3"),
    ("t >> 2", "unsupported operator '>>' at column 3"),
    ("1/0", "division by zero: '1/0' at column 1"),
    ("f(t)", "unsupported function 'f' at column 1"),
    ("(t+1)(2)", "unsupported call of 't+1' at column 1"),
    ("cos(*t)", "unsupported starred argument '*t' at column 5"),
    ("cos(t, t)", "function takes 1 argument(s), got 2: 'cos' at column 1"),
    ("cos(**x)", "unsupported keyword argument '**' at column 5"),
    ("t.real", "unsupported attribute access '.real' at column 2"),
    ("t[0]", "unsupported subscript 't[0]' at column 2"),
    ("(lambda: 1)", "unsupported lambda 'lambda' at column 2"),
    ("1 if t else 2", "unsupported conditional expression 'if' at column 3"),
    ("t and 1", "unsupported boolean operator 'and' at column 3"),
    ("t or 1", "unsupported boolean operator 'or' at column 3"),
    ("+" * 201 + "t", "expression too deep: more than 200 operations nested or chained (a sum of more than 200 terms "
                      "is a chain that deep) near 't' at column 202"),
])
def test_every_unsupported_piece_is_named_with_its_column(text, words):
    assert _refusal(text) == words + " in xi expression"


def test_only_the_lower_case_t_is_the_angle():
    assert D.parse_density("t").params == ()
    assert [p.name for p in D.parse_density("T").params] == ["T"]


def test_keyword_columns_search_from_the_left_operand_and_segments_are_cut_after_40_characters():
    # 'if' also occurs inside the names kif and tif: the column is that of the keyword after the body
    assert _refusal("kif if t else tif") == "unsupported conditional expression 'if' at column 5 in xi expression"
    # 'is not' written with two spaces is not found: the column right after the left operand
    assert _refusal("t is  not 1") == "unsupported comparison 'is not' at column 2 in xi expression"
    assert _refusal("1 +\n_a") == "unsupported name '_a' at column 5 in xi expression"
    s40, s41 = "'" + "a" * 38 + "'", "'" + "a" * 39 + "'"
    assert _refusal(s40) == f"unsupported string literal {s40!r} at column 1 in xi expression"
    assert _refusal(s41) == f"unsupported string literal {s41[:37] + '...'!r} at column 1 in xi expression"


TOO_DEEP = ("expression too deep: more than 200 operations nested or chained (a sum of more than 200 terms is a chain "
            "that deep) near 't' at column {} in xi expression")


def test_every_kind_of_node_counts_towards_the_depth_limit():
    # a product of 201 factors is a left chain of 200 multiplications: the last t at level 200; one more is refused
    D.parse_density("*".join(["t"] * 201))
    assert _refusal("*".join(["t"] * 202)) == TOO_DEEP.format(1)
    assert _refusal("t*(" + "-" * 200 + "t)") == TOO_DEEP.format(204)              # the right operand
    # a call's argument, an attribute's or a subscript's value and a called expression are one level down
    D.parse_density("cos(" + "-" * 199 + "t)")
    assert _refusal("cos(" + "-" * 200 + "t)") == TOO_DEEP.format(205)
    for tail in (").real", ")[0]", ")(1)"):
        assert _refusal("(" + "-" * 200 + "t" + tail) == TOO_DEEP.format(202)


def test_every_clashing_parameter_is_named():
    assert D.parse_density("(1 + a2*b2*cos(2*t))/(2*pi)").harmonics().notes == [
        "parameter(s) a2, b2 have the names of harmonic symbols: substitute these harmonics simultaneously "
        "(subs(..., simultaneous=True) or xreplace)"]


def test_an_assignment_expression_is_refused_at_its_operator():
    # "(x := t)": the operator starts at column 4 (after "(x "), in "1 + (x := t)" at column 8
    assert _refusal("(x := t)") == "unsupported assignment ':=' at column 4 in xi expression"
    assert _refusal("1 + (x := t)") == "unsupported assignment ':=' at column 8 in xi expression"


def test_the_whole_text_is_checked_before_it_is_parsed():
    # the type, the length (2000 characters accepted, 2001 not), every character (printable ASCII, line breaks and
    # tabs) and blank text, each refused in its own words before the text reaches Python's parser
    assert _refusal(3) == "xi expression must be a string, got int"
    assert D.parse_density("1" + " " * 1999).expr == 1
    assert _refusal("1" + " " * 2000) == "xi expression is 2001 characters long; at most 2000 are accepted"
    assert _refusal("1 + \u00e9") == "unsupported character '\u00e9' at column 5 in xi expression"
    assert D.parse_density("1 +\n\tcos(t)").expr == 1 + sp.cos(D.t)
    assert _refusal(" \n\t ") == "empty xi expression"


def test_a_syntax_error_is_placed_in_the_users_text_on_any_line():
    # "1 + * 2": the "*" that Python cannot place is the 5th character; in "1 +\n* 2" it is the 5th as well (the line
    # break counts): the column is counted in the user's text, without the "(" the parser adds in front
    for text in ("1 + * 2", "1 +\n* 2"):
        assert _refusal(text).startswith("syntax error in xi expression at column 5 (near '* 2'): "), text
    # at the first character, column 1; "near" quotes the ten characters from the column on
    assert _refusal("* 2").startswith("syntax error in xi expression at column 1 (near '* 2'): ")
    assert _refusal("1 + * 2 + 3 + 4 + 5").startswith("syntax error in xi expression at column 5 (near '* 2 + 3 + '): ")


def test_an_imaginary_text_is_refused_by_the_parser_in_its_words():
    # sqrt(-1) cos t = I cos t: the parser names the text and what it evaluates to
    assert _refusal("sqrt(-1)*cos(t)") == ("xi = 'sqrt(-1)*cos(t)' is not real: it evaluates to I*cos(t), which "
                                           "contains the imaginary unit")


@pytest.mark.parametrize("text,value", [("log(0)*t", "zoo*t"), ("0*log(0) + t", "nan"), ("abs(log(0))*t", "oo*t"),
                                        ("-abs(log(0))*t", "-oo*t")])
def test_every_kind_of_infinity_is_refused_by_the_parser_in_its_words(text, value):
    # log(0) is the complex infinity zoo, 0 zoo is undefined (nan), |zoo| = oo: each named with what xi evaluates to
    assert _refusal(text) == f"xi = {text!r} is not finite: it evaluates to {value}"


@pytest.mark.parametrize("text,kind", [("(t, t)", "Tuple"), ("[t]", "List"), ("{t}", "Set")])
def test_any_other_syntax_is_refused_with_the_name_of_its_node(text, kind):
    # the parser's last refusal names the kind of Python syntax it met and quotes it, from column 1 here
    assert _refusal(text) == f"unsupported syntax ({kind}) {text!r} at column 1 in xi expression"
