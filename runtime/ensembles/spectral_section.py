"""``[ensemble.spectral]`` of an ensemble scene: each member's plane-wave spectral functions (docs/ensembles.md).

Validated here for the dimension of the ensemble's assembly (disks: ``direction`` an angle in degrees; spheres: a
vector of three numbers, the polarisations of :data:`~grainmech.runtime.mechanics.spectral.POLARISATIONS_BY_DIM`);
the member computes them (:func:`grainmech.runtime.ensembles.member.spectral_payload`).  Errors name
``[ensemble] spectral 'KEY'``.
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path

from grainmech.errors import InputError

#: keys of ``[ensemble.spectral]`` (each member's plane-wave spectral functions, docs/ensembles.md)
SPECTRAL_KEYS = ("k", "direction", "steps", "polarisations")
#: most wave vectors of ``[ensemble.spectral] k`` (each costs one Lanczos sweep per member)
MAX_SPECTRAL_K = 64
#: most Lanczos steps of ``[ensemble.spectral] steps`` (three blocks of vectors, ``steps`` sparse products)
MAX_SPECTRAL_STEPS = 100_000


def _err(path: Path, key: str, msg: str) -> InputError:
    return InputError(f"{path.name}: [ensemble] {key}: {msg}")


def _closest(word: str, valid) -> str:
    hit = difflib.get_close_matches(word, list(valid), n=1, cutoff=0.5)
    return f"did you mean {hit[0]!r}? " if hit else ""


def spectral_config(path: Path, t, dim: int = 2) -> dict | None:
    """``[ensemble.spectral]`` validated for assemblies of dimension ``dim``: each member's plane-wave spectral
    functions (:func:`grainmech.runtime.mechanics.spectral.spectral_functions`) at the reciprocal-lattice vectors
    of its cell nearest to ``|k|`` in ``k`` (1/mm, > 0) along ``direction`` (disks: degrees from x1, default 0;
    spheres: a nonzero vector of three numbers, default ``[1, 0, 0]``), with ``steps`` Lanczos steps (default
    :data:`~grainmech.runtime.mechanics.spectral.N_STEPS`) for ``polarisations`` (default every one of the
    dimension: longitudinal and transverse; spheres longitudinal, transverse1, transverse2).  None when the
    section is absent; InputError naming the key otherwise (an angle on spheres, a vector on disks)."""
    from grainmech.runtime.mechanics.spectral import N_STEPS, POLARISATIONS_BY_DIM

    if t is None:
        return None
    if not isinstance(t, dict):
        raise _err(path, "spectral", f"expected a table (k, direction, steps, polarisations), got {t!r}")
    for k in t:
        if k not in SPECTRAL_KEYS:
            raise _err(path, f"spectral {k!r}", f"unknown key; {_closest(k, SPECTRAL_KEYS)}valid keys: "
                                                f"{', '.join(SPECTRAL_KEYS)}")
    ks = t.get("k")
    if (not isinstance(ks, list) or not ks or len(ks) > MAX_SPECTRAL_K
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0 for x in ks)
            or len(set(ks)) != len(ks)):
        raise _err(path, "spectral 'k'", f"expected 1 to {MAX_SPECTRAL_K} distinct positive finite wave numbers "
                                         f"in 1/mm, got {ks!r}")
    angle = _spectral_direction(path, t.get("direction", 0.0 if dim == 2 else [1.0, 0.0, 0.0]), dim)
    steps = t.get("steps", N_STEPS)
    if isinstance(steps, bool) or not isinstance(steps, int) or not 2 <= steps <= MAX_SPECTRAL_STEPS:
        raise _err(path, "spectral 'steps'", f"expected an integer from 2 to {MAX_SPECTRAL_STEPS}, got {steps!r}")
    allowed = POLARISATIONS_BY_DIM[dim]
    pols = t.get("polarisations", list(allowed))
    if (not isinstance(pols, list) or not pols or len(set(map(str, pols))) != len(pols)
            or any(p not in allowed for p in pols)):
        raise _err(path, "spectral 'polarisations'", f"expected distinct names among {', '.join(allowed)}"
                                                     + (" (spheres)" if dim == 3 else "") + f", got {pols!r}")
    return {"k": [float(x) for x in ks], "direction": angle, "steps": steps, "polarisations": list(pols)}


def _spectral_direction(path: Path, v, dim: int):
    """``[ensemble.spectral] direction``: an angle in degrees (disks, a float) or a nonzero vector of three finite
    numbers (spheres, a list as given: its length does not matter)."""
    def number(x) -> bool:
        return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)

    if dim == 2:
        if isinstance(v, list):
            raise _err(path, "spectral 'direction'", f"{v!r} is a vector, the direction of spheres (3-D); this scene's "
                                                     "assembly is of disks: give an angle in degrees from x1")
        if not number(v):
            raise _err(path, "spectral 'direction'", f"expected a finite angle in degrees, got {v!r}")
        return float(v)
    if number(v):
        raise _err(path, "spectral 'direction'", f"{v!r} is an angle, the direction of disks (2-D); this scene's "
                                                 "assembly is of spheres: give a vector of three numbers, e.g. [1, 0, 0]")
    if not (isinstance(v, list) and len(v) == 3 and all(number(x) for x in v) and any(x != 0 for x in v)):
        raise _err(path, "spectral 'direction'", f"expected a nonzero vector of three finite numbers, got {v!r}")
    return [float(x) for x in v]
