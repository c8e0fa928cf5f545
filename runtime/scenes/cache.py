"""The cache of derived density modules (expression densities of scenes): content-addressed, verified.

A module is derived once per density text and ``normalize`` flag and imported from its file on
later runs.  Nothing in the cache is trusted unchecked:

* the **key** is the sha256 of the inputs (density text, ``normalize``, grainmech version, and the
  text of every source file of ``grainmech.derive`` with its templates, read as files);
* the file ``<cache_dir>/densities/xi_<key[:20]>.py`` starts with one line
  ``# grainmech density cache: key <key> body-sha256 <sha256 of the rest of the file>``;
* before a cached module is used, :func:`verify` checks that line, the key and the hash of the body;
  a file that is empty, truncated, edited, written for another key, or not a cache file at all is
  reported in one line and regenerated, never imported;
* :func:`import_verified` executes exactly the bytes it verified (read once: a file swapped after
  the check is never run);
* files are written through a temporary file and ``os.replace`` (``grainmech.atomic``).
"""

from __future__ import annotations

import hashlib
import json
import re
import types
from pathlib import Path

from grainmech.runtime.scenes.schema import DensityConfig, Scene

#: First line of every cache file.
HEADER = re.compile(rb"# grainmech density cache: key ([0-9a-f]{64}) body-sha256 ([0-9a-f]{64})\n")
#: Largest cache file read (a derived module is ~100 kB).
MAX_MODULE_BYTES = 20_000_000


def package_dir() -> Path:
    """The folder of the ``grainmech.derive`` package, whose sources are hashed into the key
    (located without importing it, so a plan never imports sympy)."""
    import importlib.util

    spec = importlib.util.find_spec("grainmech.derive")
    return Path(list(spec.submodule_search_locations)[0])


def derive_sources() -> list[str]:
    """Every file whose text determines a derived module: the ``.py`` files and templates of
    ``grainmech.derive``, relative paths, sorted (a new module of derive/ is hashed without a list)."""
    root = package_dir()
    files = [p for p in root.rglob("*.py") if "__pycache__" not in p.parts]
    return sorted(str(p.relative_to(root)) for p in files)


def grainmech_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("grainmech")
    except metadata.PackageNotFoundError:
        return "source"


def cache_key(density: DensityConfig) -> str:
    """sha256 over what a derived module depends on (see the module docstring)."""
    h = hashlib.sha256()
    h.update(json.dumps({"expr": density.expr, "normalize": density.normalize,
                         "version": grainmech_version()}, sort_keys=True).encode())
    root = package_dir()
    for rel in derive_sources():
        h.update(rel.encode() + b"\0" + (root / rel).read_bytes() + b"\0")
    return h.hexdigest()


def module_name(density: DensityConfig) -> str:
    return "xi_" + cache_key(density)[:20]


def cached_module_path(scene: Scene) -> Path:
    return scene.output.cache_dir / "densities" / f"{module_name(scene.density)}.py"


def cache_text(key: str, body: str) -> str:
    """The file content for ``body`` under ``key``: the verification line, then the module."""
    return (f"# grainmech density cache: key {key} body-sha256 "
            f"{hashlib.sha256(body.encode('utf-8')).hexdigest()}\n" + body)


def verify(path: Path, key: str) -> tuple[bytes | None, str]:
    """``(body, "")`` when ``path`` is a cache file of ``key`` whose body matches its hash, else
    ``(None, reason)`` with the reason in words."""
    try:
        size = path.stat().st_size
        if size > MAX_MODULE_BYTES:
            return None, f"{size} bytes is too large for a derived module"
        data = path.read_bytes()
    except FileNotFoundError:
        return None, "not cached"
    except OSError as exc:
        return None, f"unreadable ({exc.strerror or exc})"
    if not data:
        return None, "empty file"
    first, sep, body = data.partition(b"\n")
    m = HEADER.fullmatch(first + sep)
    if m is None:
        return None, "not a grainmech cache file (no verification line)"
    if m.group(1).decode() != key:
        return None, "written for another key"
    if hashlib.sha256(body).hexdigest() != m.group(2).decode():
        return None, "its body does not match its sha256 (edited or truncated)"
    try:
        body.decode("utf-8")
    except UnicodeDecodeError:
        return None, "not UTF-8 text"
    return body, ""


def derive_module(scene: Scene) -> Path:
    """Derive, render and write (atomically, with its verification line) the module of an expression
    density; returns its path."""
    from grainmech.atomic import atomic_write_text
    from grainmech.derive import codegen

    path = cached_module_path(scene)
    path.parent.mkdir(parents=True, exist_ok=True)
    d = scene.density
    cmd = f"grainmech run {scene.path.name}  (= grainmech derive --xi {d.expr!r} --name {path.stem}" \
          + (" --normalize" if d.normalize else "") + f" --out {path.parent})"
    spec = codegen.density_spec(d.expr, path.stem, cmd, normalize=d.normalize)
    atomic_write_text(path, cache_text(cache_key(d), codegen.render(spec)))
    return path


def ensure_module(scene: Scene, notice=None) -> tuple[Path, bytes]:
    """The verified ``(path, body)`` of the scene's density module, derived when it is missing and
    regenerated (``notice`` gets one line) when the cached file fails :func:`verify`."""
    path = cached_module_path(scene)
    key = cache_key(scene.density)
    body, why = verify(path, key)
    if body is None:
        if why != "not cached" and notice is not None:
            notice(f"cached module {path} failed verification ({why}); regenerating it")
        derive_module(scene)
        body, why = verify(path, key)
        if body is None:
            raise OSError(f"{path}: the module just written does not verify ({why})")
    return path, body


def import_verified(path: Path, body: bytes) -> types.ModuleType:
    """Execute the verified ``body`` as a module named for ``path`` (no sys.path change, no re-read)."""
    mod = types.ModuleType(f"grainmech_cache_{path.stem}")
    mod.__file__ = str(path)
    exec(compile(body, str(path), "exec"), mod.__dict__)   # the bytes verify() checked, nothing else
    return mod
