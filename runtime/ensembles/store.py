"""The results store: every ensemble member's packing (npz) and result (JSON), keyed by a hash.

A store is a plain folder (local, or on a file system the Dask workers share)::

    <store>/packings/<k[:2]>/<k>.npz     the assembly (grainmech.runtime.assembly.save)
    <store>/packings/<k[:2]>/<k>.json    {key, inputs, sha256 of the npz}: written last, so an
                                         npz without it is an interrupted write
    <store>/results/<k[:2]>/<k>.json     {key, inputs, payload, payload_sha256, seconds, worker}
    <store>/failed/<k>.json              a member that failed for its own reason, with its error
    <store>/running/<k>.json             a member under way (host, pid, start); left behind by a
                                         worker that died, so the plan can say "interrupted"
    <store>/refs/<scene>.json            the scene file and the keys an ensemble run referred to
    <store>/scratch/                     members' scratch folders (removed when a member ends)

    <store>/.grainmech-store             the store's marker (written when the store is created)

The key of an entry is the sha256 of everything it depends on (:func:`key_of`): its inputs as
canonical JSON and :func:`code_version` (the grainmech version; in a checkout, which has no
installed version, a sha256 of the package's Python sources instead, so editing the code
invalidates the store).  Every file is written with :func:`grainmech.atomic.atomic_write`
(temporary file + rename), so an entry is either complete or absent.  Reading an entry checks it
whole: a JSON object without NaN or inf, the key recomputed from its recorded inputs and version,
the payload's (or the npz's) sha256; an entry that fails is reported by :meth:`Store.verify` and
recomputed by a rerun.

Only a folder that is absent, empty or marked is a store (:class:`StoreFolderError` otherwise,
naming it), and :meth:`Store.gc` / :meth:`Store.remove` delete only regular files (and scratch
folders) at the paths the store itself makes from a key, reached without following a symbolic
link and resolving under the store's root.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import socket
import stat
import time
from functools import lru_cache
from pathlib import Path

from grainmech.atomic import atomic_write_text
from grainmech.errors import InputError

#: The file that marks a folder as a results store.
MARKER = ".grainmech-store"
_KEY = re.compile(r"[0-9a-f]{64}")
#: Temporary files of :func:`grainmech.atomic.atomic_write` (``.<name>.<random>.tmp``).
_TMP = re.compile(r"\.[^/]+\.(?:json|npz)\.[A-Za-z0-9_]+\.tmp")
#: A member's scratch folder (:meth:`Store.scratch`) and the swap temporaries of its output.
_SCRATCH = re.compile(r"([0-9a-f]{16})\.(.+)\.(\d+)(?:\.(?:new|old)-\d+-[0-9a-f]{8})?")

KINDS = ("packings", "results", "failed", "running", "refs", "scratch")
#: folders of a checkout whose Python sources key the store (:func:`code_version`)
NUMERIC_SOURCES = ("derive", "generated", "runtime/assembly", "runtime/packing", "runtime/mechanics",
                   "runtime/continuum", "runtime/scenes", "runtime/ensembles")


def canonical(doc) -> str:
    """Canonical JSON (sorted keys, no spaces, no NaN) of ``doc``: the text that is hashed."""
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@lru_cache(maxsize=1)
def code_version() -> str:
    """The grainmech version an entry is keyed on.

    An installed grainmech: ``"grainmech <version>"``.  A checkout (no installed metadata): the
    version of ``grainmech/__init__.py`` plus a sha256 over the text of every ``.py`` file of
    ``grainmech/`` and of :data:`NUMERIC_SOURCES` (the folders that compute numbers), since
    "source" alone would let results of edited code pass for current ones.
    """
    from importlib import metadata

    import grainmech

    try:
        return f"grainmech {metadata.version('grainmech')}"
    except metadata.PackageNotFoundError:
        pass
    h = hashlib.sha256()
    here = Path(grainmech.__file__).resolve().parent
    files = sorted(here.glob("*.py"))
    # what computes numbers; the command line, benchmarks and reports do not change a result
    for sub in NUMERIC_SOURCES:
        files += sorted((here.parent / sub).rglob("*.py"))
    for f in files:
        h.update(str(f.relative_to(here.parent)).encode() + b"\0" + f.read_bytes() + b"\0")
    return f"grainmech {grainmech.__version__} (source {h.hexdigest()[:16]})"


def key_of(inputs: dict) -> str:
    """sha256 of the canonical JSON of ``inputs`` together with :func:`code_version`."""
    return sha256_text(canonical({"inputs": inputs, "version": code_version()}))


class StoreError(ValueError):
    """A store entry that is missing, truncated or does not match its hash."""


class StoreFolderError(InputError):
    """A folder that is not a store (a file, or a non-empty folder without the store's marker)."""


def _reject_constant(name):
    raise ValueError(f"{name} is not a number a store entry may hold")


def _read_entry(path: Path, what: str) -> dict:
    """The JSON object at ``path`` (no NaN, no inf), else StoreError naming ``what`` and the file."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"), parse_constant=_reject_constant)
    except (OSError, ValueError) as exc:
        raise StoreError(f"{what}: unreadable {path} ({type(exc).__name__}: {exc}); truncated or edited?") from None
    if not isinstance(doc, dict):
        raise StoreError(f"{what}: {path} holds a JSON {type(doc).__name__}, not an entry (a JSON object)")
    return doc


def _recorded_key(doc: dict) -> str | None:
    """The key made from the entry's own recorded inputs and version (:func:`key_of`'s rule)."""
    try:
        return sha256_text(canonical({"inputs": doc["inputs"], "version": doc["version"]}))
    except (KeyError, TypeError, ValueError):
        return None


def _check_key(doc: dict, key: str, what: str, path: Path) -> None:
    if doc.get("key") != key:
        raise StoreError(f"{what}: {path} names key {str(doc.get('key'))[:12]}")
    got = _recorded_key(doc)
    if got != key:
        raise StoreError(f"{what}: the key of its recorded inputs and version is "
                         f"{'none (missing)' if got is None else got[:12]}, not {key[:12]} (inputs edited) in {path}")


class Store:
    """One store folder; see the module docstring for its layout.

    ``Store(root)`` refuses (:class:`StoreFolderError`) a path that is not a folder and a non-empty
    folder without the store's marker :data:`MARKER`; :meth:`create` makes the folder and the marker.
    """

    def __init__(self, root):
        self.root = Path(root).expanduser().resolve()
        self._marked = False
        if self.root.exists() and not self.root.is_dir():
            raise StoreFolderError(f"store {self.root}: exists and is not a folder; a store is a folder "
                                   "(give a new or empty folder, or an existing store)")
        if self.root.is_dir() and not self.is_marked() and any(os.scandir(self.root)):
            raise StoreFolderError(f"store {self.root}: not empty and not a grainmech store (no {MARKER} "
                                   "marker); a store's gc deletes files, so only a folder the store created is "
                                   "used as one: give a new or empty folder, or an existing store")

    def is_marked(self) -> bool:
        m = self.root / MARKER
        try:
            if not stat.S_ISREG(os.lstat(m).st_mode):
                return False
            doc = json.loads(m.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return False
        return isinstance(doc, dict) and doc.get("grainmech") == "store"

    def create(self) -> "Store":
        """Make the store folder and its marker (nothing else changes); returns the store."""
        import grainmech

        self.root.mkdir(parents=True, exist_ok=True)
        if not self.is_marked():
            atomic_write_text(self.root / MARKER, json.dumps({"grainmech": "store", "version": grainmech.__version__,
                                                              "layout": list(KINDS)}, indent=1) + "\n")
        return self

    def _ensure_marker(self) -> None:
        """The first write makes a store of the folder (which passed the check of ``Store(root)``)."""
        if not self._marked:
            self.create()
            self._marked = True

    def require_marked(self) -> None:
        """StoreFolderError unless the folder exists and carries the marker (before ls, verify, gc)."""
        if not self.root.is_dir():
            raise StoreFolderError(f"store {self.root}: no such store folder")
        if not self.is_marked():
            raise StoreFolderError(f"store {self.root}: not a grainmech store (no {MARKER} marker); nothing "
                                   "is read or removed there")

    def _own(self, path: Path, kind: str = "file") -> bool:
        """True if ``path`` is a regular file (``kind="dir"``: a folder) reached from the root without a
        symbolic link, and resolving under the root: the only things the store deletes."""
        try:
            rel = path.relative_to(self.root)
        except ValueError:
            return False
        q = self.root
        for part in rel.parts[:-1]:
            q = q / part
            try:
                if not stat.S_ISDIR(os.lstat(q).st_mode):
                    return False
            except OSError:
                return False
        try:
            mode = os.lstat(path).st_mode
        except OSError:
            return False
        ok = stat.S_ISDIR(mode) if kind == "dir" else stat.S_ISREG(mode)
        return ok and Path(os.path.realpath(path)).is_relative_to(self.root)

    # -- paths
    def packing_npz(self, key: str) -> Path:
        return self.root / "packings" / key[:2] / f"{key}.npz"

    def packing_meta(self, key: str) -> Path:
        return self.root / "packings" / key[:2] / f"{key}.json"

    def result_path(self, key: str) -> Path:
        return self.root / "results" / key[:2] / f"{key}.json"

    def failed_path(self, key: str) -> Path:
        return self.root / "failed" / f"{key}.json"

    def running_path(self, key: str) -> Path:
        return self.root / "running" / f"{key}.json"

    def refs_path(self, name: str) -> Path:
        return self.root / "refs" / f"{name}.json"

    def scratch(self, key: str) -> Path:
        return self.root / "scratch" / f"{key[:16]}.{socket.gethostname()}.{os.getpid()}"

    # -- writing
    def _write_json(self, path: Path, doc: dict) -> Path:
        self._ensure_marker()
        path.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write_text(path, json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n")

    def put_packing(self, key: str, inputs: dict, assembly) -> Path:
        """Save ``assembly`` as the npz of ``key``, then its meta (sha256 of the npz) last."""
        from grainmech.runtime import assembly as am

        npz = self.packing_npz(key)
        self._ensure_marker()
        npz.parent.mkdir(parents=True, exist_ok=True)
        am.save(assembly, npz)   # atomic (temporary file + rename)
        self._write_json(self.packing_meta(key), {"key": key, "kind": "packing", "inputs": inputs,
                                                  "version": code_version(), "sha256": sha256_file(npz),
                                                  "n_grains": int(assembly.n_grains)})
        return npz

    def put_result(self, key: str, inputs: dict, payload: dict, **extra) -> Path:
        text = canonical(payload)
        doc = {"key": key, "kind": "result", "inputs": inputs, "version": code_version(),
               "payload_sha256": sha256_text(text), "payload": json.loads(text), **extra}
        if self._own(self.failed_path(key)):
            self.failed_path(key).unlink(missing_ok=True)
        return self._write_json(self.result_path(key), doc)

    def put_failed(self, key: str, inputs: dict, error: str, **extra) -> Path:
        return self._write_json(self.failed_path(key), {"key": key, "kind": "failed", "inputs": inputs,
                                                        "version": code_version(), "error": error, **extra})

    def mark_running(self, key: str, label: str) -> None:
        self._write_json(self.running_path(key), {"key": key, "label": label, "host": socket.gethostname(),
                                                  "pid": os.getpid(), "started": time.time()})

    def clear_running(self, key: str) -> None:
        if self._own(self.running_path(key)):
            self.running_path(key).unlink(missing_ok=True)

    def put_refs(self, name: str, scene_path, keys) -> Path:
        return self._write_json(self.refs_path(name), {"scene": str(scene_path), "keys": sorted(set(keys))})

    # -- reading (each read checks the hash)
    def check_packing(self, key: str) -> Path:
        """The npz of ``key`` if it is complete and matches its meta (the key of its recorded inputs, the
        npz's sha256); else StoreError."""
        npz, meta = self.packing_npz(key), self.packing_meta(key)
        if not meta.is_file():
            raise StoreError(f"packing {key[:12]}: no entry" + (" (npz without meta: an interrupted write)"
                                                                 if npz.is_file() else ""))
        doc = _read_entry(meta, f"packing {key[:12]}")
        want = doc.get("sha256")
        if not isinstance(want, str):
            raise StoreError(f"packing {key[:12]}: {meta} records no sha256 of its npz")
        _check_key(doc, key, f"packing {key[:12]}", meta)
        if not npz.is_file():
            raise StoreError(f"packing {key[:12]}: {npz.name} is missing")
        got = sha256_file(npz)
        if got != want:
            raise StoreError(f"packing {key[:12]}: sha256 of {npz.name} is {got[:12]}, its meta says {want[:12]} "
                             "(tampered or truncated)")
        return npz

    def get_result(self, key: str) -> dict:
        """The result entry of ``key`` (a JSON object without NaN or inf, its key recomputed from its
        recorded inputs and version, its payload checked against payload_sha256); else StoreError."""
        path = self.result_path(key)
        if not path.is_file():
            raise StoreError(f"result {key[:12]}: no entry")
        doc = _read_entry(path, f"result {key[:12]}")
        want, payload = doc.get("payload_sha256"), doc.get("payload")
        if not isinstance(want, str) or not isinstance(payload, dict):
            raise StoreError(f"result {key[:12]}: {path} lacks its payload or payload_sha256; truncated?")
        _check_key(doc, key, f"result {key[:12]}", path)
        got = sha256_text(canonical(payload))
        if got != want:
            raise StoreError(f"result {key[:12]}: payload sha256 {got[:12]} != recorded {want[:12]} (tampered)")
        return doc

    def get_failed(self, key: str) -> dict | None:
        try:
            doc = json.loads(self.failed_path(key).read_text(encoding="utf-8"), parse_constant=_reject_constant)
        except (OSError, ValueError):
            return None
        return doc if isinstance(doc, dict) else None

    def status(self, key: str) -> tuple[str, str]:
        """("done" | "failed" | "interrupted" | "corrupt" | "todo", detail) of a result key."""
        if self.result_path(key).is_file():
            try:
                self.get_result(key)
                return "done", ""
            except StoreError as exc:
                return "corrupt", str(exc)
        failed = self.get_failed(key)
        if failed is not None:
            return "failed", str(failed.get("error", ""))
        if self.running_path(key).is_file():
            return "interrupted", "started, never finished (a worker or the run stopped)"
        return "todo", ""

    def packing_status(self, key: str) -> tuple[str, str]:
        """("cached" | "corrupt" | "todo", detail) of a packing key."""
        if not (self.packing_meta(key).is_file() or self.packing_npz(key).is_file()):
            return "todo", ""
        try:
            self.check_packing(key)
            return "cached", ""
        except StoreError as exc:
            return "corrupt", str(exc)

    # -- inventory (only what the store itself names, reached without following a link)
    def entries(self):
        """Yield (kind, key, paths) for every packing, result and failed entry in the store: files at
        the paths the store makes from a key (``packings/<k[:2]>/<k>.npz``, ...), nothing else."""
        for kind, suffixes in (("packings", (".npz", ".json")), ("results", (".json",))):
            base = self.root / kind
            if not self._own(base, "dir"):
                continue
            keys: dict[str, list[Path]] = {}
            for sub in sorted(base.iterdir()):
                if not (re.fullmatch(r"[0-9a-f]{2}", sub.name) and self._own(sub, "dir")):
                    continue
                for f in sorted(sub.iterdir()):
                    if (f.suffix in suffixes and _KEY.fullmatch(f.stem) and f.stem[:2] == sub.name
                            and self._own(f)):
                        keys.setdefault(f.stem, []).append(f)
            for key, paths in keys.items():
                yield kind, key, paths
        base = self.root / "failed"
        if self._own(base, "dir"):
            for f in sorted(base.glob("*.json")):
                if _KEY.fullmatch(f.stem) and self._own(f):
                    yield "failed", f.stem, [f]

    def stray_files(self, keep: set[str] | None = None) -> list[Path]:
        """Temporary files of interrupted writes (in the store's own folders, under the names
        :func:`grainmech.atomic.atomic_write` gives them), scratch folders of members whose process is
        gone, and (with ``keep``) "running" markers of members no scene refers to."""
        out: list[Path] = []
        if not self.root.is_dir():
            return out
        folders = [self.root] + [self.root / k for k in ("failed", "running", "refs")]
        for kind in ("packings", "results"):
            base = self.root / kind
            if self._own(base, "dir"):
                folders += [base] + [d for d in sorted(base.iterdir()) if re.fullmatch(r"[0-9a-f]{2}", d.name)]
        for d in folders:
            if d == self.root or self._own(d, "dir"):
                out += [f for f in sorted(d.iterdir()) if _TMP.fullmatch(f.name) and self._own(f)]
        scratch = self.root / "scratch"
        if self._own(scratch, "dir"):
            host = socket.gethostname()
            for d in sorted(scratch.iterdir()):
                m = _SCRATCH.fullmatch(d.name)
                if not (m and self._own(d, "dir")):
                    continue
                if m.group(2) == host and pid_alive(int(m.group(3))):
                    continue                                  # a member under way on this machine
                out.append(d)
        running = self.root / "running"
        if keep is not None and self._own(running, "dir"):
            out += [p for p in sorted(running.glob("*.json"))
                    if _KEY.fullmatch(p.stem) and p.stem not in keep and self._own(p)]
        return out

    def verify(self) -> list[tuple[str, str, str]]:
        """(kind, key, problem) for every entry that fails its checks (empty: all good): the key
        recomputed from its recorded inputs and version, the sha256 of its payload or npz."""
        bad = []
        for kind, key, _ in self.entries():
            try:
                if kind == "packings":
                    self.check_packing(key)
                elif kind == "results":
                    self.get_result(key)
            except StoreError as exc:
                bad.append((kind, key, str(exc)))
        return bad

    def remove(self, kind: str, key: str) -> list[Path]:
        """Delete the files of one entry: regular files at the store's own paths for ``key`` only."""
        if not _KEY.fullmatch(key):
            raise StoreError(f"{key!r} is not a store key")
        paths = {"packings": [self.packing_npz(key), self.packing_meta(key)], "results": [self.result_path(key)],
                 "failed": [self.failed_path(key)]}[kind]
        removed = [p for p in paths if self._own(p)]
        for p in removed:
            p.unlink()
        return removed

    def gc(self, keep: set[str], dry_run: bool = False) -> list[Path]:
        """Remove every entry whose key is not in ``keep``, and stray temporary files; returns the paths.
        Refused (StoreFolderError) on a folder without the store's marker."""
        self.require_marked()
        gone: list[Path] = []
        for kind, key, paths in list(self.entries()):
            if key not in keep:
                gone += paths if dry_run else self.remove(kind, key)
        for p in self.stray_files(keep):
            gone.append(p)
            if not dry_run:
                if self._own(p, "dir"):
                    shutil.rmtree(p)           # a real folder: rmtree unlinks links inside, never follows them
                elif self._own(p):
                    p.unlink()
        return gone


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OverflowError, ValueError):
        return False
    return pid > 0
