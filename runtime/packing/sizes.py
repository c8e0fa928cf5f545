"""Section 4.2's tridisperse size distribution: radii, number fractions, counts."""

from __future__ import annotations

import numpy as np

#: Section 4.2: radii (mm) and their number fractions
TRIDISPERSE_RADII = (0.019, 0.022, 0.028)
TRIDISPERSE_FRACTIONS = (0.52, 0.26, 0.22)


def tridisperse_counts(n_grains: int) -> np.ndarray:
    """Grains of each radius: ``n * (0.52, 0.26, 0.22)`` rounded by largest remainder (ties to
    the smaller radius), so the counts sum to ``n_grains``."""
    exact = np.array(TRIDISPERSE_FRACTIONS) * n_grains
    counts = np.floor(exact + 1e-9).astype(int)
    rem = exact - counts
    order = np.argsort(-np.round(rem, 9), kind="stable")
    counts[order[: n_grains - counts.sum()]] += 1
    return counts
