"""Typed checks of scene values, each failing with ``<file>: [section] key: what is wrong``."""

from __future__ import annotations

import difflib
import math
from pathlib import Path

from grainmech.errors import InputError
from grainmech.runtime.bounds import MAX_MAGNITUDE, RANGE_TEXT

# ----------------------------------------------------------------------------- validation helpers

class Where:
    """Formats ``<file>: [section] key: message`` for every validation error."""

    def __init__(self, path: Path):
        self.file = path.name

    def err(self, section: str | None, key: str | None, msg: str) -> InputError:
        where = self.file + ":"
        if section is not None:
            where += f" [{section}]"
        if key is not None:
            where += f" {key}"
        return InputError(f"{where}: {msg}")


def closest(word: str, valid) -> str:
    hit = difflib.get_close_matches(word, list(valid), n=1, cutoff=0.5)
    if not hit:
        lower = {v.lower(): v for v in valid}
        hit = [lower[word.lower()]] if word.lower() in lower else []
    return f"did you mean {hit[0]!r}? " if hit else ""


def type_name(v) -> str:
    text = repr(v)
    text = text if len(text) <= 60 else text[:57] + "..."
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "an array",
            dict: "a table"}.get(type(v), type(v).__name__) + f" ({text})"


def check_keys(w: Where, section: str, table: dict, valid) -> None:
    for key in table:
        if key not in valid:
            raise w.err(section, key, f"unknown key; {closest(key, valid)}valid keys: {', '.join(valid)}")


def check_number(w, section, key, v, unit: str = "") -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise w.err(section, key, f"expected a number{unit}, got {type_name(v)}")
    if isinstance(v, int) and abs(v) > MAX_MAGNITUDE:   # 10**400 has no float: refused, not an OverflowError
        raise w.err(section, key, f"an integer of {len(str(abs(v)))} digits is out of range: expected {RANGE_TEXT}")
    x = float(v)
    if not math.isfinite(x):
        raise w.err(section, key, f"expected a finite number{unit}, got {x!r}")
    if abs(x) > MAX_MAGNITUDE:
        raise w.err(section, key, f"{x!r}{unit} is out of range: expected {RANGE_TEXT}")
    return x


def check_integer(w, section, key, v, minimum: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise w.err(section, key, f"expected an integer, got {type_name(v)}")
    if minimum is not None and v < minimum:
        raise w.err(section, key, f"expected an integer >= {minimum}, got {v if abs(v) < 10**20 else 'a large negative integer'}")
    return int(v)


def check_boolean(w, section, key, v) -> bool:
    if not isinstance(v, bool):
        raise w.err(section, key, f"expected true or false, got {type_name(v)}")
    return v


def check_string(w, section, key, v) -> str:
    if not isinstance(v, str):
        raise w.err(section, key, f"expected a string, got {type_name(v)}")
    return v


def check_choice(w, section, key, v, choices) -> str:
    s = check_string(w, section, key, v)
    if s not in choices:
        raise w.err(section, key, f"unknown value {s!r}; {closest(s, choices)}expected one of "
                                  f"{', '.join(repr(c) for c in choices)}")
    return s


def check_choices(w, section, key, v, choices) -> tuple[str, ...]:
    if not isinstance(v, list):
        raise w.err(section, key, f"expected an array of strings from {list(choices)}, got {type_name(v)}")
    out = []
    for item in v:
        if not isinstance(item, str):
            raise w.err(section, key, f"expected strings from {list(choices)}, got {type_name(item)}")
        if item not in choices:
            raise w.err(section, key, f"unknown name {item!r}; {closest(item, choices)}expected names from "
                                      f"{', '.join(repr(c) for c in choices)}")
        if item in out:
            raise w.err(section, key, f"{item!r} is listed twice")
        out.append(item)
    if not out:
        raise w.err(section, key, f"expected at least one of {list(choices)}, got an empty array")
    return tuple(out)


def check_table(w, section, v) -> dict:
    if not isinstance(v, dict):
        raise w.err(section, None, f"expected a table [{section}], got {type_name(v)}")
    return v


def fmt_num(x: float) -> str:
    """6 significant digits, always with a decimal point (1.0, 153.125, 2.5e-07)."""
    s = f"{x:.6g}"
    return s + ".0" if s.lstrip("-").isdigit() else s
