"""Input ranges and the finiteness of results: one rule for every public function and command.

Inputs (:func:`number`, :func:`magnitudes`, :func:`count`)
    A dimensional input (a stiffness in kN/mm or kN mm, a length or radius in mm, a density in
    kg/m^3, a wave number in 1/mm) and a model parameter has a magnitude of at most
    :data:`MAX_MAGNITUDE` = 1e30, and a positive quantity that divides (a radius, a density, a
    positive scalar option) at least :data:`MIN_MAGNITUDE` = 1e-30.  Why: the quantities the model
    forms are products of at most about ten inputs (C^M ~ K l^2 / V, A ~ K l^4 / V, the squared
    entries of an SVD or an eigensolver's norms (K l^2)^2, a mass ``rho R^2`` and a rotational
    inertia ``rho R^4`` with the unit factor 1e-12, omega^2 = K / m), so that with every factor
    within 1e+-30 they stay within 1e+-300, inside float64's range (1.8e308, 2.2e-308), with no
    overflow to inf and no underflow of a mass to 0.  Beyond the range float64 gives inf and NaN
    (``identify --kn 1e308``), or LAPACK fails to converge with a message that names no input.
    Booleans are refused where a number is expected (``rho=True`` is not a density), and integers
    too large for a float (``10**400``) are refused with the bound, not an OverflowError.
    :func:`count` bounds the sizes and counts of a plan (grain counts, seeds, members, workers,
    wave vectors, quadrature angles) before anything is allocated.

Results (:func:`finite_result`)
    A tensor, a frequency or a constant that holds NaN or inf is a
    :class:`grainmech.errors.NonFiniteResultError` naming the quantity and the inputs that led
    to it, raised at the boundary of the public function that would return it.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from grainmech.errors import InputError, NonFiniteResultError

#: Largest magnitude of any dimensional input or model parameter.
MAX_MAGNITUDE = 1e30
#: Smallest non-zero magnitude of any dimensional input or model parameter.
MIN_MAGNITUDE = 1e-30

RANGE_TEXT = (f"of magnitude at most {MAX_MAGNITUDE:g} (and, if positive, at least {MIN_MAGNITUDE:g}), so that the "
              "products of up to ten inputs the model forms stay within float64's range (1e+-300)")


def show_value(value) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**20:
        return f"an integer of {len(str(abs(value)))} digits"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def number(name: str, value, *, positive: bool = False, nonnegative: bool = False, unit: str = "") -> float:
    """``value`` as a float if it is a real number (not a bool) within the range of the module docstring;
    InputError naming ``name`` otherwise.  ``positive``: > 0; ``nonnegative``: >= 0."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.integer, np.floating)):
        raise InputError(f"{name} must be a real number{unit}, got {show_value(value)} ({type(value).__name__})")
    if isinstance(value, numbers.Integral) and abs(int(value)) > MAX_MAGNITUDE:
        raise InputError(f"{name} = {show_value(value)} is out of range: it must be {RANGE_TEXT}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{name} must be a finite number{unit}, got {x!r}")
    if positive and not x > 0:
        raise InputError(f"{name} must be positive{unit}, got {x!r}")
    if nonnegative and not x >= 0:
        raise InputError(f"{name} must be >= 0{unit}, got {x!r}")
    if abs(x) > MAX_MAGNITUDE or (positive and x < MIN_MAGNITUDE):
        raise InputError(f"{name} = {x!r}{unit} is out of range: it must be {RANGE_TEXT}")
    return x


def magnitudes(name: str, values, what: str = "entry", floor: bool = False) -> None:
    """InputError naming ``name`` and the first offending ``what`` (index) of a finite float array of magnitude above
    :data:`MAX_MAGNITUDE` or, with ``floor`` (positive quantities that divide: radii), non-zero below
    :data:`MIN_MAGNITUDE`.  Without ``floor`` tiny entries pass: a computed tensor holds round-off (1e-33) where
    it is zero, and a tiny factor underflows towards 0, never to inf or NaN."""
    a = np.abs(np.asarray(values, dtype=float))
    bad = (a > MAX_MAGNITUDE) | ((a != 0) & (a < MIN_MAGNITUDE) if floor else np.zeros(a.shape, dtype=bool))
    if bad.any():
        i = np.unravel_index(int(np.argmax(bad)), a.shape)
        where = f" ({what} {i[0] if len(i) == 1 else list(map(int, i))})" if a.ndim else ""
        raise InputError(f"{name}{where} = {float(np.asarray(values, dtype=float)[i])!r} is out of range: "
                         f"it must be {RANGE_TEXT}")


def count(name: str, value, minimum: int = 1, maximum: int | None = None, why: str = "") -> int:
    """``value`` as an int if it is an integer (not a bool, not a float) in [minimum, maximum]; InputError naming
    ``name``, the bound and ``why`` otherwise.  Safe for any int (``10**400``)."""
    want = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, np.integer)):
        raise InputError(f"{name} must be {want}, got {show_value(value)}")
    v = int(value)
    if v < minimum:
        raise InputError(f"{name} must be {want}, got {show_value(v)}")
    if maximum is not None and v > maximum:
        raise InputError(f"{name} = {show_value(v)} is more than the {maximum:,} grainmech accepts"
                         + (f" ({why})" if why else ""))
    return v


def finite_result(quantity: str, values, inputs: str = "") -> None:
    """NonFiniteResultError naming ``quantity`` and ``inputs`` if ``values`` (an array, a number, or a dict or
    sequence of them; None entries are absent values and pass) holds NaN or inf."""
    if values is None:
        return
    if isinstance(values, dict):
        for k, v in values.items():
            finite_result(f"{quantity}[{k!r}]" if quantity else str(k), v, inputs)
        return
    try:
        a = np.asarray(values)
    except ValueError:      # a ragged sequence (arrays of different shapes, None beside an array): numpy refuses it
        a = None
    if a is None or a.dtype.kind == "O":
        for i, v in enumerate(values):
            finite_result(f"{quantity}[{i}]", v, inputs)
        return
    if a.dtype.kind not in "fc":
        return
    bad = ~np.isfinite(a)
    if bad.any():
        i = np.unravel_index(int(np.argmax(bad)), a.shape)
        at = f" at {list(map(int, i))}" if a.ndim else ""
        raise NonFiniteResultError(f"{quantity} has {int(bad.sum())} non-finite entr{'y' if bad.sum() == 1 else 'ies'} "
                                   f"({a[i].item()!r}{at})" + (f" for {inputs}" if inputs else "")
                                   + "; a non-finite result is never returned as data")


def describe(**inputs) -> str:
    """``name=value, ...`` of the inputs behind a result, arrays as their range (for :func:`finite_result`)."""
    parts = []
    for k, v in inputs.items():
        if v is None:
            continue
        a = np.asarray(v) if not isinstance(v, str) else None
        if a is not None and a.ndim and a.dtype.kind in "iuf" and a.size:
            parts.append(f"{k} in [{float(a.min()):g}, {float(a.max()):g}]")
        else:
            parts.append(f"{k}={v!r}" if not isinstance(v, float) else f"{k}={v:g}")
    return ", ".join(parts)
