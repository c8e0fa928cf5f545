"""Symbols shared by the density modules: the angle ``t`` of eq. (28) and the harmonics a_m, b_m."""

from __future__ import annotations

import sympy as sp

from grainmech.derive.average import HARMONIC_SYMBOLS

#: The angle of the contact normal ``n = (cos t, sin t)``, eq. (28).
t = sp.Symbol("t", real=True)

IVE = sp.Function("ive")   # exponentially scaled I_nu, evaluated by scipy.special.ive


def harmonic_symbol(kind: str, m: int) -> sp.Symbol:
    """``a_m`` (kind 'a') or ``b_m`` (kind 'b'): the symbols of ``grainmech.derive.average`` for m <= 6."""
    if m in HARMONIC_SYMBOLS:
        return HARMONIC_SYMBOLS[m][0 if kind == "a" else 1]
    return sp.Symbol(f"{kind}{m}", real=True)
