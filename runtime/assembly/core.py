"""The Assembly record (Section 3.1): disks or spheres in a periodic cell, validated on construction.

Units: mm.  An :class:`Assembly` is a frozen dataclass of read-only numpy arrays, validated on
construction (shapes, finite values, positive radii, a nonsingular cell, centres inside the cell,
no duplicate grains).  Its dimension (2: disks in a plane of thickness 1 mm; 3: spheres) is the
number of columns of ``centres`` and is a parameter of everything downstream.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grainmech.runtime.bounds import magnitudes

#: fractional coordinates may exceed [0, 1) by this much (round-off of builders)
FRACTION_TOL = 1e-9
#: two centres closer than this times the smallest radius are the same disk
DUPLICATE_TOL = 1e-9


def image_offsets(dim: int) -> np.ndarray:
    """The ``3^dim`` periodic image offsets in {-1, 0, 1}^dim [3^dim, dim], row-major, so the zero
    offset is the middle row (index ``3^dim // 2``)."""
    grids = np.meshgrid(*([np.array([-1.0, 0.0, 1.0])] * dim), indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def cell_widths(cell) -> np.ndarray:
    """[dim] distances between the opposite faces of the periodic cell (mm): ``1 / |row i of cell^-1|``, since a
    change of 1 in fractional coordinate ``i`` needs at least that distance."""
    return 1.0 / np.linalg.norm(np.linalg.inv(np.asarray(cell, dtype=float)), axis=1)


def check_images(radii, cell, where: str) -> None:
    """ValueError if a grain's diameter exceeds the cell's smallest width.

    The contact search (``find_contacts``) and the duplicate check look at the ``3^dim`` nearest copies of
    the cell (offsets -1, 0, 1).  Grains ``i, j`` (fractional coordinates in [0, 1)) at an offset of 2 or
    more along axis ``k`` are more than the width ``w_k`` apart, so no contact is missed exactly when
    ``R_i + R_j <= w_min`` for every pair, which ``2 max R <= w_min`` guarantees.  A larger grain overlaps
    images the search does not see (a grain of radius 3 in a 1 x 1 cell overlaps about 110 of its own)."""
    r = np.asarray(radii, dtype=float)
    if r.size == 0:
        return
    w = float(np.min(cell_widths(cell)))
    d = 2.0 * float(np.max(r))
    if d > w * (1.0 + 1e-9):
        g = int(np.argmax(r))
        raise ValueError(f"{where}: grain {g} has diameter {d:g} mm, more than the periodic cell's smallest width "
                         f"{w:g} mm: it would overlap periodic images beyond the nearest cells, which the contact "
                         "search does not see; enlarge the cell (tile it) or shrink the grains")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


def _float_array(value, what: str, shape_text: str, ndim: int, last: int | None = None) -> np.ndarray:
    # real numbers only: complex values would lose their imaginary part, strings and booleans are not lengths
    try:
        raw = np.asarray(value) if not isinstance(value, np.ndarray) else value
    except (TypeError, ValueError, RecursionError) as exc:
        raise ValueError(f"{what} must be a numeric array {shape_text}: {exc}") from None
    if raw.dtype.kind not in "iuf" and not (raw.dtype.kind == "O" and raw.size == 0):
        kind = {"c": "complex", "b": "boolean", "U": "text", "S": "bytes", "O": "non-numeric"}.get(raw.dtype.kind,
                                                                                              str(raw.dtype))
        raise ValueError(f"{what} must be a real numeric array {shape_text}, got {kind} values (dtype {raw.dtype})")
    try:
        a = np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be a numeric array {shape_text}: {exc}") from None
    if a.ndim != ndim or (last is not None and a.shape[-1] != last):
        raise ValueError(f"{what} must have shape {shape_text}, got {list(a.shape)}")
    return a


class Grains:
    """``n_grains`` and ``dim`` of a record of grains with ``centres`` [n, dim] and ``radii`` [n] (an
    :class:`Assembly`, the mechanics' ``System``): the dimension is data, never guessed elsewhere."""

    @property
    def n_grains(self) -> int:
        return int(self.radii.shape[0])

    @property
    def dim(self) -> int:
        """2 (disks) or 3 (spheres): the number of columns of ``centres``."""
        return int(self.centres.shape[1])


@dataclass(frozen=True)
class Assembly(Grains):
    """Disks (``dim = 2``) or spheres (``dim = 3``) in a periodic cell.

    Attributes
    ----------
    centres : [n, dim] float, mm, inside the cell (fractional coordinates in [0, 1)).
    radii : [n] float, mm, positive.
    cell : [dim, dim] float, mm; the *columns* are the lattice vectors of the
        periodic cell (``diag(Lx, Ly)`` for the rectangular cells of the 2-D builders).
    name : str, a label for reports.
    boundary : [n] bool or None.  The assembly's own set of boundary grains for
        the ``paper`` boundary mode (the paper's shaded figure); None means the
        default rule (grains with a contact crossing the cell edge).
    anchor_branch : [n, dim] float or None.  For non-boundary grains that the
        ``paper`` mode prescribes (immediate neighbours of the boundary), the
        branch vector ``l`` from the adjacent boundary grain used in
        ``gamma.l`` and ``J = l l / 2`` (eqs. 3-4); NaN rows elsewhere.  None
        means the default deterministic rule of ``grainmech.runtime.mechanics.experiments``.

    Construction validates every field and stores read-only copies of the
    arrays, so an Assembly cannot change after it is made.  A centre may lie
    outside [0, 1) by at most ``FRACTION_TOL`` in fractional coordinates.
    Raises ValueError naming the field, the grain index and what is wrong.
    """

    centres: np.ndarray
    radii: np.ndarray
    cell: np.ndarray
    name: str = "assembly"
    boundary: np.ndarray | None = None
    anchor_branch: np.ndarray | None = None

    def __post_init__(self):
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731  (frozen dataclass)
        if not isinstance(self.name, str):
            raise ValueError(f"name must be a str, got {type(self.name).__name__}")
        cell = _float_array(self.cell, "cell", "[d, d] (d = 2 or 3)", 2)
        if cell.shape not in ((2, 2), (3, 3)):
            raise ValueError(f"cell must have shape [2, 2] (disks) or [3, 3] (spheres), got {list(cell.shape)}")
        dim = cell.shape[0]
        if not np.all(np.isfinite(cell)):
            raise ValueError(f"cell must be finite, got {cell.tolist()}")
        magnitudes("cell (mm)", cell)
        scale = float(np.prod(np.linalg.norm(cell, axis=0)))
        det = float(np.linalg.det(cell))
        if not scale > 0 or abs(det) <= 1e-12 * scale:
            raise ValueError(f"cell is singular (its columns are the lattice vectors): {cell.tolist()}")
        radii = _float_array(self.radii, "radii", "[n]", 1)
        n = radii.shape[0]
        if n < 1:
            raise ValueError("an assembly needs at least one grain")
        centres = _float_array(self.centres, "centres", f"[n, {dim}] (n = {n} radii, a [{dim}, {dim}] cell)", 2, dim)
        if centres.shape[0] != n:
            raise ValueError(f"centres has {centres.shape[0]} rows but radii has {n} entries")
        bad = np.flatnonzero(~np.isfinite(radii))
        if bad.size:
            raise ValueError(f"radius of grain {bad[0]} is not finite ({float(radii[bad[0]])!r})")
        bad = np.flatnonzero(radii <= 0)
        if bad.size:
            raise ValueError(f"radius of grain {bad[0]} must be positive, got {float(radii[bad[0]])!r}")
        bad = np.flatnonzero(~np.all(np.isfinite(centres), axis=1))
        if bad.size:
            raise ValueError(f"centre of grain {bad[0]} is not finite ({centres[bad[0]].tolist()})")
        magnitudes("radius (mm)", radii, "grain", floor=True)
        magnitudes("centres (mm)", centres, "grain, coordinate")
        frac = np.linalg.solve(cell, centres.T).T
        out = (frac < -FRACTION_TOL) | (frac >= 1.0 + FRACTION_TOL)
        bad = np.flatnonzero(out.any(axis=1))
        if bad.size:
            k = bad[0]
            raise ValueError(
                f"centre of grain {k} {centres[k].tolist()} is outside the cell (fractional coordinates "
                f"{frac[k].tolist()}, expected in [0, 1)); {bad.size} grain(s) outside")
        self._check_duplicates(centres, radii, cell)
        check_images(radii, cell, "assembly")
        boundary = self.boundary
        if boundary is not None:
            boundary = np.asarray(boundary)
            if boundary.dtype != bool:
                raise ValueError(f"boundary must be a bool array [n], got dtype {boundary.dtype}")
            if boundary.shape != (n,):
                raise ValueError(f"boundary must have shape [{n}], got {list(boundary.shape)}")
            boundary = _readonly(boundary)
        anchor = self.anchor_branch
        if anchor is not None:
            anchor = _float_array(anchor, "anchor_branch", f"[{n}, {dim}]", 2, dim)
            if anchor.shape[0] != n:
                raise ValueError(f"anchor_branch must have shape [{n}, {dim}], got {list(anchor.shape)}")
            bad = np.flatnonzero(np.isinf(anchor).any(axis=1))
            if bad.size:
                raise ValueError(f"anchor_branch of grain {bad[0]} is infinite (use NaN rows for 'none')")
            anchor = _readonly(anchor)
        put("centres", _readonly(centres))
        put("radii", _readonly(radii))
        put("cell", _readonly(cell))
        put("boundary", boundary)
        put("anchor_branch", anchor)

    @staticmethod
    def _check_duplicates(centres, radii, cell):
        """Two centres closer than ``DUPLICATE_TOL * min(radii)`` (periodic distance) are an error."""
        from scipy.spatial import cKDTree

        eps = DUPLICATE_TOL * float(radii.min())
        n, dim = centres.shape
        # identical centres first, by sorting (O(n log n)): a k-d tree of many coincident points cannot split its
        # leaves and would compare every pair
        order = np.lexsort(centres.T[::-1])
        same = np.flatnonzero(np.all(centres[order[1:]] == centres[order[:-1]], axis=1))
        if same.size:
            a, b = sorted((int(order[same[0]]), int(order[same[0] + 1])))
            raise ValueError(f"grains {a} and {b} are duplicates: both centred at {centres[a].tolist()} "
                             f"({same.size} coincident centre(s) in all)")
        offs = image_offsets(dim)
        images = (centres[None, :, :] + (offs @ cell.T)[:, None, :]).reshape(-1, dim)
        # nearest two images of every centre: one is the grain itself (distance 0)
        dist, idx = cKDTree(images).query(centres, k=2)
        own = (offs.shape[0] // 2) * n + np.arange(n)  # the unshifted copy: offset 0 is the middle image
        other = np.where(idx[:, 0] == own, idx[:, 1], idx[:, 0])
        d_other = np.where(idx[:, 0] == own, dist[:, 1], dist[:, 0])
        bad = np.flatnonzero(d_other < eps)
        if bad.size:
            a = int(bad[0])
            img, b = divmod(int(other[a]), n)
            if b == a:
                raise ValueError(f"grain {a} coincides with its own periodic image: the cell is too small")
            raise ValueError(
                f"grains {min(a, b)} and {max(a, b)} are duplicates: centres {centres[a].tolist()} and "
                f"{centres[b].tolist()} closer than {eps:g} mm (periodic distance)")

    @property
    def area(self) -> float:
        """Cell area in mm^2 of a 2-D assembly (= volume in mm^3 at the conventions' 1 mm thickness)."""
        if self.dim != 2:
            raise ValueError(f"a {self.dim}-D assembly has a volume, not an area: use Assembly.volume")
        return float(abs(np.linalg.det(self.cell)))

    @property
    def volume(self) -> float:
        """Cell volume in mm^3: the area times the 1 mm thickness in 2-D, ``|det cell|`` in 3-D."""
        return float(abs(np.linalg.det(self.cell)))

    @property
    def packing_fraction(self) -> float:
        """Area fraction ``sum pi R^2 / area`` (2-D) or volume fraction ``sum 4/3 pi R^3 / V`` (3-D);
        overlaps counted twice."""
        if self.dim == 2:
            return float(np.pi * np.sum(self.radii**2) / self.volume)
        return float(4.0 / 3.0 * np.pi * np.sum(self.radii**3) / self.volume)
