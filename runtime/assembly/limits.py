"""Size limits checked before anything is allocated: grain counts, memory estimates, archives.

One place for the numbers every entry point (scenes, assembly builders, assembly files) checks
before it allocates, so that ``grainmech run --plan`` refuses exactly what a run would fail on.

* :data:`MAX_GRAINS`: the largest assembly any builder or file may produce (the benchmarks go
  to 1e6 grains; 2e7 grains is ~20x that and still ~1 GB of coordinates).
* :func:`identify_bytes`: the memory ``identify`` needs for ``n`` grains, from the measured peaks
  of ``docs/benchmarks.md`` (1e5 grains, all three tensors: 1.4 GB with SuperLU; 1e6 grains,
  C^M: 8.2 GiB with CHOLMOD), rounded up to :data:`BYTES_PER_GRAIN` = 16 kB per grain; for
  spheres (``dim=3``) :data:`BYTES_1E4_SPHERES` ``(n/1e4)^1.33`` from ``docs/bench/identify_3d.json``
  (CHOLMOD: 1.53 GB at 10 427 spheres with all three tensors; C^M 2.72 GB at 18 669 and 7.46 GB at
  40 462, the peak growing as N^1.28 over those three, the exponent rising with N towards the
  N^(4/3) of a nested-dissection factor in 3-D, which the rule uses), or
  with SuperLU (``solver='splu'``, or ``'auto'`` where scikit-sparse is not installed)
  :data:`BYTES_1E4_SPHERES_SPLU` ``(n/1e4)^1.55`` (1.59 GB at 2770 spheres); with
  ``solver='cg'`` (no factor) :data:`BYTES_PER_SPHERE_CG` per sphere (0.29 GB measured at 10 427
  spheres, interpreter included, rounded up).
* :func:`check_grains` refuses a grain count above :data:`MAX_GRAINS` or whose estimate exceeds
  the machine's physical memory (:func:`machine_memory`).
* :func:`npz_members` reads the declared shape and dtype of every member of an ``.npz``
  archive from its headers (a few hundred bytes each), without decompressing the data, so a
  small compressed file that expands to 1e8 grains is refused before it is loaded.
"""

from __future__ import annotations

import importlib.util
import os
import zipfile

import numpy as np

from grainmech.errors import InputError, RefusedError

#: Largest number of grains of any assembly (builders, files, tiling).
MAX_GRAINS = 20_000_000
#: Memory estimate of ``identify`` per grain (bytes): the measured 14 kB (1e5 grains, SuperLU) rounded up.
BYTES_PER_GRAIN = 16_000
#: Memory estimate of ``identify`` on 1e4 spheres (bytes) and its exponent in N (the 3-D benchmark, rounded up).
BYTES_1E4_SPHERES, SPHERE_EXPONENT = 1_500_000_000, 1.33
#: The same with SuperLU (``solver='splu'``, or ``'auto'`` without CHOLMOD): its LU of a 3-D stiffness fills far more
#: (docs/bench/identify_3d.json: C^M 0.49 GB at 1303 spheres and 1.59 GB at 2770, 5x CHOLMOD's 0.30 GB there).
BYTES_1E4_SPHERES_SPLU, SPLU_SPHERE_EXPONENT = 11_700_000_000, 1.55
#: Memory estimate of ``identify(..., solver='cg')`` per sphere (bytes): K_ff and S, no factor, a few blocks of vectors.
BYTES_PER_SPHERE_CG = 30_000
#: Largest element count of one array member of an assembly archive (2 coordinates per grain).
MAX_MEMBER_ELEMENTS = 2 * MAX_GRAINS


def machine_memory() -> int:
    """Physical memory of this machine in bytes (``sysconf``; 0 where unknown)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def identify_bytes(n_grains: int, dim: int = 2, solver: str = "auto") -> int:
    """Estimated peak memory of ``identify`` on ``n_grains`` grains (bytes; ``dim=3``: spheres) with ``solver``,
    see the module docstring."""
    if dim == 3 and solver == "cg":
        return int(n_grains) * BYTES_PER_SPHERE_CG
    if dim == 3 and _superlu(solver):
        return int(BYTES_1E4_SPHERES_SPLU * (int(n_grains) / 1e4) ** SPLU_SPHERE_EXPONENT)
    if dim == 3:
        return int(BYTES_1E4_SPHERES * (int(n_grains) / 1e4) ** SPHERE_EXPONENT)
    return int(n_grains) * BYTES_PER_GRAIN


def _superlu(solver: str) -> bool:
    """Whether ``solver`` factors by SuperLU: ``'splu'``, or ``'auto'`` where scikit-sparse is not installed (the
    choice ``Factor`` makes; found, not imported, as the scene checks do)."""
    if solver != "auto":
        return solver == "splu"
    return importlib.util.find_spec("sksparse") is None


def _rule(dim: int, solver: str) -> str:
    """The estimate :func:`identify_bytes` applied, in words, for a refusal: its rule and the ways out."""
    if dim != 3:
        return f"{BYTES_PER_GRAIN // 1000} kB per grain"
    if solver == "cg":
        return f"{BYTES_PER_SPHERE_CG // 1000} kB per sphere with solver='cg'"
    cg = f"{BYTES_PER_SPHERE_CG // 1000} kB per sphere"
    if _superlu(solver):
        return (f"{BYTES_1E4_SPHERES_SPLU / 1e9:g} GB at 1e4 spheres with SuperLU, growing as N^{SPLU_SPHERE_EXPONENT}; "
                f"CHOLMOD (pip install '.[fast]') needs {BYTES_1E4_SPHERES / 1e9:g} GB, solver='cg' {cg}")
    return f"{BYTES_1E4_SPHERES / 1e9:g} GB at 1e4 spheres, growing as N^{SPHERE_EXPONENT}; solver='cg' needs {cg}"


def _gib(b: float) -> str:
    return f"{b / 2**30:.3g} GiB"


def check_grains(n_grains: int, where: str, identify: bool = True, memory: int | None = None, dim: int = 2,
                 solver: str = "auto") -> None:
    """Refuse (:class:`RefusedError`) ``n_grains`` above :data:`MAX_GRAINS`, or, with ``identify``,
    whose memory estimate (:func:`identify_bytes` in dimension ``dim`` with ``solver``) exceeds ``memory``
    (default: the machine's physical memory)."""
    n = int(n_grains)
    if n > MAX_GRAINS:
        shown = f"{n:.3g}" if n < 10**300 else f"an integer of {len(str(n))} digits of"  # 10**400 has no float
        raise RefusedError(f"{where}: {shown} grains is more than the {MAX_GRAINS:.3g} grainmech builds or reads")
    if identify:
        mem = machine_memory() if memory is None else int(memory)
        need = identify_bytes(n, dim, solver)
        if mem and need > mem:
            rule = _rule(dim, solver)
            raise RefusedError(f"{where}: identifying {n:.3g} {'spheres' if dim == 3 else 'grains'} needs about "
                               f"{_gib(need)} ({rule}), more than this machine's {_gib(mem)}")


def npz_members(path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """``{member: (shape, dtype)}`` of an ``.npz`` archive, read from the ``.npy`` headers only.

    Raises :class:`InputError` for a file that is not a zip archive, a member that is not a
    ``.npy`` array, a pickled (object) member, a member whose declared size exceeds
    :data:`MAX_MEMBER_ELEMENTS`, or a member whose uncompressed size in the archive does not
    match its header (a truncated or forged archive).
    """
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable .npz archive ({exc})") from None
    out = {}
    with zf:
        for info in zf.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else None
            if name is None:
                raise InputError(f"{path}: member {info.filename!r} is not a .npy array")
            try:
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    read = {(1, 0): np.lib.format.read_array_header_1_0,
                            (2, 0): np.lib.format.read_array_header_2_0}.get(version)
                    if read is None:
                        raise ValueError(f"unsupported .npy format version {version}")
                    shape, _, dtype = read(fh, max_header_size=10_000)
                    header_end = fh.tell()
            except (ValueError, OSError, EOFError, zipfile.BadZipFile, SyntaxError) as exc:
                raise InputError(f"{path}: member {name!r} has no readable .npy header ({exc})") from None
            if dtype.hasobject:
                raise InputError(f"{path}: member {name!r} holds Python objects (pickles are never loaded)")
            count = int(np.prod(shape, dtype=object))
            if count > MAX_MEMBER_ELEMENTS:
                raise RefusedError(f"{path}: member {name!r} declares shape {list(shape)} ({count:.3g} values), "
                                   f"more than the {MAX_MEMBER_ELEMENTS:.3g} an assembly may hold")
            if info.file_size != header_end + count * dtype.itemsize:
                raise InputError(f"{path}: member {name!r} is {info.file_size} bytes, but its header declares "
                                 f"{header_end + count * dtype.itemsize} (truncated or inconsistent archive)")
            out[name] = (tuple(shape), dtype)
    return out
