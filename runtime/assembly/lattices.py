"""Cubic crystals of equal spheres in a periodic box: simple cubic, BCC, FCC (and diamond cubic).

Each builder takes ``nx, ny, nz`` conventional cubic cells and the sphere diameter ``d`` (mm);
the cubic cell edge ``a`` is chosen so that nearest neighbours touch (``|l| = d``) and no other
pair does:

===========  ===============================================  ==========  ===============  ============
lattice      sites of the conventional cell (units of ``a``)  ``a``       contacts/sphere  next pair
===========  ===============================================  ==========  ===============  ============
SC           (0, 0, 0)                                        d           6                sqrt 2 d
BCC          + (1/2, 1/2, 1/2)                                2 d/sqrt 3  8                1.155 d
FCC          (0,0,0), (0,1/2,1/2), (1/2,0,1/2), (1/2,1/2,0)   sqrt 2 d    12               1.414 d
diamond      FCC + the same shifted by (1/4, 1/4, 1/4)        4 d/sqrt 3  4                1.633 d
===========  ===============================================  ==========  ===============  ============

SC, BCC and FCC are Bravais lattices: every site is a centre of symmetry, so under a uniform
strain (or gradient of eq. 4) the forces on each sphere cancel and the periodic (relaxed) C^M
equals the affine one.  Diamond cubic is not: each site has four tetrahedral bonds and the
relaxed C^M is softer (the test of ``docs/experiments.md``).  :func:`with_vacancies` removes a
seeded random fraction of the sites (the 3-D benchmark's assemblies).  Sites are numbered cell by
cell, ``((k ny + j) nx + i) nb + s`` for cell ``(i, j, k)`` and basis site ``s``.
"""

from __future__ import annotations

import numpy as np

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.assembly.limits import check_grains

SQRT2 = float(np.sqrt(2.0))
SQRT3 = float(np.sqrt(3.0))

#: basis of each lattice in units of the cubic edge, and the edge in units of the diameter
_FCC = ((0.0, 0.0, 0.0), (0.0, 0.5, 0.5), (0.5, 0.0, 0.5), (0.5, 0.5, 0.0))
LATTICES: dict[str, tuple[tuple[tuple[float, float, float], ...], float]] = {
    "sc": (((0.0, 0.0, 0.0),), 1.0),
    "bcc": (((0.0, 0.0, 0.0), (0.5, 0.5, 0.5)), 2.0 / SQRT3),
    "fcc": (_FCC, SQRT2),
    "diamond": (_FCC + tuple((x + 0.25, y + 0.25, z + 0.25) for x, y, z in _FCC), 4.0 / SQRT3),
}
#: contacts per sphere of each lattice (nearest neighbours)
COORDINATION = {"sc": 6, "bcc": 8, "fcc": 12, "diamond": 4}


def _check_cells(kind: str, nx, ny, nz, diameter) -> None:
    for v, what in ((nx, "nx"), (ny, "ny"), (nz, "nz")):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{kind} crystal: {what} must be a positive integer (conventional cells), got {v!r}")
    if isinstance(diameter, bool) or not isinstance(diameter, (int, float, np.integer, np.floating)) \
            or not (diameter > 0 and np.isfinite(diameter)):
        raise ValueError(f"{kind} crystal: diameter must be a positive finite number of mm, got {diameter!r}")
    n = int(nx) * int(ny) * int(nz) * len(LATTICES[kind][0])
    check_grains(n, f"{kind} crystal {nx} x {ny} x {nz}", identify=False)  # before anything is allocated


def cubic_crystal(kind: str, nx: int, ny: int, nz: int, diameter: float = 1.0) -> Assembly:
    """``nx x ny x nz`` conventional cells of the cubic lattice ``kind`` ('sc', 'bcc', 'fcc', 'diamond')
    of equal spheres of diameter ``d``, nearest neighbours touching; centres [n, 3], cell diag(nx, ny, nz) a."""
    if kind not in LATTICES:
        raise ValueError(f"unknown cubic lattice {kind!r}; expected one of {', '.join(LATTICES)}")
    _check_cells(kind, nx, ny, nz, diameter)
    basis, edge = LATTICES[kind]
    a = edge * float(diameter)
    kk, jj, ii = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    cells = np.stack([ii.ravel(), jj.ravel(), kk.ravel()], axis=1).astype(float)      # [nc, 3]
    x = (cells[:, None, :] + np.asarray(basis)[None, :, :]).reshape(-1, 3) * a
    return Assembly(centres=x, radii=np.full(x.shape[0], float(diameter) / 2.0),
                    cell=np.diag([nx * a, ny * a, nz * a]), name=f"{kind} {nx}x{ny}x{nz}")


def simple_cubic(nx: int, ny: int, nz: int, diameter: float = 1.0) -> Assembly:
    """Simple cubic crystal, 6 contacts per sphere along the axes."""
    return cubic_crystal("sc", nx, ny, nz, diameter)


def bcc(nx: int, ny: int, nz: int, diameter: float = 1.0) -> Assembly:
    """Body-centred cubic crystal, 8 contacts per sphere along the cube diagonals."""
    return cubic_crystal("bcc", nx, ny, nz, diameter)


def fcc(nx: int, ny: int, nz: int, diameter: float = 1.0) -> Assembly:
    """Face-centred cubic crystal, 12 contacts per sphere along the face diagonals."""
    return cubic_crystal("fcc", nx, ny, nz, diameter)


def diamond(nx: int, ny: int, nz: int, diameter: float = 1.0) -> Assembly:
    """Diamond cubic crystal, 4 tetrahedral contacts per sphere (sites are not centres of symmetry)."""
    return cubic_crystal("diamond", nx, ny, nz, diameter)


def with_vacancies(assembly: Assembly, fraction: float, seed: int) -> Assembly:
    """The assembly with ``round(fraction n)`` sites removed, chosen by ``numpy.random.default_rng(seed)``;
    the remaining spheres keep their order."""
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float, np.floating)) \
            or not (0.0 <= fraction < 1.0):
        raise ValueError(f"vacancy fraction must be a number in [0, 1), got {fraction!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    n = assembly.n_grains
    k = int(round(fraction * n))
    drop = np.random.default_rng(int(seed)).choice(n, size=k, replace=False)
    keep = np.ones(n, dtype=bool)
    keep[drop] = False
    return Assembly(centres=assembly.centres[keep], radii=assembly.radii[keep], cell=assembly.cell,
                    name=f"{assembly.name} vacancies {fraction:g} seed {seed}")
