"""Atomic file writes: nothing is ever half-written.

Every output of grainmech (generated modules, assemblies, scene results, benchmark JSON,
figures) goes through :func:`atomic_write`: the content is written to a temporary file in
the target's own folder and renamed into place with ``os.replace`` (atomic on POSIX), so a
failure leaves the previous file intact and no temporary file behind.  Standard library only:
``derive/`` uses it too.

The file gets the permissions an ordinary ``open(path, "w")`` would give it: ``0o666`` less the
user's umask (``tempfile.mkstemp`` creates its file ``0o600``, which would make every generated
module, figure and benchmark file private to its writer).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def umask() -> int:
    """The process umask (reading it means setting it; it is restored at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path, write, mode: str = "wb", **open_kwargs) -> Path:
    """Call ``write(fileobj)`` on a temporary file beside ``path`` (opened with ``mode``), then rename it."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~umask())
        with os.fdopen(fd, mode, **open_kwargs) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically."""
    return atomic_write(path, lambda fh: fh.write(text), "w", encoding="utf-8", newline="\n")
