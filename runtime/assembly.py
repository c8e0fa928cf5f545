"""Immutable grain assemblies (Section 3.1, Section 4): disks in a periodic cell.

Units: mm.  An :class:`Assembly` is a frozen dataclass of numpy arrays.

(Builders, validation and IO are being filled in; this file fixes the
interface the rest of the runtime codes against.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Assembly:
    """Disks in a periodic cell.

    Attributes
    ----------
    centres : [n, 2] float, mm, inside the cell (fractional coordinates in [0, 1)).
    radii : [n] float, mm, positive.
    cell : [2, 2] float, mm; the *columns* are the two lattice vectors of the
        periodic cell (``diag(Lx, Ly)`` for the rectangular cells of the builders).
    name : str, a label for reports.
    boundary : [n] bool or None.  The assembly's own set of boundary grains for
        the ``paper`` boundary mode (the paper's shaded figure); None means the
        default rule (grains with a contact crossing the cell edge).
    anchor_branch : [n, 2] float or None.  For non-boundary grains that the
        ``paper`` mode prescribes (immediate neighbours of the boundary), the
        branch vector ``l`` from the adjacent boundary grain used in
        ``gamma.l`` and ``J = l l / 2`` (eqs. 3-4); NaN rows elsewhere.  None
        means the default deterministic rule of ``runtime.experiments``.
    """

    centres: np.ndarray
    radii: np.ndarray
    cell: np.ndarray
    name: str = "assembly"
    boundary: np.ndarray | None = None
    anchor_branch: np.ndarray | None = None

    @property
    def n_grains(self) -> int:
        return int(self.radii.shape[0])

    @property
    def area(self) -> float:
        """Cell area in mm^2 (= volume in mm^3 at the conventions' 1 mm thickness)."""
        return float(abs(np.linalg.det(self.cell)))
