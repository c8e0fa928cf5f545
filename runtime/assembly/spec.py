"""The textual specification of an assembly for the command line (never evaluated)."""

from __future__ import annotations

from grainmech.runtime.assembly.builders import PAPER_LAYOUTS, hexagonal, paper_assembly
from grainmech.runtime.assembly.core import Assembly
from grainmech.runtime.assembly.io import load

#: the mean relative contact overlap of a packing spec without its OVERLAP field: that of the report's
#: packings (grainmech reproduce, Tables 2-4), so that a spec gives the packing the report shows
SPEC_OVERLAP = 1e-2

SPEC_HELP = ("an assembly: A | B | C (Section 4.1), hexagonal:NX:NY[:D], tridisperse:N:SEED[:OVERLAP] (Section "
             f"4.2; OVERLAP the mean relative contact overlap, default {SPEC_OVERLAP:g} as in the report, 1e-4 "
             "is the jamming onset), sc:NX:NY:NZ[:D] | bcc:NX:NY:NZ[:D] | fcc:NX:NY:NZ[:D] (sphere crystals, "
             "conventional cubic cells), spheres:N:SEED[:OVERLAP] (jammed tridisperse spheres), "
             "or a path to a .npz/.json file written by grainmech")


def _spec_int(text: str, what: str, spec: str) -> int:
    if len(text.strip()) > 30:   # int() of a 4300-digit text is refused by Python; a count has a few digits
        raise ValueError(f"assembly spec {spec[:40]!r}...: {what} has {len(text.strip())} digits; grainmech builds at "
                         "most 2e7 grains")
    try:
        v = int(text, 10)
    except ValueError:
        raise ValueError(f"assembly spec {spec!r}: {what} must be an integer, got {text!r}") from None
    return v


def _spec_diameter(tail: list[str], spec: str) -> float:
    """The optional last field ``D`` of a lattice spec (``tail``: the fields after the sizes), mm; 1 if absent."""
    if not tail:
        return 1.0
    try:
        return float(tail[0])
    except ValueError:
        raise ValueError(f"assembly spec {spec!r}: D must be a number of mm, got {tail[0]!r}") from None


def _spec_overlap(tail: list[str], spec: str) -> float:
    """The optional last field ``OVERLAP`` of a packing spec; :data:`SPEC_OVERLAP` if absent."""
    if not tail:
        return SPEC_OVERLAP
    try:
        v = float(tail[0])
    except ValueError:
        raise ValueError(f"assembly spec {spec!r}: OVERLAP must be a number (the mean relative contact overlap, "
                         f"e.g. 0.01), got {tail[0]!r}") from None
    if not (0 < v < 0.1):
        raise ValueError(f"assembly spec {spec!r}: OVERLAP must be in (0, 0.1), got {tail[0]!r}")
    return v


def from_spec(spec: str) -> Assembly:
    """Build an assembly from text: ``A``/``B``/``C``, ``hexagonal:NX:NY[:D]``,
    ``tridisperse:N:SEED[:OVERLAP]``, ``sc|bcc|fcc:NX:NY:NZ[:D]`` (:mod:`.lattices`),
    ``spheres:N:SEED[:OVERLAP]``, or a path ending in ``.npz``/``.json``.  Never evaluates the text.
    A packing's name says the overlap it was packed at."""
    spec = str(spec).strip()
    head, *rest = spec.split(":")
    key = head.lower()
    if spec.upper() in PAPER_LAYOUTS:
        return paper_assembly(spec.upper())
    if key == "hexagonal" and len(rest) in (2, 3):
        nx, ny = (_spec_int(t, w, spec) for t, w in zip(rest[:2], ("NX", "NY")))
        return hexagonal(nx, ny, _spec_diameter(rest[2:], spec))
    if key in ("sc", "bcc", "fcc") and len(rest) in (3, 4):
        from grainmech.runtime.assembly.lattices import cubic_crystal

        nx, ny, nz = (_spec_int(t, w, spec) for t, w in zip(rest[:3], ("NX", "NY", "NZ")))
        return cubic_crystal(key, nx, ny, nz, _spec_diameter(rest[3:], spec))
    if key in ("tridisperse", "spheres") and len(rest) in (2, 3):
        from dataclasses import replace

        from grainmech.runtime import packing

        n, seed = (_spec_int(t, w, spec) for t, w in zip(rest[:2], ("N", "SEED")))
        overlap = _spec_overlap(rest[2:], spec)
        asm = getattr(packing, key)(n, seed, overlap=overlap)
        return replace(asm, name=f"{asm.name} overlap={overlap:g}")
    if spec.lower().endswith((".npz", ".json")):
        return load(spec)
    raise ValueError(f"cannot read assembly spec {spec!r}; expected {SPEC_HELP}")
