"""The cache of derived density modules (expression densities of scenes).

A module is derived once per density text and ``normalize`` flag and imported from its file on
later runs; the key and the file layout are described in ``docs/scenes.md``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from grainmech.runtime.jobs.schema import DensityConfig, Scene

# ----------------------------------------------------------------------------- the derived-module cache

def package_dir() -> Path:
    """The folder of the ``grainmech.derive`` package, against which :data:`DERIVE_SOURCES` are read
    (located without importing it, so a plan never imports sympy)."""
    import importlib.util

    spec = importlib.util.find_spec("grainmech.derive")
    return Path(list(spec.submodule_search_locations)[0])


#: Files whose text determines a derived density module (hashed into the cache key).
DERIVE_SOURCES = ("templates/module.tmpl.py", "codegen.py", "printer.py", "user_density.py", "numerics.py",
                  "density/__init__.py", "density/symbols.py", "density/model.py", "density/reduce.py",
                  "density/parser.py", "density/checks.py", "tensors.py", "average.py",
                  "notation.py")


def grainmech_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("grainmech")
    except metadata.PackageNotFoundError:
        return "source"


def cache_key(density: DensityConfig) -> str:
    """sha256 over what a derived module depends on: density text, normalize flag, grainmech
    version and the text of the template and of the derive modules (read, not imported)."""
    h = hashlib.sha256()
    h.update(json.dumps({"expr": density.expr, "normalize": density.normalize,
                         "version": grainmech_version()}, sort_keys=True).encode())
    root = package_dir()
    for rel in DERIVE_SOURCES:
        p = root / rel
        h.update(rel.encode() + b"\0" + (p.read_bytes() if p.is_file() else b"<missing>") + b"\0")
    return h.hexdigest()


def module_name(density: DensityConfig) -> str:
    return "xi_" + cache_key(density)[:20]


def cached_module_path(scene: Scene) -> Path:
    return scene.output.cache_dir / "densities" / f"{module_name(scene.density)}.py"


def derive_module(scene: Scene) -> Path:
    """Derive, render and write (atomically) the module of an expression density; returns its path."""
    from grainmech.derive import codegen

    path = cached_module_path(scene)
    path.parent.mkdir(parents=True, exist_ok=True)
    d = scene.density
    cmd = f"grainmech run {scene.path.name}  (= grainmech derive --xi {d.expr!r} --name {path.stem}" \
          + (" --normalize" if d.normalize else "") + f" --out {path.parent})"
    spec = codegen.density_spec(d.expr, path.stem, cmd, normalize=d.normalize)
    codegen.write_atomic(path, codegen.render(spec))
    return path


def import_module_file(path: Path):
    """Import a generated module from its file (no sys.path change; numpy/scipy.special only)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"grainmech_cache_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
