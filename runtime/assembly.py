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


SQRT3 = float(np.sqrt(3.0))


def hexagonal_sites(i: np.ndarray, j: np.ndarray, diameter: float) -> np.ndarray:
    """Centres of hexagonal-lattice sites ``(i, j)``: ``((i + (j mod 2)/2) d, j (sqrt 3/2) d)`` (conventions)."""
    i = np.asarray(i, dtype=float)
    j = np.asarray(j)
    return np.stack([(i + (j % 2) / 2.0) * diameter, j * (SQRT3 / 2.0) * diameter], axis=-1)


def _lattice(nx: int, ny: int, diameter: float, vacancies=(), name="hexagonal"):
    if nx < 1 or ny < 2 or ny % 2:
        raise ValueError(f"hexagonal cell needs nx >= 1 and an even ny >= 2 (rows alternate); got nx={nx}, ny={ny}")
    if not (diameter > 0 and np.isfinite(diameter)):
        raise ValueError(f"diameter must be a positive finite number of mm, got {diameter!r}")
    jj, ii = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    vac = set(vacancies)
    keep = np.array([(int(a), int(b)) not in vac for a, b in zip(ii, jj)], dtype=bool)
    cell = np.diag([nx * diameter, ny * (SQRT3 / 2.0) * diameter])
    return ii[keep], jj[keep], hexagonal_sites(ii[keep], jj[keep], diameter), cell


def hexagonal(nx: int, ny: int, diameter: float = 1.0) -> Assembly:
    """Hexagonal close packing of equal disks, ``nx`` x ``ny`` sites, periodic (assembly A for 1 x 2)."""
    _, _, x, cell = _lattice(nx, ny, diameter)
    return Assembly(centres=x, radii=np.full(len(x), diameter / 2.0), cell=cell, name=f"hexagonal {nx}x{ny}")


#: Section 4.1 as inferred in the conventions: minimal periodic cell (sites), vacant sites,
#: and the grains the paper's shaded unit cell does not count as boundary grains, with the
#: branch vector l (in units of d) from their adjacent boundary grain.
PAPER_LAYOUTS = {
    "A": dict(cell=(1, 2), vacancies=(), inner={}),
    "B": dict(cell=(2, 4), vacancies=((0, 0),), inner={(1, 0): (0.5, SQRT3 / 2.0)}),
    "C": dict(cell=(2, 6), vacancies=((0, 0), (0, 3)),
              inner={(1, 0): (0.5, SQRT3 / 2.0), (1, 3): (0.5, SQRT3 / 2.0), (1, 1): (1.0, 0.0)}),
}


def paper_assembly(name: str, repeat: tuple[int, int] = (1, 1), diameter: float = 1.0) -> Assembly:
    """Assemblies A, B, C of Section 4.1 (Figure 3), with the paper's boundary set and branch vectors.

    ``repeat`` tiles the unit cell; every copy keeps its own boundary set (so the
    ``paper`` boundary mode sees the same unit cell repeated).  The paper does
    not state ``diameter``: C^M and C^m do not depend on it and A scales with
    its square (see the report for the value the tables imply).
    """
    key = str(name).upper()
    if key not in PAPER_LAYOUTS:
        raise ValueError(f"unknown paper assembly {name!r}; expected 'A', 'B' or 'C'")
    rx, ry = repeat
    if int(rx) != rx or int(ry) != ry or rx < 1 or ry < 1:
        raise ValueError(f"repeat must be two positive integers, got {repeat!r}")
    lay = PAPER_LAYOUTS[key]
    nx, ny = lay["cell"]
    vac = [(a + nx * p, b + ny * q) for (a, b) in lay["vacancies"] for p in range(rx) for q in range(ry)]
    ii, jj, x, cell = _lattice(nx * rx, ny * ry, diameter, vac)
    boundary = np.ones(len(x), dtype=bool)
    anchor = np.full((len(x), 2), np.nan)
    for k, (a, b) in enumerate(zip(ii, jj)):
        site = (int(a) % nx, int(b) % ny)
        if site in lay["inner"]:
            boundary[k] = False
            anchor[k] = np.asarray(lay["inner"][site]) * diameter
    label = key if (rx, ry) == (1, 1) else f"{key} x{rx}x{ry}"
    return Assembly(centres=x, radii=np.full(len(x), diameter / 2.0), cell=cell, name=label,
                    boundary=boundary, anchor_branch=anchor)
