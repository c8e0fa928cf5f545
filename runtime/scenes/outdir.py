"""Output folders swapped in whole: after a crash at any point the final name holds the old
folder or the new one, never a mix, never nothing.

:func:`write_folder` writes every file into a fresh sibling ``D.new-<pid>-<token>`` (each file
itself through a temporary file and rename) and then puts it under the name ``D`` with one
rename of a directory entry:

* ``D`` does not exist: ``rename(D.new-..., D)`` (atomic);
* ``D`` exists (Linux, kernel >= 3.15): ``renameat2(D.new-..., D, RENAME_EXCHANGE)`` swaps the two
  entries atomically; the old folder, now named ``D.new-...``, is removed afterwards;
* where the exchange is not available: a journal ``D.swap`` (written atomically) records the two
  names, then ``rename(D, D.old-...)``, ``rename(D.new-..., D)``; a crash between the two renames
  leaves the journal, and the next :func:`recover` (every :func:`write_folder` starts with it)
  completes the swap.

Leftovers of interrupted runs (``D.new-*`` and ``D.old-*`` whose process is gone) are removed by
:func:`recover`; a KeyboardInterrupt or any error while writing removes the new folder at once.

No command deletes what it did not write (docs/scenes.md, "What an output may replace"):

* every output folder the project creates carries the marker :data:`MARKER` (JSON: the kind of
  output, the name of the folder it was made for, the grainmech version and the top-level
  entries written), and the temporary ``D.new-*`` / ``D.old-*`` folders carry it from their
  creation;
* :func:`check_replaceable` is the one rule every command applies before it replaces or writes
  into an output folder: absent, empty, or marked and holding nothing the marker does not list;
  never a folder that holds an input of the run (the scene file, its assembly file, the cache,
  the store), compared with symbolic links resolved;
* a journal is trusted only when it is a regular file under the exact name ``D.swap`` and names
  two siblings ``D.new-<pid>-<token>`` / ``D.old-<pid>-<token>`` of one run; anything else is
  refused, naming the file;
* a leftover is removed only when its name has that exact pattern for ``D``, it is a real folder
  (not a link) and its marker says it was made for ``D``: scene ``x`` never touches the outputs of
  a scene named ``x.old-999999-k`` (whose marker names ``x.old-999999-k``); or, with that name, when
  it holds nothing but (at most) the marker's own temporary file: a run killed between creating its
  folder and marking it leaves exactly that, and removing it loses nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import re
import secrets
import shutil
import stat
from pathlib import Path

from grainmech.errors import InputError

#: The file that marks a folder as an output of grainmech (module docstring).
MARKER = ".grainmech-output"
#: The token of a swap: ``<pid>-<8 hex digits>`` (:func:`swap_folder` makes it).
_TOKEN = r"(\d+)-([0-9a-f]{8})"


class OutputFolderError(InputError):
    """An output folder that a command may not replace or write into; the message names it and why."""

#: Called between the steps of a swap with the step's name (a seam for the interrupt tests).
_after_step = None

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _step(name: str) -> None:
    if _after_step is not None:
        _after_step(name)


def _exchange(a: Path, b: Path) -> bool:
    """Swap the directory entries ``a`` and ``b`` atomically; False where the system cannot."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):      # EINVAL, ENOSYS, EOPNOTSUPP: this file system cannot exchange
        return False
    raise OSError(err, os.strerror(err), str(a))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):     # no such process (a pid past any pid_max among them)
        return False
    except PermissionError:
        return True
    return pid > 0


def _owner(name: str, final: str) -> int | None:
    """The pid in ``final.new-<pid>-<token>`` / ``final.old-<pid>-<token>`` (exactly that pattern, for
    exactly the name ``final``), None for every other name."""
    m = re.fullmatch(re.escape(final) + r"\.(?:new|old)-" + _TOKEN, name)
    return int(m.group(1)) if m else None


def journal_path(final: Path) -> Path:
    return final.with_name(final.name + ".swap")


def _is_real_dir(p: Path) -> bool:
    try:
        return stat.S_ISDIR(os.lstat(p).st_mode)
    except OSError:
        return False


def read_marker(folder: Path) -> dict | None:
    """The marker of ``folder`` (a JSON object in a regular file, not a link), else None."""
    m = Path(folder) / MARKER
    try:
        if not stat.S_ISREG(os.lstat(m).st_mode) or os.lstat(m).st_size > 1 << 20:
            return None
        doc = json.loads(m.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("grainmech") == "output" else None


def write_marker(folder: Path, kind: str, name: str | None = None, files=()) -> Path:
    """Mark ``folder`` as an output of kind ``kind`` made for the folder name ``name`` (default:
    its own), listing ``files`` (top-level entries written) together with those already listed."""
    import grainmech
    from grainmech.atomic import atomic_write_text

    folder = Path(folder)
    old = read_marker(folder) or {}
    listed = set(old.get("files", [])) if isinstance(old.get("files"), list) else set()
    doc = {"grainmech": "output", "kind": kind, "name": name or old.get("name") or folder.name,
           "version": grainmech.__version__, "files": sorted(listed | {str(f) for f in files} - {MARKER})}
    return atomic_write_text(folder / MARKER, json.dumps(doc, indent=1, sort_keys=True) + "\n")


def _inside(p: Path, folder: Path) -> bool:
    return p == folder or folder in p.parents


def check_replaceable(path, inputs=None, option: str = "--out", writes=None) -> Path:
    """The resolved ``path`` if a command may replace it (or write into it), else OutputFolderError.

    Allowed: a folder that does not exist, an empty one, or one carrying :data:`MARKER` whose
    top-level entries are all listed in it.  Refused: a path that is not a folder, a folder that
    is or holds one of ``inputs`` (``{what: path}``, e.g. ``{"the scene file": ...}``; symbolic
    links resolved on both sides), a non-empty folder without the marker, and a marked folder
    holding entries the marker does not list.  ``option`` names where the folder came from, for the
    message (``--out``, ``[output] dir``).  ``writes``: for a command that writes these file names
    into the folder and deletes nothing, only those of them already there must be listed.
    """
    raw = Path(path).expanduser()
    final = raw.resolve()
    other = "choose another output folder (a new or empty one, or one grainmech wrote)"
    how = other + ", or empty the folder yourself"
    for what, q in (inputs or {}).items():
        if q is None:
            continue
        q = Path(q).expanduser().resolve()
        if _inside(q, final):
            rel = "is" if q == final else "holds"
            raise OutputFolderError(f"{option} {final}: {rel} {what} {q}; an output folder is replaced whole, so "
                                    f"it may not be or hold an input of the run (nor be the scene's folder or "
                                    f"one above it); {other}")
    _journal(final)                     # a journal beside it that grainmech did not write: refused now
    if not final.exists():
        if os.path.lexists(raw):
            raise OutputFolderError(f"{option} {raw}: a symbolic link to nothing; {other}")
        return final
    if not final.is_dir():
        raise OutputFolderError(f"{option} {final}: exists and is not a folder; {other}")
    entries = sorted(e.name for e in os.scandir(final))
    if not entries:
        return final
    marker = read_marker(final)
    if marker is None:
        shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
        raise OutputFolderError(f"{option} {final}: not empty ({shown}) and not an output of grainmech (no "
                                f"{MARKER} marker); it would be replaced or written into: {how}")
    listed = set(marker.get("files", [])) if isinstance(marker.get("files"), list) else set()
    extra = [e for e in entries if e != MARKER and e not in listed and (writes is None or e in writes)]
    if extra:
        shown = ", ".join(extra[:3]) + (", ..." if len(extra) > 3 else "")
        raise OutputFolderError(f"{option} {final}: holds {shown}, which grainmech did not write there (not in "
                                f"its {MARKER}); it would be lost: {how}")
    return final


def prepare_folder(path, kind: str, inputs=None, option: str = "--out", writes=None) -> Path:
    """:func:`check_replaceable`, then create the folder and mark it: for a command that writes files
    into an output folder (rather than swapping it in whole; ``writes``: the names it writes, None:
    the folder is treated as replaced).  List the files written with :func:`write_marker`
    ``(folder, kind, files=...)``."""
    final = check_replaceable(path, inputs, option, writes)
    final.mkdir(parents=True, exist_ok=True)
    if read_marker(final) is None:
        write_marker(final, kind)
    return final


def _journal(final: Path) -> tuple[Path, Path] | None:
    """The two sibling names of ``final``'s journal if this program wrote it; None without a journal;
    OutputFolderError for a journal it did not write (the message names it)."""
    j = journal_path(final)
    if not os.path.lexists(j):
        return None
    why = None
    try:
        if not stat.S_ISREG(os.lstat(j).st_mode):
            why = "not a regular file"
        elif os.lstat(j).st_size > 4096:
            why = "too large to be a swap journal"
        else:
            doc = json.loads(j.read_text(encoding="utf-8"))
            names = (doc.get("new"), doc.get("old")) if isinstance(doc, dict) else (None, None)
            pattern = {k: re.escape(final.name) + rf"\.{k}-" + _TOKEN for k in ("new", "old")}
            m = [isinstance(n, str) and re.fullmatch(pattern[k], n) for k, n in zip(("new", "old"), names)]
            if not (m[0] and m[1]):
                why = f"it names {names[0]!r} and {names[1]!r}, not {final.name}.new-<pid>-<token> and " \
                      f"{final.name}.old-<pid>-<token>"
            elif m[0].groups() != m[1].groups():
                why = "its two names are of two different runs"
    except (OSError, ValueError) as exc:
        why = f"unreadable ({exc})"
    if why is not None:
        raise OutputFolderError(f"{j}: not a swap journal grainmech wrote ({why}); it is not followed. Remove it "
                                "if no other program uses it, then run again")
    return final.with_name(names[0]), final.with_name(names[1])


def recover(final: Path) -> None:
    """Complete an interrupted journal swap of ``final`` and remove leftovers of dead runs (only
    folders of the exact pattern for ``final`` whose marker says they were made for ``final``)."""
    final = Path(final)
    names = _journal(final)
    if names is not None:
        new, old = names
        if not os.path.lexists(final):
            for cand in (new, old):         # roll forward (the new folder was complete), else back
                if _is_real_dir(cand) and (read_marker(cand) or {}).get("name") == final.name:
                    os.rename(cand, final)
                    break
        journal_path(final).unlink(missing_ok=True)
    if not final.parent.is_dir():
        return
    for p in final.parent.iterdir():
        pid = _owner(p.name, final.name)
        if pid is None or pid == os.getpid() or _pid_alive(pid):
            continue
        if _is_real_dir(p) and (read_marker(p) or {}).get("name") == final.name:
            shutil.rmtree(p, ignore_errors=True)
        elif _is_real_dir(p):
            _remove_if_unmarked_start(p)


def _remove_if_unmarked_start(folder: Path) -> None:
    """Remove a dead run's temporary folder killed between its creation and its marker: it holds nothing
    or only the marker's own temporary file (``atomic_write``'s ``.MARKER.*.tmp``, a regular file), which
    nothing but :func:`write_marker` writes there.  Any other content and the folder stays."""
    pattern = re.compile(re.escape(f".{MARKER}.") + r"[^/]*\.tmp")
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    if not all(pattern.fullmatch(e.name) and e.is_file(follow_symlinks=False) for e in entries):
        return
    try:
        for e in entries:
            os.unlink(e.path)
        os.rmdir(folder)                       # refuses (OSError) if anything appeared meanwhile
    except OSError:
        pass


def write_folder(final: Path, texts: dict[str, str], write_file, kind: str = "scene", inputs=None,
                 option: str = "--out") -> Path:
    """Write ``{file name: text}`` as the folder ``final``, swapped in whole (module docstring).

    ``write_file(path, text)`` writes one file (atomically).  ``kind``, ``inputs``, ``option``: as for
    :func:`swap_folder`.  Returns ``final``.
    """
    def fill(new: Path) -> None:
        for name, text in texts.items():
            write_file(new / name, text)
            _step(f"wrote {name}")

    return swap_folder(final, fill, kind=kind, inputs=inputs, option=option)


def swap_folder(final: Path, fill, kind: str = "output", inputs=None, option: str = "--out") -> Path:
    """Build the folder ``final`` by ``fill(new)``, which writes everything into the empty folder
    ``new``, then swap it in whole (module docstring).  ``final`` must pass :func:`check_replaceable`
    with ``inputs`` (checked before and again after ``fill``); the new folder is marked as an output
    of ``kind``.  Returns ``final``."""
    final = check_replaceable(final, inputs, option)
    final.parent.mkdir(parents=True, exist_ok=True)
    recover(final)
    token = f"{os.getpid()}-{secrets.token_hex(4)}"
    new = final.with_name(f"{final.name}.new-{token}")
    new.mkdir()
    try:
        write_marker(new, kind, name=final.name)          # a leftover of this run is known as such
        fill(new)
        write_marker(new, kind, name=final.name, files=[e.name for e in os.scandir(new)])
        check_replaceable(final, inputs, option)          # nothing foreign has appeared there meanwhile
        _fsync_dir(new)
        if not final.exists():
            _step("before rename")
            os.rename(new, final)
            _step("after rename")
        elif _exchange(new, final):
            _step("after exchange")
            shutil.rmtree(new, ignore_errors=True)        # the old folder, under the temporary name
        else:
            old = final.with_name(f"{final.name}.old-{token}")
            from grainmech.atomic import atomic_write_text

            atomic_write_text(journal_path(final), json.dumps({"new": new.name, "old": old.name}))
            _step("journal written")
            os.rename(final, old)
            _step("between renames")
            os.rename(new, final)
            _step("after renames")
            journal_path(final).unlink(missing_ok=True)
            shutil.rmtree(old, ignore_errors=True)
        _fsync_dir(final.parent)
    except BaseException:
        if journal_path(final).exists():
            recover(final)          # mid-swap: the journal completes it (the new folder is complete)
        elif new.exists():
            shutil.rmtree(new, ignore_errors=True)
        raise
    return final


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
