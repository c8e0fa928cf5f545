"""The safe parser of density text: an AST whitelist, the sympy expression built node by node
(never ``eval``, never ``sympify``).
"""

from __future__ import annotations

import ast
import math
import re

import sympy as sp

from grainmech.derive.density.model import Density, make
from grainmech.derive.density.symbols import t

#: Functions the parser accepts, with their arity and sympy counterpart.
FUNCTIONS: dict[str, tuple[int, object]] = {
    "sin": (1, sp.sin), "cos": (1, sp.cos), "tan": (1, sp.tan), "exp": (1, sp.exp),
    "log": (1, sp.log), "sqrt": (1, sp.sqrt), "abs": (1, sp.Abs), "cosh": (1, sp.cosh),
    "sinh": (1, sp.sinh), "tanh": (1, sp.tanh), "besseli": (2, sp.besseli),
}
#: Longest accepted density text, largest absolute numeric exponent of ``**``.
MAX_TEXT = 2000
MAX_EXPONENT = 64
_MAX_BITS = 20_000          # largest exact number the parser lets ``**`` build
_MAX_DEPTH = 200            # deepest accepted expression tree
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


# ----------------------------------------------------------------------------------------------
# Safe parser
# ----------------------------------------------------------------------------------------------


class _Parser:
    def __init__(self, text: str, shift: int = 0):
        self.text = text
        self.shift = shift          # characters added in front of the user's text
        self.line_starts = [0]
        for i, ch in enumerate(text):
            if ch == "\n":
                self.line_starts.append(i + 1)

    def column(self, lineno: int, col: int) -> int:
        """1-based column in the whole text (the text is ASCII, so byte offsets are characters)."""
        return self.line_starts[lineno - 1] + col + 1 - self.shift

    def fail(self, what: str, token: str, node=None, col: int | None = None):
        if col is None:
            col = self.column(node.lineno, node.col_offset)
        raise ValueError(f"{what} {token!r} at column {col} in xi expression")

    def segment(self, node) -> str:
        seg = ast.get_source_segment(self.text, node) or type(node).__name__
        return seg if len(seg) <= 40 else seg[:37] + "..."

    def convert(self, node, depth: int = 0) -> sp.Expr:
        if depth > _MAX_DEPTH:
            self.fail(f"expression too deep: more than {_MAX_DEPTH} operations nested or chained (a sum of more "
                      f"than {_MAX_DEPTH} terms is a chain that deep) near", self.segment(node), node)
        d = depth + 1
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                kind = "string literal" if isinstance(v, (str, bytes)) else "constant"
                self.fail(f"unsupported {kind}", self.segment(node), node)
            if isinstance(v, float):
                if not math.isfinite(v):
                    self.fail("number out of range", self.segment(node), node)
                return sp.Rational(repr(v))
            return sp.Integer(v)
        if isinstance(node, ast.Name):
            name = node.id
            if name in FUNCTIONS:
                self.fail("function name used as a variable:", name, node)
            if name.startswith("_") or not _NAME.match(name):
                self.fail("unsupported name", name, node)
            if name == "t":
                return t
            if name == "pi":
                return sp.pi
            return sp.Symbol(name, real=True)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self.convert(node.operand, d)
            if isinstance(node.op, ast.UAdd):
                return self.convert(node.operand, d)
            tok = {ast.Not: "not", ast.Invert: "~"}.get(type(node.op), type(node.op).__name__)
            self.fail("unsupported operator", tok, node)
        if isinstance(node, ast.BinOp):
            ops = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
            if type(node.op) not in ops:
                tok = {ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitXor: "^", ast.BitOr: "|",
                       ast.BitAnd: "&", ast.LShift: "<<", ast.RShift: ">>"}.get(type(node.op), type(node.op).__name__)
                self.fail("unsupported operator", tok, col=self._op_column(node, tok))
            left = self.convert(node.left, d)
            right = self.convert(node.right, d)
            if isinstance(node.op, ast.Add):
                return left + right
            if isinstance(node.op, ast.Sub):
                return left - right
            if isinstance(node.op, ast.Mult):
                return left * right
            if isinstance(node.op, ast.Div):
                if right == 0:
                    self.fail("division by zero:", self.segment(node), node)
                return left / right
            return self._pow(node, left, right)
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                self.convert(node.func, d)   # reports the first unsupported piece (attribute, call...)
                self.fail("unsupported call of", self.segment(node.func), node)
            name = node.func.id
            if name not in FUNCTIONS:
                self.fail("unsupported function", name, node.func)
            if node.keywords:
                kw = node.keywords[0]
                self.fail("unsupported keyword argument", f"{kw.arg}=" if kw.arg else "**", kw)
            for a in node.args:
                if isinstance(a, ast.Starred):
                    self.fail("unsupported starred argument", self.segment(a), a)
            arity, fn = FUNCTIONS[name]
            if len(node.args) != arity:
                self.fail(f"function takes {arity} argument(s), got {len(node.args)}:", name, node.func)
            args = [self.convert(a, d) for a in node.args]
            return fn(*args)
        if isinstance(node, ast.Attribute):
            self.convert(node.value, d)
            self.fail("unsupported attribute access", "." + node.attr,
                      col=self.column(node.end_lineno, node.end_col_offset) - len(node.attr) - 1)
        if isinstance(node, ast.Subscript):
            self.convert(node.value, d)
            self.fail("unsupported subscript", self.segment(node), col=self.column(
                node.value.end_lineno, node.value.end_col_offset))
        if isinstance(node, ast.Lambda):
            self.fail("unsupported lambda", "lambda", node)
        if isinstance(node, ast.IfExp):
            self.fail("unsupported conditional expression", "if", col=self._keyword_column(node.body, "if"))
        if isinstance(node, ast.Compare):
            tok = self._compare_token(node)
            self.fail("unsupported comparison", tok, col=self._keyword_column(node.left, tok))
        if isinstance(node, ast.BoolOp):
            tok = "and" if isinstance(node.op, ast.And) else "or"
            self.fail("unsupported boolean operator", tok, col=self._keyword_column(node.values[0], tok))
        if isinstance(node, ast.NamedExpr):
            self.fail("unsupported assignment", ":=", col=self._keyword_column(node.target, ":="))
        self.fail(f"unsupported syntax ({type(node).__name__})", self.segment(node), node)

    def _keyword_column(self, before, tok: str) -> int:
        start = self.column(before.end_lineno, before.end_col_offset) - 1 + self.shift
        i = self.text.find(tok, start)
        return (i if i >= 0 else start) + 1 - self.shift

    def _op_column(self, node, tok: str) -> int:
        return self._keyword_column(node.left, tok)

    @staticmethod
    def _compare_token(node) -> str:
        names = {ast.Eq: "==", ast.NotEq: "!=", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=",
                 ast.Is: "is", ast.IsNot: "is not", ast.In: "in", ast.NotIn: "not in"}
        return names.get(type(node.ops[0]), type(node.ops[0]).__name__)

    def _pow(self, node, base: sp.Expr, ex: sp.Expr) -> sp.Expr:
        if ex.is_Number:
            if abs(ex) > MAX_EXPONENT:
                self.fail(f"exponent too large (|exponent| > {MAX_EXPONENT}):", self.segment(node.right), node.right)
            if base.is_Rational and ex.is_Integer:
                bits = abs(int(ex)) * max(int(base.p).bit_length(), int(base.q).bit_length())
                if bits > _MAX_BITS:
                    self.fail("number too large:", self.segment(node), node)
            if base == 0 and ex.is_negative:
                self.fail("division by zero:", self.segment(node), node)
        return base ** ex


def parse_density(text: str) -> Density:
    """Parse user text into a :class:`Density`, safely (see the module docstring).

    Raises ValueError naming the offending token and its 1-based column, e.g.
    ``unsupported function 'system' at column 5 in xi expression``.
    """
    if not isinstance(text, str):
        raise ValueError(f"xi expression must be a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT:
        raise ValueError(f"xi expression is {len(text)} characters long; at most {MAX_TEXT} are accepted")
    for i, ch in enumerate(text):
        if not (ch.isascii() and (ch.isprintable() or ch in "\n\t")):
            raise ValueError(f"unsupported character {ch!r} at column {i + 1} in xi expression")
    if not text.strip():
        raise ValueError("empty xi expression")
    # Wrapped in parentheses so that leading blanks and line breaks parse; columns are
    # reported in the user's text (1-based, counted over the whole text).
    wrapped = "(" + text + ")"
    try:
        tree = ast.parse(wrapped, mode="eval")
    except SyntaxError as exc:
        parser = _Parser(wrapped)
        col = parser.column(exc.lineno or 1, max((exc.offset or 1) - 1, 0)) - 1
        col = min(max(col, 1), len(text))
        raise ValueError(f"syntax error in xi expression at column {col} "
                         f"(near {text[col - 1:col + 9]!r}): {exc.msg}") from None
    except (ValueError, RecursionError, MemoryError) as exc:
        raise ValueError(f"cannot parse xi expression: {exc}") from None
    try:
        expr = _Parser(wrapped, shift=1).convert(tree.body)
    except RecursionError:
        raise ValueError(f"xi expression too deep: more than {_MAX_DEPTH} operations nested or chained") from None
    if expr.has(sp.I):
        raise ValueError(f"xi = {text!r} is not real: it evaluates to {expr}, which contains the imaginary unit")
    if expr.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise ValueError(f"xi = {text!r} is not finite: it evaluates to {expr}")
    return make(expr, text, "expression")
