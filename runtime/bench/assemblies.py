"""The assemblies of the identify and solver benchmarks: jammed tridisperse packings (Section 4.2),
built once and cached in ``DIR/cache``; 1e6 grains as the 1e5 packing tiled 2 x 5.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

from grainmech.runtime import progress
from grainmech.runtime.bench.harness import write_json


#: Packings of the identify and solver benchmarks: the report's (grainmech.runtime.report.reproduce.OVERLAP, mean
#: overlap 1e-2, z ~ 4.5), seed 1.  At the onset overlap 1e-4 a 1e5 packing would take ~13 h here.
BENCH_OVERLAP = 1e-2
BENCH_SEED = 1
TRI_SIZES = (288, 1152, 4608, 18432, 100_000)
#: 1e6 grains: the 1e5 packing tiled 2 x 5 (grainmech.runtime.assembly.tile), a jammed assembly of 1e6
#: grains in seconds; relaxing one from scratch would take ~3.5 h (packing time ~ N^1.3)
TILED_FROM, TILES = 100_000, (2, 5)


def _packing_file(cache: Path, n: int) -> Path:
    return Path(cache) / f"tridisperse_N{n}_seed{BENCH_SEED}_overlap{BENCH_OVERLAP:g}.npz"


def packing_sha256(a) -> str:
    """SHA-256 of a packing's centres, radii and cell (the bytes of the arrays): what a cached packing must match."""
    return hashlib.sha256(a.centres.tobytes() + a.radii.tobytes() + a.cell.tobytes()).hexdigest()


def cached_packing(n: int, cache: Path | None, log=progress.message) -> tuple:
    """``(assembly, info)``: ``tridisperse(n, BENCH_SEED, overlap=BENCH_OVERLAP)``, built once per cache.

    ``info`` has the build time (measured when it was built, in this run or an earlier one:
    ``built_in_this_run`` says which), z, phi, the force residual of
    :func:`grainmech.runtime.packing.packing_diagnostics` and the SHA-256 of the packing
    (:func:`packing_sha256`).  A cached packing is used only if it loads and its SHA-256 is the one
    recorded beside it; otherwise (edited, truncated, or written without a hash) it is built again.
    Files are written atomically, so an interrupted build leaves no cache entry.
    """
    from grainmech.runtime.assembly import load, save
    from grainmech.runtime.packing import packing_diagnostics, tridisperse

    f = _packing_file(cache, n) if cache else None
    if f is not None and f.is_file() and f.with_suffix(".json").is_file():
        try:
            info = json.loads(f.with_suffix(".json").read_text())
            a = load(f)
            ok = isinstance(info, dict) and info.get("sha256") == packing_sha256(a)
        except (ValueError, OSError):
            ok = False
        if ok:
            info["built_in_this_run"] = False
            return a, info
        log(f"bench: the cached packing {f.name} does not match its recorded SHA-256; building it again")
    tic = time.perf_counter()
    a = tridisperse(n, BENCH_SEED, overlap=BENCH_OVERLAP)
    sec = time.perf_counter() - tic
    d = packing_diagnostics(a)
    info = {"n_grains": n, "seed": BENCH_SEED, "overlap": BENCH_OVERLAP, "seconds": sec,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "z": float(d.z), "phi": float(d.phi),
            "mean_overlap": float(d.mean_overlap), "residual": float(d.max_residual), "sha256": packing_sha256(a)}
    if f is not None:
        save(a, f)
        write_json(f.with_suffix(".json"), info)
    log(f"bench: built tridisperse packing N={n} in {sec:.1f} s (z = {d.z:.3f})")
    return a, dict(info, built_in_this_run=True)


def assembly_for(source: str, n: int, cache_dir: str | None):
    """``'tridisperse'``: the cached packing of ``n`` grains; ``'tiled'``: the 1e5 packing tiled."""
    cache = Path(cache_dir) if cache_dir else None
    if source == "tiled":
        from grainmech.runtime.assembly import tile

        return tile(cached_packing(TILED_FROM, cache)[0], *TILES)
    return cached_packing(n, cache)[0]
