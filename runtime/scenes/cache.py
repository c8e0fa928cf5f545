"""The density cache: an expression density of a scene kept as its harmonics (data), never as code.

In 2-D every tensor of eqs. (29)-(31) depends on the density only through its harmonics
a2, b2, a4, b4, a6, b6, and ``generated/fourier_2d.py`` (shipped with the package) takes them as
keyword arguments.  So a scene's ``[density] kind = "expression"`` is reduced once to those six
numbers (``grainmech.derive.density``: exact where xi is a trigonometric polynomial or of von
Mises type, else the adaptive periodic trapezoid rule), and the numbers are cached as JSON.
Nothing in a cache is ever imported, executed or unpickled (docs/scenes.md, "The density cache").

* **entry**: ``<cache_dir>/densities/<key>-<sha256 of the file>.json``: the inputs (density text,
  ``normalize``, parameter values, grainmech version), the harmonics of the normalised density
  (floats; ``json`` writes ``repr``, which reads back bit for bit), ``A0 = int xi dt`` of the text
  as written, how they were obtained and their error bound;
* **key**: sha256 over the inputs and the text of every ``.py`` file of ``grainmech.derive``
  (read as files, not imported; :func:`derive_sources`);
* **read** only as a regular file (``O_NOFOLLOW``, not a FIFO or device), at most
  :data:`MAX_ENTRY_BYTES`, as JSON of exactly the expected keys and types, its inputs equal to the
  scene's, its content hash equal to the one in its name (kept outside the file: an edit or a
  truncation is seen);
* **confirmed** before use: the harmonics are compared with a periodic trapezoid quadrature of
  the scene's own density (parsed by the whitelist parser, evaluated with numpy), converged to
  :data:`CONFIRM_CONVERGED`; an entry more than :data:`CONFIRM_TOL` away is not used.  A planted
  entry (whoever can write the folder can also compute the key and the name) can therefore move
  the harmonics by at most ``CONFIRM_TOL``; where the quadrature does not converge (a kink, an
  extreme concentration) no entry is used and the harmonics are computed again;
* **written** through ``grainmech.atomic`` (temporary file and ``os.replace``, which replaces a
  link of that name instead of following it); a ``densities`` folder that is a symbolic link, or a
  scene's ``cache_dir`` that became a link out of the scene's folder, is refused, naming the path.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import re
import stat
from pathlib import Path

import numpy as np

from grainmech.errors import InputError
from grainmech.runtime.scenes.schema import DensityConfig, Scene, harmonic_names
from grainmech.runtime.scenes.validate_assembly import is_inside

#: ``format`` of every entry; a change of the layout changes it (and the key).
FORMAT = "grainmech density harmonics 1"
#: Largest entry read (an entry is ~1 kB).
MAX_ENTRY_BYTES = 65_536
#: An entry is used only when each harmonic is within this of the quadrature (``|a_m| <= 2`` for a density).
CONFIRM_TOL = 1e-10
#: The quadrature confirms only when its N and N/2 point estimates agree to this.
CONFIRM_CONVERGED = 1e-12
#: Points of the confirming quadrature: doubled from the first to the last.
CONFIRM_POINTS = (256, 65_536)
#: The keys of an entry, each with its type.
ENTRY_KEYS = {"format": str, "key": str, "grainmech_version": str, "expr": str, "normalize": bool,
              "params": dict, "method": str, "A0": float, "error_bound": float, "harmonics": dict}
METHODS = ("exact", "trapezoid")
NAME = re.compile(r"([0-9a-f]{64})-([0-9a-f]{64})\.json\Z")


def package_dir() -> Path:
    """The folder of the ``grainmech.derive`` package, whose sources are hashed into the key
    (located without importing it, so a plan never imports sympy)."""
    import importlib.util

    spec = importlib.util.find_spec("grainmech.derive")
    return Path(list(spec.submodule_search_locations)[0])


def derive_sources() -> list[str]:
    """Every file whose text determines the harmonics: the ``.py`` files and templates of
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


def key_inputs(density: DensityConfig) -> dict:
    """What an entry is the harmonics of (kept in the entry and hashed into the key)."""
    return {"expr": density.expr, "normalize": bool(density.normalize),
            "params": {k: float(v) for k, v in sorted(density.params.items())},
            "grainmech_version": grainmech_version()}


def cache_key(density: DensityConfig) -> str:
    """sha256 over the inputs, the entry format and the derive sources (see the module docstring)."""
    h = hashlib.sha256()
    inputs = dict(key_inputs(density), params={k: repr(v) for k, v in key_inputs(density)["params"].items()})
    h.update(json.dumps({"format": FORMAT, **inputs}, sort_keys=True).encode())
    root = package_dir()
    for rel in derive_sources():
        h.update(rel.encode() + b"\0" + (root / rel).read_bytes() + b"\0")
    return h.hexdigest()


def densities_dir(scene: Scene) -> Path:
    return scene.output.cache_dir / "densities"


def entry_text(entry: dict) -> str:
    """The file content of an entry: sorted JSON, floats as ``repr`` (deterministic, so a second
    writer of the same key writes the same bytes under the same name)."""
    return json.dumps(entry, sort_keys=True, indent=1, allow_nan=False) + "\n"


def entry_path(scene: Scene, text: str) -> Path:
    return densities_dir(scene) / f"{cache_key(scene.density)}-{hashlib.sha256(text.encode()).hexdigest()}.json"


# ----------------------------------------------------------------------------- the folder

def check_folder(scene: Scene) -> None:
    """InputError when the cache would be read or written through a symbolic link: a ``densities``
    folder that is a link (anywhere), or a ``cache_dir`` that is a link out of the scene's folder
    (``$GRAINMECH_CACHE`` and ``~/.cache/grainmech`` are the user's own setting and may be links)."""
    from grainmech.runtime.scenes.validate import default_cache_dir

    c = scene.output.cache_dir
    d = c / "densities"
    where = f"{scene.path.name}: [output] cache_dir"
    if os.path.islink(d):
        raise InputError(f"{where}: {str(d)!r} is a symbolic link (to {os.readlink(d)!r}); the density cache is "
                         "never read or written through a link: remove the link (the folder is made again)")
    if os.path.islink(c) and c != default_cache_dir() and not is_inside(c, scene.path.parent):
        raise InputError(f"{where}: {str(c)!r} is a symbolic link out of the scene's folder "
                         f"{str(scene.path.parent)!r} (to {os.readlink(c)!r}); the density cache is never written "
                         "through a link: remove it, or give a folder inside the scene's folder")
    if d.exists() and not d.is_dir():
        raise InputError(f"{where}: {str(d)!r} exists and is not a folder (the density cache)")


def read_regular(path, limit: int = MAX_ENTRY_BYTES, dir_fd: int | None = None) -> tuple[bytes | None, str]:
    """``(bytes, "")`` of a regular file of at most ``limit`` bytes, else ``(None, reason)``: a symbolic
    link is not followed, a FIFO or device is not read (opened non-blocking, checked with fstat).
    ``dir_fd``: ``path`` is a name in that open folder."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0),
                     dir_fd=dir_fd)
    except FileNotFoundError:
        return None, "not cached"
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return None, "a symbolic link (never followed)"
        return None, f"unreadable ({exc.strerror or exc})"
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            return None, "not a regular file"
        if st.st_size > limit:
            return None, f"{st.st_size} bytes is too large for an entry (at most {limit})"
        chunks, n = [], 0
        while n <= limit:
            b = os.read(fd, limit + 1 - n)
            if not b:
                break
            chunks.append(b)
            n += len(b)
        if n > limit:
            return None, f"more than {limit} bytes: too large for an entry"
        return b"".join(chunks), ""
    finally:
        os.close(fd)


# ----------------------------------------------------------------------------- an entry

def _finite(x) -> bool:
    return isinstance(x, float) and math.isfinite(x)


def parse_entry(data: bytes, name_sha: str, key: str, density: DensityConfig) -> tuple[dict | None, str]:
    """The entry in ``data`` when it is what the file name and the scene say, else ``(None, reason)``."""
    if hashlib.sha256(data).hexdigest() != name_sha:
        return None, "its content does not match the sha256 in its name (edited or truncated)"
    try:
        e = json.loads(data.decode("utf-8"), parse_constant=lambda c: None)
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None, "not a JSON entry"
    if not isinstance(e, dict) or set(e) != set(ENTRY_KEYS):
        return None, "not a density entry (unexpected keys)"
    for k, typ in ENTRY_KEYS.items():
        v = e[k]
        if typ is float and isinstance(v, int) and not isinstance(v, bool):
            e[k] = v = float(v)
        if not isinstance(v, typ) or (typ is float and not _finite(v)):
            return None, f"{k!r} is not a finite {typ.__name__}"
    if e["format"] != FORMAT:
        return None, f"format {e['format']!r}, not {FORMAT!r}"
    if e["key"] != key:
        return None, "written for another key"
    if {k: e[k] for k in ("expr", "normalize", "params", "grainmech_version")} != key_inputs(density):
        return None, "written for another density, parameters or grainmech version"
    h = {k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v for k, v in e["harmonics"].items()}
    if set(h) != set(harmonic_names()) or not all(_finite(v) for v in h.values()):
        return None, "its harmonics are not the finite numbers a2..b6"
    e["harmonics"] = {k: h[k] for k in harmonic_names()}
    if e["method"] not in METHODS or e["A0"] <= 0 or e["error_bound"] < 0:
        return None, "its method, A0 or error bound is out of range"
    return e, ""


def quadrature(density: DensityConfig) -> tuple[float, dict, float] | None:
    """``(A0, {a2..b6 of the normalised xi}, N)`` by the periodic trapezoid rule on N points, N doubled
    (:data:`CONFIRM_POINTS`) until the N and N/2 estimates agree to :data:`CONFIRM_CONVERGED`; None
    when they never do.  Independent of every entry: the scene's text, parsed by the whitelist
    parser, evaluated with numpy."""
    from grainmech.derive import density as dens

    f = dens.parse_density(density.expr).numpy_function()
    orders = [(k, int(k[1:])) for k in harmonic_names()]
    prev = None
    n = CONFIRM_POINTS[0]
    while n <= CONFIRM_POINTS[1]:
        t = 2.0 * np.pi * np.arange(n) / n
        x = f(t, **density.params)
        if not np.all(np.isfinite(x)):
            return None
        w = 2.0 * np.pi / n
        A0 = float(np.sum(x) * w)
        if not A0 > 0:
            return None
        s = A0 if density.normalize else 1.0
        h = {k: float(2.0 * w * np.sum(x * (np.cos(m * t) if k[0] == "a" else np.sin(m * t))) / s)
             for k, m in orders}
        if prev is not None and max(abs(h[k] - prev[k]) for k in h) <= CONFIRM_CONVERGED \
                and abs(A0 - prev_A0) <= CONFIRM_CONVERGED * A0:
            return A0, h, n
        prev, prev_A0 = h, A0
        n *= 2
    return None


def confirm(entry: dict, density: DensityConfig) -> tuple[bool, str]:
    """Whether the harmonics of ``entry`` agree with :func:`quadrature` to :data:`CONFIRM_TOL`."""
    q = quadrature(density)
    if q is None:
        return False, (f"the quadrature that would confirm it does not converge to {CONFIRM_CONVERGED:g} on "
                       f"{CONFIRM_POINTS[1]} points")
    A0, h, n = q
    dev = max(abs(entry["harmonics"][k] - h[k]) for k in h)
    if dev > CONFIRM_TOL or abs(entry["A0"] - A0) > CONFIRM_TOL * A0:
        return False, (f"its harmonics differ from a {n}-point quadrature of the density by {dev:.3g} "
                       f"(more than {CONFIRM_TOL:g})")
    return True, ""


def candidates(scene: Scene, key: str, dir_fd: int | None = None) -> list[Path]:
    """Every entry name (``<key>-<sha256>.json``) in ``densities/`` of ``key`` (nothing is opened here;
    any other name is never opened); ``dir_fd``: that folder, open."""
    d = densities_dir(scene)
    try:
        names = sorted(e.name for e in os.scandir(d if dir_fd is None else dir_fd)
                       if e.name.startswith(key + "-") and NAME.fullmatch(e.name))
    except (FileNotFoundError, NotADirectoryError):
        return []
    return [d / n for n in names]


def _open_folder(scene: Scene) -> int | None:
    """The ``densities`` folder opened without following a link (entries are read relative to it, so a
    folder swapped for a link after :func:`check_folder` is not followed either); None when absent."""
    d = densities_dir(scene)
    try:
        return os.open(d, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        return None
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.ENOTDIR):
            check_folder(scene)              # names the link or the file
        raise InputError(f"{scene.path.name}: [output] cache_dir: cannot open {str(d)!r} "
                         f"({exc.strerror or exc})") from None


def lookup(scene: Scene) -> tuple[dict | None, Path | None, list[str]]:
    """``(entry, path, [])`` of a verified and confirmed entry of the scene's density, else
    ``(None, None, reasons)`` (one line per rejected file; empty when nothing is cached)."""
    check_folder(scene)
    key = cache_key(scene.density)
    why = []
    dfd = _open_folder(scene)
    if dfd is None:
        return None, None, why
    try:
        found = _lookup_in(scene, key, dfd, why)
    finally:
        os.close(dfd)
    return (*found, []) if found else (None, None, why)


def _lookup_in(scene: Scene, key: str, dfd: int, why: list[str]) -> tuple[dict, Path] | None:
    for p in candidates(scene, key, dfd):
        m = NAME.fullmatch(p.name)
        data, reason = read_regular(p.name, dir_fd=dfd)
        if data is None:
            why.append(f"{p.name}: {reason}")
            continue
        e, reason = parse_entry(data, m.group(2), key, scene.density)
        if e is None:
            why.append(f"{p.name}: {reason}")
            continue
        ok, reason = confirm(e, scene.density)
        if not ok:
            why.append(f"{p.name}: {reason}")
            continue
        return e, p
    return None


def compute_entry(scene: Scene) -> dict:
    """The entry of the scene's density: its harmonics by ``grainmech.derive.density`` (exact and
    evaluated at the parameters where xi reduces, else the adaptive trapezoid rule)."""
    from grainmech.derive import density as dens
    from grainmech.derive.density.reduce import exact_harmonics

    d = scene.density
    x = dens.parse_density(d.expr)
    exact = exact_harmonics(x.expr, 6) is not None
    a, b, err = x.harmonics_numeric(d.params or None, order=6)
    s = a[0] if d.normalize else 1.0
    h = {k: float((a if k[0] == "a" else b)[int(k[1:])] / s) for k in harmonic_names()}
    return {"format": FORMAT, "key": cache_key(d), **key_inputs(d), "method": "exact" if exact else "trapezoid",
            "A0": float(a[0]), "error_bound": float(err), "harmonics": h}


def write_entry(scene: Scene, entry: dict) -> Path:
    """Write ``entry`` atomically under its content-addressed name; returns the path."""
    from grainmech.atomic import atomic_write_text

    check_folder(scene)
    text = entry_text(entry)
    path = entry_path(scene, text)
    path.parent.mkdir(parents=True, exist_ok=True)
    check_folder(scene)                  # made just now: still no link
    atomic_write_text(path, text)
    return path


def _remove(paths, notice) -> None:
    for p in paths:
        try:
            if not p.is_dir() or p.is_symlink():
                os.unlink(p)             # a link is removed itself, never followed
        except OSError as exc:
            if notice is not None:
                notice(f"could not remove the rejected cache file {p} ({exc.strerror or exc})")


def ensure_harmonics(scene: Scene, notice=None) -> tuple[dict, Path | None, bool]:
    """``(entry, path, cached)``: the verified, confirmed entry of the scene's density, or one computed
    now and written (``cached`` False).  A rejected file is named in one line to ``notice`` and
    removed.  ``path`` is None when the harmonics cannot be confirmed by quadrature (nothing is
    written: no later run could use it)."""
    entry, path, why = lookup(scene)
    if entry is not None:
        return entry, path, True
    if why and notice is not None:
        notice(f"cached density harmonics in {densities_dir(scene)} not used ({'; '.join(why)}); computing them")
    _remove(candidates(scene, cache_key(scene.density)), notice)
    entry = compute_entry(scene)
    ok, _ = confirm(entry, scene.density)
    return entry, (write_entry(scene, entry) if ok else None), False
