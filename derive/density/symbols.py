"""Symbols shared by the density modules: the angle ``t`` of eq. (28) and the harmonics a_m, b_m."""

from __future__ import annotations

import sympy as sp

from grainmech.derive.average import HARMONIC_SYMBOLS

#: The angle of the contact normal ``n = (cos t, sin t)``, eq. (28).
t = sp.Symbol("t", real=True)

#: exponentially scaled I_nu, evaluated by ``grainmech.derive.numerics.ive``; named with a leading underscore, which no
#: parameter of a density can have, so that a parameter named ``ive`` does not shadow it in the lambdified code
IVE = sp.Function("_ive")


def harmonic_symbol(kind: str, m: int) -> sp.Symbol:
    """``a_m`` (kind 'a') or ``b_m`` (kind 'b'): the symbols of ``grainmech.derive.average`` for m <= 6."""
    if m in HARMONIC_SYMBOLS:
        return HARMONIC_SYMBOLS[m][0 if kind == "a" else 1]
    return sp.Symbol(f"{kind}{m}", real=True)
