"""The one way grainmech reads a file: a regular file, of bounded size, of bounded nesting.

Every file the project reads (a scene or ensemble TOML, a tensors JSON, an assembly ``.npz`` or
``.json``) goes through :func:`read_bytes` (or :func:`checked_file` for a reader that needs a
path, such as ``numpy.load``), so that:

* only a regular file is read: a FIFO, a device (``/dev/zero``), a folder or a socket is refused
  before it is opened for reading (a FIFO would block, ``/dev/zero`` never ends); a symlink is
  followed and must end at a regular file;
* a file larger than the limit of its kind (:data:`LIMITS`) is refused from its size before it is
  read, and the read itself stops at the limit (a file that grows meanwhile is refused too);
* a JSON or TOML text nested deeper than :data:`MAX_NESTING` levels is refused by a scan of its
  brackets before it is parsed (the standard parsers recurse once per level), see :func:`nesting`.

The limits, and why: a scene is a few hundred bytes, 1 MB leaves room for long descriptions; a
tensors JSON holds three matrices of at most 27 x 27 entries (~100 kB), 10 MB is ample; an
assembly file holds at most ``MAX_GRAINS`` = 2e7 grains (``runtime/assembly/limits.py``), at most
400 bytes of JSON text per grain (``runtime/assembly/io.py``): 8 GB (as ``.npz`` ~0.5 GB); a store
entry (a member's JSON result) is a few kB, 50 MB is ample.  Standard library only.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from grainmech.errors import InputError, RefusedError

#: Largest file read, per kind (bytes); the module docstring gives the reasons.
LIMITS = {
    "scene": 1_000_000,
    "tensors": 10_000_000,
    "assembly": 8_000_000_000,
    "store entry": 50_000_000,
}
#: Deepest nesting of arrays and tables of any JSON or TOML document read.
MAX_NESTING = 64

_KIND_NAMES = {stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device", stat.S_IFBLK: "a block device",
               stat.S_IFDIR: "a folder", stat.S_IFSOCK: "a socket"}


def _what(mode: int) -> str:
    return _KIND_NAMES.get(stat.S_IFMT(mode), "not a regular file")


def _limit(kind: str, limit: int | None) -> int:
    if limit is not None:
        return int(limit)
    if kind not in LIMITS:
        raise KeyError(f"no size limit for files of kind {kind!r}")
    return LIMITS[kind]


def checked_file(path, kind: str, limit: int | None = None) -> Path:
    """``path`` if it names a regular file (a symlink to one counts) of at most ``limit`` bytes (default: the limit
    of ``kind``); InputError (not a regular file), FileNotFoundError or RefusedError (too large) otherwise.
    For readers that open the file themselves; :func:`read_bytes` checks again on the open descriptor."""
    path = Path(path)
    cap = _limit(kind, limit)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such {kind} file") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{path}: {_what(st.st_mode)}, not a regular file; a {kind} file must be a regular file")
    if st.st_size > cap:
        raise RefusedError(f"{path}: {st.st_size} bytes is more than the {cap} bytes a {kind} file may have")
    return path


def read_bytes(path, kind: str, limit: int | None = None) -> bytes:
    """The content of the regular file ``path`` (see :func:`checked_file`), read with a size limit.

    The file is opened non-blocking (a FIFO put in its place after the check does not block the
    open) and checked again on the open descriptor, then at most ``limit + 1`` bytes are read."""
    path = checked_file(path, kind, limit)
    cap = _limit(kind, limit)
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{path}: {_what(st.st_mode)}, not a regular file; a {kind} file must be a regular file")
        chunks, total = [], 0
        while total <= cap:
            chunk = os.read(fd, min(1 << 20, cap + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    finally:
        os.close(fd)
    if total > cap:
        raise RefusedError(f"{path}: more than the {cap} bytes a {kind} file may have")
    return b"".join(chunks)


def read_text(path, kind: str, limit: int | None = None) -> str:
    """:func:`read_bytes` decoded as UTF-8 (InputError naming the file if it is not)."""
    data = read_bytes(path, kind, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{Path(path).name}: not UTF-8 text: {exc}") from None


# strings and comments (skipped), then brackets (counted)
_JSON_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')
_TOML_TOKENS = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}]')


def nesting(text: str, syntax: str = "json") -> int:
    """Deepest nesting of ``[`` and ``{`` in the JSON or TOML ``text``, outside strings and comments (a scan of
    the text; nothing is parsed, so no recursion)."""
    pattern = _JSON_TOKENS if syntax == "json" else _TOML_TOKENS
    depth = deepest = 0
    for m in pattern.finditer(text):
        c = m.group()
        if c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth -= 1
    return deepest


def check_nesting(text: str, where: str, syntax: str = "json", limit: int = MAX_NESTING) -> None:
    """InputError naming ``where`` if ``text`` nests deeper than ``limit`` levels (before any parser recurses)."""
    depth = nesting(text, syntax)
    if depth > limit:
        raise InputError(f"{where}: nested too deeply: arrays or tables {depth} levels deep; grainmech reads at "
                         f"most {limit} levels (its documents need a few)")
