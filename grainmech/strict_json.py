"""Strict JSON: the one writer and reader of every JSON document grainmech prints, writes or reads.

Writing (:func:`dumps`): ``allow_nan=False`` always, so the text is JSON that any strict parser
reads.  A value that is legitimately absent is given as :func:`absent` ``(reason)``: it is written
as ``null`` and its reason is stated in the document, under the top-level key ``"null_reasons"``
(``{"path.to.key": "reason"}``).  Any other non-finite number (NaN, inf, in a float, a numpy
scalar or an array) is a :class:`grainmech.errors.NonFiniteResultError` naming its key: a
non-finite result is never written as data.  numpy scalars and arrays become numbers and lists.

Reading (:func:`loads`): ``NaN``, ``Infinity`` and ``-Infinity`` are refused (they are not
JSON), and the nesting is bounded before parsing (``grainmech.reading.check_nesting``).
Standard library only (numpy is used only if it is already imported).
"""

from __future__ import annotations

import json
import math
import sys

from grainmech.errors import InputError, NonFiniteResultError
from grainmech.reading import check_nesting

NULL_REASONS = "null_reasons"


class absent:
    """A value that is legitimately absent (e.g. polarisation shares at k = 0): written as ``null`` with
    ``reason`` stated under the document's ``"null_reasons"``."""

    __slots__ = ("reason",)

    def __init__(self, reason: str):
        self.reason = str(reason)

    def __repr__(self) -> str:
        return f"absent({self.reason!r})"


def _path(parts) -> str:
    return ".".join(str(p) for p in parts) or "(document)"


def plain(doc, reasons: dict | None = None, _parts: tuple = ()):
    """``doc`` as plain JSON values: numpy types converted, :class:`absent` as None (its reason in ``reasons``),
    NonFiniteResultError naming the key of any NaN or inf."""
    if isinstance(doc, absent):
        if reasons is not None:
            reasons.setdefault(_path(_parts), doc.reason)
        return None
    if isinstance(doc, dict):
        return {(k if isinstance(k, str) else str(k)): plain(v, reasons, _parts + (k,)) for k, v in doc.items()}
    if isinstance(doc, (list, tuple)):
        return [plain(v, reasons, _parts + (i,)) for i, v in enumerate(doc)]
    if doc is None or isinstance(doc, (bool, str)):
        return doc
    if isinstance(doc, int):
        return doc
    if isinstance(doc, float):
        if not math.isfinite(doc):
            raise NonFiniteResultError(f"{_path(_parts)} is {float(doc)!r}: a non-finite result is never written as data")
        return doc
    np = sys.modules.get("numpy")
    if np is not None:
        if isinstance(doc, np.ndarray):
            return plain(doc.tolist(), reasons, _parts)
        if isinstance(doc, np.bool_):
            return bool(doc)
        if isinstance(doc, np.integer):
            return int(doc)
        if isinstance(doc, np.floating):
            return plain(float(doc), reasons, _parts)
        if isinstance(doc, np.complexfloating):
            raise TypeError(f"{_path(_parts)}: a complex number has no JSON form")
    raise TypeError(f"{_path(_parts)}: {type(doc).__name__} has no JSON form")


def dumps(doc, *, default=None, **kwargs) -> str:
    """``doc`` as strict JSON text (``json.dumps`` keywords such as ``indent``, ``sort_keys``, ``separators``).

    ``default(obj)`` (optional) converts objects :func:`plain` does not know (e.g. ``str`` for paths)."""
    if default is not None:
        doc = _with_default(doc, default)
    reasons: dict = {}
    out = plain(doc, reasons)
    if reasons:
        if not isinstance(out, dict):
            raise TypeError("absent values need a JSON object at the top to state their reasons")
        out = {**out, NULL_REASONS: {**out.get(NULL_REASONS, {}), **reasons}}
    kwargs.pop("allow_nan", None)
    return json.dumps(out, allow_nan=False, **kwargs)


def _with_default(doc, default):
    if isinstance(doc, dict):
        return {k: _with_default(v, default) for k, v in doc.items()}
    if isinstance(doc, (list, tuple)):
        return [_with_default(v, default) for v in doc]
    np = sys.modules.get("numpy")
    known = (absent, bool, int, float, str, type(None)) + ((np.ndarray, np.generic) if np is not None else ())
    return doc if isinstance(doc, known) else default(doc)


#: Most digits of an integer read from JSON: a count, an index or a seed (< 2**63) has at most 19; 10**400 has no float.
MAX_INT_DIGITS = 30


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not JSON")


def _float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):   # 1e400 parses to inf
        raise InputError(f"the number {text[:40]} is out of float64's range")
    return x


def _int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise InputError(f"an integer of {len(text.lstrip('-'))} digits is out of range (at most {MAX_INT_DIGITS})")
    return int(text)


def loads(text: str, where: str = "JSON text"):
    """Parse strict JSON ``text`` (nesting bounded first; NaN/Infinity, numbers beyond float64 and integers of more
    than :data:`MAX_INT_DIGITS` digits refused): InputError naming ``where``."""
    check_nesting(text, where, "json")
    try:
        return json.loads(text, parse_constant=_refuse_constant, parse_float=_float, parse_int=_int)
    except RecursionError:  # pragma: no cover - check_nesting bounds the depth first
        raise InputError(f"{where}: nested too deeply") from None
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except ValueError as exc:
        raise InputError(f"{where}: not valid JSON: {exc}") from None
