"""The disk diameter the paper's printed A of assemblies B and C implies (Table 1).

The paper does not state the diameter of the disks of A, B, C.  C^M and C^m do not depend on
it; A scales with ``d^2``.  :func:`implied_diameter` fits one factor ``d^2`` with
``printed ~ d^2 x ours(d = 1 mm)`` over the printed non-zero A entries: the median of the ratios,
so that one mis-printed entry cannot move it.
"""

from __future__ import annotations

import math

import numpy as np

from grainmech.derive import notation
from grainmech.derive import paper_tables

#: rows of the minimal periodic cells of A, B, C (conventions: 1 x 2, 2 x 4, 2 x 6 sites)
PAPER_ROWS = {"A": 2, "B": 4, "C": 6}
#: an entry farther than this (relative) from the fitted factor is an outlier of the fit
OUTLIER = 0.05


def fit_scale(pairs: list[tuple[float, float]], outlier: float = OUTLIER) -> tuple[float, float, list[int]]:
    """Robust factor f with ``paper ~ f * ours`` over ``(paper, ours)`` pairs: the median of the ratios,
    the largest relative misfit of the entries within ``outlier`` of it, and the outliers' indices."""
    p = np.array([a for a, _ in pairs])
    o = np.array([b for _, b in pairs])
    f = float(np.median(p / o))
    rel = np.abs(f * o - p) / np.abs(p)
    out = [int(k) for k in np.flatnonzero(rel > outlier)]
    inl = rel[rel <= outlier]
    return f, float(inl.max()) if inl.size else float("nan"), out


def implied_diameter(name: str, A_at_1mm: np.ndarray, printed=None) -> dict | None:
    """The diameter (mm) at which our A of assembly ``name`` (``A_at_1mm`` [8, 8] kN, computed at
    d = 1 mm) best matches Table 1; None for assembly A (Table 1 prints A = 0 there).

    Returns ``{"d": mm, "d2": factor, "n": entries used, "misfit": largest relative misfit of the
    agreeing entries, "outliers": [component names], "cell_height": mm}``.
    """
    printed = paper_tables.load() if printed is None else printed
    comps = [(c, pv) for c, pv in paper_tables.lookup(printed, 1, name).items()
             if c.startswith("A_") and pv.value != 0]
    if not comps:
        return None
    pairs = []
    for comp, pv in comps:
        _, i, j = notation.parse_component(comp)
        pairs.append((pv.value, 1e3 * float(A_at_1mm[i, j])))  # Table 1's A is printed in N
    d2, misfit, outliers = fit_scale(pairs)
    d = math.sqrt(d2)
    return {"d": d, "d2": d2, "n": len(pairs), "misfit": misfit, "outliers": [comps[k][0] for k in outliers],
            "cell_height": PAPER_ROWS[name] * math.sqrt(3) / 2 * d}
