"""Immutable grain assemblies (Section 3.1, Section 4): disks or spheres in a periodic cell.

Units: mm.  An :class:`Assembly` is a frozen dataclass of read-only numpy
arrays, validated on construction (shapes, finite values, positive radii,
a nonsingular cell, centres inside the cell, no duplicate grains).  Its
dimension (2: disks in a plane of thickness 1 mm; 3: spheres) is the number of
columns of ``centres`` and is a parameter of everything downstream.

Builders: :func:`hexagonal`, :func:`paper_assembly` (A, B, C of Section 4.1),
``grainmech.runtime.packing.tridisperse`` (Section 4.2), :func:`from_spec` (the CLI's
textual form).  IO: :func:`save` / :func:`load` for ``.npz`` and ``.json``.

The record and its validation are in ``core``, the 2-D builders in ``builders``, the sphere
crystals in ``lattices``, the files in ``io``, the command line's text in ``spec`` and the size
limits in ``limits``; every public name is importable from here.
"""

from __future__ import annotations

from grainmech.runtime.assembly.builders import PAPER_LAYOUTS, SQRT3, hexagonal, hexagonal_sites, paper_assembly, tile
from grainmech.runtime.assembly.core import DUPLICATE_TOL, FRACTION_TOL, Assembly, image_offsets
from grainmech.runtime.assembly.io import FORMAT, FORMAT_VERSION, JSON_BYTES_PER_GRAIN, load, save
from grainmech.runtime.assembly.spec import SPEC_HELP, from_spec

__all__ = ["Assembly", "image_offsets", "FRACTION_TOL", "DUPLICATE_TOL",
           "hexagonal", "hexagonal_sites", "paper_assembly", "tile", "PAPER_LAYOUTS", "SQRT3",
           "save", "load", "FORMAT", "FORMAT_VERSION", "JSON_BYTES_PER_GRAIN",
           "from_spec", "SPEC_HELP"]
