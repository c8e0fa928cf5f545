"""Builders of 2-D assemblies: the hexagonal lattice, assemblies A, B, C of Section 4.1, periodic tiling."""

from __future__ import annotations

import numpy as np

from grainmech.runtime.assembly.core import Assembly
from grainmech.runtime.assembly.limits import check_grains

SQRT3 = float(np.sqrt(3.0))


def hexagonal_sites(i: np.ndarray, j: np.ndarray, diameter: float) -> np.ndarray:
    """Centres of hexagonal-lattice sites ``(i, j)``: ``((i + (j mod 2)/2) d, j (sqrt 3/2) d)`` (conventions)."""
    i = np.asarray(i, dtype=float)
    j = np.asarray(j)
    return np.stack([(i + (j % 2) / 2.0) * diameter, j * (SQRT3 / 2.0) * diameter], axis=-1)


def _lattice(nx: int, ny: int, diameter: float, vacancies=(), name="hexagonal"):
    for v, what in ((nx, "nx"), (ny, "ny")):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"hexagonal cell: {what} must be an integer, got {v!r}")
    if nx < 1 or ny < 2 or ny % 2:
        raise ValueError(f"hexagonal cell needs nx >= 1 and an even ny >= 2 (rows alternate); got nx={nx}, ny={ny}")
    if isinstance(diameter, bool) or not isinstance(diameter, (int, float, np.integer, np.floating)) \
            or not (diameter > 0 and np.isfinite(diameter)):
        raise ValueError(f"diameter must be a positive finite number of mm, got {diameter!r}")
    check_grains(int(nx) * int(ny), f"hexagonal cell {nx} x {ny}", identify=False)  # before anything is allocated
    jj, ii = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    keep = np.ones(ii.size, dtype=bool)
    if len(vacancies):
        vac = np.asarray(vacancies, dtype=np.int64).reshape(-1, 2)
        keep = ~np.isin(jj * np.int64(nx) + ii, vac[:, 1] * np.int64(nx) + vac[:, 0])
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
    try:
        rx, ry = repeat
    except (TypeError, ValueError):
        raise ValueError(f"repeat must be two positive integers, got {repeat!r}") from None
    if any(isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1 for r in (rx, ry)):
        raise ValueError(f"repeat must be two positive integers, got {repeat!r}")
    rx, ry = int(rx), int(ry)
    lay = PAPER_LAYOUTS[key]
    nx, ny = lay["cell"]
    check_grains(nx * rx * ny * ry, f"paper assembly {key} repeat [{rx}, {ry}]", identify=False)
    p, q = np.meshgrid(np.arange(rx), np.arange(ry), indexing="ij")
    vac = [np.stack([a + nx * p.ravel(), b + ny * q.ravel()], 1) for (a, b) in lay["vacancies"]]
    ii, jj, x, cell = _lattice(nx * rx, ny * ry, diameter, np.concatenate(vac) if vac else ())
    boundary = np.ones(len(x), dtype=bool)
    anchor = np.full((len(x), 2), np.nan)
    site = (ii % nx) * ny + (jj % ny)          # the site of each grain in the unit cell, as one integer
    for (a, b), branch in lay["inner"].items():  # a loop over the (at most 3) inner sites, not over grains
        sel = site == a * ny + b
        boundary[sel] = False
        anchor[sel] = np.asarray(branch) * diameter
    label = key if (rx, ry) == (1, 1) else f"{key} x{rx}x{ry}"
    return Assembly(centres=x, radii=np.full(len(x), diameter / 2.0), cell=cell, name=label,
                    boundary=boundary, anchor_branch=anchor)


def tile(assembly: Assembly, nx: int, ny: int, nz: int = 1) -> Assembly:
    """The periodic supercell of ``nx`` x ``ny`` (x ``nz`` in 3-D) copies of ``assembly``'s cell.

    Copy ``(p, q[, r])`` holds grains ``((r ny + q) nx + p) n .. + n - 1`` at ``centre + p a_1 + q a_2
    [+ r a_3]`` (``a_i`` the cell's columns); the cell becomes ``[nx a_1, ny a_2[, nz a_3]]``.  A
    contact that crossed the original cell's edge joins two neighbouring copies, so the supercell
    has exactly as many times the contacts as copies and, in the periodic and affine modes, the same
    tensors per unit volume.  An explicit ``boundary`` set and ``anchor_branch`` are repeated
    in every copy (as :func:`paper_assembly` does with ``repeat``).  Used to build 1e6-grain
    assemblies from a jammed 1e5-grain packing in seconds instead of hours of relaxation.
    """
    reps = (nx, ny, nz)
    for v, what in zip(reps, ("nx", "ny", "nz")):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"tile: {what} must be an integer >= 1, got {v!r}")
    dim = assembly.dim
    if dim == 2 and nz != 1:
        raise ValueError(f"tile: a 2-D assembly has no third direction, got nz={nz!r}")
    reps = tuple(int(r) for r in reps[:dim])
    copies = int(np.prod(reps))
    check_grains(assembly.n_grains * copies, f"tile {' x '.join(map(str, reps))} of {assembly.n_grains} grains",
                 identify=False)
    # copy index c = p + nx (q + ny r): p varies fastest
    idx = np.stack(np.unravel_index(np.arange(copies), reps[::-1])[::-1], axis=1).astype(float)
    shift = idx @ assembly.cell.T  # [copies, dim]
    centres = (assembly.centres[None, :, :] + shift[:, None, :]).reshape(-1, dim)
    rep = lambda a: None if a is None else np.tile(a, (copies,) + (1,) * (a.ndim - 1))  # noqa: E731
    label = "x".join(map(str, reps))
    return Assembly(centres=centres, radii=np.tile(assembly.radii, copies),
                    cell=assembly.cell @ np.diag([float(r) for r in reps]),
                    name=f"{assembly.name} tiled {label}" if copies != 1 else assembly.name,
                    boundary=rep(assembly.boundary), anchor_branch=rep(assembly.anchor_branch))
