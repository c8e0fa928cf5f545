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
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import secrets
import shutil
from pathlib import Path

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
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return pid > 0


def _owner(name: str, final: str) -> int | None:
    """The pid in ``final.new-<pid>-<token>`` / ``final.old-<pid>-<token>``, None for other names."""
    for tag in (".new-", ".old-"):
        if name.startswith(final + tag):
            head = name[len(final + tag):].split("-", 1)[0]
            return int(head) if head.isdigit() else None
    return None


def journal_path(final: Path) -> Path:
    return final.with_name(final.name + ".swap")


def recover(final: Path) -> None:
    """Complete an interrupted journal swap of ``final`` and remove leftovers of dead runs."""
    final = Path(final)
    j = journal_path(final)
    if j.is_file():
        try:
            doc = json.loads(j.read_text(encoding="utf-8"))
            new, old = final.with_name(doc["new"]), final.with_name(doc["old"])
        except (ValueError, KeyError, TypeError, OSError):
            new = old = None
        if new is not None and not final.exists():
            if new.is_dir():
                os.rename(new, final)                     # roll forward: the new folder was complete
            elif old.is_dir():
                os.rename(old, final)                     # roll back (the new folder is gone)
        j.unlink(missing_ok=True)
    if not final.parent.is_dir():
        return
    for p in final.parent.iterdir():
        pid = _owner(p.name, final.name)
        if pid is not None and not (pid == os.getpid() or _pid_alive(pid)):
            shutil.rmtree(p, ignore_errors=True)


def write_folder(final: Path, texts: dict[str, str], write_file) -> Path:
    """Write ``{file name: text}`` as the folder ``final``, swapped in whole (module docstring).

    ``write_file(path, text)`` writes one file (atomically).  Returns ``final``.
    """
    def fill(new: Path) -> None:
        for name, text in texts.items():
            write_file(new / name, text)
            _step(f"wrote {name}")

    return swap_folder(final, fill)


def swap_folder(final: Path, fill) -> Path:
    """Build the folder ``final`` by ``fill(new)``, which writes everything into the empty folder
    ``new``, then swap it in whole (module docstring).  Returns ``final``."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    recover(final)
    if final.exists() and not final.is_dir():
        raise NotADirectoryError(20, "exists and is not a folder", str(final))
    token = f"{os.getpid()}-{secrets.token_hex(4)}"
    new = final.with_name(f"{final.name}.new-{token}")
    new.mkdir()
    try:
        fill(new)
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
