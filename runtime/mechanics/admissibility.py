"""Admissible grain-pair constants (eqs. 19, 33): the one rule every caller checks.

``K_n > 0``, ``K_s >= 0``, ``G >= 0`` and ``K_n K_s >= K_ns^2`` (the 2x2 contact matrix of
eq. 33 positive semi-definite).  The last test is written as ``|K_ns| <= sqrt(K_n) sqrt(K_s)``
so that constants near the float limit never overflow (``K_ns^2`` of 1e200 is inf), with the
relative tolerance :data:`PSD_RTOL` for constants that sit on the boundary up to round-off
(``K_ns = sqrt(K_n K_s)`` computed in floating point).  numpy only: scenes check their
constants before anything imports scipy.
"""

from __future__ import annotations

import numpy as np

#: Relative tolerance of the semi-definiteness test ``|K_ns| <= sqrt(K_n K_s) (1 + PSD_RTOL)``.
PSD_RTOL = 1e-12


def rules(k_n, k_s, k_ns, G) -> tuple[tuple[str, np.ndarray, str], ...]:
    """``(name, violated, rule)`` per rule, ``violated`` a bool array of the broadcast inputs."""
    k_n, k_s, k_ns, G = (np.asarray(v, dtype=float) for v in (k_n, k_s, k_ns, G))
    with np.errstate(invalid="ignore"):
        psd = np.abs(k_ns) > np.sqrt(np.maximum(k_n, 0.0)) * np.sqrt(np.maximum(k_s, 0.0)) * (1 + PSD_RTOL)
    return (("k_n", ~(k_n > 0), "K_n > 0"), ("k_s", ~(k_s >= 0), "K_s >= 0"), ("G", ~(G >= 0), "G >= 0"),
            ("k_ns", psd, "K_n K_s >= K_ns^2 (positive semi-definite contact stiffness)"))


def violations(k_n, k_s, k_ns, G) -> list[str]:
    """The rules that scalar constants break (empty when admissible), e.g. ``["K_s >= 0"]``."""
    return [rule for _, bad, rule in rules(k_n, k_s, k_ns, G) if bool(np.any(bad))]
